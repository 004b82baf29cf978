"""Figure labelling: roots named by their dominant mode, signal units from the deck, and a
boundary plot that marks the points without a boundary (PNG files are checked to exist)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from dynresp_py.io.flutter_plot import plot_flutter, root_names
from dynresp_py.io.plots import signal_units

ROOT = Path(__file__).resolve().parent.parent


def _flutter_like(vectors: np.ndarray, f0: list[float]) -> SimpleNamespace:
    nv, _, nr = vectors.shape
    return SimpleNamespace(
        velocity=np.linspace(10, 20, nv), damping=np.full((nv, nr), -0.1), frequency=np.tile(f0, (nv, 1)),
        converged=np.ones((nv, nr), bool), crossings=np.zeros((0, 3)), divergences=np.zeros((0, 2)),
        vectors=vectors, method="PK")


def test_roots_are_named_by_their_dominant_mode(tmp_path: Path) -> None:
    v = np.zeros((3, 3, 2), complex)
    v[:, :, 0] = [0.1, 0.2, 1.0]   # root 1 is mostly mode 3
    v[:, :, 1] = [0.9j, 0.1, 0.0]  # root 2 is mostly mode 1
    res = _flutter_like(v, [4.1, 9.87])
    assert root_names(res) == ["mode 3 (4.1 Hz)", "mode 1 (9.87 Hz)"]
    w = v.copy()
    w[:, :, 1] = [0.0, 0.1, 0.9]   # two roots with the same name get their root number too
    assert root_names(_flutter_like(w, [4.1, 4.1])) == ["mode 3 (4.1 Hz), root 1", "mode 3 (4.1 Hz), root 2"]
    paths = plot_flutter(res, str(tmp_path / "f"))
    assert all(Path(p).stat().st_size > 5000 for p in paths)


def test_signal_units_follow_the_deck() -> None:
    res = SimpleNamespace(deck=str(ROOT / "decks" / "missile_fin" / "fin_hysteresis.dat"))
    u = signal_units(res)
    assert u["TH"] == "rad"                       # SENSOR on a rotation (294,4)
    assert u["MACT"].startswith("moment")         # reaches the ACTUATOR through SUM MT and SWITCH SW
    assert u["SW"].startswith("moment") and u["MT"].startswith("moment")
    assert signal_units(SimpleNamespace(deck=str(ROOT / "no_such_deck.dat"))) == {}
