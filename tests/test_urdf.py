"""The arm as URDF (issue 17, item 6): loaded by yourdfpy (an independent parser), its forward
kinematics is the project's, its joints, limits, springs and masses are the robot's."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.model import kinematics as kin
from inflarm_opt.urdf.build import MASSLESS_KG, to_urdf

from .reference import PROBLEMS

pytestmark = pytest.mark.tier3
yourdfpy = pytest.importorskip("yourdfpy")

#: The URDF's EE position against the model's, m (the issue's tolerance).
ATOL_FK_M = 1e-12

ROBOTS = {
    "article": ia.Robot(),
    "ground": ia.Robot(links=(ia.Link(mass_kg=0.14), ia.Link(length_m=0.5, hinge_offset_m=0.05,
                                                             radius_m=0.045, mass_kg=0.2)),
                       gravity_m_per_s2=(0, 0, -9.81), elbow_motor_mass_kg=0.35, ee_mass_kg=0.1,
                       motor_limits_rad=((-3.0, 3.0), (-0.5, 2.5), (-2.6, 2.6)),
                       motor_torque_limits_Nm=(30.0, 20.0, 12.0)),
}


def _load(tmp_path, text):
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("rigid", [False, True], ids=["flexible", "rigid"])
def test_the_urdfs_forward_kinematics_is_the_models(tmp_path, name, rigid):
    robot = ROBOTS[name]
    u = _load(tmp_path, to_urdf(robot, rigid=rigid))
    table = kin.rigid_dh(robot) if rigid else kin.flexible_dh(robot)
    assert len(u.actuated_joint_names) == len(table)
    rng = np.random.default_rng(17)
    for _ in range(100):
        q = rng.uniform(-1.5, 1.5, len(table))  # inside every joint's limits
        u.update_cfg(q)
        T = u.get_transform(frame_to="ee", frame_from="base")
        np.testing.assert_allclose(T[:3, 3], kin.forward_kinematics(q, table), atol=ATOL_FK_M)
        frames = kin.frames(q, table)
        for i in range(1, len(table) + 1):  # link i sits at joint i's origin (frame i - 1)
            np.testing.assert_allclose(u.get_transform(frame_to=f"l{i}", frame_from="base")[:3, 3],
                                       frames[i - 1][:3, 3], atol=ATOL_FK_M)


def test_joints_limits_springs_and_masses_are_the_robots(tmp_path):
    robot = ROBOTS["ground"]
    text = to_urdf(robot)
    u = _load(tmp_path, text)
    joints = u.robot.joints
    by_name = {j.name: j for j in joints}
    assert by_name["shoulder"].limit.lower == -0.5 and by_name["shoulder"].limit.upper == 2.5
    assert by_name["elbow"].limit.effort == 12.0
    spring = by_name["link1_hinge1_in_plane"]
    assert spring.limit.lower == pytest.approx(-math.pi / 2)
    ks = re.findall(r"virtual spring, k = ([0-9.]+) Nm/rad", text)
    assert len(ks) == 4 and all(float(k) == pytest.approx(172.71) for k in ks)
    total = sum(link.inertial.mass for link in u.robot.links if link.inertial is not None)
    assert total == pytest.approx(robot.mass_kg, abs=20 * MASSLESS_KG)
    cyl = [v.geometry.cylinder for link in u.robot.links for v in link.visuals]
    assert {round(c.radius, 6) for c in cyl} == {0.055, 0.045}
    assert sum(c.length for c in cyl) == pytest.approx(0.6 + 0.5)


def test_every_inertia_meets_the_triangle_inequality(tmp_path):
    """The 0.03 m joint-to-hinge segments had Iyy + Izz < Ixx (a solid cylinder's transverse
    term with a tube's axial one), which physics engines refuse; a tube's own pair: m r^2
    and m (6 r^2 + L^2) / 12."""
    u = _load(tmp_path, to_urdf(ROBOTS["ground"]))
    checked = 0
    for link in u.robot.links:
        if link.inertial is None or link.inertial.mass <= 10 * MASSLESS_KG:
            continue
        ev = np.linalg.eigvalsh(np.asarray(link.inertial.inertia))
        assert np.all(ev > 0)
        for i in range(3):
            assert ev[i] <= ev[(i + 1) % 3] + ev[(i + 2) % 3] + 1e-15
        checked += 1
    assert checked >= 4
    short = [lk for lk in u.robot.links if lk.visuals and lk.inertial is not None
             and lk.visuals[0].geometry.cylinder.length < 0.05]
    assert short  # the hinge-offset segments, the case that failed
    for lk in short:
        m, L = lk.inertial.mass, lk.visuals[0].geometry.cylinder.length
        r = lk.visuals[0].geometry.cylinder.radius
        ixx, iyy = np.asarray(lk.inertial.inertia)[[0, 1], [0, 1]]
        assert ixx == pytest.approx(m * r**2, rel=1e-5)
        assert iyy == pytest.approx(m * (6 * r**2 + L**2) / 12, rel=1e-5)


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("rigid", [False, True])
def test_every_link_has_a_clearly_positive_inertia(tmp_path, name, rigid):
    """MuJoCo refused every file written: the massless links' 1e-15 kg m^2 and a massless
    segment's exact 0 are not positive enough for it. Every principal inertia is now at least
    MIN_INERTIA_M2 (1e-9 kg m^2)."""
    from inflarm_opt.urdf.build import MIN_INERTIA_M2

    u = _load(tmp_path, to_urdf(ROBOTS[name], rigid=rigid))
    links = [lk for lk in u.robot.links if lk.inertial is not None]
    assert len(links) == len(u.robot.links)
    for lk in links:
        assert np.linalg.eigvalsh(np.asarray(lk.inertial.inertia)).min() >= MIN_INERTIA_M2


def test_urdf_to_stdout_is_the_urdf_alone():
    """--out /dev/stdout (a pipe here) had the summary line appended after </robot>."""
    for out in ("-", "/dev/stdout"):
        run = subprocess.run([sys.executable, "-m", "inflarm_opt", "urdf",
                              str(PROBLEMS / "paper_pose.yaml"), "--out", out],
                             capture_output=True, text=True)
        assert run.returncode == 0 and run.stdout.rstrip().endswith("</robot>"), out


def test_the_command_writes_the_file_and_refuses_bad_paths(tmp_path):
    out = tmp_path / "arm.urdf"
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "urdf",
                          str(PROBLEMS / "ground_pose.yaml"), "--out", str(out), "--rigid"],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "3 revolute joints" in run.stdout
    assert "the rigid arm carries no masses" in run.stderr  # the ground robot has them
    assert len(_load(tmp_path, out.read_text()).actuated_joint_names) == 3
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "urdf",
                          str(PROBLEMS / "paper_pose.yaml"), "--out",
                          str(tmp_path / "missing" / "a.urdf")], capture_output=True, text=True)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1


def test_a_stiffness_tables_urdf_gives_k_at_the_operating_pressure():
    """k(p) robots: the springs' comments carry k at the operating pressure (the k that solve
    uses), named; without an operating pressure, the table's mean, said so."""
    from inflarm_opt.model.stiffness import StiffnessTable

    table = StiffnessTable((10.0, 60.0), ((180.0, 180.0), (120.0, 120.0)))
    link = ia.Link(stiffness_table=table)
    at = ia.Robot(links=(link, link), operating_pressure_kPa=35.0)
    text = to_urdf(at)
    ks = [float(v) for v in re.findall(r"virtual spring, k = ([0-9.e+-]+) Nm/rad", text)]
    assert ks == pytest.approx([150.0] * 4, abs=1e-9)  # linear in p: 180 - 60 * 25 / 50
    assert text.count("at the operating pressure 35 kPa") == 4
    mean = to_urdf(ia.Robot(links=(link, link)))
    assert mean.count("mean of the stiffness table") == 4
