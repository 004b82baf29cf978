"""Write the case decks and the study file of the missile-fin study (from model.json).

Run after ``make_model.py`` and ``fit_actuator.py``: ``python decks/missile_fin/make_decks.py
[OUTDIR]``.

Files written beside this script, or into OUTDIR when given (all plain text, committed; a test
regenerates them into a temporary folder and compares the text):

* ``plant.inc``: the NL plant of the paper's figure 4 shared by every case: the modal model
  (``modes.inc``), the strips (``aero.inc``), CMASS2 removing the fictitious inertia, CELAS2
  removing the reduced actuator spring that is still in the modes, CELAS2 fictitious spring KF
  (2x the actuator's initial stiffness) on the hinge DOF (294,4), SENSOR TH on it, GAIN CANCEL
  = +KF TH (cancels the fictitious spring in the simulation zone), SUM MT = CANCEL - MACT
  (MACT is the actuator element's moment, applied with a minus sign: a restoring element),
  SWITCH SW at TOFF (end of the simulation zone), ACTUATOR on (294,4); the DFORCE 1-cosine
  hinge-moment impulse lasting half a flutter period; TIMEF, AERO, OUTGRID, LOOP.
* ``fin_linear.dat`` (MACT = GAIN k0), ``fin_softening.dat`` (NLGAIN, ``actuator_nlgain.inc``),
  ``fin_hysteresis.dat`` (SLIDER, ``actuator_slider.inc``), ``fin_preload016.dat`` and
  ``fin_preload080.dat`` (SLIDER + PRELOAD of 0.16 M0 and 0.8 M0 given as a hinge moment:
  ``PRELOAD TH VALUE MACT``).
* ``table1.dat``: the "modified and fixed" structure alone (CMASS2 removes the inertia, CELAS2
  restores the actuator's initial stiffness): ``dynresp modes table1.dat --baseline
  baseline_modes.txt --normalize`` prints the paper's Table 1 for this model.
* ``flutter.dat``: the same structure with the strips and a g-method FLUTTER (figure 10).
* ``study.yaml``: flutter velocity against the impulse amplitude for all cases (figure 17).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

M0 = 1.25  # Nm: the fin's maximum design static hinge moment (the static test goes to it)
KF_RATIO = 2.0  # fictitious spring / initial actuator stiffness
DT = 1.6e-4  # s (about 100 steps per period of the 60 Hz flutter mode)
TOFF = 0.80  # s: end of the simulation zone (about 45 periods of the flutter mode)
TWF = 1.20  # s: end of the window (decay zone 0.4 s with the stiffened core)
T1 = 0.005  # s: start of the impulse
HINGE = (294, 4)
ROOT = (240, 5)
AMPLITUDES = [0.05, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.2, 1.6, 2.4, 3.2]  # Nm, peak of the impulse


def header(title: str) -> str:
    return (f"$ {title}\n$ Generic missile, soft fin 4 actuator (decks/missile_fin, make_decks.py; "
            "see docs/missile_fin.md)\n")


def main(out: Path = HERE) -> None:
    """Write the decks into ``out`` (default: this folder) from model.json and actuator_fit.json."""
    out = Path(out)
    info = json.loads((HERE / "model.json").read_text())
    fit = json.loads((HERE / "actuator_fit.json").read_text())
    k0 = info["k0"]
    kf = KF_RATIO * k0
    vf, ff = info["flutter_baseline"]
    t2 = 0.5 / ff  # half a period of the baseline flutter frequency
    g, c = HINGE
    rg, rc = ROOT
    refc = info["refc"]
    rho = info["rho"]

    structure_fix = (
        "$ remove the fictitious inertia of the modified modes (paper 2.3.1)\n"
        f"CMASS2,901,{-info['i_fict']:.9g},{rg},{rc}\n"
    )
    plant = header("NL plant (paper figure 4), included by every case deck") + (
        "INCLUDE 'modes.inc'\nINCLUDE 'aero.inc'\n" + structure_fix +
        "$ remove the reduced actuator spring still in the modes: the loop carries the actuator\n"
        f"CELAS2,902,{-info['k_red']:.9g},{g},{c}\n"
        f"$ fictitious stabilizing spring KF = {KF_RATIO:g} k0 (cancelled by CANCEL until the switch)\n"
        f"CELAS2,903,{kf:.9g},{g},{c}\n"
        f"SENSOR,TH,{g},{c},DISP\n"
        f"GAIN,CANCEL,TH,{kf:.9g}\n"
        "$ MT = +KF TH - M(TH): cancel the fictitious spring, apply the actuator's restoring moment\n"
        "SUM,MT,CANCEL,1.0,MACT,-1.0\n"
        f"SWITCH,SW,MT,{TOFF}\n"
        f"ACTUATOR,1,{g},{c},SW,1.0\n"
        f"$ 1-cosine hinge-moment impulse (Nm), half a flutter period ({t2 * 1e3:.3f} ms)\n"
        f"DFORCE,1,{g},{c},1.0,OMCOS,{T1},{t2:.6g}\n"
        f"TIMEF,1,0.0,{TWF},{DT}\n"
        f"AERO,0,{0.9 * vf:.1f},{rho},{refc},0.0\n"
        f"OUTGRID,{g},{c}\nOUTGRID,1804,3\n"
        "LOOP,HL,TH,MACT\n"
    )
    (out / "plant.inc").write_text(plant)
    cases = {
        "fin_linear.dat": ("linear actuator (initial stiffness k0)", f"GAIN,MACT,TH,{k0:.9g}\n"),
        "fin_softening.dat": ("softening actuator (NLGAIN)", "INCLUDE 'actuator_nlgain.inc'\nNLGAIN,MACT,TH,41\n"),
        "fin_hysteresis.dat": ("softening + hysteresis actuator (Maxwell slip)", "INCLUDE 'actuator_slider.inc'\n"),
        "fin_preload016.dat": ("hysteresis + static hinge moment 0.16 M0",
                               f"INCLUDE 'actuator_slider.inc'\nPRELOAD,TH,{0.16 * M0:g},MACT\n"),
        "fin_preload080.dat": ("hysteresis + static hinge moment 0.8 M0",
                               f"INCLUDE 'actuator_slider.inc'\nPRELOAD,TH,{0.8 * M0:g},MACT\n"),
    }
    for name, (title, body) in cases.items():
        (out / name).write_text(header(title) + "INCLUDE 'plant.inc'\n" + body)
    fixed = (
        "$ remove the fictitious inertia, restore the actuator's initial stiffness k0\n"
        + structure_fix + f"CELAS2,902,{k0 - info['k_red']:.9g},{g},{c}\n"
    )
    (out / "table1.dat").write_text(
        header("modified-and-fixed structure (paper Table 1): dynresp modes table1.dat "
               "--baseline baseline_modes.txt --normalize")
        + "INCLUDE 'modes.inc'\n" + fixed)
    (out / "flutter.dat").write_text(
        header("baseline linear flutter, g-method (paper figure 10)")
        + "INCLUDE 'modes.inc'\nINCLUDE 'aero.inc'\n" + fixed
        + f"AERO,0,{vf:.1f},{rho},{refc},0.0\n"
        + "FLUTTER,1,G,2\nFLFACT,2,40.0,THRU,220.0,37\n")
    series = [
        ("linear", "fin_linear.dat"), ("softening", "fin_softening.dat"),
        ("softening + hysteresis", "fin_hysteresis.dat"),
        ("hysteresis, 0.16 M0", "fin_preload016.dat"), ("hysteresis, 0.8 M0", "fin_preload080.dat"),
    ]
    lines = ["# Flutter velocity against the impulse amplitude, all cases (paper figure 17).",
             "# dynresp sweep decks/missile_fin/study.yaml   (make_decks.py writes this file)",
             "deck: fin_linear.dat", "series:"]
    for nm, dk in series:
        lines += [f"  - name: \"{nm}\"", f"    deck: {dk}"]
    lines += ["grid:", f"  DFORCE.1.SCALE: {AMPLITUDES}", "boundary:", "  field: AERO.V",
              "  low: 80.0", "  high: 160.0", "  tol: 0.5", "  unstable: [divergent]", "jobs: 2",
              "output: study.h5", ""]
    (out / "study.yaml").write_text("\n".join(lines))
    print(f"k0 {k0} Nm/rad, KF {kf} Nm/rad, impulse T2 {t2 * 1e3:.3f} ms, slider initial "
          f"{fit['k_initial_slider']:.2f} Nm/rad")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
