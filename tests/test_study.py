"""Tests of ``dynresp sweep`` (dynresp_py.study).

Two kinds:

* engine tests with a *fake runner* whose stability boundary is known in closed form
  (``V_b(a) = 300 (1 - 0.5 a / (1 + a)) + 0.5 P``): bisection, checked ends, failures, resume,
  shards, batching and linear-block reuse, without the solver;
* tests on the softening typical-section deck with the real IOM (further down), checked
  against a bisection of the independent direct time integration of ``tests/reference/section.py``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from dynresp_py.errors import DeckError
from dynresp_py.study import StudyInterrupted, load_study, merge_shards, run_study

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


# ----------------------------------------------------------------------------------------------
# fake runners (module level: they travel to worker processes)


def fake_boundary(a: float, preload: float = 0.0) -> float:
    """The exact boundary airspeed of the fake model."""
    return 300.0 * (1.0 - 0.5 * a / (1.0 + a)) + 0.5 * preload


def fake_runner(deck: str, ov: dict, cache: dict) -> tuple[str, float]:
    v = float(ov["AERO.V"]) if "AERO.V" in ov else 100.0
    a = float(ov.get("DFORCE.1.SCALE", 1.0))
    if a < 0:
        raise ValueError("negative amplitude")
    vb = fake_boundary(a, float(ov.get("PRELOAD.TH.VALUE", 0.0)))
    return ("divergent" if v > vb else "decaying"), a * v


class BlockCountingRunner:
    """Reports in ``peak`` whether this run had to build its 'linear block' (1.0) or reused it (0.0)."""

    def linear_key(self, deck: str, ov: dict) -> tuple:
        return deck, ov.get("AERO.V")

    def __call__(self, deck: str, ov: dict, cache: dict) -> tuple[str, float]:
        key = ("block", deck, ov.get("AERO.V"))
        built = key not in cache
        cache[key] = True
        return "decaying", 1.0 if built else 0.0


def write(tmp_path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


FAKE_STUDY = """\
    deck: d.dat
    series:
      - name: plain
      - name: loaded
        set: {PRELOAD.TH.VALUE: 40}
    grid:
      DFORCE.1.SCALE: [0.1, 1, 4, 10]
    boundary: {field: AERO.V, low: 100, high: 320, tol: 2%s}
    jobs: 1
    output: out/study.h5
    """


@pytest.fixture
def fake_study(tmp_path):
    """A two-series, four-amplitude boundary study for the fake runner (deck content is not read)."""
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    return write(tmp_path, "study.yaml", FAKE_STUDY % "")


@pytest.fixture
def plain_study(tmp_path):
    """:func:`fake_study` with the plain bisection (``boundary.warm_start: false``)."""
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    return write(tmp_path, "plain.yaml", FAKE_STUDY % ", warm_start: false")


def datasets(path: str) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as h:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        h.visititems(visit)
        out["@attrs"] = {k: h.attrs[k] for k in h.attrs}  # type: ignore[assignment]
    return out


def assert_same_content(a: str, b: str, ignore: tuple[str, ...] = ("runs/wall_time",),
                        ignore_attrs: tuple[str, ...] = ("study_file",)) -> None:
    """Every dataset and root attribute equal (floats exactly, NaN == NaN), except ``ignore``
    (the wall time of each run) and ``ignore_attrs`` (where the study file was)."""
    da, db = datasets(a), datasets(b)
    assert sorted(da) == sorted(db)
    for k in da:
        if k in ignore:
            continue
        if k == "@attrs":
            assert {x: str(y) for x, y in da[k].items() if x not in ignore_attrs} == \
                {x: str(y) for x, y in db[k].items() if x not in ignore_attrs}
            continue
        x, y = da[k], db[k]
        assert x.shape == y.shape, k
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=k)
        else:
            assert list(x) == list(y), k


# ----------------------------------------------------------------------------------------------
# the study file


@pytest.mark.parametrize("body, key, line", [
    ("deck: d.dat\nboundry: {}\n", "boundry", 2),
    ("deck: d.dat\nboundary: {field: AERO.V, low: 1, high: 2, tol: -1}\n", "boundary.tol", 2),
    ("deck: d.dat\nboundary:\n  field: AERO.V\n  low: 5\n  high: 2\n  tol: 1\n", "boundary.high", 5),
    ("deck: missing.dat\n", "deck", 1),
    ("deck: d.dat\ngrid:\n  DFORCE.1.SCALE: []\n", "grid.DFORCE.1.SCALE", 3),
    ("deck: d.dat\ngrid:\n  AERO: [1, 2]\n", "grid.AERO", 3),
    ("deck: d.dat\nseries:\n  - name: a\n  - name: a\n", "series[1].name", 4),
    ("deck: d.dat\nboundary: {field: AERO.V, low: 1, high: 2, tol: 1, unstable: [flutter]}\n",
     "boundary.unstable", 2),
    ("deck: d.dat\nset: {AERO.V: 3}\nboundary: {field: AERO.V, low: 1, high: 2, tol: 1}\n",
     "boundary.field", 3),
    ("deck: d.dat\njobs: 0\n", "jobs", 2),
    ("deck: [d.dat\n", None, None),
])
def test_study_errors_name_file_line_and_key(tmp_path, body, key, line):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    path = write(tmp_path, "s.yaml", body)
    with pytest.raises(DeckError) as ei:
        load_study(path)
    msg = str(ei.value)
    assert msg.startswith(path), msg
    if key is not None:
        assert f":{line}: {key}: " in msg, msg


def test_points_and_overrides(fake_study):
    spec = load_study(fake_study)
    pts = spec.points()
    assert [(p.series.name, dict(p.grid)["DFORCE.1.SCALE"]) for p in pts][:5] == [
        ("plain", 0.1), ("plain", 1), ("plain", 4), ("plain", 10), ("loaded", 0.1)]
    assert pts[4].overrides() == {"PRELOAD.TH.VALUE": 40, "DFORCE.1.SCALE": 0.1}
    assert spec.output == os.path.join(os.path.dirname(fake_study), "out", "study.h5")


def test_cli_bad_study_exits_2_without_traceback(tmp_path):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    path = write(tmp_path, "s.yaml", "deck: d.dat\nboundary: {field: AERO.V, low: 1, high: 2, tol: 0}\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, HERE]))
    cmd = [sys.executable, "-c", "from dynresp_py.cli.study import sweep_cmd; sweep_cmd()", path]
    p = subprocess.run(cmd,
                       capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL, timeout=60)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert f"{path}:2: boundary.tol: must be > 0" in p.stderr


# ----------------------------------------------------------------------------------------------
# bisection


def test_bisection_brackets_the_exact_boundary(plain_study):
    out = run_study(plain_study, runner=fake_runner)
    assert out.complete
    spec = out.spec
    with h5py.File(out.output, "r") as h:
        b, lo, hi = h["points/boundary"][()], h["points/stable"][()], h["points/unstable"][()]
        amp, ser = h["points/DFORCE.1.SCALE"][()], [s.decode() for s in h["points/series"][()]]
        steps = {k: h[f"steps/{k}"][()] for k in h["steps"]}
        runs_status = [s.decode() for s in h["runs/status"][()]]
        runs_cls = [s.decode() for s in h["runs/classification"][()]]
        runs_v = h["runs/AERO.V"][()]
        assert h["runs/error"].shape == (len(runs_status),)
    for i in range(len(b)):
        exact = fake_boundary(amp[i], 40.0 if ser[i] == "loaded" else 0.0)
        assert hi[i] - lo[i] <= spec.boundary.tol
        assert lo[i] <= exact <= hi[i]
        assert b[i] == pytest.approx(0.5 * (lo[i] + hi[i]))
    # every step's classification is stored, and agrees with the run's status
    cls = [s.decode() for s in steps["classification"]]
    for j, r in enumerate(steps["run"]):
        assert cls[j] == runs_cls[r] == ("unstable" if runs_status[r] == "divergent" else "stable")
        assert steps["value"][j] == runs_v[r]
    # per point: low, high, then ceil(log2(220/2)) = 7 bisection steps
    assert np.bincount(steps["point"]).tolist() == [9] * 8
    assert out.stats.computed == 72 and out.stats.failed == 0
    csv = open(os.path.splitext(out.output)[0] + ".csv").read().splitlines()
    assert csv[0] == "series,DFORCE.1.SCALE,boundary,stable,unstable,note" and len(csv) == 9
    assert os.path.getsize(os.path.splitext(out.output)[0] + ".png") > 5000


def test_warm_start_finds_the_plain_brackets_with_fewer_runs(fake_study, plain_study, tmp_path):
    """Every point after the first of its line starts near its neighbour's boundary, on the plain
    bisection's grid: the same final brackets (bit for bit), each around the exact boundary."""
    plain = run_study(plain_study, runner=fake_runner, output=str(tmp_path / "plain.h5"), plot=False)
    warm = run_study(fake_study, runner=fake_runner, output=str(tmp_path / "warm.h5"), plot=False)
    for i, rp in plain.results.items():
        rw = warm.results[i]
        assert (rw.stable, rw.unstable, rw.boundary) == (rp.stable, rp.unstable, rp.boundary)
        roles = [st.role for st in rw.steps]
        assert roles[:2] == (["low", "high"] if i in (0, 4) else ["warm-low", "warm-high"]), roles
    assert warm.stats.computed <= plain.stats.computed == 72  # big moves here: no saving, no loss
    with h5py.File(warm.output) as h:
        assert json.loads(h.attrs["study"])["boundary"]["warm_start"] is True
    # resume: a second pass finds every run in the file
    again = run_study(fake_study, runner=fake_runner, output=str(tmp_path / "warm.h5"), plot=False)
    assert again.stats.computed == 0 and again.stats.reused == warm.stats.computed


def test_warm_start_on_a_smooth_line_needs_few_runs(tmp_path):
    """Nine amplitudes on a smooth boundary: after the first point, the narrow bracket (5 cells of
    the final width) holds the boundary predicted from the two previous ones."""
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    amps = [0.1 * 1.25**k for k in range(9)]
    body = f"deck: d.dat\ngrid: {{DFORCE.1.SCALE: {amps}}}\n" \
           "boundary: {field: AERO.V, low: 100, high: 356, tol: 1%s}\njobs: 1\n"
    plain = run_study(write(tmp_path, "p.yaml", body % ", warm_start: false"), runner=fake_runner, plot=False)
    warm = run_study(write(tmp_path, "w.yaml", body % ""), runner=fake_runner, plot=False)
    for i, rp in plain.results.items():
        assert warm.results[i].boundary == rp.boundary
        assert rp.stable <= fake_boundary(amps[i]) <= rp.unstable
    assert plain.stats.computed == 9 * 10     # 2 ends + log2(256) bisections
    assert warm.stats.computed <= 10 + 8 * 7  # at most one move outward per later point


def test_unchecked_ends_are_reported_or_widened(tmp_path):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    base = """\
        deck: d.dat
        grid: {DFORCE.1.SCALE: [0.0, 100]}
        boundary: {field: AERO.V, low: 200, high: 280, tol: 1%s}
        jobs: 1
        """
    # a=0: boundary 300 > high (high stable); a=100: boundary 151.5 < low (low unstable)
    out = run_study(write(tmp_path, "s1.yaml", base % ""), runner=fake_runner, plot=False)
    r0, r1 = out.results[0], out.results[1]
    assert math.isnan(r0.boundary) and "high AERO.V=280 is still stable" in r0.note
    assert math.isnan(r1.boundary) and "low AERO.V=200 is already unstable" in r1.note
    assert len(r0.steps) == len(r1.steps) == 2
    out = run_study(write(tmp_path, "s2.yaml", base % ", widen: true"), runner=fake_runner, plot=False)
    exact_b = (fake_boundary(0.0), fake_boundary(100.0))
    for r, exact in zip((out.results[0], out.results[1]), exact_b, strict=True):
        assert r.stable <= exact <= r.unstable and r.unstable - r.stable <= 1.0, r
        assert "widened" in r.note
    with h5py.File(out.output) as h:
        roles = [s.decode() for s in h["steps/role"][()]]
    assert "widen-high" in roles and "widen-low" in roles


def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    path = write(tmp_path, "s.yaml", """\
        deck: d.dat
        grid: {DFORCE.1.SCALE: [1, -1, 2]}
        boundary: {field: AERO.V, low: 100, high: 320, tol: 5}
        """)
    out = run_study(path, runner=fake_runner, jobs=1, plot=False)
    assert out.stats.failed == 2  # the two end checks of the bad point
    assert math.isnan(out.results[1].boundary) and "negative amplitude" in out.results[1].note
    assert not math.isnan(out.results[0].boundary) and not math.isnan(out.results[2].boundary)
    with h5py.File(out.output) as h:
        err = [e.decode() for e in h["runs/error"][()]]
        status = [s.decode() for s in h["runs/status"][()]]
    assert sum("ValueError: negative amplitude" in e for e in err) == 2
    assert [s for s, e in zip(status, err, strict=True) if e] == ["error", "error"]


def test_grid_without_boundary(tmp_path):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    path = write(tmp_path, "s.yaml", """\
        deck: d.dat
        grid: {AERO.V: [100, 250], DFORCE.1.SCALE: [1, 10]}
        """)
    out = run_study(path, runner=fake_runner, jobs=1)
    with h5py.File(out.output) as h:
        st = [s.decode() for s in h["points/status"][()]]
        peak = h["points/peak"][()]
        assert "boundary" not in h["points"]
    assert st == ["decaying", "decaying", "divergent", "divergent"]
    np.testing.assert_allclose(peak, [100, 1000, 250, 2500])


# ----------------------------------------------------------------------------------------------
# resume, shards, executors


def test_interrupted_study_computes_only_the_missing_runs(fake_study, tmp_path):
    ref = run_study(fake_study, runner=fake_runner, output=str(tmp_path / "ref.h5"), plot=False)
    total = ref.stats.computed
    out = str(tmp_path / "resumed.h5")
    with pytest.raises(StudyInterrupted):
        run_study(fake_study, runner=fake_runner, output=out, max_runs=30, plot=False)
    with h5py.File(out) as h:
        stored = h["runs/status"].shape[0]
        assert not h.attrs["complete"]
    assert stored == 30
    again = run_study(fake_study, runner=fake_runner, output=out, plot=False)
    assert again.stats.computed == total - stored
    assert again.stats.reused == stored
    assert_same_content(out, ref.output)
    third = run_study(fake_study, runner=fake_runner, output=out, plot=False)
    assert third.stats.computed == 0


def test_sigint_interrupts_and_resumes_from_the_cli(fake_study, tmp_path):
    """A real interruption (SIGINT to the command) keeps the runs made; the rerun makes only the rest."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, HERE]), FAKE_DELAY="0.05")
    out = str(tmp_path / "cli.h5")
    cmd = [sys.executable, "-c", "from dynresp_py.cli.study import sweep_cmd; sweep_cmd()", fake_study,
           "-o", out, "--runner", "test_study:slow_fake_runner", "-j", "1"]
    p = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    import time

    t0 = time.monotonic()
    while not os.path.exists(out) and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    time.sleep(0.5)
    p.send_signal(2)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    assert "run the same command again to resume" in err and "Traceback" not in err
    with h5py.File(out) as h:
        stored = h["runs/status"].shape[0]
    assert 0 < stored < 72
    p = subprocess.run([*cmd, "-q"], env=dict(env, FAKE_DELAY="0"), capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""  # --quiet: no progress bar, no log
    ref = run_study(fake_study, runner=fake_runner, output=str(tmp_path / "ref.h5"), plot=False)
    assert_same_content(out, ref.output)


def slow_fake_runner(deck: str, ov: dict, cache: dict) -> tuple[str, float]:
    import time

    time.sleep(float(os.environ.get("FAKE_DELAY", "0")))
    return fake_runner(deck, ov, cache)


@pytest.mark.parametrize("warm", [False, True])
def test_shards_merge_to_the_same_content(fake_study, plain_study, tmp_path, warm):
    """Plain bisection: the merged file is the unsharded study's. Warm start: each shard warm-starts
    within its own points (other runs than the unsharded study's), the merge replays each shard as it
    ran, and the boundaries are the unsharded study's."""
    study = fake_study if warm else plain_study
    ref = run_study(study, runner=fake_runner, output=str(tmp_path / "ref.h5"), plot=False)
    shards = []
    for i in (1, 2, 3):
        o = run_study(study, runner=fake_runner, shard=f"{i}/3", plot=False)
        assert o.output.endswith(f"study.shard-{i}-of-3.h5")
        assert [p.index for p in o.points] == list(range(i - 1, 8, 3))
        shards.append(o.output)
    merged = str(tmp_path / "merged.h5")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, HERE]))
    p = subprocess.run([sys.executable, "-c", "from dynresp_py.cli import main; main()", "sweep", "--merge",
                        merged, *shards], capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    if warm:
        got, want = datasets(merged), datasets(ref.output)
        for k in ("points/boundary", "points/stable", "points/unstable"):
            np.testing.assert_array_equal(got[k], want[k], err_msg=k)
        stored = sum(datasets(sh)["runs/status"].shape[0] for sh in shards)
        assert got["runs/status"].shape[0] == stored  # every shard's runs, no other
    else:
        assert_same_content(merged, ref.output)
    assert os.path.exists(str(tmp_path / "merged.csv")) and os.path.exists(str(tmp_path / "merged.png"))
    with pytest.raises(DeckError, match="is a shard missing"):
        merge_shards(str(tmp_path / "bad.h5"), shards[:2])


def test_worker_processes_give_the_same_content(fake_study, tmp_path):
    a = run_study(fake_study, runner=fake_runner, jobs=1, output=str(tmp_path / "a.h5"), plot=False)
    b = run_study(fake_study, runner=fake_runner, jobs=2, output=str(tmp_path / "b.h5"), plot=False)
    assert_same_content(a.output, b.output)


def test_runs_sharing_a_linear_block_build_it_once_per_worker(tmp_path):
    write(tmp_path, "d.dat", "AERO,,1.0,1.0\n")
    vals = ", ".join(str(0.5 * k) for k in range(1, 25))
    path = write(tmp_path, "s.yaml", f"""\
        deck: d.dat
        set: {{AERO.V: 150}}
        grid: {{DFORCE.1.SCALE: [{vals}], SLIDER.1.F1: [1, 2]}}
        """)
    for jobs in (1, 2):
        out = run_study(path, runner=BlockCountingRunner(), jobs=jobs, output=str(tmp_path / f"j{jobs}.h5"),
                        plot=False)
        with h5py.File(out.output) as h:
            built = h["runs/peak"][()].sum()
        assert out.stats.computed == 48
        assert 1 <= built <= jobs, (jobs, built)


# ----------------------------------------------------------------------------------------------
# the typical section with the real IOM (decks/section), against the direct time integration

SECTION = os.path.join(ROOT, "decks", "section")
AMPS = [10.0, 150.0, 400.0]  # DFORCE.1.SCALE: peak of the 1-cosine pitch-moment pulse, N m
TOL = 0.5  # m/s
SERIES_YAML = f"""\
series:
  - name: softening
    deck: {SECTION}/section_softening.dat
  - name: hysteresis
    deck: {SECTION}/section_hysteresis.dat
  - name: hysteresis + preload
    deck: {SECTION}/section_preload.dat
grid:
  DFORCE.1.SCALE: [{", ".join(map(str, AMPS))}]
boundary: {{field: AERO.V, low: 40.0, high: 75.0, tol: {TOL}, widen: true}}
jobs: 2
"""
needs_section = pytest.mark.skipif(not os.path.exists(os.path.join(SECTION, "section_preload.dat")),
                                   reason="decks/section not generated")


@pytest.fixture(scope="module")
def section_study(tmp_path_factory):
    """The three-series boundary study of the section, run once with local worker processes."""
    d = tmp_path_factory.mktemp("section")
    path = d / "study.yaml"
    path.write_text(SERIES_YAML)
    out = run_study(str(path))
    assert out.complete and out.stats.failed == 0
    return out


def _boundaries(out) -> dict[tuple[str, float], tuple[float, float, float]]:
    return {(p.series.name, float(dict(p.grid)["DFORCE.1.SCALE"])):
            (out.results[p.index].boundary, out.results[p.index].stable, out.results[p.index].unstable)
            for p in out.points}


def _reference_unstable(V: float, scale: float) -> bool:
    """Direct integration of the state-space section (tests/reference/section.py): does the pitch
    envelope grow over the second half of the simulation zone (after the pulse, up to TOFF)?"""
    sys.path[:0] = [p for p in (HERE, SECTION) if p not in sys.path]
    import make_section as ms
    from reference import section as ref

    el = ms.element_of("softening")
    t1, t2 = ms.PULSE_T1, ms.PULSE_T2
    r = ref.simulate(V, ref.GainTable(el["x"], el["g"]), ref.OneMinusCos(scale, t1, t2), t_end=ms.TOFF,
                     dt_out=ms.DT, rtol=1e-7, method="LSODA")
    env = [q.max() for q in np.array_split(np.abs(r.alpha[r.time >= t1 + t2]), 4)]
    return bool(env[3] > env[2])


@needs_section
def test_softening_boundary_against_direct_integration(section_study):
    sys.path[:0] = [p for p in (HERE,) if p not in sys.path]
    from reference import section as ref

    b = _boundaries(section_study)
    soft = [b[("softening", a)] for a in AMPS]
    # the boundary falls as the excitation grows ...
    assert soft[0][0] > soft[1][0] + 5.0 and soft[1][0] > soft[2][0] + 5.0, soft
    # ... and at the smallest amplitude approaches the linear flutter speed of the initial stiffness
    u_f, _ = ref.flutter_speed()
    width = soft[0][2] - soft[0][1]
    assert width <= TOL
    assert abs(soft[0][0] - u_f) <= width + 0.01 * u_f, (soft[0], u_f)
    # each boundary agrees with a bisection of the direct time integration, within the
    # brackets' widths + 0.2 % (measured |bnd - rb| = 0.15, 0.05, 0.05 m/s against allowances of
    # 0.51, 0.48, 0.46 m/s; the reference's checked ends at bnd -+ 0.4 m/s hold with that margin)
    for a, (bnd, lo, hi) in zip(AMPS, soft, strict=True):
        rlo, rhi = bnd - 0.4, bnd + 0.4
        assert not _reference_unstable(rlo, a) and _reference_unstable(rhi, a), (a, bnd)
        while rhi - rlo > 0.2:
            mid = 0.5 * (rlo + rhi)
            rlo, rhi = (rlo, mid) if _reference_unstable(mid, a) else (mid, rhi)
        rb = 0.5 * (rlo + rhi)
        assert abs(bnd - rb) <= (hi - lo) + (rhi - rlo) + 0.002 * rb, (a, bnd, rb)


@needs_section
def test_hysteresis_raises_and_preload_lowers_the_boundary(section_study):
    b = _boundaries(section_study)
    for a in AMPS[1:]:
        soft, hyst, pre = (b[(s, a)] for s in ("softening", "hysteresis", "hysteresis + preload"))
        assert hyst[1] > soft[2], (a, soft, hyst)  # conclusion 3: brackets do not overlap
        assert pre[2] < hyst[1], (a, hyst, pre)  # conclusion 4
    png = os.path.splitext(section_study.output)[0] + ".png"
    assert os.path.getsize(png) > 10000


@needs_section
def test_dask_cluster_gives_the_same_content(section_study, tmp_path):
    """A real LocalCluster in its own process (scheduler there, workers in their own processes)."""
    code = ("import sys\nfrom distributed import LocalCluster\n"
            "c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)\n"
            "print(c.scheduler_address, flush=True)\nsys.stdin.read()\nc.close()\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    cluster = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True, env=env)
    try:
        address = cluster.stdout.readline().strip()
        assert address.startswith("tcp://"), address
        study = tmp_path / "study.yaml"
        study.write_text(SERIES_YAML + f"scheduler: {address}\noutput: dask.h5\n")
        out = run_study(str(study))
        assert out.stats.computed == section_study.stats.computed
        assert_same_content(out.output, section_study.output)
    finally:
        cluster.stdin.close()
        try:
            cluster.wait(timeout=30)
        except subprocess.TimeoutExpired:
            cluster.kill()


@needs_section
def test_section_shards_merge_to_the_same_content(section_study, tmp_path):
    study = tmp_path / "study.yaml"
    study.write_text(SERIES_YAML + "output: sharded.h5\n")
    shards = [run_study(str(study), shard=f"{i}/2", plot=False).output for i in (1, 2)]
    merged = merge_shards(str(tmp_path / "merged.h5"), shards, plot=False)
    assert merged.complete
    # warm starts within each shard: other runs than the unsharded study's, the same boundaries (the
    # same grid of the plain bisection; within tol is the contract)
    got, want = datasets(merged.output), datasets(section_study.output)
    for k in ("points/boundary", "points/stable", "points/unstable"):
        assert np.nanmax(np.abs(got[k] - want[k])) <= TOL, k
    assert got["runs/status"].shape[0] == sum(datasets(sh)["runs/status"].shape[0] for sh in shards)


@needs_section
def test_section_warm_start_gives_the_plain_boundaries(section_study, tmp_path):
    """The real IOM: the warm-started study (the default) against the plain bisection."""
    study = tmp_path / "plain.yaml"
    study.write_text(SERIES_YAML.replace("widen: true}", "widen: true, warm_start: false}") + "output: plain.h5\n")
    plain = run_study(str(study), plot=False)
    assert plain.complete and plain.stats.failed == 0
    worst = max(abs(section_study.results[i].boundary - r.boundary) for i, r in plain.results.items())
    assert worst <= TOL, worst
    # three far-apart amplitudes (10, 150, 400): the prediction is poor and the warm start costs a few
    # runs more than the plain bisection (87 against 81 when written); within 1.25x of it
    assert section_study.stats.computed <= 1.25 * plain.stats.computed


@needs_section
def test_iom_runs_on_one_worker_reuse_the_linear_block(tmp_path):
    """The default runner keeps LinearBlockCache per worker: a grid over the excitation at one
    airspeed builds the block once; a grid over the airspeed builds one per value."""
    from dynresp_py.study.worker import clear_worker_cache, worker_cache

    path = write(tmp_path, "s.yaml", f"""\
        deck: {SECTION}/section_softening.dat
        grid:
          AERO.V: [50.0, 55.0]
          DFORCE.1.SCALE: [10.0, 100.0, 200.0]
        jobs: 1
        """)
    clear_worker_cache()
    out = run_study(path, plot=False)
    blocks = worker_cache()["iom-linear-blocks"]
    assert out.stats.computed == 6 and out.stats.failed == 0
    assert (blocks.misses, blocks.hits) == (2, 4)
    with h5py.File(out.output) as h:
        peak = h["points/peak"][()]
    import dynresp_py as dr

    direct = dr.run(f"{SECTION}/section_softening.dat", overrides={"AERO.V": 55.0, "DFORCE.1.SCALE": 100.0})
    assert peak[4] == np.max(np.abs(direct.signals["TH"]))  # the reused block changes nothing


@needs_section
def test_a_bad_address_stops_the_study_before_any_run(tmp_path):
    path = write(tmp_path, "s.yaml", f"""\
        deck: {SECTION}/section_softening.dat
        grid: {{DFORCE.9.SCALE: [1.0, 2.0]}}
        """)
    with pytest.raises(DeckError) as ei:
        run_study(path, jobs=1)
    assert str(ei.value).startswith(path) and "DFORCE.9.SCALE" in str(ei.value)
    assert not os.path.exists(tmp_path / "s.h5")


def test_warm_cell_extrapolates_in_the_log_of_the_axis():
    from dynresp_py.study.engine import PointResult, warm_cell
    from dynresp_py.study.spec import Boundary

    b = Boundary("AERO.V", 0.0, 256.0, 1.0)  # cells of 1 m/s, N = 8

    def res(cell):
        return PointResult(0, complete=True, stable=float(cell), unstable=float(cell + 1), boundary=cell + 0.5)

    assert warm_cell(b, [res(100)]) == 100
    assert warm_cell(b, [res(100), res(90)]) == 80                    # no axis values: by position
    assert warm_cell(b, [res(100), res(90)], [1.0, 2.0, 4.0]) == 80   # geometric axis: one more log step
    assert warm_cell(b, [res(100), res(90)], [1.0, 2.0, 8.0]) == 70   # two log steps
    assert warm_cell(b, [res(100), res(90)], [-1.0, 0.0, 1.0]) == 80  # not all positive: by position
    assert warm_cell(b, [res(100), PointResult(1, complete=True)]) is None  # no boundary: plain
    assert warm_cell(b, [res(100), res(90.5)]) is None                # off the grid: plain
