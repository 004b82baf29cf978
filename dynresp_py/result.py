"""The result of a nonlinear run: time histories, modal response, loops, status, diagnostics.

Layer 4 (tests/test_layers.py): imported by solvers and the layers above.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Result:
    """The IOM response of one deck (the layout: ``docs/results.md``).

    ``signals`` are the nonlinear block's signals by upper-case name (increments over the
    static state when the deck has a PRELOAD); ``xi`` (N, n) the total modal displacements;
    ``outputs`` the OUTGRID DOFs by ``"G_C"``; ``loops`` the LOOP curves over the simulation
    zone; ``status`` is ``decaying``, ``lco``, ``divergent`` or ``undecided`` (from the envelope's
    growth rate, ``status_reason`` says why); ``envelope`` per sensor: ``status``, ``sigma`` (growth
    rate of the envelope, 1/s, > 0 growing) and ``sigma_err`` (its standard error), ``cycles`` (in
    the fit), ``amplitude`` (final envelope amplitude, half the peak-to-peak per cycle, the sensor's
    units), ``frequency`` (dominant, Hz, over the end of the zone), ``zone_needed`` (s, for
    ``undecided``); ``stop_index`` the first sample not marched after an early stop (-1: none).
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
    envelope: dict[str, dict[str, Any]] = field(default_factory=dict)
    status_reason: str = ""
    stop_index: int = -1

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
                 f"status    {self.status.upper()}   {self._status_line()}"]
        if self.stop_index >= 0:
            lines.append(f"          early stop at t = {self.time[self.stop_index]:.6g} s (diverged)")
        if self.sensors:
            lines.append(f"per sensor over the simulation zone (t < {self.zone_end:.4g} s): peak, final "
                         "envelope amplitude, dominant frequency, envelope growth rate")
            for s in self.sensors:
                e = self.envelope.get(s, {})
                sig = e.get("sigma", float("nan"))
                rate = (f"sigma {sig:+.4g} +- {e.get('sigma_err', float('nan')):.2g} 1/s" if sig == sig
                        else "at rest" if "at rest" in str(e.get("reason", "")) else "no growth rate")
                lines.append(f"  {s:<8} peak {self.peak(s):<12.6g} amplitude {e.get('amplitude', float('nan')):<12.6g}"
                             f" {e.get('frequency', float('nan')):<9.4g} Hz  {rate}  {e.get('status', '')}")
        if self.static:
            lines.append("static state (PRELOAD): " + ", ".join(f"{k}={v:.6g}" for k, v in self.static.items()))
        d = self.diagnostics
        lines.append(f"diagnostics: closure_residual {d.get('closure_residual', 0):.3g}, tail_ratio "
                     f"{d.get('tail_ratio', 0):.3g}, max loop iterations {d.get('max_loop_iterations', 0)}, "
                     f"wall time {d.get('wall_time', 0):.3g} s")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)

    def _status_line(self) -> str:
        """One line: the deciding sensor's growth rate, its uncertainty and the cycles used."""
        if not self.envelope:
            return self.diagnostics.get("status_reasoning", "")
        rank = {"decaying": 0, "lco": 1, "undecided": 2, "divergent": 3}
        name, e = max(self.envelope.items(), key=lambda kv: rank.get(kv[1].get("status", ""), 0))
        text = (f"{name}: sigma {e.get('sigma', float('nan')):+.4g} +- {e.get('sigma_err', float('nan')):.2g} 1/s "
                f"over {e.get('cycles', 0):.3g} cycles")
        if "at rest" in str(e.get("reason", "")):
            text = f"{name}: at rest"
        if self.status == "undecided":
            text += f"; a zone of {e.get('zone_needed', float('nan')):.3g} s would decide"
        return text

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the HDF5 file of results.md (atomically: a temporary file renamed into place)."""
        from .io.hdf5 import write_result

        write_result(self, path)
