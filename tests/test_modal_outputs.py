"""Velocity and acceleration outputs on a modal host (issue 22), against oracles.

- One mode at one point is the 1-DOF engine, whose velocity and acceleration outputs are
  tested against ``(i w)^n`` times its displacement (tests/test_outputs22.py): the modal
  host's hinf, h2 and drive optima on acceleration equal the 1-DOF engine's with
  ``hinf(band, output="acceleration")`` (objective to 1e-9).
- A two-mode chain with two absorbers: the reported acceleration peak equals the peak of
  ``w^2 |x(w)|`` from a direct solve of the coupled M, C, K written here, on a dense grid
  refined by golden section; the design is no worse than a Nelder-Mead polish from it
  (a local optimum of the same function).
- What a modal host cannot measure is refused in one line, never designed as a
  displacement.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import absorber_opt as ao
from absorber_opt.design.modal_host import ModalHost
from absorber_opt.design.outputs import Output

TWO_PI = 2.0 * math.pi
M_HOST, F_HOST, Z_HOST = 4.0, 20.0, 0.01
BAND = (10.0, 40.0)
SPEC = {"mass_ratio": 0.05, "damping_ratio": (0.01, 0.5), "tuning_hz": (10.0, 40.0)}


def one_mode_pair(kind: str, quantity: str):
    w = TWO_PI * F_HOST
    host = ao.Host(M_HOST, M_HOST * w * w, 2 * Z_HOST * M_HOST * w)
    modal = ModalHost(
        frequencies_hz=np.array([F_HOST]),
        damping_ratios=np.array([Z_HOST]),
        shapes=np.array([[1.0 / math.sqrt(M_HOST)]]),
        points=("p",),
        residual=np.zeros((1, 1)),
        reference="p",
        reference_mass=M_HOST,
    )
    one, many = ao.DesignProblem(host), ao.DesignProblem(modal)
    one.add_absorber(**SPEC)
    many.add_absorber("p", **SPEC)
    many.add_load_case({"p": 1.0}, [18.0, 22.0])
    many.set_outputs({"p": 1.0}, quantity)
    objective = {"hinf": ao.hinf, "h2": ao.h2}.get(kind)
    if objective is None:
        one.minimize(ao.drive([18.0, 22.0], output=quantity))
        many.minimize("drive")
    else:
        one.minimize(objective(BAND, output=quantity))
        many.minimize(kind, [BAND])
    return one, many


@pytest.mark.parametrize("kind", ["hinf", "h2", "drive"])
@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
def test_one_mode_acceleration_is_the_one_dof_engines(kind, quantity):
    one, many = one_mode_pair(kind, quantity)
    a, b = one.solve("ipopt"), many.solve("ipopt")
    assert a.success and b.success, (a.status, b.status)
    assert b.objective == pytest.approx(a.objective, rel=1e-9)
    assert many.evaluate(a.absorbers) == pytest.approx(a.objective, rel=1e-9)
    # and not the displacement's optimum
    many.set_outputs({"p": 1.0})
    assert many.evaluate(b.absorbers) != pytest.approx(b.objective, rel=1e-3)


def test_the_objectives_quantity_reaches_the_modal_host():
    one, many = one_mode_pair("hinf", "displacement")
    many.minimize(ao.hinf(BAND, output="acceleration"))
    assert many.quantity == "acceleration"
    one.minimize(ao.hinf(BAND, output="acceleration"))
    a, b = one.solve("ipopt"), many.solve("ipopt")
    assert b.objective == pytest.approx(a.objective, rel=1e-9)


# ------------------------------------------------------------------ two modes, direct solve
MS = np.diag([3.0, 2.0])
KS = np.array([[3.0e5, -1.0e5], [-1.0e5, 1.0e5]])
CS = 1e-4 * KS
DOFS = ("a", "b")


def chain_host():
    lam, phi = scipy.linalg.eigh(KS, MS)  # mass-normalised: phi^T M phi = I
    w = np.sqrt(lam)
    zeta = 0.5e-4 * w  # C = 1e-4 K: zeta_r = 1e-4 w_r / 2
    host = ModalHost(
        frequencies_hz=w / TWO_PI,
        damping_ratios=zeta,
        shapes=phi,
        points=DOFS,
        residual=np.zeros((2, 2)),
        reference="b",
        reference_mass=float(MS[1, 1]),
    )
    return host, w


def accel_curve(absorbers, f_hz):
    """|w^2 x_b| per N at dof b, force at b, absorbers at b: a direct solve of the
    coupled M, C, K at each frequency."""
    n = 2 + len(absorbers)
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    M[:2, :2], C[:2, :2], K[:2, :2] = MS, CS, KS
    for j, a in enumerate(absorbers):
        i = 2 + j
        M[i, i] = a.mass
        for X, v in ((C, a.damping), (K, a.stiffness)):
            X[np.ix_([1, i], [1, i])] += v * np.array([[1.0, -1.0], [-1.0, 1.0]])
    w = TWO_PI * np.atleast_1d(np.asarray(f_hz, float))
    Z = K[None] - (w * w)[:, None, None] * M[None] + 1j * w[:, None, None] * C[None]
    F = np.zeros((w.size, n, 1))
    F[:, 1, 0] = 1.0
    x = np.linalg.solve(Z, F)[:, 1, 0]
    return w * w * np.abs(x)


def peak(absorbers, lo, hi):
    """The largest local maximum over [lo, hi]: a 4001-point grid, each grid maximum then
    refined by a bounded scalar search between its neighbours."""
    f = np.linspace(lo, hi, 4001)
    y = accel_curve(absorbers, f)
    best = y.max()
    for j in np.flatnonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -accel_curve(absorbers, x)[0],
            bounds=(f[j - 1], f[j + 1]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        best = max(best, -r.fun)
    return best


def test_two_mode_acceleration_hinf_against_a_direct_solve():
    host, w = chain_host()
    band = (0.5 * w[0] / TWO_PI, 1.5 * w[1] / TWO_PI)
    prob = ao.DesignProblem(host)
    for f0 in w / TWO_PI:
        prob.add_absorber("b", 0.05, (0.01, 0.4), (0.7 * f0, 1.3 * f0))
    prob.add_load_case({"b": 1.0}, [float(w[0] / TWO_PI)])
    prob.set_outputs({"b": 1.0}, "acceleration")
    prob.minimize("hinf", [band])
    sol = prob.solve("ipopt")
    assert sol.success, sol.status
    # dimensionless: w^2 |x| k_ref / (w_1^2 |F|) with k_ref = w_1^2 m_ref, so m_ref w^2 |x|
    m_ref = float(MS[1, 1])
    true = m_ref * peak(sol.absorbers, *band)
    assert sol.objective == pytest.approx(true, rel=1e-6)

    def f(v):  # the acceleration peak of the design (zeta, tuning) per absorber
        ab = []
        for a, (z, t) in zip(sol.absorbers, np.reshape(v, (-1, 2)), strict=True):
            ww = TWO_PI * t
            ab.append(ao.Absorber(a.mass, a.mass * ww * ww, 2 * z * a.mass * ww))
        return m_ref * peak(ab, *band)

    x0 = [q for a in sol.absorbers for q in (a.damping_ratio, a.tuning_hz)]
    nm = scipy.optimize.minimize(
        f, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-12, "maxfev": 300}
    )
    assert sol.objective <= nm.fun * (1 + 1e-6)


@pytest.mark.parametrize(
    "objective",
    [
        lambda: ao.hinf(BAND, output=Output("velocity", 0)),  # an absorber's own motion
        lambda: ao.hinf(BAND, output="acceleration", load="base"),
        lambda: ao.hinf(BAND, output=Output("acceleration", weight=4.0)),  # was ignored
    ],
)
def test_what_a_modal_host_cannot_measure_is_refused(objective):
    _, many = one_mode_pair("hinf", "displacement")
    with pytest.raises(ValueError) as exc:
        many.minimize(objective())
    assert "\n" not in str(exc.value) and "1-DOF host" in str(exc.value)


def test_an_unknown_quantity_is_refused():
    _, many = one_mode_pair("hinf", "displacement")
    with pytest.raises(ValueError, match="jerk"):
        many.set_outputs({"p": 1.0}, "jerk")


# ------------------------------------------------------------------ a study, run as a user
STUDY = """
[meta]
title = "Test beam, modal host: tip and mid-span accelerations"

[host]
kind = "modal"
model = "test_beam"
method = "lumped"
segments = 10
modes = 3
residual = true
reference = "w10"
reference_mass = "modal"

[objective]
kind = "hinf"
band_hz = [10.0, 60.0]
output = "acceleration"

[[absorbers]]
at = "w10"
mass_ratio = 0.2
damping_ratio = [0.005, 0.5]
tuning_hz = [15.0, 25.0]

[[absorbers]]
at = "w6"
mass_ratio = 0.1
damping_ratio = [0.005, 0.5]
tuning_hz = [35.0, 45.0]

[[load_cases]]
forces = [{ dof = "w10", amplitude_N = 1.0, phase_deg = 0.0 }]
frequencies_hz = [20.0, 40.0]

[[outputs]]
dof = "w10"
weight = 1.0
[[outputs]]
dof = "w6"
weight = 0.5

[solver]
methods = ["ipopt"]
"""


def test_study_designs_accelerations_end_to_end(tmp_path):
    import json
    import os
    import subprocess
    import sys

    from test_one_engine import modal_response

    path = tmp_path / "beam_modal_acceleration.toml"
    path.write_text(STUDY)
    run = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path), "--json"],
        capture_output=True,
        text=True,
        env=os.environ | {"OPENBLAS_NUM_THREADS": "1"},
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    res = json.loads(run.stdout)
    assert res["output_quantity"] == "acceleration"
    assert "acceleration" in res["objective_measures"]  # the text output says what it is
    sol = res["solutions"]["ipopt"]
    assert sol["success"], sol["status"]
    host = ao.load_study(path).host
    absorbers = [
        ao.Absorber(a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"])
        for a in sol["absorbers"]
    ]
    f1 = float(host.frequencies_hz[0])
    k_ref = (TWO_PI * f1) ** 2 * host.reference_mass

    def curve(f):  # max over the weighted outputs of (f/f1)^2 |x| k_ref / |F|
        x, _ = modal_response(host, absorbers, ["w10", "w6"], {"w10": 1.0}, f, ["w10", "w6"])
        return max(1.0 * abs(x[0]), 0.5 * abs(x[1])) * (f / f1) ** 2 * k_ref

    f = np.linspace(10.0, 60.0, 5001)
    y = np.array([curve(x) for x in f])
    j = int(np.argmax(y))
    r = scipy.optimize.minimize_scalar(
        lambda x: -curve(x),
        bounds=(f[max(j - 1, 0)], f[min(j + 1, 5000)]),
        method="bounded",
        options={"xatol": 1e-9},
    )
    assert sol["objective"] == pytest.approx(max(-r.fun, y.max()), rel=1e-6)
    # the displacement design is another design: the quantity changed the optimum
    disp = ao.load_study(path)
    prob = disp.problem()
    prob.set_outputs(dict(prob.outputs))
    d = prob.solve("ipopt")
    assert abs(d.absorbers[0].tuning_hz - absorbers[0].tuning_hz) > 1e-3


def test_the_design_output_says_what_a_one_dof_objective_measures(capsys):
    import json

    from absorber_opt.cli import main

    assert main(["design", "footbridge_acceleration", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["objective_measures"].startswith("dimensionless acceleration of the host")
    assert main(["design", "beam_absorbers", "--json"]) == 0
    assert "objective_measures" not in json.loads(capsys.readouterr().out)
