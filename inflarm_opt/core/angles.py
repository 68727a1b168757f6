"""Angle helpers every job shares: wrapping, whole turns, the nearest IK branch."""

from __future__ import annotations

import math

import numpy as np

TURN = 2 * math.pi


def wrap_angle(a):
    """Angles to [-pi, pi) (floats or arrays)."""
    return (np.asarray(a, float) + math.pi) % TURN - math.pi


def into_limits(motor_rad, limits):
    """Motor angles (..., n) shifted by whole turns into their limits where they fit.

    Where no shift fits, the one nearest to the limits; among fitting shifts, the one nearest
    to the middle of the limits. ``limits`` None: unchanged.
    """
    out = np.array(motor_rad, float)
    if limits is None:
        return out
    for j, (lo, hi) in enumerate(limits):
        cands = out[..., j, None] + TURN * np.arange(-3, 4)
        gap = np.maximum(lo - cands, 0) + np.maximum(cands - hi, 0)
        key = np.where(gap > 0, 1e9 + gap, np.abs(cands - 0.5 * (lo + hi)))  # fits first
        out[..., j] = np.take_along_axis(cands, np.argmin(key, axis=-1)[..., None], -1)[..., 0]
    return out


def unwrap_path(motor_rad, limits=None):
    """A path of motor angles (N, n) without jumps of whole turns.

    Without limits each motor is unwrapped along the path (no step above pi), the first
    sample in [-pi, pi); with limits each motor's whole path is moved by whole turns towards
    the middle of its limits.
    """
    a = np.unwrap(np.asarray(motor_rad, float), axis=0)
    if limits is None:
        return a + (wrap_angle(a[0]) - a[0])
    for j, (lo, hi) in enumerate(limits):
        turns = np.round((0.5 * (lo + hi) - 0.5 * (a[:, j].min() + a[:, j].max())) / TURN)
        a[:, j] += TURN * turns
    return a


def angle_gap(a, b) -> np.ndarray:
    """Largest wrapped difference |a - b| over the last axis, rad."""
    return np.max(np.abs(wrap_angle(np.asarray(a, float) - np.asarray(b, float))), axis=-1)


def nearest_branch(branches, motor_rad):
    """The branch (n,) of ``branches`` (k, n) nearest to ``motor_rad`` in wrapped angle (the
    largest angle's gap; of branches tied in it to 1e-9 rad, the nearest in all the angles:
    when the yaw's gap is the largest, every branch ties in it, and the first listed had been
    taken, elbow down for an elbow-up answer), shifted by whole turns next to it; None when
    there are no branches."""
    branches = np.asarray(branches, float)
    if branches.size == 0 or not np.all(np.isfinite(motor_rad)):
        return None
    m = np.asarray(motor_rad, float)
    d = wrap_angle(branches - m)
    gap = np.abs(d).max(axis=-1)
    tied = gap <= gap.min() + BRANCH_TIE_RAD
    b = branches[int(np.argmin(np.where(tied, np.linalg.norm(d, axis=-1), np.inf)))]
    return m + wrap_angle(b - m)


#: Branches whose largest angle gap to a point agree to this are tied (nearest_branch), rad.
BRANCH_TIE_RAD = 1e-9


def follow_branch(branches, start_rad, free_first=None) -> np.ndarray:
    """Along a path of branch sets (N, k, n): per sample the branch nearest (in wrapped angle)
    to the previous sample's choice, shifted by whole turns next to it (N, n); the first is
    the one nearest to ``start_rad``. The sample-by-sample form of :func:`nearest_branch`.

    ``free_first`` (N,) bool: samples whose first angle is free (a target on the yaw axis:
    any yaw reaches it); there the first angle is the previous sample's and the branch is the
    one nearest in the other angles, so a path through the axis keeps its yaw instead of
    jumping to the branch sets' placeholder.

    Vectorized by runs: once a branch is chosen, the path is taken to stay on it (its angles
    unwrapped), and one batched test finds the first sample where another branch is nearer
    to the previous sample; the run ends there and a new one starts (the same choices as the
    sample-by-sample loop, to round-off)."""
    B = np.asarray(branches, float)
    N, n = B.shape[0], B.shape[2]
    free = np.zeros(N, bool) if free_first is None else np.asarray(free_first, bool)
    if free.any():  # the runs between the free samples, each free sample set by hand
        out = np.empty((N, n))
        prev = np.asarray(start_rad, float)
        cuts = np.flatnonzero(free)
        i = 0
        for c in list(cuts) + [N]:
            if c > i:
                out[i:c] = follow_branch(B[i:c], prev)
                prev = out[c - 1]
            if c < N:
                d = (B[c] - prev + math.pi) % TURN - math.pi
                j = int(np.argmin(np.abs(d[:, 1:]).max(axis=1)))
                out[c] = prev + d[j]
                out[c, 0] = prev[0]
                prev = out[c]
            i = c + 1
        return out
    out = np.empty((N, n))
    prev = np.asarray(start_rad, float)
    i = 0
    while i < N:
        d = (B[i] - prev + math.pi) % TURN - math.pi
        j = int(np.argmin(np.abs(d).max(axis=1)))
        steps = (np.diff(B[i:, j], axis=0) + math.pi) % TURN - math.pi
        path = prev + d[j] + np.concatenate([np.zeros((1, n)), np.cumsum(steps, axis=0)])
        path = B[i:, j] + TURN * np.round((path - B[i:, j]) / TURN)  # whole turns exactly
        D = (B[i + 1:] - path[:-1, None, :] + math.pi) % TURN - math.pi
        gaps = np.abs(D).max(axis=2)  # (samples, k)
        off = np.flatnonzero(np.argmin(gaps, axis=1) != j)
        stop = N if not off.size else i + 1 + int(off[0])
        out[i:stop] = path[:stop - i]
        prev, i = out[stop - 1], stop
    return out


def nearest_branches(branches, motor_rad) -> np.ndarray:
    """Per sample (N, k, n) the branch nearest to ``motor_rad[i]`` (N, n), shifted by whole
    turns next to it (N, n); NaN where ``motor_rad`` is not finite. :func:`nearest_branch`,
    batched."""
    B, M = np.asarray(branches, float), np.asarray(motor_rad, float)
    d = (B - M[:, None, :] + math.pi) % TURN - math.pi
    j = np.argmin(np.abs(d).max(axis=2), axis=1)
    out = M + d[np.arange(len(M)), j]
    out[~np.all(np.isfinite(M), axis=1)] = np.nan
    return out


def halton(n: int, dims: int) -> np.ndarray:
    """The first n points (n, dims) of the Halton sequence in [0, 1)^dims (bases 2, 3, 5...):
    a deterministic, evenly spread seed set."""
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29][:dims]
    out = np.zeros((int(n), dims))
    for d, base in enumerate(primes):
        for i in range(int(n)):
            f, x, k = 1.0, 0.0, i + 1
            while k:
                f /= base
                x += f * (k % base)
                k //= base
            out[i, d] = x
    return out
