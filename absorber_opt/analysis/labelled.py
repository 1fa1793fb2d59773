"""Labelled FRFs: a response as an xarray DataArray, written to and read from netCDF.

As python-control's response objects:
[`frequency_response`][absorber_opt.analysis.lti.frequency_response]
returns a [`ReceptanceResponse`][absorber_opt.analysis.responses.ReceptanceResponse], whose
``.data`` is an
`xarray.DataArray` with dims ``("frequency", "output", "input")``: the frequency
coordinate in Hz, the output and input coordinates the dof labels, and the attributes
``units`` (``"m/N"``, ``"m/(N s)"`` or ``"m/(N s^2)"``), ``quantity`` and ``label``.

The file form ([`write_frf`][], [`read_frf`][]) is NetCDF-4 (an HDF5 file) written by
h5netcdf. NetCDF-4 has no complex type (h5netcdf writes one only as an "invalid netCDF"
that other netCDF tools cannot read), so the response is stored as two float64 variables,
``real`` and ``imag``, which any netCDF reader opens and which round-trip every bit. The
file is written completely or not at all ([`absorber_opt.io.files.write_atomic_by_name`][]).
Sweep tables stay CSV or Parquet.

xarray and h5netcdf are the optional extra ``xarray``, imported only here and only when used.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from absorber_opt.errors import InputError

if TYPE_CHECKING:
    from absorber_opt.analysis.lti import ReceptanceResponse

#: ``format`` attribute of an FRF file, checked on reading
FORMAT = "absorber_opt.frf/1"
DIMS = ("frequency", "output", "input")
_EXTRA = "pip install 'absorber-opt[xarray]'"


def _xarray():
    """The xarray module, or one line naming the extra to install."""
    try:
        import xarray
    except ImportError:
        raise InputError(f"labelled FRFs need xarray and h5netcdf: {_EXTRA}") from None
    return xarray


def _h5netcdf() -> None:
    try:
        import h5netcdf  # noqa: F401  (xarray's engine; imported to name the extra if missing)
    except ImportError:
        raise InputError(f"FRF files (netCDF) need h5netcdf and h5py: {_EXTRA}") from None


def to_dataarray(r: ReceptanceResponse):
    """The response as a DataArray, dims ``(frequency, output, input)``.

    Parameters
    ----------
    r : ReceptanceResponse
        Response per force (units in ``r.units``) at ``r.frequencies_hz`` (Hz).

    Returns
    -------
    xarray.DataArray
        Complex, shape ``(n_freq, n_out, 1)``: ``da[f, o, 0] == r.response[o, f]``.
    """
    from absorber_opt.analysis.lti import _NAMES

    xr = _xarray()
    values = np.asarray(r.response).T[:, :, None]
    coords = {
        "frequency": ("frequency", np.asarray(r.frequencies_hz, float), {"units": "Hz"}),
        "output": ("output", list(r.output_dofs)),
        "input": ("input", [r.input_dof]),
    }
    attrs = {"units": r.units, "quantity": r.quantity, "label": r.label}
    return xr.DataArray(values, coords=coords, dims=DIMS, name=_NAMES[r.quantity], attrs=attrs)


def write_frf(r: ReceptanceResponse, path: str | os.PathLike) -> Path:
    """Write the response to a NetCDF-4 file, completely or not at all.

    The complex response is stored as float64 ``real`` and ``imag`` (dims ``frequency,
    output, input``), so every value round-trips exactly ([`read_frf`][]).

    Parameters
    ----------
    r : ReceptanceResponse
        Response per force (units in ``r.units``) at ``r.frequencies_hz`` (Hz), one input.
    path : str or os.PathLike
        The netCDF file (``.nc``).

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        xarray or h5netcdf is not installed (the extra ``xarray``), or ``path`` is not a
        regular file.
    """
    from absorber_opt.io.files import write_atomic_by_name

    da = to_dataarray(r)
    _h5netcdf()
    ds = _xarray().Dataset(
        {"real": (DIMS, da.values.real.copy()), "imag": (DIMS, da.values.imag.copy())},
        coords=da.coords,
        attrs={**da.attrs, "name": str(da.name), "format": FORMAT},
    )
    return write_atomic_by_name(
        path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"), "FRF netCDF file"
    )


def is_frf_file(path: Path) -> bool:
    """True if ``path`` is an FRF file absorber_opt wrote ([`write_frf`][]: its ``format``
    attribute; a file of the user's is never replaced).

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    bool
        Whether [`read_frf`][] reads it.
    """
    try:
        read_frf(path)
    except InputError:
        return False
    return True


def read_frf(path: str | os.PathLike) -> ReceptanceResponse:
    """Read a file [`write_frf`][] wrote (one input); the values are the ones written.

    Parameters
    ----------
    path : str or os.PathLike
        The netCDF file.

    Returns
    -------
    ReceptanceResponse
        The frequencies (Hz), the complex response ``(n_out, n_freq)`` per force, the input
        and output dof labels, the quantity and the label, as written.

    Raises
    ------
    InputError
        The file is missing, not netCDF, or not an absorber_opt FRF file; or xarray or
        h5netcdf is not installed.
    """
    from absorber_opt.analysis.lti import RESPONSE_QUANTITIES, ReceptanceResponse

    xr = _xarray()
    _h5netcdf()
    if not Path(path).is_file():
        raise InputError(f"{path}: file not found")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a netCDF file ({type(exc).__name__})") from None
    if ds.attrs.get("format") != FORMAT or not {"real", "imag"} <= set(ds.data_vars):
        raise InputError(f"{path}: format: not an absorber_opt FRF file ({FORMAT})")
    quantity = str(ds.attrs.get("quantity"))
    if quantity not in RESPONSE_QUANTITIES or ds["real"].dims != DIMS or ds.sizes["input"] != 1:
        raise InputError(f"{path}: quantity or dims: not an FRF of one input")
    h = ds["real"].values + 1j * ds["imag"].values  # exact: x + i y keeps both parts
    return ReceptanceResponse(
        ds["frequency"].values.astype(float),
        h[:, :, 0].T.copy(),
        str(ds["input"].values[0]),
        tuple(str(o) for o in ds["output"].values),
        quantity,
        str(ds.attrs.get("label", "")),
    )


def _curves(ax, r: ReceptanceResponse, values, style: str) -> None:
    for j, out in enumerate(r.output_dofs):
        name = r.label or f"{out} / F[{r.input_dof}]"
        if r.label and len(r.output_dofs) > 1:
            name = f"{r.label}: {out}"
        ax.plot(r.frequencies_hz, values[j], style, label=name)


def plot_response(r: ReceptanceResponse, ax=None, other=None, phase: bool = False):
    """Magnitude (log scale) against frequency, and the phase (degrees) if ``phase``.

    Parameters
    ----------
    r : ReceptanceResponse
        The response drawn with solid lines (e.g. the designed structure).
    ax : matplotlib.axes.Axes or pair of Axes, optional
        Axes to draw in, a pair (magnitude, phase) if ``phase``; new ones if None.
    other : ReceptanceResponse, optional
        A response drawn beside it with dashed lines (e.g. the bare structure).
    phase : bool
        Also draw the phase below the magnitude.

    Returns
    -------
    matplotlib.axes.Axes or tuple of Axes
        The magnitude Axes, or ``(magnitude Axes, phase Axes)`` if ``phase``.
    """
    from absorber_opt.analysis.lti import _NAMES

    if ax is None:
        import matplotlib.pyplot as plt

        if phase:
            _, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        else:
            _, ax = plt.subplots(figsize=(7, 4))
    mag_ax, ph_ax = (ax[0], ax[1]) if phase else (ax, None)
    for resp, style in ((other, "--"), (r, "-")):
        if resp is None:
            continue
        _curves(mag_ax, resp, resp.magnitude, style)
        if ph_ax is not None:
            _curves(ph_ax, resp, resp.phase_deg, style)
    mag_ax.set_yscale("log")
    mag_ax.set_xlabel("frequency (Hz)")
    mag_ax.set_ylabel(f"|{_NAMES[r.quantity]}| ({r.units})")
    mag_ax.grid(True, which="both", alpha=0.3)
    mag_ax.legend()
    if ph_ax is None:
        return mag_ax
    ph_ax.set_xlabel("frequency (Hz)")
    ph_ax.set_ylabel("phase (deg)")
    ph_ax.set_ylim(-180, 180)
    ph_ax.grid(True, alpha=0.3)
    return mag_ax, ph_ax
