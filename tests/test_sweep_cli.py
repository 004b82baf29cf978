"""``dynresp sweep`` flags through the command line: ``--scheduler``, ``--shard`` (+ ``--merge``)
and ``--retry-failed``, each compared with the same study run in-process by ``run_study``.

The runs are made by a fake runner whose boundary is known in closed form (the solver is tested
elsewhere); what is tested here is that the flags reach the engine and give the same result file.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import h5py
import pytest
from click.testing import CliRunner

from dynresp_py.cli import main
from dynresp_py.study import run_study

from .test_study import assert_same_content, fake_runner

RUNNER = "tests.test_sweep_cli:flaky_runner"
FLAG = "DYNRESP_TEST_FAIL_FLAG"


def flaky_runner(deck: str, ov: dict, cache: dict) -> tuple[str, float]:
    """fake_runner, except that amplitude 4 fails while the file named by $DYNRESP_TEST_FAIL_FLAG exists."""
    flag = os.environ.get(FLAG, "")
    if flag and os.path.exists(flag) and float(ov.get("DFORCE.1.SCALE", 1.0)) == 4.0:
        raise RuntimeError("simulated failure of one run")
    return fake_runner(deck, ov, cache)


@pytest.fixture(params=[False, True], ids=["plain", "warm"])
def warm(request: pytest.FixtureRequest) -> bool:
    """boundary.warm_start of the study."""
    return request.param


def same_points(a: str, b: str) -> None:
    """The points (boundaries and brackets) of two result files equal: with a warm start the runs a
    point makes depend on its neighbours' (a shard's, a failed one's), not the boundaries."""
    with h5py.File(a) as ha, h5py.File(b) as hb:
        for k in ("boundary", "stable", "unstable"):
            assert list(ha[f"points/{k}"][()]) == list(hb[f"points/{k}"][()]), k


@pytest.fixture
def study(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, warm: bool) -> str:
    root = str(Path(__file__).resolve().parent.parent)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv(FLAG, str(tmp_path / "fail.flag"))
    (tmp_path / "d.dat").write_text("AERO,,1.0,1.0\n")
    p = tmp_path / "study.yaml"
    p.write_text(textwrap.dedent("""\
        deck: d.dat
        grid:
          DFORCE.1.SCALE: [0.1, 1, 4, 10]
        boundary: {field: AERO.V, low: 100, high: 320, tol: 2, warm_start: %s}
        jobs: 1
        output: study.h5
        """ % ("true" if warm else "false")))
    return str(p)


@pytest.fixture
def reference(study: str, tmp_path: Path) -> str:
    return run_study(study, runner=fake_runner, output=str(tmp_path / "ref.h5"), plot=False).output


def sweep(*args: str) -> None:
    r = CliRunner().invoke(main, ["sweep", *args, "--runner", RUNNER, "--no-plot", "-q"])
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output


def test_scheduler_flag(study: str, reference: str, tmp_path: Path) -> None:
    """--scheduler ADDRESS: the runs go to a Dask LocalCluster (in-process workers)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        out = str(tmp_path / "dask.h5")
        sweep(study, "-o", out, "--scheduler", cluster.scheduler_address)
    assert_same_content(out, reference)


def test_shard_flag_and_merge(study: str, reference: str, tmp_path: Path) -> None:
    """--shard I/N writes slice I into its own file; --merge combines them into the full result."""
    shards = []
    for i in (1, 2, 3):
        sweep(study, "--shard", f"{i}/3")
        shards.append(str(tmp_path / f"study.shard-{i}-of-3.h5"))
        assert os.path.exists(shards[-1])
        with h5py.File(shards[-1]) as h:
            assert h.attrs["shard"] == f"{i}/3" and 0 < h["points/index"].shape[0] < 4
    merged = str(tmp_path / "merged.h5")
    r = CliRunner().invoke(main, ["sweep", "--merge", merged, *shards, "--no-plot", "-q"])
    assert r.exit_code == 0, r.output
    if warm:  # each shard warm-starts within its own points: other runs, the same boundaries
        same_points(merged, reference)
    else:
        assert_same_content(merged, reference)


def test_retry_failed_flag(study: str, reference: str, tmp_path: Path) -> None:
    """A failed run is stored with its error; a plain rerun reuses it (still failed); --retry-failed
    makes it again, and the file is then the same as a study that never failed."""
    flag = tmp_path / "fail.flag"
    flag.write_text("fail")
    out = str(tmp_path / "retry.h5")
    sweep(study, "-o", out)
    with h5py.File(out) as h:
        errors = [e.decode() if isinstance(e, bytes) else e for e in h["runs/error"][()]]
    assert any("simulated failure" in e for e in errors)
    flag.unlink()
    sweep(study, "-o", out)  # without --retry-failed the stored failure is reused
    with h5py.File(out) as h:
        assert any(e for e in h["runs/error"][()])
    sweep(study, "-o", out, "--retry-failed")
    if warm:  # the point after the failed one was a plain bisection: its runs stay in the file
        same_points(out, reference)
        with h5py.File(out) as h, h5py.File(reference) as r:
            assert not any(e for e in h["runs/error"][()])
            assert h["runs/status"].shape[0] >= r["runs/status"].shape[0]
    else:
        assert_same_content(out, reference)
