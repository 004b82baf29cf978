"""GUST: a vertical gust through the aerodynamic gust column.

Independent references:
* the 1-cosine gust response of the typical section against a time integration (scipy
  solve_ivp) of the section's equations with Wagner's and Kuessner's indicial functions in
  R.T. Jones' exponential approximations (aerodynamic lag states), written here; the gust column
  of the IOM is a QHHFILE ``qhg`` dataset (Jones' Kuessner function, Fourier transformed) next to
  the section's Jones ``qhh`` table, or STRIPTH's exact Sears function;
* Sears' function from its Bessel-function closed form against the Fourier transform of Jones'
  Kuessner approximation (an approximation good to a few per cent);
* the doublet lattice's sectional lift of a high aspect ratio wing in a sinusoidal gust
  against Sears' function.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dynresp_py as dr
from dynresp_py.aero.gust import dryden_psd, sears, von_karman_psd

SECTION = Path(__file__).resolve().parent.parent / "decks" / "section"
B, A_EA, RHO, V = 0.5, -0.2, 1.225, 61.0
WG, LG, T1 = 1.0, 10.0, 0.05          # 1-cosine gust: 1 m/s peak, 10 m long, at x = 0 at t = 0.05 s
WAGNER = ((0.165, 0.0455), (0.335, 0.3))
KUSSNER = ((0.5, 0.13), (0.5, 1.0))


def sears_jones(k: np.ndarray) -> np.ndarray:
    """Jones' Kuessner psi(s) = 1 - 0.5 e^{-0.13 s} - 0.5 e^{-s}, Fourier transformed, referred to mid-chord."""
    s = 1j * np.asarray(k, float)
    return np.exp(s) * sum(bb * g / (s + g) for bb, g in KUSSNER)


def test_sears_closed_form() -> None:
    k = np.linspace(0.0, 0.5, 51)
    s = sears(k)
    assert s[0] == pytest.approx(1.0)
    # Jones' approximation of the Kuessner function follows the exact Sears function to a few per
    # cent (4.7 % at most below k = 0.5; it is an approximation), with the same phase lag
    assert np.max(np.abs(s - sears_jones(k))) < 0.05
    assert np.all(s[1:].imag < 0) and np.all(sears_jones(k[1:]).imag < 0)
    # high-frequency asymptote |S| ~ 1 / sqrt(2 pi k) (Sears 1941)
    assert abs(sears(50.0)[0]) == pytest.approx(1.0 / np.sqrt(2 * np.pi * 50.0), rel=0.02)


def _w_gust(t: np.ndarray | float) -> np.ndarray:
    s = V * (np.asarray(t, float) - T1) / LG
    return np.where((s >= 0) & (s <= 1), 0.5 * WG * (1 - np.cos(2 * np.pi * s)), 0.0)


def _reference(st: object, t_eval: np.ndarray) -> np.ndarray:
    """[h, alpha] (N, 2) of the section by direct integration with Wagner + Kuessner (Jones)."""
    phi = np.vstack([st.phi[(1, 3)], st.phi[(1, 5)]])      # (2 DOFs, n)
    n = phi.shape[1]
    ma = RHO * np.pi * B**2 * np.array([[1.0, -B * A_EA], [-B * A_EA, B**2 * (0.125 + A_EA**2)]])
    cnc = RHO * np.pi * B**2 * V * np.array([[0.0, 1.0], [0.0, B * (0.5 - A_EA)]])  # P, M += -cnc @ udot
    M = st.GM + phi.T @ ma @ phi
    Minv = np.linalg.inv(M)
    circ = 2 * np.pi * RHO * V * B * np.array([-1.0, B * (A_EA + 0.5)])  # [P, M] per unit Gamma

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        xi, xd, xw, xg = y[:n], y[n:2 * n], y[2 * n:2 * n + 2], y[2 * n + 2:]
        u, ud = phi @ xi, phi @ xd
        w34 = V * u[1] + ud[0] + B * (0.5 - A_EA) * ud[1]
        gam = (1 - sum(a for a, _ in WAGNER)) * w34 + sum(a * bb * V / B * xw[i] for i, (a, bb) in enumerate(WAGNER))
        wle = float(_w_gust(t + B / V))   # the gust at the leading edge (x = -b)
        gam_g = sum(bb * g * V / B * xg[i] for i, (bb, g) in enumerate(KUSSNER))
        f = circ * (gam + gam_g) - cnc @ ud
        xdd = Minv @ (phi.T @ f - st.GC @ xd - st.GK @ xi)
        dxw = np.array([-bb * V / B * xw[i] + w34 for i, (_, bb) in enumerate(WAGNER)])
        dxg = np.array([-g * V / B * xg[i] + wle for i, (_, g) in enumerate(KUSSNER)])
        return np.concatenate([xd, xdd, dxw, dxg])

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.zeros(2 * n + 4), method="DOP853", t_eval=t_eval,
                    rtol=1e-10, atol=1e-14, max_step=1e-3)
    assert sol.success
    return (phi @ sol.y[:n]).T


def _section_deck(tmp_path: Path, dt: float, strip: bool) -> str:
    if not (SECTION / "section_model.inc").exists():
        pytest.skip("decks/section not present")
    tmp_path.mkdir(parents=True, exist_ok=True)
    for f in ("section_model.inc", "qhh_jones.h5"):
        shutil.copy(SECTION / f, tmp_path / f)
    inc = (tmp_path / "section_model.inc").read_text()
    if strip:   # exact Theodorsen + Sears strips instead of the Jones table
        inc = inc.replace("QHHFILE, qhh_jones.h5", f"STRIPTH,1,{B},{A_EA},1.0,1,3,1,5")
    else:       # the Jones table with its gust column: PHI^T [P, M] per unit w_g / V, Jones' Kuessner
        with h5py.File(tmp_path / "qhh_jones.h5", "a") as f:
            k = f["k"][()]
            st = dr.build_model(str(SECTION / "section_linear.dat")).structure
            phi = np.vstack([st.phi[(1, 3)], st.phi[(1, 5)]])
            s = sears_jones(k)
            col = np.stack([-4 * np.pi * B * s, 4 * np.pi * B**2 * (A_EA + 0.5) * s], axis=1)
            f.create_dataset("qhg", data=col @ phi)
    (tmp_path / "section_model.inc").write_text(inc)
    text = (f"INCLUDE 'section_model.inc'\nAERO,0,{V},{RHO},1.0,0.0\nTIMEF,1,0.0,4.096,{dt}\n"
            f"GUST,1,ONECOS,{WG},{LG},{T1}\nOUTGRID,1,3\nOUTGRID,1,5\n")
    (tmp_path / "g.dat").write_text(text)
    return str(tmp_path / "g.dat")


def test_one_cosine_gust_of_the_section_against_kuessner_integration(tmp_path: Path) -> None:
    """The Jones table with its qhg column against the Wagner + Kuessner (Jones) integration: the same
    aerodynamics, so the IOM agrees to the sampling of the gust (DT halved: the error does not grow)."""
    errs, ref = [], None
    for dt in (0.001, 0.002):
        deck = _section_deck(tmp_path / f"{dt}", dt, strip=False)
        res = dr.run(deck)
        if ref is None:
            ref = _reference(dr.build_model(deck).structure, res.time)
        r = ref[:: int(round(dt / 0.001))]
        got = np.column_stack([res.outputs["1_3"], res.outputs["1_5"]])
        errs.append(max(np.max(np.abs(got[:, j] - r[:, j])) / np.max(np.abs(r[:, j])) for j in (0, 1)))
    assert np.max(np.abs(ref[:, 0])) > 1e-2          # the gust moves the section (m)
    assert errs[0] < 0.01, errs
    assert errs[0] <= 1.5 * errs[1], errs


def test_stripth_gust_column_is_sears_with_the_phase_lag() -> None:
    """STRIPTH's gust column through the mode shapes, against Sears' function written out here
    (Bessel and Hankel functions of scipy) with the lag exp(-i omega x / V) of the strip at X."""
    from scipy.special import hankel2, jv

    text = ("MODE,1,2.0\nMODE,2,5.0\nPHI,1,3,1.0,0.2\nPHI,1,5,0.1,1.0\nAERO,0,50.0,1.2,2.0\n"
            "TIMEF,1,0.0,1.0,0.01\nSTRIPTH,1,0.5,-0.2,1.5,1,3,1,5\n,,,,0.8\nGUST,1,ONECOS,1.0,5.0\n")
    from dynresp_py.deck.deck import loads_deck

    model = dr.build_model(loads_deck(text))
    k = np.array([0.05, 0.3, 1.0, 3.0])               # deck k = omega REFC / (2 V), REFC = 2
    ks = k * 2 * 0.5 / 2.0                            # strip k = omega b / V
    c = hankel2(1, ks) / (hankel2(1, ks) + 1j * hankel2(0, ks))
    s = (jv(0, ks) - 1j * jv(1, ks)) * c + 1j * jv(1, ks)
    lag = np.exp(-1j * ks * 0.8 / 0.5)                # omega x / V = ks x / b
    pm = np.stack([-4 * np.pi * 0.5 * 1.5 * s * lag, 4 * np.pi * 0.25 * 0.3 * 1.5 * s * lag], axis=1)
    phi = np.array([[1.0, 0.2], [0.1, 1.0]])
    assert np.allclose(model.gust.aero.column(k), pm @ phi, rtol=1e-12, atol=0)


def test_turbulence_psds_integrate_to_sigma_squared() -> None:
    f = np.concatenate([[0.0], np.geomspace(1e-6, 1e6, 200001)])
    for psd in (dryden_psd, von_karman_psd):
        g = psd(f, 2.0, 300.0, 60.0)
        assert np.trapezoid(g, f) == pytest.approx(4.0, rel=2e-3)


def test_dlm_gust_lift_of_a_high_aspect_ratio_wing_mid_span_against_sears() -> None:
    """A rectangular wing of aspect ratio 16 (semi-span 8 chords, mirrored), mid-chord at x = 0:
    the lift per unit span of its mid-span strip in a sinusoidal gust, per q and unit w_g / V, is
    2-D Sears' 4 pi b S(k) within 3 % in magnitude and 2.5 degrees in phase at k = 0.2 and 0.5
    (measured with 32 x 10 boxes: 1.2 % and 0.9 deg at k = 0.2, 1.6 % and 0.25 deg at k = 0.4);
    in a steady gust (k = 0) the finite span lowers it (measured 0.93 of 2-D;
    a lifting-line AR / (AR + 2) = 0.89 average)."""
    from dynresp_py.aero import dlm
    from dynresp_py.aero.gust import dlm_gust_column

    b, semispan, nsp = 0.5, 8.0, 32
    s = dlm.Surface(1000, (-b, 0.0, 0.0), 2 * b, (-b, semispan, 0.0), 2 * b,
                    tuple(np.linspace(0.0, 1.0, nsp + 1)), dlm.uniform_divisions(10))
    boxes = dlm.surface_boxes(s)
    y = dlm.box_geometry(boxes)["offset_l"][:, 1]
    dy = semispan / nsp
    h = (y < dy).astype(float)[:, None] / dy          # the "mode": lift per unit span of the mid-span strip
    k = np.array([0.0, 0.2, 0.5])
    prob = dlm.DlmProblem(boxes, h, np.zeros_like(h), np.zeros_like(h), 0.0, 2 * b, k, symmetry=1)
    ratio = dlm_gust_column(prob)[:, 0] / (4 * np.pi * b * sears(k))
    assert 0.85 < abs(ratio[0]) < 1.0 and abs(np.angle(ratio[0])) < 1e-9
    assert np.all(np.abs(np.abs(ratio[1:]) - 1) < 0.03), ratio
    assert np.all(np.abs(np.angle(ratio[1:], deg=True)) < 2.5), np.angle(ratio, deg=True)


def test_dryden_turbulence_sample_psd_matches() -> None:
    """GUST DRYDEN through the deck: the gust history's Welch PSD follows Dryden's PSD (statistical error)."""
    from scipy import signal

    from dynresp_py.deck.deck import loads_deck

    text = ("MODE,1,2.0\nPHI,1,3,1.0\nPHI,1,5,0.0\nAERO,0,50.0,1.2,1.0\nTIMEF,1,0.0,131.072,0.002\n"
            "STRIPTH,1,0.5,-0.2,1.0,1,3,1,5\nGUST,1,DRYDEN,1.5,40.0,0.0,200.0,5\n")
    w = dr.build_model(loads_deck(text)).gust.samples
    f, p = signal.welch(w, fs=500.0, nperseg=2048)
    g = dryden_psd(f, 1.5, 40.0, 50.0)
    nseg = (w.size - 1024) // 1024
    sig = np.sqrt(1.056 / nseg)
    use = (f > 0.5) & (f < 50.0)
    z = (p[use] / g[use] - 1.0) / sig
    assert abs(z[::4].mean()) < 3.0 / np.sqrt(z[::4].size) and 0.8 < z.std() < 1.2, (z.mean(), z.std())
    assert np.sqrt(np.mean(w**2)) == pytest.approx(1.5, rel=0.1)


@pytest.mark.parametrize("extra,msg", [
    ("QHH,0.0,1,1,1.0,0.0\n", "QHH cards have none"),
    ("", "the deck has none"),
    ("QHHFILE,q.h5\n", "no 'qhg' dataset"),
])
def test_gust_deck_errors(tmp_path: Path, extra: str, msg: str) -> None:
    from dynresp_py.deck.deck import loads_deck
    from dynresp_py.errors import DeckError

    with h5py.File(tmp_path / "q.h5", "w") as f:
        f["k"] = np.array([0.0, 1.0])
        f["qhh"] = np.zeros((2, 1, 1), complex)
    text = "MODE,1,2.0\nPHI,1,3,1.0\nAERO,0,50.0,1.2,1.0\nTIMEF,1,0.0,1.0,0.01\nGUST,7,ONECOS,1.0,5.0\n" + extra
    with pytest.raises(DeckError) as e:
        dr.build_model(loads_deck(text, filename="g.dat", directory=str(tmp_path)))
    assert msg in str(e.value) and "g.dat" in str(e.value), str(e.value)


def test_dlm_deck_gust_column_is_cached_and_phase_lagged(tmp_path: Path) -> None:
    """The Goland wing's DLM deck (coarse boxes) with a GUST: the column is the DLM problem's
    (regression), cached next to the deck, and a gust reference moved by dx multiplies it by
    exp(-i k_pa dx) (the convected gust: a pure delay; independent of the AIC)."""
    src = SECTION.parent / "goland"
    if not (src / "goland_dlm.dat").exists():
        pytest.skip("decks/goland not present")
    for f in src.iterdir():
        if f.is_file():
            shutil.copy(f, tmp_path / f.name)
    deck = tmp_path / "goland_dlm.dat"
    deck.write_text(deck.read_text() + "TIMEF,1,0.0,2.0,0.005\nGUST,1,ONECOS,1.0,20.0,0.1\n")
    over = {"CAERO1.1001.NSPAN": 4, "CAERO1.1001.NCHORD": 2}
    from dynresp_py.aero import dlm
    from dynresp_py.aero.dlm_aero import problem_from_deck
    from dynresp_py.aero.gust import dlm_gust_column

    m1 = dr.build_model(str(deck), over)
    assert list((tmp_path / ".dynresp_cache").glob("qhg-*.h5"))
    m2 = dr.build_model(str(deck), over)
    prob, _ = problem_from_deck(m2.deck, m2.structure)
    k = np.asarray(prob.k)
    c1, c2 = m1.gust.aero.column(k), m2.gust.aero.column(k)
    assert np.array_equal(c1, c2)
    assert np.allclose(c1, dlm_gust_column(prob), rtol=1e-12, atol=0)
    assert np.max(np.abs(c1)) > 0
    shifted = dlm.DlmProblem(dlm.Boxes(prob.boxes.ids, prob.boxes.owner, prob.boxes.corners + [0.7, 0.0, 0.0]),
                             prob.h_load, prob.h_ctrl, prob.h_slope, prob.mach, prob.refc, prob.k, prob.symmetry)
    lag = np.exp(-1j * dlm.panelaero_k(k, prob.refc) * 0.7)[:, None]
    assert np.allclose(dlm_gust_column(shifted), c1 * lag, rtol=1e-9, atol=1e-12 * np.max(np.abs(c1)))
