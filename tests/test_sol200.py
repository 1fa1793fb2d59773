"""The SOL 200 refinement deck (absorber_opt.io.sol200) read back by pyNastran itself.

The shipped beam_modes design (models/beam_modes.toml, studies/beam_modes_absorbers.toml:
one tip absorber, H-infinity over 300-650 Hz, inch-pound-second deck) is written as a
SOL 200 section and read back with a plain pyNastran ``BDF`` (not our reader). Oracles,
none of them the writer's own numbers: the design's m, k, c (the solver's output, the
deck's input) converted to in-lbf-s here; the bounds from the study file's numbers,
mapped here; the design's response from a modal sum written here (the OP2's mass-
normalised modes, the absorber's dynamic stiffness); the model's ids from its BDF as
pyNastran reads it. Runs in the ``files`` environment (pyNastran 1.4.1 needs numpy<2).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
BEAM = Path(__file__).resolve().parents[2] / "shared" / "data" / "nastran" / "beam_modes"
IN_M, LBF_N = 0.0254, 0.45359237 * 9.80665
SLINCH_KG = LBF_N / IN_M  # lbf s^2 / in
N_PER_M = LBF_N / IN_M  # lbf/in and lbf s/in in SI


def _pynastran_missing() -> str | None:
    if int(np.__version__.split(".")[0]) >= 2:
        return f"pyNastran 1.4.1 needs numpy<2 (numpy {np.__version__} here): install [files]"
    try:
        import pyNastran  # noqa: F401
    except ImportError:
        return "pyNastran not installed: python3 -m pip install -e '.[nastran]'"
    return None


_MISSING = _pynastran_missing()
if _MISSING and os.environ.get("ABSORBER_OPT_REQUIRE_NASTRAN") == "1":
    raise RuntimeError(f"ABSORBER_OPT_REQUIRE_NASTRAN=1 but {_MISSING}")
needs_pynastran = pytest.mark.skipif(
    _MISSING is not None or not BEAM.is_dir(), reason=str(_MISSING or f"no test data at {BEAM}")
)


def _plain_read(path: Path, **kw):
    from pyNastran.bdf.bdf import BDF

    deck = BDF(debug=None)
    deck.read_bdf(str(path), **kw)
    return deck


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    from absorber_opt.design.study import load_study, study_path
    from absorber_opt.io.sol200 import study_sol200_design, write_sol200
    from absorber_opt.structures import load_structure

    study = load_study(study_path("beam_modes_absorbers"))
    best = study.solve("ipopt")
    assert best.success
    model = load_structure(study.host_info["model"])
    path = tmp_path_factory.mktemp("sol200") / "absorbers_sol200.bdf"
    write_sol200(path, model, study_sol200_design(study, best, model))
    return best.absorbers[0], model, path


def _response_in_per_lbf(model, absorber, f_hz) -> np.ndarray:
    """|x| (in) at g11.T2 under 1 lbf there: the modal sum of the mass-normalised modes
    with the absorber's dynamic stiffness -w^2 m (k + iwc) / (k + iwc - w^2 m) added."""
    w = 2 * math.pi * np.asarray(f_hz, float)
    phi = model.shapes[model.dofs.index("g11.T2")]
    wr = 2 * math.pi * model.frequencies_hz
    h = (phi**2 / (wr**2 - w[:, None] ** 2)).sum(axis=1)  # m/N, undamped modes
    m, k, c = absorber.mass, absorber.stiffness, absorber.damping
    ka = -(w**2) * m * (k + 1j * w * c) / (k + 1j * w * c - w**2 * m)
    return np.abs(h / (1 + h * ka)) * LBF_N / IN_M


@needs_pynastran
def test_absorber_and_design_variable_cards_equal_the_design(written):
    a, _, path = written
    deck = _plain_read(path, punch=True, xref=False)
    spec = tomllib.loads((REPO / "studies/beam_modes_absorbers.toml").read_text())["absorbers"][0]
    m, k, c = a.mass / SLINCH_KG, a.stiffness / N_PER_M, a.damping / N_PER_M
    (conm2,) = deck.masses.values()
    (spring,) = [e for e in deck.elements.values() if e.type == "CELAS1"]
    (damper,) = [e for e in deck.elements.values() if e.type == "CDAMP1"]
    assert len(deck.elements) == 2 and conm2.mass == pytest.approx(m, rel=1e-12)
    assert deck.properties[spring.pid].k == pytest.approx(k, rel=1e-6)  # PELAS: small field
    assert deck.properties[damper.pid].b == pytest.approx(c, rel=1e-12)
    (g,) = deck.nodes
    for e in (spring, damper):
        assert list(e.node_ids) == [g, 11] and int(e.c1) == int(e.c2) == 2
    # mass ratio fixed: no mass variable; tuning and damping ratio ranges: k and c boxes
    w_lo, w_hi = (2 * math.pi * f for f in spec["tuning_hz"])
    z_lo, z_hi = spec["damping_ratio"]
    assert isinstance(spec["mass_ratio"], float) and not deck.dvcrels
    want = {
        "ABSK1": (k, m * w_lo**2, m * w_hi**2),
        "ABSC1": (c, 2 * z_lo * m * w_lo, 2 * z_hi * m * w_hi),
    }
    assert {d.label: (d.xinit, d.xlb, d.xub) for d in deck.desvars.values()} == {
        label: pytest.approx(v, rel=1e-12) for label, v in want.items()
    }
    by_label = {d.label: d.desvar_id for d in deck.desvars.values()}
    relations = {
        (r.prop_type, r.pid, r.pname_fid, tuple(r.dvids), tuple(r.coeffs), r.c0)
        for r in deck.dvprels.values()
    }
    assert relations == {
        ("PELAS", spring.pid, "K1", (by_label["ABSK1"],), (1.0,), 0.0),
        ("PDAMP", damper.pid, "B1", (by_label["ABSC1"],), (1.0,), 0.0),
    }


@needs_pynastran
def test_responses_objective_and_limits_equal_the_designs(written):
    a, model, path = written
    deck = _plain_read(path, punch=True, xref=False)
    (freq,) = deck.frequencies.values()
    freqs = np.array(freq[0].freqs)
    grid = np.geomspace(300.0, 650.0, 80)  # the study's band and grid
    assert np.all(np.min(np.abs(freqs[:, None] / grid - 1), axis=0) < 1e-8)
    dense = np.geomspace(300.0, 650.0, 20001)
    r_dense = _response_in_per_lbf(model, a, dense)
    peaks = dense[1:-1][(r_dense[1:-1] > r_dense[:-2]) & (r_dense[1:-1] > r_dense[2:])]
    assert len(peaks) == 2  # the two fixed-point peaks, each in the FREQ set
    assert np.all(np.min(np.abs(freqs[:, None] / peaks - 1), axis=0) < 2e-4)
    dresps = sorted(deck.dresps.values(), key=lambda d: d.attb)
    assert [d.attb for d in dresps] == pytest.approx(sorted(freqs), rel=1e-12)
    for d in dresps:
        assert (d.response_type, d.atta, d.atti) == ("FRDISP", 2, [11])
    r = _response_in_per_lbf(model, a, freqs)
    (limits,) = deck.dconstrs.values()
    constrained = {dc.dresp_id: dc.uid for dc in limits}
    (objective,) = [d for d in dresps if d.dresp_id not in constrained]
    assert objective.attb == pytest.approx(freqs[np.argmax(r)], rel=1e-12)
    assert len(constrained) == len(dresps) - 1
    assert list(constrained.values()) == pytest.approx([r.max()] * len(constrained), rel=1e-6)
    text = path.read_text()
    assert f"$ DESOBJ(MIN) = {objective.dresp_id}\n" in text
    (darea,) = deck.dareas.values()
    assert (darea.nodes, darea.components, darea.scales) == ([11], [2], [1.0])  # 1 lbf
    (eigrl,) = deck.methods.values()
    assert eigrl.v2 >= 2 * freqs.max() and eigrl.norm == "MASS"


@needs_pynastran
def test_ids_clear_the_models_and_the_deck_runs_through_cross_referencing(written, tmp_path):
    from absorber_opt.io.nastran import read_bdf_model

    _, _, path = written
    for f in ("cbar_cbeam.blk",):
        shutil.copyfile(BEAM / f, tmp_path / f)
    shutil.copyfile(path, tmp_path / path.name)
    head = path.read_text().splitlines()
    first, last = head.index("$ SOL 200"), head.index("$ BEGIN BULK")
    case = "\n".join(line[2:] for line in head[first : last + 1])
    model_text = (BEAM / "beam_modes.dat").read_text()
    bulk = re.search(r"BEGIN BULK\n(.*)ENDDATA", model_text, re.S)[1]
    dat = tmp_path / "sol200.dat"
    dat.write_text(f"{case}\n{bulk}INCLUDE '{path.name}'\nENDDATA\n")
    full = _plain_read(dat, xref=True)  # every DVPREL1, DRESP1, RLOAD1 reference resolves
    ours = read_bdf_model(dat)  # and our reader (no code cards) reads it too
    original = _plain_read(BEAM / "beam_modes.dat", xref=True)
    assert full.sol == 200 and len(ours.dresps) == len(full.dresps) > 0
    sub = full.case_control_deck.subcases[1]
    assert sub.get_parameter("ANALYSIS")[0] == "MFREQ"
    assert int(full.case_control_deck.subcases[0].get_parameter("DESOBJ")[0]) in full.dresps
    for kind in ("nodes", "properties", "methods"):
        new = set(getattr(full, kind)) - set(getattr(original, kind))
        assert new and min(new) > max(getattr(original, kind)), kind
    new_elements = set(full.elements) | set(full.masses)
    old = set(original.elements) | set(original.masses)
    assert min(new_elements - old) > max(old) and len(new_elements - old) == 3


@needs_pynastran
def test_design_export_writes_the_sol200_deck_beside_the_include(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "absorber_opt",
            "design",
            "beam_modes_absorbers",
            "--export",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    deck = _plain_read(tmp_path / "out" / "absorbers_sol200.bdf", punch=True, xref=False)
    assert (tmp_path / "out" / "absorbers_nastran.bdf").is_file()
    assert len(deck.desvars) == 2 and len(deck.dresps) > 80


@pytest.mark.skipif(_MISSING is None, reason="pyNastran is importable here")
def test_without_pynastran_the_export_is_one_line_naming_the_extra():
    from absorber_opt.errors import InputError
    from absorber_opt.io.sol200 import Sol200Design, sol200_bdf

    with pytest.raises(InputError) as exc:
        sol200_bdf(None, Sol200Design((), (), {}, (), {}))
    assert "absorber_opt[nastran]" in str(exc.value) and "\n" not in str(exc.value)


@needs_pynastran
def test_a_free_mass_is_designed_through_dvcrel1_on_the_conm2(written, tmp_path):
    from absorber_opt.io.sol200 import parameter_bounds, sol200_design, write_sol200

    a, model, _ = written
    host_mass = a.mass / 0.05  # the study's fixed mass ratio
    spec = {"mass_ratio": (0.02, 0.08), "tuning_hz": (300.0, 600.0), "damping_ratio": (0.01, 0.5)}
    design = sol200_design(
        model,
        [(a, "g11.T2")],
        [parameter_bounds(spec, host_mass)],
        {"g11.T2": LBF_N},
        {"g11.T2": 1.0},
        kind="drive",
        frequencies_hz=[400.0, 500.0],
        weights=[1.0, 2.0],
    )
    path = write_sol200(tmp_path / "free_mass.bdf", model, design)
    deck = _plain_read(path, punch=True, xref=False)
    (rel,) = deck.dvcrels.values()
    (conm2,) = deck.masses.values()
    mass = next(d for d in deck.desvars.values() if d.label == "ABSM1")
    assert (rel.element_type, rel.eid, rel.cp_name, rel.dvids, rel.coeffs) == (
        "CONM2",
        conm2.eid,
        "M",
        [mass.desvar_id],
        [1.0],
    )
    lo, hi = 0.02 * host_mass / SLINCH_KG, 0.08 * host_mass / SLINCH_KG
    assert (mass.xinit, mass.xlb, mass.xub) == pytest.approx((conm2.mass, lo, hi), rel=1e-12)
    stiff = next(d for d in deck.desvars.values() if d.label == "ABSK1")
    w_lo, w_hi = 2 * math.pi * 300.0, 2 * math.pi * 600.0
    assert (stiff.xlb, stiff.xub) == pytest.approx((lo * w_lo**2, hi * w_hi**2), rel=1e-12)
    # drive: the objective is the larger weighted response, the other held at its own level
    r = _response_in_per_lbf(model, a, [400.0, 500.0])
    (limits,) = deck.dconstrs.values()
    (dc,) = limits
    held = deck.dresps[dc.dresp_id].attb
    assert held == [400.0, 500.0][int(np.argmin(r * [1.0, 2.0]))]
    assert dc.uid == pytest.approx(r[[400.0, 500.0].index(held)], rel=1e-6)


@pytest.mark.parametrize("name", ["footbridge_acceleration", "chatter_tool_point"])
def test_an_objective_the_deck_cannot_measure_is_refused_in_one_line(name):
    """The deck's responses are FRDISP displacements under forces: a design of another
    quantity (acceleration) or objective (chatter) would be refined for the wrong goal."""
    from absorber_opt.design.study import load_study, study_path
    from absorber_opt.errors import InputError
    from absorber_opt.io.sol200 import study_sol200_design

    study = load_study(study_path(name))
    with pytest.raises(InputError) as exc:
        study_sol200_design(study, None, None)
    assert "SOL 200 export" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("device", ["tmdi", "hysteretic"])
def test_a_device_other_than_the_tmd_gets_no_deck(device):
    """The deck's design variables are a TMD's CONM2 mass, PELAS spring and PDAMP damper:
    a TMDI's CONM2 there carried m alone (tuned 2.6 times too high), an elastomer's
    damper nothing. Refused in one line (``design --export`` then warns and writes no
    deck)."""
    from types import SimpleNamespace

    from absorber_opt.design.absorber import Absorber
    from absorber_opt.design.study import load_study, study_path
    from absorber_opt.errors import InputError
    from absorber_opt.io.sol200 import study_sol200_design

    kw = {"inertance": 0.1} if device == "tmdi" else {"loss_factor": 0.2}
    a = Absorber(0.2, 3500.0, 0.3 if device == "tmdi" else 0.0, device=device, **kw)
    study = load_study(study_path("beam_absorbers"))
    with pytest.raises(InputError) as exc:
        study_sol200_design(study, SimpleNamespace(absorbers=[a, a]), None)
    assert device in str(exc.value) and "\n" not in str(exc.value)
