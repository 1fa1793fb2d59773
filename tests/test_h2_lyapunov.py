"""The Lyapunov h2 engine (value, adjoint gradient, Hessian, CasADi callback) against
independent oracles: quadrature of |X|^2, a Kronecker Lyapunov solve, finite differences,
Warburton's closed form, and IPOPT on the previous engine's Kronecker expression."""

import math

import casadi as cs
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.h2_lyapunov import (
    LyapunovH2,
    SingularLyapunov,
    dimensionless_parameters,
    h2_expression,
    pattern,
    state_matrix,
)
from absorber_opt.design.objectives import h2
from absorber_opt.design.problem import DesignProblem, total_mass_ratio


def host_and_absorbers(n, seed=0, zeta_host=0.02):
    rng = np.random.default_rng(seed)
    host = Host.from_frequency(1.7, 3.0, zeta_host)
    absorbers = [
        Absorber.from_ratios(
            1.7, rng.uniform(0.005, 0.04), rng.uniform(2.4, 3.6), rng.uniform(0.02, 0.4)
        )
        for _ in range(n)
    ]
    return host, absorbers


def theta_of(host, absorbers):
    ma = [a.mass for a in absorbers]
    ca = [a.damping for a in absorbers]
    ka = [a.stiffness for a in absorbers]
    theta = dimensionless_parameters(host.mass, host.damping, host.stiffness, ma, ca, ka)
    return np.array(theta, dtype=float)


def mck(host, absorbers):
    """Dimensionless M, C, K (M/m, C/sqrt(k m), K/k), written here from the physics: the
    host on its spring and damper, each absorber's spring and damper to the host."""
    m, k = host.mass, host.stiffness
    n = len(absorbers) + 1
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[0, 0], C[0, 0], K[0, 0] = 1.0, host.damping / math.sqrt(k * m), 1.0
    for j, a in enumerate(absorbers, start=1):
        M[j, j] = a.mass / m
        for mat, v in ((C, a.damping / math.sqrt(k * m)), (K, a.stiffness / k)):
            mat[0, 0] += v
            mat[j, j] += v
            mat[0, j] -= v
            mat[j, 0] -= v
    return M, C, K


def kronecker_h2(host, absorbers):
    """pi P00 from (I x A + A x I) vec P = -vec(B B^T), solved densely."""
    M, C, K = mck(host, absorbers)
    n = len(M)
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    B = np.zeros(2 * n)
    B[n] = 1.0
    L = np.kron(np.eye(2 * n), A) + np.kron(A, np.eye(2 * n))
    P = np.linalg.solve(L, -np.outer(B, B).ravel(order="F")).reshape(2 * n, 2 * n, order="F")
    return math.pi * P[0, 0]


def quadrature_h2(host, absorbers):
    """integral_0^inf |X k / F|^2 d(omega/omega_n) by adaptive quadrature, split at the
    resonances, the tail by the substitution nu = 1/t."""
    M, C, K = mck(host, absorbers)

    def mag2(nu):
        x = np.linalg.solve(K - nu * nu * M + 1j * nu * C, np.eye(len(M))[0])
        return abs(x[0]) ** 2

    res = sorted(math.sqrt(a.stiffness / a.mass / (host.stiffness / host.mass)) for a in absorbers)
    edges = [0.0, *np.linspace(0.5, 1.5, 41), *res, 4.0]
    edges = sorted(set(edges))
    total = sum(
        scipy.integrate.quad(mag2, a, b, epsabs=0, epsrel=1e-12, limit=200)[0]
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    )
    tail = scipy.integrate.quad(
        lambda t: mag2(1 / t) / t**2 if t > 0 else 0.0, 0.0, 0.25, epsabs=0, epsrel=1e-12
    )[0]
    return total + tail


@pytest.mark.parametrize("n", [1, 3, 6])
def test_value_matches_quadrature_and_a_kronecker_solve(n):
    host, absorbers = host_and_absorbers(n, seed=n)
    theta = theta_of(host, absorbers)
    eng = LyapunovH2(n)
    value = eng.value(theta)
    assert value == pytest.approx(kronecker_h2(host, absorbers), rel=1e-11)
    assert value == pytest.approx(quadrature_h2(host, absorbers), rel=1e-8)
    schur = LyapunovH2(n)
    schur.max_condition = 0  # the real Schur path throughout
    assert schur.value(theta) == pytest.approx(value, rel=1e-12)


def test_value_matches_the_sdof_closed_form_and_python_control():
    """No absorber: J = pi/(4 zeta); with two, python-control's H2 norm squared (its own
    Lyapunov solve, SLICOT) times pi (J is the one-sided integral, the norm's 1/(2 pi)
    two-sided)."""
    import control

    zeta = 0.03
    host = Host.from_frequency(2.0, 5.0, zeta)
    eng = LyapunovH2(0)
    assert eng.value([2 * zeta]) == pytest.approx(math.pi / (4 * zeta), rel=1e-12)
    host, absorbers = host_and_absorbers(2, seed=7)
    M, C, K = mck(host, absorbers)
    n = len(M)
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    B = np.zeros((2 * n, 1))
    B[n, 0] = 1.0
    Cm = np.zeros((1, 2 * n))
    Cm[0, 0] = 1.0
    norm = control.norm(control.ss(A, B, Cm, 0), p=2)
    assert LyapunovH2(2).value(theta_of(host, absorbers)) == pytest.approx(
        math.pi * norm**2, rel=1e-9
    )


def test_a_defective_state_matrix_falls_back_to_the_schur_form():
    """A critically damped bare host (c0 = 2 zeta = 2): a double eigenvalue, no eigenvector
    basis. J = pi/(2 c0), dJ/dc0 = -pi/(2 c0^2), d2J/dc0^2 = pi/c0^3."""
    eng = LyapunovH2(0)
    assert type(eng._at([2.0])).__name__ == "_Schur"
    assert eng.value([2.0]) == pytest.approx(math.pi / 4, rel=1e-13)
    assert eng.gradient([2.0])[0] == pytest.approx(-math.pi / 8, rel=1e-13)
    assert eng.hessian([2.0])[0, 0] == pytest.approx(math.pi / 8, rel=1e-13)


def central_differences(fun, x, rel_step=1e-5):
    """Derivative of fun (scalar or array valued) by 4th-order central differences."""
    cols = []
    for i in range(len(x)):
        h = rel_step * max(abs(x[i]), 1e-2)
        e = np.zeros(len(x))
        e[i] = h
        f = [np.asarray(fun(x + s * e), dtype=float) for s in (-2, -1, 1, 2)]
        cols.append((f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("schur", [False, True])
@pytest.mark.parametrize("n", [1, 4])
def test_gradient_and_hessian_match_finite_differences(n, schur):
    host, absorbers = host_and_absorbers(n, seed=10 + n)
    theta = theta_of(host, absorbers)

    def engine():
        e = LyapunovH2(n)
        if schur:
            e.max_condition = 0
        return e

    g = engine().gradient(theta)
    H = engine().hessian(theta)
    g_fd = central_differences(lambda t: engine().value(t), theta)
    H_fd = central_differences(lambda t: engine().gradient(t), theta)
    assert np.abs(g - g_fd).max() <= 1e-7 * np.abs(g).max()
    assert np.abs(H - H_fd).max() <= 1e-6 * np.abs(H).max()
    assert np.array_equal(H, H.T)


def tangent_hessian(theta, n, b=None, C=None):
    """The exact Hessian from one scipy Lyapunov solve per tangent, in physical
    coordinates: A P + P A^T + e_h e_h^T = 0, A^T Q + Q A + pi e_0 e_0^T = 0,
    A dP_l + dP_l A^T + E_l P + P E_l^T = 0, H_il = 2 tr(Q E_i dP_l) + 2 tr(Q E_l dP_i)."""
    pat = pattern(n)
    A = state_matrix(theta, pat)
    E = [state_matrix(np.eye(len(theta))[l], pat) - pat.a0 for l in range(len(theta))]
    B = np.zeros((len(A), 1))
    B[n + 1, 0] = 1.0
    if b is not None:
        B = b[:, None]
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    if C is None:
        C = np.zeros((1, len(A)))
        C[0, 0] = 1.0
    Q = scipy.linalg.solve_continuous_lyapunov(A.T, -math.pi * C.T @ C)
    dP = [scipy.linalg.solve_continuous_lyapunov(A, -(El @ P + P @ El.T)) for El in E]
    M = np.array([[np.trace(Q @ Ei @ dPl) for Ei in E] for dPl in dP])
    return 2 * (M + M.T)


@pytest.mark.parametrize("vectors", [False, True])
@pytest.mark.parametrize(("n", "zeta"), [(6, 0.1), (9, 0.4), (3, 1.5)])
def test_structured_hessian_equals_one_lyapunov_solve_per_tangent(n, zeta, vectors):
    """The O(N^3) Hessian (resolvents of the arrowhead host-absorber matrix) against the
    tangents solved one by one; zeta 1.5: overdamped absorbers, real eigenvalues;
    vectors: another input b and two output rows C (J = pi tr(C P C^T))."""
    host, absorbers = host_and_absorbers(n, seed=20 + n)
    absorbers = [
        Absorber.from_ratios(1.7, a.mass / host.mass, 3.0 * (1 + 0.05 * i), zeta)
        for i, a in enumerate(absorbers)
    ]
    theta = theta_of(host, absorbers)
    rng = np.random.default_rng(n)
    b, C = (rng.standard_normal(2 * n + 2), rng.standard_normal((2, 2 * n + 2)))
    eng = LyapunovH2(n, (b, C) if vectors else None)
    assert type(eng._at(theta)).__name__ == "_Eigen"
    H = eng.hessian(theta)
    H_ref = tangent_hessian(theta, n, *((b, C) if vectors else ()))
    assert np.abs(H - H_ref).max() <= 1e-10 * np.abs(H_ref).max()


def test_casadi_expression_derivatives_match_finite_differences_of_a_kronecker_solve():
    """The callback's value, gradient and Hessian in the physical quantities (CasADi's
    chain rule through theta), against differences of the oracle solve."""
    host, absorbers = host_and_absorbers(3, seed=3)
    n = len(absorbers)
    x = cs.MX.sym("x", 3 * n)
    ma, ca, ka = ([x[q * n + j] for j in range(n)] for q in range(3))
    J = h2_expression(host.mass, host.damping, host.stiffness, ma, ca, ka)
    f = cs.Function("f", [x], [J, cs.gradient(J, x), cs.hessian(J, x)[0]])
    x0 = np.array(
        [a.mass for a in absorbers]
        + [a.damping for a in absorbers]
        + [a.stiffness for a in absorbers]
    )

    def oracle(y):
        return kronecker_h2(host, [Absorber(y[j], y[2 * n + j], y[n + j]) for j in range(n)])

    v, g, H = (np.array(o) for o in f(x0))
    assert v.item() == pytest.approx(oracle(x0), rel=1e-11)
    g_fd = central_differences(oracle, x0)
    assert np.abs(g.ravel() - g_fd).max() <= 1e-6 * np.abs(g_fd).max()
    H_fd = central_differences(lambda y: np.array(f(y)[1]).ravel(), x0)
    assert np.abs(H - H_fd).max() <= 1e-6 * np.abs(H_fd).max()


def test_chained_derivatives_in_host_and_absorber_symbols_of_several_shapes():
    """The chain rule applied in numpy (one callback of every symbol theta depends on:
    here a host 3-vector and a 2 x n matrix, the stiffnesses fixed numbers) against
    differences of the oracle solve in all of them."""
    host, absorbers = host_and_absorbers(3, seed=4)
    n = len(absorbers)
    hs, X = cs.MX.sym("host", 3), cs.MX.sym("X", 2, n)
    ka = [a.stiffness for a in absorbers]
    J = h2_expression(
        hs[0], hs[1], hs[2], [X[0, j] for j in range(n)], [X[1, j] for j in range(n)], ka
    )
    y = cs.veccat(hs, X)
    f = cs.Function("f", [y], [J, cs.gradient(J, y), cs.hessian(J, y)[0]])
    y0 = np.concatenate(
        [[host.mass, host.damping, host.stiffness]] + [[a.mass, a.damping] for a in absorbers]
    )

    def oracle(v):
        h = Host(mass=v[0], stiffness=v[2], damping=v[1])
        return kronecker_h2(h, [Absorber(v[3 + 2 * j], ka[j], v[4 + 2 * j]) for j in range(n)])

    v, g, H = (np.array(o) for o in f(y0))
    assert v.item() == pytest.approx(oracle(y0), rel=1e-11)
    g_fd = central_differences(oracle, y0)
    assert np.abs(g.ravel() - g_fd).max() <= 1e-6 * np.abs(g_fd).max()
    H_fd = central_differences(lambda w: np.array(f(w)[1]).ravel(), y0)
    assert np.abs(H - H_fd).max() <= 1e-6 * np.abs(H_fd).max()
    assert np.array_equal(H, H.T)


def test_past_the_chained_cap_casadis_chain_rule_gives_the_same_derivatives(monkeypatch):
    """Past MAX_CHAINED structures no callback is kept: the callback of theta after
    CasADi's chain rule, with the same value, gradient and Hessian."""
    import absorber_opt.design.h2_lyapunov as mod

    host, absorbers = host_and_absorbers(2, seed=5)
    x = cs.MX.sym("x", 4)
    ka = [a.stiffness * 1.01 for a in absorbers]  # constants no other test has
    out = []
    for cap in (0, mod.MAX_CHAINED):  # a new structure refused first, then kept
        monkeypatch.setattr(mod, "MAX_CHAINED", cap)
        J = h2_expression(host.mass, host.damping, host.stiffness, [x[0], x[1]], [x[2], x[3]], ka)
        names = [f.name() for f in cs.Function("f", [x], [J]).find_functions()]
        f = cs.Function("f", [x], [J, cs.gradient(J, x), cs.hessian(J, x)[0]])
        x0 = [absorbers[0].mass, absorbers[1].mass, absorbers[0].damping, absorbers[1].damping]
        out.append(([np.array(o) for o in f(x0)], names))
    (plain, n2), (chained, n1) = out
    assert any("chained" in n for n in n1) and not any("chained" in n for n in n2)
    for a, b in zip(chained, plain, strict=True):
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


def test_an_undamped_system_has_no_mean_square():
    """Undamped host and absorber: the Lyapunov equation is singular. The engine raises,
    and through CasADi the value is NaN (silently: what the penalty method steps back from
    and IPOPT cuts its step at), never a number."""
    host = Host.from_frequency(1.0, 2.0, 0.0)
    absorbers = [Absorber.from_ratios(1.0, 0.05, 2.0, 0.0)]
    theta = theta_of(host, absorbers)
    with pytest.raises(SingularLyapunov):
        LyapunovH2(1).value(theta)
    x = cs.MX.sym("x")
    J = h2_expression(1.0, 0.0, host.stiffness, [0.05], [x], [absorbers[0].stiffness])
    f = cs.Function("f", [x], [J, cs.gradient(J, x)])
    assert all(math.isnan(float(v)) for v in f(0.0))
    assert all(math.isfinite(float(v)) for v in f(0.01))


def test_an_unstable_design_has_no_finite_mean_square():
    """A negative absorber damping (a penalty method's exterior iterate): the state matrix
    has an eigenvalue in the right half-plane, the response grows without bound, so no
    finite mean square; the algebraic Lyapunov solution is a finite number, not it."""
    host = Host.from_frequency(1.0, 2.0, 0.02)
    bad = [Absorber(0.05, 0.05 * (2 * math.pi * 2.0) ** 2, -0.2)]
    M, C, K = mck(host, bad)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    assert np.linalg.eigvals(A).real.max() > 0  # the oracle: unstable
    assert math.isfinite(kronecker_h2(host, bad))  # the algebraic solution exists
    with pytest.raises(SingularLyapunov, match="unstable"):
        LyapunovH2(1).value(theta_of(host, bad))


def warburton(mu):
    """Warburton's H2 optimum (undamped host, white-noise force), from the paper."""
    return math.sqrt(1 + mu / 2) / (1 + mu), math.sqrt(
        mu * (1 + 0.75 * mu) / (4 * (1 + mu) * (1 + mu / 2))
    )


@pytest.mark.parametrize("mu", [0.01, 0.05, 0.2])
def test_ipopt_reaches_warburtons_optimum_to_1e_6(mu):
    prob = DesignProblem(Host.from_frequency(1.0, 10.0, 0.0))
    prob.add_absorber(mass_ratio=mu, damping_ratio=(1e-3, 0.6), tuning_hz=(5.0, 15.0))
    prob.minimize(h2())
    sol = prob.solve("ipopt")
    assert sol.success, sol.status
    f, zeta = warburton(mu)
    assert sol.absorbers[0].tuning_hz / 10.0 == pytest.approx(f, abs=1e-6)
    assert sol.absorbers[0].damping_ratio == pytest.approx(zeta, abs=1e-6)


def kronecker_expression(m, c, k, ma, ca, ka):
    """The previous engine's CasADi expression, written again here: the Lyapunov equation
    as one Kronecker linear system in MX, differentiated by CasADi (n^6: small N only)."""
    n = len(ma) + 1
    skm = cs.sqrt(k * m)
    mass = [1] + [mj / m for mj in ma]
    A = cs.MX.zeros(2 * n, 2 * n)
    for i in range(n):
        A[i, n + i] = 1
    A[n, 0] = -1
    A[n, n] = -c / skm
    for j in range(1, n):
        kj, cj = ka[j - 1] / k, ca[j - 1] / skm
        for row, sign in ((0, 1), (j, -1)):
            A[n + row, 0] += -sign * kj / mass[row]
            A[n + row, j] += sign * kj / mass[row]
            A[n + row, n] += -sign * cj / mass[row]
            A[n + row, n + j] += sign * cj / mass[row]
    BBt = cs.MX.zeros(2 * n, 2 * n)
    BBt[n, n] = 1
    eye = cs.MX.eye(2 * n)
    vecP = cs.solve(cs.kron(eye, A) + cs.kron(A, eye), -cs.vec(BBt))
    return math.pi * vecP[0]


def n_absorber_problem(n, zeta_host=0.01):
    prob = DesignProblem(Host.from_frequency(1.0, 1.0, zeta_host))
    for i in range(n):
        lo = 0.8 + 0.4 * i / n
        prob.add_absorber(
            mass_ratio=(0.001, 0.05), damping_ratio=(0.001, 0.5), tuning_hz=(lo, lo + 0.4 / n)
        )
    prob.minimize(h2())
    prob.subject_to(total_mass_ratio <= 0.05)
    return prob


def solve_with_kronecker_expression(prob):
    """IPOPT (same options, start and scaling) on the Kronecker expression."""
    from absorber_opt.design.solvers.ipopt import DEFAULT_OPTIONS

    nvar = len(prob.variables)
    s = cs.MX.sym("s", nvar)
    sl = [s[j] for j in range(nvar)]
    h = prob.host
    ma, ca, ka = prob.physical(sl)
    f = kronecker_expression(h.mass, h.damping, h.stiffness, ma, ca, ka)
    g = sum(q["mass_ratio"] for q in prob.quantities(sl))
    solver = cs.nlpsol("ref", "ipopt", {"x": s, "f": f, "g": g}, dict(DEFAULT_OPTIONS))
    r = solver(x0=prob.start(), lbx=0, ubx=1, lbg=-math.inf, ubg=prob.budget.limit)
    assert solver.stats()["success"]
    return np.array(prob.values_at(np.clip(np.array(r["x"]).ravel(), 0, 1)))


@pytest.mark.parametrize("n", [1, 2, 4, pytest.param(6, marks=pytest.mark.slow)])
def test_n_absorber_optimum_equals_the_kronecker_engines(n):
    """Same local optimum as IPOPT on the previous (Kronecker) expression, to 1e-6 in
    every design quantity (relative), from the same start."""
    prob = n_absorber_problem(n)
    sol = prob.solve("ipopt")
    assert sol.success, sol.status
    ref = solve_with_kronecker_expression(prob)
    assert np.max(np.abs(np.array(sol.values) - ref) / np.abs(ref)) < 1e-6


def test_a_failed_solve_is_reported_as_failed():
    prob = n_absorber_problem(4)
    sol = prob.solve("ipopt", options={"ipopt.max_iter": 3})
    assert not sol.success
    assert "Maximum_Iterations" in sol.status


def test_penalty_method_with_h2_reaches_the_ipopt_optimum():
    """Two free absorbers on a budget: the exterior penalty method (BFGS on the callback's
    gradient) and IPOPT (its Hessian) find the same design, to the penalty's tolerance."""
    prob = n_absorber_problem(2)
    ip, pe = prob.solve("ipopt"), prob.solve("penalty")
    assert ip.success and pe.success, (ip.status, pe.status)
    assert pe.objective == pytest.approx(ip.objective, rel=1e-5)
    assert np.allclose(pe.values, ip.values, rtol=1e-3)


def test_penalty_steps_back_from_unstable_exterior_iterates():
    """Three absorbers on an undamped host: the penalty method's BFGS line search tries
    designs with negative damping (unstable, no mean square) and must back off from them,
    not stop; it then reaches the optimum IPOPT finds inside the bounds."""
    prob = DesignProblem(Host.from_frequency(1.0, 1.0, 0.0))
    for _ in range(3):
        prob.add_absorber(mass_ratio=(0.01, 0.05), damping_ratio=(0.01, 0.5), tuning_hz=(0.8, 1.2))
    prob.minimize(h2())
    prob.subject_to(total_mass_ratio <= 0.05)
    a, b = prob.solve("ipopt"), prob.solve("penalty")
    assert a.success and b.success, b.status
    assert b.objective == pytest.approx(a.objective, rel=1e-6)
