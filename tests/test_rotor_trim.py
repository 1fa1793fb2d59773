"""Trim (thesis sec. 4.1.5-4.1.6) against hand calculations from App. C.1 written here.

Oracles: momentum theory (actuator disc) and blade-element theory in dimensional form, the
energy balance of level flight, Glauert's limits, and the torque balance.
"""

import math

import numpy as np
import pytest

from absorber_opt.errors import InputError
from absorber_opt.excitation.model import load_helicopter
from absorber_opt.excitation.trim import collective_pitch, glauert_inflow, trim

# App. C.1, typed here independently of models/helicopter.toml
RHO, A_SLOPE, DELTA, W = 1.2, 5.5, 0.013, 45000.0
MR = dict(b=4, c=0.3, R=7.5, rpm=240.0)
TR = dict(b=2, c=0.2, R=1.5, rpm=1200.0)
D0 = 2.3


@pytest.fixture(scope="module")
def heli():
    return load_helicopter()


def test_model_file_holds_app_c1(heli):
    mr, tr = heli.main_rotor, heli.tail_rotor
    assert heli.atmosphere.density_kg_per_m3 == RHO and heli.weight_N == W
    assert heli.flat_plate_area_m2 == D0
    assert (mr.blades, mr.chord_m, mr.radius_m, mr.rpm) == (MR["b"], MR["c"], MR["R"], MR["rpm"])
    assert (tr.blades, tr.chord_m, tr.radius_m, tr.rpm) == (TR["b"], TR["c"], TR["R"], TR["rpm"])
    assert (tr.blade_mass_kg, tr.cg_from_hinge_m, mr.blade_mass_kg) == (4.0, 0.7, 74.0)
    assert (tr.lift_slope_per_rad, tr.profile_drag) == (A_SLOPE, DELTA)


def test_hover_trim_matches_momentum_and_blade_element_hand_calculation(heli):
    # main rotor: actuator disc induced power plus profile power of untwisted blades
    om = MR["rpm"] * 2 * math.pi / 60
    area = math.pi * MR["R"] ** 2
    v_i = math.sqrt(W / (2 * RHO * area))
    p_induced = W * v_i
    # each blade: int_0^R 1/2 rho (Omega r)^2 c delta (Omega r) dr = rho c delta Omega^3 R^4 / 8
    p_profile = MR["b"] * RHO * MR["c"] * DELTA * om**3 * MR["R"] ** 4 / 8
    q_main = (p_induced + p_profile) / om
    thrust_t = q_main / heli.tail_arm_m  # a torque over an arm is a force
    # tail rotor: momentum inflow, then blade-element thrust of b untwisted blades:
    # T = b int_0^R 1/2 rho a c (theta (Omega r)^2 - v_i Omega r) dr, solved for theta
    om_t = TR["rpm"] * 2 * math.pi / 60
    v_it = math.sqrt(thrust_t / (2 * RHO * math.pi * TR["R"] ** 2))
    k = TR["b"] * 0.5 * RHO * A_SLOPE * TR["c"]
    theta = (thrust_t / k + v_it * om_t * TR["R"] ** 2 / 2) / (om_t**2 * TR["R"] ** 3 / 3)

    t = trim(heli, 0.0)
    assert t.alpha_disc_rad == 0.0
    assert t.lambda_i_main * om * MR["R"] == pytest.approx(v_i, rel=1e-10)
    assert t.main_torque_Nm == pytest.approx(q_main, rel=1e-10)
    assert t.tail_thrust_N == pytest.approx(thrust_t, rel=1e-10)
    assert t.lambda_i_tail * om_t * TR["R"] == pytest.approx(v_it, rel=1e-10)
    assert t.collective_rad == pytest.approx(theta, rel=1e-10)
    # the sign correction matters: the printed eq. 4.1.6-5 gives a pitch far below this one
    assert t.collective_opposite_inflow_sign_rad < 0.1 * theta


@pytest.mark.parametrize("speed", [10.0, 25.0, 45.0])
def test_main_rotor_torque_obeys_the_energy_balance(heli, speed):
    # shaft power = induced + parasite (fuselage drag times speed) + profile power in forward
    # flight delta/8 (1 + 3 mu^2) (Bramwell; the H-force work included)
    t = trim(heli, speed)
    om = MR["rpm"] * 2 * math.pi / 60
    tip = om * MR["R"]
    mu = speed / tip
    s = MR["b"] * MR["c"] / (math.pi * MR["R"])
    area = math.pi * MR["R"] ** 2
    p = (
        W * t.lambda_i_main * tip
        + 0.5 * RHO * speed**3 * D0
        + RHO * s * area * tip**3 * DELTA * (1 + 3 * mu**2) / 8
    )
    assert t.main_power_W == pytest.approx(p, rel=1e-9)


def test_glauert_limits():
    ct = 0.006
    assert glauert_inflow(ct, 0.0) == pytest.approx(math.sqrt(ct / 2), rel=1e-12)
    # high speed: lambda_i -> C_T / (2 mu) (the thesis's mu > 0.05 formula)
    mu = 0.3
    assert glauert_inflow(ct, mu) == pytest.approx(ct / (2 * mu), rel=2e-3)
    for mu, muz in [(0.05, 0.0), (0.1, 0.01), (0.2, 0.004)]:
        lam = glauert_inflow(ct, mu, muz)
        assert 2 * lam * math.hypot(mu, lam + muz) == pytest.approx(ct, rel=1e-10)


def test_collective_increases_with_inflow():
    # more downflow through the disc lowers the angle of attack: more pitch for the same thrust
    lams = np.linspace(0.0, 0.1, 6)
    thetas = [collective_pitch(0.1, 0.1, lam, A_SLOPE) for lam in lams]
    assert np.all(np.diff(thetas) > 0)


def test_tail_thrust_balances_main_torque_at_every_speed(heli):
    for v in np.linspace(0.0, 45.0, 10):
        t = trim(heli, v)
        assert t.tail_thrust_N * heli.tail_arm_m == pytest.approx(t.main_torque_Nm, rel=1e-12)
        assert t.collective_rad > 0


def test_speed_out_of_range_refused(heli):
    for v in (-1.0, 45.5, math.nan):
        with pytest.raises(InputError, match="range"):
            trim(heli, v)
