"""Real normal modes from printed Nastran output: MSC / Simcenter ``.f06`` and NASTRAN-95 ``.out``.

No library reads these, so this is a parser of its own. It reads

* the ``R E A L   E I G E N V A L U E S`` table: mode number, extraction order, eigenvalue,
  radians, cycles (Hz), generalized mass, generalized stiffness;
* the ``R E A L   E I G E N V E C T O R   N O .  k`` tables (rows ``POINT TYPE T1 T2 T3 R1 R2 R3``,
  continued over pages), or NASTRAN-95's matrix print of PHIA (``COLUMN k``, then
  ``POINT COMPONENT VALUE`` triplets, ``T1..T3``, ``R1..R3``; the DOFs not printed are
  constrained, so zero).

Eigenvector components are in each grid's displacement system (CD), as printed.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import DeckError
from .model import Modes

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?"
_EIG_ROW = re.compile(rf"^\s*(\d+)\s+(\d+)\s+({_NUM})\s+({_NUM})\s+({_NUM})\s+({_NUM})\s+({_NUM})\s*$")
_VEC_HEAD = re.compile(r"R E A L\s+E I G E N V E C T O R\s+N O \.\s+(\d+)")
_VEC_ROW = re.compile(rf"^\s*(\d+)\s+G\s+((?:{_NUM}\s+){{5}}{_NUM})\s*$")
_COLUMN = re.compile(r"^0?COLUMN\s+(\d+)\s")
_TRIPLET = re.compile(rf"(\d+)\s+([TR][123])\s+({_NUM})")
_COMP = {"T1": 1, "T2": 2, "T3": 3, "R1": 4, "R2": 5, "R3": 6}


def _f(t: str) -> float:
    return float(t.replace("D", "E").replace("d", "e"))


def read_f06_eigenvalues(path: str, lines: list[str]) -> dict[int, tuple[float, float, float, int]]:
    """``mode -> (cycles Hz, generalized mass, generalized stiffness, line)`` of the first eigenvalue table."""
    out: dict[int, tuple[float, float, float, int]] = {}
    i = 0
    while i < len(lines):
        if "R E A L   E I G E N V A L U E S" in lines[i]:
            j = i + 1
            misses = 0
            while j < len(lines) and misses < 40:
                mt = _EIG_ROW.match(lines[j])
                if mt:
                    mode = int(mt.group(1))
                    if mode not in out:
                        out[mode] = (_f(mt.group(5)), _f(mt.group(6)), _f(mt.group(7)), j + 1)
                    misses = 0
                elif out and ("E I G E N V E C T O R" in lines[j] or "COLUMN" in lines[j]
                              or "S U M M A R Y" in lines[j]):
                    break
                elif out:
                    misses += 1
                j += 1
            if out:
                return out
            i = j
        i += 1
    return out


def printed_lines(path: str) -> list[str]:
    """The lines of a printed output file (f06, NASTRAN-95 .out; latin-1), a DeckError when unreadable."""
    try:
        with open(path, encoding="latin-1") as fh:
            return fh.read().splitlines()
    except OSError as e:
        raise DeckError(f"cannot read the printed output: {e.strerror}", file=path) from None


def read_f06_modes(path: str | os.PathLike) -> Modes:
    """The real modes printed in ``path`` (f06 or NASTRAN-95 ``.out``), components in CD.

    Only modes with a printed eigenvector are returned, in mode order. Raises DeckError when
    the file has no eigenvalue table or no eigenvectors (say ``VECTOR(PRINT)=ALL`` or, for
    NASTRAN-95, a ``MATPRN``/``MATGPR`` of PHIA in the job).
    """
    path = str(path)
    lines = printed_lines(path)
    eig = read_f06_eigenvalues(path, lines)
    if not eig:
        raise DeckError("no REAL EIGENVALUES table: not the printed output of a normal-modes run", file=path)
    vecs: dict[int, dict[tuple[int, int], float]] = {}
    cur: int | None = None
    mode95: int | None = None
    for ln in lines:
        h = _VEC_HEAD.search(ln)
        if h:
            cur = int(h.group(1))
            mode95 = None
            vecs.setdefault(cur, {})
            continue
        if cur is not None:
            r = _VEC_ROW.match(ln)
            if r:
                g = int(r.group(1))
                vals = [_f(t) for t in r.group(2).split()]
                for c, v in enumerate(vals, start=1):
                    vecs[cur].setdefault((g, c), v)
                continue
            if "E I G E N" in ln and "V E C T O R" not in ln:
                cur = None
        col = _COLUMN.match(ln.strip()) if "COLUMN" in ln else None
        if col:
            mode95 = int(col.group(1))
            cur = None
            vecs.setdefault(mode95, {})
            continue
        if mode95 is not None:
            trip = _TRIPLET.findall(ln)
            if trip and re.match(r"^\s+\d+\s+[TR][123]\s", ln):
                for g, c, v in trip:
                    vecs[mode95].setdefault((int(g), _COMP[c]), _f(v))
            elif not trip and ("FLUTTER  SUMMARY" in ln or "E I G E N" in ln or "MESSAGE" in ln):
                mode95 = None
    vecs = {k: v for k, v in vecs.items() if v}
    if not vecs:
        raise DeckError("the printed output has no eigenvectors (REAL EIGENVECTOR tables or a PHIA print); "
                        "rerun with VECTOR(PRINT)=ALL in the case control, or give the OP2", file=path)
    modes = sorted(vecs)
    missing = [k for k in modes if k not in eig]
    if missing:
        raise DeckError(f"eigenvectors of modes {missing} have no row in the REAL EIGENVALUES table", file=path)
    if modes != list(range(1, len(modes) + 1)):
        raise DeckError(f"printed eigenvectors are of modes {modes}; expected 1..{len(modes)} without gaps",
                        file=path)
    n = len(modes)
    keys = sorted({k for k in modes for k in vecs[k]})
    phi = {key: np.array([vecs[k].get(key, 0.0) for k in modes]) for key in keys}
    freq = np.array([eig[k][0] for k in modes])
    genm = np.array([eig[k][1] for k in modes])
    genk = np.array([eig[k][2] for k in modes])
    bad = [k for k in modes if eig[k][1] <= 0.0]
    if bad:
        raise DeckError(f"modes {bad} have a generalized mass of {eig[bad[0]][1]} in the eigenvalue table "
                        f"(line {eig[bad[0]][3]})", file=path, line=eig[bad[0]][3])
    return Modes(freq, genm, genk, phi, f"printed output {os.path.basename(path)} ({n} modes)")
