"""A structure given by its normal modes, in SI: [`ModalModel`][].

Imported models (NASTRAN OP2, UFF) and the toolkit's own models meet here. Shapes are
mass-normalised (``phi^T M phi = 1``) on named degrees of freedom.

Degree-of-freedom labels follow NASTRAN's grid/component convention: ``"g12.T2"`` is
component 2 of grid (node) 12. Components 1, 2, 3 are the translations T1, T2, T3 along
the grid's displacement axes (x, y, z of its output coordinate system); 4, 5, 6 are the
rotations R1, R2, R3 about them. Translational shape entries are in kg^-1/2, rotational
ones in kg^-1/2 m^-1, so that ``phi_o phi_i / omega^2`` is a receptance in m/N (rad/(N m)
for rotations).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

TWO_PI = 2.0 * math.pi
COMPONENT_NAMES = ("T1", "T2", "T3", "R1", "R2", "R3")
_LABEL = re.compile(r"^g(\d+)\.([TR])([123])$")


def dof_label(grid: int, component: int) -> str:
    """``"g{grid}.T{c}"`` for components 1-3, ``"g{grid}.R{c-3}"`` for 4-6.

    Parameters
    ----------
    grid : int
        Grid (node) number.
    component : int
        NASTRAN component, 1 to 6: translations T1, T2, T3 then rotations R1, R2, R3.

    Returns
    -------
    str
        The label, e.g. ``"g12.T2"`` for ``(12, 2)`` and ``"g12.R1"`` for ``(12, 4)``.
    """
    if not 1 <= int(component) <= 6:
        raise ValueError(f"component must be 1..6, got {component}")
    return f"g{int(grid)}.{COMPONENT_NAMES[int(component) - 1]}"


def parse_dof_label(label: str) -> tuple[int, int]:
    """``"g12.T2"`` -> ``(12, 2)``; ``"g12.R1"`` -> ``(12, 4)``.

    The inverse of [`dof_label`][]; ValueError for a label of another form.

    Parameters
    ----------
    label : str
        A grid dof label ``"g<grid>.<T|R><1|2|3>"``.

    Returns
    -------
    grid : int
        Grid (node) number.
    component : int
        NASTRAN component, 1 to 6 (rotations are 4 to 6).
    """
    m = _LABEL.match(label)
    if not m:
        raise ValueError(f"not a grid dof label like 'g12.T2': {label!r}")
    grid, kind, c = m.groups()
    return int(grid), int(c) + (3 if kind == "R" else 0)


def attachment_translation(model, i: int, dof: str, what: str) -> tuple[int, int]:
    """``(grid, component)`` of absorber ``i``'s translation ``dof`` of ``model``, for a
    deck written from it.

    Parameters
    ----------
    model : ModalModel
        The imported model the deck is written for.
    i : int
        The absorber's index (0-based), named 1-based in the message.
    dof : str
        Its dof label, e.g. ``"g12.T2"``.
    what : str
        The writer, named first in the message (``"NASTRAN export"``).

    Returns
    -------
    grid : int
        Grid number.
    component : int
        Component 1 to 3.

    Raises
    ------
    InputError
        One line: a dof the model has not, or a rotation.
    """
    from absorber_opt.errors import InputError

    try:
        model.index(dof)
        grid, comp = parse_dof_label(dof)
    except (KeyError, ValueError) as exc:
        raise InputError(f"{what}: absorber {i + 1}: {exc.args[0]}") from None
    if comp > 3:
        raise InputError(f"{what}: absorber {i + 1}: {dof}: must be a translation")
    return grid, comp


@dataclass(frozen=True, eq=False)
class ModalModel:
    """Normal modes of a structure, SI units.

    Parameters
    ----------
    frequencies_hz
        (n_modes,) undamped natural frequencies, Hz (ascending).
    damping_ratios
        (n_modes,) modal viscous damping ratios, -.
    shapes
        (n_dofs, n_modes) mass-normalised mode shapes, kg^-1/2 (kg^-1/2 m^-1 on
        rotations).
    dofs
        (n_dofs,) labels such as ``"g12.T2"`` (module docstring).
    node_ids
        (n_nodes,) grid/node numbers with coordinates.
    node_coordinates_m
        (n_nodes, 3) positions in the basic (global) system, m; NaN
        where the file gave none.
    rigid_body
        (n_modes,) True for a rigid-body mode (frequency near 0 Hz).
    generalised_masses
        (n_modes,) the generalised masses as read from the file, in the
        file's units, before normalisation (1 for shapes that were mass-normalised).
    source
        the file the modes came from.
    units
        name of the unit system converted from (``"SI"`` if none).
    normalisation
        how the shapes were mass-normalised, in words.
    meta
        free-form facts from the file (e.g. NASTRAN's largest grid and element ids,
        the grids' displacement coordinate systems), used by the exporters.
    participation
        base direction (a translational component, ``"T1"``) to the modal participation
        factors ``Gamma_r = phi_r^T M r`` of the rigid translation ``r`` in it, (n_modes,),
        kg^1/2, as the file gives them (NASTRAN's MEFFMASS); empty if it gives none. They
        are what base excitation needs of a structure known only by its modes.
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    dofs: tuple[str, ...]
    node_ids: np.ndarray
    node_coordinates_m: np.ndarray
    rigid_body: np.ndarray
    generalised_masses: np.ndarray
    source: str = ""
    units: str = "SI"
    normalisation: str = ""
    meta: dict = field(default_factory=dict)
    participation: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n_dof, n_modes = np.shape(self.shapes)
        for name in ("frequencies_hz", "damping_ratios", "rigid_body", "generalised_masses"):
            if np.shape(getattr(self, name)) != (n_modes,):
                raise ValueError(f"ModalModel.{name}: expected {n_modes} entries")
        for d, g in self.participation.items():
            if np.shape(g) != (n_modes,):
                raise ValueError(f"ModalModel.participation[{d!r}]: expected {n_modes} entries")
        if len(self.dofs) != n_dof:
            raise ValueError(f"ModalModel.dofs: expected {n_dof} labels, got {len(self.dofs)}")

    @property
    def n_modes(self) -> int:
        return int(np.shape(self.shapes)[1])

    # -- the structure protocol (absorber_opt.structures.protocol)
    #: imported modes carry no M, C, K: hosts, checks and FRFs use the modes themselves
    has_matrices = False
    segments_range = None
    count_range = None
    report_kind = "modes"
    default_method = default_segments = None

    def mck(self, method=None, segments=None):
        """Imported modes have no matrices: ``ValueError`` (check ``has_matrices``).

        Parameters
        ----------
        method, segments
            Unused: the structure protocol's discretisation, which imported modes lack.
        """
        raise ValueError(
            f"{self.source or 'imported modes'}: imported modes carry no M, C, K; their "
            "modes are the model"
        )

    def modes(self, count: int | None = None, method=None, segments=None) -> ModalModel:
        """The model itself (its first ``count`` modes if given).

        Parameters
        ----------
        count : int, optional
            How many of the lowest modes to keep; None (the default) or at least
            ``n_modes`` keeps them all.
        method, segments
            Unused: the structure protocol's discretisation, which imported modes lack.

        Returns
        -------
        ModalModel
            This model, or a copy holding its first ``count`` modes.
        """
        if count is None or count >= self.n_modes:
            return self
        return self._subset(np.arange(self.n_modes) < count)

    def modes_report(self, segments=None, count=None, reference=None, name: str = "") -> dict:
        """What ``absorber-opt modes FILE`` reports ([`absorber_opt.io.modes.modes_report`][]).

        Parameters
        ----------
        segments, count, reference
            Unused: the structure protocol's discretisation and reference, which imported
            modes lack.
        name : str, optional
            The model's name in the report; empty (the default) takes the source file's stem.

        Returns
        -------
        dict
            The JSON report: the model, its source, units, normalisation, dof count,
            attachment dof and per mode its frequency (Hz), damping ratio (-), generalised
            mass and rigid-body flag.
        """
        from absorber_opt.io.modes import modes_report

        return modes_report(self, name)

    @property
    def known_to_hz(self) -> float:
        """Hz up to which the file holds every mode of the structure: the top of the
        eigenvalue search that found them all (NASTRAN's EIGRL V2), else its highest mode.
        Above it, modes the file does not hold may lie.

        Returns
        -------
        float
            That frequency, Hz.
        """
        top = float(np.max(self.frequencies_hz)) if self.n_modes else 0.0
        return max(top, float(self.meta.get("modes_complete_to_hz", top)))

    def range_text(self) -> str:
        """What the file says of its modes' range, in words (for a band refused beyond it).

        Returns
        -------
        str
            The top of a complete eigenvalue search (Hz), or the highest flexible mode (Hz).
        """
        f_max = float(np.max(self.flexible().frequencies_hz))
        if self.known_to_hz > f_max:
            return f"every mode up to {self.known_to_hz:g} Hz, the top of its eigenvalue search"
        return f"its highest flexible mode is {f_max:.6g} Hz"

    @property
    def attachment_dof(self) -> str | None:
        """The dof the model file names for hosts and absorbers (``[modes] attachment_dof``)."""
        return self.meta.get("attachment_dof")

    def flexible(self) -> ModalModel:
        """The same model without its rigid-body modes.

        Returns
        -------
        ModalModel
            A copy holding the modes whose ``rigid_body`` flag is False.
        """
        return self._subset(~np.asarray(self.rigid_body, bool))

    def _subset(self, keep: np.ndarray) -> ModalModel:
        """A copy holding the modes where ``keep`` (a boolean mask over modes) is True: every
        per-mode array is cut the same way."""
        return replace(
            self,
            frequencies_hz=self.frequencies_hz[keep],
            damping_ratios=self.damping_ratios[keep],
            shapes=self.shapes[:, keep],
            rigid_body=self.rigid_body[keep],
            generalised_masses=self.generalised_masses[keep],
            participation={d: np.asarray(g)[keep] for d, g in self.participation.items()},
        )

    def with_damping(self, damping_ratios) -> ModalModel:
        """The same modes with other modal damping ratios (one per mode).

        Parameters
        ----------
        damping_ratios : float or array_like
            Modal viscous damping ratios, -, ``(n_modes,)``; a scalar applies to every mode.

        Returns
        -------
        ModalModel
            A copy with these damping ratios.
        """
        z = np.broadcast_to(np.asarray(damping_ratios, float), (self.n_modes,)).copy()
        return replace(self, damping_ratios=z)

    def index(self, dof: str | int | tuple[int, int]) -> int:
        """Row of ``dof``: a label (``"g12.T2"``), ``(grid, component)`` or a row index.

        Parameters
        ----------
        dof : str, int or tuple of int
            ``"g12.T2"`` label, ``(grid, component)`` pair (component 1 to 6) or row index
            (negative counts from the end).

        Returns
        -------
        int
            The row of ``dof`` in ``shapes`` and ``dofs``, from 0 (KeyError for a label the
            model lacks, IndexError for a row out of range).
        """
        if isinstance(dof, tuple):
            dof = dof_label(*dof)
        if isinstance(dof, int | np.integer) and not isinstance(dof, bool):
            if not -len(self.dofs) <= dof < len(self.dofs):
                raise IndexError(f"dof index {dof} out of range for {len(self.dofs)} dofs")
            return int(dof) % len(self.dofs)
        try:
            return self.dofs.index(dof)
        except ValueError:
            raise KeyError(
                f"dof {dof!r} is not in the model ({len(self.dofs)} dofs: "
                f"{', '.join(self.dofs[:6])}{', ...' if len(self.dofs) > 6 else ''})"
            ) from None

    def shape_at(self, dof: str | int | tuple[int, int]) -> np.ndarray:
        """``(n_modes,)`` shape entries at one dof.

        Parameters
        ----------
        dof : str, int or tuple of int
            ``"g12.T2"`` label, ``(grid, component)`` pair (component 1 to 6) or row index
            (negative counts from the end).

        Returns
        -------
        numpy.ndarray
            The mass-normalised shape entries, ``(n_modes,)``, kg^-1/2 (kg^-1/2 m^-1 on a
            rotation).
        """
        return self.shapes[self.index(dof)]

    def frf(self, freq_hz, out_dof, in_dof) -> np.ndarray:
        """Receptance ``H_out,in`` (m/N) by modal superposition of the model's modes.

        ``H(w) = sum_r phi_o,r phi_i,r / (w_r^2 - w^2 + 2 i zeta_r w_r w)``: plain numpy,
        no residual flexibility of truncated modes. Complex, shaped like ``freq_hz``.

        Parameters
        ----------
        freq_hz : float or array_like
            Frequencies, Hz (not rad/s), ``(n_freq,)`` or any shape.
        out_dof, in_dof : str, int or tuple of int
            Response and force dofs, each as for [`index`][].

        Returns
        -------
        numpy.ndarray
            Complex receptance, m/N between translations (rad/(N m) between rotations),
            shaped like ``freq_hz``.
        """
        w = TWO_PI * np.asarray(freq_hz, float)
        wr = TWO_PI * np.asarray(self.frequencies_hz, float)
        num = self.shape_at(out_dof) * self.shape_at(in_dof)
        den = wr**2 - w[..., None] ** 2 + 2j * self.damping_ratios * wr * w[..., None]
        return (num / den).sum(axis=-1)


#: a mode moves a point where its shape there exceeds this fraction of the largest entry
MOVES = 1e-9


def lowest_moving_mode(row: np.ndarray, scale: float) -> int | None:
    """The index of the lowest mode that moves a point, None if none does.

    Parameters
    ----------
    row : numpy.ndarray
        (n_modes,) mass-normalised shape entries at the point, kg^-1/2, modes ascending.
    scale : float
        The largest shape entry the test is relative to, kg^-1/2 (a mode moves the point
        where ``|phi_p| > MOVES scale``).

    Returns
    -------
    int or None
        The mode's index, or None.
    """
    moves = np.abs(np.asarray(row, float)) > MOVES * scale
    return int(np.argmax(moves)) if moves.any() else None


def one_mode_host(model: ModalModel, dof, mode: int | None = None) -> tuple[float, float, float]:
    """The 1-DOF host (mass kg, stiffness N/m, damping N s/m) of ``model`` at ``dof``.

    The modal reduction of [`absorber_opt.design.reduction.reduce_to_host`][]
    (``m = 1 / phi_p^2``, ``k = omega^2 m``, ``c = 2 zeta omega m``) applied to the lowest
    flexible mode that moves ``dof`` (or to flexible mode number ``mode``, 1-based). Modes
    of the same frequency (to 1e-6, e.g. the two bending planes of a round beam) are one
    resonance at the point: their ``phi_p^2`` add, whichever basis the file gave them in.

    Parameters
    ----------
    model : ModalModel
        The structure's modes.
    dof : str, int or tuple of int
        The attachment point, as for [`ModalModel.index`][].
    mode : int, optional
        Flexible mode number, 1-based (rigid-body modes not counted); None (the default)
        takes the lowest flexible mode that moves ``dof``.

    Returns
    -------
    mass : float
        Modal mass at ``dof``, kg.
    stiffness : float
        Modal stiffness, N/m.
    damping : float
        Modal damping, N s/m.

    Raises
    ------
    KeyError
        ``dof`` is not in the model.
    ValueError
        no flexible mode moves ``dof``, or ``mode`` is out of range.
    """
    flex = model.flexible()
    p = flex.index(dof)
    if flex.n_modes == 0:
        raise ValueError(f"the model holds rigid-body modes only: no flexible mode moves {dof}")
    phi_p = flex.shapes[p]
    f = flex.frequencies_hz
    scale = np.max(np.abs(flex.shapes)) if flex.shapes.size else 0.0
    moves = np.abs(phi_p) > MOVES * scale
    if mode is None:
        lowest = lowest_moving_mode(phi_p, scale)
        if lowest is None:
            raise ValueError(f"no flexible mode moves {flex.dofs[p]}")
        r = lowest
    else:
        if not 1 <= mode <= flex.n_modes:
            raise ValueError(f"mode must be 1..{flex.n_modes} (flexible modes), got {mode}")
        r = mode - 1
        if not moves[r]:
            raise ValueError(f"flexible mode {mode} ({f[r]:.6g} Hz) does not move {flex.dofs[p]}")
    group = np.abs(f - f[r]) <= 1e-6 * f[r]
    m = 1.0 / float(np.sum(phi_p[group] ** 2))
    w = TWO_PI * float(f[r])
    zeta = float(np.mean(flex.damping_ratios[group]))
    return m, w * w * m, 2.0 * zeta * w * m


def absorber_dynamic_stiffness(freq_hz, mass_kg: float, stiffness: float, damping: float):
    """Force a base-excited absorber puts on its attachment per unit displacement, N/m:
    ``D(w) = w^2 m s / (s - w^2 m)`` with ``s = k + i w c``.

    Parameters
    ----------
    freq_hz : float or array_like
        Frequencies, Hz (not rad/s), any shape.
    mass_kg : float
        Absorber mass, kg.
    stiffness : float
        Absorber spring, N/m.
    damping : float
        Absorber damper, N s/m.

    Returns
    -------
    numpy.ndarray
        Complex ``D(w)``, N/m, shaped like ``freq_hz``.
    """
    w = TWO_PI * np.asarray(freq_hz, float)
    s = stiffness + 1j * w * damping
    return w**2 * mass_kg * s / (s - w**2 * mass_kg)


def attached_frf(model: ModalModel, freq_hz, out_dof, in_dof, placements) -> np.ndarray:
    """Receptance ``H_out,in`` (m/N) of ``model`` with absorbers attached.

    The modal superposition of the file's modes, with the absorbers eliminated as
    [`attached_receptance`][] does.

    Parameters
    ----------
    model : ModalModel
        The structure's modes.
    freq_hz : float or array_like
        Frequencies, Hz (not rad/s), ``(n_freq,)``.
    out_dof, in_dof : str, int or tuple of int
        Response and force dofs, each as for [`ModalModel.index`][].
    placements : sequence of tuple
        ``(absorber, dof)`` or ``(absorber, dof, inerter_to)`` (see
        [`attached_receptance`][]).

    Returns
    -------
    numpy.ndarray
        Complex receptance with the absorbers attached, m/N, ``(n_freq,)``.
    """
    f = np.atleast_1d(np.asarray(freq_hz, float))

    def label(d):
        return model.dofs[model.index(d)]

    wr, w = TWO_PI * np.asarray(model.frequencies_hz, float), TWO_PI * f[:, None]
    pole = (wr**2 - w**2 + 2j * model.damping_ratios * wr * w == 0).any(axis=1)
    h = np.empty(f.shape, complex)
    if pole.any():  # an undamped mode's own frequency: the bare H is infinite there
        h[pole] = _on_modes(model, f[pole], out_dof, in_dof, placements, label)
    if (~pole).any():
        g = f[~pole]

        def columns(inp, outs):
            return np.stack([model.frf(g, o, inp) for o in outs])

        h[~pole] = attached_receptance(columns, g, out_dof, in_dof, placements, label)
    return h


def _on_modes(model: ModalModel, f, out_dof, in_dof, placements, label) -> np.ndarray:
    """The attached receptance by the coupled modal equations
    ``(diag(w_r^2 - w^2 + 2 i zeta_r w_r w) - Phi_P^T D Phi_P) q = phi_in``,
    ``H = phi_out q``: finite at an undamped mode's frequency, where the absorbers hold the
    structure (the elimination through the bare ``H`` divides by zero there)."""
    ends, points, D = _points_and_stiffness(f, placements, label)
    by = {label(d): d for _, a, t in ends for d in (a, t) if d is not None}
    P = np.stack([model.shape_at(by[p]) for p in points])  # (n_points, n_modes)
    wr, w = TWO_PI * np.asarray(model.frequencies_hz, float), TWO_PI * f[:, None]
    lam = wr**2 - w**2 + 2j * model.damping_ratios * wr * w
    A = lam[:, :, None] * np.eye(len(wr)) - P.T @ D @ P
    q = np.linalg.solve(A, np.broadcast_to(model.shape_at(in_dof), (len(f), len(wr)))[..., None])
    return (model.shape_at(out_dof) @ q)[:, 0]


def _points_and_stiffness(f, placements, label):
    """The placements as ``(absorber, dof, inerter_to)``, the distinct points they touch
    (labels) and ``D`` there ([`_added_stiffness`][])."""
    ends = [(p[0], p[1], p[2] if len(p) > 2 else None) for p in placements]
    points = list(dict.fromkeys(label(d) for _, a, t in ends for d in (a, t) if d is not None))
    D = _added_stiffness(
        f,
        ends,
        [points.index(label(d)) for _, d, _ in ends],
        [None if t is None else points.index(label(t)) for _, _, t in ends],
        len(points),
    )
    return ends, points, D


def attached_receptance(columns, freq_hz, out_dof, in_dof, placements, label=str) -> np.ndarray:
    """Receptance ``H_out,in`` (m/N) of a structure with absorbers attached, from the bare
    structure's receptances.

    Each absorber is eliminated through the dynamic stiffness ``D`` it adds at the points
    P it touches: ``H' = H_oi + H_oP D (I - H_PP D)^-1 H_Pi``, a solve of the size of P per
    frequency. An absorber on one point adds ``w^2 M T`` (any device, [`Absorber`][
    absorber_opt.absorber.Absorber]'s dynamic mass and transmissibility). A ``tmdi`` whose
    inerter ``b`` ends at a dof ``t`` joins its point ``a`` and ``t`` through its mass node:
    with the link ``y1 = Y``, the inerter ``y2 = -w^2 b`` and the mass ``y0 = -w^2 m``,
    the node's elimination gives ``D = -[[y1 (y0 + y2), -y1 y2], [-y1 y2, y2 (y0 + y1)]] / s``,
    ``s = y0 + y1 + y2``.

    Parameters
    ----------
    columns : callable
        ``columns(in_dof, out_dofs) -> (len(out_dofs), n_freq)`` complex bare receptances,
        m/N, at ``freq_hz``.
    freq_hz : array_like
        Frequencies, Hz, ``(n_freq,)``.
    out_dof, in_dof : str, int or tuple of int
        Response and force dofs, as ``columns`` takes them.
    placements : sequence of tuple
        ``(absorber, dof)`` or ``(absorber, dof, inerter_to)``; ``inerter_to`` (None: to
        ground) only for a ``tmdi``.
    label : callable, optional
        The dof's label, so that one point named two ways is one point.

    Returns
    -------
    numpy.ndarray
        Complex receptance with the absorbers attached, m/N, ``(n_freq,)``.
    """
    f = np.atleast_1d(np.asarray(freq_hz, float))
    ends, points, D = _points_and_stiffness(f, placements, label)
    by = {label(d): d for _, a, t in ends for d in (a, t) if d is not None}
    H_pp = np.stack([columns(by[q], [by[p] for p in points]) for q in points], axis=-1)
    H_op = np.stack([columns(by[p], [out_dof])[0] for p in points], axis=-1)[:, None, :]
    H_pi = columns(in_dof, [by[p] for p in points]).T[:, :, None]
    x_p = np.linalg.solve(np.eye(len(points)) - np.moveaxis(H_pp, 0, 1) @ D, H_pi)
    return columns(in_dof, [out_dof])[0] + (H_op @ D @ x_p)[:, 0, 0]


def _added_stiffness(f, ends, at, to, n: int) -> np.ndarray:
    """``D`` (n_freq, n, n), N/m, at ``f`` Hz: what the absorbers add to the structure's
    dynamic stiffness at its points (sign of [`attached_receptance`][]'s formula)."""
    w = TWO_PI * f
    D = np.zeros((w.size, n, n), complex)
    for (a, _, t), j, k in zip(ends, at, to, strict=True):
        if t is None and getattr(a, "device", "tmd") == "tmd":
            D[:, j, j] += absorber_dynamic_stiffness(f, a.mass, a.stiffness, a.damping)
        elif t is None:  # any device (absorber_opt.devices): w^2 M T
            D[:, j, j] += w**2 * a.dynamic_mass * a.transmissibility(w)
        else:
            if getattr(a, "device", "tmd") != "tmdi":
                raise ValueError(f"inerter_to: a {a.device} absorber has no inerter of its own")
            y0, y1, y2 = -(w**2) * a.mass, a.link(w), -(w**2) * a.inertance
            s = y0 + y1 + y2
            D[:, j, j] -= y1 * (y0 + y2) / s
            D[:, k, k] -= y2 * (y0 + y1) / s
            D[:, j, k] += y1 * y2 / s
            D[:, k, j] += y1 * y2 / s
    return D
