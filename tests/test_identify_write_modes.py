"""``identify --write-modes DIR``: identified modes as a model file that a modal study
names (issue 20: ``[host] kind = "modal"`` accepts identified modes; a red-team pass found
the only route was Python).

Oracles: pyuff's own read of the UFF file written (against the identification's modes, to
the format's six significant digits), and the hinf peak of the written modes with an
absorber at the driving point, computed here on a 20,000-point grid refined by a bounded
scalar search, against the study's reported objective.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import pyuff
import scipy.optimize

pytestmark = pytest.mark.lab  # sdypy-EMA identifies (tests/conftest.py)

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "studies" / "records" / "tail_boom_shaker_frf.uff"
TWO_PI = 2.0 * math.pi
BAND = (40.0, 80.0)


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "absorber_opt", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ident")
    r = _run("identify", str(RECORDS), "--write-modes", "modes", "--json", cwd=tmp)
    assert r.returncode == 0, r.stderr
    return tmp, json.loads(r.stdout)


def pyuff_modes(path: Path):
    """Frequencies (Hz), damping ratios and shapes {"g24.T2": (n,)} as pyuff reads them."""
    sets = [s for s in pyuff.UFF(str(path)).read_sets() if s["type"] == 55]
    f = np.array([float(s["freq"]) for s in sets])
    z = np.array([float(s["modal_damp_vis"]) for s in sets])
    shapes: dict[str, np.ndarray] = {}
    for r, s in enumerate(sets):
        for j, node in enumerate(s["node_nums"]):
            for c in range(6):
                key = f"g{int(node)}.{('T1', 'T2', 'T3', 'R1', 'R2', 'R3')[c]}"
                shapes.setdefault(key, np.zeros(len(sets)))[r] = s[f"r{c + 1}"][j]
    return f, z, shapes


def test_the_file_holds_the_identified_modes(written):
    tmp, ident = written
    f, z, phi = pyuff_modes(tmp / "modes" / "identified_modes.uff")
    modes = ident["modes"]
    np.testing.assert_allclose(f, [m["frequency_hz"] for m in modes], rtol=5e-6)
    np.testing.assert_allclose(z, [m["damping_ratio"] for m in modes], rtol=5e-6)
    for m, r in zip(modes, range(len(modes)), strict=True):
        for point, value in m["shape"].items():  # "n24": lateral (+y) displacement
            assert phi[f"g{point[1:]}.T2"][r] == pytest.approx(value, rel=5e-6)
    # the driving point's modal masses are the identification's
    masses = [m["modal_mass_kg"] for m in modes]
    np.testing.assert_allclose(1.0 / phi["g24.T2"] ** 2, masses, rtol=2e-5)


def test_a_modal_study_designs_on_them(written):
    tmp, _ = written
    (tmp / "study.toml").write_text(
        '[host]\nkind = "modal"\nmodel = "modes/identified.toml"\n'
        f'[objective]\nkind = "hinf"\nband_hz = {list(BAND)}\n'
        "[[absorbers]]\nmass_ratio = 0.05\ndamping_ratio = [0.01, 0.5]\n"
        f"tuning_hz = {list(BAND)}\n"
        '[[load_cases]]\nforces = [{dof = "g24.T2", amplitude_N = 1.0}]\n'
        'frequencies_hz = [58.0]\n[solver]\nmethods = ["ipopt"]\n'
    )
    r = _run("design", "study.toml", "--json", cwd=tmp)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    sol = out["solutions"]["ipopt"]
    (a,) = sol["absorbers"]
    assert a["at"] == "g24.T2" and out["host"]["dof"] == "g24.T2"
    f, z, phi = pyuff_modes(tmp / "modes" / "identified_modes.uff")
    p, wr = phi["g24.T2"], TWO_PI * f
    k_ref = wr[0] ** 2 / p[0] ** 2  # the lowest mode's modal stiffness at the point
    m, k, c = a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"]

    def amplification(fh: float) -> float:
        w = TWO_PI * fh
        h = np.sum(p**2 / (wr**2 - w * w + 2j * z * wr * w))
        s = k + 1j * w * c
        return abs(h / (1.0 - h * w * w * m * s / (s - w * w * m))) * k_ref

    grid = np.linspace(*BAND, 20_000)
    vals = np.array([amplification(x) for x in grid])
    i = int(np.argmax(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    peak = -scipy.optimize.minimize_scalar(
        lambda x: -amplification(x), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    ).fun
    assert sol["objective"] == pytest.approx(max(peak, vals.max()), rel=1e-8)


def test_a_folder_the_user_wrote_is_kept(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    r = _run("identify", str(RECORDS), "--write-modes", str(mine), cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert (mine / "notes.txt").read_text() == "mine" and len(list(mine.iterdir())) == 1


def test_a_channel_measured_in_a_negative_direction_is_the_same_dof(tmp_path, written):
    """The same measurement spelled another way: node 8's channels patched (with pyuff) to
    direction -2 and its FRF negated, the physical response unchanged. The model written
    holds the same modes at g8.T2 (the sign flipped back), to the file's digits."""
    tmp, _ = written
    sets = pyuff.UFF(str(RECORDS)).read_sets()
    patched = 0
    for s in sets:
        if s["type"] == 58 and s["rsp_node"] == 8 and s["func_type"] in (4, 6):
            s["rsp_dir"] = -2
            if s["func_type"] == 4:  # the FRF; its coherence is unsigned
                s["data"] = -np.asarray(s["data"])
            patched += 1
    assert patched == 2
    pyuff.UFF(str(tmp_path / "neg.uff")).write_sets(sets, mode="add")
    r = _run("identify", "neg.uff", "--write-modes", "m", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    f0, z0, phi0 = pyuff_modes(tmp / "modes" / "identified_modes.uff")
    f1, z1, phi1 = pyuff_modes(tmp_path / "m" / "identified_modes.uff")
    np.testing.assert_allclose(f1, f0, rtol=1e-5)
    for dof in ("g8.T2", "g16.T2", "g24.T2"):
        np.testing.assert_allclose(phi1[dof], phi0[dof], rtol=1e-4)
