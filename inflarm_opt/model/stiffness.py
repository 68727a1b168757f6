"""Measured stiffness: a link's k as a function of the inflation pressure, k(p).

The article measures k at six pressures and then uses their mean. A :class:`StiffnessTable`
keeps the measurements instead: rows (p_i, k_i, sigma_i), interpolated between the rows and
constant outside them, either piecewise linear (``linear``) or by a monotone C1 cubic
(``smooth``: Fritsch-Carlson slopes, so the curve never overshoots the measurements).

A robot with a table has no single k: every job asks for the robot at a pressure
(:meth:`inflarm_opt.model.robot.Robot.at_pressure`), which is the same robot with each link's
springs at k(p). That keeps one kinematics and one statics for every job: the coupling of the
pressure into the deflection is handled where a job's pressure is an unknown (the pose's and
the trajectory's minimum pressure: the pressure that needs the links' moments at k(p) itself).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import TaskError, is_real

#: Plausible spring stiffness, Nm/rad (a spring's k, a table's rows, a spread's range).
STIFFNESS_BOUNDS_NM_PER_RAD = (1e-3, 1e7)

#: How a table is read between its rows.
INTERPOLATIONS = ("linear", "smooth")
#: Rows a table may have: the minimum pressure's scan solves the arm at every row's pressure
#: (each one a Newton solve of the pose, a path solve of the trajectory), so the rows bound a
#: job's cost (a fuzzed 10,000-row table had taken 3.5 min for one pose). A bench gives a
#: handful (the article's: 6).
MAX_TABLE_ROWS = 200


@dataclass(frozen=True)
class StiffnessTable:
    """Measured stiffness of one link at several pressures.

    Attributes
    ----------
    pressure_kPa : tuple of float
        The tested pressures, strictly increasing, kPa.
    k_Nm_per_rad : tuple of (out-of-plane, in-plane) pairs
        The stiffness measured at each pressure, Nm/rad (one number in a file: both springs).
    sigma_k_Nm_per_rad : tuple of float or None
        The standard error of each k, Nm/rad (None: not given).

    Examples
    --------
    >>> from inflarm_opt.model.stiffness import StiffnessTable
    >>> t = StiffnessTable((10.0, 20.0), ((182.56, 182.56), (187.30, 187.30)))
    >>> t.k_at(15.0, "linear").tolist(), t.k_at(5.0, "linear").tolist()
    ([184.93, 184.93], [182.56, 182.56])
    """

    pressure_kPa: tuple[float, ...]
    k_Nm_per_rad: tuple[tuple[float, float], ...]
    sigma_k_Nm_per_rad: tuple[float, ...] | None = None

    def __post_init__(self):
        if not all(is_real(x) for x in self.pressure_kPa):
            raise TaskError("pressures must be positive finite numbers, kPa",
                            key="stiffness_table")
        p = tuple(float(x) for x in self.pressure_kPa)
        if not p:
            raise TaskError("must have at least one row", key="stiffness_table")
        if len(p) > MAX_TABLE_ROWS:
            raise TaskError(too_many_rows(len(p)), key="stiffness_table")
        if not all(math.isfinite(x) and x > 0 for x in p):
            raise TaskError("pressures must be positive finite numbers, kPa",
                            key="stiffness_table")
        from .robot import PRESSURE_BOUNDS_KPA  # (robot imports this module)

        if max(p) > PRESSURE_BOUNDS_KPA[1]:
            raise TaskError(f"pressures must stay below {PRESSURE_BOUNDS_KPA[1]:g} kPa, got"
                            f" {max(p):g}", key="stiffness_table")
        if any(b <= a for a, b in zip(p, p[1:])):
            raise TaskError("pressures must be strictly increasing", key="stiffness_table")
        k = []
        for i, row in enumerate(self.k_Nm_per_rad):
            try:
                pair = (row, row) if is_real(row) else tuple(row)
            except TypeError:  # (a bool, or another thing that is no k)
                pair = ()
            if len(pair) != 2 or not all(is_real(v) and math.isfinite(v) and v > 0
                                         for v in pair):
                raise TaskError("every k must be a positive number (or an [out-of-plane,"
                                " in-plane] pair), Nm/rad", key="stiffness_table")
            lo, hi = STIFFNESS_BOUNDS_NM_PER_RAD
            if not all(lo <= v <= hi for v in pair):
                got = f"{pair[0]:g}" if pair[0] == pair[1] else f"[{pair[0]:g}, {pair[1]:g}]"
                raise TaskError(f"row {i}: k must be between {lo:g} and {hi:g} Nm/rad, got"
                                f" {got}", key="stiffness_table")
            k.append(tuple(float(v) for v in pair))
        if len(k) != len(p):
            raise TaskError("needs one k per pressure", key="stiffness_table")
        object.__setattr__(self, "pressure_kPa", p)
        object.__setattr__(self, "k_Nm_per_rad", tuple(k))
        if self.sigma_k_Nm_per_rad is not None:
            if not all(is_real(x) for x in self.sigma_k_Nm_per_rad):
                raise TaskError("needs one sigma_k >= 0 per pressure (or none)",
                                key="stiffness_table")
            s = tuple(float(x) for x in self.sigma_k_Nm_per_rad)
            if len(s) != len(p) or not all(math.isfinite(x) and x >= 0 for x in s):
                raise TaskError("needs one sigma_k >= 0 per pressure (or none)",
                                key="stiffness_table")
            object.__setattr__(self, "sigma_k_Nm_per_rad", s)
        # the rows as arrays once (k_at runs at every pressure a coupling tries)
        object.__setattr__(self, "_p", np.array(p))
        object.__setattr__(self, "_k", np.array(k))
        object.__setattr__(self, "_constant", len(set(k)) == 1)
        object.__setattr__(self, "_m", np.column_stack([  # the smooth interpolant's slopes,
            pchip_slopes(self._p, self._k[:, j]) for j in range(2)])  # once (a 200-row
            if len(p) > 1 else np.zeros((1, 2)))  # table's spread check had taken 7.6 s)

    @property
    def mean_Nm_per_rad(self) -> tuple[float, float]:
        """The rows' mean k per spring (the article's k_bar), Nm/rad."""
        k = np.array(self.k_Nm_per_rad)
        return tuple(float(v) for v in k.mean(axis=0))

    @property
    def constant(self) -> bool:
        """Every row the same k: k(p) does not depend on the pressure."""
        return self._constant

    def sigma_at(self, pressure_kPa: float) -> float | None:
        """sigma_k at one pressure (linear between rows, constant outside), Nm/rad; None when
        the table has none."""
        if self.sigma_k_Nm_per_rad is None:
            return None
        return float(np.interp(float(pressure_kPa), self.pressure_kPa, self.sigma_k_Nm_per_rad))

    def k_at(self, pressure_kPa: float, interpolation: str = "linear") -> np.ndarray:
        """(out-of-plane, in-plane) k at one pressure, Nm/rad (constant outside the rows)."""
        if interpolation not in INTERPOLATIONS:
            raise TaskError(f"must be one of {', '.join(INTERPOLATIONS)}, got"
                            f" {interpolation!r}", key="stiffness_interpolation")
        p, k = self._p, self._k
        x = float(pressure_kPa)
        if len(p) == 1 or self.constant:
            return k[0].copy()
        if x <= p[0]:
            return k[0].copy()
        if x >= p[-1]:
            return k[-1].copy()
        if interpolation == "linear":
            return np.array([np.interp(x, p, k[:, j]) for j in range(2)])
        return np.array([_pchip(p, k[:, j], x, self._m[:, j]) for j in range(2)])


def too_many_rows(n: int) -> str:
    return (f"has {n:,} rows, at most {MAX_TABLE_ROWS} (the minimum pressure is scanned at"
            " every row's pressure)")


#: A sigma's box is the nominal k +- this many sigmas.
BOX_SIGMAS = 3.0


@dataclass(frozen=True)
class StiffnessUncertainty:
    """The spread of every spring's k (one of the three ways to give it).

    Attributes
    ----------
    sigma_Nm_per_rad : float, optional
        One standard deviation of every spring's k, Nm/rad; the box is k +- 3 sigma.
    range_Nm_per_rad : (low, high), optional
        The box every spring's k lies in, Nm/rad (its sigma: that of a uniform spread,
        (high - low) / sqrt(12)).
    from_table : bool
        The links' stiffness tables' sigma_k at the pressure (interpolated linearly between
        the rows, constant outside them, whatever k's interpolation); the box is k +- 3 sigma.

    Examples
    --------
    >>> from inflarm_opt.model.stiffness import StiffnessUncertainty
    >>> u = StiffnessUncertainty(range_Nm_per_rad=(155.89, 187.30))
    >>> lo, hi, sigma = u.box([172.71] * 4)
    >>> lo.tolist()[0], hi.tolist()[0], round(float(sigma[0]), 3)
    (155.89, 187.3, 9.067)
    """

    sigma_Nm_per_rad: float | None = None
    range_Nm_per_rad: tuple[float, float] | None = None
    from_table: bool = False
    #: Per spring (what ``from_table`` becomes once a pressure is chosen), Nm/rad.
    sigmas_Nm_per_rad: tuple[float, ...] | None = None

    def __post_init__(self):
        given = [self.sigma_Nm_per_rad is not None, self.range_Nm_per_rad is not None,
                 bool(self.from_table), self.sigmas_Nm_per_rad is not None]
        if sum(given) != 1:
            raise TaskError("give exactly one of sigma_Nm_per_rad, range_Nm_per_rad and"
                            " from_table", key="stiffness_uncertainty")
        if self.sigma_Nm_per_rad is not None:
            s = self.sigma_Nm_per_rad
            if isinstance(s, bool) or not isinstance(s, (int, float)) or not (
                    math.isfinite(s) and s > 0):
                raise TaskError("must be a positive number, Nm/rad",
                                key="stiffness_uncertainty.sigma_Nm_per_rad")
            object.__setattr__(self, "sigma_Nm_per_rad", float(s))
        if self.range_Nm_per_rad is not None:
            r = tuple(float(v) for v in self.range_Nm_per_rad)
            if len(r) != 2 or not (0 < r[0] < r[1] and math.isfinite(r[1])):
                raise TaskError("must be [low, high] with 0 < low < high, Nm/rad",
                                key="stiffness_uncertainty.range_Nm_per_rad")
            lo, hi = STIFFNESS_BOUNDS_NM_PER_RAD
            if not (lo <= r[0] and r[1] <= hi):
                raise TaskError(f"must lie between {lo:g} and {hi:g} Nm/rad, got {list(r)}",
                                key="stiffness_uncertainty.range_Nm_per_rad")
            object.__setattr__(self, "range_Nm_per_rad", r)
        if self.sigmas_Nm_per_rad is not None:  # (the API's: a negative one had inverted the
            v = self.sigmas_Nm_per_rad  # box and crashed IPOPT)
            if not isinstance(v, (list, tuple, np.ndarray)) or not all(
                    is_real(x) and math.isfinite(x) and x >= 0 for x in np.ravel(v)):
                raise TaskError("must be one number >= 0 per spring, Nm/rad (a table's"
                                " sigma_k at a pressure: 0 where it is exact)",
                                key="stiffness_uncertainty.sigmas_Nm_per_rad")
            object.__setattr__(self, "sigmas_Nm_per_rad", tuple(float(x) for x in np.ravel(v)))

    def box(self, k_nominal, sigma_table=None):
        """(low (n,), high (n,), sigma (n,)) of each spring's k around ``k_nominal`` (n,),
        Nm/rad; ``sigma_table`` (n,): the tables' sigma_k at the pressure (``from_table``)."""
        k = np.asarray(k_nominal, float)
        if self.range_Nm_per_rad is not None:
            a, b = self.range_Nm_per_rad
            return np.full_like(k, a), np.full_like(k, b), np.full_like(k, (b - a) / 12**0.5)
        if self.sigmas_Nm_per_rad is not None:
            sigma = np.asarray(self.sigmas_Nm_per_rad, float)
        elif self.from_table:
            if sigma_table is None:
                raise TaskError("from_table needs the links' stiffness tables with"
                                " sigma_k_Nm_per_rad", key="stiffness_uncertainty.from_table")
            sigma = np.asarray(sigma_table, float)
        else:
            sigma = np.full_like(k, self.sigma_Nm_per_rad)
        lo = np.maximum(k - BOX_SIGMAS * sigma, 1e-3)
        return lo, k + BOX_SIGMAS * sigma, sigma



def pchip_slopes(x, y) -> np.ndarray:
    """The monotone cubic Hermite interpolant's slopes at the rows (Fritsch-Carlson: the
    weighted harmonic mean of the neighbouring secants, 0 at a local extremum)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    h = np.diff(x)
    d = np.diff(y) / h
    n = len(x)
    m = np.zeros(n)
    m[0], m[-1] = d[0], d[-1]
    for i in range(1, n - 1):
        if d[i - 1] * d[i] > 0:
            w1, w2 = 2 * h[i] + h[i - 1], h[i] + 2 * h[i - 1]
            m[i] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i])
    return m


def _pchip(x, y, t: float, m=None) -> float:
    """Monotone piecewise cubic Hermite interpolation (Fritsch-Carlson) at t, x[0] < t < x[-1]
    (``m``: the slopes at the rows, computed when not given)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = pchip_slopes(x, y) if m is None else m
    n = len(x)
    i = int(np.clip(np.searchsorted(x, t) - 1, 0, n - 2))
    h = x[1:] - x[:-1]
    s = (t - x[i]) / h[i]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return float(h00 * y[i] + h10 * h[i] * m[i] + h01 * y[i + 1] + h11 * h[i] * m[i + 1])


__all__ = ["BOX_SIGMAS", "INTERPOLATIONS", "StiffnessTable", "StiffnessUncertainty",
           "pchip_slopes"]
