"""Identification tools against closed forms and synthetic data with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.linalg import eigh

from absorber_opt.analysis.identification import (
    fit_parameter,
    half_power_damping,
    mac,
    mode_shapes_from_frf,
    rayleigh_fit,
    static_calibration,
)

TWO_PI = 2 * np.pi


# --------------------------------------------------------------------------- Rayleigh fit
def test_rayleigh_fit_two_modes_matches_cramer_solution():
    # 2 zeta_i w_i = alpha + beta w_i^2 for two modes, solved by hand (Cramer's rule)
    f = np.array([20.0, 150.0])
    zeta = np.array([0.015, 0.006])
    w = TWO_PI * f
    r = 2 * zeta * w
    det = w[1] ** 2 - w[0] ** 2
    alpha_ref = (r[0] * w[1] ** 2 - r[1] * w[0] ** 2) / det
    beta_ref = (r[1] - r[0]) / det
    alpha, beta = rayleigh_fit(f, zeta)
    assert alpha == pytest.approx(alpha_ref, rel=1e-12)
    assert beta == pytest.approx(beta_ref, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    alpha=st.floats(0.0, 20.0),
    beta=st.floats(1e-7, 1e-4),
    f=st.lists(st.floats(1.0, 500.0), min_size=2, max_size=5, unique=True),
)
def test_rayleigh_fit_recovers_exact_rayleigh_damping(alpha, beta, f):
    f = np.sort(np.array(f))
    if np.min(np.diff(f)) < 0.5:  # nearly coincident modes cannot separate alpha, beta
        return
    w = TWO_PI * f
    zeta = 0.5 * (alpha / w + beta * w)  # the damping ratios of C = alpha M + beta K
    a, b = rayleigh_fit(f, zeta)
    assert a == pytest.approx(alpha, rel=1e-7, abs=1e-9)
    assert b == pytest.approx(beta, rel=1e-7)


def test_rayleigh_fit_refuses_one_mode():
    with pytest.raises(ValueError):
        rayleigh_fit([20.0], [0.01])


# --------------------------------------------------------------------------- half power
def _sdof_receptance(f_hz, fn_hz, zeta, m=0.5):
    k = m * (TWO_PI * fn_hz) ** 2
    c = 2 * zeta * np.sqrt(k * m)
    w = TWO_PI * np.asarray(f_hz)
    return 1.0 / (k - m * w**2 + 1j * c * w)


def _half_power_closed_form(zeta):
    """What the 3 dB method gives for an SDOF receptance, sampled infinitely finely.

    |H|^2 = 1/((1-r^2)^2 + (2 zeta r)^2) peaks at r_p^2 = 1 - 2 zeta^2; it is half the
    peak at r^2 = 1 - 2 zeta^2 -+ 2 zeta sqrt(1 - zeta^2).
    """
    root = 2 * zeta * np.sqrt(1 - zeta**2)
    ra, rb = np.sqrt(1 - 2 * zeta**2 - root), np.sqrt(1 - 2 * zeta**2 + root)
    return (rb - ra) / (2 * np.sqrt(1 - 2 * zeta**2)), np.sqrt(1 - 2 * zeta**2)


@pytest.mark.parametrize("zeta", [0.0147, 0.0056, 0.05])
@pytest.mark.parametrize("per_bandwidth", [10, 40])
def test_half_power_sdof_matches_closed_form_within_sampling_error(zeta, per_bandwidth):
    fn = 21.3
    zeta_hp, rp = _half_power_closed_form(zeta)
    b = zeta * fn  # half of the half-power bandwidth, Hz
    df = b / per_bandwidth
    f = np.arange(1.0, 3 * fn, df)
    peak, z = half_power_damping(f, _sdof_receptance(f, fn, zeta))
    assert peak.shape == (1,)
    # a parabola through the three top samples puts the vertex well inside one step
    assert abs(peak[0] - fn * rp) < df / 20
    # linear interpolation of a crossing errs by <= df^2 |y''| / (8 |y'|); at the half-power
    # point of a resonance |y''/y'| = 1/(2b), so the ratio errs by <= (df/b)^2 / 16: allow 2x
    assert abs(z[0] / zeta_hp - 1) < (df / b) ** 2 / 8
    # the method's own error against the true zeta is 2 zeta^2 to leading order
    assert zeta_hp / zeta - 1 == pytest.approx(2 * zeta**2, rel=0.05)


def test_half_power_sdof_recovers_zeta_within_method_error():
    fn, zeta = 147.8, 0.0056
    f = np.linspace(100.0, 200.0, 20001)  # 0.005 Hz: 166 samples per zeta fn
    _, z = half_power_damping(f, _sdof_receptance(f, fn, zeta))
    # tolerance: the method's O(zeta^2) bias (2 zeta^2 relative) plus 1e-4 for sampling
    assert z[0] == pytest.approx(zeta, rel=2 * zeta**2 + 1e-4)


def _two_dof():
    """Two masses on a cantilever (flexibility of a beam at x = 0.5, 1 m; EI = 6842.66 N m^2)
    with modal damping chosen per mode: C = M Phi diag(2 zeta w) Phi^T M."""
    x = np.array([0.5, 1.0])
    lo, hi = np.minimum.outer(x, x), np.maximum.outer(x, x)
    K = np.linalg.inv(lo**2 * (3 * hi - lo) / (6 * 6842.66))
    M = np.diag([1.25, 0.7])
    w2, phi = eigh(K, M)  # mass-normalised
    w = np.sqrt(w2)
    zeta = np.array([0.0147, 0.0056])
    C = M @ phi @ np.diag(2 * zeta * w) @ phi.T @ M
    return M, C, K, w / TWO_PI, zeta, phi


def _frf_matrix(M, C, K, f_hz):
    w = TWO_PI * np.asarray(f_hz)
    return np.stack([np.linalg.inv(K - wi**2 * M + 1j * wi * C) for wi in w], axis=-1)


def test_half_power_two_dof_recovers_both_modal_damping_ratios():
    M, C, K, fn, zeta, phi = _two_dof()
    f = np.linspace(1.0, 1.6 * fn[1], 40001)
    H = _frf_matrix(M, C, K, f)[1, 1]  # driving point at the tip
    peaks, z = half_power_damping(f, H)
    assert peaks.shape == (2,)
    # tolerance: 2 zeta^2 (the method's bias) + the other mode's background B at the peak
    # h: a real B adds 2 Re(h B) to |H|^2, odd about the peak, so it moves both crossings
    # alike and the bandwidth changes only at second order, (B/h)^2: allow 2 (B/h)^2
    for i in range(2):
        j = 1 - i
        wi = TWO_PI * fn[i]
        own = phi[1, i] ** 2 / (2 * zeta[i] * wi**2)
        other = phi[1, j] ** 2 / abs((TWO_PI * fn[j]) ** 2 - wi**2)
        tol = 2 * zeta[i] ** 2 + 2 * (other / own) ** 2 + 1e-4
        assert z[i] == pytest.approx(zeta[i], rel=tol)
        assert tol < 0.01  # the check is meaningful
    assert peaks == pytest.approx(fn, rel=1e-3)


def test_half_power_refuses_peak_at_range_edge():
    f = np.linspace(21.0, 21.4, 50)  # the upper half-power point lies beyond 21.4 Hz
    with pytest.raises(ValueError, match="outside the frequency range"):
        half_power_damping(f, _sdof_receptance(f, 21.3, 0.0147), peaks_hz=[21.3])


# --------------------------------------------------------------------------- mode shapes
def test_mode_shapes_from_synthetic_frf_match_eigenvectors():
    # a 4-DOF spring-mass chain fixed at one end, force at the free end
    n = 4
    M = np.diag([1.0, 1.0, 1.0, 0.6])
    k = 2.0e5
    K = k * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    K[-1, -1] = k
    w2, phi = eigh(K, M)
    w = np.sqrt(w2)
    zeta = np.full(n, 0.01)
    C = M @ phi @ np.diag(2 * zeta * w) @ phi.T @ M
    fn = w / TWO_PI
    f = np.union1d(np.linspace(0.5 * fn[0], 1.2 * fn[-1], 801), fn)  # peaks sampled
    column = _frf_matrix(M, C, K, f)[:, -1, :]  # all responses to the tip force
    shapes = mode_shapes_from_frf(f, column, fn)
    ref = phi / np.linalg.norm(phi, axis=0) * np.sign(phi[-1])  # eq. A.3-6
    assert shapes.shape == (n, n)
    assert np.allclose(np.linalg.norm(shapes, axis=0), 1.0)
    assert np.all(shapes[-1] > 0)
    # error bound: the quadrature parts of the off-resonant modes at each natural frequency
    # (modal sum), relative to the resonant one; 2x for the normalisation's effect
    for col in range(n):
        wl = w[col]
        im = phi[-1] * (-2 * zeta * w * wl) / ((w**2 - wl**2) ** 2 + (2 * zeta * w * wl) ** 2)
        contamination = np.linalg.norm(np.delete(im * phi, col, axis=1).sum(axis=1))
        tol = 2 * contamination / np.linalg.norm(im[col] * phi[:, col]) + 1e-12
        assert np.max(np.abs(shapes[:, col] - ref[:, col])) < tol
        assert tol < 0.05  # the check is meaningful
    assert np.all(np.diag(mac(shapes, ref)) > 0.999)


# --------------------------------------------------------------------------- static calibration
def _deflection_by_integration(x, a, F, EI, Kt):
    """Deflection at x under a force F at a: integrate the curvature M/EI twice (quad)."""

    def moment(s):
        return F * (a - s) if s < a else 0.0

    bending, _ = quad(lambda s: (x - s) * moment(s) / EI, 0.0, x, points=[a] if a < x else None)
    return bending + x * F * a / Kt  # rigid rotation about the clamp spring


def _synthetic_measurements(EI, Kt, loads, forces, points):
    rows = []
    for a, F in zip(loads, forces, strict=True):
        rows.append([_deflection_by_integration(x, a, F, EI, Kt) for x in points])
    return np.array(rows)


def test_static_calibration_exact_data():
    EI, Kt = 6842.66, 40510.0
    loads, forces, points = [0.5, 1.0], [20.0, 10.0], [0.5, 1.0]  # the thesis's 2 x 2 layout
    w = _synthetic_measurements(EI, Kt, loads, forces, points)
    cal = static_calibration(loads, forces, points, w)
    assert cal.bending_stiffness == pytest.approx(EI, rel=1e-9)
    assert cal.root_stiffness == pytest.approx(Kt, rel=1e-9)
    assert np.max(np.abs(cal.residuals_m)) < 1e-12


def test_static_calibration_with_noise_within_noise_implied_tolerance():
    EI, Kt = 6842.66, 40510.0
    loads, forces = [0.4, 0.7, 1.0], [20.0, 15.0, 10.0]
    points = [0.25, 0.5, 0.75, 1.0]
    w = _synthetic_measurements(EI, Kt, loads, forces, points)
    sigma = 2e-6  # m, a dial gauge's resolution
    rng = np.random.default_rng(7)
    noisy = w + sigma * rng.standard_normal(w.shape)
    cal = static_calibration(loads, forces, points, noisy)
    # standard errors of the compliances z = [1/EI, 1/Kt]: sigma^2 (S^T S)^-1, [S] rebuilt
    # here from the integrated unit-load deflections (one compliance at a time)
    S = np.column_stack(
        [
            (_synthetic_measurements(1.0, np.inf, loads, forces, points)).ravel(),
            (_synthetic_measurements(np.inf, 1.0, loads, forces, points)).ravel(),
        ]
    )
    std = sigma * np.sqrt(np.diag(np.linalg.inv(S.T @ S)))
    assert abs(1 / cal.bending_stiffness - 1 / EI) < 5 * std[0]
    assert abs(1 / cal.root_stiffness - 1 / Kt) < 5 * std[1]
    assert np.std(cal.residuals_m) < 3 * sigma


def test_static_calibration_refuses_degenerate_layout():
    with pytest.raises(ValueError):
        static_calibration([1.0], [10.0], [1.0], [[1e-3]])  # one number, two unknowns


# --------------------------------------------------------------------------- fit_parameter
def _two_dof_tip_mass_frequencies(tip_mass, m1=0.3, m2=0.1, k1=4.0e4, k2=2.0e4):
    """Closed-form natural frequencies (Hz) of a 2-DOF chain with an added tip mass."""
    a, b = m1, m2 + tip_mass
    # det([[k1+k2 - a w2, -k2], [-k2, k2 - b w2]]) = 0: a b w2^2 - (a k2 + b (k1+k2)) w2 + k1 k2
    p = a * k2 + b * (k1 + k2)
    disc = np.sqrt(p**2 - 4 * a * b * k1 * k2)
    w2 = np.array([(p - disc), (p + disc)]) / (2 * a * b)
    return np.sqrt(w2) / TWO_PI


def test_fit_parameter_recovers_tip_mass_from_a_different_method():
    # targets by the closed form, prediction by a numerical eigen-solution: two methods
    def predict(tip_mass):
        M = np.diag([0.3, 0.1 + tip_mass])
        K = np.array([[6.0e4, -2.0e4], [-2.0e4, 2.0e4]])
        return np.sqrt(eigh(K, M, eigvals_only=True)) / TWO_PI

    true = 0.0425
    res = fit_parameter(predict, _two_dof_tip_mass_frequencies(true), bounds=(0.0, 0.5))
    assert res.success
    assert res.value == pytest.approx(true, rel=1e-8)
    assert np.max(np.abs(res.relative_residuals)) < 1e-10
    assert np.allclose(res.residuals_hz, res.predicted_hz - _two_dof_tip_mass_frequencies(true))


def test_fit_parameter_weights_select_targets_and_bounds_hold():
    f_true = _two_dof_tip_mass_frequencies(0.05)
    targets = np.array([f_true[0], 1.1 * f_true[1]])  # mode 2 inconsistent on purpose
    # weight zero on mode 2: mode 1 alone determines the mass exactly
    res = fit_parameter(_two_dof_tip_mass_frequencies, targets, (0.0, 0.5), weights=[1, 0])
    assert res.value == pytest.approx(0.05, rel=1e-8)
    assert res.relative_residuals[1] == pytest.approx(1 / 1.1 - 1, rel=1e-6)
    # a target that needs a negative mass ends at the bound
    stiff = _two_dof_tip_mass_frequencies(0.0) * 1.05
    res = fit_parameter(_two_dof_tip_mass_frequencies, stiff, (0.0, 0.5))
    assert res.value == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------------- MAC
def test_mac_properties():
    rng = np.random.default_rng(1)
    a = rng.standard_normal((6, 3))
    m = mac(a, a * np.array([2.0, -3.0, 0.5]))  # scaling and sign do not matter
    assert np.allclose(np.diag(m), 1.0)
    q, _ = np.linalg.qr(a)
    assert np.allclose(mac(q, q), np.eye(3), atol=1e-12)


def test_static_regressors_agree_with_the_lumped_flexibility_matrix():
    # second implementation of the same influence coefficients (App. A.2)
    from absorber_opt.analysis.identification import static_regressors
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.lumped import flexibility_matrix, stations

    beam = load_structure("test_beam")
    x = stations(beam, 6)
    A = flexibility_matrix(beam, 6)
    z = np.array([1 / beam.bending_stiffness, 1 / beam.root_stiffness])
    for j, a in enumerate(x):
        assert np.allclose(static_regressors(a, x) @ z, A[:, j], rtol=1e-12)
