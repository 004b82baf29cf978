"""Benchmark of the linear block (issue 14). A script, not a test: it prints ratios measured in one run.

1. The missile fin (``decks/missile_fin/fin_softening.dat`` at AERO.V = 140 m/s, 18 modes, 7500
   steps): in-process ``dynresp_py.run`` with today's linear block (the adaptive frequency sampling
   and the compiled per-frequency solve) against the previous block (every FFT frequency solved by
   ``numpy.linalg.solve`` on an (nf, n, n) stack assembled in numpy, copied below as
   ``previous_block``) -- goal: >= 4x. Printed beside: how many frequencies were solved exactly,
   the largest |dh| / max|h| and the change of the sensor output's nRMS.
2. Where the time of a run goes (load, build, block, march and the rest) for the fin and for the
   section's 8000-step softening case.

Runs are interleaved and the best of several repeats is taken, so a load on the shared machine
hits both alike.

Run:  python benchmarks/bench_block.py        (about half a minute)
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.fft as sfft

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import dynresp_py as dr  # noqa: E402
from dynresp_py.model import model as mm  # noqa: E402
from dynresp_py.solvers import iom  # noqa: E402

FIN = ROOT / "decks" / "missile_fin" / "fin_softening.dat"
SECTION = ROOT / "decks" / "section" / "section_softening.dat"


def previous_block(model: mm.Model) -> iom.LinearBlock:
    """The linear block as it was solved before: numpy stacks, every FFT frequency."""
    st, w = model.structure, model.window
    N, dt, n = w.n, w.dt, st.n
    omega = 2.0 * np.pi * np.arange(N // 2 + 1) / (N * dt)
    nf = omega.size
    crows, orders, bcols, fdofs, dcols = iom._loop_arrays(model)
    rhs = np.concatenate([bcols, dcols], axis=1).astype(complex)
    na, nd = bcols.shape[1], dcols.shape[1]
    xb = np.empty((nf, n, na), dtype=complex)
    xd = np.empty((nf, n, nd), dtype=complex)
    q = model.q
    aero = model.aero if (model.aero is not None and q > 0.0) else None
    chunk = max(16, int(iom.CHUNK_BYTES // (16 * n * n * 3)))
    kmax = 0.0
    for i0 in range(0, nf, chunk):
        om = omega[i0:i0 + chunk]
        A = -(om**2)[:, None, None] * st.GM + 1j * om[:, None, None] * st.GC + st.GK
        if aero is not None:
            k = om * model.refc / (2.0 * model.velocity)
            kmax = max(kmax, float(k[-1]))
            A -= q * aero.q_matrix(k)
        X = np.linalg.solve(A, np.broadcast_to(rhs, (A.shape[0], n, na + nd)))
        xb[i0:i0 + chunk] = X[:, :, :na]
        xd[i0:i0 + chunk] = X[:, :, na:]
    ylu_disp = np.einsum("sn,fna->fsa", crows, xb)
    ylu = ylu_disp * iom.derivative_factors(omega, orders)[:, :, None]
    h = sfft.irfft(ylu_disp, n=N, axis=0)
    coll = [np.einsum("n,fn->f", bcols[:, j].real, xb[:, :, j]) for j in range(na)]
    coll += [np.einsum("n,fn->f", dcols[:, j].real, xd[:, :, j]) for j in range(nd)]
    h_coll = sfft.irfft(np.array(coll).T, n=N, axis=0)
    frf = iom.FrequencyResponses(nf, np.arange(nf), np.concatenate([xb, xd], axis=2))
    yld = np.einsum("sn,fnd->fsd", crows, xd)
    return iom.LinearBlock(omega, frf, na, fdofs, ylu, yld, h, h_coll, crows, orders, kmax, [])


def run_with(block, deck):  # noqa: ANN001, ANN201
    saved = iom.solve_linear_block
    iom.solve_linear_block = block
    try:
        return iom.run_model(mm.build(deck))
    finally:
        iom.solve_linear_block = saved


def nrms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def bench_fin(repeats: int = 5) -> None:
    deck = dr.load_deck(FIN, {"AERO.V": 140.0})
    new = dr.run(deck)  # warm-up (JIT cache load)
    old = run_with(previous_block, deck)
    t_new = t_old = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        dr.run(deck)
        t_new = min(t_new, time.perf_counter() - t)
        t = time.perf_counter()
        run_with(previous_block, deck)
        t_old = min(t_old, time.perf_counter() - t)
    m = mm.build(deck)
    lb_new, lb_old = iom.solve_linear_block(m), previous_block(m)
    dh = np.abs(lb_new.h - lb_old.h).max() / np.abs(lb_old.h).max()
    rhs = np.concatenate(iom._loop_arrays(m)[2::2], axis=1)
    n_exact = iom.frequency_responses(m, lb_new.omega, rhs)[1]
    zone = new.time < new.zone_end
    d_out = nrms(new.signals["TH"][zone], old.signals["TH"][zone])
    print(f"[1] missile fin, {new.time.size} steps, {m.n} modes: run {t_new * 1e3:.1f} ms, previous block "
          f"{t_old * 1e3:.1f} ms  ->  {t_old / t_new:.1f}x faster (goal >= 4x); {n_exact} of "
          f"{lb_new.omega.size} frequencies solved exactly, max|dh|/max|h| = {dh:.1e}, TH nRMS change "
          f"{d_out:.1e}")


def breakdown(path: Path, over: dict, label: str, repeats: int = 5) -> None:
    deck = dr.load_deck(path, over)
    dr.run(deck)
    parts: dict[str, float] = {}

    def tick(name: str, t0: float) -> float:
        t1 = time.perf_counter()
        parts[name] = min(parts.get(name, np.inf), t1 - t0)
        return t1

    for _ in range(repeats):
        t = time.perf_counter()
        d = dr.load_deck(path, over)
        t = tick("load", t)
        m = mm.build(d)
        t = tick("build", t)
        iom.solve_linear_block(m)
        t = tick("block", t)
        cache = iom.LinearBlockCache()
        cache.get(m)
        t = time.perf_counter()
        iom.run_model(m, cache=cache)  # everything but the block
        tick("run_model without the block", t)
    print(f"[2] {label}: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in parts.items()))


if __name__ == "__main__":
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    bench_fin()
    breakdown(FIN, {"AERO.V": 140.0}, "missile fin")
    breakdown(SECTION, {"TIMEF.1.TWF": 8.0}, "section, 8000 steps")
