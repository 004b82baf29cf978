"""The missile fin's root bending moment (decks/missile_fin/femodel.py), the LOADOUT of the fin decks."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

DECKS = Path(__file__).resolve().parent.parent / "decks" / "missile_fin"


def _import(name: str):  # noqa: ANN202
    sys.path.insert(0, str(DECKS))
    try:
        return __import__(name)
    finally:
        sys.path.remove(str(DECKS))


def test_root_bending_row_is_the_static_moment_of_a_tip_load() -> None:
    """A static force at the soft fin's tip (clamped model): the root spring's moment equals
    r x F about the chord axis (the fin's equilibrium), for a normal and a spanwise-offset load."""
    if not (DECKS / "femodel.py").exists():
        pytest.skip("decks/missile_fin not present")
    fm = _import("femodel")
    fe = fm.assemble(fm.MissileParams())
    s = next(x for x in fe.params.surfaces if x.name == fm.SOFT_FIN)
    row = fm.root_bending_row(fe)
    for j, force in ((s.n_el, 3.0 * s.n), (s.n_el // 2, -2.0 * s.n + 0.5 * s.s)):
        node = f"{s.name}_{j}"
        f = np.zeros(fe.K.shape[0])
        f[[fe.dof(node, c) for c in (1, 2, 3)]] = force
        x = np.linalg.solve(fe.K, f)
        r = fe.pos[node] - fe.pos[f"{s.name}_0"]
        expected = np.cross(r, force)[0]
        assert abs(expected) > 0.1
        assert row @ x == pytest.approx(expected, rel=1e-9)


def test_root_bending_coefficients_one_per_deck_mode() -> None:
    if not (DECKS / "make_model.py").exists():
        pytest.skip("decks/missile_fin not present")
    mm = _import("make_model")
    fm = _import("femodel")
    m = mm.build()
    c = fm.root_bending_coefficients(m["fe_m"], m["mod"])
    n_modes = sum(1 for line in (DECKS / "modes.inc").read_text().splitlines() if line.startswith("MODE,"))
    assert c.shape == (n_modes,)
    assert np.max(np.abs(c)) > 1.0
