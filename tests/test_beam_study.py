"""The shipped test beam: Table 2.1-2, the identified tip mass, the damped model, the study."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from absorber_opt.analysis.identification import fit_parameter
from absorber_opt.structures import continuous, fem, load_structure, lumped, myklestad
from absorber_opt.structures.assemble import assemble, beam_rayleigh
from absorber_opt.structures.beam import MeasuredDamping

# Table 2.1-2 of the thesis (own copy), Hz, modes 1 and 2, and App. A.5's damping
THESIS = {
    "lumped": (21.3524, 144.4093),
    "continuous": (21.4249, 146.0992),
    "myklestad": (21.3517, 144.4092),
    "fem": (21.3582, 144.4635),
}
MEASURED_ZETA = (0.0147, 0.0056)
MEASURED_HZ = (21.3273, 147.8023)
PRINTED_RAYLEIGH = (1.8988, 3.794e-6)
METHODS = {"lumped": lumped, "myklestad": myklestad, "continuous": continuous, "fem": fem}


@pytest.fixture(scope="module")
def beam():
    return load_structure("test_beam")


@pytest.mark.parametrize("method", list(METHODS))
def test_table_2_1_2_holds_for_each_method_against_its_own_column(beam, method):
    f = METHODS[method].natural_frequencies(beam, 10, 2)
    assert abs(f[0] / THESIS[method][0] - 1) < 1e-3
    assert abs(f[1] / THESIS[method][1] - 1) < 6e-3


def test_model_file_tip_mass_is_the_continuous_mode_1_fit(beam):
    # the record in the model file is reproducible: refit to the thesis's number
    def predict(m):
        return continuous.natural_frequencies(dataclasses.replace(beam, tip_mass=m), 10, 2)

    res = fit_parameter(predict, THESIS["continuous"], (0.0, 0.5), weights=[1, 0])
    assert res.success
    assert beam.tip_mass == pytest.approx(res.value, rel=1e-4)  # the file rounds to 4 digits
    assert abs(res.relative_residuals[0]) < 1e-9


def test_fit_parameter_recovers_a_tip_mass_from_converged_finite_elements(beam):
    # targets by consistent-mass FE (a different method), fitted with the continuous model
    true = 0.05
    b = dataclasses.replace(beam, tip_mass=true)
    f40 = fem.natural_frequencies(b, 40, 2, mass="consistent")
    f80 = fem.natural_frequencies(b, 80, 2, mass="consistent")
    fe_err = np.max(np.abs(f40 / f80 - 1))  # FE converges from above as h^4: bounds its error
    assert fe_err < 1e-6

    def predict(m):
        return continuous.natural_frequencies(dataclasses.replace(beam, tip_mass=m), 10, 2)

    res = fit_parameter(predict, f40, (0.0, 0.5))
    # tolerance: the FE error over the sensitivity |d ln f1 / d ln m_tip| of the fitted mode
    dm = 1e-3
    sens = abs(math.log(predict(true + dm)[0] / predict(true - dm)[0])) / (2 * dm / true)
    assert res.value == pytest.approx(true, rel=10 * fe_err / sens)


def _state_space_damping_ratios(mck, count):
    """zeta = -Re(s)/|s| of the lowest eigenvalues of the first-order form (B s - A) z = 0.

    Uses the generalised problem so that massless dofs (FE rotations) give infinite
    eigenvalues, which are dropped.
    """
    n = mck.n
    I, Z = np.eye(n), np.zeros((n, n))
    A = np.block([[Z, I], [-mck.K, -mck.C]])
    B = np.block([[I, Z], [Z, mck.M]])
    s = scipy.linalg.eigvals(A, B)
    s = s[np.isfinite(s) & (s.imag > 0)]
    s = s[np.argsort(np.abs(s))][:count]
    return -s.real / np.abs(s), np.abs(s) / (2 * np.pi)


@pytest.mark.parametrize("method", ["lumped", "fem"])
def test_damped_model_has_the_measured_modal_damping(beam, method):
    mck = assemble(beam, method)
    zeta, f_undamped = _state_space_damping_ratios(mck, 2)
    assert zeta == pytest.approx(MEASURED_ZETA, rel=1e-8)
    # |s| is the undamped natural frequency for proportional damping
    assert f_undamped == pytest.approx(METHODS[method].natural_frequencies(beam, 10, 2), rel=1e-8)
    alpha, beta = mck.rayleigh
    assert np.allclose(mck.C, alpha * mck.M + beta * mck.K)
    assert (alpha, beta) == pytest.approx(beam_rayleigh(beam, method, 10), rel=1e-12)


def test_damped_model_with_other_segments_still_matches(beam):
    zeta, _ = _state_space_damping_ratios(assemble(beam, "lumped", 25), 2)
    assert zeta == pytest.approx(MEASURED_ZETA, rel=1e-8)


def test_assemble_without_damping_and_bad_method(beam):
    bare = dataclasses.replace(beam, damping=None)
    mck = assemble(bare)
    assert mck.rayleigh is None and not np.any(mck.C)
    with pytest.raises(ValueError):
        assemble(beam, "myklestad")
    with pytest.raises(ValueError):
        beam_rayleigh(bare)
    three = dataclasses.replace(
        beam, damping=MeasuredDamping((21.3, 147.8, 400.0), (0.0147, 0.0056, 0.01))
    )
    # least squares over three modes (normal equations of A.3-12, solved here by hand)
    w = 2 * math.pi * lumped.natural_frequencies(three, 10, 3)
    Q = np.column_stack([np.ones(3), w**2])
    R = 2 * np.array([0.0147, 0.0056, 0.01]) * w
    expected = np.linalg.solve(Q.T @ Q, Q.T @ R)
    assert assemble(three).rayleigh == pytest.approx(tuple(expected), rel=1e-9)


def test_printed_rayleigh_pair_gives_half_the_measured_damping():
    # the thesis's own check: zeta_i = (alpha/w_i + beta w_i)/2 at the measured frequencies
    a, b = PRINTED_RAYLEIGH
    for f, z in zip(MEASURED_HZ, MEASURED_ZETA, strict=True):
        w = 2 * math.pi * f
        assert 0.5 * (a / w + b * w) / z == pytest.approx(0.5, abs=0.01)


def test_study_writes_the_thesis_figures_tables_and_discrepancies(tmp_path):
    from thesis_case.beam import run

    res = run(tmp_path)
    thesis_figs = {f.source for f in res.figures}
    assert {"Figure 2.1-4", "Figure 2.1-5", "Figure 2.1-6", "Figure 2.1-8"} <= thesis_figs
    for f in res.figures:
        assert (tmp_path / f.file).stat().st_size > 10_000
    names = {t.name for t in res.tables}
    assert {"table_2_1_2", "rayleigh", "tip_mass_identification", "convergence"} <= names
    for t in res.tables:
        assert (tmp_path / f"{t.name}.csv").is_file() and (tmp_path / f"{t.name}.md").is_file()
    table = next(t for t in res.tables if t.name == "table_2_1_2")
    assert len(table.rows) == 8
    for row in table.rows:  # mode, method, thesis, toolkit, vs thesis %, ...
        assert abs(row[4]) < (0.1 if row[0] == 1 else 0.6)
    titles = " ".join(d.title for d in res.discrepancies).lower()
    for word in ("rayleigh", "a.1-3", "a.3-9", "tip mass", "2.1.2-2"):
        assert word in titles
    assert not any(n.startswith("WARNING") for n in res.notes)
