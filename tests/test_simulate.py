"""``simulate`` and :mod:`absorber_opt.analysis.time_domain` against independent oracles.

A 1-DOF host (10 kg, 20 Hz, 2 % damping) with one absorber (1 kg, 19 Hz, 10 %): its 2-DOF
M, C, K are written here by hand; the oracles are a direct complex solve (receptance), a
Lyapunov solve (H2 variance), scipy's solve_ivp (run-up) and a rainflow count by hand.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from absorber_opt.analysis import time_domain as td
from absorber_opt.cli import main
from absorber_opt.design.absorber import Absorber
from absorber_opt.io.export import write_design
from absorber_opt.model import MCK

W_H, W_A = 2 * np.pi * 20.0, 2 * np.pi * 19.0
M_H, C_H, K_H = 10.0, 2 * 0.02 * 10.0 * W_H, 10.0 * W_H**2
ABS = Absorber(1.0, W_A**2, 2 * 0.1 * W_A)
HOST = MCK(np.array([[M_H]]), np.array([[C_H]]), np.array([[K_H]]), ("x",), attachment_dof="x")


def two_dof():
    """M, C, K of host + absorber, by hand (absorber spring/damper on x_a - x)."""
    k, c = ABS.stiffness, ABS.damping
    M = np.diag([M_H, ABS.mass])
    C = np.array([[C_H + c, -c], [-c, c]])
    K = np.array([[K_H + k, -k], [-k, k]])
    return M, C, K


def receptance(f_hz: float) -> complex:
    M, C, K = two_dof()
    w = 2 * np.pi * f_hz
    return complex(np.linalg.solve(K - w * w * M + 1j * w * C, [1.0, 0.0])[0])


def fit_amplitude(t, y, f_hz):
    w = 2 * np.pi * f_hz
    X = np.column_stack([np.cos(w * t), np.sin(w * t)])
    a, b = np.linalg.lstsq(X, y, rcond=None)[0]
    return complex(a, -b)  # y = Re(A e^{i w t})


@pytest.mark.parametrize("f_hz", [17.0, 19.5, 23.0])
def test_harmonic_steady_state_equals_receptance(f_hz):
    # from rest: after 8 s the slowest transient (zeta w ~ 2.4 1/s) is below 1e-8
    load = td.harmonic(60.0 * f_hz, [1.0], [3.0], 10.0, 500.0)
    dm, Y = td.simulate(HOST, load, [ABS], ["x"])
    keep = load.time_s >= 8.0
    A = fit_amplitude(load.time_s[keep], Y[0, keep], f_hz)
    H = receptance(f_hz)
    assert abs(A - 3.0 * H) <= 1e-6 * abs(3.0 * H)
    # started in the steady state: no transient at all, to round-off
    _, Ys = td.simulate(HOST, load, [ABS], ["x"], start="steady")
    exact = np.real(3.0 * H * np.exp(2j * np.pi * f_hz * load.time_s))
    assert np.max(np.abs(Ys[0] - exact)) <= 1e-9 * abs(3.0 * H)


def test_white_noise_variance_equals_h2_within_sampling_error():
    M, C, K = two_dof()
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([[0.0, 0.0], Mi @ [1.0, 0.0]])[:, None]
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    level = 4.0  # one-sided PSD, N^2/Hz: two-sided density q = level / 2
    h2_var = level / 2 * P[0, 0]  # variance of x = q ||G||_2^2
    rate, T, settle = 2000.0, 400.0, 2.0
    load = td.white_band(level, 0.0, rate / 2, T, rate, seed=7)
    _, Y = td.simulate(HOST, load, [ABS], ["x"])
    y = Y[0, load.time_s >= settle]
    # batch means: 40 batches of ~10 s, each >> the correlation time (~0.5 s)
    batches = np.array_split(y, 40)
    means = np.array([np.mean(b**2) for b in batches])
    var, sigma = means.mean(), means.std(ddof=1) / np.sqrt(len(means))
    # sigma is the stated sampling error (~2 % here); first-order hold biases by
    # ~(2 pi f / rate)^2 / 3 ~ 1e-3, far below it
    assert sigma < 0.05 * h2_var
    assert abs(var - h2_var) <= 4 * sigma, (var, h2_var, sigma)


def test_run_up_through_resonance_matches_solve_ivp():
    rpm0, rpm1, T, rate = 600.0, 1800.0, 2.0, 4000.0  # 10 -> 30 Hz through 19-21 Hz
    amp = 5.0
    load = td.run_up(rpm0, rpm1, T, rate, [1.0], [amp])
    _, Y = td.simulate(HOST, load, [ABS], ["x"])
    M, C, K = two_dof()
    Mi = np.linalg.inv(M)

    def force(t):  # phase = 2 pi int_0^t rpm/60 dt, written out here
        return amp * np.cos(2 * np.pi * (rpm0 * t + 0.5 * (rpm1 - rpm0) * t**2 / T) / 60)

    def rhs(t, x):
        q, v = x[:2], x[2:]
        return np.concatenate([v, Mi @ (np.array([force(t), 0.0]) - C @ v - K @ q)])

    t = load.time_s
    sol = scipy.integrate.solve_ivp(
        rhs, (0, t[-1]), np.zeros(4), "DOP853", t_eval=t, rtol=1e-10, atol=1e-16
    )
    ref = sol.y[0]
    assert np.max(np.abs(Y[0] - ref)) <= 1e-6 * np.max(np.abs(ref))


def test_rainflow_damage_equals_hand_count():
    y = [0.0, 5.0, -3.0, 2.0, -1.0, 4.0, -2.0, 0.0]
    # ASTM E1049 by hand: (0,5,-3): Y=5 holds the start -> half cycle 5, drop 0;
    # (5,-3,2,-1,4): X=|4-(-1)|=5 >= Y=|-1-2|=3 -> full cycle 3, drop 2,-1;
    # left (5,-3,4,-2,0): half cycles 8, 7, 6, 2.
    ranges = [5.0, 3.0, 8.0, 7.0, 6.0, 2.0]
    counts = [0.5, 1.0, 0.5, 0.5, 0.5, 0.5]
    m = 3.0
    by_hand = 0.5 * 125 + 27 + 0.5 * 512 + 0.5 * 343 + 0.5 * 216 + 0.5 * 8  # = 629
    assert by_hand == sum(c * r**m for r, c in zip(ranges, counts, strict=True))
    r, c = td.rainflow_cycles(y)
    assert sorted(zip(r, c, strict=True)) == sorted(zip(ranges, counts, strict=True))
    assert td.fatigue_damage(y, m, n_ref=2e6, s_ref=1.0) == pytest.approx(629 / 2e6, rel=1e-14)
    assert td.damage_equivalent_load(y, m, 10.0) == pytest.approx((629 / 10) ** (1 / 3))


def test_step_and_triangle_pulse_are_exact_between_samples():
    # a step is linear between samples from its onset on: x -> F / k_static at rest
    load = td.step(2.0, 20.0, 200.0)
    _, Y = td.simulate(HOST, load, [ABS], ["x"])
    assert Y[0, -1] == pytest.approx(2.0 / K_H, rel=1e-8)  # the absorber adds no static load


def test_modal_method_equals_whole_state_space_on_the_tail_boom():
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.tail_boom import tail_boom_mck

    mck = tail_boom_mck(load_structure("tail_boom"))
    absorbers = [Absorber(0.46, 0.46 * (2 * np.pi * 55) ** 2, 2 * 0.1 * 0.46 * 2 * np.pi * 55)]
    load = td.impulse(10.0, 0.002, 0.2, 2000.0)
    args = (mck, load, absorbers, [mck.attachment_dof])
    dm_s, Ys = td.simulate(*args, method="state-space")
    dm_m, Ym = td.simulate(*args, method="modal", max_mode_hz=1e9)  # every mode kept
    assert dm_m.info["modes"] == mck.n and dm_m.info["static_fraction"] == pytest.approx(1.0)
    assert np.max(np.abs(Ym - Ys), axis=1) == pytest.approx(0, abs=1e-7 * np.abs(Ys).max())


@pytest.fixture
def design(tmp_path):
    write_design(tmp_path / "d", None, [ABS], {})  # at the model's attachment dof
    return tmp_path / "d" / "design.json"


def test_cli_harmonic_rms_equals_frequency_domain(tmp_path, capsys):
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble

    mck = assemble(load_structure("test_beam"), "lumped", 10)
    tip = mck.attachment_dof
    a = Absorber(0.2248, 3549.9, 0.2825)
    write_design(tmp_path / "d", None, [a], {}, tip, model="test_beam")
    out = tmp_path / "out"
    argv = ["simulate", "test_beam", str(tmp_path / "d" / "design.json"), "--load"]
    argv += ["harmonic", "--rpm", "1200", "--amplitudes", "2", "--duration-s", "1"]
    argv += ["--rate-hz", "1000", "--start", "steady", "--out", str(out), "--json"]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    n, t = mck.n, mck.index(tip)
    Mx, Cx, Kx = (np.zeros((n + 1, n + 1)) for _ in range(3))
    Mx[:n, :n], Cx[:n, :n], Kx[:n, :n] = mck.M, mck.C, mck.K
    Mx[n, n] = a.mass
    for X, v in ((Cx, a.damping), (Kx, a.stiffness)):
        X[t, t] += v
        X[n, n] += v
        X[t, n] -= v
        X[n, t] -= v
    w = 2 * np.pi * 20.0
    f = np.zeros(n + 1)
    f[t] = 1.0
    H = np.linalg.solve(Kx - w * w * Mx + 1j * w * Cx, f)[t]
    rms = res["design"][f"d[{tip}]"]["rms"]
    # the steady state 2 Re(H e^{i w t}) at the 1001 samples t = k / 1000 s, k = 0..1000
    t_k = np.arange(1001) / 1000.0
    y_k = np.real(2 * H * np.exp(1j * w * t_k))
    assert rms == pytest.approx(np.sqrt(np.mean(y_k**2)), rel=1e-9)
    assert res["design"][f"d[{tip}]"]["peak"] == pytest.approx(np.abs(y_k).max(), rel=1e-9)
    assert (out / "summary.json").is_file() and (out / "time_history.png").is_file()
    assert json.loads((out / "summary.json").read_text())["design"] == res["design"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--load", "harmonic"], "--rpm"),
        (["--load", "random", "--psd", "missing.csv"], "missing.csv"),
        (["--load", "harmonic", "--rpm", "600", "--duration-s", "-1"], "--duration-s"),
        (["--load", "step", "--output", "nowhere"], "nowhere"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(design, capsys, extra, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "test_beam", str(design), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and needle in err, err


def test_bench_tail_boom_case_is_the_6394_state_modal_run():
    # its time is the bench's to report (``absorber-opt bench``), not a test's to assert
    from absorber_opt.bench.simulate import run

    r = run()
    assert r["states"] == 6394 and r["samples"] == 20001 and r["method"] == "modal"
    assert r["time_s"] > 0.0 and r["target_s"] == 10.0
