"""The wind-tunnel experiment of the paper (section 4, figure 18) on the missile fin:
``decks/missile_fin/wind_tunnel.dat``.

Tunnel turbulence (GUST VKARMAN) at 146 m/s, below the linear flutter speed (150.19 m/s), with
the soft fin's command swept by the 0.3 Hz saw-tooth and an angle-of-attack step at 0.6 s. The
preload study (docs/missile_fin.md) puts the critical speed for a small disturbance (0.05 Nm) at
150.16 m/s with a static hinge moment of 0.16 M0 = 0.2 Nm and at 142.66 m/s with 0.8 M0 = 1 Nm:
at 146 m/s the fin is stable while its static moment is below 0.2 Nm and unstable above 1 Nm.
This file asserts, from the run, that the root-moment oscillation does not grow while the
actuator's moment is low and grows once it has passed the critical moment. It is a REGRESSION
test of the deck's behaviour (its verdict was checked by hand unchanged at DT/2).
Runtime: one run, about 15 s on the 2-core machine.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr

DECK = Path(__file__).resolve().parent.parent / "decks" / "missile_fin" / "wind_tunnel.dat"
M0 = 1.25  # Nm, the fin's maximum design static hinge moment
BIN = 0.05  # s, envelope bins (about 3 periods of the 56 Hz flutter mode)


@functools.cache
def run():
    if not DECK.exists():
        pytest.skip("decks/missile_fin/wind_tunnel.dat not present")
    return dr.run(str(DECK))


def envelope(t: np.ndarray, y: np.ndarray, t0: float, t1: float,
             width: float = BIN) -> tuple[np.ndarray, np.ndarray]:
    """Bin centres and the oscillation amplitude of y about its moving mean (half the
    peak-to-peak of y minus its 20 ms running mean) in bins of ``width`` s over [t0, t1)."""
    dt = t[1] - t[0]
    n = max(1, int(round(0.02 / dt)))
    mean = np.convolve(y, np.ones(n) / n, mode="same")
    osc = y - mean
    edges = np.arange(t0, t1 - 1e-12, width)
    amp = np.array([np.ptp(osc[(t >= a) & (t < min(a + width, t1))]) / 2 for a in edges])
    return edges + width / 2, amp


def test_stable_at_low_moment_unstable_beyond_the_critical_moment() -> None:
    res = run()
    t, rbm, mact = res.time, res.outputs["RBM"], res.signals["MACT"]
    assert res.status == "divergent", res.status_reason
    # the actuator's static moment (a 20 ms running mean of MACT) and where it passes 0.16 M0
    mean = np.convolve(mact, np.ones(125) / 125, mode="same")
    t_low = t[np.argmax(mean >= 0.16 * M0)]
    assert t_low > 0.4
    _, amp = envelope(t, rbm, 0.05, t_low, 0.1)
    # no growth while the moment is below 0.16 M0: the turbulence-driven envelope scatters (a
    # random response, a few flutter periods per bin) but stays within 3x its median, and its
    # last bin is not above its first by more than that scatter
    assert amp.max() < 3.0 * np.median(amp), amp
    assert amp[-1] < 3.0 * amp[0], amp
    # later: the envelope grows more than 100x over its early level (until the early stop)
    t_stop = t[np.isfinite(rbm)][-1]
    tl, ampl = envelope(t, rbm, t_low, min(t_stop, 1.2))
    grown = ampl > 10.0 * amp.max()
    assert grown.any() and ampl.max() > 100.0 * amp.max(), ampl
    # the growth starts once the static moment is past 0.16 M0 and before 0.8 M0
    t_on = tl[np.argmax(grown)] - BIN / 2
    m_on = mean[np.searchsorted(t, t_on)]
    assert 0.16 * M0 < m_on < 0.8 * M0, m_on
    print(f"stable envelope {amp.min():.3f}-{amp.max():.3f} N m until {t_low:.3f} s (0.16 M0); "
          f"10x growth from {t_on:.3f} s at a static moment {m_on:.3f} N m ({m_on / M0:.2f} M0); "
          f"peak envelope {ampl.max():.1f} N m")
