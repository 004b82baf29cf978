#!/usr/bin/env python
"""Generate the pitch-plunge typical-section demo decks of ``decks/section/``.

Run from anywhere (writes beside this file)::

    python decks/section/make_section.py            # (re)writes the decks and qhh_jones.h5
    python decks/section/make_section.py --check    # also prints the table-interpolation check

Uses numpy, scipy and h5py only (no dynresp_py): the decks are INPUT to the solver, and the tests
compare the solver against an independent reference (``tests/reference/section.py``) built from
the same numbers, which they read from this module (``SECTION``, ``CASES``, ``element_of``...).

The model (SI; per unit span, strip width ``WIDTH`` = 1 m, so forces are N and moments N m)
--------------------------------------------------------------------------------------------
Hodges & Pierce's typical section: a = -1/5 (elastic axis a b aft of mid-chord), x_theta = 0.1,
mu = m / (pi rho b^2) = 20, r^2 = 6/25, sigma = omega_h / omega_theta = 2/5, with b = 0.5 m,
rho = 1.225 kg/m^3, f_theta = 10 Hz; m = mu pi rho b^2, S_alpha = m x_theta b,
I_alpha = m r^2 b^2, K_h = m omega_h^2, K_alpha = I_alpha omega_theta^2.
DOFs: grid 1 component 3 = plunge h (m, positive DOWN), grid 1 component 5 = pitch alpha
(rad, positive NOSE-UP). Linear flutter (Jones' C(k)): U_F = 2.1704 b omega_theta = 68.18 m/s at
0.6443 omega_theta = 6.44 Hz (period 0.155 s), measured by tests/reference/section.py.

The paper's way (Drachinsky, section 2.3.1 and 2.5)
---------------------------------------------------
* Modes: the structure with a large fictitious pitch inertia I_f = 50 I_alpha added and NO pitch
  spring (the actuator becomes the nonlinear element); its 2x2 eigenproblem gives MODE cards
  (FREQ Hz, GENM) and PHI rows. Mode 1 is the (0 Hz) rigid pitch of the hinge, mode 2 the plunge.
* In the deck, CMASS2 -I_f on (1,5) removes the fictitious inertia (exact in modal coordinates:
  two modes span both DOFs); CELAS2 KF = 2 K_alpha on (1,5) is the fictitious pitch spring that
  keeps the linear core stable (to about 1.5 U_F).
* Nonlinear block (the "NL plant"): SENSOR TH = pitch; GAIN CANCEL = +KF TH cancels the CELAS2
  spring; the actuator element MEL = M(TH) (restoring moment, positive nose-down reaction to a
  nose-up TH); SUM MNL = CANCEL - MEL (the element is wired with a minus sign); SWITCH SW = MNL
  until TOFF; ACTUATOR applies SW on (1,5). Before TOFF the pitch restoring moment is exactly
  M(TH); after it only KF acts and the response decays (the decay zone the FFT needs).
* Aerodynamics: Theodorsen's lift and moment (Bisplinghoff / Hodges & Pierce form) with R.T.
  Jones' approximation C(k) = 1 - 0.165 ik/(ik + 0.0455) - 0.335 ik/(ik + 0.3), tabulated in
  MODAL coordinates in qhh_jones.h5 (datasets ``k`` (nk,), ``qhh`` (nk, 2, 2) complex128), with
  REFC = 2 b so that the deck's k = omega REFC / (2 V) = omega b / V is Theodorsen's k. The
  generalized aerodynamic force is q Q(ik) xi, q = rho V^2 / 2. The same model has an exact
  state-space form (two lag states), which is the reference.

Choices (see README.md in this folder)
--------------------------------------
DT = 1 ms (155 steps per flutter period); window [0, 4.096) s = 4096 steps; simulation zone
t < TOFF = 2.5 s (16 flutter periods); decay zone 1.6 s (23 periods of the stiffened core at
14.5 Hz; its slowest root decays at 4.2/s at 51 m/s, so the response falls by e^-6.7 = 1.2e-3).
Excitation: a 1-cosine pitch-moment pulse of half a flutter period (T2 = 0.078 s), as in the
paper's section 3.2. The table reaches k = 80, above the Nyquist reduced frequency pi/DT * b/V
for every deck at DT and at DT/2 (61.6 at 51 m/s, DT = 0.5 ms).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np
from scipy.linalg import eigh

HERE = Path(__file__).resolve().parent
DEG = np.pi / 180.0

# ---------------------------------------------------------------------------------------------
# parameters (the tests read these)

SECTION: dict[str, float] = dict(b=0.5, a=-0.2, x_theta=0.1, mu=20.0, r2=0.24, sigma=0.4,
                                 rho=1.225, f_theta=10.0)
"""Hodges & Pierce's nondimensional section made dimensional (see the module docstring)."""

WIDTH = 1.0          # strip width, m (forces per unit span times 1 m)
U_FLUTTER = 68.18    # m/s, linear flutter speed with Jones' C(k) (tests/reference checks it)
F_FLUTTER = 6.443    # Hz, the flutter frequency
FICT_INERTIA_RATIO = 50.0   # I_f / I_alpha
KF_RATIO = 2.0              # KF / K_alpha

DT = 1.0e-3          # s, 155 steps per flutter period
TW0, TWF = 0.0, 4.096
TOFF = 2.5           # end of the simulation zone, s
PULSE_T1, PULSE_T2 = 0.0, 0.078   # 1-cosine pulse: half a flutter period

# Maxwell slip actuator: (fraction of K_alpha, slip angle in degrees; None = never slips).
# Backbone: tangent K_alpha below 1 deg, 0.7 K_alpha from 1 to 3 deg, 0.4 K_alpha beyond.
SLIDER_ELEMENTS: tuple[tuple[float, float | None], ...] = ((0.4, None), (0.3, 1.0), (0.3, 3.0))
SLIDER_F_LINEAR = 1.0e9     # N m: the slip moment of the element that never slips
# NLGAIN softening: the secant gain of the slider backbone, tabulated at these angles (deg),
# mirrored to negative angles (the table is read at the signed TH), held flat beyond 30 deg.
SOFT_TABLE_DEG = (0.0, 0.5, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0,
                  15.0, 20.0, 30.0)
# hardening: M = K_alpha alpha (1 + c alpha^2), NLTABLE every 1 deg over +-15 deg
HARDENING_C = 40.0
HARD_TABLE_STEP_DEG, HARD_TABLE_MAX_DEG = 1.0, 15.0

# The hardening LCO grows from the pulse and saturates: its verdict needs a simulation zone of about
# 4.5 s (the 2.4 s zone of the other decks leaves it undecided), so its zone ends at 6.5 s (margin) and
# its window keeps a decay zone of 1.7 s after it.
HARD_TOFF, HARD_TWF = 6.5, 8.192
# freeplay (Conner / Tang / Dowell-like): the pitch spring K_alpha with a total gap of 1.5 deg, at
# 55 m/s = 0.81 U_F, below the linear flutter speed. Inside the gap the pitch has no spring and the
# section flutters; the response grows and saturates on the LCO whose describing-function stiffness
# (about 0.72 K_alpha, amplitude about 4.5 half-gaps) flutters at 55 m/s. The LCO forms over several
# seconds: a 9.9 s simulation zone, a decay zone of 2 s.
FREEPLAY_GAP_DEG = 1.5
FREE_TOFF, FREE_TWF = 10.0, 12.0

# The table's reduced frequencies: dense where Jones' lags act, coarser above.
K_MAX = 80.0


def _k_grid() -> np.ndarray:
    return np.unique(np.round(np.concatenate([
        np.arange(0.0, 1.0, 0.001), np.arange(1.0, 5.0, 0.004), np.arange(5.0, 20.0, 0.02),
        np.arange(20.0, K_MAX + 1e-9, 0.1)]), 10))


CASES: dict[str, dict] = {
    # name: deck file, airspeed V (m/s), DFORCE SCALE (pitch moment, N m), element, preload (rad)
    "linear": dict(deck="section_linear.dat", V=61.0, scale=100.0, element="linear",
                   title="linear actuator spring K_alpha at 0.89 U_F"),
    "softening": dict(deck="section_softening.dat", V=51.0, scale=150.0, element="softening",
                      title="softening actuator (NLGAIN) at 0.75 U_F"),
    "hysteresis": dict(deck="section_hysteresis.dat", V=51.0, scale=150.0, element="slider",
                       title="softening + hysteresis (3-element SLIDER) at 0.75 U_F"),
    "preload": dict(deck="section_preload.dat", V=51.0, scale=100.0, element="slider",
                    preload=2.0 * DEG,
                    title="hysteresis + PRELOAD of 2 deg (initial angle of attack) at 0.75 U_F"),
    "hardening": dict(deck="section_hardening.dat", V=75.0, scale=50.0, element="hardening",
                      title="hardening actuator (NLTABLE) at 1.1 U_F: limit-cycle oscillation",
                      toff=HARD_TOFF, twf=HARD_TWF),
    "freeplay": dict(deck="section_freeplay.dat", V=55.0, scale=100.0, element="freeplay",
                     title=f"FREEPLAY pitch spring (total gap {FREEPLAY_GAP_DEG:g} deg) at 0.81 U_F: "
                           "limit-cycle oscillation below the linear flutter speed",
                     toff=FREE_TOFF, twf=FREE_TWF),
    "main_demo": dict(deck="main_demo.dat", V=62.0, scale=125.0, element="slider",
                      title="the README demo: softening + hysteresis at 0.91 U_F, just below the "
                            "excitation threshold (DFORCE.1.SCALE=140 flutters)"),
}
"""The demo cases. Every deck shares DT, TW0, PULSE_T1, PULSE_T2, and TWF, TOFF unless the case
sets ``twf``, ``toff``."""


# ---------------------------------------------------------------------------------------------
# derived quantities


def derived(sec: dict[str, float] | None = None) -> dict[str, float]:
    """m (kg), S_alpha (kg m), I_alpha (kg m^2), K_h (N/m), K_alpha (N m/rad), omega_theta (rad/s)
    of the strip of width WIDTH."""
    s = SECTION if sec is None else sec
    w_t = 2.0 * np.pi * s["f_theta"]
    m = s["mu"] * np.pi * s["rho"] * s["b"] ** 2 * WIDTH
    I_a = m * s["r2"] * s["b"] ** 2
    return dict(m=m, S_alpha=m * s["x_theta"] * s["b"], I_alpha=I_a,
                K_h=m * (s["sigma"] * w_t) ** 2, K_alpha=I_a * w_t**2, omega_theta=w_t,
                I_f=FICT_INERTIA_RATIO * I_a, KF=KF_RATIO * I_a * w_t**2)


def slider_elements() -> list[tuple[float, float]]:
    """The SLIDER elements (K_j N m/rad, F_j N m) of the hysteretic actuator."""
    K = derived()["K_alpha"]
    out = []
    for frac, ang in SLIDER_ELEMENTS:
        k = frac * K
        out.append((k, SLIDER_F_LINEAR if ang is None else k * ang * DEG))
    return out


def slider_backbone(alpha: np.ndarray) -> np.ndarray:
    """Virgin loading curve of the slider actuator, N m, at alpha (rad)."""
    al = np.asarray(alpha, float)
    return sum(np.clip(k * al, -f, f) for k, f in slider_elements())


def softening_table() -> tuple[np.ndarray, np.ndarray]:
    """NLGAIN table (alpha rad, G N m/rad): the secant of the slider backbone, symmetric."""
    x = np.asarray(SOFT_TABLE_DEG) * DEG
    g = np.empty_like(x)
    g[0] = derived()["K_alpha"]
    g[1:] = slider_backbone(x[1:]) / x[1:]
    return np.r_[-x[:0:-1], x], np.r_[g[:0:-1], g]


def hardening_table() -> tuple[np.ndarray, np.ndarray]:
    """NLTABLE (alpha rad, M N m): M = K_alpha alpha (1 + c alpha^2)."""
    n = int(round(HARD_TABLE_MAX_DEG / HARD_TABLE_STEP_DEG))
    x = np.arange(-n, n + 1) * HARD_TABLE_STEP_DEG * DEG
    return x, derived()["K_alpha"] * x * (1.0 + HARDENING_C * x**2)


def element_of(case: str) -> dict:
    """The pitch element of a case as plain data: {'type': 'linear', 'k'} / {'type': 'gain', 'x', 'g'}
    / {'type': 'slider', 'k', 'f'} / {'type': 'table', 'x', 'y'} / {'type': 'freeplay', 'k', 'gap'}
    (for the reference)."""
    kind = CASES[case]["element"]
    if kind == "linear":
        return dict(type="linear", k=derived()["K_alpha"])
    if kind == "softening":
        x, g = softening_table()
        return dict(type="gain", x=x, g=g)
    if kind == "slider":
        ks, fs = zip(*slider_elements(), strict=True)
        return dict(type="slider", k=list(ks), f=list(fs))
    if kind == "hardening":
        x, y = hardening_table()
        return dict(type="table", x=x, y=y)
    if kind == "freeplay":
        return dict(type="freeplay", k=derived()["K_alpha"], gap=FREEPLAY_GAP_DEG * DEG)
    raise KeyError(kind)


def modes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Modes of the MODIFIED structure (fictitious pitch inertia I_f added, no pitch spring).

    Returns FREQ (Hz, (2,)), GENM ((2,)) and PHI ((2 DOFs [h, alpha], 2 modes)), each mode
    scaled so that its largest DOF is +1, sorted by frequency.
    """
    d = derived()
    M = np.array([[d["m"], d["S_alpha"]], [d["S_alpha"], d["I_alpha"] + d["I_f"]]])
    K = np.array([[d["K_h"], 0.0], [0.0, 0.0]])
    lam, vec = eigh(K, M)
    lam = np.where(np.abs(lam) < 1e-9 * lam.max(), 0.0, lam)
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    for j in range(2):
        i = int(np.argmax(np.abs(vec[:, j])))
        vec[:, j] /= vec[i, j]
        vec[np.abs(vec[:, j]) < 1e-14, j] = 0.0
    genm = np.einsum("ij,ik,kj->j", vec, M, vec)
    return np.sqrt(lam) / (2.0 * np.pi), genm, vec


def theodorsen_jones(k: np.ndarray) -> np.ndarray:
    """Q_phys(ik) (nk, 2, 2) on [h (down), alpha (nose-up)]: generalized force = q Q x.

    Row h is -L (the lift, up, is a negative force along h), row alpha is the moment about
    the elastic axis; with s = ik (k = omega b / V) and Jones' C(s)::

        L / q   = 4 pi C [s h + b (1 + (1/2 - a) s) alpha] + 2 pi [s^2 h + b (s - a s^2) alpha]
        M_ea / q = 2 pi b a s^2 h - 2 pi b^2 (1/2 - a) s alpha - 2 pi b^2 (1/8 + a^2) s^2 alpha
                  + 4 pi b (a + 1/2) C [s h + b (1 + (1/2 - a) s) alpha]

    times the strip width. At k = 0: L = q (2 b) (2 pi) alpha (lift slope 2 pi).
    """
    b, a = SECTION["b"], SECTION["a"]
    s = 1j * np.asarray(k, float)
    C = 1.0 - 0.165 * s / (s + 0.0455) - 0.335 * s / (s + 0.3)
    Q = np.empty((s.size, 2, 2), complex)
    Q[:, 0, 0] = -(4 * np.pi * C * s + 2 * np.pi * s**2)
    Q[:, 0, 1] = -b * (4 * np.pi * C * (1 + (0.5 - a) * s) + 2 * np.pi * (s - a * s**2))
    Q[:, 1, 0] = b * (2 * np.pi * a * s**2 + 4 * np.pi * (a + 0.5) * C * s)
    Q[:, 1, 1] = b**2 * (-2 * np.pi * (0.5 - a) * s - 2 * np.pi * (0.125 + a**2) * s**2
                         + 4 * np.pi * (a + 0.5) * C * (1 + (0.5 - a) * s))
    return Q * WIDTH


def qhh_modal(k: np.ndarray) -> np.ndarray:
    """Q in modal coordinates (nk, 2, 2): PHI^T Q_phys PHI."""
    phi = modes()[2]
    return np.einsum("ai,kab,bj->kij", phi, theodorsen_jones(k), phi)


def write_qhh(path: Path) -> None:
    k = _k_grid()
    with h5py.File(path, "w") as f:
        f.create_dataset("k", data=k)
        f.create_dataset("qhh", data=qhh_modal(k).astype(np.complex128))
        f.attrs["description"] = ("Theodorsen lift/moment with R.T. Jones' C(k), modal coordinates of "
                                  "decks/section (make_section.py); k = omega b / V, force = q Q xi")


def fixed_model() -> tuple[np.ndarray, np.ndarray]:
    """GM, GK of the deck's linear core after CMASS2 (-I_f) and CELAS2 (+KF), in modal coordinates."""
    d = derived()
    f, genm, phi = modes()
    r = phi[1]
    GM = np.diag(genm) - d["I_f"] * np.outer(r, r)
    GK = np.diag(genm * (2 * np.pi * f) ** 2) + d["KF"] * np.outer(r, r)
    return GM, GK


def interpolation_error(V: float, dt: float, n: int, scale: float = 100.0) -> float:
    """Normalized RMS error (RMS of difference / RMS) of the linear pitch response to the
    decks' 1-cosine pulse, computed as irfft(H rfft(f)) on n samples of dt, when H uses the table
    linearly interpolated in k (held flat above its end, as dynresp does) instead of the exact
    Jones Q. The pitch spring is the actuator's K_alpha below U_FLUTTER (the simulation zone's
    linearized plant) and KF above it (the linear core; the plant is unstable there)."""
    d = derived()
    GM, GK = fixed_model()
    phi = modes()[2]
    r = phi[1]
    if V < U_FLUTTER:
        GK = GK + (d["K_alpha"] - d["KF"]) * np.outer(r, r)
    q = 0.5 * SECTION["rho"] * V**2
    w = 2 * np.pi * np.arange(n // 2 + 1) / (n * dt)
    kk = w * SECTION["b"] / V
    kt = _k_grid()
    Qt = qhh_modal(kt)
    Qi = np.empty((kk.size, 2, 2), complex)
    for i in range(2):
        for j in range(2):
            Qi[:, i, j] = (np.interp(kk, kt, Qt[:, i, j].real) + 1j * np.interp(kk, kt, Qt[:, i, j].imag))
    t = TW0 + np.arange(n) * dt
    on = (t >= PULSE_T1) & (t <= PULSE_T1 + PULSE_T2)
    f = np.where(on, 0.5 * scale * (1 - np.cos(2 * np.pi * (t - PULSE_T1) / PULSE_T2)), 0.0)
    F = np.fft.rfft(f)
    y = []
    for Q in (qhh_modal(kk), Qi):
        A = -w[:, None, None] ** 2 * GM + GK - q * Q
        H = np.einsum("i,kij,j->k", r, np.linalg.inv(A), r)
        y.append(np.fft.irfft(H * F, n))
    return float(np.sqrt(np.mean((y[1] - y[0]) ** 2) / np.mean(y[0] ** 2)))


# ---------------------------------------------------------------------------------------------
# deck writing


def _f(x: float) -> str:
    """A real as a free-field deck value (13 significant digits)."""
    s = f"{x:.13g}"
    return s if any(c in s for c in ".eE") else s + ".0"


def _table(tid: int, x: np.ndarray, y: np.ndarray) -> list[str]:
    vals = [v for pair in zip(x, y, strict=True) for v in pair]
    lines = [f"TABLED1, {tid}"]
    for i in range(0, len(vals), 8):
        lines.append(", " + ", ".join(_f(v) for v in vals[i:i + 8]))
    lines.append(", ENDT")
    return lines


def _structure_cards() -> list[str]:
    d = derived()
    f, genm, phi = modes()
    L = [
        "$ ---- structure: the modes the paper's way (section 2.3.1) -------------------------------",
        f"$ modes of the section with a fictitious pitch inertia I_f = {FICT_INERTIA_RATIO:g} I_alpha",
        "$ added and NO pitch spring: mode 1 is the rigid (0 Hz) pitch about the hinge, mode 2 the plunge.",
        f"$ section: m = {d['m']:.6g} kg, S_alpha = {d['S_alpha']:.6g} kg m, "
        f"I_alpha = {d['I_alpha']:.6g} kg m^2,",
        f"$ K_h = {d['K_h']:.6g} N/m, K_alpha = {d['K_alpha']:.6g} N m/rad (f_theta = 10 Hz, f_h = 4 Hz).",
        "$     MID  FREQ (Hz)           GENM",
    ]
    for j in range(2):
        L.append(f"MODE, {j + 1}, {_f(f[j])}, {_f(genm[j])}")
    L += [
        "$ mode-shape rows: grid 1 comp 3 = plunge h (m, down), comp 5 = pitch (rad, nose-up)",
        "$    G  C  mode 1      mode 2",
        f"PHI, 1, 3, {_f(phi[0, 0])}, {_f(phi[0, 1])}",
        f"PHI, 1, 5, {_f(phi[1, 0])}, {_f(phi[1, 1])}",
        "$ remove the fictitious inertia again (exact in modal coordinates): GM += -I_f r^T r",
        f"CMASS2, 101, {_f(-d['I_f'])}, 1, 5",
        f"$ fictitious pitch spring KF = {KF_RATIO:g} K_alpha: keeps the linear core stable (up to about",
        "$ 1.5 U_F); GAIN CANCEL below cancels it until the SWITCH, then it makes the response decay",
        f"CELAS2, 102, {_f(d['KF'])}, 1, 5",
    ]
    return L


def _aero_cards(V: float, qhh: str = "qhh_jones.h5") -> list[str]:
    return [
        "$ ---- aerodynamics: Theodorsen + R.T. Jones' C(k), tabulated in modal coordinates ---------",
        "$ REFC = 2 b = 1 m, so the deck's k = omega REFC/(2V) = omega b/V; U_F = 68.18 m/s",
        "$     ACSID  V (m/s)  RHO (kg/m^3)  REFC (m)  MACH",
        f"AERO, 0, {_f(V)}, {_f(SECTION['rho'])}, {_f(2 * SECTION['b'])}, 0.0",
        f"QHHFILE, {qhh}",
    ]


def _time_cards(scale: float, twf: float = TWF, toff: float = TOFF) -> list[str]:
    return [
        "$ ---- time window and excitation ----------------------------------------------------------",
        f"$ DT = {DT:g} s: 155 steps per flutter period; {int(round((twf - TW0) / DT))} steps; "
        f"simulation zone t < {toff:g} s",
        "$      SID  TW0  TWF    DT",
        f"TIMEF, 1, {_f(TW0)}, {_f(twf)}, {_f(DT)}",
        "$ 1-cosine pitch-moment pulse (N m, nose-up) lasting half a flutter period",
        "$       SID G  C  SCALE   TYPE   T1   T2",
        f"DFORCE, 1, 1, 5, {_f(scale)}, OMCOS, {_f(PULSE_T1)}, {_f(PULSE_T2)}",
    ]


def _element_cards(kind: str) -> list[str]:
    d = derived()
    if kind == "linear":
        return ["$ the actuator: a linear spring K_alpha (restoring moment MEL = K_alpha TH)",
                f"GAIN, MEL, TH, {_f(d['K_alpha'])}"]
    if kind == "softening":
        x, g = softening_table()
        return ["$ the actuator: softening, MEL = G(TH) TH with the gain G (N m/rad) tabulated against TH",
                "$ (rad), symmetric, held flat beyond +-30 deg; G is the secant of the SLIDER backbone of",
                "$ section_hysteresis.dat: K_alpha below 1 deg, falling to 0.46 K_alpha at 30 deg",
                "NLGAIN, MEL, TH, 10", *_table(10, x, g)]
    if kind == "slider":
        (k1, f1), (k2, f2), (k3, f3) = slider_elements()
        return ["$ the actuator: Maxwell slip (paper section 2.5.2), 3 parallel spring-slider elements",
                "$ (K N m/rad, F N m): element 1 never slips (a linear 0.4 K_alpha in parallel), element 2",
                "$ slips at 1 deg, element 3 at 3 deg; its backbone is the softening curve of",
                "$ section_softening.dat (tangent K_alpha, 0.7 K_alpha above 1 deg, 0.4 K_alpha above 3 deg)",
                "$       NAME IN  K1  F1  K2  F2  K3  F3",
                f"SLIDER, MEL, TH, {_f(k1)}, {_f(f1)}, {_f(k2)}, {_f(f2)}, {_f(k3)}, {_f(f3)}"]
    if kind == "hardening":
        x, y = hardening_table()
        return [f"$ the actuator: hardening, MEL = K_alpha TH (1 + {HARDENING_C:g} TH^2), a characteristic",
                f"$ (N m against rad) tabulated every {HARD_TABLE_STEP_DEG:g} deg over "
                f"+-{HARD_TABLE_MAX_DEG:g} deg (never reached)",
                "NLTABLE, MEL, TH, 20", *_table(20, x, y)]
    if kind == "freeplay":
        return [f"$ the actuator: a pitch spring K_alpha with freeplay, a total gap of {FREEPLAY_GAP_DEG:g} deg "
                "(MEL = 0 inside",
                "$ +-GAP/2, K_alpha (TH -+ GAP/2) outside)",
                "$         NAME IN  K (N m/rad)  GAP (rad)",
                f"FREEPLAY, MEL, TH, {_f(derived()['K_alpha'])}, {_f(FREEPLAY_GAP_DEG * DEG)}"]
    raise KeyError(kind)


def _block_cards(kind: str, preload: float | None, toff: float = TOFF) -> list[str]:
    d = derived()
    L = [
        "$ ---- the nonlinear block: the paper's NL plant (section 2.5, figure 4) ------------------",
        "$ the pitch of the hinge (rad, nose-up)",
        "SENSOR, TH, 1, 5",
        "$ +KF TH cancels the CELAS2 fictitious spring during the simulation zone",
        f"GAIN, CANCEL, TH, {_f(d['KF'])}",
        *_element_cards(kind),
        "$ the restoring element is wired with a minus sign: applied moment = CANCEL - MEL",
        "SUM, MNL, CANCEL, 1.0, MEL, -1.0",
        "$ end of the simulation zone: the whole block switches off and KF alone remains",
        f"SWITCH, SW, MNL, {_f(toff)}",
        "$       AID G  C  SIG",
        "ACTUATOR, 1, 1, 5, SW",
    ]
    if preload is not None:
        L += [f"$ initial angle of attack (paper section 2.5.3): TH loaded statically to "
              f"{preload / DEG:g} deg",
              "$ (the sliders preload along the way); the results are increments over that state",
              f"PRELOAD, TH, {_f(preload)}"]
    return L


def _output_cards() -> list[str]:
    return [
        "$ ---- outputs ---------------------------------------------------------------------------",
        "OUTGRID, 1, 3",
        "OUTGRID, 1, 5",
        "$ the stiffness plot: actuator moment MEL against the hinge pitch TH",
        "LOOP, STIFF, TH, MEL",
    ]


def _header(name: str, case: dict) -> list[str]:
    V = case["V"]
    return [
        f"$ {case['deck']} -- pitch-plunge typical section: {case['title']}",
        f"$ V = {V:g} m/s = {V / U_FLUTTER:.3f} U_F.  Generated by make_section.py: edit the script, "
        "not this file.",
        "$ Run:   dynresp run " + case["deck"]
        + "      (or: dynresp run ... --set AERO.V=55 --set DFORCE.1.SCALE=200)",
        "$ Units: SI, per 1 m of span. DOFs: grid 1 comp 3 = plunge (m, down), "
        "comp 5 = pitch (rad, nose-up).",
        "$",
    ]


def deck_text(name: str) -> str:
    """The text of one case's deck (self-contained)."""
    c = CASES[name]
    twf, toff = c.get("twf", TWF), c.get("toff", TOFF)
    lines = (_header(name, c) + _structure_cards() + _aero_cards(c["V"]) + _time_cards(c["scale"], twf, toff)
             + _block_cards(c["element"], c.get("preload"), toff) + _output_cards())
    return "\n".join(lines) + "\n"


def main_demo_text() -> str:
    """main_demo.dat: the hysteresis case at 62 m/s, through an INCLUDE of the shared model."""
    c = CASES["main_demo"]
    return "\n".join(_header("main_demo", c) + [
        "$ the modes, the fictitious inertia and spring and the aerodynamic table are shared:",
        "INCLUDE 'section_model.inc'",
        f"$ flight condition (V = {c['V']:g} m/s; the table qhh_jones.h5 is named in the include)",
        "$     ACSID  V (m/s)  RHO (kg/m^3)  REFC (m)  MACH",
        f"AERO, 0, {_f(c['V'])}, {_f(SECTION['rho'])}, {_f(2 * SECTION['b'])}, 0.0",
        *_time_cards(c["scale"]), *_block_cards("slider", None), *_output_cards()]) + "\n"


def model_include_text() -> str:
    return "\n".join([
        "$ section_model.inc -- the shared linear model of the section (included by main_demo.dat)",
        "$ Generated by make_section.py.", *_structure_cards(),
        "$ the generalized aerodynamic forces (Theodorsen + Jones, modal coordinates)",
        "QHHFILE, qhh_jones.h5"]) + "\n"


def userfun_deck_text() -> str:
    """userfun_example/section_bilinear.dat: a user-written bilinear hysteretic actuator."""
    c = dict(deck="section_bilinear.dat", V=51.0, title="a USERFUN actuator (bilinear hysteresis)")
    d = derived()
    ky, ay, kp = BILINEAR
    lines = _header("userfun", c)
    lines += _structure_cards() + _aero_cards(51.0, "../qhh_jones.h5") + _time_cards(BILINEAR_SCALE)
    blk = _block_cards("linear", None)
    i = next(j for j, s in enumerate(blk) if s.startswith("GAIN, MEL"))
    blk[i - 1:i + 1] = [
        "$ the actuator: a user element written in Python (bilinear.py in this folder), built once as",
        f"$ Bilinear(K_EL, ALPHA_Y, K_POST): elastic K_EL = K_alpha = {d['K_alpha']:.6g} N m/rad up to the",
        f"$ yield angle {ay / DEG:g} deg, then K_POST = {kp / d['K_alpha']:g} K_alpha; unloading is elastic",
        "$        NAME IN  TARGET             P1 (K_EL)  P2 (ALPHA_Y)  P3 (K_POST)",
        f"USERFUN, MEL, TH, bilinear:Bilinear, {_f(ky)}, {_f(ay)}, {_f(kp)}"]
    lines += blk + _output_cards()
    return "\n".join(lines) + "\n"


_d0 = derived()
BILINEAR = (_d0["K_alpha"], 1.5 * DEG, 0.5 * _d0["K_alpha"])
"""USERFUN example parameters: elastic stiffness (N m/rad), yield angle (rad), post-yield stiffness."""
BILINEAR_SCALE = 150.0
BILINEAR_V = 51.0


def write_all(out: Path = HERE) -> list[Path]:
    """Write every deck and the table; returns the paths written."""
    written = []
    for name, c in CASES.items():
        p = out / c["deck"]
        p.write_text(main_demo_text() if name == "main_demo" else deck_text(name))
        written.append(p)
    p = out / "section_model.inc"
    p.write_text(model_include_text())
    written.append(p)
    p = out / "qhh_jones.h5"
    write_qhh(p)
    written.append(p)
    (out / "userfun_example").mkdir(exist_ok=True)
    p = out / "userfun_example" / "section_bilinear.dat"
    p.write_text(userfun_deck_text())
    written.append(p)
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="print the table-interpolation error check")
    args = ap.parse_args()
    for p in write_all():
        print("wrote", p.relative_to(HERE.parent.parent))
    f, genm, phi = modes()
    print("modes (Hz):", f, " GENM:", genm)
    GM, GK = fixed_model()
    lam = np.linalg.eigvals(np.linalg.solve(GM, GK))
    print("linear core (KF) frequencies (Hz):", np.sort(np.sqrt(lam.real)) / (2 * np.pi))
    if args.check:
        for V in sorted({c["V"] for c in CASES.values()}):
            for dt in (DT, DT / 2):
                n = int(round((TWF - TW0) / dt))
                print(f"V = {V:5.1f} m/s, DT = {dt:g}: Nyquist k = {np.pi / dt * SECTION['b'] / V:6.2f}"
                      f" (table to {K_MAX:g}), interpolation error {interpolation_error(V, dt, n):.2e}")


if __name__ == "__main__":
    main()
