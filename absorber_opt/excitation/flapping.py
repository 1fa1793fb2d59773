"""Blade flapping of a rotor without cyclic pitch.

Azimuth psi is measured from the downstream direction in the sense of rotation, so the blade
advances at psi = 90 deg (``U_T = Omega R (x + mu sin psi)``); flapping beta is
positive towards the thrust. The Fourier form used here is
``beta = beta0 + A1 cos psi + B1 sin psi + ...``, i.e. Bramwell's ``a0 - a1 cos psi - b1 sin psi``.

The flapping equation in azimuth, with ``' = d/dpsi`` and
``x = r/R`` (hinge at ``x_e = e/R``, moment arm ``x - x_e``)::

    beta'' + (1 + eps) beta = M_A / (I_b Omega^2)
                            = gamma/2 * int_{x_e}^1 (x - x_e) (theta u_T^2 + u_P u_T) dx

with ``u_T = x + mu sin psi``, ``u_P = -lambda_i - (x - x_e) beta' - mu beta cos psi``, Lock
number ``gamma = rho a c R^4 / I_b`` and ``eps = m r_cg e / I_b``.
The aerodynamics are linear blade-element forms without stall or reverse-flow
corrections, evaluated by Gauss-Legendre quadrature along the span.

Two solutions of the periodic steady state are provided: [`periodic_flapping`][] (Fourier
collocation: exact periodic solution of the linear periodic equation, all harmonics) and
[`integrate_flapping`][] (time integration from rest with ``solve_ivp`` until transients die,
then a Fourier fit of the last revolution), and Bramwell's first-harmonic closed forms
([`closed_form_flapping`][]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

N_GAUSS = 8  # exact for the span polynomials (degree <= 4 in x)
N_COLLOCATION = 120  # azimuth points per revolution: divisible by 2, 3, 4, 5, 6, 8


@dataclass(frozen=True)
class FlappingCoefficients:
    """Coning and first-harmonic flapping: beta = beta0 + A1 cos psi + B1 sin psi.

    Parameters
    ----------
    beta0 : float
        Coning, the mean flapping angle [rad], positive towards the thrust.
    A1 : float
        Coefficient of cos psi [rad] (Bramwell's ``-a1``).
    B1 : float
        Coefficient of sin psi [rad] (Bramwell's ``-b1``).
    """

    beta0: float
    A1: float
    B1: float

    def degrees(self) -> dict[str, float]:
        """The three coefficients in degrees.

        Returns
        -------
        dict of str to float
            ``{"beta0": ..., "A1": ..., "B1": ...}`` [deg].
        """
        return {k: math.degrees(getattr(self, k)) for k in ("beta0", "A1", "B1")}


def closed_form_flapping(
    theta_rad: float, mu: float, lambda_i: float, lock_number: float
) -> FlappingCoefficients:
    """Bramwell's first-harmonic flapping solution (zero hinge offset).

    ``beta0 = gamma/8 (theta (1 + mu^2) - 4/3 lambda_i)``,
    ``A1 = -mu (8/3 theta - 2 lambda_i) / (1 - mu^2/2)``,
    ``B1 = -4/3 mu beta0 / (1 + mu^2/2)``.

    Parameters
    ----------
    theta_rad : float
        Blade pitch (collective) [rad].
    mu : float
        Advance ratio V / (Omega R) [-], free stream in the disc plane.
    lambda_i : float
        Uniform induced inflow ratio v_i / (Omega R) [-], positive down through the disc.
    lock_number : float
        Lock number gamma = rho a c R^4 / I_b [-].

    Returns
    -------
    FlappingCoefficients
        Coning ``beta0`` and first harmonics ``A1``, ``B1`` [rad].
    """
    beta0 = lock_number / 8.0 * (theta_rad * (1.0 + mu**2) - 4.0 / 3.0 * lambda_i)
    a1 = -mu * (8.0 / 3.0 * theta_rad - 2.0 * lambda_i) / (1.0 - 0.5 * mu**2)
    b1 = -4.0 / 3.0 * beta0 * mu / (1.0 + 0.5 * mu**2)
    return FlappingCoefficients(beta0, a1, b1)


def _gauss(x_hinge: float, n: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [x_hinge, 1]."""
    t, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (1.0 - x_hinge)
    return x_hinge + half * (t + 1.0), half * w


def _span_integrals(psi: np.ndarray, mu: float, x_hinge: float) -> tuple[np.ndarray, ...]:
    """I1 = int (x-x_e) u_T^2, I2 = int (x-x_e) u_T, I3 = int (x-x_e)^2 u_T over the span."""
    x, w = _gauss(x_hinge)
    arm = x - x_hinge
    ut = x[None, :] + mu * np.sin(psi)[:, None]
    return (ut**2 * arm) @ w, (ut * arm) @ w, (ut * arm**2) @ w


def _spectral_matrices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivative matrices on n equispaced points of one period 2 pi."""
    k = np.fft.fftfreq(n, d=1.0 / n)
    k1 = 1j * k
    if n % 2 == 0:
        k1[n // 2] = 0.0  # the Nyquist mode has no real first derivative
    eye = np.eye(n)
    f = np.fft.fft(eye, axis=0)
    d1 = np.real(np.fft.ifft(k1[:, None] * f, axis=0))
    d2 = np.real(np.fft.ifft(-(k**2)[:, None] * f, axis=0))
    return d1, d2


@dataclass(frozen=True)
class FlappingSolution:
    """Periodic flapping over one revolution, sampled at equispaced azimuths.

    Attributes
    ----------
    psi : numpy.ndarray
        Blade azimuths ``2 pi j / n`` [rad], from downstream in the sense of rotation, shape
        ``(n,)``.
    beta : numpy.ndarray
        Flapping angle at each azimuth [rad], positive towards the thrust, shape ``(n,)``.
    dbeta : numpy.ndarray
        Its first derivative with respect to azimuth, d beta / d psi [rad/rad], shape ``(n,)``.
    ddbeta : numpy.ndarray
        Its second derivative with respect to azimuth, d^2 beta / d psi^2 [rad/rad^2], shape
        ``(n,)``.
    """

    psi: np.ndarray
    beta: np.ndarray
    dbeta: np.ndarray
    ddbeta: np.ndarray

    def harmonics(self, n_max: int = 4) -> tuple[float, np.ndarray, np.ndarray]:
        """Fourier coefficients of beta = beta0 + sum A_n cos n psi + B_n sin n psi.

        Parameters
        ----------
        n_max : int, optional
            Highest harmonic (per rev) returned.

        Returns
        -------
        beta0 : float
            Mean flapping (coning) [rad].
        A : numpy.ndarray
            Cosine coefficients A_1 to A_n_max [rad], shape ``(n_max,)``.
        B : numpy.ndarray
            Sine coefficients B_1 to B_n_max [rad], shape ``(n_max,)``.
        """
        return fourier_coefficients(self.beta, n_max)

    def first_harmonics(self) -> FlappingCoefficients:
        """Coning and first-harmonic flapping of this periodic solution.

        Returns
        -------
        FlappingCoefficients
            ``beta0``, ``A1``, ``B1`` [rad], comparable with [`closed_form_flapping`][].
        """
        b0, a, b = self.harmonics(1)
        return FlappingCoefficients(b0, float(a[0]), float(b[0]))


def fourier_coefficients(values: np.ndarray, n_max: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Mean and cosine/sine coefficients of samples at psi_j = 2 pi j / n over one period.

    Parameters
    ----------
    values : numpy.ndarray
        Samples of a 2 pi-periodic function at ``n`` equispaced azimuths from 0, shape
        ``(n,)``; any unit.
    n_max : int
        Highest harmonic returned; must be below ``n / 2`` to be resolved.

    Returns
    -------
    mean : float
        The mean value, in the unit of ``values``.
    a : numpy.ndarray
        Coefficients of cos(k psi), k = 1 to n_max, shape ``(n_max,)``.
    b : numpy.ndarray
        Coefficients of sin(k psi), k = 1 to n_max, shape ``(n_max,)``.
    """
    n = len(values)
    c = np.fft.rfft(values) / n
    a = 2.0 * c[1 : n_max + 1].real
    b = -2.0 * c[1 : n_max + 1].imag
    return float(c[0].real), a, b


def periodic_flapping(
    theta_rad: float,
    mu: float,
    lambda_i: float,
    lock_number: float,
    x_hinge: float = 0.0,
    epsilon: float = 0.0,
    n_points: int = N_COLLOCATION,
) -> FlappingSolution:
    """Exact periodic solution of the linear flapping equation by Fourier collocation.

    The equation ``beta'' + gamma/2 I3 beta' + (1 + eps + gamma/2 mu cos psi I2) beta
    = gamma/2 (theta I1 - lambda_i I2)`` has 2 pi-periodic coefficients; collocating it at
    ``n_points`` azimuths with spectral derivatives gives the periodic solution with all its
    harmonics (spectrally accurate; the span integrals I_k are by quadrature).

    Parameters
    ----------
    theta_rad : float
        Blade pitch (collective) [rad].
    mu : float
        Advance ratio V / (Omega R) [-], free stream in the disc plane.
    lambda_i : float
        Uniform induced inflow ratio v_i / (Omega R) [-], positive down through the disc.
    lock_number : float
        Lock number gamma = rho a c R^4 / I_b [-].
    x_hinge : float, optional
        Flapping-hinge offset over the rotor radius, e / R [-]; default 0 (central hinge).
    epsilon : float, optional
        Hinge-offset raise of the squared flap frequency, m r_cg e / I_b [-]; default 0.
    n_points : int, optional
        Collocation azimuths per revolution.

    Returns
    -------
    FlappingSolution
        beta [rad] and its first and second derivatives with respect to azimuth [rad/rad],
        each of shape ``(n_points,)``, at ``psi = 2 pi j / n_points``.
    """
    psi = 2.0 * np.pi * np.arange(n_points) / n_points
    i1, i2, i3 = _span_integrals(psi, mu, x_hinge)
    g = 0.5 * lock_number
    d1, d2 = _spectral_matrices(n_points)
    a = d2 + np.diag(g * i3) @ d1 + np.diag(1.0 + epsilon + g * mu * np.cos(psi) * i2)
    rhs = g * (theta_rad * i1 - lambda_i * i2)
    beta = np.linalg.solve(a, rhs)
    return FlappingSolution(psi, beta, d1 @ beta, d2 @ beta)


def flap_moment_ratio(
    psi: float,
    beta: float,
    dbeta: float,
    theta_rad: float,
    mu: float,
    lambda_i: float,
    lock_number: float,
    x_hinge: float = 0.0,
) -> float:
    """M_A / (I_b Omega^2) by span quadrature of the blade-element lift.

    Parameters
    ----------
    psi : float
        Blade azimuth [rad], from downstream in the sense of rotation.
    beta : float
        Flapping angle [rad], positive towards the thrust.
    dbeta : float
        Flapping rate with respect to azimuth, d beta / d psi [rad/rad].
    theta_rad : float
        Blade pitch (collective) [rad].
    mu : float
        Advance ratio V / (Omega R) [-], free stream in the disc plane.
    lambda_i : float
        Uniform induced inflow ratio v_i / (Omega R) [-], positive down through the disc.
    lock_number : float
        Lock number gamma = rho a c R^4 / I_b [-].
    x_hinge : float, optional
        Flapping-hinge offset over the rotor radius, e / R [-]; default 0 (central hinge).

    Returns
    -------
    float
        The aerodynamic flap moment about the hinge over I_b Omega^2 [-], the right-hand
        side of the flapping equation in azimuth.
    """
    x, w = _gauss(x_hinge)
    ut = x + mu * math.sin(psi)
    up = -lambda_i - (x - x_hinge) * dbeta - mu * beta * math.cos(psi)
    return 0.5 * lock_number * float(np.dot(w, (x - x_hinge) * (theta_rad * ut**2 + up * ut)))


def integrate_flapping(
    theta_rad: float,
    mu: float,
    lambda_i: float,
    lock_number: float,
    x_hinge: float = 0.0,
    epsilon: float = 0.0,
    revolutions: int = 40,
    n_max: int = 4,
    rtol: float = 1e-10,
) -> tuple[float, np.ndarray, np.ndarray]:
    """Flapping harmonics from a time integration of the flapping equation from rest.

    Integrates ``revolutions`` revolutions with ``solve_ivp`` (DOP853), so that the transient
    (decaying like ``exp(-gamma/16 psi)`` in hover) is gone, and Fourier-fits the last one.

    Parameters
    ----------
    theta_rad : float
        Blade pitch (collective) [rad].
    mu : float
        Advance ratio V / (Omega R) [-], free stream in the disc plane.
    lambda_i : float
        Uniform induced inflow ratio v_i / (Omega R) [-], positive down through the disc.
    lock_number : float
        Lock number gamma = rho a c R^4 / I_b [-].
    x_hinge : float, optional
        Flapping-hinge offset over the rotor radius, e / R [-]; default 0 (central hinge).
    epsilon : float, optional
        Hinge-offset raise of the squared flap frequency, m r_cg e / I_b [-]; default 0.
    revolutions : int, optional
        Revolutions integrated from rest; the last one is Fourier-fitted.
    n_max : int, optional
        Highest harmonic (per rev) returned.
    rtol : float, optional
        Relative tolerance of the integrator (the absolute one is 1e-2 times it) [-].

    Returns
    -------
    beta0 : float
        Mean flapping (coning) [rad].
    A : numpy.ndarray
        Cosine coefficients A_1 to A_n_max [rad], shape ``(n_max,)``.
    B : numpy.ndarray
        Sine coefficients B_1 to B_n_max [rad], shape ``(n_max,)``.

    Raises
    ------
    SolveError
        If ``solve_ivp`` fails.
    """

    def rhs(psi: float, y: np.ndarray) -> list[float]:
        m = flap_moment_ratio(psi, y[0], y[1], theta_rad, mu, lambda_i, lock_number, x_hinge)
        return [y[1], m - (1.0 + epsilon) * y[0]]

    n_s = 256
    last = 2.0 * np.pi * (revolutions - 1) + 2.0 * np.pi * np.arange(n_s) / n_s
    sol = solve_ivp(
        rhs,
        (0.0, 2.0 * np.pi * revolutions),
        [0.0, 0.0],
        method="DOP853",
        t_eval=last,
        rtol=rtol,
        atol=rtol * 1e-2,
    )
    if not sol.success:
        from absorber_opt.errors import SolveError

        raise SolveError(f"flapping integration failed: {sol.message}")
    return fourier_coefficients(sol.y[0], n_max)
