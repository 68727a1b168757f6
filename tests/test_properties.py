"""Property-based tests (hypothesis): random reachable poses solve and verify. (Random junk
task files never producing a traceback: test_bad_input.py.)"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model.robot import prototype
from inflarm_opt.pose.solve import solve_pose

from .reference import ATOL_ROUNDTRIP_M

pytestmark = pytest.mark.tier3

ROBOT = prototype()

angles = st.floats(-math.pi, math.pi, allow_nan=False)
force = st.floats(-12.0, 12.0, allow_nan=False)


@settings(max_examples=25, deadline=None)
@given(yaw=angles, shoulder=st.floats(-1.4, 1.4), elbow=st.floats(0.5, 2.5),
       fx=force, fy=force, fz=force)
def test_reachable_targets_solve_and_simulate_back(yaw, shoulder, elbow, fx, fy, fz):
    target = kin.forward_kinematics(np.array([yaw, shoulder, elbow]), kin.rigid_dh(ROBOT))
    load = np.array([fx, fy, fz])
    r = solve_pose(ROBOT, target, load)
    assert r.ok, r.message
    assert r.verification.ok
    _, q, ok = equilibrium(ROBOT, r.motor_angles_rad, load)
    assert ok
    assert np.linalg.norm(kin.forward_kinematics(q, kin.flexible_dh(ROBOT)) - target) \
        <= ATOL_ROUNDTRIP_M
