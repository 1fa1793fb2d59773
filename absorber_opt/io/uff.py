"""Universal File Format (UFF) in and out through pyuff: mode shapes and FRFs.

[`read_uff`][] reads normal modes (dataset 55, or 2414 normal-mode results) with node
coordinates (2411 or 15) and units (164) into a
[`ModalModel`][] in SI. [`write_uff_modes`][] writes a
model back (164, 2411, 55); [`write_uff_frf`][] writes FRFs as dataset 58 for the test
lab.

Dataset 55 with three values per node gives components T1-T3; with six, T1-R3. A file
[`read_uff`][] cannot read exactly is refused with one line naming it (an
[`InputError`][absorber_opt.errors.InputError]): unreadable or truncated, complex shapes, no
unit system, modes at different nodes, modal mass 0 without ``mass_normalised``,
implausible or non-finite values, or nodes in a local displacement system.

Precision is the format's: dataset 55 and 2414 store values as E13.5 (six significant
digits); dataset 58 stores ASCII ordinates as E20.11 (twelve digits) and its abscissa
start and step as E13.5, binary 58 stores doubles.

pyuff is a dependency (small, pure Python), imported only when a UFF file is read or
written.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from absorber_opt.errors import InputError
from absorber_opt.io.files import write_atomic_by_name
from absorber_opt.io.limits import check, check_finite
from absorber_opt.io.units import UFF_CODES, UnitSystem, from_factors, unit_system
from absorber_opt.modal_model import ModalModel, dof_label, parse_dof_label

# pyuff is a dependency; a missing one means a broken install (README: Install)
EXTRA = 'reinstall the package: python3 -m pip install -e ".[dev]"'
RIGID_BODY_BELOW_HZ = 0.1
_NORMAL_MODE = 2  # UFF analysis type


def _pyuff():
    try:
        import pyuff
    except ImportError:
        raise InputError(f"UFF files need pyuff: {EXTRA}") from None
    return pyuff


def _read_sets(p: Path) -> list[dict]:
    pyuff = _pyuff()
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    try:
        with contextlib.redirect_stdout(open(os.devnull, "w")):  # noqa: SIM115
            uff = pyuff.UFF(str(p))
            check_complete(p, uff)
            if len(uff.get_set_types()) == 0:
                raise InputError(f"{p}: not a UFF file (no dataset found)")
            sets = uff.read_sets()
    except InputError:
        raise
    except Exception as exc:  # pyuff raises bare Exceptions for malformed blocks
        msg = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError(f"{p}: not a readable UFF file: {msg}") from None
    return [sets] if isinstance(sets, dict) else list(sets)


def check_complete(p: Path, uff) -> None:
    """Refuse a file cut inside a dataset: text after the last complete dataset.

    pyuff pairs the ``-1`` delimiter lines and silently drops an unpaired last one, so a
    file cut inside a mode (or record) reads as a complete file with fewer of them.

    Parameters
    ----------
    p : Path
        The UFF file, read again as bytes.
    uff : pyuff.UFF
        pyuff's reader of that file, after its scan of the datasets (its private
        ``_block_ind`` gives where each complete dataset ends).

    Raises
    ------
    InputError
        If anything but blanks follows the last complete dataset.
    """
    data = Path(p).read_bytes()
    blocks = getattr(uff, "_block_ind", None) if len(uff.get_set_types()) else None
    if blocks is None or len(blocks) == 0:
        rest = data if data.lstrip().startswith(b"-1") else b""  # one opening -1 only
    else:
        tail = data[int(blocks[-1, 1]) + 1 :]
        rest = tail[6:] if tail.startswith(b"    -1") else tail
    if rest.strip():
        raise InputError(
            f"{p}: truncated or corrupt: the last dataset has no closing -1 line "
            f"({len(rest.strip())} bytes after the last complete dataset)"
        )


def _units(p: Path, sets: list[dict], units: str | None) -> UnitSystem:
    header = [s for s in sets if s["type"] == 164]
    if header:
        h = header[0]
        if not (h.get("length", 0) > 0 and h.get("force", 0) > 0):
            raise InputError(f"{p}: dataset 164: unit factors must be > 0, got {h}")
        for k in ("length", "force"):  # inf divided the shapes by 0, 1e300 overflowed
            check(float(h[k]), "unit_factor", f"{p}: dataset 164: {k} factor")
        system = from_factors(float(h["length"]), float(h["force"]))
        if units is not None:
            stated = unit_system(units, f"{p}: units")
            if abs(stated.length_m / system.length_m - 1) > 1e-6 or (
                abs(stated.force_N / system.force_N - 1) > 1e-6
            ):
                raise InputError(
                    f"{p}: units: {units!r} disagrees with the file's dataset 164 ({system.name})"
                )
        return system
    if units is None:
        raise InputError(
            f"{p}: no unit system: the file has no dataset 164; state its units in a model "
            f'file: [modes] file = "{p.name}", units = "SI" (README: imported structures)'
        )
    return unit_system(units, f"{p}: units")


_REAL, _COMPLEX = (2, 4), (5, 6)  # UFF data types: single/double real, complex
_WIDTH_2414 = {2: 3, 3: 6}  # data characteristic: 3 translations, or 6 with rotations


def _mode_records(p: Path, sets: list[dict]) -> list[dict]:
    """One ``{"nodes", "values" (n_nodes, 3|6), "freq", "modal_m", "zeta"}`` per mode."""
    out = []
    for s in sets:
        if s["type"] == 55 and s.get("analysis_type") == _NORMAL_MODE:
            if s.get("data_type") == 5:
                raise InputError(
                    f"{p}: dataset 55 mode {s.get('mode_n')}: complex shapes are not normal modes"
                )
            n = 6 if s.get("n_data_per_node") == 6 else 3
            vals = np.column_stack([np.asarray(s[f"r{i}"], float) for i in range(1, n + 1)])
            out.append(
                {
                    "nodes": np.asarray(s["node_nums"], int),
                    "values": vals,
                    "freq": float(s["freq"]),
                    "modal_m": float(s.get("modal_m", 0.0)),
                    "zeta": float(s.get("modal_damp_vis", 0.0)),
                    "set": 55,
                }
            )
        elif (
            s["type"] == 2414
            and s.get("analysis_type") == _NORMAL_MODE
            and s.get("dataset_location") == 1
            and s.get("data_characteristic") in _WIDTH_2414
        ):
            out.append(_record_2414(p, s))
    if not out:
        found = sorted({int(s["type"]) for s in sets})
        raise InputError(
            f"{p}: no normal-mode shapes (dataset 55 or 2414 of analysis type 2); "
            f"the file has datasets {found}"
        )
    return out


def _record_2414(p: Path, s: dict) -> dict:
    """A 2414 normal mode, its values read by the data type and the value count it states
    (complex storage holds Re/Im pairs: refused, not taken as six components)."""
    where = f"{p}: dataset 2414 (label {s.get('analysis_dataset_label')})"
    dtype = s.get("data_type")
    if dtype in _COMPLEX:
        raise InputError(f"{where}: data type {dtype}: complex shapes are not normal modes")
    if dtype not in _REAL:
        raise InputError(f"{where}: data type {dtype}: expected 2 or 4 (real)")
    width = _WIDTH_2414[s["data_characteristic"]]
    ndv = s.get("number_of_data_values_for_the_data_component")
    if ndv != width:
        raise InputError(
            f"{where}: {ndv} values per node for data characteristic "
            f"{s['data_characteristic']}; expected {width}"
        )
    rows = [np.asarray(v, float) for v in s["data_at_node"]]
    bad = [i for i, r in enumerate(rows) if r.shape != (width,)]
    if bad:
        node = int(s["node_nums"][bad[0]])
        raise InputError(f"{where}: node {node}: {rows[bad[0]].size} values, expected {width}")
    return {
        "nodes": np.asarray(s["node_nums"], int),
        "values": np.vstack(rows),
        "freq": float(s.get("record12_field2", 0.0)),
        "modal_m": float(s.get("record12_field4", 0.0)),
        "zeta": float(s.get("record12_field5", 0.0)),
        "set": 2414,
    }


def _nodes(p: Path, sets: list[dict]) -> tuple[dict[int, np.ndarray], dict[int, int]]:
    """Node coordinates and displacement coordinate systems (2411; 0 for dataset 15)."""
    xyz, disp = {}, {}
    for s in sets:
        if s["type"] in (15, 2411):
            cs = s.get("disp_cs", np.zeros(len(s["node_nums"])))
            sizes = {len(s[k]) for k in ("node_nums", "x", "y", "z")} | {len(cs)}
            if len(sizes) > 1:  # a damaged record: pyuff read columns of unequal length
                raise InputError(f"{p}: dataset {s['type']}: node records of unequal length")
            for n, x, y, z, c in zip(s["node_nums"], s["x"], s["y"], s["z"], cs, strict=True):
                xyz[int(n)] = np.array([x, y, z], float)
                disp[int(n)] = int(c)
    return xyz, disp


def _global_systems(sets: list[dict]) -> set[int]:
    """Coordinate-system labels whose axes are the global ones: 0, the labels dataset
    2420 defines with an identity rotation, and 1 unless 2420 defines it otherwise
    (I-DEAS's default part system, and what [`write_uff_modes`][] writes)."""
    same = {0, 1}
    for s in sets:
        if s["type"] == 2420:
            for label, kind, mat in zip(
                s["CS_sys_labels"], s["CS_types"], s["CS_matrices"], strict=False
            ):
                rot = np.asarray(mat, float)[:3]
                if int(kind) == 0 and np.allclose(rot, np.eye(3), rtol=0, atol=1e-9):
                    same.add(int(label))
                else:
                    same.discard(int(label))
    return same


def _check_disp_cs(p: Path, sets: list[dict], nodes: np.ndarray, disp: dict[int, int]) -> dict:
    """Refuse shapes given in a local displacement system; ``{node: system}`` for meta."""
    same = _global_systems(sets)
    used = {int(n): disp[int(n)] for n in nodes if int(n) in disp}
    local = {n: c for n, c in used.items() if c not in same}
    if local:
        n, c = next(iter(local.items()))
        raise InputError(
            f"{p}: dataset 2411: node {n} (and {len(local) - 1} more) has its displacements "
            f"in local coordinate system {c} (dataset 2420: not the global axes); shapes in "
            "local systems are not read: export them in the global system"
        )
    return used


def _check_shape_scale(p: Path, freqs, nodes, shapes) -> None:
    """Refuse a mass-normalised translation whose modal mass at its point, ``1 / phi^2``,
    lies below the lightest host of `limits.RANGES` (``host_mass``): a value no structure
    has (a shape of 1e30 would be a modal mass of 1e-60 kg), which would only surface later
    as a misleading refusal. ``shapes``: (modes, nodes, components), kg^-1/2."""
    from absorber_opt.io.limits import RANGES

    low = RANGES["host_mass"].low
    t = np.abs(shapes[..., :3])
    if t.size and t.max() > 1.0 / math.sqrt(low):
        i, j, c = np.unravel_index(int(np.argmax(t)), t.shape)
        raise InputError(
            f"{p}: mode {i + 1} ({freqs[i]:.6g} Hz): shape {shapes[i, j, c]:.6g} kg^-1/2 at "
            f"node {int(nodes[j])} T{c + 1}: a modal mass of {1.0 / t.max() ** 2:.3g} kg at a "
            f"point, below {low:g} kg (the lightest host)"
        )


def _check_plausible(p: Path, freqs, zeta, gm_kg, rigid_below: float) -> None:
    """The file's modal values face the same plausible ranges as a host given by hand."""
    from absorber_opt.io.limits import check

    for i, (f, z, m) in enumerate(zip(freqs, zeta, gm_kg, strict=True), 1):
        where = f"{p}: mode {i} ({f:.6g} Hz)"
        if f < -rigid_below:
            raise InputError(f"{where}: negative frequency: not a normal mode")
        check(max(f, 0.0), "modal_frequency", f"{where}: frequency")
        check(z, "damping_ratio", f"{where}: damping ratio")
        if m > 0:
            check(m, "generalised_mass", f"{where}: modal mass")


def read_uff(
    path: str | os.PathLike,
    units: str | None = None,
    *,
    mass_normalised: bool = False,
    rigid_body_below_hz: float = RIGID_BODY_BELOW_HZ,
) -> ModalModel:
    """Normal modes of a UFF file, mass-normalised and in SI (see the module's notes).

    A shape of modal mass ``m_r > 0`` is divided by ``sqrt(m_r)``.

    Parameters
    ----------
    path : str or os.PathLike
        A UFF file with datasets 55 (or 2414, normal mode, data at nodes), and optionally
        164 (units) and 2411 or 15 (node coordinates).
    units : str, optional
        The unit system if the file has no dataset 164 (else it must agree with it).
    mass_normalised : bool, optional
        The shapes are mass-normalised already (needed when the modal masses are 0).
    rigid_body_below_hz : float, optional
        Modes below this frequency [Hz] are flagged rigid-body.

    Returns
    -------
    ModalModel
        Modes by frequency [Hz], shapes ``(n_dofs, n_modes)`` [kg^-1/2], coordinates [m].
    """
    p = Path(path)
    sets = _read_sets(p)
    records = _mode_records(p, sets)
    system = _units(p, sets, units)
    nodes = records[0]["nodes"]
    width = records[0]["values"].shape[1]
    for i, r in enumerate(records):
        if not np.array_equal(r["nodes"], nodes) or r["values"].shape != (len(nodes), width):
            raise InputError(f"{p}: mode {i + 1} is given at other nodes than mode 1")
    records.sort(key=lambda r: r["freq"])
    freqs = np.array([r["freq"] for r in records])
    gm = np.array([r["modal_m"] for r in records])
    if np.any(gm < 0) or not np.all(np.isfinite(gm)):
        raise InputError(f"{p}: modal masses must be >= 0, got {gm.tolist()}")
    if np.any(gm == 0):
        if not mass_normalised:
            raise InputError(
                f"{p}: modal mass 0 (not given) in dataset {records[0]['set']}: cannot "
                "mass-normalise; state mass_normalised = true if the shapes are"
            )
        gm = np.where(gm == 0, 1.0, gm)
        how = "shapes stated mass-normalised (the file gives no modal mass)"
    else:
        how = f"mass-normalised by the modal masses of dataset {records[0]['set']}"
    zeta = np.array([r["zeta"] for r in records])
    raw_gm = np.array([r["modal_m"] for r in records])
    _check_plausible(p, freqs, zeta, raw_gm * system.mass_kg, rigid_body_below_hz)
    rigid = freqs < rigid_body_below_hz  # all rigid: listed here, refused by a design
    vals = np.stack([r["values"] for r in records])  # (modes, nodes, width)
    for i, v in enumerate(vals, 1):  # NaN shapes read as "no flexible mode moves" the dof
        check_finite(v, f"{p}: mode {i} ({freqs[i - 1]:.6g} Hz): shape")
    shapes = vals / np.sqrt(gm)[:, None, None] / math.sqrt(system.mass_kg)
    if width == 6:
        shapes[..., 3:] /= system.length_m
    _check_shape_scale(p, freqs, nodes, shapes)
    xyz_all, disp = _nodes(p, sets)
    disp_cs = _check_disp_cs(p, sets, nodes, disp)
    xyz = np.array([xyz_all.get(int(n), np.full(3, np.nan)) for n in nodes]) * system.length_m
    return ModalModel(
        frequencies_hz=freqs,
        damping_ratios=zeta,
        shapes=shapes.reshape(len(freqs), -1).T.copy(),
        dofs=tuple(dof_label(n, c) for n in nodes for c in range(1, width + 1)),
        node_ids=nodes.copy(),
        node_coordinates_m=xyz,
        rigid_body=rigid,
        generalised_masses=raw_gm,
        source=str(p),
        units=system.name,
        normalisation=how,
        meta={"format": "uff", "max_grid_id": int(nodes.max()), "disp_cs": disp_cs},
    )


# --------------------------------------------------------------------------- writing
def _write_atomic(path: str | os.PathLike, dsets: list[dict]) -> Path:
    """pyuff writes to a file name: a temporary one beside ``path``, then renamed."""
    pyuff = _pyuff()

    def write(tmp: str) -> None:
        with contextlib.redirect_stdout(open(os.devnull, "w")):  # noqa: SIM115
            pyuff.UFF(tmp).write_sets(dsets, mode="add")

    return write_atomic_by_name(path, write)


def _units_set(system: UnitSystem) -> dict:
    pyuff = _pyuff()
    code = UFF_CODES.get(system.name, 9)  # 9: user defined (the factors say it all)
    return pyuff.prepare_164(
        units_code=code,
        units_description=system.name[:20],
        temp_mode=2,
        length=1.0 / system.length_m,
        force=1.0 / system.force_N,
        temp=1.0,
        temp_offset=273.15,
    )


def write_uff_modes(path: str | os.PathLike, model: ModalModel, units: str = "SI") -> Path:
    """Write a model's modes as UFF datasets 164, 2411 and 55 (mass-normalised, modal
    mass 1), in ``units``. A component a node lacks in the model is written as 0.
    Returns the path (written completely or not at all).

    Parameters
    ----------
    path : str or os.PathLike
        The UFF file to write.
    model : ModalModel
        The modes, in SI with mass-normalised shapes.
    units : str, optional
        The file's unit system (see [`unit_system`][absorber_opt.io.units.unit_system]);
        the values are converted to it and a dataset 164 states it.

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        If ``units`` is not a known system or pyuff is missing.
    """
    pyuff = _pyuff()
    system = unit_system(units, "UFF export: units")
    grids = np.array(sorted({parse_dof_label(d)[0] for d in model.dofs}), int)
    row = {g: i for i, g in enumerate(grids)}
    full = np.zeros((len(grids), 6, model.n_modes))
    for k, d in enumerate(model.dofs):
        g, c = parse_dof_label(d)
        full[row[g], c - 1] = model.shapes[k]
    full *= math.sqrt(system.mass_kg)
    full[:, 3:] *= system.length_m
    dsets = [_units_set(system)]
    known = {int(g): i for i, g in enumerate(model.node_ids)}
    xyz = (
        np.array(
            [
                model.node_coordinates_m[known[g]] if g in known else np.full(3, np.nan)
                for g in grids
            ]
        )
        / system.length_m
    )
    if np.all(np.isfinite(xyz)):
        one = np.ones(len(grids), int)
        dsets.append(
            pyuff.prepare_2411(
                node_nums=grids,
                def_cs=one,
                disp_cs=one,
                color=one,
                x=xyz[:, 0],
                y=xyz[:, 1],
                z=xyz[:, 2],
            )
        )
    for r in range(model.n_modes):
        dsets.append(
            pyuff.prepare_55(
                id1=f"mode {r + 1} of {Path(model.source).name or 'model'}",
                model_type=1,
                analysis_type=_NORMAL_MODE,
                data_ch=3,
                spec_data_type=8,
                data_type=2,
                n_data_per_node=6,
                load_case=1,
                mode_n=r + 1,
                freq=float(model.frequencies_hz[r]),
                modal_m=1.0,
                modal_damp_vis=float(model.damping_ratios[r]),
                modal_damp_his=0.0,
                node_nums=grids,
                **{f"r{c + 1}": full[:, c, r] for c in range(6)},
            )
        )
    return _write_atomic(path, dsets)


def write_uff_frf(
    path: str | os.PathLike,
    frequencies_hz: Sequence[float],
    records: Sequence[dict],
    units: str = "SI",
    *,
    binary: bool = False,
) -> Path:
    """Write receptance FRFs as UFF dataset 58 (one per record), in ``units``.

    Parameters
    ----------
    path : str or os.PathLike
        The UFF file to write.
    frequencies_hz : sequence of float
        The frequency lines [Hz], shape ``(n_freq,)``, at least two (written evenly spaced
        when they are).
    records : sequence of dict
        ``{"response": "g11.T2", "reference": "g11.T2", "data": H, "name": "bare"}`` dicts,
        ``H`` the complex receptance [m/N], shape ``(n_freq,)``; translations only;
        ``name`` is optional.
    units : str, optional
        The file's unit system (a dataset 164 is written first); ``H`` is converted to it.
    binary : bool, optional
        Binary 58 (doubles throughout) instead of ASCII.

    Returns
    -------
    Path
        The real path written (completely or not at all).

    Raises
    ------
    InputError
        Fewer than two frequencies, a rotation dof, or data of another length.
    """
    pyuff = _pyuff()
    system = unit_system(units, "UFF export: units")
    f = np.asarray(frequencies_hz, float)
    if f.ndim != 1 or len(f) < 2:
        raise InputError("UFF export: frequencies_hz: need at least two frequencies")
    step = np.diff(f)
    even = bool(np.allclose(step, step[0], rtol=1e-12, atol=0.0))
    dsets = [_units_set(system)]
    for i, rec in enumerate(records):
        (rn, rd), (fn, fd) = (parse_dof_label(rec[k]) for k in ("response", "reference"))
        if rd > 3 or fd > 3:
            raise InputError(f"UFF export: record {i + 1}: translations only (components 1-3)")
        h = np.asarray(rec["data"], complex) * system.force_N / system.length_m
        if h.shape != f.shape:
            raise InputError(f"UFF export: record {i + 1}: data must have {len(f)} values")
        dsets.append(
            pyuff.prepare_58(
                binary=int(binary),
                id1=str(rec.get("name", f"FRF {i + 1}"))[:80],
                id2=f"receptance {rec['response']}/{rec['reference']}",
                func_type=4,
                rsp_node=rn,
                rsp_dir=rd,
                ref_node=fn,
                ref_dir=fd,
                ord_data_type=6,
                num_pts=len(f),
                abscissa_spacing=int(even),
                abscissa_min=float(f[0]),
                abscissa_inc=float(step[0]) if even else 0.0,
                abscissa_spec_data_type=18,
                abscissa_axis_units_lab="Hz",
                ordinate_spec_data_type=8,
                ordinate_axis_units_lab=f"{system.name} length",
                orddenom_spec_data_type=13,
                orddenom_axis_units_lab=f"{system.name} force",
                data=h,
                x=f,
            )
        )
    return _write_atomic(path, dsets)
