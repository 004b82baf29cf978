"""Benchmarks of the IOM core (issue 2). A script, not a test: it prints ratios measured in one run.

1. In-process time of ``dynresp_py.run`` on an 8000-step softening section deck against scipy's
   LSODA on the exact state-space model of the same section (two Jones lag states, rtol 1e-8,
   1 ms output step) -- goal: at least 20x faster (issue 14: at least 40x). Runs are interleaved
   and the best of the repeats is taken for both; since a load on the shared machine stretches a
   280-ms LSODA run more often than a 10-ms IOM run, each round's ratio (the IOM's best of 5 runs
   against one LSODA run) is printed too, as its median and quartiles.
2. The growth of the run time from 2^13 to 2^20 steps (least-squares exponent of time vs N;
   goal near 1.0; the march's divide and conquer is N log^2 N, the FFTs N log N), and of the
   march's own share of each run (timed around ``solvers.iom.march``).
3. Peak memory of a 50-mode, 2^20-step run and its save (goal < 2 GiB), measured in a child
   process: its own address space's peak (``VmHWM`` of /proc/self/status on Linux; a forked child's
   ``ru_maxrss`` would start from the parent's resident size, which [1] and [2] have grown).
4. Where a run of [1]'s case spends its time: the compiled kernels (the march's leaves and open
   tail, the linear block's solves, the scipy.fft calls) and the model's build from the deck, each
   timed around its calls in the fastest of many runs. What is left is the Python between them
   (scipy.fft's own wrapping counts with the transforms): the share that only moving the run's
   steps into compiled code would remove.

Run:  python benchmarks/bench_iom.py           (a few minutes)
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "decks" / "section"))

import dynresp_py as dr  # noqa: E402

SOFT = ROOT / "decks" / "section" / "section_softening.dat"


def best_of(fn, repeats: int) -> float:  # noqa: ANN001
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


SOFT_OVER = {"TIMEF.1.TWF": 8.0}
"""[1]'s case: the softening section over 8000 steps of 1 ms."""


def lsoda_section(deck: dr.Deck) -> Callable[[], None]:
    """LSODA (rtol 1e-8, 1 ms output step) on the exact state-space model of the section ``deck``
    (tests/reference/section.py, which shares no code with the IOM): a function that runs it once."""
    import make_section as ms  # the section's parameters (decks/section/make_section.py)

    from tests.reference import section as ref

    V = deck.one("AERO")["V"]
    dfc = deck.find("DFORCE", 1)
    x, g = ms.softening_table()
    el = ref.GainTable(tuple(x), tuple(g))
    force = ref.OneMinusCos(dfc["SCALE"], dfc["T1"], dfc["T2"])
    toff = deck.find("SWITCH", "SW")["TOFF"]
    kf = deck.find("CELAS2", 102)["K"]
    t_end = deck.one("TIMEF")["TWF"]

    def lsoda() -> None:
        ref.simulate(V, el, force, t_end=t_end, dt_out=1e-3, toff=toff, kf=kf, rtol=1e-8, method="LSODA")

    return lsoda


def bench_vs_lsoda(repeats: int = 15) -> None:
    deck = dr.load_deck(SOFT, SOFT_OVER)
    res = dr.run(deck)  # warm-up (JIT cache load)
    n_steps = res.time.size
    lsoda = lsoda_section(deck)

    t_iom, t_ls, ratios = np.inf, np.inf, []
    for _ in range(repeats):  # interleaved rounds: the IOM's best of 5 runs, then one LSODA run
        t_i = best_of(lambda: dr.run(deck), 5)
        t_l = best_of(lsoda, 1)
        t_iom, t_ls = min(t_iom, t_i), min(t_ls, t_l)
        ratios.append(t_l / t_i)
    q1, med, q3 = np.percentile(ratios, [25, 50, 75])
    print(f"[1] softening section, {n_steps} steps: dynresp_py.run {t_iom * 1e3:.1f} ms, "
          f"LSODA {t_ls * 1e3:.1f} ms  ->  {t_ls / t_iom:.1f}x faster (goal >= 40x); per round (of "
          f"{repeats}) median {med:.1f}x, quartiles {q1:.1f}x to {q3:.1f}x")


def bench_growth(repeats: int = 3) -> None:
    from dynresp_py.solvers import iom

    march = iom.march
    spent = [0.0]

    def timed_march(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202 - the march's share of each run
        t = time.perf_counter()
        out = march(*args, **kwargs)
        spent[0] = time.perf_counter() - t
        return out

    iom.march = timed_march
    ns, ts, tm = [], [], []
    try:
        for p in range(13, 21):
            n = 2**p
            deck = dr.load_deck(SOFT, {"TIMEF.1.TWF": n * 1e-3, "SWITCH.SW.TOFF": (n - 1000) * 1e-3})
            dr.run(deck)
            best, best_m = np.inf, np.inf
            for _ in range(repeats if p < 18 else 1):
                best = min(best, best_of(lambda deck=deck: dr.run(deck), 1))
                best_m = min(best_m, spent[0])
            ns.append(n)
            ts.append(best)
            tm.append(best_m)
    finally:
        iom.march = march
    for what, t_of in (("run time", ts), ("of which the march", tm)):
        slope = np.polyfit(np.log(ns), np.log(t_of), 1)[0]
        rows = ", ".join(f"2^{int(np.log2(n))}: {t * 1e3:.0f} ms" for n, t in zip(ns, t_of, strict=True))
        print(f"[2] {what} vs steps: {rows}  ->  exponent {slope:.2f} (goal near 1.0)")


PEAK = r"""
def peak_kib():
    try:
        with open("/proc/self/status") as fh:
            return int(next(ln for ln in fh if ln.startswith("VmHWM:")).split()[1])
    except (OSError, StopIteration):
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
"""

MEM_CHILD = PEAK + r"""
import sys, resource, numpy as np
sys.path.insert(0, {root!r})
import dynresp_py as dr
n = 50
rng = np.random.default_rng(1)
f = 2.0 + 3.0 * np.arange(n)
lines = [f"MODE,{{i+1}},{{f[i]:.6g}},1.0,0.02" for i in range(n)]
def row(g, c, v):
    return f"PHI,{{g}},{{c}}," + ",".join(f"{{x:.6g}}" for x in v)
lines += [row(1, 5, rng.normal(size=n)), row(1, 3, rng.normal(size=n))]
N = 2**20
lines += [f"TIMEF,1,0.0,{{N * 1e-3}},0.001", "DFORCE,1,1,3,1.0,OMCOS,0.0,0.05",
          "SENSOR,TH,1,5", "GAIN,SP,TH,-5.0", "SWITCH,SW,SP,{{0}}".format(N * 1e-3 - 10.0),
          "ACTUATOR,1,1,5,SW", "OUTGRID,1,3"]
open({deck!r}, "w").write("\n".join(lines) + "\n")
res = dr.run({deck!r})
res.save({out!r})
print(peak_kib())
"""


def bench_memory() -> None:
    with tempfile.TemporaryDirectory() as d:
        deck, out = os.path.join(d, "m50.dat"), os.path.join(d, "m50.h5")
        base = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
                               "import dynresp_py.solvers.iom\n" + PEAK + "print(peak_kib())"],
                              capture_output=True, text=True, check=True)
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", MEM_CHILD.format(root=str(ROOT), deck=deck, out=out)],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t
        if r.returncode:
            print("[3] memory run failed:", r.stderr[-2000:])
            return
        kib = int(r.stdout.split()[-1])
        kib0 = int(base.stdout.split()[-1])
        print(f"[3] 50 modes, 2^20 steps (run + save): peak RSS {kib / 2**20:.2f} GiB "
              f"(of which {kib0 / 2**20:.2f} GiB is the interpreter and imports), wall {wall:.1f} s "
              f"(goal < 2 GiB)")


def bench_split(runs: int = 300) -> None:
    import scipy.fft

    from dynresp_py.model import model as model_mod
    from dynresp_py.solvers import iom, march

    parts = {"march leaves": (march, "_leaf"), "open tail": (march, "_open"),
             "block solves": (iom, "_solve_stack"), "scipy.fft calls": (scipy.fft, ("rfft", "irfft")),
             "model build": (model_mod, "build")}
    spent: dict[str, float] = {}
    saved = []
    for part, (mod, names) in parts.items():
        for name in (names,) if isinstance(names, str) else names:
            fn = getattr(mod, name)
            saved.append((mod, name, fn))

            def timed(*args, _fn=fn, _part=part, **kwargs):  # noqa: ANN002, ANN003, ANN202
                t = time.perf_counter()
                try:
                    return _fn(*args, **kwargs)
                finally:
                    spent[_part] = spent.get(_part, 0.0) + time.perf_counter() - t

            setattr(mod, name, timed)
    try:
        deck = dr.load_deck(SOFT, SOFT_OVER)
        dr.run(deck)
        best_run, best = np.inf, {}
        for _ in range(runs):  # the parts of the fastest run (one run's split, not minima of several)
            spent.clear()
            t = time.perf_counter()
            dr.run(deck)
            t = time.perf_counter() - t
            if t < best_run:
                best_run, best = t, {part: spent.get(part, 0.0) for part in parts}
    finally:
        for mod, name, fn in saved:
            setattr(mod, name, fn)
    rows = ", ".join(f"{part} {t * 1e3:.2f} ms" for part, t in best.items())
    rest = best_run - sum(best.values())
    print(f"[4] a run of [1]'s case, {best_run * 1e3:.2f} ms (best of {runs}): {rows}; together "
          f"{1 - rest / best_run:.0%} of the run; the Python between them {rest * 1e3:.2f} ms ({rest / best_run:.0%})")


if __name__ == "__main__":
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    bench_vs_lsoda()
    bench_growth()
    bench_memory()
    bench_split()
    _ = resource
