"""The ``dynresp import`` command group: ``nastran``, ``zaero``, ``op4`` (registered by the CLI package).

Layer 9 (tests/test_layers.py): imported within ``cli`` and by ``__main__`` only.
"""

from __future__ import annotations

import click

from ..errors import UsageError
from .common import check_output_path, guarded, quiet_option, setup_logging


@click.group("import")
def import_group() -> None:
    """Bring a model in: a Nastran or ZAERO job and its modes, or an OUTPUT4 file, as a deck."""


def _floats(text: str | None, what: str) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise UsageError(f"{what}: expected numbers separated by commas, got {text!r}") from None


@import_group.command("nastran")
@click.argument("job", type=click.Path(dir_okay=False))
@click.option("--modes", type=click.Path(dir_okay=False), default=None,
              help="the modes: OP2 (PARAM,POST), f06 with printed eigenvectors, or NASTRAN-95 .out")
@click.option("--op4", type=click.Path(dir_okay=False), default=None,
              help="OUTPUT4 file with MHH, KHH (BHH) for the structure")
@click.option("--sid", type=int, default=None, help="the FLUTTER card to carry over (default the first)")
@click.option("--k2gg", default=None, metavar="NAME", help="DMIG added to the stiffness (projected on the modes)")
@click.option("--m2gg", default=None, metavar="NAME", help="DMIG added to the mass (projected on the modes)")
@click.option("--b2gg", default=None, metavar="NAME", help="DMIG added to the damping (projected on the modes)")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="the deck to write (OUT.dat)")
@quiet_option
@guarded
def nastran_cmd(job: str, modes: str | None, op4: str | None, sid: int | None, k2gg: str | None,
                m2gg: str | None, b2gg: str | None, output: str, quiet: bool) -> None:
    """Translate the Nastran job JOB (and its modes) into a deck that `dynresp flutter` runs."""
    from ..importers.api import import_nastran

    setup_logging(quiet)
    check_output_path(output, job, *(p for p in (modes, op4) if p))
    dmig = {k: v for k, v in (("K", k2gg), ("M", m2gg), ("B", b2gg)) if v}
    res = import_nastran(job, output, modes=modes, op4=op4, sid=sid, dmig=dmig or None)
    if not quiet:
        click.echo(res.report())


@import_group.command("zaero")
@click.argument("job", type=click.Path(dir_okay=False))
@click.option("--modes", type=click.Path(dir_okay=False), default=None,
              help="the modes (default: the file of the job's ASSIGN FEM=...)")
@click.option("--subcase", type=int, default=None, help="the FLUTTER case to carry over (default the first)")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="the deck to write (OUT.dat)")
@quiet_option
@guarded
def zaero_cmd(job: str, modes: str | None, subcase: int | None, output: str, quiet: bool) -> None:
    """Translate the ZAERO job JOB (bulk data where this tool has the equivalent) into a deck."""
    from ..importers.zaero import import_zaero

    setup_logging(quiet)
    check_output_path(output, job, *(p for p in (modes,) if p))
    res = import_zaero(job, output, modes=modes, subcase=subcase)
    if not quiet:
        click.echo(res.report())


@import_group.command("op4")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--k", "ks", required=True, help="the reduced frequencies of the QHH matrices, in order, "
                                               "Nastran's k = omega REFC / (2V): K1,K2,...")
@click.option("--refc", type=float, default=None, help="reference chord (with --rho and --velocities: "
                                                       "also write AERO, FLUTTER PK and FLFACT)")
@click.option("--rho", type=float, default=None, help="air density (with --refc, --velocities)")
@click.option("--velocities", default=None, help="airspeeds V1,V2,... (with --refc, --rho)")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="the deck to write (OUT.dat)")
@quiet_option
@guarded
def op4_cmd(file: str, ks: str, refc: float | None, rho: float | None, velocities: str | None, output: str,
            quiet: bool) -> None:
    """Generalized matrices of an OUTPUT4 file (MHH, KHH, BHH, QHH list) as a deck and a QHHFILE."""
    from ..importers.api import import_op4

    setup_logging(quiet)
    check_output_path(output, file)
    kl = _floats(ks, "--k") or []
    vl = _floats(velocities, "--velocities")
    res = import_op4(file, output, kl, refc=refc, rho=rho, velocities=vl)
    if not quiet:
        click.echo(res.report())
