"""Declarations of the linear-flutter cards: FLUTTER, FLFACT and STRIPTH (``docs/deck-language.md``).

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .spec import CardSpec, Field, Repeat, component, declare, id_field, positive

_id = id_field


def _hinge(v: Any) -> str | None:
    return None if -1.0 < v < 1.0 else "must lie on the chord, -1 < HINGE < 1 (semi-chords aft of mid-chord)"


def expand_flfact(vals: Sequence[Any]) -> list[float]:
    """The values of an FLFACT list: ``V1 V2 ...`` or ``V1 THRU VN N`` (N >= 2 evenly spaced values).

    Raises ValueError with a short reason for a malformed list.
    """
    vals = [v for v in vals if v is not None]
    if not vals:
        raise ValueError("needs at least one value")
    words = [i for i, v in enumerate(vals) if isinstance(v, str)]
    if not words:
        return [float(v) for v in vals]
    if words != [1] or str(vals[1]).upper() != "THRU":
        bad = vals[words[0]]
        raise ValueError(f"expected numbers, or V1 THRU VN N; got {bad!r} as value {words[0] + 1}")
    if len(vals) != 4:
        raise ValueError("the THRU form is V1 THRU VN N (four fields)")
    v1, vn, n = vals[0], vals[2], vals[3]
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise ValueError(f"V1 THRU VN N: N must be an integer >= 2, got {n!r}")
    v1, vn = float(v1), float(vn)
    return [v1 + (vn - v1) * i / (n - 1) for i in range(n)]


def _flfact_post(values: dict[str, Any], card: Any) -> dict[str, Any]:
    """Check the FLFACT list (``V1 V2 ...`` or ``V1 THRU VN N``) at load time."""
    try:
        expand_flfact([g["F"] for g in card.groups()])
    except ValueError as e:
        raise card.error(None, str(e)) from None
    return values


declare(CardSpec(
    "FLUTTER",
    "Linear flutter analysis: METHOD PK (Nastran p-k), G (Chen's g-method), K, or PKNL (Nastran's p-k "
    "over matched points: the i-th airspeed of VELID with the i-th density ratio of DENS, times AERO's RHO, "
    "which serves as Nastran's RHOREF; not a cross product); airspeeds from the FLFACT VELID; density "
    "and REFC from AERO. K with LIST K, and KE: VELID lists reduced frequencies, as Nastran's K and KE.",
    fields=(
        _id("SID", "flutter set id"),
        Field("METHOD", "choice", default="PK", choices=("PK", "G", "K", "PKNL", "KE"),
              doc="PK (p-k), G (g-method, damping perturbation), K (V-g) or PKNL (p-k over matched "
                  "density/airspeed points, each root continued from the previous point) or KE (K over the reduced "
                  "frequencies of VELID)"),
        _id("VELID", "SID of the FLFACT that lists the airspeeds"),
        Field("NVALUE", "int", default=None, doc="number of roots reported, lowest in-vacuo frequency first "
              "(default all)", check=positive),
        Field("EPS", "real", default=1e-6, doc="convergence tolerance on each root's reduced frequency "
              "(relative)", check=positive),
        Field("DENS", "int", default=None, doc="PKNL: SID of the FLFACT of density ratios to AERO's RHO "
              "(Nastran's RHOREF), one per airspeed of VELID", check=positive),
        Field("MACHID", "int", default=None, doc="PKNL: SID of the FLFACT of Mach numbers, one per airspeed "
              "(informative: the aerodynamics are AERO's; a Mach other than AERO's MACH is a warning)",
              check=positive),
        Field("LIST", "choice", default="V", choices=("V", "K"), doc="what VELID lists: V airspeeds, K "
              "reduced frequencies k = omega REFC / (2 V) (Nastran's K method; METHOD K or KE only, KE always K)"),
    ),
    key=("SID",), linear_block=False, group="flutter", example="FLUTTER,1,PK,10",
))

declare(CardSpec(
    "FLFACT",
    "A list of values (airspeeds for FLUTTER): F1 F2 ... or F1 THRU FN N (N evenly spaced values).",
    fields=(_id("SID", "list id"),),
    repeat=Repeat((Field("F", "any", doc="a value, or THRU in the second position"),), min_groups=1),
    key=("SID",), linear_block=False, group="flutter", post=_flfact_post, example="FLFACT,10,40.0,THRU,100.0,61",
))


def _stripth_post(values: dict[str, Any], card: Any) -> dict[str, Any]:
    """Check the STRIPTH DOFs: the flap fields all or none, the three DOFs distinct."""
    flap = [values.get(f) for f in ("GB", "CB", "HINGE")]
    given = [v is not None for v in flap]
    if any(given) and not all(given):
        missing = next(f for f, g in zip(("GB", "CB", "HINGE"), given, strict=True) if not g)
        raise card.error(missing, "a flap needs GB, CB and HINGE (all three, or none)")
    if all(given) and (values["GB"], values["CB"]) in ((values["GH"], values["CH"]),
                                                      (values["GA"], values["CA"])):
        raise card.error("GB", "the flap DOF must differ from the plunge and pitch DOFs")
    if (values["GH"], values["CH"]) == (values["GA"], values["CA"]):
        raise card.error("GA", "the pitch DOF must differ from the plunge DOF")
    return values


declare(CardSpec(
    "STRIPTH",
    "A 2-D strip with Theodorsen's exact incompressible aerodynamics (C(k) from Hankel functions): "
    "semi-chord B, elastic axis A semi-chords aft of mid-chord, span WIDTH; plunge DOF (GH,CH): the "
    "displacement of the elastic axis, positive down; pitch DOF (GA,CA) positive nose-up about the elastic "
    "axis; optional flap DOF (GB,CB), hinged HINGE semi-chords aft of mid-chord: the flap angle relative to "
    "the airfoil's chord (not to the airstream; the flap's incidence is pitch + flap), trailing edge down "
    "(Theodorsen's convention). Added through the mode shapes to any tabulated Q.",
    fields=(
        _id("SID", "strip id"),
        Field("B", "real", doc="semi-chord", check=positive),
        Field("A", "real", default=0.0, doc="elastic axis, semi-chords aft of mid-chord"),
        Field("WIDTH", "real", doc="span of the strip", check=positive),
        Field("GH", "int", doc="plunge DOF grid: elastic-axis displacement, positive down", check=positive),
        Field("CH", "int", doc="plunge DOF component", check=component),
        Field("GA", "int", doc="pitch DOF grid (positive nose-up)", check=positive),
        Field("CA", "int", doc="pitch DOF component", check=component),
        Field("GB", "int", default=None, doc="flap DOF grid: flap angle relative to the airfoil chord, "
              "trailing edge down, optional", check=positive,
              pos=10),
        Field("CB", "int", default=None, doc="flap DOF component", check=component),
        Field("HINGE", "real", default=None, doc="flap hinge, semi-chords aft of mid-chord", check=_hinge),
        Field("X", "real", default=0.0, doc="streamwise position of the mid-chord (gust phase lag x/V), "
              "length units"),
    ),
    key=("SID",), group="aero",
    post=_stripth_post,
    example="STRIPTH,1,0.5,-0.2,1.0,1,3,1,5",
))
