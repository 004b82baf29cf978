"""The deck language: text parser (``parser``), numbers (``values``), card declarations and typing.

Layer 2 (tests/test_layers.py): imported within ``deck`` and by aero, nonlinear, importers and the layers above.
"""

from .parser import RawCard, parse_file, parse_text

__all__ = ["RawCard", "parse_file", "parse_text"]
