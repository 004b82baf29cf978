"""The one family of exceptions dynresp-py raises on purpose.

Every error a user can cause is a :class:`DynrespError`. The command line turns a
:class:`DeckError` or a :class:`UsageError` into exit status 2 and a :class:`NumericalCheckError` into exit
status 3, each printed as one message with no traceback.

Layer 0 (tests/test_layers.py): every module may import it.
"""

from __future__ import annotations


class DynrespError(Exception):
    """Base class of every deliberate dynresp-py error."""


class DeckError(DynrespError):
    """A bad deck, a bad field, or a bad argument.

    ``file``, ``line``, ``card`` and ``field`` locate the problem (any may be None
    when it does not apply, e.g. for a command-line argument). ``str(err)`` is the
    full message, ``fin.dat:42: DFORCE field 5 (TYPE): expected ..., got 'OMCS'``.
    """

    def __init__(
        self,
        message: str,
        file: str | None = None,
        line: int | None = None,
        card: str | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.card = card
        self.field = field
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.file is not None:
            where = f"{self.file}:{self.line}: " if self.line is not None else f"{self.file}: "
        what = ""
        if self.card is not None:
            what = self.card
            if self.field is not None:
                what += f" {self.field}"
            what += ": "
        return f"{where}{what}{self.message}"


class UsageError(DynrespError):
    """A bad command-line argument or option that is not about a deck (a shard spec, a scheduler
    address, a runner name). ``option`` names it; ``str(err)`` is ``--shard: expected I/N ...``.
    Exit status 2, like a DeckError."""

    def __init__(self, message: str, option: str | None = None) -> None:
        self.message = message
        self.option = option
        super().__init__(f"{option}: {message}" if option else message)


class NumericalCheckError(DynrespError):
    """A numerical check failed (e.g. the linear core is unstable); the message says what to change."""

    def __init__(self, message: str, check: str = "") -> None:
        self.check = check
        super().__init__(message)


class Interrupted(DynrespError):
    """Work stopped before the end (a limit, a signal); what was done is saved. Exit status 130."""
