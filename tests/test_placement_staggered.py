"""The staggered placement starts sit at Den Hartog's fixed points, found here as the two
frequencies where the amplification of a 1-DOF undamped host with a TMD tuned to
1/(1 + mu) does not depend on the TMD's damping (the curves of two dampings cross)."""

from __future__ import annotations

import pytest
import scipy.optimize


def _fixed_points(mu: float) -> tuple[float, float]:
    """Frequency ratios r = f / f_host of the two crossings of |X k / F| for absorber
    damping ratios 0.02 and 0.6, tuning 1/(1 + mu), undamped host (written here)."""
    g = 1 / (1 + mu)

    def amp(r: float, zeta: float) -> float:
        t = (g * g + 2j * zeta * g * r) / (g * g - r * r + 2j * zeta * g * r)
        return abs(1 / (1 - r * r - mu * r * r * t))

    def gap(r: float) -> float:
        return amp(r, 0.02) - amp(r, 0.6)

    lo = scipy.optimize.brentq(gap, 0.7, g * 0.999)
    hi = scipy.optimize.brentq(gap, g * 1.001, 1.3)
    return lo, hi


def test_two_absorbers_on_one_mode_start_at_its_fixed_points():
    from test_audit22b import CANDIDATES, SPEC, _hinf_study

    from absorber_opt.design.placement import Placement, staggered, targets

    placement = Placement.of_study(_hinf_study(), SPEC, CANDIDATES, 2)
    prob = placement.problem(("w5", "w6"))
    combo = [targets(prob, 0)[0], targets(prob, 1)[0]]
    assert combo[0][0] == combo[1][0] == ("mode", 0)
    host = prob.host
    q = prob.quantities(prob.start())
    phi = [host.shapes[host.index(prob.at[i])][0] for i in (0, 1)]
    mu = sum(q[i]["mass_ratio"] * prob.host_mass * phi[i] ** 2 for i in (0, 1))
    lo, hi = _fixed_points(mu)
    f_r = float(host.frequencies_hz[0])
    rising, falling = staggered(prob, (0, 1), combo)
    assert [v["tuning_hz"] for v in rising] == pytest.approx([f_r * lo, f_r * hi], rel=1e-9)
    assert [v["tuning_hz"] for v in falling] == pytest.approx([f_r * hi, f_r * lo], rel=1e-9)
    assert all(v["damping_ratio"] == combo[k][1]["damping_ratio"] for k, v in enumerate(rising))


def test_distinct_targets_get_no_staggered_start():
    """Absorbers with different modes or load notches keep their own targets only."""
    from absorber_opt.design.placement import staggered

    modes = [(("mode", 0), {"tuning_hz": 20.0}), (("mode", 1), {"tuning_hz": 140.0})]
    loads = [(("load", 20.0), {}), (("load", 20.0), {})]
    assert staggered(None, (0, 1), modes) == []
    assert staggered(None, (0, 1), loads) == []
