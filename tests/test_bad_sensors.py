"""Bad sensors are not read as good data (issue 24, item 6).

Every record is a changed copy of a shipped one (studies/records): clipped, zeroed, or an
FRF thinned to a coarser line spacing. The oracle is the change made here (a clip level,
the lines kept), never the toolkit's own output.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from absorber_opt.analysis.records import (  # noqa: E402
    Records,
    TimeSeries,
    read_records,
    read_uff_frf,
    write_uff_records,
)
from absorber_opt.cli import main  # noqa: E402
from absorber_opt.errors import InputError  # noqa: E402

RECORDS = Path(__file__).resolve().parents[1] / "studies" / "records"
MONITOR = ["--rpm", "1200", "--regime", "hover", "--json"]


def _changed(tmp_path: Path, name: str, change) -> Path:
    """The shipped record ``name`` with every channel's samples passed through ``change``."""
    rec = read_records(RECORDS / f"{name}.uff")
    ts = rec.series
    cols = {c: change(c, np.asarray(ts.column(c), float)) for c in ts.columns}
    series = TimeSeries(ts.time_s, ts.sampling_rate_hz, cols, ts.source)
    return write_uff_records(tmp_path / f"{name}_changed.uff", Records(series, rec.channels))


def test_a_clipped_record_is_refused_not_reported_within_limits(tmp_path, capsys):
    shipped = RECORDS / "hub_hover_unbalance.uff"
    assert main(["monitor", str(shipped), *MONITOR]) == 0
    assert json.loads(capsys.readouterr().out)["exceedances"] == ["1/rev"]
    clipped = _changed(tmp_path, "hub_hover_unbalance", lambda c, y: np.clip(y, -1.5, 1.5))
    assert main(["monitor", str(clipped), *MONITOR]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flat-topped" in err[0] and "held at 1.5" in err[0], err


def test_an_all_zero_record_is_refused(tmp_path, capsys):
    zero = _changed(tmp_path, "hub_hover", lambda c, y: 0.0 * y)
    assert main(["monitor", str(zero), *MONITOR]) == 2
    err = capsys.readouterr().err
    assert "hub_lateral_acc" in err and "all zero" in err


def test_frf_of_a_zero_or_clipped_reference_is_refused(tmp_path):
    from absorber_opt.analysis.frf_estimation import estimate_frf

    zero = _changed(tmp_path, "absorber_responses", lambda c, y: 0.0 * y if c == "absorber1" else y)
    with pytest.raises(InputError, match=r"channel 'absorber1': all zero"):
        estimate_frf(read_records(zero), "absorber1")
    top = 0.5 * 0.0015947597568322996  # half the shipped channel's peak
    clip = _changed(
        tmp_path,
        "absorber_responses",
        lambda c, y: np.clip(y, -top, top) if c == "absorber1" else y,
    )
    with pytest.raises(InputError, match=r"channel 'absorber1': flat-topped"):
        estimate_frf(read_records(clip), "absorber1")  # identify reads FRFs the same way


def test_frf_estimate_warns_of_low_coherence(capsys):
    # absorber1 is a displacement, not the force that drives absorber2
    path = str(RECORDS / "absorber_responses.uff")
    assert main(["frf-estimate", path, "--input", "absorber1", "--json"]) == 0
    cap = capsys.readouterr()
    med = json.loads(cap.out)["coherence_median"][0]
    warn = [x for x in cap.err.splitlines() if x.startswith("warning:")]
    assert med < 0.5 and len(warn) == 1 and "coherence median" in warn[0], cap.err


def test_damping_at_the_resolution_limit_is_warned():
    from absorber_opt.analysis.ema import identification_warnings, identify

    frf = read_uff_frf(RECORDS / "tail_boom_shaker_frf.uff")
    fine = identify(frf, "half-power")
    assert identification_warnings(fine, frf.frequencies_hz) == []
    # every 8th line: 2 Hz spacing against the first mode's 2 zeta f = 3.2 Hz half-power band
    thin = replace(
        frf,
        frequencies_hz=frf.frequencies_hz[::8],
        values=frf.values[:, ::8],
        coherence=frf.coherence[:, ::8] if frf.coherence is not None else None,
    )
    coarse = identify(thin, "half-power")
    lines = identification_warnings(coarse, thin.frequencies_hz)
    assert any("mode 1" in x and "resolution-limited" in x for x in lines), lines


def test_a_clean_shipped_record_passes():
    from absorber_opt.monitoring.signals import channel_fault

    for name in ("hub_hover", "hub_hover_unbalance", "absorber_responses"):
        rec = read_records(RECORDS / f"{name}.uff")
        assert all(channel_fault(rec.column(c)) is None for c in rec.columns)
