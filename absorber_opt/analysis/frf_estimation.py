"""FRFs estimated from excitation and response records with pyFRF (H1, H2, coherence).

[`estimate_frf`][] hands a [`Records`][] to pyFRF's
dual-channel spectral analysis: the record is cut into segments of ``segment_s`` seconds
overlapping by ``overlap``, each segment is detrended and windowed (``window``: "hann" by
default, any pyFRF window), and the cross and auto spectra are averaged over the segments
(Welch averaging; linear weighting). Then

- ``H1 = S_fx / S_ff`` (unbiased by noise on the response),
- ``H2 = S_xx / S_xf`` (unbiased by noise on the excitation),
- ``coherence = H1 / H2`` (= ``|S_fx|^2 / (S_ff S_xx)``, 1 for a noise-free linear system).

The FRF is in the measured form: response units per excitation unit, i.e. a receptance
for displacement per force, mobility for velocity, accelerance for acceleration (pyFRF is
told the response is a displacement so that it converts nothing). pyFRF takes integer
sampling rates only; the spectra's ratios do not depend on the rate, so it is given the
rounded rate and the frequency axis is built here from the true one.

The result, [`FRF`][], is also what a measured FRF file reads into
([`absorber_opt.analysis.records.read_uff_frf`][]); it plots itself (magnitude, phase,
coherence) and writes itself back as UFF 58 (function type 4, with coherence as type 6).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from absorber_opt.analysis.records import (
    FORM_UNITS,
    FORMS,
    FREQUENCY_RESPONSE,
    SPEC_CODES,
    Channel,
    Records,
    _dataset,
    frf_form,
    require_lab,
    write_uff_sets,
)
from absorber_opt.errors import InputError

ESTIMATORS = ("H1", "H2")
#: Fewest segments averaged by default (the default segment length follows from it).
DEFAULT_AVERAGES = 16
#: Fewest samples per segment.
MIN_SEGMENT = 16
_EXPONENT = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(frozen=True, eq=False)
class FRF:
    """Frequency response functions of several responses to one reference.

    Attributes
    ----------
    frequencies_hz : ndarray
        (n_f,) frequency lines, Hz.
    values : ndarray
        (n_resp, n_f) complex, response per unit reference (SI units of each).
    responses : tuple of Channel
        (n_resp,) the response channels, the rows of ``values``.
    reference : Channel
        The reference (excitation) channel, usually a force in N.
    form : str
        ``"receptance"`` (m/N), ``"mobility"`` (m/s/N), ``"accelerance"`` (m/s^2/N) or
        ``""`` (other or unknown, the default).
    coherence : ndarray or None
        (n_resp, n_f) ordinary coherence, -, or None (a file without it).
    estimator : str
        ``"H1"`` or ``"H2"`` (which estimate ``values`` is), or ``"measured"`` (the
        default: read from a file).
    h1 : ndarray or None
        (n_resp, n_f) the H1 estimate, units of ``values``, when estimated here; else None.
    h2 : ndarray or None
        (n_resp, n_f) the H2 estimate, units of ``values``, when estimated here; else None.
    window : str
        Window of each averaged segment (``"hann"``, ...); ``""`` read from a file.
    overlap : float
        Fraction of a segment shared with the next, -; 0 read from a file.
    segment_s : float or None
        Length of an averaged segment, s (frequency resolution ``1 / segment_s``); None read
        from a file.
    averages : int
        Number of averaged segments; 0 read from a file.
    source : str
        Where the FRFs come from (the record or FRF file), for messages; ``"<array>"`` by
        default.
    driving : str or None
        Name of the response taken as the driving point (for files without nodes); None
        (the default) finds it by node and direction.
    excitation_psd : ndarray or None
        (n_f,) one-sided PSD of the reference, its unit^2/Hz (N^2/Hz for a force), from an
        estimate or a file that holds it; else None.
    """

    frequencies_hz: np.ndarray
    values: np.ndarray
    responses: tuple[Channel, ...]
    reference: Channel
    form: str = ""
    coherence: np.ndarray | None = None
    estimator: str = "measured"
    h1: np.ndarray | None = None
    h2: np.ndarray | None = None
    window: str = ""
    overlap: float = 0.0
    segment_s: float | None = None
    averages: int = 0
    source: str = "<array>"
    driving: str | None = None
    excitation_psd: np.ndarray | None = None

    @property
    def names(self) -> list[str]:
        return [r.name for r in self.responses]

    def index(self, name: str) -> int:
        """Index of a response channel; an [`InputError`][] naming the file if absent.

        Parameters
        ----------
        name : str
            The response channel's name.

        Returns
        -------
        int
            Its row in ``values`` (and ``coherence``).
        """
        if name not in self.names:
            raise InputError(
                f"{self.source}: response {name!r} missing (responses: {', '.join(self.names)})"
            )
        return self.names.index(name)

    @property
    def driving_point(self) -> int | None:
        """Index of the response at the reference's node and direction (or the one named
        by ``driving``), if measured."""
        if self.driving is not None:
            return self.index(self.driving)
        for i, r in enumerate(self.responses):
            if r.same_point(self.reference):
                return i
        return None

    @property
    def units(self) -> str:
        """Units of the values, ``"m/N"`` for a receptance."""
        ru = self.responses[0].units if self.responses else ""
        return f"({ru})/{self.reference.units}" if ru and self.reference.units else ""

    def receptance(self) -> tuple[np.ndarray, np.ndarray]:
        """``(frequencies_hz, values)`` as receptance (m/N), the 0 Hz line left out.

        Mobility is divided by ``i omega``, accelerance by ``-omega^2`` (``omega = 2 pi f``,
        rad/s).

        Returns
        -------
        frequencies_hz : ndarray
            (n_f,) the frequency lines above 0 Hz, Hz.
        values : ndarray
            (n_resp, n_f) complex receptances, m/N (for SI channels).

        Raises
        ------
        InputError
            The form is unknown (not displacement, velocity or acceleration per force).
        """
        if self.form not in _EXPONENT:
            raise InputError(
                f"{self.source}: the FRF form is unknown (response {self.responses[0].quantity!r}"
                f" per {self.reference.quantity!r}): a receptance needs displacement, velocity"
                " or acceleration per force; give --form receptance|mobility|accelerance"
            )
        keep = self.frequencies_hz > 0
        f = self.frequencies_hz[keep]
        iw = 2j * np.pi * f
        return f, self.values[:, keep] / iw ** _EXPONENT[self.form]

    def as_dict(self) -> dict:
        """Summary (no arrays): channels, form, averaging; the JSON of ``frf-estimate``.

        Returns
        -------
        dict
            ``source``, ``reference`` and ``responses`` (channel dicts), ``form``, ``units``,
            ``estimator``, ``frequency_hz`` (first and last line, Hz), ``resolution_hz`` (median
            spacing, Hz), ``lines``, ``driving_point`` (name or None); for estimates also
            ``window``, ``overlap``, ``segment_s`` (s) and ``averages``; with coherence its
            minimum and median per response (``coherence_min``, ``coherence_median``, 0 Hz line
            left out).
        """
        df = float(np.median(np.diff(self.frequencies_hz)))
        d = {
            "source": self.source,
            "reference": self.reference.as_dict(),
            "responses": [r.as_dict() for r in self.responses],
            "form": self.form,
            "units": self.units,
            "estimator": self.estimator,
            "frequency_hz": [float(self.frequencies_hz[0]), float(self.frequencies_hz[-1])],
            "resolution_hz": df,
            "lines": int(self.frequencies_hz.size),
            "driving_point": None if self.driving_point is None else self.names[self.driving_point],
        }
        if self.estimator in ESTIMATORS:
            d.update(
                window=self.window,
                overlap=self.overlap,
                segment_s=self.segment_s,
                averages=self.averages,
            )
        if self.coherence is not None:
            d["coherence_min"] = [float(np.nanmin(c[1:])) for c in self.coherence]
            d["coherence_median"] = [float(np.nanmedian(c[1:])) for c in self.coherence]
        return d

    # ----------------------------------------------------------------- output
    def plot(self, path: str | os.PathLike, *, title: str | None = None) -> Path:
        """Write magnitude, phase and (if known) coherence against frequency as a PNG.

        Parameters
        ----------
        path : str or os.PathLike
            The PNG file, written completely or not at all.
        title : str, optional
            The figure's title; default the source, estimator, form, reference and averaging.

        Returns
        -------
        Path
            The real path written.
        """
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.figure import Figure

        rows = 3 if self.coherence is not None else 2
        fig = Figure(figsize=(8, 2.4 * rows + 0.6))
        axes = fig.subplots(rows, 1, sharex=True)
        f = self.frequencies_hz
        keep = f > 0
        for i, name in enumerate(self.names):
            h = self.values[i]
            axes[0].semilogy(f[keep], np.abs(h[keep]), lw=1, label=name)
            axes[1].plot(f[keep], np.degrees(np.angle(h[keep])), lw=1)
            if self.coherence is not None:
                axes[2].plot(f[keep], self.coherence[i][keep], lw=1)
        axes[0].set_ylabel(f"|H| {self.units}".strip())
        axes[0].legend(fontsize=8)
        axes[1].set_ylabel("phase, deg")
        axes[1].set_ylim(-180, 180)
        if self.coherence is not None:
            axes[2].set_ylabel("coherence")
            axes[2].set_ylim(0, 1.05)
        axes[-1].set_xlabel("frequency, Hz")
        head = title or (
            f"{Path(self.source).name}: {self.estimator} {self.form}, reference "
            f"{self.reference.name}"
            + (f", {self.window} window, {self.averages} averages" if self.averages else "")
        )
        axes[0].set_title(head, fontsize=9)
        for ax in axes:
            ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        return save_figure(fig, path)

    def write_uff(
        self, path: str | os.PathLike, *, binary: bool = False, double: bool = True
    ) -> Path:
        """Write the FRFs as UFF 58, with the coherence and the excitation's PSD.

        The FRFs are function type 4, the coherence type 6 and the excitation's PSD type 2
        (auto spectrum at the reference, unit^2/Hz), each where known; written completely
        or not at all.

        Parameters
        ----------
        path : str or os.PathLike
            The UFF file.
        binary : bool
            Write binary UFF 58b (always double precision) instead of ASCII.
        double : bool
            ASCII in double precision; ``double=False``: single precision (6 significant
            digits, smaller).

        Returns
        -------
        Path
            The real path written.

        Raises
        ------
        InputError
            The frequency axis is not uniform (UFF 58 stores a start and a step).
        """
        f = self.frequencies_hz
        df = float(np.median(np.diff(f)))
        if np.max(np.abs(np.diff(f) - df)) > 1e-6 * df:
            raise InputError(f"{path}: UFF output needs a uniform frequency axis")
        ref = self.reference
        common = {
            "abscissa_spec_data_type": 18,
            "abscissa_axis_lab": "frequency",
            "abscissa_axis_units_lab": "Hz",
            "ref_ent_name": ref.name[:10] or "NONE",
            "ref_node": int(ref.node or 0),
            "ref_dir": int(ref.direction or 0),
            "id3": f"{self.estimator} {self.window} {self.averages} averages".strip(),
        }
        sets = []
        for i, ch in enumerate(self.responses):
            d = _dataset(
                ch,
                float(f[0]),
                df,
                np.asarray(self.values[i], complex),
                FREQUENCY_RESPONSE,
                **common,
            )
            d.update(
                orddenom_spec_data_type=SPEC_CODES.get(ref.quantity, 0),
                orddenom_axis_lab=(ref.quantity or "NONE")[:20],
                orddenom_axis_units_lab=(ref.units or "NONE")[:20],
            )
            sets.append(d)
        if self.coherence is not None:
            for i, ch in enumerate(self.responses):
                d = _dataset(ch, float(f[0]), df, np.asarray(self.coherence[i], float), 6, **common)
                d.update(
                    ordinate_spec_data_type=1,
                    ordinate_axis_lab="coherence",
                    ordinate_axis_units_lab="-",
                )
                sets.append(d)
        if self.excitation_psd is not None:
            d = _dataset(ref, float(f[0]), df, np.asarray(self.excitation_psd, float), 2, **common)
            d.update(
                rsp_ent_name=ref.name[:10] or "NONE",
                rsp_node=int(ref.node or 0),
                rsp_dir=int(ref.direction or 0),
                ordinate_axis_lab="auto spectrum",
                ordinate_axis_units_lab=f"{ref.units}^2/Hz"[:20],
            )
            sets.append(d)
        return write_uff_sets(path, sets, binary=binary, double=double)


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG (120 dpi) completely or not at all.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        The PNG file; written through a temporary file and a rename.

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        The file cannot be written, or ``path`` is not a regular file.
    """
    from absorber_opt.io.files import write_png

    try:
        return write_png(fig, path)
    except OSError as exc:
        raise InputError(f"{path}: cannot write: {exc.strerror}") from None


def _form(reference: Channel, responses: Sequence[Channel], form: str | None, src: str) -> str:
    if form is not None:
        if form not in FORMS.values():
            raise InputError(f"{src}: form must be one of {', '.join(FORMS.values())}")
        return form
    return frf_form(reference, responses)


def _with_form(chans: Sequence[Channel], ref: Channel, form: str) -> tuple[list, Channel]:
    """Channels of no quantity (a CSV's) given the quantity and SI units a form implies, so
    that the FRFs written carry their form."""
    if form not in FORM_UNITS:
        return list(chans), ref
    q = {v: k for k, v in FORMS.items()}[form]
    chans = [c if c.quantity else replace(c, quantity=q, units=FORM_UNITS[form]) for c in chans]
    return chans, ref if ref.quantity else replace(ref, quantity="force", units="N")


def _segment_samples(n: int, fs: float, segment_s: float | None, src: str) -> int:
    """Samples per segment of a record of ``n`` samples at ``fs`` Hz.

    Parameters
    ----------
    n
        samples in the record
    fs
        sampling rate, Hz
    segment_s
        segment length, s; None for the record over `DEFAULT_AVERAGES`/2
    src
        the records' source, for messages

    Returns
    -------
    int
        samples per segment, `MIN_SEGMENT` to ``n``
    """
    if segment_s is None:
        nperseg = max(MIN_SEGMENT, int(2 * n / (DEFAULT_AVERAGES + 1)))
    else:
        if not (math.isfinite(segment_s) and segment_s > 0):
            raise InputError(f"segment length must be > 0 s, got {segment_s!r}")
        nperseg = int(round(segment_s * fs))
    if not MIN_SEGMENT <= nperseg <= n:
        raise InputError(
            f"{src}: segment of {nperseg} samples must hold {MIN_SEGMENT} to {n} samples "
            f"(the record: {n / fs:g} s at {fs:g} Hz)"
        )
    return nperseg


def _pyfrf_estimate(
    pyFRF: Any,
    exc: np.ndarray,
    resp: np.ndarray,
    fs: float,
    window: str,
    nperseg: int,
    noverlap: int,
    estimator: str,
    src: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Excitation PSD, H1, H2 and coherence from pyFRF.

    Parameters
    ----------
    pyFRF
        the imported pyFRF module
    exc, resp
        excitation (1, 1, n) and responses (1, m, n), their SI units
    fs
        sampling rate, Hz
    window, nperseg, noverlap, estimator
        pyFRF's options (segment and overlap in samples)
    src
        the records' source, for messages

    Returns
    -------
    tuple
        excitation PSD (unit^2/Hz), H1 (m, nf), H2 (m, nf), coherence (m, nf)
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est = pyFRF.FRF(
                sampling_freq=max(int(round(fs)), 1),
                exc=exc,
                resp=resp,
                exc_type="f",
                resp_type="d",
                window=window,
                nperseg=nperseg,
                noverlap=noverlap,
                fft_len=nperseg,
                frf_estimator=estimator,
            )
            # pyFRF's densities are scaled with the rate it was given
            psd = np.real(est.S_FF[0, 0]) * max(int(round(fs)), 1) / fs
            h1 = est.get_H1()[:, 0, :]
            h2 = est.get_H2()[:, 0, :]
            coh = np.real(est.get_coherence())
    except Exception as exc_:  # pyFRF raises bare Exceptions for bad options
        raise InputError(f"{src}: pyFRF: {exc_}") from None
    return psd, h1, h2, coh


def _response_channels(
    records: Records,
    reference: str,
    responses: Sequence[str] | None,
    estimator: str,
    overlap: float,
) -> tuple[list[str], list]:
    """The response channels' names and channels, with the options checked.

    Parameters
    ----------
    records, reference, responses, estimator, overlap
        as in ``estimate_frf``

    Returns
    -------
    tuple
        the response names and their channels
    """
    src = records.source
    names = list(responses) if responses else [c for c in records.columns if c != reference]
    if not names:
        raise InputError(f"{src}: no response channels besides the reference {reference!r}")
    if reference in names:
        raise InputError(f"{src}: channel {reference!r} is both reference and response")
    chans = [records.channel(n) for n in names]
    if estimator not in ESTIMATORS:
        raise InputError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    if not 0 <= overlap < 1:
        raise InputError(f"overlap must be in [0, 1), got {overlap:g}")
    return names, chans


def _check_live(records: Records, names: list[str], src: str) -> None:
    """Raise InputError for a dead or clipped channel among ``names``.

    Parameters
    ----------
    records
        the measured time histories
    names
        the channels used, reference first
    src
        the records' source, for messages
    """
    from absorber_opt.io.timeseries import check_channel

    for c in names:  # a dead or clipped channel gives a wrong FRF, not an error
        check_channel(records.column(c), f"{src}: channel {c!r}", "for an FRF")


def estimate_frf(
    records: Records,
    reference: str,
    responses: Sequence[str] | None = None,
    *,
    estimator: str = "H1",
    window: str = "hann",
    segment_s: float | None = None,
    overlap: float = 0.5,
    form: str | None = None,
) -> FRF:
    """H1 and H2 FRFs and coherence of ``responses`` to ``reference`` with pyFRF.

    Parameters
    ----------
    records
        measured time histories ([`absorber_opt.analysis.records.read_records`][])
    reference
        the excitation channel (usually a force, N)
    responses
        response channels; default every other channel
    estimator
        "H1" (default) or "H2": which one is `FRF.values`
    window
        pyFRF window of each segment: "hann" (default, random excitation), "none"
        (periodic excitation whose period is the segment), "hamming", "blackman", ...
    segment_s
        segment length, s; default the record over `DEFAULT_AVERAGES`/2 so
        that 50 % overlap gives about that many averages. Resolution = 1 / segment_s (Hz).
    overlap
        fraction of a segment shared with the next, 0 <= overlap < 1
    form
        "receptance", "mobility" or "accelerance"; default from the channels' quantities
        or units (displacement, velocity, acceleration per force; m, m/s, m/s^2 per N),
        else unknown (""). Given for channels of no quantity (a CSV's), it sets their
        quantity and SI units, so that the FRFs written say their form.

    Returns
    -------
    [`FRF`][]
    """
    pyFRF = require_lab("pyFRF")
    src = records.source
    ref = records.channel(reference)
    names, chans = _response_channels(records, reference, responses, estimator, overlap)
    fs = records.sampling_rate_hz
    n = len(records.series.time_s)
    nperseg = _segment_samples(n, fs, segment_s, src)
    _check_live(records, [reference, *names], src)
    noverlap = int(round(overlap * nperseg))
    exc = records.column(reference)[None, None, :]
    resp = np.vstack([records.column(c) for c in names])[None, :, :]
    psd, h1, h2, coh = _pyfrf_estimate(
        pyFRF, exc, resp, fs, window, nperseg, noverlap, estimator, src
    )
    f = np.fft.rfftfreq(nperseg, 1.0 / fs)
    step = nperseg - noverlap
    averages = 1 + (n - nperseg) // step
    form = _form(ref, chans, form, src)
    chans, ref = _with_form(chans, ref, form)
    return FRF(
        frequencies_hz=f,
        values=h1 if estimator == "H1" else h2,
        responses=tuple(chans),
        reference=ref,
        form=form,
        coherence=coh,
        estimator=estimator,
        h1=h1,
        h2=h2,
        window=window,
        overlap=noverlap / nperseg,
        segment_s=nperseg / fs,
        averages=int(averages),
        source=src,
        excitation_psd=psd,
    )


#: median coherence below which an FRF channel is warned about: most of its response is
#: not linearly explained by the reference (noise, another input, a wrong channel)
LOW_COHERENCE = 0.5


def coherence_warnings(frf: FRF) -> list[str]:
    """One line per response whose median coherence is below `LOW_COHERENCE`.

    Parameters
    ----------
    frf : FRF
        Estimated or measured FRFs; without coherence there is nothing to warn about.

    Returns
    -------
    list of str
        The warning lines, each naming the source, the channel and the reference; empty
        if none.
    """
    if frf.coherence is None:
        return []
    out = []
    for name, coh in zip(frf.names, np.atleast_2d(frf.coherence), strict=True):
        med = float(np.median(coh))
        if med < LOW_COHERENCE:
            out.append(
                f"{frf.source}: channel {name!r}: coherence median {med:.3f} < "
                f"{LOW_COHERENCE:g} to {frf.reference.name!r}: the FRF is mostly noise or "
                "the wrong reference"
            )
    return out
