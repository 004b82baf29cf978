"""``python -m dynresp_py``: the same as the ``dynresp`` command.

Layer 10 (the top, tests/test_layers.py): no module imports it.
"""

from .cli import main

main()
