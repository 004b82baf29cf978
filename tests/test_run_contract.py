"""The `dynresp run` / `dynresp plot` commands and the result file of shared/spec/results.md."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.io.hdf5 import read_result

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "decks" / "section" / "main_demo.dat"


def dynresp(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dynresp_py", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("run") / "demo.h5"
    return out, dynresp("run", str(DEMO), "-o", str(out), "--plot")


def test_run_writes_the_result_file_of_the_contract(demo_run: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, r = demo_run
    assert r.returncode == 0, r.stderr
    assert "status" in r.stdout and "TH" in r.stdout and "closure_residual" in r.stdout
    deck = dr.load_deck(DEMO)
    n_modes = len(deck.all("MODE"))
    with h5py.File(out) as f:
        N = f["time"].shape[0]
        assert N == 4096
        for name in ("TH", "CANCEL", "MEL", "MNL", "SW"):
            assert f[f"signals/{name}"].shape == (N,)
        assert f["modal/xi"].shape == (N, n_modes)
        assert f["outputs/1_3"].shape == (N,) and f["outputs/1_5"].shape == (N,)
        zone = f["time"][()] < 2.5
        assert f["loops/STIFF/x"].shape == (zone.sum(),) and f["loops/STIFF/y"].shape == (zone.sum(),)
        for a in ("velocity", "density", "dt", "status", "version", "deck"):
            assert a in f.attrs
        assert f.attrs["status"] in ("decaying", "lco", "divergent")
        assert f.attrs["velocity"] == pytest.approx(deck.one("AERO")["V"])
        assert "closure_residual" in f["diagnostics"].attrs and "tail_ratio" in f["diagnostics"].attrs
        # the OUTGRID pitch is the PHI row times xi, and equals the rebuilt sensor
        phi = np.array([g["V"] for g in deck.all("PHI")[1].groups()])
        np.testing.assert_allclose(f["outputs/1_5"][()], f["modal/xi"][()] @ phi, atol=1e-15)
        closure = f["diagnostics"].attrs["closure_residual"]
        th = f["signals/TH"][()]
        assert np.max(np.abs(f["outputs/1_5"][()] - th)) <= closure * np.max(np.abs(th)) * (1 + 1e-9)
    for suffix in ("_time.png", "_loop_STIFF.png"):
        p = out.with_name(out.stem + suffix)
        assert p.exists() and p.stat().st_size > 5000


def test_result_reads_back_and_plot_command(demo_run: tuple[Path, subprocess.CompletedProcess[str]],
                                            tmp_path: Path) -> None:
    out, _ = demo_run
    res = read_result(out)
    assert res.status in ("decaying", "lco", "divergent") and res.sensors == ["TH"]
    assert res.loop_signals["STIFF"] == ("TH", "MEL")
    r = dynresp("plot", str(out), "-o", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "fig_time.png").exists() and (tmp_path / "fig_loop_STIFF.png").exists()
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    r = dynresp("plot", str(bad))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_api_matches_the_command_line(demo_run: tuple[Path, subprocess.CompletedProcess[str]],
                                      tmp_path: Path) -> None:
    out, _ = demo_run
    res = dr.run(str(DEMO))
    with h5py.File(out) as f:
        np.testing.assert_array_equal(res.signals["TH"], f["signals/TH"][()])
    res.save(tmp_path / "api.h5")
    with h5py.File(tmp_path / "api.h5") as f:
        np.testing.assert_array_equal(res.xi, f["modal/xi"][()])


def test_version_and_help() -> None:
    r = dynresp("--version")   # the real entry point, once
    assert r.returncode == 0 and dr.__version__ in r.stdout
    # every command's help from the same click group, in-process (one subprocess per command
    # cost ~0.4 s each and checked nothing more: `python -m dynresp_py` runs this `main`)
    from click.testing import CliRunner

    from dynresp_py.cli import main

    for cmd in ("run", "plot", "cards", "flutter", "sweep", "check", "aero", "modes"):
        res = CliRunner().invoke(main, [cmd, "--help"])
        assert res.exit_code == 0 and "Usage" in res.output, (cmd, res.output, res.exception)


def test_set_overrides_change_the_run(tmp_path: Path) -> None:
    a = dr.run(str(DEMO), overrides={"DFORCE.1.SCALE": 10.0})
    b = dr.run(str(DEMO), overrides={"DFORCE.1.SCALE": "2.0+1"})  # Nastran shorthand from text: 20.0
    # below the nonlinear range the response is linear in the amplitude (slider elements not slipping)
    zone = a.time < 2.5
    assert a.peak("TH") < 0.01
    np.testing.assert_allclose(b.signals["TH"][zone], 2.0 * a.signals["TH"][zone], rtol=0,
                               atol=1e-6 * b.peak("TH"))
