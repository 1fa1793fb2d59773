"""Audit 22b of issue 22 (after f472426): what a user meets that the library gets wrong.

Each test was a strict xfail until the library was fixed (one still is); its oracle is
computed here.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

CANDIDATES = ("w5", "w6", "w7", "w8", "w9", "w10")
SPEC = {"mass_ratio": (0.05, 0.15), "damping_ratio": (0.005, 0.5), "tuning_hz": (15.0, 45.0)}
BAND = (15.0, 60.0)  # Hz


def _full_beam_peak(absorbers, at, k_ref: float) -> float:
    """max over BAND of max(|x_w10|, 0.5 |x_w6|) k_ref per unit tip force: the test beam's
    full M, C, K (10 lumped segments) with each TMD's mass, spring and damper written in
    here, solved directly; a dense grid, each local maximum polished by bounded Brent."""
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble

    mck = assemble(load_structure("test_beam"), "lumped", 10).dense()
    n, p = mck.n, len(absorbers)
    tip, mid = mck.index("w10"), mck.index("w6")

    def amp(f_hz: float) -> float:
        w = 2 * np.pi * f_hz
        z = np.zeros((n + p, n + p), complex)
        z[:n, :n] = mck.K - w * w * mck.M + 1j * w * mck.C
        for j, (a, d) in enumerate(zip(absorbers, at, strict=True)):
            q, i, y = n + j, mck.index(d), a.stiffness + 1j * w * a.damping
            z[i, i] += y
            z[q, q] += y - w * w * a.mass
            z[i, q] -= y
            z[q, i] -= y
        rhs = np.zeros(n + p)
        rhs[tip] = 1.0
        x = np.linalg.solve(z, rhs)
        return max(abs(x[tip]), 0.5 * abs(x[mid])) * k_ref

    f = np.linspace(*BAND, 4501)
    a = np.array([amp(x) for x in f])
    best = float(a.max())
    for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -amp(x), bounds=(f[i - 1], f[i + 1]), method="bounded"
        )
        best = max(best, -float(r.fun))
    return best


def _searched_and_ranked(placement, pair) -> tuple[float, float]:
    """The pair's ranked design and the best of IPOPT from 16 Sobol points of a seed of
    the test's, both judged by the test's own full-beam response."""
    from scipy.stats import qmc

    row = placement.solve(pair)
    assert row["success"]
    prob = placement.problem(pair)
    points = qmc.Sobol(6, scramble=True, seed=7).random_base2(4)
    sols = [s for s in (prob.solve("ipopt", x0=x0) for x0 in points) if s.success]
    k_ref = placement.study.host.reference_stiffness
    searched = min(_full_beam_peak(s.absorbers, pair, k_ref) for s in sols)
    return searched, _full_beam_peak(row["solution"].absorbers, pair, k_ref)


@pytest.mark.parametrize("pair", [("w5", "w6"), ("w9", "w10")])
def test_a_hinf_placements_value_is_not_a_local_optimum(pair):
    """beam_modal's beam, hinf over 15-60 Hz, 2 absorbers among w5-w10: the pair (w5, w6)
    (once ranked 0.59 % above the search: both absorbers started on the one in-band mode,
    alike) and the kept pair (w9, w10) are no worse than a 16-point Sobol multistart."""
    from absorber_opt.design.placement import Placement

    placement = Placement.of_study(_hinf_study(), SPEC, CANDIDATES, 2)
    searched, ranked = _searched_and_ranked(placement, pair)
    assert ranked <= searched * (1 + 1e-6)


@pytest.mark.slow
def test_every_hinf_placement_reaches_the_multistart():
    """All 15 pairs of the same placement, each against its own 16-point Sobol search."""
    from absorber_opt.design.placement import Placement

    placement = Placement.of_study(_hinf_study(), SPEC, CANDIDATES, 2)
    for pair in placement.placements():
        searched, ranked = _searched_and_ranked(placement, pair)
        assert ranked <= searched * (1 + 1e-6), pair


def _hinf_study():
    """beam_modal's study with the hinf objective over BAND, loaded from text written here."""
    import pathlib
    import tempfile

    from absorber_opt.design.study import load_study

    text = (pathlib.Path(__file__).parents[1] / "studies" / "beam_modal.toml").read_text()
    text = text.replace('kind = "drive"', f'kind = "hinf"\nband_hz = [{BAND[0]}, {BAND[1]}]')
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "beam_modal_hinf.toml"
        path.write_text(text)
        loaded = load_study(path)
    return type(loaded)(**{**loaded.__dict__, "specs": ()})


# ------------------------------------------- linked devices, several absorbers on a 1-DOF host
HOST_M, HOST_K = 1.0, (2 * np.pi) ** 2  # 1 kg at 1 Hz, undamped (the bench's host)
BAND_1 = (0.5, 1.6)  # Hz
MUS = (0.03, 0.02)


def _series_peak(x: np.ndarray) -> float:
    """max over BAND_1 of |X| k of the host with two series inerters, ``x`` = per absorber
    (tuning Hz, damping ratio, inertance ratio): each absorber of mass m held by k beside
    c-then-b in series, ``Y = k + (i c w)(-b w^2) / (i c w - b w^2)``, adding
    ``Y (-m w^2) / (Y - m w^2)`` to the host's dynamic stiffness (written here)."""

    def amp(f):
        w = 2 * np.pi * np.atleast_1d(f)
        z = HOST_K - HOST_M * w * w + 0j
        for j, mu in enumerate(MUS):
            ft, zeta, beta = x[3 * j : 3 * j + 3]
            m, wt = mu * HOST_M, 2 * np.pi * ft
            k, c, b = m * wt * wt, 2 * zeta * m * wt, beta * HOST_M
            y = k + (1j * c * w) * (-b * w * w) / (1j * c * w - b * w * w)
            z = z + y * (-m * w * w) / (y - m * w * w)
        return np.abs(HOST_K / z)

    f = np.linspace(*BAND_1, 3001)
    a = amp(f)
    best = float(a.max())
    for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda v: -float(amp(v)[0]), bounds=(f[i - 1], f[i + 1]), method="bounded"
        )
        best = max(best, -float(r.fun))
    return best


def _two(device: str, inertance_ratio):
    from absorber_opt.absorber import Host
    from absorber_opt.design.objectives import hinf
    from absorber_opt.design.problem import DesignProblem

    p = DesignProblem(Host(HOST_M, HOST_K, 0.0))
    for mu in MUS:
        kw = {} if device == "tmd" else {"device": device, "inertance_ratio": inertance_ratio}
        p.add_absorber(mu, (0.01, 0.6), BAND_1, **kw)
    return p.minimize(hinf(BAND_1))


def test_two_series_inerters_design_on_a_1dof_host():
    sol = _two("series", (0.0, 0.2)).solve("ipopt")
    lo = [0.5, 0.01, 0.0] * 2
    hi = [1.6, 0.6, 0.2] * 2

    def j(x):
        return _series_peak(np.clip(x, lo, hi))

    nm = scipy.optimize.minimize(
        j, [0.92, 0.1, 0.2, 1.02, 0.1, 0.2], method="Nelder-Mead", options={"maxiter": 3000}
    )
    assert sol.success, sol.status
    assert sol.objective <= nm.fun * (1 + 1e-6)


@pytest.mark.parametrize(
    "device, beta",
    [
        ("parallel", (0.0, 0.2)),
        pytest.param(
            "series",
            (0.001, 0.2),
            marks=pytest.mark.xfail(
                strict=True,
                reason="two series inerters (inertance_ratio (0.001, 0.2)) take 79 IPOPT "
                "iterations from the equal TMDs' start against two TMDs' 39 (287 before the "
                "modal rounds' TIED_START): 18 for the TMDs' h2 start, 29 a grid round, 32 "
                "a tracked one",
            ),
        ),
    ],
)
def test_two_linked_absorbers_cost_at_most_twice_the_tmds_iterations(device, beta):
    """Counted in iterations (as tests/test_devices.py counts one absorber's), not time."""
    ref = _two("tmd", None).solve("ipopt")
    sol = _two(device, beta).solve("ipopt")
    assert ref.success and sol.success
    assert sol.iterations <= 2 * ref.iterations
