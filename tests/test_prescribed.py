"""A DOF driven by a prescribed motion (a commanded control surface): a stiff, damped penalty spring
KP on the DOF in the linear block and the command KP cmd(t) through the loop (SIGNAL, GAIN,
ACTUATOR). Against the exact constrained system integrated by solve_ivp: the error falls as
1/sqrt(KP) (the damper's lag, 2 zeta cmd' sqrt(m2 / KP)), see docs/excitation.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import dynresp_py as dr

M1, C1, K1, M2, KC = 2.0, 4.0, 400.0, 0.5, 200.0   # kg, N s/m, N/m; the surface's mass and coupling
TT = [0.0, 1.0, 3.0, 4.0, 16.0]
CMD = [0.0, 0.01, -0.01, 0.0, 0.0]                # m, the prescribed motion of DOF 2
TOFF = 10.0


def deck_text(kp: float, dt: float) -> str:
    c2 = 2 * 0.7 * np.sqrt(kp * M2)               # the penalty mode at 70 % of critical damping
    return f"""MODE,1,0.0,{M1},0.0
MODE,2,0.0,{M2},0.0
PHI,1,1,1.0,0.0
PHI,2,1,0.0,1.0
GDAMP,1,1,{C1}
GDAMP,2,2,{c2:.10g}
GSTIF,1,1,{K1 + KC}
GSTIF,2,2,{KC}
GSTIF,1,2,{-KC}
CELAS2,1,{kp},2,1
TIMEF,1,0.0,16.0,{dt}
TABLED1,9
,0.0,0.0,1.0,0.01,3.0,-0.01,4.0,0.0
,16.0,0.0,ENDT
SIGNAL,CMD,9
GAIN,PUSH,CMD,{kp}
SWITCH,SW,PUSH,{TOFF}
SENSOR,X2,2,1
ACTUATOR,1,2,1,SW
OUTGRID,1,1
"""


def constrained(t: np.ndarray) -> np.ndarray:
    """x2 = cmd(t) exactly: m1 x1'' + c1 x1' + (k1 + kc) x1 = kc cmd(t), by solve_ivp."""
    sol = solve_ivp(lambda s, y: [y[1], (KC * np.interp(s, TT, CMD) - C1 * y[1] - (K1 + KC) * y[0]) / M1],
                    (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-14, max_step=0.005)
    return sol.y[0]


def test_prescribed_motion_by_a_penalty_spring_converges_to_the_constrained_system(tmp_path: Path) -> None:
    e1, e2 = [], []
    for kp in (1.0e4, 1.0e5):
        p = tmp_path / "pm.dat"
        p.write_text(deck_text(kp, 0.001))
        res = dr.run(p)
        zone = res.time < TOFF
        ref = constrained(res.time[zone])
        e1.append(float(np.abs(res.outputs["1_1"][zone] - ref).max() / np.abs(ref).max()))
        e2.append(float(np.abs(res.signals["X2"][zone] - np.interp(res.time[zone], TT, CMD)).max() / 0.01))
    # measured: x1 2.6e-2, 7.8e-3 of its peak; x2 tracks the command to 2.3e-2, 4.4e-3 of its peak
    assert e1[1] < 2.5e-2 and e2[1] < 1.5e-2, (e1, e2)
    assert 2.5 < e1[0] / e1[1] < 4.0, e1        # 1/sqrt(KP): sqrt(10) = 3.16
    assert e2[0] / e2[1] > 2.5, e2
