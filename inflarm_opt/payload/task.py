"""``kind: payload``: the largest load along a direction the arm holds on one target."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.fields import Section

#: The default payload direction: straight down (a weight), in the base frame; None in a spec
#: means along the robot's gravity when it has one (:attr:`Robot.down`), else this.
DOWN = (0.0, 0.0, -1.0)


def check_pressure(spec, robot) -> tuple[str, str] | None:
    """(key, reason) when a task's operating pressure is outside the robot's range."""
    p = getattr(spec, "pressure_kPa", None)
    why = None if p is None else robot.pressure_misfit(p)
    return None if why is None else ("pressure_kPa", why)


@dataclass(frozen=True)
class PayloadTask:
    target_m: tuple[float, float, float]
    payload_direction: tuple[float, float, float] | None = None
    load_N: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pressure_kPa: float | None = None
    safety_factor: float = 1.0

    def check_robot(self, robot):
        """(key, reason) when the task does not fit the robot, else None."""
        return check_pressure(self, robot)


def unit(sec: Section, key: str, default):
    """A nonzero 3-vector from ``sec``, scaled to unit length."""
    v = sec.vector(key, 3, default)
    if v is None:
        return None
    n = math.hypot(*v)  # scaled: a tiny direction does not underflow to zero
    if not n > 0:
        raise sec.error(key, "must be a nonzero direction")
    return tuple(x / n for x in v)


def parse_payload(sec: Section) -> PayloadTask:
    return PayloadTask(
        target_m=sec.vector("target_m", 3),
        payload_direction=unit(sec, "payload_direction", None),
        load_N=sec.vector("load_N", 3, (0.0, 0.0, 0.0)),
        pressure_kPa=sec.number("pressure_kPa", None, positive=True),
        safety_factor=sec.number("safety_factor", 1.0, minimum=1.0),
    )


PAYLOAD_KEYS = {"kind", "target_m", "payload_direction", "load_N", "pressure_kPa",
                "safety_factor"}
PAYLOAD_REQUIRED = {"kind", "target_m"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("payload", PAYLOAD_KEYS, PAYLOAD_REQUIRED, parse_payload)
