"""Lumped-parameter model of the test beam.

``n`` equal masses ``dm = M_beam / n`` at the stations ``x_i = i L / n`` (the tip
station holds ``dm/2 + m_tip``; the root half-segment sits on the clamp)
and the stiffness from the exact flexibility matrix of the massless beam,
``K = A^-1``.

Sign convention: influence coefficients are often tabulated negative (deflection upward for
a downward force). Here ``A`` is the physically positive flexibility, the deflection at
``x_i`` in the direction of a unit force at ``x_j``, so that ``K`` is positive definite;
the two differ only by the overall sign and give the same natural frequencies once the
sign is undone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from absorber_opt.model import MCK
from absorber_opt.structures import modal
from absorber_opt.structures.beam import Beam


def stations(beam: Beam, n: int = 10) -> np.ndarray:
    """Station positions ``x_i = i L / n``, i = 1..n, m.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (stations).

    Returns
    -------
    ndarray
        (n,) station positions from the root, m; the last is the tip.
    """
    return beam.length * np.arange(1, n + 1) / n


def station_masses(beam: Beam, n: int = 10) -> np.ndarray:
    """Masses at the stations, kg: ``dm`` each, ``dm/2 + m_tip`` at the tip.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (stations).

    Returns
    -------
    ndarray
        (n,) masses, kg, with ``dm = rho A L / n``; the root half-segment's ``dm/2`` sits on
        the clamp and is not included.
    """
    dm = beam.mass / n
    m = np.full(n, dm)
    m[-1] = 0.5 * dm + beam.tip_mass
    return m


def flexibility_matrix(beam: Beam, n: int = 10) -> np.ndarray:
    """Flexibility (influence-coefficient) matrix ``A``, m/N.

    ``a_ij`` is the deflection at ``x_i`` for a unit force at ``x_j`` in the same
    direction: the cantilever part ``x_<^2 (3 x_> - x_<) / (6 EI)`` plus the rigid rotation
    about the root spring ``x_i x_j / K_t``.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (stations).

    Returns
    -------
    ndarray
        (n, n) symmetric, positive definite flexibility at the stations, m/N.
    """
    x = stations(beam, n)
    lo = np.minimum.outer(x, x)
    hi = np.maximum.outer(x, x)
    A = lo**2 * (3.0 * hi - lo) / (6.0 * beam.bending_stiffness)
    if not beam.rigid_clamp:
        A = A + np.outer(x, x) / beam.root_stiffness
    return A


def lumped_mck(beam: Beam, n: int = 10, rayleigh: tuple[float, float] | None = None) -> MCK:
    """Mass, damping and stiffness matrices of the lumped-parameter model.

    Parameters
    ----------
    beam
        the beam.
    n
        number of segments (stations), default 10.
    rayleigh
        ``(alpha, beta)`` (1/s, s) for ``C = alpha M + beta K``;
        ``None`` gives ``C = 0``.

    Returns
    -------
    MCK
        with dofs ``("w1", ..., "w{n}")`` (deflections at the stations, m) and ``attachment_dof =
        "w{n}"`` (the tip) and ``meta = {"x_m": stations, "method": "lumped"}``.
    """
    M = np.diag(station_masses(beam, n))
    K = np.linalg.inv(flexibility_matrix(beam, n))
    K = 0.5 * (K + K.T)
    dofs = tuple(f"w{i}" for i in range(1, n + 1))
    meta = {"x_m": stations(beam, n), "method": "lumped"}
    mck = MCK(M, np.zeros_like(M), K, dofs, None, meta, attachment_dof=f"w{n}")
    return mck.with_rayleigh(*rayleigh) if rayleigh is not None else mck


def natural_frequencies(beam: Beam, n: int = 10, count: int = 2) -> np.ndarray:
    """Lowest ``count`` undamped natural frequencies, Hz.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (stations).
    count : int
        Number of lowest modes (at most ``n``).

    Returns
    -------
    ndarray
        (count,) ascending natural frequencies, Hz.
    """
    return modal.modes(lumped_mck(beam, n), count)[0]


def mode_shapes(beam: Beam, n: int = 10, count: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Station positions (m) and mode shapes (n, count) of unit Euclidean norm, tip positive.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (stations).
    count : int
        Number of lowest modes (at most ``n``).

    Returns
    -------
    x_m : ndarray
        (n,) station positions ``i L / n``, i = 1..n, m.
    shapes : ndarray
        (n, count) deflections at the stations, each column of unit Euclidean norm with
        the tip entry positive (dimensionless).
    """
    mck = lumped_mck(beam, n)
    _, V = modal.modes(mck, count)
    return mck.meta["x_m"], modal.normalise_shape(V)


def tip_receptance(
    beam: Beam,
    frequencies_hz: Sequence[float] | np.ndarray,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
) -> np.ndarray:
    """Tip displacement per tip force, m/N, complex.

    ``h(omega) = [(-omega^2 M + i omega C + K)^-1]_tip,tip`` with ``C = alpha M + beta K``
    if ``rayleigh`` is given, else undamped.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    frequencies_hz : array_like
        (n_freq,) excitation frequencies, Hz (``omega = 2 pi f`` in rad/s).
    n : int
        Number of segments (stations).
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s; ``None`` for the undamped model.

    Returns
    -------
    ndarray
        (n_freq,) complex receptance ``w_tip / F_tip``, m/N.
    """
    mck = lumped_mck(beam, n, rayleigh)
    return modal.driving_point_receptance(mck, frequencies_hz, mck.attachment_dof)
