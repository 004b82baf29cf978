"""The Increased Order Model solver (paper section 2.2).

1. The linear block in the frequency domain: at the FFT frequencies omega_k = 2 pi k /(N DT),
   ``A(i omega) = -omega^2 GM + i omega GC + GK - q Q(i k)`` is solved for the actuator
   columns B (the loop's inputs) and the DFORCE directions. Only these columns are kept
   (memory N x n x (na + nd), never N x n x n).
2. The loop's FRFs ``Y_LU = C A^-1 B`` (sensor rows C, times (i omega)^order for VELO/ACCE)
   and the sensors' response to the external forces ``y_L``.
3. Impulse responses and ``y_L(t)`` by IFFT.
4. The time march (``march.py``) with the nonlinear block.
5. The final response rebuilt in the frequency domain from the actuator inputs:
   ``X = A^-1 (F + B U)``, ``xi = IFFT(X)``.

``LinearBlock`` holds steps 1-3; runs that share the structure, aerodynamics, flight
condition, window, sensors, actuators and force DOFs reuse it (``LinearBlockCache``).
"""

from __future__ import annotations

import hashlib
import math
import time as _time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from ..errors import DeckError, NumericalCheckError
from ..model.model import Model
from ..nonlinear.elements import apply_preloads, compile_graph, reset_users
from ..result import Result
from . import diagnostics
from .march import march

CHUNK_BYTES = 64 * 2**20


@dataclass
class LinearBlock:
    """The frequency-domain solution of the linear block for one model's loop."""

    omega: np.ndarray  # (nf,) rad/s
    xb: np.ndarray  # (nf, n, na) A^-1 B
    xd: np.ndarray  # (nf, n, nd) A^-1 phi_d for each distinct DFORCE DOF
    force_dofs: list[tuple[int, int]]
    ylu: np.ndarray  # (nf, ns, na)
    h: np.ndarray  # (N, ns, na) impulse responses, actuator input -> sensor displacement, per input sample
    h_coll: np.ndarray  # (N, na + nd) collocated impulse responses (for the stability check)
    crows: np.ndarray  # (ns, n) sensor rows
    orders: np.ndarray  # (ns,)
    k_needed: float
    aero_warnings: list[str]
    core: dict | None = None  # the core-stability verdict (depends only on what the block depends on)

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


def solve_linear_block(model: Model) -> LinearBlock:
    """Steps 1-3 of the IOM for ``model`` (see the module docstring)."""
    st, w = model.structure, model.window
    assert w is not None
    N, dt, n = w.n, w.dt, st.n
    omega = 2.0 * np.pi * np.arange(N // 2 + 1) / (N * dt)
    nf = omega.size
    crows, orders, bcols, fdofs, dcols = _loop_arrays(model)
    rhs = np.concatenate([bcols, dcols], axis=1).astype(complex)
    na, nd = bcols.shape[1], dcols.shape[1]
    xb = np.empty((nf, n, na), dtype=complex)
    xd = np.empty((nf, n, nd), dtype=complex)
    q = model.q
    aero = model.aero if (model.aero is not None and q > 0.0) else None
    chunk = max(16, int(CHUNK_BYTES // (16 * n * n * 3)))
    kmax = 0.0
    for i0 in range(0, nf, chunk):
        om = omega[i0:i0 + chunk]
        A = -(om**2)[:, None, None] * st.GM + 1j * om[:, None, None] * st.GC + st.GK  # complex (nc, n, n)
        if aero is not None:
            k = om * model.refc / (2.0 * model.velocity)
            kmax = max(kmax, float(k[-1]))
            A -= q * aero.q_matrix(k)
        try:
            X = np.linalg.solve(A, np.broadcast_to(rhs, (A.shape[0], n, na + nd)))
        except np.linalg.LinAlgError:
            X = None
        if X is None or not np.all(np.isfinite(X)):
            bad = _first_singular(A)
            raise NumericalCheckError(
                f"the linear block A(i omega) is singular at {om[bad] / (2 * np.pi):.4g} Hz"
                + (" (omega = 0: a mode with no stiffness; add a fictitious spring with CELAS2 and cancel it "
                   "with a GAIN in the loop until the SWITCH)" if om[bad] == 0 else ""),
                check="linear_block_singular")
        xb[i0:i0 + chunk] = X[:, :, :na]
        xd[i0:i0 + chunk] = X[:, :, na:]
    ylu_disp = np.einsum("sn,fna->fsa", crows, xb)
    ylu = ylu_disp * derivative_factors(omega, orders)[:, :, None]
    # the march works on displacements (a VELO / ACCE sensor is differentiated inside the step)
    h = sfft.irfft(ylu_disp, n=N, axis=0) if na else np.zeros((N, len(orders), 0))
    # collocated responses (each actuator and force direction seen at its own DOF): a mode that the
    # run excites shows in them, so their anticausal part reveals any unstable mode that matters
    coll = [np.einsum("n,fn->f", bcols[:, j].real, xb[:, :, j]) for j in range(na)]
    coll += [np.einsum("n,fn->f", dcols[:, j].real, xd[:, :, j]) for j in range(nd)]
    h_coll = sfft.irfft(np.array(coll).T, n=N, axis=0) if coll else np.zeros((N, 0))
    warns: list[str] = []
    if aero is not None:
        from ..aero.base import aero_warnings

        warns = aero_warnings(aero)
        if aero.k_max is not None and kmax > aero.k_max * (1 + 1e-9):
            warns.append(f"the aerodynamic table goes up to k = {aero.k_max:.4g}; the run needed k up to "
                         f"{kmax:.4g} (the Nyquist frequency pi/DT, at V = {model.velocity:g}): above "
                         f"k = {aero.k_max:.4g} the last value was held. Extend the table or make DT larger")
    return LinearBlock(omega, xb, xd, fdofs, ylu, h, h_coll, crows, orders, kmax, warns)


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
    result is then not to be trusted).
    """
    if model.window is None:
        raise DeckError("a run needs a TIMEF card (the time window)", file=model.deck.path)
    t_start = _time.perf_counter()
    w = model.window
    N, time = w.n, w.time
    lb = cache.get(model) if cache is not None else solve_linear_block(model)
    g = model.graph
    warnings = list(model.warnings) + list(lb.aero_warnings)
    if not np.all(np.isfinite(lb.h)):
        raise NumericalCheckError("the loop's impulse responses hold NaN or Inf (check the Q table and the "
                                  "structure)", check="nonfinite")
    if lb.core is None:
        lb.core = diagnostics.core_stability(model, lb)
    core = lb.core
    if check_core and core["unstable"]:
        raise NumericalCheckError(core["message"], check="unstable_core")
    # response to the external forces
    xl = np.zeros((lb.omega.size, model.n), dtype=complex)
    for f in model.forces:
        d = lb.force_dofs.index(f.dof)
        xl += lb.xd[:, :, d] * sfft.rfft(f.samples)[:, None]
    yl_disp_w = lb.sensor_displacements(xl)  # the march works on displacements
    yl_w = yl_disp_w * derivative_factors(lb.omega, lb.orders) if lb.orders.any() else yl_disp_w
    yl = sfft.irfft(yl_disp_w, n=N, axis=0)
    prog = compile_graph(g)
    reset_users(prog)
    apply_preloads(prog, g, w.t0)
    divlim = _divergence_limit(model)
    t_force = max((f.t_end for f in model.forces), default=time[0])
    forced_end = int(np.searchsorted(time, t_force, side="right"))
    if g.actuators:
        u, sigs, stats = march(yl, lb.h, prog, time, orders=lb.orders, divlim=divlim, forced_end=forced_end)
    else:  # no loop (a deck with signals must have an ACTUATOR: build_graph checks it)
        u = np.zeros((N, 0))
        sigs = np.zeros((N, len(prog.names)))
        stats = {"max_iterations": 0, "unconverged_steps": 0, "stop_index": -1}
    stop = int(stats.get("stop_index", -1))
    if not np.all(np.isfinite(sigs)):
        bad = int(np.nonzero(~np.all(np.isfinite(sigs), axis=1))[0][0])
        raise NumericalCheckError(f"the march produced NaN or Inf at t = {time[bad]:.6g} s (the response grew "
                                  "without bound): shorten the simulation zone or check the elements",
                                  check="nonfinite")
    # step 5: the final response in the frequency domain
    U = sfft.rfft(u, axis=0)
    X = xl + np.einsum("fna,fa->fn", lb.xb, U)
    xi = sfft.irfft(X, n=N, axis=0)
    y_reb = sfft.irfft(yl_w + np.einsum("fsa,fa->fs", lb.ylu, U), n=N, axis=0)
    signals = {name: sigs[:, k].copy() for k, name in enumerate(prog.names)}
    outputs = {f"{gid}_{c}": xi @ model.structure.phi[(gid, c)] for gid, c in model.outgrids}
    switch_times = g.switch_times
    zone_end = min(switch_times) if switch_times else time[-1] + w.dt
    in_zone = time < zone_end
    loops = {name: (signals[x][in_zone], signals[y][in_zone]) for name, x, y in model.loops}
    diag = diagnostics.run_diagnostics(model, lb, sigs, prog, y_reb, xi, stats, core, stop=stop)
    warnings += diag.pop("warnings")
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
    diag["status_reasoning"] = reasoning
    diag["stop_index"] = stop
    diag["stop_time"] = stop_time
    diag["wall_time"] = _time.perf_counter() - t_start
    static = {}
    if prog.static_values is not None:
        static = {n: float(v) for n, v in zip(prog.names, prog.static_values, strict=True)}
    return Result(time=time, signals=signals, xi=xi, outputs=outputs, loops=loops, status=status,
                  diagnostics=diag, velocity=model.velocity, density=model.density, dt=w.dt,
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
