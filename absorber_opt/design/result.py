"""The outcome of one design solve: an immutable [`Solution`][]."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from absorber_opt.absorber import Absorber, Host


@dataclass(frozen=True)
class ActiveConstraint:
    """A constraint at its bound, with the objective's sensitivity to it.

    ``multiplier`` is d(optimum)/d(bound) in the constraint's own unit (mass ratio,
    damping ratio, Hz): negative for an active upper bound (raising it lowers the optimum),
    positive for an active lower bound (raising it raises the optimum). From IPOPT's bound
    multipliers (CasADi's ``lam_x``: > 0 at an upper bound, < 0 at a lower bound, with
    ``grad f + lam_x = 0``) as ``-lam_x / (high - low)`` in the scaled variables.

    Attributes
    ----------
    name : str
        The constraint as text, e.g. ``"absorbers[0].mass_ratio <= 0.05"``,
        ``"total_mass_ratio <= 0.1"`` or, on a modal host, a stroke (m) at a frequency
        (Hz) or ``"total_mass <= 0.6 kg"``.
    bound : float
        The bound's value, in the constraint's unit (- for ratios, Hz, m or kg).
    multiplier : float
        d(optimum)/d(bound): the dimensionless objective's change per unit of the bound
        (e.g. per Hz, m^-1 for a stroke, kg^-1 for a total mass).
    """

    name: str
    bound: float
    multiplier: float


@dataclass(frozen=True)
class Cycle:
    """One cycle of the exterior penalty method: multiplier, design values, F, violation.

    Attributes
    ----------
    penalty : float
        The cycle's penalty multiplier ``p`` (-) of the squared violations in
        ``Phi = F/F_0 + p sum_j max(0, g_j)^2``.
    values : tuple of float
        The design's free quantities at the cycle's end, each in its unit (- or Hz), in
        the order of [`Solution`][]'s ``variables``.
    objective : float
        The true objective ``F`` there (dimensionless).
    max_constraint_violation : float
        The largest relative violation (-, at least 0): of a bound or budget, or the
        epigraph's gap.
    iterations : int
        The cycle's unconstrained (L-BFGS-B) iterations.
    """

    penalty: float
    values: tuple[float, ...]
    objective: float
    max_constraint_violation: float
    iterations: int


@dataclass(frozen=True)
class Solution:
    """A solved (or failed) design, as [`solution`][] builds it for every solver.

    Attributes
    ----------
    method : str
        The solver's name, e.g. ``"ipopt"`` or ``"penalty"``.
    host : Host
        The host the mass ratios refer to (mass kg, stiffness N/m, damping N s/m): the
        problem's, or a modal host's reference host.
    absorbers : tuple of Absorber
        The design, SI; meaningful only when ``success`` is true.
    objective : float
        The objective (dimensionless) evaluated on the numpy twin at the returned design
        (for ``hinf`` the true peak).
    objective_kind : str
        The objective's kind, e.g. ``"drive"``, ``"hinf"`` or ``"h2"``.
    success : bool
        Whether the solve succeeded: the solver converged and the design passed its
        checks.
    status : str
        The solver's words on the verdict (e.g. ``"converged"`` or why it failed).
    iterations : int
        The solver's iteration count (for the penalty method, summed over its cycles).
    max_constraint_violation : float
        The largest violation of a bound or budget relative to the bound's magnitude
        (-, 0 when feasible).
    wall_time_s : float
        The solve's wall time, s.
    active_constraints : tuple of ActiveConstraint
        The constraints at their bounds with the objective's sensitivity (IPOPT); empty
        for the other solvers.
    history : tuple of Cycle
        The penalty method's cycles, in order; empty for the other solvers.
    variables : tuple of str
        The free quantities' labels, e.g. ``"absorbers[0].tuning_hz"``.
    values : tuple of float
        Their values at the design, each in its unit (- or Hz), in the order of
        ``variables``.
    extra : dict
        Solver-specific facts (e.g. ``start``, ``cycles``, ``refinement_rounds``), added
        to the JSON form.
    """

    method: str
    host: Host
    absorbers: tuple[Absorber, ...]
    objective: float
    objective_kind: str
    success: bool
    status: str
    iterations: int
    max_constraint_violation: float
    wall_time_s: float
    active_constraints: tuple[ActiveConstraint, ...] = ()
    history: tuple[Cycle, ...] = ()
    variables: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON form ``S`` of ``design --json`` (finite floats only).

        Returns
        -------
        dict
            ``absorbers`` (each [`Absorber.as_dict`][absorber_opt.absorber.Absorber.as_dict]
            with its mass ratio), ``objective``, ``objective_kind``, ``success``,
            ``status``, ``iterations``, ``max_constraint_violation`` (-), ``wall_time_s``
            (s), ``active_constraints``, the penalty ``history`` when there is one, and the
            ``extra`` keys; a float that is not finite is None.
        """

        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        d: dict[str, object] = {
            "absorbers": [a.as_dict(self.host.mass) for a in self.absorbers],
            "objective": fin(self.objective),
            "objective_kind": self.objective_kind,
            "success": bool(self.success),
            "status": self.status,
            "iterations": int(self.iterations),
            "max_constraint_violation": fin(self.max_constraint_violation),
            "wall_time_s": float(self.wall_time_s),
            "active_constraints": [
                {"name": c.name, "bound": c.bound, "multiplier": fin(c.multiplier)}
                for c in self.active_constraints
            ],
        }
        if self.history:
            d["history"] = [
                {
                    "penalty": c.penalty,
                    "values": dict(zip(self.variables, c.values, strict=True)),
                    "objective": fin(c.objective),
                    "max_constraint_violation": fin(c.max_constraint_violation),
                    "iterations": c.iterations,
                }
                for c in self.history
            ]
        for k, v in self.extra.items():
            d[k] = v
        return d


def solution(
    problem,
    method: str,
    s,
    *,
    success: bool,
    status: str,
    iterations: int,
    wall_time_s: float,
    objective: float | None = None,
    active_constraints: tuple[ActiveConstraint, ...] = (),
    history: tuple[Cycle, ...] = (),
    extra: dict | None = None,
) -> Solution:
    """The [`Solution`][] of a solver's scaled design ``s`` on ``problem``: the one place
    a solution is built, for every host and every solver.

    Parameters
    ----------
    problem : DesignProblem
        The problem solved (any host).
    method : str
        The solver's name.
    s : array_like
        The scaled free variables of the design, each in [0, 1].
    success, status, iterations, wall_time_s
        The solver's verdict, its words, its iteration count and its wall time (s).
    objective : float, optional
        The objective at the design, if the solver has it exactly; default the problem's
        own evaluation (for hinf the true peak).
    active_constraints, history, extra
        Active constraints with multipliers, penalty cycles, solver-specific facts.

    Returns
    -------
    Solution
        The design's absorbers (SI units) on the problem's reference host, its objective,
        its constraint violation (-, at least 0) and the solver's verdict.
    """
    import numpy as np

    s = np.asarray(s, dtype=float)
    absorbers = problem.absorbers_at(s)
    return Solution(
        method=method,
        host=problem.host.reference_host(),
        absorbers=absorbers,
        objective=problem.evaluate(absorbers) if objective is None else float(objective),
        objective_kind=problem.objective.kind,
        success=bool(success),
        status=str(status),
        iterations=int(iterations),
        max_constraint_violation=max(0.0, problem.constraint_violation(s)),
        wall_time_s=float(wall_time_s),
        active_constraints=tuple(active_constraints),
        history=tuple(history),
        variables=tuple(v.label for v in problem.variables),
        values=problem.values_at(s),
        extra=dict(extra or {}),
    )
