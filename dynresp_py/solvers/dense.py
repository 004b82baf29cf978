"""A small dense solve for the compiled kernels (the linear block's per-frequency systems, the
march's Newton steps).

numba's ``np.linalg.solve`` calls LAPACK, but compiling it into a kernel costs about 11 s at every
fresh install (measured: most of the march kernel's first compilation, for a branch taken only by
stiff loops); these systems are a few unknowns each, and the elimination below is the textbook
one (partial pivoting on the largest modulus).

Layer 5 (tests/test_layers.py): imported within ``solvers``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def lu_solve(Ar: np.ndarray, Ai: np.ndarray, x: np.ndarray) -> bool:  # pragma: no cover (compiled)
    """x (n, m) = A^-1 rhs for [A | rhs] = Ar + i Ai (n, n + m), overwritten: LU with partial pivoting
    (the largest |a|^2 of the column), every row operation a contiguous real loop, the back
    substitution in real arithmetic. False when A is exactly singular."""
    n, m = x.shape
    nw = n + m
    for c in range(n):
        p = c
        big = Ar[c, c] ** 2 + Ai[c, c] ** 2
        for r in range(c + 1, n):
            a = Ar[r, c] ** 2 + Ai[r, c] ** 2
            if a > big:
                big = a
                p = r
        if not big > 0.0:
            return False
        if p != c:
            for j in range(c, nw):
                t = Ar[c, j]
                Ar[c, j] = Ar[p, j]
                Ar[p, j] = t
                t = Ai[c, j]
                Ai[c, j] = Ai[p, j]
                Ai[p, j] = t
        pr = Ar[c, c] / big  # 1 / pivot
        pi = -Ai[c, c] / big
        for r in range(c + 1, n):
            lr = Ar[r, c] * pr - Ai[r, c] * pi
            li = Ar[r, c] * pi + Ai[r, c] * pr
            if lr != 0.0 or li != 0.0:
                for j in range(c + 1, nw):
                    Ar[r, j] -= lr * Ar[c, j] - li * Ai[c, j]
                    Ai[r, j] -= lr * Ai[c, j] + li * Ar[c, j]
    for j in range(m):
        for i in range(n - 1, -1, -1):
            ar = Ar[i, n + j]
            ai = Ai[i, n + j]
            for kk in range(i + 1, n):
                xr = x[kk, j].real
                xi = x[kk, j].imag
                ar -= Ar[i, kk] * xr - Ai[i, kk] * xi
                ai -= Ar[i, kk] * xi + Ai[i, kk] * xr
            dr = Ar[i, i]
            di = Ai[i, i]
            den = dr * dr + di * di
            x[i, j] = complex((ar * dr + ai * di) / den, (ai * dr - ar * di) / den)
    return True
