"""Where piston theory's reduced-frequency limits lie: the tool's first-order piston strips (plain
and Mach-corrected) against linearized supersonic theory for the oscillating flat plate, written
here independently (the two-dimensional supersonic kernel, Garrick and Rubinow, NACA TR 846), and
the MACHCORR warning that follows from it.

Linear theory, semichord b, k = omega b / U, M > 1, beta = sqrt(M^2 - 1), mu = k M^2 / beta^2: the
upper-surface potential of an upwash w(x) e^{i omega t} (x from the leading edge, in semichords) is

    phi(x) = -(b / beta) int_0^x w(xi) K(x - xi) dxi,   K(s) = exp(-i mu s) J0(mu s / M),

and the lifting pressure (lower minus upper, along the normal) dp = 2 rho (i omega + U d/dx) phi.
Its limits are the two piston factors: steady flow gives F = M / beta (Ackeret), M -> oo gives F = 1.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import j0, j1

from dynresp_py.aero.piston import MACHCORR_OMEGA_LIMIT, frequency_parameter, strip_matrices


def linear_theory_q(mach: float, k: float, n: int = 1001) -> np.ndarray:
    """Q (2, 2) of a flat plate, b = 1, DOFs [h down, alpha nose-up about mid-chord], per unit
    dynamic pressure: Q_ij = int dp_j z_i dx / q (the conventions of strip_matrices). The
    convolution by the trapezoidal rule on ``n`` points (second order in the step)."""
    b2 = mach * mach - 1.0
    beta, mu = np.sqrt(b2), k * mach * mach / b2
    x = np.linspace(0.0, 2.0, n)                      # from the leading edge (U = 1, b = 1)
    h = x[1] - x[0]
    s = np.tril(x[:, None] - x[None, :])
    e = np.exp(-1j * mu * s)
    ker = -1j * k / b2 * e * j0(mu * s / mach) - (mu / mach) * e * j1(mu * s / mach)
    wt = np.tril(np.full((n, n), h))                  # trapezoid weights of int_0^x_i
    wt[:, 0] *= 0.5
    wt[np.arange(n), np.arange(n)] *= 0.5
    wt[0, 0] = 0.0
    kw = ker * wt
    z = np.array([-np.ones_like(x), -(x - 1.0)])      # z_j(x): up, per unit h (down) and alpha
    zx = np.array([np.zeros_like(x), -np.ones_like(x)])
    q = np.zeros((2, 2), dtype=complex)
    for j in range(2):
        w = zx[j] + 1j * k * z[j]
        dp = -(2.0 / beta) * (w + kw @ w)             # dp / rho
        for i in range(2):
            q[i, j] = 2.0 * np.trapezoid(dp * z[i], x)
    return q


def piston_q(mach: float, k: float, machcorr: bool) -> np.ndarray:
    a0, a1 = strip_matrices(1.0, 0.0, 1.0, mach, machcorr=machcorr)
    return a0 + 1j * k * a1


def err(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.linalg.norm(a - ref) / np.linalg.norm(ref))


def test_the_linear_theory_reference_and_its_limits() -> None:
    # steady: exactly the Mach-corrected piston factor (Ackeret); converged in the quadrature step
    for m in (1.3, 2.0, 3.0):
        ref = linear_theory_q(m, 1e-9, n=801)
        assert err(piston_q(m, 1e-9, True), ref) < 1e-6
    q1, q2 = linear_theory_q(2.0, 1.0, n=251), linear_theory_q(2.0, 1.0, n=501)
    q4 = linear_theory_q(2.0, 1.0, n=1001)
    assert err(q2, q4) < 0.3 * err(q1, q2) and err(q2, q4) < 1e-4    # trapezoid: 4x per halving
    # M -> oo at fixed k: piston theory (F = 1), the difference falling like 1 / M^2
    e = [err(piston_q(m, 0.5, False), linear_theory_q(m, 0.5)) for m in (5.0, 10.0)]
    assert e[1] < 0.3 * e[0] and e[1] < 0.01


@pytest.mark.parametrize("mach", [1.3, 2.0, 3.0])
def test_machcorr_helps_at_low_and_hurts_at_high_frequency(mach: float) -> None:
    lo = 0.05 / frequency_parameter(1.0, mach)          # k with k M^2 / (M^2 - 1) = 0.05
    ref = linear_theory_q(mach, lo)
    assert err(piston_q(mach, lo, True), ref) < 0.5 * err(piston_q(mach, lo, False), ref)
    # high frequency ((M k)^2 >> 1): piston theory's other limit; the correction is then worse
    hi = 6.0 / mach
    ref = linear_theory_q(mach, hi)
    assert err(piston_q(mach, hi, False), ref) < err(piston_q(mach, hi, True), ref)


def test_the_warning_limit_sits_below_the_crossover() -> None:
    """At omega-bar = MACHCORR_OMEGA_LIMIT the corrected form is still the better one; by 1.5 it is
    not (at M = 1.3, 2, 3): the limit warns before the correction stops paying."""
    for m in (1.3, 2.0, 3.0):
        for ob, better in ((MACHCORR_OMEGA_LIMIT, True), (1.5, False)):
            k = ob / frequency_parameter(1.0, m)
            ref = linear_theory_q(m, k)
            assert (err(piston_q(m, k, True), ref) < err(piston_q(m, k, False), ref)) is better, (m, ob)


DECK = __import__("pathlib").Path(__file__).resolve().parents[1] / "decks" / "section_supersonic" / "flutter_piston.dat"


@pytest.mark.parametrize(("machcorr", "speed", "warned"), [("YES", 100.0, True), ("YES", 600.0, False),
                                                           ("NO", 100.0, False)])
def test_machcorr_warning(machcorr: str, speed: float, warned: bool) -> None:
    """At 100 m/s the 10.26 Hz in-vacuo mode of the section has k = 0.32, k M^2 / (M^2 - 1) = 0.43."""
    from dynresp_py.solvers.flutter import flutter

    res = flutter(str(DECK), overrides={"PISTON.MACHCORR": machcorr, "AERO.V": speed})
    assert any("Mach correction" in w for w in res.warnings) is warned, res.warnings
