"""IPOPT and the exterior penalty method against closed forms, each other and sampling."""

import math

import numpy as np
import pytest
import scipy.optimize

from absorber_opt.design import closed_form
from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.objectives import drive, h2, hinf
from absorber_opt.design.problem import DesignProblem, total_mass_ratio
from absorber_opt.design.response import receptance

MASS_RATIOS = (0.02, 0.05, 0.1, 0.25)
F_HOST = 10.0  # Hz


def undamped_host():
    return Host.from_frequency(1.0, F_HOST, 0.0)


def one_absorber(mu, objective, method="ipopt", **options):
    prob = DesignProblem(undamped_host())
    prob.add_absorber(mass_ratio=mu, damping_ratio=(1e-3, 0.6), tuning_hz=(5.0, 15.0))
    prob.minimize(objective)
    sol = prob.solve(method, **options)
    assert sol.success, sol.status
    a = sol.absorbers[0]
    return a.tuning_hz / F_HOST, a.damping_ratio, sol.objective, sol


@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_hinf_matches_nishihara_asami(mu):
    cf = closed_form.nishihara_asami_hinf(mu)
    f, zeta, peak, _ = one_absorber(mu, hinf((3.0, 25.0)))
    assert f == pytest.approx(cf.tuning_ratio, abs=1e-3)
    assert zeta == pytest.approx(cf.damping_ratio, abs=1e-3)
    assert peak == pytest.approx(cf.optimum_value, rel=1e-3)


@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_h2_matches_warburton(mu):
    cf = closed_form.warburton_h2(mu)
    f, zeta, value, _ = one_absorber(mu, h2())
    assert f == pytest.approx(cf.tuning_ratio, abs=1e-3)
    assert zeta == pytest.approx(cf.damping_ratio, abs=1e-3)
    assert value == pytest.approx(cf.optimum_value, rel=1e-3)


def dense_peak(host, absorbers, lo=3.0, hi=25.0, n=40001):
    return np.abs(receptance(np.linspace(lo, hi, n), host, absorbers)).max() * host.stiffness


def test_hinf_design_is_an_equal_peak_local_minimax_by_brute_force():
    """Formula-free check: the H-inf design has two equal peaks, and no design on a small
    grid around it has a lower peak (peaks from a dense grid of the numpy twin)."""
    mu = 0.1
    f, zeta, peak, sol = one_absorber(mu, hinf((3.0, 25.0)))
    host = sol.host
    g = np.linspace(3.0, 25.0, 200001)
    a = np.abs(receptance(g, host, sol.absorbers)) * host.stiffness
    i = [j for j in range(1, len(g) - 1) if a[j] > a[j - 1] and a[j] > a[j + 1]]
    assert len(i) == 2
    assert a[i[0]] == pytest.approx(a[i[1]], rel=1e-5)
    best = math.inf
    for df in np.linspace(-0.004, 0.004, 9):
        for dz in np.linspace(-0.004, 0.004, 9):
            ab = [Absorber.from_ratios(1.0, mu, (f + df) * F_HOST, zeta + dz)]
            best = min(best, dense_peak(host, ab))
    assert peak <= best * (1 + 1e-6)


def test_h2_design_is_the_minimum_by_a_second_method():
    """Formula-free check: Nelder-Mead on adaptive quadrature of the direct solve."""
    mu = 0.1
    f, zeta, value, sol = one_absorber(mu, h2())
    host = sol.host
    wn = 2 * math.pi * F_HOST

    def j(x):
        ab = [Absorber.from_ratios(1.0, mu, x[0] * F_HOST, x[1])]

        def integrand(w):
            return abs(receptance(np.array([w / (2 * math.pi)]), host, ab)[0] * host.stiffness) ** 2

        v = scipy.integrate.quad(integrand, 0, 50 * wn, points=[0.7 * wn, wn, 1.3 * wn], limit=300)
        tail = scipy.integrate.quad(integrand, 50 * wn, np.inf)
        return (v[0] + tail[0]) / wn

    r = scipy.optimize.minimize(
        j, [0.9, 0.15], method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-10}
    )
    assert f == pytest.approx(r.x[0], abs=1e-4)
    assert zeta == pytest.approx(r.x[1], abs=1e-4)
    assert value == pytest.approx(r.fun, rel=1e-6)


def two_order_problem():
    k = 20528.0
    host = Host(k / (2 * math.pi * 21.35) ** 2, k, 4.5)
    prob = DesignProblem(host)
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=20.0)
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=40.0)
    prob.minimize(drive([20.0, 40.0]))
    return prob


def budget_problem():
    """The two-order problem with a budget below the bounds' sum: the budget is active, the
    one constraint the exterior penalty method penalises (the bounds are its minimiser's)."""
    prob = two_order_problem()
    prob.subject_to(total_mass_ratio <= 0.42)
    return prob


def test_penalty_keeps_the_bounds_and_reaches_ipopt_without_a_budget():
    prob = two_order_problem()
    ip, pe = prob.solve("ipopt"), prob.solve("penalty")
    assert ip.success and pe.success
    assert ip.max_constraint_violation == pe.max_constraint_violation == 0.0
    assert pe.objective == pytest.approx(ip.objective, rel=1e-9)


def test_ipopt_not_worse_than_penalty_beyond_its_violation_gain():
    prob = budget_problem()
    ip = prob.solve("ipopt")
    pe = prob.solve("penalty")
    assert ip.success and pe.success
    assert ip.max_constraint_violation == 0.0
    # first-order gain of the penalty design from its violation: |multiplier| * excess
    (budget,) = [c for c in ip.active_constraints if c.name.startswith("total_mass_ratio")]
    total = sum(a.mass for a in pe.absorbers) / pe.host.mass
    gain = abs(budget.multiplier) * max(0.0, total - 0.42)
    assert gain > 0  # the exterior method does end slightly outside
    # and IPOPT's own loss: it stops inside its bound by its tolerance
    inside = 0.42 - sum(a.mass for a in ip.absorbers) / ip.host.mass
    loss = abs(budget.multiplier) * max(0.0, inside)
    assert ip.objective <= pe.objective + gain * (1 + 1e-3) + loss
    assert ip.objective == pytest.approx(pe.objective, rel=1e-6)


def test_penalty_history_approaches_ipopt_design():
    prob = budget_problem()
    ip = prob.solve("ipopt")
    pe = prob.solve("penalty")
    ref = np.array(ip.values)
    scale = np.array([v.high - v.low for v in prob.variables])
    dist = [np.max(np.abs((np.array(c.values) - ref) / scale)) for c in pe.history]
    assert len(dist) >= 4
    assert all(b < a for a, b in zip(dist, dist[1:], strict=False))
    assert dist[-1] < 1e-5
    pens = [c.penalty for c in pe.history]
    assert all(b == pytest.approx(10 * a) for a, b in zip(pens, pens[1:], strict=False))
    viols = [c.max_constraint_violation for c in pe.history]
    assert viols[-1] < 1e-6 < viols[0]


def test_penalty_reproduces_hinf_and_h2_designs():
    for obj in (hinf((3.0, 25.0)), h2()):
        f_i, z_i, v_i, _ = one_absorber(0.05, obj)
        f_p, z_p, v_p, _ = one_absorber(0.05, obj, method="penalty")
        assert f_p == pytest.approx(f_i, abs=1e-4)
        assert z_p == pytest.approx(z_i, abs=1e-4)
        # IPOPT's hinf is converged to the refinement tolerance of the peak (rtol on peak^2)
        assert v_i <= v_p * (1 + 1e-6)


def test_three_absorbers_and_budget_beat_random_feasible_designs():
    host = Host.from_frequency(2.0, 12.0, 0.01)
    prob = DesignProblem(host)
    for f in (8.0, 12.0, 16.0):
        prob.add_absorber(mass_ratio=(0.01, 0.2), damping_ratio=(0.01, 0.3), tuning_hz=f)
    prob.minimize(drive([8.0, 12.0, 16.0], [1.0, 2.0, 1.0]))
    prob.subject_to(total_mass_ratio <= 0.3)
    sol = prob.solve("ipopt")
    assert sol.success
    total = sum(a.mass for a in sol.absorbers) / host.mass
    assert total == pytest.approx(0.3, rel=1e-6)
    budget = [c for c in sol.active_constraints if c.name.startswith("total_mass_ratio")]
    assert budget and budget[0].multiplier < 0  # more mass lowers the optimum
    rng = np.random.default_rng(1)
    for _ in range(300):
        s = rng.random(len(prob.variables))
        if prob.constraint_violation(s) <= 0:
            assert sol.objective <= prob.evaluate(prob.absorbers_at(s))
    # multiplier = d(optimum)/d(budget): check against a finite difference
    prob2 = DesignProblem(host)
    prob2.specs, prob2.objective = prob.specs, prob.objective
    prob2.subject_to(total_mass_ratio=0.3 + 1e-5)
    fd = (prob2.solve("ipopt").objective - sol.objective) / 1e-5
    assert budget[0].multiplier == pytest.approx(fd, rel=1e-3)


def test_failed_solves_are_reported_as_failed():
    prob = two_order_problem()
    # one cycle cannot show that F stopped changing
    assert not prob.solve("penalty", max_cycles=1).success
    bad = prob.solve("ipopt", options={"ipopt.max_iter": 2})
    assert not bad.success
    assert "Maximum" in bad.status


def test_sweep_benchmark_small():
    from absorber_opt.bench.sweep import sweep_benchmark

    r = sweep_benchmark(5)
    assert r["solves"] == 5
    assert r["ipopt_failures"] == 0 and r["slsqp_failures"] == 0
    for k in ("ipopt_s", "slsqp_s", "ipopt_designs_per_s", "slsqp_designs_per_s", "ratio"):
        assert r[k] > 0
    assert r["ratio"] == pytest.approx(r["ipopt_designs_per_s"] / r["slsqp_designs_per_s"])
    # two different algorithms reach the same optimum at every speed
    assert r["max_relative_objective_diff"] < 1e-8


def test_two_identical_absorbers_split_and_ipopt_not_worse_than_penalty():
    """Two absorbers with identical ranges on a budget: the optimum splits them (a symmetric
    start would stall IPOPT on the symmetric saddle); IPOPT <= penalty + its violation gain."""
    prob = DesignProblem(undamped_host())
    for _ in range(2):
        prob.add_absorber(mass_ratio=(0.02, 0.1), damping_ratio=(0.01, 0.5), tuning_hz=(5.0, 15.0))
    prob.minimize(h2((1.0, 40.0), nodes=200))
    prob.subject_to(total_mass_ratio <= 0.1)
    ip, pe = prob.solve("ipopt"), prob.solve("penalty")
    assert ip.success and pe.success
    f = sorted(a.tuning_hz for a in ip.absorbers)
    assert f[1] - f[0] > 0.5  # split tunings
    # the symmetric design (both absorbers equal, each the best single-absorber half) is worse
    sym = DesignProblem(undamped_host())
    sym.add_absorber(mass_ratio=0.1, damping_ratio=(0.01, 0.5), tuning_hz=(5.0, 15.0))
    sym.minimize(prob.objective)
    one = sym.solve("ipopt").absorbers[0]
    half = Absorber(one.mass / 2, one.stiffness / 2, one.damping / 2)
    assert ip.objective < prob.evaluate((half, half))
    assert ip.objective <= pe.objective * (1 + 1e-6)


@pytest.mark.parametrize("method", ["ipopt", "penalty"])
def test_h2_free_mass_ratio_on_undamped_host_reaches_warburton(method):
    """More mass always helps, so the mass ratio ends on its upper bound and the rest is
    Warburton's optimum for that ratio. The exterior penalty method's unconstrained steps
    cross zeta = 0, where an undamped system's h2 does not exist (singular Lyapunov
    equation): it must step back, not crash or stop there."""
    cf = closed_form.warburton_h2(0.1)
    prob = DesignProblem(undamped_host())
    prob.add_absorber(mass_ratio=(0.05, 0.1), damping_ratio=(0.01, 0.3), tuning_hz=(7.0, 12.0))
    prob.minimize(h2())
    sol = prob.solve(method)
    assert sol.success, sol.status
    a = sol.absorbers[0]
    assert a.mass / sol.host.mass == pytest.approx(0.1, rel=1e-6)
    assert a.tuning_hz / F_HOST == pytest.approx(cf.tuning_ratio, abs=1e-3)
    assert a.damping_ratio == pytest.approx(cf.damping_ratio, abs=1e-3)
    assert sol.objective == pytest.approx(cf.optimum_value, rel=1e-3)


# Published optima for a damped host (host damping ratio 0.02, mass ratio 0.05): the
# H-infinity peak 5.267157 at tuning ratio 0.946091 and absorber damping ratio 0.136972, and
# the H2 optimum at tuning ratio 0.962178, damping ratio 0.109772 (issue 13's oracle).
def damped_one_absorber(objective):
    prob = DesignProblem(Host.from_frequency(1.0, F_HOST, 0.02))
    prob.add_absorber(mass_ratio=0.05, damping_ratio=(1e-3, 0.6), tuning_hz=(5.0, 15.0))
    prob.minimize(objective)
    sol = prob.solve("ipopt")
    assert sol.success, sol.status
    a = sol.absorbers[0]
    return a.tuning_hz / F_HOST, a.damping_ratio, sol.objective


def test_hinf_on_a_damped_host_matches_the_published_optimum():
    f, zeta, peak = damped_one_absorber(hinf((3.0, 25.0)))
    assert peak == pytest.approx(5.267157, abs=1e-6)
    assert f == pytest.approx(0.946091, abs=1e-6)
    assert zeta == pytest.approx(0.136972, abs=1e-6)


def test_h2_on_a_damped_host_matches_the_published_optimum():
    f, zeta, _ = damped_one_absorber(h2())
    assert f == pytest.approx(0.962178, abs=1e-6)
    assert zeta == pytest.approx(0.109772, abs=1e-6)
