"""Write ``wind_tunnel.dat``: the paper's wind-tunnel experiment (its section 4, figure 18) as a deck.

The missile sits at a constant speed slightly below the linear flutter speed (150.19 m/s). The
only dynamic excitation is the tunnel turbulence (GUST VKARMAN, seeded). The fin angle of the
soft fin 4 is swept by a slow 0.3 Hz saw-tooth command (SIGNAL CMD); its actuator (the fitted
Maxwell-slip SLIDER) acts on the error ERR = TH - CMD. Halfway through the window the angle of
attack steps by DALPHA. The output is fin 4's root bending moment (LOADOUT RBM, coefficients
from ``femodel.root_bending_coefficients``).

The angle-of-attack step is a static aerodynamic load on the horizontal surfaces (wings 2, 4 and
fins 2, 4; the vertical ones see no vertical incidence), the k = 0 gust column times
``V dalpha``: on each Theodorsen strip (semi-chord b, hinge-line position A semi-chords aft of
mid-chord, span WIDTH) the lift ``q 2 pi (2 b) WIDTH da`` acts at the quarter chord, i.e. a force
``P = -q 4 pi b WIDTH da`` on the plunge DOF (positive down) and a moment
``q 4 pi b^2 (A + 1/2) WIDTH da`` on the pitch DOF (nose-up). They are applied through the loop,
as ACTUATOR forces of GAINs on a SIGNAL AOA (the incidence, rad, ramped over 20 ms), rather than as
DFORCE STEP cards: the linear block solves its window as periodic, so a step still on at the end
of the window wraps round to t = 0 and starts the run with a transient; the loop is causal.
``da`` is the incidence in the strip's own frame: the missile's incidence times the vertical
component ``n . e_z`` of the surface normal (``n = e_x x s``). The missile is pitched nose-down
(DALPHA < 0 about the body), so fin 4, whose normal points down, sees a positive incidence that
adds to the load its command gives.

Run from this folder: ``python make_wind_tunnel.py`` (about 10 s: it rebuilds the modes for the
root-moment coefficients); ``python make_wind_tunnel.py --figure`` runs the deck and draws
``docs/figures/wind_tunnel.png`` (the analogue of the paper's figure 18).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from femodel import DIRS, SOFT_FIN, root_bending_coefficients  # noqa: E402
from make_model import SURF_INDEX, build  # noqa: E402

V = 146.0  # m/s, tunnel speed: between the critical speeds at 0.16 M0 and 0.8 M0
F_SWEEP = 0.3  # Hz, saw-tooth (triangle) fin sweep
CMD_PEAK = 0.04  # rad, peak of the fin command (reached at half the sweep period, 1.667 s)
T_AOA = 0.6  # s, time of the angle-of-attack step (halfway through the window)
DALPHA = -0.004  # rad, missile incidence step (nose-down: fin 4 sees +0.004 rad)
T_AOA_RISE = 0.02  # s, rise time of the step (a ramp, so that it excites no transient)
TOFF = 1.2  # s, end of the simulation zone (SWITCH)
TWF = 1.6  # s, end of the window (0.4 s decay zone with the stiffened core)
DT = 1.6e-4  # s, as the fin decks
KF = 120.0  # Nm/rad, fictitious stabilizing spring (2 k0), as plant.inc
GUST_RMS = 0.01  # m/s, turbulence rms
GUST_L = 0.5  # m, turbulence scale length (tunnel: of the order of the test section)
SEED = 3


def aoa_cards(rho: float, dalpha: float, t1: float) -> list[str]:
    """The static load of an incidence step dalpha (rad): per strip DOF a GAIN on SIGNAL AOA and an ACTUATOR."""
    q = 0.5 * rho * V**2
    out = []
    sid = 100
    for line in (HERE / "aero.inc").read_text().splitlines():
        if not line.startswith("STRIPTH"):
            continue
        f = line.split(",")
        g, b, a, width = int(f[1]), float(f[2]), float(f[3]), float(f[4])
        surf = {v: k for k, v in SURF_INDEX.items()}[(g - 1000) // 100]
        idx = int(surf[-1])
        nz = float(np.cross([1.0, 0.0, 0.0], DIRS[idx])[2])
        if abs(nz) < 0.5:
            continue
        da = dalpha * nz
        lift = q * 4 * np.pi * b * width * da
        for comp, val in ((3, -lift), (5, lift * b * (a + 0.5))):
            sid += 1
            out += [f"GAIN,A{sid},AOA,{val / dalpha:.9g}", f"ACTUATOR,{sid},{g},{comp},A{sid},1.0"]
    tr = T_AOA_RISE
    return ["SIGNAL,AOA,8", "TABLED1,8", f",0.0,0.0,{t1:.6g},0.0,{t1 + tr:.6g},{dalpha:.6g},ENDT", *out]


def command_table() -> list[str]:
    """TABLED1 7: the saw-tooth fin command, 0 at t = 0, CMD_PEAK at half a period, 0 after one."""
    tp = 1.0 / F_SWEEP
    pts = [(0.0, 0.0), (tp / 2, CMD_PEAK), (tp, 0.0)]
    return ["TABLED1,7", "," + ",".join(f"{x:.6g},{y:.6g}" for x, y in pts) + ",ENDT"]


def main(out: Path = HERE) -> None:
    info = json.loads((HERE / "model.json").read_text())
    m = build()
    coef = root_bending_coefficients(m["fe_m"], m["mod"], SOFT_FIN)
    slider = (HERE / "actuator_slider.inc").read_text().replace("SLIDER,MACT,TH,", "SLIDER,MACT,ERR,")
    lines = [
        "$ wind-tunnel experiment (paper section 4, figure 18): turbulence, 0.3 Hz fin sweep, AoA step",
        "$ Generic missile, soft fin 4 actuator (decks/missile_fin, make_wind_tunnel.py; see docs/missile_fin.md)",
        "INCLUDE 'modes.inc'", "INCLUDE 'aero.inc'",
        "$ remove the fictitious inertia of the modified modes (paper 2.3.1)",
        f"CMASS2,901,{-info['i_fict']:.9g},{info['root_grid']},5",
        "$ remove the reduced actuator spring still in the modes: the loop carries the actuator",
        f"CELAS2,902,{-info['k_red']:.9g},294,4",
        f"CELAS2,903,{KF:.9g},294,4", "SENSOR,TH,294,4,DISP", f"GAIN,CANCEL,TH,{KF:.9g}",
        "$ the fin command (rad) and the actuator on the error ERR = TH - CMD",
        "SIGNAL,CMD,7", *command_table(), "SUM,ERR,TH,1.0,CMD,-1.0",
        slider.rstrip(),
        "SUM,MT,CANCEL,1.0,MACT,-1.0", f"SWITCH,SW,MT,{TOFF}", "ACTUATOR,1,294,4,SW,1.0",
        f"$ tunnel turbulence: von Karman, rms {GUST_RMS} m/s, L {GUST_L} m",
        f"GUST,1,VKARMAN,{GUST_RMS},{GUST_L},0.0,{TWF},{SEED}",
        f"$ angle-of-attack step {DALPHA} rad at {T_AOA} s: static strip loads (k = 0 gust column x V dalpha)",
        *aoa_cards(info["rho"], DALPHA, T_AOA),
        "$ root bending moment of fin 4 (N m), femodel.root_bending_coefficients",
        "LOADOUT,RBM", "," + ",".join(f"{c:.9g}" for c in coef),
        f"TIMEF,1,0.0,{TWF},{DT}",
        f"AERO,0,{V},{info['rho']},{info['refc']},0.0",
        "OUTGRID,294,4", "LOOP,HL,ERR,MACT", "",
    ]
    (out / "wind_tunnel.dat").write_text("\n".join(lines))
    print(f"wrote {out / 'wind_tunnel.dat'}")


def figure(path: Path = HERE.parent.parent / "docs" / "figures" / "wind_tunnel.png") -> Path:
    """Run the deck and plot the root bending moment and the fin command against time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import dynresp_py as dr

    res = dr.run(str(HERE / "wind_tunnel.dat"))
    t = res.time
    live = np.nonzero(res.signals["MACT"])[0]  # the march's early stop leaves the rest at 0
    ok = np.isfinite(res.outputs["RBM"]) & (t <= min(TOFF, t[live[-1]]))
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5), height_ratios=[2, 1])
    a1.plot(t[ok], res.outputs["RBM"][ok], lw=0.6, color="C0")
    a1.set_ylabel("fin 4 root bending moment, N m")
    a1.set_ylim(-15, 15)
    a1.set_title(f"wind tunnel at {V:g} m/s: turbulence, 0.3 Hz fin sweep, AoA step at {T_AOA:g} s "
                 f"({res.status})", fontsize=9)
    a2.plot(t[ok], np.degrees(res.signals["CMD"][ok]), color="C1", label="fin command, deg")
    a2.plot(t[ok], res.signals["MACT"][ok] / 1.25 * 10, color="C2", lw=0.6,
            label="actuator moment, 10 x M/M0")
    a2.axhline(1.6, color="C2", ls=":", lw=0.8)
    a2.axhline(8.0, color="C2", ls="--", lw=0.8)
    a2.set_ylim(-1, 12)
    a2.set_xlabel("time, s")
    a2.legend(fontsize=8, loc="upper left")
    for a in (a1, a2):
        a.axvline(T_AOA, color="k", lw=0.5, ls="--")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    if "--figure" in sys.argv[1:]:
        print(f"wrote {figure()}")
    else:
        main()
