"""The flutter eigenproblem of one method (p-k, g, K) at an airspeed and reduced frequencies.

See the package docstring for the equations and the damping convention.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ...errors import NumericalCheckError

METHODS = ("PK", "G", "K")
_K_FLOOR = 1e-4   # reduced frequency below which Im Q / k is taken at this k (aero damping limit)


def system_matrices(structure_or_matrices: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GM, GK, GC (n, n) of a Structure, a mapping with those keys or a tuple (GM, GK[, GC])."""
    s = structure_or_matrices
    if isinstance(s, Mapping):
        M, K, C = s["GM"], s["GK"], s.get("GC")
    elif isinstance(s, tuple | list):
        M, K = s[0], s[1]
        C = s[2] if len(s) > 2 else None
    else:
        M, K, C = s.GM, s.GK, getattr(s, "GC", None)
    # complex matrices are kept (a describing function's complex stiffness)
    dt = complex if any(np.iscomplexobj(a) for a in (M, K, C) if a is not None) else float
    M = np.atleast_2d(np.asarray(M, dtype=dt))
    K = np.atleast_2d(np.asarray(K, dtype=dt))
    C = np.zeros_like(M) if C is None else np.atleast_2d(np.asarray(C, dtype=dt))
    n = M.shape[0]
    if M.shape != (n, n) or K.shape != (n, n) or C.shape != (n, n):
        raise ValueError("GM, GK and GC must be square and of the same size")
    return M, K, C


class EigenProblem:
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
        P, _, KR = self.select(lam * scale, None, V)     # physical p, 1/s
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
            return self.select(lam * scale, vec[:, :n, :], V)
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

    def select(self, lam: np.ndarray, vec: np.ndarray | None, V: float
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



def damping_of(p: np.ndarray, V: float, L: float) -> np.ndarray:
    """g = 2 Re p / Im p; for a zero-frequency root 2 Re(p) L / V."""
    p = np.asarray(p)
    osc = p.imag > 0
    g = np.empty(p.shape)
    g[osc] = 2.0 * p.real[osc] / p.imag[osc]
    g[~osc] = 2.0 * p.real[~osc] * L / V
    return g
