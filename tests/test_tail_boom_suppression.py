"""Tail-boom suppression verified on the full FE model (thesis §4.2.5, Figs 4.2-6/4.2-7).

Oracles: (1) the physics requirement itself: with the absorbers attached at the hub, the FE
hub response at 20 and 40 Hz is below the response without, for our design and for the
thesis's printed one; (2) an independent route to the response with absorbers, the point
impedance of a base-excited absorber, Z = -w^2 m (k + i c w) / (k - m w^2 + i c w), written
here: X_with = 1 / (1/H_FE + sum Z), against the assembled FE+absorber model; (3) the
modal expansion of the FE receptance (sum over all modes) against the direct solve;
(4) the thesis's printed design (copied here) and constraints: the printed absorbers are
tuned to 20 and 40 Hz with zeta = 0.005.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from absorber_opt.design.absorber import Absorber

# thesis §4.2.5, printed (kg, N/m, N s/m)
THESIS = (Absorber(0.4618, 7292.4, 0.5803), Absorber(0.5426, 34278.0, 1.3638))
F_CHECK = np.array([20.0, 40.0])


@pytest.fixture(scope="module")
def fe():
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.tail_boom import tail_boom_mck

    mck = tail_boom_mck(load_structure("tail_boom"))
    return mck, mck.attachment_dof


@pytest.fixture(scope="module")
def ours():
    from absorber_opt.design.study import load_study

    study = load_study("tail_boom_absorbers")
    sol = study.solve("ipopt")
    assert sol.success
    return study, sol.absorbers


def _z(absorbers, f_hz):
    w = 2 * np.pi * np.asarray(f_hz)
    return sum(
        -(w**2)
        * a.mass
        * (a.stiffness + 1j * a.damping * w)
        / (a.stiffness - a.mass * w**2 + 1j * a.damping * w)
        for a in absorbers
    )


def test_printed_design_is_tuned_with_minimum_damping():
    for a, f in zip(THESIS, F_CHECK, strict=True):
        assert math.sqrt(a.stiffness / a.mass) / (2 * math.pi) == pytest.approx(f, rel=1e-3)
        assert a.damping / (2 * math.sqrt(a.stiffness * a.mass)) == pytest.approx(0.005, rel=1e-3)


def test_study_design_meets_constraints(ours):
    study, absorbers = ours
    for a, f in zip(absorbers, F_CHECK, strict=True):
        assert 0.2 - 1e-9 <= a.mass / study.host.mass <= 0.25 + 1e-9
        assert a.damping / (2 * math.sqrt(a.stiffness * a.mass)) >= 0.005 - 1e-9
        assert a.tuning_hz == pytest.approx(f, rel=1e-9)


def test_full_model_response_reduced_at_20_and_40_hz(fe, ours):
    from thesis_case.tail_boom_suppression import hub_receptances

    mck, hub = fe
    _, absorbers = ours
    h = hub_receptances(mck, hub, {"ours": absorbers, "thesis": THESIS}, F_CHECK)
    for name in ("ours", "thesis"):
        frac = np.abs(h[name] / h["none"])
        assert np.all(frac < 1.0), (name, frac)
        # cross-check of the attachment by the point-impedance formula
        expect = 1.0 / (1.0 / h["none"] + _z(absorbers if name == "ours" else THESIS, F_CHECK))
        np.testing.assert_allclose(h[name], expect, rtol=1e-6)


def test_modal_expansion_matches_direct_receptance(fe):
    from thesis_case.tail_boom_suppression import hub_receptances, modal_split

    mck, hub = fe
    f = np.array([5.0, 20.0, 40.0, 90.0])
    direct = hub_receptances(mck, hub, {}, f)["none"]
    total = sum(modal_split(mck, hub, f).values())
    np.testing.assert_allclose(total, direct, rtol=1e-6)


def test_design_cli_json(capsys):
    from absorber_opt.cli import main

    assert main(["design", "studies/tail_boom_absorbers.toml", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["solutions"]) == {"ipopt", "penalty"}
    assert all(s["success"] for s in out["solutions"].values())
    assert len(out["thesis"]["absorbers"]) == 2


def test_study_runs(tmp_path):
    from thesis_case.tail_boom_suppression import run

    res = run(tmp_path)
    for fig in res.figures:
        assert (tmp_path / fig.file).stat().st_size > 1000
    fr = next(t for t in res.tables if t.name == "tail_boom_fractions")
    assert len(fr.rows) == 4  # ours and thesis at 20 and 40 Hz
    assert all(row[4] < 1 for row in fr.rows)
    # the fractions differ from the 1-DOF prediction as the receptances do (explained)
    for row in fr.rows:
        assert row[7] == pytest.approx(row[8], rel=0.01)
