"""Parametric studies (``dynresp sweep``) and deck-suite regression checks (``dynresp check``).

Python API::

    from dynresp_py.study import run_study, merge_shards
    out = run_study("study.yaml", jobs=2)          # or scheduler="tcp://host:8786"
    out.results[0].boundary, out.stats.computed, out.output

See ``docs/studies.md`` for the study file and the result layout.

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import logging
import multiprocessing
import os
import sys
from dataclasses import dataclass
from typing import Any

from ..errors import DeckError, UsageError
from .engine import (
    Engine,
    InlineExecutor,
    MissingRuns,
    PointResult,
    RunStore,
    Stats,
    StudyInterrupted,
    run_key,
)
from .spec import Point, StudySpec, load_study, spec_from_canonical
from .store import hb_curves, point_amplitudes, read_runs, write_csv, write_plot, write_result
from .worker import IOMRunner, RunRecord, clear_worker_cache

__all__ = [
    "IOMRunner", "MissingRuns", "PointResult", "RunRecord", "StudyInterrupted", "StudyOutcome", "StudySpec",
    "load_study", "merge_shards", "parse_shard", "run_key", "run_study",
]

log = logging.getLogger("dynresp.study")


@dataclass
class StudyOutcome:
    """The result of :func:`run_study` / :func:`merge_shards`: ``results`` by point index."""

    spec: StudySpec
    points: list[Point]
    results: dict[int, PointResult]
    stats: Stats
    output: str
    complete: bool


class _Progress:
    """A tqdm bar of runs, done and left, on stderr (quiet when disabled)."""

    def __init__(self, enabled: bool):
        self.n = 0
        self.total = 0
        self.bar = None
        if enabled:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread (worker processes are forked)
            tty = sys.stderr.isatty()
            self.bar = tqdm(total=0, unit="run", file=sys.stderr, dynamic_ncols=tty, ascii=not tty,
                            mininterval=0.2 if tty else 10.0, desc="runs",
                            bar_format="{desc}: {n_fmt} done{postfix} |{bar}| {elapsed}<{remaining}")
            self.bar.set_postfix_str("0 left", refresh=False)

    def update(self, k: int) -> None:
        self.n += k
        if self.bar is not None:
            self.bar.set_postfix_str(f"{max(0, self.total - self.n)} left", refresh=False)
            self.bar.update(k)

    def refresh(self) -> None:
        if self.bar is not None:
            self.bar.total = self.total
            self.bar.set_postfix_str(f"{max(0, self.total - self.n)} left", refresh=False)
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def parse_shard(text: str) -> tuple[int, int]:
    """``"I/N"`` (1 <= I <= N) -> (I, N); a bad value is a :class:`~dynresp_py.errors.UsageError`."""
    try:
        a, b = text.split("/")
        i, n = int(a), int(b)
    except ValueError:
        raise UsageError(f"expected I/N with whole numbers, e.g. 2/8, got {text!r}", option="--shard") from None
    if n < 1 or not 1 <= i <= n:
        raise UsageError(f"expected 1 <= I <= N, got {text!r}", option="--shard")
    return i, n


def shard_points(points: list[Point], i: int, n: int) -> list[Point]:
    """Shard I of N: the points whose index is I-1 modulo N (deterministic, balanced over the grid)."""
    return [p for p in points if p.index % n == i - 1]


def _companions(output: str) -> tuple[str, str]:
    stem = os.path.splitext(output)[0]
    return stem + ".csv", stem + ".png"


def _local_factory(jobs: int) -> Any:
    if jobs <= 1:
        return InlineExecutor
    ctx = multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None

    def make() -> cf.Executor:
        return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=clear_worker_cache)

    return make


def _select_shard(spec: StudySpec, shard: str | tuple[int, int] | None,
                  output: str | None) -> tuple[list[Point], str, str]:
    """(points, shard text "I/N" or "", output file) of a study or of one shard of it."""
    points = spec.points()
    if shard is None:
        return points, "", spec.output
    i, n = parse_shard(shard) if isinstance(shard, str) else shard
    out = spec.output if output is not None else f"{os.path.splitext(spec.output)[0]}.shard-{i}-of-{n}.h5"
    return shard_points(points, i, n), f"{i}/{n}", out


def _open_store(out: str, digests: dict[str, str], retry_failed: bool) -> RunStore:
    """The runs already in ``out`` (none when it does not exist), without stale or (``retry_failed``)
    failed ones."""
    if not os.path.exists(out):
        return RunStore()
    recs, attrs = read_runs(out)
    store = RunStore(_drop_stale(recs, attrs, digests))
    if retry_failed:
        k = store.drop_failed()
        if k:
            log.info("%d failed run(s) will be made again", k)
    log.info("resuming from %s: %d run(s) stored", out, len(store))
    return store


def _validate_series(spec: StudySpec, points: list[Point], runner: Any) -> None:
    """Let the runner check each series' deck with its first point's overrides before any run (a
    mistake is a DeckError naming the series and the study file)."""
    validate = getattr(runner, "validate", None)
    if validate is None:
        return
    for s in spec.series:
        pts = [p for p in points if p.series is s]
        if pts:
            ov = pts[0].overrides()
            if spec.boundary is not None:
                ov[spec.boundary.field] = spec.boundary.low
            try:
                validate(s.deck, ov)
            except DeckError as e:
                who = f"series {s.name!r}, " if s.name else ""
                raise DeckError(f"{who}{e}", file=spec.source) from None


def _executor(spec: StudySpec, jobs: int | None, scheduler: str | None) -> tuple[Any, int, Any]:
    """(executor factory, capacity, Dask client or None): a Dask scheduler when one is named (here
    or in the study), else ``jobs`` local worker processes (default: the study's, else the cores)."""
    scheduler = scheduler if scheduler is not None else spec.scheduler
    if not scheduler:
        njobs = jobs if jobs is not None else (spec.jobs or os.cpu_count() or 1)
        return _local_factory(njobs), njobs, None
    try:
        from distributed import Client

        client = Client(scheduler, timeout="20s", set_as_default=False)
    except OSError as e:
        raise UsageError(f"cannot reach the Dask scheduler at {scheduler}: {e}", option="scheduler") from None
    capacity = max(1, sum(client.nthreads().values()))

    def factory() -> cf.Executor:
        return client.get_executor(pure=False)

    log.info("Dask scheduler %s: %d worker thread(s)", scheduler, capacity)
    return factory, capacity, client


def _write_companions(out: str, spec: StudySpec, points: list[Point], results: dict[int, PointResult],
                      amplitudes: Any = None, curves: Any = None) -> None:
    """The study's csv and figure beside its HDF5 file (the figure with the element-input amplitude of
    each boundary point and the describing-function curves when the study asked for them)."""
    csv_path, png_path = _companions(out)
    write_csv(csv_path, spec, points, results)
    write_plot(png_path, spec, points, results, amplitudes, curves)


def run_study(study: str | os.PathLike[str] | StudySpec, *, runner: Any = None, jobs: int | None = None,
              scheduler: str | None = None, shard: str | tuple[int, int] | None = None,
              output: str | None = None, progress: bool = False, plot: bool = True,
              max_runs: int | None = None, retry_failed: bool = False) -> StudyOutcome:
    """Run (or resume) a study and write its result file, csv and figure.

    ``runner`` makes one run (default :class:`IOMRunner`, i.e. :func:`dynresp_py.run`);
    ``jobs`` local worker processes (default: the study's ``jobs``, else the machine's
    cores; 1 runs in this process); ``scheduler`` a Dask scheduler address (default:
    the study's ``scheduler``), which replaces local workers; ``shard`` ``"I/N"`` runs
    only that slice of the points into its own file (default name
    ``OUTPUT-stem.shard-I-of-N.h5``); ``output`` replaces the study's output path.
    Runs already in the output file are reused; ``retry_failed`` makes failed ones
    again. ``max_runs`` stops (as an interruption, :class:`StudyInterrupted`) after
    that many computed runs.
    """
    spec = study if isinstance(study, StudySpec) else load_study(study, output=output)
    if isinstance(study, StudySpec) and output is not None:
        spec.output = os.path.abspath(output)
    runner = IOMRunner() if runner is None else runner
    points, shard_text, out = _select_shard(spec, shard, output)
    from ..deck.deck import source_digest

    spec.digests = {se.name: source_digest(se.deck) for se in spec.series}
    store = _open_store(out, spec.digests, retry_failed)
    _validate_series(spec, points, runner)
    factory, capacity, client = _executor(spec, jobs, scheduler)
    bar = _Progress(progress)

    curves = hb_curves(spec) if spec.hb else None   # describing-function curves (hb: true)

    def checkpoint(results: dict[int, PointResult], final: bool) -> None:
        write_result(out, spec, points, results, store, complete=final, shard=shard_text, hb_curves=curves)

    engine = Engine(spec, runner, store, factory, capacity=capacity, progress=bar, checkpoint=checkpoint,
                    max_runs=max_runs)
    try:
        results = engine.run(points)
    finally:
        bar.close()
        if client is not None:
            client.close()
    complete = all(r.complete for r in results.values())
    if plot:
        _write_companions(out, spec, points, results, point_amplitudes(points, results, store), curves)
    st = engine.stats
    log.info("%d point(s), %d run(s): %d computed, %d reused, %d failed, %.1f s; wrote %s",
             len(points), st.computed + st.reused, st.computed, st.reused, st.failed, st.wall, out)
    return StudyOutcome(spec, points, results, st, out, complete)


def _drop_stale(recs: list[RunRecord], attrs: dict[str, Any], digests: dict[str, str]) -> list[RunRecord]:
    """Stored runs whose series' deck (or an INCLUDE of it) has changed since they were made are
    dropped, so they are made again; a file without digests (an older one) is trusted as it is."""
    try:
        stored = json.loads(str(attrs.get("deck_digests", "{}")))
    except ValueError:
        stored = {}
    stale = {name for name, d in digests.items() if name in stored and stored[name] != d}
    if not stale:
        return recs
    kept = [r for r in recs if r.series not in stale]
    for name in sorted(stale):
        log.info("the deck of series %r has changed since its %d stored run(s): they will be made again",
                 name or "(the study's deck)", sum(1 for r in recs if r.series == name))
    return kept


def _merge_parts(points: list[Point], parts: set[str]) -> list[list[Point]]:
    """The point sets the shard files were made with: ``shard_points`` of each shard of N when every
    file is a shard of the same N (all N of them, so a missing one is found), else all the points."""
    ns = {p.split("/")[1] for p in parts if "/" in p}
    if len(ns) != 1 or "" in parts:
        return [points]
    n = int(ns.pop())
    return [shard_points(points, i, n) for i in range(1, n + 1)]


def merge_shards(output: str, shards: list[str], plot: bool = True) -> StudyOutcome:
    """Combine shard files of one study into ``output``, the same content as one local run.

    Nothing is computed: the points are replayed from the runs the shards hold; a
    run that no shard holds (a missing or unfinished shard) is a :class:`DeckError`.
    """
    if not shards:
        raise UsageError("no shard files given", option="--merge")
    store = RunStore()
    study = source = digests = None
    parts: set[str] = set()
    for path in shards:
        recs, attrs = read_runs(path)
        parts.add(str(attrs.get("shard", "")))
        if study is None:
            study, source = attrs.get("study"), attrs.get("study_file")
            digests = attrs.get("deck_digests", "{}")
        elif attrs.get("study") != study:
            raise DeckError(f"made by a different study than {shards[0]}", file=path)
        elif attrs.get("deck_digests", "{}") != digests:
            raise DeckError(f"computed with other deck contents than {shards[0]} (a deck or an INCLUDE "
                            "changed between the shards): run the shards again", file=path)
        for r in recs:
            k = run_key(r.series, r.overrides)
            if k not in store or (store[k].error and not r.error):
                store.add(r)
    try:
        spec = spec_from_canonical(str(study), str(source), os.path.abspath(output))
    except (ValueError, KeyError, TypeError) as e:   # json.JSONDecodeError is a ValueError
        raise DeckError(f"the file holds no readable study definition (attribute 'study': "
                        f"{type(e).__name__}: {e})", file=shards[0]) from None
    spec.digests = json.loads(str(digests or "{}"))
    points = spec.points()
    engine = Engine(spec, None, store, None)
    results: dict[int, PointResult] = {}
    try:
        for part in _merge_parts(points, parts):  # each shard replayed as it ran (warm starts within it)
            results.update(engine.run(part))
    except MissingRuns as e:
        raise DeckError(f"cannot merge: {e}", card="--merge") from None
    write_result(spec.output, spec, points, results, store, complete=True)
    if plot:
        _write_companions(spec.output, spec, points, results)
    log.info("merged %d shard file(s): %d point(s), %d run(s); wrote %s", len(shards), len(points),
             engine.stats.reused, spec.output)
    return StudyOutcome(spec, points, results, engine.stats, spec.output, True)
