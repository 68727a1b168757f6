"""The article's elastostatic CLIK (Fig. 6, eqs. 8-9), with the fixed point inside."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..core.angles import angle_gap, into_limits, wrap_angle
from ..core.errors import TaskError
from ..core.results import Result
from ..core.verify import ATOL_BOUND
from ..model import kinematics as kin
from ..model.robot import Robot
from .common import (
    DEFAULT_GAIN_PER_S,
    DIVERGED,
    FIXED_POINT_FAILED,
    MAX_CONDITION,
    MODES,
    NOT_REACHED,
    OUTSIDE_LIMITS,
    REACHED,
    Evaluator,
    FixedPointOptions,
    _check,
    _to_dict,
)
from .fixed_point import FixedPointResult, estimate_fixed_point, spring_fixed_point

#: Euler steps a CLIK may take on one move of the reference, and after it arrives (the default
#: run takes 50 and 5,000; a step costs about 0.1 ms, so this is minutes per target).
MAX_EULER_STEPS = 1_000_000


@dataclass(frozen=True)
class CLIKOptions:
    """Settings of the elastostatic CLIK (article Fig. 6, eqs. 8-9).

    mode : ``"6d"`` (full 6x7 pseudo-inverse, the article's form) or ``"position"`` (3x7).
    gain_per_s : K = gain I, or diag of 3 gains, 1/s; None takes :data:`DEFAULT_GAIN_PER_S`
        of the mode (6-D: 5, as Euler needs K dt lambda < 2 for its loop matrix's largest
        eigenvalue lambda ~ 15-20; position: 50, as its eigenvalues are ~0.1-0.6).
    dt_s : Euler time step, s (0.01).
    position_tolerance_m : a target is reached when |x_d - x_e| is below this once the
        reference holds on it (1e-6 m).
    approach_time_s : time the reference takes from the start EE position to target 0 (0.5 s).
    sample_time_s : time from one path sample to the next (0.05 s).
    settle : hold the reference on each target until reached (True); False tracks the path in
        fixed time and judges the error at each sample time.
    max_steps : Euler steps allowed per target after the reference arrives (5000).
    divergence_m : a tracking error above this stops the run, status ``diverged`` (0.5 m).
    fixed_point : the inner :class:`FixedPointOptions` (warm-started from the previous step).
    """

    mode: str = "6d"
    gain_per_s: float | tuple[float, float, float] | None = None
    dt_s: float = 0.01
    position_tolerance_m: float = 1e-6
    approach_time_s: float = 0.5
    sample_time_s: float = 0.05
    settle: bool = True
    max_steps: int = 5000
    divergence_m: float = 0.5
    fixed_point: FixedPointOptions = field(default_factory=FixedPointOptions)

    def __post_init__(self):
        _check(self.mode in MODES, "mode", self.mode, f"one of {MODES}")
        g = np.asarray(self.gain, float)
        _check(g.shape in ((), (3,)) and bool(np.all(g > 0) and np.all(np.isfinite(g))),
               "gain_per_s", self.gain_per_s, "a positive number or three")
        for name in ("dt_s", "position_tolerance_m", "approach_time_s", "sample_time_s",
                     "divergence_m"):
            v = getattr(self, name)
            _check(math.isfinite(v) and v > 0, name, v, "positive")
        _check(1 <= int(self.max_steps) <= MAX_EULER_STEPS, "max_steps", self.max_steps,
               f"between 1 and {MAX_EULER_STEPS:,}")
        for name in ("approach_time_s", "sample_time_s"):  # the reference's steps of a move
            n = getattr(self, name) / self.dt_s
            _check(n <= MAX_EULER_STEPS, "dt_s", self.dt_s,
                   f"large enough for at most {MAX_EULER_STEPS:,} Euler steps a move"
                   f" ({name} / dt_s = {n:.3g})")

    @property
    def gain(self):
        """The gain in use: ``gain_per_s``, or the mode's default."""
        return DEFAULT_GAIN_PER_S[self.mode] if self.gain_per_s is None else self.gain_per_s

    @property
    def gain_matrix(self) -> np.ndarray:
        return np.diag(np.broadcast_to(np.asarray(self.gain, float), (3,)))


def rigid_start(robot: Robot, point_m, near_rad=None):
    """Rigid-IK motor angles (3,) at ``point_m``: the branch nearest ``near_rad`` (wrapped),
    else the first ("shoulder front, elbow up"); None out of reach."""
    branches = [qm for _, qm in kin.rigid_ik(robot, point_m)]
    if not branches or near_rad is None or not np.all(np.isfinite(near_rad)):
        return branches[0] if branches else None
    return branches[int(np.argmin(angle_gap(branches, near_rad)))]


@dataclass(frozen=True)
class CLIKResult(Result):
    """One CLIK run over N targets (N = 1 for a pose). Only ``status == "reached"`` is an answer.

    Per target, where the run left it (NaN rows after a failure): ``motor_angles_rad`` (N, 3),
    ``spring_angles_rad`` (N, n_springs), ``ee_position_m`` (N, 3), ``position_error_m`` (N,) m.
    Per Euler step (S): ``time_s``, ``error_m`` = |x_d(t) - x_e|, ``target_error_m`` =
    |target - x_e|, ``motor_history_rad`` (S, 3), ``target_index``.
    """

    mode: str
    targets_m: np.ndarray  # (N, 3); load_N (N, 3)
    load_N: np.ndarray
    start_motor_angles_rad: np.ndarray
    motor_angles_rad: np.ndarray
    spring_angles_rad: np.ndarray
    ee_position_m: np.ndarray
    position_error_m: np.ndarray
    steps: int
    fixed_point_iterations: int
    jacobian_evaluations: int
    fk_evaluations: int
    wall_time_s: float
    time_s: np.ndarray
    error_m: np.ndarray
    target_error_m: np.ndarray
    motor_history_rad: np.ndarray
    target_index: np.ndarray

    @property
    def ok(self) -> bool:
        return self.status == REACHED

    def to_dict(self) -> dict:
        return {**_to_dict(self), "ok": self.ok}


class _Run:
    """State of one CLIK run: q_m, the warm-start q_k, counters, the step history."""

    def __init__(self, robot, load, opts: CLIKOptions, qm0):
        self.robot, self.load, self.opts = robot, np.asarray(load, float)[0], opts
        self.ev = Evaluator(robot, opts.fixed_point.backend)
        self.qm = np.asarray(qm0, float).copy()
        self.qk = np.zeros(robot.structure.n_springs)
        self.cache, self.t, self.steps, self.fp_iterations = None, 0.0, 0, 0
        self.hist = ([], [], [], [], [])  # time, error, target error, q_m, target index

    def set_load(self, load):
        if not np.array_equal(load, self.load):
            self.load, self.cache = np.asarray(load, float), None

    def state(self):
        """(fixed point, x_e) at the current q_m, evaluated once per q_m."""
        if self.cache is None:
            fp = spring_fixed_point(self.robot, self.qm, self.load, self.opts.fixed_point,
                                    spring_guess_rad=self.qk, evaluator=self.ev)
            self.fp_iterations += fp.iterations
            self.qk = fp.spring_angles_rad if fp.ok else self.qk
            self.cache = (fp, self.ev.fk(fp.joint_angles_rad) if fp.ok else np.full(3, np.nan))
        return self.cache

    def record(self, err, target_err, index):
        for h, v in zip(self.hist, (self.t, err, target_err, self.qm.copy(), index)):
            h.append(v)

    def advance(self, J, v3) -> bool:
        """One Euler step q_m += dt J_m^# v (eq. 9); False when J J^T is singular."""
        Ju, v = (J, np.concatenate([v3, np.zeros(3)])) if self.opts.mode == "6d" else (J[:3], v3)
        A = Ju @ Ju.T
        if not np.all(np.isfinite(A)) or np.linalg.cond(A) > MAX_CONDITION:
            return False
        m = list(self.robot.structure.motor_joints)
        qm = self.qm + self.opts.dt_s * (Ju.T @ np.linalg.solve(A, v))[m]
        if not np.all(np.isfinite(qm)):
            return False
        self.qm = qm
        self.t, self.steps, self.cache = self.t + self.opts.dt_s, self.steps + 1, None
        return True


def _segment(run: _Run, index, start_x, target, duration):
    """Reference from ``start_x`` to ``target`` in ``duration`` s, then held (settle).

    Returns (status, message, fixed point, x_e) where the run leaves this target.
    """
    o, K = run.opts, run.opts.gain_matrix
    delta, n_move = target - start_x, max(1, math.ceil(duration / o.dt_s - 1e-9))
    for n in range(n_move + int(o.max_steps) + 1):
        frac = min(n / n_move, 1.0)
        fp, x = run.state()
        if not fp.ok:
            return FIXED_POINT_FAILED, f"target {index}: spring {fp.message}", fp, x
        e = start_x + frac * delta - x
        err = float(np.linalg.norm(e))
        run.record(err, float(np.linalg.norm(target - x)), index)
        if err > o.divergence_m:
            return DIVERGED, (f"target {index}: diverged, tracking error {err:.3g} m >"
                              f" {o.divergence_m:g} m at step {run.steps}"), fp, x
        if frac >= 1.0 and (err <= o.position_tolerance_m or not o.settle):
            ok = err <= o.position_tolerance_m
            return (REACHED if ok else NOT_REACHED), f"target {index}: error {err:.2e} m", fp, x
        v_d = delta / (n_move * o.dt_s) if frac < 1.0 else np.zeros(3)
        if n < n_move + int(o.max_steps) and not run.advance(fp.jacobian, v_d + K @ e):
            return NOT_REACHED, (f"target {index}: J J^T is singular (or the step not finite)"
                                 f" at step {run.steps}"), fp, x
    return NOT_REACHED, (f"target {index}: error {err:.2e} m > {o.position_tolerance_m:g} m"
                         f" after {o.max_steps} steps holding on it"), fp, x


def _result(run: _Run, targets, loads, qm0, rows, status, message, t0) -> CLIKResult:
    n = len(targets)
    ns = run.robot.structure.n_springs
    qm, qk, x = np.full((n, 3), np.nan), np.full((n, ns), np.nan), np.full((n, 3), np.nan)
    for i, (fp, xi) in enumerate(rows):
        m = fp.motor_angles_rad
        qm[i] = wrap_angle(m) if run.robot.motor_limits_rad is None else m
        qk[i], x[i] = fp.spring_angles_rad, xi
    h = run.hist
    return CLIKResult(
        status=status, message=message, mode=run.opts.mode, targets_m=targets,
        load_N=np.asarray(loads, float), start_motor_angles_rad=np.asarray(qm0, float), motor_angles_rad=qm,
        spring_angles_rad=qk, ee_position_m=x,
        position_error_m=np.linalg.norm(x - targets, axis=1), steps=run.steps,
        fixed_point_iterations=run.fp_iterations,
        jacobian_evaluations=run.ev.jacobian_evaluations, fk_evaluations=run.ev.fk_evaluations,
        wall_time_s=time.perf_counter() - t0, time_s=np.array(h[0]), error_m=np.array(h[1]),
        target_error_m=np.array(h[2]), motor_history_rad=np.array(h[3]).reshape(-1, 3),
        target_index=np.array(h[4], dtype=int))


def _outside_limits(robot: Robot, motor_rows):
    """Message naming the first target whose motor angles break the robot's limits (the CLIK
    does not enforce them; whole turns are allowed), or None."""
    if robot.motor_limits_rad is None:
        return None
    for i, qm in enumerate(motor_rows):
        shifted = into_limits(qm, robot.motor_limits_rad)
        for j, (lo, hi) in enumerate(robot.motor_limits_rad):
            if not lo - ATOL_BOUND <= shifted[j] <= hi + ATOL_BOUND:
                return (f"target {i}: motor {j + 1} at {math.degrees(qm[j]):.2f} deg is outside"
                        f" its limits [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg")
    return None


def clik_path(robot: Robot, targets_m, load_N, options=None, *, start_motor_angles_rad=None,
              near_rad=None) -> CLIKResult:
    """Elastostatic CLIK along sampled targets under a known constant load (article Fig. 6).

    Starts from the rigid-IK motor angles at target 0 (the branch nearest ``near_rad``, e.g.
    the NLP's answer) unless ``start_motor_angles_rad`` is given. The reference goes from the
    loaded EE there to target 0 in ``approach_time_s``, then from each target to the next in
    ``sample_time_s``, holding on each until it is reached when ``settle``.

    Parameters
    ----------
    targets_m : (N, 3) EE targets, m.
    load_N : (3,) EE force, N, or (N, 3) one per target.
    options : CLIKOptions, optional.
    """
    t0 = time.perf_counter()
    opts = options or CLIKOptions()
    targets = np.atleast_2d(np.asarray(targets_m, float))
    if targets.ndim != 2 or targets.shape[1] != 3 or not np.all(np.isfinite(targets)):
        raise TaskError("targets_m must be finite, of shape (N, 3)")
    loads = np.broadcast_to(np.asarray(load_N, float), targets.shape)
    qm0 = (rigid_start(robot, targets[0], near_rad) if start_motor_angles_rad is None
           else np.asarray(start_motor_angles_rad, float))
    qm0 = np.full(3, np.nan) if qm0 is None else qm0
    run = _Run(robot, loads, opts, qm0)

    def done(rows, status, message):
        return _result(run, targets, loads, qm0, rows, status, message, t0)

    if not np.all(np.isfinite(qm0)):
        return done([], NOT_REACHED, "target 0 is out of the rigid arm's reach: no start")
    fp, prev = run.state()
    if not fp.ok:
        return done([], FIXED_POINT_FAILED, f"start: spring {fp.message}")
    rows, first_failure = [], None
    for i, target in enumerate(targets):
        run.set_load(loads[i])
        s, m, fp, x = _segment(run, i, prev, target,
                               opts.approach_time_s if i == 0 else opts.sample_time_s)
        if s in (FIXED_POINT_FAILED, DIVERGED) or (s != REACHED and opts.settle):
            return done(rows + [(fp, x)] * (s == NOT_REACHED), s, m)
        rows.append((fp, x))
        first_failure = first_failure or (None if s == REACHED else m)
        prev = target
    if first_failure:
        return done(rows, NOT_REACHED, first_failure)
    outside = _outside_limits(robot, [fp.motor_angles_rad for fp, _ in rows])
    if outside is not None:
        return done(rows, OUTSIDE_LIMITS, outside)
    return done(rows, REACHED, f"reached {len(targets)} target(s) to"
                               f" {opts.position_tolerance_m:g} m in {run.steps} steps")


def clik_pose(robot: Robot, target_m, load_N, options=None, *, start_motor_angles_rad=None,
              near_rad=None) -> CLIKResult:
    """Elastostatic CLIK to one target: :func:`clik_path` with N = 1."""
    return clik_path(robot, np.asarray(target_m, float).reshape(1, 3), load_N, options,
                     start_motor_angles_rad=start_motor_angles_rad, near_rad=near_rad)


__all__ = ["CLIKOptions", "CLIKResult", "Evaluator", "FixedPointOptions", "FixedPointResult",
           "clik_path", "clik_pose", "estimate_fixed_point", "rigid_start", "spring_fixed_point"]
