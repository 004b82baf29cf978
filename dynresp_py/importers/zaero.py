"""A ZAERO job -> :class:`ImportedModel`, where this tool has the equivalent.

Translated: AEROZ (reference chord, span, area, XZ symmetry, units), CAERO7 wing macro panels
(-> CAERO1 boxes: ZAERO's NSPAN / NCHORD count division *points*, its AEFACT divisions are in
percent), PANLST1/2/3 + SPLINE1 (surface) / SPLINE2 (beam) -> splines on those boxes, MKAEROZ
(Mach, reduced frequencies k = omega (REFC/2) / V, as Nastran's), FLUTTER + FIXMDEN (density,
airspeeds at one Mach: p-k) and TABDMP1. The modes come from Nastran's printed output named by
the executive control's ``ASSIGN FEM=job.f06`` (grids from its sorted bulk-data echo) unless
``modes`` is given.

Supersonic subcases (Mach >= 1) go onto piston theory (docs/piston.md), as the import report
says: ZONA7 (MKAEROZ METHOD 0) -> first order (``PISTON,1``), ZONA7U (METHOD 2) -> third order
with each CAERO7's PAFOIL7 half-thickness (ITAX / ITHR / ITHT lists kept in
``ImportedModel.thickness``, written as PTHICK + AEFACT; camber and nose radii unused).

Without an equivalent here, listed in the report: BODY7 bodies, other MKAEROZ methods, FIXMACH /
FIXMATM.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..deck.parser import RawCard, parse_file, parse_text
from ..errors import DeckError
from .api import ImportResult, finish_modes, read_modes
from .fields import F
from .model import FlutterCase, ImportedModel, Panel, Spline
from .nastran import model_from_cards, read_lists, tabdmp1
from .writer import write_deck

ZAERO_USED = {"AEROZ", "CAERO7", "PANLST1", "PANLST2", "PANLST3", "SPLINE1", "SPLINE2", "SET1", "MKAEROZ",
              "FLUTTER", "FIXMDEN", "FIXMACH", "FIXMATM", "TABDMP1", "PAFOIL7", "AEFACT", "BODY7"}
_ECHO = re.compile(r"^\s+\d+-\s{8}(.*)$")


def _exec_text(path: str) -> str:
    try:
        with open(path, encoding="latin-1") as fh:
            text = fh.read()
    except OSError as e:
        raise DeckError(f"cannot read: {e.strerror}", file=path) from None
    mt = re.search(r"^[ \t]*begin[ \t]+bulk", text, re.IGNORECASE | re.MULTILINE)
    return text[:mt.start()] if mt else ""


def assign_fem(path: str) -> tuple[str | None, str | None, int]:
    """``(file, FORM, line)`` of the executive control's ``ASSIGN FEM=...`` (None when absent)."""
    for i, ln in enumerate(_exec_text(path).splitlines(), start=1):
        mt = re.match(r"\s*ASSIGN\s+FEM\s*=\s*([^,\s]+)(.*)$", ln, re.IGNORECASE)
        if mt:
            form = re.search(r"FORM\s*=\s*(\w+)", mt.group(2), re.IGNORECASE)
            return mt.group(1), form.group(1).upper() if form else None, i
    return None, None, 0


def assign_matrices(path: str) -> list[tuple[str, int]]:
    """``(statement, line)`` of every ``ASSIGN MATRIX=...`` of the executive control (not read: the
    layout of ZAERO's matrix files is not documented in any source available here)."""
    out = []
    for i, ln in enumerate(_exec_text(path).splitlines(), start=1):
        if re.match(r"\s*ASSIGN\s+MATRIX\s*=", ln, re.IGNORECASE):
            out.append((" ".join(ln.split()), i))
    return out


def subcase_flutter(path: str) -> dict[int, int]:
    """Case control: subcase number -> FLUTTER set id."""
    out: dict[int, int] = {}
    cur = None
    for ln in _exec_text(path).splitlines():
        s = re.match(r"\s*SUBCASE\s*=?\s*(\d+)", ln, re.IGNORECASE)
        if s:
            cur = int(s.group(1))
        f = re.match(r"\s*FLUTTER\s*=\s*(\d+)", ln, re.IGNORECASE)
        if f and cur is not None:
            out[cur] = int(f.group(1))
    return out


def f06_bulk_echo(path: str) -> list[RawCard]:
    """The cards of an f06's sorted bulk-data echo (GRID, CORD*, GRDSET ... as Nastran read them)."""
    try:
        with open(path, encoding="latin-1") as fh:
            lines = fh.read().splitlines()
    except OSError as e:
        raise DeckError(f"cannot read: {e.strerror}", file=path) from None
    body = []
    for ln in lines:
        mt = _ECHO.match(ln)
        if mt:
            body.append(mt.group(1).rstrip()[:80])
    if not body:
        raise DeckError("no sorted bulk-data echo (ECHO = SORT) in the printed output: the grids are unknown",
                        file=path)
    return parse_text("\n".join(body), filename=path, directory=os.path.dirname(path) or ".")


def _boxes(f: F, kind: str, panels: dict[str, tuple[int, int]]) -> tuple[list[int], list[int]]:
    """(macro ids, box ids) of a PANLST card."""
    if kind == "PANLST1":
        return [f.int(3)], list(range(f.int(4), f.int(5) + 1))
    if kind == "PANLST2":
        return [f.int(3)], f.ints_thru(4)
    macros, boxes = [], []
    for p, t in f.filled(3):
        lab = t.strip().upper()
        if lab not in panels:
            raise f.error(p, f"no CAERO7 with LABEL {lab}")
        wid, nb = panels[lab]
        macros.append(wid)
        boxes.extend(range(wid, wid + nb))
    return macros, boxes


def read_zaero(path: str) -> ImportedModel:
    """Read a ZAERO job's bulk data into an :class:`ImportedModel` (no modes yet)."""
    cards = parse_file(path)
    zc = [c for c in cards if c.name in ZAERO_USED]
    m = model_from_cards([c for c in cards if c.name not in ZAERO_USED], path)
    by: dict[str, list[RawCard]] = {}
    for c in zc:
        by.setdefault(c.name, []).append(c)
    _read_reference(m, by)
    labels = _read_caero7(m, by)
    _read_pafoil7(m, by)
    for c in by.get("BODY7", []):
        m.unsupported.append(f"BODY7 {F(c).int(2)} (body: no equivalent)")
    _read_splines(m, by, labels)
    _read_flutter(m, by)
    return m


def _read_reference(m: ImportedModel, by: dict[str, list[RawCard]]) -> None:
    """AEFACT lists, SET1 grid sets and AEROZ (reference lengths, symmetry, units)."""
    read_lists(m, by)
    for c in by.get("AEROZ", []):
        f = F(c)
        m.symxz = 1 if (f.word(3) or "NO") == "YES" else 0
        mu, lu = f.word(5, "NONE"), f.word(6, "NONE")
        m.units = f"mass {mu}, length {lu} (AEROZ FMMUNIT/FMLUNIT), seconds; nothing converted"
        m.extra["units"] = (mu, lu)
        m.refc, m.refb, m.refs = f.real(7, None), f.real(8, None), f.real(9, None)
        m.converted["AEROZ"] += 1


def _read_caero7(m: ImportedModel, by: dict[str, list[RawCard]]) -> dict[str, tuple[int, int]]:
    """CAERO7 macro panels -> :class:`Panel`; returns LABEL -> (first box id, number of boxes)."""
    labels: dict[str, tuple[int, int]] = {}
    for c in by.get("CAERO7", []):
        f = F(c)
        wid = f.int(2)
        if f.int(4, 0) != 0:
            raise f.error(4, "ACOORD other than 0 is not supported")
        nspan, nchord = f.int(5, 0), f.int(6, 0)
        lspan, lchord = f.int(7, 0), f.int(14, 0)
        if f.int(22, 0):
            m.notes.append(f"CAERO7 {wid}: LTCHD (tip chord divisions) ignored; the root's are used")
        p1 = np.array([f.real(10, 0.0), f.real(11, 0.0), f.real(12, 0.0)])
        p4 = np.array([f.real(18, 0.0), f.real(19, 0.0), f.real(20, 0.0)])
        rch, tch = f.real(13), f.real(21)
        spans = _divisions(m, f, lspan, nspan, 7)
        chords = _divisions(m, f, lchord, nchord, 14)
        ls = lc = 0
        if spans is not None:
            ls = 90000 + wid
            m.aefact[ls] = spans
        if chords is not None:
            lc = 91000 + wid
            m.aefact[lc] = chords
        ns = 0 if spans is not None else nspan - 1
        nc = 0 if chords is not None else nchord - 1
        if (spans is None and ns < 1) or (chords is None and nc < 1):
            raise f.error(5, "NSPAN and NCHORD count division points (>= 2 each, or LSPAN / LRCHD)")
        m.panels.append(Panel(wid, p1, rch, p4, tch, ns, nc, ls, lc, source="CAERO7"))
        nbox = (len(spans) - 1 if spans else ns) * (len(chords) - 1 if chords else nc)
        labels[f.word(3) or str(wid)] = (wid, nbox)
        if f.int(9, 0):
            m.thickness[f"CAERO7 {wid}"] = {"PAFOIL7": f.int(9)}
        m.converted["CAERO7"] += 1
    return labels


def _read_pafoil7(m: ImportedModel, by: dict[str, list[RawCard]]) -> None:
    """PAFOIL7 airfoils: AEFACT ids (sign kept) and their lists, kept in ``m.thickness``."""
    for c in by.get("PAFOIL7", []):
        f = F(c)
        ids = {k: f.int(p, 0) for k, p in (("ITAX", 3), ("ITHR", 4), ("ICAMR", 5), ("ITHT", 7), ("ICAMT", 8))}
        m.thickness[f"PAFOIL7 {f.int(2)}"] = {k: (v, m.aefact.get(abs(v))) for k, v in ids.items()}
        m.thickness[f"PAFOIL7 {f.int(2)}"].update(RADR=f.real(6, 0.0), RADT=f.real(9, 0.0),
                                                   where=(c.file, c.line))
        m.converted["PAFOIL7"] += 1


def _read_splines(m: ImportedModel, by: dict[str, list[RawCard]], labels: dict[str, tuple[int, int]]) -> None:
    """PANLST1/2/3 box lists and SPLINE1 (surface) / SPLINE2 (beam) -> :class:`Spline`."""
    panl = {}
    for kind in ("PANLST1", "PANLST2", "PANLST3"):
        for c in by.get(kind, []):
            f = F(c)
            panl[f.int(2)] = _boxes(f, kind, labels)
            m.converted[kind] += 1
    for kind in ("SPLINE1", "SPLINE2"):
        for c in by.get(kind, []):
            f = F(c)
            setk = f.int(5 if kind == "SPLINE1" else 4)
            setg = f.int(6 if kind == "SPLINE1" else 5)
            if setk not in panl:
                raise f.error(5 if kind == "SPLINE1" else 4, f"SETK {setk}: no PANLST1/2/3 with that SETID")
            macros, boxes = panl[setk]
            if len(macros) != 1:
                raise f.error(5, "a spline over boxes of several macro panels is not supported: one PANLST "
                                 "per CAERO7")
            lo, hi = min(boxes), max(boxes)
            if sorted(boxes) != list(range(lo, hi + 1)):
                raise f.error(5, f"the PANLST boxes of SETK {setk} are not one contiguous range")
            sp = Spline(f.int(2), "SURFACE" if kind == "SPLINE1" else "BEAM", macros[0], lo, hi, setg,
                        f.real(7 if kind == "SPLINE1" else 6, 0.0), cid=f.int(8, 0) if kind == "SPLINE2" else 0,
                        boxes=boxes, file=c.file, line=c.line)
            m.splines.append(sp)
            m.converted[kind] += 1


def _read_tables(m: ImportedModel, by: dict[str, list[RawCard]]) -> dict[int, tuple[float, list[float], int]]:
    """MKAEROZ (id -> (Mach, k list, METHOD)) and TABDMP1 (kept in ``m.extra``)."""
    mk: dict[int, tuple[float, list[float], int]] = {}
    for c in by.get("MKAEROZ", []):
        f = F(c)
        mk[f.int(2)] = (f.real(3), f.reals_from(10), f.int(4, 0))
        m.converted["MKAEROZ"] += 1
    tab = {}
    for c in by.get("TABDMP1", []):
        d = tabdmp1(c)
        tab[d["sid"]] = d
        m.converted["TABDMP1"] += 1
    m.extra["mkaeroz"] = mk
    m.extra["tabdmp1"] = tab
    return mk


def _read_flutter(m: ImportedModel, by: dict[str, list[RawCard]]) -> None:
    """FLUTTER + FIXMDEN (+ MKAEROZ, TABDMP1) -> :class:`FlutterCase` (p-k at one Mach)."""
    mk = _read_tables(m, by)
    fix = {F(c).int(2): c for c in by.get("FIXMDEN", [])}
    for name in ("FIXMACH", "FIXMATM"):
        for c in by.get(name, []):
            m.unsupported.append(f"{name} {F(c).int(2)} (matched-point flutter: not translated in this version)")
    for c in by.get("FLUTTER", []):
        f = F(c)
        setid, fx = f.int(2), f.int(4)
        sym = f.word(3, "SYM")
        if fx not in fix:
            if not any(n in by for n in ("FIXMACH", "FIXMATM")):
                raise f.error(4, f"FIX {fx}: no FIXMDEN with that SETID")
            continue
        fc = F(fix[fx])
        idmk = fc.int(3)
        if idmk not in mk:
            raise fc.error(3, f"IDMK {idmk}: no MKAEROZ with that id")
        mach, ks, meth = mk[idmk]
        vel = fc.reals_from(10)
        case = FlutterCase(setid, "PK", [fc.real(4)], [mach], vel, file=c.file, line=c.line)
        case.extra.update(sym=sym, ks=ks, method=meth, tabdamp=f.int(6, 0), idmk=idmk)
        m.flutter.append(case)
        fu = (fc.word(5, "NONE"), fc.word(6, "NONE"))
        if fu != m.extra.get("units", fu):
            m.notes.append(f"FIXMDEN {fx}: density in {fc.word(5)}/{fc.word(6)}; the modes' units are "
                           f"{m.units}")
        m.converted["FLUTTER"] += 1
        m.converted["FIXMDEN"] += 1


def _airfoil_of(m: ImportedModel, wid: int) -> dict | None:
    """The PAFOIL7 entry of CAERO7 ``wid`` (None when it has none)."""
    ref = m.thickness.get(f"CAERO7 {wid}")
    return None if ref is None else m.thickness.get(f"PAFOIL7 {ref['PAFOIL7']}")


def _map_piston(m: ImportedModel, case: FlutterCase) -> None:
    """A supersonic FLUTTER case onto piston theory: ZONA7 (MKAEROZ METHOD 0) -> first order,
    ZONA7U (METHOD 2) -> third order with each CAERO7's PAFOIL7 half-thickness (``m.extra["piston"]``:
    ``order`` and ``thickness``, CAERO1 id -> (stations, root, tip) in percent chord)."""
    mach, meth, idmk = case.mach[0], case.extra["method"], case.extra.get("idmk")
    order = 3 if meth == 2 else 1
    thick: dict[int, tuple[list[float], list[float], list[float]]] = {}
    if order == 3:
        for p in m.panels:
            af = _airfoil_of(m, p.eid)
            if af is None:
                m.notes.append(f"CAERO7 {p.eid} has no PAFOIL7: a flat plate for third-order piston theory")
                continue
            x, tr, tt = af["ITAX"][1], af["ITHR"][1], af["ITHT"][1] or af["ITHR"][1]
            for key, val in (("ITAX", x), ("ITHR", tr)):
                if val is None:
                    raise DeckError(f"AEFACT {abs(af[key][0])} is not defined (the airfoil of CAERO7 {p.eid}, "
                                    "needed for ZONA7U -> third-order piston theory)", file=af["where"][0],
                                    line=af["where"][1], card="PAFOIL7", field=key)
            thick[p.eid] = (list(x), list(tr), list(tt))
            cam = [v for k in ("ICAMR", "ICAMT") for v in (af[k][1] or [])]
            if any(abs(v) > 0 for v in cam) or af["RADR"] or af["RADT"]:
                m.notes.append(f"CAERO7 {p.eid}: PAFOIL7 camber / nose radii not used by piston theory")
    m.extra["piston"] = {"order": order, "thickness": thick}
    if order == 3:
        used = ", ".join(f"PAFOIL7 {m.thickness[f'CAERO7 {w}']['PAFOIL7']} -> PTHICK {w}" for w in thick)
        m.notes.append(f"MKAEROZ {idmk} Mach {mach:g} METHOD 2 (supersonic ZONA7U thickness effects) mapped onto "
                       f"third-order piston theory (PISTON ORDER 3) with the airfoil half-thickness "
                       f"({used or 'no PAFOIL7'})")
    else:
        if meth:
            m.unsupported.append(f"MKAEROZ {idmk} METHOD {meth}: no equivalent; first-order piston theory used")
        airf = sorted(k for k in m.thickness if k.startswith("PAFOIL7"))
        m.notes.append(f"MKAEROZ {idmk} Mach {mach:g} (supersonic ZONA7, no thickness) mapped onto first-order "
                       "piston theory (PISTON ORDER 1)" + (f"; {', '.join(airf)} not used" if airf else ""))
    if mach < 1.5:
        m.notes.append(f"Mach {mach:g}: piston theory is poor below about 1.5 (see docs/piston.md)")


def _divisions(m: ImportedModel, f: F, sid: int, n: int, pos: int) -> list[float] | None:
    if not sid:
        return None
    if sid not in m.aefact:
        raise f.error(pos, f"AEFACT {sid} is not defined")
    vals = m.aefact[sid]
    return [v / 100.0 for v in vals]


def import_zaero(job: str, out: str, modes: str | None = None, subcase: int | None = None) -> ImportResult:
    """``dynresp import zaero``: translate ``job`` and write the deck ``out`` (see the module docstring)."""
    m = read_zaero(job)
    fem, form, line = assign_fem(job)
    for stmt, ln in assign_matrices(job):
        m.unsupported.append(f"{stmt} (line {ln}): ZAERO matrix files are not read; add the matrices "
                             "to the deck as GMASS / GSTIF / GDAMP cards (docs/from-nastran.md)")
    mpath = modes
    if mpath is None:
        if fem is None:
            raise DeckError("no --modes and no ASSIGN FEM=... in the executive control", file=job)
        mpath = os.path.join(os.path.dirname(job), fem)
        if not os.path.isfile(mpath):
            raise DeckError(f"ASSIGN FEM={fem}: no such file beside the job", file=job, line=line)
        m.notes.append(f"modes from ASSIGN FEM={fem} (FORM={form or '?'})")
    if not m.grids and not mpath.lower().endswith(".op2"):
        echo = model_from_cards(f06_bulk_echo(mpath), mpath)
        m.grids, m.systems = echo.grids, echo.systems
        for g, z in echo.zero_dofs.items():
            m.zero_dofs.setdefault(g, set()).update(z)
        m.converted["GRID (f06 echo)"] = len(echo.grids)
    md = finish_modes(m, read_modes(mpath))
    sid = None
    if subcase is not None:
        sc = subcase_flutter(job)
        if subcase not in sc:
            raise DeckError(f"--subcase {subcase}: the case control has subcases {sorted(sc) or 'none'} with "
                            "FLUTTER=", file=job)
        sid = sc[subcase]
    case = next((c for c in m.flutter if sid is None or c.sid == sid), None)
    if case is not None:
        mach = case.mach[0]
        m.mkaero = [([mach], list(case.extra["ks"]))]
        tabs = m.extra["tabdmp1"]
        tabdamp = case.extra["tabdamp"]
        if tabdamp:
            if tabdamp not in tabs:
                raise DeckError(f"FLUTTER {case.sid} TABDAMP {tabdamp}: no TABDMP1 with that id",
                                file=case.file, line=case.line, card="FLUTTER", field="TABDAMP")
            m.damping = tabs[tabdamp]
        symm = {"SYM": 1, "ANTI": -1, "ASYM": 0}.get(case.extra["sym"], m.symxz)
        if m.symxz or symm != 1:
            m.symxz = symm
        if mach >= 1.0:
            _map_piston(m, case)
        elif case.extra["method"]:
            m.unsupported.append(f"MKAEROZ METHOD {case.extra['method']} (ZAERO's thickness methods)")
    w = write_deck(m, md, out, sid=case.sid if case else None)
    return ImportResult(m, md, w)
