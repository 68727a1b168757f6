"""Characterization figure: torque against angle per pressure (the article's Figure 9 style)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..core.status import Status


def _angle_end(c) -> float:
    """Right end of the angle axis: the last bench point, or past every model knee."""
    pts = [e.angle_rad.max() for e in c.pressures if e.angle_rad.size]
    if pts:
        return float(max(pts))
    knees = [max(e.M_w_Nm, e.M_max_Nm or 0.0) / e.k_Nm_per_rad for e in c.pressures]
    return 1.3 * max(knees)


def _draw_pressure(ax, e, color, theta_end):
    if e.angle_rad.size:
        ax.plot(e.angle_rad, e.torque_Nm, ".", ms=3, alpha=0.5, color=color)
    # the linear model up to where it meets the saturation (or M_w when there is none)
    top = e.M_max_Nm if e.M_max_Nm is not None else e.M_w_Nm
    theta_knee = (top - e.intercept_Nm) / e.k_Nm_per_rad
    th = np.array([0.0, theta_knee])
    ax.plot(th, e.k_Nm_per_rad * th + e.intercept_Nm, "-", lw=1.6, color=color,
            label=f"{e.pressure_kPa:g} kPa: k = {e.k_Nm_per_rad:.1f} Nm/rad")
    if e.M_max_Nm is not None and theta_end > theta_knee:
        ax.plot([theta_knee, theta_end], [e.M_max_Nm] * 2, "--", lw=1.4, color=color)
    theta_w = (e.M_w_Nm - e.intercept_Nm) / e.k_Nm_per_rad
    ax.plot([theta_w], [e.M_w_Nm], "D", ms=5, mfc="white", color=color)


def plot_characterization(c, ax=None):
    """Bench points, fitted lines, M_max saturation and M_w per pressure.

    Parameters
    ----------
    c : inflarm_opt.characterization.fit.Characterization
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 5))
    fig = ax.figure
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(len(c.pressures), 1)))
    theta_end = _angle_end(c)
    for e, color in zip(c.pressures, colors):
        _draw_pressure(ax, e, color, theta_end)
    # one legend entry each for the saturation and wrinkling marks (colours as above)
    ax.plot([], [], "--", color="grey", label="M_max (mean torque above M_w)")
    ax.plot([], [], "D", ms=5, mfc="white", color="grey", label="M_w(p) (wrinkling moment)")
    ax.set_xlim(0, theta_end * 1.02)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("angle theta [rad]")
    ax.set_ylabel("torque tau [Nm]")
    what = "reference values" if c.status == Status.REFERENCE else "bench data and linear model"
    ax.set_title(f"Link characterization ({what}), k_bar = {c.k_bar_Nm_per_rad:.2f} Nm/rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig
