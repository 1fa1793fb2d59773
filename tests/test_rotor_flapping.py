"""Flapping (thesis sec. 4.1.4.1) by three routes: the textbook first-harmonic closed forms,
Fourier collocation of the periodic equation, and time integration with solve_ivp.

Tolerance of closed form versus exact periodic solution: the closed forms drop the second
harmonic beta_2 (A2 cos 2psi + B2 sin 2psi) from the first-harmonic balance. It re-enters that
balance through the terms mu beta cos psi and x beta' mu sin psi, e.g. mu A2 cos 2psi cos psi
gives (gamma/12) mu A2 in the cos-psi equation, whose own coefficient is the flap damping
gamma/8: an error of about (2/3) mu |beta_2|. The bound used is mu * max|beta_2| (plus
round-off), with beta_2 taken from the exact solution; at small mu it is tight by itself.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from absorber_opt.excitation.flapping import (
    closed_form_flapping,
    integrate_flapping,
    periodic_flapping,
)
from absorber_opt.excitation.model import Rotor, load_helicopter


def bramwell(theta, mu, lam_up, gamma):
    """Bramwell's a0, a1, b1 (beta = a0 - a1 cos psi - b1 sin psi), lambda positive UP,
    untwisted blades, zero offset, no cyclic."""
    a0 = gamma / 8 * (theta * (1 + mu**2) + 4 / 3 * lam_up)
    a1 = 2 * mu * (4 / 3 * theta + lam_up) / (1 - mu**2 / 2)
    b1 = 4 / 3 * mu * a0 / (1 + mu**2 / 2)
    return a0, a1, b1


@given(
    theta=st.floats(0.0, 0.3),
    mu=st.floats(0.0, 0.3),
    lam=st.floats(0.0, 0.1),
    gamma=st.floats(1.0, 12.0),
)
@settings(max_examples=50, deadline=None)
def test_thesis_closed_forms_are_bramwells_in_the_thesis_signs(theta, mu, lam, gamma):
    c = closed_form_flapping(theta, mu, lam, gamma)
    a0, a1, b1 = bramwell(theta, mu, -lam, gamma)  # induced inflow is downward: lambda = -lambda_i
    assert c.beta0 == pytest.approx(a0, abs=1e-14)
    assert c.A1 == pytest.approx(-a1, abs=1e-14)
    assert c.B1 == pytest.approx(-b1, abs=1e-14)


def test_hover_flapping_is_pure_coning():
    sol = periodic_flapping(0.2, 0.0, 0.06, 3.0)
    c = closed_form_flapping(0.2, 0.0, 0.06, 3.0)
    assert np.ptp(sol.beta) < 1e-12
    assert sol.beta.mean() == pytest.approx(c.beta0, rel=1e-12)


@pytest.mark.parametrize("mu", [0.01, 0.05, 0.1, 0.16, 0.24])
def test_closed_forms_agree_with_exact_periodic_solution(mu):
    theta, lam, gamma = math.radians(6.0), 0.02, 2.47
    sol = periodic_flapping(theta, mu, lam, gamma)
    b0, a, b = sol.harmonics(2)
    c = closed_form_flapping(theta, mu, lam, gamma)
    tol = mu * max(abs(a[1]), abs(b[1])) + 1e-12
    assert abs(c.beta0 - b0) <= tol
    assert abs(c.A1 - a[0]) <= tol
    assert abs(c.B1 - b[0]) <= tol
    if mu <= 0.01:  # tight at small advance ratio
        assert c.A1 == pytest.approx(a[0], rel=1e-4)
        assert c.B1 == pytest.approx(b[0], rel=1e-4)


@pytest.mark.parametrize("mu,x_hinge,eps", [(0.2, 0.0, 0.0), (0.15, 0.05, 0.08)])
def test_time_integration_reaches_the_periodic_solution(mu, x_hinge, eps):
    theta, lam, gamma = math.radians(5.0), 0.015, 2.47
    sol = periodic_flapping(theta, mu, lam, gamma, x_hinge, eps)
    b0, a, b = sol.harmonics(3)
    n0, na, nb = integrate_flapping(theta, mu, lam, gamma, x_hinge, eps, revolutions=25, n_max=3)
    assert n0 == pytest.approx(b0, abs=1e-8)
    np.testing.assert_allclose(na, a, atol=1e-8)
    np.testing.assert_allclose(nb, b, atol=1e-8)


def test_offset_hinge_raises_the_flap_frequency():
    # in vacuo (gamma -> 0) a forced response at 1/rev with nu^2 = 1 + eps: the coning from a
    # steady moment M is M / nu^2; check via the collocation with a constant forcing
    eps = 0.1
    s0 = periodic_flapping(0.2, 0.0, 0.0, 1e-6, 0.0, 0.0)
    s1 = periodic_flapping(0.2, 0.0, 0.0, 1e-6, 0.0, eps)
    assert s1.beta.mean() == pytest.approx(s0.beta.mean() / (1 + eps), rel=1e-9)


def test_flap_inertia_about_the_hinge():
    # uniform lamina of length L: int_0^L s^2 (m/L) ds = m L^2 / 3 about the root hinge
    r = Rotor(2, 4.0, 0.75, 0.2, 1.5, 1200.0, 5.5, 0.013)
    s = np.linspace(0, 1.5, 200001)
    f = s**2 * 4.0 / 1.5
    numeric = float(np.sum((f[1:] + f[:-1]) / 2 * np.diff(s)))
    assert r.flap_inertia_kgm2 == pytest.approx(numeric, rel=1e-8)
    assert r.flap_inertia_kgm2 == pytest.approx(4 * r.flap_inertia_about_centre_kgm2)


def test_lock_number_of_the_shipped_tail_rotor():
    tr = load_helicopter().tail_rotor
    i_hinge = 4.0 * 1.5**2 / 12 + 4.0 * 0.7**2  # parallel axis with App. C.1's r_cg
    assert tr.lock_number(1.2) == pytest.approx(1.2 * 5.5 * 0.2 * 1.5**4 / i_hinge, rel=1e-12)
