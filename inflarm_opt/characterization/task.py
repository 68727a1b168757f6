"""Characterization set-up files: bench geometry plus bench points (CSV) or a published table.

Not a task kind (it has no ``task:`` block); ``inflarm characterize`` reads it. Keys:

- exactly one of ``data_csv`` (path relative to the YAML) and ``table`` (published values);
- ``probe_distance_m`` (h), ``hinge_offset_m`` (l1), ``radius_m``, ``wall_thickness_m``;
- optional ``poisson_ratio`` (0.3), ``shear_coefficient`` (j, 0.5), ``wrinkling_criterion``
  (``article``), ``fit`` (``origin`` or ``intercept``, CSV only), ``link_length_m`` (0.6) and
  ``pressure_range_kPa`` (span of the pressures) for the written robot, ``description``;
- optional ``link_model`` (``article``, the default, or ``{hinges: n}``): also fit one
  Young's modulus for every pressure and write the robot's links as chains of n hinges fitted
  to eq. 1 (:class:`~inflarm_opt.model.robot.BeamLinkModel`) instead of the article's one;
- optional ``link_mass_kg`` (0: the tested link's mass, written into the robot) and
  ``gravity_along_probe`` (false; CSV only): true when the link hangs horizontally and its
  weight pulls along the probe's force, so the hinge holds the probe's torque plus the weight
  of the link beyond it, m g (L - l1)^2 / (2 L) with L = ``link_length_m`` and standard g
  (the link's mass spread uniformly, as the arm's model spreads it); held already at the rest
  angle, so the origin fit's line goes through it (:func:`~.fit.fit_pressure`).

The CSV has a header, ``pressure_kPa,displacement_m,force_N`` (probe displacement v_UR and
force F) or ``pressure_kPa,angle_rad,torque_Nm``; blank lines and lines starting with ``#`` are
skipped. Rows with the same pressure form one test.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..core.errors import TaskError
from ..core.fields import Section, load_yaml, read_csv
from ..model.beam import MAX_HINGES
from ..model.link import SHEAR_COEFFICIENT_THIN_TUBE, STANDARD_GRAVITY_M_PER_S2
from ..model.robot import (
    LINK_BOUNDS,
    MASS_BOUND_KG,
    SHEAR_COEFFICIENT_BOUNDS,
    WRINKLING_COEFFICIENTS,
)
from .fit import DEFAULT_POISSON_RATIO, FIT_ORIGIN, FITS, BenchSetup, TableRow, to_angle_torque

HEADERS = {
    ("pressure_kPa", "displacement_m", "force_N"): "displacement_force",
    ("pressure_kPa", "angle_rad", "torque_Nm"): "angle_torque",
}
SETUP_KEYS = {"data_csv", "table", "probe_distance_m", "hinge_offset_m", "radius_m",
              "wall_thickness_m", "poisson_ratio", "shear_coefficient", "wrinkling_criterion",
              "fit", "link_length_m", "pressure_range_kPa", "description", "link_mass_kg",
              "gravity_along_probe", "link_model"}
SETUP_REQUIRED = {"probe_distance_m", "hinge_offset_m", "radius_m", "wall_thickness_m"}
ROW_KEYS = {"pressure_kPa", "k_Nm_per_rad", "sigma_k_Nm_per_rad", "M_max_Nm", "M_w_Nm"}
ROW_REQUIRED = {"pressure_kPa", "k_Nm_per_rad", "sigma_k_Nm_per_rad", "M_max_Nm"}
#: A published M_w is rounded to 0.01 Nm; a larger gap means the set-up is not the article's.
ATOL_PUBLISHED_MW_NM = 0.01


@dataclass(frozen=True)
class BenchData:
    """Bench points as angle and torque, one entry per CSV row."""

    pressure_kPa: np.ndarray
    angle_rad: np.ndarray
    torque_Nm: np.ndarray
    columns: str  # "displacement_force" or "angle_torque": what the file held


@dataclass(frozen=True)
class CharacterizationSetup:
    """A parsed set-up file: exactly one of ``data`` and ``table`` is set."""

    bench: BenchSetup
    data: BenchData | None
    table: tuple[TableRow, ...] | None
    link_length_m: float
    pressure_range_kPa: tuple[float, float] | None
    description: str
    source: str
    data_source: str  # the CSV path, or the set-up file for a table
    link_mass_kg: float = 0.0
    weight_torque_Nm: float = 0.0  # added to every bench point's torque (gravity along probe)
    link_hinges: int | None = None  # link_model: {hinges: n}: fit one E for an n-hinge chain


def read_bench_csv(path, lever_arm_m: float) -> BenchData:
    """Read a bench CSV into angle/torque points (small-angle conversion for v_UR and F).

    Raises
    ------
    TaskError
        Naming the file and the line: unreadable file, bad header, short or long rows,
        non-numeric or non-finite cells, non-positive pressures, no data rows.
    """
    source = str(path)
    header, numbers, rows = read_csv(path, tuple(HEADERS))
    for n, row in zip(numbers, rows):
        if not row[0] > 0:
            raise TaskError(f"column pressure_kPa: must be positive, got {float(row[0])!r}", source,
                            f"line {n}")
    a = np.array(rows)
    kind = HEADERS[header]
    x, y = (to_angle_torque(a[:, 1], a[:, 2], lever_arm_m) if kind == "displacement_force"
            else (a[:, 1], a[:, 2]))
    return BenchData(a[:, 0], x, y, kind)


def _optional_number(sec: Section, key: str, **kw) -> float | None:
    """A number, or None when the value is YAML null (a missing M_max: 'n/a')."""
    return None if sec.data.get(key) is None else sec.number(key, **kw)


def parse_table(sec: Section, bench: BenchSetup) -> tuple[TableRow, ...]:
    """The ``table:`` list; a published ``M_w_Nm`` is checked against M_w(p) of the set-up."""
    rows, seen = [], set()
    for i, r in enumerate(sec.sections("table", ROW_KEYS, ROW_REQUIRED)):
        if "M_max_Nm" not in r.data:
            raise r.error("M_max_Nm", "missing required key (null when none)")
        row = TableRow(
            pressure_kPa=r.number("pressure_kPa", positive=True),
            k_Nm_per_rad=r.number("k_Nm_per_rad", positive=True),
            sigma_k_Nm_per_rad=r.number("sigma_k_Nm_per_rad", minimum=0),
            M_max_Nm=_optional_number(r, "M_max_Nm", positive=True),
            M_w_Nm=_optional_number(r, "M_w_Nm", positive=True))
        if row.pressure_kPa in seen:
            raise r.error("pressure_kPa", f"pressure {row.pressure_kPa:g} kPa appears twice")
        seen.add(row.pressure_kPa)
        if row.M_w_Nm is not None:
            M_w = bench.wrinkling_moment_Nm(row.pressure_kPa)
            if abs(M_w - row.M_w_Nm) > ATOL_PUBLISHED_MW_NM:
                raise r.error("M_w_Nm", f"published {row.M_w_Nm:g} Nm but M_w(p) of this set-up"
                                        f" is {M_w:.4f} Nm (check radius_m and"
                                        " wrinkling_criterion)")
        rows.append(row)
    if not rows:
        raise sec.error("table", "must list at least one pressure")
    return tuple(rows)


def _bench(sec: Section) -> BenchSetup:
    def length(key, bounds):  # a link's plausible bounds (a radius of 1e-300 m divided by 0)
        lo, hi = LINK_BOUNDS[bounds]
        v = sec.number(key, positive=True)
        if not lo <= v <= hi:
            raise sec.error(key, f"must be between {lo:g} and {hi:g} m, got {float(v)!r}")
        return v

    h = length("probe_distance_m", "length_m")
    l1 = length("hinge_offset_m", "hinge_offset_m")
    radius, wall = length("radius_m", "radius_m"), length("wall_thickness_m", "wall_thickness_m")
    if not wall < radius:
        raise sec.error("wall_thickness_m", f"must be less than radius_m ({radius:g} m): a"
                                            " tube's wall is thinner than its radius")
    if not h > l1:
        raise sec.error("probe_distance_m", f"the probe ({h} m) must be beyond the hinge"
                                            f" (hinge_offset_m = {l1} m)")
    nu = sec.number("poisson_ratio", DEFAULT_POISSON_RATIO, maximum=0.5)
    if not nu > -1:
        raise sec.error("poisson_ratio", f"must be above -1, got {nu}")
    if sec.has("fit") and sec.has("table"):
        raise sec.error("fit", "only applies to data_csv (a table has no points to fit)")
    return BenchSetup(
        probe_distance_m=h, hinge_offset_m=l1,
        radius_m=radius, wall_thickness_m=wall,
        poisson_ratio=nu,
        shear_coefficient=sec.number("shear_coefficient", SHEAR_COEFFICIENT_THIN_TUBE,
                                     minimum=SHEAR_COEFFICIENT_BOUNDS[0],
                                     maximum=SHEAR_COEFFICIENT_BOUNDS[1]),
        wrinkling_criterion=sec.string("wrinkling_criterion", sorted(WRINKLING_COEFFICIENTS),
                                       "article"),
        fit=sec.string("fit", FITS, FIT_ORIGIN))


def _robot_keys(sec: Section, l1: float):
    L = sec.number("link_length_m", 0.6, positive=True)
    lo, hi = LINK_BOUNDS["length_m"]  # the robot's own bounds: the file's key names them
    if not lo <= L <= hi:
        raise sec.error("link_length_m", f"must be between {lo:g} and {hi:g} m, got {float(L)!r}")
    if not L > l1:
        raise sec.error("link_length_m", f"must exceed hinge_offset_m ({l1} m), got {L}")
    prange = sec.vector("pressure_range_kPa", 2, None, minimum=0)
    if prange is not None and not prange[0] < prange[1]:
        raise sec.error("pressure_range_kPa", f"must be [low, high] with low < high, got"
                                              f" {list(prange)}")
    return L, prange


def load_setup(path) -> CharacterizationSetup:
    """Read and validate a characterization set-up file (and its CSV).

    Raises
    ------
    TaskError
        With the file and the key path (or the CSV and its line).
    """
    source = str(path)
    sec = Section(load_yaml(path), source, "", SETUP_KEYS, SETUP_REQUIRED)
    if sec.has("data_csv") == sec.has("table"):
        raise TaskError("give exactly one of data_csv (bench points) and table (published"
                        " values)", source, "data_csv" if sec.has("data_csv") else None)
    bench = _bench(sec)
    L, prange = _robot_keys(sec, bench.hinge_offset_m)
    if bench.probe_distance_m > L:  # the probe pushes on the tested link
        raise sec.error("link_length_m", f"must be at least probe_distance_m"
                                         f" ({bench.probe_distance_m:g} m: the probe pushes on"
                                         f" the link), got {float(L)!r}")
    data = table = None
    mass = sec.number("link_mass_kg", 0.0, minimum=0.0)
    if not mass <= MASS_BOUND_KG:
        raise sec.error("link_mass_kg", f"must be a mass between 0 and {MASS_BOUND_KG:g} kg,"
                                        f" got {float(mass)!r}")
    along = sec.flag("gravity_along_probe", False)
    if along and not mass > 0:
        raise sec.error("gravity_along_probe", "needs link_mass_kg > 0 (the weight it adds to"
                                               " every bench torque)")
    if along and sec.has("table"):
        raise sec.error("gravity_along_probe", "only applies to data_csv (a table's k is"
                                               " already fitted)")
    l2 = L - bench.hinge_offset_m
    weight = mass * STANDARD_GRAVITY_M_PER_S2 * l2 * l2 / (2 * L) if along else 0.0
    if sec.has("data_csv"):
        csv_path = sec.file("data_csv")
        data, data_source = read_bench_csv(csv_path, bench.lever_arm_m), str(csv_path)
        if weight:
            data = dataclasses.replace(data, torque_Nm=data.torque_Nm + weight)
    else:
        table, data_source = parse_table(sec, bench), source
    return CharacterizationSetup(
        bench=bench, data=data, table=table, link_length_m=L, pressure_range_kPa=prange,
        description=sec.string("description", default=""), source=source,
        data_source=data_source, link_mass_kg=mass, weight_torque_Nm=weight,
        link_hinges=_link_hinges(sec))


def _link_hinges(sec: Section) -> int | None:
    """``link_model``: article (None, the default) or {hinges: n} (n, 1 to MAX_HINGES)."""
    if not sec.has("link_model") or sec.data["link_model"] == "article":
        return None
    if not isinstance(sec.data["link_model"], dict):
        raise sec.error("link_model", "must be article or a mapping {hinges: n}")
    m = sec.section("link_model", {"hinges"}, {"hinges"})
    return m.number("hinges", integer=True, minimum=1, maximum=MAX_HINGES)
