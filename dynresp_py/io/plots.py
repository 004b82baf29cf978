"""Figures of a run result (``dynresp plot``): sensor time histories and LOOP hysteresis curves,
the kind of figure of the paper's figures 11-16. PNG files, matplotlib's Agg backend.

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
import re
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def signal_units(res: Any) -> dict[str, str]:
    """Units of the signals for the axis labels, from the deck's SENSOR and ACTUATOR cards when
    the deck can still be read: a sensor on a translation (components 1-3) is a length, on a
    rotation (4-6) an angle in rad, divided by s (VELO) or s^2 (ACCE); a signal applied by an
    ACTUATOR, and what reaches it through SWITCH and SUM cards, is a force (translation) or a
    moment (rotation). Deck units: SI decks give m, N,
    N m. Signals not known this way get "deck units"."""
    out: dict[str, str] = {}
    try:
        from ..deck.deck import load_deck

        deck = load_deck(str(res.deck))
    except Exception:  # noqa: BLE001 - labels only: the result file may have moved from its deck
        return out
    per = {"DISP": "", "VELO": "/s", "ACCE": "/s^2"}
    for c in deck.all("SENSOR"):
        rot = c["C"] >= 4
        out[str(c["NAME"]).upper()] = ("rad" if rot else "length, m in SI") + per.get(str(c["TYPE"]), "")
    # what feeds an ACTUATOR through SWITCH and SUM cards carries the actuator's force or moment
    feeds: dict[str, list[str]] = {}
    for c in deck.all("SWITCH"):
        feeds[str(c["NAME"]).upper()] = [str(c["IN"]).upper()]
    for c in deck.all("SUM"):
        feeds[str(c["NAME"]).upper()] = [str(g["IN"]).upper() for g in c.groups()]
    for c in deck.all("ACTUATOR"):
        unit = "moment, N m in SI" if c["C"] >= 4 else "force, N in SI"
        todo = [str(c["SIG"]).upper()]
        while todo:
            name = todo.pop()
            if name not in out:
                out[name] = unit
                todo.extend(feeds.get(name, []))
    return out


def _label(name: str, units: dict[str, str]) -> str:
    return f"{name} [{units.get(name.upper(), 'deck units')}]"


def load_names(res: Any) -> list[str]:
    """The LOADOUT outputs of a result: the /outputs entries that are not an OUTGRID DOF ``G_C``."""
    return [k for k in res.outputs if not re.fullmatch(r"\d+_\d+", k)]


def plot_result(res: Any, prefix: str) -> list[str]:
    """Write ``PREFIX_time.png`` (every sensor and LOADOUT load against time, the SWITCH time marked) and
    ``PREFIX_loop_NAME.png`` for each LOOP; returns the paths written."""
    paths: list[str] = []
    names = res.sensors or list(res.signals)[:1]
    units = signal_units(res)
    loads = load_names(res)
    curves = [(n, res.signals[n]) for n in names if n in res.signals] + [(n, res.outputs[n]) for n in loads]
    fig, axes = plt.subplots(len(curves), 1, figsize=(7, 2.2 * len(curves) + 0.6), sharex=True, squeeze=False)
    for ax, (name, y) in zip(axes[:, 0], curves, strict=True):
        ax.plot(res.time, y, lw=0.9)
        if res.zone_end < res.time[-1]:
            ax.axvline(res.zone_end, color="k", ls="--", lw=0.8, label="SWITCH (end of simulation zone)")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylabel(_label(name, units), fontsize=8)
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
        ax.set_xlabel(_label(xn, units))
        ax.set_ylabel(_label(yn, units))
        # few ticks, and a common power of ten for small or large numbers: no overlapping labels
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=6))
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-2, 3), useMathText=True)
        ax.set_title(f"LOOP {lname}", fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = f"{prefix}_loop_{lname}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
