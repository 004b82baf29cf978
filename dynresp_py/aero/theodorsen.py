"""Theodorsen's exact incompressible strip aerodynamics (the STRIPTH card).

Conventions (Theodorsen, NACA Report 496), per strip:

* semi-chord ``b``; the elastic axis lies ``a`` semi-chords aft of mid-chord; the
  trailing-edge flap is hinged ``c`` semi-chords aft of mid-chord (``-1 < c < 1``);
* degrees of freedom ``u = [h, alpha, beta]``: plunge ``h`` positive **down** (length),
  pitch ``alpha`` positive **nose-up** about the elastic axis (rad), flap ``beta``
  positive **trailing edge down** about the hinge (rad);
* forces ``F = [P, M_alpha, M_beta]`` conjugate to them: ``P`` the force positive down,
  ``M_alpha`` the moment about the elastic axis positive nose-up, ``M_beta`` the hinge
  moment positive trailing edge down, all multiplied by the strip's span ``WIDTH``;
* harmonic motion ``u e^{i omega t}``; the strip reduced frequency is
  ``k_s = omega b / V``; ``F = q Q_s(i k_s) u`` with ``q = rho V^2 / 2``, so ``Q_s`` has
  the units of ``WIDTH * b`` (h row/col scaled by 1/b as usual).

Theodorsen's function is ``C(k) = H1(k) / (H1(k) + i H0(k))`` with ``Hn`` the Hankel
functions of the second kind, ``C(0) = 1``.

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import j0, j1, y0, y1

from .base import as_k_array


def theodorsen_c(k: np.ndarray | float) -> np.ndarray:
    """Theodorsen's function ``C(k)`` at reduced frequencies ``k >= 0`` (array, complex).

    ``C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k))`` with the Hankel functions of the second kind
    of the real argument formed from the real Bessel functions, ``H_n^(2) = J_n - i Y_n`` (scipy's
    ``j0, j1, y0, y1``: the same values as ``scipy.special.hankel2`` to 1e-14, some 15x faster);
    ``C(0) = 1`` exactly (the limit); below ``k = 1e-12`` the limit is used (Y_n overflows there).
    """
    kk = as_k_array(k)
    out = np.ones(kk.shape, dtype=complex)
    m = kk > 1e-12
    if np.any(m):
        km = kk[m]
        h1 = j1(km) - 1j * y1(km)
        h0 = j0(km) - 1j * y0(km)
        out[m] = h1 / (h1 + 1j * h0)
    return out


@dataclass(frozen=True)
class FlapCoefficients:
    """Theodorsen's geometric coefficients T1..T14 for hinge ``c`` and elastic axis ``a``."""

    T1: float
    T2: float
    T3: float
    T4: float
    T5: float
    T6: float
    T7: float
    T8: float
    T9: float
    T10: float
    T11: float
    T12: float
    T13: float
    T14: float


def flap_coefficients(c: float, a: float) -> FlapCoefficients:
    """Theodorsen's T1..T14 (NACA Report 496) for a hinge ``c`` and elastic axis ``a`` (semi-chords)."""
    if not -1.0 <= c < 1.0:
        raise ValueError(f"hinge position must satisfy -1 <= c < 1, got {c}")
    s = np.sqrt(max(1.0 - c * c, 0.0))
    ac = float(np.arccos(c))
    T1 = -(2.0 + c * c) / 3.0 * s + c * ac
    T2 = c * (1.0 - c * c) - s * (1.0 + c * c) * ac + c * ac * ac
    T3 = -(1.0 / 8.0 + c * c) * ac * ac + 0.25 * c * s * ac * (7.0 + 2.0 * c * c) \
        - 1.0 / 8.0 * (1.0 - c * c) * (5.0 * c * c + 4.0)
    T4 = -ac + c * s
    T5 = -(1.0 - c * c) - ac * ac + 2.0 * c * s * ac
    T6 = T2
    T7 = -(1.0 / 8.0 + c * c) * ac + 1.0 / 8.0 * c * s * (7.0 + 2.0 * c * c)
    T8 = -1.0 / 3.0 * s * (2.0 * c * c + 1.0) + c * ac
    T9 = 0.5 * (1.0 / 3.0 * s ** 3 + a * T4)
    T10 = s + ac
    T11 = ac * (1.0 - 2.0 * c) + s * (2.0 - c)
    T12 = s * (2.0 + c) - ac * (2.0 * c + 1.0)
    T13 = 0.5 * (-T7 - (c - a) * T1)
    T14 = 1.0 / 16.0 + 0.5 * a * c
    return FlapCoefficients(T1, T2, T3, T4, T5, T6, T7, T8, T9, T10, T11, T12, T13, T14)


def _strip_q_2dof(ks: np.ndarray, b: np.ndarray, a: np.ndarray, width: np.ndarray,
                  C: np.ndarray) -> np.ndarray:
    """The [h, alpha] block for many strips at once: ``ks`` (S, nk), ``b, a, width`` (S, 1),
    ``C`` = C(ks); returns (S, nk, 2, 2). Harmonic motion with rho = 1, V = 1 (q = 1/2)."""
    pi = np.pi
    w = ks / b
    s = 1j * w          # d/dt
    s2 = -(w ** 2)      # d2/dt2
    out = np.empty(ks.shape + (2, 2), dtype=complex)
    qh = s                              # 3/4-chord downwash of a unit h and a unit alpha
    qa = 1.0 + b * (0.5 - a) * s
    cl = -2 * pi * b * C                # P (down) per unit downwash
    cm = 2 * pi * b ** 2 * (a + 0.5) * C
    out[..., 0, 0] = -b ** 2 * pi * s2 + cl * qh
    out[..., 0, 1] = -b ** 2 * (pi * s - pi * b * a * s2) + cl * qa
    out[..., 1, 0] = b ** 3 * a * pi * s2 + cm * qh
    out[..., 1, 1] = -b ** 2 * (pi * (0.5 - a) * b * s + pi * b ** 2 * (1.0 / 8.0 + a * a) * s2) + cm * qa
    return 2.0 * width[..., None, None] * out


def strip_q(ks: np.ndarray | float, b: float, a: float, width: float = 1.0,
            hinge: float | None = None) -> np.ndarray:
    """Theodorsen's section force matrix per unit dynamic pressure, ``Q_s(i k_s)``.

    ``ks`` are strip reduced frequencies ``omega b / V`` (>= 0). Returns complex
    ``(nk, 2, 2)`` for DOFs ``[h, alpha]`` or ``(nk, 3, 3)`` for ``[h, alpha, beta]`` when
    ``hinge`` (the flap hinge ``c``, semi-chords aft of mid-chord) is given. Row ``i``
    is the generalized force (``P`` down, ``M_alpha`` nose-up about the elastic axis,
    ``M_beta`` trailing edge down about the hinge) per unit ``q = rho V^2/2`` due to a unit
    amplitude of DOF ``j`` (``h`` down, ``alpha`` nose-up, ``beta`` trailing edge down),
    times ``width``.
    """
    kk = as_k_array(ks)
    if b <= 0:
        raise ValueError("semi-chord b must be > 0")
    C = theodorsen_c(kk)
    one = np.ones((1, 1))
    q2 = _strip_q_2dof(kk[None], b * one, a * one, width * one, C[None])[0]
    if hinge is None:
        return q2
    # the flap (Theodorsen's T-coefficients); rho = 1, V = 1: omega = k/b, d/dt = i omega, q = 1/2
    T = flap_coefficients(float(hinge), a)
    c = float(hinge)
    w = kk / b
    s = 1j * w
    s2 = -(w ** 2)
    V = 1.0
    pi = np.pi
    F = np.zeros((kk.size, 3, 3), dtype=complex)
    F[:, :2, :2] = q2 / (2.0 * width)
    # circulatory downwash weights (3/4 chord) of the flap: T10/pi V beta + b T11/(2 pi) betadot
    qb = T.T10 / pi * V + b * T.T11 / (2 * pi) * s
    qh = s
    qa = V + b * (0.5 - a) * s
    F[:, 0, 2] = -b ** 2 * (-V * T.T4 * s - T.T1 * b * s2) - 2 * pi * V * b * C * qb
    F[:, 1, 2] = -b ** 2 * ((T.T4 + T.T10) * V ** 2
                            + (T.T1 - T.T8 - (c - a) * T.T4 + 0.5 * T.T11) * V * b * s
                            - (T.T7 + (c - a) * T.T1) * b ** 2 * s2) \
        + 2 * pi * V * b ** 2 * (a + 0.5) * C * qb
    # M_beta (hinge moment, trailing edge down)
    ch = -V * b ** 2 * T.T12 * C
    F[:, 2, 0] = -b ** 2 * (-T.T1 * b * s2) + ch * qh
    F[:, 2, 1] = -b ** 2 * ((-2 * T.T9 - T.T1 + T.T4 * (a - 0.5)) * V * b * s + 2 * T.T13 * b ** 2 * s2) \
        + ch * qa
    F[:, 2, 2] = -b ** 2 * (1 / pi * V ** 2 * (T.T5 - T.T4 * T.T10)
                            - 1 / (2 * pi) * V * b * s * T.T4 * T.T11
                            - T.T3 / pi * b ** 2 * s2) + ch * qb
    return 2.0 * width * F


@dataclass(frozen=True)
class Strip:
    """One STRIPTH strip: geometry and its DOFs (``(grid, component)`` pairs).

    ``dofs`` lists the plunge, pitch and (optionally) flap DOFs in that order;
    ``hinge`` is None without a flap.
    """

    b: float
    a: float
    width: float
    dofs: tuple[tuple[int, int], ...]
    hinge: float | None = None
    sid: int | None = None


class StripAero:
    """Generalized aerodynamic forces of STRIPTH strips through the mode shapes.

    ``Q(ik) = sum_s Phi_s^T Q_s(i k 2 b_s / REFC) Phi_s`` with ``Phi_s`` the PHI rows
    (``(ndof_s, n)``) of strip ``s``'s DOFs, ``k = omega REFC / (2 V)`` the deck's
    reduced frequency and ``Q_s`` from :func:`strip_q`. Exact at every ``k``:
    ``k_max = None``.

    ``phi_rows`` is a list (one entry per strip) of ``(ndof_s, n)`` arrays.
    """

    k_max: float | None = None

    def __init__(self, strips: Sequence[Strip], phi_rows: Sequence[np.ndarray], refc: float) -> None:
        if len(strips) != len(phi_rows):
            raise ValueError("one PHI block per strip is needed")
        if not strips:
            raise ValueError("StripAero needs at least one strip")
        if refc <= 0:
            raise ValueError("REFC must be > 0")
        self.strips = list(strips)
        self.phi_rows = [np.atleast_2d(np.asarray(p, dtype=float)) for p in phi_rows]
        ns = {p.shape[1] for p in self.phi_rows}
        if len(ns) != 1:
            raise ValueError("PHI rows of the strips have different numbers of modes")
        self.n = ns.pop()
        for s, p in zip(self.strips, self.phi_rows, strict=True):
            if p.shape[0] != len(s.dofs):
                raise ValueError("a strip's PHI block must have one row per DOF")
        self.refc = float(refc)
        self.warnings: list[str] = []
        # Strips without a flap that share the section (b, a) share Q_s(k) up to their width, so
        # sum_s P_s^T Q_s P_s = sum_groups sum_ij q_ij(k) M_ij with M_ij = sum_s w_s phi_si phi_sj^T
        # (n x n, precomputed): the cost per k is that of a few n x n sums, whatever the number of strips.
        self._flap = [i for i, s in enumerate(self.strips) if s.hinge is not None]
        groups: dict[tuple[float, float], np.ndarray] = {}
        for st, P in zip(self.strips, self.phi_rows, strict=True):
            if st.hinge is not None:
                continue
            M = groups.setdefault((st.b, st.a), np.zeros((2, 2, self.n, self.n)))
            M += st.width * np.einsum("in,jm->ijnm", P, P)
        self._groups = [(b, a, M.reshape(4, self.n * self.n)) for (b, a), M in groups.items()]
        self._group_ba = (np.array([[g[0]] for g in self._groups]), np.array([[g[1]] for g in self._groups]))
        self._basis = (np.concatenate([M.reshape(4, self.n, self.n) for _, _, M in self._groups]).astype(complex)
                       if self._groups else np.zeros((0, self.n, self.n), dtype=complex))

    def _group_coefficients(self, kk: np.ndarray) -> np.ndarray:
        """Theodorsen's four [h, alpha] coefficients of every no-flap section at unit width (nk, 4 G),
        all sections in one evaluation (G x nk strip frequencies)."""
        if not self._groups:
            return np.zeros((kk.size, 0), dtype=complex)
        b, a = self._group_ba                                                   # (G, 1) each
        ks = kk[None, :] * (2.0 * b / self.refc)                                # (G, nk)
        q1 = _strip_q_2dof(ks, b, a, np.ones_like(b), theodorsen_c(ks.ravel()).reshape(ks.shape))
        return q1.transpose(1, 0, 2, 3).reshape(kk.size, 4 * len(self._groups))  # (nk, G, 2, 2): by section

    def q_terms(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Q(ik_f) = sum_j c[f, j] B[idx[f, j]]`` (see :func:`dynresp_py.aero.base.q_terms`): the
        sections' Theodorsen coefficients times their fixed modal matrices; flapped strips as one
        (nk, n, n) stack."""
        kk = as_k_array(k)
        c = self._group_coefficients(kk)
        idx = np.broadcast_to(np.arange(c.shape[1], dtype=np.int64), c.shape)
        B = self._basis
        if self._flap:
            flap = np.zeros((kk.size, self.n, self.n), dtype=complex)
            for i in self._flap:
                s, P = self.strips[i], self.phi_rows[i]
                flap += np.einsum("im,fij,jn->fmn", P, strip_q(kk * 2.0 * s.b / self.refc, s.b, s.a, s.width,
                                                               s.hinge), P)
            c = np.concatenate([c, np.ones((kk.size, 1), dtype=complex)], axis=1)
            idx = np.concatenate([idx, B.shape[0] + np.arange(kk.size, dtype=np.int64)[:, None]], axis=1)
            B = np.concatenate([B, flap])
        return c, np.ascontiguousarray(idx), B

    def cache_key(self) -> str:
        """A hash of the strips, their PHI rows and REFC (for reusing linear-block solutions)."""
        import hashlib

        h = hashlib.sha1(repr((self.refc, [(s.b, s.a, s.width, s.hinge) for s in self.strips])).encode())
        for p in self.phi_rows:
            h.update(np.ascontiguousarray(p).tobytes())
        return "strips:" + h.hexdigest()

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        """``Q(ik)`` at the deck's reduced frequencies ``k`` (nk,), complex (nk, n, n)."""
        kk = as_k_array(k)
        out = np.zeros((kk.size, self.n, self.n), dtype=complex)
        for b, a, M in self._groups:
            ks = kk[None, :] * (2.0 * b / self.refc)                            # (1, nk)
            q1 = _strip_q_2dof(ks, np.array([[b]]), np.array([[a]]), np.array([[1.0]]),
                               theodorsen_c(ks.ravel()).reshape(ks.shape))[0]   # (nk, 2, 2), unit width
            out += np.einsum("fi,ij->fj", q1.reshape(kk.size, 4), M).reshape(kk.size, self.n, self.n)  # no BLAS
        for i in self._flap:
            s, P = self.strips[i], self.phi_rows[i]
            qs = strip_q(kk * 2.0 * s.b / self.refc, s.b, s.a, s.width, s.hinge)
            out += np.einsum("im,fij,jn->fmn", P, qs, P)
        return out


def strip_aero_from_deck(deck: Any, structure: Any) -> StripAero | None:
    """The StripAero of a deck's STRIPTH cards, with REFC from the AERO card (None without strips)."""
    from ..errors import DeckError

    cards = deck.all("STRIPTH")
    if not cards:
        return None
    ac = deck.one("AERO")
    if ac is None:
        c = cards[0]
        raise DeckError("STRIPTH needs an AERO card (REFC defines the reduced frequency)", file=c.file,
                        line=c.line, card="STRIPTH")
    return strips_from_deck(deck, structure, float(ac["REFC"]))


def strips_from_deck(deck: Any, structure: Any, refc: float) -> StripAero | None:
    """The StripAero of a deck's STRIPTH cards (None when there are none).

    ``structure.row(g, c, card, field)`` gives a DOF's PHI row (a DeckError located at
    the card when the DOF has none). ``refc`` is the reference chord of the deck's k.
    """
    cards = deck.all("STRIPTH")
    if not cards:
        return None
    strips: list[Strip] = []
    rows: list[np.ndarray] = []
    for c in cards:
        dofs = [(c["GH"], c["CH"]), (c["GA"], c["CA"])]
        fnames = ["GH", "GA"]
        hinge = None
        if c.get("GB") is not None:
            dofs.append((c["GB"], c["CB"]))
            fnames.append("GB")
            hinge = float(c["HINGE"])
        prow = [structure.row(g, comp, c, fn) for (g, comp), fn in zip(dofs, fnames, strict=True)]
        strips.append(Strip(float(c["B"]), float(c["A"]), float(c["WIDTH"]), tuple(dofs), hinge, c["SID"]))
        rows.append(np.vstack(prow))
    # one StripAero per distinct set of strips in a process (a study builds the same one per run)
    key = (float(refc), tuple(strips), tuple(r.tobytes() for r in rows), tuple(r.shape for r in rows))
    aero = _STRIP_CACHE.get(key)
    if aero is None:
        if len(_STRIP_CACHE) > 8:
            _STRIP_CACHE.clear()
        aero = _STRIP_CACHE[key] = StripAero(strips, rows, refc)
    return aero


_STRIP_CACHE: dict[tuple, StripAero] = {}
