"""STUDY.yaml: reading and validating a parametric study (``docs/studies.md``).

A study file names a deck (or several, as series), fixed overrides, grid axes and an
optional boundary search. :func:`load_study` reads it into a :class:`StudySpec`, with
every path resolved relative to the study file. A mistake is a
:class:`~dynresp_py.errors.DeckError` naming the file, the line and the key
(``study.yaml:12: boundary.tol: must be > 0, got -1``), which the command line turns
into exit status 2.

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import yaml

from ..errors import DeckError

STATUSES = ("decaying", "lco", "divergent", "undecided")
"""Every status a run can have (``dynresp run``'s ``status`` attribute)."""

_TOP_KEYS = ("deck", "set", "series", "grid", "boundary", "jobs", "scheduler", "output", "hb")
_SERIES_KEYS = ("name", "deck", "set")
_BOUNDARY_KEYS = ("field", "low", "high", "tol", "unstable", "widen", "min", "max", "max_window", "warm_start")
DEFAULT_MAX_WINDOW = 4.0
"""An ``undecided`` run is re-run with its window (TIMEF and every SWITCH time, from TW0) 2x, 4x, ...
longer, up to this factor; still undecided, it counts as unstable."""
DEFAULT_MAX_WIDEN = 4


@dataclass(frozen=True)
class Series:
    """One configuration: a deck and its fixed overrides (the top-level ``set`` plus its own)."""

    name: str
    deck: str  # absolute path
    set: dict[str, Any]
    deck_label: str = ""  # the path as written in the study (relative to it)


@dataclass(frozen=True)
class Boundary:
    """Bisection on ``field`` between ``low`` (expected stable) and ``high`` (expected unstable).

    ``tol`` is the largest width of the final bracket, in the field's units. A run is
    unstable when its status is in ``unstable``. ``widen`` is the number of times a
    wrong end may be moved outward (0: report it in ``/points/note`` instead); each
    move goes by the original width times 2**k, never past ``min`` / ``max``. A run whose
    status is ``undecided`` (and ``undecided`` not in ``unstable``) is re-run with its window
    2x, 4x, ... longer up to ``max_window`` times; still undecided, it counts as unstable.
    ``warm_start``: a point whose neighbour along the first grid axis (same series, same other
    axes) has a boundary starts from a narrow bracket around the boundary predicted from its
    neighbours (``study.engine``), on the grid of the plain bisection.
    """

    field: str
    low: float
    high: float
    tol: float
    unstable: tuple[str, ...] = ("divergent",)
    widen: int = 0
    min: float | None = None
    max: float | None = None
    max_window: float = DEFAULT_MAX_WINDOW
    warm_start: bool = True

    def steps(self) -> int:
        """Bisection steps after the two end checks, for an unwidened bracket."""
        return bisection_steps(self.high - self.low, self.tol)


def bisection_steps(width: float, tol: float) -> int:
    """Halvings that bring a bracket of ``width`` to ``tol`` or below (0 when it already is)."""
    return max(0, math.ceil(math.log2(width / tol))) if width > tol else 0


@dataclass(frozen=True)
class Point:
    """One point of the study: a series and one value per grid axis (global ``index``)."""

    index: int
    series: Series
    grid: tuple[tuple[str, Any], ...]

    def overrides(self) -> dict[str, Any]:
        """Every override of this point except the boundary field."""
        out = dict(self.series.set)
        out.update(self.grid)
        return out


@dataclass
class StudySpec:
    """A validated study. Paths are absolute; ``source`` is the study file."""

    source: str
    series: list[Series]
    grid: dict[str, list[Any]]
    boundary: Boundary | None
    jobs: int | None
    scheduler: str | None
    output: str
    raw: dict[str, Any] = field(default_factory=dict)
    digests: dict[str, str] = field(default_factory=dict)  # series name -> source_digest of its deck
    hb: bool = False  # draw each series' describing-function curve V(A) (needs boundary.field AERO.V)

    @property
    def directory(self) -> str:
        return os.path.dirname(os.path.abspath(self.source))

    def points(self) -> list[Point]:
        """Every point: series-major, then the full-factorial grid (first axis slowest)."""
        axes = list(self.grid.items())
        combos = list(itertools.product(*[v for _, v in axes])) if axes else [()]
        pts: list[Point] = []
        for s in self.series:
            for combo in combos:
                pts.append(Point(len(pts), s, tuple((a, v) for (a, _), v in zip(axes, combo, strict=True))))
        return pts

    def fields(self) -> list[str]:
        """Every overridden address, in a stable order (set, series sets, grid, boundary)."""
        seen: dict[str, None] = {}
        for s in self.series:
            for k in s.set:
                seen.setdefault(k, None)
        for k in self.grid:
            seen.setdefault(k, None)
        if self.boundary is not None:
            seen.setdefault(self.boundary.field, None)
        return list(seen)

    def canonical(self) -> str:
        """The study's definition as JSON (decks as written), stored in the result file.

        Two files with the same canonical text were made by the same study; ``--merge``
        replays the points from it.
        """
        doc = {
            "series": [{"name": s.name, "deck": s.deck_label, "set": s.set} for s in self.series],
            "grid": self.grid,
            "boundary": None if self.boundary is None else {
                "field": self.boundary.field, "low": self.boundary.low, "high": self.boundary.high,
                "tol": self.boundary.tol, "unstable": list(self.boundary.unstable),
                "widen": self.boundary.widen, "min": self.boundary.min, "max": self.boundary.max,
                **({} if self.boundary.max_window == DEFAULT_MAX_WINDOW else {"max_window": self.boundary.max_window}),
                **({"warm_start": True} if self.boundary.warm_start else {}),
            },
        }
        return json.dumps(doc, sort_keys=True)


# ----------------------------------------------------------------------------------------------
# YAML with line numbers


def _lines(node: yaml.Node, path: str, out: dict[str, int]) -> None:
    out.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = f"{path}.{k.value}" if path else str(k.value)
            out[key] = k.start_mark.line + 1
            _lines(v, key, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _lines(v, f"{path}[{i}]", out)


class _Ctx:
    def __init__(self, path: str, lines: dict[str, int]):
        self.path = path
        self.lines = lines

    def error(self, key: str, message: str) -> DeckError:
        line = self.lines.get(key)
        probe = key
        while line is None and probe:
            probe = probe.rsplit(".", 1)[0] if "." in probe else (probe.rsplit("[", 1)[0] if "[" in probe
                                                                  else "")
            line = self.lines.get(probe)
        return DeckError(message, file=self.path, line=line, card=key or "study")


def _real(ctx: _Ctx, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ctx.error(key, f"expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ctx.error(key, f"expected a finite number, got {v!r}")
    return x


def _address(ctx: _Ctx, key: str, a: Any) -> str:
    if not isinstance(a, str) or not a.strip():
        raise ctx.error(key, f"expected a field address such as AERO.V or DFORCE.1.SCALE, got {a!r}")
    parts = a.strip().split(".")
    if len(parts) not in (2, 3) or not all(parts):
        raise ctx.error(key, f"expected CARD.FIELD or CARD.ID.FIELD, got {a!r}")
    return ".".join(p.upper() for p in parts)


def _value(ctx: _Ctx, key: str, v: Any) -> Any:
    if isinstance(v, bool) or v is None or not isinstance(v, int | float | str):
        raise ctx.error(key, f"expected a number or a word, got {v!r}")
    if isinstance(v, float) and not math.isfinite(v):
        raise ctx.error(key, f"expected a finite number, got {v!r}")
    return v


def _overrides(ctx: _Ctx, key: str, v: Any) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ctx.error(key, f"expected a mapping of field address to value, got {type(v).__name__}")
    out: dict[str, Any] = {}
    for a, x in v.items():
        addr = _address(ctx, f"{key}.{a}", a)
        if addr in out:
            raise ctx.error(f"{key}.{a}", f"{addr} is given twice")
        out[addr] = _value(ctx, f"{key}.{a}", x)
    return out


def _unknown(ctx: _Ctx, where: str, d: dict[str, Any], allowed: tuple[str, ...]) -> None:
    for k in d:
        if k not in allowed:
            key = f"{where}.{k}" if where else str(k)
            raise ctx.error(key, f"unknown key {k!r}; expected one of {', '.join(allowed)}")


def _read_yaml(path: str) -> tuple[Any, _Ctx]:
    """The study file's document and its key -> line map (a read or YAML error is a DeckError)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as e:
        raise DeckError(f"cannot read the study file: {e.strerror or e}", file=path) from None
    try:
        node = yaml.compose(text)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        msg = getattr(e, "problem", None) or str(e)
        raise DeckError(f"not valid YAML: {msg}", file=path, line=line) from None
    lines: dict[str, int] = {}
    if node is not None:
        _lines(node, "", lines)
    return doc, _Ctx(path, lines)


def _deck_path(ctx: _Ctx, base: str, key: str, v: Any) -> tuple[str, str]:
    """(absolute path, path as written) of a deck named at ``key``, relative to ``base``."""
    if not isinstance(v, str) or not v.strip():
        raise ctx.error(key, f"expected a deck file name, got {v!r}")
    p = v if os.path.isabs(v) else os.path.join(base, v)
    if not os.path.isfile(p):
        raise ctx.error(key, f"deck file not found: {p}")
    return os.path.normpath(p), v


def _read_series(ctx: _Ctx, doc: dict[str, Any], base: str) -> list[Series]:
    """The series (one unnamed series when there is no ``series`` list), each with the top-level
    ``set`` under its own."""
    top_set = _overrides(ctx, "set", doc.get("set"))
    top_deck = None
    if doc.get("deck") is not None:
        top_deck = _deck_path(ctx, base, "deck", doc["deck"])
    raw_series = doc.get("series")
    if raw_series is None:
        if top_deck is None:
            raise ctx.error("deck", "missing: the study needs 'deck' (or every series its own 'deck')")
        return [Series("", top_deck[0], dict(top_set), top_deck[1])]
    if not isinstance(raw_series, list) or not raw_series:
        raise ctx.error("series", "expected a non-empty list of {name, deck, set}")
    series: list[Series] = []
    for i, s in enumerate(raw_series):
        key = f"series[{i}]"
        if not isinstance(s, dict):
            raise ctx.error(key, f"expected a mapping with 'name', got {s!r}")
        _unknown(ctx, key, s, _SERIES_KEYS)
        name = s.get("name")
        if not isinstance(name, str | int | float) or isinstance(name, bool) or str(name) == "":
            raise ctx.error(f"{key}.name" if "name" in s else key, "every series needs a non-empty 'name'")
        name = str(name)
        if any(x.name == name for x in series):
            raise ctx.error(f"{key}.name", f"series name {name!r} is used twice")
        if s.get("deck") is not None:
            d = _deck_path(ctx, base, f"{key}.deck", s["deck"])
        elif top_deck is not None:
            d = top_deck
        else:
            raise ctx.error(key, f"series {name!r} has no 'deck' and there is no top-level 'deck'")
        ov = dict(top_set)
        ov.update(_overrides(ctx, f"{key}.set", s.get("set")))
        series.append(Series(name, d[0], ov, d[1]))
    return series


def _read_grid(ctx: _Ctx, raw_grid: Any, series: list[Series]) -> dict[str, list[Any]]:
    """The grid axes: address -> distinct values, none of them fixed by a series."""
    grid: dict[str, list[Any]] = {}
    if raw_grid is None:
        return grid
    if not isinstance(raw_grid, dict):
        raise ctx.error("grid", "expected a mapping of field address to a list of values")
    for a, vals in raw_grid.items():
        key = f"grid.{a}"
        addr = _address(ctx, key, a)
        if addr in grid:
            raise ctx.error(key, f"{addr} is given twice")
        if not isinstance(vals, list):
            vals = [vals]
        if not vals:
            raise ctx.error(key, "expected at least one value")
        vv = [_value(ctx, f"{key}[{j}]", x) for j, x in enumerate(vals)]
        if len(set(map(repr, vv))) != len(vv):
            raise ctx.error(key, "a value is repeated")
        for s in series:
            if addr in s.set:
                who = f"series {s.name!r}" if s.name else "set"
                raise ctx.error(key, f"{addr} is both a grid axis and fixed by {who}")
        grid[addr] = vv
    return grid


def _read_unstable(ctx: _Ctx, rb: dict[str, Any]) -> tuple[str, ...]:
    """``boundary.unstable``: the statuses that count as unstable, in :data:`STATUSES` order."""
    uns = rb.get("unstable", ["divergent"])
    if isinstance(uns, str):
        uns = [uns]
    if not isinstance(uns, list) or not uns:
        raise ctx.error("boundary.unstable", f"expected a list of statuses from {', '.join(STATUSES)}")
    for u in uns:
        if not isinstance(u, str) or u.lower() not in STATUSES:
            raise ctx.error("boundary.unstable", f"expected statuses from {', '.join(STATUSES)}, got {u!r}")
    return tuple(sorted({u.lower() for u in uns}, key=STATUSES.index))


def _read_widen(ctx: _Ctx, rb: dict[str, Any]) -> int:
    """``boundary.widen``: true (the default number of widenings), false (0) or a number."""
    w = rb.get("widen", False)
    if isinstance(w, bool):
        return DEFAULT_MAX_WIDEN if w else 0
    if isinstance(w, int) and w >= 0:
        return w
    raise ctx.error("boundary.widen", f"expected true, false or a number of widenings, got {w!r}")


def _read_boundary(ctx: _Ctx, rb: Any, grid: dict[str, list[Any]], series: list[Series]) -> Boundary | None:
    """The boundary search, checked: ``low < high``, ``tol > 0``, limits outside the range, and a
    field that is neither a grid axis nor fixed by a series."""
    if rb is None:
        return None
    if not isinstance(rb, dict):
        raise ctx.error("boundary", "expected a mapping with field, low, high, tol")
    _unknown(ctx, "boundary", rb, _BOUNDARY_KEYS)
    for k in ("field", "low", "high", "tol"):
        if rb.get(k) is None:
            raise ctx.error("boundary", f"missing key {k!r}")
    fld = _address(ctx, "boundary.field", rb["field"])
    low = _real(ctx, "boundary.low", rb["low"])
    high = _real(ctx, "boundary.high", rb["high"])
    tol = _real(ctx, "boundary.tol", rb["tol"])
    if tol <= 0:
        raise ctx.error("boundary.tol", f"must be > 0, got {rb['tol']!r}")
    if high <= low:
        raise ctx.error("boundary.high", f"must be greater than low ({low:g}), got {high:g}")
    uns_t = _read_unstable(ctx, rb)
    widen = _read_widen(ctx, rb)
    bmin = None if rb.get("min") is None else _real(ctx, "boundary.min", rb["min"])
    bmax = None if rb.get("max") is None else _real(ctx, "boundary.max", rb["max"])
    if bmin is not None and bmin > low:
        raise ctx.error("boundary.min", f"must be <= low ({low:g}), got {bmin:g}")
    if bmax is not None and bmax < high:
        raise ctx.error("boundary.max", f"must be >= high ({high:g}), got {bmax:g}")
    if fld in grid:
        raise ctx.error("boundary.field", f"{fld} is also a grid axis")
    for s in series:
        if fld in s.set:
            who = f"series {s.name!r}" if s.name else "set"
            raise ctx.error("boundary.field", f"{fld} is also fixed by {who}")
    mw = DEFAULT_MAX_WINDOW if rb.get("max_window") is None else _real(ctx, "boundary.max_window",
                                                                        rb["max_window"])
    if mw < 1:
        raise ctx.error("boundary.max_window", f"must be >= 1 (1: no longer re-run), got {mw:g}")
    warm = rb.get("warm_start", True)
    if not isinstance(warm, bool):
        raise ctx.error("boundary.warm_start", f"expected true or false, got {warm!r}")
    return Boundary(fld, low, high, tol, uns_t, widen, bmin, bmax, mw, warm)


def _read_output(ctx: _Ctx, doc: dict[str, Any], path: str, base: str, output: str | None) -> str:
    """The result file: ``output`` (relative to the current directory), else the file's ``output``
    (relative to the study), else the study file's name with ``.h5``."""
    if output is not None:
        return os.path.abspath(output)
    o = doc.get("output")
    if o is None:
        return os.path.splitext(os.path.abspath(path))[0] + ".h5"
    if not isinstance(o, str) or not o.strip():
        raise ctx.error("output", f"expected a file name, got {o!r}")
    return os.path.normpath(o if os.path.isabs(o) else os.path.join(base, o))


def load_study(path: str | os.PathLike[str], output: str | None = None) -> StudySpec:
    """Read and validate a study file.

    ``output`` (a path, relative to the current directory) replaces the file's
    ``output``. Raises :class:`DeckError` for every mistake, naming the file and key.
    """
    path = os.fspath(path)
    doc, ctx = _read_yaml(path)
    if not isinstance(doc, dict):
        raise ctx.error("", "a study file is a YAML mapping with at least 'deck' (see docs/studies.md)")
    _unknown(ctx, "", doc, _TOP_KEYS)
    base = os.path.dirname(os.path.abspath(path))
    series = _read_series(ctx, doc, base)
    grid = _read_grid(ctx, doc.get("grid"), series)
    boundary = _read_boundary(ctx, doc.get("boundary"), grid, series)
    jobs = doc.get("jobs")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ctx.error("jobs", f"expected a number of worker processes >= 1, got {jobs!r}")
    sched = doc.get("scheduler")
    if sched is not None and (not isinstance(sched, str) or not sched.strip()):
        raise ctx.error("scheduler",
                        f"expected a Dask scheduler address such as tcp://host:8786, got {sched!r}")
    out = _read_output(ctx, doc, path, base, output)
    hb = doc.get("hb", False)
    if not isinstance(hb, bool) or (hb and (boundary is None or boundary.field.upper() != "AERO.V")):
        raise ctx.error("hb", f"expected true or false, and true only with a boundary on AERO.V, got {hb!r}")
    return StudySpec(os.path.abspath(path), series, grid, boundary, jobs,
                     sched.strip() if isinstance(sched, str) else None, out, doc, hb=hb)


def spec_from_canonical(text: str, source: str, output: str) -> StudySpec:
    """Rebuild a :class:`StudySpec` from the JSON stored in a result file (for ``--merge``).

    Deck paths are resolved relative to ``source`` (the study file recorded with the
    result); they are not opened, since a merge computes nothing. A malformed ``text``
    raises ValueError, KeyError or TypeError (the caller names the file).
    """
    doc = json.loads(text)
    base = os.path.dirname(os.path.abspath(source))
    series = [Series(s["name"], os.path.normpath(os.path.join(base, s["deck"])), dict(s["set"]), s["deck"])
              for s in doc["series"]]
    b = doc.get("boundary")
    boundary = None if b is None else Boundary(b["field"], b["low"], b["high"], b["tol"],
                                               tuple(b["unstable"]), b["widen"], b["min"], b["max"],
                                               float(b.get("max_window", DEFAULT_MAX_WINDOW)),
                                               bool(b.get("warm_start", False)))  # files before it: plain
    return StudySpec(os.path.abspath(source), series, dict(doc["grid"]), boundary, None, None, output, {})
