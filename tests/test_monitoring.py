"""Order-amplitude monitoring against limits (absorber_opt.monitoring.limits).

Oracle: synthetic flight records built here with known order content and injected faults:
a tail-rotor imbalance adds a 1/rev component (centrifugal force of the unbalance mass),
a control fault a b/rev one. The report must flag exactly those orders, with the causes of
Table 5.1-1 (copied here independently); a clean record, and broadband noise alone, must not
trigger.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from absorber_opt.errors import InputError
from absorber_opt.monitoring.limits import (
    MonitorConfig,
    RegimeLimits,
    causes_for,
    load_limits,
    monitor,
    parse_order,
)
from absorber_opt.monitoring.signals import TimeSeries, read_csv

RPM, B, FS = 1200.0, 2, 1000.0
LIMITS = {"1/rev": 1.0, "b/rev": 2.0, "2b/rev": 1.0}
CONFIG = MonitorConfig({"hover": RegimeLimits("hover", LIMITS)}, "acc", "m/s^2", B, "cfg")


def _flight(amps, duration=3.17, noise=0.0, seed=0):
    """Record with order amplitudes {order: amplitude} (random phases) plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * FS)) / FS
    x = 0.3 + rng.normal(0, noise, t.size) if noise else np.full(t.size, 0.3)
    for order, a in amps.items():
        x += a * np.cos(2 * np.pi * order * RPM / 60 * t + rng.uniform(0, 2 * np.pi))
    return TimeSeries(t, FS, {"acc": x}, "flight.csv")


HEALTHY = {1: 0.3, 2: 1.2, 4: 0.2}


def test_clean_signal_no_exceedance():
    rep = monitor(_flight(HEALTHY, noise=0.2), RPM, CONFIG, "hover")
    assert rep.exceedances == ()
    got = {c.label: c.measured.amplitude for c in rep.checks}
    assert got["1/rev"] == pytest.approx(0.3, abs=0.03)
    assert got["b/rev"] == pytest.approx(1.2, abs=0.03)
    assert "no exceedance" in rep.text()


def test_noise_alone_does_not_trigger():
    # broadband noise with an RMS three times the 1/rev limit, no order content
    rep = monitor(_flight({}, noise=3.0, seed=4), RPM, CONFIG, "hover")
    assert rep.exceedances == ()
    for c in rep.checks:
        assert c.measured.amplitude < 4 * c.measured.amplitude_std + 1e-12


def test_imbalance_gives_1_per_rev_and_names_unbalance():
    # unbalance m e = 2 g m at 1200 rpm: F = m e w^2 = 31.6 N; on a 10 kg effective hub
    # mass this is ~3.2 m/s^2 of 1/rev acceleration, over the 1.0 limit
    m_e, meff = 2e-3, 10.0
    a1 = m_e * (2 * np.pi * RPM / 60) ** 2 / meff
    rep = monitor(_flight({**HEALTHY, 1: HEALTHY[1] + a1}, noise=0.2), RPM, CONFIG, "hover")
    assert [c.label for c in rep.exceedances] == ["1/rev"]
    (ex,) = rep.exceedances
    assert ex.ratio > 3
    assert "unbalance" in ex.causes[0].cause.lower()
    assert len(ex.causes) == 4
    assert "unbalance" in rep.text().lower()
    d = rep.as_dict()
    assert d["exceedances"] == ["1/rev"]
    assert d["orders"][0]["causes"][0]["action"] == "Check and correct the unbalance"


def test_b_per_rev_fault_names_servo_controls():
    rep = monitor(_flight({**HEALTHY, 2: 3.0}), RPM, CONFIG, "hover")
    assert [c.label for c in rep.exceedances] == ["b/rev"]
    assert "servo" in rep.exceedances[0].causes[0].action


def test_order_without_chart_entry():
    rep = monitor(_flight({**HEALTHY, 4: 2.0}), RPM, CONFIG, "hover")
    assert [c.label for c in rep.exceedances] == ["2b/rev"]
    assert rep.exceedances[0].causes == ()
    assert "no entry in the maintenance chart" in rep.text()


def test_order_labels_and_chart_for_five_blades():
    assert parse_order("1/rev", 5) == 1
    assert parse_order("b/rev", 5) == 5
    assert parse_order("2b/rev", 5) == 10
    assert parse_order("3/rev", 5) == 3
    # on the Oryx (5 blades) the chart's 5/rev is b/rev
    assert "servo" in causes_for("5/rev", 5)[0].action
    assert causes_for("5/rev", 2) == ()
    for bad in ("rev", "x/rev", "1/min", "0/rev"):
        with pytest.raises(ValueError):
            parse_order(bad, 2)


def test_shipped_limits_and_baseline_factor():
    cfg = load_limits("studies/monitor_limits.toml")
    assert set(cfg.regimes) == {"hover", "forward_flight"}
    ff = cfg.regime("forward_flight")
    with open("studies/monitor_limits.toml", "rb") as fh:
        raw = tomllib.load(fh)["regimes"]["forward_flight"]
    for label, base in raw["baseline"].items():
        assert ff.limits[label] == pytest.approx(base * raw["factor"])
    assert "baseline" in ff.basis


@pytest.mark.parametrize(
    "text, match",
    [
        ('[regimes.hover]\nlimits = { "q/rev" = 1.0 }\n', r"regimes\.hover\.limits\.q/rev"),
        ('[regimes.hover]\nlimits = { "1/rev" = -1.0 }\n', "must be > 0"),
        ('[regimes.hover]\nlimits = { "1/rev" = 1.0 }\nfactor = 2\n', "not both"),
        ('[regimes.hover]\nbaseline = { "1/rev" = 1.0 }\nfactor = 0.5\n', "factor"),
        ("[regimes.hover]\n", r"regimes\.hover\.limits: missing"),
        ('[regimes.hover]\nlimts = { "1/rev" = 1.0 }\n', r"regimes\.hover\.limts: unknown key"),
        ("[monitor]\nblades = 2\n", "regimes"),
    ],
)
def test_bad_limits_file(tmp_path, text, match):
    p = tmp_path / "lim.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=match) as ei:
        load_limits(p)
    assert "lim.toml" in str(ei.value)


def test_unknown_regime_and_missing_column(tmp_path):
    with pytest.raises(InputError, match="no such regime"):
        monitor(_flight(HEALTHY), RPM, CONFIG, "cruise")
    p = tmp_path / "r.csv"
    p.write_text("time_s,other\n" + "".join(f"{i / FS},0\n" for i in range(200)))
    with pytest.raises(InputError, match="column 'acc' missing"):
        monitor(read_csv(p), RPM, CONFIG, "hover")


def test_sampling_too_low_for_limited_order():
    t = np.arange(600) / 100.0
    ts = TimeSeries(t, 100.0, {"acc": np.zeros_like(t)}, "slow.csv")
    with pytest.raises(InputError, match="too low for order 4/rev"):
        monitor(ts, RPM, CONFIG, "hover")  # 2b/rev = 80 Hz at 100 Hz sampling


# --------------------------------------------------------------------------- CLI
def _csv(tmp_path, series, name="flight.csv", column="hub_lateral_acc"):
    p = tmp_path / name
    x = series.column("acc")
    p.write_text(
        f"time_s,{column}\n"
        + "".join(f"{t:.6f},{v:.8g}\n" for t, v in zip(series.time_s, x, strict=True))
    )
    return p


def test_cli_monitor_json_and_exit_codes(tmp_path, capsys):
    import json

    from absorber_opt.cli import main

    p = _csv(tmp_path, _flight({1: 3.0, 2: 1.0}, noise=0.1))
    assert main(["monitor", str(p), "--rpm", "1200", "--regime", "hover", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["exceedances"] == ["1/rev"]
    assert d["orders"][0]["amplitude"] == pytest.approx(3.0, rel=0.01)
    assert "unbalance" in d["orders"][0]["causes"][0]["cause"].lower()
    args = ["monitor", str(p), "--rpm", "1200", "--regime", "hover", "--fail-on-exceedance"]
    assert main(args) == 3
    assert "EXCEEDANCE 1/rev" in capsys.readouterr().out
    # bad input: wrong column name -> one line naming the file and column, exit 2
    q = _csv(tmp_path, _flight({1: 0.1}), "other.csv", column="accel")
    assert main(["monitor", str(q), "--rpm", "1200", "--regime", "hover"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "other.csv" in err and "hub_lateral_acc" in err
    # too low a sampling rate for the orders in the limits
    assert (
        main(
            [
                "monitor",
                str(q),
                "--rpm",
                "1200",
                "--signal",
                "accel",
                "--regime",
                "hover",
                "--blades",
                "12",
            ]
        )
        == 2
    )
    assert "too low" in capsys.readouterr().err


def test_intermittent_fault_found_by_windows_with_its_duration(tmp_path, capsys):
    # 1/rev fault only during the last 1.5 s of 6 s: the whole-record 1/rev amplitude
    # (about 0.3 + 2.0 * 1.5/6 = 0.8) stays under the 1.0 limit, the 0.5 s windows see it
    rng = np.random.default_rng(8)
    t = np.arange(int(6.0 * FS)) / FS
    f1 = RPM / 60
    x = 0.3 * np.cos(2 * np.pi * f1 * t) + 1.2 * np.cos(2 * np.pi * 2 * f1 * t + 1.0)
    x += np.where(t >= 4.5, 2.0, 0.0) * np.cos(2 * np.pi * f1 * t)
    x += rng.normal(0, 0.1, t.size)
    ts = TimeSeries(t, FS, {"acc": x}, "flight.csv")
    whole = monitor(ts, RPM, CONFIG, "hover")
    assert whole.exceedances == ()
    rep = monitor(ts, RPM, CONFIG, "hover", window_s=0.5)
    assert [c.label for c in rep.exceedances] == ["1/rev"]
    (ex,) = rep.exceedances
    assert ex.exceeded_s == pytest.approx(1.5)
    assert ex.window_max == pytest.approx(2.3, abs=0.05)
    assert "above the limit for 1.5 s of 6 s" in rep.text()
    b = next(c for c in rep.checks if c.label == "b/rev")
    assert b.exceeded_s == 0.0
    # a window too short to separate the orders is a clear error
    with pytest.raises(InputError, match=r"window of 0.04 s.*too short"):
        monitor(ts, RPM, CONFIG, "hover", window_s=0.04)
    with pytest.raises(InputError, match="at most the record length"):
        monitor(ts, RPM, CONFIG, "hover", window_s=60.0)
