"""Benchmark of the deck parser. A script, not a test: it prints figures measured in one run.

50 000 PHI lines (the mode shapes of a large model), in small fixed fields and in free fields:
the CPU time of ``parse_text`` per 1000 lines, and its growth from 5 000 to 50 000 lines (the
ratio of the times per line; near 1.0 for a parser linear in the deck's length). The best of a
few repeats is taken; CPU time of this process, so other jobs on a shared machine count less.

Run:  python benchmarks/bench_parser.py        (about half a minute)
"""

from __future__ import annotations

import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dynresp_py.deck.parser import parse_text  # noqa: E402


def deck_text(n: int, free: bool) -> str:
    rng = random.Random(3)
    rows = [[f"{rng.random():.5f}" for _ in range(6)] for _ in range(n)]
    if free:
        return "\n".join(f"PHI,{g + 1},3," + ",".join(v) for g, v in enumerate(rows))
    return "\n".join("".join(f"{f:<8s}" for f in ("PHI", str(g + 1), "3", *v)).rstrip()
                     for g, v in enumerate(rows))


def cpu_best(text: str, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.process_time()
        parse_text(text)
        best = min(best, time.process_time() - t)
    return best


if __name__ == "__main__":
    for free in (False, True):
        small, big = deck_text(5_000, free), deck_text(50_000, free)
        t_small, t_big = cpu_best(small, 5), cpu_best(big, 3)
        print(f"{'free ' if free else 'fixed'} fields: 50 000 lines {t_big:.2f} s of CPU "
              f"({t_big / 50 * 1e3:.1f} ms per 1000 lines); per-line time at 50 000 / at 5 000 lines: "
              f"{(t_big / 50_000) / (t_small / 5_000):.2f} (near 1.0: linear)")
