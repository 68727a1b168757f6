"""What every formulation shares: solver options, the symbolic arm, a built-NLP wrapper.

Every built function takes the robot's numbers as a parameter block named ``robot`` (the
layout of :attr:`Structure.parameters <inflarm_opt.model.robot.Structure.parameters>`), so the
build caches are keyed by the structure only: robots that differ in stiffness, lengths, radii,
criterion, pressure range or limits share one build.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import kinematics as kin
from ..model import statics
from ..model.params import Layout, params_from_vector
from ..model.robot import Structure
from . import signals

#: IPOPT settings used by every NLP. The tight tolerances let answers pass the 1e-9 checks
#: of :mod:`inflarm_opt.core.verify` without a separate polishing step.
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "show_eval_warnings": False,  # inf/nan trial points are IPOPT's to handle, not the user's
    "ipopt.tol": 1e-12,
    "ipopt.constr_viol_tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.max_iter": 200,
}


def robot_symbols(structure: Structure, kind=ca.SX):
    """(parameter column, ArmParams viewing it) for building functions of ``structure``."""
    v = kind.sym("robot", structure.parameters.size)
    return v, params_from_vector(structure, v)


def with_robot(structure: Structure, *blocks) -> Layout:
    """A parameter layout: the problem's own blocks, then the robot's numbers."""
    return Layout(*blocks, ("robot", structure.parameters.size))


@dataclass(frozen=True)
class SymbolicArm:
    """CasADi functions of one structure's arm (SX, so that they expand); P = robot numbers.

    fk(q, P) -> p_e; jac(q, P) -> J (6 x n); residual(q, f, P) -> k q_k - J_k^T f;
    moments_sq(q, P) -> M^2 per hinge; motor_torques(q, f, P) -> J_m^T f;
    spring_step(q, f, P) -> J_k^T f / k; rigid_fk(q_m, P) -> p_e of the rigid arm.
    """

    fk: ca.Function
    jac: ca.Function
    residual: ca.Function
    moments_sq: ca.Function
    motor_torques: ca.Function
    spring_step: ca.Function
    rigid_fk: ca.Function


@functools.lru_cache(maxsize=8)
def symbolic_arm(structure: Structure) -> SymbolicArm:
    """The cached symbolic model of every robot with ``structure``."""
    q, f = ca.SX.sym("q", structure.n_joints), ca.SX.sym("f", 3)
    qr = ca.SX.sym("qr", structure.n_motors)
    P, arm = robot_symbols(structure)
    J = statics.jacobian(arm, q)

    def fn(name, ins, out):
        return ca.Function(name, ins, [ca.cse(out)])

    return SymbolicArm(
        fk=fn("fk", [q, P], statics.ee_position(arm, q)),
        jac=fn("jacobian", [q, P], J),
        residual=fn("residual", [q, f, P], statics.equilibrium_residual(arm, q, f, J)),
        moments_sq=fn("moments_sq", [q, P], statics.link_moments_squared(arm, q)),
        motor_torques=fn("motor_torques", [q, f, P], statics.motor_load_torques(arm, q, f, J)),
        spring_step=fn("spring_step", [q, f, P], statics.spring_step(arm, q, f, J)),
        rigid_fk=fn("rigid_fk", [qr, P], kin.forward_kinematics(qr, kin.rigid_dh(arm))),
    )


class BuiltNLP:
    """An IPOPT NLP with named layouts for its variables and parameters.

    Parameters
    ----------
    name : str
    x : Layout of the decision variables.
    p : Layout of the parameters (its last block ``robot`` takes ``robot.vector``).
    f, g : CasADi expressions of the symbols ``xs`` and ``ps`` (objective, constraints).
    xs, ps : the symbolic columns the expressions are written in.
    options : nlpsol options (IPOPT's by default).
    """

    def __init__(self, name, x: Layout, p: Layout, f, g, xs, ps, options=None):
        self.x, self.p = x, p
        self.n_g = int(g.shape[0])
        nlp = {"x": xs, "p": ps, "f": f, "g": g}
        self.solver = ca.nlpsol(name, "ipopt", nlp, options or IPOPT_OPTIONS)

    def bounds(self):
        """(lbx, ubx): unbounded arrays to fill, by block name with :meth:`Layout.slice`."""
        return np.full(self.x.size, -np.inf), np.full(self.x.size, np.inf)

    def solve(self, x0, robot, lbx, ubx, lbg, ubg, **params):
        """Run IPOPT with the robot's numbers and the named parameter blocks.

        Returns
        -------
        x (n_x,), stats dict, g (n_g,), objective (float)
        """
        par = self.p.pack(robot=robot.vector, **params)
        x0 = np.clip(np.asarray(x0, float).ravel(), lbx, ubx)
        sol = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        signals.check()
        return (np.asarray(sol["x"]).ravel(), self.solver.stats(), np.asarray(sol["g"]).ravel(),
                float(sol["f"]))


def tile_robot(robot, n: int) -> np.ndarray:
    """The robot's parameter column repeated for n mapped evaluations (size, n)."""
    return np.repeat(robot.vector[:, None], n, axis=1)


# ---------------------------------------------------------------- batched evaluations

@functools.lru_cache(maxsize=64)
def _mapped(fn: ca.Function, n: int) -> ca.Function:
    return fn.map(n, "serial")


def mapped(fn: ca.Function, n: int) -> ca.Function:
    """``fn`` over n readings side by side (columns), built once per (fn, n)."""
    return _mapped(fn, int(n))


class _Buffered:
    """A Function called through CasADi's FunctionBuffer: preallocated column-major inputs and
    outputs, so a call costs about a microsecond beyond the work (a call with numpy arrays
    converts them, about 0.1 ms). Only for Functions whose inputs and outputs are all dense."""

    def __init__(self, fn: ca.Function):
        self.buffer, self.trigger = fn.buffer()
        self.ins = [np.zeros(fn.size_in(i), order="F") for i in range(fn.n_in())]
        self.outs = [np.zeros(fn.size_out(i), order="F") for i in range(fn.n_out())]
        for i, a in enumerate(self.ins):
            self.buffer.set_arg(i, memoryview(a.reshape(-1, order="F")))
        for i, a in enumerate(self.outs):
            self.buffer.set_res(i, memoryview(a.reshape(-1, order="F")))

    def __call__(self, *args):
        for a, v in zip(self.ins, args):
            a[...] = v
        self.trigger()
        return [o.copy() for o in self.outs]


def _dense(fn: ca.Function) -> bool:
    return all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())) and \
        all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out()))


@functools.lru_cache(maxsize=64)
def _buffered(fn: ca.Function, n: int):
    """The mapped Function of (fn, n) as a :class:`_Buffered` (None: a sparse input or output)."""
    m = _mapped(fn, n)
    return _Buffered(m) if _dense(m) else None


def evaluate_batch(fn: ca.Function, *args, chunk: int = 1024):
    """Evaluate a one-reading Function on column-stacked inputs (each (rows, N)).

    The readings go through maps of ``chunk`` columns and, for the rest, of power-of-two sizes,
    so at most a dozen mapped Functions exist per ``fn`` whatever N is; each is called through
    a FunctionBuffer (:class:`_Buffered`) when its inputs and outputs are dense.

    Returns
    -------
    list of numpy arrays, one per output: (rows, cols * N), reading i in columns
    ``cols * i`` to ``cols * (i + 1)`` (a column vector output is (rows, N)).
    """
    n = args[0].shape[1]
    outs, start = [], 0
    for size in chunk_sizes(n, chunk):
        part = [a[:, start:start + size] for a in args]
        call = _buffered(fn, size)
        if call is not None:
            res = call(*part)
        else:
            res = mapped(fn, size)(*part)
            res = [np.asarray(r) for r in (res if isinstance(res, (list, tuple)) else [res])]
        signals.check()
        outs.append(res)
        start += size
    if len(outs) == 1:
        return outs[0]
    return [np.hstack([o[i] for o in outs]) for i in range(fn.n_out())]


def chunk_sizes(n: int, chunk: int = 1024) -> list[int]:
    """n as full chunks and then descending powers of two (1024 -> [1024], 1500 -> [1024, 256,
    128, 64, 16, 8, 4])."""
    sizes = [chunk] * (n // chunk)
    rest = n % chunk
    bit = 1 << max(rest.bit_length() - 1, 0)
    while rest:
        if rest >= bit:
            sizes.append(bit)
            rest -= bit
        bit >>= 1
    return sizes
