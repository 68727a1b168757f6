"""The arm as data: link geometry, spring stiffness, pressure range, wrinkling criterion.

Lengths are in metres, stiffness in Nm/rad, pressures in kPa (the unit users and the article
use); the physics functions in :mod:`inflarm_opt.link` take pascals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import TaskError

#: M_w = c * p * r^3 for each named criterion (MODEL.md, "Wrinkling limit").
WRINKLING_COEFFICIENTS = {
    "article": math.pi**2 / 4.0,  # Wielgosz et al., the article's eq. 3
    "onset": math.pi / 2.0,
    "collapse": math.pi,
}

#: The article's prototype link (section 2 and Table 3).
PROTOTYPE_STIFFNESS_NM_PER_RAD = 172.71
PROTOTYPE_TESTED_PRESSURES_KPA = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


@dataclass(frozen=True)
class Link:
    """One inflatable link as a pseudo-rigid body with a two-spring virtual hinge.

    Attributes
    ----------
    length_m : float
        L, joint axis to the next joint axis (or to the end effector).
    hinge_offset_m : float
        l1, the joint-to-hinge segment; the hinge-to-tip segment is L - l1.
    radius_m, wall_thickness_m : float
        Tube radius r and fabric wall thickness t.
    stiffness_Nm_per_rad : tuple of 2 floats
        (out-of-plane, in-plane) spring stiffness: the springs at DH joints (3, 4) of link 1
        and (6, 7) of link 2.
    """

    length_m: float = 0.6
    hinge_offset_m: float = 0.03
    radius_m: float = 0.055
    wall_thickness_m: float = 0.0005
    stiffness_Nm_per_rad: tuple[float, float] = (
        PROTOTYPE_STIFFNESS_NM_PER_RAD,
        PROTOTYPE_STIFFNESS_NM_PER_RAD,
    )

    def __post_init__(self):
        for name in ("length_m", "hinge_offset_m", "radius_m", "wall_thickness_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise TaskError(f"must be a positive finite number, got {v!r}", key=name)
        if not self.hinge_offset_m < self.length_m:
            raise TaskError("must be inside the link (less than length_m)", key="hinge_offset_m")
        k = self.stiffness_Nm_per_rad
        k = (k, k) if isinstance(k, (int, float)) else tuple(float(x) for x in k)
        if len(k) != 2 or not all(math.isfinite(x) and x > 0 for x in k):
            raise TaskError("must be two positive finite numbers", key="stiffness_Nm_per_rad")
        object.__setattr__(self, "stiffness_Nm_per_rad", k)

    @property
    def tip_segment_m(self) -> float:
        """l2 = L - l1."""
        return self.length_m - self.hinge_offset_m


@dataclass(frozen=True)
class Robot:
    """The two-link inflatable arm.

    Attributes
    ----------
    links : tuple of 2 Link
    pressure_range_kPa : (float, float)
        Admissible inflation gauge pressures.
    tested_pressures_kPa : tuple of float, or None
        Pressures at which the links were characterized; the recommended pressure is the lowest
        of these that covers the requirement. None: the article's 10, 20, ..., 60 kPa that lie
        inside the pressure range.
    motor_limits_rad : tuple of 3 (lo, hi) pairs, or None
        Joint limits of the three motors (yaw, shoulder, elbow); None means unlimited.
    wrinkling_criterion : str
        A key of :data:`WRINKLING_COEFFICIENTS`.
    """

    links: tuple[Link, Link] = field(default_factory=lambda: (Link(), Link()))
    pressure_range_kPa: tuple[float, float] = (10.0, 60.0)
    tested_pressures_kPa: tuple[float, ...] | None = None
    motor_limits_rad: tuple[tuple[float, float], ...] | None = None
    wrinkling_criterion: str = "article"

    def __post_init__(self):
        if len(self.links) != 2:
            raise TaskError("the arm has exactly two links", key="links")
        lo, hi = (float(x) for x in self.pressure_range_kPa)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise TaskError("must be [low, high] with 0 <= low < high", key="pressure_range_kPa")
        object.__setattr__(self, "pressure_range_kPa", (lo, hi))
        tested = self.tested_pressures_kPa
        if tested is None:
            tested = tuple(x for x in PROTOTYPE_TESTED_PRESSURES_KPA if lo <= x <= hi)
        tested = tuple(sorted(float(x) for x in tested))
        if not all(math.isfinite(x) and x > 0 for x in tested):
            raise TaskError("must be positive finite numbers", key="tested_pressures_kPa")
        if not all(lo <= x <= hi for x in tested):
            raise TaskError("must lie inside pressure_range_kPa", key="tested_pressures_kPa")
        object.__setattr__(self, "tested_pressures_kPa", tested)
        if self.wrinkling_criterion not in WRINKLING_COEFFICIENTS:
            raise TaskError(f"must be one of {sorted(WRINKLING_COEFFICIENTS)}",
                            key="wrinkling_criterion")
        if self.motor_limits_rad is not None:
            lims = tuple((float(a), float(b)) for a, b in self.motor_limits_rad)
            if len(lims) != 3 or any(not a < b for a, b in lims):
                raise TaskError("must be three [low, high] pairs, low < high", key="motor_limits_rad")
            object.__setattr__(self, "motor_limits_rad", lims)

    @property
    def wrinkling_coefficient(self) -> float:
        return WRINKLING_COEFFICIENTS[self.wrinkling_criterion]

    @property
    def stiffness_vector(self) -> tuple[float, float, float, float]:
        """k for the spring joints (3, 4, 6, 7), Nm/rad."""
        return self.links[0].stiffness_Nm_per_rad + self.links[1].stiffness_Nm_per_rad

    @property
    def radii_m(self) -> tuple[float, float]:
        return (self.links[0].radius_m, self.links[1].radius_m)

    @property
    def reach_m(self) -> float:
        """Largest distance from the shoulder axis to the end effector."""
        return self.links[0].length_m + self.links[1].length_m

    def shape(self) -> Robot:
        """This robot with only what a built NLP depends on (geometry, stiffness, criterion).

        Pressure range, tested pressures and joint limits are solve-time bounds, so robots
        that differ only in those share one built solver (the result is hashable: a cache key).
        """
        return Robot(links=self.links, wrinkling_criterion=self.wrinkling_criterion)


def prototype() -> Robot:
    """The article's prototype: two identical 0.6 m links, k = 172.71 Nm/rad, 10-60 kPa."""
    return Robot()
