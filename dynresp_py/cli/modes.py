"""``dynresp modes DECK [--baseline FILE] [--normalize] [--fref HZ]``: the paper's Table 1.

Exit status as every command: 2 for a bad deck, baseline
file or argument, 3 when a numerical check fails (e.g. a generalized mass that is not positive
definite after the CMASS2 removal), 1 for anything unexpected.

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import os

import click

from ..errors import DeckError, NumericalCheckError
from .common import guarded, parse_set_options, set_option


@click.command("modes")
@click.argument("deck", type=click.Path(dir_okay=False))
@click.option("--baseline", type=click.Path(dir_okay=False),
              help="baseline frequencies: lines 'mode frequency_Hz [name]', optional '# fref_hz: F'")
@click.option("--normalize", is_flag=True,
              help="divide by a reference frequency (--fref, else the baseline's fref_hz, else the lowest)")
@click.option("--fref", type=float, default=None, help="reference frequency for --normalize, Hz")
@set_option
@click.option("--max-diff", type=float, default=None, metavar="PCT",
              help="exit 3 when a modified-and-fixed frequency differs from the baseline by more than PCT %")
@guarded
def modes_cmd(deck: str, baseline: str | None, normalize: bool, fref: float | None, sets: tuple[str, ...],
              max_diff: float | None) -> None:
    """Eigenfrequencies of DECK's modal model as given and modified-and-fixed (after CMASS2/CONM2/CELAS2),
    beside a baseline list: the paper's Table 1."""
    from ..model.modes import modes_table

    if not os.path.exists(deck):
        raise DeckError("no such deck file", file=deck)
    if baseline is not None and not os.path.exists(baseline):
        raise DeckError("no such baseline file", file=baseline)
    if max_diff is not None and baseline is None:
        raise DeckError("--max-diff needs --baseline")
    table = modes_table(deck, baseline, normalize=normalize, fref=fref,
                        overrides=parse_set_options(sets) if sets else None)
    click.echo(table.text())
    if max_diff is not None and table.max_rel_error is not None and table.max_rel_error * 100 > max_diff:
        raise NumericalCheckError(
            f"modified-and-fixed frequencies differ from the baseline by {table.max_rel_error * 100:.3f} % "
            f"(> {max_diff} %): check the CMASS2/CONM2 removal and the CELAS2 restoration, or keep more modes",
            "modes")
