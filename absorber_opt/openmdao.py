"""OpenMDAO components of a design problem: its absorbers in, its objective and constraints out.

The ``openmdao`` extra. [`AbsorberComponent`][] is an ``ExplicitComponent`` whose inputs
are the free absorber quantities of a [`DesignProblem`][absorber_opt.design.problem.DesignProblem]
in physical units (``absorber0_mass_ratio`` -, ``absorber0_damping_ratio`` -,
``absorber0_tuning_hz`` Hz, ...) and whose outputs are

- ``objective``: the problem's objective (dimensionless, as ``prob.evaluate`` gives it);
- ``total_mass_ratio``: the sum of the absorbers' mass ratios (fixed ones included), -;
- ``stroke_constraint`` (a modal host with a stroke limit only):
  ``(|stroke| / stroke_m)^2 - 1`` for each absorber at each load-case frequency, <= 0
  when feasible.

Values and partials come from one CasADi function built in ``setup``: the same expressions
the toolkit's IPOPT solves, differentiated exactly (CasADi's algorithmic derivatives; no
finite differences). [`StudyGroup`][] wraps a whole study: the free quantities as design
variables within their bounds (scaled by OpenMDAO to [0, 1], as the toolkit's solvers
see them), the objective, and the study's mass and stroke limits as constraints;
[`driver_problem`][] sets it up under a ``ScipyOptimizeDriver``, with OpenMDAO's reports
switched off (by default OpenMDAO writes ``<script>_out/reports`` folders into the current
folder).

Supported objectives: ``drive`` on 1-DOF and modal hosts, and ``h2`` over all frequencies
on a 1-DOF host (its exact Lyapunov callback). Not supported: ``hinf`` (a maximum over
frequency, not differentiable: the toolkit solves it in epigraph form with refined
frequency points) and ``h2`` over a band (its quadrature is re-graded to each design).
"""

from __future__ import annotations

import numpy as np

from absorber_opt.errors import InputError

try:
    import openmdao.api as om
except ImportError:
    raise InputError(
        "absorber_opt.openmdao needs OpenMDAO: pip install 'absorber-opt[openmdao]'"
    ) from None

UNITS = {"mass_ratio": None, "damping_ratio": None, "tuning_hz": "Hz"}


def input_name(absorber: int, quantity: str) -> str:
    """OpenMDAO name of a free quantity (``absorbers[0].mass_ratio`` cannot be one).

    Parameters
    ----------
    absorber : int
        Absorber index in the problem, from 0.
    quantity : str
        Design quantity: ``"mass_ratio"``, ``"damping_ratio"``, ``"tuning_hz"``, ...

    Returns
    -------
    str
        ``"absorber<absorber>_<quantity>"``, e.g. ``"absorber0_tuning_hz"``.
    """
    return f"absorber{absorber}_{quantity}"


def _refuse(problem) -> None:
    kind = problem.objective.kind
    if kind == "drive" or (
        kind == "h2" and not problem.is_modal and problem.objective.band_hz is None
    ):
        return
    raise ValueError(
        f"objective {kind!r}{' over a band' if kind == 'h2' else ''} is not supported by "
        "absorber_opt.openmdao (drive, or h2 over all frequencies on a 1-DOF host): "
        "solve it with prob.solve('ipopt')"
    )


def _expressions_1dof(problem, s):
    """Objective of a 1-DOF host in the scaled design ``s`` (CasADi)."""
    import casadi as cs

    obj, host = problem.objective, problem.host
    ma, ca, ka = problem.physical(s)
    state = obj.initial_state(host, problem.absorbers_at(problem.start()))
    par = cs.DM(obj.parameter_values(state))
    f = obj.expressions(
        host.mass,
        host.damping,
        host.stiffness,
        ma,
        ca,
        ka,
        [par[j] for j in range(par.numel())],
        state,
    )
    return f, type(f)(0, 1)  # no stroke rows


def _expressions_modal(problem, s):
    """Objective and stroke rows of a modal host: its eliminated NLP (``_nlp``) at ``s``."""
    import casadi as cs

    x, f, g, names = problem._nlp(None)
    rows = [i for i, n in enumerate(names) if n[0] == "stroke"]
    nlp = cs.Function("nlp", [x], [f, g[rows] if rows else cs.MX(0, 1)])
    return nlp(cs.vertcat(*s))


def casadi_functions(problem):
    """``(value, jacobian)`` CasADi functions of the physical free quantities ``v``.

    ``value(v)`` gives ``(objective, total_mass_ratio, stroke_constraint)``;
    ``jacobian(v)`` their derivatives with respect to ``v`` (rows: outputs, columns: the
    variables in ``problem.variables`` order). The chain rule through the scaling
    ``s = (v - low) / (high - low)`` is CasADi's.

    Parameters
    ----------
    problem : DesignProblem
        A checked problem with a supported objective (``drive``, or ``h2`` over all
        frequencies on a 1-DOF host; ValueError otherwise).

    Returns
    -------
    value : casadi.Function
        ``v -> (objective, total_mass_ratio, stroke_constraint)``, ``v`` the
        ``(n_variables,)`` free quantities in physical units (- or Hz); the stroke rows are
        empty without a stroke limit.
    jacobian : casadi.Function
        ``v -> `` the three outputs' Jacobians, each ``(n_out, n_variables)``.
    """
    import casadi as cs

    problem.check()
    _refuse(problem)
    variables = problem.variables
    sym = cs.MX if problem.is_modal or problem.objective.symbol == "MX" else cs.SX
    v = sym.sym("v", len(variables))
    s = [(v[j] - var.low) / (var.high - var.low) for j, var in enumerate(variables)]
    build = _expressions_modal if problem.is_modal else _expressions_1dof
    f, stroke = build(problem, s)
    total = sum(q["mass_ratio"] for q in problem.quantities(s))
    outs = [f, total + sym(0), stroke]  # + sym(0): a symbol even if every mass is fixed
    value = cs.Function("value", [v], outs)
    jac = cs.Function("jacobian", [v], [cs.jacobian(o, v) for o in outs])
    return value, jac


class AbsorberComponent(om.ExplicitComponent):
    """The absorbers' free quantities in, objective and constraint values out (see the
    module docstring); option ``problem``: a `DesignProblem` with its objective."""

    def initialize(self):
        """Declare the option ``problem`` (the DesignProblem, not recorded)."""
        self.options.declare("problem", recordable=False, desc="absorber_opt DesignProblem")

    def setup(self):
        """Build the CasADi functions and add one input per free quantity (physical units,
        starting at ``problem.start()``) and the outputs."""
        problem = self.options["problem"]
        self._value, self._jac = casadi_functions(problem)
        self._names = [input_name(v.absorber, v.quantity) for v in problem.variables]
        start = problem.values_at(problem.start())
        for name, var, x in zip(self._names, problem.variables, start, strict=True):
            self.add_input(name, val=x, units=UNITS[var.quantity])
        self.add_output("objective", val=0.0, desc="objective, dimensionless")
        self.add_output("total_mass_ratio", val=0.0, desc="sum of the mass ratios, -")
        self._n_stroke = int(self._value.size1_out(2))
        if self._n_stroke:
            self.add_output(
                "stroke_constraint",
                shape=self._n_stroke,
                desc="(|stroke| / stroke_m)^2 - 1, <= 0 feasible",
            )

    def setup_partials(self):
        """Declare the partials of the (output, input) pairs CasADi's Jacobian holds."""
        # only the pairs CasADi's Jacobian holds structurally (the mass sum has no damping
        # or tuning terms): OpenMDAO then checks and assembles only those
        self._pairs = set()
        sparsity = [self._jac.sparsity_out(i) for i in range(self._jac.n_out())]
        for out, J in zip(self._out_names(), sparsity, strict=False):
            for j in set(J.get_col()):
                self._pairs.add((out, self._names[j]))
                self.declare_partials(out, self._names[j])

    def _v(self, inputs) -> np.ndarray:
        return np.array([float(inputs[n][0]) for n in self._names])

    def _out_names(self) -> list[str]:
        return ["objective", "total_mass_ratio"] + (["stroke_constraint"] * bool(self._n_stroke))

    def compute(self, inputs, outputs):
        """Evaluate the objective and constraints at the inputs.

        Parameters
        ----------
        inputs : openmdao.vectors.vector.Vector
            The free quantities, physical units (- or Hz).
        outputs : openmdao.vectors.vector.Vector
            Set here: ``objective``, ``total_mass_ratio`` (-) and any
            ``stroke_constraint`` (-, <= 0 feasible).
        """
        vals = self._value(self._v(inputs))
        for name, val in zip(self._out_names(), vals, strict=False):
            outputs[name] = np.array(val).ravel()

    def compute_partials(self, inputs, partials):
        """The exact derivatives of the outputs at the inputs (CasADi's Jacobian).

        Parameters
        ----------
        inputs : openmdao.vectors.vector.Vector
            The free quantities, physical units (- or Hz).
        partials : openmdao.jacobians.jacobian.Jacobian
            Set here: the declared (output, input) derivatives, per unit of the input.
        """
        jacs = self._jac(self._v(inputs))
        for out, J in zip(self._out_names(), jacs, strict=False):
            J = np.array(J)
            for j, name in enumerate(self._names):
                if (out, name) in self._pairs:
                    partials[out, name] = J[:, j]


def _problem_of(study):
    """The DesignProblem of a study object, a study name or file, or a problem itself."""
    from absorber_opt.design.problem import DesignProblem
    from absorber_opt.design.study import load_study

    if isinstance(study, DesignProblem):
        return study
    if isinstance(study, str):
        study = load_study(study)
    return study.problem()


def mass_ratio_limit(problem) -> float | None:
    """The limit on the total mass ratio (-) of a problem's constraints, if any.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF or modal host's problem.

    Returns
    -------
    float or None
        The mass budget (a modal host's ``total_mass_kg`` over its reference mass), -, or
        None without one.
    """
    if problem.is_modal:
        m = problem.total_mass_kg
        return None if m is None else m / problem.host_mass
    return None if problem.budget is None else problem.budget.limit


class StudyGroup(om.Group):
    """A study as an OpenMDAO group: design variables, objective and constraints.

    Parameters
    ----------
    study : Study, str or DesignProblem
        A loaded study ([`absorber_opt.design.study.load_study`][]), a study name or
        file, or a problem with its objective.
    **kwargs
        OpenMDAO's options of an ``om.Group``.
    """

    def __init__(self, study=None, **kwargs):
        super().__init__(**kwargs)
        self.problem = _problem_of(study)

    def setup(self):
        """Add the [`AbsorberComponent`][], the design variables within their bounds (scaled
        to [0, 1]), the objective and the mass and stroke constraints."""
        p = self.problem
        self.add_subsystem("absorbers", AbsorberComponent(problem=p), promotes=["*"])
        for var in p.variables:
            # ref0/ref: OpenMDAO's driver sees (v - low)/(high - low), the toolkit's scaling
            self.add_design_var(
                input_name(var.absorber, var.quantity),
                lower=var.low,
                upper=var.high,
                ref0=var.low,
                ref=var.high,
            )
        self.add_objective("objective")
        limit = mass_ratio_limit(p)
        if limit is not None:
            self.add_constraint("total_mass_ratio", upper=limit, ref=limit)
        if getattr(p, "stroke_m", None) is not None:
            self.add_constraint("stroke_constraint", upper=0.0)

    def values(self, prob: om.Problem) -> tuple[float, ...]:
        """The free quantities (physical units) in ``prob``, in ``problem.variables`` order.

        Parameters
        ----------
        prob : openmdao.api.Problem
            A set-up problem holding this group.

        Returns
        -------
        tuple of float
            One value per free quantity, - or Hz.
        """
        return tuple(
            float(
                prob.get_val(
                    f"{self.pathname}.{input_name(v.absorber, v.quantity)}"
                    if self.pathname
                    else input_name(v.absorber, v.quantity)
                )[0]
            )
            for v in self.problem.variables
        )

    def scaled(self, prob: om.Problem) -> np.ndarray:
        """The toolkit's scaled design ``s`` in ``[0, 1]`` of the values in ``prob``.

        Parameters
        ----------
        prob : openmdao.api.Problem
            A set-up problem holding this group.

        Returns
        -------
        numpy.ndarray
            ``(n_variables,)`` scaled design, for ``problem.absorbers_at`` and the like.
        """
        return np.array(
            [v.scaled(x) for v, x in zip(self.problem.variables, self.values(prob), strict=True)]
        )


def driver_problem(
    study, optimizer: str = "SLSQP", tol: float = 1e-12, maxiter: int = 500
) -> tuple[om.Problem, StudyGroup]:
    """An ``om.Problem`` with [`StudyGroup`][] as its model under ScipyOptimizeDriver.

    Parameters
    ----------
    study : Study, str or DesignProblem
        As for [`StudyGroup`][].
    optimizer : str, optional
        ``ScipyOptimizeDriver``'s optimizer (default ``"SLSQP"``).
    tol : float, optional
        The driver's convergence tolerance (default 1e-12).
    maxiter : int, optional
        The driver's largest number of iterations (default 500).

    Returns
    -------
    (om.Problem, StudyGroup)
        Set up; call ``prob.run_driver()``. Its design starts where the toolkit's solvers
        start (``problem.start()``).
    """
    group = StudyGroup(study)
    prob = om.Problem(model=group, reports=False)  # no report folders in the current folder
    prob.driver = om.ScipyOptimizeDriver(optimizer=optimizer, tol=tol, maxiter=maxiter)
    prob.driver.options["disp"] = False
    prob.setup()
    return prob, group
