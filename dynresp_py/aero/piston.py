"""Supersonic piston theory (the PISTON and PTHICK cards) on CAERO1 boxes and STRIPTH strips.

Piston theory (Lighthill; Ashley and Zartarian, J. Aero. Sci. 23, 1956) takes the pressure at
each point of a thin surface in a supersonic stream as that of a one-dimensional piston
moving with the local normal velocity of the surface. Linearized about the steady flow over
a symmetric section of half-thickness ``t(x)``, the lifting pressure (lower minus upper
surface, positive along the surface normal) is

    dp = -(4 q / M) F(x) (w / V),     w = dz/dt + V dz/dx,

with ``z`` the normal displacement of the mean surface (positive along the normal), ``q`` the
dynamic pressure, ``M`` the Mach number (AERO MACH) and

* ``ORDER 1``: ``F = F1``, ``F1 = 1`` (classical), or ``F1 = M / sqrt(M^2 - 1)`` with
  ``MACHCORR YES`` (the steady lift slope becomes Ackeret's ``4 / sqrt(M^2 - 1)``);
* ``ORDER 3``: ``F = F1 + (GAMMA + 1)/2 M t' + (GAMMA + 1)/4 M^2 t'^2``, ``t' = dt/dx`` the
  local half-thickness slope (from the series ``p/p_inf = 1 + GAMMA W + GAMMA (GAMMA + 1)/4 W^2
  + GAMMA (GAMMA + 1)/12 W^3`` of the surface Mach number ``W``, differentiated at the steady
  ``W = M t'`` of each surface and summed over both surfaces).

The pressure is local and linear in ``i omega``: ``Q(ik) = Q0 + i k Q1`` with real ``Q0``
(stiffness) and ``Q1`` (damping), exact at every reduced frequency (``k_max = None``).
Conventions of the deck's ``k = omega REFC / (2 V)`` and of ``q Q(ik) xi`` as in
:mod:`dynresp_py.aero.base`.

Boxes: the CAERO1 boxes, normals and spline matrices are those of the doublet-lattice chain
(:func:`dynresp_py.aero.dlm_aero.problem_from_deck`). Each box carries its pressure at mid
chord: the displacement there is the mean of the splined displacements at the quarter- and
three-quarter-chord points, the slope their difference over half the box chord (the midpoint
rule, second order in the box chord). ``F`` is averaged over the box chord (exact for the
piecewise-linear PTHICK thickness). A half model's mirror image (AEROS SYMXZ) changes nothing:
piston theory has no influence between points.

Strips: the STRIPTH conventions of :mod:`dynresp_py.aero.theodorsen` (plunge ``h`` down, pitch
nose-up about the elastic axis ``a`` semi-chords aft of mid-chord, flap trailing edge down
about ``HINGE``); the chord integrals are exact (Gauss points on every piece between the
leading edge, the hinge, the thickness stations and the trailing edge).

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from .base import as_k_array

POOR_BELOW_MACH = 1.5
"""Below this Mach number piston theory is poor (it needs M^2 >> 1 or (M k)^2 >> 1)."""

MACHCORR_OMEGA_LIMIT = 0.3
"""The largest linear-theory frequency parameter ``k M^2 / (M^2 - 1)`` (``k = omega REFC / (2 V)``)
for which the Mach correction (MACHCORR YES, the low-frequency limit of linearized supersonic
theory) is used without a warning. Against that theory (flat plate, pitch and plunge,
tests/test_piston_mk.py) the corrected form's error grows about in proportion to this parameter
(19 %, 8 %, 3.5 % at 0.3 for M = 1.3, 2, 3) and passes the uncorrected form's between 0.3 and 0.6:
at high frequency linear theory tends back to ``F1 = 1``."""

THICKNESS_LIMIT = 0.5
"""The largest surface Mach number ``M |t'|`` for which the third-order series is used without a
warning: there the series' pressure derivative departs from the isentropic one by about 3 %
(expansion side), 1 % (compression side)."""


# --- the pressure law ---------------------------------------------------------------------


def linear_factor(mach: float, machcorr: bool) -> float:
    """``F1``: 1, or ``M / sqrt(M^2 - 1)`` with the Mach correction (M > 1)."""
    if mach <= 1.0:
        raise ValueError("piston theory needs M > 1")
    return mach / np.sqrt(mach * mach - 1.0) if machcorr else 1.0


def pressure_factor(slope: np.ndarray | float, mach: float, order: int = 1, machcorr: bool = False,
                    gamma: float = 1.4) -> np.ndarray:
    """``F(t')`` of ``dp = -(4 q / M) F (w / V)`` for half-thickness slopes ``t'`` (dimensionless)."""
    s = np.asarray(slope, dtype=float)
    f1 = linear_factor(mach, machcorr)
    if order == 1:
        return np.full(s.shape, f1)
    if order != 3:
        raise ValueError("ORDER must be 1 or 3")
    return f1 + 0.5 * (gamma + 1.0) * mach * s + 0.25 * (gamma + 1.0) * mach * mach * s * s


class Thickness:
    """A half-thickness distribution: stations ``u`` (fractions of the chord, 0 .. 1) and the
    half-thickness at side 1-2 (``root``) and side 4-3 (``tip``) in fractions of the local chord,
    linear between stations and along the span."""

    def __init__(self, u: np.ndarray, root: np.ndarray, tip: np.ndarray) -> None:
        self.u = np.asarray(u, dtype=float)
        self.root = np.asarray(root, dtype=float)
        self.tip = np.asarray(tip, dtype=float)

    def slopes(self, eta: float) -> np.ndarray:
        """``t'`` on each piece between stations at span fraction ``eta`` (dimensionless)."""
        t = (1.0 - eta) * self.root + eta * self.tip
        return np.diff(t) / np.diff(self.u)

    def mean_factor(self, u0: float, u1: float, eta: float, mach: float, order: int, machcorr: bool,
                    gamma: float) -> float:
        """The mean of ``F`` over the chord fractions ``u0 .. u1`` at span fraction ``eta``."""
        sl = self.slopes(eta)
        lo = np.clip(self.u[:-1], u0, u1)
        hi = np.clip(self.u[1:], u0, u1)
        w = hi - lo
        return float(np.sum(w * pressure_factor(sl, mach, order, machcorr, gamma)) / (u1 - u0))


# --- boxes -------------------------------------------------------------------------------------


def box_matrices(h_load: np.ndarray, h_ctrl: np.ndarray, area: np.ndarray, chord: np.ndarray,
                 factor: np.ndarray, mach: float, refc: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Q0, Q1)`` of boxes: ``Q(ik) = Q0 + i k Q1`` (n, n) real each.

    ``h_load``, ``h_ctrl`` (nb, n): normal displacements at the quarter- and three-quarter-chord
    points; ``area``, ``chord`` (nb,): box area and streamwise chord; ``factor`` (nb,): the mean
    ``F`` of each box. ``Q0 = -(4/M) H^T diag(A F) S``, ``Q1 = -(4/M) (2/REFC) H^T diag(A F) H`` with
    ``H`` the mid-chord displacement and ``S`` the mid-chord slope.
    """
    h_mid = 0.5 * (h_load + h_ctrl)
    s_mid = (h_ctrl - h_load) / (0.5 * chord[:, None])
    left = (h_mid * (area * factor)[:, None]).T * (-4.0 / mach)
    return left @ s_mid, (2.0 / refc) * (left @ h_mid)


# --- strips -------------------------------------------------------------------------------------


def strip_matrices(b: float, a: float, width: float, mach: float, hinge: float | None = None,
                   order: int = 1, machcorr: bool = False, gamma: float = 1.4,
                   thickness: Thickness | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(A0, A1)`` of one strip: ``Q_s(i k_s) = A0 + i k_s A1``, ``k_s = omega b / V``.

    DOFs ``[h, alpha]`` (or ``[h, alpha, beta]`` with ``hinge``) in the STRIPTH conventions; rows
    are the conjugate forces per unit dynamic pressure times ``width`` (units as
    :func:`dynresp_py.aero.theodorsen.strip_q`). ``A0[i, j] = -width (4/M) int F z_i z_j' dx``,
    ``A1[i, j] = -width (4/M) (1/b) int F z_i z_j dx`` over the chord ``-b < x < b``, with ``z_j``
    the upward displacement of the mean line per unit DOF j.
    """
    breaks = [-b, b]
    if hinge is not None:
        breaks.append(hinge * b)
    if thickness is not None and order == 3:
        breaks += list(-b + 2.0 * b * thickness.u)
    xs = np.unique(np.clip(np.array(breaks, dtype=float), -b, b))
    gp = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    nd = 3 if hinge is not None else 2
    A0 = np.zeros((nd, nd))
    A1 = np.zeros((nd, nd))
    slopes = thickness.slopes(0.0) if (thickness is not None and order == 3) else None
    for x0, x1 in zip(xs[:-1], xs[1:], strict=True):
        if x1 - x0 <= 1e-14 * b:
            continue
        xm = 0.5 * (x0 + x1)
        if slopes is not None:
            u = (xm + b) / (2.0 * b)
            piece = min(max(int(np.searchsorted(thickness.u, u)) - 1, 0), slopes.size - 1)  # type: ignore[union-attr]
            F = float(pressure_factor(slopes[piece], mach, order, machcorr, gamma))
        else:
            F = float(pressure_factor(0.0, mach, order, machcorr, gamma))
        for g in gp:
            x = xm + 0.5 * (x1 - x0) * g
            wgt = 0.5 * (x1 - x0) * F
            z = [-1.0, -(x - a * b)]
            zp = [0.0, -1.0]
            if hinge is not None:
                on = x > hinge * b
                z.append(-(x - hinge * b) if on else 0.0)
                zp.append(-1.0 if on else 0.0)
            zz, zd = np.array(z), np.array(zp)
            A0 += wgt * np.outer(zz, zd)
            A1 += wgt * np.outer(zz, zz) / b
    scale = -width * 4.0 / mach
    return scale * A0, scale * A1


# --- the AeroModel ----------------------------------------------------------------------------


class PistonAero:
    """``Q(ik) = Q0 + i k Q1``: piston-theory generalized aerodynamic forces, exact at every k.

    ``q0``, ``q1`` (n, n) real; ``source`` a short description; ``warnings`` messages for the
    run summary.
    """

    k_max: float | None = None

    def __init__(self, q0: np.ndarray, q1: np.ndarray, source: str, warnings: list[str] | None = None) -> None:
        self.q0 = np.asarray(q0, dtype=float)
        self.q1 = np.asarray(q1, dtype=float)
        if self.q0.shape != self.q1.shape or self.q0.ndim != 2 or self.q0.shape[0] != self.q0.shape[1]:
            raise ValueError("Q0 and Q1 must be square matrices of one size")
        self.n = int(self.q0.shape[0])
        self.source = source
        self.warnings: list[str] = list(warnings or [])

    def cache_key(self) -> str:
        """A hash of Q0 and Q1 (for reusing linear-block solutions)."""
        h = hashlib.sha1(self.source.encode())
        h.update(np.ascontiguousarray(self.q0).tobytes())
        h.update(np.ascontiguousarray(self.q1).tobytes())
        return "piston:" + h.hexdigest()

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        """``Q(ik)`` at the deck's reduced frequencies ``k`` (nk,), complex (nk, n, n)."""
        kk = as_k_array(k)
        return self.q0[None].astype(complex) + 1j * kk[:, None, None] * self.q1[None]


# --- cards -> model ---------------------------------------------------------------------------


def _settings(deck: Any) -> tuple[Any, float, int, bool, float]:
    """(PISTON card, Mach, order, machcorr, gamma) with the Mach checked (> 1)."""
    pc = deck.one("PISTON")
    ac = deck.one("AERO")
    if ac is None:
        raise pc.error(None, "PISTON needs an AERO card (its MACH > 1 and REFC)")
    mach = ac["MACH"]
    if mach is None or mach <= 1.0:
        raise ac.error("MACH", f"piston theory (PISTON card) needs a supersonic Mach number, AERO MACH > 1 "
                               f"(got {mach if mach is not None else 0:g})")
    return pc, float(mach), int(pc["ORDER"]), pc["MACHCORR"] == "YES", float(pc["GAMMA"])


def _aefact(deck: Any, card: Any, fname: str) -> np.ndarray:
    af = deck.find("AEFACT", card[fname])
    if af is None:
        raise card.error(fname, f"AEFACT {card[fname]} does not exist")
    return np.array([g["D"] for g in af.groups()], dtype=float)


def thickness_from_card(deck: Any, card: Any) -> Thickness:
    """The :class:`Thickness` of a PTHICK card (stations and half-thickness in percent chord)."""
    u = _aefact(deck, card, "XID")
    if u.size < 2 or abs(u[0]) > 1e-9 or abs(u[-1] - 100.0) > 1e-9 or np.any(np.diff(u) <= 0):
        raise card.error("XID", f"the chordwise stations (AEFACT {card['XID']}) must run from 0.0 to 100.0 "
                                "percent chord, increasing")
    out = []
    for fname in ("THR", "THT"):
        if card[fname] is None:
            out.append(out[0])
            continue
        t = _aefact(deck, card, fname)
        if t.size != u.size:
            raise card.error(fname, f"AEFACT {card[fname]} has {t.size} half-thicknesses for {u.size} "
                                    f"stations (AEFACT {card['XID']})")
        if np.any(t < 0):
            raise card.error(fname, f"AEFACT {card[fname]}: a half-thickness is negative")
        out.append(t)
    return Thickness(u / 100.0, out[0] / 100.0, out[1] / 100.0)


def _thicknesses(deck: Any, kind: str, known: set[int], order: int, warns: list[str]) -> dict[int, Thickness]:
    out: dict[int, Thickness] = {}
    for c in deck.all("PTHICK"):
        if c["KIND"] != kind:
            continue
        if c["ID"] not in known:
            raise c.error("ID", f"{kind} {c['ID']} does not exist")
        t = thickness_from_card(deck, c)
        if order == 1:
            msg = "PTHICK thickness is ignored by first-order piston theory (PISTON ORDER 1)"
            if msg not in warns:
                warns.append(msg)
            continue
        out[c["ID"]] = t
    return out


def _check_slopes(th: dict[int, Thickness], mach: float, kind: str, warns: list[str]) -> None:
    for ident, t in th.items():
        smax = max(float(np.max(np.abs(t.slopes(e)))) for e in (0.0, 1.0))
        if mach * smax > THICKNESS_LIMIT:
            warns.append(f"{kind} {ident}: the thickness slope reaches M |t'| = {mach * smax:.2f} > "
                         f"{THICKNESS_LIMIT:g}: the third-order piston series departs from the isentropic "
                         "pressure by more than a few percent there")


def _common_warnings(mach: float) -> list[str]:
    if mach < POOR_BELOW_MACH:
        return [f"piston theory at Mach {mach:g}: it is poor below about M = {POOR_BELOW_MACH:g} (it needs "
                "M^2 >> 1, or (M k)^2 >> 1); compare with a supersonic panel method"]
    return []


def frequency_parameter(k: np.ndarray | float, mach: float) -> np.ndarray:
    """Linear supersonic theory's frequency parameter ``k M^2 / (M^2 - 1)`` (Garrick and Rubinow's
    ``omega-bar``, semichord based: ``k = omega REFC / (2 V)``); dimensionless, M > 1."""
    return np.asarray(k, dtype=float) * mach * mach / (mach * mach - 1.0)


def machcorr_warnings(structure: Any, deck: Any, mach: float, machcorr: bool) -> list[str]:
    """With the Mach correction, a warning naming the modes whose reduced frequency at AERO V puts
    ``k M^2 / (M^2 - 1)`` above :data:`MACHCORR_OMEGA_LIMIT` (the modes' uncoupled frequencies
    ``sqrt(eig(GK, GM))``; AERO V is the lowest airspeed of a flutter sweep, so the largest k)."""
    ac = deck.one("AERO")
    if not machcorr or ac is None or not ac["V"] or not ac["REFC"] or getattr(structure, "GM", None) is None:
        return []
    from scipy.linalg import eigh

    lam = eigh(np.asarray(structure.GK, dtype=float), np.asarray(structure.GM, dtype=float), eigvals_only=True)
    f = np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi)
    k = 2.0 * np.pi * f * float(ac["REFC"]) / (2.0 * float(ac["V"]))
    om = frequency_parameter(k, mach)
    bad = np.flatnonzero(om > MACHCORR_OMEGA_LIMIT)
    if bad.size == 0:
        return []
    return [f"PISTON MACHCORR YES: the Mach correction M / sqrt(M^2 - 1) is a low-frequency result; at AERO V = "
            f"{float(ac['V']):g} the in-vacuo modes from {f[bad[0]]:.4g} Hz reach k M^2 / (M^2 - 1) = "
            f"{om[bad[-1]]:.2f} > {MACHCORR_OMEGA_LIMIT:g}, where linear theory tends back to uncorrected piston "
            "theory (MACHCORR NO is then the better choice)"]


def uses(deck: Any, kind: str) -> bool:
    """True when the deck's PISTON card applies to ``kind`` (``CAERO1`` or ``STRIPTH``)."""
    pc = deck.one("PISTON")
    return pc is not None and pc["ON"] in ("ALL", kind)


def box_aero_from_deck(deck: Any, structure: Any) -> PistonAero:
    """Piston theory on the deck's CAERO1 boxes (boxes and splines of the doublet-lattice chain)."""
    from .dlm import box_geometry
    from .dlm_aero import problem_from_deck, surfaces_from_deck

    pc, mach, order, corr, gamma = _settings(deck)
    problem, dlm_warns = problem_from_deck(deck, structure)
    warns = [w for w in dlm_warns if "have no spline" in w]
    warns = [w.replace("doublet-lattice boxes", "piston-theory boxes") for w in warns]
    warns += _common_warnings(mach) + machcorr_warnings(structure, deck, mach, corr)
    surfaces = surfaces_from_deck(deck)
    th = _thicknesses(deck, "CAERO1", {s.eid for _, s in surfaces}, order, warns)
    _check_slopes(th, mach, "CAERO1", warns)
    factor = []
    for _, s in surfaces:
        t = th.get(s.eid)
        for j in range(s.nspan):
            eta = 0.5 * (s.span[j] + s.span[j + 1])
            for i in range(s.nchord):
                if t is None:
                    factor.append(float(pressure_factor(0.0, mach, order, corr, gamma)))
                else:
                    factor.append(t.mean_factor(s.chord[i], s.chord[i + 1], eta, mach, order, corr, gamma))
    geom = box_geometry(problem.boxes)
    q0, q1 = box_matrices(problem.h_load, problem.h_ctrl, geom["A"], geom["l"], np.array(factor), mach,
                          problem.refc)
    src = f"(piston theory order {order}{', Mach-corrected' if corr else ''}, Mach {mach:g}, " \
          f"{problem.boxes.n} boxes)"
    return PistonAero(q0, q1, src, warns)


def strip_aero_from_deck(deck: Any, structure: Any) -> PistonAero:
    """Piston theory on the deck's STRIPTH strips (``structure.row`` gives the PHI rows)."""
    pc, mach, order, corr, gamma = _settings(deck)
    ac = deck.one("AERO")
    refc = float(ac["REFC"])
    cards = deck.all("STRIPTH")
    warns = _common_warnings(mach) + machcorr_warnings(structure, deck, mach, corr)
    th = _thicknesses(deck, "STRIPTH", {c["SID"] for c in cards}, order, warns)
    _check_slopes(th, mach, "STRIPTH", warns)
    n = structure.n
    q0 = np.zeros((n, n))
    q1 = np.zeros((n, n))
    for c in cards:
        dofs = [(c["GH"], c["CH"], "GH"), (c["GA"], c["CA"], "GA")]
        hinge = None
        if c.get("GB") is not None:
            dofs.append((c["GB"], c["CB"], "GB"))
            hinge = float(c["HINGE"])
        P = np.vstack([structure.row(g, comp, c, fn) for g, comp, fn in dofs])
        b = float(c["B"])
        a0, a1 = strip_matrices(b, float(c["A"]), float(c["WIDTH"]), mach, hinge, order, corr, gamma,
                                th.get(c["SID"]))
        q0 += P.T @ a0 @ P
        q1 += P.T @ a1 @ P * (2.0 * b / refc)
    src = f"(piston-theory strips order {order}{', Mach-corrected' if corr else ''}, Mach {mach:g})"
    return PistonAero(q0, q1, src, warns)


def refuse_supersonic_dlm(deck: Any) -> None:
    """A DeckError when the doublet lattice would run at Mach >= 1 (naming AERO MACH or the MKAERO1
    Mach it would use); the message points to the PISTON card."""
    hint = "the doublet-lattice method is subsonic; add a PISTON card for supersonic piston theory"
    ac = deck.one("AERO")
    want = ac["MACH"] if ac is not None else None
    if want is not None and want >= 1.0:
        raise ac.error("MACH", f"AERO MACH = {want:g} with CAERO1 panels: {hint}")
    machs = [(c, f"M{i}", c[f"M{i}"]) for c in deck.all("MKAERO1") for i in range(1, 9)
             if c[f"M{i}"] is not None]
    listed = want is not None and any(abs(m - want) <= 1e-9 for _, _, m in machs)
    distinct = {m for _, _, m in machs}
    if not listed and len(distinct) == 1:
        c, f, m = machs[0]
        if m >= 1.0:
            raise c.error(f, f"MKAERO1 Mach {m:g} would be used by the doublet lattice: {hint}")


__all__ = [
    "PistonAero", "Thickness", "box_aero_from_deck", "box_matrices", "frequency_parameter", "linear_factor",
    "machcorr_warnings",
    "pressure_factor", "refuse_supersonic_dlm", "strip_aero_from_deck", "strip_matrices",
    "thickness_from_card", "uses",
]
