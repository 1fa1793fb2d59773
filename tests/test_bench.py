"""``absorber-opt bench --quick``: structure and accuracy only (never a time threshold)."""

from __future__ import annotations

import json
import math

import pytest

from absorber_opt.cli import main

FRF_KEYS = {
    "states",
    "frequencies",
    "toolkit_s",
    "python_control_s",
    "speedup",
    "max_rel_diff",
    "slycot",
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from absorber_opt.cli.bench import run_benchmarks

    return run_benchmarks(quick=True)


def test_frf_benchmark_structure_and_accuracy(quick):
    frf = quick["frf"]
    assert FRF_KEYS <= set(frf)
    assert frf["states"] >= 400 and frf["frequencies"] > 0
    assert frf["slycot"] is True
    assert frf["max_rel_diff"] <= 1e-8
    # both against an independent refined direct solve of the same system
    assert frf["reference"]["toolkit_rel_err"] <= 1e-10
    assert frf["reference"]["python_control_rel_err"] <= 1e-8
    assert all(math.isfinite(frf[k]) and frf[k] > 0 for k in ("toolkit_s", "python_control_s"))
    assert quick["threads"]["OPENBLAS_NUM_THREADS"] == "1"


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
    assert main(["bench", "--quick", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frf"]["states"] == quick["frf"]["states"]
    assert main(["bench", "--quick"]) == 0
    assert "speedup" in capsys.readouterr().out
