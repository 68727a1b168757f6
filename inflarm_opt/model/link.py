"""Physics of one inflatable link: wrinkling moment, minimum pressure, beam law, modulus.

SI units inside (Pa, m, N); the ``*_kPa`` helpers convert at the boundary.
"""

from __future__ import annotations

import math

from ..core.errors import TaskError
from .robot import WRINKLING_COEFFICIENTS

#: Thin circular tubes (docs/model.md, eq. 1).
SHEAR_COEFFICIENT_THIN_TUBE = 0.5
#: Pascals per kilopascal.
KPA = 1e3
#: Standard gravity, m/s^2 (a vertical payload in kg, a bench link's weight).
STANDARD_GRAVITY_M_PER_S2 = 9.80665


def _coefficient(criterion):
    return WRINKLING_COEFFICIENTS[criterion] if isinstance(criterion, str) else criterion


def wrinkling_moment(pressure_Pa, radius_m, criterion="article"):
    """Wrinkling moment M_w(p) = c p r^3, Nm (c = pi^2/4 for the article's criterion).

    ``criterion`` is a key of WRINKLING_COEFFICIENTS or the coefficient c itself. Works on
    floats, numpy arrays and CasADi symbols.
    """
    return _coefficient(criterion) * pressure_Pa * radius_m**3


def wrinkling_moment_kPa(pressure_kPa, radius_m, criterion="article"):
    """M_w with the pressure in kPa, Nm."""
    return wrinkling_moment(pressure_kPa * KPA, radius_m, criterion)


def min_pressure_kPa(moment_Nm, radius_m, criterion="article", safety_factor=1.0):
    """Lowest pressure at which ``safety_factor * moment_Nm <= M_w(p)``, kPa."""
    return safety_factor * moment_Nm / wrinkling_moment_kPa(1.0, radius_m, criterion)


def recommended_pressure_kPa(required_kPa: float, tested_kPa) -> float | None:
    """Lowest tested pressure that covers ``required_kPa``; None when none does."""
    for p in sorted(tested_kPa):
        if p >= required_kPa * (1 - 1e-12):
            return float(p)
    return None


def beam_area_terms(pressure_Pa, radius_m, wall_thickness_m):
    """(P, S, I): cap force p*pi*r^2, wall area 2*pi*r*t, thin-wall inertia pi*r^3*t."""
    P = pressure_Pa * math.pi * radius_m**2
    S = 2 * math.pi * radius_m * wall_thickness_m
    I_ = math.pi * radius_m**3 * wall_thickness_m
    return P, S, I_


def beam_deflection(
    x_m, force_N, load_arm_m, pressure_Pa, radius_m, wall_thickness_m, young_Pa, poisson_ratio,
    shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE,
):
    """Inflatable cantilever deflection v(x) under a tip shear force (article eq. 1), m.

    v(x) = F/((E + P/S) I) (l x^2/2 - x^3/6) + F x/(P + j G S), for x <= l, with
    G = E / (2 (1 + nu)).
    """
    P, S, I_ = beam_area_terms(pressure_Pa, radius_m, wall_thickness_m)
    G = young_Pa / (2 * (1 + poisson_ratio))
    bending = force_N / ((young_Pa + P / S) * I_) * (load_arm_m * x_m**2 / 2 - x_m**3 / 6)
    shear = force_N * x_m / (P + shear_coefficient * G * S)
    return bending + shear


def probe_compliance_m_per_N(
    young_Pa, pressure_Pa, radius_m, wall_thickness_m, probe_distance_m, poisson_ratio,
    shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE,
):
    """v(h)/F: bench-test deflection at the probe per newton (eq. 1 with x = l = h), m/N."""
    h = probe_distance_m
    return beam_deflection(h, 1.0, h, pressure_Pa, radius_m, wall_thickness_m, young_Pa,
                           poisson_ratio, shear_coefficient)


def probe_stiffness(
    young_Pa, pressure_Pa, radius_m, wall_thickness_m, probe_distance_m, hinge_offset_m,
    poisson_ratio, shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE,
):
    """PRBM stiffness that the bench test measures on an eq.-1 beam, Nm/rad.

    The test reads theta = v/(h - l1) and tau = F (h - l1), so k = (h - l1)^2 F / v(h).
    """
    c = probe_compliance_m_per_N(young_Pa, pressure_Pa, radius_m, wall_thickness_m,
                                 probe_distance_m, poisson_ratio, shear_coefficient)
    return (probe_distance_m - hinge_offset_m) ** 2 / c


def young_modulus_from_stiffness(
    stiffness_Nm_per_rad, pressure_Pa, radius_m, wall_thickness_m, probe_distance_m,
    hinge_offset_m, poisson_ratio, shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE,
):
    """Young's modulus E at which :func:`probe_stiffness` equals the measured k, Pa.

    With x = l = h, eq. 1 gives v/F = a/(E + A) + b/(B + g E), where a = h^3/(3 I),
    A = P/S, b = h, B = P and g = j S / (2 (1 + nu)). The compliance falls monotonically
    with E, so the quadratic c g E^2 + (c (B + A g) - a g - b) E + (c A B - a B - b A) = 0
    has exactly one positive root when one exists (closed form, no iteration).

    Raises
    ------
    ValueError
        On non-physical inputs, or when no positive E gives k: the pressure alone (E -> 0)
        already makes the beam stiffer than k.
    """
    h, l1, nu, j = probe_distance_m, hinge_offset_m, poisson_ratio, shear_coefficient
    for name, v in (("stiffness_Nm_per_rad", stiffness_Nm_per_rad), ("radius_m", radius_m),
                    ("wall_thickness_m", wall_thickness_m), ("probe_distance_m", h),
                    ("hinge_offset_m", l1), ("shear_coefficient", j)):
        if not (math.isfinite(v) and v > 0):
            raise TaskError(f"{name} must be a positive finite number, got {v!r}")
    if not (math.isfinite(pressure_Pa) and pressure_Pa >= 0):
        raise TaskError(f"pressure_Pa must be a finite gauge pressure >= 0, got {pressure_Pa!r}")
    if not h > l1:
        raise TaskError(f"the probe ({h} m) must be beyond the hinge ({l1} m)")
    if not -1 < nu <= 0.5:
        raise TaskError(f"poisson_ratio must be in (-1, 0.5], got {nu!r}")
    P, S, I_ = beam_area_terms(pressure_Pa, radius_m, wall_thickness_m)
    c = (h - l1) ** 2 / stiffness_Nm_per_rad
    a, A, b, B, g = h**3 / (3 * I_), P / S, h, P, j * S / (2 * (1 + nu))
    qa, qb, qc = c * g, c * (B + A * g) - a * g - b, c * A * B - a * B - b * A
    if not qc < 0 and P > 0:
        raise TaskError(
            f"no positive Young's modulus gives k = {stiffness_Nm_per_rad:g} Nm/rad at"
            f" {pressure_Pa / 1e3:g} kPa: the pressure alone makes the beam stiffer"
            f" ({(h - l1) ** 2 / (a / A + b / B):.4g} Nm/rad at E -> 0)")
    root = math.sqrt(qb * qb - 4 * qa * qc)
    # the two algebraically equal forms of the positive root, each free of cancellation
    return -2 * qc / (qb + root) if qb > 0 else (root - qb) / (2 * qa)
