"""Finite-element model of the test beam.

Euler-Bernoulli beam elements with cubic Hermite shape functions (deflection ``w`` and
rotation ``theta = dw/dx`` at each node), ``n`` equal elements, nodes ``0..n`` at
``x = i L / n``. The root node's deflection is fixed; its rotation is restrained by the
torsional spring ``K_t`` (NASTRAN: a torsional SPRING element) or fixed for a rigid
clamp. The tip mass is a concentrated mass on the tip node's deflection (NASTRAN: a
MASS element).

Mass formulation:

- ``"lumped"`` (default): half of each element's mass on the deflection of each of its
  nodes, no rotary inertia, as NASTRAN's default lumped mass for BEAM elements. The
  rotations are then massless; [`absorber_opt.structures.modal`][] condenses them. This is
  the formulation that reproduces published NASTRAN BEAM results (see the case study and
  ``tests/test_beam_methods.py``); it is the same discrete system as the lumped-parameter
  model, because Hermite elements are exact for static nodal loads.
- ``"consistent"``: the consistent element mass matrix; frequencies converge to the
  continuous solution from above as ``h^4``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from absorber_opt.model import MCK
from absorber_opt.structures import modal
from absorber_opt.structures.beam import Beam

MASS_FORMULATIONS = ("lumped", "consistent")


def element_stiffness(EI: float, h: float) -> np.ndarray:
    """Euler-Bernoulli element stiffness, dofs ``(w1, theta1, w2, theta2)``, N/m and N m/rad.

    Parameters
    ----------
    EI : float
        Bending stiffness, N m^2.
    h : float
        Element length, m.

    Returns
    -------
    ndarray
        (4, 4) symmetric stiffness: N/m between deflections, N/rad (N m/m) between a
        deflection and a rotation, N m/rad between rotations.
    """
    return (EI / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )


def element_mass(m_per_length: float, h: float, mass: str = "lumped") -> np.ndarray:
    """Element mass matrix, dofs ``(w1, theta1, w2, theta2)``: ``"lumped"`` or ``"consistent"``.

    Parameters
    ----------
    m_per_length : float
        Mass per unit length ``rho A``, kg/m.
    h : float
        Element length, m.
    mass : {"lumped", "consistent"}
        ``"lumped"``: half the element's mass on each node's deflection, none on the
        rotations; ``"consistent"``: the cubic Hermite mass matrix.

    Returns
    -------
    ndarray
        (4, 4) symmetric mass: kg between deflections, kg m between a deflection and a
        rotation, kg m^2 between rotations.

    Raises
    ------
    ValueError
        An unknown ``mass``.
    """
    me = m_per_length * h
    if mass == "lumped":
        return np.diag([me / 2, 0.0, me / 2, 0.0])
    if mass == "consistent":
        return (me / 420.0) * np.array(
            [
                [156.0, 22 * h, 54.0, -13 * h],
                [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                [54.0, 13 * h, 156.0, -22 * h],
                [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
            ]
        )
    raise ValueError(f"mass must be one of {MASS_FORMULATIONS}, got {mass!r}")


def beam_mck(
    beam: Beam,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
    mass: str = "lumped",
) -> MCK:
    """Assembled FE model.

    Parameters
    ----------
    beam
        the beam.
    n
        number of elements (default 10).
    rayleigh
        ``(alpha, beta)`` for ``C = alpha M + beta K``; ``None`` gives ``C = 0``.
    mass
        ``"lumped"`` (default, NASTRAN-like) or ``"consistent"``.

    Returns
    -------
    MCK
        with dofs ``("n0.ry",)`` (only with a flexible root spring) followed by ``"n1.w", "n1.ry",
        ..., "n{n}.w", "n{n}.ry"`` (m, rad), and ``attachment_dof = "n{n}.w"`` (the tip), ``meta =
        {"x_m": node positions 1..n, "method": "fem", "mass": mass}``.
    """
    h = beam.length / n
    N = 2 * (n + 1)  # all nodes, (w, theta) each, before the root constraints
    K = np.zeros((N, N))
    M = np.zeros((N, N))
    ke = element_stiffness(beam.bending_stiffness, h)
    me = element_mass(beam.mass_per_length, h, mass)
    for e in range(n):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    M[2 * n, 2 * n] += beam.tip_mass
    keep = list(range(1, N)) if not beam.rigid_clamp else list(range(2, N))
    if not beam.rigid_clamp:
        K[1, 1] += beam.root_stiffness
    K, M = K[np.ix_(keep, keep)], M[np.ix_(keep, keep)]
    labels = [f"n{i}.{q}" for i in range(n + 1) for q in ("w", "ry")]
    dofs = tuple(labels[i] for i in keep)
    meta = {
        "x_m": beam.length * np.arange(1, n + 1) / n,
        "method": "fem",
        "mass": mass,
    }
    mck = MCK(M, np.zeros_like(M), K, dofs, None, meta, attachment_dof=f"n{n}.w")
    return mck.with_rayleigh(*rayleigh) if rayleigh is not None else mck


def natural_frequencies(
    beam: Beam, n: int = 10, count: int = 2, mass: str = "lumped"
) -> np.ndarray:
    """Lowest ``count`` undamped natural frequencies, Hz.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of equal elements.
    count : int
        Number of lowest modes.
    mass : {"lumped", "consistent"}
        The element mass formulation (see the module docstring).

    Returns
    -------
    ndarray
        (count,) ascending natural frequencies, Hz.
    """
    return modal.modes(beam_mck(beam, n, mass=mass), count)[0]


def mode_shapes(
    beam: Beam, n: int = 10, count: int = 2, mass: str = "lumped"
) -> tuple[np.ndarray, np.ndarray]:
    """Node positions ``x_i = i L / n`` (m) and nodal deflection shapes of unit Euclidean norm.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of equal elements.
    count : int
        Number of lowest modes.
    mass : {"lumped", "consistent"}
        The element mass formulation (see the module docstring).

    Returns
    -------
    x_m : ndarray
        (n,) positions of nodes 1..n, m (the root node 0 is not included).
    shapes : ndarray
        (n, count) the modes' deflections at those nodes (rotations left out), each column
        of unit Euclidean norm with the tip entry positive (dimensionless).
    """
    mck = beam_mck(beam, n, mass=mass)
    _, V = modal.modes(mck, count)
    w_rows = [mck.index(f"n{i}.w") for i in range(1, n + 1)]
    return mck.meta["x_m"], modal.normalise_shape(V[w_rows])


def tip_receptance(
    beam: Beam,
    frequencies_hz: Sequence[float] | np.ndarray,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
    mass: str = "lumped",
) -> np.ndarray:
    """Tip displacement per tip force, m/N, complex: ``[(-w^2 M + i w C + K)^-1]_tip,tip``.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    frequencies_hz : array_like
        (n_freq,) excitation frequencies, Hz.
    n : int
        Number of equal elements.
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s for ``C = alpha M + beta K``; ``None`` for ``C = 0``.
    mass : {"lumped", "consistent"}
        The element mass formulation (see the module docstring).

    Returns
    -------
    ndarray
        (n_freq,) complex receptance ``w_tip / F_tip``, m/N.
    """
    mck = beam_mck(beam, n, rayleigh, mass)
    return modal.driving_point_receptance(mck, frequencies_hz, mck.attachment_dof)
