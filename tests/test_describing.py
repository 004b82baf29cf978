"""Describing functions against brute-force time simulations of the elements (written here).

Each element is marched through many cycles of ``x = B + A cos(psi)`` by its own update rule
(independent of dynresp_py.nonlinear), and the first harmonic of the last cycle is taken by a
discrete Fourier projection. The projection is second-order accurate at the kinks of a slip
or a table, so with 2^14-2^16 steps per cycle its error is below 1e-7 of the gain; the
describing functions must match to 1e-5 (relative to the element's largest stiffness).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from dynresp_py.nonlinear.describing import (
    freeplay_df,
    nlgain_df,
    nltable_df,
    slider_df,
    userfun_df,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _project(y: np.ndarray, psi: np.ndarray, a: float) -> complex:
    """First harmonic N of one sampled cycle: y ~ Re(N A e^{i psi})."""
    return complex(2.0 / (len(psi) * a) * np.sum(y * np.exp(-1j * psi)))


def _slider_sim(K: np.ndarray, F: np.ndarray, a: float, b: float, cycles: int = 4, steps: int = 2 ** 14) -> complex:
    """March a Maxwell slip element: monotonic loading 0 -> B, then ``cycles`` cycles."""
    m = np.zeros(len(K))
    xp = 0.0
    for x in np.linspace(0.0, b, 401)[1:]:
        m = np.clip(m + K * (x - xp), -F, F)
        xp = x
    psi = 2 * np.pi * np.arange(steps) / steps
    xs = b + a * np.cos(psi)
    y = np.empty(steps)
    for _ in range(cycles):
        for j in range(steps):
            m = np.clip(m + K * (xs[j] - xp), -F, F)
            xp = xs[j]
            y[j] = m.sum()
    return _project(y, psi, a)


def _single_valued_sim(fun, a: float, b: float, steps: int = 2 ** 16) -> complex:
    psi = 2 * np.pi * np.arange(steps) / steps
    return _project(fun(b + a * np.cos(psi)), psi, a)


def _interp_hold(x, xt, yt):
    """Linear interpolation held flat beyond the ends, written out (not np.interp)."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    for i, xv in enumerate(x):
        if xv <= xt[0]:
            out[i] = yt[0]
        elif xv >= xt[-1]:
            out[i] = yt[-1]
        else:
            j = np.searchsorted(xt, xv) - 1
            out[i] = yt[j] + (yt[j + 1] - yt[j]) * (xv - xt[j]) / (xt[j + 1] - xt[j])
    return out


SLIDER_K = np.array([1823.169068802, 1367.376801601, 1367.376801601])
SLIDER_F = np.array([1e9, 23.86522730333, 71.59568190999])


@pytest.mark.parametrize("bias", [0.0, 0.0349])
@pytest.mark.parametrize("amp", [0.005, 0.02, 0.06, 0.3])
def test_slider_against_simulation(amp: float, bias: float) -> None:
    N = slider_df(SLIDER_K, SLIDER_F, amp, bias)[0]
    ref = _slider_sim(SLIDER_K, SLIDER_F, amp, bias)
    assert abs(N - ref) <= 1e-5 * SLIDER_K.sum(), (N, ref)
    if amp > 0.02:
        assert N.imag > 0   # a slipping pair dissipates: force leads the displacement


def test_slider_simulation_converges() -> None:
    """The reference's discretization error falls ~4x when the step is halved (second order)."""
    K, F = np.array([1000.0]), np.array([10.0])
    exact = slider_df(K, F, 0.05)[0]
    e1 = abs(_slider_sim(K, F, 0.05, 0.0, cycles=2, steps=2 ** 10) - exact)
    e2 = abs(_slider_sim(K, F, 0.05, 0.0, cycles=2, steps=2 ** 11) - exact)
    assert e2 < 0.4 * e1


@pytest.mark.parametrize("bias", [0.0, 0.004, -0.02])
@pytest.mark.parametrize("amp", [0.002, 0.01, 0.05])
def test_freeplay_against_simulation(amp: float, bias: float) -> None:
    K, gap = 2500.0, 0.012
    d = gap / 2

    def fp(x):
        return np.where(x > d, K * (x - d), np.where(x < -d, K * (x + d), 0.0))

    N = freeplay_df(K, gap, amp, bias)[0]
    ref = _single_valued_sim(fp, amp, bias)
    assert abs(N - ref) <= 1e-5 * K, (N, ref)


def _tabled1(path: str, tid: int) -> tuple[np.ndarray, np.ndarray]:
    from dynresp_py.deck.deck import load_deck

    deck = load_deck(path)
    card = deck.find("TABLED1", tid)
    g = card.groups()
    return np.array([p["X"] for p in g]), np.array([p["Y"] for p in g])


@pytest.mark.parametrize("bias", [0.0, 0.03])
@pytest.mark.parametrize("amp", [0.01, 0.07, 0.3, 1.0])
def test_nlgain_against_simulation(amp: float, bias: float) -> None:
    x, g = _tabled1(os.path.join(ROOT, "decks", "section", "section_softening.dat"), 10)
    N = nlgain_df(x, g, amp, bias)[0]
    ref = _single_valued_sim(lambda s: _interp_hold(s, x, g) * s, amp, bias)
    assert abs(N - ref) <= 1e-5 * g.max(), (N, ref)


@pytest.mark.parametrize("bias", [0.0, -0.05])
@pytest.mark.parametrize("amp", [0.005, 0.074, 0.2, 0.5])
def test_nltable_against_simulation(amp: float, bias: float) -> None:
    x, y = _tabled1(os.path.join(ROOT, "decks", "section", "section_hardening.dat"), 20)
    N = nltable_df(x, y, amp, bias)[0]
    ref = _single_valued_sim(lambda s: _interp_hold(s, x, y), amp, bias)
    kmax = np.max(np.abs(np.diff(y) / np.diff(x)))
    assert abs(N - ref) <= 1e-5 * kmax, (N, ref)
    assert abs(N.imag) < 1e-12 * kmax


def test_nltable_quadrature_1e6() -> None:
    """NLTABLE of a cubic's linear interpolant: the Gauss quadrature per interval against a
    simulation with 2^18 steps per cycle, 1e-6 relative."""
    x, y = _tabled1(os.path.join(ROOT, "decks", "section", "section_hardening.dat"), 20)
    N = nltable_df(x, y, 0.11)[0]
    ref = _single_valued_sim(lambda s: np.interp(s, x, y), 0.11, 0.0, steps=2 ** 18)
    assert abs(N - ref) <= 1e-6 * abs(N)


def _bilinear():
    import importlib.util

    path = os.path.join(ROOT, "decks", "section", "userfun_example", "bilinear.py")
    spec = importlib.util.spec_from_file_location("bilinear_df_test", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.Bilinear


@pytest.mark.parametrize("bias", [0.0, 0.03])
@pytest.mark.parametrize("amp", [0.01, 0.05, 0.2])
def test_userfun_against_simulation(amp: float, bias: float) -> None:
    """The USERFUN path (the element's own evaluate/commit) against a Maxwell-slip simulation of
    the same bilinear spring (slider k_el - k_post, slip (k_el - k_post) alpha_y, plus k_post)."""
    k_el, a_y, k_post = 4557.92, 0.0262, 2278.96
    obj = _bilinear()(k_el, a_y, k_post)
    N = userfun_df(obj, amp, bias)[0]
    ks = k_el - k_post
    ref = _slider_sim(np.array([ks, k_post]), np.array([ks * a_y, 1e12]), amp, bias)
    assert abs(N - ref) <= 1e-5 * k_el, (N, ref)


def test_userfun_steps_converge() -> None:
    """Halving the step of the USERFUN cycle divides its error by about 4."""
    k_el, a_y, k_post = 4557.92, 0.0262, 2278.96
    obj = _bilinear()(k_el, a_y, k_post)
    ks = k_el - k_post
    exact = slider_df([ks, k_post], [ks * a_y, 1e12], 0.05)[0]
    e1 = abs(userfun_df(obj, 0.05, steps=256, cycles=2)[0] - exact)
    e2 = abs(userfun_df(obj, 0.05, steps=512, cycles=2)[0] - exact)
    assert e2 < 0.4 * e1


def test_slider_closed_form_limits() -> None:
    """Elastic below F/K; the loop energy pi A^2 Im N equals 4 F (A - F/K)."""
    K, F = 1000.0, 10.0
    assert slider_df([K], [F], 0.999 * F / K)[0] == pytest.approx(K)
    A = 0.1
    N = slider_df([K], [F], A)[0]
    assert np.pi * A * A * N.imag == pytest.approx(4 * F * (A - F / K), rel=1e-12)


@pytest.mark.parametrize(("amp", "bias"), [(0.01, 0.0), (0.05, 0.0), (0.03, 0.02)])
def test_nlcubic_against_projection(amp: float, bias: float) -> None:
    """NLCUBIC y = K1 x + K3 x^3: the closed form against the Fourier projection of one sampled
    cycle (a trigonometric polynomial of degree 3: the projection is exact with > 6 samples)."""
    from dynresp_py.nonlinear.describing import nlcubic_df

    K1, K3 = 2.0e3, -4.0e5
    psi = 2 * np.pi * np.arange(64) / 64
    x = bias + amp * np.cos(psi)
    ref = _project(K1 * x + K3 * x ** 3, psi, amp)
    got = nlcubic_df(K1, K3, amp, bias)[0]
    assert abs(got - ref) <= 1e-12 * abs(K1)


def test_registry_dispatch() -> None:
    """Every nonlinear element kind of the registry carries its describing function, and node_df
    goes through it (SLIDER and FREEPLAY against the functions themselves: the wiring)."""
    from dynresp_py.nonlinear.kinds import DESCRIBED, KINDS, node_df

    sources = {"SIGNAL"}   # a commanded signal has no input, so no describing function
    assert set(DESCRIBED) == {n for n, k in KINDS.items() if k.nonlinear} - sources
    assert KINDS["GAIN"].describing is not None
    K, F = np.array([10.0, 5.0]), np.array([0.1, 0.3])
    np.testing.assert_array_equal(node_df("SLIDER", {"K": K, "F": F}, [0.02, 0.2]), slider_df(K, F, [0.02, 0.2]))
    np.testing.assert_array_equal(node_df("FREEPLAY", {"K": 3.0, "GAP": 0.1}, [0.2], 0.01),
                                  freeplay_df(3.0, 0.1, [0.2], 0.01))
    with pytest.raises(ValueError):
        node_df("SUM", {}, [0.1])
