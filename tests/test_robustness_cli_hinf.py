"""``robustness --robust N --json`` on a hinf study (beam_robust): the robust design's
absorbers are in the JSON, and its reported worst case over the NLP's own scenarios is
the worst peak of |X| k / F over the bands, computed here from a 3-DOF receptance written
in the test (dense grid, then a bounded scalar refinement of every local maximum)."""

import json

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from absorber_opt.cli import main
from absorber_opt.design.study import load_study
from absorber_opt.design.tradeoffs import Tolerances, scenarios

BANDS_HZ = ((19.0, 21.0), (38.0, 42.0))  # beam_robust: 1/rev and 2/rev, 1200 rpm +/- 5 %


def _amplification(f_hz, host, absorbers) -> float:
    """|X| k / F of the host with absorbers (kg, N/m, N s/m) attached, at f_hz (array)."""
    w = 2 * np.pi * f_hz
    z = host["k"] + 1j * w * host["c"] - w**2 * host["m"]
    for m, k, c in absorbers:
        s = k + 1j * w * c
        z += -(w**2) * m * s / (s - w**2 * m)
    return np.abs(host["k"] / z)


def _peak(host, absorbers) -> float:
    best = 0.0
    for lo, hi in BANDS_HZ:
        f = np.linspace(lo, hi, 4001)
        a = _amplification(f, host, absorbers)
        for i in np.flatnonzero((a >= np.roll(a, 1)) & (a >= np.roll(a, -1))):
            a_lo, a_hi = f[max(i - 1, 0)], f[min(i + 1, len(f) - 1)]
            r = minimize_scalar(
                lambda x: -_amplification(x, host, absorbers),
                bounds=(a_lo, a_hi),
                method="bounded",
                options={"xatol": 1e-10},
            )
            best = max(best, a[i], -r.fun)
    return best


def _worst(host0, absorbers, factors) -> float:
    """Worst peak over scenarios: host frequency, tunings and dampings scaled as the
    tolerances define them (masses kept, the host's damping ratio kept)."""
    n, out = len(absorbers), 0.0
    for fac in factors:
        host = {"m": host0.mass, "k": host0.stiffness * fac[0] ** 2, "c": host0.damping * fac[0]}
        abs_i = [
            (m, k * fac[2 + j] ** 2, c * fac[2 + j] * fac[2 + n + j])
            for j, (m, k, c) in enumerate(absorbers)
        ]
        out = max(out, _peak(host, abs_i))
    return out


def test_robust_hinf_json_holds_its_design_and_its_worst_case(capsys):
    code = main(["robustness", "beam_robust", "--samples", "10", "--robust", "3", "--json"])
    assert code == 0
    robust = json.loads(capsys.readouterr().out)["robust"]
    assert robust["scenarios"] == 3 and len(robust["absorbers"]) == 2
    design = [
        (a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"]) for a in robust["absorbers"]
    ]
    host = load_study("beam_robust").problem().host
    factors = scenarios(3, 2, Tolerances(), 1)  # the CLI's: seed 0 + 1, default tolerances
    assert robust["value"] == pytest.approx(_worst(host, design, factors), rel=1e-7)
