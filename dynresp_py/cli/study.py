"""``dynresp sweep`` (a parametric study) and ``dynresp check`` (a regression suite).

Both run without a terminal: messages and the progress bar go to stderr (``--quiet``
leaves only warnings and errors), tables to stdout. Exit status: 0 success, 1 a
failed check or anything unexpected, 2 a bad study, deck or argument, 3 a failed
numerical check, 130 when interrupted (the runs made so far are saved).

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import logging
import signal
import sys
from typing import Any

import click

from ..errors import UsageError
from .common import quiet_from_context, quiet_option, saves_on_interrupt, setup_logging


def _sigterm_as_interrupt() -> None:
    """A batch scheduler's SIGTERM (wall-time limit) stops the study like Ctrl-C: runs are saved."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"stopped by signal {signum}")

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        pass


def _import_runner(name: str) -> Any:
    import importlib

    mod, _, attr = name.partition(":")
    if not mod or not attr:
        raise UsageError(f"expected MODULE:NAME, got {name!r}", option="--runner")
    try:
        obj = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as e:
        raise UsageError(f"cannot import {name}: {e}", option="--runner") from None
    return obj() if isinstance(obj, type) else obj


@click.command("sweep")
@click.argument("args", nargs=-1, type=click.Path())
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Result file (default: the study's 'output'; with --shard, OUTPUT.shard-I-of-N.h5).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: the study's 'jobs', else the number of cores).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on a Dask distributed scheduler, e.g. tcp://host:8786 (replaces local workers).")
@click.option("--shard", default=None, metavar="I/N",
              help="Run only slice I of N (1 <= I <= N) of the points, into its own file.")
@click.option("--merge", "merge", default=None, type=click.Path(dir_okay=False), metavar="OUT.h5",
              help="Combine the shard files given as arguments into OUT.h5 (computes nothing).")
@click.option("--runner", "runner_name", default=None, metavar="MODULE:NAME",
              help="Advanced: make each run with this callable instead of dynresp_py.run "
                   "(see docs/studies.md).")
@click.option("--retry-failed", is_flag=True, help="Make the failed runs stored in the output file again.")
@click.option("--no-plot", is_flag=True, help="Do not write the csv and png beside the result file.")
@quiet_option(help="No progress bar; only warnings and errors on stderr.")
@saves_on_interrupt
def sweep_cmd(args: tuple[str, ...], output: str | None, jobs: int | None, scheduler: str | None,
              shard: str | None, merge: str | None, runner_name: str | None, retry_failed: bool,
              no_plot: bool, quiet: bool) -> None:
    """Run a parametric study: dynresp sweep STUDY.yaml.

    Grid and series runs, and stability boundaries by bisection, as docs/studies.md
    describes. Writes the result HDF5, and STEM.csv and STEM.png beside it. Runs already
    in the result file are reused (an interrupted study resumes).

    \b
    Job arrays: dynresp sweep STUDY.yaml --shard 3/8   (one slice per job)
                dynresp sweep --merge study.h5 study.shard-*-of-8.h5
    """
    from ..study import merge_shards, run_study

    quiet = quiet_from_context(quiet)
    setup_logging(quiet, keep_warnings=True)
    if merge is not None:
        if shard or scheduler or jobs or output or runner_name or retry_failed:
            raise UsageError("--merge OUT.h5 takes only shard files (and --no-plot, --quiet)", option="--merge")
        merge_shards(merge, list(args), plot=not no_plot)
        return
    if len(args) != 1:
        raise UsageError(f"expected one study file, got {len(args)} argument(s)", option="sweep")
    _sigterm_as_interrupt()
    runner = _import_runner(runner_name) if runner_name else None
    out = run_study(args[0], runner=runner, jobs=jobs, scheduler=scheduler, shard=shard, output=output,
                    progress=not quiet, plot=not no_plot, retry_failed=retry_failed)
    if out.stats.failed:
        logging.getLogger("dynresp.study").warning(
            "%d run(s) failed; their errors are in %s:/runs/error", out.stats.failed, out.output)


@click.command("check")
@click.argument("suite", type=click.Path(file_okay=False))
@click.option("--update", is_flag=True, help="Write (or rewrite) the reference results instead of comparing.")
@click.option("--junit", type=click.Path(dir_okay=False), default=None, help="Write a JUnit XML report.")
@quiet_option(help="Only the failures and the summary line.")
@saves_on_interrupt
def check_cmd(suite: str, update: bool, junit: str | None, quiet: bool) -> None:
    """Regression-check a suite of decks: dynresp check SUITE.

    Every deck in SUITE with a reference result beside it (DECK.ref.h5) is run again and
    the signals named in SUITE/check.yaml are compared with its tolerances. Prints a
    table; exit status 1 when any check fails. --update writes the references.
    """
    from ..study.check import check_suite

    quiet = quiet_from_context(quiet)
    setup_logging(quiet, keep_warnings=True)
    report = check_suite(suite, update=update)
    click.echo(report.table(quiet=quiet))
    if junit:
        report.write_junit(junit)
    if not report.ok:
        sys.exit(1)
