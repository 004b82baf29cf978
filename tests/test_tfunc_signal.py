"""SIGNAL (a commanded table read at t) and TFUNC (a transfer function stepped exactly with a
first-order hold), against scipy.signal.lsim and independent solve_ivp integrations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import signal as ss
from scipy.integrate import solve_ivp

import dynresp_py as dr
from dynresp_py.errors import DeckError

OSC = Path(__file__).parent / "decks_iom" / "osc.dat"
M_, C_, K_ = 2.0, 4.0, 400.0       # kg, N s/m, N/m (osc.dat)
TOFF = 10.0
WN, ZETA = 2 * np.pi * 5.0, 0.5    # the servo: wn^2 / (s^2 + 2 zeta wn s + wn^2)
TAU = 0.005                        # s, a first-order lag in the loop (it takes 2 of the 4 N s/m of damping)


def pulse(t: float) -> float:
    return 10 * 0.5 * (1 - np.cos(2 * np.pi * (t - 0.1) / 0.2)) if 0.1 <= t <= 0.3 else 0.0


def table(tid: int, x: np.ndarray, y: np.ndarray) -> str:
    """A TABLED1 card, four (x, y) pairs per continuation line."""
    pairs = [f"{a:.12g},{b:.12g}" for a, b in zip(x, y, strict=True)] + ["ENDT"]
    body = "".join("," + ",".join(pairs[i:i + 4]) + "\n" for i in range(0, len(pairs), 4))
    return f"TABLED1,{tid}\n{body}"


def chirp(t: np.ndarray) -> np.ndarray:
    """0.5 -> 10 Hz over 2 s, then 0."""
    return np.where(t < 2.0, np.sin(2 * np.pi * (0.5 * t + 4.75 * t**2 / 2.0)), 0.0)


def write(tmp_path: Path, extra: str, replace: tuple[str, str] | None = None) -> Path:
    txt = OSC.read_text()
    if replace is not None:
        txt = txt.replace(*replace)
    p = tmp_path / "deck.dat"
    p.write_text(txt + extra)
    return p


SERVO = f"{WN**2:.15g},{WN**2:.15g},0.0,{2 * ZETA * WN:.15g},0.0,1.0"


def test_tfunc_matches_lsim_on_a_step_and_a_chirp(tmp_path: Path) -> None:
    tc = np.arange(0.0, 2.0 + 1e-9, 0.002)
    extra = (table(7, np.array([0.0, 0.501, 0.501 + 1e-6, 16.0]), np.array([0.0, 0.0, 1.0, 1.0]))
             + table(8, np.r_[tc, 16.0], np.r_[chirp(tc), 0.0])
             + f"SIGNAL,STEP,7\nTFUNC,SSTEP,STEP,{SERVO}\nSIGNAL,CHIRP,8\nTFUNC,SCHIRP,CHIRP,{SERVO}\n")
    res = dr.run(write(tmp_path, extra))
    t = res.time
    sys = ss.lti([WN**2], [1.0, 2 * ZETA * WN, WN**2])
    for cmd, out in (("STEP", "SSTEP"), ("CHIRP", "SCHIRP")):
        # the command is the table read at t
        x, y = ((np.array([0.0, 0.501, 0.501 + 1e-6, 16.0]), np.array([0.0, 0.0, 1.0, 1.0])) if cmd == "STEP"
                else (np.r_[tc, 16.0], np.r_[chirp(tc), 0.0]))
        np.testing.assert_allclose(res.signals[cmd], np.interp(t, x, y), rtol=0, atol=1e-12)
        # lsim interpolates its input linearly between samples: the same hold, so the same samples
        _, ref, _ = ss.lsim(sys, res.signals[cmd], t)
        err = np.abs(res.signals[out] - ref).max() / np.abs(ref).max()
        assert err < 1e-9, (out, err)
    # the step settles at the DC gain 1; the chirp's output falls past the 5 Hz corner
    assert abs(res.signals["SSTEP"][t > 3.0].mean() - 1.0) < 1e-6


def loop_deck(tmp_path: Path, dt: float) -> Path:
    """osc.dat with its loop spring acting through a lag on (x - command): f = -K H(s) (x - cmd)."""
    tt = np.array([0.0, 1.0, 3.0, 4.0, 16.0])
    cmd = np.array([0.0, 0.01, -0.01, 0.0, 0.0])
    extra = table(9, tt, cmd) + f"SIGNAL,CMD,9\nSUM,ERR,X,1.0,CMD,-1.0\nTFUNC,LAG,ERR,1.0,1.0,0.0,{TAU}\n"
    p = write(tmp_path, extra, ("GAIN,SPRING,X,-400.0", "GAIN,SPRING,LAG,-400.0"))
    p.write_text(p.read_text().replace("TIMEF,1,0.0,16.0,0.002", f"TIMEF,1,0.0,16.0,{dt}"))
    return p


def direct_loop(t: np.ndarray) -> np.ndarray:
    """m x'' + c x' = f(t) - K z, tau z' = (x - cmd(t)) - z, by solve_ivp (no code shared)."""
    tt = np.array([0.0, 1.0, 3.0, 4.0, 16.0])
    cmd = np.array([0.0, 0.01, -0.01, 0.0, 0.0])

    def rhs(s: float, y: np.ndarray) -> list[float]:
        return [y[1], (pulse(s) - C_ * y[1] - K_ * y[2]) / M_, (y[0] - np.interp(s, tt, cmd) - y[2]) / TAU]

    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-14, max_step=0.005,
                    method="LSODA")
    return sol.y[0]


def test_actuator_on_rotation_minus_command_through_a_lag_converges_second_order(tmp_path: Path) -> None:
    errs = []
    for dt in (0.004, 0.002, 0.001):
        res = dr.run(loop_deck(tmp_path, dt))
        zone = res.time < TOFF
        ref = direct_loop(res.time[zone])
        x = res.signals["X"][zone]
        errs.append(float(np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean(ref**2))))
    # measured 2.56e-3, 6.45e-4, 1.62e-4 (the march is second order in DT, the hold too)
    assert errs[1] < 2e-3, errs
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0, errs


def test_tfunc_improper_or_empty_is_a_deck_error(tmp_path: Path) -> None:
    p = write(tmp_path, "TFUNC,BAD,X,1.0,1.0,1.0,0.0\n")
    with pytest.raises(DeckError, match=r"TFUNC.*B2.*improper"):
        dr.run(p)
    p = write(tmp_path, "TFUNC,BAD,X,1.0,0.0\n")
    with pytest.raises(DeckError, match="denominator is 0"):
        dr.run(p)
    p = write(tmp_path, "SIGNAL,CMD,42\n")
    with pytest.raises(DeckError, match="TABLED1 42 does not exist"):
        dr.run(p)


def test_hb_refuses_a_tfunc_in_the_loop(tmp_path: Path) -> None:
    """The describing-function closure has no frequency-dependent gains: a TFUNC is refused (exit 2)."""
    from click.testing import CliRunner

    from dynresp_py.cli.hb import hb_cmd

    section = Path(__file__).resolve().parent.parent / "decks" / "section"
    text = (section / "section_hardening.dat").read_text()
    text = text.replace("QHHFILE, qhh_jones.h5", f"QHHFILE, {section / 'qhh_jones.h5'}")
    old = "SUM, MNL, CANCEL, 1.0, MEL, -1.0"
    assert old in text
    text = text.replace(old, "TFUNC, LAG, MEL, 1.0, 1.0, 0.0, 0.001\nSUM, MNL, CANCEL, 1.0, LAG, -1.0")
    p = tmp_path / "lag.dat"
    p.write_text(text)
    r = CliRunner().invoke(hb_cmd, [str(p), "--velocities", "40:100:31", "-o", str(tmp_path / "x.h5")])
    assert r.exit_code == 2, r.output
    assert "TFUNC" in r.output and "lag.dat" in r.output and "frequency" in r.output
