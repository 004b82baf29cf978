"""A small finite-element model of a generic missile: body beam, four wings, four fins.

numpy / scipy only (no external FE code). Used by ``make_model.py`` (which writes the deck
include files) and by the tests (as an independent reference of the modal model).

Units: SI (m, kg, N, s, rad). Global axes: X aft along the body axis, Y to starboard, Z up.

Model (paper section 2.3, simplified):

* **Body**: Euler-Bernoulli frame elements along X (tube, plus non-structural mass lumped at the
  nodes), with one joint (two coincident nodes tied by rotational springs of different pitch
  and yaw stiffness: the "connection regions" of the paper, which split body pitch and yaw
  bending).
* **Wings** (4, "+" arrangement, at X = ``x_wing``) and **fins** (4, "+" arrangement, at
  X = ``x_fin``): each a cantilever plate idealised as a frame element beam along its span on
  the hinge line, with lumped masses at chord offsets (mass, static moment and inertia about the
  hinge line of the plate section). The root node is connected to the body node through a rigid
  offset (the body radius) and six springs in the surface's own frame: three stiff translations,
  torsion about the span axis (the actuator, or the wing lock), bending about the chord axis
  (out-of-plane bending) and about the normal (in-plane bending).
* Surface frame: chord axis ``x`` (= global X, aft), span axis ``s`` (outward radial), normal
  ``n = x cross s`` ("up" of the surface seen as a right wing). A rotation about ``+s`` is
  nose-up; the strip plunge ``h`` (positive down) is ``-(u . n)`` at the hinge line.

Fins: 1 = +Z, 2 = +Y, 3 = -Z, 4 = -Y (wings the same). Fin 4 has the softest actuator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

# --- parameters ---------------------------------------------------------------------------------


@dataclass
class Surface:
    """One wing or fin (rectangular plate on a hinge line)."""

    name: str
    direction: tuple[float, float, float]  # span axis s (unit, radial)
    x_root: float  # X of the body node it is attached to, m
    span: float = 0.15  # m (from the body surface)
    chord: float = 0.10  # m
    thick: float = 0.004  # m (plate thickness for the stiffness)
    mass_per_span: float = 1.30  # kg/m (plate + fittings)
    hinge: float = 0.35  # hinge line, fraction of chord from the leading edge
    xcg: float = 0.47  # centre of mass of the section, fraction of chord
    k_torsion: float = 80.0  # Nm/rad, actuator (fin) or lock (wing), about s
    k_flap: float = 200.0  # Nm/rad, root bending about the chord axis x
    k_inplane: float = 300.0  # Nm/rad, root bending about the normal n
    n_el: int = 4  # beam elements along the span
    E: float = 70e9  # Pa
    G: float = 26e9  # Pa

    @property
    def s(self) -> np.ndarray:
        return np.asarray(self.direction, float)

    @property
    def n(self) -> np.ndarray:
        return np.cross(np.array([1.0, 0.0, 0.0]), self.s)

    @property
    def semichord(self) -> float:
        return self.chord / 2.0

    @property
    def a(self) -> float:
        """Elastic-axis (hinge line) position, semi-chords aft of mid-chord."""
        return 2.0 * self.hinge - 1.0


@dataclass
class MissileParams:
    """All the numbers of the generic missile (defaults are the shipped model)."""

    length: float = 1.60  # body length, m
    radius: float = 0.06  # body radius, m
    n_body: int = 8  # body elements
    EI_body: float = 4.8e5  # Nm^2 (steel tube, D 120 mm, wall 3.5 mm)
    GJ_body: float = 3.7e5  # Nm^2
    EA_body: float = 7.6e7  # N
    body_mass: float = 22.0  # kg (structure + non-structural), lumped at the nodes
    x_joint: float = 1.00  # the body joint
    k_joint_pitch: float = 7.8e5  # Nm/rad (bending in the XZ plane: rotation about Y)
    k_joint_yaw: float = 1.02e6  # Nm/rad (rotation about Z)
    k_joint_roll: float = 5.0e6
    k_translation: float = 1.0e8  # N/m, stiff translational springs at the joint and the roots
    zeta: float = 0.02  # modal damping ratio of every mode
    clamp_x: float | None = 0.60  # sting mount: body node clamped (None: free-free)
    k_clamp: float = 1.0e10  # N/m and Nm/rad of the clamp springs
    surfaces: list[Surface] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.surfaces:
            self.surfaces = default_surfaces()


DIRS = {1: (0.0, 0.0, 1.0), 2: (0.0, 1.0, 0.0), 3: (0.0, 0.0, -1.0), 4: (0.0, -1.0, 0.0)}
SOFT_FIN = "fin4"


def default_surfaces() -> list[Surface]:
    """Four wings (stiff lock, slightly different roots) and four fins (fin 4 softest)."""
    out = []
    wing_scatter = {1: 1.00, 2: 1.04, 3: 0.97, 4: 1.07}
    for i in range(1, 5):
        f = wing_scatter[i]
        out.append(Surface(
            f"wing{i}", DIRS[i], x_root=0.60, span=0.20, chord=0.14, thick=0.005, mass_per_span=2.2,
            hinge=0.40, xcg=0.45, k_torsion=4000.0 * f, k_flap=420.0 * f, k_inplane=3.0e4 * f,
        ))
    # actuators differ in torsional stiffness; fin 4 (softest torsion, stiffest bending) flutters first
    fin_torsion = {1: 1.45, 2: 1.40, 3: 1.50, 4: 1.00}
    fin_flap = {1: 1.00, 2: 1.04, 3: 1.08, 4: 1.14}
    fin_inplane = {1: 1.00, 2: 1.01, 3: 1.02, 4: 1.03}
    for i in range(1, 5):
        out.append(Surface(
            f"fin{i}", DIRS[i], x_root=1.40, thick=0.007, mass_per_span=1.5, k_torsion=60.0 * fin_torsion[i],
            k_flap=150.0 * fin_flap[i], k_inplane=90.0 * fin_inplane[i],
        ))
    return out


# --- elements -----------------------------------------------------------------------------------


def skew(r: np.ndarray) -> np.ndarray:
    """[r]x such that skew(r) @ v = r cross v."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def frame_stiffness(L: float, EA: float, EIy: float, EIz: float, GJ: float) -> np.ndarray:
    """12x12 local stiffness of a 3D Euler-Bernoulli frame element (local x along the axis).

    DOF order per node: ux uy uz rx ry rz. EIz bends in the local x-y plane (uy, rz), EIy in
    the x-z plane (uz, ry).
    """
    k = np.zeros((12, 12))
    a = EA / L
    t = GJ / L
    k[0, 0] = k[6, 6] = a
    k[0, 6] = k[6, 0] = -a
    k[3, 3] = k[9, 9] = t
    k[3, 9] = k[9, 3] = -t
    # bending in x-y (uy, rz): indices 1,5,7,11
    c = EIz / L**3
    idx = [1, 5, 7, 11]
    kb = c * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                       [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    k[np.ix_(idx, idx)] += kb
    # bending in x-z (uz, ry): indices 2,4,8,10 (sign of the rotation coupling flips)
    c = EIy / L**3
    idx = [2, 4, 8, 10]
    kb = c * np.array([[12, -6 * L, -12, -6 * L], [-6 * L, 4 * L * L, 6 * L, 2 * L * L],
                       [-12, 6 * L, 12, 6 * L], [-6 * L, 2 * L * L, 6 * L, 4 * L * L]])
    k[np.ix_(idx, idx)] += kb
    return k


def rotation_rows(ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """3x3 matrix whose rows are the local axes (x, y, z = x cross y) in global coordinates."""
    ex = ex / np.linalg.norm(ex)
    ey = ey - ex * (ey @ ex)
    ey = ey / np.linalg.norm(ey)
    return np.vstack([ex, ey, np.cross(ex, ey)])


def offset_map(r: np.ndarray) -> np.ndarray:
    """6x6 map from a node's (u, theta) to a rigidly attached point at offset r."""
    T = np.eye(6)
    T[0:3, 3:6] = -skew(r)
    return T


def point_mass(m: float, r: np.ndarray) -> np.ndarray:
    """6x6 nodal mass of a point mass m at offset r from the node."""
    T = np.hstack([np.eye(3), -skew(r)])
    return m * T.T @ T


# --- assembly ---------------------------------------------------------------------------------


@dataclass
class FEModel:
    """Assembled matrices and bookkeeping."""

    K: np.ndarray
    M: np.ndarray
    nodes: dict[str, int]  # node name -> node index (6 DOFs each, starting at 6*index)
    pos: dict[str, np.ndarray]  # node name -> position
    energy_groups: list[tuple[str, np.ndarray, np.ndarray]]  # (label, dofs, element K) for mode naming
    params: MissileParams

    def dof(self, node: str, comp: int) -> int:
        """Global index of component comp (1-6) of a node."""
        return 6 * self.nodes[node] + comp - 1

    def rotation_vector(self, node: str, axis: np.ndarray) -> np.ndarray:
        """Row vector r with r @ x = rotation of the node about the unit vector axis."""
        r = np.zeros(self.K.shape[0])
        for c in range(3):
            r[self.dof(node, 4 + c)] = axis[c]
        return r

    def translation_vector(self, node: str, axis: np.ndarray) -> np.ndarray:
        r = np.zeros(self.K.shape[0])
        for c in range(3):
            r[self.dof(node, 1 + c)] = axis[c]
        return r

    def hinge_vector(self, surf: Surface) -> np.ndarray:
        """Row vector of the hinge rotation: root rotation about s minus the body's (rad)."""
        body = body_node_at(self, surf.x_root)
        return self.rotation_vector(f"{surf.name}_0", surf.s) - self.rotation_vector(body, surf.s)


def body_node_at(fe: FEModel, x: float) -> str:
    best = min((n for n in fe.nodes if n.startswith("body")), key=lambda n: abs(fe.pos[n][0] - x))
    return best


def assemble(p: MissileParams, fict_inertia: float = 0.0, reduced_torsion: float | None = None,
             modified: str = SOFT_FIN) -> FEModel:
    """Assemble K and M.

    With ``fict_inertia`` > 0 a rotary inertia (kg m^2) is added on the root rotation of the
    surface ``modified`` about its span axis, and its torsion spring is set to
    ``reduced_torsion`` (Nm/rad): the modified structure of the paper's section 2.3.1.
    """
    nodes: dict[str, int] = {}
    pos: dict[str, np.ndarray] = {}

    def add_node(name: str, x: np.ndarray) -> None:
        nodes[name] = len(nodes)
        pos[name] = np.asarray(x, float)

    # body nodes (joint: two coincident nodes)
    xs = np.linspace(0.0, p.length, p.n_body + 1)
    body_names = []
    for i, x in enumerate(xs):
        add_node(f"body{i}", [x, 0, 0])
        body_names.append(f"body{i}")
        if abs(x - p.x_joint) < 1e-9:
            add_node(f"body{i}j", [x, 0, 0])
            body_names.append(f"body{i}j")
    for s in p.surfaces:
        for j in range(s.n_el + 1):
            r = p.radius + s.span * j / s.n_el
            add_node(f"{s.name}_{j}", np.array([s.x_root, 0, 0]) + r * s.s)
    ndof = 6 * len(nodes)
    K = np.zeros((ndof, ndof))
    M = np.zeros((ndof, ndof))
    groups: list[tuple[str, np.ndarray, np.ndarray]] = []

    def dofs(name: str) -> np.ndarray:
        return 6 * nodes[name] + np.arange(6)

    def add(label: str, idx: np.ndarray, ke: np.ndarray) -> None:
        K[np.ix_(idx, idx)] += ke
        groups.append((label, idx, ke))

    # body elements
    seg = p.length / p.n_body
    chain = []
    for i in range(p.n_body + 1):
        chain.append(f"body{i}")
    for i in range(p.n_body):
        a = f"body{i}j" if f"body{i}j" in nodes else f"body{i}"
        b = f"body{i + 1}"
        ke = frame_stiffness(seg, p.EA_body, p.EI_body, p.EI_body, p.GJ_body)
        R = rotation_rows(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        T = np.kron(np.eye(4), R)
        kg = T.T @ ke @ T
        idx = np.concatenate([dofs(a), dofs(b)])
        # label by plane: split the element stiffness into pitch (XZ) and yaw (XY) parts is not
        # needed for naming; the mode namer uses displacement directions of the body instead
        add("body", idx, kg)
    # joint springs
    for name in list(nodes):
        if name.endswith("j"):
            base = name[:-1]
            kd = np.diag([p.k_translation] * 3 + [p.k_joint_roll, p.k_joint_pitch, p.k_joint_yaw])
            L = np.hstack([-np.eye(6), np.eye(6)])
            add("body", np.concatenate([dofs(base), dofs(name)]), L.T @ kd @ L)
    # sting mount: the body node at clamp_x tied to the ground by very stiff springs
    if p.clamp_x is not None:
        cn = min((n for n in body_names if not n.endswith("j")), key=lambda n: abs(pos[n][0] - p.clamp_x))
        add("clamp", dofs(cn), p.k_clamp * np.eye(6))
    # body lumped mass
    m_node = p.body_mass / p.n_body
    for i in range(p.n_body + 1):
        w = 0.5 if i in (0, p.n_body) else 1.0
        m = m_node * w
        Ir = m * p.radius**2  # roll
        Ib = m * (p.radius**2 / 2 + (seg * w) ** 2 / 12)
        idx = dofs(f"body{i}")
        M[np.ix_(idx, idx)] += np.diag([m, m, m, Ir, Ib, Ib])
    for name in nodes:
        if name.startswith("body") and name.endswith("j"):
            idx = dofs(name)
            M[np.ix_(idx, idx)] += np.diag([1e-3] * 3 + [1e-6] * 3)

    # surfaces
    for s in p.surfaces:
        ex = np.array([1.0, 0, 0])
        body = min((n for n in body_names), key=lambda n: abs(pos[n][0] - s.x_root))
        root = f"{s.name}_0"
        # root springs, in the surface frame (x chord, s span, n normal)
        Rl = np.vstack([ex, s.s, s.n])
        kt = s.k_torsion
        if fict_inertia > 0 and s.name == modified and reduced_torsion is not None:
            kt = reduced_torsion
        kd_tr = Rl.T @ np.diag([p.k_translation] * 3) @ Rl
        r = pos[root] - pos[body]
        La = np.hstack([-offset_map(r), np.eye(6)])
        idx = np.concatenate([dofs(body), dofs(root)])
        kt6 = np.zeros((6, 6))
        kt6[:3, :3] = kd_tr
        add(f"{s.name} root", idx, La.T @ kt6 @ La)
        for lab, kval, axis in ((f"{s.name} torsion", kt, s.s), (f"{s.name} bending", s.k_flap, ex),
                                (f"{s.name} in-plane", s.k_inplane, s.n)):
            k6 = np.zeros((6, 6))
            k6[3:, 3:] = kval * np.outer(axis, axis)
            add(lab, idx, La.T @ k6 @ La)
        # plate beam along s: local x = s, local y = chord x, local z = n
        Lel = s.span / s.n_el
        EA = s.E * s.chord * s.thick
        EI_n = s.E * s.chord * s.thick**3 / 12  # out-of-plane: displacement along n (local z)
        EI_c = s.E * s.thick * s.chord**3 / 12  # in-plane: displacement along chord (local y)
        GJ = s.G * s.chord * s.thick**3 / 3
        R = rotation_rows(s.s, ex)
        T = np.kron(np.eye(4), R)
        ke = frame_stiffness(Lel, EA, EI_n, EI_c, GJ)
        # split the plate's energy: bending/in-plane/torsion parts by local DOF pattern
        kg = T.T @ ke @ T
        for j in range(s.n_el):
            idx = np.concatenate([dofs(f"{s.name}_{j}"), dofs(f"{s.name}_{j + 1}")])
            add(f"{s.name} plate", idx, kg)
        # masses: two points per node at (e +- rho) aft of the hinge line, plus flap inertia
        e = (s.xcg - s.hinge) * s.chord
        rho = s.chord / np.sqrt(12.0)
        for j in range(s.n_el + 1):
            w = 0.5 if j in (0, s.n_el) else 1.0
            m = s.mass_per_span * Lel * w
            idx = dofs(f"{s.name}_{j}")
            Mn = point_mass(m / 2, (e + rho) * ex) + point_mass(m / 2, (e - rho) * ex)
            Mn[3:, 3:] += m * (Lel * w) ** 2 / 12 * np.outer(ex, ex)  # flap rotary inertia
            Mn[3:, 3:] += 1e-9 * np.eye(3)
            M[np.ix_(idx, idx)] += Mn
        if fict_inertia > 0 and s.name == modified:
            idx = dofs(root)[3:]
            M[np.ix_(idx, idx)] += fict_inertia * np.outer(s.s, s.s)
    return FEModel(K, M, nodes, pos, groups, p)


# --- modes ------------------------------------------------------------------------------------


@dataclass
class Modes:
    """Elastic normal modes, unit generalized mass: phi.T M phi = I, phi.T K phi = diag(omega^2)."""

    freq: np.ndarray  # Hz
    phi: np.ndarray  # (ndof, n)
    names: list[str]


def rigid_body_vectors(fe: FEModel) -> np.ndarray:
    """The six rigid-body motions (ndof, 6): three translations and three rotations about O."""
    R = np.zeros((fe.K.shape[0], 6))
    for name, i in fe.nodes.items():
        r = fe.pos[name]
        for c in range(3):
            e = np.zeros(3)
            e[c] = 1.0
            R[6 * i + c, c] = 1.0
            R[6 * i: 6 * i + 3, 3 + c] = np.cross(e, r)
            R[6 * i + 3 + c, 3 + c] = 1.0
    return R


def normal_modes(fe: FEModel, n: int) -> Modes:
    """The n lowest elastic modes (the six rigid-body modes of the free-free model are dropped).

    Rigid-body modes are identified exactly (the six rigid motions of the free structure, built
    from the node positions) and projected out of the eigenproblem, so a near-zero elastic mode
    (the hinge mode of the modified structure) is kept.
    """
    K, M = fe.K, fe.M
    if fe.params.clamp_x is not None:
        lam, phi = sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), subset_by_index=[0, n - 1])
        return _finish(fe, lam, phi)
    rigid = rigid_body_vectors(fe)
    resid = np.abs(K @ rigid).max() / np.abs(K).max()
    if resid > 1e-9:
        raise RuntimeError(f"rigid-body motions are not stress-free (residual {resid:.1e})")
    # basis of the M-orthogonal complement of the rigid-body modes: x with rigid^T M x = 0
    B = sla.null_space((M @ rigid).T)
    Kr = B.T @ K @ B
    Mr = B.T @ M @ B
    lam, y = sla.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T), subset_by_index=[0, n - 1])
    return _finish(fe, lam, B @ y)


def _finish(fe: FEModel, lam: np.ndarray, phi: np.ndarray) -> Modes:
    M = fe.M
    n = phi.shape[1]
    # unit generalized mass and a sign convention (largest component positive)
    for j in range(n):
        gm = phi[:, j] @ M @ phi[:, j]
        phi[:, j] /= np.sqrt(gm)
        k = np.argmax(np.abs(phi[:, j]))
        if phi[k, j] < 0:
            phi[:, j] *= -1
    freq = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    return Modes(freq, phi, [name_mode(fe, phi[:, j]) for j in range(n)])


def name_mode(fe: FEModel, x: np.ndarray) -> str:
    """Name a mode by where its strain energy is (paper Table 1 style)."""
    energy: dict[str, float] = {}
    for label, idx, ke in fe.energy_groups:
        xe = x[idx]
        energy[label] = energy.get(label, 0.0) + 0.5 * xe @ ke @ xe
    for s in fe.params.surfaces:
        plate = energy.pop(f"{s.name} plate", 0.0)
        energy[f"{s.name} bending"] = energy.get(f"{s.name} bending", 0.0) + plate
    body = energy.pop("body", 0.0)
    root = {k: v for k, v in energy.items() if k.endswith(" root")}
    for k in root:
        energy.pop(k)
    energy["body"] = body + energy.pop("clamp", 0.0)
    best = max(energy, key=energy.get)
    if best == "body":
        # pitch (displacements along Z) or yaw (along Y) bending of the body
        uz = sum(x[fe.dof(n, 3)] ** 2 for n in fe.nodes if n.startswith("body"))
        uy = sum(x[fe.dof(n, 2)] ** 2 for n in fe.nodes if n.startswith("body"))
        return "body pitch bending" if uz > uy else "body yaw bending"
    surf, kind = best.split(" ", 1)
    label = surf.replace("wing", "wing ").replace("fin", "fin ")
    return f"{label} {kind}".replace("in-plane", "in-plane bending")


# --- strips ----------------------------------------------------------------------------------


@dataclass
class Strip:
    """One aerodynamic strip of a surface, centred between two beam nodes."""

    surface: str
    index: int  # 1-based along the span
    b: float  # semi-chord, m
    a: float  # pitch axis (hinge line), semi-chords aft of mid-chord
    width: float  # span of the strip, m
    h: np.ndarray  # row (ndof,): plunge of the pitch axis at mid-strip, positive down (-n)
    alpha: np.ndarray  # row (ndof,): pitch, positive nose-up (rotation about +s)


def strips(fe: FEModel, surface_names: list[str] | None = None) -> list[Strip]:
    """One strip per beam element of every surface (Hermite interpolation of the plunge).

    The plunge at mid-element is w = (w1 + w2)/2 + L/8 (w1' - w2'), with w the displacement
    along the normal n and w' = rotation about the chord axis x; the pitch is the mean of the two
    nodes' rotations about s.
    """
    out = []
    ex = np.array([1.0, 0, 0])
    for s in fe.params.surfaces:
        if surface_names is not None and s.name not in surface_names:
            continue
        Lel = s.span / s.n_el
        for j in range(s.n_el):
            n1, n2 = f"{s.name}_{j}", f"{s.name}_{j + 1}"
            w = 0.5 * (fe.translation_vector(n1, s.n) + fe.translation_vector(n2, s.n)) + Lel / 8 * (
                fe.rotation_vector(n1, ex) - fe.rotation_vector(n2, ex))
            al = 0.5 * (fe.rotation_vector(n1, s.s) + fe.rotation_vector(n2, s.s))
            out.append(Strip(s.name, j + 1, s.semichord, s.a, Lel, -w, al))
    return out


def root_bending_row(fe: FEModel, surface_name: str = SOFT_FIN) -> np.ndarray:
    """Row vector r (ndof,) with ``r @ x`` the root bending moment of a surface, N m: the moment of
    its root bending spring about the chord axis x, ``k_flap ((theta_root - theta_body) . x)``.

    By the fin's equilibrium it equals the moment about the chord axis at the root of the loads
    on the fin (positive about +x). The LOADOUT coefficients of a modal deck are
    ``root_bending_row(fe) @ modes.phi`` (one per mode, N m per unit modal coordinate).
    """
    surf = next(s for s in fe.params.surfaces if s.name == surface_name)
    body = body_node_at(fe, surf.x_root)
    ex = np.array([1.0, 0.0, 0.0])
    return surf.k_flap * (fe.rotation_vector(f"{surf.name}_0", ex) - fe.rotation_vector(body, ex))


def root_bending_coefficients(fe: FEModel, modes: Modes, surface_name: str = SOFT_FIN) -> np.ndarray:
    """The LOADOUT coefficients (n,) of a surface's root bending moment in the modes (N m per unit xi)."""
    return root_bending_row(fe, surface_name) @ modes.phi
