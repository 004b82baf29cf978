"""The missile-fin study at Mach 2 with first-order piston theory on the strips: decks derived from
``../missile_fin`` (its modes, strips, actuator fit and NL plant), written beside this script.

``python decks/missile_fin_m2/make_decks.py`` writes:

* ``plant.inc``: ``../missile_fin/plant.inc`` with AERO MACH 2.0 and ``PISTON,1,NO,1.4,STRIPTH``
  (the strips' geometry, elastic axes and widths unchanged; the fins' hinge line is 0.3 semichords
  ahead of mid-chord, the wings' elastic axis 0.2);
* ``fin_linear.dat``, ``fin_softening.dat``, ``fin_hysteresis.dat``, ``fin_preload016.dat``,
  ``fin_preload080.dat``: the five actuator cases of ``../missile_fin`` (linear GAIN k0 = 60 Nm/rad,
  the softening NLGAIN fit, softening + Maxwell-slip hysteresis, and the hysteretic actuator under a
  static hinge moment of 0.16 M0 and 0.8 M0), unchanged but for the plant;
* ``flutter.dat``: linear p-k flutter of the fixed structure (actuator stiffness k0, CELAS2 902
  59.4 on top of the modes' 0.6) from 100 to 1500 m/s at sea level;
* ``flutter_hinge.dat``: the same with the hinge stiffness KH (CELAS2 902 = KH - 0.6) as the
  only change: the softened actuator (``--set CELAS2.902.K=...``);
* ``study.yaml``: flutter speed against the impulse amplitude, the five cases, Mach 2.

The Mach number is held at 2 while the airspeed varies (non-matched, as the subsonic study holds
Mach 0): at sea level M = 2 is 681 m/s.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "missile_fin"
MACH = 2.0
AMPLITUDES = [0.05, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.2, 1.6, 2.4, 3.2]  # Nm, peak of the hinge-moment impulse


def plant() -> str:
    text = (SRC / "plant.inc").read_text()
    text = text.replace("INCLUDE '", "INCLUDE '../missile_fin/")
    text, n = re.subn(r"(?m)^AERO,0,([^,]+),([^,]+),([^,]+),0\.0$",
                      lambda m: f"AERO,0,{m[1]},{m[2]},{m[3]},{MACH}\n$ first-order piston theory on every "
                                "strip (docs/piston.md)\nPISTON,1,NO,1.4,STRIPTH", text)
    if n != 1:
        raise SystemExit("make_decks.py: the AERO card of ../missile_fin/plant.inc was not found")
    return text.replace("$ NL plant (paper figure 4)", f"$ NL plant (paper figure 4) at Mach {MACH}, piston theory")


def flutter(kh: float | None) -> str:
    text = (SRC / "flutter.dat").read_text().replace("INCLUDE '", "INCLUDE '../missile_fin/")
    text = re.sub(r"(?m)^AERO,0,[^,]+,([^,]+),([^,]+),0\.0$", rf"AERO,0,400.0,\1,\2,{MACH}\n"
                  "PISTON,1,NO,1.4,STRIPTH", text)
    text = re.sub(r"(?m)^FLUTTER,1,G,2$", "FLUTTER,1,PK,2", text)
    text = re.sub(r"(?m)^FLFACT,2,.*$", "FLFACT,2,100.0,THRU,1500.0,57", text)
    if kh is not None:
        text = re.sub(r"(?m)^CELAS2,902,[^,]+,", f"CELAS2,902,{kh - 0.6:g},", text)
    return f"$ Mach {MACH}, first-order piston strips (decks/missile_fin_m2/make_decks.py)\n" + text


def case(src: str) -> str:
    text = (SRC / src).read_text()
    text = text.replace("INCLUDE 'actuator", "INCLUDE '../missile_fin/actuator")
    return f"$ Mach {MACH}, first-order piston strips (decks/missile_fin_m2/make_decks.py)\n" + text


CASES = ["fin_linear.dat", "fin_softening.dat", "fin_hysteresis.dat", "fin_preload016.dat", "fin_preload080.dat"]
SERIES = [("linear", "fin_linear.dat"), ("softening", "fin_softening.dat"),
          ("softening + hysteresis", "fin_hysteresis.dat"), ("hysteresis, 0.16 M0", "fin_preload016.dat"),
          ("hysteresis, 0.8 M0", "fin_preload080.dat")]
STUDY = """# Flutter speed against the impulse amplitude at Mach 2 (piston strips), all cases.
# dynresp sweep decks/missile_fin_m2/study.yaml   (make_decks.py writes this file)
deck: fin_softening.dat
series:
{series}grid:
  DFORCE.1.SCALE: {amps}
boundary:
  field: AERO.V
  low: 100.0
  high: 700.0
  tol: 10.0
  unstable: [divergent]
jobs: 2
output: study.h5
"""


def main(out: Path = HERE) -> None:
    out = Path(out)
    series = "".join(f'  - name: "{name}, Mach {MACH:g}"\n    deck: {deck}\n' for name, deck in SERIES)
    files = {"plant.inc": plant(), **{c: case(c) for c in CASES}, "flutter.dat": flutter(None),
             "flutter_hinge.dat": flutter(30.0), "study.yaml": STUDY.format(amps=AMPLITUDES, series=series)}
    for name, text in files.items():
        (out / name).write_text(text)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
