"""Task files: YAML in, validated dataclasses out. Unknown keys are errors.

A task file has two top-level keys: ``robot`` (optional) and ``task`` (with a ``kind``). Each
module of this package that defines ``KIND = (name, allowed keys, required keys, parser)``
registers a kind; :func:`registered_kinds` collects them.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass

from ..model.robot import Robot, require_robot
from .errors import TaskError, _short
from .fields import Section, load_yaml
from .robot_file import load_robot_file, parse_robot, robot_to_dict

#: The modules that define task kinds: each job folder's ``task`` module has
#: ``KIND = (name, allowed keys, required keys, parser)``. Imported by name so that this core
#: module depends on no job (a new job adds one line).
KIND_MODULES = (
    "inflarm_opt.pose.task",
    "inflarm_opt.trajectory.task",
    "inflarm_opt.estimation.task",
    "inflarm_opt.payload.task",
    "inflarm_opt.capability.task",
)


def _discover() -> dict:
    kinds = {}
    for name in KIND_MODULES:
        kind, allowed, required, parser = importlib.import_module(name).KIND
        kinds[kind] = (allowed, required, parser)
    return kinds


@functools.lru_cache(maxsize=1)
def registered_kinds() -> dict:
    """{kind: (allowed keys, required keys, parser)} of every module in :data:`KIND_MODULES`."""
    return _discover()


@dataclass(frozen=True)
class Task:
    """A parsed task file: the robot, the kind and its spec, and where it came from."""

    robot: Robot
    kind: str
    spec: object
    source: str


def load_task(path, robot_override: Robot | None = None, kinds=None) -> Task:
    """Read and validate a task file: the robot, the task's kind and its parsed spec.

    A task file is YAML with a ``task:`` mapping (its ``kind`` one of pose, trajectory,
    estimate) and an optional ``robot:`` block or robot-file path (omitted: the article's
    prototype). Unknown keys are errors. Values keep the units in their key names (m, N, kPa,
    rad; degrees where the key says ``_deg``, converted to rad in the spec).

    Parameters
    ----------
    path : str or Path
        The YAML task file.
    robot_override : Robot, optional
        Replaces the file's ``robot:`` block (the CLI's ``--robot``).
    kinds : iterable of str, optional
        The kinds the caller accepts; others are a TaskError on ``task.kind``.

    Returns
    -------
    Task
        ``robot`` (a :class:`Robot`), ``kind`` (str), ``spec`` (the kind's dataclass, e.g.
        ``target_m``, ``load_N`` and ``safety_factor`` of a pose) and ``source`` (the path).

    Raises
    ------
    TaskError
        With the file, the key path and the reason.

    Examples
    --------
    >>> import inflarm_opt as ia
    >>> task = ia.load_task("problems/paper_pose.yaml")
    >>> task.kind, task.spec.target_m, task.spec.load_N, task.robot.reach_m
    ('pose', (0.7, 0.4, 0.5), (0.0, 10.0, -15.0), 1.2)
    >>> try:
    ...     ia.load_task("problems/paper_pose.yaml", kinds=("trajectory",))
    ... except ia.TaskError as e:
    ...     print(e.key, "|", e.reason)
    task.kind | this command takes trajectory tasks, got 'pose'
    """
    if robot_override is not None:
        require_robot(robot_override, "robot_override")
    source = str(path)
    kinds_ = registered_kinds()
    if kinds is not None:  # a tuple of kind names ("trajectory" alone had been its letters)
        kinds = (kinds,) if isinstance(kinds, str) else kinds
        if not (isinstance(kinds, (tuple, list, set, frozenset)) and kinds
                and all(isinstance(k, str) and k in kinds_ for k in kinds)):
            raise TaskError(f"must be task kinds among {', '.join(sorted(kinds_))}, got"
                            f" {_short(kinds)}", key="kinds")
    top = Section(load_yaml(path), source, "", {"robot", "task"}, {"task"})
    robot = parse_robot(top.data["robot"], source) if "robot" in top.data else Robot()
    if robot_override is not None:
        robot = robot_override
    task = top.data["task"]
    if not isinstance(task, dict):
        raise top.error("task", "must be a mapping with a 'kind' key")
    if "kind" not in task:
        raise top.error("task", "missing required key 'kind'"
                                f" (one of: {', '.join(sorted(kinds_))})")
    kind = task["kind"]
    if not isinstance(kind, str) or kind not in kinds_:
        raise TaskError(f"unknown task kind {_short(kind)} (one of:"
                        f" {', '.join(sorted(kinds_))})", source, "task.kind")
    if kinds is not None and kind not in kinds:
        raise TaskError(f"this command takes {' or '.join(kinds)} tasks, got {kind!r}",
                        source, "task.kind")
    allowed, required, parser = kinds_[kind]
    spec = parser(Section(task, source, "task", allowed, required))
    misfit = spec.check_robot(robot) if hasattr(spec, "check_robot") else None
    if misfit is not None:  # a task that the (possibly overridden) robot cannot run
        raise TaskError(misfit[1], source, f"task.{misfit[0]}")
    return Task(robot=robot, kind=kind, spec=spec, source=source)


__all__ = ["registered_kinds", "Section", "Task", "load_robot_file", "load_task", "load_yaml",
           "parse_robot", "robot_to_dict"]


def robot_of(path) -> Robot:
    """The robot of a robot file (a ``robot:`` block) or of a task file (its robot)."""
    from .fields import load_yaml

    data = load_yaml(path)
    if isinstance(data, dict) and "task" in data:
        return load_task(path).robot
    return load_robot_file(path)
