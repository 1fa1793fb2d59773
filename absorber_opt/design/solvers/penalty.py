"""The exterior penalty method (Vanderplaats' SUMT), on a scaled, bound-constrained problem.

The constrained problem ``min F s.t. g_j <= 0`` is replaced by a sequence of minimisations
of the pseudo-objective

    Phi(z; p) = F(z)/F_0 + p P(z),      P(z) = sum_j max(0, g_j(z))^2,

over the box of the scaled variables, ``0 <= s <= 1``, with the penalty multiplier ``p``
grown by a factor ``gamma`` each cycle and each minimisation started from the previous
cycle's result. It stops when F changed by less than ``ftol`` (relative) during the last
cycle and every constraint is within ``gtol`` (relative to its bound).

The bounds of each quantity (the thesis's g1..g6: mass ratio in ``[lo, hi]``, damping ratio
``>= lo``, tuning in a band) are bounds of the scaled variables, kept exactly by the
bound-constrained quasi-Newton minimiser L-BFGS-B (`scipy.optimize.minimize`, exact
gradient of Phi from CasADi). Penalised they let the first cycles' iterates leave the
physical domain (a negative damping or mass) whenever the objective outweighs them, and an
exterior design always ends slightly outside its bounds. The penalty is kept for the general
constraints, each made dimensionless so that its multiplier is of order one and ``gtol`` is
reached at a moderate ``p`` (a penalty Hessian ``~ p`` that BFGS can still follow):

- total mass-ratio budget: ``g = sum m_a / (B m_eff) - 1``;
- ``hinf``, whose F (a maximum over frequency) is not smooth, in epigraph form: F = t with
  ``g = (|X(f_j)| k)^2 / t_0 - t / t_0 <= 0`` on a frequency grid, the level ``t`` a
  variable scaled by its start value ``t_0`` (``t/t_0 >= 0``); after each cycle the true
  local maxima of ``|X|`` are added to the grid, and the cycle history records the true peak
  and, as a violation, the relative gap ``(peak^2 - t)/t``.

``F_0`` is the objective at the start (1 for the epigraph's ``t/t_0``). F is the
dimensionless objective of [`absorber_opt.design.objectives`][]; the limit point as
``p -> inf`` is the constrained optimum.

One method for every host: the loop knows a problem only through three hooks, which
[`DesignProblem`][] builds from its objective's and a
modal host's problem from its eliminated NLP (its stroke and mass limits among the ``g``,
hinf's grid and h2's quadrature as the state):

- ``penalty_start(x0) -> (z, state, F_0, t_0)``;
- ``penalty_terms(state, F_0, t_0) -> (z, F/F_0 or t/t_0, F, g)``, CasADi;
- ``penalty_assess(z, F, state, gtol) -> PenaltyVerdict`` (the true F, the violation, the
  epigraph's gap, whether the cycle may stop, the state refined or kept).

A modal host is given 30 cycles by default, not 25: its hinf grid grows each cycle.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as cs
import numpy as np
import scipy.optimize

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import Cycle, Solution, solution
from absorber_opt.design.solvers.ipopt import linked_route


def pseudo_objective(problem: DesignProblem, state, f0: float, t0: float) -> cs.Function:
    """The pseudo-objective ``(z, p) -> (Phi, dPhi/dz, F)`` of the penalty method.

    Built from the problem's
    [`penalty_terms`][absorber_opt.design.problem.DesignProblem.penalty_terms]:
    z = s, or (s, t/t_0) for an epigraph objective; F unscaled.

    Parameters
    ----------
    problem : DesignProblem
        The problem (1-DOF or modal host).
    state : object
        The objective's solver state (its frequency grid, its quadrature rule).
    f0, t0 : float
        Scale of F (dimensionless), and of the epigraph level t (its start value).

    Returns
    -------
    casadi.Function
        ``phi(z, p)`` giving ``Phi = F/F_0 (or t/t_0) + p sum_j max(0, g_j)^2``, its
        gradient in ``z`` and the unscaled F.
    """
    z, scaled, F, g = problem.penalty_terms(state, f0, t0)
    p = type(z).sym("p")
    if isinstance(g, list):
        excess = sum(cs.fmax(0, gj) ** 2 for gj in g)
    else:  # one vector of rows (a modal host's grids)
        excess = cs.sumsqr(cs.fmax(0, g))
    phi = scaled + p * excess
    return cs.Function("phi", [z, p], [phi, cs.gradient(phi, z), F])


@dataclass(frozen=True)
class Inner:
    """One bound-constrained minimisation of Phi: where it stopped and how.

    Attributes
    ----------
    z : numpy.ndarray
        Where it stopped: the scaled free variables (each in ``[0, 1]``), then the
        epigraph level for an epigraph objective (dimensionless), shape ``(n_z,)``.
    iterations : int
        L-BFGS-B's iterations.
    ok : bool
        Converged, or stopped by precision loss (no decrease found by the line search).
    left_domain : bool
        Stopped where F is undefined (Phi not finite).
    blocked : bool
        Stopped short of a minimum (not stationary), next to points where F does not
        exist.
    """

    z: np.ndarray
    iterations: int
    ok: bool
    left_domain: bool
    blocked: bool


def minimise(fun: cs.Function, z: np.ndarray, pk: float, bounds, inner_tol: float) -> Inner:
    """L-BFGS-B on ``Phi(., pk)`` from z within ``bounds``.

    Parameters
    ----------
    fun : casadi.Function
        The pseudo-objective of [`pseudo_objective`][].
    z : numpy.ndarray
        The start, shape ``(n_z,)``.
    pk : float
        The penalty multiplier of this cycle.
    bounds : sequence of (float, float)
        Bounds of each entry of ``z`` (``inf`` for none).
    inner_tol : float
        Projected-gradient tolerance of the minimisation.

    Returns
    -------
    Inner
        Where it stopped, its iterations, and whether it converged, left the objective's
        domain, or was blocked next to points where F does not exist.
    """

    visited = False  # a trial point where F does not exist (the line search backs off)

    def phi_and_gradient(y):  # one CasADi call gives both
        nonlocal visited
        try:
            phi, grad, _ = fun(y, pk)
        except RuntimeError:
            # an iterate where F does not exist (h2 of an undamped or unstable system: a
            # singular Lyapunov equation, an infinite mean square)
            phi = math.nan
        if not math.isfinite(float(phi)):  # the same, said by a NaN (h2's callbacks)
            visited = True
            return math.inf, np.zeros(len(y))
        return float(phi), np.array(grad).ravel()

    opts = {"gtol": inner_tol, "ftol": 1e-15, "maxiter": 4000, "maxcor": 30}
    r = scipy.optimize.minimize(
        phi_and_gradient, z, jac=True, method="L-BFGS-B", bounds=bounds, options=opts
    )
    left = not math.isfinite(float(r.fun))
    # status 2: the line search found no decrease (precision loss, or a kink of F)
    ok = (r.success or r.status == 2) and not left
    # the line search gave up between points where F does not exist, at a point that is
    # not stationary: e.g. a kink of F at a bound (|X| of an undamped absorber at its
    # anti-resonance, 0/0 on the bound itself); scipy may still call that convergence
    lo, hi = np.array(bounds, dtype=float).T
    projected = float(np.linalg.norm(np.clip(r.x - r.jac, lo, hi) - r.x))
    blocked = visited and projected > inner_tol**0.5
    return Inner(r.x, int(r.nit), ok, left, blocked)


@linked_route("penalty")
def solve_penalty(
    problem: DesignProblem,
    *,
    x0=None,
    penalty0: float = 1.0,
    gamma: float = 10.0,
    ftol: float = 1e-6,
    gtol: float = 1e-6,
    max_cycles: int | None = None,
    inner_tol: float = 1e-10,
) -> Solution:
    """Solve by the exterior penalty method; returns a Solution with the cycle ``history``.

    Parameters
    ----------
    problem : DesignProblem
        The problem (1-DOF or modal host).
    x0 : array_like, optional
        Scaled starting point (default: the problem's ``start()``, as for IPOPT).
    penalty0, gamma, ftol, gtol, inner_tol : float, optional
        First penalty multiplier and its growth per cycle; the relative change of F in a
        cycle and relative violation that end the cycles; L-BFGS-B's gradient tolerance.
    max_cycles : int, optional
        Cycles before giving up (``success=False``): default 25 (1-DOF), 30 (modal host).

    Returns
    -------
    Solution
        The design; ``history``: one ``Cycle`` per cycle; ``extra``: ``cycles``, ``final_penalty``.
    """
    problem.check()
    max_cycles = problem.penalty_cycles if max_cycles is None else max_cycles
    t0 = time.perf_counter()
    nvar = len(problem.variables)
    z, state, f0, t_0 = problem.penalty_start(x0)
    bounds = [(0.0, 1.0)] * nvar + [(0.0, math.inf)] * (len(z) - nvar)
    fun = pseudo_objective(problem, state, f0, t_0)
    history: list[Cycle] = []
    pk, iterations, f_prev = penalty0, 0, None
    ok, status = False, f"not converged in {max_cycles} cycles"
    for _ in range(max_cycles):
        inner = minimise(fun, z, pk, bounds, inner_tol)
        z, iterations, f_last = inner.z, iterations + inner.iterations, None
        if inner.left_domain:  # it stopped where F is undefined, not at a minimum of Phi
            ok, status = False, "unconstrained minimisation left the objective's domain"
            break
        v = problem.penalty_assess(z, float(fun(z, pk)[2]), state, gtol)
        f_last = v.f  # F at the returned design, known: not evaluated again
        if v.state is not state:  # the expressions were not exact at this design
            state = v.state
            fun = pseudo_objective(problem, state, f0, t_0)
        history.append(
            Cycle(pk, problem.values_at(z[:nvar]), v.f, max(v.violation, v.gap), inner.iterations)
        )
        converged = f_prev is not None and abs(v.f - f_prev) <= ftol * abs(v.f)
        if converged and v.violation <= gtol and v.gap <= gtol and v.trusted:
            ok, status = True, "converged"
            if inner.blocked:  # F did not change because the minimiser could not move
                ok, status = False, "L-BFGS-B stopped short of a minimum, next to designs "
                status += "where F does not exist (is F defined and smooth there?)"
            elif not inner.ok:
                status = "converged (last unconstrained minimisation stopped early)"
            break
        f_prev, pk = v.f, pk * gamma
    return solution(
        problem,
        "penalty",
        z[:nvar],
        success=ok,
        status=status,
        iterations=iterations,
        wall_time_s=time.perf_counter() - t0,
        objective=f_last,
        history=tuple(history),
        extra={
            "cycles": len(history),
            "final_penalty": history[-1].penalty if history else penalty0,
            "unconstrained_minimiser": "L-BFGS-B",
        },
    )
