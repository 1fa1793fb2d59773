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
slot yet from rising unseen. After each solve the numpy twin (the objective's ``peaks``) checks the
peak on its fine grid; new peaks get slots and the problem is re-solved from the last
design, until the true peak is within the objective's ``rtol`` of ``t`` and no slot holds
the design back (at a true solution the multipliers of the stationarity constraints
vanish, by the envelope theorem; a nonzero one means a slot pins a peak that wants to
vanish or leave the band, and it is re-seeded).

Why this and not the dense epigraph (`absorber_opt.design.solvers.ipopt._solve_refined`):
fixed points let the optimiser lower ``q`` at the points by sliding a peak sideways, so the
exchange re-solves many times (3629 IPOPT iterations and a failure for 4 absorbers on
0.5 to 1.5 Hz); tracked peaks make each round exact, and it converges in 2-4 rounds.

Why lifted: the dynamic stiffness ``Z/k`` at each point (and its first two frequency
derivatives at each slot) are NLP variables tied by equality constraints to the sum over
the absorbers, and at each slot so is every absorber's transmissibility ``T = N/D`` with
its two derivatives, tied by the polynomials ``T D = N`` (and derivatives). Each
constraint is then small and the Lagrangian's Hessian sparse, and the exact CasADi Hessian
stays: for 16 absorbers its expression has 0.26 M nodes, against 1.33 M with the rational
``Z`` and its derivatives differentiated at each slot (1 s build and 268 iterations at
~6 ms, against 5.5 s and ~16 ms). The cost per iteration is O(N^2) (N + 1 peaks, each a
sum over N absorbers) plus IPOPT's linear algebra; see `absorber_opt.bench.nabs`.
"""

from __future__ import annotations

import math
import time

import casadi as cs
import numpy as np

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.solvers.ipopt import DEFAULT_OPTIONS

TWO_PI = 2 * math.pi
#: constraints per slot after its transmissibilities: Z, dZ/dr, d2Z/dr2 (re, im),
#: stationarity, curvature, epigraph
PER_SLOT = 9
#: a slot's stationarity multiplier above this (relative to 1 + |t|) holds the design back
BLOCKING = 1e-6
#: ``engine="auto"`` tracks peaks from this many absorbers on (every problem: with the mean-square
#: start and, below MIN_LIFTED absorbers, unlifted fixed points it is faster than the
#: refined epigraph, 28 against 345 IPOPT iterations for one absorber on the N-absorber
#: benchmark, and keeps the beam_robust optimum)
MIN_ABSORBERS = 1
#: the fixed epigraph points get lifted ``Z/k`` variables from this many absorbers on.
#: Below, the rows ``1/|Z(x)|^2 <= t`` are small, and lifting changes IPOPT's path: on the
#: two-absorber beam_robust study (two local optima, its 2/rev absorber's tuning at either
#: bound: 0.4814 at 30 Hz, 0.4836 at 50 Hz) tracking from the mean-square start reached 0.4836
#: lifted and 0.4814 (the refined epigraph's optimum) unlifted; from 4 absorbers on
#: lifted is faster (2.1 s against 4.4 s for 16)
MIN_LIFTED = 3
#: IPOPT iterations per round (see TrackedNLP)
ROUND_ITERATIONS = 100


def _ratios(problem: DesignProblem, s) -> tuple:
    """Column vectors of the absorbers' mass ratios, damping ratios and tunings over the
    host's natural frequency (numbers or SX), for scaled design ``s``."""
    h = problem.host
    f_host = math.sqrt(h.stiffness / h.mass) / TWO_PI
    q = problem.quantities([s[j] for j in range(s.shape[0])])
    if isinstance(s, cs.SX):  # SX even when a quantity is fixed (a number)
        col = lambda *v: cs.vertcat(*[cs.SX(x) for x in v])  # noqa: E731
    else:
        col = lambda *v: np.array(v, dtype=float)  # noqa: E731
    return (
        col(*[x["mass_ratio"] for x in q]),
        col(*[x["damping_ratio"] for x in q]),
        col(*[x["tuning_hz"] / f_host for x in q]),
    )


def _transmissibility_rows(zeta, g, r, t0, t1=None, t2=None) -> list:
    """Polynomial constraints (re, im) tying ``T = N/D`` of every absorber at the frequency
    ratio ``r`` to its lifted values ``t0 = (re, im)``, and, given, its derivatives in
    ``r``: ``T D = N``, ``T' D + T D' = N'``, ``T'' D + 2 T' D' + T D'' = 0``, with
    ``D = g^2 - r^2 + 2 i zeta g r`` and ``N = g^2 + 2 i zeta g r`` (per absorber mass and
    host frequency). Polynomials keep every constraint's Hessian a few small terms."""
    dr_, di = g * g - r * r, 2 * zeta * g * r
    rows = [t0[0] * dr_ - t0[1] * di - g * g, t0[0] * di + t0[1] * dr_ - 2 * zeta * g * r]
    if t1 is not None:
        pr, pi = -2 * r, 2 * zeta * g  # D' (and N' = i pi)
        rows += [t1[0] * dr_ - t1[1] * di + t0[0] * pr - t0[1] * pi,
                 t1[0] * di + t1[1] * dr_ + t0[0] * pi + t0[1] * pr - pi,
                 t2[0] * dr_ - t2[1] * di + 2 * (t1[0] * pr - t1[1] * pi) - 2 * t0[0],
                 t2[0] * di + t2[1] * dr_ + 2 * (t1[0] * pi + t1[1] * pr) - 2 * t0[1]]  # fmt: skip
    return rows


def transmissibilities(zeta, g, r) -> np.ndarray:
    """Numeric ``T, T', T''`` of every absorber at the frequency ratio ``r``.

    ``T = N / D`` with ``D = g^2 - r^2 + 2 i zeta g r`` and ``N = g^2 + 2 i zeta g r``; the
    derivatives are in ``r``.

    Parameters
    ----------
    zeta : numpy.ndarray
        The absorbers' damping ratios, shape ``(N,)``.
    g : numpy.ndarray
        Their tunings over the host's natural frequency, ``f_a / f_host``, shape ``(N,)``.
    r : float
        The frequency ratio ``f / f_host``.

    Returns
    -------
    numpy.ndarray
        Rows ``Re T, Im T, Re T', Im T', Re T'', Im T''``, shape ``(6, N)``
        (dimensionless).
    """
    d = g * g - r * r + 2j * zeta * g * r
    n = g * g + 2j * zeta * g * r
    dp = -2 * r + 2j * zeta * g
    t0 = n / d
    t1 = (2j * zeta * g - t0 * dp) / d
    t2 = (2 * t0 - 2 * t1 * dp) / d
    return np.stack([t0.real, t0.imag, t1.real, t1.imag, t2.real, t2.imag])


def _host_stiffness(zeta_h, r, mu, t0, t1=None, t2=None) -> list:
    """``Z/k`` (re, im) of host and absorbers at ratio ``r``, and its two ``r``-derivatives
    when the transmissibility derivatives are given: ``Z = 1 - r^2 + 2 i zeta_h r -
    r^2 sum(mu T)``."""
    dot = np.dot if isinstance(t0[0], np.ndarray) else cs.dot
    s0 = (dot(mu, t0[0]), dot(mu, t0[1]))
    r2 = r * r
    z = [1 - r2 - r2 * s0[0], 2 * zeta_h * r - r2 * s0[1]]
    if t1 is not None:
        s1 = (dot(mu, t1[0]), dot(mu, t1[1]))
        s2 = (dot(mu, t2[0]), dot(mu, t2[1]))
        z += [-2 * r - 2 * r * s0[0] - r2 * s1[0], 2 * zeta_h - 2 * r * s0[1] - r2 * s1[1],
              -2 - 2 * s0[0] - 4 * r * s1[0] - r2 * s2[0],
              -2 * s0[1] - 4 * r * s1[1] - r2 * s2[1]]  # fmt: skip
    return z


def _fixed_rows(zeta_h: float, mu, zeta, g, r: np.ndarray, t, ze) -> cs.SX:
    """The epigraph rows at the fixed frequency ratios ``r``, built on whole rows (one
    CasADi operation per step, not one per point: the point loop was most of the build
    time for one or two absorbers). With lifted ``Z/k`` (``ze``, two rows of ``len(r)``
    columns) each point gives ``ze - Z = 0`` (re, im) and ``1/|ze|^2 - t <= 0``, in that
    order point by point; without (``ze`` empty) only ``1/|Z|^2 - t <= 0``."""
    na, nf = g.shape[0], len(r)
    rr = cs.DM(r.reshape(1, -1))
    gg = cs.repmat(g, 1, nf)
    dr_ = cs.repmat(g * g, 1, nf) - cs.DM(np.tile(r * r, (na, 1)))
    di = cs.repmat(2 * zeta * g, 1, nf) * cs.repmat(rr, na, 1)
    nr, den = gg * gg, dr_ * dr_ + di * di
    tr, ti = (nr * dr_ + di * di) / den, (di * dr_ - nr * di) / den
    r2 = cs.DM((r * r).reshape(1, -1))
    z0 = 1 - r2 - r2 * cs.mtimes(mu.T, tr)
    z1 = 2 * zeta_h * rr - r2 * cs.mtimes(mu.T, ti)
    if ze.numel() == 0:
        return cs.vec(1 / (z0 * z0 + z1 * z1) - t)
    a, b = ze[0, :], ze[1, :]
    return cs.vec(cs.vertcat(a - z0, b - z1, 1 / (a * a + b * b) - t))


class TrackedNLP:
    """The reduced NLP for a problem with ``slots[b]`` peak slots in band ``b``, built once.

    Variables ``x = (s, t, u, za, ze, tt)``: the scaled design, the epigraph level, each
    slot's position ``u in [0, 1]`` in its band, the lifted ``Z/k`` and its two frequency
    derivatives at each slot (``za``, six rows) and ``Z/k`` at each fixed point (``ze``),
    and every absorber's transmissibility at each slot (``tt``: ``T, T', T''``).
    Frequencies are ratios ``r = f / f_host``. Spare slots (more slots than peaks) are
    made inert by their bounds.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF ``hinf`` problem of TMD absorbers.
    slots : list of int
        Peak slots per band of the objective (see [`slot_counts`][]).
    options : dict, optional
        Extra ``nlpsol`` options; ``ipopt.max_iter`` defaults to ``ROUND_ITERATIONS``.
    lift_fixed : bool, optional
        Whether the fixed epigraph points get lifted ``Z/k`` variables (see
        ``MIN_LIFTED``); default True.
    """

    def _add_slot_rows(
        self,
        g: list,
        lbg: list[float],
        ubg: list[float],
        syms: tuple,
        ratios: tuple,
        na: int,
    ) -> None:
        """Append each slot's lifted transmissibility and peak constraints to ``g``.

        Also records each slot's rows in ``slot_rows`` and ``slot_all_rows``.

        Parameters
        ----------
        g, lbg, ubg
            the constraint expressions and their bounds so far; appended to
        syms
            the symbols ``(t, u, za, tt)``: the bound, the slots' band positions (0..1)
            and their lifted host stiffness and transmissibility terms
        ratios
            ``(mu, zeta, gr, zeta_h)``: mass ratios, damping ratios and tuning ratios
            of the absorbers (expressions) and the host's damping ratio
        na
            number of absorbers
        """
        t, u, za, tt = syms
        mu, zeta, gr, zeta_h = ratios
        for j, b in enumerate(self.band_of):
            lo, hi = self.bands[b]
            w = (hi - lo) / self.f_host  # d/du = w d/dr
            r = (lo + (hi - lo) * u[j]) / self.f_host
            # T' and T'' lifted too: as rational expressions of a lifted T (a third of
            # the variables) the solve took 4.2 s against 3.1 s for 16 absorbers
            tv = [(tt[:, 6 * j + 2 * d], tt[:, 6 * j + 2 * d + 1]) for d in range(3)]
            rows = _transmissibility_rows(zeta, gr, r, *tv)
            first = sum(x.numel() for x in g)
            g += rows
            lbg += [0.0] * (na * len(rows))
            ubg += [0.0] * (na * len(rows))
            z = _host_stiffness(zeta_h, r, mu, *tv)
            a = [za[i, j] for i in range(6)]
            self.slot_rows.append(sum(x.numel() for x in g))
            g += [a[0] - z[0], a[1] - z[1], w * (a[2] - z[2]), w * (a[3] - z[3]),
                  w * w * (a[4] - z[4]), w * w * (a[5] - z[5])]  # fmt: skip
            den = a[0] * a[0] + a[1] * a[1]
            g.append(w * (a[0] * a[2] + a[1] * a[3]) / den)  # (d ln|Z|^2/du) / 2
            g.append(w * w * (a[2] * a[2] + a[3] * a[3] + a[0] * a[4] + a[1] * a[5]) / den)
            g.append(1 / den - t)
            self.slot_all_rows.append(np.arange(first, self.slot_rows[-1] + PER_SLOT))
            lbg += [0.0] * 7 + [0.0, -math.inf]
            ubg += [0.0] * 7 + [math.inf, 0.0]

    def __init__(
        self,
        problem: DesignProblem,
        slots: list[int],
        options: dict | None = None,
        lift_fixed: bool = True,
    ):
        obj = problem.objective
        self.lift_fixed = lift_fixed
        h = problem.host
        self.problem = problem
        self.bands = obj.intervals
        self.slots = list(slots)
        self.f_host = math.sqrt(h.stiffness / h.mass) / TWO_PI
        zeta_h = h.damping / (2 * math.sqrt(h.stiffness * h.mass))
        self.fixed_hz = np.unique(
            np.concatenate([obj.grid_hz(), *[np.array(b) for b in self.bands]])
        )
        nvar, ns, nf = len(problem.variables), sum(slots), len(self.fixed_hz)
        na = len(problem.specs)
        self.nvar, self.ns, self.nf = nvar, ns, nf
        s, t, u = cs.SX.sym("s", nvar), cs.SX.sym("t"), cs.SX.sym("u", ns)
        za, ze = cs.SX.sym("za", 6, ns), cs.SX.sym("ze", 2, nf if lift_fixed else 0)
        tt = cs.SX.sym("tt", na, 6 * ns)
        mu, zeta, gr = _ratios(problem, s)
        g, lbg, ubg = [], [], []
        self.band_of = np.array([b for b, n in enumerate(slots) for _ in range(n)], dtype=int)
        self.slot_rows = []  # first row of each slot's PER_SLOT constraints
        self.slot_all_rows = []  # all its rows, its transmissibilities' first
        ratios = (mu, zeta, gr, zeta_h)
        self._add_slot_rows(g, lbg, ubg, (t, u, za, tt), ratios, na)
        # T rational here, not lifted: lifted, the extra variables made IPOPT's linear
        # algebra cost more than the smaller Hessian saved (6.0 s against 3.3 s, N = 16)
        rows = _fixed_rows(zeta_h, mu, zeta, gr, self.fixed_hz / self.f_host, t, ze)
        g.append(rows)
        per = 3 if lift_fixed else 1
        lbg += ([0.0, 0.0, -math.inf] if lift_fixed else [-math.inf]) * nf
        ubg += [0.0] * (per * nf)
        self.order_index = sum(x.numel() for x in g)
        self.order_pairs = [j for j in range(ns - 1) if self.band_of[j] == self.band_of[j + 1]]
        for j in self.order_pairs:  # slots ordered within a band: distinct peaks
            g.append(u[j + 1] - u[j])
            lbg.append(1e-9)
            ubg.append(math.inf)
        self.budget_index = None
        if problem.budget is not None:
            self.budget_index = sum(x.numel() for x in g)
            g.append(cs.sum1(mu))
            lbg.append(-math.inf)
            ubg.append(problem.budget.limit)
        x = cs.vertcat(s, t, u, cs.vec(za), cs.vec(ze), cs.vec(tt))
        self.n_aux = x.numel() - nvar - 1 - ns
        base, tt0 = nvar + 1 + ns, nvar + 1 + 7 * ns + ze.numel()
        self.slot_vars = [
            np.concatenate(
                [[nvar + 1 + j], base + 6 * j + np.arange(6), tt0 + 6 * na * j + np.arange(6 * na)]
            )
            for j in range(ns)
        ]
        opts = dict(DEFAULT_OPTIONS)
        # short rounds: a slot per peak only helps once the peak exists, so re-seeding
        # after ROUND_ITERATIONS steps (from a far start, peaks appear as the damping
        # falls) halved the iterations for 16 absorbers (589 against 1261)
        opts["ipopt.max_iter"] = ROUND_ITERATIONS
        opts.update(options or {})
        nlp = {"x": x, "f": t, "g": cs.vertcat(*g)}
        self.solver = cs.nlpsol("hinf_tracked", "ipopt", nlp, opts)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)

    def slot_hz(self, u: np.ndarray) -> np.ndarray:
        """The slots' frequencies (Hz) at positions ``u``.

        Parameters
        ----------
        u : numpy.ndarray
            Each slot's position in its band, 0 at the low end and 1 at the high end, shape
            ``(n_slots,)``.

        Returns
        -------
        numpy.ndarray
            The frequencies, Hz, shape ``(n_slots,)``.
        """
        lo = np.array([self.bands[b][0] for b in self.band_of])
        hi = np.array([self.bands[b][1] for b in self.band_of])
        return lo + (hi - lo) * u

    def auxiliary(self, s0, u0) -> np.ndarray:
        """The lifted variables ``(za, ze, tt)`` consistent with a design and slot positions.

        Parameters
        ----------
        s0 : array_like
            The scaled design, shape ``(n_var,)``.
        u0 : numpy.ndarray
            The slots' positions in their bands, shape ``(n_slots,)``.

        Returns
        -------
        numpy.ndarray
            The lifted ``Z/k`` and its derivatives at each slot, ``Z/k`` at each fixed point
            (if lifted) and every absorber's transmissibilities at each slot, in the order of
            ``x`` (``n_aux`` values, dimensionless).
        """
        mu, zeta, gr = _ratios(self.problem, np.asarray(s0, dtype=float))
        h = self.problem.host
        zeta_h = h.damping / (2 * math.sqrt(h.stiffness * h.mass))
        r_slot, r_fix = self.slot_hz(u0) / self.f_host, self.fixed_hz / self.f_host
        tt = [transmissibilities(zeta, gr, r) for r in r_slot]  # (6, na) each
        tg = [transmissibilities(zeta, gr, r)[:2] for r in r_fix]
        za = [
            np.array(
                _host_stiffness(zeta_h, r, mu, (c[0], c[1]), (c[2], c[3]), (c[4], c[5])),
                dtype=float,
            )
            for r, c in zip(r_slot, tt, strict=True)
        ]
        ze = [
            np.array(_host_stiffness(zeta_h, r, mu, (c[0], c[1])), dtype=float)
            for r, c in zip(r_fix, tg, strict=True)
        ]
        # tt is (absorbers, 6 per slot), stored by columns
        tt_x = np.concatenate([c.T for c in tt], axis=1).ravel(order="F") if tt else []
        ze_x = np.ravel(ze) if self.lift_fixed else np.zeros(0)
        return np.concatenate([np.ravel(za), ze_x, tt_x])

    def seeds(self, peaks_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Slot positions for the interior peaks, and which slots are in use.

        Each band's peaks take its first slots in order; its spare slots are parked between its
        last peak and its high end.

        Parameters
        ----------
        peaks_hz : numpy.ndarray
            Peak frequencies of the design, Hz (those strictly inside a band are used).

        Returns
        -------
        u : numpy.ndarray
            Every slot's position in its band, in ``[0, 1]``, shape ``(n_slots,)``.
        used : numpy.ndarray
            Whether each slot holds a peak, bool, shape ``(n_slots,)``.
        """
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
        """One IPOPT solve from a design, an epigraph level and slot positions.

        The slots not ``used`` are fixed, their constraints off.

        Parameters
        ----------
        s0 : array_like
            The scaled start design, shape ``(n_var,)``.
        t0 : float
            The start epigraph level: the squared peak amplification ``(|X| k / F)^2``.
        u0 : numpy.ndarray
            The slots' start positions in their bands, shape ``(n_slots,)``.
        used : numpy.ndarray
            The slots in play, bool, shape ``(n_slots,)``.
        lam : object, optional
            Not read (no warm-start multipliers).

        Returns
        -------
        dict
            ``s`` (the scaled design), ``t`` (the level reached), ``lam_x`` (design first),
            ``lam_g``, ``blocking`` (the largest stationarity multiplier of a used slot),
            ``success``, ``status`` (IPOPT's) and ``iterations``.
        """
        x0 = np.concatenate([s0, [t0], u0, self.auxiliary(s0, u0)])
        n_aux = self.n_aux
        lbx = np.concatenate(
            [np.zeros(self.nvar), [0.0], np.where(used, 0.0, u0), np.full(n_aux, -math.inf)]
        )
        ubx = np.concatenate(
            [np.ones(self.nvar), [math.inf], np.where(used, 1.0, u0), np.full(n_aux, math.inf)]
        )
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        for j in np.flatnonzero(~used):  # a spare slot: its variables fixed, rows free
            # (inert: lifted values of a spare slot near a resonance are large, and kept
            # live they sent the beam_robust study's solves astray)
            lbx[self.slot_vars[j]] = ubx[self.slot_vars[j]] = x0[self.slot_vars[j]]
            lbg[self.slot_all_rows[j]], ubg[self.slot_all_rows[j]] = -math.inf, math.inf
        order_rows = self.order_index + np.arange(len(self.order_pairs))
        off = np.array([not (used[j] and used[j + 1]) for j in self.order_pairs], dtype=bool)
        lbg[order_rows[off]] = -math.inf
        r = self.solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        st = self.solver.stats()
        x = np.array(r["x"]).ravel()
        lam_g = np.array(r["lam_g"]).ravel()
        stat = lam_g[np.array(self.slot_rows, dtype=int) + 6] if self.ns else np.zeros(0)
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
    """Slots per band: one per mode (host + absorbers), the most maxima a band can hold.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF ``hinf`` problem.

    Returns
    -------
    list of int
        ``N + 1`` for each of the objective's bands.
    """
    return [len(problem.specs) + 1] * len(problem.objective.intervals)


def solve_tracked(
    problem: DesignProblem,
    x0,
    options: dict | None = None,
    max_rounds: int = 20,
    deadline: float = math.inf,
):
    """Local-reduction solve of a ``hinf`` problem from the scaled start ``x0``.

    Each round seeds the slots at the design's true peaks, solves, and checks the peak on
    the objective's fine grid; it stops when the true peak is within the objective's
    ``rtol`` of ``t`` and no slot holds the design back.

    Parameters
    ----------
    problem : DesignProblem
        A 1-DOF ``hinf`` problem of TMD absorbers.
    x0 : array_like
        The scaled start, shape ``(n_var,)``.
    options : dict, optional
        Extra ``nlpsol`` options.
    max_rounds : int, optional
        Most rounds (solves), default 20.
    deadline : float, optional
        A `time.perf_counter` value (s) after which no round starts; the status says so.

    Returns
    -------
    nlp : TrackedNLP
        The reduced NLP.
    result : dict or None
        The last round's result (`TrackedNLP.solve`): the design ``s``, level ``t``,
        multipliers ``lam_x`` (design first) and ``lam_g``.
    ok : bool
        Whether the tracking converged.
    status : str
        IPOPT's status, or why it stopped.
    iterations : int
        IPOPT iterations over every round.
    extra : dict
        ``refinement_rounds``, ``engine``, ``epigraph_value`` (the peak amplification,
        dimensionless) and ``peak_slots``.
    """
    obj = problem.objective
    host = problem.host
    nlp = TrackedNLP(
        problem, slot_counts(problem), options, lift_fixed=len(problem.specs) >= MIN_LIFTED
    )
    s = np.asarray(x0, dtype=float)
    iterations, ok, status, r = 0, False, "peak tracking did not converge", None
    rounds = 0
    fp, ap = obj.peaks(host, problem.absorbers_at(s))
    for rounds in range(1, max_rounds + 1):
        u0, used = nlp.seeds(fp)
        r = nlp.solve(s, float(ap.max()) ** 2, u0, used)  # from the design's true level
        iterations += r["iterations"]
        if not r["success"] and r["status"] not in (
            "Infeasible_Problem_Detected",
            "Maximum_Iterations_Exceeded",
        ):
            status = r["status"]
            break
        s = np.clip(r["s"], 0.0, 1.0)
        fp, ap = obj.peaks(host, problem.absorbers_at(s))  # checks and seeds the next round
        exact = float(ap.max()) ** 2 <= r["t"] * (1 + obj.rtol)
        if r["success"] and exact and r["blocking"] <= BLOCKING * (1 + abs(r["t"])):
            ok, status = True, r["status"]
            break
        status = f"hinf peak tracking not converged after {rounds} solves ({r['status']})"
        if time.perf_counter() > deadline:
            status = f"hinf peak tracking stopped at its time cap after {rounds} solves"
            break
    extra = {
        "refinement_rounds": rounds,
        "engine": "peak tracking",
        "epigraph_value": math.sqrt(max(r["t"], 0.0)) if r else math.nan,
        "peak_slots": int(nlp.ns),
    }
    return nlp, r, ok, status, iterations, extra
