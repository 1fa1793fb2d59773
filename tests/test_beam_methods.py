"""The test beam by four methods (thesis §2.1.1 to 2.1.4), checked against independent oracles.

Oracles: published clamped-free and tip-mass eigenvalues, characteristic equations solved
here independently of the 4x4 determinant, closed-form statics, the rigid-bar limit, a
second method on the same discrete system (lumped parameter = Myklestad = lumped-mass FE),
modal summation, orthogonality by quadrature, and dimensional scaling.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from absorber_opt.structures import continuous, fem, lumped, modal, myklestad
from absorber_opt.structures.beam import Beam

# App. A.5 beam; the tip mass is a round exploratory value (the shipped model's identified
# value is used only in test_table_2_1_2_per_method).
BEAM = Beam(
    length=1.0,
    youngs_modulus=209e9,
    second_moment=3.274e-8,
    density=7800.0,
    area=3.2e-4,
    root_stiffness=40510.0,
    tip_mass=0.08,
)
CLAMPED = dataclasses.replace(BEAM, root_stiffness=math.inf, tip_mass=0.0)
RAYLEIGH = (3.8, 7.6e-6)  # 1/s, s: representative of the beam's measured damping
TWO_PI = 2 * math.pi


def omega_scale(beam):
    """sqrt(EI / (m L^4)), rad/s."""
    return math.sqrt(beam.bending_stiffness / (beam.mass_per_length * beam.length**4))


def first_roots(f, count, start=1e-3, step=1e-3):
    """Independent root finder for a scalar characteristic equation: fine scan + brentq."""
    roots, x = [], start
    while len(roots) < count:
        if f(x) * f(x + step) < 0:
            roots.append(brentq(f, x, x + step, xtol=1e-14))
        x += step
    return np.array(roots)


# ----------------------------------------------------------------- continuous: eigenvalues
def test_clamped_free_eigenvalues_published():
    # Clamped-free Euler-Bernoulli beam: 1 + cos l cosh l = 0 (e.g. Blevins, Table 8-1).
    lam = continuous.frequency_parameters(CLAMPED, 3)
    np.testing.assert_allclose(lam, [1.8751041, 4.6940911, 7.8547574], atol=1e-6)
    f1 = continuous.natural_frequencies(CLAMPED, count=1)[0]
    assert f1 == pytest.approx(1.8751041**2 * omega_scale(CLAMPED) / TWO_PI, rel=1e-6)


def test_tip_mass_eigenvalue_published():
    # Cantilever with a tip mass equal to the beam mass: beta1 L = 1.24792 (Laura, Pombo &
    # Susemihl 1974; standard tables).
    beam = dataclasses.replace(CLAMPED, tip_mass=CLAMPED.mass)
    assert continuous.frequency_parameters(beam, 1)[0] == pytest.approx(1.24792, abs=1e-5)


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0, 5.0])
def test_tip_mass_characteristic_equation(mu):
    # Classical clamped / tip-mass equation, solved independently of the 4x4 matrix:
    # 1 + cos l cosh l + mu l (cos l sinh l - sin l cosh l) = 0.
    def f(l):
        return (
            1 + np.cos(l) * np.cosh(l) + mu * l * (np.cos(l) * np.sinh(l) - np.sin(l) * np.cosh(l))
        )

    beam = dataclasses.replace(CLAMPED, tip_mass=mu * CLAMPED.mass)
    np.testing.assert_allclose(
        continuous.frequency_parameters(beam, 3), first_roots(f, 3), atol=1e-8
    )


@pytest.mark.parametrize("k_o", [0.01, 0.1689, 1.0, 10.0])
def test_root_spring_characteristic_equation(k_o):
    # Spring-hinged / free beam without tip mass. From phi = c1 cos + c2 cosh + c3 sin + c4 sinh:
    # phi(0) = 0 gives c2 = -c1; phi''(L) = phi'''(L) = 0 give
    # c3 = c1 (1 + cC + sS) / (Sc - sC), c4 = c1 (1 + cC - sS) / (Sc - sC);
    # EI phi''(0) = K_t phi'(0) then gives, with k_o = EI / (K_t L),
    # 1 + cos l cosh l + k_o l (cos l sinh l - sin l cosh l) = 0.
    # Limits: k_o = 0 clamped-free, k_o -> inf tan l = tanh l.
    def f(l):
        return (
            1 + np.cos(l) * np.cosh(l) + k_o * l * (np.cos(l) * np.sinh(l) - np.sin(l) * np.cosh(l))
        )

    kt = CLAMPED.bending_stiffness / (k_o * CLAMPED.length)
    beam = dataclasses.replace(CLAMPED, root_stiffness=kt)
    np.testing.assert_allclose(
        continuous.frequency_parameters(beam, 3), first_roots(f, 3), atol=1e-8
    )


def test_soft_root_spring_rigid_body_limit():
    # K_t -> 0: the first mode becomes the rigid bar rocking on the spring,
    # omega^2 = K_t / (m L^3 / 3), and the next ones the pinned-free modes
    # (tan l = tanh l: 3.926602, 7.068583).
    beam = dataclasses.replace(CLAMPED, root_stiffness=1e-6 * CLAMPED.bending_stiffness)
    f = continuous.natural_frequencies(beam, count=3)
    rigid = math.sqrt(3 * beam.root_stiffness / (beam.mass_per_length * beam.length**3)) / TWO_PI
    assert f[0] == pytest.approx(rigid, rel=1e-4)
    np.testing.assert_allclose(
        continuous.frequency_parameters(beam, 3)[1:], [3.926602, 7.068583], atol=1e-4
    )


def test_printed_frequency_matrix_is_singular_at_the_roots():
    # eq. 2.1.3-7 as printed (checked row by row) is singular at the roots found in the
    # stable basis: its smallest singular value vanishes relative to the largest.
    for lam in continuous.frequency_parameters(BEAM, 3):
        s = np.linalg.svd(continuous.frequency_matrix(BEAM, lam), compute_uv=False)
        assert s[-1] / s[0] < 1e-10


def test_many_roots_neither_missed_nor_duplicated():
    # 25 roots, in order, equal to those of the independently solved characteristic
    # equations (divided by cosh l: same zeros, no overflow): clamped-free, then a tip mass.
    lam = continuous.frequency_parameters(CLAMPED, 25)
    np.testing.assert_allclose(
        lam, first_roots(lambda l: np.cos(l) + 1 / np.cosh(l), 25, step=1e-2), atol=1e-8
    )
    # beta_n L -> (n - 1/2) pi
    np.testing.assert_allclose(lam[8:], (np.arange(9, 26) - 0.5) * math.pi, atol=1e-9)
    mu = 0.3

    def f(l):
        return (
            1 + np.cos(l) * np.cosh(l) + mu * l * (np.cos(l) * np.sinh(l) - np.sin(l) * np.cosh(l))
        )

    beam = dataclasses.replace(CLAMPED, tip_mass=mu * CLAMPED.mass)
    g = lambda l: f(l) / np.cosh(l)  # noqa: E731  (same zeros, no overflow)
    np.testing.assert_allclose(
        continuous.frequency_parameters(beam, 25), first_roots(g, 25, step=1e-2), atol=1e-8
    )


def test_orthogonality_with_tip_mass_and_root_spring():
    # eq. A.4-6/7 by adaptive quadrature (independent of the module's Gauss rule).
    n_modes = 4
    L, m, EI = BEAM.length, BEAM.mass_per_length, BEAM.bending_stiffness
    omega = TWO_PI * continuous.natural_frequencies(BEAM, count=n_modes)
    Mm, Km = np.zeros((n_modes, n_modes)), np.zeros((n_modes, n_modes))
    for r in range(n_modes):
        for s in range(n_modes):

            def pr(x, d=0, r=r):
                return continuous.mode_function(BEAM, r, x, d)

            def ps(x, d=0, s=s):
                return continuous.mode_function(BEAM, s, x, d)

            Mm[r, s] = m * quad(lambda x, a=pr, b=ps: a(x) * b(x), 0, L, limit=200)[0]
            Mm[r, s] += BEAM.tip_mass * pr(L) * ps(L)
            Km[r, s] = EI * quad(lambda x, a=pr, b=ps: a(x, 2) * b(x, 2), 0, L, limit=200)[0]
            Km[r, s] += BEAM.root_stiffness * pr(0.0, 1) * ps(0.0, 1)
    np.testing.assert_allclose(Mm, np.eye(n_modes), atol=1e-9)
    np.testing.assert_allclose(Km / np.outer(omega, omega), np.eye(n_modes), atol=1e-9)


def test_eigenfunctions_satisfy_the_boundary_conditions():
    L, EI = BEAM.length, BEAM.bending_stiffness
    for i in range(3):

        def phi(x, d=0, i=i):
            return continuous.mode_function(BEAM, i, x, d)

        w2 = (TWO_PI * continuous.natural_frequencies(BEAM, count=i + 1)[i]) ** 2
        scale = abs(EI * phi(L, 3))
        assert abs(phi(0.0)) < 1e-12 * abs(phi(L))
        assert abs(EI * phi(0.0, 2) - BEAM.root_stiffness * phi(0.0, 1)) < 1e-9 * EI * abs(
            phi(0.0, 2)
        )
        assert abs(phi(L, 2)) < 1e-9 * abs(phi(0.0, 2))
        assert abs(EI * phi(L, 3) + w2 * BEAM.tip_mass * phi(L)) < 1e-9 * scale


# ---------------------------------------------------------------- lumped: flexibility matrix
def test_flexibility_matrix_is_the_printed_one_with_the_sign_reversed():
    # App. A.2 entry by entry (eq. A.2-2 to A.2-4, negative convention), 1-based loop.
    n, EI, Kt = 7, BEAM.bending_stiffness, BEAM.root_stiffness
    x = [BEAM.length * i / n for i in range(1, n + 1)]
    printed = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i < j:
                b = x[i] ** 2 * (x[i] - 3 * x[j]) / (6 * EI)
            elif i == j:
                b = -(x[i] ** 3) / (3 * EI)
            else:
                b = x[j] ** 2 * (x[j] - 3 * x[i]) / (6 * EI)
            printed[i, j] = b - x[i] * x[j] / Kt
    np.testing.assert_allclose(lumped.flexibility_matrix(BEAM, n), -printed, rtol=1e-14)


@pytest.mark.parametrize("beam", [BEAM, CLAMPED], ids=["spring", "rigid"])
def test_static_tip_flexibility_closed_form(beam):
    A = lumped.flexibility_matrix(beam, 10)
    assert A[-1, -1] == pytest.approx(1 / beam.static_tip_stiffness(), rel=1e-13)
    assert np.all(np.linalg.eigvalsh(A) > 0)
    # Myklestad at omega = 0 is the same static problem by transfer matrices.
    h0 = myklestad.tip_receptance(beam, [0.0])[0]
    assert h0.real == pytest.approx(1 / beam.static_tip_stiffness(), rel=1e-12)


def test_lumped_mass_matrix_eq_2_1_1_2():
    mck = lumped.lumped_mck(BEAM, 10)
    dm = BEAM.mass / 10
    np.testing.assert_allclose(np.diag(mck.M), [dm] * 9 + [dm / 2 + BEAM.tip_mass])
    assert mck.dofs == tuple(f"w{i}" for i in range(1, 11))
    assert mck.attachment_dof == "w10"
    np.testing.assert_allclose(mck.meta["x_m"], np.arange(1, 11) / 10)


# ------------------------------------------------------------- second method: same system
@pytest.mark.parametrize("n", [5, 10, 20])
@pytest.mark.parametrize("beam", [BEAM, CLAMPED], ids=["spring", "rigid"])
def test_lumped_equals_myklestad(n, beam):
    count = min(n, 8)
    f_l = lumped.natural_frequencies(beam, n, count)
    f_m = myklestad.natural_frequencies(beam, n, count)
    np.testing.assert_allclose(f_m, f_l, rtol=1e-9)
    x_l, s_l = lumped.mode_shapes(beam, n, 3)
    x_m, s_m = myklestad.mode_shapes(beam, n, 3)
    np.testing.assert_allclose(x_m, x_l)
    np.testing.assert_allclose(s_m, s_l, atol=1e-8)


def test_myklestad_finds_every_mode_of_the_discrete_system():
    # All n roots of det D, none missed or duplicated: the lumped eigenvalues.
    n = 10
    np.testing.assert_allclose(
        myklestad.natural_frequencies(BEAM, n, n), lumped.natural_frequencies(BEAM, n, n), rtol=1e-7
    )
    with pytest.raises(ValueError):
        myklestad.natural_frequencies(BEAM, n, n + 1)


def test_lumped_mass_fe_equals_lumped_parameter():
    # Hermite elements are exact for static nodal loads, so the lumped-mass FE model
    # condensed to the deflections is the lumped-parameter model.
    np.testing.assert_allclose(
        fem.natural_frequencies(BEAM, 10, 6), lumped.natural_frequencies(BEAM, 10, 6), rtol=1e-9
    )
    np.testing.assert_allclose(fem.mode_shapes(BEAM)[1], lumped.mode_shapes(BEAM)[1], atol=1e-9)


def test_fe_dofs_and_rigid_clamp():
    mck = fem.beam_mck(BEAM, 4)
    assert mck.dofs[0] == "n0.ry" and mck.dofs[-1] == "n4.ry" and mck.n == 9
    assert mck.attachment_dof == "n4.w"
    rigid = fem.beam_mck(CLAMPED, 4, mass="consistent")
    assert rigid.dofs[0] == "n1.w" and rigid.n == 8
    with pytest.raises(ValueError):
        fem.beam_mck(BEAM, 4, mass="diagonal")


# ----------------------------------------------------------------------------- FRFs
FREQS_HZ = np.array([0.5, 7.0, 33.0, 90.0, 260.0])


@pytest.mark.parametrize("rayleigh", [None, RAYLEIGH], ids=["undamped", "rayleigh"])
def test_lumped_frf_equals_modal_sum(rayleigh):
    mck = lumped.lumped_mck(BEAM, 10, rayleigh)
    f, V = modal.modes(mck)
    w_i = TWO_PI * f
    zeta = (
        np.zeros_like(w_i) if rayleigh is None else rayleigh[0] / (2 * w_i) + rayleigh[1] * w_i / 2
    )
    w = TWO_PI * FREQS_HZ[:, None]
    h_modal = np.sum(V[-1] ** 2 / (w_i**2 - w**2 + 2j * zeta * w_i * w), axis=1)
    np.testing.assert_allclose(
        lumped.tip_receptance(BEAM, FREQS_HZ, rayleigh=rayleigh), h_modal, rtol=1e-9
    )


@pytest.mark.parametrize("rayleigh", [None, RAYLEIGH], ids=["undamped", "rayleigh"])
def test_three_discrete_frfs_agree(rayleigh):
    h_l = lumped.tip_receptance(BEAM, FREQS_HZ, rayleigh=rayleigh)
    np.testing.assert_allclose(
        myklestad.tip_receptance(BEAM, FREQS_HZ, rayleigh=rayleigh), h_l, rtol=1e-8
    )
    np.testing.assert_allclose(
        fem.tip_receptance(BEAM, FREQS_HZ, rayleigh=rayleigh), h_l, rtol=1e-8
    )


def test_continuous_frf_static_limit():
    # The modes left out of the 20-mode sum contribute O(N^-3) of the static flexibility;
    # 20 modes leave less than 1e-6 (and more modes leave less).
    h = [continuous.tip_receptance(BEAM, [1e-4], n_modes=k)[0].real for k in (20, 40)]
    static = 1 / BEAM.static_tip_stiffness()
    assert h[0] == pytest.approx(static, rel=1e-6)
    assert abs(h[1] - static) < abs(h[0] - static)


@pytest.mark.parametrize("method", [lumped, myklestad, continuous, fem], ids=lambda m: m.__name__)
def test_frf_poles_at_natural_frequencies(method):
    # The undamped receptance changes sign through +-infinity at each natural frequency.
    for fn in method.natural_frequencies(BEAM, 10, 2):
        lo, hi = method.tip_receptance(BEAM, [fn * (1 - 1e-7), fn * (1 + 1e-7)]).real
        assert lo > 0 > hi or hi > 0 > lo
        assert min(abs(lo), abs(hi)) > 1e3 / BEAM.static_tip_stiffness()


def test_damped_frf_is_passive():
    # Passivity: the imaginary part of a driving-point receptance is <= 0 (exp(+i w t)).
    f = np.linspace(1, 300, 60)
    for method in (lumped, myklestad, continuous, fem):
        assert np.all(method.tip_receptance(BEAM, f, rayleigh=RAYLEIGH).imag < 0)


# --------------------------------------------------------------------------- modal helpers
def test_modal_damping_ratios_rayleigh_closed_form():
    mck = lumped.lumped_mck(BEAM, 10, RAYLEIGH)
    w = TWO_PI * modal.modes(mck, 3)[0]
    np.testing.assert_allclose(
        modal.modal_damping_ratios(mck, 3), RAYLEIGH[0] / (2 * w) + RAYLEIGH[1] * w / 2, rtol=1e-10
    )


def test_modes_are_mass_normalised_and_tip_positive():
    mck = fem.beam_mck(BEAM, 6, mass="consistent")
    f, V = modal.modes(mck, 4)
    np.testing.assert_allclose(V.T @ mck.M @ V, np.eye(4), atol=1e-10)
    np.testing.assert_allclose(V.T @ mck.K @ V, np.diag((TWO_PI * f) ** 2), rtol=1e-9, atol=1e-6)
    assert np.all(V[mck.index("n6.w")] > 0) and np.all(np.diff(f) > 0)


def test_normalise_shape_eq_a_3_6():
    u = np.array([[0.1, -2.0], [0.4, -1.0], [-0.9, -3.0]])
    v = modal.normalise_shape(u)
    np.testing.assert_allclose(np.linalg.norm(v, axis=0), 1.0)
    assert np.all(v[-1] > 0)
    np.testing.assert_allclose(v[:, 1], np.array([2.0, 1.0, 3.0]) / math.sqrt(14))
    np.testing.assert_allclose(modal.normalise_shape(u[:, 0]), v[:, 0])


def test_mode_shapes_of_all_methods_sampled_at_the_stations():
    for method in (lumped, myklestad, continuous, fem):
        x, s = method.mode_shapes(BEAM, 10, 2)
        np.testing.assert_allclose(x, np.arange(1, 11) / 10)
        assert s.shape == (10, 2)
        np.testing.assert_allclose(np.linalg.norm(s, axis=0), 1.0)
        # Mode 1 has no node, mode 2 one node along the beam.
        assert np.all(s[:, 0] > 0) and np.count_nonzero(np.diff(np.sign(s[:, 1]))) == 1


# ------------------------------------------------------------------ scaling (property test)
@settings(max_examples=20, deadline=None)
@given(
    E=st.floats(50e9, 400e9),
    I=st.floats(1e-9, 1e-6),
    rho=st.floats(1000, 9000),
    A=st.floats(1e-5, 1e-2),
    L=st.floats(0.2, 5.0),
    mu=st.sampled_from([0.0, 0.5]),
    k_o=st.sampled_from([0.0, 0.2]),
)
def test_frequencies_scale_with_sqrt_EI_over_mL4(E, I, rho, A, L, mu, k_o):
    # For fixed dimensionless tip mass and root flexibility the frequencies are
    # (beta L)^2 sqrt(EI / (m L^4)): continuous exactly, the discrete models for fixed n.
    kt = math.inf if k_o == 0 else E * I / (k_o * L)
    beam = Beam(L, E, I, rho, A, root_stiffness=kt, tip_mass=mu * rho * A * L)
    ref = dataclasses.replace(
        CLAMPED,
        root_stiffness=CLAMPED.bending_stiffness / (k_o * CLAMPED.length) if k_o else math.inf,
        tip_mass=mu * CLAMPED.mass,
    )
    ratio = omega_scale(beam) / omega_scale(ref)
    np.testing.assert_allclose(
        continuous.natural_frequencies(beam), continuous.natural_frequencies(ref) * ratio, rtol=1e-9
    )
    np.testing.assert_allclose(
        myklestad.natural_frequencies(beam, 6),
        myklestad.natural_frequencies(ref, 6) * ratio,
        rtol=1e-8,
    )
    if mu == 0 and k_o == 0:
        np.testing.assert_allclose(
            continuous.natural_frequencies(beam) * TWO_PI / omega_scale(beam),
            [1.8751041**2, 4.6940911**2],
            rtol=1e-6,
        )


# --------------------------------------------------------------- the shipped model, Table 2.1-2
TABLE_2_1_2 = {  # thesis Table 2.1-2, Hz (modes 1, 2); own copy
    "lumped": (21.3524, 144.4093),
    "myklestad": (21.3517, 144.4092),
    "continuous": (21.4249, 146.0992),
    "fem": (21.3582, 144.4635),
}


def test_table_2_1_2_per_method():
    from absorber_opt.structures import load_structure

    beam = load_structure("test_beam")
    methods = {"lumped": lumped, "myklestad": myklestad, "continuous": continuous, "fem": fem}
    for name, method in methods.items():
        f = method.natural_frequencies(beam, 10, 2)
        thesis = TABLE_2_1_2[name]
        assert f[0] == pytest.approx(thesis[0], rel=1e-3), name
        assert f[1] == pytest.approx(thesis[1], rel=6e-3), name
    # Why the FE default is lumped mass: a consistent-mass FE model is near the continuous
    # solution and misses the thesis's (NASTRAN) FE column in mode 2 by far more than 0.6 %.
    f_cons = fem.natural_frequencies(beam, 10, 2, mass="consistent")
    assert abs(f_cons[1] / TABLE_2_1_2["fem"][1] - 1) > 6e-3
