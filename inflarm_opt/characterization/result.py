"""The characterization's result: one entry per pressure (Table 3's row, plus E), k_bar."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from ..core.results import Result, jsonable
from ..core.status import Status
from ..model.robot import BeamLinkModel, Link, Robot
from ..model.stiffness import StiffnessTable

if TYPE_CHECKING:
    from .fit import BenchSetup


@dataclass(frozen=True)
class PressureEntry:
    """One pressure of a characterization (a row of the article's Table 3, plus E).

    ``M_max_Nm`` is None when no point reached M_w. ``angle_rad``/``torque_Nm`` hold the
    bench points (empty for a published table); they are left out of :meth:`to_dict`.
    """

    pressure_kPa: float
    k_Nm_per_rad: float
    sigma_k_Nm_per_rad: float
    M_max_Nm: float | None
    M_w_Nm: float
    E_MPa: float
    n_linear: int | None = None  # points below / at or above M_w (None: no bench points)
    n_saturated: int | None = None
    intercept_Nm: float = 0.0
    angle_rad: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    torque_Nm: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def to_dict(self) -> dict:
        skip = {"angle_rad", "torque_Nm"}
        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self) if f.name not in skip}


@dataclass(frozen=True)
class Characterization(Result):
    """Per-pressure results, k_bar and the assumptions behind E.

    ``status`` is ``"fitted"`` (from bench points) or ``"reference"`` (a published table);
    both are answers (``ok``).
    """

    setup: BenchSetup
    pressures: tuple[PressureEntry, ...]
    k_bar_Nm_per_rad: float
    k_std_Nm_per_rad: float | None
    source: str = ""
    description: str = ""
    #: The link as a chain of hinges fitted to eq. 1 with one E for every pressure
    #: (:func:`~inflarm_opt.characterization.fit.fit_young_modulus`), when asked for.
    link_model: BeamLinkModel | None = None
    #: The rms relative misfit of that E's probe compliances to the measured ones.
    link_model_misfit: float | None = None

    @property
    def pressures_kPa(self) -> tuple[float, ...]:
        return tuple(e.pressure_kPa for e in self.pressures)

    @property
    def E_range_MPa(self) -> tuple[float, float]:
        E = [e.E_MPa for e in self.pressures]
        return (min(E), max(E))

    @property
    def ok(self) -> bool:
        return self.status in (Status.FITTED, Status.REFERENCE)

    def to_dict(self) -> dict:
        return {
            "status": jsonable(self.status), "message": self.message, "ok": self.ok,
            "source": self.source, "description": self.description,
            "k_bar_Nm_per_rad": jsonable(self.k_bar_Nm_per_rad),
            "k_std_Nm_per_rad": jsonable(self.k_std_Nm_per_rad),
            "E_range_MPa": jsonable(self.E_range_MPa),
            "pressures": [e.to_dict() for e in self.pressures],
            "assumptions": self.setup.assumptions(),
            **({} if self.link_model is None else {
                "link_model": self.link_model.to_dict(),
                "link_model_misfit": jsonable(self.link_model_misfit)}),
        }

    def stiffness_table(self) -> StiffnessTable:
        """The characterized k(p) (and sigma_k) as a robot's stiffness table."""
        return StiffnessTable(tuple(e.pressure_kPa for e in self.pressures),
                              tuple(e.k_Nm_per_rad for e in self.pressures),
                              tuple(e.sigma_k_Nm_per_rad for e in self.pressures))

    def robot(self, link_length_m: float = 0.6, pressure_range_kPa=None,
              motor_limits_rad=None, link_mass_kg: float = 0.0, table: bool = False) -> Robot:
        """The arm with two links like the tested one, both springs at k_bar (``table``:
        with the characterized k(p) as each link's stiffness table instead); with a fitted
        ``link_model``, links that are that chain of hinges (no k_bar, no table).

        Geometry (r, t, l1) and the wrinkling criterion come from the bench set-up; the
        tested pressures are the characterized ones; the pressure range defaults to their
        span (for a single pressure, the default robot's range widened to include it: its
        one k is taken as holding there, as k_bar over the span does).
        """
        s, p = self.setup, self.pressures_kPa
        if pressure_range_kPa is None:
            lo, hi = Robot.__dataclass_fields__["pressure_range_kPa"].default
            pressure_range_kPa = (min(p), max(p)) if min(p) < max(p) else \
                (min(lo, min(p)), max(hi, max(p)))
        if self.link_model is not None:
            link = Link(length_m=link_length_m, radius_m=s.radius_m,
                        wall_thickness_m=s.wall_thickness_m, mass_kg=link_mass_kg,
                        link_model=self.link_model)
            return Robot(links=(link, link), pressure_range_kPa=tuple(pressure_range_kPa),
                         tested_pressures_kPa=p, motor_limits_rad=motor_limits_rad,
                         wrinkling_criterion=s.wrinkling_criterion)
        link = Link(length_m=link_length_m, hinge_offset_m=s.hinge_offset_m,
                    radius_m=s.radius_m, wall_thickness_m=s.wall_thickness_m,
                    stiffness_Nm_per_rad=(self.k_bar_Nm_per_rad, self.k_bar_Nm_per_rad),
                    mass_kg=link_mass_kg,
                    stiffness_table=self.stiffness_table() if table else None)
        return Robot(links=(link, link), pressure_range_kPa=tuple(pressure_range_kPa),
                     tested_pressures_kPa=p, motor_limits_rad=motor_limits_rad,
                     wrinkling_criterion=s.wrinkling_criterion)
