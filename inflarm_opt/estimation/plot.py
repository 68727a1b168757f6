"""Estimation figures: one reading (the estimated arm, its link moments) and a log over time
(load, link moments against M_w, observability)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..core.draw import draw_arm, equal_axes, joint_points, load_arrow
from ..model.robot import Robot
from .solve import ANSWERED, NOT_CONVERGED, OUTSIDE_VALIDITY, UNOBSERVABLE, UNSTABLE

AXIS_COLORS = ("tab:blue", "tab:orange", "tab:green")
FLAG_STYLE = {UNOBSERVABLE: ("grey", "unobservable"),
              OUTSIDE_VALIDITY: ("tab:red", "outside validity (M > M_w)"),
              NOT_CONVERGED: ("black", "not converged"),
              UNSTABLE: ("tab:purple", "unstable (no stable rest explains it)")}


def _shade(ax, t, mask, color, label):
    """A band over each run of flagged readings, each reading's cell reaching halfway to its
    neighbours (``fill_between(step="mid")`` drew nothing for a reading flagged alone)."""
    t, mask = np.asarray(t, float), np.asarray(mask, bool)
    if not mask.any():
        return
    from matplotlib.collections import PolyCollection

    if t.size > 1:
        mid = (t[1:] + t[:-1]) / 2
        left = np.r_[2 * t[0] - mid[0], mid]
        right = np.r_[mid, 2 * t[-1] - mid[-1]]
    else:
        left, right = t - 0.5, t + 0.5
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    a, b = left[edges[::2]], right[edges[1::2] - 1]
    boxes = [[(x0, 0.0), (x0, 1.0), (x1, 1.0), (x1, 0.0)] for x0, x1 in zip(a, b)]
    ax.add_collection(PolyCollection(boxes, transform=ax.get_xaxis_transform(), color=color,
                                     alpha=0.18, lw=0, label=label), autolim=False)


def _legend(ax):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0)


def _shade_flags(ax, t, status, which):
    for s in which:
        _shade(ax, t, status == s, *FLAG_STYLE[s])


def _load_panel(ax, t, batch, true_load_N, shared_load_N):
    for k, (name, c) in enumerate(zip("xyz", AXIS_COLORS)):
        f = batch.load_N[:, k]
        ax.plot(t, f, color=c, lw=1, label=f"f_{name}")
        std = batch.load_std_N[:, k]
        if np.any(np.isfinite(std)):
            ax.fill_between(t, f - 2 * std, f + 2 * std, color=c, alpha=0.3, lw=0,
                            label="+/- 2 sigma" if k == 0 else None)
        if true_load_N is not None:  # drawn over the estimate, dark, so it shows
            ax.plot(t, true_load_N[:, k], color="k", ls="--", lw=1.2, zorder=4,
                    label="truth" if k == 0 else None)
        if shared_load_N is not None and np.isfinite(shared_load_N[k]):
            ax.axhline(shared_load_N[k], color=c, ls=":", lw=1.5)
    notes = ["solid: estimate"]
    notes += ["band: +/- 2 sigma"] if np.any(np.isfinite(batch.load_std_N)) else []
    notes += ["dashed: truth"] if true_load_N is not None else []
    notes += ["dotted: shared load"] if shared_load_N is not None else []
    ax.set_ylabel("load [N]")
    ax.set_title("estimated end-effector load (" + ", ".join(notes) + ")", fontsize=9)
    _shade_flags(ax, t, batch.status, (UNOBSERVABLE, UNSTABLE, NOT_CONVERGED))
    _legend(ax)


def _error_panel(ax, t, batch, true_load_N):
    """Estimate minus truth per component, with the +-2 sigma band around zero."""
    for k, (name, c) in enumerate(zip("xyz", AXIS_COLORS)):
        ax.plot(t, batch.load_N[:, k] - true_load_N[:, k], color=c, lw=1,
                label=f"f_{name} - truth")
        std = batch.load_std_N[:, k]
        if np.any(np.isfinite(std)):
            ax.fill_between(t, -2 * std, 2 * std, color=c, alpha=0.15, lw=0)
    ax.axhline(0, color="k", lw=0.8)
    err = batch.load_N - true_load_N
    lim = np.nanpercentile(np.abs(err), 99) if np.any(np.isfinite(err)) else 1.0
    ax.set_ylim(-1.5 * lim, 1.5 * lim)  # robust: a few outliers do not flatten the rest
    ax.set_ylabel("error [N]")
    _legend(ax)


def _moment_panel(ax, t, batch):
    for i, c in enumerate(("tab:purple", "tab:brown")):
        ax.plot(t, batch.link_moments_Nm[:, i], color=c, lw=1, label=f"M link {i + 1}")
    mw = batch.wrinkling_moments_Nm
    if np.allclose(mw[:, 0], mw[:, 1]):
        ax.plot(t, mw[:, 0], color="tab:red", ls="--", lw=1.2, label="M_w(p)")
    else:
        for i in range(2):
            ax.plot(t, mw[:, i], color="tab:red", ls=("--", ":")[i], label=f"M_w link {i + 1}")
    ax.set_ylabel("moment [Nm]")
    ax.set_ylim(bottom=0)
    _shade_flags(ax, t, batch.status, (OUTSIDE_VALIDITY,))
    _legend(ax)


def _condition_panel(ax, t, batch, limit):
    ax.semilogy(t, batch.condition_number, color="k", lw=1, label="cond(J_m^T)")
    if limit is not None and np.isfinite(limit):
        ax.axhline(limit, color="grey", ls="--", label=f"limit {limit:g}")
    ax.set_ylabel("condition number")
    _shade_flags(ax, t, batch.status, (UNOBSERVABLE,))
    _legend(ax)


def plot_estimate_log(times_s, batch, robot: Robot | None = None, *, true_load_N=None,
                      shared_load_N=None, max_condition_number=None, axes=None, note=None):
    """Load components, link moments with M_w(p), and the condition number over time.

    Flagged readings are shaded: grey unobservable (load NaN), red outside validity, black not
    converged. ``axes``: three axes sharing x. ``robot`` is accepted for a uniform signature.
    ``note``: added to the title (e.g. which readings of a long log are shown).
    """
    truth = None if true_load_N is None else np.asarray(true_load_N, float)
    if axes is None:
        rows = [3, 1.6, 2, 1.3] if truth is not None else [3, 2, 1.3]
        _, axes = plt.subplots(len(rows), 1, figsize=(11, 2.2 * len(rows) + 1.5), sharex=True,
                               layout="constrained", gridspec_kw={"height_ratios": rows})
    t = np.asarray(times_s, float)
    _load_panel(axes[0], t, batch, truth,
                None if shared_load_N is None else np.asarray(shared_load_N))
    rest = list(axes[1:])
    if truth is not None and len(rest) == 3:
        _error_panel(rest.pop(0), t, batch, truth)
    _moment_panel(rest[0], t, batch)
    _condition_panel(rest[1], t, batch, max_condition_number)
    axes[-1].set_xlabel("time [s]")
    counts = {s: int(np.sum(batch.status == s)) for s in FLAG_STYLE}
    title = f"{len(batch)} readings; " + ", ".join(
        f"{v} {k}" for k, v in counts.items() if v) if any(counts.values()) else \
        f"{len(batch)} readings, all solved"
    if note is not None:
        title = f"{len(batch):,} readings shown ({note})"
    axes[0].figure.suptitle(title, fontsize=10)
    return axes[0].figure


def plot_estimate(result, robot: Robot, axes=None):
    """One reading: the rigid model and the estimated (deflected) arm with the load arrow;
    the link moments against M_w(p). ``axes``: a 3D axis and a 2D axis."""
    if axes is None:
        fig = plt.figure(figsize=(12, 5))
        axes = (fig.add_subplot(1, 2, 1, projection="3d"), fig.add_subplot(1, 2, 2))
        fig.subplots_adjust(wspace=0.35)
    ax3, axb = axes
    q0 = robot.structure.assemble(result.motor_angles_rad, np.zeros(robot.structure.n_springs))
    draw_arm(ax3, robot, q0, label="rigid model at q_m", ls="--", color="grey")
    pts = [joint_points(robot, q0), np.zeros((1, 3))]
    if result.status in ANSWERED:
        q = robot.structure.assemble(result.motor_angles_rad, result.spring_angles_rad)
        draw_arm(ax3, robot, q, label="estimated (deflected)", color="tab:blue")
        pts.append(joint_points(robot, q))
        load_arrow(ax3, result.ee_position_m, result.load_N, 0.15)
        truth = getattr(result, "true_load_N", None)
        if truth is not None:
            f = np.asarray(truth, float)
            n = np.linalg.norm(f)
            if n > 0:
                d = f / n * 0.15
                e = result.ee_position_m
                ax3.quiver(e[0], e[1], e[2], d[0], d[1], d[2], color="k", linestyle="--",
                           label=f"true load {n:.1f} N (error {result.load_error_N:.2g} N)")
    equal_axes(ax3, np.vstack(pts))
    ax3.set_title(f"{result.status}: EE {result.ee_deflection_m * 1e3:.1f} mm off the rigid"
                  " model" if result.status in ANSWERED else result.status, fontsize=9)
    ax3.legend(loc="upper left", fontsize=7)
    x = np.arange(2)
    axb.bar(x, np.nan_to_num(result.link_moments_Nm), color=("tab:purple", "tab:brown"))
    axb.scatter(x, result.wrinkling_moments_Nm, marker="_", s=900, color="tab:red",
                label=f"M_w at {result.pressure_kPa:g} kPa")
    axb.set_xticks(x, ["link 1", "link 2"])
    axb.set_ylabel("bending moment [Nm]")
    axb.set_ylim(0, 1.25 * np.nanmax(np.r_[result.link_moments_Nm, result.wrinkling_moments_Nm]))
    axb.set_title(f"margin {result.wrinkling_margin_Nm:.2f} Nm, min pressure"
                  f" {result.min_pressure_kPa:.1f} kPa, cond {result.condition_number:.3g}",
                  fontsize=9)
    axb.legend(fontsize=7, loc="upper right", markerscale=0.3)  # the big marker fits its box
    return axb.figure
