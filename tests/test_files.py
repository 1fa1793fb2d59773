"""The input boundary: every bad value is refused with a message naming file and key."""

import subprocess
import sys
from pathlib import Path

import pytest

from absorber_opt.errors import InputError
from absorber_opt.io.files import OUTPUT_MARKER, atomic_dir, load_toml, parse_memo, resolve
from absorber_opt.structures import load_structure


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


GOOD = """
[beam]
length = 1.0
youngs_modulus = 2e11
second_moment = 1e-8
density = 7800
area = 1e-4
"""


def test_shipped_model_found_by_name_and_path():
    assert resolve("test_beam", "models") == resolve("models/test_beam.toml", "models")
    beam = load_structure("test_beam")
    assert beam.length == 1.0 and beam.root_stiffness == 40510.0


def test_rigid_clamp_by_default(tmp_path):
    beam = load_structure(write(tmp_path, GOOD))
    assert beam.rigid_clamp and beam.tip_mass == 0.0


@pytest.mark.parametrize(
    "edit, key, words",
    [
        (("length = 1.0", "length = -1.0"), "beam.length", "> 0"),
        (("length = 1.0", "length = 'long'"), "beam.length", "number"),
        (("length = 1.0", ""), "beam.length", "missing"),
        (("area = 1e-4", "area = 1e-4\nlenght = 2"), "beam.lenght", "unknown"),
        (("area = 1e-4", "area = 1e-4\ntip_mass = -0.1"), "beam.tip_mass", ">= 0"),
    ],
)
def test_bad_beam_refused_with_key_and_file(tmp_path, edit, key, words):
    p = write(tmp_path, GOOD.replace(*edit))
    with pytest.raises(InputError) as exc:
        load_structure(p)
    msg = str(exc.value)
    assert str(p) in msg and key in msg and words in msg and "\n" not in msg


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="not valid TOML"):
        load_toml(write(tmp_path, "[beam\n"))
    with pytest.raises(InputError, match="not found"):
        load_structure(tmp_path / "nope.toml")


def test_number_or_range_refuses_inverted(tmp_path):
    t = load_toml(write(tmp_path, "r = [2.0, 1.0]\n"))
    with pytest.raises(InputError, match="inverted"):
        t.number_or_range("r")


def test_atomic_dir_writes_nothing_on_failure(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), atomic_dir(out) as tmp:
        (tmp / "a.txt").write_text("half")
        raise RuntimeError("boom")
    assert not out.exists() and list(tmp_path.iterdir()) == []  # nothing, not even a folder
    with atomic_dir(out) as tmp:
        (tmp / "a.txt").write_text("whole")
    assert (out / "a.txt").read_text() == "whole"
    assert [p.name for p in out.iterdir() if p.name != OUTPUT_MARKER] == ["a.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no lock or temporary left


def test_cli_bad_command_is_one_line():
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "no-such-command"], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_one_damped_mode_is_not_enough_for_rayleigh(tmp_path):
    p = write(
        tmp_path, GOOD + "[damping]\nmeasured_frequencies_hz = [20.0]\ndamping_ratios = [0.01]\n"
    )
    with pytest.raises(InputError, match="damping.measured_frequencies_hz: must have at least 2"):
        load_structure(p)


def test_parse_memo_parses_a_file_once_and_reads_edits(tmp_path, monkeypatch):
    """Within a memo the same bytes are parsed once, each load gets its own data (an
    override never leaks into the next load) and an edited file is parsed anew."""
    import tomllib

    parses = []
    real = tomllib.loads
    monkeypatch.setattr(tomllib, "loads", lambda s, **kw: parses.append(s) or real(s, **kw))
    p = write(tmp_path, GOOD)
    with parse_memo({}):
        a = load_toml(p, {"beam.length": 2.0})
        b = load_toml(p)
        assert len(parses) == 1
        assert a.data["beam"]["length"] == 2.0 and b.data["beam"]["length"] == 1.0
        p.write_text(GOOD.replace("length = 1.0", "length = 3.0"))
        assert load_toml(p).data["beam"]["length"] == 3.0 and len(parses) == 2
    load_toml(p)
    assert len(parses) == 3  # off outside the block
