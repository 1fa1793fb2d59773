"""Issue 22: spectrum-weighted h2, the chatter objective, the objective registry, placement.

Every oracle is computed here: the host response from mass, damping and stiffness matrices
assembled in this file, integrals by scipy's adaptive quadrature, derivatives by 4th-order
finite differences, optima by differential evolution + Nelder-Mead, placements by solving
every pair directly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design import spectra
from absorber_opt.design.h2_lyapunov import dimensionless_parameters
from absorber_opt.design.problem import DesignProblem
from absorber_opt.errors import InputError

HOST = Host(10.0, 4e5, 20.0)


def _tmd(mass, f_hz, zeta):
    w = 2 * math.pi * f_hz
    return Absorber(mass, mass * w * w, 2 * zeta * mass * w)


DESIGN = (_tmd(0.5, 30.0, 0.08), _tmd(0.3, 34.0, 0.05))


def _matrices(host: Host, absorbers):
    """Mass, damping, stiffness matrices of host (dof 0) and absorbers, built here."""
    n = len(absorbers) + 1
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[0, 0], C[0, 0], K[0, 0] = host.mass, host.damping, host.stiffness
    for j, a in enumerate(absorbers, start=1):
        M[j, j] = a.mass
        for X, v in ((K, a.stiffness), (C, a.damping)):
            X[0, 0] += v
            X[j, j] += v
            X[0, j] -= v
            X[j, 0] -= v
    return M, C, K


def _receptance(w, host: Host, absorbers):
    """Host receptance X/F (m/N) at w (rad/s, scalar or array) by direct solves."""
    M, C, K = _matrices(host, absorbers)
    w = np.asarray(w, dtype=float)
    wc = w.reshape(-1, 1, 1)
    Z = K[None] - wc * wc * M[None] + 1j * wc * C[None]
    rhs = np.zeros((len(wc), M.shape[0], 1), dtype=complex)
    rhs[:, 0, 0] = 1.0
    x = np.linalg.solve(Z, rhs)[:, 0, 0]
    return x.reshape(w.shape) if w.ndim else complex(x[0])


def _kanai_tajimi_psd(f, fg, zg, level):
    r2, d = (f / fg) ** 2, (2 * zg * f / fg) ** 2
    return level * (1 + d) / ((1 - r2) ** 2 + d)


def _bandpass_psd(f, f0, spread, level):
    z = spread / (2 * f0)
    r2, d = (f / f0) ** 2, (2 * z * f / f0) ** 2
    return level * d / ((1 - r2) ** 2 + d)


def _quad_oracle(psd, host, absorbers, breaks_hz) -> float:
    """(1/omega_n) integral_0^inf |X k|^2 S d omega, adaptive quadrature split at breaks."""
    wn = math.sqrt(host.stiffness / host.mass)

    def f(w):
        return abs(_receptance(w, host, absorbers) * host.stiffness) ** 2 * psd(w / (2 * math.pi))

    cuts = [0.0, *sorted(2 * math.pi * b for b in breaks_hz), 2 * math.pi * 5000.0]
    total = sum(
        scipy.integrate.quad(f, a, b, epsabs=0, epsrel=1e-13, limit=2000)[0]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    )
    total += scipy.integrate.quad(f, cuts[-1], np.inf, epsabs=0, epsrel=1e-12, limit=500)[0]
    return total / wn


RESONANCES = (25.0, 29.0, 30.0, 31.0, 34.0, 36.0)
CASES = {
    "kanai_tajimi": (
        spectra.kanai_tajimi(25.0, 0.3, 2.0),
        lambda f: _kanai_tajimi_psd(f, 25.0, 0.3, 2.0),
        (25.0,),
    ),
    "rotor_harmonics": (
        spectra.rotor_harmonics([20.0, 40.0], 1.0, [1.0, 0.5]),
        lambda f: _bandpass_psd(f, 20.0, 1.0, 1.0) + _bandpass_psd(f, 40.0, 1.0, 0.5),
        (19.5, 20.0, 20.5, 39.5, 40.0, 40.5),
    ),
    "band_white": (
        spectra.band_white((15.0, 45.0), 3.0),
        lambda f: np.where((f >= 15.0) & (f <= 45.0), 3.0, 0.0),
        (15.0, 45.0),
    ),
    "table": (
        spectra.TableSpectrum((5.0, 20.0, 33.0, 60.0), (0.0, 1.0, 4.0, 0.5)),
        lambda f: np.interp(f, [5, 20, 33, 60], [0, 1, 4, 0.5], left=0, right=0),
        (5.0, 20.0, 33.0, 60.0),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_psd_h2_equals_quadrature_of_h2_times_s(name):
    spectrum, psd, breaks = CASES[name]
    obj = spectra.psd_h2(spectrum)
    for absorbers in ((), DESIGN):
        oracle = _quad_oracle(psd, HOST, absorbers, breaks + RESONANCES)
        assert obj.value(HOST, absorbers) == pytest.approx(oracle, rel=1e-8)
    # the form the solvers see agrees too: the callback (rational) or the refined quadrature
    import casadi as cs

    m, c, k = HOST.mass, HOST.damping, HOST.stiffness
    ma = [a.mass for a in DESIGN]
    ca = [a.damping for a in DESIGN]
    ka = [a.stiffness for a in DESIGN]
    state = obj.initial_state(HOST, DESIGN)
    expr = obj.expressions(m, c, k, ma, ca, ka, [], state)
    oracle = _quad_oracle(psd, HOST, DESIGN, breaks + RESONANCES)
    assert float(cs.evalf(expr)) == pytest.approx(oracle, rel=1e-8)


def _fd4(f, x, h):
    """4th-order central differences of f (scalar or array valued) at x, steps h[i]."""
    cols = []
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h[i]
        cols.append((-f(x + 2 * e) + 8 * f(x + e) - 8 * f(x - e) + f(x - 2 * e)) / (12 * h[i]))
    return np.array(cols)


def test_shaped_lyapunov_gradient_and_hessian_pass_finite_differences():
    eng = spectra.ShapedLyapunovH2(2, ("kt", "bp"))
    theta = np.array(
        dimensionless_parameters(1.0, 0.01, 1.0, [0.05, 0.03], [0.01, 0.008], [0.045, 0.03]),
        dtype=float,
    )
    data = np.array([1.2, 0.3, 1.0, 0.9, 0.05, 0.5])
    h = 1e-4 * np.maximum(np.abs(theta), 1e-2)
    g, H = eng.gradient(theta, data), eng.hessian(theta, data)
    g_fd = _fd4(lambda x: eng.value(x, data), theta, h)
    H_fd = _fd4(lambda x: eng.gradient(x, data).copy(), theta, h)
    assert np.max(np.abs(g - g_fd)) <= 1e-7 * np.max(np.abs(g))
    assert np.max(np.abs(H - H_fd)) <= 1e-6 * np.max(np.abs(H))
    assert np.allclose(H, H.T, rtol=0, atol=1e-12 * np.max(np.abs(H)))
    # the ill-conditioned path (real Schur form) gives the same derivatives
    eng.max_condition = 0
    eng._key = None
    assert np.allclose(eng.gradient(theta, data), g, rtol=1e-9, atol=1e-12 * np.abs(g).max())
    assert np.allclose(eng.hessian(theta, data), H, rtol=1e-8, atol=1e-10 * np.abs(H).max())


@pytest.mark.parametrize("name", ["kanai_tajimi", "table"])
def test_psd_h2_derivatives_in_the_design_variables(name):
    """CasADi's gradient and Hessian of the objective in the scaled design variables, as
    the solvers see them, against 4th-order differences of the numpy value."""
    import casadi as cs

    obj = spectra.psd_h2(CASES[name][0])
    prob = _problem(obj)
    s0 = np.array([0.4, 0.3, 0.45, 0.6, 0.5, 0.7])
    state = obj.initial_state(HOST, prob.absorbers_at(s0))
    s = cs.MX.sym("s", len(s0))
    ma, ca, ka = prob.physical([s[i] for i in range(len(s0))])
    f = obj.expressions(HOST.mass, HOST.damping, HOST.stiffness, ma, ca, ka, [], state)
    grad = cs.Function("g", [s], [cs.gradient(f, s)])
    hess = cs.Function("h", [s], [cs.hessian(f, s)[0]])
    if name == "table":  # the quadrature's own value, on its fixed rule
        rule = obj.rule(*state)

        def value(x):
            return obj.quadrature_value(HOST, prob.absorbers_at(x), rule)
    else:

        def value(x):
            return obj.value(HOST, prob.absorbers_at(x))

    h = np.full(len(s0), 1e-4)
    g = np.array(grad(s0)).ravel()
    H = np.array(hess(s0))
    assert np.max(np.abs(g - _fd4(value, s0, h))) <= 1e-7 * np.max(np.abs(g))
    H_fd = _fd4(lambda x: np.array(grad(x)).ravel(), s0, h)
    assert np.max(np.abs(H - H_fd)) <= 1e-6 * np.max(np.abs(H))


def _problem(objective, n=2, budget=0.1):
    prob = DesignProblem(HOST)
    for _ in range(n):
        prob.add_absorber((0.02, 0.1), (0.01, 0.4), (15.0, 50.0))
    prob.subject_to(total_mass_ratio=budget)
    return prob.minimize(objective)


@pytest.mark.parametrize("name", sorted(CASES))
def test_psd_h2_solves_by_ipopt_and_registry(name):
    from absorber_opt.design.objectives import OBJECTIVES

    obj = OBJECTIVES["psd_h2"](CASES[name][0])
    sol = _problem(obj).solve("ipopt")
    assert sol.success, sol.status
    assert sol.objective_kind == "psd_h2"
    # a local optimum: no better design nearby (the value is the exact one)
    prob = _problem(obj)
    s = prob.scaled_from(sol.absorbers)
    rng = np.random.default_rng(0)
    for _ in range(20):
        t = np.clip(s + 1e-3 * rng.standard_normal(len(s)), 0, 1)
        if prob.constraint_violation(t) <= 0:
            assert obj.value(HOST, prob.absorbers_at(t)) >= sol.objective * (1 - 1e-9)


def test_psd_table_from_file(tmp_path):
    p = tmp_path / "psd.csv"
    p.write_text("frequency_hz,psd\n5,0\n20,1\n33,4\n60,0.5\n", encoding="utf-8")
    table = spectra.read_spectrum(p)
    assert table == CASES["table"][0]
    assert spectra.psd_h2(str(p)).value(HOST, DESIGN) == pytest.approx(
        spectra.psd_h2(table).value(HOST, DESIGN), rel=1e-14
    )
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz,psd\n5,0\n20,x\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.csv: row 3"):
        spectra.read_spectrum(bad)
    bad.write_text("5,1\n4,1\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.csv: .*increasing"):
        spectra.read_spectrum(bad)


# ------------------------------------------------------------------ chatter
K_TOOL = 2e7
W_TOOL = 2 * math.pi * 800.0
TOOL = Host(K_TOOL / W_TOOL**2, K_TOOL, 2 * 0.03 * math.sqrt(K_TOOL * K_TOOL / W_TOOL**2))
BAND = (500.0, 1200.0)


def _neg_real(f_hz, host, absorbers):
    w = 2 * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
    return -_receptance(w, host, absorbers).real * host.stiffness


def _chatter_oracle(host, absorbers) -> float:
    """max over the band of -Re H k: a 2001-point grid, each local maximum polished by
    a bounded Brent search."""
    import scipy.optimize

    f = np.geomspace(*BAND, 2001)
    a = _neg_real(f, host, absorbers)
    best = max(a[0], a[-1])
    for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -_neg_real(x, host, absorbers)[0],
            bounds=(f[i - 1], f[i + 1]),
            method="bounded",
            options={"xatol": 1e-9},
        )
        best = max(best, -r.fun)
    return float(best)


def _tool_problem():
    from absorber_opt.design.objectives import OBJECTIVES

    prob = DesignProblem(TOOL)
    prob.add_absorber(0.05, (0.01, 0.5), BAND)
    return prob.minimize(OBJECTIVES["chatter"](BAND))


def test_chatter_value_is_the_most_negative_real_part():
    prob = _tool_problem()
    for absorbers in ((), (_tmd(0.05 * TOOL.mass, 850.0, 0.12),)):
        assert prob.objective.value(TOOL, absorbers) == pytest.approx(
            _chatter_oracle(TOOL, absorbers), rel=1e-9
        )
        assert prob.objective.min_real_part(TOOL, absorbers) == pytest.approx(
            -_chatter_oracle(TOOL, absorbers) / K_TOOL, rel=1e-9
        )


@pytest.fixture(scope="module")
def chatter_global():
    """The chatter optimum of the 5 % absorber by differential evolution + Nelder-Mead."""
    import scipy.optimize

    def j(x):  # damping ratio, tuning (Hz)
        return _chatter_oracle(TOOL, (_tmd(0.05 * TOOL.mass, x[1], x[0]),))

    bounds = [(0.01, 0.5), BAND]
    # 20 generations put DE in the basin that 60 (its own convergence, 1272 evaluations)
    # did: Nelder-Mead ends on the same value to 1e-16 from either, and from 10
    de = scipy.optimize.differential_evolution(
        j, bounds, seed=1, tol=1e-8, maxiter=20, popsize=12, polish=False
    )
    nm = scipy.optimize.minimize(
        j,
        de.x,
        method="Nelder-Mead",
        bounds=bounds,
        options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 2000},
    )
    return float(nm.fun)


@pytest.mark.parametrize("method", ["ipopt", "penalty"])
def test_chatter_optimum_no_worse_than_global_search(method, chatter_global):
    prob = _tool_problem()
    sol = prob.solve(method)
    assert sol.success, sol.status
    assert _chatter_oracle(TOOL, sol.absorbers) == pytest.approx(sol.objective, rel=1e-9)
    assert sol.objective <= chatter_global * (1 + 1e-6)


# ------------------------------------------------------------------ examples 9 and 10
def _run_example(name, tmp_path, monkeypatch) -> dict:
    import runpy
    import sys
    from pathlib import Path

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [name])
    path = Path(__file__).resolve().parents[1] / "docs" / "examples" / name
    return runpy.run_path(str(path), run_name="__main__")


def test_example_09_user_objective(tmp_path, monkeypatch):
    import scipy.optimize

    from absorber_opt.design.objectives import OBJECTIVES

    ns = _run_example("ex09_user_objective.py", tmp_path, monkeypatch)
    try:
        host, sol, pen = ns["host"], ns["sol"], ns["PENALTY"]

        def j(a):  # the objective, from direct solves
            amp = sum(abs(_receptance(2 * math.pi * f, host, a)) * host.stiffness for f in (18, 22))
            return amp + pen * sum(x.mass for x in a) / host.mass

        assert j(sol.absorbers) == pytest.approx(sol.objective, rel=1e-12)
        bounds = [(0.01, 0.3), (0.005, 0.3), (10.0, 30.0)]
        best = sol.absorbers[0]
        x0 = [best.mass / host.mass, best.damping_ratio, best.tuning_hz]

        def jx(x):
            return j((_tmd(x[0] * host.mass, x[2], x[1]),))

        nm = scipy.optimize.minimize(
            jx, x0, method="Nelder-Mead", bounds=bounds, options={"xatol": 1e-10, "fatol": 1e-13}
        )
        assert sol.objective <= nm.fun * (1 + 1e-8)
        assert 0.01 < x0[0] < 0.3  # the mass is traded, not at a bound
    finally:
        OBJECTIVES.pop("drive_mass", None)


def test_example_10_chatter(tmp_path, monkeypatch):
    ns = _run_example("ex10_chatter.py", tmp_path, monkeypatch)
    host, designs, rows = ns["host"], ns["designs"], ns["rows"]
    for name, absorbers in designs.items():
        assert rows[name]["min_re"] == pytest.approx(
            -_chatter_oracle(host, absorbers) / host.stiffness, rel=1e-9
        )
    # a bare 1-DOF host: min Re H = -1 / (4 zeta (1 + zeta) k) (at w = wn sqrt(1 + 2 zeta))
    assert rows["bare tool"]["min_re"] == pytest.approx(-1 / (4 * 0.03 * 1.03 * 2e7), rel=1e-9)
    assert rows["chatter design"]["b_lim_mm"] > 1.4 * rows["hinf design"]["b_lim_mm"]
    assert rows["hinf design"]["peak"] < rows["chatter design"]["peak"]


# ------------------------------------------------------------------ placement
def test_placement_picks_the_best_of_all_pairs():
    """2 absorbers over 6 candidate dofs of beam_modal's beam: the library's choice, run on
    two processes, is the best of all 15 pairs, each solved here directly."""
    from itertools import combinations

    from absorber_opt.design.modal_problem import ModalDesignProblem
    from absorber_opt.design.placement import Placement, table
    from absorber_opt.design.study import load_study

    study = load_study("studies/beam_modal.toml")
    study = type(study)(**{**study.__dict__, "specs": ()})  # no absorbers of its own
    spec = {"mass_ratio": (0.05, 0.15), "damping_ratio": (0.005, 0.5), "tuning_hz": (15.0, 45.0)}
    candidates = ("w5", "w6", "w7", "w8", "w9", "w10")
    placement = Placement.of_study(study, spec, candidates, 2)
    rows = placement.run(workers=2)
    assert len(rows) == 15 and all(r["success"] for r in rows)

    direct = {}
    for pair in combinations(candidates, 2):
        prob = ModalDesignProblem(placement.study.host)
        for d in pair:
            prob.add_absorber(at=d, **spec)
        for c in study.load_cases:
            prob.add_load_case(c.forces, c.frequencies_hz, c.weights, c.name)
        prob.set_outputs(study.outputs)
        prob.minimize("drive")
        sol = prob.solve("ipopt")
        assert sol.success
        direct[pair] = sol.objective
    # each pair solved here from one default start: the placement, from its physical
    # starts, is no worse on any pair (better on 6, single starts stopping at local optima;
    # test_placement_cli holds the ranking against a multistart of the test's own)
    best = min(direct, key=direct.get)
    assert tuple(rows[0]["dofs"]) == best
    assert rows[0]["objective"] <= direct[best] * (1 + 1e-9)
    for r in rows:
        assert r["objective"] <= direct[tuple(r["dofs"])] * (1 + 1e-9), r
    ranked = [r["objective"] for r in table(rows)]
    assert ranked == sorted(ranked)
