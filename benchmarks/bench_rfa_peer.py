"""The state-space peer of the IOM on the missile fin (issue 14). A script, not a test.

The route a user would otherwise take for a real model: Roger's rational-function approximation
of the fin's Q(ik) (4 lags, least squares over a k range), the first-order state-space model
assembled from it, and a compiled (numba) fixed-step RK4 integrator with the nonlinear actuator
evaluated at every stage. Timed in the same run as ``dynresp_py.run`` on the same case
(``decks/missile_fin/fin_softening.dat``, AERO.V = 140 and 90 m/s, DT = 0.16 ms, 7500 steps), with the
RFA's accuracy loss against the IOM's exact-aero (Theodorsen strips) result printed beside the
times: the nRMS difference of the fin rotation TH over the simulation zone (t < TOFF), next to the
IOM's own discretization error (the change from halving DT).

Roger's form, with ik = s REFC / (2 V) (s the Laplace variable):

    Q(ik) ~ A0 + A1 (ik) + A2 (ik)^2 + sum_l A_{l+2} ik / (ik + beta_l),   l = 1..4

with real n x n matrices A_j fitted entry by entry (real and imaginary parts stacked), the lag
roots beta_l spread over the fit range. The lag states x_l (n each) obey
x_l' = -(2 V beta_l / REFC) x_l + A_{l+2} xi'; the model has 6 n states.

Run:  python benchmarks/bench_rfa_peer.py      (about half a minute)
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import dynresp_py as dr  # noqa: E402
from dynresp_py.model import model as mm  # noqa: E402
from dynresp_py.model.graph import table_arrays  # noqa: E402
from dynresp_py.solvers import iom  # noqa: E402

FIN = ROOT / "decks" / "missile_fin" / "fin_softening.dat"
SPEEDS = (140.0, 90.0)  # the timing case (divergent: errors grow with the response) and a decaying one
K_FIT = 1.5           # fit range 0 <= k <= K_FIT (the fin's modes reach k ~ 0.25 at 140 m/s)
BETAS = np.array([0.05, 0.2, 0.5, 1.2])


def roger_fit(aero, n: int) -> tuple[list[np.ndarray], float]:  # noqa: ANN001
    """Real A0..A6 (n x n) of Roger's form, least squares on 300 k in [0, K_FIT]; the relative
    RMS misfit of Q over that range."""
    k = np.linspace(0.0, K_FIT, 300)
    Q = aero.q_matrix(k).reshape(k.size, n * n)
    ik = 1j * k
    basis = [np.ones_like(ik), ik, ik**2] + [ik / (ik + b) for b in BETAS]
    Bm = np.array(basis).T  # (nk, 7) complex
    lhs = np.vstack([Bm.real, Bm.imag])
    rhs = np.vstack([Q.real, Q.imag])
    coef, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    fit = Bm @ coef
    misfit = float(np.linalg.norm(fit - Q) / np.linalg.norm(Q))
    return [c.reshape(n, n) for c in coef], misfit


@njit(cache=True, inline="always")
def _affine_step(M, bu, bf, x, u, f, out):  # noqa: ANN001, ANN201
    """out = M x + bu u + bf f (one evaluation of the linear part with its two inputs)."""
    for i in range(x.size):
        acc = bu[i] * u + bf[i] * f
        for j in range(x.size):
            acc += M[i, j] * x[j]
        out[i] = acc


@njit(cache=True, inline="always")
def _inputs(t, th, kf, gx, gy, toff, f_scale, f_t1, f_t2):  # noqa: ANN001, ANN201
    """The loop's inputs at time t: the actuator u = SW(KF theta - G(theta) theta) and the 1-cosine pulse F."""
    u = kf * th - np.interp(th, gx, gy) * th if t < toff else 0.0
    f = 0.0
    if f_t1 <= t <= f_t1 + f_t2:
        f = f_scale * 0.5 * (1.0 - np.cos(2.0 * np.pi * (t - f_t1) / f_t2))
    return u, f


@njit(cache=True)
def _rk4(Asys, bu, bf, crow, x0, dt, nsteps, kf, gx, gy, toff, f_scale, f_t1, f_t2):  # noqa: ANN001, ANN201
    """RK4 of x' = Asys x + bu u(theta, t) + bf F(t); theta = crow . x; u = SW(KF theta - G(theta) theta);
    F the 1-cosine pulse. Returns theta at every step."""
    out = np.empty(nsteps)
    x = x0.copy()
    k1 = np.empty_like(x)
    k2 = np.empty_like(x)
    k3 = np.empty_like(x)
    k4 = np.empty_like(x)
    xs = np.empty_like(x)

    def rhs(t, xv, dx):  # noqa: ANN001, ANN202
        th = 0.0
        for i in range(xv.size):
            th += crow[i] * xv[i]
        u, f = _inputs(t, th, kf, gx, gy, toff, f_scale, f_t1, f_t2)
        _affine_step(Asys, bu, bf, xv, u, f, dx)

    for n in range(nsteps):
        t = n * dt
        th = 0.0
        for i in range(x.size):
            th += crow[i] * x[i]
        out[n] = th
        rhs(t, x, k1)
        for i in range(x.size):
            xs[i] = x[i] + 0.5 * dt * k1[i]
        rhs(t + 0.5 * dt, xs, k2)
        for i in range(x.size):
            xs[i] = x[i] + 0.5 * dt * k2[i]
        rhs(t + 0.5 * dt, xs, k3)
        for i in range(x.size):
            xs[i] = x[i] + dt * k3[i]
        rhs(t + dt, xs, k4)
        for i in range(x.size):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return out


@njit(cache=True)
def _zoh(Phi, gu, gf, crow, x0, dt, nsteps, kf, gx, gy, toff, f_scale, f_t1, f_t2):  # noqa: ANN001, ANN201
    """The exact discretization of the linear part, x[n+1] = Phi x[n] + gu u[n] + gf F[n] (inputs held
    over the step: first order in DT for the loop), the nonlinear actuator evaluated once per step."""
    out = np.empty(nsteps)
    x = x0.copy()
    y = np.empty_like(x)
    for n in range(nsteps):
        t = n * dt
        th = 0.0
        for i in range(x.size):
            th += crow[i] * x[i]
        out[n] = th
        u, f = _inputs(t, th, kf, gx, gy, toff, f_scale, f_t1, f_t2)
        _affine_step(Phi, gu, gf, x, u, f, y)
        x[:] = y
    return out


def state_space(m: mm.Model, A: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The 6n-state model x = [xi, xi', x_1..x_4] and its input columns (actuator, force), sensor row."""
    st, n = m.structure, m.n
    q, cb = m.q, m.refc / (2.0 * m.velocity)
    Mb = st.GM - q * cb**2 * A[2]
    Cb = st.GC - q * cb * A[1]
    Kb = st.GK - q * A[0]
    Mi = np.linalg.inv(Mb)
    ns = 6 * n
    S = np.zeros((ns, ns))
    S[:n, n:2 * n] = np.eye(n)
    S[n:2 * n, :n] = -Mi @ Kb
    S[n:2 * n, n:2 * n] = -Mi @ Cb
    for lag in range(4):
        sl = slice((2 + lag) * n, (3 + lag) * n)
        S[n:2 * n, sl] = q * Mi
        S[sl, n:2 * n] = A[3 + lag]
        S[sl, sl] = -(BETAS[lag] / cb) * np.eye(n)
    _, _, bcols, _, dcols = iom._loop_arrays(m)
    crows = iom._loop_arrays(m)[0]
    bu = np.zeros(ns)
    bf = np.zeros(ns)
    bu[n:2 * n] = Mi @ bcols[:, 0]
    bf[n:2 * n] = Mi @ dcols[:, 0]
    crow = np.zeros(ns)
    crow[:n] = crows[0]
    return S, bu, bf, crow


def main(V: float, repeats: int = 3) -> None:  # noqa: N803
    deck = dr.load_deck(FIN, {"AERO.V": V})
    m = mm.build(deck)
    A, misfit = roger_fit(m.aero, m.n)
    S, bu, bf, crow = state_space(m, A)
    gx, gy = (np.asarray(a, dtype=float) for a in table_arrays(deck.find("TABLED1", 41)))
    kf = float(deck.find("GAIN", "CANCEL")["K"])
    toff = float(deck.find("SWITCH", "SW")["TOFF"])
    dfc = deck.find("DFORCE", 1)
    w = m.window

    def peer() -> np.ndarray:
        return _rk4(S, bu, bf, crow, np.zeros(S.shape[0]), w.dt, w.n, kf, gx, gy, toff,
                    float(dfc["SCALE"]), float(dfc["T1"]), float(dfc["T2"]))

    from scipy.linalg import expm

    ns = S.shape[0]
    big = expm(np.block([[S, np.c_[bu, bf]], [np.zeros((2, ns + 2))]]) * w.dt)
    Phi, gu, gf = big[:ns, :ns].copy(), big[:ns, ns].copy(), big[:ns, ns + 1].copy()

    def peer_zoh() -> np.ndarray:
        return _zoh(Phi, gu, gf, crow, np.zeros(ns), w.dt, w.n, kf, gx, gy, toff,
                    float(dfc["SCALE"]), float(dfc["T1"]), float(dfc["T2"]))

    # the comparison runs without the early stop (TIMEF DIVLIM): a divergent run stops, and its signals
    # are 0 after the stop, while the peers integrate to the end
    no_stop = {"AERO.V": V, "TIMEF.1.DIVLIM": 1e300}
    res = dr.run(dr.load_deck(FIN, no_stop))
    th_rfa, th_zoh = peer(), peer_zoh()
    t_iom = t_rfa = t_zoh = np.inf
    for _ in range(repeats):  # interleaved
        t = time.perf_counter()
        dr.run(deck)
        t_iom = min(t_iom, time.perf_counter() - t)
        t = time.perf_counter()
        peer()
        t_rfa = min(t_rfa, time.perf_counter() - t)
        t = time.perf_counter()
        peer_zoh()
        t_zoh = min(t_zoh, time.perf_counter() - t)
    z = res.time < res.zone_end
    th = res.signals["TH"]

    def nrms(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))

    half = dr.run(dr.load_deck(FIN, {**no_stop, "TIMEF.1.DT": w.dt / 2}))
    e_dt = nrms(th[z], half.signals["TH"][::2][: th.size][z])
    e_rfa = nrms(th_rfa[z], th[z])
    eig = np.linalg.eigvals(S)
    print(f"missile fin at V = {V:g} m/s, {w.n} steps of {w.dt * 1e3:g} ms, {m.n} modes; RFA: 4 lags, "
          f"{S.shape[0]} states, fit misfit {misfit:.1e} over 0 <= k <= {K_FIT:g}, "
          f"max Re(eig) {eig.real.max():.3g} 1/s, max |eig| dt {np.abs(eig).max() * w.dt:.2f} (RK4 limit ~2.8)")
    e_zoh = nrms(th_zoh[z], th[z])
    print(f"IOM (exact strips) {t_iom * 1e3:.1f} ms; RFA + numba RK4 {t_rfa * 1e3:.1f} ms ({t_rfa / t_iom:.2f}x "
          f"the IOM's time); RFA + exact discretization (ZOH) {t_zoh * 1e3:.1f} ms ({t_zoh / t_iom:.2f}x)")
    print(f"accuracy (TH nRMS over t < {toff:g} s): RFA-RK4 vs IOM {e_rfa:.2e}, RFA-ZOH vs IOM {e_zoh:.2e}, "
          f"RFA-RK4 vs RFA-ZOH {nrms(th_zoh[z], th_rfa[z]):.2e}; IOM's own discretization error (DT vs DT/2) "
          f"{e_dt:.2e}")


if __name__ == "__main__":
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    for v in SPEEDS:
        main(v)
