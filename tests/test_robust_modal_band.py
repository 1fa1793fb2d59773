"""Scenario-robust hinf and h2 on a modal host (issue 20: every solver on every host).

Oracles, written here with numpy/scipy, independent of absorber_opt.design:
(1) the receptance of the coupled M, C, K of a 3-dof chain with its absorber attached as a
    fourth dof (``(K - w^2 M + i w C) x = F`` solved at every frequency); a scenario's
    chain has ``K`` times ``f_h^2`` and ``C`` times ``f_h`` (Rayleigh damping: every
    mode's frequency times ``f_h``, its damping ratio kept), the absorber its stiffness
    times ``f_t^2`` and damping times ``f_t f_z``; the objective is ``w_o |x_o| k_ref /
    max|F|`` with ``k_ref = (2 pi f_1)^2 m_ref``, ``f_1`` the scenario chain's first natural
    frequency from scipy's eigh and ``m_ref`` the reference mass given to the host;
(2) hinf: the largest of it over the band, every load case and output, by a dense grid,
    the band ends and a golden-section search in every bracketed local maximum;
(3) h2: ``sum (1 / w_1) int |.|^2 dw`` over the band by scipy.integrate.quad split at the
    chain's and the absorber's natural frequencies;
(4) rivals: scipy's Nelder-Mead on the oracle's worst case, from the solver's design and
    from the nominal optimum.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from absorber_opt.design.modal_host import modal_host
from absorber_opt.design.objectives import hinf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.tradeoffs import Tolerances, robust_design, scenarios
from absorber_opt.model import MCK

M = np.diag([1.0, 1.0, 1.0])  # kg
K = 1e4 * np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])  # N/m
C = 0.5 * M + 1e-4 * K  # N s/m, Rayleigh
DOFS = ("x1", "x2", "x3")
M_REF = 1.0  # kg: the reference mass the mass ratio refers to
MU = 0.05  # the absorber's mass ratio (fixed): the design is its damping ratio and tuning
BOX = ((0.01, 0.4), (4.0, 12.0))  # damping ratio (-), tuning (Hz)
BAND = (4.0, 12.0)  # Hz, about the chain's first mode (7.08 Hz)
CASES = ({"x3": 1.0}, {"x1": 2.0})  # N: two load cases
OUTPUTS = {"x3": 1.0, "x2": 0.5}  # output weights
GOLDEN = (math.sqrt(5) - 1) / 2


# ----------------------------------------------------------------------------- oracles
def curves(f_hz, fac, zeta: float, f_t: float) -> np.ndarray:
    """``w_o |x_o| k_ref / max|F|`` of every load case and output, (4, n_f)."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    m_a = MU * M_REF
    w_a = 2 * math.pi * f_t
    k_a, c_a = m_a * w_a**2 * fac[2] ** 2, 2 * zeta * m_a * w_a * fac[2] * fac[3]
    Mc, Cc, Kc = (np.zeros((4, 4)) for _ in range(3))
    Mc[:3, :3], Cc[:3, :3], Kc[:3, :3] = M, C * fac[0], K * fac[0] ** 2
    Mc[3, 3] = m_a
    for mat, v in ((Cc, c_a), (Kc, k_a)):  # the absorber between x3 and its own dof
        mat[np.ix_([2, 3], [2, 3])] += v * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k_ref = first_frequency(fac[0]) ** 2 * M_REF
    w = 2 * np.pi * f
    Z = Kc[None] - w[:, None, None] ** 2 * Mc[None] + 1j * w[:, None, None] * Cc[None]
    F = np.zeros((4, len(CASES)))  # one column a load case, N
    for j, case in enumerate(CASES):
        for p, v in case.items():
            F[DOFS.index(p), j] = v
    x = np.linalg.solve(Z, np.broadcast_to(F, (len(f), *F.shape)))  # (n_f, 4, cases)
    rows = []
    for j, case in enumerate(CASES):
        scale = k_ref / max(abs(v) for v in case.values())
        rows += [wo * np.abs(x[:, DOFS.index(o), j]) * scale for o, wo in OUTPUTS.items()]
    return np.array(rows)


@functools.cache
def first_frequency(f_h: float) -> float:
    """The scenario chain's first natural frequency, rad/s (scipy's eigh)."""
    return math.sqrt(scipy.linalg.eigh(K * f_h**2, M, eigvals_only=True)[0])


def peak(fac, zeta: float, f_t: float, n: int = 4001, band=BAND) -> float:
    """True hinf of the scenario: a dense grid, the band ends and a golden-section search
    in every bracketed interior maximum of every curve (all brackets at once)."""
    f = np.linspace(*band, n)
    y = curves(f, fac, zeta, f_t)
    rows, js = np.nonzero((y[:, 1:-1] >= y[:, :-2]) & (y[:, 1:-1] >= y[:, 2:]))
    a, b = f[js], f[js + 2]  # the grid neighbours of each maximum f[js + 1]
    for _ in range(24):  # the bracket 0.618^24 = 1e-5 of a grid step
        c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
        yc = curves(np.r_[c, d], fac, zeta, f_t)[np.r_[rows, rows], np.arange(2 * len(rows))]
        left = yc[: len(rows)] > yc[len(rows) :]
        a, b = np.where(left, a, c), np.where(left, d, b)
    inner = curves(0.5 * (a + b), fac, zeta, f_t)[rows, np.arange(len(rows))]
    return float(max(y.max(), inner.max(initial=0.0)))


def worst(factors, zeta: float, f_t: float, n: int = 4001) -> float:
    return max(peak(fac, zeta, f_t, n) for fac in factors)


def h2_value(fac, zeta: float, f_t: float) -> float:
    """``sum over curves (1 / w_1) int_band y^2 dw`` by quad, split at the resonances."""
    w1 = first_frequency(fac[0])
    splits = [f_t * fac[2], *(np.sqrt(scipy.linalg.eigvalsh(K * fac[0] ** 2, M)) / 2 / math.pi)]
    edges = np.unique(np.clip([*BAND, *splits], *BAND))
    total = 0.0
    for r in range(4):
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            v, _ = scipy.integrate.quad(
                lambda f, r=r: curves([f], fac, zeta, f_t)[r, 0] ** 2,
                a,
                b,
                epsabs=0,
                epsrel=1e-12,
                limit=200,
            )
            total += v * 2 * math.pi / w1
    return total


def design_of(absorbers) -> tuple[float, float]:
    (a,) = absorbers
    assert a.mass == pytest.approx(MU * M_REF, rel=1e-12)
    return a.damping_ratio, a.tuning_hz


def nelder_mead(fun, x0) -> float:
    """Nelder-Mead's minimum from ``x0``, its first simplex 2 % of the box about it."""
    x0 = np.asarray(x0, dtype=float)
    simplex = [x0, *(x0 + 0.02 * np.diag([b - a for a, b in BOX]))]
    options = {
        "xatol": 1e-8,
        "fatol": 1e-11,
        "initial_simplex": np.clip(simplex, *zip(*BOX, strict=True)),
    }
    r = scipy.optimize.minimize(fun, x0, method="Nelder-Mead", bounds=BOX, options=options)
    return float(r.fun)


# ----------------------------------------------------------------------------- problem
def problem(objective) -> DesignProblem:
    mck = MCK(M, C, K, DOFS, attachment_dof="x3")
    host = modal_host(mck, list(DOFS), n_modes=3, reference="x3", reference_mass=M_REF)
    prob = DesignProblem(host)
    prob.add_absorber("x3", MU, BOX[0], BOX[1])
    for case in CASES:
        prob.add_load_case(case, [7.0])
    prob.set_outputs(OUTPUTS)
    if isinstance(objective, str):
        return prob.minimize(objective, bands_hz=[BAND])
    return prob.minimize(objective)


FACTORS = scenarios(3, 1, Tolerances(0.05, 0.03, 0.2), seed=3)


def test_one_unit_scenario_is_the_plain_modal_hinf_solve():
    prob = problem(hinf([BAND], rtol=1e-10))
    plain = prob.solve("ipopt", rtol=1e-10)
    assert plain.success, plain.status
    absorbers, value, ok, status = robust_design(prob, np.ones((1, 4)))
    assert ok, status
    assert value == pytest.approx(plain.objective, rel=1e-7)
    assert value == pytest.approx(peak(np.ones(4), *design_of(absorbers)), rel=1e-7)


@pytest.mark.slow  # 5-11 s of CPU: CI's slow suite runs it
def test_worst_case_modal_hinf_is_the_oracles_minimax():
    prob = problem(hinf([BAND], rtol=1e-8))  # on the squared peak: within 1e-6 of it
    nominal = design_of(prob.solve("ipopt").absorbers)
    absorbers, value, ok, status = robust_design(prob, FACTORS)
    assert ok, status
    mine = design_of(absorbers)
    assert value == pytest.approx(worst(FACTORS, *mine), rel=1e-7)
    for x0 in (mine, nominal):  # no worse than a local search of the oracle's minimax
        assert value <= nelder_mead(lambda v: worst(FACTORS, *v, n=801), x0) * (1 + 1e-6)
    assert value < worst(FACTORS, *nominal)  # and better than the nominal optimum


@pytest.mark.slow  # 5-11 s of CPU: CI's slow suite runs it
def test_percentile_modal_hinf_is_the_oracles_kth_smallest():
    factors = scenarios(4, 1, Tolerances(0.05, 0.03, 0.2), seed=5)
    absorbers, value, ok, status = robust_design(
        problem(hinf([BAND], rtol=1e-8)), factors, percentile=50
    )
    assert ok, status
    peaks = np.sort([peak(fac, *design_of(absorbers)) for fac in factors])
    assert value == pytest.approx(peaks[1], rel=1e-7)


def test_worst_case_modal_h2_is_the_oracles_minimax():
    prob = problem("h2")
    absorbers, value, ok, status = robust_design(prob, FACTORS)
    assert ok, status
    mine = design_of(absorbers)
    assert value == pytest.approx(max(h2_value(fac, *mine) for fac in FACTORS), rel=1e-7)


def test_psd_h2_on_a_modal_host_is_refused_in_one_line():
    from absorber_opt.design.objectives import psd_h2
    from absorber_opt.design.spectra import band_white

    prob = problem(psd_h2(band_white(BAND)))
    with pytest.raises(ValueError) as exc:
        robust_design(prob, np.ones((1, 4)))
    assert "not 'psd_h2'" in str(exc.value) and "\n" not in str(exc.value)


# ----------------------------------------------------------------------------- the CLI
STUDY = """
[meta]
title = "Test beam, modal host: tip absorber, hinf over the first mode's band"
[host]
kind = "modal"
model = "test_beam"
method = "lumped"
segments = 10
modes = 3
residual = true
reference = "w10"
reference_mass = "modal"
[objective]
kind = "hinf"
band_hz = [10.0, 30.0]
[[absorbers]]
at = "w10"
mass_ratio = 0.05
damping_ratio = [0.005, 0.5]
tuning_hz = [10.0, 30.0]
[[load_cases]]
name = "tip force"
forces = [{ dof = "w10", amplitude_N = 1.0, phase_deg = 0.0 }]
frequencies_hz = [20.0]
[[outputs]]
dof = "w10"
weight = 1.0
[[outputs]]
dof = "w6"
weight = 0.5
"""


def beam_peak(host, fac, absorber, band=(10.0, 30.0), n=4001) -> float:
    """The study's hinf in one scenario by modal superposition of the host's modes (its
    frequencies times ``f_h``, damping ratios kept, residual over ``f_h^2``) with the
    absorber's point impedance at w10; a dense grid, then golden sections."""
    i10, i6 = host.points.index("w10"), host.points.index("w6")
    w_r = 2 * np.pi * host.frequencies_hz * fac[0]
    k_ref = w_r[0] ** 2 * host.reference_mass
    m, k, c = absorber.mass, absorber.stiffness * fac[2] ** 2, absorber.damping * fac[2] * fac[3]

    def y(f):
        w = 2 * np.pi * np.atleast_1d(f)[:, None]
        den = w_r**2 - w**2 + 2j * host.damping_ratios * w_r * w

        def H(a, b):  # the receptance between points a and b
            modal = (host.shapes[a] * host.shapes[b] / den).sum(1)
            return modal + host.residual[a, b] / fac[0] ** 2

        z = -(w[:, 0] ** 2) * m * (k + 1j * w[:, 0] * c) / (k - m * w[:, 0] ** 2 + 1j * w[:, 0] * c)
        xp = H(i10, i10) / (1 + H(i10, i10) * z)
        x6 = H(i6, i10) - H(i6, i10) * z * xp
        return np.array([np.abs(xp), 0.5 * np.abs(x6)]) * k_ref

    f = np.linspace(*band, n)
    v = y(f)
    best = float(v.max())
    for r, vr in enumerate(v):
        for j in np.flatnonzero((vr[1:-1] >= vr[:-2]) & (vr[1:-1] >= vr[2:])) + 1:
            a, b = f[j - 1], f[j + 1]
            for _ in range(30):
                cc, dd = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
                yc, yd = y([cc, dd])[r]
                a, b = (a, dd) if yc > yd else (cc, b)
            best = max(best, float(y([0.5 * (a + b)])[r, 0]))
    return best


def test_robustness_cli_on_a_modal_hinf_study(tmp_path, capsys):
    import json

    from absorber_opt.cli import main
    from absorber_opt.design.study import load_study

    path = tmp_path / "beam_modal_hinf.toml"
    path.write_text(STUDY)
    assert main(["robustness", str(path), "--robust", "4", "--samples", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["robust"]
    (a,) = out["absorbers"]
    host = load_study(str(path)).problem().host
    factors = scenarios(4, 1, Tolerances(), seed=1)  # the CLI's: its seed (0) + 1
    absorber = type("A", (), {"mass": a["mass_kg"], "stiffness": a["stiffness_N_per_m"]})()
    absorber.damping = a["damping_Ns_per_m"]
    worst_peak = max(beam_peak(host, fac, absorber) for fac in factors)
    assert out["value"] == pytest.approx(worst_peak, rel=1e-7)


def test_worst_case_modal_drive_takes_a_hysteretic_absorber():
    # its loss factor is a linked device's extra in the coupling: the drive scenario NLP
    # left it out and failed inside CasADi ("Error in Function::call for 'coupled_point'")
    mck = MCK(M, C, K, DOFS, attachment_dof="x3")
    host = modal_host(mck, list(DOFS), n_modes=3, reference="x3", reference_mass=M_REF)
    prob = DesignProblem(host)
    prob.add_absorber("x3", MU, tuning_hz=BOX[1], device="hysteretic", loss_factor=(0.02, 0.6))
    prob.add_load_case({"x3": 1.0}, [7.0])
    absorbers, value, ok, status = robust_design(prob.minimize("drive"), FACTORS)
    assert ok, status
    (a,) = absorbers

    def drive(fac) -> float:  # |x3| k_ref / F at 7 Hz, the absorber k (1 + i eta) to x3
        k_a = a.stiffness * fac[2] ** 2 * (1 + 1j * a.loss_factor * fac[3])
        Z = np.zeros((4, 4), complex)
        Z[:3, :3] = K * fac[0] ** 2 - (2 * np.pi * 7.0) ** 2 * M + 2j * np.pi * 7.0 * C * fac[0]
        Z[3, 3] = -((2 * np.pi * 7.0) ** 2) * a.mass
        Z[np.ix_([2, 3], [2, 3])] += k_a * np.array([[1.0, -1.0], [-1.0, 1.0]])
        x = np.linalg.solve(Z, np.array([0.0, 0.0, 1.0, 0.0]))
        return abs(x[2]) * first_frequency(fac[0]) ** 2 * M_REF

    assert value == pytest.approx(max(drive(fac) for fac in FACTORS), rel=1e-9)


def test_a_stroke_limit_is_refused_in_one_line_not_ignored(tmp_path, capsys):
    # the scenario NLP builds no stroke rows: its design would not meet the limit
    prob = problem("hinf").subject_to(stroke_m=1e-3)
    with pytest.raises(ValueError) as exc:
        robust_design(prob, FACTORS)
    assert "stroke_m" in str(exc.value) and "\n" not in str(exc.value)
    from absorber_opt.cli import main

    path = tmp_path / "stroke.toml"
    path.write_text(STUDY + "[constraints]\nstroke_m = 0.002\n")
    assert main(["robustness", str(path), "--robust", "3", "--samples", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[constraints] stroke_m" in err[0] and str(path) in err[0], err


def test_the_rotor_speed_moves_a_modal_hinf_band():
    """--rpm-tol on a modal hinf study: each scenario's band is the nominal one times its
    rotor speed factor, as on a 1-DOF host (a red-team pass found it ignored); the
    oracle's peak over that band, and the scenario NLP's band, agree."""
    from absorber_opt.design.tradeoffs import _ModalScenario, perturbed, scenario_value

    prob = problem("hinf")
    prob.check()
    design = prob.absorbers_at(np.full(len(prob.variables), 0.5))
    zeta, f_t = design_of(design)
    factors = scenarios(4, 1, Tolerances(0.05, 0.03, 0.2, 0.1), seed=5)
    assert np.ptp(factors[:, 1]) > 0.05  # the speeds spread
    for fac in factors:
        host, absorbers = perturbed(prob.host, design, fac)
        band = (BAND[0] * fac[1], BAND[1] * fac[1])
        oracle = peak((fac[0], fac[1], fac[2], fac[3]), zeta, f_t, band=band)
        assert scenario_value(prob, host, absorbers, fac[1]) == pytest.approx(oracle, rel=1e-7)
        np.testing.assert_allclose(_ModalScenario(prob, fac).problem.bands_hz, [band], rtol=1e-15)
