"""The gust column of the aerodynamic models: generalized forces of a vertical gust.

A vertical gust velocity ``w_g(t)`` (positive up, i.e. along -h of a strip and along the
normal of a horizontal DLM box whose normal is +z) is given at the streamwise position x = 0
and convected with the flow: at a point x (positive aft) the gust velocity is
``w_g(t - x / V)``. Its harmonic component ``w_g e^{i omega t}`` produces the generalized
aerodynamic force

    F(omega) = q Q_hg(ik) w_g(omega) / V,     q = RHO V^2 / 2,   k = omega REFC / (2 V),

``Q_hg`` (n,) complex, the gust column (dimension of Q_hh times a length). The parts:

* STRIPTH strips (:func:`strip_gust_column`): Sears' function
  ``S(k_s) = (J0(k_s) - i J1(k_s)) C(k_s) + i J1(k_s)`` (gust referenced at mid-chord,
  ``k_s = omega b / V``, C Theodorsen's function): the lift ``L = 2 pi rho V b w_g S`` acts at the
  quarter chord, so per unit q and unit w_g / V the force P (down) is ``-4 pi b S WIDTH`` and the
  moment about the elastic axis (nose-up) ``4 pi b^2 (a + 1/2) S WIDTH``, times the phase lag
  ``exp(-i omega x_s / V)`` of the strip's mid-chord position x_s (STRIPTH field X). A flap
  strip's gust hinge moment is not modelled (its flap row of the column is 0).
* Doublet lattice (:func:`dlm_gust_column`): the normalwash per unit V at each box's
  control point is ``(N_j . e_z) exp(-i k_pa x_j)`` (k_pa = omega / V, x_j the control point);
  ``Q_hg = H_load^T diag(A) Qjj(k_pa) w`` at the tabulated k, interpolated linearly in k.
* A QHHFILE: a dataset ``qhg`` (nk, n) complex next to ``qhh``, on the same k, interpolated
  linearly in k, the last value held above the table.

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.special import j0, j1

from .base import as_k_array
from .theodorsen import theodorsen_c


def sears(k: np.ndarray | float) -> np.ndarray:
    """Sears' function S(k) (gust referenced at mid-chord), complex; S(0) = 1.

    ``S(k) = (J0(k) - i J1(k)) C(k) + i J1(k)`` with C Theodorsen's function (Hankel functions).
    """
    kk = as_k_array(k)
    return (j0(kk) - 1j * j1(kk)) * theodorsen_c(kk) + 1j * j1(kk)


class TableGust:
    """A tabulated gust column ``qhg`` (nk, n) on reduced frequencies ``k`` (linear in k, held above)."""

    def __init__(self, k: np.ndarray, qhg: np.ndarray, source: str = "") -> None:
        self.k = np.asarray(k, dtype=float)
        self.qhg = np.asarray(qhg, dtype=complex)
        self.n = int(self.qhg.shape[1])
        self.k_max: float | None = float(self.k[-1])
        self.source = source

    def column(self, k: np.ndarray) -> np.ndarray:
        """``Q_hg(ik)`` (nk, n) complex."""
        kk = np.minimum(as_k_array(k), self.k[-1])
        out = np.empty((kk.size, self.n), dtype=complex)
        for j in range(self.n):
            out[:, j] = np.interp(kk, self.k, self.qhg[:, j].real) + 1j * np.interp(kk, self.k, self.qhg[:, j].imag)
        return out


class StripGust:
    """The gust column of STRIPTH strips: Sears' function with each strip's phase lag (module docstring)."""

    k_max: float | None = None

    def __init__(self, strips: list[Any], phi_rows: list[np.ndarray], xs: list[float], refc: float) -> None:
        self.strips, self.phi_rows, self.xs, self.refc = strips, phi_rows, [float(x) for x in xs], float(refc)
        self.n = int(phi_rows[0].shape[1])

    def column(self, k: np.ndarray) -> np.ndarray:
        """``Q_hg(ik)`` (nk, n) complex at the deck's reduced frequencies ``k``."""
        kk = as_k_array(k)
        out = np.zeros((kk.size, self.n), dtype=complex)
        for s, P, x in zip(self.strips, self.phi_rows, self.xs, strict=True):
            out += strip_gust_column(kk * 2.0 * s.b / self.refc, s.b, s.a, s.width, x / s.b) @ P[:2]
        return out


def strip_gust_column(ks: np.ndarray, b: float, a: float, width: float = 1.0, x_over_b: float = 0.0) -> np.ndarray:
    """One strip's gust forces per unit q and unit w_g / V: (nk, 2) complex [P down, M_alpha nose-up].

    ``ks = omega b / V``; ``x_over_b`` the strip's mid-chord position in semi-chords (phase lag
    ``exp(-i ks x / b)``); ``a`` the elastic axis, semi-chords aft of mid-chord.
    """
    kk = as_k_array(ks)
    s = sears(kk) * np.exp(-1j * kk * x_over_b)
    return np.stack([-4.0 * np.pi * b * width * s, 4.0 * np.pi * b**2 * (a + 0.5) * width * s], axis=1)


class DlmGust:
    """The doublet lattice's gust column, tabulated at the DLM problem's k (linear in k, held above)."""

    def __init__(self, k: np.ndarray, qhg: np.ndarray) -> None:
        self._t = TableGust(k, qhg, "doublet lattice")
        self.n, self.k_max = self._t.n, self._t.k_max

    def column(self, k: np.ndarray) -> np.ndarray:
        """``Q_hg(ik)`` (nk, n) complex."""
        return self._t.column(k)


def dlm_gust_column(problem: Any, k: np.ndarray | None = None) -> np.ndarray:
    """``Q_hg`` (nk, n) of a :class:`~dynresp_py.aero.dlm.DlmProblem` at deck reduced frequencies
    ``k`` (default the problem's): ``H_load^T diag(A) Qjj(k_pa) w``, w the gust normalwash per
    unit V, ``(N_j . e_z) exp(-i k_pa x_j)`` at the control points. Antisymmetric problems
    (SYMXZ -1) see no gust (0). Units: those of Q_hh times the box displacement's length unit.
    """
    from . import dlm

    kk = np.asarray(problem.k if k is None else k, dtype=float)
    geom = dlm.box_geometry(problem.boxes)
    nb = problem.boxes.n
    out = np.zeros((kk.size, problem.n), dtype=complex)
    if problem.symmetry == -1:
        return out
    geom_aic = geom
    if problem.symmetry:
        geom_aic = dlm.box_geometry(dlm.concat_boxes([problem.boxes, dlm.mirror_xz(problem.boxes)]))
    left = (problem.h_load * geom["A"][:, None]).T
    nz = geom["N"][:, 2]
    xj = geom["offset_j"][:, 0]
    for i, kp in enumerate(dlm.panelaero_k(kk, problem.refc)):
        if problem.symmetry:
            qjj = dlm.symmetric_aic(geom_aic, nb, problem.mach, kp, problem.symmetry)
        else:
            qjj = dlm.aic(geom_aic, problem.mach, kp)
        out[i] = left @ (qjj @ (nz * np.exp(-1j * kp * xj)))
    return out


class GustSum:
    """The sum of gust columns of several aerodynamic parts."""

    def __init__(self, parts: list[Any]) -> None:
        self.parts = parts
        self.n = parts[0].n

    def column(self, k: np.ndarray) -> np.ndarray:
        """``Q_hg(ik)`` (nk, n) complex."""
        kk = as_k_array(k)
        out = np.zeros((kk.size, self.n), dtype=complex)
        for p in self.parts:
            out += p.column(kk)
        return out


# --- continuous turbulence ------------------------------------------------------------------


def dryden_psd(f: np.ndarray, sigma: float, scale: float, v: float) -> np.ndarray:
    """Dryden's vertical-turbulence PSD, one-sided in Hz: ``G(f) = sigma^2 (2 L / V) (1 + 3 u^2) / (1 + u^2)^2``,
    ``u = 2 pi f L / V`` (so ``int_0^inf G df = sigma^2``). f in Hz, sigma velocity, L length, V airspeed."""
    u = 2.0 * np.pi * np.asarray(f, dtype=float) * scale / v
    return sigma**2 * (2.0 * scale / v) * (1.0 + 3.0 * u**2) / (1.0 + u**2) ** 2


def von_karman_psd(f: np.ndarray, sigma: float, scale: float, v: float) -> np.ndarray:
    """Von Karman's vertical-turbulence PSD, one-sided in Hz:
    ``G(f) = sigma^2 (2 L / V) (1 + 8/3 (1.339 u)^2) / (1 + (1.339 u)^2)^(11/6)``, ``u = 2 pi f L / V``
    (``int_0^inf G df = sigma^2``)."""
    u = 1.339 * 2.0 * np.pi * np.asarray(f, dtype=float) * scale / v
    return sigma**2 * (2.0 * scale / v) * (1.0 + 8.0 / 3.0 * u**2) / (1.0 + u**2) ** (11.0 / 6.0)


def dlm_gust_from_deck(deck: Any, structure: Any, cache: bool = True) -> DlmGust:
    """The doublet-lattice gust column of a deck with CAERO1 cards, cached next to the deck.

    The cache is ``.dynresp_cache/qhg-<hash>.h5`` (datasets ``k``, ``qhg``; attribute ``digest``),
    keyed by the same digest of the DLM inputs as the ``Q_hh`` cache; an unreadable or stale file
    is recomputed. Decks given as text are not cached.
    """
    import os

    import h5py

    from ..fileio import atomic_h5
    from .dlm_aero import cache_file, problem_from_deck

    problem, _ = problem_from_deck(deck, structure)
    digest = problem.digest()
    path = cache_file(deck, digest) if cache else None
    if path is not None:
        path = os.path.join(os.path.dirname(path), "qhg-" + os.path.basename(path)[4:])
        try:
            with h5py.File(path, "r") as f:
                if f.attrs.get("digest", "") == digest:
                    return DlmGust(f["k"][()], f["qhg"][()])
        except (OSError, KeyError):
            pass
    q = dlm_gust_column(problem)
    if path is not None:
        try:
            with atomic_h5(path) as f:
                f.create_dataset("k", data=np.asarray(problem.k, dtype=float))
                f.create_dataset("qhg", data=q)
                f.attrs["digest"] = digest
        except OSError:
            pass  # a read-only deck folder: the column is recomputed next time
    return DlmGust(problem.k, q)
