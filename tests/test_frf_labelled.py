"""Labelled FRFs (issue 23a): the xarray form of a response and its netCDF file.

Oracles: the FRF engine's own ``receptance`` (the DataArray must hold its values bit for
bit), direct solves of ``(K - w^2 M + i w C) x = f``, and the file read back by h5py, an
HDF5 reader independent of xarray and h5netcdf.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from absorber_opt.analysis import lti
from absorber_opt.design.absorber import Absorber
from absorber_opt.errors import InputError
from absorber_opt.structures import load_structure
from absorber_opt.structures.assemble import assemble

WHY = "needs the xarray extra: pip install -e '.[xarray]'"
xr = pytest.importorskip("xarray", reason=WHY)
h5py = pytest.importorskip("h5py", reason=WHY)
pytest.importorskip("h5netcdf", reason=WHY)

ABSORBERS = (Absorber(0.2248, 3549.9, 0.2825), Absorber(0.2804, 17703.0, 0.7048))
F_HZ = np.linspace(0.5, 100.0, 97)


@pytest.fixture(scope="module")
def beam():
    mck = assemble(load_structure(), "lumped", 10)
    return mck, lti.attach(mck, ABSORBERS, mck.attachment_dof)


def direct(mck, f_hz, j: int, outs) -> np.ndarray:
    """(n_out, n_f) receptance by one dense solve per frequency."""
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        b = np.zeros(mck.n)
        b[j] = 1.0
        out.append(np.linalg.solve(mck.K - w * w * mck.M + 1j * w * mck.C, b)[outs])
    return np.array(out).T


def test_dataarray_is_the_receptance_exactly(beam):
    _, mck = beam
    outs = ["w10", "w6", "w2"]
    r = lti.frequency_response(mck, F_HZ, "w10", outs, label="designed")
    da = r.to_xarray()
    assert da.dims == ("frequency", "output", "input")
    assert da.shape == (F_HZ.size, 3, 1) and da.dtype == np.complex128
    H = lti.receptance(mck, F_HZ, "w10", outs)
    assert np.array_equal(da.values[:, :, 0].T, H)  # bit for bit
    assert np.array_equal(da["frequency"].values, F_HZ)
    assert da["frequency"].attrs["units"] == "Hz"
    assert list(da["output"].values) == outs and list(da["input"].values) == ["w10"]
    assert da.attrs["units"] == "m/N" and da.attrs["quantity"] == "displacement"
    assert da.name == "receptance"
    # labelled selection gives the right physics: a direct solve at the mid-span output
    i, j = mck.dofs.index("w10"), mck.dofs.index("w6")
    ref = direct(mck, F_HZ, i, [j])[0]
    np.testing.assert_allclose(da.sel(output="w6", input="w10").values, ref, rtol=1e-9)
    assert r.data.identical(da)


def test_velocity_units(beam):
    mck, _ = beam
    r = lti.frequency_response(mck, F_HZ, "w10", ["w10"], quantity="velocity")
    assert r.to_xarray().attrs["units"] == "m/(N s)" and r.to_xarray().name == "mobility"


def test_netcdf_round_trips_exactly(beam, tmp_path):
    _, mck = beam
    r = lti.frequency_response(mck, F_HZ, "w10", ["w10", "w6"], "acceleration", "tuned")
    path = r.to_netcdf(tmp_path / "frf.nc")
    back = lti.read_frf(path)
    assert np.array_equal(back.response, r.response)
    assert np.array_equal(back.frequencies_hz, r.frequencies_hz)
    assert (back.input_dof, back.output_dofs, back.quantity, back.label) == (
        "w10",
        ("w10", "w6"),
        "acceleration",
        "tuned",
    )
    assert back.to_xarray().identical(r.to_xarray())
    # a standard NetCDF-4/HDF5 file: float64 real and imag, readable without xarray
    with h5py.File(path, "r") as h:
        assert h["real"].dtype == np.float64 and h["imag"].dtype == np.float64
        assert np.array_equal(h["real"][:, :, 0].T, r.response.real)
        assert np.array_equal(h["imag"][:, :, 0].T, r.response.imag)
        assert h.attrs["units"] == "m/(N s^2)"


def test_a_failed_write_keeps_the_old_file(beam, tmp_path, monkeypatch):
    mck, _ = beam
    r = lti.frequency_response(mck, F_HZ, "w10", ["w10"])
    path = tmp_path / "frf.nc"
    path.write_bytes(b"the user's file")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(OSError):
        r.to_netcdf(path)
    assert path.read_bytes() == b"the user's file"
    assert [p.name for p in tmp_path.iterdir()] == ["frf.nc"]  # no temporary left


def test_reading_a_wrong_file_is_one_line(tmp_path):
    bad = tmp_path / "x.nc"
    bad.write_text("not netcdf")
    for path in (bad, tmp_path / "missing.nc"):
        with pytest.raises(InputError) as e:
            lti.read_frf(path)
        assert str(path) in str(e.value) and "\n" not in str(e.value)
    other = tmp_path / "other.nc"
    xr.Dataset({"real": ("t", [1.0])}).to_netcdf(other, engine="h5netcdf")
    with pytest.raises(InputError, match="not an absorber_opt FRF file"):
        lti.read_frf(other)


def test_missing_extra_names_it(beam, monkeypatch):
    mck, _ = beam
    r = lti.frequency_response(mck, F_HZ[:3], "w10", ["w10"])
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray raises ImportError
    with pytest.raises(InputError, match=r"absorber-opt\[xarray\]"):
        r.to_xarray()


def test_plot_bare_beside_designed_with_phase(beam):
    import matplotlib

    matplotlib.use("Agg")
    bare_mck, mck = beam
    bare = lti.frequency_response(bare_mck, F_HZ, "w10", ["w10"], label="bare")
    tuned = lti.frequency_response(mck, F_HZ, "w10", ["w10"], label="designed")
    mag, ph = tuned.plot(other=bare, phase=True)
    assert [t.get_text() for t in mag.get_legend().get_texts()] == ["bare", "designed"]
    assert np.array_equal(mag.lines[1].get_ydata(), tuned.magnitude[0])
    assert np.array_equal(ph.lines[0].get_ydata(), bare.phase_deg[0])
    assert mag.get_yscale() == "log" and "deg" in ph.get_ylabel()
    ax = tuned.plot()  # the old form: one Axes, magnitude only
    assert "m/N" in ax.get_ylabel() and len(ax.lines) == 1
    matplotlib.pyplot.close("all")


def test_cli_frf_netcdf(beam, tmp_path, capsys):
    import json

    from absorber_opt.cli import main

    path = tmp_path / "tip.nc"
    freqs = ["5", "20", "40"]
    assert main(["frf", "--freq-hz", *freqs, "--netcdf", str(path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)["receptance_m_per_N"]
    back = lti.read_frf(path)
    # the same numbers as printed (JSON keeps every bit of a float), and the right physics
    assert np.array_equal(back.response[0].real, printed["real"])
    assert np.array_equal(back.response[0].imag, printed["imag"])
    mck, _ = beam
    i = mck.dofs.index("w10")
    np.testing.assert_allclose(back.response, direct(mck, [5, 20, 40], i, [i]), rtol=1e-9)
    assert back.output_dofs == ("w10",) and back.data.attrs["units"] == "m/N"
