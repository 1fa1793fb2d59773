"""Tail-rotor hub loads from Newton's law for each blade, and
the excitation they give the absorber design.

Frames. The non-rotating hub frame has x along the free stream (downstream, i.e. rearward:
X), z along the rotor shaft in the thrust direction (the lateral force on the tail
boom: the Z-force) and y = z x x. A blade at azimuth psi (from downstream, in the sense
of rotation) has the in-plane unit vectors ``u = (cos psi, sin psi, 0)`` (radial) and
``w = (-sin psi, cos psi, 0)`` (direction of motion); flapping beta tilts its span to
``e_s = cos beta u + sin beta z``, and the flap normal is ``e_n = -sin beta u + cos beta z``.

Per blade, Newton's law ``f + R = m a_cg`` gives the force the blade puts on the hub,
``-R = f - m a_cg``, with

* ``f`` the blade-element forces integrated along the span by quadrature: the lift-like force
  ``dT`` along ``e_n`` and the in-plane drag-like force
  ``dD = 1/2 rho c (delta U_T^2 - a (theta U_P U_T + U_P^2)) dr`` (the in-plane force per unit
  span: profile drag minus the forward tilt of the lift) against ``w``;
* ``a_cg`` the exact acceleration of the centre of gravity at ``rho u + r_cg sin beta z``,
  ``rho = e + r_cg cos beta``:
  ``(rho'' - rho Omega^2) u + 2 rho' Omega w + r_cg (cos beta beta'' - sin beta beta'^2) z``
  (time derivatives).

The blades are summed at their azimuths ``psi + 2 pi k / b``. Gravity is left out (a constant
that does not excite the boom). The shaft torque is the moment of the drag-like forces about
the shaft plus the rate of change of the blades' angular momentum about it (Coriolis).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.excitation.excitation import Excitation
from absorber_opt.excitation.flapping import (
    N_COLLOCATION,
    FlappingCoefficients,
    FlappingSolution,
    _gauss,
    closed_form_flapping,
    periodic_flapping,
)
from absorber_opt.excitation.model import Blade, Helicopter, Rotor
from absorber_opt.excitation.trim import TrimPoint, trim


@dataclass(frozen=True)
class HubLoads:
    """Hub loads over one revolution, in the non-rotating hub frame.

    Attributes
    ----------
    psi : numpy.ndarray
        Rotor azimuths, blade 0's azimuth ``2 pi j / n`` [rad], shape ``(n,)``.
    force_N : numpy.ndarray
        Force of all blades on the hub [N], shape ``(n, 3)``: column 0 the H-force
        (downstream), 1 the side force, 2 the Z-force (thrust direction).
    torque_Nm : numpy.ndarray
        Shaft torque [N m], shape ``(n,)``.
    blade_force_N : tuple of numpy.ndarray
        Blade k's force on the hub as a function of its OWN azimuth [N], one array of shape
        ``(n, 3)`` per blade, columns as in ``force_N``.
    flapping : tuple of FlappingSolution
        Blade k's periodic flapping versus its own azimuth, one per blade.
    """

    psi: np.ndarray
    force_N: np.ndarray
    torque_Nm: np.ndarray
    blade_force_N: tuple[np.ndarray, ...]
    flapping: tuple[FlappingSolution, ...]

    @property
    def z_force_N(self) -> np.ndarray:
        return self.force_N[:, 2]

    @property
    def h_force_N(self) -> np.ndarray:
        return self.force_N[:, 0]

    def harmonics(self, component: int = 2, n_max: int = 12) -> np.ndarray:
        """Amplitudes of the harmonics of a force component: mean, then sqrt(a^2 + b^2).

        Parameters
        ----------
        component : int, optional
            Column of ``force_N``: 0 the H-force (downstream), 1 the side force, 2 the
            Z-force (thrust direction, the default).
        n_max : int, optional
            Highest harmonic [per rev] returned.

        Returns
        -------
        numpy.ndarray
            |mean| and the amplitudes of harmonics 1 to n_max [N], shape ``(n_max + 1,)``;
            entry n is the n/rev harmonic.
        """
        return amplitude_spectrum(self.force_N[:, component], n_max)

    def z_harmonics(self, n_max: int = 12) -> np.ndarray:
        """Amplitudes of the Z-force harmonics (per rev), the force on the tail boom.

        Parameters
        ----------
        n_max : int, optional
            Highest harmonic [per rev] returned.

        Returns
        -------
        numpy.ndarray
            |mean| and the amplitudes of harmonics 1 to n_max [N], shape ``(n_max + 1,)``.
        """
        return self.harmonics(2, n_max)


def amplitude_spectrum(values: np.ndarray, n_max: int) -> np.ndarray:
    """|mean| and the amplitudes of harmonics 1 to n_max of one period sampled uniformly.

    Parameters
    ----------
    values : numpy.ndarray
        Samples of one period at equispaced azimuths from 0, shape ``(n,)``; any unit.
    n_max : int
        Highest harmonic returned; must be below ``n / 2`` to be resolved.

    Returns
    -------
    numpy.ndarray
        |mean|, then sqrt(a_k^2 + b_k^2) of harmonic k = 1 to n_max, in the unit of
        ``values``, shape ``(n_max + 1,)``.
    """
    n = len(values)
    c = np.fft.rfft(values) / n
    amp = 2.0 * np.abs(c[: n_max + 1])
    amp[0] = abs(c[0].real)
    return amp


def normalised_spectrum(amplitudes: np.ndarray) -> np.ndarray:
    """Harmonic amplitudes from 1/rev on, divided by the largest of them.

    Parameters
    ----------
    amplitudes : numpy.ndarray
        Amplitudes of harmonics 0 to n (as from [`amplitude_spectrum`][]), shape ``(n + 1,)``.

    Returns
    -------
    numpy.ndarray
        The same shape, entry 0 (the mean) set to 0 and the rest over their maximum [-];
        unscaled if all are 0.
    """
    out = np.array(amplitudes, dtype=float)
    out[0] = 0.0
    peak = out[1:].max()
    return out / peak if peak > 0 else out


def _blade_loads(
    rotor: Rotor,
    blade: Blade,
    density: float,
    theta_rad: float,
    mu: float,
    lambda_i: float,
    n_points: int,
) -> tuple[np.ndarray, np.ndarray, FlappingSolution]:
    """One blade's force on the hub (n, 3) and shaft torque (n,) versus its own azimuth."""
    omega, big_r, e = rotor.omega_rad_s, rotor.radius_m, rotor.hinge_offset_m
    x_e = e / big_r
    m, r_g, i_b = blade.mass_kg, blade.cg_from_hinge_m, blade.flap_inertia_kgm2
    theta = theta_rad + blade.pitch_offset_rad
    gamma = rotor.lock_number(density, i_b)
    sol = periodic_flapping(theta, mu, lambda_i, gamma, x_e, m * r_g * e / i_b, n_points)
    psi, beta, db, ddb = sol.psi, sol.beta, sol.dbeta, sol.ddbeta

    # blade-element forces per unit x, integrated over the span
    x, w = _gauss(x_e)
    ut = x[None, :] + mu * np.sin(psi)[:, None]
    up = -lambda_i - (x[None, :] - x_e) * db[:, None] - mu * (beta * np.cos(psi))[:, None]
    a, delta = rotor.lift_slope_per_rad, rotor.profile_drag
    q = 0.5 * density * rotor.chord_m * rotor.tip_speed_m_s**2 * big_r
    d_t = q * a * (theta * ut**2 + up * ut)
    d_d = q * (delta * ut**2 - a * (theta * up * ut + up**2))
    thrust, drag = d_t @ w, d_d @ w
    r_inplane = e + (x * big_r - e)[None, :] * np.cos(beta)[:, None]
    drag_moment = (d_d * r_inplane) @ w

    sb, cb, sp, cp = np.sin(beta), np.cos(beta), np.sin(psi), np.cos(psi)
    # aerodynamic force: thrust along e_n, drag against w
    f_aero = np.stack(
        [-sb * cp * thrust + sp * drag, -sb * sp * thrust - cp * drag, cb * thrust], 1
    )
    # exact acceleration of the centre of gravity (time derivatives from psi-derivatives)
    rho = e + r_g * cb
    rho_dot = -r_g * sb * omega * db
    rho_ddot = -r_g * omega**2 * (cb * db**2 + sb * ddb)
    radial = rho_ddot - rho * omega**2
    tangential = 2.0 * rho_dot * omega
    acc = np.stack(
        [
            radial * cp - tangential * sp,
            radial * sp + tangential * cp,
            r_g * omega**2 * (cb * ddb - sb * db**2),
        ],
        1,
    )
    force = f_aero - m * acc
    # angular momentum about the shaft Omega J(beta), J = m e^2 + 2 e m r_g cos b + I_b cos^2 b
    dj = -2.0 * e * m * r_g * sb - 2.0 * i_b * cb * sb
    torque = drag_moment + omega**2 * dj * db
    return force, torque, sol


def _shift(values: np.ndarray, fraction: float) -> np.ndarray:
    """Samples of f(psi + 2 pi fraction) from samples of f(psi) over one period (axis 0)."""
    n = values.shape[0]
    steps = fraction * n
    if abs(steps - round(steps)) < 1e-9:
        return np.roll(values, -int(round(steps)), axis=0)
    k = np.fft.fftfreq(n, d=1.0 / n)
    phase = np.exp(2j * np.pi * k * fraction)
    if values.ndim > 1:
        phase = phase[:, None]
    return np.real(np.fft.ifft(np.fft.fft(values, axis=0) * phase, axis=0))


def hub_loads(
    rotor: Rotor,
    density_kg_per_m3: float,
    theta_rad: float,
    mu: float,
    lambda_i: float,
    blades: Sequence[Blade] | None = None,
    n_points: int = N_COLLOCATION,
) -> HubLoads:
    """Hub forces and torque of ``rotor`` over one revolution.

    Parameters
    ----------
    rotor : Rotor
        The rotor (its ``blades`` count sets the azimuth spacing).
    density_kg_per_m3 : float
        Air density [kg/m^3].
    theta_rad : float
        Collective pitch [rad].
    mu : float
        Advance ratio V / (Omega R) [-], free stream in the disc plane.
    lambda_i : float
        Uniform induced inflow ratio [-], positive down through the disc.
    blades : sequence of Blade, optional
        The blades, one per blade of the rotor (default ``rotor.identical_blades()``); they
        may differ.
    n_points : int, optional
        Azimuth samples per revolution.

    Returns
    -------
    HubLoads
        Hub force [N], shape ``(n_points, 3)``, and shaft torque [N m], shape ``(n_points,)``,
        at blade 0's azimuths ``psi = 2 pi j / n_points`` [rad], with each blade's force and
        flapping.

    Raises
    ------
    ValueError
        If the number of ``blades`` differs from ``rotor.blades``.
    """
    blades = tuple(blades) if blades is not None else rotor.identical_blades()
    b = rotor.blades
    if len(blades) != b:
        raise ValueError(f"{len(blades)} blades given for a {b}-bladed rotor")
    force = np.zeros((n_points, 3))
    torque = np.zeros(n_points)
    per_force, per_flap = [], []
    for k, blade in enumerate(blades):
        f_k, q_k, sol = _blade_loads(
            rotor, blade, density_kg_per_m3, theta_rad, mu, lambda_i, n_points
        )
        force += _shift(f_k, k / b)
        torque += _shift(q_k, k / b)
        per_force.append(f_k)
        per_flap.append(sol)
    psi = 2.0 * np.pi * np.arange(n_points) / n_points
    return HubLoads(psi, force, torque, tuple(per_force), tuple(per_flap))


@dataclass(frozen=True)
class RotorPoint:
    """Trim, tail-rotor flapping and hub loads at one forward speed.

    Attributes
    ----------
    trim : TrimPoint
        The level-flight trim at this speed (speed [m/s], collective [rad], torques [N m]).
    loads : HubLoads
        The tail rotor's hub forces [N] and shaft torque [N m] over one revolution.
    flapping_closed_form : FlappingCoefficients
        Blade 0's coning and first-harmonic flapping from Bramwell's closed form [rad].
    flapping : FlappingCoefficients
        The same from the first harmonics of blade 0's periodic solution [rad].
    """

    trim: TrimPoint
    loads: HubLoads
    flapping_closed_form: FlappingCoefficients
    flapping: FlappingCoefficients

    @property
    def speed_m_s(self) -> float:
        return self.trim.speed_m_s

    def as_dict(self, n_harmonics: int = 12) -> dict:
        """Plain numbers (SI; angles in degrees) for JSON output.

        Parameters
        ----------
        n_harmonics : int, optional
            Highest Z-force harmonic [per rev] listed.

        Returns
        -------
        dict
            Speed [m/s], collective [deg], tail thrust [N], main and tail torques [N m], mean
            H- and Z-forces [N], blade 0's flapping and its closed form [deg], and the Z-force
            harmonic amplitudes 0 to ``n_harmonics`` [N].
        """
        t = self.trim
        return {
            "speed_m_s": t.speed_m_s,
            "collective_deg": math.degrees(t.collective_rad),
            "tail_thrust_N": t.tail_thrust_N,
            "main_torque_Nm": t.main_torque_Nm,
            "tail_torque_Nm": float(np.mean(self.loads.torque_Nm)),
            "h_force_mean_N": float(np.mean(self.loads.h_force_N)),
            "z_force_mean_N": float(np.mean(self.loads.z_force_N)),
            "flapping_deg": self.flapping.degrees(),
            "flapping_closed_form_deg": self.flapping_closed_form.degrees(),
            "z_force_harmonics_N": [float(a) for a in self.loads.z_harmonics(n_harmonics)],
        }


def operating_point(
    heli: Helicopter, speed_m_s: float, blades: Sequence[Blade] | None = None
) -> RotorPoint:
    """Trim at ``speed_m_s`` and the tail rotor's flapping and hub loads there.

    Parameters
    ----------
    heli : Helicopter
        The helicopter (atmosphere, both rotors, weight, drag area, tail arm).
    speed_m_s : float
        Forward speed in level flight [m/s], within 0 to ``heli.max_speed_m_s``.
    blades : sequence of Blade, optional
        The tail rotor's blades (default: identical nominal blades).

    Returns
    -------
    RotorPoint
        The trim, the tail-rotor hub loads, and blade 0's first-harmonic flapping from the
        periodic solution and from Bramwell's closed form [rad].

    Raises
    ------
    InputError
        If the speed is outside the model's range.
    """
    t = trim(heli, speed_m_s)
    tr, rho = heli.tail_rotor, heli.atmosphere.density_kg_per_m3
    loads = hub_loads(tr, rho, t.collective_rad, t.mu_tail, t.lambda_i_tail, blades)
    cf = closed_form_flapping(t.collective_rad, t.mu_tail, t.lambda_i_tail, tr.lock_number(rho))
    return RotorPoint(t, loads, cf, loads.flapping[0].first_harmonics())


def excitation(
    rotor: Rotor,
    orders: Sequence[int] | None = None,
    amplitudes_N: Sequence[float] | None = None,
    loads: HubLoads | None = None,
    label: str = "",
) -> Excitation:
    """The Z-force model ``Z = Z0 + Z1 sin psi + Zb sin b psi``, for the design.

    Frequencies come from the rotor: order n is at ``n rpm / 60`` Hz (e.g. 1200 rpm, b = 2
    -> 20 and 40 Hz). Amplitudes: ``amplitudes_N`` if given; else the harmonics of
    ``loads.z_force_N`` if ``loads`` is given (identical blades give no 1/rev; dissimilar blades
    do); else unit amplitudes.

    Parameters
    ----------
    rotor : Rotor
        The rotor whose speed sets the frequencies.
    orders : sequence of int, optional
        Rotor orders [per rev], each >= 1; default ``(1, rotor.blades)``.
    amplitudes_N : sequence of float, optional
        Amplitude of each order [N], one per entry of ``orders``.
    loads : HubLoads, optional
        Hub loads whose Z-force harmonics give the amplitudes when ``amplitudes_N`` is not
        given.
    label : str, optional
        Name of the excitation; default ``"<rotor name> Z-force"``.

    Returns
    -------
    Excitation
        One harmonic per order: frequency [Hz] and amplitude [N].

    Raises
    ------
    ValueError
        If an order is below 1.
    """
    orders = tuple(int(n) for n in (orders if orders is not None else (1, rotor.blades)))
    if any(n < 1 for n in orders):
        raise ValueError(f"orders must be >= 1, got {orders}")
    if amplitudes_N is None and loads is not None:
        spec = loads.z_harmonics(max(orders))
        amplitudes_N = [float(spec[n]) for n in orders]
    amps = list(amplitudes_N) if amplitudes_N is not None else None
    return Excitation.from_orders(rotor.rpm, list(orders), amps, label or f"{rotor.name} Z-force")


DEFAULT_SPEEDS_M_S = (0.0, 15.0, 30.0, 45.0)  # hover to fast forward flight, m/s


def rotor_report(
    heli: Helicopter,
    speeds_m_s: Sequence[float] = DEFAULT_SPEEDS_M_S,
    n_harmonics: int = 12,
    show_progress: bool = False,
) -> dict:
    """Trim and tail-rotor loads at each speed as plain numbers (the ``rotor`` command's JSON).

    Speeds outside the model's range raise [`InputError`][]. Each
    speed is solved on its own, so the cost is linear in the number of speeds;
    ``show_progress`` draws a bar on a terminal ([`absorber_opt.progress.progress`][]).

    Parameters
    ----------
    heli : Helicopter
        The helicopter model.
    speeds_m_s : sequence of float, optional
        Forward speeds [m/s]; default hover, 15, 30 and 45 m/s.
    n_harmonics : int, optional
        Highest Z-force harmonic [per rev] listed per speed.
    show_progress : bool, optional
        Draw a progress bar over the speeds.

    Returns
    -------
    dict
        The model's name, tail arm [m], tail-rotor blade count, rpm [rev/min], 1/rev
        frequency [Hz] and Lock number [-], and under ``"points"`` one
        [`RotorPoint.as_dict`][absorber_opt.excitation.hub_loads.RotorPoint.as_dict] per speed.
    """
    from absorber_opt.progress import progress

    for v in speeds_m_s:
        heli.check_speed(v)
    tr = heli.tail_rotor
    rho = heli.atmosphere.density_kg_per_m3
    return {
        "model": heli.name,
        "tail_arm_m": heli.tail_arm_m,
        "blades": tr.blades,
        "rpm": tr.rpm,
        "frequency_1rev_hz": tr.frequency_hz,
        "lock_number": tr.lock_number(rho),
        "z_force": "along the tail-rotor shaft, positive in the thrust direction",
        "points": [
            operating_point(heli, v).as_dict(n_harmonics)
            for v in progress(speeds_m_s, "speeds", enabled=show_progress)
        ],
    }
