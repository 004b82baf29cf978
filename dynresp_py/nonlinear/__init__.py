"""The nonlinear elements of the signal graph.

Layer 3 (tests/test_layers.py): imported within ``nonlinear`` and by model, result and the layers above.
"""
