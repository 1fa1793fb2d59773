"""A structure seen through its own modes at the points that matter: the modal host.

The host receptance between two points ``a`` and ``b`` is the modal sum over the retained
modes plus the static flexibility of the truncated ones (residual flexibility),

    H_ab(w) = sum_r phi_ar phi_br / (w_r^2 - w^2 + 2 i zeta_r w_r w) + R_ab,
    R = G - sum_r phi_r phi_r^T / w_r^2,

with mass-normalised shapes ``phi`` (kg^-1/2) and ``G`` the static flexibility (m/N) at
the points. ``R`` keeps the response right below the retained band, where the truncated
modes act as springs. Absorbers sit at attachment points ``P`` (several may share one); each
acts on the structure as its apparent dynamic stiffness ``z_j = -w^2 m_j T_j`` with
``T_j = (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w)``. Eliminating them leaves a complex
solve of the size of ``P``, never of the model:

    (I + H_PP Z) x_P = H_PL f,      x_O = H_OL f - H_OP Z x_P,

with ``Z = diag(sum of z_j at each point)``. Absorber ``j`` moves relative to its
attachment by ``x_p (T_j - 1)`` (its stroke). [`coupled_parts`][] writes this once with
real and imaginary parts, so the same code evaluates numpy arrays and builds CasADi
expressions; [`coupled_response`][] is its complex numpy twin. With one retained mode and
the absorbers at the reference point this is exactly the 1-DOF host of
[`absorber_opt.design.reduction.reduce_to_host`][] with ``method="modal"``.

Base excitation (a prescribed support acceleration ``a_g`` in one direction, supports moving
together). In relative coordinates ``y = x - r x_g`` (``r`` the rigid translation in that
direction: 1 at every translational dof of it, 0 elsewhere) the structure carries the load
``-M r a_g`` and each absorber ``j`` its own ``-m_j a_g r_p``, which reaches the host as
``-m_j T_j a_g r_p``: the absorber responds to its point's absolute motion
``y_p + r_p x_g``, ``x_g = -a_g / w^2``. The host carries the base as a pseudo-point,
``"base.<direction>"`` ([`base_load`][]): its shape row is ``Gamma_r / m_ref``
(``Gamma = Phi^T M r``, kg^1/2) and its residual column
``((K^-1 M r)_p - sum_r phi_pr Gamma_r / w_r^2) / m_ref``, so a force ``-m_ref a_g`` there
is the structure's load. With ``X_P = y_P + r_P x_g`` the coupled solve keeps its form,

    (I + H_PP Z) X_P = H_PL f + r_P x_g,      y_O = H_OL f - H_OP Z X_P,

the strokes are ``(T_j - 1) X_p`` and absolute outputs add ``r_O x_g``
([`support_motion`][]): the same [`coupled_parts`][] and [`lifted_point`][] on shifted
receptances. An FE model's ``M`` gives ``M r``; imported modes give ``Gamma`` where their
file holds it (NASTRAN's MEFFMASS: the ``participation`` of
[`ModalModel`][absorber_opt.modal_model.ModalModel]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.modal_model import ModalModel
from absorber_opt.model import MCK

TWO_PI = 2.0 * np.pi
#: the label prefix of a base excitation's pseudo-point ("base.uy": the support moving in uy)
BASE_PREFIX = "base."
#: components of rotational dofs: a rigid translation does not move them
ROTATIONS = ("rx", "ry", "rz")


@dataclass(frozen=True, eq=False)
class ModalHost:
    """Retained modes of a structure at named points, with residual flexibility.

    Parameters
    ----------
    frequencies_hz, damping_ratios
        (n_modes,) natural frequencies (Hz) and modal damping ratios (-).
    shapes
        (n_points, n_modes) mass-normalised mode shapes at the points, kg^-1/2.
    points
        Dof label of each point (row of ``shapes``).
    residual
        (n_points, n_points) static flexibility of the truncated modes, m/N.
    reference
        The point that mass ratios and the normalisation refer to.
    reference_mass
        kg: the modal mass at ``reference`` (``1/phi^2``) of the lowest retained mode that
        moves it (as [`as_host`][]) unless the study states another.
    base
        Labels of the base-excitation pseudo-points among ``points`` (``"base.uy"``; module
        docstring); empty by default.
    valid_to_hz
        Hz: how far up the retained modes represent the structure, for a host built from a
        larger set of modes: the highest retained mode of a truncated set, or the range
        the file's modes are known to when all are retained. A hinf, h2 or chatter band
        beyond it is refused (the structure's next resonances would be missing, unseen).
        None (the default): the host is the whole model, as one built by hand is.
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    points: tuple[str, ...]
    residual: np.ndarray
    reference: str
    reference_mass: float
    base: tuple[str, ...] = ()
    valid_to_hz: float | None = None

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_hz)

    @property
    def reference_stiffness(self) -> float:
        """N/m: ``(2 pi f_1)^2 m_ref``, the stiffness that makes responses dimensionless."""
        return (TWO_PI * float(self.frequencies_hz[0])) ** 2 * self.reference_mass

    def index(self, point: str) -> int:
        """The row of a point in ``shapes`` and ``residual``.

        Parameters
        ----------
        point : str
            A dof label among ``points``.

        Returns
        -------
        int
            Its index in ``points``.

        Raises
        ------
        KeyError
            If the point is not one of the host's, naming them.
        """
        try:
            return self.points.index(point)
        except ValueError:
            raise KeyError(f"point {point!r} is not one of {', '.join(self.points)}") from None

    def base_point(self, direction: str) -> str:
        """The pseudo-point of base excitation in ``direction`` (module docstring).

        Parameters
        ----------
        direction : str
            The dof component the support moves in, e.g. ``"uy"`` or ``"w"``.

        Returns
        -------
        str
            Its label among ``points``, ``"base.<direction>"``.

        Raises
        ------
        ValueError
            One line, if the host was built without that base direction.
        """
        label = BASE_PREFIX + str(direction)
        if label not in self.base:
            raise ValueError(
                f"the modal host has no base direction {direction!r}: build it with "
                f"modal_host(..., base=({direction!r},)) or modes_host(..., base=...)"
            )
        return label

    def receptance(self, frequency_hz, rows: Sequence[str], cols: Sequence[str]) -> np.ndarray:
        """(len(rows), len(cols), n_freq) complex host receptance, m/N.

        The modal sum over the retained modes plus the residual flexibility (module
        docstring), without absorbers.

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies, Hz: a number or shape ``(n_freq,)``.
        rows : sequence of str
            Response points (dof labels among ``points``).
        cols : sequence of str
            Force points (dof labels among ``points``).

        Returns
        -------
        numpy.ndarray
            Complex ``H[row, col, freq]``, m/N, shape ``(len(rows), len(cols), n_freq)``.
        """
        return self._receptances(frequency_hz, [(rows, cols)])[0]

    def _receptances(self, frequency_hz, blocks) -> list[np.ndarray]:
        """[`receptance`][] of each ``(rows, cols)`` block at the same frequencies (Hz), the
        modal factors ``1 / (w_r^2 - w^2 + 2 i zeta_r w_r w)`` computed once for all."""
        w = TWO_PI * np.atleast_1d(np.asarray(frequency_hz, float))
        wr = TWO_PI * np.asarray(self.frequencies_hz, float)
        zeta = np.asarray(self.damping_ratios, float)
        den = wr[:, None] ** 2 - w[None, :] ** 2 + 2j * zeta[:, None] * wr[:, None] * w[None, :]
        inv = 1.0 / den
        out = []
        for rows, cols in blocks:
            i = [self.index(p) for p in rows]
            j = [self.index(p) for p in cols]
            H = np.einsum("ar,br,rf->abf", self.shapes[i], self.shapes[j], inv)
            out.append(H + self.residual[np.ix_(i, j)][:, :, None])
        return out

    def reference_host(self) -> Host:
        """The 1-DOF host of mass ``reference_mass`` tuned to the first retained mode: the
        host that mass ratios refer to (of [`as_host`][]'s mass when the reference mass is
        modal; its frequency is the first retained mode's, which may not move the point).

        Returns
        -------
        Host
            Mass ``reference_mass`` (kg), stiffness ``(2 pi f_1)^2 m`` (N/m) and damping
            ``2 zeta_1 (2 pi f_1) m`` (N s/m), ``f_1`` (Hz) and ``zeta_1`` the first
            retained mode's.
        """
        w1 = TWO_PI * float(self.frequencies_hz[0])
        m = self.reference_mass
        return Host(m, w1 * w1 * m, 2.0 * float(self.damping_ratios[0]) * w1 * m)

    def as_host(self) -> Host:
        """The 1-DOF host of the lowest retained mode that moves the reference point.

        Modes of the first mode's frequency (to 1e-6, e.g. the two bending planes of a
        round beam) are one resonance at the point: their ``phi_p^2`` add, whichever basis
        the file gave them in (as [`absorber_opt.modal_model.one_mode_host`][] does).

        Returns
        -------
        Host
            Mass ``1 / sum phi_p^2`` (kg) over that group of modes at ``reference``,
            stiffness (N/m) and damping (N s/m) of that mode's frequency and damping
            ratio.
        """
        real = [i for i, p in enumerate(self.points) if p not in self.base]
        row = self.shapes[self.index(self.reference)]
        m, first = _moving_mode_mass(row, self.shapes[real], self.frequencies_hz)
        w1 = TWO_PI * float(self.frequencies_hz[first])
        return Host(m, w1 * w1 * m, 2.0 * float(self.damping_ratios[first]) * w1 * m)


class UnmovedReferenceError(ValueError):
    """No retained mode moves a host's reference point: it has no modal mass for the
    mass ratios (a study names its ``reference`` for it)."""


def _reference_mass(shapes: np.ndarray, freqs, p: int, ref: str) -> float:
    """The default reference mass of an FE modal host, kg: [`_moving_mode_mass`][] at row
    ``p`` (label ``ref``) of the retained ``shapes``; ValueError if no mode moves it (a
    vertical mode at a lateral point gave 1e26 kg as the mass ratios' mass)."""
    m = _moving_mode_mass(shapes[p], shapes, freqs)[0]
    if math.isinf(m):
        raise UnmovedReferenceError(f"no retained mode moves the reference {ref}")
    return m


def _moving_mode_mass(row: np.ndarray, shapes: np.ndarray, freqs) -> tuple[float, int]:
    """The modal mass (kg) at a point of the lowest mode that moves it (an axial point sees
    no bending mode), its group of one frequency (to 1e-6) summed, and that mode's index.

    Parameters
    ----------
    row : numpy.ndarray
        (n_modes,) mass-normalised shape entries at the point, kg^-1/2.
    shapes : numpy.ndarray
        (n_points, n_modes) the shapes at the real points: "moves" is relative to them.
    freqs : array_like
        (n_modes,) natural frequencies, Hz.

    Returns
    -------
    mass : float
        ``1 / sum phi_p^2`` over the group, kg (inf if no mode moves the point).
    first : int
        The index of the lowest mode that moves the point (0 if none does).
    """
    from absorber_opt.modal_model import lowest_moving_mode

    f = np.asarray(freqs, float)
    first = lowest_moving_mode(row, float(np.max(np.abs(shapes)))) or 0
    group = np.abs(f - f[first]) <= 1e-6 * f[first]
    total = float(np.sum(row[group] ** 2))
    return (1.0 / total if total > 0.0 else math.inf), first


def modal_host(
    mck: MCK,
    points: Sequence[str | int],
    *,
    n_modes: int | None = None,
    band_hz: tuple[float, float] | None = None,
    reference: str | int | None = None,
    reference_mass: float | None = None,
    residual: bool = True,
    base: Sequence[str] = (),
) -> ModalHost:
    """Build the modal host of a damped structural model at the given points.

    Parameters
    ----------
    mck
        Structural model with proportional (e.g. Rayleigh) damping; the modal damping
        ratios are ``phi^T C phi / (2 w)``.
    points
        Dofs (labels or indices) where absorbers attach, loads act and responses are read.
    n_modes, band_hz
        Retain the lowest ``n_modes`` modes, or those with frequencies in ``band_hz`` (Hz,
        and at least one). Default: 1.
    reference, reference_mass
        Point (default ``mck.attachment_dof``) and mass (kg, default the modal mass there
        of the lowest retained mode that moves it, as
        [`as_host`][absorber_opt.design.modal_host.ModalHost.as_host]) that mass
        ratios refer to.
    residual
        Add the static flexibility of the truncated modes (needs a non-singular ``K``).
    base
        Directions of base excitation (dof components as the model spells them: ``"uy"``
        for ``n24.uy``, ``"w"`` for ``w10``): each adds its pseudo-point
        ``"base.<direction>"`` (module docstring).

    Returns
    -------
    ModalHost
        The retained modes at ``points`` (Hz, damping ratios, mass-normalised shape rows)
        and, with ``residual``, the truncated modes' static flexibility (m/N).

    Raises
    ------
    ValueError
        A base direction that no translational dof of the model has, or a point that is a
        pseudo-point.
    """
    from absorber_opt.structures.modal import modes

    points = [p for p in points if not (isinstance(p, str) and p.startswith(BASE_PREFIX))]
    labels = tuple(mck.dofs[mck.index(p)] for p in points)
    ref = mck.dofs[mck.index(reference if reference is not None else mck.attachment_dof)]
    if ref not in labels:
        labels = (ref, *labels)
    idx = [mck.index(p) for p in labels]
    count = n_modes if band_hz is None else None
    freqs, V = modes(mck, count=count if count is not None else (mck.n if band_hz else 1))
    if band_hz is not None:
        keep = _retained(freqs, None, band_hz)
        freqs, V = freqs[keep], V[:, keep]
    w = TWO_PI * freqs
    zeta = np.einsum("ir,ij,jr->r", V, np.asarray(mck.C, float), V) / (2.0 * w)
    shapes = V[idx]
    R = np.zeros((len(idx), len(idx)))
    if residual:
        E = np.zeros((mck.n, len(idx)))
        E[idx, np.arange(len(idx))] = 1.0
        G = np.linalg.solve(np.asarray(mck.K, float), E)[idx]
        R = 0.5 * (G + G.T) - (shapes / w**2) @ shapes.T
    if reference_mass is None:  # as_host's: the lowest mode that moves it, not the first
        reference_mass = _reference_mass(shapes, freqs, labels.index(ref), ref)
    if base:
        shapes, R = _with_base(mck, V, w, idx, base, float(reference_mass), R if residual else None)
        labels = (*labels, *(BASE_PREFIX + d for d in base))
    pseudo = tuple(BASE_PREFIX + d for d in base)
    top = None if len(freqs) == mck.n else float(np.max(freqs))  # all modes: the whole model
    m_ref = float(reference_mass)
    return ModalHost(freqs, zeta, shapes, labels, R, ref, m_ref, pseudo, valid_to_hz=top)


def component(label: str) -> str:
    """The component of a dof label: ``"uy"`` of ``"n24.uy"``, ``"w"`` of ``"w10"``.

    Parameters
    ----------
    label : str
        A dof label: ``node.component``, or a component followed by a node number.

    Returns
    -------
    str
        The text after the last dot, else the label without its trailing digits.
    """
    return label.rsplit(".", 1)[1] if "." in label else label.rstrip("0123456789")


def influence(dofs: Sequence[str], direction: str) -> np.ndarray:
    """The rigid translation ``r`` in ``direction``: 1 at its dofs, 0 elsewhere (-).

    Parameters
    ----------
    dofs : sequence of str
        Dof labels (a model's, or a host's points).
    direction : str
        A translational component, e.g. ``"uy"`` or ``"w"``.

    Returns
    -------
    numpy.ndarray
        ``r``, shape ``(len(dofs),)``: 1.0 where ``component(dof) == direction``.
    """
    return np.array([1.0 if component(d) == direction else 0.0 for d in dofs])


def _with_base(mck: MCK, V, w, idx, base, m_ref: float, R):
    """Shapes and residual with the base pseudo-points appended (module docstring): rows
    ``Gamma / m_ref``, residual columns ``((K^-1 M r)_P - Phi_P Gamma / w^2) / m_ref``."""
    directions = list(base)
    r = np.stack([influence(mck.dofs, d) for d in directions], axis=1)
    for d, col in zip(directions, r.T, strict=True):
        if d in ROTATIONS or not col.any():
            raise ValueError(f"base direction {d!r}: no translational dof of the model has it")
    Mr = np.asarray(mck.M @ r, float)
    gamma = V.T @ Mr  # (n_modes, n_b), kg^1/2
    shapes = np.vstack([V[idx], gamma.T / m_ref])
    n, b = len(idx), len(directions)
    full = np.zeros((n + b, n + b))
    if R is not None:
        G = np.linalg.solve(np.asarray(mck.K, float), Mr)  # K^-1 M r, m per m/s^2 kg
        cross = (G[idx] - (V[idx] / w**2) @ gamma) / m_ref
        full[:n, :n], full[:n, n:], full[n:, :n] = R, cross, cross.T
        full[n:, n:] = (Mr.T @ G - (gamma.T / w**2) @ gamma) / m_ref**2
    return shapes, full


def base_load(host: ModalHost, direction: str, acceleration_m_s2: complex) -> dict[str, complex]:
    """The load of a support acceleration: ``-m_ref a_g`` at the base's pseudo-point.

    Parameters
    ----------
    host : ModalHost
        A host built with that base direction ([`modal_host`][]).
    direction : str
        The component the support moves in, e.g. ``"uy"``.
    acceleration_m_s2 : complex
        The support's complex acceleration amplitude ``a_g``, m/s^2.

    Returns
    -------
    dict of str to complex
        ``{"base.<direction>": -m_ref a_g}``, N (the pseudo-force, module docstring).
    """
    return {host.base_point(direction): -host.reference_mass * complex(acceleration_m_s2)}


def support_motion(direction: str, acceleration_m_s2: complex, frequency_hz, points):
    """The support's displacement along each point, ``r_p x_g``, ``x_g = -a_g / w^2``, m.

    Parameters
    ----------
    direction : str
        The component the support moves in, e.g. ``"uy"``.
    acceleration_m_s2 : complex
        The support's complex acceleration amplitude ``a_g``, m/s^2.
    frequency_hz : float or array_like
        Frequencies, Hz, shape ``(n_f,)``.
    points : sequence of str
        Dof labels.

    Returns
    -------
    numpy.ndarray
        Complex ``r_p x_g``, m, shape ``(len(points), n_f)`` (0 at other components).
    """
    w = TWO_PI * np.atleast_1d(np.asarray(frequency_hz, float))
    return influence(points, direction)[:, None] * (-complex(acceleration_m_s2) / w**2)[None, :]


def modes_host(
    model: ModalModel,
    points: Sequence[str],
    *,
    n_modes: int | None = None,
    band_hz: tuple[float, float] | None = None,
    reference: str | None = None,
    reference_mass: float | None = None,
    residual: bool = True,
    base: Sequence[str] = (),
) -> ModalHost:
    """Build the modal host of imported or identified modes at the given points.

    Parameters
    ----------
    model
        Normal modes in SI ([`ModalModel`][]: an OP2, a UFF,
        identified modes); its rigid-body modes are left out.
    points
        Dof labels where absorbers attach, loads act and responses are read.
    n_modes, band_hz
        Retain the lowest ``n_modes`` flexible modes, or those with frequencies in
        ``band_hz`` (Hz). Default: every flexible mode of the model.
    reference, reference_mass
        Point (default the model's ``attachment_dof``) and mass (kg) that mass ratios refer
        to; default the 1-DOF modal host's mass there
        ([`one_mode_host`][absorber_opt.modal_model.one_mode_host]), so a mass ratio means what it
        means on the one-mode host.
    residual
        Add the static flexibility ``sum phi phi^T / w^2`` (m/N) of the model's flexible
        modes that are not retained. Modes beyond those the file holds are unknown and
        are not represented.
    base
        Directions of base excitation, each one of ``model.participation`` (the file's
        modal participation factors, e.g. ``"T1"``): each adds its pseudo-point
        ``"base.<direction>"`` (module docstring), with ``Gamma`` from the file and the
        residual of the file's modes that are not retained.

    Returns
    -------
    ModalHost
        The retained modes at the points, with ``residual`` as above.

    Raises
    ------
    ValueError
        A base direction the file gives no participation factors for;
        [`UnmovedReferenceError`][] if no flexible mode moves the reference.
    """

    flex = model.flexible()
    if flex.n_modes == 0:
        raise ValueError(f"{model.source or 'the model'}: no flexible mode to design on")
    ref = reference if reference is not None else model.meta.get("attachment_dof")
    if ref is None:
        raise ValueError("the model gives no attachment_dof: name the reference dof")
    points = [p for p in points if not p.startswith(BASE_PREFIX)]  # rebuilt from ``base``
    labels = tuple(flex.dofs[flex.index(p)] for p in points)
    ref = flex.dofs[flex.index(ref)]
    if ref not in labels:
        labels = (ref, *labels)
    freqs = np.asarray(flex.frequencies_hz, float)
    keep = _retained(freqs, n_modes, band_hz)
    V = flex.shapes[[flex.index(p) for p in labels]]
    w = TWO_PI * freqs
    R = np.zeros((len(labels), len(labels)))
    if residual and (~keep).any():
        R = (V[:, ~keep] / w[~keep] ** 2) @ V[:, ~keep].T
    m_ref = reference_mass if reference_mass is not None else _modes_reference_mass(flex, ref)
    zeta = np.asarray(flex.damping_ratios, float)[keep]
    # the file's modes end where they are known; a truncated set at its highest mode
    top = float(flex.known_to_hz) if keep.all() else float(np.max(freqs[keep]))
    shapes, pseudo = V[:, keep], ()
    if base:
        gamma = _file_participation(flex, base)
        shapes, R = _modes_base(V, gamma, w, keep, float(m_ref), R, residual)
        pseudo = tuple(BASE_PREFIX + d for d in base)
    points_all = (*labels, *pseudo)
    return ModalHost(freqs[keep], zeta, shapes, points_all, R, ref, float(m_ref), pseudo, top)


def _retained(freqs: np.ndarray, n_modes: int | None, band_hz) -> np.ndarray:
    """The mask of the modes retained: those in ``band_hz`` (Hz, at least one), else the
    lowest ``n_modes`` (default all)."""
    if band_hz is None:
        return np.arange(len(freqs)) < (len(freqs) if n_modes is None else n_modes)
    keep = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    if not keep.any():
        raise ValueError(f"no mode in the band {band_hz[0]:g}-{band_hz[1]:g} Hz")
    return keep


def _modes_reference_mass(model: ModalModel, ref: str) -> float:
    """The default reference mass of imported modes, kg: their 1-DOF modal host's at
    ``ref``; [`UnmovedReferenceError`][] if no mode moves it (a clamped grid)."""
    from absorber_opt.modal_model import one_mode_host

    try:
        return one_mode_host(model, ref)[0]
    except ValueError as exc:
        raise UnmovedReferenceError(str(exc)) from None


def _file_participation(model: ModalModel, base: Sequence[str]) -> np.ndarray:
    """(n_modes, n_b) participation factors ``Gamma`` (kg^1/2) of ``base``'s directions."""
    for d in base:
        if d not in model.participation:
            why = model.meta.get("participation_refused", "the file gives none")
            raise ValueError(
                f"base direction {d!r}: {model.source or 'the model'} gives no modal "
                f"participation factors for it ({why}); base excitation of imported modes "
                f"needs them (NASTRAN MEFFMASS), or an FE model's M"
            )
    return np.stack([np.asarray(model.participation[d], float) for d in base], axis=1)


def _modes_base(V, gamma, w, keep, m_ref: float, R, residual: bool):
    """Shapes and residual of imported modes with the base pseudo-points appended: rows
    ``Gamma / m_ref`` of the retained modes; with ``residual``, the file's other modes'
    ``sum phi Gamma / w^2`` and ``sum Gamma^2 / w^2`` (the FE form's ``K^-1 M r`` over the
    modes the file holds)."""
    shapes = np.vstack([V[:, keep], gamma[keep].T / m_ref])
    n, b = V.shape[0], gamma.shape[1]
    full = np.zeros((n + b, n + b))
    full[:n, :n] = R
    if residual and (~keep).any():
        g, wo = gamma[~keep], w[~keep]
        cross = (V[:, ~keep] / wo**2) @ g / m_ref
        full[:n, n:], full[n:, :n] = cross, cross.T
        full[n:, n:] = (g.T / wo**2) @ g / m_ref**2
    return shapes, full


def _impedance_parts(w, w2, ma, ca, ka, link=None):
    """Apparent dynamic stiffness ``z = -w^2 m T`` of one absorber as (re, im), N/m; a
    linked device's ``T`` from its link
    ([`transmissibility_parts`][absorber_opt.design.response.transmissibility_parts])."""
    if link is not None:
        from absorber_opt.design.response import transmissibility_parts

        tr, ti = transmissibility_parts(w, w2, ma, ca, ka, link)
        return -w2 * ma * tr, -w2 * ma * ti, tr, ti
    dr = ka - ma * w2
    di = ca * w
    den = dr * dr + di * di
    tr, ti = (ka * dr + di * di) / den, (di * dr - ka * di) / den
    return -w2 * ma * tr, -w2 * ma * ti, tr, ti


def coupled_parts(H: dict, w, at: Sequence[int], ma, ca, ka, solve=None, links=None, to=None):
    """Outputs and absorber strokes of the coupled system, as real and imaginary parts.

    Parameters
    ----------
    H
        Numeric host receptances at this frequency (complex numpy): ``"PL"`` (n_P,),
        ``"PP"`` (n_P, n_P), ``"OL"`` (n_O,), ``"OP"`` (n_O, n_P) for one load vector.
    w
        Angular frequency, rad/s: a number, or (numpy only) an array over frequency with
        the receptances' last axis.
    at
        Attachment-point index (0..n_P-1) of each absorber.
    ma, ca, ka
        Absorber masses (kg), dampings (N s/m), stiffnesses (N/m): numbers or CasADi symbols.
    solve
        ``solve(A, b)`` for the real 2 n_P system (``numpy.linalg.solve`` or
        ``casadi.solve``); not needed for one attachment point.
    links
        Per absorber ``None`` or a linked device's ``(name, extra)``; ``None``: all TMDs
        (``ma`` holds the dynamic masses, a grounded TMDI's ``m + b``).
    to
        Per absorber ``None`` or a TMDI's inerter ``(q, b)``: its other point's index and
        its inertance (kg), ``ma`` holding ``m + b`` ([`inerter_block`][]); ``None``: no
        inerter reaches another point.

    Returns
    -------
    (out_re, out_im, stroke_re, stroke_im) : lists over outputs and over absorbers.
    """
    n_p = H["PP"].shape[0]
    w2 = w * w
    zr, zi, off = [0.0] * n_p, [0.0] * n_p, {}
    trans = []
    for j, p in enumerate(at):
        link = None if links is None else links[j]
        a, b, tr, ti = _impedance_parts(w, w2, ma[j], ca[j], ka[j], link)
        zr[p], zi[p] = zr[p] + a, zi[p] + b
        trans.append((tr, ti))
        if to is not None and to[j] is not None:
            q, inert = to[j]
            blk = inerter_block(tr, ti, w2 * inert, inert / ma[j])
            trans[-1] = (tr, ti, q, inert / ma[j])
            _add_block(zr, zi, off, p, q, blk)
    if off:  # a full impedance matrix: the general solve and product
        xr, xi = _solve_parts(H, zr, zi, solve, off)
        yr, yi = _z_times(zr, zi, off, xr, xi)
        return _outputs_strokes(H, yr, yi, xr, xi, trans, at)
    if n_p == 1:  # a complex division: x_P = h_PL / (1 + h_PP z)
        hr, hi = H["PP"][0, 0].real, H["PP"][0, 0].imag
        gr, gi = 1.0 + hr * zr[0] - hi * zi[0], hr * zi[0] + hi * zr[0]
        br, bi = H["PL"][0].real, H["PL"][0].imag
        den = gr * gr + gi * gi
        xr, xi = [(br * gr + bi * gi) / den], [(bi * gr - br * gi) / den]
    else:
        xr, xi = _solve_parts(H, zr, zi, solve)
    # Z x_P, then x_O = H_OL - H_OP (Z x_P)
    yr = [zr[p] * xr[p] - zi[p] * xi[p] for p in range(n_p)]
    yi = [zr[p] * xi[p] + zi[p] * xr[p] for p in range(n_p)]
    return _outputs_strokes(H, yr, yi, xr, xi, trans, at)


def _outputs_strokes(H, yr, yi, xr, xi, trans, at):
    """``x_O = H_OL - H_OP (Z x_P)`` and the strokes, in parts (see [`coupled_parts`][]);
    a TMDI's to another point ``q`` is ``(T - 1)(x_p - (b / M) x_q)``."""
    n_p = len(xr)
    out_r, out_i = [], []
    for o in range(H["OL"].shape[0]):
        re, im = H["OL"][o].real, H["OL"][o].imag
        for p in range(n_p):
            hr, hi = H["OP"][o, p].real, H["OP"][o, p].imag
            re = re - (hr * yr[p] - hi * yi[p])
            im = im - (hr * yi[p] + hi * yr[p])
        out_r.append(re)
        out_i.append(im)
    st_r, st_i = [], []
    for t, p in zip(trans, at, strict=True):
        tr, ti = t[0], t[1]
        ur, ui = xr[p], xi[p]
        if len(t) == 4:  # x_p - (b / M) x_q
            ur, ui = ur - t[3] * xr[t[2]], ui - t[3] * xi[t[2]]
        st_r.append(ur * (tr - 1.0) - ui * ti)
        st_i.append(ur * ti + ui * (tr - 1.0))
    return out_r, out_i, st_r, st_i


def inerter_block(tr, ti, bw2, ratio):
    """The impedance block of a TMDI whose inerter goes to another host point ``q``.

    Mass ``m`` at ``y``, link ``Y`` to ``p``, inerter ``b`` to ``q``: ``y = (Y x_p - w^2 b
    x_q) / (Y - w^2 M)``, ``M = m + b``. With ``T = Y / (Y - w^2 M)`` (the grounded TMDI's)
    the host feels ``-Z x``, ``Z_pp = -w^2 M T`` (the grounded TMDI's own, added by the
    caller), ``Z_pq = Z_qp = w^2 b T`` and ``Z_qq = -w^2 b (1 + (b / M)(T - 1))``.

    Parameters
    ----------
    tr, ti
        Real and imaginary parts of ``T`` (-), numbers, arrays or CasADi symbols.
    bw2
        ``w^2 b`` (N/m), or its dimensionless counterpart ``(w / w_1)^2 beta``.
    ratio
        ``b / M`` (-): inertance over the dynamic mass ``m + b``.

    Returns
    -------
    (pq_re, pq_im, qq_re, qq_im)
        ``Z_pq`` and ``Z_qq`` in the units of ``bw2``.
    """
    return bw2 * tr, bw2 * ti, -bw2 * (1.0 + ratio * (tr - 1.0)), -bw2 * ratio * ti


def _add_block(zr, zi, off, p, q, blk):
    """Add an inerter block (see [`inerter_block`][]) to the impedance: diagonal lists
    ``zr, zi`` and off-diagonal ``off[(row, col)] = [re, im]``; ``q == p`` folds it onto
    the diagonal (the parallel inerter)."""
    pr, pi, qr, qi = blk
    if q == p:
        zr[p], zi[p] = zr[p] + 2.0 * pr + qr, zi[p] + 2.0 * pi + qi
        return
    zr[q], zi[q] = zr[q] + qr, zi[q] + qi
    for key in ((p, q), (q, p)):
        re, im = off.get(key, (0.0, 0.0))
        off[key] = (re + pr, im + pi)


def _z_entry(zr, zi, off, c, b):
    """``Z[c, b]`` as (re, im), or None where it is zero."""
    if c == b:
        return zr[c], zi[c]
    return off.get((c, b))


def _z_times(zr, zi, off, xr, xi):
    """``Z x`` in parts for a full impedance (diagonal ``zr, zi`` and ``off``)."""
    n = len(xr)
    yr, yi = [], []
    for c in range(n):
        re, im = 0.0, 0.0
        for b in range(n):
            z = _z_entry(zr, zi, off, c, b)
            if z is not None:
                re, im = re + z[0] * xr[b] - z[1] * xi[b], im + z[0] * xi[b] + z[1] * xr[b]
        yr.append(re)
        yi.append(im)
    return yr, yi


def _system_entry(H, zr, zi, off, a, b):
    """``(I + H_PP Z)[a, b]`` as (re, im): ``H[a, b] Z[b, b]`` for a diagonal ``Z`` (as
    always written), the sum over ``c`` of ``H[a, c] Z[c, b]`` with inerter blocks."""
    one = 1.0 if a == b else 0.0
    if not off:
        hr, hi = H["PP"][a, b].real, H["PP"][a, b].imag
        return one + hr * zr[b] - hi * zi[b], hr * zi[b] + hi * zr[b]
    gr, gi = one, 0.0
    for c in range(len(zr)):
        z = _z_entry(zr, zi, off, c, b)
        if z is not None:
            hr, hi = H["PP"][a, c].real, H["PP"][a, c].imag
            gr, gi = gr + hr * z[0] - hi * z[1], gi + hr * z[1] + hi * z[0]
    return gr, gi


def _solve_parts(H, zr, zi, solve, off=None):
    """x_P of ``(I + H_PP Z) x_P = H_PL`` through its real 2 n_P form.

    Numeric entries may be arrays over frequency (a batched solve); CasADi entries build
    one symbolic system.
    """
    import casadi as cs

    n, off = len(zr), off or {}
    cells = (*zr, *zi, *(v for z in off.values() for v in z))
    symbolic = any(isinstance(v, cs.SX | cs.MX) for v in cells)
    if symbolic and solve is None:
        return _eliminate(H, zr, zi, off)
    if symbolic:
        A = cs.SX.zeros(2 * n, 2 * n)
    else:
        shape = np.broadcast(*cells, H["PP"][0, 0].real).shape
        A = np.zeros((*shape, 2 * n, 2 * n))
    for a in range(n):
        for b in range(n):
            gr, gi = _system_entry(H, zr, zi, off, a, b)
            if symbolic:
                A[a, b], A[a, n + b], A[n + a, b], A[n + a, n + b] = gr, -gi, gi, gr
            else:
                A[..., a, b], A[..., a, n + b] = gr, -gi
                A[..., n + a, b], A[..., n + a, n + b] = gi, gr
    rhs = [h.real for h in H["PL"]] + [h.imag for h in H["PL"]]
    if symbolic:
        x = (solve or cs.solve)(A, cs.vertcat(*rhs))
        return [x[p] for p in range(n)], [x[n + p] for p in range(n)]
    b = np.stack(np.broadcast_arrays(*rhs), axis=-1)[..., None] * np.ones(A.shape[:-1] + (1,))
    x = (solve or np.linalg.solve)(A, b)[..., 0]
    return [x[..., p] for p in range(n)], [x[..., n + p] for p in range(n)]


def _lifted_transmissibility(qj: dict, w, device: str | None = None):
    """``T_j`` of one absorber as (re, im), dimensionless, from its quantities ``qj``.

    The TMD's ``T = (a + i b) / (a - 1 + i b)``, ``a = (w_j / w)^2``, ``b = 2 zeta_j w_j / w``
    (a grounded TMDI enters as the TMD of ``mu + beta``). A linked device's ``T = Y / (Y -
    m w^2)`` is the 1-DOF engine's
    ([`transmissibility_parts`][absorber_opt.design.response.transmissibility_parts]) on its
    link per ``m w^2``: ``k / (m w^2) = (I / m) a``, ``c / (m w) = (I / m) b``, inertance
    ``b / m = beta / mu`` (``I = m + b`` for ``parallel``, ``m`` otherwise, as
    [`absorber_opt.devices`][] tunes them); every link is homogeneous in ``(k, c w, b w^2)``,
    so it takes ``w = 1`` there.

    Parameters
    ----------
    qj : dict
        ``mass_ratio``, ``tuning_hz`` (Hz), ``damping_ratio`` (-) unless hysteretic, and a
        linked device's ``inertance_ratio`` or ``loss_factor`` (-): numbers or symbols.
    w
        Angular frequency, rad/s.
    device : str, optional
        A linked device's name (``parallel``, ``series``, ``hysteretic``); None for the TMD.

    Returns
    -------
    (re, im)
        Real and imaginary parts of ``T_j``, absorber motion per attachment motion, -.
    """
    wa = TWO_PI * qj["tuning_hz"] / w
    a = wa * wa
    if device is None:
        b = 2.0 * qj["damping_ratio"] * wa
        return _unit_quotient(a, b)
    from absorber_opt.devices import link_parts

    if device == "hysteretic":
        return _unit_quotient(*link_parts(device, 1.0, 1.0, 0.0, a, qj["loss_factor"]))
    ratio = qj.get("inertance_ratio", 0.0) / qj["mass_ratio"]  # b / m (a registered link: 0)
    inertia = 1.0 + ratio if device == "parallel" else 1.0  # I / m
    b = 2.0 * qj["damping_ratio"] * wa
    if device == "series":
        return _series_transmissibility(a, b, ratio)
    return _unit_quotient(*link_parts(device, 1.0, 1.0, inertia * b, inertia * a, ratio))


def _unit_quotient(yr, yi):
    """``T = Y / (Y - 1)`` of a link ``Y = yr + i yi`` per ``m w^2`` as (re, im): the
    TMD's form, ``Re T = (yr^2 - yr + yi^2) / den``, ``Im T = -yi / den``, ``den = (yr -
    1)^2 + yi^2`` (the general quotient's ``(yi dr - yr yi) / den`` is ``-yi / den``, in
    fewer symbolic operations to differentiate)."""
    den = (yr - 1.0) * (yr - 1.0) + yi * yi
    return (yr * yr - yr + yi * yi) / den, -yi / den


def _series_transmissibility(a, b, beta):
    """The series inerter's ``T = Y / (Y - 1)`` per ``m w^2`` as one quotient.

    With ``C = i b`` (the damper) and ``B = -beta`` (the inerter, ``beta = b / m``) the
    link is ``Y = a + C B / (C + B)``; times ``C + B``, ``T = N / D`` with ``N = -a beta +
    i b u``, ``D = beta (1 - a) + i b (u - 1)``, ``u = a - beta``, and ``N conj(D)``
    reduces to ``beta^2 a (a - 1) + b^2 u (u - 1) - i b beta^2``. The same ``T`` as the
    link's two nested quotients, whose symbolic Hessian on the bench's 60-point lifted
    grid was 33,091 instructions (the TMD's 13,945; this form's 23,851): the series
    inerter's build and every Hessian evaluation paid for them. ``beta -> inf`` gives the
    TMD's ``(a + i b) / (a - 1 + i b)``.

    Parameters
    ----------
    a, b
        ``(w_j / w)^2`` and ``2 zeta_j w_j / w`` (-): numbers or CasADi symbols.
    beta
        Inertance per absorber mass, ``b / m`` (-).

    Returns
    -------
    (re, im)
        Real and imaginary parts of ``T``, absorber motion per attachment motion, -.
    """
    b2, g2, u = b * b, beta * beta, a - beta
    den = g2 * (a - 1.0) * (a - 1.0) + b2 * (u - 1.0) * (u - 1.0)
    return (g2 * a * (a - 1.0) + b2 * u * (u - 1.0)) / den, -b * g2 / den


def lifted_point(h: dict, r, at: Sequence[int], q: Sequence[dict], w, X, Y, devices=None, to=None):
    """The coupled system at one frequency with the attachment-point and output
    displacements as unknowns: ``(I + H_PP Z) x_P = H_PL f`` becomes linear equalities
    (no solve, symbolic or numeric), and ``x_O = H_OL f - H_OP Z x_P`` defines ``Y``.

    Dimensionless, with ``k_ref`` the reference stiffness and ``F`` the load scale: ``X``
    (attachment points) and ``Y`` (outputs) are displacements times ``k_ref / F``, as
    (re, im) pairs of numbers or CasADi symbols. Each absorber enters through its
    transmissibility ``T_j = (a + i b) / (a - 1 + i b)``, ``a = (w_j / w)^2``,
    ``b = 2 zeta_j w_j / w`` (a linked device's ``T_j = Y / (Y - m w^2)`` from its link,
    `_lifted_transmissibility`), and ``Z / k_ref = -(w / w_1)^2 sum_j mu_j T_j`` at its
    point; its stroke is ``(T_j - 1) x_p``.

    Parameters
    ----------
    h
        Receptances at this frequency times ``k_ref`` (``"PL"``, ``"OL"`` also divided by
        ``F``), complex numpy or objects with ``.real``, ``.imag``: see
        [`coupled_parts`][].
    r
        ``w / w_1``: frequency over the first retained mode's (-).
    at
        Attachment-point index of each absorber.
    q
        Per absorber ``{mass_ratio, damping_ratio, tuning_hz}`` (numbers or symbols), and a
        linked device's ``inertance_ratio`` or ``loss_factor`` (a hysteretic one has no
        ``damping_ratio``).
    w
        Angular frequency, rad/s.
    X
        Per attachment point (n_P of them) its displacement times ``k_ref / F`` as an
        ``(re, im)`` pair: the unknowns of the equalities.
    Y
        Per output (n_O of them) its displacement times ``k_ref / F`` as an ``(re, im)``
        pair, defined by the equalities.
    devices : sequence, optional
        Per absorber None (a TMD; a grounded TMDI as the TMD of ``mu + beta``) or a linked
        device's name; None (the default) for all TMDs.
    to : sequence, optional
        Per absorber None or the point index ``q`` of a TMDI's inerter (its ``mass_ratio``
        then ``mu + beta``, with ``inertance_ratio`` beta): ``Z`` is then a full matrix
        ([`inerter_block`][]), the stroke ``(T - 1)(x_p - (beta / (mu + beta)) x_q)``.
        None (the default): no inerter reaches another point.

    Returns
    -------
    equalities : list
        ``2 (n_P + n_O)`` residuals (real and imaginary parts) that vanish on the coupled
        response.
    strokes : list
        Per absorber its stroke times ``k_ref / F`` (dimensionless), an ``(re, im)`` pair.
    """
    zr, zi, off, trans = _lifted_impedance(len(X), r, at, q, w, devices, to)
    if off:
        xr, xi = _z_times(zr, zi, off, [x[0] for x in X], [x[1] for x in X])
        zx = list(zip(xr, xi, strict=True))
    else:
        zx = [(zr[p] * x[0] - zi[p] * x[1], zr[p] * x[1] + zi[p] * x[0]) for p, x in enumerate(X)]

    def hz(row):  # sum_p row[p] (Z x)_p, complex
        re, im = 0.0, 0.0
        for p, (yr, yi) in enumerate(zx):
            hr, hi = row[p].real, row[p].imag
            re, im = re + hr * yr - hi * yi, im + hr * yi + hi * yr
        return re, im

    eq = []
    for p, x in enumerate(X):
        re, im = hz(h["PP"][p])
        eq += [x[0] + re - h["PL"][p].real, x[1] + im - h["PL"][p].imag]
    for o, y in enumerate(Y):
        re, im = hz(h["OP"][o])
        eq += [y[0] + re - h["OL"][o].real, y[1] + im - h["OL"][o].imag]
    _, _, sr, si = _outputs_strokes(
        {"OL": np.zeros(0)}, [], [], [x[0] for x in X], [x[1] for x in X], trans, at
    )
    return eq, list(zip(sr, si, strict=True))


def _lifted_impedance(n_p: int, r, at, q, w, devices, to):
    """``Z / k_ref`` of [`lifted_point`][] as diagonal ``zr, zi`` and off-diagonal ``off``,
    with each absorber's ``(T re, T im)`` (and ``q, b / M`` for an inerter to point q)."""
    zr, zi, off = [0.0] * n_p, [0.0] * n_p, {}
    trans = []
    for j, (qj, p) in enumerate(zip(q, at, strict=True)):
        tr, ti = _lifted_transmissibility(qj, w, None if devices is None else devices[j])
        trans.append((tr, ti))
        m = -r * r * qj["mass_ratio"]
        zr[p], zi[p] = zr[p] + m * tr, zi[p] + m * ti
        if to is not None and to[j] is not None:
            ratio = qj["inertance_ratio"] / qj["mass_ratio"]  # b / M
            blk = inerter_block(tr, ti, r * r * qj["inertance_ratio"], ratio)
            trans[-1] = (tr, ti, to[j], ratio)
            _add_block(zr, zi, off, p, to[j], blk)
    return zr, zi, off, trans


def _eliminate(H, zr, zi, off=None):
    """x_P of ``(I + H_PP Z) x_P = H_PL`` by complex Gaussian elimination in parts, without
    pivoting (the matrix is the identity plus the absorbers' coupling): a much smaller
    symbolic expression than a general solve, for the few attachment points there are."""
    n = len(zr)
    A = [[None] * n for _ in range(n)]
    for a in range(n):
        for b in range(n):
            A[a][b] = _system_entry(H, zr, zi, off or {}, a, b)
    x = [(h.real, h.imag) for h in H["PL"]]

    def mul(u, v):
        return u[0] * v[0] - u[1] * v[1], u[0] * v[1] + u[1] * v[0]

    def div(u, v):
        d = v[0] * v[0] + v[1] * v[1]
        return (u[0] * v[0] + u[1] * v[1]) / d, (u[1] * v[0] - u[0] * v[1]) / d

    for c in range(n):  # forward elimination
        for r in range(c + 1, n):
            m = div(A[r][c], A[c][c])
            for b in range(c + 1, n):
                p = mul(m, A[c][b])
                A[r][b] = (A[r][b][0] - p[0], A[r][b][1] - p[1])
            p = mul(m, x[c])
            x[r] = (x[r][0] - p[0], x[r][1] - p[1])
    for c in range(n - 1, -1, -1):  # back substitution
        acc = x[c]
        for b in range(c + 1, n):
            p = mul(A[c][b], x[b])
            acc = (acc[0] - p[0], acc[1] - p[1])
        x[c] = div(acc, A[c][c])
    return [v[0] for v in x], [v[1] for v in x]


class _Parts:
    """A complex number as two CasADi scalars (``.real``, ``.imag``) for [`coupled_parts`][]."""

    def __init__(self, re, im):
        self.real, self.imag = re, im


def point_function(n_p: int, n_o: int, at: Sequence[int], devices: Sequence | None = None, to=None):
    """CasADi function of one frequency: ``(a, w, h) -> (|x_O|^2, |stroke|^2)``.

    ``a`` stacks the absorber masses, dampings and stiffnesses (3 n_abs; with ``devices``
    also each linked device's inertance or loss factor, 4 n_abs), ``w`` is rad/s and
    ``h`` the receptances as real numbers (see [`pack_receptances`][]). Built once per
    problem shape and mapped over frequency, so the NLP is one graph whatever the grid size.

    Parameters
    ----------
    n_p : int
        Number of distinct attachment points.
    n_o : int
        Number of outputs.
    at : sequence of int
        Attachment-point index (0..n_p-1) of each absorber.
    devices : sequence, optional
        Per absorber None (a TMD, or a grounded TMDI by its dynamic mass) or a linked
        device's name ([`absorber_opt.devices`][]); None (the default) for all TMDs.
    to : sequence, optional
        Per absorber None or the point index of a TMDI's inerter ([`coupled_parts`][]):
        ``a`` then ends with every absorber's inertance (kg, ``n_abs`` more; ``a``'s
        masses are the dynamic ``m + b``). None (the default): no such inerter.

    Returns
    -------
    casadi.Function
        ``(a, w, h) -> (out2, stroke2)``: ``a`` the masses (kg), dampings (N s/m) and
        stiffnesses (N/m) of the absorbers, ``3 n_abs``, then with ``devices`` their
        inertances (kg) or loss factors (-), ``n_abs`` more; ``w`` in rad/s; ``h`` the packed
        receptances of one frequency (a column, see [`pack_receptances`][]). Outputs the
        squared output magnitudes ``(n_o, 1)`` and squared stroke magnitudes
        ``(n_abs, 1)``, in the units of ``h`` squared (m^2 for receptances in m/N times
        forces in N).
    """
    import casadi as cs

    n_a = len(at)
    n_blocks = (3 if devices is None else 4) + (0 if to is None else 1)
    a, w = cs.SX.sym("a", n_blocks * n_a), cs.SX.sym("w")
    h, H = unpacked_receptances(n_p, n_o)
    ma, ca, ka = ([a[q * n_a + j] for j in range(n_a)] for q in range(3))
    links = None
    if devices is not None:  # the link (device, inertance or loss factor) of each
        links = [None if d is None else (d, a[3 * n_a + j]) for j, d in enumerate(devices)]
    pairs = None
    if to is not None:  # the inertances, the last block
        base = (n_blocks - 1) * n_a
        pairs = [None if t is None else (t, a[base + j]) for j, t in enumerate(to)]
    o_r, o_i, s_r, s_i = coupled_parts(H, w, list(at), ma, ca, ka, links=links, to=pairs)
    out = cs.vertcat(*[o_r[j] ** 2 + o_i[j] ** 2 for j in range(n_o)])
    st = cs.vertcat(*[s_r[j] ** 2 + s_i[j] ** 2 for j in range(n_a)])
    return cs.Function("coupled_point", [a, w, h], [out, st])


def symbolic_receptances(host: ModalHost, w, points: Sequence[str], load, scale: float = 1.0):
    """Host receptances at a symbolic angular frequency ``w`` (rad/s, CasADi SX), in the
    form [`coupled_parts`][] reads: ``"PL"`` (the points, for the load vector ``load``:
    point to complex N) and ``"PP"`` (points x points), each entry an object with
    ``.real``, ``.imag``, all multiplied by ``scale`` (e.g. the reference stiffness).

    The modal sum's ``1 / (w_r^2 - w^2 + 2 i zeta_r w_r w)`` is written once per mode and
    shared by every entry; ``PP`` is real-weighted and symmetric, so each pair is written
    once with two real dot products; the residual flexibility is a constant.

    Parameters
    ----------
    host : ModalHost
        The retained modes and residual flexibility.
    w : casadi.SX
        Angular frequency, rad/s (a scalar symbol or expression).
    points : sequence of str
        The attachment points (dof labels of the host), rows and columns of ``"PP"``.
    load : dict of str to complex
        The load vector: point to complex force amplitude, N (or per a force scale).
    scale : float, optional
        Factor on every entry (default 1: receptances in m/N).

    Returns
    -------
    dict
        ``{"PL": (n_P,) object array, "PP": (n_P, n_P) object array}`` of entries with
        CasADi ``.real`` and ``.imag``: ``H_PL f`` (m, per the load) and ``H_PP`` (m/N),
        times ``scale``.
    """
    import casadi as cs

    wr = TWO_PI * np.asarray(host.frequencies_hz, float)
    a = cs.DM(wr**2) - w * w
    b = cs.DM(2.0 * np.asarray(host.damping_ratios, float) * wr) * w
    d = a * a + b * b
    cr, ci = a / d, -b / d  # 1/den, mode by mode

    def entry(coef, const):  # scale (sum_r coef_r / den_r + const)
        coef, const = coef * scale, const * scale
        re, im = cs.dot(cs.DM(coef.real), cr), cs.dot(cs.DM(coef.real), ci)
        if np.any(coef.imag):
            re, im = re - cs.dot(cs.DM(coef.imag), ci), im + cs.dot(cs.DM(coef.imag), cr)
        return _Parts(re + const.real, im + const.imag)

    i = [host.index(p) for p in points]
    L = [host.index(p) for p in load]
    f = np.array(list(load.values()), complex)
    phi, R = host.shapes, host.residual
    pl = np.array([entry(phi[m] * (f @ phi[L]), complex(R[m, L] @ f)) for m in i], dtype=object)
    pp = np.empty((len(i), len(i)), dtype=object)
    for x, m in enumerate(i):
        for y in range(x, len(i)):
            n = i[y]
            pp[x, y] = pp[y, x] = entry(phi[m] * phi[n] + 0j, complex(R[m, n]))
    return {"PL": pl, "PP": pp}


def pack_receptances(H: dict) -> np.ndarray:
    """(n_h, n_freq) real columns of the receptances ``PL, PP, OL, OP`` (each re then im)
    with the frequency last, as [`point_function`][] reads them.

    Parameters
    ----------
    H : dict
        Complex numpy receptances with the frequency last: ``"PL"`` (n_P, n_freq), ``"PP"``
        (n_P, n_P, n_freq), ``"OL"`` (n_O, n_freq), ``"OP"`` (n_O, n_P, n_freq), in any
        consistent units (m/N, or scaled).

    Returns
    -------
    numpy.ndarray
        Real array of shape ``(n_h, n_freq)``, ``n_h = 2 (n_P + n_P^2 + n_O + n_O n_P)``:
        for each key in turn its entries' real parts, then their imaginary parts.
    """
    cols = []
    for key in ("PL", "PP", "OL", "OP"):
        v = np.asarray(H[key])
        v = v.reshape(-1, v.shape[-1])
        cols += [v.real, v.imag]
    return np.concatenate(cols, axis=0)


def unpacked_receptances(n_p: int, n_o: int) -> tuple:
    """A CasADi symbol of packed receptances and its entries, the inverse of
    [`pack_receptances`][] for the symbolic functions built once per problem shape.

    Parameters
    ----------
    n_p : int
        Distinct attachment points.
    n_o : int
        Outputs.

    Returns
    -------
    h : casadi.SX
        The packed column: per block ``PL`` ``(n_p,)``, ``PP`` ``(n_p, n_p)``, ``OL``
        ``(n_o,)``, ``OP`` ``(n_o, n_p)`` its real then its imaginary parts.
    H : dict of str to numpy.ndarray
        Each block's entries as objects with ``.real`` and ``.imag`` (entries of ``h``).
    """
    import casadi as cs

    sizes = {"PL": (n_p,), "PP": (n_p, n_p), "OL": (n_o,), "OP": (n_o, n_p)}
    h = cs.SX.sym("h", 2 * sum(int(np.prod(v)) for v in sizes.values()))
    H, k = {}, 0
    for key, shape in sizes.items():
        m = int(np.prod(shape))
        parts = [_Parts(h[k + i], h[k + m + i]) for i in range(m)]
        H[key] = np.array(parts, dtype=object).reshape(shape)
        k += 2 * m
    return h, H


def coupled_response(
    host: ModalHost,
    frequency_hz,
    absorbers: Sequence[Absorber],
    at: Sequence[str],
    load: dict[str, complex],
    outputs: Sequence[str],
    support: tuple[str, complex] | None = None,
    absolute: bool = False,
    to: Sequence[str | None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Complex outputs (n_out, n_freq) and strokes (n_abs, n_freq), m, numpy.

    ``load`` maps points to complex force amplitudes (N); ``at`` names each absorber's
    attachment point. Under base excitation ``load`` holds its pseudo-force
    ([`base_load`][]) and ``support`` its direction and acceleration: the absorbers then
    move with their points' absolute motion (module docstring).

    Parameters
    ----------
    host : ModalHost
        The retained modes at the points.
    frequency_hz : float or array_like
        Frequencies, Hz: a number or shape ``(n_freq,)``.
    absorbers : sequence of Absorber
        The absorbers (any device of [`absorber_opt.devices`][]).
    at : sequence of str
        The attachment point (dof label of the host) of each absorber.
    load : dict of str to complex
        Point to complex harmonic force amplitude, N.
    outputs : sequence of str
        The points whose displacements are returned.
    support : (str, complex), optional
        The base's direction and support acceleration ``a_g`` (m/s^2) when ``load`` holds
        its pseudo-force; None (default): forces only.
    absolute : bool, optional
        Under base excitation, return absolute displacements (relative ones plus the
        support's, ``r_o x_g``); default False.
    to : sequence of str or None, optional
        Per absorber None or the host point its TMDI's inerter goes to (the absorber's
        ``inertance`` then couples the mass to that point, not to ground); default None.

    Returns
    -------
    outputs : numpy.ndarray
        Complex displacement amplitudes at ``outputs``, m, shape ``(n_out, n_freq)``
        (relative to the support under base excitation unless ``absolute``).
    strokes : numpy.ndarray
        Complex displacement of each absorber mass relative to its attachment point, m,
        shape ``(n_abs, n_freq)``.
    """
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    P = list(dict.fromkeys([*at, *(t for t in (to or ()) if t is not None)]))
    L = list(load)
    fvec = np.array([load[p] for p in L], complex)
    PL, OL, H_PP, H_OP = host._receptances(f, [(P, L), (outputs, L), (P, P), (outputs, P)])
    H_PL = np.einsum("plf,l->pf", PL, fvec)
    H_OL = np.einsum("olf,l->of", OL, fvec)
    if support is not None:  # X_P = y_P + r_P x_g (module docstring)
        H_PL = H_PL + support_motion(*support, f, P)
        if absolute:
            H_OL = H_OL + support_motion(*support, f, outputs)
    ma, ca, ka = (
        [getattr(a, k) for a in absorbers] for k in ("dynamic_mass", "damping", "stiffness")
    )
    idx = [P.index(p) for p in at]
    if not absorbers:
        return H_OL, np.zeros((0, len(f)), complex)
    # the same formula as the NLP's, on arrays over frequency (one batched solve)
    H = {"PL": H_PL, "PP": H_PP, "OL": H_OL, "OP": H_OP}
    links, pairs = _links(absorbers), _pairs(absorbers, to, P)
    o_r, o_i, s_r, s_i = coupled_parts(H, TWO_PI * f, idx, ma, ca, ka, links=links, to=pairs)
    out = np.array(o_r) + 1j * np.array(o_i)
    stroke = np.array(s_r) + 1j * np.array(s_i)
    return out.reshape(len(outputs), len(f)), stroke.reshape(len(absorbers), len(f))


def _pairs(absorbers: Sequence[Absorber], to, P: list[str]) -> list | None:
    """Per absorber None or its inerter's ``(point index in P, inertance kg)`` for
    [`coupled_parts`][]; None when no inerter goes to another point."""
    if to is None or all(t is None for t in to):
        return None
    return [
        None if t is None else (P.index(t), a.inertance) for a, t in zip(absorbers, to, strict=True)
    ]


def _links(absorbers: Sequence[Absorber]) -> list | None:
    """The links of linked devices (see [`coupled_parts`][]), or ``None`` if none is."""
    from absorber_opt.devices import LINKS

    if not any(a.device in LINKS for a in absorbers):
        return None
    return [
        (a.device, a.loss_factor if a.device == "hysteretic" else a.inertance)
        if a.device in LINKS
        else None
        for a in absorbers
    ]
