"""``absorber-opt rotor``: JSON contents, text table, and bad input refused in one line."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from absorber_opt.cli import main
from absorber_opt.io.files import resolve


def run(capsys, *argv):
    code = main(["rotor", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_has_the_promised_fields(capsys):
    code, out, _ = run(capsys, "--json", "--speeds", "0", "30")
    assert code == 0
    r = json.loads(out)
    assert r["blades"] == 2 and r["rpm"] == 1200.0 and r["tail_arm_m"] > 7.5
    assert [p["speed_m_s"] for p in r["points"]] == [0.0, 30.0]
    for p in r["points"]:
        for k in (
            "collective_deg",
            "tail_thrust_N",
            "main_torque_Nm",
            "tail_torque_Nm",
            "h_force_mean_N",
        ):
            assert isinstance(p[k], float)
        assert set(p["flapping_deg"]) == {"beta0", "A1", "B1"}
        assert len(p["z_force_harmonics_N"]) >= 9
        # torque balance: T_t l_t = Q_main
        assert p["tail_thrust_N"] * r["tail_arm_m"] == pytest.approx(p["main_torque_Nm"])
    hover, fwd = r["points"]
    assert max(hover["z_force_harmonics_N"][1:]) < 1e-6 * hover["z_force_harmonics_N"][0]
    z = fwd["z_force_harmonics_N"]
    assert z[2] > 1.0 and z[1] < 1e-9 * z[2] and z[3] < 1e-9 * z[2]


def test_text_table(capsys):
    code, out, _ = run(capsys, "--speeds", "15")
    assert code == 0
    assert "theta deg" in out and re.search(r"^\s+15\.0\s", out, re.M)


def _model(tmp_path: Path, old: str, new: str) -> Path:
    text = resolve("helicopter", "models").read_text()
    assert old in text
    p = tmp_path / "h.toml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize(
    "old,new,key",
    [
        ("rpm = 1200.0", "rpm = 0.0", "tail_rotor.rpm"),
        ("rpm = 240.0", "rpm = -240.0", "main_rotor.rpm"),
        ("blades = 2 ", "blades = 1 ", "tail_rotor.blades"),
        ("tail_arm_m = 9.1", "tail_arm_m = 3.0", "helicopter.tail_arm_m"),
        ("radius_m = 1.5", "radius_m = 0", "tail_rotor.radius_m"),
        ("density_kg_per_m3 = 1.2", "density_kg_per_m3 = 1.2\ncolour = 3", "atmosphere.colour"),
        # beyond the first-order rotor theory: mu = 60 / 188.5 = 0.32 > 0.3
        ("max_speed_m_s = 45.0", "max_speed_m_s = 60.0", "range.max_speed_m_s"),
        # the default 45 m/s range on a slow tail rotor: mu = 45 / 141.4 = 0.32
        ("rpm = 1200.0", "rpm = 900.0", "range.max_speed_m_s"),
    ],
)
def test_bad_model_refused_naming_file_and_key(tmp_path, capsys, old, new, key):
    code, out, err = run(capsys, str(_model(tmp_path, old, new)))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "h.toml" in err and key in err


@pytest.mark.parametrize("speeds", [["50"], ["-5"], ["10", "46"], ["nan"]])
def test_speeds_out_of_range_refused(capsys, speeds):
    code, out, err = run(capsys, "--speeds", *speeds)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "--speeds" in err and "0..45" in err


def test_console_script_no_traceback():
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "rotor", "--speeds", "99"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
