"""Static divergence: the airspeeds where GK - q Re Q(0) becomes singular.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def static_divergence(K: np.ndarray, aero: Any, rho: float) -> list[tuple[float, np.ndarray]]:
    """Static divergence: real q > 0 with det(GK - q Re Q(0)) = 0; returns (V, unit mode) pairs."""
    from scipy.linalg import eig

    Q0 = aero.q_matrix(np.array([0.0]))[0].real
    if not np.any(Q0):
        return []
    lam, X = eig(K, Q0)
    out = []
    for i, lq in enumerate(lam):
        if not np.isfinite(lq) or lq.real <= 0 or abs(lq.imag) > 1e-9 * abs(lq):
            continue
        x = X[:, i] / np.linalg.norm(X[:, i])
        out.append((float(np.sqrt(2.0 * lq.real / rho)), x.astype(complex)))
    out.sort(key=lambda t: t[0])
    return out


