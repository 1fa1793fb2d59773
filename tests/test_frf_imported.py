"""``frf`` on imported modes, and the Monte Carlo on a modal study, against oracles here.

The oracle of the FRF is written in this file from pyuff's own read of the shipped UFF 55
file (``models/beam_modes_uff.toml``): the modal coordinates ``q`` of every mode and each
absorber's displacement ``y_j`` as the unknowns of one complex solve,

    [diag(w_r^2 - w^2 + 2 i zeta_r w_r w) + sum_j s_j phi_j phi_j^T,  -s_j phi_j ] [q  ]   [phi_t F]
    [-s_j phi_j^T,                                     s_j - w^2 m_j] [y_j] = [0      ],

with ``s_j = k_j + i w c_j`` and ``phi_j`` the shapes at absorber ``j``'s dof; the tip
displacement is ``phi_t^T q``. Nothing of the library computes it.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
UFF = ROOT / "models" / "nastran" / "beam_modes" / "beam_modes_modes.uff"
TIP = "g11.T2"

import pyuff  # noqa: E402  (a dependency)


def _modes_from_pyuff():
    """(frequencies Hz, {dof label: shape row}) of every mode in the file, by pyuff."""
    sets = [s for s in pyuff.UFF(str(UFF)).read_sets() if s["type"] == 55]
    freqs = np.array([s["freq"] for s in sets])
    shapes = {}
    for r in (1, 2, 3):
        for i, node in enumerate(sets[0]["node_nums"]):
            shapes[f"g{int(node)}.T{r}"] = np.array([s[f"r{r}"][i] for s in sets])
    return freqs, shapes


def _oracle(f_hz, absorbers, at):
    """Tip receptance (m/N) for a tip force, absorbers at their dofs (undamped modes)."""
    freqs, shapes = _modes_from_pyuff()
    wr = 2 * np.pi * freqs
    n, p = len(wr), len(absorbers)
    out = []
    for f in np.atleast_1d(f_hz):
        w = 2 * np.pi * f
        A = np.zeros((n + p, n + p), complex)
        A[:n, :n] = np.diag(wr**2 - w**2)
        for j, ((m, k, c), d) in enumerate(zip(absorbers, at, strict=True)):
            s, phi = k + 1j * w * c, shapes[d]
            A[:n, :n] += s * np.outer(phi, phi)
            A[:n, n + j] = A[n + j, :n] = -s * phi
            A[n + j, n + j] = s - w**2 * m
        b = np.zeros(n + p, complex)
        b[:n] = shapes[TIP]
        x = np.linalg.solve(A, b)
        out.append(shapes[TIP] @ x[:n])
    return np.array(out)


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "absorber_opt", *args], capture_output=True, text=True, cwd=cwd
    )


def _design_file(path: Path, absorbers, at) -> Path:
    from absorber_opt.design.absorber import Absorber
    from absorber_opt.io.export import write_design

    ab = [Absorber(m, k, c) for m, k, c in absorbers]
    write_design(path, None, ab, {"study": "test"}, list(at), model="beam_modes_uff")
    return path / "design.json"


FREQS = [300.0, 440.0, 456.0, 470.0, 650.0, 2600.0]


def test_bare_frf_of_imported_modes_is_their_modal_sum():
    r = _cli("frf", "models/beam_modes_uff.toml", "--json", "--freq-hz", *map(str, FREQS), cwd=ROOT)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)["receptance_m_per_N"]
    h = np.array(got["real"]) + 1j * np.array(got["imag"])
    want = _oracle(FREQS, [], [])
    assert np.allclose(h, want, rtol=1e-9, atol=0.0)


def test_frf_with_a_design_at_two_dofs_is_the_coupled_solve(tmp_path):
    absorbers = [(0.05, 4.0e5, 40.0), (0.03, 3.0e5, 25.0)]
    at = [TIP, "g8.T3"]  # two points, two directions: each absorber at its own dof
    design = _design_file(tmp_path / "d", absorbers, at)
    args = ["frf", "models/beam_modes_uff.toml", "--design", str(design), "--json"]
    r = _cli(*args, "--freq-hz", *map(str, FREQS), cwd=ROOT)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["attachment_dofs"] == at
    got = out["receptance_m_per_N"]
    h = np.array(got["real"]) + 1j * np.array(got["imag"])
    assert np.allclose(h, _oracle(FREQS, absorbers, at), rtol=1e-9, atol=0.0)
    # the text output shows the bare receptance beside the treated one
    text = _cli(*args[:-1], "--freq-hz", "456", cwd=ROOT).stdout
    assert "bare |H|" in text


def _monte_carlo(*tols: str) -> dict:
    r = _cli("robustness", "beam_modal", "--samples", "30", "--json", *tols, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["designs"]["optimum"]


def test_monte_carlo_on_a_modal_study_without_tolerances_is_the_nominal_design():
    mc = _monte_carlo("--host-frequency-tol", "0", "--tuning-tol", "0", "--damping-tol", "0")
    d = json.loads(_cli("design", "beam_modal", "--json", cwd=ROOT).stdout)
    nominal = d["solutions"]["ipopt"]["objective"]
    assert mc["objective_nominal"] == pytest.approx(nominal, rel=1e-9)
    for key in ("objective_p5", "objective_p50", "worst_objective"):
        assert mc[key] == pytest.approx(nominal, rel=1e-12)


def test_mistuning_the_optimum_never_improves_it():
    # both tunings lie inside their bounds at the optimum, so it is stationary in them:
    # a 2 % mistuning (and nothing else) can only raise the drive objective
    mc = _monte_carlo("--host-frequency-tol", "0", "--damping-tol", "0", "--tuning-tol", "0.02")
    assert mc["objective_p5"] >= mc["objective_nominal"] * (1 - 1e-9)
    assert mc["worst_objective"] > mc["objective_nominal"]


def test_the_robust_design_on_a_modal_study_is_no_worse_in_its_scenarios():
    # the scenario-robust NLP minimises the worst objective over its scenarios: the
    # nominal optimum is a feasible design of that NLP, so it can only be worse there;
    # the scenario objectives are re-evaluated here by the numpy path, not the NLP
    from absorber_opt.design.study import load_study
    from absorber_opt.design.tradeoffs import (
        Tolerances,
        perturbed,
        robust_design,
        scenario_value,
        scenarios,
    )

    prob = load_study("beam_modal").problem()
    nominal = prob.solve("ipopt")
    factors = scenarios(6, len(prob.specs), Tolerances(0.05, 0.02, 0.2, 0.0), seed=3)
    robust, worst, ok, status = robust_design(prob, factors)
    assert ok, status

    def worst_of(absorbers):
        vals = []
        for fac in factors:
            host, mistuned = perturbed(prob.host, absorbers, fac)
            vals.append(scenario_value(prob, host, mistuned, fac[1]))
        return max(vals)

    assert worst == pytest.approx(worst_of(robust), rel=1e-9)
    assert worst_of(robust) <= worst_of(nominal.absorbers) * (1 + 1e-9)
