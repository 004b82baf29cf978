"""The study result file (HDF5, as ``docs/results.md`` describes it), ``study.csv`` and ``study.png``.

Layout (P points, R runs, S steps):

* ``/points/series``, ``/points/FIELD`` (each grid axis), ``/points/note`` (P,);
  with a boundary ``/points/boundary``, ``/points/stable``, ``/points/unstable``,
  ``/points/amplitude`` (the element input's amplitude of the run at the stable end),
  without it ``/points/status``, ``/points/peak``; ``/points/index`` is the point's
  number in the whole study (a shard holds a subset).
* ``/runs/series``, ``/runs/deck``, ``/runs/FIELD`` for every overridden field (NaN or
  ``""`` where a run does not override it), ``/runs/status``, ``/runs/classification``,
  ``/runs/peak``, ``/runs/wall_time`` (s), ``/runs/error``, ``/runs/amplitude`` (the amplitude of
  the nonlinear element's input over the simulation zone after the forces end, its units) (R,),
  and for every SENSOR NAME of any run ``/runs/envelope/NAME/amplitude`` (final envelope amplitude, the sensor's units),
  ``.../frequency`` (dominant, Hz) and ``.../sigma`` (envelope growth rate, 1/s) (NaN where a
  run has no such sensor or failed). A run re-made with a longer window (``undecided``) has
  the column ``WINDOW_SCALE`` (the factor). Rows are in the order
  the points first use them, so that a merged or resumed study writes the same rows.
* ``/steps/point``, ``/steps/step``, ``/steps/role``, ``/steps/value``, ``/steps/run``
  (row in ``/runs``), ``/steps/classification`` (S,): every run each point used, with
  the classification it was given.
* with ``hb: true``: ``/hb/SERIES/amplitude``, ``velocity``, ``frequency`` (Hz), ``lco``, the
  describing-function curve V(A) of each series (``dynresp hb``).
* root attributes: ``study`` (the definition, JSON), ``study_file``, ``version``,
  ``complete``, ``shard`` (``"I/N"`` or ``""``).

Files are written to a temporary name and renamed (the HDF5 file through
:func:`dynresp_py.fileio.atomic_h5`): the output path never holds a partial file.

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
"""

from __future__ import annotations

import csv
import json
import math
import os
from typing import Any

import h5py
import numpy as np

from ..errors import DeckError
from ..fileio import atomic_h5
from .engine import PointResult, RunStore, classify, run_key
from .spec import Point, StudySpec
from .worker import SENSOR_FIGURES, RunRecord

FORMAT = "dynresp-study 1"
_STR = h5py.string_dtype("utf-8")


def _version() -> str:
    try:
        from .. import __version__

        return str(__version__)
    except Exception:  # noqa: BLE001 - the package may be partly built
        return "0"


def _column(values: list[Any]) -> tuple[np.ndarray, str]:
    """A column for h5py: float64 (NaN = absent), str ("" = absent) or JSON text for mixed types."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64), "float"
    if all(isinstance(v, str) for v in present):
        return np.array(["" if v is None else v for v in values], dtype=object), "str"
    return np.array(["" if v is None else json.dumps(v) for v in values], dtype=object), "json"


def _write(g: h5py.Group, name: str, data: np.ndarray, encoding: str | None = None) -> None:
    if data.dtype == object:
        ds = g.create_dataset(name, data=data, dtype=_STR)
    else:
        ds = g.create_dataset(name, data=data)
    if encoding is not None:
        ds.attrs["encoding"] = encoding


def ordered_runs(points: list[Point], results: dict[int, PointResult], store: RunStore) -> list[RunRecord]:
    """The runs in file order: as the points (in order) first use them, then unused ones by key."""
    seen: dict[Any, None] = {}
    for p in points:
        for s in results[p.index].steps:
            if s.key in store:
                seen.setdefault(s.key, None)
    rest = sorted((k for k in store.records if k not in seen), key=repr)
    return [store[k] for k in [*seen, *rest]]


def point_amplitude(result: PointResult, store: RunStore) -> float:
    """The amplitude of the element's input at a boundary point: that of the run at the stable
    end of its bracket (the run closest to the boundary whose oscillation did not grow, so its
    amplitude is the one the disturbance set, :attr:`RunRecord.amplitude`); NaN without one."""
    for st in reversed(result.steps):
        if st.classification == "stable" and st.value == result.stable and st.key in store:
            return float(store[st.key].amplitude)
    return math.nan


def point_amplitudes(points: list[Point], results: dict[int, PointResult], store: RunStore) -> dict[int, float]:
    """:func:`point_amplitude` of every point, by point index."""
    return {p.index: point_amplitude(results[p.index], store) for p in points}


def hb_curves(spec: StudySpec) -> dict[str, Any]:
    """The describing-function curve V(A) of every series with a nonlinear element (``hb: true``):
    ``dynresp hb`` on the series' deck with its overrides, over the boundary's airspeed range
    (``low`` to ``high`` in steps of at most 2.5 % of ``high``) at its 40 default amplitudes.
    A series without a nonlinear element (or whose map fails) is left out, with a log message."""
    import logging

    from ..deck.deck import load_deck
    from ..model import build
    from ..solvers.hb import hb_map

    assert spec.boundary is not None
    b = spec.boundary
    lo, hi = (b.min if b.min is not None else b.low), (b.max if b.max is not None else b.high)
    vs = np.linspace(lo, hi, max(9, int(math.ceil((hi - lo) / (0.025 * hi))) + 1))
    out: dict[str, Any] = {}
    for s in spec.series:
        try:
            model = build(load_deck(s.deck, overrides=dict(s.set)))
            res = hb_map(model, None, vs)
        except DeckError as e:
            logging.getLogger("dynresp.study").info("hb: series %r left out: %s", s.name, e)
            continue
        out[s.name] = res
    return out


def _write_hb(h: h5py.File, hb_curves: dict[str, Any]) -> None:
    """``/hb/SERIES/{amplitude,velocity,frequency}``: the describing-function curve of each series."""
    g = h.create_group("hb")
    for name, r in hb_curves.items():
        sg = g.create_group(name.replace("/", "_") or "study")
        sg.attrs["series"] = name
        sg.attrs["element"], sg.attrs["signal"] = r.element, r.signal
        for k in ("amplitude", "velocity", "frequency", "lco"):
            _write(sg, k, np.asarray(getattr(r, k), dtype=np.float64))


def write_result(path: str, spec: StudySpec, points: list[Point], results: dict[int, PointResult],
                 store: RunStore, complete: bool, shard: str = "",
                 hb_curves: dict[str, Any] | None = None) -> None:
    """Write the result file for ``points`` (all of the study, or one shard's) atomically.
    ``hb_curves`` (series name -> :class:`~dynresp_py.solvers.hb.HBResult`) adds ``/hb``."""
    runs = ordered_runs(points, results, store)
    row = {run_key(r.series, r.overrides): i for i, r in enumerate(runs)}
    with atomic_h5(path) as h:
        h.attrs["format"] = FORMAT
        h.attrs["study"] = spec.canonical()
        h.attrs["study_file"] = spec.source
        h.attrs["version"] = _version()
        h.attrs["complete"] = bool(complete)
        h.attrs["shard"] = shard
        h.attrs["deck_digests"] = json.dumps(spec.digests, sort_keys=True)
        if spec.boundary is not None:
            h.attrs["boundary_field"] = spec.boundary.field
        g = h.create_group("points")
        _write(g, "index", np.array([p.index for p in points], dtype=np.int64))
        _write(g, "series", np.array([p.series.name for p in points], dtype=object))
        for axis in spec.grid:
            col, enc = _column([dict(p.grid)[axis] for p in points])
            _write(g, axis, col, None if enc != "json" else enc)
        res = [results[p.index] for p in points]
        if spec.boundary is not None:
            for name in ("boundary", "stable", "unstable"):
                _write(g, name, np.array([getattr(r, name) for r in res], dtype=np.float64))
            g["boundary"].attrs["field"] = spec.boundary.field
            amp = point_amplitudes(points, results, store)
            _write(g, "amplitude", np.array([amp[p.index] for p in points], dtype=np.float64))
        else:
            _write(g, "status", np.array([r.status for r in res], dtype=object))
            _write(g, "peak", np.array([r.peak for r in res], dtype=np.float64))
        _write(g, "note", np.array([r.note for r in res], dtype=object))

        g = h.create_group("runs")
        _write(g, "series", np.array([r.series for r in runs], dtype=object))
        _write(g, "deck", np.array([r.deck for r in runs], dtype=object))
        fields: dict[str, None] = dict.fromkeys(spec.fields())
        for r in runs:
            for k in r.overrides:
                fields.setdefault(k, None)
        for k in fields:
            col, enc = _column([r.overrides.get(k) for r in runs])
            _write(g, k, col, enc)
        g.attrs["fields"] = json.dumps(list(fields))
        _write(g, "status", np.array([r.status for r in runs], dtype=object))
        if spec.boundary is not None:
            cls = [classify(r, spec.boundary.unstable) for r in runs]
        else:
            cls = ["error" if r.error else r.status for r in runs]
        _write(g, "classification", np.array(cls, dtype=object))
        _write(g, "peak", np.array([r.peak for r in runs], dtype=np.float64))
        _write(g, "wall_time", np.array([r.wall for r in runs], dtype=np.float64))
        _write(g, "error", np.array([r.error for r in runs], dtype=object))
        _write(g, "amplitude", np.array([r.amplitude for r in runs], dtype=np.float64))
        names: dict[str, None] = {}
        for r in runs:
            names.update(dict.fromkeys(r.sensors))
        if names:
            eg = g.create_group("envelope")
            for nm in names:
                sg = eg.create_group(nm)
                for fig in SENSOR_FIGURES:
                    _write(sg, fig, np.array([r.sensors.get(nm, {}).get(fig, math.nan) for r in runs],
                                             dtype=np.float64))

        steps = [(p.index, s) for p in points for s in results[p.index].steps]
        g = h.create_group("steps")
        _write(g, "point", np.array([i for i, _ in steps], dtype=np.int64))
        _write(g, "step", np.array([s.step for _, s in steps], dtype=np.int64))
        _write(g, "role", np.array([s.role for _, s in steps], dtype=object))
        _write(g, "value", np.array([s.value for _, s in steps], dtype=np.float64))
        _write(g, "run", np.array([row.get(s.key, -1) for _, s in steps], dtype=np.int64))
        _write(g, "classification", np.array([s.classification for _, s in steps], dtype=object))
        if hb_curves:
            _write_hb(h, hb_curves)


def _text(x: Any) -> str:
    return x.decode("utf-8") if isinstance(x, bytes) else str(x)


def _records(g: h5py.Group) -> list[RunRecord]:
    """The run records of a result file's ``/runs`` group."""
    fields = json.loads(_text(g.attrs["fields"]))
    n = g["status"].shape[0]

    def col(name: str) -> list[Any]:
        ds = g[name]
        enc = _text(ds.attrs.get("encoding", "float" if ds.dtype.kind == "f" else "str"))
        if enc == "float":
            return [None if math.isnan(v) else float(v) for v in ds[()]]
        vals = [_text(v) for v in ds[()]]
        if enc == "json":
            return [None if v == "" else json.loads(v) for v in vals]
        return [None if v == "" else v for v in vals]

    series, decks = col("series"), col("deck")
    status, peak = col("status"), g["peak"][()]
    wall, err = g["wall_time"][()], col("error")
    fcols = {k: col(k) for k in fields}
    env = {nm: {fig: sg[fig][()] for fig in SENSOR_FIGURES if fig in sg}
           for nm, sg in g["envelope"].items()} if "envelope" in g else {}
    amp = g["amplitude"][()] if "amplitude" in g else np.full(n, math.nan)
    recs = []
    for i in range(n):
        ov = {k: fcols[k][i] for k in fields if fcols[k][i] is not None}
        sensors = {nm: {fig: float(v[i]) for fig, v in figs.items()} for nm, figs in env.items()
                   if not all(math.isnan(float(v[i])) for v in figs.values())}
        recs.append(RunRecord(series[i] or "", decks[i] or "", ov, status[i] or "", float(peak[i]),
                              float(wall[i]), err[i] or "", sensors, float(amp[i])))
    return recs


def read_runs(path: str) -> tuple[list[RunRecord], dict[str, Any]]:
    """The run records and root attributes of a study result file.

    Raises :class:`DeckError` when the file is not a study result.
    """
    try:
        h = h5py.File(path, "r")
    except OSError as e:
        raise DeckError(f"cannot open as a study result file: {e}", file=path) from None
    with h:
        if _text(h.attrs.get("format", "")) != FORMAT or "runs" not in h:
            raise DeckError("not a dynresp study result file (no 'format' attribute or /runs)", file=path)
        attrs = {k: (_text(v) if isinstance(v, bytes | str) else v) for k, v in h.attrs.items()}
        try:
            recs = _records(h["runs"])
        except (KeyError, ValueError, IndexError, TypeError, OSError) as e:   # a damaged or foreign file
            raise DeckError(f"damaged study result file: /runs cannot be read ({type(e).__name__}: {e})",
                            file=path) from None
    return recs, attrs


# ----------------------------------------------------------------------------------------------
# csv and figure


def write_csv(path: str, spec: StudySpec, points: list[Point], results: dict[int, PointResult]) -> None:
    """One row per point: series, each grid axis, then boundary/stable/unstable or status/peak, note."""
    cols = ["series", *spec.grid]
    cols += ["boundary", "stable", "unstable"] if spec.boundary is not None else ["status", "peak"]
    cols.append("note")
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for p in points:
            r = results[p.index]
            row: list[Any] = [p.series.name, *[v for _, v in p.grid]]
            if spec.boundary is not None:
                row += [_num(r.boundary), _num(r.stable), _num(r.unstable)]
            else:
                row += [r.status, _num(r.peak)]
            row.append(r.note)
            w.writerow(row)
    os.replace(tmp, path)


def _num(x: float) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else repr(float(x))


_FIELD_UNITS = {"AERO.V": "airspeed, m/s in SI decks", "AERO.RHO": "air density, kg/m^3 in SI decks",
                "SCALE": "force amplitude, N or N m in SI decks", "TOFF": "s", "DT": "s", "TWF": "s"}


def _field_label(field: str) -> str:
    """An axis label for a study field: the address and, where known, what it is and its unit."""
    unit = _FIELD_UNITS.get(field) or _FIELD_UNITS.get(field.rsplit(".", 1)[-1])
    return f"{field} ({unit})" if unit else f"{field} (deck units)"


def write_plot(path: str, spec: StudySpec, points: list[Point], results: dict[int, PointResult],
               amplitudes: dict[int, float] | None = None, hb_curves: dict[str, Any] | None = None) -> None:
    """The boundary (or the peak) against the first grid axis, one curve per series (figure 17 style).

    Further grid axes give one curve per series and value combination. Without a grid,
    the values are shown per series. With ``hb_curves`` (series name -> HBResult) and the points'
    ``amplitudes`` (:func:`point_amplitudes`), a second panel draws each series' describing-function
    curve V(A) with its bisection boundary placed on the amplitude axis.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    two = bool(hb_curves) and spec.boundary is not None and amplitudes is not None
    fig, axs = plt.subplots(1, 2 if two else 1, figsize=(12.0 if two else 6.4, 4.4), squeeze=False)
    colors = _boundary_axes(axs[0, 0], spec, points, results)
    if two:
        _hb_axes(axs[0, 1], spec, points, results, amplitudes or {}, hb_curves or {}, colors)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def _hb_axes(ax: Any, spec: StudySpec, points: list[Point], results: dict[int, PointResult],
             amplitudes: dict[int, float], hb_curves: dict[str, Any], colors: dict[str, str]) -> None:
    """V(A) of each series (line) and its bisection boundary at the runs' input amplitudes
    (markers with the bracket as error bars) on a log amplitude axis."""
    assert spec.boundary is not None
    for name, r in hb_curves.items():
        c = colors.get(name)
        ok = np.isfinite(r.velocity)
        ln = ax.plot(r.amplitude[ok], r.velocity[ok], "-", color=c, label=f"{name or 'study'}: V(A)")
        c = ln[0].get_color()
        pts = [(amplitudes.get(p.index, math.nan), results[p.index]) for p in points if p.series.name == name]
        pts = [(a, q) for a, q in pts if math.isfinite(a) and a > 0 and math.isfinite(q.boundary)]
        if pts:
            ys = np.array([q.boundary for _, q in pts])
            err = np.vstack([ys - [q.stable for _, q in pts], [q.unstable for _, q in pts] - ys])
            ax.errorbar([a for a, _ in pts], ys, yerr=err, fmt="o", mfc="none", capsize=3, color=c,
                        label=f"{name or 'study'}: time marching")
    ax.set_xscale("log")
    sig = next(iter(hb_curves.values())).signal
    ax.set_xlabel(f"amplitude of the element input {sig} over the simulation zone (its units)")
    ax.set_ylabel(_field_label(spec.boundary.field))
    ax.set_ylim(spec.boundary.low, spec.boundary.high)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title("describing function V(A) and the bisection boundary", fontsize=10)


def _boundary_axes(ax: Any, spec: StudySpec, points: list[Point], results: dict[int, PointResult]) -> dict[str, str]:
    """The figure-17 panel on ``ax``; returns the colour of each series' curve (by series name)."""
    colors: dict[str, str] = {}
    ykey = "boundary" if spec.boundary is not None else "peak"
    ylabel = _field_label(spec.boundary.field) if spec.boundary is not None else \
        "peak of the first SENSOR (its units: rad or deck length)"
    axes = list(spec.grid)
    curves: dict[tuple[Any, ...], list[tuple[Any, float, float, float]]] = {}
    where: dict[tuple[Any, Any], str] = {}  # points without a boundary: ^ stable at high, v unstable at low
    for p in points:
        r = results[p.index]
        g = dict(p.grid)
        label = (p.series.name, *[(a, g[a]) for a in axes[1:]])
        x = g[axes[0]] if axes else p.series.name
        lo, hi = (r.stable, r.unstable) if spec.boundary is not None else (math.nan, math.nan)
        curves.setdefault(label, []).append((x, float(getattr(r, ykey)), lo, hi))
        if spec.boundary is not None and not math.isfinite(r.boundary):
            cls = {st.role: st.classification for st in r.steps}
            where[(label, x)] = "^" if "stable" in (cls.get("high"), cls.get("widen-high")) else \
                "v" if "unstable" in (cls.get("low"), cls.get("widen-low")) else "x"
    missing: list[tuple[Any, float, str]] = []  # boundary points without a boundary: (x, edge, marker)
    numeric_x = bool(axes) and all(isinstance(x, int | float) for c in curves.values() for x, *_ in c)
    for label, pts in curves.items():
        name = ", ".join([label[0] or "study", *[f"{a}={v}" for a, v in label[1:]]]) if len(curves) > 1 or \
            label[0] else None
        xs = [x for x, *_ in pts]
        ys = np.array([y for _, y, _, _ in pts])
        if spec.boundary is not None:
            lo = np.array([v for *_, v, _ in pts])
            hi = np.array([v for *_, v in pts])
            err = np.vstack([ys - lo, hi - ys])
            eb = ax.errorbar(xs if numeric_x else list(map(str, xs)), ys, yerr=err, marker="o", capsize=3,
                             label=name)
            color = eb.lines[0].get_color()
            colors.setdefault(label[0], color)
            for x, y, _a, _b in pts:
                if not math.isfinite(y):  # no boundary: a marker at the axis edge it lies beyond
                    m = where.get((label, x), "x")
                    missing.append((x, spec.boundary.high if m == "^" else spec.boundary.low, m))
                    ax.plot([x if numeric_x else str(x)], [missing[-1][1]], m, ms=9, mfc="none",
                            mew=1.5, color=color, clip_on=False)
        else:
            ax.plot(xs if numeric_x else list(map(str, xs)), ys, marker="o", label=name)
    if numeric_x:
        xv = np.array([x for c in curves.values() for x, *_ in c], dtype=float)
        if np.all(xv > 0) and xv.max() / xv.min() > 20:
            ax.set_xscale("log")
    ax.set_xlabel(_field_label(axes[0]) if axes else "series")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if missing and spec.boundary is not None:
        ax.set_ylim(spec.boundary.low, spec.boundary.high)
        lo_, hi_ = spec.boundary.low, spec.boundary.high
        for m, text in (("^", f"no boundary up to {hi_:g} (stable there)"),
                        ("v", f"no boundary down to {lo_:g} (unstable there)"),
                        ("x", "no boundary: a run failed or the response is not monotonic")):
            if any(mm == m for *_, mm in missing):
                ax.plot([], [], m, mfc="none", mew=1.5, color="0.3", label=text)
    if any(ln.get_label() and not ln.get_label().startswith("_") for ln in ax.get_lines()) or \
            ax.containers:
        handles, labels = ax.get_legend_handles_labels()
        if labels:
            ax.legend(fontsize=8)
    title = "stability boundary" if spec.boundary is not None else "peak response"
    ax.set_title(f"{title}: {os.path.basename(spec.source)}", fontsize=10)
    return colors
