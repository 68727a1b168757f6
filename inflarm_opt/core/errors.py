"""Typed errors: bad input is a ValueError, a failed computation a RuntimeError."""

from __future__ import annotations


class InflarmError(Exception):
    """Base class of every error this package raises on purpose."""


class TaskError(InflarmError, ValueError):
    """A task file or argument is wrong.

    Parameters
    ----------
    message : str
        What is wrong.
    source : str, optional
        The file (or other origin) the value came from.
    key : str, optional
        The key path inside it, e.g. ``task.load_N[2]``.
    """

    def __init__(self, message: str, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.reason = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = ": ".join(x for x in (self.source, self.key) if x)
        return f"{where}: {self.reason}" if where else self.reason


class SolverFailure(InflarmError, RuntimeError):
    """The solver could not produce a verified answer."""

    def __init__(self, message: str, status: str = "not_converged", result=None):
        self.status = status
        self.result = result
        super().__init__(message)


class InfeasibleTask(SolverFailure):
    """The task has no solution within the robot's limits (reach, pressure, joint limits)."""
