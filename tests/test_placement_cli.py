"""Issue 22, placement through a study file and ``absorber-opt design``: ``at`` lists
candidate dofs, ``count`` absorbers are placed. The oracle solves every pair here, each
on its own design problem built by hand on the same modal host, by a multistart of the
test's own (IPOPT from Sobol points of a seed of the test's)."""

from __future__ import annotations

import json
from itertools import combinations

import pytest

from absorber_opt.cli import main

CANDIDATES = ("w5", "w6", "w7", "w8", "w9", "w10")
SPEC = {"mass_ratio": (0.05, 0.15), "damping_ratio": (0.005, 0.5), "tuning_hz": (15.0, 45.0)}
STUDY = """
[host]
kind = "modal"
model = "test_beam"
method = "lumped"
segments = 10
modes = 3
reference = "w10"

[objective]
kind = "drive"

[[absorbers]]
at = ["w5", "w6", "w7", "w8", "w9", "w10"]
count = 2
mass_ratio = [0.05, 0.15]
damping_ratio = [0.005, 0.5]
tuning_hz = [15.0, 45.0]

[[load_cases]]
forces = [{ dof = "w10", amplitude_N = 1.0 }]
frequencies_hz = [20.0, 40.0]

[[outputs]]
dof = "w10"
[[outputs]]
dof = "w6"
weight = 0.5

[solver]
methods = ["ipopt"]

[check]
band_hz = [5.0, 60.0]
"""


def _direct_objectives(sobol_log2: int) -> dict:
    """Every pair solved on a ModalDesignProblem built here (beam_modal's beam, 3 modes),
    each by a multistart of the test's own: IPOPT from the problem's default start and from
    ``2**sobol_log2`` scrambled Sobol points of the scaled box (a seed of the test's), the
    best successful kept. The placement's physical starts are not used."""
    from scipy.stats import qmc

    from absorber_opt.design.modal_host import modal_host
    from absorber_opt.design.modal_problem import ModalDesignProblem
    from absorber_opt.structures import load_structure

    mck = load_structure("models/test_beam.toml").mck("lumped", 10)
    host = modal_host(mck, list(CANDIDATES), n_modes=3, residual=True, reference="w10")
    points = qmc.Sobol(6, scramble=True, seed=2024).random_base2(sobol_log2)
    out = {}
    for pair in combinations(CANDIDATES, 2):
        prob = ModalDesignProblem(host)
        for d in pair:
            prob.add_absorber(at=d, **SPEC)
        prob.add_load_case({"w10": 1.0}, (20.0, 40.0), (1.0, 1.0), "tip")
        prob.set_outputs({"w10": 1.0, "w6": 0.5})
        prob.minimize("drive")
        sols = [prob.solve("ipopt"), *(prob.solve("ipopt", x0=x0) for x0 in points)]
        assert any(s.success for s in sols)
        out[pair] = min(s.objective for s in sols if s.success)
    return out


def _placed(path, capsys, *args) -> dict:
    assert main(["design", str(path), "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def _check_ranking(out: dict, direct: dict) -> None:
    """The kept pair is the best of the direct solves, at its objective to 1e-6; no row is
    worse than its pair's direct multistart."""
    best = min(direct, key=direct.get)
    rows = out["placement"]
    assert len(rows) == 15 and all(r["success"] for r in rows)
    assert tuple(rows[0]["dofs"]) == best
    assert rows[0]["objective"] == pytest.approx(direct[best], rel=1e-6)
    assert [r["objective"] for r in rows] == sorted(r["objective"] for r in rows)
    for r in rows:
        assert r["objective"] <= direct[tuple(r["dofs"])] * (1 + 1e-6), r
    sol = out["solutions"]["ipopt"]  # the kept design is the best pair's, at its optimum
    assert [a["at"] for a in sol["absorbers"]] == list(best)
    assert sol["objective"] == pytest.approx(direct[best], rel=1e-6)


def test_design_places_two_absorbers_at_the_best_pair(tmp_path, capsys):
    """The Must-hold: 6 candidates, 2 absorbers, the chosen pair the best of all 15 pairs,
    each solved here by a 5-start multistart."""
    path = tmp_path / "place.toml"
    path.write_text(STUDY)
    _check_ranking(_placed(path, capsys, "--jobs", "2"), _direct_objectives(2))


@pytest.mark.slow
def test_the_best_pair_holds_against_a_17_start_multistart(tmp_path, capsys):
    path = tmp_path / "place.toml"
    path.write_text(STUDY)
    out = _placed(path, capsys, "--engine", "serial")
    _check_ranking(out, _direct_objectives(4))
    assert main(["design", str(path), "--engine", "serial"]) == 0
    text = capsys.readouterr().out
    best = out["placement"][0]["dofs"]
    assert "placement: 15 placements ranked" in text and ", ".join(best) in text


@pytest.mark.parametrize(
    "edit, key",
    [
        (('"w9", "w10"]', '"w9", "w99"]'), "absorbers[0].at"),
        (('"w9", "w10"]', '"w9", "w9"]'), "absorbers[0].at"),
        (("count = 2", "count = 7"), "absorbers[0].count"),
    ],
)
def test_bad_placement_is_one_line_naming_the_key(tmp_path, capsys, edit, key):
    path = tmp_path / "bad.toml"
    path.write_text(STUDY.replace(*edit))
    assert main(["design", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(path) in err and key in err


def test_count_without_candidates_is_refused(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(STUDY.replace('at = ["w5", "w6", "w7", "w8", "w9", "w10"]', 'at = "w10"'))
    assert main(["design", str(path)]) == 2
    assert "absorbers[0].count: unknown key" in capsys.readouterr().err


def test_dask_engine_ranks_as_the_processes_do(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = tmp_path / "one.toml"
    three = STUDY.replace('["w5", "w6", "w7", "w8", "w9", "w10"]', '["w8", "w9", "w10"]')
    path.write_text(three.replace("count = 2", "count = 1"))
    ranks = {}
    for engine in ("processes", "dask"):
        assert main(["design", str(path), "--json", "--engine", engine]) == 0
        ranks[engine] = json.loads(capsys.readouterr().out)["placement"]
    assert [r["dofs"] for r in ranks["dask"]] == [r["dofs"] for r in ranks["processes"]]
    got = [r["objective"] for r in ranks["dask"]]
    assert got == pytest.approx([r["objective"] for r in ranks["processes"]], rel=1e-12)


def test_an_unresolved_placement_is_never_solved_without_its_absorbers(tmp_path):
    from absorber_opt.design.study import load_study
    from absorber_opt.errors import InputError

    path = tmp_path / "place.toml"
    path.write_text(STUDY)
    with pytest.raises(InputError, match="absorbers.at lists candidates"):
        load_study(path).problem()
