"""Initial conditions (MODEIC) as an equivalent generalized impulse on the linear block.

The IOM's linear block is solved in the frequency domain over a window whose response starts
at rest. A structure that is at modal displacement ``q0`` and velocity ``v0`` at t0 (and at
rest before) is the response to the generalized force

    f(t) = GM (v0 delta(t - t0) + q0 delta'(t - t0)) + GC q0 delta(t - t0),

since integrating ``GM q'' + GC q' + GK q = f`` across t0 gives the jump ``q(t0+) = q0`` and
``q'(t0+) = v0``. Its spectrum on the window's FFT grid is ``(GM (v0 + i omega q0) + GC q0)
e^{-i omega t0} / dt`` in the units of the sampled forces (a unit impulse is one sample of 1/dt);
the response is ``A(omega)^-1`` of it, with the aerodynamics in A: the air is at rest before t0
and sees the jump, as in a release test. An initial velocity is a kink of the displacement at t0
and an initial displacement a jump. A jump has a spectrum that falls like 1/omega,
so its band-limited samples would ring (Gibbs) and take half the jump at t0; a kink errs by
O(DT) at t0. The jump is
therefore split off: with the reference decay ``s(t) = (1 + a t) e^{-a t}`` for t >= t0 (s = 1,
s' = 0 at t0; ``a = 40 / window length``, so s has vanished at the window's end), and
``s_v(t) = t e^{-a t}`` (s_v = 0, s_v' = 1 at t0), the response is ``q0 s + v0 s_v`` (their
samples, exact, through their own DFT) plus the remainder ``A^-1 F - q0 S - v0 S_v`` (S, S_v
the continuous transforms), continuous in value and slope at t0, whose band-limited samples
converge at second order in DT (docs/excitation.md).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import numpy as np

from ..model.model import Model
from .dynamic import solve_dynamic


def initial_force_spectrum(model: Model, omega: np.ndarray) -> np.ndarray:
    """The equivalent impulse's spectrum (nf, n) complex on the window's FFT grid (see the module)."""
    st, w = model.structure, model.window
    assert model.initial is not None and w is not None
    q0, v0 = model.initial
    om = omega[:, None]
    # the window's first sample is t0: the delay e^{-i omega t0} is 1 on the window's own grid
    return ((st.GM @ v0 + st.GC @ q0)[None, :] + 1j * om * (st.GM @ q0)[None, :]) / w.dt


def jump_correction(model: Model, omega: np.ndarray) -> np.ndarray:
    """``q0 (DFT(s) - S / dt) + v0 (DFT(s_v) - S_v / dt)`` (nf, n): the exact samples of the reference
    jumps minus their continuous transforms (see the module docstring), in the units of the sampled
    forces' responses."""
    w = model.window
    assert model.initial is not None and w is not None
    q0, v0 = model.initial
    t = w.dt * np.arange(w.n)
    a = 40.0 / (w.n * w.dt)
    e = np.exp(-a * t)
    s = (1.0 + a * t) * e
    s[0] = 0.5  # the sample at the jump: the mean of both sides (the loop's sums then weigh it as the
    #             trapezoidal rule does, and a linear loop stays second order)
    p = a + 1j * omega
    ds = np.fft.rfft(s) - (1.0 / p + a / p**2) / w.dt
    dv = np.fft.rfft(t * e) - (1.0 / p**2) / w.dt
    return ds[:, None] * q0[None, :] + dv[:, None] * v0[None, :]


def initial_response(model: Model, omega: np.ndarray) -> np.ndarray:
    """Modal response spectrum (nf, n) complex to the MODEIC initial conditions: ``A^-1 F_ic`` with the
    displacement jump taken exactly (:func:`jump_correction`)."""
    out = solve_dynamic(model, omega, initial_force_spectrum(model, omega))
    out += jump_correction(model, omega)
    return out
