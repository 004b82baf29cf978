"""V-g and V-f figures of a flutter result (PNG, matplotlib's Agg backend), crossings marked.

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def root_names(res: Any) -> list[str]:
    """A name for each root: its dominant mode (the largest |eigenvector| component at the first
    airspeed) and its frequency there, e.g. ``mode 2 (4.1 Hz)``; ``root r`` is added when two roots
    share a dominant mode."""
    nr = res.damping.shape[1]
    vec = np.asarray(getattr(res, "vectors", np.zeros((0, 0, nr))))
    names = []
    for r in range(nr):
        f0 = float(res.frequency[0, r]) if res.frequency.size else 0.0
        if vec.ndim == 3 and vec.shape[0] and vec.shape[1]:
            m = int(np.argmax(np.abs(vec[0, :, r]))) + 1
            names.append(f"mode {m} ({f0:.3g} Hz)")
        else:
            names.append(f"root {r + 1} ({f0:.3g} Hz)")
    return [f"{nm}, root {r + 1}" if names.count(nm) > 1 else nm for r, nm in enumerate(names)]


def _figures(prefix: str, combined: bool) -> tuple[list[tuple[Any, str]], list[tuple[Any, str]]]:
    """(axes with what they show, "g" or "f"; figures with their paths)."""
    if combined:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7.5), sharex=True)
        return [(ax1, "g"), (ax2, "f")], [(fig, f"{prefix}_vgf.png")]
    f1, a1 = plt.subplots(figsize=(7, 4.5))
    f2, a2 = plt.subplots(figsize=(7, 4.5))
    return [(a1, "g"), (a2, "f")], [(f1, f"{prefix}_vg.png"), (f2, f"{prefix}_vf.png")]


def _damping_limits(res: Any) -> tuple[float, float]:
    """The V-g panel's range: the damping's, within -1..1, showing at least up to 0.1."""
    lo = np.nanmin(res.damping) if res.damping.size else -1
    hi = np.nanmax(res.damping) if res.damping.size else 1
    return (max(lo, -1.0) - 0.05, min(max(hi, 0.1), 1.0) + 0.05)


def _draw_root(ax: Any, what: str, V: np.ndarray, y: np.ndarray, osc: np.ndarray, converged: np.ndarray,
               c: str, name: str, ylim: tuple[float, float] | None) -> bool:
    """One root on one panel: oscillatory stretches solid, zero-frequency stretches (g = 2 Re(p) L / V)
    dashed, unconverged points hollow; the legend names the root only where it is drawn inside the
    axes. Returns True when a dashed stretch is visible."""
    dashed_drawn = False
    label: str | None = name
    for mask, style in ((osc, "-"), (~osc, "--")):
        visible = mask & np.isfinite(y)
        if ylim is not None:
            visible &= (y >= ylim[0]) & (y <= ylim[1])
        if not np.any(mask):
            continue
        if style == "--" and np.any(visible):
            dashed_drawn = True
        if what == "f" and style == "--":   # the zero-frequency points, joined, unlabelled
            ax.plot(V[mask], y[mask], "--", color=c, lw=1.5)
        else:
            ax.plot(V, np.where(mask, y, np.nan), style, color=c, lw=1.5,
                    label=label if np.any(visible) else None)
            if np.any(visible):
                label = None
    bad = ~np.asarray(converged, bool)
    if np.any(bad):
        ax.plot(V[bad], y[bad], "o", mfc="none", color=c, ms=4)
    return dashed_drawn


def _mark_points(ax: Any, what: str, res: Any) -> None:
    """Flutter crossings (circles, annotated with V and f) and divergence points (squares)."""
    for vc, fc, _r in res.crossings:
        y = 0.0 if what == "g" else fc
        ax.plot([vc], [y], "o", color="k", ms=8, mfc="none", mew=2)
        ax.annotate(f"V = {vc:.4g}\nf = {fc:.4g} Hz", (vc, y), textcoords="offset points", xytext=(8, 8),
                    fontsize=8)
    for vd, _r in res.divergences:
        ax.plot([vd], [0.0], "s", color="k", ms=8, mfc="none", mew=2)
        if what == "g":
            ax.annotate(f"divergence V = {vd:.4g}", (vd, 0.0), textcoords="offset points",
                        xytext=(8, -14), fontsize=8)


def _draw_panel(ax: Any, what: str, res: Any, names: list[str], colors: list[str]) -> None:
    """The V-g (``what`` "g") or V-f ("f") panel: every root, the marked points, axes and legend."""
    V = np.asarray(res.velocity)
    ylim = _damping_limits(res) if what == "g" else None
    dashed_drawn = False
    for r in range(res.damping.shape[1]):
        y = res.damping[:, r] if what == "g" else res.frequency[:, r]
        osc = np.asarray(res.frequency[:, r]) > 0
        dashed_drawn = _draw_root(ax, what, V, y, osc, res.converged[:, r], colors[r % len(colors)],
                                  names[r], ylim) or dashed_drawn
    _mark_points(ax, what, res)
    if dashed_drawn:
        ax.plot([], [], "--", color="0.4", lw=1.5, label="dashed: zero-frequency root")
    if what == "g":
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_ylabel("damping g = 2 Re p / Im p (-)")
        ax.set_ylim(*ylim)
    else:
        ax.set_ylabel("frequency [Hz]")
    ax.set_xlabel("airspeed V [deck units: m/s in SI decks]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def plot_flutter(res: Any, prefix: str, title: str | None = None, combined: bool = False) -> list[str]:
    """Write ``PREFIX_vg.png`` and ``PREFIX_vf.png`` (or one two-panel ``PREFIX_vgf.png`` when
    ``combined``); return the paths. Flutter crossings are marked with circles, divergence
    points with squares; unconverged points are drawn hollow."""
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    label = {"PK": "p-k", "G": "g-method", "K": "K method"}.get(res.method, res.method)
    ttl = title or f"Flutter ({label})"
    axes, figs = _figures(prefix, combined)
    names = root_names(res)
    for ax, what in axes:
        _draw_panel(ax, what, res, names, colors)
    axes[0][0].set_title(ttl)
    if not combined:
        axes[1][0].set_title(ttl)
    out = []
    for fig, path in figs:
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out
