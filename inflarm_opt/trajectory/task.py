"""``kind: trajectory``: an end-effector path sampled into targets, with a load per sample.

The path is a straight line (``start_m`` and ``end_m``) or a polyline (``waypoints_m``),
resampled at equal arc-length steps. The sample count is ``samples``, or follows from
``speed_m_per_s`` and ``dt_s``: ceil(length / (speed dt)) + 1 samples, so that no step is
longer than speed * dt. With a speed each sample has a time: i dt_s with ``dt_s`` (the speed
actually used is then length / ((N - 1) dt_s), at most the one asked for), else its arc length
over the speed (``samples`` with ``speed_m_per_s``). The load is ``load_N`` (constant) or
``loads_N`` (one per sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.fields import Section

#: Largest sample count a task may ask for (the NLP has 7 N + 1 variables).
MAX_SAMPLES = 5000


@dataclass(frozen=True)
class TrajectoryTask:
    """A parsed trajectory task.

    Attributes
    ----------
    targets_m : (N, 3) array, EE targets along the path, m.
    loads_N : (N, 3) array, force on the EE at each sample, N.
    waypoints_m : (K, 3) array, the path's corners (start and end for a line), m.
    safety_factor : float
    dt_s : float or None, time between samples when the task gave a speed and dt_s.
    speed_m_per_s : float or None, the speed the task asked for.
    times_s : (N,) array or None, each sample's time from the start: i dt_s with dt_s, else
        its arc length over the speed; None without a speed.
    """

    targets_m: np.ndarray
    loads_N: np.ndarray
    waypoints_m: np.ndarray
    safety_factor: float = 1.0
    dt_s: float | None = None
    max_motor_step_deg: float | None = None
    speed_m_per_s: float | None = None
    times_s: np.ndarray | None = None

    @property
    def samples(self) -> int:
        return len(self.targets_m)

    @property
    def length_m(self) -> float:
        return path_length(self.waypoints_m)


def path_length(waypoints) -> float:
    """Length of a polyline (K, 3), m."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(waypoints, float), axis=0), axis=1)))


def resample_polyline(waypoints, samples: int) -> np.ndarray:
    """``samples`` points at equal arc-length steps along a polyline (K, 3), ends included."""
    w = np.asarray(waypoints, float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(w, axis=0), axis=1))])
    keep = np.concatenate([[True], np.diff(s) > 0])  # repeated corners add nothing
    s, w = s[keep], w[keep]
    u = np.linspace(0.0, s[-1], samples)
    return np.column_stack([np.interp(u, s, w[:, k]) for k in range(3)])


def _points(sec: Section, key: str) -> np.ndarray:
    """A list of [x, y, z] rows; errors name the row, e.g. ``task.waypoints_m[2]``."""
    return np.array(sec.rows(key, 3, min_rows=2), dtype=float)


def _path(sec: Section) -> tuple[np.ndarray, str]:
    """Waypoints (K, 3) and the key that gave them."""
    line = sec.has("start_m") or sec.has("end_m")
    if line and sec.has("waypoints_m"):
        raise sec.error("waypoints_m", "give either start_m and end_m or waypoints_m, not both")
    if not line and not sec.has("waypoints_m"):
        raise sec.error("start_m", "missing: give start_m and end_m (a line) or waypoints_m")
    if line:
        w, key = np.array([sec.vector("start_m", 3), sec.vector("end_m", 3)]), "end_m"
    else:
        w, key = _points(sec, "waypoints_m"), "waypoints_m"
    if not path_length(w) > 0:
        raise sec.error(key, "the path has zero length")
    return w, key


def _sample_count(sec: Section, length_m: float) -> tuple[int, float | None]:
    if sec.has("samples") and sec.has("dt_s") and sec.has("speed_m_per_s"):
        raise sec.error("speed_m_per_s", "give either samples or speed_m_per_s with dt_s (or"
                                         " samples with speed_m_per_s alone: the time from the"
                                         " arc length)")
    if sec.has("dt_s") and not sec.has("speed_m_per_s"):
        raise sec.error("dt_s", "dt_s needs speed_m_per_s")
    if sec.has("samples"):
        return sec.number("samples", minimum=2, maximum=MAX_SAMPLES, integer=True), None
    if sec.has("speed_m_per_s"):
        v = sec.number("speed_m_per_s", positive=True)
        dt = sec.number("dt_s", positive=True)
        steps = length_m / (v * dt) if v * dt > 0 else math.inf
        n = max(2, math.ceil(steps - 1e-9) + 1) if math.isfinite(steps) else math.inf
        if not n <= MAX_SAMPLES:  # (4999.5 steps are 5001 samples: the count, not the steps)
            raise sec.error("dt_s", f"speed_m_per_s * dt_s = {v * dt:.3g} m per step gives more"
                                    f" than {MAX_SAMPLES} samples on a {length_m:.4g} m path")
        return n, dt
    if not sec.has("samples"):
        raise sec.error("samples", "missing: give samples or speed_m_per_s with dt_s")
    return sec.number("samples", minimum=2, maximum=MAX_SAMPLES, integer=True), None


def _loads(sec: Section, n: int) -> np.ndarray:
    if sec.has("load_N") and sec.has("loads_N"):
        raise sec.error("loads_N", "give either load_N (constant) or loads_N (per sample)")
    if sec.has("load_N"):
        return np.tile(sec.vector("load_N", 3), (n, 1))
    if not sec.has("loads_N"):
        raise sec.error("load_N", "missing: give load_N or loads_N")
    rows = sec.data["loads_N"]
    if not isinstance(rows, list) or len(rows) != n:
        got = f"{len(rows)} entries" if isinstance(rows, list) else type(rows).__name__
        raise sec.error("loads_N", f"must have one [fx, fy, fz] per sample ({n}), got {got}")
    return _points(sec, "loads_N")


def sample_times(waypoints, n: int, speed_m_per_s: float | None, dt_s: float | None):
    """Each of the n samples' time from the start, s: i dt_s with a dt_s, else the sample's
    arc length over the speed; None without a speed."""
    if speed_m_per_s is None:
        return None
    if dt_s is not None:
        return np.arange(n) * dt_s
    return np.linspace(0.0, path_length(waypoints), n) / speed_m_per_s


def parse_trajectory(sec: Section) -> TrajectoryTask:
    waypoints, _ = _path(sec)
    n, dt = _sample_count(sec, path_length(waypoints))
    speed = sec.number("speed_m_per_s", positive=True) if sec.has("speed_m_per_s") else None
    return TrajectoryTask(
        targets_m=resample_polyline(waypoints, n),
        loads_N=_loads(sec, n),
        waypoints_m=waypoints,
        safety_factor=sec.number("safety_factor", 1.0, minimum=1.0),
        dt_s=dt,
        max_motor_step_deg=(sec.number("max_motor_step_deg", positive=True, maximum=360.0)
                            if sec.has("max_motor_step_deg") else None),
        speed_m_per_s=speed, times_s=sample_times(waypoints, n, speed, dt),
    )


TRAJECTORY_KEYS = {"kind", "start_m", "end_m", "waypoints_m", "samples", "speed_m_per_s", "dt_s",
                   "load_N", "loads_N", "safety_factor", "max_motor_step_deg"}

#: Registration read by :mod:`inflarm_opt.core.tasks`: (kind, allowed keys, required keys, parser).
KIND = ("trajectory", TRAJECTORY_KEYS, {"kind"}, parse_trajectory)
