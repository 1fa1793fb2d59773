"""IPOPT through CasADi's ``nlpsol``: exact first and second derivatives, silent, multipliers.

[`CompiledIpopt`][] builds the NLP once: the scaled free variables ``s in [0, 1]`` are
the decision variables, and the host (m, c, k), the fixed absorber quantities and the
objective's own parameters (``drive`` frequencies and weights, ``hinf`` epigraph points)
are *parameters*, so one compiled solver can be re-solved for new rotor speeds, hosts or
points without rebuilding (see `absorber_opt.bench.sweep`).

The solver knows objectives only through their declared hooks (see
[`absorber_opt.design.objectives`][]): an epigraph objective is solved as
``min t s.t. q_j <= t``; after each solve the objective's ``refine`` says whether the value
optimised is the true one, or gives the state to re-solve on (warm-started from the last
design), rebuilding the solver only when the state's structure changes. That loop,
[`refined_rounds`][], is every host's: a modal host's problem gives it its own steps
(its lifted NLP, local reduction at its tracked peaks).

Engines of [`solve_ipopt`][] for an objective that declares ``peak_tracking`` (``hinf``):
``engine="auto"`` solves by local reduction
([`.peak_tracking`][absorber_opt.design.solvers.peak_tracking]) from ``MIN_ABSORBERS``
absorbers on, and falls back to the refined epigraph if that fails; ``"tracking"`` or
``"exchange"`` (the refined epigraph) forces one of them. Without ``x0``, tracking starts
from the optimum of the objective's ``start_objective`` (`_warm_start`);
``extra["start"]`` says which. The 1-DOF tracking lifts the TMD's host displacement; a
``hinf`` with another device or a velocity or acceleration output is solved by
``"auto"`` as the equal one-mode modal problem ([`one_mode_problem`][]), whose tracking
takes any link and output (``extra["engine"]`` says so; ``"exchange"`` keeps the 1-DOF
refined epigraph). ``chatter`` and a table ``psd_h2`` with a ``parallel``, ``series`` or
``hysteretic`` absorber have no 1-DOF expressions: IPOPT and the penalty method solve them
on that one-mode problem whatever the engine ([`linked_route`][]).

Caps: the whole solve is capped at ``options["ipopt.max_wall_time"]`` (default
`WALL_TIME_S`, s) and the refined epigraph at `MAX_EPIGRAPH_TERMS`; a capped solve is a
failed Solution whose status says why in one line.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from dataclasses import replace as _replace

import casadi as cs
import numpy as np

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import ActiveConstraint, Solution, solution
from absorber_opt.design.solvers.base import (
    DEFAULT_OPTIONS,
    bound_multipliers,
    over_budget,
    polish,
)

#: wall-time cap (s) of one ``hinf``/``h2`` solve by :func:`solve_ipopt`, tracking and its
#: fallback together (IPOPT's ``max_wall_time`` per solve, checked between rounds): a
#: solve that cannot finish fails in one line instead of running for minutes (the dense
#: epigraph fallback of 32 absorbers ran > 1,180 s at 6.7 GB)
WALL_TIME_S = 300.0
#: the refined epigraph refuses a state with more constraint points x absorbers^2 than
#: this (its Hessian's size; memory grows with it); 32 absorbers: about 1,000 points
MAX_EPIGRAPH_TERMS = 1_000_000


def _capped(options: dict | None, deadline: float) -> dict:
    """``options`` with IPOPT's ``max_wall_time`` set to the time left before ``deadline``
    (a `time.perf_counter` value), unless the caller set it."""
    out = dict(options or {})
    if math.isfinite(deadline) and "ipopt.max_wall_time" not in out:
        out["ipopt.max_wall_time"] = max(deadline - time.perf_counter(), 1e-3)
    return out


class CompiledIpopt:
    """One CasADi/IPOPT solver for a problem's structure, re-solvable with new parameters.

    Parameters
    ----------
    problem : DesignProblem
        The design problem (its structure: absorbers, which quantities are free, objective).
    state : object, optional
        The objective's state (default: its ``initial_state`` at the default start).
    options : dict, optional
        Extra ``nlpsol`` options (e.g. ``{"ipopt.tol": 1e-8}``).
    """

    def __init__(self, problem: DesignProblem, state=None, options: dict | None = None):
        problem.check()
        self.problem = problem
        obj = problem.objective
        if state is None:
            state = obj.initial_state(problem.host, problem.absorbers_at(problem.start()))
        self.state = state
        nvar = len(problem.variables)
        nfix = len(problem.fixed)
        sym = getattr(cs, obj.symbol)
        s = sym.sym("s", nvar)
        host = sym.sym("host", 3)  # m, c, k
        fixed = sym.sym("fixed", nfix)
        objp = sym.sym("objp", len(obj.parameter_values(state)))
        m, c, k = host[0], host[1], host[2]
        ma, ca, ka = problem.physical(
            [s[j] for j in range(nvar)], (m, c, k), [fixed[j] for j in range(nfix)]
        )
        g, lbg, ubg = [], [], []
        self.epigraph = obj.epigraph
        # a device's link only when one is linked (an objective plug-in need not know them)
        links = problem.links(
            [s[j] for j in range(nvar)], (m, c, k), [fixed[j] for j in range(nfix)]
        )
        extra = {} if links is None else {"links": links}
        terms = obj.expressions(m, c, k, ma, ca, ka, objp, state, **extra)
        if self.epigraph:
            t = sym.sym("t")
            g = [q - t for q in terms]
            lbg, ubg = [-math.inf] * len(g), [0.0] * len(g)
            f, x = t, cs.vertcat(s, t)
        else:
            f, x = terms, s
        self.budget_index = None
        if problem.budget is not None:
            q = problem.quantities([s[j] for j in range(nvar)], [fixed[j] for j in range(nfix)])
            self.budget_index = len(g)
            g.append(problem.added_mass_ratio(q))
            lbg.append(-math.inf)
            ubg.append(problem.budget.limit)
        p = cs.vertcat(host, fixed, objp)
        nlp = {"x": x, "p": p, "f": f, "g": cs.vertcat(*g) if g else sym(0, 1)}
        opts = dict(DEFAULT_OPTIONS)
        opts.update(options or {})
        self.solver = cs.nlpsol("design", "ipopt", nlp, opts)
        self.lbg = np.array(lbg)
        self.ubg = np.array(ubg)
        self.nvar = nvar
        ub = np.ones(nvar)
        lb = np.zeros(nvar)
        if self.epigraph:
            lb = np.append(lb, 0.0)
            ub = np.append(ub, math.inf)
        self.lbx, self.ubx = lb, ub

    def parameters(self, host=None, fixed_values=None, state=None, **objective) -> np.ndarray:
        """The parameter vector of a solve; defaults from the problem and the solver's state.

        Parameters
        ----------
        host : Host, optional
            The host whose mass (kg), damping (N s/m) and stiffness (N/m) are used; default
            the problem's.
        fixed_values : sequence of float, optional
            Values of the fixed absorber quantities, in the order of ``problem.fixed``, in
            their own units (ratios and loss factors -, tuning Hz); default the problem's.
        state : object, optional
            The objective's state; default the solver's.
        **objective
            Overrides of the objective's own parameters by name (``drive``:
            ``frequencies_hz`` in Hz, ``weights``; ``hinf``: ``frequencies_hz``, the epigraph
            points in Hz).

        Returns
        -------
        numpy.ndarray
            ``(m, c, k, fixed values..., objective parameters...)``, shape
            ``(3 + n_fixed + n_objective,)``.
        """
        pr = self.problem
        h = pr.host if host is None else host
        fv = [v for _, _, v in pr.fixed] if fixed_values is None else list(fixed_values)
        st = self.state if state is None else state
        p = [h.mass, h.damping, h.stiffness, *fv, *pr.objective.parameter_values(st, **objective)]
        return np.array(p, dtype=float)

    def upper(self, state) -> np.ndarray:
        """Upper bounds of the constraints for a state.

        The objective's optional ``epigraph_upper`` hook switches spare epigraph slots off;
        without it (or without an epigraph) the bounds are the built ones.

        Parameters
        ----------
        state : object
            The objective's state.

        Returns
        -------
        numpy.ndarray
            The constraints' upper bounds, shape ``(n_constraints,)``.
        """
        hook = getattr(self.problem.objective, "epigraph_upper", None)
        if not self.epigraph or hook is None:
            return self.ubg
        ubg = self.ubg.copy()
        up = np.asarray(hook(state), dtype=float)
        ubg[: len(up)] = up
        return ubg

    def solve(self, p=None, x0=None, lam_x0=None, lam_g0=None, ubg=None) -> dict:
        """Run IPOPT from a start, with the given parameters.

        Parameters
        ----------
        p : numpy.ndarray, optional
            The parameter vector ([`parameters`][]); default the problem's and the state's.
        x0 : array_like, optional
            The scaled start, shape ``(n_var,)`` (an epigraph objective's level ``t`` starts at
            0 then) or ``(n_var + 1,)`` with ``t`` last; default the problem's start.
        lam_x0, lam_g0 : numpy.ndarray, optional
            Warm-start multipliers of the bounds and of the constraints.
        ubg : numpy.ndarray, optional
            Upper bounds of the constraints ([`upper`][]); default the built ones.

        Returns
        -------
        dict
            ``x`` (the variables: the scaled design, then ``t`` for an epigraph objective),
            ``f`` (the objective optimised), ``lam_x``, ``lam_g`` (the multipliers), ``success``
            (bool), ``status`` (IPOPT's return status) and ``iterations``.
        """
        p = self.parameters() if p is None else p
        if x0 is None:
            x0 = self.problem.start()
        x0 = np.asarray(x0, dtype=float)
        if self.epigraph and len(x0) == self.nvar:
            x0 = np.append(x0, 0.0)
        args = dict(x0=x0, p=p, lbx=self.lbx, ubx=self.ubx)
        if len(self.lbg):
            args.update(lbg=self.lbg, ubg=self.ubg if ubg is None else ubg)
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None and len(self.lbg):
            args["lam_g0"] = lam_g0
        r = self.solver(**args)
        st = self.solver.stats()
        return {
            "x": np.array(r["x"]).ravel(),
            "f": float(r["f"]),
            "lam_x": np.array(r["lam_x"]).ravel(),
            "lam_g": np.array(r["lam_g"]).ravel(),
            "success": bool(st.get("success", False)),
            "status": str(st.get("return_status", "unknown")),
            "iterations": int(st.get("iter_count", 0)),
        }


def _active(problem: DesignProblem, s, lam_x, lam_g, budget_index, obj_scale: float):
    """Active bounds and budget with multipliers d(objective)/d(bound) in physical units."""
    out = list(bound_multipliers(problem, s, lam_x, obj_scale))
    if budget_index is not None and abs(lam_g[budget_index]) > 1e-12:
        out.append(
            ActiveConstraint(
                f"total_mass_ratio <= {problem.budget.limit:g}",
                problem.budget.limit,
                float(-lam_g[budget_index] * obj_scale),
            )
        )
    return tuple(out)


def refined_rounds(
    engine,
    state,
    x,
    max_rounds: int,
    deadline: float = math.inf,
    max_iterations: float = math.inf,
    spent: int = 0,
):
    """The refined IPOPT loop of every host.

    Solve on the state, let the engine refine it (true peaks on the grid, a re-graded
    quadrature, a modal host's tracked peaks) and re-solve from the last design until it
    says done; at most ``max_rounds`` solves, none started after ``deadline``.

    Parameters
    ----------
    engine : object
        Has ``ipopt_prepare(state)`` (None, or why the round is refused),
        ``ipopt_solve(state, x) -> r`` (IPOPT's result dict) and
        ``ipopt_refine(r, state, x) -> (verdict, state, x, status)``, the verdict
        ``"done"``, ``"failed"`` or ``"again"``.
    state : object
        The objective's (or the engine's) state of the first solve.
    x : numpy.ndarray
        The first solve's start, in the engine's variables.
    max_rounds : int
        Most solves.
    deadline : float, optional
        A `time.perf_counter` value (s) after which no round starts; default none.
    max_iterations : float, optional
        The user's ``max_iter``: IPOPT iterations over every round and the ``spent``
        ones before it, after which no round starts; a loop done beyond them fails, as
        IPOPT would have stopped. Default none.
    spent : int, optional
        IPOPT iterations the solve took before this loop (a start, a failed tracking).

    Returns
    -------
    r : dict or None
        The last IPOPT result (None if the first round was refused).
    x : numpy.ndarray
        The last start the engine gave.
    success : bool
        Whether the engine said done.
    status : str
        IPOPT's status, or why the loop stopped.
    iterations : int
        IPOPT iterations over every round.
    rounds : int
        Rounds run.
    """
    iterations, rounds, r = 0, 0, None
    ok, status = False, "refinement did not converge"
    while rounds < max_rounds:
        rounds += 1
        if (refused := engine.ipopt_prepare(state)) is not None:
            ok, status = False, refused
            break
        r = engine.ipopt_solve(state, x)
        iterations += r["iterations"]
        verdict, state, x, why = engine.ipopt_refine(r, state, x)
        if verdict != "again":
            ok, status = verdict == "done", r["status"]
            break
        status = f"{why} after {rounds} solves"
        if time.perf_counter() > deadline:
            status = f"refined epigraph stopped at the time cap ({WALL_TIME_S:g} s): {status}"
            break
        if spent + iterations >= max_iterations:  # the user's max_iter: no round more
            ok, status = False, over_budget(spent + iterations, max_iterations)
            break
    if ok and spent + iterations > max_iterations:  # done, but IPOPT would have stopped
        ok, status = False, over_budget(spent + iterations, max_iterations)
    return r, x, ok, status, iterations, rounds


class _Refined:
    """The steps of [`refined_rounds`][] on a 1-DOF problem: its objective's hooks, on a
    [`CompiledIpopt`][] rebuilt when the state's structure changes (refused beyond
    MAX_EPIGRAPH_TERMS), each solve capped at the deadline."""

    def __init__(self, problem: DesignProblem, options, deadline: float):
        self.problem, self.obj = problem, problem.objective
        self.options, self.deadline = options, deadline
        self.info: dict = {}
        self.comp: CompiledIpopt | None = None

    def ipopt_start(self, x0):
        """The objective's state at ``x0``, the start and the objective's rounds."""
        obj = self.obj
        state = obj.initial_state(self.problem.host, self.problem.absorbers_at(x0))
        self.comp = CompiledIpopt(self.problem, state, _capped(self.options, self.deadline))
        # the epigraph level starts at its lower bound 0 (IPOPT pushes it inside), as this
        # solver always did: starting at the start design's level leads the beam_robust
        # study into a worse local optimum (0.4836 instead of 0.4814)
        return state, (np.append(x0, 0.0) if obj.epigraph else x0), obj.max_rounds

    def ipopt_prepare(self, state) -> str | None:
        obj, n = self.obj, len(self.problem.specs)
        if obj.structure(state) == obj.structure(self.comp.state):
            return None
        terms = obj.structure(state) * n**2
        if isinstance(terms, int) and terms > MAX_EPIGRAPH_TERMS:
            return (
                f"refined epigraph refused: {obj.structure(state)} constraint points "
                f"for {n} absorbers exceed its cap ({MAX_EPIGRAPH_TERMS:g} points x "
                "absorbers^2)"
            )
        self.comp = CompiledIpopt(self.problem, state, _capped(self.options, self.deadline))
        return None

    def ipopt_solve(self, state, x) -> dict:
        comp = self.comp
        return comp.solve(p=comp.parameters(state=state), x0=x, ubg=comp.upper(state))

    def ipopt_refine(self, r, state, x):
        obj = self.obj
        s = r["x"][:-1] if obj.epigraph else r["x"]
        optimised = r["x"][-1] if obj.epigraph else r["f"]
        ref = obj.refine(self.problem.host, self.problem.absorbers_at(s), state, optimised)
        self.info = ref.info or {}
        if not r["success"] or ref.done:
            return ("done" if r["success"] else "failed"), state, x, ""
        return "again", ref.state, (np.append(s, ref.start_t) if obj.epigraph else s), ref.status


def _solve_refined(problem: DesignProblem, x0, options, deadline: float = math.inf, spent: int = 0):
    """Solve, let the objective refine its state, re-solve from the last design until the
    objective says the optimised value is the true one ([`refined_rounds`][]; ``spent``:
    IPOPT iterations already taken from the user's ``max_iter``).
    Returns the last compiled solver, its result, success, status, iterations and extra."""
    engine = _Refined(problem, options, deadline)
    state, x, max_rounds = engine.ipopt_start(x0)
    r, _, ok, status, iterations, rounds = refined_rounds(
        engine, state, x, max_rounds, deadline, _budget(options), spent
    )
    extra = {"refinement_rounds": rounds, **engine.info} if max_rounds > 1 else {}
    return engine.comp, r, ok, status, iterations, extra


def _uses_tracking(problem: DesignProblem, engine: str) -> bool:
    """Whether ``problem`` is solved by peak tracking with ``engine``.

    Parameters
    ----------
    problem
        the design problem (1-DOF host)
    engine
        ``"auto"``, ``"tracking"`` or ``"exchange"``, see ``solve_ipopt``

    Returns
    -------
    bool
        True for peak tracking, False for the refined epigraph
    """
    tracked = getattr(problem.objective, "peak_tracking", False) and engine != "exchange"
    if tracked and any("device" in spec for spec in problem.specs):
        # peak tracking lifts the TMD's transmissibility: other devices take the epigraph
        if engine == "tracking":
            raise ValueError("engine 'tracking' takes tmd absorbers only; use 'exchange'")
        tracked = False
    if tracked and engine == "auto":
        from absorber_opt.design.solvers.peak_tracking import MIN_ABSORBERS

        tracked = len(problem.specs) >= MIN_ABSORBERS
    return tracked


def one_mode_problem(problem: DesignProblem):
    """The modal problem of one mode at one point equal to a 1-DOF ``hinf`` problem that
    the 1-DOF peak tracking does not take, or to a ``chatter`` or table ``psd_h2`` whose
    linked device the 1-DOF expressions do not take ([`linked_route`][]), or None.

    The 1-DOF tracking lifts the TMD's host displacement under a force; a modal host
    tracks the peaks of any device's link and of velocity and acceleration outputs. Its
    one-mode case (shape ``1/sqrt(m)``, no residual) is this host exactly (the objectives
    agree to 1e-12: tests/test_modal_devices.py, tests/test_modal_outputs.py), and its
    design variables are the same, so the design carries over unchanged.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF host's problem.

    Returns
    -------
    ModalDesignProblem or None
        The equal problem, for ``chatter`` or a table ``psd_h2`` of the host displacement
        with a ``parallel``, ``series`` or ``hysteretic`` absorber (the rest refused by
        [`linked_refusal`][absorber_opt.design.problem.linked_refusal]), or a ``hinf``
        objective with a device other than the TMD or one output (weight 1): the host's
        displacement, velocity or acceleration, an absorber's stroke or the force
        transmitted to ground, under a force or a base acceleration (relative or absolute;
        the force relative), with at most a mass budget; None otherwise (an absorber's
        own motion, several outputs: the 1-DOF engines take it).
    """
    obj = problem.objective
    routes = ("hinf", *LINKED_ROUTE) if problem.linked else ("hinf",)  # a TMD: 1-DOF engines
    if getattr(obj, "kind", None) not in routes or problem.is_modal:
        return None
    # imported past that test: every other 1-DOF study starts without the modal modules
    from absorber_opt.design.modal_host import ModalHost
    from absorber_opt.design.modal_problem import ModalDesignProblem, measured_quantity

    resp = getattr(obj, "response", None)
    plain = resp is None or resp.is_default
    devices = {spec.get("device", "tmd") for spec in problem.specs}
    try:
        quantity = measured_quantity(resp)
    except ValueError:  # an absorber's own motion, several outputs: the 1-DOF engines
        return None
    if plain and devices == {"tmd"}:
        return None
    if not plain and resp.load == "base" and "tmdi" in devices:
        return None  # refused by the 1-DOF host itself, in its words
    if quantity == "force" and resp.motion == "absolute":
        return None  # the support spring's force is the relative motion's
    h = problem.host
    m, f_n = h.mass, h.natural_frequency_hz
    base = not plain and resp.load == "base"
    shape = 1.0 / math.sqrt(m)  # the base's pseudo-point too: Gamma / m = sqrt(m) / m
    host = ModalHost(
        frequencies_hz=np.array([f_n]),
        damping_ratios=np.array([h.damping_ratio]),
        shapes=np.full((2 if base else 1, 1), shape),
        points=("host.x", "base.x") if base else ("host.x",),  # both move in x
        residual=np.zeros((2, 2) if base else (1, 1)),
        reference="host.x",
        reference_mass=m,
        base=("base.x",) if base else (),
    )
    one = ModalDesignProblem(host)
    for spec in problem.specs:
        one.add_absorber("host.x", **spec)
    if base:  # the modal host takes the load as a load case
        one.add_base_case(1.0, "x", [f_n], motion=resp.motion)
    else:
        one.add_load_case({"host.x": 1.0}, [f_n])
    one.minimize(obj if plain else _replace(obj, response=None))
    if quantity == "stroke":  # of the output's absorber, k (y_j - y) / F as on the host
        one.set_outputs({resp.outputs[0].at: 1.0}, "stroke")
    elif not plain:  # the host's support spring and damper are the force's mount
        mount = (h.stiffness, h.damping) if quantity == "force" else None
        one.set_outputs({"host.x": 1.0}, quantity, mount=mount)
    if problem.budget is not None:
        one.subject_to(total_mass_ratio=problem.budget.limit)
    return one


#: the 1-DOF objectives whose linked devices are designed on the one-mode modal host
LINKED_ROUTE = ("chatter", "psd_h2")


def one_mode_engine(problem: DesignProblem) -> str:
    """``extra["engine"]`` of a 1-DOF problem solved as its one-mode modal problem.

    Parameters
    ----------
    problem : DesignProblem
        The 1-DOF problem ([`one_mode_problem`][] gives its modal twin).

    Returns
    -------
    str
        What solved it: hinf's peak tracking, else the modal host's own engine.
    """
    kind = problem.objective.kind
    if kind == "hinf":
        return "peak tracking on the one-mode modal host"
    how = "lifted epigraph" if kind == "chatter" else "graded band quadrature"
    return f"{kind} of a linked device by the one-mode modal host's {how}"


def _check_engine(engine: str) -> None:
    """Refuse an unknown ``engine`` of `solve_ipopt` (ValueError, one line)."""
    if engine not in ("auto", "tracking", "exchange"):
        raise ValueError(f"engine must be 'auto', 'tracking' or 'exchange', got {engine!r}")


def linked_route(method: str):
    """Decorator of the solver ``method``: a 1-DOF ``chatter`` or table ``psd_h2`` with a
    ``parallel``, ``series`` or ``hysteretic`` absorber, whose 1-DOF expressions see
    masses, dampings and stiffnesses only, is solved by ``method`` as its one-mode modal
    problem ([`one_mode_problem`][], [`via_one_mode`][]), with the same options.

    Parameters
    ----------
    method : str
        The solver's name (``"ipopt"``, ``"penalty"``).

    Returns
    -------
    callable
        ``solver -> solver`` routing those problems.
    """

    def wrap(solver):
        @functools.wraps(solver)
        def routed(problem: DesignProblem, **options) -> Solution:
            if getattr(problem.objective, "kind", None) in LINKED_ROUTE and not problem.is_modal:
                if method == "ipopt":
                    _check_engine(options.get("engine", "auto"))
                problem.check()  # its refusals first, in the 1-DOF host's words
                if (one := one_mode_problem(problem)) is not None:
                    return via_one_mode(problem, one, method, time.perf_counter(), **options)
            return solver(problem, **options)

        return routed

    return wrap


def via_one_mode(problem: DesignProblem, one, method: str, t0: float, **options) -> Solution:
    """Solve ``problem`` as its one-mode modal problem ``one`` by ``method``; the Solution
    is ``problem``'s (its mass budget's multiplier per unit mass ratio).

    Parameters
    ----------
    problem : DesignProblem
        The 1-DOF problem.
    one : ModalDesignProblem
        Its one-mode modal twin ([`one_mode_problem`][]): the same design variables.
    method : str
        ``"ipopt"`` or ``"penalty"``.
    t0 : float
        The `time.perf_counter` at which the solve began (s).
    **options
        The method's options (``x0`` among them).

    Returns
    -------
    Solution
        The design on ``problem``, its objective ``problem``'s own evaluation.
    """
    sol = one.solve(method, **options)
    active = []
    for a in sol.active_constraints:
        if a.name.startswith("total_mass <="):  # per kg -> per unit mass ratio
            limit = problem.budget.limit
            mult = a.multiplier * problem.host_mass
            active.append(ActiveConstraint(f"total_mass_ratio <= {limit:g}", limit, mult))
        else:
            active.append(a)
    # the same variables: the design's scaled values (round-off off its bounds clipped)
    s = np.clip(problem.scaled_from(sol.absorbers), 0.0, 1.0)
    return solution(
        problem,
        method,
        s,
        success=sol.success,
        status=sol.status,
        iterations=sol.iterations,
        wall_time_s=time.perf_counter() - t0,
        active_constraints=tuple(active),
        history=sol.history,
        extra={**sol.extra, "engine": one_mode_engine(problem)},
    )


@linked_route("ipopt")
def solve_ipopt(
    problem: DesignProblem,
    *,
    x0=None,
    options: dict | None = None,
    rtol: float | None = None,
    engine: str = "auto",
) -> Solution:
    """Solve a design problem with IPOPT: engines, warm start and caps as in the module docstring.

    Parameters
    ----------
    problem : DesignProblem
        The problem, a 1-DOF host's or a modal host's (that one by its own lifted NLP).
    x0 : array_like, optional
        Scaled start, shape ``(n_var,)`` (default: the problem's ``start()``: the middle
        of every range, tunings staggered, a parallel inerter near its own optimum).
    options : dict, optional
        Extra ``nlpsol``/IPOPT options; ``ipopt.max_wall_time`` (s) caps the whole solve.
    rtol : float, optional
        Refinement tolerance (``hinf``: peak; band ``h2``: quadrature); default the objective's.
    engine : {"auto", "tracking", "exchange"}
        For ``hinf``: ``"auto"`` tracks peaks, falling back to the refined epigraph;
        ``"tracking"`` or ``"exchange"`` (the refined epigraph) forces one of them.

    Returns
    -------
    Solution
        The design, polished onto its active bounds, with their multipliers in physical
        units; ``extra`` names the engine and the start. A capped solve fails, saying why.

    Raises
    ------
    ValueError
        An unknown ``engine``, or ``"tracking"`` with a device other than the TMD.
    """
    if problem.is_modal:  # a modal host: its lifted NLP, built by the problem itself
        return _modal(problem, x0, options, rtol)
    t0 = time.perf_counter()
    if rtol is not None and hasattr(problem.objective, "rtol"):
        problem = _with_objective(problem, _replace(problem.objective, rtol=rtol))
    obj = problem.objective
    _check_engine(engine)
    given = x0 is not None
    deadline = t0 + float((options or {}).get("ipopt.max_wall_time", WALL_TIME_S))
    x0 = problem.start() if x0 is None else np.asarray(x0, dtype=float)
    tracked = _uses_tracking(problem, engine)
    if not tracked and engine == "auto" and (one := one_mode_problem(problem)) is not None:
        return _via_tmd_start(problem, one, t0, x0, given, options)
    fallback = False
    if tracked:
        x0, comp, r, ok, status, iterations, extra = _tracked(problem, x0, given, options, deadline)
        s, scale = r["s"], obj.epigraph_scale(r["t"])
        fallback = not ok and engine == "auto" and iterations < _budget(options)  # some left
    if not tracked or fallback:
        done = iterations if fallback else 0
        comp, r, ok, status, iterations, extra = _solve_refined(
            problem, x0, options, deadline, done
        )
        iterations += done  # the work of a failed tracking counts
        if fallback:
            extra = {**extra, "engine": "refined epigraph (peak tracking failed)"}
        if comp.epigraph:
            s, t = r["x"][:-1], r["x"][-1]
            scale = obj.epigraph_scale(t)
        else:
            s, scale = r["x"], 1.0
    active = _active(problem, s, r["lam_x"], r["lam_g"], comp.budget_index, scale)
    s = polish(problem, s, r["lam_x"])
    return solution(
        problem,
        "ipopt",
        s,
        success=ok,
        status=status,
        iterations=iterations,
        wall_time_s=time.perf_counter() - t0,
        active_constraints=active,
        extra=extra,
    )


#: a 1-DOF ``hinf`` with this many linked absorbers starts from its TMDs' start (`_tmd_start`)
MIN_LINKED_START = 2


def _via_tmd_start(problem: DesignProblem, one, t0: float, x0, given: bool, options):
    """[`via_one_mode`][] of a 1-DOF ``hinf`` with linked devices, started (unless ``x0``
    is ``given``) from [`_tmd_start`][] with peak_tracking's WARM_OPTIONS, that start's
    iterations counted and ``extra["start"]`` saying so.

    Why: from the middle of the box two series inerters took 1056 IPOPT iterations (two
    TMDs, which track from their h2 optimum: 39), and with an inertance ratio down to 0
    stopped at 1486 at twice the optimum's peak; two parallel ones took 160. Only with a
    parallel or series inerter among them: two TMDIs (34) and hysteretic absorbers (37)
    took as many as two TMDs already, the TMDIs 92 from this start.
    """
    inerters = {spec.get("device") for spec in problem.specs} & {"parallel", "series"}
    if given or len(problem.specs) < MIN_LINKED_START or not inerters:
        return via_one_mode(problem, one, "ipopt", t0, x0=x0, options=options)
    from absorber_opt.design.modal_problem import TIED_START
    from absorber_opt.design.solvers.peak_tracking import WARM_OPTIONS

    label, pre, start = _tmd_start(problem, options)
    tied = {**WARM_OPTIONS, **TIED_START, **(options or {})}
    warm = dict(tied if label != "middle of the box" else options or {})
    budget = _budget(options)
    if math.isfinite(budget):  # the start's iterations count against the user's max_iter
        warm["ipopt.max_iter"] = max(int(budget) - pre, 0)
    sol = via_one_mode(problem, one, "ipopt", t0, x0=start, options=warm)
    extra = {**sol.extra, "start": f"the equal TMDs' {label}"}
    total = sol.iterations + pre
    status = over_budget(total, budget) if not sol.success and total >= budget else sol.status
    return _replace(sol, iterations=total, status=status, extra=extra)


def _tmd_start(problem: DesignProblem, options) -> tuple[str, int, np.ndarray]:
    """``(label, iterations, scaled start)``: the start of `_warm_start` (the h2 optimum)
    of the TMDs of the same masses, tunings and bounds (a loss factor's range halved into a
    damping ratio's), each made its device near its tuning: a ``tmdi``'s and a
    ``parallel``'s inertance at its lower bound (0: that TMD exactly), a ``series``' at
    its upper, its stiffness ``k + c^2 / b`` (the link ``k + i c w / (1 - i c / (b w))``
    is ``k + c^2 / b + i c w`` to first order in ``c / (b w)``), a ``hysteretic``'s loss
    factor ``c w_t / k = 2 zeta`` (its damping at the tuning)."""
    twin = copy.copy(problem)
    twin.specs = [_tmd_spec(spec) for spec in problem.specs]
    label, pre, s = _warm_start(twin, twin.start(), options)
    m = problem.host_mass
    out = []
    for spec, a in zip(problem.specs, twin.absorbers_at(s), strict=True):
        device, k = spec.get("device", "tmd"), a.stiffness
        b = spec.get("inertance_ratio", 0.0)
        b = m * (b[1] if device == "series" else b[0]) if isinstance(b, tuple) else m * b
        if device == "series":
            k = k + a.damping**2 / b if b > 0 else k
        eta = a.damping * math.sqrt(k / a.mass) / k if device == "hysteretic" else 0.0
        damping = 0.0 if device == "hysteretic" else a.damping
        out.append(
            _replace(a, device=device, stiffness=k, damping=damping, inertance=b, loss_factor=eta)
        )
    return label, pre, np.clip(problem.scaled_from(out), 0.0, 1.0)


def _tmd_spec(spec: dict) -> dict:
    """The TMD spec of a linked absorber's ``spec``: its mass, tuning and damping ratio (a
    hysteretic one's loss factor halved)."""
    out = {q: v for q, v in spec.items() if q in ("mass_ratio", "damping_ratio", "tuning_hz")}
    if spec.get("device") == "hysteretic":
        eta = spec["loss_factor"]
        out["damping_ratio"] = tuple(0.5 * v for v in eta) if isinstance(eta, tuple) else 0.5 * eta
    return out


def _modal(problem, x0, options, rtol) -> Solution:
    """IPOPT on a modal host: [`refined_rounds`][] over the problem's own steps (its
    lifted NLP, local reduction at its peaks), with the extra ``nlpsol`` options on a copy
    of the problem."""
    import copy

    t0 = time.perf_counter()
    if options:
        problem = copy.copy(problem)
        problem.options = {**problem.options, **options}
    sol = _modal_from(problem, x0, rtol, t0)
    if sol.status != INFEASIBLE or x0 is not None or problem.stroke_m is None:
        return sol
    # a stroke limit is not convex: IPOPT's restoration can stop at a local minimum of
    # its violation. Heavier, more damped absorbers move less: one more start there.
    again = _modal_from(problem, stroke_start(problem), rtol, t0, spent=sol.iterations)
    iterations = sol.iterations + again.iterations  # both runs' work, either way
    if not again.success:
        note = f"the heaviest, most damped start ended too: {again.status}"
        extra = {**sol.extra, "second_start": note}
        return _replace(sol, iterations=iterations, wall_time_s=again.wall_time_s, extra=extra)
    start = f"heaviest and most damped (the default start ended: {sol.status})"
    return _replace(again, iterations=iterations, extra={**again.extra, "start": start})


#: IPOPT's status for a local minimum of the constraint violation
INFEASIBLE = "Infeasible_Problem_Detected"


def _modal_from(problem, x0, rtol, t0: float, spent: int = 0) -> Solution:
    """One run of the modal problem's refined rounds from ``x0`` (None: its default),
    within the user's ``max_iter`` less the ``spent`` iterations of an earlier run."""
    state, x, rounds = problem.ipopt_start(x0, **({} if rtol is None else {"rtol": rtol}))
    budget = _budget(problem.options)
    r, x, ok, status, iterations, _ = refined_rounds(
        problem, state, x, rounds, max_iterations=budget, spent=spent
    )
    return problem.ipopt_solution(r, x, ok, status, iterations, time.perf_counter() - t0)


def stroke_start(problem: DesignProblem) -> np.ndarray:
    """The scaled start whose absorbers move least: masses, inertances, damping ratios
    and loss factors at their upper bounds, tunings where the default start puts them.

    Parameters
    ----------
    problem : DesignProblem
        The design problem (its free variables).

    Returns
    -------
    numpy.ndarray
        Scaled start, shape ``(n_variables,)``, in [0, 1].
    """
    s = problem.start()
    for i, v in enumerate(problem.variables):
        if v.quantity != "tuning_hz":
            s[i] = 1.0
    return s


def _tracked(problem: DesignProblem, x0, given: bool, options, deadline: float = math.inf):
    """Peak tracking from ``x0`` if ``given``, else from `_warm_start`. Returns the
    start used and what
    [`.peak_tracking.solve_tracked`][absorber_opt.design.solvers.peak_tracking.solve_tracked]
    returns, the start solve's
    iterations counted and ``extra["start"]`` saying where it started."""
    from absorber_opt.design.solvers.peak_tracking import solve_tracked

    start, pre, x0 = ("given", 0, x0) if given else _warm_start(problem, x0, options)
    comp, r, ok, status, iterations, extra = solve_tracked(
        problem,
        x0,
        _capped(options, deadline),
        deadline=deadline,
        max_iterations=_budget(options),
        spent=pre,
    )
    return x0, comp, r, ok, status, iterations + pre, {**extra, "start": start}


def _budget(options: dict | None) -> float:
    """The user's ``ipopt.max_iter``: IPOPT iterations over every solve of one design
    (its start, rounds and fallback), infinite if not given."""
    return float((options or {}).get("ipopt.max_iter", math.inf))


def _warm_start(problem: DesignProblem, x0, options):
    """The start of a tracked solve: the optimum of the objective's ``start_objective``
    (hook; ``hinf`` gives the mean square over all frequencies, see its docstring) on the
    same bounds and mass budget, when that solves; else ``x0``. Returns ``(label,
    iterations, scaled start)``."""
    hook = getattr(problem.objective, "start_objective", None)
    if hook is None:
        return "middle of the box", 0, x0
    start = hook()
    try:
        sol = solve_ipopt(_with_objective(problem, start), x0=x0, options=options)
    except (RuntimeError, ValueError):  # e.g. an undamped system: no mean square
        return "middle of the box", 0, x0
    if not sol.success:
        return "middle of the box", sol.iterations, x0
    return f"{start.kind} optimum", sol.iterations, problem.scaled_from(sol.absorbers)


def _with_objective(problem: DesignProblem, objective) -> DesignProblem:
    """A copy of the problem with another objective (the caller's stays untouched)."""
    import copy

    out = copy.copy(problem)
    out.objective = objective
    return out
