"""The march's predictor: each step's iterations start from the cubic through the last four inputs.

The predictor only chooses where the iterations start; every step still iterates until its input's
error is below ``tol (1 + |u|)``. So a run with the cubic predictor and one with the linear
extrapolation (the march's earlier start) solve the same equations to the same tolerance, and the
cubic needs fewer graph evaluations per step on a smooth response.
"""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr
from dynresp_py.nonlinear.elements import commit_nodes, eval_nodes
from dynresp_py.solvers import march as M

DECKS = Path(__file__).resolve().parents[1] / "decks" / "section"


@pytest.mark.parametrize("q", [1, 2, 3, 4])
def test_the_weights_extrapolate_a_polynomial_of_degree_q_minus_1_exactly(q: int) -> None:
    w = M._predictor_weights(3)[q]
    rng = np.random.default_rng(q)
    c = rng.normal(size=q)  # a polynomial of degree q - 1 in the step index
    n = 7
    past = np.array([np.polyval(c, n - 1 - j) for j in range(q)])
    assert float(w[:q] @ past) == pytest.approx(np.polyval(c, n), rel=1e-12, abs=1e-12)
    assert not w[q:].any()


def _python_leaf(order: int, counts: list[int] | None = None) -> types.FunctionType:
    """The march's leaf run by Python with the predictor of degree ``order`` (and the number of
    graph evaluations of each step appended to ``counts``)."""
    cur = [0]

    def ev(*a: object) -> None:
        cur[0] += 1
        eval_nodes(*a)

    def cm(*a: object) -> None:
        if counts is not None:
            counts.append(cur[0])
        cur[0] = 0
        commit_nodes(*a)

    kernels = dict(PRED=M._predictor_weights(order), _EVAL=ev, _EVAL_JAC=ev, _COMMIT=cm, _DOT=M._dot_tail_py,
                   _SENSOR=M._sensor_value, _STOP=M._early_stop_step)
    return types.FunctionType(M._leaf_body.__code__, dict(vars(M), **kernels))


def _run_with(monkeypatch: pytest.MonkeyPatch, deck: dr.Deck, order: int, counts: list[int] | None = None):
    with monkeypatch.context() as m:
        m.setattr(M, "_leaf", _python_leaf(order, counts))
        return dr.run(deck)


@pytest.mark.parametrize("name", ["section_softening.dat", "section_freeplay.dat", "section_hysteresis.dat"])
def test_the_cubic_start_converges_to_the_same_inputs_in_fewer_evaluations(monkeypatch: pytest.MonkeyPatch,
                                                                           name: str) -> None:
    deck = dr.load_deck(DECKS / name)
    n1: list[int] = []
    n3: list[int] = []
    r1 = _run_with(monkeypatch, deck, 1, n1)
    r3 = _run_with(monkeypatch, deck, 3, n3)
    compiled = dr.run(deck)  # the compiled leaf holds PRED_ORDER's weights
    assert M.PRED_ORDER == 3
    for k, s1 in r1.signals.items():
        scale = max(float(np.abs(s1).max()), 1e-300)
        # each step's input converged to tol = 1e-11 (1 + |u|) from either start; the stable loop carries
        # those differences on with a gain of a few (measured 3e-11 to 6e-11 of the peak): 1e-9 is 20x that
        assert np.abs(r3.signals[k] - s1).max() <= 1e-9 * scale, k
        np.testing.assert_allclose(compiled.signals[k], r3.signals[k], rtol=0, atol=1e-9 * scale)
    # fewer graph evaluations per step (measured: softening 2.86 to 2.10, freeplay 3.00 to 2.18,
    # hysteresis 2.28 to 2.02)
    assert np.mean(n3) < np.mean(n1) - 0.2, (np.mean(n1), np.mean(n3))
