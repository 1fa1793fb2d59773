"""Absorbers anywhere on a modal host: load cases, outputs, stroke and mass constraints.

The problem is built by verbs like [`DesignProblem`][]
(whose free-variable scaling it reuses: every free quantity is ``s in [0, 1]``)::

    prob = ModalDesignProblem(modal_host(mck, ["n24.uy", "n24.uz"], n_modes=30))
    prob.add_absorber("n24.uy", mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5),
                      tuning_hz=(15.0, 25.0))
    prob.add_load_case({"n24.uy": 1.0, "n24.uz": 0.3j}, frequencies_hz=[20.0, 40.0])
    prob.set_outputs({"n24.uy": 1.0})
    prob.minimize("drive")
    prob.subject_to(stroke_m=0.002, total_mass_kg=0.6)
    sol = prob.solve()

Objectives (dimensionless, ``|x| k_ref / |F|`` with ``k_ref`` the host's reference
stiffness and ``|F|`` the largest force of the load case):

- ``"drive"``: sum over load cases, their frequencies and the weighted outputs;
- ``"hinf"``: the peak over frequency bands of the weighted outputs under every load
  case (each output's continuous maximum, [`ModalDesignProblem.peak_table`][]), in
  epigraph form: one IPOPT solve on a 60-point grid, then local reduction (each peak near
  the top gets its frequency as a variable, held at a maximum by stationarity and
  curvature constraints), repeated until the design's true peaks are within ``rtol`` of
  the epigraph; exchange rounds on a growing grid if a tracked peak is lost;
- ``"h2"``: ``sum over bands of int sum_o (w_o |x_o| k_ref / |F|)^2 d(w / w_1)`` summed
  over the load cases, on a Gauss rule graded to the designs' peaks and re-graded to each
  optimum until it agrees with the converged value ([`ModalDesignProblem.h2_value`][]).

Base excitation: ``prob.add_base_case(1.0, "uy", [20.0, 40.0], motion="absolute")`` on a
host built with ``modal_host(..., base=("uy",))`` is a support acceleration ``a_g`` (m/s^2)
in that direction, as the load ``-m_ref a_g`` at the base's pseudo-point
([`absorber_opt.design.modal_host`][] derives it), normalised by ``|F| = m_ref |a_g|`` as
the 1-DOF host's ``m a_g``; outputs are relative to the support or absolute.

Constraints: each absorber's stroke (displacement relative to its attachment, m) at every
load case's frequencies below ``stroke_m``; the total added mass below ``total_mass_kg``.
IPOPT solves the NLP lifted: the attachment-point and output displacements at every
frequency are variables tied by the coupled equations, linear in them
([`absorber_opt.design.modal_host.lifted_point`][]); the numpy evaluation and the penalty
method use the eliminated form [`absorber_opt.design.modal_host.coupled_parts`][].
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber
from absorber_opt.design.modal_host import ModalHost, coupled_response, support_motion
from absorber_opt.design.modal_objectives import (
    EPIGRAPH_KINDS,
    QUADRATURE_KINDS,
    chatter_grid_rows,
    chatter_penalty_rows,
    chatter_point_rows,
    on_response_expression,
    on_response_nlp,
    on_response_value,
)
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import ActiveConstraint, solution

TWO_PI = 2.0 * math.pi
# rows of the local reduction whose multipliers vanish at a solution (see _hessian_without)
DERIVATIVE_ROWS = ("derivative", "stationary", "curvature")
#: fixed epigraph points per band in a round of tracked peaks: without any, peaks with no
#: variable of their own rose unseen while the tracked ones fell (8 absorbers on the tail
#: boom: the round ran its 1000 iterations and the exchange took 9 more rounds)
TRACKING_GRID = 20
#: h2: the quadrature's largest relative gap to the design's converged value
H2_RTOL = 1e-8
#: IPOPT iterations of a round of tracked peaks (unless the options set ipopt.max_iter).
#: Such a round starts from the last round's design with peak_tracking's WARM_OPTIONS:
#: started cold, IPOPT's barrier and bound push threw that design away, and a 3-dof
#: chain's base-load hinf lost its peaks in 850-1000 iterations per round, then crept
#: through 8 exchange rounds to 2.3e-7 above the optimum (warm: one round of 11
#: iterations, at it); one that still loses a peak is cut short here
TRACKED_ITERATIONS = 150
#: IPOPT's options of a round started from a former design, its lifted variables that
#: design's (a tracked round, or every round of a 1-DOF hinf started from its TMDs'
#: design): the filter refuses points whose lifted ties are violated by more than 10
#: (IPOPT's default 1e4 times the start's violation, at least 1, accepted the lifted
#: ``Z/k``, between 0.1 and 1 there, wrong by 1e3: two series inerters' first tracked round
#: went from t = 32.65 to an infeasibility of 3.8e3 in 6 iterations and spent its 150 in
#: the restoration phase (287 iterations in all, 79 with this cap); their first grid round
#: with inertance ratios up to 0.3, 523 iterations (91 in all, against 751)); a tracked
#: round that still needs the restoration phase has lost its peaks and stops there
TIED_START = {"ipopt.theta_max_fact": 10.0}
#: rounds of tracked peaks that may lose a peak before the exchange rounds alone go on
TRACKING_LOSSES = 2
#: a peak is tracked if its level is within this fraction of the solve's epigraph level
TRACKED_BELOW = 0.2
#: the quantities a modal host measures at its output points: order of the derivative
OUTPUT_ORDER = {"displacement": 0, "velocity": 1, "acceleration": 2}
#: everything a modal host measures: motions at points, absorbers' strokes, mount forces
MODAL_QUANTITIES = (*OUTPUT_ORDER, "stroke", "force")
#: the objectives a modal host takes by name alone (others: by their factory's arguments)
MODAL_NAMES = ("drive", "hinf", "h2", "chatter", "psd_h2")


@dataclass(frozen=True)
class LoadCase:
    """Harmonic forces (N, complex amplitudes) at points, at each of its frequencies (Hz).

    [`ModalDesignProblem.add_load_case`][] builds one.

    Parameters
    ----------
    forces : dict of str to complex
        Point (dof label of the host) to complex force amplitude, N; all act together at
        each frequency. The largest magnitude (``scale_N``) normalises the objectives.
    frequencies_hz : tuple of float
        The excitation frequencies, Hz, shape ``(n_f,)``.
    weights : tuple of float
        The drive objective's weight (-) of each frequency, shape ``(n_f,)``.
    name : str, optional
        A label for reports (default empty).
    base_m_s2 : complex or None, optional
        Base excitation: the support's complex acceleration amplitude ``a_g``, m/s^2
        (``forces`` then holds its pseudo-force ``-m_ref a_g``); None (default): forces.
    direction : str, optional
        The component the support moves in (``"uy"``, ``"w"``), base excitation only.
    motion : str, optional
        ``"relative"`` (default: outputs relative to the support) or ``"absolute"``.
    """

    forces: dict[str, complex]
    frequencies_hz: tuple[float, ...]
    weights: tuple[float, ...]
    name: str = ""
    base_m_s2: complex | None = None
    direction: str = ""
    motion: str = "relative"

    @property
    def support(self) -> tuple[str, complex] | None:
        """``(direction, a_g)`` of base excitation (a_g in m/s^2), else None."""
        return None if self.base_m_s2 is None else (self.direction, self.base_m_s2)

    @property
    def absolute(self) -> bool:
        """Whether its outputs include the support's motion (base excitation)."""
        return self.base_m_s2 is not None and self.motion == "absolute"

    @property
    def scale_N(self) -> float:
        return max(abs(v) for v in self.forces.values())


class ModalDesignProblem(DesignProblem):
    """Absorbers at points of a [`ModalHost`][]; see the module docstring.

    ``DesignProblem(modal_host)`` gives this class: the verbs, objectives, solvers and
    `Solution` of [`DesignProblem`][], with each
    absorber at a point of the host, load cases and weighted outputs.

    Parameters
    ----------
    host : ModalHost
        Retained modes at the points that matter (SI).
    options : dict, optional
        Extra ``nlpsol`` options of its IPOPT solves (e.g. ``{"ipopt.tol": 1e-8}``).
    """

    is_modal = True

    def __init__(self, host: ModalHost, options: dict | None = None):
        super().__init__(host)
        self.at: list[str] = []
        #: per absorber None or the host point its TMDI's inerter goes to
        self.inerter_to: list[str | None] = []
        self.load_cases: list[LoadCase] = []
        self.outputs: dict[str, float] = {}
        self.quantity = "displacement"
        #: the force output's mount to ground: stiffness (N/m) and damping (N s/m)
        self.mount: tuple[float, float] | None = None
        self.kind = "drive"
        self.bands_hz: tuple[tuple[float, float], ...] = ()
        self.stroke_m: float | None = None
        self.total_mass_kg: float | None = None
        self.options = dict(options or {})

    # ------------------------------------------------------------------ verbs
    def add_absorber(
        self, at: str, mass_ratio, damping_ratio=None, tuning_hz=None, inerter_to=None, **device
    ) -> int:
        """Add an absorber at point ``at``; returns its index.

        Parameters
        ----------
        at : str
            The host point (dof label) it hangs on; several absorbers may share one.
        mass_ratio, damping_ratio, tuning_hz : float or (float, float)
            Fixed, or ``(low, high)``: mass per the host's reference mass (-), own damping
            ratio (-) and tuning frequency (Hz).
        inerter_to : str, optional
            A ``tmdi``'s inerter goes from the absorber mass to this host point (dof
            label) instead of to ground: ``p`` and it couple through a 2x2 impedance
            block ([`absorber_opt.design.modal_host.inerter_block`][]); ``at`` itself
            gives the parallel inerter. None (default): grounded.
        **device
            ``device`` and its quantities, as [`DesignProblem.add_absorber`][]'s: every
            device of [`absorber_opt.devices`][] (its link in the coupling).

        Returns
        -------
        int
            The absorber's index (0 for the first added).

        Raises
        ------
        KeyError
            If ``at`` (or ``inerter_to``) is not a point of the host.
        ValueError
            ``inerter_to`` on a device other than ``tmdi``.
        """
        self._real_point(at, "an absorber point")
        if inerter_to is not None:
            if device.get("device") != "tmdi":
                raise ValueError("inerter_to: only a tmdi has an inerter from its mass")
            self._real_point(inerter_to, "an inerter's point")
        index = super().add_absorber(mass_ratio, damping_ratio, tuning_hz, **device)
        self.at.append(at)
        self.inerter_to.append(inerter_to)
        return index

    def _is_parallel(self, i: int) -> bool:
        """A parallel inerter, or a ``tmdi`` whose inerter ends at its own point: the same
        link, so the same start ([`DesignProblem.start`][])."""
        own = self.specs[i].get("device") == "tmdi" and self.inerter_to[i] == self.at[i]
        return own or super()._is_parallel(i)

    def add_load_case(self, forces: dict, frequencies_hz: Sequence[float], weights=None, name=""):
        """Add harmonic forces (N, complex amplitudes at points) at their frequencies (Hz),
        each frequency weighted (drive).

        Parameters
        ----------
        forces : dict of str to complex
            Point (dof label of the host) to complex force amplitude, N.
        frequencies_hz : sequence of float
            The load case's excitation frequencies, Hz.
        weights : sequence of float, optional
            The drive objective's weight of each frequency (-); default 1 each.
        name : str, optional
            A label for reports (default empty).

        Raises
        ------
        KeyError
            If a point is not one of the host's.
        """
        for p in forces:
            self._real_point(p, "a force point (add_base_case loads the base)")
        w = tuple(float(x) for x in (weights or [1.0] * len(frequencies_hz)))
        f = tuple(float(x) for x in frequencies_hz)
        self.load_cases.append(LoadCase({p: complex(v) for p, v in forces.items()}, f, w, name))

    def add_base_case(
        self,
        acceleration_m_s2: complex,
        direction: str,
        frequencies_hz: Sequence[float],
        motion: str = "relative",
        weights=None,
        name: str = "",
    ) -> None:
        """Add base excitation: a support acceleration in ``direction`` at its frequencies.

        Parameters
        ----------
        acceleration_m_s2 : complex
            The support's complex acceleration amplitude ``a_g``, m/s^2 (non-zero, finite).
        direction : str
            The component the support moves in, one of the host's base directions
            (``modal_host(..., base=(direction,))``).
        frequencies_hz : sequence of float
            The excitation frequencies, Hz.
        motion : str, optional
            ``"relative"`` (default: outputs relative to the support) or ``"absolute"``.
        weights : sequence of float, optional
            The drive objective's weight of each frequency (-); default 1 each.
        name : str, optional
            A label for reports (default empty).

        Raises
        ------
        ValueError
            One line: a host without that base direction (imported modes have none), an
            unknown motion or a zero or non-finite acceleration.
        """
        from absorber_opt.design.modal_host import base_load

        a = complex(acceleration_m_s2)
        if not (math.isfinite(abs(a)) and abs(a) > 0):
            raise ValueError(f"base acceleration must be finite and non-zero, got {a!r} m/s^2")
        if motion not in ("relative", "absolute"):
            raise ValueError(f"motion must be 'relative' or 'absolute', got {motion!r}")
        forces = base_load(self.host, direction, a)
        w = tuple(float(x) for x in (weights or [1.0] * len(frequencies_hz)))
        f = tuple(float(x) for x in frequencies_hz)
        self.load_cases.append(LoadCase(forces, f, w, name, a, direction, motion))

    def _real_point(self, point: str, role: str) -> None:
        """Refuse a point that is not the host's, or is a base pseudo-point (KeyError)."""
        self.host.index(point)
        if point in self.host.base:
            raise KeyError(f"{point!r} is the base excitation's pseudo-point, not {role}")

    def set_outputs(
        self,
        outputs: dict,
        quantity: str = "displacement",
        mount: tuple[float, float] | None = None,
    ) -> None:
        """The weighted outputs: ``{point: weight}`` (default the reference point, 1).

        Parameters
        ----------
        outputs : dict
            Point (dof label of the host) to the weight (-) of its measured quantity in
            the objective; for ``"stroke"`` absorber index (int) to weight. Replaces the
            outputs set before.
        quantity : str
            What is measured: ``"displacement"``, ``"velocity"`` or ``"acceleration"`` at
            every output point, the n-th derivative counting as ``(w / w_1)^n`` times the
            displacement's ``|x| k_ref / |F|`` (``w_1`` the host's first mode, rad/s);
            ``"stroke"``, each listed absorber's motion relative to its attachment, as
            ``|s| k_ref / |F|``; or ``"force"``, the force ``(k + i w c) x`` that the
            ``mount`` carries from each output point to ground (relative to a moving
            support), per the load: ``|F_t| / |F|``.
        mount : (float, float), optional
            For ``"force"`` (and only for it): the mount's stiffness ``k`` (N/m, > 0) and
            damping ``c`` (N s/m, >= 0). The host's modes already hold it; this names the
            connection whose force is measured. They are fixed numbers: robust scenarios
            that scale the host's frequencies do not scale them.

        Raises
        ------
        KeyError
            If a point is not one of the host's, or a stroke's key is not an index.
        ValueError
            If ``quantity`` is not one a modal host measures, or the mount is missing,
            misplaced or not finite and positive.
        """
        if quantity not in MODAL_QUANTITIES:
            raise ValueError(
                f"a modal host measures {', '.join(MODAL_QUANTITIES)}, not {quantity!r}"
            )
        self.mount = _checked_mount(quantity, mount)
        if quantity == "stroke" and not outputs:
            raise ValueError("a stroke output names the absorbers: {index: weight}")
        for p in outputs:
            if quantity != "stroke":
                self._real_point(p, "an output")
            elif isinstance(p, bool) or not isinstance(p, int) or p < 0:
                raise KeyError(f"a stroke output names an absorber's index, not {p!r}")
        self.outputs = {p: float(w) for p, w in outputs.items()}
        self.quantity = quantity

    def minimize(
        self, objective="drive", bands_hz: Sequence[tuple[float, float]] = (), **arguments
    ):
        """Set the objective: an objective of [`absorber_opt.design.objectives`][]
        (``drive()``, ``hinf(bands)``, ``h2(band)``, ``psd_h2(spectrum)``,
        ``chatter(band)``, or one of your own with an ``on_response`` hook) or its name with
        ``bands_hz`` (a registered objective's name with its factory's ``arguments``).

        ``drive`` sums every load case at its own frequencies; ``hinf`` is the largest
        weighted output over the bands and every load case; ``h2`` the sum over them;
        ``psd_h2`` that sum weighted by the force spectrum; ``chatter`` the largest
        ``-Re(x / F) k_ref`` at the tool point ([`absorber_opt.design.modal_objectives`][]).

        Parameters
        ----------
        objective : str or objective, optional
            ``"drive"`` (default), ``"hinf"``, ``"h2"`` or ``"chatter"``, or an objective
            object whose bands are taken from it.
        bands_hz : sequence of (float, float), optional
            The frequency bands ``(low, high)``, Hz, of a named ``hinf``, ``h2`` or
            ``chatter`` (one band), or of a ``psd_h2`` (needed for a spectrum with no
            finite band, e.g. ``kanai_tajimi``).
        **arguments
            The keyword arguments of a registered objective's factory, given by name
            ([`absorber_opt.design.objectives.objective_by_name`][]).

        Returns
        -------
        ModalDesignProblem
            This problem, for chaining.

        Raises
        ------
        ValueError
            If ``hinf``, ``h2`` or ``chatter`` is given no band, or a ``psd_h2`` of a
            spectrum with no finite band is given no ``bands_hz``; an objective a modal
            host cannot take (no ``on_response`` hook), or an ``on_response`` one whose
            ``kind`` is a built-in's, one line.
        """
        from absorber_opt.design.modal_objectives import modal_objective
        from absorber_opt.design.objectives import (
            objective_by_name,
            objective_spec,
            refuse_builtin_kind,
        )

        if isinstance(objective, str) and (arguments or objective not in MODAL_NAMES):
            objective = objective_by_name(objective, **arguments)  # a registered factory's
        refuse_builtin_kind(objective)  # check() would rebuild a "drive" as the built-in
        spec = modal_objective(objective, bands_hz)  # chatter, psd_h2: their own bands
        kind, bands = spec[:2] if spec else objective_spec(objective, bands_hz)
        objective = spec[2] if spec else objective
        if kind in ("hinf", "h2") and not bands:
            raise ValueError(f"{kind} needs bands_hz")
        if not isinstance(objective, str):
            self._take_quantity(getattr(objective, "response", None))
        self.kind, self.bands_hz = kind, tuple((float(a), float(b)) for a, b in bands)
        self.objective = objective if not isinstance(objective, str) else None
        return self

    def subject_to(
        self,
        constraint=None,
        *,
        total_mass_ratio: float | None = None,
        total_mass_kg: float | None = None,
        stroke_m: float | None = None,
    ):
        """Add constraints: each call adds the limits it names and keeps the others.

        Parameters
        ----------
        constraint : MassBudget, optional
            ``total_mass_ratio <= x``, on the reference mass.
        total_mass_ratio : float, optional
            Largest total added mass per the reference mass, -.
        total_mass_kg : float, optional
            Largest total added mass, kg.
        stroke_m : float, optional
            Largest absorber stroke (relative to its attachment), m, at every load case's
            frequencies.

        Returns
        -------
        ModalDesignProblem
            This problem, for chaining.
        """
        if constraint is not None:
            total_mass_ratio = constraint.limit
        if total_mass_ratio is not None:
            total_mass_kg = float(total_mass_ratio) * self.host_mass
        if stroke_m is not None:
            self.stroke_m = float(stroke_m)
        if total_mass_kg is not None:
            self.total_mass_kg = float(total_mass_kg)
        return self

    def _take_quantity(self, response) -> None:
        """Take an objective's measured quantity, where a modal host can measure it.

        Parameters
        ----------
        response : Response or None
            The objective's [`Response`][absorber_opt.design.outputs.Response] (None:
            the displacement under forces).

        Raises
        ------
        ValueError
            One line, for what a modal host cannot measure (never silently designed as
            the displacement).
        """
        if response is None or response.is_default:
            return
        if response.load != "force":
            raise ValueError(
                "a modal host takes base excitation as a load case (add_base_case), not "
                "from the objective's response (a 1-DOF host takes it there)"
            )
        q = measured_quantity(response)
        if q == "force" and self.quantity == "force":
            return  # the mount's force is measured already, at the points set
        if q == "force":
            raise ValueError(
                "a modal host's force output names its mount: "
                "set_outputs(points, 'force', mount=(stiffness N/m, damping N s/m))"
            )
        points = {} if self.quantity == "stroke" else self.outputs  # keys: points, not indices
        self.set_outputs({response.outputs[0].at: 1.0} if q == "stroke" else points, q)

    def gain(self, f_hz) -> np.ndarray:
        """The measured quantity per displacement at the output points (``1`` for the
        displacement and for strokes; see [`gain_at`][]).

        Parameters
        ----------
        f_hz : float or array_like
            Frequencies, Hz, shape ``(n_f,)``.

        Returns
        -------
        numpy.ndarray
            The gains (-), shape of ``f_hz``.
        """
        return np.asarray(self.gain_at(TWO_PI * np.asarray(f_hz, dtype=float)), dtype=float)

    def gain_at(self, w):
        """``(w / w_1)^n`` for the n-th derivative (``w_1`` the host's first mode), or the
        mount's ``|k + i w c| / k_ref`` for the force; 1 for displacement and strokes.

        One formula for numpy and CasADi: the grids and the tracked peaks share it.

        Parameters
        ----------
        w : float or numpy.ndarray or casadi.SX
            Angular frequency, rad/s.

        Returns
        -------
        float or numpy.ndarray or casadi.SX
            The gain (-), shaped like ``w``.
        """
        if self.quantity == "force":
            k, c = self.mount
            kr = self.host.reference_stiffness
            return ((k / kr) ** 2 + (w * (c / kr)) ** 2) ** 0.5
        w1 = TWO_PI * float(self.host.frequencies_hz[0])
        return (w / w1) ** OUTPUT_ORDER.get(self.quantity, 0)

    def absorber_key(self, i: int) -> str:
        """Absorbers swap places only at the same point with the same specification.

        Parameters
        ----------
        i : int
            The absorber's index.

        Returns
        -------
        str
            ``"point|spec"``: equal keys mark absorbers that are interchangeable.
        """
        to = self.inerter_to[i]
        return f"{self.at[i]}{'' if to is None else '>' + to}|{super().absorber_key(i)}"

    def check(self) -> None:
        """Refuse an incomplete problem (ValueError); give the objective its object."""
        from absorber_opt.design.objectives import band_objective, drive

        if not self.at or not self.load_cases:
            raise ValueError("the problem needs absorbers and a load case")
        base = any(c.base_m_s2 is not None for c in self.load_cases)
        if base and any(spec.get("device") == "tmdi" for spec in self.specs):
            raise ValueError(
                "base excitation takes no tmdi (its grounded inerter moves with, but is not "
                "loaded as, the mass)"
            )
        if self.kind == "drive":
            f = [x for c in self.load_cases for x in c.frequencies_hz]
            w = [x for c in self.load_cases for x in c.weights]
            self.objective = drive(f, w)
        elif self.objective is None or self.objective.kind != self.kind:
            self.objective = band_objective(self.kind, self.bands_hz)
        if self.quantity == "stroke" and max(self.outputs) >= len(self.at):
            raise ValueError(
                f"a stroke output at absorber {max(self.outputs)}: there are "
                f"{len(self.at)} absorbers"
            )
        if self.quantity == "force" and any(c.absolute for c in self.load_cases):
            raise ValueError(
                "a mount's force is the motion relative to the support: base excitation "
                "with the force output takes motion 'relative'"
            )
        if self.kind == "chatter" and self.quantity in ("stroke", "force"):
            raise ValueError(
                f"chatter measures the tool point's displacement, not {self.quantity!r}"
            )
        if self.kind == "chatter" and self._to() is not None:
            raise ValueError("chatter takes no tmdi with inerter_to (use drive or hinf)")
        if self.kind == "chatter":
            from absorber_opt.design.modal_objectives import check_chatter

            check_chatter(self)
        self._check_band_covered()
        self._check_off_undamped_modes()

    def _check_off_undamped_modes(self) -> None:
        """Refuse a load frequency or band edge on an undamped retained mode
        ([`on_undamped_mode`][])."""
        hit = on_undamped_mode(self.host, self.kind, self.stroke_m, self.load_cases, self.bands_hz)
        if hit is not None:
            raise ValueError(hit[1])

    def _check_band_covered(self) -> None:
        """Refuse a band beyond where the host's retained modes represent the structure
        (``ModalHost.valid_to_hz``): the design would not see the resonances there. The
        study files' own refusal says the same with the file and key."""
        top = max((hi for _, hi in self.bands_hz), default=None)
        valid = self.host.valid_to_hz
        if top is None or valid is None or top <= valid * (1 + 1e-12):
            return
        raise ValueError(
            f"the {self.kind} band reaches {top:g} Hz, beyond {valid:.6g} Hz, where the modes "
            f"the host holds ({self.host.n_modes}) represent the structure: keep the band "
            "below it, or retain modes beyond it (n_modes or band_hz of the host) if the "
            "structure has them"
        )

    def constraint_violation(self, s) -> float:
        """Largest relative violation of a bound, the stroke or the mass limit (0 if none).

        Parameters
        ----------
        s : array_like
            The scaled free variables, shape ``(n_variables,)`` (each in ``[0, 1]`` inside
            its bounds).

        Returns
        -------
        float
            The largest relative excess over a variable's bound, ``stroke_m`` or
            ``total_mass_kg`` (-); 0.0 when the design is feasible.
        """
        s = np.asarray(s, dtype=float)
        bounds = super().constraint_violation(s)
        return max(bounds, self.violation(self.absorbers_at(s)), 0.0)

    # ------------------------------------------------------------------ evaluation
    def _outs(self) -> tuple[list[str], np.ndarray]:
        """The output points and their weights; for strokes the reference point, weight
        1, whose lifted motion is carried but not measured ([`_measured`][])."""
        if self.quantity == "stroke":
            return [self.host.reference], np.ones(1)
        outs = self.outputs or {self.host.reference: 1.0}
        return list(outs), np.array(list(outs.values()))

    def _weights(self) -> np.ndarray:
        """The weights of the measured rows: the outputs', or the listed strokes'."""
        if self.quantity != "stroke":
            return self._outs()[1]
        return np.array(list(self.outputs.values()))

    def _measured(self, outputs, strokes):
        """The rows the objective measures and their weights: the outputs', or the listed
        absorbers' strokes (numpy arrays or CasADi matrices, one row each)."""
        if self.quantity != "stroke":
            return outputs, self._weights()
        return strokes[list(self.outputs), :], self._weights()

    def response(self, absorbers, frequency_hz, case: LoadCase):
        """Outputs (n_out, n_f) and strokes (n_abs, n_f), complex, m (numpy).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).
        frequency_hz : float or array_like
            Frequencies, Hz: a number or shape ``(n_f,)``.
        case : LoadCase
            The forces (N) acting, or the base excitation.

        Returns
        -------
        outputs : numpy.ndarray
            Complex displacements at the output points, m, shape ``(n_out, n_f)``
            (unweighted; the reference point when no output was set; under base excitation
            relative to the support, or absolute as the case says).
        strokes : numpy.ndarray
            Complex absorber displacements relative to their attachments, m, shape
            ``(n_abs, n_f)``.
        """
        names, _ = self._outs()
        return coupled_response(
            self.host,
            frequency_hz,
            absorbers,
            self.at,
            case.forces,
            names,
            case.support,
            case.absolute,
            self._to_points(),
        )

    def evaluate(self, absorbers: Sequence[Absorber]) -> float:
        """The objective of a design (numpy; for hinf the peak on a dense grid, refined).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).

        Returns
        -------
        float
            The objective, dimensionless (``|x| k_ref / |F|``, module docstring): the
            weighted drive sum, the converged h2 value ([`h2_value`][], NaN if it did
            not converge) or the hinf peak.
        """
        if self._on_response:
            return on_response_value(self, absorbers)
        k = self.host.reference_stiffness
        if self.kind == "drive":
            total = 0.0
            for c in self.load_cases:
                x, wo = self._measured(*self.response(absorbers, c.frequencies_hz, c))
                amp = wo @ (np.abs(x) * self.gain(c.frequencies_hz))
                total += float(np.dot(c.weights, amp)) * k / c.scale_N
            return total
        if self.kind in QUADRATURE_KINDS:
            return self.h2_value(absorbers)
        return float(self.peaks(absorbers)[1].max())

    @property
    def _on_response(self) -> bool:
        """Whether the objective is one written against the host protocol (``on_response``,
        [`absorber_opt.design.modal_objectives`][]): its own expression, no kind switch."""
        return callable(getattr(self.objective, "on_response", None))

    # ------------------------------------------------------------------ h2 over bands
    def _h2_scale(self) -> float:
        """Hz to dimensionless frequency ``w / w_1`` (the integration variable)."""
        return TWO_PI / (TWO_PI * float(self.host.frequencies_hz[0]))

    def h2_value(self, absorbers, rtol: float = 1e-12, max_splits: int = 8) -> float:
        """``sum over bands of int sum_o (w_o |x_o| k_ref / |F|)^2 d(w / w_1)`` summed over
        the load cases: the graded Gauss rule of [`h2_rule`][] for this design, its
        panels halved until two successive values agree within ``rtol``.

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).
        rtol : float, optional
            Relative agreement of two successive halvings that ends the refinement.
        max_splits : int, optional
            Most halvings of the panels before giving up.

        Returns
        -------
        float
            The h2 objective, dimensionless; NaN if it did not converge in ``max_splits``
            halvings (reported, never taken for a value).
        """
        edges = self._h2_edges([absorbers])
        prev = None
        for k in range(1, max_splits + 1):
            v = self.h2_quadrature(absorbers, self._gauss(edges, k))
            if prev is not None and abs(v - prev) <= rtol * abs(v):
                return v
            prev = v
        return math.nan  # not converged: reported, never taken for a value

    def h2_rule(self, designs, splits: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Nodes (Hz) and weights of the band quadrature the solvers optimise: 6-point
        Gauss panels on a uniform base grid (8 panels a band) and graded to every
        design's peaks, each read as a pole ``-h + i f_p`` (``h`` its half-power
        half-width, Hz;
        [`pole_following_edges`][absorber_opt.design.objectives.pole_following_edges]);
        each panel split in two ``splits`` times.

        Parameters
        ----------
        designs : sequence of sequence of Absorber
            The designs whose response peaks grade the panels (may be empty: the base grid
            alone).
        splits : int, optional
            How many times every panel is split in two (default 0).

        Returns
        -------
        nodes : numpy.ndarray
            Quadrature nodes over every band, Hz, shape ``(Q,)``.
        weights : numpy.ndarray
            Their weights, Hz, shape ``(Q,)``.
        """
        return self._gauss(self._h2_edges(designs), splits)

    def _h2_edges(self, designs) -> list[np.ndarray]:
        from absorber_opt.design.modal_objectives import spectrum_edges
        from absorber_opt.design.objectives import pole_following_edges

        out, spectrum = [], self._spectrum()
        for lo, hi in self.bands_hz:
            edges = [np.linspace(lo, hi, 9)]
            if spectrum is not None:  # its breakpoints or its own poles
                edges += spectrum_edges(spectrum, lo, hi)
            for absorbers in designs:
                poles = self._peak_poles(absorbers, lo, hi)
                if poles.size:
                    edges.append(pole_following_edges(lo, hi, poles))
            e = np.unique(np.concatenate(edges))
            e = e[np.concatenate([[True], np.diff(e) > 1e-9 * (hi - lo)])]
            e[-1] = hi
            out.append(e)
        return out

    def _gauss(self, edges: list[np.ndarray], splits: int) -> tuple[np.ndarray, np.ndarray]:
        """6-point Gauss panels on ``edges`` (Hz), each split ``splits`` times; psd_h2's
        weights carry the spectrum ``S`` at the nodes."""
        from absorber_opt.design.objectives import gauss_panels

        nodes, weights = [], []
        for e in edges:
            for _ in range(splits):
                e = np.sort(np.concatenate([e, 0.5 * (e[1:] + e[:-1])]))
            x, w = gauss_panels(e, 6)
            nodes.append(x)
            weights.append(w)
        nodes, weights = np.concatenate(nodes), np.concatenate(weights)
        spectrum = self._spectrum()
        return nodes, weights if spectrum is None else weights * spectrum.psd(nodes)

    def _level(self, value):
        """The epigraph level of an objective value: hinf's square, chatter's value.

        Parameters
        ----------
        value : float or numpy.ndarray
            Objective values, dimensionless.

        Returns
        -------
        float or numpy.ndarray
            ``value ** 2`` for hinf, ``value`` for chatter (dimensionless).
        """
        return value**2 if self.kind == "hinf" else value

    def _spectrum(self):
        """psd_h2's force spectrum (its ``psd`` of frequency in Hz), else None."""
        return getattr(self.objective, "spectrum", None) if self.kind == "psd_h2" else None

    def _peak_poles(self, absorbers, lo: float, hi: float, n: int = 2000) -> np.ndarray:
        """Pseudo-poles ``-h + i f_p`` (Hz) of each output's squared-response peaks."""
        f = np.linspace(lo, hi, n)
        poles = []
        for y in self._curves(absorbers, f) ** 2:
            inner = np.flatnonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])) + 1
            for j in inner:
                below = y < 0.5 * y[j]
                left = np.flatnonzero(below[:j])
                right = np.flatnonzero(below[j:])
                d = [f[j] - f[left[-1]]] if left.size else []
                d += [f[j + right[0]] - f[j]] if right.size else []
                h = min(d) if d else hi - lo
                poles.append(complex(-h, f[j]))
        return np.array(poles)

    def _h2_regraded(self, absorbers, rule, designs: list, value: float, h2_rtol: float = 1e-8):
        """The relative gap of the quadrature ``rule`` to the converged ``value`` of this
        design, and the rule to use next: re-graded to this design too (and its panels
        split once more for every design past the second) when the gap exceeds
        ``h2_rtol``; a not-a-number value never passes."""
        gap = abs(self.h2_quadrature(absorbers, rule) / value - 1.0)
        if gap <= h2_rtol:
            return gap, rule
        designs.append(absorbers)
        return gap, self.h2_rule(designs, splits=max(0, len(designs) - 3))

    def h2_quadrature(self, absorbers, rule) -> float:
        """The h2 objective as the quadrature ``rule`` (nodes Hz, weights) gives it.

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).
        rule : (numpy.ndarray, numpy.ndarray)
            Nodes (Hz) and weights (Hz) of [`h2_rule`][], each of shape ``(Q,)``.

        Returns
        -------
        float
            ``sum_q w_q sum_curves y(f_q)^2 / f_1``, dimensionless (``f_1`` the first
            retained mode's frequency, Hz).
        """
        nodes, weights = rule
        return (
            float(weights @ np.sum(self._curves(absorbers, nodes) ** 2, axis=0)) * self._h2_scale()
        )

    def peaks(self, absorbers, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
        """Local maxima (Hz, value) of the weighted hinf response over the bands, each
        output's curve on its own, refined to the continuous maximum (band edges count).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).
        n : int, optional
            Points per band of the grid that brackets the maxima.

        Returns
        -------
        frequencies : numpy.ndarray
            The maxima's frequencies, Hz, shape ``(n_peaks,)``.
        values : numpy.ndarray
            The weighted responses there, dimensionless, shape ``(n_peaks,)``.
        """
        table = self.peak_table(absorbers, n)
        return np.array([p[0] for p in table]), np.array([p[1] for p in table])

    def _curves(self, absorbers, f) -> np.ndarray:
        """(n_cases * n_out, n_f) weighted band responses, dimensionless: every output of
        every load case, each case per its largest force (row ``case * n_out + output``);
        chatter's signed ``-Re(x / F) k_ref w`` per load case."""
        if self.kind == "chatter":
            from absorber_opt.design.modal_objectives import chatter_curves

            return chatter_curves(self, absorbers, f)
        rows = []
        for c in self.load_cases:
            x, wo = self._measured(*self.response(absorbers, f, c))
            scale = self.gain(f)[None, :] * (self.host.reference_stiffness / c.scale_N)
            rows.append(np.abs(x) * wo[:, None] * scale)
        return np.concatenate(rows, axis=0)

    def peak_table(self, absorbers, n: int = 4000, zooms: int = 10) -> list[tuple]:
        """``(f_hz, value, output, lo_hz, hi_hz)`` of every local maximum of each weighted
        output over the bands: found on an ``n``-point grid, then zoomed (9 points, the
        bracket shrunk 4 times each step) to the continuous maximum; ``lo, hi`` are the
        valleys either side (equal to ``f`` at a band edge).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).
        n : int, optional
            Points per band of the grid that brackets the maxima.
        zooms : int, optional
            9-point zoom steps per maximum.

        Returns
        -------
        list of tuple
            One ``(f_hz, value, row, lo_hz, hi_hz)`` per maximum: its frequency (Hz), the
            weighted response there (dimensionless), the curve's row (``case * n_out +
            output``) and the valleys' frequencies either side (Hz).
        """
        out = []
        for lo, hi in self.bands_hz:
            f = np.linspace(lo, hi, n)
            a = self._curves(absorbers, f)
            rows, inner = [], []  # this band's maxima; the interior ones zoomed together
            for o, y in enumerate(a):
                up = np.r_[True, y[1:] >= y[:-1]]
                down = np.r_[y[:-1] >= y[1:], True]
                for j in np.flatnonzero(up & down):
                    if j in (0, n - 1):
                        rows.append((f[j], y[j], o, f[j], f[j]))
                        continue
                    left = j - 1 - np.argmax(~up[j - 1 :: -1] | (np.arange(j, 0, -1) == 1))
                    right = j + 1 + np.argmax(~down[j + 1 :] | (np.arange(j + 1, n) == n - 1))
                    inner.append((len(rows), o, f[j - 1], f[j + 1]))
                    rows.append([None, None, o, f[max(left, 0)], f[min(right, n - 1)]])
            brackets = [(o, lo_j, hi_j) for _, o, lo_j, hi_j in inner]
            for (i, *_), peak in zip(inner, self._zoom(absorbers, brackets, zooms), strict=True):
                rows[i][:2] = peak
            out += [tuple(r) for r in rows]
        return out

    def _zoom(self, absorbers, brackets, steps: int) -> list[tuple[float, float]]:
        """The maximum ``(f_hz, value)`` of output ``o`` in ``[lo, hi]`` for each bracket
        ``(o, lo, hi)`` by repeated 9-point zooming, every bracket's points in one
        evaluation per step (each frequency's response is its own: the same numbers as one
        bracket at a time, in a tenth of the calls)."""
        rows = [o for o, _, _ in brackets]
        box = [(lo, hi) for _, lo, hi in brackets]
        if not box:
            return []
        for _ in range(steps):
            f = np.concatenate([np.linspace(lo, hi, 9) for lo, hi in box])
            a = self._curves(absorbers, f)
            for i, (o, (lo, hi)) in enumerate(zip(rows, box, strict=True)):
                j = int(np.argmax(a[o, 9 * i : 9 * i + 9]))
                h = (hi - lo) / 8.0
                box[i] = (max(f[9 * i + j] - h, lo), min(f[9 * i + j] + h, hi))
        fm = [0.5 * (lo + hi) for lo, hi in box]
        a = self._curves(absorbers, fm)
        return [(float(fm[i]), float(a[o, i])) for i, o in enumerate(rows)]

    # ------------------------------------------------------------------ IPOPT
    # the steps of the refined IPOPT loop, :func:`absorber_opt.design.solvers.ipopt.refined_rounds`
    def ipopt_start(self, x0=None, rtol: float = 1e-6):
        """The IPOPT loop's state, start ``(s, t)`` and rounds: hinf on a 60-point grid a
        band (30 rounds: local reduction at its peaks, exchange if that fails, to ``rtol``),
        h2 on a quadrature graded to the start design (8 rounds), drive in one solve.
        ``x0``: scaled start (default the middle of the box, tunings staggered).

        Parameters
        ----------
        x0 : array_like, optional
            Scaled start, shape ``(n_variables,)``; default
            [`DesignProblem.start`][absorber_opt.design.problem.DesignProblem.start].
        rtol : float, optional
            Relative tolerance of the hinf epigraph level ``t`` (a squared peak) on the
            design's true squared peak.

        Returns
        -------
        state : dict
            The loop's state: the epigraph or quadrature frequencies (Hz), their weights,
            the tracked peaks, the round and, for h2, the rule and its designs.
        x : (numpy.ndarray, None)
            The start ``(s, t)``: the scaled design and no epigraph level yet.
        max_rounds : int
            The most solves: 30 for hinf, 8 for h2, 1 for drive.
        """
        self.check()
        self._done_peak = None  # set by a converged hinf round (ipopt_refine)
        s = self.start() if x0 is None else np.asarray(x0, dtype=float)
        bands = [np.linspace(lo, hi, 60) for lo, hi in self.bands_hz]
        state = {
            "points": np.concatenate(bands or [[]]),
            "weights": None,
            "tracked": [],
            "local": self.kind in EPIGRAPH_KINDS,
            "round": 0,
            "rtol": rtol,
            "memo": {},  # the rounds' differentiated blocks (_blocked_nlp)
        }
        if self.kind in QUADRATURE_KINDS:  # a quadrature graded to the start design, then optima
            state["designs"] = (self.absorbers_at(s),)
            state["rule"] = self.h2_rule(state["designs"])
            state["points"], state["weights"] = state["rule"]
        return state, (s, None), {"hinf": 30, "chatter": 30, "h2": 8, "psd_h2": 8}.get(self.kind, 1)

    def ipopt_prepare(self, state) -> None:
        """Nothing to refuse: the lifted NLP is built afresh each round (hinf's from the
        blocks the solve's earlier rounds differentiated, ``state["memo"]``).

        Parameters
        ----------
        state : dict
            The loop's state (unused).
        """

    def ipopt_solve(self, state, x) -> dict:
        """One IPOPT solve of the lifted NLP on the state from ``x = (s, t)``.

        Parameters
        ----------
        state : dict
            The loop's state ([`ipopt_start`][]).
        x : (numpy.ndarray, float or None)
            The scaled start design and the start epigraph level (hinf; None: the start
            design's squared peak).

        Returns
        -------
        dict
            IPOPT's result: ``s`` (scaled design), ``t`` (hinf level, else None),
            ``lam_x``, ``lam_g`` (multipliers), ``success``, ``status``, ``iterations``
            and ``names`` (each constraint's name).
        """
        points = np.zeros(0) if state["tracked"] else state["points"]
        args = (state["tracked"], state["weights"], state.get("memo"))
        r, names = self._ipopt(points, x[0], x[1], *args)
        return {**r, "names": names}

    def ipopt_refine(self, r, state, x):
        """``(verdict, state, x, status)`` after a solve: a failed tracked round means
        exchange rounds from the last design (or, if its own design's true peak is lower
        than its start's, tracking again from that design); h2's rule re-graded until it
        agrees with the design's converged value within ``H2_RTOL``; hinf done once the
        true peaks are within ``rtol`` of the epigraph, else they join the grid and those
        near the solve's level (`_tracked`, and the band edges) are tracked by local
        reduction (8 rounds at most).

        Parameters
        ----------
        r : dict
            The last solve's result ([`ipopt_solve`][]).
        state : dict
            The state it was solved on.
        x : (numpy.ndarray, float or None)
            The ``(s, t)`` it started from.

        Returns
        -------
        verdict : str
            ``"done"``, ``"failed"`` or ``"again"``.
        state : dict
            The next round's state.
        x : (numpy.ndarray, float or None)
            The next start ``(s, t)``: the polished design and, for another hinf round,
            its true squared peak.
        status : str
            Why another round is needed (empty when done or failed).
        """
        st = {**state, "round": state["round"] + 1}
        if state["tracked"] and not r["success"]:  # a tracked peak was lost, or the cap hit
            losses = state.get("losses", 0) + 1
            st |= {"tracked": [], "local": losses < TRACKING_LOSSES, "losses": losses}
            s = self._polish(r)
            table = self.peak_table(self.absorbers_at(s))
            top = max(self._level(p[1]) for p in table)
            if st["local"] and x[1] is not None and top < x[1]:  # yet lower than its start
                st["tracked"] = self._tracked(table, top, r["t"], state["tracked"])
                return "again", st, (s, top), "tracking stopped short"
            return "again", st, x, "tracking lost a peak"
        s = self._polish(r)
        if self.kind in QUADRATURE_KINDS and r["success"]:  # until the quadrature is exact enough
            ab, designs = self.absorbers_at(s), list(state["designs"])
            gap, rule = self._h2_regraded(ab, state["rule"], designs, self.evaluate(ab), H2_RTOL)
            if gap <= H2_RTOL:
                return "done", st, (s, None), ""
            st |= {"rule": rule, "points": rule[0], "weights": rule[1], "designs": designs}
            return "again", st, (s, None), "h2 quadrature not converged"
        if self.kind not in EPIGRAPH_KINDS or not r["success"]:
            verdict = "done" if r["success"] else "failed"  # drive, on_response: exact
            return verdict, st, (s, x[1]), ""
        table = self.peak_table(self.absorbers_at(s))
        top = max(self._level(p[1]) for p in table)
        if top <= r["t"] + state["rtol"] * abs(r["t"]) and not self._pinned(r, state):
            self._done_peak = (s, max(p[1] for p in table))  # evaluate's, for the Solution
            return "done", st, (s, x[1]), ""
        above = [p[0] for p in table if self._level(p[1]) > r["t"]]
        points = np.concatenate([state["points"], above])
        tracked = self._tracked(table, top, r["t"], state["tracked"])
        tracked = tracked if state["local"] and state["round"] < 8 else []
        st |= {"points": points, "tracked": tracked}
        return "again", st, (s, top), f"{self.kind} not converged"

    def _tracked(self, table: list, top: float, t: float, tracked: Sequence[tuple]) -> list:
        """The peaks of ``table`` ([`peak_table`][]) the next round tracks: those within
        TRACKED_BELOW of the level the solve reached (``t``, or the true squared peak
        ``top`` if lower), the band edges and the peaks the last round tracked
        (`_still_tracked`).

        Why the solve's level and not the top: a grid misses peaks between its points, and
        the design's top can stand far above the level its other peaks were pressed to
        (32 absorbers on the tail boom: 12 of 16 peaks at the grid's 2.41, the top 3.12).
        Chosen within 20 % of the top, those 12 went untracked and rose unseen between the
        fixed points (to 75): two lost rounds, then exchange rounds that had not converged
        after 600 s. Every peak at the level: converged in 4 rounds.

        Parameters
        ----------
        table : list of tuple
            The design's peaks, ``(f_hz, value, row, lo_hz, hi_hz)``.
        top : float
            Their largest epigraph level (a squared peak for hinf), dimensionless.
        t : float
            The epigraph level the solve reached, dimensionless.
        tracked : sequence of tuple
            The peaks the solve tracked.

        Returns
        -------
        list of tuple
            The rows of ``table`` to track, in its order.
        """
        floor = min(top, t)
        floor -= TRACKED_BELOW * abs(floor)
        return [
            p
            for p in table
            if self._level(p[1]) >= floor or p[3] == p[4] or _still_tracked(p, tracked)
        ]

    def _pinned(self, r, state) -> bool:
        """Whether a tracked peak's frequency ended held at one of its valleys (its ``nu``
        bound active): the valleys are no constraint of the problem, so that design is no
        optimum (two load cases on the test beam: 2.381 reported, a step of 1e-4 lowered it)."""
        at = len(self.variables) + 1 + np.cumsum([0, *map(self._peak_size, state["tracked"])])
        nu = [i for i, p in zip(at, state["tracked"], strict=False) if p[4] > p[3]]
        return bool(nu) and float(np.max(np.abs(r["lam_x"][nu]))) > 1e-6 * (1 + abs(r["t"]))

    def ipopt_solution(self, r, x, ok: bool, status: str, iterations: int, wall: float):
        """The Solution of the loop's last solve ``r`` and design ``x = (s, t)``.

        Parameters
        ----------
        r : dict
            The last solve's result ([`ipopt_solve`][]): its multipliers give the active
            stroke and mass limits.
        x : (numpy.ndarray, float or None)
            The final scaled design and epigraph level.
        ok : bool
            Whether the loop converged.
        status : str
            The loop's status message.
        iterations : int
            IPOPT iterations over every round.
        wall : float
            Wall time of the loop, s.

        Returns
        -------
        Solution
            The ``"ipopt"`` solution, with the active stroke and mass constraints and
            their sensitivities.
        """
        active = self._active(x[0], r, r["names"])
        # the peak the last hinf round measured at this design: evaluate's own value
        done, self._done_peak = getattr(self, "_done_peak", None), None
        same = done is not None and np.array_equal(done[0], x[0])
        return solution(
            self,
            "ipopt",
            x[0],
            success=ok,
            status=status,
            iterations=iterations,
            wall_time_s=wall,
            active_constraints=active,
            objective=done[1] if same else None,
        )

    # ------------------------------------------------------------------ penalty method
    #: cycles of the penalty method (its hinf grid grows each cycle)
    penalty_cycles = 30

    def penalty_start(self, x0=None) -> tuple[np.ndarray, object, float, float]:
        """[`DesignProblem.penalty_start`][] on this host: the state is hinf's grid (60
        points a band), h2's quadrature rule and the designs it is graded to, or None.

        Parameters
        ----------
        x0 : array_like, optional
            Scaled start, shape ``(n_variables,)``, clipped into ``[0, 1]``; default
            [`DesignProblem.start`][absorber_opt.design.problem.DesignProblem.start].

        Returns
        -------
        z : numpy.ndarray
            The first point: ``s``, or ``(s, 1)`` for hinf (the level ``t / t_0``).
        state : numpy.ndarray or tuple or None
            hinf's grid (Hz), h2's ``(rule, designs)``, or None for drive.
        f0 : float
            Scale of F: the start design's objective (1 for hinf).
        t0 : float
            Scale of the hinf epigraph level: the start's squared peak (1 otherwise).
        """
        self.check()
        s = self.start() if x0 is None else np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
        absorbers = self.absorbers_at(s)
        f = self.evaluate(absorbers)
        scale = abs(f) if math.isfinite(f) and f != 0 else 1.0
        if self.kind in EPIGRAPH_KINDS:
            grid = np.concatenate([np.linspace(lo, hi, 60) for lo, hi in self.bands_hz])
            return np.append(s, 1.0), grid, 1.0, self._level(scale)
        quadrature = self.kind in QUADRATURE_KINDS
        state = (self.h2_rule([absorbers]), (absorbers,)) if quadrature else None
        return s, state, scale, 1.0

    def penalty_terms(self, state, f0: float, t0: float):
        """[`DesignProblem.penalty_terms`][] of the eliminated NLP (`_nlp`): its
        stroke, mass and (hinf, per ``t0``) epigraph rows, each of order one.

        Parameters
        ----------
        state : numpy.ndarray or tuple or None
            The objective's state ([`penalty_start`][]).
        f0 : float
            Scale of F (dimensionless).
        t0 : float
            Scale of the hinf epigraph level (a squared peak).

        Returns
        -------
        z : casadi.MX
            The variables: ``s``, and for hinf the scaled level ``t / t_0``.
        scaled : casadi.MX
            ``F / F_0``, or ``t / t_0`` for hinf.
        F : casadi.MX
            The objective itself (hinf: the squared level ``t``).
        g : casadi.MX
            The constraints ``g <= 0`` as one column (stroke, mass, hinf epigraph rows).
        """
        if self.kind in EPIGRAPH_KINDS:
            x, f, g, _ = self._nlp(state, t0=t0)
            return x, f, f * t0, g
        rule = state[0] if self.kind in QUADRATURE_KINDS else (None, None)
        x, f, g, _ = self._nlp(rule[0], rule[1])
        return x, f / f0, f, g

    def penalty_assess(self, z, optimised: float, state, gtol: float):
        """[`DesignProblem.penalty_assess`][] on this host: hinf's true peaks above the
        epigraph join the grid; h2's rule is re-graded until it agrees with the converged
        value within ``H2_RTOL``.

        Parameters
        ----------
        z : numpy.ndarray
            A penalty cycle's point (``s``, then hinf's scaled level).
        optimised : float
            The F the cycle minimised there (hinf: the squared epigraph level).
        state : numpy.ndarray or tuple or None
            The state it was minimised on.
        gtol : float
            Relative tolerance of the hinf epigraph's gap.

        Returns
        -------
        PenaltyVerdict
            The true objective, the largest violation, hinf's relative gap
            ``(peak^2 - t) / t``, whether the cycle may stop, and the state (refined or
            the same object).
        """
        from absorber_opt.design.problem import PenaltyVerdict

        s = z[: len(self.variables)]
        absorbers = self.absorbers_at(s)
        gap, trusted = 0.0, True
        if self.kind in EPIGRAPH_KINDS:
            fp, ap = self.peaks(absorbers)
            f, level = float(ap.max()), self._level(ap)
            gap = max(0.0, (self._level(f) - optimised) / max(abs(optimised), 1e-300))
            trusted = gap <= gtol
            if (new := fp[level > optimised]).size:
                state = np.concatenate([state, new])
        else:
            f = self.evaluate(absorbers)
        if self.kind in QUADRATURE_KINDS:
            designs = list(state[1])
            rgap, rule = self._h2_regraded(absorbers, state[0], designs, f, H2_RTOL)
            if not (trusted := rgap <= H2_RTOL):
                state = (rule, tuple(designs))
        viol = max(0.0, self.constraint_violation(s))
        return PenaltyVerdict(f, viol, gap, trusted, state)

    def _polish(self, r) -> np.ndarray:
        """The design put exactly on its active bounds (see ``solvers.base.polish``),
        unless that breaks a bound, a stroke or a mass limit."""
        from absorber_opt.design.solvers.base import polish

        return polish(self, r["s"], r["lam_x"][: len(self.variables)])

    def violation(self, absorbers) -> float:
        """Largest relative excess of the stroke and mass limits (<= 0 when feasible).

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per added absorber (at the points of ``at``).

        Returns
        -------
        float
            ``max(|stroke| / stroke_m, total mass / total_mass_kg) - 1`` over every load
            case's frequencies (-); 0.0 without such limits.
        """
        v = -math.inf
        if self.stroke_m is not None:
            for c in self.load_cases:
                _, st = self.response(absorbers, c.frequencies_hz, c)
                v = max(v, float(np.abs(st).max()) / self.stroke_m - 1.0)
        if self.total_mass_kg is not None:
            v = max(v, sum(a.total_mass for a in absorbers) / self.total_mass_kg - 1.0)
        return v if v > -math.inf else 0.0

    def _nlp(self, points_hz, weights_hz=None, t0: float = 1.0):
        """The eliminated NLP (the penalty method's) in CasADi: ``(x, f, g, names)``; the
        per-frequency response is one
        [`point_function`][absorber_opt.design.modal_host.point_function] mapped over each grid (for
        h2 the quadrature ``points_hz``, ``weights_hz``); hinf's level ``x[-1]`` and its
        epigraph rows per ``t0``."""
        import casadi as cs

        nvar = len(self.variables)
        hinf = self.kind in EPIGRAPH_KINDS
        x = cs.MX.sym("x", nvar + (1 if hinf else 0))
        ma, ca, ka = self.physical([x[j] for j in range(nvar)])
        links = self.links([x[j] for j in range(nvar)])  # None: TMDs and grounded TMDIs
        extras = [] if links is None else [0.0 if ln is None else ln[1] for ln in links]
        if self._to() is not None:  # the inertances of the inerters to other points
            qs = self.quantities([x[j] for j in range(nvar)])
            extras += [qq.get("inertance_ratio", 0.0) * self.host_mass for qq in qs]
        a = cs.vertcat(*ma, *ca, *ka, *extras)
        k = self.host.reference_stiffness
        fun = self._point_function()
        f, g, names = 0, [], []
        user = self._on_response  # its own expression, below
        band = self.kind != "drive" and not user  # every load case over the bands
        for ci, c in enumerate(self.load_cases):
            grid = tuple(points_hz) if band else c.frequencies_hz
            o2, st2 = self._mapped(fun, a, c, grid)
            o2, wo = self._measured(o2, st2)
            scale2 = (k / c.scale_N) ** 2
            if self.kind == "chatter":
                g.append(chatter_penalty_rows(self, a, c, grid) / t0 - x[nvar])
                names += [("epigraph", fk) for fk in grid]
            elif hinf:  # column-major: every output at each frequency in turn
                g.append(cs.vec(o2 * cs.DM(wo**2 * scale2 / t0)) - x[nvar])
                names += [("epigraph", fk) for fk in grid for _ in wo]
            elif band:
                sq = cs.mtimes(cs.DM(wo**2 * scale2).T, o2)
                f = f + self._h2_scale() * cs.mtimes(sq, cs.DM(weights_hz))
            elif not user:
                amps = cs.sqrt(o2) * (k / c.scale_N)
                f = f + cs.mtimes(cs.mtimes(cs.DM(wo).T, amps), cs.DM(c.weights))
            if self.stroke_m is not None:
                if band:
                    st2 = self._mapped(fun, a, c, c.frequencies_hz)[1]
                g.append(cs.vec(st2) / self.stroke_m**2 - 1.0)
                names += [
                    ("stroke", j, ci, fk) for fk in c.frequencies_hz for j in range(len(self.at))
                ]
        if hinf:
            f = x[nvar]
        if user:
            f = on_response_expression(self, a, ma, ca, ka)
        if self.total_mass_kg is not None:
            q = self.quantities([x[j] for j in range(nvar)])
            g.append(self.added_mass_ratio(q) * self.host_mass / self.total_mass_kg - 1.0)
            names.append(("mass",))
        return x, f, (cs.vertcat(*g) if g else cs.MX(0, 1)), names

    def _point_function(self):
        from absorber_opt.design.modal_host import point_function

        devices, to = self._devices(), self._to()
        key = (len(self._points()), len(self._outs()[0]), tuple(self._idx()))
        key += (None if devices is None else tuple(devices), None if to is None else tuple(to))
        if getattr(self, "_fun_key", None) != key:  # cached: built once per problem shape
            self._fun, self._fun_key = point_function(*key[:3], devices, to), key
        return self._fun

    def _mapped(self, fun, a, case: LoadCase, freqs):
        """Squared outputs (n_out, n_f) and strokes (n_abs, n_f) on a grid, CasADi MX."""
        import casadi as cs

        from absorber_opt.design.modal_host import pack_receptances

        n = len(freqs)
        h = pack_receptances(self._H(case, np.asarray(freqs, float)))
        w = cs.DM(TWO_PI * np.asarray(freqs, float)).T
        return fun.map(n)(cs.repmat(a, 1, n), w, cs.DM(h))

    def _ipopt(self, points_hz, s0, t0=None, tracked=(), weights_hz=None, memo=None):
        """One IPOPT solve of the lifted NLP from the design ``s0`` (and epigraph ``t0``),
        hinf on the grid ``points_hz`` and at the ``tracked`` peaks (``memo``: see
        `_blocked_nlp`)."""
        import casadi as cs

        from absorber_opt.design.solvers.base import DEFAULT_OPTIONS
        from absorber_opt.design.solvers.peak_tracking import WARM_OPTIONS

        nvar = len(self.variables)
        if len(tracked) and not len(points_hz):
            points_hz = self._tracking_grid()
        nlp = self._lifted_nlp(points_hz, s0, t0, tracked, weights_hz, memo)
        # AMD ordering: the lifted KKT systems factorise ~5 times faster than with MUMPS's
        # automatic choice (measured on the tail boom, 8 absorbers)
        opts = dict(DEFAULT_OPTIONS) | {"ipopt.mumps_pivot_order": 0}
        if len(tracked):  # started from the last round's design: warm, and capped
            opts |= WARM_OPTIONS | TIED_START | {"ipopt.max_resto_iter": 0}
        opts |= self.options
        if len(tracked):  # a user's max_iter lowers a tracked round's cap, never raises it
            opts["ipopt.max_iter"] = min(TRACKED_ITERATIONS, opts["ipopt.max_iter"])
        if "derivatives" in nlp:  # built by blocks (_blocked_nlp)
            opts |= nlp["derivatives"]
        elif any(n[0] in DERIVATIVE_ROWS for n in nlp["names"]):
            opts["hess_lag"] = _hessian_without(nlp["nlp"], nlp["names"], self.linked)
        solver = cs.nlpsol("modal", "ipopt", nlp["nlp"], opts)
        args = {k: nlp[k] for k in ("x0", "lbx", "ubx")}
        if nlp["lbg"].size:
            args |= dict(lbg=nlp["lbg"], ubg=np.zeros(nlp["lbg"].size))
        r = solver(**args)
        st = solver.stats()
        x = np.array(r["x"]).ravel()
        out = {
            "s": x[:nvar],
            "t": x[nvar] if self.kind in EPIGRAPH_KINDS else None,
            "lam_x": np.array(r["lam_x"]).ravel(),
            "lam_g": np.array(r["lam_g"]).ravel(),
            "success": bool(st["success"]),
            "status": str(st["return_status"]),
            "iterations": int(st["iter_count"]),
        }
        return out, nlp["names"]

    def _tracking_grid(self) -> np.ndarray:
        """Fixed epigraph points (Hz) beside the tracked peaks: TRACKING_GRID per band."""
        return np.concatenate([np.linspace(lo, hi, TRACKING_GRID) for lo, hi in self.bands_hz])

    def _lifted_nlp(self, points_hz, s0, t0=None, tracked=(), weights_hz=None, memo=None) -> dict:
        """The NLP with the coupled response lifted: at every frequency the attachment-point
        and output displacements are variables tied by the coupled equations, linear in
        them ([`lifted_point`][absorber_opt.design.modal_host.lifted_point]): no symbolic solve, and
        derivatives that grow gently with the number of absorbers.

        hinf also at the ``tracked`` peaks of [`peak_table`][] (local reduction: see
        `_peak_constraints`); h2 as the quadrature ``points_hz``, ``weights_hz``
        ([`h2_rule`][]). Returns ``nlp`` (CasADi SX), start ``x0``, bounds,
        ``lbg`` (``ubg`` = 0) and the name of each constraint.
        """
        import casadi as cs

        if self.kind == "hinf":
            return self._blocked_nlp(points_hz, s0, t0, tracked, memo)
        if self._on_response:  # its own expression: the eliminated NLP
            return on_response_nlp(self, s0)
        nvar, hinf = len(self.variables), self.kind in EPIGRAPH_KINDS
        s = cs.SX.sym("s", nvar)
        t = cs.SX.sym("t", 1 if hinf else 0)
        # a grounded TMDI is the TMD of mass ratio mu + beta (its tuning and damping too)
        q = self.dynamic_quantities([s[j] for j in range(nvar)])
        absorbers0 = self.absorbers_at(s0)
        z, z0, g, lbg, names, f = self._grid_rows(q, t, points_hz, weights_hz, absorbers0)
        px, px0, plb, pub = cs.SX(0, 1), np.zeros(0), np.zeros(0), np.zeros(0)
        if hinf:
            f = t
            t0 = max(self._level(self.evaluate(absorbers0)), 0.0) if t0 is None else t0
            if tracked:
                px, px0, plb, pub, gp, kinds = self._peak_constraints(q, t, tracked, absorbers0)
                g += gp
                names += kinds
                lbg.append(np.array(_peak_lbg(kinds)))
        if self.total_mass_kg is not None:
            added = self.added_mass_ratio(self.quantities([s[j] for j in range(nvar)]))
            g.append(added * self.host.reference_mass / self.total_mass_kg - 1.0)
            names.append(("mass",))
            lbg.append(np.array([-math.inf]))
        x = cs.vertcat(s, t, px, *z)
        x0 = np.concatenate([np.asarray(s0, float), [t0] if hinf else [], px0, *z0])
        n_free = sum(v.size for v in z0)
        lbx = np.concatenate(
            [np.zeros(nvar), [0.0] if hinf else [], plb, np.full(n_free, -math.inf)]
        )
        ubx = np.concatenate(
            [np.ones(nvar), [math.inf] if hinf else [], pub, np.full(n_free, math.inf)]
        )
        gg = cs.vertcat(*g) if g else cs.SX(0, 1)
        return {
            "nlp": {"x": x, "f": f, "g": gg},
            "x0": x0,
            "lbx": lbx,
            "ubx": ubx,
            "lbg": np.concatenate(lbg) if lbg else np.zeros(0),
            "names": names,
        }

    def _blocked_nlp(self, points_hz, s0, t0=None, tracked=(), memo=None) -> dict:
        """hinf's lifted NLP of `_lifted_nlp` (the same variables, rows and order) built by
        blocks, as the 1-DOF peak tracking builds its own: each grid's equalities and
        epigraph (or stroke) rows are one small SX Function of one frequency's variables
        (`_grid_functions`), differentiated once and mapped over the grid; the tracked
        peaks and the mass budget one more, with the exact Hessian (`_peak_function`;
        the SX build's `_hessian_without` leaves the derivative rows out). The NLP is
        MX, its ``jac_g`` and ``hess_lag`` (``derivatives``) assembled from the blocks.
        ``memo`` (a dict, one solve's) keeps the differentiated blocks for the next
        rounds, which build the same ones.

        Why: built as one SX graph, each round's derivatives cost that graph times their
        colours: the one-mode TMDI of ``absorber_opt.bench.devices`` spent about 70 ms
        per solve in ``nlpsol`` builds and 11 ms in ``_hessian_without`` (its IPOPT
        iterations about 60 ms), blocks about 7 and 0 ms; the solve went from about twice
        the TMD's cost to 1.6x, and the tail boom's 8 TMDs from 4.0 s to 1.7 s CPU,
        the optima equal to 1e-14.
        """
        import casadi as cs

        from absorber_opt.design.solvers.peak_tracking import _Block, _derivatives, block_functions

        nvar = len(self.variables)
        absorbers0 = self.absorbers_at(s0)
        t0 = max(self._level(self.evaluate(absorbers0)), 0.0) if t0 is None else t0
        memo = {} if memo is None else memo
        grids = self._grid_starts(points_hz, absorbers0)
        n_px = sum(self._peak_size(p) for p in tracked)
        first = nvar + 1 + n_px
        x = cs.MX.sym("x", first + sum(g[-1].size for g in grids))
        rest = self._rest_blocks(x, tracked, absorbers0, memo)
        blocks, names, lbg = [], [], []
        for ci, role, freqs, nums, z0 in grids:
            n = len(freqs)
            n_z = z0.size // n
            z = cs.reshape(x[first : first + z0.size], n_z, n)
            args = [x[:nvar], x[nvar], z, *[cs.DM(v) for v in nums]]
            at = first + np.arange(z0.size).reshape(n, n_z)
            idx = np.hstack([np.tile(np.arange(nvar + 1), (n, 1)), at])
            if ("grid", ci, role) not in memo:
                funs = self._grid_functions(ci, role)
                memo["grid", ci, role] = [block_functions(f, 3) for f in funs]
            blocks += [_Block(f, args, idx, 3) for f in memo["grid", ci, role]]
            kinds: list[tuple] = [("equality",)] * (n_z * n)
            if role == "epigraph":
                kinds += [("epigraph", fk) for fk in freqs for _ in self._weights()]
            else:
                kinds += [("stroke", j, ci, fk) for fk in freqs for j in range(len(self.at))]
            names += kinds
            lbg += [np.zeros(n_z * n), np.full(len(kinds) - n_z * n, -math.inf)]
            first += z0.size
        blocks += rest["blocks"]
        names += rest["names"]
        lbg.append(np.array(rest["lbg"]))
        px0, plb, pub = (np.concatenate(rest[k] or [np.zeros(0)]) for k in ("x0", "lbx", "ubx"))
        x0 = np.concatenate([np.asarray(s0, float), [t0], px0, *[g[-1] for g in grids]])
        inf = np.full(x.numel() - nvar - 1 - n_px, math.inf)
        return {
            "nlp": {"x": x, "f": x[nvar], "g": cs.vertcat(*[b.g for b in blocks])},
            "x0": x0,
            "lbx": np.concatenate([np.zeros(nvar), [0.0], plb, -inf]),
            "ubx": np.concatenate([np.ones(nvar), [math.inf], pub, inf]),
            "lbg": np.concatenate(lbg),
            "names": names,
            "derivatives": _derivatives(x, blocks),
        }

    def _peak_size(self, peak: tuple) -> int:
        """How many variables a tracked ``peak`` adds (`_peak_rows`)."""
        n_z = 2 * (len(self._points()) + 1)
        return 1 + 3 * n_z if peak[4] > peak[3] else n_z

    def _rest_blocks(self, x, tracked, absorbers0, memo: dict) -> dict:
        """The blocks of `_blocked_nlp` past its grids: the tracked peaks, each run of
        peaks of one shape (curve, moving or a band edge) one `_peak_function` mapped
        over it, then the mass budget; with the peaks' variables ``px`` (start ``x0``,
        bounds), the rows' names and lower bounds."""
        import casadi as cs

        from absorber_opt.design.solvers.peak_tracking import _Block

        nvar = len(self.variables)
        out: dict[str, list] = {k: [] for k in ("blocks", "names", "lbg", "x0", "lbx", "ubx")}
        first, runs = nvar + 1, list[tuple]()
        for peak in tracked:  # runs of one shape, in order: the rows keep theirs
            shape = (peak[2], peak[4] > peak[3])
            if runs and runs[-1][0] == shape:
                runs[-1][1].append(peak)
            else:
                runs.append((shape, [peak]))
        for (row, moving), peaks in runs:
            if ("peak", row, moving) not in memo:
                memo["peak", row, moving] = self._peak_function(row, moving)
            funs = memo["peak", row, moving]
            n_loc, k = funs[0].size1_in(2), len(peaks)
            args = [x[:nvar], x[nvar], cs.reshape(x[first : first + n_loc * k], n_loc, k)]
            args.append(cs.DM([[p[3] for p in peaks], [p[4] for p in peaks]]))
            at = first + np.arange(n_loc * k).reshape(k, n_loc)
            idx = np.hstack([np.tile(np.arange(nvar + 1), (k, 1)), at])
            out["blocks"].append(_Block(funs, args, idx, 3))
            keys = ("names", "lbg", "x0", "lbx", "ubx")
            for key, part in zip(keys, self._peak_numbers(absorbers0, peaks), strict=True):
                out[key] += part
            first += n_loc * k
        if self.total_mass_kg is not None:
            sl = cs.SX.sym("s", nvar)
            added = self.added_mass_ratio(self.quantities([sl[j] for j in range(nvar)]))
            row = added * self.host.reference_mass / self.total_mass_kg - 1.0
            fun = cs.Function("modal_mass", [sl], [row])
            out["blocks"].append(_Block(fun, [x[:nvar]], np.arange(nvar)[None, :], 1))
            out["names"].append(("mass",))
            out["lbg"].append(-math.inf)
        return out

    def _peak_numbers(self, absorbers0, peaks) -> tuple[list, list, list, list, list]:
        """``(names, lbg, x0, lbx, ubx)`` of a run of tracked ``peaks`` of one shape
        (`_rest_blocks`), lists to extend by, their starts at the design ``absorbers0``."""
        names: list[tuple] = []
        lbg: list[float] = []
        x0: list = []
        lbx: list = []
        ubx: list = []
        for peak, (px0, plb, pub) in zip(peaks, self._peak_starts(absorbers0, peaks), strict=True):
            moving = peak[4] > peak[3]
            kinds = self._peak_kinds(peak[0], px0[1].size, moving)
            names += kinds
            lbg += _peak_lbg(kinds)
            x0, lbx, ubx = x0 + px0, lbx + plb, ubx + pub
        return names, lbg, x0, lbx, ubx

    def _peak_function(self, row: int, moving: bool) -> tuple:
        """A tracked peak's rows (`_peak_rows`) as an SX Function of ``(s, t, px, lohi)``
        (the design, the epigraph level, the peak's variables, its valleys in Hz),
        differentiated (``peak_tracking.block_functions``) with the exact Hessian: every
        row, the derivative rows included.

        Why not `_hessian_without`'s: its Hessian is exact only where the derivative rows'
        multipliers vanish, at a solution. A round whose peaks must move far is not near
        one: 32 absorbers on the tail boom, its 16 tracked peaks 0.02-1 % above their
        valleys, reached t = 2.4327 in 20 iterations and then stalled at an infeasibility
        of 1e-2 in a tracked peak's second-derivative rows (its frequency jumping across
        its valleys) until the 150-iteration cap, for an exchange round and a third
        tracked round. With these rows: 41 and 34 iterations, the same optimum. The cost:
        a Hessian block about 9 times longer (16 absorbers: about 0.25 s more a solve).
        """
        import casadi as cs

        from absorber_opt.design.solvers.peak_tracking import block_functions

        nvar = len(self.variables)
        s, t, lohi = cs.SX.sym("s", nvar), cs.SX.sym("t"), cs.SX.sym("lohi", 2)
        q = self.dynamic_quantities([s[j] for j in range(nvar)])
        v, rows = self._peak_rows(q, t, row, moving, lohi[0], lohi[1])
        px = cs.vertcat(*v)
        fun = cs.Function("modal_peak", [s, t, px, lohi], [cs.vertcat(*rows)])
        return block_functions(fun, 3)

    def _grid_starts(self, points_hz, absorbers0) -> list:
        """The grids of `_blocked_nlp`: per load case the epigraph on ``points_hz`` and
        the stroke rows on its frequencies, each ``(case index, role, frequencies (Hz),
        (h, w, r), z0)`` (`_grid_numbers`)."""
        out = []
        for ci, c in enumerate(self.load_cases):
            grids = [("epigraph", points_hz)] if len(points_hz) else []
            if self.stroke_m is not None:
                grids.append(("stroke", c.frequencies_hz))
            for role, freqs in grids:
                freqs = np.asarray(freqs, float)
                h, w, r, z0 = self._grid_numbers(c, freqs, absorbers0)
                out.append((ci, role, freqs, (w, r, h), z0))
        return out

    def _grid_functions(self, ci: int, role: str):
        """One frequency's rows of a lifted grid of load case ``ci``, two SX Functions of
        ``(s, t, z, w, r, h)`` (the design, the epigraph level, the lifted variables, the
        frequency in rad/s and per ``w_1``, the packed receptances): its equalities, and
        its epigraph rows (``role`` ``"epigraph"``) or stroke rows (``"stroke"``), as
        `_grid_rows` writes them."""
        import casadi as cs

        fun = self._lifted_function()
        nvar = len(self.variables)
        syms = [cs.SX.sym("s", nvar), cs.SX.sym("t"), cs.SX.sym("z", fun.size1_in(1))]
        syms += [cs.SX.sym("w"), cs.SX.sym("r"), cs.SX.sym("h", fun.size1_in(4))]
        s, t, z, w, r, h = syms
        qv = self._coupling_vector(self.dynamic_quantities([s[j] for j in range(nvar)]))
        eq, y2, st2 = fun(qv, z, w, r, h)
        if role == "epigraph":
            y2, wo = self._measured(y2, st2)
            rows = y2 * cs.DM(wo**2) - t
        else:
            c, k = self.load_cases[ci], self.host.reference_stiffness
            rows = st2 * (c.scale_N / k / self.stroke_m) ** 2 - 1.0
        return (
            cs.Function("modal_equalities", syms, [eq]),
            cs.Function(f"modal_{role}", syms, [rows]),
        )

    def _grid_rows(self, q, t, points_hz, weights_hz, absorbers0):
        """The lifted grids of every load case: ``(z, z0, g, lbg, names, f)``, the variables
        and their start (in z's order, see `_grid_numbers`), the constraints
        with lower bounds and names, and the objective (drive, h2; hinf's and chatter's
        epigraph rows use ``t``)."""
        import casadi as cs

        hinf, k = self.kind in EPIGRAPH_KINDS, self.host.reference_stiffness
        qv = self._coupling_vector(q)
        z, z0, g, lbg, names, f = [], [], [], [], [], 0
        for ci, c in enumerate(self.load_cases):
            grids = [("epigraph", points_hz)] if hinf and len(points_hz) else []
            if self.kind in QUADRATURE_KINDS:
                grids.append(("h2", points_hz))
            elif self.kind == "drive":
                grids.append(("drive", c.frequencies_hz))
            if self.stroke_m is not None:
                grids.append(("stroke", c.frequencies_hz))
            for role, freqs in grids:
                freqs = np.asarray(freqs, float)
                zc, z0c, eq, y2, st2 = self._lifted_grid(qv, c, freqs, absorbers0)
                y2, wo = self._measured(y2, st2)
                z.append(zc)
                z0.append(z0c)
                g.append(eq)
                lbg.append(np.zeros(eq.numel()))
                names += [("equality",)] * eq.numel()
                if role == "epigraph" and self.kind == "chatter":  # linear in the output
                    g.append(chatter_grid_rows(self, zc, len(freqs), t, c))
                    names += [("epigraph", fk) for fk in freqs]
                elif role == "epigraph":  # column-major: every output at each frequency
                    g.append(cs.vec(y2 * cs.DM(wo**2)) - t)
                    names += [("epigraph", fk) for fk in freqs for _ in wo]
                elif role == "h2":
                    sq = cs.mtimes(cs.DM(wo**2).T, y2)
                    f = f + self._h2_scale() * cs.mtimes(sq, cs.DM(weights_hz))
                    continue
                elif role == "drive":
                    amps = cs.mtimes(cs.DM(wo).T, cs.sqrt(y2))
                    f = f + cs.mtimes(amps, cs.DM(c.weights))
                    continue
                else:
                    g.append(cs.vec(st2) * (c.scale_N / k / self.stroke_m) ** 2 - 1.0)
                    names += [("stroke", j, ci, fk) for fk in freqs for j in range(len(self.at))]
                lbg.append(np.full(g[-1].numel(), -math.inf))
        return z, z0, g, lbg, names, f

    def _peak_constraints(self, q, t, tracked, absorbers0):
        """Local reduction of the hinf epigraph at tracked peaks.

        Each interior peak ``(f, value, output, lo, hi)`` of [`peak_table`][] gets a
        frequency variable ``f = lo + (hi - lo) nu`` with ``nu in [0, 1]`` (its valleys),
        the lifted response there ([`lifted_point`][absorber_opt.design.modal_host.lifted_point] on
        receptances written at the symbolic frequency) and its derivative in ``nu`` (the
        derivative of the equalities), the stationarity ``Re(conj(y) dy/dnu) = 0`` and
        ``|y|^2 <= t``; a band edge (``lo == hi``) gets no frequency variable
        (`_peak_rows`, `_peak_starts`).

        Returns ``(x, x0, lbx, ubx, constraints, names)`` of the added variables and rows.
        """
        import casadi as cs

        xs, x0, lbx, ubx, g, kinds = [], [], [], [], [], []
        for peak in tracked:  # each its own curve: _peak_starts takes peaks of one
            moving = peak[4] > peak[3]
            v, rows = self._peak_rows(q, t, peak[2], moving, peak[3], peak[4])
            xs += v
            g += rows
            for acc, part in zip(
                (x0, lbx, ubx), self._peak_starts(absorbers0, [peak])[0], strict=True
            ):
                acc += part
            kinds += self._peak_kinds(peak[0], v[1].numel(), moving)
        return (
            cs.vertcat(*xs),
            np.concatenate(x0),
            np.concatenate(lbx),
            np.concatenate(ubx),
            g,
            kinds,
        )

    @staticmethod
    def _peak_kinds(f_hz: float | None, n_z: int, moving: bool) -> list[tuple]:
        """The names of a tracked peak's rows (`_peak_rows`), its frequency ``f_hz``."""
        kinds: list[tuple] = [("equality",)] * n_z + [("epigraph", f_hz)]
        if moving:
            kinds += [("derivative", 1)] * n_z + [("derivative", 2)] * n_z
            kinds += [("stationary", f_hz), ("curvature", f_hz)]
        return kinds

    def _peak_rows(self, q, t, row: int, moving: bool, lo, hi) -> tuple[list, list]:
        """One tracked peak's variables ``[nu, z, dz, d2z]`` (a band edge, not
        ``moving``: ``[nu, z]`` with ``nu`` empty, at ``lo``) and rows (CasADi SX): its
        lifted equalities, epigraph row and, moving, its derivatives' equalities,
        stationarity and curvature (`_slope_rows`). ``row``: the curve's (load case and
        measured output); ``lo``, ``hi``: its valleys (Hz), numbers or symbols."""
        import casadi as cs

        from absorber_opt.design.modal_host import lifted_point

        names_o, wo = self._outs()[0], self._weights()
        P = self._points()
        w1 = TWO_PI * float(self.host.frequencies_hz[0])
        n_z = 2 * (len(P) + 1)
        ci, o = divmod(row, len(wo))  # the curve's load case and measured row
        c = self.load_cases[ci]
        out = names_o[0 if self.quantity == "stroke" else o]
        load = {p: v / c.scale_N for p, v in c.forces.items()}
        nu = cs.SX.sym("nu") if moving else cs.SX(0, 1)
        w = TWO_PI * ((lo + (hi - lo) * nu) if moving else lo)
        H = self._peak_receptances(c, w, P, out, load)
        z = cs.SX.sym("zp", n_z)
        pairs = [(z[i], z[n_z // 2 + i]) for i in range(n_z // 2)]
        X, Y = pairs[: len(P)], pairs[-1:]
        eq, S = lifted_point(H, w / w1, self._idx(), q, w, X, Y, self._devices(), self._to())
        eq = cs.vertcat(*eq)
        y = S[list(self.outputs)[o]] if self.quantity == "stroke" else None
        v = wo[o] ** 2 * (Y[0][0] ** 2 + Y[0][1] ** 2 if y is None else y[0] ** 2 + y[1] ** 2)
        v = chatter_point_rows(self, c, Y[0])[0] if self.kind == "chatter" else v
        if not moving:
            return [nu, z], [eq, v - t]
        # first and second derivatives in nu: a maximum, not any stationary point
        dz, d2z, rows = self._slope_rows(c, eq, z, nu, y)
        return [nu, z, dz, d2z], [eq, v - t, *rows]

    def _peak_starts(self, absorbers0, peaks) -> list[tuple[list, list, list]]:
        """Tracked ``peaks``' variables (`_peak_rows`) at the design ``absorbers0``, one
        ``(x0, lbx, ubx)`` each (lists to extend by); the derivatives by central
        differences. The peaks share a curve: one evaluation of the design's response at
        all their frequencies (each frequency's response is its own)."""
        ci, o = divmod(peaks[0][2], len(self._weights()))
        assert all(p[2] == peaks[0][2] for p in peaks)
        c, P = self.load_cases[ci], self._points()
        out = self._outs()[0][0 if self.quantity == "stroke" else o]
        f = [(p[0], p[0] - 1e-4 * (p[4] - p[3]), p[0] + 1e-4 * (p[4] - p[3])) for p in peaks]
        z = self._lifted_rows(absorbers0, np.array(f).ravel(), c, P, [out])
        z = np.concatenate([z.real, z.imag]).T * (self.host.reference_stiffness / c.scale_N)
        starts: list[tuple[list, list, list]] = []
        for j, (f_hz, _, _, lo, hi) in enumerate(peaks):
            z0, zm, zp = z[3 * j : 3 * j + 3]
            n_z = z0.size
            if hi == lo:  # a band edge: no frequency variable, no derivatives
                starts.append(
                    ([[], z0], [[], np.full(n_z, -math.inf)], [[], np.full(n_z, math.inf)])
                )
                continue
            h = 1e-4 * (hi - lo)
            x0 = [[(f_hz - lo) / (hi - lo)], z0, (zp - zm) * (hi - lo) / (2 * h)]
            x0.append((zp - 2 * z0 + zm) * ((hi - lo) / h) ** 2)
            lbx = [[0.0], np.full(n_z, -math.inf), np.full(2 * n_z, -math.inf)]
            ubx = [[1.0], np.full(n_z, math.inf), np.full(2 * n_z, math.inf)]
            starts.append((x0, lbx, ubx))
        return starts

    def _slope_rows(self, c: LoadCase, eq, z, nu, y):
        """A moving peak's first and second derivatives in ``nu`` (variables ``dz``,
        ``d2z`` tied by the derivatives of the equalities ``eq``), its stationarity and
        curvature: ``(dz, d2z, rows)``. ``y`` is the measured stroke's (re, im)
        expression, or None for the lifted output itself."""
        import casadi as cs

        n_z = z.numel()
        dz, d2z = cs.SX.sym("dzp", n_z), cs.SX.sym("d2zp", n_z)
        deq = cs.jtimes(eq, cs.vertcat(z, nu), cs.vertcat(dz, 1.0))
        d2eq = cs.jtimes(deq, cs.vertcat(z, nu, dz), cs.vertcat(dz, 1.0, d2z))
        iy = (n_z // 2 - 1, n_z - 1)  # Y's re and im
        if y is None:  # the lifted output: its derivatives are variables
            Y = (z[iy[0]], z[iy[1]])
            stat = sum(Y[m] * dz[iy[m]] for m in range(2))
            curv = sum(dz[i] ** 2 + Y[m] * d2z[i] for m, i in enumerate(iy))
        else:  # a stroke, an expression of the lifted motions and the frequency
            ys = cs.vertcat(*y)
            dy = cs.jtimes(ys, cs.vertcat(z, nu), cs.vertcat(dz, 1.0))
            d2y = cs.jtimes(dy, cs.vertcat(z, nu, dz), cs.vertcat(dz, 1.0, d2z))
            stat = cs.dot(ys, dy)
            curv = cs.dot(dy, dy) + cs.dot(ys, d2y)
        if self.kind == "chatter":  # -w Re(Y u) is linear: its slope and curvature
            d = [(dz[iy[0]], dz[iy[1]]), (d2z[iy[0]], d2z[iy[1]])]
            stat, curv = chatter_point_rows(self, c, *d)
        return dz, d2z, [deq, d2eq, stat, curv]

    def _peak_receptances(self, c: LoadCase, w, P, output: str, load) -> dict:
        """Receptances at a symbolic ``w`` (rad/s) for one tracked peak, times ``k_ref``
        (the load's per its scale): the points' and the output's, as ``_H`` writes them
        (shifted by the support's motion under base excitation, the output times its
        gain)."""
        from absorber_opt.design.modal_host import _Parts, influence, symbolic_receptances

        k = self.host.reference_stiffness
        rows = list(dict.fromkeys([*P, output]))  # the output is often a point
        Hs = symbolic_receptances(self.host, w, rows, load, k)
        io, n_p = rows.index(output), len(P)
        PL, OL = Hs["PL"][:n_p], Hs["PL"][io : io + 1]
        if c.support is not None:  # + r_p x_g k_ref / F, x_g = -a_g / w^2
            c0, inv = complex(-c.base_m_s2 * k / c.scale_N), 1.0 / (w * w)
            x_g = _Parts(c0.real * inv, c0.imag * inv)
            PL = _shifted(PL, influence(P, c.direction), x_g)
            if c.absolute:
                OL = _shifted(OL, influence([output], c.direction), x_g)
        gain = self.gain_at(w)  # the measured quantity's
        return {
            "PL": PL,
            "PP": Hs["PP"][:n_p, :n_p],
            "OL": _scaled(OL, gain),
            "OP": _scaled(Hs["PP"][io : io + 1, :n_p], gain),
        }

    def _lifted_grid(self, qv, case: LoadCase, freqs, absorbers0):
        """Lifted variables ``z`` (their start ``z0`` the design ``absorbers0``'s response,
        in z's order, so that it solves the equalities), equalities, squared
        outputs (n_out, n_f) and squared strokes (n_abs, n_f), dimensionless, of one load
        case on a grid (CasADi SX)."""
        import casadi as cs

        h, w, r, z0 = self._grid_numbers(case, freqs, absorbers0)
        fun = self._lifted_function()
        n = len(freqs)
        z = cs.SX.sym("z", fun.size1_in(1), n)
        eq, y2, st2 = fun.map(n)(cs.repmat(qv, 1, n), z, cs.DM(w), cs.DM(r), cs.DM(h))
        return cs.vec(z), z0, cs.vec(eq), y2, st2

    def _grid_numbers(self, case: LoadCase, freqs, absorbers0):
        """The numbers of one load case's lifted grid: packed receptances (n_h, n_f),
        ``w`` (rad/s) and ``w / w_1`` (1, n_f) each, and the start ``z0`` of its lifted
        variables, frequency by frequency, in z's order."""
        from absorber_opt.design.modal_host import pack_receptances

        P = self._points()
        names_o = self._outs()[0]
        k, scale = self.host.reference_stiffness, case.scale_N
        H = self._H(case, freqs)
        h = pack_receptances(
            {key: v * k / (scale if key in ("PL", "OL") else 1.0) for key, v in H.items()}
        )
        w1 = TWO_PI * float(self.host.frequencies_hz[0])
        x = self._lifted_rows(absorbers0, freqs, case, P, names_o) * (k / scale)
        # in z's order (_lifted_function): points re, im, outputs re, im. Stored X re, Y re,
        # X im, Y im, every solve began off its equalities: 8 absorbers on the tail boom
        # landed on a worse grid optimum and took a round more (164 -> 88 iterations)
        n_p = len(P)
        z0 = np.concatenate([x[:n_p].real, x[:n_p].imag, x[n_p:].real, x[n_p:].imag])
        w = TWO_PI * np.asarray(freqs, float)[None, :]
        return np.asarray(h), w, w / w1, z0.T.ravel()

    def _lifted_function(self):
        """[`lifted_point`][absorber_opt.design.modal_host.lifted_point] as a CasADi SX function
        ``(q, z, w, r, h) -> (equalities, |Y|^2, |stroke|^2)``, built once per shape
        (`_lifted_point_function`)."""
        devices, to = self._devices(), self._to()
        key = (len(self._points()), len(self._outs()[0]), tuple(self._idx()))
        key += (None if devices is None else tuple(devices), None if to is None else tuple(to))
        return _lifted_point_function(*key)

    def _devices(self) -> list | None:
        """Per absorber None or its linked device's name (its link in the coupling); None
        when no absorber is linked (the TMD's coupling, a grounded TMDI by ``mu + beta``)."""
        from absorber_opt.devices import LINKS

        if not self.linked:
            return None
        return [spec.get("device") if spec.get("device") in LINKS else None for spec in self.specs]

    def _coupling_vector(self, q):
        """The absorbers' quantities as the lifted function reads them (CasADi SX column):
        mass ratios, damping ratios, tunings (Hz), then with a linked device each one's
        inertance ratio or loss factor (0 where it has none; a hysteretic damping ratio 0)."""
        import casadi as cs

        keys = ("mass_ratio", "damping_ratio", "tuning_hz")
        if self._devices() is None and self._to() is None:
            return cs.vertcat(*[qj[key] for key in keys for qj in q])
        cols = [qj.get(key, 0.0) for key in keys for qj in q]
        cols += [qj.get("loss_factor", qj.get("inertance_ratio", 0.0)) for qj in q]
        return cs.vertcat(*cols)

    def _idx(self) -> list[int]:
        P = self._points()
        return [P.index(p) for p in self.at]

    def _points(self) -> list[str]:
        """The distinct attachment points, then the inerters' other points (the rows of
        ``X_P``)."""
        return list(dict.fromkeys([*self.at, *(t for t in self.inerter_to if t is not None)]))

    def _to_points(self) -> list[str | None] | None:
        """Per absorber None or its inerter's point; None when no inerter has one."""
        return self.inerter_to if any(t is not None for t in self.inerter_to) else None

    def _to(self) -> list[int | None] | None:
        """``_to_points`` as indices into `_points`."""
        to = self._to_points()
        if to is None:
            return None
        P = self._points()
        return [None if t is None else P.index(t) for t in to]

    def _H(self, case: LoadCase, f_hz) -> dict:
        """Numeric host receptances for `coupled_parts`, frequency (Hz) last."""
        P = self._points()
        names, _ = self._outs()
        L = list(case.forces)
        fvec = np.array([case.forces[p] for p in L])
        h = self.host.receptance
        g = self.gain(f_hz)  # outputs as measured: (w / w_1)^n times the displacement
        PL = np.einsum("plf,l->pf", h(f_hz, P, L), fvec)
        OL = np.einsum("olf,l->of", h(f_hz, names, L), fvec)
        if case.support is not None:  # X_P = y_P + r_P x_g (modal_host's docstring)
            PL = PL + support_motion(*case.support, f_hz, P)
            if case.absolute:
                OL = OL + support_motion(*case.support, f_hz, names)
        return {"PL": PL, "PP": h(f_hz, P, P), "OL": OL * g, "OP": h(f_hz, names, P) * g}

    def _lifted_rows(self, absorbers, f_hz, case: LoadCase, P, names) -> np.ndarray:
        """The lifted unknowns of a design, m, ``(len(P) + len(names), n_f)``: the points'
        ``X_P`` (their absolute motion under base excitation, as ``_H`` shifts them) and
        the outputs' displacements as measured (relative or absolute, times the gain)."""
        x, _ = coupled_response(
            self.host,
            f_hz,
            absorbers,
            self.at,
            case.forces,
            P + names,
            case.support,
            to=self._to_points(),
        )
        if case.support is not None:
            x[: len(P)] += support_motion(*case.support, f_hz, P)
            if case.absolute:
                x[len(P) :] += support_motion(*case.support, f_hz, names)
        x[len(P) :] *= self.gain(f_hz)[None, :]
        return x

    def _active(self, s, r, names) -> tuple[ActiveConstraint, ...]:
        """Active bounds (per their quantities' units), stroke and mass limits (per m and
        per kg), each with d(objective)/d(limit)."""
        from absorber_opt.design.solvers.base import bound_multipliers

        obj_scale = 1.0
        if self.kind == "hinf":
            obj_scale = 1.0 / (2.0 * math.sqrt(max(r["t"], 1e-300)))
        out = list(bound_multipliers(self, s, r["lam_x"], obj_scale))
        for lam, name in zip(r["lam_g"], names, strict=True):
            if abs(lam) < 1e-10 or name[0] not in ("stroke", "mass"):
                continue
            if name[0] == "stroke":  # g = stroke^2/L^2 - 1: dg/dL = -2/L at the bound
                mult = -lam * 2.0 / self.stroke_m * obj_scale
                label = f"absorbers[{name[1]}].stroke <= {self.stroke_m:g} m at {name[3]:g} Hz"
                out.append(ActiveConstraint(label, self.stroke_m, float(mult)))
            else:  # g = m/M - 1: dg/dM = -1/M
                mult = -lam / self.total_mass_kg * obj_scale
                out.append(
                    ActiveConstraint(
                        f"total_mass <= {self.total_mass_kg:g} kg", self.total_mass_kg, float(mult)
                    )
                )
        return tuple(out)


def measured_quantity(response) -> str:
    """The quantity a modal host measures for an objective's response: its one output's,
    with weight 1 (the output points carry the weights,
    [`ModalDesignProblem.set_outputs`][]).

    Parameters
    ----------
    response : Response or None
        The objective's [`Response`][absorber_opt.design.outputs.Response] (None: the
        displacement).

    Returns
    -------
    str
        ``"displacement"``, ``"velocity"``, ``"acceleration"`` (of the host),
        ``"stroke"`` (of the output's absorber ``at``) or ``"force"``.

    Raises
    ------
    ValueError
        One line, for what a modal host cannot measure (never silently designed as the
        displacement): an absorber's own motion, several or weighted outputs.
    """
    if response is None or response.is_default:
        return "displacement"
    (o, *more) = response.outputs
    own_motion = o.at is not None and o.quantity != "stroke"
    if more or own_motion or o.quantity not in MODAL_QUANTITIES or o.weight != 1.0:
        raise ValueError(
            "a modal host measures one quantity (a motion or a mount's force at its "
            "output points, or absorbers' strokes), weighted there (set_outputs): an "
            "absorber's own motion and several or weighted outputs are designed on a "
            "1-DOF host"
        )
    return o.quantity


def _checked_mount(quantity: str, mount) -> tuple[float, float] | None:
    """The force output's mount ``(k N/m, c N s/m)``, checked; None for other quantities."""
    if quantity != "force":
        if mount is not None:
            raise ValueError(f"a mount belongs to the force output, not to {quantity!r}")
        return None
    try:
        k, c = (float(v) for v in mount)
    except (TypeError, ValueError):
        raise ValueError(
            "the force output needs its mount: (stiffness N/m, damping N s/m)"
        ) from None
    if not (math.isfinite(k) and math.isfinite(c) and k > 0 and c >= 0):
        raise ValueError(f"a mount needs stiffness > 0 and damping >= 0, got ({k}, {c})")
    return k, c


@functools.lru_cache(maxsize=32)
def _lifted_point_function(n_p: int, n_o: int, idx: tuple, devices, to):
    """The CasADi function of `ModalDesignProblem._lifted_function` for ``n_p`` points,
    ``n_o`` outputs, absorbers at the points ``idx``, their ``devices`` and inerters ``to``
    (tuples or None): it depends on nothing else, so every problem of one shape (each
    one-mode problem a 1-DOF solve builds) shares it."""
    import casadi as cs

    from absorber_opt.design.modal_host import lifted_point, unpacked_receptances

    n_a = len(idx)
    n_q = 3 if devices is None and to is None else 4
    qv, z = cs.SX.sym("q", n_q * n_a), cs.SX.sym("z", 2 * (n_p + n_o))
    w, r = cs.SX.sym("w"), cs.SX.sym("r")
    hs, H = unpacked_receptances(n_p, n_o)
    q = [
        {"mass_ratio": qv[j], "damping_ratio": qv[n_a + j], "tuning_hz": qv[2 * n_a + j]}
        for j in range(n_a)
    ]
    for j, d in enumerate(devices or ()):  # a linked device's own quantity, 4th column
        if d is not None:
            q[j]["loss_factor" if d == "hysteretic" else "inertance_ratio"] = qv[3 * n_a + j]
    for j, t in enumerate(to or ()):  # a TMDI's inertance ratio, 4th column
        if t is not None:
            q[j]["inertance_ratio"] = qv[3 * n_a + j]

    def pairs(start, count):
        return [(z[start + j], z[start + count + j]) for j in range(count)]

    X, Y = pairs(0, n_p), pairs(2 * n_p, n_o)
    eq, S = lifted_point(H, r, list(idx), q, w, X, Y, devices, to)
    outs = [
        cs.vertcat(*eq),
        cs.vertcat(*[a * a + b * b for a, b in Y]),
        cs.vertcat(*[a * a + b * b for a, b in S]),
    ]
    return cs.Function("lifted_point", [qv, z, w, r, hs], outs)


def _still_tracked(peak: tuple, tracked: Sequence[tuple]) -> bool:
    """Whether ``peak`` (a [`ModalDesignProblem.peak_table`][] row) is one the last round
    tracked: the same curve, its valleys ``[lo, hi]`` (Hz) around a tracked frequency.

    A round's tracked peaks end level at its epigraph; a peak it missed between the fixed
    points can end far above them. Chosen only by their level against that top, they were
    dropped, and the next round held the missed peak alone while they rose unseen (8
    absorbers on the hub's lateral dof: 537, 174, then 1000 iterations and exchange).
    """
    _, _, row, lo, hi = peak
    return lo < hi and any(q[2] == row and lo <= q[0] <= hi for q in tracked)


def _scaled(parts: np.ndarray, g) -> np.ndarray:
    """Receptance entries (objects with ``.real``, ``.imag``) times a real gain ``g``."""
    from absorber_opt.design.modal_host import _Parts

    out = np.empty(parts.shape, dtype=object)
    for i, p in np.ndenumerate(parts):
        out[i] = _Parts(p.real * g, p.imag * g)
    return out


def _shifted(parts: np.ndarray, r: np.ndarray, x_g) -> np.ndarray:
    """Receptance entries plus ``r_i x_g`` (``x_g`` a complex constant over a symbolic
    ``w^2``: ``x_g.real``, ``x_g.imag`` as CasADi expressions)."""
    from absorber_opt.design.modal_host import _Parts

    out = np.empty(parts.shape, dtype=object)
    for i, p in np.ndenumerate(parts):
        out[i] = _Parts(p.real + r[i[0]] * x_g.real, p.imag + r[i[0]] * x_g.imag)
    return out


def _peak_lbg(kinds) -> list[float]:
    """Lower bounds of a tracked peak's rows named ``kinds``: its epigraph and curvature
    rows are ``<= 0``, the others equalities."""
    return [-math.inf if k[0] in ("epigraph", "curvature") else 0.0 for k in kinds]


def _hessian_without(nlp: dict, names, first: bool = False):
    """IPOPT's Hessian of the Lagrangian without the local reduction's derivative rows
    (``first``: with the rows of the first frequency derivative).

    At a solution the multipliers of the stationarity, the curvature and the equalities
    that define the response's frequency derivatives are zero (the peak value is
    stationary in its frequency), so leaving their second derivatives (third and fourth
    derivatives of the response) out keeps the Hessian exact there and IPOPT's local
    convergence intact, at a fraction of the symbolic work. On the way there they are
    not zero: a linked device's response bends more in frequency and design than the
    TMD's, and without the first derivative's rows the one-mode series inerter's tracked
    round took 89 (ordered start: 471) iterations of inertia corrections, with them 19;
    on TMDs (the tail boom) their symbolic work cost more than they saved.
    """
    import casadi as cs

    x, f, g = nlp["x"], nlp["f"], nlp["g"]
    kept = [("derivative", 1)] if first else []
    keep = [i for i, n in enumerate(names) if n[0] not in DERIVATIVE_ROWS or n in kept]
    lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", g.numel())
    lag = lam_f * f + cs.dot(lam_g[keep], g[keep])
    hess = cs.triu(cs.hessian(lag, x)[0])
    return cs.Function(
        "nlp_hess_l",
        [x, cs.SX(0, 1), lam_f, lam_g],
        [hess],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )


def on_undamped_mode(
    host, kind: str, stroke_m, load_cases, bands_hz
) -> tuple[int | None, str] | None:
    """A load frequency or band edge on an undamped retained mode, or None.

    Imported modes often carry no damping; at such a mode's own frequency the modal form
    divides by zero, though the absorbers' response is finite (IPOPT stopped with
    Invalid_Number_Detected), so the problem is refused there in one line.

    Parameters
    ----------
    host : ModalHost
        The retained modes (Hz, damping ratios).
    kind : str
        The objective's kind; its load frequencies count for ``drive`` only, or with a
        stroke limit (where they are evaluated).
    stroke_m : float or None
        The stroke limit, m (None: none).
    load_cases : sequence of LoadCase
        The load cases (frequencies, Hz).
    bands_hz : sequence of (float, float)
        The objective's bands, Hz.

    Returns
    -------
    (int or None, str) or None
        The index of the load case that gives the frequency (None: a band edge) and the
        reason, or None if no frequency falls on one.
    """
    f_r = np.asarray(host.frequencies_hz)[np.asarray(host.damping_ratios) == 0]
    if not f_r.size:
        return None
    if kind != "drive" and stroke_m is None:  # a band objective does not evaluate them
        load_cases = ()
    given: list[tuple[int | None, str, float]] = [
        (i, f"load frequency of case {c.name!r}", f)
        for i, c in enumerate(load_cases)
        for f in c.frequencies_hz
    ]
    given += [(None, "band edge", f) for band in bands_hz for f in band]
    for i, what, f in given:
        on = f_r[np.abs(f_r - f) <= 1e-12 * f_r]
        if on.size:
            return i, (
                f"the {what} {f:g} Hz falls on the undamped mode at {on[0]:.6g} Hz, where the "
                "modal form divides by zero: give the modes damping (the model file's "
                "[damping] ratios) or move the frequency off the mode"
            )
    return None
