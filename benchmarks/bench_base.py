"""This checkout against another one (an earlier commit), timed in the same run (issue 14 goals).

    git worktree add --detach ../dynresp-base 726177d       # the commit to compare against
    python benchmarks/bench_base.py ../dynresp-base [--sweep] [--repeats 3]

1. A missile-fin run (``decks/missile_fin/fin_softening.dat`` at AERO.V = 140 m/s, 18 modes, 7500
   steps) in-process: ``dynresp_py.run(deck)`` from a loaded deck, best of several runs, in a child
   process per checkout (each imports its own ``dynresp_py``); the children alternate so a load on
   the shared machine hits both alike. Goal: >= 4x faster than the base commit. Printed beside: the
   largest relative difference of the sensor signals and the modal response between the two.
2. The same for the 8000-step softening section (``decks/section/section_softening.dat`` with
   TIMEF.1.TWF = 8 s, the case of ``bench_iom.py`` [1]). Goal: >= 4x faster than the base commit
   (which the issue put as 40x against LSODA). Each round also times LSODA on the exact model of
   the section once (``bench_iom.lsoda_section``, this checkout's reference, in a child of its own), so
   both checkouts' ratios to LSODA are printed from the same run: the goal's two forms side by side.
3. With ``--sweep``: ``dynresp sweep`` of the paper's study (``decks/missile_fin/study.yaml``, the
   deck folder copied to a temporary folder for each checkout), wall time of each and the largest
   difference of the boundaries (goal: under a third of the base's wall time, boundaries equal
   within the study's ``tol``).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_iom import SOFT_OVER  # noqa: E402 - [2] times bench_iom's [1] case

CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
import numpy as np
import dynresp_py as dr
d = dr.load_deck({deck!r}, {over!r})
res = dr.run(d)
best = float("inf")
for _ in range({repeats}):
    t = time.perf_counter()
    dr.run(d)
    best = min(best, time.perf_counter() - t)
stop = getattr(res, "stop_index", -1)
# the difference is taken without the early stop (TIMEF DIVLIM, where the checkout has it): after a stop
# the inputs are 0, while a run to the end of the window carries the diverged tail, whose circular
# wrap-round in the frequency-domain rebuild changes xi from t = 0 on
try:
    cmp = dr.run(dr.load_deck({deck!r}, {{**{over!r}, "TIMEF.1.DIVLIM": 1e300}}))
except Exception:
    cmp = res
np.savez({out!r}, xi=cmp.xi, **{{"s_" + k: v for k, v in cmp.signals.items()}})
print(json.dumps({{"best": best, "status": res.status, "stop": stop}}))
"""

LSODA_CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
sys.path.insert(0, {bench!r})
import bench_iom
import dynresp_py as dr
lsoda = bench_iom.lsoda_section(dr.load_deck({deck!r}, {over!r}))
lsoda()
t = time.perf_counter()
lsoda()
print(json.dumps({{"time": time.perf_counter() - t}}))
"""


def child_env() -> dict[str, str]:
    env = os.environ.copy()
    env.pop("PYTHONPATH", None)
    return env


CASES = {
    "fin": ("decks/missile_fin/fin_softening.dat", {"AERO.V": 140.0}, "missile fin, 7500 steps"),
    "section": ("decks/section/section_softening.dat", SOFT_OVER, "softening section, 8000 steps"),
}


def _child(code: str, what: str) -> dict:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=child_env(), check=False)
    if r.returncode:
        raise SystemExit(f"{what} failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def time_case(tree: Path, case: str, out: str, repeats: int) -> dict:
    rel, over, _ = CASES[case]
    code = CHILD.format(root=str(tree), deck=str(tree / rel), over=over, out=out, repeats=repeats)
    return _child(code, f"the {case} run in {tree}")


def time_lsoda(case: str) -> float:
    """One LSODA run's time on the exact model of the section ``case`` (this checkout's reference),
    after one untimed run; one a round, as in ``bench_iom.py`` [1]."""
    rel, over, _ = CASES[case]
    code = LSODA_CHILD.format(root=str(ROOT), bench=str(ROOT / "benchmarks"), deck=str(ROOT / rel), over=over)
    return _child(code, "the LSODA reference")["time"]


def bench_case(label: str, case: str, base: Path, rounds: int, repeats: int, lsoda: bool = False) -> None:
    """One case timed in both checkouts, alternating; with ``lsoda``, LSODA on the same rounds."""
    import numpy as np

    with tempfile.TemporaryDirectory() as d:
        here, there = os.path.join(d, "here.npz"), os.path.join(d, "base.npz")
        t_new, t_old, t_ls, ratios, vs_ls = float("inf"), float("inf"), float("inf"), [], []
        for _ in range(rounds):
            old = time_case(base, case, there, repeats)["best"]
            got = time_case(ROOT, case, here, repeats)
            t_old, t_new = min(t_old, old), min(t_new, got["best"])
            ratios.append(old / got["best"])
            if lsoda:
                ls = time_lsoda(case)
                t_ls = min(t_ls, ls)
                vs_ls.append((ls / got["best"], ls / old))
        a, b = np.load(here), np.load(there)
        diff = max(float(np.max(np.abs(a[k] - b[k])) / max(np.max(np.abs(b[k])), 1e-300))
                   for k in b.files if k in a.files)
    stop = f"which this checkout makes at step {got['stop']}" if got["stop"] >= 0 else "not reached in this run"
    print(f"[{label}] {CASES[case][2]}, in-process run: this checkout {t_new * 1e3:.1f} ms, base "
          f"{t_old * 1e3:.1f} ms  ->  {t_old / t_new:.2f}x faster (goal >= 4x; per round of {rounds}: median "
          f"{float(np.median(ratios)):.2f}x); largest relative difference of the signals and xi {diff:.1e} "
          f"(compared without the early stop, {stop})")
    if lsoda:
        med_new, med_old = np.median(np.array(vs_ls), axis=0)
        print(f"[{label}] the same rounds against LSODA on the exact model ({t_ls * 1e3:.1f} ms): this checkout "
              f"{t_ls / t_new:.1f}x, base {t_ls / t_old:.1f}x faster than LSODA (goal >= 40x; per round: medians "
              f"{med_new:.1f}x and {med_old:.1f}x)")


def sweep(tree: Path, work: Path) -> tuple[float, int, dict[tuple[str, str], float]]:
    folder = work / tree.name
    shutil.copytree(tree / "decks" / "missile_fin", folder)
    out = folder / "bench_study.h5"
    cmd = [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tree)!r}); "
           "from dynresp_py.cli import main; main()", "sweep", str(folder / "study.yaml"), "-o", str(out), "--quiet"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=child_env(), cwd=folder, check=False)
    wall = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(f"dynresp sweep failed in {tree}:\n{r.stdout[-1000:]}\n{r.stderr[-2000:]}")
    with open(out.with_suffix(".csv")) as fh:
        rows = list(csv.DictReader(fh))
    import h5py

    with h5py.File(out, "r") as h:
        runs = int(h["runs/status"].shape[0])
    return wall, runs, {(row["series"], row["DFORCE.1.SCALE"]): float(row["boundary"]) for row in rows}


def bench_sweep(base: Path) -> None:
    with tempfile.TemporaryDirectory() as d:
        w_old, n_old, b_old = sweep(base, Path(d) / "base")
        w_new, n_new, b_new = sweep(ROOT, Path(d) / "here")
    diff = max((abs(b_new[k] - b_old[k]) for k in b_old if k in b_new), default=float("nan"))
    print(f"[3] missile-fin study (dynresp sweep, {len(b_new)} boundaries): this checkout {w_new:.1f} s "
          f"({n_new} runs), base {w_old:.1f} s ({n_old} runs)  ->  {w_new / w_old:.2f} of the base's wall time "
          f"(goal < 0.33); largest boundary difference {diff:.3g} m/s (the study's tol is 0.5 m/s); load average "
          f"{os.getloadavg()[0]:.1f} at the end")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", type=Path, help="a checkout of the commit to compare against")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of the two children")
    ap.add_argument("--repeats", type=int, default=5, help="runs per child (the best is kept)")
    ap.add_argument("--sweep", action="store_true", help="also time the whole study (a minute or more)")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    bench_case("1", "fin", args.base.resolve(), args.rounds, args.repeats)
    bench_case("2", "section", args.base.resolve(), args.rounds, args.repeats, lsoda=True)
    if args.sweep:
        bench_sweep(args.base.resolve())


if __name__ == "__main__":
    main()
