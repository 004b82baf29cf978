"""The typing layer (dynresp_py/deck/deck.py) against the card declarations.

Defaults, required fields, field types and the error message format
``file:line: CARD field N (NAME): ...``, repeated groups, duplicate IDs / entry keys /
unique cards, ``--set`` overrides on every declared field kind, and a property test:
any card rendered in free field (or fixed field) from random valid values reads back
to the same values.
"""

from __future__ import annotations

import re
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynresp_py.deck.cards import all_cards
from dynresp_py.deck.deck import Deck, loads_deck
from dynresp_py.deck.spec import REQUIRED, CardSpec, Field
from dynresp_py.errors import DeckError
from dynresp_py.overrides import parse_set_options

# The cards of deck.md that the core (this issue) owns; FLUTTER/FLFACT/STRIPTH and the DLM
# cards are declared by their own modules and covered by the property test below.
CORE = ("MODE", "GMASS", "GSTIF", "GDAMP", "PHI", "CMASS2", "CELAS2", "CONM2", "AERO", "QHHFILE", "QHH",
        "TIMEF", "DFORCE", "TABLED1", "SENSOR", "GAIN", "SUM", "SWITCH", "NLGAIN", "NLTABLE", "SLIDER",
        "FREEPLAY", "USERFUN", "PRELOAD", "ACTUATOR", "OUTGRID", "LOOP")

SPECS = all_cards()

# "file:line: CARD field N (NAME): message"
LOCATED = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+): (?P<card>[A-Z0-9_]+) field (?P<pos>\d+) "
                     r"\((?P<name>[A-Z0-9_]+)\): (?P<msg>.+)$")


def located(err: DeckError) -> dict[str, str]:
    m = LOCATED.match(str(err))
    assert m, f"message not in the form 'file:line: CARD field N (NAME): ...': {err}"
    return m.groupdict()


def one(text: str, name: str = "t.dat") -> Any:
    deck = loads_deck(text, filename=name)
    assert len(deck.cards) == 1
    return deck.cards[0]


# --- rendering a card from values (used by the default and property tests) -------------------


def _minimal(f: Field) -> str:
    """A valid text for a required field."""
    return {"int": "1", "real": "1.0", "name": "A1", "str": "x.h5", "any": "2", "choice": f.choices[0]
            if f.choices else "X"}[f.type]


def render_free(spec: CardSpec, texts: dict[int, str], split: bool = False) -> str:
    """One card in free field: ``texts`` maps card-field positions (2, 3, ...) to field text.

    ``split``: one physical line per logical line (fields 2-9, then '+'-marked lines of 8);
    otherwise a single long free-field line (it continues into the next logical lines).
    """
    last = max((p for p, t in texts.items() if t), default=1)   # no trailing blanks: a free-field
    items = [texts.get(p, "") for p in range(2, last + 1)]      # line ending with ',' continues
    if not split:
        return ",".join([spec.name, *items])
    lines = [",".join([spec.name, *items[:8]])]
    for j in range(8, len(items), 8):
        lines.append(",".join(["+", *items[j:j + 8]]))
    return "\n".join(lines)


def render_small(spec: CardSpec, texts: dict[int, str]) -> str:
    """Small fixed field: 8-column fields, continuation lines with a blank field 1."""
    last = max(texts) if texts else 1
    items = [texts.get(p, "") for p in range(2, last + 1)]
    for t in items:
        assert len(t) <= 8
    lines = []
    for j in range(0, max(len(items), 1), 8):
        head = spec.name if j == 0 else ""
        lines.append(head.ljust(8) + "".join(t.ljust(8) for t in items[j:j + 8]))
    return "\n".join(lines)


def minimal_texts(spec: CardSpec) -> dict[int, str]:
    texts: dict[int, str] = {}
    for pos, f in spec.field_positions():
        if f.default is REQUIRED:
            texts[pos] = _minimal(f)
    if spec.repeat is not None:
        start = spec.repeat_start()
        g = len(spec.repeat.fields)
        for j in range(max(spec.repeat.min_groups, 1)):
            for m, f in enumerate(spec.repeat.fields):
                texts[start + j * g + m] = str(float(j + 1)) if f.type == "real" else _minimal(f)
        if spec.repeat.end:
            texts[start + max(spec.repeat.min_groups, 1) * g] = spec.repeat.end
    return texts


# --- 1. every core card, required fields only: defaults applied --------------------------------


@pytest.mark.parametrize("name", CORE)
def test_core_card_declared_and_defaults_applied(name: str) -> None:
    spec = SPECS.get(name)
    assert spec is not None, f"{name} (deck.md) is not declared"
    card = one(render_free(spec, minimal_texts(spec)))
    assert card.name == name
    for pos, f in spec.field_positions():
        if f.default is not REQUIRED:
            assert card.values[f.name] == f.default, (name, f.name)
            assert card.positions[f.name] == pos
    if spec.repeat is not None:
        assert card.ngroups == max(spec.repeat.min_groups, 1)


@pytest.mark.parametrize("name", CORE)
def test_core_card_required_fields(name: str) -> None:
    """Blanking any required field is an error located at that field."""
    spec = SPECS[name]
    base = minimal_texts(spec)
    for pos, f in spec.field_positions():
        if f.default is not REQUIRED:
            continue
        texts = dict(base)
        texts[pos] = ""
        with pytest.raises(DeckError) as ei:
            loads_deck(render_free(spec, texts) + "\n", filename="req.dat")
        g = located(ei.value)
        assert (g["file"], g["line"], g["card"], g["pos"], g["name"]) == ("req.dat", "1", name, str(pos),
                                                                          f.name)
        assert "required field is blank" in g["msg"]


def test_deck_md_examples_of_the_message_format() -> None:
    text = "MODE,1,2.0\nPHI,1,1,1.0\n$ comment\nDFORCE,1,1,1,10.0,OMCS,0.0,0.1\n"
    with pytest.raises(DeckError) as ei:
        loads_deck(text, filename="fin.dat")
    assert str(ei.value) == ("fin.dat:4: DFORCE field 6 (TYPE): expected OMCOS, SINE, STEP, TABLE or "
                             "RANDOM, got 'OMCS'")
    assert (ei.value.file, ei.value.line, ei.value.card, ei.value.field) == ("fin.dat", 4, "DFORCE",
                                                                              "field 6 (TYPE)")


@pytest.mark.parametrize("text, pos, name, fragment", [
    ("MODE,1.5,2.0", 2, "MID", "expected an integer, got '1.5'"),         # int
    ("MODE,x,2.0", 2, "MID", "expected an integer, got 'x'"),
    ("MODE,0,2.0", 2, "MID", "must be > 0, got '0'"),                    # int with a check
    ("MODE,1,2.0x", 3, "FREQ", "expected a real number, got '2.0x'"),     # real
    ("MODE,1,-2.0", 3, "FREQ", "must be >= 0, got '-2.0'"),
    ("MODE,1,1-3", 3, "FREQ", "expected a real number, got '1-3'"),      # shorthand needs the point
    ("GAIN,G,IN,nan", 4, "K", "expected a real number"),
    ("GAIN,G,IN,1.+400", 4, "K", "expected a real number"),              # overflows
    ("SENSOR,1TH,1,5", 2, "NAME", "must be a signal name"),              # name
    ("SENSOR,TH,1,7", 4, "C", "must be a component 1-6"),
    ("SENSOR,TH,1,5,POS", 5, "TYPE", "expected DISP, VELO or ACCE, got 'POS'"),  # choice
    ("SLIDER,M,TH,1.0,0.0", 5, "F1", "must be > 0"),                      # repeated field check
    ("SUM,S,A,1.0,B,x", 6, "S2", "expected a real number, got 'x'"),
])
def test_field_type_errors(text: str, pos: int, name: str, fragment: str) -> None:
    with pytest.raises(DeckError) as ei:
        loads_deck("$ first line is a comment\n" + text + "\n", filename="types.dat")
    g = located(ei.value)
    assert (g["file"], g["line"], g["pos"], g["name"]) == ("types.dat", "2", str(pos), name)
    assert fragment in g["msg"]


def test_values_typed() -> None:
    deck = loads_deck("MODE,1,1.5-3,2.+4,.5\nSENSOR,th,1,5,velo\nQHHFILE,'dir with blanks/Q file.h5'\n"
                      "MODE,2,1.D3\n")
    m1, s, q, m2 = deck.cards
    assert m1.values == {"MID": 1, "FREQ": 1.5e-3, "GENM": 2e4, "ZETA": 0.5}
    assert isinstance(m1["MID"], int) and isinstance(m1["FREQ"], float)
    assert s.values == {"NAME": "TH", "G": 1, "C": 5, "TYPE": "VELO"}
    assert q["PATH"] == "dir with blanks/Q file.h5"
    assert m2["FREQ"] == 1e3


def test_too_many_values_and_location_on_continuation() -> None:
    with pytest.raises(DeckError) as ei:
        loads_deck("GAIN,G,IN,2.0\n+,9.0\n", filename="c.dat")
    assert str(ei.value).startswith("c.dat:2: GAIN field 10: unexpected value '9.0'")
    with pytest.raises(DeckError) as ei:
        loads_deck("PHI,1,1,1.0,2.0,3.0,4.0,5.0,6.0\n+,x\n", filename="c.dat")
    g = located(ei.value)
    assert (g["line"], g["pos"], g["name"]) == ("2", "10", "V7")
    with pytest.raises(DeckError) as ei:   # 7 values overflow line 1 into field 10: x is field 18
        loads_deck("PHI,1,1,1.0,2.0,3.0,4.0,5.0,6.0,7.0\n+,x\n", filename="c.dat")
    g = located(ei.value)
    assert (g["line"], g["pos"], g["name"]) == ("1", "11", "V8")
    assert "required field is blank" in g["msg"]


def test_unknown_card_suggests() -> None:
    with pytest.raises(DeckError) as ei:
        loads_deck("MODE,1,1.0\nSLIDR,M,TH,1.0,2.0\n", filename="u.dat")
    assert str(ei.value) == "u.dat:2: unknown card 'SLIDR' (did you mean SLIDER?)"


# --- 2. repeated groups --------------------------------------------------------------------------


def test_slider_groups() -> None:
    c = one("SLIDER,MHYS,TH,800.,2.0,600.,4.0\n")
    assert c.ngroups == 2
    assert c.groups() == [{"K": 800.0, "F": 2.0}, {"K": 600.0, "F": 4.0}]
    assert (c["K2"], c["F2"]) == (600.0, 4.0)
    assert c.positions["K2"] == 6 and c.positions["F2"] == 7
    with pytest.raises(DeckError) as ei:
        loads_deck("SLIDER,MHYS,TH\n", filename="s.dat")
    assert "needs at least 1 group(s) of K1 F1" in str(ei.value)
    with pytest.raises(DeckError) as ei:   # an incomplete last group: F2 required
        loads_deck("SLIDER,MHYS,TH,800.,2.0,600.\n", filename="s.dat")
    assert located(ei.value)["name"] == "F2"


def test_sum_groups_default_factor() -> None:
    c = one("SUM,MT,CANCEL,,MACT,-1.0,X\n")
    assert c.groups() == [{"IN": "CANCEL", "S": 1.0}, {"IN": "MACT", "S": -1.0}, {"IN": "X", "S": 1.0}]


def test_phi_row_over_continuations() -> None:
    vals = [float(j) / 8 for j in range(1, 13)]
    free = "PHI,101,5," + ",".join(map(repr, vals[:6])) + "\n+," + ",".join(map(repr, vals[6:])) + "\n"
    c = one(free)
    assert [g["V"] for g in c.groups()] == vals
    assert c.positions["V7"] == 10 and c.lines["V7"] == 2
    fixed = "PHI     101     5       " + "".join(repr(v).ljust(8) for v in vals[:6]) + "\n" + \
            "        " + "".join(repr(v).ljust(8) for v in vals[6:]) + "\n"
    assert one(fixed).values == c.values


def test_tabled1_list_and_endt() -> None:
    c = one("TABLED1,5\n,0.0,1.0,0.01,0.5,0.02,0.25,0.03,0.125\n,0.04,0.0,ENDT\n")
    assert c.groups() == [{"X": 0.0, "Y": 1.0}, {"X": 0.01, "Y": 0.5}, {"X": 0.02, "Y": 0.25},
                          {"X": 0.03, "Y": 0.125}, {"X": 0.04, "Y": 0.0}]
    assert c.lines["X5"] == 3 and c.positions["X5"] == 18
    # a short continuation line still fills its logical line (Nastran): the next one starts at 18
    with pytest.raises(DeckError) as ei:
        loads_deck("TABLED1,5\n,0.0,1.0,0.01,0.5\n,0.02,0.25,ENDT\n", filename="t.dat")
    assert located(ei.value)["name"] == "X3"
    with pytest.raises(DeckError) as ei:
        loads_deck("TABLED1,5\n,0.0,1.0,0.01,0.5\n", filename="t.dat")
    assert "the list must end with ENDT" in str(ei.value) and str(ei.value).startswith("t.dat:")
    with pytest.raises(DeckError) as ei:
        loads_deck("TABLED1,5\n,0.0,1.0,ENDT,0.5\n", filename="t.dat")
    assert "after ENDT" in str(ei.value)
    with pytest.raises(DeckError) as ei:   # the list starts at field 10
        loads_deck("TABLED1,5,0.0,1.0\n,ENDT\n", filename="t.dat")
    assert "before the list that starts at field 10" in str(ei.value)


def test_userfun_parameters_any_type() -> None:
    c = one("USERFUN,MUSR,TH,bilinear:Bilinear,2000,1.5-3,name,'two words'\n")
    assert c["TARGET"] == "bilinear:Bilinear"
    assert [g["P"] for g in c.groups()] == [2000, 1.5e-3, "name", "two words"]
    assert isinstance(c["P1"], int) and isinstance(c["P2"], float)
    assert one("USERFUN,MUSR,TH,m:K\n").groups() == []


# --- 3. duplicates --------------------------------------------------------------------------------


@pytest.mark.parametrize("text, fragment, line", [
    ("MODE,1,1.0\nMODE,1,2.0\n", "MODE field 2 (MID): repeated MID=1 (first at d.dat:1)", 2),
    ("GAIN,G,A,1.0\nGAIN,g,B,2.0\n", "GAIN field 2 (NAME): repeated NAME=G", 2),
    ("PHI,1,5,1.0\nPHI,1,5,2.0\n", "PHI field 2 (G): repeated G=1 C=5", 2),
    ("GSTIF,1,2,1.0\nGSTIF,1,2,2.0\n", "GSTIF field 2 (I): repeated I=1 J=2", 2),
    ("QHH,0.0,1,1,1.0\nQHH,0.0,1,1,2.0\n", "QHH field 2 (K): repeated K=0.0 I=1 J=1", 2),
    ("OUTGRID,1,3\nOUTGRID,1,3\n", "OUTGRID field 2 (G): repeated G=1 C=3", 2),
    ("AERO,0,1.,1.,1.\n$\nAERO,0,2.,1.,1.\n", "AERO: appears twice (first at d.dat:1)", 3),
    ("QHHFILE,a.h5\nQHHFILE,b.h5\n", "QHHFILE: appears twice", 2),
])
def test_duplicates(text: str, fragment: str, line: int) -> None:
    with pytest.raises(DeckError) as ei:
        loads_deck(text, filename="d.dat")
    assert str(ei.value).startswith(f"d.dat:{line}: ")
    assert fragment in str(ei.value)


def test_entry_keys_that_differ_are_fine() -> None:
    deck = loads_deck("PHI,1,5,1.0\nPHI,1,3,2.0\nGSTIF,1,2,1.0\nGSTIF,2,1,1.0\nOUTGRID,1,3\nOUTGRID,1,5\n")
    assert len(deck.cards) == 6


# --- 4. overrides -----------------------------------------------------------------------------------

OVR_DECK = """\
MODE,1,2.0,1.0,0.01
MODE,2,5.0
AERO,0,60.0,1.225,1.0
QHHFILE,q.h5
TIMEF,1,0.0,4.0,0.001
DFORCE,1,1,5,10.0,OMCOS,0.0,0.078
TABLED1,3
,0.0,1.0,1.0,0.5,ENDT
SENSOR,TH,1,5
SLIDER,HYS,TH,800.,2.0,600.,4.0
SUM,MT,HYS,-1.0,TH,1.0
SWITCH,SW,MT,2.0
USERFUN,U,TH,bilinear:Bilinear,2000,0.01
PRELOAD,TH,0.01
ACTUATOR,1,1,5,SW
LOOP,HYST,TH,HYS
"""


@pytest.fixture(scope="module")
def ovr_deck() -> Deck:
    return loads_deck(OVR_DECK, filename="ovr.dat")


@pytest.mark.parametrize("addr, value, card, field, expected", [
    ("AERO.V", "120", "AERO", "V", 120.0),                        # CARD.FIELD, real, from text
    ("aero.rho", 1.0, "AERO", "RHO", 1.0),                        # case-insensitive, Python value
    ("AERO.ACSID", "2", "AERO", "ACSID", 2),                      # int
    ("TIMEF.DT", "5.-4", "TIMEF", "DT", 5e-4),                    # a single TIMEF: CARD.FIELD
    ("TIMEF.1.DT", "1.5-3", "TIMEF", "DT", 1.5e-3),               # CARD.ID.FIELD, shorthand
    ("DFORCE.1.SCALE", "2.5", "DFORCE", "SCALE", 2.5),
    ("DFORCE.1.TYPE", "sine", "DFORCE", "TYPE", "SINE"),          # choice
    ("DFORCE.1.TID", 3.0, "DFORCE", "TID", 3),                    # int from an integral float (YAML)
    ("MODE.2.ZETA", ".02", "MODE", "ZETA", 0.02),                 # a field left blank in the deck
    ("SLIDER.HYS.K2", "1.D3", "SLIDER", "K2", 1000.0),            # indexed repeat field
    ("SLIDER.HYS.F1", 2.5, "SLIDER", "F1", 2.5),
    ("SUM.MT.IN2", "hys", "SUM", "IN2", "HYS"),                   # name
    ("SWITCH.SW.TOFF", "3.0", "SWITCH", "TOFF", 3.0),
    ("QHHFILE.PATH", "other dir/q2.h5", "QHHFILE", "PATH", "other dir/q2.h5"),   # str
    ("USERFUN.U.P2", "0.02", "USERFUN", "P2", 0.02),              # any
    ("USERFUN.U.P1", "stiff", "USERFUN", "P1", "stiff"),
    ("PRELOAD.TH.VALUE", "-1.5-2", "PRELOAD", "VALUE", -0.015),
    ("PRELOAD.TH.ELEM", "hys", "PRELOAD", "ELEM", "HYS"),
    ("ACTUATOR.1.SCALE", "-1", "ACTUATOR", "SCALE", -1.0),
    ("LOOP.HYST.X", "sw", "LOOP", "X", "SW"),
    ("TABLED1.3.Y2", "0.25", "TABLED1", "Y2", 0.25),
])
def test_override_every_field_kind(ovr_deck: Deck, addr: str, value: Any, card: str, field: str,
                                   expected: Any) -> None:
    new = ovr_deck.with_overrides({addr: value})
    got = [c for c in new.cards if c.name == card]
    target = next(c for c in got if field in c.values and c.values[field] == expected)
    assert type(target.values[field]) is type(expected)
    before = [c.values for c in ovr_deck.cards]
    assert before != [c.values for c in new.cards]          # something changed...
    assert [c.values for c in ovr_deck.cards] == before     # ... in the copy only
    assert new.overrides == {addr.upper(): value}


def test_override_from_command_line_strings(ovr_deck: Deck) -> None:
    sets = parse_set_options(["SLIDER.HYS.K2=1.5-3", "AERO.V = 80", "DFORCE.1.TYPE=STEP"])
    assert sets == {"SLIDER.HYS.K2": "1.5-3", "AERO.V": "80", "DFORCE.1.TYPE": "STEP"}
    new = ovr_deck.with_overrides(sets)
    assert new.find("SLIDER", "HYS")["K2"] == 1.5e-3
    assert new.one("AERO")["V"] == 80.0
    assert new.find("DFORCE", 1)["TYPE"] == "STEP"
    for bad in ("AERO.V", "=1", "AERO.V=", "  =  "):
        with pytest.raises(DeckError, match="expected ADDRESS=VALUE"):
            parse_set_options([bad])


def test_every_listed_address_is_settable(ovr_deck: Deck) -> None:
    addrs = ovr_deck.addresses()
    assert "AERO.V" in addrs and "SLIDER.HYS.K2" in addrs and "TIMEF.1.DT" in addrs
    assert not any(a.startswith(("PHI.", "QHH.")) for a in addrs)
    for a in addrs:
        card_name, *rest = a.split(".")
        spec = SPECS[card_name]
        fname = rest[-1]
        if spec.key and fname in spec.key:
            continue
        c = next(c for c in ovr_deck.cards if c.name == card_name
                 and (len(rest) == 1 or str(c.ident) == rest[0]))
        # write the current value back: every address must accept its own field's value
        assert ovr_deck.with_overrides({a: c.values[fname]})


@pytest.mark.parametrize("addr, value, fragments", [
    ("NOPE.V", "1", ["unknown card NOPE", "addressable cards in this deck: ACTUATOR, AERO, DFORCE"]),
    ("SLIDR.HYS.K1", "1", ["did you mean SLIDER"]),
    ("FREEPLAY.X.K", "1", ["the deck has no FREEPLAY card", "addressable cards in this deck:"]),
    ("AERO.VEL", "1", ["AERO has no field VEL; valid: ACSID, V, RHO, REFC, MACH"]),
    ("SLIDER.HYS.K3", "1", ["SLIDER has no field K3; valid: NAME, IN, K1, F1, K2, F2"]),
    ("SLIDER.NOPE.K1", "1", ["no SLIDER with NAME NOPE (the deck has HYS)"]),
    ("MODE.FREQ", "1", ["the deck has 2 MODE cards; address one as MODE.ID.FREQ",
                        "valid: MODE.1.MID, MODE.1.FREQ"]),
    ("PHI.1.5.V1", "1", ["bad field address", "expected CARD.FIELD or CARD.ID.FIELD"]),
    ("AERO.1.V", "1", ["AERO cards are not addressed by ID", "valid: AERO.ACSID, AERO.V"]),
    ("AERO", "1", ["bad field address"]),
    ("AERO..V", "1", ["bad field address"]),
])
def test_address_errors_list_valid(ovr_deck: Deck, addr: str, value: Any, fragments: list[str]) -> None:
    with pytest.raises(DeckError) as ei:
        ovr_deck.with_overrides({addr: value})
    msg = str(ei.value)
    assert msg.startswith("ovr.dat: "), msg
    for f in fragments:
        assert f in msg, msg


@pytest.mark.parametrize("addr, value, where, fragment", [
    ("AERO.V", "fast", "ovr.dat:3: AERO field 3 (V)",
     "--set AERO.V=fast: expected a real number, got 'fast'"),
    ("AERO.V", "-1", "ovr.dat:3: AERO field 3 (V)", "must be > 0"),
    ("AERO.V", float("nan"), "ovr.dat:3: AERO field 3 (V)", "expected a finite real number"),
    ("AERO.V", True, "ovr.dat:3: AERO field 3 (V)", "expected a real number"),
    ("TIMEF.1.DT", "0", "ovr.dat:5: TIMEF field 5 (DT)", "must be > 0, got '0'"),
    ("DFORCE.1.TYPE", "OMCS", "ovr.dat:6: DFORCE field 6 (TYPE)", "expected OMCOS, SINE, STEP, TABLE or RANDOM"),
    ("DFORCE.1.TID", 2.5, "ovr.dat:6: DFORCE field 9 (TID)", "expected an integer, got 2.5"),
    ("DFORCE.1.C", "9", "ovr.dat:6: DFORCE field 4 (C)", "must be a component 1-6"),
    ("SLIDER.HYS.F2", "0.0", "ovr.dat:10: SLIDER field 7 (F2)", "must be > 0"),
    ("SUM.MT.IN1", "1X", "ovr.dat:11: SUM field 3 (IN1)", "must be a signal name"),
    ("SLIDER.HYS.NAME", "X", "ovr.dat:10: SLIDER field 2 (NAME)", "identifies the card"),
])
def test_override_value_errors_located_at_the_card(ovr_deck: Deck, addr: str, value: Any, where: str,
                                                   fragment: str) -> None:
    with pytest.raises(DeckError) as ei:
        ovr_deck.with_overrides({addr: value})
    assert str(ei.value).startswith(where + ": "), str(ei.value)
    assert fragment in str(ei.value)


# --- 5. property: render random valid values, read them back --------------------------------------

_NAME = st.from_regex(r"[A-Z][A-Z0-9_]{0,7}", fullmatch=True)
_STR = st.from_regex(r"[A-Za-z_][A-Za-z0-9_./:-]{0,30}", fullmatch=True)


def _real_text(draw: Any, x: float) -> str:
    """A deck text of x in one of the accepted spellings (all read back to exactly x)."""
    r = repr(x)
    style = draw(st.sampled_from(["repr", "E", "D", "short"]))
    if "e" in r:
        mant, exp = r.split("e")
        if "." not in mant:
            mant += "."
        if style == "E":
            return f"{mant}E{exp}"
        if style == "D":
            return f"{mant}d{exp}"
        if style == "short":
            return f"{mant}{exp if exp[0] in '+-' else '+' + exp}"
        return r
    if style == "short" and r.startswith("0."):
        return r[1:]            # .5
    if style == "short" and r.startswith("-0."):
        return "-" + r[2:]      # -.5
    return r


def _short_real(draw: Any) -> tuple[float, str]:
    """A real whose deck text fits in 8 columns: M.E+X, M.D-X or the shorthand M.+X (M <= 3 digits)."""
    m, e = draw(st.integers(-999, 999)), draw(st.integers(-9, 9))
    t = draw(st.sampled_from([f"{m}.E{e}", f"{m}.d{e:+d}", f"{m}.{e:+d}", f"{m}."]))
    return (float(f"{m}e{e}") if not t.endswith(".") else float(m)), t


def _value(draw: Any, f: Field, short: bool = False) -> tuple[Any, str]:
    """A valid (value, text) for field f (text within 8 columns when ``short``), or reject."""
    for _ in range(20):
        if f.type == "int":
            big = 10**7 if short else 10**9
            v: Any = draw(st.one_of(st.integers(1, 6), st.just(0), st.integers(-10**6, big)))
            t = str(v)
        elif f.type == "real" and short:
            v, t = _short_real(draw)
        elif f.type == "real":
            v = draw(st.one_of(st.sampled_from([0.0, 0.5, -0.25, 1.0]), st.floats(-0.99, 0.99),
                               st.floats(allow_nan=False, allow_infinity=False, width=64)))
            t = _real_text(draw, v)
            v = float(v)
        elif f.type == "name":
            v = draw(_NAME)
            t = draw(st.sampled_from([v, v.lower()]))
        elif f.type == "choice":
            v = draw(st.sampled_from(f.choices))
            t = draw(st.sampled_from([v, v.lower()]))
        elif f.type == "str":
            v = draw(_STR)
            if short:
                v = v[:6]
            t = v if not draw(st.booleans()) else f"'{v}'"
        else:  # any
            kind = draw(st.sampled_from(["int", "real", "word"]))
            if kind == "int":
                v = draw(st.integers(-10**6, 10**6))
                t = str(v)
            elif kind == "real" and short:
                v, t = _short_real(draw)
            elif kind == "real":
                v = draw(st.floats(-1e6, 1e6))
                t = repr(v)
            else:
                v = draw(_NAME.filter(lambda s: not re.fullmatch(r"[A-Z]?", s) and s != "THRU"))
                t = v
        if f.check is None or f.check(v) is None:
            return v, t
    from hypothesis import reject

    reject()


@st.composite
def card_case(draw: Any, spec: CardSpec, short: bool = False) -> tuple[dict[int, str], dict[str, Any], int]:
    texts: dict[int, str] = {}
    expected: dict[str, Any] = {}
    for pos, f in spec.field_positions():
        if f.default is not REQUIRED and draw(st.booleans()):
            expected[f.name] = f.default
            continue
        expected[f.name], texts[pos] = _value(draw, f, short)
    ngroups = 0
    if spec.repeat is not None:
        start = spec.repeat_start()
        g = len(spec.repeat.fields)
        ngroups = draw(st.integers(spec.repeat.min_groups, spec.repeat.min_groups + 4))
        for j in range(ngroups):
            for m, f in enumerate(spec.repeat.fields):
                name = f"{f.name}{j + 1}"
                if m > 0 and f.default is not REQUIRED and draw(st.booleans()):
                    expected[name] = f.default
                    continue
                expected[name], texts[start + j * g + m] = _value(draw, f, short)
        if spec.repeat.end:
            texts[start + ngroups * g] = draw(st.sampled_from([spec.repeat.end, spec.repeat.end.lower()]))
    return texts, expected, ngroups


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("name", sorted(SPECS))
def test_property_free_field_roundtrip(name: str) -> None:
    spec = SPECS[name]

    @settings(max_examples=30, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow,
                                                                      HealthCheck.filter_too_much])
    @given(case=card_case(spec), split=st.booleans())
    def check(case: tuple[dict[int, str], dict[str, Any], int], split: bool) -> None:
        texts, expected, ngroups = case
        text = render_free(spec, texts, split=split) if texts else spec.name
        try:
            card = one(text + "\n")
        except DeckError:
            if spec.post is None:
                raise
            # A post hook may reject a combination (FLFACT's THRU form, SET1's THRU range, ...),
            # but only the hook: without it the same text must parse and type as expected. (Most
            # generated SET1 / STRIPTH examples are rejected by their hook; swallowing every
            # DeckError here left those cards' field typing practically untested.)
            post = spec.post
            object.__setattr__(spec, "post", None)   # CardSpec is frozen; restored below
            try:
                card = one(text + "\n")
            finally:
                object.__setattr__(spec, "post", post)
        for k, v in expected.items():
            assert _same(card.values[k], v), (text, k, card.values[k], v)
        assert card.ngroups == ngroups
        if spec.post is None:
            assert set(card.values) == set(expected), text

    check()


@pytest.mark.parametrize("name", CORE)
def test_property_small_fixed_field_roundtrip(name: str) -> None:
    """The same in small fixed field, for the values whose text fits in 8 columns."""
    spec = SPECS[name]

    @settings(max_examples=25, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow,
                                                                      HealthCheck.filter_too_much])
    @given(case=card_case(spec, short=True))
    def check(case: tuple[dict[int, str], dict[str, Any], int]) -> None:
        texts, expected, ngroups = case
        card = one(render_small(spec, texts) + "\n")
        for k, v in expected.items():
            assert _same(card.values[k], v), (k, card.values[k], v)
        assert card.ngroups == ngroups

    check()


# --- 6. the generated card reference ------------------------------------------------------------------


def test_docs_cards_md_is_up_to_date() -> None:
    """docs/cards.md is generated from the declarations; regenerate it after changing a card:
    ``dynresp cards --markdown > docs/cards.md``."""
    from pathlib import Path

    from dynresp_py.deck.reference import reference_markdown

    path = Path(__file__).parent.parent / "docs" / "cards.md"
    assert path.read_text(encoding="utf-8") == reference_markdown() + "\n", \
        "docs/cards.md is stale: run `dynresp cards --markdown > docs/cards.md`"


@pytest.mark.parametrize("name", sorted(n for n, s in SPECS.items() if s.example))
def test_declared_examples_parse(name: str) -> None:
    """The example shown for every card in docs/cards.md is a valid card."""
    deck = loads_deck(SPECS[name].example + "\n", filename="example.dat")
    assert [c.name for c in deck.cards] == [name]


def _doc_blocks() -> list[str]:
    from pathlib import Path

    text = (Path(__file__).parent.parent / "docs" / "deck-language.md").read_text(encoding="utf-8")
    return re.findall(r"```deck\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("block", _doc_blocks())
def test_deck_language_examples_parse(block: str) -> None:
    """Every ``deck`` example of docs/deck-language.md is a valid deck fragment."""
    deck = loads_deck(block, filename="doc.dat")
    assert deck.cards
