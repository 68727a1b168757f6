"""One set of array operations for numpy (batched) and CasADi (SX, MX, DM).

Every model function picks its ops from its inputs with :func:`ops_for`, so the same code
evaluates numbers (numpy arrays with leading batch dimensions ``(..., n)``) and builds CasADi
graphs (column vectors).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def is_casadi(*xs) -> bool:
    """True when any of ``xs`` is a CasADi matrix (SX, MX or DM)."""
    for x in xs:  # a loop, not any(): this runs thousands of times per answer checked
        if isinstance(x, CASADI_TYPES):
            return True
    return False


@functools.lru_cache(maxsize=256)
def _index_array(idx: tuple) -> np.ndarray:
    a = np.array(idx, dtype=np.intp)
    a.setflags(write=False)
    return a


def index_array(idx) -> np.ndarray:
    """Positions ``idx`` (a tuple, range or list of ints) as an index array, cached: numpy's
    ``a.take(i, axis)`` costs a tenth of ``a[..., list(i)]`` on a small array."""
    return _index_array(idx if isinstance(idx, tuple) else tuple(idx))


class NumpyOps:
    """numpy, batched: the last axis is the vector, leading axes are a batch."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    sqrt = staticmethod(np.sqrt)
    arctan2 = staticmethod(np.arctan2)
    arccos = staticmethod(np.arccos)

    @staticmethod
    def asarray(x):
        return np.asarray(x, float)

    @staticmethod
    def cross(a, b):
        if np.ndim(a) == 1 and np.ndim(b) == 1:  # np.cross is slow on two 3-vectors
            return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                             a[0] * b[1] - a[1] * b[0]])
        a, b = np.asarray(a, float), np.asarray(b, float)  # batched: the components, as above
        a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
        b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
        return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)

    @staticmethod
    def matrix(rows):
        if all(np.ndim(x) == 0 for r in rows for x in r):  # one pose: the fast path
            return np.array(rows, dtype=float)
        flat = np.broadcast_arrays(*[np.asarray(x, float) for r in rows for x in r])
        return np.stack(flat, axis=-1).reshape(flat[0].shape + (len(rows), len(rows[0])))

    @staticmethod
    def vstack(parts):
        """Concatenate vectors along the last axis (broadcasting the batch)."""
        parts = [np.asarray(x, float) for x in parts]
        if all(x.ndim == 1 for x in parts):
            return np.concatenate(parts)
        parts = [x[..., None] if x.ndim == 0 else x for x in parts]
        lead = np.broadcast_shapes(*[np.shape(x)[:-1] for x in parts])
        return np.concatenate([np.broadcast_to(x, lead + np.shape(x)[-1:]) for x in parts],
                              axis=-1)

    @staticmethod
    def stack(entries):
        """A vector (..., n) from n scalars (or batches of them)."""
        return np.stack(np.broadcast_arrays(*[np.asarray(x, float) for x in entries]), axis=-1)

    @staticmethod
    def hstack(cols):
        if all(np.ndim(x) == 1 for x in cols):
            return np.column_stack(cols)
        return np.stack(np.broadcast_arrays(*cols), axis=-1)

    @staticmethod
    def eye(n):
        return np.eye(n)

    @staticmethod
    def entry(q, i):
        return q[..., i]

    @staticmethod
    def select(v, idx):
        return np.asarray(v).take(index_array(idx), axis=-1)

    @staticmethod
    def translation(T):
        return T[..., :3, 3]

    @staticmethod
    def z_axis(T):
        return T[..., :3, 2]

    @staticmethod
    def rows(M, idx):
        """Rows ``idx`` of matrices (..., m, n)."""
        return np.asarray(M).take(index_array(idx), axis=-2)

    @staticmethod
    def cols(M, idx):
        return M[..., :, list(idx)]

    @staticmethod
    def transpose(M):
        return np.swapaxes(M, -1, -2)

    @staticmethod
    def matvec(M, v):
        return np.einsum("...ij,...j->...i", M, v)

    @staticmethod
    def solve(A, b):
        return np.linalg.solve(A, b[..., None])[..., 0]


class CasadiOps:
    """CasADi: column vectors and matrices (SX, MX or DM), no batch axis."""

    cos = staticmethod(ca.cos)
    sin = staticmethod(ca.sin)
    sqrt = staticmethod(ca.sqrt)
    arctan2 = staticmethod(ca.atan2)
    arccos = staticmethod(ca.acos)
    cross = staticmethod(ca.cross)

    @staticmethod
    def asarray(x):
        return x

    @staticmethod
    def matrix(rows):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])

    @staticmethod
    def vstack(parts):
        return ca.vertcat(*parts)

    @staticmethod
    def stack(entries):
        return ca.vertcat(*entries)

    @staticmethod
    def hstack(cols):
        return ca.horzcat(*cols)

    @staticmethod
    def eye(n):
        return ca.DM.eye(n)

    @staticmethod
    def entry(q, i):
        return q[i]

    @staticmethod
    def select(v, idx):
        return ca.vertcat(*[v[i] for i in idx])

    @staticmethod
    def translation(T):
        return T[:3, 3]

    @staticmethod
    def z_axis(T):
        return T[:3, 2]

    @staticmethod
    def rows(M, idx):
        return ca.vertcat(*[M[i, :] for i in idx])

    @staticmethod
    def cols(M, idx):
        return ca.horzcat(*[M[:, i] for i in idx])

    @staticmethod
    def transpose(M):
        return M.T

    @staticmethod
    def matvec(M, v):
        return ca.mtimes(M, v)

    @staticmethod
    def solve(A, b):
        return ca.solve(A, b)


def ops_for(*xs):
    """:class:`CasadiOps` when any input is a CasADi matrix, else :class:`NumpyOps`."""
    return CasadiOps if is_casadi(*xs) else NumpyOps
