"""The import entry points: Nastran job, ZAERO job, OUTPUT4 file -> deck + report text.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import DeckError
from .model import ImportedModel, Modes
from .nastran import check_lmodes, modes_to_basic, read_job, skipped_text
from .writer import Written, write_deck


@dataclass
class ImportResult:
    """The model read, the files written, and the report printed by the command."""

    model: ImportedModel
    modes: Modes | None
    written: Written

    def report(self) -> str:
        m, w = self.model, self.written
        lines = [f"imported  {m.source}"]
        if self.modes is not None:
            fr = ", ".join(f"{f:.6g}" for f in self.modes.freq)
            lines.append(f"modes     {self.modes.n} from {self.modes.source}: {fr} Hz")
        lines.append("converted " + (", ".join(f"{k} x{v}" for k, v in sorted(m.converted.items()) if v) or "-"))
        lines.append("written   " + ", ".join(f"{k} x{v}" for k, v in sorted(w.cards.items())))
        lines.append("skipped   " + skipped_text(m.skipped))
        for u in m.unsupported:
            lines.append(f"no equivalent here: {u}")
        for nte in (*m.notes, *w.notes):
            lines.append(f"note      {nte}")
        lines.append(f"units     {m.units}{_unit_hint(self.written)}")
        for p in w.paths:
            lines.append(f"written   {p}")
        return "\n".join(lines)


def _unit_hint(w: Written) -> str:
    """A hint at the unit system from the flutter density's magnitude (nothing is converted)."""
    if w.flutter is None or not w.flutter.density:
        return ""
    rho = w.flutter.density[0]
    for lo, hi, what in ((1e-3, 3.0, "kg/m^3 (SI: m, kg, s)"), (1e-4, 1e-2, "slug/ft^3 (ft, slug, s)"),
                         (1e-9, 1e-6, "lbf s^2/in^4 (in, lbf, s)"), (1e-13, 1e-11, "t/mm^3 (mm, t, s)")):
        if lo <= rho <= hi:
            return f"; density {rho:.6g} looks like {what}"
    return f"; density {rho:.6g}: check the units"


def read_modes(path: str) -> Modes:
    """Modes from an OP2 (binary) or a printed f06 / NASTRAN-95 .out, chosen by the file's content."""
    if not os.path.isfile(path):
        raise DeckError("no such file", file=path)
    with open(path, "rb") as fh:
        head = fh.read(64)
    if path.lower().endswith(".op2") or b"NASTRAN FORT TAPE" in head or b"\x00" in head:
        from .op2 import read_op2_modes

        return read_op2_modes(path)
    from .f06 import read_f06_modes

    return read_f06_modes(path)


def finish_modes(m: ImportedModel, modes: Modes) -> Modes:
    """LMODES truncation and the rotation of every grid's components from CD to basic."""
    modes = check_lmodes(m, modes)
    return modes_to_basic(m, modes)


def import_nastran(job: str, out: str, modes: str | None = None, op4: str | None = None,
                   sid: int | None = None, dmig: dict[str, str] | None = None) -> ImportResult:
    """``dynresp import nastran``: read ``job`` (+ modes / OUTPUT4 / DMIG), write the deck ``out``.

    ``dmig`` selects DMIG matrices of the job by name: ``{"K": "KAAX", "M": ..., "B": ...}``.
    """
    from .dmig import apply_dmig

    m = read_job(job)
    md = None
    if modes:
        raw = check_lmodes(m, read_modes(modes))
        if dmig:
            apply_dmig(m, dmig, raw)
        md = modes_to_basic(m, raw)
    if op4:
        from .op4 import read_op4

        mats = read_op4(op4)
        _apply_op4(m, mats, op4)
    if md is None and m.mhh is None:
        apply_dmig(m, dmig, None)
        if m.mhh is None or m.khh is None:
            raise DeckError("no modes: give --modes FILE (OP2, f06 or NASTRAN-95 .out), --op4 FILE, or DMIG "
                            "mass and stiffness by name", file=job)
    if md is not None and m.mhh is not None:  # DMIG or OP4 matrices with mode shapes: the matrices rule
        write_modes = Modes(md.freq, md.genm, md.genk, md.phi, md.source, md.basis)
        w = write_deck(m, None, out, sid=sid, shapes=write_modes)
        return ImportResult(m, md, w)
    w = write_deck(m, md, out, sid=sid)
    return ImportResult(m, md, w)


def _apply_op4(m: ImportedModel, mats: dict[str, np.ndarray], path: str) -> None:
    for name in ("MHH", "KHH"):
        if name not in mats:
            raise DeckError(f"the OUTPUT4 file has no {name} (has: {', '.join(sorted(mats))})", file=path)
    m.mhh, m.khh = mats["MHH"], mats["KHH"]
    m.bhh = mats.get("BHH")
    m.converted.update({k: 1 for k in mats})


def import_op4(path: str, out: str, ks: list[float], refc: float | None = None, rho: float | None = None,
               velocities: list[float] | None = None) -> ImportResult:
    """``dynresp import op4``: MHH/KHH/BHH and the QHH list at ``ks`` -> deck + QHHFILE.

    A lowest k below 1e-4 (Nastran's usual stand-in for 0, e.g. 1e-6) is written as k = 0, which the
    QHHFILE table needs. With ``refc``, ``rho`` and ``velocities`` also AERO, FLUTTER PK and FLFACT.
    """
    from .model import FlutterCase
    from .op4 import qhh_list, read_op4

    mats = read_op4(path)
    m = ImportedModel(source=path)
    _apply_op4(m, mats, path)
    n = m.mhh.shape[0] if m.mhh is not None else 0
    q = qhh_list(mats, n, path)
    if len(ks) != len(q):
        raise DeckError(f"--k lists {len(ks)} reduced frequencies; the file holds {len(q)} QHH matrices", file=path)
    k = np.array(ks, dtype=float)
    if np.any(np.diff(k) <= 0):
        raise DeckError("--k: the reduced frequencies must increase")
    if 0.0 < k[0] < 1e-4:
        m.notes.append(f"lowest k {k[0]:g} written as k = 0")
        k[0] = 0.0
    if k[0] != 0.0:
        raise DeckError(f"--k: the table needs k = 0 (lowest given: {k[0]:g}); Nastran's QHH at its smallest k "
                        "(often 1e-6 or 1e-4) stands for it")
    m.qhh_k, m.qhh = k, np.array(q)
    given = [x is not None for x in (refc, rho, velocities)]
    if any(given) and not all(given):
        raise DeckError("--refc, --rho and --velocities go together (AERO, FLUTTER and FLFACT need all three)")
    if all(given):
        assert velocities is not None and rho is not None
        m.refc = refc
        m.velocity = velocities[0]
        m.flutter.append(FlutterCase(1, "PK", [rho], [0.0], list(velocities)))
    else:
        m.notes.append("add AERO (ACSID V RHO REFC MACH), FLUTTER and FLFACT to run flutter")
    w = write_deck(m, None, out)
    return ImportResult(m, None, w)
