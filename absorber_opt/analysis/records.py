"""Measured records: time histories and FRFs from UFF 58 files (pyuff) and CSV files.

A test lab's data arrive as universal files, dataset 58 ("function at nodal DOF"): one
dataset per channel, each with its function type (1 time response, 4 frequency response
function), node and direction, abscissa spacing and axis labels. This module reads them
through pyuff (ASCII and binary alike) into

- [`Records`][]: uniformly sampled time histories, a `
  TimeSeries` plus a [`Channel`][] per signal (name, quantity, units, node, direction);
- [`FRF`][absorber_opt.analysis.frf_estimation.FRF]: measured FRFs of one reference.

CSV records are read by [`absorber_opt.io.timeseries.read_csv`][] (no node, direction or
units in a CSV: the channels carry only their names).

Everything a file can get wrong is an [`InputError`][] of one line
naming the file and the channel: not a UFF file, no dataset 58, a dataset of another
function type, a non-finite value, a non-uniform or non-increasing abscissa, channels of
different lengths or sampling rates, too few samples.

Units: values are returned in SI. A dataset 164 (units) in the file gives the factors
"universal file units -> SI" (divide by them); without one the file is taken as SI, the
usual case. Channel names are the dataset's response entity name (10 characters in the
format; when it is the truncation of ID line 1, ID line 1 is the full name, which is how
[`write_uff_records`][] stores longer names), else node and direction (``"12+z"``).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from absorber_opt.errors import InputError
from absorber_opt.io.timeseries import (
    MIN_SAMPLES,
    TIME_JITTER,
    TimeSeries,
    read_csv,
    worst_step,
)

LAB_EXTRA = "lab"
#: UFF 58 function types read here.
TIME_RESPONSE, FREQUENCY_RESPONSE = 1, 4
FUNCTION_TYPES = {
    0: "general", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
    4: "frequency response function", 5: "transmissibility", 6: "coherence",
    9: "power spectral density", 12: "spectrum", 22: "eigenvalue", 23: "eigenvector",
}  # fmt: skip
#: UFF specific data types -> quantity name, and the SI unit and (length, force) exponents
#: of that quantity (time is SI in every UFF unit system).
QUANTITY_CODES = {
    8: ("displacement", "m", 1, 0),
    9: ("force", "N", 0, 1),
    11: ("velocity", "m/s", 1, 0),
    12: ("acceleration", "m/s^2", 1, 0),
    13: ("force", "N", 0, 1),
    15: ("pressure", "Pa", -2, 1),
    2: ("stress", "Pa", -2, 1),
    3: ("strain", "-", 0, 0),
}
SPEC_CODES = {"displacement": 8, "velocity": 11, "acceleration": 12, "force": 13,
              "pressure": 15, "strain": 3}  # fmt: skip
DIRECTIONS = {0: "", 1: "+x", 2: "+y", 3: "+z", 4: "+rx", 5: "+ry", 6: "+rz",
              -1: "-x", -2: "-y", -3: "-z", -4: "-rx", -5: "-ry", -6: "-rz"}  # fmt: skip
#: FRF form from the response quantity (the reference being a force).
FORMS = {"displacement": "receptance", "velocity": "mobility", "acceleration": "accelerance"}
#: SI units of each form's response quantity (over a force in N).
FORM_UNITS = {"receptance": "m", "mobility": "m/s", "accelerance": "m/s^2"}
#: Fewest frequency lines accepted in a measured FRF.
MIN_LINES = 3
NAME_FIELD = 10  # characters of the entity-name fields of record 6


@dataclass(frozen=True)
class Channel:
    """One measured channel: its name and what the file says about it.

    Attributes
    ----------
    name : str
        The channel's name (CSV column or UFF entity name).
    quantity : str
        ``"displacement"``, ``"velocity"``, ``"acceleration"``, ``"force"``, ... or ``""``
        (unknown, the default).
    units : str
        SI unit of the values (``"m/s^2"``), or the file's label for other quantities;
        ``""`` (the default) if unknown.
    node : int or None
        UFF node number (0: none); None from a CSV.
    direction : int or None
        UFF direction code: 0 scalar, 1 to 3 the +x to +z translations, 4 to 6 the
        rotations, negative for the minus sense; None from a CSV.
    """

    name: str
    quantity: str = ""
    units: str = ""
    node: int | None = None
    direction: int | None = None

    @property
    def location(self) -> str:
        """``"12+z"`` (node and direction), or ``""`` without a node."""
        if self.node is None:
            return ""
        return f"{self.node}{DIRECTIONS.get(self.direction or 0, f'dir{self.direction}')}"

    def same_point(self, other: Channel) -> bool:
        """Whether two channels are at the same point: a driving point.

        Same node and direction, both known (node 0: none, as a UFF file written from a CSV
        says).

        Parameters
        ----------
        other : Channel
            The other channel (e.g. the FRF's reference).

        Returns
        -------
        bool
            True if this channel has a node (not 0) and shares node and direction with ``other``.
        """
        return bool(self.node) and (self.node, self.direction) == (
            other.node,
            other.direction,
        )

    def as_dict(self) -> dict:
        """The channel as JSON-ready data.

        Returns
        -------
        dict
            ``name``, ``quantity``, ``units``, ``node`` and ``direction`` (None where unknown).
        """
        return {
            "name": self.name,
            "quantity": self.quantity,
            "units": self.units,
            "node": self.node,
            "direction": self.direction,
        }


@dataclass(frozen=True, eq=False)
class Records:
    """Measured time histories: a [`TimeSeries`][] and one [`Channel`][] per signal.

    Attributes
    ----------
    series : TimeSeries
        The signals (SI units) on one time axis (s), and their source.
    channels : dict of str to Channel
        Each column's name -> its description (quantity, units, node, direction).
    """

    series: TimeSeries
    channels: dict[str, Channel]

    @property
    def source(self) -> str:
        return self.series.source

    @property
    def sampling_rate_hz(self) -> float:
        return self.series.sampling_rate_hz

    @property
    def columns(self) -> list[str]:
        return self.series.columns

    def column(self, name: str) -> np.ndarray:
        """One signal (SI); an [`InputError`][] naming the file if it is absent.

        Parameters
        ----------
        name : str
            The channel's name.

        Returns
        -------
        ndarray
            (n_samples,) the channel's values in SI units (those of its ``units``).
        """
        self.channel(name)
        return self.series.column(name)

    def channel(self, name: str) -> Channel:
        """One channel's description; an [`InputError`][] naming the file if absent.

        Parameters
        ----------
        name : str
            The channel's name.

        Returns
        -------
        Channel
            Its quantity, units, node and direction as the file gave them.
        """
        if name not in self.channels:
            raise InputError(
                f"{self.source}: channel {name!r} missing (channels: {', '.join(self.columns)})"
            )
        return self.channels[name]


# --------------------------------------------------------------------------- pyuff access
def require_lab(package: str = "pyuff"):
    """Import an optional dependency of the ``lab`` extra, or one line saying what to do.

    Parameters
    ----------
    package : str
        The module to import (``"pyuff"``, ``"pyFRF"``, ``"sdypy.EMA"``, ...).

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    InputError
        The package is not installed; the message names the extra to install.
    """
    import importlib

    try:
        return importlib.import_module(package)
    except ImportError:
        raise InputError(
            f"{package} is not installed: install the lab extra, "
            f"pip install 'absorber_opt[{LAB_EXTRA}]'"
        ) from None


def is_uff(path: str | os.PathLike) -> bool:
    """Whether a file looks like a universal file (its first non-blank line is ``-1``).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
        True for a UFF file; False otherwise, and for a file that cannot be read.
    """
    try:
        with open(path, "rb") as fh:
            for raw in fh:
                line = raw.strip()
                if line:
                    return line == b"-1"
    except OSError:
        return False
    return False


#: the ``id2`` line of every dataset absorber_opt writes (how a later run knows its own)
WRITTEN_BY = "written by absorber_opt"


#: the function types of what absorber_opt computes into a UFF: FRFs (4), coherences (6)
#: and auto spectra (2); time records (1), even its own, are measured data
COMPUTED_TYPES = (2, 4, 6)


def uff_is_ours(path: Path) -> bool:
    """True if pyuff reads ``path`` as a universal file of FRFs absorber_opt computed: every
    dataset 58 says in its ``id2`` that absorber_opt wrote it and is of a computed type
    (``COMPUTED_TYPES``). A file of the user's, and time records (measured data, even
    those absorber_opt wrote), are never replaced.

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    bool
        Whether every dataset 58 carries ``WRITTEN_BY`` and a computed function type;
        False for anything else.
    """
    if not is_uff(path):
        return False
    try:
        sets, _, _ = _read_uff(Path(path))
    except InputError:
        return False
    return bool(sets) and all(
        str(d.get("id2", "")).strip() == WRITTEN_BY and int(d.get("func_type", 0)) in COMPUTED_TYPES
        for d in sets
    )


def _read_uff(path: Path) -> tuple[list[dict], float, float]:
    """All datasets 58 of a file, and the length and force factors "file units -> SI"."""
    src = str(path)
    if not path.is_file():
        raise InputError(f"{src}: file not found")
    pyuff = require_lab("pyuff")
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pyuff prints warnings
            uff = pyuff.UFF(src)
            types = [int(t) for t in uff.get_set_types()]
    except Exception as exc:  # pyuff raises bare Exceptions
        raise InputError(f"{src}: not a universal file readable by pyuff: {exc}") from None
    from absorber_opt.io.uff import check_complete

    check_complete(path, uff)  # a file cut inside its last record is not a shorter record
    if not types:
        raise InputError(f"{src}: no datasets found (not a universal file?)")
    if 58 not in types:
        kinds = ", ".join(str(t) for t in dict.fromkeys(types))
        raise InputError(
            f"{src}: wrong dataset type: the file holds {kinds}; records need dataset 58 "
            "(function at nodal DOF)"
        )
    length = force = 1.0
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            if 164 in types:
                units = uff.read_sets(types.index(164))
                length, force = float(units["length"]), float(units["force"])
            idx = [i for i, t in enumerate(types) if t == 58]
            sets = uff.read_sets(idx)
    except Exception as exc:
        raise InputError(f"{src}: pyuff cannot read a dataset 58: {exc}") from None
    if isinstance(sets, dict):
        sets = [sets]
    if not (length > 0 and force > 0 and math.isfinite(length * force)):
        raise InputError(f"{src}: dataset 164: unit factors must be > 0, got {length}, {force}")
    return sets, length, force


def _label(text) -> str:
    s = str(text or "").strip()
    return "" if s.upper() == "NONE" else s


def _axis(d: dict, prefix: str) -> tuple[str, str, int, int, int]:
    """Quantity, units label, spec code and the (length, force) exponents of an axis."""
    code = int(d.get(f"{prefix}_spec_data_type", 0) or 0)
    label = _label(d.get(f"{prefix}_axis_units_lab"))
    if code in QUANTITY_CODES:
        q, si, le, fe = QUANTITY_CODES[code]
        return q, si, code, le, fe
    le = int(d.get(f"{prefix}_len_unit_exp", 0) or 0)
    fe = int(d.get(f"{prefix}_force_unit_exp", 0) or 0)
    q = _label(d.get(f"{prefix}_axis_lab")).lower()
    return q, label, code, le, fe


def _names(sets: list[dict], entity: str, node: str, direction: str) -> list[str]:
    """Channel names: entity names (or ID line 1 when they are its truncation), unique."""
    names = []
    for d in sets:
        ent = _label(d.get(entity))
        full = _label(d.get("id1")) if entity == "rsp_ent_name" else ""
        if ent and len(ent) == NAME_FIELD and full.startswith(ent):
            ent = full
        names.append(ent)
    if all(names) and len(set(names)) == len(names):
        return names
    locs = [f"{int(d.get(node, 0))}{DIRECTIONS.get(int(d.get(direction, 0)), '')}" for d in sets]
    if len(set(locs)) == len(locs):
        return locs
    return [f"ch{i + 1}" for i in range(len(sets))]


def _check_function_type(src: str, sets: list[dict], names: list[str], want: int) -> None:
    for d, name in zip(sets, names, strict=True):
        ft = int(d.get("func_type", 0))
        if ft != want:
            raise InputError(
                f"{src}: channel {name!r}: wrong dataset type: dataset 58 of function type "
                f"{ft} ({FUNCTION_TYPES.get(ft, 'other')}); expected {want} "
                f"({FUNCTION_TYPES[want]})"
            )


def _abscissa(src: str, d: dict, name: str, what: str) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(d.get("x", []), dtype=float).ravel()
    y = np.asarray(d.get("data", []))
    y = y.ravel() if y.ndim else y.reshape(1)
    need = MIN_SAMPLES if what == "time" else MIN_LINES
    if y.size < need:
        unit = "samples" if what == "time" else "frequency lines"
        raise InputError(f"{src}: channel {name!r}: only {y.size} {unit}; at least {need} needed")
    if x.size != y.size:
        raise InputError(f"{src}: channel {name!r}: {x.size} abscissa values for {y.size} data")
    stated = d.get("num_pts")
    if stated is not None and int(stated) != y.size:
        raise InputError(
            f"{src}: channel {name!r}: num_pts {int(stated)} (record 7) disagrees with the "
            f"{y.size} values the dataset holds: truncated or corrupt"
        )
    for arr, kind in ((x, what), (y, "value")):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            j = int(bad[0])
            raise InputError(
                f"{src}: channel {name!r}: {kind} {j + 1} is not finite ({arr[j]}) "
                f"({bad.size} non-finite in all)"
            )
    dx = np.diff(x)
    if np.any(dx <= 0):
        j = int(np.flatnonzero(dx <= 0)[0])
        raise InputError(
            f"{src}: channel {name!r}: {what} not increasing at sample {j + 2} "
            f"({x[j]:g} then {x[j + 1]:g})"
        )
    return x, y


def _check_uniform(src: str, x: np.ndarray, name: str, what: str) -> float:
    dx = np.diff(x)
    j, step = worst_step(dx)
    if abs(dx[j] - step) > TIME_JITTER * step:
        raise InputError(
            f"{src}: channel {name!r}: {what} not uniformly sampled at sample {j + 2} "
            f"(step {dx[j]:g}, median step {step:g})"
        )
    return (len(x) - 1) / float(x[-1] - x[0])


def _channel(d: dict, name: str, prefix: str, length: float, force: float, role: str):
    """Channel and SI factor of the ordinate (numerator) or denominator of a dataset."""
    q, units, _, le, fe = _axis(d, prefix)
    factor = length**le * force**fe
    node = int(d.get(f"{role}_node", 0) or 0)
    direction = int(d.get(f"{role}_dir", 0) or 0)
    if factor != 1.0 and q not in {v[0] for v in QUANTITY_CODES.values()}:
        units = f"SI ({units or 'unitless'} converted)"
    return Channel(name, q, units, node, direction), factor


def _unit(text: str) -> str:
    """A units label without blanks, brackets or case; ``**`` and ``s2`` as ``^``: "m/s^2"."""
    u = text.strip().strip("[]()").replace(" ", "").replace("**", "^").lower()
    return u.replace("s2", "s^2").replace("sec", "s")


def frf_form(reference: Channel, responses: Sequence[Channel]) -> str:
    """The form of FRFs of ``responses`` per ``reference``, or ``""`` if the channels do not say.

    From the quantities (displacement, velocity, acceleration per force), else from the
    units (m, m/s, m/s^2 per N); a reference of no quantity and no units is taken as the
    force. Responses of different forms give ``""``.

    Parameters
    ----------
    reference : Channel
        The excitation channel (a force, N).
    responses : sequence of Channel
        The response channels.

    Returns
    -------
    str
        ``"receptance"``, ``"mobility"``, ``"accelerance"`` or ``""``.
    """
    ref_unit = _unit(reference.units)
    if not (reference.quantity == "force" or ref_unit == "n" or not reference.quantity + ref_unit):
        return ""
    by_unit = {u: form for form, u in FORM_UNITS.items()}
    forms = {FORMS.get(r.quantity) or by_unit.get(_unit(r.units), "") for r in responses}
    return forms.pop() if len(forms) == 1 else ""


# --------------------------------------------------------------------------- time records
def read_uff_records(
    path: str | os.PathLike,
    columns: Sequence[str] | None = None,
    *,
    sampling_rate_hz: float | None = None,
) -> Records:
    """Time histories from a UFF file: every dataset 58 of function type 1 (ASCII or binary).

    Parameters
    ----------
    path : str or os.PathLike
        The universal file.
    columns : sequence of str, optional
        Channel names needed (others are ignored); None keeps all.
    sampling_rate_hz : float, optional
        If given, the file's rate must agree with it, Hz.

    Returns
    -------
    Records
        The channels' values in SI units on their one uniform time axis (s), with each
        channel's quantity, units, node and direction.

    Raises
    ------
    InputError
        One line naming the file (and channel): see the module docstring.
    """
    p = Path(path)
    src = str(p)
    sets, length, force = _read_uff(p)
    names = _names(sets, "rsp_ent_name", "rsp_node", "rsp_dir")
    _check_function_type(src, sets, names, TIME_RESPONSE)
    if columns is not None:
        for c in columns:
            if c not in names:
                raise InputError(f"{src}: channel {c!r} missing (channels: {', '.join(names)})")
    keep = list(columns) if columns is not None else names
    signals, channels = {}, {}
    t0 = fs0 = n0 = None
    for d, name in zip(sets, names, strict=True):
        x, y = _abscissa(src, d, name, "time")
        if np.iscomplexobj(y):
            raise InputError(f"{src}: channel {name!r}: complex values in a time response")
        fs = _check_uniform(src, x, name, "time")
        if n0 is None:
            t0, fs0, n0, first = x, fs, x.size, name
        elif x.size != n0:
            raise InputError(
                f"{src}: channel {name!r} has {x.size} samples, channel {first!r} has {n0}: "
                "channels of one record must have equal lengths"
            )
        elif abs(fs - fs0) > TIME_JITTER * fs0 or abs(x[0] - t0[0]) > 0.5 / fs0:
            raise InputError(
                f"{src}: channel {name!r}: sampled at {fs:g} Hz from {x[0]:g} s, channel "
                f"{first!r} at {fs0:g} Hz from {t0[0]:g} s: channels must share one time axis"
            )
        if name in keep:
            ch, factor = _channel(d, name, "ordinate", length, force, "rsp")
            signals[name] = np.asarray(y, dtype=float) / factor
            channels[name] = ch
    if sampling_rate_hz is not None and abs(fs0 - sampling_rate_hz) > TIME_JITTER * fs0:
        raise InputError(
            f"{src}: sampling rate {fs0:g} Hz from the file disagrees with the "
            f"{sampling_rate_hz:g} Hz given"
        )
    series = TimeSeries(t0, float(fs0), {c: signals[c] for c in keep}, src)
    return Records(series, {c: channels[c] for c in keep})


def read_records(
    path: str | os.PathLike,
    columns: Sequence[str] | None = None,
    *,
    sampling_rate_hz: float | None = None,
) -> Records:
    """Time histories from a UFF or a CSV file, told apart by content, not by suffix.

    A UFF file is read by [`read_uff_records`][], a CSV file by
    [`absorber_opt.io.timeseries.read_csv`][] (its channels carry only their names).

    Parameters
    ----------
    path : str or os.PathLike
        The UFF or CSV file.
    columns : sequence of str, optional
        Channel names needed (others are ignored); None keeps all.
    sampling_rate_hz : float, optional
        The sampling rate, Hz: checked against a UFF file's or a CSV's time column, or the
        rate of a CSV without one.

    Returns
    -------
    Records
        The time histories (SI) and one channel description per signal.

    Raises
    ------
    InputError
        One line naming the file (and channel).
    """
    if is_uff(path):
        return read_uff_records(path, columns, sampling_rate_hz=sampling_rate_hz)
    series = read_csv(path, columns, sampling_rate_hz=sampling_rate_hz)
    return Records(series, {c: Channel(c) for c in series.columns})


def uff_function_types(path: str | os.PathLike) -> list[int]:
    """Function types of the datasets 58 of a UFF file (1 time response, 4 FRF, ...).

    Parameters
    ----------
    path : str or os.PathLike
        The universal file.

    Returns
    -------
    list of int
        One function type per dataset 58, in file order (see `FUNCTION_TYPES`).

    Raises
    ------
    InputError
        The file is missing, unreadable, or holds no dataset 58.
    """
    sets, _, _ = _read_uff(Path(path))
    return [int(d.get("func_type", 0)) for d in sets]


def holds_frfs(path: str | os.PathLike) -> bool:
    """Whether a file is a UFF file of FRFs (dataset 58, function type 4).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
        True if it is a UFF file with at least one FRF dataset.

    Raises
    ------
    InputError
        A UFF file that cannot be read or holds no dataset 58.
    """
    return is_uff(path) and FREQUENCY_RESPONSE in uff_function_types(path)


# --------------------------------------------------------------------------- FRFs
def read_uff_frf(path: str | os.PathLike):
    """Measured FRFs from a UFF file: every dataset 58 of function type 4, one reference.

    The form (receptance, mobility, accelerance) follows the response quantity (or units)
    over an excitation force ([`frf_form`][]). Datasets of function type 6 of the same
    responses are the coherence, one of type 2 (auto spectrum) at the reference the PSD.

    Parameters
    ----------
    path : str or os.PathLike
        The universal file.

    Returns
    -------
    FRF
        An [`FRF`][absorber_opt.analysis.frf_estimation.FRF]: frequencies (Hz), complex values
        ``(n_resp, n_f)`` (SI), channels, form, and coherence and PSD where the file has them.

    Raises
    ------
    InputError
        No FRF, FRFs on different frequency axes or references, or a fault the module lists.
    """
    from absorber_opt.analysis.frf_estimation import FRF

    p = Path(path)
    src = str(p)
    sets, length, force = _read_uff(p)
    coh_sets = [d for d in sets if int(d.get("func_type", 0)) == 6]
    psd_sets = [d for d in sets if int(d.get("func_type", 0)) == 2]
    sets = [d for d in sets if int(d.get("func_type", 0)) not in (2, 6)]
    if not sets:
        raise InputError(f"{src}: wrong dataset type: only coherence datasets, no FRF")
    names = _names(sets, "rsp_ent_name", "rsp_node", "rsp_dir")
    _check_function_type(src, sets, names, FREQUENCY_RESPONSE)
    f0, values, responses, reference = None, [], [], None
    for d, name in zip(sets, names, strict=True):
        f, h = _abscissa(src, d, name, "frequency")
        if f0 is None:
            f0, first = f, name
        elif f.size != f0.size or not np.allclose(f, f0, rtol=1e-6, atol=0):
            raise InputError(
                f"{src}: channel {name!r}: {f.size} frequency lines from {f[0]:g} Hz, channel "
                f"{first!r} {f0.size} from {f0[0]:g} Hz: FRFs must share one frequency axis"
            )
        resp, num = _channel(d, name, "ordinate", length, force, "rsp")
        ref_name = _label(d.get("ref_ent_name")) or "reference"
        ref, den = _channel(d, ref_name, "orddenom", length, force, "ref")
        if reference is None:
            reference = ref
        elif (ref.node, ref.direction) != (reference.node, reference.direction):
            raise InputError(
                f"{src}: channel {name!r}: reference {ref.location or ref.name}, channel "
                f"{first!r} has {reference.location or reference.name}: one reference only"
            )
        values.append(np.asarray(h, dtype=complex) / (num / den))
        responses.append(resp)
    form = frf_form(reference, responses)
    coherence = None
    if coh_sets:
        by_loc = {(int(d["rsp_node"]), int(d["rsp_dir"])): d for d in coh_sets}
        rows = [by_loc.get((r.node, r.direction)) for r in responses]
        if all(r is not None and np.size(r["data"]) == f0.size for r in rows):
            coherence = np.vstack([np.real(np.asarray(r["data"])) for r in rows])
    psd = None
    for d in psd_sets:  # the excitation's auto spectrum, as frf_estimation writes it
        loc = (int(d.get("rsp_node", 0)), int(d.get("rsp_dir", 0)))
        if loc == (reference.node, reference.direction) and np.size(d["data"]) == f0.size:
            psd = np.real(np.asarray(d["data"], dtype=complex)) / den**2
    return FRF(
        frequencies_hz=f0,
        values=np.vstack(values),
        responses=tuple(responses),
        reference=reference,
        form=form,
        coherence=coherence,
        estimator="measured",
        source=src,
        excitation_psd=psd,
    )


# --------------------------------------------------------------------------- writing
def _dataset(
    channel: Channel, x0: float, dx: float, data: np.ndarray, func_type: int, **extra
) -> dict:
    name = channel.name
    code = SPEC_CODES.get(channel.quantity, 1 if channel.quantity else 0)
    d = {
        "type": 58,
        "func_type": func_type,
        "id1": name[:80],
        "id2": WRITTEN_BY,
        "rsp_ent_name": name[:NAME_FIELD],
        "rsp_node": int(channel.node or 0),
        "rsp_dir": int(channel.direction or 0),
        "ref_ent_name": "NONE",
        "ref_node": 0,
        "ref_dir": 0,
        "abscissa_spacing": 1,
        "abscissa_min": float(x0),
        "abscissa_inc": float(dx),
        "ordinate_spec_data_type": code,
        "ordinate_axis_lab": (channel.quantity or "NONE")[:20],
        "ordinate_axis_units_lab": (channel.units or "NONE")[:20],
        "orddenom_spec_data_type": 0,
        "data": data,
        "x": x0 + dx * np.arange(len(data)),
    }
    d.update(extra)
    return d


def write_uff_sets(
    path: str | os.PathLike, sets: list[dict], *, binary: bool = False, double: bool = True
) -> Path:
    """Write datasets with pyuff, completely or not at all (temporary file, then rename).

    Parameters
    ----------
    path : str or os.PathLike
        The UFF file.
    sets : list of dict
        pyuff datasets (their ``binary`` and precision keys are set here).
    binary : bool
        Write binary UFF 58b (always double precision) instead of ASCII.
    double : bool
        ASCII in double precision; ``double=False`` writes single precision (6 significant
        digits, 2/3 the size).

    Returns
    -------
    Path
        The real path written.
    """
    from absorber_opt.io.files import write_atomic_by_name

    pyuff = require_lab("pyuff")
    for d in sets:
        d["binary"] = int(binary)
        if not double and not binary:  # pyuff writes binary data in double precision
            d["ord_data_type"] = 5 if np.iscomplexobj(d["data"]) else 2
    double = double or binary

    def write(tmp: str) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            # "add" to a new file: pyuff's "overwrite" truncates a binary set's own header
            pyuff.UFF(tmp).write_sets(sets, mode="add", force_double=double)

    return write_atomic_by_name(path, write)


def write_uff_records(
    path: str | os.PathLike, records: Records, *, binary: bool = False, double: bool = True
) -> Path:
    """Write time histories as UFF 58 datasets of function type 1 (one per channel).

    Parameters
    ----------
    path : str or os.PathLike
        The UFF file, written completely or not at all.
    records : Records
        The time histories (SI, time in s) and their channel descriptions.
    binary : bool
        Write binary UFF 58b (always double precision) instead of ASCII.
    double : bool
        ASCII in double precision; ``double=False`` writes single precision (6 significant
        digits, 2/3 the size).

    Returns
    -------
    Path
        The real path written.
    """
    ts = records.series
    dt = 1.0 / ts.sampling_rate_hz
    sets = []
    for name in ts.columns:
        ch = records.channels.get(name, Channel(name))
        sets.append(
            _dataset(
                ch,
                float(ts.time_s[0]),
                dt,
                np.asarray(ts.column(name), dtype=float),
                TIME_RESPONSE,
                abscissa_spec_data_type=17,
                abscissa_axis_lab="time",
                abscissa_axis_units_lab="s",
            )
        )
    return write_uff_sets(path, sets, binary=binary, double=double)


# --------------------------------------------------------------------------- model modes
def read_uff_modes(
    path: str | os.PathLike, points: Sequence[Channel]
) -> tuple[np.ndarray, np.ndarray]:
    """A model's mode shapes (UFF 55, e.g. an FE program's export) at measured points.

    Each point's node and direction (+-1..3: translation x, y, z) picks the shape's
    entry, with the direction's sign. The result feeds
    [`absorber_opt.analysis.ema.comparison_table`][].

    Parameters
    ----------
    path : str or os.PathLike
        The universal file with datasets 55.
    points : sequence of Channel
        The measured points (node and translation direction of each).

    Returns
    -------
    frequencies_hz : ndarray
        (n_modes,) the datasets' frequencies, Hz.
    shapes : ndarray
        (n_points, n_modes) real shape entries at the points, in the file's units and
        normalisation, signed by each point's direction.

    Raises
    ------
    InputError
        The file is missing, unreadable, holds no dataset 55, or lacks a translation at a
        point.
    """
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise InputError(f"{src}: file not found")
    pyuff = require_lab("pyuff")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            uff = pyuff.UFF(src)
            types = [int(t) for t in uff.get_set_types()]
            idx = [i for i, t in enumerate(types) if t == 55]
            sets = uff.read_sets(idx) if idx else []
    except Exception as exc:
        raise InputError(f"{src}: not a universal file readable by pyuff: {exc}") from None
    if not idx:
        kinds = ", ".join(str(t) for t in dict.fromkeys(types)) or "none"
        raise InputError(f"{src}: wrong dataset type: datasets {kinds}; mode shapes need 55")
    sets = [sets] if isinstance(sets, dict) else sets
    freqs, cols = [], []
    for k, d in enumerate(sets):
        nodes = [int(n) for n in np.atleast_1d(d["node_nums"])]
        col = []
        for ch in points:
            axis = abs(int(ch.direction or 0))
            if ch.node not in nodes or axis not in (1, 2, 3):
                raise InputError(
                    f"{src}: mode {k + 1}: no translation at point {ch.name!r} "
                    f"(node {ch.node}, direction {ch.direction})"
                )
            value = float(np.real(np.atleast_1d(d[f"r{axis}"])[nodes.index(ch.node)]))
            col.append(math.copysign(1.0, ch.direction) * value)
        freqs.append(float(np.real(d.get("freq", np.nan))))
        cols.append(col)
    return np.array(freqs), np.array(cols).T
