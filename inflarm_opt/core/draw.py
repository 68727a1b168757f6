"""Drawing the arm (shared by every job's figures): frame origins, lines, axes, load arrows."""

from __future__ import annotations

import numpy as np

from ..model import kinematics as kin
from ..model.robot import Robot


def joint_points(robot: Robot, q) -> np.ndarray:
    """Origins of the flexible arm's frames (n_joints + 1, 3): base, joints, hinges, EE."""
    return np.array([T[:3, 3] for T in kin.frames(np.asarray(q, float), kin.flexible_dh(robot))])


def draw_arm(ax, robot: Robot, q, label=None, **style):
    """Draw one configuration of the flexible arm on a 3D axis; returns the line."""
    pts = joint_points(robot, q)
    (line,) = ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], marker="o", ms=3, label=label, **style)
    return line


def equal_axes(ax, pts, base: bool = True, grid: bool = True):
    """A cube around the points ``pts`` (n, 3) with an equal box aspect (a metre is as long
    on every axis), labelled in metres, with the base marked and a faint grid on the cube's
    floor."""
    pts = np.asarray(pts, float)
    c = (pts.max(0) + pts.min(0)) / 2
    r = max((pts.max(0) - pts.min(0)).max() / 2, 0.1) * 1.05
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ticks = _ticks(c, r)
    for setter, t in zip((ax.set_xticks, ax.set_yticks, ax.set_zticks), ticks):
        setter(t)
    ax.tick_params(labelsize=7)
    if grid:  # a floor grid at the cube's bottom, so heights read against something
        g = np.linspace(-r, r, 9)
        z0 = c[2] - r
        for v in g:
            ax.plot([c[0] + v] * 2, [c[1] - r, c[1] + r], [z0, z0], color="0.85", lw=0.5)
            ax.plot([c[0] - r, c[0] + r], [c[1] + v] * 2, [z0, z0], color="0.85", lw=0.5)
    if base:
        ax.scatter([0], [0], [0], marker="s", s=40, color="k", zorder=5)
        ax.text(0, 0, 0, "  base", fontsize=7)


def _ticks(c, r):
    """At most 5 round ticks per axis over [c - r, c + r]."""
    step = float(10 ** np.floor(np.log10(2 * r / 4)))
    for m in (1, 2, 2.5, 5, 10):
        if 2 * r / (m * step) <= 5:
            step *= m
            break
    return [np.arange(np.ceil((ci - r) / step), np.floor((ci + r) / step) + 1) * step
            for ci in c]


def load_arrow(ax, at, load, scale, label=True):
    """The EE load as an arrow of length ``scale`` (m) at ``at``; ``label``: True for "load
    12.3 N" in the legend, a string for that, None for no legend entry."""
    f = np.asarray(load, float)
    n = np.linalg.norm(f)
    if n > 0:
        d = f / n * scale
        ax.quiver(at[0], at[1], at[2], d[0], d[1], d[2], color="crimson",
                  label=f"load {n:.1f} N" if label is True else label)


#: A floor farther below the arm's lowest point than this share of the arm's extent (and more
#: than FLOOR_VIEW_MIN_M) is named, not drawn: fitted into the view, a floor 3 m down had
#: shrunk a 1.2 m arm into a corner of a 3.3 m cube.
FLOOR_VIEW_SHARE = 1.0
FLOOR_VIEW_MIN_M = 0.5


def with_floor(robot: Robot, pts) -> np.ndarray:
    """``pts`` (n, 3), and the floor's point under the base when the floor is near enough to
    be drawn in the view (:func:`draw_floor` names a farther one)."""
    pts = np.asarray(pts, float)
    if robot.floor_z_m is None:
        return pts
    extent = max(float(np.ptp(pts, axis=0).max()), 0.1)
    if pts[:, 2].min() - robot.floor_z_m <= max(FLOOR_VIEW_MIN_M, FLOOR_VIEW_SHARE * extent):
        return np.vstack([pts, [0.0, 0.0, robot.floor_z_m]])
    return pts


def draw_floor(ax, robot: Robot, pts):
    """The robot's floor (if it has one) as a translucent plane under the points ``pts``
    (n, 3), with the base's post down to it; after :func:`equal_axes`: a floor below the view
    is named in the legend, the post drawn to the view's bottom."""
    if robot.floor_z_m is None:
        return
    z = robot.floor_z_m
    bottom = ax.get_zlim()[0]
    if z < bottom:
        ax.plot([0, 0], [0, 0], [bottom, 0], color="k", lw=3,
                label=f"floor z = {z:g} m (below the view), base post")
        return
    lo, hi = pts[:, :2].min(0) - 0.1, pts[:, :2].max(0) + 0.1
    X, Y = np.meshgrid([lo[0], hi[0]], [lo[1], hi[1]])
    ax.plot_surface(X, Y, np.full_like(X, z), color="tan", alpha=0.25, linewidth=0)
    ax.plot([0, 0], [0, 0], [z, 0], color="k", lw=3, label=f"floor z = {z:g} m, base post")


def draw_masses(ax, robot: Robot, q, color):
    """The arm's point masses at q (robots with weight), sized by mass."""
    from ..model import statics

    if not robot.weighs:
        return
    p = statics.mass_positions(robot, np.asarray(q, float))
    m = np.array([float(x) for _, _, x in statics.mass_points(robot)])
    keep = m > 0
    ax.scatter(p[keep, 0], p[keep, 1], p[keep, 2], s=20 + 200 * m[keep] / m.max(),
               color=color, alpha=0.5, edgecolors="k", linewidths=0.5)
