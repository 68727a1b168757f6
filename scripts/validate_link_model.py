"""Check the link models (eq. 1, the article's PRBM, the n-hinge PRBM) against a Cosserat rod.

One inflatable link (a thin-walled fabric tube, r = 0.055 m, t = 0.0005 m, l = 0.6 m) is a
cantilever clamped at its joint, loaded at its tip by a dead force perpendicular to the undeformed
link (gravity off) or by a tip couple. For each inflation pressure and load this script computes
the tip deflection (the tip's displacement perpendicular to the undeformed link) and the tip
rotation of

* eq. 1 of the article (linear, closed form: :func:`inflarm_opt.model.beam.beam_tip_compliances`),
* a Cosserat rod (PyElastica) with the tube's thin-wall section: bending stiffness
  EI* = (E + P/S) I, shear stiffness P + j G S, axial stiffness E S, integrated to rest with
  analytical linear damping; this is the reference (it keeps the geometric nonlinearity),
* the article's pseudo-rigid-body model (one hinge at 0.03 m, k = 172.71 Nm/rad, rigid to the
  tip) with large angles,
* the n-hinge PRBM of :func:`inflarm_opt.model.beam.hinge_chain` with large angles,

prints one table with the relative errors of both PRBMs (and of eq. 1) against the rod, a summary
of the largest errors, and the rod's convergence in elements.

Rod details. PyElastica's clamp (``OneEndFixedBC`` on node 0 and element 0) holds the directors of
the whole first element, so a rod that starts at the joint bends as if clamped at the centre of
its first element, (1 - 1/n) too short. The rod therefore starts half an element behind the
joint (n elements of L / (n - 1/2), the first one centred on the joint), and its tip rotation is
the last element's director angle extrapolated over the half element to the tip node. The
density (1000 kg/m^3 on PyElastica's solid section; the rotary inertia set to the thin tube's,
m r^2 / 2 per unit length) only sets the time scale: the answer is static, and the step count
does not depend on it. The time step is a CFL fraction of the element over the fastest wave
(axial, shear or rotary), the damping a fraction of critical on the first bending mode; a run
is at rest when the largest nodal speed divided by the first mode's angular frequency (the
distance the rod could still creep) and the tip's motion over the last check window are both
below ``--rest-tol`` times the tip deflection (and likewise for the rotation).

Run (PyElastica: ``pip install 'inflarm-opt[validation]'``)::

    python scripts/validate_link_model.py [--hinges 3] [--elements 100]
        [--forces 0 5 10 15 20] [--moments ...] [--pressures 10 20 30 40 50 60]
        [--young-modulus-MPa 136] [--rest-tol 1e-6] [--no-convergence] [--quick] [--json PATH]

The tip couples default to each nonzero force times the link length (what link 1 carries from
link 2). The default run takes about a minute on one core, ``--quick`` (2 pressures, 2 forces,
40 elements, a 20/40/80-element convergence check) about 10 s. Exit code 2 with a one-line
message when PyElastica is missing or an argument is bad.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time

import numpy as np
from tqdm import tqdm

from inflarm_opt.core.errors import TaskError
from inflarm_opt.model.beam import beam_tip_compliances, hinge_chain
from inflarm_opt.model.link import (
    KPA,
    SHEAR_COEFFICIENT_THIN_TUBE,
    beam_area_terms,
    wrinkling_moment,
)

LENGTH_M = 0.6
RADIUS_M = 0.055
WALL_THICKNESS_M = 0.0005
POISSON_RATIO = 0.3
#: The article's PRBM: one hinge 0.03 m from the joint, its mean stiffness k_bar.
ARTICLE_HINGE_OFFSET_M = 0.03
ARTICLE_STIFFNESS_NM_PER_RAD = 172.71
#: Density of PyElastica's solid section (sets the time scale only).
ROD_DENSITY_KG_PER_M3 = 1000.0
#: Time step as a fraction of (element length / fastest wave speed).
ROD_CFL = 0.7
#: Uniform damping rate as a multiple of the first bending mode's angular frequency (2 =
#: critical on that mode; a little below, because shear lowers the true frequency).
ROD_DAMPING_PER_OMEGA1 = 1.6
#: Loads ramp up over this many first-mode periods.
ROD_RAMP_PERIODS = 1.0
#: Give up (not at rest) after the ramp plus this many 1 / omega_1.
ROD_MAX_TIME_PER_OMEGA1 = 80.0

QUICK = {"pressures": [10.0, 60.0], "forces": [5.0, 20.0], "elements": 40,
         "convergence": [20, 40, 80]}
DEFAULT = {"pressures": [10.0, 20.0, 30.0, 40.0, 50.0, 60.0],
           "forces": [0.0, 5.0, 10.0, 15.0, 20.0], "elements": 100,
           "convergence": [60, 120, 240]}


class CliError(Exception):
    """A bad argument or a missing dependency: one line, exit code 2.

    Parameters
    ----------
    message : str
        The line to print.
    bare : bool
        Print it as is (no ``validate_link_model.py: error:`` prefix).
    """

    def __init__(self, message, bare=False):
        super().__init__(message)
        self.bare = bare


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (a :class:`CliError`), not usage + exit."""

    def error(self, message):
        raise CliError(f"{message} (see --help)")


# --------------------------------------------------------------------------------------------
# section and closed-form models


def section_stiffnesses(pressure_Pa, young_Pa):
    """The tube's stiffnesses in eq. 1.

    Parameters
    ----------
    pressure_Pa : float
        Inflation gauge pressure p, Pa.
    young_Pa : float
        The fabric's Young's modulus E, Pa.

    Returns
    -------
    dict
        ``EI_Nm2`` = (E + P/S) I, ``GA_N`` = P + j G S (shear), ``EA_N`` = E S (axial),
        ``GJ_Nm2`` = G 2 I (torsion), with P = p pi r^2, S = 2 pi r t, I = pi r^3 t.
    """
    P, S, I_ = beam_area_terms(pressure_Pa, RADIUS_M, WALL_THICKNESS_M)
    G = young_Pa / (2 * (1 + POISSON_RATIO))
    return {"EI_Nm2": (young_Pa + P / S) * I_, "GA_N": P + SHEAR_COEFFICIENT_THIN_TUBE * G * S,
            "EA_N": young_Pa * S, "GJ_Nm2": G * 2 * I_}


def eq1_tip(force_N, moment_Nm, pressure_Pa, young_Pa):
    """Tip deflection and rotation of eq. 1 (linear).

    Parameters
    ----------
    force_N : float
        Tip force perpendicular to the link, N.
    moment_Nm : float
        Tip couple in the same bending plane, Nm.
    pressure_Pa, young_Pa : float
        Inflation pressure and Young's modulus, Pa.

    Returns
    -------
    tuple of float
        (tip deflection, m; tip rotation of the section, rad).
    """
    b = beam_tip_compliances(LENGTH_M, pressure_Pa, RADIUS_M, WALL_THICKNESS_M, young_Pa,
                             POISSON_RATIO)
    return (force_N * b["delta_F"] + moment_Nm * b["delta_M"],
            force_N * b["theta_F"] + moment_Nm * b["theta_M"])


def chain_tip(offsets_m, stiffness_Nm_per_rad, force_N, moment_Nm, length_m=LENGTH_M):
    """Planar rigid-segment chain under a dead tip force and a tip couple, large angles.

    The segment from the joint to the first hinge is clamped; each hinge i (offset x_i from the
    joint) is a torsional spring with k_i theta_i equal to the moment of the tip load about
    the hinge in the deformed geometry, solved by Newton's method from the small-angle answer.

    Parameters
    ----------
    offsets_m : array_like
        Hinge offsets from the joint x_i, m, increasing.
    stiffness_Nm_per_rad : array_like
        Hinge stiffnesses k_i, Nm/rad.
    force_N : float
        Dead tip force perpendicular to the undeformed link, N.
    moment_Nm : float
        Tip couple, Nm (same sense as the force's moment).
    length_m : float
        Link length, m.

    Returns
    -------
    tuple of float
        (tip deflection perpendicular to the undeformed link, m; tip rotation = the sum of the
        hinge angles, rad).
    """
    x = np.asarray(offsets_m, float)
    k = np.asarray(stiffness_Nm_per_rad, float)
    seg_m = np.diff(np.r_[x, length_m])  # hinge i to hinge i + 1 (the last: to the tip)

    def torques(theta):
        phi = np.cumsum(theta)
        arm = np.cumsum((seg_m * np.cos(phi))[::-1])[::-1]  # sum_{j >= i} s_j cos(phi_j)
        return force_N * arm + moment_Nm, phi

    theta = (force_N * (length_m - x) + moment_Nm) / k
    scale = abs(force_N) * length_m + abs(moment_Nm) + 1e-300
    for _ in range(100):
        tau, phi = torques(theta)
        residual = k * theta - tau
        if np.max(np.abs(residual)) < 1e-13 * scale:
            break
        lever = np.cumsum((seg_m * np.sin(phi))[::-1])[::-1]  # sum_{j >= i} s_j sin(phi_j)
        idx = np.maximum.outer(np.arange(len(k)), np.arange(len(k)))
        jac = np.diag(k) + force_N * lever[idx]
        theta = theta - np.linalg.solve(jac, residual)
    else:
        raise RuntimeError("the hinge chain's equilibrium did not converge")
    phi = np.cumsum(theta)
    return float(np.sum(seg_m * np.sin(phi))), float(phi[-1])


# --------------------------------------------------------------------------------------------
# Cosserat rod (PyElastica)


@functools.lru_cache(maxsize=1)
def _elastica():
    """(elastica module, simulator class, tip-couple forcing class); CliError without it."""
    try:
        import elastica as ea
    except ImportError as exc:
        raise CliError("PyElastica is not installed: pip install 'inflarm-opt[validation]'",
                       bare=True) from exc

    class Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
        """A system collection with constraints, forcing and damping."""

    class TipCouple(ea.NoForces):
        """A dead couple (global frame) on the last element, ramped up linearly.

        PyElastica's torques live in the material frame, so the global couple is rotated into
        the last element's directors at every step.
        """

        def __init__(self, moment_Nm, ramp_up_time_s):
            super().__init__()
            self.moment_Nm = np.asarray(moment_Nm, float)
            self.ramp_up_time_s = float(ramp_up_time_s)

        def apply_torques(self, system, time=0.0):
            factor = min(1.0, float(time) / self.ramp_up_time_s)
            system.external_torques[:, -1] += (system.director_collection[:, :, -1]
                                               @ self.moment_Nm) * factor

    return ea, Simulator, TipCouple


def _tip_state(rod):
    """(tip deflection, m; tip rotation extrapolated to the tip node, rad) of a rod in xy."""
    d3 = rod.director_collection[2, :, -2:]  # the tangent directors of the last two elements
    angle = np.arctan2(d3[1], d3[0])
    return float(rod.position_collection[1, -1]), float(angle[1] + 0.5 * (angle[1] - angle[0]))


def rod_tip(force_N, moment_Nm, pressure_Pa, young_Pa, n_elements, rest_tol=1e-6):
    """Tip deflection and rotation of the thin-walled tube as a PyElastica Cosserat rod, at rest.

    Parameters
    ----------
    force_N : float
        Dead tip force along +y (the rod lies along +x), N.
    moment_Nm : float
        Dead tip couple about +z, Nm.
    pressure_Pa, young_Pa : float
        Inflation pressure and Young's modulus, Pa.
    n_elements : int
        Rod elements.
    rest_tol : float
        Rest criterion, relative to the tip deflection and rotation (see the module docstring).

    Returns
    -------
    dict
        ``deflection_m``, ``rotation_rad``, ``at_rest`` (the criterion met), ``creep_rel`` (max
        nodal speed / omega_1 over the tip deflection at the end), ``steps``, ``dt_s``,
        ``sim_time_s``, ``wall_s``.
    """
    ea, Simulator, TipCouple = _elastica()
    t0_s = time.perf_counter()
    st = section_stiffnesses(pressure_Pa, young_Pa)
    dl_m = LENGTH_M / (n_elements - 0.5)  # the first element centred on the joint
    rod = ea.CosseratRod.straight_rod(
        n_elements, np.array([-0.5 * dl_m, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]),
        np.array([0.0, 0.0, 1.0]), n_elements * dl_m, RADIUS_M, ROD_DENSITY_KG_PER_M3,
        youngs_modulus=young_Pa, shear_modulus=young_Pa / (2 * (1 + POISSON_RATIO)))
    # the thin-wall section (straight_rod builds a solid one): shear (3, 3, elements), bend and
    # twist (3, 3, voronoi), both diagonal, d1 d2 the bending/shear axes, d3 the tangent
    rod.shear_matrix[0, 0, :] = rod.shear_matrix[1, 1, :] = st["GA_N"]
    rod.shear_matrix[2, 2, :] = st["EA_N"]
    rod.bend_matrix[0, 0, :] = rod.bend_matrix[1, 1, :] = st["EI_Nm2"]
    rod.bend_matrix[2, 2, :] = st["GJ_Nm2"]
    mass_per_length_kg_per_m = ROD_DENSITY_KG_PER_M3 * math.pi * RADIUS_M**2
    rotary_kg_m = mass_per_length_kg_per_m * RADIUS_M**2 / 2  # thin tube, per unit length
    for e in range(n_elements):
        j = np.diag([rotary_kg_m, rotary_kg_m, 2 * rotary_kg_m]) * rod.rest_lengths[e]
        rod.mass_second_moment_of_inertia[..., e] = j
        rod.inv_mass_second_moment_of_inertia[..., e] = np.linalg.inv(j)

    wave_m_per_s = max(math.sqrt(st["EA_N"] / mass_per_length_kg_per_m),
                       math.sqrt(st["GA_N"] / mass_per_length_kg_per_m),
                       math.sqrt(st["EI_Nm2"] / rotary_kg_m))
    dt_s = ROD_CFL * dl_m / wave_m_per_s
    omega1_rad_per_s = 1.8751**2 * math.sqrt(st["EI_Nm2"] / (mass_per_length_kg_per_m
                                                             * LENGTH_M**4))
    ramp_s = ROD_RAMP_PERIODS * 2 * math.pi / omega1_rad_per_s

    sim = Simulator()
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                             constrained_director_idx=(0,))
    if force_N:
        sim.add_forcing_to(rod).using(ea.EndpointForces, np.zeros(3),
                                      np.array([0.0, force_N, 0.0]), ramp_up_time=ramp_s)
    if moment_Nm:
        sim.add_forcing_to(rod).using(TipCouple, np.array([0.0, 0.0, moment_Nm]), ramp_s)
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, time_step=dt_s,
                          uniform_damping_constant=ROD_DAMPING_PER_OMEGA1 * omega1_rad_per_s)
    sim.finalize()
    if not (np.allclose(rod.bend_matrix[0, 0], st["EI_Nm2"])
            and np.allclose(rod.shear_matrix[0, 0], st["GA_N"])):
        raise RuntimeError("the rod lost its thin-wall section in finalize()")

    stepper = ea.PositionVerlet()
    window_steps = max(1, round(1.0 / omega1_rad_per_s / dt_s))  # check every 1 / omega_1
    t_s, steps = 0.0, 0
    t_max_s = ramp_s + ROD_MAX_TIME_PER_OMEGA1 / omega1_rad_per_s
    previous = _tip_state(rod)
    at_rest, creep_rel = False, math.inf
    while t_s < t_max_s:
        for _ in range(window_steps):
            t_s = stepper.step(sim, t_s, dt_s)
        steps += window_steps
        state = _tip_state(rod)
        if not all(math.isfinite(v) for v in state):
            break
        if t_s > ramp_s:
            speed_m_per_s = float(np.max(np.linalg.norm(rod.velocity_collection, axis=0)))
            omega_rad_per_s = float(np.max(np.linalg.norm(rod.omega_collection, axis=0)))
            creep_rel = speed_m_per_s / omega1_rad_per_s / abs(state[0])
            spin_rel = omega_rad_per_s / omega1_rad_per_s / abs(state[1])
            moved_rel = max(abs(state[0] - previous[0]) / abs(state[0]),
                            abs(state[1] - previous[1]) / abs(state[1]))
            if max(creep_rel, spin_rel, moved_rel) < rest_tol:
                at_rest = True
                break
        previous = state
    return {"deflection_m": state[0], "rotation_rad": state[1], "at_rest": at_rest,
            "creep_rel": creep_rel if math.isfinite(creep_rel) else None, "steps": steps,
            "dt_s": dt_s, "sim_time_s": float(t_s), "wall_s": time.perf_counter() - t0_s}


# --------------------------------------------------------------------------------------------
# table


def _rel_pct(model, reference):
    """Signed relative error (model - reference) / reference in %, None at a zero reference."""
    return None if reference == 0 else 100.0 * (model - reference) / reference


MODELS = ("eq1", "article", "nhinge")


def compare_row(pressure_kPa, kind, load, young_Pa, hinges, rod):
    """One table row: every model's tip response at one pressure and load, errors vs the rod.

    Parameters
    ----------
    pressure_kPa : float
        Inflation pressure, kPa.
    kind : {"force", "moment"}
        The tip load's kind.
    load : float
        Its value, N or Nm.
    young_Pa : float
        Young's modulus, Pa.
    hinges : int
        n of the n-hinge PRBM.
    rod : dict or None
        :func:`rod_tip`'s answer (None at a zero load: the straight rod is at rest).

    Returns
    -------
    dict
        Deflections (m) and rotations (rad) of ``rod``, ``eq1``, ``article``, ``nhinge``, the
        signed relative errors in % against the rod, the rod's diagnostics.
    """
    p_Pa = pressure_kPa * KPA
    force_N, moment_Nm = (load, 0.0) if kind == "force" else (0.0, load)
    x_m, k = hinge_chain(hinges, LENGTH_M, p_Pa, RADIUS_M, WALL_THICKNESS_M, young_Pa,
                         POISSON_RATIO)
    tips = {"eq1": eq1_tip(force_N, moment_Nm, p_Pa, young_Pa),
            "article": chain_tip([ARTICLE_HINGE_OFFSET_M], [ARTICLE_STIFFNESS_NM_PER_RAD],
                                 force_N, moment_Nm),
            "nhinge": chain_tip(x_m, k, force_N, moment_Nm)}
    tips["rod"] = (rod["deflection_m"], rod["rotation_rad"]) if rod else (0.0, 0.0)
    root_moment_Nm = force_N * LENGTH_M + moment_Nm
    row = {"pressure_kPa": pressure_kPa, "load_kind": kind,
           "load": load, "load_unit": "N" if kind == "force" else "Nm",
           "root_moment_Nm": root_moment_Nm,
           "beyond_wrinkling": bool(root_moment_Nm > wrinkling_moment(p_Pa, RADIUS_M)),
           "hinge_offsets_m": x_m.tolist(), "hinge_stiffness_Nm_per_rad": k.tolist()}
    for name, (d_m, th_rad) in tips.items():
        row[f"{name}_deflection_m"], row[f"{name}_rotation_rad"] = d_m, th_rad
    for name in MODELS:
        row[f"{name}_deflection_err_pct"] = _rel_pct(tips[name][0], tips["rod"][0])
        row[f"{name}_rotation_err_pct"] = _rel_pct(tips[name][1], tips["rod"][1])
    row["rod"] = rod
    return row


def _pct(v):
    return "     -" if v is None else f"{v:+6.2f}"


def print_table(rows, hinges, n_elements):
    """Print the comparison table.

    Parameters
    ----------
    rows : list of dict
        :func:`compare_row` answers.
    hinges, n_elements : int
        n of the n-hinge PRBM, rod elements (for the header).
    """
    nh = f"{hinges}-hinge"
    print(f"tip deflection (mm) and rotation (deg); rod = Cosserat rod, {n_elements} elements;"
          f" art = the article's PRBM (1 hinge, k = {ARTICLE_STIFFNESS_NM_PER_RAD}); {nh} ="
          f" hinge_chain; err = (model - rod) / rod, %")
    head = (f"{'p kPa':>5} {'load':>9} | {'eq1':>6} {'rod':>6} {'art':>6} {nh:>7} |"
            f" {'eq1':>6} {'rod':>6} {'art':>6} {nh:>7} | {'art d':>6} {'art r':>6}"
            f" {'nh d':>6} {'nh r':>6} | {'eq1 d':>6} {'eq1 r':>6}")
    print(f"{'':16}| {'deflection, mm':^29}| {'rotation, deg':^29}| {'PRBM err vs rod, %':^27}|"
          f" {'eq1 vs rod':^13}")
    print(head)
    print("-" * len(head))
    for r in rows:
        label = f"{'F' if r['load_kind'] == 'force' else 'M'} {r['load']:g} {r['load_unit']}"
        label += "*" if r["beyond_wrinkling"] else " "
        d = [r[f"{m}_deflection_m"] * 1e3 for m in ("eq1", "rod", "article", "nhinge")]
        a = [math.degrees(r[f"{m}_rotation_rad"]) for m in ("eq1", "rod", "article", "nhinge")]
        rest = "" if r["rod"] is None or r["rod"]["at_rest"] else "  (rod NOT at rest)"
        print(f"{r['pressure_kPa']:5g} {label:>9} | {d[0]:6.2f} {d[1]:6.2f} {d[2]:6.2f}"
              f" {d[3]:7.2f} | {a[0]:6.3f} {a[1]:6.3f} {a[2]:6.3f} {a[3]:7.3f} |"
              f" {_pct(r['article_deflection_err_pct'])} {_pct(r['article_rotation_err_pct'])}"
              f" {_pct(r['nhinge_deflection_err_pct'])} {_pct(r['nhinge_rotation_err_pct'])} |"
              f" {_pct(r['eq1_deflection_err_pct'])} {_pct(r['eq1_rotation_err_pct'])}{rest}")
    print("* the root moment exceeds the wrinkling moment pi^2/4 p r^3 at that pressure (the real"
          " tube would wrinkle; the models compared here are elastic)")


def summarize(rows):
    """Largest |error| against the rod per model, response and load kind (zero loads skipped).

    Parameters
    ----------
    rows : list of dict
        :func:`compare_row` answers.

    Returns
    -------
    dict
        ``{model: {"force": {"deflection": %, "rotation": %}, "moment": {...}}}``; each value
        the signed error of largest magnitude (None when there is no such row).
    """
    out = {}
    for m in MODELS:
        out[m] = {}
        for kind in ("force", "moment"):
            out[m][kind] = {}
            for resp in ("deflection", "rotation"):
                errs = [r[f"{m}_{resp}_err_pct"] for r in rows
                        if r["load_kind"] == kind and r[f"{m}_{resp}_err_pct"] is not None]
                out[m][kind][resp] = max(errs, key=abs) if errs else None
    return out


def print_summary(summary, rows, hinges):
    """Print the summary lines (largest errors, smallest/largest-load gap of eq. 1)."""
    names = {"article": "article PRBM", "nhinge": f"{hinges}-hinge PRBM",
             "eq1": "eq. 1 (linear)"}
    print("\nlargest |error| against the rod (signed, %):")
    for m in ("article", "nhinge", "eq1"):
        s = summary[m]
        print(f"  {names[m]:15} force: deflection {_pct(s['force']['deflection'])}, rotation"
              f" {_pct(s['force']['rotation'])}   moment: deflection"
              f" {_pct(s['moment']['deflection'])}, rotation {_pct(s['moment']['rotation'])}")
    for kind in ("force", "moment"):
        loaded = [r for r in rows if r["load_kind"] == kind and r["load"] != 0]
        if not loaded:
            continue
        lo, hi = min(r["load"] for r in loaded), max(r["load"] for r in loaded)
        for load in sorted({lo, hi}):
            sel = [r for r in loaded if r["load"] == load]
            d = max((r["eq1_deflection_err_pct"] for r in sel), key=abs)
            a = max((r["eq1_rotation_err_pct"] for r in sel), key=abs)
            unit = sel[0]["load_unit"]
            print(f"  eq. 1 vs rod at {kind} {load:g} {unit}: deflection {_pct(d)} %, rotation"
                  f" {_pct(a)} % (largest over the pressures: geometric nonlinearity +"
                  f" discretization)")


def convergence_study(pressure_kPa, force_N, moment_Nm, young_Pa, elements, rest_tol, bar):
    """The rod's tip response at one pressure and load for several element counts.

    Parameters
    ----------
    pressure_kPa : float
        Inflation pressure, kPa.
    force_N, moment_Nm : float
        The force case and the moment case, N and Nm.
    young_Pa : float
        Young's modulus, Pa.
    elements : list of int
        Element counts, increasing (the last is the reference).
    rest_tol : float
        Rod rest criterion.
    bar : tqdm
        Progress bar to advance.

    Returns
    -------
    list of dict
        Per load kind and element count: deflection, rotation, their change against the finest
        run (%), and eq. 1's error against each run (%).
    """
    out = []
    for kind, f_N, m_Nm in (("force", force_N, 0.0), ("moment", 0.0, moment_Nm)):
        runs = []
        for n in elements:
            runs.append(rod_tip(f_N, m_Nm, pressure_kPa * KPA, young_Pa, n, rest_tol))
            bar.update()
        d1, a1 = eq1_tip(f_N, m_Nm, pressure_kPa * KPA, young_Pa)
        ref = runs[-1]
        for n, r in zip(elements, runs):
            out.append({"load_kind": kind, "load": f_N or m_Nm, "pressure_kPa": pressure_kPa,
                        "elements": n, "deflection_m": r["deflection_m"],
                        "rotation_rad": r["rotation_rad"], "at_rest": r["at_rest"],
                        "wall_s": r["wall_s"], "steps": r["steps"],
                        "deflection_vs_finest_pct": _rel_pct(r["deflection_m"],
                                                             ref["deflection_m"]),
                        "rotation_vs_finest_pct": _rel_pct(r["rotation_rad"],
                                                           ref["rotation_rad"]),
                        "eq1_deflection_err_pct": _rel_pct(d1, r["deflection_m"]),
                        "eq1_rotation_err_pct": _rel_pct(a1, r["rotation_rad"])})
    return out


def print_convergence(conv):
    """Print the convergence study's table."""
    if not conv:
        return
    c0 = conv[0]
    print(f"\nrod convergence in elements at {c0['pressure_kPa']:g} kPa (change against the"
          " finest run; eq. 1's error against that run):")
    print(f"  {'load':>9} {'elem':>5} {'defl mm':>9} {'rot deg':>8} {'d vs fine':>10}"
          f" {'r vs fine':>10} {'eq1 d':>7} {'eq1 r':>7} {'wall s':>7}")
    for c in conv:
        unit = "N" if c["load_kind"] == "force" else "Nm"
        label = f"{'F' if c['load_kind'] == 'force' else 'M'} {c['load']:g} {unit}"
        print(f"  {label:>9} {c['elements']:5d} {c['deflection_m'] * 1e3:9.4f}"
              f" {math.degrees(c['rotation_rad']):8.4f} {c['deflection_vs_finest_pct']:+9.4f}%"
              f" {c['rotation_vs_finest_pct']:+9.4f}% {_pct(c['eq1_deflection_err_pct'])}"
              f" {_pct(c['eq1_rotation_err_pct'])} {c['wall_s']:7.2f}"
              f"{'' if c['at_rest'] else '  (NOT at rest)'}")


# --------------------------------------------------------------------------------------------
# command line


def parse_args(argv):
    """Parse the command line (``--quick`` fills the options not given)."""
    ap = _Parser(prog="validate_link_model.py", description=__doc__.splitlines()[0],
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hinges", type=int, default=3, help="n of the n-hinge PRBM (default 3)")
    ap.add_argument("--elements", type=int, default=None, help="rod elements (default 100)")
    ap.add_argument("--forces", type=float, nargs="+", default=None, metavar="N",
                    help="tip forces, N (default 0 5 10 15 20)")
    ap.add_argument("--moments", type=float, nargs="+", default=None, metavar="NM",
                    help="tip couples, Nm (default: each nonzero force times the link length)")
    ap.add_argument("--pressures", type=float, nargs="+", default=None, metavar="KPA",
                    help="inflation pressures, kPa (default 10 20 30 40 50 60)")
    ap.add_argument("--young-modulus-MPa", type=float, default=136.0,
                    help="Young's modulus E, MPa (default 136)")
    ap.add_argument("--rest-tol", type=float, default=1e-6,
                    help="rod rest criterion, relative (default 1e-6)")
    ap.add_argument("--no-convergence", action="store_true",
                    help="skip the rod convergence study")
    ap.add_argument("--quick", action="store_true",
                    help="2 pressures, 2 forces, 40 elements, a short convergence study")
    ap.add_argument("--json", metavar="PATH", help="write the rows as JSON to PATH")
    args = ap.parse_args(argv)
    base = QUICK if args.quick else DEFAULT
    args.pressures = args.pressures if args.pressures is not None else base["pressures"]
    args.forces = args.forces if args.forces is not None else base["forces"]
    args.elements = args.elements if args.elements is not None else base["elements"]
    args.convergence = [] if args.no_convergence else base["convergence"]
    if args.moments is None:
        args.moments = [f * LENGTH_M for f in args.forces if f != 0]
    if args.hinges < 1:
        raise CliError(f"--hinges must be >= 1, got {args.hinges}")
    if args.elements < 4:
        raise CliError(f"--elements must be >= 4, got {args.elements}")
    for name, vals in (("--pressures", args.pressures), ("--forces", args.forces),
                       ("--moments", args.moments)):
        if not all(math.isfinite(v) and v >= 0 for v in vals):
            raise CliError(f"{name} must be finite and >= 0, got {vals}")
    if not all(v > 0 for v in args.pressures):
        raise CliError(f"--pressures must be > 0, got {args.pressures}")
    if not (math.isfinite(args.young_modulus_MPa) and args.young_modulus_MPa > 0):
        raise CliError(f"--young-modulus-MPa must be > 0, got {args.young_modulus_MPa}")
    if not (0 < args.rest_tol < 1):
        raise CliError(f"--rest-tol must be in (0, 1), got {args.rest_tol}")
    if args.json and not os.path.isdir(os.path.dirname(os.path.abspath(args.json))):
        raise CliError(f"--json: no such directory: {os.path.dirname(args.json)}")
    return args


def run(args):
    """Run every comparison, print the tables; return the JSON document."""
    _elastica()  # a clear message before any work when PyElastica is missing
    t0_s = time.perf_counter()
    young_Pa = args.young_modulus_MPa * 1e6
    loads = [("force", f) for f in args.forces] + [("moment", m) for m in args.moments]
    jobs = [(p, kind, v) for p in args.pressures for kind, v in loads]
    # hinge_chain's TaskError (no real chain for this n) shows before the rod runs
    for p in args.pressures:
        hinge_chain(args.hinges, LENGTH_M, p * KPA, RADIUS_M, WALL_THICKNESS_M, young_Pa,
                    POISSON_RATIO)
    n_rod = sum(v != 0 for _, _, v in jobs) + 2 * len(args.convergence)
    rows, conv = [], []
    with tqdm(total=n_rod, desc="rod runs", unit="run", file=sys.stderr) as bar:
        for p, kind, v in jobs:
            rod = None
            if v != 0:
                f_N, m_Nm = (v, 0.0) if kind == "force" else (0.0, v)
                rod = rod_tip(f_N, m_Nm, p * KPA, young_Pa, args.elements, args.rest_tol)
                bar.update()
            rows.append(compare_row(p, kind, v, young_Pa, args.hinges, rod))
        if args.convergence:
            p_conv = 30.0 if 30.0 in args.pressures else float(np.median(args.pressures))
            f_conv = max(args.forces) or 10.0
            m_conv = max(args.moments) if args.moments else f_conv * LENGTH_M
            conv = convergence_study(p_conv, f_conv, m_conv, young_Pa, args.convergence,
                                     args.rest_tol, bar)
    print_table(rows, args.hinges, args.elements)
    summary = summarize(rows)
    print_summary(summary, rows, args.hinges)
    rod_runs = [r["rod"] for r in rows if r["rod"]]
    if rod_runs:
        worst = max((r["creep_rel"] for r in rod_runs if r["creep_rel"] is not None),
                    default=math.nan)
        print(f"\nrod rest criterion: max nodal speed / omega_1, max spin / omega_1 and the tip's"
              f" motion over the last 1/omega_1 below {args.rest_tol:g} of the tip response;"
              f" {sum(r['at_rest'] for r in rod_runs)}/{len(rod_runs)} runs at rest, worst"
              f" creep {worst:.1e}; {sum(r['steps'] for r in rod_runs)} steps,"
              f" dt {min(r['dt_s'] for r in rod_runs):.3g}-{max(r['dt_s'] for r in rod_runs):.3g}"
              f" s, {sum(r['wall_s'] for r in rod_runs):.1f} s in the rod runs")
    print_convergence(conv)
    wall_s = time.perf_counter() - t0_s
    print(f"\ntotal wall time {wall_s:.1f} s")
    return {"settings": {"hinges": args.hinges, "elements": args.elements,
                         "young_modulus_MPa": args.young_modulus_MPa,
                         "pressures_kPa": args.pressures, "forces_N": args.forces,
                         "moments_Nm": args.moments, "rest_tol": args.rest_tol,
                         "length_m": LENGTH_M, "radius_m": RADIUS_M,
                         "wall_thickness_m": WALL_THICKNESS_M, "poisson_ratio": POISSON_RATIO,
                         "shear_coefficient": SHEAR_COEFFICIENT_THIN_TUBE,
                         "article_hinge_offset_m": ARTICLE_HINGE_OFFSET_M,
                         "article_stiffness_Nm_per_rad": ARTICLE_STIFFNESS_NM_PER_RAD},
            "rows": rows, "summary": summary, "convergence": conv, "wall_s": wall_s}


def main(argv=None) -> int:
    """Command-line entry point; returns the exit code."""
    try:
        args = parse_args(argv)
        doc = run(args)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=1)
            print(f"wrote {args.json}")
    except SystemExit as exc:
        return int(exc.code or 0)
    except CliError as exc:
        print(exc if exc.bare else f"validate_link_model.py: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, TaskError) as exc:  # TaskError: no n-hinge chain for that n
        print(f"validate_link_model.py: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
