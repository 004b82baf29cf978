"""What every ``dynresp`` command shares: exit statuses, the --set / --quiet options, logging,
the output-path check. Commands use these and nothing of their own for errors or logging.

Exit status: 0 success; 2 bad deck or arguments (one message, no traceback); 3 a
numerical check failed; 130 interrupted (what was done is saved); 1 anything unexpected.

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
from collections.abc import Callable
from typing import Any

import click

from ..errors import DeckError, DynrespError, Interrupted, NumericalCheckError, UsageError
from ..overrides import parse_set_options

__all__ = ["check_output_path", "guarded", "parse_set_options", "quiet_from_context", "quiet_option",
           "saves_on_interrupt", "set_option", "setup_logging"]

log = logging.getLogger("dynresp")


def setup_logging(quiet: bool, keep_warnings: bool = False) -> None:
    """The ``dynresp`` loggers print their messages to stderr (the current one); ``--quiet`` keeps only
    errors (and warnings with ``keep_warnings``). Other libraries' loggers are left as they are."""
    for h in [h for h in log.handlers if getattr(h, "_dynresp_cli", False)]:
        log.removeHandler(h)
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(logging.Formatter("%(message)s"))
    h._dynresp_cli = True  # type: ignore[attr-defined]
    log.addHandler(h)
    log.propagate = False
    quiet_level = logging.WARNING if keep_warnings else logging.ERROR
    log.setLevel(quiet_level if quiet else logging.INFO)


def quiet_from_context(quiet: bool) -> bool:
    """True when this command's or a parent command's ``--quiet`` is set."""
    ctx = click.get_current_context(silent=True)
    while ctx is not None:
        if ctx.params.get("quiet"):
            return True
        ctx = ctx.parent
    return quiet


def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn the error family into exit codes and one-line messages (no traceback)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (DeckError, UsageError) as e:
            click.echo(f"error: {e}", err=True)
            sys.exit(2)
        except NumericalCheckError as e:
            click.echo(f"numerical check failed: {e}", err=True)
            sys.exit(3)
        except BrokenPipeError:  # output piped into head & co.
            sys.stderr.close()
            sys.exit(0)
        except Interrupted as e:  # the command saved its work (e.g. a study: resume by running it again)
            click.echo(str(e), err=True)
            sys.exit(130)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(130)
        except DynrespError as e:
            click.echo(f"error: {e}", err=True)
            sys.exit(1)
        except (click.exceptions.Exit, click.ClickException):
            raise
        except Exception as e:  # noqa: BLE001
            if os.environ.get("DYNRESP_DEBUG"):
                raise
            click.echo(f"internal error: {type(e).__name__}: {e} (set DYNRESP_DEBUG=1 for the traceback)",
                       err=True)
            sys.exit(1)

    return wrapper


def set_option(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The shared ``--set ADDR=VALUE`` option (repeatable)."""
    return click.option("--set", "sets", multiple=True, metavar="ADDR=VALUE",
                        help="override a deck field, e.g. --set AERO.V=120 --set DFORCE.1.SCALE=2.5")(fn)


def saves_on_interrupt(fn: Callable[..., Any]) -> Callable[..., Any]:
    """:func:`guarded`, with Ctrl-C an interruption whose work is saved (exit 130, resume by running
    the same command again): for commands that store their runs as they go (a study)."""

    @functools.wraps(fn)
    def inner(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except KeyboardInterrupt:
            raise Interrupted("interrupted: the runs made so far are saved; run the same command again to "
                              "resume") from None

    return guarded(inner)


def quiet_option(fn: Callable[..., Any] | None = None, *, help: str = "print only errors") -> Any:
    """The shared ``--quiet/-q`` flag: ``@quiet_option`` or ``@quiet_option(help=...)``."""
    deco = click.option("--quiet", "-q", is_flag=True, help=help)
    return deco(fn) if fn is not None else deco


def check_output_path(out: str, *inputs: str) -> None:
    """Reject, before any work, an output path that cannot be written or would overwrite an input."""
    if os.path.isdir(out):
        raise DeckError("is a folder; give the result file name (e.g. -o result.h5)", file=out)
    for src in inputs:
        if os.path.exists(src) and os.path.exists(out) and os.path.samefile(src, out):
            raise DeckError("the result file would overwrite the input deck; give another -o", file=out)
    folder = os.path.dirname(os.path.abspath(out))
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    if not os.path.isdir(folder):
        raise DeckError(f"cannot write the result file: {folder} is not a folder", file=out)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DeckError(f"cannot write the result file: folder {folder} is not writable", file=out)


def echo_summary(res: Any, out: str, quiet: bool) -> None:
    """A result's one-screen summary and the file written (stdout); with ``quiet`` only its warnings
    (stderr)."""
    if not quiet:
        click.echo(res.summary_text())
        click.echo(f"written   {out}")
    else:
        for w in res.warnings:
            click.echo(f"warning: {w}", err=True)
