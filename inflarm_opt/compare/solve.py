"""Run the NLP and the article's iterative baseline on the same task and compare them.

Solver-layer glue: each ``compare_*`` function solves one task both ways and returns a
:class:`Comparison` with one :class:`MethodSummary` per method, every figure re-evaluated in
numpy on the shared model (:mod:`inflarm_opt.model.statics`), so that the two methods are judged by
the same yardstick: motor angles, EE error against the target (or load error against the
truth), spring-equilibrium residual, minimum safe pressure, wall time, iterations and
Jacobian evaluations.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field, fields

import numpy as np

from .. import baseline as bl
from ..baseline.clik import MAX_EULER_STEPS
from ..core.angles import wrap_angle
from ..core.errors import TaskError
from ..core.results import Result, jsonable
from ..core.verify import ATOL_BOUND
from ..model import kinematics as kin
from ..model import statics
from ..model.robot import Robot

#: Per-step arrays left out of the JSON (they are large; the plot uses them in memory).
HISTORY_NOT_SERIALIZED = ("motor_history_rad", "target_index")


@dataclass(frozen=True)
class MethodSummary:
    """One method's answer to a task, measured on the shared model.

    ``motor_angles_rad`` (3,) or (N, 3); ``ee_error_m`` the largest |x_e - target| (None for
    estimation); ``load_N`` (3,) or (N, 3) and ``load_error_N`` the largest |f - f_true|
    (estimation, when the truth is known); ``equilibrium_residual_Nm`` the largest
    |k q_k - J_k^T f|; ``min_pressure_kPa`` the lowest pressure keeping every link below M_w
    (max over samples); ``wall_time_s`` without one-time solver builds; ``iterations`` IPOPT
    iterations, or CLIK steps / fixed-point passes; ``jacobian_evaluations`` (baseline only);
    ``floor_clearance_m`` the lowest height above the robot's floor of the points it holds
    (min over samples; None: no floor). The article's loops do not know the floor: a baseline
    row below it keeps its own status, and its message says how far through the floor it is.
    """

    method: str
    status: str
    ok: bool
    message: str
    motor_angles_rad: np.ndarray
    ee_error_m: float | None
    load_N: np.ndarray | None
    load_error_N: float | None
    equilibrium_residual_Nm: float
    min_pressure_kPa: float
    wall_time_s: float
    iterations: int | None
    inner_iterations: int | None = None
    jacobian_evaluations: int | None = None
    floor_clearance_m: float | None = None

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class Comparison(Result):
    """The NLP (``methods[0]``) against one or more baseline runs on one task: a
    :class:`~inflarm_opt.core.results.Result` whose ``status`` and ``message`` are the NLP's
    (the comparison stands or falls with it; ``ok``: it has a verified NLP answer to compare
    against).

    ``agreement`` maps each baseline method to its largest wrapped motor-angle difference from
    the NLP (rad) and, for estimation, its largest load difference (N). ``nlp_result`` and
    ``baseline_results`` are the raw results (the CLIK's step history feeds the plot).
    """

    status: str = field(init=False)
    message: str = field(init=False)
    kind: str
    methods: tuple[MethodSummary, ...]
    agreement: dict
    nlp_result: object = field(repr=False)
    baseline_results: tuple = field(repr=False)
    settings: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "status", self.methods[0].status)
        object.__setattr__(self, "message", self.methods[0].message)

    @property
    def clik_tolerance_m(self) -> float | None:
        return self.settings.get("position_tolerance_m")

    @property
    def nlp(self) -> MethodSummary:
        return self.methods[0]

    @property
    def ok(self) -> bool:
        """The comparison has a verified NLP answer to compare against."""
        return self.nlp.ok

    def to_dict(self) -> dict:
        """JSON view; the baseline runs keep their error history, not their q_m history."""
        runs = [{k: v for k, v in jsonable(r).items() if k not in HISTORY_NOT_SERIALIZED}
                for r in self.baseline_results]
        return {"kind": self.kind, "status": str(self.status), "message": self.message,
                "ok": self.ok, "settings": jsonable(self.settings),
                "methods": [m.to_dict() for m in self.methods],
                "agreement": jsonable(self.agreement), "baseline_runs": runs}


def nominal(robot: Robot) -> Robot:
    """The robot without its ``stiffness_uncertainty``: the baseline has no spread, so both
    sides of a comparison solve at the nominal k (the NLP's wall time would otherwise hold the
    spread's analysis, some 0.4 s a pose)."""
    return robot if robot.stiffness_uncertainty is None else \
        dataclasses.replace(robot, stiffness_uncertainty=None)


def _max_abs(v) -> float:
    v = np.asarray(v, float)
    return float(np.max(np.abs(v))) if v.size and np.all(np.isfinite(v)) else math.inf


def measure(robot: Robot, motor_angles_rad, spring_angles_rad, load_N, targets_m=None,
            safety_factor: float = 1.0) -> dict:
    """Numpy figures of merit for N configurations (rows) under their loads.

    Returns a dict with ``ee_error_m`` (None without targets), ``equilibrium_residual_Nm`` and
    ``min_pressure_kPa`` (max over rows; inf when a row is missing) and
    ``floor_clearance_m`` (min over the rows answered; None without a floor or an answer).
    """
    qm = np.atleast_2d(np.asarray(motor_angles_rad, float))
    qk = np.atleast_2d(np.asarray(spring_angles_rad, float))
    f = np.broadcast_to(np.asarray(load_N, float), qm.shape)
    table = kin.flexible_dh(robot)
    ee, res, pmin, low = [], [], [], []
    for m, k, fi in zip(qm, qk, f):
        row = (np.full(3, np.nan), math.inf, math.inf)  # a missing answer
        if np.all(np.isfinite(m)) and np.all(np.isfinite(k)) and np.all(np.isfinite(fi)):
            q = robot.structure.assemble(m, k)
            row = (kin.forward_kinematics(q, table),
                   _max_abs(statics.equilibrium_residual(robot, q, fi)),
                   statics.required_pressure_kPa(robot, statics.link_moments(robot, q),
                                                 safety_factor))
            if robot.floor_z_m is not None:
                low.append(float(np.min(statics.floor_heights(robot, q))) - robot.floor_z_m)
        for out, v in zip((ee, res, pmin), row):
            out.append(v)
    err = None
    if targets_m is not None:
        d = np.linalg.norm(np.asarray(ee) - np.atleast_2d(np.asarray(targets_m, float)), axis=1)
        err = float(np.max(d)) if np.all(np.isfinite(d)) else math.inf
    return {"ee_error_m": err, "equilibrium_residual_Nm": max(res), "min_pressure_kPa": max(pmin),
            "floor_clearance_m": min(low) if low else None}


def _floor_note(message: str, clearance: float | None) -> str:
    """A baseline's message, with how far it passes through the floor (its loops do not know
    the floor; the NLP's checks refuse such an answer)."""
    if clearance is None or clearance >= -ATOL_BOUND:
        return message
    return f"{message}; passes {-clearance:.3g} m through the floor (the article's loop does" \
           " not know the floor)"


def _angle_gap(a, b) -> float:
    return _max_abs(wrap_angle(np.asarray(a, float) - np.asarray(b, float)))


def _clik_summary(robot, c: bl.CLIKResult, sf, squeeze) -> MethodSummary:
    m = measure(robot, c.motor_angles_rad, c.spring_angles_rad, c.load_N, c.targets_m, sf)
    qm = c.motor_angles_rad[0] if squeeze else c.motor_angles_rad
    return MethodSummary(
        method=f"CLIK {c.mode}", status=c.status, ok=c.ok,
        message=_floor_note(c.message, m["floor_clearance_m"]),
        floor_clearance_m=m["floor_clearance_m"],
        motor_angles_rad=qm, ee_error_m=m["ee_error_m"], load_N=None, load_error_N=None,
        equilibrium_residual_Nm=m["equilibrium_residual_Nm"],
        min_pressure_kPa=m["min_pressure_kPa"], wall_time_s=c.wall_time_s, iterations=c.steps,
        inner_iterations=c.fixed_point_iterations, jacobian_evaluations=c.jacobian_evaluations)


def _modes(modes):
    modes = (modes,) if isinstance(modes, str) else modes
    if not isinstance(modes, (tuple, list)) or not modes or \
            any(m not in bl.MODES for m in modes):
        raise TaskError(f"must be CLIK modes among {bl.MODES}, got {modes!r}", key="modes")
    return tuple(modes)


def _check_clik_options(options) -> None:
    if options is not None and not isinstance(options, bl.CLIKOptions):
        raise TaskError(f"must be a CLIKOptions or None, got {type(options).__name__}",
                        key="clik_options")


def _settings(options: bl.CLIKOptions | None) -> dict:
    o = options or bl.CLIKOptions()
    out = {k: v for k, v in dataclasses.asdict(o).items() if k not in ("mode", "fixed_point")}
    out["gain_per_s"] = {m: _options(o, m).gain for m in bl.MODES}
    return {**out, "fixed_point": dataclasses.asdict(o.fixed_point)}


def _options(options: bl.CLIKOptions | None, mode: str) -> bl.CLIKOptions:
    return dataclasses.replace(options or bl.CLIKOptions(), mode=mode)


def compare_pose(robot: Robot, target_m, load_N, safety_factor: float = 1.0, *,
                 clik_options: bl.CLIKOptions | None = None, modes=("6d",)) -> Comparison:
    """The pose NLP (:func:`solve.solve_pose`) against the CLIK to the same target.

    The CLIK starts from the rigid IK at the target on the branch nearest the NLP's answer
    (the first branch when the NLP has none) and runs to ``clik_options.position_tolerance_m``.

    Parameters
    ----------
    target_m, load_N : (3,) target (m) and EE force (N).
    clik_options : CLIKOptions; its ``mode`` is replaced by each of ``modes``.
    modes : CLIK forms to run, from ("6d", "position").
    """
    from ..pose.solve import solve_pose

    robot = nominal(robot)
    t0 = time.perf_counter()
    r = solve_pose(robot, target_m, load_N, safety_factor)
    robot = _at_answers_k(robot, r, r.load_N)  # k(p): the baseline takes k of the same pressure
    wall = time.perf_counter() - t0 - r.solver.build_time_s
    nlp = _nlp_summary(robot, r, r.load_N, r.target_m, safety_factor, wall)
    near = r.motor_angles_rad if r.ok else None
    runs = tuple(bl.clik_pose(robot, r.target_m, r.load_N, _options(clik_options, mode),
                              near_rad=near) for mode in _modes(modes))
    rows = tuple(_clik_summary(robot, c, safety_factor, True) for c in runs)
    agreement = {s.method: {"motor_angles_rad": _angle_gap(s.motor_angles_rad,
                                                           r.motor_angles_rad)}
                 for s in rows}
    return Comparison("pose", (nlp,) + rows, agreement, r, runs, _settings(clik_options))


def _at_answers_k(robot: Robot, r, loads) -> Robot:
    """A table robot at the k of the NLP's answer ``r``: its operating pressure's; for an answer
    without one (a failure: pressure_exceeded at k(hi), a pose at k(lo)), the pressure among
    its own, its minimum and the range's ends (clipped into the range) at which its angles are
    in equilibrium (it had kept the table's mean k: a residual of 0.16 Nm in the NLP's row)."""
    if not robot.stiffness_varies:
        return robot
    if r.operating_pressure_kPa is not None:
        return robot.at_pressure(r.operating_pressure_kPa)
    lo, hi = robot.pressure_range_kPa
    ps = [min(max(float(p), lo), hi) for p in (r.pressure_kPa, r.min_pressure_kPa, lo, hi)
          if p is not None and math.isfinite(p)]
    res = [measure(robot.at_pressure(p), r.motor_angles_rad, r.spring_angles_rad,
                   loads)["equilibrium_residual_Nm"] for p in ps]
    return robot.at_pressure(ps[int(np.argmin(res))])


def _nlp_summary(robot, r, loads, targets, safety_factor, wall) -> MethodSummary:
    """The NLP's row of a pose or trajectory comparison, measured on the shared model."""
    m = measure(robot, r.motor_angles_rad, r.spring_angles_rad, loads, targets, safety_factor)
    path = "IPOPT" if "ipopt" in r.solver.name else "Newton"  # what produced the numbers
    return MethodSummary(
        method=f"NLP ({path})", status=r.status, ok=r.ok, message=r.message,
        motor_angles_rad=r.motor_angles_rad, ee_error_m=m["ee_error_m"], load_N=None,
        load_error_N=None, equilibrium_residual_Nm=m["equilibrium_residual_Nm"],
        min_pressure_kPa=m["min_pressure_kPa"], wall_time_s=wall,
        iterations=r.solver.iterations, inner_iterations=r.solver.solves,
        floor_clearance_m=m["floor_clearance_m"])


def compare_trajectory(robot: Robot, targets_m, loads_N, safety_factor: float = 1.0, *,
                       clik_options: bl.CLIKOptions | None = None, modes=("6d",),
                       max_motor_step_rad=None) -> Comparison:
    """The trajectory NLP (one solve over all samples) against the CLIK along the same path.

    The CLIK starts from the rigid IK at sample 0 on the branch nearest the NLP's first
    sample, and holds on each sample until it is reached (``settle``), so both answers are
    judged at every sample.

    Parameters
    ----------
    targets_m : (N, 3) m; loads_N : (3,) or (N, 3) N.
    clik_options : CLIKOptions; its ``mode`` is replaced by each of ``modes``.
    """
    from ..trajectory.solve import solve_trajectory

    robot = nominal(robot)
    t0 = time.perf_counter()
    r = solve_trajectory(robot, targets_m, loads_N, safety_factor,
                         max_motor_step_rad=max_motor_step_rad)
    robot = _at_answers_k(robot, r, r.loads_N)  # k(p): the baseline at the same pressure's k
    wall = time.perf_counter() - t0 - r.timing_s.get("build", 0.0)
    nlp = _nlp_summary(robot, r, r.loads_N, r.targets_m, safety_factor, wall)
    near = r.motor_angles_rad[0] if r.ok else None
    runs = tuple(bl.clik_path(robot, r.targets_m, r.loads_N, _options(clik_options, mode),
                              near_rad=near) for mode in _modes(modes))
    rows = tuple(_clik_summary(robot, c, safety_factor, False) for c in runs)
    agreement = {s.method: {"motor_angles_rad": _angle_gap(s.motor_angles_rad,
                                                           r.motor_angles_rad)}
                 for s in rows}
    return Comparison("trajectory", (nlp,) + rows, agreement, r, runs, _settings(clik_options))


def compare_trajectory_task(task, *, clik_options: bl.CLIKOptions | None = None,
                            modes=("6d",)) -> Comparison:
    """:func:`compare_trajectory` on a parsed ``kind: trajectory`` task; a task that gives a
    time step (``speed_m_per_s`` with ``dt_s``) sets the CLIK's time between samples."""
    s = task.spec
    opts = clik_options or bl.CLIKOptions()
    if getattr(s, "dt_s", None):
        try:
            opts = dataclasses.replace(opts, sample_time_s=float(s.dt_s))
        except TaskError:  # the task's time between samples over the CLIK's Euler step
            n = float(s.dt_s) / opts.dt_s
            raise TaskError(f"the CLIK spends dt_s / --dt = {n:.3g} Euler steps of"
                            f" {opts.dt_s:g} s on each sample, over its"
                            f" {MAX_EULER_STEPS:,}: a smaller task dt_s ({s.dt_s:g} s) or a"
                            f" larger --dt compares it", getattr(task, "source", None),
                            "task.dt_s") from None
    step = getattr(s, "max_motor_step_deg", None)
    return compare_trajectory(task.robot, s.targets_m, s.loads_N, s.safety_factor,
                              clik_options=opts, modes=modes,
                              max_motor_step_rad=None if step is None else math.radians(step))


def _common_load_error(load, truth, mask):
    """The largest |f - f_true| over the readings ``mask`` answered: None without a truth,
    inf (shown "n/a") when none was answered."""
    if truth is None:
        return None
    if not mask.any():
        return math.inf
    return float(np.max(np.linalg.norm(load[mask] - truth[mask], axis=1)))


#: Comparisons of more readings than this show a progress bar (stderr, a terminal's).
PROGRESS_MIN_READINGS = 200


def _fixed_point_all(robot, qm, tau, opts: bl.FixedPointOptions):
    """The article's estimation fixed point on every reading; (runs, wall s, evaluator)."""
    ev = bl.Evaluator(robot, opts.backend)
    pairs = zip(qm, tau)
    if len(qm) > PROGRESS_MIN_READINGS:
        from tqdm import tqdm

        pairs = tqdm(pairs, total=len(qm), unit="reading", desc="fixed point", leave=False,
                     disable=None)
    t0 = time.perf_counter()
    runs = [bl.estimate_fixed_point(robot, a, t, opts, evaluator=ev) for a, t in pairs]
    return runs, time.perf_counter() - t0, ev


def _status_of(statuses, good) -> tuple[str, str]:
    """One status for N readings: ``good`` when all are, else the first other; and counts."""
    values, counts = np.unique(np.asarray(statuses, dtype=str), return_counts=True)
    text = ", ".join(f"{c} {v}" for v, c in zip(values, counts))
    bad = [s for s in statuses if s != good]
    return (good if not bad else str(bad[0])), f"{len(statuses)} reading(s): {text}"


def compare_estimate(robot: Robot, motor_angles_rad, motor_torques_Nm, pressure_kPa, *,
                     true_load_N=None, max_condition_number=None, noise=None,
                     ambiguity_seeds=None,
                     fixed_point_options: bl.FixedPointOptions | None = None) -> Comparison:
    """The estimation NLP (Newton on the square system, batched) against the fixed point.

    Parameters
    ----------
    motor_angles_rad, motor_torques_Nm : (N, 3) or (3,) readings (rad; load torques, Nm).
    pressure_kPa : float; true_load_N : optional (N, 3) or (3,) truth, N.
    max_condition_number, noise, ambiguity_seeds : the NLP's, as
        :func:`~inflarm_opt.estimation.solve.estimate_batch` takes them (None: its defaults).

    Each method's load error, residual and minimum pressure are taken over the readings it
    answered (the NLP's "solved"/"outside_validity", the fixed point's "converged"), so a
    failing baseline never hides the NLP's own numbers; the agreement between the two over
    the readings both answered.
    """
    from ..estimation import solve as est

    qm = np.atleast_2d(np.asarray(motor_angles_rad, float))
    tau = np.atleast_2d(np.asarray(motor_torques_Nm, float))
    truth = None if true_load_N is None else np.broadcast_to(
        np.asarray(true_load_N, float), qm.shape)
    kw = {k: v for k, v in (("max_condition_number", max_condition_number), ("noise", noise),
                            ("ambiguity_seeds", ambiguity_seeds)) if v is not None}
    robot = nominal(robot)
    batch, info = est.estimate_batch(robot, qm, tau, pressure_kPa, **kw)
    fopts = fixed_point_options or bl.FixedPointOptions()
    if robot.stiffness_varies:  # the article's loop takes one k: the reading's pressure's
        if np.ndim(pressure_kPa) and np.unique(np.asarray(pressure_kPa, float)).size > 1:
            raise TaskError("the fixed point takes one k: with a stiffness table, compare"
                            " readings at one pressure", key="pressure_kPa")
        robot = robot.at_pressure(float(np.ravel(pressure_kPa)[0]))
    runs, fp_wall, ev = _fixed_point_all(robot, qm, tau, fopts)
    fp_ok = np.array([r.ok for r in runs])
    # a reading the fixed point did not converge on has no answer (nan, null in the JSON,
    # a gap in the figure), as the NLP's failed ones: its last iterate is no estimate
    fp_load = np.where(fp_ok[:, None], np.array([r.load_N for r in runs]), math.nan)
    fp_qk = np.where(fp_ok[:, None], np.array([r.spring_angles_rad for r in runs]), math.nan)
    both = batch.answered & fp_ok
    rows = []
    for name, status, msg, ok, load, qk, wall, its, own in (
            ("NLP (Newton)", *_nlp_status(est, batch, kw), batch.load_N,
             batch.spring_angles_rad, info.solve_time_s, None, batch.answered),
            ("fixed point", *_status_of([r.status for r in runs], bl.CONVERGED),
             bool(fp_ok.all()), fp_load, fp_qk, fp_wall, sum(r.iterations for r in runs),
             fp_ok)):
        m = measure(robot, qm[own], qk[own], load[own], None) if own.any() else {
            "equilibrium_residual_Nm": math.inf, "min_pressure_kPa": math.inf,
            "floor_clearance_m": None}
        if own is fp_ok:  # the baseline's row: the NLP's message names its own
            msg = _floor_note(msg, m["floor_clearance_m"])
        rows.append(MethodSummary(
            method=name, status=status, ok=ok, message=msg, motor_angles_rad=_squeeze(qm),
            floor_clearance_m=m["floor_clearance_m"],
            ee_error_m=None, load_N=_squeeze(load),
            load_error_N=_common_load_error(load, truth, own),
            equilibrium_residual_Nm=m["equilibrium_residual_Nm"],
            min_pressure_kPa=m["min_pressure_kPa"], wall_time_s=wall, iterations=its,
            inner_iterations=None,
            jacobian_evaluations=None if its is None else ev.jacobian_evaluations))
    gap = {"load_N": _max_abs(batch.load_N[both] - fp_load[both]) if both.any() else math.inf,
           "spring_angles_rad": _max_abs(batch.spring_angles_rad[both] - fp_qk[both])
           if both.any() else math.inf, "readings_compared": int(both.sum())}
    return Comparison("estimate", tuple(rows), {"fixed point": gap},
                      _EstimateRaw(batch, truth), tuple(runs),
                      {"fixed_point": dataclasses.asdict(fopts)})


@dataclass(frozen=True)
class _EstimateRaw:
    """The NLP side of an estimate comparison: the batch of estimates and the truth."""

    batch: object
    true_load_N: np.ndarray | None
    times_s: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {"status": jsonable(self.batch.status), "load_N": jsonable(self.batch.load_N)}


def _squeeze(a):
    a = np.asarray(a, float)
    return a[0] if a.shape[0] == 1 else a


def _nlp_status(est, batch, kw):
    """(status, message, ok) of the batch: a single reading's own, or a log's summary."""
    if len(batch) == 1:
        r = est.reading_result(batch, 0, kw.get("max_condition_number",
                                                est.MAX_CONDITION_NUMBER))
        return r.status, r.message, r.ok
    status, msg = est.log_status(batch)
    return status, msg, status == est.SOLVED


def compare_estimate_task(task, *, fixed_point_options=None) -> Comparison:
    """:func:`compare_estimate` on a parsed ``kind: estimate`` task (one reading or a log)."""
    from ..core.errors import TaskError

    s = task.spec
    if s.shared_load:
        raise TaskError("compare estimates each reading; the article's fixed point has no"
                        " shared-load (least-squares) form", task.source, "task.shared_load")
    opts = s.reading_options()  # the task's settings, as estimate takes them
    c = compare_estimate(task.robot, s.motor_angles_rad, s.motor_torques_Nm,
                         s.pressure_kPa, true_load_N=s.true_load_N,
                         max_condition_number=opts["max_condition_number"],
                         noise=opts["noise"], ambiguity_seeds=opts["ambiguity_seeds"],
                         fixed_point_options=fixed_point_options)
    if s.times_s is not None:  # a log: its readings' times for the figure
        c = dataclasses.replace(c, nlp_result=dataclasses.replace(
            c.nlp_result, times_s=np.asarray(s.times_s, float)))
    return c



def compare(task, *, clik_options: bl.CLIKOptions | None = None, modes=("6d",)) -> Comparison:
    """The NLP against the article's iterative algorithm on a loaded task file.

    Pose and trajectory tasks run the elastostatic CLIK, estimate tasks the estimation fixed
    point; both answers are re-measured on the same numpy model.

    Parameters
    ----------
    task : Task
        From :func:`inflarm_opt.load_task`, of kind pose, trajectory or estimate.
    clik_options : CLIKOptions, optional
        Settings of the CLIK (pose, trajectory) and of its fixed point (estimate)
        (``inflarm_opt.baseline.CLIKOptions``: gains in 1/s, time steps in s, tolerances in
        m); its ``mode`` is replaced by each of ``modes``.
    modes : tuple of str, default ("6d",)
        CLIK forms to run, from ("6d", "position"); ignored for estimate tasks.

    Returns
    -------
    Comparison
        ``methods[0]`` is the NLP, the others the baseline runs, each a ``MethodSummary``
        (``ee_error_m`` m, ``load_error_N`` N, ``equilibrium_residual_Nm`` Nm,
        ``min_pressure_kPa`` kPa, ``wall_time_s`` s, iterations); ``agreement`` their gaps
        to the NLP (motor angles, rad; loads, N).

    Raises
    ------
    TaskError
        A task of another kind, or a shared-load estimate (the fixed point has no such form).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> c = ia.compare(ia.load_task("problems/paper_pose.yaml"), modes=("position",))
    >>> [(m.method, str(m.status)) for m in c.methods]
    [('NLP (Newton)', 'solved'), ('CLIK position', 'reached')]
    >>> c.agreement["CLIK position"]["motor_angles_rad"] < 1e-5   # rad
    True
    >>> c = ia.compare(ia.load_task("problems/paper_estimate.yaml"))
    >>> [(m.method, str(m.status)) for m in c.methods]
    [('NLP (Newton)', 'solved'), ('fixed point', 'converged')]
    >>> c.agreement["fixed point"]["load_N"] < 1e-9   # N
    True
    """
    from ..core.tasks import Task

    _check_clik_options(clik_options)
    _modes(modes)
    if not isinstance(task, Task):
        raise TaskError(f"must be a Task (from load_task), got {type(task).__name__}",
                        key="task")
    if task.kind == "pose":
        s = task.spec
        return compare_pose(task.robot, s.target_m, s.load_N, s.safety_factor,
                            clik_options=clik_options, modes=modes)
    if task.kind == "trajectory":
        return compare_trajectory_task(task, clik_options=clik_options, modes=modes)
    if task.kind == "estimate":
        fp = (clik_options or bl.CLIKOptions()).fixed_point
        return compare_estimate_task(task, fixed_point_options=fp)
    raise TaskError(f"compare takes pose, trajectory or estimate tasks, got {task.kind!r}",
                    task.source, "task.kind")
