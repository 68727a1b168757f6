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


def equal_axes(ax, pts):
    """A cube around the points ``pts`` (n, 3), labelled in metres."""
    c = (pts.max(0) + pts.min(0)) / 2
    r = max((pts.max(0) - pts.min(0)).max() / 2, 0.1)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def load_arrow(ax, at, load, scale):
    """The EE load as an arrow of length ``scale`` (m) at ``at``."""
    f = np.asarray(load, float)
    n = np.linalg.norm(f)
    if n > 0:
        d = f / n * scale
        ax.quiver(at[0], at[1], at[2], d[0], d[1], d[2], color="crimson",
                  label=f"load {n:.1f} N")
