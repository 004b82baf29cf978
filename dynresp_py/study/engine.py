"""The study engine: points, bisection, runs on an executor, resume from stored runs.

Every point of a study is a small deterministic process (a generator) that asks for
runs and receives their records: one run for a grid point, the two end checks and
then one bisection step at a time for a boundary point. The engine drives all points
at once, hands every run that is not already in the :class:`RunStore` to an executor
(a ``concurrent.futures.Executor``: local worker processes, or a Dask
``Client.get_executor()``), and feeds the records back. Because the processes are
deterministic, a study started again replays itself from the stored runs and only
computes what is missing (resume, shards and ``--merge`` all rest on this).

A run is identified by its key: the series name and every overridden field with its
value (:func:`run_key`). Runs that share their linear block (same deck, structure,
aero, airspeed and window: only excitation or nonlinear-block fields differ) are sent
to the workers in batches, and each worker keeps the linear blocks it computed (see
:mod:`dynresp_py.study.worker`).
"""

from __future__ import annotations

import concurrent.futures as cf
import concurrent.futures.process
import functools
import logging
import math
import time
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass, field
from typing import Any

from ..errors import DynrespError, Interrupted
from .spec import Boundary, Point, StudySpec, bisection_steps
from .worker import WINDOW_KEY, RunRecord, linear_group, run_batch

log = logging.getLogger("dynresp.study")

Key = tuple[str, tuple[tuple[str, Any], ...]]


def _canon(v: Any) -> Any:
    if isinstance(v, bool):
        return v
    if isinstance(v, int | float):
        return float(v)
    return str(v)


def run_key(series: str, overrides: dict[str, Any]) -> Key:
    """The identity of a run: the series name and every override (numbers as floats), sorted."""
    return series, tuple(sorted((k, _canon(v)) for k, v in overrides.items()))


@dataclass(frozen=True)
class RunRequest:
    """One run to make: ``overrides`` is the complete set (series set + grid + boundary value)."""

    series: str
    deck: str  # absolute path
    deck_label: str
    overrides: tuple[tuple[str, Any], ...]

    @functools.cached_property
    def key(self) -> Key:
        """:func:`run_key` of the request (computed once: the engine looks it up often)."""
        return run_key(self.series, dict(self.overrides))


class StudyInterrupted(Interrupted):
    """The study stopped before the end (Ctrl-C, SIGTERM, ``max_runs``); the runs made are saved."""


class MissingRuns(DynrespError):
    """A replay (``--merge``) needed runs that none of the files holds."""


@dataclass
class Step:
    """One run used by a point, in order: ``role`` is ``run``, ``low``, ``high``, ``widen-low``,
    ``widen-high`` or ``bisect``; ``classification`` is ``stable``, ``unstable`` or ``error``
    (for a grid point without boundary: the run's status)."""

    step: int
    role: str
    value: float
    key: Key
    classification: str


@dataclass
class PointResult:
    """What a point found. ``complete`` is False while runs are missing."""

    index: int
    complete: bool = False
    boundary: float = math.nan
    stable: float = math.nan
    unstable: float = math.nan
    status: str = ""
    peak: float = math.nan
    note: str = ""
    steps: list[Step] = field(default_factory=list)


class RunStore:
    """Every run record known to a study, by key (from the output file and this session)."""

    def __init__(self, records: Iterable[RunRecord] = ()):
        self.records: dict[Key, RunRecord] = {}
        for r in records:
            self.add(r)

    def add(self, rec: RunRecord) -> None:
        self.records[run_key(rec.series, rec.overrides)] = rec

    def __contains__(self, key: Key) -> bool:
        return key in self.records

    def __getitem__(self, key: Key) -> RunRecord:
        return self.records[key]

    def __len__(self) -> int:
        return len(self.records)

    def drop_failed(self) -> int:
        """Forget every failed run (so that it is made again); returns how many."""
        bad = [k for k, r in self.records.items() if r.error]
        for k in bad:
            del self.records[k]
        return len(bad)


# ----------------------------------------------------------------------------------------------
# point processes

ProcessGen = Generator[tuple[list[RunRequest], int], list[RunRecord], PointResult]


def _request(point: Point, extra: dict[str, Any] | None = None) -> RunRequest:
    ov = point.overrides()
    if extra:
        ov.update(extra)
    return RunRequest(point.series.name, point.series.deck, point.series.deck_label,
                      tuple(sorted(ov.items())))


def classify(rec: RunRecord, unstable: tuple[str, ...]) -> str:
    """``error`` for a failed run, else ``unstable`` when its status is in ``unstable`` or is
    ``undecided`` (the safe side: the bisection re-runs an undecided run with a longer window before
    it uses it), else ``stable``."""
    if rec.error:
        return "error"
    return "unstable" if rec.status in unstable or rec.status == "undecided" else "stable"


def grid_process(point: Point) -> ProcessGen:
    """A point without boundary: one run; its status and the peak of the first SENSOR."""
    req = _request(point)
    (rec,) = yield [req], 0
    res = PointResult(point.index, complete=True)
    res.status = "error" if rec.error else rec.status
    res.peak = rec.peak
    res.note = f"run failed: {rec.error}" if rec.error else ""
    res.steps.append(Step(0, "run", math.nan, req.key, res.status))
    return res


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def boundary_process(point: Point, b: Boundary) -> ProcessGen:
    """Bisection on ``b.field`` with checked (and optionally widened) ends.

    Invariant once the ends are checked: ``lo`` is stable and ``hi`` unstable. Each
    step halves the bracket until ``hi - lo <= tol``; the boundary is its midpoint.
    """
    res = PointResult(point.index)
    f = b.field
    step = 0
    notes: list[str] = []

    def req(v: float) -> RunRequest:
        return _request(point, {f: v})

    def record(role: str, v: float, r: RunRequest, rec: RunRecord) -> str:
        nonlocal step
        c = classify(rec, b.unstable)
        res.steps.append(Step(step, role, v, r.key, c))
        step += 1
        return c

    def settle(role: str, v: float, r: RunRequest, rec: RunRecord,
               todo: int) -> Generator[tuple[list[RunRequest], int], list[RunRecord], tuple[str, RunRecord]]:
        """Record a run; an ``undecided`` one is re-run with a window 2x, 4x, ... longer (up to
        ``b.max_window``); the last run made decides (still undecided: unstable)."""
        c = record(role, v, r, rec)
        scale = 2.0
        while (not rec.error and rec.status == "undecided" and "undecided" not in b.unstable
               and scale <= b.max_window * (1 + 1e-12)):
            r = _request(point, {f: v, WINDOW_KEY: scale})
            (rec,) = yield [r], todo
            c = record("retry", v, r, rec)
            notes.append(f"{f}={_fmt(v)} undecided, re-run with a {scale:g}x window: {rec.status or 'error'}")
            scale *= 2.0
        return c, rec

    def failed(v: float, rec: RunRecord) -> PointResult:
        notes.append(f"run at {f}={_fmt(v)} failed: {rec.error}")
        res.note = "; ".join(notes)
        res.complete = True
        return res

    def remaining(lo: float, hi: float) -> int:
        return bisection_steps(hi - lo, b.tol)

    lo, hi = b.low, b.high
    rlo, rhi = req(lo), req(hi)
    reclo, rechi = yield [rlo, rhi], remaining(lo, hi)
    clo, reclo = yield from settle("low", lo, rlo, reclo, remaining(lo, hi))
    chi, rechi = yield from settle("high", hi, rhi, rechi, remaining(lo, hi))
    if clo == "error":
        return failed(lo, reclo)
    if chi == "error":
        return failed(hi, rechi)
    if clo == "unstable" and chi == "stable":
        res.note = (f"low {f}={_fmt(lo)} is unstable ({reclo.status}) and high {f}={_fmt(hi)} is stable "
                    f"({rechi.status}): the response is not monotonic in {f}")
        res.complete = True
        return res
    width0 = hi - lo
    k = 0
    while clo == "unstable" or chi == "stable":
        if k >= b.widen:
            if clo == "unstable":
                res.note = (f"low {f}={_fmt(lo)} is already unstable ({reclo.status}): the boundary lies "
                            f"below the range"
                            + ("" if b.widen else "; set boundary.widen: true to search it"))
            else:
                res.note = (f"high {f}={_fmt(hi)} is still stable ({rechi.status}): no boundary up to "
                            f"{_fmt(hi)}" + ("" if b.widen else "; set boundary.widen: true to search it"))
            if notes:
                res.note = "; ".join([*notes, res.note])
            res.complete = True
            return res
        move = width0 * 2.0**k
        k += 1
        if clo == "unstable":
            new = lo - move
            if b.min is not None and new < b.min:
                new = 0.5 * (lo + b.min)
            hi, chi, rechi = lo, clo, reclo
            lo = new
            r = req(lo)
            (reclo,) = yield [r], remaining(lo, hi)
            clo, reclo = yield from settle("widen-low", lo, r, reclo, remaining(lo, hi))
            if clo == "error":
                return failed(lo, reclo)
            notes.append(f"low widened to {_fmt(lo)}")
        else:
            new = hi + move
            if b.max is not None and new > b.max:
                new = 0.5 * (hi + b.max)
            lo, clo, reclo = hi, chi, rechi
            hi = new
            r = req(hi)
            (rechi,) = yield [r], remaining(lo, hi)
            chi, rechi = yield from settle("widen-high", hi, r, rechi, remaining(lo, hi))
            if chi == "error":
                return failed(hi, rechi)
            notes.append(f"high widened to {_fmt(hi)}")
    while hi - lo > b.tol:
        mid = lo + 0.5 * (hi - lo)
        r = req(mid)
        (rec,) = yield [r], remaining(lo, hi) - 1
        c, rec = yield from settle("bisect", mid, r, rec, remaining(lo, hi) - 1)
        if c == "error":
            return failed(mid, rec)
        if c == "unstable":
            hi = mid
        else:
            lo = mid
    res.stable, res.unstable = lo, hi
    res.boundary = lo + 0.5 * (hi - lo)
    res.note = "; ".join(notes)
    res.complete = True
    return res


def make_process(spec: StudySpec, point: Point) -> ProcessGen:
    return boundary_process(point, spec.boundary) if spec.boundary is not None else grid_process(point)


# ----------------------------------------------------------------------------------------------
# the driver


class InlineExecutor(cf.Executor):
    """Runs each task in this process at submission (``jobs: 1``; no worker processes)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:  # type: ignore[override]
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - handed to the caller through the future
            if isinstance(e, KeyboardInterrupt | SystemExit):
                raise
            fut.set_exception(e)
        return fut


@dataclass
class Stats:
    """Counts of one engine pass: runs ``computed`` here, ``reused`` from the store, ``failed``."""

    computed: int = 0
    reused: int = 0
    failed: int = 0
    wall: float = 0.0


class Engine:
    """Drive the points of ``spec`` to completion.

    ``runner`` is the callable a worker uses for one run (see :mod:`.worker`);
    ``executor_factory`` makes the ``concurrent.futures.Executor`` (None: replay only, a
    missing run raises :class:`MissingRuns`); ``capacity`` is the number of tasks kept in
    flight. ``checkpoint(results, final)`` is called at most every ``checkpoint_every``
    seconds and at the end (also when interrupted). ``max_runs`` stops the study (as an
    interruption) after that many computed runs.
    """

    def __init__(self, spec: StudySpec, runner: Any, store: RunStore,
                 executor_factory: Callable[[], cf.Executor] | None, capacity: int = 1,
                 progress: Any = None,
                 checkpoint: Callable[[dict[int, PointResult], bool], None] | None = None,
                 checkpoint_every: float = 2.0, max_runs: int | None = None, max_batch: int = 8) -> None:
        self.spec = spec
        self.runner = runner
        self.store = store
        self.factory = executor_factory
        self.capacity = max(1, capacity)
        self.progress = progress
        self.checkpoint = checkpoint
        self.checkpoint_every = checkpoint_every
        self.max_runs = max_runs
        self.max_batch = max(1, max_batch)
        self.stats = Stats()

    # -- bookkeeping ---------------------------------------------------------------------------
    def run(self, points: list[Point]) -> dict[int, PointResult]:
        """Drive every point to its end; returns the results by point index (incomplete ones
        marked so when interrupted: :class:`StudyInterrupted` / ``KeyboardInterrupt`` propagate
        after the final checkpoint)."""
        t0 = time.perf_counter()
        gens: dict[int, ProcessGen] = {p.index: make_process(self.spec, p) for p in points}
        results: dict[int, PointResult] = {p.index: PointResult(p.index, note="incomplete") for p in points}
        needs: dict[int, list[RunRequest]] = {}
        remaining: dict[int, int] = {}
        waiting: dict[Key, list[int]] = {}
        queue: OrderedDict[Key, RunRequest] = OrderedDict()
        inflight: dict[cf.Future, list[RunRequest]] = {}
        inflight_keys: set[Key] = set()
        retried: set[Key] = set()
        used: set[Key] = set()
        linear: dict[Key, Any] = {}   # request key -> linear-block group (the runner's linear_key, once)
        executor: cf.Executor | None = None

        def advance(pid: int, value: list[RunRecord] | None) -> None:
            gen = gens[pid]
            while True:
                try:
                    reqs, rem = next(gen) if value is None else gen.send(value)
                except StopIteration as stop:
                    results[pid] = stop.value
                    remaining.pop(pid, None)
                    needs.pop(pid, None)
                    return
                for r in reqs:
                    if r.key in self.store and r.key not in used:
                        used.add(r.key)
                        self.stats.reused += 1
                        if self.progress is not None:
                            self.progress.update(1)
                missing = [r for r in reqs if r.key not in self.store]
                remaining[pid] = rem
                if not missing:
                    value = [self.store[r.key] for r in reqs]
                    continue
                needs[pid] = reqs
                for r in missing:
                    waiting.setdefault(r.key, []).append(pid)
                    if r.key not in queue and r.key not in inflight_keys:
                        queue[r.key] = r
                return

        def update_total() -> None:
            if self.progress is not None:
                left = len(queue) + len(inflight_keys) + sum(remaining.values())
                total = self.progress.n + left
                if total != self.progress.total:
                    self.progress.total = total
                    self.progress.refresh()

        def submit() -> None:
            nonlocal executor
            free = self.capacity - len(inflight)
            if free <= 0 or not queue:
                return
            if executor is None:
                if self.factory is None:
                    raise MissingRuns(self._missing_text(list(queue.values())))
                executor = self.factory()
            groups: OrderedDict[Any, list[RunRequest]] = OrderedDict()
            for r in queue.values():
                if r.key not in linear:
                    linear[r.key] = linear_group(self.runner, r.deck, dict(r.overrides))
                groups.setdefault(linear[r.key], []).append(r)
            size = max(1, min(self.max_batch, math.ceil(len(queue) / free)))
            budget = math.inf
            if self.max_runs is not None:
                budget = self.max_runs - self.stats.computed - len(inflight_keys)
            for g in groups.values():
                for i in range(0, len(g), size):
                    if free <= 0 or budget <= 0:
                        return
                    chunk = g[i:i + int(min(size, budget))]
                    budget -= len(chunk)
                    items = [(r.series, r.deck, r.deck_label, dict(r.overrides)) for r in chunk]
                    fut = executor.submit(run_batch, self.runner, items)
                    inflight[fut] = chunk
                    for r in chunk:
                        queue.pop(r.key)
                        inflight_keys.add(r.key)
                    free -= 1

        def finish(reqs: list[RunRequest], recs: list[RunRecord]) -> None:
            for r, rec in zip(reqs, recs, strict=True):
                inflight_keys.discard(r.key)
                self.store.add(rec)
                used.add(r.key)
                self.stats.computed += 1
                if rec.error:
                    self.stats.failed += 1
                    log.warning("run failed (%s): %s", _describe(r), rec.error)
                if self.progress is not None:
                    self.progress.update(1)
            for r in reqs:
                for pid in waiting.pop(r.key, []):
                    if pid in needs and all(q.key in self.store for q in needs[pid]):
                        reqs_p = needs.pop(pid)
                        advance(pid, [self.store[q.key] for q in reqs_p])

        last = time.monotonic()
        try:
            for p in points:
                advance(p.index, None)
            update_total()
            while queue or inflight:
                submit()
                update_total()
                done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
                broken = False
                for fut in done:
                    reqs = inflight.pop(fut)
                    try:
                        recs = fut.result()
                    except Exception as e:  # noqa: BLE001 - a worker died or the cluster failed
                        broken = broken or isinstance(e, concurrent.futures.process.BrokenProcessPool)
                        for r in reqs:
                            inflight_keys.discard(r.key)
                        again = [r for r in reqs if r.key not in retried]
                        for r in again:
                            retried.add(r.key)
                            queue[r.key] = r
                        text = f"worker failed: {type(e).__name__}: {e}"
                        gave_up = [r for r in reqs if r not in again]
                        if gave_up:
                            finish(gave_up, [RunRecord.failure(r.series, r.deck_label, dict(r.overrides),
                                                               text) for r in gave_up])
                        log.warning("%s (%d run(s) queued again)", text, len(again))
                        continue
                    finish(reqs, recs)
                if broken and executor is not None:
                    _shutdown(executor)
                    executor = None
                    for f2, reqs in list(inflight.items()):
                        inflight.pop(f2)
                        for r in reqs:
                            inflight_keys.discard(r.key)
                            queue[r.key] = r
                if self.checkpoint is not None and time.monotonic() - last >= self.checkpoint_every:
                    self.checkpoint(results, False)
                    last = time.monotonic()
                if self.max_runs is not None and self.stats.computed >= self.max_runs and (queue or inflight):
                    raise StudyInterrupted(f"stopped after {self.stats.computed} run(s) (max_runs): the runs made "
                                           "so far are saved; run the same command again to resume")
        finally:
            for fut in inflight:
                fut.cancel()
            if executor is not None:
                _shutdown(executor)
            self.stats.wall = time.perf_counter() - t0
            if self.checkpoint is not None:
                self.checkpoint(results, not (queue or inflight))
        return results

    def _missing_text(self, reqs: list[RunRequest]) -> str:
        shown = ", ".join(_describe(r) for r in reqs[:3])
        more = f" and {len(reqs) - 3} more" if len(reqs) > 3 else ""
        return f"{len(reqs)} run(s) are in none of the files: {shown}{more} (is a shard missing?)"


def _shutdown(executor: cf.Executor) -> None:
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor: shutdown(wait)
        executor.shutdown(wait=False)


def _describe(r: RunRequest) -> str:
    ov = " ".join(f"{k}={v}" for k, v in r.overrides)
    return f"{r.series + ': ' if r.series else ''}{ov}".strip()
