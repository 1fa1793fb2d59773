"""A 1-DOF study's keys read the same on a modal host (issue 20: one engine, one study
file): ``[excitation] orders`` (a unit force at the reference dof at ``n rpm / 60``,
weighted by ``amplitudes_N``), absorbers without ``at`` (at the reference dof), hinf's
``speed_range_rpm`` with the orders in ``[excitation]``, and ``[reference]``.

Oracle: the modal host's driving-point receptance written here from its modes and
residual flexibility, with the absorbers at one point as dynamic stiffnesses; and the same
study spelled with ``[[load_cases]]``, ``at`` and ``[objective] orders``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import absorber_opt as ao

ROOT = Path(__file__).resolve().parents[1]
TWO_PI = 2.0 * math.pi
MODAL_HOST = '[host]\nkind = "modal"\nmethod = "lumped"\nsegments = 10\nmodes = 3\n'


def on_modal_host(study: str, tmp_path: Path) -> Path:
    """A shipped 1-DOF study with its [host] made modal (its static-reduction keys out);
    every other table as shipped."""
    text = (ROOT / "studies" / f"{study}.toml").read_text()
    text = text.replace("[host]\n", MODAL_HOST, 1).replace('reduction = "static"\n', "")
    text = text.replace('static_stiffness = "clamped_beam_theory"', "# static stiffness: 1-DOF")
    out = tmp_path / f"{study}_modal.toml"
    out.write_text(text)
    return out


def drive_oracle(host, absorbers, freqs_hz, weights) -> float:
    """``sum_f w_f |x(f)| k_ref / |F|`` at the reference dof, every absorber there:
    ``x = H F / (1 - H sum_j D_j)``, ``H`` from the host's modes and residual,
    ``D = w^2 m s / (s - w^2 m)``, ``s = k + i w c``; ``k_ref = (2 pi f_1)^2 m_ref``."""
    i = list(host.points).index(host.reference)
    phi = np.asarray(host.shapes)[i]
    wr = TWO_PI * np.asarray(host.frequencies_hz)
    k_ref = wr[0] ** 2 * host.reference_mass
    total = 0.0
    for f, wf in zip(freqs_hz, weights, strict=True):
        w = TWO_PI * f
        H = np.sum(phi**2 / (wr**2 - w**2 + 2j * np.asarray(host.damping_ratios) * wr * w))
        H += np.asarray(host.residual)[i, i]
        D = 0.0
        for a in absorbers:
            s = a.stiffness + 1j * w * a.damping
            D += w * w * a.mass * s / (s - w * w * a.mass)
        total += wf * abs(H / (1.0 - H * D)) * k_ref
    return total


def test_a_one_dof_study_runs_on_the_modal_host(tmp_path):
    st = ao.load_study(on_modal_host("beam_absorbers", tmp_path))
    (case,) = st.load_cases
    assert case.forces == {"w10": 1.0} and case.frequencies_hz == pytest.approx((20.0, 40.0))
    assert [s["at"] for s in st.specs] == ["w10", "w10"]  # the reference dof
    out, sols = st.run()
    ref = out["reference"]
    assert ref["label"] == "thesis §4.2.4.1 (printed)"
    expect = drive_oracle(st.host, st.reference_absorbers, (20.0, 40.0), (1.0, 1.0))
    assert ref["objective"] == pytest.approx(expect, rel=1e-12)
    for sol in sols.values():
        assert sol.success, sol.status
        got = drive_oracle(st.host, sol.absorbers, (20.0, 40.0), (1.0, 1.0))
        assert sol.objective == pytest.approx(got, rel=1e-10)
    # the printed masses (0.2248, 0.2804 kg) exceed 0.25 of the first mode's modal mass
    assert any("mass_ratio" in line for line in ref["outside_bounds"])


def test_excitation_orders_are_a_load_case_at_the_reference(tmp_path):
    flipped = on_modal_host("beam_absorbers", tmp_path)
    text = flipped.read_text()
    amps = text.replace("blades = 2\n", "blades = 2\namplitudes_N = [1.0, 0.5]\n")
    (tmp_path / "amps.toml").write_text(amps.split("[reference]")[0])
    explicit = text.split("[reference]")[0].replace(
        "[excitation]\nrpm = 1200.0        # thesis §4.1: 1/rev = 20 Hz\n"
        "orders = [1, 2]     # the two dominant Z-force harmonics of a two-bladed rotor\n"
        "blades = 2\n",
        '[[load_cases]]\nforces = [{dof = "w10", amplitude_N = 1.0}]\n'
        "frequencies_hz = [20.0, 40.0]\nweights = [1.0, 0.5]\n",
    )
    explicit = explicit.replace("tuning_hz = 20.0\n", 'tuning_hz = 20.0\nat = "w10"\n')
    assert "[excitation]" not in explicit
    (tmp_path / "explicit.toml").write_text(explicit)
    a, b = (ao.load_study(tmp_path / f"{n}.toml") for n in ("amps", "explicit"))
    pa, pb = a.problem(), b.problem()
    design = (ao.Absorber(0.2, 3100.0, 0.3), ao.Absorber(0.21, 13000.0, 0.6))
    expect = drive_oracle(a.host, design, (20.0, 40.0), (1.0, 0.5))
    assert pa.evaluate(design) == pytest.approx(expect, rel=1e-12)
    assert pb.evaluate(design) == pytest.approx(expect, rel=1e-12)


def test_speed_range_takes_the_orders_of_excitation(tmp_path):
    flipped = on_modal_host("beam_robust", tmp_path)
    st = ao.load_study(flipped)
    spelled = flipped.read_text().replace(
        "speed_range_rpm = [1140.0, 1260.0]", "speed_range_rpm = [1140.0, 1260.0]\norders = [1, 2]"
    )
    (tmp_path / "spelled.toml").write_text(spelled)
    np.testing.assert_allclose(st.bands_hz, [(19.0, 21.0), (38.0, 42.0)], rtol=1e-14)
    assert ao.load_study(tmp_path / "spelled.toml").bands_hz == st.bands_hz


def _design(path: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "absorber_opt", "design", str(path)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (  # orders and load cases both
            lambda t: (
                t + '\n[[load_cases]]\nforces = [{dof = "w10", amplitude_N = 1.0}]\n'
                "frequencies_hz = [20.0]\n"
            ),
            "excitation.orders",
        ),
        (  # a third reference absorber for two tables
            lambda t: (
                t + "[[reference.absorbers]]\nmass_kg = 0.1\nstiffness_N_per_m = 1.0\n"
                "damping_Ns_per_m = 0.0\n"
            ),
            "reference",
        ),
        (  # an amplitude on a peak
            lambda t: t.replace("blades = 2\n", "blades = 2\namplitudes_N = [1.0, 2.0]\n").replace(
                'kind = "drive"', 'kind = "hinf"\nband_hz = [10.0, 50.0]'
            ),
            "excitation.amplitudes_N",
        ),
    ],
)
def test_a_one_dof_key_that_cannot_hold_is_refused_in_one_line(tmp_path, edit, key):
    path = on_modal_host("beam_absorbers", tmp_path)
    path.write_text(edit(path.read_text()))
    r = _design(path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert str(path) in line and key in line


def test_a_speed_range_without_rpm_takes_its_middle_speed(tmp_path):
    # beam_robust without rpm: as a 1-DOF study, the orders' load case at the range's
    # middle (1200 rpm: 20 and 40 Hz); an rpm outside the range is refused as there
    path = on_modal_host("beam_robust", tmp_path)
    text = path.read_text()
    assert "rpm = 1200.0\n" in text
    path.write_text(text.replace("rpm = 1200.0\n", "", 1))
    (case,) = ao.load_study(path).load_cases
    assert case.frequencies_hz == pytest.approx((20.0, 40.0), rel=1e-14)
    path.write_text(text.replace("rpm = 1200.0\n", "rpm = 1500.0\n", 1))
    r = _design(path)
    assert r.returncode == 2 and "excitation.rpm: 1500 is outside" in r.stderr


def test_a_band_objective_without_loads_is_a_unit_force_at_the_reference(tmp_path):
    # a 1-DOF hinf study names no loads: on the modes, a unit force at the reference dof
    text = (
        MODAL_HOST + 'model = "test_beam"\n[objective]\nkind = "hinf"\nband_hz = [12.0, 30.0]\n'
        "[[absorbers]]\nmass_ratio = 0.2\ndamping_ratio = [0.01, 0.5]\ntuning_hz = [15.0, 25.0]\n"
        '[solver]\nmethods = ["ipopt"]\n'
    )
    (tmp_path / "h.toml").write_text(text)
    st = ao.load_study(tmp_path / "h.toml")
    (case,) = st.load_cases
    assert case.forces == {"w10": 1.0} and case.frequencies_hz == ()
    sol = st.solve("ipopt")
    assert sol.success, sol.status
    f = np.linspace(12.0, 30.0, 20001)
    peak = max(drive_oracle(st.host, sol.absorbers, [x], [1.0]) for x in f)
    assert sol.objective >= peak * (1 - 1e-12)
    assert sol.objective == pytest.approx(peak, rel=1e-6)  # the grid's own resolution


def test_objective_weights_weigh_the_orders(tmp_path):
    path = on_modal_host("beam_absorbers", tmp_path)
    text = path.read_text().split("[reference]")[0]
    path.write_text(text.replace('kind = "drive"', 'kind = "drive"\nweights = [2.0, 0.5]'))
    st = ao.load_study(path)
    design = (ao.Absorber(0.2, 3100.0, 0.3), ao.Absorber(0.21, 13000.0, 0.6))
    expect = drive_oracle(st.host, design, (20.0, 40.0), (2.0, 0.5))
    assert st.problem().evaluate(design) == pytest.approx(expect, rel=1e-12)
