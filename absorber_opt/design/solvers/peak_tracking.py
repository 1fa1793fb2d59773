"""IPOPT on ``hinf`` by local reduction: one frequency variable per peak, tracking its peak.

The semi-infinite problem ``min t s.t. q(x, f) <= t for all f in the band`` (``q`` the
squared amplification ``(|X| k)^2``) is reduced to its local maxima. Every peak ``j`` of the
design gets a *slot*: a frequency variable ``f_j`` in the band with the constraints

- ``q(x, f_j) <= t`` (the epigraph),
- ``d ln|Z|^2 / df (x, f_j) = 0`` (``f_j`` sits at a stationary point of ``|X|``),
- ``d^2 |Z|^2 / df^2 (x, f_j) >= 0`` (a maximum of ``|X|``, not a minimum: without it a
  slot slides through a fold onto the neighbouring minimum and loses its peak),

ordered within each band, so the slot follows its peak as the design moves and ``t`` is the
true peak, not a grid sample. The objective's seed grid and the band ends stay as fixed
epigraph points (any in-band point is a valid restriction), which keep peaks that have no
slot yet from rising unseen. After each solve the numpy twin (:meth:`HInf.peaks`) checks the
peak on its fine grid; new peaks get slots and the problem is re-solved from the last
design, until the true peak is within the objective's ``rtol`` of ``t`` and no slot holds
the design back (at a true solution the multipliers of the stationarity constraints
vanish, by the envelope theorem; a nonzero one means a slot pins a peak that wants to
vanish or leave the band, and it is re-seeded).

Why this and not the dense epigraph (:func:`absorber_opt.design.solvers.ipopt._solve_refined`):
fixed points let the optimiser lower ``q`` at the points by sliding a peak sideways, so the
exchange re-solves many times (3629 IPOPT iterations and a failure for 4 absorbers on
0.5 to 1.5 Hz); tracked peaks make each round exact, and it converges in 2-3 rounds.

Why lifted: the dynamic stiffness ``Z/k`` at each point (and its first two frequency
derivatives at each slot) are NLP variables tied by equality constraints to the sum over
the absorbers, so each constraint is a sum of per-absorber terms and the Lagrangian's
Hessian is sparse (absorber blocks, absorber-slot couplings) instead of dense in all
``3 N`` design variables per point; the exact CasADi Hessian stays.
"""

from __future__ import annotations

import math

import casadi as cs
import numpy as np

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.response import dynamic_stiffness_parts
from absorber_opt.design.solvers.ipopt import DEFAULT_OPTIONS

TWO_PI = 2 * math.pi
#: constraints per slot: Z, dZ/df, d2Z/df2 (re, im), stationarity, curvature, epigraph
PER_SLOT = 9
#: a slot's stationarity multiplier above this (relative to 1 + |t|) holds the design back
BLOCKING = 1e-6
#: IPOPT iterations per round (see TrackedNLP)
ROUND_ITERATIONS = 100


def _point_function(problem: DesignProblem) -> cs.Function:
    """``(s, f) -> (Z/k, dZ/df / (Z/k)... )``: the host's dynamic stiffness over its
    stiffness at ``f`` (Hz) and its first two derivatives in ``f`` (1/Hz, 1/Hz^2), re and
    im, as one SX function (derived once, inlined at every slot)."""
    nvar = len(problem.variables)
    s = cs.SX.sym("s", nvar)
    f = cs.SX.sym("f")
    h = problem.host
    ma, ca, ka = problem.physical([s[j] for j in range(nvar)])
    zr, zi = dynamic_stiffness_parts(TWO_PI * f, h.mass, h.damping, h.stiffness, ma, ca, ka)
    zr, zi = zr / h.stiffness, zi / h.stiffness
    d1r, d1i = cs.jacobian(zr, f), cs.jacobian(zi, f)
    d2r, d2i = cs.jacobian(d1r, f), cs.jacobian(d1i, f)
    return cs.Function("point", [s, f], [cs.vertcat(zr, zi, d1r, d1i, d2r, d2i)])


class TrackedNLP:
    """The reduced NLP for a problem with ``slots[b]`` peak slots in band ``b``, built once.

    Variables ``x = (s, t, u, aux)``: the scaled design, the epigraph level, each slot's
    position ``u in [0, 1]`` in its band, and the lifted ``Z/k`` values (six per slot, two
    per fixed point). Spare slots (more slots than peaks) are switched off by their bounds.
    """

    def __init__(self, problem: DesignProblem, slots: list[int], options: dict | None = None):
        obj = problem.objective
        self.problem = problem
        self.bands = obj.intervals
        self.slots = list(slots)
        self.fixed_hz = np.unique(
            np.concatenate([obj.grid_hz(), *[np.array(b) for b in self.bands]])
        )
        nvar, ns, nf = len(problem.variables), sum(slots), len(self.fixed_hz)
        self.nvar, self.ns, self.nf = nvar, ns, nf
        point = _point_function(problem)
        s, t, u = cs.SX.sym("s", nvar), cs.SX.sym("t"), cs.SX.sym("u", ns)
        za, ze = cs.SX.sym("za", 6, ns), cs.SX.sym("ze", 2, nf)
        g, lbg, ubg = [], [], []
        band_of = [b for b, n in enumerate(slots) for _ in range(n)]
        for j, b in enumerate(band_of):
            lo, hi = self.bands[b]
            w = hi - lo  # d/du = w d/df
            z = point(s, lo + w * u[j])
            a = [za[i, j] for i in range(6)]
            g += [a[0] - z[0], a[1] - z[1], w * (a[2] - z[2]), w * (a[3] - z[3]),
                  w * w * (a[4] - z[4]), w * w * (a[5] - z[5])]  # fmt: skip
            den = a[0] * a[0] + a[1] * a[1]
            g.append(w * (a[0] * a[2] + a[1] * a[3]) / den)  # (d ln|Z|^2/du) / 2
            g.append(w * w * (a[2] * a[2] + a[3] * a[3] + a[0] * a[4] + a[1] * a[5]) / den)
            g.append(1 / den - t)
            lbg += [0.0] * 7 + [0.0, -math.inf]
            ubg += [0.0] * 7 + [math.inf, 0.0]
        for j, fj in enumerate(self.fixed_hz):
            z = point(s, float(fj))
            g += [ze[0, j] - z[0], ze[1, j] - z[1], 1 / (ze[0, j] ** 2 + ze[1, j] ** 2) - t]
            lbg += [0.0, 0.0, -math.inf]
            ubg += [0.0, 0.0, 0.0]
        self.order_index = len(g)
        for j in range(ns - 1):  # slots ordered within a band: distinct peaks
            if band_of[j] == band_of[j + 1]:
                g.append(u[j + 1] - u[j])
                lbg.append(1e-9)
                ubg.append(math.inf)
        self.n_order = len(g) - self.order_index
        self.budget_index = None
        if problem.budget is not None:
            q = problem.quantities([s[j] for j in range(nvar)])
            self.budget_index = len(g)
            g.append(sum(qq["mass_ratio"] for qq in q))
            lbg.append(-math.inf)
            ubg.append(problem.budget.limit)
        x = cs.vertcat(s, t, u, cs.vec(za), cs.vec(ze))
        opts = dict(DEFAULT_OPTIONS)
        # short rounds: a slot per peak only helps once the peak exists, so re-seeding
        # after ROUND_ITERATIONS steps (from a far start, peaks appear as the damping
        # falls) halved the iterations for 16 absorbers (589 against 1261)
        opts["ipopt.max_iter"] = ROUND_ITERATIONS
        opts.update(options or {})
        self.solver = cs.nlpsol("hinf_tracked", "ipopt", {"x": x, "f": t, "g": cs.vertcat(*g)},
                                opts)  # fmt: skip
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.band_of = np.array(band_of, dtype=int)
        ps = cs.SX.sym("ps", ns)
        fs = [self.bands[b][0] + (self.bands[b][1] - self.bands[b][0]) * ps[j]
              for j, b in enumerate(band_of)]  # fmt: skip
        self._aux = cs.Function(
            "aux",
            [s, ps],
            [cs.horzcat(*[point(s, f) for f in fs]) if ns else cs.DM(6, 0),
             cs.horzcat(*[point(s, float(f))[:2] for f in self.fixed_hz])],
        )  # fmt: skip

    def seeds(self, peaks_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Slot positions ``u`` for the interior peaks ``peaks_hz`` (Hz), and which slots
        are in use: each band's peaks in order, its spare slots parked between its ends."""
        u, used = np.zeros(self.ns), np.zeros(self.ns, dtype=bool)
        start = 0
        for b, (lo, hi) in enumerate(self.bands):
            n = self.slots[b]
            mine = np.sort(peaks_hz[(peaks_hz > lo) & (peaks_hz < hi)])[:n]
            k = len(mine)
            u[start : start + k] = (mine - lo) / (hi - lo)
            used[start : start + k] = True
            last = u[start + k - 1] if k else 0.0
            u[start + k : start + n] = last + (1 - last) * np.arange(1, n - k + 1) / (n - k + 1)
            start += n
        return u, used

    def solve(self, s0, t0: float, u0, used, lam=None) -> dict:
        """One IPOPT solve from the design ``s0``, level ``t0`` and slots ``u0`` (``used``:
        the slots in play; the others are fixed, their constraints off)."""
        za, ze = self._aux(s0, u0)
        x0 = np.concatenate([s0, [t0], u0, np.array(za).ravel(order="F"),
                             np.array(ze).ravel(order="F")])  # fmt: skip
        n_aux = 6 * self.ns + 2 * self.nf
        lbx = np.concatenate([np.zeros(self.nvar), [0.0], np.where(used, 0.0, u0),
                              np.full(n_aux, -math.inf)])  # fmt: skip
        ubx = np.concatenate([np.ones(self.nvar), [math.inf], np.where(used, 1.0, u0),
                              np.full(n_aux, math.inf)])  # fmt: skip
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        for j in np.flatnonzero(~used):  # stationarity, curvature, epigraph off
            rows = PER_SLOT * j + np.arange(6, 9)
            lbg[rows], ubg[rows] = -math.inf, math.inf
        order_rows = self.order_index + np.arange(self.n_order)
        pairs = [j for j in range(self.ns - 1) if self.band_of[j] == self.band_of[j + 1]]
        off = np.array([not (used[j] and used[j + 1]) for j in pairs], dtype=bool)
        lbg[order_rows[off]] = -math.inf
        r = self.solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        st = self.solver.stats()
        x = np.array(r["x"]).ravel()
        lam_g = np.array(r["lam_g"]).ravel()
        stat = lam_g[PER_SLOT * np.arange(self.ns) + 6] if self.ns else np.zeros(0)
        return {
            "s": x[: self.nvar],
            "t": float(x[self.nvar]),
            "lam_x": np.array(r["lam_x"]).ravel(),
            "lam_g": lam_g,
            "blocking": float(np.max(np.abs(stat[used]), initial=0.0)),
            "success": bool(st.get("success", False)),
            "status": str(st.get("return_status", "unknown")),
            "iterations": int(st.get("iter_count", 0)),
        }


def slot_counts(problem: DesignProblem) -> list[int]:
    """Slots per band: one per mode (host + absorbers), the most maxima a band can hold."""
    return [len(problem.specs) + 1] * len(problem.objective.intervals)


def solve_tracked(problem: DesignProblem, x0, options: dict | None = None, max_rounds: int = 20):
    """Local-reduction solve of a ``hinf`` problem from the scaled start ``x0``.

    Returns ``(nlp, result, ok, status, iterations, extra)`` like
    :func:`absorber_opt.design.solvers.ipopt._solve_refined`; ``result`` has the design
    ``s``, level ``t``, multipliers ``lam_x`` (design first) and ``lam_g``.
    """
    obj = problem.objective
    host = problem.host
    nlp = TrackedNLP(problem, slot_counts(problem), options)
    s = np.asarray(x0, dtype=float)
    iterations, ok, status, r = 0, False, "peak tracking did not converge", None
    rounds = 0
    for rounds in range(1, max_rounds + 1):
        fp, ap = obj.peaks(host, problem.absorbers_at(s))
        u0, used = nlp.seeds(fp)
        r = nlp.solve(s, float(ap.max()) ** 2, u0, used)
        iterations += r["iterations"]
        if not r["success"] and r["status"] not in ("Infeasible_Problem_Detected",
                                                    "Maximum_Iterations_Exceeded"):  # fmt: skip
            status = r["status"]
            break
        s = np.clip(r["s"], 0.0, 1.0)
        peak2 = obj.value(host, problem.absorbers_at(s)) ** 2
        exact = peak2 <= r["t"] * (1 + obj.rtol)
        if r["success"] and exact and r["blocking"] <= BLOCKING * (1 + abs(r["t"])):
            ok, status = True, r["status"]
            break
        status = f"hinf peak tracking not converged after {rounds} solves ({r['status']})"
    extra = {"refinement_rounds": rounds, "engine": "peak tracking",
             "epigraph_value": math.sqrt(max(r["t"], 0.0)) if r else math.nan,
             "peak_slots": int(nlp.ns)}  # fmt: skip
    return nlp, r, ok, status, iterations, extra
