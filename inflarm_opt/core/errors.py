"""Typed errors: bad input is a ValueError, a failed computation a RuntimeError."""

from __future__ import annotations

#: Numbers beyond this magnitude are refused, in task files and by the API's vector inputs:
#: no quantity of this arm is near it, and the maths would overflow (r^3, the DH products,
#: the load's torques) before it could say why.
MAX_MAGNITUDE = 1e12


class InflarmError(Exception):
    """Base class of every error this package raises on purpose."""


class TaskError(InflarmError, ValueError):
    """A task file or argument is wrong (a ``ValueError``).

    Raised on bad input by every job, with the file and key that name the culprit;
    ``str(error)`` is ``"source: key: message"`` (the parts that are known).

    Parameters
    ----------
    message : str
        What is wrong.
    source : str, optional
        The file (or other origin) the value came from.
    key : str, optional
        The key path inside it, e.g. ``task.load_N[2]``, or the argument's name.

    Attributes
    ----------
    source, key : str or None
        As given.
    reason : str
        The message alone, without source and key.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> try:
    ...     ia.solve_pose(ia.prototype(), [0.7, 0.4], [0, 10, -15])
    ... except ia.TaskError as e:
    ...     print(e.key, "|", e.reason, "|", isinstance(e, ValueError))
    target_m | must be three finite numbers | True
    """

    def __init__(self, message: str, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.reason = message
        super().__init__(self._format())

    #: Longest source, key and reason in a message: a crafted value cannot make a huge line.
    MAX_PART = 300

    def _format(self) -> str:
        parts = [_cap(x, self.MAX_PART) for x in (self.source, self.key) if x]
        where = ": ".join(parts)
        reason = _cap(self.reason, self.MAX_PART)
        return f"{where}: {reason}" if where else reason


class SolverFailure(InflarmError, RuntimeError):
    """The solver could not produce a verified answer (a ``RuntimeError``).

    Raised by ``result.raise_for_status()`` for a result that is not solved;
    :class:`InfeasibleTask` is the subclass for a task that is impossible within the robot's
    limits, so ``except SolverFailure`` catches both.

    Parameters
    ----------
    message : str
        The result's message: what failed, with its numbers.
    status : str, default "not_converged"
        The result's status value.
    result : Result, optional
        The result that failed, for its numbers.

    Attributes
    ----------
    status : str
        As given.
    result : Result or None
        As given.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> try:
    ...     ia.Result("not_converged", "IPOPT gave up").raise_for_status()
    ... except ia.SolverFailure as e:
    ...     print(e.status, "|", e, "|", isinstance(e, ia.InfeasibleTask))
    not_converged | IPOPT gave up | False
    """

    def __init__(self, message: str, status: str = "not_converged", result=None):
        self.status = status
        self.result = result
        super().__init__(message)


class InfeasibleTask(SolverFailure):
    """The task has no solution within the robot's limits (reach, pressure, joint limits).

    A :class:`SolverFailure` whose status is one of the infeasible ones: "unreachable",
    "pressure_exceeded", "joint_limits", "unstable_equilibrium", "unstable", "unobservable"
    or "outside_validity".

    Parameters
    ----------
    message : str
        The result's message: which limit is to blame, with its numbers.
    status : str, default "not_converged"
        The result's status value (the default is inherited from :class:`SolverFailure`;
        ``raise_for_status`` always passes the real one).
    result : Result, optional
        The result that failed, for its numbers.

    Attributes
    ----------
    status : str
        As given.
    result : Result or None
        As given.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> r = ia.solve_pose(ia.prototype(), [1.3, 0, 0], [0, 10, -15])   # 1.3 m: too far
    >>> try:
    ...     r.raise_for_status()
    ... except ia.InfeasibleTask as e:
    ...     print(e.status, "|", e.result is r, "|", e)
    unreachable | True | target is 1.3000 m from the shoulder; the arm reaches 0.0000 to 1.2000 m
    """


def as_floats(value, key: str, shape=None, *, finite: bool = True):
    """``value`` as a float numpy array, or a TaskError naming ``key``.

    ``shape``: the required shape (a tuple; None accepts any). ``finite``: refuse NaN and inf.
    """
    import numpy as np

    kind = _no_number(value)  # as a task file refuses them (True had been read as 1.0,
    if kind:  # "0.7" as 0.7)
        raise TaskError(f"must be numbers, got {_short(value)} ({kind} is no number)", key=key)
    try:  # a copy: a result keeps its own numbers (the caller's array, edited, had changed a
        a = np.array(value, dtype=float)  # frozen result's target)
    except (TypeError, ValueError, OverflowError):  # (10**400: no float)
        raise TaskError(f"must be numbers, got {_short(value)}", key=key) from None
    if shape is not None and a.shape != tuple(shape):
        raise TaskError(f"must have shape {tuple(shape)}, got {a.shape}", key=key)
    if finite and not np.all(np.isfinite(a)):
        raise TaskError("must be finite numbers", key=key)
    return a


def is_real(v) -> bool:
    """Whether ``v`` is one real number a float holds, numpy's too (np.float32, np.int64), not
    a bool."""
    import numpy as np

    if not isinstance(v, (int, float, np.integer, np.floating)) or \
            isinstance(v, (bool, np.bool_)):
        return False
    if isinstance(v, int) and v.bit_length() > 1023:  # no float holds it (10**400): the
        return False  # checks' isfinite had raised OverflowError
    return True


def _no_number(value) -> str | None:
    """"true/false" or "text" when ``value`` is or holds a bool or a string (lists and tuples
    searched in one pass; an array by its dtype), else None."""
    import numpy as np

    bools, texts = (bool, np.bool_), (str, bytes, np.str_, np.bytes_)
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, bools):
            return "true/false"
        if isinstance(v, texts):
            return "text"
        if isinstance(v, np.ndarray):
            if v.dtype == bool:
                return "true/false"
            if v.dtype.kind in "SU":
                return "text"
            if v.dtype == object:
                stack.extend(v.ravel().tolist())
        elif isinstance(v, (list, tuple)):
            stack.extend(v)
    return None


def as_vector3(value, key: str):
    """``value`` as three finite floats (3,) of magnitude at most :data:`MAX_MAGNITUDE`, or a
    TaskError naming ``key``."""
    import numpy as np

    a = as_floats(value, key, finite=False)
    if a.shape != (3,) or not np.isfinite(a).all():  # ((1, 3): refused, as a file does)
        raise TaskError("must be three finite numbers", key=key)
    check_magnitude(a, key)
    return a


def shown(v) -> str:
    """A number for a message: as :g writes it, unless that rounds it (100.0001 is not "100",
    10000001 not "1e+07": a value just over a bound must not read as the bound)."""
    v = float(v)
    text = f"{v:g}"
    return text if float(text) == v else repr(v)


def check_magnitude(a, key: str, what: str = "") -> None:
    """A TaskError naming ``key`` when a number of the array ``a`` is above
    :data:`MAX_MAGNITUDE` in magnitude (``what``: a prefix such as "reading 3: ")."""
    import numpy as np

    big = np.flatnonzero(np.abs(np.ravel(a)) > MAX_MAGNITUDE)
    if big.size:
        raise TaskError(f"{what}must be at most {MAX_MAGNITUDE:g} in magnitude, got"
                        f" {float(np.ravel(a)[big[0]])!r}", key=key)


def as_float(value, key: str, *, minimum=None, above=None) -> float:
    """``value`` as one finite float (>= ``minimum``, > ``above``), or a TaskError."""
    import math

    if not is_real(value):  # a bool (numpy's too), text ("1.2"), a container: no number
        import numpy as np  # (a 0-d array of a number is one)

        if not (isinstance(value, np.ndarray) and value.shape == () and is_real(value[()])):
            raise TaskError(f"must be a number, got {_short(value)}", key=key)
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):  # (10**400: no float)
        raise TaskError(f"must be a number, got {_short(value)}", key=key) from None
    if not math.isfinite(v):
        raise TaskError(f"must be a finite number, got {v!r}", key=key)
    if abs(v) > MAX_MAGNITUDE:  # as a task file refuses it
        raise TaskError(f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {v!r}", key=key)
    if minimum is not None and not v >= minimum:
        raise TaskError(f"must be a number >= {minimum:g}, got {v!r}", key=key)
    if above is not None and not v > above:
        raise TaskError(f"must be a number > {above:g}, got {v!r}", key=key)
    return v


def as_flag(value, key: str) -> bool:
    """``value`` as a bool (numpy's too), or a TaskError naming ``key`` ("no" had run as true)."""
    import numpy as np

    if not isinstance(value, (bool, np.bool_)):
        raise TaskError(f"must be True or False, got {_short(value)}", key=key)
    return bool(value)


def as_count(value, key: str, minimum: int, maximum: int) -> int:
    """``value`` as a whole number in [minimum, maximum] (numpy's integers too; not a bool, not
    a float), or a TaskError naming ``key`` (10**12 starts had been a MemoryError; a count
    CasADi cannot take had printed IPOPT's whole option list)."""
    import numpy as np

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or \
            not minimum <= value <= maximum:
        raise TaskError(f"must be a whole number from {minimum:,} to {maximum:,}, got"
                        f" {_short(value)}", key=key)
    return int(value)


def _short(value, limit: int = 80) -> str:
    """``repr(value)``, at most ``limit`` characters (an ellipsis marks a cut)."""
    if isinstance(value, (list, tuple, dict)) and len(value) > limit:
        return f"<{type(value).__name__} of {len(value)} items>"
    try:
        text = repr(value)
    except ValueError:  # an int past Python's 4,300 printable digits
        digits = int(value.bit_length() * 0.30103) + 1 if isinstance(value, int) else None
        return f"<a whole number of about {digits:,} digits>" if digits else \
            f"<{type(value).__name__}>"
    return _cap(text, limit)


def path_text(path, limit: int = 80) -> str:
    """A path for a message: as it is when printable and at most ``limit`` characters; else
    its repr (non-printable characters escaped: a newline in a file name had split the
    one-line error), cut at the front so the file's own name stays ("..." marks the cut)."""
    text = str(path)
    if text.isprintable() and len(text) <= limit:
        return text
    shown = text if text.isprintable() else repr(text)
    return shown if len(shown) <= limit else "..." + shown[len(shown) - (limit - 3):]


def _cap(text, limit: int) -> str:
    text = str(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."
