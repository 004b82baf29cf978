"""The paper's conclusions (section 3.6) on the generic missile fin of decks/missile_fin/.

Everything asserted is computed here by dynresp (``dynresp_py.run``, ``dynresp_py.flutter``,
``dynresp sweep``); the independent references are ``decks/missile_fin/reference_flutter.py``
(exact-Theodorsen strip flutter of the finite-element model, no dynresp code) and closed-form
energy arguments where stated. The cases are the shipped decks; airspeeds and amplitudes of the
paired runs are chosen inside the ranges the full study (docs/missile_fin.md) reports, and each
assertion is about the computed response, not a stored number.

The conclusion tests (critical velocity against amplitude, no LCO, hysteresis, static moment)
are REGRESSION tests: their airspeeds come from dynresp's own sweep brackets, so they check that
dynresp keeps reproducing the paper's conclusions, not that an independent solution does. What
makes their verdicts evidence is :func:`test_conclusion_verdicts_are_converged`: every
classification they use is unchanged with DT halved and with the window lengthened.

Runtime: about 10-15 s on the 2-core machine (each run well under a second).
"""

from __future__ import annotations

import functools
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import dynresp_py as dr

DECKS = Path(__file__).resolve().parent.parent / "decks" / "missile_fin"
CASE = {
    "linear": "fin_linear.dat", "softening": "fin_softening.dat", "hysteresis": "fin_hysteresis.dat",
    "p016": "fin_preload016.dat", "p080": "fin_preload080.dat",
}
TOFF = 0.80  # end of the simulation zone of the decks (SWITCH.SW.TOFF)
T_PULSE_END = 0.005 + 0.0085  # DFORCE T1 + T2


DT = 1.6e-4  # TIMEF DT of the decks, s
TWF = 1.20  # TIMEF TWF of the decks, s


@functools.cache
def run(case: str, v: float, s: float, toff: float = TOFF, dt: float = DT, twf: float | None = None):
    """One dynresp run of a case at airspeed v (m/s) and impulse amplitude s (Nm); ``toff`` moves
    the end of the simulation zone (and the window end with it, keeping a 0.4 s decay zone),
    ``dt`` and ``twf`` override the TIMEF step and window end."""
    ov = {"AERO.V": v, "DFORCE.1.SCALE": s}
    if toff != TOFF:
        ov.update({"SWITCH.SW.TOFF": toff, "TIMEF.1.TWF": toff + 0.4})
    if dt != DT:
        ov["TIMEF.1.DT"] = dt
    if twf is not None:
        ov["TIMEF.1.TWF"] = twf
    res = dr.run(str(DECKS / CASE[case]), overrides=ov)
    res.toff = toff
    return res


def oscillation(res) -> dict[str, float]:
    """Oscillation amplitude of the hinge rotation about its moving mean, by quarters of the zone.

    Half the peak-to-peak of TH in each quarter of (end of pulse, TOFF), so a static offset
    (the hysteresis equilibrium shift) does not count as oscillation. ``shift``: the mean of TH
    over the last 10 % of the zone (rad).
    """
    t, th = res.time, res.signals["TH"]
    toff = getattr(res, "toff", TOFF)
    edges = np.linspace(T_PULSE_END, toff, 5)
    q = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        z = (t >= a) & (t < b)
        q.append(0.5 * (th[z].max() - th[z].min()))
    last = (t >= toff - 0.1 * (toff - T_PULSE_END)) & (t < toff)
    return {"q": q, "shift": float(th[last].mean()), "peak": float(np.abs(th[t < toff]).max())}


def kind(res) -> str:
    """'converging', 'diverging' or 'neither' (an amplitude that holds: a limit cycle).

    From the oscillation amplitude by quarters of the zone (the first quarter holds the forced
    transient): converging when the last quarter is below 70 % of the larger of the two before
    it and still falling; diverging when it is above 140 % of the smaller of them and rising. A run
    whose march stopped early (the response passed TIMEF DIVLIM times its forced peak) diverged."""
    if res.stop_index >= 0:
        return "diverging"
    q = oscillation(res)["q"]
    if q[3] < 0.7 * max(q[1], q[2]) and q[3] <= q[2]:
        return "converging"
    if q[3] > 1.4 * min(q[1], q[2]) and q[3] >= q[2]:
        return "diverging"
    return "neither"


def stable(case: str, v: float, s: float) -> bool:
    k = kind(run(case, v, s))
    assert k != "neither", f"{case} V={v} S={s}: neither converging nor diverging: {oscillation(run(case, v, s))}"
    return k == "converging"


# --- independent references ------------------------------------------------------------------


EPS = 1e-9  # FLUTTER EPS of the test deck: g-method convergence on each root's reduced frequency
REFINE = 1e-8  # the crossing's velocity bracket, relative (solvers/flutter.py, _refine)
XTOL_REF = 1e-10  # the reference's root finder (fsolve xtol, relative on V and omega)


@functools.cache
def reference_flutter() -> tuple[float, float]:
    """Exact-Theodorsen flutter point (V m/s, f Hz) of the modal model in flutter.dat (the
    modified-and-fixed structure with the strips), read and solved by
    decks/missile_fin/reference_flutter.py: numpy/scipy only, no dynresp code.

    The reference reads the deck's own numbers rather than rebuilding the finite-element model:
    the modes come from a 300-DOF eigen solution whose last digits depend on the LAPACK build
    (mode 1, 0.26 Hz, moves by 1e-4 relative between builds, the others by ~1e-8), which moves
    the flutter point by ~1e-6; the deck is the model that dynresp is given.
    """
    sys.path.insert(0, str(DECKS))
    try:
        from reference_flutter import flutter_exact, read_modal_deck
    finally:
        sys.path.remove(str(DECKS))
    GM, GC, GK, aero, rho = read_modal_deck(str(DECKS / "flutter.dat"))
    return flutter_exact(GM, GC, GK, aero, rho, 20.0, 400.0)


def test_baseline_flutter_matches_independent_reference(tmp_path: Path) -> None:
    """g-method on flutter.dat vs the exact-Theodorsen flutter point of the same modal model
    solved by an independent code (det A(i omega, V) = 0 by scipy's fsolve).

    Tolerance: the two solve the same equations, so they agree to their convergence
    tolerances: EPS on k and the crossing bracket REFINE (dynresp), XTOL_REF (reference), times
    a margin of 3. Measured: 6e-15 (speed), 8.5e-12 (frequency)."""
    v_ref, f_ref = reference_flutter()
    deck = tmp_path / "flutter_fine.dat"
    text = (DECKS / "flutter.dat").read_text().replace("FLFACT,2,40.0,THRU,220.0,37", "FLFACT,2,130.0,THRU,170.0,9")
    text = text.replace("FLUTTER,1,G,2\n", f"FLUTTER,1,G,2,,{EPS:g}\n")
    assert f",{EPS:g}\n" in text, "flutter.dat no longer has the FLUTTER card this test sets EPS on"
    text = text.replace("INCLUDE '", f"INCLUDE '{DECKS}/")
    deck.write_text(text)
    fl = dr.flutter(str(deck))
    cr = np.asarray(fl.crossings)
    assert len(cr), "no flutter crossing"
    v, f = cr[0, 0], cr[0, 1]
    rel = 3.0 * (EPS + REFINE + XTOL_REF)
    assert v == pytest.approx(v_ref, rel=rel) and f == pytest.approx(f_ref, rel=rel)
    # the bending-torsion flutter of the soft fin: well below the stiffer fins' (~200 m/s)
    assert 100.0 < v < 180.0


def test_linear_case_iom_brackets_the_flutter_speed() -> None:
    """The linear deck's time response (IOM) decays 2 % below the flutter speed, diverges 2 % above."""
    v_f = reference_flutter()[0]
    lo, hi = run("linear", 0.98 * v_f, 0.2), run("linear", 1.02 * v_f, 0.2)
    assert kind(lo) == "converging" and lo.status == "decaying"
    assert kind(hi) == "diverging" and hi.status == "divergent"
    # the linear response scales with the amplitude: same classification at 8x the impulse
    assert kind(run("linear", 0.98 * v_f, 1.6)) == "converging"


# --- the paper's conclusions ----------------------------------------------------------------------


# (case, V m/s, small S, large S Nm): the small impulse converges, the large one diverges. The
# full study (docs/missile_fin.md) puts the critical velocities at V = 120 m/s between them.
PAIRS = [
    ("softening", 120.0, 0.2, 0.8),
    ("hysteresis", 120.0, 0.4, 1.6),
    ("p016", 120.0, 0.4, 1.6),
    ("p080", 120.0, 0.2, 0.8),
]


@pytest.mark.parametrize("case,v,s_small,s_large", PAIRS)
def test_critical_velocity_depends_on_amplitude(case: str, v: float, s_small: float, s_large: float) -> None:
    """Conclusion 2: at the same airspeed, a small impulse converges and a large one diverges,
    i.e. the critical velocity at the small amplitude is above v and at the large one below it."""
    assert stable(case, v, s_small)
    assert not stable(case, v, s_large)


def test_no_lco() -> None:
    """Conclusion 1: every run of the pairs above converges or diverges; none settles on a cycle.

    Near the boundary a run can hover at one amplitude for a while (a slow passage past the
    unstable threshold cycle); over a longer simulation zone it still resolves: the hysteresis
    case 0.5 m/s below its critical velocity for 1.6 Nm converges over 1.6 s."""
    seen = []
    for case, v, s1, s2 in PAIRS:
        for s in (s1, s2):
            r = run(case, v, s)
            k = kind(r)
            assert k in ("converging", "diverging"), (case, v, s, oscillation(r))
            seen.append((case, s, k, r.status))
    assert not [x for x in seen if x[2] == "diverging" and x[3] != "divergent"], seen
    near = run("hysteresis", 101.0, 1.6, toff=1.6)
    assert kind(near) == "converging", oscillation(near)


def test_status_is_never_lco() -> None:
    """dynresp's own status agrees: a converging run with a hysteretic equilibrium shift is
    'decaying' (the shift is not an oscillation)."""
    bad = [(c, v, s, run(c, v, s).status) for c, v, s1, s2 in PAIRS for s in (s1, s2)
           if run(c, v, s).status == "lco"]
    assert not bad, f"classified lco although converging or diverging: {bad}"


def test_hysteresis_raises_the_critical_velocity() -> None:
    """Conclusion 3: at the same amplitude and airspeed, softening alone diverges while softening
    + hysteresis converges (the hysteresis loop dissipates energy: checked as a positive loop area)."""
    v, s = 110.0, 0.8
    assert not stable("softening", v, s)
    assert stable("hysteresis", v, s)
    # energy dissipated by the actuator over the simulation zone: the integral of M dtheta > 0
    r = run("hysteresis", v, s)
    z = r.time < TOFF
    th, m = r.signals["TH"][z], r.signals["MACT"][z]
    work = float(np.sum(0.5 * (m[1:] + m[:-1]) * np.diff(th)))
    # the NLGAIN actuator is elastic: its net work over a run that returns to rest is ~0
    r2 = run("softening", 0.9 * v, s)
    z2 = r2.time < TOFF
    w2 = float(np.sum(0.5 * (r2.signals["MACT"][z2][1:] + r2.signals["MACT"][z2][:-1])
                      * np.diff(r2.signals["TH"][z2])))
    peak_energy = 0.5 * 60.0 * oscillation(r)["peak"] ** 2
    assert work > 0.05 * peak_energy
    assert abs(w2) < 0.01 * peak_energy


def test_static_moment_lowers_the_critical_velocity() -> None:
    """Conclusion 4: for a given impulse, 0.16 M0 lowers the critical velocity and 0.8 M0 lowers it more.

    At the same amplitude: an airspeed where the unloaded hysteresis case converges and the
    0.16 M0 case diverges, and one where the 0.16 M0 case converges and the 0.8 M0 case diverges.
    """
    # 0.16 M0 against no static moment, at 0.8 Nm: the study's brackets are 113.75-114.06 and
    # 112.81-113.13 m/s (a small effect, about 1 %: the preload has slipped only the first sliders)
    assert stable("hysteresis", 113.45, 0.8) and not stable("p016", 113.45, 0.8)
    # 0.8 M0 against 0.16 M0, at 0.1 Nm: brackets 145.3-145.6 and 139.7-140.0 m/s
    assert stable("p016", 142.5, 0.1) and not stable("p080", 142.5, 0.1)
    # and 0.8 M0 against no static moment, at the same 0.8 Nm
    assert not stable("p080", 113.45, 0.8)


# every (case, V, S) whose verdict the conclusion tests use
VERDICTS = sorted({(c, v, sm) for c, v, sm, _ in PAIRS} | {(c, v, lg) for c, v, _, lg in PAIRS} | {
    ("softening", 110.0, 0.8), ("hysteresis", 110.0, 0.8), ("hysteresis", 113.45, 0.8), ("p016", 113.45, 0.8),
    ("p016", 142.5, 0.1), ("p080", 142.5, 0.1), ("p080", 113.45, 0.8)})


@pytest.mark.parametrize("case,v,s", VERDICTS)
def test_conclusion_verdicts_are_converged(case: str, v: float, s: float) -> None:
    """Evidence for the regression tests above: the classification of each run they use (and
    dynresp's status) is the same at DT/2 (TIMEF.1.DT = 0.8e-4 s) and with the window lengthened
    from 1.2 s to 1.6 s (TIMEF.1.TWF: a decay zone of 0.8 s instead of 0.4 s)."""
    base = run(case, v, s)
    k0 = kind(base)
    assert k0 != "neither", oscillation(base)
    for variant in (run(case, v, s, dt=DT / 2), run(case, v, s, twf=TWF + 0.4)):
        assert kind(variant) == k0, (case, v, s, k0, oscillation(base), oscillation(variant))
        assert variant.status == base.status, (case, v, s, base.status, variant.status)


def test_hinge_equilibrium_shift_is_reported(capsys) -> None:
    """Section 3.4: after the hysteretic cycles of a converging run the actuator's equilibrium is
    shifted. The shift is reported (printed); it must be a real offset, not residual oscillation."""
    r = run("hysteresis", 110.0, 0.8)
    o = oscillation(r)
    assert kind(r) == "converging"
    assert abs(o["shift"]) > 10 * o["q"][-1]
    assert abs(o["shift"]) > 1e-4
    with capsys.disabled():
        print(f"\n  hysteresis, V=110 m/s, impulse 0.8 Nm: hinge equilibrium shift {o['shift']:.5f} rad "
              f"= {np.degrees(o['shift']):.3f} deg (peak {np.degrees(o['peak']):.2f} deg)")


def test_coarse_study_with_dynresp_sweep(tmp_path: Path) -> None:
    """A coarse version of study.yaml through the sweep engine (2 amplitudes, tol 4 m/s): the
    boundary falls with the amplitude (conclusion 2) and hysteresis lifts it (conclusion 3); the
    brackets [stable, unstable] are disjoint, so the ordering does not depend on the tolerance."""
    from dynresp_py.study import run_study

    y = tmp_path / "coarse.yaml"
    y.write_text(textwrap.dedent(f"""\
        deck: {DECKS / 'fin_softening.dat'}
        series:
          - name: softening
          - name: hysteresis
            deck: {DECKS / 'fin_hysteresis.dat'}
        grid:
          DFORCE.1.SCALE: [0.2, 1.6]
        boundary:
          field: AERO.V
          low: 90.0
          high: 154.0
          tol: 4.0
        jobs: 2
        output: coarse.h5
        """))
    out = run_study(str(y), plot=False)
    r = {(p.series.name, dict(p.grid)["DFORCE.1.SCALE"]): out.results[p.index] for p in out.points}
    assert all(x.complete and np.isfinite(x.boundary) for x in r.values()), r
    assert r[("softening", 1.6)].unstable < r[("softening", 0.2)].stable
    assert r[("hysteresis", 1.6)].unstable < r[("hysteresis", 0.2)].stable
    assert r[("hysteresis", 1.6)].stable > r[("softening", 1.6)].unstable


def test_decks_are_what_make_decks_writes(tmp_path: Path) -> None:
    """The committed case decks, plant, table1/flutter decks and study file are exactly the text
    decks/missile_fin/make_decks.py writes from model.json and actuator_fit.json (a text
    comparison; the script is run into a temporary folder)."""
    import subprocess

    out = subprocess.run([sys.executable, str(DECKS / "make_decks.py"), str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    written = sorted(p.name for p in tmp_path.iterdir())
    assert set(written) >= {"plant.inc", "flutter.dat", "table1.dat", "study.yaml", *CASE.values()}
    for name in written:
        assert (tmp_path / name).read_text() == (DECKS / name).read_text(), \
            f"decks/missile_fin/{name} differs from what make_decks.py writes: rerun the script"
