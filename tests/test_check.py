"""Tests of ``dynresp check SUITE`` (dynresp_py.study.check) on a small real deck.

The deck is a one-mode pitch oscillator closed through the nonlinear block (fictitious
spring cancelled by a GAIN, a softening NLGAIN), run by the real IOM. The comparisons
are checked against differences computed here directly from the two HDF5 files.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.cli.study import check_cmd
from dynresp_py.study.check import check_suite, reference_path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DECK = """\
$ one-mode pitch oscillator, softening spring in the loop
MODE,1,5.0,1.0,{zeta}
PHI,1,5,1.0
CELAS2,1,1973.9,1,5
AERO,,10.0,1.0,1.0
QHH,0.0,1,1,0.0,0.0
QHH,5.0,1,1,0.0,0.0
TIMEF,1,0.0,1.5,0.002
DFORCE,1,1,5,{scale},OMCOS,0.0,0.1
SENSOR,TH,1,5
GAIN,KF,TH,1973.9
NLGAIN,HM,TH,7
TABLED1,7
,-1.0,300.0,-0.01,1000.0,0.01,1000.0,1.0,300.0,ENDT
SUM,TOT,KF,1.0,HM,-1.0
ACTUATOR,1,1,5,TOT
"""


def make_suite(tmp_path, zeta="0.1", scale="50.0", config=None, extra=None):
    suite = tmp_path / "suite"
    suite.mkdir(exist_ok=True)
    (suite / "osc.dat").write_text(DECK.format(zeta=zeta, scale=scale))
    for name, text in (extra or {}).items():
        (suite / name).write_text(text)
    if config is not None:
        (suite / "check.yaml").write_text(textwrap.dedent(config))
    return suite


def max_err(a: str, b: str, ds: str) -> tuple[float, float]:
    with h5py.File(a) as x, h5py.File(b) as y:
        u, v = x[ds][()], y[ds][()]
    return float(np.max(np.abs(u - v))), float(np.max(np.abs(v)))


def test_update_then_check_passes_and_writes_junit(tmp_path):
    suite = make_suite(tmp_path, config="""\
        defaults: {rtol: 1.0e-9, atol: 1.0e-12}
        signals: [TH, HM]
        """)
    r = CliRunner().invoke(check_cmd, [str(suite), "--update"])
    assert r.exit_code == 0, r.output
    ref = reference_path(str(suite / "osc.dat"))
    assert ref.endswith("osc.ref.h5") and os.path.exists(ref)
    junit = tmp_path / "report.xml"
    r = CliRunner().invoke(check_cmd, [str(suite), "--junit", str(junit)])
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    assert lines[0].split()[:2] == ["deck", "signal"]
    assert any(ln.startswith("osc.dat") and " TH " in ln and ln.rstrip().endswith("pass") for ln in lines)
    assert lines[-1].startswith("OK")
    root = ET.parse(junit).getroot()
    assert root.tag == "testsuite" and root.get("failures") == "0" and root.get("tests") == "1"
    assert root.find("testcase").get("name") == "osc.dat"


def test_a_changed_deck_fails_with_the_measured_error(tmp_path):
    suite = make_suite(tmp_path, config="""\
        defaults: {rtol: 1.0e-6}
        signals:
          TH: {}
          HM: {rtol: 0.05}
        """)
    rep = check_suite(str(suite), update=True)
    assert rep.ok
    ref = reference_path(str(suite / "osc.dat"))
    keep = tmp_path / "old.h5"
    os.replace(ref, keep)
    # a 1 % change of the damping: TH differs by far more than 1e-6 of its peak, HM less than 5 %
    make_suite(tmp_path, zeta="0.101")
    check_suite(str(suite), update=True)
    new = tmp_path / "new.h5"
    os.replace(ref, new)
    os.replace(keep, ref)
    rep = check_suite(str(suite))
    assert not rep.ok
    (deck,) = rep.decks
    assert deck.result == "fail"
    got = {s.name: s for s in deck.signals}
    for name in ("TH", "HM"):
        err, peak = max_err(str(new), ref, f"signals/{name}")
        assert got[name].max_error == pytest.approx(err, rel=1e-12)
        rtol = 0.05 if name == "HM" else 1e-6
        assert got[name].allowed == pytest.approx(rtol * peak + 1e-12, rel=1e-12)
    assert not got["TH"].ok and got["HM"].ok
    junit = tmp_path / "r.xml"
    r = CliRunner().invoke(check_cmd, [str(suite), "--junit", str(junit)])
    assert r.exit_code == 1
    assert "FAIL" in r.output and r.output.splitlines()[-1].startswith("FAILED")
    fail = ET.parse(junit).getroot().find("testcase/failure")
    assert fail is not None and "TH: max error" in fail.text and "HM" not in fail.text


def test_skip_error_and_bad_config(tmp_path):
    bad = "MODE,1,5.0,1.0,0.1\nSENSOR,TH,1,5\n"  # no TIMEF: the run fails
    suite = make_suite(tmp_path, extra={"broken.dat": bad, "noref.dat": DECK.format(zeta="0.1", scale="1")},
                       config="decks: [osc.dat, broken.dat, noref.dat]\n")
    check_suite(str(suite), update=True)  # writes osc.ref.h5 and noref.ref.h5; broken fails
    os.unlink(reference_path(str(suite / "noref.dat")))
    (suite / "broken.ref.h5").write_bytes(b"")  # a reference exists, the run fails
    rep = check_suite(str(suite))
    res = {d.deck: d.result for d in rep.decks}
    assert res == {"osc.dat": "pass", "broken.dat": "error", "noref.dat": "skip"}
    assert not rep.ok
    (suite / "check.yaml").write_text("defaults: {rtol: -1}\n")
    r = CliRunner().invoke(check_cmd, [str(suite)])
    assert r.exit_code == 2 and "check.yaml: defaults.rtol: expected a number >= 0" in r.output


def test_command_without_terminal(tmp_path):
    suite = make_suite(tmp_path)
    cmd = [sys.executable, "-c", "from dynresp_py.cli import main; main()", "check", str(suite)]
    env = dict(os.environ, PYTHONPATH=ROOT)
    p = subprocess.run([*cmd, "--update"], capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([*cmd, "-q"], capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1].startswith("OK: 1 pass")
    os.unlink(suite / "osc.ref.h5")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL, timeout=120)
    assert p.returncode == 1 and "nothing was checked" in p.stdout
