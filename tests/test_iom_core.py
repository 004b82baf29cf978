"""The IOM core on small models with independent references (closed forms, scipy integration,
a brute-force convolution), and the equivalence of the compiled and the Python (USERFUN) march."""

from __future__ import annotations

import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dynresp_py as dr
from dynresp_py.nonlinear.elements import compile_graph
from dynresp_py.solvers import march as M
from dynresp_py.solvers.diagnostics import classify

HERE = Path(__file__).parent / "decks_iom"
OSC = HERE / "osc.dat"
M_, C_, K_ = 2.0, 4.0, 400.0


def pulse(t: float) -> float:
    return 10 * 0.5 * (1 - np.cos(2 * np.pi * (t - 0.1) / 0.2)) if 0.1 <= t <= 0.3 else 0.0


def reference_state(t: np.ndarray, m: float = M_, c: float = C_, k: float = K_) -> np.ndarray:
    """m x'' + c x' + k x = f(t) by solve_ivp (independent of the IOM): rows x, x' at t."""
    sol = solve_ivp(lambda tt, y: [y[1], (pulse(tt) - c * y[1] - k * y[0]) / m], (0, t[-1]), [0, 0],
                    t_eval=t, rtol=1e-11, atol=1e-14, max_step=0.01)
    return sol.y


def reference(t: np.ndarray, m: float = M_, c: float = C_, k: float = K_) -> np.ndarray:
    """The displacement x(t) of :func:`reference_state`."""
    return reference_state(t, m, c, k)[0]


def nrms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def test_oscillator_matches_integration_and_converges_second_order() -> None:
    errs = []
    for dt in (0.004, 0.002, 0.001):
        res = dr.run(OSC, overrides={"TIMEF.1.DT": dt})
        zone = res.time < 10.0
        errs.append(nrms(res.signals["X"][zone], reference(res.time)[zone]))
        assert res.status == "decaying"
        assert res.diagnostics["closure_residual"] < 1e-4
    assert errs[1] < 1e-4
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0, errs


def test_dropping_the_direct_term_would_be_first_order() -> None:
    """The consistent step (u[n] solved with h[0]) matters: without it the error is far larger."""
    model = dr.build_model(OSC, {"TIMEF.1.DT": 0.002})
    from dynresp_py.solvers.iom import solve_linear_block

    lb = solve_linear_block(model)
    assert abs(lb.h[0, 0, 0]) > 0.0  # g[0] is O(DT), not zero
    res = dr.run(OSC, overrides={"TIMEF.1.DT": 0.002})
    ref = reference(res.time)
    h_lag = lb.h.copy()
    h_lag[0] = 0.0  # the march with only u[m < n]
    prog = compile_graph(model.graph)
    xl = np.zeros((lb.omega.size, 1), dtype=complex)
    for f in model.forces:
        xl += lb.xd[:, :, 0] * np.fft.rfft(f.samples)[:, None]
    yl = np.fft.irfft(xl[:, 0], n=model.window.n)[:, None]
    _, sigs, _ = M.march(yl, h_lag, prog, model.window.time)
    zone = res.time < 10.0
    err_lag = nrms(sigs[zone, prog.names.index("X")], ref[zone])
    err = nrms(res.signals["X"][zone], ref[zone])
    assert err_lag > 10 * err


def _brute_force(yl: np.ndarray, h: np.ndarray, t: np.ndarray, toff: float) -> np.ndarray:
    """The O(N^2) sum of the OSC loop: u = c s with c = 800 - 400 before TOFF, 0 after, and the direct
    term solved at each step."""
    c = np.where(t < toff, 400.0, 0.0)
    ub = np.zeros(t.size)
    for n in range(t.size):
        base = yl[n, 0] + np.dot(h[n:0:-1, 0, 0], ub[:n])
        ub[n] = c[n] * base / (1.0 - c[n] * h[0, 0, 0])
    return ub


@pytest.mark.parametrize("N,leaf", [(1000, 16), (4096, 128), (777, 8)])
def test_block_convolution_equals_brute_force(N: int, leaf: int) -> None:
    """The divide-and-conquer FFT convolution equals the O(N^2) sum, for any N and leaf size."""
    toff = 0.75 * N * 0.002  # the SWITCH inside the shortened window (a deck error outside it)
    model = dr.build_model(OSC, {"TIMEF.1.TWF": N * 0.002, "SWITCH.SW.TOFF": toff})
    rng = np.random.default_rng(N)
    t = model.window.time
    h = (rng.normal(size=N) * np.exp(-t))[:, None, None] * 1e-3
    yl = rng.normal(size=(N, 1))
    prog = compile_graph(model.graph)
    u, sigs, _ = M.march(yl, h, prog, t, leaf=leaf)
    ub = _brute_force(yl, h, t, toff)
    np.testing.assert_allclose(u[:, 0], ub, rtol=1e-9, atol=1e-12 * np.abs(ub).max())


@pytest.mark.parametrize("leaf", [M.LEAF, 64])
def test_bounded_march_equals_brute_force(leaf: int) -> None:
    """The march (the leaves' vectorized in-leaf history and the FFT nodes) equals the O(N^2) sum on a
    bounded loop (|c| sum |h| = 0.5, a contraction), with N not a power of two and longer than
    several leaves: to rounding plus the step iteration's tolerance (each step's u within
    ``tol (1 + |u|)`` of its fixed point, amplified at most 1 / (1 - 0.5) = 2 by the loop)."""
    N = 3 * M.LEAF + 333
    toff = 0.75 * N * 0.002
    model = dr.build_model(OSC, {"TIMEF.1.TWF": N * 0.002, "SWITCH.SW.TOFF": toff})
    rng = np.random.default_rng(7)
    t = model.window.time
    h = (rng.normal(size=N) * np.exp(-0.5 * t))[:, None, None]
    h *= 0.5 / (400.0 * np.abs(h).sum())  # the loop gain 400 |h|_1 = 0.5: a contraction
    yl = rng.normal(size=(N, 1))
    prog = compile_graph(model.graph)
    u, _, stats = M.march(yl, h, prog, t, leaf=leaf)
    ub = _brute_force(yl, h, t, toff)
    assert stats["unconverged_steps"] == 0
    # both sum the same terms in another order (rounding of O(N eps) relative to the peak); the march
    # stops its fixed-point iteration once the estimated error is below tol = 1e-11 (its default)
    peak = np.abs(ub).max()
    np.testing.assert_allclose(u[:, 0], ub, rtol=0, atol=N * 2.2e-16 * peak + 2.0 * 1e-11 * (1.0 + peak))


TWO_BY_TWO = """MODE,1,0.0,2.0,0.0
MODE,2,0.0,3.0,0.0
PHI,1,1,1.0,0.0
PHI,2,1,0.0,1.0
TIMEF,1,0.0,{twf},0.002
SENSOR,X1,1,1
SENSOR,X2,2,1
SUM,U1,X1,{c[0][0]},X2,{c[0][1]}
SUM,U2,X1,{c[1][0]},X2,{c[1][1]}
ACTUATOR,1,1,1,U1
ACTUATOR,2,2,1,U2
"""


def _brute_force_linear(yl: np.ndarray, h: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The O(N^2) sum of a linear loop u = c s, s = yl + sum_m h[n - m] u[m] (the direct term solved)."""
    N, ns = yl.shape
    na = h.shape[2]
    u = np.zeros((N, na))
    direct = np.eye(na) - c @ h[0]
    for n in range(N):
        hist = np.einsum("msa,ma->s", h[n:0:-1], u[:n]) if n else np.zeros(ns)
        u[n] = np.linalg.solve(direct, c @ (yl[n] + hist))
    return u


C2 = np.array([[-300.0, 120.0], [80.0, -250.0]])
"""The gains of the two-channel loop: u = C2 s."""


def _two_channel(tmp_path: Path, N: int, seed: int, gain: float) -> tuple:
    """The two-channel loop's program and times, a random decaying h (N, 2, 2) whose history part has
    the loop gain ``gain`` (|C2|_inf sum |h[m >= 1]|), and the generator."""
    deck = tmp_path / "two.dat"
    deck.write_text(TWO_BY_TWO.format(twf=N * 0.002, c=C2))
    model = dr.build_model(deck)
    rng = np.random.default_rng(seed)
    t = model.window.time
    h = rng.normal(size=(N, 2, 2)) * np.exp(-0.5 * t)[:, None, None]
    h *= gain / (np.abs(C2).sum(axis=1).max() * np.abs(h[1:]).sum(axis=0).max())
    return model, t, h, rng


def _assert_brute_force(u: np.ndarray, yl: np.ndarray, h: np.ndarray, stats: dict) -> None:
    """u equals the O(N^2) sum to rounding plus the step iteration's tolerance (as in
    :func:`test_bounded_march_equals_brute_force`)."""
    ub = _brute_force_linear(yl, h, C2)
    peak = np.abs(ub).max()
    assert stats["unconverged_steps"] == 0
    np.testing.assert_allclose(u, ub, rtol=0, atol=u.shape[0] * 2.2e-16 * peak + 2.0 * 1e-11 * (1.0 + peak))


@pytest.mark.parametrize("leaf", [M.LEAF, 64])
def test_two_channel_batch_equals_brute_force(tmp_path: Path, leaf: int) -> None:
    """Two sensors and two actuators, two runs marched as one batch: each equals the O(N^2) sum. With
    ``leaf`` 64 the window holds 47 leaves, so the history goes through the divide-and-conquer nodes
    above the uniformly partitioned spans as well as through the spans (the channel-coupled products
    of both). The loop gain 0.5 makes the step a contraction."""
    model, t, h, rng = _two_channel(tmp_path, 3000, 11, 0.5)
    yls = [rng.normal(size=(3000, 2)) for _ in range(2)]
    out = M.march_batch(yls, h, [compile_graph(model.graph) for _ in yls], t, leaf=leaf)
    for yl, (u, _, stats) in zip(yls, out, strict=True):
        _assert_brute_force(u, yl, h, stats)


def test_two_channel_stiff_direct_term_equals_brute_force(tmp_path: Path) -> None:
    """A direct term that makes the step's fixed point diverge (c h[0] has a spectral radius of 3):
    the step switches to Newton with the two-by-two Jacobian (``dense.lu_solve_lanes``) and the march
    still equals the O(N^2) sum."""
    model, t, h, rng = _two_channel(tmp_path, 1500, 5, 0.2)
    h[0] = np.linalg.solve(C2, -3.0 * np.eye(2))  # C2 h[0] = -3 I: the fixed point would diverge
    yl = rng.normal(size=(1500, 2))
    u, _, stats = M.march(yl, h, compile_graph(model.graph), t, leaf=64)
    _assert_brute_force(u, yl, h, stats)


def _userfun_deck(tmp_path: Path, element: str) -> Path:
    shutil.copy(HERE / "userfp.py", tmp_path / "userfp.py")
    base = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", "")
    p = tmp_path / "d.dat"
    p.write_text(base + element + "\nGAIN,SPRING,EL,-1.0\n")
    return p


@pytest.mark.parametrize("card,user", [
    ("FREEPLAY,EL,X,400.0,0.004", "USERFUN,EL,X,userfp:Freeplay,400.0,0.004"),
    ("SLIDER,EL,X,400.0,1.0", "USERFUN,EL,X,userfp:Slider,400.0,1.0"),
])
def test_userfun_path_equals_compiled_path(tmp_path: Path, card: str, user: str) -> None:
    a = dr.run(_userfun_deck(tmp_path, card), overrides={"TIMEF.1.TWF": 4.0, "SWITCH.SW.TOFF": 3.0})
    b = dr.run(_userfun_deck(tmp_path, user), overrides={"TIMEF.1.TWF": 4.0, "SWITCH.SW.TOFF": 3.0})
    assert np.max(np.abs(a.signals["X"])) > 1e-3
    np.testing.assert_allclose(b.signals["X"], a.signals["X"], rtol=0, atol=1e-12)
    # measured: X and EL are equal to the last bit; EL peaks at 11 (freeplay), 1 (slider)
    np.testing.assert_allclose(b.signals["EL"], a.signals["EL"], rtol=0, atol=1e-12 * np.abs(a.signals["EL"]).max())


def test_velocity_sensor_damper_in_the_loop(tmp_path: Path) -> None:
    """All the damping in the loop (SENSOR VELO, GAIN -c) gives the closed-form damped oscillator."""
    txt = OSC.read_text().replace("GDAMP,1,1,4.0", "GDAMP,1,1,6.0")
    txt += "SENSOR,XD,1,1,VELO\nGAIN,DAMP,XD,-4.0\nGAIN,CANCD,XD,6.0\n"
    txt = txt.replace("SUM,LOOPF,CANCEL,1.0,SPRING,1.0", "SUM,LOOPF,CANCEL,1.0,SPRING,1.0,DAMP,1.0,CANCD,1.0")
    p = tmp_path / "v.dat"
    p.write_text(txt)
    errs = []
    for dt in (0.002, 0.001):
        res = dr.run(p, overrides={"TIMEF.1.DT": dt})
        zone = res.time < 10.0
        x_ref, xd_ref = reference_state(res.time)   # the integrated velocity, not a finite difference
        errs.append((nrms(res.signals["X"][zone], x_ref[zone]), nrms(res.signals["XD"][zone], xd_ref[zone])))
    # the VELO sensor is the BDF2 derivative of its marched displacement: second order, like the
    # displacement loop (measured X 1.12e-4 -> 2.78e-5; before, the IFFT velocity kernel, which jumps
    # at t = 0, gave first order: 6.4e-4 -> 3.1e-4)
    (x2, v2), (x1, v1) = errs
    assert x1 < 1e-4, errs
    assert x2 / x1 > 3.0 and v2 / v1 > 3.0, errs


def test_preload_static_state_of_a_slider(tmp_path: Path) -> None:
    txt = OSC.read_text().replace("GAIN,SPRING,X,-400.0\n", "SLIDER,EL,X,300.0,0.5,200.0,2.0\n"
                                  "GAIN,SPRING,EL,-1.0\n")
    p = tmp_path / "p.dat"
    p.write_text(txt + "PRELOAD,X,0.004\n")
    res = dr.run(p)
    # static state: monotonic load to x0 = 0.004: element moments clip(k x0, -F, F)
    assert res.static["X"] == pytest.approx(0.004)
    assert res.static["EL"] == pytest.approx(min(300 * 0.004, 0.5) + min(200 * 0.004, 2.0))
    # the result holds increments: they start from zero (up to the FFT's acausal leakage)
    peak = np.abs(res.signals["X"]).max()
    assert abs(res.signals["X"][0]) < 1e-5 * peak and abs(res.signals["EL"][0]) < 1e-5 * np.abs(res.signals["EL"]).max()
    # a preload given as the element's value: x0 found so that EL reaches 1.1
    p.write_text(txt + "PRELOAD,X,1.1,EL\n")
    res = dr.run(p)
    assert res.static["EL"] == pytest.approx(1.1, rel=1e-9)
    assert res.static["X"] == pytest.approx(0.003, rel=1e-6)  # 0.5 + 200 x0 = 1.1


def test_unstable_linear_core_is_a_numerical_check(tmp_path: Path) -> None:
    p = tmp_path / "u.dat"
    p.write_text(OSC.read_text().replace("CELAS2,1,800.0,1,1", "CELAS2,1,-300.0,1,1"))
    with pytest.raises(dr.NumericalCheckError, match="fictitious spring"):
        dr.run(p)


def test_classification_of_envelopes() -> None:
    t = np.arange(0, 10, 0.001)
    w = 2 * np.pi * 5
    model = SimpleNamespace(graph=SimpleNamespace(sensors=[SimpleNamespace(name="S")]),
                            forces=[SimpleNamespace(t_end=0.5)])
    cases = {"divergent": np.exp(0.3 * t) * np.sin(w * t), "decaying": np.exp(-0.3 * t) * np.sin(w * t),
             "lco": np.tanh(3 * t) * np.sin(w * t)}
    for want, s in cases.items():
        status, why = classify(model, {"S": s}, t, 8.0)
        assert status == want, why


def test_an_exception_in_user_code_is_a_deck_error_at_its_card(tmp_path: Path) -> None:
    p = _userfun_deck(tmp_path, "USERFUN,EL,X,userfp:Broken,0.5")
    with pytest.raises(dr.DeckError) as e:
        dr.run(p, overrides={"TIMEF.1.TWF": 4.0, "SWITCH.SW.TOFF": 3.0})
    assert e.value.card == "USERFUN" and "TARGET" in (e.value.field or "")
    assert "ZeroDivisionError" in str(e.value) and "t=0.5" in str(e.value) and "d.dat:" in str(e.value)
