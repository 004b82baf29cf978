"""Keep the C heap's freed memory between runs (glibc's malloc), so a run does not touch fresh pages.

A run allocates and frees arrays of a megabyte and more (the frequency responses, the modal
response and its spectra). glibc's malloc gives the top of its heap back to the system once more
than its trim threshold is free there (twice its adaptive mmap threshold, a few MB after such a
run), and the next run faults those pages in again: on the missile fin about 1500 page faults a
run, in the linear block and the rebuild (measured with ``getrusage``; about 6 ms of a 30 ms run
on the 2-core test machine). :func:`keep_heap` sets the trim threshold to ``TRIM_BYTES`` and the
mmap threshold to ``MMAP_BYTES`` (larger arrays are still mapped and unmapped on their own), once
per process and on glibc only. Nothing is changed when the user set glibc's own controls
(``MALLOC_TRIM_THRESHOLD_``, ``MALLOC_MMAP_THRESHOLD_``, ``GLIBC_TUNABLES``) or
``DYNRESP_KEEP_HEAP=0``. The cost: a process keeps up to ``TRIM_BYTES`` of freed heap.

Layer 1 (tests/test_layers.py): imported by the solvers and the layers above.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

TRIM_BYTES = 256 * 2**20
"""The free memory the heap keeps at its top (glibc ``M_TRIM_THRESHOLD``)."""
MMAP_BYTES = 32 * 2**20
"""Allocations of at least this size are mapped on their own (glibc ``M_MMAP_THRESHOLD``)."""
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h
_USER_CONTROLS = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "GLIBC_TUNABLES")
_state: dict[str, bool | None] = {"done": None}


def keep_heap() -> bool:
    """Set glibc's trim and mmap thresholds once per process (see the module docstring). Returns
    True when they are set (now or earlier), False when left alone (not glibc, opted out, or the
    user's own settings)."""
    if _state["done"] is not None:
        return bool(_state["done"])
    _state["done"] = False
    if os.environ.get("DYNRESP_KEEP_HEAP", "1") == "0" or any(v in os.environ for v in _USER_CONTROLS):
        return False
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_TRIM_THRESHOLD, TRIM_BYTES) == 1 and mallopt(_M_MMAP_THRESHOLD, MMAP_BYTES) == 1
    _state["done"] = ok
    return ok
