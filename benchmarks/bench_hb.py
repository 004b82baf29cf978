#!/usr/bin/env python
"""Timing of the describing-function map: `dynresp hb` on the missile fin's softening series.

The V(A) map of decks/missile_fin/fin_softening.dat (18 modes, strip aerodynamics) at the
default 40 amplitudes over the study's airspeed range (80 to 160, every 5), by continuation
(one p-k solution over 9 of the airspeeds refined by Newton, then Newton from amplitude
to amplitude) and, with ``--pk``, by a full p-k
sweep at every amplitude. Against it, one time-march run of the same deck (``dynresp run``)
times the runs a bisection sweep of the series needs (decks/missile_fin/study.yaml: 11 grid
points, bracket 80..160 to 0.5, ~10 runs each). Wall (and CPU) seconds and the ratio, measured here.
Goal: the map in under 5 s.

    python benchmarks/bench_hb.py [--pk]
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from dynresp_py.deck.deck import load_deck
from dynresp_py.model import build
from dynresp_py.solvers.hb import hb_map
from dynresp_py.solvers.iom import run_model

DECK = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "decks", "missile_fin",
                    "fin_softening.dat")


def main() -> None:
    velocities = np.linspace(80.0, 160.0, 17)
    model = build(load_deck(DECK))
    t0, c0 = time.perf_counter(), time.process_time()
    res = hb_map(model, None, velocities, method="continuation")
    t_hb, c_hb = time.perf_counter() - t0, time.process_time() - c0
    ok = np.isfinite(res.velocity)
    print(f"hb map, continuation: {len(res.amplitude)} amplitudes in {t_hb:.2f} s "
          f"(CPU {c_hb:.2f} s; {ok.sum()} with a crossing, "
          f"V {np.nanmin(res.velocity):.4g} .. {np.nanmax(res.velocity):.4g})")
    if "--pk" in sys.argv:
        t0 = time.perf_counter()
        ref = hb_map(model, None, velocities, method="pk")
        t_pk = time.perf_counter() - t0
        both = ok & np.isfinite(ref.velocity)
        dev = np.max(np.abs(res.velocity[both] / ref.velocity[both] - 1)) if both.any() else float("nan")
        print(f"hb map, p-k at every amplitude: {t_pk:.2f} s (ratio {t_pk / t_hb:.1f}); "
              f"max relative difference in V {dev:.2e}")
    run_deck = load_deck(DECK, overrides={"AERO.V": 120.0})
    run_model(build(run_deck))                      # compile and cache once, then time
    t0, c0 = time.perf_counter(), time.process_time()
    run_model(build(run_deck))
    t_run, c_run = time.perf_counter() - t0, time.process_time() - c0
    runs = 11 * (2 + math.ceil(math.log2((160.0 - 80.0) / 0.5)))
    print(f"one time-march run: {t_run:.2f} s (CPU {c_run:.2f} s); a bisection sweep of the series ~{runs} runs "
          f"= {runs * t_run:.0f} s (CPU {runs * c_run:.0f} s)")
    print(f"ratio sweep / hb map: {runs * t_run / t_hb:.0f} wall, {runs * c_run / c_hb:.0f} CPU; "
          f"goal hb map < 5 s: {'met' if t_hb < 5 else 'NOT met'} (wall), {'met' if c_hb < 5 else 'NOT met'} (CPU; "
          "the wall time counts waiting for a busy machine)")


if __name__ == "__main__":
    main()
