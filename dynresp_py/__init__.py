"""dynresp-py: nonlinear aeroelastic response by the Increased Order Model (IOM) method.

Python API (``docs/results.md``)::

    import dynresp_py as dr
    deck = dr.load_deck("fin.dat", overrides={"AERO.V": 120.0})
    res = dr.run(deck)            # or dr.run("fin.dat", overrides=...)
    res.time, res.signals["TH"], res.xi, res.status, res.diagnostics
    res.save("fin.h5")
    fl = dr.flutter("fin.dat")    # fl.velocity, fl.damping, fl.frequency, fl.crossings

Errors are :class:`DeckError` (file, line, card, field) and :class:`NumericalCheckError`.

Layer 7 (tests/test_layers.py): imported by study and the layers above.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from .errors import DeckError, DynrespError, NumericalCheckError  # noqa: E402

if TYPE_CHECKING:  # the heavy modules are imported on first use
    from .deck.deck import Deck
    from .model.model import Model
    from .result import Result
    from .solvers.iom import LinearBlockCache

def load_deck(path: str | os.PathLike[str] | Deck, overrides: dict[str, Any] | None = None) -> Deck:
    """Parse and type a deck file (a Deck is returned as is); ``overrides`` maps field addresses
    (``"AERO.V"``, ``"DFORCE.1.SCALE"``) to values, in the deck's units."""
    from .deck.deck import load_deck as _load

    return _load(path, overrides)


def build_model(deck: str | os.PathLike[str] | Deck, overrides: dict[str, Any] | None = None) -> Model:
    """The assembled :class:`~dynresp_py.model.model.Model` of a deck (or deck path)."""
    from .model.model import build

    return build(load_deck(deck, overrides))


def run(deck: str | os.PathLike[str] | Deck, overrides: dict[str, Any] | None = None,
        cache: LinearBlockCache | None = None, check_core: bool = True) -> Result:
    """The nonlinear time response by the IOM method; returns a :class:`~dynresp_py.result.Result`.

    ``deck`` is a path or a deck from :func:`load_deck`. ``cache`` (a
    :class:`~dynresp_py.solvers.iom.LinearBlockCache`) reuses the linear block across runs
    that share structure, aerodynamics, airspeed and window. ``check_core=False`` runs even
    when the linear core is unstable at the run's airspeed (NumericalCheckError otherwise).
    """
    from .solvers.iom import run_model

    return run_model(build_model(deck, overrides), cache=cache, check_core=check_core)


def flutter(deck: str | os.PathLike[str] | Deck, overrides: dict[str, Any] | None = None, **kwargs: Any) -> Any:
    """Linear flutter analysis of the deck's FLUTTER card (p-k, g or K method)."""
    from .solvers.flutter import flutter as _flutter

    return _flutter(load_deck(deck, overrides), **kwargs)


__all__ = ["DeckError", "DynrespError", "NumericalCheckError", "__version__", "build_model", "flutter",
           "load_deck", "run"]
