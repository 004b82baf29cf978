"""Solves with the linear block's dynamic matrix for extra excitations (gusts, initial conditions).

``A(i omega) = -omega^2 GM + i omega GC + GK - q Q(ik)``, k = omega REFC / (2 V), assembled in
chunks of frequencies so that the (chunk, n, n) stack stays within a fixed memory budget.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import numpy as np

from ..model.model import Model

CHUNK_BYTES = 64 * 2**20


def solve_dynamic(model: Model, omega: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The modal response spectrum ``A(i omega)^-1 F`` (nf, n) complex of a generalized-force
    spectrum ``F`` (nf, n) on the FFT frequencies ``omega`` (rad/s) of the run."""
    st, n = model.structure, model.n
    out = np.empty_like(F, dtype=complex)
    chunk = max(16, int(CHUNK_BYTES // (16 * n * n * 3)))
    aero = model.aero if (model.aero is not None and model.q > 0.0) else None
    for i0 in range(0, omega.size, chunk):
        om = omega[i0:i0 + chunk]
        A = -(om**2)[:, None, None] * st.GM + 1j * om[:, None, None] * st.GC + st.GK
        if aero is not None:
            A = A - model.q * aero.q_matrix(om * model.refc / (2.0 * model.velocity))
        out[i0:i0 + chunk] = np.linalg.solve(A, F[i0:i0 + chunk, :, None])[..., 0]
    return out
