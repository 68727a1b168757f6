"""SIGINT and SIGTERM stop a run at any point: exit 130 / 143, nothing written, old outputs kept,
no temporary files (issue 12)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from inflarm_opt.cli import main
from inflarm_opt.core import nlp, signals

from .reference import PROBLEMS

pytestmark = pytest.mark.tier3


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_a_solve_stops_the_run(tmp_path, capsys, monkeypatch, signum, code):
    out = tmp_path / "r.json"
    out.write_text("old\n")
    solve = nlp.BuiltNLP.solve

    def interrupted(self, *a, **k):
        os.kill(os.getpid(), signum)  # arrives in the middle of the solver layer
        return solve(self, *a, **k)

    monkeypatch.setattr(nlp.BuiltNLP, "solve", interrupted)
    assert main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--method", "nlp", "--json",
                 str(out)]) == code
    assert "interrupted" in capsys.readouterr().err
    assert out.read_text() == "old\n" and not _leftovers(tmp_path)


def test_a_signal_while_the_command_starts_is_one_line_and_exit_130():
    """SIGINT while the command imports its modules (0.1 s into a 0.3 s import): one line
    and exit 130, as during the run (it was Python's KeyboardInterrupt traceback)."""
    code = ("import os, sys\n"
            "sys.argv = ['inflarm', 'solve', sys.argv[1]]\n"
            "os.write(1, b'go\\n')\n"
            "from inflarm_opt.cli import main\n"
            "sys.exit(main())\n")
    p = subprocess.Popen([sys.executable, "-c", code, str(PROBLEMS / "paper_pose.yaml")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline() == "go\n"
    time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and err.count("\n") == 1 and "interrupted (SIGINT)" in err


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_outputs_land_lets_the_run_complete(tmp_path, capsys, monkeypatch,
                                                               signum):
    """A signal after the first of two outputs replaced its old file: the run completes with
    its own exit code and both outputs land (it stopped with 130 / 143 between them, the JSON
    new and the figure old, though exit 130 says nothing was written)."""
    out, fig = tmp_path / "r.json", tmp_path / "r.png"
    out.write_text("old\n")
    fig.write_text("old\n")
    replace, sent = os.replace, []

    def replace_then_signal(a, b):
        replace(a, b)
        if not sent:
            sent.append(b)
            os.kill(os.getpid(), signum)

    monkeypatch.setattr(os, "replace", replace_then_signal)
    code = main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--json", str(out), "--plot",
                 str(fig)])
    monkeypatch.undo()
    assert code == 0, capsys.readouterr().err
    assert len(sent) == 1 and '"status": "solved"' in out.read_text()
    assert fig.read_bytes().startswith(b"\x89PNG") and not _leftovers(tmp_path)
    assert signal.getsignal(signum) is not signals._handler  # the handlers are back


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_the_compiled_newton_path_stops_the_run(tmp_path, capsys, monkeypatch,
                                                                signum, code):
    from inflarm_opt.pose import search

    out = tmp_path / "r.json"
    out.write_text("old\n")
    newton = search.newton

    def interrupted(*a, **k):
        os.kill(os.getpid(), signum)
        return newton(*a, **k)

    monkeypatch.setattr(search, "newton", interrupted)
    assert main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--json", str(out)]) == code
    assert "interrupted" in capsys.readouterr().err
    assert out.read_text() == "old\n" and not _leftovers(tmp_path)


def test_a_signal_a_library_turns_into_another_error_still_stops_the_run(tmp_path, capsys,
                                                                         monkeypatch):
    """SWIG reports an exception raised while it converts a call's arguments (the handler's,
    when the signal lands there) as a NotImplementedError: exit 143, not an internal error."""
    from inflarm_opt.pose import search

    out = tmp_path / "r.json"
    out.write_text("old\n")

    def converted(*a, **k):
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler runs here
        raise NotImplementedError("Wrong number or type of arguments for function 'Function_call'")

    monkeypatch.setattr(search, "newton", converted)
    assert main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--json", str(out)]) == 143
    err = capsys.readouterr().err
    assert "interrupted" in err and "internal error" not in err
    assert out.read_text() == "old\n" and not _leftovers(tmp_path)


def test_a_signal_a_solver_swallows_still_stops_the_run(tmp_path, capsys, monkeypatch):
    """CasADi catches the KeyboardInterrupt inside IPOPT and returns; the recorded signal is
    honoured on return, so the run does not go on with another answer."""
    out = tmp_path / "r.json"
    out.write_text("old\n")
    solve = nlp.BuiltNLP.solve

    def swallowed(self, *a, **k):
        signals._RECEIVED.append(signal.SIGINT)  # what the handler records before raising
        return solve(self, *a, **k)

    monkeypatch.setattr(nlp.BuiltNLP, "solve", swallowed)
    assert main(["solve", str(PROBLEMS / "paper_pose.yaml"), "--method", "nlp", "--json",
                 str(out)]) == 130
    assert out.read_text() == "old\n" and not _leftovers(tmp_path)


def test_sigterm_while_writing_leaves_old_outputs_and_no_temporary_files(tmp_path, capsys,
                                                                        monkeypatch):
    from inflarm_opt.core import io

    js, csv = tmp_path / "t.json", tmp_path / "t.csv"
    js.write_text("old json\n")
    csv.write_text("old csv\n")
    write_csv = io.write_csv

    def killed(*a, **k):  # the JSON's temporary file exists already
        assert _leftovers(tmp_path)
        os.kill(os.getpid(), signal.SIGTERM)
        return write_csv(*a, **k)

    monkeypatch.setattr(io, "write_csv", killed)
    task = tmp_path / "p.yaml"
    task.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.8, -0.2, 0.4]\n  samples: 4\n  load_N: [0, 10, -15]\n")
    code = main(["trajectory", str(task), "--json", str(js), "--csv", str(csv)])
    assert code == 143
    assert js.read_text() == "old json\n" and csv.read_text() == "old csv\n"
    assert not _leftovers(tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_real_signal_to_a_long_run(tmp_path, signum, code):
    """A 1,500-sample path by IPOPT (11 s alone), signalled 3 s in. (5,000 samples took 21 s
    a run: the signal waits for the NLP's build, a long CasADi call; README, signals.)"""
    task = tmp_path / "long.yaml"
    task.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.5, 0.6, 0.7]\n  samples: 1500\n  load_N: [0, 10, -15]\n")
    out = tmp_path / "out.json"
    out.write_text("old\n")
    # the signal must come once the command runs, not while it still imports: on a loaded
    # machine the import alone can take seconds, so wait twice what it takes here and now
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import inflarm_opt.cli"], check=True, timeout=120)
    settle = max(3.0, 2.0 * (time.perf_counter() - t0))
    p = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "trajectory", str(task),
                          "--method", "nlp", "--json", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(settle)
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert out.read_text() == "old\n" and not _leftovers(tmp_path)
    # one line: CasADi's own warning about the interrupt it caught in IPOPT is not shown
    assert err.strip().splitlines() == [
        f"inflarm: interrupted ({signal.Signals(signum).name}): nothing written"], err


def test_casadis_line_about_a_caught_interrupt_is_dropped_after_a_signal(monkeypatch):
    """CasADi writes its warning through sys.stderr in pieces ("CasADi - ", "2026", ...): the
    line is held to its newline and dropped once a signal arrived; before one, and for every
    other line (a progress bar's carriage returns too), everything passes."""
    import io

    from inflarm_opt.core import signals as sg

    out = io.StringIO()
    quiet = sg._QuietAfterSignal(out)
    warning = ["CasADi - ", "2026", "-12-21 ", 'WARNING("KeyboardInterruptException")',
               " [.../ipopt_nlp.cpp:132]", "\n"]
    for piece in ["50%|###  |\r"] + warning + ["CasADi - other\n"]:
        quiet.write(piece)
    assert out.getvalue() == "50%|###  |\r" + "".join(warning) + "CasADi - other\n"
    monkeypatch.setattr(sg, "_RECEIVED", [signal.SIGINT])
    out.seek(0)
    out.truncate()
    for piece in warning + ["next\n", "CasADi - unfinished"]:
        quiet.write(piece)
    quiet.release()
    assert out.getvalue() == "next\nCasADi - unfinished"


def test_a_signal_during_an_export_build_stops_the_compiler_and_says_what_stays(tmp_path):
    """`export --build` stopped while the compiler runs: exit 143, the compiler (make's child)
    killed with make, the build's files removed, the generated sources left complete, and the
    message says so (it had said "nothing written" and left cc running with inflarm.o)."""
    pidfile = tmp_path / "cc.pid"
    cc = tmp_path / "slowcc"
    cc.write_text("#!/bin/sh\ncase \"$*\" in\n  *inflarm_model.c*)\n"  # the export's build
                  f"    echo $$ > {pidfile}; touch inflarm_model.o; exec sleep 120;;\n"
                  "  *) exec cc \"$@\";;\nesac\n")  # the compiled-Newton cache: a real compiler
    cc.chmod(0o755)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "export",
                          str(PROBLEMS / "paper_pose.yaml"), "--out", str(out), "--build",
                          "--readings", "10"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "CC": str(cc)})
    t0 = time.time()
    while not pidfile.exists() and time.time() - t0 < 300 and p.poll() is None:
        time.sleep(0.2)
    assert pidfile.exists(), p.communicate(timeout=60)[1]
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert "generated files" in err and "build was stopped" in err
    pid = int(pidfile.read_text())
    for _ in range(50):  # the compiler is gone (killed with make's process group)
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(pid, signal.SIGKILL)
        raise AssertionError("the compiler outlived the run")
    names = sorted(f.name for f in out.iterdir())
    assert "inflarm_model.o" not in names and "Makefile" in names and "inflarm.h" in names
    assert not [n for n in names if n.startswith(".")]


def _stat(pid) -> list[str] | None:
    """The fields of /proc/PID/stat after the command's name (state, ppid, ...), or None."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    return [int(d.name) for d in Path("/proc").glob("[0-9]*")
            if (f := _stat(d.name)) is not None and int(f[1]) == pid]


def _alive(pid: int) -> bool:
    f = _stat(pid)
    return f is not None and f[0] not in ("Z", "X")  # a zombie has ended


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_a_signal_stops_a_map_on_two_workers_at_once(tmp_path):
    """The process pool's exit waited for every queued chunk (a SIGTERM 4 s into an 80 x 80
    map was honoured 17.5 s later; this one would run minutes on), and the workers, forked with the run's handlers, then
    waited for work forever. This map would take minutes: the run and its workers must end
    well before."""
    task = tmp_path / "map.yaml"
    task.write_text("task:\n  kind: map\n  quantity: min_pressure\n  grid: {x_m: [-1.1, 1.1, 400],"
                    " y_m: [-1.1, 1.1, 400], z_m: [0.5, 0.5, 1]}\n  load_N: [0, 10, -15]\n")
    out = tmp_path / "map.npz"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import inflarm_opt.cli"], check=True, timeout=120)
    settle = max(4.0, 2.0 * (time.perf_counter() - t0))
    p = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "map", str(task), "--workers",
                          "2", "--npz", str(out), "--no-progress"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    workers, left = [], []
    try:
        time.sleep(settle)
        workers = _children(p.pid)
        p.send_signal(signal.SIGTERM)  # (SIGINT takes the same path: the run's handler)
        _, err = p.communicate(timeout=60)
        time.sleep(0.5)
        left = [w for w in workers if _alive(w)]
    finally:  # whatever happened, nothing of the run outlives the test
        for pid in ([p.pid] if p.poll() is None else []) + [w for w in workers if _alive(w)]:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
    assert len(workers) == 2
    assert p.returncode == 143, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not left, left  # no worker waiting for work forever
    assert not out.exists() and not _leftovers(tmp_path)


@pytest.mark.skipif(not hasattr(os, "register_at_fork") or not hasattr(signal, "pthread_sigmask"),
                    reason="needs fork and signal masks")
def test_a_ctrl_c_while_a_map_forks_its_workers_prints_no_traceback(tmp_path):
    """A forked worker ran the run's own handler until its initializer replaced it: a Ctrl-C
    in that window (each worker's fork hooks, here made to signal the worker at once) printed
    'Exception ignored ... Interrupted' tracebacks and broke the pool ('internal error:
    BrokenProcessPool'). The signals are now held back while the pool forks, and a worker
    ignores SIGINT (the run, signalled with its group, stops it)."""
    task = tmp_path / "m.yaml"
    task.write_text("task: {kind: map, grid: {x_m: [0.4, 0.8, 3], y_m: [0, 0.3, 3],"
                    " z_m: [0.5, 0.5, 1]}, load_N: [0, 0, -5]}\n")
    code = ("import os, signal, sys\nfrom inflarm_opt.cli import main\n"
            "os.register_at_fork(after_in_child=lambda: os.kill(os.getpid(), signal.SIGINT))\n"
            "sys.exit(main(sys.argv[1:]))\n")
    run = subprocess.run([sys.executable, "-c", code, "map", str(task), "--workers", "2",
                          "--no-progress"], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).parents[1])
    assert run.returncode == 0, run.stderr[-800:]
    assert "Traceback" not in run.stderr and "Exception ignored" not in run.stderr, run.stderr
    assert "9 solved" in run.stdout and "on 2 worker(s)" in run.stdout
