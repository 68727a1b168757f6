"""The map job's result: per-point arrays on the grid and their summary."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.results import Result, jsonable
from ..core.status import Status
from .task import MapTask

#: Per-point arrays, in the order of the CSV's columns after the coordinates.
POINT_FIELDS = ("status", "pressure_kPa", "recommended_pressure_kPa", "payload_N",
                "active_limit", "branch", "motor_angles_rad")


@dataclass(frozen=True)
class MapResult(Result):
    """A capability map. ``status`` is "solved" when at least one point is; each point has its
    own status in ``point_status`` (the pose's or the payload's).

    Arrays have the grid's shape (nx, ny, nz); ``motor_angles_rad`` (nx, ny, nz, 3).
    ``pressure_kPa`` is the minimum pressure (min_pressure maps: also at points that need more
    than the robot's maximum, ``pressure_exceeded``) or the operating pressure (max_payload);
    ``payload_N`` and ``active_limit`` are the maximum payload and its limit (max_payload maps).
    NaN (JSON null) and "" where a point has no answer.
    """

    quantity: str
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    point_status: np.ndarray
    pressure_kPa: np.ndarray
    recommended_pressure_kPa: np.ndarray
    payload_N: np.ndarray
    active_limit: np.ndarray
    branch: np.ndarray
    motor_angles_rad: np.ndarray
    safety_factor: float
    load_N: np.ndarray
    wall_s: float
    workers: int
    #: max_payload: the unit direction the payload pulls along and the operating pressure,
    #: kPa (None for a min_pressure map).
    payload_direction: np.ndarray | None = None
    operating_pressure_kPa: float | None = None

    _json_skip = ("point_status", "pressure_kPa", "recommended_pressure_kPa", "payload_N",
                  "active_limit", "branch", "motor_angles_rad")

    @classmethod
    def from_records(cls, spec: MapTask, records, wall_s: float, workers: int,
                     payload=None) -> MapResult:
        """``payload``: (unit direction, operating pressure kPa) of a max_payload map."""
        shape = spec.shape
        cols = list(zip(*records))
        status = np.array(cols[0], dtype=object).reshape(shape)
        num = [np.array(c, float).reshape(shape) for c in cols[1:4]]
        limit = np.array(cols[4], dtype=object).reshape(shape)
        branch = np.array(cols[5], dtype=object).reshape(shape)
        motors = np.array(cols[6], float).reshape(shape + (3,))
        solved = int(np.sum(status == Status.SOLVED.value))
        xs, ys, zs = spec.grid()
        msg = (f"{spec.quantity} map of {status.size:,} points: {solved:,} solved, in"
               f" {wall_s:.1f} s on {workers} worker(s)")
        # no point solved: the points' own status when they all share one (e.g. every point
        # out of reach is an unreachable map), else not_converged
        kinds = set(status.ravel().tolist())
        overall = Status.SOLVED if solved else \
            Status(kinds.pop()) if len(kinds) == 1 else Status.NOT_CONVERGED
        return cls(overall, msg, spec.quantity, xs, ys,
                   zs, status, *num, limit, branch, motors, spec.safety_factor,
                   np.asarray(spec.load_N, float), wall_s, workers,
                   None if payload is None else np.asarray(payload[0], float),
                   None if payload is None else float(payload[1]))

    @property
    def shape(self):
        return self.point_status.shape

    @property
    def solved(self) -> np.ndarray:
        return self.point_status == Status.SOLVED.value

    def summary(self) -> dict:
        """Counts per status, the reachable fraction, the value ranges, the hardest point and
        the timing."""
        st = self.point_status
        counts = {str(s): int(n) for s, n in zip(*np.unique(st.astype(str), return_counts=True))}
        ok = self.solved
        out = {"quantity": self.quantity, "points": int(st.size), "counts": counts,
               "solved_fraction": float(ok.mean()) if st.size else 0.0,
               "reachable_fraction": float(np.mean(st != Status.UNREACHABLE.value)),
               "wall_s": self.wall_s, "points_per_s": st.size / self.wall_s if self.wall_s else None,
               "workers": self.workers}
        if self.quantity == "min_pressure":
            have = np.isfinite(self.pressure_kPa) & ((st == Status.SOLVED.value)
                                                     | (st == Status.PRESSURE_EXCEEDED.value))
            if have.any():
                p = np.where(have, self.pressure_kPa, -np.inf)
                i = np.unravel_index(int(np.argmax(p)), st.shape)
                out["min_pressure_kPa"] = [float(np.min(self.pressure_kPa[have])),
                                           float(np.max(self.pressure_kPa[have]))]
                out["hardest_point"] = {"target_m": self.point(i).tolist(),
                                        "min_pressure_kPa": float(p[i]), "status": st[i]}
        elif ok.any():
            pay = np.where(ok, self.payload_N, np.inf)
            i = np.unravel_index(int(np.argmin(pay)), st.shape)
            out["payload_N"] = [float(np.min(self.payload_N[ok])),
                                float(np.max(self.payload_N[ok]))]
            out["active_limits"] = {str(s): int(n) for s, n in
                                    zip(*np.unique(self.active_limit[ok].astype(str),
                                                   return_counts=True))}
            out["weakest_point"] = {"target_m": self.point(i).tolist(),
                                    "payload_N": float(pay[i]),
                                    "active_limit": self.active_limit[i]}
        return out

    def point(self, index) -> np.ndarray:
        i, j, k = index
        return np.array([self.x_m[i], self.y_m[j], self.z_m[k]])

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["summary"] = jsonable(self.summary())
        return out

    def csv_rows(self):
        """One row per point: indices, coordinates, then :data:`POINT_FIELDS`."""
        nx, ny, nz = self.shape
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    ix = (i, j, k)
                    yield [i, j, k, float(self.x_m[i]), float(self.y_m[j]), float(self.z_m[k]),
                           self.point_status[ix], float(self.pressure_kPa[ix]),
                           float(self.recommended_pressure_kPa[ix]), float(self.payload_N[ix]),
                           self.active_limit[ix], self.branch[ix],
                           *map(float, self.motor_angles_rad[ix])]

    def npz_arrays(self) -> dict:
        """The arrays for ``numpy.savez`` (strings as fixed-width unicode)."""
        return {"x_m": self.x_m, "y_m": self.y_m, "z_m": self.z_m,
                "status": self.point_status.astype(str),
                "pressure_kPa": self.pressure_kPa,
                "recommended_pressure_kPa": self.recommended_pressure_kPa,
                "payload_N": self.payload_N, "active_limit": self.active_limit.astype(str),
                "branch": self.branch.astype(str), "motor_angles_rad": self.motor_angles_rad,
                "quantity": np.array(self.quantity)}


CSV_HEADER = ("ix", "iy", "iz", "x_m", "y_m", "z_m", "status", "pressure_kPa",
              "recommended_pressure_kPa", "payload_N", "active_limit", "branch",
              "motor_yaw_rad", "motor_shoulder_rad", "motor_elbow_rad")
