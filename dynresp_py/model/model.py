"""The model: everything the solvers need, built once from a typed deck.

``build(deck)`` assembles the modal structure (with its additions), the aerodynamic
model, the flight condition, the time window, the external forces (DFORCE), the signal
graph of the nonlinear block and the requested outputs.

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..deck.deck import Card, Deck
from ..errors import DeckError
from ..fileio import file_digest
from .graph import SignalGraph, build_graph, table_arrays
from .structure import Structure, build_structure, check_mode_fields


@dataclass
class TimeWindow:
    """t_n = t0 + n dt, n = 0 .. n-1 (TIMEF); t0 and dt in s."""

    t0: float
    dt: float
    n: int

    @cached_property
    def time(self) -> np.ndarray:
        """The sample times t_n (n,), s (read-only: formed once, shared by every part of a run)."""
        t = self.t0 + self.dt * np.arange(self.n)
        t.flags.writeable = False
        return t


@dataclass
class ForceInput:
    """One DFORCE: generalized force += row * samples[n] (row = PHI(G,C), samples = SCALE s(t_n))."""

    sid: int
    dof: tuple[int, int]
    row: np.ndarray
    samples: np.ndarray
    t_end: float  # end of the pulse (T1 + T2), or T1 for STEP/TABLE


@dataclass
class Model:
    """The assembled model (see docs/architecture.md)."""

    deck: Deck
    structure: Structure
    aero: Any | None
    velocity: float
    density: float
    refc: float
    mach: float
    window: TimeWindow | None
    forces: list[ForceInput]
    graph: SignalGraph
    outgrids: list[tuple[int, int]]
    loops: list[tuple[str, str, str]]
    loads: list[tuple[str, np.ndarray]] = field(default_factory=list)  # LOADOUT: name, coefficients (n,)
    gust: Any | None = None  # GUST: a model.gust.GustInput (samples at x = 0, gust column)
    initial: np.ndarray | None = None  # MODEIC: (2, n) initial modal displacements and velocities, or None
    warnings: list[str] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of modes."""
        return self.structure.n

    @property
    def q(self) -> float:
        """Dynamic pressure RHO V^2 / 2."""
        return 0.5 * self.density * self.velocity**2


def _aero(deck: Deck, st: Structure) -> Any | None:
    """The aerodynamic model of the deck: a table (QHHFILE / QHH), strips (STRIPTH), DLM (CAERO1), or sums;
    PISTON puts supersonic piston theory on the strips and/or the CAERO1 boxes."""
    from ..aero.qtable import TabulatedAero

    parts: list[Any] = []
    qf = deck.one("QHHFILE")
    inline = deck.all("QHH")
    if qf is not None and inline:
        raise inline[0].error(None, f"give the Q table either in a QHHFILE ({qf.file}:{qf.line}) or by QHH "
                                    "cards, not both")
    if qf is not None:
        parts.append(_read_qhhfile(qf, st.n))
    elif inline:
        ks = sorted({c["K"] for c in inline})
        if 0.0 not in ks:
            raise inline[0].error("K", "the Q table must contain k = 0 (no QHH card has K = 0.0)")
        kpos = {k: i for i, k in enumerate(ks)}
        q = np.zeros((len(ks), st.n, st.n), dtype=complex)
        for c in inline:
            check_mode_fields(c, st.n, "I", "J")
            q[kpos[c["K"]], c["I"] - 1, c["J"] - 1] = c["RE"] + 1j * c["IM"]
        parts.append(TabulatedAero(np.array(ks), q, source="(QHH cards)"))
    from ..aero import piston

    if deck.all("STRIPTH"):
        from ..aero.theodorsen import strip_aero_from_deck

        parts.append(piston.strip_aero_from_deck(deck, st) if piston.uses(deck, "STRIPTH")
                     else strip_aero_from_deck(deck, st))
    if deck.all("CAERO1"):
        from ..aero.dlm_aero import aero_from_deck

        if piston.uses(deck, "CAERO1"):
            parts.append(piston.box_aero_from_deck(deck, st))
        else:
            piston.refuse_supersonic_dlm(deck)
            parts.append(aero_from_deck(deck, st))
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    from ..aero.base import AeroSum

    return AeroSum(parts)


_QHH_CACHE: dict[tuple[str, str, int], Any] = {}


def _read_qhhfile(c: Card, n: int) -> Any:
    """The table of a QHHFILE card, read once per file content in a process."""
    path = c.path("PATH")
    if not os.path.exists(path):
        raise c.error("PATH", f"no such file {path!r}")
    try:
        digest = file_digest(path)  # keyed by content: a table rewritten in place is read again
    except OSError as e:
        raise c.error("PATH", f"cannot read {path!r} ({e.strerror})") from None
    key = (os.path.abspath(path), digest, n)
    if key not in _QHH_CACHE:
        if len(_QHH_CACHE) > 8:
            _QHH_CACHE.clear()
        _QHH_CACHE[key] = _load_qhhfile(c, path, n)
    return _QHH_CACHE[key]


def _load_qhhfile(c: Card, path: str, n: int) -> Any:
    import h5py

    from ..aero.qtable import TabulatedAero

    try:
        with h5py.File(path, "r") as f:
            if "k" not in f or "qhh" not in f:
                raise c.error("PATH", f"{path!r} must hold datasets 'k' and 'qhh' (has: {', '.join(f)})")
            k = np.asarray(f["k"][()], dtype=float).ravel()
            q = np.asarray(f["qhh"][()])
    except OSError as e:
        raise c.error("PATH", f"cannot read {path!r} as HDF5 ({e})") from None
    if q.ndim != 3 or q.shape[0] != k.size or q.shape[1:] != (n, n):
        raise c.error("PATH", f"qhh in {path!r} has shape {q.shape}; expected ({k.size}, {n}, {n}) for {n} modes")
    if np.any(np.diff(k) <= 0):
        raise c.error("PATH", f"k in {path!r} must increase strictly")
    if k.size == 0 or abs(k[0]) > 0.0:
        raise c.error("PATH", f"the Q table in {path!r} must contain k = 0 (its lowest k is "
                              f"{k[0] if k.size else 'missing'})")
    if not np.all(np.isfinite(q)):
        raise c.error("PATH", f"qhh in {path!r} holds NaN or Inf")
    return TabulatedAero(k, q.astype(complex), source=os.path.basename(path))


def _window(deck: Deck) -> TimeWindow | None:
    """The TIMEF window (None without a TIMEF card), checked: 16 to 2^24 samples."""
    tf = deck.all("TIMEF")
    if not tf:
        return None
    if len(tf) > 1:
        raise tf[1].error(None, f"the deck has {len(tf)} TIMEF cards; a run uses one")
    c = tf[0]
    t0, t1, dt = c["TW0"], c["TWF"], c["DT"]
    if t1 <= t0:
        raise c.error("TWF", f"the window end must be after its start ({t1:g} <= {t0:g})")
    n = int(round((t1 - t0) / dt))
    if n < 16:
        raise c.error("DT", f"the window holds only {n} samples; make DT smaller or the window longer")
    if n > 2**24:
        raise c.error("DT", f"the window holds {n} samples (more than 2^24); make DT larger")
    return TimeWindow(t0, dt, n)


def _check_switches(deck: Deck, window: TimeWindow) -> None:
    """Every SWITCH's TOFF lies inside the TIMEF window, TW0 < TOFF < TWF (s): before it the
    simulation zone, after it the decay zone; with TOFF outside there is one zone only."""
    t0 = window.t0
    t1 = window.t0 + window.n * window.dt
    tf = deck.all("TIMEF")[0]
    sid = tf["SID"]
    for c in deck.all("SWITCH"):
        toff = c["TOFF"]
        if not t0 < toff < t1:
            side = "no decay zone after it" if toff >= t1 else "no simulation zone before it"
            raise c.error("TOFF", f"TOFF = {toff:g} s lies outside the TIMEF window {t0:g}..{t1:g} s "
                                  f"(TIMEF {sid} at {tf.file}:{tf.line}): there would be {side}; "
                                  "put TOFF inside the window, or lengthen the window (TWF)")


def force_samples(deck: Deck, c: Card, t: np.ndarray) -> tuple[np.ndarray, float]:
    """SCALE s(t_n) of one DFORCE card at the times ``t`` (s), and the end of its pulse (s).

    s(t) is OMCOS ``(1 - cos(2 pi (t - T1) / T2)) / 2`` or SINE ``sin(2 pi (t - T1) / T2)`` for
    T1 <= t <= T1 + T2 (0 outside), STEP ``1`` for t >= T1, TABLE (TABLED1 TID, linear, held
    flat beyond its ends) or RANDOM (a stationary Gaussian signal on T1 <= t <= T1 + T2 with the
    one-sided PSD TABRND1 TID, seeded by SEED: :mod:`.random_signal`). The force acts along
    +PHI(G,C) (deck units of force or moment).
    """
    typ, t1, t2 = c["TYPE"], c["T1"], c["T2"]
    if typ in ("OMCOS", "SINE"):
        if t2 <= 0:
            raise c.error("T2", f"{typ} needs a duration T2 > 0, got {t2:g}")
        inside = np.nonzero((t >= t1) & (t <= t1 + t2))[0]  # a pulse: the formula on its samples only
        arg = 2.0 * np.pi * (t[inside] - t1) / t2
        s = np.zeros(t.shape)
        s[inside] = 0.5 * (1.0 - np.cos(arg)) if typ == "OMCOS" else np.sin(arg)
        tend = t1 + t2
    elif typ == "STEP":
        s = (t >= t1).astype(float)
        tend = t1
    elif typ == "RANDOM":
        s = random_samples(deck, c, t)
        tend = t1 + t2
    else:
        tab = deck.find("TABLED1", c["TID"])
        if tab is None:
            raise c.error("TID", f"TYPE TABLE needs a TABLED1 {c['TID']}, which the deck does not have")
        x, y = table_arrays(tab)
        s = np.interp(t, x, y)
        nz = np.nonzero(np.abs(y) > 0)[0]
        tend = float(x[nz[-1]]) if nz.size else t1
    return c["SCALE"] * s, tend


def psd_table(deck: Deck, c: Card, field: str = "TID") -> tuple[np.ndarray, np.ndarray]:
    """f (Hz), G (units^2/Hz) of the TABRND1 that field ``field`` of card ``c`` names, checked."""
    tab = deck.find("TABRND1", c[field])
    if tab is None:
        raise c.error(field, f"TYPE RANDOM needs a TABRND1 {c[field]}, which the deck does not have")
    return table_arrays(tab, "F", "G", "frequencies")


def random_samples(deck: Deck, c: Card, t: np.ndarray) -> np.ndarray:
    """s(t_n) of a DFORCE TYPE RANDOM (unit SCALE): Gaussian, PSD TABRND1 TID on T1 <= t <= T1 + T2."""
    from .random_signal import gaussian_from_psd

    t1, t2 = c["T1"], c["T2"]
    if t2 <= 0:
        raise c.error("T2", f"RANDOM needs a duration T2 > 0, got {t2:g}")
    f, psd = psd_table(deck, c)
    inside = np.nonzero((t >= t1) & (t <= t1 + t2))[0]
    s = np.zeros(t.shape)
    if inside.size < 16:
        raise c.error("T2", f"the random signal covers only {inside.size} samples of the window; make T2 longer")
    dt = float(t[1] - t[0])
    s[inside] = gaussian_from_psd(inside.size, dt, seed=c["SEED"], f_tab=f, g_tab=psd)
    return s


def build(deck: Deck) -> Model:
    """Assemble the model of a typed deck; every inconsistency is a DeckError at its card."""
    st = build_structure(deck)
    aero = _aero(deck, st)
    ac = deck.one("AERO")
    if ac is None:
        if aero is not None:
            raise DeckError("aerodynamic cards need an AERO card (airspeed, density, reference chord)",
                            file=deck.path)
        V = rho = 0.0
        refc, mach = 1.0, 0.0
    else:
        V, rho, refc, mach = ac["V"], ac["RHO"], ac["REFC"], ac["MACH"]
    window = _window(deck)
    forces: list[ForceInput] = []
    if window is not None:
        t = window.time
        for c in deck.all("DFORCE"):
            row = st.row(c["G"], c["C"], c)
            s, tend = force_samples(deck, c, t)
            forces.append(ForceInput(c["SID"], (c["G"], c["C"]), row, s, tend))
    graph = build_graph(deck, st)
    if window is not None:
        _check_switches(deck, window)
    outgrids = []
    for c in deck.all("OUTGRID"):
        st.row(c["G"], c["C"], c)
        outgrids.append((c["G"], c["C"]))
    loops = [(c["NAME"], c["X"], c["Y"]) for c in deck.all("LOOP")]
    from .gust import build_gust

    gust = build_gust(deck, st, window.time if window is not None else None, V)
    return Model(deck, st, aero, V, rho, refc, mach, window, forces, graph, outgrids, loops,
                 loads=load_outputs(deck, st.n), gust=gust, initial=initial_conditions(deck, st.n))


def initial_conditions(deck: Deck, n: int) -> np.ndarray | None:
    """The MODEIC cards as a (2, n) array: row 0 the initial modal displacements, row 1 the
    velocities (per s), at TW0; None without MODEIC. A mode outside 1..n is a DeckError."""
    cards = deck.all("MODEIC")
    if not cards:
        return None
    ic = np.zeros((2, n))
    for c in cards:
        m = c["MID"]
        if not 1 <= m <= n:
            raise c.error("MID", f"mode {m} does not exist (the model has modes 1..{n})")
        ic[:, m - 1] = (c["Q0"], c["QD0"])
    return ic


def load_outputs(deck: Deck, n: int) -> list[tuple[str, np.ndarray]]:
    """The LOADOUT cards: (NAME, coefficients (n,)), the load being ``coefficients . xi``.

    The coefficients are the load per unit modal coordinate of each mode (e.g. a root bending
    moment: the root spring's moment in each mode shape); exactly one per mode.
    """
    out = []
    for c in deck.all("LOADOUT"):
        coef = np.array([g["C"] for g in c.groups()], dtype=float)
        if coef.size != n:
            raise c.error(None, f"LOADOUT {c['NAME']} gives {coef.size} coefficients; the model has {n} modes "
                                "(one coefficient per mode)")
        out.append((c["NAME"], coef))
    return out
