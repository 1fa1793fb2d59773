"""Every route to a modal design checks it on the full model (issue 20, honest bands): a
design whose modal prediction misses the structure is failed by ``design``, and so by
``sweep``, ``pareto`` and ``robustness`` (found by a red-team pass: they reported it as a
success).

The study: beam_modal's beam on ONE mode without residual flexibility, whose second mode
(~130 Hz) is beyond it while the absorbers at mid-span act at 40 Hz. Oracle of the
mismatch: the full beam's driving-point receptance at the tip, written here from its
matrices by a direct solve, against the one-mode host's own.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import absorber_opt as ao
from absorber_opt.design.tradeoffs import modal_pareto_front

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def one_mode(tmp_path_factory) -> Path:
    text = (ROOT / "studies" / "beam_modal.toml").read_text()
    text = text.replace("modes = 3\nresidual = true", "modes = 1\nresidual = false")
    assert "modes = 1" in text
    path = tmp_path_factory.mktemp("m1") / "beam_modal_m1.toml"
    path.write_text(text)
    return path


def test_the_one_mode_host_misses_the_beam(one_mode):
    # the premise, by a direct solve of the beam's own M, C, K: the response to the tip
    # force at mid-span (an output), 5-60 Hz, against the one-mode host's
    st = ao.load_study(one_mode)
    d = st.structure.dense()
    K, M, C = (np.asarray(a, float) for a in (d.K, d.M, d.C))
    dofs, h = list(d.dofs), st.host
    tip, mid = dofs.index("w10"), dofs.index("w6")
    pts = list(h.points)
    phi = h.shapes[[pts.index("w6"), pts.index("w10")], 0]
    wr, zr = 2 * math.pi * h.frequencies_hz[0], h.damping_ratios[0]
    worst = 0.0
    for f in np.linspace(5.0, 60.0, 56):
        w = 2 * math.pi * f
        full = np.linalg.solve(K - w * w * M + 1j * w * C, np.eye(len(dofs))[tip])[mid]
        one = phi[0] * phi[1] / (wr**2 - w**2 + 2j * zr * wr * w)
        worst = max(worst, abs(one - full) / abs(full))
    assert worst > 0.1


def _run(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "absorber_opt", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_design_fails_it_and_shows_the_check(one_mode):
    r = _run("design", str(one_mode), "--json")
    assert r.returncode == 1
    out = json.loads(r.stdout)
    assert out["best"] is None
    assert out["full_model_check"]["max_rel_diff"] > 0.01  # shown although it failed
    for s in out["solutions"].values():
        assert not s["success"] and s["status"].startswith("full-model check failed")
        assert s["full_model_check"]["max_rel_diff"] > 0.01


def test_sweep_rows_fail_it(one_mode, tmp_path):
    axis = "absorbers.0.mass_ratio=0.2,0.22"
    r = _run("sweep", str(one_mode), "--over", axis, "--out", str(tmp_path / "s"))
    assert r.returncode == 1, r.stderr
    table = (tmp_path / "s" / "table.csv").read_text().splitlines()
    assert len(table) == 3 and all("full-model check failed" in row for row in table[1:])


def test_pareto_rows_fail_it(one_mode):
    rows = modal_pareto_front(str(one_mode), [0.3, 0.4])
    assert [r["success"] for r in rows] == [False, False]
    assert all(r["status"].startswith("full-model check failed") for r in rows)
    assert all(math.isnan(r["objective"]) for r in rows)


def test_robustness_refuses_the_nominal_design(one_mode):
    r = _run("robustness", str(one_mode), "--samples", "20")
    assert r.returncode == 1
    (line,) = r.stderr.strip().splitlines()
    assert "full-model check failed" in line


def test_an_undamped_modes_own_frequency_is_said_not_compared(tmp_path):
    """beam_modes' file is undamped; a hinf study's load case at its first mode (456.66 Hz,
    the frequency the file gives) is not evaluated by the objective, but the full-model
    check solved there: neither response is a number, and the check said 0.0 (a review
    found NaN read as agreement). Now it compares every other frequency, names that one,
    and a design still passes on the rest."""
    f_mode = 456.66
    model = ROOT / "models" / "beam_modes_uff.toml"
    (tmp_path / "s.toml").write_text(
        f'[host]\nkind = "modal"\nmodel = "{model}"\nmodes = 2\n[objective]\nkind = "hinf"\n'
        'band_hz = [300.0, 440.0]\n[[absorbers]]\nat = "g11.T2"\nmass_ratio = 0.05\n'
        "damping_ratio = [0.01, 0.5]\ntuning_hz = [300.0, 600.0]\n[[load_cases]]\n"
        f'forces = [{{dof = "g11.T2", amplitude_N = 1.0}}]\nfrequencies_hz = [{f_mode}]\n'
        '[check]\nband_hz = [300.0, 440.0]\n[solver]\nmethods = ["ipopt"]\n'
    )
    r = _run("design", str(tmp_path / "s.toml"), "--json")
    assert r.returncode == 0, r.stderr
    assert "RuntimeWarning" not in r.stderr
    c = json.loads(r.stdout)["full_model_check"]
    assert c["not_compared_hz"] == [f_mode]
    assert 0.0 < c["max_rel_diff"] < 0.01  # the band is compared (2 of the 10 modes kept)
