"""Base excitation of imported modes (issue 22): a NASTRAN OP2's MEFFMASS tables give the
base's load on each mode, ``-Gamma_r a_g``.

Oracles, none of them the toolkit's own output:
- NASTRAN's own random response of the same model under a base acceleration
  (``tests/data/nastran_meffmass``, Simcenter Nastran 2022.1, from pyNastran): the ratio of
  a grid's acceleration PSD to the base grid's is ``|a / a_g|^2``, the squared absolute
  transmissibility; the toolkit's, from the SOL 103 OP2's modes and participation factors,
  must equal it at all 298 frequencies, to the float32 precision of that file. Its deck is
  not published; 2 % modal damping is what its peak implies (1 % or 3 % miss by > 1e-2).
- The participation factors read by pyNastran in the test (MPFACS, generalised masses 1).
- A design on those modes, run by ``absorber-opt design``: its peak transmissibility,
  recomputed here by a direct solve of the three modal coordinates and the absorber written
  in the test from pyNastran's raw eigenvectors and MPFACS, equals the reported objective,
  and a differential-evolution + Nelder-Mead search over the same bounds does not beat it.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

REPO = Path(__file__).resolve().parents[1]
MODES_OP2 = REPO / "models" / "nastran" / "pn_mwe" / "pn_mwe_s-solution_1.op2"
RANDOM_OP2 = (
    REPO
    / "tests"
    / "data"
    / "nastran_meffmass"
    / "pn_mwe_s-response_dynamics_1-random_base_excitation_1.op2"
)
STUDY = REPO / "studies" / "pn_mwe_base.toml"
TWO_PI = 2.0 * math.pi
FLOAT32 = 2e-5  # the PSDs are float32: 6e-8 each, the ratio of two amplified near the peak

pytestmark = pytest.mark.nastran


def _op2(path: Path):
    from pyNastran.op2.op2 import OP2

    op2 = OP2(debug=None)
    op2.read_op2(str(path), build_dataframe=False)
    return op2


@pytest.fixture(scope="module")
def raw():
    """The SOL 103 OP2 as pyNastran reads it: frequencies (Hz), the x shapes of grids 1..7
    (kg^-1/2, mass-normalised: generalised masses 1) and MPFACS's x row (kg^1/2)."""
    op2 = _op2(MODES_OP2)
    table = next(iter(op2.eigenvalues.values()))
    assert np.allclose(table.generalized_mass, 1.0)  # mm-kg-s: mass in kg, so SI as read
    vec = next(iter(op2.eigenvectors.values()))
    grids = [int(g) for g in vec.node_gridtype[:, 0]]
    f = np.sqrt(np.asarray(vec.eigns, float)) / TWO_PI
    phi_x = {g: np.asarray(vec.data[:, i, 0], float) for i, g in enumerate(grids)}
    return f, phi_x, np.asarray(op2.matrices["MPFACS"].data, float)


@pytest.fixture(scope="module")
def nastran_random():
    """(frequencies Hz, {grid: |a / a_g|^2 along x}) of NASTRAN's random response."""
    op2 = _op2(RANDOM_OP2)
    acc = next(iter(op2.op2_results.psd.accelerations.values()))
    grids = [int(g) for g in acc.node_gridtype[:, 0]]
    psd = np.asarray(acc.data, float)[:, :, 0]  # T1
    base = psd[:, grids.index(1)]
    return np.asarray(acc._times, float), {g: psd[:, i] / base for i, g in enumerate(grids)}


def test_participation_factors_are_the_files(raw):
    from absorber_opt.structures import load_structure

    model = load_structure(REPO / "models" / "pn_mwe.toml")
    _, _, mpf = raw
    for i, d in enumerate(("T1", "T2", "T3")):
        assert np.allclose(model.participation[d], mpf[i], rtol=1e-12, atol=1e-12 * abs(mpf).max())
    # 5.06 of the rod's 5.08 kg (RBMASS) moves with the axial mode; it is the only one in x
    assert abs(model.participation["T1"][2]) ** 2 == pytest.approx(5.0563, rel=1e-4)


@pytest.mark.parametrize("grid", [3, 4, 5, 6, 7])
def test_transmissibility_equals_nastrans_random_response(grid, nastran_random):
    from absorber_opt.design.modal_study import full_model_response
    from absorber_opt.structures import load_structure

    f, ratio = nastran_random
    model = load_structure(REPO / "models" / "pn_mwe.toml")
    out = f"g{grid}.T1"
    x, _ = full_model_response(model, [], [], {}, f, [out], ("T1", 1.0), True)
    t2 = np.abs(-((TWO_PI * f) ** 2) * x[0]) ** 2  # |a / a_g|^2, a_g = 1 m/s^2
    assert np.max(np.abs(t2 / ratio[grid] - 1.0)) < FLOAT32
    for zeta in (0.01, 0.03):  # the damping is pinned: others miss by far more
        y, _ = full_model_response(
            model.with_damping(zeta), [], [], {}, f, [out], ("T1", 1.0), True
        )
        assert np.max(np.abs(np.abs((TWO_PI * f) ** 2 * y[0]) ** 2 / ratio[grid] - 1)) > 1e-2


def _tip_transmissibility(f, m, k, c, raw, zeta=0.02):
    """|a_tip / a_g| of the rod with an absorber at grid 3 along x, solved directly here:
    modal coordinates q (mass-normalised, relative to the support) and the absorber's
    relative displacement z, under a_g = 1.

        (w_r^2 - w^2 + 2 i zeta w_r w) q_r = -Gamma_r + phi_3r F,   F = (k + i w c)(z - y_3)
        -w^2 m z = -(k + i w c)(z - y_3) - m,                       y_3 = phi_3 . q
    """
    fr, phi_x, mpf = raw
    wr, phi, gamma = TWO_PI * fr, phi_x[3], mpf[0]
    w = TWO_PI * np.asarray(f, float)[:, None]
    s = (k + 1j * w * c)[:, :, None]  # (n_f, 1, 1)
    A = np.zeros((len(w), 4, 4), complex)
    A[:, :3, :3] = (wr**2 - w**2 + 2j * zeta * wr * w)[:, :, None] * np.eye(3)
    A[:, :3, :3] += s * np.outer(phi, phi)
    A[:, :3, 3] = A[:, 3, :3] = -s[:, :, 0] * phi
    A[:, 3, 3] = s[:, 0, 0] - w[:, 0] ** 2 * m
    rhs = np.broadcast_to(np.concatenate([-gamma, [-m]]).astype(complex), (len(w), 4))
    sol = np.linalg.solve(A, rhs[..., None])[..., 0]
    return np.abs(1.0 - w[:, 0] ** 2 * (sol[:, :3] @ phi))


def _peak(fun, lo: float, hi: float) -> float:
    """The maximum of ``fun`` over [lo, hi] Hz: a grid, then each local maximum refined."""
    f = np.linspace(lo, hi, 1401)
    v = fun(f)
    best = float(v.max())
    for i in np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -fun(np.array([x]))[0],
            bounds=(f[i - 1], f[i + 1]),
            method="bounded",
            options={"xatol": 1e-7},
        )
        best = max(best, -float(r.fun))
    return best


@pytest.fixture(scope="module")
def design():
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(STUDY), "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=dict(os.environ),
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_design_peak_is_the_direct_solves(design, raw):
    ipopt = design["solutions"]["ipopt"]
    assert ipopt["success"]
    (a,) = ipopt["absorbers"]
    peak = _peak(
        lambda f: _tip_transmissibility(
            f, a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"], raw
        ),
        700.0,
        1400.0,
    )
    assert ipopt["objective"] == pytest.approx(peak, rel=1e-6)
    bare = _peak(lambda f: _tip_transmissibility(f, 1e-12, 1e-6, 0.0, raw), 700.0, 1400.0)
    # NASTRAN sampled the bare peak at 1044.76 Hz: a PSD ratio of 629.39; the peak is at or above
    assert 0 <= bare - math.sqrt(629.39) < 1e-3 * bare
    assert ipopt["objective"] < 0.25 * bare


def test_no_search_beats_the_design(design, raw):
    fr, phi_x, _ = raw
    m = 0.05 / phi_x[3][2] ** 2  # 5 % of the axial mode's modal mass at the tip (kg)

    def peak(x):
        zeta, f_t = x
        k = (TWO_PI * f_t) ** 2 * m
        c = 2.0 * zeta * math.sqrt(k * m)
        return _peak(lambda f: _tip_transmissibility(f, m, k, c, raw), 700.0, 1400.0)

    bounds = [(0.01, 0.4), (700.0, 1300.0)]
    de = scipy.optimize.differential_evolution(
        peak, bounds, seed=3, tol=1e-8, maxiter=40, polish=False
    )
    nm = scipy.optimize.minimize(
        peak, de.x, method="Nelder-Mead", bounds=bounds, options={"xatol": 1e-8, "fatol": 1e-10}
    )
    assert design["solutions"]["ipopt"]["objective"] <= min(de.fun, nm.fun) * (1 + 1e-6)


def test_files_without_participation_refuse_base_excitation(tmp_path):
    from absorber_opt.design.study import load_study
    from absorber_opt.errors import InputError

    text = STUDY.read_text()
    (tmp_path / "m.toml").write_text(
        (REPO / "models" / "beam_modes.toml")
        .read_text()
        .replace('"nastran/', f'"{REPO}/models/nastran/')
    )
    bad = (
        text.replace('model = "pn_mwe"', 'model = "m.toml"')
        .replace('"g3.T1"', '"g11.T1"')
        .replace("[700.0, 1400.0]", "[300.0, 650.0]")
        .replace("[700.0, 1300.0]", "[300.0, 600.0]")
    )
    (tmp_path / "s.toml").write_text(bad)
    with pytest.raises(InputError) as e:
        load_study(tmp_path / "s.toml")
    msg = str(e.value)
    assert "\n" not in msg and "load_cases[0].base_acceleration_m_s2" in msg
    assert "no MEFFMASS tables" in msg


@pytest.mark.parametrize(
    "old,new,key,says",
    [
        ('direction = "T1"', 'direction = "R1"', "load_cases[0].direction", "R1"),
        ("[700.0, 1400.0]", "[700.0, 2500.0]", "objective.band_hz", "every mode up to 2000 Hz"),
    ],
)
def test_bad_base_studies_are_one_line(tmp_path, old, new, key, says):
    from absorber_opt.design.study import load_study
    from absorber_opt.errors import InputError

    text = STUDY.read_text()
    assert old in text
    (tmp_path / "s.toml").write_text(
        text.replace(old, new).replace('"pn_mwe"', f'"{REPO}/models/pn_mwe.toml"')
    )
    with pytest.raises(InputError) as e:
        load_study(tmp_path / "s.toml")
    msg = str(e.value)
    assert "\n" not in msg and f": {key}: " in msg and says in msg, msg
