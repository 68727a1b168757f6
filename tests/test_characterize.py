"""Link characterization (issue 6): Table 3 identities, the beam law inverted, the fit on
synthetic bench data with known truth, the CLI and its robot file (set-up file errors:
test_bad_input.py)."""

import json
import math

import numpy as np
import pytest

from inflarm_opt.characterization import synthetic as GEN
from inflarm_opt.characterization.cli import run_setup
from inflarm_opt.characterization.fit import (
    BenchSetup,
    CharacterizationError,
    TableRow,
    characterize,
    characterize_table,
    fit_line,
    fit_pressure,
    to_angle_torque,
)
from inflarm_opt.characterization.task import load_setup
from inflarm_opt.cli import main
from inflarm_opt.core.tasks import load_robot_file
from inflarm_opt.model import link

from .reference import (
    ARTICLE_BENCH_GEOMETRY,
    ARTICLE_E_MPA,
    ARTICLE_K_BAR,
    ARTICLE_LINK,
    ARTICLE_PROBE_DISTANCE_M,
    ATOL_ROUNDED_2DP,
    ATOL_TABLE3_NM,
    BENCH_SYNTHETIC_CSV,
    BENCH_SYNTHETIC_FILE,
    CHARACTERIZE_TABLE_HEAD,
    PAPER_CHARACTERIZATION_FILE,
    PAPER_POSE_FILE,
    TABLE3_K,
    TABLE3_M_W,
    TABLE3_PRESSURES_KPA,
)

pytestmark = pytest.mark.tier1

RTOL_E_ARTICLE = 0.05
RTOL_K_SYNTHETIC = RTOL_MMAX_SYNTHETIC = 0.02
SIGMA_BOUND = 3.0  # a single estimate lies within 3 reported sigma_k (p ~ 0.997)
RTOL_ROUND_TRIP = 1e-12
RTOL_STIFFNESS_IN_EFFECT = 1e-9

SYNTHETIC = BENCH_SYNTHETIC_FILE
PAPER = PAPER_CHARACTERIZATION_FILE
GEOMETRY = ARTICLE_BENCH_GEOMETRY


@pytest.fixture(scope="module")
def synthetic():
    return run_setup(load_setup(SYNTHETIC))


@pytest.fixture(scope="module")
def paper():
    return run_setup(load_setup(PAPER))


# --- (a) identities and hand-checked values -------------------------------------------------

def test_wrinkling_moment_reproduces_table3():
    s = BenchSetup()
    for p, M_w in zip(TABLE3_PRESSURES_KPA, TABLE3_M_W):
        assert s.wrinkling_moment_Nm(p) == pytest.approx(M_w, abs=ATOL_TABLE3_NM)


def test_k_bar_of_the_article(paper):
    assert paper.k_bar_Nm_per_rad == pytest.approx(ARTICLE_K_BAR, abs=ATOL_ROUNDED_2DP)
    assert paper.k_bar_Nm_per_rad == pytest.approx(np.mean(TABLE3_K), rel=1e-15)
    assert paper.status == "reference"
    assert [e.M_w_Nm for e in paper.pressures] == pytest.approx(TABLE3_M_W, abs=ATOL_TABLE3_NM)
    assert paper.pressures[-1].M_max_Nm is None  # Table 3: n/a at 60 kPa
    assert paper.pressures[0].n_linear is None  # no bench points behind a published table


@pytest.mark.parametrize("p_kPa", TABLE3_PRESSURES_KPA)
def test_young_modulus_within_5pc_of_article(paper, p_kPa):
    lo, hi = ARTICLE_E_MPA[0] * (1 - RTOL_E_ARTICLE), ARTICLE_E_MPA[1] * (1 + RTOL_E_ARTICLE)
    E = next(e.E_MPa for e in paper.pressures if e.pressure_kPa == p_kPa)
    assert lo <= E <= hi
    assert E == pytest.approx(BenchSetup().young_modulus_MPa(ARTICLE_K_BAR, p_kPa), rel=1e-4)


def test_young_modulus_inverts_the_beam_law():
    for p_Pa in (0.0, 10e3, 35e3, 60e3):
        for nu in (0.0, 0.3, 0.5):
            E = link.young_modulus_from_stiffness(ARTICLE_K_BAR, p_Pa, poisson_ratio=nu,
                                                  **GEOMETRY)
            k = link.probe_stiffness(E, p_Pa, poisson_ratio=nu, **GEOMETRY)
            assert k == pytest.approx(ARTICLE_K_BAR, rel=RTOL_ROUND_TRIP)


def test_young_modulus_hand_value_without_pressure():
    # p = 0: v/F = h^3/(3 E I) + h/(j G S), so E = (h^3/(3I) + 2 (1 + nu) h/(j S)) / c
    r, t, l1 = (ARTICLE_LINK[k] for k in ("radius_m", "wall_thickness_m", "hinge_offset_m"))
    h, nu = ARTICLE_PROBE_DISTANCE_M, 0.3
    c = (h - l1) ** 2 / ARTICLE_K_BAR
    E = (h**3 / (3 * math.pi * r**3 * t) + 2 * (1 + nu) * h / (0.5 * 2 * math.pi * r * t)) / c
    assert link.young_modulus_from_stiffness(ARTICLE_K_BAR, 0.0, poisson_ratio=nu,
                                             **GEOMETRY) == pytest.approx(E, rel=1e-13)


def test_young_modulus_impossible_when_pressure_alone_is_stiffer():
    with pytest.raises(ValueError, match="pressure alone"):
        link.young_modulus_from_stiffness(1.0, 60e3, poisson_ratio=0.3, **GEOMETRY)


def test_small_angle_relations():
    theta, tau = to_angle_torque([0.047], [10.0], 0.47)
    assert theta[0] == pytest.approx(0.1) and tau[0] == pytest.approx(4.7)


# --- (b) the regression ---------------------------------------------------------------------

@pytest.mark.tier3
def test_fit_line_matches_numpy(rng):
    x = np.linspace(0, 0.1, 30)
    y = 170 * x + 0.2 + rng.normal(0, 0.05, x.size)
    f = fit_line(x, y, through_origin=False)
    coef, cov = np.polyfit(x, y, 1, cov=True)
    assert (f.slope, f.intercept) == pytest.approx(tuple(coef), rel=1e-10)
    assert f.sigma_slope == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-10)
    o = fit_line(x, y, through_origin=True)
    (slope,), res, *_ = np.linalg.lstsq(x[:, None], y, rcond=None)
    assert o.slope == pytest.approx(slope, rel=1e-12) and o.intercept == 0.0
    assert o.sigma_slope == pytest.approx(math.sqrt(res[0] / (x.size - 1) / (x @ x)), rel=1e-10)


def test_fit_line_exact_and_too_few_points():
    f = fit_line([0.01, 0.02, 0.03], [1.7, 3.4, 5.1])
    assert f.slope == pytest.approx(170.0, rel=1e-12) and f.sigma_slope < 1e-10
    with pytest.raises(ValueError, match="at least 3"):
        fit_line([0.01, 0.02], [1.0, 2.0], through_origin=False)


# --- (c) synthetic bench data with known truth -----------------------------------------------

def test_shipped_synthetic_file_is_the_generator_output():
    text = BENCH_SYNTHETIC_CSV.read_text()
    assert text.startswith("# SYNTHETIC")
    assert text == GEN.csv_text(GEN.generate())


@pytest.mark.tier3
def test_fit_recovers_the_known_stiffness_and_saturation(synthetic):
    assert synthetic.status == "fitted"
    assert synthetic.pressures_kPa == tuple(GEN.TRUTH)
    for e in synthetic.pressures:
        k_true, M_max_true, _ = GEN.TRUTH[e.pressure_kPa]
        assert abs(e.k_Nm_per_rad - k_true) <= SIGMA_BOUND * e.sigma_k_Nm_per_rad
        assert e.k_Nm_per_rad == pytest.approx(k_true, rel=RTOL_K_SYNTHETIC)
        if M_max_true is None:
            assert e.M_max_Nm is None and e.n_saturated == 0
        else:
            assert e.M_max_Nm == pytest.approx(M_max_true, rel=RTOL_MMAX_SYNTHETIC)
    assert synthetic.k_bar_Nm_per_rad == pytest.approx(
        np.mean([e.k_Nm_per_rad for e in synthetic.pressures]), rel=1e-15)


@pytest.mark.tier3
def test_sigma_k_is_calibrated():
    """Over repeated synthetic tests, about 68% of the fits lie within 1 sigma_k of the truth."""
    z = []
    for seed in range(100):
        a = np.array(GEN.generate(seed))
        theta, tau = to_angle_torque(a[:, 1], a[:, 2], GEN.SETUP.lever_arm_m)
        c = characterize(GEN.SETUP, a[:, 0], theta, tau)
        z += [(e.k_Nm_per_rad - GEN.TRUTH[e.pressure_kPa][0]) / e.sigma_k_Nm_per_rad
              for e in c.pressures]
    within = np.mean(np.abs(z) < 1)
    assert 0.683 - 0.06 < within < 0.683 + 0.06  # 600 fits: +-0.06 is ~3 binomial std
    assert np.std(z) == pytest.approx(1.0, abs=0.1)


@pytest.mark.tier3
def test_angle_torque_csv_gives_the_same_result(synthetic, tmp_path):
    rows = ["pressure_kPa,angle_rad,torque_Nm"]
    for e in synthetic.pressures:
        rows += [f"{e.pressure_kPa!r},{float(t)!r},{float(m)!r}"
                 for t, m in zip(e.angle_rad, e.torque_Nm)]
    (tmp_path / "pts.csv").write_text("# converted\n" + "\n".join(rows) + "\n")
    setup = SYNTHETIC.read_text().replace("bench_synthetic.csv", "pts.csv")
    (tmp_path / "s.yaml").write_text(setup)
    c = run_setup(load_setup(tmp_path / "s.yaml"))
    for a, b in zip(c.pressures, synthetic.pressures):
        assert a.k_Nm_per_rad == pytest.approx(b.k_Nm_per_rad, rel=1e-12)
        assert a.sigma_k_Nm_per_rad == pytest.approx(b.sigma_k_Nm_per_rad, rel=1e-9)


def test_fit_with_intercept_finds_a_force_offset():
    theta = np.linspace(0, 0.02, 20)
    tau = 180 * theta + 0.3
    s = BenchSetup(fit="intercept")
    e = characterize(s, np.full(theta.size, 10.0), theta, tau).pressures[0]
    assert e.k_Nm_per_rad == pytest.approx(180, rel=1e-10)
    assert e.intercept_Nm == pytest.approx(0.3, rel=1e-9)


def test_table_characterization_without_points():
    rows = [TableRow(10.0, 180.0, 2.0, 5.0), TableRow(30.0, 170.0, 3.0, None)]
    c = characterize_table(BenchSetup(), rows)
    assert c.k_bar_Nm_per_rad == pytest.approx(175.0)
    assert c.k_std_Nm_per_rad == pytest.approx(math.sqrt(50.0))


# --- the CLI and the robot file -------------------------------------------------------------

@pytest.mark.tier3
def test_cli_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["characterize", str(SYNTHETIC), "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "k_bar = " in text and "sigma_k" in text and "nu = 0.3" in text
    d = json.loads(out.read_text())
    assert d["status"] == "fitted"
    assert d["k_bar_Nm_per_rad"] == pytest.approx(np.mean([e["k_Nm_per_rad"]
                                                           for e in d["pressures"]]))
    keys = {"pressure_kPa", "k_Nm_per_rad", "sigma_k_Nm_per_rad", "M_max_Nm", "M_w_Nm", "E_MPa"}
    assert all(keys <= set(e) for e in d["pressures"])
    assert d["pressures"][-1]["M_max_Nm"] is None
    assert d["assumptions"]["poisson_ratio"] == 0.3
    assert d["assumptions"]["shear_coefficient"] == 0.5
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.tier3
def test_cli_json_to_stdout_for_the_paper_table(capsys):
    assert main(["characterize", str(PAPER), "--json", "-"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "reference" and "Table 3" in d["description"]
    assert d["k_bar_Nm_per_rad"] == pytest.approx(ARTICLE_K_BAR, abs=ATOL_ROUNDED_2DP)


@pytest.mark.tier3
def test_robot_file_solves_the_paper_pose(synthetic, tmp_path):
    robot_path, out = tmp_path / "robot.yaml", tmp_path / "pose.json"
    assert main(["characterize", str(SYNTHETIC), "--robot", str(robot_path)]) == 0
    robot = load_robot_file(robot_path)
    k_bar = synthetic.k_bar_Nm_per_rad
    assert robot.params.k == pytest.approx((k_bar,) * 4, rel=1e-15)  # the table's mean
    assert robot.tested_pressures_kPa == synthetic.pressures_kPa
    table = robot.links[0].stiffness_table  # the per-pressure k and sigma_k, kept
    assert table.pressure_kPa == synthetic.pressures_kPa
    assert [k for k, _ in table.k_Nm_per_rad] == [e.k_Nm_per_rad for e in synthetic.pressures]
    assert table.sigma_k_Nm_per_rad == tuple(e.sigma_k_Nm_per_rad for e in synthetic.pressures)
    assert "spring_stiffness_Nm_per_rad: " in robot_path.read_text()  # k_bar offered too
    assert main(["solve", str(PAPER_POSE_FILE), "--robot", str(robot_path),
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    q, tau = np.array(d["spring_angles_rad"]), np.array(d["spring_torques_Nm"])
    assert d["status"] == "solved"
    k_op = robot.at_pressure(d["operating_pressure_kPa"]).params.k  # the springs at k(p_op)
    assert tau / q == pytest.approx(k_op, rel=RTOL_STIFFNESS_IN_EFFECT)


@pytest.mark.tier3
def test_one_tested_pressure_writes_a_robot_with_its_k_over_the_default_range(tmp_path):
    """One pressure (45 kPa, k = 170 Nm/rad) and no pressure_range_kPa: the robot file holds
    that k over 10-60 kPa (the default range, which contains it); at 80 kPa the range widens to
    10-80 kPa. It had been exit 2 after the fit, nothing written."""
    theta = np.linspace(0.004, 0.04, 8)
    for p, lo_hi in ((45.0, (10.0, 60.0)), (80.0, (10.0, 80.0))):
        (tmp_path / "b.csv").write_text("pressure_kPa,angle_rad,torque_Nm\n" + "".join(
            f"{p},{float(t)!r},{float(170 * t)!r}\n" for t in theta))
        task = tmp_path / "s.yaml"
        task.write_text("data_csv: b.csv\nprobe_distance_m: 0.5\nhinge_offset_m: 0.03\n"
                        "radius_m: 0.055\nwall_thickness_m: 0.0005\n")
        robot_path, out = tmp_path / "robot.yaml", tmp_path / "c.json"
        assert main(["characterize", str(task), "--robot", str(robot_path),
                     "--json", str(out)]) == 0
        robot = load_robot_file(robot_path)
        assert robot.params.k == pytest.approx((170.0,) * 4, rel=1e-12)
        assert robot.pressure_range_kPa == lo_hi and robot.tested_pressures_kPa == (p,)
        text = robot_path.read_text()
        assert f"One pressure tested ({p:g} kPa)" in text and "stiffness_table by" not in text
        assert json.loads(out.read_text())["k_bar_Nm_per_rad"] == pytest.approx(170.0)


@pytest.mark.tier3
def test_a_fitted_k_out_of_the_robots_bounds_blames_the_data_not_the_range(tmp_path, capsys):
    """k = 1e9 Nm/rad (torque 1e9 x the angle) fits, but no robot holds it: ``--robot`` says so
    naming the bench CSV, writes nothing. It had blamed ``pressure_range_kPa``, which the
    set-up file does not even have."""
    (tmp_path / "b.csv").write_text("pressure_kPa,angle_rad,torque_Nm\n60,1e-9,1\n60,2e-9,2\n")
    (tmp_path / "s.yaml").write_text("data_csv: b.csv\nprobe_distance_m: 0.5\n"
                                     "hinge_offset_m: 0.03\nradius_m: 0.055\n"
                                     "wall_thickness_m: 0.0005\n")
    robot_path = tmp_path / "robot.yaml"
    assert main(["characterize", str(tmp_path / "s.yaml"), "--robot", str(robot_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "b.csv" in err and "fitted stiffness" in err
    assert "pressure_range_kPa" not in err and "1e+07" in err
    assert not robot_path.exists()


@pytest.mark.tier3
def test_every_pressure_of_the_figure_has_its_own_colour(tmp_path):
    """Twelve tested pressures: twelve colours (tab10 had repeated after ten: 5 and 55 kPa
    were both blue), as the README promises."""
    import matplotlib.colors as mcolors

    from inflarm_opt.characterization.plot import plot_characterization

    rows = "".join(f"  - {{pressure_kPa: {p}, k_Nm_per_rad: {150 + p}, sigma_k_Nm_per_rad: 1,"
                   f" M_max_Nm: {0.45 * p}}}\n" for p in range(5, 65, 5))
    (tmp_path / "s.yaml").write_text(CHARACTERIZE_TABLE_HEAD + rows)
    c = run_setup(load_setup(tmp_path / "s.yaml"))
    fig = plot_characterization(c)
    lines = [ln for ln in fig.axes[0].get_legend_handles_labels()[0]
             if " kPa: k = " in ln.get_label()]
    assert len(lines) == 12
    assert len({mcolors.to_hex(ln.get_color()) for ln in lines}) == 12


@pytest.mark.tier3
@pytest.mark.parametrize("way", ["negative", "both"])
def test_the_figure_shows_a_bench_that_pushed_the_other_way(synthetic, way):
    """The fit takes the moment as |tau|, so a bench may push either way; the figure had its
    axes fixed to theta, tau >= 0: all-negative data drew nothing in view, two-sided data
    half of it, the M_w marks off-screen. Every point and every M_w mark is now in view, and
    the negative side's axis mirrors the positive one's."""
    import dataclasses

    import matplotlib.pyplot as plt

    from inflarm_opt.characterization.plot import plot_characterization

    def flipped(e):
        return dataclasses.replace(e, angle_rad=-e.angle_rad, torque_Nm=-e.torque_Nm,
                                   intercept_Nm=-e.intercept_Nm)

    def both(e):
        return dataclasses.replace(e, angle_rad=np.concatenate([e.angle_rad, -e.angle_rad]),
                                   torque_Nm=np.concatenate([e.torque_Nm, -e.torque_Nm]))

    c = dataclasses.replace(synthetic, pressures=tuple(
        (flipped if way == "negative" else both)(e) for e in synthetic.pressures))
    ax = plot_characterization(c).axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for e in c.pressures:
        assert x0 <= e.angle_rad.min() and e.angle_rad.max() <= x1
        assert y0 <= e.torque_Nm.min() and e.torque_Nm.max() <= y1
        for side in ((-1.0,) if way == "negative" else (-1.0, 1.0)):
            theta_w = (side * e.M_w_Nm - e.intercept_Nm) / e.k_Nm_per_rad
            assert x0 <= theta_w <= x1 and y0 <= side * e.M_w_Nm <= y1
    plain = plot_characterization(synthetic).axes[0].get_xlim()
    if way == "negative":
        assert x0 == pytest.approx(-plain[1], rel=1e-12) and 0 <= x1 <= 0.03 * abs(x0)
    else:
        assert x0 == pytest.approx(-x1, rel=1e-12) and x1 == pytest.approx(plain[1], rel=1e-12)
    plt.close("all")


@pytest.mark.parametrize("p", [-20.0, 0.0])
def test_the_api_refuses_a_pressure_that_is_not_positive(p):
    """ia.characterize with a gauge pressure <= 0 says so (it had said "M_w = -8.21 Nm: cannot
    fit" at -20 kPa; the command line's CSV check says the same as this now)."""
    from inflarm_opt.characterization.fit import CharacterizationError

    theta = np.linspace(0.005, 0.03, 6)
    with pytest.raises(CharacterizationError, match="positive") as e:
        characterize(BenchSetup(), np.r_[[40.0] * 6, [p] * 6], np.r_[theta, theta],
                     np.r_[170 * theta, 180 * theta])
    assert e.value.key == "pressure_kPa" and f"got {p:g}" in str(e.value)


@pytest.mark.tier3
def test_no_modulus_is_a_failed_status(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(CHARACTERIZE_TABLE_HEAD
                                     + "  - {pressure_kPa: 60, k_Nm_per_rad: 1,"
                                       " sigma_k_Nm_per_rad: 0.1, M_max_Nm: null}\n")
    out = tmp_path / "out.json"
    assert main(["characterize", str(tmp_path / "s.yaml"), "--json", str(out)]) == 1
    assert "no_young_modulus" in capsys.readouterr().err
    d = json.loads(out.read_text())  # exit 1 keeps the diagnosis
    assert d["status"] == "no_young_modulus" and d["message"] and d["ok"] is False


def test_a_slope_within_its_own_scatter_of_zero_is_refused():
    """Torques with no relation to the angle (N(0.5, 3) Nm) fitted k = 13.3 +- 23.4 Nm/rad and
    were written as a robot: a slope within MIN_SLOPE_SIGMAS of its own sigma is refused,
    naming the pressure; a real spring's scattered data (172.7 Nm/rad, 2 % noise) passes."""
    from inflarm_opt.characterization.fit import MIN_SLOPE_SIGMAS, CharacterizationError

    rng = np.random.default_rng(1)  # (this draw's slope is positive: 17.7 +- 9.2 Nm/rad)
    theta = np.linspace(0.005, 0.1, 12)
    with pytest.raises(CharacterizationError, match="within 3 sigma of zero") as e:
        characterize(BenchSetup(), [20.0] * 12, theta, rng.normal(0.5, 3.0, 12))
    assert e.value.key == "pressure 20 kPa" and MIN_SLOPE_SIGMAS == 3.0
    tau = 172.7 * theta * (1 + 0.02 * rng.standard_normal(12))
    r = characterize(BenchSetup(), [20.0] * 12, theta, tau)
    assert r.pressures[0].k_Nm_per_rad == pytest.approx(172.7, rel=0.03)


@pytest.mark.parametrize("extra, robot, key, words", [
    ("link_length_m: 200\n", False, "link_length_m", "must be between 0.001 and 100 m"),
    ("link_mass_kg: 1.0e9\n", False, "link_mass_kg", "must be a mass between 0 and"),
    ("pressure_range_kPa: [30, 50]\n", True, "pressure_range_kPa",
     "must hold the pressures characterized (10-60 kPa) for --robot, got [30.0, 50.0]"),
])
def test_a_setup_value_the_robot_refuses_names_the_setup_key(tmp_path, capsys, extra, robot,
                                                            key, words):
    """Set-up values the written robot would refuse are named by the set-up file's own keys
    (they had been named length_m, mass_kg and tested_pressures_kPa, keys not in the file, and
    only with --robot: without it a 200 m link passed)."""
    rows = "".join(f"  - {{pressure_kPa: {p}, k_Nm_per_rad: 170, sigma_k_Nm_per_rad: 2,"
                   f" M_max_Nm: null}}\n" for p in (10, 60))
    setup = tmp_path / "s.yaml"
    setup.write_text(extra + CHARACTERIZE_TABLE_HEAD + rows)
    args = ["characterize", str(setup)] + (["--robot", str(tmp_path / "r.yaml")] if robot else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{setup}: {key}: {words}" in err, err
    assert not (tmp_path / "r.yaml").exists()


def test_the_figure_lists_m_max_only_where_a_row_has_one(tmp_path):
    """A table without any M_max draws no saturation line, so the legend has no M_max entry
    (it had listed one); with one row's M_max it has."""
    import matplotlib

    matplotlib.use("Agg")
    from inflarm_opt.characterization.plot import plot_characterization

    def labels(m_max):
        rows = "".join(f"  - {{pressure_kPa: {p}, k_Nm_per_rad: {150 + p}, sigma_k_Nm_per_rad:"
                       f" 1, M_max_Nm: {m_max if p == 20 else 'null'}}}\n" for p in (10, 20))
        (tmp_path / "s.yaml").write_text(CHARACTERIZE_TABLE_HEAD + rows)
        fig = plot_characterization(run_setup(load_setup(tmp_path / "s.yaml")))
        return fig.axes[0].get_legend_handles_labels()[1]

    assert "M_max (mean torque above M_w)" not in labels("null")
    assert "M_max (mean torque above M_w)" in labels(9.0)


def _saturating_bench(extra=()):
    """12 exact points of k = 182.56 at 10 kPa (M_w = 4.105 Nm), 38 saturated at 4.99 Nm."""
    theta = np.r_[0.002 * np.arange(12), np.linspace(0.03, 0.40, 38)]
    tau = np.r_[182.56 * theta[:12], np.full(38, 4.99)]
    for a, t in extra:
        theta, tau = np.r_[theta, a], np.r_[tau, t]
    return theta, tau


@pytest.mark.parametrize("extra", [(0.4, 4.05), (0.4, 4.10), (0.05, 4.08)])
def test_a_saturated_point_under_m_w_stays_out_of_the_linear_range(extra):
    """A saturated point that noise put just under M_w had joined the line fit: at 0.4 rad it
    made k 12.28 +- 5.53 Nm/rad and the pressure was refused, at 0.05 rad k was 170.53 +- 3.09
    (-6.6 %) and written into the robot."""
    s = BenchSetup()
    assert s.wrinkling_moment_Nm(10.0) == pytest.approx(4.105, abs=1e-3)
    e = fit_pressure(s, 10.0, *_saturating_bench([extra]))
    assert e.k_Nm_per_rad == pytest.approx(182.56, rel=1e-9)
    assert e.n_linear == 12 and e.n_saturated == 39
    assert e.M_max_Nm == pytest.approx((38 * 4.99 + extra[1]) / 39, rel=1e-12)


def test_a_constant_torque_is_no_spring_through_the_origin():
    """20 points at 2.0 +- 0.01 Nm over 0.01-0.0385 rad: through the origin that had been
    k = 73.18 +- 5.98 Nm/rad, a robot written."""
    rng = np.random.default_rng(3)
    theta = np.linspace(0.01, 0.0385, 20)
    with pytest.raises(CharacterizationError, match="does not grow with the angle"):
        fit_pressure(BenchSetup(), 20.0, theta, 2.0 + rng.normal(0, 0.01, 20))
    with pytest.raises(CharacterizationError, match="same angle"):  # 5 copies of one point
        fit_pressure(BenchSetup(), 20.0, np.full(5, 0.01), np.full(5, 1.0))
    noisy = fit_pressure(BenchSetup(), 20.0, theta, 180 * theta + rng.normal(0, 0.3, 20))
    assert noisy.k_Nm_per_rad == pytest.approx(180, rel=0.1)  # a real spring, noisy: kept


def test_a_held_weight_torque_is_no_constant_torque():
    """The same noisy spring with the link's weight held at rest (W = 8 Nm, the line W + k
    theta): the relation check had been given the hinge's torques with W, read W as a constant
    torque and refused a 176.3 +- 15.4 Nm/rad spring."""
    rng = np.random.default_rng(1)
    theta = np.linspace(0.01, 0.0385, 20)
    tau = 180 * theta + rng.normal(0, 3.0, 20)
    bare = fit_pressure(BenchSetup(), 60.0, theta, tau)
    held = fit_pressure(BenchSetup(), 60.0, theta, tau + 8.0, weight_torque_Nm=8.0)
    assert held.k_Nm_per_rad == pytest.approx(bare.k_Nm_per_rad, rel=1e-12)
    assert held.sigma_k_Nm_per_rad == pytest.approx(bare.sigma_k_Nm_per_rad, rel=1e-9)
    assert bare.k_Nm_per_rad == pytest.approx(176.3, abs=0.1)
