"""The ``dynresp hb`` command: the describing-function stability map V(A) of a deck.

Exposes ``hb_cmd`` (listed in ``COMMANDS`` of this package).

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import os

import click

from ..errors import UsageError
from .common import check_output_path, echo_summary, guarded, parse_set_options, quiet_option, set_option, setup_logging


def parse_amplitudes(text: str | None) -> list[float] | None:
    """``A1,A2,...`` -> floats (> 0), UsageError naming the bad entry."""
    if text is None:
        return None
    out = []
    for j, tok in enumerate(text.split(","), start=1):
        try:
            a = float(tok)
        except ValueError:
            raise UsageError(f"--amplitudes: entry {j} ({tok.strip()!r}) is not a number") from None
        if not a > 0 or a == float("inf"):
            raise UsageError(f"--amplitudes: entry {j} ({tok.strip()!r}) must be finite and > 0")
        out.append(a)
    return out


def parse_velocities(text: str | None) -> list[float] | None:
    """``LO:HI:N`` -> N evenly spaced airspeeds from LO to HI (0 < LO < HI, N >= 2)."""
    if text is None:
        return None
    parts = text.split(":")
    msg = f"--velocities {text!r}: expected LO:HI:N with 0 < LO < HI and N >= 2 (e.g. 40:100:31)"
    if len(parts) != 3:
        raise UsageError(msg)
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(msg) from None
    if not (0 < lo < hi < float("inf") and n >= 2):
        raise UsageError(msg)
    return [lo + (hi - lo) * i / (n - 1) for i in range(n)]


@click.command("hb")
@click.argument("deck", type=click.Path(dir_okay=False))
@click.option("--amplitudes", default=None, metavar="A1,A2,...",
              help="amplitudes of the element's input signal (its units); default: 40 log-spaced over its breakpoints")
@click.option("--velocities", default=None, metavar="LO:HI:N",
              help="airspeeds searched (default: the deck's FLUTTER/FLFACT)")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="result file (default: DECK with .hb.h5)")
@click.option("--method", type=click.Choice(["continuation", "pk"]), default="continuation",
              help="pk: a full p-k solution at every amplitude; continuation (default): Newton between them")
@set_option
@click.option("--plot", is_flag=True, help="also draw V(A) and f(A) (PNG beside the result)")
@quiet_option
@guarded
def hb_cmd(deck: str, amplitudes: str | None, velocities: str | None, output: str | None, method: str,
           sets: tuple[str, ...], plot: bool, quiet: bool) -> None:
    """Describing-function (harmonic balance) stability map of DECK.

    The loop's nonlinear element is replaced by its describing function N(A) at each amplitude
    A of its input signal; the p-k flutter solution of the closed system gives V(A), the speed
    at which an oscillation of amplitude A neither grows nor decays, and its frequency.
    /hb/lco: +1 where a limit cycle of that amplitude is stable (dV/dA > 0), -1 unstable.
    """
    from ..io.hb_io import plot_hb, write_hb
    from ..solvers.hb import hb

    setup_logging(quiet)
    overrides = parse_set_options(sets)
    amps = parse_amplitudes(amplitudes)
    vels = parse_velocities(velocities)
    out = output or os.path.splitext(deck)[0] + ".hb.h5"
    check_output_path(out, deck)
    res = hb(deck, overrides=overrides, amplitudes=amps, velocities=vels, method=method)
    write_hb(res, out)
    echo_summary(res, out, quiet)
    if plot:
        for p in plot_hb(res, os.path.splitext(out)[0].removesuffix(".hb")):
            if not quiet:
                click.echo(f"figure    {p}")
