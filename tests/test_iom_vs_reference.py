"""The IOM solver against the independent reference (issue 2, "How it is checked").

Each demo deck of decks/section/ is run through ``dynresp_py.run`` and compared with a direct
time integration of the exact state-space section (tests/reference/section.py, scipy, shares no
code with dynresp_py) built from the same numbers (read from decks/section/make_section.py).
Over the simulation zone t < TOFF the normalized RMS difference of the pitch TH must be
within the issue's acceptance limits (2e-3 for the linear actuator, 3e-2 for the nonlinear ones at
DT = 1 ms, 155 steps per flutter period), and halving DT must cut it by at least 3x (second-order
march). The limits asserted below are tighter: about 3x the measured errors (TOL), so that a
degradation well inside the acceptance limits is still caught. The hardening deck above the
flutter speed must settle on the reference's limit cycle and be classified "lco".
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from tests.reference import SECTION_DIR, make_section_module
from tests.reference.section import OneMinusCos, SectionParams, SimResult, Slider, element_from_spec, simulate

dr = pytest.importorskip("dynresp_py")
if not callable(getattr(dr, "run", None)):  # pragma: no cover - before the solver exists
    pytest.skip("dynresp_py.run does not exist yet", allow_module_level=True)

MS = make_section_module()
P = SectionParams(**MS.SECTION)
# measured at DT (nRMS of TH): linear 3.19e-4, softening 1.16e-3, hysteresis 6.32e-4, preload 4.89e-4,
# main_demo 3.38e-3; the limits are ~3x those (all inside the acceptance limits 2e-3 / 3e-2)
TOL = {"linear": 1e-3, "softening": 3.5e-3, "hysteresis": 2e-3, "preload": 1.5e-3, "main_demo": 1e-2}


def nrms(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - ref) ** 2) / np.mean(ref**2)))


@cache
def reference(case: str, dt: float) -> SimResult:
    """The reference for a deck's case, sampled at t_n = n dt over the whole window (rtol 1e-10)."""
    c = MS.CASES[case]
    return simulate(c["V"], element_from_spec(MS.element_of(case)),
                    OneMinusCos(c["scale"], MS.PULSE_T1, MS.PULSE_T2), c.get("twf", MS.TWF) - MS.TW0, dt,
                    toff=c.get("toff", MS.TOFF), kf=MS.derived()["KF"], preload=c.get("preload"), rtol=1e-10, p=P)


@cache
def iom(case: str, dt: float):  # noqa: ANN201 - a dynresp_py result
    return dr.run(str(SECTION_DIR / MS.CASES[case]["deck"]), overrides={"TIMEF.1.DT": dt})


def pitch_error(case: str, dt: float) -> float:
    res, ref = iom(case, dt), reference(case, dt)
    assert res.time.shape == ref.time.shape
    assert np.allclose(res.time, ref.time, rtol=0, atol=1e-9)
    zone = res.time < MS.TOFF
    return nrms(np.asarray(res.signals["TH"])[zone], ref.alpha[zone])


@pytest.mark.parametrize("case", ["linear", "softening", "hysteresis", "preload", "main_demo"])
def test_pitch_matches_reference_and_converges(case: str) -> None:
    e1 = pitch_error(case, MS.DT)
    e2 = pitch_error(case, MS.DT / 2)
    print(f"{case}: normalized RMS error {e1:.3e} at DT = {MS.DT:g}, {e2:.3e} at DT/2 (ratio {e1 / e2:.2f})")
    assert e1 <= TOL[case]
    assert e2 <= e1 / 3.0


@pytest.mark.parametrize("case", ["hysteresis", "preload"])
def test_actuator_moment_and_loop_match_reference(case: str) -> None:
    """The element's output MEL (increment over the static state for the preload) and the LOOP of
    MEL against TH over the simulation zone."""
    res, ref = iom(case, MS.DT), reference(case, MS.DT)
    zone = res.time < MS.TOFF
    # measured 6.75e-4 (hysteresis), 7.81e-4 (preload); acceptance limit 3e-2
    assert nrms(np.asarray(res.signals["MEL"])[zone], ref.moment[zone]) <= 2.5e-3
    x, y = res.loops["STIFF"]
    n = int(np.count_nonzero(zone))
    assert np.allclose(x, np.asarray(res.signals["TH"])[:n])
    assert np.allclose(y, np.asarray(res.signals["MEL"])[:n])


def test_linear_case_decays() -> None:
    res = iom("linear", MS.DT)
    assert res.status == "decaying"


@pytest.mark.slow
def test_hardening_reaches_the_reference_limit_cycle() -> None:
    """Above the linear flutter speed (75 m/s = 1.1 U_F) the hardening actuator limits the
    flutter to a limit cycle: same amplitude as the reference (measured 6.3e-5 relative; held to
    2e-4, the acceptance limit is 1 %). A 2.4 s zone is too short for the verdict (the envelope
    still drifts, sigma +0.06 +- 0.04 1/s: 'undecided', naming a longer zone); the deck's 6.4 s zone
    decides 'lco'."""
    res, ref = iom("hardening", MS.DT), reference("hardening", MS.DT)
    toff = MS.CASES["hardening"]["toff"]
    assert res.status == "lco", res.status_reason
    short = dr.run(str(SECTION_DIR / MS.CASES["hardening"]["deck"]),
                   overrides={"TIMEF.1.DT": MS.DT, "SWITCH.SW.TOFF": MS.TOFF, "TIMEF.1.TWF": MS.TWF})
    assert short.status == "undecided" and 2.4 < short.envelope["TH"]["zone_needed"] < 6.4
    last = (res.time >= toff - 1.0) & (res.time < toff)   # the last ~6 cycles of the zone
    a_iom = np.abs(np.asarray(res.signals["TH"])[last]).max()
    a_ref = np.abs(ref.alpha[last]).max()
    print(f"hardening LCO amplitude: IOM {np.degrees(a_iom):.4f} deg, reference {np.degrees(a_ref):.4f} deg")
    assert a_ref > np.radians(2.0)  # a real limit cycle, not a decayed response
    assert a_iom == pytest.approx(a_ref, rel=2e-4)


def test_userfun_bilinear_matches_the_equivalent_slider() -> None:
    """The shipped USERFUN example (decks/section/userfun_example/bilinear.py) is a bilinear
    hysteretic spring, i.e. a Maxwell slip model of one slider plus a parallel spring: the IOM
    run of its deck must match the reference integrated with that slider."""
    k_el, alpha_y, k_post = MS.BILINEAR

    def error(dt: float) -> float:
        el = Slider((k_el - k_post, k_post), ((k_el - k_post) * alpha_y, 1e12))
        ref = simulate(MS.BILINEAR_V, el, OneMinusCos(MS.BILINEAR_SCALE, MS.PULSE_T1, MS.PULSE_T2),
                       MS.TWF - MS.TW0, dt, toff=MS.TOFF, kf=MS.derived()["KF"], rtol=1e-10, p=P)
        assert ref.n_events >= 2  # it does yield
        res = dr.run(str(SECTION_DIR / "userfun_example" / "section_bilinear.dat"),
                     overrides=None if dt == MS.DT else {"TIMEF.1.DT": dt})
        zone = res.time < MS.TOFF
        return nrms(np.asarray(res.signals["TH"])[zone], ref.alpha[zone])

    e1, e2 = error(MS.DT), error(MS.DT / 2)
    print(f"USERFUN bilinear: normalized RMS error {e1:.3e} at DT, {e2:.3e} at DT/2")
    # the discretization error at DT (measured 6.64e-4) x 3, and it falls with DT (second order)
    assert e1 <= 2e-3
    assert e2 <= e1 / 3.0
