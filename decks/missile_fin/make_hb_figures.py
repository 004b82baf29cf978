"""The describing-function figures (docs/figures/hb_*.png) and the check against the sweeps.

Run: ``python decks/missile_fin/make_hb_figures.py [--fin-study HB_STUDY.h5] [--section-study S.h5]``
(after ``dynresp sweep decks/missile_fin/hb_study.yaml``, which stores each series' V(A) in /hb and
the amplitude of the actuator's input at each boundary point in /points/amplitude).

* ``hb_missile.png``: V(A) and f(A) of the fin's softening, hysteresis and the two preloads
  (``dynresp hb`` over 80..160 m/s), with the study's bisection boundaries placed at their
  amplitudes when the study file is given.
* ``hb_section.png``: the same for the typical section's softening, hysteresis, preload and
  hardening decks (40..120 m/s).

Prints, for every boundary point of a study file inside the range of its series' curve, the
boundary, V(A) at the point's amplitude (interpolated in ln A) and their difference in percent.
Every number comes from ``dynresp_py.solvers.hb.hb_map`` and the study files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SECTION = HERE.parent / "section"
FIGS = HERE.parent.parent / "docs" / "figures"
FIN = {"softening": "fin_softening.dat", "softening + hysteresis": "fin_hysteresis.dat",
       "hysteresis, 0.16 M0": "fin_preload016.dat", "hysteresis, 0.8 M0": "fin_preload080.dat"}
SEC = {"softening": "section_softening.dat", "hysteresis": "section_hysteresis.dat",
       "hysteresis + preload": "section_preload.dat", "hardening": "section_hardening.dat"}


def curves(folder: Path, decks: dict[str, str], velocities: np.ndarray, amplitudes: np.ndarray | None) -> dict:
    """hb_map of every deck: name -> HBResult."""
    from dynresp_py.deck.deck import load_deck
    from dynresp_py.model import build
    from dynresp_py.solvers.hb import hb_map

    return {name: hb_map(build(load_deck(str(folder / f))), amplitudes, velocities) for name, f in decks.items()}


def study_points(path: str | None) -> dict[str, list[tuple[float, float, float, float]]]:
    """series -> [(amplitude, boundary, stable, unstable)] of a study file (empty without one)."""
    if not path:
        return {}
    import h5py

    out: dict[str, list[tuple[float, float, float, float]]] = {}
    with h5py.File(path, "r") as h:
        p = h["points"]
        ser = [s.decode() if isinstance(s, bytes) else str(s) for s in p["series"][()]]
        for i, s in enumerate(ser):
            out.setdefault(s, []).append((float(p["amplitude"][i]), float(p["boundary"][i]),
                                          float(p["stable"][i]), float(p["unstable"][i])))
    return out


def compare(res: dict, pts: dict) -> None:
    """Print the boundary against V(A) at each point's amplitude."""
    print(f"{'series':24s} {'amplitude':>10s} {'boundary':>9s} {'V(A)':>8s} {'diff %':>7s}")
    for name, rows in pts.items():
        r = res.get(name)
        if r is None:
            continue
        ok = np.isfinite(r.velocity)
        for a, vb, _lo, _hi in rows:
            if not (np.isfinite(a) and np.isfinite(vb)) or not ok.any():
                print(f"{name:24s} {a:10.4g} {vb:9.4g}   (no boundary or amplitude)")
                continue
            if not (r.amplitude[ok][0] <= a <= r.amplitude[ok][-1]):
                print(f"{name:24s} {a:10.4g} {vb:9.4g}   (outside V(A)'s amplitudes "
                      f"{r.amplitude[ok][0]:.3g}..{r.amplitude[ok][-1]:.3g})")
                continue
            v = float(np.interp(np.log(a), np.log(r.amplitude[ok]), r.velocity[ok]))
            print(f"{name:24s} {a:10.4g} {vb:9.4g} {v:8.4g} {100 * (v / vb - 1):7.2f}")


def figure(res: dict, pts: dict, path: Path, title: str, unit: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4))
    for name, r in res.items():
        ln = a1.semilogx(r.amplitude, r.velocity, "-", label=f"{name}: V(A)")
        a2.semilogx(r.amplitude, r.frequency, "-", color=ln[0].get_color(), label=name)
        rows = [q for q in pts.get(name, []) if np.isfinite(q[0]) and np.isfinite(q[1])]
        if rows:
            q = np.array(rows)
            a1.errorbar(q[:, 0], q[:, 1], yerr=[q[:, 1] - q[:, 2], q[:, 3] - q[:, 1]], fmt="o", mfc="none",
                        capsize=3, color=ln[0].get_color(), label=f"{name}: time-marching boundary")
    a1.set_xlabel(f"amplitude of the actuator's input, hinge rotation ({unit})")
    a1.set_ylabel("airspeed (m/s)")
    a2.set_xlabel(f"amplitude ({unit})")
    a2.set_ylabel("frequency of the neutral oscillation (Hz)")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    a1.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote", path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fin-study", default=None)
    ap.add_argument("--section-study", default=None)
    a = ap.parse_args()
    FIGS.mkdir(parents=True, exist_ok=True)
    fin = curves(HERE, FIN, np.linspace(80.0, 160.0, 33), np.geomspace(5e-5, 0.3, 40))
    pf = study_points(a.fin_study)
    figure(fin, pf, FIGS / "hb_missile.png", "missile fin: describing-function V(A) and the sweep", "rad")
    compare(fin, pf)
    sec = curves(SECTION, SEC, np.linspace(40.0, 120.0, 41), np.geomspace(1e-3, 0.5, 40))
    ps = study_points(a.section_study)
    figure(sec, ps, FIGS / "hb_section.png", "typical section: describing-function V(A) and the sweep", "rad")
    compare(sec, ps)
    both = {**{f"fin {k}": v for k, v in fin.items()}, **{f"section {k}": v for k, v in sec.items()}}
    for name, r in both.items():
        ok = np.isfinite(r.velocity)
        up = r.amplitude[ok][r.lco[ok] > 0]
        print(f"{name:32s} V(A) {np.nanmax(r.velocity):.4g} .. {np.nanmin(r.velocity):.4g} m/s, bias {r.bias:.4g}, "
              f"dV/dA > 0 at A = {', '.join(f'{a:.3g}' for a in up) or 'nowhere'}")


if __name__ == "__main__":
    main()
