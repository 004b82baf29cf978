"""MODEIC (initial modal displacement and velocity as an equivalent impulse) against solve_ivp on
the oscillator of osc.dat (its spring in the loop), and its deck errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dynresp_py as dr
from dynresp_py.errors import DeckError

OSC = Path(__file__).parent / "decks_iom" / "osc.dat"
M_, C_, K_ = 2.0, 4.0, 400.0   # kg, N s/m, N/m: m x'' + c x' + k x = f(t), the loop's spring
TOFF = 10.0


def pulse(t: float) -> float:
    return 10 * 0.5 * (1 - np.cos(2 * np.pi * (t - 0.1) / 0.2)) if 0.1 <= t <= 0.3 else 0.0


def run_ic(tmp_path: Path, q0: float, v0: float, dt: float) -> dr.Result:
    txt = OSC.read_text().replace("TIMEF,1,0.0,16.0,0.002", f"TIMEF,1,0.0,16.0,{dt}") + f"MODEIC,1,{q0},{v0}\n"
    p = tmp_path / "ic.dat"
    p.write_text(txt)
    return dr.run(p)


def direct(t: np.ndarray, q0: float, v0: float) -> np.ndarray:
    sol = solve_ivp(lambda s, y: [y[1], (pulse(s) - C_ * y[1] - K_ * y[0]) / M_], (0, t[-1]), [q0, v0],
                    t_eval=t, rtol=1e-11, atol=1e-14, max_step=0.005)
    return sol.y[0]


# max errors (m) over the zone after t0, measured at DT = 0.004, 0.002, 0.001 s (peak 3-10 mm)
@pytest.mark.parametrize(("q0", "v0", "measured"), [
    (0.0, 0.05, (2.36e-6, 5.91e-7, 1.51e-7)),
    (0.01, 0.0, (3.12e-6, 7.83e-7, 2.00e-7)),
    (0.01, -0.05, (2.53e-6, 6.35e-7, 1.62e-7)),
])
def test_initial_conditions_match_the_direct_integration_second_order(
        tmp_path: Path, q0: float, v0: float, measured: tuple[float, ...]) -> None:
    errs = []
    for dt in (0.004, 0.002, 0.001):
        res = run_ic(tmp_path, q0, v0, dt)
        zone = res.time < TOFF
        x = res.signals["X"][zone]
        ref = direct(res.time[zone], q0, v0)
        # the sample at t0 holds the mean of both sides of the displacement jump, 0.5 q0
        errs.append(max(float(np.abs(x[1:] - ref[1:]).max()), abs(x[0] - 0.5 * q0)))
    assert errs[1] < 3.0 * measured[1], errs
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0, errs
    assert res.status == "decaying"


def test_modeic_of_a_missing_mode_is_a_deck_error(tmp_path: Path) -> None:
    p = tmp_path / "bad.dat"
    p.write_text(OSC.read_text() + "MODEIC,3,0.01,0.0\n")
    with pytest.raises(DeckError, match=r"MODEIC.*MID.*mode 3 does not exist"):
        dr.run(p)
