"""Declarations of the doublet-lattice cards: GRID, CAERO1, AEFACT, SET1, SPLINE1, SPLINE2, MKAERO1, AEROS.

The layouts are Nastran's (field positions included), so a Nastran aero model pastes in.
The cards feed :mod:`dynresp_py.aero.dlm`, which computes the generalized aerodynamic
forces ``Q(ik)`` of the deck's modes with DLR's panelaero (doublet-lattice method) and
a thin-plate surface spline from the structural grids to the aerodynamic boxes.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

from typing import Any

from .spec import CardSpec, Field, Repeat, declare, nonnegative, positive


def _zero_only(what: str):
    def check(v: Any) -> str | None:
        return None if v == 0 else f"only {what} 0 (the basic system) is supported"

    return check


def _symmetry(v: Any) -> str | None:
    return None if v in (-1, 0, 1) else "must be -1 (antisymmetric), 0 (none) or 1 (symmetric)"


def _nonneg_int(name: str, doc: str) -> Field:
    return Field(name, "int", default=0, doc=doc, check=nonnegative)


# --- structural points -------------------------------------------------------

declare(CardSpec(
    "GRID", "A structural grid point in the basic coordinate system: the point whose PHI rows "
            "(components 1-3: translations x, y, z) the SPLINE1 surface spline carries to the "
            "aerodynamic boxes.",
    fields=(
        Field("ID", "int", doc="grid point id (the G of its PHI cards)", check=positive),
        Field("CP", "int", default=0, doc="coordinate system of X1-X3 (0 only)", check=_zero_only("CP")),
        Field("X1", "real", default=0.0, doc="x, basic system (x is the flow direction, aft positive)"),
        Field("X2", "real", default=0.0, doc="y, basic system (spanwise, right wing positive)"),
        Field("X3", "real", default=0.0, doc="z, basic system (up positive)"),
        Field("CD", "int", default=0, doc="displacement coordinate system (0 only: PHI rows are basic)",
              check=_zero_only("CD")),
        Field("PS", "int", default=0, doc="permanent constraints (ignored: the modes are given)",
              check=nonnegative),
        Field("SEID", "int", default=0, doc="superelement id (ignored)", check=nonnegative),
    ),
    key=("ID",), group="dlm", example="GRID,101,,0.0,0.0,0.0",
))

# --- aerodynamic panels --------------------------------------------------------

declare(CardSpec(
    "CAERO1", "A flat trapezoidal lifting surface divided into doublet-lattice boxes. Points 1 (leading "
              "edge, inboard) and 4 (leading edge, outboard) with the streamwise chords X12 and X43 define "
              "it; boxes are numbered EID, EID+1, ... chordwise first, then strip by strip from side 1-2 "
              "to side 4-3. Points 1 and 4 may be given in either order across the span: every box is "
              "oriented with its normal up (a vertical surface keeps the normal x-axis x (point 4 - "
              "point 1)). Every box interacts with every other (IGID and PAERO1 are not needed).",
    fields=(
        Field("EID", "int", doc="element id = id of its first box", check=positive),
        Field("PID", "int", default=0, doc="PAERO1 id (not needed; ignored)", check=nonnegative),
        Field("CP", "int", default=0, doc="coordinate system of points 1 and 4 (0 only)",
              check=_zero_only("CP")),
        _nonneg_int("NSPAN", "number of equal spanwise boxes (0 or blank: use LSPAN)"),
        _nonneg_int("NCHORD", "number of equal chordwise boxes (0 or blank: use LCHORD)"),
        _nonneg_int("LSPAN", "AEFACT id of the spanwise division points (fractions 0..1) when NSPAN=0"),
        _nonneg_int("LCHORD", "AEFACT id of the chordwise division points (fractions 0..1) when NCHORD=0"),
        Field("IGID", "int", default=1, doc="interference group (ignored: all boxes interact)"),
        Field("X1", "real", default=0.0, doc="x of point 1 (leading edge, side 1-2)", pos=10),
        Field("Y1", "real", default=0.0, doc="y of point 1"),
        Field("Z1", "real", default=0.0, doc="z of point 1"),
        Field("X12", "real", doc="streamwise chord at side 1-2 (> 0)", check=positive),
        Field("X4", "real", default=0.0, doc="x of point 4 (leading edge, side 4-3)"),
        Field("Y4", "real", default=0.0, doc="y of point 4"),
        Field("Z4", "real", default=0.0, doc="z of point 4"),
        Field("X43", "real", doc="streamwise chord at side 4-3 (> 0)", check=positive),
    ),
    key=("EID",), group="dlm",
    example="CAERO1,1001,1,0,8,4\n,0.0,0.0,0.0,1.8288,0.0,6.096,0.0,1.8288",
))

declare(CardSpec(
    "PAERO1", "Nastran's CAERO1 property (the bodies interfering with the panels). Accepted so that a "
              "Nastran aero model pastes in, and ignored: every box interacts with every other, and bodies "
              "are not modelled.",
    fields=(Field("PID", "int", doc="property id (CAERO1 PID)", check=positive),),
    repeat=Repeat((Field("B", "int", doc="CAERO2 body id (ignored)", check=nonnegative),), min_groups=0),
    key=("PID",), group="dlm", example="PAERO1,1001",
))

declare(CardSpec(
    "AEFACT", "A list of real numbers: for CAERO1 LSPAN / LCHORD, the division points of the boxes as "
              "fractions of the span (side 1-2 to side 4-3) or of the chord, from 0.0 to 1.0, increasing.",
    fields=(Field("SID", "int", doc="list id", check=positive),),
    repeat=Repeat((Field("D", "real", doc="value (a division point 0..1 for CAERO1)"),), min_groups=2),
    key=("SID",), group="dlm", example="AEFACT,10,0.0,0.1,0.3,0.6,1.0",
))

# --- spline ------------------------------------------------------------------------


def _set1_post(values: dict[str, Any], card: Any) -> dict[str, Any]:
    """Check the ``G1 THRU G2`` syntax of SET1 (the list is expanded by :func:`set1_ids`)."""
    set1_ids(values)
    return values


def set1_ids(values: dict[str, Any]) -> list[int]:
    """The grid ids of a SET1 card's values (``G1 G2 ...`` with ``A THRU B`` ranges), in order.

    Raises ValueError with a short reason on a malformed list.
    """
    items: list[Any] = []
    j = 1
    while f"G{j}" in values:
        v = values[f"G{j}"]
        if v is not None:
            items.append(v)
        j += 1
    out: list[int] = []
    i = 0
    while i < len(items):
        v = items[i]
        if isinstance(v, str) and v.strip().upper() == "THRU":
            nxt = items[i + 1] if i + 1 < len(items) else None
            if not out or not isinstance(nxt, int) or isinstance(nxt, bool):
                raise ValueError("THRU must stand between two grid ids (G1 THRU G2)")
            a, b = out[-1], items[i + 1]
            if b <= a:
                raise ValueError(f"{a} THRU {b}: the second id must be larger")
            out.extend(range(a + 1, b + 1))
            i += 2
            continue
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise ValueError(f"expected a positive grid id or THRU, got {v!r}")
        out.append(v)
        i += 1
    if not out:
        raise ValueError("the set is empty")
    return out


declare(CardSpec(
    "SET1", "A set of grid points (for SPLINE1 SETG): ids G1 G2 ..., or ranges 'G1 THRU G2' (every grid "
            "of the range must exist).",
    fields=(Field("SID", "int", doc="set id", check=positive),),
    repeat=Repeat((Field("G", "any", doc="grid id, or THRU between two ids"),), min_groups=1),
    key=("SID",), group="dlm", post=_set1_post, example="SET1,1,101,THRU,112",
))

declare(CardSpec(
    "SPLINE1", "A surface spline (thin-plate / infinite-plate spline, r^2 log r with a linear part, scipy's "
               "RBFInterpolator) from the displacements normal to the CAERO1 plane of the SETG grids to "
               "boxes BOX1..BOX2 of CAERO1 CAERO: displacements at the boxes' load points (quarter chord) "
               "and displacements and streamwise slopes at their control points (three-quarter chord). "
               "The grids must not all lie on one line (a beam: add points fore and aft of the axis "
               "moving rigidly with it).",
    fields=(
        Field("EID", "int", doc="spline id", check=positive),
        Field("CAERO", "int", doc="CAERO1 EID whose boxes the spline serves", check=positive),
        Field("BOX1", "int", doc="first box id (blank: the CAERO1's first box)", default=0,
              check=nonnegative),
        Field("BOX2", "int", doc="last box id (blank: the CAERO1's last box)", default=0, check=nonnegative),
        Field("SETG", "int", doc="SET1 id of the structural grids", check=positive),
        Field("DZ", "real", default=0.0, doc="smoothing (0: the spline passes through the grid values; "
                                            ">0: scipy RBFInterpolator's smoothing, a least-squares fit)",
              check=nonnegative),
        Field("METH", "choice", default="IPS", doc="IPS or TPS (both: the thin-plate spline)",
              choices=("IPS", "TPS")),
        Field("USAGE", "choice", default="BOTH", doc="BOTH, FORCE (loads only) or DISP (downwash only)",
              choices=("BOTH", "FORCE", "DISP")),
    ),
    key=("EID",), group="dlm", example="SPLINE1,1,1001,1001,1032,1",
))

declare(CardSpec(
    "SPLINE2", "A beam spline (Nastran's SPLINE2) from the SETG grids to boxes BOX1..BOX2 of CAERO1 CAERO. "
               "The beam lies along the spline axis: the line through (OX, OY, OZ) along (YX, YY, YZ), "
               "projected on the surface plane (Nastran: the y axis of system CID; this project has no "
               "coordinate systems in decks, so the axis is given in basic). Each grid gives its normal "
               "displacement w, its rotation about the spline's x axis (x = y x normal; theta_x = dw/dy, "
               "the bending slope) and about y (torsion: a point at +x moves by -theta_y x), from its PHI "
               "rows 1-6 (basic). Bending (EI) is a cubic between grids and linear beyond the end grids, "
               "torsion (GJ = EI / DTOR) linear between grids and constant beyond; chordwise arms are rigid.",
    fields=(
        Field("EID", "int", doc="spline id", check=positive),
        Field("CAERO", "int", doc="CAERO1 EID whose boxes the spline serves", check=positive),
        Field("BOX1", "int", doc="first box id (blank: the CAERO1's first box)", default=0, check=nonnegative),
        Field("BOX2", "int", doc="last box id (blank: the CAERO1's last box)", default=0, check=nonnegative),
        Field("SETG", "int", doc="SET1 id of the structural grids (at distinct stations along the axis)",
              check=positive),
        Field("DZ", "real", default=0.0, doc="linear attachment flexibility (0: through the grid "
                                            "displacements; > 0 smooths)", check=nonnegative),
        Field("DTOR", "real", default=1.0, doc="torsional flexibility ratio EI / GJ (> 0)", check=positive),
        Field("CID", "int", default=0, doc="coordinate system (0 only: give the axis in OX..YZ)",
              check=_zero_only("CID")),
        Field("DTHX", "real", default=0.0, pos=10, doc="attachment flexibility of the slope theta_x (0: rigid; "
                                                      "< 0: the slopes are not attached)"),
        Field("DTHY", "real", default=0.0, doc="attachment flexibility of the torsion theta_y (0: rigid; "
                                              "< 0: not attached, the spline has no torsion)"),
        Field("USAGE", "choice", default="BOTH", pos=13, doc="BOTH, FORCE (loads only) or DISP (downwash only)",
              choices=("BOTH", "FORCE", "DISP")),
        Field("OX", "real", default=0.0, doc="a point of the spline axis, basic x (this project's field)"),
        Field("OY", "real", default=0.0, doc="a point of the spline axis, basic y"),
        Field("OZ", "real", default=0.0, doc="a point of the spline axis, basic z"),
        Field("YX", "real", default=0.0, doc="direction of the spline axis, basic x component"),
        Field("YY", "real", default=1.0, doc="direction of the spline axis, basic y component"),
        Field("YZ", "real", default=0.0, doc="direction of the spline axis, basic z component"),
    ),
    key=("EID",), group="dlm",
    example="SPLINE2,2,1001,1001,1032,2,0.0,1.0,0\n,0.0,0.0,,BOTH,0.25,0.0,0.0,0.0\n,1.0,0.0",
))

# --- Mach numbers, reduced frequencies, symmetry ------------------------------------

declare(CardSpec(
    "MKAERO1", "Mach numbers (first line) and reduced frequencies k = omega REFC / (2 V) (continuation) at "
               "which the doublet-lattice Q(ik) is tabulated; several cards add. k = 0 is always added. "
               "The table is computed at AERO MACH when MKAERO1 lists it, else at MKAERO1's only Mach.",
    fields=tuple(Field(f"M{i}", "real", default=None, doc=f"Mach number {i} (>= 0; the doublet lattice needs M < 1, "
                 "PISTON above)", check=nonnegative)
                 for i in range(1, 9))
    + tuple(Field(f"K{i}", "real", default=None, doc=f"reduced frequency {i} (>= 0)", check=nonnegative,
                  pos=10 if i == 1 else None) for i in range(1, 9)),
    group="dlm", example="MKAERO1,0.0\n,0.001,0.05,0.1,0.2,0.4,0.7,1.0,1.5",
))

declare(CardSpec(
    "AEROS", "Reference values and symmetry of a half model. SYMXZ = 1: the CAERO1 surfaces are the right "
             "half of a configuration symmetric about the plane y = 0 moving symmetrically (the mirror "
             "half is added to the aerodynamics); -1: antisymmetric motion; 0: no mirror. REFC, when "
             "given, must equal AERO REFC (k is defined with AERO REFC).",
    fields=(
        Field("ACSID", "int", default=0, doc="aerodynamic coordinate system (0 only)",
              check=_zero_only("ACSID")),
        Field("RCSID", "int", default=0, doc="rigid-body reference system (ignored)"),
        Field("REFC", "real", default=None, doc="reference chord (must equal AERO REFC)", check=positive),
        Field("REFB", "real", default=None, doc="reference span (informative)", check=positive),
        Field("REFS", "real", default=None, doc="reference area (informative)", check=positive),
        Field("SYMXZ", "int", default=0, doc="symmetry about y = 0: 1, -1 or 0", check=_symmetry),
        Field("SYMXY", "int", default=0, doc="ground effect about z = 0 (0 only)", check=_zero_only("SYMXY")),
    ),
    unique=True, group="dlm", example="AEROS,0,0,1.8288,12.192,22.30,1",
))

# --- supersonic piston theory ---------------------------------------------------------


def _order(v: Any) -> str | None:
    return None if v in (1, 3) else "must be 1 (first-order piston theory) or 3 (third order, Ashley-Zartarian)"


def _gamma(v: Any) -> str | None:
    return None if v > 1.0 else "must be > 1 (ratio of specific heats)"


declare(CardSpec(
    "PISTON", "Supersonic piston-theory aerodynamics (AERO MACH > 1) in place of the doublet lattice on the "
              "CAERO1 boxes and/or of Theodorsen's theory on the STRIPTH strips. The lifting pressure on the "
              "mean surface is local: dp = (4 q / M) F (w / V), w = dz/dt + V dz/dx the normal velocity; "
              "ORDER 1: F = 1 (or M / sqrt(M^2 - 1) with MACHCORR YES); ORDER 3 (Ashley-Zartarian, with the "
              "PTHICK half-thickness slope t'): F = F1 + (GAMMA + 1)/2 M t' + (GAMMA + 1)/4 M^2 t'^2. Q(ik) "
              "is linear in ik, exact at every k.",
    fields=(
        Field("ORDER", "int", default=1, doc="1 (first order, flat plate) or 3 (third order with thickness)",
              check=_order),
        Field("MACHCORR", "choice", default="NO", choices=("NO", "YES"),
              doc="YES: the linear term scaled by M / sqrt(M^2 - 1) (Ackeret's steady lift slope)"),
        Field("GAMMA", "real", default=1.4, doc="ratio of specific heats (third order)", check=_gamma),
        Field("ON", "choice", default="ALL", choices=("ALL", "CAERO1", "STRIPTH"),
              doc="which aerodynamic elements piston theory replaces: ALL, CAERO1 only or STRIPTH only"),
    ),
    unique=True, group="dlm", example="PISTON,3,NO,1.4",
))


declare(CardSpec(
    "PTHICK", "Half-thickness distribution of a CAERO1 surface (or of a STRIPTH strip, KIND STRIPTH) for "
              "third-order piston theory, in ZAERO's PAFOIL7 layout: AEFACT XID lists chordwise stations in "
              "percent of the local chord (0 .. 100, increasing), AEFACT THR the half-thickness at side 1-2 "
              "in percent of the local chord at those stations, THT at side 4-3 (default THR); linear "
              "between stations and along the span. A symmetric section (camber is not modelled).",
    fields=(
        Field("ID", "int", doc="the CAERO1 EID (or the STRIPTH SID with KIND STRIPTH)", check=positive),
        Field("XID", "int", doc="AEFACT of the chordwise stations, percent chord", check=positive),
        Field("THR", "int", doc="AEFACT of the half-thickness at side 1-2 (root), percent chord",
              check=positive),
        Field("THT", "int", default=None, doc="AEFACT of the half-thickness at side 4-3 (tip), percent "
              "chord (default THR)", check=positive),
        Field("KIND", "choice", default="CAERO1", choices=("CAERO1", "STRIPTH"),
              doc="what ID names: a CAERO1 surface or a STRIPTH strip"),
    ),
    key=("ID",), group="dlm", example="PTHICK,1001,10,11",
))
