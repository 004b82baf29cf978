"""The linear block's shortcuts against the direct computation they replace, and the tabulated-Q
interpolation against Theodorsen's exact strip Q (independent: Hankel functions, not the table)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.aero.qtable import TabulatedAero
from dynresp_py.aero.theodorsen import Strip, StripAero
from dynresp_py.model import model as mm
from dynresp_py.solvers import iom
from dynresp_py.solvers.dense import lu_solve_lanes

ROOT = Path(__file__).resolve().parents[1]
FIN = ROOT / "decks" / "missile_fin" / "fin_softening.dat"
FIN_M2 = ROOT / "decks" / "missile_fin_m2" / "fin_softening.dat"
SECTION = ROOT / "decks" / "section" / "section_linear.dat"


@pytest.mark.parametrize("deck,over", [(FIN, {"AERO.V": 140.0}), (FIN, {"AERO.V": 90.0}), (FIN_M2, {})],
                         ids=["fin-strips-140", "fin-strips-90", "fin-m2-piston"])
def test_adaptive_frequency_responses_match_a_direct_solve_at_every_frequency(deck: Path, over: dict) -> None:
    """The 18-mode fin (Theodorsen strips at two airspeeds, piston theory at M 2): exact solves at a
    fraction of the FFT frequencies plus the interpolant agree with numpy.linalg.solve of the full
    (nf, n, n) stack (assembled here from GM, GC, GK, q_matrix) to the interpolation tolerance FRF_TOL
    (relative to the largest response of each column)."""
    m = mm.build(dr.load_deck(deck, over))
    st, w = m.structure, m.window
    omega = 2 * np.pi * np.arange(w.n // 2 + 1) / (w.n * w.dt)
    _, _, bcols, _, dcols = iom._loop_arrays(m)
    rhs = np.concatenate([bcols, dcols], axis=1)
    X, n_exact = iom.frequency_responses(m, omega, rhs)
    A = -(omega**2)[:, None, None] * st.GM + 1j * omega[:, None, None] * st.GC + st.GK
    A -= m.q * m.aero.q_matrix(omega * m.refc / (2 * m.velocity))
    ref = np.linalg.solve(A, np.broadcast_to(rhs.astype(complex), (omega.size,) + rhs.shape))
    err = (np.abs(X - ref).max(axis=(0, 1)) / np.abs(ref).max(axis=(0, 1))).max()
    assert err < iom.FRF_TOL
    assert n_exact < 0.15 * omega.size  # the point of it: most frequencies are not solved
    # the resonances (modes up to 118 Hz) are all solved exactly
    assert n_exact > np.count_nonzero(omega < 2 * np.pi * 150.0)
    # the block's own route: the same responses as the exact solve at every frequency
    lb, lb_all = iom.solve_linear_block(m), iom.solve_linear_block(m, exact_all=True)
    for a, b in ((lb.xb, lb_all.xb), (lb.xd, lb_all.xd), (lb.ylu, lb_all.ylu)):
        assert (np.abs(a - b).max(axis=(0, 1)) / np.abs(b).max(axis=(0, 1))).max() < iom.FRF_TOL


@pytest.mark.parametrize("kept", [True, False], ids=["kept", "interpolated-per-block"])
def test_rebuild_by_blocks_of_modes(monkeypatch: pytest.MonkeyPatch, kept: bool) -> None:
    """The final response rebuilt a few modes at a time (a small REBUILD_BYTES, as in a long run),
    with the responses kept at every frequency or interpolated per block from the solved ones (as
    beyond FULL_BYTES), is ``IFFT(A^-1 phi_d F + A^-1 B U)`` formed here in one piece with numpy from
    the block's responses, the DFORCE samples and the marched actuator input (SW, ACTUATOR scale 1),
    to roundoff."""
    deck = dr.load_deck(FIN, {"AERO.V": 90.0})
    m = mm.build(deck)
    nf = m.window.n // 2 + 1
    lb = iom.solve_linear_block(m)  # expanded (the default FULL_BYTES)
    monkeypatch.setattr(iom, "REBUILD_BYTES", 16 * nf * 5)  # blocks of 5 modes: 5, 5, 5, 3
    if not kept:
        monkeypatch.setattr(iom, "FULL_BYTES", 0)
    res = dr.run(deck)
    assert lb.frf._full is not None and lb.frf.known.size < nf
    assert (iom.solve_linear_block(m).frf._full is None) is not kept
    (force,) = m.forces
    X = lb.xd[:, :, 0] * np.fft.rfft(force.samples)[:, None] + lb.xb[:, :, 0] * np.fft.rfft(res.signals["SW"])[:, None]
    ref = np.fft.irfft(X, n=m.window.n, axis=0)
    assert np.abs(res.xi - ref).max() < 1e-12 * np.abs(ref).max()


def test_block_kernel_reports_a_singular_matrix() -> None:
    """A mode without stiffness and no aerodynamics: A(0) is singular; the message says omega = 0."""
    m = mm.build(dr.load_deck(SECTION, {"CELAS2.102.K": 0.0}))
    m.aero = None
    with pytest.raises(dr.NumericalCheckError, match="omega = 0"):
        iom.solve_linear_block(m)


@pytest.mark.parametrize("n,m,nt,complex_b", [(1, 1, 0, False), (2, 2, 4, True), (5, 3, 3, True), (18, 2, 8, False)],
                         ids=["1-mode-no-aero", "2-modes-table", "5-modes-complex", "18-modes-strips"])
def test_lane_solves_against_numpy_and_the_one_system_solve(n: int, m: int, nt: int, complex_b: bool) -> None:
    """The block kernel (frequencies side by side, ``dense.lu_solve_lanes``) on random systems,
    over a count of frequencies that leaves the last batch short and with coefficients that are
    exactly 0 (a table's knots): against numpy.linalg.solve of the stack assembled here, to the
    rounding of the elimination (1e-12 of |X|, cond ~1e3); and each frequency equal to its system
    solved alone in one lane (a lane does not depend on the others: the same values)."""
    rng = np.random.default_rng(n * 100 + m)
    nf = 2 * iom._lanes(n, m) + 7
    omega = np.sort(rng.uniform(0.0, 300.0, nf))
    GM = np.eye(n) + 0.05 * rng.normal(size=(n, n))
    GK = np.diag(rng.uniform(1e2, 1e5, n)) + rng.normal(size=(n, n))
    GC = 0.1 * rng.normal(size=(n, n))
    GK[0, 0] = 0.0  # a row whose diagonal vanishes at omega = 0 (the rigid mode's pivot moves)
    coef = (rng.normal(size=(nf, nt)) + 1j * rng.normal(size=(nf, nt))) * (rng.random((nf, nt)) > 0.3)
    idx = rng.integers(0, 6, size=(nf, nt))
    B = rng.normal(size=(6, n, n)) + (1j * rng.normal(size=(6, n, n)) if complex_b else 0.0)
    Bre, Bim = np.ascontiguousarray(B.real), (np.ascontiguousarray(B.imag) if complex_b else np.zeros((0, n, n)))
    q, rhs = 30.0, rng.normal(size=(n, m))
    A = -(omega**2)[:, None, None] * GM + 1j * omega[:, None, None] * GC + GK
    for t in range(nt):
        A -= q * coef[:, t, None, None] * B[idx[:, t]]
    X = np.empty((nf, n, m), dtype=complex)
    assert iom._solve_stack(omega, GM, GC, GK, coef, idx, Bre, Bim, q, rhs, X, iom._lanes(n, m)) == -1
    ref = np.linalg.solve(A, np.broadcast_to(rhs.astype(complex), (nf, n, m)))
    assert np.abs(X - ref).max() < 1e-12 * np.abs(ref).max()
    lanes = iom._lanes(n, m)
    Ar, Ai = np.empty((n, n + m, lanes)), np.empty((n, n + m, lanes))
    for f0 in range(0, nf, lanes):  # each lane's [A | rhs] as the kernel fills it, solved alone
        L = iom._fill_lanes(omega, f0, GM, GC, GK, coef, idx, Bre, Bim, q, rhs, Ar, Ai)
        for f in range(L):
            xr, xi = np.empty((n, m, 1)), np.empty((n, m, 1))
            assert lu_solve_lanes(Ar[:, :, f:f + 1].copy(), Ai[:, :, f:f + 1].copy(), 1, xr, xi) == -1
            np.testing.assert_array_equal(X[f0 + f], xr[:, :, 0] + 1j * xi[:, :, 0])


def test_lane_solve_reports_the_first_singular_frequency() -> None:
    """A system that is exactly singular at one frequency of the second batch (the others regular):
    the kernel returns that frequency's index, not an earlier or later one."""
    n, m = 2, 1
    lanes = iom._lanes(n, m)
    nf = 2 * lanes + 3
    omega = np.arange(nf, dtype=float)
    bad = lanes + 5
    GM, GC, GK = np.eye(n), np.zeros((n, n)), np.diag([float(bad) ** 2, 4.0 * bad**2])  # A = K - w^2 M: 0 at w = bad
    X = np.empty((nf, n, m), dtype=complex)
    none = (np.zeros((nf, 0), dtype=complex), np.zeros((nf, 0), dtype=np.int64), np.zeros((0, n, n)),
            np.zeros((0, n, n)))
    assert iom._solve_stack(omega, GM, GC, GK, *none, 0.0, np.ones((n, m)), X, lanes) == bad
    # within one batch, the first singular lane is reported, though a later one fails at an earlier column
    Ar = np.zeros((2, 3, 8))
    Ar[0, 0], Ar[1, 1], Ar[:, 2] = 1.0, 1.0, 1.0  # identities
    Ar[:, :2, 2] = 1.0  # lane 2: [[1, 1], [1, 1]], singular at the second column
    Ar[:, :2, 5] = 0.0  # lane 5: zero, singular at the first
    assert lu_solve_lanes(Ar, np.zeros_like(Ar), 8, np.empty((2, 1, 8)), np.empty((2, 1, 8))) == 2


def _section_strips(m: mm.Model) -> StripAero:
    """Theodorsen's strip of the section deck (b = 0.5 m, a = -0.2, unit width; PHI of the deck)."""
    st = m.structure
    return StripAero([Strip(0.5, -0.2, 1.0, ((1, 3), (1, 5)))], [np.vstack([st.phi[(1, 3)], st.phi[(1, 5)]])],
                     m.refc)


def test_spline_table_error_falls_as_h4_against_exact_strips() -> None:
    """Off-grid k in [1, 5]: the cubic spline's error against the exact Q falls ~16x per halving of
    the table step (fourth order), the linear one ~4x; near k = 0 the k log k of C(k) needs a graded
    grid (on a uniform one its error spreads a few steps into the table)."""
    m = mm.build(dr.load_deck(SECTION))
    exact = _section_strips(m)
    rng = np.random.default_rng(3)
    k_off = 1.0 + (np.arange(1600) + 0.37) * 0.0025  # dense, off every grid
    q_ex = exact.q_matrix(k_off)
    scale = np.abs(q_ex).max()
    err = {"cubic": [], "linear": []}
    for h in (0.1, 0.05, 0.025):
        k = np.arange(0.0, 6.0 + h / 2, h)
        for interp in err:
            tab = TabulatedAero(k, exact.q_matrix(k), interp=interp)
            err[interp].append(np.abs(tab.q_matrix(k_off) - q_ex).max() / scale)
    c, lin = np.array(err["cubic"]), np.array(err["linear"])
    assert np.all(c[:-1] / c[1:] > 11.0)   # fourth order (16x; third order would give 8x)
    assert np.all(lin[:-1] / lin[1:] > 3.5)  # second order (4x)
    assert c[1] < 2e-9 and lin[1] > 100 * c[1]  # at h = 0.05 (measured 6.6e-10)
    # the graded grid of docs/aero-tables.md: geometric below k = 0.5, step 0.05 above
    kg = np.unique(np.r_[0.0, np.geomspace(1e-4, 0.5, 40), np.arange(0.5, 6.0, 0.05)])
    tab = TabulatedAero(kg, exact.q_matrix(kg))
    k_low = rng.uniform(1e-4, 0.5, 400)
    q_low = exact.q_matrix(k_low)
    assert np.abs(tab.q_matrix(k_low) - q_low).max() / np.abs(q_low).max() < 1e-5


def test_table_above_its_range_holds_the_last_value() -> None:
    k = np.array([0.0, 0.1, 0.2, 0.4])
    q = (np.arange(4.0)[:, None, None] * (1 + 2j)) * np.ones((4, 2, 2))
    tab = TabulatedAero(k, q)
    np.testing.assert_allclose(tab.q_matrix(np.array([0.4, 0.9, 50.0])), q[[3, 3, 3]], rtol=1e-14)
    np.testing.assert_allclose(tab.q_matrix(k), q, rtol=1e-14)  # through the table points



@pytest.mark.parametrize("interp", ["cubic", "linear"])
def test_table_terms_at_any_k_against_scipy(interp: str) -> None:
    """The compiled interval search of the table's terms (a walk along increasing k, a bisection
    otherwise) against scipy's own evaluation of the same spline (or numpy's linear interpolation),
    for k increasing, shuffled, repeated, on the knots and outside the table (clipped: the end
    values held). Two evaluations of one polynomial: they agree to rounding."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(5)
    kt = np.r_[0.0, np.sort(rng.uniform(0.0, 2.0, 11))]
    q = rng.normal(size=(kt.size, 3, 3)) + 1j * rng.normal(size=(kt.size, 3, 3))
    tab = TabulatedAero(kt, q, interp=interp)
    k_up = np.linspace(-0.5, 2.5, 997)
    k_any = np.r_[rng.permutation(k_up), kt, kt[::-1], 0.7, 0.7, kt[-1] + 1.0]
    kc = np.clip(k_any, kt[0], kt[-1])
    if interp == "cubic":
        ref = CubicSpline(kt, q, axis=0, bc_type="not-a-knot")(kc)
    else:
        flat = q.reshape(kt.size, -1)
        ref = np.stack([np.interp(kc, kt, flat[:, i].real) + 1j * np.interp(kc, kt, flat[:, i].imag)
                        for i in range(flat.shape[1])], axis=1).reshape(-1, 3, 3)
    got = tab.q_matrix(k_any)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(q).max()
    # the walk (increasing k) and the bisection (any order) find the same intervals
    c_up, i_up, _ = tab.q_terms(k_up)
    perm = rng.permutation(k_up.size)
    c_p, i_p, _ = tab.q_terms(k_up[perm])
    assert np.array_equal(c_p, c_up[perm]) and np.array_equal(i_p, i_up[perm])


def test_duplicate_impulse_responses_are_transformed_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Collocated sensor, actuator and force give identical spectra: each distinct one is inverse
    transformed once and copied. Checked against numpy's own inverse FFT of every column."""
    rng = np.random.default_rng(2)
    N = 250
    a, b = (rng.normal(size=N // 2 + 1) + 1j * rng.normal(size=N // 2 + 1) for _ in range(2))
    spectra = [a, b, a.copy(), b[::-1][::-1], a]
    shapes = []
    real_irfft = iom.sfft.irfft

    def counting(x, *args, **kw):  # noqa: ANN001, ANN002, ANN003, ANN202
        shapes.append(np.shape(x))
        return real_irfft(x, *args, **kw)

    monkeypatch.setattr(iom.sfft, "irfft", counting)
    ht = iom._irfft_distinct(spectra, N)
    assert shapes == [(N // 2 + 1, 2)]  # two distinct spectra
    ref = np.column_stack([np.fft.irfft(s, n=N) for s in spectra])
    assert ht.shape == (N, 5) and np.abs(ht - ref).max() <= 1e-13 * np.abs(ref).max()
    assert np.array_equal(ht[:, 0], ht[:, 2]) and np.array_equal(ht[:, 1], ht[:, 3])
    assert iom._irfft_distinct([], N).shape == (N, 0)


@pytest.mark.parametrize("every", [True, False])
def test_collocated_projection_against_einsum(every: bool) -> None:
    """``project_diagonal`` (one compiled pass for all columns) against numpy's einsum on the
    expanded responses, with every frequency solved or only some (the rest interpolated)."""
    rng = np.random.default_rng(4)
    nf, n, m = 300, 5, 3
    known = np.arange(nf) if every else np.unique(np.r_[np.arange(0, nf, 7), nf - 1])
    V = rng.normal(size=(known.size, n, m)) + 1j * rng.normal(size=(known.size, n, m))
    rows = rng.normal(size=(m, n))
    rows[0, 1] = rows[2, 4] = 0.0  # a sensor row holds a few modes' shapes
    frf = iom.FrequencyResponses(nf, known, V)
    ref = np.einsum("cj,fjc->fc", rows, frf.full())
    got = frf.project_diagonal(rows)
    assert got.shape == (nf, m) and np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()

def _th_error(dt: float, aero_of, ref: dr.Result) -> float:  # noqa: ANN001
    m = mm.build(dr.load_deck(SECTION, {"TIMEF.1.DT": dt}))
    m.aero = aero_of(m)
    r = iom.run_model(m)
    step = int(round(dt / ref.dt))
    a, b = r.signals["TH"], ref.signals["TH"][::step][: r.time.size]
    z = r.time < r.zone_end
    return float(np.sqrt(np.mean((a[z] - b[z]) ** 2)) / np.sqrt(np.mean(b[z] ** 2)))


def test_dt_convergence_with_a_spline_table_against_exact_strips() -> None:
    """The section with a tabulated Theodorsen Q (graded grid, 0.05 step above k = 0.5): with the
    cubic spline the IOM's error against an exact-strip run at DT/16 falls ~4x per halving of DT
    (second order); the same table interpolated linearly stalls on its interpolation error."""
    dt0 = 0.002

    def exact(m: mm.Model) -> StripAero:
        return _section_strips(m)

    def table(interp: str):  # noqa: ANN202
        def make(m: mm.Model) -> TabulatedAero:
            k = np.unique(np.r_[0.0, np.geomspace(1e-4, 0.5, 40), np.arange(0.5, 420.0, 0.05)])
            return TabulatedAero(k, _section_strips(m).q_matrix(k), interp=interp)
        return make

    m = mm.build(dr.load_deck(SECTION, {"TIMEF.1.DT": dt0 / 16}))
    m.aero = exact(m)
    ref = iom.run_model(m)
    cub = [_th_error(dt0 / 2**j, table("cubic"), ref) for j in range(4)]
    lin = [_th_error(dt0 / 2**j, table("linear"), ref) for j in range(4)]
    ratios = np.array(cub[:-1]) / np.array(cub[1:])
    assert np.all((ratios > 3.0) & (ratios < 6.0)), cub
    assert lin[-1] > 3 * cub[-1] and lin[-2] / lin[-1] < 2.0, lin  # the floor of linear interpolation
