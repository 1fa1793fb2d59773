"""Design studies on a modal host: absorbers, loads and outputs anywhere on the structure.

A study whose ``[host]`` says ``kind = "modal"`` is read here (the other keys as in
[`absorber_opt.design.study`][])::

    [host]
    kind = "modal"
    model = "tail_boom"           # path or shipped model name
    modes = 30                    # retained modes (or band_hz = [0.0, 400.0], Hz)
    residual = true               # static flexibility of the truncated modes (default true)
    reference = "n24.uy"          # dof of the mass ratios (default: the model's attachment dof)
    reference_mass = "modal"      # "modal" (1/phi^2 at reference, its lowest mode) or kg
    # method = "lumped"; segments = 10   # beam models, as for the 1-DOF host

    [excitation]                  # optional: rpm for load cases given by orders
    rpm = 1200.0
    # orders = [1, 2]; amplitudes_N = [1.0, 0.5]   # as in a 1-DOF study, instead of
    #   [[load_cases]]: a unit force at the reference dof at n rpm / 60 (rpm default: the
    #   middle of speed_range_rpm), each order weighted by [objective] weights, else its
    #   amplitude (drive only; default 1); hinf's speed_range_rpm takes these orders.
    #   Without [[load_cases]] or orders, a hinf or h2 objective has a unit force at the
    #   reference dof.

    [objective]
    kind = "drive"                # "drive" | "hinf" (max) | "h2" (sum): every load case
    band_hz = [10.0, 80.0]        # hinf, h2: [lo, hi] or a list of them, OR
    # speed_range_rpm = [1140.0, 1260.0]; orders = [1, 2]   # the bands n rpm / 60
    output = "displacement"       # or "velocity", "acceleration" at every [[outputs]] dof,
    #   "stroke" (each [[outputs]] names an absorber: absorber = 0, its index in [[absorbers]])
    #   or "force" through a mount to ground at each [[outputs]] dof, with its
    #   mount_stiffness_N_m = 2.0e5 and mount_damping_N_s_m = 20.0 (here)
    # kind = "chatter"; band_hz = [lo, hi]; grid = 60    # one output, the tool point, and
    #   each load case one force there: max of -Re(x/F) k_ref over the band
    # kind = "psd_h2"; spectrum = "kanai_tajimi"; f_g_hz = 20.0; zeta_g = 0.3; level = 1.0
    #   band_hz = [lo, hi] (needed: kanai_tajimi, rotor_harmonics; optional for a table)
    #   spectrum = "rotor_harmonics" (frequencies_hz, spread_hz, levels), "band_white"
    #   (band_hz), "table" (file = CSV of frequency_hz, psd): keys as the 1-DOF study's

    [[absorbers]]
    at = "n24.uy"                 # dof label (default the reference dof); several may share one
    mass_ratio = [0.2, 0.25]      # relative to the reference mass
    damping_ratio = [0.005, 0.5]
    tuning_hz = [15.0, 25.0]
    # at = ["n20.uy", "n24.uy", "n28.uy"]; count = 2   # placement: design solves every
    # choice of 2 of these dofs (one such table per study) and keeps the best
    # device = "tmdi"; inertance_ratio = [0.0, 0.3]; inerter_to = "n20.uy"   # an inerter
    # from the absorber mass to another dof (without inerter_to: to ground)

    [[load_cases]]                # EITHER forces given as numbers ...
    name = "hub"                  # optional
    forces = [{dof = "n24.uy", amplitude_N = 1.0, phase_deg = 0.0}]
    frequencies_hz = [20.0, 40.0] # or orders = [1, 2] with [excitation] rpm
    weights = [1.0, 1.0]          # optional
    [[load_cases]]                # ... OR the rotor model's hub-load harmonics
    rotor = "helicopter"          # helicopter model (path or shipped name)
    speeds_m_s = [0.0, 30.0]      # each speed (and order) is one load case
    orders = [2]                  # default [1, blades]; frequency n rpm_tail / 60
    lateral_dof = "n24.uy"        # hub Z-force (thrust direction); default the reference
    vertical_dof = "n24.uz"       # hub side force (optional)
    [[load_cases]]                # ... OR base excitation (an FE model, or modes with MEFFMASS)
    base_acceleration_m_s2 = 1.0  # the support's acceleration amplitude, m/s^2
    phase_deg = 0.0               # optional
    direction = "uy"              # the dof component it moves in ("w" for beam dofs w10)
    motion = "absolute"           # optional: outputs "relative" (default) to the support
    frequencies_hz = [20.0, 40.0] # or orders; weights as above

    [[outputs]]                   # default: the reference dof, weight 1
    dof = "n24.uy"
    weight = 1.0

    [constraints]                 # optional
    stroke_m = 0.002              # every absorber, every load case's frequencies
    total_mass_kg = 1.2

    [solver]
    methods = ["ipopt", "penalty"]

    [check]                       # optional: the full-model check's band (Hz) and grid
    band_hz = [5.0, 80.0]
    points = 200

    [reference]                   # optional: a published design, evaluated as given
    label = "thesis"              # one [[reference.absorbers]] per [[absorbers]] table (TMDs)
    [[reference.absorbers]]
    mass_kg = 0.2248
    stiffness_N_per_m = 3549.9
    damping_Ns_per_m = 0.2825

So a 1-DOF study runs on a modal host once its ``[host]`` is made modal: its
``[excitation]``, ``[[absorbers]]`` and ``[reference]`` keep their meaning (the mass ratios
then refer to the reference mass, by default the modal mass of the lowest mode at the
reference dof, not the 1-DOF reduction's mass).

Hub frame of the rotor model: x downstream (along the boom, rearward), z the tail-rotor
thrust (the boom's lateral +y), y = z x x (the boom's -z, downward). The rotor's hub
forces per order are the complex Fourier coefficients of one revolution, so the lateral
and vertical forces keep their phase. Rotor load cases are weighted by their largest force
relative to the largest of all rotor cases, so the objective ranks the speeds physically.
Base excitation moves every support together; its load is normalised by ``m_ref |a_g|``
(so the absolute acceleration is the transmissibility ``|a / a_g|`` times ``(w/w_1)^2``
scaling as for forces; [`absorber_opt.design.modal_host`][] derives it).

[`full_model_check`][] re-evaluates a design by a direct solve of the full structure
with the absorbers as extra dofs (sparse beyond a few hundred dofs) and states how far the
modal prediction is from it, with and without residual flexibility.
"""

from __future__ import annotations

import cmath
import math
import os
import time
from dataclasses import dataclass, field, replace

import numpy as np

from absorber_opt.absorber import Absorber
from absorber_opt.design.modal_host import ModalHost, coupled_response, modal_host, modes_host
from absorber_opt.design.modal_problem import LoadCase, ModalDesignProblem, on_undamped_mode
from absorber_opt.design.problem import ABSORBER_PARAMETERS
from absorber_opt.design.result import Solution
from absorber_opt.design.study import (
    _objective_kind_and_speed_range,
    device_keys,
    outside_bounds,
)
from absorber_opt.design.study import _reference as study_reference
from absorber_opt.io import limits
from absorber_opt.io.files import Table
from absorber_opt.modal_model import ModalModel
from absorber_opt.model import MCK

TWO_PI = 2.0 * math.pi
#: largest relative difference between the modal prediction and the full model over the
#: design's band that a design may show and still be reported as a success ([check])
CHECK_TOLERANCE = 1e-2
HUB_LATERAL, HUB_VERTICAL = 2, 1  # hub-frame components: Z-force, side force
VERTICAL_SIGN = -1.0  # hub y = z x x is the boom's -z


@dataclass
class ModalStudy:
    """A parsed modal study; [`problem`][] builds a fresh
    [`ModalDesignProblem`][].

    [`load_modal_study`][] builds one from a study file (see the module docstring).

    Parameters
    ----------
    name : str
        The study's name (its file's stem).
    title : str
        ``[meta] title``, else the name.
    structure : MCK or ModalModel
        The whole structure: an FE model's matrices, or imported or identified modes; the
        full-model check solves it.
    host : ModalHost
        The retained modes at every point the study names (attachments, candidates,
        forces, outputs).
    host_info : dict
        Where the host came from: ``model`` (path), ``reduction``, ``dof`` (the reference),
        ``reference_mass_kg`` (kg), ``residual`` (bool), ``retained_modes``; for imported
        modes also ``imported`` and ``residual_from``.
    specs : tuple of dict
        One [`ModalDesignProblem.add_absorber`][] keyword dict per absorber: ``at`` (dof
        label), ``mass_ratio`` (-), ``damping_ratio`` (-), ``tuning_hz`` (Hz), each a
        number (fixed) or a ``(low, high)`` range, and any device keys.
    load_cases : tuple of LoadCase
        The harmonic load cases (forces N, frequencies Hz).
    outputs : dict of str to float
        Output dof label to its weight (-); default the reference dof, weight 1.
    kind : str
        The objective: ``"drive"``, ``"hinf"``, ``"h2"``, ``"chatter"`` or ``"psd_h2"``.
    bands_hz : tuple of (float, float)
        The ``hinf`` and ``h2`` bands, Hz, merged (overlaps counted once); empty for
        ``drive``.
    stroke_m : float or None
        Every absorber's stroke limit at every load case's frequencies, m; None: none.
    total_mass_kg : float or None
        The limit on the total added mass, kg; None: none.
    methods : tuple of str
        The solvers to run, in order.
    check_band_hz : (float, float)
        The full-model check's band, Hz: ``[check] band_hz``, else the objective's bands'
        span, else 0.5 to 1.5 times the load cases' lowest and highest frequencies.
    check_points : int, optional
        Frequencies of the full-model check's grid over ``check_band_hz`` (default 200).
    source : str, optional
        The study file's path (default empty).
    host_options : dict, optional
        The [`build_host`][] options the host was built with (``n_modes`` or ``band_hz``
        (Hz), ``reference``, ``reference_mass`` (kg), ``residual``), to rebuild it at other
        points or without residual flexibility. Default empty.
    check_tolerance : float, optional
        The largest relative difference (-) between the modal prediction and the full
        model for which a design stays a success (default ``CHECK_TOLERANCE``, 1e-2).
    warnings : tuple of str, optional
        One-line warnings found while reading (default none).
    solver_options : dict, optional
        Method to its keyword arguments: the study's ``[solver.<method>]`` tables, read
        and checked as a 1-DOF study's are (default empty).
    reference_absorbers : tuple of Absorber, optional
        A published design to evaluate beside the optima (``[reference]``, as in a 1-DOF
        study), one absorber per ``[[absorbers]]`` table and at its dof; default None.
    reference_label : str, optional
        How the outputs name the reference design (default ``"reference"``).
    placement : dict or None, optional
        The absorbers still to be placed: ``spec`` (as in ``specs``, without ``at``),
        ``candidates`` (tuple of dof labels) and ``count``; else None (default). ``design``
        places them ([`place`][absorber_opt.design.placement.place]) before the study is
        solved.
    output_quantity : str, optional
        What the objective measures (``[objective] output``): ``"displacement"``
        (default), ``"velocity"`` or ``"acceleration"`` at every output point,
        ``"stroke"`` of every output absorber (``outputs`` keyed by absorber index) or
        ``"force"`` through the ``mount`` at every output point.
    mount : (float, float) or None, optional
        The force output's mount: stiffness (N/m) and damping (N s/m); else None.
    objective_object : object, optional
        The ``chatter`` or ``psd_h2`` objective (its band, grid or spectrum), which
        [`problem`][] minimises instead of ``kind`` by name; default None.
    """

    name: str
    title: str
    structure: MCK | ModalModel
    host: ModalHost
    host_info: dict
    specs: tuple[dict, ...]
    load_cases: tuple[LoadCase, ...]
    outputs: dict
    kind: str
    bands_hz: tuple[tuple[float, float], ...]
    stroke_m: float | None
    total_mass_kg: float | None
    methods: tuple[str, ...]
    check_band_hz: tuple[float, float]
    check_points: int = 200
    source: str = ""
    host_options: dict = field(default_factory=dict)
    check_tolerance: float = CHECK_TOLERANCE
    warnings: tuple[str, ...] = ()
    solver_options: dict = field(default_factory=dict)
    reference_absorbers: tuple[Absorber, ...] | None = None
    reference_label: str = "reference"
    placement: dict | None = None
    output_quantity: str = "displacement"
    objective_object: object = None
    mount: tuple[float, float] | None = None

    @property
    def mck(self) -> MCK | ModalModel:
        """The structure (an FE model's ``MCK``; imported modes for an imported model)."""
        return self.structure

    @property
    def objective(self):
        """The study's objective object (``drive`` over the load cases' frequencies,
        ``hinf`` or ``h2`` over the bands), as its problem optimises it."""
        prob = self.problem()
        prob.check()
        return prob.objective

    def problem(self, host: ModalHost | None = None) -> ModalDesignProblem:
        """A fresh problem of the study: its absorbers, load cases, outputs, objective and
        constraints.

        Parameters
        ----------
        host : ModalHost, optional
            The host to pose it on (default the study's; the full-model check passes the
            host without residual flexibility).

        Returns
        -------
        ModalDesignProblem
            The problem, ready to solve.

        Raises
        ------
        InputError
            If the study still has absorbers to place (``at`` a list of candidates).
        """
        if self.placement is not None:  # not silently without the absorbers to place
            from absorber_opt.errors import InputError

            raise InputError(
                f"{self.source or self.name}: absorbers.at lists candidates: only the design "
                "command places absorbers (or absorber_opt.design.placement.place)"
            )
        prob = ModalDesignProblem(self.host if host is None else host)
        for spec in self.specs:
            prob.add_absorber(**spec)
        for c in self.load_cases:
            if c.base_m_s2 is not None:
                prob.add_base_case(
                    c.base_m_s2, c.direction, c.frequencies_hz, c.motion, c.weights, c.name
                )
            else:
                prob.add_load_case(c.forces, c.frequencies_hz, c.weights, c.name)
        prob.set_outputs(self.outputs, self.output_quantity, mount=self.mount)
        prob.minimize(self.objective_object or self.kind, self.bands_hz)
        prob.subject_to(stroke_m=self.stroke_m, total_mass_kg=self.total_mass_kg)
        return prob

    def solve(self, method: str) -> Solution:
        """Solve a fresh [`problem`][] by one method, and check the design on the full
        model ([`checked`][absorber_opt.design.modal_study.ModalStudy.checked]).

        Parameters
        ----------
        method : str
            A registered solver's name, e.g. ``"ipopt"`` or ``"penalty"``.

        Returns
        -------
        Solution
            That method's design (``success`` false if it failed, or if its full-model
            check did); ``extra["full_model_check"]``: the check of a solved design.
        """
        return self.checked(self.problem().solve(method, **self.solver_options.get(method, {})))

    def checked(self, sol: Solution) -> Solution:
        """A solved design with its [`full_model_check`][] (in ``extra``); failed, with the
        reason, if the modal prediction differs from the full model by more than
        ``check_tolerance``. Every route to a modal design (design, sweep, Pareto fronts,
        robustness) passes through here.

        Parameters
        ----------
        sol : Solution
            A solution of this study's problem; returned as it is if it failed.

        Returns
        -------
        Solution
            The solution, checked.
        """
        if not sol.success:
            return sol
        c, why = self.verdict(sol.absorbers)
        extra = {**sol.extra, "full_model_check": c}
        if why is None:
            return replace(sol, extra=extra)
        return replace(sol, success=False, status=why, extra=extra)

    def verdict(self, absorbers) -> tuple[dict, str | None]:
        """A design's [`full_model_check`][] and, if it fails, why (else None).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, at the study's attachment points.

        Returns
        -------
        check : dict
            The full-model check.
        reason : str or None
            ``"full-model check failed: ..."`` when the modal prediction differs by more
            than ``check_tolerance``; None when it holds.
        """
        c = full_model_check(self, absorbers)
        if c["max_rel_diff"] <= self.check_tolerance:
            return c, None
        return c, (
            f"full-model check failed: the modal prediction differs by {c['max_rel_diff']:.3g} "
            f"(> {self.check_tolerance:g}, [check] tolerance) over "
            f"{c['band_hz'][0]:g}-{c['band_hz'][1]:g} Hz"
        )

    def host_without_residual(self) -> ModalHost:
        """The study's host at the same points, without residual flexibility.

        Returns
        -------
        ModalHost
            The same retained modes with a zero residual, for the full-model check's
            comparison.
        """
        return build_host(self.structure, self.host.points, self.host_options | {"residual": False})

    def run(self) -> tuple[dict, dict[str, Solution]]:
        """The ``design --json`` result (today's schema plus ``at``, ``host.modes``,
        ``load_cases`` and ``full_model_check``) and the solutions by method.

        Every method of the study is solved; a successful design whose full-model check
        differs by more than ``check_tolerance`` is marked failed, with the reason.

        Returns
        -------
        result : dict
            The JSON-ready result: study, title, objective kind, host (with its retained
            modes, Hz), solutions by method (each absorber with its ``at``), load cases,
            outputs, ``best`` (the best successful method, or None) and the best design's
            ``full_model_check`` (with none, the first checked one's: a failed check is
            shown too; each solution also carries its own).
        solutions : dict of str to Solution
            The solutions by method, after the check.
        """
        from absorber_opt.design.study import best_method, host_dict

        solutions = {m: self.solve(m) for m in self.methods}
        checks = {
            m: s.extra["full_model_check"]
            for m, s in solutions.items()
            if s.extra.get("full_model_check")
        }
        sols = {}
        for m, s in solutions.items():
            d = s.as_dict()
            for a, sp in zip(d["absorbers"], self.specs, strict=True):
                a["at"] = sp["at"]
                if sp.get("inerter_to") is not None:
                    a["inerter_to"] = sp["inerter_to"]
            sols[m] = d
        host = host_dict(self.host.as_host(), self.host_info)
        host["modes"] = [float(f) for f in self.host.frequencies_hz]
        out = {
            "study": self.name,
            "title": self.title,
            "objective_kind": getattr(self.objective_object, "kind", self.kind),  # as solved
            "host": host,
            "solutions": sols,
            "load_cases": [load_case_dict(c) for c in self.load_cases],
            "outputs": dict(self.outputs),
            "output_quantity": self.output_quantity,
        }
        if self.output_quantity != "displacement":
            out["objective_measures"] = _measures(self.output_quantity)
        if self.mount is not None:
            out["mount"] = {"stiffness_N_m": self.mount[0], "damping_N_s_m": self.mount[1]}
        if self.reference_absorbers is not None:
            out["reference"] = self._reference_dict()
        out["best"] = best_method(solutions)
        shown = out["best"] or next(iter(checks), None)  # a failed check is shown too
        if shown is not None:
            out["full_model_check"] = checks[shown]
        return out, solutions

    def _reference_dict(self) -> dict:
        """The reference design as the design JSON gives it: label, absorbers (each with
        its ``at``), objective on this problem, and where it leaves the study's bounds."""
        ref, m_ref = self.reference_absorbers or (), self.host.reference_mass
        absorbers = [
            a.as_dict(m_ref) | {"at": sp["at"]} for a, sp in zip(ref, self.specs, strict=True)
        ]
        return {
            "label": self.reference_label,
            "absorbers": absorbers,
            "objective": self.problem().evaluate(ref),
            "outside_bounds": outside_bounds(ref, self.specs, m_ref),
        }


def _measures(quantity: str) -> str:
    """What a study's objective number measures, for the design JSON."""
    if quantity == "stroke":
        return "dimensionless stroke |s| k_host / F of the weighted output absorbers"
    if quantity == "force":
        return "|F_t| / |F|: the force (k + i w c) x through the mount at the weighted outputs"
    n = {"velocity": 1, "acceleration": 2}[quantity]
    return (
        f"dimensionless {quantity} (w/w_1)^{n} |X| k_host / F at the weighted outputs, "
        "w_1 the host's first mode"
    )


def load_case_dict(c: LoadCase) -> dict:
    """A load case as JSON-ready data, with forces as amplitude and phase.

    Parameters
    ----------
    c : LoadCase
        The load case.

    Returns
    -------
    dict
        ``name``, ``forces`` (a list of ``{dof, amplitude_N, phase_deg}``; N and degrees),
        ``frequencies_hz`` (Hz) and ``weights`` (-); base excitation gives no forces but
        ``base_acceleration_m_s2`` (m/s^2), ``phase_deg``, ``direction`` and ``motion``.
    """
    if c.base_m_s2 is not None:
        return {
            "name": c.name,
            "forces": [],
            "base_acceleration_m_s2": abs(c.base_m_s2),
            "phase_deg": math.degrees(cmath.phase(c.base_m_s2)),
            "direction": c.direction,
            "motion": c.motion,
            "frequencies_hz": list(c.frequencies_hz),
            "weights": list(c.weights),
        }
    return {
        "name": c.name,
        "forces": [
            {"dof": p, "amplitude_N": abs(v), "phase_deg": math.degrees(cmath.phase(v))}
            for p, v in c.forces.items()
        ],
        "frequencies_hz": list(c.frequencies_hz),
        "weights": list(c.weights),
    }


# --------------------------------------------------------------------------- full model
def full_model_response(
    structure: MCK | ModalModel,
    absorbers,
    at,
    forces: dict,
    frequency_hz,
    outputs,
    support: tuple[str, complex] | None = None,
    absolute: bool = False,
    to=None,
):
    """Outputs (n_out, n_f) and strokes (n_abs, n_f), complex m, of the whole structure.

    An FE model (``MCK``): a direct solve with each absorber as its own dof (sparse LU
    beyond 400 dofs). Imported or identified modes: modal superposition of every flexible
    mode the model holds, the absorbers coupled exactly at their points.

    Parameters
    ----------
    structure : MCK or ModalModel
        The whole structure: an FE model's matrices, or imported or identified modes.
    absorbers : sequence of Absorber
        The design.
    at : sequence of str
        Each absorber's attachment dof label.
    forces : dict of str to complex
        Dof label to complex harmonic force amplitude, N.
    frequency_hz : float or array_like
        Frequencies, Hz: a number or shape ``(n_f,)``.
    outputs : sequence of str
        The dof labels whose displacements are returned.
    support : (str, complex), optional
        Base excitation: its direction and support acceleration ``a_g`` (m/s^2); the base's
        pseudo-force in ``forces`` is then left out (the structure's ``-M r a_g``, or for
        imported modes ``-Gamma a_g`` from their file, and each absorber's ``-m_j a_g`` load
        it).
    absolute : bool, optional
        Under base excitation, absolute displacements (default: relative to the support).
    to : sequence of str or None, optional
        Per absorber None or the dof its TMDI's inerter goes to (instead of ground);
        default None.

    Returns
    -------
    outputs : numpy.ndarray
        Complex displacements at ``outputs``, m, shape ``(n_out, n_f)``.
    strokes : numpy.ndarray
        Complex absorber displacements relative to their attachments, m, shape
        ``(n_abs, n_f)``.

    Raises
    ------
    ValueError
        Base excitation of imported modes whose file gives no participation factors.
    """
    if support is not None:
        from absorber_opt.design.modal_host import BASE_PREFIX, support_motion

        if not structure.has_matrices:
            return _modes_base_response(
                structure, absorbers, at, frequency_hz, outputs, support, absolute, to
            )
        forces = {d: v for d, v in forces.items() if not d.startswith(BASE_PREFIX)}
        x, st = _direct_response(structure, absorbers, at, forces, frequency_hz, outputs, support)
        if absolute:
            x = x + support_motion(*support, frequency_hz, list(outputs))
        return x, st
    if not structure.has_matrices:
        pts = list(dict.fromkeys([*at, *(t for t in to or () if t), *forces, *outputs]))
        every = modes_host(structure, pts, residual=False)
        return coupled_response(every, frequency_hz, absorbers, at, forces, list(outputs), to=to)
    return _direct_response(structure, absorbers, at, forces, frequency_hz, outputs, None, to)


def _modes_base_response(
    model: ModalModel, absorbers, at, frequency_hz, outputs, support, absolute, to
):
    """Base excitation of imported modes by superposition of every flexible mode the file
    holds, the load ``-Gamma a_g`` from its participation factors."""
    from absorber_opt.design.modal_host import base_load

    pts = list(dict.fromkeys([*at, *(t for t in to or () if t), *outputs]))
    # any reference and mass: the base's pseudo-force -m a_g on the row Gamma / m is the
    # same load (a model without attachment_dof has a study's [host] reference, not this)
    every = modes_host(
        model, pts, reference=pts[0], reference_mass=1.0, residual=False, base=(support[0],)
    )
    load = base_load(every, *support)
    return coupled_response(
        every, frequency_hz, absorbers, at, load, list(outputs), support, absolute, to
    )


def _direct_response(
    mck: MCK, absorbers, at, forces: dict, frequency_hz, outputs, support=None, to=None
):
    """[`full_model_response`][] of an FE model, by direct solves (in coordinates relative
    to the support under base excitation); a TMDI's inerter to a dof of ``to`` is a
    two-terminal mass between the absorber's dof and that one."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from absorber_opt.devices import LINKS

    n, p = mck.n, len(absorbers)
    q = [mck.index(a) for a in at]
    rows, cols = np.arange(n, n + p), np.array(q)

    def augment(A, values, mass=False):
        A = sp.lil_matrix(sp.block_diag([sp.csr_matrix(A), sp.csr_matrix((p, p))]))
        for j, v in enumerate(values):
            i = n + j
            A[i, i] += v
            if not mass:
                A[q[j], q[j]] += v
                A[i, q[j]] -= v
                A[q[j], i] -= v
        return A.tocsc()

    to = to or [None] * p
    own = [a.dynamic_mass if t is None else a.mass for a, t in zip(absorbers, to, strict=True)]
    M = sp.lil_matrix(augment(mck.M, own, mass=True))  # grounded tmdi: m + b
    for j, t in enumerate(to):
        if t is not None:  # b (y - x_t): the inerter between the absorber and dof t
            i, d, b = n + j, mck.index(t), absorbers[j].inertance
            M[i, i], M[d, d] = M[i, i] + b, M[d, d] + b
            M[i, d], M[d, i] = M[i, d] - b, M[d, i] - b
    M = M.tocsc()
    C = augment(mck.C, [a.damping for a in absorbers])
    K = augment(mck.K, [a.stiffness for a in absorbers])
    F = np.zeros(n + p, complex)
    for d, v in forces.items():
        F[mck.index(d)] += v
    if support is not None:
        F += _base_forces(mck, absorbers, q, *support)
    o = [mck.index(d) for d in outputs]
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    xo, st = np.empty((len(o), len(f)), complex), np.empty((p, len(f)), complex)
    linked = [j for j, a in enumerate(absorbers) if a.device in LINKS]
    for k, fk in enumerate(f):
        w = TWO_PI * fk
        D = K - w * w * M + 1j * w * C
        if linked:  # a linked device's Y(w) in place of its k + i c w
            D = sp.lil_matrix(D)
            for j in linked:
                a, i = absorbers[j], n + j
                dy = complex(a.link(w)) - (a.stiffness + 1j * w * a.damping)
                D[i, i] += dy
                D[q[j], q[j]] += dy
                D[i, q[j]] -= dy
                D[q[j], i] -= dy
            D = D.tocsc()
        x = spla.spsolve(D, F) if n + p > 400 else np.linalg.solve(D.toarray(), F)
        xo[:, k], st[:, k] = x[o], x[rows] - x[cols]
    return xo, st


def _base_forces(mck: MCK, absorbers, q, direction: str, a_g: complex) -> np.ndarray:
    """The loads of a support acceleration ``a_g`` (m/s^2) in relative coordinates, N:
    ``-M r a_g`` on the structure, ``-m_j r_q a_g`` on each absorber (its own mass)."""
    from absorber_opt.design.modal_host import influence

    r = influence(mck.dofs, direction)
    own = [-a.mass * r[qj] * a_g for a, qj in zip(absorbers, q, strict=True)]
    return np.concatenate([-np.asarray(mck.M @ r, float) * a_g, np.asarray(own, complex)])


def _full_model_kind(structure: MCK | ModalModel) -> str:
    if not structure.has_matrices:
        return f"modal superposition of the file's {structure.flexible().n_modes} flexible modes"
    return "direct solve"


def full_model_check(study: ModalStudy, absorbers) -> dict:
    """The modal prediction of a design against the direct full-model solve.

    Relative difference at each frequency: ``max_o |x_modal - x_full| / max_o |x_full|``
    over the outputs; reported at the load cases' (drive) frequencies and over
    ``study.check_band_hz``, with and without residual flexibility.

    Parameters
    ----------
    study : ModalStudy
        The study: its host, structure, load cases, outputs and check band (Hz) and points.
    absorbers : sequence of Absorber
        The design, at the study's attachment points.

    Returns
    -------
    dict
        ``max_rel_diff`` (-, with residual flexibility, over the drive frequencies and the
        band) and ``max_rel_diff_without_residual``; ``with_residual`` and
        ``without_residual`` (each ``{drive, band}``); ``band_hz``, ``band_points``,
        ``not_compared_hz`` (frequencies, Hz, where neither response is finite: an
        undamped mode's own), ``model_dofs``, ``full_model`` (how the full model was
        solved) and ``wall_time_s`` (s).
    """
    t0 = time.perf_counter()
    band = np.linspace(*study.check_band_hz, study.check_points)
    grids = [
        (c, which, f)
        for c in study.load_cases
        for which, f in (("drive", c.frequencies_hz), ("band", band))
    ]
    with np.errstate(invalid="ignore", divide="ignore"):  # an undamped mode: said below
        full = [_full_response(study, absorbers, c, f) for c, _, f in grids]  # one each
    hosts = {"residual": study.host, "no_residual": study.host_without_residual()}
    res: dict = {}
    skipped: set[float] = set()
    for label, host in hosts.items():
        err = {"drive": 0.0, "band": 0.0}
        prob = study.problem(host)
        for (c, which, f), (x_f, s_f) in zip(grids, full, strict=True):
            with np.errstate(invalid="ignore", divide="ignore"):
                x_m, s_m = prob.response(absorbers, f, c)
            if study.output_quantity == "stroke":  # then the measured strokes are compared
                x_m, x_f = s_m[list(study.outputs)], s_f[list(study.outputs)]
            with np.errstate(invalid="ignore", divide="ignore"):
                e = np.max(np.abs(x_m - x_f), axis=0) / np.max(np.abs(x_f), axis=0)
            # at an undamped mode's own frequency neither response is a number: not
            # compared (and said); one of the two alone not a number fails the check
            bad_m, bad_f = (~np.all(np.isfinite(x), axis=0) for x in (x_m, x_f))
            skipped.update(float(x) for x in np.asarray(f)[bad_m & bad_f])
            e = np.where(bad_m & bad_f, 0.0, np.where(bad_m | bad_f, np.inf, e))
            err[which] = max(err[which], float(np.max(e, initial=0.0)))
        res[label] = err
    return {
        "max_rel_diff": max(res["residual"].values()),
        "max_rel_diff_without_residual": max(res["no_residual"].values()),
        "with_residual": res["residual"],
        "without_residual": res["no_residual"],
        "band_hz": list(study.check_band_hz),
        "band_points": study.check_points,
        "not_compared_hz": sorted(skipped),
        "model_dofs": len(study.structure.dofs),
        "full_model": _full_model_kind(study.structure),
        "wall_time_s": time.perf_counter() - t0,
    }


def _full_response(study: ModalStudy, absorbers, case: LoadCase, f) -> tuple:
    """The full structure's response to one load case at ``f`` (Hz), with the absorbers:
    the outputs (or the reference point, for strokes) and the strokes."""
    strokes = study.output_quantity == "stroke"
    outs = [study.host.reference] if strokes else list(study.outputs)
    at = [s["at"] for s in study.specs]
    to = [s.get("inerter_to") for s in study.specs]
    return full_model_response(
        study.structure, absorbers, at, case.forces, f, outs, case.support, case.absolute, to
    )


# --------------------------------------------------------------------------- parsing
def _dof(t: Table, k: str, mck: MCK | ModalModel, default=None) -> str:
    v = t.string(k, default)
    if v is None:
        return v
    if v not in mck.dofs:
        raise t.fail(k, f"dof {v!r} is not in the model (e.g. {', '.join(mck.dofs[:6])}...)")
    return v


def _host_info(model_path: str, opts: dict, host, structure) -> dict:
    """What a modal study's host is, for its report and its export (``model_name``: the
    export's ``attachment.model``)."""
    info = {
        "model": model_path,
        "model_name": os.path.splitext(os.path.basename(model_path))[0],
        "reduction": "modal host",
        "dof": opts["reference"],
        "reference_mass_kg": host.reference_mass,
        "residual": opts["residual"],
        "retained_modes": host.n_modes,
    }
    if not structure.has_matrices:
        info["imported"] = structure.source
        info["residual_from"] = "the file's flexible modes that are not retained"
    return info


def _model(t: Table) -> tuple[MCK | ModalModel, str]:
    """The structure of ``[host] model``: an FE model assembled (``MCK``), or the modes of
    an imported model (OP2, UFF, a ``[modes]`` model file) in SI."""
    from absorber_opt.design.study import discretisation
    from absorber_opt.structures import load_structure

    path = t.path("model", "models")
    if path.suffix.lower() == ".lin" or t.has("lin_input") or t.has("lin_output"):
        structure = _lin_model(t, path)
    else:
        structure = load_structure(path)
    if not structure.has_matrices:
        if structure.flexible().n_modes == 0:
            raise t.fail("model", "the file holds rigid-body modes only: nothing to design on")
        return structure, str(path)
    method, segments = discretisation(t, structure)
    try:
        return structure.mck(method, segments), str(path)
    except ValueError as exc:
        raise t.fail("model", str(exc)) from None


def _lin_model(t: Table, path) -> ModalModel:
    """``[host] model = "x.lin"`` with ``lin_input``/``lin_output`` (a description or a
    1-based index each; see [`absorber_opt.io.openfast_lin.read_lin`][])."""
    from absorber_opt.errors import InputError
    from absorber_opt.io.openfast_lin import read_lin

    sel = {}
    for k in ("lin_input", "lin_output"):
        v = t.data.get(k)
        t._used.add(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, str))):
            raise t.fail(k, f"give a description (text) or a 1-based index, got {v!r}")
        if path.suffix.lower() != ".lin" and v is not None:
            raise t.fail(k, "applies to an OpenFAST .lin model only")
        sel[k] = v
    try:
        return read_lin(path, sel["lin_input"], sel["lin_output"])
    except InputError as exc:
        for k in sel:  # a bad selection names the study's key, the rest the .lin file
            head = f"{path}: {k}: "
            if str(exc).startswith(head):
                raise t.fail(k, f"{path.name}: {str(exc)[len(head) :]}") from None
        raise


def _attachment(structure: MCK | ModalModel) -> str | None:
    return structure.attachment_dof


def _mode_count(structure: MCK | ModalModel) -> int:
    """How many modes the host can retain: the file's flexible modes, or the model's dofs."""
    if not structure.has_matrices:
        return structure.flexible().n_modes
    return structure.n


def _check_pair_kept(t: Table, freqs, n: int) -> None:
    """Refuse ``modes = n`` that keeps one of modes of one frequency (to 1e-6) and drops
    another: a file's basis of such a group is arbitrary (a round beam's two bending planes
    in any orientation), so keeping part of it keeps an arbitrary direction of the motion."""
    f = np.asarray(freqs, float)
    if n >= len(f) or abs(f[n] - f[n - 1]) > 1e-6 * f[n - 1]:
        return
    same = np.abs(f - f[n - 1]) <= 1e-6 * f[n - 1]
    lo, hi = int(np.argmax(same)), len(f) - int(np.argmax(same[::-1]))
    keep = f"{lo} or {hi}" if lo else f"{hi}"
    raise t.fail(
        "modes",
        f"{n} splits the {int(same.sum())} modes at {f[n - 1]:.6g} Hz (one frequency, a "
        f"basis of the file's choosing): retain {keep}",
    )


def _host_spec(t: Table, mck: MCK | ModalModel) -> dict:
    """The modal host's options. Imported modes retain all their flexible modes by default
    (an FE model its first mode, as before): the modes a file holds are all it knows."""
    t.string("kind", choices=["modal"])
    if t.has("modes") and t.has("band_hz"):
        raise t.fail("band_hz", "give modes or band_hz, not both")
    opts: dict = {"residual": t.boolean("residual", True)}
    if t.has("band_hz"):
        lo, hi = t.numbers("band_hz", nonnegative=True, length=2)
        if lo >= hi:
            raise t.fail("band_hz", f"range is empty or inverted: [{lo:g}, {hi:g}]")
        opts["band_hz"] = (lo, hi)
    else:
        top = _mode_count(mck)
        default = 1 if mck.has_matrices else top
        opts["n_modes"] = t.integer("modes", default, min=1, max=top)
        if not mck.has_matrices:
            _check_pair_kept(t, mck.flexible().frequencies_hz, opts["n_modes"])
    opts["reference"] = _dof(t, "reference", mck, _attachment(mck))
    if opts["reference"] is None:
        raise t.fail("reference", "the model has no attachment dof: give one")
    rm = t.data.get("reference_mass", "modal")
    t._used.add("reference_mass")
    if rm != "modal":
        rm = t._check_number("reference_mass", rm, True, False, None, None)
        opts["reference_mass"] = limits.check_table(t, "reference_mass", rm, "host_mass")
    return opts


def _forces(t: Table, mck: MCK | ModalModel) -> dict[str, complex]:
    raw = t.data.get("forces")
    t._used.add("forces")
    if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
        raise t.fail("forces", "must be a list of {dof, amplitude_N, phase_deg} tables")
    out: dict[str, complex] = {}
    for i, d in enumerate(raw):
        f = Table(d, t.file, f"{t.key('forces')}[{i}].")
        dof = _dof(f, "dof", mck)
        amp = f.number("amplitude_N", nonnegative=True)
        phase = f.number("phase_deg", 0.0)
        f.done()
        out[dof] = out.get(dof, 0.0) + amp * cmath.exp(1j * math.radians(phase))
    if max(abs(v) for v in out.values()) == 0.0:
        raise t.fail("forces", "all forces are zero")
    return out


def _frequencies(t: Table, rpm: float | None) -> list[float]:
    if t.has("frequencies_hz") and t.has("orders"):
        raise t.fail("orders", "give frequencies_hz or orders, not both")
    if t.has("orders"):
        orders = t.numbers("orders", positive=True)
        if rpm is None:
            raise t.fail("orders", "needs [excitation] rpm")
        return [n * rpm / 60.0 for n in orders]
    return t.numbers("frequencies_hz", positive=True, max=limits.MAX_FREQUENCY_HZ)


def _rotor_cases(t: Table, mck: MCK | ModalModel, reference: str) -> list[LoadCase]:
    from absorber_opt.errors import InputError
    from absorber_opt.excitation.hub_loads import operating_point
    from absorber_opt.excitation.model import load_helicopter

    try:
        heli = load_helicopter(t.string("rotor"))
    except InputError as exc:
        raise t.fail("rotor", str(exc)) from None
    speeds = t.numbers("speeds_m_s", nonnegative=True)
    tr = heli.tail_rotor
    orders = [int(n) for n in t.numbers("orders", [1, tr.blades], positive=True)]
    lateral = _dof(t, "lateral_dof", mck, reference)
    vertical = _dof(t, "vertical_dof", mck, None)
    name = t.string("name", "rotor")
    t.done()
    cases = []
    for v in speeds:
        try:
            heli.check_speed(v)
        except (ValueError, InputError) as exc:
            raise t.fail("speeds_m_s", str(exc)) from None
        force = operating_point(heli, v).loads.force_N
        c = np.fft.rfft(force, axis=0) / len(force)  # e^{i n psi} coefficients
        for n in orders:
            fz, fy = 2.0 * c[n, HUB_LATERAL], VERTICAL_SIGN * 2.0 * c[n, HUB_VERTICAL]
            forces = {lateral: complex(fz)}
            if vertical is not None:
                forces[vertical] = forces.get(vertical, 0.0) + complex(fy)
            if max(abs(x) for x in forces.values()) < 1e-9:
                continue  # identical blades: no 1/rev
            f_hz = n * tr.rpm / 60.0
            cases.append(LoadCase(forces, (f_hz,), (1.0,), f"{name} {v:g} m/s {n}/rev"))
    if not cases:
        raise t.fail("orders", "the rotor gives no load at these orders and speeds")
    top = max(c.scale_N for c in cases)
    return [LoadCase(c.forces, c.frequencies_hz, (c.scale_N / top,), c.name) for c in cases]


def _excitation(root: Table, reference: str) -> tuple[float | None, LoadCase | None]:
    """``[excitation]``: its ``rpm``, and the load case its ``orders`` give as a 1-DOF
    study's do: a unit force at the reference dof at ``n rpm / 60``, each order weighted by
    ``[objective] weights``, else its ``amplitudes_N``, else 1 (the drive objective's
    weights); or None without orders. Without ``rpm``, a speed range's middle speed."""
    from absorber_opt.design.study import _orders

    if not root.has("excitation"):
        return None, None
    e = root.table("excitation")
    rpm = e.number("rpm", None, positive=True)
    e.integer("blades", None, min=1)
    case = None
    if e.has("orders"):
        orders = _orders(e)
        if root.has("load_cases"):
            raise e.fail("orders", "the [[load_cases]] give the loads: drop orders here")
        rpm_used = _speed(root, e, rpm)
        freqs = tuple(n * rpm_used / 60.0 for n in orders)
        case = LoadCase({reference: 1.0}, freqs, _order_weights(root, e, len(orders)), "excitation")
    e.done()
    return rpm, case


def _speed(root: Table, e: Table, rpm: float | None) -> float:
    """The rotor speed (rpm) of ``[excitation] orders``: ``rpm``, inside the objective's
    ``speed_range_rpm`` if it gives one (as a 1-DOF study checks), else its middle."""
    o = root.data.get("objective")
    band = o.get("speed_range_rpm") if isinstance(o, dict) else None
    if isinstance(band, list) and len(band) == 2 and all(isinstance(x, int | float) for x in band):
        lo, hi = (float(x) for x in band)
        if rpm is None:
            return 0.5 * (lo + hi)
        if not lo <= rpm <= hi:
            raise e.fail("rpm", f"{rpm:g} is outside objective.speed_range_rpm [{lo:g}, {hi:g}]")
    if rpm is None:
        raise e.fail("rpm", "missing: the orders' frequencies are n rpm / 60")
    return rpm


def _order_weights(root: Table, e: Table, n: int) -> tuple[float, ...]:
    """Each order's weight: ``[objective] weights`` (drive), else ``amplitudes_N``, else 1."""
    kind, _ = _objective_kind_and_speed_range(root)
    amps = e.numbers("amplitudes_N", [1.0] * n, positive=True, length=n)
    if e.has("amplitudes_N") and kind != "drive":
        raise e.fail("amplitudes_N", f"applies to the drive objective only, not {kind!r}")
    o = root.table("objective")
    weights = o.numbers("weights", amps, nonnegative=True, length=n)
    if not any(weights):
        raise o.fail("weights", "all weights are zero")
    return tuple(weights)


def _load_cases(root: Table, mck: MCK | ModalModel, reference: str) -> list[LoadCase]:
    rpm, case = _excitation(root, reference)
    if case is not None:
        return [case]
    kind, _ = _objective_kind_and_speed_range(root)
    if not root.has("load_cases") and kind != "drive":  # as a 1-DOF study's hinf or h2
        return [LoadCase({reference: 1.0}, (), (), "unit force at the reference dof")]
    cases: list[LoadCase] = []
    for i, t in enumerate(root.tables("load_cases")):
        if t.has("rotor"):
            cases += _rotor_cases(t, mck, reference)
            continue
        if t.has("base_acceleration_m_s2"):
            cases.append(_base_case(t, mck, rpm, f"case {i + 1}"))
            continue
        forces = _forces(t, mck)
        freqs = _frequencies(t, rpm)
        w = t.numbers("weights", [1.0] * len(freqs), nonnegative=True, length=len(freqs))
        name = t.string("name", f"case {i + 1}")
        t.done()
        cases.append(LoadCase(forces, tuple(freqs), tuple(w), name))
    return cases


def _base_case(t: Table, mck: MCK | ModalModel, rpm: float | None, default: str) -> LoadCase:
    """A ``[[load_cases]]`` entry of base excitation; its pseudo-force (which needs the
    host's reference mass) is added by `_with_base_forces`."""
    key = "base_acceleration_m_s2"
    if t.has("forces"):
        raise t.fail("forces", f"give forces or {key}, not both")
    if not mck.has_matrices and not mck.participation:
        why = mck.meta.get("participation_refused", "the file gives none")
        raise t.fail(
            key,
            f"imported modes need the file's modal participation factors for the base's "
            f"load (NASTRAN MEFFMASS): {why}",
        )
    amp = t.number(key, positive=True)
    phase = t.number("phase_deg", 0.0)
    direction = t.string("direction")
    parts = _base_directions(mck)
    if direction not in parts:
        raise t.fail(
            "direction",
            f"{direction!r} is no translational component of the model's "
            f"dofs ({', '.join(sorted(parts))})",
        )
    motion = t.string("motion", "relative", choices=["relative", "absolute"])
    freqs = _frequencies(t, rpm)
    w = t.numbers("weights", [1.0] * len(freqs), nonnegative=True, length=len(freqs))
    name = t.string("name", default)
    t.done()
    a = amp * cmath.exp(1j * math.radians(phase))
    return LoadCase({}, tuple(freqs), tuple(w), name, a, direction, motion)


def _base_directions(structure: MCK | ModalModel) -> set[str]:
    """The components a support may move in: an FE model's translations, or those imported
    modes carry participation factors for."""
    from absorber_opt.design.modal_host import ROTATIONS, component

    if not structure.has_matrices:
        return set(structure.participation)
    return {component(d) for d in structure.dofs} - set(ROTATIONS)


def _with_base_forces(cases, host: ModalHost) -> list[LoadCase]:
    """Base cases completed with their pseudo-force ``-m_ref a_g`` on the built host."""
    from absorber_opt.design.modal_host import base_load

    return [
        replace(c, forces=base_load(host, c.direction, c.base_m_s2))
        if c.base_m_s2 is not None
        else c
        for c in cases
    ]


def _study_host(h: Table, structure, pts, opts: dict, cases) -> tuple[ModalHost, list]:
    """The study's host at ``pts`` (with its base directions, recorded in ``opts``) and
    its load cases, base cases completed with their pseudo-force."""
    base = tuple(dict.fromkeys(c.direction for c in cases if c.base_m_s2 is not None))
    if base:
        opts["base"] = base
    from absorber_opt.design.modal_host import UnmovedReferenceError

    try:
        host = build_host(structure, pts, opts)
    except UnmovedReferenceError as exc:
        raise h.fail("reference", str(exc)) from None
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise h.fail("band_hz" if "band_hz" in opts else "residual", str(exc)) from None
    return host, _with_base_forces(cases, host)


def _absorbers(
    root: Table, mck: MCK | ModalModel, reference: str
) -> tuple[tuple[dict, ...], dict | None]:
    """The absorbers at given dofs (default the reference dof, where a 1-DOF study's
    absorbers sit), and the placement (``at`` a list of candidate dofs with ``count``:
    spec, candidates, count) if a table gives one."""
    specs, placement = [], None
    for a in root.tables("absorbers"):
        if isinstance(a.data.get("at"), list):
            if placement is not None:
                raise a.fail("at", "a second list of candidates: one absorber table may place")
            placement = _placement(a, mck)
            spec = placement["spec"]
        else:
            spec = {"at": _dof(a, "at", mck, reference)}
        spec.update(device_keys(a))
        if a.has("inerter_to"):
            if spec.get("device") != "tmdi" or placement is not None and spec is placement["spec"]:
                raise a.fail("inerter_to", "only a tmdi at a given dof (not placed) takes it")
            spec["inerter_to"] = _dof(a, "inerter_to", mck)
        for q in ABSORBER_PARAMETERS:
            if q == "damping_ratio" and spec.get("device") == "hysteretic":
                continue  # a loss factor instead
            top = {"damping_ratio": 1.0, "tuning_hz": limits.MAX_FREQUENCY_HZ}.get(q)
            spec[q] = a.number_or_range(q, positive=True, max=top)
        a.done()
        if "at" in spec:
            specs.append(spec)
    return tuple(specs), placement


def _placement(a: Table, mck: MCK | ModalModel) -> dict:
    """``at = [dofs]`` and ``count``: every choice of ``count`` distinct candidates is solved
    by ``design`` (:mod:`absorber_opt.design.placement`)."""
    from absorber_opt.sweep import MAX_TASKS

    given = a.data["at"]
    a._used.add("at")
    if not given or not all(isinstance(d, str) for d in given) or len(set(given)) < len(given):
        raise a.fail("at", "a list of candidates must hold distinct dof labels")
    for d in given:
        if d not in mck.dofs:
            raise a.fail("at", f"dof {d!r} is not in the model (e.g. {', '.join(mck.dofs[:6])}...)")
    count = a.integer("count", 1, min=1, max=len(given))
    if math.comb(len(given), count) > MAX_TASKS:
        raise a.fail("count", f"{math.comb(len(given), count):,} placements; at most {MAX_TASKS:,}")
    return {"spec": {}, "candidates": tuple(given), "count": count}


def _outputs(root: Table, mck: MCK | ModalModel, reference: str, quantity: str, parsed):
    """``[[outputs]]``: dof to weight, or for ``output = "stroke"`` absorber index to
    weight (default the reference dof, weight 1; a stroke output names its absorbers).
    ``parsed``: the study's absorber specs, load cases and placement, checked against the
    quantity first ([`_check_measured`][])."""
    specs, cases, placement = parsed
    _check_measured(root, quantity, cases, placement)
    n_abs = len(specs)
    if not root.has("outputs"):
        if quantity == "stroke":
            raise root.fail("outputs", 'output = "stroke" needs [[outputs]] absorber = j')
        return {reference: 1.0}
    out: dict = {}
    for o in root.tables("outputs"):
        if quantity == "stroke":
            key = o.integer("absorber", min=0, max=n_abs - 1)
        else:
            key = _dof(o, "dof", mck)
            _check_moves(o, mck, key)
        out[key] = o.number("weight", 1.0, nonnegative=True)
        o.done()
    return out


def _check_moves(o: Table, structure: MCK | ModalModel, dof: str) -> None:
    """Refuse an output at a dof no imported mode moves (a clamped grid): its response is
    zero, or the support's, whatever the absorbers, and the full-model check's relative
    difference of it is 0/0."""
    if structure.has_matrices:
        return
    if not np.any(structure.shapes[structure.index(dof)]):
        raise o.fail("dof", f"{dof}: no mode of the file moves it (a constrained dof?)")


def _objective(root: Table) -> tuple[str, tuple, str, object, tuple | None]:
    """``[objective]``: its ``kind``, its bands (Hz), the ``output`` quantity measured
    (a motion at every output point, strokes, or a mount's force), the ``chatter`` or
    ``psd_h2`` objective object (else None) and the force output's mount (else None)."""
    from absorber_opt.design.modal_problem import MODAL_QUANTITIES

    t = root.table("objective")
    kind = t.string("kind", choices=["drive", "hinf", "h2", "chatter", "psd_h2"])
    quantity = t.string("output", "displacement", choices=list(MODAL_QUANTITIES))
    mount = _mount(t, quantity)
    if kind in ("chatter", "psd_h2"):
        bands, objective = _spectral_objective(t, kind, quantity)
        return kind, bands, quantity, objective, mount
    e = root.data.get("excitation")
    if t.has("weights"):  # read with [excitation] orders (_order_weights); none elsewhere
        if kind != "drive" or not (isinstance(e, dict) and "orders" in e):
            raise t.fail("weights", "weighs [excitation] orders of a drive objective only")
        t._used.add("weights")
    bands: tuple = ()
    if kind in ("hinf", "h2"):
        from absorber_opt.design.objectives import merge_bands
        from absorber_opt.design.study import _bands

        given = _speed_bands(t, root) if t.has("speed_range_rpm") else _bands(t, "band_hz")
        bands = tuple(merge_bands(given))  # a union: overlaps counted once
    t.done()
    return kind, bands, quantity, None, mount


def _check_measured(root: Table, quantity: str, cases, placement) -> None:
    """A mount's force is relative to a moving support; a stroke output names absorbers
    by their index, which absorbers still to place do not have yet."""
    if quantity == "force" and any(c.absolute for c in cases):
        raise root.fail(
            "load_cases",
            'a mount\'s force is the motion relative to the support: motion = "relative"',
        )
    if quantity == "stroke" and placement is not None:
        raise root.fail(
            "outputs", "stroke outputs name absorbers by index: not with absorbers to place"
        )


def _mount(t: Table, quantity: str) -> tuple[float, float] | None:
    """``output = "force"``'s mount: ``mount_stiffness_N_m`` (> 0) and
    ``mount_damping_N_s_m`` (>= 0, default 0); refused with any other output."""
    keys = ("mount_stiffness_N_m", "mount_damping_N_s_m")
    if quantity != "force":
        for k in keys:
            if t.has(k):
                raise t.fail(k, 'a mount belongs to output = "force"')
        return None
    if not t.has(keys[0]):
        raise t.fail(keys[0], 'output = "force" needs the mount\'s stiffness, N/m')
    return t.number(keys[0], positive=True), t.number(keys[1], 0.0, nonnegative=True)


def _spectral_objective(t: Table, kind: str, quantity: str) -> tuple[tuple, object]:
    """The bands (Hz) and objective of ``kind = "chatter"`` or ``"psd_h2"``: the 1-DOF
    study's keys ([`absorber_opt.design.spectra.study_objective`][]), and for ``psd_h2``
    ``band_hz``, the band(s) it integrates over (needed where the spectrum has none)."""
    from absorber_opt.design.modal_objectives import modal_objective
    from absorber_opt.design.spectra import study_objective
    from absorber_opt.design.study import _bands

    if kind == "chatter" and quantity != "displacement":
        raise t.fail("output", "chatter is the real part of the tool-point receptance")
    given = _bands(t, "band_hz") if kind == "psd_h2" and t.has("band_hz") else []
    try:
        _, bands, objective = modal_objective(study_objective(t, kind), given)
    except ValueError:  # a spectrum with no finite band, and no band_hz
        raise t.fail(
            "band_hz",
            "a spectrum with no finite band (kanai_tajimi, rotor_harmonics) needs the band it "
            "is integrated over on a modal host, within the retained modes",
        ) from None
    return bands, objective


def _check_combinations(root: Table, kind: str, outputs: dict, cases) -> None:
    """What the problem's check would refuse with a ValueError (an internal error to the
    user), refused here at the study's key: ``_check_tool_point``, ``_check_devices``."""
    _check_tool_point(root, kind, outputs, cases)
    _check_devices(root, kind)


def _check_devices(root: Table, kind: str) -> None:
    """A tmdi's grounded inerter is not loaded by a moving support, and chatter's engine
    has no inerter to another dof: refused at the key (the problem's check would raise a
    ValueError, a report of an internal error). The tables as written (validated already),
    so that an index is the file's (a table of candidates, a rotor's several cases)."""
    tables = root.data.get("absorbers", [])
    for i, a in enumerate(tables):
        if "inerter_to" in a and kind == "chatter":
            raise root.fail(
                f"absorbers[{i}].inerter_to",
                "chatter takes no tmdi with inerter_to (use drive or hinf)",
            )
    tmdi = [i for i, a in enumerate(tables) if a.get("device") == "tmdi"]
    base = [
        j for j, c in enumerate(root.data.get("load_cases", [])) if "base_acceleration_m_s2" in c
    ]
    if tmdi and base:
        raise root.fail(
            f"load_cases[{base[0]}].base_acceleration_m_s2",
            f"base excitation takes no tmdi (absorbers[{tmdi[0]}] is one: its grounded inerter "
            "moves with, but is not loaded as, the mass)",
        )


def _check_tool_point(root: Table, kind: str, outputs: dict, cases) -> None:
    """Chatter: one output, the tool point, and every load case one force there."""
    if kind != "chatter":
        return
    if len(outputs) != 1:
        raise root.fail("outputs", f"chatter needs one output, the tool point; got {list(outputs)}")
    (tool,) = outputs
    for c in cases:
        if set(c.forces) != {tool}:
            raise root.fail(
                "load_cases",
                f"chatter needs each load case a single force at the tool point {tool!r}; "
                f"{c.name} acts at {sorted(c.forces)}",
            )


def _speed_bands(t: Table, root: Table) -> list[tuple[float, float]]:
    """The bands (Hz) rotor ``orders`` sweep over ``speed_range_rpm`` (``[objective]``);
    they overlap for a wide speed range (order 2's low end below order 1's high end). The
    orders are ``[objective] orders``, else ``[excitation] orders`` (a 1-DOF study's)."""
    from absorber_opt.design.objectives import speed_bands_hz
    from absorber_opt.design.study import _orders

    lo, hi = t.numbers("speed_range_rpm", positive=True, length=2)
    if lo >= hi:
        raise t.fail("speed_range_rpm", f"range is empty or inverted: [{lo:g}, {hi:g}]")
    if t.has("band_hz"):
        raise t.fail("band_hz", "given twice: here and by speed_range_rpm")
    e = root.data.get("excitation")
    if not t.has("orders") and isinstance(e, dict) and "orders" in e:
        return speed_bands_hz((lo, hi), _orders(root.table("excitation")))
    if not t.has("orders"):
        raise t.fail("orders", "speed_range_rpm needs the rotor orders, e.g. orders = [1, 2]")
    return speed_bands_hz((lo, hi), _orders(t))


def build_host(structure: MCK | ModalModel, points, opts: dict) -> ModalHost:
    """The modal host of an FE model ([`modal_host`][absorber_opt.design.modal_host]) or of imported
    modes
    ([`modes_host`][]) at ``points``, with the study's host options.

    Parameters
    ----------
    structure : MCK or ModalModel
        An FE model (with matrices) or imported or identified modes.
    points : sequence of str
        Dof labels where absorbers attach, loads act and responses are read.
    opts : dict
        Keyword options of [`modal_host`][absorber_opt.design.modal_host.modal_host] or
        [`modes_host`][]: ``n_modes`` or ``band_hz`` (Hz), ``reference``,
        ``reference_mass`` (kg), ``residual`` and ``base`` (directions of base excitation:
        an FE model's translations, or those imported modes give participation factors for).

    Returns
    -------
    ModalHost
        The retained modes at the points.
    """
    if not structure.has_matrices:
        return modes_host(structure, points, **opts)
    return modal_host(structure, points, **opts)


def _check_bands(h: Table, structure, host: ModalHost, bands) -> None:
    """Refuse a band the retained modes do not cover: above the highest retained mode the
    structure's next resonances are missing from the design, unseen."""
    if not bands:
        return
    top, f_max = bands[-1][1], float(np.max(host.frequencies_hz))
    if host.valid_to_hz is None or top <= host.valid_to_hz * (1 + 1e-12):  # as check()'s
        return
    every = not structure.has_matrices and _mode_count(structure) == host.n_modes
    key = "band_hz" if h.has("band_hz") else "modes"
    if every:
        why = f"beyond the modes the file holds ({structure.range_text()})"
        objective = Table({}, h.file, "objective.")
        raise objective.fail("band_hz", f"reaches {top:g} Hz, {why}")
    raise h.fail(
        key,
        f"the objective's band reaches {top:g} Hz, above the highest retained mode "
        f"({f_max:.6g} Hz, {host.n_modes} modes): retain modes beyond the band",
    )


def _check_undamped(root: Table, host: ModalHost, kind: str, stroke, cases, bands) -> None:
    """Refuse a frequency the design evaluates, or a band edge, on an undamped mode
    ([`absorber_opt.design.modal_problem.on_undamped_mode`][]), naming its key."""
    if (hit := on_undamped_mode(host, kind, stroke, cases, bands)) is not None:
        i, why = hit  # a case of [[load_cases]], or the one [excitation] orders give
        key = "load_cases" if root.has("load_cases") else "excitation.orders"
        raise root.fail("objective.band_hz" if i is None else key, why)


def _check_table(root: Table, cases, bands) -> tuple[tuple[float, float], int, float]:
    """``[check]``: the full-model check's band (Hz), grid size and tolerance."""
    freqs = [f for c in cases for f in c.frequencies_hz]
    check = (0.5 * min(freqs), 1.5 * max(freqs)) if not bands else (bands[0][0], bands[-1][1])
    points, tol = 200, CHECK_TOLERANCE
    if root.has("check"):
        ct = root.table("check")
        if ct.has("band_hz"):
            check = tuple(ct.numbers("band_hz", positive=True, length=2))
        points = ct.integer("points", 200, min=2, max=limits.MAX_CHECK_POINTS)
        tol = ct.number("tolerance", CHECK_TOLERANCE, positive=True)
        ct.done()
    return check, points, tol


def _constraints(root: Table) -> tuple[float | None, float | None]:
    if not root.has("constraints"):
        return None, None
    c = root.table("constraints")
    stroke = c.number("stroke_m", None, positive=True)
    total = c.number("total_mass_kg", None, positive=True)
    c.done()
    return stroke, total


def _check_budget(root: Table, specs, reference_mass_kg: float, total: float | None) -> None:
    """Refuse a ``total_mass_kg`` below the absorbers' least total mass (every mass ratio at
    its lower bound, on the host's reference mass, plus any flywheel; a placement's count
    of its absorbers among them), as a 1-DOF study's
    ``total_mass_ratio`` is refused: IPOPT would report it only as infeasible."""
    from absorber_opt.design.study import _least_mass_ratio

    if total is None:
        return
    least = _least_mass_ratio(specs, reference_mass_kg) * reference_mass_kg
    if least > total * (1 + 1e-12):  # the 1-DOF study's slack
        raise root.table("constraints").fail(
            "total_mass_kg",
            f"{total:g} kg is below the absorbers' least total mass {least:g} kg (every "
            f"mass ratio at its lower bound, on the reference mass {reference_mass_kg:g} kg, "
            "with any flywheel's mass)",
        )


def load_modal_study(p, root: Table) -> ModalStudy:
    """Read and validate a modal study (``[host] kind = "modal"``) from its parsed root.

    Parameters
    ----------
    p : pathlib.Path
        The study file's path: its stem names the study (and the title, when ``[meta]``
        gives none), and it is recorded as the study's ``source``.
    root : Table
        The study file's parsed root table.

    Returns
    -------
    ModalStudy
        The validated study, its host built at every point the study names.

    Raises
    ------
    InputError
        One line naming the file and the key of the first bad value.
    """
    from absorber_opt.design.study import _solver

    meta = root.table("meta", {})
    title = meta.data.get("title", p.stem) if isinstance(meta, Table) else p.stem
    h = root.table("host")
    structure, model_path = _model(h)
    opts = _host_spec(h, structure)
    h.done()
    specs, placement = _absorbers(root, structure, opts["reference"])
    cases = _load_cases(root, structure, opts["reference"])
    kind, bands, quantity, objective, mount = _objective(root)
    outputs = _outputs(root, structure, opts["reference"], quantity, (specs, cases, placement))
    stroke, total = _constraints(root)
    methods, options = _solver(root)
    reference, label = _reference(root, specs, placement)
    check, points, tol = _check_table(root, cases, bands)
    root.done()
    _check_combinations(root, kind, outputs, cases)
    forced = [d for c in cases for d in c.forces]
    candidates = list(placement["candidates"]) if placement else []
    ends = [s[k] for s in specs for k in ("at", "inerter_to") if s.get(k) is not None]
    dofs = [] if quantity == "stroke" else list(outputs)  # a stroke's keys are absorbers
    pts = list(dict.fromkeys(ends + candidates + forced + dofs))
    host, cases = _study_host(h, structure, pts, opts, cases)
    _check_bands(h, structure, host, bands)
    _check_undamped(root, host, kind, stroke, cases, bands)
    placed = (placement["spec"],) * placement["count"] if placement else ()  # all in play
    _check_budget(root, (*specs, *placed), host.reference_mass, total)
    info = _host_info(model_path, opts, host, structure)
    return ModalStudy(
        name=p.stem,
        title=str(title),
        structure=structure,
        host=host,
        host_info=info,
        specs=specs,
        load_cases=tuple(cases),
        outputs=outputs,
        kind=kind,
        bands_hz=bands,
        output_quantity=quantity,
        mount=mount,
        stroke_m=stroke,
        total_mass_kg=total,
        methods=methods,
        solver_options=options,
        check_band_hz=check,
        check_points=points,
        source=str(p),
        host_options=opts,
        check_tolerance=tol,
        placement=placement,
        objective_object=objective,
        reference_absorbers=reference,
        reference_label=label or "reference",
    )


def _reference(root: Table, specs, placement) -> tuple[tuple[Absorber, ...] | None, str]:
    """``[reference]``, read as a 1-DOF study's: one absorber per ``[[absorbers]]`` table,
    at its dof."""
    ref, label = study_reference(root)
    if ref is None:
        return None, label
    if placement is not None:
        raise root.fail("reference", "a study that places its absorbers has no reference design")
    if len(ref) != len(specs) or any(s.get("device", "tmd") != "tmd" for s in specs):
        raise root.fail(
            "reference", f"needs one absorber per [[absorbers]] table ({len(specs)}), all TMDs"
        )
    return ref, label
