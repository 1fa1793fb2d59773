"""Numbers printed in the thesis, for comparison only (never used as model input).

M. E. Funnell, *Helicopter Tail Boom Vibration Analysis and Suppression*. Each constant
names the table, equation or section it is copied from. Studies and the report set the
toolkit's values beside these; tests keep their own copies as independent oracles.
"""

from __future__ import annotations

# Table 2.1-2: natural frequencies of the slender beam, Hz (modes 1, 2).
TABLE_2_1_2_HZ: dict[str, tuple[float, float]] = {
    "lumped": (21.3524, 144.4093),
    "continuous": (21.4249, 146.0992),
    "myklestad": (21.3517, 144.4092),
    "fem": (21.3582, 144.4635),
    "experimental": (21.3273, 147.8023),
}

# App. A.5: measured modal damping ratios of the slender beam (modes 1, 2) and the
# Rayleigh coefficients printed beside them (alpha in rad/s, beta in s/rad).
BEAM_DAMPING_RATIOS = (0.0147, 0.0056)
BEAM_RAYLEIGH_PRINTED = {"alpha": 1.8988, "beta": 3.794e-6}

# Table 3.2-1: natural frequencies of the FE tail boom models, Hz (modes 1, 2, 3).
TABLE_3_2_1_HZ: dict[str, tuple[float | None, float | None, float | None]] = {
    "rigidly_clamped": (63.1, 141.6, 246.9),
    "point_mass_on_mounting_plate": (215.4, 500.9, 3260.0),
    "fe_with_mounting_plate": (58.1, 125.1, 240.1),
    "experimental": (55.4, None, 202.0),
}
# §3.2.4: measured tail boom damping ratios (modes 1 and 3).
TAIL_BOOM_DAMPING_RATIOS = {1: 0.0271, 3: 0.0252}

# Table 3.2-2: mounting-beam check (30 x 30 x 3 mm hollow square, 0.5 m), Hz.
TABLE_3_2_2_HZ = {"fe": 201.4, "experimental": 190.3, "correlation_percent": 5.7}

# §4.2.4.1: optimised absorbers on the test beam (kg, N/m, N s/m).
BEAM_ABSORBERS = (
    {"mass_kg": 0.2248, "stiffness_N_per_m": 3549.9, "damping_Ns_per_m": 0.2825},
    {"mass_kg": 0.2804, "stiffness_N_per_m": 17703.0, "damping_Ns_per_m": 0.7048},
)
# §4.2.5: optimised absorbers on the tail boom (the thesis prints the damping in "Ns/rad").
TAIL_BOOM_ABSORBERS = (
    {"mass_kg": 0.4618, "stiffness_N_per_m": 7292.4, "damping_Ns_per_m": 0.5803},
    {"mass_kg": 0.5426, "stiffness_N_per_m": 34278.0, "damping_Ns_per_m": 1.3638},
)
# §4.2.3: constraints g1..g6 (mass ratio 0.2 to 0.25; c >= 0.01 m omega_a, i.e. zeta >= 0.005).
MASS_RATIO_BOUNDS = (0.2, 0.25)
MIN_ABSORBER_DAMPING_RATIO = 0.005
# §4.2: the excitation frequencies used for both designs, Hz (1/rev and 2/rev of a
# two-bladed tail rotor at 1200 rpm).
EXCITATION_HZ = (20.0, 40.0)
