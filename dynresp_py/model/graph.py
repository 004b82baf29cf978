"""The signal graph of the nonlinear block (deck.md, "The nonlinear block").

Each card of an element kind (``nonlinear.kinds``: SENSOR, GAIN, SUM, SWITCH, NLGAIN,
NLTABLE, SLIDER, FREEPLAY, USERFUN, NLCUBIC) defines one named signal from other signals;
its inputs and parameters come from its kind's declaration. The graph is checked here (unknown
names, a name defined twice, algebraic loops) and put in evaluation order; ACTUATOR
cards close the loop through the linear block, PRELOAD cards set a static state.

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

import graphlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..deck.deck import Card, Deck, suggest
from ..errors import DeckError
from ..nonlinear.kinds import KINDS, SIGNAL_CARDS, table_arrays
from .structure import Structure

__all__ = ["SIGNAL_CARDS", "Actuator", "Node", "Preload", "Sensor", "SignalGraph", "build_graph", "table_arrays"]



@dataclass
class Node:
    """One signal. ``inputs``/``weights``: the signal's input is sum(w * input) (GAIN's K and SUM's
    factors are weights; other elements have one input with weight 1)."""

    name: str
    kind: str
    card: Card
    inputs: list[str] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    input_fields: list[str] = field(default_factory=list)  # the card field of each input


@dataclass
class Sensor:
    """A SENSOR: signal = (d/dt)^order of the DOF's displacement ``row @ xi`` (row = PHI(G,C), (n,))."""

    name: str
    row: np.ndarray
    order: int  # 0 displacement, 1 velocity, 2 acceleration
    dof: tuple[int, int]


@dataclass
class Actuator:
    """An ACTUATOR: generalized force += ``column * signal(t)``, column = PHI(G,C)^T SCALE."""

    aid: int
    signal: str
    column: np.ndarray  # PHI(G,C)^T * SCALE, (n,)
    dof: tuple[int, int]


@dataclass
class Preload:
    """A PRELOAD: the static value ``value`` of ``signal`` (or of signal ``elem`` when given)."""

    signal: str
    value: float
    elem: str | None
    card: Card


@dataclass
class SignalGraph:
    """Nodes in evaluation order, with the sensors, actuators and preloads of the loop."""

    nodes: list[Node]
    sensors: list[Sensor]
    actuators: list[Actuator]
    preloads: list[Preload]

    @property
    def names(self) -> list[str]:
        """The signal names, in evaluation order."""
        return [nd.name for nd in self.nodes]

    @property
    def switch_times(self) -> list[float]:
        """The TOFF of every SWITCH, s (the simulation zone ends at the first)."""
        return [nd.params["TOFF"] for nd in self.nodes if nd.kind == "SWITCH"]


def build_graph(deck: Deck, st: Structure) -> SignalGraph:
    """Check and order the signal graph of the deck (every problem a DeckError at its card)."""
    defs: dict[str, Node] = {}
    sensors: list[Sensor] = []
    for cname in SIGNAL_CARDS:
        for c in deck.all(cname):
            name = c["NAME"]
            if name in defs:
                p = defs[name].card
                raise c.error("NAME", f"signal {name} is already defined by {p.name} at {p.file}:{p.line}")
            kind = KINDS[cname]
            wired = kind.inputs(c)
            nd = Node(name, cname, c, [ref for _, ref, _ in wired], [w for _, _, w in wired],
                      kind.params(deck, c), [f for f, _, _ in wired])
            if cname == "SENSOR":
                order = {"DISP": 0, "VELO": 1, "ACCE": 2}[c["TYPE"]]
                sensors.append(Sensor(name, st.row(c["G"], c["C"], c), order, (c["G"], c["C"])))
            defs[name] = nd

    def check_ref(c: Card, fname: str, ref: str | None) -> None:
        if ref is not None and ref not in defs:
            known = ", ".join(sorted(defs)) or "none"
            raise c.error(fname, f"unknown signal {ref}{suggest(ref, defs)}; signals defined: {known}")

    for nd in defs.values():
        for fname, ref in zip(nd.input_fields, nd.inputs, strict=True):
            check_ref(nd.card, fname, ref)

    ts: graphlib.TopologicalSorter[str] = graphlib.TopologicalSorter()
    for nd in defs.values():
        ts.add(nd.name, *nd.inputs)
    try:
        order = list(ts.static_order())
    except graphlib.CycleError as e:
        cyc = list(e.args[1])
        first = defs[cyc[0]].card
        raise DeckError(f"algebraic loop in the nonlinear block: {' -> '.join(cyc)} (a loop may close only "
                        f"through the linear block, via ACTUATOR and SENSOR)", file=first.file,
                        line=first.line, card=first.name) from None
    nodes = [defs[n] for n in order]

    actuators: list[Actuator] = []
    for c in deck.all("ACTUATOR"):
        check_ref(c, "SIG", c["SIG"])
        actuators.append(Actuator(c["AID"], c["SIG"], st.row(c["G"], c["C"], c) * c["SCALE"], (c["G"], c["C"])))
    preloads: list[Preload] = []
    for c in deck.all("PRELOAD"):
        check_ref(c, "SIG", c["SIG"])
        check_ref(c, "ELEM", c.get("ELEM"))
        preloads.append(Preload(c["SIG"], c["VALUE"], c.get("ELEM"), c))
    for c in deck.all("LOOP"):
        check_ref(c, "X", c["X"])
        check_ref(c, "Y", c["Y"])
    if defs and not actuators:
        c = next(iter(defs.values())).card
        raise c.error(None, "the nonlinear block has signals but no ACTUATOR card closes the loop")
    if actuators and not sensors:
        raise deck.all("ACTUATOR")[0].error(None, "the loop has an ACTUATOR but no SENSOR")
    return SignalGraph(nodes, sensors, actuators, preloads)
