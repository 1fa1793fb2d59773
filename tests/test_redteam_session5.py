"""Regressions from the session-5 red-team trial, each against an oracle written here.

- a hysteretic absorber on an undamped host (imported modes are undamped) designs, and its
  hinf optimum is no worse than a differential-evolution + Nelder-Mead search on the 2-DOF
  receptance written here (it raised KeyError 'damping_ratio');
- the penalty method on a parallel inerter whose epigraph level it drives to 0 reports a
  design no worse than IPOPT's (it raised ZeroDivisionError).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

ROOT = Path(__file__).resolve().parents[1]
M_H, F_H = 20000.0, 2.0  # kg, Hz: the footbridge study's host
K_H = M_H * (2 * math.pi * F_H) ** 2
BAND = (1.6, 2.4)


def _design(tmp_path: Path, text: str) -> dict:
    path = tmp_path / "study.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path), "--json"],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _peak(link, m: float, zeta_h: float, band, quantity: str) -> float:
    """``max |H| k`` (times ``(w/w_h)^2`` for the acceleration) over the band: a grid and
    a bounded refinement of each of its maxima; host + absorber, link ``Y(w)``."""
    c_h = 2 * zeta_h * math.sqrt(K_H * M_H)

    def amp(f):
        w = 2 * math.pi * np.atleast_1d(f)
        y = link(w)
        d_a = y - m * w * w
        h = d_a / ((K_H - M_H * w * w + 1j * c_h * w + y) * d_a - y * y)
        g = (f / F_H) ** 2 if quantity == "acceleration" else 1.0
        return np.abs(h) * K_H * g

    f = np.linspace(*band, 4001)
    a = amp(f)
    best = max(a[0], a[-1])
    for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -amp(x)[0],
            bounds=(f[i - 1], f[i + 1]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        best = max(best, a[i], -r.fun)
    return float(best)


def test_a_hysteretic_absorber_designs_on_an_undamped_host(tmp_path):
    text = """
[host]
mass = 20000.0
stiffness = 3158273.4
damping_ratio = 0.0

[objective]
kind = "hinf"
band_hz = [1.6, 2.4]
output = "acceleration"

[[absorbers]]
device = "hysteretic"
mass_ratio = 0.02
loss_factor = [0.01, 1.0]
tuning_hz = [1.6, 2.4]

[solver]
methods = ["ipopt", "penalty"]
"""
    out = _design(tmp_path, text)
    m = 0.02 * M_H

    def peak(v):
        eta, ft = np.clip(v, [0.01, 1.6], [1.0, 2.4])
        k = m * (2 * math.pi * ft) ** 2
        return _peak(lambda w: k * (1 + 1j * eta) + 0 * w, m, 0.0, BAND, "acceleration")

    box = [(0.01, 1.0), BAND]
    de = scipy.optimize.differential_evolution(peak, box, seed=2, tol=1e-10, maxiter=200)
    nm = scipy.optimize.minimize(
        peak, de.x, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12}
    )
    search = min(de.fun, nm.fun)
    for method, s in out["solutions"].items():
        assert s["success"], (method, s["status"])
        a = s["absorbers"][0]
        k, eta = a["stiffness_N_per_m"], a["loss_factor"]
        mine = _peak(
            lambda w, k=k, eta=eta: k * (1 + 1j * eta) + 0 * w, m, 0.0, BAND, "acceleration"
        )
        assert abs(mine - s["objective"]) <= 1e-6 * mine  # its number is its design's peak
        assert s["objective"] <= search * (1 + 1e-6)


def test_the_penalty_method_designs_a_parallel_inerter_it_once_divided_by_zero(tmp_path):
    text = """
[host]
mass = 20000.0
stiffness = 3158273.4
damping_ratio = 0.005

[objective]
kind = "hinf"
band_hz = [1.0, 3.0]

[[absorbers]]
device = "parallel"
mass_ratio = 0.02
inertance_ratio = [0.0, 0.2]
damping_ratio = [0.01, 0.3]
tuning_hz = [1.6, 2.4]

[solver]
methods = ["ipopt", "penalty"]
"""
    out = _design(tmp_path, text)
    sols = out["solutions"]
    assert sols["penalty"]["success"] and sols["ipopt"]["success"]
    a = sols["penalty"]["absorbers"][0]
    k, c, b = a["stiffness_N_per_m"], a["damping_Ns_per_m"], a.get("inertance_kg", 0.0)
    mine = _peak(
        lambda w: k + 1j * c * w - b * w * w, 0.02 * M_H, 0.005, (1.0, 3.0), "displacement"
    )
    assert abs(mine - sols["penalty"]["objective"]) <= 1e-6 * mine
    assert sols["penalty"]["objective"] <= sols["ipopt"]["objective"] * (1 + 1e-5)


def test_a_robustness_scenario_keeps_the_device():
    # a scenario's absorbers are the design's with the scattered stiffness and damping:
    # its peak equals this file's 2-DOF peak with the inertance (or the loss factor
    # scattered as the damping) kept; before, every device came back as a plain TMD
    from absorber_opt.absorber import Absorber, Host
    from absorber_opt.design.objectives import hinf
    from absorber_opt.design.problem import DesignProblem
    from absorber_opt.design.tradeoffs import perturbed, scenario_value

    host = Host(M_H, K_H, 2 * 0.005 * math.sqrt(K_H * M_H))
    m = 0.02 * M_H
    prob = DesignProblem(host)
    prob.add_absorber(0.02, 0.1, BAND)
    prob.minimize(hinf(BAND))
    factors = np.array([1.0, 1.0, 1.05, 1.2])  # host, rpm, tuning, damping
    for a in (
        Absorber(m, 6.0e4, 800.0, device="tmdi", inertance=0.3 * m),
        Absorber(m, 6.0e4, 0.0, device="hysteretic", loss_factor=0.2),
        Absorber(m, 6.0e4, 800.0, device="parallel", inertance=0.1 * m),
    ):
        _, (b,) = perturbed(host, [a], factors)
        assert b.device == a.device and b.inertance == a.inertance
        k, c = a.stiffness * 1.05**2, a.damping * 1.05 * 1.2
        if a.device == "tmdi":
            link, inertia = (lambda w, k=k, c=c: k + 1j * c * w), m + a.inertance
        elif a.device == "parallel":
            link, inertia = (lambda w, k=k, c=c, e=a.inertance: k + 1j * c * w - e * w * w), m
        else:
            eta = a.loss_factor * 1.2
            link, inertia = (lambda w, k=k, eta=eta: k * (1 + 1j * eta) + 0 * w), m
        mine = _peak(link, inertia, 0.005, BAND, "displacement")
        assert scenario_value(prob, host, [b], 1.0) == pytest.approx(mine, rel=1e-6)


@pytest.mark.parametrize(
    ("study", "says"),
    [
        ("tail_boom_tmdi", "absorbers[0].device"),  # the StC file dropped its inertance
        ("tail_boom_modal", "absorbers.at"),  # n24.uy and n24.uz along one direction
    ],
)
def test_an_stc_export_refuses_what_an_stc_cannot_hold_before_the_solve(tmp_path, study, says):

    out = tmp_path / "out"
    argv = ["design", study, "--export", str(out), "--openfast-stc", "--stc-stroke", "0.01"]
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", *argv],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and says in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == ""
    assert not out.exists()


def test_a_sweep_table_carries_each_devices_own_parameters(tmp_path):
    # the footbridge host with a grounded TMDI whose inertance is free: each row's
    # objective is this file's 2-DOF peak of the row's own m, k, c and b (m + b in the
    # absorber's equation); a table without b could not say which design it holds
    import csv

    text = """
[host]
mass = 20000.0
stiffness = 3158273.4
damping_ratio = 0.005

[objective]
kind = "hinf"
band_hz = [1.6, 2.4]

[[absorbers]]
device = "tmdi"
mass_ratio = 0.01
inertance_ratio = [0.0, 0.02]
damping_ratio = [0.01, 0.3]
tuning_hz = [1.6, 2.4]

[solver]
methods = ["ipopt"]
"""
    path = tmp_path / "tmdi.toml"
    path.write_text(text)
    argv = ["sweep", str(path), "--over", "absorbers.0.mass_ratio=0.01,0.02"]
    argv += ["--engine", "serial", "--out", str(tmp_path / "s")]
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", *argv],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 0, r.stderr
    table = (tmp_path / "s" / "table.csv").read_bytes()
    rows = list(csv.DictReader((tmp_path / "s" / "table.csv").open()))
    assert len(rows) == 2
    # a re-run keeps its journal's device rows (they were rejected as malformed, and run
    # again, with a warning)
    again = subprocess.run(
        [sys.executable, "-m", "absorber_opt", *argv],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert again.returncode == 0 and "ignored" not in again.stderr, again.stderr
    assert (tmp_path / "s" / "table.csv").read_bytes() == table
    for row in rows:
        m, k = float(row["absorber1_mass_kg"]), float(row["absorber1_stiffness_N_per_m"])
        c, b = float(row["absorber1_damping_Ns_per_m"]), float(row["absorber1_inertance_kg"])
        assert float(row["absorber1_inertance_ratio"]) == pytest.approx(b / M_H, rel=1e-12)
        mine = _peak(lambda w, k=k, c=c: k + 1j * c * w, m + b, 0.005, BAND, "displacement")
        assert float(row["objective"]) == pytest.approx(mine, rel=1e-6)
        assert b > 0.5 * 0.02 * M_H  # the inertance is worth having here: near its bound


def test_an_inerter_of_inertance_zero_gets_the_tmds_nastran_cards():
    # parallel at b = 0 is k + i c w: the TMD; series at b = 0 passes no force through its
    # damper: its spring alone. Both had been refused (NASTRAN has no inerter element)
    from absorber_opt.absorber import Absorber
    from absorber_opt.io.export import bdf_text, nastran_refusal

    m, k, c = 0.2, 3500.0, 0.3
    tmd = bdf_text([Absorber(m, k, c)])
    assert bdf_text([Absorber(m, k, c, device="parallel", inertance=0.0)]) == tmd
    series = bdf_text([Absorber(m, k, c, device="series", inertance=0.0)]).splitlines()
    assert not any(line.startswith("CDAMP2") for line in series)
    assert series == [line for line in tmd.splitlines() if not line.startswith("CDAMP2")]
    # with an inertance the series inerter is a CMASS2 from its node (tests/test_nastran_inerters)
    assert nastran_refusal([Absorber(m, k, c, device="series", inertance=0.1)]) is None


def test_a_series_inerter_of_inertance_zero_is_refused_as_input(tmp_path):
    # its damper carries no force: an undamped spring, whose hinf cannot converge (it was
    # reported as a failed solve after 30 rounds)
    from absorber_opt.absorber import Host
    from absorber_opt.design.problem import DesignProblem

    text = (ROOT / "studies" / "footbridge_acceleration.toml").read_text()
    first = "[[absorbers]]\n"
    assert text.count(first) == 1
    path = tmp_path / "series0.toml"
    path.write_text(text.replace(first, first + 'device = "series"\ninertance_ratio = 0.0\n'))
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2, r.stderr
    assert "absorbers[0].inertance_ratio" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    with pytest.raises(ValueError, match="spring alone"):
        DesignProblem(Host(1.0, 1.0, 0.0)).add_absorber(
            0.05, 0.1, 1.0, device="series", inertance_ratio=0.0
        )


PSD_STUDY = """
[host]
mass = 20000.0
stiffness = 3158273.4
damping_ratio = 0.005

[objective]
kind = "psd_h2"
spectrum = "band_white"
band_hz = [1.0, 3.0]
level = 2.0
output = "{output}"

[[absorbers]]
mass_ratio = 0.02
damping_ratio = [0.01, 0.3]
tuning_hz = [1.6, 2.4]

[solver]
methods = ["ipopt", "penalty"]
"""


def _psd_h2(m, k, c, power: int, band=(1.0, 3.0), level=2.0) -> float:
    """``(1/w_n) int |(w/w_n)^p X k / F|^2 S dw`` over a white band (default 1-3 Hz, S =
    2), ``scipy.integrate.quad`` on the host + TMD written here, split at its resonances."""
    from scipy import integrate

    c_h = 2 * 0.005 * math.sqrt(K_H * M_H)
    wn = math.sqrt(K_H / M_H)

    def f(w):
        y = k + 1j * c * w
        d_a = y - m * w * w
        h = d_a / ((K_H - M_H * w * w + 1j * c_h * w + y) * d_a - y * y)
        return abs(h * K_H * (w / wn) ** power) ** 2 * level

    lo, hi = 2 * math.pi * band[0], 2 * math.pi * band[1]
    cuts = sorted({lo, hi, *(2 * math.pi * f for f in (1.8, 2.0, 2.2) if band[0] < f < band[1])})
    parts = [
        integrate.quad(f, a, b, epsabs=0, epsrel=1e-12, limit=400)[0]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    ]
    return sum(parts) / wn


@pytest.mark.parametrize(("output", "power"), [("velocity", 1), ("acceleration", 2)])
def test_a_1dof_force_spectrum_h2_of_velocity_or_acceleration(tmp_path, output, power):
    # the red-team found psd_h2 on the 1-DOF host measured the displacement only
    # ("output: unknown key"); the value is quad of |H|^2 S here, the optimum a search's
    out = _design(tmp_path, PSD_STUDY.format(output=output))
    m = 0.02 * M_H
    for method, s in out["solutions"].items():
        assert s["success"], (method, s["status"])
        a = s["absorbers"][0]
        mine = _psd_h2(m, a["stiffness_N_per_m"], a["damping_Ns_per_m"], power)
        assert s["objective"] == pytest.approx(mine, rel=1e-8)

    def J(v):
        zeta, ft = np.clip(v, [0.01, 1.6], [0.3, 2.4])
        w = 2 * math.pi * ft
        return _psd_h2(m, m * w * w, 2 * zeta * m * w, power)

    nm = scipy.optimize.minimize(
        J, [0.1, 2.0], method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-12}
    )
    assert out["solutions"]["ipopt"]["objective"] <= nm.fun * (1 + 1e-6)
    displacement = _design(tmp_path, PSD_STUDY.replace('output = "{output}"\n', ""))
    f_d = displacement["solutions"]["ipopt"]["absorbers"][0]["tuning_hz"]
    assert out["solutions"]["ipopt"]["absorbers"][0]["tuning_hz"] > f_d  # tuned higher


def test_a_rational_spectrum_with_an_infinite_output_is_refused_in_one_line(tmp_path):
    # a rational spectrum takes every output now (tests/test_psd_rational_outputs.py); the
    # absolute displacement under its base acceleration is infinite (S/w^4 at 0 Hz)
    text = PSD_STUDY.format(output="displacement").replace(
        'spectrum = "band_white"\nband_hz = [1.0, 3.0]',
        'spectrum = "kanai_tajimi"\nf_g_hz = 2.0\nzeta_g = 0.3\nload = "base"\nmotion = "absolute"',
    )
    path = tmp_path / "kt.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and "objective.output" in r.stderr, r.stderr
    assert "infinite" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_shipped_random_footbridge_study_is_its_quadrature():
    # studies/footbridge_random.toml: the objective it reports is quad's of its design
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", "footbridge_random", "--json"],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)["solutions"]["ipopt"]
    a = s["absorbers"][0]
    mine = _psd_h2(400.0, a["stiffness_N_per_m"], a["damping_Ns_per_m"], 2, BAND, 1.0)
    assert s["objective"] == pytest.approx(mine, rel=1e-8)


def test_the_frf_plot_of_a_design_draws_the_bare_structure_beside_it(tmp_path, monkeypatch):
    from absorber_opt.absorber import Absorber
    from absorber_opt.cli import frf as frf_cli
    from absorber_opt.cli import main
    from absorber_opt.io.export import write_design

    write_design(tmp_path / "d", None, [Absorber(0.2, 3500.0, 0.3)], {}, "w10", model="test_beam")
    drawn = {}

    def keep(fig, path):
        drawn["labels"] = [line.get_label() for line in fig.axes[0].lines]

    monkeypatch.setattr(frf_cli, "_write_png", keep)
    design = str(tmp_path / "d" / "design.json")
    argv = ["frf", "test_beam", "--design", design, "--freq-hz", "10", "20", "--json"]
    assert main([*argv, "--plot", str(tmp_path / "p.png")]) == 0
    assert sorted(drawn["labels"]) == ["bare structure", "with absorbers"]


def test_a_modal_designs_export_names_its_model_and_frf_refuses_another(tmp_path):
    # its attachment.model was null, so only unmatched dof labels kept it off another model
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", "beam_modal", "--export", str(out)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "design.json").read_text())["attachment"]["model"] == "test_beam"
    argv = ["frf", "tail_boom", "--design", str(out / "design.json"), "--freq-hz", "20"]
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", *argv],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and "attachment.model" in r.stderr and "test_beam" in r.stderr


def test_estimate_force_refuses_a_tmdi_whose_inerter_ends_at_a_dof(tmp_path):
    # it attached every absorber at the hub alone: the inerter's end was dropped and the
    # force came out as the grounded tmdi's
    from absorber_opt.absorber import Absorber
    from absorber_opt.io.export import write_design

    t = np.arange(1500) / 500.0
    rows = "".join(f"{a:.6f},{1e-4 * math.sin(2 * math.pi * 20 * a):.10g}\n" for a in t)
    (tmp_path / "r.csv").write_text("time_s,absorber1\n" + rows)
    a = Absorber(2.0, 2.0 * (2 * math.pi * 20) ** 2, 5.0, device="tmdi", inertance=1.0)
    path = write_design(
        tmp_path / "d", None, [a], {}, ["n24.uy"], model="tail_boom", inerter_to=["n2.uy"]
    )[0]
    argv = ["estimate-force", str(tmp_path / "r.csv"), "--rpm", "1200", "--design", str(path)]
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", *argv],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and "attachment.inerter_to[0]" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_huge_png_of_the_users_is_refused_in_one_line(tmp_path):
    # Pillow refuses to open a 30000 x 30000 PNG (a decompression bomb): it was an
    # internal error; it is a file absorber_opt did not write
    import struct
    import zlib

    ihdr = struct.pack(">IIBBBBB", 30000, 30000, 8, 2, 0, 0, 0)
    chunk = struct.pack(">I", len(ihdr)) + b"IHDR" + ihdr
    chunk += struct.pack(">I", zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF)
    big = tmp_path / "big.png"
    big.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk)
    mine = big.read_bytes()
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "frf", "--freq-hz", "20", "--plot", str(big)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and "did not write it" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and big.read_bytes() == mine


def test_a_rational_spectrum_under_an_infinite_base_motion_names_the_motion_key(tmp_path):
    # no output key: the host displacement, absolute under a Kanai-Tajimi base acceleration
    text = PSD_STUDY.replace('output = "{output}"', 'load = "base"\nmotion = "absolute"').replace(
        'spectrum = "band_white"\nband_hz = [1.0, 3.0]',
        'spectrum = "kanai_tajimi"\nf_g_hz = 2.0\nzeta_g = 0.3',
    )
    path = tmp_path / "kt.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert r.returncode == 2 and "objective.motion" in r.stderr, r.stderr
    assert "infinite" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def _cli(*argv):
    return subprocess.run(
        [sys.executable, "-m", "absorber_opt", *map(str, argv)],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )


def test_frf_estimate_never_replaces_records_even_absorber_opts_own(tmp_path):
    # the shipped records say "written by absorber_opt" too: as measured data (time
    # records) they are not outputs to replace, and the input is never an output
    import shutil

    records = tmp_path / "in.uff"
    shutil.copy(ROOT / "studies" / "records" / "tail_boom_shaker_random.uff", records)
    mine = records.read_bytes()
    r = _cli("frf-estimate", records, "--input", "force", "--uff", records)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    other = tmp_path / "copy.uff"
    shutil.copy(records, other)
    r = _cli("frf-estimate", records, "--input", "force", "--uff", other)
    assert r.returncode == 2 and "did not write it" in r.stderr, r.stderr
    assert records.read_bytes() == mine and other.read_bytes() == mine
    # its own FRF file is replaced on a second run
    out = tmp_path / "frf.uff"
    assert _cli("frf-estimate", records, "--input", "force", "--uff", out).returncode == 0
    assert _cli("frf-estimate", records, "--input", "force", "--uff", out).returncode == 0


def test_two_outputs_of_one_command_at_one_path_are_refused(tmp_path):
    r = _cli("frf", "--freq-hz", "20", "--netcdf", tmp_path / "s.out", "--plot", tmp_path / "s.out")
    assert r.returncode == 2 and "is also --plot" in r.stderr, r.stderr
    assert not (tmp_path / "s.out").exists()
    rec = ROOT / "studies" / "records" / "tail_boom_shaker_random.uff"
    out = tmp_path / "t.out"
    r = _cli("frf-estimate", rec, "--input", "force", "--uff", out, "--plot", out)
    assert r.returncode == 2 and "is also --uff" in r.stderr, r.stderr
    assert not out.exists()


def test_a_sweep_folder_of_rows_without_device_columns_is_another_sweep(tmp_path):
    # a folder written before the rows' format 2 (no device columns, flywheels outside
    # total_mass_kg): resuming it would mix two row formats in one table
    out = tmp_path / "s"
    argv = ["sweep", "beam_absorbers", "--over", "excitation.rpm=1100,1200"]
    argv += ["--engine", "serial", "--out", out]
    assert _cli(*argv).returncode == 0
    manifest = json.loads((out / "sweep.json").read_text())
    del manifest["identity"]["rows"]  # as the earlier code wrote it
    (out / "sweep.json").write_text(json.dumps(manifest))
    r = _cli(*argv)
    assert r.returncode == 2 and "rows is null there" in r.stderr, r.stderr


def test_a_stroke_output_without_its_absorber_names_the_studys_key(tmp_path):
    text = (ROOT / "studies" / "footbridge_acceleration.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace('output = "acceleration"', 'output = "stroke"'))
    r = _cli("design", path)
    assert r.returncode == 2 and "objective.output_absorber" in r.stderr, r.stderr
    assert "at=j" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_frf_refuses_a_design_made_on_another_file_of_the_same_name(tmp_path):
    # the model check was by file stem: an edited test_beam.toml (a longer beam) took a
    # design made on the shipped one; the export records the model file's SHA-256
    import hashlib

    out = tmp_path / "d"
    assert _cli("design", "--export", out).returncode == 0
    meta = json.loads((out / "design.json").read_text())["meta"]
    shipped = ROOT / "models" / "test_beam.toml"
    assert meta["model_file"] == "test_beam.toml"
    assert meta["model_sha256"] == hashlib.sha256(shipped.read_bytes()).hexdigest()
    edited = tmp_path / "edited" / "test_beam.toml"
    edited.parent.mkdir()
    text = shipped.read_text()
    assert text.count("\nlength = 1.0") == 1
    edited.write_text(text.replace("\nlength = 1.0", "\nlength = 1.2"))
    r = _cli("frf", edited, "--design", out / "design.json", "--freq-hz", "20")
    assert r.returncode == 2 and "meta.model_sha256" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    same = tmp_path / "same" / "test_beam.toml"  # a byte-identical copy is the same model
    same.parent.mkdir()
    same.write_bytes(shipped.read_bytes())
    assert _cli("frf", same, "--design", out / "design.json", "--freq-hz", "20").returncode == 0
