"""The static state of PRELOAD cards: compiled and cached against the Python node-by-node loading.

Regression tests of equivalence (self-agreement by construction: the same operations in the same
order), plus a closed form of a preloaded slider's static state; the physics of the preloaded
responses is checked against independent integrations in test_iom_vs_reference.py and
test_reference_section.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.nonlinear import elements as E

ROOT = Path(__file__).resolve().parents[1]
FIN = ROOT / "decks" / "missile_fin"
OSC = Path(__file__).parent / "decks_iom" / "osc.dat"


def _graph(deck: Path, overrides: dict | None = None) -> object:
    return dr.build_model(dr.load_deck(deck, overrides or {})).graph


def _python_state(graph: object, t0: float = 0.0) -> E.Program:
    prog = E.compile_graph(graph)
    E.static_loading(prog, graph, t0, compiled=False)
    return prog


@pytest.mark.parametrize("deck", ["fin_preload016.dat", "fin_preload080.dat"])
def test_compiled_and_cached_static_state_equal_the_python_loading(deck: str) -> None:
    graph = _graph(FIN / deck, {"AERO.V": 120.0})
    ref = _python_state(graph)
    E._static_cache.clear()
    cold = E.compile_graph(graph)
    E.apply_preloads(cold, graph, 0.0)      # computed (compiled), then kept
    assert len(E._static_cache) == 1
    warm = E.compile_graph(_graph(FIN / deck, {"AERO.V": 150.0, "DFORCE.1.SCALE": 2.0}))
    E.apply_preloads(warm, graph, 0.0)      # another airspeed and amplitude: the kept state
    assert len(E._static_cache) == 1
    for prog in (cold, warm):
        assert np.array_equal(prog.ws, ref.ws)
        assert np.array_equal(prog.static_values, ref.static_values)
    assert np.any(ref.static_in != 0.0)  # the loading did something
    warm.static_values[0] += 1.0          # a program's copy is its own
    again = E.compile_graph(graph)
    E.apply_preloads(again, graph, 0.0)
    assert np.array_equal(again.static_values, ref.static_values)


def test_another_preload_value_is_another_state(tmp_path: Path) -> None:
    txt = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", "SLIDER,EL,X,300.0,0.5,200.0,2.0\n"
                                  "GAIN,SPRING,EL,-1.0\n")
    states = {}
    E._static_cache.clear()
    for x0 in (0.004, 0.001, 0.004):
        p = tmp_path / f"p{x0}.dat"
        p.write_text(txt + f"PRELOAD,X,{x0}\n")
        g = _graph(p)
        prog = E.compile_graph(g)
        E.apply_preloads(prog, g, 0.0)
        el = prog.names.index("EL")
        # closed form: a monotonic load to x0 leaves each slip element at clip(K_j x0, -F_j, F_j)
        assert prog.static_values[el] == pytest.approx(min(300 * x0, 0.5) + min(200 * x0, 2.0), rel=1e-12)
        assert np.array_equal(prog.ws, _python_state(g).ws)
        states.setdefault(x0, prog.ws.copy())
    assert len(E._static_cache) == 2
    assert not np.array_equal(states[0.004], states[0.001])


def test_preload_to_an_element_value_compiled_equals_python(tmp_path: Path) -> None:
    txt = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", "SLIDER,EL,X,300.0,0.5,200.0,2.0\n"
                                  "GAIN,SPRING,EL,-1.0\n")
    p = tmp_path / "e.dat"
    p.write_text(txt + "PRELOAD,X,1.1,EL\n")
    g = _graph(p)
    E._static_cache.clear()
    prog = E.compile_graph(g)
    E.apply_preloads(prog, g, 0.0)
    assert np.array_equal(prog.ws, _python_state(g).ws)
    assert prog.static_values[prog.names.index("X")] == pytest.approx(0.003, rel=1e-6)  # 0.5 + 200 x0 = 1.1


def test_userfun_graphs_are_loaded_every_time_and_match_the_compiled_element(tmp_path: Path) -> None:
    """A USERFUN element keeps its state in the user's object: its static loading is never taken from
    the cache; its static state is the compiled SLIDER's (the same element written in Python)."""
    import shutil

    shutil.copy(OSC.parent / "userfp.py", tmp_path / "userfp.py")
    base = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", "")
    states = {}
    for name, card in (("slider", "SLIDER,EL,X,400.0,1.0"), ("user", "USERFUN,EL,X,userfp:Slider,400.0,1.0")):
        p = tmp_path / f"{name}.dat"
        p.write_text(base + card + "\nGAIN,SPRING,EL,-1.0\nPRELOAD,X,0.004\n")
        g = _graph(p)
        E._static_cache.clear()
        prog = E.compile_graph(g)
        E.reset_users(prog)
        E.apply_preloads(prog, g, 0.0)
        assert len(E._static_cache) == (0 if name == "user" else 1)
        states[name] = prog.static_values[prog.names.index("EL")]
    # closed form: min(K x0, F) = min(400 * 0.004, 1.0)
    assert states["slider"] == pytest.approx(1.0, rel=1e-12)
    assert states["user"] == states["slider"]
