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


#: M_max resting on fewer bench points than this is flagged in the figure.
FEW_SATURATED_POINTS = 3
#: One marker per pressure, so the curves tell apart in grey too.
MARKERS = ("o", "s", "^", "v", "P", "X", "*", "h")


def _draw_pressure(ax, e, color, theta_end, marker="o"):
    # the linear model up to where it meets the saturation (or M_w when there is none)
    top = e.M_max_Nm if e.M_max_Nm is not None else e.M_w_Nm
    theta_knee = (top - e.intercept_Nm) / e.k_Nm_per_rad
    th = np.array([0.0, theta_knee])
    few = (e.n_saturated is not None and e.M_max_Nm is not None
           and e.n_saturated < FEW_SATURATED_POINTS)
    label = (f"{e.pressure_kPa:g} kPa: k = {e.k_Nm_per_rad:.1f} +- {e.sigma_k_Nm_per_rad:.2f}"
             " Nm/rad" + (f" (M_max from {e.n_saturated} point(s)!)" if few else ""))
    ax.plot(th, e.k_Nm_per_rad * th + e.intercept_Nm, "-", lw=1.4, color=color, label=label,
            zorder=2)
    if e.angle_rad.size:  # the points over the fit, hollow, one marker shape per pressure
        step = max(1, e.angle_rad.size // 40)
        ax.plot(e.angle_rad[::step], e.torque_Nm[::step], marker, ms=4, mfc="white",
                mew=1.0, ls="none", color=color, zorder=3)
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
    n = max(len(c.pressures), 1)  # tab10 while it lasts, then one step of viridis each
    colors = plt.get_cmap("tab10")(np.arange(n)) if n <= 10 else \
        plt.get_cmap("viridis")(np.linspace(0.0, 0.92, n))
    theta_end = _angle_end(c)
    for i, (e, color) in enumerate(zip(c.pressures, colors)):
        _draw_pressure(ax, e, color, theta_end, MARKERS[i % len(MARKERS)])
    few = [e.pressure_kPa for e in c.pressures if e.n_saturated is not None
           and e.M_max_Nm is not None and e.n_saturated < FEW_SATURATED_POINTS]
    if few:
        ax.text(0.02, 0.97, f"warning: M_max rests on fewer than {FEW_SATURATED_POINTS} points"
                f" at {', '.join(f'{p:g}' for p in few)} kPa", transform=ax.transAxes,
                fontsize=7, color="tab:red", va="top")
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
