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

import functools
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import scipy.fft as _sfft
from scipy.special import stdtrit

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
    # one contiguous row per response: numpy reduces a few long rows fast, not a few columns
    hs, hc = lb.h.reshape(N, -1), lb.h_coll.reshape(N, -1)
    mag = np.empty((hs.shape[1] + hc.shape[1], N))
    mag[:hs.shape[1]], mag[hs.shape[1]:] = hs.T, hc.T
    np.abs(mag, out=mag)
    if mag.size == 0 or N < 64:
        return out
    peak = mag.max(axis=1)
    ok = peak > 0
    if not ok.any():
        return out
    # the parts' peaks relative to the whole: max(|h|) / peak is max(|h| / peak) to the last bit
    # (division by a positive number is monotonic under rounding), without dividing every sample
    if not ok.all():
        mag, peak = mag[ok], peak[ok]
    q4 = mag[:, 3 * N // 4:].max(axis=1) / peak  # the anticausal part: the last quarter of the window
    near = mag[:, 15 * N // 16:].max(axis=1) / peak  # just before t = 0-
    far = mag[:, 3 * N // 4:13 * N // 16].max(axis=1) / peak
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


def _t_quantile(dof: float) -> float:
    """The two-sided Student-t quantile of :data:`CONFIDENCE` for ``dof`` degrees of freedom
    (``scipy.special.stdtrit``: the numbers of ``scipy.stats.t.ppf`` without importing scipy.stats,
    which costs seconds in every process)."""
    return float(stdtrit(dof, 0.5 + CONFIDENCE / 2))


def dominant_frequency(s: np.ndarray, dt: float) -> float:
    """The frequency (Hz) of the largest peak of the spectrum of ``s`` (mean and linear trend removed,
    Hann window, zero-padded to at least 8x, parabolic interpolation of the peak); 0 for a signal
    without one.

    The trend is removed in closed form and the padded transform is scipy's real FFT, of the first
    length from 8 n up whose prime factors are small (a zone of a length with a large prime factor
    would otherwise take a slow transform)."""
    n = s.size
    if n < 8:
        return 0.0
    x = _detrend(np.asarray(s, dtype=float))
    if not np.any(x):
        return 0.0
    nf = _sfft.next_fast_len(8 * n, real=True)  # at least 8x padded, of a length with small factors only
    spec = np.abs(_sfft.rfft(x * _hann(n), n=nf))
    k = int(np.argmax(spec[1:]) + 1)
    if k <= 1 or k >= spec.size - 1:
        return k / (nf * dt)
    a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
    d = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    return float((k + d) / (nf * dt))


@functools.lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    """``np.hanning(n)``, kept for the few window lengths of a study (read-only)."""
    w = np.hanning(n)
    w.flags.writeable = False
    return w


def _detrend(s: np.ndarray) -> np.ndarray:
    """``s`` less its least-squares straight line over the sample index (the closed form of a
    first-degree polynomial fit)."""
    n = s.size
    t = np.arange(n, dtype=float) - 0.5 * (n - 1)
    sm = s.mean()
    slope = float(np.dot(t, s - sm)) / float(np.dot(t, t))
    return s - sm - slope * t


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


@dataclass
class _Zone:
    """One signal over the verdict's zone: samples, the dominant frequency, the cycle length L
    (samples) and the one-cycle envelope ``A`` at the window centres ``tw``."""

    t: np.ndarray
    x: np.ndarray
    dt: float
    zone: float
    pk: float
    f: float
    L: int
    A: np.ndarray
    tw: np.ndarray
    amplitude: float
    _env: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def cycles(self) -> float:
        return self.f * self.zone

    def suffix_envelope(self, t0: float, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``_envelope(x[keep], t[keep], k L)`` for ``keep = t >= t0`` (a suffix of the zone): its
        windows are aligned on the zone's end, so they are the last ones of the zone's own k-cycle
        envelope, which is formed once per k (the same numbers, from the same samples)."""
        if k not in self._env:
            self._env[k] = _envelope(self.x, self.t, k * self.L)
        Ak, twk = self._env[k]
        m = (self.t.size - int(np.searchsorted(self.t, t0, side="left"))) // (k * self.L)
        return (Ak[Ak.size - m:], twk[twk.size - m:]) if m > 0 else (np.zeros(0), np.zeros(0))


@dataclass
class _Fit:
    """A growth-rate fit over the span ending with the zone and the status it gives."""

    status: str
    sigma: float
    se: float
    cycles: float
    t_fit: tuple[float, float]
    span: float
    tq: float
    k: int
    note: str = ""
    need: float = math.nan


def _between(time: np.ndarray, t0: float, t1: float) -> slice:
    """The samples with t0 <= time < t1 of an increasing ``time``, as a slice (a view, no mask)."""
    return slice(int(np.searchsorted(time, t0, side="left")), int(np.searchsorted(time, t1, side="left")))


def _zone_of(s: np.ndarray, time: np.ndarray, t_start: float, zone_end: float,
             peak: float | None) -> _Zone | None:
    """The signal over [t_start, zone_end) with its frequency and envelope (None: < 8 samples)."""
    sel = _between(time, t_start, zone_end)
    t = time[sel]
    x = np.asarray(s, dtype=float)[sel]
    if x.size < 8:
        return None
    dt = float(t[1] - t[0])
    zone = float(t[-1] - t[0] + dt)
    pk = float(np.max(np.abs(x))) if peak is None else float(peak)
    f = dominant_frequency(x[x.size // 2:], dt)
    L = int(round(1.0 / (f * dt))) if f > 0 and f * zone >= 4 else max(2, x.size // 32)
    L = max(2, min(L, x.size // 4))
    A, tw = _envelope(x, t, L)
    tail = A[-max(1, A.size // 8):]  # the final amplitude: the last eighth of the zone
    return _Zone(t, x, dt, zone, pk, f, L, A, tw, float(np.mean(tail)) if tail.size else 0.0, {1: (A, tw)})


def _fit_starts(z: _Zone) -> list[float]:
    """Candidate fit starts (fractions of the zone), the latest first: the last quarter, the last
    half, the whole zone and, after a dying transient, the envelope minimum that ends it."""
    fracs = [0.75, 0.5, 0.0]
    m = _transient_end(z)
    if m is not None:
        fracs.append((z.tw[m] - 0.5 * z.L * z.dt - z.t[0]) / z.zone)
    return sorted(set(fracs), reverse=True)


def _transient_end(z: _Zone) -> int | None:
    """The index of the envelope minimum that ends a dying transient (a 1.5x drop before it)."""
    y = np.log(np.maximum(z.A, 1e-300))
    nA = y.size
    if nA < 3:
        return None
    sm = np.convolve(y, np.ones(3) / 3, mode="same")
    m = int(np.argmin(sm[1:-1]) + 1)
    if 0 < m < nA - MIN_WINDOWS and np.max(y[:m]) - sm[m] > math.log(TRANSIENT_DROP):
        return m
    return None


def _best_fit(z: _Zone, t_s: float) -> tuple[float, float, float, float, int] | None:
    """The least uncertain growth-rate fit from ``t_s`` to the end over envelopes of 1..8 cycles:
    (sigma, standard error, Student-t factor, span s, cycles a window k)."""
    best = None
    for k in WINDOW_CYCLES:  # the envelope over k cycles: the least uncertain fit decides
        Ak, twk = z.suffix_envelope(t_s - 1e-12 * z.zone, k)
        if Ak.size < MIN_WINDOWS:
            break
        sig, se, dof = _fit(twk, np.log(np.maximum(Ak, 1e-300)))
        span = float(z.t[-1] + z.dt - (twk[0] - 0.5 * k * z.L * z.dt))
        tq = _t_quantile(dof)
        if best is None or tq * se < best[1] * best[2]:
            best = (sig, se, tq, span, k)
    return best


def _status_of(sig: float, se: float, tq: float, span: float, cyc: float) -> str:
    """The status a fit gives (see :func:`sensor_verdict`)."""
    G, c = sig * span, tq * se * span
    if G - c > 0 and G > G_MATERIAL:
        return "divergent"
    if G + c < 0 and G < -G_MATERIAL:
        return "decaying"
    if abs(G) + c <= G_STEADY and cyc >= MIN_CYCLES_LCO:
        return "lco"
    return "undecided"


def _span_fits(z: _Zone) -> list[_Fit]:
    """The fits over the candidate spans, the latest first, up to the first that decides."""
    fits: list[_Fit] = []
    for fr in _fit_starts(z):
        best = _best_fit(z, z.t[0] + fr * z.zone)
        if best is None:
            continue
        sig, se, tq, span, k = best
        cyc = span * z.f if z.f > 0 else 0.0
        end = float(z.t[-1] + z.dt)
        fits.append(_Fit(_status_of(sig, se, tq, span, cyc), sig, se, cyc, (end - span, end), span, tq, k))
        if fits[-1].status != "undecided":
            break
    return fits


def _bounded(z: _Zone, t0: float, k: int, sgn: float) -> bool:
    """Does the k-cycle log-envelope from ``t0`` on stay within the range it had before its last
    quarter? The mean over the last quarter against the means over every earlier span of a quarter's
    length (sliding): bounded when one of them, after the start (the envelope rose and came back, or
    fell and came back for ``sgn`` < 0), reaches it; or when the fit over the whole span from ``t0``
    is not significant in the same direction (the growth is not consistent)."""
    Ak, twk = z.suffix_envelope(t0, k)
    q = Ak.size // 4
    if q < 1 or Ak.size < MIN_WINDOWS:
        return False
    y = sgn * np.log(np.maximum(Ak, 1e-300))
    run = np.convolve(y[:-q], np.ones(q) / q, mode="valid")
    j = int(np.argmax(run))
    if j >= 1 and run[j] >= y[-q:].mean():
        return True
    sig, se, dof = _fit(twk, y)
    span = float(twk[-1] - twk[0]) + k * z.L * z.dt
    tq = _t_quantile(dof) if dof > 0 else math.inf
    return not (sig * span - tq * se * span > 0)


def _block_means(z: _Zone, t0: float, k: int, nb: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The mean log-envelope (over k cycles) in ``nb`` equal blocks from ``t0`` to the end, and the
    block centres (s); None when a block would hold fewer than 2 envelope windows."""
    Ak, twk = z.suffix_envelope(t0, k)
    if Ak.size < 2 * nb:
        return None
    y = np.log(np.maximum(Ak, 1e-300))
    parts = np.array_split(np.arange(y.size), nb)
    return np.array([y[p].mean() for p in parts]), np.array([twk[p].mean() for p in parts])


def _saturation(z: _Zone, fit: _Fit) -> _Fit:
    """A growing (decaying) verdict checked over the whole zone after any dying transient: a bounded
    envelope (see :func:`_bounded`: quasi-periodic, the growth not consistent over the zone) or a
    saturating one (the growth rate over the second half significantly below that over the first half,
    by more than half) is no divergence (decay): ``lco`` when the zone's second half is steady (its
    quarters' mean log-envelopes within +-5 %, at least 8 cycles), ``undecided`` otherwise."""
    if fit.status not in ("divergent", "decaying"):
        return fit
    m = _transient_end(z)
    t0 = float(z.tw[m] - 0.5 * z.L * z.dt) if m is not None else float(z.t[0])
    sgn = 1.0 if fit.status == "divergent" else -1.0
    bounded = _bounded(z, t0, fit.k, sgn)
    mid = 0.5 * (t0 + float(z.t[-1]))
    first, second = _best_fit_between(z, t0, mid, fit.k), _best_fit_between(z, mid, None, fit.k)
    saturating = False
    s1 = s2 = 0.0
    if first is not None and second is not None:
        (s1, e1, q1), (s2, e2, q2) = first, second
        drop = sgn * (s1 - s2)
        saturating = sgn * s1 > 0 and drop > max(q1, q2) * math.hypot(e1, e2) and sgn * s2 < 0.5 * sgn * s1
    if not (bounded or saturating):
        return fit
    if sgn < 0 and second is not None and _falls_on(z, t0, fit.k, second, float(z.t[-1]) - mid):
        return fit  # a slowing decay that still falls, by more than half over the zone, is a decay
    what = "bounded (the last quarter within the earlier range)" if bounded else "saturating"
    late = _block_means(z, mid, fit.k, 4)
    cyc = (float(z.t[-1]) + z.dt - mid) * z.f
    steady = late is not None and float(np.ptp(late[0])) <= 2 * G_STEADY and cyc >= MIN_CYCLES_LCO
    if steady:
        return _replace(fit, "lco", f"{what}, the second half steady")
    need = 2.0 * z.zone
    if saturating and first is not None and second is not None and s1 != s2:
        # the growth rate falls linearly from s1 (first half's centre) to s2: it reaches 0 ...
        t1, t2 = 0.5 * (t0 + mid), 0.5 * (mid + float(z.t[-1]))
        t_zero = t2 + s2 * (t2 - t1) / (s1 - s2)
        need = max(need, float(t_zero - z.t[0]) + max(MIN_CYCLES_LCO / z.f if z.f > 0 else 0.0, 0.5 * z.zone))
    out = _replace(fit, "undecided", f"{what}, the second half not yet steady")
    out.need = need
    return out



def _falls_on(z: _Zone, t0: float, k: int, second: tuple[float, float, float], span2: float) -> bool:
    """Is a decay that slows down still a decay? Its second half falls significantly (the upper
    confidence bound of sigma below 0, materially over that half) and its last quarter's mean
    envelope lies below half the first quarter's (a modulated LCO stays within its range)."""
    s2, e2, q2 = second
    if (s2 + q2 * e2) * span2 >= -G_MATERIAL:
        return False
    means = _block_means(z, t0, k, 4)
    return means is not None and float(means[0][-1] - means[0][0]) < -math.log(2.0)

def _replace(fit: _Fit, status: str, note: str) -> _Fit:
    return _Fit(status, fit.sigma, fit.se, fit.cycles, fit.t_fit, fit.span, fit.tq, fit.k, note)


def _best_fit_between(z: _Zone, a: float, b: float | None, k: int) -> tuple[float, float, float] | None:
    """Growth rate, standard error and Student-t factor of the k-cycle log-envelope over [a, b)."""
    if b is None:  # a suffix of the zone
        Ak, twk = z.suffix_envelope(a, k)
        if Ak.size < MIN_WINDOWS:
            Ak, twk = z.suffix_envelope(a, 1)
    else:
        keep = (z.t >= a) & (z.t < b)
        Ak, twk = _envelope(z.x[keep], z.t[keep], k * z.L)
        if Ak.size < MIN_WINDOWS:
            Ak, twk = _envelope(z.x[keep], z.t[keep], z.L)
    if Ak.size < MIN_WINDOWS:
        return None
    sig, se, dof = _fit(twk, np.log(np.maximum(Ak, 1e-300)))
    return sig, se, _t_quantile(dof)


def _zone_needed(z: _Zone, fit: _Fit) -> float:
    """The zone length (s) that would decide an undecided fit: the span over which the confidence
    interval shrinks below the growth (se falls as span^-3/2) or 8 cycles fit, scaled to the zone."""
    if math.isfinite(fit.need):
        return fit.need
    sig, se, span = fit.sigma, fit.se, fit.span
    if sig != 0 and math.isfinite(se):
        tneed = span * max((fit.tq * se / abs(sig)) ** (2 / 3), G_MATERIAL / max(abs(sig) * span, 1e-300), 1.0)
    else:
        tneed = math.inf
    if fit.cycles < MIN_CYCLES_LCO and z.f > 0:
        tneed = min(tneed, max(span, MIN_CYCLES_LCO / z.f))
    return float(tneed / (span / z.zone)) if math.isfinite(tneed) else math.inf


def _empty_verdict() -> dict[str, Any]:
    return {"status": "undecided", "sigma": math.nan, "sigma_err": math.nan, "cycles": 0.0,
            "t_fit": (math.nan, math.nan), "amplitude": 0.0, "frequency": 0.0,
            "zone_needed": math.nan, "reason": ""}


def _short_verdicts(out: dict[str, Any], z: _Zone | None, time: np.ndarray) -> bool:
    """The verdicts that need no fit: too few samples, at rest. True when ``out`` is final."""
    if z is None:
        out["reason"] = "the zone after the forces holds fewer than 8 samples"
        out["zone_needed"] = 16 * float(time[1] - time[0]) if time.size > 1 else math.nan
        return True
    out.update(frequency=z.f, amplitude=z.amplitude)
    if z.pk == 0 or z.amplitude <= REST * z.pk:
        out.update(status="decaying", cycles=z.cycles, t_fit=(float(z.t[0]), float(z.t[-1])),
                   reason=f"at rest (final amplitude {z.amplitude:.3g} <= {REST:g} x peak {z.pk:.3g})")
        return True
    return False


def sensor_verdict(s: np.ndarray, time: np.ndarray, t_start: float, zone_end: float,
                   peak: float | None = None) -> dict[str, Any]:
    """The verdict on one signal over the zone [t_start, zone_end) (the forces have ended).

    The envelope is half the peak-to-peak over consecutive cycles of the dominant frequency (or over
    2, 4, 8 cycles, which ride over beats); a straight line fitted to its logarithm gives the growth
    rate sigma (1/s, > 0 growing) and its standard error. The fit is made over the last quarter, the
    last half, the whole zone and, after a dying transient (an envelope minimum with a 1.5x drop before
    it), from that minimum on; the latest span that decides gives the status:

    * ``divergent``: sigma > 0 at the 99.5 % level (Student t) and the amplitude grows by more than
      0.2 % over the span; ``decaying``: the same for sigma < 0, or the final amplitude below 1e-3 of
      ``peak`` (default: the peak |s| over the zone) - at rest, also on a shifted rest position;
    * ``lco``: the confidence interval of sigma * span within +-5 % over at least 8 cycles;
    * ``undecided``: none of these; ``zone_needed`` (s) is the zone length that would decide.

    A growing or decaying fit is then checked over the whole zone after any dying transient (see
    :func:`_saturation`): an envelope that stays within the range it had before (quasi-periodic) or
    whose growth rate falls by more than half, significantly, from the zone's first half to its second
    (saturating) is ``lco`` when the second half is steady, else ``undecided``.

    Returns a dict: status, sigma, sigma_err, cycles, t_fit (start, end), amplitude (mean envelope
    over the last eighth of the zone), frequency (Hz, over the second half of the zone), zone_needed
    (s, NaN unless undecided), reason (one line of text).
    """
    out = _empty_verdict()
    z = _zone_of(s, time, t_start, zone_end, peak)
    if _short_verdicts(out, z, time):
        return out
    assert z is not None
    fits = _span_fits(z)
    if not fits:
        need = max(2 * MIN_WINDOWS * z.L * z.dt, 2 * MIN_CYCLES_LCO / z.f if z.f > 0 else 0.0)
        out.update(zone_needed=float(need), cycles=z.cycles,
                   reason=f"too few cycles in the zone ({z.cycles:.3g} at {z.f:.4g} Hz): a zone of "
                          f"{need:.3g} s would decide")
        return out
    fit = fits[-1] if fits[-1].status != "undecided" else max(fits, key=lambda q: q.span)
    fit = _saturation(z, fit)
    out.update(status=fit.status, sigma=fit.sigma, sigma_err=fit.se, cycles=fit.cycles, t_fit=fit.t_fit)
    beat = f", envelope over {fit.k} cycles" if fit.k > 1 else ""
    text = (f"sigma {fit.sigma:+.4g} +- {fit.se:.2g} 1/s over {fit.t_fit[0]:.4g}-{fit.t_fit[1]:.4g} s "
            f"({fit.cycles:.3g} cycles at {z.f:.4g} Hz{beat}), amplitude {z.amplitude:.4g}")
    if fit.note:
        text += f"; {fit.note}"
    if fit.status == "undecided":
        out["zone_needed"] = need = _zone_needed(z, fit)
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
    sel = _between(time, t_a, zone_end)
    if sel.stop - sel.start < 8:
        t_a = time[0]
        sel = _between(time, t_a, zone_end)
    zone = _between(time, -np.inf, zone_end)
    per: dict[str, dict[str, Any]] = {}
    best = "decaying"
    texts = []
    for name in names:
        sig = signals[name]
        peak = float(np.max(np.abs(sig[zone]))) if zone.stop > 0 else 0.0
        v = sensor_verdict(sig, time, t_a, zone_end, peak)
        tail = sig[sel][-max(1, (sel.stop - sel.start) // 8):]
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
