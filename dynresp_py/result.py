"""The result of a nonlinear run: time histories, modal response, loops, status, diagnostics."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Result:
    """The IOM response of one deck (``shared/spec/results.md``).

    ``signals`` are the nonlinear block's signals by upper-case name (increments over the
    static state when the deck has a PRELOAD); ``xi`` (N, n) the total modal displacements;
    ``outputs`` the OUTGRID DOFs by ``"G_C"``; ``loops`` the LOOP curves over the simulation
    zone; ``status`` is ``decaying``, ``lco`` or ``divergent``.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    xi: np.ndarray
    outputs: dict[str, np.ndarray]
    loops: dict[str, tuple[np.ndarray, np.ndarray]]
    status: str
    diagnostics: dict[str, Any]
    velocity: float
    density: float
    dt: float
    deck: str
    warnings: list[str] = field(default_factory=list)
    sensors: list[str] = field(default_factory=list)
    zone_end: float = float("inf")
    static: dict[str, float] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)
    loop_signals: dict[str, tuple[str, str]] = field(default_factory=dict)

    def peak(self, name: str | None = None, zone: bool = True) -> float:
        """Peak |signal| of ``name`` (default: the first sensor) over the simulation zone."""
        if name is None:
            if not self.sensors:
                return float(np.max(np.abs(self.xi))) if self.xi.size else 0.0
            name = self.sensors[0]
        s = self.signals[name.upper()]
        if zone:
            s = s[self.time < self.zone_end]
        return float(np.max(np.abs(s))) if s.size else 0.0

    def summary_text(self) -> str:
        """The one-screen summary printed by ``dynresp run``."""
        lines = [f"deck      {self.deck}",
                 f"airspeed  {self.velocity:g}   density {self.density:g}   dt {self.dt:g} s   "
                 f"steps {self.time.size}   window {self.time[0]:g}..{self.time[-1] + self.dt:g} s",
                 f"status    {self.status.upper()}",
                 f"          {self.diagnostics.get('status_reasoning', '')}"]
        if self.sensors:
            lines.append(f"peaks over the simulation zone (t < {self.zone_end:.4g} s):")
            for s in self.sensors:
                lines.append(f"  {s:<8} {self.peak(s):.6g}")
        if self.static:
            lines.append("static state (PRELOAD): " + ", ".join(f"{k}={v:.6g}" for k, v in self.static.items()))
        d = self.diagnostics
        lines.append(f"diagnostics: closure_residual {d.get('closure_residual', 0):.3g}, tail_ratio "
                     f"{d.get('tail_ratio', 0):.3g}, max loop iterations {d.get('max_loop_iterations', 0)}, "
                     f"wall time {d.get('wall_time', 0):.3g} s")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the HDF5 file of results.md (atomically: a temporary file renamed into place)."""
        from .io.hdf5 import write_result

        write_result(self, path)
