"""``dynresp flutter``: linear flutter of a deck (p-k, g or K), its table, HDF5 file and figures.

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import os

import click

from .common import check_output_path, guarded, parse_set_options, quiet_option, set_option, setup_logging


@click.command("flutter")
@click.argument("deck", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="result file (default: DECK with .h5)")
@set_option
@click.option("--plot", is_flag=True, help="also write V-g and V-f figures (PNG) beside the result")
@click.option("--figure", type=click.Path(dir_okay=False), default=None,
              help="also write one two-panel V-g / V-f figure (PNG) at this path")
@click.option("--method", type=click.Choice(["PK", "G", "K", "PKNL", "KE"], case_sensitive=False), default=None,
              help="override the FLUTTER card's METHOD")
@click.option("--sid", type=int, default=None, help="the FLUTTER card to run when the deck has several")
@click.option("--brief", is_flag=True, help="print only the flutter and divergence points, not the table")
@click.option("--compare", "compare", type=click.Path(dir_okay=False), default=None,
              help="a Nastran f06 / .out: print its FLUTTER SUMMARY crossings beside these and write "
                   "OUT_compare.png (its tables over the damping and frequency curves)")
@quiet_option
@guarded
def flutter_cmd(deck: str, output: str | None, sets: tuple[str, ...], plot: bool, figure: str | None,
                method: str | None, sid: int | None, brief: bool, compare: str | None, quiet: bool) -> None:
    """Linear flutter analysis of DECK (FLUTTER card: p-k, g or K method).

    Prints damping and frequency of every root at each airspeed and the flutter
    (g from negative to positive) and divergence points; writes OUT.h5 (/flutter/...).
    """
    from ..io.flutter_io import write_flutter
    from ..solvers.flutter import flutter

    setup_logging(quiet)
    overrides = parse_set_options(sets)
    out = output or os.path.splitext(deck)[0] + ".h5"
    check_output_path(out, deck)
    tables = None
    if compare:
        from ..io.flutter_compare import read_tables

        tables = read_tables(compare)   # a bad file fails before the (long) analysis
    res = flutter(deck, overrides=overrides, sid=sid, method=method)
    write_flutter(res, out)
    if not quiet:
        click.echo(res.summary_text(table=not brief))
        click.echo(f"written   {out}")
    else:
        for w in res.warnings:
            click.echo(f"warning: {w}", err=True)
    if plot or figure:
        from ..io.flutter_plot import plot_flutter

        paths = plot_flutter(res, os.path.splitext(out)[0]) if plot else []
        if figure:
            title = f"{os.path.basename(deck)}: {res.summary_text(table=False).splitlines()[0]}"
            tmp = plot_flutter(res, os.path.splitext(figure)[0] + ".tmp", title=title, combined=True)[0]
            os.replace(tmp, figure)
            paths.append(figure)
        for p in paths:
            if not quiet:
                click.echo(f"figure    {p}")
    if tables is not None:
        from ..io.flutter_compare import compare_text, plot_compare

        click.echo(compare_text(res, tables, os.path.basename(compare)))
        p = plot_compare(res, tables, os.path.splitext(out)[0] + "_compare.png",
                         title=f"{os.path.basename(deck)} against {os.path.basename(compare)}")
        if not quiet:
            click.echo(f"figure    {p}")
