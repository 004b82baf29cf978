"""The airspeed sweep of a flutter analysis: roots tracked over the velocities, the crossings of
g through zero refined, divergence and warnings collected (:func:`flutter_analysis`).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ...aero.base import aero_warnings
from .divergence import static_divergence
from .eigenproblem import METHODS, EigenProblem, damping_of, system_matrices
from .result import FlutterResult
from .tracking import RootTracker, TrackState


class Crossing(NamedTuple):
    """A crossing of g from negative to positive: airspeed, frequency (Hz), root number (1-based)."""

    velocity: float
    frequency: float
    root: int


class Divergence(NamedTuple):
    """A static divergence: airspeed and the root number (1-based) whose mode it is."""

    velocity: float
    root: int


def refine_crossing(solver: RootTracker, va: float, vb: float, fa: float, fb: float, st_a: TrackState, r: int,
            tol: float, value: Callable[[TrackState, float], float]) -> tuple[float, TrackState]:
    """Velocity in [va, vb] where ``value(state, v)`` of root r passes from negative to zero
    (Illinois regula falsi, bracket [va, vb] narrowed to ``tol * vb``), and the state there.

    ``fa < 0 <= fb`` are the values at the ends; ``value`` is Re p (p-k, g) or the damping g
    (K method). The final point is the linear interpolation on the tiny bracket.
    """
    best = st_a
    side = 0
    st_b = None
    for _ in range(60):
        if vb - va <= tol * vb or fb == fa:
            break
        v = va - fa * (vb - va) / (fb - fa)
        v = min(max(v, va + 1e-3 * (vb - va)), vb - 1e-3 * (vb - va))
        st = solver.solve(v, best, roots=[r])
        fv = value(st, v)
        if fv < 0:
            va, fa, best = v, fv, st
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            vb, fb, st_b = v, fv, st
            if side == 1:
                fa *= 0.5
            side = 1
        if fv == 0:
            return v, st
    v = va - fa * (vb - va) / (fb - fa) if fb != fa else 0.5 * (va + vb)
    return v, (st_b if st_b is not None else best)


def flutter_analysis(structure_or_matrices: Any, aero: Any, refc: float, density: float,
                     velocities: Sequence[float] | np.ndarray, method: str = "PK",
                     nvalue: int | None = None, eps: float | None = None,
                     max_iter: int = 60) -> FlutterResult:
    """Linear flutter analysis.

    ``structure_or_matrices``: an object with ``GM, GK, GC`` (n, n) (a Structure), a
    mapping with those keys, or a tuple ``(GM, GK[, GC])``. ``aero``: an AeroModel
    (``q_matrix(k) -> (nk, n, n)``). ``refc``: reference chord (k = omega REFC / (2V));
    ``density``: air density; ``velocities``: airspeeds (> 0, sorted ascending here).
    ``method``: ``"PK"``, ``"G"`` or ``"K"``. ``nvalue``: number of roots reported (the
    lowest in-vacuo frequencies first; default all). ``eps``: convergence tolerance on
    the reduced frequency of each root (relative; default 1e-6).
    Units are the caller's (consistent); frequencies are reported in Hz.
    """
    method, (M, K, C), V, nr, eps = _checked_inputs(structure_or_matrices, aero, refc, density, velocities,
                                                    method, nvalue, eps)
    prob = EigenProblem(M, K, C, aero, refc, density, method)
    solver = RootTracker(prob, eps, max_iter)
    L = prob.L
    states = _sweep(solver, V, L)
    P = np.array([s.p for s in states])
    Kf = np.array([s.k for s in states])
    conv = np.array([s.conv for s in states])
    vecs = np.array([s.vec for s in states])
    damping = np.array([damping_of(P[i], V[i], L) for i in range(len(V))])
    freq = np.maximum(P.imag, 0.0) / (2 * np.pi)
    crossings = _crossings(solver, V, P, damping, states, nr)
    divergences = _divergences(K, aero, density, V, vecs, nr)
    warnings = _warnings(prob, V, conv, nr, max_iter)
    return FlutterResult(
        method=method, velocity=V, damping=damping[:, :nr], frequency=freq[:, :nr], kfreq=Kf[:, :nr],
        eigenvalue=P[:, :nr], converged=conv[:, :nr],
        crossings=np.array(crossings, dtype=float).reshape(-1, 3),
        divergences=np.array(divergences, dtype=float).reshape(-1, 2),
        vectors=vecs[:, :, :nr], density=float(density), refc=float(refc), warnings=warnings)


def _checked_inputs(structure_or_matrices: Any, aero: Any, refc: float, density: float,
                    velocities: Sequence[float] | np.ndarray, method: str, nvalue: int | None,
                    eps: float | None) -> tuple[str, tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray,
                                                int, float]:
    """The checked inputs: method, (GM, GK, GC), sorted unique airspeeds, roots reported, tolerance."""
    method = str(method).upper()
    if method not in METHODS:
        raise ValueError(f"method must be PK, G or K, got {method!r}")
    M, K, C = system_matrices(structure_or_matrices)
    n = M.shape[0]
    if getattr(aero, "n", n) != n:
        raise ValueError(f"the aerodynamic model has {aero.n} modes, the structure {n}")
    V = np.unique(np.asarray(velocities, dtype=float).ravel())     # sorted, without repeats
    if V.size == 0:
        raise ValueError("no velocities")
    if np.any(V <= 0) or not np.all(np.isfinite(V)):
        raise ValueError("velocities must be > 0")
    if refc <= 0 or density <= 0:
        raise ValueError("REFC and density must be > 0")
    nr = n if nvalue is None else int(nvalue)
    if not 1 <= nr <= n:
        raise ValueError(f"NVALUE must be between 1 and {n}, got {nvalue}")
    eps = 1e-6 if eps is None else float(eps)
    if not eps > 0:
        raise ValueError("EPS must be > 0")
    return method, (M, K, C), V, nr, eps


def _sweep(solver: RootTracker, V: np.ndarray, L: float) -> list[TrackState]:
    """Every root at every airspeed, each airspeed continued from the previous ones (the reduced
    frequencies predicted by linear extrapolation in V from the third airspeed on)."""
    state = solver.initial_state(V[0])
    # first-velocity k guesses from the in-vacuo frequencies
    state.k = np.maximum(state.p.imag, 0.0) * L / V[0]
    states: list[TrackState] = []
    for i, v in enumerate(V):
        if i >= 2:   # predictor: extrapolate each root's reduced frequency linearly in V
            s0, s1 = states[-2], states[-1]
            kp = s1.k + (s1.k - s0.k) * (v - V[i - 1]) / (V[i - 1] - V[i - 2])
            ok = (s0.k > 0) & (s1.k > 0) & np.isfinite(kp) & (kp > 0)
            state = TrackState(state.p, state.vec, np.where(ok, kp, s1.k), state.conv)
        new = solver.solve(float(v), state)
        states.append(new)
        state = new
    return states


def _crossings(solver: RootTracker, V: np.ndarray, P: np.ndarray, damping: np.ndarray,
               states: list[TrackState], nr: int) -> list[Crossing]:
    """The crossings of g from negative to positive of the oscillatory roots, refined, by velocity."""
    L = solver.prob.L
    crossings: list[Crossing] = []
    for r in range(nr):
        for i in range(len(V) - 1):
            ra, rb = P[i, r].real, P[i + 1, r].real
            if not (ra < 0 <= rb):
                continue
            if solver.prob.method == "K":
                # K method: g is the required structural damping; interpolate on g itself
                vc, st = refine_crossing(solver, V[i], V[i + 1], damping[i, r], damping[i + 1, r], states[i], r,
                                         1e-9, lambda st, v, r=r: float(damping_of(st.p[[r]], v, L)[0]))
            else:
                vc, st = refine_crossing(solver, V[i], V[i + 1], ra, rb, states[i], r, 1e-8,
                                         lambda st, v, r=r: float(st.p[r].real))
            pc = st.p[r]
            if pc.imag > 0 and pc.imag * L / vc > 1e-6:
                crossings.append(Crossing(vc, pc.imag / (2 * np.pi), r + 1))
            # a zero-frequency root through zero is the static divergence (see _divergences)
    crossings.sort()
    return crossings


def _divergences(K: np.ndarray, aero: Any, density: float, V: np.ndarray, vecs: np.ndarray,
                 nr: int) -> list[Divergence]:
    """The static divergences within the airspeeds, each given to the root whose mode is closest (MAC)."""
    divergences: list[Divergence] = []
    for vd, xd in static_divergence(K, aero, density):
        if not V[0] <= vd <= V[-1]:
            continue
        i = int(np.argmin(np.abs(V - vd)))
        mac = np.abs(xd.conj() @ vecs[i, :, :nr]) ** 2
        divergences.append(Divergence(vd, int(np.argmax(mac)) + 1))
    divergences.sort()
    return divergences


def _warnings(prob: EigenProblem, V: np.ndarray, conv: np.ndarray, nr: int, max_iter: int) -> list[str]:
    """What the user should know: K ignoring GC, roots not converged, the Q table exceeded, aero warnings."""
    method, aero = prob.method, prob.aero
    warnings: list[str] = []
    if method == "K" and np.any(prob.C != 0):
        warnings.append("the K method ignores the viscous damping GC (use PK or G to include it)")
    for i in range(len(V)):
        bad = [r + 1 for r in range(nr) if not conv[i, r]]
        if bad:
            why = " (the K-method branch may have no point at this velocity)" if method == "K" else ""
            warnings.append(f"V = {V[i]:g}: root(s) {bad} did not converge in {max_iter} iterations{why}")
    kmax = getattr(aero, "k_max", None)
    if kmax is not None and prob.k_used > kmax * (1 + 1e-9):
        warnings.append(f"the Q table goes up to k = {kmax:.4g}; the roots needed k up to {prob.k_used:.4g} "
                        f"(low airspeeds or high modes): above k = {kmax:.4g} the last value was held. "
                        "Extend the table or raise the lowest airspeed")
    for w in aero_warnings(aero):
        if w not in warnings:
            warnings.append(w)
    return warnings
