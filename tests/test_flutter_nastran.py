"""Nastran's flutter semantics (PKNL, K/KE over reduced frequencies, real-root damping, AERO order) and
`dynresp flutter --compare`, checked against the FLUTTER SUMMARY tables Nastran printed for
third-party jobs (``<repo>/../shared/external``; tests that need it skip, saying why) and, for the
p-k roots, against an eigen-solution written here that shares no code with the solver.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.cli.flutter import flutter_cmd
from dynresp_py.cli.imports import import_group

EXT = Path(__file__).resolve().parents[1].parent / "shared" / "external"
PLATE = EXT / "nastran-2mode-plate"
N95 = EXT / "nastran95-swept-wing"


def need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"third-party case folder {folder} is absent (it is not part of the repository)")


def imported(tmp: Path, job: Path, modes: Path, name: str) -> Path:
    out = tmp / name
    r = CliRunner().invoke(import_group, ["nastran", str(job), "--modes", str(modes), "-o", str(out)])
    assert r.exit_code == 0, r.output
    return out


@pytest.fixture(scope="module")
def plate(tmp_path_factory):  # noqa: ANN001, ANN201
    """The plate imported with its OP2 modes, and its PKNL flutter run from the deck."""
    need(PLATE)
    from dynresp_py.solvers.flutter import flutter

    out = imported(tmp_path_factory.mktemp("plate"), PLATE / "0012_flutter.bdf", PLATE / "0012_flutter.op2",
                   "plate.dat")
    return out, flutter(str(out))


def pk_roots_here(M: np.ndarray, K: np.ndarray, Q: np.ndarray, rho: float, V: float, L: float, k: float
                  ) -> np.ndarray:
    """The p-k eigenvalues at a given k, from first principles (state-space companion matrix):
    p^2 M + p (-q Im Q / omega) + (K - q Re Q) = 0, omega = k V / L."""
    q = 0.5 * rho * V * V
    w = k * V / L
    B = -q * Q.imag / w
    Ke = K - q * Q.real
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Ke, -Mi @ B]])
    return np.linalg.eigvals(A)


def test_plate_pknl_first_crossing_vs_both_nastrans(plate) -> None:  # noqa: ANN001
    """PKNL from the deck: the first crossing along the list within 2 % in density and 3 % in
    frequency of one of MSC 2005 / Simcenter 2412 (they differ by ~3 % and ~7 %), or between them."""
    from dynresp_py.importers.f06_flutter import read_flutter_summary
    from dynresp_py.io.flutter_compare import first_crossing

    _, res = plate
    assert res.method == "PKNL" and res.velocity.size == 93
    assert len(res.crossings) >= 1
    ours = (float(res.crossing_density[0]), float(res.crossings[0, 1]))
    refs = []
    for name in ("0012_flutter.f06", "0012_flutter2.f06"):
        tabs = read_flutter_summary(PLATE / name)
        np.testing.assert_allclose(tabs[0].density, res.point_density, rtol=1e-5)   # the same matched list
        _, f, d = first_crossing(tabs)
        refs.append((d, f))
    near = [abs(ours[0] / d - 1) <= 0.02 and abs(ours[1] / f - 1) <= 0.03 for d, f in refs]
    (d1, f1), (d2, f2) = refs
    between = min(d1, d2) <= ours[0] <= max(d1, d2) and min(f1, f2) <= ours[1] <= max(f1, f2)
    assert any(near) or between, (ours, refs)


def test_plate_roots_beyond_flutter_are_p_k_roots(plate) -> None:  # noqa: ANN001
    """Densities 0.50-0.57 (past flutter): every root converged, both roots present (one unstable,
    one stable), and each is a root of the p-k equation at its own k, solved here independently:
    the eigenvalue there matches to EPS and its reduced frequency is the k (a self-consistent root)."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.model import build

    out, res = plate
    mdl = build(load_deck(out))
    M, K = mdl.structure.GM, mdl.structure.GK
    L = 0.5 * mdl.refc
    sel = np.flatnonzero((res.point_density >= 0.50) & (res.point_density <= 0.57))
    assert sel.size >= 2
    eps = 1e-6
    for i in sel:
        assert np.all(res.converged[i]), i
        g = res.damping[i]
        assert g.max() > 0 > g.min(), (i, g)          # the flutter root and the stable root
        for r in range(2):
            p, k = res.eigenvalue[i, r], res.kfreq[i, r]
            Q = mdl.aero.q_matrix(np.array([k]))[0]
            lam = pk_roots_here(M, K, Q, res.point_density[i], res.velocity[i], L, k)
            pn = lam[np.argmin(np.abs(lam - p))]
            assert abs(pn - p) <= 10 * eps * abs(p), (i, r, p, pn)
            assert abs(pn.imag * L / res.velocity[i] - k) <= eps * k * 10, (i, r)


def test_plate_damping_overlay_closer_to_simcenter(plate) -> None:  # noqa: ANN001
    """Point-by-point closeness of the damping curves to each f06 (report): the doublet lattice here
    is closer to Simcenter 2412 than to MSC 2005 (both roots, mean |dg|)."""
    from dynresp_py.importers.f06_flutter import read_flutter_summary
    from dynresp_py.io.flutter_compare import curve_closeness

    _, res = plate
    msc = curve_closeness(res, read_flutter_summary(PLATE / "0012_flutter.f06"))
    sim = curve_closeness(res, read_flutter_summary(PLATE / "0012_flutter2.f06"))
    assert max(c["mean_dg"] for c in sim) < min(c["mean_dg"] for c in msc)
    assert min(c["points"] for c in sim) >= 70


def test_real_root_damping_is_nastrans_over_ln2() -> None:
    """Nastran prints a real root's damping as 2 Re(p) (REFC/2) / (V ln 2): the MSC f06 row
    (V 163.193, p = -58.175156, REFC 1) printed g = -0.51429737; this project's value divided by ln 2."""
    from dynresp_py.io.flutter_compare import nastran_damping
    from dynresp_py.solvers.flutter import FlutterResult

    V, p, L = 1.63193e2, -5.8175156e1, 0.5
    ours = 2 * p * L / V                     # this project's convention for a zero-frequency root
    res = FlutterResult("PK", np.array([V]), np.array([[ours]]), np.array([[0.0]]), np.array([[0.0]]),
                        np.array([[p + 0j]]), np.array([[True]]), np.zeros((0, 3)), np.zeros((0, 2)),
                        np.zeros((1, 1, 1), complex), 1.0, 1.0)
    assert nastran_damping(res)[0, 0] == pytest.approx(-5.1429737e-01, rel=1e-5)
    assert -5.1429737e-01 == pytest.approx(ours / math.log(2.0), rel=1e-5)


def test_aero_rho_above_2_warns_naming_nastran_order(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """A Nastran AERO card pasted in (REFC read as RHO): a warning naming both field orders."""
    from dynresp_py.deck.deck import load_deck

    d = tmp_path / "a.dat"
    log = logging.getLogger("dynresp.deck")
    log.addHandler(caplog.handler)      # the CLI may have stopped "dynresp" propagating to the root
    try:
        d.write_text("AERO,0,13000.0,2.0706,1.145e-7\nMODE,1,10.0,1.0\n")
        load_deck(str(d))
        msg = " ".join(r.getMessage() for r in caplog.records)
        assert "ACSID VELOCITY REFC RHOREF" in msg and "ACSID V RHO REFC MACH" in msg and "a.dat:1" in msg
        caplog.clear()
        d.write_text("AERO,0,60.0,1.225,1.0\nMODE,1,10.0,1.0\n")
        load_deck(str(d))
        assert not caplog.records
    finally:
        log.removeHandler(caplog.handler)


def test_pknl_lengths_must_match_exit_2(tmp_path: Path) -> None:
    """PKNL pairs the lists point by point: unequal lengths are a deck error naming DENS, exit 2."""
    d = tmp_path / "p.dat"
    d.write_text("MODE,1,2.0,1.0\nMODE,2,5.0,1.0\nAERO,0,10.0,1.0,1.0\nQHH,0.0,1,1,0.1\n"
                 "FLUTTER,1,PKNL,10,,,11\nFLFACT,10,5.0,6.0,7.0\nFLFACT,11,1.0,0.9\n")
    r = CliRunner().invoke(flutter_cmd, [str(d), "-o", str(tmp_path / "p.h5")])
    assert r.exit_code == 2, r.output
    assert "DENS" in r.output and "p.dat" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "p.h5").exists()


def test_pknl_is_pk_point_by_point(tmp_path: Path) -> None:
    """Regression (self-agreement): each PKNL point equals PK at that point's density and airspeed."""
    from dynresp_py.solvers.flutter import flutter

    d = tmp_path / "p.dat"
    base = ("MODE,1,2.0,1.0\nMODE,2,5.0,1.0\nAERO,0,10.0,1.0,1.0\n"
            "QHH,0.0,1,2,0.4\nQHH,0.0,2,2,-0.2\nQHH,1.0,1,2,0.4,0.3\nQHH,1.0,2,2,-0.2,-0.5\n"
            "QHH,1.0,1,1,0.0,-0.4\n")
    d.write_text(base + "FLUTTER,1,PKNL,10,,,11\nFLFACT,10,8.0,9.0,10.0\nFLFACT,11,1.2,0.8,0.5\n")
    res = flutter(str(d))
    for i, (v, ratio) in enumerate(((8.0, 1.2), (9.0, 0.8), (10.0, 0.5))):
        one = flutter(str(d), overrides={"FLUTTER.1.METHOD": "PK", "AERO.RHO": ratio})
        j = int(np.argmin(np.abs(one.velocity - v)))
        np.testing.assert_allclose(np.sort_complex(res.eigenvalue[i]), np.sort_complex(one.eigenvalue[j]),
                                   rtol=1e-5)


@pytest.fixture(scope="module")
def n95(tmp_path_factory):  # noqa: ANN001, ANN201
    need(N95)
    tmp = tmp_path_factory.mktemp("n95")
    return {j: imported(tmp, N95 / f"d1002{j}a.inp", N95 / f"d1002{j}a.out", f"w{j}.dat") for j in (1, 2, 3)}


def test_n95_pk_compare_cli(n95) -> None:  # noqa: ANN001
    """D10-02-3A (PK): `dynresp flutter --compare` against its FLUTTER SUMMARY; speed within 2 %,
    frequency within 3 % of NASTRAN-95's crossing (interpolated in its table); the figure is written."""
    from dynresp_py.importers.f06_flutter import read_flutter_summary
    from dynresp_py.io.flutter_compare import first_crossing
    from dynresp_py.io.flutter_io import read_flutter

    deck = n95[3]
    out = deck.with_suffix(".h5")
    r = CliRunner().invoke(flutter_cmd, [str(deck), "--brief", "--compare", str(N95 / "d10023a.out")])
    assert r.exit_code == 0, r.output
    assert "Compared with d10023a.out" in r.output and "difference" in r.output
    assert deck.with_name("w3_compare.png").stat().st_size > 10000
    res = read_flutter(out)
    v, f, _ = first_crossing(read_flutter_summary(N95 / "d10023a.out"))
    assert res.crossings[0, 0] == pytest.approx(v, rel=0.02)
    assert res.crossings[0, 1] == pytest.approx(f, rel=0.03)


@pytest.mark.parametrize("job,method", [(1, "KE"), (2, "K")])
def test_n95_k_and_ke_over_reduced_frequencies(n95, job: int, method: str) -> None:  # noqa: ANN001
    """D10-02-1A (KE) and 2A (K): the FLFACT lists reduced frequencies; imported and run as such.
    Each root's airspeed is omega (REFC/2) / k (checked), and the comparison prints (no bound: the
    printed K tables are not consistent with the job's own PK result, see docs/from-nastran.md)."""
    from dynresp_py.solvers.flutter import flutter

    deck = n95[job]
    assert f"FLUTTER,30,{method},30" in deck.read_text()
    res = flutter(str(deck))
    assert res.method == method
    np.testing.assert_allclose(res.kfreq[:, 0], [0.2, 0.16667, 0.14286, 0.125, 0.11111, 0.1])
    L = 0.5 * 2.0706
    np.testing.assert_allclose(res.root_velocity, 2 * np.pi * res.frequency * L / res.kfreq, rtol=1e-12)
    r = CliRunner().invoke(flutter_cmd, [str(deck), "--brief", "--compare", str(N95 / f"d1002{job}a.out")])
    assert r.exit_code == 0, r.output
    assert "Compared with" in r.output
