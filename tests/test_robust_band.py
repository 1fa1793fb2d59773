"""Scenario-robust design beyond drive: worst-case and percentile hinf and h2 (1-DOF host).

Oracles, written here with numpy/scipy, independent of absorber_opt.design:
(1) the host receptance X of host + absorbers from the point impedance of each absorber,
    ``Z_j = -w^2 m_j (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w)``, so
    ``X = 1 / (k - m w^2 + i c w + sum_j Z_j)``; a scenario's host has its stiffness times
    ``f_h^2`` and damping times ``f_h``, each absorber its stiffness times ``f_t^2`` and
    damping times ``f_t f_z``, and the objective is normalised by the scenario host's own
    stiffness (and, for h2, its own ``omega_n``), as the objectives define it;
(2) hinf: the peak of ``|X| k`` over the bands scaled by the rotor speed factor, by a dense
    grid, the band ends and a golden-section search at every interior local maximum;
(3) h2: ``(1/omega_n) integral_0^inf |X k|^2 d omega`` by scipy.integrate.quad, split at
    the resonances; for the Nelder-Mead rival, the same value from a state space built here
    and scipy's Lyapunov solver (checked against quad below).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from absorber_opt.design.absorber import Host
from absorber_opt.design.objectives import h2, hinf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.tradeoffs import Tolerances, robust_design, scenarios

GOLDEN = (math.sqrt(5) - 1) / 2
# a host like the 1-DOF tail boom (58 Hz, 2.3 % damping): kg, N/m, N s/m
HOST = Host(2.3, 2.3 * (2 * math.pi * 58.0) ** 2, 2 * 0.023 * 2.3 * 2 * math.pi * 58.0)
MU = 0.05  # the absorber's mass ratio, fixed: the design is its damping ratio and tuning
BOX = ((0.01, 0.3), (40.0, 70.0))  # damping ratio (-), tuning (Hz)
BAND = (45.0, 75.0)  # Hz


# ----------------------------------------------------------------------------- oracles
def scenario_system(fac, zeta: float, f_t: float):
    """(m, c, k) of the scenario's host and (m_a, c_a, k_a) of its absorber."""
    m_a = MU * HOST.mass
    w_a = 2 * math.pi * f_t
    k_a, c_a = m_a * w_a**2 * fac[2] ** 2, 2 * zeta * m_a * w_a * fac[2] * fac[3]
    host = (HOST.mass, HOST.damping * fac[0], HOST.stiffness * fac[0] ** 2)
    return host, (m_a, c_a, k_a)


def amplitude(f_hz, fac, zeta: float, f_t: float) -> np.ndarray:
    """``|X| k`` of the scenario (k its host's stiffness) at ``f_hz`` (Hz)."""
    (m, c, k), (ma, ca, ka) = scenario_system(fac, zeta, f_t)
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    z_a = -(w**2) * ma * (ka + 1j * ca * w) / (ka - ma * w**2 + 1j * ca * w)
    return k / np.abs(k - m * w**2 + 1j * c * w + z_a)


def peak(fac, zeta: float, f_t: float) -> float:
    """True peak of ``|X| k`` over the band scaled by the scenario's rotor speed factor: a
    dense grid, the band ends, and a golden-section search in every bracketed maximum
    (all brackets at once)."""
    lo, hi = BAND[0] * fac[1], BAND[1] * fac[1]
    f = np.linspace(lo, hi, 2001)
    a = amplitude(f, fac, zeta, f_t)
    i = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1
    x0, x1 = f[i - 1], f[i + 1]
    c, d = x1 - GOLDEN * (x1 - x0), x0 + GOLDEN * (x1 - x0)
    fc, fd = amplitude(c, fac, zeta, f_t), amplitude(d, fac, zeta, f_t)
    # 1e-8 in frequency: the amplitude near a maximum is off by its square, ~1e-16
    while len(i) and np.any(x1 - x0 > 1e-8 * x1):
        left = fc > fd  # the maximum lies in [x0, d]: d becomes the new c
        x0, x1 = np.where(left, x0, c), np.where(left, d, x1)
        new = np.where(left, x1 - GOLDEN * (x1 - x0), x0 + GOLDEN * (x1 - x0))
        f_new = amplitude(new, fac, zeta, f_t)  # one new point per bracket
        c, d, fc, fd = (
            np.where(left, new, d),
            np.where(left, c, new),
            np.where(left, f_new, fd),
            np.where(left, fc, f_new),
        )
    return float(max(a[0], a[-1], *fc, *fd))


def h2_quad(fac, zeta: float, f_t: float) -> float:
    """``(1/omega_n) integral_0^inf |X k|^2 d omega`` by quad, split at the resonances."""
    (m, _, k), _ = scenario_system(fac, zeta, f_t)
    wn = math.sqrt(k / m)
    f = np.geomspace(1.0, 1000.0, 4001)
    a = amplitude(f, fac, zeta, f_t)
    cuts = 2 * np.pi * f[np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1]
    edges = [0.0, *cuts, 2 * np.pi * 1000.0]

    def g(w):
        return float(amplitude(w / (2 * np.pi), fac, zeta, f_t) ** 2)

    total = sum(
        scipy.integrate.quad(g, a_, b_, epsabs=0, epsrel=1e-12, limit=400)[0]
        for a_, b_ in zip(edges[:-1], edges[1:], strict=True)
    )
    total += scipy.integrate.quad(g, edges[-1], np.inf, epsabs=0, epsrel=1e-12)[0]
    return total / wn


def h2_lyapunov(fac, zeta: float, f_t: float) -> float:
    """The same value from the 2-DOF state space and scipy's Lyapunov solver."""
    (m, c, k), (ma, ca, ka) = scenario_system(fac, zeta, f_t)
    M = np.diag([m, ma])
    C = np.array([[c + ca, -ca], [-ca, ca]])
    K = np.array([[k + ka, -ka], [-ka, ka]])
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([np.zeros(2), Mi @ np.array([1.0, 0.0])])[:, None]
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    # integral_0^inf |X|^2 d omega = pi P[0, 0]; times k^2, over omega_n
    return math.pi * P[0, 0] * k**2 / math.sqrt(k / m)


def design_of(absorbers) -> tuple[float, float]:
    """(damping ratio, tuning Hz) of the one absorber."""
    a = absorbers[0]
    w = math.sqrt(a.stiffness / a.mass)
    return a.damping / (2 * a.mass * w), w / (2 * math.pi)


def nelder_mead_worst(fun, factors, starts) -> float:
    """The lowest worst case Nelder-Mead finds in the box from each start."""
    best = math.inf
    for x0 in starts:
        r = scipy.optimize.minimize(
            lambda v: max(fun(fac, *v) for fac in factors),
            x0,
            method="Nelder-Mead",
            bounds=BOX,
            options={"xatol": 1e-7, "fatol": 1e-10, "maxfev": 200},
        )
        best = min(best, float(r.fun))
    return best


def problem(objective) -> DesignProblem:
    prob = DesignProblem(HOST)
    prob.add_absorber(MU, BOX[0], BOX[1])
    return prob.minimize(objective)


# ----------------------------------------------------------------------------- tests
def test_one_nominal_scenario_is_the_plain_hinf_solve():
    prob = problem(hinf(BAND))
    plain = prob.solve("ipopt")
    assert plain.success, plain.status
    absorbers, value, ok, status = robust_design(prob, np.ones((1, 4)))
    assert ok, status
    assert value == pytest.approx(plain.objective, rel=1e-7)
    assert value == pytest.approx(peak(np.ones(4), *design_of(absorbers)), rel=1e-9)


def test_worst_case_hinf_over_scenarios():
    prob = problem(hinf(BAND))
    factors = scenarios(4, 1, Tolerances(rpm_tol=0.03), seed=2)
    absorbers, value, ok, status = robust_design(prob, factors)
    assert ok, status
    z, f = design_of(absorbers)
    assert BOX[0][0] <= z <= BOX[0][1] and BOX[1][0] <= f <= BOX[1][1]
    worst = max(peak(fac, z, f) for fac in factors)
    assert value == pytest.approx(worst, rel=1e-7)
    nominal = design_of(prob.solve("ipopt").absorbers)
    # robust, not merely the nominal design: its worst case is lower
    assert worst < max(peak(fac, *nominal) for fac in factors) * (1 - 1e-3)
    rival = nelder_mead_worst(peak, factors, [(z, f), nominal])
    assert worst <= rival * (1 + 1e-6)


def test_worst_case_h2_over_scenarios():
    prob = problem(h2())
    factors = scenarios(3, 1, Tolerances(), seed=4)
    absorbers, value, ok, status = robust_design(prob, factors)
    assert ok, status
    z, f = design_of(absorbers)
    by_quad = [h2_quad(fac, z, f) for fac in factors]
    assert by_quad == pytest.approx([h2_lyapunov(fac, z, f) for fac in factors], rel=1e-9)
    assert value == pytest.approx(max(by_quad), rel=1e-8)
    rival = nelder_mead_worst(h2_lyapunov, factors, [(z, f), (0.15, 55.0)])
    assert max(by_quad) <= rival * (1 + 1e-6)


@pytest.mark.slow  # 5-11 s of CPU: CI's slow suite runs it
def test_percentile_hinf_is_the_kth_smallest_peak_and_beats_its_rivals():
    prob = problem(hinf(BAND))
    factors = scenarios(4, 1, Tolerances(rpm_tol=0.03), seed=5)
    p, k = 50.0, 2  # ceil(0.5 * 4)
    absorbers, value, ok, status = robust_design(prob, factors, percentile=p)
    assert ok, status
    peaks = np.sort([peak(fac, *design_of(absorbers)) for fac in factors])
    assert value == pytest.approx(peaks[k - 1], rel=1e-7)
    rivals = [design_of(prob.solve("ipopt").absorbers), (0.1, 50.0), (0.2, 60.0)]
    for r in rivals:
        assert value <= np.sort([peak(fac, *r) for fac in factors])[k - 1] * (1 + 1e-7)
