"""Card declarations: each card of the deck language is declared once, here-style.

A :class:`CardSpec` lists the card's fields (name, type, default, one line of
meaning) in Nastran field order. The parser, the validation, ``--set`` addressing
and the generated card reference (``docs/cards.md``) all read these declarations.

Field positions follow Nastran: field 1 is the card name, data fields are 2-9 on
the first line and 10-17, 18-25, ... on continuation lines. A field declared with
``pos`` sits at that card field; otherwise it follows the previous field. A
:class:`Repeat` describes a repeated tail group (``K1 F1 K2 F2 ...``); its fields
are addressed with a 1-based index suffix (``SLIDER.HYS.K2``).

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

REQUIRED: Any = object()
"""Sentinel default: the field must be given."""


@dataclass(frozen=True)
class Field:
    """One field of a card.

    ``type`` is one of ``int``, ``real``, ``name`` (a signal or identifier name,
    upper-cased), ``str`` (kept as written, e.g. a file path or a USERFUN target),
    ``choice`` (one of ``choices``, upper-cased) or ``any`` (int, real or name, as
    it parses). ``check`` is an optional validator ``value -> str | None`` that
    returns an error text ("must be > 0") or None.
    """

    name: str
    type: str
    default: Any = REQUIRED
    doc: str = ""
    choices: tuple[str, ...] = ()
    check: Callable[[Any], str | None] | None = None
    pos: int | None = None


@dataclass(frozen=True)
class Repeat:
    """A repeated group of fields at the tail of a card.

    ``fields`` are the members of one group, named without their index (``K``,
    ``F``); group j (1-based) has fields ``K{j}``, ``F{j}``. ``min_groups`` is the
    least number of groups. ``end`` is a terminator word (``ENDT`` for TABLED1)
    that closes the list. ``pos`` is the card field where the first group starts
    (default: right after the fixed fields).
    """

    fields: tuple[Field, ...]
    min_groups: int = 0
    end: str | None = None
    pos: int | None = None


@dataclass(frozen=True)
class CardSpec:
    """The declaration of one card.

    ``key`` names the fields that identify a card among the cards of its name:
    ``("SID",)`` for an identifier card (addressed ``CARD.ID.FIELD``), a tuple of
    several fields for an entry card (PHI: ``("G", "C")``; not addressable by ID),
    ``()`` for a card that may appear only once (addressed ``CARD.FIELD``) when
    ``unique`` is True, or that may repeat without identity otherwise.
    ``linear_block`` is False for a card whose fields change only the excitation, the
    nonlinear block, the outputs or the flutter settings (never the structure, aero, airspeed,
    window or the sensor and actuator DOFs): a study overriding only such cards keeps its
    linear block.
    ``post`` is an optional hook ``(values, card) -> values`` run after typing, for
    layouts no declaration can say (FLFACT's ``V1 THRU VN N``).
    """

    name: str
    doc: str
    fields: tuple[Field, ...] = ()
    repeat: Repeat | None = None
    key: tuple[str, ...] = ()
    unique: bool = False
    group: str = "misc"
    linear_block: bool = True
    post: Callable[[dict[str, Any], Any], dict[str, Any]] | None = None
    example: str = ""

    @property
    def is_identifier_card(self) -> bool:
        """True when the card has a single identifier field (addressed CARD.ID.FIELD)."""
        return len(self.key) == 1

    def field_positions(self) -> list[tuple[int, Field]]:
        """The fixed fields with their Nastran card-field positions (2, 3, ...)."""
        out = []
        pos = 2
        for f in self.fields:
            if f.pos is not None:
                pos = f.pos
            out.append((pos, f))
            pos += 1
        return out

    def repeat_start(self) -> int:
        """The card field where the first repeated group starts."""
        if self.repeat is None:
            raise ValueError(f"{self.name} has no repeated group")
        if self.repeat.pos is not None:
            return self.repeat.pos
        fp = self.field_positions()
        return (fp[-1][0] + 1) if fp else 2


@dataclass
class Registry:
    """All declared cards, by upper-case name."""

    cards: dict[str, CardSpec] = field(default_factory=dict)

    def declare(self, spec: CardSpec) -> CardSpec:
        """Register one card declaration (a name may be declared only once)."""
        if spec.name in self.cards:
            raise ValueError(f"card {spec.name} declared twice")
        self.cards[spec.name] = spec
        return spec

    def get(self, name: str) -> CardSpec | None:
        """The declaration of card ``name`` (any case), or None when no such card is declared."""
        return self.cards.get(name.upper())


REGISTRY = Registry()


def declare(spec: CardSpec) -> CardSpec:
    """Declare a card in the global registry (used by the ``cards_*`` modules)."""
    return REGISTRY.declare(spec)


# --- small validators -------------------------------------------------------
# Each returns None for a valid value, else a short reason ("must be > 0").

_SIGNAL_NAME_RE = re.compile(r"[A-Z][A-Z0-9_]{0,7}")


def positive(v: Any) -> str | None:
    """Validator: the value must be > 0."""
    return None if v > 0 else "must be > 0"


def nonnegative(v: Any) -> str | None:
    """Validator: the value must be >= 0."""
    return None if v >= 0 else "must be >= 0"


def component(v: Any) -> str | None:
    """Validator: a DOF component 1-6 (1-3 translations, 4-6 rotations)."""
    return None if 1 <= v <= 6 else "must be a component 1-6"


def signal_name(v: Any) -> str | None:
    """Validator: a signal name of 1-8 upper-case letters, digits or _, starting with a letter."""
    if _SIGNAL_NAME_RE.fullmatch(str(v)):
        return None
    return "must be a signal name of 1-8 letters, digits or _, starting with a letter"


def id_field(name: str, doc: str) -> Field:
    """A required positive integer field (an identifier, a grid point id, a mode number)."""
    return Field(name, "int", doc=doc, check=positive)
