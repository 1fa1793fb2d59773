"""A 1-DOF hinf problem that the 1-DOF peak tracking cannot take (a device other than
the TMD, a velocity or acceleration output, base excitation) is solved as the equal one-mode modal
problem, whose peak tracking takes any link and output (issues 20 and 22).

Oracle: the 1-DOF engine's own refined epigraph (``engine="exchange"``), a second method
on the same problem: same optimum (objective to 1e-9, design to 1e-6), the mass budget's
multiplier per unit mass ratio to 1e-4, and the central difference of the optimum in
the budget to 1e-3.
"""

from __future__ import annotations

import pytest

import absorber_opt as ao
from absorber_opt.design.problem import MassBudget

BAND = (0.5, 1.6)
CASES = {
    "tmdi": ({"device": "tmdi", "inertance_ratio": (0.0, 0.2)}, {}),
    "parallel": ({"device": "parallel", "inertance_ratio": (0.0, 0.2)}, {}),
    "series": ({"device": "series", "inertance_ratio": (0.001, 0.2)}, {}),
    "hysteretic": ({"device": "hysteretic", "loss_factor": (0.01, 1.0)}, {}),
    "acceleration": ({}, {"output": "acceleration"}),
    "velocity": ({}, {"output": "velocity"}),
    "base relative": ({}, {"load": "base"}),
    "base absolute": ({}, {"output": "acceleration", "load": "base", "motion": "absolute"}),
    "series, base": ({"device": "series", "inertance_ratio": (0.001, 0.2)}, {"load": "base"}),
}


def problem(name: str, budget: float | None = None):
    device, response = CASES[name]
    p = ao.DesignProblem(ao.Host.from_frequency(1.0, 1.0, 0.01))
    zeta = None if name == "hysteretic" else (0.01, 0.6)
    p.add_absorber((0.02, 0.08), zeta, BAND, **device)
    p.minimize(ao.hinf(BAND, **response))
    if budget is not None:
        p.subject_to(MassBudget(budget))
    return p


@pytest.mark.parametrize("name", list(CASES))
def test_the_one_mode_route_is_the_one_dof_optimum(name):
    p = problem(name, budget=0.05)
    a = p.solve("ipopt")
    b = p.solve("ipopt", engine="exchange")
    assert a.success and b.success, (a.status, b.status)
    assert a.extra["engine"] == "peak tracking on the one-mode modal host"
    assert "engine" not in b.extra or "one-mode" not in b.extra["engine"]
    assert a.objective == pytest.approx(b.objective, rel=1e-9)
    assert p.evaluate(a.absorbers) == pytest.approx(a.objective, rel=1e-12)
    for x, y in zip(a.absorbers, b.absorbers, strict=True):
        assert x.tuning_hz == pytest.approx(y.tuning_hz, rel=1e-6)
        assert x.mass == pytest.approx(y.mass, rel=1e-6)
    ma = {c.name: c.multiplier for c in a.active_constraints}
    mb = {c.name: c.multiplier for c in b.active_constraints}
    assert ma.keys() == mb.keys() and "total_mass_ratio <= 0.05" in ma
    for k, v in mb.items():
        assert ma[k] == pytest.approx(v, rel=1e-4, abs=1e-8)
    h = 1e-4  # the budget's multiplier is the slope of the optimum in the budget
    up, down = (problem(name, 0.05 + e).solve("ipopt").objective for e in (h, -h))
    assert ma["total_mass_ratio <= 0.05"] == pytest.approx((up - down) / (2 * h), rel=1e-3)


def test_the_tmd_keeps_its_own_tracking():
    p = ao.DesignProblem(ao.Host.from_frequency(1.0, 1.0, 0.01))
    p.add_absorber(0.05, (0.01, 0.6), BAND)
    p.minimize(ao.hinf(BAND))
    assert "one-mode" not in str(p.solve("ipopt").extra.get("engine", ""))


def test_an_absorbers_own_motion_and_several_outputs_keep_the_one_dof_engine():
    """What a modal host does not measure stays on the 1-DOF engines (strokes and the
    transmitted force take the one-mode host since issue 22's modal outputs:
    tests/test_modal_stroke_force.py)."""
    from absorber_opt.design.outputs import Output

    several = (Output("displacement"), Output("stroke", 0, weight=0.1))
    for output in (Output("velocity", 0), several):
        p = ao.DesignProblem(ao.Host.from_frequency(1.0, 1.0, 0.01))
        p.add_absorber(0.05, (0.01, 0.6), BAND)
        p.minimize(ao.hinf(BAND, output=output))
        sol = p.solve("ipopt")
        assert sol.success and "one-mode" not in str(sol.extra.get("engine", ""))
