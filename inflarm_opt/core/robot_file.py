"""The ``robot:`` block of a task file: parse it into a Robot, or write a Robot back."""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..model.beam import MAX_HINGES
from ..model.robot import (
    MOTOR_LIMIT_BOUND_DEG,
    WRINKLING_COEFFICIENTS,
    BeamLinkModel,
    Link,
    Robot,
)
from ..model.stiffness import (
    INTERPOLATIONS,
    MAX_TABLE_ROWS,
    StiffnessTable,
    StiffnessUncertainty,
    too_many_rows,
)
from .errors import TaskError, _short, path_text
from .fields import Section, load_yaml

LINK_KEYS = {
    "length_m": "link_length_m",
    "hinge_offset_m": "hinge_offset_m",
    "radius_m": "radius_m",
    "wall_thickness_m": "wall_thickness_m",
    "spring_stiffness_Nm_per_rad": "spring_stiffness_Nm_per_rad",
    "mass_kg": "link_mass_kg",
    "stiffness_table": "stiffness_table",
    "link_model": "link_model",
}
#: The keys of a beam ``link_model`` (``hinges`` required).
LINK_MODEL_KEYS = {"hinges", "young_modulus_MPa", "poisson_ratio", "shear_coefficient",
                   "pressure_kPa"}
#: What a beam link model replaces: these keys name the article's one hinge.
ARTICLE_ONLY = ("hinge_offset_m", "spring_stiffness_Nm_per_rad", "stiffness_table")
#: The keys of a stiffness table's rows.
TABLE_KEYS = {"pressure_kPa", "k_Nm_per_rad", "sigma_k_Nm_per_rad"}
#: Longest chain of robot files naming one another (task -> robot file -> robot file...).
MAX_ROBOT_CHAIN = 16
ROBOT_KEYS = set(LINK_KEYS.values()) | {
    "links", "pressure_range_kPa", "tested_pressures_kPa", "motor_limits_deg",
    "wrinkling_criterion", "motor_torque_limits_Nm", "gravity_m_per_s2",
    "elbow_motor_mass_kg", "ee_mass_kg", "floor_z_m", "stiffness_interpolation",
    "operating_pressure_kPa", "stiffness_uncertainty",
}
#: The keys of ``stiffness_uncertainty`` (exactly one).
UNCERTAINTY_KEYS = {"sigma_Nm_per_rad", "range_Nm_per_rad", "from_table"}


def _stiffness(sec: Section, key: str, default):
    v = sec.data.get(key)
    if v is None and key not in sec.data:
        return default
    if isinstance(v, list):
        return sec.vector(key, 2, positive=True)
    k = sec.number(key, positive=True)
    return (k, k)


def _table(sec: Section, key: str, default):
    """A ``stiffness_table``: rows of pressure_kPa, k_Nm_per_rad (a number or a pair) and an
    optional sigma_k_Nm_per_rad (all rows or none)."""
    if not sec.has(key):
        return default
    if isinstance(sec.data[key], list) and len(sec.data[key]) > MAX_TABLE_ROWS:  # before
        raise sec.error(key, too_many_rows(len(sec.data[key])))  # reading them all
    rows = sec.sections(key, TABLE_KEYS, {"pressure_kPa", "k_Nm_per_rad"})
    if not rows:
        raise sec.error(key, "must list at least one pressure")
    p, k, sig = [], [], []
    for r in rows:
        p.append(r.number("pressure_kPa", positive=True))
        v = r.data["k_Nm_per_rad"]
        k.append(tuple(r.vector("k_Nm_per_rad", 2, positive=True)) if isinstance(v, list)
                 else r.number("k_Nm_per_rad", positive=True))
        sig.append(r.number("sigma_k_Nm_per_rad", None, minimum=0.0))
    if any(s is None for s in sig) and not all(s is None for s in sig):
        raise sec.error(key, "give sigma_k_Nm_per_rad in every row or in none")
    try:
        return StiffnessTable(tuple(p), tuple(k), None if sig[0] is None else tuple(sig))
    except TaskError as e:
        raise sec.error(key, e.reason) from None


def _uncertainty(sec: Section, links):
    """``stiffness_uncertainty``: one of sigma_Nm_per_rad, range_Nm_per_rad, from_table."""
    if not sec.has("stiffness_uncertainty"):
        return None
    u = sec.section("stiffness_uncertainty", UNCERTAINTY_KEYS)
    if len(u.data) != 1:
        raise sec.error("stiffness_uncertainty", "give exactly one of"
                        f" {', '.join(sorted(UNCERTAINTY_KEYS))}")
    if u.has("sigma_Nm_per_rad"):
        return StiffnessUncertainty(sigma_Nm_per_rad=u.number("sigma_Nm_per_rad", positive=True))
    if u.has("range_Nm_per_rad"):
        a, b = u.vector("range_Nm_per_rad", 2, positive=True)
        if not a < b:
            raise u.error("range_Nm_per_rad", f"must be [low, high] with low < high, got"
                                              f" {[a, b]}")
        try:
            return StiffnessUncertainty(range_Nm_per_rad=(a, b))
        except TaskError as e:
            raise u.error("range_Nm_per_rad", e.reason) from None
    if not u.flag("from_table") or not all(
            lk.stiffness_table is not None and lk.stiffness_table.sigma_k_Nm_per_rad is not None
            for lk in links):
        raise u.error("from_table", "must be true, with a stiffness_table with"
                                    " sigma_k_Nm_per_rad for every link")
    return StiffnessUncertainty(from_table=True)


def _link_model(sec: Section, key: str, default):
    """``link_model``: "article" (None) or {hinges, young_modulus_MPa, poisson_ratio,
    shear_coefficient}."""
    if not sec.has(key):
        return default
    v = sec.data[key]
    if isinstance(v, str):
        if v != "article":
            raise sec.error(key, f"must be article or a mapping with hinges, got {_short(v)}")
        return None
    if not isinstance(v, dict):
        raise sec.error(key, f"must be article or a mapping with hinges, got {_short(v)}")
    m = sec.section(key, LINK_MODEL_KEYS, {"hinges"})
    base = BeamLinkModel()
    kw = {"hinges": m.number("hinges", integer=True, minimum=1, maximum=MAX_HINGES),
          "young_modulus_MPa": m.number("young_modulus_MPa", base.young_modulus_MPa,
                                        positive=True),
          "poisson_ratio": m.number("poisson_ratio", base.poisson_ratio),
          "shear_coefficient": m.number("shear_coefficient", base.shear_coefficient,
                                        positive=True),
          "pressure_kPa": m.number("pressure_kPa", None, minimum=0.0)}
    try:
        return BeamLinkModel(**kw)
    except TaskError as e:
        raise m.error(e.key, e.reason) from None


def _link(sec: Section, names: dict, base: Link) -> Link:
    """A Link from ``sec``, where ``names`` maps Link fields to this section's keys."""
    kw = {"link_model": _link_model(sec, names["link_model"], base.link_model)}
    if kw["link_model"] is not None:  # a beam link: the article's hinge keys do not apply
        for attr in ARTICLE_ONLY:
            if sec.has(names[attr]):
                raise sec.error(names[attr], "does not apply to a beam link model (eq. 1 gives"
                                " the hinges); give link_model: article to use it")
        base = Link(length_m=base.length_m, radius_m=base.radius_m,
                    wall_thickness_m=base.wall_thickness_m, mass_kg=base.mass_kg)
    for attr in ("length_m", "hinge_offset_m", "radius_m", "wall_thickness_m"):
        kw[attr] = sec.number(names[attr], getattr(base, attr), positive=True)
    kw["stiffness_Nm_per_rad"] = _stiffness(
        sec, names["spring_stiffness_Nm_per_rad"], base.stiffness_Nm_per_rad)
    kw["mass_kg"] = sec.number(names["mass_kg"], base.mass_kg, minimum=0.0)
    kw["stiffness_table"] = _table(sec, names["stiffness_table"], base.stiffness_table)
    if kw["stiffness_table"] is not None and sec.has(names["spring_stiffness_Nm_per_rad"]) \
            and sec.has(names["stiffness_table"]):
        raise sec.error(names["stiffness_table"], f"give either it or"
                        f" {names['spring_stiffness_Nm_per_rad']}, not both")
    if sec.has(names["spring_stiffness_Nm_per_rad"]) and not sec.has(names["stiffness_table"]):
        kw["stiffness_table"] = None  # a link's own k overrides the shared table
    if kw["link_model"] is None and not kw["hinge_offset_m"] < kw["length_m"]:
        key = names["hinge_offset_m"] if sec.has(names["hinge_offset_m"]) else names["length_m"]
        raise sec.error(key, f"hinge offset {kw['hinge_offset_m']} m must be inside the link"
                             f" (less than its length {kw['length_m']} m)")
    try:
        return Link(**kw)
    except TaskError as e:  # name the file and the key the value came from
        key = names["spring_stiffness_Nm_per_rad"] if e.key == "stiffness_Nm_per_rad" else \
            names.get(e.key, e.key)
        raise sec.error(key, e.reason) from None


def parse_robot(data, source: str, path: str = "robot", _seen=(), _depth: int = 0) -> Robot:
    """A Robot from a task file's ``robot:`` value (a mapping, or a path to a robot file).

    Omitted keys take the article's prototype values. Shorthand keys (``link_length_m``...)
    apply to both links; entries of ``links:`` override them per link.
    """
    if data is None:
        raise TaskError("has no value: give a mapping or a robot file's path (omit the key"
                        " for the article's prototype)", source, path)
    if isinstance(data, str):
        if _depth + 1 > MAX_ROBOT_CHAIN:  # the robot files so far, the one named too (a task
            # file is none: the chain had been a file longer from --robot than from a task)
            raise TaskError(f"refers to {_short(data)}: a chain of more than {MAX_ROBOT_CHAIN}"
                            " robot files (a file that names another, which names another...)",
                            source, path)
        if not data:
            raise TaskError("an empty file name: give a mapping or a robot file's path",
                            source, path)
        target = Path(source).parent / data
        try:
            found = target.exists() or target.is_symlink()
        except OSError as e:  # a name too long for the file system, a loop
            raise TaskError(f"cannot read {path_text(target)}: {e.strerror or e}", source,
                            path) from None
        if not found:
            raise TaskError(f"robot file not found: {path_text(target)}", source, path)
        return load_robot_file(target, _seen + (source,), _depth)
    sec = Section(data, source, path, ROBOT_KEYS)
    shared = _link(sec, LINK_KEYS, Link())
    links = (shared, shared)
    if sec.has("links"):
        per = {k: k for k in LINK_KEYS}
        links = tuple(_link(s, per, shared)
                      for s in sec.sections("links", set(LINK_KEYS), length=2))
    prange = sec.vector("pressure_range_kPa", 2, (10.0, 60.0), minimum=0)
    if not prange[0] < prange[1]:
        raise sec.error("pressure_range_kPa", f"must be [low, high] with low < high, got"
                                              f" {list(prange)}")
    tested = sec.vector("tested_pressures_kPa", None, None, positive=True)
    if tested is not None and len(set(tested)) < len(tested):
        twice = sorted({p for p in tested if tested.count(p) > 1})
        raise sec.error("tested_pressures_kPa", f"lists {', '.join(f'{p:g}' for p in twice)}"
                                                " kPa more than once")
    outside = [] if tested is None else [p for p in tested
                                         if not prange[0] <= p <= prange[1]]
    if outside:
        raise sec.error("tested_pressures_kPa", f"{outside} outside pressure_range_kPa"
                                                f" {list(prange)}")
    limits = None
    if sec.has("motor_limits_deg"):
        rows = sec.data["motor_limits_deg"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise sec.error("motor_limits_deg", "must be three [low, high] pairs in degrees")
        limits = []
        for i, row in enumerate(rows):
            ok = isinstance(row, list) and len(row) == 2 and all(  # (the bound before
                isinstance(v, (int, float)) and not isinstance(v, bool)  # isfinite: an int
                and abs(v) <= MOTOR_LIMIT_BOUND_DEG and math.isfinite(v) for v in row)  # >1e308)
            if not ok:
                raise sec.error("motor_limits_deg", "must be a [low, high] pair of finite"
                                f" numbers in degrees (at most {MOTOR_LIMIT_BOUND_DEG:g} in"
                                " magnitude), got"
                                f" {_short(row)}", i)
            lo, hi = (float(v) for v in row)
            if not lo < hi:
                raise sec.error("motor_limits_deg", f"low must be below high, got {row}", i)
            limits.append((math.radians(lo), math.radians(hi)))
    crit = sec.string("wrinkling_criterion", sorted(WRINKLING_COEFFICIENTS), "article")
    torques = sec.vector("motor_torque_limits_Nm", 3, None, positive=True)
    weight = {"gravity_m_per_s2": sec.vector("gravity_m_per_s2", 3, (0.0, 0.0, 0.0)),
              "elbow_motor_mass_kg": sec.number("elbow_motor_mass_kg", 0.0, minimum=0.0),
              "ee_mass_kg": sec.number("ee_mass_kg", 0.0, minimum=0.0)}
    floor = sec.number("floor_z_m", None)
    weight["stiffness_interpolation"] = sec.string("stiffness_interpolation", INTERPOLATIONS,
                                                   "linear")
    if sec.has("stiffness_interpolation") and \
            all(lk.stiffness_table is None for lk in links):  # it would change nothing
        raise sec.error("stiffness_interpolation", "interpolates a stiffness_table's rows, and"
                        " no link has a stiffness_table (give one, or drop this key)")
    weight["operating_pressure_kPa"] = sec.number("operating_pressure_kPa", None, positive=True)
    weight["stiffness_uncertainty"] = _uncertainty(sec, links)
    try:
        return Robot(links=links, pressure_range_kPa=prange, tested_pressures_kPa=tested,
                     motor_limits_rad=None if limits is None else tuple(limits),
                     wrinkling_criterion=crit,
                     motor_torque_limits_Nm=None if torques is None else tuple(torques),
                     floor_z_m=floor, **weight)
    except TaskError as e:  # name the file and the key (the file's name for it)
        if e.source is None and e.key:
            raise sec.error(_file_key(sec, e.key), e.reason) from None
        raise


def _file_key(sec: Section, key: str) -> str:
    """The file's name for a Robot error's key: ``links[i].<field>`` is the shared block's key
    (``link_model``, ``stiffness_table``, ``link_length_m``...) where link i does not give its
    own (the key was given once for both links)."""
    key = {"motor_limits_rad": "motor_limits_deg"}.get(key, key)
    m = re.fullmatch(r"links\[(\d+)\]\.(\w+)(.*)", key)
    if m is None or m.group(2) not in LINK_KEYS:
        return key
    i, field, rest = int(m.group(1)), m.group(2), m.group(3)
    rows = sec.data.get("links") if sec.has("links") else None
    own = isinstance(rows, list) and i < len(rows) and isinstance(rows[i], dict) \
        and field in rows[i]
    return key if own else LINK_KEYS[field] + rest


def load_robot_file(path, _seen=(), _depth: int = 0) -> Robot:
    """Read a robot file: a YAML mapping with one key, ``robot:``.

    The ``robot:`` value is a block like a task file's (omitted keys take the article's
    prototype values; lengths in m, stiffness in Nm/rad, pressures in kPa, motor limits in
    degrees) or the path of another robot file, relative to this one.

    Parameters
    ----------
    path : str or Path
        The YAML file.

    Returns
    -------
    Robot
        The arm the file describes.

    Raises
    ------
    TaskError
        With the file, the key path and the reason (an unknown key, a bad value, robot files
        that refer to each other in a loop).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import inflarm_opt as ia
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "arm.yaml"
    ...     _ = path.write_text("robot: {link_length_m: 0.5, pressure_range_kPa: [10, 40]}")
    ...     robot = ia.load_robot(path)
    >>> robot.reach_m, robot.pressure_range_kPa, robot.tested_pressures_kPa
    (1.0, (10.0, 40.0), (10.0, 20.0, 30.0, 40.0))
    >>> robot.links[0].stiffness_Nm_per_rad   # not in the file: the prototype's, Nm/rad
    (172.71, 172.71)
    """
    if any(Path(path).resolve() == Path(s).resolve() for s in _seen):
        raise TaskError("robot files refer to each other in a loop", source=str(path),
                        key="robot")
    data = load_yaml(path)
    Section(data, str(path), "", {"robot"}, {"robot"})
    if data["robot"] is None:  # (a task may omit it; a robot file is nothing else)
        raise TaskError("has no value: give a mapping or another robot file's path",
                        str(path), "robot")
    return parse_robot(data["robot"], str(path), _seen=_seen + (str(path),), _depth=_depth + 1)


def robot_to_dict(robot: Robot) -> dict:
    """The ``robot:`` block that parses back to ``robot``."""
    links = [
        {"length_m": lk.length_m, "hinge_offset_m": lk.hinge_offset_m, "radius_m": lk.radius_m,
         "wall_thickness_m": lk.wall_thickness_m,
         "spring_stiffness_Nm_per_rad": list(lk.stiffness_Nm_per_rad)}
        if lk.link_model is None else
        {"length_m": lk.length_m, "radius_m": lk.radius_m,
         "wall_thickness_m": lk.wall_thickness_m, "link_model": lk.link_model.to_dict()}
        for lk in robot.links
    ]
    out = {"links": links, "pressure_range_kPa": list(robot.pressure_range_kPa),
           "tested_pressures_kPa": list(robot.tested_pressures_kPa),
           "wrinkling_criterion": robot.wrinkling_criterion}
    if robot.motor_limits_rad is not None:
        out["motor_limits_deg"] = [[math.degrees(a), math.degrees(b)]
                                   for a, b in robot.motor_limits_rad]
    if robot.motor_torque_limits_Nm is not None:
        out["motor_torque_limits_Nm"] = list(robot.motor_torque_limits_Nm)
    if any(lk.mass_kg for lk in robot.links):
        for d, lk in zip(links, robot.links):
            d["mass_kg"] = lk.mass_kg
    if any(robot.gravity_m_per_s2):
        out["gravity_m_per_s2"] = list(robot.gravity_m_per_s2)
    for key in ("elbow_motor_mass_kg", "ee_mass_kg"):
        if getattr(robot, key):
            out[key] = getattr(robot, key)
    if robot.floor_z_m is not None:
        out["floor_z_m"] = robot.floor_z_m
    for d, lk in zip(links, robot.links):
        t = lk.stiffness_table
        if t is not None:
            del d["spring_stiffness_Nm_per_rad"]
            d["stiffness_table"] = [
                {"pressure_kPa": p, "k_Nm_per_rad": k[0] if k[0] == k[1] else list(k),
                 **({} if t.sigma_k_Nm_per_rad is None else
                    {"sigma_k_Nm_per_rad": t.sigma_k_Nm_per_rad[i]})}
                for i, (p, k) in enumerate(zip(t.pressure_kPa, t.k_Nm_per_rad))]
    if robot.stiffness_interpolation != "linear" and \
            any(lk.stiffness_table is not None for lk in robot.links):  # else refused on reading
        out["stiffness_interpolation"] = robot.stiffness_interpolation
    if robot.operating_pressure_kPa is not None:
        out["operating_pressure_kPa"] = robot.operating_pressure_kPa
    u = robot.stiffness_uncertainty
    if u is not None:
        out["stiffness_uncertainty"] = (
            {"sigma_Nm_per_rad": u.sigma_Nm_per_rad} if u.sigma_Nm_per_rad is not None else
            {"range_Nm_per_rad": list(u.range_Nm_per_rad)} if u.range_Nm_per_rad is not None
            else {"from_table": True})
    return out
