"""The aerodynamic-model protocol shared by tables, strips and panel methods.

An :class:`AeroModel` gives the generalized aerodynamic force matrix ``Q(ik)`` of the
modal model: the generalized aerodynamic force on the modal coordinates ``xi`` is
``q Q(ik) xi`` with ``q = RHO V**2 / 2`` and the reduced frequency
``k = omega REFC / (2 V)`` (``omega`` in rad/s). The linear system in the frequency
domain is ``A(i omega) = -omega**2 GM + i omega GC + GK - q Q(i k(omega))``.

Conventions every implementation keeps:

* ``q_matrix(k)`` takes a 1-D array of reduced frequencies ``k >= 0`` and returns a
  complex array of shape ``(len(k), n, n)``; it never raises for a ``k`` above the
  range it knows: it holds or extrapolates as documented and appends a message to
  ``warnings`` naming the highest ``k`` that was requested.
* ``k_max`` is the highest reduced frequency at which ``Q`` is known (the highest
  tabulated ``k``), or ``None`` when ``Q`` is exact at every ``k`` (strip theory).
* ``n`` is the number of modal coordinates.
* ``warnings`` is a list of messages, or a method returning one (both are accepted:
  read them through :func:`aero_warnings`).

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class AeroModel(Protocol):
    """Generalized aerodynamic forces ``Q(ik)`` (per unit dynamic pressure) of a modal model."""

    n: int
    k_max: float | None

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        """``Q(ik)`` at the reduced frequencies ``k`` (shape (nk,)), complex, shape (nk, n, n)."""
        ...


def as_k_array(k: np.ndarray | float) -> np.ndarray:
    """Reduced frequencies as a 1-D float array (a scalar becomes shape (1,)); rejects k < 0."""
    arr = np.atleast_1d(np.asarray(k, dtype=float))
    if arr.ndim != 1:
        raise ValueError("k must be a scalar or a 1-D array")
    if np.any(arr < 0) or not np.all(np.isfinite(arr)):
        raise ValueError("reduced frequencies must be finite and >= 0")
    return arr


def q_terms(aero: object, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Q(ik)`` of any aerodynamic model as a short sum of fixed matrices.

    Returns ``c`` (nk, J) complex, ``idx`` (nk, J) int and ``B`` (nb, n, n) complex with
    ``Q(ik_f) = sum_j c[f, j] B[idx[f, j]]``: strips give J = 4 per section (Theodorsen's
    four coefficients times fixed modal matrices), tables J = 4 (the cubic's powers times its
    coefficient matrices); a solver assembles ``A(i omega)`` from them one frequency at a time
    without an (nk, n, n) stack. A model without a ``q_terms`` method gives its ``q_matrix``
    stack (J = 1, ``idx[f] = f``).
    """
    kk = as_k_array(k)
    f = getattr(aero, "q_terms", None)
    if callable(f):
        return f(kk)
    B = np.ascontiguousarray(aero.q_matrix(kk), dtype=complex)  # type: ignore[attr-defined]
    return np.ones((kk.size, 1), dtype=complex), np.arange(kk.size, dtype=np.int64)[:, None], B


def aero_warnings(aero: object) -> list[str]:
    """The warnings of an aerodynamic model, whether ``warnings`` is a list or a method."""
    w = getattr(aero, "warnings", None)
    if w is None:
        return []
    if callable(w):
        w = w()
    return [str(x) for x in w]


class AeroSum:
    """The sum of several aerodynamic models on the same modal coordinates.

    ``Q(ik) = sum_m Q_m(ik)``. ``k_max`` is the smallest ``k_max`` of the parts
    (``None`` when every part is exact); ``warnings`` collects the parts' warnings.
    Typical use: a tabulated ``Q`` (QHHFILE / QHH) plus STRIPTH strips.
    """

    def __init__(self, parts: list[AeroModel]) -> None:
        if not parts:
            raise ValueError("AeroSum needs at least one part")
        sizes = {int(p.n) for p in parts}
        if len(sizes) != 1:
            raise ValueError(f"aero parts have different numbers of modes: {sorted(sizes)}")
        self.parts = list(parts)
        self.n = sizes.pop()
        kms = [p.k_max for p in parts if p.k_max is not None]
        self.k_max: float | None = min(kms) if kms else None

    @property
    def warnings(self) -> list[str]:
        out: list[str] = []
        for p in self.parts:
            for w in aero_warnings(p):
                if w not in out:
                    out.append(w)
        return out

    def cache_key(self) -> str:
        """The parts' cache keys combined (``id`` for a part without one)."""
        keys = []
        for p in self.parts:
            ck = getattr(p, "cache_key", None)
            keys.append(ck() if callable(ck) else f"id:{id(p)}")
        return "sum:" + "|".join(keys)

    def q_terms(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The parts' terms side by side (see :func:`q_terms`)."""
        cs, ids, Bs, off = [], [], [], 0
        for p in self.parts:
            c, idx, B = q_terms(p, k)
            cs.append(c)
            ids.append(idx + off)
            Bs.append(B)
            off += B.shape[0]
        return np.concatenate(cs, axis=1), np.concatenate(ids, axis=1), np.concatenate(Bs, axis=0)

    def q_matrix(self, k: np.ndarray) -> np.ndarray:
        """Sum of the parts' ``Q(ik)``, complex, shape (nk, n, n)."""
        kk = as_k_array(k)
        out = np.zeros((kk.size, self.n, self.n), dtype=complex)
        for p in self.parts:
            out += p.q_matrix(kk)
        return out
