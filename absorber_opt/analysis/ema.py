"""Experimental modal analysis of measured FRFs: LSCF/LSFD (sdypy-EMA) beside half-power.

Two identifications of the same [`FRF`][]:

- [`identify_lscf`][], the field's method for real data: sdypy-EMA's least-squares
  complex-frequency (LSCF) poles at increasing model order, the stable ones picked near
  the FRF's peaks (its stabilisation chart, [`plot_stabilisation`][]), then its
  least-squares frequency-domain (LSFD) fit of the residues ``A_jr`` of every response
  ``j`` with lower and upper residual terms;
- [`identify_half_power`][], the classical hand method: damping by the 3 dB
  bandwidth of each peak of the driving-point FRF, real shapes from the imaginary part of
  the receptances at the peaks, and the Rayleigh fit of the damping ratios
  ([`absorber_opt.analysis.identification`][]).

Residues and mass-normalised shapes. For proportional damping a receptance is
``H_jp = sum_r phi_jr phi_pr / (omega_r^2 - omega^2 + 2 i zeta_r omega_r omega)`` with
mass-normalised shapes, and its partial fractions have the residue
``A_jr = phi_jr phi_pr / (2 i omega_dr)`` at the pole ``lambda_r = -zeta_r omega_r +
i omega_dr``. With the driving point ``p`` measured, ``phi_pr = sqrt(Re(2 i omega_dr
A_pr))`` and ``phi_jr = Re(2 i omega_dr A_jr) / phi_pr``: the shapes are mass-normalised,
and the mode's modal (effective) mass at ``p`` is ``1 / phi_pr^2`` ([`identified_host`][]).

The pole picking needs ``f_window`` (sdypy-EMA's ``select_closest_poles``: the width of
the windows, shrinking from ``f_window/2``, in which the stable poles near each
approximate frequency are averaged). Its default of 50 Hz reaches down to 0 Hz for a
low mode, where LSCF has spurious stable poles, and the pick lands there. It is chosen
here from the data: the smallest spacing between neighbouring peaks and between the
lowest peak and the band's lower edge, so each window stays between its neighbours. The
band itself starts a few lines above 0 Hz (`SKIP_LINES`), leaving out the DC line
and the first lines, which the segment window's leakage of the mean corrupts.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import find_peaks

from absorber_opt.analysis.frf_estimation import FRF, save_figure
from absorber_opt.analysis.records import require_lab
from absorber_opt.errors import InputError, SolveError

METHODS = ("lscf", "half-power")
#: Frequency lines left out above 0 Hz by default (DC and the window's leakage of it).
SKIP_LINES = 3
#: Default highest LSCF model order (sdypy-EMA's ``pol_order_high``).
MAX_ORDER = 30
#: A peak is a mode if its prominence is at least this fraction of its height ...
MIN_PROMINENCE = 0.1
#: ... and at least this fraction of the highest peak of the band (not a noise ripple).
MIN_RELATIVE_HEIGHT = 0.02
#: The default band ends at the last line whose excitation PSD reaches this fraction of
#: its median (estimated FRFs) or whose median coherence reaches MIN_COHERENCE (files).
MIN_EXCITATION = 0.01
MIN_COHERENCE = 0.5
#: Stability tolerances of the chart: relative change of frequency and damping.
STABLE_FREQUENCY, STABLE_DAMPING = 0.001, 0.05
TWO_PI = 2 * np.pi


@dataclass(frozen=True, eq=False)
class Stabilisation:
    """The LSCF stabilisation chart: poles per model order, stable ones, the picks.

    Attributes
    ----------
    orders : ndarray
        (n_orders,) LSCF model orders, 2, 4, ..., 2 ``max_order``.
    pole_frequencies_hz : tuple of ndarray
        One array per model order: the frequencies of its poles (positive frequency) in
        ``band_hz``, Hz.
    stable_frequencies_hz : tuple of ndarray
        One array per model order: the frequencies of its poles stable in frequency and
        damping with the next lower order, in ``band_hz``, Hz (empty for the first order).
    picked_order_index : ndarray
        (n_modes,) int, the index into ``orders`` of the order each picked pole comes from.
    band_hz : tuple of float
        (low, high) band fitted and drawn, Hz.
    """

    orders: np.ndarray
    pole_frequencies_hz: tuple[np.ndarray, ...]
    stable_frequencies_hz: tuple[np.ndarray, ...]
    picked_order_index: np.ndarray
    band_hz: tuple[float, float]


@dataclass(frozen=True, eq=False)
class ModalIdentification:
    """Identified modes of one FRF set.

    Attributes
    ----------
    method : str
        The identification method: ``"lscf"`` or ``"half-power"``.
    frequencies_hz : ndarray
        (n_modes,) undamped natural frequencies ``|lambda_r| / 2 pi`` (lscf), or the peak
        frequencies of ``|H|`` (half-power), Hz.
    damping_ratios : ndarray
        (n_modes,) modal damping ratios, -.
    shapes : ndarray or None
        (n_points, n_modes) real shapes at the responses: mass-normalised (kg^-1/2) when
        ``mass_normalised``, else unit norm with the last point positive.
    points : tuple of str
        (n_points,) names of the response channels, the rows of ``shapes`` and ``residues``.
    mass_normalised : bool
        True if ``shapes`` are mass-normalised (LSCF with the driving point measured); False
        (the default) for unit-norm shapes.
    residues : ndarray or None
        (n_points, n_modes) complex receptance residues ``A_jr``, m/N/s (lscf); None
        (half-power).
    driving_point : int or None
        Index in ``points`` of the response at the reference, or None if not measured.
    rayleigh : tuple of float or None
        Rayleigh coefficients ``(alpha, beta)`` fitted to the damping ratios, alpha in 1/s and
        beta in s (half-power with two or more modes); else None.
    stabilisation : Stabilisation or None
        The LSCF stabilisation chart (lscf); None (half-power).
    band_hz : tuple of float
        (low, high) band identified, Hz.
    options : dict
        The method's settings as used, JSON-ready (lscf: ``max_order``, ``f_window_hz`` in
        Hz, ``approx_hz`` in Hz; half-power: ``damping_from``, the response giving the
        damping ratios).
    source : str
        The FRFs' source (their file), for messages.
    """

    method: str
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray | None
    points: tuple[str, ...]
    mass_normalised: bool = False
    residues: np.ndarray | None = None
    driving_point: int | None = None
    rayleigh: tuple[float, float] | None = None
    stabilisation: Stabilisation | None = None
    band_hz: tuple[float, float] = (0.0, 0.0)
    options: dict = field(default_factory=dict)
    source: str = ""

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    def modal_mass(self, mode: int = 0, point: int | None = None) -> float:
        """Modal (effective) mass of a mode at a response point, ``1 / phi_p^2``, kg.

        Parameters
        ----------
        mode : int
            Index of the mode, 0 for the first identified.
        point : int, optional
            Index of the response point in ``points``; default the driving point.

        Returns
        -------
        float
            The modal mass, kg: the inverse square of the mass-normalised shape at the point.

        Raises
        ------
        InputError
            The shapes are not mass-normalised (half-power, or no driving point measured).
        """
        if not self.mass_normalised or self.shapes is None:
            raise InputError(
                f"{self.source}: the {self.method} shapes are not mass-normalised (needs "
                "LSCF/LSFD residues with the driving point measured)"
            )
        p = self.driving_point if point is None else point
        return 1.0 / float(self.shapes[p, mode]) ** 2

    def modal_model(self):
        """The identified modes as a [`ModalModel`][absorber_opt.modal_model.ModalModel].

        Its dofs are the identified points, its shapes the mass-normalised ones
        (kg^-1/2), its ``attachment_dof`` the driving point, so
        ``modes_host(ident.modal_model(), points)`` designs on every identified mode.
        Only the identified modes are known: a host built on them has no residual
        flexibility of higher modes.

        Returns
        -------
        ModalModel
            The modes sorted by frequency (Hz), their damping ratios, the shapes at the
            identified points (kg^-1/2) and unit generalised masses.

        Raises
        ------
        InputError
            The shapes are not mass-normalised (half-power, or no driving point).
        """
        from absorber_opt.modal_model import ModalModel

        self.modal_mass(0)  # the one-line refusal of shapes that are not mass-normalised
        order = np.argsort(self.frequencies_hz, kind="stable")
        n = self.n_modes
        return ModalModel(
            frequencies_hz=np.asarray(self.frequencies_hz, float)[order],
            damping_ratios=np.asarray(self.damping_ratios, float)[order],
            shapes=np.asarray(self.shapes, float)[:, order],
            dofs=tuple(self.points),
            node_ids=np.zeros(0, int),
            node_coordinates_m=np.zeros((0, 3)),
            rigid_body=np.zeros(n, bool),
            generalised_masses=np.ones(n),
            source=self.source,
            normalisation=f"{self.method}: residues through the driving point",
            meta={"attachment_dof": self.points[self.driving_point]},
        )

    def as_dict(self) -> dict:
        """The identification as JSON-ready data (the output of ``identify``).

        Returns
        -------
        dict
            ``method``, ``band_hz`` (low, high in Hz), ``points``, ``driving_point`` (its name
            or None), ``options``, and ``modes``: one dict per mode with ``mode`` (from 1),
            ``frequency_hz``, ``damping_ratio`` and, where known, ``shape`` (point -> value),
            ``shape_normalisation`` and ``modal_mass_kg``; plus ``rayleigh``
            (``alpha_per_s`` in 1/s, ``beta_s`` in s) when fitted.
        """
        modes = []
        for r in range(self.n_modes):
            m = {
                "mode": r + 1,
                "frequency_hz": float(self.frequencies_hz[r]),
                "damping_ratio": float(self.damping_ratios[r]),
            }
            if self.shapes is not None:
                m["shape"] = {p: float(self.shapes[j, r]) for j, p in enumerate(self.points)}
                m["shape_normalisation"] = "mass" if self.mass_normalised else "unit norm"
            if self.mass_normalised and self.driving_point is not None:
                m["modal_mass_kg"] = self.modal_mass(r)
            modes.append(m)
        d = {
            "method": self.method,
            "band_hz": list(self.band_hz),
            "points": list(self.points),
            "driving_point": None
            if self.driving_point is None
            else self.points[self.driving_point],
            "modes": modes,
            "options": self.options,
        }
        if self.rayleigh is not None:
            d["rayleigh"] = {"alpha_per_s": self.rayleigh[0], "beta_s": self.rayleigh[1]}
        return d


# --------------------------------------------------------------------------- helpers
def _band(frf: FRF, band_hz: Sequence[float] | None) -> tuple[float, float]:
    f = frf.frequencies_hz
    if band_hz is None:
        # above the excited band the FRF is noise over noise: end where the excitation's
        # PSD falls below a fraction of its median (estimates), else the coherence
        hi = f.size - 1
        if frf.excitation_psd is not None:
            psd = frf.excitation_psd
            ok = np.flatnonzero(psd >= MIN_EXCITATION * np.median(psd[1:]))
            hi = int(ok[-1]) if ok.size else hi
        elif frf.coherence is not None:
            ok = np.flatnonzero(np.median(frf.coherence, axis=0) >= MIN_COHERENCE)
            hi = int(ok[-1]) if ok.size else hi
        lo = min(SKIP_LINES, hi - 2)
        return float(f[lo]), float(f[hi])
    lo, hi = (float(x) for x in band_hz)
    if not (0 <= lo < hi) or hi < f[1] or lo > f[-2]:
        raise InputError(
            f"{frf.source}: band [{lo:g}, {hi:g}] Hz must be increasing and overlap the "
            f"measured {f[0]:g}-{f[-1]:g} Hz"
        )
    return max(lo, float(f[1])), min(hi, float(f[-1]))


def _mode_indicator(frf: FRF) -> np.ndarray:
    """Sum over the responses of |H| normalised per response (peaks of every point count)."""
    mag = np.nan_to_num(np.abs(frf.values))
    scale = np.max(mag, axis=1, keepdims=True)
    scale[scale == 0] = 1.0
    return np.sum(mag / scale, axis=0)


def peak_frequencies(
    frf: FRF, band_hz: tuple[float, float], n_modes: int | None = None
) -> np.ndarray:
    """Approximate natural frequencies: the prominent peaks of the mode indicator, Hz.

    A peak counts if its prominence is at least `MIN_PROMINENCE` of its height and
    `MIN_RELATIVE_HEIGHT` of the band's maximum (noise ripples where the response
    is small have a large relative prominence but a tiny absolute one); with ``n_modes``
    the most prominent ones are kept (in frequency order).

    Parameters
    ----------
    frf : FRF
        The measured FRFs; the mode indicator is the sum over the responses of |H|
        normalised per response.
    band_hz : tuple of float
        (low, high) band searched, Hz.
    n_modes : int, optional
        Keep only the ``n_modes`` most prominent peaks; default every peak that counts.

    Returns
    -------
    ndarray
        (n_peaks,) peak frequencies in increasing order, Hz (lines of the FRF's axis).

    Raises
    ------
    SolveError
        No peak in the band.
    """
    f = frf.frequencies_hz
    y = _mode_indicator(frf)
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    idx, props = find_peaks(y[sel], prominence=0.0)
    prom = props["prominences"]
    keep = (prom >= MIN_PROMINENCE * y[sel][idx]) & (prom >= MIN_RELATIVE_HEIGHT * y[sel].max())
    idx, prom = idx[keep], prom[keep]
    if n_modes is not None:
        order = np.argsort(prom)[::-1][:n_modes]
        idx = np.sort(idx[order])
    if idx.size == 0:
        raise SolveError(f"{frf.source}: no resonance peak in {band_hz[0]:g}-{band_hz[1]:g} Hz")
    return f[sel][idx]


def _default_f_window(approx_hz: np.ndarray, band_hz: tuple[float, float]) -> float:
    """Smallest gap between neighbouring peaks and between the lowest peak and the band."""
    edges = np.concatenate([[band_hz[0]], np.sort(approx_hz)])
    return float(np.min(np.diff(edges)))


def _mass_normalised(residues: np.ndarray, poles: np.ndarray, p: int, src: str) -> np.ndarray:
    """``phi_jr = Re(2 i omega_d A_jr) / sqrt(Re(2 i omega_d A_pr))`` (module docstring)."""
    prod = np.real(2j * poles.imag[None, :] * residues)
    drive = prod[p]
    bad = np.flatnonzero(drive <= 0)
    if bad.size:
        raise SolveError(
            f"{src}: the driving-point residue of mode {int(bad[0]) + 1} is not positive "
            "(the mode is not seen at the driving point, or the FRF sign is reversed)"
        )
    return prod / np.sqrt(drive)[None, :]


# --------------------------------------------------------------------------- LSCF + LSFD
def _lscf_lsfd(
    ema: Any,
    frf: FRF,
    band: tuple[float, float],
    approx: np.ndarray,
    window: float,
    max_order: int,
    df: float,
) -> tuple[Any, np.ndarray, np.ndarray]:
    """Poles picked near ``approx`` by LSCF and their residues by LSFD (sdypy-EMA).

    Parameters
    ----------
    ema
        the imported sdypy.EMA module
    frf
        measured FRFs of one reference, uniform frequency axis, known form
    band
        (low, high) band fitted, Hz
    approx
        approximate natural frequencies, Hz
    window
        pole-picking window, Hz
    max_order
        highest LSCF model order
    df
        frequency step, Hz

    Returns
    -------
    tuple
        the sdypy-EMA model, the poles (rad/s) and the residues (points x modes)
    """
    f = frf.frequencies_hz
    keep = (f > 0) & (f <= band[1] + 0.5 * df)
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")  # its clamping notices and progress bars
        model = ema.Model(
            frf=frf.values[:, keep],
            freq=f[keep],
            lower=band[0],
            upper=f[keep][-1] + 0.5 * df,
            pol_order_high=int(max_order),
            frf_form=frf.form,
            driving_point=frf.driving_point,
        )
        model.get_poles(method="lscf", show_progress=False)
        model.select_closest_poles(
            list(approx), f_window=window, fn_temp=STABLE_FREQUENCY, xi_temp=STABLE_DAMPING
        )
        poles = np.array([model.all_poles[i][j] for i, j in model.pole_ind])
        _, residues = model.get_constants(
            method="lsfd", f_lower=band[0], f_upper=min(band[1], model.freq[-1])
        )
    return model, poles, residues


def _checked_modes(
    poles: np.ndarray,
    approx: np.ndarray,
    band: tuple[float, float],
    window: float,
    src: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies and damping ratios of ``poles``, checked against their peaks.

    Parameters
    ----------
    poles
        picked poles, rad/s
    approx
        approximate natural frequencies they were picked for, Hz
    band
        (low, high) band fitted, Hz
    window
        pole-picking window, Hz
    src
        the FRFs' source, for messages

    Returns
    -------
    tuple
        natural frequencies (Hz) and damping ratios (-)

    Raises
    ------
    SolveError
        A pick outside the band or far from its peak, or a non-positive damping.
    """
    fn = np.abs(poles) / TWO_PI
    zeta = -poles.real / np.abs(poles)
    for r, (fr, ar) in enumerate(zip(fn, approx, strict=True)):
        if not (band[0] <= fr <= band[1]) or abs(fr - ar) > 0.5 * max(window, 2.0):
            raise SolveError(
                f"{src}: mode {r + 1}: LSCF picked a pole at {fr:.4g} Hz for the peak at "
                f"{ar:.4g} Hz; give approximate frequencies, a band or a larger max order"
            )
        if not zeta[r] > 0:
            raise SolveError(f"{src}: mode {r + 1} at {fr:.4g} Hz: non-positive damping")
    return fn, zeta


def _uniform_step(frf: FRF) -> float:
    """The frequency step of FRFs LSCF/LSFD can fit (known form, uniform axis).

    Parameters
    ----------
    frf
        measured FRFs of one reference

    Returns
    -------
    float
        the frequency step, Hz
    """
    src = frf.source
    f = frf.frequencies_hz
    if frf.form not in ("receptance", "mobility", "accelerance"):
        raise InputError(
            f"{src}: LSFD needs the FRF form, which the channels do not say (a response "
            "quantity or units per force): give --form receptance|mobility|accelerance"
        )
    df = float(np.median(np.diff(f)))
    if np.max(np.abs(np.diff(f) - df)) > 1e-6 * df:
        raise InputError(f"{src}: LSCF needs a uniform frequency axis")
    return df


def identify_lscf(
    frf: FRF,
    *,
    band_hz: Sequence[float] | None = None,
    approx_hz: Sequence[float] | None = None,
    n_modes: int | None = None,
    max_order: int = MAX_ORDER,
    f_window_hz: float | None = None,
) -> ModalIdentification:
    """Poles by LSCF with a stabilisation chart, residues and shapes by LSFD (sdypy-EMA).

    Parameters
    ----------
    frf : FRF
        Measured FRFs of one reference, uniform frequency axis, known form.
    band_hz : sequence of float, optional
        (low, high) band fitted, Hz; default line `SKIP_LINES` to the last line whose excitation
        PSD >= `MIN_EXCITATION` x its median (files: median coherence >= `MIN_COHERENCE`).
    approx_hz : sequence of float, optional
        Approximate natural frequencies, Hz; default the peaks ([`peak_frequencies`][]).
    n_modes : int, optional
        Keep the ``n_modes`` most prominent peaks (when ``approx_hz`` is not given).
    max_order : int
        Highest LSCF model order (sdypy-EMA's ``pol_order_high``).
    f_window_hz : float, optional
        sdypy-EMA's pole-picking window, Hz; default from the data (module docstring).

    Returns
    -------
    ModalIdentification
        Frequencies ``|lambda_r| / 2 pi`` (Hz), damping ratios, real shapes (kg^-1/2 if the
        driving point is measured, else unit norm), residues (m/N/s) and the chart.

    Raises
    ------
    InputError
        The FRF's form is unknown or its frequency axis is not uniform.
    SolveError
        No peak, a pick off the band or far from its peak, a damping or driving-point residue <= 0.
    """
    ema = require_lab("sdypy.EMA")
    src = frf.source
    df = _uniform_step(frf)
    band = _band(frf, band_hz)
    approx = (
        np.sort(np.asarray(approx_hz, dtype=float))
        if approx_hz is not None
        else peak_frequencies(frf, band, n_modes)
    )
    window = f_window_hz if f_window_hz is not None else _default_f_window(approx, band)
    # sdypy-EMA rebuilds the axis from 0 Hz itself and fits up to its `upper` line: give it
    # the lines up to the band's top only (above it the FRF may be noise over noise)
    model, poles, residues = _lscf_lsfd(ema, frf, band, approx, window, max_order, df)
    fn, zeta = _checked_modes(poles, approx, band, window, src)
    p = frf.driving_point
    if p is not None:
        shapes = _mass_normalised(residues, poles, p, src)
    else:
        from absorber_opt.structures.modal import normalise_shape

        shapes = normalise_shape(np.real(2j * poles.imag[None, :] * residues))
    chart = _chart(model, band)
    return ModalIdentification(
        method="lscf",
        frequencies_hz=fn,
        damping_ratios=zeta,
        shapes=shapes,
        points=tuple(frf.names),
        mass_normalised=p is not None,
        residues=residues,
        driving_point=p,
        stabilisation=chart,
        band_hz=band,
        options={
            "max_order": int(max_order),
            "f_window_hz": float(window),
            "approx_hz": [float(a) for a in approx],
        },
        source=src,
    )


def _chart(model, band: tuple[float, float]) -> Stabilisation:
    """The chart's data from sdypy-EMA's model after pole selection.

    sdypy-EMA's stability matrix holds in its column ``c`` the poles of order index
    ``c + 1`` that agree with those of order index ``c`` (its last column is a leftover
    of the first order), so column ``c`` is drawn at order index ``c + 1``.
    """
    poles, stable = [], []
    n = len(model.pole_freq)
    for j, fr in enumerate(model.pole_freq):
        fr = np.asarray(fr, dtype=float)
        poles.append(fr[(fr >= band[0]) & (fr <= band[1])])
        st = np.asarray(model.f_stable[:, j - 1], dtype=float) if 0 < j < n else np.array([])
        stable.append(st[(st >= band[0]) & (st <= band[1])])
    orders = 2 * (np.arange(n) + 1)  # LSCF orders 2, 4, ..., 2 max_order
    return Stabilisation(
        orders, tuple(poles), tuple(stable), np.asarray(model.pole_ind)[:, 0], band
    )


def plot_stabilisation(ident: ModalIdentification, frf: FRF, path: str | os.PathLike) -> Path:
    """Write the stabilisation chart (poles per model order over the mode indicator) as PNG.

    Parameters
    ----------
    ident : ModalIdentification
        An LSCF identification (it holds the chart).
    frf : FRF
        The FRFs it was identified from; their mode indicator is drawn on a second axis.
    path : str or os.PathLike
        The PNG file, written completely or not at all.

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        ``ident`` has no stabilisation chart (not LSCF), or the file cannot be written.
    """
    chart = ident.stabilisation
    if chart is None:
        raise InputError("a stabilisation chart needs an LSCF identification")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5))
    ax = fig.subplots()
    for k, order in enumerate(chart.orders):
        ax.plot(
            chart.pole_frequencies_hz[k],
            np.full(chart.pole_frequencies_hz[k].size, order),
            "o",
            ms=2.5,
            mfc="none",
            color="0.6",
        )
        ax.plot(
            chart.stable_frequencies_hz[k],
            np.full(chart.stable_frequencies_hz[k].size, order),
            "+",
            ms=5,
            color="tab:blue",
        )
    ax.plot(
        ident.frequencies_hz,
        chart.orders[chart.picked_order_index],
        "s",
        ms=8,
        mfc="none",
        color="tab:red",
        label="picked poles",
    )
    ax.plot([], [], "o", ms=2.5, mfc="none", color="0.6", label="poles")
    ax.plot([], [], "+", color="tab:blue", label="stable in frequency and damping")
    ax.set_xlabel("frequency, Hz")
    ax.set_ylabel("LSCF model order")
    ax.set_xlim(*chart.band_hz)
    ax2 = ax.twinx()
    sel = (frf.frequencies_hz >= chart.band_hz[0]) & (frf.frequencies_hz <= chart.band_hz[1])
    ax2.semilogy(frf.frequencies_hz[sel], _mode_indicator(frf)[sel], color="k", lw=0.8)
    ax2.set_ylabel("sum of normalised |H|")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{Path(ident.source).name}: LSCF stabilisation chart", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


# --------------------------------------------------------------------------- half power
def identify_half_power(
    frf: FRF,
    *,
    band_hz: Sequence[float] | None = None,
    approx_hz: Sequence[float] | None = None,
    n_modes: int | None = None,
    point: str | None = None,
) -> ModalIdentification:
    """The half-power identification: 3 dB damping, quadrature shapes, Rayleigh fit.

    The FRFs are converted to receptance; damping ratios come from the peaks of the
    driving-point receptance (or ``point``, or the response with the largest peak),
    shapes from the imaginary parts of all receptances at the peak frequencies
    ([`absorber_opt.analysis.identification.mode_shapes_from_frf`][]), and with two or more
    modes the Rayleigh coefficients from the damping ratios.

    Parameters
    ----------
    frf : FRF
        Measured FRFs of one reference, of known form (converted to receptance, m/N).
    band_hz : sequence of float, optional
        (low, high) band searched, Hz; default as in [`identify_lscf`][].
    approx_hz : sequence of float, optional
        Approximate peak frequencies, Hz; default the peaks ([`peak_frequencies`][]).
    n_modes : int, optional
        Keep the ``n_modes`` most prominent peaks (when ``approx_hz`` is not given).
    point : str, optional
        Response giving the damping ratios; default the driving point, else the largest peak's.

    Returns
    -------
    ModalIdentification
        Peak frequencies of |H| (Hz), half-power damping ratios, unit-norm real shapes
        and, for two or more modes, the Rayleigh coefficients (alpha in 1/s, beta in s).

    Raises
    ------
    InputError
        The FRF's form is unknown, or ``point`` is not a response.
    SolveError
        No peak, or a peak whose half-power points are not found.
    """
    from absorber_opt.analysis.identification import (
        half_power_damping,
        mode_shapes_from_frf,
        rayleigh_fit,
    )

    band = _band(frf, band_hz)
    approx = (
        np.asarray(approx_hz, dtype=float)
        if approx_hz is not None
        else peak_frequencies(frf, band, n_modes)
    )
    f, H = frf.receptance()
    if point is not None:
        j = frf.index(point)
    elif frf.driving_point is not None:
        j = frf.driving_point
    else:
        j = int(np.argmax(np.max(np.abs(H), axis=1)))
    sel = (f >= band[0]) & (f <= band[1])
    try:
        peaks, zeta = half_power_damping(f[sel], H[j, sel], peaks_hz=approx)
    except ValueError as exc:
        raise SolveError(f"{frf.source}: half-power: {exc}") from None
    shapes = mode_shapes_from_frf(f[sel], H[:, sel], peaks)
    ray = rayleigh_fit(peaks, zeta) if peaks.size >= 2 else None
    return ModalIdentification(
        method="half-power",
        frequencies_hz=peaks,
        damping_ratios=zeta,
        shapes=shapes,
        points=tuple(frf.names),
        driving_point=frf.driving_point,
        rayleigh=ray,
        band_hz=band,
        options={"damping_from": frf.names[j]},
        source=frf.source,
    )


def identify(frf: FRF, method: str = "lscf", **options) -> ModalIdentification:
    """[`identify_lscf`][] or [`identify_half_power`][] by name.

    Parameters
    ----------
    frf : FRF
        The measured FRFs (Hz, response per unit reference).
    method : {"lscf", "half-power"}
        The identification method.
    **options
        Passed to the method (``max_order`` and ``f_window_hz`` only to ``"lscf"``).

    Returns
    -------
    ModalIdentification
        Natural frequencies (Hz), damping ratios and shapes of the identified modes.

    Raises
    ------
    InputError
        An unknown ``method``.
    """
    if method == "lscf":
        return identify_lscf(frf, **options)
    if method == "half-power":
        options.pop("max_order", None)
        options.pop("f_window_hz", None)
        return identify_half_power(frf, **options)
    raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


# --------------------------------------------------------------------------- comparison
def pair_modes(shapes: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each identified shape the reference shape of largest MAC.

    Parameters
    ----------
    shapes : ndarray
        (n_points, n_modes) identified shapes.
    reference : ndarray
        (n_points, n_ref) reference shapes (e.g. a model's) at the same points.

    Returns
    -------
    indices : ndarray
        (n_modes,) int, the column of ``reference`` paired with each identified shape.
    mac : ndarray
        (n_modes,) the modal assurance criterion of each pair, 0 to 1.
    """
    from absorber_opt.analysis.identification import mac

    m = mac(shapes, reference)
    j = np.argmax(m, axis=1)
    return j, m[np.arange(m.shape[0]), j]


def comparison_table(
    results: Sequence[ModalIdentification],
    model_frequencies_hz: Sequence[float] | None = None,
    model_shapes: np.ndarray | None = None,
) -> list[dict]:
    """One row per mode of the first result: frequency, damping and MAC of every method.

    Modes of the other methods (and of the model) are paired with the first's by
    frequency (the nearest) and, where the model's shapes at the same points are given,
    the MAC against the model.

    Parameters
    ----------
    results : sequence of ModalIdentification
        Identifications of the same FRFs; the first one's modes make the rows.
    model_frequencies_hz : sequence of float, optional
        A model's natural frequencies, Hz; the nearest one is listed per row.
    model_shapes : ndarray, optional
        (n_points, n_model_modes) the model's shapes at the identified points; each
        method's shape is given the MAC of its best-matching model shape.

    Returns
    -------
    list of dict
        One row per mode: ``mode`` (from 1), ``<method>_frequency_hz`` (Hz),
        ``<method>_damping_ratio`` and, with ``model_shapes``, ``<method>_mac_model`` for every
        method (``half-power`` written ``half_power``), and ``model_frequency_hz`` (Hz) with
        ``model_frequencies_hz``. Empty for no results.
    """
    if not results:
        return []
    base = results[0]
    rows = []
    for r in range(base.n_modes):
        f0 = base.frequencies_hz[r]
        row: dict = {"mode": r + 1}
        for res in results:
            k = int(np.argmin(np.abs(res.frequencies_hz - f0)))
            key = res.method.replace("-", "_")
            row[f"{key}_frequency_hz"] = float(res.frequencies_hz[k])
            row[f"{key}_damping_ratio"] = float(res.damping_ratios[k])
            if model_shapes is not None and res.shapes is not None:
                _, macs = pair_modes(res.shapes[:, [k]], np.asarray(model_shapes))
                row[f"{key}_mac_model"] = float(macs[0])
        if model_frequencies_hz is not None:
            mf = np.asarray(model_frequencies_hz, dtype=float)
            row["model_frequency_hz"] = float(mf[np.argmin(np.abs(mf - f0))])
        rows.append(row)
    return rows


def table_text(rows: list[dict]) -> str:
    """The comparison table as aligned text.

    Parameters
    ----------
    rows : list of dict
        Rows of [`comparison_table`][], all with the first row's keys.

    Returns
    -------
    str
        A header line and one right-aligned line per row (floats to 5 significant
        digits), or ``"no modes"`` for no rows.
    """
    if not rows:
        return "no modes"
    keys = list(rows[0])
    heads = [
        k.replace("_frequency_hz", " f (Hz)")
        .replace("_damping_ratio", " zeta")
        .replace("_mac_model", " MAC")
        for k in keys
    ]
    cells = [
        [f"{row[k]:.5g}" if isinstance(row[k], float) else str(row[k]) for k in keys]
        for row in rows
    ]
    width = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(heads, width, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(cs, width, strict=True)) for cs in cells]
    return "\n".join(lines)


# --------------------------------------------------------------------------- host
def identified_host(ident: ModalIdentification, mode: int = 0, point: int | None = None):
    """The 1-DOF host of one identified mode at a point (the attachment point).

    Like `absorber_opt.design.reduce_to_host`'s ``"modal"`` method, from measured
    modal parameters instead of an FE model: ``m = 1 / phi_p^2`` (the residue at the
    point, mass-normalised through the driving point), ``k = omega_n^2 m``,
    ``c = 2 zeta omega_n m``. It reproduces that mode's resonance at the point. (A
    multi-mode modal host is the ModalModel's job, not this function's.)

    Parameters
    ----------
    ident : ModalIdentification
        The identified modes.
    mode : int
        Index of the mode (0 for the first).
    point : int, optional
        Index of the point; default the driving point.

    Returns
    -------
    Host
        Mass (kg), stiffness (N/m) and damping (N s/m).

    Raises
    ------
    InputError
        ``mode`` not identified, or the shapes are not mass-normalised.
    SolveError
        The mode's modal mass at the point is not positive.
    """
    from absorber_opt.absorber import Host

    if not 0 <= mode < ident.n_modes:
        raise InputError(f"{ident.source}: mode {mode + 1} not identified ({ident.n_modes})")
    m = ident.modal_mass(mode, point)
    w = TWO_PI * float(ident.frequencies_hz[mode])
    zeta = float(ident.damping_ratios[mode])
    if not (math.isfinite(m) and m > 0):
        raise SolveError(f"{ident.source}: mode {mode + 1}: modal mass {m} is not positive")
    return Host(m, w * w * m, 2 * zeta * w * m)


#: fewest frequency lines across a mode's half-power band (``2 zeta f``) for its damping
#: ratio to be resolved; with fewer, the ratio is set by the line spacing, not the mode
MIN_LINES_PER_BANDWIDTH = 3.0


def identification_warnings(ident: ModalIdentification, frequencies_hz) -> list[str]:
    """Warnings on identified damping the FRF cannot support.

    One line per identified mode whose damping the FRF cannot resolve (a half-power
    bandwidth ``2 zeta f`` narrower than `MIN_LINES_PER_BANDWIDTH` lines) or whose value is
    not physical (outside 0 < zeta < 1), and one for a Rayleigh fit with a negative
    coefficient.

    Parameters
    ----------
    ident : ModalIdentification
        The identified modes.
    frequencies_hz : array_like
        (n_f,) the frequency lines of the FRF they were identified from, Hz; their median
        spacing is the resolution.

    Returns
    -------
    list of str
        The warning lines, each naming the source, the method and the mode; empty if none.
    """
    f = np.asarray(frequencies_hz, float)
    df = float(np.median(np.diff(f))) if f.size > 1 else math.inf
    out = []
    where = f"{ident.source}: {ident.method}"
    for r, (fr, z) in enumerate(zip(ident.frequencies_hz, ident.damping_ratios, strict=True)):
        mode = f"{where}: mode {r + 1} ({fr:.6g} Hz)"
        if not 0.0 < z < 1.0:
            out.append(f"{mode}: damping ratio {z:.4g} is not physical (0 < zeta < 1)")
        elif 2.0 * z * fr < MIN_LINES_PER_BANDWIDTH * df:
            out.append(
                f"{mode}: damping ratio {z:.4g} is resolution-limited: half-power bandwidth "
                f"{2 * z * fr:.4g} Hz against a line spacing of {df:.4g} Hz (fewer than "
                f"{MIN_LINES_PER_BANDWIDTH:g} lines); use longer segments"
            )
    if ident.rayleigh is not None and min(ident.rayleigh) < 0:
        a, b = ident.rayleigh
        out.append(
            f"{where}: Rayleigh fit alpha = {a:.4g} 1/s, beta = {b:.4g} s: a negative "
            "coefficient is negative damping on some modes (not physical)"
        )
    return out
