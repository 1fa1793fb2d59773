"""Closed-form optima of one absorber on an undamped host: the oracles of the optimiser.

The system is a host (mass ``m``, spring ``k``, no damper) carrying one absorber (mass
``m_a``, spring ``k_a``, damper ``c_a``), with a force ``F`` on the host. The design is
described by three dimensionless numbers:

- mass ratio ``mu = m_a / m``,
- tuning ratio ``f = omega_a / omega_host`` with ``omega_a = sqrt(k_a/m_a)`` and
  ``omega_host = sqrt(k/m)``,
- damping ratio ``zeta = c_a / (2 m_a omega_a)``, the absorber's OWN ratio (as
  [`absorber_opt.absorber.Absorber.damping_ratio`][]).

With ``g = omega / omega_host`` the dynamic amplification of the host is::

    |X k / F| = |f^2 - g^2 + 2i zeta f g|
                / |(1 - g^2)(f^2 - g^2) - mu f^2 g^2 + 2i zeta f g (1 - (1 + mu) g^2)|

Beware of the two damping conventions in the literature: Den Hartog's "c/c_c" uses
``c_c = 2 m_a omega_host`` and equals ``zeta * f`` here. So Den Hartog's classical
``(c/c_c)^2 = 3 mu / (8 (1 + mu)^3)`` is ``zeta^2 = 3 mu / (8 (1 + mu))`` in this module's
convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "ClosedFormDesign",
    "den_hartog",
    "nishihara_asami_hinf",
    "warburton_h2",
    "white_noise_index",
]


@dataclass(frozen=True)
class ClosedFormDesign:
    """A dimensionless absorber design and the value of its criterion.

    Attributes
    ----------
    mass_ratio : float
        ``m_a / m_host`` (-).
    tuning_ratio : float
        ``omega_a / omega_host`` (-).
    damping_ratio : float
        ``c_a / (2 m_a omega_a)``, the absorber's own damping ratio (-).
    optimum_value : float
        The criterion at this design; its meaning is stated by the function that made it
        (peak of ``|X k/F|`` for the H-infinity designs, the white-noise index of
        [`white_noise_index`][] for the H2 design).
    name : str
        Short name of the design rule.
    reference : str
        Where the formulas come from.
    """

    mass_ratio: float
    tuning_ratio: float
    damping_ratio: float
    optimum_value: float
    name: str
    reference: str


def _check_mass_ratio(mass_ratio: float) -> float:
    mu = float(mass_ratio)
    if not (math.isfinite(mu) and mu > 0):
        raise ValueError(f"mass_ratio must be finite and > 0, got {mass_ratio!r}")
    return mu


def den_hartog(mass_ratio: float) -> ClosedFormDesign:
    """Den Hartog's fixed-point design (a reference, not exactly H-infinity optimal).

    Tuning ``f = 1/(1 + mu)`` makes the two damping-independent fixed points of the
    amplification curve equally high, ``sqrt(1 + 2/mu)``; Brock's damping (the average
    of the two values that put a peak on either fixed point) is
    ``zeta = sqrt(3 mu / (8 (1 + mu)))`` in the absorber's own ratio (Den Hartog's
    ``c/c_c = sqrt(3 mu / (8 (1 + mu)^3))`` with ``c_c = 2 m_a omega_host``).

    ``optimum_value`` is the fixed-point height ``sqrt(1 + 2/mu)``. It is a lower bound
    of the peak amplification of EVERY design with this mass ratio (each curve passes
    through both fixed points, and for any tuning one of them is at least this high);
    the true peak of this design is slightly higher (0.76 % above it at mu = 0.5, and
    0.22 % above the exact optimum of [`nishihara_asami_hinf`][]).

    Parameters
    ----------
    mass_ratio : float
        ``mu = m_a / m_host`` (-), finite and > 0.

    Returns
    -------
    ClosedFormDesign
        Tuning ratio ``omega_a / omega_host`` (-), the absorber's own damping ratio (-) and,
        as ``optimum_value``, the fixed-point height of ``|X k/F|`` (-).

    Raises
    ------
    ValueError
        If ``mass_ratio`` is not finite and positive.
    """
    mu = _check_mass_ratio(mass_ratio)
    return ClosedFormDesign(
        mass_ratio=mu,
        tuning_ratio=1.0 / (1.0 + mu),
        damping_ratio=math.sqrt(3.0 * mu / (8.0 * (1.0 + mu))),
        optimum_value=math.sqrt(1.0 + 2.0 / mu),
        name="den_hartog",
        reference=(
            "Den Hartog, Mechanical Vibrations, 4th ed. (1956), sec. 3.3; "
            "Brock, J. Appl. Mech. 13 (1946) A-284"
        ),
    )


def nishihara_asami_hinf(mass_ratio: float) -> ClosedFormDesign:
    """The exact H-infinity optimum: the design minimising the peak of ``|X k/F|``.

    With ``t = sqrt(4 + 3 mu)`` (Nishihara & Asami 2002)::

        f    = 2/(1 + mu) sqrt(2 (16 + 23 mu + 9 mu^2 + 2 (2 + mu) t)
                               / (3 (64 + 80 mu + 27 mu^2)))
        zeta = 1/4 sqrt((8 + 9 mu - 4 t) / (1 + mu))
        peak = (16 + 9 mu + 4 t) / (3 sqrt(mu (2 + t)(2 + 3 t)))

    The peak formula was derived here (not copied): at the optimum the two peaks are
    equal, so ``peak^2 * D(g^2) - N(g^2)`` (``N``, ``D`` the squared moduli of numerator
    and denominator, quadratic and quartic in ``g^2``) is a constant times a perfect
    square; matching its coefficients gives ``peak^2`` as a rational function of ``t``,
    ``(3 t^2 + 4 t + 4)^2 / (9 mu (t + 2)(3 t + 2))``. The test checks all three against
    a brute-force minimax.

    ``optimum_value`` is that peak of ``|X k/F|`` over all frequencies.

    Parameters
    ----------
    mass_ratio : float
        ``mu = m_a / m_host`` (-), finite and > 0.

    Returns
    -------
    ClosedFormDesign
        Tuning ratio ``omega_a / omega_host`` (-), the absorber's own damping ratio (-) and,
        as ``optimum_value``, the minimal peak of ``|X k/F|`` (-).

    Raises
    ------
    ValueError
        If ``mass_ratio`` is not finite and positive.
    """
    mu = _check_mass_ratio(mass_ratio)
    t = math.sqrt(4.0 + 3.0 * mu)
    f = (2.0 / (1.0 + mu)) * math.sqrt(
        2.0
        * (16.0 + 23.0 * mu + 9.0 * mu**2 + 2.0 * (2.0 + mu) * t)
        / (3.0 * (64.0 + 80.0 * mu + 27.0 * mu**2))
    )
    zeta = 0.25 * math.sqrt((8.0 + 9.0 * mu - 4.0 * t) / (1.0 + mu))
    peak = (16.0 + 9.0 * mu + 4.0 * t) / (3.0 * math.sqrt(mu * (2.0 + t) * (2.0 + 3.0 * t)))
    return ClosedFormDesign(
        mass_ratio=mu,
        tuning_ratio=f,
        damping_ratio=zeta,
        optimum_value=peak,
        name="nishihara_asami_hinf",
        reference=(
            "Nishihara & Asami, Closed-form solutions to the exact optimizations of dynamic "
            "vibration absorbers, J. Vib. Acoust. 124 (2002) 576-582"
        ),
    )


def white_noise_index(mass_ratio: float, tuning_ratio: float, damping_ratio: float) -> float:
    """White-noise index ``J = integral_0^inf |X k/F|^2 d(omega/omega_host)`` of a design.

    Closed form (Lyapunov equation of the dimensionless state-space model, solved
    symbolically)::

        J = pi ((1 + mu)^2 f^4 - (2 + mu) f^2 + 4 (1 + mu) zeta^2 f^2 + 1) / (4 mu f zeta)

    Physical variance: for a force of two-sided spectral density ``S0`` (N^2 s/rad,
    over ``-inf < omega < inf``) the host displacement variance is
    ``sigma_x^2 = 2 J S0 omega_host / k^2`` (m^2); for a one-sided density ``G``
    (N^2/Hz) it is ``G omega_host J / (2 pi k^2)``.

    Parameters
    ----------
    mass_ratio : float
        ``mu = m_a / m_host`` (-), > 0.
    tuning_ratio : float
        ``f = omega_a / omega_host`` (-), > 0.
    damping_ratio : float
        ``zeta = c_a / (2 m_a omega_a)``, the absorber's own damping ratio (-), > 0.

    Returns
    -------
    float
        The white-noise index ``J`` (-).

    Raises
    ------
    ZeroDivisionError
        For a zero mass ratio, tuning ratio or damping ratio (an undamped absorber's mean
        square does not exist).
    """
    mu, f, z = float(mass_ratio), float(tuning_ratio), float(damping_ratio)
    num = (1 + mu) ** 2 * f**4 - (2 + mu) * f**2 + 4 * (1 + mu) * z**2 * f**2 + 1
    return math.pi * num / (4 * mu * f * z)


def warburton_h2(mass_ratio: float) -> ClosedFormDesign:
    """Warburton's optimum for a white-noise force on the host (mean-square displacement).

    ::

        f    = sqrt(1 + mu/2) / (1 + mu)
        zeta = sqrt(mu (1 + 3 mu/4) / (4 (1 + mu)(1 + mu/2)))
        J    = pi/2 sqrt((4 + 3 mu) / (mu (1 + mu)))

    ``optimum_value`` is ``J``, the white-noise index of [`white_noise_index`][]
    (``integral_0^inf |X k/F|^2 d(omega/omega_host)``); it follows from putting ``f`` and
    ``zeta`` into that closed form, where both partial derivatives vanish.

    Parameters
    ----------
    mass_ratio : float
        ``mu = m_a / m_host`` (-), finite and > 0.

    Returns
    -------
    ClosedFormDesign
        Tuning ratio ``omega_a / omega_host`` (-), the absorber's own damping ratio (-) and,
        as ``optimum_value``, the minimal white-noise index ``J`` (-).

    Raises
    ------
    ValueError
        If ``mass_ratio`` is not finite and positive.
    """
    mu = _check_mass_ratio(mass_ratio)
    f = math.sqrt(1.0 + mu / 2.0) / (1.0 + mu)
    zeta = math.sqrt(mu * (1.0 + 0.75 * mu) / (4.0 * (1.0 + mu) * (1.0 + mu / 2.0)))
    return ClosedFormDesign(
        mass_ratio=mu,
        tuning_ratio=f,
        damping_ratio=zeta,
        optimum_value=0.5 * math.pi * math.sqrt((4.0 + 3.0 * mu) / (mu * (1.0 + mu))),
        name="warburton_h2",
        reference=(
            "Warburton, Optimum absorber parameters for various combinations of response and "
            "excitation parameters, Earthq. Eng. Struct. Dyn. 10 (1982) 381-401; "
            "Asami, Nishihara & Baz, J. Vib. Acoust. 124 (2002) 284-295"
        ),
    )
