"""Harmonic balance (describing functions): the quasi-linear closure of the loop and the V(A) map.

The loop of the deck (the signal graph ``dynresp run`` uses, before the SWITCH: sensors,
gains, sums and the nonlinear element) is linear except for the element. With the element
replaced by its describing function ``N(A)`` (:mod:`dynresp_py.nonlinear.describing`) at an
amplitude ``A`` of its input signal, every signal is a linear combination of the sensors,

    sig = sum_s c_s(N) (d/dt)^{order_s} (PHI_s xi),

and the ACTUATORs add ``sum_a PHI_a^T SCALE_a sig_a`` to the generalized force. Moved to the
left-hand side of ``GM xi'' + GC xi' + GK xi = q Q(ik) xi + f`` this is

    GK_A = GK - K_fb(N),   GC_A = GC - C_fb(N),   GM_A = GM - M_fb(N)

(``K_fb`` from displacement sensors, ``C_fb`` from velocity, ``M_fb`` from acceleration
sensors), complex where N is (a hysteresis loop: ``Im N > 0`` is a structural damping of
the positive-frequency roots). The p-k flutter solution of that system over the velocities
gives ``V(A)``: the lowest speed where a root's damping passes from negative to zero, and
its frequency.

Limit-cycle stability from the slope: at airspeed ``U`` a cycle of amplitude ``A0`` exists
where ``V(A0) = U``. A larger amplitude ``A > A0`` sees the quasi-linear system at ``A``; if
``dV/dA > 0`` then ``V(A) > U``: that system is below its flutter speed, the oscillation
decays back to ``A0``; a smaller one sees ``V(A) < U``, is unstable and grows back. So
``dV/dA > 0`` is a stable LCO (+1), ``dV/dA < 0`` an unstable one (-1) (the boundary between a
decaying and a diverging response), and where the slope is zero to the solver's tolerance
(a linear element) or undefined (no crossing there or at a neighbour) the flag is 0.

A PRELOAD is taken as the static state (``apply_preloads``): the element's describing
function is the dual-input one about its static input ``B``; the shift of the static state
by the oscillation (the mean output of the cycle) is neglected.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DeckError
from ..nonlinear.describing import node_breakpoints
from ..nonlinear.kinds import DESCRIBED, node_df
from .flutter import flutter_analysis

NONLINEAR = DESCRIBED   # the nonlinear element kinds, with their describing function in the registry
LINEAR = ("SENSOR", "GAIN", "SUM", "SWITCH")


@dataclass
class QuasiLinearLoop:
    """The loop with its nonlinear element(s) on one input signal, affine in their gains.

    ``elements``: the nonlinear nodes (all driven by ``signal``); ``bias``: the static value of
    ``signal`` (0 without PRELOAD); ``base``: (M_fb, C_fb, K_fb) of the linear paths, (n, n)
    each; ``per_element``: the same per unit gain of each element. The generalized force of
    the loop is ``M_fb xi'' + C_fb xi' + K_fb xi`` (:meth:`feedback`); the quasi-linear system's
    matrices are ``GM - M_fb``, ``GC - C_fb``, ``GK - K_fb``.
    """

    elements: list[Any]
    signal: str
    bias: float
    base: tuple[np.ndarray, np.ndarray, np.ndarray]
    per_element: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    users: dict[str, Any] = field(default_factory=dict)

    def gains(self, amplitude: Any) -> np.ndarray:
        """N(A) of every element, (n_elements, n_amplitudes) complex."""
        return np.array([node_df(nd.kind, nd.params, amplitude, self.bias, self.users.get(nd.name))
                         for nd in self.elements]).reshape(len(self.elements), -1)

    def feedback(self, gains: Sequence[complex]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M_fb, C_fb, K_fb): the loop's generalized force is ``M_fb xi'' + C_fb xi' + K_fb xi``."""
        out = [b.astype(complex) for b in self.base]
        for g, mats in zip(gains, self.per_element, strict=True):
            for j in range(3):
                out[j] = out[j] + g * mats[j]
        return out[0], out[1], out[2]

    def breakpoints(self) -> np.ndarray:
        """The input amplitudes where the elements change behaviour (units of ``signal``)."""
        bp = [node_breakpoints(nd.kind, nd.params, self.bias) for nd in self.elements]
        return np.unique(np.concatenate(bp)) if bp else np.zeros(0)


def quasi_linear_loop(model: Any) -> QuasiLinearLoop:
    """Split the deck's loop (``model.graph``) into its linear paths and its nonlinear element(s).

    Every signal is written as coefficients over the sensors, separately for the constant part
    and for each nonlinear element's gain. The elements must all take the same input signal
    (else a DeckError naming the input signals); a SWITCH passes its input (the loop before
    the SWITCH is the one of the simulation zone).
    """
    graph = model.graph
    n = model.structure.n
    ns = len(graph.sensors)
    sens_index = {s.name: i for i, s in enumerate(graph.sensors)}
    nl = [nd for nd in graph.nodes if nd.kind in NONLINEAR]
    if not nl:
        raise DeckError(f"the loop has no nonlinear element ({', '.join(NONLINEAR)}): "
                        "`dynresp hb` needs one (use `dynresp flutter` for a linear model)", file=_deck_path(model))
    inputs = {nd.inputs[0] for nd in nl}
    if len(inputs) > 1:
        first = nl[0].card
        desc = ", ".join(f"{nd.name} ({nd.kind}) <- {nd.inputs[0]}" for nd in nl)
        raise DeckError(f"the loop has more than one nonlinear input signal ({', '.join(sorted(inputs))}: "
                        f"{desc}); the describing-function closure needs all nonlinear elements on one "
                        "input signal", file=first.file, line=first.line, card=first.name)
    signal = inputs.pop()
    nterm = 1 + len(nl)
    ei = {nd.name: j + 1 for j, nd in enumerate(nl)}
    coef: dict[str, np.ndarray] = {}   # signal -> (nterm, ns): term 0 constant, term j element j
    for nd in graph.nodes:
        c = np.zeros((nterm, ns))
        if nd.kind == "SENSOR":
            c[0, sens_index[nd.name]] = 1.0
        elif nd.kind == "TFUNC":  # a frequency-dependent gain: not in this closure
            raise nd.card.error(None, "dynresp hb does not take a TFUNC (its gain depends on frequency); "
                                      "run the deck with dynresp run")
        elif nd.kind in NONLINEAR:
            cin = coef[nd.inputs[0]]
            if np.any(cin[1:]):   # cannot happen with one input signal; kept as a guard
                raise nd.card.error("IN", f"the input of {nd.name} depends on a nonlinear element")
            c[ei[nd.name]] = nd.weights[0] * cin[0]
        else:
            for ref, w in zip(nd.inputs, nd.weights, strict=True):
                c += w * coef[ref]
        coef[nd.name] = c
    mats = [[np.zeros((n, n)) for _ in range(3)] for _ in range(nterm)]
    for act in graph.actuators:
        ca = coef[act.signal]
        for s, sen in enumerate(graph.sensors):
            slot = 2 - sen.order     # order 0 -> K (index 2), 1 -> C, 2 -> M
            for j in range(nterm):
                if ca[j, s] != 0.0:
                    mats[j][slot] = mats[j][slot] + ca[j, s] * np.outer(act.column, sen.row)
    bias = 0.0
    users: dict[str, Any] = {}
    if graph.preloads or any(nd.kind == "USERFUN" for nd in nl):
        from ..nonlinear.elements import apply_preloads, compile_graph, reset_users

        prog = compile_graph(graph)
        reset_users(prog)
        apply_preloads(prog, graph, float(model.window.t0) if model.window is not None else 0.0)
        k = prog.names.index(nl[0].name)
        bias = float(prog.static_in[k])
        users = {prog.names[kk]: obj for kk, obj in prog.users.items()}
    return QuasiLinearLoop(nl, signal, bias, tuple(mats[0]), [tuple(m) for m in mats[1:]], users)


def element_input(model: Any) -> str | None:
    """The input signal of the loop's nonlinear element(s) (upper-case name), None without one
    (or with several different inputs: the first element's then)."""
    nl = [nd for nd in model.graph.nodes if nd.kind in NONLINEAR] if model.graph is not None else []
    return nl[0].inputs[0] if nl else None


def input_amplitude(model: Any, result: Any) -> tuple[str | None, float]:
    """The amplitude of the nonlinear element's input over a run's simulation zone after the forces
    end: half its peak-to-peak, ``(max x - min x) / 2`` for ``t_force <= t < zone_end``, in the
    signal's units: the A of ``x = c + A cos`` for a steady cycle about any centre ``c``. (A
    hysteretic element leaves the oscillation centred off the static state, where the pulse
    pushed the slips; ``max |x|`` would add that shift to A.) The zone is the whole simulation
    zone when the forces end after it. ``(signal, NaN)`` without a signal
    or samples there; ``(None, NaN)`` without a nonlinear element."""
    name = element_input(model)
    if name is None or name not in result.signals:
        return name, float("nan")
    t = np.asarray(result.time)
    t_force = max((f.t_end for f in model.forces), default=float(t[0]))
    zone_end = float(result.zone_end)
    if result.stop_index >= 0:
        zone_end = min(zone_end, float(t[result.stop_index]))
    sel = (t >= (t_force if t_force < zone_end else t[0])) & (t < zone_end)
    if not sel.any():
        return name, float("nan")
    x = np.asarray(result.signals[name])[sel]
    return name, 0.5 * float(np.max(x) - np.min(x))


@dataclass
class HBResult:
    """The describing-function stability map.

    ``amplitude`` (na,) of the element's input signal (its units); ``velocity`` (na,) the lowest
    speed with a root of zero damping (NaN where none in the range), ``frequency`` (na,) Hz;
    ``gain`` (na,) complex N(A) (the sum over the elements on the signal when there are
    several); ``gains`` (ne, na) per element; ``lco`` (na,) +1 stable, -1 unstable, 0 undefined.
    """

    amplitude: np.ndarray
    velocity: np.ndarray
    frequency: np.ndarray
    gain: np.ndarray
    lco: np.ndarray
    element: str
    signal: str
    bias: float
    velocities: np.ndarray
    gains: np.ndarray
    warnings: list[str] = field(default_factory=list)
    deck: str = ""

    def summary_text(self) -> str:
        """The printed table: A, N(A), V(A), f(A), LCO stability."""
        out = [f"Describing-function map: element {self.element}, input signal {self.signal}"
               + (f" (static value {self.bias:g})" if self.bias else "")
               + f", {len(self.amplitude)} amplitudes, velocities {self.velocities[0]:g} to "
                 f"{self.velocities[-1]:g} ({len(self.velocities)})",
               f"  {'amplitude':>12s} {'Re N':>12s} {'Im N':>12s} {'velocity':>12s} {'freq Hz':>10s} {'LCO':>9s}"]
        names = {1: "stable", -1: "unstable", 0: "-"}
        for a, g, v, f, s in zip(self.amplitude, self.gain, self.velocity, self.frequency, self.lco, strict=True):
            vs = f"{v:12.6g}" if np.isfinite(v) else f"{'none':>12s}"
            fs = f"{f:10.5g}" if np.isfinite(f) else f"{'-':>10s}"
            out.append(f"  {a:12.5g} {g.real:12.6g} {g.imag:12.6g} {vs} {fs} {names[int(s)]:>9s}")
        out.extend(f"warning: {w}" for w in self.warnings)
        return "\n".join(out)


def _deck_path(model: Any) -> str:
    deck = getattr(model, "deck", None)
    return os.fspath(getattr(deck, "path", "") or "")


def default_amplitudes(loop: QuasiLinearLoop, count: int = 40) -> np.ndarray:
    """``count`` log-spaced amplitudes from a tenth of the smallest breakpoint to three times the
    largest (a breakpoint more than 100 times the next smaller one, e.g. a SLIDER pair with an
    unreachable slip force standing for a linear spring, is left out)."""
    bp = loop.breakpoints()
    if bp.size == 0:
        nd = loop.elements[0]
        raise DeckError(f"{nd.name} ({nd.kind}) has no breakpoints to choose amplitudes from: give them "
                        "with --amplitudes A1,A2,...", file=nd.card.file, line=nd.card.line, card=nd.card.name)
    keep = [bp[0]]
    for b in bp[1:]:
        if b > 100.0 * keep[-1]:
            break
        keep.append(b)
    return np.geomspace(keep[0] / 10.0, 3.0 * keep[-1], count)


def _lco_flags(A: np.ndarray, V: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
    """+1 where dV/dA > 0, -1 where < 0, 0 where |dV/dlnA| <= rtol V or V is NaN at a neighbour."""
    na = len(A)
    out = np.zeros(na)
    if na < 2:
        return out
    for i in range(na):
        lo, hi = max(i - 1, 0), min(i + 1, na - 1)
        if not (np.isfinite(V[lo]) and np.isfinite(V[hi]) and np.isfinite(V[i])):
            continue
        slope = (V[hi] - V[lo]) / (np.log(A[hi]) - np.log(A[lo]))   # dV / dln A
        if abs(slope) > rtol * abs(V[i]):
            out[i] = np.sign(slope)
    return out


def _lowest_crossing(mats: tuple[np.ndarray, np.ndarray, np.ndarray], model: Any, Vs: np.ndarray,
                     eps: float | None, warnings: list[str], A: float) -> tuple[float, float]:
    """The p-k solution over ``Vs``: (velocity, frequency Hz) of the lowest crossing, NaNs if none."""
    res = flutter_analysis(mats, model.aero, model.refc, model.density, Vs, method="PK", eps=eps)
    for w in res.warnings:
        if w not in warnings:
            warnings.append(w)
    if len(res.crossings):
        return float(res.crossings[0, 0]), float(res.crossings[0, 1])
    if np.any((res.damping[0] > 0) & (res.frequency[0] > 0)):
        warnings.append(f"A = {A:g}: a root is already unstable at the lowest speed {Vs[0]:g}")
    return np.nan, np.nan


COARSE_VELOCITIES = 9
"""How many of the airspeeds the continuation's starting p-k solution uses (see :func:`_coarse_crossing`)."""


def coarse_velocities(Vs: np.ndarray, count: int = COARSE_VELOCITIES) -> np.ndarray:
    """Every k-th of the sorted airspeeds ``Vs`` (first and last kept), at most about ``count``."""
    step = max(1, int(np.ceil((len(Vs) - 1) / (count - 1))))
    idx = sorted(set(range(0, len(Vs), step)) | {len(Vs) - 1})
    return Vs[idx]


def _coarse_crossing(mats: tuple[np.ndarray, np.ndarray, np.ndarray], model: Any, Vs: np.ndarray,
                     eps: float | None, warnings: list[str], A: float) -> tuple[float, float]:
    """The start of a continuation, cheaply: the p-k solution over :func:`coarse_velocities` of
    ``Vs``, its lowest crossing refined by :func:`_newton_crossing` (the exact zero-damping point;
    no sweep over the fine list). NaNs when the coarse list has no crossing or Newton fails (the
    caller then solves p-k over all of ``Vs``). A root whose damping rises above zero and falls
    back between two coarse airspeeds is missed; the full list (``method="pk"``) sees it when
    the fine airspeeds straddle it."""
    vc = coarse_velocities(Vs)
    if len(vc) >= len(Vs):
        return np.nan, np.nan
    v0, f0 = _lowest_crossing(mats, model, vc, eps, [], A)
    if not np.isfinite(v0):
        return np.nan, np.nan
    return _newton_crossing(mats, model, v0, f0, (Vs[0], Vs[-1]))


def _newton_crossing(mats: tuple[np.ndarray, np.ndarray, np.ndarray], model: Any, V0: float, f0: float,
                     vrange: tuple[float, float], tol: float = 1e-10, max_iter: int = 30) -> tuple[float, float]:
    """The zero-damping root near (V0, f0): (V, omega) with ``E(omega, V) = -omega^2 GM + i omega GC
    + GK - q(V) Q(i omega L / V)`` singular (the p-k equation at g = 0, where it is exact), by
    Newton's method on the eigenvalue of E closest to zero (finite-difference Jacobian).
    Returns NaNs when it does not converge or leaves ``vrange``."""
    M, K, C = mats
    L = 0.5 * model.refc
    rho = model.density
    aero = model.aero

    def mu(v: float, w: float) -> complex:
        Q = aero.q_matrix(np.array([w * L / v]))[0]
        E = -w * w * M + 1j * w * C + K - 0.5 * rho * v * v * Q
        ev = np.linalg.eigvals(np.linalg.solve(M, E))
        return complex(ev[np.argmin(np.abs(ev))])

    v, w = float(V0), 2 * np.pi * float(f0)
    scale = w * w
    for _ in range(max_iter):
        m0 = mu(v, w)
        hv, hw = 1e-7 * v, 1e-7 * w
        mv, mw = (mu(v + hv, w) - m0) / hv, (mu(v, w + hw) - m0) / hw
        J = np.array([[mv.real, mw.real], [mv.imag, mw.imag]])
        try:
            dv, dw = np.linalg.solve(J, [-m0.real, -m0.imag])
        except np.linalg.LinAlgError:
            return np.nan, np.nan
        # damp steps that would move far (stay on the branch being continued)
        lim = 0.2
        fac = min(1.0, lim * v / max(abs(dv), 1e-300), lim * w / max(abs(dw), 1e-300))
        v, w = v + fac * dv, w + fac * dw
        if not (vrange[0] <= v <= vrange[1]) or w <= 0:
            return np.nan, np.nan
        if abs(dv) <= tol * v and abs(dw) <= tol * w and abs(m0) <= 1e-8 * scale:
            return v, w / (2 * np.pi)
    return np.nan, np.nan


def hb_map(model: Any, amplitudes: Sequence[float] | np.ndarray | None, velocities: Sequence[float] | np.ndarray,
           eps: float | None = None, method: str = "continuation") -> HBResult:
    """The V(A) map of a built model (``model.build(deck)``) over ``amplitudes`` (None: default
    range) and ``velocities`` (the p-k method on the deck's aerodynamics at AERO's density and
    REFC; ``eps`` the flutter solver's relative tolerance on the reduced frequency).

    ``method="pk"`` solves the p-k flutter problem over all velocities at every amplitude.
    ``"continuation"`` (default) starts at the first amplitude (and wherever the previous one
    has no crossing) from the p-k solution over a coarse subset of the velocities (about
    :data:`COARSE_VELOCITIES`), refined by Newton (the full list when that finds nothing); between,
    it follows the crossing (V, omega) from one amplitude to the next
    by Newton's method on the p-k equation at zero damping (the same point, found without the
    sweep), falling back to the full p-k solution when Newton does not converge. A crossing of
    another root that becomes the lowest between two amplitudes of a branch is seen only by "pk".
    """
    if model.aero is None:
        raise DeckError("`dynresp hb` needs aerodynamics: a QHHFILE, QHH, STRIPTH or DLM cards",
                        file=_deck_path(model))
    if method not in ("pk", "continuation"):
        raise ValueError(f"method must be 'pk' or 'continuation', got {method!r}")
    loop = quasi_linear_loop(model)
    A = default_amplitudes(loop) if amplitudes is None else np.asarray(amplitudes, dtype=float).ravel()
    if A.size == 0 or np.any(~np.isfinite(A)) or np.any(A <= 0):
        raise DeckError("amplitudes must be finite and > 0", file=_deck_path(model))
    A = np.sort(A)
    Vs = np.unique(np.asarray(velocities, dtype=float).ravel())
    if Vs.size < 2 or np.any(Vs <= 0):
        raise DeckError("give at least two airspeeds > 0", file=_deck_path(model))
    st = model.structure
    G = loop.gains(A)                         # (ne, na)
    V = np.full(len(A), np.nan)
    f = np.full(len(A), np.nan)
    warnings: list[str] = []
    for i in range(len(A)):
        Mfb, Cfb, Kfb = loop.feedback(G[:, i])
        mats = (st.GM - Mfb, st.GK - Kfb, st.GC - Cfb)
        if not any(np.any(m.imag) for m in mats):    # a real gain: the (faster) real eigenproblems
            mats = (mats[0].real, mats[1].real, mats[2].real)
        if method == "continuation" and i > 0 and np.isfinite(V[i - 1]):
            V[i], f[i] = _newton_crossing(mats, model, V[i - 1], f[i - 1], (Vs[0], Vs[-1]))
            if np.isfinite(V[i]):
                continue
        if method == "continuation":
            V[i], f[i] = _coarse_crossing(mats, model, Vs, eps, warnings, A[i])
            if np.isfinite(V[i]):
                continue
        V[i], f[i] = _lowest_crossing(mats, model, Vs, eps, warnings, A[i])
    return HBResult(amplitude=A, velocity=V, frequency=f, gain=G.sum(axis=0), lco=_lco_flags(A, V),
                    element=",".join(nd.name for nd in loop.elements), signal=loop.signal, bias=loop.bias,
                    velocities=Vs, gains=G, warnings=warnings, deck=_deck_path(model))


def deck_velocities(deck: Any) -> np.ndarray:
    """The airspeeds of the deck's FLUTTER card (its FLFACT VELID), DeckError when there is none."""
    from ..deck.cards_flutter import expand_flfact

    cards = deck.all("FLUTTER")
    if not cards:
        raise DeckError("no airspeeds: the deck has no FLUTTER/FLFACT cards; give --velocities LO:HI:N",
                        file=deck.path)
    fc = cards[0]
    ff = deck.find("FLFACT", fc["VELID"])
    if ff is None:
        raise fc.error("VELID", f"no FLFACT with SID {fc['VELID']}")
    try:
        vals = np.asarray(expand_flfact([ff.values.get(f"F{j}") for j in range(1, ff.ngroups + 1)]), dtype=float)
    except ValueError as e:
        raise ff.error(None, str(e)) from None
    return vals


def hb(deck_or_path: Any, overrides: Mapping[str, Any] | None = None,
       amplitudes: Sequence[float] | None = None, velocities: Sequence[float] | None = None,
       method: str = "continuation") -> HBResult:
    """The describing-function map of a deck: ``hb("fin.dat", amplitudes=[...])``.

    Velocities default to the deck's FLUTTER/FLFACT (its EPS is used as the tolerance).
    """
    from ..deck.deck import load_deck
    from ..model import build

    deck = load_deck(deck_or_path, overrides)
    eps = None
    if velocities is None:
        velocities = deck_velocities(deck)
    if deck.all("FLUTTER"):
        eps = deck.all("FLUTTER")[0].get("EPS")
    model = build(deck)
    res = hb_map(model, amplitudes, velocities, eps=eps, method=method)
    res.deck = os.fspath(deck.path)
    return res
