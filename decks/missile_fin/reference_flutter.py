"""Independent reference flutter solution of the missile modal model (numpy / scipy only).

Shares no code with ``dynresp_py``. Exact Theodorsen strips (Hankel functions), p-k method in
Nastran's form, roots tracked by continuation; used to design the model (make_model.py) and in
the tests as an independent check of ``dynresp flutter`` / ``dynresp run`` on this model.

Strip forces per unit span (Theodorsen; h positive down, alpha nose-up about the axis at
``a b`` aft of mid-chord, lift L positive up, moment M nose-up)::

    w = h' + V alpha + b (1/2 - a) alpha'
    L = pi rho b^2 (h'' + V alpha' - b a alpha'') + 2 pi rho V b C(k) w
    M = pi rho b^2 (b a h'' - V b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha'')
        + 2 pi rho V b^2 (a + 1/2) C(k) w

Generalized forces: F_h = -L, F_alpha = M.

Two solutions, both independent of the solver:

* :func:`jones_state_space` / :func:`flutter_speed_jones`: the exact state-space model with
  R.T. Jones' two-lag approximation of C(k) per strip; stability from its eigenvalues (no root
  tracking), flutter speed by bisection on the largest real part.
* :func:`flutter_point`: the exact-Theodorsen flutter point, det A(i omega, V) = 0 solved for
  (V, omega) from the Jones estimate.
"""

from __future__ import annotations

import numpy as np
from scipy.special import hankel2


def theodorsen(k: np.ndarray | float) -> np.ndarray:
    """Theodorsen's function C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k)); C(0) = 1."""
    k = np.atleast_1d(np.asarray(k, float))
    out = np.ones(k.shape, complex)
    nz = k > 0
    h1 = hankel2(1, k[nz])
    h0 = hankel2(0, k[nz])
    out[nz] = h1 / (h1 + 1j * h0)
    return out


def strip_matrix(omega: float, V: float, rho: float, b: float, a: float) -> np.ndarray:
    """2x2 complex D with [F_h, F_alpha] = D [h, alpha] per unit span at frequency omega."""
    k = omega * b / V
    C = theodorsen(k)[0]
    s = 1j * omega
    # w = (s) h + (V + b (1/2 - a) s) alpha
    wh, wa = s, V + b * (0.5 - a) * s
    Lh = np.pi * rho * b**2 * s**2 + 2 * np.pi * rho * V * b * C * wh
    La = np.pi * rho * b**2 * (V * s - b * a * s**2) + 2 * np.pi * rho * V * b * C * wa
    Mh = np.pi * rho * b**2 * (b * a * s**2) + 2 * np.pi * rho * V * b**2 * (a + 0.5) * C * wh
    Ma = np.pi * rho * b**2 * (-V * b * (0.5 - a) * s - b**2 * (0.125 + a**2) * s**2) \
        + 2 * np.pi * rho * V * b**2 * (a + 0.5) * C * wa
    return np.array([[-Lh, -La], [Mh, Ma]])


class StripModel:
    """Modal aero of a list of strips: rows (2, n) per strip, with b, a, width."""

    def __init__(self, rows: list[np.ndarray], b: list[float], a: list[float], width: list[float]):
        self.rows = rows
        self.b = b
        self.a = a
        self.width = width

    def force(self, omega: float, V: float, rho: float) -> np.ndarray:
        """Generalized aerodynamic force matrix F(omega) (n, n): GF = F xi."""
        n = self.rows[0].shape[1]
        F = np.zeros((n, n), complex)
        for R, b, a, w in zip(self.rows, self.b, self.a, self.width, strict=True):
            F += w * R.T @ strip_matrix(omega, V, rho, b, a) @ R
        return F


def pk(GM, GC, GK, aero: StripModel, rho: float, velocities, n_iter: int = 40):
    """p-k (Nastran form): (p^2 GM + p (GC - F_I/omega) + GK - F_R) x = 0, iterated on omega.

    Returns damping g (nv, n) and frequency Hz (nv, n); roots follow their starting mode by
    continuation in velocity (each root iterated from its previous frequency and matched by
    eigenvector correlation).
    """
    n = GM.shape[0]
    lam0, vec0 = np.linalg.eig(np.linalg.solve(GM, GK))
    order = np.argsort(lam0.real)
    w_prev = np.sqrt(np.abs(lam0.real[order]))
    v_prev = [vec0[:, order[j]] for j in range(n)]
    gs = np.zeros((len(velocities), n))
    fs = np.zeros((len(velocities), n))
    Minv = np.linalg.inv(GM)
    for iv, V in enumerate(velocities):
        for j in range(n):
            w = max(w_prev[j], 1e-3)
            vref = v_prev[j]
            for _ in range(n_iter):
                F = aero.force(w, V, rho)
                Bm = GC - F.imag / w
                Km = GK - F.real
                A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Km, -Minv @ Bm]])
                ev, evec = np.linalg.eig(A)
                up = ev.imag > 1e-9
                cand = np.where(up)[0]
                xs = evec[:n, cand]
                mac = np.abs(xs.conj().T @ vref) ** 2 / (np.sum(np.abs(xs) ** 2, 0) * (np.abs(vref) ** 2).sum())
                score = mac - 0.2 * np.abs(ev.imag[cand] - w) / max(w, 1.0)
                c = cand[np.argmax(score)]
                w_new = ev.imag[c]
                p = ev[c]
                if abs(w_new - w) < 1e-7 * max(w, 1.0):
                    w = w_new
                    break
                w = 0.5 * (w + w_new)
            vref = evec[:n, c]
            gs[iv, j] = 2 * p.real / p.imag
            fs[iv, j] = p.imag / (2 * np.pi)
            w_prev[j] = w
            v_prev[j] = vref
    return gs, fs


def crossings(velocities, g, f):
    """Each g crossing from negative to positive: (V, f Hz, root), linearly interpolated."""
    out = []
    for j in range(g.shape[1]):
        for i in range(len(velocities) - 1):
            if g[i, j] < 0 <= g[i + 1, j]:
                t = -g[i, j] / (g[i + 1, j] - g[i, j])
                out.append((velocities[i] + t * (velocities[i + 1] - velocities[i]),
                            f[i, j] + t * (f[i + 1, j] - f[i, j]), j))
    return sorted(out)


def flutter_point(GM, GC, GK, aero: StripModel, rho: float, V0: float, f0: float):
    """Refine a flutter point: solve det(-w^2 GM + i w GC + GK - F(w, V)) = 0 for (V, w).

    Newton on the smallest singular... here: on the eigenvalue of the matrix pencil closest to 0.
    Returns (V, f Hz).
    """
    from scipy.optimize import fsolve

    def res(z):
        V, w = z
        A = -w**2 * GM + 1j * w * GC + GK - aero.force(w, V, rho)
        # the eigenvalue of A GM^-1 smallest in modulus: zero at flutter
        ev = np.linalg.eigvals(A @ np.linalg.inv(GM))
        e = ev[np.argmin(np.abs(ev))]
        return [e.real, e.imag]

    V, w = fsolve(res, [V0, 2 * np.pi * f0], xtol=1e-10)
    return float(V), float(w / (2 * np.pi))


JONES = ((0.165, 0.0455), (0.335, 0.3))


def jones_state_space(GM, GC, GK, aero: StripModel, rho: float, V: float) -> np.ndarray:
    """First-order system matrix of the modal model with Jones-lag strip aerodynamics.

    State: [xi, xi', x_(strip, lag)]; x' = -beta V/b x + w; C[w] = w/2 + sum A beta V/b x.
    """
    n = GM.shape[0]
    Ma = np.zeros((n, n))
    Ba = np.zeros((n, n))
    Ka = np.zeros((n, n))
    lag_rows = []  # (c vector, w_d, w_s, b)
    for R, b, a, width in zip(aero.rows, aero.b, aero.a, aero.width, strict=True):
        Rh, Ra = R[0], R[1]
        pr = np.pi * rho * b**2
        Ma += width * (-pr * np.outer(Rh, Rh - b * a * Ra) + pr * np.outer(Ra, b * a * Rh - b**2 * (0.125 + a**2) * Ra))
        Ba += width * (-pr * V * np.outer(Rh, Ra) - pr * V * b * (0.5 - a) * np.outer(Ra, Ra))
        c = width * 2 * np.pi * rho * V * b * (-Rh + b * (a + 0.5) * Ra)
        wd = Rh + b * (0.5 - a) * Ra
        ws = V * Ra
        Ba += 0.5 * np.outer(c, wd)
        Ka += 0.5 * np.outer(c, ws)
        lag_rows.append((c, wd, ws, b))
    nl = 2 * len(lag_rows)
    N = 2 * n + nl
    A = np.zeros((N, N))
    Mt = GM - Ma
    Minv = np.linalg.inv(Mt)
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = Minv @ (-GK + Ka)
    A[n:2 * n, n:2 * n] = Minv @ (-GC + Ba)
    for s, (c, wd, ws, b) in enumerate(lag_rows):
        for j, (Aj, bj) in enumerate(JONES):
            col = 2 * n + 2 * s + j
            A[n:2 * n, col] = Minv @ (c * Aj * bj * V / b)
            A[col, :n] = ws
            A[col, n:2 * n] = wd
            A[col, col] = -bj * V / b
    return A


def growth_rate(GM, GC, GK, aero: StripModel, rho: float, V: float) -> tuple[float, float]:
    """Largest real part of the eigenvalues (1/s) and the frequency (Hz) of that root."""
    ev = np.linalg.eigvals(jones_state_space(GM, GC, GK, aero, rho, V))
    osc = ev[np.abs(ev.imag) > 1.0]
    e = osc[np.argmax(osc.real)]
    return float(e.real), float(abs(e.imag) / (2 * np.pi))


def flutter_speed_jones(GM, GC, GK, aero: StripModel, rho: float, v_low: float, v_high: float,
                        tol: float = 0.05) -> tuple[float, float]:
    """Bisection on the largest real part of the Jones state-space model: (V_F, f_F Hz)."""
    if growth_rate(GM, GC, GK, aero, rho, v_low)[0] >= 0:
        raise ValueError("unstable at v_low")
    if growth_rate(GM, GC, GK, aero, rho, v_high)[0] < 0:
        return float("nan"), float("nan")
    lo, hi = v_low, v_high
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if growth_rate(GM, GC, GK, aero, rho, mid)[0] < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), growth_rate(GM, GC, GK, aero, rho, hi)[1]


def flutter_exact(GM, GC, GK, aero: StripModel, rho: float, v_low: float, v_high: float):
    """Exact-Theodorsen flutter point (V, f Hz), started from the Jones-lag estimate."""
    V0, f0 = flutter_speed_jones(GM, GC, GK, aero, rho, v_low, v_high, tol=0.5)
    if not np.isfinite(V0):
        return V0, f0
    return flutter_point(GM, GC, GK, aero, rho, V0, f0)


def read_modal_deck(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, StripModel, float]:
    """The modal model exactly as a free-field deck of this folder writes it (numpy only).

    A reader of the few free-field cards the missile-fin decks hold, independent of
    ``dynresp_py``: INCLUDE (relative to the deck), MODE (MID, FREQ Hz, GENM, ZETA), PHI rows
    with comma continuations, STRIPTH (B, A, WIDTH, plunge and pitch rows), CMASS2/CELAS2 on
    one DOF, AERO (density). Returns ``GM, GC, GK, strips, rho`` in the deck's units (SI):
    ``GM = diag(GENM) + sum M r r^T``, ``GK = diag(GENM w^2) + sum K r r^T``,
    ``GC = diag(2 ZETA GENM w)``, with ``r`` the PHI row of the DOF. Used by the tests so that
    the reference solves the same equations as ``dynresp flutter`` on that deck (the decks'
    numbers come from an eigen solution whose last digits depend on the LAPACK build).
    """
    from pathlib import Path

    cards: list[list[str]] = []

    def read(p: Path) -> None:
        for raw in p.read_text().splitlines():
            line = raw.split("$", 1)[0].rstrip()
            if not line:
                continue
            if line.upper().startswith("INCLUDE"):
                read(p.parent / line.split("'")[1])
            elif line.startswith(","):
                cards[-1].extend(f.strip() for f in line.split(",")[1:])
            else:
                cards.append([f.strip() for f in line.split(",")])

    read(Path(path))
    modes = sorted((int(c[1]), float(c[2]), float(c[3]), float(c[4])) for c in cards if c[0] == "MODE")
    w = np.array([2 * np.pi * m[1] for m in modes])
    genm = np.array([m[2] for m in modes])
    zeta = np.array([m[3] for m in modes])
    phi = {(int(c[1]), int(c[2])): np.array([float(x) for x in c[3:] if x]) for c in cards if c[0] == "PHI"}
    GM = np.diag(genm)
    GK = np.diag(genm * w**2)
    GC = np.diag(2 * zeta * genm * w)
    rho = float("nan")
    rows, bs, as_, widths = [], [], [], []
    for c in cards:
        if c[0] in ("CMASS2", "CELAS2"):
            r = phi[(int(c[3]), int(c[4]))]
            (GM if c[0] == "CMASS2" else GK)[:] += float(c[2]) * np.outer(r, r)
        elif c[0] == "STRIPTH":
            rows.append(np.vstack([phi[(int(c[5]), int(c[6]))], phi[(int(c[7]), int(c[8]))]]))
            bs.append(float(c[2]))
            as_.append(float(c[3]))
            widths.append(float(c[4]))
        elif c[0] == "AERO":
            rho = float(c[3])
    return GM, GC, GK, StripModel(rows, bs, as_, widths), rho
