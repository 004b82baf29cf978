"""The model: modal structure with its additions, the aerodynamic model, the signal graph.

Layer 4 (tests/test_layers.py): imported within ``model`` and by solvers and the layers above.
"""

from .model import Model, build

__all__ = ["Model", "build"]
