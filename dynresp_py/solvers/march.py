"""The time march of the IOM loop (paper section 2.2, step 4).

At every step n the loop's sensor signals are

    s[n] = yL[n] + sum_{m <= n} h[n - m] u[m]

with yL the linear block's response to the external forces and h (N, ns, na) its
discrete impulse responses from actuator inputs to sensors (``irfft`` of the FRF, so
that the march and the final frequency-domain rebuild are the same operator, see
``iom-numerics.md``). The term m = n is kept: u[n] = G(s[n]) is solved consistently at
each step (second-order convergence in DT instead of first): fixed-point iterations from
the cubic through the last four inputs (``PRED_ORDER``; measured against the linear extrapolation:
the section's steps need 2.1 graph evaluations instead of 2.9, the missile fin's 2.4 instead of 3.1,
the same converged inputs to ``tol``), switched to Newton with a finite-difference Jacobian when
they contract slowly (a stiff direct term). A step is converged when the residual is
below ``tol (1 + |G|)``, or, for the fixed point, when the error of the accepted G is: that
error is estimated as rho / (1 - rho) times the residual, rho the contraction rate of the
last two residuals (the accepted value is G of the last iterate, one contraction closer to
the fixed point than the residual says: usually one evaluation of the graph fewer).

The history sum is done by divide and conquer on a power-of-two grid: the
contribution of u[l:mid] to s[mid:r] is one FFT convolution; below, spans of up to ``SPAN``
leaves are uniformly partitioned (one transform of each leaf's inputs, one inverse transform
of the summed products before each leaf: :class:`_History`). The leaves (``leaf`` steps) are
marched directly in a compiled kernel, where the history from the leaf's own earlier steps is
one contiguous (vectorized) dot product per step with h reversed. The cost grows as
N log^2 N (the FFT nodes) plus N ``leaf`` / 2 multiply-adds (the leaves).

Once every actuator's input is off for good (a SWITCH past its TOFF, ``Program.off_time``: the
end of the simulation zone), the loop is open and the rest of the window is the linear response:
its history is one FFT convolution of the inputs before, and the graph is evaluated at the
sensors' values of the remaining steps (the signals and element states it records), without
iterations, node by node over all those steps (:func:`_open_body`: no node feeds back into the
sensors there). The full march gives the same there: its last evaluation of each such step is at
u = 0.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import types
from collections.abc import Callable

import numpy as np
import scipy.fft as sfft
from numba import njit

from ..nonlinear.elements import (
    H_ACT,
    H_INIDX,
    H_INW,
    H_K,
    H_NODES,
    H_SENS,
    H_SIG,
    H_SIN,
    H_SOUT,
    H_XIN,
    H_XPREV,
    N_IN0,
    N_IN1,
    N_OP,
    N_R0,
    N_R1,
    N_SENS,
    NODE_W,
    OP_SENSOR,
    Program,
    commit_nodes,
    commit_nodes_inline,
    eval_nodes,
    eval_nodes_inline,
    has_state,
    memoryless_value,
)
from .dense import lu_solve_lanes

LEAF = 1024
"""Leaf length (steps) for one sensor and one actuator; see :func:`leaf_size`."""
MIN_LEAF = 256

PRED_ORDER = 3
"""The degree of the polynomial extrapolation of the inputs that starts each step's iterations (1:
linear; 3 measured fewest graph evaluations on the section, freeplay and hysteresis decks and the
missile fin, 4 to 6 no fewer)."""


def _predictor_weights(order: int) -> np.ndarray:
    """``w[q, j]`` (order + 2, order + 1): the value at step n of the polynomial of degree q - 1
    through the inputs at steps n - 1 .. n - q (weight j of u[n - 1 - j]), q = 0 .. order + 1
    (uniform steps: ``(-1)^j C(q, j + 1)``)."""
    from math import comb

    w = np.zeros((order + 2, order + 1))
    for q in range(order + 2):
        for j in range(q):
            w[q, j] = (-1) ** j * comb(q, j + 1)
    return w


PRED = _predictor_weights(PRED_ORDER)


def leaf_size(ns: int, na: int) -> int:
    """The default leaf length for ``ns`` sensors and ``na`` actuators: a leaf costs ns na leaf / 2
    multiply-adds per step and an FFT node (ns + na) transforms, so the leaf shrinks as the channel
    pairs grow: ``LEAF`` / 2^ceil(log2(ns na)), not below ``MIN_LEAF`` (measured: one pair, 512 to
    2048 equally fast; 33 actuators, 128 to 256 fastest)."""
    pairs = max(1, ns * na)
    return max(MIN_LEAF, LEAF >> (pairs - 1).bit_length())


def _sensor_value(x: float, xh: np.ndarray, n: int, s: int, order: int, dt: float) -> float:
    """The sensor value from its displacement ``x`` at step n and the marched history ``xh``: the
    displacement, or its first / second derivative by the second-order backward differences (BDF2)
    (the response is at rest before the window: earlier samples are 0)."""
    if order == 0:
        return x
    x1 = xh[n - 1, s] if n >= 1 else 0.0
    x2 = xh[n - 2, s] if n >= 2 else 0.0
    if order == 1:
        return (3.0 * x - 4.0 * x1 + x2) / (2.0 * dt)
    x3 = xh[n - 3, s] if n >= 3 else 0.0
    return (2.0 * x - 5.0 * x1 + 4.0 * x2 - x3) / (dt * dt)


_sensor_value_jit = njit(cache=True, error_model="numpy", inline="always")(_sensor_value)


def _early_stop_step(n: int, fe: int, x: float, peak: float, divlim: float) -> tuple[float, bool]:
    """One sensor's early-stop test at step n (TIMEF DIVLIM): over the forced part (n < ``fe``) its
    running peak of the displacement ``x`` grows; from ``fe`` on, True once ``x`` exceeds ``divlim``
    times that peak (a sensor still at rest there, ``peak`` 0, never stops the march). Returns the
    peak and the test. Scalars only: an inlined helper with array arguments measured 4 % slower
    leaves (their reference counts)."""
    if n < fe:
        return max(peak, abs(x)), False
    return peak, peak > 0.0 and abs(x) > divlim * peak


_early_stop_jit = njit(cache=True, error_model="numpy", inline="always")(_early_stop_step)


def _dot_tail(x: np.ndarray, y: np.ndarray, k: int) -> float:
    """``sum_j x[len(x) - k + j] * y[j]`` for j < k: the in-leaf history of one step, a
    contiguous dot product (compiled with re-association allowed, so that it is vectorized)."""
    xs = x[x.shape[0] - k:]  # a slice indexed from 0: no negative-index test, so the loop vectorizes
    acc = 0.0
    for j in range(k):
        acc += xs[j] * y[j]
    return acc


_dot_tail_jit = njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract"})(_dot_tail)


def _dot_tail_py(x: np.ndarray, y: np.ndarray, k: int) -> float:
    """:func:`_dot_tail` for the Python fallback (numpy)."""
    return float(np.dot(x[x.shape[0] - k:], y[:k])) if k > 0 else 0.0


def _reversed_h(h: np.ndarray, leaf: int) -> np.ndarray:
    """``hr`` (ns, na, leaf) with ``hr[s, a, i] = h[leaf - i, s, a]`` (lags leaf .. 1; 0 beyond
    ``h``'s length): the in-leaf kernel as contiguous rows, so that the history of step l + k of a
    leaf is ``hr[s, a, leaf - k:] . u[l:l + k, a]``."""
    N, ns, na = h.shape
    hr = np.zeros((ns, na, leaf))
    m = min(leaf, N - 1)
    if m > 0:
        hr[:, :, leaf - m:] = np.transpose(h[m:0:-1], (1, 2, 0))
    return hr


def _leaf_body(l: int, r: int, yl: np.ndarray, hist: np.ndarray, h: np.ndarray, u: np.ndarray,
               sigs: np.ndarray, time: np.ndarray, ip: np.ndarray, fp: np.ndarray, ws: np.ndarray,
               tol: float, maxit: int, stats: np.ndarray, orders: np.ndarray, xh: np.ndarray,
               dt: float, hr: np.ndarray, peak: np.ndarray, divlim: float, fe: int) -> None:
    """March steps l..r-1 (see the module docstring); ``_EVAL`` / ``_COMMIT`` are the graph kernels.

    ``yl``, ``hist`` and ``h`` are for the sensors' displacements; a VELO or ACCE sensor is the
    BDF2 derivative of its marched displacement history ``xh`` (filled here), so that its kernel
    has no jump at t = 0 and the march stays second order in DT. ``hr`` is h reversed
    (:func:`_reversed_h`, r - l <= its length): the history from the leaf's own earlier steps
    is one contiguous dot product per sensor and actuator (``_DOT``) of ``hr`` with ``ub``, the
    leaf's inputs per actuator.

    Early stop (``divlim`` > 0 and ``fe`` > 0): ``peak`` (ns,) is the running peak of each
    sensor's displacement over samples 0 .. fe - 1; from sample fe on, once a displacement
    exceeds ``divlim`` times its peak, ``stats[2]`` = the next sample and the march returns.

    It is one piece because it is the numba kernel of the march: the inner loop (convolution
    history, fixed-point iterations, graph evaluation and commit of each step) is compiled as a
    single nopython function (the Newton steps' Jacobian calls the evaluation, ``_EVAL_JAC``), and
    the Python fallback re-binds this same code object with other graph kernels
    (``_python_leaf``), so the two paths cannot drift apart."""
    ns = yl.shape[1]
    na = h.shape[2]
    K = ip[H_K]
    o_act, o_sig, o_sens = ip[H_ACT], ip[H_SIG], ip[H_SENS]
    base = np.empty(ns)
    uk = np.empty(na)
    g = np.empty(na)
    gp = np.empty(na)
    res = np.empty(na)
    jac = np.empty((na, na + 1, 1))  # [dF/du | -F] of the Newton step, real (one lane of lu_solve_lanes)
    jim = np.zeros((na, na + 1, 1))  # its imaginary part: 0
    du = np.empty((na, 1, 1))
    dui = np.empty((na, 1, 1))
    ub = np.empty((na, hr.shape[2]))
    for n in range(l, r):
        t = time[n]
        for s in range(ns):
            acc = yl[n, s] + hist[n, s]
            for a in range(na):
                acc += _DOT(hr[s, a], ub[a], n - l)
            base[s] = acc
        q = min(n, PRED.shape[0] - 1)  # the predictor: the polynomial through the last q inputs
        for a in range(na):
            acc = 0.0
            for j in range(q):
                acc += PRED[q, j] * u[n - 1 - j, a]
            uk[a] = acc
        it = 0
        newton = False
        rprev = np.inf
        while True:
            for s in range(ns):
                acc = base[s]
                for a in range(na):
                    acc += h[0, s, a] * uk[a]
                xh[n, s] = acc
                ws[o_sens + s] = _SENSOR(acc, xh, n, s, orders[s], dt)
            _EVAL(0, K, ip, fp, ws, t)
            rmax = 0.0
            gmax = 0.0
            for a in range(na):
                g[a] = ws[o_sig + ip[o_act + a]]
                res[a] = uk[a] - g[a]
                rmax = max(rmax, abs(res[a]))
                gmax = max(gmax, abs(g[a]))
            done = rmax <= tol * (1.0 + gmax)
            if not done and not newton and it >= 1:
                # fixed point: the accepted g's error is rho / (1 - rho) of this residual, with the
                # contraction rho estimated from the last two residuals
                rho = rmax / rprev
                done = rho < 0.5 and rho * rmax <= (1.0 - rho) * tol * (1.0 + gmax)
            if done or it >= maxit:
                break
            it += 1
            if not newton and it > 1 and rmax > 0.25 * rprev:
                newton = True  # the fixed point contracts too slowly (a stiff direct term): Newton
            rprev = rmax
            if not newton:
                for a in range(na):
                    uk[a] = g[a]
                continue
            # Newton on F(u) = u - G(u), Jacobian by finite differences through the direct term
            for b in range(na):
                eps = 1e-7 * (1.0 + abs(uk[b]))
                for s in range(ns):
                    acc = base[s]
                    for a in range(na):
                        acc += h[0, s, a] * (uk[a] + (eps if a == b else 0.0))
                    ws[o_sens + s] = _SENSOR(acc, xh, n, s, orders[s], dt)
                _EVAL_JAC(0, K, ip, fp, ws, t)
                for a in range(na):
                    gp[a] = ws[o_sig + ip[o_act + a]]
                    jac[a, b, 0] = (1.0 if a == b else 0.0) - (gp[a] - g[a]) / eps
            for a in range(na):
                jac[a, na, 0] = -res[a]
                for b in range(na + 1):
                    jim[a, b, 0] = 0.0
            if lu_solve_lanes(jac, jim, 1, du, dui) < 0:
                for a in range(na):
                    uk[a] += du[a, 0, 0]
            else:  # a singular Jacobian: a fixed-point step instead (maxit bounds the iteration)
                for a in range(na):
                    uk[a] = g[a]
        # the last evaluation was at uk (its trial states are in place): commit it
        for a in range(na):
            u[n, a] = g[a]
            ub[a, n - l] = g[a]
        for k in range(K):
            sigs[n, k] = ws[o_sig + k]
        _COMMIT(0, ip[H_K], ip, ws)  # ip[H_K], not K: K kept live to here measured 7 % slower leaves
        stats[0] = max(stats[0], it)
        if it >= maxit:
            stats[1] += 1
        if divlim > 0.0 and fe > 0:
            for s in range(ns):
                peak[s], hit = _STOP(n, fe, xh[n, s], peak[s], divlim)
                if hit:
                    stats[2] = n + 1
            if stats[2] >= 0:
                return


_EVAL = eval_nodes_inline
_EVAL_JAC = eval_nodes
_COMMIT = commit_nodes_inline
_SENSOR = _sensor_value_jit
_DOT = _dot_tail_jit
_STOP = _early_stop_jit
_leaf = njit(cache=True, error_model="numpy")(_leaf_body)


def _open_body(lo: int, r: int, yl: np.ndarray, hist: np.ndarray, h: np.ndarray, u: np.ndarray,
               sigs: np.ndarray, time: np.ndarray, ip: np.ndarray, fp: np.ndarray, ws: np.ndarray,
               maxit: int, stats: np.ndarray, orders: np.ndarray, xh: np.ndarray, dt: float,
               peak: np.ndarray, divlim: float, fe: int) -> None:  # pragma: no cover (compiled)
    """The open loop's steps lo..r-1, every actuator's input off (``Program.off_time``), node by node.

    ``hist`` holds the whole history sum and u = 0, so the sensors do not depend on the graph: their
    displacements and values come first, over all the steps (to the early stop, as in the leaf), then
    each node over all the steps in the program's order. A node without state is one loop over
    contiguous arrays, its dispatch made once
    (:func:`~dynresp_py.nonlinear.elements.memoryless_value`); a SLIDER or TFUNC is evaluated and
    committed step by step by the graph's own kernels, its inputs' values put back in ``ws``. Each
    value is formed by the same operations as a step of the whole graph's evaluation and commit, so
    ``u``, ``sigs``, ``xh``, ``stats``, ``peak`` and what ``ws`` holds at the end are those of the
    step-by-step open loop to the bit (tests/test_march_tail.py). Measured 2.9x faster than the
    step-by-step evaluation on the softening section's 5500-step tail."""
    ns, na, K = yl.shape[1], h.shape[2], ip[H_K]
    sv = np.empty((ns, r - lo))  # the sensors' values
    end = r
    for n in range(lo, r):
        for s in range(ns):
            acc = yl[n, s] + hist[n, s]
            for a in range(na):
                acc += h[0, s, a] * 0.0  # the direct term at u = 0 (a zero keeps its sign as in the leaf)
            xh[n, s] = acc
            sv[s, n - lo] = _SENSOR(acc, xh, n, s, orders[s], dt)
        if divlim > 0.0 and fe > 0:  # the early stop, as in the leaf
            for s in range(ns):
                peak[s], hit = _STOP(n, fe, xh[n, s], peak[s], divlim)
                if hit:
                    stats[2] = n + 1
            if stats[2] >= 0:
                end = n + 1
                break
    m = end - lo
    o_nodes, o_inidx, o_inw, o_sig = ip[H_NODES], ip[H_INIDX], ip[H_INW], ip[H_SIG]
    S = np.empty((K, m))  # every node's output over the steps
    x = np.empty(m)
    for k in range(K):
        row = o_nodes + NODE_W * k
        op, r0, r1, j0, j1 = ip[row + N_OP], ip[row + N_R0], ip[row + N_R1], ip[row + N_IN0], ip[row + N_IN1]
        if op == OP_SENSOR:
            si = ip[row + N_SENS]
            for i in range(m):
                S[k, i] = sv[si, i]
                x[i] = 0.0
        elif has_state(op):  # SLIDER, TFUNC: step by step, the graph's evaluation and commit
            for i in range(m):
                for j in range(j0, j1):
                    q = ip[o_inidx + j]
                    ws[o_sig + q] = S[q, i]
                eval_nodes(k, k + 1, ip, fp, ws, time[lo + i])
                S[k, i] = ws[o_sig + k]
                commit_nodes(k, k + 1, ip, ws)
            continue
        else:
            for i in range(m):  # explicit loops: numba compiles array slicing here twice as slowly
                x[i] = 0.0
            for j in range(j0, j1):
                w, q = fp[o_inw + j], ip[o_inidx + j]
                for i in range(m):
                    x[i] += w * S[q, i]
            sin, sout = ws[ip[H_SIN] + k], ws[ip[H_SOUT] + k]
            for i in range(m):
                S[k, i] = memoryless_value(op, x[i], sin, sout, time[lo + i], fp, r0, r1)
        if m > 0:  # what the step-by-step evaluation and commit leave in ws: the last step's
            ws[ip[H_XIN] + k] = x[m - 1]
            ws[o_sig + k] = S[k, m - 1]
            ws[ip[H_XPREV] + k] = ws[ip[H_SIN] + k] + x[m - 1]
    o_act = ip[H_ACT]
    for i in range(m):
        for k in range(K):
            sigs[lo + i, k] = S[k, i]
        for a in range(na):
            u[lo + i, a] = S[ip[o_act + a], i]
    if m > 0:
        for s in range(ns):
            ws[ip[H_SENS] + s] = sv[s, m - 1]
    if maxit <= 0:  # the leaf counts a step at the iteration limit as unconverged
        stats[1] += m


_open = njit(cache=True, error_model="numpy")(_open_body)


def _python_leaf(prog: Program) -> Callable[..., None]:
    """The same leaf, run by Python with the graph evaluated through the Program (USERFUN-aware)."""
    last_t = [0.0]

    def eval_fn(k0: int, k1: int, ip: np.ndarray, fp: np.ndarray, ws: np.ndarray, t: float) -> None:
        last_t[0] = t
        prog.evaluate(None, t)

    def commit_fn(k0: int, k1: int, ip: np.ndarray, ws: np.ndarray) -> None:
        prog.commit(last_t[0])  # the step's time: every commit follows an evaluation at that time

    kernels = dict(_EVAL=eval_fn, _EVAL_JAC=eval_fn, _COMMIT=commit_fn, _SENSOR=_sensor_value, _DOT=_dot_tail_py,
                   _STOP=_early_stop_step)
    return types.FunctionType(_leaf_body.__code__, dict(globals(), **kernels))


def march(yl: np.ndarray, h: np.ndarray, prog: Program, time: np.ndarray, tol: float = 1e-11,
          maxit: int = 25, leaf: int | None = None,
          orders: np.ndarray | None = None, divlim: float | None = None,
          forced_end: int = 0, spectra: dict | None = None,
          progress: bool = False, u_spectra: list | None = None) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """March the loop over the window.

    ``yl`` (N, ns): the sensors' displacement response to the external forces; ``h`` (N, ns, na):
    discrete impulse responses (actuator input -> sensor displacement, per unit input sample);
    ``orders`` (ns,): 0 DISP, 1 VELO, 2 ACCE (default all 0): a derivative sensor is the BDF2
    derivative of its marched displacement. Returns ``u`` (N, na) actuator inputs, ``sigs``
    (N, S) every signal (increments when preloaded) and iteration statistics.

    Early stop: with ``divlim``, once a sensor's displacement exceeds ``divlim`` times its peak over
    the forced part (samples 0 .. ``forced_end`` - 1), checked at every step, the march
    stops: the statistics hold ``stop_index`` (the first sample not marched; -1 when it ran to the
    end) and ``u`` and ``sigs`` are 0 from there on. ``leaf``: the leaf length in steps (default
    :func:`leaf_size`). ``spectra``: the kernel spectra of earlier marches on the same ``h``
    (filled here). ``progress``: a progress bar of the steps on stderr. ``u_spectra``: a list that
    gets the rfft of ``u`` along axis 0 (N // 2 + 1, na), the one the open loop's tail formed (the
    inputs are exactly 0 from there on, so it is ``rfft(u, axis=0)`` to the bit), or None.
    """
    bar = _progress_bar(yl.shape[0]) if progress else None
    try:
        return march_batch([yl], h, [prog], time, tol, maxit, leaf, orders, [divlim], [forced_end], spectra,
                           on_leaf=bar.update if bar is not None else None, u_spectra=u_spectra)[0]
    finally:
        if bar is not None:
            bar.close()


def _h_spectrum(h: np.ndarray, L: int, cache: dict[int, np.ndarray]) -> np.ndarray:
    """The rfft of the impulse responses h (N, ns, na), cut or zero-padded to length L, kept in
    ``cache`` per length (the linear block's ``spectra``: shared by every run on the block)."""
    if L not in cache:
        N, ns, na = h.shape
        hl = np.zeros((L, ns, na))
        m = min(L, N)
        hl[:m] = h[:m]
        cache[L] = sfft.rfft(hl, axis=0)
    return cache[L]


def kernel_spectra(H: np.ndarray, N: int) -> dict[int, np.ndarray]:
    """A ``spectra`` cache for :func:`march` (see :func:`_h_spectrum`) holding the kernel's spectrum
    at the window's length N, from the spectrum ``H`` (N // 2 + 1, ns, na) that h was formed from
    (``h = irfft(H, n=N)``): the rfft of h is H to rounding, without the imaginary parts at 0 and
    at Nyquist, which irfft ignores. Saves the march one N-point transform per run."""
    Hs = np.array(H, dtype=complex)
    Hs.imag[0] = 0.0
    if N % 2 == 0:
        Hs.imag[-1] = 0.0
    return {N: Hs}


def _leaf_function(prog: Program, arrays: tuple, settings: tuple) -> Callable[[int, int], None]:
    """The leaf of the march over steps lo..hi-1: the compiled ``_leaf``, or the same body run by
    Python when the program holds USERFUN elements. ``arrays`` = (yl, hist, h, u, sigs, time) and
    ``settings`` = (tol, maxit, stats, orders, xh, dt, hr, peak, divlim, fe), as :func:`_leaf_body`
    takes them."""
    yl, hist, h, u, sigs, time = arrays
    tol, maxit, stats, orders, xh, dt, hr, peak, divlim, fe = settings
    body = _python_leaf(prog) if prog.has_user else _leaf

    def leaf_fn(lo: int, hi: int) -> None:
        body(lo, hi, yl, hist, h, u, sigs, time, prog.ip, prog.fp, prog.ws, tol, maxit, stats, orders, xh, dt, hr,
             peak, divlim, fe)

    return leaf_fn


def _open_function(prog: Program, arrays: tuple, settings: tuple) -> Callable[[int, int], None]:
    """The open loop's steps lo..hi-1 (:func:`_open_body`), with :func:`_leaf_function`'s arguments."""
    yl, hist, h, u, sigs, time = arrays
    _, maxit, stats, orders, xh, dt, _, peak, divlim, fe = settings  # no tolerance or leaf kernel: no iterations

    def open_fn(lo: int, hi: int) -> None:
        _open(lo, hi, yl, hist, h, u, sigs, time, prog.ip, prog.fp, prog.ws, maxit, stats, orders, xh, dt, peak,
              divlim, fe)

    return open_fn


def _early_stop(divlim: float | None, forced_end: int, ns: int) -> tuple[np.ndarray, float, int]:
    """The early-stop settings of :func:`_leaf_body` (TIMEF DIVLIM): the running peaks (ns,) of the
    forced part, the limit factor (-1: no early stop) and the forced part's length in samples."""
    on = divlim is not None and forced_end > 0
    return np.zeros(ns), float(divlim) if on else -1.0, int(forced_end) if on else 0


def _progress_bar(n_steps: int) -> object:
    """A tqdm bar of the march's steps on stderr."""
    import sys

    from tqdm import tqdm

    return tqdm(total=n_steps, desc="march", unit="step", unit_scale=True, file=sys.stderr, leave=False,
                mininterval=0.5)


class _BatchRun:
    """The state of one run of :func:`march_batch`: its arrays, leaf and early-stop test."""

    def __init__(self, yl: np.ndarray, h: np.ndarray, hr: np.ndarray, prog: Program, time: np.ndarray, tol: float,
                 maxit: int, orders: np.ndarray, divlim: float | None, forced_end: int) -> None:
        N, ns = yl.shape
        na = h.shape[2]
        self.yl, self.prog = yl, prog
        self.u, self.sigs = np.zeros((N, na)), np.zeros((N, len(prog.names)))
        self.xh, self.hist = np.zeros((N, ns)), np.zeros((N, ns))
        self.stats = np.array([0, 0, -1], dtype=np.int64)
        self.stop = -1
        self.u_spectrum: np.ndarray | None = None  # rfft(u, axis=0), formed for the open loop's tail
        dt = float(time[1] - time[0]) if N > 1 else 1.0
        arrays = (yl, self.hist, h, self.u, self.sigs, time)
        settings = (tol, maxit, self.stats, orders, self.xh, dt, hr) + _early_stop(divlim, forced_end, ns)
        self.kern = _leaf_function(prog, arrays, settings)
        # the first step from which every actuator's input is off (the loop open): the tail (none for a
        # USERFUN graph, whose steps all go through the Python leaf)
        self.off = N if prog.has_user else int(np.searchsorted(time[:N], prog.off_time(), side="left"))
        self.open = None if prog.has_user else _open_function(prog, arrays, settings)

    def leaf(self, lo: int, hi: int) -> None:
        """March steps lo..hi-1 (to the early stop, as in :func:`march`)."""
        self.kern(lo, hi)
        self.stop = int(self.stats[2])

    def tail(self, lo: int, hist: np.ndarray) -> None:
        """The open loop's steps lo.. (lo >= ``off``), ``hist`` (N - lo, ns) their whole history sum."""
        self.hist[lo:] = hist
        self.open(lo, self.hist.shape[0])
        self.stop = int(self.stats[2])

    def result(self) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
        if self.stop >= 0:
            self.u[self.stop:] = 0.0
            self.sigs[self.stop:] = 0.0
        return self.u, self.sigs, {"max_iterations": int(self.stats[0]), "unconverged_steps": int(self.stats[1]),
                                   "stop_index": int(self.stop)}


def march_batch(yls: list[np.ndarray], h: np.ndarray, progs: list[Program], time: np.ndarray,
                tol: float = 1e-11, maxit: int = 25, leaf: int | None = None, orders: np.ndarray | None = None,
                divlims: list[float | None] | None = None, forced_ends: list[int] | None = None,
                spectra: dict | None = None, on_leaf: Callable[[int], object] | None = None,
                u_spectra: list | None = None) -> list[tuple[np.ndarray, np.ndarray, dict[str, int]]]:
    """:func:`march` for several runs that share the impulse responses ``h`` (one linear block):
    run r has its own forced response ``yls[r]`` (N, ns), nonlinear block ``progs[r]``, early-stop
    limit ``divlims[r]`` and forced part ``forced_ends[r]``. The runs go through the convolution
    together (:class:`_History`): every history FFT is one transform over the runs still marching;
    the leaves are marched run by run (``on_leaf(steps)`` after each). Returns :func:`march`'s
    triple per run (the same values to rounding as one :func:`march` call each); ``u_spectra`` gets
    each run's spectrum of u as :func:`march` gives it."""
    R = len(progs)
    if R == 0:
        return []
    N, ns = yls[0].shape
    na = h.shape[2]
    leaf = leaf_size(ns, na) if leaf is None else leaf
    orders = np.zeros(ns, dtype=np.int64) if orders is None else np.asarray(orders, dtype=np.int64)
    divlims = divlims if divlims is not None else [None] * R
    forced_ends = forced_ends if forced_ends is not None else [0] * R
    hr = _reversed_h(h, leaf)
    runs = [_BatchRun(yls[r], h, hr, progs[r], time, tol, maxit, orders, divlims[r], forced_ends[r])
            for r in range(R)]
    _History(h, leaf, runs, {} if spectra is None else spectra, on_leaf).solve()
    if u_spectra is not None:
        u_spectra.extend(r.u_spectrum for r in runs)
    return [r.result() for r in runs]


def _inputs(runs: list[_BatchRun], a: int, b: int) -> np.ndarray:
    """The runs' inputs u[a:b] side by side (b - a, R, na) (a view for one run)."""
    if len(runs) == 1:
        return runs[0].u[a:b, None, :]
    return np.stack([r.u[a:b] for r in runs], axis=1)


SPAN = 16
"""The most leaves in one uniformly partitioned span of the history convolution (:class:`_History`)."""
SPAN_BYTES = 64 * 2**20
"""The spectra one span keeps (its inputs' per run and the kernel segments') stay below this."""


class _History:
    """The history sums of the march, ``sum_{m < leaf start} h[n - m] u[m]``, for a batch of runs.

    Two levels. Above, divide and conquer on a power-of-two grid: the contribution of u[l:mid] to
    s[mid:r] is one FFT convolution of length r - l (its cost grows as N log^2 N). Below, spans of
    up to ``SPAN`` leaves of B steps are uniformly partitioned: each leaf's inputs are transformed
    once (length 2B), and before leaf i of a span is marched its history from the span's earlier
    leaves j is one inverse transform of ``sum_j U_j G_(i-j)``, G_d the spectrum of the kernel
    segment h[(d-1)B : (d+1)B] (lags up to 2B - 1 from each leaf; the second half of the length-2B
    circular convolution is exact, no wrap-round). A span costs two transforms of length 2B per
    leaf instead of the log2(span) levels of larger ones. The kernel spectra are kept in ``cache``
    (the linear block's: shared by every run on it). Both levels end at ``end``, the step from which
    every run's loop is open (``_BatchRun.off``); after it, one FFT convolution of all the inputs
    gives the rest of the history (:meth:`solve`)."""

    def __init__(self, h: np.ndarray, leaf: int, runs: list[_BatchRun], cache: dict,
                 on_leaf: Callable[[int], object] | None) -> None:
        self.h, self.leaf, self.runs, self.cache, self.on_leaf = h, leaf, runs, cache, on_leaf
        self.N, self.ns, self.na = h.shape
        self.end = max(r.off for r in runs)  # the convolution's march ends there; the tail follows
        per_leaf = 16 * (leaf + 1) * self.na * (len(runs) + self.ns)
        self.span = max(1, min(SPAN, SPAN_BYTES // per_leaf))

    def solve(self) -> None:
        """March every run over the window: to the last run's ``off`` step, then the open loop's
        tail, whose history from the inputs before it is one FFT convolution."""
        top = self.leaf
        while top < self.end:
            top *= 2
        if self.end > 0:
            self._node(0, top)
        live = self._live()
        if self.end >= self.N or not live:
            return
        L = self.N  # lags up to N - 1: no wrap-round (and the linear block holds h's spectrum at N)
        U = sfft.rfft(_inputs(live, 0, self.end), n=L, axis=0)
        C = sfft.irfft(self._times(self._spectrum(L), U), n=L, axis=0)[self.end:self.N]
        for k, r in enumerate(live):
            r.tail(self.end, C[:, k])
            r.u_spectrum = U[:, k]  # the tail's inputs are 0 (+-0.0): the spectrum of the whole u
        if self.on_leaf is not None:
            self.on_leaf(self.N - self.end)

    def _live(self) -> list[_BatchRun]:
        return [r for r in self.runs if r.stop < 0]

    def _node(self, lo: int, hi: int) -> None:
        if lo >= self.end or not self._live():
            return
        if hi - lo <= self.span * self.leaf:
            self._span(lo, hi)
            return
        mid = (lo + hi) // 2
        self._node(lo, mid)
        live = self._live()
        if mid < self.end and live:
            L = hi - lo
            U = sfft.rfft(_inputs(live, lo, mid), n=L, axis=0)  # (f, R, na)
            C = sfft.irfft(self._times(self._spectrum(L), U), n=L, axis=0)
            end = min(hi, self.end)
            for k, r in enumerate(live):
                r.hist[mid:end] += C[mid - lo:end - lo, k]
        self._node(mid, hi)

    def _span(self, lo: int, hi: int) -> None:
        """March leaves lo, lo + B, ... (< hi) with the uniformly partitioned history."""
        B, end = self.leaf, self.end  # the leaves stop where the open loop's tail begins
        nb = (min(hi, end) - lo + B - 1) // B
        G = self._segments(nb - 1)
        Us = np.zeros((max(nb - 1, 0), B + 1, len(self.runs), self.na), dtype=complex)
        for i in range(nb):
            a, b = lo + i * B, min(lo + (i + 1) * B, end)
            if not self._live():
                return
            if i > 0:  # the history from leaves 0..i-1 of the span: G_i .. G_1 against U_0 .. U_(i-1)
                S = self._times(G[i - 1::-1], Us[:i], summed=True)
                C = sfft.irfft(S, n=2 * B, axis=0)[B:B + b - a]
                for k, r in enumerate(self.runs):
                    if r.stop < 0:
                        r.hist[a:b] += C[:, k]
            for r in self._live():
                r.leaf(a, b)
            if self.on_leaf is not None:
                self.on_leaf(b - a)
            if i < nb - 1:
                Us[i] = sfft.rfft(_inputs(self.runs, a, b), n=2 * B, axis=0)

    def _times(self, H: np.ndarray, U: np.ndarray, summed: bool = False) -> np.ndarray:
        """The kernel spectra H (..., f, ns, na) times the input spectra U (..., f, R, na), summed over
        the actuators (and with ``summed`` over the leading axis): (f, R, ns)."""
        if self.ns == 1 and self.na == 1:
            P = H[..., 0, 0][..., None] * U[..., 0]
            return (P.sum(axis=0) if summed else P)[..., None]
        return np.einsum("jfsa,jfra->frs" if summed else "fsa,fra->frs", H, U)

    def _spectrum(self, L: int) -> np.ndarray:
        """The rfft of h cut or zero-padded to length L (a divide-and-conquer node's kernel)."""
        return _h_spectrum(self.h, L, self.cache)

    def _segments(self, count: int) -> np.ndarray:
        """G (>= count, B + 1, ns, na): G[d - 1] the spectrum of the kernel segment h[(d-1)B : (d+1)B]
        (0 beyond the window), d = 1, 2, ... (one transform for a span's leaves, kept for later
        spans and runs)."""
        B = self.leaf
        key = ("segments", B)
        G = self.cache.get(key)
        have = 0 if G is None else G.shape[0]
        if have < count:
            g = np.zeros((count - have, 2 * B, self.ns, self.na))
            for d in range(have + 1, count + 1):
                a, b = (d - 1) * B, min((d + 1) * B, self.N)
                if a < b:
                    g[d - 1 - have, :b - a] = self.h[a:b]
            new = sfft.rfft(g, axis=1)
            G = new if G is None else np.concatenate([G, new])
            self.cache[key] = G
        return G
