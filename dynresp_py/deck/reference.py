"""The card reference, generated from the card declarations (``dynresp cards``, docs/cards.md).

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

from .cards import all_cards
from .spec import REQUIRED, CardSpec, Field

GROUPS = [("structure", "Modal structure"), ("aero", "Aerodynamics and flight condition"),
          ("time", "Time and excitation"), ("nonlinear", "The nonlinear block"), ("output", "Outputs"),
          ("flutter", "Linear flutter"), ("dlm", "Doublet-lattice aerodynamics"), ("misc", "Other cards")]


def _default(f: Field) -> str:
    if f.default is REQUIRED:
        return "required"
    if f.default is None:
        return "blank"
    if isinstance(f.default, str):
        return repr(f.default)
    if isinstance(f.default, float):
        return f"{f.default:g}"
    return str(f.default)


def _type(f: Field) -> str:
    if f.type == "choice":
        return " / ".join(f.choices)
    return {"int": "integer", "real": "real", "name": "name", "str": "text", "any": "number or name"}[f.type]


def _rows(spec: CardSpec) -> list[tuple[str, str, str, str, str]]:
    rows = []
    for pos, f in spec.field_positions():
        rows.append((str(pos), f.name, _type(f), _default(f), f.doc))
    if spec.repeat is not None:
        start = spec.repeat_start()
        g = len(spec.repeat.fields)
        for m, f in enumerate(spec.repeat.fields):
            rows.append((f"{start + m}, {start + m + g}, ...", f"{f.name}1, {f.name}2, ...", _type(f),
                         _default(f), f.doc))
        if spec.repeat.end:
            rows.append(("after the list", spec.repeat.end, "word", "required", "ends the list"))
    return rows


def _addressing(spec: CardSpec) -> str:
    if spec.is_identifier_card:
        return f"`--set {spec.name}.<{spec.key[0]}>.<FIELD>`"
    if spec.unique:
        return f"`--set {spec.name}.<FIELD>`"
    if spec.key:
        return f"entry card keyed by {', '.join(spec.key)} (not addressable)"
    return f"`--set {spec.name}.<FIELD>` when the card appears once"


def reference_markdown() -> str:
    """The whole card reference as Markdown."""
    cards = all_cards()
    out = ["# Card reference", "",
           "Generated from the card declarations (`dynresp cards --markdown`); field numbers are Nastran's "
           "(field 1 is the card name, fields 10-17 are on the first continuation line).", ""]
    for gid, title in GROUPS:
        group = [c for c in cards.values() if c.group == gid]
        if not group:
            continue
        out += [f"## {title}", ""]
        for spec in group:
            out += [f"### {spec.name}", "", spec.doc, "", f"Addressing: {_addressing(spec)}", "",
                    "| field | name | type | default | meaning |", "|---|---|---|---|---|"]
            out += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in _rows(spec)]
            if spec.example:
                out += ["", "```", spec.example, "```"]
            out.append("")
    return "\n".join(out)


def card_help(name: str | None) -> str:
    """Plain-text help: the list of cards, or one card's fields."""
    cards = all_cards()
    if name is None:
        lines = []
        for gid, title in GROUPS:
            group = [c for c in cards.values() if c.group == gid]
            if group:
                lines.append(f"{title}:")
                lines += [f"  {c.name:<9} {c.doc}" for c in group]
        return "\n".join(lines)
    spec = cards.get(name.upper())
    if spec is None:
        from ..errors import DeckError
        from .deck import suggest

        raise DeckError(f"unknown card {name!r}{suggest(name.upper(), cards)}")
    lines = [f"{spec.name}: {spec.doc}", f"addressing: {_addressing(spec)}", ""]
    lines += [f"  field {a:<14} {b:<14} {c:<16} default {d:<10} {e}" for a, b, c, d, e in _rows(spec)]
    if spec.example:
        lines += ["", "example:", spec.example]
    return "\n".join(lines)
