"""Example 2: two absorbers on the tip of a cantilever beam, checked on the full model.

The shipped test beam (``models/test_beam.toml``) is assembled as a damped lumped model,
reduced to the 1-DOF host seen at its tip, and given two absorbers tuned near the rotor's
1/rev and 2/rev frequencies, 20 and 40 Hz. The design minimises the sum of the host's
dynamic amplifications at those two frequencies. The absorbers are then attached to the
full beam model, and its tip receptance is compared with the bare beam's.

Run: ``python docs/examples/ex02_beam_two_absorbers.py`` (a few seconds).
"""

import numpy as np

import absorber_opt as ao

beam = ao.assemble(ao.load_model("test_beam"))  # M, C, K (SI), 10 lumped segments
tip = beam.attachment_dof  # the dof the absorbers attach to: the tip deflection
host = ao.reduce_to_host(beam, tip, "static")  # 1-DOF host: kg, N/m, N s/m
print(
    f"host at {tip}: m {host.mass:.4f} kg, k {host.stiffness:.1f} N/m, "
    f"f_n {host.natural_frequency_hz:.3f} Hz, zeta {host.damping_ratio:.4f}"
)

prob = ao.DesignProblem(host)
for tuning_hz in (20.0, 40.0):
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=tuning_hz)
prob.minimize(ao.drive([20.0, 40.0]))  # |X| k/F at 20 Hz plus at 40 Hz
sol = prob.solve("ipopt")
if not sol.success:
    raise SystemExit(f"IPOPT failed: {sol.status}")
for i, a in enumerate(sol.absorbers, 1):
    print(
        f"absorber {i}: m {a.mass:.4f} kg, k {a.stiffness:.1f} N/m, c {a.damping:.4f} N s/m "
        f"(tuning {a.tuning_hz:.2f} Hz, zeta {a.damping_ratio:.4f})"
    )
print(f"objective {sol.objective:.5f} (bare host: {prob.evaluate([]):.5f})")

# the same design on the full beam: tip receptance (m/N) with and without the absorbers
f_hz = np.array([20.0, 40.0])
bare = ao.receptance(beam, f_hz, tip, [tip])[0]
with_absorbers = ao.receptance(ao.attach(beam, sol.absorbers, tip), f_hz, tip, [tip])[0]
for f, b, w in zip(f_hz, bare, with_absorbers, strict=True):
    print(f"{f:4.0f} Hz: |X/F| {abs(b):.3e} -> {abs(w):.3e} m/N ({abs(w) / abs(b):.3f} of bare)")
