"""Supersonic piston theory (PISTON, PTHICK): closed forms, an independent flutter eigen-solution,
and the IOM time response against a direct integration.

Independent references written here (no code shared with dynresp_py.aero.piston):

* a flat plate at a steady angle alpha: lift coefficient 4 alpha / M (first order),
  4 alpha / sqrt(M^2 - 1) (Mach-corrected), centre of pressure at mid-chord;
* a double-wedge section with third-order piston theory: the front and rear halves carry the
  pressure factors 1 +- (gamma + 1)/2 M tau + (gamma + 1)/4 M^2 tau^2 (closed-form integrals);
* the typical section with first-order piston theory: quasi-steady, so the aeroelastic system is
  an ordinary second-order system whose state-space eigenvalues give the exact flutter speed
  (brentq on the largest real part);
* the section's time response to the deck's pulse by scipy's solve_ivp on the same state space.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from dynresp_py.deck.deck import load_deck, loads_deck
from dynresp_py.errors import DeckError
from dynresp_py.model import build

ROOT = Path(__file__).resolve().parents[1]
DECKS = ROOT / "decks" / "section_supersonic"

# --- the section (decks/section_supersonic): SI, per 1 m of span ---------------------------
B = 0.5
A_EA = 0.2
MASS = 19.242255003237485
S_AL = 0.9621127501618743
I_AL = 1.154535300194249
K_H = MASS * (2 * np.pi * 4.0) ** 2
K_AL = I_AL * (2 * np.pi * 10.0) ** 2
RHO = 0.04
MACH = 2.0


def section_forces(V: float, rho: float = RHO, mach: float = MACH, b: float = B, a: float = A_EA):
    """(K_aero, C_aero): the generalized forces [P down, M nose-up] = K_aero x + C_aero x' of
    first-order piston theory on a flat plate, x = [h down, alpha nose-up] about x = a b.

    p_up(x) = (4 q / M) (h'/V + alpha + alpha' (x - a b) / V), integrated over -b < x < b."""
    c = 4.0 * 0.5 * rho * V * V / mach
    i1 = -2.0 * a * b * b                           # int (x - a b) dx
    i2 = 2.0 * b ** 3 * (1.0 + 3.0 * a * a) / 3.0   # int (x - a b)^2 dx
    # P = -L = -c [2b (h'/V + alpha) + i1 alpha'/V];  M = -c [i1 (h'/V + alpha) + i2 alpha'/V]
    K = np.array([[0.0, -c * 2 * b], [0.0, -c * i1]])
    C = np.array([[-c * 2 * b / V, -c * i1 / V], [-c * i1 / V, -c * i2 / V]])
    return K, C


def state_matrix(V: float, k_alpha: float = K_AL) -> np.ndarray:
    Mm = np.array([[MASS, S_AL], [S_AL, I_AL]])
    Ka, Ca = section_forces(V)
    K = np.diag([K_H, k_alpha]) - Ka
    C = -Ca
    return np.block([[np.zeros((2, 2)), np.eye(2)],
                     [-np.linalg.solve(Mm, K), -np.linalg.solve(Mm, C)]])


def exact_flutter() -> tuple[float, float]:
    """Flutter speed (m/s) and frequency (Hz) of the quasi-steady state space."""
    def growth(V: float) -> float:
        return float(np.max(np.linalg.eigvals(state_matrix(V)).real))

    vs = np.linspace(300.0, 900.0, 61)
    gs = np.array([growth(v) for v in vs])
    i = int(np.argmax(gs > 0))
    assert i > 0 and gs[i - 1] < 0
    vf = brentq(growth, vs[i - 1], vs[i], xtol=1e-12, rtol=1e-14)
    ev = np.linalg.eigvals(state_matrix(vf))
    return vf, float(abs(ev[np.argmax(ev.real)].imag) / (2 * np.pi))


# --- box level: flat plate ------------------------------------------------------------------


def wing_deck(mach: float = 2.0, piston: str = "PISTON", nchord: int = 4, extra: str = "") -> str:
    """A rectangular wing (chord 1, span 4): mode 1 plunge (up), mode 2 pitch nose-up about x = 0.25."""
    lines = ["MODE,1,1.0", "MODE,2,2.0"]
    gid = 0
    for y in (0.0, 2.0, 4.0):
        for x in (0.0, 0.5, 1.0):
            gid += 1
            lines.append(f"GRID,{gid},,{x},{y},0.0")
            lines.append(f"PHI,{gid},3,1.0,{-(x - 0.25)}")
    lines += [f"SET1,7,1,THRU,{gid}", f"CAERO1,101,1,0,8,{nchord}", ",0.0,0.0,0.0,1.0,0.0,4.0,0.0,1.0",
              "SPLINE1,5,101,,,7", "MKAERO1,0.0", ",0.1,0.3", f"AERO,0,50.0,1.2,1.0,{mach}"]
    if piston:
        lines.append(piston)
    return "\n".join(lines) + "\n" + extra


def test_flat_plate_steady_lift_first_order_and_mach_corrected() -> None:
    area = 4.0
    for mach in (1.6, 2.0, 3.0):
        for card, slope in (("PISTON", 4.0 / mach), ("PISTON,1,YES", 4.0 / np.sqrt(mach ** 2 - 1.0))):
            m = build(loads_deck(wing_deck(mach, card)))
            assert m.aero.k_max is None
            q0 = m.aero.q_matrix(np.array([0.0]))[0]
            # lift (generalized force of the plunge mode, up) per unit alpha and unit q: CL_alpha S
            assert q0[0, 1].real == pytest.approx(slope * area, rel=1e-10)
            # centre of pressure at mid-chord: pitch moment about x = 0.25 is -L (0.5 - 0.25)
            assert q0[1, 1].real == pytest.approx(-0.25 * slope * area, rel=1e-9)
            assert abs(q0[0, 0]) < 1e-12 * slope and abs(q0[1, 0]) < 1e-12 * slope


def test_box_damping_is_analytic_in_k_and_converges_with_the_boxes() -> None:
    """Q(ik) = Q0 + ik Q1 exactly; the pitch damping against its integral -(4/M)(2/REFC) S int (x-.25)^2,
    the midpoint rule's error falling 4x per halving of the box chord."""
    exact = -(4.0 / 2.0) * 2.0 * 4.0 * (0.75 ** 3 + 0.25 ** 3) / 3.0
    errs = []
    for nc in (2, 4, 8):
        aero = build(loads_deck(wing_deck(nchord=nc))).aero
        k = np.array([0.0, 0.37, 5.0, 400.0])
        q = aero.q_matrix(k)
        q1 = (q[1] - q[0]).imag / 0.37
        np.testing.assert_allclose(q - q[0:1], 1j * k[:, None, None] * q1[None], atol=1e-9 * abs(q1).max())
        assert q1[0, 0] == pytest.approx(-(4.0 / 2.0) * 2.0 * 4.0, rel=1e-10)   # plunge: -(4/M)(2/REFC) S
        errs.append(abs(q1[1, 1] - exact))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.02)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.02)


def test_box_model_needs_no_table_and_warns_below_mach_1_5() -> None:
    from dynresp_py.aero.base import aero_warnings

    assert aero_warnings(build(loads_deck(wing_deck(2.0))).aero) == []
    w = aero_warnings(build(loads_deck(wing_deck(1.3))).aero)
    assert any("1.5" in x for x in w)


# --- third order: the double wedge ------------------------------------------------------------

THICK = "AEFACT,30,0.0,50.0,100.0\nAEFACT,31,0.0,{t},0.0\n"


def wedge_factors(mach: float, tau: float, gamma: float = 1.4) -> tuple[float, float]:
    """Pressure factors of the front (slope +tau) and rear (-tau) halves of a double wedge."""
    f = [1.0 + 0.5 * (gamma + 1) * mach * s + 0.25 * (gamma + 1) * (mach * s) ** 2 for s in (tau, -tau)]
    return f[0], f[1]


def test_third_order_double_wedge_strip_closed_form() -> None:
    from dynresp_py.aero.piston import Thickness, strip_matrices

    b, a, mach, tmax = 0.5, -0.2, 3.0, 0.02       # half-thickness 2 % chord at mid-chord
    tau = tmax / 0.5
    ff, fa = wedge_factors(mach, tau)
    th = Thickness(np.array([0.0, 0.5, 1.0]), np.array([0.0, tmax, 0.0]), np.array([0.0, tmax, 0.0]))
    A0, A1 = strip_matrices(b, a, 1.0, mach, order=3, thickness=th)
    c = 4.0 / mach
    # steady: L/(q alpha) = c b (F_f + F_r); M/(q alpha) = -c [F_f int_{-b}^0 (x-ab) + F_r int_0^b (x-ab)]
    lift = c * b * (ff + fa)
    mom = -c * (ff * (-b * b / 2 - a * b * b) + fa * (b * b / 2 - a * b * b))
    assert A0[0, 1] == pytest.approx(-lift, rel=1e-12)
    assert A0[1, 1] == pytest.approx(mom, rel=1e-12)
    # damping of pitch: -c (1/b) int F (x - ab)^2 (A1 per k_s = omega b / V)
    i_f = ((0.0 - a * b) ** 3 - (-b - a * b) ** 3) / 3.0
    i_r = ((b - a * b) ** 3 - (0.0 - a * b) ** 3) / 3.0
    assert A1[1, 1] == pytest.approx(-c * (ff * i_f + fa * i_r) / b, rel=1e-12)
    # thickness raises the lift slope by (gamma + 1)/4 M^2 tau^2 and moves the centre of pressure forward
    assert lift / (2 * b * c) == pytest.approx(1.0 + 0.6 * (mach * tau) ** 2, rel=1e-12)
    A0_flat, _ = strip_matrices(b, a, 1.0, mach, order=1)
    assert A0[1, 1] / A0[0, 1] < A0_flat[1, 1] / A0_flat[0, 1]


def test_third_order_double_wedge_boxes_closed_form() -> None:
    mach, tmax = 3.0, 0.02
    ff, fa = wedge_factors(mach, tmax / 0.5)
    text = wing_deck(mach, "PISTON,3", nchord=4, extra=THICK.format(t=100 * tmax) + "PTHICK,101,30,31\n")
    q0 = build(loads_deck(text)).aero.q_matrix(np.array([0.0]))[0].real
    area = 4.0
    assert q0[0, 1] == pytest.approx((4.0 / mach) * area * 0.5 * (ff + fa), rel=1e-10)
    # pitch moment about x = 0.25: front half's load at x = 0.25, rear half's at x = 0.75
    mom = -(4.0 / mach) * area * 0.5 * (ff * 0.0 + fa * 0.5)
    assert q0[1, 1] == pytest.approx(mom, rel=1e-9)


def test_third_order_warnings_and_first_order_ignores_thickness() -> None:
    from dynresp_py.aero.base import aero_warnings

    thick = THICK.format(t=10.0) + "PTHICK,101,30,31\n"      # 10 % half-thickness: M t' = 0.6 at M 3
    w = aero_warnings(build(loads_deck(wing_deck(3.0, "PISTON,3", extra=thick))).aero)
    assert any("M |t'|" in x for x in w)
    m1 = build(loads_deck(wing_deck(3.0, "PISTON,1", extra=thick)))
    assert any("ignored" in x for x in aero_warnings(m1.aero))
    flat = build(loads_deck(wing_deck(3.0, "PISTON,1"))).aero
    np.testing.assert_array_equal(m1.aero.q0, flat.q0)


@pytest.mark.parametrize("edit, match", [
    (("PISTON\n", ""), "AERO MACH = 2"),                                  # DLM above M = 1
    (("AERO,0,50.0,1.2,1.0,2.0", "AERO,0,50.0,1.2,1.0,0.9"), "AERO MACH > 1"),
    (("PTHICK,101,30,31", "PTHICK,102,30,31"), "CAERO1 102 does not exist"),
    (("AEFACT,30,0.0,50.0,100.0", "AEFACT,30,0.0,50.0,90.0"), "0.0 to 100.0"),
    (("AEFACT,31,0.0,2.0,0.0", "AEFACT,31,0.0,2.0"), "2 half-thicknesses for 3"),
    (("PTHICK,101,30,31", "PTHICK,101,30,33"), "AEFACT 33 does not exist"),
    (("PISTON\n", "PISTON,2\n"), "ORDER"),
])
def test_bad_input_names_the_card(edit: tuple[str, str], match: str) -> None:
    text = wing_deck(2.0, "PISTON", extra=THICK.format(t=2.0) + "PTHICK,101,30,31\n").replace(*edit)
    with pytest.raises(DeckError, match=match):
        build(loads_deck(text))


def test_supersonic_mkaero1_mach_is_refused_for_the_doublet_lattice() -> None:
    text = wing_deck(0.0, "").replace("MKAERO1,0.0", "MKAERO1,1.2")
    with pytest.raises(DeckError, match="MKAERO1 Mach 1.2") as e:
        build(loads_deck(text))
    assert "PISTON" in str(e.value)


# --- the typical section: flutter and the IOM response -------------------------------------


def test_section_flutter_matches_the_state_space_eigenvalues() -> None:
    from dynresp_py.solvers.flutter import flutter

    vf, ff = exact_flutter()
    for method in ("PK", "G", "K"):
        res = flutter(str(DECKS / "flutter_piston.dat"), overrides={"FLUTTER.1.METHOD": method})
        v, f, _ = res.crossings[0]
        # two solutions of the same equations: the solver's convergence (EPS 1e-6 on k, bracket 1e-6)
        assert v == pytest.approx(vf, rel=3e-7), method
        assert f == pytest.approx(ff, rel=3e-7), method
    assert vf == pytest.approx(606.9, abs=0.05) and ff == pytest.approx(6.773, abs=5e-4)   # the deck's comment


def _pulse(t: np.ndarray | float, scale: float = 100.0, t2: float = 0.074) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return np.where((t >= 0) & (t <= t2), scale * 0.5 * (1 - np.cos(2 * np.pi * t / t2)), 0.0)


def _direct_pitch(V: float, time: np.ndarray) -> np.ndarray:
    """The pitch alpha(t) of the physical section (pitch spring K_alpha) after the deck's pulse."""
    A = state_matrix(V)
    Mm = np.array([[MASS, S_AL], [S_AL, I_AL]])
    fcol = np.linalg.solve(Mm, np.array([0.0, 1.0]))

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        dz = A @ z
        dz[2:] += fcol * float(_pulse(t))
        return dz

    sol = solve_ivp(rhs, (0.0, float(time[-1])), np.zeros(4), t_eval=time, rtol=1e-11, atol=1e-14,
                    method="DOP853", max_step=0.005)
    return sol.y[1]


# nRMS of TH over t < 2.5 s at DT = 1 ms, measured 2.52e-3 (0.972 U_F) and 5.77e-3 (1.03 U_F), 4.0x below
# DT = 2 ms in both; the limits are ~3x the measured errors
ERR_FINE = {"decaying": 7.5e-3, "divergent": 1.7e-2}


@pytest.mark.parametrize("factor, status", [(0.972, "decaying"), (1.03, "divergent")])
def test_iom_run_decays_below_and_grows_above_the_flutter_speed(factor: float, status: str) -> None:
    from dynresp_py import run

    vf, _ = exact_flutter()
    V = round(factor * vf, 3)
    errs = []
    for dt in (0.002, 0.001):
        res = run(str(DECKS / "piston_linear.dat"), overrides={"AERO.V": V, "TIMEF.1.DT": dt})
        assert res.status == status
        zone = res.time < 2.5
        ref = _direct_pitch(V, res.time[zone])
        th = res.signals["TH"][zone]
        errs.append(float(np.sqrt(np.mean((th - ref) ** 2)) / np.sqrt(np.mean(ref ** 2))))
    # the IOM's discretization error falls with DT (second order: ~4x); the finer run within 3x of it
    assert errs[1] < 0.35 * errs[0], errs
    assert errs[1] < ERR_FINE[status], errs


def test_deck_files_exist_and_parse() -> None:
    for name in ("flutter_piston.dat", "piston_linear.dat"):
        d = load_deck(str(DECKS / name))
        assert d.one("PISTON") is not None
    assert os.path.exists(DECKS / "piston_model.inc")


def test_flap_strip_closed_form() -> None:
    """A trailing-edge flap (hinge c b) at a steady unit deflection: lift (4/M) b (1 - c) on the flap,
    hinge moment -(4/M) b^2 (1 - c)^2 / 2, pitch moment -(4/M) [(b - ab)^2 - (cb - ab)^2] / 2."""
    from dynresp_py.aero.piston import strip_matrices

    b, a, c, mach = 0.07, -0.2, 0.5, 2.5
    A0, A1 = strip_matrices(b, a, 1.0, mach, hinge=c)
    k4 = 4.0 / mach
    assert A0[0, 2] == pytest.approx(-k4 * b * (1 - c), rel=1e-12)
    assert A0[2, 2] == pytest.approx(-k4 * b * b * (1 - c) ** 2 / 2, rel=1e-12)
    assert A0[1, 2] == pytest.approx(-k4 * ((b - a * b) ** 2 - (c * b - a * b) ** 2) / 2, rel=1e-12)
    # flap damping: -(4/M)(1/b) int_{cb}^{b} (x - cb)^2 dx;  the 2-DOF block is the flat plate's
    assert A1[2, 2] == pytest.approx(-k4 * (b - c * b) ** 3 / 3 / b, rel=1e-12)
    B0, B1 = strip_matrices(b, a, 1.0, mach)
    np.testing.assert_allclose(A0[:2, :2], B0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(A1[:2, :2], B1, rtol=1e-12, atol=1e-15)


def test_section_deck_strip_forces_equal_the_written_out_ones() -> None:
    """The deck's Q(ik) = Q0 + ik Q1 against the physical forces of section_forces: q Q0 = K_aero and
    q REFC/(2V) Q1 = C_aero (k = omega REFC / (2 V))."""
    m = build(load_deck(str(DECKS / "flutter_piston.dat")))
    V, q, refc = m.velocity, m.q, m.refc
    Q = m.aero.q_matrix(np.array([0.0, 1.0]))
    K, C = section_forces(V)
    np.testing.assert_allclose(q * Q[0].real, K, rtol=1e-12, atol=1e-9 * abs(K).max())
    np.testing.assert_allclose(q * refc / (2 * V) * (Q[1] - Q[0]).imag, C, rtol=1e-12, atol=1e-9 * abs(C).max())


@pytest.mark.parametrize("command", ["flutter", "aero"])
def test_cli_refuses_the_doublet_lattice_above_mach_1(tmp_path: Path, command: str) -> None:
    """Exit status 2, one message naming the file, the AERO line and field, no traceback, no output."""
    from click.testing import CliRunner

    from dynresp_py.cli import main

    deck = tmp_path / "wing.dat"
    deck.write_text(wing_deck(2.0, "") + "FLUTTER,1,PK,10\nFLFACT,10,100.0,200.0\n")
    line = 1 + wing_deck(2.0, "").splitlines().index("AERO,0,50.0,1.2,1.0,2.0")
    out = tmp_path / "out.h5"
    res = CliRunner().invoke(main, [command, str(deck), "-o", str(out)])
    assert res.exit_code == 2, res.output
    msg = res.output
    assert "Traceback" not in msg and "wing.dat" in msg and f":{line}" in msg and "MACH" in msg
    assert "PISTON" in msg and not out.exists()


def test_strip_thickness_through_the_deck_matches_the_double_wedge() -> None:
    """PTHICK ... KIND STRIPTH on the section's strip, PISTON ORDER 3 at Mach 3: the lift and moment
    per unit alpha of the deck's Q0 against the double-wedge closed form (a = +0.2, b = 0.5)."""
    mach, tmax = 3.0, 0.02
    text = (DECKS / "flutter_piston.dat").read_text()
    text = text.replace("AERO, 0, 600.0, 0.04, 1.0, 2.0", f"AERO, 0, 600.0, 0.04, 1.0, {mach}")
    text = text.replace("PISTON, 1\n", "PISTON, 3\n" + THICK.format(t=100 * tmax)
                        + "PTHICK, 1, 30, 31, , STRIPTH\n")
    q0 = build(loads_deck(text)).aero.q_matrix(np.array([0.0]))[0].real
    ff, fa = wedge_factors(mach, tmax / 0.5)
    c = 4.0 / mach
    lift = c * B * (ff + fa)
    mom = -c * (ff * (-B * B / 2 - A_EA * B * B) + fa * (B * B / 2 - A_EA * B * B))
    assert q0[0, 1] == pytest.approx(-lift, rel=1e-12)
    assert q0[1, 1] == pytest.approx(mom, rel=1e-12)
