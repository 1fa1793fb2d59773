"""Hub force estimation from absorber responses (absorber_opt.monitoring.force_estimation).

Oracle: synthetic absorber records generated here from known forces through the closed-form
absorber responses of the thesis's 3-DOF system (Eqs. 4.2.2-2 and 4.2.2-3, host + two
absorbers), plus white noise. The estimate must recover the known forces within its stated
uncertainty (Monte-Carlo coverage), exactly without noise, and its uncertainty must shrink
as 1/sqrt(record length).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from absorber_opt.errors import InputError
from absorber_opt.monitoring.force_estimation import estimate_forces, estimate_from_record
from absorber_opt.monitoring.signals import TimeSeries, read_csv

# 1-DOF effective host and two absorbers tuned near 20 and 40 Hz (kg, N/m, N s/m)
M, K, C = 2.0, 2.0 * (2 * math.pi * 55.0) ** 2, 30.0
ABS = [(0.46, 7292.4, 0.58), (0.54, 34278.0, 1.36)]
RPM = 1200.0
F_TRUE = np.array([3.0 * np.exp(0.7j), 1.2 * np.exp(-2.0j)])  # N at 1/rev, 2/rev


def thesis_absorber_receptance(f_hz):
    """X_a1/F and X_a2/F from Eqs. 4.2.2-2/3 (force on the host), m/N."""
    (m1, k1, c1), (m2, k2, c2) = ABS
    out = np.empty((2, len(f_hz)), complex)
    for i, f in enumerate(f_hz):
        w = 2 * math.pi * f
        Mm = np.diag([M, m1, m2])
        Kk = np.array([[K + k1 + k2, -k1, -k2], [-k1, k1, 0], [-k2, 0, k2]])
        Cc = np.array([[C + c1 + c2, -c1, -c2], [-c1, c1, 0], [-c2, 0, c2]])
        delta = np.linalg.det(-(w**2) * Mm + 1j * w * Cc + Kk)
        d1 = -(w**2) * m1 + 1j * w * c1 + k1
        d2 = -(w**2) * m2 + 1j * w * c2 + k2
        out[0, i] = (1j * c1 * w + k1) * d2 / delta
        out[1, i] = (1j * c2 * w + k2) * d1 / delta
    return out


F_HZ = np.array([RPM / 60, 2 * RPM / 60])
H = thesis_absorber_receptance(F_HZ)


def _record(duration, fs=400.0, noise=0.0, rng=None, scale=1.0):
    t = np.arange(int(duration * fs)) / fs
    Y = np.zeros((2, len(t)))
    for k in range(2):
        Y += np.real(np.outer(H[:, k] * F_TRUE[k], np.exp(2j * np.pi * F_HZ[k] * t)))
    Y += np.array([[1e-5], [-2e-5]])  # static offsets (mean force, sensor bias)
    if noise:
        # noise relative to each channel's size, as from two different sensors
        Y += rng.normal(0, 1, Y.shape) * noise * np.std(Y, axis=1, keepdims=True) * scale
    return t, Y


def test_noise_free_recovery_is_exact():
    t, Y = _record(1.5)
    est = estimate_forces(t, Y, H, F_HZ)
    np.testing.assert_allclose(est.phasors_N, F_TRUE, rtol=1e-8)


def test_noisy_estimate_within_uncertainty_and_coverage():
    rng = np.random.default_rng(7)
    inside, z = 0, []
    n = 120
    for _ in range(n):
        t, Y = _record(1.0, noise=0.3, rng=rng)
        est = estimate_forces(t, Y, H, F_HZ)
        err = est.amplitudes_N - np.abs(F_TRUE)
        z.append(err / est.amplitude_std_N)
        inside += np.all(np.abs(err) < 3 * est.amplitude_std_N)
    z = np.array(z)
    assert inside / n > 0.95
    # the stated std is the real scatter: standardised errors have unit spread
    assert np.std(z[:, 0]) == pytest.approx(1.0, abs=0.2)
    assert np.std(z[:, 1]) == pytest.approx(1.0, abs=0.2)


def test_uncertainty_shrinks_with_record_length():
    rng = np.random.default_rng(3)
    std = {}
    for T in (1.0, 4.0):
        s = []
        for _ in range(10):
            t, Y = _record(T, noise=0.3, rng=rng)
            s.append(estimate_forces(t, Y, H, F_HZ).amplitude_std_N)
        std[T] = np.mean(s, axis=0)
    # white noise: std ~ 1/sqrt(N), so 4x the record halves it
    np.testing.assert_allclose(std[4.0] / std[1.0], 0.5, rtol=0.15)


def test_wrong_transfer_functions_show_in_consistency():
    rng = np.random.default_rng(5)
    t, Y = _record(2.0, noise=0.05, rng=rng)
    good = estimate_forces(t, Y, H, F_HZ)
    bad = estimate_forces(t, Y, H[::-1], F_HZ)  # absorbers swapped
    assert good.consistency == pytest.approx(1.0, abs=0.2)
    assert bad.consistency > 10.0


def test_model_p_value_is_uniform_for_the_right_model_and_rejects_a_wrong_one():
    # right model, white noise: the p-value of the misfit test is uniform on (0, 1), so
    # about 10 % of records fall below 0.1 (binomial std over 200 records: 2.1 %)
    rng = np.random.default_rng(12)
    p = np.array(
        [
            estimate_forces(*_record(0.5, noise=0.3, rng=rng), H, F_HZ).model_p_value
            for _ in range(200)
        ]
    )
    assert 0.1 - 3 * 0.021 < np.mean(p < 0.1) < 0.1 + 3 * 0.021
    assert 0.5 - 3 * 0.035 < np.mean(p < 0.5) < 0.5 + 3 * 0.035
    # the CLI's rejection rule (p < 1e-3, excess above 18.5 for 4 degrees of freedom):
    # absorbers swapped, and channel 2's transfer function only 5 % off in gain, which
    # the reduced chi-square hardly shows (1.02)
    from absorber_opt.cli.estimate_force import MODEL_REJECT_P

    t, Y = _record(2.0, noise=0.05, rng=rng)
    assert estimate_forces(t, Y, H[::-1], F_HZ).model_p_value < MODEL_REJECT_P
    wrong = estimate_forces(t, Y, H * np.array([[1.0], [1.05]]), F_HZ)
    assert wrong.consistency < 1.05
    assert wrong.model_p_value < MODEL_REJECT_P
    # one channel: nothing to test
    assert estimate_forces(t, Y[:1], H[:1], F_HZ).model_p_value is None


def test_from_csv_acceleration_and_bad_input(tmp_path):
    rng = np.random.default_rng(11)
    t, Y = _record(2.0, fs=500.0)
    w = 2 * np.pi * F_HZ
    # accelerations: a = -w^2 x per harmonic (offsets vanish)
    A = np.zeros_like(Y)
    for k in range(2):
        A += np.real(np.outer(-(w[k] ** 2) * H[:, k] * F_TRUE[k], np.exp(1j * w[k] * t)))
    A += rng.normal(0, 0.01 * np.std(A), A.shape)
    p = tmp_path / "acc.csv"
    rows = ["time_s,absorber1,absorber2"] + [
        f"{ti:.8f},{a1:.10g},{a2:.10g}" for ti, a1, a2 in zip(t, A[0], A[1], strict=True)
    ]
    p.write_text("\n".join(rows) + "\n")
    series = read_csv(p)
    est = estimate_from_record(
        series,
        RPM,
        lambda f: thesis_absorber_receptance(f) * -((2 * np.pi * np.asarray(f)) ** 2),
        quantity="acceleration",
    )
    err = np.abs(est.amplitudes_N - np.abs(F_TRUE))
    assert np.all(err < 4 * est.amplitude_std_N)
    assert np.all(est.amplitude_std_N < 0.05 * np.abs(F_TRUE))
    with pytest.raises(InputError, match="column 'absorber3' missing"):
        estimate_from_record(
            series, RPM, thesis_absorber_receptance, columns=("absorber1", "absorber3")
        )
    slow = TimeSeries(t[::5], 100.0, {c: series.column(c)[::5] for c in series.columns}, "s.csv")
    with pytest.raises(InputError, match="sampling rate 100 Hz too low for order 2"):
        estimate_from_record(slow, RPM, thesis_absorber_receptance)


# --------------------------------------------------------------------------- FE tail boom, CLI
THESIS_TB = ((0.4618, 7292.4, 0.5803), (0.5426, 34278.0, 1.3638))  # §4.2.5 (kg, N/m, N s/m)


def _fe_absorber_response(f_hz):
    """Absorber displacement per hub force on the FE boom, by the point-impedance route.

    Independent of the attached model: X_hub = H / (1 + H sum Z_j) with H the bare FE hub
    receptance, then X_j = X_hub (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w).
    """
    from absorber_opt.analysis import lti
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.tail_boom import tail_boom_mck

    mck = tail_boom_mck(load_structure("tail_boom"))
    hub = mck.attachment_dof
    w = 2 * np.pi * np.asarray(f_hz)
    h = np.asarray(lti.receptance(mck, f_hz, hub, [hub]))[0]
    T = [(k + 1j * c * w) / (k - m * w**2 + 1j * c * w) for m, k, c in THESIS_TB]
    Z = sum(-(w**2) * m * t for (m, _, _), t in zip(THESIS_TB, T, strict=True))
    x_hub = h / (1 + h * Z)
    return np.vstack([x_hub * t for t in T])


def test_cli_estimate_force_on_fe_tail_boom(tmp_path, capsys):
    import json

    from absorber_opt.cli import main

    rng = np.random.default_rng(2)
    fs, T = 500.0, 3.0
    t = np.arange(int(fs * T)) / fs
    f = np.array([20.0, 40.0])
    F = np.array([10.0 * np.exp(1j), 25.0 * np.exp(-0.5j)])
    H = _fe_absorber_response(f)
    Y = sum(np.real(np.outer(H[:, k] * F[k], np.exp(2j * np.pi * f[k] * t))) for k in range(2))
    Y += rng.normal(0, 0.02, Y.shape) * np.std(Y, axis=1, keepdims=True)
    p = tmp_path / "abs.csv"
    p.write_text(
        "time_s,absorber1,absorber2\n"
        + "".join(f"{a:.6f},{b:.10g},{c:.10g}\n" for a, b, c in zip(t, Y[0], Y[1], strict=True))
    )
    assert main(["estimate-force", str(p), "--rpm", "1200", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k, est in enumerate(out["forces"]):
        assert abs(est["amplitude_N"] - abs(F[k])) < 3 * est["amplitude_std_N"]
        assert est["amplitude_std_N"] < 0.01 * abs(F[k])
    # the same design given as a JSON file, in the `design --json` layout
    d = tmp_path / "design.json"
    absorbers = [
        {"mass_kg": m, "stiffness_N_per_m": k, "damping_Ns_per_m": c} for m, k, c in THESIS_TB
    ]
    d.write_text(json.dumps({"solutions": {"ipopt": {"absorbers": absorbers}}, "best": "ipopt"}))
    assert main(["estimate-force", str(p), "--rpm", "1200", "--design", str(d), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["forces"][0]["amplitude_N"] == pytest.approx(out["forces"][0]["amplitude_N"])
    # bad input: one line, exit 2
    q = tmp_path / "one.csv"
    q.write_text(
        "time_s,absorber1\n" + "".join(f"{a:.6f},{b:.10g}\n" for a, b in zip(t, Y[0], strict=True))
    )
    assert main(["estimate-force", str(q), "--rpm", "1200"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "one.csv" in err and "absorber2" in err
    assert main(["estimate-force", str(p), "--rpm", "1200", "--orders", "1,2,11"]) == 2
    assert "too low" in capsys.readouterr().err  # 220 Hz: below Nyquist (250 Hz), not the margin
    bad = tmp_path / "bad.json"
    bad.write_text('{"absorbers": [{"mass_kg": -1}]}')
    assert main(["estimate-force", str(p), "--rpm", "1200", "--design", str(bad)]) == 2
    assert "absorbers[0].mass_kg" in capsys.readouterr().err


def test_applications_study_runs(tmp_path):
    from thesis_case.applications import run

    res = run(tmp_path)
    for fig in res.figures:
        assert (tmp_path / fig.file).stat().st_size > 1000
    fe = next(t for t in res.tables if t.name == "force_estimation")
    nominal = [r for r in fe.rows if "detuned" not in r[0]]
    assert nominal and all(r[6] for r in nominal)  # within 2 std of the true force
    mon = next(t for t in res.tables if t.name == "monitor_exceedances")
    flagged = {(r[0].split()[0], r[1]) for r in mon.rows if r[4]}
    assert flagged == {("unbalance", "1/rev"), ("control", "b/rev")}


@pytest.mark.parametrize("scale", [0.5, 2.0, 1.3 * np.exp(0.4j)])
def test_common_scaling_of_transfer_functions_is_invisible(scale):
    # a hub-receptance error scales every absorber channel alike: the forces scale by
    # 1/scale and the fit cannot tell (documented limitation of the consistency check)
    rng = np.random.default_rng(9)
    t, Y = _record(1.0, noise=0.1, rng=rng)
    ref = estimate_forces(t, Y, H, F_HZ)
    est = estimate_forces(t, Y, H * scale, F_HZ)
    np.testing.assert_allclose(est.phasors_N, ref.phasors_N / scale, rtol=1e-8)
    assert est.consistency == pytest.approx(ref.consistency, rel=1e-8)


def test_exported_design_file_is_read_with_its_checks(tmp_path):
    # `design --export` writes design.json (format absorber_opt.design/1): estimate-force
    # must read it as the other commands do, refusing a hand-edited derived value
    import json

    from absorber_opt.cli.estimate_force import load_design
    from absorber_opt.design.absorber import Absorber
    from absorber_opt.io.export import write_design

    absorbers = [Absorber(m, k, c) for m, k, c in THESIS_TB]
    path = write_design(tmp_path / "out", None, absorbers)[0]
    assert load_design(path) == tuple(absorbers)
    doc = json.loads(path.read_text())
    doc["absorbers"][0]["tuning_hz"] = 99.0  # disagrees with sqrt(k/m)/2pi = 20 Hz
    bad = tmp_path / "edited.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"edited\.json: absorbers\[0\]\.tuning_hz"):
        load_design(bad)
