"""Trajectory figures: the arm along the path (article Fig. 10), motor angles compensated and
rigid (Fig. 11), link moments against the wrinkling moment."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from ..core.draw import (
    draw_arm,
    draw_floor,
    equal_axes,
    joint_points,
    load_arrow,
    with_floor,
)
from ..model import kinematics as kin
from ..model.robot import Robot
from ..model.statics import wrinkling_moments

MOTOR_NAMES = ("yaw motor", "shoulder motor", "elbow motor")


def _joints(result, robot, i):
    return robot.structure.assemble(result.motor_angles_rad[i], result.spring_angles_rad[i])


def plot_trajectory_arm(result, robot: Robot, ax=None, configurations: int = 8):
    """The loaded arm at ``configurations`` samples spread along the path, with the targets.

    Colours run from the first sample (light) to the last (dark); the commanded pose without
    load is drawn dashed for the first and last samples.
    """
    if ax is None:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
    n = result.n_samples
    picks = np.unique(np.linspace(0, n - 1, min(configurations, n)).round().astype(int))
    colors = plt.cm.Blues(np.linspace(0.35, 1.0, len(picks)))
    every = [np.asarray(result.targets_m), np.zeros((1, 3))]
    for i, c in zip(picks, colors):
        q = _joints(result, robot, i)
        draw_arm(ax, robot, q, color=c, label=f"sample {i}" if i in (picks[0], picks[-1]) else None)
        every.append(joint_points(robot, q))
    for i in (picks[0], picks[-1]):
        q0 = robot.structure.assemble(result.motor_angles_rad[i], np.zeros(robot.structure.n_springs))
        draw_arm(ax, robot, q0, color="grey", ls="--", lw=0.8,
                 label="commanded, no load" if i == picks[0] else None)
    t = np.asarray(result.targets_m)
    ee = np.asarray(result.ee_position_m)
    ax.plot(ee[:, 0], ee[:, 1], ee[:, 2], color="tab:blue", lw=2,
            label="EE under load (compensated: on the path)")
    rigid = _rigid_under_load(result, robot)
    ax.plot(rigid[:, 0], rigid[:, 1], rigid[:, 2], color="tab:orange", lw=1.5, ls="--",
            label="EE under load with rigid-IK angles (uncompensated)")
    every.append(rigid[np.all(np.isfinite(rigid), axis=1)])
    ax.scatter(*t[0], marker="o", s=40, color="tab:green", label="start", zorder=6)
    ax.scatter(*t[-1], marker="X", s=50, color="tab:red", label="end", zorder=6)
    loads = np.asarray(result.loads_N)
    if np.allclose(loads, loads[0]):
        load_arrow(ax, t[-1], loads[-1], 0.15)
    else:  # varying loads: an arrow at a few samples, one legend entry for them all
        picked = np.unique(np.linspace(0, n - 1, 6).round().astype(int))
        size = np.linalg.norm(loads[picked], axis=1)
        first = True
        for i in picked:
            label = (f"load at {len(picked)} samples ({size.min():.1f}-{size.max():.1f} N)"
                     if first else None)
            first = first and not np.any(loads[i])  # (a zero load draws no arrow)
            load_arrow(ax, ee[i], loads[i], 0.12, label)
    pts = with_floor(robot, np.vstack(every))  # the floor the path stays above, as the pose
    equal_axes(ax, pts)  # draws it (named, not drawn, when far below the arm)
    draw_floor(ax, robot, pts)
    rec = result.recommended_pressure_kPa
    ax.set_title(f"compensated configurations along the path ({n} samples)\nmin pressure"
                 f" {result.min_pressure_kPa:.2f} kPa (safety factor {result.safety_factor:g}),"
                 f" recommended {'none' if rec is None else f'{rec:g} kPa'}", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    return ax.figure


#: The rigid-IK path under load is drawn through at most this many samples.
RIGID_PATH_SAMPLES = 200


def _rigid_under_load(result, robot: Robot) -> np.ndarray:
    """Where the loaded arm's EE goes with the rigid-IK motor angles (the uncompensated arm),
    per sample (subsampled to :data:`RIGID_PATH_SAMPLES`); NaN where it has no equilibrium."""
    from ..forward.problem import equilibrium

    n = result.n_samples
    idx = np.unique(np.linspace(0, n - 1, min(n, RIGID_PATH_SAMPLES)).round().astype(int))
    out, guess = [], None
    for i in idx:
        qk, q, ok = equilibrium(robot, result.rigid_motor_angles_rad[i], result.loads_N[i],
                                guess)
        out.append(kin.forward_kinematics(q, kin.flexible_dh(robot)) if ok else
                   np.full(3, np.nan))
        guess = qk if ok else None
    return np.array(out)


def plot_motor_angles(result, axes=None):
    """Each motor's angle against time (or the sample, without times): compensated (solid) and
    rigid IK (dashed), deg."""
    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    timed = getattr(result, "time_s", None) is not None
    s = np.asarray(result.time_s) if timed else np.arange(result.n_samples)
    for k, ax in enumerate(axes):
        ax.plot(s, np.degrees(result.motor_angles_rad[:, k]), color="tab:blue",
                label="compensated (flexible links)")
        ax.plot(s, np.degrees(result.rigid_motor_angles_rad[:, k]), color="tab:orange",
                ls="--", label="rigid-link IK")
        ax.set_ylabel(f"{MOTOR_NAMES[k]} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]" if timed else "sample")
    axes[0].set_title("motor angles along the path")
    return axes[0].figure


def plot_link_moments(result, robot: Robot, ax=None):
    """Both links' hinge moments against the sample, with M_w at the minimum and the
    recommended pressures (divided by the safety factor, so that a curve below a line is safe)."""
    u = getattr(result, "uncertainty", None)
    if ax is None:
        if u is None:  # (the legends beside the axes: inside, a link's M_w line had run
            # behind them for 90 % of the width)
            _, ax = plt.subplots(figsize=(9.5, 4), layout="constrained")
        else:  # the stiffness spread's EE error band below the moments
            _, (ax, bx) = plt.subplots(2, 1, figsize=(9.5, 7), sharex=True, layout="constrained",
                                       gridspec_kw={"height_ratios": (3, 2)})
            plot_error_band(result, bx)
    s = np.arange(result.n_samples)
    colors = ("tab:blue", "tab:orange")
    for j in range(2):  # a beam link's moment is at its root, the article's at its hinge
        model = robot.links[j].link_model  # (one hinge: its moment is the hinge's)
        where = "root" if model is not None and model.hinges > 1 else "hinge"
        ax.plot(s, result.link_moments_Nm[:, j], color=colors[j],
                label=f"link {j + 1} (at its {where})")
    sf = result.safety_factor
    lines = [("minimum", result.min_pressure_kPa, ":"),
             ("recommended", result.recommended_pressure_kPa, "--")]
    same_radius = robot.radii_m[0] == robot.radii_m[1]
    levels = []
    for name, p, ls in lines:
        if p is None or not np.isfinite(p):
            continue
        mw = wrinkling_moments(robot, p) / sf
        for j in range(1 if same_radius else 2):
            levels.append(float(mw[j]))
            who = "" if same_radius else f" link {j + 1}"
            ax.axhline(mw[j], color="k" if same_radius else colors[j], ls=ls, lw=1,
                       label=f"M_w{who} at {name} {p:.2f} kPa" + (f" / {sf:g}" if sf != 1 else ""))
    ax.plot(result.peak_sample, result.peak_moment_Nm, "rv",
            label=f"peak {result.peak_moment_Nm:.2f} Nm (link {result.peak_link})")
    ax.set_ylim(0, 1.1 * max([float(np.nanmax(result.link_moments_Nm))] + levels))
    if u is None:
        ax.set_xlabel("sample")
    ax.set_ylabel("link moment [Nm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # samples are whole
    ax.set_title("link moments along the path")
    return ax.figure


def plot_error_band(result, ax):
    """The stiffness spread's EE error per sample (motor angles fixed): the linearized 1- and
    3-sigma bands and the worst error at the stiffness box's vertices, mm."""
    u = result.uncertainty
    s = np.arange(result.n_samples)
    sig = 1e3 * np.asarray(u.sigma_error_m)
    ax.fill_between(s, 0, 3 * sig, color="tab:blue", alpha=0.15, label="3 sigma (linearized)")
    ax.fill_between(s, 0, sig, color="tab:blue", alpha=0.35, label="1 sigma (linearized)")
    ax.plot(s, 1e3 * np.asarray(u.vertex_error_m), color="tab:red",
            label="worst at the box's vertices")
    ax.plot(u.worst_sample, 1e3 * u.worst_case_error_m, "kv",
            label=f"worst case {1e3 * u.worst_case_error_m:.2f} mm (sample {u.worst_sample})")
    ax.set_xlabel("sample")
    ax.set_ylabel("EE error [mm]")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("EE error from the stiffness spread, motor angles fixed")
