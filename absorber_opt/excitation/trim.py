"""Trim in level flight: main-rotor disc
incidence, inflow and torque, then the tail-rotor thrust that balances that torque and the
tail-rotor collective pitch that gives it.

Non-dimensional groups follow Bramwell: coefficients are referred to the blade area,
``t_c = T / (rho s A (Omega R)^2)``, ``q_c = Q / (rho s A (Omega R)^2 R)``, with solidity s. The
inflow ratio lambda (Bramwell) is positive UP through the disc; the induced inflow
``lambda_i = v_i / (Omega R)`` is positive DOWN, so in hover ``lambda = -lambda_i``.

Two forms that appear in print are corrected here:

* the tail thrust is a torque over an arm, ``T_t = Q / l_t`` (``Q / (l_t R_t)`` would be a
  force per metre);
* the collective pitch ``theta = 3/(2(1 + 3 mu^2/2)) (4 t_c/a + lambda_it)``: blade-element
  theory gives ``t_c = (a/4)(2/3 theta (1 + 3 mu^2/2) + lambda)`` with ``lambda = -lambda_it``
  (the downward induced inflow), so the inflow RAISES the pitch; the form with
  ``- lambda_it`` is kept for comparison (``collective_opposite_inflow_sign_rad``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from absorber_opt.excitation.model import Helicopter, Rotor


def glauert_inflow(thrust_coefficient: float, mu: float, mu_z: float = 0.0) -> float:
    """Uniform induced inflow ratio lambda_i (positive down) from Glauert's formula.

    Solves ``lambda_i = C_T / (2 sqrt(mu^2 + (lambda_i + mu_z)^2))`` (made
    non-dimensional with ``C_T = T/(rho A (Omega R)^2) = s t_c``; ``mu`` the free stream along the
    disc, ``mu_z >= 0`` the free stream down through it). With ``mu = mu_z = 0`` it is the
    actuator disc of hover, ``sqrt(C_T/2)``.

    Parameters
    ----------
    thrust_coefficient : float
        C_T = T / (rho A (Omega R)^2) [-], on the disc area (not the blade area).
    mu : float
        Free stream along the disc over the tip speed [-].
    mu_z : float, optional
        Free stream down through the disc over the tip speed [-], >= 0.

    Returns
    -------
    float
        The induced inflow ratio lambda_i = v_i / (Omega R) [-], positive down; 0 for a
        thrust coefficient <= 0.
    """
    if thrust_coefficient <= 0.0:
        return 0.0

    def f(lam: float) -> float:
        return 2.0 * lam * math.hypot(mu, lam + mu_z) - thrust_coefficient

    hi = math.sqrt(thrust_coefficient / 2.0) + 1e-12  # the hover value bounds the solution
    return brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-13)


def collective_pitch(tc: float, mu: float, lambda_i: float, lift_slope: float) -> float:
    """Collective pitch (rad) of an untwisted rotor without cyclic giving ``t_c``.

    ``theta_0 = 3/2 / (1 + 3 mu^2/2) * (4 t_c / a + lambda_i)`` (Bramwell's blade-element thrust
    with uniform inflow, the inflow term with its blade-element sign).

    Parameters
    ----------
    tc : float
        Blade-area thrust coefficient t_c = T / (rho s A (Omega R)^2) [-].
    mu : float
        Advance ratio V / (Omega R) [-].
    lambda_i : float
        Induced inflow ratio [-], positive down through the disc.
    lift_slope : float
        Blade section lift-curve slope a [1/rad].

    Returns
    -------
    float
        The collective pitch theta_0 [rad].
    """
    return 1.5 / (1.0 + 1.5 * mu**2) * (4.0 * tc / lift_slope + lambda_i)


def thrust_coefficient(thrust_N: float, rotor: Rotor, density_kg_per_m3: float) -> float:
    """t_c = T / (rho s A (Omega R)^2), Bramwell's blade-area thrust coefficient.

    Parameters
    ----------
    thrust_N : float
        Rotor thrust T [N].
    rotor : Rotor
        The rotor (solidity s, disc area A, tip speed Omega R).
    density_kg_per_m3 : float
        Air density rho [kg/m^3].

    Returns
    -------
    float
        The thrust coefficient t_c [-].
    """
    return thrust_N / (
        density_kg_per_m3 * rotor.solidity * rotor.disc_area_m2 * rotor.tip_speed_m_s**2
    )


def torque_scale_Nm(rotor: Rotor, density_kg_per_m3: float) -> float:
    """rho s A (Omega R)^2 R, N m: q_c times this is the torque.

    Parameters
    ----------
    rotor : Rotor
        The rotor (solidity s, disc area A, tip speed Omega R, radius R).
    density_kg_per_m3 : float
        Air density rho [kg/m^3].

    Returns
    -------
    float
        The torque scale [N m].
    """
    return (
        density_kg_per_m3
        * rotor.solidity
        * rotor.disc_area_m2
        * rotor.tip_speed_m_s**2
        * rotor.radius_m
    )


@dataclass(frozen=True)
class TrimPoint:
    """Trim state at one forward speed in level flight.

    Coefficients are Bramwell's, referred to the blade area (``rho s A (Omega R)^2``, times
    ``R`` for torques).

    Attributes
    ----------
    speed_m_s : float
        Forward speed [m/s].
    mu_main : float
        Main-rotor advance ratio V / (Omega R) [-].
    alpha_disc_rad : float
        Bramwell's main-rotor disc incidence [rad], negative when the disc tilts forward.
    tc_main : float
        Main-rotor blade-area thrust coefficient t_c [-] (thrust = weight).
    hc_main : float
        Main-rotor profile H-force coefficient h_c [-], first approximation ``mu delta / 4``.
    lambda_i_main : float
        Main-rotor induced inflow ratio v_i / (Omega R) [-], positive down.
    lambda_main : float
        Main-rotor inflow ratio through the disc [-], positive up.
    qc_main : float
        Main-rotor blade-area torque coefficient q_c [-].
    main_torque_Nm : float
        Main-rotor shaft torque [N m].
    main_power_W : float
        Main-rotor shaft power, torque times Omega [W].
    tail_thrust_N : float
        Tail-rotor thrust that balances the main-rotor torque over the tail arm [N].
    mu_tail : float
        Tail-rotor advance ratio V / (Omega R) [-].
    tc_tail : float
        Tail-rotor blade-area thrust coefficient t_c [-].
    lambda_i_tail : float
        Tail-rotor induced inflow ratio [-], positive down through its disc.
    collective_rad : float
        Tail-rotor collective pitch that gives ``tail_thrust_N`` [rad].
    collective_opposite_inflow_sign_rad : float
        The same with the inflow term's sign reversed, the printed form kept for comparison
        [rad].
    """

    speed_m_s: float
    mu_main: float
    alpha_disc_rad: float
    tc_main: float
    hc_main: float
    lambda_i_main: float
    lambda_main: float
    qc_main: float
    main_torque_Nm: float
    main_power_W: float
    tail_thrust_N: float
    mu_tail: float
    tc_tail: float
    lambda_i_tail: float
    collective_rad: float
    collective_opposite_inflow_sign_rad: float

    @property
    def collective_deg(self) -> float:
        return math.degrees(self.collective_rad)


def trim(heli: Helicopter, speed_m_s: float) -> TrimPoint:
    """Trim the helicopter in level flight at ``speed_m_s`` (momentum inflow, disc trim, torque
    balance).

    The speed is checked against the model's range (``InputError`` outside 0..max_speed_m_s).

    Parameters
    ----------
    heli : Helicopter
        The helicopter (atmosphere, rotors, weight, flat-plate area, tail arm).
    speed_m_s : float
        Forward speed in level flight [m/s].

    Returns
    -------
    TrimPoint
        The main rotor's disc incidence, inflow, torque [N m] and power [W], and the tail
        rotor's thrust [N], inflow and collective pitch [rad] that balance that torque.

    Raises
    ------
    InputError
        If the speed is outside 0 to ``heli.max_speed_m_s``.
    """
    v = heli.check_speed(speed_m_s)
    rho = heli.atmosphere.density_kg_per_m3
    mr, tr = heli.main_rotor, heli.tail_rotor

    # main rotor, disc axes: small incidence, so t_cD = w_c
    mu = v / mr.tip_speed_m_s
    tc = thrust_coefficient(heli.weight_N, mr, rho)
    d_o = heli.flat_plate_area_m2 / (mr.solidity * mr.disc_area_m2)
    hc = 0.25 * mu * mr.profile_drag  # profile H-force, first approximation
    alpha = -(0.5 * mu**2 * d_o + hc) / tc
    # Glauert with the disc-normal free stream -mu alpha (down through a forward-tilted disc)
    lam_i = glauert_inflow(mr.solidity * tc, mu, max(-mu * alpha, 0.0))
    lam = mu * alpha - lam_i  # inflow ratio through the disc
    qc = mr.profile_drag * (1.0 + 3.0 * mu**2) / 8.0 - lam * tc - mu * hc  # torque coefficient
    torque = qc * torque_scale_Nm(mr, rho)

    # tail rotor: edgewise in the free stream, thrust balancing the main-rotor torque
    thrust_t = torque / heli.tail_arm_m  # torque over the tail arm
    mu_t = v / tr.tip_speed_m_s
    tc_t = thrust_coefficient(thrust_t, tr, rho)
    lam_it = glauert_inflow(tr.solidity * tc_t, mu_t)
    theta = collective_pitch(tc_t, mu_t, lam_it, tr.lift_slope_per_rad)
    theta_opposite = 1.5 / (1.0 + 1.5 * mu_t**2) * (4.0 * tc_t / tr.lift_slope_per_rad - lam_it)
    return TrimPoint(
        speed_m_s=v,
        mu_main=mu,
        alpha_disc_rad=alpha,
        tc_main=tc,
        hc_main=hc,
        lambda_i_main=lam_i,
        lambda_main=lam,
        qc_main=qc,
        main_torque_Nm=torque,
        main_power_W=torque * mr.omega_rad_s,
        tail_thrust_N=thrust_t,
        mu_tail=mu_t,
        tc_tail=tc_t,
        lambda_i_tail=lam_it,
        collective_rad=theta,
        collective_opposite_inflow_sign_rad=theta_opposite,
    )
