"""Field overrides given as text (``--set ADDR=VALUE``): parsed here, applied by the deck loader.

Base layer (imports only ``errors``): the command line and the study both use it.

Layer 1 (tests/test_layers.py): imported by deck and the layers above.
"""

from __future__ import annotations

from collections.abc import Iterable

from .errors import DeckError


def parse_set_options(items: Iterable[str]) -> dict[str, str]:
    """``["AERO.V=120", ...]`` from the command line -> ``{"AERO.V": "120"}``."""
    out: dict[str, str] = {}
    for it in items:
        if "=" not in it:
            raise DeckError(f"--set {it}: expected ADDRESS=VALUE, e.g. --set AERO.V=120")
        k, v = it.split("=", 1)
        if not k.strip() or not v.strip():
            raise DeckError(f"--set {it}: expected ADDRESS=VALUE, e.g. --set AERO.V=120")
        out[k.strip()] = v.strip()
    return out
