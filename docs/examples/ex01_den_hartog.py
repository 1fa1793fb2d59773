"""Example 1: Den Hartog's absorber by hand, beside an H-infinity design by IPOPT.

A 1-DOF host (1 kg, 10 Hz, no damping) carries one absorber of a tenth of its mass. Den
Hartog's rules give the absorber's tuning and damping in closed form; the optimiser,
asked to minimise the peak of the host's dynamic amplification ``|X| k / F`` over
2-30 Hz, finds the exact H-infinity optimum, whose peak lies just below Den Hartog's.

Run: ``python docs/examples/ex01_den_hartog.py`` (a few seconds).
"""

import math

import absorber_opt as ao
from absorber_opt.design import closed_form

mu = 0.1  # mass ratio m_a / m_host (-)
host = ao.Host.from_frequency(mass=1.0, frequency_hz=10.0)  # kg, Hz, undamped

# Den Hartog by hand: equal fixed points and Brock's damping, in the absorber's own
# damping ratio zeta = c_a / (2 m_a omega_a)
tuning_ratio = 1.0 / (1.0 + mu)  # omega_a / omega_host
zeta = math.sqrt(3.0 * mu / (8.0 * (1.0 + mu)))
fixed_point = math.sqrt(1.0 + 2.0 / mu)  # height of both fixed points: no design goes below
by_hand = ao.Absorber.from_ratios(host.mass, mu, tuning_ratio * 10.0, zeta)

# the library's closed form says the same
dh = closed_form.den_hartog(mu)
assert math.isclose(dh.tuning_ratio, tuning_ratio) and math.isclose(dh.damping_ratio, zeta)

# the optimiser: mass fixed, damping and tuning free, peak over 2-30 Hz
prob = ao.DesignProblem(host)
prob.add_absorber(mass_ratio=mu, damping_ratio=(0.01, 0.5), tuning_hz=(5.0, 15.0))
prob.minimize(ao.hinf((2.0, 30.0)))
sol = prob.solve("ipopt")
if not sol.success:
    raise SystemExit(f"IPOPT failed: {sol.status}")
best = sol.absorbers[0]

den_hartog_peak = prob.evaluate([by_hand])  # the true peak of Den Hartog's design
exact = closed_form.nishihara_asami_hinf(mu)  # the exact optimum (Nishihara & Asami 2002)
print(f"fixed-point height (lower bound) {fixed_point:.4f}")
print(
    f"Den Hartog:  tuning {by_hand.tuning_hz:.4f} Hz, zeta {zeta:.4f}, peak {den_hartog_peak:.4f}"
)
print(
    f"IPOPT hinf:  tuning {best.tuning_hz:.4f} Hz, zeta {best.damping_ratio:.4f}, "
    f"peak {sol.objective:.4f}"
)
print(
    f"exact hinf:  tuning {exact.tuning_ratio * 10:.4f} Hz, zeta {exact.damping_ratio:.4f}, "
    f"peak {exact.optimum_value:.4f}"
)
