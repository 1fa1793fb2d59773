"""Export of an absorber design: JSON (the contract), TOML, CSV and a NASTRAN bulk-data include.

[`write_design`][] writes ``design.json``, ``design.toml``, ``design.csv`` and
``design.bdf`` into a folder, all or nothing. Every device has cards (an inerter between
two dofs is a CMASS2, see [`bdf_text`][]); a design that NASTRAN had no element for would
get no ``design.bdf``, its ``meta.nastran`` saying why, and the other three files written.
[`read_design`][] reads the JSON back with validation; the other commands (e.g. ``frf
--design``, ``simulate``) use it.

JSON format ``absorber_opt.design/1``::

    {"format": "absorber_opt.design/1",
     "units": {"mass": "kg", "stiffness": "N/m", "damping": "N s/m", "frequency": "Hz",
               "ratio": "-"},
     "host": {"mass_kg", "stiffness_N_per_m", "damping_Ns_per_m"} | null,
     "absorbers": [{"mass_kg", "stiffness_N_per_m", "damping_Ns_per_m",
                    "mass_ratio" (only with a host), "damping_ratio", "tuning_hz"}, ...],
     "attachment": {"model": "test_beam" | null, "dof": "w10" | null,
                    "nastran_grid": 1000, "nastran_component": 2,
                    "inerter_to": [null, "w6", ...] (only with a tmdi to a dof)},
     "meta": {...}}

``attachment.model`` names the structural model the design was made for (null for a 1-DOF
host given directly) and ``attachment.dof`` is that model's label of the attachment dof
(null: the model's own attachment dof). Readers refuse unknown top-level keys, and a file
that says it holds a failed solve (``"success": false`` at the top or in ``meta``).

The primary keys of an absorber are mass, stiffness and damping; the derived ones
(``mass_ratio``, ``damping_ratio`` = c/(2 m omega_a), ``tuning_hz``) are written for
people and, when present, must agree with the primary ones on reading (a hand edit of a
derived value alone is refused rather than silently ignored).

The NASTRAN deck is an INCLUDE file of bulk data only (no ``BEGIN BULK``/``ENDDATA``),
in small-field format (8-character fields) except for a card whose numbers would lose
more than 1e-5 relative in 8 characters, which is written in large-field format
(16-character fields). See [`bdf_text`][] for the cards. Viscous CDAMP2 dampers act in
frequency response (SOL 108/111; SOL 111 treats them as non-modal damping) and are ignored
by real eigenvalue analysis (SOL 103).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from absorber_opt.absorber import Absorber, Host
from absorber_opt.errors import InputError
from absorber_opt.io.bulk_data import _card, link_cards, nastran_real, parse_nastran_real
from absorber_opt.io.files import atomic_dir, write_text_atomic
from absorber_opt.io.limits import MAX_ABSORBERS

__all__ = [
    "FORMAT",
    "DesignFile",
    "bdf_text",
    "design_dict",
    "nastran_attachments",
    "nastran_refusal",
    "nastran_real",
    "parse_nastran_real",
    "read_design",
    "write_bdf",
    "write_design",
]

FORMAT = "absorber_opt.design/1"
UNITS = {"mass": "kg", "stiffness": "N/m", "damping": "N s/m", "frequency": "Hz", "ratio": "-"}
# Unit of each key, for the TOML comments and the CSV header.
_KEY_UNITS = {
    "mass_kg": "kg",
    "stiffness_N_per_m": "N/m",
    "damping_Ns_per_m": "N s/m",
    "mass_ratio": "-",
    "damping_ratio": "-",
    "tuning_hz": "Hz",
    "device": "",
    "inertance_kg": "kg",
    "inertance_ratio": "-",
    "loss_factor": "-",
    "flywheel_mass_kg": "kg",
}
_ABSORBER_KEYS = list(_KEY_UNITS)
_TOP_KEYS = ("format", "units", "host", "absorbers", "attachment", "meta")

DEFAULT_ATTACHMENT_GRID = 1000
_BDF_HEADER = (
    "$ absorber_opt absorber design: NASTRAN bulk-data INCLUDE file (no BEGIN BULK/ENDDATA).",
    "$ Use: INCLUDE 'design.bdf' inside the BULK DATA section of your model.",
    "$ Units: SI (kg, m, N/m, N s/m). A model in other units needs these values converted.",
)
DEFAULT_COMPONENT = 2
DEFAULT_ID_START = 9_000_000
_MAX_ID = 99_999_999  # 8 digits: what an 8-character field holds


@dataclass(frozen=True)
class DesignFile:
    """A design read back by [`read_design`][].

    Attributes
    ----------
    host : Host or None
        The 1-DOF design host (kg, N/m, N s/m); None when the file has none (``"host": null``).
    absorbers : tuple of Absorber
        The absorbers (kg, N/m, N s/m), in the file's order.
    attachment_dof : str or None
        The model's label of the attachment dof (``"w10"``); None: the model's own
        attachment dof.
    meta : dict of str to Any
        The free-form ``"meta"`` object as written (objective, solver, ...); empty if absent.
    model : str or None
        Name of the structural model the design was made for; None for a 1-DOF host given
        directly.
    attachment_dofs : tuple of str
        Each absorber's own attachment dof label, one per absorber, for a design on a modal
        host; empty when all share ``attachment_dof``.
    inerter_to : tuple of str or None
        Per absorber, the dof label its ``tmdi`` inerter ends at (None: to ground); empty
        when no inerter ends at a dof.
    """

    host: Host | None
    absorbers: tuple[Absorber, ...]
    attachment_dof: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    model: str | None = None
    attachment_dofs: tuple[str, ...] = ()
    inerter_to: tuple[str | None, ...] = ()


# --------------------------------------------------------------------------- JSON form
def design_dict(
    host: Host | None,
    absorbers: Sequence[Absorber],
    meta: dict | None = None,
    attachment_dof: str | None = None,
    *,
    model: str | None = None,
    attachment_grid: int = DEFAULT_ATTACHMENT_GRID,
    component: int = DEFAULT_COMPONENT,
    inerter_to: Sequence[str | None] | None = None,
) -> dict[str, Any]:
    """The JSON-ready dictionary of a design (format ``absorber_opt.design/1``).

    Parameters
    ----------
    host : Host or None
        The 1-DOF design host (kg, N/m, N s/m); None when the design has none. With a host
        each absorber also gets its ``mass_ratio``.
    absorbers : sequence of Absorber
        The absorbers (kg, N/m, N s/m).
    meta : dict, optional
        Free-form information kept under ``"meta"`` (objective, solver, ...).
    attachment_dof : str or sequence of str, optional
        The model's label of the attachment dof (``"w10"``), or one label per absorber for
        a design on a modal host; None: the model's own attachment dof.
    model : str, optional
        Name of the structural model the design was made for.
    attachment_grid : int, optional
        NASTRAN id of the attachment grid (the first of them with per-absorber dofs).
    component : int, optional
        NASTRAN component (1 to 3, T1 to T3) of the absorbers' axis.
    inerter_to : sequence of str or None, optional
        Per absorber, the dof label a ``tmdi``'s inerter ends at (None: to ground).

    Returns
    -------
    dict
        ``format``, ``units``, ``host``, ``absorbers``, ``attachment`` and ``meta``, as the
        module docstring shows; with per-absorber dofs ``attachment`` also holds ``dofs``,
        ``nastran_grids`` and ``nastran_components``, and with an inerter to a dof
        ``inerter_to``. ``meta.nastran`` says why a design has no NASTRAN include.

    Raises
    ------
    InputError
        An empty or non-string label, a dof count other than the absorbers', or a dof on
        a rotation.
    """
    if isinstance(attachment_dof, str) or attachment_dof is None:
        _check_label("attachment_dof", attachment_dof)
    _check_label("model", model)
    host_mass = host.mass if host is not None else None
    each = _each_at(attachment_dof, len(absorbers))
    if each:
        attachment_dof = each["dofs"][0]
        placed = nastran_attachments(each["dofs"], attachment_grid, component)
        each |= {
            "nastran_grids": [g for g, _, _ in placed],
            "nastran_components": [c for _, c, _ in placed],
        }
    to = _inerter_ends(absorbers, inerter_to)
    refusal = nastran_refusal(absorbers, to)
    return {
        "format": FORMAT,
        "units": dict(UNITS),
        "host": None if host is None else host.as_dict(),
        "absorbers": [_ordered(a.as_dict(host_mass)) for a in absorbers],
        "attachment": {
            "model": model,
            "dof": attachment_dof,
            "nastran_grid": attachment_grid,
            "nastran_component": component,
        }
        | each
        | ({"inerter_to": to} if to else {}),
        "meta": dict(meta or {}) | ({"nastran": f"no design.bdf: {refusal}"} if refusal else {}),
    }


def _inerter_ends(absorbers: Sequence[Absorber], inerter_to) -> list[str | None]:
    """Each absorber's inerter end (a dof label or None), or [] when none has one."""
    if inerter_to is None or all(t is None for t in inerter_to):
        return []
    to = list(inerter_to)
    if len(to) != len(absorbers):
        raise InputError(
            f"design export: inerter_to: {len(to)} ends for {len(absorbers)} absorbers"
        )
    for i, (a, t) in enumerate(zip(absorbers, to, strict=True)):
        _check_label("inerter_to", t)
        if t is not None and a.device != "tmdi":
            raise InputError(f"design export: inerter_to: absorber {i} is a {a.device}, not a tmdi")
    return to


def nastran_refusal(
    absorbers: Sequence[Absorber], inerter_to: Sequence[str | None] = ()
) -> str | None:
    """Why no NASTRAN include can hold the design, or None if every absorber has cards.

    Parameters
    ----------
    absorbers : sequence of Absorber
        The absorbers.
    inerter_to : sequence of str or None, optional
        Per absorber, the dof its ``tmdi`` inerter ends at (None: to ground).

    Returns
    -------
    str or None
        One line naming the first absorber NASTRAN has no element for.
    """
    from absorber_opt.devices import nastran_mapping

    for i, a in enumerate(absorbers):
        try:
            nastran_mapping(a, i < len(inerter_to) and inerter_to[i] is not None)
        except ValueError as exc:
            return f"absorber {i}: {exc}"
    return None


def _each_at(attachment_dof, n: int) -> dict:
    """A sequence of dofs (one per absorber, e.g. a modal design): ``dof`` is the first,
    ``dofs`` lists each absorber's own point."""
    if attachment_dof is None or isinstance(attachment_dof, str):
        return {}
    dofs = [str(d) for d in attachment_dof]
    if len(dofs) != n:
        raise InputError(f"design export: attachment: {len(dofs)} dofs for {n} absorbers")
    return {"dofs": dofs}


def _check_label(name: str, v: object) -> None:
    # a dof index would be ambiguous once the model is re-discretised: labels only
    if v is not None and (not isinstance(v, str) or not v):
        raise InputError(f"design export: {name}: must be a non-empty label or None, got {v!r}")


def _ordered(d: dict[str, float | str]) -> dict[str, float | str]:
    return {k: d[k] for k in _ABSORBER_KEYS if k in d}


# --------------------------------------------------------------------------- writing
def _design_texts(
    data: dict,
    absorbers: Sequence[Absorber],
    host: Host | None,
    attachment_grid: int,
    component: int,
    position_m: Sequence[float],
    id_start: int,
) -> dict[str, str]:
    """The texts of the four design files, by file name.

    Parameters
    ----------
    data
        the design's JSON object (``design_dict``)
    absorbers, host
        the design (kg, N/m, N s/m)
    attachment_grid, component, position_m, id_start
        NASTRAN deck options, see ``bdf_text`` (position in m)

    Returns
    -------
    dict
        file name -> its text, in the order json, toml, csv, bdf (no bdf for a design
        NASTRAN cannot hold: its ``meta.nastran`` says why)
    """
    texts = {
        "design.json": json.dumps(data, indent=2, allow_nan=False) + "\n",
        "design.toml": _toml_text(data),
        "design.csv": _csv_text(data),
    }
    att = data["attachment"]
    to = att.get("inerter_to") or None
    if nastran_refusal(absorbers, to or ()) is not None:
        return texts
    at = att.get("dofs")
    if to is not None and at is None:  # an inerter's end is a grid: every point is one
        at = [att["dof"] or "attachment"] * len(absorbers)
    return texts | {
        "design.bdf": bdf_text(
            absorbers,
            host=host,
            attachment_grid=attachment_grid,
            component=component,
            position_m=position_m,
            id_start=id_start,
            at=at,
            inerter_to=to,
        ),
    }


def write_design(
    out_dir: str | os.PathLike,
    host: Host | None,
    absorbers: Sequence[Absorber],
    meta: dict | None = None,
    attachment_dof: str | None = None,
    *,
    model: str | None = None,
    attachment_grid: int = DEFAULT_ATTACHMENT_GRID,
    component: int = DEFAULT_COMPONENT,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
    id_start: int = DEFAULT_ID_START,
    extra_files: Any = None,
    inerter_to: Sequence[str | None] | None = None,
) -> list[Path]:
    """Write ``design.json``, ``design.toml``, ``design.csv`` and ``design.bdf`` atomically.

    Parameters
    ----------
    out_dir : path
        Output folder: new, empty or an earlier export (a folder holding other files is
        refused). It is replaced as one unit: a reader, or a kill at any moment, sees the
        complete old export or the complete new one. A second writer of the same folder is
        refused while the first holds it (see [`absorber_opt.io.files.atomic_dir`][]).
    host : Host or None
        The 1-DOF host the design was made for (gives the mass ratios), or None.
    absorbers : sequence of Absorber
        The absorbers (kg, N/m, N s/m).
    meta : dict, optional
        JSON-serialisable information (study, objective, solver ...), copied as is.
    attachment_dof : str, sequence of str or None
        The model's label of the dof the absorbers attach to (e.g. ``"w10"``; None: the
        model's own attachment dof), or one label per absorber (a modal design, e.g.
        ``["n24.uy", "n24.uz"]``): written as ``attachment.dofs`` with each absorber's
        NASTRAN grid and component, and each absorber attached there in the deck.
    model : str or None
        Name of the structural model the design was made for (None: a 1-DOF host).
    attachment_grid, component, position_m, id_start
        NASTRAN deck options, see [`bdf_text`][].
    extra_files : callable, optional
        ``extra_files(folder) -> list of Path``: more files written into the folder being
        built, so that they arrive in the same unit (e.g. an imported model's own deck).
    inerter_to : sequence of str or None, optional
        Per absorber, the dof label a ``tmdi``'s inerter ends at (None: to ground).

    Returns
    -------
    list of Path
        The files written, in the order json, toml, csv, bdf (no bdf for a device NASTRAN
        has no element for: [`nastran_refusal`][]).
    """
    if len(absorbers) == 0:
        raise InputError("design export: absorbers: no absorber to export")
    data = design_dict(
        host,
        absorbers,
        meta,
        attachment_dof,
        model=model,
        attachment_grid=attachment_grid,
        component=component,
        inerter_to=inerter_to,
    )
    # Build every text first: a bad option fails before anything is written.
    texts = _design_texts(data, absorbers, host, attachment_grid, component, position_m, id_start)
    out = Path(out_dir)
    names = list(texts)
    with atomic_dir(out, "design export") as tmp:
        for name, text in texts.items():
            write_text_atomic(tmp / name, text)
        if extra_files is not None:
            names += [Path(f).name for f in extra_files(tmp)]
    return [out / name for name in names]


# --------------------------------------------------------------------------- TOML
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: Any) -> str:
    k = str(k)  # as json.dumps does with non-string keys
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form; 'inf'/'nan' are TOML too
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list | tuple) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _toml_table(lines: list[str], path: str, d: dict[str, Any]) -> None:
    """Scalars of ``d`` first, then its sub-tables, then its arrays of tables (TOML order)."""
    for k, v in d.items():
        if isinstance(v, dict) or _is_table_array(v):
            continue
        if v is None:
            lines.append(f"# {_toml_key(k)} = null (TOML has no null)")
            continue
        unit = _KEY_UNITS.get(k)
        lines.append(f"{_toml_key(k)} = {_toml_value(v)}" + (f"  # {unit}" if unit else ""))
    for k, v in d.items():
        if isinstance(v, dict):
            sub = f"{path}.{_toml_key(k)}" if path else _toml_key(k)
            lines += ["", f"[{sub}]"]
            _toml_table(lines, sub, v)
    for k, v in d.items():
        if _is_table_array(v):
            sub = f"{path}.{_toml_key(k)}" if path else _toml_key(k)
            for item in v:
                lines += ["", f"[[{sub}]]"]
                _toml_table(lines, sub, item)


def toml_text(data: dict[str, Any], comments: Sequence[str] = ()) -> str:
    """A TOML document of nested dicts (numbers, strings, lists, tables, arrays of tables).

    Parameters
    ----------
    data : dict
        The document's top-level table.
    comments : sequence of str, optional
        Comment lines written first (without the ``#``).

    Returns
    -------
    str
        The document, ending in a newline.
    """
    lines = [f"# {c}" for c in comments]
    _toml_table(lines, "", data)
    return "\n".join(lines) + "\n"


def _toml_text(data: dict[str, Any]) -> str:
    lines = [
        f"# Absorber design, format {FORMAT}, written by absorber_opt.",
        "# SI units: mass kg, stiffness N/m, damping N s/m, frequency Hz; ratios are",
        "# dimensionless (damping_ratio = c / (2 m omega_a), the absorber's own).",
        "# design.json holds the same content and is the file the commands read back.",
    ]
    if data["host"] is None:
        lines.append("# host: none given (no mass ratios)")
    _toml_table(lines, "", data)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- CSV
_CSV_COLUMNS = [
    ("mass_kg", "mass [kg]"),
    ("stiffness_N_per_m", "stiffness [N/m]"),
    ("damping_Ns_per_m", "damping [N s/m]"),
    ("mass_ratio", "mass ratio [-]"),
    ("damping_ratio", "damping ratio [-]"),
    ("tuning_hz", "tuning [Hz]"),
]


_CSV_DEVICE_COLUMNS = [
    ("device", "device"),
    ("inertance_kg", "inertance [kg]"),
    ("loss_factor", "loss factor [-]"),
    ("flywheel_mass_kg", "flywheel mass [kg]"),
]


def _csv_text(data: dict[str, Any]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = list(_CSV_COLUMNS)
    if any("device" in a for a in data["absorbers"]):  # a TMD design keeps its columns
        cols += _CSV_DEVICE_COLUMNS
    w.writerow(["absorber"] + [h for _, h in cols])
    for i, a in enumerate(data["absorbers"], start=1):
        w.writerow([i] + [_csv_cell(a.get(k, "tmd" if k == "device" else "")) for k, _ in cols])
    return buf.getvalue()


def _csv_cell(v: Any) -> str:
    return v if isinstance(v, str) else repr(v)


# --------------------------------------------------------------------------- NASTRAN deck
def _check_bdf_ids(n_absorbers: int, attachment_grid: int, component: int, id_start: int) -> None:
    """Raise InputError unless the component and the card ids of a BDF export are valid.

    Parameters
    ----------
    n_absorbers
        absorbers exported
    attachment_grid
        the user's model's attachment grid id
    component
        absorber axis, 1..3 (T1-T3)
    id_start
        first absorber id offset
    """
    if isinstance(component, bool) or component not in (1, 2, 3):
        raise InputError(f"NASTRAN export: component: must be 1, 2 or 3 (T1-T3), got {component!r}")
    if isinstance(attachment_grid, bool) or not (
        isinstance(attachment_grid, int) and 0 < attachment_grid <= _MAX_ID
    ):
        raise InputError(
            f"NASTRAN export: attachment_grid: must be an integer 1..{_MAX_ID}, "
            f"got {attachment_grid!r}"
        )
    last = id_start + 10 * n_absorbers + 6
    if not (isinstance(id_start, int) and id_start >= 0 and last <= _MAX_ID):
        raise InputError(f"NASTRAN export: id_start: ids must stay within 1..{_MAX_ID}")
    if id_start < attachment_grid <= last:
        raise InputError(
            f"NASTRAN export: attachment_grid: {attachment_grid} collides with the absorber ids "
            f"{id_start + 11}..{last}"
        )


def _bdf_shared_cards(
    i: int,
    a: Absorber,
    host: Host | None,
    attachment_grid: int,
    component: int,
    xyz: tuple[float, float, float],
    ps: str,
    id_start: int,
) -> list[str]:
    """Comment and bulk-data lines of absorber ``i`` on the shared attachment grid.

    Parameters
    ----------
    i
        absorber number, 1, 2, ...
    a
        the absorber (SI units)
    host
        the design host, for the mass ratio comment, or None
    attachment_grid
        the user's model's attachment grid id
    component
        absorber axis, 1..3
    xyz
        position of the absorber's grids, m
    ps
        the mass grid's permanent single-point constraints
    id_start
        first absorber id offset

    Returns
    -------
    list of str
        the lines, without line ends
    """
    x, y, z = xyz
    b = id_start + 10 * i
    g_mass, g_conn = b + 1, b + 2
    ratio = f", mass ratio {a.mass / host.mass:.6g}" if host is not None else ""
    mass, ge, damper, inerter = _nastran(i, a)
    return [
        "$",
        f"$ Absorber {i}: m = {a.mass:.6g} kg, k = {a.stiffness:.6g} N/m, "
        f"c = {a.damping:.6g} N s/m",
        f"$   tuning {a.tuning_hz:.6g} Hz, damping ratio {a.damping_ratio:.6g}{ratio}",
        *_device_comment(a, inerter),
        _card("GRID", [g_mass, None, x, y, z, None, ps]),
        _card("GRID", [g_conn, None, x, y, z]),
        _card("CONM2", [b + 1, g_mass, None, mass]),
        *link_cards(
            (b + 2, b + 3, b + 5, b + 6),
            (g_mass, component),
            (g_conn, component),
            (a.stiffness, a.damping, a.inertance),
            ge,
            damper,
            inerter,
        ),
        _card("RBE2", [b + 4, attachment_grid, "123456", g_conn]),
    ]


def _ends(n: int, inerter_to, at) -> list:
    """Each absorber's inerter end (a dof label or None), checked against ``at``."""
    to = list(inerter_to) if inerter_to is not None else [None] * n
    if len(to) != n:
        raise InputError(f"NASTRAN export: inerter_to: {len(to)} ends for {n} absorbers")
    if at is None and any(t is not None for t in to):
        raise InputError("NASTRAN export: inerter_to: needs each absorber's own dof (at)")
    return to


def _shared_header(attachment_grid: int, component: int, id_start: int, host) -> list[str]:
    """The comment lines of [`bdf_text`][]'s deck on one shared attachment grid."""
    lines = [
        *_BDF_HEADER,
        f"$ ATTACHMENT GRID {attachment_grid} IS NOT DEFINED HERE: renumber it in the RBE2 cards",
        "$ to your model's attachment grid (or re-export with another attachment grid id).",
        f"$ Absorber axis: component {component} (basic system); other components of the mass",
        "$ grids are held by GRID PS. Connection grids follow the attachment grid by RBE2 123456.",
        f"$ Ids: absorber i uses grids and elements {id_start}+10i+1 .. {id_start}+10i+6.",
    ]
    if host is not None:
        lines.append(
            f"$ Design host (1-DOF): mass {host.mass:.6g} kg, stiffness {host.stiffness:.6g} N/m,"
            f" damping {host.damping:.6g} N s/m"
        )
    return lines


def bdf_text(
    absorbers: Sequence[Absorber],
    *,
    host: Host | None = None,
    attachment_grid: int = DEFAULT_ATTACHMENT_GRID,
    component: int = DEFAULT_COMPONENT,
    position_m: Sequence[float] = (0.0, 0.0, 0.0),
    id_start: int = DEFAULT_ID_START,
    at: Sequence[str] | None = None,
    inerter_to: Sequence[str | None] | None = None,
) -> str:
    """NASTRAN bulk-data INCLUDE file of the absorbers (SI units).

    For absorber ``i`` (1, 2, ...) with ``b = id_start + 10 i``:

    - ``GRID b+1`` the absorber mass point and ``GRID b+2`` the connection point, both at
      ``position_m`` (which should be the attachment grid's location, so the rigid link
      has no lever arm). The mass grid has PS (permanent single-point constraint) on every
      component except ``component``: it moves only along the absorber's axis, as in the
      1-DOF design model, and its unloaded components cannot make K singular. PS needs no
      SPC selection in case control.
    - ``CONM2 b+1`` the absorber mass (kg) on the mass grid.
    - ``CELAS2 b+2`` the spring (N/m) and ``CDAMP2 b+3`` the viscous damper (N s/m)
      between component ``component`` of the mass and connection grids (self-contained:
      no PELAS/PDAMP property ids to collide with the model's).
    - ``RBE2 b+4``: the attachment grid (independent) rigidly drives all six components
      (123456) of the connection grid, the thesis's "rigid links with all six degrees of
      freedom fixed" (Sec. 4.2.5.1).
    - an inerter ``b`` (kg) between two dofs is ``CMASS2 b+5`` (mass matrix ``b [[1, -1],
      [-1, 1]]``): ``parallel`` from the mass grid to the connection grid; ``series`` from
      ``SPOINT b+6`` (``CDAMP2 b+3`` runs to it from the mass grid; ``SPCOFF1`` keeps
      AUTOSPC off it) to the connection grid; a ``tmdi`` with ``inerter_to`` from the mass
      grid to that dof's grid. A grounded ``tmdi``'s inerter is in its CONM2 (``m + b``).

    Parameters
    ----------
    absorbers : sequence of Absorber
        The absorbers, in SI (kg, N/m, N s/m), written as they are.
    host : Host, optional
        The 1-DOF design host, named in a comment line.
    attachment_grid : int, optional
        The model's attachment grid id (the first point's with ``at``). It is NOT defined
        here: it belongs to the user's model, and must be renumbered to that grid.
    component : int, optional
        The absorbers' axis, 1, 2 or 3 (T1 to T3) in the basic system (CD blank; 2 is the
        lateral direction of the thesis's tail boom); with ``at``, for labels without ux/uy/uz.
    position_m : sequence of float, optional
        ``(x, y, z)`` of the absorber grids [m], the attachment grid's location.
    id_start : int, optional
        Offset of the absorbers' grid and element ids.
    at : sequence of str, optional
        One dof label per absorber (a design on a modal host): each absorber then sits at
        its own point and direction, see [`nastran_attachments`][]: ``GRID b+1`` (its
        mass, PS on every component but its direction ``c``), ``CONM2 b+1``, and ``CELAS2
        b+2`` / ``CDAMP2 b+3`` from component ``c`` of the mass grid straight to component
        ``c`` of its attachment grid (a scalar spring and damper: no lever arm, whatever
        the grids' positions). Without ``at``, all absorbers share ``attachment_grid``.
    inerter_to : sequence of str or None, optional
        Per absorber, the dof label its ``tmdi`` inerter ends at (None: to ground); needs
        ``at``. Those points get grid ids after the attachment points' (the deck lists
        them).

    Returns
    -------
    str
        The include's comment header and cards, newline-terminated.
    """
    _check_bdf_ids(len(absorbers), attachment_grid, component, id_start)
    to = _ends(len(absorbers), inerter_to, at)
    if at is not None:
        return _bdf_each(
            absorbers, host, (attachment_grid, component), position_m, id_start, at, to
        )
    x, y, z = (float(v) for v in position_m)
    ps = "".join(c for c in "123456" if c != str(component))
    lines = _shared_header(attachment_grid, component, id_start, host)
    for i, a in enumerate(absorbers, start=1):
        lines += _bdf_shared_cards(i, a, host, attachment_grid, component, (x, y, z), ps, id_start)
    return "\n".join(lines) + "\n"


_TRANSLATION = {"ux": 1, "uy": 2, "uz": 3}
_ROTATION = ("rx", "ry", "rz")


def nastran_attachments(
    dofs: Sequence[str],
    attachment_grid: int = DEFAULT_ATTACHMENT_GRID,
    component: int = DEFAULT_COMPONENT,
) -> list[tuple[int, int, str]]:
    """Each absorber's NASTRAN attachment ``(grid, component, point)`` from its dof label.

    The point is the label before its last ``"."`` (``"n24.uy"`` and ``"n24.uz"`` are one
    point, ``"n24"``), or the whole label when it has none (``"w10"``). Points are numbered
    ``attachment_grid``, ``attachment_grid + 1``, ... in order of first appearance (the
    model's grids are not known here: the deck says which to renumber). The component is
    the label's translation (``ux, uy, uz`` -> 1, 2, 3), else ``component``; an absorber on
    a rotation (``rx, ry, rz``) is refused.

    Parameters
    ----------
    dofs : sequence of str
        One dof label per absorber.
    attachment_grid : int, optional
        The grid id of the first point.
    component : int, optional
        The component (1 to 3) of a label without a translation suffix.

    Returns
    -------
    list of (int, int, str)
        Per absorber, its grid id, component and point name.

    Raises
    ------
    InputError
        If a label is a rotation.
    """
    grids: dict[str, int] = {}
    out = []
    for d in dofs:
        point, _, q = d.rpartition(".") if "." in d else (d, "", "")
        if q in _ROTATION:
            raise InputError(
                f"NASTRAN export: attachment: {d!r} is a rotation; "
                "an absorber acts along a translation"
            )
        g = grids.setdefault(point, attachment_grid + len(grids))
        out.append((g, _TRANSLATION.get(q, component), point))
    return out


def _bdf_each(absorbers, host, where, position_m, id_start, at, to) -> str:
    """[`bdf_text`][] with each absorber at its own grid and component (``at``), and a
    ``tmdi``'s inerter to the grid of its ``to`` dof; ``where`` is ``(attachment_grid,
    component)``."""
    attachment_grid, component = where
    if len(at) != len(absorbers):
        raise InputError(
            f"NASTRAN export: attachment: {len(at)} dofs for {len(absorbers)} absorbers"
        )
    ends = [t for t in to if t is not None]  # numbered after the attachment points
    placed_all = nastran_attachments(list(at) + ends, attachment_grid, component)
    placed, end_of = placed_all[: len(at)], dict(zip(ends, placed_all[len(at) :], strict=True))
    top_grid = max(g for g, _, _ in placed_all)
    last = id_start + 10 * len(absorbers) + 6
    if top_grid > _MAX_ID:
        raise InputError(f"NASTRAN export: attachment_grid: ids must stay within 1..{_MAX_ID}")
    if id_start < top_grid and attachment_grid <= last:
        raise InputError(
            f"NASTRAN export: attachment_grid: {attachment_grid}..{top_grid} collide with the "
            f"absorber ids {id_start + 11}..{last}"
        )
    x, y, z = (float(v) for v in position_m)
    points = {g: p for g, _, p in placed_all}
    lines = [
        *_BDF_HEADER,
        "$ Each absorber acts along one component (basic system) of its attachment grid;",
        "$ THE ATTACHMENT GRIDS ARE NOT DEFINED HERE: renumber them in the CELAS2/CDAMP2",
        "$ (and CMASS2) cards to your model's grids:",
        *[f"$   GRID {g} = point {p} of the design model" for g, p in points.items()],
        f"$ Ids: absorber i uses grid and elements {id_start}+10i+1 .. {id_start}+10i+6.",
    ]
    for i, (a, (g, c, _), dof, t) in enumerate(zip(absorbers, placed, at, to, strict=True), 1):
        b = id_start + 10 * i
        ps = "".join(q for q in "123456" if q != str(c))
        ratio = f", mass ratio {a.mass / host.mass:.6g}" if host is not None else ""
        mass, ge, damper, inerter = _nastran(i, a, t is not None)
        lines += [
            "$",
            f"$ Absorber {i} at {dof} (grid {g}, component {c}): m = {a.mass:.6g} kg, "
            f"k = {a.stiffness:.6g} N/m, c = {a.damping:.6g} N s/m",
            f"$   tuning {a.tuning_hz:.6g} Hz, damping ratio {a.damping_ratio:.6g}{ratio}",
            *_device_comment(a, inerter, t),
            _card("GRID", [b + 1, None, x, y, z, None, ps]),
            _card("CONM2", [b + 1, b + 1, None, mass]),
            *link_cards(
                (b + 2, b + 3, b + 5, b + 6),
                (b + 1, c),
                (g, c),
                (a.stiffness, a.damping, a.inertance),
                ge,
                damper,
                inerter,
                end_of[t][:2] if t is not None else None,
            ),
        ]
    return "\n".join(lines) + "\n"


def _nastran(i: int, a: Absorber, to_dof: bool = False) -> tuple:
    """[`absorber_opt.devices.nastran_mapping`][] of absorber ``i`` (``to_dof``: its
    inerter ends at a dof), or its refusal as an InputError."""
    from absorber_opt.devices import nastran_mapping

    try:
        mass, ge, damper, inerter = nastran_mapping(a, to_dof)
    except ValueError as exc:
        raise InputError(f"NASTRAN export: absorber {i}: {exc}") from None
    return float(mass), None if ge is None else float(ge), damper, inerter


def _device_comment(a: Absorber, inerter: str | None = None, to: str | None = None) -> list[str]:
    """The deck's comment on a device other than the TMD: what its cards stand for."""
    b = f"inertance {a.inertance:.6g} kg"
    if inerter == "dof":
        return [f"$   tmdi: CMASS2 = {b} from the absorber to {to} (a two-terminal mass)"]
    if inerter == "parallel":
        return [f"$   parallel: CMASS2 = {b} beside the spring and damper (two-terminal mass)"]
    if inerter == "series":
        return [
            f"$   series: CDAMP2 from the absorber to SPOINT z, CMASS2 = {b} from z to the",
            "$   host; z has no stiffness: SOL 103 finds its zero-frequency mode, which a",
            "$   SOL 111 modal basis must keep (EIGRL V1 blank)",
        ]
    if a.device == "tmdi":
        return [f"$   tmdi: CONM2 = m + b ({b} to ground is a grounded mass; weight not m + b)"]
    if a.device == "hysteretic":
        return [
            f"$   hysteretic: CELAS2 GE = loss factor {a.loss_factor:.6g} (frequency "
            "response only), no damper"
        ]
    return []


def write_bdf(path: str | os.PathLike, absorbers: Sequence[Absorber], **options: Any) -> Path:
    """Write [`bdf_text`][] to ``path`` atomically; returns the path.

    Parameters
    ----------
    path : str or os.PathLike
        The include file to write (completely or not at all).
    absorbers : sequence of Absorber
        The absorbers (kg, N/m, N s/m).
    **options
        Passed to [`bdf_text`][]: ``host``, ``attachment_grid``, ``component``,
        ``position_m``, ``id_start``, ``at``.

    Returns
    -------
    Path
        The real path written.
    """
    return write_text_atomic(path, bdf_text(absorbers, **options))


# --------------------------------------------------------------------------- reading
def _fail(path: Path, key: str, msg: str) -> InputError:
    return InputError(f"{path}: {key}: {msg}")


def _positive_number(path: Path, d: dict, key: str, where: str, *, allow_zero: bool) -> float:
    if key not in d:
        raise _fail(path, f"{where}.{key}", "missing required key")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(path, f"{where}.{key}", f"must be a finite number, got {v!r}")
    if allow_zero and v < 0:
        raise _fail(path, f"{where}.{key}", f"must be >= 0, got {v:g}")
    if not allow_zero and v <= 0:
        raise _fail(path, f"{where}.{key}", f"must be > 0, got {v:g}")
    return float(v)


def _check_derived(path: Path, d: dict, where: str, derived: dict[str, float]) -> None:
    for k, expected in derived.items():
        if k not in d:
            continue
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise _fail(path, f"{where}.{k}", f"must be a number, got {v!r}")
        if not math.isclose(v, expected, rel_tol=1e-6, abs_tol=1e-12):
            raise _fail(
                path,
                f"{where}.{k}",
                f"{v:g} disagrees with mass/stiffness/damping ({expected:g}); edit those keys",
            )


def _device_fields(path: Path, a: dict, where: str) -> dict:
    """The device keys of one absorber of a design file (none for a TMD)."""
    from absorber_opt.devices import DEVICES

    name = a.get("device", "tmd")
    if name not in DEVICES:
        raise _fail(path, f"{where}.device", f"must be one of {', '.join(DEVICES)}, got {name!r}")
    keys = {"tmd": (), "hysteretic": ("loss_factor",)}.get(
        name, ("inertance_kg", "flywheel_mass_kg")
    )
    for k in ("inertance_kg", "loss_factor", "flywheel_mass_kg"):
        if k in a and k not in keys:
            raise _fail(path, f"{where}.{k}", f"a {name} absorber has none")
    out = {"device": name} if name != "tmd" else {}
    field_of = {
        "inertance_kg": "inertance",
        "loss_factor": "loss_factor",
        "flywheel_mass_kg": "flywheel_mass",
    }
    for k in keys:
        if k in a or k != "flywheel_mass_kg":
            out[field_of[k]] = _positive_number(path, a, k, where, allow_zero=True)
    return out


def _read_host(p: Path, data: dict) -> Host | None:
    """The validated ``host`` of a design file, or None.

    Parameters
    ----------
    p
        the design file, for messages
    data
        its parsed JSON object

    Returns
    -------
    Host or None
        its host (kg, N/m, N s/m), None when absent or null
    """
    host = None
    h = data.get("host")
    if h is not None:
        if not isinstance(h, dict):
            raise _fail(p, "host", "must be an object or null")
        host = Host(
            _positive_number(p, h, "mass_kg", "host", allow_zero=False),
            _positive_number(p, h, "stiffness_N_per_m", "host", allow_zero=False),
            _positive_number(p, h, "damping_Ns_per_m", "host", allow_zero=True),
        )
    return host


def _read_absorbers(p: Path, data: dict, host: Host | None) -> list[Absorber]:
    """The validated ``absorbers`` of a design file.

    Parameters
    ----------
    p
        the design file, for messages
    data
        its parsed JSON object
    host
        its host, for checking mass ratios, or None

    Returns
    -------
    list of Absorber
        the absorbers (kg, N/m, N s/m), in file order
    """
    if "absorbers" not in data:
        raise _fail(p, "absorbers", "missing required key")
    raw = data["absorbers"]
    if not isinstance(raw, list) or not raw:
        raise _fail(p, "absorbers", "must be a non-empty list of objects")
    if len(raw) > MAX_ABSORBERS:
        raise _fail(p, "absorbers", f"{len(raw)} absorbers; a design holds at most {MAX_ABSORBERS}")
    absorbers = []
    for i, a in enumerate(raw):
        where = f"absorbers[{i}]"
        if not isinstance(a, dict):
            raise _fail(p, where, "must be an object")
        unknown = [k for k in a if k not in _KEY_UNITS]
        if unknown:
            raise _fail(p, f"{where}.{unknown[0]}", "unknown key")
        ab = Absorber(
            _positive_number(p, a, "mass_kg", where, allow_zero=False),
            _positive_number(p, a, "stiffness_N_per_m", where, allow_zero=False),
            _positive_number(p, a, "damping_Ns_per_m", where, allow_zero=True),
            **_device_fields(p, a, where),
        )
        if "mass_ratio" in a and host is None:
            raise _fail(p, f"{where}.mass_ratio", "given without a host")
        derived = ab.as_dict(host.mass if host else None)
        if a.get("device", "tmd") != derived.get("device", "tmd"):
            raise _fail(p, f"{where}.device", "disagrees with the device's keys")
        numbers = {k: float(v) for k, v in derived.items() if k != "device"}
        _check_derived(p, a, where, numbers)
        absorbers.append(ab)
    return absorbers


def read_design(path: str | os.PathLike) -> DesignFile:
    """Read and validate a ``design.json`` written by [`write_design`][].

    Parameters
    ----------
    path : str or os.PathLike
        The ``design.json`` file.

    Returns
    -------
    DesignFile
        Its host, absorbers (kg, N/m, N s/m) and attachment, as written.

    Raises
    ------
    InputError
        One line naming the file and the key: not JSON, wrong ``format``, missing keys,
        non-positive mass or stiffness, negative damping, derived values that disagree.
    """
    p = Path(path)
    data = load_json(p)
    if not isinstance(data, dict):
        raise _fail(p, "format", f"not a design file (expected a JSON object, {FORMAT!r})")
    if data.get("format") != FORMAT:
        raise _fail(p, "format", f"expected {FORMAT!r}, got {data.get('format')!r}")
    refuse_failed(p, data)
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise _fail(p, str(unknown[0]), f"unknown key (known: {', '.join(_TOP_KEYS)})")
    units = data.get("units", UNITS)
    if not isinstance(units, dict):
        raise _fail(p, "units", "must be an object")
    for k, u in units.items():
        if k in UNITS and u != UNITS[k]:
            raise _fail(p, f"units.{k}", f"must be {UNITS[k]!r} (SI), got {u!r}")

    host = _read_host(p, data)
    absorbers = _read_absorbers(p, data, host)

    att = data.get("attachment", {})
    if not isinstance(att, dict):
        raise _fail(p, "attachment", "must be an object")
    labels = {}
    for k in ("model", "dof"):
        v = att.get(k)
        if v is not None and (not isinstance(v, str) or not v):
            raise _fail(p, f"attachment.{k}", f"must be a non-empty string or null, got {v!r}")
        labels[k] = v
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise _fail(p, "meta", "must be an object")
    dofs = att.get("dofs", [])
    if not isinstance(dofs, list) or not all(isinstance(d, str) and d for d in dofs):
        raise _fail(p, "attachment.dofs", "must be a list of dof labels")
    if dofs and len(dofs) != len(absorbers):
        raise _fail(p, "attachment.dofs", f"{len(dofs)} dofs for {len(absorbers)} absorbers")
    return DesignFile(
        host,
        tuple(absorbers),
        labels["dof"],
        meta,
        labels["model"],
        attachment_dofs=tuple(dofs),
        inerter_to=_read_inerter_to(p, att, absorbers),
    )


def _read_inerter_to(p: Path, att: dict, absorbers: list[Absorber]) -> tuple[str | None, ...]:
    """``attachment.inerter_to``: one dof label or null per absorber, labels only on a tmdi."""
    to = att.get("inerter_to", [])
    if not isinstance(to, list) or not all(t is None or (isinstance(t, str) and t) for t in to):
        raise _fail(p, "attachment.inerter_to", "must be a list of dof labels or nulls")
    if to and len(to) != len(absorbers):
        raise _fail(p, "attachment.inerter_to", f"{len(to)} ends for {len(absorbers)} absorbers")
    for i, (t, a) in enumerate(zip(to, absorbers, strict=False)):
        if t is not None and a.device != "tmdi":
            raise _fail(
                p, f"attachment.inerter_to[{i}]", f"absorber {i} is a {a.device}, not a tmdi"
            )
    return tuple(to)


def load_json(p: Path) -> Any:
    """Parse a JSON file; every failure (missing, unreadable, not JSON, nested too deep) is
    one [`InputError`][] naming the file.

    An integer of more than 18 characters is read as a float (inf beyond 1e308), and
    ``NaN`` and ``Infinity`` as floats: the keys' own checks then refuse them by name.

    Parameters
    ----------
    p : Path
        The JSON file (UTF-8).

    Returns
    -------
    Any
        The parsed document (a dict for a design file).
    """
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, not a JSON file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read: {exc}") from None
    try:
        return json.loads(text, parse_int=_parse_int, parse_constant=_parse_constant)
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except RecursionError:
        raise InputError(f"{p}: not a design file: JSON nested too deeply") from None


def _parse_int(text: str) -> int | float:
    """A JSON integer; one too long for any count is read as a float (inf beyond 1e308),
    which the keys' own checks refuse by name; ``int()`` of 5000 digits raised ValueError."""
    return int(text) if len(text) <= 18 else float(text)


def _parse_constant(name: str) -> float:
    """NaN, Infinity, -Infinity (not JSON, but Python writes them) as floats, which the
    keys' own checks refuse by name."""
    return float(name.replace("Infinity", "inf"))


def refuse_failed(p: Path, doc: dict) -> None:
    """Refuse a file that records a failed solve: ``success`` false, at the top or in meta.

    Parameters
    ----------
    p : Path
        The file, named in the message.
    doc : dict
        Its parsed content.

    Raises
    ------
    InputError
        If ``success`` or ``meta.success`` is present and not ``true``.
    """
    meta = doc.get("meta")
    for where, d in (("success", doc), ("meta.success", meta if isinstance(meta, dict) else {})):
        if "success" in d and d["success"] is not True:
            raise _fail(
                p, where, f"is {d['success']!r}: the file holds a failed solve, not a design"
            )
