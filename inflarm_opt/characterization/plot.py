"""Characterization figure: torque against angle per pressure (the article's Figure 9 style)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..core.status import Status

#: A side of the angle axis is drawn when the bench went that way for at least this share of
#: its widest angle (points near zero, from the sensors' noise, are not a direction).
SIDE_SHARE = 0.1


def _sides(e) -> tuple[float, ...]:
    """The directions the bench pushed this pressure's link: +1, -1 or both (the fit takes the
    moment as |tau|); +1 alone without points."""
    if not e.angle_rad.size:
        return (1.0,)
    far = SIDE_SHARE * float(np.max(np.abs(e.angle_rad)))
    return tuple(s for s in (1.0, -1.0) if np.max(s * e.angle_rad) > far) or (1.0,)


def _knees(e, side: float) -> tuple[float, float]:
    """(where the fit meets M_max (or M_w without one), where it meets M_w) on one side, rad."""
    top = e.M_max_Nm if e.M_max_Nm is not None else e.M_w_Nm
    return ((side * top - e.intercept_Nm) / e.k_Nm_per_rad,
            (side * e.M_w_Nm - e.intercept_Nm) / e.k_Nm_per_rad)


def _angle_end(c, side: float = 1.0) -> float:
    """Far end of the angle axis on one side (a positive number): the last bench point that
    way and every knee of the fit in view; without points, past every knee."""
    on = [e for e in c.pressures if side in _sides(e)]
    knees = max((side * k for e in on for k in _knees(e, side)), default=0.0)
    pts = [float(np.max(side * e.angle_rad)) for e in on if e.angle_rad.size]
    if pts:
        return max(max(pts), knees)
    return 1.3 * max(knees, max(max(e.M_w_Nm, e.M_max_Nm or 0.0) / e.k_Nm_per_rad
                                for e in c.pressures))


#: M_max resting on fewer bench points than this is flagged in the figure.
FEW_SATURATED_POINTS = 3
#: One marker per pressure, so the curves tell apart in grey too.
MARKERS = ("o", "s", "^", "v", "P", "X", "*", "h")


def _draw_pressure(ax, e, color, ends, marker="o"):
    """The fit, its saturation and M_w on each side the bench pushed (``ends``: {side: the
    axis' far end that way})."""
    few = (e.n_saturated is not None and e.M_max_Nm is not None
           and e.n_saturated < FEW_SATURATED_POINTS)
    label = (f"{e.pressure_kPa:g} kPa: k = {e.k_Nm_per_rad:.1f} +- {e.sigma_k_Nm_per_rad:.2f}"
             " Nm/rad" + (f" (M_max from {e.n_saturated} point(s)!)" if few else ""))
    for side in _sides(e):
        # the linear model up to where it meets the saturation (or M_w when there is none)
        theta_knee, theta_w = _knees(e, side)
        th = np.array([0.0, theta_knee])
        ax.plot(th, e.k_Nm_per_rad * th + e.intercept_Nm, "-", lw=1.4, color=color,
                label=label, zorder=2)
        label = None
        end = side * ends[side]
        if e.M_max_Nm is not None and side * (end - theta_knee) > 0:
            ax.plot([theta_knee, end], [side * e.M_max_Nm] * 2, "--", lw=1.4, color=color)
        ax.plot([theta_w], [side * e.M_w_Nm], "D", ms=5, mfc="white", color=color)
    if e.angle_rad.size:  # the points over the fit, hollow, one marker shape per pressure
        step = max(1, e.angle_rad.size // 40)
        ax.plot(e.angle_rad[::step], e.torque_Nm[::step], marker, ms=4, mfc="white",
                mew=1.0, ls="none", color=color, zorder=3)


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
    sides = sorted({s for e in c.pressures for s in _sides(e)}, reverse=True) or [1.0]
    ends = {s: _angle_end(c, s) for s in sides}
    for i, (e, color) in enumerate(zip(c.pressures, colors)):
        _draw_pressure(ax, e, color, ends, MARKERS[i % len(MARKERS)])
    few = [e.pressure_kPa for e in c.pressures if e.n_saturated is not None
           and e.M_max_Nm is not None and e.n_saturated < FEW_SATURATED_POINTS]
    if few:
        ax.text(0.02, 0.97, f"warning: M_max rests on fewer than {FEW_SATURATED_POINTS} points"
                f" at {', '.join(f'{p:g}' for p in few)} kPa", transform=ax.transAxes,
                fontsize=7, color="tab:red", va="top")
    # one legend entry each for the saturation and wrinkling marks (colours as above)
    if any(e.M_max_Nm is not None for e in c.pressures):  # (none drawn: no entry)
        ax.plot([], [], "--", color="grey", label="M_max (mean torque above M_w)")
    ax.plot([], [], "D", ms=5, mfc="white", color="grey", label="M_w(p) (wrinkling moment)")
    # the sides the bench pushed, every point and knee in view (the torque axis from 0 on a
    # side alone)
    th = np.concatenate([e.angle_rad for e in c.pressures] + [np.zeros(1)])
    tau = np.concatenate([e.torque_Nm for e in c.pressures] + [np.zeros(1)])
    span = sum(ends.values())
    pad = 0.02 * float(np.ptp(tau))  # a point's noise past zero stays in view
    near = 0.02 * span
    ax.set_xlim(-1.02 * ends[-1.0] if -1.0 in ends else min(0.0, th.min()) - near * (th.min() < 0),
                1.02 * ends[1.0] if 1.0 in ends else max(0.0, th.max()) + near * (th.max() > 0))
    if sides == [1.0]:
        ax.set_ylim(bottom=min(0.0, float(tau.min()) - pad) if tau.min() < 0 else 0.0)
    elif sides == [-1.0]:
        ax.set_ylim(top=max(0.0, float(tau.max()) + pad) if tau.max() > 0 else 0.0)
    else:
        ax.axhline(0.0, color="black", lw=0.6, zorder=1)
        ax.axvline(0.0, color="black", lw=0.6, zorder=1)
    ax.set_xlabel("angle theta [rad]")
    ax.set_ylabel("torque tau [Nm]")
    what = "reference values" if c.status == Status.REFERENCE else "bench data and linear model"
    ax.set_title(f"Link characterization ({what}), k_bar = {c.k_bar_Nm_per_rad:.2f} Nm/rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig
