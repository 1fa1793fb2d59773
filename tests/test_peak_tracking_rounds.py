"""The tracked hinf rounds after the first (issue 21: 32 absorbers converged or not by
the host damping's seventh digit).

Two causes, each checked on its own: a round restarted at the last round's design
walked away from it (IPOPT's cold start), and the lifted frequency derivatives of the
transmissibilities spanned five decades. Oracles: the design's true peak on the numpy
twin's dense grid, and the transmissibilities' magnitudes.
"""

from __future__ import annotations

import numpy as np

from absorber_opt.bench.nabs import problem
from absorber_opt.design.solvers.peak_tracking import TrackedNLP, slot_counts


def test_a_round_started_at_the_optimum_stays_there():
    p = problem(4, "hinf")
    sol = p.solve("ipopt")
    assert sol.success
    s = np.clip(p.scaled_from(sol.absorbers), 0.0, 1.0)
    nlp = TrackedNLP(p, slot_counts(p))
    fp, ap = p.objective.peaks(p.host, p.absorbers_at(s))
    u, used = nlp.seeds(fp)
    cold = nlp.solve(s, float(ap.max()) ** 2, u, used)
    warm = nlp.solve(s, float(ap.max()) ** 2, u, used, warm=True)
    peak = p.objective.value(p.host, p.absorbers_at(np.clip(warm["s"], 0.0, 1.0)))
    assert warm["success"]
    assert abs(np.sqrt(warm["t"]) - peak) <= 1e-9 * peak  # the level is the true peak
    assert abs(peak - sol.objective) <= 1e-9 * peak  # and the optimum it started at
    # cold, the barrier (0.1) pushes the design off and the round walks back
    assert warm["iterations"] <= 15 < cold["iterations"]


def _z_over_k(p, s, r):
    """The host's dynamic stiffness over its stiffness at frequency ratio ``r``, numpy
    complex, from the absorbers' physical values (independent of the NLP's rows)."""
    zeta_h = p.host.damping / (2 * np.sqrt(p.host.stiffness * p.host.mass))
    f_host = np.sqrt(p.host.stiffness / p.host.mass) / (2 * np.pi)
    z = 1 - r * r + 2j * zeta_h * r
    for q in p.quantities(list(s)):
        g, zeta = q["tuning_hz"] / f_host, q["damping_ratio"]
        z -= (
            r
            * r
            * q["mass_ratio"]
            * (g * g + 2j * zeta * g * r)
            / (g * g - r * r + 2j * zeta * g * r)
        )
    return z


def test_the_lifted_derivatives_are_of_the_stiffness_size():
    p = problem(32, "hinf")
    nlp = TrackedNLP(p, slot_counts(p))
    s = np.tile([0.02, 0.025, 0.5], 32)  # light absorbers, damping ratios ~0.013
    fp, ap = p.objective.peaks(p.host, p.absorbers_at(s))
    u, used = nlp.seeds(fp)
    za = nlp.auxiliary(s, u)[: 6 * nlp.ns].reshape(nlp.ns, 6)[used]  # Z, Z', Z'' (re, im)
    big = np.abs(za).max(axis=0)
    # in r itself Z'' of these is ~1e4 against Z ~ 0.1
    assert max(big) < 100 * max(big[:2])
    # the slots' rows hold at Z/k and its r-derivatives (five-point differences), the
    # k-th scaled by h^k
    x = np.concatenate([s, [float(ap.max()) ** 2], u, nlp.auxiliary(s, u)])
    h, dr = nlp.h, 1e-5
    for j in np.flatnonzero(used):
        r = nlp.slot_hz(u)[j] / nlp.f_host
        z = np.array([_z_over_k(p, s, r + k * dr) for k in (-2, -1, 0, 1, 2)])
        d1 = np.dot([1, -8, 0, 8, -1], z) / (12 * dr)
        d2 = np.dot([-1, 16, -30, 16, -1], z) / (12 * dr * dr)
        d = [z[2], d1 * h, d2 * h * h]
        x[nlp.slot_vars[j][1:]] = np.ravel([[c.real, c.imag] for c in d])
    g = np.array(nlp.solver.get_function("nlp_g")(x, [])).ravel()
    rows = np.concatenate([nlp.slot_rows[j] + np.arange(6) for j in np.flatnonzero(used)])
    assert np.abs(g[rows]).max() <= 1e-6 * max(big)


def test_the_fixed_points_rows_hold_at_the_stiffness():
    p = problem(8, "hinf")
    nlp = TrackedNLP(p, slot_counts(p))  # 8 absorbers: Z/k lifted at the fixed points
    s = np.tile([0.3, 0.2, 0.6], 8)
    fp, ap = p.objective.peaks(p.host, p.absorbers_at(s))
    u, used = nlp.seeds(fp)
    t = float(ap.max()) ** 2
    z = np.array([_z_over_k(p, s, f / nlp.f_host) for f in nlp.fixed_hz])
    x = np.concatenate([s, [t], u, nlp.auxiliary(s, u)])
    x[nlp.nvar + 1 + 7 * nlp.ns :] = np.ravel([[c.real, c.imag] for c in z])
    g = np.array(nlp.solver.get_function("nlp_g")(x, [])).ravel()
    fixed = g[9 * nlp.ns : 9 * nlp.ns + 3 * nlp.nf].reshape(-1, 3)
    assert np.abs(fixed[:, :2]).max() <= 1e-12 * np.abs(z).max()  # ze - Z/k = 0
    np.testing.assert_allclose(fixed[:, 2], 1 / np.abs(z) ** 2 - t, rtol=1e-12, atol=1e-12 * t)


def test_a_round_after_a_capped_one_resumes_from_its_barrier(monkeypatch):
    # rounds of 12 iterations: 8 absorbers reach their optimum over several capped rounds
    from absorber_opt.design.solvers import peak_tracking as pt

    p = problem(8, "hinf")
    oracle = p.solve("ipopt")  # uncapped rounds
    x0 = p.scaled_from(oracle.absorbers) * 0.9 + 0.05  # off the optimum, inside the box
    runs = {}
    for label, resume in (("resumed", pt._resume), ("fresh", lambda *a: None)):
        monkeypatch.setattr(pt, "_resume", resume)
        _, r, ok, _, iterations, _ = pt.solve_tracked(p, x0, {"ipopt.max_iter": 12})
        assert ok
        runs[label] = iterations
        peak = p.objective.value(p.host, p.absorbers_at(np.clip(r["s"], 0.0, 1.0)))
        assert abs(peak - oracle.objective) <= 1e-9 * oracle.objective
    # a fresh round walks the barrier path from 1e-4 again after every cap
    assert runs["resumed"] < runs["fresh"]
