"""Typed access to the fields of a :class:`~dynresp_py.deck.parser.RawCard` (Nastran positions).

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

from typing import Any

from ..deck.parser import RawCard
from ..deck.values import parse_int, parse_real
from ..errors import DeckError


class F:
    """Field reader for one raw card: ``F(card).int(3)`` is card field 3 as an integer."""

    def __init__(self, card: RawCard) -> None:
        self.card = card

    def text(self, pos: int) -> str | None:
        i = pos - 2
        return self.card.fields[i] if 0 <= i < len(self.card.fields) else None

    def line(self, pos: int) -> int:
        i = pos - 2
        return self.card.field_lines[i] if 0 <= i < len(self.card.field_lines) else self.card.line

    def error(self, pos: int | None, message: str) -> DeckError:
        return DeckError(message, file=self.card.file, line=self.line(pos) if pos else self.card.line,
                         card=self.card.name, field=f"field {pos}" if pos else None)

    def int(self, pos: int, default: Any = ...) -> Any:
        t = self.text(pos)
        if t is None:
            if default is ...:
                raise self.error(pos, "required integer is blank")
            return default
        try:
            return parse_int(t)
        except ValueError as e:
            raise self.error(pos, f"expected an integer, got {t!r} ({e})") from None

    def real(self, pos: int, default: Any = ...) -> Any:
        t = self.text(pos)
        if t is None:
            if default is ...:
                raise self.error(pos, "required real number is blank")
            return default
        try:
            return parse_real(t)
        except ValueError as e:
            raise self.error(pos, f"expected a real number, got {t!r} ({e})") from None

    def word(self, pos: int, default: str | None = None) -> str | None:
        t = self.text(pos)
        return default if t is None else t.strip().upper()

    def n(self) -> int:
        """Highest field position present."""
        return len(self.card.fields) + 1

    def filled(self, pos: int) -> list[tuple[int, str]]:
        """``(position, text)`` of the non-blank fields from ``pos`` on (continuation markers
        already removed)."""
        return [(p, t) for p in range(pos, self.n() + 1) if (t := self.text(p)) is not None]

    def reals_from(self, pos: int) -> list[float]:
        """The non-blank fields from ``pos`` on, as reals."""
        return [self.real(p) for p, _ in self.filled(pos)]

    def ints_thru(self, pos: int) -> list[int]:
        """A SET1-style list from ``pos``: ids and ``A THRU B`` ranges."""
        out: list[int] = []
        p = pos
        last = self.n()
        while p <= last:
            t = self.text(p)
            if t is None:
                p += 1
                continue
            if t.strip().upper() == "THRU":
                if not out or p + 1 > last:
                    raise self.error(p, "THRU must stand between two ids")
                b = self.int(p + 1)
                if b < out[-1]:
                    raise self.error(p + 1, f"{out[-1]} THRU {b}: the second id must not be smaller")
                out.extend(range(out[-1] + 1, b + 1))
                p += 2
                continue
            out.append(self.int(p))
            p += 1
        return out
