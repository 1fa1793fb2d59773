"""Three-dimensional beam (frame) finite elements: stiffness, consistent mass, assembly.

Two-node elements with 6 dof per node (``ux, uy, uz, rx, ry, rz``): axial extension,
St Venant torsion and bending in the two principal planes, Euler-Bernoulli or, with a
shear area given, Timoshenko (shear-corrected) bending stiffness (Przemieniecki,
*Theory of Matrix Structural Analysis*, ch. 5). Mass is consistent with the same
displacement field: the cubic Hermite mass for Euler-Bernoulli, and for Timoshenko the
shear-dependent mass of the interdependent interpolation (Przemieniecki §11.4; Friedman &
Kosmatka, Comput. Struct. 47 (1993) 473-481), translational plus, optionally, the rotary
inertia of the cross-section. (The Hermite mass beside a Timoshenko stiffness would take
the slope, shear included, for the section rotation and converge to frequencies 1 %, 9 %
and 21 % low for the first three modes of a simply supported beam of span/depth 3.3.)
Tapered members are meshed as piecewise-constant elements with the section evaluated at
element midpoints.

Local axes: ``x`` from node 1 to node 2; ``y`` in the plane of ``x`` and the element's
``orientation`` vector; ``z = x cross y``. ``iz`` is the second moment about local z
(bending in the local x-y plane, deflection ``uy``); ``iy`` about local y (deflection
``uz``).

The model is returned as an undamped [`MCK`][] with dof labels
``"n{i}.ux" ... "n{i}.rz"``; clamped dofs are removed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from absorber_opt.model import MCK, SPARSE_FROM_DOFS
from absorber_opt.structures.modal import modes

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass(frozen=True)
class Section:
    """Cross-section and material of a beam element (SI units).

    Parameters
    ----------
    youngs_modulus, shear_modulus : float
        Young's modulus E and shear modulus G of the material [Pa].
    area : float
        Cross-section area [m^2].
    iy, iz : float
        Second moments of area about the local y and z axes [m^4].
    torsion_constant : float
        St Venant torsion constant J [m^4] (GJ is the torsional stiffness).
    density : float
        Material density [kg/m^3].
    mass_factor : float, optional
        Multiplies the structural mass (smeared stiffeners, rivets, paint) [-]; default 1.
    shear_area_y, shear_area_z : float or None, optional
        Effective shear areas for shear along local y and z [m^2]; ``None`` (the default)
        for Euler-Bernoulli bending in that plane.
    rotary_inertia : bool, optional
        Include the cross-section's rotary inertia in bending; default False.
    """

    youngs_modulus: float
    shear_modulus: float
    area: float
    iy: float
    iz: float
    torsion_constant: float
    density: float
    mass_factor: float = 1.0
    shear_area_y: float | None = None
    shear_area_z: float | None = None
    rotary_inertia: bool = False

    @property
    def mass_per_length(self) -> float:
        """kg/m."""
        return self.density * self.area * self.mass_factor

    @property
    def polar_inertia_per_length(self) -> float:
        """Mass moment of inertia about the element axis per length, kg m^2/m."""
        return self.density * (self.iy + self.iz) * self.mass_factor


@dataclass(frozen=True)
class Element:
    """A beam element between two nodes.

    Parameters
    ----------
    i : int
        0-based index of its first node (local x runs from it) in the nodes array.
    j : int
        0-based index of its second node.
    section : Section
        Its cross-section and material (SI).
    orientation : tuple of float, optional
        Any vector in global axes not parallel to the element, shape ``(3,)``,
        dimensionless; it fixes the local x-y plane. Default global y.
    """

    i: int
    j: int
    section: Section
    orientation: tuple[float, float, float] = (0.0, 1.0, 0.0)


@dataclass(frozen=True)
class PointMass:
    """Concentrated mass at a node.

    Parameters
    ----------
    node : int
        0-based index of the node in the nodes array.
    mass : float
        The mass [kg], on each of the node's three translations.
    inertia : tuple of float, optional
        Rotary inertias about the global x, y, z axes through the node [kg m^2], shape
        ``(3,)``; default none.
    """

    node: int
    mass: float
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class GroundSpring:
    """Springs from a node to ground along and about the global axes.

    Parameters
    ----------
    node : int
        0-based index of the node in the nodes array.
    stiffness : tuple of float
        ``(kx, ky, kz, krx, kry, krz)``, shape ``(6,)``: translational stiffnesses [N/m]
        then rotational ones [N m/rad]; 0 for no spring on that dof.
    """

    node: int
    stiffness: tuple[float, float, float, float, float, float]


# --------------------------------------------------------------------------- element level
def _bending_stiffness(EI: float, L: float, phi: float, sign: float) -> np.ndarray:
    """4x4 bending stiffness on (v1, r1, v2, r2); ``sign`` = +1 for the x-y plane (r = dv/dx),
    -1 for the x-z plane (r = -dw/dx)."""
    s = sign
    k = np.array(
        [
            [12.0, 6 * L * s, -12.0, 6 * L * s],
            [6 * L * s, (4 + phi) * L**2, -6 * L * s, (2 - phi) * L**2],
            [-12.0, -6 * L * s, 12.0, -6 * L * s],
            [6 * L * s, (2 - phi) * L**2, -6 * L * s, (4 + phi) * L**2],
        ]
    )
    return EI / ((1 + phi) * L**3) * k


def _bending_mass(m_per_L: float, L: float, sign: float, phi: float = 0.0) -> np.ndarray:
    """4x4 translational mass on (v1, r1, v2, r2); ``phi = 12 EI / (G A_s L^2)`` (0: the
    Euler-Bernoulli Hermite mass)."""
    s, p = sign, phi
    a = 13 / 35 + 7 / 10 * p + p**2 / 3
    b = (11 / 210 + 11 / 120 * p + p**2 / 24) * L * s
    c = 9 / 70 + 3 / 10 * p + p**2 / 6
    d = (13 / 420 + 3 / 40 * p + p**2 / 24) * L * s
    e = (1 / 105 + p / 60 + p**2 / 120) * L**2
    f = -(1 / 140 + p / 60 + p**2 / 120) * L**2
    m = np.array([[a, b, c, -d], [b, e, d, f], [c, d, a, -b], [-d, f, -b, e]])
    return m_per_L * L / (1 + p) ** 2 * m


def _rotary_mass(rho_I: float, L: float, sign: float, phi: float = 0.0) -> np.ndarray:
    """4x4 rotary-inertia mass of the section rotation on (v1, r1, v2, r2)."""
    s, p = sign, phi
    a = 6 / 5
    b = (1 / 10 - p / 2) * L * s
    e = (2 / 15 + p / 6 + p**2 / 3) * L**2
    f = (-1 / 30 - p / 6 + p**2 / 6) * L**2
    m = np.array([[a, b, -a, b], [b, e, -b, f], [-a, -b, a, -b], [b, f, -b, e]])
    return rho_I / ((1 + p) ** 2 * L) * m


def element_matrices(length: float, section: Section) -> tuple[np.ndarray, np.ndarray]:
    """Local 12x12 stiffness and consistent mass of one element.

    Dof order: ``ux1, uy1, uz1, rx1, ry1, rz1, ux2, ..., rz2`` in local axes.

    Parameters
    ----------
    length : float
        Element length, m.
    section : Section
        The element's cross-section and material (SI); its shear areas select
        Timoshenko bending and ``rotary_inertia`` the section's rotary inertia.

    Returns
    -------
    K : ndarray
        (12, 12) symmetric stiffness in local axes: N/m between translations (m), N m/rad
        between rotations (rad), N/rad between the two.
    M : ndarray
        (12, 12) symmetric consistent mass in local axes: kg between translations, kg m^2
        between rotations, kg m between the two.
    """
    L = float(length)
    s = section
    E, G = s.youngs_modulus, s.shear_modulus
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
    consistent = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    K[_AX] = E * s.area / L * pair
    K[_TOR] = G * s.torsion_constant / L * pair
    mL = s.mass_per_length
    M[_AX] = mL * L * consistent
    M[_TOR] = s.polar_inertia_per_length * L * consistent
    rho_m = s.density * s.mass_factor
    # x-y plane: deflection uy, rotation rz, second moment iz, shear along y.
    for block, inertia, shear_area, sign in (
        (_XY, s.iz, s.shear_area_y, 1.0),
        (_XZ, s.iy, s.shear_area_z, -1.0),
    ):
        phi = 0.0 if shear_area is None else 12 * E * inertia / (G * shear_area * L**2)
        K[block] = _bending_stiffness(E * inertia, L, phi, sign)
        M[block] = _bending_mass(mL, L, sign, phi)
        if s.rotary_inertia:
            M[block] += _rotary_mass(rho_m * inertia, L, sign, phi)
    return K, M


# index blocks of the local 12x12 matrices (built once: assembly calls this per element)
_AX, _TOR, _XY, _XZ = (np.ix_(d, d) for d in ([0, 6], [3, 9], [1, 5, 7, 11], [2, 4, 8, 10]))


def rotation_matrix(
    xi: Sequence[float], xj: Sequence[float], orientation: Sequence[float]
) -> np.ndarray:
    """3x3 matrix whose rows are the element's local x, y, z axes in global coordinates.

    Parameters
    ----------
    xi, xj : sequence of float
        (3,) global coordinates of the element's first and second node, m.
    orientation : sequence of float
        (3,) any vector in global axes not parallel to the element; the local y axis is its
        part normal to the element (any length, dimensionless direction).

    Returns
    -------
    ndarray
        (3, 3) orthonormal rotation ``R`` with ``v_local = R v_global``.

    Raises
    ------
    ValueError
        The element has zero length, or ``orientation`` is parallel to it.
    """
    # plain floats: assembly calls this once per element, numpy's overhead on 3-vectors
    # would dominate
    ex = [float(b) - float(a) for a, b in zip(xi, xj, strict=True)]
    L = math.hypot(*ex)
    if L == 0:
        raise ValueError("element has zero length")
    ex = [c / L for c in ex]
    v = [float(c) for c in orientation]
    dot = sum(a * b for a, b in zip(v, ex, strict=True))
    ey = [a - dot * b for a, b in zip(v, ex, strict=True)]
    n = math.hypot(*ey)
    if n < 1e-9 * math.hypot(*v):
        raise ValueError("orientation vector is parallel to the element")
    ey = [c / n for c in ey]
    (a1, a2, a3), (b1, b2, b3) = ex, ey
    ez = [a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1]
    return np.array([ex, ey, ez])


def element_global(
    xi: Sequence[float], xj: Sequence[float], section: Section, orientation: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Element stiffness and mass in global axes (12x12): ``T^T K_local T``.

    Parameters
    ----------
    xi, xj : sequence of float
        (3,) global coordinates of the element's first and second node, m.
    section : Section
        The element's cross-section and material (SI).
    orientation : sequence of float
        (3,) vector in global axes, not parallel to the element, that fixes the local
        x-y plane (see [`rotation_matrix`][absorber_opt.structures.frame3d.rotation_matrix]).

    Returns
    -------
    K : ndarray
        (12, 12) stiffness on the two nodes' global dofs ``ux .. rz`` (N/m, N/rad, N m/rad).
    M : ndarray
        (12, 12) consistent mass on the same dofs (kg, kg m, kg m^2).
    """
    R = rotation_matrix(xi, xj, orientation)
    L = math.dist(xi, xj)
    K, M = element_matrices(L, section)
    if np.array_equal(R, _I3):  # local axes are the global ones (a boom along x)
        return K, M
    T = np.kron(np.eye(4), R)
    return T.T @ K @ T, T.T @ M @ T


_I3 = np.eye(3)


# --------------------------------------------------------------------------- assembly
def dof_labels(n_nodes: int) -> tuple[str, ...]:
    """``("n0.ux", ..., "n{n-1}.rz")``.

    Parameters
    ----------
    n_nodes : int
        Number of nodes.

    Returns
    -------
    tuple of str
        The ``6 * n_nodes`` labels, node by node, in the order ``ux, uy, uz, rx, ry, rz``
        of the global matrices.
    """
    return tuple(f"n{i}.{d}" for i in range(n_nodes) for d in DOF_NAMES)


def global_matrices(
    nodes: np.ndarray,
    elements: Sequence[Element],
    point_masses: Sequence[PointMass] = (),
    springs: Sequence[GroundSpring] = (),
    sparse: bool = False,
) -> tuple[np.ndarray | scipy.sparse.csr_matrix, np.ndarray | scipy.sparse.csr_matrix]:
    """Global stiffness and mass of all ``6 * n_nodes`` dofs (no constraints applied).

    Parameters
    ----------
    nodes : ndarray
        (n_nodes, 3) global coordinates, m.
    elements : sequence of Element
        The beam elements between nodes (by index).
    point_masses : sequence of PointMass
        Concentrated masses (kg) and rotary inertias (kg m^2) at nodes.
    springs : sequence of GroundSpring
        Springs to ground at nodes (N/m, N m/rad).
    sparse : bool
        Return ``scipy.sparse.csr_matrix`` instead of dense arrays.

    Returns
    -------
    K : ndarray or scipy.sparse.csr_matrix
        (6 n_nodes, 6 n_nodes) stiffness on the dofs of
        [`dof_labels`][absorber_opt.structures.frame3d.dof_labels] (N/m, N/rad, N m/rad).
    M : ndarray or scipy.sparse.csr_matrix
        (6 n_nodes, 6 n_nodes) mass on the same dofs (kg, kg m, kg m^2).
    """
    nodes = np.asarray(nodes, float)
    n = 6 * len(nodes)
    rows, cols, kv, mv = [], [], [], []
    ends = []
    for e in elements:
        Ke, Me = element_global(nodes[e.i], nodes[e.j], e.section, e.orientation)
        ends.append((e.i, e.j))
        kv.append(Ke.ravel())
        mv.append(Me.ravel())
    if ends:  # global dof indices of every element (n_elements, 12), row-major 12x12
        idx = (6 * np.asarray(ends)[:, :, None] + np.arange(6)).reshape(len(ends), 12)
        rows.append(np.repeat(idx, 12, axis=1).ravel())
        cols.append(np.tile(idx, (1, 12)).ravel())
    for p in point_masses:
        idx = 6 * p.node + np.arange(6)
        rows.append(idx)
        cols.append(idx)
        kv.append(np.zeros(6))
        mv.append(np.array([p.mass, p.mass, p.mass, *p.inertia], float))
    for s in springs:
        idx = 6 * s.node + np.arange(6)
        rows.append(idx)
        cols.append(idx)
        kv.append(np.asarray(s.stiffness, float))
        mv.append(np.zeros(6))
    if rows:
        r, c = np.concatenate(rows), np.concatenate(cols)
        K = scipy.sparse.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tocsr()
        M = scipy.sparse.coo_matrix((np.concatenate(mv), (r, c)), shape=(n, n)).tocsr()
    else:
        K = M = scipy.sparse.csr_matrix((n, n))
    if sparse:
        return K, M
    return K.toarray(), M.toarray()


def frame_mck(
    nodes: np.ndarray,
    elements: Sequence[Element],
    point_masses: Sequence[PointMass] = (),
    springs: Sequence[GroundSpring] = (),
    clamped: Sequence[int] = (),
    fixed_dofs: Sequence[str] = (),
    meta: dict | None = None,
    sparse: bool | None = None,
) -> MCK:
    """Assemble an undamped [`MCK`][] with the clamped nodes' dofs (and any dofs
    labelled in ``fixed_dofs``, e.g. ``"n3.ux"``) removed.

    Parameters
    ----------
    nodes : ndarray
        (n_nodes, 3) global coordinates, m.
    elements : sequence of Element
        The beam elements between nodes (by index).
    point_masses : sequence of PointMass
        Concentrated masses (kg) and rotary inertias (kg m^2) at nodes.
    springs : sequence of GroundSpring
        Springs to ground at nodes (N/m, N m/rad).
    clamped : sequence of int
        Indices of the nodes whose six dofs are all fixed.
    fixed_dofs : sequence of str
        Further single dofs to fix, by label (``"n3.ux"``).
    meta : dict, optional
        Free-form description stored as the model's ``meta`` (a copy).
    sparse : bool, optional
        Hold ``scipy.sparse`` CSR matrices; ``None`` (default) for sparse from
        [`absorber_opt.model.SPARSE_FROM_DOFS`][] dofs up, dense arrays below.

    Returns
    -------
    MCK
        Mass (kg, kg m^2) and stiffness (N/m, N m/rad) on the free dofs, labelled
        ``"n{i}.ux" ... "n{i}.rz"`` in node order; ``C`` is zero, no ``rayleigh``, no
        ``attachment_dof``.
    """
    K, M = global_matrices(nodes, elements, point_masses, springs, sparse=True)
    labels = dof_labels(len(nodes))
    drop = {f"n{i}.{d}" for i in clamped for d in DOF_NAMES} | set(fixed_dofs)
    keep = np.array([k for k, lab in enumerate(labels) if lab not in drop], dtype=int)
    K = K[keep][:, keep].tocsr()
    M = M[keep][:, keep].tocsr()
    if sparse is None:
        sparse = len(keep) >= SPARSE_FROM_DOFS
    if sparse:
        C = scipy.sparse.csr_matrix(K.shape)
    else:
        K, M = K.toarray(), M.toarray()
        C = np.zeros_like(K)
    return MCK(M, C, K, tuple(labels[k] for k in keep), None, dict(meta or {}))


def natural_modes(
    mck: MCK, count: int | None = None, method: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) and mass-normalised mode shapes.

    The shared modal analysis, [`absorber_opt.structures.modal.modes`][] (shift-invert
    Lanczos for a sparse model, dense LAPACK otherwise; ``method`` forces one).

    Parameters
    ----------
    mck : MCK
        The model; only ``M`` and ``K`` are used (dense or sparse).
    count : int, optional
        Number of lowest modes; ``None`` for all (a large sparse model needs a count).
    method : {"auto", "dense", "sparse"}
        The eigen-solver; ``"auto"`` picks by the model's storage.

    Returns
    -------
    frequencies_hz : ndarray
        (count,) ascending natural frequencies, Hz.
    shapes : ndarray
        (n_dofs, count) mass-normalised modes, ``shapes[:, r]`` the r-th, with
        ``shapes.T M shapes = I`` (kg^-1/2).
    """
    return modes(mck, count, method)
