"""The response object of [`absorber_opt.analysis.lti.frequency_response`][]:
[`ReceptanceResponse`][], with ``.plot()``, labelled (xarray) and netCDF forms.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

RESPONSE_QUANTITIES = ("displacement", "velocity", "acceleration")
_UNITS = {"displacement": "m/N", "velocity": "m/(N s)", "acceleration": "m/(N s^2)"}
_NAMES = {"displacement": "receptance", "velocity": "mobility", "acceleration": "accelerance"}

if TYPE_CHECKING:
    pass


# --------------------------------------------------------------------------- responses
@dataclass(frozen=True, eq=False)
class ReceptanceResponse:
    """A frequency response from one force input to several outputs.

    Attributes
    ----------
    frequencies_hz : (n_freq,) Hz.
    response
        (n_out, n_freq) complex: displacement (m/N), velocity (m/(N s)) or
        acceleration (m/(N s^2)) per force.
    input_dof, output_dofs
        dof labels.
    quantity
        ``"displacement"``, ``"velocity"`` or ``"acceleration"``.
    label
        legend label.
    """

    frequencies_hz: np.ndarray
    response: np.ndarray
    input_dof: str
    output_dofs: tuple[str, ...]
    quantity: str = "displacement"
    label: str = ""

    @property
    def units(self) -> str:
        return _UNITS[self.quantity]

    @property
    def magnitude(self) -> np.ndarray:
        """|response|, in `units`."""
        return np.abs(self.response)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of the response relative to the force, degrees in (-180, 180]."""
        return np.degrees(np.angle(self.response))

    def plot(self, ax=None, other=None, phase: bool = False):
        """Log-magnitude against frequency, ``other`` dashed beside it, the phase below.

        See [`absorber_opt.analysis.labelled.plot_response`][].

        Parameters
        ----------
        ax : matplotlib.axes.Axes or pair of Axes, optional
            Axes to draw in, a pair (magnitude, phase) if ``phase``; new ones if None.
        other : ReceptanceResponse, optional
            A response drawn dashed beside this one (e.g. the bare structure).
        phase : bool
            Also draw the phase (degrees) below the magnitude.

        Returns
        -------
        matplotlib.axes.Axes or tuple of Axes
            The magnitude Axes, or ``(magnitude Axes, phase Axes)`` if ``phase``.
        """
        from absorber_opt.analysis.labelled import plot_response

        return plot_response(self, ax, other, phase)

    def to_xarray(self):
        """The response as an `xarray.DataArray` (the ``xarray`` extra).

        Returns
        -------
        xarray.DataArray
            Complex, dims ``(frequency, output, input)`` and shape ``(n_freq, n_out, 1)``: the
            frequency coordinate in Hz, the dof labels as the output and input coordinates,
            and ``units``, ``quantity`` and ``label`` attributes.
        """
        from absorber_opt.analysis.labelled import to_dataarray

        return to_dataarray(self)

    @property
    def data(self):
        """[`to_xarray`][]."""
        return self.to_xarray()

    def to_netcdf(self, path):
        """Write a NetCDF-4 file, completely or not at all.

        [`read_frf`][] reads it back exactly (see
        [`absorber_opt.analysis.labelled.write_frf`][]).

        Parameters
        ----------
        path : str or os.PathLike
            The netCDF file (``.nc``).

        Returns
        -------
        Path
            The real path written.
        """
        from absorber_opt.analysis.labelled import write_frf

        return write_frf(self, path)

    def to_dict(self) -> dict:
        """JSON-ready form: complex values as ``[re, im]`` pairs.

        Returns
        -------
        dict
            ``quantity``, ``units``, ``input_dof``, ``output_dofs``, ``label``,
            ``frequencies_hz`` (Hz) and ``response``: per output, per frequency, the
            ``[re, im]`` pair in ``units``.
        """
        return {
            "quantity": self.quantity,
            "units": self.units,
            "input_dof": self.input_dof,
            "output_dofs": list(self.output_dofs),
            "label": self.label,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "response": [[[float(v.real), float(v.imag)] for v in row] for row in self.response],
        }

    def to_json(self) -> str:
        """The [`to_dict`][] form as JSON text.

        Returns
        -------
        str
            The JSON document.

        Raises
        ------
        ValueError
            A value is not finite (JSON has no NaN or infinity).
        """
        return json.dumps(self.to_dict(), allow_nan=False)


def read_frf(path) -> ReceptanceResponse:
    """A response written by [`ReceptanceResponse.to_netcdf`][], exactly as written.

    Parameters
    ----------
    path : str or os.PathLike
        The netCDF file.

    Returns
    -------
    ReceptanceResponse
        The frequencies (Hz), the complex response per force, the dof labels, the
        quantity and the label, bit for bit as written.

    Raises
    ------
    InputError
        The file is missing, not netCDF, or not an absorber_opt FRF file; or xarray or
        h5netcdf is not installed.
    """
    from absorber_opt.analysis.labelled import read_frf as read

    return read(path)
