"""A flutter result against Nastran's FLUTTER SUMMARY tables (f06 / NASTRAN-95 .out): the crossings
side by side, point-by-point closeness of the damping and frequency curves, and an overlay figure.

Nastran prints the damping of a zero-frequency (real) root with its own convention: its g is
``2 Re(p) (REFC/2) / (V ln 2)`` (checked against the printed eigenvalues of the f06 files), this
project's is ``2 Re(p) (REFC/2) / V``; so a real root's damping written here for Nastran users is
this project's value divided by ln 2 (:func:`nastran_damping`). Oscillatory roots use
``g = 2 Re(p) / Im(p)`` in both.

Roots are paired by number: Nastran's POINT i with root i (both ordered by in-vacuo frequency).
The abscissa of a comparison is the density for PKNL results (an altitude sweep), else the airspeed.

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LN2 = float(np.log(2.0))


def nastran_damping(res: Any) -> np.ndarray:
    """The result's damping (nv, nr) in Nastran's printed convention: real roots' g divided by ln 2."""
    g = np.array(res.damping, dtype=float)
    real = np.asarray(res.frequency) <= 0
    g[real] /= LN2
    return g


def read_tables(path: str | os.PathLike[str]) -> list[Any]:
    """The FLUTTER SUMMARY tables of an f06 or .out file (DeckError when there is none)."""
    from ..importers.f06_flutter import read_flutter_summary

    return read_flutter_summary(path)


def _abscissa(res: Any) -> tuple[str, np.ndarray]:
    """('density', densities) for a PKNL result, else ('velocity', airspeeds)."""
    if getattr(res, "point_density", None) is not None:
        return "density", np.asarray(res.point_density, dtype=float)
    return "velocity", np.asarray(res.velocity, dtype=float)


def _table_x(tab: Any, what: str) -> np.ndarray:
    return np.abs(np.asarray(tab.density if what == "density" and tab.density is not None else tab.velocity))


def curve_closeness(res: Any, tables: list[Any]) -> list[dict[str, Any]]:
    """Per Nastran table (POINT): at its points that the result has too (same abscissa), the root
    whose eigenvalue p is nearest Nastran's (root identities may differ
    past a coalescence, so roots are paired point by point); max and mean |dg| (Nastran's
    convention) and the max relative frequency difference over the points where both oscillate."""
    what, x = _abscissa(res)
    gn = nastran_damping(res)
    P = np.asarray(res.eigenvalue)
    F = np.asarray(res.frequency)
    out = []
    for tab in tables:
        dg, df = [], []
        for xi, ki, gi, fi, pi in zip(_table_x(tab, what), tab.kfreq, tab.damping, tab.frequency, tab.eigenvalue,
                                      strict=True):
            if getattr(res, "root_velocity", None) is not None:    # K / KE: same k, nearest frequency
                i = int(np.argmin(np.abs(res.kfreq[:, 0] - ki)))
                if abs(res.kfreq[i, 0] - ki) > 1e-3 * ki:
                    continue
                r = int(np.argmin(np.abs(F[i] - fi)))
            else:
                i = int(np.argmin(np.abs(x - xi)))
                if abs(x[i] - xi) > 1e-5 * max(abs(xi), 1e-30):
                    continue            # compared only where the result has the same point
                r = int(np.argmin(np.abs(P[i] - pi)))
            g_here, f_here = gn[i, r], F[i, r]
            if fi > 0 and f_here > 0:
                dg.append(abs(g_here - gi))
                df.append(abs(f_here / fi - 1.0))
        if dg:
            out.append({"point": tab.point, "points": len(dg), "max_dg": float(np.max(dg)),
                        "mean_dg": float(np.mean(dg)), "max_df": float(np.max(df))})
    return out


def first_crossing(tables: list[Any]) -> tuple[float, float, float | None] | None:
    """Nastran's first crossing of g through zero along the list (velocity, Hz, density or None)."""
    best = None
    for tab in tables:
        if np.ptp(tab.kfreq) == 0 and np.ptp(np.abs(tab.velocity)) > 0 and len(tab.kfreq) > 1:
            continue    # a K table of one reduced frequency lists different roots, not one root's curve
        for c in tab.crossings():
            idx = _crossing_index(tab, c)
            if best is None or idx < best[0]:
                best = (idx, c)
    return None if best is None else best[1]


def _crossing_index(tab: Any, c: tuple[float, float, float | None]) -> float:
    """Position of a crossing along the table's list (for "first along the list")."""
    x = tab.density if c[2] is not None else tab.velocity
    val = c[2] if c[2] is not None else c[0]
    return float(np.argmin(np.abs(np.asarray(x) - val)))


def compare_text(res: Any, tables: list[Any], name: str) -> str:
    """The crossings side by side and the point-by-point closeness, as printed by --compare."""
    lines = [f"Compared with {name} ({len(tables)} FLUTTER SUMMARY tables, method {tables[0].method}):"]
    dens = getattr(res, "crossing_density", None)
    lines.append(f"  {'':14s} {'velocity':>12s} {'freq Hz':>10s} {'density':>12s}")
    if len(res.crossings):
        v, f, _ = res.crossings[0]
        d = f"{dens[0]:12.5g}" if dens is not None and len(dens) else f"{'':>12s}"
        lines.append(f"  {'dynresp':14s} {v:12.6g} {f:10.5g} {d}")
    else:
        lines.append(f"  {'dynresp':14s} no crossing")
    nc = first_crossing(tables)
    if nc is None:
        lines.append(f"  {'Nastran':14s} no crossing")
    else:
        d = f"{nc[2]:12.5g}" if nc[2] is not None else f"{'':>12s}"
        lines.append(f"  {'Nastran':14s} {nc[0]:12.6g} {nc[1]:10.5g} {d}")
        if len(res.crossings):
            dv = 100 * (res.crossings[0, 0] / nc[0] - 1)
            dfr = 100 * (res.crossings[0, 1] / nc[1] - 1)
            dd = f"{100 * (dens[0] / nc[2] - 1):+11.2f}%" if nc[2] is not None and dens is not None and len(dens) \
                else ""
            lines.append(f"  {'difference':14s} {dv:+11.2f}% {dfr:+9.2f}% {dd}")
    for c in curve_closeness(res, tables):
        lines.append(f"  Nastran point {c['point']} (nearest root here): {c['points']} points, "
                     f"|dg| max {c['max_dg']:.4f} mean {c['mean_dg']:.4f}, frequency within {100 * c['max_df']:.2f} %")
    lines.append("  (zero-frequency roots' damping in Nastran's convention: g / ln 2)")
    return "\n".join(lines)


def plot_compare(res: Any, tables: list[Any], path: str, title: str = "", label: str = "Nastran") -> str:
    """A two-panel damping / frequency figure: the result (lines) over Nastran's tables (markers)."""
    what, x = _abscissa(res)
    o = np.argsort(x)
    gn = nastran_damping(res)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 7.5), sharex=True)
    rv = getattr(res, "root_velocity", None)
    for r in range(gn.shape[1]):
        c = colors[r % len(colors)]
        xr, orr = (x, o) if rv is None else (rv[:, r], np.argsort(rv[:, r]))
        ax1.plot(xr[orr], gn[orr, r], "-", color=c, lw=1.5, label=f"dynresp root {r + 1}")
        ax2.plot(xr[orr], np.asarray(res.frequency)[orr, r], "-", color=c, lw=1.5)
    overlay_tables(ax1, ax2, tables, what, label, colors)
    ax1.axhline(0.0, color="0.5", lw=0.8)
    ax1.set_ylabel("damping g (real roots: Nastran's g / ln 2 convention)")
    ax2.set_ylabel("frequency [Hz]")
    ax2.set_xlabel("density [deck units]" if what == "density" else "airspeed V [deck units]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    ax1.legend(fontsize=7, loc="best")
    ax1.set_title(title or "Flutter against Nastran")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def overlay_tables(ax_g: Any, ax_f: Any, tables: list[Any], what: str, label: str, colors: list[str],
                   marker: str = "o") -> None:
    """Draw Nastran's tables as markers on a damping axis and a frequency axis (abscissa ``what``)."""
    for tab in tables:
        c = colors[(tab.point - 1) % len(colors)]
        xt = _table_x(tab, what)
        ax_g.plot(xt, tab.damping, marker, color=c, ms=3.5, mfc="none", label=f"{label} point {tab.point}")
        ax_f.plot(xt, tab.frequency, marker, color=c, ms=3.5, mfc="none")
