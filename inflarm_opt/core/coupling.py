"""The minimum pressure of a robot whose stiffness depends on the pressure, written once.

With k = k(p) (a stiffness table) the answer's own requirement R(p) (the lowest pressure at
which its link moments, solved at k(p), stay within M_w) depends on the pressure p it is
solved at, so the minimum pressure is the lowest p that covers itself: the lowest p >= lo with
R(p) <= p. Iterating p <- R(p) finds it only while R is a contraction; a table whose k drops
steeply with p makes R fall as p rises, and the iteration swings between two pressures that are
neither of them consistent (k 260 -> 30 Nm/rad between 33 and 35 kPa: 31.57 <-> 37.59 kPa, the
consistent pressure is 34.84).

:func:`lowest_consistent_pressure` brackets the crossing of h(p) = R(p) - p instead: h is
evaluated at lo, at the table's pressures above it and between them at most
:data:`SCAN_STEP_KPA` apart, in increasing order (each solve starts from the answer of the
pressure below, so the branch is followed), up to the first where h <= 0; the crossing between
that pressure and the one before is found by the Illinois method (regula falsi that halves the
stale end's weight) and the feasible end (h <= 0) is returned, so the answer is covered by its
own pressure. Above the table's last row k is constant, so R is too there and the crossing is R
itself. The scan between rows is there because R need not be monotone in k: a table whose k
drops from 35 to 15 Nm/rad between 30 and 39 kPa has R(30) > 30 and R(39) > 39, yet every p
from 31.84 to about 36.5 kPa covers itself (R is 30.15 kPa at k = 25, 36.48 at k = 20). A window
of consistent pressures narrower than the scan's step, between two points that both fall
short, can still be missed.
"""

from __future__ import annotations

import math

from .verify import ATOL_BOUND

#: The crossing is located to this, kPa.
PRESSURE_TOL_KPA = 1e-10
#: Between two table rows h is evaluated at most this far apart, kPa.
SCAN_STEP_KPA = 2.0
#: At most this many evaluations of R inside one bracket.
MAX_BRACKET_STEPS = 60


def lowest_consistent_pressure(required, lo: float, breakpoints, start,
                               tol: float = PRESSURE_TOL_KPA, lost_below: bool = False):
    """The lowest p >= lo with R(p) <= p (see the module docstring).

    Parameters
    ----------
    required : callable (p, start) -> (R(p) or None, state): the answer solved at k(p) from
        ``start`` (the state of the nearest pressure evaluated so far), its own minimum
        pressure (None: the answer was lost, e.g. Newton left the branch) and its state.
    lo : the pressure range's lower end, kPa (the answer is never below it).
    breakpoints : the table's pressures, kPa (any order; those at or below lo are skipped).
    start : the state to start the first solve (at lo) from.
    lost_below : the answer may not exist at the lowest pressures (``start`` was found higher
        up: a table whose k rises with p leaves the arm unstable at low pressure). An answer
        lost before the first one found counts as not covered, and each solve starts from
        ``start`` until one is found; where the first found covers itself, the branch is
        followed down from it towards ``lo`` (:func:`_lowest_found`).

    Returns
    -------
    (p, state): p the lowest consistent pressure (None when an answer was lost), state the
    answer at k(p) (the lost one's state when p is None).
    """
    rows = [lo] + sorted(float(b) for b in set(breakpoints) if b > lo)
    grid = [lo]
    for a, b in zip(rows, rows[1:]):  # the rows, and points between them
        n = max(1, math.ceil((b - a) / SCAN_STEP_KPA - 1e-9))
        grid += [a + (b - a) * i / n for i in range(1, n)] + [b]
    prev = None  # (p, h, state) of the last grid pressure with h > 0
    lost = None  # the last grid pressure where the answer was lost, before one was found
    state = start
    for p in grid:
        need, got = required(p, state)
        if need is None or not math.isfinite(need):
            if lost_below and prev is None:
                lost = p
                continue
            return None, got
        state = got
        h = max(lo, need) - p
        if h <= 0.0:
            if prev is None:  # covered where the answer is first found (at lo: covered there)
                return (p, state) if lost is None else \
                    _lowest_found(required, lo, (p, state), tol)
            return _bracket(required, lo, prev, (p, h, state), tol)
        prev = (p, h, state)
    if prev is None:  # (lost_below: no answer at any pressure)
        return None, state
    # above the last row k is constant: R(p) = R(last row) there, the crossing is R itself
    p_last, h_last, state = prev
    p = p_last + h_last
    need, state = required(p, state)
    if need is None or not math.isfinite(need):
        return None, state
    return max(p, max(lo, need)), state


#: Below the first answer found (``lost_below``), the branch is followed down in steps of this,
#: kPa, each solve from the one above, before the last step is bisected.
DOWN_STEP_KPA = 0.5


def _lowest_found(required, lo, found, tol):
    """The lowest pressure >= ``lo`` with an answer that covers itself, from ``found`` =
    (p, state) (the first answer found, which covers itself; the grid below it lost the
    answer from the search's far state): the branch followed down in steps of
    :data:`DOWN_STEP_KPA`, each solve from the one above (the far state can fail where the
    branch still exists), to the first step that loses it or does not cover itself, then
    bisected between the two; that pressure and its state."""
    def ok(p, near):
        need, state = required(p, near)
        good = need is not None and math.isfinite(need) and max(lo, need) - p <= 0.0
        return good, state

    b, sb = found
    floor = lo  # (the pressures below the first found were lost from the far state only)
    while b - floor > tol:
        a = max(floor, b - DOWN_STEP_KPA)
        good, state = ok(a, sb)
        if not good:
            break
        b, sb = a, state
    else:
        return b, sb
    for _ in range(MAX_BRACKET_STEPS):  # (a, b]: a fails, b holds
        if b - a <= tol:
            break
        p = 0.5 * (a + b)
        good, state = ok(p, sb)
        if good:
            b, sb = p, state
        else:
            a = p
    return b, sb


def _bracket(required, lo, a, b, tol):
    """Illinois iterations on h over [a, b] (each (p, h, state), h(a) > 0 >= h(b)); the
    feasible end when the bracket is narrower than ``tol``."""
    (pa, ha, sa), (pb, hb, sb) = a, b
    side = 0
    for _ in range(MAX_BRACKET_STEPS):
        if pb - pa <= tol or hb == 0.0:
            break
        p = pb - hb * (pb - pa) / (hb - ha)
        if not (pa < p < pb) or not math.isfinite(p):
            p = 0.5 * (pa + pb)
        near = sa if p - pa <= pb - p else sb
        need, state = required(p, near)
        if need is None or not math.isfinite(need):
            return None, state
        h = max(lo, need) - p
        if h <= 0.0:
            pb, hb, sb = p, h, state
            if side == -1:
                ha *= 0.5
            side = -1
        else:
            pa, ha, sa = p, h, state
            if side == 1:
                hb *= 0.5
            side = 1
    return pb, sb


def operating_note(robot, p_min: float) -> str:
    """The message's note when the robot's ``operating_pressure_kPa`` is below the minimum
    pressure ``p_min`` (the angles are then for p_min, where the links hold), else ""."""
    op = robot.operating_pressure_kPa
    if op is None or op >= p_min:
        return ""
    return (f" (the robot's operating_pressure_kPa {op:g} is below the minimum pressure: a link"
            f" would wrinkle there, so the angles are for {p_min:.6g} kPa)")


def below_operating_note(robot, p_min: float) -> str:
    """The message's note when a constant-k robot's ``operating_pressure_kPa`` is below the
    minimum pressure ``p_min`` of its answer (the angles hold at any pressure; the links wrinkle
    below p_min), else "" (a k(p) robot's answer is for p_min then: :func:`operating_note`)."""
    op = robot.operating_pressure_kPa
    if op is None or robot.stiffness_varies or op >= p_min - ATOL_BOUND:
        return ""
    return (f" (the robot's operating_pressure_kPa {op:g} is below this minimum pressure,"
            f" {p_min:.4g} kPa: a link would wrinkle there)")


__all__ = ["MAX_BRACKET_STEPS", "below_operating_note", "PRESSURE_TOL_KPA", "SCAN_STEP_KPA", "lowest_consistent_pressure",
           "operating_note"]
