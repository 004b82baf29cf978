"""Linear flutter (a package): the p-k, g and K methods, root tracking, crossings and divergence.

The modal system is ``GM xi'' + GC xi' + GK xi = q Q(ik) xi`` with ``q = RHO V^2 / 2`` and
``k = omega REFC / (2 V)`` (see :mod:`dynresp_py.aero.base`). ``L = REFC / 2`` is the
reference length of the reduced frequency. A root is a complex eigenvalue ``p`` (1/s) of
the motion ``xi e^{p t}``, reported with

* frequency ``Im(p) / (2 pi)`` (Hz) and reduced frequency ``Im(p) L / V``;
* damping ``g = 2 Re(p) / Im(p)`` (Nastran's convention: g < 0 stable). A root with
  zero frequency (non-oscillatory, real ``p``) is reported with frequency 0 and damping
  ``g = 2 Re(p) L / V`` (twice the non-dimensional growth rate; positive = divergent).

Methods (``method``):

``PK``
    Nastran's p-k: for each root, ``[p^2 GM + p (GC - q Im Q(ik) / omega) + GK - q Re Q(ik)]``
    with ``omega = k V / L``; the root's frequency is iterated until the reduced frequency
    of the eigenvalue equals the ``k`` at which Q was evaluated.
``G``
    Chen's damping-perturbation g-method (ZAERO): with the non-dimensional ``p^ = p L / V
    = g + ik``, ``[(V/L)^2 GM p^2 + (V/L) GC p + GK - q Q(ik) - q g Q'(ik)] = 0``,
    ``Q' = dQ/dp^ = -i dQ/dk`` (at k = 0: ``Im Q(ik)/k``, the first-order damping term);
    solved for each root at the ``k`` where ``Im(g) = 0``.
``K``
    the K (V-g) method, ``[-omega^2 (GM + rho L^2 Q(ik) / (2 k^2)) + (1 + i g) GK] = 0``,
    each root solved at the ``k`` whose velocity ``omega L / k`` is the requested one;
    ``g`` is the structural damping required for harmonic motion (GC is not used).

``PKNL``
    Nastran's p-k over matched (density, airspeed) points in list order, each root continued
    from the previous point (:mod:`.pknl`).
``K`` / ``KE`` over reduced frequencies
    Nastran's K method at a list of k, each root with its own airspeed ``omega L / k`` (:mod:`.klist`).

At a crossing of ``g`` through zero all three give the same point (the equations are
exact there). Roots are tracked across airspeeds by eigenvector correlation (MAC) plus
eigenvalue proximity, assigned one-to-one with ``scipy.optimize.linear_sum_assignment``
at every eigen-solution, so no root is dropped or taken twice. Crossings of ``g`` from
negative to positive are located by refining the bracket with further solutions and
linear interpolation on the final (tiny) bracket; divergence is a zero-frequency root
whose growth rate passes zero.

Parts: :mod:`.result` (FlutterResult), :mod:`.eigenproblem` (one method's eigen-solutions),
:mod:`.tracking` (root iteration and MAC/Hungarian assignment), :mod:`.divergence`,
:mod:`.analysis` (the airspeed sweep) and :mod:`.deck_entry` (the FLUTTER card; the only part
that imports the deck and model layers).

Layer 5 (tests/test_layers.py): imported within ``solvers`` and by io and the layers above.
"""

from __future__ import annotations

from .analysis import flutter_analysis
from .deck_entry import flfact_values, flutter
from .eigenproblem import METHODS
from .klist import klist_analysis
from .pknl import pknl_analysis
from .result import FlutterResult

__all__ = ["METHODS", "FlutterResult", "flfact_values", "flutter", "flutter_analysis", "klist_analysis",
           "pknl_analysis"]
