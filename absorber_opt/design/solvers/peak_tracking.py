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
the absorbers, each absorber's transmissibility ``T = N/D`` (and its derivatives) a
rational expression of its own variables and the slot's frequency. The rows' Hessian is
then block-diagonal per absorber (bordered by the slot's position), and the KKT system
small: for 32 absorbers 448 variables and 510 rows. Lifting every absorber's ``T, T', T''``
at each slot too (tied by the polynomials ``T D = N`` and derivatives) made each row
smaller but the system 15 times larger (6.8k variables), its factorisations most of the
time: 50 ms an iteration against 28 ms (and 12.7 against 15.5 s for 32 absorbers, the
rounds otherwise alike). The cost per iteration is O(N^2) (N + 1 peaks, each a sum over N
absorbers) plus IPOPT's linear algebra; see `absorber_opt.bench.nabs`.

Built by blocks: each row shape (a band's slots, the fixed points, the order and budget
rows) is one small SX Function, differentiated once and mapped over its instances in an
MX NLP whose ``jac_g`` and ``hess_lag`` are assembled from those blocks (`_Block`): the
build of 16 absorbers went from 1.9 s to 0.14 s CPU (32: 7.9 s to 0.34 s), the optima unchanged.
From ``MIN_CHAINED`` absorbers on a slot's Hessian is chained by hand through the sums over
the absorbers that its rows are linear in (`TrackedNLP._slot_derivatives`), 40 % fewer
instructions than CasADi's AD of the whole rows.
"""

from __future__ import annotations

import functools
import math
import time

import casadi as cs
import numpy as np

from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.solvers.base import DEFAULT_OPTIONS, over_budget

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
#: a slot's Hessian by the chain rule through its sums (`TrackedNLP._slot_derivatives`)
#: from this many absorbers on: it costs ~20 ms more to build than CasADi's AD (about
#: 0.02 s against 0.002 s for one absorber) and saves 40 % of the slot Hessian's
#: instructions, which pays from about 8 absorbers (32: 3.8 to 4.2 s CPU before, 3.1 to 3.5 after)
MIN_CHAINED = 12
#: IPOPT iterations per round (see TrackedNLP)
ROUND_ITERATIONS = 60
#: IPOPT's failures after which tracking goes on to another round
ROUND_GOES_ON = ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded")
#: IPOPT's options of every round, which starts from the last round's design (the first
#: from the mean-square optimum, many of its variables at their bounds): IPOPT's cold
#: start (barrier 0.1, variables pushed 1e-2 off their bounds) threw that design away:
#: for 32 absorbers a round started 2e-8 off the optimum climbed from t = 19.42 to 26 and
#: spent its 100 iterations coming back (34 iterations warm), so every round stopped short
#: and the rounds cycled (1772 iterations, or a failure, by the host damping's seventh
#: digit). The first round warm too, from a barrier of 1e-4 (1e-6 or 1e-2 took more
#: iterations, and 1e-2 another optimum for 16 absorbers), and 60 iterations a round:
#: 32 absorbers in 243 iterations (412 with a cold first round, 100 a round)
WARM_OPTIONS = {
    "ipopt.mu_init": 1e-4,
    "ipopt.bound_push": 1e-8,
    "ipopt.bound_frac": 1e-8,
    "ipopt.slack_bound_push": 1e-8,
    "ipopt.slack_bound_frac": 1e-8,
}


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


def _inverse_sums(mu, zeta, g, r) -> tuple:
    """``sum(mu E)``, ``sum(mu E')``, ``sum(mu E'')`` (re, im), ``E = 1/D`` and its
    ``r``-derivatives, ``D = g^2 - r^2 + 2 i zeta g r``, as expressions (SX) of the
    absorbers' mass ratios ``mu``, damping ratios ``zeta`` and tunings ``g`` (columns).

    Why ``1/D``: ``T = N/D = 1 + r^2/D`` (``N = D + r^2``), so ``r^2 T`` and its derivatives
    are polynomials in ``r`` times these three sums, and each absorber's share is one
    complex reciprocal and two products (``E' = -E^2 D'``, ``E'' = 2 E^2 - 2 E E' D'``):
    fewer operations per absorber than ``N/D`` and its quotient rule, in the rows and in
    their Jacobian (-29 %) and Hessian (-22 %) for 32 absorbers.
    """
    zg = zeta * g
    dr_, di = g * g - r * r, 2 * r * zg
    inv = 1 / (dr_ * dr_ + di * di)
    er, ei = dr_ * inv, -di * inv  # E
    pr, pi = -2 * r, 2 * zg  # D'
    e2r, e2i = er * er - ei * ei, 2 * er * ei  # E^2
    e1r, e1i = e2i * pi - e2r * pr, -(e2r * pi + e2i * pr)  # E' = -E^2 D'
    qr, qi = er * e1r - ei * e1i, er * e1i + ei * e1r  # E E'
    e3r = 2 * (e2r - (qr * pr - qi * pi))  # E'' = 2 E^2 - 2 E E' D'
    e3i = 2 * (e2i - (qr * pi + qi * pr))
    return tuple(cs.dot(mu, v) for v in (er, ei, e1r, e1i, e3r, e3i))


def _slot_stiffness(zeta_h, r, mu, zeta, g) -> list:
    """``Z/k`` (re, im) and its two ``r``-derivatives at ratio ``r`` as expressions (SX),
    ``Z/k = 1 - r^2 + 2 i zeta_h r - r^2 sum(mu T)`` with ``r^2 T = r^2 + r^4 E``: the
    values of `_host_stiffness` from the sums of `_inverse_sums`."""
    return _stiffness_from_sums(zeta_h, r, cs.sum1(mu), _inverse_sums(mu, zeta, g, r))


def _stiffness_from_sums(zeta_h, r, m, p) -> list:
    """`_slot_stiffness` from the total mass ratio ``m`` and the six sums ``p`` of
    `_inverse_sums` (linear in both: the Hessian of the slot rows in them is zero)."""
    p0r, p0i, p1r, p1i, p2r, p2i = p
    r2 = r * r
    r3, r4 = r2 * r, r2 * r2
    return [
        1 - r2 - r2 * m - r4 * p0r,
        2 * zeta_h * r - r4 * p0i,
        -2 * r - 2 * r * m - 4 * r3 * p0r - r4 * p1r,
        2 * zeta_h - 4 * r3 * p0i - r4 * p1i,
        -2 - 2 * m - 12 * r2 * p0r - 8 * r3 * p1r - r4 * p2r,
        -12 * r2 * p0i - 8 * r3 * p1i - r4 * p2i,
    ]


def _cmul(a, b) -> tuple:
    """The product of two complex numbers held as (re, im) pairs (numbers or SX)."""
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def _inverse_derivatives(zeta, g, r) -> tuple:
    """Per absorber, ``e_j = d^j E / dr^j`` (``E = 1/D``, j = 0, 1, 2) and their first and
    second partial derivatives in ``x = (zeta, g, r)``, by the chain rule through
    ``D = g^2 - r^2 + 2 i zeta g r`` and ``B = dD/dr``, both polynomials: ``e_0 = E``,
    ``e_1 = -B E^2``, ``e_2 = 2 B^2 E^3 + 2 E^2`` (complex pairs of SX columns).

    Returns
    -------
    tuple
        ``(e, e_d, e_b, e_dd, e_db, e_bb, d_x, b_x, d_xy, b_xy)``: ``e[j]`` and its
        partials in ``D`` and ``B``; the partials of ``D`` and ``B`` in ``x`` (three
        each) and their second partials (dicts keyed by index pairs, zero ones left out).
    """
    zg = zeta * g
    dr_, di = g * g - r * r, 2 * r * zg
    inv = 1 / (dr_ * dr_ + di * di)
    e1_ = (dr_ * inv, -di * inv)  # E
    b = (-2 * r, 2 * zg)  # B = D'
    e2_ = _cmul(e1_, e1_)
    e3_ = _cmul(e2_, e1_)
    e4_ = _cmul(e3_, e1_)
    b2 = _cmul(b, b)
    be2, be3, be4 = _cmul(b, e2_), _cmul(b, e3_), _cmul(b, e4_)
    b2e3, b2e4, b2e5 = _cmul(b2, e3_), _cmul(b2, e4_), _cmul(b2, _cmul(e4_, e1_))
    sc = lambda c, *ts: tuple(sum(k * t[i] for k, t in zip(c, ts, strict=True)) for i in (0, 1))  # noqa: E731
    zero = (0, 0)
    e = [e1_, sc((-1,), be2), sc((2, 2), b2e3, e2_)]
    e_d = [sc((-1,), e2_), sc((2,), be3), sc((-6, -4), b2e4, e3_)]
    e_b = [zero, sc((-1,), e2_), sc((4,), be3)]
    e_dd = [sc((2,), e3_), sc((-6,), be4), sc((24, 12), b2e5, e4_)]
    e_db = [zero, sc((2,), e3_), sc((-12,), be4)]
    e_bb = [zero, zero, sc((4,), e3_)]
    d_x = [(0, 2 * g * r), (2 * g, 2 * zeta * r), b]
    b_x = [(0, 2 * g), (0, 2 * zeta), (-2, 0)]
    d_xy = {(0, 1): (0, 2 * r), (0, 2): (0, 2 * g), (1, 1): (2, 0), (1, 2): (0, 2 * zeta)}
    d_xy[2, 2] = (-2, 0)
    b_xy = {(0, 1): (0, 2)}
    return e, e_d, e_b, e_dd, e_db, e_bb, d_x, b_x, d_xy, b_xy


def _re_sum(*pairs) -> object:
    """The real part of the sum of products of complex pairs ``(a, b)``."""
    return sum(a[0] * b[0] - a[1] * b[1] for a, b in pairs)


def _weighted(gam: list, parts: list) -> tuple:
    """``sum_j gam_j p_j`` for complex weights ``gam`` and complex terms ``parts``."""
    out = [_cmul(w, p) for w, p in zip(gam, parts, strict=True)]
    return (sum(o[0] for o in out), sum(o[1] for o in out))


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


def _fixed_point(zeta_h: float, mu, zeta, g, r, t, ze) -> cs.SX:
    """The epigraph rows at one fixed frequency ratio ``r``: with lifted ``Z/k`` (``ze``,
    two values) ``ze - Z = 0`` (re, im) and ``1/|ze|^2 - t <= 0``, in that order;
    without (``ze`` empty) only ``1/|Z|^2 - t <= 0``."""
    r2 = r * r
    dr_, di = g * g - r2, 2 * r * (zeta * g)
    inv = 1 / (dr_ * dr_ + di * di)  # r^2 T = r^2 + r^4 / D, see _inverse_sums
    r4 = r2 * r2
    z0 = 1 - r2 - r2 * cs.sum1(mu) - r4 * cs.dot(mu, dr_ * inv)
    z1 = 2 * zeta_h * r + r4 * cs.dot(mu, di * inv)
    if ze.numel() == 0:
        return 1 / (z0 * z0 + z1 * z1) - t
    return cs.vertcat(ze[0] - z0, ze[1] - z1, 1 / (ze[0] * ze[0] + ze[1] * ze[1]) - t)


def _slot_sums_derivatives(zeta, g, r, jo, ho, lam) -> dict:
    """Per absorber, the derivatives in ``x = (zeta, g, r)`` of two weighted sums of its
    terms ``e`` (`_inverse_derivatives`): ``psi = sum_c (dL/dP_c) e_c`` (``L`` the
    multipliers times the rows, ``P`` the sums of `_inverse_sums`) to second order and
    ``phi = sum_c (d^2 L/dr dP_c) e_c`` to first.

    Parameters
    ----------
    zeta, g, r :
        The absorbers' damping ratios and tunings (SX columns), the frequency ratio.
    jo, ho : casadi.SX
        The Jacobian of the rows in ``y = (za, t, r, m, p)`` and the Hessian of ``lam``
        times them.
    lam : casadi.SX
        The rows' multipliers.

    Returns
    -------
    dict
        ``psi_x[x]``, ``psi_xy[x, y]`` (``x <= y``), ``phi`` and ``phi_x[x]``.
    """
    e, e_d, e_b, e_dd, e_db, e_bb, d_x, b_x, d_xy, b_xy = _inverse_derivatives(zeta, g, r)
    gam, eta = cs.mtimes(lam.T, jo[:, 9:15]), ho[7, 9:15]
    wts = [(gam[2 * j], -gam[2 * j + 1]) for j in range(3)]  # Re(w e) = gam . (re, im)
    ets = [(eta[2 * j], -eta[2 * j + 1]) for j in range(3)]
    o_d, o_b = _weighted(wts, e_d), _weighted(wts, e_b)
    o_dd, o_db, o_bb = _weighted(wts, e_dd), _weighted(wts, e_db), _weighted(wts, e_bb)
    t_d, t_b = _weighted(ets, e_d), _weighted(ets, e_b)
    # U_x = psi's D-row of the second derivatives times D_x, V_x its B-row
    u_x, v_x = [], []
    for x in range(3):
        a, b = _cmul(o_dd, d_x[x]), _cmul(o_db, b_x[x])
        u_x.append((a[0] + b[0], a[1] + b[1]))
        a, b = _cmul(o_db, d_x[x]), _cmul(o_bb, b_x[x])
        v_x.append((a[0] + b[0], a[1] + b[1]))
    psi_xy = {}
    for x in range(3):
        for y in range(x, 3):
            terms = [(u_x[x], d_x[y]), (v_x[x], b_x[y])]
            if (x, y) in d_xy:
                terms.append((o_d, d_xy[x, y]))
            if (x, y) in b_xy:
                terms.append((o_b, b_xy[x, y]))
            psi_xy[x, y] = _re_sum(*terms)
    return {
        "psi_x": [_re_sum((o_d, d_x[x]), (o_b, b_x[x])) for x in range(3)],
        "psi_xy": psi_xy,
        "phi": _re_sum(*[(w, c) for w, c in zip(ets, e, strict=True)]),
        "phi_x": [_re_sum((t_d, d_x[x]), (t_b, b_x[x])) for x in range(3)],
    }


def _hessian_entries(ho, d: dict, where: list, nvar: int, w: float, mu) -> cs.SX:
    """The upper triangle of a slot's Hessian of the multipliers times its rows in
    ``(s, t, u, za)``: per absorber ``mu psi`` (its ``P`` enter the rows linearly), the
    border in ``u`` through ``r``, and ``za``'s own block."""
    rows, cols, vals = [], [], []

    def put(a, b, v):
        rows.append(a)
        cols.append(b)
        vals.append(v)

    px, pxy, ur = d["psi_x"], d["psi_xy"], nvar + 1
    for v1, (i, q1, s1) in enumerate(where):
        for v2 in range(v1, nvar):
            i2, q2, s2 = where[v2]
            if i2 != i or q1 + q2 == 0:
                continue
            lo_q, hi_q = min(q1, q2), max(q1, q2)
            h = px[hi_q - 1][i] if lo_q == 0 else mu[i] * pxy[lo_q - 1, hi_q - 1][i]
            put(v1, v2, s1 * s2 * h)
        if q1 == 0:
            own = px[2][i] + d["phi"][i] + ho[7, 8]
        else:
            own = mu[i] * (pxy[q1 - 1, 2][i] + d["phi_x"][q1 - 1][i])
        put(v1, ur, w * s1 * own)
    rr = cs.dot(mu, pxy[2, 2] + 2 * d["phi_x"][2]) + ho[7, 7]
    put(ur, ur, w * w * rr)
    for k in range(6):
        for m in range(k, 6):
            put(ur + 1 + k, ur + 1 + m, ho[k, m])
    n = nvar + 8
    sp, mapping = cs.Sparsity.triplet(n, n, rows, cols, True)
    nz = [None] * sp.nnz()
    for j, v in zip(mapping, vals, strict=True):
        nz[j] = v
    return cs.SX(sp, cs.vertcat(*nz))


class _Block:
    """``K`` instances of one row shape in the NLP: the rows as an SX Function of its
    variables, differentiated once and mapped over the instances (the slots of a band,
    the fixed points), called on the NLP's MX variables.

    Why: built as one SX graph and differentiated whole by CasADi, the NLP's Jacobian
    and Hessian cost that graph times their colours, 1.25 s of a 2.2 s solve for 16
    absorbers; the same blocks inlined into SX still took 0.85 s to build, and as MX
    calls 0.14 s, at about the same cost per iteration (Hessian 2.6 ms against 2.2 ms).

    Parameters
    ----------
    rows : casadi.Function or tuple
        One instance's rows from its variables (inputs, vectorised in order: their
        positions in ``x`` must increase) and then its parameters; or what
        `block_functions` made of them.
    args : list
        The arguments of the instances, each horizontally stacked over them (or shared).
    idx : numpy.ndarray
        The positions in ``x`` of each instance's variables, shape ``(K, n_local)``.
    n_vars : int
        How many of ``rows``' inputs are variables.
    """

    def __init__(self, rows, args: list, idx: np.ndarray, n_vars: int):
        funs = rows if isinstance(rows, tuple) else block_functions(rows, n_vars)
        k = idx.shape[0]
        mapped = [f.map(k) if k > 1 else f for f in funs]
        self.args, self.idx, self.n_rows = args, idx, funs[0].numel_out(0)
        self.g = cs.vec(mapped[0](*args))
        # the Jacobian's Function gives the rows too: nlp_jac_g takes them from there, not
        # from a second evaluation of the rows (2.9k of the 14k SX instructions of a slot)
        jac, g = mapped[1](*args)
        self.jac, self.g_jac = jac, cs.vec(g)
        self._hess = mapped[2]

    def hess(self, lam: cs.MX) -> cs.MX:
        """The upper triangles of the instances' Hessians of ``lam . rows`` in their
        variables, side by side (``lam``: the block's multipliers, instance by instance)."""
        return self._hess(*self.args, cs.reshape(lam, self.n_rows, self.idx.shape[0]))


def block_functions(rows: cs.Function, n_vars: int) -> tuple:
    """A `_Block`'s rows differentiated: ``(rows, jacobian, hessian)``, the last two
    Functions of ``rows``' inputs (and the rows' multipliers) giving the Jacobian in its
    first ``n_vars`` inputs (and the rows, its second output) and the upper triangle of
    the exact Hessian of the multipliers times the rows (every row: a modal host's tracked
    peaks keep their derivative rows, see
    ``absorber_opt.design.modal_problem._peak_function``). A caller that builds the same
    rows again (a modal host's next round) passes them back to `_Block` as they are.

    Parameters
    ----------
    rows : casadi.Function
        One instance's rows (SX), its variables first.
    n_vars : int
        How many of its inputs are variables.

    Returns
    -------
    tuple of casadi.Function
    """
    loc = rows.sx_in()
    z = cs.vertcat(*[cs.vec(v) for v in loc[:n_vars]])
    g = rows(*loc)
    lam = cs.SX.sym("lam", g.numel())
    jac = cs.Function(rows.name() + "_jac", loc, [cs.jacobian(g, z), g])
    lag = cs.dot(lam, g)
    hess = cs.Function(rows.name() + "_hess", [*loc, lam], [cs.triu(cs.hessian(lag, z)[0])])
    return rows, jac, hess


def _assemble(rows: np.ndarray, cols: np.ndarray, vals: cs.MX, shape: tuple) -> cs.MX:
    """The sparse matrix with ``vals[i]`` at ``(rows[i], cols[i])``, duplicates summed."""
    sp, nz = cs.Sparsity.triplet(shape[0], shape[1], rows.tolist(), cols.tolist(), True)
    n = len(nz)
    add = cs.DM(cs.Sparsity.triplet(sp.nnz(), n, nz, list(range(n))), 1.0)
    return cs.MX(sp, cs.mtimes(add, vals))


def _derivatives(x: cs.MX, blocks: list) -> dict:
    """``nlpsol``'s ``jac_g`` and ``hess_lag`` assembled from blocks of rows.

    Parameters
    ----------
    x : casadi.MX
        The NLP's variables.
    blocks : list of _Block
        In the order of the constraints.

    Returns
    -------
    dict
        The options ``jac_g`` and ``hess_lag`` (the objective ``t`` is linear).
    """
    nx = x.numel()
    g = cs.vertcat(*[blk.g_jac for blk in blocks])
    p, lam_f, lam_g = cs.MX.sym("p", 0), cs.MX.sym("lam_f"), cs.MX.sym("lam_g", g.numel())
    jr, jc, jv, hr, hc, hv, first = [], [], [], [], [], [], 0
    for blk in blocks:
        n, nloc = blk.g.numel(), blk.idx.shape[1]
        r, c = (np.array(v, dtype=int) for v in blk.jac.sparsity().get_triplet())
        jr.append(first + blk.n_rows * (c // nloc) + r)
        jc.append(blk.idx[c // nloc, c % nloc])
        jv.append(cs.vec(blk.jac.nz[:]))
        h = blk.hess(lam_g[first : first + n])
        r, c = (np.array(v, dtype=int) for v in h.sparsity().get_triplet())
        hr.append(blk.idx[c // nloc, r])
        hc.append(blk.idx[c // nloc, c % nloc])
        hv.append(cs.vec(h.nz[:]))
        first += n
    jac = _assemble(np.concatenate(jr), np.concatenate(jc), cs.vertcat(*jv), (g.numel(), nx))
    hess = _assemble(np.concatenate(hr), np.concatenate(hc), cs.vertcat(*hv), (nx, nx))
    names = ["x", "p", "lam_f", "lam_g"]
    return {
        "jac_g": cs.Function("nlp_jac_g", [x, p], [g, jac], names[:2], ["g", "jac_g_x"]),
        "hess_lag": cs.Function(
            "nlp_hess_l", [x, p, lam_f, lam_g], [hess], names, ["triu_hess_gamma_x_x"]
        ),
    }


class TrackedNLP:
    """The reduced NLP for a problem with ``slots[b]`` peak slots in band ``b``, built once.

    Variables ``x = (s, t, u, za, ze)``: the scaled design, the epigraph level, each
    slot's position ``u in [0, 1]`` in its band, the lifted ``Z/k`` and its two frequency
    derivatives at each slot (``za``, six rows) and ``Z/k`` at each fixed point (``ze``).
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

    def _slot_function(self, band: tuple, na: int) -> cs.Function:
        """One slot's ``PER_SLOT`` rows in band ``band`` as a Function of ``(s, t, u, za)``
        (the design, the bound, the slot's position and its six lifted ``Z/k`` terms):
        ``Z/k`` and its two derivatives (re, im) tied to the design, stationarity,
        curvature and the epigraph.

        Parameters
        ----------
        band : tuple of float
            The band's ends, Hz.
        na : int
            Number of absorbers.
        """
        sym = cs.SX.sym
        syms = (sym("s", self.nvar), sym("t"), sym("u"), sym("za", 6))
        s, t, u, za = syms
        mu, zeta, gr = _ratios(self.problem, s)
        lo, hi = band
        w = (hi - lo) / self.f_host  # d/du = w d/dr
        r = (lo + (hi - lo) * u) / self.f_host
        # the transmissibilities rational in the design (Z/k lifted): each absorber's
        # terms depend on its own variables and r only, so the rows' Hessian is
        # block-diagonal per absorber (and u); lifted too, the 6 N T-terms per slot made
        # IPOPT's KKT system 15 times larger (6.8k against 450 rows for 32 absorbers)
        z = _slot_stiffness(self.zeta_h, r, mu, zeta, gr)
        return cs.Function("hinf_slot", list(syms), [cs.vertcat(*self._slot_rows(z, za, t, w))])

    def _slot_rows(self, z: list, za, t, w: float) -> list:
        """A slot's rows from ``Z/k`` and its derivatives ``z`` (re, im), the lifted ``za``,
        the level ``t`` and ``w = dr/du``."""
        # derivatives lifted per self.h (see __init__), the k-th derivative rows times h^k
        h = self.h
        a = [za[i] / h ** (i // 2) for i in range(6)]
        g = [(a[i] - z[i]) * h ** (i // 2) for i in range(6)]
        den = a[0] * a[0] + a[1] * a[1]
        g.append(w * (a[0] * a[2] + a[1] * a[3]) / den)  # (d ln|Z|^2/du) / 2
        g.append(w * w * (a[2] * a[2] + a[3] * a[3] + a[0] * a[4] + a[1] * a[5]) / den)
        g.append(1 / den - t)
        return g

    def _slot_derivatives(self, band: tuple, rows: cs.Function) -> tuple:
        """A slot's ``(rows, jacobian, hessian)`` as `block_functions` gives them (same
        inputs, outputs and sparsity), the derivatives by the chain rule through the sums
        of `_inverse_sums` (`_slot_sums_derivatives`) in place of CasADi's AD of the whole
        rows.

        Why: the rows depend on each absorber through ``E = 1/D`` and its ``r``-derivatives,
        analytic in ``D`` and ``dD/dr``, polynomials; AD of the real arithmetic took 750 SX
        instructions per absorber for the Hessian, 340 for the Jacobian (32 absorbers).

        Parameters
        ----------
        band : tuple of float
            The band's ends, Hz.
        rows : casadi.Function
            The slot's rows (`_slot_function`), whose Jacobian and Hessian these are.
        """
        loc = rows.sx_in()
        s, t, u, za = loc
        nvar = self.nvar
        mu, zeta, gr = _ratios(self.problem, s)
        lo, hi = band
        w = (hi - lo) / self.f_host
        r = (lo + (hi - lo) * u) / self.f_host
        # the rows as a Function of y = (za, t, r, m, p): small, differentiated by AD
        ys = cs.SX.sym("y", 15)
        zs = _stiffness_from_sums(self.zeta_h, ys[7], ys[8], [ys[9 + i] for i in range(6)])
        go = cs.vertcat(*self._slot_rows(zs, ys[:6], ys[6], w))
        lam = cs.SX.sym("lam", go.numel())
        outer = cs.Function(
            "outer", [ys, lam], [cs.jacobian(go, ys), cs.hessian(cs.dot(lam, go), ys)[0]]
        )
        y = cs.vertcat(za, t, r, cs.sum1(mu), *_inverse_sums(mu, zeta, gr, r))
        jo, ho = outer(y, lam)
        d = _slot_sums_derivatives(zeta, gr, r, jo, ho, lam)
        g = rows(*loc)
        z = cs.vertcat(*[cs.vec(v) for v in loc])
        hess = _hessian_entries(ho, d, self._variable_map(), nvar, w, mu)
        hess = cs.project(hess, cs.triu(cs.jacobian_sparsity(cs.gradient(cs.dot(lam, g), z), z)))
        # the Jacobian by AD: the chain rule through P took more instructions (12.7k
        # against 11.6k for 32 absorbers)
        return (
            rows,
            cs.Function(rows.name() + "_jac", loc, [cs.jacobian(g, z), g]),
            cs.Function(rows.name() + "_hess", [*loc, lam], [hess]),
        )

    def _variable_map(self) -> list | None:
        """Per design variable ``(absorber, quantity index, d quantity / d s)``, quantity 0
        the mass ratio, 1 the damping ratio, 2 the tuning over the host's frequency; None
        if a variable is another quantity."""
        names = {"mass_ratio": 0, "damping_ratio": 1, "tuning_hz": 2}
        out = []
        for v in self.problem.variables:
            if v.quantity not in names:
                return None
            q = names[v.quantity]
            out.append((v.absorber, q, (v.high - v.low) / (self.f_host if q == 2 else 1.0)))
        return out

    def _blocks(self, syms: tuple, na: int, lbg: list, ubg: list) -> list:
        """The NLP's rows as `_Block`s, in order: each band's slots, the fixed epigraph
        points, then the slots' order and the mass budget (bounds appended to ``lbg``,
        ``ubg``; the rows' positions recorded).

        Parameters
        ----------
        syms : tuple of casadi.MX
            The NLP's variables ``(s, t, u, za, ze)``, as matrices.
        na : int
            Number of absorbers.
        lbg, ubg : list of float
            Appended to.

        Returns
        -------
        list of _Block
        """
        s, t, u, za, ze = syms
        nvar, ns, nf = self.nvar, self.ns, self.nf
        out, per = [], PER_SLOT
        for b, band in enumerate(self.bands):
            j = np.flatnonzero(self.band_of == b)
            if not len(j):
                continue
            j0, j1 = j[0], j[-1] + 1  # a band's slots are contiguous
            args = [s, t, u[j0:j1].T, za[:, j0:j1]]
            idx = np.array([np.concatenate([np.arange(nvar + 1), self.slot_vars[k]]) for k in j])
            rows = self._slot_function(band, na)
            chained = na >= MIN_CHAINED and self._variable_map() is not None
            funs = self._slot_derivatives(band, rows) if chained else rows
            out.append(_Block(funs, args, idx, 4))
        lbg += ([0.0] * 7 + [0.0, -math.inf]) * ns
        ubg += ([0.0] * 7 + [math.inf, 0.0]) * ns
        self.slot_rows = [j * per for j in range(ns)]  # each slot's first row
        self.slot_all_rows = [j * per + np.arange(per) for j in range(ns)]  # all its rows
        # T rational here, not lifted: lifted, the extra variables made IPOPT's linear
        # algebra cost more than the smaller Hessian saved (6.0 s against 3.3 s, N = 16)
        loc = (cs.SX.sym("s", nvar), cs.SX.sym("t"), cs.SX.sym("ze", 2 if self.lift_fixed else 0))
        r = cs.SX.sym("r")
        mu, zeta, gr = _ratios(self.problem, loc[0])
        rows = _fixed_point(self.zeta_h, mu, zeta, gr, r, loc[1], loc[2])
        fix = cs.Function("hinf_fixed", [*loc, r], [rows])
        ze_at = nvar + 1 + 7 * ns + np.arange(ze.numel()).reshape(nf, -1)
        idx = np.hstack([np.tile(np.arange(nvar + 1), (nf, 1)), ze_at])
        zarg = ze if self.lift_fixed else cs.MX(0, nf)
        r_fix = cs.DM((self.fixed_hz / self.f_host).reshape(1, -1))
        out.append(_Block(fix, [s, t, zarg, r_fix], idx, 3))
        lbg += ([0.0, 0.0, -math.inf] if self.lift_fixed else [-math.inf]) * nf
        ubg += [0.0] * (rows.numel() * nf)
        self.order_index = len(lbg)
        self.order_pairs = [j for j in range(ns - 1) if self.band_of[j] == self.band_of[j + 1]]
        sl, ul = cs.SX.sym("s", nvar), cs.SX.sym("u", ns)
        g = [ul[j + 1] - ul[j] for j in self.order_pairs]  # slots ordered: distinct peaks
        lbg += [1e-9] * len(g)
        ubg += [math.inf] * len(g)
        self.budget_index = None
        if self.problem.budget is not None:
            self.budget_index = len(lbg)
            g.append(cs.sum1(_ratios(self.problem, sl)[0]))
            lbg.append(-math.inf)
            ubg.append(self.problem.budget.limit)
        if g:
            idx = np.concatenate([np.arange(nvar), nvar + 1 + np.arange(ns)])[None, :]
            out.append(
                _Block(cs.Function("hinf_other", [sl, ul], [cs.vertcat(*g)]), [s, u], idx, 2)
            )
        return out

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
        # the lifted derivatives are in r per h, a slot's share of the bands: in r
        # itself T'' reached 2e6 against T ~ 40 for 32 absorbers (the tenth of a round's
        # steps beyond 1e4 in size, and its 100 iterations ending short: t = 20.02 against
        # 19.46 scaled from the same start)
        self.h = sum(hi - lo for lo, hi in self.bands) / self.f_host / max(sum(slots), 1)
        self.zeta_h = h.damping / (2 * math.sqrt(h.stiffness * h.mass))
        self.fixed_hz = np.unique(
            np.concatenate([obj.grid_hz(), *[np.array(b) for b in self.bands]])
        )
        nvar, ns, nf = len(problem.variables), sum(slots), len(self.fixed_hz)
        na = len(problem.specs)
        self.nvar, self.ns, self.nf = nvar, ns, nf
        nze = 2 * nf if lift_fixed else 0
        x = cs.MX.sym("x", nvar + 1 + 7 * ns + nze)
        s, t, u, za, ze = cs.vertsplit(x, np.cumsum([0, nvar, 1, ns, 6 * ns, nze]).tolist())
        za, ze = cs.reshape(za, 6, ns), cs.reshape(ze, 2, nze // 2)
        self.band_of = np.array([b for b, n in enumerate(slots) for _ in range(n)], dtype=int)
        self.n_aux = x.numel() - nvar - 1 - ns
        base = nvar + 1 + ns
        self.slot_vars = [
            np.concatenate([[nvar + 1 + j], base + 6 * j + np.arange(6)]) for j in range(ns)
        ]
        lbg, ubg = [], []
        blocks = self._blocks((s, t, u, za, ze), na, lbg, ubg)
        opts = dict(DEFAULT_OPTIONS)
        # short rounds: a slot per peak only helps once the peak exists, so re-seeding
        # after ROUND_ITERATIONS steps (from a far start, peaks appear as the damping
        # falls) halved the iterations for 16 absorbers (589 against 1261)
        options = dict(options or {})
        # a user's max_iter lowers the rounds' cap, never raises it (rounds of 1000 would
        # no longer re-seed at the peaks); the total is solve_tracked's max_iterations
        cap = min(ROUND_ITERATIONS, options.pop("ipopt.max_iter", ROUND_ITERATIONS))
        opts["ipopt.max_iter"] = cap
        opts.update(_derivatives(x, blocks))
        opts.update(options)
        nlp = {"x": x, "f": t, "g": cs.vertcat(*[blk.g for blk in blocks])}
        self._cold = (nlp, opts)  # built on first use: every round starts warm now
        self._options = options
        warm = {**opts, **WARM_OPTIONS, **options}
        self.warm_solver = cs.nlpsol("hinf_tracked_warm", "ipopt", nlp, warm)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)

    @functools.cached_property
    def solver(self):
        """The same NLP's solver with IPOPT's cold start, built on first use: only a
        caller asking for ``warm=False`` needs it (5 to 7 ms of build at 16 to 32
        absorbers).

        Returns
        -------
        casadi.Function
            The ``nlpsol`` with the round options and no warm start.
        """
        nlp, opts = self._cold
        return cs.nlpsol("hinf_tracked", "ipopt", nlp, opts)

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
        """The lifted variables ``(za, ze)`` consistent with a design and slot positions.

        Parameters
        ----------
        s0 : array_like
            The scaled design, shape ``(n_var,)``.
        u0 : numpy.ndarray
            The slots' positions in their bands, shape ``(n_slots,)``.

        Returns
        -------
        numpy.ndarray
            The lifted ``Z/k`` and its derivatives at each slot (the k-th derivative in
            ``r`` times ``h^k``) and ``Z/k`` at each fixed point (if lifted), in the order of
            ``x`` (``n_aux`` values, dimensionless).
        """
        mu, zeta, gr = _ratios(self.problem, np.asarray(s0, dtype=float))
        h = self.problem.host
        zeta_h = h.damping / (2 * math.sqrt(h.stiffness * h.mass))
        r_slot, r_fix = self.slot_hz(u0) / self.f_host, self.fixed_hz / self.f_host
        tt = [transmissibilities(zeta, gr, r) for r in r_slot]  # (6, na) each
        per_h = self.h ** np.array([0, 0, 1, 1, 2, 2])  # the lifted derivatives' unit
        tg = [transmissibilities(zeta, gr, r)[:2] for r in r_fix]
        za = [
            np.array(
                _host_stiffness(zeta_h, r, mu, (c[0], c[1]), (c[2], c[3]), (c[4], c[5])),
                dtype=float,
            )
            * per_h
            for r, c in zip(r_slot, tt, strict=True)
        ]
        ze = [
            np.array(_host_stiffness(zeta_h, r, mu, (c[0], c[1])), dtype=float)
            for r, c in zip(r_fix, tg, strict=True)
        ]
        ze_x = np.ravel(ze) if self.lift_fixed else np.zeros(0)
        return np.concatenate([np.ravel(za), ze_x])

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

    def solve(self, s0, t0: float, u0, used, lam=None, warm: bool = False) -> dict:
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
        lam : dict, optional
            Resume a capped round (`_resume`): IPOPT starts from the barrier ``lam["mu"]``
            and the multipliers ``lam["lam_x"]``, ``lam["lam_g"]`` (those of a round with
            the same slots in play); default a fresh start.
        warm : bool, optional
            Start IPOPT warm (``WARM_OPTIONS``): the start is a former round's design.

        Returns
        -------
        dict
            ``s`` (the scaled design), ``t`` (the level reached), ``lam_x`` (design first),
            ``lam_g``, ``blocking`` (the largest stationarity multiplier of a used slot),
            ``success``, ``status`` (IPOPT's), ``iterations`` and ``mu`` (the last
            barrier parameter, NaN without iterations).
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
        solver = self.warm_solver if warm else self.solver
        mult = {}
        if lam is not None:  # resume a capped round: its barrier and multipliers
            solver = self._resumed(lam["mu"])
            mult = {"lam_x0": lam["lam_x"], "lam_g0": lam["lam_g"]}
        r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **mult)
        st = solver.stats()
        mus = st.get("iterations", {}).get("mu", [])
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
            "mu": float(mus[-1]) if len(mus) else math.nan,
        }

    def _resumed(self, mu: float):
        """The warm solver starting from barrier ``mu`` and given multipliers, every
        point pushed as little off its bounds as in ``WARM_OPTIONS`` (built on first use
        per ``mu``, 5 to 7 ms each).

        Parameters
        ----------
        mu : float
            IPOPT's initial barrier parameter.

        Returns
        -------
        casadi.Function
        """
        cache = self.__dict__.setdefault("_resumed_solvers", {})
        if mu not in cache:
            nlp, opts = self._cold
            resume = {
                "ipopt.mu_init": mu,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-8,
                "ipopt.warm_start_bound_frac": 1e-8,
                "ipopt.warm_start_slack_bound_push": 1e-8,
                "ipopt.warm_start_slack_bound_frac": 1e-8,
                "ipopt.warm_start_mult_bound_push": 1e-8,
            }
            cache[mu] = cs.nlpsol(
                "hinf_tracked_resumed",
                "ipopt",
                nlp,
                {**opts, **WARM_OPTIONS, **self._options, **resume},
            )
        return cache[mu]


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


def _resume(r: dict | None, used: np.ndarray, prev: np.ndarray | None) -> dict | None:
    """What a round resumes from: the barrier ``mu`` and multipliers of the last round when
    it stopped at its iteration cap with the same slots in play (else None, a fresh warm
    round).

    Why: a capped round's successor restarting from the barrier 1e-4 walked the whole
    barrier path again; for 32 absorbers the third round started 1e-7 off the optimum and
    took 51 iterations, resumed at the second round's barrier (1e-9) 4.
    """
    if r is None or prev is None or r["status"] != "Maximum_Iterations_Exceeded":
        return None
    if not np.array_equal(used, prev) or not math.isfinite(r["mu"]):
        return None
    return {"mu": r["mu"], "lam_x": r["lam_x"], "lam_g": r["lam_g"]}


def _unconverged(
    rounds: int, last: str, iterations: int, max_iterations: float, deadline: float
) -> tuple[str, bool]:
    """The status of an unconverged tracking after ``rounds`` solves, and whether to stop:
    at the time cap (``deadline``, a `time.perf_counter` value) or once the IPOPT
    iterations (its start's included) reach ``max_iterations`` (a round's own cap is at
    most ``ROUND_ITERATIONS``: without a total, ``max_iter = 2`` ran 12 resumed rounds
    and reported success)."""
    if iterations >= max_iterations:
        return over_budget(iterations, max_iterations), True
    if time.perf_counter() > deadline:
        return f"hinf peak tracking stopped at its time cap after {rounds} solves", True
    return f"hinf peak tracking not converged after {rounds} solves ({last})", False


def solve_tracked(
    problem: DesignProblem,
    x0,
    options: dict | None = None,
    max_rounds: int = 20,
    deadline: float = math.inf,
    max_iterations: float = math.inf,
    spent: int = 0,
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
    deadline, max_iterations, spent : float, optional
        A `time.perf_counter` value (s), and the user's ``max_iter`` over every round
        and the start, which took ``spent``: after either no round starts (the status
        says which), and a tracking done beyond ``max_iterations`` fails.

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
    obj, host, s = problem.objective, problem.host, np.asarray(x0, dtype=float)
    nlp = TrackedNLP(
        problem, slot_counts(problem), options, lift_fixed=len(problem.specs) >= MIN_LIFTED
    )
    iterations, rounds, ok, r, prev = 0, 0, False, None, None
    status = "peak tracking did not converge"
    fp, ap = obj.peaks(host, problem.absorbers_at(s))
    for rounds in range(1, max_rounds + 1):
        u0, used = nlp.seeds(fp)
        lam, prev = _resume(r, used, prev), used  # from the true level, warm (WARM_OPTIONS)
        r = nlp.solve(s, float(ap.max()) ** 2, u0, used, lam=lam, warm=True)
        iterations += r["iterations"]
        if not r["success"] and r["status"] not in ROUND_GOES_ON:
            status = r["status"]
            break
        s = np.clip(r["s"], 0.0, 1.0)
        fp, ap = obj.peaks(host, problem.absorbers_at(s))  # checks and seeds the next round
        exact = float(ap.max()) ** 2 <= r["t"] * (1 + obj.rtol)
        if r["success"] and exact and r["blocking"] <= BLOCKING * (1 + abs(r["t"])):
            ok, status = True, r["status"]
            break
        total = spent + iterations
        status, stop = _unconverged(rounds, r["status"], total, max_iterations, deadline)
        if stop:
            break
    if ok and spent + iterations > max_iterations:  # IPOPT itself would have stopped
        ok, status = False, over_budget(spent + iterations, max_iterations)
    value = math.sqrt(max(r["t"], 0.0)) if r else math.nan
    extra = {"refinement_rounds": rounds, "engine": "peak tracking", "epigraph_value": value}
    return nlp, r, ok, status, iterations, {**extra, "peak_slots": int(nlp.ns)}
