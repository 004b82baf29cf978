"""The card registry: importing this module declares every card.

Declarations live by domain in ``cards_*.py`` modules of this package (core,
flutter, doublet lattice, ...); each is imported here, so a new domain needs only
its own module.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from __future__ import annotations

import importlib
import os
import pkgutil

from .spec import REGISTRY, CardSpec

for _m in sorted(m.name for m in pkgutil.iter_modules([os.path.dirname(__file__)])
                 if m.name.startswith("cards_")):
    importlib.import_module(f"{__package__}.{_m}")


def all_cards() -> dict[str, CardSpec]:
    """Every declared card, by name."""
    return dict(REGISTRY.cards)
