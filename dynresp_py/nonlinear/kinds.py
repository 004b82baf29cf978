"""One declaration per signal-element kind: card -> node parameters -> packed arrays -> opcode.

Every element of the nonlinear block (deck.md, "The nonlinear block") is an
:class:`ElementKind` in :data:`KINDS`, in the order the graph builder reads the cards. The
graph builder (``model.graph``) takes a node's inputs and parameters from its kind, the
packer (``nonlinear.elements.compile_graph``) its real parameters and state size, the
compiled kernel its opcode, and a PRELOAD its ``nonlinear`` flag. The card syntax itself
is declared once in ``deck/cards_core.py``; the kernel function that evaluates the element
lives in ``nonlinear/elements.py`` (dispatched on :attr:`ElementKind.opcode`).

Adding an element: declare its card, add one :class:`ElementKind` here, and write its kernel
function in ``nonlinear/elements.py`` (CONTRIBUTING.md, "Adding a nonlinear element").

Layer 3 (tests/test_layers.py): imported within ``nonlinear`` and by model, result and the layers above.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import describing as df

Params = dict[str, Any]
DescribingFunction = Callable[[Params, Any, float, Any], np.ndarray]


@dataclass(frozen=True)
class ElementKind:
    """The declaration of one element kind.

    ``card``: the card name (declared in ``deck/cards_*.py``). ``opcode``: the integer the
    compiled kernel dispatches on (unique, explicit; never compared by order).
    ``inputs(card)``: the node's input signals as ``(field, signal, weight)`` triples (its input
    is ``sum(weight * signal)``). ``params(deck, card)``: the node parameters (a dict, in the
    card's units). ``pack(params)``: the real parameters written into the program's ``rpar``
    (a list of floats, read by the kernel function from ``fp[r0:r1]``) and the number of state
    slots the element commits at every accepted step. ``nonlinear``: evaluated at
    ``static_in + increment`` and returning ``output - static_out`` when the deck has a
    PRELOAD (linear kinds act on increments directly). ``stateful``: has committed state
    (then ``pack`` returns a positive state size). ``describing``: the describing function
    ``f(params, amplitude, bias, user) -> N`` (complex array over the amplitudes: the first harmonic
    of the output over the amplitude of the input ``bias + A cos(psi)``, input units; ``user`` the
    USERFUN element object, None for the others; :mod:`dynresp_py.nonlinear.describing`), or None
    for a kind that is not an element of one input (SENSOR, SUM, SWITCH).
    """

    card: str
    opcode: int
    inputs: Callable[[Any], list[tuple[str, str, float]]]
    params: Callable[[Any, Any], Params]
    pack: Callable[[Params], tuple[list[float], int]]
    nonlinear: bool = True
    stateful: bool = False
    describing: DescribingFunction | None = None


def table_arrays(t: Any, xname: str = "X", yname: str = "Y", what: str = "x values") -> tuple[np.ndarray, np.ndarray]:
    """x, y of a table card's repeated (``xname``, ``yname``) pairs (TABLED1: X, Y; TABRND1: F, G),
    checked: x strictly increasing, else a DeckError naming the field (``what`` in the message)."""
    g = t.groups()
    x = np.array([p[xname] for p in g], dtype=float)
    y = np.array([p[yname] for p in g], dtype=float)
    bad = np.nonzero(np.diff(x) <= 0)[0]
    if bad.size:
        j = int(bad[0]) + 2
        raise t.error(f"{xname}{j}", f"{what} must increase strictly ({x[j - 2]:g} then {x[j - 1]:g})")
    return x, y


def table_of(deck: Any, card: Any, fname: str) -> tuple[np.ndarray, np.ndarray]:
    """x, y of the TABLED1 named by field ``fname`` of ``card`` (a DeckError at that field if absent)."""
    tid = card[fname]
    t = deck.find("TABLED1", tid)
    if t is None:
        have = ", ".join(str(c.ident) for c in deck.all("TABLED1")) or "none"
        raise card.error(fname, f"TABLED1 {tid} does not exist (tables in the deck: {have})")
    return table_arrays(t)


# --- the small builders shared by several kinds -----------------------------

def _no_inputs(card: Any) -> list[tuple[str, str, float]]:
    return []


def _one_input(card: Any) -> list[tuple[str, str, float]]:
    return [("IN", card["IN"], 1.0)]


def _no_params(deck: Any, card: Any) -> Params:
    return {}


def _nothing(params: Params) -> tuple[list[float], int]:
    return [], 0


def _table_params(deck: Any, card: Any) -> Params:
    x, y = table_of(deck, card, "TID")
    return {"x": x, "y": y}


def _table_pack(p: Params) -> tuple[list[float], int]:
    return [*p["x"], *p["y"]], 0


def _slider_params(deck: Any, card: Any) -> Params:
    groups = card.groups()
    return {"K": np.array([g["K"] for g in groups], dtype=float),
            "F": np.array([g["F"] for g in groups], dtype=float)}


def _userfun_df(p: Params, a: Any, b: float, user: Any) -> np.ndarray:
    if user is None:
        raise ValueError("a USERFUN describing function needs the user element object")
    return df.userfun_df(user, a, b)


KINDS: dict[str, ElementKind] = {}


def element(kind: ElementKind) -> ElementKind:
    """Register one element kind (a card and an opcode may be declared only once)."""
    if kind.card in KINDS:
        raise ValueError(f"element {kind.card} declared twice")
    if any(k.opcode == kind.opcode for k in KINDS.values()):
        raise ValueError(f"opcode {kind.opcode} of {kind.card} is already taken")
    KINDS[kind.card] = kind
    return kind


# The declarations. Their order is the order the graph builder reads the cards (it fixes the
# evaluation order among independent signals, so it is kept).

SENSOR = element(ElementKind(
    "SENSOR", 0, _no_inputs, _no_params, _nothing, nonlinear=False))
GAIN = element(ElementKind(
    "GAIN", 1, lambda c: [("IN", c["IN"], c["K"])], _no_params, _nothing, nonlinear=False,
    describing=lambda p, a, b, u: df.linear_df(1.0, a)))   # the gain K sits on the input weight
SUM = element(ElementKind(
    "SUM", 2, lambda c: [(f"IN{j}", g["IN"], g["S"]) for j, g in enumerate(c.groups(), start=1)],
    _no_params, _nothing, nonlinear=False))
SWITCH = element(ElementKind(
    "SWITCH", 3, _one_input, lambda d, c: {"TOFF": c["TOFF"]}, lambda p: ([p["TOFF"]], 0), nonlinear=False))
NLGAIN = element(ElementKind("NLGAIN", 4, _one_input, _table_params, _table_pack,
                             describing=lambda p, a, b, u: df.nlgain_df(p["x"], p["y"], a, b)))
NLTABLE = element(ElementKind("NLTABLE", 5, _one_input, _table_params, _table_pack,
                              describing=lambda p, a, b, u: df.nltable_df(p["x"], p["y"], a, b)))
SLIDER = element(ElementKind(
    "SLIDER", 6, _one_input, _slider_params, lambda p: ([*p["K"], *p["F"]], len(p["K"])), stateful=True,
    describing=lambda p, a, b, u: df.slider_df(p["K"], p["F"], a, b)))
FREEPLAY = element(ElementKind(
    "FREEPLAY", 7, _one_input, lambda d, c: {"K": c["K"], "GAP": c["GAP"]}, lambda p: ([p["K"], p["GAP"]], 0),
    describing=lambda p, a, b, u: df.freeplay_df(p["K"], p["GAP"], a, b)))
USERFUN = element(ElementKind(
    "USERFUN", 8, _one_input, lambda d, c: {"TARGET": c["TARGET"], "P": [g["P"] for g in c.groups()]},
    _nothing, describing=_userfun_df))
NLCUBIC = element(ElementKind(
    "NLCUBIC", 9, _one_input, lambda d, c: {"K1": c["K1"], "K3": c["K3"]}, lambda p: ([p["K1"], p["K3"]], 0),
    describing=lambda p, a, b, u: df.nlcubic_df(p["K1"], p["K3"], a, b)))

DESCRIBED: tuple[str, ...] = tuple(n for n, k in KINDS.items() if k.nonlinear and k.describing is not None)
"""The nonlinear element kinds with a describing function (the ones ``dynresp hb`` replaces)."""

def node_df(kind: str, params: Params, amplitude: Any, bias: float = 0.0, user: Any = None) -> np.ndarray:
    """The describing function of one signal-graph node (``Node.kind``, ``Node.params``): the
    ``describing`` slot of its :class:`ElementKind` (complex N over ``amplitude``, input units;
    ``bias`` the static input, ``user`` the USERFUN element object, None otherwise)."""
    k = KINDS.get(kind)
    if k is None or k.describing is None or not k.nonlinear:
        raise ValueError(f"{kind} is not a nonlinear element with a describing function")
    return k.describing(params, amplitude, bias, user)


SIGNAL_CARDS: tuple[str, ...] = tuple(KINDS)
"""Every card that defines a signal, in the order the graph builder reads them."""


# --- commanded signals and linear dynamics in the loop -------------------------

def _signal_pack(p: Params) -> tuple[list[float], int]:
    return [*p["x"], *p["y"]], 0


def tfunc_coefficients(card: Any) -> tuple[np.ndarray, np.ndarray]:
    """Numerator b and denominator a of a TFUNC card, ascending powers of s, trimmed to the
    highest non-zero A (a DeckError at the card when H is improper or has no denominator)."""
    g = card.groups()
    b = np.array([p["B"] for p in g], dtype=float)
    a = np.array([p["A"] for p in g], dtype=float)
    nz = np.nonzero(a)[0]
    if nz.size == 0:
        raise card.error("A1", "the denominator is 0 (every A is 0)")
    m = int(nz[-1])
    if np.any(b[m + 1:] != 0.0):
        j = m + 2 + int(np.nonzero(b[m + 1:])[0][0])
        raise card.error(f"B{j}", f"H(s) is improper: B{j} (s^{j - 1}) is not 0 while the highest non-zero "
                                  f"denominator coefficient is A{m + 1} (s^{m})")
    return b[:m + 1], a[:m + 1]


def tfunc_state_space(b: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A, B, C, D of H(s) = sum b_j s^j / sum a_j s^j (ascending powers), controllable canonical form:
    z' = A z + B x, y = C z + D x (time in s)."""
    m = len(a) - 1
    an = a / a[m]
    bn = b / a[m]
    d = float(bn[m]) if len(bn) > m else 0.0
    A = np.zeros((m, m))
    if m:
        A[:-1, 1:] = np.eye(m - 1)
        A[-1, :] = -an[:m]
    B = np.zeros(m)
    if m:
        B[-1] = 1.0
    bfull = np.zeros(m + 1)
    bfull[:len(bn)] = bn
    C = bfull[:m] - d * an[:m]
    return A, B, C, d


def tfunc_discrete(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact step of z' = A z + B x(t) for x linear between x0 = x(t-dt) and x1 = x(t) (first-order
    hold): z1 = Ad z0 + G0 x0 + G1 x1, from one matrix exponential of the augmented system."""
    from scipy.linalg import expm
    m = A.shape[0]
    E = np.zeros((m + 2, m + 2))
    E[:m, :m] = A * dt
    E[:m, m] = B * dt
    E[m, m + 1] = 1.0
    F = expm(E)
    ad, ga, gb = F[:m, :m], F[:m, m], F[:m, m + 1]
    return ad, ga - gb, gb


def _tfunc_params(deck: Any, card: Any) -> Params:
    b, a = tfunc_coefficients(card)
    A, B, C, d = tfunc_state_space(b, a)
    dt = _time_step(deck, card)
    ad, g0, g1 = tfunc_discrete(A, B, dt)
    return {"b": b, "a": a, "DT": dt, "Ad": ad, "G0": g0, "G1": g1, "C": C, "D": d}


def _time_step(deck: Any, card: Any) -> float:
    """DT of the deck's TIMEF (s); a DeckError at the card when there is none."""
    tf = deck.all("TIMEF")
    if not tf:
        raise card.error(None, f"{card.name} needs the time step of a TIMEF card (none in the deck)")
    return float(tf[0]["DT"])


def _tfunc_pack(p: Params) -> tuple[list[float], int]:
    m = len(p["G1"])
    return [float(m), *np.ravel(p["Ad"]), *p["G0"], *p["G1"], *p["C"], p["D"]], m


SIGNAL = element(ElementKind(
    "SIGNAL", 10, _no_inputs, lambda d, c: dict(zip("xy", table_of(d, c, "TID"), strict=True)), _signal_pack))
TFUNC = element(ElementKind(
    "TFUNC", 11, _one_input, _tfunc_params, _tfunc_pack, nonlinear=False, stateful=True))

SIGNAL_CARDS = tuple(KINDS)
