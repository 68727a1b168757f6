"""``inflarm characterize SETUP.yaml``: bench points (or a published table) to Table 3."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import yaml

from ..core import io
from ..core.cli import EXIT_OK, show, stdout_taken, write_outputs
from ..core.errors import TaskError
from ..core.robot_file import robot_to_dict
from ..model.robot import YOUNG_MODULUS_BOUNDS_MPA, BeamLinkModel, Link
from .fit import (
    REFERENCE,
    Characterization,
    CharacterizationError,
    characterize,
    characterize_table,
    fit_young_modulus,
)
from .task import CharacterizationSetup, load_setup


def register(sub):
    p = sub.add_parser(
        "characterize", help="link stiffness, saturation torque and Young's modulus from bench"
                             " data",
        description="Characterize an inflatable link from cantilever bench data (or a"
                    " published table): per-pressure stiffness k and sigma_k, saturation torque"
                    " M_max, wrinkling moment M_w, the mean k_bar and the Young's modulus E(p).")
    p.add_argument("setup", help="YAML set-up file (data_csv or table, and the bench geometry)")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="PATH.png", help="torque against angle per pressure"
                                                      " (article Figure 9 style)")
    p.add_argument("--robot", metavar="PATH.yaml", help="write a robot file whose links carry"
                                                        " the fitted stiffness: a stiffness"
                                                        " table of k per pressure (one k at a"
                                                        " single pressure; a beam link model"
                                                        " with an E fit)")
    p.set_defaults(func=run)


def run_setup(setup: CharacterizationSetup) -> Characterization:
    """Characterize a parsed set-up; data errors name the CSV (or the set-up file)."""
    try:
        if setup.table is not None:
            c = characterize_table(setup.bench, setup.table, setup.data_source,
                                   setup.description)
        else:
            d = setup.data
            c = characterize(setup.bench, d.pressure_kPa, d.angle_rad, d.torque_Nm,
                             setup.data_source, setup.description, setup.weight_torque_Nm)
    except CharacterizationError as e:
        raise TaskError(e.reason, setup.data_source, e.key) from None
    if setup.link_hinges is None:
        return c
    s = setup.bench
    E, misfit = fit_young_modulus(s, c.pressures_kPa, [e.k_Nm_per_rad for e in c.pressures])
    try:
        model = BeamLinkModel(hinges=setup.link_hinges, young_modulus_MPa=E,
                              poisson_ratio=s.poisson_ratio,
                              shear_coefficient=s.shear_coefficient)
    except TaskError as e:  # named in the set-up's words: the fitted E is the data's
        if e.key != "young_modulus_MPa":
            raise TaskError(e.reason, setup.source, e.key) from None
        lo, hi = YOUNG_MODULUS_BOUNDS_MPA
        raise TaskError(f"the modulus fitted to the k of {setup.data_source}, {E:.4g} MPa, is"
                        f" outside {lo:g}-{hi:g} MPa: no {setup.link_hinges}-hinge beam of this"
                        " tube has that stiffness (check the data's units and the tube's radius"
                        " and wall)", setup.source, "link_model") from None
    return dataclasses.replace(c, link_model=model, link_model_misfit=misfit)


def _opt(v, fmt="8.2f") -> str:
    return f"{'n/a':>8}" if v is None else f"{v:{fmt}}"


def summary(c: Characterization, link_length_m: float = 0.6) -> str:
    s = c.setup
    kind = ("reference values (no fit)" if c.status == REFERENCE
            else f"fit through the {'origin' if s.fit == 'origin' else 'data (with intercept)'}")
    lines = [f"source: {c.source} -- {kind}"]
    if c.description:
        lines.append(f"        {c.description}")
    lines.append("  p [kPa]  k [Nm/rad]  sigma_k  M_max [Nm]  M_w [Nm]   E [MPa]  points"
                 " (<M_w / >=M_w)")
    for e in c.pressures:
        pts = f"{e.n_linear:5d} / {e.n_saturated}" if c.status != REFERENCE else "    -"
        lines.append(f"  {e.pressure_kPa:7.1f}  {e.k_Nm_per_rad:10.2f}  {e.sigma_k_Nm_per_rad:7.2f}"
                     f"    {_opt(e.M_max_Nm)}  {e.M_w_Nm:8.2f}  {e.E_MPa:8.2f}  {pts}")
    std = "" if c.k_std_Nm_per_rad is None else f" (std over pressures {c.k_std_Nm_per_rad:.2f})"
    lo, hi = c.E_range_MPa
    lines += [
        f"k_bar = {c.k_bar_Nm_per_rad:.2f} Nm/rad{std}",
        (f"E = {lo:.1f}-{hi:.1f} MPa from k_bar: eq. 1 at x = l = h = {s.probe_distance_m:g} m,"
         f" thin wall I = pi r^3 t (r = {s.radius_m:g} m, t = {s.wall_thickness_m:g} m),"
         f" j = {s.shear_coefficient:g}, nu = {s.poisson_ratio:g}"),
        (f"small angles: theta = v/(h - l1), tau = F (h - l1), h - l1 = {s.lever_arm_m:g} m;"
         f" M_w: {s.wrinkling_criterion} criterion"),
    ]
    if c.link_model is not None:
        m, p = c.link_model, float(np.mean(c.pressures_kPa))  # the robot's beam pressure
        link = Link(length_m=link_length_m, radius_m=s.radius_m,
                    wall_thickness_m=s.wall_thickness_m, link_model=m)
        x, k = link.hinges_at(p)
        lines += [
            (f"{m.hinges}-hinge link model: E = {m.young_modulus_MPa:.2f} MPa, one for every"
             f" pressure (rms misfit of the probe compliances {100 * c.link_model_misfit:.2f} %)"),
            (f"  at {p:g} kPa, {link_length_m:g} m link: hinges at"
             f" {', '.join(f'{v:.4f}' for v in x)} m, k {', '.join(f'{v:.2f}' for v in k[::2])}"
             " Nm/rad (both planes)")]
    return "\n".join(lines)


def _check_link_model(c: Characterization, setup: CharacterizationSetup) -> None:
    """The fitted E's hinge chain on a link of ``link_length_m``: one that cannot be made
    (a link too short for its shear) is the set-up file's link_model, not the data's."""
    if c.link_model is None:
        return
    s = c.setup
    try:
        Link(length_m=setup.link_length_m, radius_m=s.radius_m,
             wall_thickness_m=s.wall_thickness_m,
             link_model=c.link_model).hinges_at(float(np.mean(c.pressures_kPa)))
    except TaskError as e:
        raise TaskError(e.reason, setup.source, "link_model") from None


#: The robot's keys that come from a set-up file's, as the set-up file spells them.
ROBOT_TO_SETUP_KEYS = {"length_m": "link_length_m", "mass_kg": "link_mass_kg",
                       "pressure_range_kPa": "pressure_range_kPa"}


def robot_yaml(c: Characterization, setup: CharacterizationSetup) -> str:
    """A robot file (``robot:`` block) for ``--robot`` of the pose and other tasks."""
    try:
        robot = c.robot(setup.link_length_m, setup.pressure_range_kPa,
                        link_mass_kg=setup.link_mass_kg, table=len(c.pressures) > 1)
    except ValueError as e:  # the robot's own bounds: a fitted k out of them is the data's
        if "stiffness" in str(e):
            what = "fitted stiffness" if setup.data_source != setup.source else \
                "table's stiffness"
            raise TaskError(f"the {what} makes no robot for --robot: "
                            f"{e}", setup.data_source) from None
        key = (e.key or "").rsplit(".", 1)[-1] if isinstance(e, TaskError) else ""
        if key == "tested_pressures_kPa":  # the bench's pressures, against the file's range
            p = c.pressures_kPa
            raise TaskError(f"must hold the pressures characterized ({min(p):g}-{max(p):g} kPa)"
                            f" for --robot, got {list(setup.pressure_range_kPa)}", setup.source,
                            "pressure_range_kPa") from None
        if key in ROBOT_TO_SETUP_KEYS:  # the key at fault as the set-up file spells it
            raise TaskError(e.reason, setup.source, ROBOT_TO_SETUP_KEYS[key]) from None
        if key:
            raise TaskError(e.reason, setup.source, key) from None
        raise TaskError(str(e), setup.source, "pressure_range_kPa") from None
    spread = "" if c.k_std_Nm_per_rad is None else \
        f", spread (std of the per-pressure k) {c.k_std_Nm_per_rad:.4g} Nm/rad"
    if c.link_model is not None:
        head = (f"# Robot written by 'inflarm characterize {setup.source}'.\n"
                f"# Both links: chains of {c.link_model.hinges} hinges fitted to eq. 1 with one"
                f" E = {c.link_model.young_modulus_MPa:.6g} MPa\n"
                f"# for every pressure ({c.status} from {c.source}; rms misfit of the probe"
                f" compliances {100 * c.link_model_misfit:.3g} %).\n")
        return head + yaml.safe_dump({"robot": robot_to_dict(robot)}, sort_keys=False)
    head = (f"# Robot written by 'inflarm characterize {setup.source}'.\n"
            f"# Both links: the stiffness as characterized ({c.status} from {c.source}).\n")
    if len(c.pressures) > 1:
        head += (f"# k_bar = {c.k_bar_Nm_per_rad:.6g} Nm/rad{spread}. To use one k instead of"
                 f" the\n# table, replace each link's stiffness_table by\n"
                 f"#   spring_stiffness_Nm_per_rad: {c.k_bar_Nm_per_rad:.6g}\n")
    else:
        lo, hi = robot.pressure_range_kPa
        head += (f"# One pressure tested ({c.pressures[0].pressure_kPa:g} kPa): its k is taken"
                 f" for the whole\n# pressure range, {lo:g}-{hi:g} kPa"
                 f"{'' if setup.pressure_range_kPa else ' (the default range widened to it)'}.\n")
    if setup.weight_torque_Nm:
        head += (f"# The bench torques include the tested link's own weight at the hinge"
                 f" ({setup.weight_torque_Nm:.4g} Nm, {setup.link_mass_kg:g} kg).\n")
    return head + yaml.safe_dump({"robot": robot_to_dict(robot)}, sort_keys=False)


def run(args) -> int:
    setup = load_setup(args.setup)
    inputs = [("the set-up file", args.setup)] + [
        ("the set-up's data_csv", v) for k, v in vars(setup).items()
        if k.endswith("_source") and isinstance(v, str) and v and os.path.exists(v)]
    io.check_outputs([("--json", args.json, False), ("--plot", args.plot, True),
                      ("--robot", args.robot, False)], inputs)
    c = run_setup(setup)
    _check_link_model(c, setup)
    robot_text = robot_yaml(c, setup) if args.robot else None
    if not stdout_taken(args, ("json", "plot", "robot")):
        show(summary(c, setup.link_length_m))
        if setup.weight_torque_Nm:
            print(f"the link's own weight ({setup.link_mass_kg:g} kg) adds"
                  f" {setup.weight_torque_Nm:.4g} Nm at the hinge to every bench point's torque")

    writers = []
    if args.plot:  # drawn before anything is written: a failing plot leaves no output
        from .plot import plot_characterization
        fig = plot_characterization(c)
        writers.append(lambda: io.save_figure(fig, args.plot))
    if robot_text is not None:
        writers.append(lambda: io.write_text(args.robot, robot_text))
    write_outputs(args, c, True, writers)
    return EXIT_OK
