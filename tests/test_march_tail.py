"""The march's open-loop tail: once every actuator's input is off (a SWITCH past its TOFF), the steps
are one graph evaluation each at the forced response plus the whole history (one FFT convolution),
without iterations or in-leaf history, evaluated node by node over all the tail's steps. Checked
against the same march with the tail turned off (every step iterated and convolved in the leaves),
against the whole graph evaluated and committed step by step bit for bit and, through
tests/test_iom_core.py, against the O(N^2) sum."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.nonlinear.elements import H_ACT, H_K, H_SENS, H_SIG, Program, commit_nodes, compile_graph, eval_nodes
from dynresp_py.solvers import march as M

BASE = """MODE,1,0.0,2.0,0.0
PHI,1,1,1.0
TIMEF,1,0.0,4.0,0.002
DFORCE,1,1,1,10.0,OMCOS,0.1,0.2
SENSOR,X,1,1
"""


@pytest.mark.parametrize("graph,off", [
    ("SWITCH,SW,X,1.5\nACTUATOR,1,1,1,SW", 1.5),
    ("SWITCH,SW,X,1.5\nGAIN,G,SW,3.0\nACTUATOR,1,1,1,G", 1.5),
    ("SWITCH,S1,X,1.5\nSWITCH,S2,X,2.5\nSUM,U,S1,1.0,S2,-2.0\nACTUATOR,1,1,1,U", 2.5),
    ("SWITCH,S1,X,1.5\nSWITCH,S2,X,2.5\nACTUATOR,1,1,1,S1\nACTUATOR,2,1,1,S2", 2.5),
    ("SWITCH,SW,X,1.5\nSUM,U,SW,1.0,X,1.0\nACTUATOR,1,1,1,U", np.inf),  # X stays in the loop
    ("SWITCH,SW,X,1.5\nFREEPLAY,FP,SW,400.0,0.004\nACTUATOR,1,1,1,FP", np.inf),  # not known to be 0 at 0
    ("GAIN,G,X,-3.0\nACTUATOR,1,1,1,G", np.inf),
])
def test_off_time_of_a_program(tmp_path: Path, graph: str, off: float) -> None:
    """The time from which every actuator's input is 0 whatever the sensors read."""
    p = tmp_path / "g.dat"
    p.write_text(BASE + graph + "\n")
    assert compile_graph(dr.build_model(p).graph).off_time() == off


LOOP = Path(__file__).parent / "decks_iom" / "osc.dat"


def _loop_model(tmp_path: Path, toff: float) -> object:
    """The oscillator loop with a SLIDER (a state that goes on moving after the SWITCH) and a VELO
    sensor (its BDF2 derivative reads the marched displacement history) in the graph."""
    txt = LOOP.read_text().replace("SUM,LOOPF,CANCEL,1.0,SPRING,1.0",
                                   "SENSOR,XD,1,1,VELO\nGAIN,DAMP,XD,-2.0\nSLIDER,HYS,X,300.0,0.5\n"
                                   "SUM,LOOPF,CANCEL,1.0,SPRING,1.0,HYS,-1.0,DAMP,1.0")
    p = tmp_path / f"loop{toff:g}.dat"
    p.write_text(txt)
    return dr.build_model(p, {"TIMEF.1.TWF": 6.0, "SWITCH.SW.TOFF": toff})


def _inputs(model: object, seed: int, grow: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random decaying kernel h (N, 2, 1) whose loop is a contraction, and a random forced response
    (N, 2) that grows as exp(grow t) after t = 4.5 s (an early stop in the tail)."""
    t = model.window.time
    rng = np.random.default_rng(seed)
    h = rng.normal(size=(t.size, 2, 1)) * np.exp(-0.5 * t)[:, None, None]
    h *= 0.3 / (2000.0 * np.abs(h).sum())
    yl = rng.normal(size=(t.size, 2)) * 1e-3 * np.exp(grow * np.clip(t - 4.5, 0.0, None))[:, None]
    return t, h, yl


def _no_tail(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(Program, "off_time", lambda self: np.inf)


def _counted_tail(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The number of steps of each run's open-loop tail, as the march calls it."""
    calls: list[int] = []
    tail = M._BatchRun.tail

    def counted(run: M._BatchRun, lo: int, hist: np.ndarray) -> None:
        calls.append(hist.shape[0])
        tail(run, lo, hist)

    monkeypatch.setattr(M._BatchRun, "tail", counted)
    return calls


def _assert_same(a: tuple, b: tuple, n: int) -> None:
    """Two marches of the same loop: equal to the rounding of their history sums (summed in another
    order: O(N eps) of each signal's peak)."""
    (ua, sa, sta), (ub, sb, stb) = a, b
    assert sta["stop_index"] == stb["stop_index"] and sta["unconverged_steps"] == stb["unconverged_steps"] == 0
    for x, y in ((ua, ub), (sa, sb)):
        scale = np.abs(y).max(axis=0) + 1e-300
        assert (np.abs(x - y).max(axis=0) / scale).max() < n * 2.2e-16


@pytest.mark.parametrize("leaf", [M.LEAF, 64])
def test_tail_equals_the_full_march(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, leaf: int) -> None:
    model = _loop_model(tmp_path, 4.0)
    t, h, yl = _inputs(model, 3)
    orders = np.array([0, 1])
    calls = _counted_tail(monkeypatch)
    a = M.march(yl, h, compile_graph(model.graph), t, leaf=leaf, orders=orders)
    assert calls == [t.size - int(np.searchsorted(t, 4.0))]  # the steps from TOFF on
    assert np.all(a[0][t.size - calls[0]:] == 0.0) and np.abs(a[1][-1]).max() > 0.0  # off, yet moving
    _no_tail(monkeypatch)
    b = M.march(yl, h, compile_graph(model.graph), t, leaf=leaf, orders=orders)
    _assert_same(a, b, t.size)


def test_early_stop_in_the_tail(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A response that grows after the SWITCH stops the march at the same step with or without the tail."""
    model = _loop_model(tmp_path, 4.0)
    t, h, yl = _inputs(model, 4, grow=6.0)
    kw = {"orders": np.array([0, 1]), "divlim": 20.0, "forced_end": 200}
    calls = _counted_tail(monkeypatch)
    a = M.march(yl, h, compile_graph(model.graph), t, **kw)
    assert calls and 4.5 < t[a[2]["stop_index"]] < t[-1]
    _no_tail(monkeypatch)
    b = M.march(yl, h, compile_graph(model.graph), t, **kw)
    _assert_same(a, b, t.size)


def test_batch_of_runs_with_their_own_toff(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Runs of a batch switch off at different times: the batch marches to the latest TOFF, then each
    run's tail; each run equals its own full march."""
    models = [_loop_model(tmp_path, toff) for toff in (3.0, 4.0)]
    t, h, _ = _inputs(models[0], 5)
    yls = [_inputs(models[0], 6 + r)[2] for r in range(2)]
    orders = np.array([0, 1])
    calls = _counted_tail(monkeypatch)
    out = M.march_batch(yls, h, [compile_graph(m.graph) for m in models], t, orders=orders)
    assert calls == [t.size - int(np.searchsorted(t, 4.0))] * 2
    _no_tail(monkeypatch)
    for yl, m, a in zip(yls, models, out, strict=True):
        _assert_same(a, M.march(yl, h, compile_graph(m.graph), t, orders=orders), t.size)


# every kind without state on one loop: a displacement, a VELO and an ACCE sensor, the commanded SIGNAL
MEMORYLESS = """SENSOR,XD,1,1,VELO
SENSOR,XA,1,1,ACCE
GAIN,CANCEL,X,800.0
NLGAIN,SOFT,X,21
NLTABLE,TAB,XD,22
FREEPLAY,FP,X,-300.0,0.002
NLCUBIC,CUB,X,-400.0,-2.0e5
SIGNAL,CMD,23
SUM,LOOPF,CANCEL,1.0,SOFT,-1.0,TAB,-1.0,FP,1.0,CUB,1.0,CMD,1.0,XA,-1.0e-4
SWITCH,SW,LOOPF,{toff}
ACTUATOR,1,1,1,SW
TABLED1,21
,-1.0,380.0,-0.01,395.0,0.0,400.0,0.01,395.0,1.0,380.0,ENDT
TABLED1,22
,-1.0,-4.0,0.0,0.0,1.0,4.0,ENDT
TABLED1,23
,0.0,0.0,1.0,0.5,2.0,-0.5,6.0,0.0,ENDT
"""


def _kinds_model(tmp_path: Path, toff: float, extra: str = "", name: str = "") -> object:
    """The oscillator loop with every kind of node that has no state, and ``extra`` (node ``name``) in
    its SUM (weight -1 for a SLIDER, +1 for a TFUNC)."""
    lines = [ln for ln in LOOP.read_text().splitlines()
             if not ln.startswith(("GAIN,", "SUM,", "SWITCH,", "ACTUATOR,"))]
    text = MEMORYLESS.format(toff=toff)
    if extra:
        w = "-1.0" if extra.startswith("SLIDER") else "1.0"
        text = text.replace("SUM,LOOPF,", extra + "SUM,LOOPF,").replace("XA,-1.0e-4", f"XA,-1.0e-4,{name},{w}")
    p = tmp_path / f"open{toff:g}{name}.dat"
    p.write_text("\n".join(lines) + "\n" + text)
    return dr.build_model(p, {"TIMEF.1.TWF": 6.0})


def _program(model: object, offsets: bool) -> Program:
    """The model's program; with ``offsets`` random static inputs and outputs on the nonlinear nodes (as
    a PRELOAD leaves them: each such node is evaluated at static + increment, less its static output)."""
    prog = compile_graph(model.graph)
    if offsets:
        rng = np.random.default_rng(7)
        prog.static_in[prog.nonlinear] = rng.normal(size=int(prog.nonlinear.sum())) * 1e-3
        prog.static_out[prog.nonlinear] = rng.normal(size=int(prog.nonlinear.sum()))
    return prog


def _open_by_steps(lo: int, r: int, yl: np.ndarray, hist: np.ndarray, h: np.ndarray, u: np.ndarray,
                   sigs: np.ndarray, time: np.ndarray, ip: np.ndarray, fp: np.ndarray, ws: np.ndarray,
                   maxit: int, stats: np.ndarray, orders: np.ndarray, xh: np.ndarray, dt: float,
                   peak: np.ndarray, divlim: float, fe: int) -> None:
    """The open loop as written in the march's step (the reference of ``march._open``, run by Python):
    at each step the sensors at u = 0, the whole graph evaluated and committed, the early stop."""
    ns, na, K = yl.shape[1], h.shape[2], int(ip[H_K])
    for n in range(lo, r):
        for s in range(ns):
            acc = yl[n, s] + hist[n, s]
            for a in range(na):
                acc += h[0, s, a] * 0.0
            xh[n, s] = acc
            ws[ip[H_SENS] + s] = M._sensor_value(acc, xh, n, s, int(orders[s]), dt)
        eval_nodes(0, K, ip, fp, ws, time[n])
        sigs[n] = ws[ip[H_SIG]:ip[H_SIG] + K]
        u[n] = ws[ip[H_SIG] + ip[ip[H_ACT]:ip[H_ACT] + na]]
        commit_nodes(0, K, ip, ws)
        stats[1] += maxit <= 0
        if divlim > 0.0 and fe > 0:
            if n < fe:
                peak[:] = np.maximum(peak, np.abs(xh[n]))
            elif np.any((peak > 0.0) & (np.abs(xh[n]) > divlim * peak)):
                stats[2] = n + 1
                return


def _counted_open(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The steps of each open-loop tail (``march._open``), as the march calls it."""
    calls: list[int] = []
    kernel = M._open

    def counted(lo: int, r: int, *args: object) -> None:
        calls.append(r - lo)
        kernel(lo, r, *args)

    monkeypatch.setattr(M, "_open", counted)
    return calls


def _march_kw(grow: float) -> dict:
    return {"orders": np.array([0, 1, 2]), "divlim": 20.0 if grow else None, "forced_end": 200 if grow else 0}


def _sensors3(t: np.ndarray, h: np.ndarray, yl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The random loop of :func:`_inputs` on three sensors (X, XD, XA): the kernel and response repeated."""
    return np.concatenate([h, h[:, :1]], axis=1), np.concatenate([yl, yl[:, :1]], axis=1)


STATEFUL = {"memoryless": "", "slider": "SLIDER,HYS,X,300.0,0.5\n", "tfunc": "TFUNC,LAG,X,-50.0,20.0,0.0,1.0\n"}


@pytest.mark.parametrize("graph,offsets,grow", [("memoryless", False, 0.0), ("memoryless", True, 0.0),
                                                ("memoryless", True, 6.0), ("slider", True, 0.0),
                                                ("slider", False, 6.0), ("tfunc", True, 0.0)])
def test_node_by_node_tail_is_the_step_by_step_open_loop(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         graph: str, offsets: bool, grow: float) -> None:
    """The tail evaluated node by node gives the values of the whole graph evaluated and committed at each
    step, bit for bit (the same operations), also what the program holds at the end; with ``grow`` the
    early stop falls inside the tail, at the same step. A SLIDER (a SUM input with weight -1) or a
    TFUNC (+1) joins the kinds without state. Both equal the full march to the rounding of its history."""
    extra = STATEFUL[graph]
    name = extra.split(",")[1] if extra else ""
    model = _kinds_model(tmp_path, 4.0, extra, name)
    t, h, yl = _inputs(model, 8, grow=grow)
    h, yl = _sensors3(t, h, yl)
    kw = _march_kw(grow)
    calls = _counted_open(monkeypatch)
    prog = _program(model, offsets)
    a = M.march(yl, h, prog, t, **kw)
    n_tail = t.size - int(np.searchsorted(t, 4.0))
    assert calls == [n_tail]
    if grow:
        assert 4.5 < t[a[2]["stop_index"]] < t[-1]
    monkeypatch.setattr(M, "_open", _open_by_steps)
    ref = _program(model, offsets)
    b = M.march(yl, h, ref, t, **kw)
    assert a[2] == b[2]
    for x, y in ((a[0], b[0]), (a[1], b[1]), (prog.ws, ref.ws)):
        assert x.tobytes() == y.tobytes()
    last = a[2]["stop_index"] - 1 if grow else t.size - 1  # the last step marched
    moving = [prog.names.index(n) for n in ("CMD", *([name] if name else []))]
    assert np.abs(a[1][last]).max() > 0.0 and np.all(np.any(a[1][t.size - n_tail:last + 1, moving] != 0.0, axis=0))
    _no_tail(monkeypatch)
    _assert_same(a, M.march(yl, h, _program(model, offsets), t, **kw), t.size)


def test_the_tails_spectrum_of_u_is_the_rebuilds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The spectrum of u that the tail forms (``u_spectra``, from the inputs before it, zero-padded) is
    ``rfft(u)`` of the whole marched u to the bit: the tail's inputs are exactly 0 (+-0.0). Without a
    tail (a loop that never opens) there is none."""
    import scipy.fft as sfft

    models = [_loop_model(tmp_path, toff) for toff in (3.0, 4.0)]
    t, h, _ = _inputs(models[0], 5)
    yls = [_inputs(models[0], 6 + r)[2] for r in range(2)]
    orders = np.array([0, 1])
    us: list = []
    out = M.march_batch(yls, h, [compile_graph(m.graph) for m in models], t, orders=orders, u_spectra=us)
    assert len(us) == 2
    for (u, _, _), U in zip(out, us, strict=True):
        assert np.all(u[int(np.searchsorted(t, 3.0 if U is us[0] else 4.0)):] == 0.0)
        assert np.ascontiguousarray(U).tobytes() == sfft.rfft(u, axis=0).tobytes()
    _no_tail(monkeypatch)
    us = []
    M.march(yls[0], h, compile_graph(models[1].graph), t, orders=orders, u_spectra=us)
    assert us == [None]


def test_has_state_is_the_registrys_stateful_kinds() -> None:
    """The compiled kernels' test for a kind with committed state (``elements.has_state``: the
    node-by-node tail steps such a node one step at a time) agrees with the registry's declarations,
    so a new stateful kind cannot be taken for a memoryless one."""
    from dynresp_py.nonlinear.elements import has_state
    from dynresp_py.nonlinear.kinds import KINDS

    for kind in KINDS.values():
        assert bool(has_state(kind.opcode)) == kind.stateful, kind.card
