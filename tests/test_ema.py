"""Modal identification of measured FRFs (absorber_opt.analysis.ema) on known systems.

Oracle: a 3-DOF spring-mass chain with modal damping written here (eigen-solution by
scipy, FRFs by modal superposition). Its records are the exact steady-state response
to a periodic multisine force (force and responses built line by line from the modal
FRFs and inverse-FFT'd, so there is no transient and no leakage), plus 2 % white noise
on every channel; pyFRF estimates H1 with one period per segment and no window, then
LSCF/LSFD (sdypy-EMA) and the half-power method identify the same FRFs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import eigh

from absorber_opt.analysis.ema import (
    comparison_table,
    identified_host,
    identify_half_power,
    identify_lscf,
    plot_stabilisation,
    table_text,
)
from absorber_opt.analysis.frf_estimation import estimate_frf
from absorber_opt.analysis.identification import half_power_damping, mac
from absorber_opt.analysis.records import Channel, Records
from absorber_opt.monitoring.signals import TimeSeries

pytestmark = pytest.mark.lab  # pyFRF and sdypy-EMA (tests/conftest.py)

TWO_PI = 2 * np.pi
ROOT = Path(__file__).resolve().parents[1]
ZETA = np.array([0.02, 0.015, 0.01])
DRIVE = 2  # force and driving-point response at the chain's free end


def chain():
    """M, K of a 3-mass chain fixed at one end; undamped modes (mass-normalised)."""
    M = np.diag([1.0, 1.5, 0.8])
    K = 4.0e4 * np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    w2, phi = eigh(K, M)
    return M, K, np.sqrt(w2), phi


def receptance(f_hz, w, phi, zeta=ZETA, p=DRIVE):
    """Column p of the receptance matrix by modal superposition, (3, n_f), m/N."""
    om = TWO_PI * np.asarray(f_hz)
    return sum(
        np.outer(phi[:, r] * phi[p, r], 1 / (w[r] ** 2 - om**2 + 2j * zeta[r] * w[r] * om))
        for r in range(len(w))
    )


def multisine_records(noise=0.02, fs=256.0, period_s=16.0, periods=8, f_max=100.0, seed=3):
    """Exact steady-state records of the chain under a periodic multisine, plus noise."""
    _, _, w, phi = chain()
    n = int(fs * period_s)
    f = np.fft.rfftfreq(n, 1 / fs)
    rng = np.random.default_rng(seed)
    F = np.zeros(f.size, complex)
    lines = (f > 0) & (f <= f_max)
    F[lines] = np.exp(2j * np.pi * rng.random(lines.sum()))  # flat, random phases
    X = receptance(f, w, phi) * F
    sig = {"force": np.tile(np.fft.irfft(F, n), periods)}
    for j in range(3):
        sig[f"x{j + 1}"] = np.tile(np.fft.irfft(X[j], n), periods)
    for k, v in sig.items():
        sig[k] = v + noise * np.std(v) * rng.standard_normal(v.size)
    chans = {"force": Channel("force", "force", "N", DRIVE + 1, 3)}
    for j in range(3):
        chans[f"x{j + 1}"] = Channel(f"x{j + 1}", "displacement", "m", j + 1, 3)
    t = np.arange(n * periods) / fs
    return Records(TimeSeries(t, fs, sig, "chain.uff"), chans)


@pytest.fixture(scope="module")
def measured():
    rec = multisine_records()
    frf = estimate_frf(rec, "force", segment_s=16.0, window="none", overlap=0.0)
    return rec, frf, identify_lscf(frf), identify_half_power(frf)


def test_lscf_meets_issue_14_tolerances(measured):
    _, frf, lscf, _ = measured
    _, _, w, phi = chain()
    fn = w / TWO_PI
    assert frf.driving_point == DRIVE and frf.form == "receptance"
    assert lscf.n_modes == 3
    assert np.all(np.abs(lscf.frequencies_hz / fn - 1) < 0.002)  # issue 14: 0.2 %
    assert np.all(np.abs(lscf.damping_ratios / ZETA - 1) < 0.10)  # issue 14: 10 %
    assert np.all(np.diag(mac(lscf.shapes, phi)) > 0.99)  # issue 14: MAC > 0.99
    # mass normalisation through the driving point: phi_j phi_p recovered with its scale,
    # to the noise level (2 % per channel, 8 averages: a few per mille on a residue)
    assert lscf.mass_normalised
    signs = np.sign(lscf.shapes[DRIVE] * phi[DRIVE])
    assert np.allclose(lscf.shapes * signs, phi, rtol=0.02, atol=0.02 * np.abs(phi).max())


def test_half_power_beside_lscf_on_the_same_frfs(measured):
    _, frf, lscf, hp = measured
    _, _, w, phi = chain()
    rows = comparison_table([lscf, hp], w / TWO_PI, phi)
    assert [r["mode"] for r in rows] == [1, 2, 3]
    for key in ("lscf_frequency_hz", "half_power_damping_ratio", "half_power_mac_model"):
        assert all(key in r for r in rows)
    assert "half_power zeta" in table_text(rows)
    # oracle for the half-power columns: the same method on the exact driving-point FRF,
    # sampled finely (its own bias from neighbouring modes is then the same). On
    # noise-free records the pipeline (pyFRF, receptance, peaks, band) reproduces it to
    # the line spacing's error; on the noisy ones a parabola through three noisy samples
    # moves by about a line and the bandwidth by several per cent (the reason the field
    # uses LSCF), so the noisy columns are held to a line and 15 % only
    f = np.linspace(1.0, 100.0, 200001)
    exact_f, exact_zeta = half_power_damping(f, receptance(f, w, phi)[DRIVE])
    clean = estimate_frf(
        multisine_records(noise=0.0), "force", segment_s=16.0, window="none", overlap=0.0
    )
    hp0 = identify_half_power(clean, band_hz=(1.0, 99.0))  # no force above 100 Hz
    df = np.diff(frf.frequencies_hz)[0]
    assert np.allclose(hp0.frequencies_hz, exact_f, atol=0.05 * df)
    assert np.allclose(hp0.damping_ratios, exact_zeta, rtol=0.01)
    assert np.allclose(hp.frequencies_hz, exact_f, atol=1.5 * df)
    assert np.allclose(hp.damping_ratios, exact_zeta, rtol=0.15)
    assert hp.rayleigh is not None and np.all(np.diag(mac(hp.shapes, phi)) > 0.99)


def test_design_on_identified_host_within_2_percent_of_true_host(measured):
    from absorber_opt.design import DesignProblem, Host, h2

    _, _, lscf, _ = measured
    _, _, w, phi = chain()
    # the true 1-DOF host of mode 1 at the driving point, from the eigen-solution here
    m1 = 1 / phi[DRIVE, 0] ** 2
    true = Host(m1, w[0] ** 2 * m1, 2 * ZETA[0] * w[0] * m1)
    ident = identified_host(lscf, 0)
    assert ident.mass == pytest.approx(true.mass, rel=0.02)
    f1 = w[0] / TWO_PI
    objective = h2()  # white-noise mean square (exact, Lyapunov): a fast solve

    def design(host):
        prob = DesignProblem(host)
        prob.add_absorber(
            mass_ratio=0.05, damping_ratio=(0.01, 0.4), tuning_hz=(0.8 * f1, 1.2 * f1)
        )
        prob.minimize(objective)
        sol = prob.solve("ipopt")
        assert sol.success
        return sol

    on_true, on_ident = design(true), design(ident)
    assert on_ident.objective == pytest.approx(on_true.objective, rel=0.02)  # issue 14
    # and the identified design (kg, N/m, N s/m) performs on the true host within 2 %
    assert objective.value(true, on_ident.absorbers) == pytest.approx(on_true.objective, rel=0.02)


def true_chain_with_absorber(m_a, k_a, c_a, at, f_hz, p=DRIVE):
    """x_p / F_p (m/N) of the chain (modal damping ZETA) with an absorber at dof ``at``, by
    direct solves of the 4-DOF M, C, K."""
    M, K, w, phi = chain()
    Minv_phi = M @ phi  # C = M phi diag(2 zeta w) phi^T M for mass-normalised phi
    C = Minv_phi @ np.diag(2 * ZETA * w) @ Minv_phi.T
    Mt, Ct, Kt = (np.zeros((4, 4)) for _ in range(3))
    Mt[:3, :3], Ct[:3, :3], Kt[:3, :3] = M, C, K
    Mt[3, 3] = m_a
    for A, v in ((Ct, c_a), (Kt, k_a)):
        A[np.ix_([at, 3], [at, 3])] += v * np.array([[1, -1], [-1, 1]])
    out = []
    for om in TWO_PI * np.atleast_1d(f_hz):
        b = np.zeros(4)
        b[p] = 1.0
        out.append(np.linalg.solve(Kt - om**2 * Mt + 1j * om * Ct, b)[p])
    return np.array(out)


def test_identified_modes_are_a_multi_mode_host(measured):
    from absorber_opt.design import DesignProblem
    from absorber_opt.design.modal_host import modes_host
    from absorber_opt.errors import InputError

    _, frf, lscf, hp = measured
    model = lscf.modal_model()
    assert model.dofs == ("x1", "x2", "x3") and model.attachment_dof == "x3"
    host = modes_host(model, ["x1", "x2", "x3"])
    assert host.n_modes == 3 and not host.residual.any()  # every identified mode retained
    _, _, w, phi = chain()
    f = np.linspace(5.0, 60.0, 400)
    true = receptance(f, w, phi)
    np.testing.assert_allclose(
        host.receptance(f, ["x1", "x2", "x3"], ["x3"])[:, 0],
        true,
        rtol=0.05,
        atol=0.03 * abs(true).max(),
    )
    # a design on all three identified modes, valued on the true chain by direct solves
    f1 = w[0] / TWO_PI
    prob = DesignProblem(host)
    prob.add_absorber(
        "x3", mass_ratio=0.05, damping_ratio=(0.01, 0.4), tuning_hz=(0.8 * f1, 1.2 * f1)
    )
    prob.add_load_case({"x3": 1.0}, [f1])
    prob.minimize("drive")
    sol = prob.solve("ipopt")
    assert sol.success
    (a,) = sol.absorbers
    x = true_chain_with_absorber(a.mass, a.stiffness, a.damping, DRIVE, f1)
    assert sol.objective == pytest.approx(abs(x[0]) * host.reference_stiffness, rel=0.03)
    # half-power shapes are unit-norm: no mass, so no modal model (one line)
    with pytest.raises(InputError, match="not mass-normalised") as err:
        hp.modal_model()
    assert "\n" not in str(err.value)


def test_sdypy_default_window_is_why_f_window_is_chosen(measured):
    # sdypy-EMA's default f_window (50 Hz) averages stable poles from 0 Hz to 38 Hz for
    # the 13.7 Hz mode: the pick is off the mode (or lands on a spurious pole)
    _, frf, lscf, _ = measured
    from absorber_opt.errors import SolveError

    try:
        wide = identify_lscf(frf, f_window_hz=50.0)
    except SolveError:
        return
    assert abs(wide.frequencies_hz[0] / lscf.frequencies_hz[0] - 1) > 0.002


def test_stabilisation_chart_is_written(measured, tmp_path):
    _, frf, lscf, _ = measured
    chart = lscf.stabilisation
    assert chart.orders[-1] == 2 * lscf.options["max_order"]
    # each picked pole is stable: within the chart's frequency tolerance of a stable pole
    # at its order or the next (sdypy-EMA picks from the order before the stable one)
    from absorber_opt.analysis.ema import STABLE_FREQUENCY

    for r, k in enumerate(chart.picked_order_index):
        near = np.concatenate(chart.stable_frequencies_hz[k : k + 2]) / lscf.frequencies_hz[r]
        assert np.min(np.abs(near - 1)) < STABLE_FREQUENCY
    out = plot_stabilisation(lscf, frf, tmp_path / "stab.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_identify_cli_in_process(measured, tmp_path, capsys):
    from absorber_opt.cli import main

    _, frf, lscf, _ = measured
    path = frf.write_uff(tmp_path / "chain_frf.uff", binary=True)
    assert main(["identify", str(path), "--json", "--method", "half-power"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["method"] == "half-power" and len(d["modes"]) == 3
    assert d["rayleigh"]["alpha_per_s"] is not None
    assert main(["identify", str(path), "--modes", "1"]) == 0
    out = capsys.readouterr().out
    assert "lscf f (Hz)" in out and "modal masses at x3" in out


@pytest.mark.slow
def test_identify_cli_json_on_written_uff(measured, tmp_path):
    _, frf, lscf, _ = measured
    path = frf.write_uff(tmp_path / "chain_frf.uff")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "absorber_opt",
            "identify",
            str(path),
            "--compare",
            "--json",
            "--plot",
            str(tmp_path / "stab.png"),
            "--band",
            *map(str, lscf.band_hz),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={
            "PYTHONPATH": str(ROOT),
            "MPLBACKEND": "Agg",
            "OPENBLAS_NUM_THREADS": "1",
            "PATH": "/usr/bin:/bin",
        },
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["method"] == "lscf" and len(d["modes"]) == 3
    for m, f, z in zip(d["modes"], lscf.frequencies_hz, lscf.damping_ratios, strict=True):
        # the file round trip (double precision) leaves the identification as it was (the
        # band given: a file carries no excitation PSD, its default band is the coherence's)
        assert m["frequency_hz"] == pytest.approx(f, rel=1e-6)
        assert m["damping_ratio"] == pytest.approx(z, rel=1e-4)
        assert set(m["shape"]) == {"x1", "x2", "x3"}
    assert d["other_method"]["method"] == "half-power"
    assert len(d["comparison"]) == 3
    assert (tmp_path / "stab.png").stat().st_size > 0


def test_identify_cli_on_csv_time_records_with_named_driving_point(tmp_path, capsys):
    from absorber_opt.cli import main

    rec = multisine_records(periods=4)
    cols = ["force", "x1", "x2", "x3"]
    rows = np.column_stack([rec.series.time_s] + [rec.column(c) for c in cols])
    path = tmp_path / "chain.csv"
    np.savetxt(path, rows, delimiter=",", header="time_s," + ",".join(cols), comments="")
    args = [
        "identify",
        str(path),
        "--input",
        "force",
        "--window",
        "none",
        "--segment",
        "16",
        "--overlap",
        "0",
        "--form",
        "receptance",
        "--driving-point",
        "x3",
        "--json",
    ]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    _, _, w, phi = chain()
    assert d["frf"]["averages"] == 4 and d["driving_point"] == "x3"
    for m, f, true_mass in zip(d["modes"], w / TWO_PI, 1 / phi[DRIVE] ** 2, strict=True):
        assert m["frequency_hz"] == pytest.approx(f, rel=0.002)
        assert m["modal_mass_kg"] == pytest.approx(true_mass, rel=0.03)


def test_identify_design_refuses_a_modal_study_in_one_line(measured, tmp_path, capsys):
    # a modal study's points are FE dofs (n24.uy), not the measured points: a refusal, not
    # the internal error (AttributeError) it was
    from absorber_opt.cli import main

    _, frf, _, _ = measured
    path = frf.write_uff(tmp_path / "chain_frf.uff", binary=True)
    assert main(["identify", str(path), "--design", "tail_boom_modal"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tail_boom_modal" in err[0] and "--write-modes" in err[0], err
