"""Multistart (issue 13): deterministic starts over the box, the best design, distinct optima.

The oracle of the two-absorber H-infinity optimum is an independent search written here:
SciPy's differential evolution over the two tunings and damping ratios, on the peak of a
batched 3x3 complex direct solve over a frequency grid, refined by golden-section search
around each grid maximum, then polished by Nelder-Mead.
"""

import math

import numpy as np
import pytest
import scipy.optimize

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.objectives import drive, hinf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.solvers.multistart import canonical, starts

F_HOST, MU = 10.0, 0.025  # Hz; mass ratio of each absorber
BAND = (5.0, 15.0)


def direct_amplification(f_hz, tunings, zetas):
    """|X| k / F of an undamped unit host with two absorbers: stacked 3x3 complex solves."""
    w = 2 * np.pi * np.atleast_1d(np.asarray(f_hz, float))
    k = (2 * np.pi * F_HOST) ** 2
    D = np.zeros((len(w), 3, 3), complex)
    D[:, 0, 0] = k - w**2
    for j, (f, z) in enumerate(zip(tunings, zetas, strict=True), start=1):
        wa = 2 * np.pi * f
        kj, cj = MU * wa**2, 2 * z * MU * wa
        zz = kj + 1j * cj * w
        D[:, 0, 0] += zz
        D[:, j, j] = zz - MU * w**2
        D[:, 0, j] = D[:, j, 0] = -zz
    rhs = np.zeros((len(w), 3, 1), complex)
    rhs[:, 0, 0] = 1.0
    return np.abs(np.linalg.solve(D, rhs)[:, 0, 0]) * k


GRID = np.linspace(*BAND, 1501)


def peaks(x):
    """Local maxima (Hz, amplification) of a design x = (f1, f2, zeta1, zeta2)."""
    a = direct_amplification(GRID, x[:2], x[2:])
    idx = [i for i in range(1, len(GRID) - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]]
    out = []
    for i in idx:
        r = scipy.optimize.minimize_scalar(
            lambda f: -direct_amplification(f, x[:2], x[2:])[0],
            bounds=(GRID[i - 1], GRID[i + 1]),
            method="bounded",
            options={"xatol": 1e-9},
        )
        out.append((r.x, -r.fun))
    for i in (0, len(GRID) - 1):
        out.append((GRID[i], a[i]))
    return out


def oracle_peak(x):
    return max(p for _, p in peaks(x))


@pytest.fixture(scope="module")
def oracle():
    bounds = [(7.0, 13.0), (7.0, 13.0), (0.01, 0.5), (0.01, 0.5)]

    def coarse(x):
        return direct_amplification(GRID[::3], x[:2], x[2:]).max()

    de = scipy.optimize.differential_evolution(coarse, bounds, seed=1, tol=1e-8, polish=False)
    opts = {"xatol": 1e-7, "fatol": 1e-10, "maxiter": 4000}
    nm = scipy.optimize.minimize(oracle_peak, de.x, method="Nelder-Mead", options=opts)
    return nm.x, nm.fun


def two_absorbers():
    prob = DesignProblem(Host.from_frequency(1.0, F_HOST, 0.0))
    for _ in range(2):  # symmetric bounds: the two absorbers are interchangeable
        prob.add_absorber(mass_ratio=MU, damping_ratio=(0.01, 0.5), tuning_hz=(7.0, 13.0))
    prob.minimize(hinf(BAND))
    return prob


@pytest.mark.slow
def test_multistart_finds_the_staggered_three_peak_optimum(oracle):
    x_ref, f_ref = oracle
    sol = two_absorbers().solve("multistart", starts_count=8, seed=0)
    assert sol.success, sol.status
    ms = sol.extra["multistart"]
    assert ms["starts"] == 8 and ms["distinct_optima"] >= 1
    f = sorted(a.tuning_hz for a in sol.absorbers)
    assert f[1] - f[0] > 0.3  # staggered, as the oracle:
    assert abs(x_ref[1] - x_ref[0]) > 0.3
    # the same optimum as the independent search (its own peak of the design, and values)
    z = [a.damping_ratio for a in sorted(sol.absorbers, key=lambda a: a.tuning_hz)]
    assert oracle_peak(np.array([*f, *z])) == pytest.approx(f_ref, rel=1e-5)
    assert sol.objective == pytest.approx(f_ref, rel=1e-5)
    # three equal peaks
    p = sorted((pk for fq, pk in peaks(np.array([*f, *z])) if BAND[0] < fq < BAND[1]), reverse=True)
    assert len(p) >= 3 and p[2] == pytest.approx(p[0], rel=1e-4)


def test_multistart_is_deterministic_and_counts_optima():
    prob = two_absorbers()
    prob.minimize(drive([9.0, 11.0]))
    a = prob.solve("multistart", starts_count=4, seed=3)
    b = prob.solve("multistart", starts_count=4, seed=3)
    assert a.success and a.objective == b.objective
    assert a.extra["multistart"] == b.extra["multistart"]
    ms = a.extra["multistart"]
    assert sum(o["starts"] for o in ms["optima"]) == ms["successful_starts"]
    assert ms["objective_spread"] >= 0
    # the best of the starts: no start's objective is lower
    for x0 in starts(prob, 4, 3):
        assert prob.solve("ipopt", x0=x0).objective >= a.objective * (1 - 1e-9)


def test_starts_are_spread_over_the_box_and_the_first_is_the_default():
    prob = two_absorbers()
    x = starts(prob, 16, seed=0)
    assert x.shape == (16, 4)
    np.testing.assert_array_equal(x[0], prob.start())
    assert np.all((x >= 0) & (x <= 1))
    # every quarter of every coordinate holds a start (Sobol points are stratified)
    for j in range(4):
        assert len(np.unique(np.floor(x[1:, j] * 4))) == 4


def test_permuted_designs_are_one_optimum():
    prob = two_absorbers()
    a = Absorber.from_ratios(1.0, MU, 9.0, 0.1)
    b = Absorber.from_ratios(1.0, MU, 11.0, 0.2)
    x1 = canonical(prob, prob.scaled_from([a, b]))
    x2 = canonical(prob, prob.scaled_from([b, a]))
    np.testing.assert_allclose(x1, x2)


def test_multistart_in_processes_equals_serial():
    prob = two_absorbers()
    prob.minimize(drive([9.0, 11.0]))
    serial = prob.solve("multistart", starts_count=3, seed=1)
    par = prob.solve("multistart", starts_count=3, seed=1, processes=2)
    assert serial.objective == par.objective
    assert serial.extra["multistart"] == par.extra["multistart"]
    assert math.isfinite(serial.objective)


def test_design_cli_reports_multistart(tmp_path, capsys):
    import json

    from absorber_opt.cli import main

    k = (2 * math.pi * F_HOST) ** 2
    absorber = (
        "[[absorbers]]\nmass_ratio = 0.025\ndamping_ratio = [0.01, 0.5]\ntuning_hz = [7.0, 13.0]\n"
    )
    p = tmp_path / "ms.toml"
    p.write_text(
        f"[host]\nmass = 1.0\nstiffness = {k!r}\n"
        '[objective]\nkind = "drive"\nfrequencies_hz = [9.0, 11.0]\n'
        + absorber * 2
        + '[solver]\nmethods = ["multistart"]\n[solver.multistart]\nstarts = 3\nseed = 2\n'
    )
    assert main(["design", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ms = out["solutions"]["multistart"]["multistart"]
    assert ms["starts"] == 3 and ms["seed"] == 2 and ms["distinct_optima"] >= 1
    assert out["best"] == "multistart"
    assert main(["design", str(p)]) == 0
    assert "distinct local optima" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text(p.read_text().replace("starts = 3", "starts = 0"))
    assert main(["design", str(bad)]) == 2
    assert "solver.multistart.starts" in capsys.readouterr().err
