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

#: The shear fit keeps every hinge's compliance at least this fraction of its Gauss weight (a
#: hinge much stiffer than that is all but rigid and only makes the statics stiff).
MIN_WEIGHT_FRACTION = 1e-2
#: How far the end hinges may move toward the link's ends, as a fraction of the link (they
#: stay strictly inside it), and in how many equal steps they get there.
END_MARGIN = 1e-3
END_STEPS = 100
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


def _positive_least_change(a, c, target):
    """c + dc with V (c + dc) = target (V's rows a^0, a^1, a^2 of the arms a), the least change
    of the weights c that keeps each at least :data:`MIN_WEIGHT_FRACTION` of its own (an active
    set: the weight furthest below its floor is held there and the others solved again); None
    when that does not find one."""
    V = np.vander(a, 3, increasing=True).T
    floor = MIN_WEIGHT_FRACTION * c
    held = np.zeros(len(a), bool)
    while (~held).sum() >= 3:
        free = ~held
        rest = target - V[:, held] @ floor[held] - V[:, free] @ c[free]
        Vf = V[:, free]
        out = floor.copy()
        out[free] = c[free] + Vf.T @ np.linalg.solve(Vf @ Vf.T, rest)
        if np.all(out >= floor):
            return out
        held[np.argmin(np.where(free, (out - floor) / c, np.inf))] = True
    return None


def shear_limit(length_m, EI, shear) -> float:
    """Eq. 1's shear compliance over the most a chain of hinges within the link can add to
    the deflection per tip force at the beam's bending (L^2 / (6 EI*)): a chain that matches
    all four tip responses exists only below 1."""
    return float(shear / (float(length_m) ** 2 / (6.0 * EI)))


def hinge_chain(n: int, length_m, pressure_Pa, radius_m, wall_thickness_m, young_Pa,
                poisson_ratio, shear_coefficient=SHEAR_COEFFICIENT_THIN_TUBE):
    """The n hinges of a link fitted to eq. 1: (offsets from the joint x_i (n,), m,
    stiffnesses k_i (n,), Nm/rad), nearest the joint first, the same in both planes.

    The hinges sit at the Gauss-Legendre nodes of the beam (the chain that bends like the
    uniform beam, :func:`fit_hinges` on the bending moments). For n >= 3 their compliances are
    then set so that the first three moments are exact with the shear in mu_2 (all four tip
    responses of eq. 1 exact: a Vandermonde solve for n = 3; for n > 3 the least change of the
    Gauss weights that does it, each kept above :data:`MIN_WEIGHT_FRACTION` of its own); n = 1
    and 2 keep the Gauss weights (the shear's share of the tip deflection is missed).

    A short link's shear can be too large for the Gauss nodes: the deflection per tip force
    then needs more compliance near the joint and the tip. The hinges nearest the joint and
    the tip then move toward them together, in :data:`END_STEPS` equal steps up to
    :data:`END_MARGIN` of the link from its ends, to the first place where positive
    stiffnesses do it. That exists while :func:`shear_limit` is below 1 (with hinges at the
    very ends: 1 - O(END_MARGIN)); above, no chain of rotational hinges within the link
    matches eq. 1, and this is a TaskError (n = 1 or 2 leaves the shear out).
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
        # the end hinges move toward the ends until positive weights match (step 0: the Gauss
        # nodes); the arms stay in descending order
        ends = np.array([l * (1 - END_MARGIN), l * END_MARGIN])
        for step in range(END_STEPS + 1):
            moved = a.copy()
            moved[[0, -1]] += step / END_STEPS * (ends - a[[0, -1]])
            fitted = _positive_least_change(moved, c, target)
            if fitted is not None:
                a, c = moved, fitted
                break
        else:
            ratio = shear_limit(l, b["EI"], b["shear"])
            raise TaskError(
                f"no chain of {n} hinges within this {l:g} m link matches eq. 1: its shear"
                f" deflection is {ratio:.2f} x the most hinges can add (L^2 / (6 EI*)); use a"
                " longer link, a stiffer shear or 1-2 hinges (they leave the shear out)",
                key="hinges")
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
