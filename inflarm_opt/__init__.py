"""inflarm-opt: optimization-based inverse statics for a two-link inflatable robot arm.

The public face: ``import inflarm_opt as ia``, then

* the robot: :class:`Robot`, :class:`Link`, :func:`load_robot`, :func:`prototype`;
* task files: :func:`load_task`;
* the jobs: :func:`solve_pose`, :func:`solve_payload`, :func:`solve_trajectory`, :func:`estimate`,
  :func:`estimate_log`, :func:`estimate_log_chunks`, :func:`estimate_shared_load`,
  :func:`simulate`, :func:`characterize`, :func:`compare`;
* the vocabulary: :class:`Status`, :class:`Result`, :class:`TaskError`,
  :class:`InfeasibleTask`, :class:`SolverFailure`.

The model (``inflarm_opt.model``) and the shared core (``inflarm_opt.core``) are horizontal;
each job lives in its own folder (``pose``, ``payload``, ``trajectory``, ``estimation``, ``forward``,
``characterization``, ``baseline``, ``compare``). See docs/model.md for the physics.
"""

__version__ = "0.2.0"


def _quiet_start() -> None:
    """The ``inflarm`` command starting (its console script, ``python -m inflarm_opt``): a
    SIGINT or SIGTERM while it imports ends it with one line and exit 130 / 143, as one during
    the run does (Python would print a KeyboardInterrupt traceback). The command's own
    handlers replace this one once it runs; a library import is left alone."""
    import os
    import signal
    import sys

    argv = list(getattr(sys, "orig_argv", sys.argv))
    command = os.path.basename(sys.argv[0]) == "inflarm" or any(
        a == "-m" and b == "inflarm_opt" for a, b in zip(argv, argv[1:]))
    if not command:
        return

    def stop(signum, frame):
        os.write(2, f"inflarm: interrupted ({signal.Signals(signum).name}): nothing"
                    " written\n".encode())
        os._exit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, stop)


_quiet_start()

from .characterization.fit import characterize
from .compare.solve import compare
from .core.errors import InfeasibleTask, SolverFailure, TaskError
from .core.results import Result
from .core.robot_file import load_robot_file as load_robot
from .core.status import Status
from .core.tasks import load_task
from .estimation.shared import estimate_shared_load
from .estimation.solve import estimate, estimate_log, estimate_log_chunks
from .forward.solve import simulate
from .model.robot import BeamLinkModel, Link, Robot, Structure, prototype
from .payload.solve import solve_payload
from .pose.solve import solve_pose
from .trajectory.solve import solve_trajectory

__all__ = ["BeamLinkModel", "InfeasibleTask", "Link", "Result", "Robot", "SolverFailure", "Status", "Structure",
           "TaskError", "characterize", "compare", "estimate", "estimate_log",
           "estimate_log_chunks", "estimate_shared_load", "load_robot", "load_task", "prototype", "simulate",
           "solve_payload", "solve_pose", "solve_trajectory", "__version__"]
