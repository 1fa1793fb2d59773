"""Models given by their modes ([`ModalForm`][]): FRFs without any n x n matrix.

A modal-form model holds the frequencies, damping ratios and the shape rows at the
points that matter; absorbers attached to it are recorded, not assembled.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from absorber_opt.analysis.frf_engine import (
    TWO_PI,
    _Basis,
    _coupled,
    _diagonal_basis,
    _modal,
)
from absorber_opt.model import MCK

Point = str | int | np.ndarray

if TYPE_CHECKING:
    pass


# --------------------------------------------------------------------------- modal form
@dataclass(frozen=True, eq=False)
class ModalForm:
    """A structure given by its modes at the points that matter, absorbers attached: what
    the FRF engine needs and nothing more (O(r k) memory, never an r x r matrix).

    Build it with [`modal_form`][absorber_opt.analysis.modal_form] (from frequencies, damping ratios
    and shape rows; a
    [`ModalModel`][absorber_opt.modal_model.ModalModel]; or an MCK whose M, C, K are diagonal,
    dense or sparse) and add absorbers with `attach`; `receptance`,
    `receptance_method` and `frequency_response` take it like an MCK, with
    inputs and outputs named by ``points`` (or ``"absorber1"``, ...), or given as
    vectors of r modal participations.

    Attributes
    ----------
    lam
        (r,) squared natural frequencies, rad^2/s^2.
    c
        (r,) modal damping ``2 zeta_r omega_r``, rad/s.
    shapes
        (k, r) mass-normalised shapes at the points, kg^-1/2 (kg^-1/2 m^-1 for
        rotations).
    points
        (k,) labels of the rows of ``shapes``.
    absorbers
        the attached absorbers (mass kg, stiffness N/m, damping N s/m).
    attached
        (p, r) the modal participation of each absorber's attachment point.
    absorbers_at
        the label of each absorber's attachment point.
    """

    lam: np.ndarray
    c: np.ndarray
    shapes: np.ndarray
    points: tuple[str, ...]
    absorbers: tuple = ()
    attached: np.ndarray | None = None
    absorbers_at: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Number of dofs: modes plus absorber masses."""
        return len(self.lam) + len(self.absorbers)

    @property
    def dofs(self) -> tuple[str, ...]:
        """Labels of the absorber dofs (the modes' are ``"mode1"``, ...; see `points`)."""
        return tuple(f"absorber{j + 1}" for j in range(len(self.absorbers)))


def modal_form(
    source=None,
    damping_ratios=None,
    shapes=None,
    points: Sequence[str] | None = None,
) -> ModalForm:
    """A [`ModalForm`][], without forming any n x n matrix.

    Parameters
    ----------
    source : array_like, ModalModel or MCK
        (r,) natural frequencies, Hz (then ``damping_ratios``, ``shapes`` and ``points``
        are needed); or a [`ModalModel`][absorber_opt.modal_model.ModalModel] (its dofs are
        the points; pass ``points`` to keep only those rows); or an MCK whose M, C, K are
        diagonal (dense or ``scipy.sparse``; read in O(n)): its dofs are the points.
    damping_ratios : array_like, optional
        (r,) modal damping ratios, dimensionless, or one ratio for every mode; with
        frequencies only.
    shapes : array_like, optional
        (k, r) mass-normalised shapes at the points, kg^-1/2 (kg^-1/2 m^-1 for rotations);
        with frequencies only.
    points : sequence of str, optional
        (k,) unique labels of the rows of ``shapes``; with frequencies needed, with a
        ModalModel the dofs kept (default all), with an MCK unused.

    Returns
    -------
    ModalForm
        ``lam = omega_r^2`` (rad^2/s^2), ``c = 2 zeta_r omega_r`` (rad/s), the shape rows and
        their labels; no absorbers attached.

    Raises
    ------
    ValueError
        shapes that do not fit, repeated point labels, an MCK that is not diagonal or has
        a non-positive mass or a negative stiffness, or frequencies without damping
        ratios, shapes or points.
    """
    from absorber_opt.modal_model import ModalModel

    if isinstance(source, ModalModel):
        rows = range(len(source.dofs)) if points is None else [source.index(p) for p in points]
        rows = list(rows)
        return _checked_form(
            source.frequencies_hz,
            source.damping_ratios,
            np.asarray(source.shapes)[rows],
            tuple(source.dofs[i] for i in rows),
        )
    if isinstance(source, MCK):
        return _diagonal_form(source)
    if shapes is None or damping_ratios is None or points is None:
        raise ValueError("modal_form needs frequencies_hz, damping_ratios, shapes and points")
    return _checked_form(source, damping_ratios, shapes, tuple(points))


def _checked_form(frequencies_hz, damping_ratios, shapes, points) -> ModalForm:
    w = TWO_PI * np.asarray(frequencies_hz, float).reshape(-1)
    z = np.broadcast_to(np.asarray(damping_ratios, float), w.shape)
    phi = np.asarray(shapes, float)
    if phi.ndim != 2 or phi.shape != (len(points), len(w)):
        raise ValueError(f"shapes must be (points, modes) = ({len(points)}, {len(w)})")
    if len(set(points)) != len(points):
        raise ValueError("modal_form: repeated point labels")
    return ModalForm(w * w, 2.0 * z * w, phi, tuple(points))


def _diagonals(X) -> np.ndarray | None:
    """The diagonal of X if X is diagonal (dense or sparse, O(nnz) for sparse)."""
    import scipy.sparse

    if scipy.sparse.issparse(X):
        coo = scipy.sparse.coo_array(X)
        off = coo.row != coo.col
        if np.any(coo.data[off] != 0):
            return None
        return np.asarray(X.diagonal(), float)
    X = np.asarray(X, float)
    d = np.diagonal(X).copy()
    return d if np.count_nonzero(X) == np.count_nonzero(d) else None


def _diagonal_form(mck: MCK) -> ModalForm:
    """A diagonal MCK as its modes: unit vectors scaled to unit modal mass."""
    diags = [_diagonals(X) for X in (mck.M, mck.C, mck.K)]
    if any(d is None for d in diags):
        raise ValueError("modal_form: M, C and K must be diagonal (use modal_coordinates)")
    m, c, k = diags
    basis = _diagonal_basis(m, c, k)
    if basis is None:
        raise ValueError("modal_form: masses must be positive and stiffnesses >= 0")
    import scipy.sparse

    # a diagonal shape matrix kept sparse: k = r rows at the dofs, O(r) memory
    shapes = scipy.sparse.diags_array(basis.scale).tocsr()
    return ModalForm(basis.lam, basis.c, shapes, tuple(mck.dofs))


def _form_point(form: ModalForm, point: Point) -> tuple[np.ndarray | None, int | None]:
    """(modal participation (r,), None) of a structural point, or (None, j) for absorber j."""
    if isinstance(point, np.ndarray | list | tuple):
        v = np.asarray(point, float)
        if v.shape != form.lam.shape:
            raise ValueError(f"a point vector needs {len(form.lam)} entries, got {v.shape}")
        return v, None
    if isinstance(point, str) and point in form.dofs:
        return None, form.dofs.index(point)
    if isinstance(point, int | np.integer):
        point = form.points[point]
    try:
        i = form.points.index(point)
    except ValueError:
        known = ", ".join((*form.points[:6], *form.dofs[:2]))
        raise KeyError(f"unknown point {point!r}; known: {known}...") from None
    row = form.shapes[[i]]
    return np.asarray(row.toarray() if hasattr(row, "toarray") else row, float)[0], None


def _sparse_diagonal_form(mck: MCK) -> ModalForm | None:
    """A sparse MCK with diagonal M, C, K (positive masses) as a [`ModalForm`][]."""
    try:
        return _diagonal_form(mck)
    except ValueError:
        return None


def _modal_point(form: ModalForm, points) -> list:
    """Points of a diagonal MCK for its [`ModalForm`][]: a vector over the dofs as its
    modal participation (``v Phi``), an index as its label."""
    out = []
    for q in points:
        if isinstance(q, np.ndarray | list | tuple):
            q = np.asarray(form.shapes.T @ np.asarray(q, float)).reshape(-1)
        elif isinstance(q, int | np.integer):
            q = form.points[q]
        out.append(q)
    return out


def _form_label(form: ModalForm, point: Point, i: int) -> str:
    return f"point{i + 1}" if isinstance(point, np.ndarray | list | tuple) else str(point)


def _attach_form(form: ModalForm, absorbers, dof: Point) -> ModalForm:
    u, j = _form_point(form, dof)
    if u is None:
        raise ValueError("attach: an absorber on an absorber is not a modal-form model")
    U = np.repeat(u[None, :], len(absorbers), axis=0)
    attached = U if form.attached is None else np.vstack([form.attached, U])
    at = form.absorbers_at + (_form_label(form, dof, 0),) * len(absorbers)
    return ModalForm(
        form.lam, form.c, form.shapes, form.points, (*form.absorbers, *absorbers), attached, at
    )


def _form_receptance(form: ModalForm, w: np.ndarray, input_dof, output_dofs):
    """`receptance_method` of a [`ModalForm`][]: the modal sum, absorbers coupled
    in (as for an MCK in modal coordinates), O((r + p) (o + p)) memory."""
    r, p = len(form.lam), len(form.absorbers)
    u_in, j_in = _form_point(form, input_dof)
    if j_in is not None:  # a force on an absorber mass: by reciprocity (M, C, K symmetric)
        outs = [_form_point(form, o) for o in output_dofs]
        if any(j is not None for _, j in outs):
            raise ValueError("a force on an absorber mass with an absorber output: use an MCK")
        rows = [_form_receptance(form, w, u, [form.dofs[j_in]])[0][0] for u, _ in outs]
        return np.array(rows).reshape(len(outs), len(w)), "coupled"
    S = np.zeros((len(output_dofs), r + p))
    for i, o in enumerate(output_dofs):
        u, j = _form_point(form, o)
        if u is None:
            S[i, r + j] = 1.0
        else:
            S[i, :r] = u
    basis = _Basis(form.lam, form.c, None, np.ones(r))
    b = np.concatenate([u_in, np.zeros(p)])
    if p == 0:
        return _modal(basis, b, S, w), "modal"
    a = form.absorbers
    m, k, c = (
        np.array([getattr(x, q) for x in a], float) for q in ("mass", "stiffness", "damping")
    )
    return _coupled(basis, (r, m, k, c, form.attached.T), b, S, w), "coupled"
