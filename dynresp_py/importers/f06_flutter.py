"""The FLUTTER SUMMARY tables of printed Nastran output (MSC / Simcenter f06, NASTRAN-95 .out).

Each table is one root ("POINT") over the flutter list. Columns, by the table's own header:
KFREQ, 1./KFREQ, [DENSITY, MACH NO. (PKNL)], VELOCITY, DAMPING, FREQUENCY (Hz), and the complex
eigenvalue (real, imaginary). Damping is Nastran's g = 2 Re(p) / Im(p) (for a zero-frequency
root Nastran prints its own convention; compared values should skip those rows).

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import DeckError
from .f06 import printed_lines

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?"
_ROW = re.compile(rf"^\s*((?:{_NUM}\s+){{6,8}}{_NUM})\s*$")


@dataclass
class FlutterTable:
    """One FLUTTER SUMMARY table: a root over the flutter list (arrays of equal length)."""

    point: int
    method: str
    mach: float | None
    density_ratio: float | None
    kfreq: np.ndarray
    density: np.ndarray | None
    velocity: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    eigenvalue: np.ndarray
    line: int = 0
    columns: list[str] = field(default_factory=list)

    def crossings(self) -> list[tuple[float, float, float | None]]:
        """Each g crossing from < 0 to >= 0 along the list, linearly interpolated:
        (velocity, frequency Hz, density or None)."""
        out = []
        g = self.damping
        for i in range(len(g) - 1):
            if g[i] < 0.0 <= g[i + 1]:
                t = -g[i] / (g[i + 1] - g[i])
                v = self.velocity[i] + t * (self.velocity[i + 1] - self.velocity[i])
                f = self.frequency[i] + t * (self.frequency[i + 1] - self.frequency[i])
                d = None if self.density is None else self.density[i] + t * (self.density[i + 1] - self.density[i])
                out.append((float(v), float(f), None if d is None else float(d)))
        return out


def read_flutter_summary(path: str | os.PathLike) -> list[FlutterTable]:
    """Every FLUTTER SUMMARY table in ``path``, in file order (DeckError when there is none)."""
    path = str(path)
    lines = printed_lines(path)
    tables: list[FlutterTable] = []
    i = 0
    while i < len(lines):
        if "FLUTTER  SUMMARY" not in lines[i]:
            i += 1
            continue
        start = i
        meta = " ".join(lines[i:i + 4])
        pt = re.search(r"POINT\s*=\s*(\d+)", meta)
        me = re.search(r"METHOD\s*=\s*(\w+)", meta)
        ma = re.search(rf"MACH NUMBER\s*=\s*({_NUM})", meta)
        dr = re.search(rf"DENSITY RATIO\s*=\s*({_NUM})", meta)
        j = i + 1
        while j < len(lines) and "KFREQ" not in lines[j]:
            j += 1
        if j >= len(lines):
            break
        header = lines[j]
        pknl = "DENSITY" in header
        rows = []
        j += 1
        while j < len(lines):
            mt = _ROW.match(lines[j])
            if not mt:
                if rows:
                    break
                j += 1
                continue
            rows.append([float(t.replace("D", "E")) for t in mt.group(1).split()])
            j += 1
        if rows:
            a = np.array(rows)
            if pknl:
                kf, _, den, _mach, v, g, f, re_, im = a.T[:9]
            else:
                kf, _, v, g, f, re_, im = a.T[:7]
                den = None
            tables.append(FlutterTable(int(pt.group(1)) if pt else len(tables) + 1, me.group(1) if me else "?",
                                       float(ma.group(1)) if ma else None, float(dr.group(1)) if dr else None,
                                       kf, den, v, g, f, re_ + 1j * im, line=start + 1,
                                       columns=header.split()))
        i = j
    if not tables:
        raise DeckError("no FLUTTER SUMMARY table in the file", file=path)
    return _merge(tables)


def _merge(tables: list[FlutterTable]) -> list[FlutterTable]:
    """Join the pages of one table (consecutive tables of the same POINT and METHOD)."""
    out: list[FlutterTable] = []
    for t in tables:
        p = out[-1] if out else None
        if p is not None and p.point == t.point and p.method == t.method:
            cat = np.concatenate
            p.kfreq, p.velocity, p.damping = cat([p.kfreq, t.kfreq]), cat([p.velocity, t.velocity]), cat(
                [p.damping, t.damping])
            p.frequency, p.eigenvalue = cat([p.frequency, t.frequency]), cat([p.eigenvalue, t.eigenvalue])
            if p.density is not None and t.density is not None:
                p.density = cat([p.density, t.density])
            continue
        out.append(t)
    return out
