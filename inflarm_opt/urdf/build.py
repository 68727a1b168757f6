"""The flexible (or the rigid) arm as a URDF document.

The DH chain of :func:`~inflarm_opt.model.kinematics.flexible_dh` becomes one revolute joint
per DH row: with A_i = Rot_z(q_i) C_i (C_i = Trans_x(a_i) Rot_x(alpha_i), d = 0), joint i
rotates about its parent link's z axis and its child link is the frame after Rot_z(q_i); the
constant C_i is the origin of the next joint (and of the fixed ``ee`` joint after the last
row), so the URDF's forward kinematics is the model's, T_0^n = A_1 ... A_n.

* The motors are revolute joints with the robot's motor limits (+-pi without) and torque
  limits (``effort``; 0 without); the springs are revolute joints limited to +-90 deg, named
  ``link1_hinge1_out_of_plane`` and the like, each with its stiffness in an XML comment
  before it (URDF has no spring element; for a stiffness table, k at the operating pressure,
  else the table's mean, as the comment says).
* Each rigid segment is a cylinder of its link's radius along the segment (visual and
  collision); with masses, each segment's share of its link's mass is its inertial, a thin
  tube about its midpoint (m (6 r^2 + L^2) / 12 across, m r^2 along), the elbow motor a point
  mass at its joint and the tool one at the end effector.
* ``rigid=True``: the 3-joint rigid arm (yaw, shoulder, elbow; :func:`~inflarm_opt.model.
  kinematics.rigid_dh`), one cylinder per link, without masses.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from ..model import kinematics as kin
from ..model import statics
from ..model.robot import SPRING_LIMIT_RAD, Robot

#: The inertia of a point mass's URDF link (URDF tools want a positive one), kg m^2 per kg.
POINT_INERTIA_M2 = 1e-6
#: The mass of a link that carries none (URDF tools divide by it), kg.
MASSLESS_KG = 1e-9


def _f(x: float) -> str:
    return repr(float(x)) if x else "0"


#: The smallest principal inertia written, kg m^2: MuJoCo refuses a link whose inertia's
#: eigenvalues are not clearly positive (1e-15, and exactly 0 for a massless segment, had made
#: it refuse every file written); far below any real segment's (a 10 g tube: ~1e-5).
MIN_INERTIA_M2 = 1e-9


def _inertial(m: float, com, ixx: float, iyy: float, izz: float) -> str:
    m = max(float(m), MASSLESS_KG)
    ixx, iyy, izz = (max(float(v), MIN_INERTIA_M2) for v in (ixx, iyy, izz))
    return (f'    <inertial>\n      <origin xyz="{" ".join(_f(v) for v in com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_f(m)}"/>\n'
            f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0"'
            f' izz="{_f(izz)}"/>\n    </inertial>\n')


def _segment(length: float, radius: float, mass: float) -> str:
    """Visual, collision and inertial of a segment along +x of its link, from its origin: a
    thin-walled tube of the link's radius (m r^2 about its axis, m (6 r^2 + L^2) / 12 across:
    the pair meets the triangle inequality a physics engine checks, however short the
    segment)."""
    if length <= 0:
        return _inertial(mass, (0, 0, 0), *(POINT_INERTIA_M2 * max(mass, MASSLESS_KG),) * 3)
    geo = (f'      <origin xyz="{_f(length / 2)} 0 0" rpy="0 {_f(math.pi / 2)} 0"/>\n'
           f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n')
    across = mass * (6 * radius**2 + length**2) / 12
    return (f"    <visual>\n{geo}    </visual>\n    <collision>\n{geo}    </collision>\n"
            + _inertial(mass, (length / 2, 0, 0), mass * radius**2, across, across))


def _joint(name, parent, child, origin_xyz, origin_rpy, lo, hi, effort, comment="") -> str:
    note = f"  <!-- {comment} -->\n" if comment else ""
    return (f'{note}  <joint name={quoteattr(name)} type="revolute">\n'
            f'    <parent link={quoteattr(parent)}/>\n    <child link={quoteattr(child)}/>\n'
            f'    <origin xyz="{" ".join(_f(v) for v in origin_xyz)}"'
            f' rpy="{" ".join(_f(v) for v in origin_rpy)}"/>\n'
            f'    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}"'
            f' velocity="1"/>\n  </joint>\n')


def _names(robot: Robot):
    """Per joint: (name, kind, comment)."""
    st = robot.structure
    where = ""
    if robot.stiffness_varies:  # a table: k at the operating pressure, else the table's mean
        p_op = robot.operating_pressure_kPa
        if p_op is not None:
            robot, where = robot.at_pressure(p_op), f" at the operating pressure {p_op:g} kPa"
        else:
            where = " (mean of the stiffness table: k depends on the pressure)"
    out, k = [], robot.params.k
    motors = ("yaw", "shoulder", "elbow")
    s = 0
    for role in st.roles:
        if role[0] == "motor":
            name = motors[role[1]] if role[1] < 3 else f"motor{role[1] + 1}"
            out.append((name, "motor", "motor joint"))
        else:
            _, link, h, plane = role
            out.append((f"link{link + 1}_hinge{h + 1}_{plane.replace('-', '_')}", "spring",
                        f"virtual spring, k = {float(k[s]):.6g} Nm/rad{where}"))
            s += 1
    return out


def to_urdf(robot: Robot, rigid: bool = False, name: str = "inflarm") -> str:
    """The URDF document (a string) of ``robot``'s flexible arm, or of its rigid arm.

    Parameters
    ----------
    robot : Robot
    rigid : bool
        The 3-joint rigid arm instead of the flexible one.
    name : str
        The robot's name in the document.

    Returns
    -------
    str
        URDF XML: links ``base``, ``l1`` ... ``ln`` (the frame after each joint), ``ee``.
    """
    table = kin.rigid_dh(robot) if rigid else kin.flexible_dh(robot)
    st = robot.structure
    if rigid:
        joints = [(n, "motor", "motor joint") for n in ("yaw", "shoulder", "elbow")]
        motor_index = [0, 1, 2]
    else:
        joints = _names(robot)
        motor_index = [st.motor_joints.index(j) if j in st.motor_joints else None
                       for j in range(st.n_joints)]
    masses = {}  # joint row -> [(lam, m)]
    if robot.weighs and not rigid:
        for j, lam, m in statics.mass_points(robot):
            masses.setdefault(j, []).append((lam, float(m)))
    radius = _row_radius(robot, table, rigid)
    parts = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>\n',
             f"  <!-- inflarm-opt: the {'rigid' if rigid else 'flexible'} arm; DH rows as"
             " revolute joints about z -->\n",
             '  <link name="base">\n' + _inertial(0, (0, 0, 0), *(POINT_INERTIA_M2,) * 3)
             + "  </link>\n"]
    prev_a, prev_alpha = 0.0, 0.0
    limits = robot.motor_limits_rad
    efforts = robot.motor_torque_limits_Nm
    for i, (row, (jname, kind, comment)) in enumerate(zip(table, joints)):
        if kind == "motor":
            mi = motor_index[i]
            lo, hi = limits[mi] if limits is not None else (-math.pi, math.pi)
            effort = efforts[mi] if efforts is not None else 0.0
        else:
            lo, hi, effort = -SPRING_LIMIT_RAD, SPRING_LIMIT_RAD, 0.0
        parent = "base" if i == 0 else f"l{i}"
        parts.append(_joint(jname, parent, f"l{i + 1}", (prev_a, 0, 0), (prev_alpha, 0, 0), lo,
                            hi, effort, comment))
        a = float(row.a)
        seg_mass = sum(m for lam, m in masses.get(i, []) if lam == 0.5)
        body = _segment(a, radius[i], seg_mass)
        point = sum(m for lam, m in masses.get(i, []) if lam == 0.0)
        if point:  # the elbow motor at this joint's origin: its own fixed child link
            parts.append(f'  <link name="l{i + 1}_mass">\n'
                         + _inertial(point, (0, 0, 0), *(POINT_INERTIA_M2 * point,) * 3)
                         + "  </link>\n"
                         f'  <joint name="l{i + 1}_mass_fix" type="fixed">\n'
                         f'    <parent link="l{i + 1}"/>\n    <child link="l{i + 1}_mass"/>\n'
                         '    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n')
        parts.append(f'  <link name="l{i + 1}">\n{body}  </link>\n')
        prev_a, prev_alpha = a, float(row.alpha)
    tool = sum(m for lam, m in masses.get(len(table) - 1, []) if lam == 1.0)
    parts.append('  <link name="ee">\n'
                 + _inertial(tool, (0, 0, 0), *(POINT_INERTIA_M2 * max(tool, MASSLESS_KG),) * 3)
                 + "  </link>\n"
                 f'  <joint name="ee_fix" type="fixed">\n    <parent link="l{len(table)}"/>\n'
                 '    <child link="ee"/>\n'
                 f'    <origin xyz="{_f(prev_a)} 0 0" rpy="{_f(prev_alpha)} 0 0"/>\n'
                 "  </joint>\n</robot>\n")
    return "".join(parts)


def _row_radius(robot: Robot, table, rigid: bool):
    """The tube radius drawn for each DH row's segment (its link's)."""
    if rigid:
        return [robot.links[0].radius_m] + [lk.radius_m for lk in robot.links]
    st = robot.structure
    out = [robot.links[0].radius_m] * len(table)
    for link, lk in enumerate(robot.links):
        for j in st.segment_joints(link):
            out[j] = lk.radius_m
    return out


__all__ = ["to_urdf"]
