"""Root tracking across airspeeds: each root's reduced-frequency iteration, and the one-to-one
assignment of eigen-solutions to roots (MAC plus eigenvalue proximity, Hungarian assignment).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from .eigenproblem import EigenProblem


class Root(NamedTuple):
    """One fixed point of a root's iteration: eigenvalue ``p`` (1/s), unit eigenvector ``vec``
    (modal, (n,)), reduced frequency ``k`` and whether the iteration converged."""

    p: complex
    vec: np.ndarray
    k: float
    converged: bool


class KStep(NamedTuple):
    """One iterate of a root's reduced frequency: ``k`` tried and ``F = k_root(k) - k``."""

    k: float
    F: float


def assignment_cost(ref_vec: np.ndarray, ref_p: np.ndarray, P: np.ndarray, X: np.ndarray, pscale: float) -> np.ndarray:
    """Assignment cost between references (nr) and candidates (m): 1 - MAC + |dp| / pscale
    (MAC = |x_ref^H x|^2 of unit eigenvectors; pscale = the largest in-vacuo |p|)."""
    mac = np.abs(ref_vec.conj().T @ X) ** 2
    return (1.0 - mac) + np.abs(P[None, :] - ref_p[:, None]) / pscale


# --------------------------------------------------------------------------- solving


@dataclass
class TrackState:
    """The tracked roots at one airspeed: eigenvalues, unit eigenvectors, reduced frequencies,
    convergence flags (one column per root)."""

    p: np.ndarray      # (nr,) complex, 1/s
    vec: np.ndarray    # (n, nr) unit columns
    k: np.ndarray      # (nr,)
    conv: np.ndarray   # (nr,) bool


class RootTracker:
    """Solves every tracked root at an airspeed, continued from the roots at the previous one."""

    def __init__(self, prob: EigenProblem, eps: float, max_iter: int = 60) -> None:
        self.prob = prob
        self.eps = float(eps)
        self.max_iter = max_iter
        self.pscale = 1.0

    def initial_state(self, V: float) -> TrackState:
        """References from the in-vacuo structure (roots ordered by frequency)."""
        prob = self.prob
        n = prob.n
        Z = np.zeros((2 * n, 2 * n), dtype=prob.K.dtype)
        Z[:n, n:] = np.eye(n)
        Z[n:, :n] = -prob.Minv @ prob.K
        Z[n:, n:] = -prob.Minv @ prob.C
        lam, vec = np.linalg.eig(Z)
        P, X, kr = prob.select(lam[None], vec[None, :n, :], V)
        P, X, kr = P[0], X[0], kr[0]
        o = np.argsort(np.abs(P.imag) + 1e-12 * np.abs(P))
        self.pscale = max(float(np.max(np.abs(P))), 1e-12)
        return TrackState(P[o], X[:, o], kr[o], np.ones(n, bool))

    def _next_k(self, h: list[KStep], k: float, kr: float, it: int) -> float | None:
        """Next reduced frequency for one root, solving F(k) = k_root(k) - k = 0: successive
        substitution (Nastran's p-k) for two steps, then secant steps; regula falsi (Illinois)
        inside a sign-change bracket. None when the bracket is below the tolerance: the iteration
        stops there, and the root is a root only if solving again at its final k confirms it
        (:meth:`_confirmed`): a shrinking bracket is not taken for a kink of Q(k)."""
        lo = [x for x in h if x.F > 0]
        hi = [x for x in h if x.F < 0]
        knew = kr
        if lo and hi:
            a = lo[-1]
            b = hi[-1]
            if abs(b.k - a.k) <= self.eps * max(abs(a.k), abs(b.k), 1e-3):
                return None
            fa, fb = a.F, b.F
            # Illinois: scale down the value of the end kept m times in a row; bisect after 4
            sgn = h[-1].F > 0
            m = 0
            for x in reversed(h):
                if (x.F > 0) != sgn:
                    break
                m += 1
            if m >= 4:
                return 0.5 * (a.k + b.k)
            if m >= 2:
                if sgn:
                    fb *= 0.5 ** (m - 1)
                else:
                    fa *= 0.5 ** (m - 1)
            knew = a.k - fa * (b.k - a.k) / (fb - fa)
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

    def _iterate(self, V: float, ref: TrackState, roots: Sequence[int] | None = None
                 ) -> tuple[list[Root], bool]:
        """Iterate every root's reduced frequency from its reference; returns, per root, the
        fixed point found (p, vector, k, converged), and whether a root became non-oscillatory
        (such a root stops: its fixed points are the zero-frequency eigenvalues at k = 0)."""
        prob = self.prob
        nr = ref.p.shape[0]
        k = ref.k.astype(float).copy()
        hist: dict[int, list[KStep]] = {j: [] for j in range(nr)}
        res: list[Root | None] = [None] * nr
        active = list(range(nr)) if roots is None else list(roots)
        it = 0
        went_real = False
        cur_p, cur_vec = ref.p.copy(), ref.vec.copy()   # each root's latest iterate (branch continuity)
        while active and it < self.max_iter:
            P, X, KR = prob.eig(V, k[active])
            still = []
            for a, j in enumerate(active):
                c = assignment_cost(cur_vec, cur_p, P[a], X[a], self.pscale)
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
                    hist[j].append(KStep(k[j], F))
                    knew = self._next_k(hist[j], k[j], kr, it)   # None: bracket below tolerance
                cur_p[j], cur_vec[:, j] = P[a, sel], X[a][:, sel]
                # converged (confirmed below), or the last iterate, not converged
                res[j] = Root(complex(P[a, sel]), X[a][:, sel].copy(), kr, knew is None)
                if knew is not None:
                    k[j] = knew
                    still.append(j)
            active = still
            it += 1
        return self._confirmed(V, res, cur_p, cur_vec), went_real

    def _confirmed(self, V: float, res: list[Root | None], cur_p: np.ndarray, cur_vec: np.ndarray) -> list[Root]:
        """The roots whose iteration stopped, each solved again at its final reduced frequency: a
        root is converged only when the eigenvalue there (the same branch, chosen as in the
        iteration) has the same reduced frequency to EPS; then that eigenvalue is reported."""
        prob = self.prob
        idx = [j for j, r in enumerate(res) if r is not None and r.converged]
        if not idx or prob.method == "K":
            return [r for r in res if r is not None]
        kk = np.array([res[j].k for j in idx])   # type: ignore[union-attr]
        P, X, KR = prob.eig(V, kk)
        for a, j in enumerate(idx):
            c = assignment_cost(cur_vec, cur_p, P[a], X[a], self.pscale)
            rows, cols = linear_sum_assignment(c)
            sel = cols[np.flatnonzero(rows == j)[0]]
            kr = float(KR[a, sel])
            ok = P[a, sel].imag > 0 and abs(kr - kk[a]) <= self.eps * max(kr, kk[a], 1e-3)
            res[j] = Root(complex(P[a, sel]), X[a][:, sel].copy(), kr, bool(ok)) if ok else \
                res[j]._replace(converged=False)  # type: ignore[union-attr]
        return [r for r in res if r is not None]

    def solve(self, V: float, ref: TrackState, roots: Sequence[int] | None = None) -> TrackState:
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
                    pool.append(Root(complex(P0[0, i]), X0[0][:, i].copy(), 0.0, True))
        # unique fixed points
        uniq: list[Root] = []
        for cand in pool:
            dup = False
            for m, u in enumerate(uniq):
                if abs(cand.p - u.p) <= 1e-7 * max(abs(u.p), 1e-3 * self.pscale) and \
                        abs(np.vdot(cand.vec, u.vec)) ** 2 > 0.99:
                    if cand.converged and not u.converged:
                        uniq[m] = cand
                    dup = True
                    break
            if not dup:
                uniq.append(cand)
        Pp = np.array([u.p for u in uniq])
        Xp = np.array([u.vec for u in uniq]).T
        rsel = np.arange(nr) if roots is None else np.asarray(list(roots))
        cost = assignment_cost(ref.vec[:, rsel], ref.p[rsel], Pp, Xp, self.pscale)
        cost += np.array([0.0 if u.converged else 5.0 for u in uniq])[None, :]   # prefer converged roots
        if len(uniq) < len(rsel):     # cannot happen with the k = 0 roots; keep the references then
            pad = len(rsel) - len(uniq)
            cost = np.hstack([cost, np.full((len(rsel), pad), 50.0)])
        rows, cols = linear_sum_assignment(cost)
        out = TrackState(ref.p.copy(), ref.vec.copy(), ref.k.copy(), ref.conv.copy())
        out.conv[rsel] = False
        for r, c in zip(rows, cols, strict=True):
            if c < len(uniq):
                j = rsel[r]
                out.p[j], out.vec[:, j], out.k[j], out.conv[j] = uniq[c]
        return out
