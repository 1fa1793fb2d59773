"""Example 9: your own objective, written once, solved on a 1-DOF host and on a modal host.

An objective of your own subclasses ``OnResponse`` and gives one hook,
``on_response(response, design)`` (:mod:`absorber_opt.design.objectives`): ``response(f)``
is the problem's measured output per unit load at ``f`` Hz (the terms its ``drive`` sums,
``|x| k_ref / |F|``; ``amplitude`` sums them), and ``design`` holds the absorbers'
masses, dampings and stiffnesses and the host's reference mass and stiffness. Here: the
weighted dynamic amplification at two excitation frequencies plus a penalty on the added
mass, ``J = sum_j w_j |X(f_j)| k / F + lambda sum_i m_i / m_ref``, so the optimiser trades
mass against response instead of filling a mass budget. Registered under
``"drive_mass"`` it is available by name wherever the registry is read.

The same objective is then solved on a modal host: the shipped test beam's first three
modes at its tip (``models/test_beam.toml``), loaded at the tip near its first mode.

Run: ``python docs/examples/ex09_user_objective.py`` (a few seconds).
"""

import math
from dataclasses import dataclass

import absorber_opt as ao
from absorber_opt.design.objectives import OBJECTIVES, OnResponse, amplitude, register_objective


@dataclass(frozen=True)
class DriveWithMass(OnResponse):
    """Weighted amplification at ``frequencies_hz`` plus ``penalty`` x total mass ratio."""

    frequencies_hz: tuple[float, ...]
    weights: tuple[float, ...]
    penalty: float
    kind = "drive_mass"

    def on_response(self, response, design):
        """The objective, numbers or CasADi expressions alike, on any host."""
        pairs = zip(self.frequencies_hz, self.weights, strict=True)
        amp = sum(w * amplitude(response, f) for f, w in pairs)
        return amp + self.penalty * sum(design.masses) / design.reference_mass


def drive_mass(frequencies_hz, penalty: float, weights=None) -> DriveWithMass:
    f = tuple(float(x) for x in frequencies_hz)
    w = tuple(float(x) for x in weights) if weights is not None else (1.0,) * len(f)
    return DriveWithMass(f, w, float(penalty))


register_objective("drive_mass", drive_mass)
PENALTY = 20.0  # objective units per unit total mass ratio

# --- a 1-DOF host
host = ao.Host.from_frequency(mass=100.0, frequency_hz=20.0, damping_ratio=0.02)
prob = ao.DesignProblem(host)
prob.add_absorber(mass_ratio=(0.01, 0.3), damping_ratio=(0.005, 0.3), tuning_hz=(10.0, 30.0))
prob.minimize(OBJECTIVES["drive_mass"]([18.0, 22.0], penalty=PENALTY))
sol = prob.solve("ipopt")
if not sol.success:
    raise SystemExit(f"IPOPT failed: {sol.status}")
best = sol.absorbers[0]
mass_ratio = best.mass / host.mass
print(
    f"1-DOF host: objective {sol.objective:.6g}: mass ratio {mass_ratio:.4f}, "
    f"zeta {best.damping_ratio:.4f}, tuning {best.tuning_hz:.3f} Hz, "
    f"{sol.iterations} IPOPT iterations"
)
mass_part = PENALTY * mass_ratio
print(f"  response part {sol.objective - mass_part:.6g}, mass part {mass_part:.6g}")
assert math.isfinite(sol.objective)

# --- the same objective, by name, on a modal host: the test beam's first 3 modes
beam = ao.assemble(ao.load_model("test_beam"))
tip = beam.attachment_dof
modal = ao.modal_host(beam, [tip], n_modes=3)
f1 = float(modal.frequencies_hz[0])
modal_prob = ao.DesignProblem(modal)  # a ModalDesignProblem
modal_prob.add_absorber(
    tip, mass_ratio=(0.01, 0.3), damping_ratio=(0.005, 0.3), tuning_hz=(0.5 * f1, 1.5 * f1)
)
modal_prob.add_load_case({tip: 1.0}, [f1])  # a unit force at the tip
FREQUENCIES_MODAL = [0.9 * f1, 1.1 * f1]
modal_prob.minimize("drive_mass", frequencies_hz=FREQUENCIES_MODAL, penalty=PENALTY)
modal_sol = modal_prob.solve("ipopt")
if not modal_sol.success:
    raise SystemExit(f"IPOPT failed on the modal host: {modal_sol.status}")
mb = modal_sol.absorbers[0]
modal_ratio = mb.mass / modal.reference_mass
print(
    f"modal host ({modal.n_modes} modes, {', '.join(f'{f:.1f}' for f in modal.frequencies_hz)}"
    f" Hz): objective {modal_sol.objective:.6g}: mass ratio {modal_ratio:.4f}, "
    f"zeta {mb.damping_ratio:.4f}, tuning {mb.tuning_hz:.3f} Hz"
)
print(
    f"  response part {modal_sol.objective - PENALTY * modal_ratio:.6g}, "
    f"mass part {PENALTY * modal_ratio:.6g}"
)
assert math.isfinite(modal_sol.objective)
