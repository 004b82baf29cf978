"""heap.keep_heap: glibc's trim and mmap thresholds, set once per process unless the user set their own.

Each case runs in a fresh interpreter (the setting is per process). The functional case counts the
minor page faults of a run-like pattern (four 4 MB arrays alive together, then freed) repeated: with
the heap kept the pages are reused (a handful of faults); with glibc's defaults the freed top of the
heap is trimmed and faulted in again (one fault per 4 KiB page).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt: Linux only")

PROBE = r"""
import resource, sys
import numpy as np
from dynresp_py.heap import keep_heap
kept = keep_heap() if sys.argv[1] == "1" else False
b = np.empty(2**19)  # 4 MB, mapped on its own: freeing it raises glibc's adaptive thresholds to
del b                # 4 MB (mmap) and 8 MB (trim)
def run():  # a run's pattern: several arrays of a few MB alive together, then all freed
    arrays = [np.ones(2**19 - 4096) for _ in range(4)]  # 4 x 4 MB from the heap
    del arrays  # 16 MB free at the heap's top: above 8 MB, glibc trims it
for _ in range(3):
    run()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
run()
print(kept, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


def _probe(call: bool, **env: str) -> tuple[bool, int]:
    e = {k: v for k, v in os.environ.items() if k not in ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_",
                                                          "GLIBC_TUNABLES", "DYNRESP_KEEP_HEAP")}
    e.update(env)
    out = subprocess.run([sys.executable, "-c", PROBE, "1" if call else "0"], capture_output=True, text=True,
                         env=e, check=True).stdout.split()
    return out[0] == "True", int(out[1])


def test_kept_heap_reuses_its_pages() -> None:
    kept, faults = _probe(True)
    if not kept:
        pytest.skip("not glibc: mallopt is not available")
    _, faults_default = _probe(False)
    pages = 16 * 2**20 // 4096
    assert faults < pages // 20  # the freed pages were kept and reused
    assert faults_default > pages // 2  # glibc's default trims them and faults them in again


@pytest.mark.parametrize("env", [{"DYNRESP_KEEP_HEAP": "0"}, {"MALLOC_TRIM_THRESHOLD_": "1000000"},
                                 {"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=1000000"}])
def test_user_settings_win(env: dict[str, str]) -> None:
    kept, _ = _probe(True, **env)
    assert not kept
