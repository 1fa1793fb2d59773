"""Example 3: an absorber that stays effective over a range of rotor speed (H-infinity).

An absorber tuned for the response at exactly 1/rev (20 Hz at 1200 rpm) is fragile: let
the rotor run a few per cent slow or fast and the force moves off the sharp
anti-resonance towards the peaks beside it. Here the beam host of example 2 gets one
absorber (5 % of the host's mass) designed two ways:

- ``drive``: minimum amplification ``|X| k / F`` at exactly 20 Hz;
- ``hinf``: minimum PEAK amplification over the band the 1/rev force sweeps when the rotor
  runs at 1140-1260 rpm (1200 rpm +/- 5 %), 19-21 Hz.

Each is then evaluated on both objectives: the robust design gives up a little at 20 Hz
and gains over the whole band.

Run: ``python docs/examples/ex03_robust_band.py`` (a few seconds).
"""

import absorber_opt as ao

host = ao.reduce_to_host(ao.assemble(ao.load_model("test_beam")))  # tip, static reduction
(band,) = ao.speed_bands_hz((1140.0, 1260.0), orders=[1])  # (19.0, 21.0) Hz
print(f"1/rev band: {band[0]:g}-{band[1]:g} Hz")

objectives = {"drive": ao.drive([20.0]), "hinf": ao.hinf(band)}
problems = {}
for name, objective in objectives.items():
    prob = ao.DesignProblem(host)
    prob.add_absorber(mass_ratio=0.05, damping_ratio=(0.005, 0.5), tuning_hz=(15.0, 25.0))
    problems[name] = prob.minimize(objective)

designs = {}
for name, prob in problems.items():
    sol = prob.solve("ipopt")
    if not sol.success:
        raise SystemExit(f"IPOPT failed on {name}: {sol.status}")
    designs[name] = sol.absorbers
    a = sol.absorbers[0]
    print(f"{name:>5} design: tuning {a.tuning_hz:.3f} Hz, zeta {a.damping_ratio:.4f}")

print("              at 20 Hz   peak over 19-21 Hz")
for name, absorbers in [*designs.items(), ("no absorber", [])]:
    at_20 = problems["drive"].evaluate(absorbers)
    peak = problems["hinf"].evaluate(absorbers)
    print(f"{name + ('' if name == 'no absorber' else ' design'):>12}: {at_20:9.3f}   {peak:9.3f}")
