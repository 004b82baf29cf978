"""The describing-function map (`dynresp hb`): closure, checks against flutter and the time march."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.deck.deck import load_deck
from dynresp_py.model import build
from dynresp_py.solvers.flutter import flutter
from dynresp_py.solvers.hb import hb, hb_map, quasi_linear_loop

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECTION = os.path.join(ROOT, "decks", "section")
K_ALPHA = 4557.922672004


def _variant(tmp_path, name: str, src: str, replace: dict[str, str], extra: str = "") -> str:
    """A copy of a section deck in tmp_path with lines replaced (the Q table by absolute path)."""
    text = open(os.path.join(SECTION, src)).read()
    text = text.replace("QHHFILE, qhh_jones.h5", f"QHHFILE, {os.path.join(SECTION, 'qhh_jones.h5')}")
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text + extra)
    return str(path)


FLUTTER_CARDS = "FLUTTER, 1, PK, 10\nFLFACT, 10, 20.0, THRU, 100.0, 41\n"


def _linear_nl_deck(tmp_path) -> str:
    """section_linear.dat with its linear actuator spring written as an NLGAIN of constant gain."""
    return _variant(tmp_path, "linear_nlgain.dat", "section_linear.dat",
                    {f"GAIN, MEL, TH, {K_ALPHA}": f"NLGAIN, MEL, TH, 77\nTABLED1, 77\n, -1.0, {K_ALPHA}, 1.0, "
                                                   f"{K_ALPHA}, ENDT"},
                    FLUTTER_CARDS)


def test_linear_element_equals_flutter(tmp_path) -> None:
    """V(A) of a linear element is the flutter speed of `dynresp flutter` (flutter.dat) at every A."""
    deck = _linear_nl_deck(tmp_path)
    ref = flutter(os.path.join(SECTION, "flutter.dat"))
    # the same model: the quasi-linear stiffness equals flutter.dat's, mass and damping too
    model = build(load_deck(deck))
    loop = quasi_linear_loop(model)
    Mfb, Cfb, Kfb = loop.feedback(loop.gains([0.01])[:, 0])
    fmodel = build(load_deck(os.path.join(SECTION, "flutter.dat")))
    np.testing.assert_allclose(model.structure.GK - Kfb, fmodel.structure.GK, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(model.structure.GM - Mfb, fmodel.structure.GM, rtol=1e-12, atol=1e-12)
    amps = [1e-4, 3e-3, 0.05, 0.4, 2.0]
    for method in ("pk", "continuation"):
        res = hb(deck, amplitudes=amps, method=method)
        np.testing.assert_allclose(res.gain, K_ALPHA, rtol=1e-12)
        # the p-k crossing: velocity bracket 1e-8, reduced frequency 1e-6 (EPS)
        np.testing.assert_allclose(res.velocity, ref.flutter_speed, rtol=1e-6)
        np.testing.assert_allclose(res.frequency, ref.flutter_frequency, rtol=1e-6)
        assert np.all(res.lco == 0)       # flat V(A): no LCO


def _lco_amplitude(path: str, zone=(1.0, 2.5)) -> float:
    with h5py.File(path, "r") as f:
        t = f["time"][:]
        th = f["signals/TH"][:]
    m = (t >= zone[0]) & (t < zone[1])
    return 0.5 * (th[m].max() - th[m].min())


def test_hardening_lco_amplitude() -> None:
    """Where V(A) = 75 m/s (the run's airspeed) A is the time-marched LCO amplitude within 3 %,
    and the branch is stable. The march: section_hardening.ref.h5 (`dynresp run
    section_hardening.dat`; pitch amplitude 4.26 deg over the simulation zone)."""
    a_run = _lco_amplitude(os.path.join(SECTION, "section_hardening.ref.h5"))
    assert np.degrees(a_run) == pytest.approx(4.26, abs=0.01)
    model = build(load_deck(os.path.join(SECTION, "section_hardening.dat")))
    amps = np.linspace(0.06, 0.09, 13)
    res = hb_map(model, amps, np.linspace(40.0, 100.0, 31))
    V = res.velocity
    assert np.all(np.diff(V) > 0)
    a_hb = float(np.interp(75.0, V, res.amplitude))
    assert abs(a_hb / a_run - 1) < 0.03, (np.degrees(a_hb), np.degrees(a_run))
    assert res.lco[np.argmin(abs(res.amplitude - a_hb))] == 1
    assert np.all(res.lco[1:-1] == 1)


def test_softening_branch_unstable() -> None:
    model = build(load_deck(os.path.join(SECTION, "section_softening.dat")))
    res = hb_map(model, np.geomspace(0.02, 0.5, 8), np.linspace(30.0, 100.0, 36))
    ok = np.isfinite(res.velocity)
    assert ok.sum() >= 6
    assert np.all(np.diff(res.velocity[ok]) < 0)
    assert np.all(res.lco[ok][1:-1] == -1)


def test_hysteresis_complex_gain_root_is_exact() -> None:
    """A hysteretic element (Im N > 0): at each (V, f) found, the p-k matrix with the complex
    stiffness, built here from the matrices, is singular (independent residual check); the
    continuation equals the full p-k solution (regression: the same equations, two solvers)."""
    model = build(load_deck(os.path.join(SECTION, "section_hysteresis.dat")))
    amps = [0.03, 0.05, 0.08]
    Vs = np.linspace(30.0, 100.0, 36)
    r1 = hb_map(model, amps, Vs, method="pk")
    r2 = hb_map(model, amps, Vs, method="continuation")
    assert np.all(r1.gain.imag > 0)
    np.testing.assert_allclose(r2.velocity, r1.velocity, rtol=1e-6)
    st = model.structure
    loop = quasi_linear_loop(model)
    L = 0.5 * model.refc
    for i, a in enumerate(amps):
        Mfb, Cfb, Kfb = loop.feedback(loop.gains([a])[:, 0])
        v, w = r1.velocity[i], 2 * np.pi * r1.frequency[i]
        Q = model.aero.q_matrix(np.array([w * L / v]))[0]
        E = -w * w * (st.GM - Mfb) + 1j * w * (st.GC - Cfb) + st.GK - Kfb - 0.5 * model.density * v * v * Q
        s = np.linalg.svd(E, compute_uv=False)
        assert s[-1] <= 1e-5 * s[0], (a, s)


def test_preload_bias() -> None:
    """PRELOAD: the element is evaluated about its static input (2 deg)."""
    model = build(load_deck(os.path.join(SECTION, "section_preload.dat")))
    loop = quasi_linear_loop(model)
    assert loop.bias == pytest.approx(0.03490658503989, rel=1e-9)


# ------------------------------------------------------------------------- command


def test_cli_writes_contract(tmp_path) -> None:
    from dynresp_py.cli.hb import hb_cmd

    deck = _variant(tmp_path, "hard.dat", "section_hardening.dat", {})
    out = tmp_path / "o.h5"
    r = CliRunner().invoke(hb_cmd, [deck, "--amplitudes", "0.07,0.075,0.08", "--velocities", "40:100:31",
                                    "-o", str(out), "--plot"])
    assert r.exit_code == 0, r.output
    assert "stable" in r.output and "MEL" in r.output
    with h5py.File(out, "r") as f:
        assert f["hb/amplitude"].shape == (3,)
        for k in ("velocity", "frequency", "gain", "lco"):
            assert f[f"hb/{k}"].shape == (3,)
        assert f["hb/gain"].dtype.kind == "c"
        assert f.attrs["element"] == "MEL" and f.attrs["signal"] == "TH"
        assert np.all(f["hb/lco"][:] == 1)
    assert os.path.exists(tmp_path / "o_hb.png")
    # default output name
    r = CliRunner().invoke(hb_cmd, [deck, "--amplitudes", "0.07", "--velocities", "40:100:31", "-q"])
    assert r.exit_code == 0, r.output
    assert os.path.exists(tmp_path / "hard.hb.h5")


@pytest.mark.parametrize("args, words", [
    (["--velocities", "40:100"], ["--velocities", "LO:HI:N"]),
    (["--amplitudes", "0.1,x"], ["--amplitudes", "entry 2"]),
    (["--amplitudes", "-1"], ["entry 1", "> 0"]),
    ([], ["FLUTTER", "--velocities"]),
])
def test_cli_bad_arguments(tmp_path, args, words) -> None:
    from dynresp_py.cli.hb import hb_cmd

    deck = _variant(tmp_path, "hard.dat", "section_hardening.dat", {})
    out = tmp_path / "bad.h5"
    r = CliRunner().invoke(hb_cmd, [deck, "-o", str(out)] + args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    for w in words:
        assert w in r.output
    assert not out.exists()


def test_cli_two_nonlinear_inputs_refused(tmp_path) -> None:
    from dynresp_py.cli.hb import hb_cmd

    deck = _variant(tmp_path, "two.dat", "section_hardening.dat",
                    {"NLTABLE, MEL, TH, 20": "NLTABLE, MEL, TH, 20\nGAIN, TH2, TH, 2.0\nFREEPLAY, FP, TH2, 100.0, 0.01",
                     "SUM, MNL, CANCEL, 1.0, MEL, -1.0": "SUM, MNL, CANCEL, 1.0, MEL, -1.0, FP, -1.0"})
    r = CliRunner().invoke(hb_cmd, [deck, "--velocities", "40:100:31", "-o", str(tmp_path / "x.h5")])
    assert r.exit_code == 2, r.output
    assert "more than one nonlinear input signal" in r.output
    assert "TH2" in r.output and "FP" in r.output and "MEL" in r.output
    assert "two.dat" in r.output


def test_cli_no_nonlinear_element(tmp_path) -> None:
    from dynresp_py.cli.hb import hb_cmd

    deck = _variant(tmp_path, "lin.dat", "section_linear.dat", {}, FLUTTER_CARDS)
    r = CliRunner().invoke(hb_cmd, [deck, "-o", str(tmp_path / "x.h5")])
    assert r.exit_code == 2, r.output
    assert "no nonlinear element" in r.output


def test_userfun_deck_equals_slider_deck(tmp_path) -> None:
    """The USERFUN closure (the bilinear example, through its evaluate/commit protocol) gives the
    V(A) of the equivalent SLIDER deck, to the USERFUN cycle's quadrature error (~1e-7 in N)."""
    from dynresp_py.cli.hb import hb_cmd

    src = os.path.join(SECTION, "userfun_example", "section_bilinear.dat")
    k_el, a_y, k_post = 4557.922672004, 0.02617993877991, 2278.961336002
    ks = k_el - k_post
    text = open(src).read()
    old = f"USERFUN, MEL, TH, bilinear:Bilinear, {k_el}, {a_y}, {k_post}"
    assert old in text
    slider = tmp_path / "slider.dat"
    slider.write_text(text.replace(old, f"SLIDER, MEL, TH, {ks!r}, {ks * a_y!r}, {k_post!r}, 1e12")
                      .replace("QHHFILE, ../qhh_jones.h5", f"QHHFILE, {os.path.join(SECTION, 'qhh_jones.h5')}"))
    amps = [0.04, 0.07, 0.12]
    Vs = np.linspace(30.0, 100.0, 36)
    ru = hb(src, amplitudes=amps, velocities=Vs)
    rs = hb(str(slider), amplitudes=amps, velocities=Vs)
    assert np.all(ru.gain.imag > 0)
    np.testing.assert_allclose(ru.gain, rs.gain, rtol=1e-6)
    np.testing.assert_allclose(ru.velocity, rs.velocity, rtol=1e-6)
    # a USERFUN has no breakpoints: the command asks for --amplitudes
    r = CliRunner().invoke(hb_cmd, [src, "--velocities", "30:100:36", "-o", str(tmp_path / "u.h5")])
    assert r.exit_code == 2, r.output
    assert "--amplitudes" in r.output and "USERFUN" in r.output


# ------------------------------------------------------------ beside the time-marching sweep


def _study(tmp_path, series: str, scale: float) -> str:
    """A one-point bisection study of a section deck (copied with its includes), with hb: true."""
    import shutil

    for f in os.listdir(SECTION):
        if f.endswith((".dat", ".inc", ".h5")) and not f.endswith(".ref.h5"):
            shutil.copy(os.path.join(SECTION, f), tmp_path / f)
    body = (f"deck: {series}\ngrid:\n  DFORCE.1.SCALE: [{scale}]\nboundary:\n  field: AERO.V\n"
            "  low: 40.0\n  high: 75.0\n  tol: 0.5\n  unstable: [divergent]\njobs: 1\nhb: true\noutput: s.h5\n")
    p = tmp_path / "s.yaml"
    p.write_text(body)
    return str(p)


@pytest.mark.parametrize(("deck", "scale"), [("section_softening.dat", 250.0), ("section_hysteresis.dat", 250.0)])
def test_sweep_boundary_on_the_hb_curve(tmp_path, deck: str, scale: float) -> None:
    """The time-marching boundary (a bisection to 0.5 m/s, its own runs), placed at the amplitude of
    the element input the stable-end run measured (/points/amplitude), lies on the describing-
    function curve V(A) within 5 % in speed. The 5 % is the method's: V(A) assumes a steady
    single-harmonic cycle, while the marched response after a pulse carries higher harmonics
    and its amplitude drifts over the zone (a near-neutral run, not a steady one); the bracket
    adds 0.5 m/s (< 1 %). The study file holds /runs/amplitude and the curve /hb/SERIES."""
    from dynresp_py.study import run_study

    out = run_study(_study(tmp_path, deck, scale), progress=False)
    with h5py.File(out.output) as h:
        a = float(h["points/amplitude"][0])
        vb = float(h["points/boundary"][0])
        assert h["runs/amplitude"].shape == h["runs/status"].shape
        g = h["hb"][next(iter(h["hb"]))]
        A, V = g["amplitude"][()], g["velocity"][()]
    assert np.isfinite(a) and np.isfinite(vb)
    ok = np.isfinite(V)
    assert A[ok][0] < a < A[ok][-1], (a, A[ok][[0, -1]])
    v_hb = float(np.interp(np.log(a), np.log(A[ok]), V[ok]))
    assert abs(v_hb - vb) <= 0.05 * vb, (a, v_hb, vb)


@pytest.mark.parametrize(("extra", "boundary"), [("hb: yes-please\n", True), ("hb: true\n", False)])
def test_study_hb_key_is_checked(tmp_path, extra: str, boundary: bool) -> None:
    """``hb`` must be true or false, and true only with a boundary on AERO.V: a DeckError naming the key."""
    from dynresp_py.errors import DeckError
    from dynresp_py.study import load_study

    p = tmp_path / "s.yaml"
    b = "boundary:\n  field: AERO.V\n  low: 40.0\n  high: 75.0\n  tol: 0.5\n" if boundary else ""
    p.write_text(f"deck: {os.path.join(SECTION, 'section_softening.dat')}\n{b}{extra}")
    with pytest.raises(DeckError, match="hb"):
        load_study(str(p))
