"""The design problem, built by verbs: host, absorbers, objective, constraints, solve.

Like CasADi's ``Opti``: one object collects the problem and [`DesignProblem.solve`][]
hands it to a pluggable solver, which returns a [`Solution`][]::

    prob = DesignProblem(host)
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=20.0)
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=40.0)
    prob.minimize(drive([20.0, 40.0]))
    prob.subject_to(total_mass_ratio <= 0.5)
    sol = prob.solve("ipopt")          # or "penalty"

Each absorber has three design quantities: mass ratio ``m_a/m_host`` (-), its own damping
ratio ``c_a/(2 m_a omega_a)`` (-) and tuning frequency ``sqrt(k_a/m_a)/(2 pi)`` (Hz); each is
fixed (a number) or free within bounds (a ``(low, high)`` tuple). Free quantities are scaled
to ``s in [0, 1]`` (``value = low + (high - low) s``) so the solvers see well-scaled,
dimensionless variables.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.objectives import Objective
from absorber_opt.design.result import Solution

ABSORBER_PARAMETERS = ("mass_ratio", "damping_ratio", "tuning_hz")
UNITS = {"mass_ratio": "-", "damping_ratio": "-", "tuning_hz": "Hz"}


@dataclass(frozen=True)
class Variable:
    """A free design quantity of one absorber with its bounds.

    [`DesignProblem.variables`][] lists them; the solvers see each as ``s in [0, 1]``.

    Attributes
    ----------
    absorber : int
        The absorber's index, as [`DesignProblem.add_absorber`][] returned it.
    quantity : str
        The quantity's name, e.g. ``"mass_ratio"``, ``"damping_ratio"``, ``"tuning_hz"``
        or a device's (``"inertance_ratio"``, ``"loss_factor"``, ...).
    low : float
        Lower bound, in the quantity's unit (``UNITS``: - for the ratios, Hz for
        ``tuning_hz``); the scaled variable's 0.
    high : float
        Upper bound, same unit, above ``low``; the scaled variable's 1.
    """

    absorber: int
    quantity: str
    low: float
    high: float

    @property
    def label(self) -> str:
        return f"absorbers[{self.absorber}].{self.quantity}"

    def value(self, s):
        """Physical value from the scaled variable (numbers or CasADi symbols).

        Parameters
        ----------
        s : float, numpy.ndarray or casadi.SX or casadi.MX
            Scaled variable, 0 at ``low`` and 1 at ``high``.

        Returns
        -------
        float, numpy.ndarray or casadi.SX or casadi.MX
            ``low + (high - low) s``, in the quantity's unit (``UNITS``: - or Hz).
        """
        return self.low + (self.high - self.low) * s

    def scaled(self, v: float) -> float:
        """Scaled variable of a physical value (the inverse of [`value`][]).

        Parameters
        ----------
        v : float
            Physical value of the quantity, in its unit (``UNITS``: - or Hz).

        Returns
        -------
        float
            ``(v - low) / (high - low)``: 0 at ``low``, 1 at ``high`` (outside [0, 1]
            when ``v`` is out of bounds).
        """
        return (v - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class MassBudget:
    """``sum of mass ratios <= limit``: the total added mass per host mass.

    ``prob.subject_to(total_mass_ratio <= limit)`` builds one.

    Parameters
    ----------
    limit : float
        The largest total added mass ratio (-): the absorbers' mass ratios plus their
        flywheel masses over the host mass; positive.
    """

    limit: float


class _TotalMassRatio:
    """Symbol for ``prob.subject_to(total_mass_ratio <= 0.5)``."""

    def __le__(self, limit: float) -> MassBudget:
        return MassBudget(float(limit))

    def __repr__(self) -> str:
        return "total_mass_ratio"


total_mass_ratio = _TotalMassRatio()


def _low(v: float | tuple[float, float]) -> float:
    return v[0] if isinstance(v, tuple) else v


def undamped_reason(objective: Objective) -> str:
    """Why ``objective`` refuses a zero absorber damping ratio on an undamped host.

    Parameters
    ----------
    objective : Objective
        The problem's objective; its ``kind`` (``"hinf"``, ``"h2"``, ...) picks the reason.

    Returns
    -------
    str
        One sentence for an error message: why the design can be unbounded and how to
        avoid it.
    """
    what = {
        "hinf": "its resonance peaks are infinite, so the peak objective (hinf) is too",
        "h2": "its white-noise response is unbounded, so the h2 objective is infinite",
    }.get(objective.kind, f"its resonances are undamped, so {objective.kind} is unbounded")
    return (
        f"0 is allowed here for the drive objective only: with an undamped host and every "
        f"absorber allowed 0, the design can be an undamped system, and {what}; give one "
        f"absorber a lower bound > 0, or the host damping"
    )


def linked_refusal(objective: Objective, specs: Sequence[dict]) -> tuple[int, str] | None:
    """The first linked absorber (``parallel``, ``series``, ``hysteretic``) that a 1-DOF
    objective cannot take, and why in one sentence; None if every absorber is taken.

    ``h2`` (Lyapunov, and band quadrature on the state space) sees masses, dampings and
    stiffnesses only. ``chatter`` and a table ``psd_h2`` of the host displacement under a
    force take any device: the solvers design them as the equal one-mode modal problem
    ([`one_mode_problem`][absorber_opt.design.solvers.ipopt.one_mode_problem]). A rational
    ``psd_h2`` is a Lyapunov solve of the shaped state space, which a series or hysteretic
    link has not, and another response is not routed.

    Parameters
    ----------
    objective : Objective
        The 1-DOF problem's objective.
    specs : sequence of dict
        The absorbers' specifications (``device`` among their keys, default the TMD).

    Returns
    -------
    (int, str) or None
        The absorber's index and the reason, or None.
    """
    linked = [i for i, s in enumerate(specs) if _is_linked(s.get("device", "tmd"))]
    kind = getattr(objective, "kind", None)
    if not linked or kind not in ("h2", "psd_h2"):
        return None
    device = specs[linked[0]]["device"]
    if kind == "h2":
        why = "its Lyapunov and quadrature engines see masses, dampings and stiffnesses"
        return linked[0], f"h2 takes tmd and tmdi absorbers only ({why}); use drive or hinf"
    if getattr(objective, "spectrum", None) is not None and not hasattr(
        objective.spectrum, "frequencies_hz"
    ):
        return linked[0], (
            f"psd_h2 of a rational spectrum (kanai_tajimi, rotor_harmonics) is a Lyapunov "
            f"solve that takes no {device} absorber; give a table spectrum (band_white, a table)"
        )
    response = getattr(objective, "response", None)
    if response is not None and not response.is_default:
        return linked[0], (
            f"psd_h2 with a {device} absorber measures the host displacement under a force "
            "only (no output, load or motion keys)"
        )
    return None


def _quantities(spec: dict) -> tuple[str, ...]:
    """The design quantities of an absorber's spec (the TMD's three unless a device)."""
    if "device" not in spec:
        return ABSORBER_PARAMETERS
    from absorber_opt.devices import device

    return device(spec["device"]).quantities()


def _is_linked(name: str) -> bool:
    from absorber_opt.devices import LINKS

    return name in LINKS


def _check_signs(device: str, spec: dict) -> None:
    """ValueError, one line, for a negative quantity, a zero one that must be positive, or a
    series inerter of inertance 0 (its damper then carries no force: a spring alone)."""
    for q, v in spec.items():
        lo = v[0] if isinstance(v, tuple) else v
        # an undamped absorber (damping ratio 0) is the classical anti-resonance absorber
        zero_ok = q in ("damping_ratio", "inertance_ratio", "loss_factor")
        if lo < 0 or (lo == 0 and not zero_ok):
            raise ValueError(f"{q} must be > 0{' or 0' if zero_ok else ''}, got {v}")
    if device == "series" and spec["inertance_ratio"] == 0.0:
        raise ValueError(
            "inertance_ratio: a series inerter of inertance 0 passes no force through its "
            "damper (a spring alone, undamped): give a positive value or range"
        )


def _device_parts(name: str, q: dict, m_host):
    """``(M, c, k, extra, m)`` of a device absorber from its quantities ``q`` (numbers or
    symbols): dynamic mass, damping, stiffness, inertance (kg) or loss factor, and mass.
    Tuning and damping ratio refer to the device's inertia ([`absorber_opt.devices`][])."""
    m = q["mass_ratio"] * m_host
    b = q["inertance_ratio"] * m_host if "inertance_ratio" in q else 0.0
    inertia = m + b if name in ("tmdi", "parallel") else m
    w = 2 * math.pi * q["tuning_hz"]
    k = inertia * w * w
    if name == "hysteretic":
        return m, 0.0, k, q["loss_factor"], m
    c = 2 * q["damping_ratio"] * inertia * w
    return (m + b if name == "tmdi" else m), c, k, b, m


def _spec(name: str, v: float | tuple[float, float]) -> float | tuple[float, float]:
    if isinstance(v, tuple | list):
        lo, hi = (float(x) for x in v)
        if not lo <= hi:
            raise ValueError(f"{name}: range is inverted: ({lo:g}, {hi:g})")
        return lo if lo == hi else (lo, hi)
    return float(v)


class DesignProblem:
    """Absorbers on a host, an objective and constraints; see the module docstring.

    The one design problem of every host: on a 1-DOF [`Host`][] it is this class; on
    a modal host ([`ModalHost`][absorber_opt.design.modal_host.ModalHost]: FE models, imported
    or identified modes) ``DesignProblem(host)`` gives its subclass
    [`ModalDesignProblem`][absorber_opt.design.modal_problem.ModalDesignProblem], with absorbers,
    loads
    and outputs at the host's points. Both take the same verbs, the same objectives and
    every registered solver, and return the same [`Solution`][].

    Parameters
    ----------
    host : Host or ModalHost
        The structure the absorbers are designed on (SI units).
    """

    def __new__(cls, host=None, *args, **kwargs):
        if cls is DesignProblem and host is not None and not isinstance(host, Host):
            from absorber_opt.design.modal_problem import ModalDesignProblem

            cls = ModalDesignProblem  # the one problem, on the host it is given
        return super().__new__(cls)

    def __init__(self, host: Host):
        self.host = host
        self.specs: list[dict[str, float | tuple[float, float]]] = []
        self.objective: Objective | None = None
        self.budget: MassBudget | None = None

    #: True for a modal host's problem (its engine lifts the coupled response)
    is_modal = False

    @property
    def host_mass(self) -> float:
        """kg: the mass that mass ratios refer to (the host's, or a modal host's
        reference mass)."""
        return self.host.reference_host().mass

    # ------------------------------------------------------------------ verbs
    def add_absorber(
        self,
        mass_ratio: float | tuple[float, float],
        damping_ratio: float | tuple[float, float] | None = None,
        tuning_hz: float | tuple[float, float] | None = None,
        *,
        device: str = "tmd",
        inertance_ratio: float | tuple[float, float] | None = None,
        loss_factor: float | tuple[float, float] | None = None,
        flywheel_mass_kg: float = 0.0,
        inerter_to: str | None = None,
    ) -> int:
        """Add an absorber (each quantity fixed, or ``(low, high)``); returns its index.

        Parameters
        ----------
        mass_ratio, damping_ratio, tuning_hz
            Absorber mass per host mass (-), own damping ratio (-) and tuning (Hz); the
            ``hysteretic`` device has no damping ratio (its ``loss_factor`` instead).
        device
            A device of [`absorber_opt.devices`][]: ``"tmd"`` (default), ``"tmdi"``,
            ``"parallel"``, ``"series"`` or ``"hysteretic"``.
        inertance_ratio
            Inertance per host mass ``b / m_host`` (-) of an inerter device (0 allowed).
        loss_factor
            Loss factor ``eta`` (-) of the hysteretic device.
        flywheel_mass_kg
            The inerter's flywheel mass, kg, counted in the added mass (default 0: the
            inertance alone adds no mass).
        inerter_to
            A modal host's point for a TMDI's inerter (see `add_absorber` of
            [`ModalDesignProblem`][absorber_opt.design.modal_problem.ModalDesignProblem]);
            the 1-DOF host has none: ValueError.

        Returns
        -------
        int
            The index of the new absorber (0 for the first).
        """
        from absorber_opt.devices import device as device_of

        if inerter_to is not None:
            raise ValueError("inerter_to: the 1-DOF host has no other dof (use a modal host)")

        dev = device_of(device)
        given = {
            "mass_ratio": mass_ratio,
            "damping_ratio": damping_ratio,
            "tuning_hz": tuning_hz,
            "inertance_ratio": inertance_ratio,
            "loss_factor": loss_factor,
        }
        if not dev.damped:
            given["damping_ratio"] = 0.0 if damping_ratio is None else damping_ratio
            if given["damping_ratio"] != 0.0:
                raise ValueError(f"damping_ratio: a {device} absorber has none (loss_factor)")
        spec = {}
        for q in dict.fromkeys((*ABSORBER_PARAMETERS, *dev.quantities())):
            if given[q] is None:
                raise ValueError(f"{q}: a {device} absorber needs it")
            spec[q] = _spec(q, given[q])
        _check_signs(device, spec)
        extra = set(given) - set(spec) - {"damping_ratio"}
        for q in sorted(extra):
            if given[q] is not None:
                raise ValueError(f"{q}: a {device} absorber has none")
        if device != "tmd":  # a TMD's spec stays as it was (its key, its variables)
            spec["device"] = device
            if flywheel_mass_kg:
                if not flywheel_mass_kg > 0 or not dev.extra == "inertance_ratio":
                    raise ValueError("flywheel_mass_kg must be > 0, for an inerter device")
                spec["flywheel_mass_kg"] = float(flywheel_mass_kg)
        self.specs.append(spec)
        return len(self.specs) - 1

    def minimize(self, objective: Objective | str, **arguments) -> DesignProblem:
        """Set the objective (a later call replaces it).

        Parameters
        ----------
        objective : Objective or str
            What to minimise: one of [`absorber_opt.design.objectives`][] (``drive``,
            ``hinf``, ``h2``, ...), a response objective, one of your own (e.g. an
            ``OnResponse``), or the name of a registered objective.
        **arguments
            With a name: its factory's keyword arguments
            ([`objective_by_name`][absorber_opt.design.objectives.objective_by_name]).

        Returns
        -------
        DesignProblem
            This problem, so that the verbs chain.

        Raises
        ------
        ValueError
            One line: an unknown name, arguments its factory does not take, or an
            ``on_response`` objective whose ``kind`` is a built-in's.
        """
        from absorber_opt.design.objectives import objective_by_name, refuse_builtin_kind

        if isinstance(objective, str):
            objective = objective_by_name(objective, **arguments)
        refuse_builtin_kind(objective)  # the solvers switch on kind
        self.objective = objective
        return self

    def subject_to(
        self,
        constraint: MassBudget | None = None,
        *,
        total_mass_ratio: float | None = None,
        total_mass_kg: float | None = None,
        stroke_m: float | None = None,
    ) -> DesignProblem:
        """Add constraints; each call adds what it names and keeps the others.

        Parameters
        ----------
        constraint : MassBudget, optional
            ``total_mass_ratio <= x``.
        total_mass_ratio : float, optional
            Largest sum of the absorbers' mass ratios, -.
        total_mass_kg : float, optional
            Largest total added mass, kg (a mass-ratio budget on the host's mass).
        stroke_m : float, optional
            Largest absorber stroke, m: a modal host's (its load cases give the strokes).

        Returns
        -------
        DesignProblem
            This problem, so that the verbs chain.
        """
        if stroke_m is not None:
            raise ValueError("stroke_m needs a modal host: its load cases give the strokes")
        if total_mass_kg is not None:
            total_mass_ratio = float(total_mass_kg) / self.host_mass
        if constraint is None and total_mass_ratio is not None:
            constraint = MassBudget(float(total_mass_ratio))
        if not isinstance(constraint, MassBudget):
            raise TypeError(f"unsupported constraint {constraint!r}")
        if constraint.limit <= 0:
            raise ValueError(f"total mass ratio budget must be > 0, got {constraint.limit}")
        self.budget = constraint
        return self

    def solve(self, method="ipopt", **options) -> Solution:
        """Solve the problem.

        Parameters
        ----------
        method : str or callable
            The solver registered under this name ([`absorber_opt.design.solvers`][]):
            ``"ipopt"`` (CasADi, exact derivatives), ``"penalty"`` (exterior penalty
            method), ``"multistart"``, or one registered with
            [`absorber_opt.design.solvers.register`][]; or, as in
            ``scipy.optimize.minimize``, a callable ``solver(problem, **options)`` that
            returns a [`Solution`][].
        **options
            The solver's options: by their declared keys
            ([`absorber_opt.design.solvers.options_of`][], as a study's
            ``[solver.<method>]`` table gives them: ``starts``, ``max_iter``) or as the
            solver's own keywords (``starts_count``, ``options``).

        Returns
        -------
        Solution
            The design, or a failed solve with ``success`` false.
        """
        from absorber_opt.design.solvers import get
        from absorber_opt.design.solvers.options import keywords

        self.check()
        if callable(method):
            return method(self, **options)
        return get(method)(self, **keywords(method, options))

    # ------------------------------------------------------------------ structure
    def check(self) -> None:
        """Refuse an incomplete problem, or one whose objective can be infinite (ValueError)."""
        if not self.specs:
            raise ValueError("the problem has no absorbers")
        if self.objective is None:
            raise ValueError("no objective: call minimize(...)")
        for i in self.undamped_absorbers():
            raise ValueError(f"absorber {i}: damping_ratio: {undamped_reason(self.objective)}")
        response = getattr(self.objective, "response", None)
        if response is not None:  # its outputs' absorbers exist, its devices are loadable
            response.check(len(self.specs), [spec.get("device", "tmd") for spec in self.specs])
        if not self.is_modal and (refused := linked_refusal(self.objective, self.specs)):
            raise ValueError(f"absorber {refused[0]}: {refused[1]}")
        if self.budget is not None:
            # IPOPT reports such a problem as Infeasible_Problem_Detected after a long
            # restoration phase (64 absorbers of mass ratio >= 0.001 under a 0.05 budget)
            least = self.added_mass_ratio(self.quantities(np.zeros(len(self.variables))))
            if least > self.budget.limit * (1 + 1e-12):
                raise ValueError(
                    f"total_mass_ratio <= {self.budget.limit:g} is below the absorbers' "
                    f"least total mass ratio {least:g} (every mass ratio at its lower "
                    "bound): no design meets the budget"
                )

    def undamped_absorbers(self) -> list[int]:
        """Indices of the absorbers whose zero damping ratio the objective cannot take.

        ``drive`` stays finite with undamped absorbers (the host response at an excitation
        frequency is finite, and zero at an absorber's anti-resonance). ``hinf`` and ``h2``
        need damping somewhere: a damped host, or one damped absorber, dissipates in every
        mode (a mode that moved no damper would hold the host still, and then no absorber
        could move either), but an undamped host whose absorbers are all undamped is an
        undamped system, with infinite peaks and variance.

        Returns
        -------
        list of int
            The absorbers' indices: all of them when the objective is ``hinf`` or ``h2``, the
            host undamped and every absorber's damping ratio (or loss factor) allowed 0;
            else empty.
        """
        if self.objective is None or self.objective.kind == "drive" or self.host.damping > 0:
            return []
        zero = [
            i
            for i, spec in enumerate(self.specs)
            if _low(spec["loss_factor"] if "loss_factor" in spec else spec["damping_ratio"]) == 0
        ]
        return zero if len(zero) == len(self.specs) else []

    def absorber_key(self, i: int) -> str:
        """What makes absorber ``i`` interchangeable with another: its specification (two
        absorbers with equal keys may swap places without changing the design).

        Parameters
        ----------
        i : int
            Absorber index, as returned by [`add_absorber`][].

        Returns
        -------
        str
            The ``repr`` of its sorted specification (fixed values and bounds).
        """
        return repr(sorted(self.specs[i].items()))

    @property
    def variables(self) -> tuple[Variable, ...]:
        """The free quantities, in absorber order then mass ratio, (inertance ratio),
        damping ratio or loss factor, tuning."""
        out = []
        for i, spec in enumerate(self.specs):
            for q in _quantities(spec):
                v = spec[q]
                if isinstance(v, tuple):
                    out.append(Variable(i, q, v[0], v[1]))
        return tuple(out)

    @property
    def fixed(self) -> tuple[tuple[int, str, float], ...]:
        """The fixed quantities as ``(absorber, quantity, value)``."""
        return tuple(
            (i, q, spec[q])
            for i, spec in enumerate(self.specs)
            for q in _quantities(spec)
            if not isinstance(spec[q], tuple)
        )

    def quantities(self, s, fixed_values: Sequence | None = None) -> list[dict]:
        """Per-absorber ``{mass_ratio, damping_ratio, tuning_hz}`` from scaled ``s``.

        ``s`` and ``fixed_values`` may hold numbers or CasADi symbols (the latter lets a
        compiled solver take fixed values as parameters).

        Parameters
        ----------
        s : sequence
            Scaled free variables, ``(n_variables,)``, in the order of [`variables`][].
        fixed_values : sequence, optional
            Values of the fixed quantities, ``(n_fixed,)``, in the order of [`fixed`][];
            None (the default) takes the values they were given.

        Returns
        -------
        list of dict
            Per absorber, its quantity name -> physical value (``mass_ratio`` -,
            ``damping_ratio`` -, ``tuning_hz`` Hz, and a device's ``inertance_ratio`` - or
            ``loss_factor`` -).
        """
        fv = [v for _, _, v in self.fixed] if fixed_values is None else fixed_values
        out: list[dict] = [dict() for _ in self.specs]
        for j, var in enumerate(self.variables):
            out[var.absorber][var.quantity] = var.value(s[j])
        for j, (i, q, _) in enumerate(self.fixed):
            out[i][q] = fv[j]
        return out

    def physical(self, s, host=None, fixed_values: Sequence | None = None):
        """Absorber dynamic masses (kg), dampings (N s/m), stiffnesses (N/m) as three lists.

        The dynamic mass is the absorber's mass, plus the inertance of a grounded TMDI
        ([`absorber_opt.devices`][]): in these three lists a TMDI is the TMD it equals.

        Parameters
        ----------
        s : sequence
            Scaled free variables, ``(n_variables,)`` (numbers or CasADi symbols).
        host : sequence, optional
            The host's ``(m, c, k)`` (kg, N s/m, N/m; numbers or symbols), of which only the
            mass ``host[0]`` is read, as the mass the ratios refer to. None (the default)
            takes [`host_mass`][].
        fixed_values : sequence, optional
            Values of the fixed quantities, ``(n_fixed,)``; None (the default) takes the
            values they were given.

        Returns
        -------
        masses, dampings, stiffnesses : list
            Per absorber, its dynamic mass (kg), damping (N s/m) and stiffness (N/m).
        """
        m_host = self.host_mass if host is None else host[0]
        ma, ca, ka = [], [], []
        for spec, q in zip(self.specs, self.quantities(s, fixed_values), strict=True):
            if "device" in spec:
                m, c, k = _device_parts(spec["device"], q, m_host)[:3]
                ma.append(m)
                ca.append(c)
                ka.append(k)
                continue
            m = q["mass_ratio"] * m_host
            w = 2 * math.pi * q["tuning_hz"]
            ma.append(m)
            ka.append(m * w * w)
            ca.append(2 * q["damping_ratio"] * m * w)
        return ma, ca, ka

    @property
    def linked(self) -> bool:
        """True if an absorber's device has a link other than the TMD's (``parallel``,
        ``series``, ``hysteretic``): the solvers then pass [`links`][]."""
        from absorber_opt.devices import LINKS

        return any(spec.get("device") in LINKS for spec in self.specs)

    def links(self, s, host=None, fixed_values: Sequence | None = None) -> list | None:
        """Per absorber ``None`` or ``(device, inertance kg or loss factor)`` (numbers or
        symbols) for [`receptance_parts`][absorber_opt.design.response.receptance_parts]; ``None``
        when no absorber is linked ([`linked`][]).

        Parameters
        ----------
        s : sequence
            Scaled free variables, ``(n_variables,)`` (numbers or CasADi symbols).
        host : sequence, optional
            The host's ``(m, c, k)`` (kg, N s/m, N/m), of which only the mass ``host[0]``
            is read; None (the default) takes [`host_mass`][].
        fixed_values : sequence, optional
            Values of the fixed quantities, ``(n_fixed,)``; None (the default) takes the
            values they were given.

        Returns
        -------
        list or None
            Per absorber ``None`` (a TMD or TMDI) or ``(device name, extra)``, ``extra`` the
            inertance (kg) or the loss factor (-); None when no absorber is linked.
        """
        if not self.linked:
            return None
        m_host = self.host_mass if host is None else host[0]
        out = []
        for spec, q in zip(self.specs, self.quantities(s, fixed_values), strict=True):
            name = spec.get("device", "tmd")
            out.append((name, _device_parts(name, q, m_host)[3]) if _is_linked(name) else None)
        return out

    def added_mass_ratio(self, q: Sequence[dict]):
        """Total added mass per host mass (-) of per-absorber quantities ``q``: the masses
        and the flywheels (an inertance adds none of its own).

        Parameters
        ----------
        q : sequence of dict
            Per absorber, its quantities as from [`quantities`][] (numbers or symbols).

        Returns
        -------
        float or casadi.SX or casadi.MX
            Sum of the mass ratios plus the flywheel masses over [`host_mass`][], -.
        """
        total = sum(qq["mass_ratio"] for qq in q)
        fly = sum(spec.get("flywheel_mass_kg", 0.0) for spec in self.specs)
        return total + fly / self.host_mass if fly else total

    def dynamic_quantities(self, s, fixed_values: Sequence | None = None) -> list[dict]:
        """[`quantities`][] with a grounded TMDI's mass ratio ``mu + beta`` (the TMD it
        equals); other devices as they are.

        Parameters
        ----------
        s : sequence
            Scaled free variables, ``(n_variables,)`` (numbers or CasADi symbols).
        fixed_values : sequence, optional
            Values of the fixed quantities, ``(n_fixed,)``; None (the default) takes the
            values they were given.

        Returns
        -------
        list of dict
            Per absorber, its quantity name -> physical value (mass ratio and the other
            ratios -, ``tuning_hz`` Hz).
        """
        q = self.quantities(s, fixed_values)
        for spec, qq in zip(self.specs, q, strict=True):
            if spec.get("device") == "tmdi":
                qq["mass_ratio"] = qq["mass_ratio"] + qq["inertance_ratio"]
        return q

    def absorbers_at(self, s: Sequence[float]) -> tuple[Absorber, ...]:
        """The absorbers for a numeric scaled design ``s``.

        Parameters
        ----------
        s : sequence of float
            Scaled free variables, ``(n_variables,)``.

        Returns
        -------
        tuple of Absorber
            One per absorber, in SI units, with its device's inertance, loss factor and
            flywheel mass.
        """
        if not any("device" in spec for spec in self.specs):
            ma, ca, ka = self.physical(np.asarray(s, dtype=float))
            return tuple(
                Absorber(float(m), float(k), float(c)) for m, c, k in zip(ma, ca, ka, strict=True)
            )
        out = []
        for spec, q in zip(self.specs, self.quantities(np.asarray(s, dtype=float)), strict=True):
            name = spec.get("device", "tmd")
            _, c, k, extra, m = _device_parts(name, q, self.host_mass)
            hyst = name == "hysteretic"
            out.append(
                Absorber(
                    float(m),
                    float(k),
                    float(c),
                    name,
                    0.0 if hyst else float(extra),
                    float(extra) if hyst else 0.0,
                    spec.get("flywheel_mass_kg", 0.0),
                )
            )
        return tuple(out)

    def values_at(self, s: Sequence[float]) -> tuple[float, ...]:
        """Physical values of the free quantities for scaled ``s``.

        Parameters
        ----------
        s : sequence of float
            Scaled free variables, ``(n_variables,)``.

        Returns
        -------
        tuple of float
            Per [`variables`][] entry, its value in its unit (- or Hz).
        """
        return tuple(float(v.value(x)) for v, x in zip(self.variables, s, strict=True))

    def scaled_from(self, absorbers: Sequence[Absorber]) -> np.ndarray:
        """Scaled free variables of a given design (e.g. a start design).

        Parameters
        ----------
        absorbers : sequence of Absorber
            One per absorber of the problem, in its order.

        Returns
        -------
        numpy.ndarray
            Scaled variables, ``(n_variables,)``: 0 at a lower bound, 1 at an upper one
            (outside [0, 1] for a design out of bounds).
        """
        s = []
        for v in self.variables:
            a = absorbers[v.absorber]
            val = {
                "mass_ratio": a.mass / self.host_mass,
                "damping_ratio": a.damping_ratio,
                "tuning_hz": a.tuning_hz,
                "inertance_ratio": a.inertance / self.host_mass,
                "loss_factor": a.loss_factor,
            }[v.quantity]
            s.append(v.scaled(val))
        return np.array(s)

    def start(self) -> np.ndarray:
        """Default starting point: the middle of every range, tunings staggered.

        Free tunings of absorber ``i`` of ``N`` start at ``(i + 1)/(N + 1)`` of their range:
        identical absorbers started identically stay identical under Newton steps and end
        on the symmetric stationary point, which is a saddle when the optimum splits them.

        A ``parallel`` inerter starts near its own optimum instead (``_parallel_start``).

        Returns
        -------
        numpy.ndarray
            Scaled starting point, ``(n_variables,)``, in [0, 1].
        """
        n = len(self.specs)
        s = np.array(
            [
                (v.absorber + 1) / (n + 1) if v.quantity == "tuning_hz" else 0.5
                for v in self.variables
            ]
        )
        return self._parallel_start(s)

    def _parallel_start(self, s: np.ndarray) -> np.ndarray:
        """``s`` with each ``parallel`` absorber's damping ratio at Den Hartog's for the TMD
        it equals ([`equivalent_tmd`][absorber_opt.devices.equivalent_tmd]), and its tuning
        too when it is a 1-DOF host's only absorber (a modal host has no one frequency,
        and several keep their stagger), each clipped into its range.

        Why: that TMD's mass ratio ``mu^2 / (mu + beta)`` is far below the inertia's, so the
        middle of the damping range, a TMD's fair start, damps it several times too much:
        the bench's (``absorber_opt.bench.devices``) started at a peak of 44 and took 69
        IPOPT iterations (61 in its first round), from here a peak of 11 and 23, the TMD's.
        """
        parallel = [i for i in range(len(self.specs)) if self._is_parallel(i)]
        if not parallel:
            return s
        from absorber_opt.design.closed_form import den_hartog
        from absorber_opt.devices import equivalent_tmd

        out, q = s.copy(), self.quantities(s)
        for i in parallel:
            mu, factor = equivalent_tmd("parallel", q[i]["mass_ratio"], q[i]["inertance_ratio"])
            design = den_hartog(mu)
            target = {"damping_ratio": design.damping_ratio}
            if not self.is_modal and len(self.specs) == 1:  # the held host's f_n, heavier
                f_n = self.host.natural_frequency_hz / math.sqrt(factor)
                target["tuning_hz"] = design.tuning_ratio * f_n
            for j, v in enumerate(self.variables):
                if v.absorber == i and v.quantity in target:
                    out[j] = min(max(v.scaled(target[v.quantity]), 0.0), 1.0)
        return out

    def _is_parallel(self, i: int) -> bool:
        """Whether absorber ``i`` is a parallel inerter (`_parallel_start`)."""
        return self.specs[i].get("device") == "parallel"

    def constraint_violation(self, s: Sequence[float]) -> float:
        """Largest bound or budget violation relative to the bound's magnitude (0 if feasible).

        Parameters
        ----------
        s : sequence of float
            Scaled free variables, ``(n_variables,)``.

        Returns
        -------
        float
            The largest of ``(low - value) / |low|`` (``|high|`` for a zero lower bound),
            ``(value - high) / |high|`` and ``(total - limit) / limit`` of the mass budget,
            and 0, -.
        """
        worst = 0.0
        for v, x in zip(self.variables, s, strict=True):
            val = v.value(x)
            low_scale = abs(v.low) if v.low != 0 else abs(v.high)  # a zero lower bound
            worst = max(worst, (v.low - val) / low_scale, (val - v.high) / abs(v.high))
        if self.budget is not None:
            total = self.added_mass_ratio(self.quantities(np.asarray(s, dtype=float)))
            worst = max(worst, (total - self.budget.limit) / self.budget.limit)
        return float(worst)

    def evaluate(self, absorbers: Sequence[Absorber]) -> float:
        """The objective of any design (e.g. a printed one) on this problem's host.

        Parameters
        ----------
        absorbers : sequence of Absorber
            The design, one absorber per absorber of the problem (SI units).

        Returns
        -------
        float
            The objective's value (its own units: see [`absorber_opt.design.objectives`][]).
        """
        self.check()
        return self.objective.value(self.host, absorbers)

    # ------------------------------------------------------------------ penalty method
    #: cycles of the exterior penalty method before it gives up
    penalty_cycles = 25

    def penalty_start(self, x0=None) -> tuple[np.ndarray, object, float, float]:
        """The exterior penalty method's first point ``z``, the objective's state and the
        scales ``(F_0, t_0)`` of F and of the epigraph level (its start value; 1 without).

        Parameters
        ----------
        x0 : array_like, optional
            Scaled starting point, ``(n_variables,)``, clipped into [0, 1]; None (the
            default) takes [`start`][].

        Returns
        -------
        z : numpy.ndarray
            The first point: ``s``, ``(n_variables,)``, or ``(s, t/t_0)`` with the value 1
            appended for an epigraph objective.
        state : object
            The objective's state at that design (its grid or quadrature, or None).
        f0 : float
            Scale ``F_0`` of the objective: ``|F|`` at the start (1 if it is 0 or not finite,
            and 1 for an epigraph objective).
        t0 : float
            Scale ``t_0`` of the epigraph level: the level at the start (1 without epigraph).
        """
        obj, host = self.objective, self.host
        x = self.start() if x0 is None else np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
        absorbers = self.absorbers_at(x)
        state = obj.initial_state(host, absorbers)
        f = obj.value(host, absorbers)
        scale = abs(f) if math.isfinite(f) and f != 0 else 1.0
        if not obj.epigraph:
            return x, state, scale, 1.0
        t0 = obj.epigraph_level(scale)
        return np.append(x, 1.0), state, 1.0, t0

    def _penalty_constraints(self, s) -> list:
        """The general constraints ``g_j(s) <= 0`` in dimensionless form (the bounds of the
        variables are not among them); numbers or CasADi symbols."""
        if self.budget is None:
            return []
        if any("device" in spec for spec in self.specs):  # a flywheel's mass counts
            return [self.added_mass_ratio(self.quantities(s)) / self.budget.limit - 1.0]
        ma, _, _ = self.physical(s)
        return [sum(ma) / (self.budget.limit * self.host.mass) - 1.0]

    def penalty_terms(self, state, f0: float, t0: float):
        """The penalty method's pieces in CasADi: ``(z, F/F_0 or t/t_0, F, g)``, the
        variables, the scaled objective, F itself and the constraints ``g <= 0`` (a list
        of scalars, or one vector), each of order one.

        A budget ``g = sum m_a / (B m_eff) - 1``; an epigraph objective (F = t, not smooth
        as a maximum) as ``g = q_j / t_0 - t / t_0`` at each of its state's terms ``q_j``.

        Parameters
        ----------
        state : object
            The objective's state (as from [`penalty_start`][] or a refinement).
        f0 : float
            Scale ``F_0`` of the objective (as from [`penalty_start`][]).
        t0 : float
            Scale ``t_0`` of the epigraph level (1 without epigraph).

        Returns
        -------
        z : casadi.SX or casadi.MX
            The variables: ``s`` ``(n_variables,)``, or ``(s, t/t_0)`` for an epigraph.
        scaled : casadi.SX or casadi.MX
            ``F / F_0``, or ``t / t_0`` for an epigraph.
        f : casadi.SX or casadi.MX
            The objective ``F`` (the level ``t`` for an epigraph).
        g : list
            The constraints ``g <= 0``, each of order one.
        """
        import casadi as cs

        obj, host, nvar = self.objective, self.host, len(self.variables)
        sym = getattr(cs, obj.symbol)
        s = sym.sym("s", nvar)
        sl = [s[j] for j in range(nvar)]
        ma, ca, ka = self.physical(sl)
        g = self._penalty_constraints(sl)
        par = cs.DM(obj.parameter_values(state))
        links = self.links(sl)  # None for TMDs: today's expressions, unchanged
        terms = obj.expressions(
            host.mass,
            host.damping,
            host.stiffness,
            ma,
            ca,
            ka,
            [par[j] for j in range(par.numel())],
            state,
            **({} if links is None else {"links": links}),
        )
        if not obj.epigraph:
            return s, terms / f0, terms, g
        tau = sym.sym("tau")
        hook = getattr(obj, "epigraph_upper", None)
        upper = hook(state) if hook is not None else np.zeros(len(terms))
        g = g + [q / t0 - tau for q, u in zip(terms, upper, strict=True) if u == 0]
        return cs.vertcat(s, tau), tau, tau * t0, g

    def penalty_assess(self, z, optimised: float, state, gtol: float) -> PenaltyVerdict:
        """A penalty cycle's design ``z``: F there, its bound/budget violation and
        (epigraph) the relative gap of the true peak over the level ``optimised``; the
        state refined if the expressions were not exact there.

        Parameters
        ----------
        z : numpy.ndarray
            The cycle's point (as [`penalty_terms`][]' ``z``): the scaled variables first.
        optimised : float
            The objective the cycle optimised at ``z`` (for an epigraph the level ``t``).
        state : object
            The objective's state the cycle used.
        gtol : float
            Relative epigraph gap, -, below which the cycle is trusted without a refinement.

        Returns
        -------
        PenaltyVerdict
            The true F, the violation (-), the epigraph gap (-), whether the cycle may
            stop, and the state for the next cycle.
        """
        obj = self.objective
        x = z[: len(self.variables)]
        absorbers = self.absorbers_at(x)
        f = obj.value(self.host, absorbers)
        gap = 0.0
        if obj.epigraph:  # the epigraph's violation at the true value
            level = obj.epigraph_level(f)  # a level the penalty drove to 0 is no bound
            gap = max(0.0, (level - optimised) / abs(optimised)) if optimised else math.inf
        ref = obj.refine(self.host, absorbers, state, optimised)
        # an epigraph is trusted once its violation is within gtol (the penalty's own
        # exterior gap); other refinements must be done
        trusted = ref.done or (obj.epigraph and gap <= gtol)
        viol = max(0.0, self.constraint_violation(x))
        return PenaltyVerdict(f, viol, gap, trusted, state if ref.done else ref.state)


@dataclass(frozen=True)
class PenaltyVerdict:
    """A penalty cycle's result, as ``penalty_assess`` returns it.

    Attributes
    ----------
    f : float
        The true objective ``F`` at the cycle's design (dimensionless).
    violation : float
        The largest bound, budget (or stroke and mass) violation relative to its limit,
        -, at least 0.
    gap : float
        The epigraph's relative gap of the true level over the optimised one,
        ``(peak^2 - t) / t``, -, at least 0; 0 for objectives without an epigraph.
    trusted : bool
        Whether the cycle may stop: the refinement was done, or the epigraph gap is
        within the penalty's tolerance.
    state : object
        The objective's state for the next cycle (refined, or the same object).
    """

    f: float
    violation: float
    gap: float
    trusted: bool
    state: object
