"""``kind: pose``: one target under one load."""

from __future__ import annotations

from dataclasses import dataclass

from ..core.fields import Section


@dataclass(frozen=True)
class PoseTask:
    target_m: tuple[float, float, float]
    load_N: tuple[float, float, float]
    safety_factor: float = 1.0
    robust: bool = False

    def check_robot(self, robot):
        """(key, reason) when the task does not fit the robot, else None."""
        if self.robust and robot.stiffness_uncertainty is None:
            return "robust", "needs the robot's stiffness_uncertainty (the box to be robust to)"
        return None


def parse_pose(sec: Section) -> PoseTask:
    return PoseTask(
        target_m=sec.vector("target_m", 3),
        load_N=sec.vector("load_N", 3),
        safety_factor=sec.number("safety_factor", 1.0, minimum=1.0),
        robust=sec.flag("robust", False),
    )


POSE_KEYS = {"kind", "target_m", "load_N", "safety_factor", "robust"}
POSE_REQUIRED = {"kind", "target_m", "load_N"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("pose", POSE_KEYS, POSE_REQUIRED, parse_pose)
