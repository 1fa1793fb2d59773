"""Measured time series: the record type and its validated CSV reader.

A record is a CSV file with a header row: a time column ``time_s`` (s) and named signal
columns, or no time column and a sampling rate given by the caller. Everything a user can
get wrong (missing columns, non-numeric cells, non-uniform or non-increasing time, too short
a record) is an [`InputError`][] naming the file and the column,
never a silently wrong number.

Core of the toolkit: the measured records of [`absorber_opt.analysis.records`][] and the
rotor-order fits of [`absorber_opt.monitoring.signals`][] (which re-exports these names)
share it.
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from absorber_opt.errors import InputError

TIME_COLUMN = "time_s"
#: Fewest samples accepted in a record.
MIN_SAMPLES = 32
#: Sample intervals may differ from their median by this fraction (timestamp rounding).
TIME_JITTER = 0.01


@dataclass(frozen=True, eq=False)
class TimeSeries:
    """A uniformly sampled record: time, sampling rate and named signals.

    Parameters
    ----------
    time_s : numpy.ndarray
        Sample times [s], uniformly spaced, shape ``(n_samples,)``.
    sampling_rate_hz : float
        Sampling rate [Hz], the inverse of the sample interval.
    signals : dict of str to numpy.ndarray
        The signals by column name, each of shape ``(n_samples,)``, in the unit the source
        gives them in.
    source : str, optional
        Where the record came from (a file path), for messages; ``"<array>"`` (the default)
        for a record built in memory.
    """

    time_s: np.ndarray
    sampling_rate_hz: float
    signals: dict[str, np.ndarray]
    source: str = "<array>"

    @property
    def duration_s(self) -> float:
        """Record length N / fs, s."""
        return len(self.time_s) / self.sampling_rate_hz

    @property
    def columns(self) -> list[str]:
        return list(self.signals)

    def column(self, name: str) -> np.ndarray:
        """One signal; an [`InputError`][] naming the file if it is absent.

        Parameters
        ----------
        name : str
            The column's name in the header.

        Returns
        -------
        numpy.ndarray
            The samples, in the unit the file gives them in, shape ``(n_samples,)``.

        Raises
        ------
        InputError
            If there is no such column; the message lists those there are.
        """
        try:
            return self.signals[name]
        except KeyError:
            raise InputError(
                f"{self.source}: column {name!r} missing (columns: {', '.join(self.columns)})"
            ) from None


def _wanted_columns(
    header: list[str], columns: Sequence[str] | None, time_column: str, src: str
) -> list[str]:
    """The signal columns to read, checked against the header.

    Parameters
    ----------
    header
        the file's column names
    columns
        the columns asked for, or None for every column but the time column
    time_column
        name of the time column
    src
        the file, for messages

    Returns
    -------
    list of str
        the signal columns, in the order asked for (else the file's)
    """
    if columns is None:
        wanted = [c for c in header if c != time_column]
        if not wanted:
            raise InputError(f"{src}: no signal columns besides {time_column!r}")
    else:
        wanted = list(columns)
        if len(set(wanted)) != len(wanted):
            dup = next(c for c in wanted if wanted.count(c) > 1)
            raise InputError(f"{src}: column {dup!r} asked for twice")
        if time_column in wanted:
            raise InputError(f"{src}: column {time_column!r} is the time column, not a signal")
        for c in wanted:
            if c not in header:
                raise InputError(
                    f"{src}: column {c!r} missing (columns: {', '.join(header) or 'none'})"
                )
    return wanted


def read_csv(
    path: str | os.PathLike,
    columns: Sequence[str] | None = None,
    *,
    sampling_rate_hz: float | None = None,
    time_column: str = TIME_COLUMN,
) -> TimeSeries:
    """Read and validate a time-series CSV file.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with one header row of column names, then one row per sample.
    columns : sequence of str, optional
        Signal columns needed; each must be present (others are ignored). ``None`` keeps
        every column except the time column.
    sampling_rate_hz : float, optional
        Sampling rate [Hz], for a file without a time column. If the file has one as well,
        the two must agree to `TIME_JITTER`.
    time_column : str, optional
        Name of the time column [s].

    Returns
    -------
    TimeSeries
        Time [s] (from 0 at the sampling rate when the file has no time column), the
        sampling rate [Hz] and the signals, each of shape ``(n_samples,)`` in the file's
        units, in the order of ``columns`` (else the file's).

    Raises
    ------
    InputError
        One line naming the file and the column: file missing or empty, a needed column
        missing, a cell not a finite number, time not increasing or not uniform, fewer
        than `MIN_SAMPLES` samples, neither a time column nor a sampling rate.
    """
    p = Path(path)
    src = str(p)
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:
            header = _header(fh)
            table = _parse_fast(fh, len(header)) if header else None
    except FileNotFoundError:
        raise InputError(f"{src}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{src}: cannot read: {exc}") from None
    if not header:
        raise InputError(f"{src}: empty file (needs a header row of column names)")
    if len(set(header)) != len(header):
        dup = next(c for c in header if header.count(c) > 1)
        raise InputError(f"{src}: column {dup!r} appears twice in the header")
    has_time = time_column in header
    wanted = _wanted_columns(header, columns, time_column, src)
    if not has_time and sampling_rate_hz is None:
        raise InputError(
            f"{src}: column {time_column!r} missing and no sampling rate given "
            f"(columns: {', '.join(header)})"
        )
    need = ([time_column] if has_time else []) + wanted
    if table is not None:
        values = {c: np.ascontiguousarray(table[:, header.index(c)]) for c in need}
        del table
    else:  # anything unusual: the cell-by-cell reader, which names the line at fault
        values = _parse_slow(p, header, need, src)
    n = len(values[need[0]])
    if has_time:
        t = values[time_column]
        fs = _check_time(t, src, time_column)
        if sampling_rate_hz is not None and abs(fs - sampling_rate_hz) > TIME_JITTER * fs:
            raise InputError(
                f"{src}: column {time_column!r}: sampling rate {fs:g} Hz from the time "
                f"column disagrees with the {sampling_rate_hz:g} Hz given"
            )
    else:
        if not (sampling_rate_hz > 0 and math.isfinite(sampling_rate_hz)):
            raise InputError(f"{src}: sampling rate must be > 0, got {sampling_rate_hz!r}")
        fs = float(sampling_rate_hz)
        t = np.arange(n) / fs
    return TimeSeries(t, fs, {c: values[c] for c in wanted}, src)


def _header(fh) -> list[str]:
    """Column names from the first non-blank line (empty list for an empty file)."""
    for line in fh:
        cells = next(csv.reader([line]), [])
        if any(c.strip() for c in cells):
            return [c.strip() for c in cells]
    return []


def _parse_fast(fh, n_columns: int) -> np.ndarray | None:
    """The body as one float64 array by numpy's C parser, or None if it is anything but
    a clean, rectangular, finite table of at least `MIN_SAMPLES` rows.

    Ten million rows take seconds and the memory of the numbers (float64: the decimal
    values of a CSV do not survive float32). Every irregularity falls back to
    `_parse_slow`, whose one-line message names the line and column.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # "input contained no data" and the like
            a = np.loadtxt(fh, delimiter=",", dtype=float, ndmin=2, quotechar='"', comments=None)
    except (ValueError, UserWarning):
        return None
    if a.shape[1] != n_columns or a.shape[0] < MIN_SAMPLES or not np.isfinite(a).all():
        return None
    return a


def _parse_slow(p: Path, header: list[str], need: list[str], src: str) -> dict[str, np.ndarray]:
    """Cell by cell, for the exact message on a bad line (see [`read_csv`][])."""
    try:
        with p.open(newline="", encoding="utf-8-sig") as fh:
            rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{src}: cannot read: {exc}") from None
    data = rows[1:]
    if len(data) < MIN_SAMPLES:
        raise InputError(f"{src}: only {len(data)} samples; at least {MIN_SAMPLES} needed")
    values = {c: np.empty(len(data)) for c in need}
    idx = {c: header.index(c) for c in need}
    for i, row in enumerate(data):
        line = i + 2
        if len(row) != len(header):
            raise InputError(f"{src}: line {line}: {len(row)} fields, header has {len(header)}")
        for c in need:
            cell = row[idx[c]].strip()
            try:
                v = float(cell)
            except ValueError:
                raise InputError(
                    f"{src}: line {line}, column {c!r}: not a number: {cell!r}"
                ) from None
            if not math.isfinite(v):
                raise InputError(f"{src}: line {line}, column {c!r}: not finite: {cell!r}")
            values[c][i] = v
    return values


def _check_time(t: np.ndarray, src: str, col: str) -> float:
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{src}: column {col!r}: time not increasing at line {i + 3} "
            f"({t[i]:g} s then {t[i + 1]:g} s)"
        )
    j, step = worst_step(dt)
    if abs(dt[j] - step) > TIME_JITTER * step:
        raise InputError(
            f"{src}: column {col!r}: time not uniformly sampled at line {j + 3} "
            f"(step {dt[j]:g} s, median step {step:g} s)"
        )
    # fs from the whole span: robust to rounding of individual stamps
    return (len(t) - 1) / float(t[-1] - t[0])


def worst_step(dt: np.ndarray) -> tuple[int, float]:
    """Index of the step farthest from the median step, and the median step (the test of
    uniform sampling shared by every record reader).

    Parameters
    ----------
    dt : numpy.ndarray
        Sample intervals [s], shape ``(n_samples - 1,)``, not empty.

    Returns
    -------
    index : int
        Position in ``dt`` of the interval farthest from the median.
    median : float
        The median interval [s].
    """
    step = float(np.median(dt))
    return int(np.argmax(np.abs(dt - step))), step


#: share of the samples that may sit at the record's maximum or minimum, in flat runs,
#: before the channel is taken as clipped (by the sensor or the acquisition range)
CLIPPED_SHARE = 0.01
#: consecutive samples at one extreme that make a flat top: a smooth signal sampled
#: periodically can repeat its peak once a period, but not hold it for a step
FLAT_RUN = 2


def channel_fault(y: np.ndarray) -> str | None:
    """Why a channel is not good data: ``"all zero"``, ``"constant"``, ``"flat-topped
    (clipped at ...)"``, or None.

    Clipped: more than `CLIPPED_SHARE` of the samples sit at the maximum or the
    minimum (to 1e-9 of the range) in runs of at least `FLAT_RUN` samples.

    Parameters
    ----------
    y : numpy.ndarray
        One channel's samples, shape ``(n_samples,)``, in any unit.

    Returns
    -------
    str or None
        The fault in words (also a sample beyond
        [`MAX_RECORD_MAGNITUDE`][absorber_opt.io.limits.MAX_RECORD_MAGNITUDE]), or None for
        a usable channel.
    """
    y = np.asarray(y, float)
    top, bottom = float(np.max(y)), float(np.min(y))
    if top == 0.0 and bottom == 0.0:
        return "all zero"
    from absorber_opt.io.limits import MAX_RECORD_MAGNITUDE

    if max(abs(top), abs(bottom)) > MAX_RECORD_MAGNITUDE:  # the fits' sums would overflow
        big = top if abs(top) >= abs(bottom) else bottom
        return f"a sample of {big:g}, beyond any sensor's range (+/-{MAX_RECORD_MAGNITUDE:g})"
    span = top - bottom
    if span <= 1e-12 * max(abs(top), abs(bottom)):
        return f"constant ({top:g})"
    for level in (top, bottom):
        share = _flat_share(np.abs(y - level) <= 1e-9 * span)
        if share > CLIPPED_SHARE:
            return f"flat-topped: {share:.1%} of the samples held at {level:g} (clipped)"
    return None


def _flat_share(at: np.ndarray) -> float:
    """Share of the samples in runs of ``True`` at least `FLAT_RUN` long."""
    edges = np.diff(np.r_[0, at.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    runs = ends - starts
    return float(runs[runs >= FLAT_RUN].sum()) / at.size


def check_channel(y: np.ndarray, where: str, use: str) -> None:
    """InputError naming ``where`` (``"file: channel 'x'"``) if [`channel_fault`][]
    finds the channel unusable for ``use``.

    Parameters
    ----------
    y : numpy.ndarray
        One channel's samples, shape ``(n_samples,)``, in any unit.
    where : str
        The file and channel, as the message names them.
    use : str
        What the channel is for, completing "not usable ...", e.g. ``"for an FRF"``.

    Raises
    ------
    InputError
        ``"<where>: <fault>: not usable <use>; ..."`` if the channel has a fault.
    """
    fault = channel_fault(y)
    if fault is not None:
        raise InputError(f"{where}: {fault}: not usable {use}; check the sensor and its range")
