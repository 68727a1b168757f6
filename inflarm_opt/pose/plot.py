"""Pose figures: the arm in 3D, rigid against compensated, with and without the load."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..core.draw import (
    draw_arm,
    draw_floor,
    draw_masses,
    equal_axes,
    joint_points,
    load_arrow,
    with_floor,
)
from ..model.robot import Robot


def plot_pose(result, robot: Robot, axes=None):
    """Rigid and compensated configurations side by side, with the target and load arrow.

    Left: the rigid-IK motor angles, drawn undeflected (dashed) and as the loaded arm lands.
    Right: the NLP's compensated motor angles under the load. ``axes``: two 3D axes.
    """
    spread_ax = None
    if axes is None:
        u0 = getattr(result, "uncertainty", None)
        if u0 is None:
            fig = plt.figure(figsize=(11, 5))
            axes = (fig.add_subplot(1, 2, 1, projection="3d"),
                    fig.add_subplot(1, 2, 2, projection="3d"))
        else:  # a third panel: the EE over the stiffness box, in mm around the target
            fig = plt.figure(figsize=(16, 5))
            grid = fig.add_gridspec(1, 3, width_ratios=(1, 1, 0.6), wspace=0.3)
            axes = (fig.add_subplot(grid[0], projection="3d"),
                    fig.add_subplot(grid[1], projection="3d"))
            spread_ax = fig.add_subplot(grid[2])
    fig = axes[0].figure
    target = np.asarray(result.target_m)
    zero = np.zeros(robot.structure.n_springs)
    qr = np.asarray(result.rigid_motor_angles_rad)
    q_rigid_loaded = np.asarray(result.rigid_joint_angles_under_load_rad)
    q_comp = robot.structure.assemble(result.motor_angles_rad, result.spring_angles_rad)
    panels = (
        ("rigid IK (uncompensated)", [(robot.structure.assemble(qr, zero), "no load", "--", "grey"),
                                      (q_rigid_loaded, "under load", "-", "tab:orange")]),
        ("compensated (inflarm-opt)", [(robot.structure.assemble(result.motor_angles_rad, zero),
                                        "commanded, no load", "--", "grey"),
                                       (q_comp, "under load", "-", "tab:blue")]),
    )
    every = [target[None, :], np.zeros((1, 3))]
    for ax, (title, configs) in zip(axes, panels):
        for q, label, ls, color in configs:
            draw_arm(ax, robot, q, label=label, ls=ls, color=color)
            every.append(joint_points(robot, q))
        draw_masses(ax, robot, configs[-1][0], configs[-1][3])
        ee = joint_points(robot, configs[-1][0])[-1]
        ax.scatter(*target, marker="x", s=60, color="k", label="target")
        u = getattr(result, "uncertainty", None)
        if u is not None and configs[-1][3] == "tab:blue":  # the compensated panel
            v = np.asarray(u.vertex_ee_m)
            ax.scatter(v[:, 0], v[:, 1], v[:, 2], s=6, color="tab:purple",
                       label="EE at the k box's vertices")
            ax.scatter(*u.worst_case_ee_m, marker="^", s=40, color="tab:red",
                       label=f"worst case over the box {u.worst_case_error_m * 1e3:.1f} mm")
            every.append(v)
        load_arrow(ax, ee, result.load_N, 0.15)
        err = np.linalg.norm(ee - target) * 1e3
        ax.set_title(f"{title}\nEE error {err:.1f} mm")
        ax.legend(loc="upper left", fontsize=7)
    pts = with_floor(robot, np.vstack(every))
    for ax in axes:
        equal_axes(ax, pts)
        draw_floor(ax, robot, pts)
        if robot.floor_z_m is not None:
            ax.legend(loc="upper left", fontsize=7)
    rec = result.recommended_pressure_kPa
    title = (f"min pressure {result.min_pressure_kPa:.2f} kPa (safety factor"
             f" {result.safety_factor:g}), recommended"
             f" {'none' if rec is None else f'{rec:g} kPa'}; link moments"
             f" {result.link_moments_Nm[0]:.2f} / {result.link_moments_Nm[1]:.2f} Nm")
    if result.weight_link_moments_Nm is not None:
        g = np.linalg.norm(robot.gravity_m_per_s2)
        title += (f"\nweight: {robot.mass_kg:.2f} kg at {g:.2f} m/s$^2$, its share of the link"
                  f" moments {result.weight_link_moments_Nm[0]:.2f} /"
                  f" {result.weight_link_moments_Nm[1]:.2f} Nm")
    u = getattr(result, "uncertainty", None)
    if u is not None:
        title += (f"\nstiffness spread: worst-case EE error {u.worst_case_error_m * 1e3:.1f} mm,"
                  f" 1 sigma {u.sigma_error_m * 1e3:.1f} mm, robust pressure"
                  f" {u.robust_min_pressure_kPa:.2f} kPa")
    if u is not None and spread_ax is not None:
        _spread_panel(spread_ax, target, u)
    fig.suptitle(y=1.06, t=title)
    return fig


def _spread_panel(ax, target, u):
    """The EE at the k box's vertices around the target, in mm, in the plane of its two
    widest coordinates (at the arm's scale the spread hides under the target's marker)."""
    d = (np.asarray(u.vertex_ee_m) - target) * 1e3
    w = (np.asarray(u.worst_case_ee_m) - target) * 1e3
    i, j = sorted(np.argsort(np.ptp(d, axis=0))[-2:])
    ax.scatter(d[:, i], d[:, j], s=12, color="tab:purple", label="EE at the k box's vertices")
    ax.scatter(w[i], w[j], marker="^", s=50, color="tab:red",
               label=f"worst case, {u.worst_case_error_m * 1e3:.1f} mm")
    ax.scatter(0.0, 0.0, marker="x", s=60, color="k", label="target")
    names = "xyz"
    ax.set_xlabel(f"{names[i]} - target [mm]")
    ax.set_ylabel(f"{names[j]} - target [mm]")
    ax.set_title("the EE over the stiffness box\n(the compensated motor angles)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=7, ncol=2)
