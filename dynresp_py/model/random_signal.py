"""Stationary Gaussian signals of a given one-sided power spectral density (DFORCE TYPE RANDOM).

The synthesis (random-phase spectral synthesis with complex Gaussian amplitudes on the FFT
grid of the signal's own interval):

* the signal occupies the M samples t_n, n = n0 .. n0 + M - 1, of the run's window that lie in
  ``T1 <= t <= T1 + T2``; its frequency grid is ``f_k = k / (M DT)``, k = 0 .. M/2, spacing
  ``df = 1 / (M DT)``;
* the band limit is the Nyquist frequency ``1 / (2 DT)``: a table that goes higher is cut there
  (the part above is not representable on the time grid);
* each bin 0 < k < M/2 gets ``X_k = sqrt(G(f_k) M / (4 DT)) (a_k + i b_k)`` with a_k, b_k
  independent standard normal numbers, so the bin contributes the variance ``G(f_k) df`` to the
  signal (expected value); the bins k = 0 and k = M/2 (even M), which cover half a bin of the
  one-sided axis, get a real ``sqrt(G(f_k) M / (2 DT)) a_k`` (variance ``G df / 2``);
* ``s_n = IFFT(X)_n`` (numpy's convention ``s_n = (1/M) sum_k X_k e^{2 pi i k n / M}``).

The result is a Gaussian signal (a linear combination of Gaussian numbers) whose expected
periodogram on its grid is G, and whose expected variance is ``sum_k G(f_k) df ~ int G df``.
It is periodic on its own interval (as the FFT-based linear block of the IOM treats the window).

Reproducibility: the numbers come from ``numpy.random.Generator(PCG64(seed))``, drawn in one
call ``standard_normal((M//2 + 1, 2))``; PCG64 and numpy's normal sampler are specified
bit-for-bit, so the same seed and window give the same signal on any machine.

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

import numpy as np


def psd_on_grid(f: np.ndarray, f_tab: np.ndarray, g_tab: np.ndarray) -> np.ndarray:
    """A TABRND1 one-sided PSD at frequencies ``f`` (Hz): linear interpolation, 0 outside the table."""
    return np.interp(f, f_tab, g_tab, left=0.0, right=0.0)


def gaussian_from_psd(m: int, dt: float, psd: np.ndarray | None = None, seed: int = 1,
                      f_tab: np.ndarray | None = None, g_tab: np.ndarray | None = None) -> np.ndarray:
    """M samples (spacing ``dt``, s) of a stationary Gaussian signal with one-sided PSD G (units^2/Hz).

    Give either ``psd`` (G at the M//2 + 1 frequencies ``k / (M dt)``, Hz) or the table
    ``f_tab, g_tab`` (linear interpolation, 0 outside). ``seed`` seeds ``Generator(PCG64(seed))``.
    See the module docstring for the synthesis.
    """
    if m < 2:
        raise ValueError("a random signal needs at least 2 samples")
    nf = m // 2 + 1
    if psd is None:
        if f_tab is None or g_tab is None:
            raise ValueError("give psd or the table f_tab, g_tab")
        psd = psd_on_grid(np.arange(nf) / (m * dt), np.asarray(f_tab, float), np.asarray(g_tab, float))
    psd = np.asarray(psd, dtype=float)
    if psd.shape != (nf,):
        raise ValueError(f"psd must have {nf} values (k = 0 .. M/2), has {psd.shape}")
    if np.any(psd < 0) or not np.all(np.isfinite(psd)):
        raise ValueError("a PSD is finite and >= 0")
    rng = np.random.Generator(np.random.PCG64(int(seed)))
    z = rng.standard_normal((nf, 2))
    amp = np.sqrt(psd * m / (4.0 * dt))
    X = amp * (z[:, 0] + 1j * z[:, 1])
    X[0] = np.sqrt(2.0) * amp[0] * z[0, 0]          # DC: real, half a bin of the one-sided axis
    if m % 2 == 0:
        X[-1] = np.sqrt(2.0) * amp[-1] * z[-1, 0]   # Nyquist: real, half a bin
    return np.fft.irfft(X, n=m)


def bin_variances(m: int, dt: float, psd: np.ndarray) -> np.ndarray:
    """The expected variance each FFT bin contributes to :func:`gaussian_from_psd` (units^2).

    ``G df`` for 0 < k < M/2, ``G df / 2`` at k = 0 and k = M/2 (even M); their sum is the
    signal's expected variance. Each bin's contribution to the sample variance over the M
    samples is exponentially distributed (chi-square with 2 degrees of freedom) for
    0 < k < M/2, so the sample variance has the standard deviation ``sqrt(sum v_k^2)`` (the
    two real bins, chi-square with 1 degree of freedom, add ``2 v^2`` each).
    """
    df = 1.0 / (m * dt)
    v = np.asarray(psd, dtype=float) * df
    v = v.copy()
    v[0] *= 0.5
    if m % 2 == 0:
        v[-1] *= 0.5
    return v
