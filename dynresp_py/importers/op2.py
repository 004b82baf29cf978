"""Real normal modes from a Nastran OP2 file, through pyyeti (optional dependency ``[nastran]``).

pyyeti is BSD-licensed, maintained, and works with numpy 2 (pyNastran's released 1.4 pins
numpy < 2). The eigenvectors are OUGV1 (or BOPHIG) in each grid's displacement system CD;
the eigenvalue table LAMA gives the frequencies and the generalized masses and stiffnesses.

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from ..errors import DeckError
from .model import Modes

INSTALL = "pip install 'dynresp-py[nastran]'"


def pyyeti_nastran(what: str, path: str):  # noqa: ANN201
    """The ``pyyeti.nastran`` package, or a DeckError saying how to install it."""
    try:
        import pyyeti.nastran  # noqa: F401
        from pyyeti.nastran import op2, op4
    except ImportError:
        raise DeckError(f"reading {what} needs pyyeti: {INSTALL}", file=path) from None
    return op2, op4


def read_op2_modes(path: str | os.PathLike) -> Modes:
    """Frequencies (Hz), generalized masses and stiffnesses, and eigenvectors ``phi[(g, c)]`` (CD)."""
    path = str(path)
    op2, _ = pyyeti_nastran("an OP2 file", path)
    if not os.path.isfile(path):
        raise DeckError("no such file", file=path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = op2.rdpostop2(path, verbose=False, getougv1=True)
    except DeckError:
        raise
    except Exception as e:  # noqa: BLE001 (pyyeti raises anything on a damaged file)
        raise DeckError(f"not a readable OP2 file (truncated or damaged?): {type(e).__name__}: {e}",
                        file=path) from None
    mats = d.get("mats", {})
    lama = mats.get("lama")
    vecs = mats.get("ougv1") or mats.get("bophig")
    if not lama or not vecs:
        raise DeckError("the OP2 holds no real eigenvalue table (LAMA) and eigenvectors (OUGV1); write it "
                        "with PARAM,POST,-1 or -2 from a SOL 103/145 job", file=path)
    lam = np.asarray(lama[0], dtype=float)
    v = vecs[0]
    phi_all = np.asarray(v["ougv1"], dtype=float)
    dof = np.asarray(v["dof"], dtype=int)
    n = phi_all.shape[1]
    if lam.shape[0] < n:
        raise DeckError(f"the eigenvalue table has {lam.shape[0]} modes, the eigenvectors {n}", file=path)
    lam = lam[:n]
    freq, genm, genk = lam[:, 4], lam[:, 5], lam[:, 6]
    phi = {(int(g), int(c)): phi_all[i].copy() for i, (g, c) in enumerate(dof)}
    return Modes(freq.copy(), genm.copy(), genk.copy(), phi, f"OP2 {os.path.basename(path)}")
