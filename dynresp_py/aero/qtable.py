"""Tabulated generalized aerodynamic forces Q(ik) and their interpolation.

The generalized aerodynamic force is ``q Q(ik) xi`` with q = RHO V^2 / 2 and
k = omega REFC / (2 V). Between tabulated k, Q is interpolated by the not-a-knot cubic
spline in k through the table (real and imaginary parts; ``interp="linear"`` gives the
piecewise-linear interpolation instead). Above the highest k the last value is held (the
caller, which knows the highest k its analysis needs, warns: a table object holds no per-run
state, so one table can serve many runs).

Why a spline: the IOM's response converges as DT^2 only while the interpolation error of Q
stays below its discretization error. Linear interpolation errs by ~ h^2/8 |Q''| for a table
step h in k; a cubic spline by ~ h^4 |Q''''| / 384, so a table that is smooth on its own grid
(e.g. a k step of 0.01-0.05 for a doublet-lattice or Theodorsen Q) is interpolated far below the
IOM's error (see docs/aero-tables.md).

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

import hashlib

import numpy as np
from numba import njit

INTERPOLATIONS = ("cubic", "linear")


class TabulatedAero:
    """Q(ik) from a table: ``k`` (nk,) strictly increasing from 0, ``qhh`` (nk, n, n) complex.

    ``interp`` is ``"cubic"`` (not-a-knot cubic spline in k, the default) or ``"linear"``.
    """

    def __init__(self, k: np.ndarray, qhh: np.ndarray, source: str = "", interp: str = "cubic") -> None:
        if interp not in INTERPOLATIONS:
            raise ValueError(f"interp must be one of {INTERPOLATIONS}, got {interp!r}")
        self.k = np.asarray(k, dtype=float)
        self.qhh = np.asarray(qhh, dtype=complex)
        self.source = source
        self.interp = interp
        self._flat = self.qhh.reshape(len(self.k), -1)
        self._key = hashlib.sha1(self.k.tobytes() + self.qhh.tobytes() + interp.encode()).hexdigest()
        self._coef: np.ndarray | None = None

    @property
    def k_max(self) -> float:
        """Highest tabulated reduced frequency."""
        return float(self.k[-1])

    @property
    def n(self) -> int:
        """The number of modal coordinates."""
        return self.qhh.shape[1]

    def cache_key(self) -> str:
        """A hash of the table and its interpolation (for reusing linear-block solutions)."""
        return self._key

    def _coefficients(self) -> np.ndarray:
        """The piecewise-cubic coefficients (4 (nk-1), n, n): entry 4 j + p multiplies (k - k_j)^p
        on [k_j, k_j+1] (computed once)."""
        if self._coef is None:
            nk, n = len(self.k), self.n
            if nk == 1:
                c = np.zeros((4, 1, n * n), dtype=complex)
                c[0, 0] = self._flat[0]
            elif self.interp == "linear" or nk == 2:
                c = np.zeros((4, nk - 1, n * n), dtype=complex)
                c[0] = self._flat[:-1]
                c[1] = np.diff(self._flat, axis=0) / np.diff(self.k)[:, None]
            else:
                from scipy.interpolate import CubicSpline

                cs = CubicSpline(self.k, self._flat, axis=0, bc_type="not-a-knot")
                c = cs.c[::-1]  # scipy: highest power first
            self._coef = np.ascontiguousarray(c.transpose(1, 0, 2)).reshape(-1, n, n)
        return self._coef

    def q_terms(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Q(ik_f) = sum_p c[f, p] B[idx[f, p]]`` (see :func:`dynresp_py.aero.base.q_terms`)."""
        k = np.ascontiguousarray(np.atleast_1d(np.asarray(k, dtype=float)))
        c = np.empty((k.size, 4), dtype=complex)
        idx = np.empty((k.size, 4), dtype=np.int64)
        if len(self.k) == 1:  # one k: Q is constant
            c[:] = 0.0
            c[:, 0] = 1.0
            idx[:] = np.arange(4)
        else:
            _cubic_terms(self.k, k, c, idx)
        return c, idx, self._coefficients()

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        """Q at reduced frequencies ``k`` (nk_out,) -> (nk_out, n, n) complex."""
        c, idx, B = self.q_terms(k)
        return np.einsum("fp,fpij->fij", c, B[idx])

    def warnings(self) -> list[str]:
        """No standing warnings (the k range is checked by the analysis that needs it)."""
        return []


@njit(cache=True, error_model="numpy")
def _cubic_terms(knots: np.ndarray, k: np.ndarray, c: np.ndarray, idx: np.ndarray) -> None:  # pragma: no cover
    """The terms of :meth:`TabulatedAero.q_terms` at the reduced frequencies ``k`` (nf,) for the
    table's ``knots`` (nk >= 2, increasing): k clipped to the table (the last value held), its
    interval j (the last knot <= k, at most nk - 2), ``c[f] = (1, d, d^2, d^3)`` with d = k - k_j
    and ``idx[f, p] = 4 j + p``. One pass: the interval search walks on from the previous
    frequency's while k increases (the FFT grid), a bisection otherwise."""
    nk = knots.size
    lo_k, hi_k = knots[0], knots[nk - 1]
    i = 0  # the number of knots <= x (x >= knots[0]: i >= 1)
    prev = -np.inf
    for f in range(k.size):
        x = min(max(k[f], lo_k), hi_k)
        if x < prev:  # not increasing: bisect for the first knot > x
            a, b = 0, nk
            while a < b:
                m = (a + b) // 2
                if knots[m] <= x:
                    a = m + 1
                else:
                    b = m
            i = a
        while i < nk and knots[i] <= x:
            i += 1
        prev = x
        j = min(i - 1, nk - 2)
        d = x - knots[j]
        d2 = d * d
        c[f, 0] = 1.0
        c[f, 1] = d
        c[f, 2] = d2
        c[f, 3] = d2 * d
        for p in range(4):
            idx[f, p] = 4 * j + p
