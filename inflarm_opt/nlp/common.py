"""What every formulation shares: the symbolic model of one robot, solver options, a cache."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from .. import kinematics as kin
from .. import statics
from ..robot import Robot

#: IPOPT settings used by every NLP. The tight tolerances let answers pass the 1e-9 checks
#: of :mod:`inflarm_opt.verify` without a separate polishing step.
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


@dataclass(frozen=True)
class SymbolicArm:
    """CasADi functions of one robot's flexible and rigid arms (SX, so that they expand).

    fk(q7) -> p_e; jac(q7) -> J (6x7); residual(q7, f) -> k q_k - J_k^T f;
    moments_sq(q7) -> M^2 per link; motor_torques(q7, f) -> J_m^T f; rigid_fk(q3) -> p_e.
    """

    fk: ca.Function
    jac: ca.Function
    residual: ca.Function
    moments_sq: ca.Function
    motor_torques: ca.Function
    rigid_fk: ca.Function


@functools.lru_cache(maxsize=32)
def _symbolic_arm(robot: Robot) -> SymbolicArm:
    q = ca.SX.sym("q", 7)
    f = ca.SX.sym("f", 3)
    qr = ca.SX.sym("qr", 3)
    table = kin.flexible_dh(robot)
    return SymbolicArm(
        fk=ca.Function("fk", [q], [kin.forward_kinematics(q, table)]),
        jac=ca.Function("jacobian", [q], [kin.geometric_jacobian(q, table)]),
        residual=ca.Function("residual", [q, f], [statics.equilibrium_residual(robot, q, f)]),
        moments_sq=ca.Function("moments_sq", [q], [statics.link_moments_squared(robot, q)]),
        motor_torques=ca.Function(
            "motor_torques", [q, f], [statics.motor_load_torques(robot, q, f)]
        ),
        rigid_fk=ca.Function("rigid_fk", [qr], [kin.forward_kinematics(qr, kin.rigid_dh(robot))]),
    )


def symbolic_arm(robot: Robot) -> SymbolicArm:
    """The cached symbolic model of ``robot`` (keyed on its geometry and stiffness)."""
    return _symbolic_arm(robot.shape())
