"""What a design costs and how far it can be trusted: Pareto fronts and Monte Carlo.

[`pareto_front`][] trades total added mass against the objective by the
epsilon-constraint method: the study is solved under an ascending sequence of budgets on
the total mass ratio, each solve started from the previous optimum (a warm start: the next
budget's optimum is near). Each point reports the budget's multiplier, d(objective)/d(mass)
per kg: what the next kilogram buys.

[`monte_carlo`][] evaluates designs over seeded random scenarios: host natural frequency
off by a relative ``host_frequency_tol`` (uniform), each absorber's tuning and damping ratio
off by ``tuning_tol`` and ``damping_tol`` (manufacturing tolerance, uniform and
independent), and the rotor speed spread by ``rpm_tol`` (the drive frequencies scale with
it, and a 1-DOF hinf objective's bands; ``h2`` has none). It gives percentiles of the
objective and of the reduction ``1 - J(with absorbers) / J(bare host)`` under the same
scenario.

[`robust_design`][] minimises the worst case (or a percentile) of the objective over such
scenarios: ``drive``, ``hinf`` (refined by exchange of each scenario's true peaks) and
``h2``, on a 1-DOF host and on a modal one (there each scenario is the modal problem on its
perturbed host: hinf over its bands, every load case and output; h2 its graded quadrature).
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
        Of the rotor speed, which scales a drive objective's frequencies and a hinf
        objective's bands (either host); ``h2`` ignores it (default 0).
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
        valid = None if host.valid_to_hz is None else host.valid_to_hz * fh  # moves along
        h = dataclasses.replace(
            host,
            frequencies_hz=host.frequencies_hz * fh,
            residual=host.residual / fh**2,
            valid_to_hz=valid,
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
        Scale of the drive frequencies and of the hinf bands (rotor speed over nominal),
        on either host; ignored by ``h2``.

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
    if problem.kind == "hinf" and rpm_factor != 1.0:  # as on a 1-DOF host: the bands move
        scenario.bands_hz = tuple((a * rpm_factor, b * rpm_factor) for a, b in problem.bands_hz)
    return float(scenario.evaluate(absorbers))


def _scenario_objective(problem: DesignProblem, rpm_factor: float):
    """The 1-DOF objective of a scenario: a drive objective's frequencies and a hinf
    objective's bands (Hz) scaled by the rotor speed factor; ``h2`` as it is."""
    obj = problem.objective
    if rpm_factor == 1.0 or obj.kind not in ("drive", "hinf"):
        return obj
    if obj.kind == "drive":
        return dataclasses.replace(
            obj, frequencies_hz=tuple(f * rpm_factor for f in obj.frequencies_hz)
        )
    lo, hi = obj.band_hz
    bands = tuple((a * rpm_factor, b * rpm_factor) for a, b in obj.bands_hz)
    return dataclasses.replace(obj, band_hz=(lo * rpm_factor, hi * rpm_factor), bands_hz=bands)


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
    """Minimise the worst objective, or a stated percentile of it, over scenarios.

    Worst case (``percentile`` None or 100): ``min t`` subject to ``q_ij(s) <= t`` for
    every scenario ``i`` (rows of ``factors``, as [`scenarios`][] gives them: host
    frequency, rpm, absorber tunings and dampings) and the problem's bounds and mass
    budget. The absorbers' nominal values are the variables; each scenario sees them
    mistuned by its factors, with its own objective ([`scenario_value`][]). The ``q_ij``
    are the objective's own expressions: ``drive`` and ``h2`` one per scenario (``h2``
    the Lyapunov callback, or over a band its graded quadrature); ``hinf`` the squared
    amplification at each scenario's epigraph points, refined by exchange: after each
    solve the true peaks of every scenario above the level (the objective's ``rtol``)
    are added to its points and the NLP re-solved warm, until none is (at most the
    objective's ``max_rounds`` solves, else a failure).

    Percentile ``p`` in (0, 100): the sample percentile (the ``k``-th smallest ``J_i``,
    ``k = ceil(p S / 100)`` of ``S`` scenarios) is not smooth, so the NLP minimises the
    conditional value at risk (Rockafellar-Uryasev: ``t + sum(u_i) / (S - k)`` with
    ``u_i >= q_ij - t``, ``u_i >= 0``), a smooth upper bound of the percentile. The design
    is then improved on the percentile itself: the worst case over the ``k`` scenarios
    below the percentile is minimised (every design's percentile is at most the worst of
    any ``k`` scenarios, so a step never raises it), until that set stops changing.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF or a modal problem with the ``drive``, ``hinf`` or ``h2`` objective (a
        modal hinf over its bands, every load case and output; its tolerance ``rtol`` and
        ``max_rounds`` its objective's: hinf's 1e-11 on the squared peak and 30 solves,
        stricter than the plain modal solve's 1e-6).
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
        Its worst objective over the scenarios, or its percentile (dimensionless), from
        the numpy objective, independent of the NLP.
    success : bool
        Whether IPOPT succeeded (and the refinement converged).
    status : str
        IPOPT's return status, or why the refinement stopped.

    Raises
    ------
    ValueError
        Another objective (``psd_h2``, ``chatter``, an ``on_response`` one), an inerter to
        another dof,
        or a percentile outside (0, 100].
    """
    problem.check()
    _check_robust(problem)
    factors = np.atleast_2d(np.asarray(factors, dtype=float))
    if percentile is None or percentile >= 100.0:
        s, ok, status = _scenario_nlp(problem, factors, options, None, problem.start())
        absorbers = problem.absorbers_at(s)
        return absorbers, _worst(problem, absorbers, factors), ok, status
    if not 0.0 < percentile < 100.0:
        raise ValueError(f"percentile must be in (0, 100], got {percentile}")
    k = max(1, math.ceil(percentile * len(factors) / 100.0))
    s, ok, status = _scenario_nlp(problem, factors, options, k, problem.start())
    s, value, status = _percentile_rounds(problem, factors, options, k, s, ok, status)
    return problem.absorbers_at(s), value, ok, status


#: the objectives the scenario NLP takes, on a 1-DOF host and on a modal one
ROBUST_KINDS = ("drive", "hinf", "h2")


def _check_robust(problem: DesignProblem) -> None:
    """Refuse, in one line, what the scenario NLP does not take."""
    kind = problem.kind if problem.is_modal else problem.objective.kind
    if problem.is_modal and problem._on_response:
        raise ValueError(
            f"robust_design: on a modal host the scenario NLP takes the built-in "
            f"{', '.join(ROBUST_KINDS)}, not the on_response objective {kind!r}"
        )
    if kind not in ROBUST_KINDS:
        raise ValueError(
            f"robust_design: the scenario NLP takes {', '.join(ROBUST_KINDS)}, not {kind!r}"
        )
    if any(t is not None for t in getattr(problem, "inerter_to", ())):
        raise ValueError("robust_design: the scenario NLP takes no tmdi with inerter_to")
    if getattr(problem, "stroke_m", None) is not None:  # its rows are not built: refused
        raise ValueError("robust_design: the scenario NLP takes no stroke_m limit")


def _percentile_rounds(problem, factors, options, k: int, s, ok: bool, status: str):
    """From the CVaR design ``s``, min-max steps over the ``k`` scenarios below the
    percentile while they lower it. Returns (scaled design, percentile, status)."""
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
    return s, best[0], status


def _scenario_terms(problem: DesignProblem, s, factors: np.ndarray, objs, states) -> list:
    """Per scenario, the CasADi quantities whose maximum is its objective (one for
    ``drive`` and ``h2``; ``hinf``: the squared amplification at its live epigraph
    points), from the scenario objective's own ``expressions`` hook."""
    if problem.is_modal:  # each scenario's own terms (_ModalScenario)
        return [obj.terms(s, state) for obj, state in zip(objs, states, strict=True)]
    n, h = len(problem.specs), problem.host
    ma, ca, ka = problem.physical(s)
    links = problem.links(s)
    out = []
    for fac, obj, state in zip(factors, objs, states, strict=True):
        ft, fz = fac[2 : 2 + n], fac[2 + n :]
        ka_i = [ka[j] * ft[j] ** 2 for j in range(n)]
        ca_i = [ca[j] * ft[j] * fz[j] for j in range(n)]
        extra = {} if links is None else {"links": _scenario_links(links, fz)}
        m, c, k = h.mass, h.damping * fac[0], h.stiffness * fac[0] ** 2
        q = obj.expressions(m, c, k, ma, ca_i, ka_i, obj.parameter_values(state), state, **extra)
        if not obj.epigraph:
            out.append([q])
            continue
        live = np.isfinite(obj.epigraph_upper(state))  # spare slots left out, not switched off
        out.append([qj for qj, on in zip(q, live, strict=True) if on])
    return out


def _scenario_links(links: list, fz: np.ndarray) -> list:
    """A scenario's device links: a hysteretic loss factor times its damping factor, as
    [`perturbed`][] scales it; inertances kept."""
    return [
        None if ln is None else (ln[0], ln[1] * fz[j] if ln[0] == "hysteretic" else ln[1])
        for j, ln in enumerate(links)
    ]


class _ModalScenario:
    """One scenario's objective on a modal host, as the scenario NLP takes it: the modal
    problem on the scenario's host (every mode and the residual scaled, [`perturbed`][];
    ``drive``: its frequencies, ``hinf``: its bands, times the rotor speed factor), each
    absorber mistuned by the
    scenario's factors, as [`scenario_value`][] evaluates it.

    ``drive`` is one exact term. ``hinf`` is an epigraph: the squared weighted amplitude
    of every output of every load case at the state's frequency points (Hz), refined by
    exchange (the scenario's true peaks above its level are added) until its true squared
    peak is within ``rtol`` of the level. ``h2`` is the scenario host's graded quadrature
    over the bands, regraded to each solved design until it agrees with the converged
    value within ``rtol``.

    Parameters
    ----------
    problem : ModalDesignProblem
        The nominal problem (``drive``, ``hinf`` or ``h2``).
    factors : numpy.ndarray
        The scenario, a row of [`scenarios`][], shape ``(2 + 2 N,)``.
    """

    def __init__(self, problem, factors: np.ndarray):
        import copy

        self.nominal, self.factors = problem, np.asarray(factors, dtype=float)
        self.problem = copy.copy(problem)  # the scenario's: its host, its frequencies
        self.problem.host, _ = perturbed(problem.host, (), self.factors[:2])
        if problem.kind == "drive":
            self.problem.load_cases = [
                dataclasses.replace(
                    c, frequencies_hz=tuple(f * factors[1] for f in c.frequencies_hz)
                )
                for c in problem.load_cases
            ]
        if problem.kind == "hinf":  # the bands move with the rotor speed (scenario_value)
            self.problem.bands_hz = tuple(
                (a * factors[1], b * factors[1]) for a, b in problem.bands_hz
            )
        default = {"hinf": 1e-6, "h2": 1e-8}.get(problem.kind, 0.0)  # the modal solve's
        self.rtol = float(getattr(problem.objective, "rtol", default))
        self.max_rounds = int(getattr(problem.objective, "max_rounds", 30))
        self.epigraph = problem.kind == "hinf"

    def absorbers(self, s) -> tuple[Absorber, ...]:
        """The scenario's absorbers at the scaled nominal design ``s``."""
        return perturbed(self.nominal.host, self.nominal.absorbers_at(s), self.factors)[1]

    def initial_state(self, s):
        """``hinf``: the epigraph points (Hz), 60 a band and the start design's peaks;
        ``h2``: the quadrature rule graded to the start design and that design; else None."""
        p, absorbers = self.problem, self.absorbers(s)
        if p.kind == "hinf":
            peaks = np.array([q[0] for q in p.peak_table(absorbers)])
            grid = [np.linspace(lo, hi, 60) for lo, hi in p.bands_hz]
            return np.unique(np.concatenate([*grid, peaks])), peaks
        if p.kind == "h2":
            return p.h2_rule([absorbers]), [absorbers]
        return None

    def coupling(self, s):
        """The point function's absorber vector of the scenario (CasADi MX): masses (kg),
        damping (N s/m) times ``f_t f_z``, stiffness (N/m) times ``f_t^2``, then a linked
        device's inertance (kg) or loss factor (times ``f_z``), as [`perturbed`][]."""
        import casadi as cs

        n = len(self.nominal.specs)
        ma, ca, ka = self.nominal.physical(s)
        ft, fz = self.factors[2 : 2 + n], self.factors[2 + n :]
        parts = [*ma, *[ca[j] * ft[j] * fz[j] for j in range(n)]]
        parts += [ka[j] * ft[j] ** 2 for j in range(n)]
        links = self.nominal.links(s)
        if links is not None:
            parts += [0.0 if ln is None else ln[1] for ln in _scenario_links(links, fz)]
        return cs.vertcat(*parts)

    def terms(self, s, state) -> list:
        """The CasADi MX whose largest entry is the scenario's objective (squared for
        ``hinf``, one column over its points, every load case and output)."""
        import casadi as cs

        p, a = self.problem, self.coupling(s)
        fun, k, total, cols = p._point_function(), p.host.reference_stiffness, 0, []
        for c in p.load_cases:
            grid = (
                c.frequencies_hz
                if p.kind == "drive"
                else state[0]
                if self.epigraph
                else state[0][0]
            )
            o2, wo = p._measured(*p._mapped(fun, a, c, grid))
            if p.kind == "drive":
                amps = cs.sqrt(o2) * (k / c.scale_N)
                total = total + cs.mtimes(cs.mtimes(cs.DM(wo).T, amps), cs.DM(c.weights))
                continue
            sq = cs.mtimes(cs.diag(cs.DM(wo**2 * (k / c.scale_N) ** 2)), o2)  # (n_out, n_f)
            if self.epigraph:
                cols.append(cs.vec(sq))
            else:
                total = total + p._h2_scale() * cs.mtimes(cs.sum1(sq), cs.DM(state[0][1]))
        return [cs.vertcat(*cols)] if self.epigraph else [total]

    def refine(self, s, state, level: float) -> tuple[bool, object]:
        """``(done, next state)`` at the solved design ``s``: ``hinf`` done when the true
        squared peak (the modal problem's numpy [`peak_table`][]) is within ``rtol`` of
        ``level``, else its peaks above ``level`` added; ``h2`` done when the quadrature
        agrees with the design's converged value within ``rtol``, else regraded."""
        p, absorbers = self.problem, self.absorbers(s)
        if p.kind == "hinf":
            table = p.peak_table(absorbers)
            if max(q[1] ** 2 for q in table) <= level * (1 + self.rtol):
                return True, state
            above = [q for q in table if q[1] ** 2 > level]
            points = np.r_[state[0], *[_cluster(q, state[1]) for q in above]]
            return False, (np.unique(points), np.r_[state[1], [q[0] for q in above]])
        if p.kind == "h2":
            designs = list(state[1])
            gap, rule = p._h2_regraded(
                absorbers, state[0], designs, p.evaluate(absorbers), self.rtol
            )
            return gap <= self.rtol, (rule, designs)
        return True, state


def _cluster(peak: tuple, previous: np.ndarray) -> np.ndarray:
    """Epigraph points (Hz) at a peak ``(f, value, row, lo, hi)`` of
    [`peak_table`][absorber_opt.design.modal_problem.ModalDesignProblem.peak_table] and
    either side of it, within its valleys, at fractions of the step the peak made from the
    nearest peak added before (``previous``, Hz; none: 1 % of the distance to a valley).

    Why: the peak alone is a bisection, the next design hides its peak between two points
    (the squared gap fell 4 times a solve, 17 solves on a 3-dof chain); points beside it
    at the scale it moves on bracket the next peak closely."""
    f, lo, hi = peak[0], peak[3], peak[4]
    d = min(f - lo, hi - f) if lo < f < hi else max(hi - lo, f * 1e-2)
    near = previous[(previous >= lo) & (previous <= hi)]
    step = min(float(np.abs(near - f).min()), 1e-2 * d) if near.size else 1e-2 * d
    offsets = max(step, 1e-9 * f) * np.array([0.0, 0.125, 0.25, 0.5, 1.0])
    return np.clip(f + np.r_[-offsets[1:], offsets], lo, hi)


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
    the scenarios, from the scaled design ``s0``, re-solving warm while a scenario
    objective's ``refine`` hook asks for it (``hinf``: its true peaks above the level
    added; a band ``h2``: its quadrature graded to the design). Returns (scaled design,
    success, status)."""
    n_s = len(factors)
    n_u = 0 if k is None or k >= n_s else n_s
    if problem.is_modal:  # each scenario's modal problem, on its own host
        objs = [_ModalScenario(problem, fac) for fac in factors]
        states = [obj.initial_state(s0) for obj in objs]
        rounds = 1 if problem.kind == "drive" else objs[0].max_rounds
    else:
        objs = [_scenario_objective(problem, fac[1]) for fac in factors]
        states = _initial_states(problem, objs, s0, factors)
        rounds = problem.objective.max_rounds
    s = s0
    for r in range(rounds):
        x0 = _scenario_start(problem, s, factors, k if n_u else None, r == 0)
        opts = options
        if problem.is_modal and r:  # a re-solve starts at the last design: warm
            from absorber_opt.design.solvers.peak_tracking import WARM_OPTIONS

            opts = WARM_OPTIONS | (options or {})
        s, t, u, j, ok, status = _scenario_solve(problem, factors, objs, states, opts, x0, k)
        if not ok:
            return s, ok, status
        states, above = _scenario_refine(problem, factors, objs, states, s, t, u, j)
        if not above:
            return s, True, status
    return (
        s,
        False,
        (
            f"robust refinement not converged after {rounds} solves: {above} scenarios' "
            "true objective still above the level solved for"
        ),
    )


def _initial_states(problem: DesignProblem, objs, s0, factors) -> list:
    """Each scenario objective's first state, at the start design on its host."""
    out = []
    for obj, fac in zip(objs, factors, strict=True):
        host, absorbers = perturbed(problem.host, problem.absorbers_at(s0), fac)
        out.append(obj.initial_state(host, absorbers))
    return out


def _level(problem: DesignProblem, values: np.ndarray) -> np.ndarray:
    """The NLP's level of objective values (``hinf``: the squared peaks)."""
    obj = problem.objective
    if problem.is_modal:
        return values**2 if problem.kind == "hinf" else values
    if not obj.epigraph:
        return values
    return np.array([obj.epigraph_level(float(v)) for v in values])


def _scenario_start(problem: DesignProblem, s, factors, k: int | None, first: bool):
    """The NLP start ``(s, t, u)`` at the scaled design ``s``: ``t`` its true worst level
    (or its ``k``-th smallest), each ``u_i`` the excess over it (none for the worst case).

    An epigraph objective's first solve starts ``t`` at 0, as the plain solver does
    (from the start design's level the beam_robust study went to its worse local optimum,
    0.4836 instead of 0.4814); its re-solves at the true level."""
    level = _level(problem, _scenario_values(problem, problem.absorbers_at(s), factors))
    t0 = max(float(np.sort(level)[k - 1]) if k else float(level.max()), 1e-12)
    if first and not problem.is_modal and problem.objective.epigraph:
        t0 = 0.0
    u0 = np.maximum(level - t0, 0.0) if k else np.zeros(0)
    return np.concatenate([s, [t0], u0])


def _scenario_solve(problem: DesignProblem, factors, objs, states, options, x0, k):
    """One IPOPT solve of the scenario NLP on the objectives' states, from ``x0``.
    Returns the scaled design, ``t``, the ``u_i``, each scenario's first term at the
    optimum (its objective, for a non-epigraph objective), success and status."""
    import casadi as cs

    from absorber_opt.design.solvers.base import DEFAULT_OPTIONS

    nvar, n_s = len(problem.variables), len(factors)
    n_u = len(x0) - nvar - 1
    sym = cs.MX if problem.is_modal else getattr(cs, problem.objective.symbol)
    x = sym.sym("x", nvar + 1 + n_u)
    s, t, u = [x[j] for j in range(nvar)], x[nvar], x[nvar + 1 :]
    terms = _scenario_terms(problem, s, factors, objs, states)
    # one column per scenario: a Python operation per point cost as much as the solve
    g = [cs.vertcat(*qs) - (t + u[i] if n_u else t) for i, qs in enumerate(terms)]
    f = t + cs.sum1(u) / (n_s - k) if n_u else t
    n_g = sum(gi.size1() for gi in g)
    lbg, ubg = [-math.inf] * n_g, [0.0] * n_g
    if (row := _mass_row(problem, s)) is not None:
        g.append(row[0])
        lbg.append(-math.inf)
        ubg.append(row[1])
    opts = dict(DEFAULT_OPTIONS) | (options or {})
    solver = cs.nlpsol("robust", "ipopt", {"x": x, "f": f, "g": cs.vertcat(*g)}, opts)
    lbx = [0.0] * nvar + [-math.inf if n_u else 0.0] + [0.0] * n_u
    ubx = [1.0] * nvar + [math.inf] * (1 + n_u)
    r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    xs = np.array(r["x"]).ravel()
    first = cs.Function("first", [x], [cs.vertcat(*[qs[0][0] for qs in terms])])
    j = np.array(first(xs)).ravel()
    sx = np.clip(xs[:nvar], 0.0, 1.0)
    ok, status = bool(stats.get("success")), str(stats.get("return_status"))
    return sx, float(xs[nvar]), xs[nvar + 1 :], j, ok, status


def _scenario_refine(problem: DesignProblem, factors, objs, states, s, t, u, j):
    """Each scenario objective's verdict at the design ``s`` (its ``refine`` hook, on the
    scenario's host and absorbers), given the level it was held to (epigraph: ``t + u_i``)
    or the value the NLP optimised. Returns (the next states, how many were not done)."""
    absorbers, out, above = problem.absorbers_at(s), [], 0
    if problem.is_modal:  # _ModalScenario.refine, on the scenario's own problem
        for i, (obj, state) in enumerate(zip(objs, states, strict=True)):
            level = t + (u[i] if len(u) else 0.0) if obj.epigraph else float(j[i])
            done, state = obj.refine(s, state, level)
            above += not done
            out.append(state)
        return out, above
    for i, (obj, state, fac) in enumerate(zip(objs, states, factors, strict=True)):
        host, absorbers_i = perturbed(problem.host, absorbers, fac)
        level = t + (u[i] if len(u) else 0.0) if obj.epigraph else float(j[i])
        ref = obj.refine(host, absorbers_i, state, level)
        above += not ref.done
        out.append(ref.state)
    return out, above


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
