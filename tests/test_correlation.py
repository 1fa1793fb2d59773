"""Correlation tools on synthetic data with known answers."""

import numpy as np
import pytest

from absorber_opt.analysis.correlation import (
    correlation_check,
    frequency_table,
    pair_modes_by_mac,
    percent_difference,
)


def test_frequency_table_differences():
    rows = frequency_table([100.0, 200.0, None], [105.0, 190.0, 300.0], ["a", "b", "c"])
    assert [r.label for r in rows] == ["a", "b", "c"]
    assert rows[0].difference_hz == pytest.approx(5.0)
    assert rows[0].difference_percent == pytest.approx(5.0)
    assert rows[1].difference_percent == pytest.approx(-5.0)
    assert rows[2].difference_percent is None


def test_five_percent_rule_pass_and_fail():
    res = correlation_check([100.0, 100.0, 100.0], [104.9, 95.1, 105.2])
    assert res.passed == (True, True, False)
    assert not res.all_passed
    assert correlation_check([50.0], [52.0], tolerance=0.05).all_passed
    # missing model mode fails instead of passing silently
    assert correlation_check([50.0], [None]).passed == (False,)


def test_thesis_correlation_factors_are_relative_to_the_mean():
    # §3.2.4 prints 4.7 % (58.1 vs 55.4) and 17.3 % (240.1 vs 202.0); Table 3.2-2 prints
    # 5.7 % (201.4 vs 190.3). Only "difference / mean" matches all three to within the
    # printed one-decimal rounding (plus 0.05 for the thesis's loose rounding); relative to
    # the measured or to the FE value, at least one factor is off by more than 0.3.
    printed = [(55.4, 58.1, 4.7), (202.0, 240.1, 17.3), (190.3, 201.4, 5.7)]

    def worst(definition):
        return max(abs(abs(percent_difference(m, f, definition)) - p) for m, f, p in printed)

    def worst_fe_based():
        return max(abs(100 * (f - m) / f - p) for m, f, p in printed)

    assert worst("mean") < 0.1
    assert worst("reference") > 0.3
    assert worst_fe_based() > 0.3
    with pytest.raises(ValueError):
        percent_difference(1.0, 2.0, "median")


def test_mac_pairing_recovers_a_permutation_with_scaling_sign_and_noise():
    rng = np.random.default_rng(3)
    x = np.linspace(0, 1, 30)
    phi_a = np.column_stack([np.sin((k + 1) * np.pi * x) for k in range(4)])
    perm = [2, 0, 3, 1]
    scale = np.array([-2.0, 0.5, 3.0, -1.0])
    phi_b = phi_a[:, perm] * scale + 0.02 * rng.standard_normal((30, 4))
    pairs, m = pair_modes_by_mac(phi_a, phi_b)
    # mode i of a is column perm.index(i) of b
    assert pairs == [(i, perm.index(i)) for i in range(4)]
    for i, j in pairs:
        assert m[i, j] > 0.99
    # sine modes on a uniform grid are orthogonal: off-diagonal MAC near 0
    off = m.copy()
    for i, j in pairs:
        off[i, j] = 0.0
    assert off.max() < 0.01


def test_mac_pairing_with_more_candidates_than_modes():
    x = np.linspace(0, 1, 20)
    phi_a = np.column_stack([x, x**2])
    phi_b = np.column_stack([np.ones_like(x), x**2 * 3, -x])
    pairs, _ = pair_modes_by_mac(phi_a, phi_b)
    assert pairs == [(0, 2), (1, 1)]
