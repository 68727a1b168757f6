"""``kind: map``: the minimum pressure or the maximum payload at every point of a grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.fields import Section
from ..payload.task import check_pressure, unit

QUANTITIES = ("min_pressure", "max_payload")
AXES = ("x_m", "y_m", "z_m")
#: The largest grid a map task may ask for (points).
MAX_POINTS = 2_000_000


#: Robot parameters a map's ``sweep:`` may vary (the robot block's shorthand keys: both links
#: alike), and the Link field each sets.
SWEEP_KEYS = {"link_length_m": "length_m", "hinge_offset_m": "hinge_offset_m",
              "radius_m": "radius_m", "wall_thickness_m": "wall_thickness_m",
              "spring_stiffness_Nm_per_rad": "stiffness_Nm_per_rad"}
#: The most values a sweep may take.
MAX_SWEEP = 100


@dataclass(frozen=True)
class MapTask:
    """A grid (start, stop, count per axis, m), what to map at every point and, optionally, a
    robot parameter swept over (start, stop, count) values (``sweep``: (key, values)).
    ``continuation``: neighbouring points warm-start each other (the global search runs where
    that breaks, see :mod:`inflarm_opt.capability.solve`); False runs every point's own
    global search."""

    quantity: str
    axes: tuple[tuple[float, float, int], ...]
    load_N: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_direction: tuple[float, float, float] | None = None
    pressure_kPa: float | None = None
    safety_factor: float = 1.0
    sweep: tuple | None = None
    continuation: bool = True

    def __post_init__(self):  # the API's grid, as a task file's (an axis of equal ends and
        # several points had solved every point that many times)
        from ..core.errors import TaskError

        for name, axis in zip(AXES, self.axes):
            a, b, n = axis
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
                raise TaskError(f"the count must be a whole number >= 1, got {n!r}",
                                key=f"grid.{name}")
            if (n == 1) != (a == b):
                raise TaskError(f"{int(n)} point(s) need start {'==' if n == 1 else '!='} stop,"
                                f" got {float(a)!r} and {float(b)!r}", key=f"grid.{name}")

    def check_robot(self, robot):
        """(key, reason) when the task does not fit the robot, else None: the pressure, and
        every robot of the sweep (built now, before any map runs)."""
        misfit = check_pressure(self, robot)
        if misfit is None and self.sweep is not None:
            from ..core.errors import TaskError
            from .solve import swept_robot

            key, values = self.sweep
            try:
                for v in values:
                    swept_robot(robot, key, v)
            except TaskError as e:
                return e.key.removeprefix("task."), e.reason
        return misfit

    def grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The grid's x, y and z values, m."""
        return tuple(np.linspace(a, b, n) for a, b, n in self.axes)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(n for _, _, n in self.axes)

    def points(self) -> np.ndarray:
        """Every grid point (n_points, 3), x slowest, z fastest (C order of the shape)."""
        xs, ys, zs = self.grid()
        X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def _axis(sec: Section, key: str):
    v = sec.data.get(key)
    if not isinstance(v, list) or len(v) != 3:
        raise sec.error(key, "must be [start, stop, count] (m, m, a whole number >= 1)")
    start = sec._check_number(v[0], key, 0, False, None, None, False)
    stop = sec._check_number(v[1], key, 1, False, None, None, False)
    count = sec._check_number(v[2], key, 2, False, 1, MAX_POINTS, True)
    if count == 1 and start != stop:
        raise sec.error(key, f"one point needs start == stop, got {float(start)!r} and"
                             f" {float(stop)!r}")
    if count > 1 and start == stop:  # (every point solved count times, the figure empty)
        raise sec.error(key, f"{int(count)} points need start != stop, got {float(start)!r}"
                             " twice (give a count of 1 for one value)")
    return float(start), float(stop), int(count)


def parse_map(sec: Section) -> MapTask:
    quantity = sec.string("quantity", QUANTITIES, "min_pressure")
    g = sec.section("grid", set(AXES), set(AXES))
    axes = tuple(_axis(g, k) for k in AXES)
    n = int(np.prod([c for _, _, c in axes]))
    if n > MAX_POINTS:
        raise sec.error("grid", f"has {n:,} points; a map may have at most {MAX_POINTS:,}")
    payload = quantity == "max_payload"
    for key in ("payload_direction", "pressure_kPa"):
        if key in sec.data and not payload:
            raise sec.error(key, "only for quantity: max_payload")
    sweep = None
    if "sweep" in sec.data:
        sw = sec.section("sweep", set(SWEEP_KEYS))
        if len(sw.data) != 1:
            raise sec.error("sweep", f"must vary exactly one of {', '.join(sorted(SWEEP_KEYS))},"
                                     f" got {len(sw.data)}")
        (key,) = sw.data
        v = sw.data[key]
        if not isinstance(v, list) or len(v) != 3:
            raise sw.error(key, "must be [start, stop, count]")
        a = sw._check_number(v[0], key, 0, True, None, None, False)
        b = sw._check_number(v[1], key, 1, True, None, None, False)
        n = sw._check_number(v[2], key, 2, False, 1, MAX_SWEEP, True)
        if n == 1 and a != b:  # as a grid axis: a count of 1 would keep the start alone
            raise sw.error(key, f"one value needs start == stop, got {float(a)!r} and {float(b)!r}")
        if n > 1 and a == b:  # (the same map made n times)
            raise sw.error(key, f"{int(n)} values need start != stop, got {float(a)!r} twice")
        sweep = (key, tuple(float(x) for x in np.linspace(a, b, n)))
    return MapTask(
        quantity=quantity, axes=axes, load_N=sec.vector("load_N", 3, (0.0, 0.0, 0.0)),
        payload_direction=unit(sec, "payload_direction", None),
        pressure_kPa=sec.number("pressure_kPa", None, positive=True),
        safety_factor=sec.number("safety_factor", 1.0, minimum=1.0), sweep=sweep,
        continuation=sec.flag("continuation", True))


MAP_KEYS = {"kind", "quantity", "grid", "load_N", "payload_direction", "pressure_kPa",
            "safety_factor", "sweep", "continuation"}
MAP_REQUIRED = {"kind", "grid"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("map", MAP_KEYS, MAP_REQUIRED, parse_map)
