"""absorber_opt.openmdao (issue 23b): OpenMDAO's check of the exact partials, and its driver
against the toolkit's IPOPT.

Oracles: OpenMDAO's own central finite differences (check_partials), the numpy objective
``prob.evaluate`` (no CasADi), and IPOPT's optimum of the same study.
"""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

import absorber_opt as ao
from absorber_opt.design.study import load_study
from absorber_opt.errors import InputError

om = pytest.importorskip(
    "openmdao.api", reason="needs the openmdao extra: pip install -e '.[openmdao]'"
)
aom = pytest.importorskip("absorber_opt.openmdao")

STUDIES = ("beam_absorbers", "beam_modal")  # a 1-DOF drive study, a modal one


def worst_partials_error(prob) -> float:
    """Largest relative error OpenMDAO's check_partials finds (central differences).

    Relative step 1e-5: the error of central differences is ~h^2 (truncation) plus
    ~eps/h (round-off); the stroke rows, small differences of modal sums, showed 1.5e-6
    of round-off at h = 1e-6 and 5e-5 at 1e-7, and none above 1e-7 at 1e-5."""
    data = prob.check_partials(
        method="fd", form="central", step=1e-5, step_calc="rel_avg", out_stream=None
    )
    errors = [v["rel error"].forward for d in data.values() for v in d.values()]
    assert errors and all(np.isfinite(errors))
    return max(errors)


def set_scaled(prob, group, s) -> None:
    for v, x in zip(group.problem.variables, s, strict=True):
        prob.set_val(aom.input_name(v.absorber, v.quantity), v.value(x))


@pytest.mark.parametrize("name", STUDIES)
def test_check_partials(name):
    prob, group = aom.driver_problem(load_study(name))
    rng = np.random.default_rng(23)
    for s in (group.problem.start(), rng.uniform(0.05, 0.95, len(group.problem.variables))):
        set_scaled(prob, group, s)
        prob.run_model()
        assert worst_partials_error(prob) < 1e-6


@pytest.mark.parametrize("name", STUDIES)
def test_outputs_are_the_numpy_objective(name):
    prob, group = aom.driver_problem(load_study(name))
    p = group.problem
    for s in np.random.default_rng(5).uniform(0, 1, (3, len(p.variables))):
        set_scaled(prob, group, s)
        prob.run_model()
        assert prob.get_val("objective")[0] == pytest.approx(
            p.evaluate(p.absorbers_at(s)), rel=1e-12
        )
        total = sum(a.mass for a in p.absorbers_at(s)) / p.host_mass
        assert prob.get_val("total_mass_ratio")[0] == pytest.approx(total, rel=1e-12)


def assert_same_optimum(prob, group, ref) -> None:
    assert ref.success
    assert prob.get_val("objective")[0] == pytest.approx(ref.objective, rel=1e-6)
    np.testing.assert_allclose(group.values(prob), ref.values, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("name", STUDIES)
def test_driver_reaches_ipopts_optimum(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study = load_study(name)
    prob, group = aom.driver_problem(study)
    prob.run_driver()
    assert_same_optimum(prob, group, study.problem().solve("ipopt"))
    assert list(tmp_path.iterdir()) == []  # OpenMDAO's report folders are switched off


def test_mass_budget_constraint_is_honoured():
    p = load_study("beam_absorbers").problem().subject_to(total_mass_ratio=0.4)  # active
    prob, group = aom.driver_problem(p)
    prob.run_driver()
    assert prob.get_val("total_mass_ratio")[0] == pytest.approx(0.4, rel=1e-9)
    assert_same_optimum(prob, group, p.solve("ipopt"))


def test_stroke_constraint_on_a_modal_host():
    p = load_study("beam_modal").problem().subject_to(stroke_m=2.3e-4)  # active at 20 Hz
    prob, group = aom.driver_problem(p)
    prob.run_model()
    assert worst_partials_error(prob) < 1e-6
    prob.run_driver()
    s = group.scaled(prob)
    assert p.constraint_violation(s) <= 1e-9
    assert prob.get_val("stroke_constraint").max() == pytest.approx(0.0, abs=1e-9)
    # SLSQP lands in a better local optimum than IPOPT from the middle of the box (2.46 vs
    # 2.87); IPOPT started there stays: a KKT point of the toolkit's own NLP
    assert_same_optimum(prob, group, p.solve("ipopt", x0=s))


def test_h2_over_all_frequencies_on_a_1dof_host():
    p = load_study("beam_absorbers").problem().minimize(ao.h2())
    prob, group = aom.driver_problem(p)
    prob.run_model()
    assert worst_partials_error(prob) < 1e-6
    prob.run_driver()
    assert_same_optimum(prob, group, p.solve("ipopt"))


def test_unsupported_objectives_refused():
    p = load_study("beam_absorbers").problem().minimize(ao.hinf((15.0, 45.0)))
    with pytest.raises(ValueError, match="'hinf' is not supported"):
        aom.driver_problem(p)
    p.minimize(ao.h2((15.0, 45.0)))
    with pytest.raises(ValueError, match="over a band"):
        aom.driver_problem(p)


def test_missing_openmdao_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "openmdao.api", None)  # its import raises ImportError
    monkeypatch.delitem(sys.modules, "absorber_opt.openmdao")
    with pytest.raises(InputError, match=r"absorber-opt\[openmdao\]"):
        importlib.import_module("absorber_opt.openmdao")
