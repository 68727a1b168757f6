"""Long logs in bounded memory (issue 12, item 7): a log is checked when the task is read, then
read again and solved chunk by chunk; its CSV rows (and, with --all-readings, its JSON entries)
go to temporary files as they come; the answers are those of the whole log at once."""

from __future__ import annotations

import errno
import json
import os
import signal
import tempfile

import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.cli import main
from inflarm_opt.core import fields, io
from inflarm_opt.estimation import solve as est_solve
from inflarm_opt.estimation import task as est_task
from inflarm_opt.estimation.result import EstimateLogResult

from .reference import PAPER_ESTIMATE_LOG_FILE

pytestmark = pytest.mark.tier2

#: Readings of the shipped log (problems/estimate_log.csv).
SHIPPED_READINGS = 3000


def _stream(monkeypatch, chunk: int):
    """Make every log 'long': never kept in memory, solved in chunks of ``chunk``."""
    monkeypatch.setattr(est_task, "IN_MEMORY_READINGS", 0)
    monkeypatch.setattr(est_solve, "LOG_CHUNK", chunk)


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def _leftovers(*folders):
    return sorted(p.name for f in folders for p in f.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """The shipped log solved whole (in memory, one chunk): CSV text and JSON, every reading."""
    d = tmp_path_factory.mktemp("whole")
    argv = ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress", "--all-readings",
            "--csv", str(d / "w.csv"), "--json", str(d / "w.json")]
    assert main(argv) == 0
    return (d / "w.csv").read_text(), json.loads((d / "w.json").read_text())


def _without_timing(d):
    """The JSON without the solver's timings; the rms to 12 digits (summed chunk by chunk)."""
    out = {k: v for k, v in d.items() if k != "solver"}
    out["load_error_rms_N"] = round(out["load_error_rms_N"], 12)
    return out


def test_a_log_solved_in_chunks_from_its_file_gives_the_whole_logs_answers(
        whole, tmp_path, capsys, monkeypatch):
    """Chunks of 701 readings re-read from the file: the same CSV, byte for byte, and the same
    JSON (every reading, the summary), because the continuity (restart from the last answered
    reading, the choice among candidates) is carried from chunk to chunk."""
    _stream(monkeypatch, 701)
    spec = ia.load_task(PAPER_ESTIMATE_LOG_FILE).spec
    assert spec.readings.arrays is None and spec.n_readings == SHIPPED_READINGS
    code, out, _ = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                                 "--all-readings", "--csv", str(tmp_path / "c.csv"),
                                 "--json", str(tmp_path / "c.json")])
    assert code == 0 and f"{SHIPPED_READINGS} readings" in out
    csv_whole, json_whole = whole
    assert (tmp_path / "c.csv").read_text() == csv_whole
    got = json.loads((tmp_path / "c.json").read_text())
    assert got["readings_listed"] == SHIPPED_READINGS == len(got["readings"])
    assert _without_timing(got) == _without_timing(json_whole)
    assert not _leftovers(tmp_path)


def test_a_long_log_keeps_its_first_readings_a_sample_and_totals_over_all(
        whole, tmp_path, capsys, monkeypatch):
    """The JSON lists the first MAX_JSON_READINGS, the summary covers every reading, the
    figure shows every 2^k-th reading (at most PLOT_READINGS)."""
    _stream(monkeypatch, 512)
    monkeypatch.setattr(EstimateLogResult, "MAX_JSON_READINGS", 250)
    monkeypatch.setattr(est_solve, "PLOT_READINGS", 100)
    code, out, _ = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                                 "--json", str(tmp_path / "k.json"),
                                 "--plot", str(tmp_path / "k.png")])
    assert code == 0 and "the first 250 readings" in out
    got = json.loads((tmp_path / "k.json").read_text())
    full = whole[1]
    assert got["readings_listed"] == 250 == len(got["readings"])
    assert got["readings"] == full["readings"][:250]
    for k in ("n_readings", "counts", "required_pressure_kPa", "min_wrinkling_margin_Nm",
              "max_link_moment_Nm", "max_ee_deflection_m", "load_error_rms_N",
              "load_error_max_N", "largest_condition_number"):
        assert got[k] == pytest.approx(full[k], rel=1e-12), k
    assert (tmp_path / "k.png").read_bytes()[:4] == b"\x89PNG"

    s = ia.load_task(PAPER_ESTIMATE_LOG_FILE).spec
    r = est_solve.estimate_log_chunks(ia.prototype(), s.readings.chunks(), s.pressure_kPa,
                                      keep=250, progress=False, with_truth=True)
    sm = r.sample
    assert sm.stride & (sm.stride - 1) == 0 and len(sm.times_s) <= 100
    times = np.array([row["time_s"] for row in full["readings"]])
    np.testing.assert_array_equal(sm.times_s, times[::sm.stride])
    load = np.array([[np.nan if v is None else v for v in row["load_N"]]
                     for row in full["readings"]])[::sm.stride]
    np.testing.assert_array_equal(sm.estimates.load_N, load)
    with pytest.raises(IndexError, match="not kept"):
        r.reading(250)


def test_no_chunk_is_larger_than_the_chunk_size(tmp_path, capsys, monkeypatch):
    """Bounded memory by construction: the solver never sees more than LOG_CHUNK readings,
    and the task holds no arrays of a long log."""
    _stream(monkeypatch, 300)
    sizes = []
    call = est_solve._Estimator.__call__

    def counted(self, qm, tau, p, bar=None):
        sizes.append(len(qm))
        return call(self, qm, tau, p, bar)

    monkeypatch.setattr(est_solve._Estimator, "__call__", counted)
    code, _, _ = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                               "--csv", str(tmp_path / "o.csv")])
    assert code == 0 and max(sizes) == 300 and sum(sizes) == SHIPPED_READINGS
    assert len((tmp_path / "o.csv").read_text().splitlines()) == SHIPPED_READINGS + 1


def test_csv_to_stdout_is_the_files_content(whole, capsys, monkeypatch):
    _stream(monkeypatch, 1000)
    code, out, _ = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                                 "--csv", "-"])
    assert code == 0 and out == whole[0]  # the CSV alone: the summary stays off stdout


def _log(folder, rows, bad_line=None):
    """A log of ``rows`` readings (every 4th near-stretched: varied statuses); ``bad_line``
    (1-based, counting the header) holds a cell that is not a number."""
    lines = ["time_s,yaw_deg,shoulder_deg,elbow_deg,yaw_torque_Nm,shoulder_torque_Nm,"
             "elbow_torque_Nm"]
    for i in range(rows):
        lines.append(f"{i * 0.01:.2f},30,30,60,1.2,-8.0,-3.1")
    if bad_line is not None:
        lines[bad_line - 1] = lines[bad_line - 1].replace(",30,30,", ",30,3O,")
    (folder / "log.csv").write_text("\n".join(lines) + "\n")
    task = folder / "t.yaml"
    task.write_text("task:\n  kind: estimate\n  log_csv: log.csv\n  pressure_kPa: 50\n"
                    "  ambiguity_seeds: 0\n")
    return task


@pytest.mark.bad_input
def test_a_bad_row_deep_in_a_long_log_is_refused_before_any_solve(tmp_path, capsys,
                                                                  monkeypatch):
    """The log is checked when the task is read: exit 2 naming the line, nothing solved or
    written, and no more of the file read than up to the bad line."""
    _stream(monkeypatch, 256)
    task = _log(tmp_path, 5000, bad_line=4001)
    (tmp_path / "o.csv").write_text("old\n")
    monkeypatch.setattr(est_solve._Estimator, "__call__",
                        lambda *a, **k: pytest.fail("solved a bad log"))
    size_to_bad_line = len("".join((tmp_path / "log.csv").read_text()
                                   .splitlines(keepends=True)[:4001]))
    before = fields.bytes_read()
    code, _, err = _run(capsys, ["estimate", str(task), "--csv", str(tmp_path / "o.csv")])
    read = fields.bytes_read() - before
    assert code == 2 and "line 4001" in err and "shoulder_deg" in err and err.count("\n") == 1
    assert read <= size_to_bad_line + task.stat().st_size
    assert (tmp_path / "o.csv").read_text() == "old\n" and not _leftovers(tmp_path)


@pytest.mark.bad_input
@pytest.mark.parametrize("change, needle", [
    (lambda rows: rows[:-1], "2999 rows whose times do not match the log's 3000 readings"),
    (lambda rows: rows[:1500] + [rows[1500].replace(rows[1500].split(",")[0], "999", 1)]
     + rows[1501:], "does not match the log's reading 1500")])
def test_a_truth_file_that_does_not_match_the_log_is_named(tmp_path, capsys, monkeypatch,
                                                           change, needle):
    _stream(monkeypatch, 1024)
    src = PAPER_ESTIMATE_LOG_FILE.parent
    lines = (src / "estimate_log_truth.csv").read_text().splitlines()
    head = [ln for ln in lines if not ln[:1].isdigit()]
    rows = [ln for ln in lines if ln[:1].isdigit()]
    (tmp_path / "truth.csv").write_text("\n".join(head + change(rows)) + "\n")
    (tmp_path / "log.csv").write_text((src / "estimate_log.csv").read_text())
    task = tmp_path / "t.yaml"
    task.write_text("task:\n  kind: estimate\n  log_csv: log.csv\n  truth_csv: truth.csv\n"
                    "  pressure_kPa: 50\n")
    code, _, err = _run(capsys, ["estimate", str(task)])
    assert code == 2 and needle in err and "truth" in err and err.count("\n") == 1


@pytest.mark.tier3
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_between_chunks_keeps_old_outputs_and_leaves_no_spool(
        tmp_path, capsys, monkeypatch, signum, code):
    """The CSV's temporary file beside the target and the JSON entries' scratch file in the
    system's temporary folder are both removed; the old outputs stay."""
    _stream(monkeypatch, 700)
    scratch = tmp_path / "sys_tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    out = tmp_path / "out"
    out.mkdir()
    (out / "o.csv").write_text("old csv\n")
    (out / "o.json").write_text("old json\n")
    calls = []
    call = est_solve._Estimator.__call__

    def interrupted(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:  # two chunks of rows are in the temporary files already
            assert _leftovers(out) and list(scratch.iterdir())
            os.kill(os.getpid(), signum)
        return call(self, *a, **k)

    monkeypatch.setattr(est_solve._Estimator, "__call__", interrupted)
    got, _, err = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                                "--all-readings", "--csv", str(out / "o.csv"),
                                "--json", str(out / "o.json")])
    assert got == code and "interrupted" in err
    assert (out / "o.csv").read_text() == "old csv\n"
    assert (out / "o.json").read_text() == "old json\n"
    assert not _leftovers(out) and not list(scratch.iterdir())


@pytest.mark.bad_input
def test_a_full_disk_while_rows_stream_is_named_and_leaves_nothing(tmp_path, capsys,
                                                                   monkeypatch):
    _stream(monkeypatch, 700)
    (tmp_path / "o.csv").write_text("old\n")
    write = io.Spool.write
    calls = []

    def full(self, text):
        calls.append(1)
        if len(calls) > 2:
            raise io.TaskError("cannot write: No space left on device", source=str(self.path))
        return write(self, text)

    monkeypatch.setattr(io.Spool, "write", full)
    code, _, err = _run(capsys, ["estimate", str(PAPER_ESTIMATE_LOG_FILE), "--no-progress",
                                 "--csv", str(tmp_path / "o.csv")])
    assert code == 2 and "No space left on device" in err and str(tmp_path / "o.csv") in err
    assert (tmp_path / "o.csv").read_text() == "old\n" and not _leftovers(tmp_path)


@pytest.mark.bad_input
def test_a_spool_turns_an_os_error_into_a_named_fault(tmp_path):
    """The real path: the OSError of a write becomes a TaskError naming the target."""
    with io.Spool(tmp_path / "x.csv") as sp:
        sp.file.close()
        sp.file = _Failing()
        with pytest.raises(io.TaskError, match="No space left on device") as e:
            sp.write("row\n")
    assert str(tmp_path / "x.csv") in str(e.value) and not list(tmp_path.iterdir())


class _Failing:
    def write(self, text):
        raise OSError(errno.ENOSPC, "No space left on device")

    def close(self):
        pass
