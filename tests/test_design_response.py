"""Host + N absorbers: receptance (CasADi vs numpy vs direct solve), objectives, reductions."""

import math

import casadi as cs
import numpy as np
import pytest
import scipy.integrate
from hypothesis import given, settings
from hypothesis import strategies as st

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.objectives import drive, h2, hinf
from absorber_opt.design.reduction import reduce_to_host
from absorber_opt.design.response import (
    absorber_receptance_parts,
    receptance,
    receptance_parts,
)
from absorber_opt.model import MCK


def direct_solve(f_hz, host, absorbers):
    """Oracle: complex solve of the (N+1)-DOF matrices, assembled here by hand."""
    n = len(absorbers) + 1
    w = 2 * math.pi * f_hz
    D = np.zeros((n, n), dtype=complex)
    D[0, 0] = host.stiffness - host.mass * w**2 + 1j * host.damping * w
    for j, a in enumerate(absorbers, start=1):
        z = a.stiffness + 1j * a.damping * w  # spring + damper between host and absorber j
        D[0, 0] += z
        D[j, j] = z - a.mass * w**2
        D[0, j] = D[j, 0] = -z
    rhs = np.zeros(n, dtype=complex)
    rhs[0] = 1.0
    return np.linalg.solve(D, rhs)


positive = st.floats(0.05, 20.0)
absorber_st = st.builds(Absorber, st.floats(0.01, 2.0), st.floats(10.0, 5e4), st.floats(0.0, 20.0))


@settings(max_examples=40, deadline=None)
@given(
    m=st.floats(0.1, 5.0),
    k=st.floats(100.0, 1e5),
    c=st.floats(0.0, 50.0),
    absorbers=st.lists(absorber_st, min_size=0, max_size=4),
    f=st.floats(0.1, 80.0),
)
def test_casadi_numpy_and_direct_solve_agree(m, k, c, absorbers, f):
    host = Host(m, k, c)
    n = len(absorbers)
    w = cs.SX.sym("w")
    ma, ca, ka = cs.SX.sym("ma", n), cs.SX.sym("ca", n), cs.SX.sym("ka", n)
    hs = cs.SX.sym("h", 3)
    split = [[v[i] for i in range(n)] for v in (ma, ca, ka)]
    xr, xi, mag2 = receptance_parts(w, hs[0], hs[1], hs[2], *split)
    parts = absorber_receptance_parts(w, hs[0], hs[1], hs[2], *split)
    outs = [xr, xi, mag2] + [p for pair in parts for p in pair]
    fun = cs.Function("x", [w, hs, ma, ca, ka], outs)
    vals = fun(
        2 * math.pi * f,
        [m, c, k],
        [a.mass for a in absorbers],
        [a.damping for a in absorbers],
        [a.stiffness for a in absorbers],
    )
    vals = [float(v) for v in vals]
    x_sym = vals[0] + 1j * vals[1]
    x_np, xa_np = receptance(np.array([f]), host, absorbers, absorber_motion=True)
    oracle = direct_solve(f, host, absorbers)
    scale = abs(oracle[0])
    assert abs(x_sym - x_np[0]) <= 1e-12 * scale
    assert abs(x_np[0] - oracle[0]) <= 1e-10 * scale
    assert vals[2] == pytest.approx(abs(oracle[0]) ** 2, rel=1e-10)
    for j in range(n):
        xa = vals[3 + 2 * j] + 1j * vals[4 + 2 * j]
        s = max(abs(oracle[j + 1]), 1e-300)
        assert abs(xa - xa_np[0, j]) <= 1e-12 * max(s, scale)
        assert abs(xa_np[0, j] - oracle[j + 1]) <= 1e-9 * max(s, scale)


@settings(max_examples=30, deadline=None)
@given(
    absorbers=st.lists(absorber_st, min_size=1, max_size=3),
    f=st.floats(0.1, 80.0),
)
def test_passivity(absorbers, f):
    """A damped passive system absorbs power: Im(X/F) <= 0 at every frequency."""
    host = Host(1.0, 2e4, 1.0)
    x = receptance(np.array([f]), host, absorbers)[0]
    assert x.imag <= 1e-15 * abs(x)


def test_undamped_absorber_stops_host_at_its_tuning():
    """Classic antiresonance: an undamped absorber tuned to f holds the host still at f."""
    host = Host(1.0, 4e4, 2.0)
    a = Absorber.from_ratios(1.0, 0.1, 25.0, 0.0)
    x = receptance(np.array([25.0, 20.0]), host, [a])
    assert abs(x[0]) < 1e-12 * abs(x[1])


def test_h2_lyapunov_matches_quadrature_and_sdof_closed_form():
    """SDOF: integral_0^inf |kX|^2 dw / w_n = pi/(4 zeta); with absorbers: adaptive quad."""
    zeta = 0.03
    host = Host.from_frequency(2.0, 10.0, zeta)
    assert h2().value(host, []) == pytest.approx(math.pi / (4 * zeta), rel=1e-10)
    absorbers = [
        Absorber.from_ratios(2.0, 0.1, 9.0, 0.08),
        Absorber.from_ratios(2.0, 0.05, 12, 0.1),
    ]
    wn = 2 * math.pi * host.natural_frequency_hz

    def integrand(w):
        return abs(direct_solve(w / (2 * math.pi), host, absorbers)[0] * host.stiffness) ** 2

    brk = [2 * math.pi * f for f in (7, 8, 9, 10, 11, 12, 13)]
    quad = scipy.integrate.quad(integrand, 0, 200 * wn, points=brk, limit=400, epsabs=0)[0]
    quad += scipy.integrate.quad(integrand, 200 * wn, np.inf, epsabs=0)[0]
    assert h2().value(host, absorbers) == pytest.approx(quad / wn, rel=1e-7)
    # band version: quadrature over a band that holds nearly all of the response
    band = h2((0.0, 400.0), nodes=4000).value(host, absorbers)
    assert band == pytest.approx(quad / wn, rel=2e-3)


def test_symbolic_h2_and_drive_equal_numpy():
    host = Host(1.3, 2.1e4, 3.0)
    absorbers = [
        Absorber.from_ratios(1.3, 0.2, 20.0, 0.02),
        Absorber.from_ratios(1.3, 0.1, 35, 0.05),
    ]
    ma = [a.mass for a in absorbers]
    ca = [a.damping for a in absorbers]
    ka = [a.stiffness for a in absorbers]
    args = (host.mass, host.damping, host.stiffness, ma, ca, ka)
    assert float(cs.evalf(h2().symbolic(*args))) == pytest.approx(
        h2().value(host, absorbers), rel=1e-10
    )
    d = drive([20.0, 40.0], [1.0, 2.0])
    oracle = sum(
        wt * abs(direct_solve(f, host, absorbers)[0]) * host.stiffness
        for f, wt in ((20.0, 1.0), (40.0, 2.0))
    )
    assert d.value(host, absorbers) == pytest.approx(oracle, rel=1e-12)
    assert float(cs.evalf(d.symbolic(*args))) == pytest.approx(oracle, rel=1e-12)


def test_hinf_peak_is_true_peak():
    """The reported peak is at least the largest sample of a 200k-point grid, and close."""
    host = Host(1.0, (2 * math.pi * 10) ** 2, 0.0)
    absorbers = [Absorber.from_ratios(1.0, 0.05, 9.5, 0.1)]
    obj = hinf((5.0, 15.0))
    f = np.linspace(5.0, 15.0, 200001)
    grid_max = np.max(np.abs([direct_solve(x, host, absorbers)[0] for x in f[::50]]))
    dense = np.abs(receptance(f, host, absorbers)).max() * host.stiffness
    peak = obj.value(host, absorbers)
    assert peak >= dense * (1 - 1e-12)
    assert peak == pytest.approx(dense, rel=1e-6)
    assert peak >= grid_max * host.stiffness * (1 - 1e-12)


def chain(k1, k2, m1, m2, alpha=0.0, beta=0.0):
    """Two masses on springs in series (ground-k1-m1-k2-m2); tip = m2."""
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    return MCK(M, alpha * M + beta * K, K, ("x1", "x2"), (alpha, beta), {}, attachment_dof="x2")


def test_reduction_thesis_on_a_hand_made_chain():
    k1, k2, m1, m2, a, b = 3e4, 2e4, 1.0, 0.5, 1.5, 2e-5
    mck = chain(k1, k2, m1, m2, a, b)
    host = reduce_to_host(mck, method="static")
    k_static = 1 / (1 / k1 + 1 / k2)  # springs in series
    # lowest root of det(K - w^2 M) = 0: m1 m2 L^2 - (m1 k2 + m2 (k1 + k2)) L + k1 k2 = 0
    A, B, C = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    lam1 = (-B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    assert host.stiffness == pytest.approx(k_static, rel=1e-12)
    assert host.mass == pytest.approx(k_static / lam1, rel=1e-12)
    assert host.damping == pytest.approx(a * host.mass + b * host.stiffness, rel=1e-12)
    assert reduce_to_host(mck, "x2", static_stiffness=1e4).stiffness == 1e4


def test_reduction_modal_on_a_hand_made_chain():
    k1, k2, m1, m2, a, b = 3e4, 2e4, 1.0, 0.5, 1.5, 2e-5
    host = reduce_to_host(chain(k1, k2, m1, m2, a, b), method="modal")
    A, B, C = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    lam1 = (-B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    r = k2 / (k2 - m2 * lam1)  # x2/x1 in mode 1 (second row of (K - lam M) phi = 0)
    m_eff = (m1 + m2 * r * r) / r**2  # phi^T M phi / phi_tip^2
    w1 = math.sqrt(lam1)
    assert host.mass == pytest.approx(m_eff, rel=1e-12)
    assert host.stiffness == pytest.approx(lam1 * m_eff, rel=1e-12)
    zeta1 = a / (2 * w1) + b * w1 / 2
    assert host.damping == pytest.approx(2 * zeta1 * w1 * m_eff, rel=1e-10)


def test_reduction_of_the_beam_model():
    """Lumped beam: K = A^-1, so 1/(K^-1)_tip is static beam theory (root spring included);
    both reductions keep the model's first natural frequency."""
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble
    from absorber_opt.structures.modal import modes

    beam = load_structure("test_beam")
    mck = assemble(beam, "lumped")
    thesis = reduce_to_host(mck, method="static")
    modal = reduce_to_host(mck, method="modal")
    L, EI, Kt = beam.length, beam.youngs_modulus * beam.second_moment, beam.root_stiffness
    assert thesis.stiffness == pytest.approx(1 / (L**3 / (3 * EI) + L**2 / Kt), rel=1e-9)
    f1 = modes(mck, 1)[0][0]
    assert thesis.natural_frequency_hz == pytest.approx(f1, rel=1e-12)
    assert modal.natural_frequency_hz == pytest.approx(f1, rel=1e-12)
    # the measured first-mode damping ratio (App. A.5) survives both reductions
    assert thesis.damping_ratio == pytest.approx(0.0147, rel=1e-6)
    assert modal.damping_ratio == pytest.approx(0.0147, rel=1e-6)
