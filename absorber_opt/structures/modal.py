"""Modal analysis of an :class:`~absorber_opt.model.MCK` model.

Undamped natural frequencies and mass-normalised mode shapes from the generalised
eigenproblem ``K phi = omega^2 M phi`` (thesis eq. 2.1.1-5), the shape normalisation of
eq. A.3-6 used to compare mode shapes, and modal damping ratios.

Massless degrees of freedom (zero rows of ``M``, e.g. the rotations of a lumped-mass
beam element model) are condensed statically before the eigen-solution and recovered
afterwards; for the undamped eigenproblem this is exact.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from absorber_opt.model import MCK

TWO_PI = 2.0 * np.pi


def _massless(M: np.ndarray) -> np.ndarray:
    """Boolean mask of the dofs that carry no mass (their row of M is zero)."""
    scale = np.max(np.abs(np.diag(M))) if M.size else 1.0
    return np.all(np.abs(M) <= 1e-14 * scale, axis=1)


def _eig(mck: MCK, count: int | None) -> tuple[np.ndarray, np.ndarray]:
    """omega^2 (rad^2/s^2, ascending) and M-orthonormal eigenvectors on all dofs."""
    M, K = np.asarray(mck.M, float), np.asarray(mck.K, float)
    free = _massless(M)
    if free.any():
        # K = [[Kmm, Kmf], [Kfm, Kff]] with f massless: w_f = -Kff^-1 Kfm w_m (exact, no inertia).
        m = ~free
        Kff, Kfm = K[np.ix_(free, free)], K[np.ix_(free, m)]
        R = -np.linalg.solve(Kff, Kfm)
        Kc = K[np.ix_(m, m)] + K[np.ix_(m, free)] @ R
        Kc = 0.5 * (Kc + Kc.T)
        lam, Vm = _eig_dense(M[np.ix_(m, m)], Kc, count)
        V = np.zeros((mck.n, Vm.shape[1]))
        V[m] = Vm
        V[free] = R @ Vm
        return lam, V
    return _eig_dense(M, K, count)


def _eig_dense(M: np.ndarray, K: np.ndarray, count: int | None) -> tuple[np.ndarray, np.ndarray]:
    n = M.shape[0]
    if count is not None and n > 400 and count <= n // 20 and _sparse(M, K):
        return _eig_sparse(M, K, count)
    subset = None if count is None else (0, min(count, n) - 1)
    lam, V = scipy.linalg.eigh(K, M, subset_by_index=subset)
    return lam, V


def _sparse(M: np.ndarray, K: np.ndarray) -> bool:
    return np.count_nonzero(K) + np.count_nonzero(M) <= 0.1 * M.size


def _eig_sparse(M: np.ndarray, K: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """A few lowest modes of a large sparse (FE) model: shift-invert Lanczos.

    A dense ``eigh`` costs O(n^3) whatever the count (its tridiagonal reduction); a sparse
    LU of ``K + M`` (banded for a beam mesh) and ARPACK cost O(n b^2) per step. The shift
    -1 rad^2/s^2 keeps ``K - sigma M`` definite for free-free models (rigid-body modes).
    """
    import scipy.sparse
    import scipy.sparse.linalg

    Ks, Ms = scipy.sparse.csc_array(K), scipy.sparse.csc_array(M)
    lam, V = scipy.sparse.linalg.eigsh(Ks, k=count, M=Ms, sigma=-1.0, which="LM", tol=0.0)
    order = np.argsort(lam)
    lam, V = lam[order], V[:, order]
    V = V / np.sqrt(np.einsum("ij,ij->j", V, Ms @ V))  # M-orthonormal (ARPACK's to tol)
    return lam, V


def modes(mck: MCK, count: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies and mass-normalised mode shapes.

    Parameters
    ----------
    mck : model; only ``M`` and ``K`` are used.
    count : number of lowest modes to return (default: all).

    Returns
    -------
    frequencies_hz : (count,) ascending natural frequencies, Hz.
    shapes : (n_dofs, count) columns ``phi_i`` with ``phi_i^T M phi_i = 1`` (units
        kg^-1/2), signed so that the tip dof (``mck.attachment_dof``, else the entry of
        largest magnitude) is positive.
    """
    lam, V = _eig(mck, count)
    freqs = np.sqrt(np.clip(lam, 0.0, None)) / TWO_PI
    tip = mck.attachment_dof
    for j in range(V.shape[1]):
        k = mck.index(tip) if tip is not None else None
        if k is None or abs(V[k, j]) < 1e-12 * np.max(np.abs(V[:, j])):
            k = int(np.argmax(np.abs(V[:, j])))  # tip at a node of this mode: largest entry
        if V[k, j] < 0:
            V[:, j] = -V[:, j]
    return freqs, V


def normalise_shape(shape: np.ndarray) -> np.ndarray:
    """Mode shape normalised as thesis eq. A.3-6: ``u / sqrt(u^T u)``, tip entry positive.

    Parameters
    ----------
    shape : (n_points,) one shape sampled at the stations (root to tip), or
        (n_points, n_modes) one shape per column.

    Returns
    -------
    The shape(s) with unit Euclidean norm over the sampled points and the last (tip)
    entry positive (if the tip entry is zero, the entry of largest magnitude is).
    """
    u = np.array(shape, dtype=float)
    one = u.ndim == 1
    u = u.reshape(len(u), -1)
    for j in range(u.shape[1]):
        col = u[:, j]
        col /= np.linalg.norm(col)
        ref = col[-1] if col[-1] != 0 else col[np.argmax(np.abs(col))]
        if ref < 0:
            col *= -1.0
    return u[:, 0] if one else u


def modal_damping_ratios(mck: MCK, count: int | None = None) -> np.ndarray:
    """Modal damping ratios ``zeta_i = phi_i^T C phi_i / (2 omega_i)``, mass-normalised phi.

    Exact for proportional (e.g. Rayleigh) damping, where ``C`` is diagonal in the modal
    basis; otherwise the usual diagonal approximation. Dimensionless.
    """
    freqs, V = modes(mck, count)
    omega = TWO_PI * freqs
    c = np.einsum("ij,ik,kj->j", V, np.asarray(mck.C, float), V)
    return c / (2.0 * omega)
