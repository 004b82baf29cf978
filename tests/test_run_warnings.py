"""The run warnings and the NaN/Inf check, each triggered on purpose and asserted.

A one-DOF oscillator (mass 2, its spring 400 in the loop, a fictitious spring 800 in the core
cancelled until the SWITCH) is changed in one way per case, so that exactly one check fires:

* tail_ratio: a STEP force (the response settles on a static deflection that has not died out
  when the window ends);
* closure residual: light damping (GDAMP 0.5, decay rate 0.125 1/s) in a window too short for
  the impulse response to die out, so the FFT's circular convolution differs from the march;
* unconverged steps: a USERFUN spring with a jump (-400 x - 50 sign x): at a zero crossing no
  consistent loop value exists and the iterations stop at their limit;
* Nyquist k: an aerodynamic table (QHHFILE) that ends at k = 0.05, far below the k = pi/DT
  REFC/(2V) the window's FFT needs;
* exit 3 from NaN/Inf in the march: a USERFUN that returns NaN after t = 1 s; a loop gain of
  -1e12 instead diverges so fast that only the early stop (TIMEF DIVLIM) keeps the march finite:
  exit 0, status divergent.

The thresholds asserted are the documented ones (docs/results.md): tail_ratio > 0.02, closure
residual > 1e-2, unconverged_steps > 0, k needed above the table's last k.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

import dynresp_py as dr
from dynresp_py.cli import main
from dynresp_py.solvers.diagnostics import TAIL_WARN

BASE = """\
MODE,1,0.0,2.0,0.0
PHI,1,1,1.0
GDAMP,1,1,4.0
CELAS2,1,800.0,1,1
TIMEF,1,0.0,16.0,0.002
DFORCE,1,1,1,10.0,OMCOS,0.1,0.2
SENSOR,X,1,1
GAIN,CANCEL,X,800.0
GAIN,SPRING,X,-400.0
SUM,LOOPF,CANCEL,1.0,SPRING,1.0
SWITCH,SW,LOOPF,10.0
ACTUATOR,1,1,1,SW
"""
USER = """\
import math


class Jump:
    \"\"\"A spring with a jump at x = 0: -400 x - 50 sign(x).\"\"\"

    def evaluate(self, t, x):
        return -400.0 * x - (50.0 if x > 0 else -50.0)

    def commit(self, t, x):
        pass


class Nan:
    \"\"\"The loop's spring, until it returns NaN after t = 1 s.\"\"\"

    def evaluate(self, t, x):
        return math.nan if t > 1.0 else -400.0 * x

    def commit(self, t, x):
        pass
"""
TAIL = "has not decayed by the end of the window"
CLOSURE = "closure residual"
UNCONV = "did not converge in the loop iterations"
NYQUIST = "Nyquist"


def deck(tmp_path: Path, *subs: tuple[str, str], extra: str = "") -> str:
    text = BASE
    for old, new in subs:
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "userwarn.py").write_text(USER)
    p = tmp_path / "w.dat"
    p.write_text(text + extra)
    return str(p)


def has(res, fragment: str) -> bool:
    return any(fragment in w for w in res.warnings)


def test_clean_run_has_no_warning(tmp_path: Path) -> None:
    """The control: the unchanged oscillator decays inside the window and warns of nothing."""
    res = dr.run(deck(tmp_path))
    assert res.warnings == []
    d = res.diagnostics
    assert d["tail_ratio"] < TAIL_WARN and d["closure_residual"] < 1e-2 and d["unconverged_steps"] == 0


def test_tail_ratio_warning(tmp_path: Path) -> None:
    res = dr.run(deck(tmp_path, ("OMCOS,0.1,0.2", "STEP,0.1")))
    assert res.diagnostics["tail_ratio"] > TAIL_WARN
    assert has(res, TAIL) and f"tail_ratio {res.diagnostics['tail_ratio']:.3g}" in " ".join(res.warnings)
    assert not has(res, CLOSURE) and not has(res, UNCONV)


def test_closure_residual_warning(tmp_path: Path) -> None:
    res = dr.run(deck(tmp_path, ("GDAMP,1,1,4.0", "GDAMP,1,1,0.5"), ("0.0,16.0,0.002", "0.0,10.3,0.002")))
    assert res.diagnostics["closure_residual"] > 1e-2
    assert has(res, CLOSURE) and not has(res, TAIL) and not has(res, UNCONV)


def test_unconverged_steps_warning(tmp_path: Path) -> None:
    res = dr.run(deck(tmp_path, ("GAIN,SPRING,X,-400.0", "USERFUN,SPRING,X,userwarn:Jump")))
    n = res.diagnostics["unconverged_steps"]
    assert n > 0
    assert has(res, f"{n} steps {UNCONV}")


def test_nyquist_k_warning(tmp_path: Path) -> None:
    with h5py.File(tmp_path / "q.h5", "w") as f:
        f.create_dataset("k", data=np.array([0.0, 0.05]))
        f.create_dataset("qhh", data=np.zeros((2, 1, 1), dtype=complex))
    res = dr.run(deck(tmp_path, extra="AERO,0,10.0,1.2,1.0\nQHHFILE,q.h5\n"))
    k_nyq = np.pi / 0.002 * 1.0 / (2 * 10.0)  # pi/DT * REFC / (2 V)
    assert res.diagnostics["k_needed"] == pytest.approx(k_nyq, rel=1e-12)
    assert has(res, NYQUIST) and has(res, "goes up to k = 0.05")
    # the same table reaching past the Nyquist k: no warning
    with h5py.File(tmp_path / "q.h5", "w") as f:
        f.create_dataset("k", data=np.array([0.0, 2 * k_nyq]))
        f.create_dataset("qhh", data=np.zeros((2, 1, 1), dtype=complex))
    assert not has(dr.run(deck(tmp_path, extra="AERO,0,10.0,1.2,1.0\nQHHFILE,q.h5\n")), NYQUIST)


def test_nan_in_the_march_exits_3(tmp_path: Path) -> None:
    d = deck(tmp_path, ("GAIN,SPRING,X,-400.0", "USERFUN,SPRING,X,userwarn:Nan"))
    out = tmp_path / "out.h5"
    r = CliRunner().invoke(main, ["run", d, "-o", str(out)])
    assert r.exit_code == 3, r.output
    assert "NaN or Inf" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_huge_loop_gain_stops_early_as_divergent(tmp_path: Path) -> None:
    """A loop gain of -1e12 (growth rate sqrt(1e12 / 2) ~ 7e5 1/s in the continuous system; the march
    grows by ~e^2 a step): the early stop (TIMEF DIVLIM) ends the march before it overflows. Exit 0,
    status divergent, the stop time and index in the file, every sample finite and those not marched
    zero and marked."""
    d = deck(tmp_path, ("GAIN,SPRING,X,-400.0", "GAIN,SPRING,X,-1.0E12"))
    out = tmp_path / "out.h5"
    r = CliRunner().invoke(main, ["run", d, "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "early stop" in r.output and "Traceback" not in r.output
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "divergent"
        n = int(f.attrs["stop_index"])
        t, x = f["time"][()], f["signals/X"][()]
        assert 0 < n < t.size and f.attrs["stop_time"] == t[n]
        assert np.all(np.isfinite(x)) and np.all(x[n:] == 0) and np.abs(x[:n]).max() > 0
        assert np.all(f["stopped"][()] == (np.arange(t.size) >= n))


ROOT = Path(__file__).resolve().parent.parent


def _exit3_message(args: list[str], tmp_path: Path) -> str:
    out = tmp_path / "out.h5"
    r = CliRunner().invoke(main, ["run", *args, "-o", str(out)])
    assert r.exit_code == 3, r.output
    assert not out.exists() and "Traceback" not in r.output
    return r.output


def test_unstable_core_advice_when_a_stiffer_fictitious_spring_helps(tmp_path: Path) -> None:
    """The typical section at 80 m/s (above its 68.2 m/s flutter speed) with its fictitious pitch
    spring removed: the core flutters, but with the pitch held fixed only the plunge is left,
    which cannot flutter: the advice is the fictitious spring."""
    msg = _exit3_message([str(ROOT / "decks/section/section_linear.dat"), "--set", "AERO.V=80",
                          "--set", "CELAS2.102.K=0.0"], tmp_path)
    assert "unstable at V = 80" in msg and "stiffen) a fictitious spring" in msg
    assert "structure itself flutters" not in msg


def test_unstable_core_advice_when_the_structure_itself_flutters(tmp_path: Path) -> None:
    """The missile fin at 260 m/s: with the actuator's hinge held fixed the other fins still flutter
    (their own bending-torsion flutter is near 200 m/s), so no fictitious spring can help and
    the message says so instead of advising one."""
    msg = _exit3_message([str(ROOT / "decks/missile_fin/fin_linear.dat"), "--set", "AERO.V=260"], tmp_path)
    assert "structure itself flutters" in msg and "actuator DOFs held fixed" in msg
    assert "no fictitious spring can make the core stable" in msg
    assert "add (or stiffen)" not in msg
