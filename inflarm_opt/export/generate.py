"""C code for a controller: the estimation and the pose solve of one robot structure.

:func:`export` writes a folder that builds with a C compiler alone (no CasADi, no Python):

* ``inflarm_model.c`` / ``.h``: CasADi-generated functions of the model (the same statics as
  every job: :mod:`inflarm_opt.model.statics`) — Newton steps on the estimation's and the
  pose's square systems with their guesses inside, and the quantities the checks need;
* ``inflarm.c`` / ``inflarm.h``: the controller's API — the robot's numbers as a struct
  (``inflarm_robot``, defaults from the exported robot), one reading and a batch of readings
  to load, spring angles, EE position, link moments, minimum pressure and a status code; the
  pose (target, load, optional warm start) to motor angles, spring angles, minimum pressure
  and a status code; every answer checked (residuals, springs within +-90 deg, stability from
  the eigenvalues of the springs' stiffness under load, the condition number of J_m^T);
* ``test_inflarm.c``, ``golden_estimate.csv``, ``golden_pose.csv``: a test program that runs
  both on inputs and outputs the Python side computed, and reports the largest difference
  and the readings per second;
* ``Makefile`` (``make test``) and ``README.md``.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import casadi as ca
import numpy as np

from ..core import io
from ..core.compiled import newton_steps
from ..core.errors import TaskError
from ..model import kinematics as kin
from ..model import link as link_model
from ..model import statics
from ..model.params import params_from_vector, robot_layout
from ..model.robot import SPRING_LIMIT_RAD, Robot, Structure
from . import c_sources

#: Newton steps per round in the exported code and the rounds at most (as the Python jobs).
STEPS, ROUNDS = 4, 8
#: The exported checks' tolerances (as inflarm_opt.core.verify).
RESIDUAL_TOL = 1e-9
#: C status codes, in the order the checks are asked (as the Python estimation's statuses).
STATUS_CODES = {"solved": 0, "outside_validity": 1, "unstable": 2, "not_converged": 3,
                "unobservable": 4, "torque_limit": 5}


def _link_values(structure: Structure, arm, msq):
    """Per link: the largest hinge moment (Nm), symbolic."""
    out = []
    for i in range(structure.n_links):
        hs = list(structure.hinges_of_link(i))
        m = msq[hs[0]]
        for h in hs[1:]:
            m = ca.fmax(m, msq[h])
        out.append(ca.sqrt(m))
    return ca.vertcat(*out)


def _min_pressures(structure, arm, moments):
    return ca.vertcat(*[link_model.min_pressure_kPa(moments[i], arm.radius[i],
                                                    arm.wrinkling_coefficient)
                        for i in range(structure.n_links)])


def model_functions(structure: Structure) -> list[ca.Function]:
    """The CasADi Functions the export generates as C (names ``inflarm_gen_*``)."""
    from ..estimation import problem as est
    from ..pose import search

    ns, nj, nm = structure.n_springs, structure.n_joints, structure.n_motors
    # estimation: par = [q_m; tau_m; robot] here, [cos q_m; sin q_m; tau_m; robot] in the C
    # (_trig_as_inputs); the guess is never a root, so its residual is not asked
    e_res = _trig_as_inputs(est._residual_function(structure), 1, nm)
    e_first = newton_steps("estimate", e_res, est.NEWTON_STEPS, check_start=False,
                           guess=_trig_as_inputs(est._guess_function(structure), 0, nm))
    e_steps = newton_steps("estimation_newton", e_res, est.NEWTON_STEPS)
    x = ca.SX.sym("x", est.n_unknowns(structure))
    par = ca.SX.sym("par", est.layout(structure).size)
    pk = ca.SX.sym("p_kPa")
    pb = est.layout(structure).unpack(par)
    arm = params_from_vector(structure, pb["robot"])
    xb = est.unknowns(structure).unpack(x)
    q = structure.assemble(pb["motor"], xb["springs"])
    f = xb["load"]
    J = statics.jacobian(arm, q)
    moments = _link_values(structure, arm, statics.link_moments_squared(arm, q))
    mw = ca.vertcat(*[statics.wrinkling_moment(arm, pk, i) for i in range(structure.n_links)])
    qk = xb["springs"]
    H = ca.jacobian(statics.equilibrium_residual(arm, q, f, J), qk)
    A = ca.horzcat(*[J[:3, m] for m in structure.motor_joints]).T  # J_m^T (3 x 3)
    q0 = structure.assemble(pb["motor"], ca.SX.zeros(ns))
    J0 = statics.jacobian(arm, q0)
    A0 = ca.horzcat(*[J0[:3, m] for m in structure.motor_joints]).T
    e_out = ca.Function(
        "inflarm_gen_estimate_outputs", [x, par, pk],
        [statics.ee_position(arm, q), kin.forward_kinematics(pb["motor"], kin.rigid_dh(arm)),
         moments, mw, _min_pressures(structure, arm, moments), 0.5 * (H + H.T), A,
         statics.motor_torque_residual(arm, q, f, pb["torques"], J),
         statics.equilibrium_residual(arm, q, f, J), statics.spring_torques(arm, q),
         ca.mmin(statics.floor_heights(arm, q))],
        {"cse": True})
    e_out = _trig_as_inputs(e_out, 1, nm)
    e_rigid = _trig_as_inputs(ca.Function("inflarm_gen_estimate_rigid_jacobian", [par], [A0]),
                              0, nm)
    # the restarts' starts (estimation.solve.RESTARTS after the log's nearest answered
    # reading): the rigid arm's load undeflected, and its first spring step reversed
    f0 = statics.load_from_motor_torques(arm, q0, pb["torques"], J0,
                                         est.GUESS_REGULARIZATION_M2)
    e_restarts = _trig_as_inputs(ca.Function(
        "inflarm_gen_estimate_restarts", [par],
        [ca.vertcat(f0, ca.SX.zeros(ns)), ca.vertcat(f0, -statics.spring_step(arm, q0, f0, J0))],
        {"cse": True}), 0, nm)
    # pose: par = [target; load; robot]
    lay = search.layout(structure)
    pp = ca.SX.sym("par", lay.size)
    b = lay.unpack(pp)
    parm = params_from_vector(structure, b["robot"])
    branches, _ = kin.rigid_ik_branches(parm, b["target"])
    qr = structure.assemble(branches[0], ca.SX.zeros(ns))
    guess = ca.Function("pose_guess", [pp], [structure.assemble(
        branches[0], statics.spring_step(parm, qr, b["load"]))])
    residual = search.residual_function(structure)
    p_first = newton_steps("inflarm_gen_pose_first", residual, STEPS, guess=guess)
    p_steps = newton_steps("inflarm_gen_pose_steps", residual, STEPS)
    qs = ca.SX.sym("q", nj)
    Jp = statics.jacobian(parm, qs)
    pm = _link_values(structure, parm, statics.link_moments_squared(parm, qs))
    Hp = ca.jacobian(statics.equilibrium_residual(parm, qs, b["load"], Jp),
                     ca.vertcat(*[qs[k] for k in structure.spring_joints]))
    p_out = ca.Function(
        "inflarm_gen_pose_outputs", [qs, pp],
        [statics.ee_position(parm, qs), pm, _min_pressures(structure, parm, pm),
         0.5 * (Hp + Hp.T), statics.equilibrium_residual(parm, qs, b["load"], Jp),
         statics.motor_load_torques(parm, qs, b["load"], Jp),
         ca.mmin(statics.floor_heights(parm, qs))],
        {"cse": True})
    rename = [_dense(e_first, "inflarm_gen_estimate_first"),
              _dense(e_steps, "inflarm_gen_estimate_steps")]
    return rename + [_dense(f) for f in (e_out, e_rigid, e_restarts, p_first, p_steps, p_out)]


def _trig_as_inputs(fn: ca.Function, arg: int, n: int) -> ca.Function:
    """``fn`` (SX) with the first ``n`` entries a of its input ``arg`` entering only through
    cos(a) and sin(a), which become inputs: that input is [cos a (n); sin a (n); the rest].

    The exported estimation's motor angles are fixed for a reading: their cosines and sines
    are computed once, not in every Newton step (each step is its own generated function, so
    CasADi's common subexpressions do not reach across them). The graph is rebuilt node by node
    with sin(a_i) and cos(a_i) replaced; an angle used any other way is a RuntimeError (a
    model change the export must follow)."""
    ins = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    outs = fn.call(ins)
    old, size = ins[arg], ins[arg].numel()
    new = ca.SX.sym(fn.name_in(arg), size + n)
    cos, sin, rest = new[:n], new[n:2 * n], new[2 * n:]
    angle = {old[i].element_hash(): i for i in range(n)}
    memo = {old[i].element_hash(): rest[i - n] for i in range(n, size)}
    unary = {ca.OP_SIN: sin, ca.OP_COS: cos}

    def rebuild(e):
        stack = [e]
        while stack:
            v = stack[-1]
            h = v.element_hash()
            if h in memo:
                stack.pop()
                continue
            if v.is_symbolic() or v.is_constant():
                memo[h] = v
                stack.pop()
                continue
            op, deps = v.op(), [v.dep(k) for k in range(v.n_dep())]
            if op in unary and deps[0].element_hash() in angle:
                memo[h] = unary[op][angle[deps[0].element_hash()]]
                stack.pop()
                continue
            todo = [d for d in deps if d.element_hash() not in memo]
            if todo:
                stack.extend(todo)
                continue
            a = [memo[d.element_hash()] for d in deps]
            memo[h] = ca.SX.unary(op, a[0]) if len(a) == 1 else ca.SX.binary(op, a[0], a[1])
            stack.pop()
        return memo[e.element_hash()]

    rebuilt = []
    for o in outs:
        o = ca.SX(o)
        vals = [rebuild(o.nz[k]) for k in range(o.nnz())]
        r = ca.SX(o.sparsity(), ca.vertcat(*vals) if vals else ca.SX(0, 1))
        if any(ca.depends_on(r, old[i]) for i in range(n)):
            raise RuntimeError(f"{fn.name()}: an angle enters other than by its cos and sin")
        rebuilt.append(r)
    ins[arg] = new
    return ca.Function(fn.name(), ins, rebuilt, {"cse": True})


def _dense(fn: ca.Function, name: str | None = None) -> ca.Function:
    """``fn`` (renamed ``name``) with every input and output dense: generated C stores only
    the structural nonzeros, and the hand-written C reads full column-major arrays."""
    sym = ca.MX.sym if fn.is_a("MXFunction") else ca.SX.sym
    ins = [sym(fn.name_in(i), fn.size1_in(i), fn.size2_in(i)) for i in range(fn.n_in())]
    res = fn(*ins)
    outs = [ca.densify(o) for o in (res if isinstance(res, (list, tuple)) else [res])]
    opts = {} if fn.is_a("MXFunction") else {"cse": True}
    return ca.Function(name or fn.name(), ins, outs, opts)


#: The golden readings' loads: +-12 N (the shipped kind), a quarter of them +-80 N (where
#: Newton from the guess finds no answer on some readings and the restarts run).
GOLDEN_LOAD_N, GOLDEN_HEAVY_LOAD_N = 12.0, 80.0


def _golden_estimate(robot: Robot, n: int, seed: int):
    """Inputs and the Python answers, each reading estimated alone (as the C does): readings
    of the shipped kind (random poses and loads, torques from the equilibrium), a quarter of
    them under heavy loads (``heavy``, (n,) bool: the C's speed round skips them), plus a
    stretched arm (unobservable)."""
    from ..estimation.result import EstimateBatch
    from ..estimation.solve import estimate_batch
    from ..forward.problem import equilibrium

    rng = np.random.default_rng(seed)
    qm = np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.2, 1.2, n),
                          rng.uniform(0.4, 2.4, n) * rng.choice([-1, 1], n)])
    loads = rng.uniform(-1, 1, (n, 3)) * np.where(np.arange(n) % 4 == 3, GOLDEN_HEAVY_LOAD_N,
                                                  GOLDEN_LOAD_N)[:, None]
    tau = np.empty((n, 3))
    for i in range(n):
        _, q, ok = equilibrium(robot, qm[i], loads[i])
        tau[i] = statics.motor_load_torques(robot, q, loads[i]) if ok else np.nan
    keep = np.all(np.isfinite(tau), axis=1)
    qm, tau = qm[keep], tau[keep]
    heavy = np.concatenate([(np.arange(n) % 4 == 3)[keep], [False, False]])
    qm = np.vstack([qm, [[0.3, 0.4, 0.0], [0.1, 0.2, 1e-4]]])  # stretched: unobservable
    tau = np.vstack([tau, [[0.5, -3.0, -1.0], [0.2, -2.0, -0.5]]])
    p = float(np.mean(robot.pressure_range_kPa))
    batch = EstimateBatch.concat([estimate_batch(robot, qm[i:i + 1], tau[i:i + 1], p,
                                                 ambiguity_seeds=0)[0]
                                  for i in range(len(qm))])
    return qm, tau, p, batch, heavy


def _golden_pose(robot: Robot, n: int, seed: int):
    """Targets along a random smooth path, each warm-started from the previous answer (the
    controller's case), and the Python answers."""
    from ..core.angles import wrap_angle
    from ..pose.solve import solve_pose

    rng = np.random.default_rng(seed)
    q0 = np.array([0.4, 0.9, 1.2])
    path = q0 + np.cumsum(rng.uniform(-0.02, 0.02, (n, 3)), axis=0)
    targets = kin.forward_kinematics(path, kin.rigid_dh(robot))
    st = robot.structure
    rows = []
    for load in GOLDEN_POSE_LOADS_N:  # a lighter load where the arm holds none of the path
        load = np.asarray(load, float)  # (motors too weak, springs too soft: an empty check)
        first = solve_pose(robot, targets[0], load)
        if not np.all(np.isfinite(first.motor_angles_rad)):
            continue
        q = st.assemble(first.motor_angles_rad, first.spring_angles_rad)
        for t in targets:
            r = solve_pose(robot, t, load, initial_guess=q)
            code = POSE_CODES.get(str(r.status))
            qa = st.assemble(r.motor_angles_rad, r.spring_angles_rad)
            if code is not None and np.all(np.isfinite(qa)) and (  # the C's warm Newton's
                    r.branch == "initial guess" or  # root: the answer next to the guess (a
                    np.max(np.abs(wrap_angle(qa - q))) <= GOLDEN_POSE_NEAR_RAD):  # failure's
                # answer comes from a search, labelled by its branch)
                rows.append((t, load, q, r, code))
                q = st.assemble(r.motor_angles_rad, r.spring_angles_rad)
        if rows:
            break
    return rows


#: A golden pose's answer this near its warm start (rad, every joint) is the C's root too.
GOLDEN_POSE_NEAR_RAD = 0.3
#: The golden poses' loads, N: the first under which some pose of the path holds.
GOLDEN_POSE_LOADS_N = ((0.0, 4.0, -6.0), (0.0, 0.4, -0.6), (0.0, 0.0, 0.0))
#: The pose statuses the golden file checks, with the C's codes (the C pose takes no pressure
#: range or motor limits: a pose over the range's top is its solved).
POSE_CODES = {"solved": 0, "pressure_exceeded": 0, "torque_limit": 5}


def _fmt(v) -> str:
    return repr(float(v))


#: The files :func:`export` writes into its folder, and those its Makefile builds there.
EXPORTED_FILES = ("inflarm_model.c", "inflarm_model.h", "inflarm.h", "inflarm.c",
                  "test_inflarm.c", "Makefile", "README.md", "golden_estimate.csv",
                  "golden_pose.csv")
BUILT_FILES = ("inflarm_model.o", "inflarm.o", "libinflarm.a", "test_inflarm")


def export(robot: Robot, out_dir, *, golden_readings: int = 400, golden_poses: int = 100,
           seed: int = 20261216) -> list[Path]:
    """Write the C sources, header, Makefile, test program and golden data into ``out_dir``
    (created when missing, once everything is computed; files of the same names there are
    replaced, other files are left). Returns the files written."""
    if robot.stiffness_varies:  # the C takes one k per spring, set in its robot struct
        if robot.operating_pressure_kPa is None:
            raise TaskError("the robot's k depends on the pressure (a stiffness table): give"
                            " its operating_pressure_kPa, whose k the exported struct holds",
                            key="operating_pressure_kPa")
        robot = robot.at_pressure(robot.operating_pressure_kPa)
        k_at = float(robot.operating_pressure_kPa)
    else:
        k_at = None
    st = robot.structure
    out = Path(out_dir)
    fns = model_functions(st)
    cg = ca.CodeGenerator("inflarm_model.c", {"with_header": False})
    for fn in fns:
        cg.add(fn)
    written = []
    model_c = cg.dump()
    header_h = _generated_header(fns)
    lay = robot_layout(st)
    fields = {name: robot.vector[lay.slice(name)] for name, _ in lay.blocks}
    files = {
        "inflarm_model.c": model_c,
        "inflarm_model.h": header_h,
        "inflarm.h": c_sources.api_header(st, lay),
        "inflarm.c": c_sources.api_source(st, lay, STEPS, ROUNDS, RESIDUAL_TOL,
                                          SPRING_LIMIT_RAD, STATUS_CODES, fields,
                                          robot.motor_torque_limits_Nm, robot.floor_z_m),
        "test_inflarm.c": c_sources.test_source(st),
        "Makefile": c_sources.MAKEFILE,
        "README.md": c_sources.readme(st, STATUS_CODES, k_at),
    }
    qm, tau, p, batch, heavy = _golden_estimate(robot, golden_readings, seed)
    lines = ["q1,q2,q3,tau1,tau2,tau3,p_kPa,status," + ",".join(
        [f"f{i}" for i in range(3)] + [f"qk{i}" for i in range(st.n_springs)]
        + [f"ee{i}" for i in range(3)] + ["min_pressure_kPa", "condition_number",
                                            "stiffness_margin_Nm_per_rad", "heavy_load"])]
    for i in range(len(batch)):
        code = STATUS_CODES[str(batch.status[i])]
        answered = code in (0, 1, 5)
        vals = [*qm[i], *tau[i], p, code,
                *(batch.load_N[i] if answered else np.zeros(3)),
                *(batch.spring_angles_rad[i] if answered else np.zeros(st.n_springs)),
                *(batch.ee_position_m[i] if answered else np.zeros(3)),
                batch.min_pressure_kPa[i] if answered else 0.0, batch.condition_number[i],
                batch.stiffness_margin_Nm_per_rad[i] if answered else 0.0, int(heavy[i])]
        lines.append(",".join(_fmt(v) if not isinstance(v, (int, np.integer)) else str(v)
                              for v in vals))
    files["golden_estimate.csv"] = "\n".join(lines) + "\n"
    lines = ["t1,t2,t3,f1,f2,f3," + ",".join(f"w{i}" for i in range(st.n_joints))
             + ",status," + ",".join(f"qm{i}" for i in range(3))
             + "," + ",".join(f"qk{i}" for i in range(st.n_springs)) + ",min_pressure_kPa"]
    for t, f, q, r, code in _golden_pose(robot, golden_poses, seed):
        lines.append(",".join(_fmt(v) for v in [*t, *f, *q]) + f",{code}," + ",".join(
            _fmt(v) for v in [*r.motor_angles_rad, *r.spring_angles_rad, r.min_pressure_kPa]))
    files["golden_pose.csv"] = "\n".join(lines) + "\n"
    assert tuple(files) == EXPORTED_FILES, tuple(files)
    created = not out.exists()
    try:  # created only now: a refused export leaves no folder behind
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise TaskError(f"cannot create the folder ({e.strerror or e})", source=str(out)) \
            from None
    try:
        with io.transaction():
            for name, text in files.items():
                io.write_text(out / name, text)
                written.append(out / name)
    except BaseException:
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    return written


def _generated_header(fns) -> str:
    """Declarations of the generated functions (CasADi's calling convention)."""
    lines = ["/* Generated by inflarm export: the model's functions (CasADi code generation). */",
             "#ifndef INFLARM_MODEL_H", "#define INFLARM_MODEL_H", "#ifndef casadi_real",
             "#define casadi_real double", "#endif", "#ifndef casadi_int",
             "#define casadi_int long long int", "#endif", ""]
    for fn in fns:
        n = fn.name()
        lines += [f"int {n}(const casadi_real** arg, casadi_real** res, casadi_int* iw,"
                  " casadi_real* w, int mem);",
                  f"int {n}_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw,"
                  " casadi_int *sz_w);"]
    lines += ["", "#endif", ""]
    return "\n".join(lines)


__all__ = ["STATUS_CODES", "export", "model_functions"]
