"""Which peaks a modal hinf round tracks, against hand-made peak tables and a dense numpy
sweep of the modal model written here.

A grid of fixed points misses peaks between its points: after the first solve the
design's top can stand far above the level its other peaks were pressed to. Chosen
within 20 % of that top, those peaks went untracked and rose unseen (32 absorbers on the
tail boom: no convergence in 600 s); they are chosen within 20 % of the solve's level.
"""

import numpy as np
import pytest

from absorber_opt.design.modal_host import modal_host
from absorber_opt.design.modal_problem import ModalDesignProblem
from absorber_opt.structures import load_structure


@pytest.fixture(scope="module")
def boom():
    from absorber_opt.bench.modal import hub_points
    from absorber_opt.structures.tail_boom import tail_boom_mck

    mck = tail_boom_mck(load_structure("tail_boom"))
    points = hub_points(mck)
    return modal_host(mck, list(points), n_modes=10), points


def _problem(host, points, n_abs: int, band: tuple[float, float]):
    prob = ModalDesignProblem(host)
    for i in range(n_abs):
        lo = 20.0 + 40.0 * i / n_abs
        prob.add_absorber(points[i % 2], (0.01, 0.05), (0.005, 0.5), (lo, lo + 20.0))
    forces = {points[0]: 1.0, points[1]: 0.5j}
    prob.add_load_case(forces, [40.0])
    prob.minimize("hinf", [band])
    return prob, forces


def dense_peak(host, absorbers, at, forces, lo, hi, n=200_001) -> float:
    """Largest ``|x_ref| k_ref / max|F|`` on a dense grid (Hz): the host's receptance from
    its modes and residual, each absorber a dynamic stiffness at its point."""
    pts = list(host.points)
    w = 2 * np.pi * np.linspace(lo, hi, n)
    wk, zk = 2 * np.pi * np.asarray(host.frequencies_hz), np.asarray(host.damping_ratios)
    den = wk**2 - w[:, None] ** 2 + 2j * zk * wk * w[:, None]
    phi = np.asarray(host.shapes)
    H = np.einsum("ik,jk,fk->fij", phi, phi, 1 / den) + np.asarray(host.residual)[None]
    Z = np.zeros((n, len(pts), len(pts)), complex)
    for a, p in zip(absorbers, at, strict=True):
        kc = a.stiffness + 1j * w * a.damping
        Z[:, pts.index(p), pts.index(p)] += -(w**2) * a.mass * kc / (kc - w**2 * a.mass)
    F = np.array([forces.get(p, 0.0) for p in pts], complex)
    x = np.linalg.solve(np.eye(len(pts)) + H @ Z, (H @ F)[..., None])[..., 0]
    y = np.abs(x[:, pts.index(host.reference)]) * host.reference_stiffness
    return float(y.max() / max(abs(v) for v in forces.values()))


def test_peaks_at_the_solves_level_are_tracked_though_the_top_stands_far_above(boom):
    """Levels (squared peaks) 3.12 at the top, 2.41 and 2.40 at the grid's level ``t``,
    1.0 below: the three within 20 % of ``t`` are tracked (within 20 % of the top only
    the first was), a band edge always, a low interior peak not."""
    prob, _ = _problem(*boom, 2, (10.0, 80.0))
    table = [
        (30.0, np.sqrt(3.12), 0, 29.0, 31.0),
        (40.0, np.sqrt(2.41), 0, 39.0, 41.0),
        (50.0, np.sqrt(2.40), 0, 49.0, 51.0),
        (60.0, np.sqrt(1.00), 0, 59.0, 61.0),
        (80.0, np.sqrt(0.50), 0, 80.0, 80.0),
    ]
    tracked = prob._tracked(table, 3.12, 2.41, [])
    assert [p[0] for p in tracked] == [30.0, 40.0, 50.0, 80.0]
    # the level the solve reached is the lower of t and the true top
    assert [p[0] for p in prob._tracked(table, 3.12, 9.0, [])] == [30.0, 80.0]


def test_ten_absorbers_on_a_wide_band_converge_in_the_tracking_rounds(boom):
    """10 absorbers, 10-300 Hz (60 grid points, one every 4.9 Hz): the first solve's top
    is 4 times its level; with the top's rule one peak of 7 was tracked, two rounds lost
    it and the exchange took 12 more rounds (694 IPOPT iterations). The optimum is the
    dense numpy sweep's peak of the returned design."""
    host, points = boom
    prob, forces = _problem(host, points, 10, (10.0, 300.0))
    sol = prob.solve()
    assert sol.success and sol.iterations < 300
    at = [points[i % 2] for i in range(10)]
    assert sol.objective == pytest.approx(
        dense_peak(host, sol.absorbers, at, forces, 10.0, 300.0), rel=1e-7
    )
