"""The result type of a linear flutter analysis (:class:`FlutterResult`); no solver code.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class FlutterResult:
    """The result of a flutter analysis.

    ``velocity`` (nv,), ascending; ``damping``, ``frequency`` (Hz), ``kfreq`` (reduced
    frequency ``omega REFC / (2V)``), ``eigenvalue`` (p, 1/s), ``converged``: (nv, nr),
    one column per tracked root (roots are numbered 1..nr in order of their in-vacuo
    frequency). ``crossings`` (nc, 3): velocity, frequency (Hz), root number (1-based),
    for each crossing of ``g`` from negative to positive, in order of velocity.
    ``divergences`` (nd, 2): velocity, root number, for each zero-frequency root whose
    growth rate passes zero. ``vectors`` (nv, n, nr) the root eigenvectors (modal).
    """

    method: str
    velocity: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    kfreq: np.ndarray
    eigenvalue: np.ndarray
    converged: np.ndarray
    crossings: np.ndarray
    divergences: np.ndarray
    vectors: np.ndarray
    density: float
    refc: float
    warnings: list[str] = field(default_factory=list)
    deck: str = ""
    point_density: np.ndarray | None = None     # PKNL: the density of each point of the list
    crossing_density: np.ndarray | None = None  # PKNL: the density at each crossing (nc,)
    root_velocity: np.ndarray | None = None     # K / KE over reduced frequencies: each root's airspeed

    @property
    def nroots(self) -> int:
        """The number of tracked (reported) roots, nr."""
        return self.damping.shape[1]

    @property
    def flutter_speed(self) -> float | None:
        """The lowest flutter crossing velocity, or None."""
        return float(self.crossings[0, 0]) if len(self.crossings) else None

    @property
    def flutter_frequency(self) -> float | None:
        """The frequency (Hz) at the lowest flutter crossing, or None."""
        return float(self.crossings[0, 1]) if len(self.crossings) else None

    @property
    def divergence_speed(self) -> float | None:
        """The lowest static-divergence velocity (the caller's units), or None."""
        return float(self.divergences[0, 0]) if len(self.divergences) else None

    def summary_text(self, table: bool = True) -> str:
        """The printed report: the V-g-f table per root, then the flutter and divergence points."""
        out: list[str] = []
        names = {"PK": "p-k", "G": "g-method", "K": "K method", "PKNL": "p-k, matched points (PKNL)",
                 "KE": "K method (KE)"}
        out.append(f"Flutter analysis ({names.get(self.method, self.method)}), density {self.density:g}, "
                   f"REFC {self.refc:g}, {len(self.velocity)} velocities, {self.nroots} roots")
        if table:
            for r in range(self.nroots):
                out.append("")
                out.append(f"root {r + 1}")
                dh = "" if self.point_density is None else f" {'density':>12s}"
                out.append(f"  {'velocity':>12s}{dh} {'damping g':>12s} {'freq Hz':>12s} {'k':>10s}")
                vel = self.velocity if self.root_velocity is None else self.root_velocity[:, r]
                for i, v in enumerate(vel):
                    flag = "" if self.converged[i, r] else "  (not converged)"
                    d = "" if self.point_density is None else f" {self.point_density[i]:12.5g}"
                    out.append(f"  {v:12.5g}{d} {self.damping[i, r]:12.5f} {self.frequency[i, r]:12.5g} "
                               f"{self.kfreq[i, r]:10.5g}{flag}")
        out.append("")
        if len(self.crossings):
            out.append("Flutter points (g from negative to positive):")
            for c, (v, f, r) in enumerate(self.crossings):
                rho = "" if self.crossing_density is None else f"  density {self.crossing_density[c]:.6g}"
                out.append(f"  V = {v:.6g}  f = {f:.6g} Hz  root {int(r)}{rho}")
        else:
            out.append(f"No flutter crossing between V = {self.velocity[0]:g} and {self.velocity[-1]:g}.")
        if len(self.divergences):
            out.append("Divergence (zero-frequency root, growth rate through zero):")
            for v, r in self.divergences:
                out.append(f"  V = {v:.6g}  root {int(r)}")
        else:
            out.append("No divergence in the range.")
        for w in self.warnings:
            out.append(f"warning: {w}")
        return "\n".join(out)
