"""Writers and readers of result files, and figures.

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""
