"""The importers' data model: what a Nastran or ZAERO job says, in the basic system.

Everything the deck writer needs, and what later steps use (PKNL triplets, the K/KE
reduced-frequency lists, SPLINE2 beam splines, ZAERO thickness for piston theory), is
kept here as read, so those steps plug in without re-reading the job.

Conventions: lengths, masses and times in the job's own units (nothing is converted);
coordinates in the basic system (x aft, y right span, z up for the usual aero model);
mode shapes ``phi[(grid, component)] -> (n,)`` with components 1-3 translations and 4-6
rotations (radians) along the **basic** axes once :meth:`Modes.to_basic` has been applied.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Grid:
    """A structural grid: position in basic, displacement system CD, permanent constraints PS."""

    gid: int
    xyz: np.ndarray
    cd: int
    ps: str
    file: str
    line: int


@dataclass
class Modes:
    """Normal modes: frequencies (Hz), generalized masses and stiffnesses, shapes.

    ``basis`` says in which components ``phi`` is: ``"CD"`` (as Nastran prints and writes
    eigenvectors: in each grid's displacement system) or ``"basic"``.
    """

    freq: np.ndarray
    genm: np.ndarray
    genk: np.ndarray
    phi: dict[tuple[int, int], np.ndarray]
    source: str
    basis: str = "CD"

    @property
    def n(self) -> int:
        return int(self.freq.size)

    def truncate(self, n: int) -> Modes:
        """The first ``n`` modes."""
        return Modes(self.freq[:n], self.genm[:n], self.genk[:n], {k: v[:n] for k, v in self.phi.items()},
                     self.source, self.basis)

    def grids(self) -> set[int]:
        return {g for g, _ in self.phi}


@dataclass
class Spline:
    """A spline from structural grids (SET1 ``setg``) to boxes ``box1..box2`` of panel ``caero``.

    ``kind``: ``"SURFACE"`` (Nastran SPLINE1, ZAERO SPLINE1) or ``"BEAM"`` (Nastran SPLINE2: a beam
    along the y axis of system ``cid``, with DTOR, DTHX, DTHY kept in ``extra``).
    """

    eid: int
    kind: str
    caero: int
    box1: int
    box2: int
    setg: int
    dz: float = 0.0
    cid: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    boxes: list[int] | None = None  # ZAERO PANLST: explicit box list
    file: str = ""
    line: int = 0


@dataclass
class Panel:
    """A CAERO1-style flat panel in basic: points 1 and 4 (leading edge), streamwise chords."""

    eid: int
    p1: np.ndarray
    x12: float
    p4: np.ndarray
    x43: float
    nspan: int
    nchord: int
    lspan: int = 0
    lchord: int = 0
    source: str = "CAERO1"


@dataclass
class FlutterCase:
    """A flutter request as the job gives it (Nastran meaning).

    ``density`` is absolute (RHOREF x the FLFACT ratios), ``mach`` and ``velocity`` as listed;
    for K/KE ``rfreq`` holds Nastran's reduced frequencies k = omega (REFC/2) / V instead of
    velocities. For PKNL the three lists are matched triplets; for PK and K a cross product.
    Negative velocities (Nastran's request to print eigenvectors) are kept as given.
    """

    sid: int
    method: str
    density: list[float]
    mach: list[float]
    velocity: list[float]
    rfreq: list[float] = field(default_factory=list)
    nvalue: int | None = None
    file: str = ""
    line: int = 0
    extra: dict[str, Any] = field(default_factory=dict)  # format-specific (ZAERO: SYM, k list, TABDAMP)


@dataclass
class ImportedModel:
    """A job's model: grids, modes or matrices, aero panels and splines, flutter requests."""

    source: str
    grids: dict[int, Grid] = field(default_factory=dict)
    modes: Modes | None = None
    mhh: np.ndarray | None = None
    khh: np.ndarray | None = None
    bhh: np.ndarray | None = None
    qhh_k: np.ndarray | None = None
    qhh: np.ndarray | None = None          # (nk, n, n) complex
    refc: float | None = None
    rhoref: float = 1.0
    velocity: float | None = None
    symxz: int = 0
    refb: float | None = None
    refs: float | None = None
    panels: list[Panel] = field(default_factory=list)
    aefact: dict[int, list[float]] = field(default_factory=dict)
    splines: list[Spline] = field(default_factory=list)
    sets: dict[int, list[int]] = field(default_factory=dict)
    mkaero: list[tuple[list[float], list[float]]] = field(default_factory=list)
    flutter: list[FlutterCase] = field(default_factory=list)
    damping: dict[str, Any] | None = None   # {'type': 'G'|'CRIT'|'Q', 'f': [...], 'g': [...]}
    zero_dofs: dict[int, set[int]] = field(default_factory=dict)  # PS / SPC1 constrained components
    lmodes: int | None = None
    skipped: Counter = field(default_factory=Counter)
    converted: Counter = field(default_factory=Counter)
    notes: list[str] = field(default_factory=list)
    unsupported: list[str] = field(default_factory=list)
    thickness: dict[str, Any] = field(default_factory=dict)  # ZAERO PAFOIL7 + AEFACT lists
    units: str = "the job's own (nothing converted)"
    assign_fem: str | None = None
    where: dict[str, tuple[str, int]] = field(default_factory=dict)  # 'SET1 10' -> (file, line)
    systems: dict[int, Any] = field(default_factory=dict)
    flfact: dict[int, list[float]] = field(default_factory=dict)
    dmig: list[Any] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)  # format-specific (ZAERO: units, MKAEROZ, TABDMP1)
