"""The verdict's spectral peak and Student-t quantile against independent forms.

``dominant_frequency`` removes the trend in closed form and transforms with scipy's FFT; here it is
checked against the definition written out with numpy (polynomial fit, numpy's padded FFT) on many
signals, and against the exact frequency of a pure tone. ``_t_quantile`` is checked against the
closed forms of the Student-t quantile for 1 and 2 degrees of freedom and scipy.stats.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynresp_py.solvers.diagnostics import CONFIDENCE, _t_quantile, dominant_frequency


def _reference(s: np.ndarray, dt: float) -> float:
    """The definition: linear trend by polyfit, Hann window, numpy's rfft zero-padded to the first
    length from 8 n up with small prime factors, parabola on the log magnitudes around the largest bin."""
    from scipy.fft import next_fast_len

    n = s.size
    t = np.arange(n)
    x = s - np.polyval(np.polyfit(t, s, 1), t)
    nf = next_fast_len(8 * n, real=True)
    spec = np.abs(np.fft.rfft(x * np.hanning(n), n=nf))
    k = int(np.argmax(spec[1:]) + 1)
    if k <= 1 or k >= spec.size - 1:
        return k / (nf * dt)
    a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
    d = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return float((k + d) / (nf * dt))


def _signal(rng: np.random.Generator, i: int) -> np.ndarray:
    n = int(rng.integers(8, 4000))
    t = np.arange(n)
    s = np.zeros(n)
    for _ in range(int(rng.integers(1, 5))):
        f = rng.uniform(0, 0.5) if i % 4 != 3 else rng.uniform(0, 5 / n)
        s += rng.uniform(0.1, 1) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3)) * np.exp(rng.uniform(-5, 5) * t / n)
    if i % 4 == 1:
        s += rng.uniform(0, 2) * rng.standard_normal(n)
    if i % 4 == 2:
        s += rng.uniform(-1, 1) * t + 3.0
    return s


def test_dominant_frequency_equals_the_definition_on_many_signals() -> None:
    rng = np.random.default_rng(7)
    worst = 0.0
    for i in range(600):
        s = _signal(rng, i)
        ref, got = _reference(s, 1e-3), dominant_frequency(s, 1e-3)
        worst = max(worst, abs(got - ref) / max(abs(ref), 1e-300))
    # two evaluations of the same formula: equal to roundoff (double precision, O(n) sums)
    assert worst < 1e-9


@pytest.mark.parametrize("f", [3.7, 12.25, 40.0])
def test_dominant_frequency_of_a_tone_with_trend(f: float) -> None:
    dt = 1e-3
    t = np.arange(3000) * dt
    s = np.sin(2 * np.pi * f * t + 0.3) + 5.0 * t - 2.0
    # Hann window, >= 8x padded grid, parabola on log magnitudes: for a tone of 10+ cycles the error is a
    # few 1e-5 of an unpadded bin (leakage of the negative frequency); 1e-3 of a bin bounds it
    assert dominant_frequency(s, dt) == pytest.approx(f, abs=1e-3 / (t.size * dt))


def test_dominant_frequency_of_a_straight_line_is_zero() -> None:
    assert dominant_frequency(np.full(100, 2.5), 0.01) == 0.0
    assert dominant_frequency(np.arange(100.0), 0.01) == 0.0


def test_t_quantile_closed_forms() -> None:
    p = 0.5 + CONFIDENCE / 2
    assert _t_quantile(1) == pytest.approx(math.tan(math.pi * (p - 0.5)), rel=1e-12)
    assert _t_quantile(2) == pytest.approx((2 * p - 1) / math.sqrt(2 * p * (1 - p)), rel=1e-12)
    from scipy import stats

    for dof in (3, 7.5, 40, 1000):
        assert _t_quantile(dof) == pytest.approx(float(stats.t.ppf(p, dof)), rel=1e-12)
