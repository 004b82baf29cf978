"""Solvers: the IOM time response, linear flutter, diagnostics.

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""
