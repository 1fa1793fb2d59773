"""Modal analysis of an [`MCK`][] model.

Undamped natural frequencies and mass-normalised mode shapes from the generalised
eigenproblem ``K phi = omega^2 M phi``, the shape normalisation of
unit Euclidean norm used to compare mode shapes, modal damping ratios, and the
[`ModalModel`][] of an MCK ([`from_mck`][]), and the driving-point
receptance of a small model ([`driving_point_receptance`][]).

Massless degrees of freedom (zero rows of ``M``, e.g. the rotations of a lumped-mass
beam element model) are condensed statically before the eigen-solution and recovered
afterwards; for the undamped eigenproblem this is exact.

Two solvers give the same modes: a dense symmetric eigen-solution (LAPACK, all or the
lowest modes) for small models, and for sparse models (see [`absorber_opt.model`][])
shift-invert Lanczos (ARPACK through `scipy.sparse.linalg.eigsh`) with the shift
just below zero, so that the modes nearest the shift are the lowest ones; one sparse LU
of ``K - sigma M`` serves every iteration, and massless dofs are condensed inside the
solves (block elimination), never by forming the dense condensed stiffness.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from absorber_opt.errors import SolveError
from absorber_opt.modal_model import ModalModel, dof_label, parse_dof_label
from absorber_opt.model import DENSE_MAX_DOFS, MCK, issparse

if TYPE_CHECKING:
    import scipy.sparse

TWO_PI = 2.0 * np.pi
EIG_METHODS = ("auto", "dense", "sparse")


def _massless(M) -> np.ndarray:
    """Boolean mask of the dofs that carry no mass (their row of M is zero)."""
    if issparse(M):
        import scipy.sparse  # loaded already: M is sparse

        A = abs(scipy.sparse.csr_matrix(M))
        scale = A.diagonal().max() if M.shape[0] else 1.0
        return np.asarray(A.max(axis=1).toarray()).ravel() <= 1e-14 * scale
    scale = np.max(np.abs(np.diag(M))) if M.size else 1.0
    return np.all(np.abs(M) <= 1e-14 * scale, axis=1)


def _eig(mck: MCK, count: int | None, method: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """omega^2 (rad^2/s^2, ascending) and M-orthonormal eigenvectors on all dofs."""
    if method not in EIG_METHODS:
        raise ValueError(f"method must be one of {', '.join(EIG_METHODS)}, got {method!r}")
    sparse = mck.is_sparse if method == "auto" else method == "sparse"
    n_massive = mck.n - int(_massless(mck.M).sum())
    if sparse and count is not None and count < n_massive - 1:  # ARPACK needs k < n
        import scipy.sparse  # here: only a sparse solve needs it

        return _eig_sparse(scipy.sparse.csr_matrix(mck.M), scipy.sparse.csr_matrix(mck.K), count)
    if mck.is_sparse and mck.n > DENSE_MAX_DOFS:
        raise ValueError(
            f"{'all' if count is None else count} modes of a model with {mck.n} dofs: ask "
            f"for fewer than {n_massive - 1} modes (sparse solver), or use at most "
            f"{DENSE_MAX_DOFS} dofs"
        )
    mck = mck.dense()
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
        import scipy.sparse  # here: only a sparse solve needs it

        return _eig_sparse(scipy.sparse.csr_matrix(M), scipy.sparse.csr_matrix(K), count)
    import scipy.linalg  # here: importing this module (every design) needs no SciPy

    subset = None if count is None else (0, min(count, n) - 1)
    lam, V = scipy.linalg.eigh(K, M, subset_by_index=subset)
    return lam, V


def _sparse(M: np.ndarray, K: np.ndarray) -> bool:
    """Dense arrays that hold a sparse model (an FE mesh read from a file)."""
    return np.count_nonzero(K) + np.count_nonzero(M) <= 0.1 * M.size


def _shift_and_factor(M, K):
    """The shift ``sigma`` and the sparse LU of ``K - sigma M``.

    ``sigma = -1 rad^2/s^2``: below every eigenvalue (K is semi-definite), so the nearest
    ones are the lowest, and ``K - sigma M`` is regular for free structures (rigid-body
    modes). It must stay small beside the modes sought: ``lambda = sigma + 1/theta``
    multiplies the relative error of ``theta`` by ``1 + |sigma| / lambda`` (a shift scaled to
    the stiffest dof, -6e6, cost 0.24 % on a 2000-element cantilever; -1 costs nothing).
    """
    import scipy.sparse.linalg  # sparse models only: a dense one starts without it

    sigma = -1.0
    try:
        return sigma, scipy.sparse.linalg.splu((K - sigma * M).tocsc())
    except RuntimeError as exc:  # exactly singular: K and M share a null space
        raise SolveError(f"sparse eigen-solution: K + M is singular ({exc})") from None


def _eig_sparse(
    M: scipy.sparse.csr_matrix, K: scipy.sparse.csr_matrix, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` lowest eigenpairs by shift-invert Lanczos (see the module docstring).

    With ``f`` the massless dofs and ``m`` the others, ``(Kc - sigma M_mm)^-1 v`` is the
    ``m`` part of the solution of ``(K - sigma M) x = [v, 0]`` (block elimination), so the
    problem solved is exactly the condensed one of the dense path.
    """
    import scipy.sparse.linalg

    n = K.shape[0]
    free = _massless(M)
    m = np.flatnonzero(~free)
    f = np.flatnonzero(free)
    sigma, lu = _shift_and_factor(M, K)
    Kff_lu = scipy.sparse.linalg.splu(K[f][:, f].tocsc()) if f.size else None
    Kfm = K[f][:, m]

    def op_inv(v: np.ndarray) -> np.ndarray:
        rhs = np.zeros((n,) + v.shape[1:])
        rhs[m] = v
        return lu.solve(rhs)[m]

    def condensed_k(v: np.ndarray) -> np.ndarray:  # Kc v, only for ARPACK's bookkeeping
        out = K[m][:, m] @ v
        if Kff_lu is not None:
            out -= K[m][:, f] @ Kff_lu.solve(np.asarray(Kfm @ v))
        return out

    nm = m.size
    A = scipy.sparse.linalg.LinearOperator((nm, nm), matvec=condensed_k, dtype=float)
    OPinv = scipy.sparse.linalg.LinearOperator((nm, nm), matvec=op_inv, dtype=float)
    v0 = np.ones(nm)  # deterministic start: the same modes on every run
    try:
        lam, Vm = scipy.sparse.linalg.eigsh(
            A, k=count, M=M[m][:, m], sigma=sigma, which="LM", OPinv=OPinv, v0=v0, tol=0.0
        )
    except scipy.sparse.linalg.ArpackError as exc:
        raise SolveError(f"sparse eigen-solution ({count} modes of {n} dofs): {exc}") from None
    order = np.argsort(lam)
    lam, Vm = lam[order], Vm[:, order]
    Vm /= np.sqrt(np.einsum("ij,ij->j", Vm, M[m][:, m] @ Vm))  # phi^T M phi = 1 exactly
    V = np.zeros((n, count))
    V[m] = Vm
    if Kff_lu is not None:
        V[f] = -Kff_lu.solve(np.asarray(Kfm @ Vm))
    return lam, V


def modes(
    mck: MCK, count: int | None = None, method: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies and mass-normalised mode shapes.

    Parameters
    ----------
    mck
        model; only ``M`` and ``K`` are used (dense or sparse).
    count
        number of lowest modes to return (default: all; a sparse model above
        [`absorber_opt.model.DENSE_MAX_DOFS`][] dofs needs a count).
    method
        ``"auto"`` (shift-invert Lanczos for a sparse model, dense LAPACK otherwise),
        ``"dense"`` or ``"sparse"``. Both solve the same problem to round-off.

    Returns
    -------
    frequencies_hz
        (count,) ascending natural frequencies, Hz.
    shapes
        (n_dofs, count) columns ``phi_i`` with ``phi_i^T M phi_i = 1`` (units
        kg^-1/2), signed so that the tip dof (``mck.attachment_dof``, else the entry of
        largest magnitude) is positive.
    """
    lam, V = _eig(mck, count, method)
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
    """Mode shape normalised to unit Euclidean norm, ``u / sqrt(u^T u)``, tip entry positive.

    Parameters
    ----------
    shape : ndarray
        (n_points,) one shape sampled at the stations (root to tip), or
        (n_points, n_modes) one shape per column.

    Returns
    -------
    ndarray
        The shape(s), of the input's shape, with unit Euclidean norm over the sampled points
        and the last (tip) entry positive (if the tip entry is zero, the entry of largest
        magnitude is); dimensionless.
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

    Parameters
    ----------
    mck : MCK
        The damped model (kg, N s/m, N/m).
    count : int, optional
        Number of lowest modes; ``None`` for all.

    Returns
    -------
    ndarray
        (count,) damping ratios of the modes in ascending frequency, dimensionless
        (``omega_i`` in rad/s).
    """
    freqs, V = modes(mck, count)
    omega = TWO_PI * freqs
    c = np.einsum("ij,ij->j", V, mck.C @ V)
    return c / (2.0 * omega)


def static_solve(mck: MCK, load: np.ndarray) -> np.ndarray:
    """Static deflection ``K^-1 f`` (m, rad) of a dense or sparse model.

    Parameters
    ----------
    mck : MCK
        The model; only ``K`` is used, and it must be regular (no rigid-body motion).
    load : ndarray
        (n_dofs,) or (n_dofs, n_cases) static forces on the dofs, N (N m on rotations),
        one column per load case.

    Returns
    -------
    ndarray
        The deflections, of ``load``'s shape: m on translations, rad on rotations.
    """
    if mck.is_sparse:
        import scipy.sparse
        import scipy.sparse.linalg

        lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(mck.K))
        return lu.solve(np.asarray(load, float))
    return np.linalg.solve(np.asarray(mck.K, float), load)


def driving_point_receptance(mck: MCK, frequencies_hz, dof: str | int) -> np.ndarray:
    """Driving-point receptance ``[(K - w^2 M + i w C)^-1]_dof,dof``, m/N, complex.

    One dense direct solve per frequency, for the small beam models of this package (their
    ``tip_receptance``): the structures sit below `absorber_opt.analysis`, whose
    [`receptance`][absorber_opt.analysis.lti.receptance] is the FRF engine for every other model.

    Parameters
    ----------
    mck
        the model (dense or sparse; solved dense).
    frequencies_hz
        (n_freq,) frequencies, Hz.
    dof
        label or index of the dof the force (N) acts on and the response is read at.

    Returns
    -------
    (n_freq,) complex array
        ``x_dof / F_dof`` at ``e^{i 2 pi f t}``.
    """
    mck = mck.dense()
    M, C, K = (np.asarray(a, float) for a in (mck.M, mck.C, mck.K))
    i = mck.index(dof)
    w = TWO_PI * np.atleast_1d(np.asarray(frequencies_hz, float))[:, None, None]
    rhs = np.zeros((mck.n, 1), complex)
    rhs[i] = 1.0
    D = K[None] - w * w * M[None] + 1j * w * C[None]
    return np.linalg.solve(D, np.broadcast_to(rhs, (len(w), mck.n, 1)))[:, i, 0]


def from_mck(mck, count: int | None = None, node_dofs: dict | None = None) -> ModalModel:
    """The [`ModalModel`][] of one of the toolkit's own models
    (an ``MCK``).

    Frequencies and mass-normalised shapes from [`modes`][],
    damping ratios ``phi^T C phi / (2 omega)`` (exact for Rayleigh damping).
    ``node_dofs`` maps each MCK dof label to ``(grid, component)``; without it, labels of
    the form ``"n7.uy"`` (frame models: ux uy uz rx ry rz) become grid 7, components 1-6.

    Parameters
    ----------
    mck : MCK
        The damped model (kg, N s/m, N/m), dense.
    count : int, optional
        Number of lowest modes kept; ``None`` for all.
    node_dofs : dict, optional
        ``{mck dof label: (grid, component)}``, component 1 to 6 (T1 T2 T3 R1 R2 R3), for
        models whose labels are not ``"n{i}.ux"`` ... ``"n{i}.rz"``.

    Returns
    -------
    ModalModel
        Frequencies (Hz), damping ratios, mass-normalised shapes (kg^-1/2, generalised
        masses 1) on dofs ``"g{grid}.T1"`` ...; node coordinates (m) from
        ``mck.meta["node_coordinates_m"]`` when it has one row per grid, else NaN.

    Raises
    ------
    ValueError
        A dof label that cannot be named as grid and component without ``node_dofs``.
    """
    freqs, V = modes(mck, count)
    omega = TWO_PI * freqs
    C = np.asarray(mck.C, float)
    zeta = np.einsum("ij,ik,kj->j", V, C, V) / (2.0 * omega)
    names = {"ux": 1, "uy": 2, "uz": 3, "rx": 4, "ry": 5, "rz": 6}
    labels = []
    for d in mck.dofs:
        if node_dofs is not None:
            labels.append(dof_label(*node_dofs[d]))
            continue
        m = re.match(r"^n(\d+)\.(ux|uy|uz|rx|ry|rz)$", d)
        if not m:
            raise ValueError(f"cannot name dof {d!r} as grid/component; give node_dofs")
        labels.append(dof_label(int(m.group(1)), names[m.group(2)]))
    grids = sorted({parse_dof_label(x)[0] for x in labels})
    xyz = np.full((len(grids), 3), np.nan)
    coords = mck.meta.get("node_coordinates_m")
    if coords is not None and len(coords) == len(grids):
        xyz = np.asarray(coords, float)
    n = len(freqs)
    return ModalModel(
        frequencies_hz=np.asarray(freqs, float),
        damping_ratios=zeta,
        shapes=V,
        dofs=tuple(labels),
        node_ids=np.asarray(grids, int),
        node_coordinates_m=xyz,
        rigid_body=np.zeros(n, bool),
        generalised_masses=np.ones(n),
        source=str(mck.meta.get("name", "")),
        units="SI",
        normalisation="mass-normalised by the eigensolver (phi^T M phi = 1)",
    )
