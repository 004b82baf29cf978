"""Nastran's PKNL: the p-k method over matched (density, airspeed) points, in list order.

The i-th point is the i-th density with the i-th airspeed (not a cross product, as Nastran's
PKNL reads its three FLFACT lists). Each root is continued from its value at the previous point
(its eigenvector and reduced frequency), as Nastran does, so a root is followed along the list
even where density and airspeed change together. Crossings of g through zero are located along
the list: between points i and i+1 the flight condition is the linear interpolation of both
density and airspeed, refined like the airspeed crossings of :mod:`.analysis`.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .analysis import _checked_inputs, _warnings, refine_crossing
from .eigenproblem import EigenProblem, damping_of
from .result import FlutterResult
from .tracking import RootTracker, TrackState


class _PathSolver:
    """A RootTracker along the list: parameter t = 1 + i (+ fraction) is point i (interpolated)."""

    def __init__(self, tracker: RootTracker, rho: np.ndarray, V: np.ndarray) -> None:
        self.tracker, self.rho, self.V = tracker, rho, V
        self.prob = tracker.prob

    def at(self, t: float) -> tuple[float, float]:
        """Density and airspeed at list parameter t."""
        i = min(max(int(np.floor(t - 1.0)), 0), len(self.V) - 2)
        f = t - 1.0 - i
        return (self.rho[i] + f * (self.rho[i + 1] - self.rho[i]), self.V[i] + f * (self.V[i + 1] - self.V[i]))

    def solve(self, t: float, ref: TrackState, roots: Sequence[int] | None = None) -> TrackState:
        """The roots at list parameter t, continued from ``ref``."""
        rho, v = self.at(t)
        self.prob.rho = float(rho)
        return self.tracker.solve(float(v), ref, roots)


def pknl_analysis(structure_or_matrices: Any, aero: Any, refc: float, densities: Sequence[float] | np.ndarray,
                  velocities: Sequence[float] | np.ndarray, nvalue: int | None = None,
                  eps: float | None = None, max_iter: int = 60) -> FlutterResult:
    """p-k flutter at matched points (``densities[i]``, ``velocities[i]``), in the given order.

    Units are the caller's (consistent); airspeeds are taken as magnitudes (Nastran's negative
    velocities only ask for printed eigenvectors). The result's ``velocity`` and
    ``point_density`` follow the list; ``crossings`` (velocity, Hz, root) with
    ``crossing_density`` are the crossings of g from negative to positive along the list.
    """
    rho = np.asarray(densities, dtype=float).ravel()
    V = np.abs(np.asarray(velocities, dtype=float).ravel())
    if rho.shape != V.shape:
        raise ValueError(f"PKNL needs as many densities as airspeeds ({rho.size} and {V.size})")
    if np.any(rho <= 0) or not np.all(np.isfinite(rho)):
        raise ValueError("densities must be > 0")
    method, (M, K, C), _, nr, eps = _checked_inputs(structure_or_matrices, aero, refc, float(rho[0]), V,
                                                    "PK", nvalue, eps)
    prob = EigenProblem(M, K, C, aero, refc, float(rho[0]), "PK")
    tracker = RootTracker(prob, eps, max_iter)
    path = _PathSolver(tracker, rho, V)
    L = prob.L
    state = tracker.initial_state(V[0])
    state.k = np.maximum(state.p.imag, 0.0) * L / V[0]
    states = []
    for i in range(len(V)):
        state = path.solve(1.0 + i, state)
        states.append(state)
    P = np.array([s.p for s in states])
    damping = np.array([damping_of(P[i], V[i], L) for i in range(len(V))])
    cross, cross_rho = _list_crossings(path, P, states, nr)
    res = FlutterResult(
        method="PKNL", velocity=V, damping=damping[:, :nr], frequency=np.maximum(P.imag, 0.0)[:, :nr] / (2 * np.pi),
        kfreq=np.array([s.k for s in states])[:, :nr], eigenvalue=P[:, :nr],
        converged=np.array([s.conv for s in states])[:, :nr],
        crossings=np.array(cross, dtype=float).reshape(-1, 3), divergences=_list_divergences(P, V, nr),
        vectors=np.array([s.vec for s in states])[:, :, :nr], density=float(rho[0]), refc=float(refc),
        warnings=_warnings(prob, V, np.array([s.conv for s in states]), nr, max_iter))
    res.point_density = rho
    res.crossing_density = np.array(cross_rho, dtype=float)
    return res


def _list_crossings(path: _PathSolver, P: np.ndarray, states: list[TrackState], nr: int
                    ) -> tuple[list[tuple[float, float, int]], list[float]]:
    """Crossings of g (of Re p) from negative to positive between consecutive points, refined."""
    L = path.prob.L
    found: list[tuple[float, float, float, int, float]] = []
    for r in range(nr):
        for i in range(P.shape[0] - 1):
            ra, rb = P[i, r].real, P[i + 1, r].real
            if not (ra < 0 <= rb) or P[i, r].imag <= 0 or P[i + 1, r].imag <= 0:
                continue
            tc, st = refine_crossing(path, 1.0 + i, 2.0 + i, ra, rb, states[i], r, 1e-9,
                                     lambda st, t, r=r: float(st.p[r].real))
            rho_c, vc = path.at(tc)
            pc = st.p[r]
            if pc.imag > 0 and pc.imag * L / vc > 1e-6:
                found.append((tc, vc, pc.imag / (2 * np.pi), r + 1, rho_c))
    found.sort()
    return [(v, f, r) for _, v, f, r, _ in found], [d for *_, d in found]


def _list_divergences(P: np.ndarray, V: np.ndarray, nr: int) -> np.ndarray:
    """Zero-frequency roots whose growth rate passes zero between points (airspeed interpolated)."""
    out = []
    for r in range(nr):
        for i in range(P.shape[0] - 1):
            a, b = P[i, r], P[i + 1, r]
            if a.imag == 0 and b.imag == 0 and a.real < 0 <= b.real:
                t = -a.real / (b.real - a.real)
                out.append((V[i] + t * (V[i + 1] - V[i]), r + 1))
    return np.array(sorted(out), dtype=float).reshape(-1, 2)
