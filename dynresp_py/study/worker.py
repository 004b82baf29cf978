"""What runs on a worker: a batch of runs, each recorded with its status, peak and error.

A *runner* makes one run: ``runner(deck, overrides, cache) -> (status, peak)`` (or an
object with ``.status`` and ``.peak``), where ``deck`` is an absolute path,
``overrides`` the complete field overrides and ``cache`` a dict private to the
worker (one per process and thread) that lives across tasks: the default
:class:`IOMRunner` keeps the linear blocks it computed there, so that runs that
differ only in excitation or nonlinear-block fields do not recompute them. A runner
must be picklable (a module-level function or an instance of a module-level class):
it travels to worker processes and Dask workers.

A runner may also have ``linear_key(deck, overrides) -> hashable`` (runs with equal
keys share a linear block; the engine batches them) and ``validate(deck, overrides)``
(called once per series before the study starts, to turn a bad address into a
:class:`~dynresp_py.errors.DeckError` at once rather than in every run).

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

from ..deck.cards import all_cards
from ..errors import DynrespError

# Cards whose fields change only the excitation or the nonlinear block (declared with
# ``linear_block=False``): overriding them keeps the linear block as it is.
NONLINEAR_CARDS = frozenset(n for n, c in all_cards().items() if not c.linear_block)


WINDOW_KEY = "WINDOW_SCALE"
"""The override a study adds to re-run an ``undecided`` run with a longer window: the runner scales
TIMEF TWF and every SWITCH TOFF from TW0 by this factor (not a deck field)."""

SENSOR_FIGURES = ("amplitude", "frequency", "sigma")
"""What a run record keeps of every sensor: the final envelope amplitude (the sensor's units), the
dominant frequency (Hz) over the end of the simulation zone and the envelope's growth rate (1/s)."""


@dataclass
class RunRecord:
    """One run made: its identity, outcome and cost.

    ``status`` is ``decaying``, ``lco``, ``divergent`` or ``undecided`` (``error`` when it
    failed, with the message in ``error``); ``peak`` is the largest magnitude of the first
    SENSOR over the window (NaN when there is none or the run failed); ``wall`` is seconds;
    ``sensors`` maps every SENSOR name to its :data:`SENSOR_FIGURES`; ``amplitude`` is the
    amplitude of the nonlinear element's input over the simulation zone after the forces end
    (:func:`dynresp_py.solvers.hb.input_amplitude`, the input signal's units; NaN without one).
    """

    series: str
    deck: str
    overrides: dict[str, Any]
    status: str
    peak: float
    wall: float
    error: str = ""
    sensors: dict[str, dict[str, float]] = field(default_factory=dict)
    amplitude: float = math.nan

    @classmethod
    def failure(cls, series: str, deck: str, overrides: dict[str, Any], error: str,
                wall: float = 0.0) -> RunRecord:
        return cls(series, deck, overrides, "error", math.nan, wall, error)


_local = threading.local()


def worker_cache() -> dict[str, Any]:
    """The cache of this worker process and thread (survives across tasks)."""
    c = getattr(_local, "cache", None)
    if c is None:
        c = _local.cache = {}
    return c


def clear_worker_cache() -> None:
    """Start a worker process with an empty cache (a forked process would inherit its parent's)."""
    _local.cache = {}


def _error_text(e: BaseException) -> str:
    if isinstance(e, DynrespError):
        return f"{type(e).__name__}: {e}"
    tb = traceback.extract_tb(e.__traceback__)
    where = f" (at {tb[-1].filename}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {e}{where}"


def run_batch(runner: Any, items: list[tuple[str, str, str, dict[str, Any]]]) -> list[RunRecord]:
    """Make each run of ``items`` ((series, deck path, deck label, overrides)) with ``runner``.

    A failing run is recorded with its error text; the batch goes on.
    """
    cache = worker_cache()
    if len(items) > 1 and hasattr(runner, "run_many"):
        return _run_many(runner, items, cache)
    out: list[RunRecord] = []
    for series, deck, label, ov in items:
        t0 = time.perf_counter()
        try:
            got = runner(deck, ov, cache)
            status, peak = (got.status, got.peak) if hasattr(got, "status") else got
            sensors = dict(getattr(got, "sensors", {}) or {})
            out.append(RunRecord(series, label, ov, str(status), float(peak), time.perf_counter() - t0,
                                 sensors=sensors, amplitude=float(getattr(got, "amplitude", math.nan))))
        except Exception as e:  # noqa: BLE001 - every failure is recorded, the study goes on
            out.append(RunRecord.failure(series, label, ov, _error_text(e), time.perf_counter() - t0))
    return out


def _run_many(runner: Any, items: list[tuple[str, str, str, dict[str, Any]]],
              cache: dict[str, Any]) -> list[RunRecord]:
    """:func:`run_batch` through the runner's ``run_many(requests, cache)`` (runs that share a
    linear block marched together): one outcome or exception per request; the batch's wall time is
    shared evenly among its runs."""
    t0 = time.perf_counter()
    try:
        got = runner.run_many([(deck, ov) for _, deck, _, ov in items], cache)
    except Exception as e:  # noqa: BLE001 - the batch failed as a whole: every run records it
        got = [e] * len(items)
    wall = (time.perf_counter() - t0) / max(len(items), 1)
    out: list[RunRecord] = []
    for (series, _, label, ov), g in zip(items, got, strict=True):
        if isinstance(g, BaseException):
            out.append(RunRecord.failure(series, label, ov, _error_text(g), wall))
        else:
            out.append(RunRecord(series, label, ov, str(g.status), float(g.peak), wall,
                                 sensors=dict(getattr(g, "sensors", {}) or {}),
                                 amplitude=float(getattr(g, "amplitude", math.nan))))
    return out


def linear_group(runner: Any, deck: str, overrides: dict[str, Any]) -> Any:
    """The key under which runs share a linear block (the runner's ``linear_key`` if it has one)."""
    fn = getattr(runner, "linear_key", None)
    if fn is not None:
        return fn(deck, overrides)
    return default_linear_key(deck, overrides)


def default_linear_key(deck: str, overrides: dict[str, Any]) -> tuple[Any, ...]:
    """The deck and every override on a card outside :data:`NONLINEAR_CARDS`."""
    lin = tuple(sorted((k, repr(v)) for k, v in overrides.items()
                       if k.split(".", 1)[0].upper() not in NONLINEAR_CARDS))
    return deck, lin


def first_sensor(deck: Any) -> str | None:
    """The NAME of the deck's first SENSOR card, upper-case (None when there is none)."""
    cards = deck.all("SENSOR")
    if not cards:
        return None
    name = cards[0].get("NAME")
    return None if name is None else str(name).upper()


class IOMRunner:
    """The default runner: :func:`dynresp_py.run` with the linear block kept per worker.

    The worker's cache holds one linear-block cache (whatever the solver offers for
    reuse across runs that differ only in excitation or nonlinear-block fields); the
    solver decides from the model whether a stored block applies. ``max_blocks``: how many blocks a
    worker keeps (least recently used out first): a warm-started bisection comes back to the values
    its neighbours ran a few dozen runs earlier (the missile fin: about 3 MB a block).
    """

    def __init__(self, max_blocks: int = 32) -> None:
        self.max_blocks = max_blocks

    def linear_key(self, deck: str, overrides: dict[str, Any]) -> tuple[Any, ...]:
        """Runs with equal keys share a linear block (:func:`default_linear_key`)."""
        return default_linear_key(deck, overrides)

    def validate(self, deck: str, overrides: dict[str, Any]) -> None:
        """Load the deck with the overrides once (a bad address is a DeckError before the study starts)."""
        from ..deck.deck import load_deck
        from ..solvers import iom  # noqa: F401 - loaded once here, inherited by forked workers

        load_deck(deck, overrides=overrides)

    def _block_cache(self, cache: dict[str, Any]) -> Any:
        """The worker's :class:`~dynresp_py.solvers.iom.LinearBlockCache` (made on first use)."""
        blk = cache.get("iom-linear-blocks")
        if blk is None:
            from ..solvers.iom import LinearBlockCache

            blk = cache["iom-linear-blocks"] = LinearBlockCache(maxsize=self.max_blocks)
        return blk

    def __call__(self, deck: str, overrides: dict[str, Any], cache: dict[str, Any]) -> RunOutcome:
        """One run: status, peak |first SENSOR| over the window (NaN without a sensor) and every
        sensor's envelope figures, and the amplitude of the element's input over the simulation
        zone after the forces end. With :data:`WINDOW_KEY` the window is scaled (see there)."""
        import dynresp_py as dr

        from ..solvers.iom import run_model

        d = self._deck(deck, overrides)
        model = dr.build_model(d)
        return self._outcome(d, model, run_model(model, cache=self._block_cache(cache)))

    def run_many(self, requests: list[tuple[str, dict[str, Any]]], cache: dict[str, Any]) -> list[Any]:
        """Several runs ((deck, overrides) each): those that share a linear block are marched together
        (:func:`dynresp_py.solvers.iom.run_models`). Returns a :class:`RunOutcome` or the exception of
        each run, in order."""
        import dynresp_py as dr

        from ..solvers.iom import linear_block_key, run_models

        out: list[Any] = [None] * len(requests)
        groups: dict[str, list[tuple[int, Any, Any]]] = {}
        for i, (deck, ov) in enumerate(requests):
            try:
                d = self._deck(deck, ov)
                m = dr.build_model(d)
                groups.setdefault(linear_block_key(m) if m.window is not None else f"#{i}", []).append((i, d, m))
            except Exception as e:  # noqa: BLE001 - recorded for this run
                out[i] = e
        for members in groups.values():
            results = run_models([m for _, _, m in members], cache=self._block_cache(cache))
            for (i, d, m), res in zip(members, results, strict=True):
                out[i] = res if isinstance(res, Exception) else self._outcome(d, m, res)
        return out

    @staticmethod
    def _deck(deck: str, overrides: dict[str, Any]) -> Any:
        """The deck with the overrides (and the window scaled by :data:`WINDOW_KEY`)."""
        import dynresp_py as dr

        ov = dict(overrides)
        scale = ov.pop(WINDOW_KEY, None)
        d = dr.load_deck(deck, overrides=ov)
        if scale is not None:
            ov.update(scaled_window(d, float(scale)))
            d = dr.load_deck(deck, overrides=ov)
        return d

    @staticmethod
    def _outcome(d: Any, model: Any, res: Any) -> RunOutcome:
        """Status, peak |first SENSOR| (NaN without one), the sensors' envelope figures and the
        element-input amplitude of a result."""
        import numpy as np

        from ..solvers.hb import input_amplitude

        name = first_sensor(d)
        peak = math.nan
        if name is not None:
            sig = res.signals.get(name)
            if sig is not None and len(sig):
                peak = float(np.max(np.abs(np.asarray(sig))))
        sensors = {k: {f: float(e.get(f, math.nan)) for f in SENSOR_FIGURES} for k, e in res.envelope.items()}
        return RunOutcome(str(res.status), peak, sensors, input_amplitude(model, res)[1])


@dataclass
class RunOutcome:
    """What :class:`IOMRunner` returns: the status, the peak, the per-sensor figures and the
    amplitude of the element's input (see :class:`RunRecord`)."""

    status: str
    peak: float
    sensors: dict[str, dict[str, float]]
    amplitude: float = math.nan


def scaled_window(deck: Any, scale: float) -> dict[str, float]:
    """Overrides that make the deck's window ``scale`` times longer: TIMEF TWF and every SWITCH TOFF
    moved away from TW0 by that factor (the simulation zone and the decay zone both lengthen)."""
    out: dict[str, float] = {}
    tf = deck.all("TIMEF")
    if not tf:
        return out
    c = tf[0]
    t0, t1 = float(c["TW0"]), float(c["TWF"])
    out[f"TIMEF.{c['SID']}.TWF"] = t0 + scale * (t1 - t0)
    for sw in deck.all("SWITCH"):
        out[f"SWITCH.{str(sw['NAME']).upper()}.TOFF"] = t0 + scale * (float(sw["TOFF"]) - t0)
    return out
