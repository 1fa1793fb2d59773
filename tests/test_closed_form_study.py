"""The closed-form validation study: its files, and its table against the closed forms.

The oracles are the closed forms of :mod:`absorber_opt.design.closed_form` (called here,
never read back from the study's own columns; they have their own brute-force tests) and
this file's own dimensionless amplification formula, sampled densely.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from thesis_case import closed_form_validation as study

from absorber_opt.design.closed_form import (
    den_hartog,
    nishihara_asami_hinf,
    warburton_h2,
    white_noise_index,
)

TOL = 1e-3  # issue 3's must-hold tolerance (tuning ratio, damping ratio, optimum value)
MASS_RATIOS = (0.01, 0.1, 0.5)  # the ends and the middle of the study's range


def amplification(g, mu, f, zeta):
    """|X k/F| of one absorber on an undamped host (own copy of the textbook formula)."""
    g = np.asarray(g, dtype=float)
    num = f**2 - g**2 + 2j * zeta * f * g
    den = (1 - g**2) * (f**2 - g**2) - mu * f**2 * g**2 + 2j * zeta * f * g * (1 - (1 + mu) * g**2)
    return np.abs(num / den)


def dense_peak(mu, f, zeta):
    """Peak of |X k/F| over the study's band 0.3-2 by a dense grid and a local refinement."""
    g = np.linspace(0.3, 2.0, 170001)
    a = amplification(g, mu, f, zeta)
    peaks = []
    for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
        fine = np.linspace(g[i - 1], g[i + 1], 2001)
        peaks.append(amplification(fine, mu, f, zeta).max())
    return max(peaks)


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    out = tmp_path_factory.mktemp("closed_form_validation")
    result = study.run(out, mass_ratios=MASS_RATIOS)
    return out, result


@pytest.fixture(scope="module")
def rows(ran):
    out, result = ran
    (table,) = result.tables
    with open(out / f"{table.name}.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_writes_the_files_it_lists(ran):
    out, result = ran
    assert result.name == "closed_form_validation"
    assert len(result.figures) == 2 and len(result.tables) == 1
    for fig in result.figures:
        path = out / fig.file
        assert path.stat().st_size > 10_000
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert fig.caption
    for table in result.tables:
        assert (out / f"{table.name}.csv").is_file()
        md = (out / f"{table.name}.md").read_text().splitlines()
        assert sum(line.startswith("|") for line in md) == len(table.rows) + 2  # header, rule
    assert any("Largest differences" in n for n in result.notes)


def test_table_has_each_design_for_each_mass_ratio(rows):
    keys = [(float(r["mass_ratio"]), r["design"]) for r in rows]
    designs = (study.IPOPT_HINF, study.IPOPT_H2, study.DEN_HARTOG)
    assert sorted(keys) == sorted((mu, d) for mu in MASS_RATIOS for d in designs)


@pytest.mark.parametrize(
    "design, exact_fn",
    [(study.IPOPT_HINF, nishihara_asami_hinf), (study.IPOPT_H2, warburton_h2)],
)
def test_ipopt_designs_match_the_closed_forms_to_1e_3(rows, design, exact_fn):
    for r in (r for r in rows if r["design"] == design):
        mu = float(r["mass_ratio"])
        exact = exact_fn(mu)
        f, zeta, value = (float(r[k]) for k in ("tuning_ratio", "damping_ratio", "optimum_value"))
        assert abs(f - exact.tuning_ratio) <= TOL
        assert abs(zeta - exact.damping_ratio) <= TOL
        assert abs(value / exact.optimum_value - 1) <= TOL
        # the printed comparison columns are the closed forms and their differences
        assert float(r["tuning_ratio_exact"]) == pytest.approx(exact.tuning_ratio, rel=1e-12)
        assert float(r["damping_ratio_exact"]) == pytest.approx(exact.damping_ratio, rel=1e-12)
        assert float(r["optimum_value_exact"]) == pytest.approx(exact.optimum_value, rel=1e-12)
        assert float(r["tuning_ratio_difference"]) == pytest.approx(
            f - exact.tuning_ratio, abs=1e-12
        )
        assert float(r["optimum_value_relative_difference"]) == pytest.approx(
            value / exact.optimum_value - 1, abs=1e-12
        )


def test_reported_optimum_values_are_those_of_the_reported_designs(rows):
    """The table's value column is the criterion of the design it prints, evaluated here
    independently: hinf by a dense grid of the own formula, h2 by the Lyapunov closed form."""
    for r in rows:
        mu, f, zeta = (float(r[k]) for k in ("mass_ratio", "tuning_ratio", "damping_ratio"))
        value = float(r["optimum_value"])
        if r["design"] == study.IPOPT_H2:
            assert value == pytest.approx(white_noise_index(mu, f, zeta), rel=1e-8)
        else:
            # the CSV keeps repr precision, so the design is reproduced to ~1e-15
            assert value == pytest.approx(dense_peak(mu, f, zeta), rel=1e-7)


def test_den_hartog_row_is_his_design_and_no_better_than_the_exact_optimum(rows):
    for r in (r for r in rows if r["design"] == study.DEN_HARTOG):
        mu = float(r["mass_ratio"])
        d = den_hartog(mu)
        assert float(r["tuning_ratio"]) == pytest.approx(d.tuning_ratio, rel=1e-12)
        assert float(r["damping_ratio"]) == pytest.approx(d.damping_ratio, rel=1e-12)
        # fixed-point height < exact minimax peak <= Den Hartog's true peak
        peak = float(r["optimum_value"])
        assert d.optimum_value < nishihara_asami_hinf(mu).optimum_value <= peak


@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.005, 1.0),
    f=st.floats(0.5, 1.5),
    zetas=st.tuples(st.floats(1e-3, 5.0), st.floats(1e-3, 5.0)),
)
def test_fixed_points_are_independent_of_damping(mu, f, zetas):
    g, height = study.fixed_points(mu, f)
    assert g[0] < g[1]
    for zeta in zetas:
        np.testing.assert_allclose(amplification(g, mu, f, zeta), height, rtol=1e-8)


def test_den_hartog_tuning_makes_the_fixed_points_equal():
    for mu in MASS_RATIOS:
        _, height = study.fixed_points(mu, 1.0 / (1.0 + mu))
        np.testing.assert_allclose(height, math.sqrt(1.0 + 2.0 / mu), rtol=1e-12)
