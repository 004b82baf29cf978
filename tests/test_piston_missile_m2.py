"""The missile-fin decks at Mach 2 (decks/missile_fin_m2): regenerated text, and the linear flutter
facts docs/piston.md states (regression values of this tool's p-k on the piston strips; the
strips' piston matrices themselves are checked against closed forms in tests/test_piston.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parents[1] / "decks" / "missile_fin_m2"


def test_decks_are_what_make_decks_writes(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_m2", HERE / "make_decks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    mod.main(tmp_path)
    for f in tmp_path.iterdir():
        assert f.read_text() == (HERE / f.name).read_text(), f.name


def test_linear_fin_does_not_flutter_at_mach_2_but_the_softened_hinge_does() -> None:
    from dynresp_py.solvers.flutter import flutter

    res = flutter(str(HERE / "flutter.dat"))               # k0 = 60 Nm/rad: stable to 1500 m/s
    assert len(res.crossings) == 0
    soft = flutter(str(HERE / "flutter_hinge.dat"))        # KH = 30 Nm/rad (half of k0)
    v, f, _ = soft.crossings[0]
    assert v == pytest.approx(196.6, rel=2e-3) and f == pytest.approx(53.95, rel=2e-3)   # regression
    stiffer = flutter(str(HERE / "flutter_hinge.dat"), overrides={"CELAS2.902.K": 42.0 - 0.6})
    assert stiffer.crossings[0][0] == pytest.approx(432.6, rel=2e-3)                    # regression


def test_static_moment_lowers_the_threshold_impulse_at_mach_2() -> None:
    """docs/piston.md's study at Mach 2: a 0.4 N m impulse leaves the softening fin stable even at
    700 m/s, while under the 0.8 M0 static hinge moment the same impulse flutters above about 330 m/s
    (boundary 325-334 m/s in decks/missile_fin_m2/study.csv): runs on both sides of it."""
    import dynresp_py as dr

    def status(deck: str, v: float) -> str:
        return dr.run(dr.load_deck(HERE / deck, {"AERO.V": v, "DFORCE.1.SCALE": 0.4})).status

    assert status("fin_softening.dat", 700.0) == "decaying"
    assert status("fin_preload080.dat", 300.0) == "decaying"
    assert status("fin_preload080.dat", 360.0) == "divergent"
