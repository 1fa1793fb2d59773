"""What a design costs and how far it can be trusted: Pareto fronts and Monte Carlo.

[`pareto_front`][] trades total added mass against the objective by the
epsilon-constraint method: the study is solved under an ascending sequence of budgets on
the total mass ratio, each solve started from the previous optimum (a warm start: the next
budget's optimum is near). Each point reports the budget's multiplier, d(objective)/d(mass)
per kg: what the next kilogram buys.

[`monte_carlo`][] evaluates designs over seeded random scenarios: host natural frequency
off by a relative ``host_frequency_tol`` (uniform), each absorber's tuning and damping ratio
off by ``tuning_tol`` and ``damping_tol`` (manufacturing tolerance, uniform and
independent), and, for a drive objective, the rotor speed spread by ``rpm_tol`` (the drive
frequencies scale with it). It gives percentiles of the objective and of the reduction
``1 - J(with absorbers) / J(bare host)`` under the same scenario.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.problem import DesignProblem

PERCENTILES = (5.0, 50.0, 95.0)


def pareto_front(study: str, budgets: Sequence[float], method: str = "ipopt") -> list[dict]:
    """Optimum against the total mass-ratio budget, warm-started along ascending budgets.

    Parameters
    ----------
    study : str
        A study file (path or shipped name) of a 1-DOF host with free mass ratios.
    budgets : sequence of float
        Budgets on the total mass ratio (dimensionless, ``sum m_a / m_host``), solved in
        ascending order whatever the order given; each replaces
        ``constraints.total_mass_ratio``.
    method : str, optional
        The solver (default ``"ipopt"``), with the study's options for it.

    Returns
    -------
    list of dict
        One row per budget, ascending: ``budget_mass_ratio`` (-), ``budget_mass_kg`` (kg),
        ``total_mass_kg`` (kg), ``objective`` (dimensionless), ``success``, ``status`` and
        ``multiplier_per_kg``: d(objective)/d(budget mass), 1/kg (negative: more mass,
        lower objective), ``nan`` where the budget is not active or the absorbers' own
        mass-ratio bounds are too. A failed solve has ``nan`` mass and objective.
    """
    from absorber_opt.design.study import load_study

    rows, x0 = [], None
    lo_total, hi_total = _mass_ratio_range(load_study(study).specs)
    for b in sorted(float(v) for v in budgets):
        st = load_study(study, {"constraints.total_mass_ratio": b})
        prob = st.problem()
        sol = prob.solve(method, x0=x0, **st.solver_options.get(method, {}))
        if sol.success:
            x0 = prob.scaled_from(sol.absorbers)
        mult = next(
            (c.multiplier for c in sol.active_constraints if c.name.startswith("total_mass")),
            math.nan,
        )
        if not lo_total < b < hi_total:  # the bounds are active too: no unique multiplier
            mult = math.nan
        m_host = st.host.mass
        rows.append(
            {
                "budget_mass_ratio": b,
                "budget_mass_kg": b * m_host,
                "total_mass_kg": sum(a.mass for a in sol.absorbers) if sol.success else math.nan,
                "objective": sol.objective if sol.success else math.nan,
                "success": bool(sol.success),
                "status": sol.status,
                "multiplier_per_kg": mult / m_host,
            }
        )
    return rows


#: the limit's name in a Solution's active constraints (bounds there are named too)
LIMIT_KEYS = {"total_mass_kg": "total_mass <=", "stroke_m": ".stroke <="}


def modal_pareto_front(
    study: str, limits: Sequence[float], key: str = "total_mass_kg", method: str = "ipopt"
) -> list[dict]:
    """Optimum of a modal study against its total-mass (kg) or stroke (m) limit.

    Each limit replaces ``constraints.<key>`` of the study, which is then solved.

    Parameters
    ----------
    study : str
        A modal study file (path or shipped name).
    limits : sequence of float
        The limits, solved in ascending order: kg for ``total_mass_kg``, m for
        ``stroke_m``.
    key : {"total_mass_kg", "stroke_m"}
        The constraint the limits replace.
    method : str, optional
        The solver (default ``"ipopt"``).

    Returns
    -------
    list of dict
        One row per limit: ``limit``, ``limit_key``, ``total_mass_kg`` (kg),
        ``max_stroke_m`` (m, the largest absorber stroke under the study's load cases),
        ``objective`` (dimensionless), ``success``, ``status`` and ``multiplier``:
        d(objective)/d(limit) in 1/kg or 1/m (the sum over the active stroke constraints,
        which all share the limit), ``nan`` where none is active.

    Raises
    ------
    ValueError
        An unknown ``key``, or a study that is not modal.
    """
    from absorber_opt.design.study import load_study

    if key not in LIMIT_KEYS:
        raise ValueError(f"key must be one of {sorted(LIMIT_KEYS)}, got {key!r}")
    rows = []
    for b in sorted(float(v) for v in limits):
        st = load_study(study, {f"constraints.{key}": b})
        if not st.problem().is_modal:
            raise ValueError(f"{study}: a stroke or kg front needs a modal study")
        sol = st.solve(method)
        act = [c.multiplier for c in sol.active_constraints if LIMIT_KEYS[key] in c.name]
        prob = st.problem()
        strokes = (
            [
                np.abs(prob.response(sol.absorbers, c.frequencies_hz, c)[1]).max()
                for c in st.load_cases
            ]
            if sol.success
            else [math.nan]
        )
        rows.append(
            {
                "limit": b,
                "limit_key": key,
                "total_mass_kg": sum(a.mass for a in sol.absorbers) if sol.success else math.nan,
                "max_stroke_m": float(max(strokes)),
                "objective": sol.objective if sol.success else math.nan,
                "success": bool(sol.success),
                "status": sol.status,
                "multiplier": float(sum(act)) if act and sol.success else math.nan,
            }
        )
    return rows


def _mass_ratio_range(specs) -> tuple[float, float]:
    """Smallest and largest total mass ratio the absorbers' own bounds allow."""
    lo = sum(
        s["mass_ratio"][0] if isinstance(s["mass_ratio"], tuple) else s["mass_ratio"] for s in specs
    )
    hi = sum(
        s["mass_ratio"][1] if isinstance(s["mass_ratio"], tuple) else s["mass_ratio"] for s in specs
    )
    return lo, hi


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """Relative half-widths of the uniform scenario distributions (0.05 = +/- 5 %).

    Each is dimensionless; 0 keeps that quantity nominal.

    Parameters
    ----------
    host_frequency_tol : float, optional
        Of the host's natural frequency (every retained mode of a modal host), its
        damping ratio kept (default 0.05).
    tuning_tol : float, optional
        Of each absorber's tuning frequency, independently (default 0.02).
    damping_tol : float, optional
        Of each absorber's damping ratio, independently (default 0.2).
    rpm_tol : float, optional
        Of the rotor speed, which scales a drive objective's frequencies; other
        objectives ignore it (default 0).
    """

    host_frequency_tol: float = 0.05
    tuning_tol: float = 0.02
    damping_tol: float = 0.2
    rpm_tol: float = 0.0


def scenarios(n: int, n_absorbers: int, tol: Tolerances, seed: int = 0) -> np.ndarray:
    """Seeded random scenarios: relative factors, uniform within the tolerances.

    Parameters
    ----------
    n : int
        Number of scenarios.
    n_absorbers : int
        Number of absorbers ``N``.
    tol : Tolerances
        Relative half-widths of the uniform distributions.
    seed : int, optional
        Seed of numpy's default generator (the same seed gives the same scenarios).

    Returns
    -------
    numpy.ndarray
        Factors around 1, shape ``(n, 2 + 2 N)``: per row the host frequency, the rotor
        speed, the ``N`` absorber tunings and the ``N`` absorber damping ratios.
    """
    rng = np.random.default_rng(seed)
    widths = [tol.host_frequency_tol, tol.rpm_tol]
    widths += [tol.tuning_tol] * n_absorbers + [tol.damping_tol] * n_absorbers
    return 1.0 + rng.uniform(-1.0, 1.0, (n, len(widths))) * np.array(widths)


def perturbed(host, absorbers: Sequence[Absorber], factors: np.ndarray):
    """The host and absorbers of one scenario (masses kept; stiffness ~ frequency^2).

    A 1-DOF [`Host`][] has its natural frequency scaled by ``factors[0]``; a modal host
    every retained mode (and its residual flexibility by ``1 / factors[0]^2``), each
    damping ratio kept. Each absorber's tuning is scaled by its tuning factor and its
    damping ratio by its damping factor.

    Parameters
    ----------
    host : Host or ModalHost
        The nominal host.
    absorbers : sequence of Absorber
        The nominal absorbers (may be empty: the bare host).
    factors : numpy.ndarray
        One scenario, a row of [`scenarios`][], shape ``(2 + 2 N,)`` with
        ``N = len(absorbers)`` (without absorbers: the host and rpm factors only).

    Returns
    -------
    host : Host or ModalHost
        The scenario's host.
    absorbers : tuple of Absorber
        The scenario's absorbers: masses (kg), devices and inertances (kg) kept,
        stiffness (N/m) times the tuning factor squared, damping (N s/m) times the tuning
        and damping factors, a hysteretic absorber's loss factor times the damping factor.
    """
    fh, n = factors[0], len(absorbers)
    if isinstance(host, Host):
        h = Host(host.mass, host.stiffness * fh**2, host.damping * fh)  # same damping ratio
    else:
        h = dataclasses.replace(
            host, frequencies_hz=host.frequencies_hz * fh, residual=host.residual / fh**2
        )
    out = []
    for a, ft, fz in zip(absorbers, factors[2 : 2 + n], factors[2 + n :], strict=True):
        # the device kept (inertance as built); an elastomer's loss factor is its damping
        loss = {"loss_factor": a.loss_factor * fz} if a.device == "hysteretic" else {}
        out.append(
            dataclasses.replace(
                a, stiffness=a.stiffness * ft**2, damping=a.damping * ft * fz, **loss
            )
        )
    return h, tuple(out)


def scenario_value(problem, host, absorbers: Sequence[Absorber], rpm_factor: float) -> float:
    """The objective of a scenario's design, on a 1-DOF problem or a modal one.

    Parameters
    ----------
    problem : DesignProblem
        The problem whose objective (and, modal, load cases) is evaluated.
    host : Host or ModalHost
        The scenario's host (from [`perturbed`][]).
    absorbers : sequence of Absorber
        The scenario's absorbers (empty: the bare host).
    rpm_factor : float
        Scale of the drive frequencies (rotor speed over nominal); ignored by other
        objectives.

    Returns
    -------
    float
        The objective, dimensionless.
    """
    if not problem.is_modal:
        return float(_scenario_objective(problem, rpm_factor).value(host, absorbers))
    import copy

    scenario = copy.copy(problem)
    scenario.host = host
    if problem.kind == "drive" and rpm_factor != 1.0:
        scenario.load_cases = [
            dataclasses.replace(c, frequencies_hz=tuple(f * rpm_factor for f in c.frequencies_hz))
            for c in problem.load_cases
        ]
    return float(scenario.evaluate(absorbers))


def _scenario_objective(problem: DesignProblem, rpm_factor: float):
    obj = problem.objective
    if obj.kind == "drive" and rpm_factor != 1.0:
        return dataclasses.replace(
            obj, frequencies_hz=tuple(f * rpm_factor for f in obj.frequencies_hz)
        )
    return obj


def monte_carlo(
    problem: DesignProblem,
    designs: dict[str, Sequence[Absorber]],
    n: int = 1000,
    tol: Tolerances = Tolerances(),
    seed: int = 0,
) -> dict[str, dict]:
    """Percentiles of the objective and of the reduction for each design, same scenarios.

    Parameters
    ----------
    problem : DesignProblem
        The problem whose host and objective are evaluated.
    designs : dict of str to sequence of Absorber
        Named designs, each with the same number of absorbers.
    n : int, optional
        Number of scenarios (default 1000).
    tol : Tolerances, optional
        Relative half-widths of the uniform distributions.
    seed : int, optional
        Seed of the scenarios (the same for every design).

    Returns
    -------
    dict of str to dict
        Per design ``objective_p5``, ``objective_p50``, ``objective_p95``, ``reduction_p5``,
        ``reduction_p50``, ``reduction_p95``, ``objective_nominal`` and
        ``worst_objective``; the objective is dimensionless and the reduction
        ``1 - J / J_bare`` (same scenario) too.

    Raises
    ------
    ValueError
        Designs with different numbers of absorbers.
    """
    n_abs = {len(d) for d in designs.values()}
    if len(n_abs) != 1:
        raise ValueError("every design needs the same number of absorbers")
    factors = scenarios(n, n_abs.pop(), tol, seed)
    out = {}
    for name, absorbers in designs.items():
        j, bare = np.empty(n), np.empty(n)
        for i, fac in enumerate(factors):
            host, absorbers_i = perturbed(problem.host, absorbers, fac)
            j[i] = scenario_value(problem, host, absorbers_i, fac[1])
            bare[i] = scenario_value(problem, host, (), fac[1])
        red = 1.0 - j / bare
        stats = {f"objective_p{p:g}": float(np.percentile(j, p)) for p in PERCENTILES}
        stats |= {f"reduction_p{p:g}": float(np.percentile(red, p)) for p in PERCENTILES}
        stats["objective_nominal"] = scenario_value(problem, problem.host, absorbers, 1.0)
        stats["worst_objective"] = float(j.max())
        out[name] = stats
    return out


def robust_design(
    problem: DesignProblem,
    factors: np.ndarray,
    options: dict | None = None,
    percentile: float | None = None,
) -> tuple[tuple[Absorber, ...], float, bool, str]:
    """Minimise the worst drive objective, or a stated percentile of it, over scenarios.

    Worst case (``percentile`` None or 100), one NLP: ``min t`` subject to ``J_i(s) <= t``
    for every scenario ``i`` (rows of ``factors``, as [`scenarios`][] gives them: host
    frequency, rpm, absorber tunings and dampings) and the problem's bounds and mass
    budget. The absorbers' nominal values are the variables; each scenario sees them
    mistuned by its factors.

    Percentile ``p`` in (0, 100): the sample percentile (the ``k``-th smallest ``J_i``,
    ``k = ceil(p S / 100)`` of ``S`` scenarios) is not smooth, so the NLP minimises the
    conditional value at risk (Rockafellar-Uryasev: ``t + sum(u_i) / (S - k)`` with
    ``u_i >= J_i - t``, ``u_i >= 0``), a smooth upper bound of the percentile. The design
    is then improved on the percentile itself: the worst case over the ``k`` scenarios
    below the percentile is minimised (every design's percentile is at most the worst of
    any ``k`` scenarios, so a step never raises it), until that set stops changing.

    Parameters
    ----------
    problem : DesignProblem
        A problem with the ``drive`` objective (1-DOF or modal host).
    factors : numpy.ndarray
        The scenarios, shape ``(S, 2 + 2 N)`` (one row is taken as one scenario).
    options : dict, optional
        Extra CasADi ``nlpsol``/IPOPT options.
    percentile : float, optional
        The percentile minimised, in (0, 100]; None (default) or 100: the worst case.

    Returns
    -------
    absorbers : tuple of Absorber
        The robust design (nominal values).
    value : float
        Its worst objective over the scenarios, or its percentile (dimensionless).
    success : bool
        Whether IPOPT succeeded.
    status : str
        IPOPT's return status.

    Raises
    ------
    ValueError
        An objective other than ``drive``, an inerter to another dof, or a percentile
        outside (0, 100].
    """
    problem.check()
    if problem.objective.kind != "drive":
        raise ValueError("robust_design: the scenario NLP is written for the drive objective")
    if any(t is not None for t in getattr(problem, "inerter_to", ())):
        raise ValueError("robust_design: the scenario NLP takes no tmdi with inerter_to")
    factors = np.atleast_2d(np.asarray(factors, dtype=float))
    if percentile is None or percentile >= 100.0:
        s, ok, status = _scenario_nlp(problem, factors, options, None, problem.start())
        absorbers = problem.absorbers_at(s)
        return absorbers, _worst(problem, absorbers, factors), ok, status
    if not 0.0 < percentile < 100.0:
        raise ValueError(f"percentile must be in (0, 100], got {percentile}")
    k = max(1, math.ceil(percentile * len(factors) / 100.0))
    s, ok, status = _scenario_nlp(problem, factors, options, k, problem.start())
    best = _percentile_of(problem, problem.absorbers_at(s), factors, k)
    for _ in range(10):  # each round: min-max over the k scenarios below the percentile
        if not ok:
            break
        keep = np.sort(np.argsort(best[1])[:k])
        s2, ok2, status2 = _scenario_nlp(problem, factors[keep], options, None, s)
        trial = _percentile_of(problem, problem.absorbers_at(s2), factors, k)
        if not ok2 or trial[0] >= best[0] * (1 - 1e-12):
            break
        s, best, status = s2, trial, status2
        if np.array_equal(np.sort(np.argsort(trial[1])[:k]), keep):
            break
    return problem.absorbers_at(s), best[0], ok, status


def _scenario_terms(problem: DesignProblem, s, factors: np.ndarray) -> list:
    """Symbolic drive objective ``J_i(s)`` of each scenario (CasADi)."""
    if problem.is_modal:
        return [_modal_scenario_term(problem, s, fac) for fac in factors]
    obj, n, h = problem.objective, len(problem.specs), problem.host
    ma, ca, ka = problem.physical(s)
    out = []
    for fac in factors:
        ft, fz = fac[2 : 2 + n], fac[2 + n :]
        ka_i = [ka[j] * ft[j] ** 2 for j in range(n)]
        ca_i = [ca[j] * ft[j] * fz[j] for j in range(n)]
        freqs = [f * fac[1] for f in obj.frequencies_hz]
        out.append(
            obj.symbolic(
                h.mass,
                h.damping * fac[0],
                h.stiffness * fac[0] ** 2,
                ma,
                ca_i,
                ka_i,
                freqs,
                obj.weights,
            )
        )
    return out


def _modal_scenario_term(problem, s, fac):
    """The drive objective of one scenario on a modal host (CasADi MX): the host's modes
    and the drive frequencies scaled, each absorber mistuned, as [`scenario_value`][]
    evaluates it."""
    import copy

    import casadi as cs

    n = len(problem.specs)
    scenario = copy.copy(problem)
    scenario.host, _ = perturbed(problem.host, (), fac[:2])
    scenario.load_cases = [
        dataclasses.replace(c, frequencies_hz=tuple(f * fac[1] for f in c.frequencies_hz))
        for c in problem.load_cases
    ]
    ma, ca, ka = problem.physical(s)
    ft, fz = fac[2 : 2 + n], fac[2 + n :]
    ca_i = [ca[j] * ft[j] * fz[j] for j in range(n)]
    a = cs.vertcat(*ma, *ca_i, *[ka[j] * ft[j] ** 2 for j in range(n)])
    fun = scenario._point_function()
    k, total = scenario.host.reference_stiffness, 0
    for c in scenario.load_cases:
        o2, wo = scenario._measured(*scenario._mapped(fun, a, c, c.frequencies_hz))
        amps = cs.sqrt(o2) * (k / c.scale_N)
        total = total + cs.mtimes(cs.mtimes(cs.DM(wo).T, amps), cs.DM(c.weights))
    return total


def _mass_row(problem, s) -> tuple | None:
    """The total-mass constraint ``(g, upper)`` of the robust NLP, if the problem has one."""
    if problem.is_modal and problem.total_mass_kg is not None:
        ma = problem.physical(s)[0]
        return sum(ma), problem.total_mass_kg
    if not problem.is_modal and problem.budget is not None:
        return sum(q["mass_ratio"] for q in problem.quantities(s)), problem.budget.limit
    return None


def _scenario_nlp(problem: DesignProblem, factors, options, k: int | None, s0):
    """Solve the worst-case NLP (``k`` None) or the CVaR NLP of the ``k``-th smallest of
    the scenarios, from the scaled design ``s0``. Returns (scaled design, success, status)."""
    import casadi as cs

    from absorber_opt.design.solvers.base import DEFAULT_OPTIONS

    nvar, n_s = len(problem.variables), len(factors)
    n_u = 0 if k is None or k >= n_s else n_s
    x = (cs.MX if problem.is_modal else cs.SX).sym("x", nvar + 1 + n_u)
    s, t, u = [x[j] for j in range(nvar)], x[nvar], x[nvar + 1 :]
    terms = _scenario_terms(problem, s, factors)
    g = [j_i - t - (u[i] if n_u else 0.0) for i, j_i in enumerate(terms)]
    f = t + cs.sum1(u) / (n_s - k) if n_u else t
    lbg, ubg = [-math.inf] * len(g), [0.0] * len(g)
    if (row := _mass_row(problem, s)) is not None:
        g.append(row[0])
        lbg.append(-math.inf)
        ubg.append(row[1])
    opts = dict(DEFAULT_OPTIONS) | (options or {})
    solver = cs.nlpsol("robust", "ipopt", {"x": x, "f": f, "g": cs.vertcat(*g)}, opts)
    vals = _scenario_values(problem, problem.absorbers_at(s0), factors)
    t0 = max(float(np.sort(vals)[k - 1]) if n_u else float(vals.max()), 1e-12)
    u0 = np.maximum(vals - t0, 0.0) if n_u else np.zeros(0)
    lbx = [0.0] * nvar + [-math.inf if n_u else 0.0] + [0.0] * n_u
    r = solver(
        x0=np.concatenate([s0, [t0], u0]),
        lbx=lbx,
        ubx=[1.0] * nvar + [math.inf] * (1 + n_u),
        lbg=lbg,
        ubg=ubg,
    )
    stats = solver.stats()
    sx = np.clip(np.array(r["x"]).ravel()[:nvar], 0.0, 1.0)
    return sx, bool(stats.get("success")), str(stats.get("return_status"))


def _scenario_values(problem: DesignProblem, absorbers, factors: np.ndarray) -> np.ndarray:
    """Objective of a design in each scenario (numpy, independent of the NLP)."""
    out = np.empty(len(factors))
    for i, fac in enumerate(factors):
        host, absorbers_i = perturbed(problem.host, absorbers, fac)
        out[i] = scenario_value(problem, host, absorbers_i, fac[1])
    return out


def _percentile_of(problem: DesignProblem, absorbers, factors, k: int):
    """(k-th smallest scenario objective, all scenario objectives) of a design."""
    vals = _scenario_values(problem, absorbers, factors)
    return float(np.sort(vals)[k - 1]), vals


def _worst(problem: DesignProblem, absorbers: Sequence[Absorber], factors: np.ndarray) -> float:
    """Largest objective of a design over the scenarios (numpy, independent of the NLP)."""
    return float(_scenario_values(problem, absorbers, factors).max())
