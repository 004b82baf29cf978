"""Aerodynamic models: tabulated Q(ik), Theodorsen strips, doublet lattice.

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""
