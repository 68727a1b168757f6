"""Compiled square solves (issue 13): Newton written out in SX, generated as C, built once into
a cache, in-process when there is no compiler; the fast pose path against the IPOPT path."""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import inflarm_opt as ia
from inflarm_opt.core import compiled as C
from inflarm_opt.pose import search

from .reference import ARTICLE_LOAD_N, PAPER_POSE_FILE, PAPER_TARGET_M, random_pose_tasks

pytestmark = pytest.mark.tier2

#: The fast path and the IPOPT path agree to this (rad; kPa for the pressures).
SAME_ANSWER = 1e-9


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh cache folder, notices shown again, no library loaded from an earlier test."""
    monkeypatch.setenv("INFLARM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(C, "_BUILT", {})
    monkeypatch.setattr(C, "_BUILDING", {})
    monkeypatch.setattr(C, "_NOTICED", set())
    return tmp_path / "cache"


def _square_root():
    """x^2 - p = 0 (two unknowns): Newton from x0 = p gives sqrt(p)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    return ca.Function("sqr", [x, p], [x * x - p])


def test_newton_steps_solve_a_square_system():
    f = C.newton_steps("sqrt_newton", _square_root(), 8)
    x, r = f([2.0, 9.0], [2.0, 9.0])
    np.testing.assert_allclose(np.asarray(x).ravel(), [np.sqrt(2), 3.0], rtol=0, atol=1e-14)
    assert float(r) < 1e-14
    guess = ca.Function("g", [ca.SX.sym("p", 2)], [ca.SX.ones(2)])
    g = C.newton_steps("sqrt_guess", _square_root(), 8, guess=guess)
    x2, _ = g([4.0, 16.0])
    np.testing.assert_allclose(np.asarray(x2).ravel(), [2.0, 4.0], atol=1e-12)
    x3, r3 = C.newton_steps("one_step", _square_root(), 1)([1.0, 1.0], [4.0, 4.0])
    np.testing.assert_allclose(np.asarray(x3).ravel(), [2.5, 2.5])  # x - (x^2 - p) / 2x
    assert float(r3) == pytest.approx(2.25)


def test_anchored_newton_stops_near_the_known_root():
    """From x0 = 4 on x^2 = 4: 2.5, 2.05, 2.0006, 2.0000001 (1e-7 off after 4 steps). With the
    root (2, 2) known and a radius 1e-2 it stops after the 3rd step (the 2nd is 0.05 off); an
    anchor at another root, or an infinite one, never stops it."""
    f = C.newton_steps("sqrt_anchor", _square_root(), 8, anchor_radius=1e-2)
    p, x0 = [4.0, 4.0], [4.0, 4.0]
    x, r = f(x0, p, [2.0, 2.0])
    np.testing.assert_allclose(np.asarray(x).ravel(), 2.000609756097561, rtol=0, atol=1e-15)
    assert float(r) == pytest.approx(2.000609756097561 ** 2 - 4)
    for anchor in ([-2.0, 2.0], [np.inf, np.inf]):
        x, r = f(x0, p, anchor)
        np.testing.assert_allclose(np.asarray(x).ravel(), 2.0, rtol=0, atol=1e-14)
        assert float(r) < 1e-13


def test_a_build_is_cached_keyed_and_equal_to_the_in_process_function(cache, monkeypatch):
    fn = search.newton_source(ia.Robot().structure)
    built = C.compiled(fn, "wait")
    assert built.path == "compiled C" and len(list(cache.glob("pose_newton-*.so"))) == 1
    robot = ia.Robot()
    rng = np.random.default_rng(3)
    Q0 = robot.structure.assemble(rng.uniform(-1, 1, (64, 3)), np.zeros((64, 4)))
    par = search.layout(robot.structure).pack_columns(
        64, target=PAPER_TARGET_M, load=np.atleast_2d(ARTICLE_LOAD_N), robot=robot.vector)
    a = ia.core.nlp.evaluate_batch(built.function, Q0.T, par)
    b = ia.core.nlp.evaluate_batch(fn, Q0.T, par)
    ok = np.isfinite(a[1]).ravel() & (a[1].ravel() < 1e-9)
    assert ok.sum() > 10
    np.testing.assert_allclose(a[0][:, ok], b[0][:, ok], rtol=0, atol=1e-12)
    # the next process (here: a new object, nothing built) loads the library
    monkeypatch.setattr(C, "_BUILT", {})
    monkeypatch.setattr(C, "_build", lambda *a: pytest.fail("built twice"))
    assert C.compiled(fn, "wait").path == "compiled C"
    # another structure is another key
    other = search.newton_source(ia.Structure((2, 1)))
    assert C._key(other, C.compiler())[0] != C._key(fn, C.compiler())[0]


@pytest.mark.skipif(C.compiler() is None, reason="needs a C compiler")
def test_a_large_source_is_compiled_at_O0_and_answers_the_same(cache, monkeypatch):
    """Sources over LARGE_SOURCE_CHARS build at -O0 (gcc -O1 took 144 s and 2.1 GB on a 4.1 MB
    payload check, -O0 10.6 s): here the threshold lowered under the square root's source,
    the build's command line has -O0, the library answers as the in-process Function, and the
    rule is in the key (a small source keeps -O1)."""
    fn = C.newton_steps("big_newton", _square_root(), 6)
    src = C._source(fn)
    assert C.cflags(src) == C.CFLAGS and "-O1" in C.CFLAGS
    seen, popen = [], C.subprocess.Popen

    def spy(cmd, *a, **k):
        seen.append(" ".join(cmd))
        return popen(cmd, *a, **k)

    monkeypatch.setattr(C, "LARGE_SOURCE_CHARS", len(src) - 1)
    monkeypatch.setattr(C.subprocess, "Popen", spy)
    assert C.cflags(src) == C.LARGE_CFLAGS and "-O0" in C.LARGE_CFLAGS
    built = C.compiled(fn, "wait")
    assert built.path == "compiled C"
    assert any(" -O0 " in c and "big_newton" in c for c in seen), seen
    x, _ = built([2.0, 2.0], [4.0, 9.0])
    np.testing.assert_allclose(np.asarray(x).ravel(), [2.0, 3.0], rtol=0, atol=1e-14)
    assert "-O0" in C._FLAGS_RULE and "-O1" in C._FLAGS_RULE


def test_background_mode_answers_in_process_until_the_library_is_ready(cache):
    fn = C.newton_steps("bg_newton", _square_root(), 4)
    c = C.compiled(fn, "background")
    first = c.path  # the build runs in a thread: in-process now (or, on a fast machine, C)
    assert first in ("in-process", "compiled C")
    assert c.wait().path == "compiled C"
    np.testing.assert_allclose(np.asarray(c([3.0, 3.0], [9.0, 9.0])[0]).ravel(), 3.0,
                               atol=1e-6)


def test_no_compiler_is_a_notice_and_the_same_answers(cache, monkeypatch, capsys):
    """The compiler hidden: in-process evaluation, one line on stderr, no error, no build."""
    monkeypatch.setattr(C, "compiler", lambda: None)
    fn = C.newton_steps("hidden_newton", _square_root(), 6)
    c = C.compiled(fn, "wait")
    C.compiled(fn, "wait")
    err = capsys.readouterr().err
    assert c.path == "in-process" and err.count("no C compiler") == 1 and err.count("\n") == 1
    assert not cache.exists()
    search.newton_function.cache_clear()
    try:
        r = ia.solve_pose(ia.Robot(), PAPER_TARGET_M, ARTICLE_LOAD_N)
    finally:
        search.newton_function.cache_clear()
    assert r.ok and "in-process" in r.solver.name
    assert r.min_pressure_kPa == pytest.approx(37.3604, abs=1e-4)


def test_a_failing_compiler_is_a_notice_not_an_error(cache, monkeypatch, capsys):
    monkeypatch.setenv("CC", "false")
    fn = C.newton_steps("broken_newton", _square_root(), 3)
    c = C.compiled(fn, "wait")
    assert c.path == "in-process" and "failed" in capsys.readouterr().err
    assert not list(cache.glob("*.so"))


@pytest.mark.skipif(C.compiler() is None, reason="needs a C compiler")
def test_a_build_with_an_absolute_compiler_and_a_bare_path_lands(cache, monkeypatch, tmp_path,
                                                                 capsys):
    """CC given by its path and a PATH without the system's tools: the build script's rm, mv
    and cat are found after the user's PATH (every build had failed half done, its folder and
    lock left)."""
    monkeypatch.setenv("CC", C.compiler())
    monkeypatch.setenv("PATH", str(tmp_path))
    c = C.compiled(C.newton_steps("bare_path_newton", _square_root(), 3), "wait")
    assert c.path == "compiled C", capsys.readouterr().err
    assert not list(cache.glob(".build-*")) and not list(cache.glob(".lock-*"))
    np.testing.assert_allclose(np.asarray(c([3.0], [9.0])[0]).ravel(), 3.0, atol=1e-6)


def test_a_full_disk_while_the_source_is_written_leaves_nothing_and_names_the_folder(
        cache, monkeypatch, capsys):
    """The generated C could not be written (a full disk): the notice names the cache folder
    and the build folder goes with its partial source (it had stayed an hour, the lock
    released), the answers in-process."""
    real = Path.write_text

    def full(self, text, *a, **kw):
        if self.suffix == ".c" and self.parent.name.startswith(".build-"):
            real(self, text[: len(text) // 2], *a, **kw)  # half written, then the disk is full
            raise OSError(28, "No space left on device")
        return real(self, text, *a, **kw)

    monkeypatch.setattr(Path, "write_text", full)
    c = C.compiled(C.newton_steps("full_newton", _square_root(), 3), "wait")
    err = capsys.readouterr().err
    assert c.path == "in-process" and err.count("\n") == 1, err
    assert f"in {cache} failed (No space left on device)" in err
    assert not list(cache.glob(".build-*")) and not list(cache.glob(".lock-*"))
    np.testing.assert_allclose(np.asarray(c([3.0], [9.0])[0]).ravel(), 3.0, atol=1e-6)


def test_a_compiler_that_fails_with_several_lines_is_a_one_line_notice(cache, monkeypatch,
                                                                        capsys, tmp_path):
    """The compiler's stderr went into the notice as it was: three lines of it made a
    three-line notice. Its words are kept, on one line."""
    cc = tmp_path / "cc3"
    cc.write_text("#!/bin/sh\necho \"$*\" | grep -q -- --version && { echo fake 1; exit 0; }\n"
                  "printf 'first line\\nsecond line\\nthird line\\n' >&2\nexit 1\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    c = C.compiled(C.newton_steps("lines_newton", _square_root(), 3), "wait")
    err = capsys.readouterr().err
    assert c.path == "in-process" and err.count("\n") == 1, err
    assert "failed (first line second line third line)" in err


def _in_child(code: str, cache):
    """Run ``code`` in a Python child process on the cache folder ``cache`` (a library that
    crashed its loader would show as the child's death, not this process's); it must exit 0."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "INFLARM_CACHE_DIR": str(cache)},
                         cwd=Path(__file__).parents[1])
    assert run.returncode == 0, run.stderr[-300:]
    return run


def _own_library(cache):
    """A library built here (wait mode) and its path."""
    fn = C.newton_steps("digest_newton", _square_root(), 6)
    assert C.compiled(fn, "wait").path == "compiled C"
    (so,) = cache.glob("digest_newton-*.so")
    return fn, so


def test_a_build_records_the_librarys_digest_and_a_changed_library_is_never_loaded(
        cache, capsys):
    """A library whose code was damaged after it was built (one flipped byte of its code) was
    loaded and crashed the process (SIGSEGV) on every run; one copied over another key's
    answered with the wrong shapes. Each library's SHA-256 is now kept next to it, and a
    library that no longer matches is removed, with a notice, and built again. The load runs
    in a child process, whose death would show."""
    import hashlib

    fn, so = _own_library(cache)
    mark = so.with_suffix(".sha256")
    assert mark.read_text()[:64] == hashlib.sha256(so.read_bytes()).hexdigest()
    other = cache.parent / "other"
    other.mkdir()
    bad = other / so.name
    data = bytearray(so.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    (other / mark.name).write_text(mark.read_text())
    code = ("from inflarm_opt.core import compiled as C\n"
            "from tests.test_compiled import _square_root\n"
            "fn = C.newton_steps('digest_newton', _square_root(), 6)\n"
            "key, _ = C._key(fn, C.compiler())\n"
            "print(C._load(key, 'digest_newton', C.cache_dir() / f'{key}.so'))\n"
            "c = C.compiled(fn, 'wait')\n"
            "print(c.path, c([2.0, 2.0], [4.0, 9.0])[0])\n")
    run = _in_child(code, other)
    out = run.stdout.splitlines()
    assert out[0] == "None" and "cannot load" in run.stderr and run.stderr.count("\n") == 1
    assert out[1] == "compiled C [2, 3]"  # the DM printed: sqrt of 4 and 9
    assert bad.exists() and (other / mark.name).read_text()[:64] == \
        hashlib.sha256(bad.read_bytes()).hexdigest()  # built again, with its own digest


def test_a_library_without_a_digest_gets_one_at_its_first_load(cache):
    fn, so = _own_library(cache)
    mark = so.with_suffix(".sha256")
    mark.unlink()
    key, _ = C._key(fn, C.compiler())
    C._BUILT.clear()
    assert C._load(key, "digest_newton", so) is not None
    import hashlib
    assert mark.read_text()[:64] == hashlib.sha256(so.read_bytes()).hexdigest()


def test_the_cache_removes_only_its_own_files(cache):
    """Eviction and the build-folder sweep removed every old ``*.so`` and ``.build-*`` in the
    folder: a cache pointed at a folder shared with other software deleted its libraries.
    Only the cache's own names are removed now."""
    import time

    _own_library(cache)
    old = time.time() - 40 * 86400
    foreign = [cache / "libmyplugin.so", cache / "plugin-1234.so", cache / "notes.txt"]
    for f in foreign:
        f.write_text("x")
        os.utime(f, (old, old))
    keep = cache / ".build-keepme"
    keep.mkdir()
    stale = Path(__import__("tempfile").mkdtemp(dir=cache, prefix=".build-"))
    for d in (keep, stale):
        os.utime(d, (old, old))
    ours = cache / f"old_newton-{'a' * 20}.so"
    ours.write_text("x")
    ours.with_suffix(".sha256").write_text("0" * 64)
    os.utime(ours, (old, old))
    C._sweep(cache)
    assert C._evict(cache, "none") == [ours]
    assert not ours.exists() and not ours.with_suffix(".sha256").exists()
    assert all(f.exists() for f in foreign) and keep.is_dir() and not stale.exists()


def test_compiling_can_be_switched_off(cache, monkeypatch):
    monkeypatch.setenv("INFLARM_COMPILE", "off")
    assert C.mode() == "off"
    assert C.compiled(C.newton_steps("off_newton", _square_root(), 3)).path == "in-process"
    assert not cache.exists()


def test_a_damaged_library_in_the_cache_is_a_notice_rebuilt_not_an_error(cache, capsys):
    """A library that will not load (a truncated or foreign file under the right name): one
    notice, the in-process answer, the file removed and built again."""
    fn = C.newton_steps("damaged_newton", _square_root(), 6)
    key, _ = C._key(fn, C.compiler())
    cache.mkdir(parents=True)
    (cache / f"{key}.so").write_text("not a library\n")
    c = C.compiled(fn, "wait")
    err = capsys.readouterr().err
    assert err.count("cannot load") == 1 and err.count("\n") == 1
    assert c.path == "compiled C"  # removed, then built again (wait mode)
    np.testing.assert_allclose(np.asarray(c([2.0, 2.0], [4.0, 9.0])[0]).ravel(), [2.0, 3.0],
                               atol=1e-12)


@pytest.mark.skipif(C.compiler() is None, reason="needs a C compiler")
def test_a_build_evicts_the_libraries_no_run_has_used_and_a_load_marks_its_use(cache,
                                                                               monkeypatch):
    """The cache kept every source version's libraries (1,117 files, 254 MB after many
    versions): a build now removes those unused for EVICT_UNUSED_S, then the least recently
    used past CACHE_LIMIT_BYTES, never one used within the last hour or loaded here."""
    fn = C.newton_steps("evict_newton", _square_root(), 6)
    lib = C.compiled(fn, "wait")
    other = C.newton_steps("evict_other_newton", _square_root(), 7)
    assert C.compiled(other, "wait").path == "compiled C"
    built, built_other = (next(cache.glob(f"{n}-*.so")) for n in ("evict_newton",
                                                                  "evict_other_newton"))
    now = __import__("time").time()
    day = 86400.0

    def fake(name, age_days, size):
        so = cache / f"{name}-{'0' * 20}.so"
        so.write_bytes(b"\0" * size)
        os.utime(so, (now - age_days * day, now - age_days * day))
        return so

    old, month = fake("old_newton", 31, 1000), fake("month_newton", 29, 1000)
    lru = [fake(f"lru{i}_newton", 10 - i, 4000) for i in range(4)]  # lru0 least recent
    recent = fake("recent_newton", 0.01, 4000)
    os.utime(built, (now - 40 * day, now - 40 * day))  # loaded by this process: kept
    ours = built.stat().st_size + built_other.stat().st_size
    monkeypatch.setattr(C, "CACHE_LIMIT_BYTES", ours + 12_500)
    # before the change nothing was ever removed; the next build evicts (a background one:
    # it starts holding the module's lock, which the eviction must not take again)
    third = C.newton_steps("evict_third_newton", _square_root(), 8)
    assert C.compiled(third, "background").wait().path == "compiled C"
    left = {p.name.split("-")[0] for p in cache.glob("*.so")}
    # the month-old one goes by its age; then, least recently used first, month (29 days),
    # lru0 and lru1 (10, 9 days) until the others' 21,000 bytes are 12,000; the one used
    # minutes ago and those this process loaded stay whatever their age
    assert left == {"evict_newton", "evict_other_newton", "evict_third_newton", "lru2_newton",
                    "lru3_newton", "recent_newton"}, left
    assert not old.exists() and not month.exists() and not lru[1].exists() and recent.exists()
    # with room to spare only the age counts
    monkeypatch.setattr(C, "CACHE_LIMIT_BYTES", 10**9)
    stale = fake("stale_newton", 30.5, 10)
    assert C._evict(cache, "none") == [stale] and lru[2].exists()
    # a load marks the library used (once an hour at most): a new process loading it
    monkeypatch.setattr(C, "_BUILT", {})
    assert C.compiled(fn, "wait").path == "compiled C" and lib.path == "compiled C"
    assert now - built.stat().st_mtime < 60
    mark = built.stat().st_mtime
    monkeypatch.setattr(C, "_BUILT", {})
    C.compiled(fn, "wait")
    assert built.stat().st_mtime == mark  # touched within the hour: not again


def test_a_library_evicted_between_finding_and_loading_it_is_built_again(cache, capsys):
    fn = C.newton_steps("vanished_newton", _square_root(), 6)
    key, _ = C._key(fn, C.compiler() or "cc")
    assert C._load(key, "vanished_newton", cache / f"{key}.so") is None
    assert "cannot load" not in capsys.readouterr().err and key not in C._UNLOADABLE


def test_a_library_cut_short_is_removed_not_loaded(cache, capsys):
    """A real library truncated (a full disk, a partial copy) killed the process with SIGBUS
    when loaded, on every later run: it is now found short before loading, removed and built
    again, with one notice. The check runs in a child process, whose death would show."""

    fn = C.newton_steps("truncated_newton", _square_root(), 6)
    assert C.compiled(fn, "wait").path == "compiled C"
    (built,) = cache.glob("*.so")  # loaded here: its copy, cut, goes to another cache
    assert C._intact(built)
    other = cache.parent / "other"
    other.mkdir()
    so = other / built.name
    so.write_bytes(built.read_bytes()[: built.stat().st_size // 3])
    assert not C._intact(so)
    code = ("import numpy as np\nfrom inflarm_opt.core import compiled as C\n"
            "from tests.test_compiled import _square_root\n"
            "c = C.compiled(C.newton_steps('truncated_newton', _square_root(), 6), 'off')\n"
            "key, _ = C._key(c.source_function, C.compiler())\n"
            "print(C._load(key, 'truncated_newton', C.cache_dir() / f'{key}.so'))\n")
    run = _in_child(code, other)
    assert run.stdout.strip() == "None" and "cannot load" in run.stderr
    assert not so.exists()


def test_forward_statics_says_which_path_solved_it(cache, monkeypatch):
    """simulate's solver info names the compiled or the in-process Newton, and the two give
    the same equilibrium."""
    from inflarm_opt.forward import problem as fwd

    robot, qm = ia.Robot(), [0.3, 0.5, 1.0]
    fwd._newton.cache_clear()
    monkeypatch.setenv("INFLARM_COMPILE", "wait")
    try:
        a = ia.simulate(robot, qm, ARTICLE_LOAD_N)
        fwd._newton.cache_clear()
        monkeypatch.setenv("INFLARM_COMPILE", "off")
        b = ia.simulate(robot, qm, ARTICLE_LOAD_N)
    finally:
        fwd._newton.cache_clear()
    assert a.ok and a.solver.name == "newton (compiled C)"
    assert b.ok and b.solver.name == "newton (in-process)"
    assert a.solver.return_status.startswith("converged")
    assert a.to_dict()["solver"]["name"] == a.solver.name
    np.testing.assert_allclose(a.spring_angles_rad, b.spring_angles_rad, rtol=0, atol=1e-12)


def test_an_unknown_compile_mode_is_a_notice_and_the_default(cache, monkeypatch, capsys):
    monkeypatch.setenv("INFLARM_COMPILE", "sometimes")
    assert C.mode() == "background" and C.mode() == "background"
    err = capsys.readouterr().err
    assert err.count("INFLARM_COMPILE='sometimes'") == 1 and err.count("\n") == 1


def _same(a, b):
    assert a.status == b.status, (a.message, b.message)
    if not a.ok:
        return
    np.testing.assert_allclose(a.motor_angles_rad, b.motor_angles_rad, rtol=0, atol=SAME_ANSWER)
    np.testing.assert_allclose(a.spring_angles_rad, b.spring_angles_rad, rtol=0,
                               atol=SAME_ANSWER)
    assert abs(a.min_pressure_kPa - b.min_pressure_kPa) <= SAME_ANSWER
    assert a.pressure_kPa == pytest.approx(b.pressure_kPa, abs=SAME_ANSWER)


def test_the_fast_path_gives_the_ipopt_paths_answers_on_the_shipped_pose():
    task = ia.load_task(PAPER_POSE_FILE)
    s = task.spec
    fast = ia.solve_pose(task.robot, s.target_m, s.load_N, s.safety_factor)
    ref = ia.solve_pose(task.robot, s.target_m, s.load_N, s.safety_factor, method="nlp")
    _same(fast, ref)
    assert "ipopt" not in fast.solver.name and "ipopt" in ref.solver.name
    q = task.robot.structure.assemble(fast.motor_angles_rad, fast.spring_angles_rad)
    near = np.asarray(s.target_m) + [0.01, 0, 0]
    warm = ia.solve_pose(task.robot, near, s.load_N, initial_guess=q)
    warm_ref = ia.solve_pose(task.robot, near, s.load_N, initial_guess=q, method="nlp")
    _same(warm, warm_ref)
    assert warm.solver.name.startswith("newton (") and warm_ref.solver.name == "ipopt"


@pytest.mark.tier3
def test_the_fast_path_gives_the_ipopt_paths_answers_on_200_random_tasks():
    robot = ia.Robot()
    rng = np.random.default_rng(13)
    for target, load in random_pose_tasks(robot, rng, 200, load_scale_N=10.0):
        _same(ia.solve_pose(robot, target, load), ia.solve_pose(robot, target, load,
                                                                method="nlp"))


def test_an_unknown_method_is_bad_input():
    with pytest.raises(ia.TaskError, match="method"):
        ia.solve_pose(ia.Robot(), PAPER_TARGET_M, ARTICLE_LOAD_N, method="fast")


@pytest.mark.tier3
def test_a_build_outlives_the_short_run_that_started_it(tmp_path):
    """A run shorter than the compile exits at once; the compiler, in its own session, still
    lands the library, and nothing half-built is left in the cache."""
    import os
    import subprocess
    import sys
    import time

    if C.compiler() is None:
        pytest.skip("no C compiler")
    cache = tmp_path / "cache"
    code = ("import casadi as ca\nfrom inflarm_opt.core import compiled as C\n"
            "x, p = ca.SX.sym('x', 2), ca.SX.sym('p', 2)\n"
            "f = C.newton_steps('outlive_newton', ca.Function('g', [x, p], [x * x - p]), 6)\n"
            "print(C.compiled(f, 'background').path)\n")
    env = {**os.environ, "INFLARM_CACHE_DIR": str(cache)}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == "in-process", run.stderr
    deadline = time.time() + 120
    while time.time() < deadline and not list(cache.glob("outlive_newton-*.so")):
        time.sleep(0.2)
    assert len(list(cache.glob("outlive_newton-*.so"))) == 1
    deadline = time.time() + 30
    while time.time() < deadline and list(cache.glob(".build-*")):
        time.sleep(0.2)
    assert not list(cache.glob(".build-*"))


def test_the_fast_path_gives_the_ipopt_paths_answers_on_the_shipped_trajectory():
    from inflarm_opt.trajectory.task import resample_polyline

    from .reference import PAPER_TRAJECTORY_FILE

    task = ia.load_task(PAPER_TRAJECTORY_FILE)
    s = task.spec
    for targets, loads in ((s.targets_m, s.loads_N),
                           (resample_polyline(s.waypoints_m, 60), s.loads_N[0])):
        fast = ia.solve_trajectory(task.robot, targets, loads, s.safety_factor)
        ref = ia.solve_trajectory(task.robot, targets, loads, s.safety_factor, method="nlp")
        assert fast.ok and ref.ok
        assert fast.solver.name.startswith("newton (") and ref.solver.name == "ipopt"
        np.testing.assert_allclose(fast.motor_angles_rad, ref.motor_angles_rad, rtol=0,
                                   atol=SAME_ANSWER)
        np.testing.assert_allclose(fast.spring_angles_rad, ref.spring_angles_rad, rtol=0,
                                   atol=SAME_ANSWER)
        assert abs(fast.pressure_kPa - ref.pressure_kPa) <= SAME_ANSWER
        assert abs(fast.min_pressure_kPa - ref.min_pressure_kPa) <= SAME_ANSWER


def test_the_solver_info_names_the_path_of_the_reported_numbers():
    """method="nlp" keeps IPOPT for a trajectory's diagnosis without the motor limits too;
    a pose that fails with only unstable roots of the search names the search, not IPOPT."""
    from inflarm_opt.model import kinematics as kin

    robot = ia.Robot(motor_limits_rad=((-1.0, 1.0), (-0.2, 1.0), (-1.5, 1.5)))
    path = kin.forward_kinematics(np.linspace([0.2, 0.5, 1.0], [0.2, 1.3, 1.0], 20),
                                  kin.rigid_dh(robot))
    r = ia.solve_trajectory(robot, path, [0.0, 0.0, -15.0], method="nlp")
    assert r.status == "joint_limits" and r.solver.name == "ipopt"
    u = ia.solve_pose(ia.Robot(), [0.0, 0.0, 1.1], [0.0, 0.0, -300.0])
    assert u.status == "unstable_equilibrium"
    assert u.solver.name.startswith("newton search")
    assert u.solver.return_status == ia.pose.solve.SEARCH_STATUS


def test_runs_started_together_build_each_library_once(tmp_path):
    """Three processes started at once on an empty cache (a map's workers, parallel runs):
    one compiler run per library (a lock in the cache), every process ends on the compiled
    library, and no lock or build folder is left. Before, each process compiled its own copy:
    twelve compilers of the same few libraries on two cores."""
    import os
    import subprocess
    import sys

    gcc = C.compiler()
    if gcc is None:
        pytest.skip("no C compiler")
    cache, log = tmp_path / "cache", tmp_path / "cc.log"
    cc = tmp_path / "countingcc"
    cc.write_text(f"#!/bin/sh\ncase \"$*\" in *--version*) ;; *) echo run >> {log};; esac\n"
                  f"exec {gcc} \"$@\"\n")
    cc.chmod(0o755)
    code = ("import casadi as ca\nfrom inflarm_opt.core import compiled as C\n"
            "x, p = ca.SX.sym('x', 2), ca.SX.sym('p', 2)\n"
            "f = C.newton_steps('once_newton', ca.Function('g', [x, p], [x * x - p]), 6)\n"
            "print(C.compiled(f, 'background').wait().path)\n")
    env = {**os.environ, "INFLARM_CACHE_DIR": str(cache), "CC": str(cc)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [o.strip() for o, _ in outs] == ["compiled C"] * 3, outs
    assert log.read_text().count("run") == 1
    assert len(list(cache.glob("once_newton-*.so"))) == 1
    assert not list(cache.glob(".lock-*")) and not list(cache.glob(".build-*"))


def test_a_lock_left_by_a_dead_build_is_taken_over(cache):
    import subprocess

    if C.compiler() is None:
        pytest.skip("no C compiler")
    fn = C.newton_steps("stale_newton", _square_root(), 4)
    key, _ = C._key(fn, C.compiler())
    cache.mkdir(parents=True, exist_ok=True)
    dead = subprocess.Popen(["true"])
    dead.wait()
    C._lock(cache, key).write_text(f"{dead.pid}\n")  # its process is gone
    assert C.compiled(fn, "wait").path == "compiled C"
    assert not C._lock(cache, key).exists()
    live = subprocess.Popen(["sleep", "30"])
    try:  # a live build's lock: this process does not build a second copy
        C._lock(cache, "other-key").write_text(f"{live.pid}\n")
        assert not C._claim(cache, "other-key")
    finally:
        live.kill()
        live.wait()
    assert C._claim(cache, "other-key")  # its process ended: taken over


def test_a_lock_of_no_build_is_taken_over_after_its_grace(tmp_path):
    """A lock holding no pid (a run killed between making and writing it), or the pid of a
    live process that is no build of the library (PID 1: a pid reused after a reboot), had
    blocked a waiting run for 10 minutes and kept background runs in-process for an hour."""
    import subprocess
    import time

    old = time.time() - 2 * C.LOCK_GRACE_S
    empty, reused = tmp_path / ".lock-lib_a-0123", tmp_path / ".lock-lib_b-0123"
    empty.write_text("")
    reused.write_text("1\n")
    assert not C._stale(empty) and not C._stale(reused)  # young: trusted
    for lock in (empty, reused):
        os.utime(lock, (old, old))
        assert C._stale(lock)
    build = subprocess.Popen(["/bin/sh", "-c", "sleep 30; : lib_c-0123"])  # a live build
    # names its key in its command line (once exec'd: /proc shows an empty one before)
    cmdline = Path(f"/proc/{build.pid}/cmdline")
    t0 = time.time()
    while cmdline.exists() and b"lib_c" not in cmdline.read_bytes() and time.time() - t0 < 10:
        time.sleep(0.01)
    try:
        mine = tmp_path / ".lock-lib_c-0123"
        mine.write_text(f"{build.pid}\n")
        os.utime(mine, (old, old))
        assert not C._stale(mine)
    finally:
        build.kill()
        build.wait()
    assert C._stale(mine)
