"""Red-team findings of session 5: input errors that reached the user as internal errors,
a design for a 1-DOF host attached to a model, a PSD table beside its study, and
estimate-force with a device that has no M, C, K.

Each study file is a shipped study with a small text edit. The estimate-force oracle is a
dense dynamic-stiffness solve written here: the series device's damper and inerter as two
elements through a node of their own (tests/test_redteam_session3.py's physics).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from absorber_opt.absorber import Host
from absorber_opt.cli import main
from absorber_opt.design.absorber import Absorber
from absorber_opt.design.study import load_study
from absorber_opt.errors import InputError
from absorber_opt.io.export import write_design
from absorber_opt.model import MCK

REPO = Path(__file__).resolve().parents[1]
TWO_PI = 2.0 * math.pi
FOOT_OBJECTIVE = 'output = "acceleration" # of the deck, under the walking force (load = "force")'
FOOT_ABSORBER = "mass_ratio = 0.02\n"
TMDI = 'mass_ratio = 0.02\ndevice = "tmdi"\ninertance_ratio = 0.01\n'


def shipped(name: str) -> str:
    return (REPO / "studies" / f"{name}.toml").read_text()


def edited(folder: Path, name: str, *edits: tuple[str, str], file: str = "s.toml") -> Path:
    """The shipped study ``name`` with each ``(old, new)`` replaced once (old must be in it)."""
    text = shipped(name)
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    p = folder / file
    p.write_text(text)
    return p


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """``main(argv)`` -> (exit code, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def refused(capsys, path, key: str, *argv) -> str:
    """The command exits 2 with one line naming ``path`` and ``key``; that line."""
    code, out, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert "internal error" not in err and "Traceback" not in err
    assert f"{path}: {key}" in lines[0], lines[0]
    return lines[0]


# --------------------------------------------------------------------------- A1, A4
@pytest.mark.parametrize(
    ("objective", "key"),
    [
        (FOOT_OBJECTIVE, "objective.output"),  # acceleration, as shipped
        ('output = "stroke"\noutput_absorber = 0', "objective.output"),
        ('load = "base"', "objective.load"),
    ],
)
def test_a_tmdi_with_another_response_is_refused_at_the_key(tmp_path, capsys, objective, key):
    p = edited(
        tmp_path,
        "footbridge_acceleration",
        (FOOT_OBJECTIVE, objective),
        (FOOT_ABSORBER, TMDI),
    )
    with pytest.raises(InputError, match=re.escape(f"{p}: {key}: absorbers[0] is a tmdi")):
        load_study(p)
    refused(capsys, p, key, "design", p)


def test_an_output_absorber_past_the_absorbers_is_refused_at_the_key(tmp_path, capsys):
    edit = (FOOT_OBJECTIVE, 'output = "stroke"\noutput_absorber = 9')
    p = edited(tmp_path, "footbridge_acceleration", edit)
    with pytest.raises(InputError, match=r"objective\.output_absorber: 9 names no absorber"):
        load_study(p)
    refused(capsys, p, "objective.output_absorber", "design", p)
    # the last absorber is still one (indices from 0)
    p = edited(tmp_path, "footbridge_acceleration", (FOOT_OBJECTIVE, edit[1][:-1] + "0"))
    assert load_study(p).objective.response.outputs[0].at == 0


# --------------------------------------------------------------------------- A2, A3
TB_FORCE = 'forces = [{dof = "n24.uy", amplitude_N = 1.0, phase_deg = 0.0}]'
TB_TMDI = 'device = "tmdi"\n'


def test_a_modal_tmdi_under_base_excitation_is_refused_at_the_key(tmp_path, capsys):
    p = edited(
        tmp_path,
        "tail_boom_tmdi",
        (TB_FORCE, 'base_acceleration_m_s2 = 1.0\ndirection = "uy"'),
    )
    key = "load_cases[0].base_acceleration_m_s2"
    with pytest.raises(
        InputError, match=re.escape(f"{key}: base excitation takes no tmdi (absorbers[0]")
    ):
        load_study(p)
    refused(capsys, p, key, "design", p)


def test_chatter_with_an_inerter_to_a_dof_is_refused_at_the_key(tmp_path, capsys):
    p = edited(
        tmp_path,
        "tail_boom_tmdi",
        ('kind = "hinf"', 'kind = "chatter"'),
        (TB_TMDI, TB_TMDI + 'inerter_to = "n12.uy"\n'),
    )
    with pytest.raises(InputError, match=r"absorbers\[0\]\.inerter_to: chatter takes no tmdi"):
        load_study(p)
    refused(capsys, p, "absorbers[0].inerter_to", "design", p)


def test_robust_design_with_an_inerter_to_a_dof_is_refused_in_one_line(tmp_path, capsys):
    p = edited(
        tmp_path,
        "tail_boom_tmdi",
        ('kind = "hinf"\nband_hz = [20.0, 100.0]', 'kind = "drive"'),
        (TB_TMDI, TB_TMDI + 'inerter_to = "n12.uy"\n'),
    )
    line = refused(
        capsys, p, "absorbers[0].inerter_to", "robustness", p, "--robust", "3", "--samples", "10"
    )
    assert "--robust" in line


# --------------------------------------------------------------------------- A5
def test_a_budget_below_the_flywheels_mass_is_refused_at_the_key(tmp_path, capsys):
    # beam_absorbers: mass ratios at least 0.2 + 0.2; a 0.1 kg flywheel on the host's
    # ~1.1 kg adds ~0.09: a budget of 0.45 is above the mass ratios alone, below the total
    fly = "tuning_hz = 20.0\n"
    p = edited(
        tmp_path,
        "beam_absorbers",
        (fly, fly + 'device = "tmdi"\ninertance_ratio = 0.05\nflywheel_mass_kg = 0.1\n'),
    )
    st = load_study(p)
    least = 0.4 + 0.1 / st.host.mass
    assert 0.45 < least
    with pytest.raises(InputError, match=r"constraints\.total_mass_ratio: 0\.45 is below"):
        load_study(p, {"constraints.total_mass_ratio": 0.45})
    load_study(p, {"constraints.total_mass_ratio": least * (1 + 1e-9)})  # just above: read
    out = tmp_path / "front"
    refused(
        capsys,
        p,
        "constraints.total_mass_ratio",
        "pareto",
        p,
        "--budgets",
        "0.45:0.6:2",
        "--out",
        out,
    )


# --------------------------------------------------------------------------- A6
def _element(D: np.ndarray, i: int, j: int, y: complex) -> None:
    """Add a two-terminal element of dynamic stiffness ``y`` (N/m) between dofs i and j."""
    D[i, i] += y
    D[j, j] += y
    D[i, j] -= y
    D[j, i] -= y


def _series_oracle(mck: MCK, absorbers, hub: str, f_hz) -> np.ndarray:
    """Hub force -> each absorber mass's displacement (m/N): a dense solve of the structure
    with each absorber's mass dof, its spring k (times 1 + i eta if hysteretic) to the hub,
    and for a series device its damper c to a massless node and the inerter b from that
    node to the hub."""
    n, h = mck.n, mck.index(hub)
    out = np.empty((len(absorbers), len(f_hz)), complex)
    for col, f in enumerate(f_hz):
        w = TWO_PI * f
        size = n + 2 * len(absorbers)
        D = np.zeros((size, size), complex)
        D[:n, :n] = mck.K - w * w * mck.M + 1j * w * mck.C

        for j, a in enumerate(absorbers):
            y_dof, node = n + 2 * j, n + 2 * j + 1
            D[y_dof, y_dof] -= w * w * a.mass
            k = a.stiffness * (1 + 1j * a.loss_factor)
            _element(D, y_dof, h, k)
            if a.device == "series":
                _element(D, y_dof, node, 1j * w * a.damping)
                _element(D, node, h, -w * w * a.inertance)
            else:
                _element(D, y_dof, h, 1j * w * a.damping)
                D[node, node] = 1.0  # unused node
        rhs = np.zeros(size)
        rhs[h] = 1.0
        x = np.linalg.solve(D, rhs)
        out[:, col] = x[n::2][: len(absorbers)]
    return out


def test_estimate_force_transfer_functions_take_a_series_and_a_hysteretic_device():
    from absorber_opt.monitoring.force_estimation import absorber_transfer_functions

    M = np.diag([2.0, 1.5, 1.0])
    K = np.array([[3e4, -1.5e4, 0.0], [-1.5e4, 2.5e4, -1e4], [0.0, -1e4, 1e4]])
    mck = MCK(M, 2e-4 * K + 0.5 * M, K, ("x1", "x2", "x3"), None, {}, "x3")
    absorbers = [
        Absorber(0.1, 0.1 * (TWO_PI * 10.0) ** 2, 0.8, device="series", inertance=0.05),
        Absorber(0.08, 0.08 * (TWO_PI * 20.0) ** 2, 0.0, device="hysteretic", loss_factor=0.2),
        Absorber(0.05, 0.05 * (TWO_PI * 15.0) ** 2, 0.3),
    ]
    f = np.linspace(3.0, 40.0, 38)
    got = absorber_transfer_functions(mck, absorbers, "x3", f)
    want = _series_oracle(mck, absorbers, "x3", f)
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
    acc = absorber_transfer_functions(mck, absorbers, "x3", f, "acceleration")
    np.testing.assert_allclose(acc, -((TWO_PI * f) ** 2) * want, rtol=1e-9)


def test_estimate_force_reads_a_series_design(tmp_path, capsys):
    a = Absorber(0.2, 0.2 * (TWO_PI * 20.0) ** 2, 0.3, device="series", inertance=0.08)
    path = write_design(tmp_path / "d", None, [a], {}, "n24.uy", model="tail_boom")[0]
    record = REPO / "studies" / "records" / "absorber_responses.uff"
    code, out, err = run(capsys, "estimate-force", record, "--rpm", "1200", "--design", path)
    assert code == 0, err
    assert "1/rev" in out and "internal error" not in err


# --------------------------------------------------------------------------- B, D
def test_frf_and_simulate_refuse_a_design_for_a_1dof_host_given_directly(tmp_path, capsys):
    # what `design footbridge_acceleration --export` writes: a host, no model
    assert run(capsys, "design", "footbridge_acceleration", "--export", tmp_path / "foot")[0] == 0
    path = tmp_path / "foot" / "design.json"
    assert json.loads(path.read_text())["attachment"]["model"] is None
    line = refused(capsys, path, "attachment.model", "frf", "--design", path, "--freq-hz", "2")
    assert "1-DOF host" in line
    argv = ["simulate", "test_beam", path, "--load", "harmonic", "--rpm", "1200"]
    refused(capsys, path, "attachment.model", *argv, "--amplitudes", "1", "--duration-s", "0.1")
    # the API's design with a host and no model (ex04 writes one for the beam's reduced
    # host, and older files are so): attached as its attachment.dof says, as before
    tmd = Absorber(0.2248, 3549.9, 0.2825)
    api = write_design(tmp_path / "api", Host(0.9, 4.0e4, 5.0), [tmd], {}, "w10")[0]
    code, out, err = run(capsys, "frf", "--design", api, "--freq-hz", "20")
    assert code == 0 and "with absorbers" in out, err
    # no host and no model (the API's design "for any model"): still attached; a modal
    # study's export (a host, its model in meta.host_reduction): tests/test_tmdi_to_dof.py
    free = write_design(tmp_path / "free", None, [Absorber(0.2248, 3549.9, 0.2825)], {})[0]
    code, out, err = run(capsys, "frf", "--design", free, "--freq-hz", "20")
    assert code == 0 and "with absorbers" in out, err


def test_simulate_names_the_design_file_of_a_hysteretic_absorber(tmp_path, capsys):
    a = Absorber(0.2, 3500.0, 0.0, device="hysteretic", loss_factor=0.15)
    path = write_design(tmp_path / "d", None, [a], {}, "w10", model="test_beam")[0]
    argv = ["simulate", "test_beam", path, "--load", "harmonic", "--rpm", "1200"]
    line = refused(
        capsys, path, "absorbers[0].device", *argv, "--amplitudes", "1", "--duration-s", "0.1"
    )
    assert "hysteretic" in line


# --------------------------------------------------------------------------- C
TABLE = "f_hz,psd_N2_per_hz\n0.5,1\n1.5,1\n2.0,{peak}\n2.5,1\n4.0,1\n"
FOOT_HINF = 'kind = "hinf"\nband_hz = [1.6, 2.4]    # walking pace (vertical first harmonic)\n'


@pytest.mark.parametrize("name", ["spec.csv", "./spec.csv"])
def test_a_psd_table_beside_its_study_is_found_first(tmp_path, monkeypatch, name):
    study_dir, elsewhere = tmp_path / "study", tmp_path / "elsewhere"
    study_dir.mkdir()
    elsewhere.mkdir()
    (study_dir / "spec.csv").write_text(TABLE.format(peak=2))
    p = edited(
        study_dir,
        "footbridge_acceleration",
        (FOOT_HINF, f'kind = "psd_h2"\nspectrum = "table"\nfile = "{name}"\n'),
        (FOOT_OBJECTIVE + "\n", ""),
    )
    monkeypatch.chdir(elsewhere)
    assert load_study(p).objective.spectrum.values == (1.0, 1.0, 2.0, 1.0, 1.0)
    # a file of the same name in the current folder does not replace the study's own
    (elsewhere / "spec.csv").write_text(TABLE.format(peak=7))
    assert load_study(p).objective.spectrum.values[2] == 2.0
    (study_dir / "spec.csv").unlink()  # then the current folder's, as before
    assert load_study(p).objective.spectrum.values[2] == 7.0
