"""An :class:`ImportedModel` -> this project's deck: OUT.dat with INCLUDE files beside it.

Files written (all or none: each goes to a temporary name first, then is renamed):

* ``OUT.dat``: header comment, AERO (this project's order ``ACSID V RHO REFC MACH``), FLUTTER,
  FLFACT, and INCLUDEs of the two files below;
* ``OUT_structure.inc``: MODE (and GMASS / GSTIF / GDAMP, upper triangle only: the deck adds
  (I,J) and (J,I)) and the PHI rows at the grids the splines need, basic components;
* ``OUT_aero.inc``: GRID (basic), CAERO1, AEFACT, SET1, SPLINE1 / SPLINE2, MKAERO1, AEROS;
* ``OUT_qhh.h5`` when the model carries a Q(ik) table (QHHFILE layout: datasets ``k``, ``qhh``).

A SPLINE2 (beam spline) is written as this project's SPLINE2 with Nastran's meaning (DZ, DTOR,
DTHX, DTHY as given; the y axis of its system CID written in basic as the card's axis point and
direction).

:func:`write_deck` is a sequence of named steps, one per part of the output: structure
(:func:`_modes_lines` or :func:`_matrix_lines`, then :func:`_phi_lines`), aero
(:func:`_aero_lines`: grids, panels, splines, MKAERO1, AEROS), main deck (:func:`_main_lines`
with :func:`_flutter_cards`), and :func:`_write_all`.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..errors import DeckError
from .model import FlutterCase, ImportedModel, Modes


def num(x: float) -> str:
    """A real as deck text, full precision (``repr`` of the float)."""
    return repr(float(x))


@dataclass
class Written:
    """What :func:`write_deck` did: paths, counts, notes for the report."""

    paths: list[str]
    n_modes: int
    cards: Counter = field(default_factory=Counter)
    notes: list[str] = field(default_factory=list)
    flutter: FlutterCase | None = None


def _damping(m: ImportedModel, freq: np.ndarray) -> np.ndarray:
    """Modal damping ratio from TABDMP1: Nastran's KDAMP=1 (viscous) meaning, zeta = g / 2."""
    if m.damping is None:
        return np.zeros_like(freq)
    f, g = np.asarray(m.damping["f"]), np.asarray(m.damping["g"])
    val = np.interp(freq, f, g)
    t = m.damping["type"]
    if t == "G":
        return val / 2.0
    if t == "CRIT":
        return val
    if t == "Q":
        return np.where(val > 0, 1.0 / (2.0 * np.where(val > 0, val, 1.0)), 0.0)
    raise DeckError(f"TABDMP1 TYPE {t!r}: expected G, CRIT or Q", file=m.source)


def _needed_rows(m: ImportedModel, modes: Modes | None) -> tuple[list[int], dict[int, np.ndarray]]:
    """The spline grids, and their six basic rows (n,) each (zero rows for constrained grids)."""
    grids: list[int] = []
    rows: dict[int, np.ndarray] = {}
    if modes is None:
        return grids, rows
    have = modes.grids()
    for sp in m.splines:
        if sp.setg not in m.sets:
            raise DeckError(f"SET1 {sp.setg} is not defined", file=sp.file or m.source, line=sp.line or None,
                            card="SPLINE1" if sp.kind == "SURFACE" else "SPLINE2", field="SETG")
        file, line = m.where.get(f"SET1 {sp.setg}", (sp.file, sp.line))
        for g in m.sets[sp.setg]:
            if g in rows:
                continue
            if g not in m.grids:
                raise DeckError(f"grid {g} has no GRID card (used by spline {sp.eid})", file=file, line=line,
                                card="SET1", field=str(sp.setg))
            if g not in have:
                zero = m.zero_dofs.get(g, set())
                if not {1, 2, 3} <= zero:
                    raise DeckError(f"grid {g} (spline {sp.eid}) has no row in the modes ({modes.source}) and "
                                    "is not constrained (PS/SPC1): the modes lack it", file=file, line=line,
                                    card="SET1", field=str(sp.setg))
            rows[g] = np.array([modes.phi.get((g, c), np.zeros(modes.n)) for c in range(1, 7)])
            grids.append(g)
    return grids, rows


def write_deck(m: ImportedModel, modes: Modes | None, out: str, sid: int | None = None,
               shapes: Modes | None = None) -> Written:
    """Write the deck of ``m`` (modes in basic components, or ``m.mhh``/``m.khh``) to ``out``.

    ``shapes``: the mode shapes (basic) for the PHI rows when the structure comes from matrices.
    """
    base = os.path.splitext(out)[0]
    res = Written([], 0)
    if modes is not None:
        S = _modes_lines(m, modes, res)
    elif m.mhh is not None and m.khh is not None:
        S = _matrix_lines(m, res)
    else:
        raise DeckError("no modes: give --modes (OP2, f06, printed .out) or --op4 with MHH and KHH", file=m.source)
    grids, rows = _needed_rows(m, modes if modes is not None else shapes)
    S += _phi_lines(grids, rows, res)
    case = _choose_case(m, sid, res)
    mach = case.mach[0] if case else (m.mkaero[0][0][0] if m.mkaero else 0.0)
    A = _aero_lines(m, grids, mach, res) if m.panels else []
    D, qpath = _main_lines(m, base, case, mach, res)
    files = {out: D, base + "_structure.inc": S}
    if m.panels:
        files[base + "_aero.inc"] = A
    res.paths = _write_all(files, m if qpath else None, qpath, out)
    res.flutter = case
    return res


def _modes_lines(m: ImportedModel, modes: Modes, res: Written) -> list[str]:
    """MODE cards (FREQ Hz, GENM, ZETA from TABDMP1) and a GSTIF where the printed stiffness differs."""
    n = modes.n
    zeta = _damping(m, modes.freq)
    S = [f"$ {n} modes from {modes.source}: MODE MID FREQ(Hz) GENM ZETA"]
    for i in range(n):
        if modes.genm[i] <= 0:
            raise DeckError(f"mode {i + 1} has generalized mass {modes.genm[i]} (<= 0)", file=modes.source)
        S.append(f"MODE,{i + 1},{num(modes.freq[i])},{num(modes.genm[i])},{num(zeta[i])}")
        # MODE sets GK = GENM (2 pi FREQ)^2; the printed stiffness may differ in the last digits
        dk = modes.genk[i] - modes.genm[i] * (2 * np.pi * modes.freq[i]) ** 2
        if modes.genk[i] != 0 and abs(dk) > 1e-6 * abs(modes.genk[i]):
            S.append(f"GSTIF,{i + 1},{i + 1},{num(dk)}")
            res.cards["GSTIF"] += 1
    res.cards["MODE"] += n
    res.n_modes = n
    return S


def _matrix_lines(m: ImportedModel, res: Written) -> list[str]:
    """Generalized matrices: the diagonal in MODE, the rest in GMASS / GSTIF / GDAMP (upper triangle)."""
    assert m.mhh is not None and m.khh is not None
    n = m.mhh.shape[0]
    S = [f"$ {n} generalized coordinates from {m.source}: diagonal in MODE, the rest in GMASS/GSTIF/GDAMP"]
    bhh = m.bhh if m.bhh is not None else np.zeros((n, n))
    for i in range(n):
        mi, ki = m.mhh[i, i], m.khh[i, i]
        if mi <= 0:
            raise DeckError(f"MHH({i + 1},{i + 1}) = {mi} is not positive", file=m.source)
        f = np.sqrt(max(ki, 0.0) / mi) / (2 * np.pi)
        S.append(f"MODE,{i + 1},{num(f)},{num(mi)},0.0")
        rest = ki - mi * (2 * np.pi * f) ** 2
        if rest != 0.0:
            S.append(f"GSTIF,{i + 1},{i + 1},{num(rest)}")
    for name, mat in (("GMASS", m.mhh), ("GSTIF", m.khh), ("GDAMP", bhh)):
        for i in range(n):
            for j in range(i + 1 if name != "GDAMP" else i, n):
                if mat[i, j] != 0.0:
                    S.append(f"{name},{i + 1},{j + 1},{num(mat[i, j])}")
                    res.cards[name] += 1
        asym = np.max(np.abs(mat - mat.T)) if n else 0.0
        if asym > 1e-9 * max(np.max(np.abs(mat)), 1e-300):
            res.notes.append(f"{name}: the matrix is not symmetric (max |A - A^T| = {asym:.3g}); "
                             "its upper triangle is used")
    res.cards["MODE"] += n
    res.n_modes = n
    return S


def _phi_lines(grids: list[int], rows: dict[int, np.ndarray], res: Written) -> list[str]:
    """PHI rows (basic components 1-6) at the spline grids."""
    S = []
    for g in grids:
        for c in range(1, 7):
            S.append(f"PHI,{g},{c}," + ",".join(num(v) for v in rows[g][c - 1]))
        res.cards["PHI"] += 6
    return S


def _aero_lines(m: ImportedModel, grids: list[int], mach: float, res: Written) -> list[str]:
    """GRID (basic), CAERO1, AEFACT, SET1 + SPLINE1 / SPLINE2, MKAERO1, AEROS."""
    A = []
    for g in grids:
        x = m.grids[g].xyz
        A.append(f"GRID,{g},0,{num(x[0])},{num(x[1])},{num(x[2])}")
    res.cards["GRID"] += len(grids)
    for p in m.panels:
        A.append(f"CAERO1,{p.eid},0,0,{p.nspan},{p.nchord},{p.lspan},{p.lchord},1")
        A.append("," + ",".join(num(v) for v in (*p.p1, p.x12, *p.p4, p.x43)))
        res.cards["CAERO1"] += 1
    used_aefact = {p.lspan for p in m.panels} | {p.lchord for p in m.panels}
    for sidf, vals in sorted(m.aefact.items()):
        if sidf in used_aefact and sidf:
            A.append(f"AEFACT,{sidf}," + ",".join(num(v) for v in vals))
            res.cards["AEFACT"] += 1
    A += _spline_lines(m, res)
    machs_k = _mkaero(m, mach, res)
    for i in range(0, len(machs_k), 8):
        A.append(f"MKAERO1,{num(mach)}")
        A.append("," + ",".join(num(k) for k in machs_k[i:i + 8]))
        res.cards["MKAERO1"] += 1
    if m.symxz or m.refb or m.refs:
        refc = m.refc
        A.append(f"AEROS,0,0,{num(refc) if refc else ''},{num(m.refb) if m.refb else ''},"
                 f"{num(m.refs) if m.refs else ''},{m.symxz}")
        res.cards["AEROS"] += 1
    return A


def _spline_lines(m: ImportedModel, res: Written) -> list[str]:
    """SET1 and SPLINE1 / SPLINE2 of every spline (a SPLINE2's axis: the y axis of its CID, in basic)."""
    A = []
    for setg in dict.fromkeys(sp.setg for sp in m.splines):
        A.append(f"SET1,{setg}," + ",".join(map(str, m.sets[setg])))
        res.cards["SET1"] += 1
    for sp in m.splines:
        if sp.kind != "BEAM":
            A.append(f"SPLINE1,{sp.eid},{sp.caero},{sp.box1},{sp.box2},{sp.setg},{num(sp.dz)}")
            res.cards["SPLINE1"] += 1
            continue
        if sp.cid == 0:
            origin, ey = np.zeros(3), np.array([0.0, 1.0, 0.0])
        elif sp.cid in m.systems and m.systems[sp.cid].kind == "R":
            origin, ey = m.systems[sp.cid].origin + 0.0, m.systems[sp.cid].T[:, 1] + 0.0
        else:
            raise DeckError(f"coordinate system {sp.cid} is not defined or not rectangular", file=sp.file,
                            line=sp.line or None, card="SPLINE2", field="CID")
        x = sp.extra
        dtor = x.get("DTOR") if x.get("DTOR") is not None else 1.0
        dthx = x.get("DTHX") if x.get("DTHX") is not None else 0.0
        dthy = x.get("DTHY") if x.get("DTHY") is not None else 0.0
        A.append(f"SPLINE2,{sp.eid},{sp.caero},{sp.box1},{sp.box2},{sp.setg},{num(sp.dz)},{num(dtor)},0")
        usage = x.get("USAGE") or "BOTH"
        A.append(f",{num(dthx)},{num(dthy)},,{usage}," + ",".join(num(v) for v in (*origin, ey[0])))
        A.append(f",{num(ey[1])},{num(ey[2])}")
        res.cards["SPLINE2"] += 1
        if sp.cid:
            res.notes.append(f"SPLINE2 {sp.eid}: the y axis of system {sp.cid} written in basic (point "
                             f"{', '.join(f'{v:.6g}' for v in origin)}, direction "
                             f"{', '.join(f'{v:.6g}' for v in ey)})")
    return A


def _main_lines(m: ImportedModel, base: str, case: FlutterCase | None, mach: float, res: Written
                ) -> tuple[list[str], str | None]:
    """OUT.dat: header, INCLUDEs, QHHFILE, AERO and the flutter cards; the QHHFILE path (or None)."""
    stem = os.path.basename(base)
    supersonic = mach >= 1.0
    D = [f"$ Imported by dynresp import from {os.path.basename(m.source)}", f"$ units: {m.units}",
         f"INCLUDE '{stem}_structure.inc'"]
    if m.panels:
        if supersonic and "piston" in m.extra:
            D.append(f"INCLUDE '{stem}_aero.inc'")
            D.extend(piston_cards(m.extra["piston"], res))
        elif supersonic:
            D.append(f"$ INCLUDE '{stem}_aero.inc'  (Mach {mach}: the doublet lattice is subsonic; the aero "
                     "cards are translated but not used)")
            res.notes.append(f"Mach {mach} >= 1: the doublet-lattice aerodynamics here are subsonic; the panels "
                             "and splines are written but their INCLUDE is commented out")
        else:
            D.append(f"INCLUDE '{stem}_aero.inc'")
    qpath = None
    if m.qhh is not None and m.qhh_k is not None:
        qpath = base + "_qhh.h5"
        D.append(f"QHHFILE,{os.path.basename(qpath)}")
        res.cards["QHHFILE"] += 1
    D += _flutter_cards(m, case, mach, m.refc if m.refc else 1.0, supersonic, res)
    return D, qpath


def _write_all(files: dict[str, list[str]], qmodel: ImportedModel | None, qpath: str | None, out: str
               ) -> list[str]:
    """Write every file under a temporary name, then rename them all (all or nothing); the paths."""
    tmp: list[tuple[str, str]] = []
    try:
        for path, lines in files.items():
            t = path + ".tmp"
            with open(t, "w", encoding="utf-8") as fh:
                fh.write("\n".join(lines) + "\n")
            tmp.append((t, path))
        if qpath is not None and qmodel is not None:
            import h5py

            t = qpath + ".tmp"
            with h5py.File(t, "w") as f:
                f["k"] = np.asarray(qmodel.qhh_k, dtype=float)
                f["qhh"] = np.asarray(qmodel.qhh, dtype=complex)
            tmp.append((t, qpath))
    except OSError as e:
        for t, _ in tmp:
            if os.path.exists(t):
                os.remove(t)
        raise DeckError(f"cannot write: {e.strerror}", file=out) from None
    for t, path in tmp:
        os.replace(t, path)
    return [p for _, p in tmp]



def _flutter_cards(m: ImportedModel, case: FlutterCase | None, mach: float, refc: float, supersonic: bool,
                   res: Written) -> list[str]:
    """AERO, FLUTTER and FLFACT for the chosen flutter case: PK over its airspeeds, PKNL as matched
    points (DENS = density ratios to AERO's RHO, Nastran's RHOREF), K / KE with LIST K (reduced
    frequencies); without a case (or supersonic panels) only AERO."""
    D: list[str] = []
    no_aero = supersonic and bool(m.panels) and "piston" not in m.extra   # supersonic panels need piston theory
    if case is not None and case.method in ("PK", "PKNL", "PKS", "PKNLS") and not no_aero:
        vels = [abs(v) for v in case.velocity]
        pknl = case.method.startswith("PKNL") and len(case.density) == len(vels)
        rho = (m.rhoref or case.density[0]) if pknl else case.density[0]
        D.append(f"AERO,0,{num(vels[0])},{num(rho)},{num(refc)},{num(mach)}")
        nv = str(case.nvalue) if case.nvalue else ""
        if pknl:   # matched points: DENS = density ratios to AERO's RHO (RHOREF), MACHID the Mach numbers
            D.append(f"FLUTTER,{case.sid},PKNL,{case.sid},{nv},,{case.sid + 1},{case.sid + 2}")
            D.append(f"FLFACT,{case.sid}," + ",".join(num(v) for v in vels))
            D.append(f"FLFACT,{case.sid + 1}," + ",".join(num(d / rho) for d in case.density))
            mm = list(case.mach) if len(case.mach) == len(vels) else [mach] * len(vels)
            D.append(f"FLFACT,{case.sid + 2}," + ",".join(num(x) for x in mm))
        else:
            D.append(f"FLUTTER,{case.sid},PK,{case.sid}" + (f",{nv}" if nv else ""))
            D.append(f"FLFACT,{case.sid}," + ",".join(num(v) for v in vels))
        res.cards.update({"AERO": 1, "FLUTTER": 1, "FLFACT": 3 if pknl else 1})
    elif case is not None and case.method in ("K", "KE") and case.rfreq and not no_aero:
        D.append(f"AERO,0,{num(m.velocity or 1.0)},{num(case.density[0])},{num(refc)},{num(mach)}")
        nv = str(case.nvalue) if case.nvalue else ""
        D.append(f"FLUTTER,{case.sid},{case.method},{case.sid},{nv},,,,K")   # LIST K: reduced frequencies
        D.append(f"FLFACT,{case.sid}," + ",".join(num(v) for v in case.rfreq))
        res.cards.update({"AERO": 1, "FLUTTER": 1, "FLFACT": 1})
    else:
        v = abs(case.velocity[0]) if case and case.velocity else (m.velocity or 1.0)
        rho = case.density[0] if case else m.rhoref
        D.append(f"AERO,0,{num(v)},{num(rho)},{num(refc)},{num(mach if mach < 1 else 0.0)}")
        res.cards["AERO"] += 1
    return D


def piston_cards(piston: dict, res: Written) -> list[str]:
    """PISTON (``order``, no Mach correction, GAMMA 1.4, on the CAERO1 boxes) and, for order 3, one
    PTHICK with its three AEFACT lists (stations, root and tip half-thickness, percent chord) per
    CAERO1 id of ``piston["thickness"]`` (AEFACT ids 95000/96000/97000 + the CAERO1 id)."""
    out = [f"PISTON,{piston['order']},NO,1.4,CAERO1"]
    res.cards["PISTON"] += 1
    for eid, (x, tr, tt) in sorted(piston.get("thickness", {}).items()):
        ids = (95000 + eid, 96000 + eid, 97000 + eid)
        out.append(f"PTHICK,{eid},{ids[0]},{ids[1]},{ids[2]}")
        for i, vals in zip(ids, (x, tr, tt), strict=True):
            out.append(f"AEFACT,{i}," + ",".join(num(v) for v in vals))
        res.cards["PTHICK"] += 1
        res.cards["AEFACT"] += 3
    return out


def _choose_case(m: ImportedModel, sid: int | None, res: Written) -> FlutterCase | None:
    if not m.flutter:
        return None
    if sid is None:
        case = m.flutter[0]
        if len(m.flutter) > 1:
            res.notes.append(f"{len(m.flutter)} FLUTTER cards: SID {case.sid} written (choose with --sid)")
    else:
        case = next((c for c in m.flutter if c.sid == sid), None)
        if case is None:
            raise DeckError(f"no FLUTTER card with SID {sid} (have: {', '.join(str(c.sid) for c in m.flutter)})",
                            file=m.source)
    if case.method.startswith("PKNL"):
        res.notes.append(f"FLUTTER {case.sid} PKNL ({len(case.density)} matched density/Mach/velocity points, "
                         f"density {min(case.density):.6g} to {max(case.density):.6g}): written as FLUTTER PKNL, "
                         "densities as ratios to AERO's RHO (RHOREF)")
    elif case.method in ("K", "KE"):
        res.notes.append(f"FLUTTER {case.sid} method {case.method} lists reduced frequencies "
                         f"{case.rfreq}: written as FLUTTER {case.method} with LIST K (first density)")
    else:
        if len(case.density) > 1 or len(case.mach) > 1:
            res.notes.append(f"FLUTTER {case.sid} PK lists {len(case.density)} densities and {len(case.mach)} "
                             "Mach numbers: the first of each is written")
    if any(v < 0 for v in case.velocity):
        res.notes.append("negative FLFACT velocities (Nastran's request to print eigenvectors) taken as their "
                         "magnitude")
    return case


def _mkaero(m: ImportedModel, mach: float, res: Written) -> list[float]:
    """The reduced frequencies tabulated at ``mach`` (every MKAERO1/2 listing it; else the nearest Mach)."""
    if not m.mkaero:
        raise DeckError("no MKAERO1/MKAERO2 card: the reduced frequencies of the aero table are unknown",
                        file=m.source)
    allm = sorted({x for ms, _ in m.mkaero for x in ms})
    use = mach if mach in allm else min(allm, key=lambda x: abs(x - mach))
    if use != mach:
        res.notes.append(f"no MKAERO at Mach {mach}: the k list of Mach {use} is used")
    ks = sorted({k for ms, kl in m.mkaero if use in ms for k in kl})
    return ks
