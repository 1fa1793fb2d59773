"""What every solver shares and what a problem's own engine may use without importing a
solver: IPOPT's default options and the polish of an interior-point design onto its
active bounds. Imports no problem module (a problem's engine reads it lazily)."""

from __future__ import annotations

import numpy as np

DEFAULT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    # a NaN in an evaluation is IPOPT's to report (its status, then a failed Solution in
    # one line); CasADi's own warnings on stderr would add lines of their own
    "show_eval_warnings": False,
    "calc_lam_p": False,  # parameter multipliers: unused, and warned about after a NaN
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.max_iter": 1000,
    # no relaxation of bounds and of the budget: the returned design is feasible
    "ipopt.bound_relax_factor": 0.0,
}


def over_budget(iterations: int, max_iterations: float) -> str:
    """The status of a design stopped at the user's ``max_iter``.

    Parameters
    ----------
    iterations : int
        IPOPT iterations it spent over every solve (its start, rounds and fallback).
    max_iterations : float
        The user's ``ipopt.max_iter``.

    Returns
    -------
    str
        One line, ending in IPOPT's own status for it (``Maximum_Iterations_Exceeded``).
    """
    return (
        f"stopped at max_iter = {max_iterations:g}: {iterations} IPOPT iterations over its "
        "solves (Maximum_Iterations_Exceeded)"
    )


def bound_multipliers(problem, s, lam_x, obj_scale: float = 1.0) -> tuple:
    """The active bounds of a design, with ``d(objective)/d(bound)`` per physical unit.

    Parameters
    ----------
    problem : DesignProblem
        Its design variables (each scaled to ``[0, 1]`` between ``low`` and ``high``).
    s : array_like
        The scaled design, shape ``(n_var,)``, polished onto its active bounds.
    lam_x : array_like
        IPOPT's bound multipliers of ``s`` (at least ``n_var`` of them).
    obj_scale : float, optional
        ``d(objective)/d(f)`` of the NLP's objective ``f`` (e.g. ``1 / (2 peak)`` for
        an epigraph on the squared peak); default 1.

    Returns
    -------
    tuple of ActiveConstraint
        One per bound the design sits on (within 1e-6 of the scaled range), its
        multiplier in objective units per the quantity's unit (-, Hz, ...).
    """
    from absorber_opt.design.result import ActiveConstraint

    out = []
    for j, v in enumerate(problem.variables):
        for side, at in (("low", s[j] <= 1e-6), ("high", s[j] >= 1 - 1e-6)):
            if at:
                # d f*/d(upper bound) = -lam; per physical unit of the quantity.
                mult = -lam_x[j] / (v.high - v.low) * obj_scale
                op = ">=" if side == "low" else "<="
                bound = v.low if side == "low" else v.high
                out.append(ActiveConstraint(f"{v.label} {op} {bound:g}", bound, float(mult)))
    return tuple(out)


def polish(problem, s, lam_x) -> np.ndarray:
    """Put an IPOPT design exactly on its active bounds.

    An interior-point iterate stops a hair inside an active bound (~tol / multiplier); put
    it on the bound where the multiplier says the bound is active (that can only lower the
    objective, to first order), and never outside a bound or the budget.

    Parameters
    ----------
    problem : DesignProblem
        The problem (its ``constraint_violation`` checks the budget).
    s : array_like
        The scaled design IPOPT returned, shape ``(n_var,)``; clipped to ``[0, 1]``.
    lam_x : array_like
        IPOPT's bound multipliers, the design's first (shape at least ``(n_var,)``):
        negative at an active lower bound, positive at an active upper one.

    Returns
    -------
    numpy.ndarray
        The scaled design, shape ``(n_var,)``: snapped onto its active bounds, or only
        clipped if snapping would violate the constraints more.
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    lam = np.asarray(lam_x)[: len(s)]
    snapped = np.where((s < 1e-7) & (lam < 0), 0.0, s)
    snapped = np.where((s > 1 - 1e-7) & (lam > 0), 1.0, snapped)
    if problem.constraint_violation(snapped) <= max(0.0, problem.constraint_violation(s)):
        return snapped
    return s
