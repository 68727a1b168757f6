"""Capability maps: the pose or the payload job at every point of a grid, in chunks, on local
processes or a Dask cluster.

Each point is answered as a single task would be: the pose job's search over the stable
equilibria (:func:`~inflarm_opt.pose.solve.solve_poses`), then, for a payload map, the payload
NLP from every branch (:func:`~inflarm_opt.payload.solve.payload_from_pose`), each answer
verified. With ``continuation`` (the default) neighbouring points warm-start each other: the
chunk's points go in runs of up to :data:`SEGMENT` grid neighbours, walked in lockstep, each
point's search continued from the previous point's equilibria
(:func:`~inflarm_opt.pose.search.continue_many`) and the full global search where that breaks;
a payload map's points also continue each branch's payload from the previous point's answer
by Newton on its active limit (:func:`~inflarm_opt.payload.solve.newton_on_active`), the
payload NLP where that root is not the NLP's maximum.
The chunks (:func:`chunk_size`) go to ``workers`` local processes (:mod:`concurrent.futures`,
forked where the system can) or to a Dask scheduler, with a progress bar on stderr.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import multiprocessing
import os
import signal
import threading
import time

import numpy as np

from ..core.errors import TaskError
from ..model.link import recommended_pressure_kPa
from ..model.robot import Robot, require_robot
from .result import MapResult
from .task import MapTask

#: Points per chunk (one task of a worker): a pressure map's grows with the map (a
#: sixteenth of it, so small maps still spread over the workers) up to this; a payload map's
#: is :data:`PAYLOAD_CHUNK`. Chunks depend on the map only, never on the workers, so every
#: run of a map gives the same answers.
CHUNK = 512
PAYLOAD_CHUNK = 64
#: The longest run of neighbouring points continued from one global search.
SEGMENT = 16
#: How long to try to reach a Dask scheduler before the address is an error.
SCHEDULER_TIMEOUT = "10s"
#: Maps with more points than this show a progress bar (on stderr, if it is a terminal).
PROGRESS_MIN_POINTS = 200


def _pose_record(r) -> tuple:
    """(status, min or operating pressure kPa, recommended kPa, payload N, active limit,
    branch, motor angles (3,)) of one point's pose result."""
    rec = r.recommended_pressure_kPa
    return (str(r.status), r.min_pressure_kPa, math.nan if rec is None else rec, math.nan,
            "", r.branch if r.ok else "", np.asarray(r.motor_angles_rad, float))


def _payload_record(robot: Robot, r) -> tuple:
    """The record of one payload point's result (as :func:`_pose_record`'s)."""
    rec = recommended_pressure_kPa(r.pressure_kPa, robot.tested_pressures_kPa)
    return (str(r.status), r.pressure_kPa, math.nan if rec is None else rec, r.payload_N,
            r.active_limit if r.ok else "", r.branch if r.ok else "",
            np.asarray(r.motor_angles_rad, float))


def _chunk(robot: Robot, spec: MapTask, targets) -> list:
    """The records of one chunk of points (run in a worker): the pose at every point
    (:func:`_poses`: the minimum pressure under the load, or the pose under the preload that
    the payload NLP starts from), then a payload map's NLPs point by point
    (:func:`~inflarm_opt.payload.solve.payload_from_pose`, as the payload job), then the
    payload job's 1 % check, the pose searches of all the chunk's points batched
    (:func:`~inflarm_opt.pose.solve.searched_holds`), and where 1 % more holds that job's
    check and climbs: a branch that is no stable equilibrium under the preload alone may hold
    more, and only that check finds it."""
    with np.errstate(all="ignore"):
        if spec.quantity == "min_pressure":
            return [_pose_record(r) for r in _poses(robot, spec, targets, spec.load_N)]
        from ..payload.solve import (
            bends_far,
            beyond_loads,
            operated_at,
            payload_from_pose,
            payload_inputs,
        )
        from ..pose.solve import searched_holds

        _, f0, d, p, sf = payload_inputs(robot, targets[0], spec.payload_direction, spec.load_N,
                                         spec.pressure_kPa, spec.safety_factor)
        robot = robot.at_pressure(p)  # a stiffness table: k of the operating pressure
        at_p = operated_at(robot, p)
        runs = _segments(targets, SEGMENT) if spec.continuation else \
            [[i] for i in range(len(targets))]
        first = {r[0] for r in runs}  # a run's first point starts afresh
        previous, bases, prevs, got = None, [], [], []
        for i, base in enumerate(_poses(at_p, spec, targets, f0)):
            t0 = time.perf_counter()
            answers, prev = {}, None if i in first else previous
            got.append(payload_from_pose(robot, base, d, p, sf, t0, check_maximal=False,
                                         previous=prev, answers=answers))
            bases.append(base)
            prevs.append(prev)
            previous = answers
        # the payload job's checks beyond the answer (1 % more, and the larger factors on an
        # arm that bends far or has motor limits), the searches of the chunk's points batched
        # (a point where no limit binds has had them): where one holds, the payload job's own
        # checks and climbs run, so the point gets that job's number
        check = [i for i, r in enumerate(got) if r.ok and r.active_limit != "reach"]
        if check:
            # (motor limits: a branch outside them at one load may be within them at a
            # larger one, an island the 1 % check cannot see: 20.03 N had been mapped where
            # the job holds 35.38 N on the other elbow)
            ladder = bends_far(robot, p, sf) or robot.motor_limits_rad is not None
            loads = [beyond_loads(f0, d, got[i].payload_N, ladder)[1] for i in check]
            n = len(loads[0])
            held = searched_holds(at_p, [targets[i] for i in check for _ in range(n)],
                                  np.concatenate(loads), sf).reshape(len(check), n).any(axis=1)
            for i in (i for i, h in zip(check, held) if h):
                got[i] = payload_from_pose(robot, bases[i], d, p, sf, time.perf_counter(),
                                           previous=prevs[i])
        return [_payload_record(robot, r) for r in got]


def _segments(targets, limit: int) -> list[list[int]]:
    """The chunk's points (consecutive in the grid's C order) cut into runs of at most
    ``limit`` where each point is a grid neighbour of the one before (one step along one
    axis): cuts at the grid's line wraps."""
    T = np.asarray(targets, float)
    if len(T) < 2:
        return [list(range(len(T)))]
    d = np.abs(np.diff(T, axis=0))
    step = np.max(d, axis=0)  # the chunk's grid spacing per axis (0 where it does not vary)
    near = (np.sum(d > 1e-12, axis=1) == 1) & np.all(d <= step * (1 + 1e-9) + 1e-15, axis=1)
    out, run = [], [0]
    for i in range(1, len(T)):
        if near[i - 1] and len(run) < limit:
            run.append(i)
        else:
            out.append(run)
            run = [i]
    out.append(run)
    return out


def _poses(robot: Robot, spec: MapTask, targets, load) -> list:
    """The pose job's answer at every point of a chunk under ``load``: with
    ``spec.continuation``, the points cut into runs of neighbours (:func:`_segments`, at most
    :data:`SEGMENT` long) walked in lockstep, each point's search continued from the one
    before it in its run (:func:`~inflarm_opt.pose.search.continue_many`, the full global
    search where that breaks and at every run's first point); without, every point's own
    global search. Each step is one batched :func:`~inflarm_opt.pose.solve.solve_poses`."""
    from ..pose.solve import solve_poses

    if not spec.continuation:
        return solve_poses(robot, targets, load, spec.safety_factor)
    runs = _segments(targets, SEGMENT)
    out = [None] * len(targets)
    last = [None] * len(runs)  # each run's previous point's search answer
    for j in range(max(len(r) for r in runs)):
        live = [k for k, r in enumerate(runs) if j < len(r)]
        idx = [runs[k][j] for k in live]
        got = []
        res = solve_poses(robot, [targets[i] for i in idx], load, spec.safety_factor,
                          previous=[last[k] for k in live], searched_out=got)
        for k, i, r, g in zip(live, idx, res, got):
            out[i] = r
            last[k] = g if g is not None and g[0] else None
    return out


def chunk_size(spec: MapTask) -> int:
    """Points per chunk of ``spec`` (see :data:`CHUNK`)."""
    n = int(np.prod(spec.shape))
    most = PAYLOAD_CHUNK if spec.quantity == "max_payload" else CHUNK
    return int(min(most, max(4, math.ceil(n / 16))))


def default_workers() -> int:
    """All cores (``os.cpu_count``)."""
    return max(1, os.cpu_count() or 1)


#: Local worker processes per core at most: more only share the cores, each with its own
#: memory (``--workers 100000`` forked a process per chunk until the machine ran out of
#: memory: 4,679 processes, 23 GB). A cluster is ``scheduler``'s.
MAX_WORKERS_PER_CORE = 8


def max_workers() -> int:
    """The most local processes a map may ask for: :data:`MAX_WORKERS_PER_CORE` per core."""
    return MAX_WORKERS_PER_CORE * default_workers()


def check_workers(workers, scheduler=None, key: str = "workers") -> None:
    """TaskError (naming ``key``) unless ``workers`` is a whole number from 1 to
    :func:`max_workers` (any number >= 1 with a ``scheduler``: it is ignored there)."""
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise TaskError(f"must be a whole number >= 1, got {workers!r}", key=key)
    if scheduler is None and workers > max_workers():
        raise TaskError(f"at most {max_workers()} local processes on this machine"
                        f" ({MAX_WORKERS_PER_CORE} per core), got {workers}; a cluster is"
                        " --scheduler's", key=key)


def solve_map(robot: Robot, spec: MapTask, *, workers: int = 1, progress: bool = False,
              scheduler=None) -> MapResult:
    """The map of ``spec.quantity`` over ``spec``'s grid.

    Parameters
    ----------
    robot : Robot
    spec : MapTask
        The grid (start, stop, count per axis, m), the quantity ("min_pressure": the pose
        job's minimum pressure under ``load_N``; "max_payload": the payload job's maximum
        along ``payload_direction`` on top of ``load_N`` at ``pressure_kPa``) and the safety
        factor.
    workers : int, default 1
        Local processes (1: in this process).
    progress : bool
        A tqdm bar on stderr for maps of more than :data:`PROGRESS_MIN_POINTS` points.
    scheduler : str or distributed.Client, optional
        A Dask distributed scheduler's address (``tcp://host:8786``) or a Client: the chunks
        run on its workers instead (``pip install 'inflarm-opt[distributed]'``); Dask
        recomputes the chunks of a worker it loses. ``workers`` is then ignored.

    Returns
    -------
    MapResult
        Per-point arrays on the grid (shape ``spec.shape``) and a summary.
    """
    require_robot(robot)
    check_workers(workers, scheduler)
    points = spec.points()
    size = chunk_size(spec)
    chunks = [points[i:i + size] for i in range(0, len(points), size)]
    bar = None
    if progress and len(points) > PROGRESS_MIN_POINTS:
        from tqdm import tqdm

        bar = tqdm(total=len(points), unit="point", desc="map", leave=False, disable=None)
    t0 = time.perf_counter()
    out = [None] * len(chunks)
    try:
        if scheduler is not None:
            workers = _on_dask(scheduler, robot, spec, chunks, out, bar)
        elif workers == 1:
            for i, c in enumerate(chunks):
                out[i] = _chunk(robot, spec, c)
                if bar is not None:
                    bar.update(len(c))
        else:
            # fork where there is one (no re-import of the caller's script, as spawn would);
            # the workers only read the robot and the task
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            workers = min(int(workers), len(chunks))  # no process without a chunk to run
            pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                          initializer=_worker_signals)
            try:
                with _forking():  # (3.11's pool forks a worker per submit, up to its size)
                    futures = {pool.submit(_chunk, robot, spec, c): i
                               for i, c in enumerate(chunks)}
                for f in cf.as_completed(futures):
                    i = futures[f]
                    out[i] = f.result()
                    if bar is not None:
                        bar.update(len(chunks[i]))
            except BaseException:  # a signal or a failed chunk: stop the workers now (the
                # pool's own exit would wait for every queued chunk: 17 s after a SIGTERM)
                _stop(pool)
                raise
            pool.shutdown()
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    records = [r for c in out for r in c]
    payload = None
    if spec.quantity == "max_payload":
        from ..payload.solve import payload_inputs

        _, _, d, p, _ = payload_inputs(robot, points[0], spec.payload_direction, spec.load_N,
                                       spec.pressure_kPa, spec.safety_factor)
        payload = (d, p)
    return MapResult.from_records(spec, records, wall, int(workers), payload)


def _worker_signals() -> None:
    """A map worker dies of SIGINT and SIGTERM (forked, it had the run's handlers, which turn a
    signal into an exception the pool sends back: the worker then waited for work forever);
    the run itself reports the signal."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the group: the run stops it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):  # forked with them blocked (_forking): now they act
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)


#: The signals a map's run stops on.
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _forking():
    """SIGINT and SIGTERM held back while the pool forks its workers: a forked worker ran the
    run's handler until its initializer replaced it, and a Ctrl-C in that window printed
    tracebacks from the fork hooks. The run gets a signal sent meanwhile when this ends."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _stop(pool) -> None:
    """Cancel a process pool's queued chunks and end its workers (they only compute)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()


def swept_robot(robot: Robot, key: str, value: float) -> Robot:
    """``robot`` with the sweep's parameter (a robot-block shorthand key) set on both links."""
    import dataclasses

    from .task import SWEEP_KEYS

    field = SWEEP_KEYS[key]
    if field in ("hinge_offset_m", "stiffness_Nm_per_rad") and robot.beam_links:
        raise TaskError("does not apply to a beam link model (eq. 1 gives its hinges); sweep"
                        " link_length_m, radius_m or wall_thickness_m", key=f"task.sweep.{key}")
    if field == "stiffness_Nm_per_rad" and any(lk.stiffness_table is not None
                                               for lk in robot.links):
        raise TaskError("does not apply to a robot with a stiffness table (the table gives k at"
                        " every pressure); sweep its table, or give the links"
                        " spring_stiffness_Nm_per_rad instead", key=f"task.sweep.{key}")
    spread = robot.stiffness_uncertainty
    if field == "stiffness_Nm_per_rad":  # a map has no use for the spread, and it was given
        spread = None  # for the file's k (a range holds it; k - 3 sigma may not be above 0)
    try:
        links = tuple(dataclasses.replace(lk, **{field: value}) for lk in robot.links)
        return dataclasses.replace(robot, links=links, stiffness_uncertainty=spread)
    except TaskError as e:
        raise TaskError(f"{value:g} does not make a robot: {e.reason}",
                        key=f"task.sweep.{key}") from None


def solve_sweep(robot: Robot, spec: MapTask, *, workers: int = 1, progress: bool = False,
                scheduler=None) -> list:
    """The map of ``spec`` for every value of its sweep: [(value, MapResult)]."""
    key, values = spec.sweep
    return [(v, solve_map(swept_robot(robot, key, v), spec, workers=workers,
                          progress=progress, scheduler=scheduler)) for v in values]


def sweep_summary(spec: MapTask, runs) -> dict:
    """Per value the map's summary, and the first value (in sweep order) at which every point
    the arm reaches is solved (min_pressure: the load held everywhere within the pressure
    range) with every such value, or (max_payload) of the values that solve the most points,
    the one whose weakest point holds the most (``best_value_solved_points``: how many it solves): a design that
    reaches fewer points does not win by leaving the hard ones out."""
    key, _ = spec.sweep
    rows = [{"value": v, **r.summary()} for v, r in runs]
    out = {"parameter": key, "values": rows}
    if spec.quantity == "min_pressure":
        held = [row["value"] for row in rows
                if row["counts"].get("solved", 0) and
                row["counts"].get("solved", 0) + row["counts"].get("unreachable", 0)
                == row["points"]]
        out["first_value_holding_everywhere"] = held[0] if held else None
        out["values_holding_everywhere"] = held  # (in sweep order: need not be a tail of it)
    else:
        weakest = [(row["counts"].get("solved", 0), row["weakest_point"]["payload_N"],
                    row["value"]) for row in rows if "weakest_point" in row]
        best = max(weakest, key=lambda w: w[:2]) if weakest else None
        out["best_value_for_the_weakest_point"] = None if best is None else best[2]
        out["best_value_solved_points"] = 0 if best is None else best[0]
    return out


#: How long (s) the whole connection to a scheduler may take, its handshake included (a
#: server that accepts but is not Dask's never answers it).
CONNECT_DEADLINE_S = 30.0


def _connect(Client, scheduler):
    """``Client(scheduler)`` within :data:`CONNECT_DEADLINE_S` (in a thread: Dask's own timeout
    covers the connection, not the handshake); TaskError past it."""
    box = {}

    def connect():
        try:
            box["client"] = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except BaseException as e:  # noqa: BLE001 (handed to the caller)
            box["error"] = e

    thread = threading.Thread(target=connect, daemon=True, name="inflarm-dask-connect")
    thread.start()
    thread.join(CONNECT_DEADLINE_S)
    if thread.is_alive():
        raise TaskError(f"no Dask scheduler answered at {scheduler} within"
                        f" {CONNECT_DEADLINE_S:g} s (something else listens there?)",
                        key="--scheduler")
    if "error" in box:
        raise box["error"]
    return box["client"]


def _on_dask(scheduler, robot, spec, chunks, out, bar) -> int:
    """Run the chunks on a Dask distributed cluster (in place into ``out``); the number of its
    workers."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise TaskError("needs Dask's distributed scheduler: pip install"
                        " 'inflarm-opt[distributed]'", key="--scheduler") from None
    own = not isinstance(scheduler, Client)
    if own and not (isinstance(scheduler, str) and scheduler.strip()):
        raise TaskError(f"must be a scheduler address such as tcp://host:8786, got"
                        f" {scheduler!r}", key="--scheduler")
    try:
        client = _connect(Client, scheduler) if own else scheduler
    except (OSError, TimeoutError) as e:
        raise TaskError(f"cannot reach the scheduler at {scheduler}: {e}",
                        key="--scheduler") from None
    except MemoryError:  # a frame length read from a server that is not Dask's
        raise TaskError(f"no Dask scheduler at {scheduler}: something else answered there",
                        key="--scheduler") from None
    except (ValueError, TypeError) as e:  # not an address at all (no port, bad scheme)
        raise TaskError(f"{scheduler!r} is not a scheduler address such as"
                        f" tcp://host:8786 ({str(e).splitlines()[0][:120]})",
                        key="--scheduler") from None
    try:
        r_, s_ = client.scatter(robot, broadcast=True), client.scatter(spec, broadcast=True)
        futures = [client.submit(_chunk, r_, s_, c, key=f"inflarm-map-chunk-{i}-{id(out)}",
                                 pure=False, retries=2) for i, c in enumerate(chunks)]
        index = {f.key: i for i, f in enumerate(futures)}
        for f in as_completed(futures):
            i = index[f.key]
            out[i] = f.result()
            if bar is not None:
                bar.update(len(chunks[i]))
        return max(1, len(client.scheduler_info().get("workers", {})))
    finally:
        if own:
            client.close()


__all__ = ["CHUNK", "check_workers", "chunk_size", "default_workers", "max_workers", "solve_map",
           "solve_sweep", "sweep_summary", "swept_robot"]
