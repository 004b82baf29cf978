"""SPLINE2, the beam spline with Nastran's meaning: checked against closed forms (rigid motions,
a cubic beam deflection and a linear twist interpolated exactly, linear / constant extrapolation
past the end grids, scipy's natural cubic spline when the slopes are not attached, a least-squares
line for a very flexible attachment) and, through the deck chain, against SPLINE1 on rigid modes.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from dynresp_py.aero.dlm import beam_spline_matrices
from dynresp_py.deck.deck import loads_deck
from dynresp_py.errors import DeckError
from dynresp_py.model.structure import build_structure

N = np.array([0.0, 0.0, 1.0])
SWEEP = 0.3  # rad: the spline axis is swept, so basic x and the spline's x differ
EY = np.array([np.sin(SWEEP), np.cos(SWEEP), 0.0])
EX = np.cross(EY, N)
O = np.array([0.2, 0.1, 0.0])
YG = np.array([0.0, 0.5, 1.3, 2.0, 2.4])
GRIDS = O + YG[:, None] * EY


def points(n: int, lo: float, hi: float, seed: int = 0) -> np.ndarray:
    """Random points of the plane z = 0 at stations lo..hi along the axis, arms -1..1."""
    rng = np.random.default_rng(seed)
    s, x = rng.uniform(lo, hi, n), rng.uniform(-1.0, 1.0, n)
    return O + s[:, None] * EY + x[:, None] * EX


def station(p: np.ndarray) -> np.ndarray:
    return (p - O) @ EY


def arm(p: np.ndarray) -> np.ndarray:
    return (p - O) @ EX


def test_rigid_motion_is_reproduced_everywhere_with_its_slope() -> None:
    """w = a + b x + c y (basic): grid w, theta_x = grad . ey, theta_y = -grad . ex; exact at any point,
    past the end grids too, and the streamwise slope is b."""
    a, b, c = 0.3, -0.7, 0.4
    grad = np.array([b, c, 0.0])
    data = np.r_[a + GRIDS @ grad, np.full(5, grad @ EY), np.full(5, -(grad @ EX))]
    p = points(40, -1.5, 4.0)
    s_load, s_ctrl, s_slope = beam_spline_matrices(GRIDS, O, EY, N, p, p)
    np.testing.assert_allclose(s_load @ data, a + p @ grad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s_ctrl @ data, a + p @ grad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s_slope @ data, b, rtol=0, atol=1e-7)  # central difference, h = 1e-6 scale


def test_cubic_bending_and_linear_twist_interpolated_exactly_and_extrapolated() -> None:
    """A cubic deflection with its slopes (attached, DTHX = 0) and a linear twist (DTHY = 0) are
    reproduced exactly between the end grids; beyond them the deflection continues along the end
    tangent and the twist stays at its end value (no load acts on the beam there)."""
    def w(s: np.ndarray) -> np.ndarray:
        return 0.2 * s ** 3 - s ** 2 + 0.5 * s + 1.0

    def dw(s: np.ndarray) -> np.ndarray:
        return 0.6 * s ** 2 - 2.0 * s + 0.5

    def th(s: np.ndarray) -> np.ndarray:
        return 0.05 + 0.1 * s

    data = np.r_[w(YG), dw(YG), th(YG)]
    p = points(60, -1.5, 4.0, seed=1)
    s_load, _, _ = beam_spline_matrices(GRIDS, O, EY, N, p, p, dtor=2.5)
    s = station(p)
    sc = np.clip(s, YG[0], YG[-1])
    expect = w(sc) + dw(sc) * (s - sc) - th(sc) * arm(p)
    np.testing.assert_allclose(s_load @ data, expect, rtol=0, atol=1e-11)


def test_slopes_not_attached_is_the_natural_cubic_spline() -> None:
    """DTHX < 0: only the deflections are attached; the beam is then scipy's natural cubic spline
    through them, continued linearly past the end grids."""
    rng = np.random.default_rng(2)
    wg = rng.normal(size=5)
    data = np.r_[wg, rng.normal(size=5), np.zeros(5)]  # the slopes given are ignored
    p = points(50, -1.0, 3.5, seed=3)
    s_load, _, _ = beam_spline_matrices(GRIDS, O, EY, N, p, p, dthx=-1.0)
    cs = CubicSpline(YG, wg, bc_type="natural")
    s = station(p)
    sc = np.clip(s, YG[0], YG[-1])
    np.testing.assert_allclose(s_load @ data, cs(sc) + cs(sc, 1) * (s - sc), rtol=0, atol=1e-11)


def test_torsion_not_attached_means_no_twist() -> None:
    data = np.r_[np.zeros(10), np.ones(5)]
    p = points(10, 0.0, 2.4)
    s_load, _, _ = beam_spline_matrices(GRIDS, O, EY, N, p, p, dthy=-1.0)
    np.testing.assert_array_equal(s_load @ data, 0.0)


def test_very_flexible_attachment_tends_to_the_least_squares_line() -> None:
    """DZ >> the beam's flexibility (slopes unattached): the spline carries no bending and becomes the
    least-squares straight line through the grid deflections; the error falls in proportion to 1/DZ."""
    rng = np.random.default_rng(4)
    wg = rng.normal(size=5)
    data = np.r_[wg, np.zeros(10)]
    p = points(20, 0.0, 2.4)
    line = np.polyval(np.polyfit(YG, wg, 1), station(p))
    err = []
    for dz in (1e4, 1e5):
        s_load, _, _ = beam_spline_matrices(GRIDS, O, EY, N, p, p, dz=dz, dthx=-1.0)
        err.append(np.abs(s_load @ data - line).max())
    assert err[1] < 1e-3 and err[1] < 0.2 * err[0], err


def test_too_few_grids_and_coincident_stations_are_errors() -> None:
    p = points(3, 0.0, 1.0)
    with pytest.raises(ValueError, match="at least 2 grids"):
        beam_spline_matrices(GRIDS[:1], O, EY, N, p, p, dthx=-1.0)
    with pytest.raises(ValueError, match="same station"):
        beam_spline_matrices(np.vstack([GRIDS[:2], GRIDS[1] + 0.3 * EX]), O, EY, N, p, p)


# --- through the deck ---------------------------------------------------------------------------


def beam_deck(spline2: str = "SPLINE2,5,101,,,7,0.0,1.0,0\n,0.0,0.0,,BOTH,0.25,0.0,0.0,0.0\n,1.0,0.0",
              rotations: bool = True) -> str:
    """The rectangular wing of test_dlm (chord 1, span 4) on a beam at x = 0.25: rigid plunge and
    pitch about x = 0.25 given as beam grid motions (pitch nose up: PHI row 5 = +1)."""
    lines = ["MODE,1,1.0", "MODE,2,2.0"]
    for gid, y in enumerate((0.5, 2.0, 3.5), start=1):
        lines.append(f"GRID,{gid},,0.25,{y},0.0")
        lines.append(f"PHI,{gid},3,1.0,0.0")
        if rotations:
            lines += [f"PHI,{gid},4,0.0,0.0", f"PHI,{gid},5,0.0,1.0"]
    lines += ["SET1,7,1,THRU,3", "CAERO1,101,1,0,8,4", ",0.0,0.0,0.0,1.0,0.0,4.0,0.0,1.0",
              spline2, "MKAERO1,0.0", ",0.1,0.3", "AERO,0,50.0,1.2,1.0,0.0"]
    return "\n".join(lines) + "\n"


def test_deck_spline2_rigid_modes_equal_spline1() -> None:
    """Rigid plunge and pitch through a beam spline (grids on one line, boxes past both end grids)
    give the Q(ik) of the same modes through the surface spline of test_dlm (both exact)."""
    from dynresp_py.aero.dlm_aero import aero_from_deck

    from .test_dlm import rect_deck

    d2 = loads_deck(beam_deck())
    d1 = loads_deck(rect_deck())
    q2 = aero_from_deck(d2, build_structure(d2), cache=False).qhh
    q1 = aero_from_deck(d1, build_structure(d1), cache=False).qhh
    np.testing.assert_allclose(q2, q1, rtol=1e-7, atol=1e-9 * np.abs(q1).max())


@pytest.mark.parametrize(("edit", "match"), [
    (("\n,1.0,0.0\nMKAERO1", "\n,0.0,0.0\nMKAERO1"), "spline axis"),
    (("SET1,7,1,THRU,3", "SET1,7,1"), "at least 2 grids"),
    (("SPLINE2,5,101", "SPLINE2,5,102"), "CAERO1 102 does not exist"),
])
def test_deck_spline2_errors_name_the_card(edit: tuple[str, str], match: str) -> None:
    from dynresp_py.aero.dlm_aero import problem_from_deck

    text = beam_deck().replace(*edit)
    if match == "at least 2 grids":
        text = text.replace(",0.0,0.0,,BOTH", ",-1.0,0.0,,BOTH")
    with pytest.raises(DeckError, match=match) as e:
        d = loads_deck(text)
        problem_from_deck(d, build_structure(d))
    assert "SPLINE2" in str(e.value)


def test_deck_spline2_without_rotation_rows_says_which() -> None:
    from dynresp_py.aero.dlm_aero import problem_from_deck

    d = loads_deck(beam_deck(rotations=False))
    with pytest.raises(DeckError, match=r"no PHI rotation row \(1,4\)"):
        problem_from_deck(d, build_structure(d))
