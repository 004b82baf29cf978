"""Piston theory against ZAERO's supersonic panel method (ZONA7 / ZONA7U) on ZAERO's 15-degree swept
wing, imported with ``dynresp import zaero``: Mach 3.0 (subcase 1 ZONA7 -> first order, subcase 2
ZONA7U -> third order with the PAFOIL7 2 %-thick hexagon) and Mach 1.3.

The reference numbers are ZAERO's own printed flutter points (column G = 0.00 %, the job's TABDMP1
g = 0.01 in the model), an independent solver on the same modes. Piston theory is not the same
theory as ZONA7: the bands below are the expected physical disagreement (piston theory is known
to put this wing's flutter above ZONA7: its mode-2 frequency falls more slowly with airspeed), not
a tolerance of one solver against another.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.cli.imports import import_group

EXT = Path(__file__).resolve().parents[1].parent / "shared" / "external"
M13 = EXT / "zaero-swept-wing-m13"
M30 = EXT / "zaero-swept-wing-m30"

ZONA7_M30 = (29549.10, 149.6437)     # in/s, Hz (ha145g.out, subcase 1, G = 0.00 %)
ZONA7U_M30 = (23152.03, 149.3263)    # subcase 2
ZONA7_M13 = (19244.16, 126.8899)     # ha145fb.out, subcase 1
ZONA7U_M13 = (17142.14, 119.2760)    # subcase 2
SPEEDS = np.arange(14000.0, 50001.0, 1000.0)   # in/s: the job's FIXMDEN list stops at 31000


def need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"third-party case folder {folder} is absent (it is not part of the repository)")


def imported(job: Path, subcase: int, tmp: Path, stem: str) -> tuple[Path, str]:
    """Import one subcase; returns the deck path and the import report."""
    out = tmp / f"{stem}.dat"
    r = CliRunner().invoke(import_group, ["zaero", str(job), "--subcase", str(subcase), "-o", str(out)])
    assert r.exit_code == 0, r.output
    return out, r.output


def variant(deck: Path, stem: str, nspan: int | None = None, nchord: int | None = None,
            machcorr: bool = False) -> Path:
    """A copy of an imported deck over SPEEDS, with a refined box layout / the Mach correction."""
    base = deck.with_suffix("")
    aero = Path(f"{base}_aero.inc").read_text()
    if nspan is not None:
        aero = re.sub(r"(?m)^CAERO1,(\d+),0,0,\d+,\d+", lambda m: f"CAERO1,{m[1]},0,0,{nspan},{nchord}", aero)
        aero = re.sub(r"(?m)^SPLINE1,(\d+),(\d+),(\d+),(\d+)",
                      lambda m: f"SPLINE1,{m[1]},{m[2]},{m[3]},{int(m[3]) + nspan * nchord - 1}", aero)
    new = deck.parent / f"{stem}.dat"
    Path(f"{deck.parent / stem}_aero.inc").write_text(aero)
    text = deck.read_text().replace(f"{base.name}_aero.inc", f"{stem}_aero.inc")
    text = re.sub(r"(?m)^FLFACT,(\d+),.*$", lambda m: f"FLFACT,{m[1]}," + ",".join(f"{v:.1f}" for v in SPEEDS),
                  text)
    if machcorr:
        text = re.sub(r"(?m)^PISTON,(\d),NO", r"PISTON,\1,YES", text)
    new.write_text(text)
    return new


def flutter_point(deck: Path) -> tuple[float, float]:
    from dynresp_py.solvers.flutter import flutter

    res = flutter(str(deck))
    assert len(res.crossings) >= 1, f"{deck.name}: no flutter between {SPEEDS[0]} and {SPEEDS[-1]} in/s"
    v, f, _ = res.crossings[0]
    return float(v), float(f)


def test_m30_import_maps_zona7_and_zona7u(tmp_path: Path) -> None:
    need(M30)
    d1, rep1 = imported(M30 / "ha145g.inp", 1, tmp_path, "s1")
    d2, rep2 = imported(M30 / "ha145g.inp", 2, tmp_path, "s2")
    assert "supersonic ZONA7, no thickness) mapped onto first-order piston theory" in rep1
    assert "ZONA7U thickness effects) mapped onto third-order piston theory" in rep2
    assert "PAFOIL7 100 -> PTHICK 101" in rep2
    t1, t2 = d1.read_text(), d2.read_text()
    assert "PISTON,1,NO,1.4,CAERO1" in t1 and "PTHICK" not in t1
    assert "PISTON,3,NO,1.4,CAERO1" in t2 and "PTHICK,101," in t2
    # the PAFOIL7 lists as read: stations 0 12.5 87.5 100 %, half-thickness 1 % (2 %-thick hexagon)
    assert "0.0,12.5,87.5,100.0" in t2 and t2.count("AEFACT,9") == 3 and "0.0,1.0,1.0,0.0" in t2
    assert "AERO,0,16000.0,4.47e-08,2.07055,3.0" in t2 and "INCLUDE 's2_aero.inc'" in t2


def test_m30_flutter_against_zona7_and_zona7u(tmp_path: Path) -> None:
    need(M30)
    d1, _ = imported(M30 / "ha145g.inp", 1, tmp_path, "s1")
    d2, _ = imported(M30 / "ha145g.inp", 2, tmp_path, "s2")
    v1, f1 = flutter_point(variant(d1, "w1"))
    v3, f3 = flutter_point(variant(d2, "w3"))
    assert 1.05 < v1 / ZONA7_M30[0] < 1.20, v1
    assert abs(f1 / ZONA7_M30[1] - 1) < 0.03, f1
    assert 1.00 < v3 / ZONA7U_M30[0] < 1.15, v3
    assert abs(f3 / ZONA7U_M30[1] - 1) < 0.03, f3
    assert 0.18 < 1 - v3 / v1 < 0.28, (v1, v3)     # the thickness-induced drop (ZAERO: 21.6 %)
    # the Mach-corrected variant (steady lift slope 4 / sqrt(M^2 - 1)) lowers first order a little
    vc, _ = flutter_point(variant(d1, "w1c", machcorr=True))
    assert 1.0 < vc / ZONA7_M30[0] < v1 / ZONA7_M30[0]


def test_m30_box_layout_converges(tmp_path: Path) -> None:
    """Halving the boxes both ways: the change falls (midpoint rule, about second order)."""
    need(M30)
    d1, _ = imported(M30 / "ha145g.inp", 1, tmp_path, "s1")
    v = [flutter_point(variant(d1, f"b{n}", nspan=10 * n, nchord=8 * n))[0] for n in (1, 2, 4)]
    d01, d12 = abs(v[1] - v[0]), abs(v[2] - v[1])
    assert d12 < 0.5 * d01, v
    assert d12 / v[2] < 0.005, v       # the imported 10 x 8 layout is within 1 % of the converged value
    assert abs(v[0] / v[2] - 1) < 0.01, v


def test_m13_piston_lies_far_above_zona7(tmp_path: Path) -> None:
    """Mach 1.3: outside piston theory's range (regression of the measured gap, see docs/piston.md)."""
    need(M13)
    d1, rep = imported(M13 / "ha145fb.inp", 1, tmp_path, "m1")
    assert "Mach 1.3: piston theory is poor below about 1.5" in rep
    v1, _ = flutter_point(variant(d1, "n1"))
    vc, _ = flutter_point(variant(d1, "n1c", machcorr=True))
    # measured: +80 % (first order), +45 % (Mach-corrected): unconservative by far
    assert v1 / ZONA7_M13[0] > 1.6 and vc / ZONA7_M13[0] > 1.3, (v1, vc)


def test_missing_airfoil_list_is_exit_2(tmp_path: Path) -> None:
    need(M30)
    job = tmp_path / "ha145g.inp"
    text = (M30 / "ha145g.inp").read_text(encoding="latin-1")
    job.write_text(re.sub(r"(?m)^AEFACT  102 .*$", "", text))
    (tmp_path / "ha145g.f06").symlink_to(M30 / "ha145g.f06")
    r = CliRunner().invoke(import_group, ["zaero", str(job), "--subcase", "2", "-o", str(tmp_path / "z.dat")])
    assert r.exit_code == 2, r.output
    assert "AEFACT 102 is not defined" in r.output and "PAFOIL7" in r.output and "ITHR" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "z.dat").exists()
