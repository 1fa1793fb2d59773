"""Imported UFF files are read exactly or refused (issue 24, items 4 and 5).

Every case is a patched or cut copy of a file shipped with pyuff (../shared/data/uff):
the oracle is the text patched in here (the values, the fields of the UFF format), never
the importer's own output.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import pyuff  # noqa: E402  (a dependency)

from absorber_opt.errors import InputError  # noqa: E402
from absorber_opt.io.uff import read_uff  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "uff"
HOUSING = DATA / "heat_engine_housing.uff"
MODES55 = DATA / "uff55_translation.uff"
RECORD58 = DATA / "Sample_UFF58_ascii.uff"
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"test data not found at {DATA}")

# the housing's 2414 is a temperature (record 6: analysis type 1, characteristic 1 scalar,
# data type 2, 1 value); patched into a normal mode of 100 Hz and modal mass 4 (file units)
_REC6 = "         2         1         1         5         2         1\n"
_REC12 = "  0.00000E+00  0.00000E+00  0.00000E+00  0.00000E+00  0.00000E+00  0.00000E+00\n"


def _values(node: int) -> tuple[float, float, float]:
    return (0.1 * node, 0.2 + 0.01 * node, -0.3 - 0.02 * node)


def _housing(tmp_path: Path, *, complex_: bool = False, cs: str | None = None) -> Path:
    """heat_engine_housing.uff with its 2414 turned into a normal mode of three
    translations per node (real, or stored complex: Re/Im pairs); ``cs`` "rotated" or
    "identity" puts node 3's displacements in system 5, defined by an added 2420."""
    text = HOUSING.read_text()
    head, body = text.split("  2414\n", 1)
    data_type, ndv = (5, 3) if complex_ else (2, 3)
    body = body.replace(_REC6, f"{1:10d}{2:10d}{2:10d}{8:10d}{data_type:10d}{ndv:10d}\n", 1)
    body = body.replace(
        _REC12, f"{0:13.5E}{100.0:13.5E}{0:13.5E}{4.0:13.5E}" + 2 * f"{0:13.5E}" + "\n", 1
    )

    def row(m: re.Match) -> str:
        v = _values(int(m["node"]))
        vals = [x for t in v for x in (t, 0.0)] if complex_ else list(v)
        return f"{m['node']}\n" + "".join(f"{x:13.5E}" for x in vals) + "\n"

    body = re.sub(r"(?m)^(?P<node>\s+\d+)\n\s+2\.499\d\dE\+01\n", row, body)
    if cs is not None:
        head = head.replace(
            "         3         0         0        11\n",
            "         3         0         5        11\n",
        )
    p = tmp_path / "housing.uff"
    p.write_text(head + "  2414\n" + body)
    if cs is not None:
        rot = np.eye(3) if cs == "identity" else np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])
        pyuff.UFF(str(p)).write_sets(
            pyuff.prepare_2420(
                Part_UID=1,
                Part_Name="None",
                CS_sys_labels=[5],
                CS_types=[0],
                CS_colors=[8],
                CS_names=["CS5"],
                CS_matrices=[np.vstack([rot, np.zeros(3)])],
            ),
            mode="add",
        )
    return p


def test_2414_translations_are_read_by_the_value_count(tmp_path):
    model = read_uff(_housing(tmp_path))
    assert model.dofs[:3] == ("g1.T1", "g1.T2", "g1.T3") and len(model.dofs) == 30
    assert model.frequencies_hz.tolist() == [100.0]
    for n in (1, 7, 10):  # the ratios of the patched values, whatever the units
        t1, t2, t3 = (model.shape_at(f"g{n}.T{c}")[0] for c in (1, 2, 3))
        a, b, c = _values(n)
        assert t2 / t1 == pytest.approx(b / a, rel=1e-5)
        assert t3 / t1 == pytest.approx(c / a, rel=1e-5)


def test_2414_stored_complex_is_refused_not_read_as_six_components(tmp_path):
    with pytest.raises(InputError, match=r"housing\.uff: dataset 2414.*complex"):
        read_uff(_housing(tmp_path, complex_=True))


def test_local_displacement_system_is_refused_and_the_global_one_recorded(tmp_path):
    with pytest.raises(InputError, match=r"node 3 .*local coordinate system 5"):
        read_uff(_housing(tmp_path, cs="rotated"))
    model = read_uff(_housing(tmp_path, cs="identity"))  # system 5 has the global axes
    assert model.meta["disp_cs"][3] == 5 and model.meta["disp_cs"][1] == 0


def _cut(src: Path, dst: Path, fraction: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


def test_a_uff_cut_inside_a_mode_is_refused(tmp_path):
    assert read_uff(MODES55, "SI", mass_normalised=True).n_modes == 3
    cut = _cut(MODES55, tmp_path / "cut.uff", 0.9)  # inside the third mode's dataset
    with pytest.raises(InputError, match=r"cut\.uff: truncated"):
        read_uff(cut, "SI", mass_normalised=True)


def test_a_record_cut_or_with_a_wrong_num_pts_is_refused(tmp_path):
    from absorber_opt.analysis.records import read_uff_records

    cut = _cut(RECORD58, tmp_path / "cut58.uff", 0.5)  # its only dataset, cut
    with pytest.raises(InputError, match=r"cut58\.uff: truncated"):
        read_uff_records(cut)
    text = RECORD58.read_text()
    assert "     79292  " in text.splitlines()[8]  # record 7: ordinate type, num_pts
    bad = tmp_path / "num_pts.uff"
    bad.write_text(text.replace("     79292  ", "     79000  ", 1))
    with pytest.raises(InputError, match=r"num_pts 79000 .* 79292 values"):
        read_uff_records(bad)


def _modes55(tmp_path: Path, freq="1.00000e+01", mass="1.00000e+00", zeta="0.00000e+00"):
    """uff55_translation.uff with mode 1's record 8 (frequency, modal mass, viscous and
    hysteretic damping) patched."""
    text = MODES55.read_text()
    old = "  1.00000e+01  0.00000e+00  0.00000e+00  0.00000e+00\n"
    assert old in text
    new = "".join(f"{float(x):13.5e}" for x in (freq, mass, zeta, 0.0)) + "\n"
    text = text.replace(old, new, 1).replace(
        "  0.00000e+00  0.00000e+00  0.00000e+00\n", "  1.00000e+00  0.00000e+00  0.00000e+00\n"
    )
    p = tmp_path / "m55.uff"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("field", "value", "what"),
    [
        ("zeta", "-0.5", "damping ratio"),  # an unstable design was "Solve_Succeeded"
        ("zeta", "50", "damping ratio"),
        ("mass", "4.5e-37", "modal mass"),  # a "success" on a host of ~1e-37 kg
        ("freq", "2.76e18", "frequency"),
    ],
)
def test_implausible_modal_values_face_the_hand_given_ranges(tmp_path, field, value, what):
    good = read_uff(_modes55(tmp_path), "SI")
    assert good.frequencies_hz[0] == 10.0 and good.generalised_masses[0] == 1.0
    p = _modes55(tmp_path, **{field: value})
    with pytest.raises(InputError, match=rf"m55\.uff: mode \d .*{what}: .*plausible range"):
        read_uff(p, "SI")


def test_a_negative_frequency_is_not_a_rigid_body_mode(tmp_path):
    with pytest.raises(InputError, match="negative frequency"):
        read_uff(_modes55(tmp_path, freq=-456.0), "SI")
    assert math.isclose(read_uff(_modes55(tmp_path, freq=-0.01), "SI").frequencies_hz[0], -0.01)


def test_shipped_samples_still_read(tmp_path):
    shutil.copyfile(HOUSING, tmp_path / "h.uff")
    with pytest.raises(InputError, match="no normal-mode shapes"):  # a temperature field
        read_uff(tmp_path / "h.uff")


def test_a_shape_no_structure_has_is_refused_in_one_line(tmp_path):
    """A mass-normalised translation of 1e30 kg^-1/2 (a modal mass of 1e-60 kg at a point,
    below the lightest host's 1e-6 kg) patched into uff55_translation.uff: refused where
    it is read (a red-team pass found it surfacing as "no flexible mode moves g4.T1")."""
    text = MODES55.read_text()
    first = " -1.46518e+00 -1.46518e+00 -1.46518e+00\n"
    assert text.count(first) == 1  # mode 1, node 1
    bad = tmp_path / "big.uff"
    bad.write_text(text.replace(first, "  1.00000e+30 -1.46518e+00 -1.46518e+00\n"))
    with pytest.raises(InputError, match=r"mode 1 \(10 Hz\): shape 1e\+30 kg\^-1/2 at node 1 T1"):
        read_uff(bad, units="SI", mass_normalised=True)
    # the unpatched file's largest shape is a plausible modal mass at a point
    model = read_uff(MODES55, units="SI", mass_normalised=True)
    assert 1.0 / np.max(np.abs(model.shapes)) ** 2 > 1e-6
