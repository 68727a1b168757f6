"""n-hinge pseudo-rigid-body links fitted to the inflatable-beam law (article eq. 1).

A cantilever of length l (clamped at the link's joint, loaded at its tip) under eq. 1 has, per
unit tip load, in either bending plane (EI* = (E + P/S) I, the shear term F / (P + j G S)):

    tip rotation per tip moment      theta_M / M = l / EI*
    tip deflection per tip moment    delta_M / M = l^2 / (2 EI*)   (= theta_F / F, reciprocity:
                                                                     the section's rotation)
    tip deflection per tip force     delta_F / F = l^3 / (3 EI*) + l / (P + j G S)

A chain of n rigid segments joined by hinges at distances x_i from the joint, each a torsional
spring of compliance c_i = 1 / k_i, has under small angles, with arms a_i = l - x_i:

    theta_M / M = sum c_i,   delta_M / M = theta_F / F = sum c_i a_i,   delta_F / F = sum c_i a_i^2

so matching the beam means matching the first moments mu_m = sum c_i a_i^m of a compliance
distribution: the uniform beam's is 1 / EI* per unit length, mu_m = l^(m+1) / ((m+1) EI*),
plus the shear's l / (P + j G S) in mu_2. :func:`fit_hinges` finds the n arms and compliances
with 2n given moments (Prony's method; on the bending moments alone this is Gauss-Legendre
quadrature: the chain that bends like the uniform beam). :func:`hinge_chain` keeps those
positions and, for n >= 3, sets the compliances so that mu_0, mu_1 and mu_2 with the shear are
exact: every tip response of eq. 1 matches. n = 1 (its hinge at l / 2) matches only mu_0 and
mu_1 and misses the deflection under a force; n = 2 misses the shear's share of it.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import TaskError
from .link import SHEAR_COEFFICIENT_THIN_TUBE, beam_area_terms

#: The most hinges a link may have (the NLP grows by four variables a hinge; beyond a dozen
#: the fit is exact to rounding and the extra joints only cost).
MAX_HINGES = 12


def beam_tip_compliances(length_m, pressure_Pa, radius_m, wall_thickness_m, young_Pa,
                         poisson_ratio, shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE) -> dict:
    """Eq. 1's tip responses per unit tip load: ``theta_M`` (rad/Nm), ``delta_M`` (m/Nm, also
    the section's rotation per tip force ``theta_F``, rad/N) and ``delta_F`` (m/N)."""
    P, S, I_ = beam_area_terms(pressure_Pa, radius_m, wall_thickness_m)
    EI = (young_Pa + P / S) * I_
    G = young_Pa / (2 * (1 + poisson_ratio))
    shear = 1.0 / (P + shear_coefficient * G * S)
    l = float(length_m)
    return {"theta_M": l / EI, "delta_M": l**2 / (2 * EI), "theta_F": l**2 / (2 * EI),
            "delta_F": l**3 / (3 * EI) + l * shear, "EI": EI, "shear": shear}


def beam_moments(n: int, length_m, EI, shear) -> np.ndarray:
    """mu_m, m = 0 .. 2n - 1, of the beam's compliance (see the module docstring)."""
    mu = np.array([length_m ** (m + 1) / ((m + 1) * EI) for m in range(2 * n)])
    if n >= 2:
        mu[2] += length_m * shear
    return mu


def fit_hinges(moments) -> tuple[np.ndarray, np.ndarray]:
    """(arms a (n,), compliances c (n,)) with sum c a^m = moments[m] for m = 0 .. 2n - 1
    (Prony's method); TaskError when they are not n real arms with positive compliances."""
    mu = np.asarray(moments, float)
    n = len(mu) // 2
    if n < 1 or len(mu) != 2 * n:
        raise TaskError("needs an even number of moments, at least 2", key="hinges")
    if n == 1:
        return np.array([mu[1] / mu[0]]), np.array([mu[0]])
    H = np.array([[mu[i + k] for k in range(n)] for i in range(n)])
    coef = np.linalg.solve(H, -mu[n:2 * n])  # a^n + coef[n-1] a^(n-1) + ... + coef[0]
    roots = np.roots(np.r_[1.0, coef[::-1]])
    if np.max(np.abs(roots.imag)) > 1e-9 * max(1.0, np.max(np.abs(roots))):
        raise TaskError("the beam's compliance has no real n-hinge chain", key="hinges")
    a = np.sort(roots.real)[::-1]  # the largest arm first: the hinge nearest the joint
    V = np.vander(a, n, increasing=True).T  # V[m, i] = a_i^m
    c = np.linalg.solve(V, mu[:n])
    if not np.all(c > 0):
        raise TaskError("the fitted hinges need a negative stiffness", key="hinges")
    return a, c


def hinge_chain(n: int, length_m, pressure_Pa, radius_m, wall_thickness_m, young_Pa,
                poisson_ratio, shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE):
    """The n hinges of a link fitted to eq. 1: (offsets from the joint x_i (n,), m,
    stiffnesses k_i (n,), Nm/rad), nearest the joint first, the same in both planes.

    The hinges sit at the Gauss-Legendre nodes of the beam (the chain that bends like the
    uniform beam, :func:`fit_hinges` on the bending moments). For n >= 3 their compliances are
    then set so that the first three moments are exact with the shear in mu_2 (all four tip
    responses of eq. 1 exact: a Vandermonde solve for n = 3; for n > 3 the least change of the
    Gauss weights that does it); n = 1 and 2 keep the Gauss weights (the shear's share of the
    tip deflection is missed).
    """
    b = beam_tip_compliances(length_m, pressure_Pa, radius_m, wall_thickness_m, young_Pa,
                             poisson_ratio, shear_coefficient)
    l, n = float(length_m), int(n)
    if not 1 <= n <= MAX_HINGES:
        raise TaskError(f"must be a whole number from 1 to {MAX_HINGES}, got {n}", key="hinges")
    bending = beam_moments(n, l, b["EI"], 0.0)
    # Gauss-Legendre on [0, l]: the nodes and weights fit_hinges(bending) finds, without the
    # Hankel solve that loses accuracy beyond ten hinges
    t, w = np.polynomial.legendre.leggauss(n)
    a, c = (l / 2 * (1 + t))[::-1], (l / 2 * w / b["EI"])[::-1]
    if n >= 3:
        target = bending[:3].copy()
        target[2] += l * b["shear"]
        V = np.vander(a, 3, increasing=True).T  # (3, n): rows a^0, a^1, a^2
        # the least change dc of the Gauss weights with V (c + dc) = target
        dc = V.T @ np.linalg.solve(V @ V.T, target - V @ c)
        c = c + dc
        if not np.all(c > 0):
            raise TaskError("the shear needs a negative hinge stiffness", key="hinges")
    x = l - a
    if not np.all((x > 0) & (x < l)):
        raise TaskError(f"a fitted hinge falls outside the link: {x.tolist()}", key="hinges")
    return x, 1.0 / c


def chain_tip_compliances(offsets_m, stiffness_Nm_per_rad, length_m) -> dict:
    """The chain's tip responses per unit tip load (small angles), as
    :func:`beam_tip_compliances`'s keys."""
    a = float(length_m) - np.asarray(offsets_m, float)
    c = 1.0 / np.asarray(stiffness_Nm_per_rad, float)
    return {"theta_M": float(np.sum(c)), "delta_M": float(np.sum(c * a)),
            "theta_F": float(np.sum(c * a)), "delta_F": float(np.sum(c * a * a))}


def relative_errors(chain: dict, beam: dict) -> dict:
    """|chain - beam| / beam for each tip response."""
    return {k: abs(chain[k] - beam[k]) / abs(beam[k]) for k in ("theta_M", "delta_M",
                                                                 "theta_F", "delta_F")}


__all__ = ["beam_moments", "beam_tip_compliances", "chain_tip_compliances", "fit_hinges",
           "hinge_chain", "relative_errors"]
