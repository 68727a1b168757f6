"""Named parameter layouts: a robot's numbers (and a problem's data) as one flat vector.

A built CasADi function takes the robot as a parameter vector, so one build serves every robot
of the same :class:`~inflarm_opt.model.robot.Structure` and derivatives with respect to the
robot's numbers come for free. :class:`Layout` names the blocks of such a vector once, for the
build (``sym``/``unpack`` on symbols) and for the solve (``pack`` on numbers) alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..core.errors import TaskError
from .ops import is_casadi


class Layout:
    """Ordered named blocks of a flat vector.

    Parameters
    ----------
    *blocks : (name, size) pairs
        Block names and their lengths; a layout may also be built from other layouts with
        ``+``.

    Examples
    --------
    >>> lay = Layout(("target", 3), ("load", 3), ("safety_factor", 1))
    >>> v = lay.pack(target=[1, 2, 3], load=[0, 0, -9.81], safety_factor=1.2)
    >>> lay.size, lay.unpack(v)["load"].tolist()
    (7, [0.0, 0.0, -9.81])
    """

    def __init__(self, *blocks: tuple[str, int]):
        self.blocks = tuple((str(n), int(s)) for n, s in blocks)
        names = [n for n, _ in self.blocks]
        if len(set(names)) != len(names):
            raise TaskError(f"duplicate block names in {names}")
        self._slices, start = {}, 0
        for name, size in self.blocks:
            self._slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def __add__(self, other: Layout) -> Layout:
        return Layout(*self.blocks, *other.blocks)

    def __repr__(self):
        return "Layout(" + ", ".join(f"{n}={s}" for n, s in self.blocks) + ")"

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.blocks)

    def slice(self, name: str) -> slice:
        return self._slices[name]

    def unpack(self, v) -> dict[str, Any]:
        """{name: block} of a flat vector: numpy (..., size) or a CasADi column (size, 1)."""
        if is_casadi(v):
            if v.shape[0] != self.size:
                raise TaskError(f"expected {self.size} entries, got {v.shape[0]}")
            return {n: v[sl] for n, sl in self._slices.items()}
        v = np.asarray(v, float)
        if v.shape[-1] != self.size:
            raise TaskError(f"expected {self.size} entries, got {v.shape[-1]}")
        return {n: v[..., sl] for n, sl in self._slices.items()}

    def pack(self, **values) -> np.ndarray:
        """The flat vector (size,) from one value per block (scalars fill a size-1 block)."""
        if values.keys() != self._slices.keys():
            missing, extra = self._slices.keys() - values.keys(), values.keys() - self._slices.keys()
            raise TaskError(f"blocks missing {sorted(missing)}, unknown {sorted(extra)}")
        out = np.empty(self.size)
        for name, sl in self._slices.items():
            a = np.asarray(values[name], float).ravel()
            if a.size != sl.stop - sl.start:
                raise TaskError(f"block {name!r} needs {sl.stop - sl.start} numbers, got"
                                 f" {a.size}")
            out[sl] = a
        return out

    def pack_columns(self, n: int, **values) -> np.ndarray:
        """(size, n): one column per item; each value is shared (one block) or (n, block)."""
        if int(n) == 1:  # one column: the flat vector (fewer numpy calls, the same checks)
            return self.pack(**values)[:, None]
        out = np.empty((self.size, int(n)))
        missing = set(self.names) ^ set(values)
        if missing:
            raise TaskError(f"blocks missing or unknown: {sorted(missing)}")
        for name, sl in self._slices.items():
            a = np.asarray(values[name], float)
            width = sl.stop - sl.start
            a = a.reshape(1, width) if a.size == width and a.ndim <= 1 else a.reshape(-1, width)
            out[sl] = np.broadcast_to(a, (int(n), width)).T
        return out

    def sym(self, name: str, kind=ca.SX):
        """(symbolic column, its blocks) for building a function."""
        v = kind.sym(name, self.size)
        return v, self.unpack(v)


@dataclass(frozen=True, eq=False)
class ArmParams:
    """A robot's numbers, as numpy arrays or CasADi expressions (what the model reads).

    Attributes
    ----------
    structure : Structure
        Joint roles and hinge counts (the part of the robot that is not a number).
    k : (n_springs,) spring stiffness, Nm/rad, in spring order.
    length : (n_links,) link lengths L, m.
    hinge : (n_hinges,) each hinge's distance from its link's joint, m (link by link).
    radius : (n_links,) tube radii r, m.
    wrinkling : (1,) coefficient c of M_w = c p r^3 (p in Pa).
    gravity : (3,) the gravity vector in the base frame, m/s^2 (zero: the weightless arm).
    link_mass : (n_links,) each link's mass, kg, spread uniformly along it.
    motor_mass : (n_links - 1,) the motors at the joints between links (the elbow), kg.
    ee_mass : (1,) a point mass at the end effector (a tool), kg.
    """

    structure: Any
    k: Any
    length: Any
    hinge: Any
    radius: Any
    wrinkling: Any
    gravity: Any
    link_mass: Any
    motor_mass: Any
    ee_mass: Any

    @property
    def casadi(self) -> bool:
        return is_casadi(self.k)

    def segments(self, link: int) -> list:
        """Segment lengths of one link, joint to first hinge, ..., last hinge to tip, m."""
        hs = [self.hinge[i] for i in self.structure.hinges_of_link(link)]
        marks = [0.0, *hs, self.length[link]]
        return [marks[i + 1] - marks[i] for i in range(len(marks) - 1)]

    @property
    def wrinkling_coefficient(self):
        return self.wrinkling[0]

    @property
    def weightless(self) -> bool:
        """True when the weight's terms are skipped: a structure without weight (its robots'
        gravity or masses are zero: the terms would be exactly zero), or numbers without
        weight. Symbols of a structure with weight always carry them."""
        if not getattr(self.structure, "weighs", True):
            return True
        if self.casadi:
            return False
        cached = self.__dict__.get("_weightless")
        if cached is None:
            masses = np.concatenate([np.ravel(self.link_mass), np.ravel(self.motor_mass),
                                     np.ravel(self.ee_mass)])
            cached = not (np.any(np.asarray(self.gravity) != 0) and np.any(masses != 0))
            object.__setattr__(self, "_weightless", cached)
        return cached


def robot_layout(structure) -> Layout:
    """The parameter layout of every robot with ``structure``."""
    return Layout(("k", structure.n_springs), ("length", structure.n_links),
                  ("hinge", structure.n_hinges), ("radius", structure.n_links),
                  ("wrinkling", 1), ("gravity", 3), ("link_mass", structure.n_links),
                  ("motor_mass", structure.n_links - 1), ("ee_mass", 1))


def params_from_vector(structure, v) -> ArmParams:
    """ArmParams viewing a flat parameter vector (numbers or symbols) of ``structure``."""
    return ArmParams(structure, **robot_layout(structure).unpack(v))


def as_params(arm) -> ArmParams:
    """ArmParams of a Robot (its numbers) or an ArmParams as it is."""
    return arm if isinstance(arm, ArmParams) else arm.params
