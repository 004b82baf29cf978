"""Nastran's K and KE methods over a list of reduced frequencies (Nastran's k = omega (REFC/2) / V).

At each listed k the K (V-g) eigenproblem ``[-omega^2 (GM + rho L^2 Q(ik) / (2 k^2)) + (1 + i g) GK] = 0``
is solved once (no iteration): each root gives omega, the structural damping g needed for harmonic
motion, and its own airspeed ``V = omega L / k``. Roots are numbered by frequency at the first k and
followed down the list by eigenvector correlation (one-to-one assignment). KE is Nastran's K method
without eigenvectors and damping matrix; here both are the same equations (GC is not used).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from .analysis import _checked_inputs
from .eigenproblem import EigenProblem
from .result import FlutterResult


def klist_analysis(structure_or_matrices: Any, aero: Any, refc: float, density: float,
                   kfreqs: Sequence[float] | np.ndarray, method: str = "K", nvalue: int | None = None
                   ) -> FlutterResult:
    """K / KE flutter at the listed reduced frequencies (> 0), in the given order.

    The result's ``velocity`` is root 1's airspeed at each k; every root's airspeed is in
    ``root_velocity`` (nk, nr). ``damping`` is the K method's g (negative: the structure needs
    less damping than it has; a crossing of g from negative to positive along increasing airspeed
    is a flutter point); ``kfreq`` is the listed k.
    """
    k = np.asarray(kfreqs, dtype=float).ravel()
    if k.size == 0 or np.any(k <= 0) or not np.all(np.isfinite(k)):
        raise ValueError("the K and KE methods need reduced frequencies > 0")
    _, (M, K, C), _, nr, _ = _checked_inputs(structure_or_matrices, aero, refc, density, [1.0], "K", nvalue, None)
    prob = EigenProblem(M, K, C, aero, refc, density, "K")
    L = prob.L
    P, X, _ = prob.eig(1.0, k)
    order = np.zeros((k.size, prob.n), dtype=int)
    order[0] = np.arange(prob.n)
    for i in range(1, k.size):     # follow each root by MAC against the previous k
        prev = X[i - 1][:, order[i - 1]]
        mac = np.abs(prev.conj().T @ X[i]) ** 2
        rows, cols = linear_sum_assignment(-mac)
        order[i, rows] = cols
    P = np.take_along_axis(P, order, axis=1)[:, :nr]
    X = np.take_along_axis(X, order[:, None, :], axis=2)[:, :, :nr]
    w = P.imag
    g = np.where(w > 0, 2 * P.real / np.where(w > 0, w, 1.0), 0.0)
    Vr = w * L / k[:, None]
    res = FlutterResult(method=method, velocity=Vr[:, 0].copy(), damping=g, frequency=w / (2 * np.pi),
                        kfreq=np.broadcast_to(k[:, None], g.shape).copy(), eigenvalue=P,
                        converged=w > 0, crossings=_crossings(Vr, g, w), divergences=np.zeros((0, 2)),
                        vectors=X, density=float(density), refc=float(refc),
                        warnings=["the K method ignores the viscous damping GC"] if np.any(C != 0) else [])
    res.root_velocity = Vr
    return res


def _crossings(Vr: np.ndarray, g: np.ndarray, w: np.ndarray) -> np.ndarray:
    """g from negative to positive as each root's airspeed increases, linearly interpolated."""
    out = []
    for r in range(g.shape[1]):
        o = np.argsort(Vr[:, r])
        v, gg, f = Vr[o, r], g[o, r], w[o, r] / (2 * np.pi)
        for i in range(len(v) - 1):
            if gg[i] < 0 <= gg[i + 1] and f[i] > 0 and f[i + 1] > 0:
                t = -gg[i] / (gg[i + 1] - gg[i])
                out.append((v[i] + t * (v[i + 1] - v[i]), f[i] + t * (f[i + 1] - f[i]), r + 1))
    return np.array(sorted(out), dtype=float).reshape(-1, 3)
