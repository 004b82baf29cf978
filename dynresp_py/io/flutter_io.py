"""The ``dynresp flutter`` result file (HDF5, ``docs/results.md``), written atomically.

Contract datasets under ``/flutter``: ``velocity`` (nv,), ``damping`` (nv, nr) (g = 2 Re p /
Im p), ``frequency`` (nv, nr) in Hz, ``crossings`` (nc, 3): velocity, frequency (Hz), root
number, in order of velocity. Extensions: ``kfreq`` (nv, nr) reduced frequency
``omega REFC / (2V)``, ``eigenvalue`` (nv, nr) complex p (1/s), ``converged`` (nv, nr),
``divergence`` (nd, 2): velocity, root number; ``vectors`` (nv, n, nr) complex root
eigenvectors; PKNL: ``point_density`` (nv,) and ``crossing_density`` (nc,); K / KE over reduced
frequencies: ``root_velocity`` (nv, nr), each root's airspeed. Root numbers are 1-based (attribute
``root_index_base`` = 1).

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from .. import __version__
from ..fileio import atomic_h5

if TYPE_CHECKING:
    from ..solvers.flutter import FlutterResult


def write_flutter(res: FlutterResult, path: str | os.PathLike[str]) -> None:
    """Write a FlutterResult to ``path`` atomically (``dynresp_py.fileio.atomic_h5``)."""
    with atomic_h5(path) as f:
        g = f.create_group("flutter")
        g.create_dataset("velocity", data=np.asarray(res.velocity, dtype=float))
        g.create_dataset("damping", data=np.asarray(res.damping, dtype=float))
        g.create_dataset("frequency", data=np.asarray(res.frequency, dtype=float))
        g.create_dataset("crossings", data=np.asarray(res.crossings, dtype=float).reshape(-1, 3))
        g.create_dataset("kfreq", data=np.asarray(res.kfreq, dtype=float))
        g.create_dataset("eigenvalue", data=np.asarray(res.eigenvalue, dtype=complex))
        g.create_dataset("converged", data=np.asarray(res.converged, dtype=bool))
        g.create_dataset("divergence", data=np.asarray(res.divergences, dtype=float).reshape(-1, 2))
        g.create_dataset("vectors", data=np.asarray(res.vectors, dtype=complex))
        for name in ("point_density", "crossing_density", "root_velocity"):   # PKNL; K / KE over k
            if getattr(res, name, None) is not None:
                g.create_dataset(name, data=np.asarray(getattr(res, name), dtype=float))
        g["crossings"].attrs["columns"] = "velocity,frequency_hz,root"
        g["divergence"].attrs["columns"] = "velocity,root"
        g.attrs["method"] = res.method
        g.attrs["density"] = float(res.density)
        g.attrs["refc"] = float(res.refc)
        g.attrs["root_index_base"] = 1
        g.attrs["damping_convention"] = "g = 2 Re(p)/Im(p); zero-frequency roots: g = 2 Re(p) (REFC/2)/V"
        g.attrs["warnings"] = "\n".join(res.warnings)
        f.attrs["version"] = __version__
        f.attrs["deck"] = str(getattr(res, "deck", ""))
        f.attrs["kind"] = "flutter"


def read_flutter(path: str | os.PathLike[str]) -> FlutterResult:
    """Read a flutter result file back into a FlutterResult (DeckError for a file that is not one)."""
    from ..errors import DeckError
    from ..solvers.flutter import FlutterResult

    path = os.fspath(path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise DeckError(f"cannot open as a flutter result file: {e}", file=path) from None
    with f:
        g = f.get("flutter")
        if not isinstance(g, h5py.Group) or not all(n in g for n in ("velocity", "damping", "frequency",
                                                                      "crossings")):
            raise DeckError("not a dynresp flutter result file (no /flutter velocity, damping, frequency, "
                            "crossings)", file=path)

        def get(name: str, default: Any) -> Any:
            return g[name][()] if name in g else default

        v = g["velocity"][()]
        d = g["damping"][()]
        return FlutterResult(
            method=str(g.attrs.get("method", "")), velocity=v, damping=d, frequency=g["frequency"][()],
            kfreq=get("kfreq", np.zeros_like(d)), eigenvalue=get("eigenvalue", np.zeros(d.shape, complex)),
            converged=get("converged", np.ones(d.shape, bool)), crossings=g["crossings"][()].reshape(-1, 3),
            divergences=get("divergence", np.zeros((0, 2))).reshape(-1, 2),
            vectors=get("vectors", np.zeros((len(v), 0, d.shape[1]), complex)),
            density=float(g.attrs.get("density", np.nan)), refc=float(g.attrs.get("refc", np.nan)),
            warnings=[w for w in str(g.attrs.get("warnings", "")).split("\n") if w],
            deck=str(f.attrs.get("deck", "")), point_density=get("point_density", None),
            crossing_density=get("crossing_density", None), root_velocity=get("root_velocity", None))
