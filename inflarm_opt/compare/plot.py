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


def _left_each_target(run):
    """Step index at which the run left each target (the last step recorded for it)."""
    idx = run.target_index
    return np.flatnonzero(np.r_[idx[1:] != idx[:-1], True])


def _draw_run(axes, run, m, nlp_motor, per_sample: bool):
    label = f"{m.method}: {m.status}, {m.wall_time_s * 1e3:.0f} ms wall"
    err = run.error_m if per_sample else run.target_error_m
    (line,) = axes[0].semilogy(run.time_s, np.maximum(err, FLOOR), label=label, lw=1)
    if nlp_motor is None:
        return
    gap = np.maximum(_gap_to_nlp(run, nlp_motor), FLOOR)
    if per_sample:  # the gap when the CLIK leaves each sample, against the sample
        at = _left_each_target(run)
        axes[1].semilogy(run.target_index[at], gap[at], ".-", lw=0.6, ms=4,
                         color=line.get_color(), label=m.method)
    else:
        axes[1].semilogy(run.time_s, gap, color=line.get_color(), label=m.method)


def _log_ticks(ax):
    """Readable ticks on a log axis: about 6 labelled powers of ten over a wide range; 1, 2
    and 5 times them over a narrow one (under 3 decades); every multiple under one decade."""
    from matplotlib.ticker import FuncFormatter, LogFormatterSciNotation, LogLocator, NullLocator

    ax.relim()
    ax.autoscale_view()
    lo, hi = ax.get_ylim()
    decades = np.log10(hi / lo) if lo > 0 and hi > lo else 10.0
    if decades < 1:  # under a decade: evenly spaced values (else 1e-6 may be the only label)
        from matplotlib.ticker import MaxNLocator

        ax.yaxis.set_major_locator(MaxNLocator(6))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}".replace("e-0", "e-")))
        ax.yaxis.set_minor_locator(NullLocator())
        return
    subs = (1.0, 2.0, 5.0) if decades < 3 else (1.0,)
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=subs, numticks=8 if decades >= 3 else 30))
    ax.yaxis.set_major_formatter(LogFormatterSciNotation() if decades >= 3 else
                                 FuncFormatter(lambda v, _: f"{v:.0e}".replace("e-0", "e-")))
    ax.yaxis.set_minor_locator(NullLocator())


def plot_compare(comparison, axes=None):
    """CLIK error over CLIK time against the NLP's answer, one colour per CLIK form.

    Pose: top |target - x_e(t)|, bottom max |q_m(t) - q_m^NLP| (rad). Trajectory: top the
    tracking error |x_d(t) - x_e(t)|, bottom the motor-angle gap to the NLP's answer for each
    sample when the CLIK leaves it (one dot per sample). Dashed: the NLP's verified EE error;
    dotted: the CLIK tolerance. Estimation comparisons have no CLIK: see
    :func:`plot_estimate_compare`. ``axes``: two axes, optional.
    """
    if comparison.kind == "estimate":
        return plot_estimate_compare(comparison, axes)
    per_sample = comparison.kind == "trajectory"
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=not per_sample,
                                 layout="constrained")
    fig = axes[0].figure
    nlp = comparison.nlp
    for run, m in zip(comparison.baseline_results, comparison.methods[1:]):
        if run.time_s.size:
            _draw_run(axes, run, m, nlp.motor_angles_rad if nlp.ok else None, per_sample)
    if nlp.ok:
        axes[0].axhline(max(nlp.ee_error_m, FLOOR), color="k", ls="--",
                        label=f"NLP: {nlp.status}, {nlp.wall_time_s * 1e3:.0f} ms wall")
    if comparison.clik_tolerance_m:
        axes[0].axhline(comparison.clik_tolerance_m, color="grey", ls=":",
                        label=f"CLIK tolerance {comparison.clik_tolerance_m:g} m")
    axes[0].set_ylabel("CLIK tracking error [m]" if per_sample else "EE distance to target [m]")
    axes[1].set_ylabel("max |q_m - q_m(NLP)| [rad]")
    if per_sample:
        from matplotlib.ticker import MaxNLocator

        axes[0].set_xlabel("CLIK time [s] (held on each sample until reached)")
        axes[1].set_xlabel("sample (the gap when the CLIK leaves it)")
        axes[1].xaxis.set_major_locator(MaxNLocator(integer=True))  # (it had ticked 2.5)
    else:
        axes[1].set_xlabel("CLIK time [s]")
    for ax in axes:
        ax.set_yscale("log")
        if ax.lines:
            _log_ticks(ax)
    if not axes[1].lines:  # every CLIK failed at its start (a soft arm: fixed_point_failed)
        from matplotlib.ticker import NullLocator

        axes[1].yaxis.set_major_locator(NullLocator())
        axes[1].yaxis.set_minor_locator(NullLocator())
        for ax in axes:
            if not any(len(line.get_xdata()) > 2 for line in ax.lines):  # no time axis
                ax.set_xlim(0.0, 1.0)
        axes[1].text(0.5, 0.5, "no CLIK run has a history: "
                     + ", ".join(f"{m.method} {m.status}" for m in comparison.methods[1:]),
                     transform=axes[1].transAxes, ha="center", va="center", fontsize=9)
    # beside the axes: inside, a fixed corner had covered the last samples' gaps and the
    # 6-D CLIK's curve
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if axes[1].lines:
        axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[0].set_title(f"{comparison.kind} task: CLIK (article Fig. 6) against one NLP solve")
    return fig


def plot_estimate_compare(comparison, axes=None):
    """Estimated load per reading by each method (and the truth when known), and their gap.

    Top: f_x, f_y, f_z of the NLP (solid), the fixed point (dashed) and the truth (thin black).
    Readings the NLP flags (unobservable, not converged) are gaps in its lines. Bottom:
    |f_fixed point - f_NLP| per reading. ``axes``: two axes, optional.
    """
    loads = [np.atleast_2d(np.asarray(m.load_N, float)) for m in comparison.methods]
    if loads[0].shape[0] == 1:
        return _estimate_bars(comparison, loads, axes)
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9.5, 6), sharex=True, layout="constrained")
    fig = axes[0].figure
    times = getattr(comparison.nlp_result, "times_s", None)
    x = np.asarray(times, float) if times is not None else np.arange(loads[0].shape[0])
    marker = "o" if x.size <= 20 else None
    truth = comparison.nlp_result.true_load_N
    missing = [int(np.sum(~np.all(np.isfinite(f), axis=1))) for f in loads]
    for j, c in enumerate("xyz"):
        for m, f, ls, k in zip(comparison.methods, loads, ("-", "--"), missing):
            none = f" ({k} of {len(f)} without an answer: {m.status})" if k and j == 0 else ""
            axes[0].plot(x, f[:, j], ls=ls, marker=marker, ms=4, lw=1, color=f"C{j}",
                         label=f"{m.method} f_{c}{none}")
        if truth is not None:
            axes[0].plot(x, np.atleast_2d(truth)[:, j], color="k", lw=0.6, marker=marker,
                         ms=2, label="truth" if j == 0 else None)
    gap = np.linalg.norm(loads[1] - loads[0], axis=1)
    axes[1].semilogy(x, np.maximum(gap, FLOOR), marker=marker or ".", ms=3, lw=0.5)
    if np.isfinite(gap).any():
        _log_ticks(axes[1])
    else:  # no reading answered by both: nothing to compare
        from matplotlib.ticker import NullLocator

        axes[1].yaxis.set_major_locator(NullLocator())
        axes[1].yaxis.set_minor_locator(NullLocator())
        axes[1].text(0.5, 0.5, "no reading answered by both methods", ha="center",
                     va="center", transform=axes[1].transAxes, fontsize=9)
    every = np.concatenate([f[np.isfinite(f)] for f in loads])
    if every.size:  # robust limits: a reading far off (a diverged fixed point) stays visible
        lo, hi = np.percentile(every, [1, 99])
        pad = 0.15 * (hi - lo) + 1e-9
        axes[0].set_ylim(lo - pad, hi + pad)
    axes[0].set_ylabel("estimated EE force [N]")
    axes[1].set_ylabel("|f(fixed point) - f(NLP)| [N]")
    axes[1].set_xlabel("time [s]" if times is not None else "reading")
    axes[0].legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # aside
    axes[0].set_title("load estimation: NLP against the article's fixed point (Fig. 5)")
    return fig


def _estimate_bars(comparison, loads, axes=None):
    """One reading: f_x, f_y, f_z of each method (and the truth) side by side as bars."""
    if axes is None:
        fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    else:
        ax = axes[0] if isinstance(axes, (list, tuple, np.ndarray)) else axes
    truth = comparison.nlp_result.true_load_N
    bars = [(m.method + f" ({m.status}{'' if np.all(np.isfinite(f[0])) else ': no answer'})",
             f[0]) for m, f in zip(comparison.methods, loads)]
    if truth is not None:
        bars.append(("truth", np.atleast_2d(truth)[0]))
    x, w = np.arange(3), 0.8 / len(bars)
    for i, (name, f) in enumerate(bars):
        ax.bar(x + (i - (len(bars) - 1) / 2) * w, np.nan_to_num(f), w, label=name,
               color="k" if name == "truth" else f"C{i}", alpha=0.85)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(x, ["f_x", "f_y", "f_z"])
    ax.set_ylabel("EE force [N]")
    ax.legend(fontsize=8)
    ax.set_title("one reading: the NLP against the article's fixed point (Fig. 5)")
    return ax.figure
