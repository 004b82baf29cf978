"""Doublet-lattice Q(ik) through panelaero: conventions, 2-D and steady limits, splines, decks, flutter.

Independent references used here (none shares code with dynresp_py.aero.dlm):

* Theodorsen's exact two-dimensional lift and moment, written out below with
  scipy.special Hankel functions (Bisplinghoff, Ashley & Halfman, eqs. 5-308/5-309).
* Bertin & Cummings, *Aerodynamics for Engineers*, Example 7.2 (vortex-lattice method):
  swept wing, aspect ratio 5, taper 1, quarter-chord sweep 45 deg, four horseshoe vortices
  per semispan, one chordwise: CL = 0.0601 per degree = 3.443 per radian.
* The converged lifting-surface lift-curve slope of the flat rectangular wing of aspect
  ratio 2: 2.474 per radian (kernel-function / quasi-vortex-lattice value, as tabulated by
  C. E. Lan, "A quasi-vortex-lattice method in thin wing theory", J. Aircraft 11 (9), 1974).
* The Helmbold / DATCOM lifting-surface formula CL_alpha = 2 pi A / (2 + sqrt(A^2 (1 +
  tan^2 Lambda_c/2) + 4)) (USAF DATCOM 1.2.1.2 with kappa = 1): an approximation, exact in the
  low- and high-aspect-ratio limits of an elliptic wing; for rectangular wings of aspect
  ratio 1-6 it lies 2-7 % from converged lifting-surface values (measured below), so it is
  used only as an 8 % band.
* Goland wing flutter: 137.2 m/s, 70.7 rad/s by strip theory (Goland 1945); the beam model
  is built here by Rayleigh-Ritz from the exact uncoupled cantilever functions.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.special import hankel2

from dynresp_py.aero import dlm
from dynresp_py.aero.dlm import (
    DlmProblem,
    Surface,
    box_geometry,
    box_pressures,
    concat_boxes,
    deck_k,
    mirror_xz,
    panelaero_k,
    qhh,
    spline_matrices,
    surface_boxes,
    uniform_divisions,
)
from dynresp_py.deck.deck import load_deck, loads_deck
from dynresp_py.errors import DeckError
from dynresp_py.model.structure import build_structure

# --------------------------------------------------------------------------- references


def theodorsen_lm(k: float, a: float, b: float = 1.0) -> np.ndarray:
    """Theodorsen's section lift (up) and moment (nose up, about the axis at ``a`` semi-chords aft
    of mid-chord) per unit span, rho = V = 1, for unit plunge UP and unit nose-up pitch, exp(i omega t).

    Returns [L_h, M_h, L_alpha, M_alpha].
    """
    C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
    V = rho = 1.0
    w = k * V / b

    def lm(h_down: float, al: float) -> tuple[complex, complex]:
        hd, hdd = 1j * w * h_down, -w * w * h_down
        ad, add = 1j * w * al, -w * w * al
        q34 = hd + V * al + b * (0.5 - a) * ad
        lift = np.pi * rho * b * b * (hdd + V * ad - b * a * add) + 2 * np.pi * rho * V * b * C * q34
        mom = (np.pi * rho * b * b * (b * a * hdd - V * b * (0.5 - a) * ad - b * b * (1 / 8 + a * a) * add)
               + 2 * np.pi * rho * V * b * b * (a + 0.5) * C * q34)
        return lift, mom

    return np.array([*lm(-1.0, 0.0), *lm(0.0, 1.0)])


def helmbold(aspect: float, sweep_half_chord: float = 0.0) -> float:
    t = np.tan(sweep_half_chord)
    return 2 * np.pi * aspect / (2 + np.sqrt(aspect**2 * (1 + t * t) + 4))


# --------------------------------------------------------------------------- helpers


def rigid_problem(surface: Surface, x_axis: float, k: np.ndarray, refc: float, symmetry: int = 0,
                  mach: float = 0.0) -> DlmProblem:
    """Rigid plunge (z = 1, up) and pitch (nose up about x = x_axis), written out exactly at the boxes."""
    b = surface_boxes(surface)
    g = box_geometry(b)
    n = b.n
    h_load = np.column_stack([np.ones(n), -(g["load"][:, 0] - x_axis)])
    h_ctrl = np.column_stack([np.ones(n), -(g["offset_j"][:, 0] - x_axis)])
    h_slope = np.column_stack([np.zeros(n), -np.ones(n)])
    return DlmProblem(b, h_load, h_ctrl, h_slope, mach, refc, np.asarray(k, dtype=float), symmetry)


def half_span_divisions(semispan: float, w0: float, growth: float) -> np.ndarray:
    """Stations 0 .. semispan: first box w0 wide, each next one `growth` times wider."""
    x = [0.0]
    w = w0
    while x[-1] < semispan - 1e-12:
        x.append(min(semispan, x[-1] + w))
        w *= growth
    if len(x) > 2 and semispan - x[-2] < 0.5 * w / growth:
        x.pop(-2)
    return np.array(x)


def mid_span_section(aspect: float, k: float, a: float, nchord: int = 8, w0: float = 0.25,
                     growth: float = 1.3) -> np.ndarray:
    """Section lift and moment at mid-span of a rectangular wing (chord 2, b = 1) from panelaero.

    Returns [L_h, M_h, L_alpha, M_alpha] like :func:`theodorsen_lm` (rho = V = 1).
    """
    b, chord = 1.0, 2.0
    s = aspect * chord / 2
    h = half_span_divisions(s, w0, growth)
    y = np.concatenate([-h[::-1], h[1:]])
    surf = Surface(1, (0.0, -s, 0.0), chord, (0.0, s, 0.0), chord, tuple((y + s) / (2 * s)),
                   uniform_divisions(nchord))
    bx = surface_boxes(surf)
    g = box_geometry(bx)
    kp = float(panelaero_k(k, refc=chord))      # deck k = omega REFC/(2V) with REFC = 2b
    x_ea = b + a * b
    xc, xl, yl = g["offset_j"][:, 0], g["load"][:, 0], g["load"][:, 1]
    strip = np.abs(yl - w0 / 2) < 1e-9           # the strip just right of mid-span
    out = []
    for w in (-1j * kp * np.ones(bx.n), 1.0 + 1j * kp * (xc - x_ea)):   # normalwash of plunge, pitch
        force = 0.5 * box_pressures(g, 0.0, kp, w) * g["A"]                # q = 1/2
        out += [force[strip].sum() / w0, -(force[strip] * (xl[strip] - x_ea)).sum() / w0]
    return np.array(out)


# --------------------------------------------------------------------------- conventions


def test_reduced_frequency_conversion_values() -> None:
    # deck k = omega REFC / (2V); panelaero k = omega / V
    omega, V, refc = 30.0, 60.0, 1.8
    k_deck = omega * refc / (2 * V)
    assert panelaero_k(k_deck, refc) == pytest.approx(omega / V, rel=1e-14)
    assert deck_k(omega / V, refc) == pytest.approx(k_deck, rel=1e-14)


def test_reduced_frequency_conversion_is_scale_invariant() -> None:
    """Same deck k on a wing scaled by s (REFC scaled too): Q scales exactly as s^3 (unit pitch,
    plunge of amplitude s). A k not converted with REFC would break this."""
    qs = []
    for s in (1.0, 3.0):
        surf = Surface(1, (0.0, 0.0, 0.0), 1.0 * s, (0.2 * s, 2.0 * s, 0.0), 0.7 * s, uniform_divisions(4),
                       uniform_divisions(3))
        p = rigid_problem(surf, 0.3 * s, np.array([0.0, 0.3, 0.8]), refc=1.0 * s)
        p.h_load[:, 0] *= s
        p.h_ctrl[:, 0] *= s
        qs.append(qhh(p))
    np.testing.assert_allclose(qs[1], 27.0 * qs[0], rtol=1e-9, atol=1e-12 * np.abs(qs[1]).max())


def test_panelaero_import_restores_numpy_error_state() -> None:
    code = ("import numpy as np; np.seterr(all='raise'); "
            "from dynresp_py.aero.dlm import panelaero_dlm; panelaero_dlm(); "
            "import panelaero.DLM; print(sorted(np.geterr().items()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.stdout.strip() == str(sorted({"divide": "raise", "over": "raise", "under": "raise",
                                             "invalid": "raise"}.items()))


def test_panelaero_calls_leak_no_warnings_and_keep_error_state() -> None:
    surf = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(6), uniform_divisions(3))
    g = box_geometry(surface_boxes(surf))
    before = np.geterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q = dlm.aic(g, 0.5, 0.7)
    assert np.geterr() == before
    assert np.all(np.isfinite(q))


def test_signs_lift_up_for_nose_up_pitch_and_positive_damping() -> None:
    surf = Surface(1, (0.0, -3.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(12),
                   uniform_divisions(4))
    q = qhh(rigid_problem(surf, 0.25, np.array([0.0, 0.2]), refc=1.0))
    assert q[0, 0, 1].real > 0          # nose-up pitch lifts the wing (force up on plunge-up)
    assert abs(q[0, 0, 0]) < 1e-12      # steady plunge: no force
    assert q[1, 0, 0].imag < 0          # plunge motion is damped (force opposes velocity)


# --------------------------------------------------------------------------- 2-D limit (check 1)


def test_reference_theodorsen_agrees_with_stripth() -> None:
    """The Theodorsen reference written here equals STRIPTH's strip_q (plunge down, force down there;
    plunge up, lift up here), so the DLM and STRIPTH conventions agree."""
    from dynresp_py.aero.theodorsen import strip_q

    for k in (0.05, 0.5, 1.2):
        q = strip_q(k, 1.0, -0.4)[0] / 2.0         # per unit q -> rho = V = 1 (q = 1/2)
        ref = theodorsen_lm(k, -0.4)
        np.testing.assert_allclose([q[0, 0], -q[1, 0], -q[0, 1], q[1, 1]], ref, rtol=1e-10)


def test_mid_span_section_approaches_theodorsen_as_aspect_ratio_grows() -> None:
    k, a = 0.5, -0.4
    ref = theodorsen_lm(k, a)
    errs = {AR: np.abs(mid_span_section(AR, k, a) - ref) / np.abs(ref) for AR in (4, 8, 16)}
    for AR, e in errs.items():
        print(f"AR {AR:3d}: relative error L_h {e[0]:.4f} M_h {e[1]:.4f} L_a {e[2]:.4f} M_a {e[3]:.4f}")
    # every quantity gets closer as the aspect ratio grows ...
    assert np.all(errs[8] < errs[4]) and np.all(errs[16] < errs[8])
    # ... lift within 2 %, moment within 7 % at AR 16 with 8 chordwise boxes (the moment's residual
    # is the chordwise discretization: 4 % with 16 boxes, see benchmarks/bench_dlm.py)
    assert errs[16][0] < 0.02 and errs[16][2] < 0.02
    assert errs[16][1] < 0.07 and errs[16][3] < 0.07
    # the 3-D error at AR 4 is large: the trend is real, not noise
    assert errs[4][0] > 3 * errs[16][0]


def test_steady_section_moment_is_at_quarter_chord() -> None:
    k, a = 1e-4, -0.4
    v = mid_span_section(16, k, a)
    # centre of pressure of the steady pitch case: x_ea - M/L = quarter chord (x = 0.5 for chord 2)
    x_cp = (1.0 + a) - (v[3] / v[2]).real
    assert x_cp == pytest.approx(0.5, abs=2e-3)


# --------------------------------------------------------------------------- steady lift (check 2)


def lift_slope(aspect: float, nspan_half: int, nchord: int, sweep_deg: float = 0.0) -> float:
    """CL_alpha of a flat untapered wing (chord 1) from the half wing plus its mirror (symmetry 1)."""
    s = aspect / 2
    surf = Surface(1, (0.0, 0.0, 0.0), 1.0, (np.tan(np.radians(sweep_deg)) * s, s, 0.0), 1.0,
                   uniform_divisions(nspan_half), uniform_divisions(nchord))
    q = qhh(rigid_problem(surf, 0.0, np.array([0.0]), refc=1.0, symmetry=1))
    return float(q[0, 0, 1].real / s)   # force of the half wing per unit pitch / half area


def test_lift_slope_swept_wing_bertin_cummings_example() -> None:
    # Bertin & Cummings, Example 7.2: VLM, 4 spanwise x 1 chordwise per semispan: 3.443 /rad
    # measured 3.6e-4 from the book's 4 digits (their rounding: 1.5e-4)
    assert lift_slope(5.0, 4, 1, sweep_deg=45.0) == pytest.approx(3.443, rel=1e-3)


def test_lift_slope_rectangular_wing_converges_to_lifting_surface_value() -> None:
    ref = 2.474
    c = {n: lift_slope(2.0, n, 8) for n in (8, 16, 32)}
    e = {n: c[n] - ref for n in c}
    print("AR 2 rectangular, CL_alpha by spanwise boxes per semispan:", c)
    assert e[8] > e[16] > e[32] > 0
    # first-order convergence in the spanwise box width ...
    assert 0.4 < e[32] / e[16] < 0.6
    # ... whose Richardson extrapolation lands on the lifting-surface value
    # measured 5.0e-5 (the 4-digit reference's rounding is 2.0e-4)
    assert 2 * c[32] - c[16] == pytest.approx(ref, rel=5e-4)


@pytest.mark.parametrize("aspect", [1.0, 2.0, 4.0, 6.0])
def test_lift_slope_rectangular_within_helmbold_datcom_band(aspect: float) -> None:
    cl = lift_slope(aspect, int(8 * aspect), 8)
    assert cl == pytest.approx(helmbold(aspect), rel=0.08)


def test_lift_slope_swept_wing_within_helmbold_datcom_band() -> None:
    cl = lift_slope(5.0, 20, 4, sweep_deg=45.0)
    assert cl == pytest.approx(helmbold(5.0, np.radians(45.0)), rel=0.08)
    assert cl < helmbold(5.0, 0.0)     # sweep lowers the lift-curve slope


# --------------------------------------------------------------------------- spline and chain


def test_spline_reproduces_linear_fields_and_their_slopes() -> None:
    rng = np.random.default_rng(3)
    grid = np.column_stack([rng.uniform(0, 2, 25), rng.uniform(0, 5, 25), np.zeros(25)])
    surf = Surface(1, (0.0, 0.0, 0.0), 2.0, (0.5, 5.0, 0.0), 1.5, uniform_divisions(5), uniform_divisions(3))
    g = box_geometry(surface_boxes(surf))
    sl, sc, ss = spline_matrices(grid, np.zeros(3), np.array([0.0, 0.0, 1.0]), g["load"], g["offset_j"])
    f = 0.3 - 0.7 * grid[:, 0] + 0.2 * grid[:, 1]
    np.testing.assert_allclose(sl @ f, 0.3 - 0.7 * g["load"][:, 0] + 0.2 * g["load"][:, 1], atol=1e-8)
    np.testing.assert_allclose(sc @ f, 0.3 - 0.7 * g["offset_j"][:, 0] + 0.2 * g["offset_j"][:, 1], atol=1e-8)
    np.testing.assert_allclose(ss @ f, -0.7, atol=1e-6)
    # a curved field: the slope is the spline's own derivative (compare with a fine difference)
    f2 = np.sin(grid[:, 1]) * grid[:, 0] ** 2
    h = 1e-3
    shifted = g["offset_j"] + np.array([h, 0.0, 0.0])
    _, sc2, _ = spline_matrices(grid, np.zeros(3), np.array([0.0, 0.0, 1.0]), g["load"], shifted)
    np.testing.assert_allclose(ss @ f2, (sc2 @ f2 - sc @ f2) / h, rtol=2e-3, atol=2e-3)


def test_spline_rejects_grids_on_one_line() -> None:
    grid = np.column_stack([np.full(6, 0.5), np.linspace(0, 5, 6), np.zeros(6)])
    with pytest.raises(ValueError, match="one line"):
        spline_matrices(grid, np.zeros(3), np.array([0.0, 0.0, 1.0]), grid, grid)


def rect_deck(nspan: int = 8, nchord: int = 4, extra: str = "", sym: int | None = None,
              modes: str = "rigid") -> str:
    """A rectangular wing (chord 1, span 4 from y = 0), rigid plunge and pitch about x = 0.25."""
    lines = ["MODE,1,1.0", "MODE,2,2.0"]
    gid = 0
    for y in (0.0, 2.0, 4.0):
        for x in (0.0, 0.5, 1.0):
            gid += 1
            lines.append(f"GRID,{gid},,{x},{y},0.0")
            lines.append(f"PHI,{gid},3,1.0,{-(x - 0.25)}")
    lines += [f"SET1,7,1,THRU,{gid}", f"CAERO1,101,1,0,{nspan},{nchord}", ",0.0,0.0,0.0,1.0,0.0,4.0,0.0,1.0",
              "SPLINE1,5,101,,,7", "MKAERO1,0.0", ",0.1,0.3", "AERO,0,50.0,1.2,1.0,0.0"]
    if sym is not None:
        lines.append(f"AEROS,0,0,1.0,,,{sym}")
    return "\n".join(lines) + "\n" + extra


def test_deck_chain_matches_rigid_modes_written_out() -> None:
    """Cards -> spline -> Q equals the same rigid modes written at the boxes (the spline is exact for
    linear fields), including the i k term of the normalwash."""
    from dynresp_py.aero.dlm_aero import aero_from_deck

    d = loads_deck(rect_deck())
    aero = aero_from_deck(d, build_structure(d), cache=False)
    np.testing.assert_allclose(aero.k, [0.0, 0.1, 0.3])
    surf = Surface(101, (0.0, 0.0, 0.0), 1.0, (0.0, 4.0, 0.0), 1.0, uniform_divisions(8),
                   uniform_divisions(4))
    ref = qhh(rigid_problem(surf, 0.25, aero.k, refc=1.0))
    np.testing.assert_allclose(aero.q_matrix(aero.k), ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())
    # and the box forces of the direct computation (no spline, no Q assembly) agree too
    g = box_geometry(surface_boxes(surf))
    kp = float(panelaero_k(0.3, 1.0))
    w_pitch = 1.0 + 1j * kp * (g["offset_j"][:, 0] - 0.25)
    lift = np.sum(g["A"] * box_pressures(g, 0.0, kp, w_pitch))
    assert aero.q_matrix(np.array([0.3]))[0, 0, 1] == pytest.approx(lift, rel=1e-8)
    # interpolated by the not-a-knot cubic spline in k: through 3 points it is their parabola
    mid = aero.q_matrix(np.array([0.2]))[0]
    k0, k1, k2 = aero.k
    x = 0.2
    lag = [(x - k1) * (x - k2) / ((k0 - k1) * (k0 - k2)), (x - k0) * (x - k2) / ((k1 - k0) * (k1 - k2)),
           (x - k0) * (x - k1) / ((k2 - k0) * (k2 - k1))]
    np.testing.assert_allclose(mid, sum(w * q for w, q in zip(lag, aero.qhh, strict=True)), rtol=1e-12)


def test_symmetric_half_model_equals_full_wing() -> None:
    full = Surface(1, (0.0, -3.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(8), uniform_divisions(3))
    half = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(4), uniform_divisions(3))
    k = np.array([0.0, 0.4])
    qf = qhh(rigid_problem(full, 0.25, k, refc=1.0, mach=0.3))
    qh = qhh(rigid_problem(half, 0.25, k, refc=1.0, mach=0.3, symmetry=1))
    np.testing.assert_allclose(qh, 0.5 * qf, rtol=1e-8, atol=1e-10)
    # antisymmetric (roll-like) motion of the half model: the mirror moves opposite
    qa = qhh(rigid_problem(half, 0.25, k, refc=1.0, mach=0.3, symmetry=-1))
    assert abs(qa[0, 0, 1]) < abs(qh[0, 0, 1])


def test_swept_half_model_equals_full_swept_wing() -> None:
    """The mirror keeps the sweep's sense (both halves swept back)."""
    tan = np.tan(np.radians(30.0))
    right = Surface(1, (0.0, 0.0, 0.0), 1.0, (3.0 * tan, 3.0, 0.0), 0.6, uniform_divisions(4),
                    uniform_divisions(3))
    left = Surface(13, (3.0 * tan, -3.0, 0.0), 0.6, (0.0, 0.0, 0.0), 1.0, uniform_divisions(4),
                   uniform_divisions(3))
    k = np.array([0.0, 0.5])
    ph = rigid_problem(right, 0.4, k, refc=1.0, symmetry=1)
    pr, pl = rigid_problem(right, 0.4, k, refc=1.0), rigid_problem(left, 0.4, k, refc=1.0)
    full = DlmProblem(concat_boxes([pr.boxes, pl.boxes]), np.vstack([pr.h_load, pl.h_load]),
                      np.vstack([pr.h_ctrl, pl.h_ctrl]), np.vstack([pr.h_slope, pl.h_slope]), 0.0, 1.0, k)
    np.testing.assert_allclose(qhh(ph), 0.5 * qhh(full), rtol=1e-8, atol=1e-10)


def test_vertical_fin_equals_the_same_surface_horizontal() -> None:
    """Rotating wing and modes by 90 deg about the flow axis changes nothing: the spline and the loads
    use the displacement along each box's own normal (here component 2 of the grids)."""
    from dynresp_py.aero.dlm_aero import aero_from_deck

    fin = []
    for line in rect_deck().splitlines():
        f = line.split(",")
        if f[0] == "GRID":           # (x, y, 0) -> (x, 0, y)
            f[4], f[5] = "0.0", f[4]
        elif f[0] == "PHI":          # z-displacement w -> y-displacement -w
            f[2] = "2"
            f[3:] = [repr(-float(v)) for v in f[3:]]
        elif line.startswith(",0.0,0.0,0.0,1.0,0.0,4.0"):
            f = ",0.0,0.0,0.0,1.0,0.0,0.0,4.0,1.0".split(",")
        fin.append(",".join(f))
    qs = []
    for text in (rect_deck(), "\n".join(fin) + "\n"):
        d = loads_deck(text)
        qs.append(aero_from_deck(d, build_structure(d), cache=False).qhh)
    np.testing.assert_allclose(qs[1], qs[0], rtol=1e-9, atol=1e-12)


def test_force_and_disp_splines_combine_like_both() -> None:
    from dynresp_py.aero.dlm_aero import aero_from_deck

    both = loads_deck(rect_deck())
    split = loads_deck(rect_deck().replace("SPLINE1,5,101,,,7", "SPLINE1,5,101,,,7,,,FORCE\n"
                                                                  "SPLINE1,6,101,,,7,,,DISP"))
    q1 = aero_from_deck(both, build_structure(both), cache=False).qhh
    q2 = aero_from_deck(split, build_structure(split), cache=False).qhh
    np.testing.assert_allclose(q2, q1, rtol=1e-12)
    only_force = loads_deck(rect_deck().replace("SPLINE1,5,101,,,7", "SPLINE1,5,101,,,7,,,FORCE"))
    a = aero_from_deck(only_force, build_structure(only_force), cache=False)
    assert np.abs(a.qhh).max() == 0.0
    assert any("downwash" in w for w in a.warnings())


def test_compressibility_raises_lift_slope_like_prandtl_glauert() -> None:
    """Steady CL_alpha(M = 0.6) / CL_alpha(0) of an AR-6 rectangular wing against the Helmbold formula
    with A -> beta A (Prandtl-Glauert); measured agreement 0.075 %, held to 0.25 %."""
    s = 3.0
    surf = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, s, 0.0), 1.0, uniform_divisions(24), uniform_divisions(6))
    cl = [qhh(rigid_problem(surf, 0.0, np.array([0.0]), 1.0, symmetry=1, mach=m))[0, 0, 1].real / s
          for m in (0.0, 0.6)]
    beta = np.sqrt(1 - 0.6**2)
    ratio_ref = (2 + np.sqrt(36 + 4)) / (2 + np.sqrt(36 * beta**2 + 4))
    assert cl[1] / cl[0] == pytest.approx(ratio_ref, rel=2.5e-3)


def test_left_wing_defined_root_to_tip_is_reoriented() -> None:
    right = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(4), uniform_divisions(3))
    left = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, -3.0, 0.0), 1.0, uniform_divisions(4), uniform_divisions(3))
    gr = box_geometry(surface_boxes(right))
    gl = box_geometry(surface_boxes(left))
    assert np.all(gl["N"][:, 2] > 0.999)
    mirrored = box_geometry(mirror_xz(surface_boxes(right)))
    np.testing.assert_allclose(np.sort(gl["A"]), np.sort(mirrored["A"]))
    assert np.all(gr["N"][:, 2] > 0.999)
    both = concat_boxes([surface_boxes(right), surface_boxes(left)])
    assert both.n == 24


def test_aefact_divisions_match_explicit_surface() -> None:
    from dynresp_py.aero.dlm_aero import problem_from_deck

    extra = "AEFACT,20,0.0,0.1,0.3,0.6,1.0\nAEFACT,21,0.0,0.2,0.5,1.0\n"
    d = loads_deck(rect_deck(extra=extra).replace("CAERO1,101,1,0,8,4", "CAERO1,101,1,0,0,0,20,21"))
    p, _ = problem_from_deck(d, build_structure(d))
    surf = Surface(101, (0.0, 0.0, 0.0), 1.0, (0.0, 4.0, 0.0), 1.0, (0.0, 0.1, 0.3, 0.6, 1.0),
                   (0.0, 0.2, 0.5, 1.0))
    np.testing.assert_allclose(p.boxes.corners, surface_boxes(surf).corners, atol=1e-12)
    assert list(p.boxes.ids) == list(range(101, 113))


# --------------------------------------------------------------------------- deck errors


@pytest.mark.parametrize(("edit", "match"), [
    (("SET1,7,1,THRU,9", "SET1,7,1,THRU,10"), "grid 10 has no GRID card"),
    (("SPLINE1,5,101,,,7", "SPLINE1,5,102,,,7"), "CAERO1 102 does not exist"),
    (("SPLINE1,5,101,,,7", "SPLINE1,5,101,90,,7"), "box 90 is not a box of CAERO1 101"),
    (("SPLINE1,5,101,,,7", "SPLINE1,5,101,,,8"), "SET1 8 does not exist"),
    (("SET1,7,1,THRU,9", "SET1,7,2,5,8"), "on one line"),
    (("CAERO1,101,1,0,8,4", "CAERO1,101,1,0,0,4"), "LSPAN"),
    (("MKAERO1,0.0\n,0.1,0.3", "MKAERO1,0.3,0.5\n,0.1,0.3"), "set AERO MACH"),
    (("MKAERO1,0.0\n,0.1,0.3", "MKAERO1,0.0"), "no reduced frequency"),
    (("SPLINE1,5,101,,,7", "SPLINE1,5,101,,,7\nSPLINE1,6,101,101,102,7"), "already splined"),
    ((",0.0,0.0,0.0,1.0,0.0,4.0", ",0.0,-1.0,0.0,1.0,0.0,4.0"), "y >= 0"),
])
def test_deck_errors_name_the_card(edit: tuple[str, str], match: str) -> None:
    from dynresp_py.aero.dlm_aero import problem_from_deck

    text = rect_deck(sym=1 if match == "y >= 0" else None).replace(*edit)
    with pytest.raises(DeckError, match=match):
        d = loads_deck(text)
        problem_from_deck(d, build_structure(d))


def test_card_field_errors() -> None:
    with pytest.raises(DeckError, match="CP"):
        loads_deck("GRID,1,2,0.0,0.0,0.0")
    with pytest.raises(DeckError, match="THRU"):
        loads_deck("SET1,1,THRU,5")
    with pytest.raises(DeckError, match="X12"):
        loads_deck("CAERO1,1,1,0,4,4\n,0.0,0.0,0.0,0.0,0.0,1.0,0.0,1.0")
    with pytest.raises(DeckError, match="0.0 to 1.0"):
        d = loads_deck(rect_deck(extra="AEFACT,20,0.0,0.5,0.9\n").replace("CAERO1,101,1,0,8,4",
                                                                         "CAERO1,101,1,0,0,4,20"))
        from dynresp_py.aero.dlm_aero import problem_from_deck

        problem_from_deck(d, build_structure(d))
    with pytest.raises(DeckError, match="REFC"):
        d = loads_deck(rect_deck(extra="AEROS,0,0,2.0\n"))
        from dynresp_py.aero.dlm_aero import problem_from_deck

        problem_from_deck(d, build_structure(d))


# --------------------------------------------------------------------------- cache, model, CLI


def test_cache_next_to_the_deck(tmp_path) -> None:
    from dynresp_py.aero.dlm_aero import aero_from_deck

    p = tmp_path / "wing.dat"
    p.write_text(rect_deck())
    d = load_deck(str(p))
    a1 = aero_from_deck(d, build_structure(d))
    assert not a1.info.cache_hit and a1.info.cache_file is not None
    assert os.path.dirname(a1.info.cache_file) == str(tmp_path / ".dynresp_cache")
    with h5py.File(a1.info.cache_file, "r") as f:     # QHHFILE format
        assert f["k"].shape == (3,) and f["qhh"].shape == (3, 2, 2) and f["qhh"].dtype.kind == "c"
    a2 = aero_from_deck(load_deck(str(p)), build_structure(d))
    assert a2.info.cache_hit
    np.testing.assert_array_equal(a1.qhh, a2.qhh)
    # a changed mode shape, Mach number or k list is a different table
    for text in (rect_deck().replace("PHI,9,3,1.0", "PHI,9,3,1.1"),
                 rect_deck().replace(",0.1,0.3", ",0.1,0.4")):
        p.write_text(text)
        d3 = load_deck(str(p))
        a3 = aero_from_deck(d3, build_structure(d3))
        assert not a3.info.cache_hit
    assert len(os.listdir(tmp_path / ".dynresp_cache")) == 3


def test_model_builder_accepts_caero1_decks(tmp_path) -> None:
    from dynresp_py.aero.dlm_aero import DlmAero
    from dynresp_py.model import build

    p = tmp_path / "wing.dat"
    p.write_text(rect_deck())
    m = build(load_deck(str(p)))
    assert isinstance(m.aero, DlmAero)
    assert m.aero.q_matrix(np.array([0.0, 0.3])).shape == (2, 2, 2)


def test_cli_writes_a_qhhfile_the_deck_reads_back(tmp_path) -> None:
    from click.testing import CliRunner

    from dynresp_py.cli import main
    from dynresp_py.model import build

    p = tmp_path / "wing.dat"
    p.write_text(rect_deck())
    out = tmp_path / "qhh.h5"
    r = CliRunner().invoke(main, ["aero", str(p), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "written" in r.output
    tab = tmp_path / "tab.dat"
    tab.write_text("MODE,1,1.0\nMODE,2,2.0\nPHI,1,3,1.0,0.0\nAERO,0,50.0,1.2,1.0,0.0\nQHHFILE,qhh.h5\n")
    m_tab = build(load_deck(str(tab)))
    m_dlm = build(load_deck(str(p)))
    kk = np.array([0.0, 0.05, 0.3])
    np.testing.assert_allclose(m_tab.aero.q_matrix(kk), m_dlm.aero.q_matrix(kk), rtol=1e-12)
    bad = CliRunner().invoke(main, ["aero", str(tmp_path / "missing.dat")])
    assert bad.exit_code == 2


# --------------------------------------------------------------------------- Goland wing (check 3)

GOLAND = {"L": 6.096, "c": 1.8288, "ea": 0.33, "cg": 0.43, "m": 35.72, "I_ea": 8.643, "EI": 9.77e6,
          "GJ": 0.987e6, "rho": 1.225}
_GOLAND_SCRIPT = Path(__file__).resolve().parents[1] / "decks" / "goland" / "make_goland.py"


def goland_modes(nkeep: int = 4, nb: int = 4, nt: int = 4):
    """Normal modes of the Goland cantilever: the Rayleigh-Ritz beam of decks/goland/make_goland.py
    (numpy/scipy only, no solver code). Returns (omega (nkeep,), shape(y) -> (w up, theta nose up)),
    modes mass-normalized."""
    spec = importlib.util.spec_from_file_location("make_goland", _GOLAND_SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.goland_modes(nkeep, nb, nt)


def goland_deck(nspan: int = 8, nchord: int = 4, nstations: int = 13, nkeep: int = 4, sym: int = 1,
                ks: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)) -> str:
    """The Goland wing as a deck: modes, grids on the elastic axis and at the leading and trailing
    edges moving rigidly with the section (z = w - (x - x_ea) theta), one CAERO1, a symmetric mirror
    (the root is a wall), Mach 0."""
    w, shape = goland_modes(nkeep)
    L, c = GOLAND["L"], GOLAND["c"]
    x_ea = GOLAND["ea"] * c
    ys = np.linspace(0.0, L, nstations)
    wz, th = shape(ys)
    lines = [f"MODE,{i + 1},{float(w[i] / (2 * np.pi))!r},1.0" for i in range(nkeep)]
    gid = 0
    for j, y in enumerate(ys):
        for x in (0.0, x_ea, c):
            gid += 1
            lines.append(f"GRID,{gid},,{float(x)!r},{float(y)!r},0.0")
            z = wz[j] - (x - x_ea) * th[j]
            lines.append(f"PHI,{gid},3," + ",".join(repr(float(v)) for v in z))
    lines += [f"SET1,1,1,THRU,{gid}", f"CAERO1,1001,1,0,{nspan},{nchord}",
              f",0.0,0.0,0.0,{c!r},0.0,{L!r},0.0,{c!r}", "SPLINE1,1,1001,,,1"]
    for i0 in range(0, len(ks), 8):
        lines += ["MKAERO1,0.0", "," + ",".join(str(k) for k in ks[i0:i0 + 8])]
    lines += [f"AEROS,0,0,{c!r},,,{sym}", f"AERO,0,100.0,{GOLAND['rho']},{c!r},0.0"]
    return "\n".join(lines) + "\n"


def goland_strip_aero(nkeep: int = 4, nstrip: int = 40):
    """Strip theory (STRIPTH's Theodorsen strips) on the same modes."""
    from dynresp_py.aero.theodorsen import Strip, StripAero

    _, shape = goland_modes(nkeep)
    L, c = GOLAND["L"], GOLAND["c"]
    b = c / 2
    a = (GOLAND["ea"] * c - b) / b
    edges = np.linspace(0.0, L, nstrip + 1)
    wz, th = shape(0.5 * (edges[1:] + edges[:-1]))
    strips = [Strip(b, a, float(edges[i + 1] - edges[i]), ((i + 1, 3), (i + 1, 5))) for i in range(nstrip)]
    rows = [np.vstack([-wz[i], th[i]]) for i in range(nstrip)]   # STRIPTH plunge is positive down
    return StripAero(strips, rows, refc=c)


def test_goland_flutter_dlm_beside_strip_theory() -> None:
    from dynresp_py.aero.dlm_aero import aero_from_deck
    from dynresp_py.solvers.flutter import flutter_analysis

    w, _ = goland_modes(4)
    M, K = np.eye(4), np.diag(w**2)
    V = np.linspace(110.0, 200.0, 19)
    c, rho = GOLAND["c"], GOLAND["rho"]
    strip = flutter_analysis((M, K), goland_strip_aero(4), c, rho, V, method="PK")
    d = loads_deck(goland_deck(8, 4))
    st = build_structure(d)
    np.testing.assert_allclose(np.diag(st.GK), w**2, rtol=1e-12)
    dl = flutter_analysis(st, aero_from_deck(d, st, cache=False), c, rho, V, method="PK")
    vs, vd = strip.flutter_speed, dl.flutter_speed
    print(f"Goland flutter, Mach 0: strip theory {vs:.1f} m/s at "
          f"{2 * np.pi * strip.flutter_frequency:.1f} rad/s;"
          f" doublet lattice (8x4 boxes) {vd:.1f} m/s at {2 * np.pi * dl.flutter_frequency:.1f} rad/s")
    # the beam model and strip theory reproduce Goland's 137.2 m/s, 70.7 rad/s (measured -0.20 %
    # and -0.97 %: the Ritz beam and 40 strips, not the flutter solver, set these differences)
    assert vs == pytest.approx(137.2, rel=6e-3)
    assert 2 * np.pi * strip.flutter_frequency == pytest.approx(70.7, rel=0.02)
    # the 3-D aerodynamics (tip relief, wake downwash) raise the flutter speed; same flutter mechanism
    assert vd > 1.05 * vs
    assert 2 * np.pi * dl.flutter_frequency == pytest.approx(2 * np.pi * strip.flutter_frequency, rel=0.06)


def test_memory_guard_and_version_range(monkeypatch, tmp_path) -> None:
    from click.testing import CliRunner

    from dynresp_py.cli import main
    from dynresp_py.errors import NumericalCheckError

    assert dlm._version_ok("2025.8") and dlm._version_ok("2024.02")
    assert not dlm._version_ok("2026.1") and not dlm._version_ok("2023.04")
    monkeypatch.setenv("DYNRESP_DLM_MAX_GB", "1e-6")
    surf = Surface(1, (0.0, 0.0, 0.0), 1.0, (0.0, 3.0, 0.0), 1.0, uniform_divisions(4), uniform_divisions(2))
    with pytest.raises(NumericalCheckError, match="DYNRESP_DLM_MAX_GB"):
        qhh(rigid_problem(surf, 0.25, np.array([0.0]), refc=1.0))
    p = tmp_path / "wing.dat"
    p.write_text(rect_deck())
    r = CliRunner().invoke(main, ["aero", str(p), "--no-cache"])
    assert r.exit_code == 3
