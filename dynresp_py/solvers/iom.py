"""The Increased Order Model solver (paper section 2.2).

1. The linear block in the frequency domain: at the FFT frequencies omega_k = 2 pi k /(N DT),
   ``A(i omega) = -omega^2 GM + i omega GC + GK - q Q(i k)`` is solved for the actuator
   columns B (the loop's inputs) and the DFORCE directions, exactly at the frequencies where they
   vary fast and by interpolation elsewhere (``solve_responses``). Only these columns are kept,
   and only at the solved frequencies (``FrequencyResponses``; never N x n x n).
2. The loop's FRFs ``Y_LU = C A^-1 B`` (sensor rows C, times (i omega)^order for VELO/ACCE)
   and the sensors' response to the external forces ``y_L``.
3. Impulse responses and ``y_L(t)`` by IFFT.
4. The time march (``march.py``) with the nonlinear block.
5. The final response rebuilt in the frequency domain from the actuator inputs:
   ``X = A^-1 (F + B U)``, ``xi = IFFT(X)``, a block of modes at a time.

``LinearBlock`` holds steps 1-3; runs that share the structure, aerodynamics, flight
condition, window, sensors, actuators and force DOFs reuse it (``LinearBlockCache``).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import hashlib
import math
import time as _time
import weakref
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft
from numba import njit

from ..aero.base import q_terms
from ..errors import DeckError, NumericalCheckError
from ..heap import keep_heap
from ..model.model import Model
from ..nonlinear.elements import apply_preloads, compile_graph, reset_users
from ..result import Result
from . import diagnostics
from .dense import lu_solve_lanes
from .march import kernel_spectra, march, march_batch

CHUNK_BYTES = 64 * 2**20


@dataclass
class LinearBlock:
    """The frequency-domain solution of the linear block for one model's loop."""

    omega: np.ndarray  # (nf,) rad/s
    frf: FrequencyResponses  # A^-1 [B | phi_d] (nf, n, na + nd), held at the exactly solved frequencies
    na: int  # actuator columns (the first na of frf), then one per distinct DFORCE DOF
    force_dofs: list[tuple[int, int]]
    ylu: np.ndarray  # (nf, ns, na)
    yld: np.ndarray  # (nf, ns, nd) the sensors' displacements C A^-1 phi_d
    h: np.ndarray  # (N, ns, na) impulse responses, actuator input -> sensor displacement, per input sample
    h_coll: np.ndarray  # (N, na + nd) collocated impulse responses (for the stability check)
    crows: np.ndarray  # (ns, n) sensor rows
    orders: np.ndarray  # (ns,)
    k_needed: float
    aero_warnings: list[str]
    core: diagnostics.CoreVerdict | None = None  # core-stability verdict (depends on the block only)
    spectra: dict = field(default_factory=dict)  # the march's FFTs of h per convolution length (march.py; N: the FRF)

    @property
    def xb(self) -> np.ndarray:
        """A^-1 B (nf, n, na) at every frequency: a read-only view of the kept expansion, or (beyond
        FULL_BYTES) formed on each access, which a long run's rebuild never does."""
        return self.frf.full()[:, :, :self.na]

    @property
    def xd(self) -> np.ndarray:
        """A^-1 phi_d (nf, n, nd) for each distinct DFORCE DOF at every frequency (as ``xb``)."""
        return self.frf.full()[:, :, self.na:]

    def sensor_displacements(self, x: np.ndarray) -> np.ndarray:
        """The sensors' displacement spectra (nf, ns) of modal spectra x (nf, n)."""
        y = np.zeros((x.shape[0], self.crows.shape[0]), dtype=complex)
        for j, row in enumerate(self.crows):
            for i in np.nonzero(row)[0]:  # a few multiply-adds (no BLAS call for a tiny product)
                y[:, j] += row[i] * x[:, i]
        return y


def derivative_factors(omega: np.ndarray, orders: np.ndarray) -> np.ndarray:
    """(i omega)^order for each sensor (nf, ns): 1 for DISP, i omega for VELO, -omega^2 for ACCE."""
    w = np.ones((omega.size, orders.size), dtype=complex)
    for j, o in enumerate(orders):
        if o == 1:
            w[:, j] = 1j * omega
        elif o == 2:
            w[:, j] = -(omega**2)
    return w


def _hash(*arrays: object) -> str:
    m = hashlib.sha1()
    for a in arrays:
        if isinstance(a, np.ndarray):
            m.update(str(a.shape).encode())
            m.update(np.ascontiguousarray(a).tobytes())
        else:
            m.update(repr(a).encode())
    return m.hexdigest()


def _loop_arrays(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, int]], np.ndarray]:
    """The loop's sensor rows C (ns, n) and orders (ns,), actuator columns B (n, na), the distinct
    DFORCE DOFs (sorted) and their PHI columns (n, nd): what the linear block is solved for."""
    st, g = model.structure, model.graph
    n = st.n
    crows = np.array([s.row for s in g.sensors]) if g.sensors else np.zeros((0, n))
    orders = np.array([s.order for s in g.sensors], dtype=int)
    bcols = np.array([a.column for a in g.actuators]).T if g.actuators else np.zeros((n, 0))
    fdofs = sorted({f.dof for f in model.forces})
    dcols = np.array([st.phi[d] for d in fdofs]).T if fdofs else np.zeros((n, 0))
    return crows, orders, bcols, fdofs, dcols


def linear_block_key(model: Model) -> str:
    """What the linear block depends on, hashed (structure, aero, flight condition, window, loop DOFs)."""
    st, w = model.structure, model.window
    aero_key = None
    if model.aero is not None:
        ck = getattr(model.aero, "cache_key", None)
        aero_key = ck() if callable(ck) else id(model.aero)
    crows, orders, bcols, _, dcols = _loop_arrays(model)
    return _hash(st.GM, st.GK, st.GC, aero_key, model.velocity, model.density, model.refc,
                 w.n if w else 0, w.dt if w else 0, crows, orders, bcols, dcols)


FRF_TOL = 1e-8
"""Relative accuracy of the frequency responses between exactly solved frequencies (see
:func:`solve_linear_block`): far below the IOM's own discretization error (~1e-4 nRMS)."""
ADAPTIVE_MIN_MODES = 6
"""Below this many modes an exact solve costs less than the interpolation's bookkeeping."""
COARSE_STRIDE = 256
"""The first grid of exactly solved frequencies: every ``COARSE_STRIDE``-th FFT frequency."""
INTERP_POINTS = 8
"""The interpolant between exactly solved frequencies: the polynomial (degree 7) through the
``INTERP_POINTS`` nearest solved ones, half on each side where there are. Its error falls
2^8 = 256x per halving of the spacing where the responses are smooth."""


LANES_BYTES = 64 * 2**20
"""The linear block solves up to ``LANES`` frequencies side by side (:func:`.dense.lu_solve_lanes`),
fewer where their systems would hold more than this many bytes (measured on random systems: 64
lanes fastest from 2 to 200 modes, 1.3x to 1.9x the one-at-a-time solve; the cap gives 16 at 500)."""
LANES = 64


def _lanes(n: int, m: int) -> int:
    """How many frequencies the kernel solves side by side for n modes and m right-hand sides."""
    return max(4, min(LANES, LANES_BYTES // (16 * n * (n + m))))


@njit(cache=True, error_model="numpy")
def _fill_lanes(omega: np.ndarray, f0: int, GM: np.ndarray, GC: np.ndarray, GK: np.ndarray, coef: np.ndarray,
                idx: np.ndarray, Bre: np.ndarray, Bim: np.ndarray, q: float, rhs: np.ndarray, Ar: np.ndarray,
                Ai: np.ndarray) -> int:  # pragma: no cover (compiled)
    """[A(i omega_f) | rhs] of frequencies f0, f0 + 1, .. side by side in the lanes of Ar + i Ai
    (n, n + m, F): A = -w^2 GM + i w GC + GK - q sum_t coef[f, t] (Bre + i Bim)[idx[f, t]] (``Bim``
    with 0 matrices when B is real). Returns the number of lanes filled (F, or fewer at the end)."""
    n, nw, F = Ar.shape
    m = nw - n
    L = min(F, omega.size - f0)
    w = np.empty(L)
    w2 = np.empty(L)
    for f in range(L):
        w[f] = omega[f0 + f]
        w2[f] = w[f] * w[f]
    for i in range(n):
        for j in range(n):
            gk, gm, gc = GK[i, j], GM[i, j], GC[i, j]
            for f in range(L):
                Ar[i, j, f] = gk - w2[f] * gm
                Ai[i, j, f] = w[f] * gc
        for j in range(m):
            for f in range(L):
                Ar[i, n + j, f] = rhs[i, j]
                Ai[i, n + j, f] = 0.0
    has_im = Bim.shape[0] > 0
    cr = np.empty(L)
    ci = np.empty(L)
    b = np.empty(L, dtype=np.int64)
    for t in range(coef.shape[1]):
        for f in range(L):
            cf = q * coef[f0 + f, t]
            cr[f] = cf.real
            ci[f] = cf.imag
            b[f] = idx[f0 + f, t]
        for i in range(n):
            for j in range(n):
                if has_im:
                    for f in range(L):
                        br = Bre[b[f], i, j]
                        bi = Bim[b[f], i, j]
                        Ar[i, j, f] -= cr[f] * br - ci[f] * bi
                        Ai[i, j, f] -= cr[f] * bi + ci[f] * br
                else:
                    for f in range(L):
                        br = Bre[b[f], i, j]
                        Ar[i, j, f] -= cr[f] * br
                        Ai[i, j, f] -= ci[f] * br
    return L


@njit(cache=True, error_model="numpy")
def _solve_stack(omega: np.ndarray, GM: np.ndarray, GC: np.ndarray, GK: np.ndarray, coef: np.ndarray,
                 idx: np.ndarray, Bre: np.ndarray, Bim: np.ndarray, q: float, rhs: np.ndarray,
                 X: np.ndarray, lanes: int) -> int:  # pragma: no cover (compiled)
    """X[f] = A(i omega_f)^-1 rhs with A = -omega^2 GM + i omega GC + GK - q sum_j coef[f, j] B[idx[f, j]]
    (the aerodynamic terms of :func:`dynresp_py.aero.base.q_terms`; coef has 0 columns without
    aerodynamics), B = Bre + i Bim (``Bim`` with 0 matrices when B is real, as for strips), ``lanes``
    frequencies at a time (no (nf, n, n) temporaries): :func:`_fill_lanes`, :func:`.dense.lu_solve_lanes`.
    Returns the index of the first A that is exactly singular or whose solution is not finite, or -1."""
    n, m = rhs.shape
    Ar = np.empty((n, n + m, lanes))
    Ai = np.empty((n, n + m, lanes))
    Xr = np.empty((n, m, lanes))
    Xi = np.empty((n, m, lanes))
    for f0 in range(0, omega.size, lanes):
        L = _fill_lanes(omega, f0, GM, GC, GK, coef, idx, Bre, Bim, q, rhs, Ar, Ai)
        bad = lu_solve_lanes(Ar, Ai, L, Xr, Xi)
        for f in range(L):
            for i in range(n):
                for j in range(m):
                    xr, xi = Xr[i, j, f], Xi[i, j, f]
                    if f == bad or not (np.isfinite(xr) and np.isfinite(xi)):
                        return f0 + f
                    X[f0 + f, i, j] = complex(xr, xi)
    return -1


_SPLIT: dict[int, tuple[weakref.ref, np.ndarray, np.ndarray]] = {}


def _split_terms(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The real and imaginary parts of the fixed matrices ``B`` of :func:`q_terms` as contiguous
    float arrays (``Bim`` with 0 matrices when B is real, as for strips). An aerodynamic model that
    returns the same ``B`` on every call (a table's spline coefficients, a strip set's modal
    matrices) has it split once; the parts are dropped with ``B``."""
    hit = _SPLIT.get(id(B))
    if hit is not None and hit[0]() is B:
        return hit[1], hit[2]
    n = B.shape[1]
    Bre = np.ascontiguousarray(B.real, dtype=float)
    Bim = np.ascontiguousarray(B.imag, dtype=float) if np.iscomplexobj(B) and B.imag.any() \
        else np.zeros((0, n, n))
    _SPLIT[id(B)] = (weakref.ref(B), Bre, Bim)
    weakref.finalize(B, _SPLIT.pop, id(B), None)
    return Bre, Bim


class _Solver:
    """Exact solves of the linear block at chosen FFT frequencies (aero evaluated only there)."""

    def __init__(self, model: Model, omega: np.ndarray, rhs: np.ndarray) -> None:
        st = model.structure
        self.model, self.omega, self.rhs = model, omega, np.ascontiguousarray(rhs, dtype=float)
        self.GM, self.GC, self.GK = (np.ascontiguousarray(a, dtype=float) for a in (st.GM, st.GC, st.GK))
        self.q = model.q
        self.aero = model.aero if (model.aero is not None and self.q > 0.0) else None
        self.n = st.n
        self.chunk = max(16, int(CHUNK_BYTES // (16 * self.n * self.n)))
        self.lanes = _lanes(self.n, self.rhs.shape[1])  # at most: a short call allocates fewer
        self.count = 0

    def __call__(self, idx: np.ndarray) -> np.ndarray:
        """A^-1 rhs (idx.size, n, m) at the frequencies omega[idx]; NumericalCheckError when A is singular."""
        n, m = self.n, self.rhs.shape[1]
        X = np.empty((idx.size, n, m), dtype=complex)
        for i0 in range(0, idx.size, self.chunk):
            sel = idx[i0:i0 + self.chunk]
            om = self.omega[sel]
            if self.aero is not None:
                c, ti, B = q_terms(self.aero, om * self.model.refc / (2.0 * self.model.velocity))
            else:
                c, ti, B = (np.zeros((sel.size, 0), dtype=complex), np.zeros((sel.size, 0), dtype=np.int64),
                            np.zeros((0, n, n), dtype=complex))
            Bre, Bim = _split_terms(B)
            out = X[i0:i0 + sel.size]  # a contiguous view: the kernel writes there
            bad = _solve_stack(om, self.GM, self.GC, self.GK, np.ascontiguousarray(c, dtype=complex),
                               np.ascontiguousarray(ti, dtype=np.int64), Bre, Bim, self.q, self.rhs, out,
                               max(1, min(self.lanes, sel.size)))
            if bad >= 0:
                raise NumericalCheckError(
                    f"the linear block A(i omega) is singular at {om[bad] / (2 * np.pi):.4g} Hz"
                    + (" (omega = 0: a mode with no stiffness; add a fictitious spring with CELAS2 and cancel "
                       "it with a GAIN in the loop until the SWITCH)" if om[bad] == 0 else ""),
                    check="linear_block_singular")
            self.count += sel.size
        return X


@njit(cache=True, error_model="numpy")
def _stencils(known: np.ndarray, at: np.ndarray, npt: int) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """For each index at[i]: the position ``start[i]`` in the sorted ``known`` of the first of the
    ``npt`` known indices nearest it (npt / 2 each side where there are) and the weights
    ``wts[i]`` (npt,) of the polynomial through them (Lagrange), evaluated at at[i]."""
    nk = known.size
    h = npt // 2
    start = np.empty(at.size, dtype=np.int64)
    wts = np.empty((at.size, npt))
    for i in range(at.size):
        t = float(at[i])
        lo = 0
        hi = nk
        while lo < hi:  # first known index >= at[i]
            mid = (lo + hi) // 2
            if known[mid] < at[i]:
                lo = mid + 1
            else:
                hi = mid
        j = min(max(lo - h, 0), nk - npt)
        start[i] = j
        for p in range(npt):
            wp = 1.0
            xp = float(known[j + p])
            for q in range(npt):
                if q != p:
                    xq = float(known[j + q])
                    wp *= (t - xq) / (xp - xq)
            wts[i, p] = wp
    return start, wts


@njit(cache=True, error_model="numpy")
def _apply_stencils(vals: np.ndarray, start: np.ndarray, wts: np.ndarray, out: np.ndarray,
                    rows: np.ndarray) -> None:  # pragma: no cover (compiled)
    """out[rows[i], c] = sum_p wts[i, p] vals[start[i] + p, c] (vals: the values at the known indices;
    ``out`` is another array). Real arrays: complex values go in as their float views (``_interpolate``),
    a real weight times a complex value being its parts times the weight (2.3x faster on the fin's
    responses than the complex loop, the same bits)."""
    npt = wts.shape[1]
    nc = vals.shape[1]
    for i in range(start.size):
        r = rows[i]
        j = start[i]
        w = wts[i, 0]
        for c in range(nc):  # contiguous rows: the inner loops run along the columns
            out[r, c] = w * vals[j, c]
        for p in range(1, npt):
            w = wts[i, p]
            for c in range(nc):
                out[r, c] += w * vals[j + p, c]


def _interpolate(vals: np.ndarray, start: np.ndarray, wts: np.ndarray, out: np.ndarray, rows: np.ndarray) -> None:
    """:func:`_apply_stencils` of complex ``vals`` (nk, c) into the complex ``out`` (nf, c), both C-contiguous."""
    _apply_stencils(vals.view(np.float64), start, wts, out.view(np.float64), rows)


FULL_BYTES = 64 * 2**20
"""Responses of at most this many bytes at every frequency (nf n m complex) are expanded once and
kept (the runs of a study share the block); larger ones are interpolated on each use, a block of
modes at a time."""


@njit(cache=True, error_model="numpy")
def _project_rows(rows: np.ndarray, V: np.ndarray, c0: int, c1: int) -> np.ndarray:  # pragma: no cover (compiled)
    """``out[f, i, c] = sum_j rows[i, j] V[f, j, c0 + c]`` (nf, r, c1 - c0) for real rows (r, n) and
    complex V (nf, n, m), skipping the rows' zeros (a sensor row holds a few modes' shapes). A loop:
    numpy's einsum and matmul take a slow path for a stack of tiny complex products."""
    nf, n = V.shape[0], V.shape[1]
    r = rows.shape[0]
    out = np.zeros((nf, r, c1 - c0), dtype=np.complex128)
    for f in range(nf):  # one frequency's (n, m) block at a time: V is read once
        for i in range(r):
            for j in range(n):
                w = rows[i, j]
                if w != 0.0:
                    for c in range(c1 - c0):
                        out[f, i, c] += w * V[f, j, c0 + c]
    return out


@njit(cache=True, error_model="numpy")
def _project_diagonal(rows: np.ndarray, V: np.ndarray) -> np.ndarray:  # pragma: no cover (compiled)
    """``out[f, c] = sum_j rows[c, j] V[f, j, c]`` (nf, m) for real rows (m, n) and complex V (nf, n, m):
    each column of V seen through its own row (the collocated responses), as :func:`_project_rows`
    forms each entry (the rows' zeros skipped, in the same order)."""
    nf, n, m = V.shape
    out = np.zeros((nf, m), dtype=np.complex128)
    for f in range(nf):
        for c in range(m):
            for j in range(n):
                w = rows[c, j]
                if w != 0.0:
                    out[f, c] += w * V[f, j, c]
    return out


class FrequencyResponses:
    """``X = A(i omega)^-1 rhs`` (nf, n, m) on the FFT grid, held at the exactly solved frequencies
    (``known``, sorted, and ``values`` (nk, n, m)): elsewhere X is the polynomial through the
    ``INTERP_POINTS`` nearest solved frequencies (:func:`solve_responses`). Up to ``FULL_BYTES`` it
    is expanded once to every frequency and kept; beyond, it is formed when asked for, a few columns
    at a time, so that a long run never holds all of X."""

    def __init__(self, nf: int, known: np.ndarray, values: np.ndarray) -> None:
        self.nf = int(nf)
        self.known = np.ascontiguousarray(known, dtype=np.int64)
        self.values = values
        self.n, self.m = values.shape[1], values.shape[2]
        self._st: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._full: np.ndarray | None = None
        if self.known.size == self.nf:  # every frequency solved: the values are X
            self._full = values
        elif 16 * self.nf * self.n * self.m <= FULL_BYTES:
            self._full = self.expand(values)
        if self._full is not None:
            self._full.flags.writeable = False

    def _stencil(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frequencies not solved and their interpolation stencils (computed once)."""
        if self._st is None:
            mask = np.ones(self.nf, dtype=bool)
            mask[self.known] = False
            todo = np.nonzero(mask)[0].astype(np.int64)
            start, wts = _stencils(self.known, todo, INTERP_POINTS) if todo.size else (
                np.zeros(0, dtype=np.int64), np.zeros((0, INTERP_POINTS)))
            self._st = (todo, start, wts)
        return self._st

    def expand(self, vals: np.ndarray) -> np.ndarray:
        """Values (nk, ...) given at the solved frequencies, at every frequency (nf, ...)."""
        out = np.empty((self.nf,) + vals.shape[1:], dtype=complex)
        out[self.known] = vals
        todo, start, wts = self._stencil()
        if todo.size:
            _interpolate(np.ascontiguousarray(vals, dtype=complex).reshape(vals.shape[0], -1), start, wts,
                         out.reshape(self.nf, -1), todo)
        return out

    def full(self) -> np.ndarray:
        """X at every frequency (nf, n, m); read-only when it is the kept expansion."""
        return self._full if self._full is not None else self.expand(self.values)

    def columns(self, c0: int, c1: int, j: int) -> np.ndarray:
        """Modes c0..c1-1 of right-hand side j at every frequency (nf, c1 - c0), read-only."""
        if self._full is not None:
            return self._full[:, c0:c1, j]
        return self.expand(self.values[:, c0:c1, j])

    def project(self, rows: np.ndarray, cols: slice) -> np.ndarray:
        """``rows @ X[:, :, cols]`` at every frequency (nf, r, ncols) for real rows (r, n): projected at
        the solved frequencies, then interpolated (the interpolation is linear: the same to roundoff)."""
        P = _project_rows(rows, self.values, cols.start, cols.stop)
        return P if self.known.size == self.nf else self.expand(P)

    def project_diagonal(self, rows: np.ndarray) -> np.ndarray:
        """``rows[c] @ X[:, :, c]`` at every frequency (nf, m) for real rows (m, n): each right-hand
        side seen through its own row (as :meth:`project`, one call for all the columns)."""
        P = _project_diagonal(rows, self.values)
        return P if self.known.size == self.nf else self.expand(P)


def frequency_responses(model: Model, omega: np.ndarray, rhs: np.ndarray, tol: float = FRF_TOL,
                        stride: int = COARSE_STRIDE) -> tuple[np.ndarray, int]:
    """``X[f] = A(i omega_f)^-1 rhs`` (nf, n, m) at every frequency: :func:`solve_responses` expanded.
    Returns X and the number of frequencies solved exactly."""
    frf = solve_responses(model, omega, rhs, tol, stride)
    return frf.full(), (frf.known.size if frf.m else 0)


def solve_responses(model: Model, omega: np.ndarray, rhs: np.ndarray, tol: float = FRF_TOL,
                    stride: int = COARSE_STRIDE) -> FrequencyResponses:
    """``X[f] = A(i omega_f)^-1 rhs`` (n, m) at the uniform FFT frequencies ``omega`` (rad/s).

    Solved exactly on every ``stride``-th frequency, then refined by bisection: the midpoint of
    every interval is solved and compared with the interpolant through the coarser points; an
    interval whose midpoint misses by more than ``tol`` times the largest |X| of its column is split
    again, down to stride 1 (every frequency exact: the resonances). The remaining frequencies,
    where the responses are smooth, come from the interpolant through the nearest solved points;
    their error is below the midpoint test of the coarser level (a degree-7 polynomial's error
    falls 256x per halving). A resonance cannot hide between points: its tail decays like
    1/distance, far above ``tol``. The interpolant is the polynomial through the ``INTERP_POINTS``
    nearest solved points. Returns the solved frequencies (:class:`FrequencyResponses`; its
    ``known.size`` is the number solved exactly). ``stride=1`` solves all.
    """
    nf = omega.size
    n, m = model.structure.n, rhs.shape[1]
    solve = _Solver(model, omega, rhs)
    if m == 0:
        return FrequencyResponses(nf, np.arange(nf), np.zeros((nf, n, 0), dtype=complex))
    stride = max(1, min(int(stride), (nf - 1) // INTERP_POINTS))
    if stride <= 1 or n < ADAPTIVE_MIN_MODES:
        allf = np.arange(nf)
        return FrequencyResponses(nf, allf, solve(allf))
    known = np.unique(np.r_[np.arange(0, nf, stride), nf - 1]).astype(np.int64)
    vals = solve(known)
    scale = np.abs(vals).max(axis=(0, 1))  # per column: the largest |X| solved so far
    lo, hi = known[:-1], known[1:]  # the intervals still to test
    while lo.size:
        keep = hi - lo > 1
        lo, hi = lo[keep], hi[keep]
        if not lo.size:
            break
        mid = (lo + hi) // 2
        start, wts = _stencils(known, mid, INTERP_POINTS)
        guess = np.empty((mid.size, n * m), dtype=complex)
        _interpolate(vals.reshape(known.size, -1), start, wts, guess, np.arange(mid.size, dtype=np.int64))
        Xm = solve(mid)
        scale = np.maximum(scale, np.abs(Xm).max(axis=(0, 1)))
        bad = (np.abs(Xm - guess.reshape(Xm.shape)) / np.where(scale == 0, 1.0, scale)).max(axis=(1, 2)) > tol
        lo, hi = np.concatenate((lo[bad], mid[bad])), np.concatenate((mid[bad], hi[bad]))
        allk = np.concatenate((known, mid))
        order = np.argsort(allk, kind="stable")
        known, vals = allk[order], np.concatenate([vals, Xm])[order]
    return FrequencyResponses(nf, known, vals)


def solve_linear_block(model: Model, exact_all: bool = False) -> LinearBlock:
    """Steps 1-3 of the IOM for ``model`` (see the module docstring).

    The frequency responses come from :func:`solve_responses` (exact solves where they vary
    fast, the polynomial interpolant to ``FRF_TOL`` where they are smooth), kept at the solved
    frequencies only; ``exact_all=True`` solves at every FFT frequency (the reference the faster
    route is checked against).
    """
    w = model.window
    assert w is not None
    N, dt = w.n, w.dt
    omega = 2.0 * np.pi * np.arange(N // 2 + 1) / (N * dt)
    crows, orders, bcols, fdofs, dcols = _loop_arrays(model)
    rhs = np.concatenate([bcols, dcols], axis=1)
    na, nd = bcols.shape[1], dcols.shape[1]
    frf = solve_responses(model, omega, rhs, stride=1 if exact_all else COARSE_STRIDE)
    aero = model.aero if (model.aero is not None and model.q > 0.0) else None
    kmax = float(omega[-1] * model.refc / (2.0 * model.velocity)) if aero is not None else 0.0
    ns, m = crows.shape[0], na + nd
    P = frf.project(np.ascontiguousarray(crows.real, dtype=float), slice(0, m))  # (nf, ns, m)
    ylu_disp, yld = P[:, :, :na], P[:, :, na:]
    ylu = ylu_disp * derivative_factors(omega, orders)[:, :, None]
    # collocated responses (each actuator and force direction seen at its own DOF): a mode that the
    # run excites shows in them, so their anticausal part reveals any unstable mode that matters
    coll = frf.project_diagonal(np.ascontiguousarray(rhs.real.T, dtype=float))  # (nf, m)
    # the march works on displacements (a VELO / ACCE sensor is differentiated inside the step)
    yflat = ylu_disp.reshape(omega.size, ns * na)
    ht = _irfft_distinct([yflat[:, i] for i in range(ns * na)] + [coll[:, j] for j in range(m)], N)
    h = np.ascontiguousarray(ht[:, :ns * na]).reshape(N, ns, na)
    h_coll = np.ascontiguousarray(ht[:, ns * na:])
    warns: list[str] = []
    if aero is not None:
        from ..aero.base import aero_warnings

        warns = aero_warnings(aero)
        if aero.k_max is not None and kmax > aero.k_max * (1 + 1e-9):
            warns.append(f"the aerodynamic table goes up to k = {aero.k_max:.4g}; the run needed k up to "
                         f"{kmax:.4g} (the Nyquist frequency pi/DT, at V = {model.velocity:g}): above "
                         f"k = {aero.k_max:.4g} the last value was held. Extend the table or make DT larger")
    return LinearBlock(omega, frf, na, fdofs, ylu, yld, h, h_coll, crows, orders, kmax, warns,
                       spectra=kernel_spectra(ylu_disp, N))  # h's spectrum, for the march


def _irfft_distinct(spectra: list[np.ndarray], N: int) -> np.ndarray:
    """``irfft`` (N, len(spectra)) of the spectra (nf,) side by side, each distinct one transformed once.

    A collocated sensor, actuator and force (the same DOF, as in the paper's section) have the same
    column of A^-1 and so bit-identical spectra; the transform of each column does not depend on the
    others, so the copies are the same to the last bit. Candidates are grouped by a few of their
    values, then compared whole, bit for bit."""
    nf = spectra[0].size if spectra else 1
    probe = [(nf - 1) * i // 6 for i in range(7)]  # a few frequencies, ends included
    first: dict[bytes, list[int]] = {}
    distinct: list[np.ndarray] = []
    where = np.empty(len(spectra), dtype=np.int64)
    for i, sp in enumerate(spectra):
        group = first.setdefault(sp[probe].tobytes(), [])
        hit = next((d for d in group if distinct[d].tobytes() == sp.tobytes()), None)  # bit for bit
        if hit is None:
            hit = len(distinct)
            distinct.append(sp)
            group.append(hit)
        where[i] = hit
    if not distinct:
        return np.zeros((N, 0))
    ht = sfft.irfft(np.column_stack(distinct), n=N, axis=0)
    return ht if len(distinct) == len(spectra) else ht[:, where]


def _first_singular(A: np.ndarray) -> int:
    """The index of the first (numerically) singular matrix of the stack A (nc, n, n); 0 if none."""
    for i in range(A.shape[0]):
        try:
            if np.linalg.cond(A[i]) > 1e14:
                return i
        except np.linalg.LinAlgError:
            return i
    return 0


class LinearBlockCache:
    """A small LRU cache of linear blocks, keyed by :func:`linear_block_key`."""

    def __init__(self, maxsize: int = 4) -> None:
        self.maxsize = maxsize
        self._d: OrderedDict[str, LinearBlock] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, model: Model) -> LinearBlock:
        """The linear block of ``model``: the cached one when its key matches, else solved and cached."""
        key = linear_block_key(model)
        if key in self._d:
            self._d.move_to_end(key)
            self.hits += 1
            return self._d[key]
        self.misses += 1
        lb = solve_linear_block(model)
        self._d[key] = lb
        while len(self._d) > self.maxsize:
            self._d.popitem(last=False)
        return lb


def run_model(model: Model, cache: LinearBlockCache | None = None, check_core: bool = True) -> Result:
    """The nonlinear time response of ``model`` by the IOM. Raises NumericalCheckError when a check fails.

    ``check_core=False`` runs even when the linear core is unstable at the run's airspeed (the
    result is then not to be trusted). The steps: the linear block (cached), its checks, the
    response to the external forces, the march, the final frequency-domain rebuild, the verdict.
    """
    if model.window is None:
        raise DeckError("a run needs a TIMEF card (the time window)", file=model.deck.path)
    keep_heap()
    t_start = _time.perf_counter()
    w = model.window
    lb = cache.get(model) if cache is not None else solve_linear_block(model)
    core = _checked_core(model, lb, check_core)
    ext, yl_w, yl = _external_response(model, lb)
    prog, u, sigs, stats, divlim, U = _march_model(model, lb, yl)
    xi, y_reb = _rebuild(lb, ext, yl_w, u, w.n, U)
    return _assemble(model, lb, prog, sigs, stats, core, xi, y_reb, divlim, t_start)


def run_models(models: list[Model], cache: LinearBlockCache | None = None,
               check_core: bool = True) -> list[Result | Exception]:
    """:func:`run_model` for runs that share one linear block (equal :func:`linear_block_key`:
    the amplitude points of a grid at one airspeed, series that differ only in the nonlinear
    block), marched together (:func:`~dynresp_py.solvers.march.march_batch`). Returns a Result or
    the exception of each run, in order (one run's failure does not stop the others)."""
    keep_heap()
    out: list[Result | Exception | None] = [None] * len(models)
    todo: list[tuple[int, dict]] = []
    lb, key0 = None, None
    cache = cache if cache is not None else LinearBlockCache(maxsize=1)
    for i, model in enumerate(models):
        try:
            if model.window is None:
                raise DeckError("a run needs a TIMEF card (the time window)", file=model.deck.path)
            key = linear_block_key(model)
            key0 = key if key0 is None else key0
            if key != key0:
                raise ValueError("run_models: the runs do not share a linear block")
            t0 = _time.perf_counter()
            lb = cache.get(model)
            if not model.graph.actuators:
                out[i] = run_model(model, cache, check_core)
                continue
            core = _checked_core(model, lb, check_core)
            ext, yl_w, yl = _external_response(model, lb)
            prog, divlim, forced_end = _loop_program(model)
            todo.append((i, dict(core=core, ext=ext, yl_w=yl_w, yl=yl, prog=prog, t0=t0, divlim=divlim,
                                 forced_end=forced_end)))
        except Exception as e:  # noqa: BLE001 - recorded for this run, the others go on
            out[i] = e
    if todo:
        _march_and_finish(models, lb, todo, out)
    return out  # type: ignore[return-value]


def _march_and_finish(models: list[Model], lb: LinearBlock, todo: list[tuple[int, dict]],
                      out: list) -> None:
    """The batched march of :func:`run_models` and each run's rebuild and verdict."""
    m0 = models[todo[0][0]]
    us: list = []
    marched = march_batch([t["yl"] for _, t in todo], lb.h, [t["prog"] for _, t in todo], m0.window.time,
                          orders=lb.orders, divlims=[t["divlim"] for _, t in todo],
                          forced_ends=[t["forced_end"] for _, t in todo], spectra=lb.spectra, u_spectra=us)
    for (i, t), (u, sigs, stats), U in zip(todo, marched, us, strict=True):
        model = models[i]
        try:
            _check_finite(sigs, model.window.time)
            xi, y_reb = _rebuild(lb, t["ext"], t["yl_w"], u, model.window.n, U)
            out[i] = _assemble(model, lb, t["prog"], sigs, stats, t["core"], xi, y_reb, t["divlim"], t["t0"])
        except Exception as e:  # noqa: BLE001 - recorded for this run, the others go on
            out[i] = e


def _checked_core(model: Model, lb: LinearBlock, check_core: bool) -> diagnostics.CoreVerdict:
    """The checks of the linear block: finite impulse responses and a stable core (cached on ``lb``)."""
    if not np.all(np.isfinite(lb.h)):
        raise NumericalCheckError("the loop's impulse responses hold NaN or Inf (check the Q table and the "
                                  "structure)", check="nonfinite")
    if lb.core is None:
        lb.core = diagnostics.core_stability(model, lb)
    if check_core and lb.core.unstable:
        raise NumericalCheckError(lb.core.message, check="unstable_core")
    return lb.core


@dataclass
class External:
    """The external excitation of a run in the frequency domain, kept small: the spectra of the
    DFORCE samples summed per force direction (the modal response is ``A^-1 phi_d F_d``, formed only
    in the rebuild, a block of modes at a time) and, only when the deck has a GUST or MODEIC, their
    modal response spectra ``extra`` (nf, n)."""

    forces: dict[int, np.ndarray]  # index into lb.force_dofs -> the rfft of its samples, summed (nf,)
    extra: np.ndarray | None  # (nf, n) complex: A^-1 of the gust and initial-condition forces, or None

    def modal_block(self, lb: LinearBlock, c0: int, c1: int) -> np.ndarray:
        """The modal spectra (nf, c1 - c0) of modes c0..c1-1 of the response to the excitation."""
        if self.extra is not None:
            x = self.extra[:, c0:c1].copy()
        else:
            x = np.zeros((lb.omega.size, c1 - c0), dtype=complex)
        for d, F in self.forces.items():
            x += lb.frf.columns(c0, c1, lb.na + d) * F[:, None]
        return x


def _external_response(model: Model, lb: LinearBlock) -> tuple[External, np.ndarray, np.ndarray]:
    """The excitation's spectra (:class:`External`: never a DFORCE run's (nf, n) modal spectra), the
    sensors' spectra ``yl_w`` (nf, ns, with the VELO / ACCE factors) and their displacement signals
    ``yl`` (N, ns) for the march (which works on displacements)."""
    N = model.window.n
    forces: dict[int, np.ndarray] = {}
    for f in model.forces:
        d = lb.force_dofs.index(f.dof)
        F = sfft.rfft(f.samples)
        forces[d] = forces[d] + F if d in forces else F
    extra = None
    if model.gust is not None:  # GUST: A^-1 q Q_hg W_g / V (solvers/gust.py)
        from .gust import gust_response

        extra = gust_response(model, lb.omega)
    if model.initial is not None:  # MODEIC: the equivalent impulse (solvers/initial.py)
        from .initial import initial_response

        x0 = initial_response(model, lb.omega)
        extra = x0 if extra is None else extra + x0
    ext = External(forces, extra)
    ns = lb.crows.shape[0]
    yl_disp_w = np.zeros((lb.omega.size, ns), dtype=complex)  # the march works on displacements
    if extra is not None:
        yl_disp_w += lb.sensor_displacements(extra)
    for d, F in forces.items():
        yl_disp_w += lb.yld[:, :, d] * F[:, None]
    yl_w = yl_disp_w * derivative_factors(lb.omega, lb.orders) if lb.orders.any() else yl_disp_w
    yl = sfft.irfft(yl_disp_w, n=N, axis=0)
    return ext, yl_w, yl


def _loop_program(model: Model) -> tuple[object, float | None, int]:
    """The nonlinear block of a run, ready to march: its compiled program (user elements reset, the
    PRELOAD static state applied), the early-stop limit (TIMEF DIVLIM) and the forced part's length
    in samples (up to the end of the last DFORCE)."""
    g, w = model.graph, model.window
    time = w.time
    prog = compile_graph(g)
    reset_users(prog)
    apply_preloads(prog, g, w.t0)
    t_force = max((f.t_end for f in model.forces), default=time[0])
    return prog, _divergence_limit(model), int(np.searchsorted(time, t_force, side="right"))


def _march_model(model: Model, lb: LinearBlock, yl: np.ndarray) -> tuple:
    """Step 4: the nonlinear block compiled and marched with the linear block's impulse responses.
    Returns the program, the actuator inputs u (N, na), every signal (N, S), the march statistics,
    the early-stop limit (TIMEF DIVLIM) and the spectrum of u when the march formed it (or None)."""
    g, w = model.graph, model.window
    time = w.time
    prog, divlim, forced_end = _loop_program(model)
    us: list = []
    if g.actuators:
        u, sigs, stats = march(yl, lb.h, prog, time, orders=lb.orders, divlim=divlim, forced_end=forced_end,
                               spectra=lb.spectra, progress=_progress_wanted(w.n), u_spectra=us)
    else:  # no loop (a deck with signals must have an ACTUATOR: build_graph checks it)
        u = np.zeros((w.n, 0))
        sigs = np.zeros((w.n, len(prog.names)))
        stats = {"max_iterations": 0, "unconverged_steps": 0, "stop_index": -1}
    _check_finite(sigs, time)
    return prog, u, sigs, stats, divlim, (us[0] if us else None)


def _check_finite(sigs: np.ndarray, time: np.ndarray) -> None:
    """NumericalCheckError when the marched signals hold NaN or Inf."""
    if not np.all(np.isfinite(sigs)):
        bad = int(np.nonzero(~np.all(np.isfinite(sigs), axis=1))[0][0])
        raise NumericalCheckError(f"the march produced NaN or Inf at t = {time[bad]:.6g} s (the response grew "
                                  "without bound): shorten the simulation zone or check the elements",
                                  check="nonfinite")


PROGRESS_STEPS = 2**18
"""Runs of at least this many steps show a progress bar of the march (a few seconds and more)."""


def _progress_wanted(n_steps: int) -> bool:
    """A progress bar (stderr) for a long run when the ``dynresp`` logger prints INFO (the command
    line without ``--quiet``; not in library use or tests, where that logger is quiet)."""
    import logging

    return n_steps >= PROGRESS_STEPS and logging.getLogger("dynresp").isEnabledFor(logging.INFO)


REBUILD_BYTES = 32 * 2**20
"""The rebuild forms the modal spectra of this many bytes of modes at a time (nf x block, complex)."""


def _rebuild(lb: LinearBlock, ext: External, yl_w: np.ndarray, u: np.ndarray,
             N: int, U: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Step 5: the final response in the frequency domain, ``X = A^-1 (F + B U)`` and the sensors'
    ``Y = yl + Y_LU U``, back to time by inverse FFTs: ``xi`` (N, n) and ``y_reb`` (N, ns).

    ``X`` is formed a block of modes at a time (``REBUILD_BYTES``; the block's responses
    interpolated from the solved frequencies) and transformed into the preallocated ``xi``: a long
    run never holds the (nf, n) modal spectra, nor A^-1 B at every frequency, beside ``xi``. ``U``: the
    march's ``rfft(u, axis=0)`` when it formed it (the open loop's tail)."""
    n, nf = lb.frf.n, lb.omega.size
    U = sfft.rfft(u, axis=0) if U is None else U
    Y = yl_w.copy()
    for a in range(U.shape[1]):
        Y += lb.ylu[:, :, a] * U[:, a, None]
    y_reb = sfft.irfft(Y, n=N, axis=0)
    del Y
    xi = np.empty((N, n))
    blk = max(1, min(n, int(REBUILD_BYTES // (16 * max(nf, 1)))))
    for c0 in range(0, n, blk):
        c1 = min(n, c0 + blk)
        X = ext.modal_block(lb, c0, c1)
        for a in range(U.shape[1]):
            X += lb.frf.columns(c0, c1, a) * U[:, a, None]
        xi[:, c0:c1] = sfft.irfft(X, n=N, axis=0)
    return xi, y_reb


def _outputs(xi: np.ndarray, names: list[str], rows: list[np.ndarray]) -> dict[str, np.ndarray]:
    """``xi @ row`` (N,) for each named modal row (n,), as one matrix product (numpy's product of an
    (N, n) array with one vector takes a slow path for a few modes: 2 to 3x the time per row)."""
    if not rows:
        return {}
    return dict(zip(names, np.ascontiguousarray((xi @ np.column_stack(rows)).T), strict=True))


def _assemble(model: Model, lb: LinearBlock, prog: object, sigs: np.ndarray, stats: dict, core: dict,
              xi: np.ndarray, y_reb: np.ndarray, divlim: float | None, t_start: float) -> Result:
    """The run's result: signals, OUTGRID and LOADOUT channels, loops, diagnostics and the verdict."""
    g, w = model.graph, model.window
    time = w.time
    warnings = list(model.warnings) + list(lb.aero_warnings)
    stop = int(stats.get("stop_index", -1))
    signals = dict(zip(prog.names, np.array(sigs.T), strict=True))  # one copy: each signal a contiguous row
    outputs = _outputs(xi, [f"{gid}_{c}" for gid, c in model.outgrids] + [name for name, _ in model.loads],
                       [model.structure.phi[(gid, c)] for gid, c in model.outgrids]  # OUTGRID
                       + [coef for _, coef in model.loads])  # LOADOUT
    switch_times = g.switch_times
    zone_end = min(switch_times) if switch_times else time[-1] + w.dt
    in_zone = time < zone_end
    loops = {name: (signals[x][in_zone], signals[y][in_zone]) for name, x, y in model.loops}
    diag = diagnostics.run_diagnostics(model, lb, sigs, prog, y_reb, xi, stats, core, stop=stop)
    warnings += diag.warnings
    judged_end = min(zone_end, float(time[stop])) if stop >= 0 else zone_end
    status, per_sensor, reasoning = diagnostics.verdicts(model, signals, time, judged_end)
    stop_time = math.nan
    if stop >= 0:
        stop_time = float(time[stop])
        status = "divergent"
        reasoning = (f"early stop at t = {stop_time:.6g} s: a sensor exceeded {divlim:g} x its peak over the "
                     f"forced part (TIMEF DIVLIM); " + reasoning)
        warnings.append(f"the march stopped at t = {stop_time:.6g} s (the response diverged); the samples "
                        "from there on are 0 (diagnostics stop_index)")
    diag.status_reasoning = reasoning
    diag.stop_index = stop
    diag.stop_time = stop_time
    diag.wall_time = _time.perf_counter() - t_start
    static = {}
    if prog.static_values is not None:
        static = {n: float(v) for n, v in zip(prog.names, prog.static_values, strict=True)}
    return Result(time=time, signals=signals, xi=xi, outputs=outputs, loops=loops, status=status,
                  diagnostics=diag.as_dict(), velocity=model.velocity, density=model.density, dt=w.dt,
                  deck=model.deck.path, warnings=warnings, sensors=[s.name for s in g.sensors],
                  zone_end=float(zone_end), static=static, overrides=dict(model.deck.overrides),
                  loop_signals={name: (x, y) for name, x, y in model.loops}, envelope=per_sensor,
                  status_reason=reasoning, stop_index=stop)


def _divergence_limit(model: Model) -> float | None:
    """TIMEF DIVLIM (default 1e6): the early-stop limit, a multiple of each sensor's peak over the forced
    part. 1e6 lies far above any bounded response a pulse leaves (an LCO set by a freeplay gap from a
    pulse 1e-3 of its size is 1e3) and far below overflow: a divergent response crosses it a few
    e-folding times (ln 1e6 = 14) after the forces end."""
    tf = model.deck.all("TIMEF") if model.deck is not None else []
    v = tf[0].get("DIVLIM") if tf else None
    return float(v) if v is not None else 1.0e6
