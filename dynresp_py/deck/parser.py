"""The deck text parser: deck files -> a list of :class:`RawCard` (no typing of values).

The rules are Nastran's bulk-data rules (``docs/deck-language.md``, "Format"); the token
syntax (free-field items, quoted strings, comments, INCLUDE, numbers) is defined by the
Lark grammar ``deck/grammar.lark``. This docstring is the precise statement.

Lines
    A line is split at the first ``$`` outside quotes (the rest is a comment). Blank and
    comment-only lines are ignored. Line ends may be LF or CRLF; a UTF-8 byte-order mark
    is ignored. A file that is not UTF-8 text or holds a NUL byte is an error.

Free field
    A line holding a comma outside quotes is free-field: the items are the comma-separated
    texts, blanks (spaces and tabs) around them ignored; an empty item is a blank field.
    An item may be longer than 8 characters; ``'...'`` is a quoted item that may hold
    commas, blanks and ``$`` (the quotes are removed; ``''`` is a blank field; a quote must
    enclose the whole item). Item 1 is field 1 (the card name, or a continuation marker).

Small and large fixed field
    A line without a comma is fixed-field. Tabs expand to 8-column stops. Small field:
    columns 1-8 are field 1, 9-16 field 2, ..., 65-72 field 9, 73-80 the continuation
    marker (ignored). When field 1 ends with ``*`` (a card name ``GRID*``) or starts with
    ``*`` (a continuation line) the line is large field: field 1 in columns 1-8, four
    data fields of 16 columns (9-24, 25-40, 41-56, 57-72), 73-80 ignored. Text beyond
    column 80 is an error. A fixed field written ``'...'`` has its quotes removed.

Cards and continuations
    A line whose field 1 is not blank and does not start with ``+`` or ``*`` starts a
    card; field 1 is its name (a letter, then letters, digits, ``_``; upper-cased; a
    trailing ``*`` only marks large field and is removed). A line whose field 1 is blank
    or starts with ``+`` or ``*`` continues the card before it (markers are not matched:
    a continuation belongs to the card on the lines just before it, comments, blank
    lines and INCLUDE boundaries in between allowed).

    Positions are Nastran's: a card has 8 data fields per logical line (card fields
    2-9, 10-17, 18-25, ...). Every physical line occupies whole logical lines, at least
    one: a small-field line (free or fixed) 8 data fields, a large-field line 4 (half a
    logical line), its missing fields blank. So two large-field lines make one logical
    line (``GRID*`` fields 2-5, the ``*`` line 6-9), a small line after a single large
    line starts at field 10 (the large line is padded to 8), and an empty continuation
    line is a logical line of blanks. A free-field line holds its items in order; one
    with more items than a logical line holds continues into the next logical line(s)
    (``PHI,1,3,v1,...,v10`` on one line is card fields 2-13, then 14-17 blank).
    Nastran's field 10 (continuation marker) on a free-field line: when a free-field line
    has exactly 9 data items (5 for a large-field line) and the last one is blank or
    starts with ``+`` or ``*`` and is not a number, it is the marker and is dropped.

Free-field continuation by a trailing comma
    A free-field line that ends with a comma (blanks and comment after it allowed)
    continues on the next non-blank line, which is read as free field whatever it holds
    and has no field 1: all its items are data. It is exactly a continuation line with
    an implied blank marker, so positions stay Nastran's: ``TABLED1,7,`` followed by
    ``0.,0.,1.,1.,ENDT`` puts 0. at card field 10, and ``PHI,1,3,a,b,c,d,e,f,`` followed
    by ``g,h`` puts g at field 10. A short line before the comma is padded (``X,a,``
    then ``b`` puts b at field 10, not 3). If that next line starts with a non-numeric
    ``+``/``*`` item, the item is taken as a marker (``*`` making it large field). A
    line after a large-field line ending with a comma is large field too.

INCLUDE, BEGIN BULK, ENDDATA
    ``INCLUDE 'path'`` or ``INCLUDE path`` (case-insensitive, on a line of its own)
    inserts a file at that point; a relative path is relative to the folder of the file
    holding the INCLUDE (``~`` is expanded). Nesting is allowed; a cycle is an error
    that names the chain; a missing file is an error at the INCLUDE line. If the top file
    has a ``BEGIN BULK`` line, everything before it (executive and case control) is
    skipped; ``BEGIN BULK`` lines elsewhere are ignored. ``ENDDATA`` ends the reading
    (anything after it, in any file, is ignored).

RawCard.fields
    ``fields[i]`` is card field ``i + 2`` as text (blanks around removed), ``None`` for a
    blank field. Trailing blank fields are removed (``fields`` never ends with None).
    ``field_lines[i]`` is the line holding field ``i + 2`` (a padding blank: the line it
    pads), ``field_files[i]`` its file (they differ from ``file`` only for a card continued
    across an INCLUDE boundary).

Errors raise :class:`~dynresp_py.errors.DeckError` with ``file`` and ``line`` set
(``line`` is None only when the top file itself cannot be read).

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import lark

from ..errors import DeckError

__all__ = ["RawCard", "parse_file", "parse_text", "grammar", "terminal_regexp", "GRAMMAR_PATH"]

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")


@functools.cache
def grammar() -> lark.Lark:
    """The Lark parser of ``grammar.lark`` (LALR, contextual lexer), built once."""
    return lark.Lark(
        GRAMMAR_PATH.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        start=["free_line", "include_line", "int_value", "real_value"],
        maybe_placeholders=True,
    )


def terminal_regexp(name: str) -> str:
    """The regular expression of terminal ``name`` of the grammar (Python ``re`` syntax)."""
    return grammar().get_terminal(name).pattern.to_regexp()


@dataclass
class RawCard:
    """One card as text: see the module docstring for the rules."""

    name: str
    fields: list[str | None]
    file: str
    line: int
    field_lines: list[int]
    directory: str
    field_files: list[str] = field(default_factory=list)


_NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\*?")
_INCLUDE_RE = re.compile(r"[ \t]*include(?=[ \t']|$)", re.IGNORECASE)
_BEGIN_BULK_RE = re.compile(r"[ \t]*begin[ \t]+bulk\b", re.IGNORECASE)
_BEGIN_BULK_ANY_RE = re.compile(r"^[ \t]*begin[ \t]+bulk\b", re.IGNORECASE | re.MULTILINE)
_ENDDATA = "ENDDATA"
_NAMES: dict[str, str] = {}  # field-1 text -> card name, for the names already checked
# Tokens that matter on a line holding a quote: a whole quoted string, a '$', a lone quote, a comma.
_QSCAN = re.compile(r"'[^'\n]*'|[$',]")
_MARKER_NUMBER_RE = re.compile(r"[+-][0-9.]")


def _is_marker(item: str | None) -> bool:
    """A blank item or a non-numeric ``+``/``*`` item (a Nastran continuation marker)."""
    return item is None or (item[:1] in ("+", "*") and _MARKER_NUMBER_RE.match(item) is None)


def _split_comment(raw: str, file: str, lineno: int) -> tuple[str, bool]:
    """(code without the comment, whether it holds a comma outside quotes), quote-aware."""
    if "'" not in raw:
        k = raw.find("$")
        code = raw if k < 0 else raw[:k]
        return code, "," in code
    has_comma = False
    for m in _QSCAN.finditer(raw):
        t = m.group()
        if t == "$":
            return raw[: m.start()], has_comma
        if t == ",":
            has_comma = True
        elif t == "'":
            raise DeckError(f"unterminated quote (column {m.start() + 1})", file=file, line=lineno)
    return raw, has_comma


def _free_items_fast(code: str) -> list[str | None]:
    """Free-field items of a line without quotes (comment already removed): the fast path."""
    return [t.strip(" \t") or None for t in code.split(",")]


def _free_items_lark(raw: str, file: str = "<string>", lineno: int = 1) -> list[str | None]:
    """Free-field items of a whole line by the grammar; a quoted item is returned without quotes
    (``''`` as the empty string, so that it is not taken for a trailing comma)."""
    try:
        tree = grammar().parse(raw, start="free_line")
    except lark.exceptions.UnexpectedInput as e:
        col = getattr(e, "column", None)
        raise DeckError(
            f"bad free-field line at column {col}: a quoted text must be a whole field "
            "('...' between commas)", file=file, line=lineno,
        ) from None
    items: list[str | None] = []
    for it in tree.children:
        tok = it.children[0]
        if tok is None:
            items.append(None)
        elif tok.type == "QUOTED":
            items.append(tok.value[1:-1])
        else:
            items.append(tok.value)
    return items


def _fixed_field(text: str) -> str | None:
    t = text.strip()
    if not t:
        return None
    if "'" in t:
        if len(t) >= 2 and t[0] == "'" and t[-1] == "'" and "'" not in t[1:-1]:
            return t[1:-1] or None
        raise ValueError(t)
    return t


def _add(card: RawCard, data: list[str | None], unit: int, file: str, lineno: int) -> None:
    """Append one physical line's data fields to ``card`` (Nastran positions, see the docstring).

    The line starts at a multiple of ``unit`` (8 small, 4 large field) and occupies whole units,
    at least one, so an empty continuation line still stands for a logical (half-)line of blanks.
    """
    fields = card.fields
    p = len(fields)
    r = p % unit
    if r:  # a small line after an odd number of large lines
        k = unit - r
        fields.extend([None] * k)
        card.field_lines.extend([card.field_lines[-1]] * k)
        card.field_files.extend([card.field_files[-1]] * k)
        p += k
    n = len(data)
    fields.extend(data)
    if n % unit or not n:
        fields.extend([None] * (unit - n % unit))
    m = len(fields) - p
    card.field_lines.extend([lineno] * m)
    card.field_files.extend([file] * m)


def _close(card: RawCard) -> RawCard:
    """Remove the trailing blank fields of a finished card."""
    fields = card.fields
    n = len(fields)
    while n and fields[n - 1] is None:
        n -= 1
    if n < len(fields):
        del fields[n:], card.field_lines[n:], card.field_files[n:]
    return card


class _Reader:
    """Reads a deck and its INCLUDEs into RawCards (one instance per parse)."""

    def __init__(self) -> None:
        self.cards: list[RawCard] = []
        self.cur: RawCard | None = None
        self.pending = False  # the previous line ended with a comma
        self.pending_large = False
        self.done = False  # ENDDATA seen
        self.stack: list[tuple[str, str]] = []  # (real path, display path) of the files being read
        self.files_read: list[str] = []  # real paths of every file read (the deck and its INCLUDEs)

    # -- files -------------------------------------------------------------------------------
    def read_file(self, display: str, where: tuple[str, int] | None) -> None:
        real = os.path.realpath(display)
        for i, (r, _) in enumerate(self.stack):
            if r == real:
                chain = " -> ".join([d for _, d in self.stack[i:]] + [display])
                assert where is not None
                raise DeckError(f"INCLUDE cycle: {chain}", file=where[0], line=where[1])
        wfile, wline = where if where is not None else (display, None)
        what = "INCLUDE file" if where is not None else "deck file"
        try:
            with open(display, "rb") as fh:
                data = fh.read()
        except FileNotFoundError:
            looked = os.path.abspath(display)
            msg = f"{what} not found: {display}" + ("" if looked == display else f" (looked for {looked})")
            if where is not None:
                msg += "; an INCLUDE path is relative to the folder of the file that holds the INCLUDE"
            raise DeckError(msg,
                            file=wfile, line=wline) from None
        except IsADirectoryError:
            raise DeckError(f"{what} is a directory: {display}", file=wfile, line=wline) from None
        except OSError as e:
            raise DeckError(f"cannot read {what} {display}: {e.strerror}", file=wfile, line=wline) from None
        k = data.find(b"\x00")
        if k >= 0:
            raise DeckError("binary file (NUL byte), not a deck", file=display,
                            line=data.count(b"\n", 0, k) + 1)
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            line = data.count(b"\n", 0, e.start) + 1
            col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
            raise DeckError(f"not UTF-8 text (byte 0x{data[e.start]:02x} at column {col})",
                            file=display, line=line) from None
        self.stack.append((real, display))
        self.files_read.append(real)
        try:
            self.read_text(text, display, os.path.dirname(os.path.abspath(display)), top=where is None)
        finally:
            self.stack.pop()

    # -- lines -------------------------------------------------------------------------------
    def read_text(self, text: str, file: str, directory: str, top: bool) -> None:
        if text.startswith("\ufeff"):
            text = text[1:]
        start = 0
        if top:
            m = _BEGIN_BULK_ANY_RE.search(text)
            if m is not None:
                start = text.count("\n", 0, m.start()) + 1
        lines = text.split("\n")
        for lineno in range(start + 1, len(lines) + 1):
            if self.done:
                return
            raw = lines[lineno - 1]
            if raw.endswith("\r"):
                raw = raw[:-1]
            if "'" in raw:
                code, has_comma = _split_comment(raw, file, lineno)
            else:
                k = raw.find("$")
                code = raw if k < 0 else raw[:k]
                has_comma = "," in code
            if not code or code.isspace():
                continue
            c0 = code[0]
            if c0 in (" ", "\t"):
                c0 = code.lstrip(" \t")[:1]
            if c0 in ("i", "I") and _INCLUDE_RE.match(code):
                self._include(raw, file, lineno, directory)
                continue
            if self.pending:
                self._free(raw, code, file, lineno, directory, continued=True)
                continue
            if c0 in ("b", "B") and _BEGIN_BULK_RE.match(code):
                continue
            if has_comma:
                self._free(raw, code, file, lineno, directory, continued=False)
            else:
                self._fixed(code, file, lineno, directory)

    def _new_card(self, f1: str, file: str, lineno: int, directory: str) -> bool:
        """Start card ``f1``; False when it is ENDDATA (reading stops)."""
        if self.cur is not None:
            self.cards.append(_close(self.cur))
            self.cur = None
        name = _NAMES.get(f1)
        if name is None:
            name = self._check_name(f1, file, lineno)
        if name == _ENDDATA:
            self.done = True
            return False
        self.cur = RawCard(name, [], file, lineno, [], directory, [])
        return True

    @staticmethod
    def _check_name(f1: str, file: str, lineno: int) -> str:
        """The card name of field 1 ``f1`` (upper case, without '*'), remembered in _NAMES."""
        if _NAME_RE.fullmatch(f1) is None:
            raise DeckError(
                f"bad card name {f1!r} (a card name is a letter, then letters, digits or _; fixed field puts "
                "it in columns 1-8 and each field in 8 columns, free field separates fields with commas)",
                file=file, line=lineno,
            )
        name = f1.upper().removesuffix("*")
        if len(_NAMES) < 10_000:
            _NAMES[f1] = name
        return name

    def _continue(self, file: str, lineno: int) -> RawCard:
        if self.cur is None:
            raise DeckError("continuation line with no card before it", file=file, line=lineno)
        return self.cur

    def _free(self, raw: str, code: str, file: str, lineno: int, directory: str, continued: bool) -> None:
        if "'" in raw:
            items = _free_items_lark(raw, file, lineno)
            ends_comma = len(items) > 1 and items[-1] is None  # before '' becomes a blank field
            items = [t or None for t in items]  # '' (quoted empty) is a blank field
        else:
            items = _free_items_fast(code)
            ends_comma = len(items) > 1 and items[-1] is None
        if ends_comma:
            items.pop()
        if continued:
            cur = self._continue(file, lineno)
            first = items[0]
            if first is not None and first[:1] in ("+", "*") and _is_marker(first):
                large = first[0] == "*"
                data = items[1:]
            else:
                large = self.pending_large
                data = items
        else:
            first = items[0]
            if first is None or first[0] in ("+", "*"):
                cur = self._continue(file, lineno)
                large = first is not None and first[0] == "*"
            else:
                if not self._new_card(first, file, lineno, directory):
                    self.pending = False
                    return
                cur = self.cur  # type: ignore[assignment]
                large = first.endswith("*")
            data = items[1:]
        unit = 4 if large else 8
        if len(data) == unit + 1 and _is_marker(data[-1]):
            data.pop()
        _add(cur, data, unit, file, lineno)
        self.pending = ends_comma
        self.pending_large = large

    def _fixed(self, code: str, file: str, lineno: int, directory: str) -> None:
        s = code.expandtabs(8) if "\t" in code else code
        if len(s) > 80 and not s[80:].isspace():
            raise DeckError(
                "fixed-field line longer than 80 columns (separate the fields with commas for free field)",
                file=file, line=lineno,
            )
        f1 = s[:8].strip()
        if not f1 or f1[0] in ("+", "*"):
            cur = self._continue(file, lineno)
            large = f1[:1] == "*"
        else:
            if len(f1) == 8 and s[8:9] == "*" and _NAME_RE.fullmatch(f1):
                raise DeckError(
                    f"large-field card name {f1 + '*'!r} does not fit in field 1 (columns 1-8): the name "
                    f"{f1!r} fills all 8 columns and its '*' falls in column 9, the first data field. A "
                    "large-field name has at most 7 characters; write this card in small fixed field "
                    f"({f1!r} in columns 1-8, fields of 8 columns) or in free field with commas "
                    f"('{f1}*,...' or '{f1},...')",
                    file=file, line=lineno,
                )
            if not self._new_card(f1, file, lineno, directory):
                return
            cur = self.cur  # type: ignore[assignment]
            large = f1.endswith("*")
        if large:
            raw_fields = [s[8:24], s[24:40], s[40:56], s[56:72]]
        elif len(s) <= 8:
            raw_fields = []
        else:
            raw_fields = [s[8:16], s[16:24], s[24:32], s[32:40], s[40:48], s[48:56], s[56:64], s[64:72]]
        if "'" in s:
            try:
                data = [_fixed_field(t) for t in raw_fields]
            except ValueError as e:
                raise DeckError(
                    f"a quoted text in a fixed-field line must fill one field exactly, got {e.args[0]!r} "
                    "(use free field, with commas, for longer texts)",
                    file=file, line=lineno,
                ) from None
        else:
            data = [t.strip() or None for t in raw_fields]
        _add(cur, data, 4 if large else 8, file, lineno)

    def _include(self, raw: str, file: str, lineno: int, directory: str) -> None:
        try:
            tree = grammar().parse(raw, start="include_line")
        except lark.exceptions.UnexpectedInput:
            raise DeckError("bad INCLUDE line: expected INCLUDE 'path' (or INCLUDE path)",
                            file=file, line=lineno) from None
        tok = tree.children[1]
        path = tok.value[1:-1] if tok.type == "QUOTED" else tok.value
        path = path.strip()
        if not path:
            raise DeckError("INCLUDE without a path", file=file, line=lineno)
        path = os.path.expanduser(path)
        if not os.path.isabs(path):
            base = os.path.dirname(file) if self.stack else directory
            path = os.path.join(base, path) if base else path
        self.read_file(os.path.normpath(path), (file, lineno))

    def finish(self) -> list[RawCard]:
        if self.cur is not None:
            self.cards.append(_close(self.cur))
            self.cur = None
        return self.cards


def parse_file(path: str | os.PathLike, sources: list[str] | None = None) -> list[RawCard]:
    """Parse deck file ``path`` and everything it INCLUDEs into RawCards, in deck order.

    When ``sources`` is given, the real path of every file read (the deck and each INCLUDE,
    cards or not) is appended to it.
    """
    r = _Reader()
    r.read_file(os.fspath(path), None)
    cards = r.finish()
    if sources is not None:
        sources.extend(r.files_read)
    return cards


def parse_text(text: str, filename: str = "<string>", directory: str = ".") -> list[RawCard]:
    """Parse deck text as if read from ``filename``; INCLUDE paths and RawCard.directory use ``directory``."""
    r = _Reader()
    r.read_text(text, filename, os.path.abspath(directory), top=True)
    return r.finish()
