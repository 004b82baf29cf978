"""The study engine: points, bisection, runs on an executor, resume from stored runs.

Every point of a study is a small deterministic process (a generator) that asks for
runs and receives their records: one run for a grid point, the two end checks and
then one bisection step at a time for a boundary point. The engine drives all points
at once, hands every run that is not already in the :class:`RunStore` to an executor
(a ``concurrent.futures.Executor``: local worker processes, or a Dask
``Client.get_executor()``), and feeds the records back. Because the processes are
deterministic, a study started again replays itself from the stored runs and only
computes what is missing (resume, shards and ``--merge`` all rest on this).

With ``boundary.warm_start`` a boundary point waits for its neighbour along the first grid
axis and starts from a narrow bracket around the boundary it predicts (:class:`_WarmBisection`,
on the plain bisection's grid); the waiting is part of the deterministic replay (the neighbours
are those among the points driven together: a shard's own).

A run is identified by its key: the series name and every overridden field with its
value (:func:`run_key`). Runs that share their linear block (same deck, structure,
aero, airspeed and window: only excitation or nonlinear-block fields differ) are sent
to the workers in batches, and each worker keeps the linear blocks it computed (see
:mod:`dynresp_py.study.worker`).

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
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


@dataclass
class _End:
    """One checked end of a bracket: its value, its classification and the run that decided it."""

    value: float
    cls: str
    rec: RunRecord


SettleGen = Generator[tuple[list[RunRequest], int], list[RunRecord], tuple[str, RunRecord]]


class _Bisection:
    """The runs of one boundary point: check the ends, widen a wrong one, bisect to ``tol``.

    Invariant once the ends are checked: ``lo`` is stable and ``hi`` unstable. Each
    step halves the bracket until ``hi - lo <= tol``; the boundary is its midpoint.
    """

    def __init__(self, point: Point, b: Boundary) -> None:
        self.point = point
        self.b = b
        self.f = b.field
        self.res = PointResult(point.index)
        self.step = 0
        self.notes: list[str] = []

    def request(self, v: float) -> RunRequest:
        return _request(self.point, {self.f: v})

    def remaining(self, lo: float, hi: float) -> int:
        return bisection_steps(hi - lo, self.b.tol)

    def record(self, role: str, v: float, r: RunRequest, rec: RunRecord) -> str:
        c = classify(rec, self.b.unstable)
        self.res.steps.append(Step(self.step, role, v, r.key, c))
        self.step += 1
        return c

    def settle(self, role: str, v: float, r: RunRequest, rec: RunRecord, todo: int) -> SettleGen:
        """Record a run; an ``undecided`` one is re-run with a window 2x, 4x, ... longer (up to
        ``b.max_window``); the last run made decides (still undecided: unstable)."""
        b = self.b
        c = self.record(role, v, r, rec)
        scale = 2.0
        while (not rec.error and rec.status == "undecided" and "undecided" not in b.unstable
               and scale <= b.max_window * (1 + 1e-12)):
            r = _request(self.point, {self.f: v, WINDOW_KEY: scale})
            (rec,) = yield [r], todo
            c = self.record("retry", v, r, rec)
            self.notes.append(f"{self.f}={_fmt(v)} undecided, re-run with a {scale:g}x window: "
                              f"{rec.status or 'error'}")
            scale *= 2.0
        return c, rec

    def finish(self, note: str) -> PointResult:
        self.res.note = note
        self.res.complete = True
        return self.res

    def failed(self, v: float, rec: RunRecord) -> PointResult:
        self.notes.append(f"run at {self.f}={_fmt(v)} failed: {rec.error}")
        return self.finish("; ".join(self.notes))

    def check_ends(self) -> Generator[tuple[list[RunRequest], int], list[RunRecord], PointResult | None]:
        """Run both ends (in one request); a failed run or a reversed pair ends the point."""
        lo, hi, f = self.b.low, self.b.high, self.f
        rlo, rhi = self.request(lo), self.request(hi)
        reclo, rechi = yield [rlo, rhi], self.remaining(lo, hi)
        clo, reclo = yield from self.settle("low", lo, rlo, reclo, self.remaining(lo, hi))
        chi, rechi = yield from self.settle("high", hi, rhi, rechi, self.remaining(lo, hi))
        if clo == "error":
            return self.failed(lo, reclo)
        if chi == "error":
            return self.failed(hi, rechi)
        if clo == "unstable" and chi == "stable":
            return self.finish(f"low {f}={_fmt(lo)} is unstable ({reclo.status}) and high {f}={_fmt(hi)} is "
                               f"stable ({rechi.status}): the response is not monotonic in {f}")
        self.lo, self.hi = _End(lo, clo, reclo), _End(hi, chi, rechi)
        return None

    def out_of_range(self) -> PointResult:
        """The note for a wrong end that may not be widened (any more)."""
        f, b = self.f, self.b
        hint = "" if b.widen else "; set boundary.widen: true to search it"
        if self.lo.cls == "unstable":
            note = (f"low {f}={_fmt(self.lo.value)} is already unstable ({self.lo.rec.status}): the boundary "
                    f"lies below the range" + hint)
        else:
            note = (f"high {f}={_fmt(self.hi.value)} is still stable ({self.hi.rec.status}): no boundary up "
                    f"to {_fmt(self.hi.value)}" + hint)
        return self.finish("; ".join([*self.notes, note]) if self.notes else note)

    def widen(self, move: float) -> Generator[tuple[list[RunRequest], int], list[RunRecord], PointResult | None]:
        """Move the wrong end outward by ``move`` (halfway to ``min`` / ``max`` when that is nearer);
        the old end, now known to be on the other side, becomes the opposite end."""
        b = self.b
        if self.lo.cls == "unstable":
            side, old = "low", self.lo.value
            new = old - move
            if b.min is not None and new < b.min:
                new = 0.5 * (old + b.min)
            self.hi, lo, hi = self.lo, new, old
        else:
            side, old = "high", self.hi.value
            new = old + move
            if b.max is not None and new > b.max:
                new = 0.5 * (old + b.max)
            self.lo, lo, hi = self.hi, old, new
        r = self.request(new)
        (rec,) = yield [r], self.remaining(lo, hi)
        c, rec = yield from self.settle(f"widen-{side}", new, r, rec, self.remaining(lo, hi))
        if c == "error":
            return self.failed(new, rec)
        if side == "low":
            self.lo = _End(new, c, rec)
        else:
            self.hi = _End(new, c, rec)
        self.notes.append(f"{side} widened to {_fmt(new)}")
        return None

    def bisect(self) -> Generator[tuple[list[RunRequest], int], list[RunRecord], PointResult]:
        """Halve the checked bracket until it is no wider than ``tol``; the boundary is its midpoint."""
        lo, hi = self.lo.value, self.hi.value
        while hi - lo > self.b.tol:
            mid = lo + 0.5 * (hi - lo)
            r = self.request(mid)
            (rec,) = yield [r], self.remaining(lo, hi) - 1
            c, rec = yield from self.settle("bisect", mid, r, rec, self.remaining(lo, hi) - 1)
            if c == "error":
                return self.failed(mid, rec)
            if c == "unstable":
                hi = mid
            else:
                lo = mid
        self.res.stable, self.res.unstable = lo, hi
        self.res.boundary = lo + 0.5 * (hi - lo)
        return self.finish("; ".join(self.notes))

    def process(self) -> ProcessGen:
        done = yield from self.check_ends()
        if done is not None:
            return done
        width0 = self.hi.value - self.lo.value
        k = 0
        while self.lo.cls == "unstable" or self.hi.cls == "stable":
            if k >= self.b.widen:
                return self.out_of_range()
            done = yield from self.widen(width0 * 2.0**k)
            k += 1
            if done is not None:
                return done
        return (yield from self.bisect())


WARM_CELLS = 4
"""A warm start's first bracket: the block of this many cells of the final bracket's width, aligned
on the plain bisection's grid (a node of its tree), that holds the predicted cell."""


class _WarmBisection(_Bisection):
    """A boundary point started from its neighbours' boundaries (``boundary.warm_start``).

    Every value run lies on the grid of the plain bisection, ``low + (high - low) i / 2**N`` with
    ``N = b.steps()``, so the final bracket is the same cell of that grid as the plain bisection's
    (for a response monotonic in the field): the same boundary, found with fewer runs. The first
    bracket is the predicted cell ``c`` (the neighbour's, or extrapolated from the two previous
    neighbours) in its aligned block of :data:`WARM_CELLS` cells (so that neighbouring points, and
    series with close boundaries, run the same values: their linear blocks are reused by the
    workers); both ends are run. A wrong end
    becomes the other end and the bracket is moved outward by its width, doubled at each move; a
    wrong end at ``low`` / ``high``, or a reversed pair, falls back to the plain :class:`_Bisection`
    (whose runs at ``low``, ``high`` and the grid values it shares are reused). A failed run ends
    the point, as in the plain bisection.
    """

    def __init__(self, point: Point, b: Boundary, cell: int) -> None:
        super().__init__(point, b)
        self.n = b.steps()
        self.top = 2 ** self.n
        self.cell = min(max(cell, 0), self.top - 1)

    def value(self, i: int) -> float:
        """The field's value at grid index ``i`` (``low`` and ``high`` exactly at the ends)."""
        if i <= 0:
            return self.b.low
        if i >= self.top:
            return self.b.high
        return self.b.low + (self.b.high - self.b.low) * (i / self.top)

    def run(self, role: str, i: int, todo: int) -> SettleGen:
        v = self.value(i)
        r = self.request(v)
        (rec,) = yield [r], todo
        return (yield from self.settle(role, v, r, rec, todo))

    def plain(self, why: str) -> ProcessGen:
        self.notes.append(f"warm start abandoned ({why}): plain bisection")
        return (yield from _Bisection.process(self))

    def process(self) -> ProcessGen:
        width = min(WARM_CELLS, self.top)
        lo = self.cell // width * width
        hi = min(self.top, lo + width)
        rlo, rhi = self.request(self.value(lo)), self.request(self.value(hi))
        todo = bisection_steps(hi - lo, 1.0)
        reclo, rechi = yield [rlo, rhi], todo
        clo, reclo = yield from self.settle("warm-low", self.value(lo), rlo, reclo, todo)
        chi, rechi = yield from self.settle("warm-high", self.value(hi), rhi, rechi, todo)
        if clo == "error":
            return self.failed(self.value(lo), reclo)
        if chi == "error":
            return self.failed(self.value(hi), rechi)
        if clo == "unstable" and chi == "stable":
            return (yield from self.plain("the narrow bracket is reversed"))
        step = hi - lo
        while clo == "unstable":   # the boundary is below: move the bracket down
            if lo == 0:
                return (yield from self.plain(f"{self.f}={_fmt(self.b.low)} is unstable"))
            hi, lo = lo, max(0, lo - step)
            step *= 2
            clo, rec = yield from self.run("widen-low", lo, bisection_steps(hi - lo, 1.0))
            if clo == "error":
                return self.failed(self.value(lo), rec)
        while chi == "stable":     # the boundary is above: move the bracket up
            if hi == self.top:
                return (yield from self.plain(f"{self.f}={_fmt(self.b.high)} is stable"))
            lo, hi = hi, min(self.top, hi + step)
            step *= 2
            chi, rec = yield from self.run("widen-high", hi, bisection_steps(hi - lo, 1.0))
            if chi == "error":
                return self.failed(self.value(hi), rec)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            c, rec = yield from self.run("bisect", mid, bisection_steps(hi - lo, 1.0) - 1)
            if c == "error":
                return self.failed(self.value(mid), rec)
            if c == "unstable":
                hi = mid
            else:
                lo = mid
        vlo, vhi = self.value(lo), self.value(hi)
        self.res.stable, self.res.unstable = vlo, vhi
        self.res.boundary = vlo + 0.5 * (vhi - vlo)
        return self.finish("; ".join(self.notes))


def warm_cell(b: Boundary, previous: list[PointResult], xs: list[float] | None = None) -> int | None:
    """The predicted grid cell of a point from its neighbours' results along the line (the nearest
    last): the last one's final cell, or extrapolated linearly from the last two (in the logarithm
    of the first grid axis's values ``xs``, the neighbours' and the point's, when they are positive
    numbers, else in the position along the line); None when the last has no boundary on the plain
    bisection's grid (then the point is a plain bisection)."""
    top = 2 ** b.steps()
    cells = []
    for r in previous[-2:]:
        if not r.complete or math.isnan(r.stable) or not b.low <= r.stable < b.high:
            cells.append(None)
            continue
        x = (r.stable - b.low) / (b.high - b.low) * top
        i = round(x)
        cells.append(i if abs(x - i) < 1e-6 and 0 <= i < top else None)
    if not cells or cells[-1] is None:
        return None
    if len(cells) < 2 or cells[0] is None:
        return cells[-1]
    ratio = 1.0
    if xs is not None and len(xs) == 3 and all(isinstance(v, int | float) and not isinstance(v, bool) and v > 0
                                               for v in xs):
        l0, l1, l2 = (math.log(float(v)) for v in xs)
        if l1 != l0:
            ratio = (l2 - l1) / (l1 - l0)
    return int(round(cells[1] + (cells[1] - cells[0]) * ratio))


def boundary_process(point: Point, b: Boundary, previous: list[PointResult] | None = None,
                     xs: list[float] | None = None) -> ProcessGen:
    """Bisection on ``b.field`` with checked (and optionally widened) ends (see :class:`_Bisection`);
    with ``previous`` (the results of the point's neighbours, nearest last; ``xs`` their and the
    point's values of the first grid axis) and ``b.warm_start``, from a narrow bracket around the
    boundary they predict (:class:`_WarmBisection`)."""
    cell = warm_cell(b, previous, xs) if (previous and b.warm_start) else None
    if cell is None:
        return _Bisection(point, b).process()
    return _WarmBisection(point, b, cell).process()


def make_process(spec: StudySpec, point: Point, previous: list[tuple[Point, PointResult]] | None = None) -> ProcessGen:
    """The process of ``point`` (``previous``: its neighbours and their results, for a warm start)."""
    if spec.boundary is None:
        return grid_process(point)
    if not previous:
        return boundary_process(point, spec.boundary)
    xs = [p.grid[0][1] for p, _ in previous[-2:]] + [point.grid[0][1]] if point.grid else None
    return boundary_process(point, spec.boundary, [r for _, r in previous], xs)


def line_neighbours(spec: StudySpec, points: list[Point]) -> dict[int, list[int]]:
    """For a warm-started boundary study: each point's earlier neighbours along the first grid axis
    among ``points`` (same series, same values of the other axes), nearest last. Empty otherwise."""
    if spec.boundary is None or not spec.boundary.warm_start or not spec.grid:
        return {}
    lines: dict[Any, list[int]] = {}
    out: dict[int, list[int]] = {}
    for p in points:
        key = (p.series.name, p.grid[1:])
        line = lines.setdefault(key, [])
        if line:
            out[p.index] = line[-2:]
        line.append(p.index)
    return out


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

    def run(self, points: list[Point]) -> dict[int, PointResult]:
        """Drive every point to its end; returns the results by point index (incomplete ones
        marked so when interrupted: :class:`StudyInterrupted` / ``KeyboardInterrupt`` propagate
        after the final checkpoint)."""
        t0 = time.perf_counter()
        s = _Scheduler(self, points)
        last = time.monotonic()
        try:
            s.start()
            s.update_total()
            while s.busy:
                s.submit()
                s.update_total()
                done, _ = cf.wait(list(s.inflight), return_when=cf.FIRST_COMPLETED)
                broken = False
                for fut in done:
                    broken = s.collect(fut) or broken
                if broken:
                    s.restart_pool()
                if self.checkpoint is not None and time.monotonic() - last >= self.checkpoint_every:
                    self.checkpoint(s.results, False)
                    last = time.monotonic()
                self._check_budget(s)
        finally:
            s.close()
            self.stats.wall = time.perf_counter() - t0
            if self.checkpoint is not None:
                self.checkpoint(s.results, not s.busy)
        return s.results

    def _check_budget(self, s: _Scheduler) -> None:
        """Stop (as an interruption) once ``max_runs`` runs are computed and more are wanted."""
        if self.max_runs is not None and self.stats.computed >= self.max_runs and s.busy:
            raise StudyInterrupted(f"stopped after {self.stats.computed} run(s) (max_runs): the runs made "
                                   "so far are saved; run the same command again to resume")

    def _missing_text(self, reqs: list[RunRequest]) -> str:
        shown = ", ".join(_describe(r) for r in reqs[:3])
        more = f" and {len(reqs) - 3} more" if len(reqs) > 3 else ""
        return f"{len(reqs)} run(s) are in none of the files: {shown}{more} (is a shard missing?)"


class _Scheduler:
    """The state of one :meth:`Engine.run`: which point waits for which run, what is queued, what
    is in flight on the executor, and the methods that move runs between them."""

    def __init__(self, engine: Engine, points: list[Point]) -> None:
        self.e = engine
        # a warm-started point waits for its neighbours along the line (its process is made then)
        self.after: dict[int, list[int]] = line_neighbours(engine.spec, points)
        self.dependents: dict[int, list[int]] = {}
        for pid, prev in self.after.items():
            self.dependents.setdefault(prev[-1], []).append(pid)
        self.points = {p.index: p for p in points}
        self.gens: dict[int, ProcessGen] = {p.index: make_process(engine.spec, p) for p in points
                                            if p.index not in self.after}
        self.results: dict[int, PointResult] = {p.index: PointResult(p.index, note="incomplete") for p in points}
        self.needs: dict[int, list[RunRequest]] = {}      # point -> the requests it waits on
        self.remaining: dict[int, int] = {}               # point -> runs it will still ask for
        self.waiting: dict[Key, list[int]] = {}           # run -> the points waiting on it
        self.queue: OrderedDict[Key, RunRequest] = OrderedDict()
        self.inflight: dict[cf.Future, list[RunRequest]] = {}
        self.inflight_keys: set[Key] = set()
        self.retried: set[Key] = set()
        self.used: set[Key] = set()
        self.linear: dict[Key, Any] = {}   # request key -> linear-block group (the runner's linear_key, once)
        self.executor: cf.Executor | None = None

    @property
    def busy(self) -> bool:
        return bool(self.queue or self.inflight)

    # -- points ------------------------------------------------------------------------------
    def start(self) -> None:
        """Start every point that waits for no other."""
        for pid in list(self.gens):
            self.resume(pid, None)

    def resume(self, pid: int, value: list[RunRecord] | None) -> None:
        """Drive point ``pid`` with the records it asked for (None: start it) until it asks for a
        run the store does not hold (queued) or ends; stored runs are reused on the way. A point
        that ends starts the points that waited for it."""
        gen, store = self.gens[pid], self.e.store
        while True:
            try:
                reqs, rem = next(gen) if value is None else gen.send(value)
            except StopIteration as stop:
                self.results[pid] = stop.value
                self.remaining.pop(pid, None)
                self.needs.pop(pid, None)
                for q in self.dependents.pop(pid, []):
                    prev = [(self.points[j], self.results[j]) for j in self.after[q]]
                    self.gens[q] = make_process(self.e.spec, self.points[q], prev)
                    self.resume(q, None)
                return
            self.reuse(reqs)
            missing = [r for r in reqs if r.key not in store]
            self.remaining[pid] = rem
            if not missing:
                value = [store[r.key] for r in reqs]
                continue
            self.needs[pid] = reqs
            for r in missing:
                self.waiting.setdefault(r.key, []).append(pid)
                if r.key not in self.queue and r.key not in self.inflight_keys:
                    self.queue[r.key] = r
            return

    def reuse(self, reqs: list[RunRequest]) -> None:
        """Count the stored runs among ``reqs`` (once each) as reused."""
        for r in reqs:
            if r.key in self.e.store and r.key not in self.used:
                self.used.add(r.key)
                self.e.stats.reused += 1
                if self.e.progress is not None:
                    self.e.progress.update(1)

    def update_total(self) -> None:
        progress = self.e.progress
        if progress is not None:
            waiting = sum(1 for pid in self.after if pid not in self.gens)  # warm starts not begun: ~4 runs
            left = len(self.queue) + len(self.inflight_keys) + sum(self.remaining.values()) + 4 * waiting
            total = progress.n + left
            if total != progress.total:
                progress.total = total
                progress.refresh()

    # -- the executor ------------------------------------------------------------------------
    def groups(self) -> OrderedDict[Any, list[RunRequest]]:
        """The queued runs by linear-block group (runs of one group share their linear block)."""
        groups: OrderedDict[Any, list[RunRequest]] = OrderedDict()
        for r in self.queue.values():
            if r.key not in self.linear:
                self.linear[r.key] = linear_group(self.e.runner, r.deck, dict(r.overrides))
            groups.setdefault(self.linear[r.key], []).append(r)
        return groups

    def submit(self) -> None:
        """Hand queued runs to the executor in batches of one linear group, up to the free capacity
        (and within ``max_runs``); the executor is made on first use."""
        e = self.e
        free = e.capacity - len(self.inflight)
        if free <= 0 or not self.queue:
            return
        if self.executor is None:
            if e.factory is None:
                raise MissingRuns(e._missing_text(list(self.queue.values())))
            self.executor = e.factory()
        groups = self.groups()
        size = max(1, min(e.max_batch, math.ceil(len(self.queue) / free)))
        budget = math.inf
        if e.max_runs is not None:
            budget = e.max_runs - e.stats.computed - len(self.inflight_keys)
        for g in groups.values():
            for i in range(0, len(g), size):
                if free <= 0 or budget <= 0:
                    return
                chunk = g[i:i + int(min(size, budget))]
                budget -= len(chunk)
                items = [(r.series, r.deck, r.deck_label, dict(r.overrides)) for r in chunk]
                fut = self.executor.submit(run_batch, e.runner, items)
                self.inflight[fut] = chunk
                for r in chunk:
                    self.queue.pop(r.key)
                    self.inflight_keys.add(r.key)
                free -= 1

    def collect(self, fut: cf.Future) -> bool:
        """Take the records of a finished batch; a failed batch is queued again once (then its runs
        are failures). Returns True when the worker pool is broken."""
        reqs = self.inflight.pop(fut)
        try:
            recs = fut.result()
        except Exception as e:  # noqa: BLE001 - a worker died or the cluster failed
            broken = isinstance(e, concurrent.futures.process.BrokenProcessPool)
            for r in reqs:
                self.inflight_keys.discard(r.key)
            again = [r for r in reqs if r.key not in self.retried]
            for r in again:
                self.retried.add(r.key)
                self.queue[r.key] = r
            text = f"worker failed: {type(e).__name__}: {e}"
            gave_up = [r for r in reqs if r not in again]
            if gave_up:
                self.finish(gave_up, [RunRecord.failure(r.series, r.deck_label, dict(r.overrides), text)
                                      for r in gave_up])
            log.warning("%s (%d run(s) queued again)", text, len(again))
            return broken
        self.finish(reqs, recs)
        return False

    def finish(self, reqs: list[RunRequest], recs: list[RunRecord]) -> None:
        """Store the records of ``reqs`` and resume every point that now has all it asked for."""
        e = self.e
        for r, rec in zip(reqs, recs, strict=True):
            self.inflight_keys.discard(r.key)
            e.store.add(rec)
            self.used.add(r.key)
            e.stats.computed += 1
            if rec.error:
                e.stats.failed += 1
                log.warning("run failed (%s): %s", _describe(r), rec.error)
            if e.progress is not None:
                e.progress.update(1)
        for r in reqs:
            for pid in self.waiting.pop(r.key, []):
                if pid in self.needs and all(q.key in e.store for q in self.needs[pid]):
                    reqs_p = self.needs.pop(pid)
                    self.resume(pid, [e.store[q.key] for q in reqs_p])

    def restart_pool(self) -> None:
        """After a broken pool: drop the executor and queue every run still in flight again."""
        if self.executor is not None:
            _shutdown(self.executor)
            self.executor = None
            for f2, reqs in list(self.inflight.items()):
                self.inflight.pop(f2)
                for r in reqs:
                    self.inflight_keys.discard(r.key)
                    self.queue[r.key] = r

    def close(self) -> None:
        for fut in self.inflight:
            fut.cancel()
        if self.executor is not None:
            _shutdown(self.executor)


def _shutdown(executor: cf.Executor) -> None:
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor: shutdown(wait)
        executor.shutdown(wait=False)


def _describe(r: RunRequest) -> str:
    ov = " ".join(f"{k}={v}" for k, v in r.overrides)
    return f"{r.series + ': ' if r.series else ''}{ov}".strip()
