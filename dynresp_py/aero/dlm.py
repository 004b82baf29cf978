"""Doublet-lattice generalized aerodynamic forces ``Q_hh(ik)`` through DLR's panelaero.

The chain (pure functions, no deck needed; :mod:`dynresp_py.aero.dlm_aero` reads the cards):

1. :func:`surface_boxes`: the boxes of one CAERO1 (flat trapezoid, division fractions
   along the span and the chord; uniform or AEFACT lists).
2. :func:`box_geometry`: panelaero's ``aerogrid`` (corner points, quarter-chord doublet
   line, three-quarter-chord control point, normal, area, chord) plus the load points.
3. :func:`aic`: panelaero's AIC ``Qjj(Ma, k)`` relating the normalwash at the control
   points (per unit airspeed) to the lifting-pressure coefficient of each box,
   ``dcp = Qjj w``, positive along the box normal.
4. :func:`spline_matrices`: a thin-plate surface spline (scipy's ``RBFInterpolator``,
   ``thin_plate_spline`` kernel with its linear part) from the displacement normal to the
   CAERO1 plane at the structural grids to the boxes: displacements at the load points
   and displacements and streamwise slopes (central differences of the spline) at the
   control points.
5. :func:`qhh`: ``Q_hh(ik) = H_load^T diag(A) Qjj(k) D(k)`` with the normalwash of mode j
   ``D(k)[:, j] = -(dh_j/dx + i k_pa h_j)`` at the control points, so that the generalized
   aerodynamic force is ``q Q_hh(ik) xi`` (q = RHO V^2 / 2).

Reduced frequency: the deck's ``k = omega REFC / (2 V)`` (Nastran's); panelaero's kernel
takes ``k_pa = omega / V`` per unit length ("classical" definition, see
``panelaero.DLM.calc_Ajj``). :func:`panelaero_k` converts: ``k_pa = 2 k / REFC``.

Signs: time dependence ``exp(+i omega t)``; x is the flow direction (aft positive), z up;
the displacement ``h`` is along the box normal (up for a horizontal surface), so a
positive streamwise slope ``dh/dx`` is a nose-down rotation and the normalwash is
``w/V = -(dh/dx + (i omega / V) h)``; a positive ``dcp`` pushes along the normal.

panelaero side effects are guarded: its import sets ``np.seterr(all='ignore')``
globally; :func:`panelaero_dlm` restores numpy's error state after the import, and
every call into panelaero runs under a local ``np.errstate(all='ignore')`` and a warning
filter (its singular kernel terms are expected and resolved inside panelaero).
Compatible versions: :data:`PANELAERO_SPEC` (tested with 2025.8; the API used,
``DLM.calc_Qjj(aerogrid, Ma, k)``, has been unchanged since the first release).

Layer 3 (tests/test_layers.py): imported within ``aero`` and by model, result and the layers above.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import NumericalCheckError

PANELAERO_SPEC = ">=2024.1,<2026"
"""The panelaero versions this module is written for (pyproject: ``panelaero>=2024.1,<2026``)."""

ALGORITHM_TAG = "dynresp-dlm-1"
"""Changes whenever the chain changes the numbers it produces (part of the cache key)."""

_DLM: Any = None


# --- panelaero, guarded ---------------------------------------------------------------


def panelaero_version() -> str:
    """The installed panelaero version ('' when unknown)."""
    try:
        from importlib.metadata import version

        return version("panelaero")
    except Exception:  # noqa: BLE001 - metadata may be missing in odd installs
        return ""


def _version_ok(v: str) -> bool:
    try:
        parts = tuple(int(p) for p in v.split(".")[:2])
    except ValueError:
        return False
    return (2024, 1) <= parts < (2026, 0)


def panelaero_dlm() -> Any:
    """``panelaero.DLM``, imported once with numpy's global error state restored afterwards."""
    global _DLM
    if _DLM is None:
        state = np.geterr()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                from panelaero import DLM
        except ImportError as e:  # pragma: no cover - panelaero is a dependency
            raise NumericalCheckError(
                f"the doublet-lattice method needs panelaero (pip install 'panelaero{PANELAERO_SPEC}'): {e}",
                check="panelaero") from None
        finally:
            np.seterr(**state)
        v = panelaero_version()
        if v and not _version_ok(v):
            warnings.warn(f"panelaero {v} is outside the tested range {PANELAERO_SPEC}", stacklevel=2)
        _DLM = DLM
    return _DLM


# --- reduced frequency ----------------------------------------------------------------


def panelaero_k(k: np.ndarray | float, refc: float) -> np.ndarray:
    """panelaero's reduced frequency ``omega / V`` (1/length) from the deck's ``k = omega REFC / (2 V)``."""
    return 2.0 * np.asarray(k, dtype=float) / float(refc)


def deck_k(k_pa: np.ndarray | float, refc: float) -> np.ndarray:
    """The deck's ``k = omega REFC / (2 V)`` from panelaero's ``omega / V``."""
    return 0.5 * float(refc) * np.asarray(k_pa, dtype=float)


# --- geometry -------------------------------------------------------------------------


@dataclass(frozen=True)
class Surface:
    """One CAERO1: leading-edge points 1 and 4, streamwise chords, division fractions.

    ``span`` and ``chord`` are the division points of the boxes as fractions (0 .. 1,
    strictly increasing) of side 1-4 and of the local chord. Lengths in the deck's units.
    """

    eid: int
    p1: tuple[float, float, float]
    x12: float
    p4: tuple[float, float, float]
    x43: float
    span: tuple[float, ...]
    chord: tuple[float, ...]

    @property
    def nspan(self) -> int:
        return len(self.span) - 1

    @property
    def nchord(self) -> int:
        return len(self.chord) - 1

    @property
    def nboxes(self) -> int:
        return self.nspan * self.nchord

    def box_ids(self) -> np.ndarray:
        """Box ids EID, EID+1, ... (chordwise first, then strip by strip from side 1-2)."""
        return self.eid + np.arange(self.nboxes)


def uniform_divisions(n: int) -> tuple[float, ...]:
    """n equal divisions of [0, 1] (n + 1 points)."""
    return tuple(float(x) for x in np.linspace(0.0, 1.0, int(n) + 1))


def check_divisions(d: Any) -> str | None:
    """None when ``d`` is a valid list of division fractions, else the reason."""
    a = np.asarray(d, dtype=float)
    if a.ndim != 1 or a.size < 2:
        return "needs at least two division points"
    if abs(a[0]) > 1e-9 or abs(a[-1] - 1.0) > 1e-9:
        return f"division points must run from 0.0 to 1.0 (got {a[0]:g} .. {a[-1]:g})"
    if np.any(np.diff(a) <= 0):
        return "division points must increase strictly"
    return None


@dataclass
class Boxes:
    """Doublet-lattice boxes: ids, owning CAERO1, corners (nb, 4, 3).

    Corner order is panelaero's: 1 leading edge and 2 trailing edge of the left side,
    3 trailing edge and 4 leading edge of the right side (seen from above, flow along +x),
    so the normal ``(c2 - c1) x (c4 - c1)`` points up.
    """

    ids: np.ndarray
    owner: np.ndarray
    corners: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ids.size)


def surface_boxes(s: Surface) -> Boxes:
    """The boxes of one CAERO1, numbered as Nastran does, oriented with the normal up."""
    p1 = np.asarray(s.p1, dtype=float)
    p4 = np.asarray(s.p4, dtype=float)
    ex = np.array([1.0, 0.0, 0.0])
    eta = np.asarray(s.span, dtype=float)
    xi = np.asarray(s.chord, dtype=float)
    le = p1[None, :] + eta[:, None] * (p4 - p1)[None, :]            # (ns+1, 3)
    ch = (1.0 - eta) * s.x12 + eta * s.x43                            # (ns+1,)
    pts = le[:, None, :] + (ch[:, None] * xi[None, :])[:, :, None] * ex  # (ns+1, nc+1, 3)
    corners = np.empty((s.nspan, s.nchord, 4, 3))
    corners[:, :, 0] = pts[:-1, :-1]
    corners[:, :, 1] = pts[:-1, 1:]
    corners[:, :, 2] = pts[1:, 1:]
    corners[:, :, 3] = pts[1:, :-1]
    corners = corners.reshape(-1, 4, 3)
    return Boxes(s.box_ids(), np.full(s.nboxes, s.eid), _orient(corners))


def _normals(corners: np.ndarray) -> np.ndarray:
    l1 = corners[:, 1] - corners[:, 0]
    b1 = corners[:, 3] - corners[:, 0]
    n = np.cross(l1, b1)
    return n / np.linalg.norm(n, axis=1)[:, None]


def _orient(corners: np.ndarray) -> np.ndarray:
    """Swap the sides of boxes whose normal points down (panelaero expects left-to-right boxes)."""
    n = _normals(corners)
    flip = n[:, 2] < -1e-12
    out = corners.copy()
    out[flip] = corners[flip][:, [3, 2, 1, 0]]
    return out


def concat_boxes(parts: list[Boxes]) -> Boxes:
    """All boxes of several surfaces, in order."""
    return Boxes(np.concatenate([p.ids for p in parts]), np.concatenate([p.owner for p in parts]),
                 np.concatenate([p.corners for p in parts]))


def mirror_xz(b: Boxes) -> Boxes:
    """The mirror image of the boxes in the plane y = 0 (re-oriented with the normal up)."""
    c = b.corners.copy()
    c[:, :, 1] *= -1.0
    return Boxes(b.ids.copy(), b.owner.copy(), _orient(c))


def box_geometry(b: Boxes) -> dict[str, Any]:
    """panelaero's ``aerogrid`` of the boxes, plus ``load`` (the quarter-chord load points).

    Keys: ``offset_P1``, ``offset_P3`` (ends of the quarter-chord doublet line),
    ``offset_l`` (its mid point: the sending point and the load point), ``offset_j``
    (three-quarter-chord control point), ``offset_k`` (= offset_l), ``N`` (unit normal),
    ``A`` (area), ``l`` (mean streamwise chord), ``n`` (number of boxes).
    """
    c = b.corners
    l1 = c[:, 1] - c[:, 0]
    l2 = c[:, 2] - c[:, 3]
    b1 = c[:, 3] - c[:, 0]
    b2 = c[:, 2] - c[:, 1]
    lm = 0.5 * (l1 + l2)
    bm = 0.5 * (b1 + b2)
    le_mid = c[:, 0] + 0.5 * b1
    p1 = c[:, 0] + 0.25 * l1
    p3 = c[:, 3] + 0.25 * l2
    load = le_mid + 0.25 * lm
    area = np.linalg.norm(np.cross(lm, bm), axis=1)
    if np.any(area <= 0) or np.any(lm[:, 0] <= 0):
        raise NumericalCheckError("a doublet-lattice box has zero area or zero chord", check="dlm-geometry")
    return {
        "l": lm[:, 0].copy(), "A": area, "N": _normals(c),
        "offset_l": load.copy(), "offset_k": load.copy(), "offset_j": le_mid + 0.75 * lm,
        "offset_P1": p1, "offset_P3": p3, "n": int(b.n), "load": load,
    }


# --- aerodynamic influence coefficients -------------------------------------------------


def aic(geom: dict[str, Any], mach: float, k_pa: float) -> np.ndarray:
    """panelaero's AIC ``Qjj`` (nb, nb) complex at one Mach number and ``k_pa = omega / V``.

    ``dcp = Qjj @ w``: ``w`` the normalwash per unit airspeed at the control points,
    ``dcp`` the lifting-pressure coefficient of each box, positive along its normal.
    k_pa = 0 gives the steady vortex-lattice AIC (real).
    """
    DLM = panelaero_dlm()
    grid = {key: (np.array(v, copy=True) if isinstance(v, np.ndarray) else v) for key, v in geom.items()
            if key != "load"}
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        q = DLM.calc_Qjj(grid, Ma=float(mach), k=float(k_pa))
    q = np.asarray(q, dtype=complex)
    if not np.all(np.isfinite(q)):
        raise NumericalCheckError(f"panelaero returned NaN/Inf in the AIC at Mach {mach:g}, "
                                  f"k = {k_pa:g}/length (overlapping or degenerate boxes?)", check="dlm-aic")
    return q


# --- spline -------------------------------------------------------------------------------


def plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane axes of a surface: the flow direction x and ``normal x x`` (spanwise)."""
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.cross(normal, ex)
    ny = np.linalg.norm(ey)
    if ny < 1e-9:
        raise NumericalCheckError("a lifting surface is perpendicular to the flow", check="dlm-geometry")
    return ex, ey / ny


def spline_matrices(grid_xyz: np.ndarray, origin: np.ndarray, normal: np.ndarray, load: np.ndarray,
                    ctrl: np.ndarray, smoothing: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin-plate surface spline from grid normal displacements to boxes.

    ``grid_xyz`` (ng, 3) structural grid positions, ``origin`` a point of the surface,
    ``normal`` its unit normal; ``load`` and ``ctrl`` (m, 3) the box load and control
    points. Points are projected into the surface plane (coordinates along the flow and
    across it). Returns ``(S_load, S_ctrl, S_slope)``, each (m, ng): the box normal
    displacement at the load points and at the control points, and its streamwise slope
    ``dh/dx`` at the control points, per unit normal displacement of each grid. The slope
    is a central difference of the spline (which is linear in the data, so the matrices
    are exact for any mode shape). Raises ValueError when the grids are too few or all on
    one line (the spline's linear part is then undetermined).
    """
    from scipy.interpolate import RBFInterpolator

    ex, ey = plane_axes(normal)

    def uv(p: np.ndarray) -> np.ndarray:
        d = np.asarray(p, dtype=float) - origin[None, :]
        return np.column_stack([d @ ex, d @ ey])

    src = uv(grid_xyz)
    ng = src.shape[0]
    if ng < 3:
        raise ValueError(f"a surface spline needs at least 3 grids, got {ng}")
    centred = src - src.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    scale = float(np.max(np.ptp(src, axis=0)))
    if sv.size < 2 or sv[1] <= 1e-9 * max(sv[0], 1e-300):
        raise ValueError("the spline grids lie on one line: a surface spline needs grids spread over the "
                         "surface (add points fore and aft of a beam axis)")
    try:
        rbf = RBFInterpolator(src, np.eye(ng), kernel="thin_plate_spline", degree=1,
                              smoothing=float(smoothing))
    except (ValueError, np.linalg.LinAlgError) as e:
        raise ValueError(f"the surface spline cannot be built ({e})") from None
    s_load = rbf(uv(load))
    pc = uv(ctrl)
    s_ctrl = rbf(pc)
    h = 1e-6 * max(scale, 1e-12)
    dx = np.array([h, 0.0])
    s_slope = (rbf(pc + dx) - rbf(pc - dx)) / (2.0 * h)
    return s_load, s_ctrl, s_slope


def _beam_bending(y: np.ndarray, slope: bool, dz: float, dthx: float) -> np.ndarray:
    """Coefficients of the infinite-beam bending spline (EI = 1): rows F (ng), C (ng if ``slope``),
    a0, a1; columns the data w (ng) and, with ``slope``, theta_x (ng). Deflection
    w(s) = sum F_j |s - y_j|^3 / 12 - sum C_j (s - y_j)|s - y_j| / 4 + a0 + a1 s, with the
    equilibrium sum F = 0, sum (F_j y_j + C_j) = 0 (so it is linear beyond the end grids)."""
    ng = y.size
    d = y[:, None] - y[None, :]
    ad = np.abs(d)
    blocks = [[ad ** 3 / 12.0 + dz * np.eye(ng)]]
    p_rows = [np.column_stack([np.ones(ng), y])]
    if slope:
        blocks[0].append(-d * ad / 4.0)
        blocks.append([d * ad / 4.0, -ad / 2.0 + dthx * np.eye(ng)])
        p_rows.append(np.column_stack([np.zeros(ng), np.ones(ng)]))
    a = np.block(blocks)
    p = np.vstack(p_rows)
    k = np.block([[a, p], [p.T, np.zeros((2, 2))]])
    rhs = np.vstack([np.eye(a.shape[0]), np.zeros((2, a.shape[0]))])
    return np.linalg.solve(k, rhs)


def _beam_torsion(y: np.ndarray, dtor: float, dthy: float) -> np.ndarray:
    """Coefficients of the torsion spline (GJ = EI / DTOR): rows T (ng), b0; columns theta_y (ng).
    theta(s) = -DTOR sum T_j |s - y_j| / 2 + b0 with sum T = 0 (constant beyond the end grids)."""
    ng = y.size
    a = -dtor * np.abs(y[:, None] - y[None, :]) / 2.0 + dthy * np.eye(ng)
    k = np.block([[a, np.ones((ng, 1))], [np.ones((1, ng)), np.zeros((1, 1))]])
    rhs = np.vstack([np.eye(ng), np.zeros((1, ng))])
    return np.linalg.solve(k, rhs)


def beam_spline_matrices(grid_xyz: np.ndarray, origin: np.ndarray, axis: np.ndarray, normal: np.ndarray,
                         load: np.ndarray, ctrl: np.ndarray, dz: float = 0.0, dtor: float = 1.0,
                         dthx: float = 0.0, dthy: float = 0.0
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nastran's beam spline (SPLINE2) from grid motions to boxes.

    The spline axis is the line through ``origin`` along ``axis`` projected on the surface plane
    (unit ``normal``): its y axis; x = y x normal, so (x, y, normal) is right-handed. Each grid
    gives its normal displacement w, its rotation about x (theta_x = dw/dy, the bending slope)
    and about y (theta_y, torsion; a point at +x moves by -theta_y x). The beam (EI = 1,
    GJ = 1 / DTOR) carries bending (cubic between grids, linear beyond the end grids) and
    torsion (linear between grids, constant beyond); the attachment flexibilities DZ, DTHX,
    DTHY smooth (0: the spline passes through the grid values; DTHX or DTHY < 0: that rotation
    is not attached, and with DTHY < 0 the spline has no torsion). A box point p at arm r
    (perpendicular to the axis, in the plane) moves by w(y_p) - theta_y(y_p) (r . x).
    Returns ``(S_load, S_ctrl, S_slope)``, each (m, 3 ng): the normal displacement at the load
    and control points and its streamwise (basic x) slope at the control points per unit of
    the grid data ordered ``[w_1..w_ng, theta_x_1..theta_x_ng, theta_y_1..theta_y_ng]``.
    Raises ValueError when the grids do not determine the bending (fewer than 2 distinct
    stations without attached slopes).
    """
    n = np.asarray(normal, dtype=float)
    ey = np.asarray(axis, dtype=float) - np.dot(axis, n) * n
    if np.linalg.norm(ey) < 1e-9:
        raise ValueError("the spline axis (y axis of its system) is normal to the surface")
    ey /= np.linalg.norm(ey)
    ex = np.cross(ey, n)
    o = np.asarray(origin, dtype=float)
    yg = (np.asarray(grid_xyz, dtype=float) - o) @ ey
    ng = yg.size
    slope = dthx >= 0.0
    if ng < 1 or (not slope and np.ptp(yg) <= 1e-9 * max(1.0, float(np.abs(yg).max()))):
        raise ValueError("a beam spline needs at least 2 grids at distinct stations along its axis "
                         "(or attached slopes, DTHX >= 0)")
    if ng > 1 and np.min(np.diff(np.sort(yg))) <= 1e-9 * max(1.0, float(np.ptp(yg))):
        raise ValueError("two grids of a beam spline lie at the same station along its axis")
    cb = _beam_bending(yg, slope, dz, max(dthx, 0.0))
    ct = _beam_torsion(yg, dtor, dthy) if dthy >= 0.0 else None

    def at(p: np.ndarray) -> np.ndarray:
        d = np.asarray(p, dtype=float) - o
        s = d @ ey
        xs = d @ ex
        r = s[:, None] - yg[None, :]
        ar = np.abs(r)
        basis = [ar ** 3 / 12.0]
        if slope:
            basis.append(-r * ar / 4.0)
        basis += [np.ones((s.size, 1)), s[:, None]]
        w = np.hstack(basis) @ cb                      # (m, ng or 2 ng)
        out = np.zeros((s.size, 3 * ng))
        out[:, :ng] = w[:, :ng]
        if slope:
            out[:, ng:2 * ng] = w[:, ng:]
        if ct is not None:
            th = np.hstack([-dtor * ar / 2.0, np.ones((s.size, 1))]) @ ct
            out[:, 2 * ng:] = -xs[:, None] * th
        return out

    scale = max(float(np.ptp(yg)), float(np.abs(np.asarray(ctrl) - o).max()), 1e-12)
    h = 1e-6 * scale
    dx = np.array([h, 0.0, 0.0])
    pc = np.asarray(ctrl, dtype=float)
    return at(load), at(pc), (at(pc + dx) - at(pc - dx)) / (2.0 * h)


# --- generalized aerodynamic forces -----------------------------------------------------


@dataclass
class DlmProblem:
    """Everything ``Q_hh`` depends on.

    ``boxes`` (nb boxes); ``h_load`` (nb, n): normal displacement of each box's load point
    in each mode; ``h_ctrl``, ``h_slope`` (nb, n): normal displacement and streamwise slope
    at the control points; ``mach``; ``refc`` (reference chord of the deck's k);
    ``k`` (nk,) deck reduced frequencies; ``symmetry``: 0, +1 (the mirror half moves
    symmetrically), -1 (antisymmetrically).
    """

    boxes: Boxes
    h_load: np.ndarray
    h_ctrl: np.ndarray
    h_slope: np.ndarray
    mach: float
    refc: float
    k: np.ndarray
    symmetry: int = 0

    @property
    def n(self) -> int:
        return int(self.h_load.shape[1])

    def digest(self) -> str:
        """A SHA-256 of every input (and of the algorithm tag and panelaero version)."""
        h = hashlib.sha256()
        h.update(f"{ALGORITHM_TAG}|panelaero {panelaero_version()}|{self.mach!r}|{self.refc!r}|"
                 f"{self.symmetry}|".encode())
        for a in (self.boxes.ids, self.boxes.corners, self.h_load, self.h_ctrl, self.h_slope,
                  np.asarray(self.k, dtype=float)):
            arr = np.ascontiguousarray(a)
            h.update(str(arr.shape).encode() + str(arr.dtype).encode())
            h.update(arr.tobytes())
        return h.hexdigest()


def symmetric_aic(geom_full: dict[str, Any], n: int, mach: float, k_pa: float, symmetry: int) -> np.ndarray:
    """AIC of the first ``n`` boxes of a mirrored set (``geom_full`` holds the boxes and their mirror).

    The mirror box moves like its original (``symmetry = 1``) or opposite (-1), so
    ``dcp_R = (Q_RR + symmetry Q_RL) w_R``.
    """
    q = aic(geom_full, mach, k_pa)
    return q[:n, :n] + symmetry * q[:n, n:]


BYTES_PER_BOX_PAIR = 550
"""Measured peak memory of one panelaero AIC, per (box, box) pair (about 520 bytes)."""


def check_memory(n_aic: int) -> None:
    """Refuse an AIC that would need more than ``DYNRESP_DLM_MAX_GB`` (default 8) GB of memory."""
    limit = float(os.environ.get("DYNRESP_DLM_MAX_GB", "8"))
    need = BYTES_PER_BOX_PAIR * float(n_aic) ** 2 / 1e9
    if need > limit:
        raise NumericalCheckError(
            f"{n_aic} doublet-lattice boxes (mirror included) need about {need:.1f} GB per reduced frequency "
            f"in panelaero, above the limit of {limit:g} GB: use fewer boxes, or raise DYNRESP_DLM_MAX_GB",
            check="dlm-memory")


def qhh(problem: DlmProblem, progress: Any = None) -> np.ndarray:
    """``Q_hh(ik)`` (nk, n, n) complex: the generalized aerodynamic force is ``q Q_hh xi``.

    ``Q_hh[k] = H_load^T diag(A) Qjj(k_pa) D(k_pa)``, ``D = -(H_slope + i k_pa H_ctrl)``,
    ``k_pa = 2 k / REFC``. ``progress`` is an optional callable ``(i, nk)``.
    """
    geom = box_geometry(problem.boxes)
    nb = problem.boxes.n
    check_memory(nb * (2 if problem.symmetry else 1))
    if problem.symmetry:
        geom_aic = box_geometry(concat_boxes([problem.boxes, mirror_xz(problem.boxes)]))
    else:
        geom_aic = geom
    left = (problem.h_load * geom["A"][:, None]).T  # (n, nb)
    kp = panelaero_k(problem.k, problem.refc)
    out = np.empty((kp.size, problem.n, problem.n), dtype=complex)
    for i, kk in enumerate(kp):
        if problem.symmetry:
            qjj = symmetric_aic(geom_aic, nb, problem.mach, kk, problem.symmetry)
        else:
            qjj = aic(geom_aic, problem.mach, kk)
        d = -(problem.h_slope + 1j * kk * problem.h_ctrl)
        out[i] = left @ (qjj @ d)
        if progress is not None:
            progress(i + 1, kp.size)
    return out


def box_pressures(geom: dict[str, Any], mach: float, k_pa: float, w: np.ndarray) -> np.ndarray:
    """Lifting-pressure coefficients ``dcp = Qjj w`` of the boxes for a normalwash ``w`` (per unit V)."""
    return aic(geom, mach, k_pa) @ np.asarray(w)


def recommended_k_max(boxes: Boxes, refc: float) -> float:
    """The highest deck k for which every box chord is below 0.08 V / f (the usual DLM guideline).

    ``Delta x < 0.08 V / f`` <=> ``k < 0.08 pi REFC / Delta x``.
    """
    dx = float(np.max(box_geometry(boxes)["l"]))
    return 0.08 * np.pi * float(refc) / dx
