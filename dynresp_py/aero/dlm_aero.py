"""The doublet-lattice aerodynamic model of a deck: CAERO1 / AEFACT / SET1 / SPLINE1 / MKAERO1 / AEROS
cards -> :class:`~dynresp_py.aero.dlm.DlmProblem` -> ``Q_hh(ik)`` table (cached) -> AeroModel.

Entry point for the model builder: :func:`aero_from_deck` ``(deck, structure) -> DlmAero``.
The table is computed at the deck's reduced frequencies (every MKAERO1 K, plus k = 0) and at
one Mach number (AERO MACH when MKAERO1 lists it, else MKAERO1's only Mach). It is cached
next to the deck in ``.dynresp_cache/qhh-<hash>.h5`` (QHHFILE format: datasets ``k`` and
``qhh``), keyed by a SHA-256 of everything it depends on (boxes, splined mode shapes,
Mach, REFC, k list, symmetry, panelaero version, algorithm tag), so a second run, or a
sweep over V or RHO, reads it back.

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..deck.cards_dlm import set1_ids
from ..errors import DeckError
from ..fileio import atomic_h5
from .dlm import (
    ALGORITHM_TAG,
    DlmProblem,
    Surface,
    beam_spline_matrices,
    box_geometry,
    check_divisions,
    concat_boxes,
    panelaero_version,
    qhh,
    recommended_k_max,
    spline_matrices,
    surface_boxes,
    uniform_divisions,
)
from .qtable import TabulatedAero

CACHE_DIR = ".dynresp_cache"


@dataclass
class DlmInfo:
    """What the table was computed from (for summaries and the HDF5 attributes)."""

    nboxes: int
    nmodes: int
    mach: float
    refc: float
    symmetry: int
    k: np.ndarray
    digest: str
    cache_file: str | None = None
    cache_hit: bool = False
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)


class DlmAero(TabulatedAero):
    """A tabulated ``Q(ik)`` computed by the doublet-lattice method (linear in k between table points)."""

    def __init__(self, k: np.ndarray, q: np.ndarray, info: DlmInfo) -> None:
        super().__init__(k, q, source=f"(doublet lattice, Mach {info.mach:g})")
        self.info = info

    def warnings(self) -> list[str]:  # type: ignore[override]
        return list(self.info.warnings) + super().warnings()


# --- cards -> numerics ------------------------------------------------------------------


def _divisions(deck: Any, c: Any, nfield: str, lfield: str) -> tuple[float, ...]:
    n, lid = c[nfield], c[lfield]
    if n and n > 0:
        return uniform_divisions(n)
    if not lid:
        raise c.error(nfield, f"give {nfield} > 0 (equal boxes) or {lfield} (an AEFACT of division points)")
    af = deck.find("AEFACT", lid)
    if af is None:
        raise c.error(lfield, f"AEFACT {lid} does not exist")
    vals = [g["D"] for g in af.groups()]
    why = check_divisions(vals)
    if why:
        raise af.error(None, f"{why} (used as {lfield} of CAERO1 {c['EID']})")
    return tuple(float(v) for v in vals)


def surfaces_from_deck(deck: Any) -> list[tuple[Any, Surface]]:
    """(card, Surface) of every CAERO1, with box-id overlaps rejected."""
    out: list[tuple[Any, Surface]] = []
    for c in deck.all("CAERO1"):
        s = Surface(
            eid=c["EID"], p1=(c["X1"], c["Y1"], c["Z1"]), x12=c["X12"], p4=(c["X4"], c["Y4"], c["Z4"]),
            x43=c["X43"], span=_divisions(deck, c, "NSPAN", "LSPAN"),
            chord=_divisions(deck, c, "NCHORD", "LCHORD"))
        p1, p4 = np.asarray(s.p1), np.asarray(s.p4)
        if np.hypot(p4[1] - p1[1], p4[2] - p1[2]) <= 1e-9 * max(1.0, float(np.abs(p4 - p1).max())):
            raise c.error("Y4", "points 1 and 4 must differ across the flow (in y or z): the surface has "
                                "no span")
        out.append((c, s))
    ranges = sorted(((s.eid, s.eid + s.nboxes - 1, c) for c, s in out), key=lambda t: t[0])
    for (a0, a1, ca), (b0, b1, cb) in zip(ranges, ranges[1:], strict=False):
        if b0 <= a1:
            raise cb.error("EID", f"its boxes {b0}..{b1} overlap those of CAERO1 {ca['EID']} ({a0}..{a1}); "
                                  "box ids must be unique")
    return out


def _mach(deck: Any) -> tuple[float, list[str]]:
    cards = deck.all("MKAERO1")
    if not cards:
        raise DeckError("CAERO1 panels need an MKAERO1 card (Mach numbers and reduced frequencies)",
                        file=deck.path)
    machs = sorted({c[f"M{i}"] for c in cards for i in range(1, 9) if c[f"M{i}"] is not None})
    if not machs:
        raise cards[0].error("M1", "MKAERO1 lists no Mach number")
    ac = deck.one("AERO")
    want = ac["MACH"] if ac is not None else None
    if want is not None:
        for m in machs:
            if abs(m - want) <= 1e-9:
                return float(m), []
    if len(machs) == 1:
        msgs = []
        if want is not None and want != 0.0:
            msgs.append(f"AERO MACH = {want:g} is not an MKAERO1 Mach number; the doublet-lattice table is "
                        f"computed at Mach {machs[0]:g}")
        return float(machs[0]), msgs
    where = ac if ac is not None else cards[0]
    raise where.error("MACH" if ac is not None else "M1",
                      f"MKAERO1 lists Mach {', '.join(f'{m:g}' for m in machs)}; set AERO MACH to the one "
                      "to use")


def _k_list(deck: Any) -> np.ndarray:
    cards = deck.all("MKAERO1")
    ks = {c[f"K{i}"] for c in cards for i in range(1, 9) if c[f"K{i}"] is not None}
    if not ks or max(ks) <= 0:
        raise cards[0].error("K1", "MKAERO1 lists no reduced frequency k > 0 (continuation line K1 ... K8)")
    ks.add(0.0)
    return np.array(sorted(ks), dtype=float)


def _symmetry(deck: Any, refc: float) -> int:
    a = deck.one("AEROS")
    if a is None:
        return 0
    if a["REFC"] is not None and abs(a["REFC"] - refc) > 1e-9 * max(abs(refc), 1.0):
        raise a.error("REFC", f"REFC {a['REFC']:g} differs from AERO REFC {refc:g} (k = omega REFC / (2 V) "
                              "uses AERO's); leave it blank or make them equal")
    return int(a["SYMXZ"])


@dataclass
class _Splined:
    """The box-by-mode spline matrices being filled (boxes, n modes) and who splined each box."""

    h_load: np.ndarray     # box loads -> modal forces (transposed), (nb, n)
    h_ctrl: np.ndarray     # box control-point displacements per mode, (nb, n)
    h_slope: np.ndarray    # box streamwise slopes per mode, (nb, n)
    by_load: dict[int, int] = field(default_factory=dict)   # box id -> SPLINE1 EID (FORCE)
    by_disp: dict[int, int] = field(default_factory=dict)   # box id -> SPLINE1 EID (DISP)


def _spline_boxes(sp: Any, caero: dict[int, Any], index: dict[int, int]) -> tuple[int, int, np.ndarray, Any]:
    """The boxes BOX1..BOX2 of a SPLINE1 (default: all of its CAERO1), checked, with their rows."""
    if sp["CAERO"] not in caero:
        raise sp.error("CAERO", f"CAERO1 {sp['CAERO']} does not exist")
    _, s = caero[sp["CAERO"]]
    first, last = s.eid, s.eid + s.nboxes - 1
    b1 = sp["BOX1"] or first
    b2 = sp["BOX2"] or last
    for f, v in (("BOX1", b1), ("BOX2", b2)):
        if not first <= v <= last:
            raise sp.error(f, f"box {v} is not a box of CAERO1 {s.eid} (its boxes are {first}..{last})")
    if b2 < b1:
        raise sp.error("BOX2", f"BOX2 {b2} is below BOX1 {b1}")
    return b1, b2, np.array([index[b] for b in range(b1, b2 + 1)]), s



def _spline_set(deck: Any, sp: Any) -> tuple[Any, list[int]]:
    """A spline's SET1 card (field SETG) and its grid ids; a DeckError at the spline or the SET1."""
    set1 = deck.find("SET1", sp["SETG"])
    if set1 is None:
        raise sp.error("SETG", f"SET1 {sp['SETG']} does not exist")
    try:
        return set1, set1_ids(set1.values)
    except ValueError as e:
        raise set1.error(None, str(e)) from None

def _spline1_grids(deck: Any, sp: Any, grids: dict[int, Any], structure: Any, normal: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The SET1 grids of a SPLINE1: positions (ng, 3) and their displacement normal to the surface
    in every mode (ng, n), from the PHI rows of the components along the normal."""
    set1, gids = _spline_set(deck, sp)
    comps = [c for c in (1, 2, 3) if abs(normal[c - 1]) > 1e-12]
    xyz = np.empty((len(gids), 3))
    w = np.zeros((len(gids), structure.n))
    for i, g in enumerate(gids):
        gc = grids.get(g)
        if gc is None:
            raise set1.error(None, f"grid {g} has no GRID card (SET1 {set1['SID']}, used by SPLINE1 "
                                   f"{sp['EID']})")
        xyz[i] = (gc["X1"], gc["X2"], gc["X3"])
        found = False
        for c in comps:
            row = structure.phi.get((g, c))
            if row is not None:
                w[i] += normal[c - 1] * np.asarray(row, dtype=float)
                found = True
        if not found:
            need = " or ".join(f"({g},{c})" for c in comps)
            raise set1.error(None, f"grid {g} has no PHI row {need}: the spline of SPLINE1 {sp['EID']} "
                                   "needs its displacement normal to the surface")
    return xyz, w


def _apply_spline1(deck: Any, sp: Any, structure: Any, geom: dict[str, np.ndarray], caero: dict[int, Any],
                   index: dict[int, int], grids: dict[int, Any], out: _Splined) -> None:
    """One SPLINE1 (infinite-plate spline, Nastran's): its boxes' rows of the spline matrices."""
    b1, b2, sel, s = _spline_boxes(sp, caero, index)
    normal = geom["N"][sel[0]]
    xyz, w = _spline1_grids(deck, sp, grids, structure, normal)
    try:
        s_load, s_ctrl, s_slope = spline_matrices(
            xyz, np.asarray(s.p1, dtype=float), normal, geom["load"][sel], geom["offset_j"][sel], sp["DZ"])
    except ValueError as e:
        raise sp.error("SETG", str(e)) from None
    _store(sp, b1, b2, sel, out, s_load @ w, s_ctrl @ w, s_slope @ w)


def _store(sp: Any, b1: int, b2: int, sel: np.ndarray, out: _Splined, h_load: np.ndarray, h_ctrl: np.ndarray,
           h_slope: np.ndarray) -> None:
    """Put one spline's rows in place, by its USAGE, refusing a box splined twice for the same use."""
    usage = sp["USAGE"]
    for b in range(b1, b2 + 1):
        for use, table in (("FORCE", out.by_load), ("DISP", out.by_disp)):
            if usage in (use, "BOTH"):
                if b in table:
                    raise sp.error("BOX1", f"box {b} is already splined ({use}) by spline {table[b]}")
                table[b] = sp["EID"]
    if usage in ("FORCE", "BOTH"):
        out.h_load[sel] = h_load
    if usage in ("DISP", "BOTH"):
        out.h_ctrl[sel] = h_ctrl
        out.h_slope[sel] = h_slope


def _spline2_grids(deck: Any, sp: Any, grids: dict[int, Any], structure: Any, normal: np.ndarray,
                   ex: np.ndarray, ey: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The SET1 grids of a SPLINE2: positions (ng, 3) and the beam data (3 ng, n) of every mode,
    ``[w; theta_x; theta_y]`` from the PHI rows 1-3 (along the normal) and 4-6 (about x, y)."""
    set1, gids = _spline_set(deck, sp)
    ng, n = len(gids), structure.n
    xyz = np.empty((ng, 3))
    data = np.zeros((3 * ng, n))
    need = [(0, (1, 2, 3), normal, True), (1, (4, 5, 6), ex, sp["DTHX"] >= 0),
            (2, (4, 5, 6), ey, sp["DTHY"] >= 0)]
    for i, g in enumerate(gids):
        gc = grids.get(g)
        if gc is None:
            raise set1.error(None, f"grid {g} has no GRID card (SET1 {set1['SID']}, used by SPLINE2 {sp['EID']})")
        xyz[i] = (gc["X1"], gc["X2"], gc["X3"])
        for blk, comps, axis, used in need:
            rows = [(c, structure.phi.get((g, c))) for c in comps if abs(axis[c - comps[0]]) > 1e-12]
            if used and rows and all(r is None for _, r in rows):
                what = "translation" if blk == 0 else "rotation"
                raise set1.error(None, f"grid {g} has no PHI {what} row {' or '.join(f'({g},{c})' for c, _ in rows)}"
                                       f": SPLINE2 {sp['EID']} needs it (or set DTHX / DTHY < 0 to leave the "
                                       "rotations unattached)")
            for c, r in rows:
                if r is not None:
                    data[blk * ng + i] += axis[c - comps[0]] * np.asarray(r, dtype=float)
    return xyz, data


def _apply_spline2(deck: Any, sp: Any, structure: Any, geom: dict[str, np.ndarray], caero: dict[int, Any],
                   index: dict[int, int], grids: dict[int, Any], out: _Splined) -> None:
    """One SPLINE2 (beam spline, Nastran's meaning; see :func:`~dynresp_py.aero.dlm.beam_spline_matrices`)."""
    b1, b2, sel, _ = _spline_boxes(sp, caero, index)
    normal = geom["N"][sel[0]]
    axis = np.array([sp["YX"], sp["YY"], sp["YZ"]], dtype=float)
    ey = axis - np.dot(axis, normal) * normal
    if np.linalg.norm(ey) < 1e-9:
        raise sp.error("YX", "the spline axis (YX, YY, YZ) is zero or normal to the CAERO1 surface")
    ey /= np.linalg.norm(ey)
    ex = np.cross(ey, normal)
    xyz, data = _spline2_grids(deck, sp, grids, structure, normal, ex, ey)
    origin = np.array([sp["OX"], sp["OY"], sp["OZ"]], dtype=float)
    try:
        s_load, s_ctrl, s_slope = beam_spline_matrices(
            xyz, origin, ey, normal, geom["load"][sel], geom["offset_j"][sel], sp["DZ"], sp["DTOR"],
            sp["DTHX"], sp["DTHY"])
    except (ValueError, np.linalg.LinAlgError) as e:
        raise sp.error("SETG", str(e)) from None
    _store(sp, b1, b2, sel, out, s_load @ data, s_ctrl @ data, s_slope @ data)


# The spline cards, each applied by its function (a new spline kind is one more entry).
_SPLINES = {"SPLINE1": _apply_spline1, "SPLINE2": _apply_spline2}


def _check_mirror(deck: Any, surfaces: list[tuple[Any, Any]]) -> None:
    """With a mirror about y = 0 (AEROS SYMXZ) every CAERO1 must lie at y >= 0."""
    for c, s in surfaces:
        if min(s.p1[1], s.p4[1]) < -1e-9 * max(1.0, abs(s.p1[1]), abs(s.p4[1])):
            raise deck.one("AEROS").error(
                "SYMXZ", f"with a mirror about y = 0 every CAERO1 must lie at y >= 0 (CAERO1 {c['EID']} "
                         f"reaches y = {min(s.p1[1], s.p4[1]):g})")


def problem_from_deck(deck: Any, structure: Any) -> tuple[DlmProblem, list[str]]:
    """The doublet-lattice inputs of a deck (boxes, splined mode shapes, Mach, k) and warnings."""
    ac = deck.one("AERO")
    if ac is None:
        raise DeckError("CAERO1 panels need an AERO card (REFC defines k = omega REFC / (2 V))",
                        file=deck.path)
    refc = float(ac["REFC"])
    surfaces = surfaces_from_deck(deck)
    if not surfaces:
        raise DeckError("the deck has no CAERO1 card", file=deck.path)
    boxes = concat_boxes([surface_boxes(s) for _, s in surfaces])
    geom = box_geometry(boxes)
    nb, n = boxes.n, structure.n
    index = {int(b): i for i, b in enumerate(boxes.ids)}
    caero = {c["EID"]: (c, s) for c, s in surfaces}
    grids = {c["ID"]: c for c in deck.all("GRID")}
    splined = _Splined(np.zeros((nb, n)), np.zeros((nb, n)), np.zeros((nb, n)))
    if not any(deck.all(name) for name in _SPLINES):
        raise DeckError("CAERO1 panels need SPLINE1 or SPLINE2 cards to connect the boxes to the structural grids",
                        file=deck.path)
    for name, apply in _SPLINES.items():
        for sp in deck.all(name):
            apply(deck, sp, structure, geom, caero, index, grids, splined)
    warns: list[str] = []
    for use, table in (("loads", splined.by_load), ("downwash", splined.by_disp)):
        missing = nb - len(table)
        if missing:
            warns.append(f"{missing} of {nb} doublet-lattice boxes have no spline for their {use} (they do "
                         "not move / their loads are dropped)")
    mach, mw = _mach(deck)
    warns += mw
    k = _k_list(deck)
    sym = _symmetry(deck, refc)
    if sym:
        _check_mirror(deck, surfaces)
    kmax = recommended_k_max(boxes, refc)
    if k[-1] > kmax:
        warns.append(f"the highest MKAERO1 k = {k[-1]:g} exceeds {kmax:.3g}, where the longest box chord "
                     "reaches 0.08 V/f (the usual doublet-lattice guideline): use more chordwise boxes")
    return DlmProblem(boxes, splined.h_load, splined.h_ctrl, splined.h_slope, mach, refc, k, sym), warns


# --- table files ---------------------------------------------------------------------------


def write_table(path: str, k: np.ndarray, q: np.ndarray, attrs: dict[str, Any] | None = None) -> None:
    """Write a Q table in the QHHFILE format (datasets ``k`` (nk) and ``qhh`` (nk, n, n) complex).

    Written atomically (:func:`dynresp_py.fileio.atomic_h5`), so concurrent readers never
    see a partial file.
    """
    with atomic_h5(path) as f:
        f.create_dataset("k", data=np.asarray(k, dtype=float))
        f.create_dataset("qhh", data=np.asarray(q, dtype=complex))
        for key, v in (attrs or {}).items():
            f.attrs[key] = v


def read_table(path: str, digest: str | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """(k, qhh) of a table file, or None when it is missing, unreadable or (with ``digest``) stale."""
    import h5py

    if not os.path.exists(path):
        return None
    try:
        with h5py.File(path, "r") as f:
            if digest is not None and f.attrs.get("digest", "") != digest:
                return None
            k = np.asarray(f["k"][()], dtype=float)
            q = np.asarray(f["qhh"][()], dtype=complex)
    except (OSError, KeyError):
        return None
    if q.ndim != 3 or q.shape[0] != k.size or not np.all(np.isfinite(q)):
        return None
    return k, q


def cache_file(deck: Any, digest: str) -> str | None:
    """``<deck folder>/.dynresp_cache/qhh-<hash>.h5`` for a deck read from a file, else None."""
    path = getattr(deck, "path", None)
    if not path or not os.path.isfile(path):
        return None
    return os.path.join(os.path.dirname(os.path.abspath(path)), CACHE_DIR, f"qhh-{digest[:32]}.h5")


def table_from_deck(deck: Any, structure: Any, cache: bool = True,
                    progress: Any = None) -> tuple[np.ndarray, np.ndarray, DlmInfo]:
    """(k, Q_hh, info) of a deck's CAERO1 model, read from the cache when it is there."""
    problem, warns = problem_from_deck(deck, structure)
    digest = problem.digest()
    info = DlmInfo(problem.boxes.n, problem.n, problem.mach, problem.refc, problem.symmetry, problem.k,
                   digest, warnings=warns)
    path = cache_file(deck, digest) if cache else None
    info.cache_file = path
    if path is not None:
        got = read_table(path, digest)
        if got is not None:
            info.cache_hit = True
            return got[0], got[1], info
    t0 = time.perf_counter()
    q = qhh(problem, progress=progress)
    info.seconds = time.perf_counter() - t0
    if path is not None:
        try:
            write_table(path, problem.k, q, table_attrs(info, deck))
        except OSError as e:
            info.warnings.append(f"could not write the doublet-lattice cache {path!r} ({e})")
            info.cache_file = None
    return problem.k, q, info


def table_attrs(info: DlmInfo, deck: Any) -> dict[str, Any]:
    """HDF5 attributes describing a computed table."""
    return {
        "source": "doublet lattice (panelaero)", "panelaero_version": panelaero_version(),
        "algorithm": ALGORITHM_TAG, "digest": info.digest, "mach": info.mach, "refc": info.refc,
        "symmetry": info.symmetry, "nboxes": info.nboxes, "deck": str(getattr(deck, "path", "")),
        "k_convention": "k = omega REFC / (2 V); generalized aerodynamic force q Q(ik) xi",
    }


def aero_from_deck(deck: Any, structure: Any, cache: bool = True) -> DlmAero:
    """The doublet-lattice AeroModel of a deck (``structure.phi[(g, c)]`` gives the mode-shape rows)."""
    k, q, info = table_from_deck(deck, structure, cache=cache)
    return DlmAero(k, q, info)

