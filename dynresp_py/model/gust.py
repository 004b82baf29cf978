"""The GUST input: the gust velocity history at x = 0 and the gust column of the deck's aerodynamics.

The generalized force of the gust is ``F(omega) = q Q_hg(ik) w_g(omega) / V`` (see
:mod:`dynresp_py.aero.gust`); the IOM adds ``A(i omega)^-1 F(omega)`` to the response to the
DFORCE cards (``dynresp_py.solvers.gust``).

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..deck.deck import Card, Deck
from ..errors import DeckError


@dataclass
class GustInput:
    """The sum of the deck's GUST cards: ``samples`` w_g(t_n) at x = 0 (velocity units, up) and the
    gust column model ``aero`` (``aero.column(k) -> (nk, n)``)."""

    samples: np.ndarray
    aero: Any


def gust_samples(c: Card, t: np.ndarray, v: float) -> np.ndarray:
    """w_g(t_n) at x = 0 of one GUST card (see its declaration); ``v`` the airspeed."""
    from ..aero.gust import dryden_psd, von_karman_psd
    from .random_signal import gaussian_from_psd

    typ, wg, lg, t1, t2 = c["TYPE"], c["WG"], c["LG"], c["T1"], c["T2"]
    if typ == "ONECOS":
        s = v * (t - t1) / lg
        return np.where((s >= 0) & (s <= 1.0), 0.5 * wg * (1.0 - np.cos(2.0 * np.pi * s)), 0.0)
    if t2 <= 0:
        raise c.error("T2", f"{typ} turbulence needs a duration T2 > 0, got {t2:g}")
    inside = np.nonzero((t >= t1) & (t <= t1 + t2))[0]
    if inside.size < 16:
        raise c.error("T2", f"the turbulence covers only {inside.size} samples of the window; make T2 longer")
    dt = float(t[1] - t[0])
    m = inside.size
    f = np.arange(m // 2 + 1) / (m * dt)
    psd = (dryden_psd if typ == "DRYDEN" else von_karman_psd)(f, abs(wg), lg, v)
    out = np.zeros(t.shape)
    out[inside] = gaussian_from_psd(m, dt, psd=psd, seed=c["SEED"])
    return out


def gust_column_from_deck(deck: Deck, st: Any, card: Card) -> Any:
    """The gust column of the deck's aerodynamic parts (QHHFILE ``qhg``, STRIPTH, CAERO1), summed."""
    from ..aero import gust as G

    parts: list[Any] = []
    qf = deck.one("QHHFILE")
    if qf is not None:
        parts.append(_qhg_from_file(qf, st.n))
    elif deck.all("QHH"):
        raise card.error(None, "a gust needs the gust column of the Q table: give the table in a QHHFILE with a "
                               "'qhg' dataset (QHH cards have none)")
    if deck.all("STRIPTH"):
        from ..aero.theodorsen import strip_aero_from_deck

        sa = strip_aero_from_deck(deck, st)
        xs = {c["SID"]: c["X"] for c in deck.all("STRIPTH")}
        parts.append(G.StripGust(sa.strips, sa.phi_rows, [xs[s.sid] for s in sa.strips], sa.refc))
    if deck.all("CAERO1"):
        parts.append(G.dlm_gust_from_deck(deck, st))
    if not parts:
        raise card.error(None, "a gust acts through the aerodynamics, and the deck has none (QHHFILE, STRIPTH "
                               "or CAERO1)")
    return parts[0] if len(parts) == 1 else G.GustSum(parts)


def _qhg_from_file(c: Card, n: int) -> Any:
    import h5py

    from ..aero.gust import TableGust

    path = c.path("PATH")
    try:
        with h5py.File(path, "r") as f:
            if "qhg" not in f:
                raise c.error("PATH", f"{path!r} has no 'qhg' dataset (the gust column, (nk, n) complex), which "
                                      "a GUST needs")
            k = np.asarray(f["k"][()], dtype=float).ravel()
            q = np.asarray(f["qhg"][()])
    except OSError as e:
        raise c.error("PATH", f"cannot read {path!r} as HDF5 ({e})") from None
    if q.shape != (k.size, n):
        raise c.error("PATH", f"qhg in {path!r} has shape {q.shape}; expected ({k.size}, {n}) for {n} modes")
    if not np.all(np.isfinite(q)):
        raise c.error("PATH", f"qhg in {path!r} holds NaN or Inf")
    return TableGust(k, q.astype(complex), os.path.basename(path))


def build_gust(deck: Deck, st: Any, t: np.ndarray | None, v: float) -> GustInput | None:
    """The GUST input of a deck (None without GUST cards or without a time window)."""
    cards = deck.all("GUST")
    if not cards or t is None:
        return None
    if v <= 0:
        raise DeckError("GUST needs an AERO card with the airspeed V", file=cards[0].file, line=cards[0].line,
                        card="GUST")
    w = np.zeros(t.shape)
    for c in cards:
        w += gust_samples(c, t, v)
    return GustInput(w, gust_column_from_deck(deck, st, cards[0]))
