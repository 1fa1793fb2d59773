"""``DesignProblem.solve`` takes a solver's options by the keys the options page documents
(a study's ``[solver.<method>]`` keys) as well as by the solver's own keywords: a red-team
pass found ``solve("multistart", starts=4)`` raising TypeError, though ``starts`` is the
documented key."""

from __future__ import annotations

import pytest

import absorber_opt as ao
from absorber_opt.design.solvers.options import OPTIONS, keywords


def test_every_declared_key_maps_to_its_target():
    for method, opts in OPTIONS.items():
        for o in opts:
            got = keywords(method, {o.key: o.default})
            target = o.target or o.key
            if target.startswith("options:"):
                assert got == {"options": {target.removeprefix("options:"): o.default}}
            else:
                assert got == {target: o.default}


def test_the_documented_keys_solve_as_the_solver_keywords_do():
    prob = ao.load_study("beam_absorbers").problem()
    a = prob.solve("multistart", starts=3, seed=1)
    b = prob.solve("multistart", starts_count=3, seed=1)
    assert a.success and b.success
    assert a.objective == b.objective and a.absorbers == b.absorbers
    capped = prob.solve("ipopt", max_iter=2)  # the budget reaches IPOPT
    assert not capped.success and capped.iterations <= 2


def test_an_option_given_twice_is_refused():
    prob = ao.load_study("beam_absorbers").problem()
    with pytest.raises(TypeError, match="one option"):
        prob.solve("multistart", starts=3, starts_count=2)
    with pytest.raises(TypeError, match="one option"):
        prob.solve("ipopt", max_iter=3, options={"ipopt.max_iter": 4})
