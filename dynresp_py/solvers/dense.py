"""Small dense solves for the compiled kernels: a batch of systems side by side (the linear block's
frequencies), or one system in one lane (the march's Newton steps).

numba's ``np.linalg.solve`` calls LAPACK, but compiling it into a kernel costs about 11 s at every
fresh install (measured: most of the march kernel's first compilation, for a branch taken only by
stiff loops); these systems are a few unknowns each, and the elimination below is the textbook
one (partial pivoting on the largest |a|^2 of the column, the back substitution in real
arithmetic). The systems' entries lie side by side (the lanes): each arithmetic step is one
contiguous loop over the batch, which the compiler vectorizes and whose independent lanes hide the
latency of a small system's dependent chain (measured against one system at a time with the same
operations: the 2-mode section's solves 1.7x faster, the 18-mode fin's 1.0x to 1.2x, random systems
of 18 to 200 modes 1.3x to 1.9x). A lane's result does not depend on the other lanes.

Layer 5 (tests/test_layers.py): imported within ``solvers``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def lu_solve_lanes(Ar: np.ndarray, Ai: np.ndarray, L: int, Xr: np.ndarray, Xi: np.ndarray) -> int:  # pragma: no cover
    """Lane f < ``L`` of ``Xr + i Xi`` (n, m, F) = A_f^-1 rhs_f for [A_f | rhs_f] = Ar + i Ai
    (n, n + m, F)[:, :, f], overwritten, by LU with partial pivoting lane by lane (lanes L..F-1 are
    not touched). Returns the first lane whose A is exactly singular, or -1 (that lane's X is not
    meaningful)."""
    n, nw = Ar.shape[0], Ar.shape[1]
    big = np.empty(L)
    piv = np.empty(L, dtype=np.int64)
    pr = np.empty(L)
    pi = np.empty(L)
    lr = np.empty(L)  # the multipliers of a row (work space of _eliminate_lanes)
    li = np.empty(L)
    bad = -1
    for c in range(n):
        for f in range(L):
            big[f] = Ar[c, c, f] ** 2 + Ai[c, c, f] ** 2
            piv[f] = c
        for r in range(c + 1, n):
            for f in range(L):
                a = Ar[r, c, f] ** 2 + Ai[r, c, f] ** 2
                if a > big[f]:
                    big[f] = a
                    piv[f] = r
        for f in range(L):
            if not big[f] > 0.0:
                if bad < 0 or f < bad:
                    bad = f
                big[f] = 1.0  # the lane goes on finite; it is reported
            p = piv[f]
            if p != c:
                for j in range(c, nw):
                    t = Ar[c, j, f]
                    Ar[c, j, f] = Ar[p, j, f]
                    Ar[p, j, f] = t
                    t = Ai[c, j, f]
                    Ai[c, j, f] = Ai[p, j, f]
                    Ai[p, j, f] = t
            pr[f] = Ar[c, c, f] / big[f]  # 1 / pivot
            pi[f] = -Ai[c, c, f] / big[f]
        _eliminate_lanes(Ar, Ai, L, c, pr, pi, lr, li)
    _back_substitute_lanes(Ar, Ai, L, Xr, Xi)
    return bad


@njit(cache=True, error_model="numpy")
def _eliminate_lanes(Ar: np.ndarray, Ai: np.ndarray, L: int, c: int, pr: np.ndarray, pi: np.ndarray,
                     lr: np.ndarray, li: np.ndarray) -> None:  # pragma: no cover (compiled)
    """The rows below pivot row c minus their multiple of it, lanes 0..L-1 (1 / pivot = pr + i pi;
    ``lr + i li`` (L,) the work space of a row's multipliers). A lane whose multiplier is 0 is
    updated too: subtracting 0 times a finite entry leaves it as it is."""
    n, nw = Ar.shape[0], Ar.shape[1]
    for r in range(c + 1, n):
        for f in range(L):
            lr[f] = Ar[r, c, f] * pr[f] - Ai[r, c, f] * pi[f]
            li[f] = Ar[r, c, f] * pi[f] + Ai[r, c, f] * pr[f]
        for j in range(c + 1, nw):
            for f in range(L):
                Ar[r, j, f] -= lr[f] * Ar[c, j, f] - li[f] * Ai[c, j, f]
                Ai[r, j, f] -= lr[f] * Ai[c, j, f] + li[f] * Ar[c, j, f]


@njit(cache=True, error_model="numpy")
def _back_substitute_lanes(Ar: np.ndarray, Ai: np.ndarray, L: int, Xr: np.ndarray,
                           Xi: np.ndarray) -> None:  # pragma: no cover (compiled)
    """X (n, m, F) from the factored [U | rhs'] of lanes 0..L-1 (the last unknown first)."""
    n, nw = Ar.shape[0], Ar.shape[1]
    sr = np.empty(L)
    si = np.empty(L)
    for j in range(nw - n):
        for i in range(n - 1, -1, -1):
            for f in range(L):
                sr[f] = Ar[i, n + j, f]
                si[f] = Ai[i, n + j, f]
            for kk in range(i + 1, n):
                for f in range(L):
                    xr = Xr[kk, j, f]
                    xi = Xi[kk, j, f]
                    sr[f] -= Ar[i, kk, f] * xr - Ai[i, kk, f] * xi
                    si[f] -= Ar[i, kk, f] * xi + Ai[i, kk, f] * xr
            for f in range(L):
                dr = Ar[i, i, f]
                di = Ai[i, i, f]
                den = dr * dr + di * di
                Xr[i, j, f] = (sr[f] * dr + si[f] * di) / den
                Xi[i, j, f] = (si[f] * dr - sr[f] * di) / den
