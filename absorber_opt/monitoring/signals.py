"""Measured time series: validated CSV reading and rotor-order extraction.

Shared by the monitoring prototype and the force estimation. The record type and its
reader ([`TimeSeries`][], [`read_csv`][]) live in [`absorber_opt.io.timeseries`][]
and are re-exported here. A record
is a CSV file with a header row: a time column ``time_s`` (s) and named signal columns, or
no time column and a sampling rate given by the caller. Everything a user can get wrong
(missing columns, non-numeric cells, non-uniform or non-increasing time, too short a
record, a sampling rate too low for the orders asked) is an
[`InputError`][] naming the file and the column, never a silently
wrong number.

Order amplitudes are found by linear least squares on cosines and sines at the exact
order frequencies (order x rpm / 60), not by an FFT: the record need not hold a whole
number of rotor revolutions, so there is no leakage or picket-fence error. The
uncertainty comes from the residual (``sigma^2 (A^T A)^-1``), which assumes the residual is
white noise; content at frequencies not fitted counts as noise.

Convention: a fitted component is ``x(t) = Re(X exp(i omega t)) = A cos(omega t + phi)``
with the phasor ``X = A exp(i phi)`` (``t`` measured from the record's time origin).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from absorber_opt.errors import InputError

# re-exported: the record and its reader live in the core (io.timeseries), where the
# analysis layer's record readers reach them too
from absorber_opt.io.timeseries import (  # noqa: F401
    CLIPPED_SHARE,
    FLAT_RUN,
    MIN_SAMPLES,
    TIME_COLUMN,
    TIME_JITTER,
    TimeSeries,
    channel_fault,
    check_channel,
    read_csv,
    worst_step,
)

#: Highest fitted frequency must be below ``NYQUIST_MARGIN * fs / 2`` (anti-alias roll-off).
NYQUIST_MARGIN = 0.8
#: The record must span this many periods of the smallest frequency spacing to fit.
MIN_SEPARATION_CYCLES = 2.0


@dataclass(frozen=True)
class OrderAmplitude:
    """One rotor order fitted in a signal (amplitude in the signal's units).

    Attributes
    ----------
    order : float
        The rotor order, per revolution (1 for 1/rev).
    frequency_hz : float
        Its frequency at the record's rotor speed, Hz.
    phasor : complex
        ``X`` with ``x(t) ~ Re(X exp(i omega t))``, the signal's units (phase relative to the
        record's time origin).
    covariance : ndarray
        (2, 2) covariance of ``(Re X, Im X)``, the signal's units squared.
    """

    order: float
    frequency_hz: float
    phasor: complex
    covariance: np.ndarray = field(repr=False)

    @property
    def amplitude(self) -> float:
        """Amplitude A (zero-to-peak) of ``A cos(omega t + phi)``."""
        return abs(self.phasor)

    @property
    def phase_rad(self) -> float:
        return math.atan2(self.phasor.imag, self.phasor.real)

    @property
    def amplitude_std(self) -> float:
        """Standard uncertainty of the amplitude (first-order, from the residual)."""
        return _amplitude_std(self.phasor, self.covariance)

    def as_dict(self) -> dict[str, float]:
        """The fitted order as JSON-ready numbers.

        Returns
        -------
        dict
            ``order``, ``frequency_hz`` (Hz), ``amplitude`` and ``amplitude_std`` (zero-to-peak,
            the signal's units) and ``phase_rad`` (rad).
        """
        return {
            "order": self.order,
            "frequency_hz": self.frequency_hz,
            "amplitude": self.amplitude,
            "amplitude_std": self.amplitude_std,
            "phase_rad": self.phase_rad,
        }


def _amplitude_std(phasor: complex, cov: np.ndarray) -> float:
    """Std of |X| from the covariance of (Re X, Im X), by the delta method.

    At |X| -> 0 the gradient is undefined; the RMS of the two std's is used there.
    """
    a = abs(phasor)
    if a < 1e-300:
        return float(math.sqrt(0.5 * np.trace(cov)))
    g = np.array([phasor.real, phasor.imag]) / a
    return float(math.sqrt(max(g @ cov @ g, 0.0)))


# --------------------------------------------------------------------------- checks
def order_frequencies_hz(rpm: float, orders: Sequence[float]) -> np.ndarray:
    """Frequencies of rotor orders, Hz: ``order * rpm / 60``.

    Parameters
    ----------
    rpm : float
        Rotor speed, rpm.
    orders : sequence of float
        Rotor orders, per revolution (1 = 1/rev).

    Returns
    -------
    ndarray
        (n_orders,) the order frequencies, Hz.
    """
    return np.asarray(orders, dtype=float) * float(rpm) / 60.0


def check_orders(
    series: TimeSeries,
    rpm: float,
    orders: Sequence[float],
    column: str | None = None,
    *,
    margin: float = NYQUIST_MARGIN,
) -> np.ndarray:
    """Check that ``series`` can resolve the rotor ``orders`` at ``rpm``; return their Hz.

    Parameters
    ----------
    series : TimeSeries
        The record (uniform sampling rate, duration in s).
    rpm : float
        Rotor speed, rpm (> 0).
    orders : sequence of float
        Rotor orders, per revolution (> 0, not repeated).
    column : str, optional
        The column the orders are fitted in, named in the messages.
    margin : float
        Fraction of the Nyquist frequency ``fs / 2`` the highest order must stay below.

    Returns
    -------
    ndarray
        (n_orders,) the order frequencies ``order * rpm / 60``, Hz.

    Raises
    ------
    InputError
        Naming the file and column: the rotor speed is not positive, an order is not
        positive or repeated, the highest order frequency is not below ``margin * fs / 2``,
        or the record is too short to separate the orders from each other and from the mean
        (`MIN_SEPARATION_CYCLES` periods of the smallest spacing).
    """
    where = f"{series.source}: column {column!r}" if column else series.source
    if not (math.isfinite(rpm) and rpm > 0):
        raise InputError(f"{where}: rotor speed must be > 0 rpm, got {rpm!r}")
    orders = [float(o) for o in orders]
    if not orders:
        raise InputError(f"{where}: no rotor orders asked")
    if any(not (math.isfinite(o) and o > 0) for o in orders):
        raise InputError(f"{where}: rotor orders must be > 0, got {orders}")
    if len(set(orders)) != len(orders):
        raise InputError(f"{where}: rotor orders repeated: {orders}")
    f = order_frequencies_hz(rpm, orders)
    fs = series.sampling_rate_hz
    k = int(np.argmax(f))
    if f[k] >= margin * fs / 2:
        raise InputError(
            f"{where}: sampling rate {fs:g} Hz too low for order {orders[k]:g}/rev at "
            f"{rpm:g} rpm ({f[k]:g} Hz); needs more than {2 * f[k] / margin:g} Hz "
            f"(Nyquist with a {1 - margin:.0%} margin)"
        )
    spacing = float(np.min(np.diff(np.sort(np.concatenate([[0.0], f])))))
    need = MIN_SEPARATION_CYCLES / spacing
    if series.duration_s < need:
        raise InputError(
            f"{where}: record of {series.duration_s:g} s too short to separate the orders "
            f"asked at {rpm:g} rpm; needs at least {need:g} s"
        )
    return f


# --------------------------------------------------------------------------- fitting
def harmonic_design_matrix(time_s: np.ndarray, frequencies_hz: Sequence[float]) -> np.ndarray:
    """Columns ``[1, cos w1 t, -sin w1 t, cos w2 t, -sin w2 t, ...]``.

    With these columns the coefficients of a component are ``(Re X, Im X)`` of its phasor,
    since ``Re(X e^{iwt}) = Re X cos wt - Im X sin wt``.

    Parameters
    ----------
    time_s : ndarray
        (N,) sample times, s.
    frequencies_hz : sequence of float
        (n_f,) frequencies of the components, Hz (``w = 2 pi f`` in rad/s).

    Returns
    -------
    ndarray
        (N, 1 + 2 n_f) the least-squares design matrix.
    """
    t = np.asarray(time_s, dtype=float)
    cols = [np.ones_like(t)]
    for fk in frequencies_hz:
        w = 2 * math.pi * float(fk)
        cols += [np.cos(w * t), -np.sin(w * t)]
    return np.column_stack(cols)


def fit_harmonics(
    time_s: np.ndarray, x: np.ndarray, frequencies_hz: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares phasors of ``x`` at the given frequencies (a constant fitted too).

    Parameters
    ----------
    time_s : ndarray
        (N,) sample times, s.
    x : ndarray
        (N,) the signal, any units.
    frequencies_hz : sequence of float
        (n_f,) frequencies fitted, Hz.

    Returns
    -------
    phasors : ndarray
        (n_f,) complex ``X_k`` with ``x(t) ~ c + sum_k Re(X_k exp(i w_k t))``, units of ``x``.
    covariance : ndarray
        (n_f, 2, 2) covariance of ``(Re X_k, Im X_k)``: ``sigma^2 (A^T A)^-1`` with
        ``sigma^2`` the residual variance (``RSS / (N - p)``).
    residual_rms : float
        RMS of the residual, in the units of ``x``.
    """
    A = harmonic_design_matrix(time_s, frequencies_hz)
    x = np.asarray(x, dtype=float)
    beta, *_ = np.linalg.lstsq(A, x, rcond=None)
    r = x - A @ beta
    n, p = A.shape
    dof = max(n - p, 1)
    sigma2 = float(r @ r) / dof
    cov = sigma2 * np.linalg.inv(A.T @ A)
    nf = len(frequencies_hz)
    ph = beta[1::2] + 1j * beta[2::2]
    covs = np.array([cov[1 + 2 * k : 3 + 2 * k, 1 + 2 * k : 3 + 2 * k] for k in range(nf)])
    return ph, covs, math.sqrt(float(r @ r) / n)


def extract_orders(
    series: TimeSeries, column: str, rpm: float, orders: Sequence[float]
) -> list[OrderAmplitude]:
    """Amplitude and phase of rotor ``orders`` (1 = 1/rev) in one column of a record.

    Validates the request ([`check_orders`][]) and fits all orders together, so that
    each is estimated with the others removed.

    Parameters
    ----------
    series : TimeSeries
        The record.
    column : str
        The signal's column.
    rpm : float
        Rotor speed, rpm (> 0).
    orders : sequence of float
        Rotor orders, per revolution (> 0, not repeated).

    Returns
    -------
    list of OrderAmplitude
        One per order, in the order asked: its frequency (Hz), phasor (units of the
        column) and the phasor's covariance.

    Raises
    ------
    InputError
        A missing column, or an order request the record cannot resolve.
    """
    x = series.column(column)
    f = check_orders(series, rpm, orders, column)
    ph, covs, _ = fit_harmonics(series.time_s, x, f)
    return [
        OrderAmplitude(float(o), float(fk), complex(X), c)
        for o, fk, X, c in zip(orders, f, ph, covs, strict=True)
    ]


def synthesize(
    time_s: np.ndarray,
    frequencies_hz: Sequence[float],
    phasors: Sequence[complex],
    *,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """``sum_k Re(X_k exp(i w_k t))`` plus white Gaussian noise (synthetic records).

    Parameters
    ----------
    time_s : ndarray
        (N,) sample times, s.
    frequencies_hz : sequence of float
        (n_f,) frequencies of the components, Hz.
    phasors : sequence of complex
        (n_f,) the components' phasors ``X_k`` (amplitude and phase), signal units.
    noise_std : float
        Standard deviation of the added noise, signal units; 0 adds none.
    rng : numpy.random.Generator, optional
        The noise's generator; default a fresh one.

    Returns
    -------
    ndarray
        (N,) the synthetic signal.
    """
    t = np.asarray(time_s, dtype=float)
    x = np.zeros_like(t)
    for fk, X in zip(frequencies_hz, phasors, strict=True):
        x += np.real(complex(X) * np.exp(2j * math.pi * float(fk) * t))
    if noise_std > 0:
        rng = rng if rng is not None else np.random.default_rng()
        x = x + rng.normal(0.0, noise_std, t.shape)
    return x
