"""Distributed-parameter (Euler-Bernoulli) model of the test beam.

The beam ``m w_tt + EI w_xxxx = f`` with a torsional root spring ``K_t`` and a tip mass
``m_tip``. Free vibration gives ``phi = c1 cos bx + c2 cosh bx + c3 sin bx + c4 sinh bx`` and a 4x4
frequency matrix from the four boundary conditions (every row re-derived and confirmed, see
[`frequency_matrix`][]).

Numerics: for high modes ``cosh`` and ``sinh`` cancel catastrophically (``cosh 40 ~ 1e17``),
so roots and eigenfunctions are computed in the equivalent, well-conditioned basis
``cos bx, sin bx, exp(-bx), exp(-b(L-x))``; it spans the same functions, so its determinant
has the same zeros (it differs from that of the cosh/sinh basis by a positive factor). Roots are
bracketed on a fine grid in ``beta L`` and refined with Brent's method.

Mode numbers passed as ``mode_index`` are 0-based (0 = first mode).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from absorber_opt.structures import modal
from absorber_opt.structures.beam import Beam

TWO_PI = 2.0 * np.pi
_SCAN_START = 1e-3  # smallest beta L scanned (a K_t -> 0 rigid-body-like mode sits near 0)
_SCAN_STEP = 0.01  # grid step in beta L; consecutive roots are > 2 apart
_QUAD_POINTS = 400  # Gauss-Legendre points for the modal mass and stiffness integrals


def parameters(beam: Beam) -> tuple[float, float]:
    """Dimensionless ``(k_o, mu_L)`` of the frequency matrix.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).

    Returns
    -------
    k_o : float
        Root flexibility parameter ``EI / (K_t L)``, 0 for a rigid clamp (dimensionless).
    mu_L : float
        Tip mass ratio ``m_tip / M`` with ``M = rho A L`` the beam's mass (dimensionless).
    """
    k_o = 0.0 if beam.rigid_clamp else beam.bending_stiffness / (beam.root_stiffness * beam.length)
    return k_o, beam.tip_mass / beam.mass


def frequency_matrix(beam: Beam, beta_L: float) -> np.ndarray:
    """The frequency matrix ``[D]`` (cosh/sinh basis) at one ``beta L``, for ``c = (c1..c4)``.

    Rows, with ``l = beta L``, ``phi^(k)`` scaled by ``beta^-k``:

    1. ``phi(0) = 0``: ``[1, 1, 0, 0]``.
    2. ``EI phi''(0) - K_t phi'(0) = 0`` divided by ``K_t beta``:
       ``[-k_o l, k_o l, -1, -1]``.
    3. ``phi''(L) = 0``: ``[-cos l, cosh l, -sin l, sinh l]``.
    4. ``EI phi'''(L) + omega^2 m_tip phi(L) = 0`` divided by ``EI beta^3``, using
       ``omega^2 m_tip / (EI beta^3) = mu_L l``:
       ``[sin l + mu_L l cos l, sinh l + mu_L l cosh l, -cos l + mu_L l sin l,
       cosh l + mu_L l sinh l]``.

    Every row is re-derived (the signs of the root-moment and tip-shear rows follow from the
    variation of ``V = 1/2 int EI w''^2 + 1/2 K_t w'(0)^2`` and the tip
    kinetic energy). Ill-conditioned for large ``l``; the solver uses the stable basis.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    beta_L : float
        The dimensionless frequency parameter ``l = beta L``, with
        ``beta^4 = omega^2 m / EI`` (omega in rad/s, m the mass per length in kg/m).

    Returns
    -------
    ndarray
        (4, 4) real matrix ``D`` with ``D c = 0`` for the coefficients ``c`` of a mode; its
        determinant vanishes at the natural frequencies.
    """
    k, mu = parameters(beam)
    l = float(beta_L)
    c, s, C, S = np.cos(l), np.sin(l), np.cosh(l), np.sinh(l)
    return np.array(
        [
            [1.0, 1.0, 0.0, 0.0],
            [-k * l, k * l, -1.0, -1.0],
            [-c, C, -s, S],
            [s + mu * l * c, S + mu * l * C, -c + mu * l * s, C + mu * l * S],
        ]
    )


def _stable_matrix(k: float, mu: float, lam: np.ndarray) -> np.ndarray:
    """Boundary-condition matrix in the basis ``cos, sin, exp(-bx), exp(-b(L-x))``.

    Same rows as [`frequency_matrix`][]; row 2 additionally divided by ``1 + k_o l`` (> 0)
    so that the K_t -> 0 limit stays finite. Shape ``lam.shape + (4, 4)``.
    """
    lam = np.asarray(lam, float)
    c, s, E = np.cos(lam), np.sin(lam), np.exp(-lam)
    one, zero = np.ones_like(lam), np.zeros_like(lam)
    kl, ml = k * lam, mu * lam
    r1 = [one, zero, one, E]
    r2 = [-kl / (1 + kl), -one / (1 + kl), one, (kl - 1) * E / (1 + kl)]
    r3 = [-c, -s, E, one]
    r4 = [s + ml * c, -c + ml * s, (ml - 1) * E, 1 + ml]
    D = np.stack([np.stack(r, axis=-1) for r in (r1, r2, r3, r4)], axis=-2)
    return D


def _det(k: float, mu: float, lam):
    return np.linalg.det(_stable_matrix(k, mu, lam))


@lru_cache(maxsize=64)
def _roots(k: float, mu: float, count: int) -> tuple[float, ...]:
    """First ``count`` roots in beta L: bracket sign changes on a grid, refine with brentq."""
    from scipy.optimize import brentq  # lazy: scipy.optimize costs a CLI call ~0.2 s

    roots: list[float] = []
    lo = _SCAN_START
    while len(roots) < count:
        hi = lo + (count - len(roots) + 1) * np.pi
        grid = np.arange(lo, hi + _SCAN_STEP, _SCAN_STEP)
        d = _det(k, mu, grid)
        for i in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0):
            a, b = grid[i], grid[i + 1]
            if d[i] == 0.0:
                r = a
            elif d[i + 1] == 0.0:
                continue  # taken as the left end of the next interval
            else:
                r = brentq(lambda x: float(_det(k, mu, x)), a, b, xtol=1e-14, rtol=1e-14)
            if not roots or r - roots[-1] > 1e-9:
                roots.append(r)
        lo = grid[-1]
    return tuple(roots[:count])


def frequency_parameters(beam: Beam, count: int = 2) -> np.ndarray:
    """The first ``count`` roots ``beta_n L`` of ``det D = 0`` (dimensionless).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    count : int
        Number of lowest roots.

    Returns
    -------
    ndarray
        (count,) ascending roots ``beta_n L``; ``omega_n = (beta_n L)^2 sqrt(EI / (m L^4))``
        in rad/s.
    """
    k, mu = parameters(beam)
    return np.array(_roots(float(k), float(mu), int(count)))


def _omega(beam: Beam, beta_L: np.ndarray) -> np.ndarray:
    """omega = (beta L)^2 sqrt(EI / (m L^4)), rad/s."""
    return np.asarray(beta_L) ** 2 * np.sqrt(
        beam.bending_stiffness / (beam.mass_per_length * beam.length**4)
    )


def natural_frequencies(beam: Beam, n: int = 10, count: int = 2) -> np.ndarray:
    """Lowest ``count`` natural frequencies, Hz (``n`` is unused: the model is exact).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Unused (the signature is that of the discrete methods).
    count : int
        Number of lowest modes.

    Returns
    -------
    ndarray
        (count,) ascending natural frequencies, Hz.
    """
    return _omega(beam, frequency_parameters(beam, count)) / TWO_PI


def _coefficients(beam: Beam, beta_L: float) -> np.ndarray:
    """Null vector of the stable BC matrix (unit norm): the eigenfunction's coefficients."""
    k, mu = parameters(beam)
    _, _, vt = np.linalg.svd(_stable_matrix(k, mu, np.array(beta_L)))
    return vt[-1]


def _evaluate(beam: Beam, beta_L: float, a: np.ndarray, x_m, derivative: int = 0) -> np.ndarray:
    """``d^k phi / dx^k`` of the unnormalised eigenfunction with stable coefficients ``a``."""
    L = beam.length
    b = beta_L / L
    x = np.asarray(x_m, float)
    bx = b * x
    d = derivative % 4
    trig = {
        0: (np.cos(bx), np.sin(bx)),
        1: (-np.sin(bx), np.cos(bx)),
        2: (-np.cos(bx), -np.sin(bx)),
        3: (np.sin(bx), -np.cos(bx)),
    }[d]
    ex1 = (-1.0) ** derivative * np.exp(-bx)
    ex2 = np.exp(-b * (L - x))
    return b**derivative * (a[0] * trig[0] + a[1] * trig[1] + a[2] * ex1 + a[3] * ex2)


@lru_cache(maxsize=32)
def _raw_modes(beam: Beam, count: int):
    """beta L, coefficients (tip positive), modal masses and stiffnesses."""
    lams = frequency_parameters(beam, count)
    xg, wg = np.polynomial.legendre.leggauss(_QUAD_POINTS)
    x = 0.5 * beam.length * (xg + 1.0)
    w = 0.5 * beam.length * wg
    coefs, m_hat, k_hat = [], [], []
    for lam in lams:
        a = _coefficients(beam, lam)
        tip = _evaluate(beam, lam, a, beam.length)
        if tip < 0:
            a = -a
            tip = -tip
        phi = _evaluate(beam, lam, a, x)
        ddphi = _evaluate(beam, lam, a, x, 2)
        mh = beam.mass_per_length * np.sum(w * phi**2) + beam.tip_mass * tip**2
        kh = beam.bending_stiffness * np.sum(w * ddphi**2)
        if not beam.rigid_clamp:
            kh += beam.root_stiffness * _evaluate(beam, lam, a, 0.0, 1) ** 2
        coefs.append(a)
        m_hat.append(mh)
        k_hat.append(kh)
    return lams, coefs, np.array(m_hat), np.array(k_hat)


def modal_mass_stiffness(beam: Beam, count: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Modal masses and stiffnesses (units set by the shape scaling).

    For the eigenfunctions scaled to a unit coefficient vector in the stable basis:
    ``m_i = m int phi_i^2 dx + m_tip phi_i(L)^2``,
    ``k_i = EI int phi_i''^2 dx + K_t phi_i'(0)^2`` (Gauss-Legendre quadrature).
    Their ratio is ``omega_i^2`` (Rayleigh quotient), a check of the eigenfunctions.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    count : int
        Number of lowest modes.

    Returns
    -------
    modal_masses : ndarray
        (count,) ``m_i``, kg, for the dimensionless shapes of unit coefficient vector.
    modal_stiffnesses : ndarray
        (count,) ``k_i``, N/m, for the same shapes; ``k_i / m_i = omega_i^2`` in rad^2/s^2.
    """
    _, _, m_hat, k_hat = _raw_modes(beam, count)
    return m_hat, k_hat


def mode_function(beam: Beam, mode_index: int, x_m, derivative: int = 0) -> np.ndarray:
    """Mass-normalised eigenfunction ``phi_i(x)`` (or its ``derivative``-th x-derivative).

    Normalised so that ``m int phi^2 dx + m_tip phi(L)^2 = 1`` (units kg^-1/2), tip value
    positive. ``mode_index`` is 0-based; ``x_m`` in m (array or scalar).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    mode_index : int
        The mode, 0 for the first.
    x_m : float or array_like
        Positions along the beam from the root, m (0 to ``beam.length``).
    derivative : int
        Order ``k`` of the x-derivative (0: the deflection shape itself).

    Returns
    -------
    ndarray
        ``d^k phi_i / dx^k`` at ``x_m`` (same shape as ``x_m``), kg^-1/2 m^-k.
    """
    lams, coefs, m_hat, _ = _raw_modes(beam, mode_index + 1)
    lam, a = lams[mode_index], coefs[mode_index]
    return _evaluate(beam, lam, a, x_m, derivative) / np.sqrt(m_hat[mode_index])


def mode_shapes(beam: Beam, n: int = 10, count: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Eigenfunctions sampled at the stations ``x_i = i L / n``, of unit Euclidean norm.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of stations, the same as the discrete models' segments.
    count : int
        Number of lowest modes.

    Returns
    -------
    x_m : ndarray
        (n,) station positions ``i L / n``, i = 1..n, m.
    shapes : ndarray
        (n, count) deflection shapes at the stations, each column of unit Euclidean norm
        with the tip entry positive (dimensionless).
    """
    x = beam.length * np.arange(1, n + 1) / n
    lams, coefs, _, _ = _raw_modes(beam, count)
    shapes = np.column_stack([_evaluate(beam, l, a, x) for l, a in zip(lams, coefs, strict=True)])
    return x, modal.normalise_shape(shapes)


def tip_receptance(
    beam: Beam,
    frequencies_hz: Sequence[float] | np.ndarray,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
    n_modes: int = 20,
) -> np.ndarray:
    """Tip displacement per tip force by modal summation, m/N, complex.

    ``h = sum_i phi_i(L)^2 / (k_i - omega^2 m_i + i omega c_i)`` over ``n_modes`` modes,
    ``c_i = 2 zeta_i omega_i m_i`` with ``zeta_i = alpha / (2 omega_i) + beta omega_i / 2``
    if ``rayleigh = (alpha, beta)`` is given (modal damping), else undamped as printed.
    ``n`` is unused (signature kept uniform across the four methods).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    frequencies_hz : array_like
        (n_freq,) excitation frequencies, Hz.
    n : int
        Unused (the signature is that of the discrete methods).
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s, the Rayleigh damping whose modal ratios damp each
        mode; ``None`` for the undamped beam.
    n_modes : int
        Number of modes summed.

    Returns
    -------
    ndarray
        (n_freq,) complex receptance ``w_tip / F_tip``, m/N.
    """
    lams, coefs, m_hat, k_hat = _raw_modes(beam, n_modes)
    tip = np.array([_evaluate(beam, l, a, beam.length) for l, a in zip(lams, coefs, strict=True)])
    wi = _omega(beam, lams)
    if rayleigh is None:
        c_hat = np.zeros_like(m_hat)
    else:
        alpha, beta = rayleigh
        zeta = alpha / (2 * wi) + beta * wi / 2
        c_hat = 2 * zeta * wi * m_hat
    w = TWO_PI * np.atleast_1d(np.asarray(frequencies_hz, float))[:, None]
    return np.sum(tip**2 / (k_hat - w**2 * m_hat + 1j * w * c_hat), axis=1)
