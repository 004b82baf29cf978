"""Generalized matrices from a Nastran OUTPUT4 file, through pyyeti (optional dependency ``[nastran]``).

MHH, KHH, BHH (n x n) and the modal aerodynamic matrices: either one QHH-like matrix per reduced
frequency (``QHHL1``, ``QHHL2``, ... in name order) or Nastran's QHHL list written as one
n x (n nk) matrix, the nk blocks of n columns in MKAERO order. Nastran's Q convention is this
project's: the generalized aerodynamic force is q Q(ik) xi.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import re
import warnings

import numpy as np

from ..errors import DeckError
from .op2 import pyyeti_nastran


def read_op4(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every matrix of ``path`` by upper-case name (real or complex, dense)."""
    path = str(path)
    if not os.path.isfile(path):
        raise DeckError("no such file", file=path)
    _, op4 = pyyeti_nastran("an OUTPUT4 file", path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = op4.read(path, into="list")
    except Exception as e:  # noqa: BLE001 (pyyeti raises anything on a damaged file)
        raise DeckError(f"not a readable OUTPUT4 file (truncated or damaged?): {type(e).__name__}: {e}",
                        file=path) from None
    names, mats = d[0], d[1]
    out: dict[str, np.ndarray] = {}
    for nm, a in zip(names, mats, strict=True):
        out[nm.strip().upper()] = np.asarray(a)
    if not out:
        raise DeckError("the OUTPUT4 file holds no matrix", file=path)
    return out


def qhh_list(mats: dict[str, np.ndarray], n: int, path: str) -> list[np.ndarray]:
    """The Q matrices (each n x n complex) of an OUTPUT4 file, in the order of their reduced frequencies."""
    numbered = sorted((int(mt.group(1)), k) for k in mats if (mt := re.fullmatch(r"QHH\w*?(\d+)", k)))
    if numbered:
        return [np.asarray(mats[k], dtype=complex) for _, k in numbered]
    for k in ("QHHL", "QHH", "QKHL"):
        if k in mats:
            a = np.asarray(mats[k], dtype=complex)
            if a.shape[0] != n or a.shape[1] % n:
                raise DeckError(f"{k} is {a.shape[0]} x {a.shape[1]}: expected {n} x (n k) for {n} modes",
                                file=path)
            return [a[:, j * n:(j + 1) * n] for j in range(a.shape[1] // n)]
    raise DeckError(f"no QHH matrix in the OUTPUT4 file (has: {', '.join(sorted(mats))})", file=path)
