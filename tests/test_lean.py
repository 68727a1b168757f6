"""The lean paths of issue 13, each against a plain reference: the conditional Newton steps
against a damped Newton loop in Python, the buffered batch calls against CasADi's own call,
the batched frames against the chained DH transforms, the stiffness matrix against finite
differences, the vectorized verdicts against Verification's rules, the branch following by runs
against the sample-by-sample loop, the search's grouping against the pairwise test alone."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

import inflarm_opt as ia
from inflarm_opt.core import compiled as C
from inflarm_opt.core import nlp as N
from inflarm_opt.core import verify as V
from inflarm_opt.core.angles import TURN, follow_branch
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model import statics

pytestmark = pytest.mark.tier2

#: Two evaluations of the same numbers in a different order agree to this.
ROUND_OFF = 1e-12
#: Central differences of the equilibrium residual (step 1e-6 rad) agree to this, Nm/rad.
FD_ATOL = 1e-6


def _damped_newton(g, jac, x, steps):
    """The reference: the same damped Newton (lengths 1 .. 1/16, Armijo 1e-4, skip when
    converged) as a Python loop."""
    x = np.array(x, float)
    for _ in range(steps):
        r = g(x)
        if not np.max(np.abs(r)) > C.CONVERGED:
            break
        d = np.linalg.solve(jac(x), r)
        n0 = float(r @ r)
        for a in C.STEP_LENGTHS:
            xa = x - a * d
            ra = g(xa)
            if float(ra @ ra) < (1 - C.ARMIJO * a) * n0 or a == C.STEP_LENGTHS[-1]:
                x = xa
                break
    return x, float(np.max(np.abs(g(x))))


def test_conditional_newton_steps_take_the_reference_steps():
    # atan(x) - p: undamped Newton from |x| > 1.39 diverges, so the line search must act
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    fn = C.newton_steps("atan_newton", ca.Function("g", [x, p], [ca.atan(x) - p]), 6)
    for x0, p0 in ((3.0, 0.2), (-5.0, 0.9), (1.0, -0.4), (0.1, 0.1)):
        for steps in (1, 2, 6):
            xr, rr = _damped_newton(lambda v: np.arctan(v) - p0,
                                    lambda v: np.diag(1 / (1 + v * v)), [x0], steps)
            f = C.newton_steps(f"atan_{steps}", ca.Function("g", [x, p], [ca.atan(x) - p]),
                               steps)
            xs, rs = f(x0, p0)
            np.testing.assert_allclose([float(xs), float(rs)], [xr[0], rr], rtol=ROUND_OFF,
                                       atol=ROUND_OFF)
    xs, rs = fn(3.0, 0.2)
    assert abs(float(xs) - math.tan(0.2)) < 1e-12 and float(rs) < 1e-12


def test_a_converged_start_is_left_alone():
    f = C.newton_steps("sqrt_skip", _square_root(), 8)
    x, r = f([2.0, 3.0], [4.0, 9.0])
    np.testing.assert_array_equal(np.asarray(x).ravel(), [2.0, 3.0])
    assert float(r) == 0.0


def test_a_start_given_to_a_two_input_guess_is_completed():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    start = ca.Function("start", [x, p], [ca.vertcat(x[0], p[1])])  # second entry: sqrt(p)^2
    f = C.newton_steps("sqrt_start", _square_root(), 8, guess=start)
    xs, _ = f([3.0, -7.0], [4.0, 9.0])
    np.testing.assert_allclose(np.asarray(xs).ravel(), [2.0, 3.0], atol=1e-12)


def _square_root():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    return ca.Function("sqr", [x, p], [x * x - p])


def test_buffered_batches_equal_casadis_own_call():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    fn = ca.Function("f", [x, p], [ca.vertcat(x * p[0], ca.sumsqr(x)), ca.sin(x[:2]) * p])
    rng = np.random.default_rng(0)
    for n in (1, 7, 1024, 1500):
        X, P = rng.normal(size=(3, n)), rng.normal(size=(2, n))
        got = N.evaluate_batch(fn, X, P)
        want = [np.asarray(o) for o in fn.map(n)(X, P)]
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


def test_a_sparse_output_takes_the_plain_call():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("diag", [x], [ca.diag(x)])  # 2 x 2 with two structural zeros
    X = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    (got,) = N.evaluate_batch(fn, X)
    np.testing.assert_array_equal(got, np.asarray(fn.map(3)(X)))


@pytest.mark.parametrize("n", [1, 3, 16, 17, 300])
def test_batched_frames_equal_the_chained_transforms(n):
    robot = ia.Robot()
    table = kin.flexible_dh(robot)
    Q = np.random.default_rng(n).uniform(-3, 3, (n, len(table)))
    T = kin.frame_array(Q, table)
    for j in range(n):
        A = np.eye(4)
        for i, row in enumerate(table):
            A = A @ kin.dh_transform(Q[j, i], row)
            np.testing.assert_allclose(T[j, i + 1], A, atol=ROUND_OFF)
    np.testing.assert_allclose(kin.frame_array(Q[0], table), T[0], atol=ROUND_OFF)


def test_the_stiffness_matrix_is_the_residuals_derivative():
    robot = ia.Robot()
    st = robot.structure
    rng = np.random.default_rng(4)
    Q = rng.uniform(-1, 1, (5, st.n_joints))
    F = rng.uniform(-20, 20, (5, 3))
    H = statics.stiffness_matrix(robot, Q, F)
    for j, k in enumerate(st.spring_joints):
        dq = np.zeros(st.n_joints)
        dq[k] = 1e-6
        fd = (statics.equilibrium_residual(robot, Q + dq, F)
              - statics.equilibrium_residual(robot, Q - dq, F)) / 2e-6
        np.testing.assert_allclose(H[:, :, j], fd, atol=FD_ATOL)
    np.testing.assert_allclose(statics.stiffness_matrix(robot, Q[0], F[0]), H[0], atol=ROUND_OFF)


_value = hs.one_of(hs.floats(-2, 2), hs.just(math.nan), hs.just(math.inf), hs.just(1e-9),
                   hs.just(0.0), hs.just(2e-9))


@settings(max_examples=200, deadline=None)
@given(hs.lists(hs.tuples(_value, _value, _value, _value, hs.booleans(), hs.booleans(),
                          _value, hs.floats(0, 2)), min_size=1, max_size=6),
       hs.booleans(), hs.booleans())
def test_vectorized_verdicts_follow_the_verification_rules(rows, with_pos, with_torque):
    cols = list(zip(*rows))
    checks = {"position_error_m": np.abs(cols[0]) if with_pos else None,
              "equilibrium_residual_Nm": np.abs(cols[1]), "wrinkling_excess_Nm": np.array(cols[2]),
              "torque_residual_Nm": np.abs(cols[3]) if with_torque else None,
              "pressure_in_range": np.array(cols[4]), "within_motor_limits": np.array(cols[5]),
              "stiffness_margin_Nm_per_rad": np.array(cols[6]),
              "max_spring_angle_rad": np.array(cols[7])}
    vs = V.verifications(checks)
    assert V.passed(checks).tolist() == [v.ok for v in vs]
    assert V.passed(checks, pressure=False).tolist() == [v.ok_but_pressure() for v in vs]
    assert V.passed(checks, pressure=False, stability=False).tolist() == \
        [v.ok_but_stability() for v in vs]


def _follow_reference(B, start):
    prev, out = np.asarray(start, float), []
    for b in B:
        d = (b - prev + math.pi) % TURN - math.pi
        prev = prev + d[int(np.argmin(np.abs(d).max(axis=1)))]
        out.append(prev)
    return np.array(out)


def test_branch_following_by_runs_makes_the_sample_by_sample_choices():
    robot, rng = ia.Robot(), np.random.default_rng(3)
    for _ in range(40):
        a, b = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        targets = a + np.linspace(0, 1, 200)[:, None] * (b - a)
        B, _ = kin.rigid_ik_branches(robot, targets)
        start = rng.uniform(-4, 4, 3)
        got, want = follow_branch(B, start), _follow_reference(B, start)
        np.testing.assert_allclose(got, want, atol=1e-9)
        # the branch's own angles, shifted by whole turns
        turns = (got[:, None, :] - B) / TURN
        assert np.all(np.min(np.abs(turns - np.round(turns)).max(axis=2), axis=1) < 1e-12)


def test_the_search_keeps_the_same_roots_as_the_pairwise_test_alone(monkeypatch):
    from inflarm_opt.pose import search

    robot = ia.Robot()
    target, load = np.array([0.7, 0.4, 0.5]), np.array([0.0, 10.0, -15.0])
    stable, unstable, _ = search.search(robot, target, load)
    monkeypatch.setattr(search, "EXACT_GROUP_RAD", 1e-300)  # no grouping: every row
    s2, u2, _ = search.search(robot, target, load)
    assert [c.label for c in stable] == [c.label for c in s2]
    assert [c.label for c in unstable] == [c.label for c in u2]
    for a, b in zip(stable + unstable, s2 + u2):
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)


#: The closed-form 3x3 condition number against numpy's SVD, relative, per unit of cond.
COND_RTOL_PER_COND = 1e-14


def test_the_closed_form_condition_number_is_the_svds():
    """Random 3x3 matrices with condition numbers 1 .. 1e8 and scales 1e-2 .. 1e2: the closed
    form (or, past 1e4, its SVD fallback) equals numpy's cond; singular and non-finite
    matrices are inf, as is a matrix of zeros."""
    from inflarm_opt.estimation.solve import CLOSED_FORM_CONDITION, _condition

    rng = np.random.default_rng(13)
    n = 4000
    U, _, Vt = np.linalg.svd(rng.normal(size=(n, 3, 3)))
    logc = rng.uniform(0.0, 8.0, n)
    s = 10.0 ** (-logc[:, None] * np.array([0.0, rng.uniform(), 1.0])[None])
    A = np.einsum("nij,nj,njk->nik", U, s, Vt) * 10.0 ** rng.uniform(-2, 2, (n, 1, 1))
    ref = np.linalg.cond(A)
    c = _condition(A)
    assert np.all(np.abs(c / ref - 1) <= COND_RTOL_PER_COND * np.maximum(ref, 10.0))
    low = ref < CLOSED_FORM_CONDITION / 2
    assert low.sum() > n / 3 and (~low).sum() > n / 3  # both paths are exercised
    bad = np.stack([np.zeros((3, 3)), np.ones((3, 3)), np.full((3, 3), np.nan),
                    np.diag([1.0, np.inf, 1.0])])
    assert np.all(_condition(bad) == np.inf)
    assert _condition(np.eye(3)[None] * 7.0)[0] == pytest.approx(1.0, rel=1e-15)
