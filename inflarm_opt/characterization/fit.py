"""Bench characterization of one link: points in, k, sigma_k, M_max, M_w and E out.

The article's pipeline (sections 3-4; docs/model.md, section 7): a link clamped as a
cantilever at constant pressure is pushed by a probe at h from the clamp. Small angles give
theta = v/(h - l1) and tau = F (h - l1). Per pressure, a least-squares line of tau over theta
on the points of the linear range gives k and its standard error sigma_k (the points with
|tau| < M_w(p) at smaller angles than the first that reaches it, then those the line does not put
past M_w by more than 3 times its scatter, in rounds); the mean torque of the other points gives
the saturation torque M_max. The mean stiffness k_bar over the
pressures gives the fabric's Young's modulus E(p) through the inflatable-beam law (eq. 1).

The fit goes through the origin by default: the test starts from the rest position, where
angle and torque are both zero, so tau = k theta has no offset. With the link's weight along
the probe (``weight_torque_Nm`` W > 0) the hinge already holds W at that rest angle: the torques
are the hinge's, the probe's plus W (they decide which points are below M_w and give M_max),
and the line goes through (0, W), tau = W + k theta. ``fit="intercept"`` fits
tau = k theta + tau_0 instead (for a rig with a force offset); sigma_k is then the slope's
standard error with n - 2 degrees of freedom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import InfeasibleTask, TaskError, as_float, as_floats
from ..core.status import Status
from ..model.link import (
    SHEAR_COEFFICIENT_THIN_TUBE,
    probe_compliance_m_per_N,
    wrinkling_moment_kPa,
    young_modulus_from_stiffness,
)
from ..model.robot import WRINKLING_COEFFICIENTS
from .result import Characterization, PressureEntry

#: The article gives no Poisson ratio for its PVC-coated fabric; this is the one we state.
DEFAULT_POISSON_RATIO = 0.3
FIT_ORIGIN, FIT_INTERCEPT = "origin", "intercept"
FITS = (FIT_ORIGIN, FIT_INTERCEPT)
#: Status strings of a characterization: from bench points, or from a published table.
FITTED, REFERENCE = Status.FITTED, Status.REFERENCE


class CharacterizationError(TaskError):
    """The bench data cannot be characterized (too few points below M_w at a pressure...)."""


@dataclass(frozen=True)
class BenchSetup:
    """Geometry and assumptions of the cantilever test.

    Attributes
    ----------
    probe_distance_m : float
        h, clamp to probe axis.
    hinge_offset_m : float
        l1, clamp to the PRBM hinge (where the first wrinkle forms).
    radius_m, wall_thickness_m : float
        Tube radius r and wall thickness t (thin wall: I = pi r^3 t, S = 2 pi r t).
    poisson_ratio : float
        nu, for G = E / (2 (1 + nu)) in eq. 1.
    shear_coefficient : float
        j of eq. 1 (0.5 for thin circular tubes).
    wrinkling_criterion : str
        A key of :data:`inflarm_opt.model.robot.WRINKLING_COEFFICIENTS`, for M_w(p).
    fit : str
        ``"origin"`` (tau = k theta) or ``"intercept"`` (tau = k theta + tau_0).
    """

    probe_distance_m: float = 0.5
    hinge_offset_m: float = 0.03
    radius_m: float = 0.055
    wall_thickness_m: float = 0.0005
    poisson_ratio: float = DEFAULT_POISSON_RATIO
    shear_coefficient: float = SHEAR_COEFFICIENT_THIN_TUBE
    wrinkling_criterion: str = "article"
    fit: str = FIT_ORIGIN

    def __post_init__(self):
        for name in ("probe_distance_m", "hinge_offset_m", "radius_m", "wall_thickness_m",
                     "shear_coefficient"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise TaskError(f"{name} must be a positive finite number, got {v!r}")
        if not self.probe_distance_m > self.hinge_offset_m:
            raise TaskError("probe_distance_m must be larger than hinge_offset_m")
        if not -1 < self.poisson_ratio <= 0.5:
            raise TaskError(f"poisson_ratio must be in (-1, 0.5], got {self.poisson_ratio}")
        if self.wrinkling_criterion not in WRINKLING_COEFFICIENTS:
            raise TaskError(f"wrinkling_criterion must be one of {sorted(WRINKLING_COEFFICIENTS)}")
        if self.fit not in FITS:
            raise TaskError(f"fit must be one of {FITS}, got {self.fit!r}")

    @property
    def lever_arm_m(self) -> float:
        """h - l1: hinge to probe."""
        return self.probe_distance_m - self.hinge_offset_m

    def wrinkling_moment_Nm(self, pressure_kPa) -> float:
        return float(wrinkling_moment_kPa(pressure_kPa, self.radius_m, self.wrinkling_criterion))

    def young_modulus_MPa(self, stiffness_Nm_per_rad, pressure_kPa) -> float:
        """E at which the eq.-1 beam shows ``stiffness_Nm_per_rad`` on this bench, MPa."""
        return young_modulus_from_stiffness(
            stiffness_Nm_per_rad, pressure_kPa * 1e3, self.radius_m, self.wall_thickness_m,
            self.probe_distance_m, self.hinge_offset_m, self.poisson_ratio,
            self.shear_coefficient) / 1e6

    def assumptions(self) -> dict:
        """What the numbers rest on, for the JSON output and the printed table."""
        return {
            "small_angle": "theta = v / (h - l1), tau = F (h - l1)",
            "fit": ("tau = k theta (through the origin)" if self.fit == FIT_ORIGIN
                    else "tau = k theta + tau_0 (with intercept)"),
            "fit_points": "the linear range for k (tau < M_w(p), below the first angle that"
                          " reaches it, less the points the line puts past M_w); the others"
                          " for M_max (their mean)",
            "young_modulus": "E(p) such that eq. 1 with x = l = h gives"
                             " (h - l1)^2 F / v(h) = k_bar",
            "second_moment_of_area": "thin wall, I = pi r^3 t, S = 2 pi r t",
            "probe_distance_m": self.probe_distance_m,
            "hinge_offset_m": self.hinge_offset_m,
            "radius_m": self.radius_m,
            "wall_thickness_m": self.wall_thickness_m,
            "poisson_ratio": self.poisson_ratio,
            "shear_coefficient": self.shear_coefficient,
            "wrinkling_criterion": self.wrinkling_criterion,
        }


#: A pressure's fitted stiffness must exceed this many of its own standard deviations: a
#: slope within them of zero is the data's scatter, not a spring.
MIN_SLOPE_SIGMAS = 3.0


def to_angle_torque(displacement_m, force_N, lever_arm_m):
    """Small-angle bench relations: theta = v/(h - l1) [rad], tau = F (h - l1) [Nm]."""
    return (np.asarray(displacement_m, float) / lever_arm_m,
            np.asarray(force_N, float) * lever_arm_m)


def to_displacement_force(angle_rad, torque_Nm, lever_arm_m):
    """Inverse of :func:`to_angle_torque`: (v [m], F [N])."""
    return (np.asarray(angle_rad, float) * lever_arm_m,
            np.asarray(torque_Nm, float) / lever_arm_m)


@dataclass(frozen=True)
class LineFit:
    """Least-squares line tau = slope theta + intercept, with the slope's standard error."""

    slope: float
    sigma_slope: float
    intercept: float
    n_points: int


def fit_line(x, y, through_origin: bool = True) -> LineFit:
    """Ordinary least squares of y over x; sigma_slope = s / sqrt(Sxx), s^2 = SSR / dof.

    Raises
    ------
    ValueError
        With fewer than 2 points (3 with an intercept), or when all x are equal.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n, need = x.size, 2 if through_origin else 3
    if n < need:
        raise TaskError(f"{n} point(s), the fit needs at least {need}")
    xc, yc = (x, y) if through_origin else (x - x.mean(), y - y.mean())
    sxx = float(xc @ xc)
    if not sxx > 0 or np.ptp(x) == 0:  # (through the origin too: one angle repeated is one
        # point, whose exact line would claim sigma 0)
        raise TaskError("all points have the same angle")
    slope = float(xc @ yc) / sxx
    intercept = 0.0 if through_origin else float(y.mean() - slope * x.mean())
    r = y - slope * x - intercept
    s2 = float(r @ r) / (n - (1 if through_origin else 2))
    return LineFit(slope, math.sqrt(s2 / sxx), intercept, n)


def _message(status, entries, k_bar) -> str:
    what = "fitted to bench points" if status == FITTED else "from a published table"
    return (f"k_bar = {k_bar:.2f} Nm/rad {what} at {len(entries)} pressure(s),"
            f" {min(e.pressure_kPa for e in entries):g}-{max(e.pressure_kPa for e in entries):g} kPa")


def _k_stats(k) -> tuple[float, float | None]:
    k = np.asarray(k, float)
    return float(k.mean()), (float(k.std(ddof=1)) if k.size > 1 else None)


def _with_modulus(setup: BenchSetup, entries, k_bar: float):
    """Fill E_MPa of every entry from k_bar; InfeasibleTask when eq. 1 cannot give k_bar."""
    out = []
    for e in entries:
        try:
            E = setup.young_modulus_MPa(k_bar, e.pressure_kPa)
        except ValueError as err:
            raise InfeasibleTask(str(err), status=str(Status.NO_YOUNG_MODULUS)) from None
        out.append(replace(e, E_MPa=E))
    return tuple(out)


#: Rounds of the linear range's fit: each drops the points below M_w that the line puts past it.
LINEAR_ROUNDS = 10


def _check_relation(theta, tau, pressure_kPa):
    """Through the origin a torque with no relation to the angle still gives a positive
    slope (a constant 2 Nm: k = 73 +- 6 Nm/rad): refused when a line with an intercept finds
    no slope beyond the scatter but an intercept beyond it (the data are a constant torque,
    not a spring)."""
    if theta.size < 3:
        return
    try:
        free = fit_line(theta, tau, through_origin=False)
    except ValueError:
        return
    x = theta - theta.mean()
    n = theta.size
    s = free.sigma_slope * math.sqrt(float(x @ x))  # the residuals' standard deviation
    sigma_b = s * math.sqrt(1.0 / n + theta.mean() ** 2 / float(x @ x))
    if not abs(free.slope) > MIN_SLOPE_SIGMAS * free.sigma_slope and \
            abs(free.intercept) > MIN_SLOPE_SIGMAS * sigma_b:
        raise CharacterizationError(
            f"the torque does not grow with the angle: a line with an intercept gives"
            f" {free.slope:.4g} +- {free.sigma_slope:.3g} Nm/rad and {free.intercept:.4g} Nm at"
            f" zero angle (a constant torque, not a spring through the origin; check the data,"
            f" its units and the linear range)", key=f"pressure {pressure_kPa:g} kPa")


def fit_pressure(setup: BenchSetup, pressure_kPa: float, angle_rad, torque_Nm,
                 weight_torque_Nm: float = 0.0) -> PressureEntry:
    """Table-3 row from the bench points of one pressure (E left NaN: it needs k_bar); the
    torques are the hinge's, ``weight_torque_Nm`` of them held at the rest angle (the origin
    fit's line goes through it).

    Raises
    ------
    CharacterizationError
        When the points below M_w cannot give a line (key ``pressure <p> kPa``).
    """
    theta, tau = np.asarray(angle_rad, float), np.asarray(torque_Nm, float)
    M_w = setup.wrinkling_moment_Nm(pressure_kPa)
    below = np.abs(tau) < M_w  # the bench may push either way: the moment is |tau|
    origin = setup.fit == FIT_ORIGIN
    held = weight_torque_Nm if origin else 0.0  # at the rest angle
    # the start: per direction, the points at smaller angles than the first that reaches M_w
    # (the sweep's linear part); then the line decides which points below M_w belong to it
    first = np.full(theta.shape, np.inf)
    for side in (theta > 0, theta < 0):
        hit = side & ~below
        if hit.any():
            first[side] = np.min(np.abs(theta[hit]))
    linear = below & (np.abs(theta) < first)
    if linear.sum() < (2 if origin else 3):
        linear = below

    def fit(linear):
        try:
            return fit_line(theta[linear], tau[linear] - held, origin)
        except ValueError as err:
            raise CharacterizationError(
                f"{int(linear.sum())} of {tau.size} points in the linear range (below M_w ="
                f" {M_w:.4g} Nm): cannot fit k ({err})",
                key=f"pressure {pressure_kPa:g} kPa") from None

    for _ in range(LINEAR_ROUNDS):
        line = fit(linear)
        # a point below M_w at an angle where the line is past M_w by more than the scatter is
        # a saturated one that noise put under M_w: it is not in the linear range (one such
        # point at 0.4 rad had made k 12.28 +- 5.53 Nm/rad of a 182.56 Nm/rad link)
        r = tau[linear] - held - line.slope * theta[linear] - (0.0 if origin else line.intercept)
        scatter = float(np.sqrt(r @ r / max(1, r.size - (1 if origin else 2))))
        past = np.abs(line.slope * theta + line.intercept + held) > M_w + 3 * scatter
        keep = below & ~(past & (line.slope > 0))
        if np.array_equal(keep, linear):
            break
        linear = keep
    else:  # (the rounds did not settle: the line of the last set, which the counts describe)
        line = fit(linear)
    if origin:
        line = replace(line, intercept=float(weight_torque_Nm))
        _check_relation(theta[linear], tau[linear] - held, pressure_kPa)  # (the line is
        # W + k theta: with the weight's W the intercept had read as a constant torque)
    if not line.slope > 0:
        raise CharacterizationError(
            f"the fitted stiffness is {line.slope:.4g} Nm/rad: torque must grow with the angle"
            " (check the signs of displacement and force)", key=f"pressure {pressure_kPa:g} kPa")
    if math.isfinite(line.sigma_slope) and not line.slope > MIN_SLOPE_SIGMAS * line.sigma_slope:
        raise CharacterizationError(
            f"the fitted stiffness {line.slope:.4g} +- {line.sigma_slope:.3g} Nm/rad is within"
            f" {MIN_SLOPE_SIGMAS:g} sigma of zero: the torque does not grow with the angle beyond"
            " the data's scatter (check the data, its units and the linear range)",
            key=f"pressure {pressure_kPa:g} kPa")
    above = np.abs(tau[~linear])
    return PressureEntry(
        pressure_kPa=float(pressure_kPa), k_Nm_per_rad=line.slope,
        sigma_k_Nm_per_rad=line.sigma_slope,
        M_max_Nm=float(above.mean()) if above.size else None, M_w_Nm=M_w, E_MPa=math.nan,
        n_linear=line.n_points, n_saturated=int(above.size), intercept_Nm=line.intercept,
        angle_rad=theta, torque_Nm=tau)


def characterize(setup: BenchSetup, pressure_kPa, angle_rad, torque_Nm, source: str = "",
                 description: str = "", weight_torque_Nm: float = 0.0) -> Characterization:
    """Characterize a link from bench points: k, sigma_k, M_max, M_w and E per pressure.

    The points may come in any order; the rows of equal pressure form one test. Per pressure
    a least-squares line of torque over angle on the points of the linear range (below M_w(p),
    as :func:`fit_pressure` selects them) gives k and its standard error sigma_k, the mean
    torque of the other points the saturation torque M_max; the mean k_bar over the pressures gives the fabric's Young's modulus E(p).

    Parameters
    ----------
    setup : BenchSetup
        Geometry and assumptions of the cantilever test
        (``inflarm_opt.characterization.fit.BenchSetup``: lengths in m).
    pressure_kPa : (n,) array_like
        Inflation gauge pressure of each bench point, kPa.
    angle_rad : (n,) array_like
        Hinge angle theta of each point, rad (small angles: v / (h - l1); use
        :func:`to_angle_torque` for the probe's displacement v in m and force F in N).
    torque_Nm : (n,) array_like
        Torque tau at the hinge of each point, Nm (F (h - l1)).
    source : str, default ""
        Where the points come from (a file name), carried into the result.
    description : str, default ""
        Free text carried into the result.
    weight_torque_Nm : float, default 0
        The part of every torque that the link's own weight puts on the hinge (its weight
        along the probe): held already at the rest angle, so the origin fit's line is
        tau = W + k theta.

    Returns
    -------
    Characterization
        ``status`` "fitted"; ``pressures`` one :class:`PressureEntry` per pressure
        (``k_Nm_per_rad``, ``sigma_k_Nm_per_rad`` Nm/rad, ``M_max_Nm`` Nm or None when no point
        reached M_w, ``M_w_Nm`` Nm, ``E_MPa`` MPa), ``k_bar_Nm_per_rad`` and its standard
        deviation ``k_std_Nm_per_rad`` over the pressures (Nm/rad; None for one pressure);
        ``robot()`` builds an arm with such links.

    Raises
    ------
    CharacterizationError
        No points, a pressure <= 0, or too few points below M_w at some pressure (a
        :class:`TaskError`).
    InfeasibleTask
        No positive Young's modulus reproduces k_bar at some pressure.

    Examples
    --------
    Synthetic points: k = 180 Nm/rad at 20 kPa, 170 Nm/rad at 40 kPa, and one point at
    20 kPa above M_w(20 kPa) = 8.21 Nm.

    >>> import numpy as np
    >>> import inflarm_opt as ia
    >>> from inflarm_opt.characterization.fit import BenchSetup
    >>> theta = np.linspace(0.005, 0.03, 6)                               # rad
    >>> angle = np.concatenate([theta, [0.06], theta])
    >>> torque = np.concatenate([180 * theta, [9.0], 170 * theta])        # Nm
    >>> pressure = np.repeat([20.0, 40.0], [7, 6])                        # kPa
    >>> c = ia.characterize(BenchSetup(), pressure, angle, torque)
    >>> print(c.status, round(c.k_bar_Nm_per_rad, 2))
    fitted 175.0
    >>> [(e.pressure_kPa, round(e.k_Nm_per_rad, 2), e.M_max_Nm, round(e.M_w_Nm, 2))
    ...  for e in c.pressures]
    [(20.0, 180.0, 9.0, 8.21), (40.0, 170.0, None, 16.42)]
    >>> [round(e.E_MPa, 1) for e in c.pressures]
    [136.7, 135.3]
    """
    if not isinstance(setup, BenchSetup):
        raise TaskError(f"must be a BenchSetup, got {type(setup).__name__}", key="setup")
    weight_torque_Nm = as_float(weight_torque_Nm, "weight_torque_Nm")
    p = as_floats(pressure_kPa, "pressure_kPa").ravel()
    theta = as_floats(angle_rad, "angle_rad").ravel()
    tau = as_floats(torque_Nm, "torque_Nm").ravel()
    if not p.size:
        raise CharacterizationError("no bench points")
    if not p.size == theta.size == tau.size:
        raise CharacterizationError(f"{p.size} pressures, {theta.size} angles and {tau.size}"
                                    " torques: one of each per bench point")
    if np.any(p <= 0):  # (as_floats refused NaN and inf)
        bad = p[p <= 0][0]
        raise CharacterizationError(f"the gauge pressure must be a positive number of kPa,"
                                    f" got {float(bad)!r}", key="pressure_kPa")
    entries = [fit_pressure(setup, pk, theta[p == pk], tau[p == pk], weight_torque_Nm)
               for pk in np.unique(p)]
    k_bar, k_std = _k_stats([e.k_Nm_per_rad for e in entries])
    return Characterization(FITTED, _message(FITTED, entries, k_bar), setup,
                            _with_modulus(setup, entries, k_bar), k_bar, k_std,
                            source, description)


def fit_young_modulus(setup: BenchSetup, pressures_kPa, k_Nm_per_rad) -> tuple[float, float]:
    """One Young's modulus for every pressure: the E whose eq.-1 probe compliance v(h)/F best
    matches the measured ones, (h - l1)^2 / k(p), in the least-squares sense of their
    relative misfits. Returns (E in MPa, the rms relative misfit of the compliances).

    Each pressure alone gives its E in closed form (:meth:`BenchSetup.young_modulus_MPa`);
    the misfit is smooth and single-welled between the smallest and the largest of those, so
    a golden-section search there finds the least squares (to 1e-12 relative in E).
    """
    p = np.asarray(pressures_kPa, float)
    k = np.asarray(k_Nm_per_rad, float)
    measured = setup.lever_arm_m**2 / k

    def misfit(E_MPa):
        model = np.array([probe_compliance_m_per_N(
            E_MPa * 1e6, pk * 1e3, setup.radius_m, setup.wall_thickness_m,
            setup.probe_distance_m, setup.poisson_ratio, setup.shear_coefficient) for pk in p])
        return model / measured - 1.0

    try:
        each = [setup.young_modulus_MPa(kk, pk) for kk, pk in zip(k, p)]
    except ValueError as err:
        raise InfeasibleTask(str(err), status=str(Status.NO_YOUNG_MODULUS)) from None
    lo, hi = min(each), max(each)
    g = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    while b - a > 1e-12 * hi:
        c, d = b - g * (b - a), a + g * (b - a)
        if np.sum(misfit(c) ** 2) <= np.sum(misfit(d) ** 2):
            b = d
        else:
            a = c
    E = 0.5 * (a + b)
    return float(E), float(np.sqrt(np.mean(misfit(E) ** 2)))


@dataclass(frozen=True)
class TableRow:
    """A published per-pressure result (k, sigma_k, M_max; optional published M_w)."""

    pressure_kPa: float
    k_Nm_per_rad: float
    sigma_k_Nm_per_rad: float
    M_max_Nm: float | None
    M_w_Nm: float | None = None


def characterize_table(setup: BenchSetup, rows, source: str = "",
                       description: str = "") -> Characterization:
    """k_bar, M_w(p) and E(p) from published per-pressure k (no fit: reference values)."""
    if not rows:
        raise CharacterizationError("empty table")
    entries = [PressureEntry(
        pressure_kPa=r.pressure_kPa, k_Nm_per_rad=r.k_Nm_per_rad,
        sigma_k_Nm_per_rad=r.sigma_k_Nm_per_rad, M_max_Nm=r.M_max_Nm,
        M_w_Nm=setup.wrinkling_moment_Nm(r.pressure_kPa), E_MPa=math.nan)
        for r in sorted(rows, key=lambda r: r.pressure_kPa)]
    k_bar, k_std = _k_stats([e.k_Nm_per_rad for e in entries])
    return Characterization(REFERENCE, _message(REFERENCE, entries, k_bar), setup,
                            _with_modulus(setup, entries, k_bar), k_bar, k_std,
                            source, description)
