"""The arm as data: link geometry, spring stiffness, pressure range, wrinkling criterion.

Lengths are in metres, stiffness in Nm/rad, pressures in kPa (the unit users and the article
use); the physics functions in :mod:`inflarm_opt.model.link` take pascals.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import TaskError, as_floats, is_real, shown
from .params import ArmParams, Layout, robot_layout
from .stiffness import (
    INTERPOLATIONS,
    STIFFNESS_BOUNDS_NM_PER_RAD,
    StiffnessTable,
    StiffnessUncertainty,
)

#: M_w = c * p * r^3 for each named criterion (docs/model.md, section 6).
WRINKLING_COEFFICIENTS = {
    "article": math.pi**2 / 4.0,  # Wielgosz et al., the article's eq. 3
    "onset": math.pi / 2.0,
    "collapse": math.pi,
}

#: The article's prototype link (section 2 and Table 3).
PROTOTYPE_STIFFNESS_NM_PER_RAD = 172.71
PROTOTYPE_TESTED_PRESSURES_KPA = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


#: Physically plausible bounds of a link's numbers (an inflatable arm of any size one might
#: build, far beyond the article's): anything outside is refused before it reaches a solver.
LINK_BOUNDS = {
    "length_m": (1e-3, 100.0),
    "hinge_offset_m": (1e-5, 100.0),
    "radius_m": (1e-3, 10.0),
    "wall_thickness_m": (1e-6, 0.1),
}
PRESSURE_BOUNDS_KPA = (0.0, 1e7)

#: Largest virtual-hinge angle the solvers consider and the checks accept: a link folded
#: beyond 90 degrees is no longer an inflated beam, and with very soft springs such folds are
#: spurious equilibria.
SPRING_LIMIT_RAD = math.pi / 2


@dataclass(frozen=True)
class Structure:
    """What a built CasADi function depends on besides numbers: the arm's joint roles.

    The arm is a base yaw motor, then per link a pitch motor followed by that link's virtual
    hinges, each hinge two springs (out-of-plane, then in-plane bending). All indices are
    0-based positions in the full joint vector q.

    Attributes
    ----------
    hinges_per_link : tuple of int, default (1, 1)
        Virtual hinges of each link, a count (the article's model: one per link).
    weighs : bool, default False
        Whether the arm has weight (gravity and some mass): only then do the built functions
        carry the weight's terms (a weightless arm's builds stay as lean as without them).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> s = ia.Structure((1, 1))          # the same as ia.Robot().structure
    >>> s.n_joints, s.motor_joints, s.spring_joints
    (7, (0, 1, 4), (2, 3, 5, 6))
    >>> s.assemble([0.1, 0.2, 0.3], [0.0, 0.0, 0.0, 0.0]).tolist()   # motors, springs -> q
    [0.1, 0.2, 0.0, 0.0, 0.3, 0.0, 0.0]
    """

    hinges_per_link: tuple[int, ...] = (1, 1)
    weighs: bool = False

    def __post_init__(self):
        if not isinstance(self.weighs, bool):
            raise TaskError("must be true or false", key="weighs")
        hs = self.hinges_per_link
        if not isinstance(hs, (list, tuple)) or not all(
                is_real(x) and float(x).is_integer() for x in hs):
            raise TaskError(f"must be whole numbers of hinges, one per link, got {hs!r}",
                            key="hinges_per_link")
        h = tuple(int(x) for x in hs)
        if not h or any(x < 1 for x in h):
            raise TaskError("every link needs at least one hinge", key="hinges_per_link")
        object.__setattr__(self, "hinges_per_link", h)

    @property
    def n_links(self) -> int:
        return len(self.hinges_per_link)

    @property
    def n_hinges(self) -> int:
        return sum(self.hinges_per_link)

    @property
    def n_springs(self) -> int:
        return 2 * self.n_hinges

    @property
    def n_motors(self) -> int:
        return 1 + self.n_links

    @property
    def n_joints(self) -> int:
        return self.n_motors + self.n_springs

    @functools.cached_property
    def roles(self) -> tuple[tuple, ...]:
        """Per joint: ("motor", motor index) or ("spring", link, hinge in link, plane)."""
        out = [("motor", 0)]
        for link, n in enumerate(self.hinges_per_link):
            out.append(("motor", link + 1))
            for h in range(n):
                out += [("spring", link, h, "out-of-plane"), ("spring", link, h, "in-plane")]
        return tuple(out)

    @functools.cached_property
    def motor_joints(self) -> tuple[int, ...]:
        return tuple(i for i, r in enumerate(self.roles) if r[0] == "motor")

    @functools.cached_property
    def spring_joints(self) -> tuple[int, ...]:
        return tuple(i for i, r in enumerate(self.roles) if r[0] == "spring")

    @functools.cached_property
    def spring_link(self) -> tuple[int, ...]:
        """The link of each spring (in spring order)."""
        return tuple(self.roles[i][1] for i in self.spring_joints)

    def springs_of_link(self, link: int) -> tuple[int, ...]:
        """Positions in the spring vector of one link's springs."""
        return tuple(j for j, lk in enumerate(self.spring_link) if lk == link)

    def hinges_of_link(self, link: int) -> tuple[int, ...]:
        """Positions in the hinge vector of one link's hinges."""
        start = sum(self.hinges_per_link[:link])
        return tuple(range(start, start + self.hinges_per_link[link]))

    def segment_joints(self, link: int) -> tuple[int, ...]:
        """The joints whose DH rows carry one link's rigid segments, in order: its motor (the
        joint-to-first-hinge segment), then each hinge's in-plane spring (the segment to the
        next hinge, or to the tip)."""
        return tuple(i for i, r in enumerate(self.roles)
                     if r == ("motor", link + 1) or (r[0] == "spring" and r[1] == link
                                                     and r[3] == "in-plane"))

    @functools.cached_property
    def spring_names(self) -> tuple[str, ...]:
        """Column names of the springs, in spring order: ``link1_out``, ``link1_in``, ... for
        one hinge a link, ``link1_h1_out``, ``link1_h1_in``, ``link1_h2_out``, ... else."""
        one = all(n == 1 for n in self.hinges_per_link)
        short = {"out-of-plane": "out", "in-plane": "in"}
        return tuple(f"link{lk + 1}{'' if one else f'_h{h + 1}'}_{short[plane]}"
                     for _, lk, h, plane in (self.roles[i] for i in self.spring_joints))

    @property
    def spring_legend(self) -> str:
        """How a spring vector reads, for printed output: "link 1 out/in, link 2 out/in" for
        one hinge a link, else the hinge pairs of each link."""
        if all(n == 1 for n in self.hinges_per_link):
            return ", ".join(f"link {i + 1} out/in" for i in range(self.n_links))
        return "out/in per hinge, joint to tip: " + ", ".join(
            f"link {i + 1} x{n}" for i, n in enumerate(self.hinges_per_link))

    def hinge_springs(self) -> tuple[tuple[int, int], ...]:
        """(out-of-plane, in-plane) spring positions of each hinge, link by link."""
        return tuple((2 * h, 2 * h + 1) for h in range(self.n_hinges))

    @functools.cached_property
    def parameters(self) -> Layout:
        """The layout of a robot's numbers in every built function of this structure."""
        return robot_layout(self)

    def assemble(self, motor, spring):
        """Full q (..., n_joints) from motor angles (..., n_motors) and springs (..., n_springs).

        numpy (batched) or CasADi columns.
        """
        from .ops import is_casadi

        order = []
        mi = si = 0
        for r in self.roles:
            if r[0] == "motor":
                order.append(("m", mi))
                mi += 1
            else:
                order.append(("s", si))
                si += 1
        if is_casadi(motor, spring):
            import casadi as ca

            return ca.vertcat(*[motor[i] if w == "m" else spring[i] for w, i in order])
        m, s = np.asarray(motor, float), np.asarray(spring, float)
        parts = [m[..., i] if w == "m" else s[..., i] for w, i in order]
        return np.stack(np.broadcast_arrays(*parts), axis=-1)



#: The largest motor limit in degrees a robot block (and ``motor_limits_deg=``) takes: ten turns.
MOTOR_LIMIT_BOUND_DEG = 3600.0
#: Bounds of a beam link model's material numbers (a guard against unit slips).
YOUNG_MODULUS_BOUNDS_MPA = (1e-3, 1e6)
#: The shear coefficient j a bench set-up may have: a thin tube's is 0.5, a solid section's
#: about 0.9; far below, the shear term makes any stiffness mean any modulus (a robot's beam
#: link takes (0, 1]: its chain of hinges must fit the link, which refuses a j that small).
SHEAR_COEFFICIENT_BOUNDS = (0.01, 1.0)


@dataclass(frozen=True)
class BeamLinkModel:
    """A link as a chain of virtual hinges fitted to the inflatable-beam law (eq. 1).

    The hinges sit at the Gauss-Legendre nodes of the link; their stiffnesses (the same in
    both bending planes) make the link's tip deflection and tip rotation under a tip force and
    under a tip moment those of eq. 1 exactly for three hinges or more
    (:func:`inflarm_opt.model.beam.hinge_chain`). Eq. 1 is evaluated at the robot's
    :attr:`Robot.beam_pressure_kPa`.

    Attributes
    ----------
    hinges : int, default 3
        Virtual hinges of the link, 1 to 12 (3 is the fewest that match eq. 1 with its shear).
    young_modulus_MPa : float, default 136.0
        The fabric's Young's modulus E, MPa (136 MPa: the article's, from its k_bar).
    poisson_ratio : float, default 0.3
        nu, for the shear modulus G = E / (2 (1 + nu)).
    shear_coefficient : float, default 0.5
        j of eq. 1's shear term (0.5 for thin circular tubes).
    pressure_kPa : float or None, default None
        The pressure at which eq. 1 gives this link's hinges, kPa; None: the robot's
        :attr:`Robot.beam_pressure_kPa`.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> link = ia.Link(link_model=ia.BeamLinkModel(hinges=3))
    >>> offsets, k = link.hinges_at(35.0)   # m from the joint, Nm/rad per spring
    >>> [round(x, 4) for x in offsets], len(k)
    ([0.0676, 0.3, 0.5324], 6)
    """

    hinges: int = 3
    young_modulus_MPa: float = 136.0
    poisson_ratio: float = 0.3
    shear_coefficient: float = 0.5
    pressure_kPa: float | None = None

    def __post_init__(self):
        from .beam import MAX_HINGES

        pk = self.pressure_kPa
        if pk is not None:
            if not is_real(pk) or not (math.isfinite(pk) and 0 <= pk <= PRESSURE_BOUNDS_KPA[1]):
                raise TaskError(f"must be a pressure >= 0 in kPa, got {pk!r}", key="pressure_kPa")
            object.__setattr__(self, "pressure_kPa", float(pk))

        n = self.hinges
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not \
                1 <= n <= MAX_HINGES:
            raise TaskError(f"must be a whole number from 1 to {MAX_HINGES}, got {n!r}",
                            key="hinges")
        object.__setattr__(self, "hinges", int(n))
        lo, hi = YOUNG_MODULUS_BOUNDS_MPA
        checks = (("young_modulus_MPa", lambda v: lo <= v <= hi, f"between {lo:g} and {hi:g}"
                   " MPa"), ("poisson_ratio", lambda v: -1 < v <= 0.5, "in (-1, 0.5]"),
                  ("shear_coefficient", lambda v: 0 < v <= 1, "in (0, 1]"))
        for key, ok, what in checks:
            v = getattr(self, key)
            if not is_real(v) or not math.isfinite(v) or not ok(v):
                raise TaskError(f"must be a number {what}, got {v!r}", key=key)
            object.__setattr__(self, key, float(v))

    def to_dict(self) -> dict:
        out = {"hinges": self.hinges, "young_modulus_MPa": self.young_modulus_MPa,
               "poisson_ratio": self.poisson_ratio, "shear_coefficient": self.shear_coefficient}
        if self.pressure_kPa is not None:
            out["pressure_kPa"] = self.pressure_kPa
        return out


@functools.lru_cache(maxsize=256)
def _beam_hinges(model: BeamLinkModel, length_m, radius_m, wall_m, pressure_kPa):
    from .beam import hinge_chain

    x, k = hinge_chain(model.hinges, length_m, pressure_kPa * 1e3, radius_m, wall_m,
                       model.young_modulus_MPa * 1e6, model.poisson_ratio,
                       model.shear_coefficient)
    return tuple(float(v) for v in x), tuple(float(v) for kk in k for v in (kk, kk))


@dataclass(frozen=True, init=False)
class Link:
    """One inflatable link as a pseudo-rigid body with a two-spring virtual hinge.

    The defaults are the article's prototype link. Invalid values raise :class:`TaskError`
    (with the field as ``key``).

    Attributes
    ----------
    length_m : float, default 0.6
        L, joint axis to the next joint axis (or to the end effector), m.
    hinge_offset_m : float, default 0.03
        l1, the joint-to-hinge segment, m (0 < l1 < L); the hinge-to-tip segment is L - l1.
    radius_m, wall_thickness_m : float, default 0.055 and 0.0005
        Tube radius r and fabric wall thickness t, m.
    stiffness_Nm_per_rad : float or tuple of 2 floats, default (172.71, 172.71)
        (out-of-plane, in-plane) spring stiffness, Nm/rad (one number: both): the springs at
        DH joints (3, 4) of link 1 and (6, 7) of link 2.
    spring_stiffness_Nm_per_rad : float or tuple of 2 floats, optional
        The same, by the robot block's key (keyword only; give one of the two).
    mass_kg : float, default 0.0
        The link's mass, kg, spread uniformly along it: each rigid segment (joint to hinge,
        hinge to tip) carries its share of the length as a point mass at its own midpoint.
        It weighs only where the robot has ``gravity_m_per_s2``.
    stiffness_table : StiffnessTable, optional
        The stiffness measured at several pressures, k(p) (:mod:`inflarm_opt.model.stiffness`);
        ``stiffness_Nm_per_rad`` is then the table's mean (the article's k_bar) and every job
        uses k at its pressure (:meth:`Robot.at_pressure`).
    link_model : BeamLinkModel or None, default None
        None: the article's model (one hinge at ``hinge_offset_m`` with
        ``stiffness_Nm_per_rad``). A :class:`BeamLinkModel`: a chain of hinges fitted to eq. 1
        instead (``hinge_offset_m`` and the stiffness are then not used; no stiffness table).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> link = ia.Link(length_m=0.5, stiffness_Nm_per_rad=(170.0, 175.0))
    >>> link.tip_segment_m, link.stiffness_Nm_per_rad   # m, Nm/rad
    (0.47, (170.0, 175.0))
    >>> try:
    ...     ia.Link(hinge_offset_m=0.7)
    ... except ia.TaskError as e:
    ...     print(e.key, "|", e.reason)
    hinge_offset_m | must be inside the link (less than length_m)
    """

    length_m: float = 0.6
    hinge_offset_m: float = 0.03
    radius_m: float = 0.055
    wall_thickness_m: float = 0.0005
    stiffness_Nm_per_rad: tuple[float, float] = (
        PROTOTYPE_STIFFNESS_NM_PER_RAD,
        PROTOTYPE_STIFFNESS_NM_PER_RAD,
    )
    mass_kg: float = 0.0
    stiffness_table: StiffnessTable | None = None
    link_model: BeamLinkModel | None = None

    def __init__(self, length_m: float = 0.6, hinge_offset_m: float = 0.03,
                 radius_m: float = 0.055, wall_thickness_m: float = 0.0005,
                 stiffness_Nm_per_rad=None, mass_kg: float = 0.0,
                 stiffness_table: StiffnessTable | None = None,
                 link_model: BeamLinkModel | None = None, *,
                 spring_stiffness_Nm_per_rad=None):
        # spring_stiffness_Nm_per_rad: the robot block's key, the same as stiffness_Nm_per_rad
        if stiffness_Nm_per_rad is not None and spring_stiffness_Nm_per_rad is not None and \
                stiffness_Nm_per_rad != spring_stiffness_Nm_per_rad:
            raise TaskError("give spring_stiffness_Nm_per_rad or stiffness_Nm_per_rad, not both",
                            key="spring_stiffness_Nm_per_rad")
        k = spring_stiffness_Nm_per_rad if stiffness_Nm_per_rad is None else stiffness_Nm_per_rad
        values = {"length_m": length_m, "hinge_offset_m": hinge_offset_m, "radius_m": radius_m,
                  "wall_thickness_m": wall_thickness_m, "mass_kg": mass_kg,
                  "stiffness_table": stiffness_table, "link_model": link_model,
                  "stiffness_Nm_per_rad": (PROTOTYPE_STIFFNESS_NM_PER_RAD,) * 2 if k is None
                  else k}
        for name, v in values.items():
            object.__setattr__(self, name, v)
        self.__post_init__()

    @property
    def spring_stiffness_Nm_per_rad(self) -> tuple[float, float]:
        """(out-of-plane, in-plane) k, Nm/rad: the robot block's name for
        ``stiffness_Nm_per_rad``."""
        return self.stiffness_Nm_per_rad

    def __post_init__(self):
        object.__setattr__(self, "mass_kg", _mass(self.mass_kg, "mass_kg"))
        if self.link_model is not None:
            if not isinstance(self.link_model, BeamLinkModel):
                raise TaskError("must be a BeamLinkModel or None (the article's)",
                                key="link_model")
            if self.stiffness_table is not None:
                raise TaskError("a beam link model computes its stiffness from eq. 1: give no"
                                " stiffness table", key="stiffness_table")
        if self.stiffness_table is not None:
            if not isinstance(self.stiffness_table, StiffnessTable):
                raise TaskError("must be a StiffnessTable", key="stiffness_table")
            object.__setattr__(self, "stiffness_Nm_per_rad", self.stiffness_table.mean_Nm_per_rad)
        for name in ("length_m", "hinge_offset_m", "radius_m", "wall_thickness_m"):
            v = getattr(self, name)
            if not is_real(v) or not (math.isfinite(v) and v > 0):
                raise TaskError(f"must be a positive finite number, got {v!r}", key=name)
            lo, hi = LINK_BOUNDS[name]
            if not lo <= v <= hi:
                raise TaskError(f"must be between {lo:g} and {hi:g} m, got {float(v)!r}", key=name)
            object.__setattr__(self, name, float(v))
        if self.link_model is None and not self.hinge_offset_m < self.length_m:
            raise TaskError("must be inside the link (less than length_m)", key="hinge_offset_m")
        if not self.wall_thickness_m < self.radius_m:
            raise TaskError(f"must be less than radius_m ({self.radius_m:g} m): a tube's wall is"
                            " thinner than its radius", key="wall_thickness_m")
        k = self.stiffness_Nm_per_rad
        k = as_floats((k, k) if is_real(k) else k, "stiffness_Nm_per_rad")
        if k.shape != (2,) or not all(x > 0 for x in k):
            raise TaskError("must be two positive finite numbers", key="stiffness_Nm_per_rad")
        lo, hi = STIFFNESS_BOUNDS_NM_PER_RAD
        if not all(lo <= x <= hi for x in k):
            raise TaskError(f"must be between {lo:g} and {hi:g} Nm/rad, got {k.tolist()}",
                            key="stiffness_Nm_per_rad")
        object.__setattr__(self, "stiffness_Nm_per_rad", tuple(float(x) for x in k))

    @property
    def tip_segment_m(self) -> float:
        """l2 = L - l1."""
        return self.length_m - self.hinge_offset_m

    @property
    def n_hinges(self) -> int:
        """Virtual hinges of this link (1: the article's model)."""
        return 1 if self.link_model is None else self.link_model.hinges

    def hinges_at(self, pressure_kPa: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(hinge offsets from the joint (n_hinges,), m; spring stiffnesses (2 n_hinges,),
        Nm/rad, out-of-plane then in-plane per hinge) of this link at a pressure (the article's
        model does not depend on it)."""
        if self.link_model is None:
            return (self.hinge_offset_m,), tuple(self.stiffness_Nm_per_rad)
        m = self.link_model
        return _beam_hinges(m, self.length_m, self.radius_m, self.wall_thickness_m,
                            float(pressure_kPa if m.pressure_kPa is None else m.pressure_kPa))


#: The largest mass a link, motor or tool may have, kg (a guard against unit slips).
MASS_BOUND_KG = 1e4
#: The largest gravity vector, m/s^2 (a few g; a guard against unit slips).
GRAVITY_BOUND = 100.0


def _mass(v, key) -> float:
    if not is_real(v) or not (math.isfinite(v) and 0 <= v <= MASS_BOUND_KG):
        raise TaskError(f"must be a mass between 0 and {MASS_BOUND_KG:g} kg, got {v!r}", key=key)
    return float(v)



#: Pressures per interval of a table's rows at which the spread's box is checked.
SPREAD_CHECK_POINTS = 9


def _check_spread(spread, links, prange, interpolation) -> None:
    """A sigma's box k +- 3 sigma must stay above zero stiffness at every spring, at every
    pressure of the range (a table: at the range's ends and its rows inside it, where k(p) and
    sigma_k(p) turn, and, for a smooth table's own sigma_k, at SPREAD_CHECK_POINTS between each
    two): an arm whose springs may not hold has no answer to spread around."""
    from .stiffness import BOX_SIGMAS

    if spread.range_Nm_per_rad is not None:  # a range must hold the springs it spreads
        a, b = spread.range_Nm_per_rad
        for i, lk in enumerate(links):  # a table: k at every row (between and beyond the
            t = lk.stiffness_table      # rows k(p) stays within theirs, linear or pchip)
            k = np.atleast_1d(lk.stiffness_Nm_per_rad if t is None else t.k_Nm_per_rad)
            k = np.asarray(k, float).reshape(-1, 1 if t is None else 2)
            bad = np.argwhere((k < a) | (k > b))
            if bad.size:
                r, c = bad[0]
                at = "" if t is None else f" at {t.pressure_kPa[r]:g} kPa"
                raise TaskError(f"must contain every spring's nominal stiffness: link {i + 1}"
                                f" has k = {k[r, c]:g} Nm/rad{at}, outside [{a:g}, {b:g}] (the"
                                " box would never hold the springs the answer is solved for)",
                                key="stiffness_uncertainty.range_Nm_per_rad")
        return
    lo, hi = prange
    n_before = 0
    for i, lk in enumerate(links):
        t = lk.stiffness_table
        n = len(np.atleast_1d(lk.stiffness_Nm_per_rad)) if t is None else 2
        if spread.from_table and (t is None or t.sigma_k_Nm_per_rad is None):
            continue  # box() names the missing sigma_k when it is asked for
        ps = [lo] if t is None else sorted({lo, hi, *(p for p in t.pressure_kPa if lo < p < hi)})
        if t is not None and len(ps) > 1 and interpolation != "linear" and \
                spread.from_table:  # and between them: a smooth k sags below the chord where
            # its sigma_k (linear) does not (k(15) = 103.875 against 3 sigma = 104.85, every
            # row passing, had failed every job at 15 kPa with an internal key); with linear k,
            # or one sigma for every pressure, the rows decide (a monotone cubic stays between
            # its rows' values)
            ps = np.unique(np.concatenate([np.linspace(a, b, SPREAD_CHECK_POINTS)
                                           for a, b in zip(ps, ps[1:])])).tolist()
        for p in ps:
            k = np.atleast_1d(lk.stiffness_Nm_per_rad if t is None
                              else t.k_at(p, interpolation)).astype(float)
            if spread.from_table:
                sigma, key = np.full(k.shape, float(t.sigma_at(p))), f"links[{i}].stiffness_table"
            elif spread.sigmas_Nm_per_rad is not None:
                s = np.asarray(spread.sigmas_Nm_per_rad, float)
                n_springs = sum(2 * lk_.n_hinges for lk_ in links)
                if s.size != n_springs:
                    raise TaskError(f"must be one sigma per spring ({n_springs}), got {s.size}",
                                    key="stiffness_uncertainty.sigmas_Nm_per_rad")
                sigma = s[n_before:n_before + len(k)]
                key = "stiffness_uncertainty.sigmas_Nm_per_rad"
            else:
                sigma, key = np.full(k.shape, spread.sigma_Nm_per_rad), \
                    "stiffness_uncertainty.sigma_Nm_per_rad"
            bad = np.flatnonzero(k - BOX_SIGMAS * sigma <= 0)
            if bad.size:
                j = int(bad[0])
                at = f" at {p:g} kPa" if t is not None else ""
                raise TaskError(f"k - {BOX_SIGMAS:g} sigma must stay above 0 Nm/rad: link {i + 1}"
                                f" has k = {k[j]:g} Nm/rad{at} and {BOX_SIGMAS:g} sigma ="
                                f" {BOX_SIGMAS * sigma[j]:g} Nm/rad (the box would reach springs"
                                " that hold nothing)", key=key)
        n_before += n

@dataclass(frozen=True)
class Robot:
    """The two-link inflatable arm: its links, pressure range, motor limits, wrinkling law.

    The defaults are the article's prototype (:func:`prototype`). Invalid values raise
    :class:`TaskError` (with the field as ``key``). Solvers are built once per
    :class:`Structure` (the hinges per link, whether the arm weighs): the robot's numbers
    (lengths, radii, stiffness, masses, pressures, limits) are their parameters, so robots of
    one structure share them.

    Attributes
    ----------
    links : tuple of 2 Link, default (Link(), Link())
        Shoulder-to-elbow link, then elbow-to-end-effector link.
    pressure_range_kPa : (float, float), default (10.0, 60.0)
        Admissible inflation gauge pressures (low, high), kPa.
    tested_pressures_kPa : tuple of float, or None
        Pressures at which the links were characterized, kPa; the recommended pressure is the
        lowest of these that covers the requirement. None: the article's 10, 20, ..., 60 kPa
        that lie inside the pressure range.
    motor_limits_rad : tuple of 3 (lo, hi) pairs, or None
        Joint limits of the three motors (yaw, shoulder, elbow), rad; None means unlimited.
    motor_limits_deg : 3 (lo, hi) pairs, optional
        The same in degrees, by the robot block's key (keyword only; give one of the two; the
        robot keeps them in rad, and ``robot.motor_limits_deg`` reads them back).
    motor_torque_limits_Nm : tuple of 3 positive floats, or None
        The largest load torque each motor (yaw, shoulder, elbow) can hold, Nm (|tau_m| <=
        limit); None means unlimited. Every job checks it (status ``torque_limit``).
    wrinkling_criterion : str, default "article"
        A key of :data:`WRINKLING_COEFFICIENTS` ("article", "onset", "collapse"): M_w(p) =
        c p r^3, in Nm for p in Pa and r in m.
    gravity_m_per_s2 : tuple of 3 floats, default (0, 0, 0)
        The gravity vector in the base frame, m/s^2 (z up: ``(0, 0, -9.81)`` on the ground);
        zero is the article's weightless arm (in space).
    elbow_motor_mass_kg, ee_mass_kg : float, default 0.0
        Point masses at the elbow joint and at the end effector (a tool or gripper), kg; the
        links' own masses are each :class:`Link`'s ``mass_kg``.
    floor_z_m : float or None, default None
        A floor below the shoulder (z < 0, m): every joint origin, mass point and the end
        effector must stay above it; None: no floor.
    stiffness_interpolation : str, default "linear"
        How the links' stiffness tables are read between their rows: "linear" or "smooth"
        (monotone, C1); constant outside the rows.
    operating_pressure_kPa : float or None, default None
        The pressure the arm runs at (within the range), kPa: with stiffness tables, the pose's
        and the trajectory's motor angles are for it (default: the recommended tested pressure).
    stiffness_uncertainty : StiffnessUncertainty or None, default None
        The spread of the springs' k (:class:`~inflarm_opt.model.stiffness.
        StiffnessUncertainty`); the pose then reports what it does to the answer
        (:mod:`inflarm_opt.uncertainty`).

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> robot = ia.Robot(links=(ia.Link(), ia.Link(length_m=0.5)), pressure_range_kPa=(5, 35))
    >>> robot.reach_m, robot.pressure_range_kPa, robot.tested_pressures_kPa   # m, kPa, kPa
    (1.1, (5.0, 35.0), (10.0, 20.0, 30.0))
    >>> robot.structure.n_joints   # 3 motors and 2 springs per link
    7
    """

    links: tuple[Link, Link] = field(default_factory=lambda: (Link(), Link()))
    pressure_range_kPa: tuple[float, float] = (10.0, 60.0)
    tested_pressures_kPa: tuple[float, ...] | None = None
    motor_limits_rad: tuple[tuple[float, float], ...] | None = None
    wrinkling_criterion: str = "article"
    motor_torque_limits_Nm: tuple[float, float, float] | None = None
    gravity_m_per_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    elbow_motor_mass_kg: float = 0.0
    ee_mass_kg: float = 0.0
    floor_z_m: float | None = None
    stiffness_interpolation: str = "linear"
    operating_pressure_kPa: float | None = None
    stiffness_uncertainty: StiffnessUncertainty | None = None

    def __post_init__(self):
        links = tuple(self.links) if isinstance(self.links, (list, tuple)) else ()
        if len(links) != 2 or not all(isinstance(lk, Link) for lk in links):
            raise TaskError("the arm has exactly two links (two Link objects)", key="links")
        object.__setattr__(self, "links", links)
        pr = as_floats(self.pressure_range_kPa, "pressure_range_kPa", finite=False)
        if pr.shape != (2,):
            raise TaskError("must be [low, high] with 0 <= low < high", key="pressure_range_kPa")
        lo, hi = (float(x) for x in pr)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise TaskError("must be [low, high] with 0 <= low < high", key="pressure_range_kPa")
        if hi > PRESSURE_BOUNDS_KPA[1]:
            raise TaskError(f"must stay below {PRESSURE_BOUNDS_KPA[1]:g} kPa, got {float(hi)!r}",
                            key="pressure_range_kPa")
        object.__setattr__(self, "pressure_range_kPa", (lo, hi))
        tested = self.tested_pressures_kPa
        if tested is None:
            tested = tuple(x for x in PROTOTYPE_TESTED_PRESSURES_KPA if lo <= x <= hi)
        tested = tuple(sorted(float(x) for x in as_floats(tested, "tested_pressures_kPa",
                                                          finite=False).ravel()))
        if not all(math.isfinite(x) and x > 0 for x in tested):
            raise TaskError("must be positive finite numbers", key="tested_pressures_kPa")
        if not all(lo <= x <= hi for x in tested):
            raise TaskError("must lie inside pressure_range_kPa", key="tested_pressures_kPa")
        if len(set(tested)) < len(tested):
            raise TaskError("lists a pressure more than once", key="tested_pressures_kPa")
        object.__setattr__(self, "tested_pressures_kPa", tested)
        if not isinstance(self.wrinkling_criterion, str) or \
                self.wrinkling_criterion not in WRINKLING_COEFFICIENTS:
            raise TaskError(f"must be one of {sorted(WRINKLING_COEFFICIENTS)}",
                            key="wrinkling_criterion")
        if self.motor_limits_rad is not None:
            arr = as_floats(self.motor_limits_rad, "motor_limits_rad")
            if arr.shape != (3, 2):
                raise TaskError("must be three [low, high] pairs, low < high", key="motor_limits_rad")
            lims = tuple((float(a), float(b)) for a, b in arr)
            if not np.all(np.abs(arr) <= math.radians(MOTOR_LIMIT_BOUND_DEG)):  # the block's
                raise TaskError(f"must be at most {math.radians(MOTOR_LIMIT_BOUND_DEG):.6g} rad"
                                f" ({MOTOR_LIMIT_BOUND_DEG:g} deg) in magnitude",
                                key="motor_limits_rad")
            if any(not a < b for a, b in lims):
                raise TaskError("must be three [low, high] pairs, low < high", key="motor_limits_rad")
            object.__setattr__(self, "motor_limits_rad", lims)
        if self.motor_torque_limits_Nm is not None:
            t = as_floats(self.motor_torque_limits_Nm, "motor_torque_limits_Nm", finite=False)
            if t.shape != (3,) or not np.all(np.isfinite(t) & (t > 0)):
                raise TaskError("must be three positive finite torques [yaw, shoulder, elbow]"
                                " in Nm", key="motor_torque_limits_Nm")
            object.__setattr__(self, "motor_torque_limits_Nm", tuple(float(v) for v in t))
        g = as_floats(self.gravity_m_per_s2, "gravity_m_per_s2", finite=False)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) > GRAVITY_BOUND:
            raise TaskError(f"must be three finite numbers [x, y, z] in m/s^2, at most"
                            f" {GRAVITY_BOUND:g} long", key="gravity_m_per_s2")
        object.__setattr__(self, "gravity_m_per_s2", tuple(float(v) for v in g))
        for key in ("elbow_motor_mass_kg", "ee_mass_kg"):
            object.__setattr__(self, key, _mass(getattr(self, key), key))
        if self.stiffness_interpolation not in INTERPOLATIONS:
            raise TaskError(f"must be one of {', '.join(INTERPOLATIONS)}",
                            key="stiffness_interpolation")
        if self.operating_pressure_kPa is not None:
            op = self.operating_pressure_kPa
            if not is_real(op) or not lo <= op <= hi:
                raise TaskError(f"must be a pressure within the range [{lo:g}, {hi:g}] kPa,"
                                f" got {op!r}", key="operating_pressure_kPa")
            object.__setattr__(self, "operating_pressure_kPa", float(op))
        if self.stiffness_uncertainty is not None and self.beam_links:
            raise TaskError("is the spread of the article's two springs a link; a beam link"
                            " model's springs all follow its E (give link_model: article)",
                            key="stiffness_uncertainty")
        if self.stiffness_uncertainty is not None:
            if not isinstance(self.stiffness_uncertainty, StiffnessUncertainty):
                raise TaskError("must be a StiffnessUncertainty or None, got"
                                f" {type(self.stiffness_uncertainty).__name__}",
                                key="stiffness_uncertainty")
            _check_spread(self.stiffness_uncertainty, links, (lo, hi),
                          self.stiffness_interpolation)
        for i, lk in enumerate(links):  # a beam link's fit must exist (a geometry eq. 1
            if lk.link_model is not None:  # cannot chain)
                try:
                    lk.hinges_at(self.beam_pressure_kPa)
                except TaskError as e:
                    raise TaskError(e.reason, key=f"links[{i}].link_model") from None
        if self.floor_z_m is not None:
            f = self.floor_z_m
            if not is_real(f) or \
                    not (math.isfinite(f) and f < 0):
                raise TaskError(f"must be a height below the shoulder (a negative number of"
                                f" metres), got {f!r}", key="floor_z_m")
            object.__setattr__(self, "floor_z_m", float(f))

    @property
    def wrinkling_coefficient(self) -> float:
        return WRINKLING_COEFFICIENTS[self.wrinkling_criterion]

    @functools.cached_property
    def structure(self) -> Structure:
        """Joint roles and hinge counts: the key of every built solver (built once per robot,
        as its role indices are read on every model call)."""
        masses = [lk.mass_kg for lk in self.links] + [self.elbow_motor_mass_kg, self.ee_mass_kg]
        weighs = any(self.gravity_m_per_s2) and any(m > 0 for m in masses)
        return Structure(tuple(lk.n_hinges for lk in self.links), weighs=bool(weighs))

    @functools.cached_property
    def params(self) -> ArmParams:
        """This robot's numbers as the model reads them (numpy arrays)."""
        return ArmParams(self.structure, **self.structure.parameters.unpack(self.vector))

    @functools.cached_property
    def vector(self) -> np.ndarray:
        """This robot's numbers as one flat parameter vector (``structure.parameters``)."""
        p = self.beam_pressure_kPa
        hinges = [lk.hinges_at(p) for lk in self.links]
        v = self.structure.parameters.pack(
            k=[k for _, ks in hinges for k in ks],
            length=[lk.length_m for lk in self.links],
            hinge=[x for xs, _ in hinges for x in xs],
            radius=[lk.radius_m for lk in self.links],
            wrinkling=[self.wrinkling_coefficient], gravity=list(self.gravity_m_per_s2),
            link_mass=[lk.mass_kg for lk in self.links],
            motor_mass=[self.elbow_motor_mass_kg] * (len(self.links) - 1),
            ee_mass=[self.ee_mass_kg])
        v.setflags(write=False)  # a frozen robot's numbers (an edit had changed every later
        return v  # solve of a robot that still compared equal to the prototype)

    @property
    def beam_pressure_kPa(self) -> float:
        """The pressure at which beam links (:class:`BeamLinkModel`) evaluate eq. 1, kPa: the
        operating pressure, else the mean of the tested pressures (as the article's k_bar is
        the mean of its k), else the middle of the range. Eq. 1 moves by about 2.4 % over
        10-60 kPa, which this one stiffness leaves out (like the article's k_bar)."""
        if self.operating_pressure_kPa is not None:
            return self.operating_pressure_kPa
        if self.tested_pressures_kPa:
            return float(np.mean(self.tested_pressures_kPa))
        return 0.5 * sum(self.pressure_range_kPa)

    def with_pressures(self, **changes) -> Robot:
        """This robot with its pressure fields changed (``pressure_range_kPa``,
        ``tested_pressures_kPa``, ...) but its beam links' hinges kept: each beam link's eq. 1
        pinned at this robot's :attr:`beam_pressure_kPa` (a job that narrows or widens the range
        must not change the springs)."""
        p = self.beam_pressure_kPa
        links = tuple(lk if lk.link_model is None or lk.link_model.pressure_kPa is not None else
                      dataclasses.replace(lk, link_model=dataclasses.replace(lk.link_model,
                                                                             pressure_kPa=p))
                      for lk in self.links)
        return dataclasses.replace(self, links=links, **changes)

    @property
    def beam_links(self) -> bool:
        """Whether some link is a chain of hinges fitted to eq. 1 (not the article's)."""
        return any(lk.link_model is not None for lk in self.links)

    @property
    def motor_limits_deg(self):
        """The motor limits in degrees (the robot block's ``motor_limits_deg``), or None."""
        if self.motor_limits_rad is None:
            return None
        return tuple((math.degrees(a), math.degrees(b)) for a, b in self.motor_limits_rad)

    @property
    def stiffness_varies(self) -> bool:
        """Whether k depends on the pressure (a link's table with different rows)."""
        return any(lk.stiffness_table is not None and not lk.stiffness_table.constant
                   for lk in self.links)

    @property
    def table_pressures_kPa(self) -> tuple:
        """The rows' pressures of every link's stiffness table, sorted, kPa (empty without
        tables): where k(p) changes slope."""
        return tuple(sorted({float(p) for lk in self.links if lk.stiffness_table is not None
                             for p in lk.stiffness_table.pressure_kPa}))

    def at_pressure(self, pressure_kPa: float) -> Robot:
        """This robot with every link's springs at k(p) of its table (no tables: itself)."""
        if not any(lk.stiffness_table is not None for lk in self.links):
            return self
        links = tuple(lk if lk.stiffness_table is None else dataclasses.replace(
            lk, stiffness_table=None, stiffness_Nm_per_rad=tuple(
                float(v) for v in lk.stiffness_table.k_at(pressure_kPa,
                                                          self.stiffness_interpolation)))
            for lk in self.links)
        spread = self.stiffness_uncertainty
        if spread is not None and spread.from_table:  # the tables' sigma_k at this pressure
            sig = self.spring_sigmas(pressure_kPa)
            spread = None if sig is None else StiffnessUncertainty(
                sigmas_Nm_per_rad=tuple(float(v) for v in sig))
        return dataclasses.replace(self, links=links, stiffness_uncertainty=spread)

    def spring_sigmas(self, pressure_kPa: float):
        """Every spring's sigma_k from its link's stiffness table at the pressure (n_springs,),
        Nm/rad; None unless every link has a table with sigma_k."""
        out = []
        for link, lk in enumerate(self.links):
            t = lk.stiffness_table
            s = None if t is None else t.sigma_at(pressure_kPa)
            if s is None:
                return None
            out += [s] * len(self.structure.springs_of_link(link))
        return np.array(out)

    def pressure_misfit(self, pressure_kPa: float) -> str | None:
        """Why ``pressure_kPa`` is outside the robot's pressure range, or None."""
        lo, hi = self.pressure_range_kPa
        if lo <= pressure_kPa <= hi:
            return None
        return (f"{shown(pressure_kPa)} kPa is outside the robot's pressure range"
                f" [{shown(lo)}, {shown(hi)}] kPa")

    @property
    def down(self) -> np.ndarray:
        """The unit vector of the robot's gravity, else -z (straight down in the base frame)."""
        g = np.asarray(self.gravity_m_per_s2, float)
        n = float(np.linalg.norm(g))
        return g / n if n > 0 else np.array([0.0, 0.0, -1.0])

    def operating_pressure(self, min_pressure_kPa: float) -> float:
        """The pressure the arm runs at for a job that needs ``min_pressure_kPa``: the robot's
        ``operating_pressure_kPa``, else the lowest tested pressure covering it, else the
        requirement itself (within the range), kPa."""
        from .link import recommended_pressure_kPa

        if self.operating_pressure_kPa is not None:
            return self.operating_pressure_kPa
        lo, hi = self.pressure_range_kPa
        need = max(float(min_pressure_kPa), lo)
        rec = recommended_pressure_kPa(need, self.tested_pressures_kPa)
        return float(rec) if rec is not None else min(need, hi)

    @property
    def weighs(self) -> bool:
        """Whether the arm has weight: gravity and some mass."""
        return self.structure.weighs

    @property
    def mass_kg(self) -> float:
        """The arm's moving mass (links, elbow motor, tool), kg."""
        return sum(lk.mass_kg for lk in self.links) + self.elbow_motor_mass_kg + self.ee_mass_kg

    @property
    def radii_m(self) -> tuple[float, float]:
        return (self.links[0].radius_m, self.links[1].radius_m)

    @property
    def reach_m(self) -> float:
        """Largest distance from the shoulder axis to the end effector."""
        return self.links[0].length_m + self.links[1].length_m


_dataclass_init = Robot.__init__


@functools.wraps(_dataclass_init)
def _robot_init(self, *args, motor_limits_deg=None, **kw):
    # motor_limits_deg: the robot block's key, the degrees twin of motor_limits_rad
    if motor_limits_deg is not None:
        if kw.get("motor_limits_rad") is not None or len(args) > 3:
            raise TaskError("give motor_limits_deg or motor_limits_rad, not both",
                            key="motor_limits_deg")
        deg = as_floats(motor_limits_deg, "motor_limits_deg")
        if deg.shape != (3, 2) or not np.all(np.abs(deg) <= MOTOR_LIMIT_BOUND_DEG):
            raise TaskError("must be three [low, high] pairs, low < high, of numbers in degrees"
                            f" (at most {MOTOR_LIMIT_BOUND_DEG:g} in magnitude)",
                            key="motor_limits_deg")
        kw["motor_limits_rad"] = tuple(map(tuple, np.radians(deg).tolist()))
        try:
            return _dataclass_init(self, *args, **kw)
        except TaskError as e:  # named by the keyword given
            if e.key != "motor_limits_rad":
                raise
            raise TaskError(e.reason, key="motor_limits_deg") from None
    _dataclass_init(self, *args, **kw)


Robot.__init__ = _robot_init


def require_robot(robot, key: str = "robot") -> Robot:
    """``robot`` when it is a :class:`Robot`; else TaskError naming the argument ``key`` (every
    job's entry point checks it: a string or None had raised AttributeError deep inside)."""
    if not isinstance(robot, Robot):
        raise TaskError(f"must be a Robot, got {type(robot).__name__}", key=key)
    return robot


def prototype() -> Robot:
    """The article's prototype arm: two identical 0.6 m links, k = 172.71 Nm/rad, 10-60 kPa.

    Returns
    -------
    Robot
        ``Robot()``: links of length 0.6 m, hinge offset 0.03 m, radius 0.055 m, wall
        0.0005 m, both springs 172.71 Nm/rad; pressures 10 to 60 kPa, tested at 10, 20, ...,
        60 kPa; no motor limits; the article's wrinkling criterion.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> robot = ia.prototype()
    >>> robot == ia.Robot(), robot.reach_m, robot.pressure_range_kPa   # m, kPa
    (True, 1.2, (10.0, 60.0))
    >>> robot.links[0].stiffness_Nm_per_rad   # Nm/rad
    (172.71, 172.71)
    """
    return Robot()
