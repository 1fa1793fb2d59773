"""Study files: good ones load into the documented problem, bad ones are refused by key."""

import math
import textwrap

import pytest

from absorber_opt.design.study import best_method, load_study, run
from absorber_opt.errors import InputError

GOOD = """
[host]
mass = 2.0
stiffness = 8.0e4
damping_ratio = 0.01

[objective]
kind = "drive"
frequencies_hz = [20.0, 40.0]
weights = [1.0, 0.5]

[[absorbers]]
mass_ratio = [0.1, 0.2]
damping_ratio = [0.005, 0.3]
tuning_hz = 20.0

[[absorbers]]
mass_ratio = 0.1
damping_ratio = 0.01
tuning_hz = [35.0, 45.0]

[constraints]
total_mass_ratio = 0.25

[solver]
methods = ["ipopt"]
"""


def write(tmp_path, text, name="study.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_good_study_loads_and_solves(tmp_path):
    st = load_study(write(tmp_path, GOOD))
    assert st.host.mass == 2.0
    assert st.host.damping == pytest.approx(2 * 0.01 * math.sqrt(8e4 * 2.0))
    assert st.objective.frequencies_hz == (20.0, 40.0)
    assert st.objective.weights == (1.0, 0.5)
    assert st.methods == ("ipopt",)
    prob = st.problem()
    assert [v.label for v in prob.variables] == [
        "absorbers[0].mass_ratio",
        "absorbers[0].damping_ratio",
        "absorbers[1].tuning_hz",
    ]
    out, sols = run(st)
    assert set(out["solutions"]) == {"ipopt"} and out["best"] == "ipopt"
    a = out["solutions"]["ipopt"]["absorbers"]
    assert a[0]["mass_ratio"] + a[1]["mass_ratio"] <= 0.25 + 1e-9
    assert a[1]["mass_ratio"] == pytest.approx(0.1) and a[1]["damping_ratio"] == pytest.approx(0.01)


def test_excitation_gives_drive_frequencies(tmp_path):
    text = GOOD.replace("frequencies_hz = [20.0, 40.0]\nweights = [1.0, 0.5]\n", "")
    text += "\n[excitation]\nrpm = 1500.0\norders = [1, 2]\nblades = 2\n"
    st = load_study(write(tmp_path, text))
    assert st.objective.frequencies_hz == (25.0, 50.0)
    assert st.objective.weights == (1.0, 1.0)


def test_model_host_with_both_reductions(tmp_path):
    base = GOOD.replace("mass = 2.0\nstiffness = 8.0e4\ndamping_ratio = 0.01\n", "")
    hosts = {}
    for red in ("static", "modal"):
        text = base.replace("[host]\n", f'[host]\nmodel = "test_beam"\nreduction = "{red}"\n')
        hosts[red] = load_study(write(tmp_path, text, f"{red}.toml")).host
    # same first natural frequency, different split of mass and stiffness
    assert hosts["static"].natural_frequency_hz == pytest.approx(
        hosts["modal"].natural_frequency_hz, rel=1e-12
    )
    assert hosts["static"].mass != pytest.approx(hosts["modal"].mass, rel=1e-3)


def test_shipped_default_study_is_the_two_order_problem():
    st = load_study("beam_absorbers")
    assert st.objective.kind == "drive"
    assert st.objective.frequencies_hz == (20.0, 40.0)
    assert st.methods == ("ipopt", "penalty")
    assert [s["mass_ratio"] for s in st.specs] == [(0.2, 0.25), (0.2, 0.25)]
    assert [s["damping_ratio"][0] for s in st.specs] == [0.005, 0.005]
    assert [s["tuning_hz"] for s in st.specs] == [20.0, 40.0]
    assert st.reference_absorbers is not None and len(st.reference_absorbers) == 2


BAD = [
    ("mass_ratio = [0.1, 0.2]", "mass_ratio = [0.2, 0.1]", "absorbers[0].mass_ratio", "inverted"),
    ("mass_ratio = [0.1, 0.2]", "mass_ratio = [0.2, 0.2]", "absorbers[0].mass_ratio", "empty"),
    ("mass_ratio = [0.1, 0.2]", "mass_ratio = [0.1]", "absorbers[0].mass_ratio", "2 entries"),
    ("mass = 2.0", "mass = -2.0", "host.mass", "> 0"),
    ("tuning_hz = 20.0", "tuning_hz = 20.0\ncolour = 3", "absorbers[0].colour", "unknown"),
    ("[constraints]", "[constraint]", "constraint", "unknown"),
    (
        "frequencies_hz = [20.0, 40.0]\nweights = [1.0, 0.5]",
        "",
        "objective.frequencies_hz",
        "needs frequencies",
    ),
    ('kind = "drive"', 'kind = "peak"', "objective.kind", "one of"),
    ('methods = ["ipopt"]', 'methods = ["newton"]', "solver.methods", "must be"),
    ("weights = [1.0, 0.5]", "weights = [1.0]", "objective.weights", "2 entries"),
    ("damping_ratio = [0.005, 0.3]", "damping_ratio = [0.005, 3.0]", "damping_ratio", "<= 1"),
    ("total_mass_ratio = 0.25", "total_mass_ratio = 0.15", "total_mass_ratio", "below"),
    ("damping_ratio = 0.01\n", "damping_ratio = 0.01\ndamping = 3.0\n", "host.damping_ratio", ""),
]


@pytest.mark.parametrize(("old", "new", "key", "words"), BAD)
def test_bad_studies_are_refused_naming_the_key(tmp_path, old, new, key, words):
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_study(p)
    msg = str(exc.value)
    assert str(p) in msg and key in msg and words in msg
    assert "\n" not in msg


def test_hinf_needs_a_band_and_bad_model_is_refused(tmp_path):
    text = GOOD.replace('kind = "drive"', 'kind = "hinf"')
    text = text.replace("frequencies_hz = [20.0, 40.0]\nweights = [1.0, 0.5]\n", "")
    with pytest.raises(InputError, match="objective.band_hz"):
        load_study(write(tmp_path, text))
    bad = GOOD.replace("mass = 2.0\nstiffness = 8.0e4\ndamping_ratio = 0.01\n", 'model = "nope"\n')
    with pytest.raises(InputError, match="host.model"):
        load_study(write(tmp_path, bad, "m.toml"))


def test_best_prefers_the_feasible_design_on_a_tie():
    class S:
        def __init__(self, method, f, v, ok=True):
            self.method, self.objective, self.max_constraint_violation = method, f, v
            self.success = ok

    sols = {"ipopt": S("ipopt", 1.0, 0.0), "penalty": S("penalty", 1.0 - 1e-9, 1e-8)}
    assert best_method(sols) == "ipopt"
    sols["penalty"] = S("penalty", 0.9, 1e-8)
    assert best_method(sols) == "penalty"
    assert best_method({"ipopt": S("ipopt", 1.0, 0.0, ok=False)}) is None


def test_beam_design_study_runs(tmp_path):
    """The reproduction writes its figures and tables and finds the optimum beats the print."""
    from thesis_case.beam_design import run as run_study

    res = run_study(tmp_path)
    for fig in res.figures:
        assert (tmp_path / fig.file).stat().st_size > 1000
    for t in res.tables:
        assert (tmp_path / f"{t.name}.csv").is_file() and (tmp_path / f"{t.name}.md").is_file()
    assert {f.source for f in res.figures} >= {"Fig. 4.2-2", "Fig. 4.2-3"}
    designs = {t.name: t for t in res.tables}["beam_design_absorbers"]
    objective = {row[0]: row[-1] for row in designs.rows}
    printed = objective["thesis (printed)"]
    assert all(v < printed for k, v in objective.items() if k != "thesis (printed)")
    assert len(res.discrepancies) >= 2
