"""Example 12: the force a mount passes to the airframe, as the objective.

A tail-rotor gearbox (60 kg) sits on an elastomeric mount to the airframe (4e6 N/m, and
damping ``beta K`` with ``beta = 2e-4 s``: 800 N s/m), and carries the rotor hub (20 kg on
a shaft of 8e6 N/m). The hub's harmonic force excites the first mode (35 Hz), in which
gearbox and hub move together on the mount. A tuned mass damper of 5 % of the gearbox's
modal mass is attached to the gearbox and designed for the smallest peak over 17.5 to
52.5 Hz of two outputs of the same modal host:

- ``hub``: the hub's displacement, as a vibration specification would state it;
- ``mount``: the force ``(k + i w c) x_gearbox`` the mount carries to the airframe, which
  is what the airframe feels (``set_outputs(..., "force", mount=(k, c))``).

Each design is then judged by both measures, and against the gearbox without absorber.
Here the two designs differ by under 2 %: in the first mode gearbox and hub move together
on the mount, so lowering one lowers the other; which was minimised is what the airframe's
loads depend on, and the design records it.

Run: ``python docs/examples/ex12_mount_force.py`` (a few seconds).
"""

import numpy as np

import absorber_opt as ao
from absorber_opt.design.modal_host import modal_host
from absorber_opt.model import MCK

M = np.diag([60.0, 20.0])  # gearbox, hub: kg
K_MOUNT, K_SHAFT, BETA = 4.0e6, 8.0e6, 2.0e-4  # N/m, N/m, s
K = np.array([[K_MOUNT + K_SHAFT, -K_SHAFT], [-K_SHAFT, K_SHAFT]])
C = BETA * K  # the mount's dashpot is BETA * K_MOUNT
MOUNT = (K_MOUNT, BETA * K_MOUNT)
DOFS = ("gearbox.uy", "hub.uy")
mck = MCK(M, C, K, DOFS, rayleigh=(0.0, BETA), attachment_dof="gearbox.uy")
host = modal_host(mck, DOFS, n_modes=2, residual=False, reference="gearbox.uy")
f1 = float(host.frequencies_hz[0])
BAND = (0.5 * f1, 1.5 * f1)


def measure(prob, what: str) -> None:
    """Point the problem's objective at the hub's displacement or the mount's force."""
    if what == "hub":
        prob.set_outputs({"hub.uy": 1.0})
    else:
        prob.set_outputs({"gearbox.uy": 1.0}, "force", mount=MOUNT)


def problem(what: str):
    prob = ao.DesignProblem(host)
    prob.add_absorber("gearbox.uy", 0.05, (0.01, 0.5), (0.7 * f1, 1.3 * f1))
    prob.add_load_case({"hub.uy": 1.0}, [f1])
    measure(prob, what)
    prob.minimize("hinf", [BAND])
    return prob


designs, table = {}, {}
for what in ("hub", "mount"):
    prob = problem(what)
    sol = prob.solve("ipopt")
    if not sol.success:
        raise SystemExit(f"IPOPT failed designing for the {what}: {sol.status}")
    designs[what] = sol
    for judged in ("hub", "mount"):  # each design by both measures
        measure(prob, judged)
        table[what, judged] = prob.evaluate(sol.absorbers)

# the bare gearbox: the mount's force per N of hub force, and the hub's motion (k_ref x/F)
f = np.linspace(*BAND, 20001)
w = 2 * np.pi * f
h = host.receptance(f, ["gearbox.uy", "hub.uy"], ["hub.uy"])[:, 0, :]
bare = {
    "mount": float(np.max(np.abs((MOUNT[0] + 1j * w * MOUNT[1]) * h[0]))),
    "hub": float(np.max(np.abs(h[1]))) * host.reference_stiffness,
}

print(
    f"modes {host.frequencies_hz[0]:.4g} and {host.frequencies_hz[1]:.4g} Hz; band "
    f"{BAND[0]:.4g} to {BAND[1]:.4g} Hz"
)
print(f"bare gearbox: peak mount force {bare['mount']:.4g} N/N, hub {bare['hub']:.4g}")
for what, sol in designs.items():
    a = sol.absorbers[0]
    print(
        f"designed for the {what:>5}: tuning {a.tuning_hz:.4g} Hz, zeta {a.damping_ratio:.4g}"
        f" | peak mount force {table[what, 'mount']:.4g} N/N, hub {table[what, 'hub']:.4g}"
    )
gain = 1 - table["mount", "mount"] / table["hub", "mount"]
print(
    f"designing for the mount's force lowers it by {100 * gain:.2f} % against the "
    "design for the hub's displacement"
)
