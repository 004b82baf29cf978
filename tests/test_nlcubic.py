"""NLCUBIC (K1 x + K3 x^3) against an independent integration of the Duffing oscillator, and the
element declarations (one entry per kind, explicit opcodes, the study's nonlinear cards)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import dynresp_py as dr
from dynresp_py.deck.cards import all_cards
from dynresp_py.nonlinear.kinds import KINDS
from dynresp_py.study.worker import NONLINEAR_CARDS

OSC = Path(__file__).parent / "decks_iom" / "osc.dat"
M_, C_, K1, K3 = 2.0, 4.0, 400.0, 4.0e5   # kg, N s/m, N/m, N/m^3 (K3 x^2 = 0.58 K1 at the 0.024 m peak)
TOFF = 10.0


def pulse(t: float) -> float:
    return 10 * 0.5 * (1 - np.cos(2 * np.pi * (t - 0.1) / 0.2)) if 0.1 <= t <= 0.3 else 0.0


def duffing(t: np.ndarray, k3: float) -> np.ndarray:
    """m x'' + c x' + K1 x + k3 x^3 = f(t) by solve_ivp (shares no code with the IOM)."""
    sol = solve_ivp(lambda tt, y: [y[1], (pulse(tt) - C_ * y[1] - K1 * y[0] - k3 * y[0] ** 3) / M_],
                    (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-14, max_step=0.01)
    return sol.y[0]


def cubic_deck(tmp_path: Path) -> Path:
    """The oscillator of osc.dat with its loop spring an NLCUBIC (the fictitious 800 N/m cancelled)."""
    txt = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", f"NLCUBIC,EL,X,{K1},{K3}\nGAIN,SPRING,EL,-1.0\n")
    p = tmp_path / "cubic.dat"
    p.write_text(txt)
    return p


def nrms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def test_nlcubic_is_the_duffing_oscillator_and_converges_second_order(tmp_path: Path) -> None:
    deck = cubic_deck(tmp_path)
    errs = []
    for dt in (0.004, 0.002, 0.001):
        res = dr.run(deck, overrides={"TIMEF.1.DT": dt})
        zone = res.time < TOFF
        ref = duffing(res.time, K3)
        errs.append(nrms(res.signals["X"][zone], ref[zone]))
        # the element's output is K1 x + K3 x^3 of its input, sample by sample
        x = res.signals["X"]
        np.testing.assert_allclose(res.signals["EL"], K1 * x + K3 * x**3, rtol=1e-12,
                                   atol=1e-12 * np.abs(res.signals["EL"]).max())
    # the cubic term matters: the linear oscillator is far from the Duffing one
    lin = duffing(res.time, 0.0)
    assert nrms(lin[zone], ref[zone]) > 50 * errs[-1]
    # measured 6.5e-5, 1.67e-5, 4.4e-6 (peak 0.024 m, where K3 x^2 = 0.58 K1)
    assert errs[1] < 5e-5, errs
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0, errs


def test_every_signal_card_has_one_kind_with_a_unique_opcode() -> None:
    cards = all_cards()
    opcodes = [k.opcode for k in KINDS.values()]
    assert len(set(opcodes)) == len(opcodes)
    for name, kind in KINDS.items():
        assert name in cards and cards[name].group == "nonlinear"
        assert kind.describing is None or callable(kind.describing)
    # an element card keeps the linear block (a study may vary it freely) except the SENSOR,
    # whose DOF is part of the linear block
    assert {n for n in KINDS if n != "SENSOR"} <= NONLINEAR_CARDS
    assert "SENSOR" not in NONLINEAR_CARDS and "ACTUATOR" not in NONLINEAR_CARDS
    assert {"AERO", "TIMEF", "MODE", "PHI"}.isdisjoint(NONLINEAR_CARDS)
