"""A tail boom test article as a 3D beam finite-element model.

The boom is a
chain of thin-walled rectangular box segments (a tapering boom and a tail section) meshed with
[`absorber_opt.structures.frame3d`][] elements, with the tail
rotor hub and the accelerometers as concentrated masses, clamped at the mounting, and
optionally a flexible mounting (grounded springs at the root node) for a mounting plate.

Axes: ``x`` along the boom from the root (x = 0) to the hub, ``y`` lateral (the tail rotor
thrust direction), ``z`` vertical. A section's *width* is along ``y``, its *height*
along ``z``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from absorber_opt.damping import rayleigh_fit
from absorber_opt.io import limits
from absorber_opt.io.files import Table
from absorber_opt.model import MCK
from absorber_opt.structures import frame3d, modal
from absorber_opt.structures.beam import MeasuredDamping

# --------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class BoxSection:
    """Thin-walled rectangular box (centre-line dimensions) with stiffeners.

    Parameters
    ----------
    width : float
        Centre-line width along the lateral axis y [m].
    height : float
        Centre-line height along the vertical axis z [m].
    thickness : float
        Skin (wall) thickness, the same on all four walls [m].
    stringer_area : float, optional
        Area of EACH of the four corner stringers (angles) [m^2]; default 0 (none).
    longeron_area : float, optional
        Area of EACH of the two longerons on the centre line of the top and bottom walls
        (spine and keel: they stiffen vertical bending only) [m^2]; default 0 (none).
    """

    width: float
    height: float
    thickness: float
    stringer_area: float = 0.0
    longeron_area: float = 0.0

    @property
    def area(self) -> float:
        """m^2."""
        return (
            2 * self.thickness * (self.width + self.height)
            + 4 * self.stringer_area
            + 2 * self.longeron_area
        )

    @property
    def i_lateral(self) -> float:
        """Second moment about the vertical axis (lateral bending, deflection along y), m^4."""
        b, h, t = self.width, self.height, self.thickness
        return t * b**3 / 6 + t * h * b**2 / 2 + self.stringer_area * b**2

    @property
    def i_vertical(self) -> float:
        """Second moment about the lateral axis (vertical bending, deflection along z), m^4."""
        b, h, t = self.width, self.height, self.thickness
        return (
            t * h**3 / 6
            + t * b * h**2 / 2
            + self.stringer_area * h**2
            + self.longeron_area * h**2 / 2
        )

    @property
    def torsion_constant(self) -> float:
        """Bredt-Batho ``J = 4 A_m^2 t / perimeter`` of the closed cell, m^4 (stringers
        carry no shear flow)."""
        b, h, t = self.width, self.height, self.thickness
        return 4 * (b * h) ** 2 * t / (2 * (b + h))

    @property
    def shear_area_lateral(self) -> float:
        """Walls parallel to y (top and bottom) carry the lateral shear, m^2."""
        return 2 * self.width * self.thickness

    @property
    def shear_area_vertical(self) -> float:
        """Walls parallel to z (the sides) carry the vertical shear, m^2."""
        return 2 * self.height * self.thickness


@dataclass(frozen=True)
class BoxSegment:
    """A straight box segment tapering linearly from ``root`` to ``tip`` dimensions.

    Parameters
    ----------
    name : str
        Label of the segment (``"segment 0"`` when a model file gives none).
    length : float
        Length along the boom axis x [m].
    root : BoxSection
        The section at the root end (towards the mounting).
    tip : BoxSection
        The section at the tip end (towards the hub).
    mass_factor : float, optional
        Multiplies the structural mass, smearing frames, stiffeners and rivets over the skin
        [-], >= 1; default 1 (the bare section).
    """

    name: str
    length: float
    root: BoxSection
    tip: BoxSection
    mass_factor: float = 1.0

    def section_at(self, s: float) -> BoxSection:
        """Section at the fraction ``s`` (0 at the root end, 1 at the tip end).

        Parameters
        ----------
        s : float
            Position along the segment as a fraction of its length (dimensionless, 0 to 1).

        Returns
        -------
        BoxSection
            Every dimension (m) and stiffener area (m^2) interpolated linearly between the
            root and tip sections.
        """
        a, b = self.root, self.tip

        def lerp(u: float, v: float) -> float:
            return u + (v - u) * s

        return BoxSection(
            lerp(a.width, b.width),
            lerp(a.height, b.height),
            lerp(a.thickness, b.thickness),
            lerp(a.stringer_area, b.stringer_area),
            lerp(a.longeron_area, b.longeron_area),
        )


@dataclass(frozen=True)
class ConcentratedMass:
    """A concentrated mass on the boom (the hub, an accelerometer).

    Parameters
    ----------
    name : str
        Label of the mass (``"hub"``, ``"accelerometer 0"``).
    position : float
        Distance from the root along the boom [m]; the mesh puts a node there.
    mass : float
        The mass [kg].
    inertia : tuple of float, optional
        Rotary inertias about axes through it parallel to x, y, z [kg m^2], shape ``(3,)``;
        default none.
    """

    name: str
    position: float
    mass: float
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TailBoom:
    """The tail boom test article.

    Parameters
    ----------
    segments : tuple of BoxSegment
        Box segments from the root to the hub.
    hub : ConcentratedMass
        The tail rotor hub and its fixture, at the end of the last segment.
    accelerometers : tuple of ConcentratedMass, optional
        Sensor masses along the boom; default none.
    youngs_modulus : float, optional
        Young's modulus of the boom material [Pa]; default 69e9 (aluminium).
    poisson_ratio : float, optional
        Poisson's ratio [-], which with ``youngs_modulus`` gives the shear modulus; default
        0.25.
    density : float, optional
        Density of the boom material [kg/m^3]; default 2700 (aluminium).
    mounting_stiffness : tuple of float, optional
        ``(kx, ky, kz, krx, kry, krz)`` of the root springs that model the mounting plate
        [N/m, N m/rad], shape ``(6,)``; ``math.inf`` is rigid in that direction, the
        default in all six (a clamp).
    timoshenko : bool, optional
        Shear-corrected bending and rotary inertia (the default); False for
        Euler-Bernoulli elements.
    n_elements : int, optional
        Default number of elements over the whole length; default 24.
    damping : MeasuredDamping or None, optional
        Measured modal damping: its first ratio goes to the first lateral bending mode and
        its second to the torsion mode (a Rayleigh fit at the model's frequencies); None
        (the default) for an undamped model.
    name : str, optional
        Label of the boom in reports.
    notes : dict, optional
        Free-form notes about the model, not used in any computation nor in comparisons
        of two booms; default empty.
    """

    segments: tuple[BoxSegment, ...]
    hub: ConcentratedMass
    accelerometers: tuple[ConcentratedMass, ...] = ()
    youngs_modulus: float = 69e9
    poisson_ratio: float = 0.25
    density: float = 2700.0
    mounting_stiffness: tuple[float, ...] = (math.inf,) * 6
    timoshenko: bool = True
    n_elements: int = 24
    damping: MeasuredDamping | None = None
    name: str = "tail_boom"
    notes: dict = field(default_factory=dict, compare=False)

    # -- the structure protocol (absorber_opt.structures.protocol)
    has_matrices = True
    segments_range = (1, 20_000)  # elements over the boom (limits.RANGES["n_elements"])
    count_range = (1, 200)  # modes in the report
    report_kind = "tail_boom"
    default_method = default_segments = None  # the model file gives its elements

    def mck(self, method: str | None = None, segments: int | None = None):
        """The damped FE model ([`tail_boom_mck`][]), with ``segments`` elements.

        Parameters
        ----------
        method : None
            Must be ``None``: the boom has one discretisation.
        segments : int, optional
            Number of elements over the whole length; ``None`` for ``n_elements``.

        Returns
        -------
        MCK
            The mounted, Rayleigh-damped model (kg, N s/m, N/m; kg m^2, N m s/rad, N m/rad on
            rotations) with ``attachment_dof`` the hub's lateral translation.

        Raises
        ------
        ValueError
            ``method`` is given.
        """
        if method is not None:
            raise ValueError("method applies to beam models only")
        return tail_boom_mck(self, segments)

    def modes(self, count: int | None = None, method=None, segments=None):
        """The boom's normal modes as a [`ModalModel`][absorber_opt.modal_model.ModalModel] (SI).

        Parameters
        ----------
        count : int, optional
            Number of lowest modes; ``None`` for all (dense eigen-solution, so only for
            small meshes).
        method : None
            Must be ``None`` (see [`mck`][absorber_opt.structures.tail_boom.TailBoom.mck]).
        segments : int, optional
            Number of elements; ``None`` for ``n_elements``.

        Returns
        -------
        ModalModel
            Natural frequencies (Hz), modal damping ratios of the damped model,
            mass-normalised shapes (kg^-1/2) on grids ``g{i}`` and the node coordinates (m).
        """
        from absorber_opt.structures.modal import from_mck

        return from_mck(self.mck(method, segments), count)

    def modes_report(self, segments=None, count=None, reference=None, name: str = "") -> dict:
        """What ``absorber-opt modes`` reports of a tail boom (kinds, correlation).

        Parameters
        ----------
        segments : int, optional
            Number of elements; ``None`` for ``n_elements``.
        count : int, optional
            Number of lowest modes listed; ``None`` for 6.
        reference : dict, optional
            The model file's ``[reference]`` table; its correlation rules are applied.
        name : str
            Unused: the report is labelled with ``self.name``.

        Returns
        -------
        dict
            The report of [`modes_report`][absorber_opt.structures.tail_boom.modes_report].
        """
        return modes_report(self, count=count or 6, reference=reference, n_elements=segments)

    @property
    def attachment_dof(self) -> str:
        """The hub's lateral dof."""
        return self.mck().attachment_dof

    @property
    def length(self) -> float:
        """Root to hub, m."""
        return sum(s.length for s in self.segments)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)), Pa."""
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))

    def structural_mass(self, n: int = 400) -> float:
        """Mass of the boom without the concentrated masses, kg (midpoint rule).

        Parameters
        ----------
        n : int
            Number of midpoint-rule points per segment along its length.

        Returns
        -------
        float
            ``sum rho * mass_factor * integral of A(x) dx`` over the segments, kg (hub and
            accelerometers left out).
        """
        total = 0.0
        for seg in self.segments:
            s = (np.arange(n) + 0.5) / n
            areas = [seg.section_at(x).area for x in s]
            total += self.density * seg.mass_factor * float(np.mean(areas)) * seg.length
        return total


# --------------------------------------------------------------------------- FE model
def _element_counts(lengths: list[float], n_elements: int) -> list[int]:
    """Split ``n_elements`` over intervals in proportion to length (largest remainder), at
    least one each."""
    total = sum(lengths)
    share = [n_elements * ln / total for ln in lengths]
    counts = [max(1, int(v)) for v in share]
    by_remainder = sorted(range(len(lengths)), key=lambda i: counts[i] - share[i])
    for i in by_remainder[: max(0, n_elements - sum(counts))]:
        counts[i] += 1
    return counts


def _mesh(tb: TailBoom, n_elements: int) -> tuple[np.ndarray, list[frame3d.Element]]:
    L = tb.length
    G = tb.shear_modulus
    # intervals (segment, start, end within it) cut at the accelerometers, so that each mass
    # sits on a node where the model says (snapping to the nearest node would move it by up
    # to half an element and spoil the O(h^2) mesh convergence)
    intervals = []
    x0 = 0.0
    for seg in tb.segments:
        inner = sorted(
            {
                a.position - x0
                for a in tb.accelerometers
                if 1e-9 * L < a.position - x0 < seg.length - 1e-9 * L
            }
        )
        cuts = [0.0, *inner, seg.length]
        intervals += [(seg, x0, a, b) for a, b in zip(cuts, cuts[1:], strict=False)]
        x0 += seg.length
    counts = _element_counts([b - a for _, _, a, b in intervals], n_elements)
    nodes_x = [0.0]
    elements: list[frame3d.Element] = []
    for (seg, x0, a, b), n in zip(intervals, counts, strict=True):
        for k in range(n):
            lo, hi = a + (b - a) * k / n, a + (b - a) * (k + 1) / n
            sec = seg.section_at(0.5 * (lo + hi) / seg.length)  # midpoint: piecewise constant
            i = len(nodes_x) - 1
            nodes_x.append(x0 + hi)
            elements.append(
                frame3d.Element(
                    i,
                    i + 1,
                    frame3d.Section(
                        youngs_modulus=tb.youngs_modulus,
                        shear_modulus=G,
                        area=sec.area,
                        iy=sec.i_vertical,  # local z = global z: uz deflection uses iy
                        iz=sec.i_lateral,  # local y = global y: uy deflection uses iz
                        torsion_constant=sec.torsion_constant,
                        density=tb.density,
                        mass_factor=seg.mass_factor,
                        shear_area_y=sec.shear_area_lateral if tb.timoshenko else None,
                        shear_area_z=sec.shear_area_vertical if tb.timoshenko else None,
                        rotary_inertia=tb.timoshenko,
                    ),
                    orientation=(0.0, 1.0, 0.0),
                )
            )
    x = np.array(nodes_x)
    return np.c_[x, np.zeros_like(x), np.zeros_like(x)], elements


def undamped_mck(
    tb: TailBoom, n_elements: int | None = None, mounting: bool = True, sparse: bool | None = None
) -> MCK:
    """The undamped FE model; see [`tail_boom_mck`][].

    Parameters
    ----------
    tb : TailBoom
        The tail boom.
    n_elements : int, optional
        Elements over the whole length; ``None`` for ``tb.n_elements``.
    mounting : bool
        Model the mounting's finite stiffnesses as springs at the root node (infinite ones
        fix their dof); False, or a fully rigid mounting, clamps the root.
    sparse : bool, optional
        ``scipy.sparse`` matrices; ``None`` for sparse from
        [`absorber_opt.model.SPARSE_FROM_DOFS`][] dofs up.

    Returns
    -------
    MCK
        Mass (kg, kg m^2) and stiffness (N/m, N m/rad) with ``C = 0``, ``attachment_dof`` the
        hub's ``"n{hub}.uy"``, and ``meta``: ``name``, ``hub_node``, ``vertical_tip_dof``,
        ``node_x_m``, ``node_coordinates_m``, ``mounting``, ``excitation_direction``.
    """
    n_el = tb.n_elements if n_elements is None else int(n_elements)
    nodes, elements = _mesh(tb, n_el)
    x = nodes[:, 0]
    hub_node = len(x) - 1

    def nearest(pos: float) -> int:
        return int(np.argmin(np.abs(x - pos)))

    masses = [frame3d.PointMass(hub_node, tb.hub.mass, tb.hub.inertia)]
    masses += [frame3d.PointMass(nearest(a.position), a.mass, a.inertia) for a in tb.accelerometers]
    springs: list[frame3d.GroundSpring] = []
    fixed: list[str] = []
    clamped: list[int] = []
    if mounting and not all(math.isinf(k) for k in tb.mounting_stiffness):
        finite = tuple(0.0 if math.isinf(k) else k for k in tb.mounting_stiffness)
        springs.append(frame3d.GroundSpring(0, finite))
        fixed = [
            f"n0.{d}"
            for d, k in zip(frame3d.DOF_NAMES, tb.mounting_stiffness, strict=True)
            if math.isinf(k)
        ]
    else:
        clamped = [0]
    meta = {
        "name": tb.name,
        "hub_node": hub_node,
        "vertical_tip_dof": f"n{hub_node}.uz",
        "node_x_m": x.tolist(),
        "node_coordinates_m": nodes.tolist(),
        "mounting": bool(springs),
        "excitation_direction": "lateral (y): tail rotor thrust",
    }
    mck = frame3d.frame_mck(nodes, elements, masses, springs, clamped, fixed, meta, sparse)
    return dataclasses.replace(mck, attachment_dof=f"n{hub_node}.uy")


def tail_boom_mck(
    tb: TailBoom, n_elements: int | None = None, mounting: bool = True, sparse: bool | None = None
) -> MCK:
    """The damped FE model of the tail boom.

    Rayleigh damping ``C = alpha M + beta K`` is fitted to the measured damping ratios
    (zeta_1 = 0.0271 of mode 1 and zeta_3 = 0.0252 of the torsion mode) placed at
    THIS model's first lateral bending and first torsion frequencies, so that the model's
    own modes carry the measured damping.

    Parameters
    ----------
    tb
        the tail boom
    n_elements
        elements over the whole length (default ``tb.n_elements``)
    mounting
        include the flexible mounting springs (else a rigid clamp)
    sparse
        ``scipy.sparse`` matrices (default: from
        [`absorber_opt.model.SPARSE_FROM_DOFS`][] dofs up, i.e. about 170 elements)

    Returns
    -------
    MCK
        with ``rayleigh`` set, ``attachment_dof`` the hub's lateral translation (where absorbers
        attach and the thrust acts), and ``meta``: ``vertical_tip_dof``, ``hub_node``, ``node_x_m``,
        ``mounting``, ``damping_fit_hz``.
    """
    mck = undamped_mck(tb, n_elements, mounting, sparse)
    if tb.damping is None:
        return mck
    f, shapes = frame3d.natural_modes(mck, 8)
    kinds = classify_modes(mck, shapes)
    lat = next(fr for fr, k in zip(f, kinds, strict=True) if k == "lateral bending")
    tor = next((fr for fr, k in zip(f, kinds, strict=True) if k == "torsion"), None)
    zetas = tb.damping.damping_ratios
    if tor is None or len(zetas) < 2:  # no torsion mode found: mass-proportional only
        a, b = 2 * zetas[0] * 2 * np.pi * lat, 0.0
        fit = (float(lat),)
    else:
        a, b = rayleigh_fit([float(lat), float(tor)], [zetas[0], zetas[1]])
        fit = (float(lat), float(tor))
    out = mck.with_rayleigh(a, b)
    return dataclasses.replace(out, meta={**out.meta, "damping_fit_hz": fit})


# --------------------------------------------------------------------------- modes
KINDS = {
    "ux": "axial",
    "uy": "lateral bending",
    "rz": "lateral bending",
    "uz": "vertical bending",
    "ry": "vertical bending",
    "rx": "torsion",
}


def energy_fractions(
    mck: MCK, shapes: np.ndarray, energy: str = "kinetic"
) -> list[dict[str, float]]:
    """Kinetic- (or strain-) energy fractions of each mode by motion type (boom along x).

    Fraction of dof group g in mode r: ``sum_{i in g} phi_i (M phi)_i / phi^T M phi``
    (``K`` for ``energy="strain"``); lateral bending groups ``uy`` and ``rz``, vertical
    bending ``uz`` and ``ry``, torsion ``rx``, axial ``ux``. The fractions of a mode add
    up to 1.

    Parameters
    ----------
    mck : MCK
        A frame model of the boom along x (dof labels ``"n{i}.ux"`` ... ``"n{i}.rz"``).
    shapes : ndarray
        (n_dofs, n_modes) mode shapes on ``mck``'s dofs, one per column (a single
        (n_dofs,) shape is taken as one column).
    energy : {"kinetic", "strain"}
        Weigh the dofs by ``M`` (kinetic energy) or ``K`` (strain energy).

    Returns
    -------
    list of dict
        One dict per mode, ``{"axial", "lateral bending", "vertical bending", "torsion":
        fraction}`` (dimensionless, summing to 1).

    Raises
    ------
    ValueError
        An unknown ``energy``.
    """
    shapes = np.atleast_2d(np.asarray(shapes, float).T).T
    if energy not in ("kinetic", "strain"):
        raise ValueError(f"energy must be 'kinetic' or 'strain', got {energy!r}")
    Mphi = (mck.M if energy == "kinetic" else mck.K) @ shapes
    total = np.sum(shapes * Mphi, axis=0)
    groups = np.array([KINDS[lab.split(".")[-1]] for lab in mck.dofs])
    out = []
    for r in range(shapes.shape[1]):
        e = shapes[:, r] * Mphi[:, r] / total[r]
        out.append({k: float(e[groups == k].sum()) for k in dict.fromkeys(KINDS.values())})
    return out


def classify_modes(
    mck: MCK, shapes: np.ndarray, dominant: float = 0.6, energy: str = "kinetic"
) -> list[str]:
    """Name each mode by its dominant kinetic- (or strain-) energy fraction.

    Parameters
    ----------
    mck : MCK
        A frame model of the boom along x (dof labels ``"n{i}.ux"`` ... ``"n{i}.rz"``).
    shapes : ndarray
        (n_dofs, n_modes) mode shapes on ``mck``'s dofs, one per column (a single
        (n_dofs,) shape is taken as one column).
    dominant : float
        Fraction (dimensionless, 0 to 1) at or above which one motion type names the mode.
    energy : {"kinetic", "strain"}
        The energy whose fractions are compared (see [`energy_fractions`][]).

    Returns
    -------
    list of str
        Per mode, ``"lateral bending"``, ``"vertical bending"``, ``"torsion"`` or
        ``"axial"`` when that fraction reaches ``dominant``; otherwise the two largest, as
        ``"mixed: a 0.55 / b 0.40"``.
    """
    kinds = []
    for fr in energy_fractions(mck, shapes, energy):
        ranked = sorted(fr.items(), key=lambda kv: -kv[1])
        if ranked[0][1] >= dominant:
            kinds.append(ranked[0][0])
        else:
            kinds.append("mixed: " + " / ".join(f"{k} {v:.2f}" for k, v in ranked[:2]))
    return kinds


def first_of_kinds(freqs_hz: np.ndarray, kinds: list[str]) -> dict[str, float]:
    """Lowest frequency of each kind present, Hz.

    Parameters
    ----------
    freqs_hz : ndarray
        (n_modes,) natural frequencies, Hz, ascending.
    kinds : list of str
        (n_modes,) the modes' kinds ([`classify_modes`][]).

    Returns
    -------
    dict
        ``{kind: Hz}``, the first frequency of each distinct kind label (a ``"mixed: ..."``
        label is a kind of its own).
    """
    out: dict[str, float] = {}
    for f, k in zip(freqs_hz, kinds, strict=True):
        out.setdefault(k, float(f))
    return out


def hub_host_mass(mck: MCK) -> dict[str, float]:
    """1-DOF reductions of the model at the hub's lateral dof.

    Parameters
    ----------
    mck : MCK
        The tail boom's model ([`tail_boom_mck`][] or [`undamped_mck`][]), whose
        ``attachment_dof`` is the hub's lateral dof; its first lateral bending mode must be
        among the 6 lowest.

    Returns
    -------
    dict
        with ``static_stiffness_N_per_m`` = 1 / (K^-1)_hub, ``frequency_hz`` of the first lateral
        bending mode, ``mass_static_kg`` = k / w1^2 (stiffness-matched reduction), ``mass_modal_kg``
        = 1 / phi_hub^2 (mass-normalised mode, unit hub motion), ``stiffness_modal_N_per_m`` = w1^2
        * mass_modal.
    """
    i = mck.index(mck.attachment_dof)
    e = np.zeros(mck.n)
    e[i] = 1.0
    flex = modal.static_solve(mck, e)[i]
    f, shapes = frame3d.natural_modes(mck, 6)
    kinds = classify_modes(mck, shapes)
    r = kinds.index("lateral bending")
    w1 = 2 * np.pi * f[r]
    k = 1.0 / flex
    m_modal = 1.0 / shapes[i, r] ** 2
    return {
        "static_stiffness_N_per_m": float(k),
        "frequency_hz": float(f[r]),
        "mass_static_kg": float(k / w1**2),
        "mass_modal_kg": float(m_modal),
        "stiffness_modal_N_per_m": float(w1**2 * m_modal),
    }


def rigid_body_on_mounting_hz(tb: TailBoom) -> np.ndarray:
    """Frequencies (Hz) of the whole boom as ONE rigid body on the mounting springs.

    The check "point mass and inertia attached to the mounting plate": the boom's full mass and
    inertia, rigid, rotating about the root
    node on the three rotational springs (translations held, as in the mounted model).

    Parameters
    ----------
    tb : TailBoom
        The tail boom.
        Its ``mounting_stiffness`` must have finite rotational stiffnesses (N m/rad).

    Returns
    -------
    ndarray
        (3,) the three frequencies, Hz, ascending.
    """
    mck = undamped_mck(tb, mounting=True)
    x = np.asarray(mck.meta["node_x_m"])
    R = np.zeros((mck.n, 3))
    for k, xk in enumerate(x):
        # small rotation theta about the root: u = theta x r with r = (x, 0, 0)
        for col, comps in enumerate(({"rx": 1.0}, {"uz": -xk, "ry": 1.0}, {"uy": xk, "rz": 1.0})):
            for d, v in comps.items():
                lab = f"n{k}.{d}"
                if lab in mck.dofs:
                    R[mck.index(lab), col] = v
    M_rb = R.T @ (mck.M @ R)
    K_rb = np.diag([tb.mounting_stiffness[3], tb.mounting_stiffness[4], tb.mounting_stiffness[5]])
    w2 = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(M_rb, K_rb))))
    return np.sqrt(w2) / (2 * np.pi)


def modes_report(
    tb: TailBoom, count: int = 6, reference: dict | None = None, n_elements: int | None = None
) -> dict:
    """What ``absorber-opt modes <tail boom model> --json`` prints.

    Parameters
    ----------
    tb : TailBoom
        The tail boom.
    count : int
        Number of lowest modes listed.
    reference : dict, optional
        The model file's ``[reference]`` table
        ([`absorber_opt.structures.load_reference`][]); its correlation rules are applied.
    n_elements : int, optional
        Elements of the boom for the listed modes; ``None`` for the model file's.

    Returns
    -------
    dict
        ``{"model", "n_elements", "modes": [{"frequency_hz", "kind", "energy_fractions"}],
        "reference"?, "correlation"?}`` of the model on its mounting (undamped,
        frequencies in Hz); the correlation is [`correlate`][] of the reference's rules, on
        the model file's mesh.
    """
    mck = undamped_mck(tb, n_elements)
    f, shapes = frame3d.natural_modes(mck, count)
    kinds = classify_modes(mck, shapes)
    fracs = energy_fractions(mck, shapes)
    modes = [
        {
            "frequency_hz": float(fr),
            "kind": k,
            "energy_fractions": {a: round(v, 4) for a, v in e.items()},
        }
        for fr, k, e in zip(f, kinds, fracs, strict=True)
    ]
    out = {
        "model": tb.name,
        "n_elements": tb.n_elements if n_elements is None else n_elements,
        "modes": modes,
    }
    if reference:
        out["reference"] = reference
        if reference.get("correlation"):
            out["correlation"] = correlate(tb, reference["correlation"])
    return out


def correlate(tb: TailBoom, rules: list[dict], n_elements: int | None = None) -> dict:
    """Correlation rules applied to the mounted model's first mode of each kind.

    ``rules`` as in [`absorber_opt.structures.reference.reference_correlation`][]; the
    first lateral, vertical and torsion modes are found among the 8 lowest.

    Parameters
    ----------
    tb : TailBoom
        The tail boom.
    rules : list of dict
        ``[{"label", "rtol", "frequencies_hz": {kind: Hz}}]``, a model file's
        ``[[reference.correlation]]`` tables.
    n_elements : int, optional
        Elements of the boom; ``None`` for ``tb.n_elements``.

    Returns
    -------
    dict
        ``{"passed": bool, "checks": [...]}`` of
        [`reference_correlation`][absorber_opt.structures.reference.reference_correlation].
    """
    from absorber_opt.structures.reference import reference_correlation

    mck = undamped_mck(tb, n_elements, mounting=True)
    f, shapes = frame3d.natural_modes(mck, 8)
    return reference_correlation(first_of_kinds(f, classify_modes(mck, shapes)), rules)


# --------------------------------------------------------------------------- loading
def _box(t: Table, prefix: str, stringer: float, longeron: float) -> BoxSection:
    def size(key: str, quantity: str) -> float:
        return limits.check_table(t, key, t.number(key, positive=True), quantity)

    return BoxSection(
        width=size(f"{prefix}_width", "section_size"),
        height=size(f"{prefix}_height", "section_size"),
        thickness=size(f"{prefix}_thickness", "wall_thickness"),
        stringer_area=stringer,
        longeron_area=longeron,
    )


def _mass(t: Table, name: str, position: float | None = None) -> ConcentratedMass:
    pos = t.number("position", nonnegative=True) if position is None else position
    inertia = t.numbers("inertia", [0.0, 0.0, 0.0], nonnegative=True, length=3)
    for v in inertia:
        limits.check_table(t, "inertia", v, "point_inertia")
    mass = limits.check_table(t, "mass", t.number("mass", positive=True), "point_mass")
    m = ConcentratedMass(t.string("name", name), pos, mass, tuple(inertia))
    t.done()
    return m


def _segment(s: Table, index: int) -> BoxSegment:
    """One ``[[tail_boom.segments]]`` table (the ``index``-th) as a checked segment."""
    stringer_root = s.number("root_stringer_area", 0.0, nonnegative=True)
    stringer_tip = s.number("tip_stringer_area", stringer_root, nonnegative=True)
    longeron_root = s.number("root_longeron_area", 0.0, nonnegative=True)
    longeron_tip = s.number("tip_longeron_area", longeron_root, nonnegative=True)
    for key, v in (
        ("root_stringer_area", stringer_root),
        ("tip_stringer_area", stringer_tip),
        ("root_longeron_area", longeron_root),
        ("tip_longeron_area", longeron_tip),
    ):
        limits.check_table(s, key, v, "stiffener_area")
    seg = BoxSegment(
        name=s.string("name", f"segment {index}"),
        length=limits.check_table(s, "length", s.number("length", positive=True), "length"),
        root=_box(s, "root", stringer_root, longeron_root),
        tip=_box(s, "tip", stringer_tip, longeron_tip),
        mass_factor=s.number("mass_factor", 1.0, min=1.0),
    )
    s.done()
    return seg


def load_tail_boom(root: Table, name: str = "tail_boom") -> TailBoom:
    """Build a [`TailBoom`][] from a model file's ``[tail_boom]`` tables.

    Tables: ``[tail_boom]`` (material, mesh), ``[[tail_boom.segments]]``, ``[tail_boom.hub]``,
    ``[[tail_boom.accelerometers]]``, ``[tail_boom.mounting]``, ``[tail_boom.damping]``.

    Parameters
    ----------
    root : Table
        The model file's top-level table; values in SI units (Pa, kg/m^3, m, m^2, kg,
        kg m^2, N/m, N m/rad).
    name : str
        Label of the boom in reports (the model file's stem).

    Returns
    -------
    TailBoom
        The boom, with the hub at the end of the last segment.

    Raises
    ------
    InputError
        One line naming the file and the key for a missing, malformed or implausible value
        (an accelerometer beyond the boom's length among them).
    """
    t = root.table("tail_boom")
    E = limits.check_table(
        t, "youngs_modulus", t.number("youngs_modulus", positive=True), "youngs_modulus"
    )
    nu = t.number("poisson_ratio", min=-0.99, max=0.5)
    rho = limits.check_table(t, "density", t.number("density", positive=True), "density")
    timo = t.boolean("timoshenko", True)
    n_el = t.integer("n_elements", 24, min=1, max=int(limits.RANGES["n_elements"].high))
    segments = [_segment(s, i) for i, s in enumerate(t.tables("segments"))]
    length = sum(s.length for s in segments)
    hub_t = t.table("hub")
    hub = _mass(hub_t, "hub", position=length)
    accels = []
    for a in t.tables("accelerometers", []):
        m = _mass(a, f"accelerometer {len(accels)}")
        if m.position > length:
            raise a.fail("position", f"must be <= the boom length {length:g} m, got {m.position:g}")
        accels.append(m)
    mounting = (math.inf,) * 6
    if t.has("mounting"):
        mt = t.table("mounting")
        # omitted translational stiffness: rigid in translation (TOML floats must be finite)
        trans = mt.numbers("translational_stiffness", [math.inf] * 3, positive=True, length=3)
        rot = mt.numbers("rotational_stiffness", positive=True, length=3)
        for key, values in (("translational_stiffness", trans), ("rotational_stiffness", rot)):
            for v in values:
                limits.check_table(mt, key, v, "mounting_stiffness")
        mt.done()
        mounting = tuple(trans) + tuple(rot)
    damping = None
    if t.has("damping"):
        d = t.table("damping")
        freqs = d.numbers("measured_frequencies_hz", positive=True)
        zetas = d.numbers("damping_ratios", positive=True, max=1.0, length=len(freqs))
        d.done()
        limits.check_rayleigh(freqs[:2], zetas[:2], f"{d.file}: {d.key('damping_ratios')}")
        damping = MeasuredDamping(tuple(freqs), tuple(zetas))
    t.done()
    return TailBoom(
        segments=tuple(segments),
        hub=hub,
        accelerometers=tuple(accels),
        youngs_modulus=E,
        poisson_ratio=nu,
        density=rho,
        mounting_stiffness=mounting,
        timoshenko=timo,
        n_elements=n_el,
        damping=damping,
        name=name,
    )
