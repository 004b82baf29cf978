"""Numbers in deck fields: integers and reals with the Nastran shorthand.

The number syntax is defined once, by the ``INT`` and ``REAL`` terminals of
``deck/grammar.lark``; this module compiles those terminals into regular
expressions (so the functions here are fast: one ``re.fullmatch`` and one
``int``/``float`` per field).

Reals: a mantissa with a decimal point and an optional exponent written ``E``/``D``
(either case) or as a bare sign, or an integer text with an optional ``E``/``D``
exponent::

    1.5-3 = 1.5e-3    2.+4 = 2e4    1.D3 = 1e3    1.5E-3    .5    -.5-2 = -5e-3    7 = 7.0

A bare-sign exponent needs the decimal point (``1-3`` is not a real). Blanks around
the text are ignored; ``nan``, ``inf``, ``1_000`` and the like are rejected.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

import math
import re

from .parser import terminal_regexp

_INT_RE = re.compile(terminal_regexp("INT"))
_REAL_RE = re.compile(terminal_regexp("REAL"))
# Splits a matched real into mantissa and exponent (the exponent letter or bare sign).
_SPLIT_RE = re.compile(r"([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))(?:[EeDd]?([+-]?[0-9]+))?")


def looks_like_int(text: str) -> bool:
    """True when ``text`` (blanks around ignored) is an integer field."""
    return _INT_RE.fullmatch(text.strip()) is not None


def looks_like_real(text: str) -> bool:
    """True when ``text`` is a real field (integer texts are reals too: ``7`` is 7.0)."""
    return _REAL_RE.fullmatch(text.strip()) is not None


def parse_int(text: str) -> int:
    """The integer in ``text``; ValueError("not an integer") otherwise (``1.0`` is not an integer)."""
    t = text.strip()
    if _INT_RE.fullmatch(t) is None:
        raise ValueError("blank field" if not t else "not an integer")
    return int(t)


def parse_real(text: str) -> float:
    """The real in ``text``, Nastran shorthand accepted; ValueError("not a real number") otherwise."""
    t = text.strip()
    if _REAL_RE.fullmatch(t) is None:
        raise ValueError("blank field" if not t else "not a real number")
    m = _SPLIT_RE.fullmatch(t)
    if m is None:  # pragma: no cover - the two expressions accept the same texts (tested)
        raise ValueError("not a real number")
    mant, exp = m.group(1), m.group(2)
    value = float(mant) if exp is None else float(f"{mant}e{exp}")
    if math.isinf(value):
        raise ValueError("real number out of range")
    return value
