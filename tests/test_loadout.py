"""LOADOUT: a load recovered from the modal response, L = sum_j C_j xi_j, in /outputs/NAME."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.deck.deck import loads_deck
from dynresp_py.errors import DeckError

SECTION = Path(__file__).resolve().parent.parent / "decks" / "section"
K_ALPHA = 4557.922672004  # the actuator spring of section_linear.dat (GAIN MEL)


def test_section_hinge_moment_equals_the_actuator_load(tmp_path: Path) -> None:
    """The hinge moment recovered from the modes (K_alpha PHI(1,5) . xi, coefficients from the
    deck's mode shapes) equals the actuator's moment MEL = K_alpha TH computed in the march, to
    the run's closure residual (the marched and the rebuilt response agree to it)."""
    src = SECTION / "section_linear.dat"
    if not src.exists():
        pytest.skip("decks/section not present")
    shutil.copy(SECTION / "qhh_jones.h5", tmp_path)
    phi = dr.build_model(str(src)).structure.phi[(1, 5)]
    coef = K_ALPHA * phi
    text = src.read_text() + "LOADOUT,HINGE\n," + ",".join(f"{c:.15g}" for c in coef) + "\n"
    deck = tmp_path / "s.dat"
    deck.write_text(text)
    res = dr.run(str(deck))
    hinge, mel = res.outputs["HINGE"], res.signals["MEL"]
    zone = res.time < res.zone_end
    pk = np.max(np.abs(mel[zone]))
    assert pk > 100.0  # the pulse loads the hinge
    closure = res.diagnostics["closure_residual"]
    assert closure < 1e-4
    err = np.max(np.abs(hinge[zone] - mel[zone])) / pk
    assert err <= 1.01 * closure + 1e-12, (err, closure)
    out = tmp_path / "s.h5"
    res.save(str(out))
    with h5py.File(out) as f:
        assert np.array_equal(f["outputs/HINGE"][()], hinge)
    from dynresp_py.io.plots import load_names, plot_result

    assert load_names(res) == ["HINGE"]
    paths = plot_result(res, str(tmp_path / "fig"))
    assert Path(paths[0]).stat().st_size > 0


def test_loadout_needs_one_coefficient_per_mode() -> None:
    text = "MODE,1,2.0\nMODE,2,3.0\nPHI,1,3,1.0,0.5\nLOADOUT,RBM\n,1.0\n"
    with pytest.raises(DeckError) as e:
        dr.build_model(loads_deck(text, filename="l.dat"))
    assert "l.dat:4" in str(e.value) and "LOADOUT" in str(e.value) and "2 modes" in str(e.value)
