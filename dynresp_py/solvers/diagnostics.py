"""Checks that protect the user from IOM results that cannot be trusted.

* ``core_stability``: the IOM's impulse responses are meaningful only when the linear
  core (structure + aero + fictitious springs, without the loop) is stable at the run's
  airspeed. An unstable core shows in the IFFT impulse responses as an anticausal part
  (a response at "negative" times, at the end of the window); when it is not clean, the
  core's roots at the run's airspeed are found by p-k and the message names the unstable one.
* ``run_diagnostics``: ``closure_residual`` (marched vs rebuilt sensor signals, relative
  to their peak), ``tail_ratio`` (peak in the last 5 % of the window relative to the
  overall peak), and warnings (window too short, unconverged steps).
* ``classify`` / ``sensor_verdict``: ``decaying`` / ``lco`` / ``divergent`` / ``undecided`` from
  the growth rate of the envelope of each sensor signal over the simulation zone (after the
  forces end, before the first SWITCH), with its uncertainty; per sensor also the final envelope
  amplitude and the dominant frequency.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy import stats as _stats

TAIL_WARN = 0.02


@dataclass
class CoreVerdict:
    """The verdict of :func:`core_stability` on the linear core at the run's airspeed.

    ``acausal_ratio``: the largest anticausal response (last quarter of the window) relative to the
    causal peak; ``growth``: how much it grows towards t = 0- (near / far part of that quarter);
    ``pk_checked``: p-k was run to decide; ``structure_flutters``: with the loop's DOFs held fixed the
    structure still flutters (no fictitious spring helps); ``message``: why it is unstable.
    """

    unstable: bool = False
    message: str = ""
    acausal_ratio: float = 0.0
    growth: float = 0.0
    pk_checked: bool = False
    structure_flutters: bool = False


@dataclass
class RunDiagnostics:
    """The figures of one run (HDF5 ``/diagnostics`` attributes, in this order) and its warnings.

    ``closure_residual``, ``tail_ratio``, ``acausal_ratio``: dimensionless, relative to the peak;
    ``k_needed``: the fictitious spring the loop needs (the block's units); ``stop_index`` the sample
    of an early stop (-1: none) at ``stop_time`` s; ``wall_time`` s. ``warnings`` are the run's
    (they go to ``Result.warnings``, not to the attributes).
    """

    closure_residual: float
    tail_ratio: float
    acausal_ratio: float
    max_loop_iterations: int
    unconverged_steps: int
    k_needed: float
    warnings: list[str] = field(default_factory=list)
    status_reasoning: str = ""
    stop_index: int = -1
    stop_time: float = math.nan
    wall_time: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The attributes (``Result.diagnostics``): every figure except the warnings, in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "warnings"}


def core_stability(model: Any, lb: Any) -> CoreVerdict:
    """Is the linear core stable at the run's airspeed? Returns flags, figures and a message.

    The IFFT of an unstable block's response is anticausal (a response at "negative" times, at the
    end of the window, of the order of the causal peak). The check looks at the sensors'
    displacement responses and at the collocated responses of every actuator and force direction
    (any mode the run excites shows there). A clean result (anticausal part below 1 % of the peak)
    is stable; otherwise the p-k method at the run's airspeed decides and names the root, and
    without aerodynamics (no p-k) a growing anticausal part decides.
    """
    out = CoreVerdict()
    N = lb.h.shape[0]
    mag = np.concatenate([np.abs(lb.h).reshape(N, -1), np.abs(lb.h_coll).reshape(N, -1)], axis=1)
    if mag.size == 0 or N < 64:
        return out
    peak = mag.max(axis=0)
    ok = peak > 0
    if not ok.any():
        return out
    mag = mag[:, ok] / peak[ok]
    q4 = mag[3 * N // 4:].max(axis=0)  # the anticausal part: the last quarter of the window
    near = mag[15 * N // 16:].max(axis=0)  # just before t = 0-
    far = mag[3 * N // 4:13 * N // 16].max(axis=0)
    ratio = float(q4.max())
    growth = float(np.max(near / np.maximum(far, 1e-300)))
    out.acausal_ratio = ratio
    out.growth = growth
    if ratio <= 0.01:
        return out
    pk = _pk_roots(model)
    unstable_root = None
    if pk is not None:
        out.pk_checked = True
        unstable_root = max(pk, key=lambda root: root[2], default=None)  # the fastest-growing root
    if unstable_root is not None:
        f_hz, gdamp, sigma = unstable_root
        what = (f"by p-k, a root at {f_hz:.4g} Hz has damping g = {gdamp:+.4g} (growth rate {sigma:.4g} 1/s)"
                if f_hz > 0 else f"by p-k, a zero-frequency root grows at {sigma:.4g} 1/s (static divergence)")
    elif pk is None and ratio > 0.05 and growth > 1.5:
        what = f"its impulse response has a growing anticausal part ({ratio:.2g} of its peak)"
    else:
        return out
    out.unstable = True
    clamped = _clamped_pk_roots(model) if pk is not None else None
    if clamped:
        f_hz, gdamp, sigma = max(clamped, key=lambda root: root[2])
        out.structure_flutters = True
        out.message = (
            f"the linear core is unstable at V = {model.velocity:g}: {what}. The structure itself flutters "
            f"at this airspeed: with the loop's actuator DOFs held fixed (an infinitely stiff fictitious "
            f"spring) p-k still finds a root at {f_hz:.4g} Hz with g = {gdamp:+.4g} (growth rate "
            f"{sigma:.4g} 1/s), so no fictitious spring can make the core stable: the airspeed is above "
            "the linear flutter speed of the rest of the structure (check it with dynresp flutter). Lower "
            "the airspeed (for a study, its boundary's high end) or change the structure")
        return out
    out.message = (
        f"the linear core is unstable at V = {model.velocity:g}: {what}. The IOM needs a stable linear "
        "block: add (or stiffen) a fictitious spring with CELAS2 on the nonlinear DOF, cancel it with a "
        "GAIN +K on that DOF's sensor in the loop, and SWITCH the loop off at the end of the simulation "
        "zone so the stiffened core decays")
    return out


class _ProjectedAero:
    """Q(ik) of an aerodynamic model in reduced coordinates xi = T eta: T^T Q T."""

    def __init__(self, aero: Any, T: np.ndarray) -> None:
        self._aero, self._T = aero, T
        self.n = T.shape[1]
        self.k_max = getattr(aero, "k_max", None)

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        q = self._aero.q_matrix(k)
        return np.einsum("ia,kij,jb->kab", self._T, q, self._T)


def _clamped_pk_roots(model: Any) -> list[tuple[float, float, float]] | None:
    """The growing p-k roots of the core with every actuator DOF held fixed (the limit of an
    infinitely stiff fictitious spring): the modal coordinates restricted to the null space of
    the actuator rows. Empty when that structure is stable; None when it cannot be checked."""
    rows = [a.column for a in getattr(model.graph, "actuators", [])]
    if not rows or model.aero is None:
        return None
    from .flutter import flutter_analysis

    R = np.atleast_2d(np.array(rows, dtype=float))
    _, sv, vt = np.linalg.svd(R)
    rank = int(np.sum(sv > 1e-12 * sv.max())) if sv.size else 0
    T = vt[rank:].T
    if T.shape[1] == 0:
        return []
    st = model.structure
    M, K, C = (T.T @ X @ T for X in (st.GM, st.GK, st.GC))
    try:
        fl = flutter_analysis((M, K, C), _ProjectedAero(model.aero, T), model.refc, model.density,
                              [model.velocity], method="PK")
    except Exception:  # noqa: BLE001 - advisory only: the plain advice stands
        return None
    p = np.asarray(fl.eigenvalue)[0]
    ok = np.asarray(fl.converged)[0].astype(bool)
    g = np.asarray(fl.damping)[0]
    f = np.asarray(fl.frequency)[0]
    scale = 1e-7 * max(1.0, float(np.max(np.abs(p[ok])))) if ok.any() else 1e-7
    return [(float(f[i]), float(g[i]), float(p[i].real)) for i in range(p.size) if ok[i] and p[i].real > scale]


def _pk_roots(model: Any) -> list[tuple[float, float, float]] | None:
    """(frequency Hz, damping g, growth rate Re p 1/s) of the linear core's roots at the run's airspeed,
    by the p-k method (the core: structure, aerodynamics and fictitious springs, without the loop)."""
    if model.aero is None or model.velocity <= 0 or model.density <= 0:
        return None
    from .flutter import flutter_analysis

    st = model.structure
    try:
        fl = flutter_analysis((st.GM, st.GK, st.GC), model.aero, model.refc, model.density, [model.velocity],
                              method="PK")
    except Exception:  # noqa: BLE001 - advisory: the impulse-response check below always stands
        return None
    p = np.asarray(fl.eigenvalue)[0]
    ok = np.asarray(fl.converged)[0].astype(bool)
    g = np.asarray(fl.damping)[0]
    f = np.asarray(fl.frequency)[0]
    # a root grows when Re p > 0 (tolerance: round-off relative to |p| and the structure's scale)
    scale = 1e-7 * max(1.0, float(np.max(np.abs(p[ok])))) if ok.any() else 1e-7
    return [(float(f[i]), float(g[i]), float(p[i].real)) for i in range(p.size) if ok[i] and p[i].real > scale]


def run_diagnostics(model: Any, lb: Any, sigs: np.ndarray, prog: Any, y_reb: np.ndarray, xi: np.ndarray,
                    stats: dict[str, int], core: CoreVerdict, stop: int = -1) -> RunDiagnostics:
    """closure_residual, tail_ratio (both dimensionless, relative to the peak) and the run's warnings.

    ``sigs`` (N, S) the marched signals (columns in ``prog.names`` order), ``y_reb`` (N, ns) the sensor
    signals rebuilt from the final frequency-domain solution, ``xi`` (N, n) the modal response (the
    tail ratio's channels when the deck has no sensor), ``stats`` the march's iteration counts and
    ``core`` the verdict of :func:`core_stability`. After an early stop at sample ``stop`` (>= 0) both
    figures are taken over the samples marched (0 .. stop - 1) and the window warnings are not given.
    """
    g = model.graph
    if stop >= 0:
        sigs, y_reb, xi = sigs[:stop], y_reb[:stop], xi[:stop]
    warnings: list[str] = []
    closure = 0.0
    for k, s in enumerate(g.sensors):
        marched = sigs[:, prog.names.index(s.name)]
        pk = np.max(np.abs(marched))
        if pk > 0:
            closure = max(closure, float(np.max(np.abs(marched - y_reb[:, k])) / pk))
    chans = y_reb if y_reb.shape[1] else xi
    N = chans.shape[0]
    tail_n = max(1, int(round(0.05 * N)))
    tail = 0.0
    for j in range(chans.shape[1]):
        pk = np.max(np.abs(chans[:, j]))
        if pk > 0:
            tail = max(tail, float(np.max(np.abs(chans[N - tail_n:, j])) / pk))
    if tail > TAIL_WARN and stop < 0:
        warnings.append(f"the response has not decayed by the end of the window (tail_ratio {tail:.3g} > "
                        f"{TAIL_WARN}): lengthen TIMEF TWF, or stiffen the fictitious spring for the decay zone "
                        "after the SWITCH; the FFT wraps what has not decayed around to the start")
    if closure > 1e-2 and stop < 0:
        warnings.append(f"closure residual {closure:.3g}: the marched loop and the frequency-domain rebuild "
                        "disagree (window too short, or an acausal linear block)")
    if stats.get("unconverged_steps", 0):
        warnings.append(f"{stats['unconverged_steps']} steps did not converge in the loop iterations")
    if core.acausal_ratio > 0.05 and not core.unstable:
        warnings.append(f"the loop's impulse response has not decayed within the window "
                        f"({core.acausal_ratio:.2g} of its peak in the last quarter): lengthen the window")
    return RunDiagnostics(closure_residual=closure, tail_ratio=tail, acausal_ratio=float(core.acausal_ratio),
                          max_loop_iterations=int(stats.get("max_iterations", 0)),
                          unconverged_steps=int(stats.get("unconverged_steps", 0)),
                          k_needed=float(lb.k_needed), warnings=warnings)


# --- the verdict: growth rate of the envelope -------------------------------------------------
# The thresholds (dimensionless; G = sigma * T_fit is the change of log(amplitude) over the fitted
# span T_fit) and why:
CONFIDENCE = 0.995  # two-sided Student-t level of the sigma test (3 standard errors for many cycles)
G_MATERIAL = 0.002  # a significant growth must also change the amplitude by > 0.2 % over the fit:
#                     the per-cycle amplitude of a sampled sine is exact to (pi f DT)^2 / 2 (< 5e-4
#                     for 20 samples a cycle), so a smaller drift is within what the sampling gives
G_STEADY = 0.05  # an LCO: the confidence interval of G lies within +-5 % (a steady envelope)
MIN_WINDOWS = 6  # fewer envelope samples in a fit cannot give a growth rate and its uncertainty
MIN_CYCLES_LCO = 8  # "steady over many cycles"
WINDOW_CYCLES = (1, 2, 4, 8)  # envelope windows of 1..8 cycles: the longer ones ride over beats
REST = 1e-3  # a final amplitude below 1e-3 of the peak over the zone (forced part included) is at rest
TRANSIENT_DROP = 1.5  # an envelope minimum with a 1.5x drop before it ends a dying transient
STATUS_RANK = {"decaying": 0, "lco": 1, "undecided": 2, "divergent": 3}


def dominant_frequency(s: np.ndarray, dt: float) -> float:
    """The frequency (Hz) of the largest peak of the spectrum of ``s`` (mean and linear trend removed,
    Hann window, zero-padded 8x, parabolic interpolation of the peak); 0 for a signal without one."""
    n = s.size
    if n < 8:
        return 0.0
    t = np.arange(n)
    x = s - np.polyval(np.polyfit(t, s, 1), t)
    if not np.any(x):
        return 0.0
    nf = 8 * n
    spec = np.abs(np.fft.rfft(x * np.hanning(n), n=nf))
    k = int(np.argmax(spec[1:]) + 1)
    if k <= 1 or k >= spec.size - 1:
        return k / (nf * dt)
    a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
    d = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return float((k + d) / (nf * dt))


def _envelope(s: np.ndarray, t: np.ndarray, L: int) -> tuple[np.ndarray, np.ndarray]:
    """Half the peak-to-peak of ``s`` over consecutive windows of L samples (one cycle), at the window
    centres: an envelope that a shifted rest position (hysteresis) does not bias."""
    m = s.size // L
    if m == 0:
        return np.zeros(0), np.zeros(0)
    st = s[s.size - m * L:].reshape(m, L)  # aligned on the end of the zone (the part that decides)
    tt = t[s.size - m * L:].reshape(m, L)
    return 0.5 * (st.max(axis=1) - st.min(axis=1)), tt.mean(axis=1)


def _fit(tw: np.ndarray, y: np.ndarray) -> tuple[float, float, int]:
    """Least-squares growth rate of log-envelope ``y`` over ``tw``: (sigma 1/s, its standard error,
    degrees of freedom)."""
    if tw.size < 3:
        return 0.0, math.inf, 0
    tc = tw - tw.mean()
    sxx = float(tc @ tc)
    sig = float(tc @ (y - y.mean())) / sxx
    r = y - y.mean() - sig * tc
    dof = tw.size - 2
    return sig, math.sqrt(float(r @ r) / dof / sxx), dof


def sensor_verdict(s: np.ndarray, time: np.ndarray, t_start: float, zone_end: float,
                   peak: float | None = None) -> dict[str, Any]:
    """The verdict on one signal over the zone [t_start, zone_end) (the forces have ended).

    The envelope is half the peak-to-peak over consecutive cycles of the dominant frequency; a
    straight line fitted to its logarithm gives the growth rate sigma (1/s, > 0 growing) and its
    standard error (with a sinusoid at the beat frequency and its harmonic in the regression when two
    modes beat, and then only over spans of at least two beat periods). The fit is made over the last
    quarter, the last half and, after a dying transient (an envelope minimum with a 1.5x drop before
    it), from that minimum on; the latest span that decides gives the status:

    * ``divergent``: sigma > 0 at the 99.5 % level (Student t) and the amplitude grows by more than
      0.2 % over the span; ``decaying``: the same for sigma < 0, or the final amplitude below 1e-3 of
      ``peak`` (default: the peak |s| over the zone) - at rest, also on a shifted rest position;
    * ``lco``: the confidence interval of sigma * span within +-1 % over at least 8 cycles;
    * ``undecided``: none of these; ``zone_needed`` (s) is the zone length that would decide.

    Returns a dict: status, sigma, sigma_err, cycles, t_fit (start, end), amplitude (mean envelope
    over the last fit's final quarter, >= 1 cycle), frequency (Hz, over the end of the zone),
    zone_needed (s, NaN unless undecided), reason (one line of text).
    """
    sel = (time >= t_start) & (time < zone_end)
    t = time[sel]
    x = np.asarray(s, dtype=float)[sel]
    out: dict[str, Any] = {"status": "undecided", "sigma": math.nan, "sigma_err": math.nan, "cycles": 0.0,
                           "t_fit": (math.nan, math.nan), "amplitude": 0.0, "frequency": 0.0,
                           "zone_needed": math.nan, "reason": ""}
    if x.size < 8:
        out["reason"] = "the zone after the forces holds fewer than 8 samples"
        out["zone_needed"] = 16 * float(time[1] - time[0]) if time.size > 1 else math.nan
        return out
    dt = float(t[1] - t[0])
    zone = float(t[-1] - t[0] + dt)
    pk = float(np.max(np.abs(x))) if peak is None else float(peak)
    half = x[x.size // 2:]
    f = dominant_frequency(half, dt)
    out["frequency"] = f
    cycles_zone = f * zone
    L = int(round(1.0 / (f * dt))) if f > 0 and cycles_zone >= 4 else max(2, x.size // 32)
    L = max(2, min(L, x.size // 4))
    A, tw = _envelope(x, t, L)
    tail = A[-max(1, A.size // 8):]  # the final amplitude: the last eighth of the zone
    out["amplitude"] = float(np.mean(tail)) if tail.size else 0.0
    if pk == 0 or out["amplitude"] <= REST * pk:
        out.update(status="decaying", sigma=math.nan, cycles=cycles_zone, t_fit=(float(t[0]), float(t[-1])),
                   zone_needed=math.nan,
                   reason=f"at rest (final amplitude {out['amplitude']:.3g} <= {REST:g} x peak {pk:.3g})")
        return out
    y = np.log(np.maximum(A, 1e-300))
    nA = A.size
    fracs = [0.75, 0.5, 0.0]  # candidate fit starts (fractions of the zone), the latest first
    sm = np.convolve(y, np.ones(3) / 3, mode="same") if nA >= 3 else y
    m = int(np.argmin(sm[1:-1]) + 1) if nA >= 3 else 0
    if 0 < m < nA - MIN_WINDOWS and np.max(y[:m]) - sm[m] > math.log(TRANSIENT_DROP):
        fracs.append((tw[m] - 0.5 * L * dt - t[0]) / zone)  # after a dying transient
    fracs = sorted(set(fracs), reverse=True)
    fits = []
    for fr in fracs:
        t_s = t[0] + fr * zone
        best = None
        for k in WINDOW_CYCLES:  # the envelope over k cycles: the least uncertain fit decides
            Ak, twk = _envelope(x[t >= t_s - 1e-12 * zone], t[t >= t_s - 1e-12 * zone], k * L)
            if Ak.size < MIN_WINDOWS:
                break
            sig, se, dof = _fit(twk, np.log(np.maximum(Ak, 1e-300)))
            span = float(t[-1] + dt - (twk[0] - 0.5 * k * L * dt))
            tq = float(_stats.t.ppf(0.5 + CONFIDENCE / 2, dof))
            if best is None or tq * se < best[5] * best[2]:
                best = (sig, se, tq, span, k, tq)
        if best is None:
            continue
        sig, se, tq, span, k, _ = best
        cyc = span * f if f > 0 else 0.0
        G, c = sig * span, tq * se * span
        if G - c > 0 and G > G_MATERIAL:
            st = "divergent"
        elif G + c < 0 and G < -G_MATERIAL:
            st = "decaying"
        elif abs(G) + c <= G_STEADY and cyc >= MIN_CYCLES_LCO:
            st = "lco"
        else:
            st = "undecided"
        fits.append((st, sig, se, cyc, (float(t[-1] + dt - span), float(t[-1] + dt)), span, tq, k))
        if st != "undecided":
            break
    if not fits:
        need = max(2 * MIN_WINDOWS * L * dt, 2 * MIN_CYCLES_LCO / f if f > 0 else 0.0)
        out.update(zone_needed=float(need), cycles=cycles_zone,
                   reason=f"too few cycles in the zone ({cycles_zone:.3g} at {f:.4g} Hz): a zone of "
                          f"{need:.3g} s would decide")
        return out
    st, sig, se, cyc, tf, span, tq, k = fits[-1] if fits[-1][0] != "undecided" else max(fits, key=lambda q: q[5])
    out.update(status=st, sigma=sig, sigma_err=se, cycles=cyc, t_fit=tf)
    beat = f", envelope over {k} cycles" if k > 1 else ""
    text = (f"sigma {sig:+.4g} +- {se:.2g} 1/s over {tf[0]:.4g}-{tf[1]:.4g} s ({cyc:.3g} cycles at {f:.4g} Hz"
            f"{beat}), amplitude {out['amplitude']:.4g}")
    if st == "undecided":
        frac = span / zone
        if sig != 0 and math.isfinite(se):
            tneed = span * max((tq * se / abs(sig)) ** (2 / 3), G_MATERIAL / max(abs(sig) * span, 1e-300), 1.0)
        else:
            tneed = math.inf
        if cyc < MIN_CYCLES_LCO and f > 0:
            tneed = min(tneed, max(span, MIN_CYCLES_LCO / f))
        need = float(tneed / frac) if math.isfinite(tneed) else math.inf
        out["zone_needed"] = need
        text += f"; undecided: a zone of {need:.3g} s would decide"
    out["reason"] = text
    return out


def verdicts(model: Any, signals: dict[str, np.ndarray], time: np.ndarray,
             zone_end: float) -> tuple[str, dict[str, dict[str, Any]], str]:
    """The run's status from every sensor's :func:`sensor_verdict`, the per-sensor verdicts and the
    one-line reasoning. The zone starts when the external forces end (the whole zone when they end
    after it). The run's status is the worst sensor's: divergent > undecided > lco > decaying (one
    growing sensor makes the run divergent; an undecided sensor cannot be called stable)."""
    names = [s.name for s in model.graph.sensors] or list(signals)[:1]
    t_force = max((f.t_end for f in model.forces), default=time[0])
    t_a = t_force if t_force < zone_end else time[0]
    if int(np.sum((time >= t_a) & (time < zone_end))) < 8:
        t_a = time[0]
    zone = time < zone_end
    per: dict[str, dict[str, Any]] = {}
    best = "decaying"
    texts = []
    for name in names:
        sig = signals[name]
        peak = float(np.max(np.abs(sig[zone]))) if zone.any() else 0.0
        v = sensor_verdict(sig, time, t_a, zone_end, peak)
        sel = (time >= t_a) & (time < zone_end)
        tail = sig[sel][-max(1, int(sel.sum()) // 8):]
        rest = float(np.mean(tail)) if tail.size else 0.0
        text = f"{name}: {v['status']}, {v['reason']}"
        if v["status"] == "decaying" and abs(rest) > 0.01 * peak:
            # hysteresis leaves the structure at rest off its starting position (paper section 3.4)
            text += f", at rest at {rest:.4g} (shifted from 0 by {100 * abs(rest) / peak:.3g} % of the peak)"
        v["rest"] = rest
        per[name] = v
        texts.append(text)
        if STATUS_RANK[v["status"]] > STATUS_RANK[best]:
            best = v["status"]
    return best, per, "; ".join(texts) if texts else "no sensor signal"


def classify(model: Any, signals: dict[str, np.ndarray], time: np.ndarray,
             zone_end: float) -> tuple[str, str]:
    """The run's status and its reasoning (see :func:`verdicts`)."""
    st, _, text = verdicts(model, signals, time, zone_end)
    return st, text
