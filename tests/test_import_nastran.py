"""`dynresp import nastran` / `op4`: third-party Nastran jobs in, decks out, checked against Nastran's own
printed results (FLUTTER SUMMARY) and against closed-form coordinate transformations.

The cases live in ``<repo>/../shared/external`` (not part of the repository); tests that need
them skip, saying why, when the folder is absent.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.cli.imports import import_group

EXT = Path(__file__).resolve().parents[1].parent / "shared" / "external"
PLATE = EXT / "nastran-2mode-plate"
N95 = EXT / "nastran95-swept-wing"
BAH = EXT / "nastran-ha145b-op4"


def need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"third-party case folder {folder} is absent (it is not part of the repository)")


def run(*args: str):  # noqa: ANN201
    return CliRunner().invoke(import_group, [str(a) for a in args])


def first_crossing(g: np.ndarray, x: np.ndarray, f: np.ndarray) -> tuple[float, float] | None:
    """First g crossing from < 0 to >= 0 along the list (any root), linearly interpolated: (x, f)."""
    for i in range(len(x) - 1):
        for j in range(g.shape[1]):
            if g[i, j] < 0.0 <= g[i + 1, j]:
                t = -g[i, j] / (g[i + 1, j] - g[i, j])
                return x[i] + t * (x[i + 1] - x[i]), f[i, j] + t * (f[i + 1, j] - f[i, j])
    return None


# --- the two-mode plate (MSC / Simcenter SOL 145, OP2 modes, PKNL) ---------------------------------


@pytest.fixture(scope="module")
def plate(tmp_path_factory):  # noqa: ANN001, ANN201
    need(PLATE)
    out = tmp_path_factory.mktemp("plate") / "plate.dat"
    r = run("nastran", PLATE / "0012_flutter.bdf", "--modes", PLATE / "0012_flutter.op2", "-o", out)
    assert r.exit_code == 0, r.output
    return out, r.output


def test_plate_report_and_files(plate) -> None:  # noqa: ANN001
    out, report = plate
    assert "CQUAD4 x84" in report and "PAERO1 x1" in report  # skipped by name / converted
    assert "FLFACT x3" in report
    for suffix in ("_structure.inc", "_aero.inc"):
        assert (out.parent / (out.stem + suffix)).is_file()


def test_plate_job_reading() -> None:
    """Executive and case control skipped, lower-case quoted INCLUDEs, large-field FLFACT lists, ENDDATA."""
    need(PLATE)
    from dynresp_py.importers.nastran import read_job

    m = read_job(PLATE / "0012_flutter.bdf")
    case = m.flutter[0]
    assert case.method == "PKNL" and len(case.density) == len(case.mach) == len(case.velocity) == 93
    # the first and last large-field entries, as written in flutter_cards.inc (RHOREF = 1)
    assert case.density[0] == pytest.approx(0.017903745338336, rel=1e-15)
    assert case.density[-1] == pytest.approx(1.55252155644337, rel=1e-15)
    assert case.velocity[0] == pytest.approx(-152.38276767888, rel=1e-15)
    assert len(m.grids) == 117 and m.panels[0].nspan == 20 and m.panels[0].nchord == 5


def test_plate_deck_rows_are_the_op2_rows(plate) -> None:  # noqa: ANN001
    """PHI rows written equal the OP2 eigenvectors (CD = 0 here), MODE the eigenvalue table."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.importers.op2 import read_op2_modes
    from dynresp_py.model import build

    out, _ = plate
    md = read_op2_modes(PLATE / "0012_flutter.op2")
    st = build(load_deck(out)).structure
    for key in ((116, 3), (58, 3), (1, 5)):
        np.testing.assert_array_equal(st.phi[key], md.phi[key])
    # GK = GENM (2 pi f)^2 from MODE: the table's stiffness to its single precision
    np.testing.assert_allclose(np.diag(st.GK0), md.genk, rtol=1e-6)
    np.testing.assert_allclose(np.diag(st.GM0), md.genm, rtol=0)


def test_plate_pknl_crossing_vs_both_nastrans(plate) -> None:  # noqa: ANN001
    """The PKNL list run point by point (matched density, Mach, velocity), p-k at each point: the
    first zero-damping crossing in density lies within 2 % in density and 3 % in frequency of
    one of the two Nastrans (MSC 2005, Simcenter 2412), or between them."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.importers.f06_flutter import read_flutter_summary
    from dynresp_py.importers.nastran import read_job
    from dynresp_py.model import build
    from dynresp_py.solvers.flutter import flutter_analysis

    out, _ = plate
    mdl = build(load_deck(out))
    case = read_job(PLATE / "0012_flutter.bdf").flutter[0]
    g, f = [], []
    for rho, v in zip(case.density, case.velocity, strict=True):
        r = flutter_analysis(mdl.structure, mdl.aero, mdl.refc, rho, [abs(v)])
        g.append(r.damping[0])
        f.append(r.frequency[0])
    rho = np.array(case.density)
    ours = first_crossing(np.array(g), rho, np.array(f))
    assert ours is not None
    refs = []
    for name in ("0012_flutter.f06", "0012_flutter2.f06"):
        tabs = read_flutter_summary(PLATE / name)
        gg = np.column_stack([t.damping for t in tabs])
        ff = np.column_stack([t.frequency for t in tabs])
        np.testing.assert_allclose(tabs[0].density, rho, rtol=1e-5)  # the f06 prints the same list
        refs.append(first_crossing(gg, tabs[0].density, ff))
    (r1, f1), (r2, f2) = refs
    assert abs(r1 - r2) / r2 > 0.02  # the two Nastrans differ (about 3 % in density, 7 % in frequency)
    lo_r, hi_r = min(r1, r2), max(r1, r2)
    lo_f, hi_f = min(f1, f2), max(f1, f2)
    near = [abs(ours[0] - r) / r <= 0.02 and abs(ours[1] - fr) / fr <= 0.03 for r, fr in refs]
    between = lo_r <= ours[0] <= hi_r and lo_f <= ours[1] <= hi_f
    assert any(near) or between, (ours, refs)


# --- NASTRAN-95 D10-02-3A (rotated CORD2R via GRDSET, SPLINE2, modes printed as PHIA) -------------


@pytest.fixture(scope="module")
def n95(tmp_path_factory):  # noqa: ANN001, ANN201
    need(N95)
    out = tmp_path_factory.mktemp("n95") / "wing.dat"
    r = run("nastran", N95 / "d10023a.inp", "--modes", N95 / "d10023a.out", "-o", out)
    assert r.exit_code == 0, r.output
    return out, r.output


def test_n95_grids_and_modes_to_basic() -> None:
    """GRDSET CP = CD = 1 (CORD2R, x axis (.96593, -.25882, 0), z up): positions and the printed
    rotations R1, R2 (in system 1) rotated to basic, against the closed form of a 15-degree sweep."""
    need(N95)
    from dynresp_py.importers.api import finish_modes
    from dynresp_py.importers.f06 import read_f06_modes
    from dynresp_py.importers.nastran import read_job

    m = read_job(N95 / "d10023a.inp")
    cd = read_f06_modes(N95 / "d10023a.out")
    md = finish_modes(m, cd)
    assert md.n == 3  # PARAM LMODES 3
    x = np.array([0.96593, -0.25882, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross([0.0, 0.0, 1.0], x)  # the system's y axis in basic
    np.testing.assert_allclose(m.grids[11].xyz, 5.72 * y, rtol=0, atol=1e-12)
    # CAERO1 CP = 1: its points are given in system 1, the chords stay streamwise
    (pan,) = m.panels
    np.testing.assert_allclose(pan.p1, -1.0 * x - 0.26795 * y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pan.p4, -1.0 * x + 5.45205 * y, rtol=0, atol=1e-12)
    assert pan.x12 == pan.x43 == 2.0706
    for g in (2, 6, 11):
        r1, r2 = cd.phi[(g, 4)][:3], cd.phi[(g, 5)][:3]
        np.testing.assert_allclose(md.phi[(g, 4)], r1 * x[0] + r2 * y[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(md.phi[(g, 5)], r1 * x[1] + r2 * y[1], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(md.phi[(g, 3)], cd.phi[(g, 3)][:3])
    # the printed tables themselves: mode 1 at grid 11 T3 = 1.0, eigenvalue table frequency and mass
    assert cd.phi[(11, 3)][0] == 1.0 and cd.phi[(10, 4)][5] == pytest.approx(-1.38289e-08)
    assert cd.freq[0] == pytest.approx(39.96152) and cd.genm[0] == pytest.approx(2.677916e-05)


def test_n95_pk_flutter_vs_printed_summary(n95) -> None:  # noqa: ANN001
    """p-k on the imported deck vs NASTRAN-95's FLUTTER SUMMARY crossing: speed 2 %, frequency 3 %."""
    from dynresp_py.importers.f06_flutter import read_flutter_summary
    from dynresp_py.solvers.flutter import flutter

    out, _ = n95
    res = flutter(str(out))
    tabs = read_flutter_summary(N95 / "d10023a.out")
    assert [t.method for t in tabs] == ["PK"] * 3
    ref = [c for t in tabs for c in t.crossings()]
    assert len(ref) == 1
    v_ref, f_ref, _ = ref[0]
    assert len(res.crossings) >= 1
    v, f = res.crossings[0][0], res.crossings[0][1]
    assert abs(v - v_ref) / v_ref < 0.02, (v, v_ref)
    assert abs(f - f_ref) / f_ref < 0.03, (f, f_ref)


# --- BAH wing from OUTPUT4 --------------------------------------------------------------------------


def test_bah_op4_flutter_and_divergence(tmp_path: Path) -> None:
    """MHH, KHH and the QHHL list at Nastran's seven k: flutter at 12672 in/s (published) within 1 %."""
    need(BAH)
    from dynresp_py.solvers.flutter import flutter

    out = tmp_path / "bah.dat"
    vel = ",".join(str(v) for v in np.arange(10000.0, 22001.0, 250.0))
    r = run("op4", BAH / "ha145b.op4", "--k", "1e-6,0.001,0.05,0.1,0.2,0.5,1.0", "--refc", "131.232",
            "--rho", "1.1468e-7", "--velocities", vel, "-o", out)
    assert r.exit_code == 0, r.output
    res = flutter(str(out))
    assert res.crossings[0][0] == pytest.approx(12672.0, rel=0.01)
    assert len(res.divergences) >= 1
    assert res.divergences[0][0] == pytest.approx(19812.0, rel=0.01)


def test_op4_reads_mhh_khh_qhh() -> None:
    need(BAH)
    from dynresp_py.importers.op4 import qhh_list, read_op4

    mats = read_op4(BAH / "ha145b.op4")
    assert mats["MHH"].shape == (10, 10) and mats["KHH"].shape == (10, 10)
    q = qhh_list(mats, 10, "x")
    assert len(q) == 7 and q[0].dtype == complex
    # the file's first KHH entry as printed in its text: 1.336571171E+03
    assert mats["KHH"][0, 0] == pytest.approx(1.336571171e3, rel=1e-12)


# --- coordinate systems on a small job of our own ---------------------------------------------------

JOB = """SOL 145
CEND
BEGIN BULK
CORD2C  5       0       1.0     2.0     0.0     1.0     2.0     1.0
        2.0     2.0     0.0
CORD1R  7       1       2       3
GRID    1               0.0     0.0     0.0
GRID    2               0.0     0.0     1.0
GRID    3               0.0     1.0     0.0
GRID    10      5       2.0     90.0    3.0     5
CQUAD4  1       1       1       2       3       10
ENDDATA
"""


def test_cord2c_cord1r_to_basic(tmp_path: Path) -> None:
    """A cylindrical system (origin (1, 2, 0), axes = basic) and a CORD1R from grids: closed form."""
    from dynresp_py.importers.model import Modes
    from dynresp_py.importers.nastran import modes_to_basic, read_job

    p = tmp_path / "job.bdf"
    p.write_text(JOB)
    m = read_job(p)
    # r = 2, theta = 90 deg, z = 3 -> (1, 2 + 2, 3)
    np.testing.assert_allclose(m.grids[10].xyz, [1.0, 4.0, 3.0], atol=1e-14)
    assert m.skipped["CQUAD4"] == 1
    # CORD1R 7: origin grid 1, z toward grid 2 (basic z), xz plane through grid 3 (basic y):
    # x = y_basic, y = z x x = -x_basic
    np.testing.assert_allclose(m.systems[7].T, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-14)
    # CD = 5 at theta = 90 deg: radial = +y basic, tangential = -x basic
    md = Modes(np.ones(1), np.ones(1), np.ones(1), {(10, 1): np.array([1.0]), (10, 2): np.array([2.0])}, "t")
    b = modes_to_basic(m, md)
    np.testing.assert_allclose([b.phi[(10, c)][0] for c in (1, 2, 3)], [-2.0, 1.0, 0.0], atol=1e-14)


def test_undefined_coordinate_system_is_exit_2(tmp_path: Path) -> None:
    p = tmp_path / "job.bdf"
    p.write_text("BEGIN BULK\nGRID,1,9,0.,0.,0.\nENDDATA\n")
    op2 = tmp_path / "x.op2"
    op2.write_bytes(b"")
    r = run("nastran", p, "--modes", op2, "-o", tmp_path / "o.dat")
    assert r.exit_code == 2
    assert "job.bdf:2: GRID field 3: coordinate system 9 is not defined" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "o.dat").exists()


def test_spline2_on_a_cylindrical_system_is_exit_2(tmp_path: Path) -> None:
    """The beam axis is the y axis of a rectangular system: a SPLINE2 on a CORD2C names its card."""
    need(N95)
    job = (N95 / "d10023a.inp").read_text()
    job = job.replace("CORD2R  1 ", "CORD2C  1 ")
    (tmp_path / "job.inp").write_text(job)
    r = run("nastran", tmp_path / "job.inp", "--modes", N95 / "d10023a.out", "-o", tmp_path / "o.dat")
    assert r.exit_code == 2, r.output
    assert "job.inp:" in r.output and "SPLINE2" in r.output and "not rectangular" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "o.dat").exists()


def test_malformed_needed_card_names_file_line(tmp_path: Path) -> None:
    p = tmp_path / "job.bdf"
    p.write_text("BEGIN BULK\nGRID,1,,0.,0.,0.\nCAERO1,1,1,,4,x\n,0.,0.,0.,1.,0.,1.,0.,1.\nENDDATA\n")
    r = run("nastran", p, "--modes", p, "-o", tmp_path / "o.dat")
    assert r.exit_code == 2 and "job.bdf:3: CAERO1 field 6: expected an integer, got 'x'" in r.output


# --- bad input ---------------------------------------------------------------------------------------


def test_truncated_op2_is_exit_2(tmp_path: Path) -> None:
    need(PLATE)
    bad = tmp_path / "cut.op2"
    bad.write_bytes((PLATE / "0012_flutter.op2").read_bytes()[:20000])
    r = run("nastran", PLATE / "0012_flutter.bdf", "--modes", bad, "-o", tmp_path / "o.dat")
    assert r.exit_code == 2, r.output
    assert "cut.op2" in r.output and "OP2" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "o.dat").exists()


def test_f06_without_eigenvectors_is_exit_2(tmp_path: Path) -> None:
    need(PLATE)
    r = run("nastran", PLATE / "0012_flutter.bdf", "--modes", PLATE / "0012_flutter.f06", "-o", tmp_path / "o.dat")
    assert r.exit_code == 2
    assert "0012_flutter.f06: the printed output has no eigenvectors" in r.output
    assert not (tmp_path / "o.dat").exists()


def test_spline_set_naming_grids_the_modes_lack_is_exit_2(tmp_path: Path) -> None:
    need(PLATE)
    for f in PLATE.iterdir():
        shutil.copy(f, tmp_path / f.name)
    aero = tmp_path / "aero_cards.inc"
    aero.write_text(aero.read_text().replace("SET1,10000,1,THRU,116", "SET1,10000,1,THRU,116,500")
                    + "GRID,500,,0.5,5.,0.\n")
    r = run("nastran", tmp_path / "0012_flutter.bdf", "--modes", PLATE / "0012_flutter.op2",
            "-o", tmp_path / "o.dat")
    assert r.exit_code == 2, r.output
    assert "aero_cards.inc:" in r.output and "SET1" in r.output and "grid 500" in r.output
    assert "the modes lack it" in r.output
    assert not (tmp_path / "o.dat").exists()


def test_flutter_summary_reader() -> None:
    """Both f06 tables of the plate (PKNL columns, pages joined) and the NASTRAN-95 PK table."""
    need(PLATE)
    need(N95)
    from dynresp_py.importers.f06_flutter import read_flutter_summary

    for name in ("0012_flutter.f06", "0012_flutter2.f06"):
        tabs = read_flutter_summary(PLATE / name)
        assert [(t.point, t.method, len(t.velocity)) for t in tabs] == [(1, "PKNL", 93), (2, "PKNL", 93)]
    t = read_flutter_summary(N95 / "d10023a.out")[1]
    assert t.mach == 0.45 and t.density_ratio == 0.967
    assert t.velocity[3] == 5980.0 and t.damping[3] == pytest.approx(-1.4726860e-02)
    assert math.isclose(t.frequency[4], 1.3591321e02)


# --- DMIG -------------------------------------------------------------------------------------------

DMIG_JOB = """BEGIN BULK
DMIG,MHH,0,6,1
DMIG,MHH,1,0,,1,0,2.0
DMIG,MHH,2,0,,1,0,0.5,,2,0,3.0
DMIG,KHH,0,6,1
DMIG,KHH,1,0,,1,0,400.0
DMIG,KHH,2,0,,2,0,900.0
ENDDATA
"""


def test_dmig_generalized_matrices_by_name(tmp_path: Path) -> None:
    """Symmetric DMIG (one triangle given) as the generalized mass and stiffness: the deck's GM / GK
    are the full symmetric matrices."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.model.structure import build_structure

    job = tmp_path / "g.bdf"
    job.write_text(DMIG_JOB)
    out = tmp_path / "g.dat"
    r = run("nastran", job, "--m2gg", "MHH", "--k2gg", "KHH", "-o", out)
    assert r.exit_code == 0, r.output
    st = build_structure(load_deck(out))
    np.testing.assert_allclose(st.GM, [[2.0, 0.5], [0.5, 3.0]], rtol=1e-15)
    np.testing.assert_allclose(st.GK, [[400.0, 0.0], [0.0, 900.0]], rtol=1e-14)
    r = run("nastran", job, "--m2gg", "MXX", "--k2gg", "KHH", "-o", out)
    assert r.exit_code == 2 and "no DMIG named MXX (have: KHH, MHH)" in r.output


def test_plate_eigenvalue_table_f06_vs_op2() -> None:
    """The two readers on the same job: the f06's REAL EIGENVALUES table (7 printed digits) and the
    OP2's LAMA agree to print precision (the f06 prints no eigenvectors for this job)."""
    need(PLATE)
    from dynresp_py.importers.f06 import read_f06_eigenvalues
    from dynresp_py.importers.op2 import read_op2_modes

    md = read_op2_modes(PLATE / "0012_flutter.op2")
    lines = (PLATE / "0012_flutter.f06").read_text(encoding="latin-1").splitlines()
    eig = read_f06_eigenvalues("f06", lines)
    assert sorted(eig) == [1, 2]
    for i in (1, 2):
        f, gm, gk, _ = eig[i]
        assert f == pytest.approx(md.freq[i - 1], rel=5e-7)
        assert gm == pytest.approx(md.genm[i - 1], rel=5e-7)
        assert gk == pytest.approx(md.genk[i - 1], rel=5e-7)


def test_plate_deck_runs_flutter(plate) -> None:  # noqa: ANN001
    """`dynresp flutter OUT.dat` takes the written deck as it is (FLUTTER PKNL: the 93 matched points)."""
    from dynresp_py.solvers.flutter import flutter

    out, _ = plate
    res = flutter(str(out))
    assert res.method == "PKNL" and res.velocity.size == 93 and res.damping.shape == (93, 2)
    assert np.all(np.isfinite(res.damping))


def test_op2_without_pyyeti_says_how_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
        if name.startswith("pyyeti"):
            raise ImportError("no pyyeti")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    p = tmp_path / "job.bdf"
    p.write_text("BEGIN BULK\nGRID,1,,0.,0.,0.\nENDDATA\n")
    op2 = tmp_path / "m.op2"
    op2.write_bytes(b"\x04\x00\x00\x00")
    r = run("nastran", p, "--modes", op2, "-o", tmp_path / "o.dat")
    assert r.exit_code == 2 and "pip install 'dynresp-py[nastran]'" in r.output


AERO_JOB = """ID small
SOL 145
CEND
begin bulk
AERO    0       100.    2.0     1.2
FLUTTER 1       PK      11      12      13
FLFACT  11      .5
FLFACT  12      0.3
FLFACT  13      50.     THRU    150.    5
MKAERO2 0.3     0.0     0.3     0.2     0.3     0.5
TABDMP1 7       G
        0.0     0.02    100.0   0.04    ENDT
CAERO1  100     1               4       2
        0.0     0.0     0.0     2.0     0.0     4.0     0.0     2.0
PAERO1  1
GRID    1               0.5     0.0     0.0
GRID    2               0.5     4.0     0.0
GRID    3               1.5     0.0     0.0
GRID    4               1.5     4.0     0.0
SET1    5       1       THRU    4
SPLINE1 9       100     100     107     5
ENDDATA
"""


def test_small_job_flutter_cards_and_damping(tmp_path: Path) -> None:
    """Densities as ratios to RHOREF, FLFACT THRU, MKAERO2 pairs, TABDMP1 g -> zeta = g / 2 at each
    natural frequency (linear in frequency), AERO written in this project's order."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.importers.model import Modes
    from dynresp_py.importers.nastran import read_job
    from dynresp_py.importers.writer import write_deck
    from dynresp_py.model import build

    job = tmp_path / "s.bdf"
    job.write_text(AERO_JOB)
    m = read_job(job)
    phi = {(g, c): np.zeros(2) for g in (1, 2, 3, 4) for c in range(1, 7)}
    for g, y in ((1, 0.0), (2, 4.0), (3, 0.0), (4, 4.0)):
        phi[(g, 3)] = np.array([y / 4.0, (y / 4.0) * (1.0 if g in (3, 4) else -1.0)])
    genk = np.array([1.0 * (40 * np.pi) ** 2, 2.0 * (120 * np.pi) ** 2])
    md = Modes(np.array([20.0, 60.0]), np.array([1.0, 2.0]), genk, phi, "hand", "basic")
    out = tmp_path / "s.dat"
    write_deck(m, md, str(out))
    deck = load_deck(out)
    aero = deck.one("AERO")
    assert (aero["V"], aero["RHO"], aero["REFC"], aero["MACH"]) == (50.0, 0.6, 2.0, 0.3)
    assert [c["FREQ"] for c in deck.all("MODE")] == [20.0, 60.0]
    np.testing.assert_allclose([c["ZETA"] for c in deck.all("MODE")], [0.024 / 2, 0.032 / 2], rtol=1e-14)
    mk = deck.all("MKAERO1")
    assert [mk[0][f"K{i}"] for i in (1, 2, 3)] == [0.0, 0.2, 0.5]
    mdl = build(deck)
    assert mdl.structure.n == 2 and mdl.aero is not None
