"""Bad input is safe: a catalogue of malformed decks and bad arguments for ``dynresp run``.

Every case must exit with status 2 (3 for a failed numerical check), print ONE message on
stderr that names the file and the line (and card and field where they apply), print no
traceback, and leave no output file behind: neither a new file nor a temporary one, and an
output file that already existed keeps its bytes.

Most cases run the click command in-process (click.testing.CliRunner); a few run the real
``dynresp`` executable in subprocesses to prove the behaviour end to end.

The deck catalogue is ``tests/decks_bad/*.dat``: each fixture says what it breaks, the
message fragments it must produce (``$ EXPECT:``) and where the message must point
(``$ AT: file:line``, relative to ``tests/decks_bad``).
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from dynresp_py.cli import main

HERE = Path(__file__).parent
BAD = HERE / "decks_bad"

GOOD = """\
$ one DOF; spring 800 in the core, cancelled in the loop; the loop's own spring -400
MODE,1,0.0,2.0,0.0
PHI,1,1,1.0
GDAMP,1,1,4.0
CELAS2,1,800.0,1,1
TIMEF,1,0.0,2.0,0.002
DFORCE,1,1,1,10.0,OMCOS,0.1,0.2
SENSOR,X,1,1
GAIN,CANCEL,X,800.0
GAIN,SPRING,X,-400.0
SUM,LOOPF,CANCEL,1.0,SPRING,1.0
SWITCH,SW,LOOPF,1.5
ACTUATOR,1,1,1,SW
"""
SENTINEL = b"an existing result file: a failed run must leave these bytes alone\n" + bytes(range(256))


def fixture_cases() -> list[tuple[str, list[str], str]]:
    out = []
    for p in sorted(BAD.glob("*.dat")):
        lines = p.read_text().splitlines()
        expect = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("$ EXPECT:")]
        at = [ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("$ AT:")]
        assert expect and len(at) == 1, f"{p.name}: needs '$ EXPECT:' and one '$ AT:' line"
        out.append((p.name, expect, at[0]))
    return out


CASES = fixture_cases()


@pytest.fixture(scope="module")
def bad_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A private copy of tests/decks_bad (default outputs land beside the deck)."""
    d = tmp_path_factory.mktemp("bad") / "decks_bad"
    shutil.copytree(BAD, d, ignore=shutil.ignore_patterns("__pycache__"))
    return d


def invoke(args: list[str], cwd: Path) -> tuple[int, str, str]:
    """The click command in-process, from ``cwd``; the root logger is restored afterwards (the
    command points it at CliRunner's stderr, which is closed when the call returns)."""
    old = os.getcwd()
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    os.chdir(cwd)
    try:
        res = CliRunner().invoke(main, args)
    finally:
        os.chdir(old)
        root.handlers[:] = handlers
        root.setLevel(level)
    assert isinstance(res.exception, SystemExit) or res.exception is None, repr(res.exception)
    return res.exit_code, res.stdout, res.stderr


def assert_one_message(stderr: str, stdout: str, prefix: str = "error: ") -> str:
    assert "Traceback" not in stderr + stdout
    msg = stderr.strip()
    assert msg, "no message on stderr"
    assert "\n" not in msg, f"more than one line on stderr:\n{stderr}"
    assert msg.startswith(prefix), msg
    return msg[len(prefix):]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def assert_rejected(args: list[str], cwd: Path, out: Path, status: int = 2, prefix: str = "error: ") -> str:
    """Run twice: with no file at ``out``, then with an existing one; nothing may change on disk."""
    before = snapshot(cwd)
    code, so, se = invoke([*args, "-o", str(out)], cwd)
    assert code == status, (code, se)
    msg = assert_one_message(se, so, prefix)
    assert not out.exists()
    assert snapshot(cwd) == before, "the run left or changed files"
    out.write_bytes(SENTINEL)
    code2, so2, se2 = invoke([*args, "-o", str(out)], cwd)
    assert (code2, se2) == (code, se)
    assert out.read_bytes() == SENTINEL
    out.unlink()
    return msg


# --- the fixture catalogue --------------------------------------------------------------------------


@pytest.mark.parametrize("name, expect, at", CASES, ids=[c[0] for c in CASES])
def test_bad_deck_fixture(bad_dir: Path, tmp_path: Path, name: str, expect: list[str], at: str) -> None:
    msg = assert_rejected(["run", name], bad_dir, tmp_path / "out.h5")
    assert msg.startswith(at + ": "), f"{name}: expected the message at {at}, got: {msg}"
    for e in expect:
        assert e in msg, f"{name}: {e!r} not in {msg!r}"
    # the default output (DECK.h5 beside the deck) is not created either
    before = snapshot(bad_dir)
    code, _, se = invoke(["run", name], bad_dir)
    assert code == 2 and snapshot(bad_dir) == before


def test_catalogue_size() -> None:
    assert len(CASES) >= 30


# --- QHHFILE problems (small HDF5 files written here) ------------------------------------------------


def _qhh_deck(tmp_path: Path, path: str) -> Path:
    d = tmp_path / "deck.dat"
    d.write_text(GOOD + "AERO,0,10.0,1.2,1.0\nQHHFILE," + path + "\n")
    return d


def _write_h5(path: Path, **data: np.ndarray) -> None:
    with h5py.File(path, "w") as f:
        for k, v in data.items():
            f.create_dataset(k, data=v)


QHH_LINE = len(GOOD.splitlines()) + 2


@pytest.mark.parametrize("kind, fragments", [
    ("missing", ["no such file", "nothere.h5"]),
    ("shape", ["qhh in", "has shape (3, 2, 2); expected (3, 1, 1) for 1 modes"]),
    ("no_k0", ["must contain k = 0", "its lowest k is 0.1"]),
    ("no_datasets", ["must hold datasets 'k' and 'qhh'"]),
    ("not_hdf5", ["cannot read", "as HDF5"]),
    ("k_order", ["must increase strictly"]),
    ("nan", ["holds NaN or Inf"]),
])
def test_qhhfile_problems(tmp_path: Path, kind: str, fragments: list[str]) -> None:
    k = np.array([0.0, 0.1, 0.2])
    q1 = np.ones((3, 1, 1), dtype=complex)
    name = "q.h5"
    if kind == "missing":
        name = "sub/nothere.h5"
    elif kind == "shape":
        _write_h5(tmp_path / name, k=k, qhh=np.ones((3, 2, 2), dtype=complex))
    elif kind == "no_k0":
        _write_h5(tmp_path / name, k=k + 0.1, qhh=q1)
    elif kind == "no_datasets":
        _write_h5(tmp_path / name, kk=k, q=q1)
    elif kind == "not_hdf5":
        (tmp_path / name).write_text("not an HDF5 file\n")
    elif kind == "k_order":
        _write_h5(tmp_path / name, k=np.array([0.0, 0.2, 0.1]), qhh=q1)
    elif kind == "nan":
        _write_h5(tmp_path / name, k=k, qhh=q1 * np.array([1.0, np.nan, 1.0])[:, None, None])
    deck = _qhh_deck(tmp_path, name)
    msg = assert_rejected(["run", deck.name], tmp_path, tmp_path / "out.h5")
    assert msg.startswith(f"deck.dat:{QHH_LINE}: QHHFILE field 2 (PATH): "), msg
    for f in fragments:
        assert f in msg, msg


# --- files that are not decks ---------------------------------------------------------------------------


@pytest.mark.parametrize("kind, fragment", [
    ("missing", "no such deck file"),
    ("folder", "is a folder"),
    ("binary", "binary file (NUL byte), not a deck"),
    ("latin1", "not UTF-8 text"),
    ("hdf5", "binary file"),
    ("empty", "no MODE card"),
])
def test_not_a_deck(tmp_path: Path, kind: str, fragment: str) -> None:
    p = tmp_path / "deck.dat"
    if kind == "folder":
        p.mkdir()
    elif kind == "binary":
        p.write_bytes(b"MODE,1,1.0\n\x00\x01\x02\xff\n" + GOOD.encode())
    elif kind == "latin1":
        p.write_bytes(GOOD.replace("$ one DOF", "$ caf\u00e9 DOF").encode("latin-1"))
    elif kind == "hdf5":
        _write_h5(p, k=np.zeros(3))
    elif kind == "empty":
        p.write_text("$ nothing but a comment\n\n")
    msg = assert_rejected(["run", "deck.dat"], tmp_path, tmp_path / "out.h5")
    assert msg.startswith("deck.dat"), msg
    assert fragment in msg, msg
    if kind in ("binary", "latin1"):
        assert msg.startswith("deck.dat:1: " if kind == "latin1" else "deck.dat:2: "), msg


# --- bad arguments ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("sets, start, fragments", [
    (["NOPE.V=1"], "deck.dat: ", ["unknown card NOPE", "addressable cards in this deck: ACTUATOR"]),
    (["GAIN.SPRING.KK=1"], "deck.dat: ", ["GAIN has no field KK; valid: NAME, IN, K"]),
    (["GAIN.SPRNG.K=1"], "deck.dat: ", ["no GAIN with NAME SPRNG (the deck has CANCEL, SPRING)"]),
    (["GAIN.K=1"], "deck.dat: ", ["the deck has 2 GAIN cards", "valid: GAIN.CANCEL.NAME"]),
    (["AERO.V=1"], "deck.dat: ", ["the deck has no AERO card"]),
    (["PHI.1.1.V1=2"], "deck.dat: ", ["bad field address"]),
    (["GAIN.SPRING.K=stiff"], "deck.dat:10: GAIN field 4 (K): ", ["expected a real number, got 'stiff'"]),
    (["TIMEF.1.DT=-1"], "deck.dat:6: TIMEF field 5 (DT): ", ["must be > 0"]),
    (["SENSOR.X.TYPE=POS"], "deck.dat:8: SENSOR field 5 (TYPE): ", ["expected DISP, VELO or ACCE"]),
    (["SUM.LOOPF.IN2=SPRNG"], "deck.dat:11: SUM field 5 (IN2): ", ["unknown signal SPRNG",
                                                                  "did you mean SPRING"]),
    (["TIMEF.1.DT=1.-9"], "deck.dat:6: TIMEF field 5 (DT): ", ["more than 2^24"]),
    (["GAIN.SPRING.K"], "--set GAIN.SPRING.K: ", ["expected ADDRESS=VALUE"]),
    (["=1"], "--set =1: ", ["expected ADDRESS=VALUE"]),
    (["AERO.V=1", "GAIN.SPRING.K=1"], "deck.dat: ", ["the deck has no AERO card"]),
])
def test_bad_set(tmp_path: Path, sets: list[str], start: str, fragments: list[str]) -> None:
    (tmp_path / "deck.dat").write_text(GOOD)
    args = ["run", "deck.dat"]
    for s in sets:
        args += ["--set", s]
    msg = assert_rejected(args, tmp_path, tmp_path / "out.h5")
    assert msg.startswith(start), msg
    for f in fragments:
        assert f in msg, msg


def test_bad_output_paths(tmp_path: Path) -> None:
    (tmp_path / "deck.dat").write_text(GOOD)
    (tmp_path / "folder").mkdir()
    before = snapshot(tmp_path)
    for out, fragment in (("folder", "folder: is a folder"),
                          ("deck.dat", "deck.dat: the result file would overwrite the input deck"),
                          ("deck.dat/r.h5", "deck.dat/r.h5: cannot write the result file")):
        code, so, se = invoke(["run", "deck.dat", "-o", out], tmp_path)
        assert code == 2, se
        assert assert_one_message(se, so).startswith(fragment), se
        assert snapshot(tmp_path) == before


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    (tmp_path / "deck.dat").write_text(GOOD)
    for args in (["run"], ["run", "deck.dat", "--set"], ["run", "deck.dat", "--frobnicate"]):
        code, so, se = invoke(args, tmp_path)
        assert code == 2 and "Traceback" not in se and "Error:" in se, (args, se)
    assert not (tmp_path / "deck.h5").exists()


# --- exit 3: a numerical check; exit 0: success ------------------------------------------------------------


def test_unstable_core_exit_3(tmp_path: Path) -> None:
    """A negative CELAS2 that leaves the core with negative stiffness: statically unstable."""
    (tmp_path / "deck.dat").write_text(GOOD.replace("CELAS2,1,800.0,1,1", "CELAS2,1,-800.0,1,1"))
    msg = assert_rejected(["run", "deck.dat"], tmp_path, tmp_path / "out.h5", status=3,
                          prefix="numerical check failed: ")
    assert "unstable" in msg and "fictitious spring" in msg and "CELAS2" in msg, msg
    # the same through --set on the good deck
    (tmp_path / "good.dat").write_text(GOOD)
    msg2 = assert_rejected(["run", "good.dat", "--set", "CELAS2.1.K=-800.0"], tmp_path, tmp_path / "o2.h5",
                           status=3, prefix="numerical check failed: ")
    assert "fictitious spring" in msg2


def test_core_without_stiffness_exit_3(tmp_path: Path) -> None:
    (tmp_path / "deck.dat").write_text(GOOD.replace("CELAS2,1,800.0,1,1\n", ""))
    msg = assert_rejected(["run", "deck.dat"], tmp_path, tmp_path / "out.h5", status=3,
                          prefix="numerical check failed: ")
    assert "fictitious spring" in msg


def test_success_exit_0_replaces_output(tmp_path: Path) -> None:
    (tmp_path / "deck.dat").write_text(GOOD)
    out = tmp_path / "out.h5"
    out.write_bytes(SENTINEL)
    code, so, se = invoke(["run", "deck.dat", "-o", "out.h5", "--set", "GAIN.SPRING.K=-3.5+2"], tmp_path)
    assert code == 0, se
    assert "Traceback" not in se and "written" in so
    with h5py.File(out, "r") as f:
        assert f["signals/X"].shape == (1000,) and f.attrs["status"] in ("decaying", "lco", "divergent", "undecided")
        assert "GAIN.SPRING.K" in f.attrs["overrides"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deck.dat", "out.h5"]   # no temporary left


# --- end to end through the real executable (a few, in parallel) ---------------------------------


def _exe() -> list[str]:
    exe = shutil.which("dynresp")
    return [exe] if exe else [sys.executable, "-c", "from dynresp_py.cli import main; main()"]


def test_subprocess_end_to_end(tmp_path: Path) -> None:
    shutil.copytree(BAD, tmp_path / "bad", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "good.dat").write_text(GOOD)
    (tmp_path / "unstable.dat").write_text(GOOD.replace("CELAS2,1,800.0,1,1", "CELAS2,1,-800.0,1,1"))
    (tmp_path / "existing.h5").write_bytes(SENTINEL)
    runs = {
        "bad_choice": (["run", "bad/bad_choice.dat", "-o", "existing.h5"], 2,
                       "error: bad/bad_choice.dat:9: DFORCE field 6 (TYPE): expected OMCOS, SINE, STEP, TABLE or "
                       "RANDOM, got 'OMCS'"),
        "include": (["run", "bad/include_bad_card.dat", "-o", "new.h5"], 2,
                    "error: bad/sub/bad.inc:3: GAIN field 4 (K): expected a real number, got '-4x0.0'"),
        "set": (["run", "good.dat", "--set", "SLIDER.HYS.K2=1", "-o", "existing.h5"], 2,
                "error: good.dat: --set SLIDER.HYS.K2: the deck has no SLIDER card"),
        "unstable": (["run", "unstable.dat", "-o", "existing.h5"], 3, "numerical check failed: "),
    }
    env = dict(os.environ)
    env.pop("DYNRESP_DEBUG", None)
    procs = {k: subprocess.Popen([*_exe(), *a], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, env=env) for k, (a, _, _) in runs.items()}
    for k, p in procs.items():
        so, se = p.communicate(timeout=300)
        _, status, start = runs[k]
        assert p.returncode == status, (k, p.returncode, se)
        assert "Traceback" not in se + so
        assert len(se.strip().splitlines()) == 1, (k, se)
        assert se.strip().startswith(start), (k, se)
    assert (tmp_path / "existing.h5").read_bytes() == SENTINEL
    assert not (tmp_path / "new.h5").exists()
    assert not list(tmp_path.glob(".tmp-*")) and not list(tmp_path.glob("*.h5.*"))


# --- a failure while writing never leaves a partial file -------------------------------------------------


def test_write_failure_leaves_no_partial_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "deck.dat").write_text(GOOD)
    out = tmp_path / "out.h5"
    real = h5py.Group.create_dataset
    calls = {"n": 0}

    def failing(self: h5py.Group, *a: object, **k: object) -> object:
        calls["n"] += 1
        if calls["n"] == 3:          # half-way through the result file
            raise OSError(28, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    for existing in (False, True):
        calls["n"] = 0
        if existing:
            out.write_bytes(SENTINEL)
        code, so, se = invoke(["run", "deck.dat", "-o", "out.h5"], tmp_path)
        assert code == 2, se
        msg = assert_one_message(se, so)
        assert msg.startswith("out.h5: cannot write the result file: No space left on device"), msg
        assert calls["n"] == 3
        assert (out.read_bytes() == SENTINEL) if existing else not out.exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == (["deck.dat", "out.h5"] if existing
                                                              else ["deck.dat"])
