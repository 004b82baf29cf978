"""``dynresp check SUITE``: regression checks of a folder of decks against stored results.

A suite is a folder holding decks (``*.dat``), a reference result beside each checked
deck (``DECK.ref.h5``, the ``dynresp run`` file format) and ``check.yaml``::

    defaults: {rtol: 1.0e-6, atol: 1.0e-12}    # used where a signal gives none
    signals:                                    # what is compared (default: every /signals/*)
      TH: {rtol: 1.0e-4}                        # a name is /signals/NAME
      outputs/101_5: {atol: 1.0e-9}             # a path with '/' is that dataset
    status: true                                # the run's status must match (default true)
    decks:                                      # optional: which decks (default every *.dat)
      fin.dat: {set: {AERO.V: 120}}             # per deck: overrides, signals, rtol, atol
      # or a list of names / globs: [fin.dat, "section_*.dat"]

A signal passes when ``max |new - ref| <= atol + rtol * max |ref|`` (tolerances on the
scale of the reference signal, not point by point, so zero crossings do not fail).
``/time`` is always compared (``rtol`` 1e-12). A deck without a reference is skipped;
``--update`` runs every selected deck and writes its reference.

Layer 8 (tests/test_layers.py): imported within ``study`` and by cli and the layers above.
"""

from __future__ import annotations

import glob
import math
import os
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np
import yaml

from ..errors import DeckError
from ..io.hdf5 import write_result

CONFIG = "check.yaml"
REF_SUFFIX = ".ref.h5"


@dataclass
class Tol:
    rtol: float
    atol: float


@dataclass
class DeckConfig:
    """What is checked for one deck: overrides and signal -> tolerance (None: every signal)."""

    path: str
    overrides: dict[str, Any]
    signals: dict[str, Tol] | None
    default: Tol
    status: bool


@dataclass
class SignalCheck:
    name: str
    max_error: float
    allowed: float
    ok: bool
    message: str = ""


@dataclass
class DeckCheck:
    """``result``: ``pass``, ``fail``, ``error`` (the run failed), ``skip`` (no reference), ``updated``."""

    deck: str
    result: str
    signals: list[SignalCheck] = field(default_factory=list)
    message: str = ""
    wall: float = 0.0


@dataclass
class CheckReport:
    suite: str
    decks: list[DeckCheck]
    update: bool = False

    @property
    def ok(self) -> bool:
        checked = [d for d in self.decks if d.result != "skip"]
        return bool(checked) and all(d.result in ("pass", "updated") for d in checked)

    def table(self, quiet: bool = False) -> str:
        """A plain-text table (one row per compared signal) and a summary line."""
        rows = [("deck", "signal", "max error", "allowed", "result")]
        for d in self.decks:
            for sc in d.signals:
                if quiet and sc.ok:
                    continue
                rows.append((d.deck, sc.name, _e(sc.max_error), _e(sc.allowed),
                             ("pass" if sc.ok else "FAIL") + (f" ({sc.message})" if sc.message else "")))
            if d.message or not d.signals:
                if quiet and d.result in ("pass", "skip", "updated"):
                    continue
                word = d.result.upper() if d.result in ("fail", "error") else d.result
                rows.append((d.deck, "-", "-", "-", word + (f" ({d.message})" if d.message else "")))
        widths = [max(len(r[i]) for r in rows) for i in range(4)]
        lines = ["  ".join(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  " + r[4]
                 for r in rows]
        n = {k: sum(d.result == k for d in self.decks) for k in ("pass", "fail", "error", "skip", "updated")}
        summary = ", ".join(f"{v} {k}" for k, v in n.items() if v)
        if not [d for d in self.decks if d.result != "skip"]:
            summary += "; nothing was checked (no reference results: run with --update)"
        lines.append(f"{'OK' if self.ok else 'FAILED'}: {summary or 'no decks'}")
        return "\n".join(lines)

    def write_junit(self, path: str) -> None:
        """A JUnit XML report: one testsuite, one testcase per deck."""
        label = os.path.basename(os.path.normpath(self.suite))
        suite = ET.Element("testsuite", name=f"dynresp check {label}",
                           tests=str(len(self.decks)),
                           failures=str(sum(d.result == "fail" for d in self.decks)),
                           errors=str(sum(d.result == "error" for d in self.decks)),
                           skipped=str(sum(d.result == "skip" for d in self.decks)),
                           time=f"{sum(d.wall for d in self.decks):.3f}")
        for d in self.decks:
            case = ET.SubElement(suite, "testcase", classname=os.path.basename(os.path.normpath(self.suite)),
                                 name=d.deck, time=f"{d.wall:.3f}")
            bad = [s for s in d.signals if not s.ok]
            text = "\n".join(f"{s.name}: max error {_e(s.max_error)} > allowed {_e(s.allowed)}"
                             + (f" ({s.message})" if s.message else "") for s in bad)
            if d.result == "fail":
                el = ET.SubElement(case, "failure", message=d.message or f"{len(bad)} signal(s) differ")
                el.text = text or d.message
            elif d.result == "error":
                el = ET.SubElement(case, "error", message=d.message)
                el.text = d.message
            elif d.result == "skip":
                ET.SubElement(case, "skipped", message=d.message)
            out = ET.SubElement(case, "system-out")
            out.text = "\n".join(f"{s.name}: max error {_e(s.max_error)}, allowed {_e(s.allowed)}"
                                 for s in d.signals)
        ET.indent(suite)
        tmp = path + ".tmp"
        ET.ElementTree(suite).write(tmp, encoding="utf-8", xml_declaration=True)
        os.replace(tmp, path)


def _e(x: float) -> str:
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3e}"


# ----------------------------------------------------------------------------------------------
# configuration


def _tol(path: str, key: str, v: Any, base: Tol) -> Tol:
    if v is None:
        return base
    if not isinstance(v, dict):
        raise DeckError(f"expected a mapping with rtol and/or atol, got {v!r}", file=path, card=key)
    for k in v:
        if k not in ("rtol", "atol"):
            raise DeckError(f"unknown key {k!r}; expected rtol or atol", file=path, card=f"{key}.{k}")
    out = []
    for k in ("rtol", "atol"):
        x = v.get(k, getattr(base, k))
        if isinstance(x, str):
            try:
                x = float(x)
            except ValueError:
                pass
        if isinstance(x, bool) or not isinstance(x, int | float) or not x >= 0:
            raise DeckError(f"expected a number >= 0, got {x!r}", file=path, card=f"{key}.{k}")
        out.append(float(x))
    return Tol(*out)


def _signals(path: str, key: str, v: Any, base: Tol) -> dict[str, Tol] | None:
    if v is None:
        return None
    if isinstance(v, list):
        v = dict.fromkeys(v)
    if not isinstance(v, dict):
        raise DeckError("expected a list of signal names or a mapping name -> {rtol, atol}", file=path,
                        card=key)
    return {(str(k) if "/" in str(k) else str(k).upper()): _tol(path, f"{key}.{k}", t, base)
            for k, t in v.items()}


def load_config(suite: str) -> list[DeckConfig]:
    """The decks of a suite and what to compare for each (``check.yaml`` optional)."""
    if not os.path.isdir(suite):
        raise DeckError("not a folder", file=suite, card="SUITE")
    path = os.path.join(suite, CONFIG)
    doc: dict[str, Any] = {}
    if os.path.exists(path):
        try:
            with open(path, encoding="utf-8") as fh:
                doc = yaml.safe_load(fh) or {}
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise DeckError(f"not valid YAML: {getattr(e, 'problem', e)}", file=path,
                            line=mark.line + 1 if mark else None) from None
        if not isinstance(doc, dict):
            raise DeckError("expected a mapping (defaults, signals, status, decks)", file=path)
        for k in doc:
            if k not in ("defaults", "signals", "status", "decks"):
                raise DeckError(f"unknown key {k!r}; expected defaults, signals, status or decks", file=path,
                                card=str(k))
    default = _tol(path, "defaults", doc.get("defaults"), Tol(1e-6, 1e-12))
    signals = _signals(path, "signals", doc.get("signals"), default)
    status = doc.get("status", True)
    if not isinstance(status, bool):
        raise DeckError(f"expected true or false, got {status!r}", file=path, card="status")
    decks = doc.get("decks")
    per: dict[str, dict[str, Any]] = {}
    if decks is None:
        names = sorted(os.path.basename(p) for p in glob.glob(os.path.join(glob.escape(suite), "*.dat")))
    elif isinstance(decks, list):
        names = []
        for pat in decks:
            found = glob.glob(os.path.join(glob.escape(suite), str(pat)))
            hits = sorted(os.path.relpath(p, suite) for p in found)
            if not hits:
                raise DeckError(f"no deck matches {pat!r}", file=path, card="decks")
            names += [h for h in hits if h not in names]
    elif isinstance(decks, dict):
        names = []
        for name, opts in decks.items():
            if not os.path.isfile(os.path.join(suite, str(name))):
                raise DeckError(f"deck not found: {os.path.join(suite, str(name))}", file=path,
                                card=f"decks.{name}")
            opts = opts or {}
            if not isinstance(opts, dict):
                raise DeckError("expected a mapping (set, signals, rtol, atol)", file=path,
                                card=f"decks.{name}")
            for k in opts:
                if k not in ("set", "signals", "rtol", "atol"):
                    raise DeckError(f"unknown key {k!r}; expected set, signals, rtol or atol", file=path,
                                    card=f"decks.{name}.{k}")
            names.append(str(name))
            per[str(name)] = opts
    else:
        raise DeckError("expected a list of deck names or a mapping name -> options", file=path, card="decks")
    out = []
    for name in names:
        o = per.get(name, {})
        tol = _tol(path, f"decks.{name}", {k: o[k] for k in ("rtol", "atol") if k in o} or None, default)
        sig = _signals(path, f"decks.{name}.signals", o.get("signals"), tol)
        if sig is None and signals is not None:
            sig = {k: (t if t is not default else tol) for k, t in signals.items()}
        ov = o.get("set") or {}
        if not isinstance(ov, dict):
            raise DeckError("expected a mapping of field address to value", file=path,
                            card=f"decks.{name}.set")
        out.append(DeckConfig(os.path.join(suite, name), {str(k).upper(): v for k, v in ov.items()}, sig, tol,
                              status))
    return out


def reference_path(deck: str) -> str:
    """``DIR/NAME.dat`` -> ``DIR/NAME.ref.h5``."""
    return os.path.splitext(deck)[0] + REF_SUFFIX


# ----------------------------------------------------------------------------------------------
# comparison


def _dataset(name: str) -> str:
    return name if "/" in name else f"signals/{name}"


def _text(x: Any) -> str:
    return x.decode("utf-8") if isinstance(x, bytes) else str(x)


def compare(new_path: str, ref_path: str, cfg: DeckConfig) -> tuple[list[SignalCheck], str]:
    """Compare two ``dynresp run`` files; returns the signal checks and a deck-level message."""
    checks: list[SignalCheck] = []
    msgs: list[str] = []
    with h5py.File(new_path, "r") as new, h5py.File(ref_path, "r") as ref:
        if cfg.status:
            a, b = _text(new.attrs.get("status", "")), _text(ref.attrs.get("status", ""))
            if a != b:
                msgs.append(f"status {a!r}, reference {b!r}")
        names = dict(cfg.signals) if cfg.signals is not None else {
            k: cfg.default for k in (ref["signals"].keys() if "signals" in ref else [])}
        items = [("time", Tol(1e-12, 0.0)), *names.items()]
        for name, tol in items:
            ds = _dataset(name) if name != "time" else "time"
            if ds not in ref:
                checks.append(SignalCheck(name, math.nan, math.nan, False,
                                          "not in the reference; run --update"))
                continue
            if ds not in new:
                checks.append(SignalCheck(name, math.nan, math.nan, False, "not in the new result"))
                continue
            if not (isinstance(new[ds], h5py.Dataset) and isinstance(ref[ds], h5py.Dataset)):
                checks.append(SignalCheck(name, math.nan, math.nan, False, "a group, not a dataset"))
                continue
            x, y = np.asarray(new[ds][()], dtype=float), np.asarray(ref[ds][()], dtype=float)
            if x.shape != y.shape:
                checks.append(SignalCheck(name, math.nan, math.nan, False,
                                          f"shape {x.shape}, reference {y.shape}"))
                continue
            scale = float(np.max(np.abs(y))) if y.size else 0.0
            err = float(np.max(np.abs(x - y))) if y.size else 0.0
            allowed = tol.atol + tol.rtol * scale
            ok = bool(np.all(np.isfinite(x)) and err <= allowed) if y.size else True
            checks.append(SignalCheck(name, err, allowed, ok, "" if np.all(np.isfinite(x)) else "non-finite"))
    return checks, "; ".join(msgs)


def _default_runner(deck: str, overrides: dict[str, Any]) -> Any:
    import dynresp_py as dr

    return dr.run(deck, overrides=overrides or None)


def check_suite(suite: str, update: bool = False,
                runner: Callable[[str, dict[str, Any]], Any] | None = None) -> CheckReport:
    """Run every selected deck of ``suite`` and compare it with (or, with ``update``, write) its reference.

    ``runner(deck, overrides)`` returns an object with ``save(path)`` (default
    :func:`dynresp_py.run`).
    """
    runner = runner or _default_runner
    decks = load_config(suite)
    report = CheckReport(suite, [], update)
    for cfg in decks:
        name = os.path.relpath(cfg.path, suite)
        ref = reference_path(cfg.path)
        if not update and not os.path.exists(ref):
            report.decks.append(DeckCheck(name, "skip", message=f"no reference {os.path.basename(ref)}"))
            continue
        t0 = time.perf_counter()
        fd, tmp = tempfile.mkstemp(suffix=".h5", prefix=".check-", dir=os.path.dirname(ref) or ".")
        os.close(fd)
        try:
            try:
                res = runner(cfg.path, cfg.overrides)
                write_result(res, tmp)
            except Exception as e:  # noqa: BLE001 - a failing deck is a failed check, the suite goes on
                report.decks.append(DeckCheck(name, "error", message=f"{type(e).__name__}: {e}",
                                              wall=time.perf_counter() - t0))
                continue
            if update:
                os.replace(tmp, ref)
                report.decks.append(DeckCheck(name, "updated", message=f"wrote {os.path.basename(ref)}",
                                              wall=time.perf_counter() - t0))
                continue
            try:
                checks, msg = compare(tmp, ref, cfg)
            except OSError as e:  # a damaged reference file
                report.decks.append(DeckCheck(name, "error", message=f"cannot read {os.path.basename(ref)}: {e}",
                                              wall=time.perf_counter() - t0))
                continue
            ok = all(c.ok for c in checks) and not msg
            report.decks.append(DeckCheck(name, "pass" if ok else "fail", checks, msg,
                                          wall=time.perf_counter() - t0))
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return report


__all__ = ["CheckReport", "DeckCheck", "SignalCheck", "check_suite", "compare", "load_config",
           "reference_path"]
