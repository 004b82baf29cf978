"""Flutter of a deck: the FLUTTER and FLFACT cards to :func:`~.analysis.flutter_analysis`.

The only part of the flutter package that reads decks and builds models.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...errors import DeckError
from .analysis import flutter_analysis
from .klist import klist_analysis
from .pknl import pknl_analysis
from .result import FlutterResult


def flfact_values(card: Any) -> np.ndarray:
    """The values of an FLFACT card: ``F1 F2 ...`` or ``F1 THRU FN N`` (N evenly spaced)."""
    from ...deck.cards_flutter import expand_flfact

    vals = [card.values.get(f"F{j}") for j in range(1, card.ngroups + 1)]
    try:
        return np.asarray(expand_flfact(vals), dtype=float)
    except ValueError as e:
        raise card.error(None, str(e)) from None


def flutter(deck_or_path: Any, overrides: Mapping[str, Any] | None = None, sid: int | None = None,
            method: str | None = None) -> FlutterResult:
    """Linear flutter analysis of a deck (FLUTTER card): ``dynresp_py.flutter("fin.dat")``.

    ``deck_or_path`` is a deck file path or a loaded Deck; ``overrides`` maps field
    addresses to values (``{"FLUTTER.1.METHOD": "G"}``). When the deck has several
    FLUTTER cards, ``sid`` selects one. ``method`` overrides the card's METHOD.
    The velocities are the FLFACT named by VELID; the density and REFC are AERO's.
    """
    from ...deck.deck import load_deck
    from ...model import build

    deck = load_deck(deck_or_path, overrides)
    cards = deck.all("FLUTTER")
    if not cards:
        raise DeckError("the deck has no FLUTTER card (FLUTTER SID METHOD VELID ...)", file=deck.path)
    if sid is None:
        if len(cards) > 1:
            ids = ", ".join(str(c["SID"]) for c in cards)
            raise DeckError(f"the deck has {len(cards)} FLUTTER cards (SID {ids}); choose one with --sid",
                            file=deck.path)
        fc = cards[0]
    else:
        fc = next((c for c in cards if c["SID"] == sid), None)
        if fc is None:
            ids = ", ".join(str(c["SID"]) for c in cards)
            raise DeckError(f"no FLUTTER card with SID {sid} (the deck has {ids})", file=deck.path)
    velid = fc["VELID"]
    ff = deck.find("FLFACT", velid)
    if ff is None:
        have = ", ".join(str(c["SID"]) for c in deck.all("FLFACT")) or "none"
        raise fc.error("VELID", f"no FLFACT with SID {velid} (the deck has {have})")
    velocities = flfact_values(ff)
    meth = (method or fc["METHOD"]).upper()
    klist = meth == "KE" or (meth == "K" and fc.get("LIST") == "K")
    if fc.get("LIST") == "K" and meth not in ("K", "KE"):
        raise fc.error("LIST", f"LIST K (reduced frequencies) is for METHOD K or KE, not {meth}")
    if np.any(velocities <= 0):
        raise ff.error(None, "reduced frequencies must be > 0" if klist else "airspeeds must be > 0")
    model = build(deck)
    if model.aero is None:
        raise DeckError("FLUTTER needs aerodynamics: a QHHFILE, QHH or STRIPTH card", file=deck.path)
    n = model.structure.n
    nvalue = fc.get("NVALUE")
    if nvalue is not None and nvalue > n:
        raise fc.error("NVALUE", f"NVALUE {nvalue} exceeds the number of modes ({n})")
    if klist:
        res = klist_analysis(model.structure, model.aero, model.refc, model.density, velocities, method=meth,
                             nvalue=nvalue)
        res.deck = os.fspath(deck.path)
        return res
    if meth == "PKNL":
        res = _pknl(deck, fc, model, velocities, nvalue)
        res.deck = os.fspath(deck.path)
        return res
    res = flutter_analysis(model.structure, model.aero, model.refc, model.density, velocities,
                           method=meth, nvalue=nvalue, eps=fc.get("EPS"))
    res.deck = os.fspath(deck.path)
    return res


def _list_of(deck: Any, fc: Any, field_name: str, what: str) -> np.ndarray:
    """The FLFACT named by the FLUTTER card's field (DENS or MACHID)."""
    sid = fc.get(field_name)
    ff = deck.find("FLFACT", sid)
    if ff is None:
        have = ", ".join(str(c["SID"]) for c in deck.all("FLFACT")) or "none"
        raise fc.error(field_name, f"no FLFACT with SID {sid} for the {what} (the deck has {have})")
    return flfact_values(ff)


def _pknl(deck: Any, fc: Any, model: Any, velocities: np.ndarray, nvalue: int | None) -> FlutterResult:
    """PKNL: the i-th airspeed with the i-th density ratio (to AERO's RHO, Nastran's RHOREF)."""
    if fc.get("DENS") is None:
        raise fc.error("DENS", "METHOD PKNL needs DENS: the FLFACT of density ratios to AERO's RHO, one per "
                               "airspeed")
    ratios = _list_of(deck, fc, "DENS", "density ratios")
    if ratios.size != velocities.size:
        raise fc.error("DENS", f"PKNL pairs the lists point by point: {ratios.size} density ratios for "
                               f"{velocities.size} airspeeds")
    if np.any(ratios <= 0):
        raise fc.error("DENS", "density ratios must be > 0")
    warn = []
    if fc.get("MACHID") is not None:
        mach = _list_of(deck, fc, "MACHID", "Mach numbers")
        if mach.size != velocities.size:
            raise fc.error("MACHID", f"{mach.size} Mach numbers for {velocities.size} airspeeds")
        if np.any(np.abs(mach - model.mach) > 1e-6):
            warn.append(f"PKNL Mach numbers {np.unique(mach)} differ from AERO's MACH {model.mach:g}: the "
                        "aerodynamics are those of AERO's MACH at every point")
    res = pknl_analysis(model.structure, model.aero, model.refc, ratios * model.density, velocities,
                        nvalue=nvalue, eps=fc.get("EPS"))
    res.warnings.extend(warn)
    return res
