"""Mass, damping and stiffness matrices: the common language of the toolkit."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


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

    def __post_init__(self) -> None:
        if self.attachment_dof is not None and self.attachment_dof not in self.dofs:
            raise ValueError(f"attachment_dof {self.attachment_dof!r} is not one of the dofs")

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return len(self.dofs)

    def index(self, dof: str | int) -> int:
        """Index of a degree of freedom given by label or index."""
        if isinstance(dof, int | np.integer):
            if not -self.n <= dof < self.n:
                raise IndexError(f"dof index {dof} out of range for {self.n} dofs")
            return int(dof) % self.n
        try:
            return self.dofs.index(dof)
        except ValueError:
            raise KeyError(f"unknown dof {dof!r}; known: {', '.join(self.dofs[:8])}...") from None

    def undamped(self) -> MCK:
        """The same model with C = 0."""
        return replace(self, C=np.zeros_like(self.C), rayleigh=None, meta=dict(self.meta))

    def with_rayleigh(self, alpha: float, beta: float) -> MCK:
        """The same model with ``C = alpha M + beta K``."""
        C = alpha * self.M + beta * self.K
        return replace(self, C=C, rayleigh=(alpha, beta), meta=dict(self.meta))
