"""The modal structure: GM, GK, GC from MODE / GMASS / GSTIF / GDAMP, PHI rows, and the
CMASS2 / CONM2 / CELAS2 additions of the paper's section 2.3.1.

Additions are exact in modal coordinates: a scalar element between DOFs with mode-shape
rows r1, r2 adds ``value * r^T r``, r = r1 - r2, to GM (masses) or GK (springs), which is
the paper's ``GK_fixed = GK_modified + phi^T dK phi``.

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..deck.deck import Card, Deck
from ..errors import DeckError

DOF = tuple[int, int]


@dataclass
class Structure:
    """Generalized matrices in modal coordinates.

    ``GM0, GK0, GC0``: as given by MODE and GMASS/GSTIF/GDAMP (the "modified" model of the
    paper); ``GM, GK, GC``: after the CMASS2 / CONM2 / CELAS2 additions ("modified and
    fixed"). ``phi[(g, c)]`` is the mode-shape row of DOF (g, c): its displacement is
    ``phi[(g, c)] @ xi``. Units are the deck's.
    """

    GM0: np.ndarray
    GK0: np.ndarray
    GC0: np.ndarray
    GM: np.ndarray
    GK: np.ndarray
    GC: np.ndarray
    phi: dict[DOF, np.ndarray]

    @property
    def n(self) -> int:
        """Number of modes."""
        return self.GM.shape[0]

    def row(self, g: int, c: int, card: Card, fname: str = "G") -> np.ndarray:
        """The PHI row of (g, c), or a DeckError located at ``card`` field ``fname``."""
        r = self.phi.get((g, c))
        if r is None:
            have = ", ".join(f"({a},{b})" for a, b in sorted(self.phi)[:12])
            raise card.error(fname, f"DOF ({g},{c}) has no PHI row (rows exist for {have or 'no DOF'})")
        return r


def check_mode_fields(card: Card, n: int, *fields: str) -> None:
    """A DeckError at the first of ``fields`` (mode numbers, 1-based) that exceeds the ``n`` modes."""
    for f in fields:
        if card[f] > n:
            raise card.error(f, f"mode {card[f]} does not exist (the deck has {n} modes)")


def _modal_matrices(deck: Deck) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonal GM, GK = GM w^2, GC = 2 zeta GM w (w in rad/s) from the MODE cards (numbered 1..n)."""
    modes = deck.all("MODE")
    if not modes:
        raise DeckError("the deck has no MODE card: the modal structure needs modes 1..n", file=deck.path)
    by_id = {c["MID"]: c for c in modes}
    n = len(modes)
    missing = [i for i in range(1, n + 1) if i not in by_id]
    if missing:
        bad = next(c for c in modes if c["MID"] > n)
        raise bad.error("MID", f"modes must be numbered 1..{n} with none missing (missing: "
                               f"{', '.join(map(str, missing))})")
    genm = np.array([by_id[i]["GENM"] for i in range(1, n + 1)])
    w = 2.0 * np.pi * np.array([by_id[i]["FREQ"] for i in range(1, n + 1)])
    zeta = np.array([by_id[i]["ZETA"] for i in range(1, n + 1)])
    return np.diag(genm), np.diag(genm * w**2), np.diag(2.0 * zeta * genm * w)


def _add_generalized(deck: Deck, n: int, GM0: np.ndarray, GK0: np.ndarray, GC0: np.ndarray) -> None:
    """GMASS / GSTIF / GDAMP: each card adds its VALUE at (I,J) and (J,I); one triangle only."""
    for cname, mat in (("GMASS", GM0), ("GSTIF", GK0), ("GDAMP", GC0)):
        seen: dict[tuple[int, int], Card] = {}
        for c in deck.all(cname):
            check_mode_fields(c, n, "I", "J")
            i, j = c["I"], c["J"]
            other = seen.get((j, i)) if i != j else None
            if other is not None:
                raise c.error("I", f"{cname} ({i},{j}) and {cname} ({j},{i}) at {other.file}:{other.line} "
                                   "are both given: each card already adds its value at (I,J) and (J,I), "
                                   "so a full symmetric matrix written out would double the coupling; "
                                   "give one triangle only (I <= J or I >= J)")
            seen[(i, j)] = c
            mat[i - 1, j - 1] += c["VALUE"]
            if i != j:
                mat[j - 1, i - 1] += c["VALUE"]


def _phi_rows(deck: Deck, n: int) -> dict[DOF, np.ndarray]:
    """The PHI rows by (grid, component), each with one value per mode."""
    phi: dict[DOF, np.ndarray] = {}
    for c in deck.all("PHI"):
        vals = c.column("V")
        if len(vals) != n:  # located at the first missing value, or at the last one allowed
            raise c.error(f"V{min(len(vals) + 1, n)}",
                          f"PHI row of ({c['G']},{c['C']}) has {len(vals)} values; the deck has {n} modes")
        phi[(c["G"], c["C"])] = np.array(vals, dtype=float)
    return phi


def _rvec(st: Structure, c: Card, g1: str, c1: str, g2: str, c2: str) -> np.ndarray:
    """r = PHI(G1,C1) - PHI(G2,C2) (PHI(G1,C1) when G2 is 0: grounded)."""
    r = st.row(c[g1], c[c1], c, g1)
    if c[g2]:
        if not c[c2]:
            raise c.error(c2, "a second grid needs a component 1-6")
        r = r - st.row(c[g2], c[c2], c, g2)
    return r


def _add_conm2(st: Structure, c: Card) -> None:
    """A CONM2 at a grid (CID 0, no offsets, no products of inertia): M on components 1-3, I11..I33
    on 4-6, through the grid's PHI rows."""
    if c["CID"] != 0:
        raise c.error("CID", "only CID 0 is supported")
    for f in ("X1", "X2", "X3"):
        if c[f] != 0.0:
            raise c.error(f, "offsets are not supported (the mass must sit at the grid): give 0")
    for f in ("I21", "I31", "I32"):
        if c[f] != 0.0:
            raise c.error(f, "products of inertia are not supported: give 0")
    g = c["G"]
    if not any((g, k) in st.phi for k in range(1, 7)):
        raise c.error("G", f"grid {g} has no PHI row")
    for comp, f in ((1, "M"), (2, "M"), (3, "M"), (4, "I11"), (5, "I22"), (6, "I33")):
        r = st.phi.get((g, comp))
        if r is not None and c[f] != 0.0:
            st.GM += c[f] * np.outer(r, r)


def _add_physical(deck: Deck, st: Structure) -> None:
    """CMASS2, CELAS2 and CONM2 through the PHI rows; the mass must stay positive definite."""
    cmass2, conm2 = deck.all("CMASS2"), deck.all("CONM2")
    for c in cmass2:
        r = _rvec(st, c, "G1", "C1", "G2", "C2")
        st.GM += c["M"] * np.outer(r, r)
    for c in deck.all("CELAS2"):
        r = _rvec(st, c, "G1", "C1", "G2", "C2")
        st.GK += c["K"] * np.outer(r, r)
    for c in conm2:
        _add_conm2(st, c)
    if cmass2 or conm2:
        try:
            np.linalg.cholesky(st.GM)
        except np.linalg.LinAlgError:
            raise (cmass2 + conm2)[0].error(
                None, "the generalized mass is not positive definite after the CMASS2/CONM2 additions "
                      "(a removed mass larger than the mass the modes carry?)") from None


def build_structure(deck: Deck) -> Structure:
    """GM/GK/GC before and after the additions, and the PHI rows, from the deck's cards."""
    GM0, GK0, GC0 = _modal_matrices(deck)
    n = GM0.shape[0]
    _add_generalized(deck, n, GM0, GK0, GC0)
    phi = _phi_rows(deck, n)
    st = Structure(GM0, GK0, GC0, GM0.copy(), GK0.copy(), GC0.copy(), phi)
    _add_physical(deck, st)
    return st
