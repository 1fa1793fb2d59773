"""Hub loads (thesis sec. 4.1.3-4.1.4) from Newton's law per blade, summed over the blades.

Oracles: the cancellation of non-multiples of b/rev for identical blades (Bramwell p. 347),
hover closed forms (momentum + blade element), the energy balance of an edgewise rotor, the
centrifugal force of a mass imbalance, and the eq. 4.1.8-1 frequencies from rpm and b.
"""

import dataclasses
import math

import numpy as np
import pytest

from absorber_opt.excitation.hub_loads import (
    excitation,
    hub_loads,
    normalised_spectrum,
    operating_point,
)
from absorber_opt.excitation.model import dissimilar_blades, load_helicopter
from absorber_opt.excitation.trim import trim

RHO = 1.2


@pytest.fixture(scope="module")
def heli():
    return load_helicopter()


def _multiples_only(spectrum, b, scale):
    others = [a for n, a in enumerate(spectrum) if n % b]
    return max(others) < 1e-10 * scale


@pytest.mark.parametrize("b", [2, 3, 5, 7])  # 7: azimuths off the sample grid
@pytest.mark.parametrize("offset", [0.0, 0.08])
def test_identical_blades_pass_only_multiples_of_b(heli, b, offset):
    rotor = dataclasses.replace(heli.tail_rotor, blades=b, hinge_offset_m=offset)
    loads = hub_loads(rotor, RHO, math.radians(8.0), 0.2, 0.02)
    scale = np.abs(loads.force_N).max()
    for comp in range(3):
        spec = loads.harmonics(comp, 12)
        assert _multiples_only(spec, b, scale)
        # the b/rev itself survives, far above the cancelled orders' round-off
        assert spec[b] > 1e3 * max(a for n, a in enumerate(spec) if n % b)
    q = np.abs(np.fft.rfft(loads.torque_Nm))[:13]
    assert _multiples_only(q, b, q.max())


def test_single_blade_does_carry_every_harmonic(heli):
    loads = hub_loads(heli.tail_rotor, RHO, math.radians(8.0), 0.2, 0.02)
    from absorber_opt.excitation.hub_loads import amplitude_spectrum

    one = amplitude_spectrum(loads.blade_force_N[0][:, 2], 4)
    assert one[1] > 0.01 * one[0]  # the 1/rev that the second blade cancels


def test_hover_z_force_is_constant_and_equals_blade_element_thrust(heli):
    t = trim(heli, 0.0)
    tr = heli.tail_rotor
    loads = hub_loads(tr, RHO, t.collective_rad, 0.0, t.lambda_i_tail)
    z = loads.z_force_N
    assert np.ptp(z) < 1e-9 * z.mean()
    # b blades: T = b int_0^R 1/2 rho a c (theta (Omega r)^2 - v_i Omega r) dr, tilted by the
    # coning beta0 = gamma/8 (theta - 4/3 lambda_i) (uniform inflow, no cyclic)
    om, big_r = tr.omega_rad_s, tr.radius_m
    v_i = t.lambda_i_tail * om * big_r
    thrust = (
        tr.blades
        * 0.5
        * RHO
        * 5.5
        * 0.2
        * (t.collective_rad * om**2 * big_r**3 / 3 - v_i * om * big_r**2 / 2)
    )
    beta0 = loads.flapping[0].beta.mean()
    assert z.mean() == pytest.approx(thrust * math.cos(beta0), rel=1e-10)
    assert thrust == pytest.approx(t.tail_thrust_N, rel=1e-10)
    # hover torque: profile + induced, each element's arm shortened by cos(beta0); the same
    # integrals in closed form (no Coriolis term in steady coning), so to round-off
    q = (tr.blades * RHO * 0.2 * 0.013 * om**2 * big_r**4 / 8 + thrust * v_i / om) * math.cos(beta0)
    assert loads.torque_Nm.mean() == pytest.approx(q, rel=1e-10)
    assert np.abs(loads.h_force_N).max() < 1e-9 * z.mean()


@pytest.mark.parametrize("speed", [15.0, 30.0, 45.0])
def test_energy_balance_of_the_edgewise_tail_rotor(heli, speed):
    # shaft power + power of the hub pushing the rotor against its H-force = induced power
    # T v_i + profile power (rho s A (Omega R)^3 delta (1 + 3 mu^2)/8, the mean over the disc of
    # 1/2 rho c delta U_T^3). Small-angle model: agreement to O(beta^2) ~ 1e-3.
    p = operating_point(heli, speed)
    tr, t = heli.tail_rotor, p.trim
    tip = tr.tip_speed_m_s
    shaft = p.loads.torque_Nm.mean() * tr.omega_rad_s
    h_work = p.loads.h_force_N.mean() * speed
    profile = RHO * tr.solidity * tr.disc_area_m2 * tip**3 * 0.013 * (1 + 3 * t.mu_tail**2) / 8
    induced = p.loads.z_force_N.mean() * t.lambda_i_tail * tip
    assert shaft + h_work == pytest.approx(induced + profile, rel=3e-3)
    assert p.loads.h_force_N.mean() > 0  # the H-force is a drag on the rotor


def test_mean_thrust_is_the_trim_thrust(heli):
    for speed in (15.0, 30.0, 45.0):
        p = operating_point(heli, speed)
        beta = p.loads.flapping[0].beta
        # the blade-element thrust matches t_c to O(mu^2 beta_2); its shaft component carries
        # cos(beta) ~ 1 - beta^2/2
        ratio = p.loads.z_force_N.mean() / p.trim.tail_thrust_N
        assert abs(ratio - 1) <= np.mean(beta**2)


def test_mass_imbalance_gives_the_centrifugal_1_per_rev_in_hover(heli):
    tr = heli.tail_rotor
    t = trim(heli, 0.0)
    f = 0.05
    loads = hub_loads(
        tr, RHO, t.collective_rad, 0.0, t.lambda_i_tail, dissimilar_blades(tr, 0, 1 + f)
    )
    # in-plane rotating force: the extra mass's centrifugal force f m r_cg Omega^2 (cos beta0,
    # with the coning of the heavier blade; the in-plane thrust tilt differs at O(f beta0 T):
    # together ~0.2 %)
    cf = f * tr.blade_mass_kg * tr.cg_from_hinge_m * tr.omega_rad_s**2
    h1 = loads.harmonics(0, 2)[1]
    assert h1 == pytest.approx(cf, rel=5e-3)
    # hover thrust stays constant: no 1/rev along the shaft
    z = loads.z_harmonics(4)
    assert z[1] < 1e-9 * z[0]


def test_dissimilar_blades_give_the_1_per_rev_in_forward_flight(heli):
    tr = heli.tail_rotor
    same = operating_point(heli, 30.0)
    pitch = operating_point(
        heli, 30.0, dissimilar_blades(tr, 0, pitch_offset_rad=math.radians(0.5))
    )
    assert same.loads.z_harmonics(3)[1] < 1e-10 * same.loads.z_harmonics(3)[0]
    assert pitch.loads.z_harmonics(3)[1] > 0.5 * pitch.loads.z_harmonics(3)[2]


def test_normalised_spectrum_of_identical_blades(heli):
    spec = normalised_spectrum(operating_point(heli, 30.0).loads.z_harmonics(8))
    assert spec[2] == 1.0 and spec[0] == 0.0
    assert max(spec[3:]) < 0.01  # the thesis: only the 2/rev is visible (Fig. 4.1-5)


def test_excitation_frequencies_come_from_rpm_and_blade_count(heli):
    tr = heli.tail_rotor
    exc = excitation(tr)
    assert exc.frequencies_hz == [20.0, 40.0]  # 1200 rpm: 20 Hz, 2 blades: 40 Hz
    assert exc.amplitudes_N == [1.0, 1.0]
    five = excitation(dataclasses.replace(tr, blades=5, rpm=1279.0))
    assert five.frequencies_hz == pytest.approx([1279 / 60, 5 * 1279 / 60])
    same = operating_point(heli, 30.0).loads
    e_same = excitation(tr, loads=same)
    assert e_same.amplitudes_N[0] < 1e-9 * e_same.amplitudes_N[1]
    odd = operating_point(heli, 30.0, dissimilar_blades(tr, 0, 1.05)).loads
    assert excitation(tr, loads=odd).amplitudes_N[0] > 1.0
    assert excitation(tr, amplitudes_N=[3.0, 4.0]).amplitudes_N == [3.0, 4.0]


def test_study_writes_its_figures_and_finds_the_corrections(tmp_path):
    from thesis_case.rotor import run

    res = run(tmp_path)
    for f in res.figures:
        assert (tmp_path / f.file).stat().st_size > 1000
    assert {f.source for f in res.figures} >= {f"Fig. 4.1-{k}" for k in range(3, 10)}
    titles = " ".join(d.title for d in res.discrepancies)
    assert "4.1.6-4" in titles and "4.1.6-5" in titles and "inertia" in titles
    assert (tmp_path / "rotor_trim.csv").read_text().count("\n") == 11
