"""A Nastran job (executive and case control skipped, bulk data read) -> :class:`ImportedModel`.

The job file is read by the project's own bulk-data parser (:func:`dynresp_py.deck.parser.parse_file`:
``BEGIN BULK``, ``INCLUDE`` in any case and quoting, free / small / large field, ``ENDDATA``).
Cards the tool has no use for (elements, properties, materials, solution control) are
skipped and counted by name. A malformed card the import needs is a DeckError at its file:line.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
from collections import Counter
from typing import Any

import numpy as np

from ..deck.cards_flutter import expand_flfact
from ..deck.parser import RawCard, parse_file
from ..errors import DeckError
from .coords import CoordSys, resolve, system
from .fields import F
from .model import FlutterCase, Grid, ImportedModel, Modes, Panel, Spline

USED = {"GRID", "GRDSET", "CORD1R", "CORD1C", "CORD1S", "CORD2R", "CORD2C", "CORD2S", "SPC1", "AERO",
        "AEROS", "CAERO1", "PAERO1", "AEFACT", "SPLINE1", "SPLINE2", "SET1", "MKAERO1", "MKAERO2",
        "FLUTTER", "FLFACT", "TABDMP1", "DMIG", "PARAM"}
CORDS = ("CORD1R", "CORD1C", "CORD1S", "CORD2R", "CORD2C", "CORD2S")


def read_job(path: str | os.PathLike) -> ImportedModel:
    """Read a Nastran job (``.bdf``, ``.dat``, NASTRAN-95 ``.inp``) into an :class:`ImportedModel`."""
    cards = parse_file(path)
    return model_from_cards(cards, str(path))


def model_from_cards(cards: list[RawCard], source: str) -> ImportedModel:
    """The :class:`ImportedModel` of a job's bulk-data cards (see :func:`read_job`)."""
    m = ImportedModel(source=source)
    by: dict[str, list[RawCard]] = {}
    for c in cards:
        if c.name in USED:
            by.setdefault(c.name, []).append(c)
        else:
            m.skipped[c.name] += 1
    grid_cards: dict[int, RawCard] = {}
    for c in by.get("GRID", []):
        gid = F(c).int(2)
        if gid in grid_cards:
            o = grid_cards[gid]
            raise F(c).error(2, f"grid {gid} is defined twice (also at {o.file}:{o.line})")
        grid_cards[gid] = c
    gs = by.get("GRDSET", [])
    gsf = F(gs[0]) if gs else None
    cp0 = gsf.int(3, 0) if gsf else 0
    cd0 = gsf.int(7, 0) if gsf else 0
    ps0 = (gsf.text(8) or "") if gsf else ""
    systems = resolve([c for n in CORDS for c in by.get(n, [])], grid_cards, cp0)
    m.converted.update({n: len(by[n]) for n in CORDS if n in by})
    _grids(m, grid_cards, systems, cp0, cd0, ps0)
    m.systems = systems
    for c in by.get("SPC1", []):
        f = F(c)
        comps = _components(f, 3)
        for g in f.ints_thru(4):
            m.zero_dofs.setdefault(g, set()).update(comps)
    m.converted["SPC1"] = len(by.get("SPC1", []))
    _params(m, by.get("PARAM", []))
    _aero(m, by, systems)
    _flutter(m, by)
    m.dmig = by.get("DMIG", [])
    for name in ("GRID", "GRDSET", "PAERO1"):
        if name in by:
            m.converted[name] = len(by[name])
    return m


def _components(f: F, pos: int) -> set[int]:
    t = f.text(pos) or ""
    if not t.isdigit() or any(ch not in "0123456" for ch in t):
        raise f.error(pos, f"expected components (digits 1-6), got {t!r}")
    return {int(ch) for ch in t if ch != "0"}


def _grids(m: ImportedModel, grid_cards: dict[int, RawCard], systems: dict[int, CoordSys], cp0: int,
           cd0: int, ps0: str) -> None:
    for gid, c in grid_cards.items():
        f = F(c)
        cp = f.int(3, None)
        cp = cp0 if cp is None else cp
        cd = f.int(7, None)
        cd = cd0 if cd is None else cd
        ps = f.text(8) or ps0
        s = system(systems, cp, f, 3)
        system(systems, cd, f, 7)
        xyz = s.to_basic(np.array([f.real(4, 0.0), f.real(5, 0.0), f.real(6, 0.0)]))
        m.grids[gid] = Grid(gid, xyz, cd, ps, c.file, c.line)
        if ps:
            m.zero_dofs.setdefault(gid, set()).update(int(ch) for ch in ps if ch in "123456")


def _params(m: ImportedModel, cards: list[RawCard]) -> None:
    for c in cards:
        f = F(c)
        name = f.word(2) or ""
        if name == "LMODES":
            m.lmodes = f.int(3)
            m.notes.append(f"PARAM LMODES {m.lmodes}: the first {m.lmodes} modes are used")
        elif name in ("KDAMP", "GUST", "POST", "COUPMASS", "PRTMAXIM", "POSTEXT", "WTMASS"):
            if name == "WTMASS":
                m.notes.append(f"PARAM WTMASS {f.text(3)}: the generalized masses are taken as Nastran "
                               "printed them (already scaled)")
        m.converted["PARAM"] += 1


def _aero(m: ImportedModel, by: dict[str, list[RawCard]], systems: dict[int, CoordSys]) -> None:
    for c in by.get("AERO", []):
        f = F(c)
        if f.int(2, 0) != 0:
            m.notes.append("AERO ACSID is not 0: the aerodynamic system is taken as basic")
        m.velocity = f.real(3, None)
        m.refc = f.real(4, None)
        m.rhoref = f.real(5, 1.0)
        m.symxz = f.int(6, 0)
        m.converted["AERO"] += 1
    for c in by.get("AEROS", []):
        f = F(c)
        refc = f.real(4, None)
        if m.refc is None:
            m.refc = refc
        m.refb = f.real(5, None)
        m.refs = f.real(6, None)
        m.symxz = f.int(7, 0)
        m.converted["AEROS"] += 1
    for c in by.get("CAERO1", []):
        f = F(c)
        cp = f.int(4, 0)
        s = system(systems, cp, f, 4)
        p1 = s.to_basic(np.array([f.real(10, 0.0), f.real(11, 0.0), f.real(12, 0.0)]))
        p4 = s.to_basic(np.array([f.real(14, 0.0), f.real(15, 0.0), f.real(16, 0.0)]))
        x12, x43 = f.real(13), f.real(17)
        nspan, nchord = f.int(5, 0), f.int(6, 0)
        lspan, lchord = f.int(7, 0), f.int(8, 0)
        if nspan == 0 and lspan == 0:
            raise f.error(5, "NSPAN and LSPAN are both blank: the spanwise division is undefined")
        if nchord == 0 and lchord == 0:
            raise f.error(6, "NCHORD and LCHORD are both blank: the chordwise division is undefined")
        m.panels.append(Panel(f.int(2), p1, x12, p4, x43, nspan, nchord, lspan, lchord))
        m.converted["CAERO1"] += 1
    read_lists(m, by)
    for c in by.get("SPLINE1", []):
        f = F(c)
        meth = f.word(8, "IPS")
        if meth not in ("IPS", "TPS"):
            m.notes.append(f"SPLINE1 {f.int(2)} METH {meth}: taken as the thin-plate spline (IPS)")
        m.splines.append(Spline(f.int(2), "SURFACE", f.int(3), f.int(4), f.int(5), f.int(6), f.real(7, 0.0),
                                file=c.file, line=c.line))
        m.converted["SPLINE1"] += 1
    for c in by.get("SPLINE2", []):
        f = F(c)
        m.splines.append(Spline(f.int(2), "BEAM", f.int(3), f.int(4), f.int(5), f.int(6), f.real(7, 0.0),
                                cid=f.int(9, 0),
                                extra={"DTOR": f.real(8, 1.0), "DTHX": f.real(10, None),
                                       "DTHY": f.real(11, None), "USAGE": _usage(f, 13)},
                                file=c.file, line=c.line))
        m.converted["SPLINE2"] += 1
    for c in by.get("MKAERO1", []):
        f = F(c)
        machs = [f.real(p) for p in range(2, 10) if f.text(p) is not None]
        ks = [f.real(p) for p in range(10, 18) if f.text(p) is not None]
        if not machs or not ks:
            raise f.error(2 if not machs else 10, "MKAERO1 needs at least one Mach number and one k")
        m.mkaero.append((machs, ks))
        m.converted["MKAERO1"] += 1
    for c in by.get("MKAERO2", []):
        f = F(c)
        vals = f.reals_from(2)
        if len(vals) % 2:
            raise f.error(f.n(), "MKAERO2 lists pairs (Mach, k); the last pair is incomplete")
        for i in range(0, len(vals), 2):
            m.mkaero.append(([vals[i]], [vals[i + 1]]))
        m.converted["MKAERO2"] += 1



def read_lists(m: ImportedModel, by: dict[str, list[RawCard]]) -> None:
    """AEFACT lists and SET1 grid sets (the same cards in Nastran and ZAERO bulk data)."""
    for c in by.get("AEFACT", []):
        f = F(c)
        m.aefact[f.int(2)] = f.reals_from(3)
        m.converted["AEFACT"] += 1
    for c in by.get("SET1", []):
        f = F(c)
        m.sets[f.int(2)] = f.ints_thru(3)
        m.where[f"SET1 {f.int(2)}"] = (c.file, c.line)
        m.converted["SET1"] += 1

def _usage(f: F, pos: int) -> str:
    """A spline's USAGE field (BOTH, FORCE or DISP; blank: BOTH)."""
    u = f.word(pos, "BOTH") or "BOTH"
    if u not in ("BOTH", "FORCE", "DISP"):
        raise f.error(pos, f"USAGE {u!r}: expected BOTH, FORCE or DISP")
    return u


def _flfact(c: RawCard) -> list[float]:
    f = F(c)
    vals: list[object] = []
    for p, t in f.filled(3):
        if t.strip().upper() == "THRU":
            vals.append("THRU")
        elif p == 6 and len(vals) == 3 and vals[1] == "THRU":
            vals.append(f.int(p))
        else:
            vals.append(f.real(p))
    if len(vals) > 4 and vals[1] == "THRU":  # F1 THRU FNF NF FMID: the FMID spacing is not supported
        raise f.error(7, "FLFACT F1 THRU FNF NF FMID (uneven spacing) is not supported; list the values")
    try:
        return expand_flfact(vals)
    except ValueError as e:
        raise f.error(3, str(e)) from None


def _flutter(m: ImportedModel, by: dict[str, list[RawCard]]) -> None:
    fl = {}
    for c in by.get("FLFACT", []):
        fl[F(c).int(2)] = (c, _flfact(c))
        m.converted["FLFACT"] += 1
    m.flfact = {k: v for k, (_, v) in fl.items()}

    def lst(f: F, pos: int) -> list[float]:
        sid = f.int(pos)
        if sid not in fl:
            raise f.error(pos, f"FLFACT {sid} is not defined")
        return fl[sid][1]

    for c in by.get("FLUTTER", []):
        f = F(c)
        method = f.word(3) or "PK"
        if method not in ("PK", "PKNL", "K", "KE", "PKS", "PKNLS"):
            raise f.error(3, f"METHOD {method!r}: expected PK, PKNL, K or KE")
        dens = [d * m.rhoref for d in lst(f, 4)]
        mach = lst(f, 5)
        third = lst(f, 6)
        case = FlutterCase(f.int(2), method, dens, mach, [], nvalue=f.int(8, None), file=c.file, line=c.line)
        if method in ("K", "KE"):
            case.rfreq = third
        else:
            case.velocity = third
        if method.startswith("PKNL") and not (len(dens) == len(mach) == len(third)):
            raise f.error(4, f"PKNL needs matched lists: {len(dens)} densities, {len(mach)} Mach numbers, "
                             f"{len(third)} velocities")
        m.flutter.append(case)
        m.converted["FLUTTER"] += 1
    for c in by.get("TABDMP1", []):
        m.damping = tabdmp1(c)
        m.converted["TABDMP1"] += 1


def tabdmp1(c: RawCard) -> dict[str, Any]:
    """A TABDMP1 card (Nastran's and ZAERO's): ``{"sid", "type" (G, CRIT or Q), "f" (Hz), "g"}``, the
    (frequency, damping) pairs from field 10 up to ENDT; an odd or empty list is an error."""
    f = F(c)
    xy: list[float] = []
    for p, t in f.filled(10):
        if t.strip().upper() == "ENDT":
            break
        xy.append(f.real(p))
    if len(xy) < 2 or len(xy) % 2:
        raise f.error(10, "TABDMP1 needs pairs (frequency, damping)")
    return {"sid": f.int(2), "type": f.word(3, "G"), "f": xy[0::2], "g": xy[1::2]}


def modes_to_basic(m: ImportedModel, modes: Modes) -> Modes:
    """The same modes with every grid's components rotated from its CD system to basic.

    Rows that the modes give for a grid without a GRID card are an error (the spline could not
    place them). Components missing from a grid's printed rows are taken as 0 in the rotation.
    """
    if modes.basis == "basic":
        return modes
    systems: dict[int, CoordSys] = m.systems
    by_grid: dict[int, dict[int, np.ndarray]] = {}
    for (g, c), v in modes.phi.items():
        by_grid.setdefault(g, {})[c] = v
    out: dict[tuple[int, int], np.ndarray] = {}
    n = modes.n
    for g, rows in by_grid.items():
        grid = m.grids.get(g)
        if grid is None or grid.cd == 0:
            out.update({(g, c): v for c, v in rows.items()})
            continue
        A = systems[grid.cd].axes_at(grid.xyz)
        for base in (1, 4):
            comp = [rows.get(base + i) for i in range(3)]
            if all(v is None for v in comp):
                continue
            u = np.array([v if v is not None else np.zeros(n) for v in comp])  # (3, n)
            ub = A @ u
            for i in range(3):
                out[(g, base + i)] = ub[i]
    return Modes(modes.freq, modes.genm, modes.genk, out, modes.source, "basic")


def skipped_text(skipped: Counter) -> str:
    """``CQUAD4 x84, PSHELL x1, ...`` (most frequent first)."""
    return ", ".join(f"{k} x{v}" for k, v in skipped.most_common()) or "(none)"


def check_lmodes(m: ImportedModel, modes: Modes) -> Modes:
    """Apply PARAM LMODES (the number of modes the aeroelastic analysis uses)."""
    if m.lmodes and m.lmodes < modes.n:
        return modes.truncate(m.lmodes)
    if m.lmodes and m.lmodes > modes.n:
        raise DeckError(f"PARAM LMODES {m.lmodes} asks for more modes than the mode file holds ({modes.n})",
                        file=m.source)
    return modes
