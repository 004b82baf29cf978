"""Nastran coordinate systems (CORD1R/C/S, CORD2R/C/S) and the transformation of grids to basic.

A system is an origin ``o`` and a rotation ``T`` whose columns are its x, y, z axes in basic.
Rectangular (R): local point (x, y, z). Cylindrical (C): (r, theta deg, z). Spherical (S):
(r, theta deg, phi deg), theta from the z axis. Displacement components of a grid in
system CD are along the local axes at that grid's position: (x, y, z), (r, theta, z) or
(r, theta, phi); :meth:`CoordSys.axes_at` gives them as basic columns, so
``u_basic = axes_at(p) @ u_cd`` for translations and rotations alike.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..deck.parser import RawCard
from ..errors import DeckError
from .fields import F


@dataclass
class CoordSys:
    """A resolved coordinate system: kind 'R', 'C' or 'S', origin and axes (columns) in basic."""

    cid: int
    kind: str
    origin: np.ndarray
    T: np.ndarray

    def to_basic(self, p: np.ndarray) -> np.ndarray:
        """A point given in this system's coordinates -> basic (angles in degrees)."""
        return self.origin + self.T @ _local_cart(self.kind, np.asarray(p, dtype=float))

    def axes_at(self, xb: np.ndarray) -> np.ndarray:
        """The displacement axes at basic point ``xb`` (columns, basic components)."""
        if self.kind == "R":
            return self.T
        loc = self.T.T @ (np.asarray(xb, dtype=float) - self.origin)
        x, y, z = loc
        if self.kind == "C":
            th = np.arctan2(y, x)
            c, s = np.cos(th), np.sin(th)
            A = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        else:
            r = np.linalg.norm(loc)
            th = np.arccos(z / r) if r > 0 else 0.0
            ph = np.arctan2(y, x)
            st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
            A = np.array([[st * cp, ct * cp, -sp], [st * sp, ct * sp, cp], [ct, -st, 0.0]])
        return self.T @ A


BASIC = CoordSys(0, "R", np.zeros(3), np.eye(3))


def _local_cart(kind: str, p: np.ndarray) -> np.ndarray:
    if kind == "R":
        return p
    if kind == "C":
        r, th, z = p[0], np.radians(p[1]), p[2]
        return np.array([r * np.cos(th), r * np.sin(th), z])
    r, th, ph = p[0], np.radians(p[1]), np.radians(p[2])
    return np.array([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)])


def _frame(a: np.ndarray, b: np.ndarray, c: np.ndarray, f: F, pos: int) -> np.ndarray:
    """Axes from origin a, a point b on z, a point c in the xz plane (Nastran's definition)."""
    z = b - a
    if np.linalg.norm(z) == 0.0:
        raise f.error(pos, "points A and B coincide: the z axis is undefined")
    z = z / np.linalg.norm(z)
    y = np.cross(z, c - a)
    if np.linalg.norm(y) < 1e-12 * max(1.0, np.linalg.norm(c - a)):
        raise f.error(pos, "point C lies on the z axis: the xz plane is undefined")
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


def resolve(cards: list[RawCard], grid_cards: dict[int, RawCard], grdset_cp: int) -> dict[int, CoordSys]:
    """Every coordinate system of the job, resolved to basic (CORD2* through RID chains, CORD1* via grids).

    Raises DeckError at the card for a cycle, an undefined reference system or grid.
    """
    systems: dict[int, CoordSys] = {0: BASIC}
    pending: dict[int, tuple[str, RawCard, int]] = {}
    for c in cards:
        f = F(c)
        kind = c.name[-1]
        if c.name.startswith("CORD2"):
            cid = f.int(2)
            pending[cid] = (kind, c, 2)
        else:  # CORD1x: up to two systems per card
            for base in (2, 6):
                if f.text(base) is not None:
                    pending[f.int(base)] = (kind, c, base)
    grid_pos: dict[int, np.ndarray] = {}

    def grid_basic(gid: int, f: F, pos: int, chain: tuple[int, ...]) -> np.ndarray:
        if gid in grid_pos:
            return grid_pos[gid]
        gc = grid_cards.get(gid)
        if gc is None:
            raise f.error(pos, f"grid {gid} has no GRID card")
        gf = F(gc)
        cp = gf.int(3, None)
        cp = grdset_cp if cp is None else cp
        xb = get(cp, gf, 3, chain).to_basic(np.array([gf.real(4, 0.0), gf.real(5, 0.0), gf.real(6, 0.0)]))
        grid_pos[gid] = xb
        return xb

    def get(cid: int, f: F, pos: int, chain: tuple[int, ...] = ()) -> CoordSys:
        if cid in systems:
            return systems[cid]
        if cid not in pending:
            raise f.error(pos, f"coordinate system {cid} is not defined (no CORD1R/C/S or CORD2R/C/S card)")
        if cid in chain:
            raise f.error(pos, "coordinate systems refer to each other in a cycle: "
                               + " -> ".join(map(str, (*chain, cid))))
        kind, c, base = pending[cid]
        cf = F(c)
        chain = (*chain, cid)
        if c.name.startswith("CORD2"):
            rid = cf.int(3, 0)
            ref = get(rid, cf, 3, chain)
            pts = [ref.to_basic(np.array([cf.real(p, 0.0) for p in range(q, q + 3)])) for q in (4, 7, 10)]
            T = _frame(*pts, cf, 4)
            systems[cid] = CoordSys(cid, kind, pts[0], T)
        else:
            g = [cf.int(base + i) for i in (1, 2, 3)]
            pts = [grid_basic(gid, cf, base + 1 + i, chain) for i, gid in enumerate(g)]
            systems[cid] = CoordSys(cid, kind, pts[0], _frame(*pts, cf, base + 1))
        return systems[cid]

    for cid, (_, c, base) in list(pending.items()):
        get(cid, F(c), base)
    return systems


def system(systems: dict[int, CoordSys], cid: int, f: F, pos: int) -> CoordSys:
    """System ``cid``, or a DeckError at field ``pos`` of the card read by ``f``."""
    s = systems.get(cid)
    if s is None:
        raise DeckError(f"coordinate system {cid} is not defined (no CORD1R/C/S or CORD2R/C/S card)",
                        file=f.card.file, line=f.line(pos), card=f.card.name, field=f"field {pos}")
    return s
