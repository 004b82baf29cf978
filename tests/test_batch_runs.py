"""Runs that share a linear block marched together (iom.run_models, march.march_batch,
IOMRunner.run_many). Regression tests: the batch must give what one run at a time gives (the
single run is verified against independent integrations in test_iom_vs_reference.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import dynresp_py as dr
from dynresp_py.solvers import iom
from dynresp_py.study.worker import IOMRunner, run_batch

SOFT = Path(__file__).resolve().parent.parent / "decks" / "section" / "section_softening.dat"
SCALES = (0.2, 1.0, 3.0)


def _models() -> list:
    return [dr.build_model(dr.load_deck(SOFT, {"DFORCE.1.SCALE": s})) for s in SCALES]


def test_run_models_equals_one_run_at_a_time() -> None:
    cache = iom.LinearBlockCache()
    single = [iom.run_model(m, cache=cache) for m in _models()]
    batch = iom.run_models(_models(), cache=cache)
    assert cache.misses == 1
    for a, b in zip(single, batch, strict=True):
        assert not isinstance(b, Exception), b
        assert a.status == b.status and a.stop_index == b.stop_index
        for k in a.signals:
            np.testing.assert_allclose(b.signals[k], a.signals[k], rtol=0, atol=1e-12 * np.abs(a.signals[k]).max())
        np.testing.assert_allclose(b.xi, a.xi, rtol=0, atol=1e-12 * np.abs(a.xi).max())
    # each run keeps its own excitation (the runs are not copies of one another)
    assert np.abs(batch[2].xi).max() > 10 * np.abs(batch[0].xi).max()


def test_run_models_rejects_a_run_of_another_block() -> None:
    ms = _models()[:1] + [dr.build_model(dr.load_deck(SOFT, {"AERO.V": 0.9 * _models()[0].velocity}))]
    out = iom.run_models(ms)
    assert not isinstance(out[0], Exception)
    assert isinstance(out[1], ValueError)


def test_worker_batch_uses_run_many_and_records_each_run() -> None:
    runner = IOMRunner()
    items = [("s", str(SOFT), "soft", {"DFORCE.1.SCALE": s}) for s in SCALES]
    items.append(("s", str(SOFT), "soft", {"NOSUCH.1.X": 1.0}))  # a bad address fails alone
    recs = run_batch(runner, items)
    ref = [runner(str(SOFT), ov, {}) for _, _, _, ov in items[:3]]
    for rec, r in zip(recs[:3], ref, strict=True):
        assert rec.status == r.status and rec.error == ""
        assert abs(rec.peak - r.peak) <= 1e-12 * abs(r.peak)
    assert recs[3].status == "error" and recs[3].error
