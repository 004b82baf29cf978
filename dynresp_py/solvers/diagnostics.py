"""Checks that protect the user from IOM results that cannot be trusted.

* ``core_stability``: the IOM's impulse responses are meaningful only when the linear
  core (structure + aero + fictitious springs, without the loop) is stable at the run's
  airspeed. An unstable core shows in the IFFT impulse responses as an anticausal part
  (a response at "negative" times, at the end of the window); when it is not clean, the
  core's roots at the run's airspeed are found by p-k and the message names the unstable one.
* ``run_diagnostics``: ``closure_residual`` (marched vs rebuilt sensor signals, relative
  to their peak), ``tail_ratio`` (peak in the last 5 % of the window relative to the
  overall peak), and warnings (window too short, unconverged steps).
* ``classify``: ``decaying`` / ``lco`` / ``divergent`` from the envelope of the sensor
  signals over the simulation zone (before the first SWITCH), with the reasoning.
"""

from __future__ import annotations

from typing import Any

import numpy as np

TAIL_WARN = 0.02


def core_stability(model: Any, lb: Any) -> dict[str, Any]:
    """Is the linear core stable at the run's airspeed? Returns flags, figures and a message.

    The IFFT of an unstable block's response is anticausal (a response at "negative" times, at the
    end of the window, of the order of the causal peak). The check looks at the sensors'
    displacement responses and at the collocated responses of every actuator and force direction
    (any mode the run excites shows there). A clean result (anticausal part below 1 % of the peak)
    is stable; otherwise the p-k method at the run's airspeed decides and names the root, and
    without aerodynamics (no p-k) a growing anticausal part decides.
    """
    out: dict[str, Any] = {"unstable": False, "message": "", "acausal_ratio": 0.0, "growth": 0.0}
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
    out["acausal_ratio"] = ratio
    out["growth"] = growth
    if ratio <= 0.01:
        return out
    pk = _pk_roots(model)
    unstable_root = None
    if pk is not None:
        out["pk_checked"] = True
        unstable_root = max(pk, key=lambda root: root[2], default=None)  # the fastest-growing root
    if unstable_root is not None:
        f_hz, gdamp, sigma = unstable_root
        what = (f"by p-k, a root at {f_hz:.4g} Hz has damping g = {gdamp:+.4g} (growth rate {sigma:.4g} 1/s)"
                if f_hz > 0 else f"by p-k, a zero-frequency root grows at {sigma:.4g} 1/s (static divergence)")
    elif pk is None and ratio > 0.05 and growth > 1.5:
        what = f"its impulse response has a growing anticausal part ({ratio:.2g} of its peak)"
    else:
        return out
    out["unstable"] = True
    clamped = _clamped_pk_roots(model) if pk is not None else None
    if clamped:
        f_hz, gdamp, sigma = max(clamped, key=lambda root: root[2])
        out["structure_flutters"] = True
        out["message"] = (
            f"the linear core is unstable at V = {model.velocity:g}: {what}. The structure itself flutters "
            f"at this airspeed: with the loop's actuator DOFs held fixed (an infinitely stiff fictitious "
            f"spring) p-k still finds a root at {f_hz:.4g} Hz with g = {gdamp:+.4g} (growth rate "
            f"{sigma:.4g} 1/s), so no fictitious spring can make the core stable: the airspeed is above "
            "the linear flutter speed of the rest of the structure (check it with dynresp flutter). Lower "
            "the airspeed (for a study, its boundary's high end) or change the structure")
        return out
    out["message"] = (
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
                    stats: dict[str, int], core: dict[str, Any]) -> dict[str, Any]:
    """closure_residual, tail_ratio (both dimensionless, relative to the peak) and the run's warnings.

    ``sigs`` (N, S) the marched signals (columns in ``prog.names`` order), ``y_reb`` (N, ns) the sensor
    signals rebuilt from the final frequency-domain solution, ``xi`` (N, n) the modal response (the
    tail ratio's channels when the deck has no sensor), ``stats`` the march's iteration counts and
    ``core`` the verdict of :func:`core_stability`.
    """
    g = model.graph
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
    if tail > TAIL_WARN:
        warnings.append(f"the response has not decayed by the end of the window (tail_ratio {tail:.3g} > "
                        f"{TAIL_WARN}): lengthen TIMEF TWF, or stiffen the fictitious spring for the decay zone "
                        "after the SWITCH; the FFT wraps what has not decayed around to the start")
    if closure > 1e-2:
        warnings.append(f"closure residual {closure:.3g}: the marched loop and the frequency-domain rebuild "
                        "disagree (window too short, or an acausal linear block)")
    if stats.get("unconverged_steps", 0):
        warnings.append(f"{stats['unconverged_steps']} steps did not converge in the loop iterations")
    if core.get("acausal_ratio", 0.0) > 0.05 and not core.get("unstable"):
        warnings.append(f"the loop's impulse response has not decayed within the window "
                        f"({core['acausal_ratio']:.2g} of its peak in the last quarter): lengthen the window")
    return {
        "closure_residual": closure,
        "tail_ratio": tail,
        "acausal_ratio": float(core.get("acausal_ratio", 0.0)),
        "max_loop_iterations": int(stats.get("max_iterations", 0)),
        "unconverged_steps": int(stats.get("unconverged_steps", 0)),
        "k_needed": float(lb.k_needed),
        "warnings": warnings,
    }


def classify(model: Any, signals: dict[str, np.ndarray], time: np.ndarray,
             zone_end: float) -> tuple[str, str]:
    """decaying / lco / divergent from the envelope of the sensor signals over the simulation zone.

    The part of the zone after the external forces end is cut in four; the oscillation amplitude
    of each quarter (half its peak-to-peak, so that a response settling on a shifted rest
    position, as hysteresis leaves it, is not taken for an oscillation) makes the envelope
    A1..A4. Growing (A4 > 1.05 A3 and A3 > A2) is divergent, steady (A4/A3 and A3/A2 within
    5 % / 10 %) is an LCO, anything else decays; an amplitude below 1e-3 of the signal's peak
    is at rest. The worst sensor decides. A decaying response that comes to rest away from its
    starting position (the equilibrium shift hysteresis leaves) says where, in the reasoning.
    """
    g = model.graph
    names = [s.name for s in g.sensors] or list(signals)[:1]
    t_force = max((f.t_end for f in model.forces), default=time[0])
    t_a = t_force if t_force < zone_end else time[0]
    sel = (time >= t_a) & (time < zone_end)
    if sel.sum() < 8:
        sel = time < zone_end
    rank = {"decaying": 0, "lco": 1, "divergent": 2}
    best: str | None = None  # the worst status so far
    texts = []
    for name in names:
        s = signals[name][sel]
        if s.size < 8:
            continue
        peak = float(np.max(np.abs(signals[name])))
        quarters = np.array_split(s, 4)
        A = np.array([0.5 * (q.max() - q.min()) for q in quarters])
        if peak == 0 or A[3] <= 1e-3 * peak:
            st = "decaying"
        else:
            r43 = A[3] / max(A[2], 1e-300)
            r32 = A[2] / max(A[1], 1e-300)
            if r43 > 1.05 and r32 > 1.0:
                st = "divergent"
            elif abs(r43 - 1) <= 0.05 and abs(r32 - 1) <= 0.10:
                st = "lco"
            else:
                st = "decaying"
        tt = time[sel]
        text = (f"{name}: envelope over {tt[0]:.3g}-{tt[-1]:.3g} s in quarters "
                f"{', '.join(f'{a:.3g}' for a in A)} -> {st}")
        rest = float(np.mean(quarters[3]))
        if st == "decaying" and abs(rest) > 0.01 * peak:
            # hysteresis leaves the structure at rest off its starting position (paper section 3.4)
            text += f", at rest at {rest:.4g} (shifted from 0 by {100 * abs(rest) / peak:.3g} % of the peak)"
        texts.append(text)
        if best is None or rank[st] > rank[best]:
            best = st
    return best or "decaying", "; ".join(texts) if texts else "no sensor signal"
