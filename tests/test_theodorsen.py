"""Theodorsen's function and the STRIPTH strip matrix, against independent references.

References: Theodorsen's C(k) written with the Bessel functions J, Y (Bisplinghoff, Ashley &
Halfman eq. 5-311) and the published table values; the classical two-degree-of-freedom lift and
moment (Bisplinghoff / Hodges & Pierce form, typed here independently of the solver); the
flap terms through exact identities (a flap hinged at the leading edge is a pitch about the
leading edge; the apparent-mass matrix is symmetric and positive definite) and steady thin-airfoil
theory (Glauert) computed here by a discrete-vortex lattice.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lu_factor, lu_solve
from scipy.special import exp1, hankel2, j0, j1, y0, y1

from dynresp_py.aero import theodorsen as th
from dynresp_py.aero.base import AeroSum
from dynresp_py.aero.theodorsen import Strip, StripAero, flap_coefficients, strip_q, theodorsen_c


def _c_bessel(k):
    """C(k) = F + iG from J and Y (Bisplinghoff, Ashley & Halfman)."""
    J0, J1, Y0, Y1 = j0(k), j1(k), y0(k), y1(k)
    d = (J1 + Y0) ** 2 + (Y1 - J0) ** 2
    F = (J1 * (J1 + Y0) + Y1 * (Y1 - J0)) / d
    G = -(Y1 * Y0 + J1 * J0) / d
    return F + 1j * G


def test_theodorsen_function_matches_bessel_form_and_table():
    k = np.geomspace(1e-4, 50.0, 200)
    np.testing.assert_allclose(theodorsen_c(k), _c_bessel(k), rtol=1e-12, atol=1e-13)
    # and against the Hankel functions of scipy's AMOS routines (another implementation than the
    # real Bessel functions the solver uses)
    h1, h0 = hankel2(1, k), hankel2(0, k)
    np.testing.assert_allclose(theodorsen_c(k), h1 / (h1 + 1j * h0), rtol=1e-12, atol=1e-13)
    # published values (Theodorsen 1935 / Bisplinghoff table 5-1), 4 digits
    table = {0.1: (0.8319, -0.1723), 0.5: (0.5979, -0.1507), 1.0: (0.5394, -0.1003), 0.05: (0.9090, -0.1306)}
    for kk, (F, G) in table.items():
        c = theodorsen_c(kk)[0]
        assert abs(c.real - F) < 6e-5 and abs(c.imag - G) < 6e-5
    assert theodorsen_c(0.0)[0] == 1.0
    assert abs(theodorsen_c(1e-9)[0] - 1.0) < 1e-7       # continuous at 0
    assert abs(theodorsen_c(2000.0)[0] - 0.5) < 2e-4     # C -> 1/2 (measured 6.25e-5)


def _classical_2dof(ks, b, a):
    """Q for [h (down), alpha (nose-up)] from L (up) and M_ea (nose-up), rho = V = 1, q = 1/2."""
    out = []
    for k in ks:
        w = k / b
        s, s2 = 1j * w, -(w**2)
        C = _c_bessel(k) if k > 0 else 1.0
        # harmonic unit amplitudes: columns h = 1, alpha = 1
        wh, wa = s, 1.0 + b * (0.5 - a) * s
        L_h = np.pi * b**2 * s2 + 2 * np.pi * b * C * wh
        L_a = np.pi * b**2 * (s - b * a * s2) + 2 * np.pi * b * C * wa
        M_h = np.pi * b**2 * (b * a * s2) + 2 * np.pi * b**2 * (a + 0.5) * C * wh
        M_a = np.pi * b**2 * (-b * (0.5 - a) * s - b**2 * (1 / 8 + a * a) * s2) \
            + 2 * np.pi * b**2 * (a + 0.5) * C * wa
        out.append(2.0 * np.array([[-L_h, -L_a], [M_h, M_a]]))
    return np.array(out)


@pytest.mark.parametrize("a", [-0.2, 0.0, 0.35])
def test_strip_matches_classical_lift_and_moment(a):
    ks = np.array([0.0, 0.01, 0.1, 0.3, 1.0, 3.0])
    b = 0.7
    np.testing.assert_allclose(strip_q(ks, b, a), _classical_2dof(ks, b, a), rtol=1e-12, atol=1e-12)
    # width scales linearly; the flap version contains the 2x2 block unchanged
    np.testing.assert_allclose(strip_q(ks, b, a, width=2.5), 2.5 * strip_q(ks, b, a), rtol=1e-14)
    np.testing.assert_allclose(strip_q(ks, b, a, hinge=0.5)[:, :2, :2], strip_q(ks, b, a), rtol=1e-14)


@pytest.mark.parametrize("a", [-0.6, -0.2, 0.3])
def test_flap_hinged_at_leading_edge_is_a_pitch_about_the_leading_edge(a):
    """With c = -1 the flap rotates the whole chord about the leading edge: z = (x + b) beta.
    That is pitch about the elastic axis plus a plunge (a + 1) b; the hinge moment is the
    moment about the leading edge, M_LE = M_ea + (a + 1) b P. This exercises T1..T13."""
    ks = np.array([0.0, 0.05, 0.4, 1.5])
    b = 0.6
    Q = strip_q(ks, b, a, hinge=-1.0)
    col = Q[:, :2, 1] + (a + 1) * b * Q[:, :2, 0]
    np.testing.assert_allclose(Q[:, :2, 2], col, rtol=1e-12, atol=1e-12)
    row = Q[:, 1, :2] + (a + 1) * b * Q[:, 0, :2]
    np.testing.assert_allclose(Q[:, 2, :2], row, rtol=1e-12, atol=1e-12)
    # and the flap-flap term is the pitch-pitch term of a section with its axis at the leading edge
    np.testing.assert_allclose(Q[:, 2, 2], strip_q(ks, b, -1.0)[:, 1, 1], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("c", [-0.5, 0.2, 0.6, 0.9])
def test_flap_apparent_mass_is_symmetric_positive_definite(c, monkeypatch):
    """Without circulation (C = 0) the k^2 part of Q is +k^2 (apparent mass) (the fluid's reaction
    -M_a u'' to harmonic u): symmetric and positive definite for any hinge (T1, T3, T7, T13 and
    the (c - a) terms)."""
    monkeypatch.setattr(th, "theodorsen_c", lambda k: np.zeros(np.size(k), complex))
    b, a = 0.8, -0.3
    k1, k2 = 0.5, 2.0
    Q1, Q2 = strip_q([k1, k2], b, a, hinge=c)
    Ma = (Q2.real - Q1.real) / (k2**2 - k1**2)   # Re Q_nc = A0 + k^2 Ma
    np.testing.assert_allclose(Ma, Ma.T, rtol=1e-12, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(0.5 * (Ma + Ma.T)) > 0)


def _vortex_lattice_steady(b, a, c, n=800):
    """Steady thin airfoil by lumped vortices (vortex at 1/4, control point at 3/4 of each panel).

    Returns the steady forces [P (down), M_ea (nose-up), M_hinge (TE down)] per unit q for
    alpha = 1 and for beta = 1 (flap hinged at x = c b). Exact for the flat plate, converging
    for the flap."""
    x = np.linspace(-b, b, n + 1)
    dx = np.diff(x)
    xv = x[:-1] + dx / 4
    xc = x[:-1] + 3 * dx / 4
    A = -1.0 / (2 * np.pi * (xc[:, None] - xv[None, :]))   # downwash (up) per unit circulation
    out = []
    for slope in (np.ones(n), (xc > c * b).astype(float)):
        # surface z (down) has dz/dx = slope; flow tangency: induced upwash = V d(z up)/dx = -slope
        gam = np.linalg.solve(A, -slope)
        lift = gam                        # rho V Gamma (up), rho = 1, V = 1
        P = -lift.sum()
        M_ea = -np.sum(lift * (xv - a * b))                     # an upward force ahead of the axis: nose-up
        M_h = -np.sum(np.where(xv > c * b, lift * (xv - c * b), 0.0))   # upward force on the flap: TE up
        out.append(2.0 * np.array([P, M_ea, M_h]))    # per unit q = 1/2
    return np.array(out).T


@pytest.mark.parametrize("c", [0.2, 0.5, 0.7])
def test_flap_steady_terms_match_thin_airfoil_lattice(c):
    """The k = 0 flap column and row against a discrete-vortex solution of steady thin-airfoil
    theory (independent of Theodorsen's T-coefficients); the lattice converges as 1/n."""
    b, a = 0.5, -0.2
    Q0 = strip_q([0.0], b, a, hinge=c)[0].real
    errs = []
    for n in (200, 800):
        ref = _vortex_lattice_steady(b, a, c, n)   # columns alpha, beta
        errs.append(np.abs(Q0[:, 1:] - ref).max() / np.abs(Q0[:, 1:]).max())
    # measured: errs[1] / errs[0] = 0.250 (1/n) and errs[1] = 2.4e-4, 3.4e-4, 4.7e-4 for c = 0.2, 0.5, 0.7
    assert errs[1] < 0.35 * errs[0] or errs[1] < 1e-6   # converging towards Theodorsen
    assert errs[1] < 1.5e-3


def _vortex_lattice_unsteady(ks, b, a, c, n):
    """Harmonic thin airfoil with a flap by lumped vortices and a continuous wake, in the frequency
    domain (independent of Theodorsen's solution): bound vortices at 1/4, control points at 3/4 of
    each panel; wake vorticity -(i omega / V) Gamma_total e^{-i omega (x - b) / V} behind the
    trailing edge, its upwash by the exponential integral E1; loads by the linearized unsteady
    Bernoulli equation. Returns Q (nk, 3, 3) per unit q for [h, alpha, beta]. rho = V = 1."""
    x = np.linspace(-b, b, n + 1)
    dx = np.diff(x)
    xv, xc, xm = x[:-1] + dx / 4, x[:-1] + 3 * dx / 4, x[:-1] + dx / 2

    def shapes(xx):   # z (down) of the modes h, alpha, beta
        return np.array([np.ones_like(xx), xx - a * b, np.where(xx > c * b, xx - c * b, 0.0)])

    slope = np.array([np.zeros(n), np.ones(n), (xc > c * b).astype(float)])
    A = -1.0 / (2 * np.pi * (xc[:, None] - xv[None, :]))
    out = []
    for k in ks:
        w = k / b
        d = b - xc
        W = (1 / (2 * np.pi)) * (-1j * w) * np.exp(1j * w * d) * exp1(1j * w * d) if k > 0 else np.zeros(n)
        lu = lu_factor(A + W[:, None])
        G = lu_solve(lu, (-(1j * w * shapes(xc) + slope)).T)     # circulations, one column per mode
        phi = np.cumsum(G, axis=0) - G / 2                       # integral of gamma from the leading edge
        f_up_circ, f_up_unst = G, 1j * w * dx[:, None] * phi
        out.append(-2.0 * (shapes(xv) @ f_up_circ + shapes(xm) @ f_up_unst))
    return np.array(out)


def test_flap_unsteady_terms_match_frequency_domain_vortex_lattice():
    """Every entry of the 3x3 strip matrix (h, alpha, flap) at k = 0.1, 0.5, 1 against an
    unsteady vortex lattice: the lattice converges (like n^-1/2, its wake start), and its
    Richardson extrapolation agrees with Theodorsen's closed form."""
    ks = np.array([0.1, 0.5, 1.0])
    b, a, c = 0.5, -0.2, 0.5
    ref = strip_q(ks, b, a, hinge=c)
    Q1 = _vortex_lattice_unsteady(ks, b, a, c, 200)
    Q2 = _vortex_lattice_unsteady(ks, b, a, c, 800)
    e1 = np.abs(Q1 - ref).max() / np.abs(ref).max()
    e2 = np.abs(Q2 - ref).max() / np.abs(ref).max()
    assert e2 < 0.6 * e1
    ext = 2 * Q2 - Q1                 # error ~ n^-1/2: (sqrt(4) Q2 - Q1) / (sqrt(4) - 1)
    assert np.abs(ext - ref).max() / np.abs(ref).max() < 1.5e-3
    assert np.all(np.abs(ext - ref) <= 0.02 * np.abs(ref) + 2e-3 * np.abs(ref).max())


def test_flap_coefficient_identities():
    # T10 = flap lift effectiveness / 2: dC_L/dbeta = 2 (sqrt(1 - c^2) + arccos c) (Glauert)
    for c in (-0.5, 0.0, 0.6):
        T = flap_coefficients(c, -0.2)
        assert T.T10 == pytest.approx(np.sqrt(1 - c * c) + np.arccos(c))
        assert T.T6 == T.T2
    with pytest.raises(ValueError):
        flap_coefficients(1.0, 0.0)


def test_strip_aero_through_mode_shapes_and_sum():
    b, a, refc = 0.5, -0.2, 1.3
    phi = np.array([[0.3, -1.2, 0.5], [0.8, 0.1, -0.4]])   # rows: h, alpha; 3 modes
    sa = StripAero([Strip(b, a, 2.0, ((1, 3), (1, 5)))], [phi], refc)
    assert sa.k_max is None and sa.n == 3
    k = np.array([0.0, 0.2, 0.9])
    Qs = strip_q(k * 2 * b / refc, b, a, 2.0)
    ref = np.einsum("ia,kij,jb->kab", phi, Qs, phi)
    np.testing.assert_allclose(sa.q_matrix(k), ref, rtol=1e-13)
    both = AeroSum([sa, sa])
    np.testing.assert_allclose(both.q_matrix(k), 2 * ref, rtol=1e-13)
    assert both.k_max is None
