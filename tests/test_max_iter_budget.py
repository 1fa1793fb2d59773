"""The user's ``ipopt.max_iter`` is a budget over every IPOPT solve of one design: its
start, its rounds and its fallback. A design reported as a success took at most that many
iterations; a user who raises it does not change the rounds (a round's cap is only
lowered by it). The counts are IPOPT's own, read from each solve's stats."""

from __future__ import annotations

import pytest

from absorber_opt.absorber import Host
from absorber_opt.design.objectives import hinf
from absorber_opt.design.problem import DesignProblem


def _tmds(n: int) -> DesignProblem:
    """n TMDs on a 1 kg, 1 Hz host with 1 % damping, hinf over 0.5-1.5 Hz."""
    p = DesignProblem(Host.from_frequency(1.0, 1.0, 0.01))
    for i in range(n):
        p.add_absorber(
            (0.005, 0.05 / n), (0.001, 0.5), (0.8 + 0.4 * i / n, 0.8 + 0.4 * (i + 1) / n)
        )
    p.minimize(hinf((0.5, 1.5)))
    return p


def _two_series() -> DesignProblem:
    """Two series inerters (one-mode modal route), as bench.devices' pair row."""
    p = DesignProblem(Host.from_frequency(1.0, 1.0, 0.0))
    for mu in (0.03, 0.02):
        p.add_absorber(mu, (0.01, 0.6), (0.5, 1.6), device="series", inertance_ratio=(0.001, 0.2))
    p.minimize(hinf((0.5, 1.6)))
    return p


@pytest.mark.parametrize("engine", ["tracking", "auto", "exchange"])
@pytest.mark.parametrize("cap", [1, 5, 20, 30])
def test_a_success_took_at_most_max_iter(engine, cap):
    free = _tmds(4).solve("ipopt", engine=engine)
    assert free.success
    sol = _tmds(4).solve("ipopt", engine=engine, options={"ipopt.max_iter": cap})
    if sol.success:
        assert sol.iterations <= cap
        assert sol.objective == pytest.approx(free.objective, rel=1e-8)
    else:
        assert "max_iter" in sol.status or "Maximum_Iterations" in sol.status
    if cap < free.iterations:  # the free solve needed more than the budget
        assert not sol.success


def test_a_raised_max_iter_changes_nothing():
    """Rounds keep their own caps: max_iter = 5000 gives the same iterations and design."""
    for make in (lambda: _tmds(8), _two_series):
        free = make().solve("ipopt")
        high = make().solve("ipopt", options={"ipopt.max_iter": 5000})
        assert free.success and high.success
        assert high.iterations == free.iterations
        assert high.objective == free.objective


def test_the_modal_route_keeps_the_budget():
    free = _two_series().solve("ipopt")
    assert free.success
    for cap in (10, free.iterations - 1):
        sol = _two_series().solve("ipopt", options={"ipopt.max_iter": cap})
        assert not sol.success, (cap, sol.iterations, sol.status)
    sol = _two_series().solve("ipopt", options={"ipopt.max_iter": free.iterations})
    assert sol.success and sol.iterations == free.iterations


def test_the_status_names_the_users_max_iter():
    sol = _tmds(4).solve("ipopt", engine="tracking", options={"ipopt.max_iter": 20})
    assert not sol.success
    assert "max_iter = 20" in sol.status
