"""DFORCE TYPE RANDOM with a TABRND1 PSD: the synthesized signal and the response to it.

Independent references: the table itself (Welch's estimate of the sample PSD, scipy.signal),
and the closed-form FRF of a single-DOF oscillator, H = 1 / (k - m omega^2 + i c omega),
through E[x^2] = int |H|^2 G df (scipy.integrate.quad). Tolerances are the statistical errors
of the record: the synthesis makes each FFT bin's contribution to the mean square exponentially
distributed, so the standard deviation of the mean square is sqrt(sum_k (|H_k|^2 G_k df)^2)
(see dynresp_py/model/random_signal.py), divided by sqrt(number of seeds) for the average.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, signal

import dynresp_py as dr
from dynresp_py.deck.deck import loads_deck
from dynresp_py.errors import DeckError
from dynresp_py.model.random_signal import bin_variances, gaussian_from_psd, psd_on_grid

SECTION = Path(__file__).resolve().parent.parent / "decks" / "section"

SHAPED_F = np.array([0.0, 2.0, 8.0, 12.0, 30.0])     # Hz: a band around the oscillator's 5 Hz
SHAPED_G = np.array([0.0, 1.0, 1.0, 0.3, 0.0])       # units^2 / Hz


def _table(f: np.ndarray, g: np.ndarray) -> str:
    pairs = ",".join(f"{a:.6g},{b:.6g}" for a, b in zip(f, g, strict=True))
    return f"TABRND1,7\n,{pairs},ENDT\n"


def _osc_deck(seed: int, f: np.ndarray, g: np.ndarray, scale: float = 3.0) -> str:
    return (f"MODE,1,5.0,2.0,0.02\nPHI,1,3,1.0\nTIMEF,1,0.0,65.536,0.004\n"
            f"DFORCE,1,1,3,{scale},RANDOM,0.0,70.0,7\n,{seed}\n" + _table(f, g) + "OUTGRID,1,3\n")


def test_same_seed_same_signal_bit_for_bit() -> None:
    a = dr.build_model(loads_deck(_osc_deck(11, SHAPED_F, SHAPED_G))).forces[0].samples
    b = dr.build_model(loads_deck(_osc_deck(11, SHAPED_F, SHAPED_G))).forces[0].samples
    c = dr.build_model(loads_deck(_osc_deck(12, SHAPED_F, SHAPED_G))).forces[0].samples
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, c)
    # the generator is numpy's PCG64 (specified bit for bit), drawn as documented
    z = np.random.Generator(np.random.PCG64(11)).standard_normal((8, 2))
    x = gaussian_from_psd(14, 0.1, psd=np.ones(8), seed=11)
    amp = np.sqrt(14 / (4 * 0.1))
    X = amp * (z[:, 0] + 1j * z[:, 1])
    X[0], X[-1] = np.sqrt(2) * amp * z[0, 0], np.sqrt(2) * amp * z[-1, 0]
    assert np.array_equal(x, np.fft.irfft(X, n=14))


def test_sample_psd_matches_the_table_within_welch_error() -> None:
    m, dt, nper = 2**17, 0.001, 1024
    f_tab = np.array([0.0, 20.0, 100.0, 150.0, 300.0])
    g_tab = np.array([0.5, 1.0, 1.0, 0.2, 0.0])
    x = gaussian_from_psd(m, dt, seed=3, f_tab=f_tab, g_tab=g_tab)
    f, p = signal.welch(x, fs=1.0 / dt, nperseg=nper)     # Hann, 50 % overlap, one-sided
    g = psd_on_grid(f, f_tab, g_tab)
    nseg = (m - nper // 2) // (nper // 2)
    sig = np.sqrt(1.056 / nseg)   # relative std of Welch's estimate, Hann 50 % overlap (Welch 1967)
    df = f[1] - f[0]
    use = (g > 0.1) & (f > 5.0) & np.all(np.abs(f[:, None] - f_tab[None, :]) > 3 * df, axis=1)
    z = (p[use] / g[use] - 1.0) / sig
    z4 = z[::4]                      # every 4th bin: nearly independent estimates
    assert abs(z4.mean()) < 3.0 / np.sqrt(z4.size), z4.mean()
    assert 0.8 < z.std() < 1.2, z.std()
    assert np.max(np.abs(z)) < 5.0
    # the mean square against the table's integral: exact statistical error of the synthesis
    nf = m // 2 + 1
    v = bin_variances(m, dt, psd_on_grid(np.arange(nf) / (m * dt), f_tab, g_tab))
    ms_exp = v.sum()
    integral = np.trapezoid(g_tab, f_tab)
    assert abs(ms_exp - integral) < 1e-3 * integral    # the grid sum is the integral (linear table)
    assert abs(np.mean(x**2) - integral) < 3.0 * np.sqrt(np.sum(v**2)), (np.mean(x**2), integral)
    assert abs(np.mean(x)) < 3.0 * np.sqrt(v[0] * 2)


def _h2_osc(f: np.ndarray, m: float = 2.0, fn: float = 5.0, zeta: float = 0.02) -> np.ndarray:
    w = 2 * np.pi * np.asarray(f)
    k, c = m * (2 * np.pi * fn) ** 2, 2 * zeta * m * 2 * np.pi * fn
    return 1.0 / ((k - m * w**2) ** 2 + (c * w) ** 2)


@pytest.mark.parametrize("shape", ["white", "shaped"])
def test_oscillator_rms_matches_integral_of_h2_g(shape: str) -> None:
    """E[x^2] = int |H|^2 SCALE^2 G df, averaged over 8 seeds, within 3 statistical sigmas."""
    f_tab, g_tab = (np.array([0.0, 100.0]), np.array([1.0, 1.0])) if shape == "white" else (SHAPED_F, SHAPED_G)
    scale = 3.0
    seeds = range(1, 9)
    ms = []
    for s in seeds:
        res = dr.run(loads_deck(_osc_deck(s, f_tab, g_tab, scale)))
        ms.append(np.mean(res.outputs["1_3"] ** 2))
    n, dt = 16384, 0.004
    fk = np.arange(n // 2 + 1) / (n * dt)
    vk = _h2_osc(fk) * bin_variances(n, dt, scale**2 * psd_on_grid(fk, f_tab, g_tab))
    sigma = np.sqrt(np.sum(vk**2)) / np.sqrt(len(seeds))
    fmax = min(f_tab[-1], 0.5 / dt)
    pts = [5.0] + [float(x) for x in f_tab if 0 < x < fmax]
    integral, _ = integrate.quad(lambda f: _h2_osc(f) * scale**2 * psd_on_grid(np.array([f]), f_tab, g_tab)[0],
                                 0.0, fmax, points=pts, limit=400, epsabs=0, epsrel=1e-10)
    assert abs(vk.sum() - integral) < 0.05 * sigma      # the bin grid resolves the resonance
    assert abs(np.mean(ms) - integral) < 3.0 * sigma, (np.mean(ms), integral, sigma)
    assert sigma < 0.1 * integral                        # the check has teeth


def _section_h_pitch(f: np.ndarray, v: float) -> np.ndarray:
    """Pitch response to a unit pitch moment of the section in physical coordinates [h, alpha], from
    decks/section/make_section.py's parameters and Jones-Theodorsen aerodynamics (no dynresp code):
    the CELAS2 fictitious spring KF is the only pitch spring (no loop)."""
    import sys

    sys.path.insert(0, str(SECTION))
    try:
        import make_section as ms
    finally:
        sys.path.remove(str(SECTION))
    d = ms.derived()
    M = np.array([[d["m"], d["S_alpha"]], [d["S_alpha"], d["I_alpha"]]])
    K = np.diag([d["K_h"], d["KF"]])
    b, rho = ms.SECTION["b"], ms.SECTION["rho"]
    w = 2 * np.pi * np.asarray(f)
    A = -(w**2)[:, None, None] * M + K - 0.5 * rho * v**2 * ms.theodorsen_jones(w * b / v)
    return np.linalg.solve(A, np.broadcast_to(np.array([0.0, 1.0 + 0j]), (w.size, 2))[..., None])[:, 1, 0]


@pytest.mark.parametrize("shape", ["white", "shaped"])
def test_section_rms_matches_integral_of_h2_g(shape: str) -> None:
    """The linear section (Jones aero table, pitch spring KF, V = 61 m/s) under a random pitch
    moment: E[theta^2] = int |H|^2 G df, H of the physical section written independently of the
    modal deck (make_section.py's parameters), averaged over 6 seeds, within 3 statistical sigmas."""
    if not (SECTION / "section_model.inc").exists():
        pytest.skip("decks/section not present")
    if shape == "white":
        f_tab, g_tab = np.array([0.0, 250.0]), np.array([4.0, 4.0])
    else:
        f_tab, g_tab = np.array([0.0, 40.0, 60.0]), np.array([4.0, 4.0, 0.0])
    ms = []
    for s in range(1, 7):
        text = (f"INCLUDE '{SECTION / 'section_model.inc'}'\nAERO,0,61.0,1.225,1.0,0.0\n"
                f"TIMEF,1,0.0,32.768,0.002\nDFORCE,1,1,5,1.0,RANDOM,0.0,40.0,7\n,{s}\n"
                + _table(f_tab, g_tab) + "OUTGRID,1,5\n")
        res = dr.run(loads_deck(text, directory=str(SECTION)))
        ms.append(np.mean(res.outputs["1_5"] ** 2))
    n, dt = 16384, 0.002
    fk = np.arange(n // 2 + 1) / (n * dt)
    vk = np.abs(_section_h_pitch(fk, 61.0)) ** 2 * bin_variances(n, dt, psd_on_grid(fk, f_tab, g_tab))
    sigma = np.sqrt(np.sum(vk**2)) / np.sqrt(len(ms))
    fine = np.linspace(0.0, min(f_tab[-1], 250.0), 400001)
    integral = np.trapezoid(np.abs(_section_h_pitch(fine, 61.0)) ** 2 * psd_on_grid(fine, f_tab, g_tab), fine)
    assert abs(vk.sum() - integral) < 0.05 * sigma      # the bin grid resolves the modes
    assert abs(np.mean(ms) - integral) < 3.0 * sigma, (np.mean(ms), integral, sigma)
    assert sigma < 0.1 * integral


@pytest.mark.parametrize("text,field,msg", [
    ("DFORCE,1,1,3,1.0,RANDOM,0.0,1.0,9\n", "TID", "TABRND1 9"),
    ("DFORCE,1,1,3,1.0,RANDOM,0.0,0.0,7\n", "T2", "T2 > 0"),
    ("DFORCE,1,1,3,1.0,RANDOM,0.0,1.0,7\nTABRND1,7\n,0.0,1.0,0.0,2.0,ENDT\n", "F2", "increase strictly"),
])
def test_random_deck_errors(text: str, field: str, msg: str) -> None:
    base = "MODE,1,5.0\nPHI,1,3,1.0\nTIMEF,1,0.0,2.0,0.01\n"
    if "TABRND1" not in text:
        text += "TABRND1,7\n,0.0,1.0,10.0,1.0,ENDT\n"
    with pytest.raises(DeckError) as e:
        dr.build_model(loads_deck(base + text, filename="r.dat"))
    assert field in str(e.value) and msg in str(e.value), str(e.value)


def test_tabrnd1_rejects_a_negative_psd() -> None:
    with pytest.raises(DeckError, match="G2"):
        loads_deck("TABRND1,7\n,0.0,1.0,10.0,-1.0,ENDT\n", filename="r.dat")
