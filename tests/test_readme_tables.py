"""The README's stability-boundary table of the typical section against an independent bisection.

The table (README.md, "Stability boundaries") gives, per pulse amplitude, the boundary that
``dynresp sweep decks/section/study.yaml`` finds for the softening actuator and the same
boundary bisected on a direct time integration of the state-space section
(tests/reference/section.py: scipy LSODA, exact Jones-lag aerodynamics, no dynresp code).
Here the direct integration is bisected again around the README's value and both columns must
lie within the study's bracket of the result:

* the reference column was bisected to the study's bracket B (0.27 m/s) and reports its midpoint,
  so the true boundary is within B/2 of it; this test's own bisection narrows to ``W`` < 0.07;
* the dynresp column is a bisection to the same bracket, plus the time march's discretization
  allowance of 0.2 % of the speed (tests/test_study.py, where it is measured at 0.05-0.15 m/s).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from .test_study import _reference_unstable, needs_section

ROOT = Path(__file__).resolve().parent.parent
W = 0.07  # m/s: this test's bisection bracket


def readme_table() -> tuple[float, dict[float, tuple[float, float]]]:
    """(bracket B in m/s, {amplitude: (dynresp softening, direct integration)}) from README.md."""
    text = (ROOT / "README.md").read_text()
    m = re.search(r"bisection on V, bracket ([0-9.]+) m/s", text)
    assert m, "README: the boundary table's bracket is not stated"
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and re.fullmatch(r"\d+", cells[0]):
            rows[float(cells[0])] = (float(cells[1]), float(cells[2]))
    assert len(rows) >= 3, rows
    return float(m.group(1)), rows


BRACKET, ROWS = readme_table()


@needs_section
@pytest.mark.parametrize("amp", sorted(ROWS))
def test_readme_boundary_against_reference_bisection(amp: float) -> None:
    dyn, direct = ROWS[amp]
    lo, hi = direct - BRACKET, direct + BRACKET
    assert not _reference_unstable(lo, amp) and _reference_unstable(hi, amp), (amp, direct)
    while hi - lo > W:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _reference_unstable(mid, amp) else (mid, hi)
    rb = 0.5 * (lo + hi)
    assert abs(direct - rb) <= BRACKET / 2 + W / 2, (amp, direct, rb)
    assert abs(dyn - rb) <= BRACKET / 2 + W / 2 + 0.002 * rb, (amp, dyn, rb)
