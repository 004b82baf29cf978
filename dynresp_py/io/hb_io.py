"""The ``dynresp hb`` result file (HDF5, ``/hb/*``), written atomically.

Contract datasets under ``/hb``: ``amplitude`` (na,) of the nonlinear element's input signal
(its units); ``velocity`` (na,) the lowest speed with a zero-damping root of the quasi-linear
system, NaN where none; ``frequency`` (na,) that root's frequency in Hz; ``gain`` (na,)
complex N(A); ``lco`` (na,) +1 stable, -1 unstable, 0 undefined. Root attributes
``element`` and ``signal``. Extensions: ``/hb/velocities`` (the airspeeds searched),
``/hb/gains`` (ne, na) the describing function of each element on the signal, attribute
``bias`` (the static value of the signal about which the element is evaluated).

Layer 6 (tests/test_layers.py): imported within ``io`` and by the package root and the layers above.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__
from ..fileio import atomic_h5

if TYPE_CHECKING:
    from ..solvers.hb import HBResult


def write_hb(res: HBResult, path: str | os.PathLike[str]) -> None:
    """Write an HBResult to ``path`` atomically (no partial file on failure)."""
    with atomic_h5(path) as f:
        g = f.create_group("hb")
        g.create_dataset("amplitude", data=np.asarray(res.amplitude, dtype=float))
        g.create_dataset("velocity", data=np.asarray(res.velocity, dtype=float))
        g.create_dataset("frequency", data=np.asarray(res.frequency, dtype=float))
        g.create_dataset("gain", data=np.asarray(res.gain, dtype=complex))
        g.create_dataset("lco", data=np.asarray(res.lco, dtype=float))
        g.create_dataset("velocities", data=np.asarray(res.velocities, dtype=float))
        g.create_dataset("gains", data=np.asarray(res.gains, dtype=complex))
        g.attrs["lco_convention"] = "+1 stable (dV/dA > 0), -1 unstable (dV/dA < 0), 0 undefined"
        g.attrs["gain_convention"] = "first harmonic y ~ Re(N A exp(i psi)) of x = B + A cos(psi); Im N > 0 dissipates"
        f.attrs["element"] = res.element
        f.attrs["signal"] = res.signal
        f.attrs["bias"] = float(res.bias)
        f.attrs["warnings"] = "\n".join(res.warnings)
        f.attrs["version"] = __version__
        f.attrs["deck"] = str(res.deck)
        f.attrs["kind"] = "hb"


def plot_hb(res: HBResult, stem: str) -> list[str]:
    """V(A) and f(A) (log amplitude axis) in one two-panel PNG ``STEM_hb.png``; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.4))
    A = np.asarray(res.amplitude)
    for s, style, label in ((1, "o", "stable LCO"), (-1, "x", "unstable LCO"), (0, ".", "undefined")):
        m = np.asarray(res.lco) == s
        if np.any(m):
            ax1.semilogx(A[m], np.asarray(res.velocity)[m], style, label=label)
    ax1.semilogx(A, res.velocity, "k-", lw=0.8)
    ax1.set_ylabel("V(A), flutter speed of N(A)")
    ax1.legend(loc="best", fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax2.semilogx(A, res.frequency, "k.-", lw=0.8)
    ax2.set_ylabel("frequency, Hz")
    ax2.set_xlabel(f"amplitude of {res.signal} (its units)")
    ax2.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{os.path.basename(res.deck)}: describing function of {res.element}", fontsize=10)
    fig.tight_layout()
    path = f"{stem}_hb.png"
    tmp = f"{stem}_hb.tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return [path]
