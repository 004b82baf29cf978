"""The run verdict (solvers/diagnostics.sensor_verdict) on synthetic envelopes whose growth rate is
known exactly, and end to end through ``dynresp run`` on a one-DOF oscillator whose growth rate is
known in closed form (sigma = -c_eff / (2 m))."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from dynresp_py.solvers.diagnostics import sensor_verdict

DT = 0.002
T = np.arange(0.0, 13.0, DT)  # forces end at 1 s, a 12 s zone
T0, T1 = 1.0, 13.0
W = 2 * np.pi * 4.0


def verdict(s: np.ndarray) -> dict:
    return sensor_verdict(s, T, T0, T1)


@pytest.mark.parametrize("sigma", [0.012, 0.05, 0.3, 1.0])
def test_exponential_growth_is_divergent_with_its_rate(sigma: float) -> None:
    v = verdict(np.exp(sigma * T) * np.sin(W * T))
    assert v["status"] == "divergent", v["reason"]
    assert v["sigma"] == pytest.approx(sigma, abs=3 * v["sigma_err"] + 1e-4)


@pytest.mark.parametrize("sigma", [-0.012, -0.05, -0.3])
def test_exponential_decay_is_decaying_with_its_rate(sigma: float) -> None:
    v = verdict(np.exp(sigma * T) * np.sin(W * T))
    assert v["status"] == "decaying", v["reason"]
    assert v["sigma"] == pytest.approx(sigma, abs=3 * v["sigma_err"] + 1e-4)


def test_fast_decay_comes_to_rest() -> None:
    v = verdict(np.exp(-3.0 * T) * np.sin(W * T))
    assert v["status"] == "decaying" and "at rest" in v["reason"]


def test_growth_after_a_dying_transient() -> None:
    """A damped mode dies, an unstable one takes over: quarter amplitudes about 122, 24, 13, 21."""
    s = (126.714 * np.exp(-0.57464 * (T - T0)) * np.sin(2 * np.pi * 6.0 * T)
         + 2.81332 * np.exp(0.169289 * (T - T0)) * np.sin(W * T))
    q = [0.5 * np.ptp(c) for c in np.array_split(s[T >= T0], 4)]
    assert q == pytest.approx([122, 24, 13, 21], rel=1e-3)
    v = verdict(s)
    assert v["status"] == "divergent", v["reason"]
    assert v["sigma"] == pytest.approx(0.169289, rel=0.05)


def test_steady_lco_and_with_noise() -> None:
    v = verdict(0.7 * np.sin(W * T))
    assert v["status"] == "lco", v["reason"]
    assert v["amplitude"] == pytest.approx(0.7, rel=1e-3) and v["frequency"] == pytest.approx(4.0, rel=1e-3)
    rng = np.random.default_rng(1)
    v = verdict(0.7 * np.sin(W * T) + 0.01 * rng.standard_normal(T.size))
    assert v["status"] == "lco", v["reason"]


def test_two_beating_modes() -> None:
    """Two modes 0.5 Hz apart: the envelope beats every 2 s; steady beats are an LCO, decaying beats
    decay, growing beats grow."""
    for sig, want in [(0.0, "lco"), (-0.05, "decaying"), (0.05, "divergent")]:
        s = np.exp(sig * T) * (np.sin(W * T) + 0.6 * np.sin(2 * np.pi * 4.5 * T + 0.3))
        v = verdict(s)
        assert v["status"] == want, (sig, v["reason"])


def test_quasi_periodic_lco() -> None:
    s = np.sin(W * T) + 0.4 * np.sin(2 * np.pi * 4.0 * math.sqrt(2) * T)
    assert verdict(s)["status"] == "lco"


def test_grow_then_saturate_lco() -> None:
    amp = 1.0 / (1.0 + 50 * np.exp(-1.2 * (T - T0)))  # grows in the gap, saturates by ~6 s
    v = verdict(amp * np.sin(W * T))
    assert v["status"] == "lco", v["reason"]
    assert v["amplitude"] == pytest.approx(1.0, rel=1e-2)


def _last_quarter_rise(amp: np.ndarray) -> float:
    z = amp[T >= T0]
    return float(z[-1] / z[-z.size // 4])


@pytest.mark.parametrize("period, phase", [(6.0, 1.5), (7.0, 3.0), (5.0, 5.5)])
def test_bounded_lco_rising_in_the_last_quarter_is_not_divergent(period: float, phase: float) -> None:
    """A bounded quasi-periodic LCO (envelope 1 +- 6 %, slowly modulated) whose envelope rises over the
    last quarter (by 10-13 %) after it fell before: the last-quarter fit alone says divergent, the
    zone says bounded. A steady second half: lco."""
    amp = 1 + 0.06 * np.sin(2 * np.pi * (T - T0) / period + phase)
    assert _last_quarter_rise(amp) > 1.09
    assert sensor_verdict(amp * np.sin(W * T), T, 10.0, T1)["status"] == "divergent"  # the last quarter alone
    v = verdict(amp * np.sin(W * T))
    assert v["status"] == "lco", v["reason"]
    assert "bounded" in v["reason"]


def test_a_bounded_modulated_lco_is_never_divergent_or_decaying() -> None:
    """Envelope 1 +- 6 % modulated with periods of 5-8 s at every phase (0.5 rad steps): lco, or
    undecided naming a longer zone; never divergent or decaying."""
    for period in (5.0, 6.0, 7.0, 8.0):
        for phase in np.arange(0.0, 6.3, 0.5):
            amp = 1 + 0.06 * np.sin(2 * np.pi * (T - T0) / period + phase)
            v = verdict(amp * np.sin(W * T))
            assert v["status"] in ("lco", "undecided"), (period, phase, v["reason"])
            if v["status"] == "undecided":
                assert 12.0 < v["zone_needed"] < math.inf


def test_bounded_lco_falling_in_the_last_quarter_is_not_decaying() -> None:
    """The same, falling by 7 % over the last quarter; the envelope came back before: not decaying."""
    amp = 1 + 0.06 * np.sin(2 * np.pi * (T - T0) / 8.0 + 2.0)
    assert _last_quarter_rise(amp) < 0.95
    v = verdict(amp * np.sin(W * T))
    assert v["status"] in ("lco", "undecided"), v["reason"]
    if v["status"] == "undecided":
        assert 12.0 < v["zone_needed"] < math.inf


def test_plunge_rising_6_percent_in_the_last_quarter_of_a_bounded_lco() -> None:
    """A pitch LCO's plunge: two incommensurate tones 0.15 Hz apart (a beat of 6.7 s), the envelope
    rising 6 % over the last quarter (the last quarter alone: divergent): lco, never divergent."""
    s = np.sin(W * T) + 0.03 * np.sin(2 * np.pi * 4.15 * T)
    last = T >= 10.0
    a = [0.5 * np.ptp(c) for c in np.array_split(s[last], 12)]
    assert a[-1] / a[0] == pytest.approx(1.06, abs=0.01)
    assert sensor_verdict(s, T, 10.0, T1)["status"] == "divergent"
    v = verdict(s)
    assert v["status"] == "lco", v["reason"]


def test_growth_in_the_gap_overshoot_then_steady_lco() -> None:
    """Grows (the freeplay gap), overshoots by 30 % and settles on the LCO: the late decay onto the
    LCO is no decay to rest: lco with its amplitude."""
    amp = 1.0 / (1.0 + 50 * np.exp(-1.2 * (T - T0))) * (1 + 0.3 * np.exp(-0.5 * (T - T0)) * (T > 4))
    v = verdict(amp * np.sin(W * T))
    assert v["status"] == "lco", v["reason"]
    assert v["amplitude"] == pytest.approx(1.0, rel=1e-2)
    v = verdict((1 + np.exp(-0.4 * (T - T0))) * np.sin(W * T))  # from above onto the LCO
    assert v["status"] == "lco" and "saturating" in v["reason"], v["reason"]


def test_saturating_but_not_yet_steady_is_undecided_and_the_zone_it_names_decides() -> None:
    """A logistic envelope still rising 20 % over the last quarter, its growth rate falling: not
    divergent; the zone it names is long enough for the verdict lco."""
    amp = 1.0 / (1.0 + 200 * np.exp(-0.6 * (T - T0)))
    v = verdict(amp * np.sin(W * T))
    assert v["status"] == "undecided" and "saturating" in v["reason"], v["reason"]
    need = v["zone_needed"]
    assert 12.0 < need < 60.0
    t2 = np.arange(0.0, T0 + need, DT)
    a2 = 1.0 / (1.0 + 200 * np.exp(-0.6 * (t2 - T0)))
    assert sensor_verdict(a2 * np.sin(W * t2), t2, T0, t2[-1] + DT)["status"] == "lco"


def test_at_rest_on_a_shifted_equilibrium() -> None:
    s = 0.3 * (1 - np.exp(-2 * (T - T0))) * (T > T0) + np.exp(-2.5 * (T - T0)) * np.sin(W * T) * (T > T0)
    v = verdict(s)
    assert v["status"] == "decaying", v["reason"]


def test_too_short_a_zone_is_undecided_with_the_zone_that_would_decide() -> None:
    s = np.exp(0.004 * T) * np.sin(W * T)
    v = sensor_verdict(s, T, T0, 1.8)  # 3.2 cycles after the forces
    assert v["status"] == "undecided", v["reason"]
    assert v["zone_needed"] > 0.8 and math.isfinite(v["zone_needed"])
    rng = np.random.default_rng(2)
    v = verdict(s + 0.3 * rng.standard_normal(T.size))  # noise hides a slow growth
    assert v["status"] == "undecided", v["reason"]
    assert 12.0 < v["zone_needed"] < math.inf
    # and the longer zone it asks for does decide
    t2 = np.arange(0.0, T0 + 1.2 * v["zone_needed"], DT)
    s2 = np.exp(0.004 * t2) * np.sin(W * t2) + 0.3 * rng.standard_normal(t2.size)
    assert sensor_verdict(s2, t2, T0, t2[-1] + DT)["status"] == "divergent"


# --- end to end: a one-DOF oscillator with velocity feedback through a VELO sensor ---------------
OSC = Path(__file__).parent / "decks_iom" / "osc.dat"
M, C = 2.0, 4.0  # osc.dat: mass 2, damping 4; the loop adds GAIN G on the velocity: c_eff = C - G


def _feedback_deck(tmp_path: Path, gain: float) -> Path:
    txt = OSC.read_text().replace("SUM,LOOPF,CANCEL,1.0,SPRING,1.0",
                                  f"SENSOR,V,1,1,VELO\nGAIN,VD,V,{gain}\nSUM,LOOPF,CANCEL,1.0,SPRING,1.0,VD,1.0")
    p = tmp_path / f"fb{gain}.dat"
    p.write_text(txt)
    return p


def _dynresp(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dynresp_py", *args], capture_output=True, text=True)


@pytest.mark.parametrize("gain", [3.6, 4.4])
def test_dynresp_run_finds_the_closed_form_growth_rate(tmp_path: Path, gain: float) -> None:
    """m x'' + (C - G) x' + k x = 0: the envelope grows at sigma = -(C - G) / (2 m) (-0.1 and +0.1 1/s).
    The march's error is second order in DT (BDF2 velocity): the computed sigma at DT/2 must be within
    3x the change from DT to DT/2 (plus 3 standard errors of the fit) of the closed form."""
    exact = -(C - gain) / (2 * M)
    deck = _feedback_deck(tmp_path, gain)
    sig = {}
    for dt in (0.002, 0.001):
        out = tmp_path / f"r{dt}.h5"
        cp = _dynresp("run", str(deck), "-o", str(out), "--set", f"TIMEF.1.DT={dt}")
        assert cp.returncode == 0, cp.stderr
        with h5py.File(out, "r") as f:
            want = "divergent" if exact > 0 else "decaying"
            assert f.attrs["status"] == want, f.attrs["status_reason"]
            assert "sigma" in str(f.attrs["status_reason"])
            e = f["envelope/X"].attrs
            sig[dt] = (float(e["sigma"]), float(e["sigma_err"]))
            assert float(e["frequency"]) == pytest.approx(np.sqrt(400 / M - exact**2) / (2 * np.pi), rel=1e-2)
        assert "sigma" in cp.stdout.splitlines()[2]  # the status line says why
    (s1, _), (s2, se2) = sig[0.002], sig[0.001]
    print(f"closed form sigma {exact:+.4g} 1/s: {s1:+.5g} at DT, {s2:+.5g} +- {se2:.2g} at DT/2")
    assert abs(s2 - exact) < abs(s1 - exact)  # the error falls with DT
    assert abs(s2 - exact) <= 3 * abs(s1 - s2) + 3 * se2


def test_early_stop_marks_the_stop_and_keeps_what_was_marched(tmp_path: Path) -> None:
    """c_eff = -4: sigma = +1 1/s. With TIMEF DIVLIM 100 the march stops once X exceeds 100x its peak
    over the forced part; the samples marched are those of the full run (the march is causal), the
    rest are 0 and marked."""
    deck = _feedback_deck(tmp_path, 8.0)
    full = tmp_path / "full.h5"
    stop = tmp_path / "stop.h5"
    assert _dynresp("run", str(deck), "-o", str(full), "--set", "TIMEF.1.DIVLIM=1e30").returncode == 0
    cp = _dynresp("run", str(deck), "-o", str(stop), "--set", "TIMEF.1.DIVLIM=100")
    assert cp.returncode == 0, cp.stderr
    assert "early stop" in cp.stdout
    with h5py.File(full, "r") as f, h5py.File(stop, "r") as g:
        assert f.attrs["status"] == "divergent" and g.attrs["status"] == "divergent"
        assert "stop_time" not in f.attrs
        n = int(g.attrs["stop_index"])
        t = g["time"][()]
        assert g.attrs["stop_time"] == t[n] and t[n] < 10.0
        x, xf = g["signals/X"][()], f["signals/X"][()]
        assert np.all(np.isfinite(x)) and np.all(x[n:] == 0) and np.all(g["stopped"][()] == (np.arange(t.size) >= n))
        np.testing.assert_allclose(x[:n], xf[:n], rtol=0, atol=1e-12 * np.abs(xf[:n]).max())
        forced = np.abs(xf[t <= 0.3]).max()
        assert np.abs(x[n - 1]) > 100 * forced >= np.abs(x[: n - 1]).max()  # stopped at the first crossing


# --- boundary checks: with a linear element the time-marching boundary is the linear flutter speed --
ROOT = Path(__file__).parent.parent


def _fine_flutter(tmp_path: Path, deck: Path, flfact: str) -> float:
    """The flutter speed of ``deck`` on the airspeed list ``flfact`` (its FLFACT card replaced)."""
    import re

    import dynresp_py as dr

    txt = re.sub(r"INCLUDE\s*'([^']+)'", lambda m: f"INCLUDE '{deck.parent / m.group(1)}'", deck.read_text())
    txt = re.sub(r"^FLFACT.*$", flfact, txt, flags=re.M)
    p = tmp_path / deck.name
    p.write_text(txt)
    v = dr.flutter(p).flutter_speed
    assert v is not None
    return float(v)


def _bisect(tmp_path: Path, deck: Path, low: float, high: float, tol: float, extra: str = "") -> tuple[float, float]:
    from dynresp_py.study import run_study

    y = tmp_path / "b.yaml"
    y.write_text(f"deck: {deck}\n{extra}boundary: {{field: AERO.V, low: {low}, high: {high}, tol: {tol}}}\n"
                 "jobs: 1\noutput: b.h5\n")
    out = run_study(str(y), plot=False)
    (r,) = out.results.values()
    assert r.complete and np.isfinite(r.boundary), r.note
    return r.stable, r.unstable


def test_linear_missile_fin_bracket_holds_the_g_method_flutter_speed(tmp_path: Path) -> None:
    """The `linear` series of decks/missile_fin/study.yaml (80-160 m/s, tol 0.5): its bracket must hold
    the g-method flutter speed of decks/missile_fin/flutter.dat (150.19 m/s)."""
    vf = _fine_flutter(tmp_path, ROOT / "decks" / "missile_fin" / "flutter.dat", "FLFACT,2,149.0,THRU,151.5,51")
    assert vf == pytest.approx(150.19, abs=0.01)
    lo, hi = _bisect(tmp_path, ROOT / "decks" / "missile_fin" / "fin_linear.dat", 80.0, 160.0, 0.5)
    print(f"missile fin linear: bracket {lo:.3f}-{hi:.3f} m/s, g-method {vf:.3f} m/s")
    assert hi - lo <= 0.5 and lo <= vf <= hi


def test_linear_section_bisected_to_2_cm_per_s_holds_the_pk_flutter_speed(tmp_path: Path) -> None:
    """decks/section/section_linear.dat bisected to a 0.02 m/s bracket holds the p-k flutter speed of
    decks/section/flutter.dat (68.18 m/s), found on a 0.005 m/s airspeed grid."""
    vf = _fine_flutter(tmp_path, ROOT / "decks" / "section" / "flutter.dat", "FLFACT,10,67.5,THRU,69.0,301")
    assert vf == pytest.approx(68.18, abs=0.01)
    lo, hi = _bisect(tmp_path, ROOT / "decks" / "section" / "section_linear.dat", 67.0, 69.5, 0.02)
    print(f"section linear: bracket {lo:.4f}-{hi:.4f} m/s, p-k {vf:.4f} m/s")
    assert hi - lo <= 0.02 and lo <= vf <= hi


# --- end to end: a freeplay LCO below the linear flutter speed, against a direct integration ----
def test_freeplay_lco_below_flutter_matches_a_direct_integration(tmp_path: Path) -> None:
    """decks/section/section_freeplay.dat: the section's pitch spring K_alpha with a 1.5 deg total
    freeplay at 55 m/s (0.81 U_F). Inside the gap the section flutters; the response grows and
    saturates on a limit cycle. `dynresp run` must call it ``lco`` and print its amplitude and
    frequency. The reference: the same equations (Theodorsen with Jones' lag states, the freeplay
    moment) integrated by scipy (tests/reference/section.py, LSODA, rtol 1e-10: its amplitude moves
    by 3e-8 relative at rtol 1e-8). The IOM amplitude at DT agrees with it to the march's
    discretization error: within 3x the change from DT to DT/2 (measured 2.7e-4 relative at DT,
    5.1e-5 at DT/2), and the error falls by more than 3x when DT is halved (second order)."""
    import dynresp_py as dr
    from tests.reference import SECTION_DIR, make_section_module
    from tests.reference.section import OneMinusCos, SectionParams, element_from_spec, simulate

    ms = make_section_module()
    c = ms.CASES["freeplay"]
    deck = SECTION_DIR / c["deck"]
    assert c["V"] < ms.U_FLUTTER

    def amplitude(t: np.ndarray, x: np.ndarray) -> float:  # half the peak-to-peak over the zone's last second
        m = (t >= c["toff"] - 1.0) & (t < c["toff"])
        return 0.5 * float(np.ptp(x[m]))

    ref = simulate(c["V"], element_from_spec(ms.element_of("freeplay")),
                   OneMinusCos(c["scale"], ms.PULSE_T1, ms.PULSE_T2), c["twf"] - ms.TW0, ms.DT / 2,
                   toff=c["toff"], kf=ms.derived()["KF"], rtol=1e-10, p=SectionParams(**ms.SECTION))
    a_ref = amplitude(ref.time, ref.alpha)
    assert a_ref > 3 * ms.FREEPLAY_GAP_DEG * np.pi / 180 / 2  # a real LCO, well outside the gap
    zone = (ref.time >= c["toff"] - 4.0) & (ref.time < c["toff"])
    up = np.nonzero((ref.alpha[zone][:-1] < 0) & (ref.alpha[zone][1:] >= 0))[0]
    f_ref = (up.size - 1) / ((up[-1] - up[0]) * ms.DT / 2)  # upward zero crossings over the last 4 s

    out = tmp_path / "fp.h5"
    cp = _dynresp("run", str(deck), "-o", str(out))
    assert cp.returncode == 0, cp.stderr
    assert "LCO" in cp.stdout.splitlines()[2]
    line = next(ln for ln in cp.stdout.splitlines() if ln.strip().startswith("TH "))
    assert "amplitude" in line and "Hz" in line and "lco" in line
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "lco", f.attrs["status_reason"]
        e = f["envelope/TH"].attrs
        assert float(e["frequency"]) == pytest.approx(f_ref, rel=2e-3)  # spectral peak, 0.2 Hz bins
        assert float(e["amplitude"]) == pytest.approx(a_ref, rel=1e-2)  # the envelope over the last eighth
        a1 = amplitude(f["time"][()], f["signals/TH"][()])
    res = dr.run(str(deck), overrides={"TIMEF.1.DT": ms.DT / 2})
    assert res.status == "lco", res.status_reason
    a2 = amplitude(res.time, np.asarray(res.signals["TH"]))
    e1, e2 = abs(a1 - a_ref), abs(a2 - a_ref)
    print(f"freeplay LCO: {np.degrees(a_ref):.5f} deg at {f_ref:.4f} Hz (reference); IOM error "
          f"{e1 / a_ref:.2e} at DT, {e2 / a_ref:.2e} at DT/2")
    assert e2 < e1 / 3
    assert e1 <= 3 * abs(a1 - a2)


def test_a_slowing_decay_is_still_decaying() -> None:
    """A hysteretic decay: fast while the sliders slip, then slower on the aerodynamic damping alone
    (the decay rate falls by a factor 5 half-way); the envelope falls by more than e^-5 over the zone.
    The slowing must not be taken for a saturation onto a limit cycle."""
    t_knee = T0 + 0.5 * (T1 - T0)
    logA = np.where(T < t_knee, -0.8 * (T - T0), -0.8 * (t_knee - T0) - 0.16 * (T - t_knee))
    v = verdict(np.exp(logA) * np.sin(W * T))
    assert v["status"] == "decaying", v["reason"]


def test_suffix_envelopes_are_the_envelopes_of_the_suffixes() -> None:
    """The verdict slices the k-cycle envelope of a zone's suffix from the zone's own (both windowed
    from the zone's end): the same numbers as the envelope of the suffix formed on its own."""
    from dynresp_py.solvers.diagnostics import _envelope, _zone_of

    rng = np.random.default_rng(5)
    t = np.arange(5003) * 1e-3
    x = np.exp(0.3 * t) * np.sin(2 * np.pi * 7.3 * t) + 0.01 * rng.normal(size=t.size)
    z = _zone_of(x, t, 0.0, t[-1] + 1e-3, None)
    assert z is not None
    for t0 in (0.0, 0.37, 1.2345, 2.5, 4.9, 5.1):
        for k in (1, 2, 4, 8):
            keep = z.t >= t0
            want = _envelope(z.x[keep], z.t[keep], k * z.L)
            got = z.suffix_envelope(t0, k)
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
