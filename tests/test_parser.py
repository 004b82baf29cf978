"""The deck text parser (dynresp_py/deck/parser.py) and numbers (values.py) against deck.md "Format"."""

from __future__ import annotations

import os
import random
from pathlib import Path

import lark
import pytest

from dynresp_py.deck.parser import (
    RawCard,
    _free_items_fast,
    _free_items_lark,
    _split_comment,
    grammar,
    parse_file,
    parse_text,
)
from dynresp_py.deck.values import looks_like_int, looks_like_real, parse_int, parse_real
from dynresp_py.errors import DeckError

HERE = Path(__file__).parent / "decks_format"

# The PHI card used throughout: card fields 2..12 (G, C, 9 modal values, so one continuation line).
V = ["1.5-3", ".5", "2.+4", "-3.25", "1.D3", "7", "0.125", "-.5-2", "1.5E-3"]
PHI_FIELDS = ["101", "5", *V]


def small(*fields: str) -> str:
    """A small fixed-field line: field 1 then 8-column fields."""
    return "".join(f"{f:<8s}" for f in fields).rstrip()


def large(first: str, *fields: str) -> str:
    """A large fixed-field line: field 1 (8 columns) then 16-column fields."""
    return (f"{first:<8s}" + "".join(f"{f:<16s}" for f in fields)).rstrip()


FORMS = {
    "free, marker line": f"PHI,101,5,{','.join(V[:6])}\n+,{','.join(V[6:])}",
    "free, blank marker": f"PHI,101,5,{','.join(V[:6])}\n,{','.join(V[6:])}",
    "free, field-10 marker": f"PHI,101,5,{','.join(V[:6])},+P1\n+P1,{','.join(V[6:])}",
    "free, trailing comma": f"PHI,101,5,{','.join(V[:6])},\n{','.join(V[6:])}",
    "free, one long line": f"PHI, 101 , 5,{', '.join(V)}",
    "free, lower case, blanks": f"  phi , 101,5 ,{' ,  '.join(V[:6])}  \n  +  , {','.join(V[6:])}",
    "small fixed": small("PHI", "101", "5", *V[:6], "+P1") + "\n" + small("+P1", *V[6:]),
    "small fixed, blank marker": small("PHI", "101", "5", *V[:6]) + "\n" + small("", *V[6:]),
    "large fixed": "\n".join([
        large("PHI*", "101", "5", V[0], V[1]).ljust(72) + "*P1",
        large("*P1", *V[2:6]),
        large("*", *V[6:9]),
    ]),
    "large then small continuation": "\n".join([
        large("Phi*", "101", "5", V[0], V[1]),
        large("*", *V[2:6]),
        small("+", *V[6:]),
    ]),
    "large free field": "\n".join([
        f"PHI*,101,5,{V[0]},{V[1]}",
        f"*,{','.join(V[2:6])}",
        f"*,{','.join(V[6:])}",
    ]),
    "mixed free then fixed": f"PHI,101,5,{','.join(V[:6])}\n" + small("+", *V[6:]),
    "tabs": "PHI\t101\t5\t" + "\t".join(V[:6]) + "\n\t" + "\t".join(V[6:]),
    "comments between": f"$ c\nPHI,101,5,{','.join(V[:6])} $ first\n\n   $ more\n+,{','.join(V[6:])}$x",
}


@pytest.mark.parametrize("form", list(FORMS))
def test_same_card_in_every_format(form: str) -> None:
    cards = parse_text(FORMS[form] + "\nMODE,1,2.0\n", filename="f.dat")
    assert [c.name for c in cards] == ["PHI", "MODE"]
    assert cards[0].fields == PHI_FIELDS
    first = next(i for i, ln in enumerate(FORMS[form].split("\n")) if ln.strip().lower().startswith("phi"))
    assert cards[0].line == first + 1
    assert cards[1].fields == ["1", "2.0"]


def test_same_card_split_over_nested_includes() -> None:
    cards = parse_file(HERE / "nested_main.dat")
    assert [c.name for c in cards] == ["PHI", "QHHFILE", "PHI"]
    phi, qhh, phi2 = cards
    assert phi.fields == PHI_FIELDS
    lv1 = os.path.join(str(HERE), "sub", "level1.dat")
    lv2 = os.path.join(str(HERE), "sub", "deeper", "level2.dat")
    assert phi.file == lv1 and phi.line == 2
    assert phi.directory == str(HERE / "sub")
    # fields 2-9 are on line 2 of level1.dat, fields 10-12 on line 2 of level2.dat
    assert phi.field_lines == [2] * 11
    assert phi.field_files == [lv1] * 8 + [lv2] * 3
    assert qhh.file == lv2 and qhh.line == 3 and qhh.fields == ["../q table.h5"]
    assert qhh.directory == str(HERE / "sub" / "deeper")
    assert phi2.file == str(HERE / "nested_main.dat") and phi2.line == 4  # BEGIN BULK skipped, not renumbered
    assert phi2.fields == ["201", "1", "1.0"]  # ENDDATA stops reading
    assert phi2.directory == str(HERE)


def test_field_lines_of_continuations() -> None:
    text = "\n".join([
        "$ header",
        small("PHI", "101", "5", *V[:3]),  # line 2: fields 2-6, padded to 9
        "$ comment between",
        small("+", *V[3:6]),  # line 4: fields 10-12
        "",
        f",{','.join(V[6:])}",  # line 6: fields 18-20
    ])
    (c,) = parse_text(text)
    assert c.line == 2
    assert c.fields == ["101", "5", *V[:3], None, None, None, *V[3:6], None, None, None, None, None, *V[6:]]
    assert c.field_lines == [2] * 8 + [4] * 8 + [6] * 3
    assert len(c.fields) == len(c.field_lines) == len(c.field_files)


def test_field_lines_in_includes() -> None:
    (phi, _, _) = parse_file(HERE / "nested_main.dat")
    # fields 10-12 come from line 2 of level2.dat
    assert phi.field_lines[8:] == [2, 2, 2]


# -- positions ----------------------------------------------------------------------------------
def test_small_first_line_padded_so_continuation_is_field_10() -> None:
    (c,) = parse_text("TABLED1,7\n,0.,0.,1.,1.,ENDT")
    assert c.fields == ["7"] + [None] * 7 + ["0.", "0.", "1.", "1.", "ENDT"]
    (d,) = parse_text(small("TABLED1", "7") + "\n" + small("", "0.", "0.", "1.", "1.", "ENDT"))
    assert d.fields == c.fields


def test_empty_continuation_line_is_a_logical_line_of_blanks() -> None:
    a = parse_text("X,a\n+\n+,b")[0]
    b = parse_text(small("X", "a") + "\n+\n" + small("+", "b"))[0]
    c = parse_text("X,a,\n,\n+,b")[0]
    assert a.fields == b.fields == c.fields == ["a"] + [None] * 15 + ["b"]
    assert a.field_lines == b.field_lines == [1] * 8 + [2] * 8 + [3]


def test_trailing_comma_is_a_continuation_with_implied_blank_marker() -> None:
    # a short line before the comma is padded: b is card field 10, exactly as with a ',' line
    (c,) = parse_text("X,a,\nb,c")
    assert c.fields == ["a", None, None, None, None, None, None, None, "b", "c"]
    assert parse_text("X,a\n,b,c")[0].fields == c.fields
    assert c.field_lines == [1] * 8 + [2, 2]
    # the line after a trailing comma is free field even without a comma (not fixed columns)
    (d,) = parse_text("PHI,1,3,a,b,c,d,e,f,\n   g")
    assert d.fields == ["1", "3", "a", "b", "c", "d", "e", "f", "g"]
    # several trailing commas in a row; a comment after the comma
    (e,) = parse_text("TABLED1,7,  $ tid\n0.,0.,1.,1.,2.,2.,3.,3.,\n4.,4.,ENDT")
    assert e.fields == ["7"] + [None] * 7 + "0. 0. 1. 1. 2. 2. 3. 3. 4. 4. ENDT".split()
    # after a trailing comma a '+' item is a marker, a signed number is data
    assert parse_text("X,a,\n+M,b")[0].fields == c.fields[:9]
    assert parse_text("X,a,\n+1.5,b")[0].fields == ["a"] + [None] * 7 + ["+1.5", "b"]
    # a blank 9th item before the comma is Nastran's blank field 10
    assert parse_text("X,1,2,3,4,5,6,7,8,,\nb")[0].fields == [str(i) for i in range(1, 9)] + ["b"]
    # an INCLUDE after a trailing comma is still an INCLUDE (the included lines continue the card)


def test_trailing_comma_into_include(tmp_path: Path) -> None:
    (tmp_path / "rest.dat").write_text("g,h\n")
    (tmp_path / "m.dat").write_text("PHI,1,3,a,b,c,d,e,f,\nINCLUDE 'rest.dat'\nMODE,1\n")
    phi, mode = parse_file(tmp_path / "m.dat")
    assert phi.fields == ["1", "3", "a", "b", "c", "d", "e", "f", "g", "h"]
    assert phi.field_files[-1] == str(tmp_path / "rest.dat")
    assert mode.fields == ["1"]


def test_long_free_line_and_field_10() -> None:
    vals = [f"{i}." for i in range(1, 13)]
    (c,) = parse_text("PHI,1,3," + ",".join(vals))  # 14 data items, no marker
    assert c.fields == ["1", "3", *vals]
    # exactly 9 data items: a numeric 9th is data (field 10), a '+' word is the marker
    (d,) = parse_text("X,1,2,3,4,5,6,7,8,+9.5")
    assert d.fields == ["1", "2", "3", "4", "5", "6", "7", "8", "+9.5"]
    (e,) = parse_text("X,1,2,3,4,5,6,7,8,+CONT\n+CONT,9")
    assert e.fields == ["1", "2", "3", "4", "5", "6", "7", "8", "9"]
    # a long line is followed by the next logical line boundary
    (f,) = parse_text("X,1,2,3,4,5,6,7,8,9,10\n+,a")
    assert f.fields == [str(i) for i in range(1, 11)] + [None] * 6 + ["a"]


def test_large_field_layout() -> None:
    # columns 9-24, 25-40, 41-56, 57-72; 73-80 the marker; a large line holds texts of 16 characters
    line1 = "GRID*   " + "1".ljust(16) + "".ljust(16) + "1.23456789012345" + "-2.5".rjust(16) + "*G1"
    line2 = "*G1     " + "3.0".ljust(16) + "136".ljust(16)
    (c,) = parse_text(line1 + "\n" + line2)
    assert c.name == "GRID"
    assert c.fields == ["1", None, "1.23456789012345", "-2.5", "3.0", "136"]
    # a single large line followed by a small continuation: the small line starts at field 10
    (d,) = parse_text(large("X*", "a", "b") + "\n" + small("+", "c"))
    assert d.fields == ["a", "b", None, None, None, None, None, None, "c"]


def test_small_fixed_columns_and_marker_ignored() -> None:
    line = "SLIDER  HYS     TH      1.0+4   5.0     2.+4    10.0                    ENDMARK"
    assert len(line) == 79
    (c,) = parse_text(line)
    assert c.fields == ["HYS", "TH", "1.0+4", "5.0", "2.+4", "10.0"]
    # right-justified fields and blanks inside the columns
    (d,) = parse_text("MODE" + "1".rjust(12) + "2.5".rjust(8) + " " * 8 + "0.02".rjust(8))
    assert d.fields == ["1", "2.5", None, "0.02"]


def test_tabs_expand_to_8_columns() -> None:
    (c,) = parse_text("MODE\t1\t2.5\t\t0.02")
    assert c.fields == ["1", "2.5", None, "0.02"]
    (d,) = parse_text("MODE    1\t2.5")  # tab after column 9 goes to column 17
    assert d.fields == ["1", "2.5"]


# -- names, comments, quotes ----------------------------------------------------------------------
def test_names_case_insensitive_values_kept() -> None:
    (c,) = parse_text("sensor,th,1001,5,Disp")
    assert c.name == "SENSOR" and c.fields == ["th", "1001", "5", "Disp"]
    (d,) = parse_text("Gain    k1      th      2.0")
    assert d.name == "GAIN" and d.fields == ["k1", "th", "2.0"]


def test_comments_and_quotes() -> None:
    cards = parse_text(
        "$ a comment line\n"
        "USERFUN,U1,TH,'my_pkg.elem:Slider',1.0 $ 'not a quote' , not a field\n"
        "QHHFILE,'data/q, with comma $ and dollar.h5'\n"
        "QHHFILE,  'a b'  ,c\n"
        "X,'',b\n"
        "LONG,package.module:VeryLongName,/abs/path/to/a/file/longer/than/8.h5\n"
        "Y,a$,b\n"
    )
    assert [c.fields for c in cards] == [
        ["U1", "TH", "my_pkg.elem:Slider", "1.0"],
        ["data/q, with comma $ and dollar.h5"],
        ["a b", "c"],
        [None, "b"],
        ["package.module:VeryLongName", "/abs/path/to/a/file/longer/than/8.h5"],
        ["a"],
    ]
    # a quoted whole field in a fixed-field line loses its quotes
    (f,) = parse_text("QHHFILE 'q.h5'")
    assert f.fields == ["q.h5"]


def test_quote_errors_name_file_and_line() -> None:
    with pytest.raises(DeckError) as e:
        parse_text("MODE,1\nQHHFILE,'q.h5\n", filename="fin.dat")
    assert str(e.value).startswith("fin.dat:2: unterminated quote")
    assert (e.value.file, e.value.line) == ("fin.dat", 2)
    with pytest.raises(DeckError, match=r"^fin.dat:1: bad free-field line at column \d+: a quoted text"):
        parse_text("QHHFILE,ab'cd',x", filename="fin.dat")
    with pytest.raises(DeckError, match=r"^fin.dat:1: a quoted text in a fixed-field line"):
        parse_text("QHHFILE 'a long name.h5'", filename="fin.dat")


def test_blank_and_comment_only_lines_crlf_bom() -> None:
    text = "\ufeff$ x\r\n\r\n   \t \r\nMODE,1,2.0\r\n$\r\n+,a\r\n"
    (c,) = parse_text(text)
    assert c.line == 4 and c.fields == ["1", "2.0", None, None, None, None, None, None, "a"]
    assert c.field_lines[-1] == 6


def test_fast_path_agrees_with_the_grammar() -> None:
    rng = random.Random(7)
    alphabet = "ab1.+-*E ,,,\t$:/_"
    for _ in range(3000):
        line = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 30)))
        code, _ = _split_comment(line, "f", 1)
        assert _free_items_fast(code) == _free_items_lark(line), repr(line)


def test_grammar_parses_quoted_lines_as_documented() -> None:
    assert _free_items_lark("A, 'x, $y' ,, z w $ c") == ["A", "x, $y", None, "z w"]
    tree = grammar().parse("INCLUDE 'a b.dat' $ c", start="include_line")
    assert tree.children[1].value == "'a b.dat'"


# -- errors ---------------------------------------------------------------------------------------
def test_continuation_without_card() -> None:
    with pytest.raises(DeckError) as e:
        parse_text("$ one\n\n+,1,2\n", filename="fin.dat")
    assert str(e.value) == "fin.dat:3: continuation line with no card before it"
    with pytest.raises(DeckError, match="^fin.dat:1: continuation line with no card"):
        parse_text("        1       2", filename="fin.dat")
    with pytest.raises(DeckError, match="^fin.dat:1: continuation line with no card"):
        parse_text("*       1", filename="fin.dat")


def test_bad_card_names_and_long_fixed_lines() -> None:
    with pytest.raises(DeckError, match=r"^d.dat:2: bad card name 'SENSOR T'"):
        parse_text("MODE,1\nSENSOR TH 1001 5\n", filename="d.dat")
    with pytest.raises(DeckError, match=r"^d.dat:1: bad card name '1.0'"):
        parse_text("1.0,2.0", filename="d.dat")
    with pytest.raises(DeckError, match=r"^d.dat:1: fixed-field line longer than 80 columns"):
        parse_text("MODE    " + "1.0     " * 9 + "  extra", filename="d.dat")
    # blanks beyond column 80 are harmless
    assert parse_text("MODE    1" + " " * 100)[0].fields == ["1"]


def test_include_cycle(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "a.dat").write_text("MODE,1\nINCLUDE 'b.dat'\n")
    (tmp_path / "b.dat").write_text("$ b\nINCLUDE 'sub/../a.dat'\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DeckError) as e:
        parse_file("a.dat")
    assert str(e.value) == "b.dat:2: INCLUDE cycle: a.dat -> b.dat -> a.dat"
    (tmp_path / "self.dat").write_text("include self.dat\n")
    with pytest.raises(DeckError, match=r"^self.dat:1: INCLUDE cycle: self.dat -> self.dat$"):
        parse_file("self.dat")


def test_same_file_included_twice_is_not_a_cycle(tmp_path: Path) -> None:
    (tmp_path / "m.dat").write_text("MODE,1\n")
    (tmp_path / "top.dat").write_text("INCLUDE 'm.dat'\nINCLUDE 'm.dat'\n")
    assert [c.fields for c in parse_file(tmp_path / "top.dat")] == [["1"], ["1"]]


def test_missing_include_names_including_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "inc.dat").write_text("MODE,1\n$\nINCLUDE 'nothere.dat'\n")
    (tmp_path / "top.dat").write_text("INCLUDE sub/inc.dat\n")
    with pytest.raises(DeckError) as e:
        parse_file(tmp_path / "top.dat")
    inc = str(tmp_path / "sub" / "inc.dat")
    assert (e.value.file, e.value.line) == (inc, 3)
    assert str(e.value) == (f"{inc}:3: INCLUDE file not found: {tmp_path / 'sub' / 'nothere.dat'}; an INCLUDE "
                            "path is relative to the folder of the file that holds the INCLUDE")


def test_missing_include_of_a_relative_deck_names_the_path_it_looked_for(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "top.dat").write_text("MODE,1\nINCLUDE 'structur.inc'\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DeckError) as e:
        parse_file("top.dat")
    assert str(e.value).startswith(f"top.dat:2: INCLUDE file not found: structur.inc (looked for "
                                   f"{tmp_path / 'structur.inc'}); an INCLUDE path is relative")


def test_include_from_parse_text_is_relative_to_directory(tmp_path: Path) -> None:
    (tmp_path / "m.dat").write_text("MODE,1\n")
    (c,) = parse_text("INCLUDE 'm.dat'", filename="<deck>", directory=str(tmp_path))
    assert c.file == str(tmp_path / "m.dat") and c.directory == str(tmp_path)
    with pytest.raises(DeckError, match=r"^<deck>:1: bad INCLUDE line"):
        parse_text("INCLUDE 'a.dat', 'b.dat'", filename="<deck>")
    with pytest.raises(DeckError, match=r"^<deck>:1: INCLUDE without a path"):
        parse_text("INCLUDE ''", filename="<deck>")


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(DeckError) as e:
        parse_file(tmp_path / "none.dat")
    assert str(e.value) == f"{tmp_path / 'none.dat'}: deck file not found: {tmp_path / 'none.dat'}"
    (tmp_path / "latin1.dat").write_bytes(b"MODE,1\nMODE,2 $ caf\xe9\n")
    with pytest.raises(DeckError, match=r"latin1.dat:2: not UTF-8 text \(byte 0xe9 at column 13\)"):
        parse_file(tmp_path / "latin1.dat")
    (tmp_path / "bin.dat").write_bytes(b"MODE,1\n\n\x00\x01\x02")
    with pytest.raises(DeckError, match=r"bin.dat:3: binary file"):
        parse_file(tmp_path / "bin.dat")
    with pytest.raises(DeckError, match=r"is a directory"):
        parse_file(tmp_path)


def test_begin_bulk_and_enddata() -> None:
    text = "SOL 145\nCEND\nTITLE = x\nbegin bulk\nMODE,1\nBEGIN BULK\nMODE,2\nenddata\nMODE,3\n"
    cards = parse_text(text)
    assert [(c.fields, c.line) for c in cards] == [(["1"], 5), (["2"], 7)]
    # without BEGIN BULK the whole file is bulk data
    assert len(parse_text("MODE,1\nENDDATA")) == 1


def test_rawcard_contract() -> None:
    (c,) = parse_text("MODE,1,2.0,,\n", filename="x.dat", directory="decks")
    assert isinstance(c, RawCard)
    assert c.fields == ["1", "2.0"]  # trailing blank fields removed
    assert c.directory == os.path.abspath("decks") and c.file == "x.dat" and c.line == 1


# -- numbers --------------------------------------------------------------------------------------
REALS = [
    ("1.5-3", 1.5e-3), ("2.+4", 2e4), ("1.D3", 1e3), ("1.d3", 1e3), ("1.5E-3", 1.5e-3), ("1.5e+3", 1.5e3),
    (".5", 0.5), ("-.5-2", -0.5e-2), ("+.5+2", 50.0), ("7", 7.0), ("-7", -7.0), ("7.", 7.0), ("0.0", 0.0),
    ("1E3", 1e3), ("1D-2", 1e-2), ("  3.25  ", 3.25), ("-1.234567+12", -1.234567e12), ("123.456", 123.456),
]
BAD_REALS = ["", "abc", "1-3", "1.5-", "1.5E", ".", "-", "nan", "inf", "1_000.", "1.5.3", "1,5", "e3",
             "1.5 3", "--1.", "1.0x"]


@pytest.mark.parametrize("text,value", REALS)
def test_real_shorthand(text: str, value: float) -> None:
    assert parse_real(text) == pytest.approx(value, rel=1e-15, abs=0)
    assert looks_like_real(text)
    assert grammar().parse(text.strip(), start="real_value") is not None  # the grammar agrees


@pytest.mark.parametrize("text", BAD_REALS)
def test_bad_reals(text: str) -> None:
    with pytest.raises(ValueError, match="not a real number|blank field"):
        parse_real(text)
    assert not looks_like_real(text)
    if text.strip():
        with pytest.raises(lark.exceptions.UnexpectedInput):
            grammar().parse(text, start="real_value")


def test_real_overflow() -> None:
    with pytest.raises(ValueError, match="out of range"):
        parse_real("1.+999")


def test_ints() -> None:
    assert parse_int("12") == 12 and parse_int("-3") == -3 and parse_int(" +4 ") == 4
    for bad in ["1.0", "1.", "1E3", "a", "", "1 2", "0x10"]:
        with pytest.raises(ValueError, match="not an integer|blank field"):
            parse_int(bad)
        assert not looks_like_int(bad)
    assert looks_like_int("007")


# -- large decks -----------------------------------------------------------------------------------
def test_50000_lines_fixed_and_free() -> None:
    """50 000 lines of each format parse to the values written (speed: benchmarks/bench_parser.py)."""
    rng = random.Random(3)
    rows = [[f"{rng.random():.5f}" for _ in range(6)] for _ in range(50_000)]
    fixed = "\n".join(small("PHI", str(g + 1), "3", *v) for g, v in enumerate(rows))
    free = "\n".join(f"PHI,{g + 1},3," + ",".join(v) for g, v in enumerate(rows))
    for text in (fixed, free):
        cards = parse_text(text)
        assert len(cards) == 50_000 and len(cards[-1].fields) == 8
        for g in (0, 12_345, 49_999):
            assert [f.strip() for f in cards[g].fields] == [str(g + 1), "3", *rows[g]]
            assert cards[g].line == g + 1
