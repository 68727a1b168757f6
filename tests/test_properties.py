"""Property-based tests (hypothesis): random reachable poses solve and verify; random junk
task files never produce a traceback."""

import math

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from inflarm_opt.cli import main
from inflarm_opt.forward.problem import equilibrium
from inflarm_opt.model import kinematics as kin
from inflarm_opt.model.robot import prototype
from inflarm_opt.pose.solve import solve_pose

ROBOT = prototype()
ATOL_ROUNDTRIP_M = 1e-9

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


scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 5),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6))
junk = st.recursive(
    scalars,
    lambda kids: st.one_of(st.lists(kids, max_size=4),
                           st.dictionaries(st.sampled_from(
                               ["task", "robot", "kind", "pose", "target_m", "load_N",
                                "links", "radius_m", "safety_factor", "x"]), kids, max_size=4)),
    max_leaves=12,
)


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=junk)
def test_junk_yaml_never_tracebacks(tmp_path, capsys, doc):
    path = tmp_path / "junk.yaml"
    path.write_text(yaml.safe_dump(doc))
    code = main(["solve", str(path)])
    out = capsys.readouterr()
    assert code in (0, 1, 2), out.err
    assert "Traceback" not in out.err + out.out
    if code == 2:
        assert len(out.err.strip().splitlines()) == 1


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=80))
def test_junk_text_never_tracebacks(tmp_path, capsys, text):
    path = tmp_path / "junk.yaml"
    path.write_text(text, encoding="utf-8")
    code = main(["solve", str(path)])
    out = capsys.readouterr()
    assert code == 2, out
    assert len(out.err.strip().splitlines()) == 1
