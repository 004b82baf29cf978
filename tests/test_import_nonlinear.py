"""A nonlinear run on an imported model: the NASTRAN-95 swept wing (D10-02-3A) imported with its
printed modes, a hardening torsion spring added at its tip grid with the paper's NL plant, run by
``dynresp run`` below and above the wing's linear flutter speed.

At a very small amplitude the cubic spring is inert (K1 = 0: the structure is the imported one),
so the response must do what the linear flutter result of the same imported deck says: decay
below the flutter speed, grow above it. The fictitious spring (CELAS2, cancelled by the GAIN
until the SWITCH) keeps the linear core stable at both speeds; that is checked too, by p-k on the
core. The case lives in ``<repo>/../shared/external``; the test skips, saying why, without it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynresp_py.io.hdf5 import read_result

N95 = Path(__file__).resolve().parents[1].parent / "shared" / "external" / "nastran95-swept-wing"
K3 = 1.0e4        # hardening (in lbf / rad^3)
KF = 8.0          # fictitious torsion spring at grid 11 (in lbf / rad), cancelled by GAIN CANCEL
NL_PLANT = f"""$ the paper's NL plant at grid 11, component 5 (rotation about basic y: mostly the wing's torsion)
CELAS2,901,{KF},11,5
TIMEF,1,0.0,0.2048,2.0e-4
$ a very small 1-cosine torsion moment pulse (in lbf), half a flutter period long
DFORCE,1,11,5,1.0e-6,OMCOS,0.0,0.0036
SENSOR,TH,11,5
GAIN,CANCEL,TH,{KF}
$ hardening spring: K1 = 0 (the imported structure at small amplitude), K3 > 0
NLCUBIC,MEL,TH,0.0,{K3}
SUM,MNL,CANCEL,1.0,MEL,-1.0
SWITCH,SW,MNL,0.12
ACTUATOR,1,11,5,SW
OUTGRID,11,3
"""


def dynresp(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dynresp_py", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def wing(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float, int]:
    """The folder of the imported deck, the NL deck and the core deck; the p-k flutter speed and the
    (0-based) index of the root that crosses."""
    if not N95.is_dir():
        pytest.skip(f"third-party case folder {N95} is absent (it is not part of the repository)")
    from dynresp_py.importers.api import import_nastran
    from dynresp_py.solvers.flutter import flutter

    d = tmp_path_factory.mktemp("n95nl")
    out = d / "wing.dat"
    import_nastran(str(N95 / "d10023a.inp"), str(out), modes=str(N95 / "d10023a.out"))
    cross = flutter(str(out)).crossings[0]
    vf, root = float(cross[0]), int(cross[2]) - 1
    aero = next(ln for ln in out.read_text().splitlines() if ln.startswith("AERO,"))
    includes = "INCLUDE 'wing_structure.inc'\nINCLUDE 'wing_aero.inc'\n"
    (d / "nl.dat").write_text(includes + aero + "\n" + NL_PLANT)
    speeds = ",".join(str(round(vf * s)) for s in (0.8, 0.93, 1.05, 1.1))
    (d / "core.dat").write_text(includes + f"CELAS2,901,{KF},11,5\n" + aero + "\nFLUTTER,1,PK,1\n"
                                f"FLFACT,1,{speeds}\n")
    return d, vf, root


def test_linear_core_with_the_fictitious_spring_is_stable_at_both_speeds(wing: tuple[Path, float, int]) -> None:
    from dynresp_py.solvers.flutter import flutter

    d, vf, _ = wing
    res = flutter(str(d / "core.dat"))
    assert all(c[0] > 1.1 * vf for c in res.crossings), (res.crossings, vf)


@pytest.mark.parametrize(("ratio", "grows"), [(0.93, False), (1.05, True)])
def test_small_amplitude_response_follows_linear_flutter(wing: tuple[Path, float, int], ratio: float,
                                                         grows: bool) -> None:
    d, vf, root = wing
    out = d / f"nl_{ratio}.h5"
    r = dynresp("run", str(d / "nl.dat"), "--set", f"AERO.V={vf * ratio}", "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    res = read_result(out)
    assert res.status == ("divergent" if grows else "decaying"), (res.status, res.status_reason)
    # and quantitatively: the envelope's growth rate and frequency against the p-k root of the same
    # imported deck at that speed (its eigenvalue p: Re p the growth rate, Im p / 2 pi the frequency).
    # p-k's Re p is a first-order decay-rate estimate (exact at g = 0), the envelope fit a separate
    # time-domain solution: measured 4 % and 0.6 % apart in sigma, 0.2 % and 0.3 % in frequency;
    # bounds 15 % and 3 %.
    from dynresp_py.solvers.flutter import flutter

    pk = d / f"pk_{ratio}.dat"
    pk.write_text("INCLUDE 'wing_structure.inc'\nINCLUDE 'wing_aero.inc'\n"
                  + (d / "nl.dat").read_text().splitlines()[2] + f"\nFLUTTER,1,PK,1\nFLFACT,1,{vf * ratio}\n")
    fr = flutter(str(pk))
    p = complex(fr.eigenvalue[0, root])
    env = res.envelope["TH"]
    assert abs(env["sigma"] - p.real) <= 0.15 * abs(p.real), (env["sigma"], p)
    f = abs(p.imag) / (2 * np.pi)
    assert abs(env["frequency"] - f) <= 0.03 * f, (env["frequency"], f)
    peak = float(np.max(np.abs(res.signals["TH"])))
    # very small amplitude: the cubic stiffness K3 TH^2 stays below 1e-3 of the fictitious spring's
    assert K3 * peak ** 2 < 1e-3 * KF, peak
