"""The solve command end to end: summary, JSON, plot, exit codes (its bad input:
test_bad_input.py)."""

import json
import re
import subprocess
import sys

import pytest

from inflarm_opt.cli import main

from .reference import PAPER_POSE_FILE

pytestmark = pytest.mark.tier3

POSE = str(PAPER_POSE_FILE)
JSON_FIELDS = ("status", "motor_angles_rad", "spring_angles_rad", "ee_position_m",
               "rigid_motor_angles_rad", "link_moments_Nm", "min_pressure_kPa",
               "recommended_pressure_kPa", "solver")


def test_solve_writes_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "r.json", tmp_path / "arm.png"
    assert main(["solve", POSE, "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "status: solved" in text and "minimum pressure" in text
    data = json.loads(out.read_text())
    for key in JSON_FIELDS:
        assert key in data
    assert len(data["motor_angles_rad"]) == 3 and len(data["spring_angles_rad"]) == 4
    assert len(data["link_moments_Nm"]) == 2
    assert set(data["solver"]) >= {"name", "return_status", "iterations", "solve_time_s"}
    assert data["recommended_pressure_kPa"] == 40.0
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_json_to_stdout(capsys):
    assert main(["solve", POSE, "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "solved"


def test_robot_override_file(tmp_path, capsys):
    robot = tmp_path / "robot.yaml"
    robot.write_text("robot:\n  spring_stiffness_Nm_per_rad: 120.0\n")
    out = tmp_path / "r.json"
    assert main(["solve", POSE, "--robot", str(robot), "--json", str(out)]) == 0
    soft = json.loads(out.read_text())
    assert main(["solve", POSE, "--json", str(out)]) == 0
    stiff = json.loads(out.read_text())
    assert abs(soft["spring_angles_rad"][1]) > abs(stiff["spring_angles_rad"][1]) * 1.3


def test_impossible_task_is_exit_1_and_replaces_the_json_by_its_diagnosis(tmp_path, capsys):
    task = tmp_path / "heavy.yaml"
    task.write_text("task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 40, -60]\n")
    out, fig = tmp_path / "r.json", tmp_path / "r.png"
    out.write_text("previous good result\n")
    fig.write_text("previous figure\n")
    assert main(["solve", str(task), "--json", str(out), "--plot", str(fig)]) == 1
    assert "pressure_exceeded" in capsys.readouterr().out
    assert json.loads(out.read_text())["status"] == "pressure_exceeded"
    assert fig.read_text() == "previous figure\n"  # only the diagnosis is written


@pytest.mark.parametrize("target, load, status, number", [
    ("[1.0, 0.8, 0.0]", "[0, 10, -15]", "unreachable", "1.2806 m from the shoulder"),
    ("[1.2, 0.0, 0.0]", "[0, 10, -15]", "unreachable", "no closer than 0.0004464 m"),
    ("[0.7, 0.4, 0.5]", "[0, 40, -60]", "pressure_exceeded", "the robot's maximum is 60 kPa"),
])
def test_each_impossible_task_has_its_status(tmp_path, capsys, target, load, status, number):
    task = tmp_path / "t.yaml"
    task.write_text(f"task:\n  kind: pose\n  target_m: {target}\n  load_N: {load}\n")
    assert main(["solve", str(task)]) == 1
    out = capsys.readouterr().out
    assert f"status: {status}" in out
    assert number in out


def test_joint_limits_status_via_cli(tmp_path, capsys):
    task = tmp_path / "t.yaml"
    task.write_text("robot:\n  motor_limits_deg: [[-5, 5], [-5, 5], [-5, 5]]\n"
                    "task:\n  kind: pose\n  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n")
    assert main(["solve", str(task)]) == 1
    assert "status: joint_limits" in capsys.readouterr().out


def test_not_converged_is_exit_1_and_names_ipopt_status(tmp_path, capsys, monkeypatch):
    """A solve that cannot converge (IPOPT capped at one iteration) is a status, not a crash."""
    import functools

    import inflarm_opt.pose.solve as pose_solve
    from inflarm_opt.pose import cli as cmd
    from inflarm_opt.pose.solve import solve_pose

    # a search that finds nothing, and the IPOPT fallback capped at one iteration
    monkeypatch.setattr(pose_solve, "search", lambda *a, **k: ([], [], 0))
    monkeypatch.setattr(cmd, "solve_pose", functools.partial(solve_pose, max_iter=1))
    out = tmp_path / "r.json"
    out.write_text("previous\n")
    assert main(["solve", POSE, "--json", str(out)]) == 1
    text = capsys.readouterr().out
    assert "status: not_converged" in text and "Maximum_Iterations_Exceeded" in text
    d = json.loads(out.read_text())  # the diagnosis, with the solver's own status
    assert d["status"] == "not_converged" and "Maximum_Iterations_Exceeded" in d["message"]


@pytest.mark.parametrize("target, load, status", [
    ("[2.0, 0.0, 0.0]", "[0, 10, -15]", "unreachable"),
    ("[1.1999, 0.0, 0.0]", "[0, 10, -15]", "unreachable"),
    ("[0.7, 0.4, 0.5]", "[0, 100, -150]", "pressure_exceeded"),
])
def test_failure_json_to_stdout_is_valid(tmp_path, capsys, target, load, status):
    task = tmp_path / "t.yaml"
    task.write_text(f"task:\n  kind: pose\n  target_m: {target}\n  load_N: {load}\n")
    assert main(["solve", str(task), "--json", "-"]) == 1
    out = capsys.readouterr()
    data = json.loads(out.out)
    assert data["status"] == status and data["recommended_pressure_kPa"] is None
    assert data["verification"]["ok"] is False
    assert out.err == ""  # no solver warnings leak to the terminal
    if status == "pressure_exceeded":
        assert data["verification"]["pressure_in_range"] is False
        assert data["min_pressure_kPa"] > 60


def test_a_failing_pose_keeps_its_diagnosis_in_the_json_file(tmp_path):
    """Exit 1 writes the diagnosis to --json PATH (and no figure); exit 2 writes nothing."""
    task = tmp_path / "heavy.yaml"
    task.write_text("robot: {pressure_range_kPa: [10, 20]}\ntask: {kind: pose, target_m:"
                    " [0.7, 0.4, 0.5], load_N: [0, 10, -15]}\n")
    out, fig = tmp_path / "out.json", tmp_path / "pose.png"
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task), "--json",
                          str(out), "--plot", str(fig)], capture_output=True, text=True)
    assert run.returncode == 1
    d = json.loads(out.read_text())
    assert d["status"] == "pressure_exceeded" and "kPa" in d["message"]
    assert d["min_pressure_kPa"] > 20 and not fig.exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: {kind: pose, target_m: [0.7, 0.4], load_N: [0, 0, 0]}\n")
    out2 = tmp_path / "out2.json"
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(bad), "--json",
                          str(out2)], capture_output=True, text=True)
    assert run.returncode == 2 and not out2.exists()


@pytest.mark.parametrize("k, code", [(172.71, 0), (10.0, 1)])
def test_a_closed_stdout_pipe_keeps_the_exit_code_and_the_files(tmp_path, k, code):
    """stdout closed before the summary (``| true``, ``| head``): the job still writes its
    --json and --plot and exits with its own code (a failure stayed exit 0 and lost its
    files), with nothing on stderr."""
    robot = tmp_path / "robot.yaml"
    robot.write_text(f"robot: {{spring_stiffness_Nm_per_rad: {k}}}\n")
    out = tmp_path / "r.json"
    fig = tmp_path / "r.png"
    p = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "solve", str(PAPER_POSE_FILE),
                          "--robot", str(robot), "--json", str(out), "--plot", str(fig)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()  # the reader is gone before the job prints
    err = p.stderr.read()
    assert p.wait() == code, err
    assert (json.loads(out.read_text())["status"] == "solved") is (code == 0)
    assert err == "" or err.startswith("inflarm: note:"), err
    if code == 0:
        assert fig.stat().st_size > 0


@pytest.mark.parametrize("option", ["--plot", "--json"])
def test_a_closed_pipe_under_an_output_on_stdout_is_exit_0(tmp_path, option):
    """A reader that stops before the output on stdout ends (`--plot - | head -c 10`): the
    run keeps its own exit code, as for the JSON (a figure's was exit 2, "Broken pipe")."""
    p = subprocess.Popen([sys.executable, "-m", "inflarm_opt", "solve", str(PAPER_POSE_FILE),
                          option, "-"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.read(10)
    p.stdout.close()  # the reader is gone in the middle of the output
    err = p.stderr.read().decode()
    assert p.wait() == 0, err
    assert "Broken pipe" not in err and "Traceback" not in err


@pytest.mark.parametrize("where", ["-", "/dev/stdout"])
def test_a_figure_to_stdout_is_the_stream_alone(tmp_path, where):
    """``--plot -`` (or /dev/stdout, a pipe here) streams the PNG with nothing before it: it
    had written a file named '-', and /dev/stdout on a pipe had failed (exit 2)."""
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(PAPER_POSE_FILE),
                          "--plot", where], capture_output=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-300:]
    assert run.stdout[:8] == b"\x89PNG\r\n\x1a\n" and len(run.stdout) > 10_000
    assert not (tmp_path / "-").exists()


def test_one_output_at_most_on_stdout_and_the_summary_off_it(tmp_path):
    """Two outputs on stdout would interleave: refused, whatever the spelling; a CSV alone on
    stdout is the stream, the summary kept off it."""
    task = tmp_path / "t.yaml"
    task.write_text("task:\n  kind: trajectory\n  start_m: [0.9, -0.3, 0.3]\n"
                    "  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n  load_N: [0, 0, 0]\n")
    for outs in (["--json", "-", "--csv", "-"], ["--json", "-", "--csv", "/dev/stdout"]):
        run = subprocess.run([sys.executable, "-m", "inflarm_opt", "trajectory", str(task), *outs],
                             capture_output=True, text=True)
        assert run.returncode == 2 and run.stdout == ""
        assert "would both write to standard output" in run.stderr
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "trajectory", str(task), "--csv",
                          "-"], capture_output=True, text=True)
    assert run.returncode == 0
    lines = run.stdout.splitlines()
    assert lines[0].startswith("sample,") and len(lines) == 4


def test_a_figure_to_dev_null_leaves_the_device(tmp_path):
    """As root the figure's temporary file had been renamed over /dev/null, replacing the
    device with a PNG file for every process on the machine."""
    import os
    import stat

    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(PAPER_POSE_FILE),
                          "--plot", "/dev/null", "--json", "/dev/null"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path)
    # (stdout on /dev/null too: two outputs there are no interleaving worth refusing)
    assert run.returncode == 0, run.stderr[-300:]
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.parametrize("command, option", [
    ("solve", "--plot"), ("trajectory", "--csv"), ("compare", "--plot")])
def test_exit_1_with_an_output_on_stdout_says_why_on_stderr(tmp_path, command, option):
    """A figure or a CSV on stdout keeps the summary off it, and a failed run writes neither:
    the diagnosis goes to stderr (exit 1 had come with nothing said anywhere)."""
    task = tmp_path / "t.yaml"
    if command == "trajectory":
        task.write_text("robot: {pressure_range_kPa: [10, 20]}\ntask:\n  kind: trajectory\n"
                        "  start_m: [0.9, -0.3, 0.3]\n  end_m: [0.8, -0.2, 0.4]\n  samples: 3\n"
                        "  load_N: [0, 10, -15]\n")
    else:
        task.write_text("robot: {pressure_range_kPa: [10, 20]}\ntask:\n  kind: pose\n"
                        "  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n")
    extra = ["--clik-mode", "position"] if command == "compare" else []
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", command, str(task), option, "-",
                          *extra], capture_output=True, text=True)
    assert run.returncode == 1 and run.stdout == ""
    err = run.stderr.strip().splitlines()
    assert len(err) == 1 and "status: pressure_exceeded" in err[0], run.stderr
    assert re.search(r"needs \d+\.\d+ kPa", err[0]), err[0]


def test_a_failed_run_with_its_json_on_dev_stdout_says_nothing_more(tmp_path):
    """--json /dev/stdout holds the diagnosis, as --json - does: no note on stderr (it had said
    "nothing written to stdout" under the JSON it had just written there)."""
    task = tmp_path / "t.yaml"
    task.write_text("robot: {pressure_range_kPa: [10, 20]}\ntask:\n  kind: pose\n"
                    "  target_m: [0.7, 0.4, 0.5]\n  load_N: [0, 10, -15]\n")
    for where in ("-", "/dev/stdout"):
        run = subprocess.run([sys.executable, "-m", "inflarm_opt", "solve", str(task), "--json",
                              where], capture_output=True, text=True)
        assert run.returncode == 1 and run.stderr == "", (where, run.stderr)
        assert json.loads(run.stdout)["status"] == "pressure_exceeded"


def test_a_failed_log_with_its_csv_on_stdout_says_why_on_stderr_with_all_readings(tmp_path):
    """The --all-readings JSON wraps the log's result: its status and reason reach the note
    (it had said only that nothing was written)."""
    (tmp_path / "log.csv").write_text(
        "time_s,yaw_deg,shoulder_deg,elbow_deg,yaw_torque_Nm,shoulder_torque_Nm,elbow_torque_Nm\n"
        "0,30,20,0,0,1,0\n0.1,30,20,0,0,1,0\n")  # the elbow straight: unobservable
    (tmp_path / "t.yaml").write_text("task: {kind: estimate, log_csv: log.csv,"
                                     " pressure_kPa: 50}\n")
    run = subprocess.run([sys.executable, "-m", "inflarm_opt", "estimate",
                          str(tmp_path / "t.yaml"), "--no-progress", "--csv", "-", "--json",
                          str(tmp_path / "j.json"), "--all-readings"],
                         capture_output=True, text=True)
    assert run.returncode == 1 and run.stdout == ""
    assert run.stderr.strip().endswith("status: unobservable: no reading solved"
                                       " (2 unobservable)"), run.stderr


def test_a_descriptor_name_redirected_to_a_file_is_written_where_the_shell_put_it(tmp_path):
    """``--json /dev/stdout >> log`` (or ``/dev/fd/3 3>> log``) appends to the log, as ``-``
    does: the name resolved to a regular file, which was replaced (a new inode, the log's old
    lines lost)."""
    import os
    import shlex

    from .reference import ROOT

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    log = tmp_path / "app.log"
    cmd = f"{shlex.quote(sys.executable)} -m inflarm_opt solve {shlex.quote(str(PAPER_POSE_FILE))}"
    for redirect in (f"--json /dev/stdout >> {shlex.quote(str(log))}",
                     f"--json /proc/thread-self/fd/1 >> {shlex.quote(str(log))}",
                     f"--json /dev/fd/3 3>> {shlex.quote(str(log))} > /dev/null"):
        log.write_text("PREVIOUS LINE\n")
        inode = log.stat().st_ino
        run = subprocess.run(["sh", "-c", f"{cmd} {redirect}"], stderr=subprocess.PIPE,
                             env=env, cwd=tmp_path)
        assert run.returncode == 0, run.stderr[-300:]
        assert log.stat().st_ino == inode
        head, body = log.read_text().split("\n", 1)
        assert head == "PREVIOUS LINE" and json.loads(body)["status"] == "solved"


@pytest.mark.parametrize("shell, words", [
    ("--json /dev/stdout >> {task}", "/dev/stdout: --json would overwrite the task file"),
    ("--json /dev/fd/3 --plot {dir}/out.png 3> {dir}/out.png",
     "--plot would overwrite the --json output"),
    ("--json /dev/fd/3 --plot /dev/fd/3 3> {dir}/both", "--plot would overwrite the --json"),
    ("--json /dev/fd/99999999999999999999", "cannot write into /proc/"),
    ("--json /dev/fd/3 3< {dir}", "descriptor 3 is a folder, not a file"),
    ("--json /dev/stdin < {task}", "descriptor 0 is open for reading only"),
    ("--json /dev/fd/7", "descriptor 7 is not open")])
def test_a_descriptor_name_is_checked_before_any_work_as_a_file_name_is(tmp_path, shell, words):
    """A descriptor's name is checked as a file's before the solve: the file it is redirected
    to may be an input or another output (the task file had been appended to, a JSON renamed
    over), and a folder, a read-only or a closed descriptor, or one too large, is one line."""
    import os
    import shlex

    from .reference import ROOT

    task = tmp_path / "task.yaml"
    task.write_text(PAPER_POSE_FILE.read_text())
    cmd = (f"{shlex.quote(sys.executable)} -m inflarm_opt solve {shlex.quote(str(task))} "
           + shell.format(task=shlex.quote(str(task)), dir=shlex.quote(str(tmp_path))))
    run = subprocess.run(["sh", "-c", cmd], capture_output=True, text=True, cwd=tmp_path,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 2 and words in run.stderr, run.stderr
    assert run.stderr.count("\n") == 1 and "status:" not in run.stdout  # before the solve
    assert task.read_text() == PAPER_POSE_FILE.read_text()


def test_a_descriptor_reached_through_a_linked_folder_is_written_where_it_stands(tmp_path):
    """``fds/1`` with ``fds`` a link to /proc/self/fd appends as /dev/stdout does (only the
    name's last part had been followed: the log was replaced)."""
    import os
    import shlex

    from .reference import ROOT

    (tmp_path / "fds").symlink_to("/proc/self/fd")
    log = tmp_path / "l.log"
    log.write_text("OLD\n")
    inode = log.stat().st_ino
    cmd = (f"{shlex.quote(sys.executable)} -m inflarm_opt solve"
           f" {shlex.quote(str(PAPER_POSE_FILE))} --json fds/1 >> l.log")
    run = subprocess.run(["sh", "-c", cmd], capture_output=True, text=True, cwd=tmp_path,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 0, run.stderr
    assert log.stat().st_ino == inode and log.read_text().startswith("OLD\n{")
