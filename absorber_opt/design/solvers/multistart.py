"""Multistart: local solves from starts spread over the box, the best kept, the others counted.

The N-absorber problem is multimodal (identical absorbers alone make every permutation of a
design an optimum, and staggered and clustered tunings are separate basins), so one start
is not enough. The starts are the problem's default start (staggered tunings) followed by a
scrambled Sobol sequence over the scaled box ``[0, 1]^n`` with a fixed seed: deterministic,
and spread evenly however many are asked for. Each start is solved by a local method
(``"ipopt"`` by default); the successful local optima are grouped into distinct optima,
two designs being the same optimum when their objectives agree to ``rtol`` and their
scaled variables, after sorting interchangeable absorbers (equal bounds) by tuning, to
``xtol``.

Parallel solves run in worker processes, never threads: IPOPT's linear solver MUMPS is not
thread-safe.

The solution [`solve_multistart`][] returns is the best start's, with
``extra["multistart"]``: the local method, the starts, the successful starts, the seed, the
number of distinct optima, their objectives and counts, the relative spread of the
objectives (worst - best)/best and the largest scaled distance of a distinct optimum from
the best.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import Solution


def starts(problem: DesignProblem, n: int, seed: int = 0) -> np.ndarray:
    """``n`` scaled starting points: the default start, then scrambled Sobol points.

    Parameters
    ----------
    problem : DesignProblem
        The problem (its default start and its number of free variables).
    n : int
        Number of starts.
    seed : int, optional
        Seed of the scrambled Sobol sequence (the same seed gives the same points).

    Returns
    -------
    numpy.ndarray
        Scaled points in ``[0, 1]^n_var``, shape ``(n, n_var)``; one row only if ``n <= 1``
        or the problem has no free variable.
    """
    import scipy.stats

    nvar = len(problem.variables)
    first = problem.start()[None, :]
    if n <= 1 or nvar == 0:
        return first[: max(n, 1)]
    sobol = scipy.stats.qmc.Sobol(nvar, scramble=True, seed=seed)
    m = int(math.ceil(math.log2(n - 1))) if n > 2 else 0
    pts = sobol.random_base2(m)[: n - 1]
    return np.vstack([first, pts])


def _solve_one(args) -> Solution:
    problem, method, x0, options = args
    return problem.solve(method, x0=x0, **options)


def canonical(problem: DesignProblem, s) -> np.ndarray:
    """Scaled design with interchangeable absorbers sorted by their physical tuning.

    Absorbers of identical specs are interchangeable: sorted, permuted copies of one design
    compare equal.

    Parameters
    ----------
    problem : DesignProblem
        The problem (its specs say which absorbers are interchangeable).
    s : array_like
        A scaled design, shape ``(n_var,)``.

    Returns
    -------
    numpy.ndarray
        The same design with each group's absorbers in ascending tuning (Hz), shape
        ``(n_var,)``.
    """
    s = np.asarray(s, dtype=float)
    groups: dict = {}
    for i in range(len(problem.specs)):
        groups.setdefault(problem.absorber_key(i), []).append(i)
    index = {(v.absorber, v.quantity): j for j, v in enumerate(problem.variables)}
    tunings = [q["tuning_hz"] for q in problem.quantities(s)]
    out = s.copy()
    for members in groups.values():
        order = sorted(members, key=lambda i: tunings[i])
        for dst, src in zip(members, order, strict=True):
            for q in ("mass_ratio", "damping_ratio", "tuning_hz"):
                if (dst, q) in index:
                    out[index[(dst, q)]] = s[index[(src, q)]]
    return out


def distinct_optima(problem: DesignProblem, sols, rtol: float = 1e-6, xtol: float = 1e-3):
    """Group successful solutions into distinct local optima, best first.

    Two solutions are one optimum when their objectives agree to ``rtol`` (relative) and
    their [`canonical`][] scaled designs to ``xtol`` (largest difference).

    Parameters
    ----------
    problem : DesignProblem
        The problem the solutions solve.
    sols : iterable of Solution
        Local solutions; the failed ones are left out.
    rtol : float, optional
        Relative objective tolerance (default 1e-6).
    xtol : float, optional
        Tolerance on the scaled variables, in ``[0, 1]`` units (default 1e-3).

    Returns
    -------
    list of (Solution, int)
        The best solution of each group and how many starts ended in it, by ascending
        objective.
    """
    ok = sorted((s for s in sols if s.success), key=lambda s: s.objective)
    groups: list[list] = []
    for sol in ok:
        x = canonical(problem, problem.scaled_from(sol.absorbers))
        for g in groups:
            same_f = abs(sol.objective - g[0].objective) <= rtol * abs(g[0].objective)
            if same_f and np.max(np.abs(x - g[1]), initial=0.0) <= xtol:
                g[2] += 1
                break
        else:
            groups.append([sol, x, 1])
    return [(g[0], g[2]) for g in groups]


def _best(problem: DesignProblem, sols: list, optima: list) -> tuple[Solution, list[float]]:
    """The best solution and the scaled distance of each distinct optimum from it.

    Parameters
    ----------
    problem
        the design problem
    sols
        every start's local solution
    optima
        the distinct optima, best first, as ``(solution, starts)`` pairs

    Returns
    -------
    tuple
        the best optimum (else the start of lowest finite objective) and the largest
        scaled-variable distance of each optimum from it (empty without optima)
    """
    if optima:
        best = optima[0][0]
        xb = canonical(problem, problem.scaled_from(best.absorbers))
        dist = [
            float(
                np.max(
                    np.abs(canonical(problem, problem.scaled_from(s.absorbers)) - xb), initial=0.0
                )
            )
            for s, _ in optima
        ]
    else:
        best = min(sols, key=lambda s: s.objective if math.isfinite(s.objective) else math.inf)
        dist = []
    return best, dist


def solve_multistart(
    problem: DesignProblem,
    *,
    starts_count: int = 16,
    seed: int = 0,
    local: str = "ipopt",
    processes: int | None = None,
    local_options: dict | None = None,
    rtol: float = 1e-6,
    xtol: float = 1e-3,
) -> Solution:
    """Solve from ``starts_count`` starts with the ``local`` method; the best design wins.

    Parameters
    ----------
    problem : DesignProblem
        The problem to solve.
    starts_count : int, optional
        Number of starts (the default start plus Sobol points over the scaled box).
    seed : int, optional
        Seed of the scrambled Sobol sequence (the result is deterministic for a seed).
    local : str, optional
        The local method (``"ipopt"`` or ``"penalty"``).
    processes : int, optional
        Worker processes (``None`` or 1: in this process).
    local_options : dict, optional
        Options passed to the local method.
    rtol, xtol : float, optional
        Two optima are the same if their objectives agree to ``rtol`` (relative) and
        their canonical scaled variables to ``xtol``.

    Returns
    -------
    Solution
        The best successful local solution (``success`` False if none succeeded), with
        ``extra["multistart"]`` as the module docstring lists it.

    Raises
    ------
    ValueError
        ``local`` is ``"multistart"``.
    """
    if local == "multistart":
        raise ValueError("multistart needs a local method, e.g. 'ipopt'")
    t0 = time.perf_counter()
    x0s = starts(problem, starts_count, seed)
    jobs = [(problem, local, x0, dict(local_options or {})) for x0 in x0s]
    if processes is not None and processes > 1:
        from absorber_opt.workers import one_blas_thread

        with ProcessPoolExecutor(max_workers=processes, initializer=one_blas_thread) as pool:
            sols = list(pool.map(_solve_one, jobs))
    else:
        sols = [_solve_one(j) for j in jobs]
    optima = distinct_optima(problem, sols, rtol, xtol)
    best, dist = _best(problem, sols, optima)
    info = {
        "local_method": local,
        "starts": len(sols),
        "successful_starts": sum(1 for s in sols if s.success),
        "seed": seed,
        "distinct_optima": len(optima),
        "optima": [{"objective": s.objective, "starts": c} for s, c in optima],
        "objective_spread": (
            (optima[-1][0].objective - optima[0][0].objective) / abs(optima[0][0].objective)
            if optima
            else None
        ),
        "max_scaled_distance": max(dist) if dist else None,
    }
    return replace(
        best,
        method="multistart",
        status=best.status if optima else "no start succeeded",
        success=bool(optima),
        iterations=sum(s.iterations for s in sols),
        wall_time_s=time.perf_counter() - t0,
        extra={**best.extra, "multistart": info},
    )
