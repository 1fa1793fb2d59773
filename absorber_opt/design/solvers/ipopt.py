"""IPOPT through CasADi's ``nlpsol``: exact first and second derivatives, silent, multipliers.

:class:`CompiledIpopt` builds the NLP once: the scaled free variables ``s in [0, 1]`` are
the decision variables, and the host (m, c, k), the fixed absorber quantities and the
``drive`` frequencies and weights are *parameters*, so one compiled solver can be re-solved
for new rotor speeds or hosts without rebuilding (see :mod:`absorber_opt.bench.sweep`).

``hinf`` is solved in epigraph form ``min t s.t. (|X(f_j)| k)^2 <= t`` on a grid; after each
solve the true local maxima of ``|X|`` (numpy twin) are added as constraint points and the
problem re-solved, warm-started, until the true peak is within ``rtol`` of the epigraph.
"""

from __future__ import annotations

import math
import time

import casadi as cs
import numpy as np

from absorber_opt.design.objectives import H2, Drive, HInf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import ActiveConstraint, Solution

DEFAULT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.max_iter": 1000,
    # no relaxation of bounds and of the budget: the returned design is feasible
    "ipopt.bound_relax_factor": 0.0,
}


class CompiledIpopt:
    """One CasADi/IPOPT solver for a problem's structure, re-solvable with new parameters.

    Parameters
    ----------
    problem
        The design problem (its structure: absorbers, which quantities are free, objective).
    points_hz
        For ``hinf``: the frequencies (Hz) of the epigraph constraints.
    rule
        For a band ``h2``: the quadrature (nodes rad/s, weights), see ``H2.rule``.
    options
        Extra ``nlpsol`` options (e.g. ``{"ipopt.tol": 1e-8}``).
    """

    def __init__(
        self, problem: DesignProblem, points_hz=None, options: dict | None = None, rule=None
    ):
        problem.check()
        self.problem = problem
        obj = problem.objective
        nvar = len(problem.variables)
        nfix = len(problem.fixed)
        sym = cs.MX if isinstance(obj, H2) and obj.band_hz is None else cs.SX
        s = sym.sym("s", nvar)
        host = sym.sym("host", 3)  # m, c, k
        fixed = sym.sym("fixed", nfix)
        nobj = 2 * len(obj.frequencies_hz) if isinstance(obj, Drive) else 0
        objp = sym.sym("objp", nobj)
        m, c, k = host[0], host[1], host[2]
        ma, ca, ka = problem.physical(
            [s[j] for j in range(nvar)], (m, c, k), [fixed[j] for j in range(nfix)]
        )
        g, lbg, ubg = [], [], []
        self.epigraph = isinstance(obj, HInf)
        if isinstance(obj, Drive):
            nf = len(obj.frequencies_hz)
            f = obj.symbolic(m, c, k, ma, ca, ka, [objp[j] for j in range(nf)],
                             [objp[nf + j] for j in range(nf)])  # fmt: skip
            x = s
        elif isinstance(obj, HInf):
            t = sym.sym("t")
            pts = obj.grid_hz() if points_hz is None else np.asarray(points_hz)
            self.points_hz = np.array(pts, dtype=float)
            # the constraint frequencies are parameters: the exchange method moves them
            # between solves without rebuilding the solver
            fp = sym.sym("points_hz", len(pts))
            objp = cs.vertcat(objp, fp)
            for a2 in obj.symbolic_points(m, c, k, ma, ca, ka, fp):
                g.append(a2 - t)
                lbg.append(-math.inf)
                ubg.append(0.0)
            f = t
            x = cs.vertcat(s, t)
        elif isinstance(obj, H2):
            f = obj.symbolic(m, c, k, ma, ca, ka, rule)
            x = s
        else:  # pragma: no cover - guarded by the objective constructors
            raise TypeError(f"unsupported objective {obj!r}")
        self.budget_index = None
        if problem.budget is not None:
            q = problem.quantities([s[j] for j in range(nvar)], [fixed[j] for j in range(nfix)])
            self.budget_index = len(g)
            g.append(sum(qq["mass_ratio"] for qq in q))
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

    def parameters(self, host=None, fixed_values=None, frequencies_hz=None, weights=None):
        """The parameter vector; defaults from the problem."""
        pr = self.problem
        h = pr.host if host is None else host
        fv = [v for _, _, v in pr.fixed] if fixed_values is None else list(fixed_values)
        p = [h.mass, h.damping, h.stiffness, *fv]
        if isinstance(pr.objective, Drive):
            p += list(pr.objective.frequencies_hz if frequencies_hz is None else frequencies_hz)
            p += list(pr.objective.weights if weights is None else weights)
        if isinstance(pr.objective, HInf):
            p += list(self.points_hz if frequencies_hz is None else frequencies_hz)
        return np.array(p, dtype=float)

    def solve(self, p=None, x0=None, lam_x0=None, lam_g0=None) -> dict:
        """Run IPOPT; returns a dict with x, f, lam_x, lam_g, success, status, iterations."""
        p = self.parameters() if p is None else p
        if x0 is None:
            x0 = self.problem.start()
        x0 = np.asarray(x0, dtype=float)
        if self.epigraph and len(x0) == self.nvar:
            x0 = np.append(x0, 0.0)
        args = dict(x0=x0, p=p, lbx=self.lbx, ubx=self.ubx)
        if len(self.lbg):
            args.update(lbg=self.lbg, ubg=self.ubg)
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


def polish(problem: DesignProblem, s, lam_x) -> np.ndarray:
    """Put an IPOPT design exactly on its active bounds.

    An interior-point iterate stops a hair inside an active bound (~tol / multiplier); put
    it on the bound where the multiplier says the bound is active (that can only lower the
    objective, to first order), and never outside a bound or the budget.
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    lam = np.asarray(lam_x)[: len(s)]
    snapped = np.where((s < 1e-7) & (lam < 0), 0.0, s)
    snapped = np.where((s > 1 - 1e-7) & (lam > 0), 1.0, snapped)
    if problem.constraint_violation(snapped) <= max(0.0, problem.constraint_violation(s)):
        return snapped
    return s


def _active(problem: DesignProblem, s, lam_x, lam_g, budget_index, obj_scale: float):
    """Active bounds and budget with multipliers d(objective)/d(bound) in physical units."""
    out = []
    for j, v in enumerate(problem.variables):
        for side, at in (("low", s[j] <= 1e-6), ("high", s[j] >= 1 - 1e-6)):
            if at:
                # d f*/d(upper bound) = -lam; per physical unit of the quantity.
                mult = -lam_x[j] / (v.high - v.low) * obj_scale
                op = ">=" if side == "low" else "<="
                bound = v.low if side == "low" else v.high
                out.append(ActiveConstraint(f"{v.label} {op} {bound:g}", bound, float(mult)))
    if budget_index is not None and abs(lam_g[budget_index]) > 1e-12:
        out.append(
            ActiveConstraint(
                f"total_mass_ratio <= {problem.budget.limit:g}",
                problem.budget.limit,
                float(-lam_g[budget_index] * obj_scale),
            )
        )
    return tuple(out)


def _solve_hinf(problem: DesignProblem, x0, options, rtol):
    """hinf in epigraph form ``min t s.t. (|X(f_j)| k)^2 <= t`` on the seed grid; after each
    solve the true peaks above ``t`` are added as constraint points and the problem
    re-solved from the last design, until the true peak is within ``rtol`` of the epigraph.
    The points are parameters of one compiled solver with spare slots (``HInf.exchange``),
    rebuilt only when they fill up: building the solver cost more than solving."""
    obj = problem.objective
    host = problem.host
    rtol = obj.rtol if rtol is None else rtol
    slots = obj.slots(len(problem.specs))
    added = np.zeros(0)
    comp = CompiledIpopt(problem, obj.exchange(obj.grid_hz(), added, slots), options)
    absorbers = problem.absorbers_at(x0)
    x = np.append(x0, obj.value(host, absorbers) ** 2)
    iterations, rounds = 0, 0
    ok, status = False, "refinement did not converge"
    while rounds < obj.max_rounds:
        rounds += 1
        if len(obj.grid_hz()) + len(added) > slots:
            slots = len(obj.grid_hz()) + 2 * len(added)
            comp = CompiledIpopt(problem, obj.exchange(obj.grid_hz(), added, slots), options)
        points = obj.exchange(obj.grid_hz(), added, slots)
        r = comp.solve(p=comp.parameters(frequencies_hz=points), x0=x)
        iterations += r["iterations"]
        s, t = r["x"][:-1], r["x"][-1]
        if not r["success"]:
            ok, status = False, r["status"]
            break
        fp, ap = obj.peaks(host, problem.absorbers_at(s))
        peak2 = float(ap.max()) ** 2
        if peak2 <= t * (1 + rtol):
            ok, status = True, r["status"]
            break
        added = np.concatenate([added, fp[ap**2 > t]])
        x = np.append(s, peak2)
    extra = {"refinement_rounds": rounds, "epigraph_value": math.sqrt(max(t, 0.0)),
             "constraint_points": len(obj.grid_hz()) + len(added)}  # fmt: skip
    return comp, r, ok, status, iterations, extra


def _solve_h2_band(problem: DesignProblem, x0, options):
    """Band h2: solve on a quadrature graded to the poles of the start and of each optimum,
    until the quadrature value IPOPT minimised agrees with the exact one (``H2.rtol``)."""
    obj = problem.objective
    host = problem.host
    designs = [problem.absorbers_at(x0)]
    x, iterations = x0, 0
    status, ok = "", False
    for rounds in range(1, obj.max_rounds + 1):
        rule = obj.rule(host, designs)
        comp = CompiledIpopt(problem, options=options, rule=rule)
        r = comp.solve(x0=x)
        iterations += r["iterations"]
        x = r["x"]
        absorbers = problem.absorbers_at(x)
        exact = obj.value(host, absorbers)
        gap = abs(r["f"] - exact) / abs(exact) if math.isfinite(exact) else math.inf
        if not r["success"]:
            status = r["status"]
            break
        if gap <= obj.rtol:
            ok, status = True, r["status"]
            break
        designs.append(absorbers)
        status = (
            f"h2 band quadrature not converged: the optimised value differs from the exact "
            f"one by {gap:.1e} (relative) after {rounds} solves"
        )
    extra = {"quadrature_rounds": rounds, "quadrature_nodes": len(rule[0]),
             "quadrature_relative_error": gap}  # fmt: skip
    return comp, r, ok, status, iterations, extra


def solve_ipopt(
    problem: DesignProblem, *, x0=None, options: dict | None = None, rtol: float | None = None
) -> Solution:
    """Solve a design problem with IPOPT; see the module docstring.

    Parameters
    ----------
    x0
        Scaled starting point (default: middle of every range).
    options
        Extra ``nlpsol``/IPOPT options.
    rtol
        ``hinf`` only: refinement tolerance on the peak (default the objective's ``rtol``).
    """
    t0 = time.perf_counter()
    obj = problem.objective
    x0 = problem.start() if x0 is None else np.asarray(x0, dtype=float)
    iterations = 0
    extra: dict = {}
    if isinstance(obj, HInf):
        comp, r, ok, status, iterations, extra = _solve_hinf(problem, x0, options, rtol)
        s, t = r["x"][:-1], r["x"][-1]
        obj_scale = 1.0 / (2 * math.sqrt(max(t, 1e-300)))  # d sqrt(t) / dt
        active = _active(problem, s, r["lam_x"], r["lam_g"], comp.budget_index, obj_scale)
    elif isinstance(obj, H2) and obj.band_hz is not None:
        comp, r, ok, status, iterations, extra = _solve_h2_band(problem, x0, options)
        s = r["x"]
        active = _active(problem, s, r["lam_x"], r["lam_g"], comp.budget_index, 1.0)
    else:
        comp = CompiledIpopt(problem, options=options)
        r = comp.solve(x0=x0)
        s = r["x"]
        ok, status, iterations = r["success"], r["status"], r["iterations"]
        active = _active(problem, s, r["lam_x"], r["lam_g"], comp.budget_index, 1.0)
    s = polish(problem, s, r["lam_x"])
    absorbers = problem.absorbers_at(s)
    return Solution(
        method="ipopt",
        host=problem.host,
        absorbers=absorbers,
        objective=obj.value(problem.host, absorbers),
        objective_kind=obj.kind,
        success=ok,
        status=status,
        iterations=iterations,
        max_constraint_violation=max(0.0, problem.constraint_violation(s)),
        wall_time_s=time.perf_counter() - t0,
        active_constraints=active,
        variables=tuple(v.label for v in problem.variables),
        values=problem.values_at(s),
        extra=extra,
    )
