"""Figures of a run result (``dynresp plot``): sensor time histories and LOOP hysteresis curves,
the kind of figure of the paper's figures 11-16. PNG files, matplotlib's Agg backend."""

from __future__ import annotations

import os
import re
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load_names(res: Any) -> list[str]:
    """The LOADOUT outputs of a result: the /outputs entries that are not an OUTGRID DOF ``G_C``."""
    return [k for k in res.outputs if not re.fullmatch(r"\d+_\d+", k)]


def plot_result(res: Any, prefix: str) -> list[str]:
    """Write ``PREFIX_time.png`` (every sensor and LOADOUT load against time, the SWITCH time marked) and
    ``PREFIX_loop_NAME.png`` for each LOOP; returns the paths written."""
    paths: list[str] = []
    names = res.sensors or list(res.signals)[:1]
    loads = load_names(res)
    curves = [(n, res.signals[n]) for n in names if n in res.signals] + [(n, res.outputs[n]) for n in loads]
    fig, axes = plt.subplots(len(curves), 1, figsize=(7, 2.2 * len(curves) + 0.6), sharex=True, squeeze=False)
    for ax, (name, y) in zip(axes[:, 0], curves, strict=True):
        ax.plot(res.time, y, lw=0.9)
        if res.zone_end < res.time[-1]:
            ax.axvline(res.zone_end, color="k", ls="--", lw=0.8, label="SWITCH (end of simulation zone)")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{os.path.basename(str(res.deck))}: V = {res.velocity:g}, status {res.status}", fontsize=9)
    fig.tight_layout()
    p = f"{prefix}_time.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    for lname, (x, y) in res.loops.items():
        xn, yn = res.loop_signals.get(lname, ("x", "y"))
        fig, ax = plt.subplots(figsize=(4.6, 3.8))
        ax.plot(x, y, lw=0.8)
        ax.set_xlabel(xn)
        ax.set_ylabel(yn)
        ax.set_title(f"LOOP {lname}", fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = f"{prefix}_loop_{lname}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
