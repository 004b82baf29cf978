"""Typed cards and decks: RawCards from the parser checked against the declarations.

``load_deck(path, overrides)`` parses a deck file, types every field by its card
declaration (``cards_*.py``), checks keys and uniqueness, and applies ``--set``
style overrides (``CARD.FIELD`` or ``CARD.ID.FIELD``). Every problem is a
:class:`~dynresp_py.errors.DeckError` that names the file, line, card and field.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import math
import os
import re
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import DeckError
from ..fileio import file_digest
from . import cards as _cards  # noqa: F401  (registers every declaration)
from .parser import RawCard, parse_file, parse_text
from .spec import REGISTRY, REQUIRED, CardSpec, Field
from .values import parse_int, parse_real

_INDEXED = re.compile(r"^([A-Z]+?)(\d+)$")


@dataclass
class Card:
    """One typed card: ``values`` by upper-case field name (repeated fields indexed, ``K1``, ``F1``)."""

    spec: CardSpec
    values: dict[str, Any]
    file: str
    line: int
    directory: str
    lines: dict[str, int] = field(default_factory=dict)
    positions: dict[str, int] = field(default_factory=dict)
    ngroups: int = 0
    files: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The card name (upper case)."""
        return self.spec.name

    def get(self, name: str, default: Any = None) -> Any:
        """The value of field ``name`` (None/``default`` when absent)."""
        v = self.values.get(name.upper(), None)
        return default if v is None else v

    def __getitem__(self, name: str) -> Any:
        """The value of declared field ``name`` (every declared field is present after typing)."""
        return self.values[name.upper()]

    def column(self, member: str) -> list[Any]:
        """The values of one member of the repeated group, in order (``card.column("V")`` of a PHI row)."""
        return [self.values[f"{member}{j}"] for j in range(1, self.ngroups + 1)]

    def groups(self) -> list[dict[str, Any]]:
        """The repeated groups, each a dict keyed by the member names without index."""
        if self.spec.repeat is None:
            return []
        names = [f.name for f in self.spec.repeat.fields]
        return [{n: self.values.get(f"{n}{j}") for n in names} for j in range(1, self.ngroups + 1)]

    def line_of(self, name: str | None) -> int:
        """The line of field ``name`` (the card's first line when None or not given)."""
        if name is None:
            return self.line
        return self.lines.get(name.upper(), self.line)

    def field_label(self, name: str) -> str:
        """``field 5 (TYPE)``: the field's Nastran position and name, for messages."""
        pos = self.positions.get(name.upper())
        return f"field {pos} ({name.upper()})" if pos is not None else f"field {name.upper()}"

    @property
    def ident(self) -> Any:
        """The identifier (first key field) of an identifier card, else None."""
        return self.values.get(self.spec.key[0]) if self.spec.is_identifier_card else None

    @property
    def key_value(self) -> tuple[Any, ...]:
        """The values of the key fields (what identifies the card among the cards of its name)."""
        return tuple(self.values.get(k) for k in self.spec.key)

    def error(self, name: str | None, message: str) -> DeckError:
        """A DeckError located at this card (and field ``name`` when given)."""
        where = self.files.get(name.upper(), self.file) if name else self.file
        return DeckError(message, file=where, line=self.line_of(name), card=self.name,
                         field=self.field_label(name) if name else None)

    def path(self, name: str) -> str:
        """A path-valued field resolved against the folder of the file that holds the card."""
        p = os.path.expanduser(str(self.values[name.upper()]))
        return p if os.path.isabs(p) else os.path.normpath(os.path.join(self.directory, p))


@dataclass
class Deck:
    """A parsed, typed deck. ``path`` is the top-level file ("<string>" for text)."""

    path: str
    cards: list[Card]
    overrides: dict[str, Any] = field(default_factory=dict)
    # caches, not part of the deck's value: the cards by name (valid while ``cards`` is the same
    # list of the same length), and the ids of the cards this deck owns (copied on write)
    _index: tuple[list[Card], int, dict[str, list[Card]]] | None = field(
        default=None, init=False, repr=False, compare=False)
    _owned: set[int] = field(default_factory=set, init=False, repr=False, compare=False)

    @property
    def directory(self) -> str:
        """The folder of the top-level deck file (the working folder for a deck from text)."""
        return os.path.dirname(os.path.abspath(self.path)) if os.path.exists(self.path) else os.getcwd()

    def all(self, name: str) -> list[Card]:
        """Every card of that name, in deck order."""
        index = self._index
        if index is None or index[0] is not self.cards or index[1] != len(self.cards):
            by: dict[str, list[Card]] = {}
            for c in self.cards:
                by.setdefault(c.name, []).append(c)
            index = self._index = (self.cards, len(self.cards), by)
        return list(index[2].get(name.upper(), ()))

    def one(self, name: str) -> Card | None:
        """The single card of that name, or None (a repeated unique card is rejected at load)."""
        found = self.all(name)
        return found[0] if found else None

    def find(self, name: str, ident: Any) -> Card | None:
        """The identifier card ``name`` whose first field equals ``ident``."""
        for c in self.all(name):
            if c.ident == ident:
                return c
        return None

    def addresses(self) -> list[str]:
        """Every field address that ``--set`` accepts, in deck order."""
        out: list[str] = []
        counts: dict[str, int] = {}
        for c in self.cards:
            counts[c.name] = counts.get(c.name, 0) + 1
        for c in self.cards:
            spec = c.spec
            if spec.is_identifier_card:
                prefix = f"{c.name}.{c.ident}"
            elif counts[c.name] == 1 and not spec.key:
                prefix = c.name
            else:
                continue
            out.extend(f"{prefix}.{n}" for n in _field_names(c))
        return out

    def with_overrides(self, overrides: Mapping[str, Any] | None) -> Deck:
        """A copy of the deck with each ``ADDRESS: value`` applied (see deck.md)."""
        if not overrides:
            return self
        new = Deck(self.path, list(self.cards), dict(self.overrides))  # cards are copied on write
        for addr, value in overrides.items():
            new._apply(str(addr), value)
            new.overrides[str(addr).upper()] = value
        return new

    def _apply(self, addr: str, value: Any) -> None:
        """Set one field. An address error names the deck file and lists the valid addresses; a
        value error is located at the addressed card and field (file, line, card, field)."""
        parts = addr.strip().upper().split(".")
        label = f"--set {addr}"
        at = {"file": self.path}
        if len(parts) not in (2, 3) or not all(parts):
            raise DeckError(f"bad field address {addr!r}: expected CARD.FIELD or CARD.ID.FIELD "
                            f"({self._addressable()})", **at)
        cname = parts[0]
        if REGISTRY.get(cname) is None:
            raise DeckError(f"{label}: unknown card {cname}{suggest(cname, REGISTRY.cards)} "
                            f"({self._addressable()})", **at)
        cands = self.all(cname)
        if not cands:
            raise DeckError(f"{label}: the deck has no {cname} card ({self._addressable()})", **at)
        spec = cands[0].spec
        if len(parts) == 2:
            if len(cands) != 1:
                raise DeckError(f"{label}: the deck has {len(cands)} {cname} cards; address one as "
                                f"{cname}.ID.{parts[1]} ({self._valid_for(cname)})", **at)
            card, fname = cands[0], parts[1]
        else:
            if not spec.is_identifier_card:
                raise DeckError(f"{label}: {cname} cards are not addressed by ID ({self._valid_for(cname)})",
                                **at)
            idtext = parts[1]
            card = next((c for c in cands if str(c.ident).upper() == idtext), None)
            if card is None:
                ids = ", ".join(str(c.ident) for c in cands)
                raise DeckError(f"{label}: no {cname} with {spec.key[0]} {idtext} (the deck has {ids})", **at)
            fname = parts[2]
        fdecl = _field_decl(spec, fname)
        valid = _field_names(card)
        if fdecl is None or fname not in valid:
            raise DeckError(f"{label}: {cname} has no field {fname}; valid: {', '.join(valid)}", **at)
        if spec.key and fname in spec.key:
            raise card.error(fname, f"{label}: {fname} identifies the card and cannot be overridden")
        try:
            v = _convert(fdecl, value)
        except ValueError as e:
            raise card.error(fname, f"{label}={value}: {e}") from None
        if fdecl.check is not None and v is not None:
            why = fdecl.check(v)
            if why:
                raise card.error(fname, f"{label}={value}: {why}, got {value!r}")
        self._own(card).values[fname] = v

    def _own(self, card: Card) -> Card:
        """This deck's own copy of ``card`` (copy on write: decks share the cards they do not change)."""
        owned = self._owned
        if id(card) in owned:
            return card
        mine = copy.copy(card)
        mine.values = dict(card.values)
        self.cards[next(i for i, c in enumerate(self.cards) if c is card)] = mine
        owned.add(id(mine))
        self._index = None
        return mine

    def _addressable(self) -> str:
        names = sorted({a.split(".")[0] for a in self.addresses()})
        return "addressable cards in this deck: " + (", ".join(names) if names else "none")

    def _valid_for(self, cname: str) -> str:
        valid = [a for a in self.addresses() if a.startswith(cname + ".")]
        return "valid: " + ", ".join(valid[:40]) + (" ..." if len(valid) > 40 else "")


def _field_names(card: Card) -> list[str]:
    names = [f.name for f in card.spec.fields]
    if card.spec.repeat is not None:
        for j in range(1, card.ngroups + 1):
            names.extend(f"{f.name}{j}" for f in card.spec.repeat.fields)
    return names


def _field_decl(spec: CardSpec, name: str) -> Field | None:
    for f in spec.fields:
        if f.name == name:
            return f
    if spec.repeat is not None:
        m = _INDEXED.match(name)
        if m:
            for f in spec.repeat.fields:
                if f.name == m.group(1):
                    return f
    return None


def suggest(word: str, options: Iterable[str]) -> str:
    """`` (did you mean A or B?)`` for the options close to ``word``, else the empty string."""
    close = difflib.get_close_matches(word, list(options), n=3)
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def _convert(f: Field, value: Any) -> Any:
    """Type one value (deck text or a Python value from --set / YAML) by its declaration."""
    if value is None:
        return None
    if f.type == "real":
        if isinstance(value, bool):
            raise ValueError(f"expected a real number, got {value!r}")
        if isinstance(value, int | float):
            if not math.isfinite(value):
                raise ValueError(f"expected a finite real number, got {value!r}")
            return float(value)
        try:
            return parse_real(str(value))
        except ValueError:
            raise ValueError(f"expected a real number, got {str(value)!r}") from None
    if f.type == "int":
        if isinstance(value, bool):
            raise ValueError(f"expected an integer, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, float):
            if value.is_integer():
                return int(value)
            raise ValueError(f"expected an integer, got {value!r}")
        try:
            return parse_int(str(value))
        except ValueError:
            raise ValueError(f"expected an integer, got {str(value)!r}") from None
    if f.type == "name":
        return str(value).strip().upper()
    if f.type == "choice":
        v = str(value).strip().upper()
        if v not in f.choices:
            opts = ", ".join(f.choices[:-1]) + f" or {f.choices[-1]}" if len(f.choices) > 1 else f.choices[0]
            raise ValueError(f"expected {opts}, got {str(value)!r}")
        return v
    if f.type == "str":
        return str(value)
    if f.type == "any":
        if isinstance(value, int | float) and not isinstance(value, bool):
            return value
        s = str(value).strip()
        try:
            return parse_int(s)
        except ValueError:
            pass
        try:
            return parse_real(s)
        except ValueError:
            return s
    raise ValueError(f"unknown field type {f.type}")  # a declaration bug, not a user error


class _CardTyper:
    """Types one RawCard against its declaration, step by step (see :func:`type_card`)."""

    def __init__(self, raw: RawCard, spec: CardSpec) -> None:
        self.raw = raw
        self.spec = spec
        self.card = Card(spec, {}, raw.file, raw.line, raw.directory)
        self.fields = list(raw.fields)
        self.flines = list(raw.field_lines)
        self.ffiles = raw.field_files or [raw.file] * len(self.fields)

    def text_at(self, pos: int) -> tuple[str | None, int]:
        """The stripped text (None when blank) and line of card field ``pos`` (2-based)."""
        i = pos - 2
        if 0 <= i < len(self.fields):
            t = self.fields[i]
            t = t.strip() if t is not None else None
            return (t or None), self.flines[i]
        return None, self.raw.line

    def file_at(self, pos: int) -> str:
        """The file holding card field ``pos`` (a card may continue in an INCLUDE)."""
        i = pos - 2
        return self.ffiles[i] if 0 <= i < len(self.ffiles) else self.raw.file

    def put(self, f: Field, name: str, pos: int) -> None:
        """Type field ``name`` at card field ``pos`` (its default when blank), checked."""
        card = self.card
        # the field's location is recorded first, so card.error() names its file, line and position
        text, line = self.text_at(pos)
        card.positions[name] = pos
        card.lines[name] = line
        card.files[name] = self.file_at(pos)
        if text is None:
            if f.default is REQUIRED:
                raise card.error(name, f"required field is blank{_hint(f)}")
            card.values[name] = f.default
            return
        try:
            v = _convert(f, text)
        except ValueError as e:
            raise card.error(name, str(e)) from None
        if f.check is not None:
            why = f.check(v)
            if why:
                raise card.error(name, f"{why}, got {text!r}")
        card.values[name] = v

    def unexpected(self, i: int, what: str) -> DeckError:
        """A DeckError at field index ``i`` (0-based, card field i + 2) holding an unexpected value."""
        return DeckError(f"unexpected value {self.fields[i].strip()!r}{what}", file=self.file_at(i + 2),
                         line=self.flines[i], card=self.spec.name, field=f"field {i + 2}")

    def filled(self, i: int) -> bool:
        return i < len(self.fields) and self.fields[i] is not None and bool(self.fields[i].strip())

    def type_fixed(self) -> int:
        """Type the fixed fields; returns the card field of the last one."""
        last_fixed = 1
        for pos, f in self.spec.field_positions():
            self.put(f, f.name, pos)
            last_fixed = pos
        return last_fixed

    def reject_beyond(self, last_fixed: int) -> None:
        """No value may follow the fixed fields of a card without a repeated group."""
        for i in range(last_fixed - 1, len(self.fields)):
            if self.filled(i):
                raise self.unexpected(i, f": {self.spec.name} has {last_fixed} fields")

    def repeat_tail(self, last_fixed: int, start: int) -> list[str | None]:
        """The texts of the repeated group, from card field ``start`` to its end word (if any),
        trailing blanks dropped; nothing may sit between the fixed fields and ``start``."""
        spec, rep = self.spec, self.spec.repeat
        assert rep is not None
        for i in range(last_fixed - 1, start - 2):
            if self.filled(i):
                raise self.unexpected(i, f" before the list that starts at field {start}")
        tail = self.fields[start - 2:]
        if rep.end is not None:
            endat = next((i for i, t in enumerate(tail) if t is not None and t.strip().upper() == rep.end), None)
            if endat is None:
                raise DeckError(f"the list must end with {rep.end}",
                                file=self.ffiles[-1] if self.ffiles else self.raw.file,
                                line=self.flines[-1] if self.flines else self.raw.line, card=spec.name)
            for j in range(endat + 1, len(tail)):
                if tail[j] is not None and tail[j].strip():
                    raise self.unexpected(start - 2 + j, f" after {rep.end}")
            tail = tail[:endat]
        while tail and (tail[-1] is None or not tail[-1].strip()):
            tail.pop()
        return tail

    def type_groups(self, start: int, tail: list[str | None]) -> None:
        """Type the repeated groups (``K1 F1 K2 F2 ...``), at least ``min_groups`` of them."""
        spec, rep = self.spec, self.spec.repeat
        assert rep is not None
        g = len(rep.fields)
        ngroups = -(-len(tail) // g)
        if ngroups < rep.min_groups:
            names = " ".join(f.name + "1" for f in rep.fields)
            raise DeckError(f"needs at least {rep.min_groups} group(s) of {names} ...", file=self.raw.file,
                            line=self.raw.line, card=spec.name, field=f"field {start}")
        for j in range(ngroups):
            for m, f in enumerate(rep.fields):
                self.put(f, f"{f.name}{j + 1}", start + j * g + m)
        self.card.ngroups = ngroups

    def apply_post(self) -> None:
        """The declaration's ``post`` hook (layouts no declaration can say), its errors at the card."""
        if self.spec.post is None:
            return
        try:
            self.card.values = self.spec.post(self.card.values, self.card)
        except DeckError:
            raise
        except ValueError as e:
            raise DeckError(str(e), file=self.raw.file, line=self.raw.line, card=self.spec.name) from None


def type_card(raw: RawCard) -> Card:
    """Type one RawCard against its declaration: the fixed fields, then either nothing more or
    the repeated group, then the declaration's post hook."""
    spec = REGISTRY.get(raw.name)
    if spec is None:
        raise DeckError(f"unknown card {raw.name!r}{suggest(raw.name, REGISTRY.cards)}",
                        file=raw.file, line=raw.line)
    typer = _CardTyper(raw, spec)
    last_fixed = typer.type_fixed()
    if spec.repeat is None:
        typer.reject_beyond(last_fixed)
    else:
        start = spec.repeat_start()
        typer.type_groups(start, typer.repeat_tail(last_fixed, start))
    typer.apply_post()
    return typer.card


def _hint(f: Field) -> str:
    return f" ({f.doc})" if f.doc else ""


def type_cards(raws: Iterable[RawCard], path: str) -> Deck:
    """Type every RawCard and check identifiers, keys and unique cards."""
    cards = [type_card(r) for r in raws]
    seen: dict[tuple[str, tuple[Any, ...]], Card] = {}
    first: dict[str, Card] = {}
    for c in cards:
        spec = c.spec
        if spec.unique:
            if spec.name in first:
                p = first[spec.name]
                raise c.error(None, f"appears twice (first at {p.file}:{p.line}); it may appear once")
            first[spec.name] = c
        if spec.key:
            k = (spec.name, c.key_value)
            if k in seen:
                p = seen[k]
                what = " ".join(f"{n}={v}" for n, v in zip(spec.key, c.key_value, strict=True))
                raise c.error(spec.key[0], f"repeated {what} (first at {p.file}:{p.line})")
            seen[k] = c
    return Deck(path, cards)


def load_deck(source: str | os.PathLike[str] | Deck, overrides: Mapping[str, Any] | None = None) -> Deck:
    """Parse and type a deck file (or return a Deck as is), then apply ``overrides``.

    ``overrides`` maps field addresses (``"AERO.V"``, ``"DFORCE.1.SCALE"``) to values
    (numbers, or text parsed like a deck field).
    """
    if isinstance(source, Deck):
        return source.with_overrides(overrides)
    path = os.fspath(source)
    if not os.path.exists(path):
        raise DeckError("no such deck file", file=path)
    if os.path.isdir(path):
        raise DeckError("is a folder, not a deck file", file=path)
    key = (os.path.abspath(path), path)
    hit = _DECK_CACHE.get(key)
    if hit is not None and _stamps(hit[0]) == hit[1]:
        _DECK_CACHE.move_to_end(key)
        deck = hit[2]
    else:
        sources: list[str] = []
        deck = type_cards(parse_file(path, sources), path)
        _DECK_CACHE[key] = (sources, _stamps(sources), deck)
        while len(_DECK_CACHE) > 16:
            _DECK_CACHE.popitem(last=False)
    return Deck(deck.path, list(deck.cards)).with_overrides(overrides)


# Typed decks by path, reused while none of the files read (the deck and its INCLUDEs) has changed:
# a sweep, a check suite or a user's loop over dr.run(path, overrides) parses a deck once. Decks are
# values: with_overrides copies the cards it changes, so the cached one is never modified.
# The stamp of a file is a hash of its bytes (timestamps are too coarse for a script that rewrites
# an INCLUDE file and reruns at once).
_DECK_CACHE: OrderedDict[tuple[str, str], tuple[list[str], list[str | None], Deck]] = OrderedDict()


def source_digest(path: str | os.PathLike[str]) -> str:
    """A hash of the content of a deck and of every file it INCLUDEs (what its results depend on,
    besides overrides): a study uses it to tell whether stored runs were made with the same deck.
    A file that does not parse is hashed as it is."""
    p = os.fspath(path)
    sources: list[str] = []
    try:
        parse_file(p, sources)
    except DeckError:
        sources = [p]
    h = hashlib.blake2b(digest_size=16)
    for f, st in zip(sources, _stamps(sources), strict=True):
        h.update(f"{os.path.basename(f)}:{st}\n".encode())
    return h.hexdigest()


def _stamps(files: list[str]) -> list[str | None]:
    out: list[str | None] = []
    for f in files:
        try:
            out.append(file_digest(f))
        except OSError:
            out.append(None)
    return out


def loads_deck(text: str, filename: str = "<string>", directory: str = ".",
               overrides: Mapping[str, Any] | None = None) -> Deck:
    """Parse and type deck text (tests, notebooks)."""
    deck = type_cards(parse_text(text, filename=filename, directory=directory), filename)
    return deck.with_overrides(overrides)
