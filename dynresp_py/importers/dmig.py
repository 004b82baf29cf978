"""Nastran DMIG matrices (direct matrix input at grid / scalar points), selected by name.

``DMIG NAME 0 IFO TIN TOUT POLAR _ NCOL`` is the header; then column cards
``DMIG NAME GJ CJ _ G1 C1 A1 B1 G2 C2 A2 B2 ...`` (groups of four fields from field 6; B is
the imaginary part, only for complex TIN 3/4). IFO 6: symmetric, one triangle given (the
other is filled); 1: square; 9: rectangular (not a structural matrix: rejected).

A selected matrix is added to the generalized matrices the Nastran way of K2PP / M2PP / B2PP:
projected on the modes, ``A_hh = phi^T A phi`` (``phi`` rows at the DMIG's (G, C), in CD
components as Nastran's g-set). Without modes, a square DMIG is the generalized matrix itself,
its DOFs in ascending (G, C) order (e.g. scalar points 1..n, component 0).

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import numpy as np

from ..deck.parser import RawCard
from ..errors import DeckError
from .fields import F
from .model import ImportedModel, Modes


def dmig_matrices(cards: list[RawCard]) -> dict[str, tuple[list[tuple[int, int]], np.ndarray]]:
    """``name -> (dofs, A)`` with A square over the sorted union of row and column DOFs."""
    heads: dict[str, F] = {}
    entries: dict[str, dict[tuple[tuple[int, int], tuple[int, int]], float]] = {}
    for c in cards:
        f = F(c)
        name = f.word(2) or ""
        if f.int(3) == 0:
            heads[name] = f
            ifo = f.int(4)
            if ifo not in (1, 6):
                raise f.error(4, f"IFO {ifo}: only square (1) or symmetric (6) DMIG matrices are structural")
            if f.int(5) not in (1, 2):
                raise f.error(5, "complex DMIG (TIN 3/4) is not supported for structural matrices")
            continue
        col = (f.int(3), f.int(4, 0))
        e = entries.setdefault(name, {})
        p = 6
        while p <= f.n():
            if f.text(p) is None:
                p += 4
                continue
            row = (f.int(p), f.int(p + 1, 0))
            e[(row, col)] = e.get((row, col), 0.0) + f.real(p + 2)
            p += 4
    out: dict[str, tuple[list[tuple[int, int]], np.ndarray]] = {}
    for name, e in entries.items():
        if name not in heads:
            first = next(c for c in cards if (F(c).word(2) or "") == name)
            raise F(first).error(2, f"DMIG {name} has no header card (GJ = 0)")
        dofs = sorted({d for rc in e for d in rc})
        idx = {d: i for i, d in enumerate(dofs)}
        A = np.zeros((len(dofs), len(dofs)))
        for (r, c), v in e.items():
            A[idx[r], idx[c]] += v
        if heads[name].int(4) == 6:
            A = A + A.T - np.diag(np.diag(A))
        out[name] = (dofs, A)
    return out


def apply_dmig(m: ImportedModel, select: dict[str, str] | None = None, modes: Modes | None = None) -> None:
    """Add the DMIG matrices named in ``select`` (``{"K": name, "M": name, "B": name}``) to ``m``.

    With ``modes`` (CD components): ``phi^T A phi`` is added to the generalized matrices
    (``m.mhh`` / ``m.khh`` / ``m.bhh``, started from the modes' diagonal). Without: the DMIG is it.
    """
    if not select:
        return
    mats = dmig_matrices(m.dmig)
    for kind, name in select.items():
        if name.upper() not in mats:
            raise DeckError(f"no DMIG named {name} (have: {', '.join(sorted(mats)) or 'none'})", file=m.source)
        dofs, A = mats[name.upper()]
        if modes is not None:
            missing = [d for d in dofs if d not in modes.phi and d[0] not in m.zero_dofs]
            if missing:
                raise DeckError(f"DMIG {name}: DOFs {missing[:5]} have no row in the modes", file=m.source)
            P = np.array([modes.phi.get(d, np.zeros(modes.n)) for d in dofs])  # (ndof, n)
            add = P.T @ A @ P
            if m.mhh is None:
                m.mhh, m.khh = np.diag(modes.genm), np.diag(modes.genk)
                m.bhh = np.zeros((modes.n, modes.n))
        else:
            add = A
            n = A.shape[0]
            if m.mhh is None:
                m.mhh, m.khh, m.bhh = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        target = {"M": "mhh", "K": "khh", "B": "bhh"}[kind]
        cur = getattr(m, target)
        if cur is None:
            cur = np.zeros_like(add)
        if cur.shape != add.shape:
            raise DeckError(f"DMIG {name} is {add.shape[0]} x {add.shape[1]}; the model has {cur.shape[0]} "
                            "generalized coordinates", file=m.source)
        setattr(m, target, cur + add)
        m.converted[f"DMIG {name.upper()}"] = 1
        what = {"M": "mass", "K": "stiffness", "B": "damping"}[kind]
        m.notes.append(f"DMIG {name.upper()} added to the generalized {what}"
                       + (" (projected on the modes)" if modes is not None else " (as the generalized matrix)"))
