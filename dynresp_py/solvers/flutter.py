"""Linear flutter: the p-k, g and K methods, root tracking, crossings and divergence.

The modal system is ``GM xi'' + GC xi' + GK xi = q Q(ik) xi`` with ``q = RHO V^2 / 2`` and
``k = omega REFC / (2 V)`` (see :mod:`dynresp_py.aero.base`). ``L = REFC / 2`` is the
reference length of the reduced frequency. A root is a complex eigenvalue ``p`` (1/s) of
the motion ``xi e^{p t}``, reported with

* frequency ``Im(p) / (2 pi)`` (Hz) and reduced frequency ``Im(p) L / V``;
* damping ``g = 2 Re(p) / Im(p)`` (Nastran's convention: g < 0 stable). A root with
  zero frequency (non-oscillatory, real ``p``) is reported with frequency 0 and damping
  ``g = 2 Re(p) L / V`` (twice the non-dimensional growth rate; positive = divergent).

Methods (``method``):

``PK``
    Nastran's p-k: for each root, ``[p^2 GM + p (GC - q Im Q(ik) / omega) + GK - q Re Q(ik)]``
    with ``omega = k V / L``; the root's frequency is iterated until the reduced frequency
    of the eigenvalue equals the ``k`` at which Q was evaluated.
``G``
    Chen's damping-perturbation g-method (ZAERO): with the non-dimensional ``p^ = p L / V
    = g + ik``, ``[(V/L)^2 GM p^2 + (V/L) GC p + GK - q Q(ik) - q g Q'(ik)] = 0``,
    ``Q' = dQ/dp^ = -i dQ/dk`` (at k = 0: ``Im Q(ik)/k``, the first-order damping term);
    solved for each root at the ``k`` where ``Im(g) = 0``.
``K``
    the K (V-g) method, ``[-omega^2 (GM + rho L^2 Q(ik) / (2 k^2)) + (1 + i g) GK] = 0``,
    each root solved at the ``k`` whose velocity ``omega L / k`` is the requested one;
    ``g`` is the structural damping required for harmonic motion (GC is not used).

At a crossing of ``g`` through zero all three give the same point (the equations are
exact there). Roots are tracked across airspeeds by eigenvector correlation (MAC) plus
eigenvalue proximity, assigned one-to-one with ``scipy.optimize.linear_sum_assignment``
at every eigen-solution, so no root is dropped or taken twice. Crossings of ``g`` from
negative to positive are located by refining the bracket with further solutions and
linear interpolation on the final (tiny) bracket; divergence is a zero-frequency root
whose growth rate passes zero.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..aero.base import aero_warnings
from ..errors import DeckError, NumericalCheckError

METHODS = ("PK", "G", "K")
_K_FLOOR = 1e-4   # reduced frequency below which Im Q / k is taken at this k (aero damping limit)


# --------------------------------------------------------------------------- results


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
        names = {"PK": "p-k", "G": "g-method", "K": "K method"}
        out.append(f"Flutter analysis ({names.get(self.method, self.method)}), density {self.density:g}, "
                   f"REFC {self.refc:g}, {len(self.velocity)} velocities, {self.nroots} roots")
        if table:
            for r in range(self.nroots):
                out.append("")
                out.append(f"root {r + 1}")
                out.append(f"  {'velocity':>12s} {'damping g':>12s} {'freq Hz':>12s} {'k':>10s}")
                for i, v in enumerate(self.velocity):
                    flag = "" if self.converged[i, r] else "  (not converged)"
                    out.append(f"  {v:12.5g} {self.damping[i, r]:12.5f} {self.frequency[i, r]:12.5g} "
                               f"{self.kfreq[i, r]:10.5g}{flag}")
        out.append("")
        if len(self.crossings):
            out.append("Flutter points (g from negative to positive):")
            for v, f, r in self.crossings:
                out.append(f"  V = {v:.6g}  f = {f:.6g} Hz  root {int(r)}")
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


# --------------------------------------------------------------------------- the problem


def _matrices(structure_or_matrices: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = structure_or_matrices
    if isinstance(s, Mapping):
        M, K, C = s["GM"], s["GK"], s.get("GC")
    elif isinstance(s, tuple | list):
        M, K = s[0], s[1]
        C = s[2] if len(s) > 2 else None
    else:
        M, K, C = s.GM, s.GK, getattr(s, "GC", None)
    # complex matrices are kept (a describing function's complex stiffness, PK/G methods)
    dt = complex if any(np.iscomplexobj(a) for a in (M, K, C) if a is not None) else float
    M = np.atleast_2d(np.asarray(M, dtype=dt))
    K = np.atleast_2d(np.asarray(K, dtype=dt))
    C = np.zeros_like(M) if C is None else np.atleast_2d(np.asarray(C, dtype=dt))
    n = M.shape[0]
    if M.shape != (n, n) or K.shape != (n, n) or C.shape != (n, n):
        raise ValueError("GM, GK and GC must be square and of the same size")
    return M, K, C


class _Problem:
    """Eigen-solutions of one method at (V, k) for the candidate roots."""

    def __init__(self, M: np.ndarray, K: np.ndarray, C: np.ndarray, aero: Any, refc: float, rho: float,
                 method: str) -> None:
        self.M, self.K, self.C = M, K, C
        self.n = M.shape[0]
        self.aero = aero
        self.L = 0.5 * float(refc)
        self.rho = float(rho)
        self.method = method
        try:
            cond = np.linalg.cond(M)
        except np.linalg.LinAlgError:
            cond = np.inf
        if not np.isfinite(cond) or cond > 1e13:
            raise NumericalCheckError("the generalized mass matrix GM is singular: every mode needs mass "
                                      "for a flutter solution", check="flutter_mass")
        self.Minv = np.linalg.inv(M)
        self.k_used = 0.0   # highest k at which Q was evaluated (for the table-range warning)

    # Q and its k-derivative --------------------------------------------------------
    def q(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        if k.size:
            self.k_used = max(self.k_used, float(k.max()))
        return self.aero.q_matrix(k)

    def dq_dk(self, k: np.ndarray) -> np.ndarray:
        """dQ(ik)/dk by central differences (one-sided at 0 and at the table end)."""
        k = np.asarray(k, dtype=float)
        h = np.maximum(1e-6, 1e-5 * k)
        kmax = self.aero.k_max
        lo = np.maximum(k - h, 0.0)
        hi = k + h
        if kmax is not None:
            hi = np.where(hi > kmax, np.maximum(k, lo), hi)
            lo = np.where(hi == k, np.maximum(k - 2 * h, 0.0), lo)
        qs = self.q(np.concatenate([lo, hi]))
        m = len(k)
        return (qs[m:] - qs[:m]) / (hi - lo)[:, None, None]

    # eigen-solutions ---------------------------------------------------------------
    def eig(self, V: float, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate roots at each k: p (m, n) complex (1/s), vectors (m, n, n) unit columns,
        reduced frequency of each candidate (m, n)."""
        k = np.asarray(k, dtype=float)
        if self.method == "K":
            return self._eig_k(V, k)
        m, n = len(k), self.n
        q = 0.5 * self.rho * V * V
        L = self.L
        if self.method == "PK":
            kf = np.maximum(k, _K_FLOOR)
            Q = self.q(np.concatenate([k, kf]))
            Qk, Qf = Q[:m], Q[m:]
            Ke = self.K[None] - q * Qk.real
            Be = self.C[None] - q * Qf.imag / (kf * V / L)[:, None, None]
            A1, A0 = Be, Ke
            M2, M2inv = self.M, self.Minv
            scale = 1.0
        else:  # G
            Qk = self.q(k)
            dQ = self.dq_dk(k)
            small = k < _K_FLOOR
            Qp = -1j * dQ
            if np.any(small):
                Qf = self.q(np.full(int(small.sum()), _K_FLOOR))
                Qp[small] = Qf.imag / _K_FLOOR
            s = V / L
            # (V/L)^2 M p^2 + [(V/L) C - q Q'] p + [K - q Q + i k q Q'] = 0, p non-dimensional
            A1 = s * self.C[None] - q * Qp
            A0 = self.K[None] - q * Qk + 1j * k[:, None, None] * q * Qp
            M2, M2inv = self.M * (s * s), self.Minv / (s * s)
            scale = s
            if np.any(small):
                A1[small] = A1[small].real
                A0[small] = A0[small].real
        cplx = np.iscomplexobj(A0) or np.iscomplexobj(A1)
        Z = np.zeros((m, 2 * n, 2 * n), dtype=complex if cplx else float)
        Z[:, :n, n:] = np.eye(n)
        Z[:, n:, :n] = -M2inv @ A0
        Z[:, n:, n:] = -M2inv @ A1
        lam = np.linalg.eigvals(Z)
        P, _, KR = self._select(lam * scale, None, V)     # physical p, 1/s
        # eigenvectors of the selected roots only: one step of inverse iteration on the
        # quadratic matrix E(p) = M2 p^2 + A1 p + A0 (cheaper than all 2n state eigenvectors)
        ph = P / scale
        E = (ph[:, :, None, None] ** 2 * M2[None, None] + ph[:, :, None, None] * A1[:, None]
             + A0[:, None])
        E = E + (1e-13 * (1.0 + np.abs(ph)) * np.abs(E).max(axis=(2, 3)))[:, :, None, None] * np.eye(n)
        r = np.broadcast_to((1.0 + 0.1 * np.arange(n))[:, None], E.shape[:2] + (n, 1))
        try:
            X = np.linalg.solve(E, r)[..., 0]
        except np.linalg.LinAlgError:
            _, vec = np.linalg.eig(Z)
            return self._select(lam * scale, vec[:, :n, :], V)
        X = np.swapaxes(X, 1, 2)                            # (m, n dof, n roots)
        X = X / np.maximum(np.linalg.norm(X, axis=1, keepdims=True), 1e-300)
        return P, X, KR

    def _eig_k(self, V: float, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The K method's candidates at each k: p = omega (g/2 + i) (1/s), unit vectors, k of each."""
        L = self.L
        kk = np.maximum(k, _K_FLOOR)
        Q = self.q(kk)
        A = self.M[None] + (self.rho * L * L / (2 * kk * kk))[:, None, None] * Q
        mu, vec = np.linalg.eig(np.linalg.solve(A, np.broadcast_to(self.K, A.shape)))
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = 1.0 / mu                      # (1 + i g) / omega^2
            w2 = 1.0 / lam.real
            g = lam.imag / lam.real
        ok = np.isfinite(w2) & (w2 > 0)
        w = np.where(ok, np.sqrt(np.where(ok, w2, 0.0)), 0.0)
        g = np.where(ok, g, 0.0)
        p = w * (0.5 * g + 1j)
        order = np.argsort(w, axis=1)
        p = np.take_along_axis(p, order, axis=1)
        vec = np.take_along_axis(vec, order[:, None, :], axis=2)
        vec = vec / np.linalg.norm(vec, axis=1, keepdims=True)
        return p, vec, p.imag * L / V

    def _select(self, lam: np.ndarray, vec: np.ndarray | None, V: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n candidates of the 2n state eigenvalues: the oscillatory ones (Im p > 0), then the
        zero-frequency ones by decreasing real part (one per conjugate pair position)."""
        m, n = lam.shape[0], self.n
        P = np.empty((m, n), dtype=complex)
        X = np.empty((m, n, n), dtype=complex)
        for i in range(m):
            li = lam[i]
            tol = 1e-9 * max(1.0, float(np.max(np.abs(li))))
            osc = np.flatnonzero(li.imag > tol)
            real = np.flatnonzero(np.abs(li.imag) <= tol)
            if len(osc) > n:
                osc = osc[np.argsort(-li.imag[osc])[:n]]
            real = real[np.argsort(-li.real[real])]
            pick = list(osc[np.argsort(li.imag[osc])]) + list(real[: n - len(osc)])
            if len(pick) < n:  # should not happen; fill with the remaining ones
                rest = [j for j in np.argsort(-li.imag) if j not in pick]
                pick += rest[: n - len(pick)]
            pick = np.asarray(pick[:n])
            pi = li[pick].copy()
            pi[np.abs(pi.imag) <= tol] = pi[np.abs(pi.imag) <= tol].real
            P[i] = pi
            if vec is not None:
                x = vec[i][:, pick]
                X[i] = x / np.maximum(np.linalg.norm(x, axis=0, keepdims=True), 1e-300)
        return P, X, np.maximum(P.imag, 0.0) * self.L / V


def _cost(ref_vec: np.ndarray, ref_p: np.ndarray, P: np.ndarray, X: np.ndarray, pscale: float) -> np.ndarray:
    """Assignment cost between references (nr) and candidates (m): 1 - MAC + |dp| / pscale
    (MAC = |x_ref^H x|^2 of unit eigenvectors; pscale = the largest in-vacuo |p|)."""
    mac = np.abs(ref_vec.conj().T @ X) ** 2
    return (1.0 - mac) + np.abs(P[None, :] - ref_p[:, None]) / pscale


# --------------------------------------------------------------------------- solving


@dataclass
class _State:
    p: np.ndarray      # (nr,) complex, 1/s
    vec: np.ndarray    # (n, nr) unit columns
    k: np.ndarray      # (nr,)
    conv: np.ndarray   # (nr,) bool


class _Solver:
    def __init__(self, prob: _Problem, eps: float, max_iter: int = 60) -> None:
        self.prob = prob
        self.eps = float(eps)
        self.max_iter = max_iter
        self.pscale = 1.0

    def initial_state(self, V: float) -> _State:
        """References from the in-vacuo structure (roots ordered by frequency)."""
        prob = self.prob
        n = prob.n
        Z = np.zeros((2 * n, 2 * n), dtype=prob.K.dtype)
        Z[:n, n:] = np.eye(n)
        Z[n:, :n] = -prob.Minv @ prob.K
        Z[n:, n:] = -prob.Minv @ prob.C
        lam, vec = np.linalg.eig(Z)
        P, X, kr = prob._select(lam[None], vec[None, :n, :], V)
        P, X, kr = P[0], X[0], kr[0]
        o = np.argsort(np.abs(P.imag) + 1e-12 * np.abs(P))
        self.pscale = max(float(np.max(np.abs(P))), 1e-12)
        return _State(P[o], X[:, o], kr[o], np.ones(n, bool))

    def _next_k(self, h: list[tuple[float, float]], k: float, kr: float, it: int) -> float | None:
        """Next reduced frequency for one root, solving F(k) = k_root(k) - k = 0: successive
        substitution (Nastran's p-k) for two steps, then secant steps; regula falsi (Illinois)
        inside a sign-change bracket. None when the bracket is below the tolerance (a root at
        a kink of a piecewise-linear Q(k))."""
        lo = [x for x in h if x[1] > 0]
        hi = [x for x in h if x[1] < 0]
        knew = kr
        if lo and hi:
            a = lo[-1]
            b = hi[-1]
            if abs(b[0] - a[0]) <= self.eps * max(abs(a[0]), abs(b[0]), 1e-3):
                return None
            fa, fb = a[1], b[1]
            # Illinois: scale down the value of the end kept m times in a row; bisect after 4
            sgn = h[-1][1] > 0
            m = 0
            for x in reversed(h):
                if (x[1] > 0) != sgn:
                    break
                m += 1
            if m >= 4:
                return 0.5 * (a[0] + b[0])
            if m >= 2:
                if sgn:
                    fb *= 0.5 ** (m - 1)
                else:
                    fa *= 0.5 ** (m - 1)
            knew = a[0] - fa * (b[0] - a[0]) / (fb - fa)
        elif len(h) >= 2 and it >= 2:
            (k0, F0), (k1, F1) = h[-2], h[-1]
            if F1 != F0:
                ks = k1 - F1 * (k1 - k0) / (F1 - F0)
                if np.isfinite(ks) and 0 <= ks <= 2 * max(k1, kr) + 1e-3:
                    knew = ks
            if it >= 20:
                knew = 0.5 * (k + kr)   # damped substitution as a last resort
        if not np.isfinite(knew) or knew < 1e-9:
            knew = 0.0
        return float(knew)

    def _iterate(self, V: float, ref: _State, roots: Sequence[int] | None = None
                 ) -> tuple[list[tuple[complex, np.ndarray, float, bool]], bool]:
        """Iterate every root's reduced frequency from its reference; returns, per root, the
        fixed point found (p, vector, k, converged), and whether a root became non-oscillatory
        (such a root stops: its fixed points are the zero-frequency eigenvalues at k = 0)."""
        prob = self.prob
        nr = ref.p.shape[0]
        k = ref.k.astype(float).copy()
        hist: dict[int, list[tuple[float, float]]] = {j: [] for j in range(nr)}
        res: list[tuple[complex, np.ndarray, float, bool] | None] = [None] * nr
        active = list(range(nr)) if roots is None else list(roots)
        it = 0
        went_real = False
        while active and it < self.max_iter:
            P, X, KR = prob.eig(V, k[active])
            still = []
            for a, j in enumerate(active):
                c = _cost(ref.vec, ref.p, P[a], X[a], self.pscale)
                rows, cols = linear_sum_assignment(c)
                sel = cols[np.flatnonzero(rows == j)[0]]
                if P[a, sel].imag == 0.0 and prob.method != "K":
                    res[j] = None          # non-oscillatory: found among the k = 0 roots
                    went_real = True
                    continue
                kr = float(KR[a, sel])
                F = kr - k[j]
                knew = None
                if abs(F) > self.eps * max(kr, k[j], 1e-3):
                    hist[j].append((k[j], F))
                    knew = self._next_k(hist[j], k[j], kr, it)   # None: bracket below tolerance
                # converged, or a root at a kink of Q(k); else the last iterate, not converged
                res[j] = (complex(P[a, sel]), X[a][:, sel].copy(), kr, knew is None)
                if knew is not None:
                    k[j] = knew
                    still.append(j)
            active = still
            it += 1
        return [r for r in res if r is not None], went_real

    def solve(self, V: float, ref: _State, roots: Sequence[int] | None = None) -> _State:
        """All roots at velocity V, continued from ``ref``: the fixed points found by iterating
        each root, plus the zero-frequency roots at k = 0, assigned one-to-one to the
        references (linear_sum_assignment on 1 - MAC + |dp|/scale): no root is taken twice.
        With ``roots``, only those roots are iterated and assigned (the others keep ``ref``)."""
        prob = self.prob
        nr = ref.p.shape[0]
        pool, went_real = self._iterate(V, ref, roots)
        if prob.method != "K" and (went_real or not pool):
            P0, X0, _ = prob.eig(V, np.zeros(1))
            for i in range(prob.n):
                if P0[0, i].imag == 0.0:
                    pool.append((complex(P0[0, i]), X0[0][:, i].copy(), 0.0, True))
        # unique fixed points
        uniq: list[tuple[complex, np.ndarray, float, bool]] = []
        for cand in pool:
            dup = False
            for m, u in enumerate(uniq):
                if abs(cand[0] - u[0]) <= 1e-7 * max(abs(u[0]), 1e-3 * self.pscale) and \
                        abs(np.vdot(cand[1], u[1])) ** 2 > 0.99:
                    if cand[3] and not u[3]:
                        uniq[m] = cand
                    dup = True
                    break
            if not dup:
                uniq.append(cand)
        Pp = np.array([u[0] for u in uniq])
        Xp = np.array([u[1] for u in uniq]).T
        rsel = np.arange(nr) if roots is None else np.asarray(list(roots))
        cost = _cost(ref.vec[:, rsel], ref.p[rsel], Pp, Xp, self.pscale)
        cost += np.array([0.0 if u[3] else 5.0 for u in uniq])[None, :]   # prefer converged roots
        if len(uniq) < len(rsel):     # cannot happen with the k = 0 roots; keep the references then
            pad = len(rsel) - len(uniq)
            cost = np.hstack([cost, np.full((len(rsel), pad), 50.0)])
        rows, cols = linear_sum_assignment(cost)
        out = _State(ref.p.copy(), ref.vec.copy(), ref.k.copy(), ref.conv.copy())
        out.conv[rsel] = False
        for r, c in zip(rows, cols, strict=True):
            if c < len(uniq):
                j = rsel[r]
                out.p[j], out.vec[:, j], out.k[j], out.conv[j] = uniq[c]
        return out


def _damping(p: np.ndarray, V: float, L: float) -> np.ndarray:
    """g = 2 Re p / Im p; for a zero-frequency root 2 Re(p) L / V."""
    p = np.asarray(p)
    osc = p.imag > 0
    g = np.empty(p.shape)
    g[osc] = 2.0 * p.real[osc] / p.imag[osc]
    g[~osc] = 2.0 * p.real[~osc] * L / V
    return g


def _refine(solver: _Solver, va: float, vb: float, fa: float, fb: float, st_a: _State, r: int,
            tol: float, value: Callable[[_State, float], float]) -> tuple[float, _State]:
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
    method = str(method).upper()
    if method not in METHODS:
        raise ValueError(f"method must be PK, G or K, got {method!r}")
    M, K, C = _matrices(structure_or_matrices)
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
    prob = _Problem(M, K, C, aero, refc, density, method)
    solver = _Solver(prob, eps, max_iter)
    L = prob.L
    warnings: list[str] = []
    if method == "K" and np.any(C != 0):
        warnings.append("the K method ignores the viscous damping GC (use PK or G to include it)")

    state = solver.initial_state(V[0])
    # first-velocity k guesses from the in-vacuo frequencies
    state.k = np.maximum(state.p.imag, 0.0) * L / V[0]
    states: list[_State] = []
    for i, v in enumerate(V):
        if i >= 2:   # predictor: extrapolate each root's reduced frequency linearly in V
            s0, s1 = states[-2], states[-1]
            kp = s1.k + (s1.k - s0.k) * (v - V[i - 1]) / (V[i - 1] - V[i - 2])
            ok = (s0.k > 0) & (s1.k > 0) & np.isfinite(kp) & (kp > 0)
            state = _State(state.p, state.vec, np.where(ok, kp, s1.k), state.conv)
        new = solver.solve(float(v), state)
        states.append(new)
        state = new

    nv = len(V)
    P = np.array([s.p for s in states])
    Kf = np.array([s.k for s in states])
    conv = np.array([s.conv for s in states])
    vecs = np.array([s.vec for s in states])
    damping = np.array([_damping(P[i], V[i], L) for i in range(nv)])
    freq = np.maximum(P.imag, 0.0) / (2 * np.pi)

    crossings: list[tuple[float, float, int]] = []
    divergences: list[tuple[float, int]] = []
    for r in range(nr):
        for i in range(nv - 1):
            ra, rb = P[i, r].real, P[i + 1, r].real
            if not (ra < 0 <= rb):
                continue
            if method == "K":
                # K method: g is the required structural damping; interpolate on g itself
                vc, st = _refine(solver, V[i], V[i + 1], damping[i, r], damping[i + 1, r], states[i], r,
                                 1e-9, lambda st, v, r=r: float(_damping(st.p[[r]], v, L)[0]))
            else:
                vc, st = _refine(solver, V[i], V[i + 1], ra, rb, states[i], r, 1e-8,
                                 lambda st, v, r=r: float(st.p[r].real))
            pc = st.p[r]
            if pc.imag > 0 and pc.imag * L / vc > 1e-6:
                crossings.append((vc, pc.imag / (2 * np.pi), r + 1))
            # a zero-frequency root through zero is the static divergence, found below
    for vd, xd in _static_divergence(K, aero, density):
        if not V[0] <= vd <= V[-1]:
            continue
        i = int(np.argmin(np.abs(V - vd)))
        mac = np.abs(xd.conj() @ vecs[i, :, :nr]) ** 2
        divergences.append((vd, int(np.argmax(mac)) + 1))
    crossings.sort()
    divergences.sort()
    for i in range(nv):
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
    return FlutterResult(
        method=method, velocity=V, damping=damping[:, :nr], frequency=freq[:, :nr], kfreq=Kf[:, :nr],
        eigenvalue=P[:, :nr], converged=conv[:, :nr],
        crossings=np.array(crossings, dtype=float).reshape(-1, 3),
        divergences=np.array(divergences, dtype=float).reshape(-1, 2),
        vectors=vecs[:, :, :nr], density=float(density), refc=float(refc), warnings=warnings)


def _static_divergence(K: np.ndarray, aero: Any, rho: float) -> list[tuple[float, np.ndarray]]:
    """Static divergence: real q > 0 with det(GK - q Re Q(0)) = 0; returns (V, unit mode) pairs."""
    from scipy.linalg import eig

    Q0 = aero.q_matrix(np.array([0.0]))[0].real
    if not np.any(Q0):
        return []
    lam, X = eig(K, Q0)
    out = []
    for i, lq in enumerate(lam):
        if not np.isfinite(lq) or lq.real <= 0 or abs(lq.imag) > 1e-9 * abs(lq):
            continue
        x = X[:, i] / np.linalg.norm(X[:, i])
        out.append((float(np.sqrt(2.0 * lq.real / rho)), x.astype(complex)))
    out.sort(key=lambda t: t[0])
    return out


# --------------------------------------------------------------------------- deck level


def flfact_values(card: Any) -> np.ndarray:
    """The values of an FLFACT card: ``F1 F2 ...`` or ``F1 THRU FN N`` (N evenly spaced)."""
    from ..deck.cards_flutter import expand_flfact

    vals = [card.values.get(f"F{j}") for j in range(1, card.ngroups + 1)]
    try:
        return np.asarray(expand_flfact(vals), dtype=float)
    except ValueError as e:
        raise card.error(None, str(e)) from None


def flutter(deck_or_path: Any, overrides: Mapping[str, Any] | None = None, sid: int | None = None,
            method: str | None = None) -> FlutterResult:
    """Linear flutter analysis of a deck (FLUTTER card): ``dynresp_py.flutter("fin.dat")``.

    ``deck_or_path`` is a deck file path or a loaded Deck; ``overrides`` maps field
    addresses to values (``{"FLUTTER.1.METHOD": "G"}``). When the deck has several
    FLUTTER cards, ``sid`` selects one. ``method`` overrides the card's METHOD.
    The velocities are the FLFACT named by VELID; the density and REFC are AERO's.
    """
    from ..deck.deck import load_deck
    from ..model import build

    deck = load_deck(deck_or_path, overrides)
    cards = deck.all("FLUTTER")
    if not cards:
        raise DeckError("the deck has no FLUTTER card (FLUTTER SID METHOD VELID ...)", file=deck.path)
    if sid is None:
        if len(cards) > 1:
            ids = ", ".join(str(c["SID"]) for c in cards)
            raise DeckError(f"the deck has {len(cards)} FLUTTER cards (SID {ids}); choose one with --sid",
                            file=deck.path)
        fc = cards[0]
    else:
        fc = next((c for c in cards if c["SID"] == sid), None)
        if fc is None:
            ids = ", ".join(str(c["SID"]) for c in cards)
            raise DeckError(f"no FLUTTER card with SID {sid} (the deck has {ids})", file=deck.path)
    velid = fc["VELID"]
    ff = deck.find("FLFACT", velid)
    if ff is None:
        have = ", ".join(str(c["SID"]) for c in deck.all("FLFACT")) or "none"
        raise fc.error("VELID", f"no FLFACT with SID {velid} (the deck has {have})")
    velocities = flfact_values(ff)
    if np.any(velocities <= 0):
        raise ff.error(None, "airspeeds must be > 0")
    model = build(deck)
    if model.aero is None:
        raise DeckError("FLUTTER needs aerodynamics: a QHHFILE, QHH or STRIPTH card", file=deck.path)
    n = model.structure.n
    nvalue = fc.get("NVALUE")
    if nvalue is not None and nvalue > n:
        raise fc.error("NVALUE", f"NVALUE {nvalue} exceeds the number of modes ({n})")
    meth = (method or fc["METHOD"]).upper()
    res = flutter_analysis(model.structure, model.aero, model.refc, model.density, velocities,
                           method=meth, nvalue=nvalue, eps=fc.get("EPS"))
    res.deck = os.fspath(deck.path)
    return res
