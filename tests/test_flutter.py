"""Linear flutter (p-k, g and K methods) against independent references.

* Hodges & Pierce's typical section (a = -1/5, x_theta = 0.1, mu = 20, r^2 = 6/25, sigma = 2/5):
  with Jones' C(k) tabulated, U_F = 2.170 b w_theta at 0.6443 w_theta (the textbook's value);
  with Theodorsen's exact C(k) (STRIPTH), 2.184 b w_theta at 0.649 w_theta.
* The exact state-space model of the same section with Jones' two lag states, written here
  without any solver code: its flutter speed is where an eigenvalue crosses the imaginary axis.
* The flutter determinant of the same section with Theodorsen's exact C(k) (Hankel functions),
  solved here for (V, omega) by fsolve without any solver code: U_F = 2.183915 b w_theta at
  0.6489835 w_theta (the 2.184 / 0.649 above, to more digits).
* Closed forms: the static divergence q_D = K_alpha / (4 pi b^2 (a + 1/2)); uncoupled modes
  with quasi-steady aerodynamics (a root that crosses another's frequency must keep its identity).
"""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import brentq, fsolve
from scipy.special import hankel2

from dynresp_py.aero.qtable import TabulatedAero
from dynresp_py.aero.theodorsen import Strip, StripAero
from dynresp_py.errors import DeckError
from dynresp_py.solvers.flutter import flutter, flutter_analysis

HERE = os.path.dirname(os.path.abspath(__file__))
DECKS = os.path.join(os.path.dirname(HERE), "decks", "section")

# --- the typical section, made dimensional (b = 0.5 m, rho = 1.225, f_theta = 10 Hz) -------------

B, RHO, F_TH = 0.5, 1.225, 10.0
W_TH = 2 * np.pi * F_TH
JONES = ((0.165, 0.0455), (0.335, 0.3))


def section(a=-0.2, x_theta=0.1, mu=20.0, r2=0.24, sigma=0.4):
    m = mu * np.pi * RHO * B * B
    M = np.array([[m, m * B * x_theta], [m * B * x_theta, m * B * B * r2]])
    K = np.diag([m * (sigma * W_TH) ** 2, m * B * B * r2 * W_TH**2])
    return M, K


def jones_table(a=-0.2, kmax=3.0, dk=0.005):
    """Q(ik) for [h down, alpha nose-up] with Jones' C(k), from the classical lift and moment
    (typed here, not the solver's strip code); k = omega b / V (REFC = 2b)."""
    k = np.arange(0.0, kmax + 1e-12, dk)
    s = 1j * k
    C = 1 - sum(A * s / (s + beta) for A, beta in JONES)
    b = B
    w = k / b   # V = 1, rho = 1
    sd, s2 = 1j * w, -(w**2)
    wh, wa = sd, 1.0 + b * (0.5 - a) * sd
    L_h = np.pi * b**2 * s2 + 2 * np.pi * b * C * wh
    L_a = np.pi * b**2 * (sd - b * a * s2) + 2 * np.pi * b * C * wa
    M_h = np.pi * b**3 * a * s2 + 2 * np.pi * b**2 * (a + 0.5) * C * wh
    M_a = np.pi * b**2 * (-b * (0.5 - a) * sd - b**2 * (1 / 8 + a * a) * s2) + 2 * np.pi * b**2 * (a + 0.5) * C * wa
    q = 2.0 * np.array([[-L_h, -L_a], [M_h, M_a]]).transpose(2, 0, 1)
    return TabulatedAero(k, q)


def strip_aero(a=-0.2):
    return StripAero([Strip(B, a, 1.0, ((1, 3), (1, 5)))], [np.eye(2)], 2 * B)


def state_space_flutter(a=-0.2, x_theta=0.1, mu=20.0, r2=0.24, sigma=0.4):
    """Flutter speed and frequency of the exact 6-state model (Jones lags), by brentq on the
    largest real part among the oscillatory eigenvalues. No solver code."""
    M, K = section(a, x_theta, mu, r2, sigma)
    b, rho = B, RHO
    Ma = np.pi * rho * b**2 * np.array([[1.0, -b * a], [-b * a, b**2 * (1 / 8 + a * a)]])
    Mt_inv = np.linalg.inv(M + Ma)

    def A_of(V):
        # y = [h, al, hd, ald, x1, x2]; w = hd + V al + b(1/2 - a) ald; Gam = w/2 + sum A_j beta_j V/b x_j
        wrow = np.array([0, V, 1, b * (0.5 - a), 0, 0], float)
        grow = 0.5 * wrow + np.array([0, 0, 0, 0, JONES[0][0] * JONES[0][1] * V / b,
                                      JONES[1][0] * JONES[1][1] * V / b])
        # forces on [h, al]: -L_rest, M_rest (accelerations already moved to the left side)
        fh = -np.pi * rho * b**2 * V * np.array([0, 0, 0, 1, 0, 0]) - 2 * np.pi * rho * V * b * grow
        fa = -np.pi * rho * b**2 * V * b * (0.5 - a) * np.array([0, 0, 0, 1, 0, 0]) \
            + 2 * np.pi * rho * V * b**2 * (a + 0.5) * grow
        F = np.vstack([fh, fa])
        F[:, :2] -= K
        A = np.zeros((6, 6))
        A[0, 2] = A[1, 3] = 1.0
        A[2:4] = Mt_inv @ F
        for j, (_, beta) in enumerate(JONES):
            A[4 + j] = wrow
            A[4 + j, 4 + j] -= beta * V / b
        return A

    def growth(V):
        lam = np.linalg.eigvals(A_of(V))
        lam = lam[np.abs(lam.imag) > 1.0]
        return lam.real.max()

    VF = brentq(growth, 40.0, 80.0, xtol=1e-10)
    lam = np.linalg.eigvals(A_of(VF))
    lam = lam[np.abs(lam.imag) > 1.0]
    return VF, abs(lam[np.argmax(lam.real)].imag)


def theodorsen_flutter_exact(a=-0.2):
    """Flutter speed (m/s) and circular frequency (rad/s) of the section with Theodorsen's exact
    C(k) = H1(k) / (H1(k) + i H0(k)) (second kind): the real root (V, omega) of
    det(-omega^2 M + K - q Q(i k)) = 0, k = omega b / V, with Q the classical lift and moment typed
    here (as in :func:`jones_table`). No solver code."""
    M, K = section(a)
    b = B

    def Q(k):
        C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
        w = k / b   # V = 1, rho = 1
        sd, s2 = 1j * w, -(w**2)
        wh, wa = sd, 1.0 + b * (0.5 - a) * sd
        L_h = np.pi * b**2 * s2 + 2 * np.pi * b * C * wh
        L_a = np.pi * b**2 * (sd - b * a * s2) + 2 * np.pi * b * C * wa
        M_h = np.pi * b**3 * a * s2 + 2 * np.pi * b**2 * (a + 0.5) * C * wh
        M_a = np.pi * b**2 * (-b * (0.5 - a) * sd - b**2 * (1 / 8 + a * a) * s2) \
            + 2 * np.pi * b**2 * (a + 0.5) * C * wa
        return 2.0 * np.array([[-L_h, -L_a], [M_h, M_a]])

    def residual(x):
        V, w = x
        d = np.linalg.det(-w**2 * M + K - 0.5 * RHO * V**2 * Q(w * b / V)) / np.linalg.det(K)
        return [d.real, d.imag]

    (V, w), info, ok, msg = fsolve(residual, [2.18 * B * W_TH, 0.65 * W_TH], xtol=1e-13, full_output=True)
    assert ok == 1 and np.max(np.abs(residual([V, w]))) < 1e-12, msg
    return V, w


def _nd(res):
    """Flutter speed / (b w_theta) and frequency / w_theta of the first crossing."""
    v, f, _ = res.crossings[0]
    return v / (B * W_TH), 2 * np.pi * f / W_TH


V_GRID = np.linspace(20.0, 100.0, 41)
# Agreement with the exact flutter determinant (fsolve, xtol 1e-13): the two solve the same
# equations, so they agree to their convergence tolerances: the roots' EPS (set to 1e-9 in these
# tests; the default 1e-6 would justify only 3e-6), the crossing's bracket (1e-8 of V, p-k and g;
# 1e-9, K) and the reference's xtol, times 3. Measured with EPS 1e-9: <= 7.3e-10 (speed and frequency).
EPS = 1e-9
EXACT_REL = 3.0 * (EPS + 1e-8 + 1e-13)


# --- the textbook values ----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["PK", "G", "K"])
def test_section_jones_table_textbook_point(method):
    M, K = section()
    res = flutter_analysis((M, K), jones_table(), 2 * B, RHO, V_GRID, method=method)
    u, w = _nd(res)
    # measured 1.6e-4 and 5.1e-5 from the textbook's 4 digits (their rounding: 2.3e-4, 7.8e-5)
    assert u == pytest.approx(2.170, rel=5e-4)
    assert w == pytest.approx(0.6443, rel=2e-4)
    assert res.crossings.shape == (1, 3) and res.crossings[0, 2] == 2   # the pitch root flutters


@pytest.mark.parametrize("method", ["PK", "G", "K"])
def test_section_exact_theodorsen_strip_textbook_point(method):
    M, K = section()
    res = flutter_analysis((M, K), strip_aero(), 2 * B, RHO, V_GRID, method=method, eps=EPS)
    VF, wF = theodorsen_flutter_exact()
    v, f, _ = res.crossings[0]
    # against the exact flutter determinant, to the tolerances of both (EXACT_REL above)
    assert v == pytest.approx(VF, rel=EXACT_REL)
    assert 2 * np.pi * f == pytest.approx(wF, rel=EXACT_REL)
    # and the rounded values quoted in the docstring are that root's
    assert VF / (B * W_TH) == pytest.approx(2.184, abs=5e-4)
    assert wF / W_TH == pytest.approx(0.649, abs=5e-4)


def test_against_independent_state_space_model():
    """p-k and g on the (finely) tabulated Jones Q against the exact lag-state eigenvalues. At the
    crossing both equations are exact, so only the table's linear interpolation separates them."""
    VF, wF = state_space_flutter()
    assert VF / (B * W_TH) == pytest.approx(2.170, rel=5e-4)   # the reference itself is the textbook's (1.7e-4)
    M, K = section()
    # measured |v/VF - 1| = 3.45e-5, 3.77e-6 and |f/fF - 1| = 5.3e-6, 6.8e-7 (both methods)
    for dk, tol, ftol in ((0.02, 1e-4, 2e-5), (0.005, 1.2e-5, 2.5e-6)):
        tab = jones_table(dk=dk)
        for method in ("PK", "G"):
            res = flutter_analysis((M, K), tab, 2 * B, RHO, V_GRID, method=method)
            v, f, _ = res.crossings[0]
            assert abs(v / VF - 1) < tol, (method, dk, v, VF)
            assert abs(2 * np.pi * f / wF - 1) < ftol, (method, dk, f, wF)
    # and the error falls with the table spacing (convergence, not coincidence)
    errs = [abs(flutter_analysis((M, K), jones_table(dk=dk), 2 * B, RHO, V_GRID).crossings[0, 0] / VF - 1)
            for dk in (0.04, 0.01)]
    assert errs[1] < 0.25 * errs[0]


@pytest.mark.parametrize("method", ["PK", "G"])
def test_crossing_does_not_depend_on_velocity_grid(method):
    M, K = section()
    aero = strip_aero()
    coarse = flutter_analysis((M, K), aero, 2 * B, RHO, np.array([40.0, 60.0, 80.0, 100.0]), method=method)
    fine = flutter_analysis((M, K), aero, 2 * B, RHO, np.linspace(20.0, 100.0, 161), method=method)
    np.testing.assert_allclose(coarse.crossings, fine.crossings, rtol=1e-6)
    # the damping curve itself is the same where the grids share points
    i = np.searchsorted(fine.velocity, coarse.velocity)
    np.testing.assert_allclose(coarse.damping, fine.damping[i], atol=1e-6)


def test_methods_agree_with_each_other_at_crossing():
    M, K = section()
    aero = strip_aero()
    pts = [flutter_analysis((M, K), aero, 2 * B, RHO, V_GRID, method=m).crossings[0] for m in ("PK", "G", "K")]
    for p in pts[1:]:
        np.testing.assert_allclose(p[:2], pts[0][:2], rtol=1e-5)


# --- edge cases --------------------------------------------------------------------------------------


def test_no_crossing_in_range_is_reported_plainly():
    M, K = section()
    res = flutter_analysis((M, K), strip_aero(), 2 * B, RHO, np.linspace(20.0, 60.0, 9))
    assert res.crossings.shape == (0, 3) and res.flutter_speed is None
    assert res.divergences.shape == (0, 2)
    text = res.summary_text()
    assert "No flutter crossing between V = 20 and 60" in text
    assert np.all(res.damping < 0) and np.all(res.converged)


@pytest.mark.parametrize("method", ["PK", "G", "K"])
def test_divergence_of_aft_elastic_axis_matches_closed_form(method):
    """Elastic axis far aft (a = 0.4, c.g. ahead of it): static divergence, before flutter, at
    q_D = K_alpha / (4 pi b^2 (a + 1/2)), reported on the root whose frequency goes to zero."""
    a = 0.4
    M, K = section(a=a, x_theta=-0.1)
    qD = K[1, 1] / (4 * np.pi * B**2 * (a + 0.5))
    VD = np.sqrt(2 * qD / RHO)
    V = np.linspace(10.0, 1.5 * VD, 31)
    res = flutter_analysis((M, K), strip_aero(a), 2 * B, RHO, V, method=method)
    assert res.divergences.shape[0] == 1
    assert res.divergences[0, 0] == pytest.approx(VD, rel=1e-9)
    assert res.flutter_speed > VD
    assert res.divergences[0, 1] == 1
    assert "Divergence" in res.summary_text()
    if method == "PK":
        # that root's frequency has gone to zero, with positive damping, beyond V_D
        beyond = res.velocity > VD * 1.01
        assert np.all(res.frequency[beyond, 0] == 0.0)
        assert np.all(res.damping[beyond, 0] > 0)
        assert np.all(res.damping[res.velocity < VD * 0.97] < 0)


@pytest.mark.parametrize("method", ["PK", "G"])
def test_root_keeps_its_identity_through_a_frequency_crossing(method):
    """Two uncoupled modes with quasi-steady aerodynamics (Q = Q0 + ik Q1, for which p-k and g are exact):
    one stiffens, the other softens, their frequencies cross. Tracking by eigenvector correlation
    must keep each root on its own mode; ordering by frequency would swap them."""
    M = np.diag([1.0, 2.0])
    w1, w2 = 2 * np.pi * 3.0, 2 * np.pi * 4.0
    K = np.diag([w1**2, 2 * w2**2])
    a1, a2, d1, d2 = -0.02, 0.03, 0.004, 0.006          # Q11 stiffens, Q22 softens
    k = np.linspace(0, 5, 101)
    Q = np.zeros((len(k), 2, 2), complex)
    Q[:, 0, 0] = a1 - 1j * k * d1
    Q[:, 1, 1] = a2 - 1j * k * d2
    aero = TabulatedAero(k, Q)
    refc, rho = 1.0, 1.0
    V = np.linspace(5.0, 200.0, 40)
    Cv = np.diag([0.3, 0.5])                             # viscous damping GC is included
    res = flutter_analysis((M, K, Cv), aero, refc, rho, V, method=method)
    q = 0.5 * rho * V**2
    L = refc / 2

    def roots(m, kk, cc, aa, dd):
        bb = cc + q * dd * L / V            # damping from -q i k d = -q d (L/V) p
        ke = kk - q * aa
        return -bb / (2 * m) + 1j * np.sqrt(ke / m - (bb / (2 * m)) ** 2 + 0j)

    p1 = roots(1.0, K[0, 0], Cv[0, 0], a1, d1)
    p2 = roots(2.0, K[1, 1], Cv[1, 1], a2, d2)
    assert np.any(p1.imag > p2.imag) and np.any(p1.imag < p2.imag)    # the frequencies do cross
    np.testing.assert_allclose(res.eigenvalue[:, 0], p1, rtol=1e-7)
    np.testing.assert_allclose(res.eigenvalue[:, 1], p2, rtol=1e-7)
    assert np.all(np.abs(res.vectors[:, 0, 0]) > 0.999)


def test_root_that_becomes_non_oscillatory_stays_tracked():
    """The section's plunge root goes to zero frequency after flutter (p-k), then grows through
    zero at the divergence speed. It stays root 1; the flutter root stays root 2; no eigenvalue is
    taken twice at any velocity."""
    M, K = section()
    res = flutter_analysis((M, K), strip_aero(), 2 * B, RHO, V_GRID)
    assert res.frequency[0, 0] < res.frequency[0, 1]
    assert np.all(res.frequency[-8:, 0] == 0.0) and np.all(res.frequency[:, 1] > 5.0)
    qD = K[1, 1] / (4 * np.pi * B**2 * (-0.2 + 0.5))
    assert res.divergences[0, 0] == pytest.approx(np.sqrt(2 * qD / RHO), rel=1e-9)
    for i in range(len(res.velocity)):
        p = res.eigenvalue[i]
        assert abs(p[0] - p[1]) > 1e-3 * abs(p).max()
    assert np.all(res.converged)


def _many_sections(nsec=10, seed=1):
    """nsec independent typical sections (20 modes), mixed by an orthogonal change of
    coordinates so every matrix is full; the exact answer is each section's own flutter point."""
    rng = np.random.default_rng(seed)
    Ms, Ks, strips, rows, params = [], [], [], [], []
    n = 2 * nsec
    for s in range(nsec):
        p = dict(a=rng.uniform(-0.35, -0.1), x_theta=rng.uniform(0.05, 0.2), mu=rng.uniform(15, 40),
                 r2=0.24, sigma=rng.uniform(0.3, 0.5))
        M, K = section(**p)
        Ms.append(M)
        Ks.append(K * rng.uniform(0.8, 1.6) ** 2)
        phi = np.zeros((2, n))
        phi[0, 2 * s], phi[1, 2 * s + 1] = 1.0, 1.0
        strips.append(Strip(B, p["a"], 1.0, ((s + 1, 3), (s + 1, 5))))
        rows.append(phi)
        params.append(p)
    from scipy.linalg import block_diag
    T, _ = np.linalg.qr(rng.normal(size=(n, n)))
    M = T.T @ block_diag(*Ms) @ T
    K = T.T @ block_diag(*Ks) @ T
    aero = StripAero(strips, [r @ T for r in rows], 2 * B)
    return M, K, aero, Ms, Ks, params


def test_twenty_coupled_modes_find_every_sections_flutter_point():
    M, K, aero, Ms, Ks, params = _many_sections()
    V = np.linspace(20.0, 200.0, 60)
    res = flutter_analysis((M, K), aero, 2 * B, RHO, V)
    expect = []
    for s in range(len(Ms)):
        one = flutter_analysis((Ms[s], Ks[s]), strip_aero(params[s]["a"]), 2 * B, RHO, V)
        expect.extend(one.crossings[:, :2].tolist())
    expect = np.array(sorted(expect))
    assert len(expect) >= 5
    np.testing.assert_allclose(res.crossings[:, :2], expect, rtol=1e-6)
    assert np.all(res.converged)
    # no eigenvalue taken twice
    for i in range(len(V)):
        p = np.sort_complex(res.eigenvalue[i])
        assert np.all(np.abs(np.diff(p)) > 1e-8 * np.abs(p).max())


def _flap_section(f_beta):
    """The section with a trailing-edge flap (hinge c = 0.5, I_beta = I_alpha / 100, no flap
    unbalance) on a hinge spring of frequency f_beta: [h, alpha, beta]."""
    M2, K2 = section()
    Ib = 0.01 * M2[1, 1]
    M = np.zeros((3, 3))
    M[:2, :2] = M2
    M[2, 2] = M[1, 2] = M[2, 1] = Ib
    K = np.zeros((3, 3))
    K[:2, :2] = K2
    K[2, 2] = Ib * (2 * np.pi * f_beta) ** 2
    return M, K


def test_flap_locked_by_a_stiff_hinge_recovers_the_two_dof_flutter_point():
    """A flap on an ever stiffer hinge spring: the 3-DOF flutter point tends to the 2-DOF one,
    the gap falling like 1/f_beta^2 (the flap's quasi-static compliance)."""
    M2, K2 = section()
    ref = flutter_analysis((M2, K2), strip_aero(), 2 * B, RHO, V_GRID).crossings[0, 0]
    aero = StripAero([Strip(B, -0.2, 1.0, ((1, 3), (1, 5), (2, 5)), 0.5)], [np.eye(3)], 2 * B)
    gaps = []
    for fb in (50.0, 100.0, 200.0):
        res = flutter_analysis(_flap_section(fb), aero, 2 * B, RHO, V_GRID)
        gaps.append(abs(res.crossings[0, 0] / ref - 1))
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-3
    assert 3.0 < gaps[0] / gaps[1] < 5.0 and 3.0 < gaps[1] / gaps[2] < 5.0


def test_table_range_is_reported():
    """Below about 10 m/s the pitch root's k = omega b / V leaves the Jones table (k <= 3)."""
    M, K = section()
    res = flutter_analysis((M, K), jones_table(), 2 * B, RHO, [5.0, 20.0, 40.0])
    assert any("goes up to k = 3" in w for w in res.warnings)
    res = flutter_analysis((M, K), jones_table(), 2 * B, RHO, [20.0, 40.0])
    assert not res.warnings


def test_bad_arguments():
    M, K = section()
    with pytest.raises(ValueError):
        flutter_analysis((M, K), strip_aero(), 2 * B, RHO, [0.0, 10.0])
    with pytest.raises(ValueError):
        flutter_analysis((M, K), strip_aero(), 2 * B, RHO, [10.0], method="PKNL")
    with pytest.raises(ValueError):
        flutter_analysis((M, K), strip_aero(), 2 * B, RHO, [10.0], nvalue=3)
    r = flutter_analysis((M, K), strip_aero(), 2 * B, RHO, [10.0, 20.0], nvalue=1)
    assert r.damping.shape == (2, 1)


# --- deck level --------------------------------------------------------------------------------------


def _section_deck(tmp_path, method="PK", flfact="FLFACT,10,40.0,THRU,100.0,31", extra=""):
    M, K = section()
    m, S, Ia = M[0, 0], M[0, 1], M[1, 1]
    text = f"""$ typical section in physical coordinates (mode 1 = h down, mode 2 = alpha nose-up)
MODE,1,{float(np.sqrt(K[0, 0] / m) / (2 * np.pi))!r},{float(m)!r}
MODE,2,{F_TH!r},{float(Ia)!r}
GMASS,1,2,{float(S)!r}
PHI,1,3,1.0,0.0
PHI,1,5,0.0,1.0
AERO,0,60.0,{RHO},{2 * B},0.0
STRIPTH,1,{B},-0.2,1.0,1,3,1,5
FLUTTER,1,{method},10
{flfact}
{extra}
"""
    p = tmp_path / "sec.dat"
    p.write_text(text)
    return str(p)


def test_deck_stripth_flutter_and_overrides(tmp_path):
    path = _section_deck(tmp_path)
    res = flutter(path, overrides={"FLUTTER.1.EPS": EPS})
    VF, wF = theodorsen_flutter_exact()
    v, f, _ = res.crossings[0]   # the exact root, to the tolerances of both (EXACT_REL)
    assert v == pytest.approx(VF, rel=EXACT_REL) and 2 * np.pi * f == pytest.approx(wF, rel=EXACT_REL)
    assert len(res.velocity) == 31 and res.velocity[0] == 40.0 and res.velocity[-1] == 100.0
    g = flutter(path, overrides={"FLUTTER.1.METHOD": "G", "FLUTTER.1.EPS": EPS})
    assert g.method == "G"
    np.testing.assert_allclose(g.crossings[0, :2], res.crossings[0, :2], rtol=1e-5)
    import dynresp_py as dr
    api = dr.flutter(path, overrides={"FLUTTER.1.EPS": EPS})
    np.testing.assert_allclose(api.crossings, res.crossings)


@pytest.mark.parametrize("bad, what", [
    ("FLFACT,10,40.0,THRU,100.0", "THRU"),
    ("FLFACT,10,40.0,THRU,100.0,1", "N must be"),
    ("FLFACT,10,40.0,FAST,100.0", "expected numbers"),
    ("FLFACT,11,40.0,50.0", "no FLFACT with SID 10"),
    ("FLFACT,10,-5.0,50.0", "> 0"),
])
def test_deck_bad_flfact(tmp_path, bad, what):
    path = _section_deck(tmp_path, flfact=bad)
    with pytest.raises(DeckError) as e:
        flutter(path)
    assert what in str(e.value) and "sec.dat" in str(e.value)


@pytest.mark.parametrize("card, what", [
    ("FLUTTER,2,PKX,10", "METHOD"),
    ("FLUTTER,2,PK,10,5", "NVALUE"),
    ("FLUTTER,2,PK,10,,-1.0", "EPS"),
    ("FLUTTER,2,PK", "VELID"),
])
def test_deck_bad_flutter(tmp_path, card, what):
    path = _section_deck(tmp_path, extra=card)
    with pytest.raises(DeckError) as e:
        flutter(path, sid=2)
    assert what in str(e.value)


def test_deck_stripth_with_flap(tmp_path):
    M, K = _flap_section(100.0)
    text = f"""$ the section with a flap: modes are h (1,3), alpha (1,5), beta (2,5)
MODE,1,4.0,{float(M[0, 0])!r}
MODE,2,10.0,{float(M[1, 1])!r}
MODE,3,100.0,{float(M[2, 2])!r}
GMASS,1,2,{float(M[0, 1])!r}
GMASS,2,3,{float(M[1, 2])!r}
PHI,1,3,1.0,0.0,0.0
PHI,1,5,0.0,1.0,0.0
PHI,2,5,0.0,0.0,1.0
AERO,0,60.0,{RHO},{2 * B},0.0
STRIPTH,1,{B},-0.2,1.0,1,3,1,5,
2,5,0.5
FLUTTER,1,PK,10
FLFACT,10,20.0,THRU,100.0,41
"""
    p = tmp_path / "flap.dat"
    p.write_text(text)
    res = flutter(str(p))
    aero = StripAero([Strip(B, -0.2, 1.0, ((1, 3), (1, 5), (2, 5)), 0.5)], [np.eye(3)], 2 * B)
    direct = flutter_analysis((M, K), aero, 2 * B, RHO, V_GRID)
    np.testing.assert_allclose(res.crossings, direct.crossings, rtol=1e-9)
    assert res.nroots == 3


def test_deck_two_flutter_cards_need_a_choice(tmp_path):
    path = _section_deck(tmp_path, extra="FLUTTER,2,G,10")
    with pytest.raises(DeckError, match="choose one"):
        flutter(path)
    assert flutter(path, sid=2).method == "G"


def test_cli_flutter_writes_contract_file_and_figures(tmp_path):
    from dynresp_py.cli import main

    path = _section_deck(tmp_path)
    out = tmp_path / "out" / "fl.h5"
    r = CliRunner().invoke(main, ["flutter", path, "-o", str(out), "--plot", "--set", "FLUTTER.1.METHOD=G",
                                  "--set", f"FLUTTER.1.EPS={EPS}"])
    assert r.exit_code == 0, r.output
    assert "Flutter points" in r.output and "root 2" in r.output
    with h5py.File(out, "r") as f:
        v = f["/flutter/velocity"][()]
        assert f["/flutter/damping"].shape == (len(v), 2) and f["/flutter/frequency"].shape == (len(v), 2)
        c = f["/flutter/crossings"][()]
        assert c.shape == (1, 3) and c[0, 0] == pytest.approx(theodorsen_flutter_exact()[0], rel=EXACT_REL)
        assert f["/flutter"].attrs["method"] == "G"
    assert (tmp_path / "out" / "fl_vg.png").stat().st_size > 1000
    assert (tmp_path / "out" / "fl_vf.png").stat().st_size > 1000
    assert not [p for p in os.listdir(tmp_path / "out") if p.startswith(".tmp")]
    from dynresp_py.io.flutter_io import read_flutter
    back = read_flutter(out)
    np.testing.assert_allclose(back.crossings, c)
    assert back.method == "G" and back.nroots == 2
    # a bad deck: exit 2, one message, no traceback, no file
    bad = _section_deck(tmp_path, flfact="FLFACT,10,40.0,THRU")
    out2 = tmp_path / "bad.h5"
    r = CliRunner().invoke(main, ["flutter", bad, "-o", str(out2)])
    assert r.exit_code == 2 and "Traceback" not in r.output and not out2.exists()


@pytest.mark.skipif(not os.path.exists(os.path.join(DECKS, "flutter.dat")), reason="demo deck not present")
@pytest.mark.parametrize("deck", ["flutter.dat", "flutter_stripth.dat"])
def test_demo_decks(deck):
    """flutter.dat (Jones' C(k) tabulated): the textbook's 2.170 at 0.6443 (measured 1.7e-4, 5.2e-5
    from its 4 digits); flutter_stripth.dat (exact Theodorsen): the exact flutter determinant's root
    (EXACT_REL: the deck run with FLUTTER EPS 1e-9)."""
    for method in ("PK", "G"):
        res = flutter(os.path.join(DECKS, deck), method=method,
                      overrides={"FLUTTER.1.EPS": EPS} if deck == "flutter_stripth.dat" else None)
        u, w = _nd(res)
        if deck == "flutter.dat":
            assert u == pytest.approx(2.170, rel=5e-4) and w == pytest.approx(0.6443, rel=2e-4)
        else:
            VF, wF = theodorsen_flutter_exact()
            assert u * B * W_TH == pytest.approx(VF, rel=EXACT_REL) and w * W_TH == pytest.approx(wF, rel=EXACT_REL)
