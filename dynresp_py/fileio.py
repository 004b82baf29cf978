"""Files: every HDF5 file dynresp-py writes goes through :func:`atomic_h5`; caches key on :func:`file_digest`.

The file is written under a temporary name in the destination folder and renamed over the
destination only when complete, so a failed or interrupted write never leaves a partial file
at the output path (and readers of a shared cache never see one). The finished file gets the
permissions of a normally created file (0666 less the umask), not mkstemp's 0600.

Layer 1 (tests/test_layers.py): imported by deck and the layers above.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator

import h5py

_DIGESTS: dict[tuple, str] = {}


def file_digest(path: str | os.PathLike[str]) -> str:
    """A hash of a file's bytes (what a cache keyed on a file's content compares; raises OSError).

    The hash is remembered per (path, inode, size, modification time in ns): a file that is not
    rewritten is hashed once per process (a study reads the same Q table for every run)."""
    st = os.stat(path)
    sig = (os.path.abspath(path), st.st_ino, st.st_size, st.st_mtime_ns)
    if sig not in _DIGESTS:
        if len(_DIGESTS) > 256:
            _DIGESTS.clear()
        with open(path, "rb") as fh:
            _DIGESTS[sig] = hashlib.blake2b(fh.read(), digest_size=16).hexdigest()
    return _DIGESTS[sig]


def normal_permissions(path: str) -> None:
    """Give ``path`` the permissions of a normally created file: 0666 less the process umask."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


@contextlib.contextmanager
def atomic_h5(path: str | os.PathLike[str]) -> Iterator[h5py.File]:
    """Open a temporary HDF5 file beside ``path``; rename it to ``path`` on success, remove it on failure."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".h5", dir=folder)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        normal_permissions(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
