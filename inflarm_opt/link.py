"""Physics of one inflatable link: wrinkling moment, minimum pressure, beam law, modulus.

SI units inside (Pa, m, N); the ``*_kPa`` helpers convert at the boundary.
"""

from __future__ import annotations

import math

from .robot import WRINKLING_COEFFICIENTS

#: Thin circular tubes (MODEL.md, eq. 1).
SHEAR_COEFFICIENT_THIN_TUBE = 0.5


def wrinkling_moment(pressure_Pa, radius_m, criterion: str = "article"):
    """Wrinkling moment M_w(p) = c p r^3, Nm (c = pi^2/4 for the article's criterion).

    Works on floats, numpy arrays and CasADi symbols.
    """
    return WRINKLING_COEFFICIENTS[criterion] * pressure_Pa * radius_m**3


def wrinkling_moment_kPa(pressure_kPa, radius_m, criterion: str = "article"):
    """M_w with the pressure in kPa, Nm."""
    return wrinkling_moment(pressure_kPa * 1e3, radius_m, criterion)


def min_pressure_kPa(moment_Nm, radius_m, criterion: str = "article", safety_factor=1.0):
    """Lowest pressure at which ``safety_factor * moment_Nm <= M_w(p)``, kPa."""
    return safety_factor * moment_Nm / (WRINKLING_COEFFICIENTS[criterion] * radius_m**3) / 1e3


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
