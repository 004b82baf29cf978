"""Declarations of the core cards: structure, tabulated aero, time, excitation,
the nonlinear block and outputs (``docs/deck-language.md``).

Each card is declared once; the parser, validation, ``--set`` addressing and
``docs/cards.md`` read these declarations.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

from typing import Any

from .spec import CardSpec, Field, Repeat, component, declare, id_field, nonnegative, positive, signal_name

_id = id_field


def _sig(name: str, doc: str, default: Any = ...) -> Field:
    if default is ...:
        return Field(name, "name", doc=doc, check=signal_name)
    return Field(name, "name", default=default, doc=doc, check=signal_name)


def _grid(name: str = "G", doc: str = "grid point id") -> Field:
    return id_field(name, doc)


def _comp(name: str = "C", doc: str = "component 1-6 (1-3 translations, 4-6 rotations)") -> Field:
    return Field(name, "int", doc=doc, check=component)


# --- modal structure -------------------------------------------------------

declare(CardSpec(
    "MODE", "A normal mode: GK = GENM (2 pi FREQ)^2, GM = GENM, GC = 2 ZETA GENM (2 pi FREQ) on the diagonal.",
    fields=(
        _id("MID", "mode number (modes are 1..n, all present)"),
        Field("FREQ", "real", doc="natural frequency, Hz", check=nonnegative),
        Field("GENM", "real", default=1.0, doc="generalized mass, must be > 0 (a mode of zero or negative "
              "mass is refused)", check=positive),
        Field("ZETA", "real", default=0.0, doc="modal damping ratio (fraction of critical)", check=nonnegative),
    ),
    key=("MID",), group="structure", example="MODE,1,2.5,1.0,0.02",
))

for _n, _what in (("GMASS", "generalized mass GM"), ("GSTIF", "generalized stiffness GK"),
                  ("GDAMP", "generalized damping GC")):
    declare(CardSpec(
        _n, f"Add VALUE to entry (I,J) of the {_what}, and to (J,I) when I != J: give one triangle "
        "of a symmetric matrix only. A deck that gives both (I,J) and (J,I) (a full matrix written out, as "
        "Nastran DMIG or ZAERO files may store it) is refused with both cards' lines, since adding both "
        "would double the coupling.",
        fields=(
            _id("I", "row mode number"),
            _id("J", "column mode number"),
            Field("VALUE", "real", doc="value added (units of the generalized matrix)"),
        ),
        key=("I", "J"), group="structure", example=f"{_n},1,2,0.05",
    ))

declare(CardSpec(
    "PHI", "Mode-shape row of DOF (G,C): its displacement in modes 1..n, d = PHI(G,C) . xi.",
    fields=(_grid(), _comp()),
    repeat=Repeat((Field("V", "real", doc="displacement of the DOF in mode j"),), min_groups=1),
    key=("G", "C"), group="structure", example="PHI,1,5,0.0,1.0",
))

declare(CardSpec(
    "CMASS2", "Scalar mass on DOF (G1,C1) or between (G1,C1) and (G2,C2): GM += M r^T r, "
              "r = PHI(G1,C1) - PHI(G2,C2). A negative M removes a fictitious mass.",
    fields=(
        _id("EID", "element id"),
        Field("M", "real", doc="mass (or inertia for a rotation), negative to remove a fictitious mass"),
        _grid("G1", "first grid"), _comp("C1", "first component"),
        Field("G2", "int", default=0, doc="second grid (0 or blank: grounded)", check=nonnegative),
        Field("C2", "int", default=0, doc="second component (0 or blank)", check=nonnegative),
    ),
    key=("EID",), group="structure", example="CMASS2,10,-50.0,1,5",
))

declare(CardSpec(
    "CELAS2", "Scalar spring on DOF (G1,C1) or between (G1,C1) and (G2,C2): GK += K r^T r.",
    fields=(
        _id("EID", "element id"),
        Field("K", "real", doc="stiffness (force/length or moment/rad)"),
        _grid("G1", "first grid"), _comp("C1", "first component"),
        Field("G2", "int", default=0, doc="second grid (0 or blank: grounded)", check=nonnegative),
        Field("C2", "int", default=0, doc="second component (0 or blank)", check=nonnegative),
    ),
    key=("EID",), group="structure", example="CELAS2,20,2.0E3,1,5",
))

declare(CardSpec(
    "CONM2", "Concentrated mass at G: M on components 1-3, I11, I22, I33 on 4-6 (each like CMASS2 on the "
             "components of G that have a PHI row). CID 0, no offsets, no products of inertia.",
    fields=(
        _id("EID", "element id"),
        _grid("G", "grid point"),
        Field("CID", "int", default=0, doc="coordinate system (0 only)"),
        Field("M", "real", default=0.0, doc="mass (negative removes a fictitious mass)"),
        Field("X1", "real", default=0.0, doc="offset x (must be 0)"),
        Field("X2", "real", default=0.0, doc="offset y (must be 0)"),
        Field("X3", "real", default=0.0, doc="offset z (must be 0)"),
        Field("I11", "real", default=0.0, doc="inertia about x (component 4)", pos=10),
        Field("I21", "real", default=0.0, doc="product of inertia (must be 0)"),
        Field("I22", "real", default=0.0, doc="inertia about y (component 5)"),
        Field("I31", "real", default=0.0, doc="product of inertia (must be 0)"),
        Field("I32", "real", default=0.0, doc="product of inertia (must be 0)"),
        Field("I33", "real", default=0.0, doc="inertia about z (component 6)"),
    ),
    key=("EID",), group="structure", example="CONM2,30,1,0,0.0\n,0.0,0.0,-50.0",
))

# --- aerodynamics ----------------------------------------------------------

def _aero_post(values: dict[str, Any], card: Any) -> dict[str, Any]:
    """Warn when RHO > 2: no atmosphere in a usual unit system is denser; likely a Nastran AERO card."""
    if values.get("RHO") is not None and values["RHO"] > 2.0:
        import logging

        where = f"{getattr(card, 'file', '')}:{getattr(card, 'line', '')}"
        logging.getLogger("dynresp.deck").warning(
            f"{where}: AERO RHO = {values['RHO']:g} is denser than any atmosphere (> 2): this project's AERO "
            "is ACSID V RHO REFC MACH, Nastran's is ACSID VELOCITY REFC RHOREF (a pasted Nastran card puts "
            "REFC in RHO)")
    return values


declare(CardSpec(
    "AERO", "Flight condition: airspeed, density and reference chord. q = RHO V^2 / 2, k = omega REFC / (2 V).",
    fields=(
        Field("ACSID", "int", default=0, doc="aerodynamic coordinate system (ignored)"),
        Field("V", "real", doc="airspeed", check=positive),
        Field("RHO", "real", doc="air density", check=positive),
        Field("REFC", "real", doc="reference chord (k = omega REFC / (2 V))", check=positive),
        Field("MACH", "real", default=0.0, doc="Mach number (informative; selects DLM tables)",
              check=nonnegative),
    ),
    unique=True, group="aero", example="AERO,0,60.0,1.225,1.0,0.0", post=_aero_post,
))

declare(CardSpec(
    "QHHFILE", "Generalized aerodynamic force table: HDF5 with datasets k (nk) and qhh (nk, n, n), complex.",
    fields=(Field("PATH", "str", doc="file path, relative to the file holding the card"),),
    unique=True, group="aero", example="QHHFILE,qhh_jones.h5",
))

declare(CardSpec(
    "QHH", "One inline entry of the Q table: Q(ik)[I,J] = RE + i IM.",
    fields=(
        Field("K", "real", doc="reduced frequency", check=nonnegative),
        _id("I", "row mode"), _id("J", "column mode"),
        Field("RE", "real", default=0.0, doc="real part"),
        Field("IM", "real", default=0.0, doc="imaginary part"),
    ),
    key=("K", "I", "J"), group="aero", example="QHH,0.0,1,2,-6.28,0.0",
))

# --- time and excitation ----------------------------------------------------

declare(CardSpec(
    "TIMEF", "Time window [TW0, TWF) sampled every DT: t_n = TW0 + n DT, n = 0 .. round((TWF-TW0)/DT) - 1.",
    fields=(
        _id("SID", "set id"),
        Field("TW0", "real", default=0.0, doc="start time, s"),
        Field("TWF", "real", doc="end time, s (exclusive)"),
        Field("DT", "real", doc="time step, s", check=positive),
        Field("DIVLIM", "real", default=1.0e6, check=positive,
              doc="early stop: the march stops (status divergent) once a sensor exceeds DIVLIM times its "
                  "peak over the forced part (dimensionless)"),
    ),
    key=("SID",), group="time", example="TIMEF,1,0.0,4.096,0.001",
))

declare(CardSpec(
    "MODEIC", "Initial condition of mode MID at TW0: modal displacement Q0 and velocity QD0 (the structure is "
              "at rest before TW0). It enters as the equivalent generalized impulse "
              "GM (QD0 delta + Q0 delta') + GC Q0 delta at TW0 (docs/excitation.md).",
    fields=(_id("MID", "mode number"),
            Field("Q0", "real", default=0.0, doc="initial modal displacement (modal coordinate units)"),
            Field("QD0", "real", default=0.0, doc="initial modal velocity (modal coordinate units per s)")),
    key=("MID",), linear_block=False, group="time", example="MODEIC,1,0.0,0.05",
))

declare(CardSpec(
    "DFORCE", "External force on DOF (G,C): generalized force += PHI(G,C)^T SCALE s(t).",
    fields=(
        _id("SID", "force id"),
        _grid(), _comp(),
        Field("SCALE", "real", default=1.0, doc="amplitude (force or moment units)"),
        Field("TYPE", "choice", doc="time function", choices=("OMCOS", "SINE", "STEP", "TABLE", "RANDOM")),
        Field("T1", "real", default=0.0, doc="start time, s"),
        Field("T2", "real", default=0.0, doc="duration (OMCOS, SINE, RANDOM), s"),
        Field("TID", "int", default=0, doc="TABLED1 id (TYPE TABLE) or TABRND1 id (TYPE RANDOM)"),
        Field("SEED", "int", default=1, pos=10, check=nonnegative,
              doc="seed of the random generator (TYPE RANDOM): the same seed gives the same signal"),
    ),
    key=("SID",), linear_block=False, group="time", example="DFORCE,1,1,5,10.0,OMCOS,0.0,0.078",
))

declare(CardSpec(
    "GUST", "A vertical gust w_g(t) (positive up) at x = 0, reaching a point at x (aft) at t + x/V; it acts "
            "through the aerodynamic gust column. ONECOS: w_g = WG (1 - cos(2 pi V (t - T1) / LG)) / 2 for "
            "0 <= V (t - T1) <= LG. DRYDEN / VKARMAN: stationary turbulence of rms WG and scale length LG on "
            "T1 <= t <= T1 + T2, seeded by SEED. Several GUST cards add.",
    fields=(
        _id("SID", "gust id"),
        Field("TYPE", "choice", doc="ONECOS, DRYDEN or VKARMAN", choices=("ONECOS", "DRYDEN", "VKARMAN")),
        Field("WG", "real", doc="ONECOS: peak gust velocity; DRYDEN, VKARMAN: rms sigma_w (velocity units)"),
        Field("LG", "real", doc="ONECOS: gust length; DRYDEN, VKARMAN: scale length L (length units)",
              check=positive),
        Field("T1", "real", default=0.0, doc="time the gust reaches x = 0 (ONECOS), or start (turbulence), s"),
        Field("T2", "real", default=0.0, doc="duration of the turbulence, s"),
        Field("SEED", "int", default=1, doc="seed of the turbulence's random generator", check=nonnegative),
    ),
    key=("SID",), group="time", example="GUST,1,ONECOS,2.0,20.0,0.1",
))

declare(CardSpec(
    "TABLED1", "A table y(x), linear interpolation, held flat beyond its ends.",
    fields=(_id("TID", "table id"),),
    repeat=Repeat((Field("X", "real", doc="abscissa (strictly increasing)"),
                   Field("Y", "real", doc="ordinate")), min_groups=1, end="ENDT", pos=10),
    key=("TID",), linear_block=False, group="time", example="TABLED1,1\n,0.0,1.0,0.01,0.5,ENDT",
))

declare(CardSpec(
    "TABRND1", "A one-sided power spectral density G(f): f in Hz, G in units^2/Hz, linear interpolation, "
               "0 outside [f1, fn].",
    fields=(_id("TID", "table id"),),
    repeat=Repeat((Field("F", "real", doc="frequency, Hz (strictly increasing, >= 0)", check=nonnegative),
                   Field("G", "real", doc="one-sided PSD, units^2/Hz", check=nonnegative)),
                  min_groups=2, end="ENDT", pos=10),
    key=("TID",), group="time", example="TABRND1,7\n,0.0,1.0,50.0,1.0,ENDT",
))

# --- nonlinear block -------------------------------------------------------

declare(CardSpec(
    "SENSOR", "Signal NAME = displacement (DISP), velocity (VELO) or acceleration (ACCE) of DOF (G,C).",
    fields=(_sig("NAME", "signal name"), _grid(), _comp(),
            Field("TYPE", "choice", default="DISP", doc="DISP, VELO or ACCE", choices=("DISP", "VELO", "ACCE"))),
    key=("NAME",), group="nonlinear", example="SENSOR,TH,1,5",
))
declare(CardSpec(
    "GAIN", "NAME = K * IN.",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"), Field("K", "real", doc="gain")),
    key=("NAME",), linear_block=False, group="nonlinear", example="GAIN,CANCEL,TH,2.0E3",
))
declare(CardSpec(
    "SUM", "NAME = S1 IN1 + S2 IN2 + ...",
    fields=(_sig("NAME", "signal name"),),
    repeat=Repeat((_sig("IN", "input signal"), Field("S", "real", default=1.0, doc="factor")), min_groups=1),
    key=("NAME",), linear_block=False, group="nonlinear", example="SUM,MT,CANCEL,1.0,MACT,-1.0",
))
declare(CardSpec(
    "SWITCH", "NAME = IN for t < TOFF, 0 for t >= TOFF (the end of the simulation zone).",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"), Field("TOFF", "real", doc="switch-off time, s")),
    key=("NAME",), linear_block=False, group="nonlinear", example="SWITCH,SW,MT,2.0",
))
declare(CardSpec(
    "NLGAIN", "NAME = G(IN) * IN, G read from TABLED1 TID at IN (a softening gain falls with amplitude).",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"), _id("TID", "TABLED1 id of G(IN)")),
    key=("NAME",), linear_block=False, group="nonlinear", example="NLGAIN,MACT,TH,5",
))
declare(CardSpec(
    "NLTABLE", "NAME = T(IN), TABLED1 TID read at IN (a measured characteristic).",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"), _id("TID", "TABLED1 id")),
    key=("NAME",), linear_block=False, group="nonlinear", example="NLTABLE,MACT,TH,6",
))
declare(CardSpec(
    "SLIDER", "Maxwell slip model: m_j(n) = clip(m_j(n-1) + Kj (IN(n) - IN(n-1)), -Fj, Fj), output sum_j m_j.",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal")),
    repeat=Repeat((Field("K", "real", doc="element stiffness"),
                   Field("F", "real", doc="element slip force (> 0)", check=positive)), min_groups=1),
    key=("NAME",), linear_block=False, group="nonlinear", example="SLIDER,MHYS,TH,800.,2.0,600.,4.0",
))
declare(CardSpec(
    "FREEPLAY", "NAME = K (IN - GAP/2) above GAP/2, K (IN + GAP/2) below -GAP/2, 0 inside.",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"), Field("K", "real", doc="stiffness"),
            Field("GAP", "real", doc="total gap width", check=nonnegative)),
    key=("NAME",), linear_block=False, group="nonlinear", example="FREEPLAY,MFP,TH,2.0E3,0.01",
))
declare(CardSpec(
    "NLCUBIC", "NAME = K1 IN + K3 IN^3 (a cubic spring: K3 > 0 hardens, K3 < 0 softens).",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"),
            Field("K1", "real", doc="linear stiffness (output units per input unit)"),
            Field("K3", "real", doc="cubic stiffness (output units per input unit cubed)")),
    key=("NAME",), linear_block=False, group="nonlinear", example="NLCUBIC,MCUB,TH,2.0E3,5.0E6",
))
declare(CardSpec(
    "USERFUN", "A user element: TARGET 'package.module:Name' built once as Name(P1, P2, ...), "
               "evaluate(t, x) per trial and commit(t, x) per accepted step.",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal"),
            Field("TARGET", "str", doc="package.module:Name, importable from the deck's folder or sys.path")),
    repeat=Repeat((Field("P", "any", doc="parameter passed to the constructor"),)),
    key=("NAME",), linear_block=False, group="nonlinear", example="USERFUN,MUSR,TH,bilinear:Bilinear,2.0E3,0.01,500.",
))
declare(CardSpec(
    "SIGNAL", "NAME = TABLED1 TID read at t: a commanded signal (a fin command, a slow sweep). Under a PRELOAD "
              "it is the increment over its value at the start of the window, like every signal.",
    fields=(_sig("NAME", "signal name"), _id("TID", "TABLED1 id of the command: x = time, s; y = the command, "
                                                    "units of its use")),
    key=("NAME",), linear_block=False, group="nonlinear", example="SIGNAL,CMD,7",
))
declare(CardSpec(
    "TFUNC", "NAME = H(s) IN, H(s) = (B0 + B1 s + ... + Bm s^m) / (A0 + A1 s + ... + Am s^m), zero initial "
             "state (servo dynamics, a control law). Coefficients in ascending powers of s (s in 1/s), one "
             "(B, A) pair per power; the highest A must not be 0 (proper H). Discretized exactly for a "
             "piecewise-linear input (first-order hold), see docs/excitation.md.",
    fields=(_sig("NAME", "signal name"), _sig("IN", "input signal")),
    repeat=Repeat((Field("B", "real", doc="numerator coefficient of s^(j-1) (output units s^(j-1) per input unit)"),
                   Field("A", "real", doc="denominator coefficient of s^(j-1) (s^(j-1))")), min_groups=1),
    key=("NAME",), linear_block=False, group="nonlinear", example="TFUNC,SERVO,CMD,3.95E4,3.95E4,0.0,281.,0.0,1.0",
))
declare(CardSpec(
    "PRELOAD", "Static initial load: SIG loaded monotonically from 0 to VALUE (or until signal ELEM reaches "
               "VALUE); every signal is then the increment over that static state.",
    fields=(_sig("SIG", "the loaded signal (e.g. the hinge-rotation sensor)"),
            Field("VALUE", "real", doc="static value of SIG, or of ELEM when ELEM is given"),
            _sig("ELEM", "optional signal whose static value is VALUE (a preload given as a moment)", None)),
    key=("SIG",), linear_block=False, group="nonlinear", example="PRELOAD,TH,0.01",
))
declare(CardSpec(
    "ACTUATOR", "Closes the loop: generalized force += PHI(G,C)^T SCALE SIG(t).",
    fields=(_id("AID", "actuator id"), _grid(), _comp(), _sig("SIG", "signal applied"),
            Field("SCALE", "real", default=1.0, doc="factor")),
    key=("AID",), group="nonlinear", example="ACTUATOR,1,1,5,SW",
))

# --- outputs ---------------------------------------------------------------

declare(CardSpec(
    "OUTGRID", "Write the time history of DOF (G,C) to /outputs/G_C.",
    fields=(_grid(), _comp()), key=("G", "C"), linear_block=False, group="output", example="OUTGRID,1,3",
))
declare(CardSpec(
    "LOADOUT", "A load recovered from the modal response, L(t) = C1 xi_1 + ... + Cn xi_n (one coefficient per "
               "mode), written to /outputs/NAME and plotted with the sensors.",
    fields=(_sig("NAME", "load name (the output dataset)"),),
    repeat=Repeat((Field("C", "real", doc="load per unit modal coordinate of mode j (load units)"),),
                  min_groups=1, pos=10),
    key=("NAME",), group="output", example="LOADOUT,HINGE\n,4557.9,-74.5",
))
declare(CardSpec(
    "LOOP", "Write the hysteresis loop Y(X) of two signals over the simulation zone.",
    fields=(_sig("NAME", "loop name"), _sig("X", "signal on the x axis"), _sig("Y", "signal on the y axis")),
    key=("NAME",), linear_block=False, group="output", example="LOOP,HYST,TH,MACT",
))
