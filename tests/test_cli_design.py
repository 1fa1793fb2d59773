"""``absorber-opt design``: JSON contract, text output, exit codes, export."""

import json
import math

import pytest

from absorber_opt.cli import main

S_KEYS = {
    "absorbers",
    "objective",
    "success",
    "status",
    "iterations",
    "max_constraint_violation",
    "wall_time_s",
}
ABSORBER_KEYS = {
    "mass_kg",
    "stiffness_N_per_m",
    "damping_Ns_per_m",
    "mass_ratio",
    "damping_ratio",
    "tuning_hz",
}

SMALL = """
[host]
mass = 1.0
stiffness = 4.0e4
damping = 2.0

[objective]
kind = "drive"
frequencies_hz = [25.0]

[[absorbers]]
mass_ratio = [0.05, 0.1]
damping_ratio = [0.005, 0.2]
tuning_hz = 25.0
"""


def run_json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_default_study_json(capsys):
    code, out = run_json(capsys, ["design", "--json"])
    assert code == 0
    assert set(out["host"]) >= {"mass_kg", "stiffness_N_per_m", "damping_Ns_per_m"}
    assert set(out["solutions"]) == {"ipopt", "penalty"}
    for s in out["solutions"].values():
        assert S_KEYS <= set(s) and s["success"] is True
        assert len(s["absorbers"]) == 2
        for a in s["absorbers"]:
            assert ABSORBER_KEYS <= set(a)
            # the JSON design is self-consistent: k = m (2 pi f)^2, c = 2 zeta m omega
            w = 2 * math.pi * a["tuning_hz"]
            assert a["stiffness_N_per_m"] == pytest.approx(a["mass_kg"] * w * w, rel=1e-12)
            assert a["damping_Ns_per_m"] == pytest.approx(
                2 * a["damping_ratio"] * a["mass_kg"] * w, rel=1e-12
            )
            assert a["mass_ratio"] == pytest.approx(a["mass_kg"] / out["host"]["mass_kg"])
            # the thesis's constraints g1..g6 hold
            assert 0.2 - 1e-9 <= a["mass_ratio"] <= 0.25 + 1e-6
            assert a["damping_ratio"] >= 0.005 * (1 - 1e-6)
    assert "thesis" in out and len(out["thesis"]["absorbers"]) == 2
    # the printed design, evaluated on the same objective, is not better than the optimum
    assert out["solutions"]["ipopt"]["objective"] <= out["thesis"]["objective"]
    assert out["best"] in ("ipopt", "penalty")


def test_text_output(capsys, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SMALL)
    assert main(["design", str(p)]) == 0
    text = capsys.readouterr().out
    assert "ipopt: objective" in text and "penalty: objective" in text
    assert "absorber 1: m " in text and "N/m" in text


def test_bad_study_exit_2_one_line(capsys, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SMALL.replace("mass = 1.0", "mass = -1.0"))
    assert main(["design", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert "host.mass" in err and str(p) in err and "\n" not in err
    assert main(["design", str(tmp_path / "missing.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_failed_solve_exit_1(capsys, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SMALL + "\n[solver]\nmethods = ['penalty']\n[solver.penalty]\nmax_cycles = 1\n")
    assert main(["design", str(p), "--json"]) == 1
    cap = capsys.readouterr()
    assert json.loads(cap.out)["solutions"]["penalty"]["success"] is False
    assert "solve failed" in cap.err and "penalty" in cap.err


def test_export_writes_best_design(capsys, tmp_path):
    from absorber_opt.io import export

    out_dir = tmp_path / "out"
    code, out = run_json(capsys, ["design", "--json", "--export", str(out_dir)])
    assert code == 0
    assert {p.rsplit("/", 1)[-1] for p in out["exported"]} >= {"design.json", "design.bdf"}
    back = export.read_design(out_dir / "design.json")
    best = out["solutions"][out["best"]]["absorbers"]
    assert back.host.mass == pytest.approx(out["host"]["mass_kg"], rel=1e-12)
    assert back.attachment_dof == out["host"]["dof"]
    for a, b in zip(back.absorbers, best, strict=True):
        assert a.mass == pytest.approx(b["mass_kg"], rel=1e-12)
        assert a.stiffness == pytest.approx(b["stiffness_N_per_m"], rel=1e-12)
        assert a.damping == pytest.approx(b["damping_Ns_per_m"], rel=1e-12)


def test_failed_solve_exports_nothing(capsys, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SMALL + "\n[solver]\nmethods = ['penalty']\n[solver.penalty]\nmax_cycles = 1\n")
    out_dir = tmp_path / "out"
    assert main(["design", str(p), "--export", str(out_dir)]) == 1
    assert not list(out_dir.glob("design.*"))
    assert "nothing exported" in capsys.readouterr().err


@pytest.mark.parametrize(
    "objective",
    ['kind = "drive"\nfrequencies_hz = [25.0]', 'kind = "hinf"\nband_hz = [10.0, 40.0]'],
)
def test_failed_ipopt_exit_1_success_false_nothing_exported(capsys, tmp_path, objective):
    """IPOPT stopped by its iteration limit: exit 1, success false, no design written."""
    text = SMALL.replace('kind = "drive"\nfrequencies_hz = [25.0]', objective)
    p = tmp_path / "s.toml"
    p.write_text(text + "\n[solver]\nmethods = ['ipopt']\n[solver.ipopt]\nmax_iter = 2\n")
    out_dir = tmp_path / "out"
    assert main(["design", str(p), "--json", "--export", str(out_dir)]) == 1
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["solutions"]["ipopt"]["success"] is False and out["best"] is None
    assert "Maximum_Iterations_Exceeded" in out["solutions"]["ipopt"]["status"]
    assert "exported" not in out and not list(out_dir.glob("design.*"))
    assert "ipopt" in cap.err and "nothing exported" in cap.err
    assert main(["design", str(p)]) == 1
    assert "ipopt FAILED (last iterate, not a design)" in capsys.readouterr().out
