"""``inflarm compare --link-model``: one task solved with two link models side by side.

The task's robot (its links as they are) against the same arm whose links use another model:
the article's one hinge, or a chain of n hinges fitted to eq. 1
(:class:`~inflarm_opt.model.robot.BeamLinkModel`). Each answer is its job's own, verified as
that job verifies it; the comparison adds what the choice moves: the motor angles, the minimum
pressure, and where the end effector lands when one model's motor angles drive the other
model's arm (forward statics, :func:`~inflarm_opt.forward.solve.simulate`), the error a user
makes by compensating with the wrong model. For an estimate, the loads and EE positions the two
models read from the same motor readings.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..core.angles import wrap_angle
from ..core.errors import TaskError
from ..core.results import Result, jsonable
from ..core.status import Status
from ..model.beam import MAX_HINGES
from ..model.link import probe_stiffness, young_modulus_from_stiffness
from ..model.robot import BeamLinkModel, Link, Robot

#: The article's bench (section 4): the probe 0.5 m from the clamp of its 0.6 m link, the hinge
#: 0.03 m from it. A link is read on the same bench scaled to its length (the probe at 5/6 of
#: it) with its own hinge offset: a beam link turned into the article's one hinge gets the k
#: this bench would measure on it.
ARTICLE_PROBE_M, ARTICLE_LENGTH_M, ARTICLE_HINGE_M = 0.5, 0.6, 0.03


def bench_of(link: Link) -> tuple[float, float]:
    """(probe, hinge) distances from the clamp, m, of the article's bench scaled to ``link``:
    (0.5, 0.03) for the article's link."""
    return link.length_m * ARTICLE_PROBE_M / ARTICLE_LENGTH_M, link.hinge_offset_m


def parse_link_model(text: str):
    """``article`` (None) or a hinge count 1..MAX_HINGES, from the command line."""
    if text == "article":
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_HINGES:
        raise TaskError(f"--link-model must be article or a hinge count from 1 to {MAX_HINGES},"
                        f" got {text!r}", source="command line")
    return n


def model_name(link: Link) -> str:
    return "article" if link.link_model is None else f"{link.link_model.hinges}-hinge"


def with_link_model(robot: Robot, hinges: int | None) -> Robot:
    """``robot`` with both links as ``hinges`` hinges fitted to eq. 1 (None: the article's hinge).

    A beam link keeps its E and nu; an article link becomes the beam whose E the article's
    bench reads from its mean k (of its two springs: one E per tube) at the robot's beam
    pressure (:func:`~inflarm_opt.model.link.young_modulus_from_stiffness`; k_bar = 172.71
    Nm/rad gives about 135 MPa); the bench is the article's scaled to the link
    (:func:`bench_of`: probe at 5/6 of its length, the hinge at its own offset; 0.5 and 0.03 m
    for the article's link), and a stiffness table gives its k at that pressure. A beam link
    becomes the article's hinge with the k that bench would measure on it
    (:func:`~inflarm_opt.model.link.probe_stiffness`): the two conversions are each other's
    inverse.
    """
    try:
        links = _links_as(robot, hinges)
        return dataclasses.replace(robot, links=tuple(links), stiffness_uncertainty=None)
    except TaskError as e:  # the robot is valid; a link of it as that model is not
        which, _, field = (e.key or "").partition(".")
        what = f"{which} as a {hinges}-hinge beam" if which else f"as {hinges}-hinge beams"
        field = field.rsplit(".", 1)[-1] if field != "link_model" else ""  # (the whole model)
        raise TaskError(f"the robot's {what}: {field + ' ' if field else ''}{e.reason}",
                        key="--link-model") from None


def _links_as(robot: Robot, hinges: int | None) -> list:
    """The links of :func:`with_link_model` (a TaskError keyed ``links[i]...`` for a link that
    cannot be that model)."""
    p = robot.beam_pressure_kPa
    links = []
    source = robot.at_pressure(p) if robot.stiffness_varies else robot
    for i, lk in enumerate(source.links):
        try:
            links.append(_link_as(lk, hinges, p))
        except TaskError as e:
            raise TaskError(e.reason, key=f"links[{i}].{e.key}" if e.key else f"links[{i}]") \
                from None
    return links


def _link_as(lk, hinges, p):
    """One link as ``hinges`` hinges (None: the article's hinge) at the beam pressure p."""
    geometry = {"length_m": lk.length_m, "radius_m": lk.radius_m,
                "wall_thickness_m": lk.wall_thickness_m, "mass_kg": lk.mass_kg}
    probe, hinge = bench_of(lk)
    if hinges is None:
        m = lk.link_model
        if m is None:
            return lk
        pk = p if m.pressure_kPa is None else m.pressure_kPa  # the link's own, if set
        k = probe_stiffness(m.young_modulus_MPa * 1e6, pk * 1e3, lk.radius_m,
                            lk.wall_thickness_m, probe, hinge, m.poisson_ratio,
                            m.shear_coefficient)
        return Link(hinge_offset_m=hinge, stiffness_Nm_per_rad=(k, k), **geometry)
    base = lk.link_model
    if base is None:  # the E at which the article's bench would measure this k
        k = float(np.mean(lk.stiffness_Nm_per_rad))
        nu = BeamLinkModel().poisson_ratio
        E = young_modulus_from_stiffness(k, p * 1e3, lk.radius_m, lk.wall_thickness_m,
                                         probe, hinge, nu)
        base = BeamLinkModel(young_modulus_MPa=E / 1e6, poisson_ratio=nu)
    return Link(link_model=dataclasses.replace(base, hinges=int(hinges)), hinge_offset_m=hinge,
                **geometry)


@dataclass(frozen=True)
class ModelAnswer:
    """One link model's answer to the task (see :class:`LinkModelComparison`)."""

    model: str
    n_joints: int
    status: str
    ok: bool
    message: str
    motor_angles_rad: np.ndarray
    min_pressure_kPa: float
    ee_position_m: np.ndarray
    load_N: np.ndarray | None
    wall_time_s: float

    def to_dict(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class LinkModelComparison(Result):
    """The task under two link models: a :class:`~inflarm_opt.core.results.Result` (``status``
    the first failed answer's, ``not_converged`` when both hold but a difference could not be
    computed, a model's forward statics having found no equilibrium; else the first answer's).

    ``answers`` (the task's robot first); ``differences``: ``motor_angles_deg`` the largest
    wrapped motor-angle gap, ``min_pressure_kPa`` the second minus the first, and for pose and
    trajectory tasks ``ee_miss_m`` (the first model's motor angles on the second model's arm:
    the largest distance of its EE from the target) and ``ee_miss_reverse_m`` (the other way
    round); for an estimate ``load_N`` and ``ee_position_m``, the largest gaps; for a pose
    ``same_branch``, whether the second answer is on the first one's IK branch.
    """

    status: str = field(init=False)
    message: str = field(init=False)
    kind: str
    answers: tuple[ModelAnswer, ModelAnswer]
    differences: dict
    results: tuple = field(repr=False, default=())

    def __post_init__(self):
        bad = next((a for a in self.answers if not a.ok), None)
        if bad is not None:
            status, msg = bad.status, f"{bad.model}: {bad.message}"
        elif not self._comparable:
            status = str(Status.NOT_CONVERGED)
            msg = "the two link models' answers could not be compared (a difference is not finite)"
        else:  # (a held comparison's message had been the not-comparable one)
            status = self.answers[0].status
            gaps = ", ".join(f"{k} {v:.4g}" for k, v in self.differences.items()
                             if not isinstance(v, bool))
            msg = (f"both link models answer ({self.answers[0].model}, {self.answers[1].model});"
                   f" the second against the first: {gaps}")
        object.__setattr__(self, "status", status)
        object.__setattr__(self, "message", msg)

    @property
    def _comparable(self) -> bool:
        return all(math.isfinite(v) for v in self.differences.values()
                   if not isinstance(v, bool))

    @property
    def ok(self) -> bool:
        return all(a.ok for a in self.answers) and self._comparable

    def to_dict(self) -> dict:
        return {"kind": self.kind, "status": str(self.status), "message": self.message,
                "ok": self.ok, "answers": [a.to_dict() for a in self.answers],
                "differences": jsonable(self.differences)}


def same_branch(r, like):
    """Pose answer ``r``'s motor angles and minimum pressure on the branch of ``like`` (the
    first model's answer) when ``r`` found that branch among its alternatives, else r's own:
    the two models are compared on one IK branch, not on whichever is lowest for each."""
    if like is None or not r.ok or r.branch == like.branch:
        return r.motor_angles_rad, r.min_pressure_kPa
    for a in r.alternatives:
        if a.branch == like.branch:
            return a.motor_angles_rad, a.min_pressure_kPa
    return r.motor_angles_rad, r.min_pressure_kPa  # not found: the caller flags the branches


def _solve(task, robot, like=None):
    """(answer fields, motor angles (N, 3), EE (N, 3), targets (N, 3), loads (N, 3));
    ``like``: the first model's result, whose branch the second follows."""
    from ..estimation.solve import estimate
    from ..pose.solve import solve_pose
    from ..trajectory.solve import solve_trajectory

    s, kind = task.spec, task.kind
    t0 = time.perf_counter()
    if kind == "pose":
        r = solve_pose(robot, s.target_m, s.load_N, s.safety_factor)
        wall = time.perf_counter() - t0
        qm, pmin = same_branch(r, like)
        if qm is not r.motor_angles_rad:
            r = dataclasses.replace(r, message=f"on branch '{like.branch}', one of its search's"
                                    f" stable equilibria (its lowest pressure: '{r.branch}')")
        tg, ld = np.atleast_2d(s.target_m), np.atleast_2d(s.load_N)
        ee = np.atleast_2d(r.ee_position_m) if qm is r.motor_angles_rad else tg
        return (r, pmin, None, wall), np.atleast_2d(qm), ee, tg, ld
    if kind == "trajectory":
        step = getattr(s, "max_motor_step_deg", None)
        kw = {"max_motor_step_rad": None if step is None else math.radians(step)}
        r = None
        if like is not None and like.ok:  # the first model's motor angles: its branch
            guess = robot.structure.assemble(like.motor_angles_rad,
                                             np.zeros((like.n_samples, robot.structure.n_springs)))
            r = solve_trajectory(robot, s.targets_m, s.loads_N, s.safety_factor,
                                 initial_guess=guess, **kw)
        if r is None or not r.ok:
            r = solve_trajectory(robot, s.targets_m, s.loads_N, s.safety_factor, **kw)
        wall = time.perf_counter() - t0
        return (r, r.min_pressure_kPa, None, wall), r.motor_angles_rad, r.ee_position_m, \
            np.asarray(r.targets_m, float), np.asarray(r.loads_N, float)
    if kind == "estimate" and not s.is_log and not s.shared_load:
        r = estimate(robot, np.ravel(s.motor_angles_rad), np.ravel(s.motor_torques_Nm),
                     float(np.ravel(s.pressure_kPa)[0]), **s.reading_options())
        wall = time.perf_counter() - t0
        return (r, r.min_pressure_kPa, r.load_N, wall), np.atleast_2d(r.motor_angles_rad), \
            np.atleast_2d(r.ee_position_m), None, None
    raise TaskError("--link-model compares pose, trajectory and single-reading estimate tasks",
                    source="command line")


def _miss(robot: Robot, motor, targets, loads, pressure_kPa=None) -> float:
    """Largest |EE - target| of ``robot`` at the given motor angles under the loads, m (inf
    where forward statics finds no verified equilibrium); ``pressure_kPa``: the pressure whose
    k a stiffness table gives (that of the robot's own answer)."""
    from ..forward.solve import simulate

    worst = 0.0
    p = pressure_kPa if robot.stiffness_varies else None
    for qm, t, f in zip(motor, targets, loads):
        sim = simulate(robot, qm, f, pressure_kPa=p)
        if not sim.ok:
            return math.inf
        worst = max(worst, float(np.linalg.norm(sim.ee_position_m - t)))
    return worst


def compare_link_models(task, hinges: int | None) -> LinkModelComparison:
    """Solve ``task`` with its robot and with :func:`with_link_model` (``hinges``), both at
    the nominal k (without the robot's ``stiffness_uncertainty``: the other model has none)."""
    from .solve import nominal

    robots = (nominal(task.robot), with_link_model(task.robot, hinges))
    answers, runs = [], []
    for robot in robots:
        (r, pmin, load, wall), qm, ee, tg, ld = _solve(task, robot, runs[0][0] if runs else None)
        answers.append(ModelAnswer(
            model=model_name(robot.links[0]) if model_name(robot.links[0]) ==
            model_name(robot.links[1]) else "mixed", n_joints=robot.structure.n_joints,
            status=str(r.status), ok=bool(r.ok), message=r.message,
            motor_angles_rad=qm[0] if len(qm) == 1 else qm, min_pressure_kPa=float(pmin),
            ee_position_m=ee[0] if len(ee) == 1 else ee, load_N=load, wall_time_s=wall))
        runs.append((r, qm, ee, tg, ld))
    (ra, qa, ea, tg, ld), (rb, qb, eb, _, _) = runs
    diff = {"min_pressure_kPa": answers[1].min_pressure_kPa - answers[0].min_pressure_kPa}
    if task.kind == "pose" and ra.ok and rb.ok:  # did the second answer follow the first's?
        diff["same_branch"] = rb.branch == ra.branch or any(
            a.branch == ra.branch for a in rb.alternatives)
    if ra.ok and rb.ok:
        diff["motor_angles_deg"] = float(np.degrees(np.max(np.abs(wrap_angle(qb - qa)))))
        if tg is not None:
            diff["ee_miss_m"] = _miss(robots[1], qa, tg, ld, getattr(rb, "pressure_kPa", None))
            diff["ee_miss_reverse_m"] = _miss(robots[0], qb, tg, ld,
                                              getattr(ra, "pressure_kPa", None))
        else:
            diff["load_N"] = float(np.linalg.norm(answers[1].load_N - answers[0].load_N))
            diff["ee_position_m"] = float(np.max(np.linalg.norm(eb - ea, axis=-1)))
    else:
        diff["motor_angles_deg"] = math.nan
    return LinkModelComparison(task.kind, tuple(answers), diff, (ra, rb))


def table(c: LinkModelComparison) -> str:
    """The comparison as text: one line per model, then what the choice moves."""
    a, b = c.answers
    lines = [f"compare ({c.kind} task): link model {a.model} ({a.n_joints} joints) against"
             f" {b.model} ({b.n_joints} joints)",
             f"{'model':<10} {'status':<14} {'motor angles [deg]':<27} {'p_min [kPa]':>11}"
             f" {'wall [ms]':>10}"]
    for m in c.answers:
        q = np.asarray(m.motor_angles_rad, float)
        angles = (" ".join(f"{v:8.3f}" for v in np.degrees(q)) if q.ndim == 1
                  else f"({q.shape[0]} samples, see --json)")
        lines.append(f"{m.model:<10} {m.status:<14} {angles:<27} {m.min_pressure_kPa:>11.3f}"
                     f" {m.wall_time_s * 1e3:>10.1f}")
    d = c.differences
    if d.get("same_branch") is False:
        lines.append(f"note: the {b.model} arm has no answer on the {a.model} answer's IK branch;"
                     " the figures below compare two branches")
    lines.append(f"motor angles differ by up to {d['motor_angles_deg']:.3f} deg; the minimum"
                 f" pressure by {d['min_pressure_kPa']:+.3f} kPa")
    if "ee_miss_m" in d:
        lines.append(f"{a.model}'s motor angles on the {b.model} arm miss the target by"
                     f" {d['ee_miss_m'] * 1e3:.2f} mm ({b.model}'s on the {a.model} arm:"
                     f" {d['ee_miss_reverse_m'] * 1e3:.2f} mm)")
    if "load_N" in d:
        lines.append(f"the same readings: loads {d['load_N']:.3f} N apart, EE positions"
                     f" {d['ee_position_m'] * 1e3:.2f} mm apart")
    lines += [f"  {m.model}: {m.message}" for m in c.answers]
    lines.append("wall: each model's solve, its one-time builds included (the timings are in"
                 " scripts/bench_link_models.py)")
    return "\n".join(lines)


__all__ = ["LinkModelComparison", "compare_link_models", "parse_link_model", "table",
           "with_link_model"]
