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
