"""Comparison figures: how the article's CLIK closes in on the answer the NLP gives at once."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

#: Errors are drawn on a log scale; exact zeros are shown at this floor.
FLOOR = 1e-16


def _gap_to_nlp(run, nlp_motor) -> np.ndarray:
    """|wrap(q_m(t) - q_m^NLP)|_inf per step, against the NLP's answer for that step's target."""
    ref = np.atleast_2d(np.asarray(nlp_motor, float))[run.target_index]
    d = (run.motor_history_rad - ref + np.pi) % (2 * np.pi) - np.pi
    return np.max(np.abs(d), axis=1)


def plot_compare(comparison, axes=None):
    """EE error and motor-angle gap to the NLP over CLIK time, one line per CLIK form.

    Top: |target - x_e(t)| of each CLIK run, with the NLP's (verified) EE error and the
    CLIK tolerance. Bottom: max |q_m(t) - q_m^NLP| (rad). Estimation comparisons have no CLIK:
    they are drawn by :func:`plot_estimate_compare`. ``axes``: two axes, optional.
    """
    if comparison.kind == "estimate":
        return plot_estimate_compare(comparison, None if axes is None else axes[0])
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    fig = axes[0].figure
    nlp = comparison.nlp
    for run, m in zip(comparison.baseline_results, comparison.methods[1:]):
        if run.time_s.size == 0:
            continue
        label = f"{m.method}: {m.status}, {m.wall_time_s * 1e3:.0f} ms wall"
        axes[0].semilogy(run.time_s, np.maximum(run.target_error_m, FLOOR), label=label)
        if nlp.ok:
            axes[1].semilogy(run.time_s, np.maximum(_gap_to_nlp(run, nlp.motor_angles_rad),
                                                    FLOOR), label=m.method)
    if nlp.ok:
        axes[0].axhline(max(nlp.ee_error_m, FLOOR), color="k", ls="--",
                        label=f"NLP: {nlp.status}, {nlp.wall_time_s * 1e3:.0f} ms wall")
    tol = getattr(comparison, "clik_tolerance_m", None)
    if tol:
        axes[0].axhline(tol, color="grey", ls=":", label=f"CLIK tolerance {tol:g} m")
    axes[0].set_ylabel("EE distance to target [m]")
    axes[1].set_ylabel("max |q_m - q_m(NLP)| [rad]")
    axes[1].set_xlabel("CLIK time [s] (reference held on each target until reached)")
    axes[0].legend(fontsize=8, loc="upper right")
    if axes[1].lines:
        axes[1].legend(fontsize=8)
    axes[0].set_title(f"{comparison.kind} task: CLIK (article Fig. 6) against one NLP solve")
    return fig


def plot_estimate_compare(comparison, ax=None):
    """Estimated load components of each method (and the truth when known), per reading."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4))
    fig = ax.figure
    styles = ("-", "--", ":")
    for m, ls in zip(comparison.methods, styles):
        f = np.atleast_2d(np.asarray(m.load_N, float))
        for j, c in enumerate("xyz"):
            ax.plot(np.arange(f.shape[0]), f[:, j], ls=ls, marker="o", ms=3,
                    color=f"C{j}", label=f"{m.method} f_{c}")
    truth = getattr(comparison.nlp_result, "true_load_N", None)
    if truth is not None:
        t = np.atleast_2d(np.asarray(truth, float))
        for j in range(3):
            ax.plot(np.arange(t.shape[0]), t[:, j], "kx", ms=6)
    ax.set_xlabel("reading")
    ax.set_ylabel("estimated EE force [N]")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("load estimation: NLP against the article's fixed point (Fig. 5)")
    return fig
