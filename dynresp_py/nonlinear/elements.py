"""The nonlinear elements as compiled kernels, and the signal graph as a flat program.

The graph of ``model.graph`` is flattened into arrays (``Program``): node k has a row of
integers (its opcode, input range, parameter range, state range and sensor); its input is
``sum_j w_j * signal[idx_j]`` over its input range, its real parameters are a slice of ``fp``
and its state a slice of the state slots.
:func:`eval_nodes` evaluates a range of nodes in order (a trial evaluation: it writes
trial states, never the committed ones) and :func:`commit_nodes` accepts a step; both are
numba-compiled and work on three packed arrays, so the compiled march passes no more
than three arrays per call (each array argument costs reference counting). Decks with a
USERFUN element evaluate the ranges between user nodes with the same :func:`eval_nodes`
and call the user's objects in between (``Program.evaluate``).

Each element kind is declared once in :mod:`.kinds` (its opcode, parameters and packing);
its kernel function is here. Semantics (deck.md): SLIDER elements are Maxwell slip elements in incremental form,
``m_j(n) = clip(m_j(n-1) + K_j (x(n) - x(n-1)), -F_j, F_j)``; NLGAIN ``G(x) x`` and
NLTABLE ``T(x)`` read a TABLED1 with linear interpolation held flat beyond its ends;
FREEPLAY ``K (x -/+ GAP/2)`` outside the gap; NLCUBIC ``K1 x + K3 x^3``; SIGNAL a TABLED1 read at
t; TFUNC a linear transfer function stepped exactly for a piecewise-linear input. With a PRELOAD every nonlinear element
is evaluated at ``static_in + increment`` and returns ``output - static_out``.

Layer 3 (tests/test_layers.py): imported within ``nonlinear`` and by model, result and the layers above.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys
from collections import OrderedDict
from typing import Any

import numpy as np
from numba import njit

from ..errors import DeckError
from .kinds import KINDS

# The opcodes come from the element declarations (``nonlinear.kinds``); the kernel's dispatch
# compares them for equality only. Numba freezes these globals when it compiles.
OP_SENSOR, OP_GAIN, OP_SUM, OP_SWITCH = (KINDS[n].opcode for n in ("SENSOR", "GAIN", "SUM", "SWITCH"))
OP_NLGAIN, OP_NLTABLE, OP_SLIDER, OP_FREEPLAY = (KINDS[n].opcode for n in ("NLGAIN", "NLTABLE", "SLIDER",
                                                                             "FREEPLAY"))
OP_USER, OP_NLCUBIC = KINDS["USERFUN"].opcode, KINDS["NLCUBIC"].opcode
OP_SIGNAL, OP_TFUNC = KINDS["SIGNAL"].opcode, KINDS["TFUNC"].opcode
OPCODES = {n: k.opcode for n, k in KINDS.items()}


# Header of the packed integer program ``ip`` (offsets into ip, fp and ws)
H_K, H_NA, H_NS, H_NODES, H_INIDX, H_ACT, H_INW, H_STATE, H_TRIAL, H_XPREV, H_SIN, H_SOUT, H_SIG, H_XIN, \
    H_SENS = range(15)
HEADER = 15

# One row of ``NODE_W`` integers per node at ``ip[H_NODES]``, everything the kernel reads of node k in
# one place (measured: a third faster than one array per attribute): its opcode, its inputs
# ``IN0:IN1`` (positions in the weights ``fp[H_INW:]`` and signal indices ``ip[H_INIDX:]``), its
# parameters ``fp[R0:R1]`` (absolute), its state slots ``ST0:ST1`` and its sensor index (-1: none).
N_OP, N_IN0, N_IN1, N_R0, N_R1, N_ST0, N_ST1, N_SENS = range(8)
NODE_W = 8


# --- the kernel functions, one per element kind ---------------------------------------
# A nonlinear element reads the absolute input ``xa`` (static + increment) and its packed
# parameters ``fp[r0:r1]`` (laid out by its ``ElementKind.pack``) and returns its output.

@njit(cache=True, error_model="numpy", inline="always")
def table_value(xa: float, fp: np.ndarray, r0: int, r1: int) -> float:
    """TABLED1 ``x = fp[r0:r0+m]``, ``y = fp[r0+m:r1]`` at ``xa``: linear, held flat beyond the ends."""
    m = (r1 - r0) // 2
    if xa <= fp[r0]:
        return fp[r0 + m]
    if xa >= fp[r0 + m - 1]:
        return fp[r0 + 2 * m - 1]
    lo = 0
    hi = m - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fp[r0 + mid] <= xa:
            lo = mid
        else:
            hi = mid
    x0 = fp[r0 + lo]
    return fp[r0 + m + lo] + (fp[r0 + m + hi] - fp[r0 + m + lo]) * (xa - x0) / (fp[r0 + hi] - x0)


@njit(cache=True, error_model="numpy", inline="always")
def freeplay_value(xa: float, fp: np.ndarray, r0: int) -> float:
    """FREEPLAY ``K = fp[r0]``, ``GAP = fp[r0+1]``: K (xa -/+ GAP/2) outside the gap, 0 inside."""
    half = 0.5 * fp[r0 + 1]
    if xa > half:
        return fp[r0] * (xa - half)
    if xa < -half:
        return fp[r0] * (xa + half)
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def cubic_value(xa: float, fp: np.ndarray, r0: int) -> float:
    """NLCUBIC ``K1 = fp[r0]``, ``K3 = fp[r0+1]``: K1 xa + K3 xa^3."""
    return fp[r0] * xa + fp[r0 + 1] * (xa * xa * xa)


@njit(cache=True, error_model="numpy", inline="always")
def slider_value(dx: float, fp: np.ndarray, r0: int, r1: int, ws: np.ndarray, st: int, tr: int) -> float:
    """SLIDER (Maxwell slip) ``K_j = fp[r0:r0+ne]``, ``F_j = fp[r0+ne:r1]``: trial moments
    ``ws[tr+j] = clip(ws[st+j] + K_j dx, -F_j, F_j)`` from the committed ones; returns their sum."""
    ne = (r1 - r0) // 2
    out = 0.0
    for j in range(ne):
        fj = fp[r0 + ne + j]
        mj = ws[st + j] + fp[r0 + j] * dx
        if mj > fj:
            mj = fj
        elif mj < -fj:
            mj = -fj
        ws[tr + j] = mj
        out += mj
    return out


@njit(cache=True, error_model="numpy", inline="always")
def tfunc_value(x: float, x0: float, fp: np.ndarray, r0: int, ws: np.ndarray, st: int, tr: int) -> float:
    """TFUNC: packed ``m, Ad (m*m, row-major), G0, G1, C, D`` from ``fp[r0]``; the trial state
    ``ws[tr:tr+m] = Ad z + G0 x0 + G1 x`` from the committed ``z = ws[st:st+m]`` and input ``x0``
    (first-order hold over the step); returns ``C . trial + D x``."""
    m = int(fp[r0])
    pa = r0 + 1
    p0 = pa + m * m
    p1 = p0 + m
    pc = p1 + m
    out = fp[pc + m] * x
    for i in range(m):
        zi = fp[p0 + i] * x0 + fp[p1 + i] * x
        for j in range(m):
            zi += fp[pa + i * m + j] * ws[st + j]
        ws[tr + i] = zi
        out += fp[pc + i] * zi
    return out


@njit(cache=True, error_model="numpy", inline="always")
def has_state(op: int) -> bool:
    """Does a node of kind ``op`` carry committed state (the kinds declared ``stateful`` in
    ``kinds.KINDS``: SLIDER, TFUNC; tests/test_march_tail.py checks the two agree)? The kinds
    without it, USERFUN aside, are :func:`memoryless_value`'s. Shared by :func:`eval_nodes` and the
    march's node-by-node open loop (``solvers.march``)."""
    return op == OP_SLIDER or op == OP_TFUNC


@njit(cache=True, error_model="numpy", inline="always")
def memoryless_value(op: int, x: float, sin: float, sout: float, t: float, fp: np.ndarray, r0: int,
                     r1: int) -> float:
    """The output of a node of a kind without state (GAIN, SUM, SWITCH, NLGAIN, NLTABLE, FREEPLAY,
    NLCUBIC, SIGNAL) from its input ``x`` at time ``t``; a nonlinear kind is evaluated at the absolute
    input ``sin + x`` and returns its output less ``sout`` (the PRELOAD static input and output).
    Shared by :func:`eval_nodes` and the march's node-by-node open loop (``solvers.march``)."""
    if op == OP_GAIN or op == OP_SUM:
        return x
    if op == OP_SWITCH:
        return x if t < fp[r0] else 0.0
    xa = sin + x
    if op == OP_NLGAIN:
        out = table_value(xa, fp, r0, r1) * xa
    elif op == OP_NLTABLE:
        out = table_value(xa, fp, r0, r1)
    elif op == OP_FREEPLAY:
        out = freeplay_value(xa, fp, r0)
    elif op == OP_NLCUBIC:
        out = cubic_value(xa, fp, r0)
    elif op == OP_SIGNAL:  # a command read at t (its input is unused)
        out = table_value(t, fp, r0, r1)
    else:
        out = 0.0
    return out - sout


def _eval_nodes(k0: int, k1: int, ip: np.ndarray, fp: np.ndarray, ws: np.ndarray, t: float) -> None:
    """Trial evaluation of nodes k0..k1-1 (in order) at time ``t``; the one statement of the semantics.

    Reads the sensor values ``ws[sens]`` and writes each node's input ``ws[xin + k]`` and output
    ``ws[sig + k]``; SLIDER writes trial element moments (from the committed ones), never the
    committed state. USERFUN nodes are left to the caller (their output is kept as it is).
    """
    o_nodes, o_inidx, o_inw = ip[H_NODES], ip[H_INIDX], ip[H_INW]
    o_state, o_trial, o_xprev, o_sin = ip[H_STATE], ip[H_TRIAL], ip[H_XPREV], ip[H_SIN]
    o_sout, o_sig, o_xin, o_sens = ip[H_SOUT], ip[H_SIG], ip[H_XIN], ip[H_SENS]
    for k in range(k0, k1):
        row = o_nodes + NODE_W * k
        x = 0.0
        for j in range(ip[row + N_IN0], ip[row + N_IN1]):
            x += fp[o_inw + j] * ws[o_sig + ip[o_inidx + j]]
        ws[o_xin + k] = x
        op = ip[row + N_OP]
        r0 = ip[row + N_R0]
        r1 = ip[row + N_R1]
        if op == OP_SENSOR:
            out = ws[o_sens + ip[row + N_SENS]]
        elif op != OP_USER and not has_state(op):  # the kinds without state first
            out = memoryless_value(op, x, ws[o_sin + k], ws[o_sout + k], t, fp, r0, r1)
        elif op == OP_USER:
            continue
        elif op == OP_TFUNC:  # linear, on increments, from the committed state and input
            s0 = ip[row + N_ST0]
            out = tfunc_value(x, ws[o_xprev + k], fp, r0, ws, o_state + s0, o_trial + s0)
        else:  # SLIDER, incremental from the committed state
            s0 = ip[row + N_ST0]
            xa = ws[o_sin + k] + x
            out = slider_value(xa - ws[o_xprev + k], fp, r0, r1, ws, o_state + s0, o_trial + s0) - ws[o_sout + k]
        ws[o_sig + k] = out


def _commit_nodes(k0: int, k1: int, ip: np.ndarray, ws: np.ndarray) -> None:
    """Accept the last trial evaluation of nodes k0..k1-1 as the committed step (element states,
    absolute inputs).

    Every state slot is committed (trial -> state); only stateful kinds have slots."""
    o_nodes, o_state, o_trial = ip[H_NODES], ip[H_STATE], ip[H_TRIAL]
    o_xprev, o_sin, o_xin = ip[H_XPREV], ip[H_SIN], ip[H_XIN]
    for k in range(k0, k1):
        row = o_nodes + NODE_W * k
        for j in range(ip[row + N_ST0], ip[row + N_ST1]):
            ws[o_state + j] = ws[o_trial + j]
        ws[o_xprev + k] = ws[o_sin + k] + ws[o_xin + k]


# Each kernel is compiled as a function (called from Python, by the static loading and by the
# march's rare Newton steps) and, inlined, into the march's step (``solvers.march``), where a call
# per evaluation cost about 10 % of the step on the softening section and the missile fin. The
# Newton steps call it: a second inlined copy doubled the march's first compilation.
eval_nodes = njit(cache=True, error_model="numpy")(_eval_nodes)
commit_nodes = njit(cache=True, error_model="numpy")(_commit_nodes)
eval_nodes_inline = njit(cache=True, error_model="numpy", inline="always")(_eval_nodes)
commit_nodes_inline = njit(cache=True, error_model="numpy", inline="always")(_commit_nodes)


class Program:
    """The flat form of a signal graph: three packed arrays for the compiled kernels.

    ``ip`` (int64): a header of offsets, then one row per node (``NODE_W`` integers: opcode, input
    range, parameter range, state range, sensor index), the input signal indices and the actuators'
    signal indices. ``fp`` (float64): input
    weights and element parameters. ``ws`` (float64, mutable): committed and trial element states,
    committed absolute inputs, static inputs and outputs, signal values, node inputs, sensors.
    The attributes ``sig``, ``xin``, ``state``, ``static_in`` ... are views into ``ws``.
    """

    def __init__(self, names: list[str], ops: list[int], in_ptr: list[int], in_idx: list[int],
                 in_w: list[float], rp_ptr: list[int], rpar: list[float], st_ptr: list[int],
                 sens_of: list[int], act_sig: list[int], ns: int, users: dict[int, Any],
                 user_cards: dict[int, Any] | None = None) -> None:
        K, nst = len(names), st_ptr[-1]
        self.names = names
        self.users = users
        self.user_cards = user_cards or {}
        self.static_values: np.ndarray | None = None
        o_rpar = len(in_w)  # the parameters follow the input weights in fp
        rows = [[ops[k], in_ptr[k], in_ptr[k + 1], o_rpar + rp_ptr[k], o_rpar + rp_ptr[k + 1], st_ptr[k],
                 st_ptr[k + 1], sens_of[k]] for k in range(K)]
        ints = [[v for r in rows for v in r], in_idx, act_sig]
        offs, pos = [], HEADER
        for arr in ints:
            offs.append(pos)
            pos += len(arr)
        ip = np.zeros(pos, dtype=np.int64)
        for o, arr in zip(offs, ints, strict=True):
            ip[o:o + len(arr)] = arr
        ip[H_K], ip[H_NA], ip[H_NS] = K, len(act_sig), ns
        ip[H_NODES], ip[H_INIDX], ip[H_ACT] = offs
        self.fp = np.array(list(in_w) + list(rpar), dtype=float)
        ip[H_INW] = 0
        sizes = [nst, nst, K, K, K, K, K, max(ns, 1)]
        wo = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        ip[H_STATE:H_SENS + 1] = wo[:-1]
        self.ws = np.zeros(int(wo[-1]))
        self.ip = ip
        v = [self.ws[wo[i]:wo[i + 1]] for i in range(len(sizes))]
        self.state, self.trial, self.xprev, self.static_in, self.static_out, self.sig, self.xin, self.sens = v
        self.ops = np.asarray(ops, dtype=np.int64)
        by_op = {kd.opcode: kd for kd in KINDS.values()}
        self.nonlinear = np.array([by_op[op].nonlinear for op in ops], dtype=bool)
        """Per node: True when its kind is evaluated at static + increment under a PRELOAD."""
        self._user_order = sorted(users)
        # the user objects' commit methods, looked up once (a commit runs at every accepted step)
        self._user_commits = [(k, users[k].commit) for k in self._user_order if hasattr(users[k], "commit")]

    def off_time(self) -> float:
        """The time (s) from which every actuator's input is exactly 0 whatever the sensors read: a
        SWITCH is off from its TOFF, a GAIN or SUM once all its inputs are; any other node never
        (a nonlinear element, a SIGNAL or a TFUNC may give an output from a zero input). ``inf``
        when some actuator stays on, or with no actuator. From then on the loop is open and the
        response linear (the march's tail, :mod:`dynresp_py.solvers.march`)."""
        ip, K = self.ip, len(self.names)
        off = np.full(K, np.inf)
        for k in range(K):
            row = ip[H_NODES] + NODE_W * k
            op = ip[row + N_OP]
            if op == OP_SWITCH:
                off[k] = self.fp[ip[row + N_R0]]
            elif op == OP_GAIN or op == OP_SUM:
                src = ip[ip[H_INIDX] + ip[row + N_IN0]:ip[H_INIDX] + ip[row + N_IN1]]
                if src.size and src.max() < k:  # inputs evaluated before k (the program's order)
                    off[k] = off[src].max()
        acts = ip[ip[H_ACT]:ip[H_ACT] + ip[H_NA]]
        return float(off[acts].max()) if acts.size else np.inf

    @property
    def has_user(self) -> bool:
        """True when the graph holds a USERFUN node (the march then runs its leaves in Python)."""
        return bool(self.users)

    def evaluate(self, sens: np.ndarray | None, t: float) -> np.ndarray:
        """Trial evaluation (Python entry; USERFUN-aware). Returns the signal values (a view)."""
        if sens is not None:
            self.sens[:len(sens)] = sens
        k0 = 0
        for k in self._user_order:
            eval_nodes(k0, k, self.ip, self.fp, self.ws, t)
            self.evaluate_user(k, t)
            k0 = k + 1
        eval_nodes(k0, len(self.names), self.ip, self.fp, self.ws, t)
        return self.sig

    def evaluate_user(self, k: int, t: float) -> None:
        """Trial evaluation of USERFUN node k (its inputs already evaluated).

        The node's input is summed by :func:`eval_nodes` (which leaves a USERFUN output alone);
        the user's ``evaluate(t, x)`` gets the absolute input (static + increment).
        """
        eval_nodes(k, k + 1, self.ip, self.fp, self.ws, t)
        x = float(self.static_in[k] + self.xin[k])
        try:
            out = float(self.users[k].evaluate(t, x))
        except Exception as e:  # noqa: BLE001 - user code: report it at its card
            raise self._user_error(k, "evaluate", t, x, e) from None
        self.sig[k] = out - self.static_out[k]

    def commit(self, t: float) -> None:
        """Accept the last trial evaluation (at time ``t``, s)."""
        commit_nodes(0, len(self.names), self.ip, self.ws)
        for k, commit in self._user_commits:
            x = float(self.static_in[k] + self.xin[k])
            try:
                commit(t, x)
            except Exception as e:  # noqa: BLE001 - user code: report it at its card
                raise self._user_error(k, "commit", t, x, e) from None

    def commit_users_static(self, t: float) -> None:
        """Commit every user element at its static input (the end of a PRELOAD's static loading)."""
        for k, commit in self._user_commits:
            commit(t, float(self.static_in[k]))

    def _user_error(self, k: int, what: str, t: float, x: float, e: Exception) -> Exception:
        """A DeckError at the USERFUN card whose code raised ``e``."""
        card = self.user_cards.get(k)
        msg = (f"{self.names[k]}: {what}(t={t:.6g}, x={x:.6g}) raised {type(e).__name__}: {e} "
               "(see docs/userfun.md)")
        return card.error("TARGET", msg) if card is not None else DeckError(msg)


def load_user_element(target: str, params: list[Any], directory: str, card: Any) -> Any:
    """Import ``package.module:Name`` (from the deck's folder or sys.path) and build it with ``params``."""
    if ":" not in target:
        raise card.error("TARGET", f"expected package.module:Name, got {target!r}")
    modname, _, clsname = target.partition(":")
    added = directory not in sys.path
    if added:
        sys.path.insert(0, directory)
    try:
        mod = importlib.import_module(modname)
    except Exception as e:  # noqa: BLE001 - any import failure of user code is a deck error
        raise card.error("TARGET", f"cannot import {modname!r} from {directory} or sys.path: "
                                   f"{type(e).__name__}: {e}") from None
    finally:
        if added:
            sys.path.remove(directory)
    cls = getattr(mod, clsname, None)
    if cls is None:
        raise card.error("TARGET", f"module {modname!r} ({getattr(mod, '__file__', '?')}) has no {clsname!r}")
    try:
        obj = cls(*params)
    except Exception as e:  # noqa: BLE001
        raise card.error("TARGET", f"{target}({', '.join(map(repr, params))}) failed: {type(e).__name__}: {e}") \
            from None
    if not callable(getattr(obj, "evaluate", None)):
        raise card.error("TARGET", f"{target} has no evaluate(t, x) method (see docs/userfun.md)")
    return obj


def compile_graph(graph: Any) -> Program:
    """Flatten a :class:`~dynresp_py.model.graph.SignalGraph` into a :class:`Program`.

    USERFUN targets are imported from the folder of the file holding their card (or sys.path).
    """
    names = graph.names
    index = {n: i for i, n in enumerate(names)}
    sens_index = {s.name: i for i, s in enumerate(graph.sensors)}
    ops, in_ptr, in_idx, in_w, rp_ptr, rpar, st_ptr, sens_of = [], [0], [], [], [0], [], [0], []
    users: dict[int, Any] = {}
    user_cards: dict[int, Any] = {}
    for k, nd in enumerate(graph.nodes):
        ops.append(OPCODES[nd.kind])
        for ref, w in zip(nd.inputs, nd.weights, strict=True):
            in_idx.append(index[ref])
            in_w.append(w)
        in_ptr.append(len(in_idx))
        kind = KINDS[nd.kind]
        par, nst = kind.pack(nd.params)
        rpar.extend(par)
        if nd.kind == "USERFUN":
            folder = nd.card.directory or os.path.dirname(os.path.abspath(nd.card.file))
            users[k] = load_user_element(nd.params["TARGET"], nd.params["P"], folder, nd.card)
            user_cards[k] = nd.card
        rp_ptr.append(len(rpar))
        st_ptr.append(st_ptr[-1] + nst)
        sens_of.append(sens_index.get(nd.name, -1) if nd.kind == "SENSOR" else -1)
    return Program(names, ops, in_ptr, in_idx, in_w, rp_ptr, rpar, st_ptr, sens_of,
                   [index[a.signal] for a in graph.actuators], len(graph.sensors), users, user_cards)


def reset_users(prog: Program) -> None:
    """Call ``reset()`` on every user element that has one (before a run)."""
    for obj in prog.users.values():
        if hasattr(obj, "reset"):
            obj.reset()


STATIC_CACHE_SIZE = 16
"""How many static states :func:`apply_preloads` keeps per process (one per preloaded graph of a study)."""
_static_cache: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()


def apply_preloads(prog: Program, graph: Any, t0: float, nsteps: int = 400) -> None:
    """Find the static state of the PRELOAD cards and make every signal an increment over it.

    Each PRELOAD loads its signal SIG monotonically from 0 to VALUE in ``nsteps`` committed
    steps (so hysteretic elements end up preloaded); with ELEM given, SIG is loaded until the
    static value of signal ELEM reaches VALUE (the last step found by bisection). The static
    value of every signal is kept in ``prog.static_values``; each node's static input and
    output are stored so the march works in increments.

    The static state depends only on the program (its packed arrays and starting state), the
    PRELOAD cards and ``t0``, not on the linear block: without USERFUN elements (whose state lives
    in the user's objects) it is computed once per process and copied into later programs with the
    same key (the runs of a study differ only in airspeed and excitation), bit for bit the state the
    loading would give.
    """
    if not graph.preloads:
        return
    key = None if prog.users else _static_key(prog, graph, t0, nsteps)
    if key is not None and key in _static_cache:
        _static_cache.move_to_end(key)
        ws, static = _static_cache[key]
        prog.ws[:] = ws
        prog.static_values = static.copy()
        return
    static_loading(prog, graph, t0, nsteps)
    if key is not None:
        _static_cache[key] = (prog.ws.copy(), prog.static_values.copy())
        while len(_static_cache) > STATIC_CACHE_SIZE:
            _static_cache.popitem(last=False)


def _static_key(prog: Program, graph: Any, t0: float, nsteps: int) -> bytes:
    """What the static loading of ``prog`` depends on, hashed: its packed arrays and starting state,
    its signal names, the PRELOAD cards (signal, value, element), ``t0`` and ``nsteps``."""
    h = hashlib.blake2b(digest_size=20)
    for arr in (prog.ip, prog.fp, prog.ws):
        h.update(arr.tobytes())
    h.update(repr((prog.names, [(pl.signal, float(pl.value), pl.elem) for pl in graph.preloads],
                   float(t0), int(nsteps))).encode())
    return h.digest()


def static_loading(prog: Program, graph: Any, t0: float, nsteps: int = 400, compiled: bool = True) -> None:
    """The static loading of :func:`apply_preloads`, always computed (no cache).

    ``compiled``: one compiled call per static step (:func:`_eval_forced_kernel`) when the graph has
    no USERFUN element; False evaluates node by node from Python (the reference the compiled path
    is tested against; both make the same floating-point operations in the same order).
    """
    n = len(prog.names)
    forced = np.full(n, np.nan)
    fast = compiled and not prog.users

    def evaluate(t: float) -> np.ndarray:
        if fast:
            _eval_forced_kernel(prog.ip, prog.fp, prog.ws, t, forced)
            return prog.sig
        return _eval_forced(prog, t, forced)

    def load(sig_index: int, value: float) -> np.ndarray:
        """Force signal ``sig_index`` to ``value``, evaluate and commit the static step."""
        forced[sig_index] = value
        sig = evaluate(t0)
        prog.commit(t0)
        return sig

    def trial(k: int, v: float, e: int) -> float:
        """Signal ``e`` with signal ``k`` forced to ``v``, a trial evaluation (nothing committed)."""
        saved = forced[k]
        forced[k] = v
        val = float(evaluate(t0)[e])
        forced[k] = saved
        return val

    for pl in graph.preloads:
        k = prog.names.index(pl.signal)
        base = 0.0 if np.isnan(forced[k]) else forced[k]
        if pl.elem is None:
            for v in base + (pl.value - base) * np.arange(1, nsteps + 1) / nsteps:
                load(k, v)
            continue
        _load_to_element(pl, prog.names.index(pl.elem), k, base, nsteps, load, trial)
    static = prog.sig.copy()
    prog.static_values = static
    # each nonlinear node: its static input and output; linear nodes act on increments
    prog.static_in[:] = np.where(prog.nonlinear, prog.xin, 0.0)
    prog.static_out[:] = np.where(prog.nonlinear, static, 0.0)
    prog.xprev[:] = prog.static_in
    prog.sig[:] = 0.0
    prog.xin[:] = 0.0
    prog.commit_users_static(t0)


def _load_to_element(pl: Any, e: int, k: int, base: float, nsteps: int,
                     load: Any, trial: Any) -> None:
    """A PRELOAD with ELEM: load signal ``k`` from ``base`` until signal ``e`` reaches ``pl.value``
    (steps from the initial slope, the crossing step found by bisection)."""
    start = load(k, base)[e]
    target = pl.value
    if target == start:
        return
    # probe direction and a step from the initial slope
    h = 1e-6 * max(1.0, abs(base))
    s0 = (trial(k, base + h, e) - start) / h
    if s0 == 0.0 or not np.isfinite(s0):
        raise pl.card.error("ELEM", f"signal {pl.elem} does not respond to {pl.signal} at the start of the "
                                    f"static loading, so it cannot be brought to {target:g}")
    step = (target - start) / s0 / nsteps
    cur = base
    cur_val = start
    for _ in range(50 * nsteps):
        nxt = cur + step
        val = trial(k, nxt, e)
        if (val - target) * (cur_val - target) <= 0.0:
            lo, hi = cur, nxt
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                vm = trial(k, mid, e)
                if (vm - target) * (cur_val - target) <= 0.0:
                    hi = mid
                else:
                    lo = mid
            load(k, hi)
            return
        load(k, nxt)
        cur, cur_val = nxt, val
    raise pl.card.error("VALUE", f"signal {pl.elem} never reaches {target:g} while {pl.signal} is "
                                 f"loaded monotonically (it stays near {cur_val:g}): the element "
                                 "saturates below that value")


@njit(cache=True, error_model="numpy")
def _eval_forced_kernel(ip: np.ndarray, fp: np.ndarray, ws: np.ndarray, t: float,
                        forced: np.ndarray) -> None:  # pragma: no cover (compiled)
    """:func:`_eval_forced` compiled, for graphs without USERFUN: each node evaluated in order by
    :func:`eval_nodes`, the signals where ``forced`` is not NaN replaced by it."""
    o_sig = ip[H_SIG]
    for k in range(ip[H_K]):
        eval_nodes(k, k + 1, ip, fp, ws, t)
        if not np.isnan(forced[k]):
            ws[o_sig + k] = forced[k]


def _eval_forced(prog: Program, t: float, forced: np.ndarray) -> np.ndarray:
    """Absolute evaluation (static loading) with the signals where ``forced`` is not NaN forced to it."""
    for k in range(len(prog.names)):
        if k in prog.users:
            prog.evaluate_user(k, t)
        else:
            eval_nodes(k, k + 1, prog.ip, prog.fp, prog.ws, t)
        if not np.isnan(forced[k]):
            prog.sig[k] = forced[k]
    return prog.sig
