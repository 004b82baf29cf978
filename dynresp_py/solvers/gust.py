"""The response of the linear block to a GUST: ``X_g(omega) = A(i omega)^-1 q Q_hg(ik) W_g(omega) / V``.

``W_g = rfft(w_g(t_n))`` is the spectrum of the gust velocity at x = 0 (the phase lags of the
aerodynamic parts are in ``Q_hg``), ``A(i omega) = -omega^2 GM + i omega GC + GK - q Q(ik)``
as in the linear block. It is added to the response to the DFORCE cards (``run_model``) before
the time march, like the DFORCE spectrum.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from ..model.model import Model
from .dynamic import solve_dynamic


def gust_force_spectrum(model: Model, omega: np.ndarray) -> np.ndarray:
    """The gust's generalized force spectrum ``q Q_hg(ik) W_g(omega) / V`` (nf, n) complex."""
    g = model.gust
    assert g is not None and model.window is not None
    W = sfft.rfft(g.samples)
    k = omega * model.refc / (2.0 * model.velocity)
    return model.q / model.velocity * g.aero.column(k) * W[:, None]


def gust_response(model: Model, omega: np.ndarray) -> np.ndarray:
    """Modal response spectrum ``A^-1 F_g`` (nf, n) complex to the deck's gust (same FFT grid as the block)."""
    return solve_dynamic(model, omega, gust_force_spectrum(model, omega))
