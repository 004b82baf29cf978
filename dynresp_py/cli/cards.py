"""``dynresp cards``: the card reference, generated from the card declarations.

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import click

from .common import guarded


@click.command("cards")
@click.argument("name", required=False)
@click.option("--markdown", is_flag=True, help="print the full card reference in Markdown")
@guarded
def cards_cmd(name: str | None, markdown: bool) -> None:
    """The card reference (all cards, or one card NAME)."""
    from ..deck.reference import card_help, reference_markdown

    if markdown:
        click.echo(reference_markdown())
    else:
        click.echo(card_help(name))
