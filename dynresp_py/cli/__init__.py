"""The ``dynresp`` command line: one module per command family, on the shared options of
:mod:`.common` (exit statuses, --set, --quiet, logging, output checks). The top layer: it may
import every other part of dynresp_py; nothing imports it.

Exit status: 0 success; 2 bad deck or arguments (one message, no traceback); 3 a numerical
check failed; 130 interrupted (what was done is saved); 1 anything unexpected.

Adding a command: write it in a module of this package (a ``click.command`` decorated with
:func:`.common.guarded`) and add it to :data:`COMMANDS` below.

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import click

from .. import __version__
from .aero import aero_cmd
from .cards import cards_cmd
from .flutter import flutter_cmd
from .hb import hb_cmd
from .imports import import_group
from .modes import modes_cmd
from .run import plot_cmd, run_cmd
from .study import check_cmd, sweep_cmd

COMMANDS: tuple[click.Command, ...] = (run_cmd, plot_cmd, cards_cmd, flutter_cmd, hb_cmd, sweep_cmd, check_cmd,
                                       aero_cmd, modes_cmd, import_group)
"""Every ``dynresp`` subcommand; a new command is one more entry here."""


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="dynresp")
def main() -> None:
    """dynresp: nonlinear aeroelastic response by the Increased Order Model (IOM) method."""


for _cmd in COMMANDS:
    main.add_command(_cmd)
