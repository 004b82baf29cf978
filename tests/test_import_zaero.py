"""`dynresp import zaero`: the ZAERO swept-wing jobs (Mach 1.3 and 3.0) translated, their modes read from
the f06 named by ASSIGN FEM, checked against what ZAERO itself printed having read the same f06."""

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


def need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"third-party case folder {folder} is absent (it is not part of the repository)")


def zaero_printed_modes(out: Path) -> np.ndarray:
    """ZAERO's own table (MODE, ORDER, EIGENVALUE, RAD/S, HZ, GEN. MASS, GEN. STIFFNESS), read here
    independently of the importer."""
    rows = []
    lines = out.read_text(encoding="latin-1").splitlines()
    start = next(i for i, ln in enumerate(lines) if "EXTRACTION      EIGENVALUE" in ln)
    for ln in lines[start + 2:]:
        parts = ln.split()
        if len(parts) != 7 or not re.fullmatch(r"\d+", parts[0]):
            break
        rows.append([float(p) for p in parts])
    return np.array(rows)


def test_m13_translation_and_modes(tmp_path: Path) -> None:
    need(M13)
    out = tmp_path / "z.dat"
    r = CliRunner().invoke(import_group, ["zaero", str(M13 / "ha145fb.inp"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "ASSIGN FEM=ha145fb.f06" in r.output
    assert "PAFOIL7 100" in r.output and "supersonic ZONA7" in r.output  # listed, not dropped
    assert "PLTMODE x2" in r.output                                      # skipped by name
    from dynresp_py.importers.zaero import import_zaero

    res = import_zaero(str(M13 / "ha145fb.inp"), str(tmp_path / "z2.dat"))
    m = res.model
    (p,) = m.panels
    # CAERO7 NSPAN 11 / NCHORD 9 division points -> 10 x 8 boxes = PANLST2 101 THRU 180
    assert (p.nspan, p.nchord) == (10, 8)
    (sp,) = m.splines
    assert (sp.caero, sp.box1, sp.box2, sp.setg) == (101, 101, 180, 100)
    np.testing.assert_allclose(p.p4, [1.48044, 5.52510, 0.0])
    assert p.x12 == p.x43 == 2.07055 and m.symxz == 1 and m.refc == 2.07055
    # FIXMDEN 100: density and the 16 airspeeds; MKAEROZ 80: Mach 1.3 and its 8 k
    case = m.flutter[0]
    assert case.density == [0.236e-7] and len(case.velocity) == 16 and case.mach == [1.3]
    # thickness kept for a later piston-theory step
    assert m.thickness["PAFOIL7 100"]["ITHR"] == (102, [0.0, 1.0, 1.0, 0.0])
    # TABDMP1 10 (g = 0.01) -> zeta = g / 2 on every mode
    txt = (tmp_path / "z2_structure.inc").read_text()
    assert txt.count(",0.005\n") == 4
    # the modes: ZAERO's printed frequencies, generalized masses and stiffnesses (5 digits)
    zt = zaero_printed_modes(M13 / "ha145fb.out")
    md = res.modes
    assert md is not None and md.n == zt.shape[0] == 4
    np.testing.assert_allclose(md.freq, zt[:, 4], rtol=5e-5)
    np.testing.assert_allclose(md.genm, zt[:, 5], rtol=5e-5)
    np.testing.assert_allclose(md.genk, zt[:, 6], rtol=5e-5)


def test_m30_subcase_2_lists_thickness_method(tmp_path: Path) -> None:
    need(M30)
    r = CliRunner().invoke(import_group, ["zaero", str(M30 / "ha145g.inp"), "--subcase", "2",
                                          "-o", str(tmp_path / "z.dat")])
    assert r.exit_code == 0, r.output
    assert "ZONA7U thickness" in r.output


def test_zaero_without_modes_is_exit_2(tmp_path: Path) -> None:
    need(M13)
    job = tmp_path / "job.inp"
    text = (M13 / "ha145fb.inp").read_text(encoding="latin-1")
    job.write_text(re.sub(r"(?m)^ASSIGN FEM.*$", "", text))
    r = CliRunner().invoke(import_group, ["zaero", str(job), "-o", str(tmp_path / "z.dat")])
    assert r.exit_code == 2 and "no --modes and no ASSIGN FEM" in r.output


def test_assign_matrix_is_listed_not_dropped(tmp_path: Path) -> None:
    """An ASSIGN MATRIX statement (ZAERO's external matrix files) is named in the report as not read."""
    need(M13)
    text = (M13 / "ha145fb.inp").read_text(encoding="latin-1")
    job = tmp_path / "ha145fb.inp"
    job.write_text(re.sub(r"(?m)^(ASSIGN FEM.*)$", r"\1\nASSIGN MATRIX=kgh.dat, MANAME=KGH, MFORM=DIAG", text,
                          count=1))
    (tmp_path / "ha145fb.f06").symlink_to(M13 / "ha145fb.f06")
    r = CliRunner().invoke(import_group, ["zaero", str(job), "-o", str(tmp_path / "z.dat")])
    assert r.exit_code == 0, r.output
    line = next(ln for ln in r.output.splitlines() if "ASSIGN MATRIX=kgh.dat" in ln)
    assert line.startswith("no equivalent here:") and "not read" in line
