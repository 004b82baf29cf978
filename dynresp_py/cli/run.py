"""``dynresp run`` (the IOM time response of a deck) and ``dynresp plot`` (figures of a result).

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import os

import click

from ..errors import DeckError
from .common import check_output_path, echo_summary, guarded, parse_set_options, quiet_option, set_option, setup_logging


@click.command("run")
@click.argument("deck", type=click.Path())
@click.option("-o", "--output", type=click.Path(), help="result file (default: DECK with .h5)")
@set_option
@click.option("--plot", is_flag=True, help="also write PNG figures beside the result")
@quiet_option
@guarded
def run_cmd(deck: str, output: str | None, sets: tuple[str, ...], plot: bool, quiet: bool) -> None:
    """Nonlinear time response of DECK by the IOM method; writes OUT.h5 and prints a summary."""
    from .. import run
    from ..io.hdf5 import write_result

    setup_logging(quiet)
    overrides = parse_set_options(sets)
    out = output or os.path.splitext(deck)[0] + ".h5"
    check_output_path(out, deck)
    res = run(deck, overrides=overrides)
    try:
        write_result(res, out)
    except OSError as e:
        raise DeckError(f"cannot write the result file: {e.strerror or e}", file=out) from None
    echo_summary(res, out, quiet)
    if plot:
        _write_figures(res, os.path.splitext(out)[0], quiet)


@click.command("plot")
@click.argument("result", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--prefix", help="prefix of the PNG files (default: RESULT without .h5)")
@quiet_option
@guarded
def plot_cmd(result: str, prefix: str | None, quiet: bool) -> None:
    """PNG figures of a run result: sensor time histories and LOOP hysteresis curves."""
    from ..io.hdf5 import read_result

    try:
        res = read_result(result)
    except (OSError, KeyError) as e:
        raise DeckError(f"not a dynresp run result file ({e})", file=result) from None
    _write_figures(res, prefix or os.path.splitext(result)[0], quiet)


def _write_figures(res: object, prefix: str, quiet: bool) -> None:
    """The PNG figures of a result (``PREFIX_time.png``, ``PREFIX_loop_NAME.png``), each path printed."""
    from ..io.plots import plot_result

    try:
        paths = plot_result(res, prefix)
    except OSError as e:
        raise DeckError(f"cannot write the figures: {e.strerror or e}", file=f"{prefix}_time.png") from None
    if not quiet:
        for p in paths:
            click.echo(f"figure    {p}")
