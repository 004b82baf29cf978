"""Eigenfrequencies of a deck's modal model, as given and "modified and fixed" (paper Table 1).

The paper's section 2.3.1 checks a modal model built with a fictitious mass: the modes of the
*modified* structure (fictitious inertia on the hinge, actuator spring reduced) are used, the
fictitious inertia is removed and the stiffness restored in modal coordinates (CMASS2 / CONM2 /
CELAS2, eqs. 50-52), and the frequencies of that "modified and fixed" model are compared with
the baseline structure's. This module computes

* the frequencies of the model **as given**: ``eig(GK0, GM0)`` (MODE, GMASS, GSTIF);
* the frequencies **modified and fixed**: ``eig(GK, GM)`` after the CMASS2 / CONM2 / CELAS2
  additions;

and sets them side by side with a baseline list (a small text file) when one is supplied, with
the relative difference, optionally normalized by a reference frequency.

Units: frequencies in Hz (the generalized matrices are in the deck's consistent units;
``omega^2`` are the eigenvalues of ``GM^-1 GK``). A negative eigenvalue (an over-removed spring)
is reported as a negative frequency ``-sqrt(|lambda|) / (2 pi)`` and flagged.

Baseline file format (``dynresp modes --baseline FILE``)::

    # any comment line
    # fref_hz: 59.79          (optional: the reference frequency for --normalize)
    1 33.901 fin 1 in-plane bending
    2 34.112 fin 2 in-plane bending

one mode per line: mode number, frequency in Hz, an optional name (the rest of the line). The
modes are matched in order of frequency (the i-th lowest of each list).

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DeckError, NumericalCheckError


@dataclass
class Baseline:
    """A baseline list: frequencies (Hz), mode names and the optional reference frequency (Hz)."""

    freq: np.ndarray
    names: list[str]
    fref: float | None = None
    path: str = ""


@dataclass
class ModesTable:
    """The comparison table. All frequencies in Hz (before normalization)."""

    given: np.ndarray  # eig(GK0, GM0), sorted
    fixed: np.ndarray  # eig(GK, GM), sorted
    given_matched: np.ndarray | None = None  # given[k] of the as-given mode paired with each fixed mode
    baseline: Baseline | None = None
    fref: float | None = None  # reference frequency used for normalization (None: not normalized)
    notes: list[str] = field(default_factory=list)

    @property
    def rel_error(self) -> np.ndarray | None:
        """fixed / baseline - 1 for the modes both lists have (None without a baseline)."""
        if self.baseline is None:
            return None
        m = min(len(self.fixed), len(self.baseline.freq))
        return self.fixed[:m] / self.baseline.freq[:m] - 1.0

    @property
    def max_rel_error(self) -> float | None:
        """max |fixed / baseline - 1| over the compared modes (None without a baseline)."""
        e = self.rel_error
        return None if e is None or len(e) == 0 else float(np.abs(e).max())

    def text(self) -> str:
        """The printed table (what ``dynresp modes`` shows)."""
        scale = 1.0 / self.fref if self.fref else 1.0
        unit = "normalized" if self.fref else "Hz"
        n = max(len(self.given), len(self.fixed), len(self.baseline.freq) if self.baseline else 0)
        has_base = self.baseline is not None
        cols = ["mode"] + (["baseline"] if has_base else []) + ["as given", "modified+fixed"]
        if has_base:
            cols += ["diff %", "name"]
        head = f"{cols[0]:>4}" + "".join(f" {c:>15}" for c in cols[1:4 if has_base else 3])
        if has_base:
            head += f" {cols[4]:>8}  {cols[5]}"
        lines = [f"Eigenfrequencies ({unit}" + (f", reference {self.fref:.4f} Hz" if self.fref else "") + ")",
                 head]

        def cell(arr: np.ndarray, i: int) -> str:
            return f" {arr[i] * scale:15.4f}" if i < len(arr) else f" {'':>15}"

        err = self.rel_error
        for i in range(n):
            row = f"{i + 1:4d}"
            if has_base:
                row += cell(self.baseline.freq, i)
            row += cell(self.given if self.given_matched is None else self.given_matched, i) + cell(self.fixed, i)
            if has_base:
                row += f" {err[i] * 100:8.3f}" if err is not None and i < len(err) else f" {'':>8}"
                row += "  " + (self.baseline.names[i] if i < len(self.baseline.names) else "")
            lines.append(row)
        if has_base and self.max_rel_error is not None:
            lines.append(f"max |modified+fixed / baseline - 1| = {self.max_rel_error * 100:.3f} % "
                         f"over {len(err)} modes")
        if self.given_matched is not None:
            lines.append("as given: the mode of (GM0, GK0) that pairs with the row's modified-and-fixed mode "
                         "(largest mass-weighted correlation)")
        lines += [f"note: {t}" for t in self.notes]
        return "\n".join(lines)


def eigenfrequencies(GM: np.ndarray, GK: np.ndarray, what: str = "model") -> tuple[np.ndarray, list[str]]:
    """Frequencies (Hz, ascending) of ``GK x = omega^2 GM x`` and notes on anything odd
    (:func:`eigenmodes` without the vectors; a negative stiffness eigenvalue is a negative frequency)."""
    f, _, notes = eigenmodes(GM, GK, what)
    return f, notes


def eigenmodes(GM: np.ndarray, GK: np.ndarray, what: str = "model") -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Frequencies (Hz, ascending), eigenvectors (columns, GM-normalized) and notes.

    GM must be symmetric positive definite (a removed fictitious mass larger than the mass that
    is there makes it indefinite: NumericalCheckError). A negative eigenvalue of the stiffness
    gives a negative frequency and a note.
    """
    GM = np.asarray(GM, float)
    GK = np.asarray(GK, float)
    notes: list[str] = []
    if GM.shape != GK.shape or GM.ndim != 2 or GM.shape[0] != GM.shape[1]:
        raise NumericalCheckError(f"{what}: GM {GM.shape} and GK {GK.shape} must be square and alike", "modes")
    if not (np.all(np.isfinite(GM)) and np.all(np.isfinite(GK))):
        raise NumericalCheckError(f"{what}: GM or GK holds NaN or Inf", "modes")
    GMs = 0.5 * (GM + GM.T)
    GKs = 0.5 * (GK + GK.T)
    try:
        L = np.linalg.cholesky(GMs)
    except np.linalg.LinAlgError:
        ev = np.linalg.eigvalsh(GMs)
        raise NumericalCheckError(
            f"{what}: the generalized mass is not positive definite (smallest eigenvalue {ev.min():.4g}): "
            "a CMASS2/CONM2 removes more mass than the modes carry; check its value and DOF", "modes") from None
    Li = np.linalg.inv(L)
    lam, y = np.linalg.eigh(Li @ GKs @ Li.T)
    if np.any(lam < 0):
        notes.append(f"{what}: {int(np.sum(lam < 0))} negative stiffness eigenvalue(s) (shown as negative "
                     "frequencies): a CELAS2 removes more stiffness than there is")
    f = np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * math.pi)
    return f, Li.T @ y, notes


def pair_modes(GM0: np.ndarray, v_given: np.ndarray, v_fixed: np.ndarray) -> np.ndarray:
    """For each fixed mode, the index of the as-given mode it pairs with.

    Correlation: MAC weighted by GM0, ``|a^T GM0 b|^2 / ((a^T GM0 a)(b^T GM0 b))``; the pairing
    maximizes the total correlation, one to one (linear_sum_assignment).
    """
    from scipy.optimize import linear_sum_assignment

    W = 0.5 * (GM0 + GM0.T)
    c = v_given.T @ W @ v_fixed
    na = np.einsum("ij,ik,kj->j", v_given, W, v_given)
    nb = np.einsum("ij,ik,kj->j", v_fixed, W, v_fixed)
    mac = np.abs(c) ** 2 / np.outer(np.abs(na), np.abs(nb))
    rows, cols = linear_sum_assignment(-mac)
    out = np.empty(v_fixed.shape[1], int)
    out[cols] = rows
    return out


def read_baseline(path: str | os.PathLike[str]) -> Baseline:
    """Read a baseline list (format in the module docstring); errors are DeckError with the line."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as e:
        raise DeckError(f"cannot read the baseline file ({e.strerror})", file=path) from None
    freq: list[float] = []
    names: list[str] = []
    fref = None
    for i, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = re.match(r"#\s*fref_hz\s*[:=]\s*([-+0-9.eE]+)", line)
            if m:
                fref = float(m.group(1))
            continue
        parts = line.split(None, 2)
        try:
            if len(parts) < 2:
                raise ValueError
            int(parts[0])
            fr = float(parts[1])
        except ValueError:
            raise DeckError(f"expected 'mode frequency_Hz [name]', got {line!r}", file=path, line=i) from None
        if not math.isfinite(fr):
            raise DeckError(f"frequency must be finite, got {parts[1]!r}", file=path, line=i)
        freq.append(fr)
        names.append(parts[2].strip() if len(parts) > 2 else "")
    if not freq:
        raise DeckError("the baseline file lists no modes", file=path)
    order = np.argsort(freq, kind="stable")
    return Baseline(np.asarray(freq)[order], [names[k] for k in order], fref, path)


def modes_table(deck: Any, baseline: str | os.PathLike[str] | Baseline | None = None, normalize: bool = False,
                fref: float | None = None, overrides: dict[str, Any] | None = None) -> ModesTable:
    """The Table-1 comparison for a deck (a path or a loaded Deck, with ``overrides`` applied).

    Only the modal structure is built (MODE, GMASS/GSTIF/GDAMP, PHI, CMASS2/CONM2/CELAS2), so a
    deck without aerodynamics or time window works. ``normalize`` divides every frequency by
    ``fref`` (Hz), else by the baseline file's ``fref_hz``, else by the lowest baseline (or
    modified-and-fixed) frequency.
    """
    from ..deck.deck import load_deck
    from .structure import build_structure

    st = build_structure(load_deck(deck, overrides))
    given, vg, n1 = eigenmodes(st.GM0, st.GK0, "as given")
    fixed, vf, n2 = eigenmodes(st.GM, st.GK, "modified and fixed")
    matched = given[pair_modes(st.GM0, vg, vf)]
    base = read_baseline(baseline) if baseline is not None and not isinstance(baseline, Baseline) else baseline
    notes = n1 + n2
    if base is not None and len(base.freq) != len(fixed):
        notes.append(f"the baseline lists {len(base.freq)} modes, the deck has {len(fixed)}: "
                     f"compared over the first {min(len(base.freq), len(fixed))}")
    ref = None
    if normalize:
        if fref is not None:
            ref = float(fref)
        elif base is not None and base.fref:
            ref = base.fref
        else:
            pos = (base.freq if base is not None else fixed)
            pos = pos[pos > 0]
            ref = float(pos[0]) if len(pos) else None
        if ref is None or not ref > 0:
            raise DeckError("--normalize needs a positive reference frequency (give --fref)")
    return ModesTable(given, fixed, matched, base, ref, notes)
