"""Mass, damping and stiffness matrices: the common language of the toolkit.

The matrices of an [`MCK`][] are dense ``numpy`` arrays, or, for the large finite-
element models the toolkit assembles itself, ``scipy.sparse`` matrices (CSR). Sparse
models are made from [`SPARSE_FROM_DOFS`][] dofs up: a 5000-element tail boom has
30,000 dofs, whose dense M, C and K would take 21.6 GB. The analyses that scale to such
models accept both forms (natural modes by shift-invert Lanczos, energy fractions,
Rayleigh damping, the 1-DOF reductions, static solves, the direct receptance); the others
(state space, fast FRFs with absorbers) ask for [`MCK.dense`][], which refuses models
above [`DENSE_MAX_DOFS`][] with one line instead of exhausting the memory.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, cast

import numpy as np

from absorber_opt.errors import InputError

if TYPE_CHECKING:
    import scipy.sparse

SPARSE_FROM_DOFS = 1000
"""The toolkit's own FE assemblies return sparse matrices from this many dofs up."""
DENSE_MAX_DOFS = 4000
"""Largest model turned into dense matrices (4000 dofs: 128 MB per matrix; a dense eigen-
decomposition of that size takes about half a minute on one core)."""


def issparse(a: object) -> bool:
    """True if ``a`` is a ``scipy.sparse`` matrix or array, without importing SciPy.

    A sparse matrix exists only once ``scipy.sparse`` is loaded, so a process that never
    loaded it holds none; importing it only to ask would cost every command's start-up.

    Parameters
    ----------
    a : object
        Any object (a matrix of an [`MCK`][], an array, a scalar).

    Returns
    -------
    bool
        ``scipy.sparse.issparse(a)``.
    """
    sparse = sys.modules.get("scipy.sparse")
    return sparse is not None and bool(sparse.issparse(a))


@dataclass(frozen=True, eq=False)
class MCK:
    """Second-order linear model ``M x'' + C x' + K x = f``.

    Parameters
    ----------
    M, C, K
        Square mass (kg), damping (N s/m) and stiffness (N/m) matrices of equal size.
        Rotational degrees of freedom use kg m^2, N m s/rad and N m/rad.
    dofs
        One label per degree of freedom, e.g. ``"tip.w"``, ``"node7.ry"``, ``"absorber1"``.
    rayleigh
        ``(alpha, beta)`` if ``C = alpha M + beta K`` (alpha in 1/s, beta in s), else ``None``.
        Recorded so that solvers can use modal superposition and reductions can reuse it.
    meta
        Free-form description of the model (positions, method); never read for physics.
    attachment_dof
        Label of the dof where absorbers attach and the load acts by default (the beam's
        tip deflection, the tail boom hub's lateral translation), or ``None``.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    dofs: tuple[str, ...]
    rayleigh: tuple[float, float] | None = None
    meta: dict = field(default_factory=dict)
    attachment_dof: str | None = None

    #: an assembled model: its matrices are the model (the structure protocol's flag,
    #: :mod:`absorber_opt.structures.protocol`)
    has_matrices = True

    def __post_init__(self) -> None:
        if self.attachment_dof is not None and self.attachment_dof not in self.dofs:
            raise ValueError(f"attachment_dof {self.attachment_dof!r} is not one of the dofs")

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return len(self.dofs)

    def index(self, dof: str | int) -> int:
        """Index of a degree of freedom given by label or index.

        Parameters
        ----------
        dof : str or int
            A label of ``dofs`` or an index (negative counts from the end).

        Returns
        -------
        int
            The dof's row in M, C and K, from 0 (KeyError for an unknown label, IndexError
            for an index out of range).
        """
        if isinstance(dof, int | np.integer):
            if not -self.n <= dof < self.n:
                raise IndexError(f"dof index {dof} out of range for {self.n} dofs")
            return int(dof) % self.n
        try:
            return self.dofs.index(dof)
        except ValueError:
            raise KeyError(f"unknown dof {dof!r}; known: {', '.join(self.dofs[:8])}...") from None

    @property
    def is_sparse(self) -> bool:
        """True if the matrices are ``scipy.sparse`` matrices."""
        return issparse(self.K)

    def dense(self) -> MCK:
        """The same model with dense matrices (itself if already dense).

        Raises
        ------
        InputError
            if the model has more than [`DENSE_MAX_DOFS`][] dofs.

        Returns
        -------
        MCK
            This model if dense, else a copy with dense ``numpy`` matrices.
        """
        if not self.is_sparse:
            return self
        if self.n > DENSE_MAX_DOFS:
            raise InputError(
                f"model has {self.n} dofs; this analysis needs dense matrices, at most "
                f"{DENSE_MAX_DOFS} dofs: use fewer elements"
            )
        sparse = cast("list[scipy.sparse.sparray]", [self.M, self.C, self.K])
        M, C, K = (np.asarray(a.toarray(), dtype=float) for a in sparse)
        return replace(self, M=M, C=C, K=K, meta=dict(self.meta))

    def undamped(self) -> MCK:
        """The same model with C = 0.

        Returns
        -------
        MCK
            A copy with a zero damping matrix (sparse if the model is) and no Rayleigh
            coefficients.
        """
        if self.is_sparse:
            import scipy.sparse  # loaded already: the model holds sparse matrices

            zero = scipy.sparse.csr_matrix(self.K.shape)
        else:
            zero = np.zeros_like(self.C)
        return replace(self, C=zero, rayleigh=None, meta=dict(self.meta))

    def with_rayleigh(self, alpha: float, beta: float) -> MCK:
        """The same model with ``C = alpha M + beta K``.

        Parameters
        ----------
        alpha : float
            Mass-proportional coefficient, 1/s.
        beta : float
            Stiffness-proportional coefficient, s.

        Returns
        -------
        MCK
            A copy with this damping matrix, recording ``rayleigh = (alpha, beta)``.
        """
        C = alpha * self.M + beta * self.K
        return replace(self, C=C, rayleigh=(alpha, beta), meta=dict(self.meta))
