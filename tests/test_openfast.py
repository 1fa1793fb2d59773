"""OpenFAST StC files: written through openfast-io, read back by openfast-io's own reader.

The oracle is openfast-io's ``InputReader_OpenFAST.read_StC`` (not this package's reader):
every value it gives back must equal the design in SI to the digits printed in the file.
"""

import json
import math
import sys

import pytest

pytest.importorskip("openfast_io", reason="needs the openfast extra: pip install -e '.[openfast]'")

from openfast_io.FAST_reader import InputReader_OpenFAST  # noqa: E402

from absorber_opt.cli import main  # noqa: E402
from absorber_opt.design.absorber import Absorber  # noqa: E402
from absorber_opt.errors import InputError  # noqa: E402
from absorber_opt.io.openfast import StCPlacement, write_stc  # noqa: E402

G = 9.80665
DESIGN = [
    Absorber(12.345678901234, 4.56789123456e4, 37.1234567891),
    Absorber(0.987654321, 1.0e6 / 3.0, 0.1),
    Absorber(250.0, 2.5e5, 1.0e3 / 7.0),
]
PLACES = [
    StCPlacement(1, "Z", (0.25, -1.5, 1.0 / 3.0)),
    StCPlacement(1, "X", (0.0, 0.0, -10.0)),
    StCPlacement(2, None, (1.0, 2.0, 3.0)),
]


def openfast_read(path):
    """openfast-io's own reading of one StC file (ServoDyn assumed in the same folder)."""
    r = InputReader_OpenFAST()
    r.FAST_directory = str(path.parent)
    r.fst_vt["Fst"]["ServoFile"] = "ServoDyn.dat"
    return r.read_StC(path.name)


def printed(path, key):
    """The number printed on ``key``'s line of the file, as text."""
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) > 1 and parts[1] == key:
            return parts[0]
    raise AssertionError(f"{key} not in {path}")


def test_every_value_read_back_equals_the_design(tmp_path):
    stroke = 0.0123456789
    paths = write_stc(tmp_path, DESIGN, PLACES, stroke_m=stroke)
    assert [p.name for p in paths] == ["StC_1.dat", "StC_2.dat", "StC_3.dat"]
    for path, a, place in zip(paths, DESIGN, PLACES, strict=True):
        vt = openfast_read(path)
        moving = {1: (place.direction,), 2: ("X", "Y")}[place.dof_mode]
        assert vt["StC_DOF_MODE"] == place.dof_mode
        for d, x in zip("XYZ", place.location_m, strict=True):
            on = d in moving
            assert vt[f"StC_P_{d}"] == x and float(printed(path, f"StC_P_{d}")) == x
            assert vt[f"StC_{d}_DOF"] is (on and place.dof_mode == 1)
            assert vt[f"StC_{d}_M"] == (a.mass if on and place.dof_mode == 1 else 0.0)
            assert vt[f"StC_{d}_K"] == (a.stiffness if on else 0.0)
            assert vt[f"StC_{d}_C"] == (a.damping if on else 0.0)
            # the stops from the stroke limit, with stops 100 times stiffer than the spring
            # and damped at the absorber's own damping ratio: c sqrt(100 k / k) = 10 c
            assert vt[f"StC_{d}_PSP"] == (stroke if on else 0.0)
            assert vt[f"StC_{d}_NSP"] == (-stroke if on else 0.0)
            assert vt[f"StC_{d}_KS"] == (100.0 * a.stiffness if on else 0.0)
            assert vt[f"StC_{d}_CS"] == pytest.approx(10.0 * a.damping if on else 0.0, rel=1e-15)
        assert vt["StC_Omni_M"] == (a.mass if place.dof_mode == 2 else 0.0)
        for key in ("StC_X_M", "StC_Y_M", "StC_Z_M", "StC_X_K", "StC_Z_C", "StC_Z_PSP"):
            assert float(printed(path, key)) == vt[key]  # the printed digits are the value
        # OpenFAST offsets the weight of the vertical (Z) absorber only
        assert vt["StC_Z_PreLd"] == ("gravity" if moving == ("Z",) else "none")
        assert vt["StC_CMODE"] == 0 and vt["Use_F_TBL"] is False


def test_preload_as_a_force_is_the_weight_in_newtons(tmp_path):
    a = DESIGN[0]
    (path,) = write_stc(tmp_path / "tmd.dat", [a], PLACES[0], stroke_m=0.5, preload="force")
    assert float(openfast_read(path)["StC_Z_PreLd"]) == a.mass * G
    (moon,) = write_stc(
        tmp_path / "moon.dat", [a], PLACES[0], stroke_m=0.5, preload="force", gravity_m_s2=1.62
    )
    assert float(openfast_read(moon)["StC_Z_PreLd"]) == a.mass * 1.62


def test_omnidirectional_xyz_and_no_vertical_axis(tmp_path):
    a = DESIGN[2]
    (xyz,) = write_stc(tmp_path / "xyz.dat", [a], StCPlacement(3, None), stroke_m=0.2)
    vt = openfast_read(xyz)
    assert vt["StC_Omni_M"] == a.mass and vt["StC_Z_K"] == a.stiffness
    assert vt["StC_Z_NSP"] == -0.2 and vt["StC_Z_PreLd"] == "gravity"
    # a blade StC: its frame turns with the rotor, so no constant preload is written
    (blade,) = write_stc(
        tmp_path / "b.dat", [a], StCPlacement(1, "Z"), stroke_m=0.2, vertical_axis=None
    )
    assert openfast_read(blade)["StC_Z_PreLd"] == "none"


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"placements": StCPlacement(5, None)}, "StC_DOF_MODE 5 is not supported"),
        ({"placements": StCPlacement(6, None)}, "StC_DOF_MODE 6 is not supported"),
        ({"placements": StCPlacement(1, "W")}, "direction: 'W'"),
        ({"placements": StCPlacement(2, "Z")}, "direction: StC_DOF_MODE 2"),
        ({"vertical_axis": "X"}, "vertical_axis: 'X'"),
        ({"stroke_m": 0.0}, "stroke_m: 0.0"),
        ({"stroke_m": math.nan}, "stroke_m: nan"),
        ({"preload": "weight"}, "preload: 'weight'"),
    ],
)
def test_unsupported_modes_and_bad_options_refused_in_one_line(tmp_path, kwargs, key):
    options = {"placements": StCPlacement(), "stroke_m": 0.1, **kwargs}
    with pytest.raises(InputError) as e:
        write_stc(tmp_path, DESIGN, **options)
    assert key in str(e.value) and "\n" not in str(e.value)
    assert not list(tmp_path.iterdir())  # nothing written


def test_missing_extra_named_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "openfast_io.FAST_writer", None)
    with pytest.raises(InputError, match=r"pip install 'absorber_opt\[openfast\]'"):
        write_stc(tmp_path, DESIGN[:1], stroke_m=0.1)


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


def test_design_export_adds_the_stc_files(capsys, tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(SMALL)
    out_dir = tmp_path / "out"
    argv = [
        "design",
        str(study),
        "--json",
        "--export",
        str(out_dir),
        "--openfast-stc",
        "--stc-direction",
        "Y",
        "--stc-stroke",
        "0.015",
        "--stc-location",
        "0",
        "0",
        "2.5",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert {p.rsplit("/", 1)[-1] for p in out["exported"]} >= {"design.json", "StC_1.dat"}
    design = json.loads((out_dir / "design.json").read_text())
    (a,) = design["absorbers"]
    vt = openfast_read(out_dir / "StC_1.dat")
    assert vt["StC_Y_DOF"] is True and vt["StC_X_DOF"] is False
    assert vt["StC_Y_M"] == a["mass_kg"] and vt["StC_Y_K"] == a["stiffness_N_per_m"]
    assert vt["StC_Y_C"] == a["damping_Ns_per_m"]
    assert (vt["StC_Y_PSP"], vt["StC_Y_NSP"], vt["StC_P_Z"]) == (0.015, -0.015, 2.5)
    assert vt["StC_Z_PreLd"] == "none"


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--export", "OUT"], "give --stc-stroke (m)"),
        (["--stc-stroke", "0.01"], "go with --export DIR"),
    ],
)
def test_design_openfast_stc_refused_before_the_solve(capsys, tmp_path, extra, says):
    study = tmp_path / "s.toml"
    study.write_text(SMALL)
    argv = ["design", str(study), "--openfast-stc"]
    argv += [str(tmp_path / "out") if x == "OUT" else x for x in extra]
    assert main(argv) == 2
    cap = capsys.readouterr()
    assert says in cap.err and len(cap.err.strip().splitlines()) == 1
    assert cap.out == "" and not (tmp_path / "out").exists()


def test_read_stc_is_openfast_ios_reading_and_refuses_other_files(tmp_path):
    from absorber_opt.io.openfast import read_stc

    (path,) = write_stc(tmp_path / "a.dat", DESIGN[:1], PLACES[0], stroke_m=0.1)
    assert read_stc(path) == openfast_read(path)
    bad = tmp_path / "ElastoDyn.dat"
    bad.write_text("------- ELASTODYN INPUT FILE -------\nnot an StC file\n")
    with pytest.raises(InputError, match="not a readable OpenFAST StC file") as e:
        read_stc(bad)
    assert "\n" not in str(e.value)
