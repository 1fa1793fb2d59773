"""Example 11: a footbridge's TMD designed for acceleration, beside Den Hartog's for displacement.

A simply-supported footbridge span's first vertical mode, reduced to a 1-DOF host: modal
mass 20,000 kg, 2.0 Hz, 0.5 % damping (a light steel span). One pedestrian's vertical
walking force is taken as its first harmonic, 0.4 x 700 N = 280 N, at any pace in 1.6-2.4
Hz. Comfort is judged on acceleration (Setra / HiVoSS: about 0.5-1.0 m/s^2 for "mean"
comfort), not on displacement. A TMD of 2 % of the modal mass is designed twice, for the
peak displacement (Den Hartog's problem) and for the peak acceleration over the pace band,
and the peak acceleration of the bare span and of each design is printed.

What the acceleration output changes: acceleration is omega^2 x, so of the two equal
displacement peaks of the displacement-optimal TMD the upper one is (f_upper / f_lower)^2
higher in acceleration; the acceleration-optimal TMD is tuned a little higher, which lowers
the upper peak and raises the lower one until both accelerations are level (about 1 % in
tuning, 9 % in peak acceleration here).

Under a random crowd force (a band-limited white noise over the paces) the acceleration's
mean square is the objective (``psd_h2(band_white(band), output="acceleration")``): its
optimum is tuned higher again (about 1.993 Hz against Den Hartog's 1.959 Hz here).

Run: ``python docs/examples/ex11_footbridge.py`` (a few seconds). The same design from a
study file: ``absorber-opt design studies/footbridge_acceleration.toml``.
"""

import absorber_opt as ao

mass, f_n, zeta_n = 20_000.0, 2.0, 0.005  # modal mass (kg), Hz, damping ratio (-)
force_N = 0.4 * 700.0  # first harmonic of one pedestrian's vertical force (N)
band = (1.6, 2.4)  # walking pace (Hz)
mu = 0.02  # TMD mass / modal mass (-)
host = ao.Host.from_frequency(mass=mass, frequency_hz=f_n, damping_ratio=zeta_n)


def design(output: str) -> ao.Absorber:
    """The TMD minimising the peak of ``output`` over the pace band."""
    prob = ao.DesignProblem(host)
    prob.add_absorber(mass_ratio=mu, damping_ratio=(0.01, 0.3), tuning_hz=band)
    prob.minimize(ao.hinf(band, output=output))
    sol = prob.solve("ipopt")
    if not sol.success:
        raise SystemExit(f"IPOPT failed ({output}): {sol.status}")
    return sol.absorbers[0]


# the peak acceleration of a design: the acceleration objective's value is the
# dimensionless (omega/omega_n)^2 |X| k / F = omega^2 |X| m / F, so times F / m in m/s^2
acceleration = ao.hinf(band, output="acceleration")
designs = {"bare span": [], "displacement-optimal": [design("displacement")]}
designs["acceleration-optimal"] = [design("acceleration")]
peak = {k: acceleration.value(host, a) * force_N / mass for k, a in designs.items()}

for name, absorbers in designs.items():
    tmd = absorbers[0] if absorbers else None
    what = (
        f"tuning {tmd.tuning_hz:.4f} Hz, zeta {tmd.damping_ratio:.4f}, k {tmd.stiffness:.5g} N/m"
        if tmd
        else "no TMD"
    )
    print(f"{name:<21} {what:<52} peak acceleration {peak[name]:.4f} m/s^2")
gain = 1.0 - peak["acceleration-optimal"] / peak["displacement-optimal"]
print(
    f"the acceleration-optimal TMD's peak is {gain:.1%} below the displacement-optimal one's; "
    f"either cuts the bare span's {peak['bare span']:.3f} m/s^2 by "
    f"{peak['bare span'] / peak['acceleration-optimal']:.1f} times"
)

# A stream of pedestrians is a random load: a band-limited white force over the paces
# (studies/footbridge_random.toml). Under it the acceleration's mean square weighs the upper
# split resonance by (f_upper / f_lower)^4, and its optimum is tuned higher again.
crowd = ao.band_white(band)  # force PSD 1 N^2/Hz over the pace band
random_acc = ao.psd_h2(crowd, output="acceleration")
prob = ao.DesignProblem(host)
prob.add_absorber(mass_ratio=mu, damping_ratio=(0.01, 0.3), tuning_hz=band)
prob.minimize(random_acc)
sol = prob.solve("ipopt")
if not sol.success:
    raise SystemExit(f"IPOPT failed (random load): {sol.status}")
den_hartog = designs["displacement-optimal"]  # the peak-displacement optimum above
gain = 1.0 - sol.objective / random_acc.value(host, den_hartog)
print(
    f"random crowd force: the TMD optimal for the acceleration mean square is tuned to "
    f"{sol.absorbers[0].tuning_hz:.4f} Hz (the peak-displacement one: "
    f"{den_hartog[0].tuning_hz:.4f} Hz); its acceleration mean square is {gain:.1%} lower"
)
