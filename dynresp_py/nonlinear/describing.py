"""Describing functions of the nonlinear elements (first-harmonic, dual-input form).

For an element ``y = f(x)`` driven by ``x(psi) = B + A cos(psi)`` (bias ``B``, amplitude
``A > 0``, both in the units of the element's input signal), the describing function is
the complex gain ``N`` of the first harmonic of the steady output cycle:

    y(psi) ~ y0 + Re(N A e^{i psi}),   N = (1 / (pi A)) int_0^{2 pi} y(psi) e^{-i psi} dpsi

so ``Re N`` (the in-phase part) is an amplitude-dependent stiffness and ``Im N`` (the
quadrature part) is ``W / (pi A^2)``, with ``W`` the energy the element absorbs per cycle
(the area of its hysteresis loop): ``Im N > 0`` for a dissipating element (output leading
the input), 0 for a single-valued characteristic. The bias term ``y0`` (the mean output)
is not part of ``N``. The formulas are in ``docs/describing.md``.

Every function here is a pure function of the element's parameters (as in
:class:`~dynresp_py.model.graph.Node` ``params``), the amplitude (scalar or array) and the
bias; the USERFUN form drives the user object through its evaluate/commit protocol.

Layer 3 (tests/test_layers.py): imported within ``nonlinear`` and by model, result and the layers above.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def slider_df(K: np.ndarray, F: np.ndarray, amplitude: Any, bias: float = 0.0) -> np.ndarray:
    """Maxwell slip (SLIDER): the sum of the closed forms of its spring-slider pairs.

    Pair j (stiffness ``K_j``, slip force ``F_j``): elastic, ``N = K_j``, while ``K_j A <= F_j``;
    above, with ``cos(psi1) = 1 - 2 F_j / (K_j A)``, the elastic-perfectly-plastic cycle

        Re N = (K_j / pi) (psi1 - sin(2 psi1) / 2),   Im N = (K_j / pi) sin(psi1)^2.

    The steady cycle of a pair does not depend on where it starts (a pair that slips in
    both directions forgets its history in one cycle; one that does not shakes down to an
    elastic cycle), so the bias ``B`` of a preloaded slider does not change N.
    Units: K in output per input unit, F in output units, A in input units.
    """
    del bias  # the steady cycle of a Maxwell pair is independent of its static state
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    K = np.asarray(K, dtype=float)
    F = np.asarray(F, dtype=float)
    N = np.zeros(A.shape, dtype=complex)
    for kj, fj in zip(K, F, strict=True):
        if kj == 0.0:
            continue
        slip = kj * A > fj
        c = np.clip(1.0 - 2.0 * fj / (kj * A[slip]), -1.0, 1.0)
        p1 = np.arccos(c)
        N[~slip] += kj
        N[slip] += kj / np.pi * ((p1 - 0.5 * np.sin(2 * p1)) + 1j * np.sin(p1) ** 2)
    return N


def freeplay_df(K: float, gap: float, amplitude: Any, bias: float = 0.0) -> np.ndarray:
    """FREEPLAY ``y = K (x - clip(x, -d, d))``, ``d = GAP / 2``: ``N = K (1 - N_sat)``, with the
    dual-input describing function of the unit saturation ``clip(x, -d, d)``

        N_sat = (2 / (pi A)) [d (sin t1 + sin t2) + B (sin t2 - sin t1)
                              + A ((t2 - t1) / 2 + (sin 2 t2 - sin 2 t1) / 4)],
        t1 = arccos(clip((d - B) / A, -1, 1)),  t2 = arccos(clip((-d - B) / A, -1, 1)).

    Real (no hysteresis). K in output per input unit, GAP and A in input units.
    """
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    d = 0.5 * float(gap)
    B = float(bias)
    t1 = np.arccos(np.clip((d - B) / A, -1.0, 1.0))
    t2 = np.arccos(np.clip((-d - B) / A, -1.0, 1.0))
    nsat = 2.0 / (np.pi * A) * (d * (np.sin(t1) + np.sin(t2)) + B * (np.sin(t2) - np.sin(t1))
                                + A * (0.5 * (t2 - t1) + 0.25 * (np.sin(2 * t2) - np.sin(2 * t1))))
    return (float(K) * (1.0 - nsat)).astype(complex)


def single_valued_df(fun: Any, amplitude: Any, bias: float = 0.0,
                     breakpoints: Any = ()) -> np.ndarray:
    """First harmonic of a single-valued characteristic ``y = fun(x)`` (vectorized in x).

    ``N = (2 / (pi A)) int_0^pi fun(B + A cos t) cos t dt`` (real), by Gauss-Legendre
    quadrature (24 points) on each interval between the angles ``t_i = arccos((x_i - B) / A)``
    where the input crosses a breakpoint ``x_i`` of the characteristic: the integrand is
    smooth inside each interval, so the result is exact to round-off for piecewise
    polynomial characteristics (far below the 1e-6 asked of it).
    """
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    bp = np.asarray(breakpoints, dtype=float)
    out = np.empty(A.shape, dtype=complex)
    for i, a in enumerate(A):
        c = (bp - bias) / a
        th = np.arccos(c[(c > -1.0) & (c < 1.0)])
        edges = np.unique(np.concatenate([[0.0, np.pi], th]))
        lo, hi = edges[:-1], edges[1:]
        t = 0.5 * (hi - lo)[:, None] * _GL_X[None, :] + 0.5 * (hi + lo)[:, None]
        w = 0.5 * (hi - lo)[:, None] * _GL_W[None, :]
        y = np.asarray(fun(bias + a * np.cos(t)), dtype=float)
        out[i] = 2.0 / (np.pi * a) * np.sum(w * y * np.cos(t))
    return out


def nltable_df(x: np.ndarray, y: np.ndarray, amplitude: Any, bias: float = 0.0) -> np.ndarray:
    """NLTABLE ``y = T(x)`` (TABLED1, linear interpolation, held flat beyond its ends)."""
    xt, yt = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return single_valued_df(lambda s: np.interp(s, xt, yt), amplitude, bias, xt)


def nlgain_df(x: np.ndarray, g: np.ndarray, amplitude: Any, bias: float = 0.0) -> np.ndarray:
    """NLGAIN ``y = G(x) x`` (the gain G from a TABLED1, interpolated and held flat)."""
    xt, gt = np.asarray(x, dtype=float), np.asarray(g, dtype=float)
    return single_valued_df(lambda s: np.interp(s, xt, gt) * s, amplitude, bias, xt)


def userfun_df(obj: Any, amplitude: Any, bias: float = 0.0, *, steps: int = 8192, cycles: int = 4,
               preload_steps: int = 400, frequency: float = 1.0) -> np.ndarray:
    """A USERFUN element's describing function, numerically, through its own protocol.

    For each amplitude: ``reset()``; a monotonic static loading from 0 to ``bias`` in
    ``preload_steps`` committed steps (as PRELOAD does); then ``cycles`` cycles of
    ``x = B + A cos(2 pi f t)`` at ``steps`` committed steps per cycle (``evaluate`` then
    ``commit`` at each), and the Fourier projection of the last cycle (the trapezoidal rule,
    spectrally accurate for a smooth cycle, second order at the kinks of a slip; 8192 steps
    per cycle give about 1e-7). ``frequency`` (Hz) only matters for a rate-dependent element.
    """
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    out = np.empty(A.shape, dtype=complex)
    period = 1.0 / float(frequency)
    commit = getattr(obj, "commit", None)
    psi = 2 * np.pi * np.arange(steps) / steps
    for i, a in enumerate(A):
        if hasattr(obj, "reset"):
            obj.reset()
        t = 0.0
        for v in bias * np.arange(1, preload_steps + 1) / preload_steps if bias != 0.0 else ():
            obj.evaluate(t, float(v))
            if commit is not None:
                commit(t, float(v))
        ys = np.empty(steps)
        for c in range(cycles):
            for j in range(steps):
                tj = (c + j / steps) * period
                xj = float(bias + a * np.cos(psi[j]))
                yj = float(obj.evaluate(tj, xj))
                if commit is not None:
                    commit(tj, xj)
                ys[j] = yj
        out[i] = 2.0 / (steps * a) * np.sum(ys * np.exp(-1j * psi))
    return out


def nlcubic_df(K1: float, K3: float, amplitude: Any, bias: float = 0.0) -> np.ndarray:
    """NLCUBIC ``y = K1 x + K3 x^3``: the first harmonic of ``K1 (B + A cos) + K3 (B + A cos)^3`` is
    ``N = K1 + K3 (3 B^2 + 3 A^2 / 4)`` (closed form, real). K1 in output per input unit, K3 per
    input unit cubed, A and B in input units."""
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    return (float(K1) + float(K3) * (3.0 * float(bias) ** 2 + 0.75 * A * A)).astype(complex)


def linear_df(gain: float, amplitude: Any) -> np.ndarray:
    """A linear element ``y = gain x`` (GAIN): ``N = gain`` at every amplitude."""
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    return np.full(A.shape, complex(gain))


def node_breakpoints(kind: str, params: dict[str, Any], bias: float = 0.0) -> np.ndarray:
    """The input amplitudes at which an element's behaviour changes (for the default range):
    |x_i - B| of a table's abscissae, F_j / K_j of the slider pairs, GAP / 2 (+-B) of a freeplay."""
    if kind in ("NLGAIN", "NLTABLE"):
        b = np.abs(np.asarray(params["x"], dtype=float) - bias)
    elif kind == "SLIDER":
        K, F = np.asarray(params["K"], dtype=float), np.asarray(params["F"], dtype=float)
        b = F[K > 0] / K[K > 0]
    elif kind == "FREEPLAY":
        d = 0.5 * float(params["GAP"])
        b = np.abs(np.array([d - bias, -d - bias]))
    elif kind == "NLCUBIC" and float(params["K3"]) != 0.0:
        b = np.array([np.sqrt(abs(float(params["K1"]) / float(params["K3"])))])   # cubic term = linear one
    else:
        b = np.zeros(0)
    return np.unique(b[b > 0])
