"""n-hinge links fitted to the inflatable-beam law (issue 18, the fit of item 1): the chain's
tip responses against eq. 1 in closed form, the article's single hinge's shortfall."""

from __future__ import annotations

import numpy as np
import pytest

from inflarm_opt.core.errors import TaskError
from inflarm_opt.model.beam import (
    MIN_WEIGHT_FRACTION,
    beam_tip_compliances,
    chain_tip_compliances,
    hinge_chain,
    relative_errors,
    shear_limit,
)
from inflarm_opt.model.link import beam_deflection

pytestmark = pytest.mark.tier1

#: The issue's bound on the n-hinge chain against eq. 1 (relative).
RTOL_BEAM = 0.01
L, R, T, E, NU = 0.6, 0.055, 0.0005, 136e6, 0.3
PRESSURES_PA = (10e3, 20e3, 35e3, 60e3)


@pytest.mark.parametrize("p", PRESSURES_PA)
def test_the_tip_compliances_are_eq_1s(p):
    b = beam_tip_compliances(L, p, R, T, E, NU)
    F = 3.0  # eq. 1 as the package writes it, at the tip: the deflection per newton
    assert b["delta_F"] == pytest.approx(beam_deflection(L, F, L, p, R, T, E, NU) / F, rel=1e-12)
    h = 1e-7  # the section's rotation: the bending part of eq. 1's slope at the tip
    bend = (beam_deflection(L, F, L, p, R, T, E, NU) - beam_deflection(L - h, F, L, p, R, T, E,
                                                                      NU)) / h / F - b["shear"]
    assert b["theta_F"] == pytest.approx(bend, rel=1e-5)
    assert b["theta_M"] == pytest.approx(2 * b["delta_M"] / L, rel=1e-12)


@pytest.mark.parametrize("n", [3, 4, 5])
@pytest.mark.parametrize("p", PRESSURES_PA)
def test_three_or_more_hinges_match_eq_1_under_a_tip_force_and_moment(n, p):
    x, k = hinge_chain(n, L, p, R, T, E, NU)
    assert np.all(np.diff(x) > 0) and 0 < x[0] and x[-1] < L and np.all(k > 0)
    err = relative_errors(chain_tip_compliances(x, k, L), beam_tip_compliances(L, p, R, T, E,
                                                                                 NU))
    assert max(err.values()) <= 1e-9 < RTOL_BEAM


def test_the_chains_small_angle_responses_are_its_mechanics():
    """A planar chain solved by its own equilibrium (Newton on the hinge angles, small load)
    gives the compliances the fit uses."""
    x, k = hinge_chain(3, L, 35e3, R, T, E, NU)
    for load in ("force", "moment"):
        phi = np.zeros(3)
        for _ in range(30):  # k phi = hinge moment of a tip load on the deformed chain
            ang = np.cumsum(phi)
            seg = np.diff(np.r_[x, L])
            # a transverse tip force's moment at hinge i: the tip's axial distance from it
            arm = np.array([np.sum(seg[i:] * np.cos(ang[i:])) for i in range(3)])
            m = arm * 1e-3 if load == "force" else np.full(3, 1e-3)
            phi = m / k
        theta = np.sum(phi)
        defl = np.sum(np.diff(np.r_[x, L]) * np.sin(np.cumsum(phi)))
        c = chain_tip_compliances(x, k, L)
        if load == "force":
            assert defl / 1e-3 == pytest.approx(c["delta_F"], rel=1e-4)
            assert theta / 1e-3 == pytest.approx(c["theta_F"], rel=1e-4)
        else:
            assert theta / 1e-3 == pytest.approx(c["theta_M"], rel=1e-9)
            assert defl / 1e-3 == pytest.approx(c["delta_M"], rel=1e-4)


@pytest.mark.parametrize("p", (10e3, 60e3))
def test_the_articles_single_hinge_falls_short_of_the_beam(p):
    """The article's hinge (30 mm from the joint, k = 172.71 Nm/rad) against eq. 1 with
    E = 136 MPa: the tip deflection under a force 9-13 % short, the rotation under it about a
    third, the rotation under a moment about two thirds (the issue's figures)."""
    err = relative_errors(chain_tip_compliances([0.03], [172.71], L),
                          beam_tip_compliances(L, p, R, T, E, NU))
    assert 0.09 <= err["delta_F"] <= 0.13
    assert 0.30 <= err["theta_F"] <= 0.36
    assert 0.62 <= err["theta_M"] <= 0.68


def test_one_and_two_hinges_miss_what_three_match():
    b = beam_tip_compliances(L, 35e3, R, T, E, NU)
    one = relative_errors(chain_tip_compliances(*hinge_chain(1, L, 35e3, R, T, E, NU), L), b)
    two = relative_errors(chain_tip_compliances(*hinge_chain(2, L, 35e3, R, T, E, NU), L), b)
    assert one["theta_M"] <= 1e-12 and one["delta_F"] > 0.2  # the hinge at l / 2
    assert two["delta_M"] <= 1e-12 and 0.03 < two["delta_F"] < 0.1  # the shear's share


@pytest.mark.parametrize("n", [3, 4, 6, 12])
@pytest.mark.parametrize("length, p, young", [(0.22, 60e3, 136e6), (0.25, 10e3, 136e6),
                                              (0.28, 60e3, 300e6), (0.2, 60e3, 30e6),
                                              (0.3, 35e3, 136e6)])
def test_short_links_move_their_end_hinges_and_still_match_eq_1(n, length, p, young):
    """A short link's shear (0.48-0.97 of what hinges within it can add) is more than the
    Gauss nodes take with positive stiffnesses (the old fit refused every n at <= 0.26 m and
    n = 3 up to 0.32 m): the end hinges move toward the ends and all four tip responses hold,
    every stiffness positive, the hinges in order inside the link."""
    b = beam_tip_compliances(length, p, R, T, young, NU)
    assert 0.4 < shear_limit(length, b["EI"], b["shear"]) < 1
    x, k = hinge_chain(n, length, p, R, T, young, NU)
    assert np.all(np.diff(x) > 0) and 0 < x[0] and x[-1] < length and np.all(k > 0)
    assert max(relative_errors(chain_tip_compliances(x, k, length), b).values()) <= 1e-9
    # no hinge stiffer than the fit's floor allows: compliance >= the fraction of a Gauss weight
    w = np.polynomial.legendre.leggauss(n)[1] * length / 2 / b["EI"]
    assert np.min(1 / k) >= MIN_WEIGHT_FRACTION * np.min(w) * (1 - 1e-12)


@pytest.mark.parametrize("length, p", [(0.2, 60e3), (0.15, 10e3)])
def test_a_link_too_short_for_its_shear_is_refused_with_the_ratio(length, p):
    b = beam_tip_compliances(length, p, R, T, E, NU)
    ratio = shear_limit(length, b["EI"], b["shear"])
    assert ratio > 1
    with pytest.raises(TaskError, match=f"{ratio:.2f} x the most hinges can add") as e:
        hinge_chain(3, length, p, R, T, E, NU)
    assert e.value.key == "hinges"
    assert len(hinge_chain(2, length, p, R, T, E, NU)[0]) == 2  # the shear left out: fits
