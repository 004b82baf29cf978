"""``dynresp aero DECK -o qhh.h5``: the doublet-lattice Q(ik) table of a CAERO1 deck (QHHFILE format).

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import os
import time

import click

from .common import guarded, parse_set_options, quiet_option, set_option

_MIRROR = {1: "symmetric", -1: "antisymmetric", 0: "no"}


@click.command("aero")
@click.argument("deck", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="table file (default: DECK with _qhh.h5); datasets k (nk) and qhh (nk, n, n)")
@click.option("--no-cache", is_flag=True, help="recompute even when .dynresp_cache holds the table")
@set_option
@quiet_option
@guarded
def aero_cmd(deck: str, output: str | None, no_cache: bool, sets: tuple[str, ...], quiet: bool) -> None:
    """Doublet-lattice generalized aerodynamic forces Q(ik) of DECK (CAERO1, SPLINE1, MKAERO1 ...).

    The table holds k = omega REFC / (2 V) (every MKAERO1 k, plus 0) and Q such that the
    generalized aerodynamic force is q Q(ik) xi; a deck can read it back with QHHFILE.
    """
    from ..aero.dlm_aero import table_attrs, table_from_deck, write_table
    from ..aero.piston import refuse_supersonic_dlm
    from ..deck.deck import load_deck
    from ..model.structure import build_structure

    d = load_deck(deck, overrides=parse_set_options(sets))
    refuse_supersonic_dlm(d)
    st = build_structure(d)
    out = output or os.path.splitext(deck)[0] + "_qhh.h5"
    t0 = time.perf_counter()

    def progress(i: int, nk: int) -> None:
        if not quiet:
            click.echo(f"\rdoublet lattice: reduced frequency {i}/{nk}", err=True, nl=(i == nk))

    k, q, info = table_from_deck(d, st, cache=not no_cache, progress=progress)
    write_table(out, k, q, table_attrs(info, d))
    if not quiet:
        how = "read from the cache" if info.cache_hit else f"computed in {info.seconds:.2f} s"
        click.echo(f"doublet lattice: {info.nboxes} boxes, {info.nmodes} modes, Mach {info.mach:g}, "
                   f"{len(k)} reduced frequencies (k = {k[0]:g} .. {k[-1]:g}), "
                   f"{_MIRROR[info.symmetry]} mirror; {how} ({time.perf_counter() - t0:.2f} s in all)")
        if info.cache_file:
            click.echo(f"cache     {info.cache_file}")
        click.echo(f"written   {out}")
    for w in info.warnings:
        click.echo(f"warning: {w}", err=True)
