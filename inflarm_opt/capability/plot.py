"""Map figures: heat maps of the minimum pressure (or the maximum payload) on grid slices."""

from __future__ import annotations

import numpy as np

from ..core.status import Status

#: z slices drawn one per panel up to this many; beyond, three orthogonal mid slices.
MAX_Z_PANELS = 4


def _slices(r):
    """(title, horizontal axis, vertical axis, index) per panel: the grid's plane when one
    axis is a single value, z slices of a 3D grid (up to :data:`MAX_Z_PANELS`), else three
    orthogonal mid slices."""
    nx, ny, nz = r.shape
    names = [a for a, n in zip("xyz", r.shape) if n > 1]
    if len(names) <= 2:
        h, v = (names + [a for a in "xyz" if a not in names])[:2] if len(names) == 2 else \
            ((names[0], next(a for a in "xyz" if a != names[0])) if names else ("x", "y"))
        fixed = [a for a in "xyz" if a not in (h, v)][0]
        value = {"x": r.x_m, "y": r.y_m, "z": r.z_m}[fixed][0]
        ix = tuple(slice(None) if a in (h, v) else 0 for a in "xyz")
        return [(f"{fixed} = {value:.3g} m", h, v, ix)]
    if nz <= MAX_Z_PANELS:
        return [(f"z = {r.z_m[k]:.3g} m", "x", "y", (slice(None), slice(None), k))
                for k in range(nz)]
    i, j, k = nx // 2, ny // 2, nz // 2
    return [(f"z = {r.z_m[k]:.3g} m", "x", "y", (slice(None), slice(None), k)),
            (f"y = {r.y_m[j]:.3g} m", "x", "z", (slice(None), j, slice(None))),
            (f"x = {r.x_m[i]:.3g} m", "y", "z", (i, slice(None), slice(None)))]


#: Contour labels closer than this (a share of the axes' size) to another are moved along
#: their line, or left out.
MIN_LABEL_GAP = 0.12
#: ... and kept this share of the axes' size inside its edges.
LABEL_MARGIN = 0.06


def _label_once(ax, cs, fmt):
    """One label per contour level (matplotlib labels every piece, and where the lines crowd
    the labels overlap): at the point of its lines nearest the middle of its longest line that
    lies inside the axes (LABEL_MARGIN) and MIN_LABEL_GAP away from the labels placed; left out
    when there is none (the payload map's 80 N and 100 N labels had been printed over each
    other)."""
    lo = np.array([min(ax.get_xlim()), min(ax.get_ylim())], float)
    scale = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim())], float)
    scale[~(scale > 0)] = 1.0
    spots = []
    for segs in cs.allsegs:
        lines = [np.asarray(g, float) for g in segs if len(g) >= 2]
        if not lines:
            continue
        longest = max(lines, key=len)
        middle = longest[len(longest) // 2]
        pts = np.vstack(lines)
        rel = (pts - lo) / scale  # inside the axes' inner part: a label at an edge is cut
        ok = np.all((rel > LABEL_MARGIN) & (rel < 1 - LABEL_MARGIN), axis=1)
        if spots:
            gap = np.min(np.linalg.norm((pts[:, None, :] - np.array(spots)[None]) / scale,
                                        axis=2), axis=1)
            ok &= gap >= MIN_LABEL_GAP
        if ok.any():  # the candidate nearest the middle of the longest line
            near = np.linalg.norm((pts - middle) / scale, axis=1)
            spots.append(tuple(pts[int(np.argmin(np.where(ok, near, np.inf)))]))
    if spots:
        ax.clabel(cs, fmt=fmt, fontsize=7, manual=spots)


def _round_levels(lo, hi, n=3):
    """About ``n`` round numbers strictly between lo and hi (1, 2 or 5 times a power of 10)."""
    span = (hi - lo) / (n + 1)
    if not span > 0:
        return []
    mag = 10 ** np.floor(np.log10(span))
    step = min((m * mag for m in (1, 2, 5, 10)), key=lambda s_: abs(s_ - span))
    first = np.ceil(lo / step) * step
    return [float(v) for v in np.arange(first, hi, step) if lo < v < hi]


def plot_map(r, robot):
    """One heat map per slice: the quantity (colour, with its unit), contour lines at the
    robot's tested pressures (min_pressure maps), the reach boundary (dashed: where points stop
    being reachable), the points in reach without an answer in grey (their statuses in the
    title), equal axes."""
    import matplotlib.pyplot as plt

    panels = _slices(r)
    axes = {"x": r.x_m, "y": r.y_m, "z": r.z_m}
    pressure = r.quantity == "min_pressure"
    st = r.point_status
    if pressure:
        shown = (st == Status.SOLVED.value) | (st == Status.PRESSURE_EXCEEDED.value)
        values, label, cmap = np.where(shown, r.pressure_kPa, np.nan), "minimum pressure [kPa]", \
            "viridis"
    else:
        shown = st == Status.SOLVED.value
        values, label, cmap = np.where(shown, r.payload_N, np.nan), "maximum payload [N]", \
            "magma"
    reach = st != Status.UNREACHABLE.value  # the dashed boundary: the reach, as the README
    failed = reach & ~shown  # says (it had followed the answers: a torque-limited ring was
    # drawn as the reach, its points white like the unreachable ones); these are grey
    finite = values[np.isfinite(values)]
    # robust colour limits: the 1st to 99th percentile (beyond them the colours saturate)
    vmin, vmax = (float(np.percentile(finite, 1)), float(np.percentile(finite, 99))) \
        if finite.size else (0.0, 1.0)
    if not vmax > vmin:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    what = _what(r, pressure)
    varying = [a for a, n in zip("xyz", r.shape) if n > 1]
    if len(varying) <= 1:  # a line or a point: the quantity against the coordinate
        return _profile(r, values, label, varying[0] if varying else None, axes, what)
    fig, axs = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (title, h, v, ix) in zip(axs[0], panels):
        H, V = axes[h], axes[v]
        img = values[ix]
        if "xyz".index(h) < "xyz".index(v):
            img = img.T  # rows: the vertical axis
        mesh = ax.pcolormesh(H, V, img, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
        grey = np.where(failed[ix], 1.0, np.nan)
        grey = grey.T if "xyz".index(h) < "xyz".index(v) else grey
        if np.isfinite(grey).any():
            from matplotlib.colors import ListedColormap

            ax.pcolormesh(H, V, grey, shading="nearest", cmap=ListedColormap(["0.72"]))
        if len(H) > 1 and len(V) > 1:
            if np.isfinite(img).sum() > 3:
                if pressure:  # the tested pressures
                    levels, fmt = [p for p in robot.tested_pressures_kPa if vmin < p < vmax], \
                        "%g kPa"
                else:  # a few round payload levels inside the colour range
                    levels, fmt = _round_levels(vmin, vmax), "%g N"
                if levels:
                    cs = ax.contour(H, V, img, levels=levels, colors="white", linewidths=0.8)
                    _label_once(ax, cs, fmt)
            mask = reach[ix].astype(float)
            mask = mask.T if "xyz".index(h) < "xyz".index(v) else mask
            if 0 < mask.mean() < 1:
                ax.contour(H, V, mask, levels=[0.5], colors="black", linestyles="--",
                           linewidths=1.0)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{h} [m]")
        ax.set_ylabel(f"{v} [m]")
        ax.set_title(title)
        fig.colorbar(mesh, ax=ax, label=label, shrink=0.85, extend="both")
    # two lines: one had widened the figure past its panels, the map squeezed in its middle
    kinds = sorted({str(x) for x in st[failed]})
    grey_note = f"; grey: in reach, no answer ({', '.join(kinds)})" if kinds else ""
    fig.suptitle(f"{label.split(' [')[0]} over the workspace; dashed: the reach"
                 f"{grey_note}\n({what}, safety factor {r.safety_factor:g})", fontsize=10)
    fig.tight_layout()
    return fig


def _what(r, pressure: bool) -> str:
    """The load a map is for: the load (min_pressure), or the preload with the payload's
    direction and the operating pressure (max_payload)."""
    def vec(v, digits):  # [0, 10, -15], not numpy's "[  0.  10. -15.]"
        return "[" + ", ".join(f"{float(x):.{digits}g}" for x in v) + "]"

    if pressure:
        return f"load {vec(r.load_N, 4)} N"
    return (f"preload {vec(r.load_N, 4)} N"
            + ("" if r.payload_direction is None else f", along {vec(r.payload_direction, 3)}")
            + ("" if r.operating_pressure_kPa is None else
               f", at {r.operating_pressure_kPa:g} kPa"))


def _profile(r, values, label, axis, axes, what):
    """A line grid (or one point): the quantity against the coordinate that varies, the points
    without an answer marked with their status (a heat map of one row shows nothing)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    y = values.ravel()
    st = r.point_status.ravel()
    c = axes[axis] if axis is not None else np.zeros(1)
    ok = np.isfinite(y)
    ax.plot(c[ok], y[ok], "o-", color="tab:blue", label=label.split(" [")[0])
    for i in np.flatnonzero(ok):
        if len(c) <= 12:
            ax.annotate(f"{y[i]:.4g}", (c[i], y[i]), textcoords="offset points", xytext=(0, 6),
                        ha="center", fontsize=8)
    base = np.nanmin(y) if ok.any() else 0.0
    for s_ in sorted(set(st[~ok].tolist())):
        m = ~ok & (st == s_)
        ax.plot(c[m], np.full(m.sum(), base), "x", ms=8, label=f"no answer: {s_}")
    fixed = ", ".join(f"{a} = {axes[a][0]:.3g} m" for a in "xyz" if a != axis)
    ax.set_xlabel(f"{axis} [m]" if axis is not None else "the one grid point")
    if axis is None:
        ax.set_xticks([0.0])
        ax.set_xticklabels([fixed])
    ax.set_ylabel(label)
    ax.set_title(fixed if axis is not None else "", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(f"{label.split(' [')[0]} along the grid ({what}, safety factor"
                 f" {r.safety_factor:g})", fontsize=10)
    fig.tight_layout()
    return fig
