"""Rayleigh damping ``C = alpha M + beta K``: the coefficients from modal damping ratios
and back.

Core of the toolkit: model files ([`absorber_opt.structures`][]), their plausibility
checks ([`absorber_opt.io.limits`][]) and the identification from measurements
([`absorber_opt.analysis.identification`][], which re-exports both functions) share it.
Frequencies are in Hz at the interfaces and in rad/s inside.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

TWO_PI = 2.0 * np.pi


def rayleigh_fit(
    frequencies_hz: Sequence[float], damping_ratios: Sequence[float]
) -> tuple[float, float]:
    """Rayleigh coefficients ``C = alpha M + beta K`` from modal damping ratios.

    Least-squares solution of ``2 zeta_i omega_i = alpha + beta omega_i^2``,
    ``2 zeta_i omega_i = alpha + beta omega_i^2`` (``omega_i`` in rad/s), one row per
    mode. With two modes the fit is exact: a model with these coefficients has exactly
    the damping ratios ``zeta_i`` at the frequencies given.

    Parameters
    ----------
    frequencies_hz
        (n,) undamped natural frequencies, Hz, n >= 2, distinct
    damping_ratios
        (n,) modal damping ratios, -

    Returns
    -------
    alpha
        1/s (mass-proportional coefficient)
    beta
        s (stiffness-proportional coefficient)
    """
    f = np.asarray(frequencies_hz, dtype=float)
    zeta = np.asarray(damping_ratios, dtype=float)
    if f.ndim != 1 or f.shape != zeta.shape or f.size < 2:
        raise ValueError("need at least two frequencies and as many damping ratios")
    omega = TWO_PI * f
    Q = np.column_stack([np.ones_like(omega), omega**2])
    R = 2.0 * zeta * omega
    (alpha, beta), *_ = np.linalg.lstsq(Q, R, rcond=None)
    return float(alpha), float(beta)


def rayleigh_damping_ratios(
    alpha: float, beta: float, frequencies_hz: Sequence[float]
) -> np.ndarray:
    """Modal damping ratios ``zeta = (alpha / omega + beta omega) / 2`` of Rayleigh damping.

    The inverse of [`rayleigh_fit`][] (``omega`` in rad/s).

    Parameters
    ----------
    alpha : float
        Mass-proportional coefficient, 1/s.
    beta : float
        Stiffness-proportional coefficient, s.
    frequencies_hz : sequence of float
        (n,) undamped natural frequencies, Hz (not rad/s), nonzero.

    Returns
    -------
    numpy.ndarray
        (n,) modal damping ratios, -.
    """
    omega = TWO_PI * np.asarray(frequencies_hz, dtype=float)
    return 0.5 * (alpha / omega + beta * omega)
