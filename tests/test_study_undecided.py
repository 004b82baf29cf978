"""Sweeps and the ``undecided`` status (study.md): an undecided run is re-run with a longer window
(up to ``boundary.max_window``), and still undecided it counts as unstable; the store keeps both runs
and every sensor's envelope figures. A fake runner stands in for the solver (its verdict is a known
function of the airspeed and the window length)."""

from __future__ import annotations

import textwrap

import h5py
import numpy as np
import pytest

from dynresp_py.study import run_study
from dynresp_py.study.worker import WINDOW_KEY, RunOutcome, scaled_window

VB = 200.0  # the fake model's boundary


def fake_undecided(deck: str, ov: dict, cache: dict) -> RunOutcome:
    """Growth rate (V - VB) / 100 1/s; a window of scale s resolves |sigma| > 0.02 / s (else undecided)."""
    v = float(ov["AERO.V"])
    s = float(ov.get(WINDOW_KEY, 1.0))
    sigma = (v - VB) / 100.0
    status = "undecided" if abs(sigma) <= 0.02 / s else ("divergent" if sigma > 0 else "decaying")
    return RunOutcome(status, v, {"TH": {"amplitude": 0.1 * v, "frequency": 5.0, "sigma": sigma},
                                  "X": {"amplitude": 2.0, "frequency": 5.0, "sigma": sigma}})


def _study(tmp_path, extra: str = "") -> str:
    (tmp_path / "d.dat").write_text("AERO,,1.0,1.0\n")
    p = tmp_path / "study.yaml"
    p.write_text(textwrap.dedent(f"""\
        deck: d.dat
        boundary: {{field: AERO.V, low: 100, high: 300, tol: 0.25{extra}}}
        jobs: 1
        output: out.h5
        """))
    return str(p)


@pytest.mark.parametrize("max_window", [4.0, 1.0])
def test_undecided_runs_are_rerun_longer_then_count_as_unstable(tmp_path, max_window) -> None:
    """A window s times longer resolves |V - VB| > 2 / s. With max_window 4 the re-runs decide down to
    VB - 0.5; closer, a still-undecided run counts as unstable: the bracket holds VB - 0.5 (the safe
    side of the boundary, by the resolution of the longest window). With 1 no re-run is made and the
    bracket holds VB - 2."""
    out = run_study(_study(tmp_path, f", max_window: {max_window:g}"), runner=fake_undecided, plot=False)
    with h5py.File(out.output, "r") as h:
        lo, hi = float(h["points/stable"][0]), float(h["points/unstable"][0])
        st = [s.decode() for s in h["runs/status"][()]]
        cls = [s.decode() for s in h["runs/classification"][()]]
        roles = [s.decode() for s in h["steps/role"][()]]
        v = h["runs/AERO.V"][()]
        amp = h["runs/envelope/TH/amplitude"][()]
        assert np.all(h["runs/envelope/X/amplitude"][()] == 2.0)
        assert np.all(h["runs/envelope/TH/frequency"][()] == 5.0)
        scale = h["runs/" + WINDOW_KEY][()] if WINDOW_KEY in h["runs"] else np.full(len(st), np.nan)
    assert hi - lo <= 0.25
    edge = VB - 2.0 / max_window
    assert lo <= edge <= hi
    np.testing.assert_allclose(amp, 0.1 * v)
    for s, c in zip(st, cls, strict=True):
        assert c == ("unstable" if s in ("divergent", "undecided") else "stable")
    if max_window > 1:
        assert "retry" in roles
        assert set(scale[~np.isnan(scale)]) <= {2.0, 4.0} and np.isnan(scale).sum() < len(scale)
        for k in np.nonzero(~np.isnan(scale))[0]:  # both runs are stored: the retry and the original
            assert any(np.isnan(scale[j]) and v[j] == v[k] for j in range(len(v)))
    else:
        assert "retry" not in roles and "undecided" in st


def test_scaled_window_moves_twf_and_every_switch(tmp_path) -> None:
    import dynresp_py as dr

    p = tmp_path / "w.dat"
    p.write_text((__import__("pathlib").Path(__file__).parent / "decks_iom" / "osc.dat").read_text())
    d = dr.load_deck(p)
    assert scaled_window(d, 2.0) == {"TIMEF.1.TWF": 32.0, "SWITCH.SW.TOFF": 20.0}
    d2 = dr.load_deck(p, overrides=scaled_window(d, 2.0))
    assert d2.all("TIMEF")[0]["TWF"] == 32.0
