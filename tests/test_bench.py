"""``absorber-opt bench --quick``: structure and accuracy only (never a time threshold)."""

from __future__ import annotations

import json
import math

import pytest

from absorber_opt.cli import main

CASE_KEYS = {
    "states",
    "modes",
    "method",
    "kernel",
    "bound_s",
    "kernel_s",
    "toolkit_s",
    "kernel_over_bound",
    "kernel_verdict",
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from absorber_opt.cli.bench import run_benchmarks

    return run_benchmarks(quick=True)


def test_frf_benchmark_structure_and_accuracy(quick):
    frf = quick["frf"]
    small, large = frf["cases"]
    for case in (small, large):
        assert CASE_KEYS <= set(case)
        assert case["method"] == "coupled"
        assert all(math.isfinite(case[k]) and case[k] > 0 for k in ("bound_s", "kernel_s"))
        r = case["kernel_over_bound"]
        assert r["min"] <= r["max"] and r["best"] > 0
        # a ratio of two times of the same run, never a threshold on either
        assert r["best"] == pytest.approx(case["kernel_s"] / case["bound_s"])
    assert small["states"] >= 400 and large["states"] > small["states"]
    assert small["max_rel_diff"] <= 1e-8
    # both against an independent refined direct solve of the same system
    assert small["reference"]["toolkit_rel_err"] <= 1e-10
    assert small["reference"]["python_control_rel_err"] <= 1e-8
    assert "python_control_over_toolkit" in small and "python_control_s" not in large
    assert quick["threads"]["OPENBLAS_NUM_THREADS"] == "1"


@pytest.mark.slycot
def test_frf_benchmark_compares_against_slycot(quick):
    # python-control's compiled paths, where slycot is installed (numpy 2 only)
    assert quick["frf"]["slycot"] is True


def test_sweep_is_reported(quick):
    sweep = quick["sweep"]
    if sweep is None:
        pytest.skip("absorber_opt.bench.sweep not available")
    assert {"solves", "ipopt_designs_per_s", "slsqp_designs_per_s", "ratio"} <= set(sweep)
    assert sweep["solves"] == 20
    assert sweep["ipopt_failures"] == 0 and sweep["slsqp_failures"] == 0
    # a ratio, never a threshold: only that it is the ratio of the two rates
    assert sweep["ratio"] == pytest.approx(
        sweep["ipopt_designs_per_s"] / sweep["slsqp_designs_per_s"]
    )
    # both reach the same optimum (every bound active: the designs coincide), as in
    # test_design_solvers.test_sweep_benchmark_small
    assert sweep["max_relative_objective_diff"] < 1e-8
    # the stacked NLP (all speeds in one solve) reaches the same optima (issue 13: 1e-8)
    assert sweep["stacked_success"]
    assert sweep["stacked_max_relative_objective_diff"] < 1e-8
    assert sweep["stacked_ratio"] == pytest.approx(
        sweep["stacked_designs_per_s"] / sweep["slsqp_designs_per_s"]
    )


def test_cli_text_and_json(capsys, monkeypatch, quick):
    import absorber_opt.cli.bench as bench

    monkeypatch.setattr(bench, "run_benchmarks", lambda q=False: quick)
    row = {"time_s": 1.0, "spread": 0.0, "repeats": 1, "modes": 30, "absorbers": 4}
    modal = {
        "model": "m",
        "objective": "hinf",
        "target": row | {"target_s": 1.0},
        "by_modes": [row],
        "by_absorbers": [row],
    }
    monkeypatch.setattr(bench, "run_modal_benchmark", lambda q=False: modal)  # its own test
    monkeypatch.setattr(bench, "run_nabs_benchmark", lambda q=False: NABS)  # its own test
    monkeypatch.setattr(bench, "run_devices_benchmark", lambda q=False: {"error": "boom"})
    monkeypatch.setattr(bench, "run_commands_benchmark", lambda q=False: {"not_run": "x"})
    assert main(["bench", "--quick", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["frf"]["cases"] == quick["frf"]["cases"]
    # a module that failed still lets every other run, and its rows say so
    assert got["devices"] == {"error": "boom"} and got["nabs"] == NABS
    names = [t["name"] for t in got["targets"]]
    assert (
        len(names) == len(set(names)) == 30
    )  # every target named in issues 21-23 (6 of them outputs)
    assert main(["bench", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "division bound" in out and "target" in out and "OPENBLAS_NUM_THREADS=1" in out
    assert "N absorbers on a 1-DOF host" in out and "growth exponent in N" in out
    assert "devices: FAILED: boom" in out and "Targets (verdicts only" in out


def test_tail_boom_timing_reports_its_error_against_direct_solves():
    """The tail-boom entry on a small mesh: the method, the times and the error against
    scipy's sparse direct solves (at ~400 states the fast path holds 1e-10); the text."""
    from absorber_opt.bench.frf import tail_boom_timing
    from absorber_opt.cli.bench import _frf_lines

    tb = tail_boom_timing(n_elements=33, n_frequencies=50)
    assert tb["method"] == "coupled" and tb["states"] == 2 * (201 + 2)
    assert len(tb["direct_probe_hz"]) == 5
    assert tb["max_rel_err_vs_direct"] < 1e-10
    assert all(tb[k] >= 0 for k in ("build_s", "frf_s", "frf_wall_s"))
    text = "\n".join(_frf_lines({"frequencies": 50, "repeats": 1, "cases": [], "tail_boom": tb}))
    assert "incl. eigen-decomposition" in text and "error vs sparse direct solve" in text


def _row(n, t, ok=True):
    row = {"absorbers": n, "time_s": t, "success": ok, "objective": 1.0, "iterations": 9}
    return row | {"engine": "", "cpu_s": t}


NABS = {
    "host": "h",
    "band_hz": [0.5, 1.5],
    "hinf": {
        "rows": [_row(1, 0.1), _row(2, 0.2)],
        "skipped": [],
        "exponent": 1.0,
        "target_absorbers": 2,
        "target_s": 3.0,
        "target_time_s": 0.2,
        "target_success": True,
    },
    "h2": {
        "rows": [_row(1, 0.1)],
        "skipped": [2],
        "exponent": None,
        "target_absorbers": 2,
        "target_s": 1.0,
        "target_time_s": None,
        "target_success": None,
    },
}


def _verdicts(result, quick=False):
    from absorber_opt.bench.targets import rows

    return {t["name"]: t["verdict"] for t in rows(result, quick)}


def test_target_rows_judge_only_what_was_measured():
    """A verdict only on a row measured at its own size: a missing size, a failed or
    missing module and a --quick reduction are "not measured (reason)"; a measured row is
    met or NOT MET on its limit (CPU time, and for N <= 2 faster than SLSQP)."""
    v = _verdicts({"nabs": NABS, "devices": {"error": "boom"}})
    assert v["hinf 1-DOF N=1 (and vs SLSQP grid)"] == "met"  # 0.1 s < 0.3 s, no SLSQP row
    assert v["hinf 1-DOF N=2 (and vs SLSQP grid)"] == "met"
    assert v["hinf 1-DOF N=16"] == "not measured (N=16 not in this run)"
    assert v["device tmdi design / TMD's"] == "not measured (devices failed: boom)"
    assert v["simulate tail boom 6394 st. 10 s 2 kHz"] == "not measured (simulate not run)"
    assert v["FRF kernel / division bound, 404 st."].startswith("not measured (")
    slow = {"hinf": {**NABS["hinf"], "rows": [_row(1, 0.1), _row(2, 0.31)]}}
    assert _verdicts({"nabs": slow})["hinf 1-DOF N=2 (and vs SLSQP grid)"] == "NOT MET"
    beaten = _row(1, 0.1) | {
        "slsqp_grid": {"cpu_s": 0.05, "iterations": 3, "true_peak": 2.0},
        "slsqp_over_ipopt": {"median": 0.5, "min": 0.4, "max": 0.6},
    }
    lost = {"hinf": {**NABS["hinf"], "rows": [beaten]}}
    assert _verdicts({"nabs": lost})["hinf 1-DOF N=1 (and vs SLSQP grid)"] == "NOT MET"
    dev = {
        "repeats": 3,
        "rows": [
            {
                "device": d,
                "cpu_s": 1.0,
                "ratio": r,
                "ratio_min": r,
                "ratio_max": r,
                "iterations": [9],
                "success": True,
            }
            for d, r in (
                ("tmd", 1.0),
                ("tmdi", 1.5),
                ("parallel", 2.5),
                ("series", 1.0),
                ("hysteretic", 1.0),
            )
        ],
    }
    v = _verdicts({"devices": dev})
    assert v["device tmdi design / TMD's"] == "met"
    assert v["device parallel design / TMD's"] == "NOT MET"
    assert _verdicts({"devices": dev}, quick=True)["device tmdi design / TMD's"] == (
        "not measured (--quick: 2 repeats)"
    )


def test_nabs_text_reports_every_row():
    from absorber_opt.cli.bench import _nabs_text

    text = _nabs_text(NABS).splitlines()
    assert "growth exponent in N 1.00" in text[2] and "not run: N=[2]" in text[3]
    assert "N=1 0.1 s (9 it)" in text[1]


def test_nabs_growth_exponent_and_quick_run():
    from absorber_opt.bench.nabs import growth_exponent, run

    # t = 0.1 N^2 exactly: slope 2
    assert growth_exponent([_row(n, 0.1 * n * n) for n in (1, 2, 4, 8)]) == pytest.approx(2.0)
    r = run(quick=True)
    for kind in ("hinf", "h2"):
        rows = r[kind]["rows"]
        assert [x["absorbers"] for x in rows] == [1, 4] and all(x["success"] for x in rows)
    assert r["hinf"]["rows"][1]["engine"] == "peak tracking"
    # one absorber, hinf: the same optimum by peak tracking (another method)
    from absorber_opt.bench.nabs import problem

    new = problem(1, "hinf").solve("ipopt", engine="tracking")
    assert r["hinf"]["rows"][0]["objective"] == pytest.approx(new.objective, rel=1e-9)


def test_nabs_times_every_row_however_slow(monkeypatch):
    """A row over any budget is still timed and reported (no BUDGET_S skipping), and a hinf
    row carries the SLSQP-on-a-grid alternative."""
    from absorber_opt.bench import nabs

    def slow(n, kind):
        row = {"absorbers": n, "time_s": 100.0, "cpu_s": 50.0, "success": True}
        return row | {"objective": 1.0, "iterations": 1, "engine": "x"}

    monkeypatch.setattr(nabs, "solve_time", slow)
    monkeypatch.setattr(nabs, "slsqp_grid", lambda n: {"time_s": 1.0, "cpu_s": 25.0})
    d = nabs.series("hinf", (1, 2, 4), repeats=3)
    assert [r["absorbers"] for r in d["rows"]] == [1, 2, 4] and d["skipped"] == []
    assert all("slsqp_grid" in r for r in d["rows"])
    # over the budget: timed once, not repeated; the ratio of the same repetition's times
    assert all(r["repeats"] == 1 and r["iterations_each"] == [1] for r in d["rows"])
    assert d["rows"][0]["slsqp_over_ipopt"] == {"median": 0.5, "min": 0.5, "max": 0.5}
    monkeypatch.setattr(nabs, "BUDGET_S", 1000.0)  # within it: every repetition kept
    d = nabs.series("hinf", (1,), repeats=3)
    assert d["rows"][0]["repeats"] == 3 and d["rows"][0]["iterations_each"] == [1, 1, 1]


def test_nabs_slsqp_grid_peak_is_at_least_its_grid_value():
    """The grid misses the peak between its points: the true peak of SLSQP's design is
    never below its grid epigraph (an independent evaluation of the same design)."""
    from absorber_opt.bench.nabs import slsqp_grid

    r = slsqp_grid(1)
    assert r["success"] and r["true_peak"] >= r["grid_objective"] * (1 - 1e-12)


def test_nabs_problem_is_feasible_at_every_size():
    """Every benchmark problem has a design within its budget: the absorbers' lowest mass
    ratios sum to at most the budget (64 absorbers at 0.001 each exceeded 0.05)."""
    from absorber_opt.bench.nabs import SIZES, problem

    for n in sorted(set(SIZES["hinf"]) | set(SIZES["h2"])):
        p = problem(n, "h2")
        least = sum(spec["mass_ratio"][0] for spec in p.specs)
        assert least <= p.budget.limit
        p.check()


def test_command_timing_counts_the_childs_cpu_and_reports_a_failure():
    """A command is a real child process: its CPU time comes from RUSAGE_CHILDREN (a
    Python start-up is never free), and a failing command is one RuntimeError line."""
    from absorber_opt.bench.commands import run_command, spread

    wall, cpu, out = run_command(["--version"])
    assert out.startswith("absorber-opt ") and wall > 0 and cpu > 0
    with pytest.raises(RuntimeError, match="exited with 2"):
        run_command(["design", "no_such_study_file.toml"])
    assert spread([3.0, 1.0, 2.0]) == {"median": 2.0, "min": 1.0, "max": 3.0, "runs": 3}


def test_a_childs_peak_memory_is_its_own_not_its_parents():
    """The modal-form row's memory is read in a fresh process: a child's ``ru_maxrss``
    starts at the parent's resident size at the fork (Linux keeps it across execve), so
    from a benchmark grown to 1.3 GB the row read 1348 MB for a 185 MB case."""
    import os
    import subprocess
    import sys

    import numpy as np

    held = np.ones(40_000_000)  # 305 MB resident in this process, touched
    code = "from absorber_opt.bench.frf import peak_rss_mb; print(peak_rss_mb())"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ
    )
    assert held.sum() == 40_000_000
    assert float(out.stdout) < 250.0  # python, numpy and the package: well under 305 MB
