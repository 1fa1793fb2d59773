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
    """

    name: str
    bound: float
    multiplier: float


@dataclass(frozen=True)
class Cycle:
    """One cycle of the exterior penalty method: multiplier, design values, F, violation."""

    penalty: float
    values: tuple[float, ...]
    objective: float
    max_constraint_violation: float
    iterations: int


@dataclass(frozen=True)
class Solution:
    """A solved (or failed) design.

    ``absorbers`` is the design; it is meaningful only when ``success`` is true.
    ``objective`` is the objective evaluated on the numpy twin at the returned design (for
    ``hinf`` the true peak). ``max_constraint_violation`` is the largest violation of a
    bound or budget relative to the bound's magnitude (0 when feasible).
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
