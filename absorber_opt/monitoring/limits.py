"""Simplified tail-rotor vibration monitoring: order amplitudes against limits.

A HUMS-like monitor: vibration is acquired on the tail
section, the flight regime is recognised, the vibration levels at the rotor orders are
compared with configurable exceedance limits per regime, and each exceedance is reported
with the causes and corrective actions of the maintenance chart.
This module is that comparison: [`monitor`][] extracts the order amplitudes of one signal
(least squares at the exact order frequencies, [`absorber_opt.monitoring.signals`][]), checks them
against a regime's limits and returns a [`MonitorReport`][].

Limits come from a TOML file ([`load_limits`][], example ``studies/monitor_limits.toml``)::

    [monitor]
    signal = "hub_lateral_velocity"   # CSV column to monitor (optional)
    units = "m/s"                     # label of the signal's units
    blades = 2                        # tail rotor blades b (b/rev, 2b/rev orders)

    [regimes.hover]                   # explicit limits, in the signal's units
    limits = { "1/rev" = 0.005, "b/rev" = 0.012 }

    [regimes.forward_flight]          # or: an analytical baseline times a margin factor
    baseline = { "1/rev" = 0.002, "b/rev" = 0.006 }
    factor = 2.0

Order labels are ``"N/rev"`` (N a number), ``"b/rev"`` or ``"Nb/rev"`` (N times the blade
count). An amplitude above its limit is an exceedance; the report also gives the margin in
standard uncertainties so that a marginal call is visible. The shipped chart is for a
five-bladed rotor, where b/rev is 5/rev; its b/rev entry is applied to b/rev of any rotor.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass

from absorber_opt.errors import InputError
from absorber_opt.io.files import Table, load_toml
from absorber_opt.io.limits import check_window
from absorber_opt.monitoring.signals import (
    NYQUIST_MARGIN,
    OrderAmplitude,
    TimeSeries,
    extract_orders,
)


@dataclass(frozen=True)
class Cause:
    """A possible cause of a vibration and its check / corrective action.

    Parameters
    ----------
    cause : str
        The possible cause, as the maintenance chart words it.
    action : str
        The check or corrective action for it.
    """

    cause: str
    action: str


#: A published maintenance chart (SAAF Oryx tail rotor vibration maintenance chart; a 5-bladed
#: tail rotor, so its "5/rev" is b/rev). Keys are order labels.
MAINTENANCE_CHART: dict[str, tuple[Cause, ...]] = {
    "1/rev": (
        Cause("Tail rotor unbalance", "Check and correct the unbalance"),
        Cause(
            "Condition of tail rotor blades",
            "Check the condition of each blade, make repairs or replace defective blade",
        ),
        Cause(
            "Condition of tail rotor transmission",
            "Check for play, tightening, brinelling and greasing. Check the torque load of "
            "the tail rotor attachment bolts",
        ),
        Cause("Rigging of tail rotor controls", "Check and re-rig if necessary"),
    ),
    "b/rev": (Cause("Tail rotor control", "Check the servo-controls and adjust if necessary"),),
}
MAINTENANCE_CHART_REFERENCE = "SAAF Oryx tail rotor vibration maintenance chart"
#: Orders extracted by default besides those with limits (fitting them keeps them out of
#: the residual and so out of each other's uncertainty).
DEFAULT_ORDERS = ("1/rev", "b/rev", "2b/rev")

_LABEL = re.compile(r"^\s*(?:(\d+(?:\.\d+)?)\s*)?(b)?\s*/\s*rev\s*$")


def parse_order(label: str, blades: int) -> float:
    """Rotor order of a label: ``"1/rev"`` -> 1, ``"b/rev"`` -> b, ``"2b/rev"`` -> 2b.

    Parameters
    ----------
    label : str
        ``"N/rev"`` (N a number), ``"b/rev"`` or ``"Nb/rev"``; blanks allowed.
    blades : int
        The rotor's blade count b.

    Returns
    -------
    float
        The order, per revolution (> 0).

    Raises
    ------
    ValueError
        A label of another form, or an order that is not positive.
    """
    m = _LABEL.match(label)
    if not m or (m.group(1) is None and m.group(2) is None):
        raise ValueError(f"order label {label!r}: expected 'N/rev', 'b/rev' or 'Nb/rev'")
    n = float(m.group(1)) if m.group(1) is not None else 1.0
    order = n * blades if m.group(2) else n
    if order <= 0:
        raise ValueError(f"order label {label!r}: order must be > 0")
    return order


def _chart_key(label: str, blades: int) -> str | None:
    order = parse_order(label, blades)
    if order == 1:
        return "1/rev"
    if order == blades:
        return "b/rev"
    return None


def causes_for(label: str, blades: int) -> tuple[Cause, ...]:
    """The chart's causes for an order label (empty if the chart has no entry).

    The chart has entries for 1/rev and b/rev; a label is matched by its order, so
    ``"5/rev"`` of a five-bladed rotor is its b/rev.

    Parameters
    ----------
    label : str
        An order label (see [`parse_order`][]).
    blades : int
        The rotor's blade count b.

    Returns
    -------
    tuple of Cause
        The possible causes and their corrective actions, in the chart's order.
    """
    key = _chart_key(label, blades)
    return MAINTENANCE_CHART.get(key, ()) if key else ()


@dataclass(frozen=True)
class RegimeLimits:
    """Exceedance limits of one flight regime.

    Parameters
    ----------
    name : str
        The regime's name (its key under ``regimes`` in the limits file).
    limits : dict of str to float
        Order label (``"1/rev"``, ``"b/rev"``, ...) -> amplitude limit, in the signal's units.
    basis : str, optional
        How the limits were set: ``"limits"`` (the default, given explicitly) or
        ``"baseline x <factor>"`` (a baseline times a margin factor).
    """

    name: str
    limits: dict[str, float]
    basis: str = "limits"


@dataclass(frozen=True)
class MonitorConfig:
    """A limits file: monitored signal, its units, blade count and the regimes' limits.

    Parameters
    ----------
    regimes : dict of str to RegimeLimits
        Regime name -> its limits.
    signal : str or None, optional
        Record column to monitor; None (the default) leaves it to the caller or to a record
        of one column.
    units : str, optional
        Label of the signal's units (``"m/s"``), for reports only; ``""`` by default.
    blades : int, optional
        Tail rotor blade count b, giving the b/rev orders; 2 by default.
    source : str, optional
        The limits file, for messages; ``"<config>"`` by default.
    """

    regimes: dict[str, RegimeLimits]
    signal: str | None = None
    units: str = ""
    blades: int = 2
    source: str = "<config>"

    def regime(self, name: str | None) -> RegimeLimits:
        """The named regime (the only one if ``name`` is None and there is one).

        Parameters
        ----------
        name : str or None
            The regime's name in the limits file; None if the file defines only one.

        Returns
        -------
        RegimeLimits
            Its limits by order label, in the signal's units.

        Raises
        ------
        InputError
            An unknown regime, or None with several regimes (naming the file).
        """
        if name is None:
            if len(self.regimes) == 1:
                return next(iter(self.regimes.values()))
            raise InputError(
                f"{self.source}: several regimes ({', '.join(self.regimes)}); name one"
            )
        if name not in self.regimes:
            raise InputError(
                f"{self.source}: regimes.{name}: no such regime "
                f"(regimes: {', '.join(self.regimes)})"
            )
        return self.regimes[name]


def limits_from_baseline(baseline: dict[str, float], factor: float) -> dict[str, float]:
    """Limits as an analytical baseline amplitude times a margin factor (> 1).

    Parameters
    ----------
    baseline : dict of str to float
        Order label -> baseline amplitude, in the signal's units.
    factor : float
        The margin factor (the limits file asks for >= 1).

    Returns
    -------
    dict of str to float
        Order label -> limit, in the signal's units.
    """
    return {k: float(v) * float(factor) for k, v in baseline.items()}


def _order_table(t: Table, key: str, blades: int) -> dict[str, float]:
    sub = t.table(key)
    out = {}
    for label in sub.keys():
        try:
            parse_order(label, blades)
        except ValueError as exc:
            raise sub.fail(label, str(exc)) from None
        out[label] = sub.number(label, positive=True)
    sub.done()
    if not out:
        raise t.fail(key, 'needs at least one order, e.g. { "1/rev" = 0.005 }')
    return out


def load_limits(path: str | os.PathLike) -> MonitorConfig:
    """Read a limits file (format in the module docstring); errors name file and key.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML limits file.

    Returns
    -------
    MonitorConfig
        The monitored signal, its units label, the blade count (default 2) and each
        regime's limits (explicit, or baseline times factor) in the signal's units.

    Raises
    ------
    InputError
        One line naming the file and key: a missing or unknown key, a bad order label, a
        non-positive limit, a factor below 1, both limits and baseline, or no regime.
    """
    root = load_toml(path)
    mon = root.table("monitor", None)
    signal, units, blades = None, "", 2
    if mon is not None:
        signal = mon.string("signal", None)
        units = mon.string("units", "")
        blades = mon.integer("blades", 2, min=1)
        mon.done()
    regs = root.table("regimes")
    regimes = {}
    for name in regs.keys():
        r = regs.table(name)
        if r.has("limits") and (r.has("baseline") or r.has("factor")):
            raise r.fail("limits", "give either limits or baseline and factor, not both")
        if r.has("limits"):
            regimes[name] = RegimeLimits(name, _order_table(r, "limits", blades))
        elif r.has("baseline"):
            factor = r.number("factor", min=1.0)
            base = _order_table(r, "baseline", blades)
            regimes[name] = RegimeLimits(
                name, limits_from_baseline(base, factor), f"baseline x {factor:g}"
            )
        else:
            r.done()  # a misspelt key ("limts") is named as unknown, not as a missing one
            raise r.fail("limits", "missing: give limits, or baseline and factor")
        r.done()
    if not regimes:
        raise root.fail("regimes", "no regimes defined")
    root.done()
    return MonitorConfig(regimes, signal, units, blades, str(path))


@dataclass(frozen=True)
class OrderCheck:
    """One order's amplitude beside its limit.

    Attributes
    ----------
    label : str
        The order label (``"1/rev"``, ``"b/rev"``, ...).
    measured : OrderAmplitude
        The order fitted over the whole record (amplitude in the signal's units).
    limit : float or None
        The regime's limit, in the signal's units; None for an order extracted, not limited.
    causes : tuple of Cause
        The maintenance chart's causes for this order (empty if it has no entry).
    exceeded_s : float or None
        Time the windowed amplitude is above the limit, s; None without windows or limit.
    window_max : float or None
        Largest windowed amplitude, in the signal's units; None without windows.
    """

    label: str
    measured: OrderAmplitude
    limit: float | None
    causes: tuple[Cause, ...]
    exceeded_s: float | None = None
    window_max: float | None = None

    @property
    def exceeded(self) -> bool:
        """Whole-record amplitude above the limit, or any window above it."""
        if self.limit is None:
            return False
        return self.measured.amplitude > self.limit or bool(self.exceeded_s)

    @property
    def ratio(self) -> float | None:
        """Amplitude / limit."""
        return None if self.limit is None else self.measured.amplitude / self.limit

    @property
    def margin_sigma(self) -> float | None:
        """(amplitude - limit) in standard uncertainties: |value| < 2 is a marginal call."""
        if self.limit is None:
            return None
        s = self.measured.amplitude_std
        return (self.measured.amplitude - self.limit) / s if s > 0 else float("inf")

    def as_dict(self) -> dict:
        """The check as JSON-ready data (one entry of ``monitor --json``'s ``orders``).

        Returns
        -------
        dict
            The fitted order's fields ([`OrderAmplitude.as_dict`][]), plus ``label``, ``limit``
            and ``ratio`` (None without a limit), ``margin_sigma`` (None if not finite),
            ``exceeded``; ``exceeded_s`` (s) and ``window_max`` with windows; ``causes`` (cause
            and action) when exceeded.
        """
        d = self.measured.as_dict()
        d.update(
            label=self.label,
            limit=self.limit,
            ratio=self.ratio,
            margin_sigma=_finite(self.margin_sigma),
            exceeded=self.exceeded,
        )
        if self.exceeded_s is not None:
            d.update(exceeded_s=self.exceeded_s, window_max=self.window_max)
        if self.exceeded:
            d["causes"] = [{"cause": c.cause, "action": c.action} for c in self.causes]
        return d


def _finite(x: float | None) -> float | None:
    return None if x is None or x != x or abs(x) == float("inf") else x


@dataclass(frozen=True)
class MonitorReport:
    """The result of [`monitor`][]: every order checked, and the exceedances.

    Attributes
    ----------
    regime : str
        The flight regime checked against.
    basis : str
        How its limits were set: ``"limits"`` or ``"baseline x <factor>"``.
    signal : str
        The record column monitored.
    units : str
        Label of the signal's units (from the limits file), ``""`` if none.
    rpm : float
        Tail rotor speed, rev/min.
    blades : int
        Tail rotor blade count b.
    checks : tuple of OrderCheck
        Every order fitted: the limited ones first, then the extra orders.
    source : str
        The record, for the report's first line.
    window_s : float or None
        Length of the windows the orders were also fitted in, s; None without windows.
    duration_s : float or None
        Length of the record, s.
    """

    regime: str
    basis: str
    signal: str
    units: str
    rpm: float
    blades: int
    checks: tuple[OrderCheck, ...]
    source: str = ""
    window_s: float | None = None
    duration_s: float | None = None

    @property
    def exceedances(self) -> tuple[OrderCheck, ...]:
        return tuple(c for c in self.checks if c.exceeded)

    def as_dict(self) -> dict:
        """The JSON form of ``absorber-opt monitor --json``.

        Returns
        -------
        dict
            ``source``, ``signal``, ``units``, ``rpm`` (rev/min), ``blades``, ``regime``,
            ``limit_basis``, ``orders`` (one [`OrderCheck.as_dict`][] each), ``exceedances``
            (their labels), ``window_s`` and ``duration_s`` (s) and ``chart_reference``.
        """
        return {
            "source": self.source,
            "signal": self.signal,
            "units": self.units,
            "rpm": self.rpm,
            "blades": self.blades,
            "regime": self.regime,
            "limit_basis": self.basis,
            "orders": [c.as_dict() for c in self.checks],
            "exceedances": [c.label for c in self.exceedances],
            "window_s": self.window_s,
            "duration_s": self.duration_s,
            "chart_reference": MAINTENANCE_CHART_REFERENCE,
        }

    def text(self) -> str:
        """A plain report: a line per order, then each exceedance with causes and actions.

        Returns
        -------
        str
            The report's lines, joined by newlines; ``"no exceedance"`` when none.
        """
        u = f" {self.units}" if self.units else ""
        lines = [
            f"{self.source}: signal {self.signal!r}, {self.rpm:g} rpm, {self.blades} blades, "
            f"regime {self.regime!r} "
            + ("(absolute limits)" if self.basis == "limits" else f"(limits: {self.basis})")
        ]
        for c in self.checks:
            m = c.measured
            lim = "no limit" if c.limit is None else f"limit {c.limit:.4g}{u}"
            flag = "  EXCEEDED" if c.exceeded else ""
            lines.append(
                f"  {c.label:>7} ({m.frequency_hz:7.2f} Hz): {m.amplitude:.4g} "
                f"+/- {m.amplitude_std:.2g}{u}, {lim}{flag}"
            )
        if not self.exceedances:
            lines.append("no exceedance")
        for c in self.exceedances:
            lines.append(
                f"EXCEEDANCE {c.label}: {c.measured.amplitude:.4g}{u} is {c.ratio:.2f} x the "
                f"limit ({c.margin_sigma:+.1f} sigma)"
            )
            if c.exceeded_s is not None:
                lines.append(
                    f"  above the limit for {c.exceeded_s:g} s of {self.duration_s:g} s "
                    f"(windows of {self.window_s:g} s; largest {c.window_max:.4g}{u})"
                )
            if not c.causes:
                lines.append("  no entry in the maintenance chart for this order")
            for i, cause in enumerate(c.causes, 1):
                lines.append(f"  {i}. {cause.cause}: {cause.action}")
        return "\n".join(lines)


def _windowed(
    series: TimeSeries,
    col: str,
    rpm: float,
    orders: list,
    labels: list[str],
    limits: dict,
    window_s: float,
) -> tuple[list, list]:
    """Time above each limit and peak amplitude of each order over consecutive windows.

    Parameters
    ----------
    series, col
        the record and the column monitored
    rpm
        tail rotor speed, rev/min
    orders, labels
        the orders fitted and their labels
    limits
        the regime's limits by label, the signal's units
    window_s
        window length, s

    Returns
    -------
    tuple
        per order: time above its limit (s; None for an order without a limit) and its
        highest windowed amplitude (the signal's units)
    """
    over, peak = [None] * len(labels), [None] * len(labels)
    if not (window_s > 0 and window_s <= series.duration_s):
        raise InputError(
            f"{series.source}: window of {window_s:g} s must be > 0 and at most the "
            f"record length {series.duration_s:g} s"
        )
    check_window(window_s, rpm, f"{series.source}: window")
    n = int(round(window_s * series.sampling_rate_hz))
    x = series.column(col)
    amps = []
    for start in range(0, len(x) - n + 1, n):
        sl = slice(start, start + n)
        win = TimeSeries(
            series.time_s[sl],
            series.sampling_rate_hz,
            {col: x[sl]},
            f"{series.source} (window of {window_s:g} s)",
        )
        amps.append([o.amplitude for o in extract_orders(win, col, rpm, orders)])
    amps = list(zip(*amps, strict=True))  # per order
    for i, lab in enumerate(labels):
        lim = limits.get(lab)
        peak[i] = float(max(amps[i]))
        if lim is not None:
            over[i] = n / series.sampling_rate_hz * sum(a > lim for a in amps[i])
    return over, peak


def monitor(
    series: TimeSeries,
    rpm: float,
    config: MonitorConfig,
    regime: str | None = None,
    *,
    signal: str | None = None,
    blades: int | None = None,
    extra_orders: Sequence[str] = DEFAULT_ORDERS,
    window_s: float | None = None,
) -> MonitorReport:
    """Check a vibration record against a regime's limits.

    Parameters
    ----------
    series : TimeSeries
        The record ([`read_csv`][absorber_opt.io.timeseries.read_csv]), time in s.
    rpm : float
        Tail rotor speed, rev/min.
    config : MonitorConfig
        The limits ([`load_limits`][]).
    regime : str, optional
        The regime's name; optional if the config has only one.
    signal : str, optional
        Column to monitor; default the config's, else the record's only column.
    blades : int, optional
        Tail rotor blade count; default the config's.
    extra_orders : sequence of str
        Order labels reported without a limit (if not limited already, and resolvable).
    window_s : float, optional
        If given, each order is also fitted in consecutive windows of this length (s): the
        report gives the time above each limit (a cockpit warning's exceedance duration), so
        an intermittent exceedance that the whole-record average hides is still flagged.

    Returns
    -------
    MonitorReport
        Every order's amplitude (signal units) beside its limit, and the exceedances.
    """
    b = int(blades if blades is not None else config.blades)
    reg = config.regime(regime)
    col = signal or config.signal
    if col is None:
        if len(series.columns) != 1:
            raise InputError(
                f"{series.source}: several signal columns ({', '.join(series.columns)}); "
                "name the one to monitor"
            )
        col = series.columns[0]
    labels = list(reg.limits)
    nyquist_ok = NYQUIST_MARGIN * series.sampling_rate_hz / 2
    for lab in extra_orders:
        # unasked orders the record cannot resolve are left out, not an error
        o = parse_order(lab, b)
        if all(o != parse_order(x, b) for x in labels) and o * rpm / 60 < nyquist_ok:
            labels.append(lab)
    orders = [parse_order(lab, b) for lab in labels]
    from absorber_opt.monitoring.signals import check_channel

    fitted = extract_orders(series, col, rpm, orders)  # checks the orders against the rate
    check_channel(series.column(col), f"{series.source}: channel {col!r}", "for monitoring")
    over, peak = [None] * len(labels), [None] * len(labels)
    if window_s is not None:
        over, peak = _windowed(series, col, rpm, orders, labels, reg.limits, window_s)
    checks = tuple(
        OrderCheck(lab, amp, reg.limits.get(lab), causes_for(lab, b), over[i], peak[i])
        for i, (lab, amp) in enumerate(zip(labels, fitted, strict=True))
    )
    return MonitorReport(
        reg.name,
        reg.basis,
        col,
        config.units,
        float(rpm),
        b,
        checks,
        series.source,
        window_s,
        series.duration_s,
    )
