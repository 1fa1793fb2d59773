"""OpenFAST structural control (StC) input files for a design, through openfast-io.

Each absorber becomes one StC input file (ServoDyn's ``NStCfiles``, ``TStCfiles``,
``SStCfiles`` or ``BStCfiles`` list names it). The files are written by openfast-io's own
writer (``InputWriter_OpenFAST.write_StC``) from the dict its reader returns
(``InputReader_OpenFAST.read_StC``), starting from openfast-io's ``default_StC_vt``;
nothing here formats an StC line by hand. openfast-io is the ``openfast`` extra, imported
only when a file is written or read.

The mapping (also in ``docs/openfast.md``), SI throughout:

- ``dof_mode`` 1 (one independent DOF along ``direction`` X, Y or Z): ``StC_<d>_DOF``
  true, ``StC_<d>_M`` = m (kg), ``StC_<d>_K`` = k (N/m), ``StC_<d>_C`` = c (N s/m); the
  other directions off and zero.
- ``dof_mode`` 2 (omnidirectional in X-Y) and 3 (omnidirectional in X-Y-Z):
  ``StC_Omni_M`` = m and the same k and c in every direction of the mode.
- location: ``StC_P_X/Y/Z`` = ``location_m``, the at-rest position relative to the
  reference origin of the component the StC is mounted on (m).
- stops from the stroke limit: ``StC_<d>_PSP`` = +stroke, ``StC_<d>_NSP`` = -stroke (m) in
  each moving direction, with stop springs ``stop_stiffness_ratio`` times the absorber's
  spring (``KS`` = 100 k by default: the mass on a stop rings at 10 times its tuning) and
  stop dampers at the absorber's own damping ratio (``CS`` = c sqrt(KS / k)).
- gravity preload, where the absorber moves along Z and Z is vertical: ``StC_Z_PreLd`` =
  ``"gravity"`` (OpenFAST offsets the weight with its own gravity) or, with
  ``preload="force"``, the weight m g in N; ``"none"`` otherwise.
- every other key keeps openfast-io's default: no control, no spring table, no TLCD.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from absorber_opt.absorber import Absorber
from absorber_opt.errors import InputError
from absorber_opt.io.files import write_atomic_by_name

EXTRA = "python3 -m pip install 'absorber_opt[openfast]'"
DIRECTIONS = ("X", "Y", "Z")
#: StC_DOF_MODE values that are a mass on springs and dampers, with the directions they move
DOF_MODES = {1: None, 2: ("X", "Y"), 3: ("X", "Y", "Z")}
STOP_STIFFNESS_RATIO = 100.0
STANDARD_GRAVITY_M_S2 = 9.80665
PRELOADS = ("gravity", "force")
# openfast-io resolves an StC file name against the folder of ServoDyn's input file; a
# ServoDyn file of this name in the StC's own folder is assumed (it is never opened)
_SERVODYN = "ServoDyn.dat"


@dataclass(frozen=True)
class StCPlacement:
    """How one absorber sits in OpenFAST.

    Parameters
    ----------
    dof_mode : int
        ``StC_DOF_MODE``: 1 (one DOF along ``direction``), 2 (omnidirectional X-Y) or 3
        (omnidirectional X-Y-Z). 0 and 4-7 (TLCD, prescribed force, DLL force) are not
        mass-spring-damper absorbers and are refused.
    direction : str or None
        ``"X"``, ``"Y"`` or ``"Z"`` of the StC frame for mode 1; None for modes 2 and 3.
    location_m : (3,) floats
        At-rest position relative to the reference origin of the component the StC is
        mounted on (``StC_P_X``, ``StC_P_Y``, ``StC_P_Z``), m.
    """

    dof_mode: int = 1
    direction: str | None = "X"
    location_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def directions(self, where: str) -> tuple[str, ...]:
        """The StC directions this absorber moves in; InputError naming ``where``.

        Parameters
        ----------
        where : str
            What the message names, e.g. ``"OpenFAST StC absorber 1"``.

        Returns
        -------
        tuple of str
            ``(direction,)`` for mode 1, ``("X", "Y")`` for mode 2, ``("X", "Y", "Z")`` for
            mode 3.

        Raises
        ------
        InputError
            An unsupported ``dof_mode``, a direction other than X, Y or Z for mode 1, or a
            direction given for mode 2 or 3 other than the mode's own.
        """
        if self.dof_mode not in DOF_MODES:
            raise InputError(
                f"{where}: StC_DOF_MODE {self.dof_mode} is not supported (1: one DOF along X, "
                "Y or Z; 2: omnidirectional X-Y; 3: omnidirectional X-Y-Z)"
            )
        fixed = DOF_MODES[self.dof_mode]
        if fixed is not None:
            if self.direction not in (None, "".join(fixed)):
                raise InputError(
                    f"{where}: direction: StC_DOF_MODE {self.dof_mode} moves in "
                    f"{'-'.join(fixed)}; give no direction"
                )
            return fixed
        if self.direction not in DIRECTIONS:
            raise InputError(
                f"{where}: direction: {self.direction!r} is not X, Y or Z (StC_DOF_MODE 1)"
            )
        return (self.direction,)


def require_openfast_io() -> tuple[Any, Any, Any]:
    """openfast-io's StC reader and writer classes and its default StC dict.

    Returns
    -------
    reader : type
        ``openfast_io.FAST_reader.InputReader_OpenFAST``.
    writer : type
        ``openfast_io.FAST_writer.InputWriter_OpenFAST``.
    default_vt : callable
        ``openfast_io.StC_defaults.default_StC_vt``, which returns a fresh default StC dict.

    Raises
    ------
    InputError
        If openfast-io (the ``openfast`` extra) is not installed; the message gives the
        install command.
    """
    try:
        from openfast_io.FAST_reader import InputReader_OpenFAST
        from openfast_io.FAST_writer import InputWriter_OpenFAST
        from openfast_io.StC_defaults import default_StC_vt
    except ImportError:
        raise InputError(f"OpenFAST StC files need openfast-io: {EXTRA}") from None
    return InputReader_OpenFAST, InputWriter_OpenFAST, default_StC_vt


def _finite(where: str, key: str, v: float, sign: str = "any") -> float:
    """``v`` as a float that is finite and, by ``sign``, ``"positive"`` or ``"nonnegative"``."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = math.nan
    bad = not math.isfinite(x) or (sign == "positive" and x <= 0.0)
    if bad or (sign == "nonnegative" and x < 0.0):
        need = {"any": "finite", "positive": "positive", "nonnegative": "nonnegative"}[sign]
        raise InputError(f"{where}: {key}: {v!r} is not a {need} number")
    return x


def stc_values(
    absorber: Absorber,
    placement: StCPlacement,
    *,
    stroke_m: float,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    vertical_axis: str | None = "Z",
    preload: str = "gravity",
    stop_stiffness_ratio: float = STOP_STIFFNESS_RATIO,
    where: str = "OpenFAST StC",
) -> dict[str, Any]:
    """The StC entries (openfast-io's ``read_StC`` keys) that carry one absorber's design.

    Parameters
    ----------
    absorber : Absorber
        The absorber: mass [kg], stiffness [N/m] and damping [N s/m].
    placement : StCPlacement
        Its DOF mode, direction and location [m].
    stroke_m : float
        The stroke limit [m]: the stops sit at +stroke and -stroke in each moving direction.
    gravity_m_s2 : float, optional
        Gravitational acceleration [m/s^2], for ``preload="force"``.
    vertical_axis : {"Z", None}, optional
        The StC axis that points up; None (blade StCs) writes no preload.
    preload : {"gravity", "force"}, optional
        How a vertical absorber's weight is offset: the ``"gravity"`` keyword, or m g [N].
    stop_stiffness_ratio : float, optional
        Stop spring stiffness over the absorber's spring stiffness [-].
    where : str, optional
        What messages name (the absorber).

    Returns
    -------
    dict
        ``StC_DOF_MODE``, ``StC_<d>_DOF``, ``StC_P_<d>`` (m), ``StC_<d>_M`` or
        ``StC_Omni_M`` (kg), ``StC_<d>_K`` and ``StC_<d>_KS`` (N/m), ``StC_<d>_C`` and
        ``StC_<d>_CS`` (N s/m), ``StC_<d>_PSP`` / ``StC_<d>_NSP`` (m), ``StC_Z_PreLd``
        (``"gravity"``, ``"none"`` or N); other keys keep openfast-io's defaults.

    Raises
    ------
    InputError
        One line naming ``where`` and the key of a bad value, placement or option.
    """
    moving = placement.directions(where)
    m = _finite(where, "mass_kg", absorber.mass, "positive")
    k = _finite(where, "stiffness_N_per_m", absorber.stiffness, "positive")
    c = _finite(where, "damping_Ns_per_m", absorber.damping, "nonnegative")
    stroke = _finite(where, "stroke_m", stroke_m, "positive")
    ratio = _finite(where, "stop_stiffness_ratio", stop_stiffness_ratio, "positive")
    if len(placement.location_m) != 3:
        raise InputError(f"{where}: location_m: give x, y, z in m")
    loc = [_finite(where, "location_m", v) for v in placement.location_m]
    if vertical_axis not in (None, "Z"):
        raise InputError(
            f"{where}: vertical_axis: {vertical_axis!r}: StC has a gravity preload only along "
            "its Z axis; give 'Z' or none (a blade StC, whose frame turns with the rotor)"
        )
    if preload not in PRELOADS:
        raise InputError(f"{where}: preload: {preload!r} is not one of {', '.join(PRELOADS)}")
    vt: dict[str, Any] = {"Echo": False, "StC_DOF_MODE": placement.dof_mode}
    for d, x in zip(DIRECTIONS, loc, strict=True):
        on = d in moving
        vt[f"StC_{d}_DOF"] = on and placement.dof_mode == 1
        vt[f"StC_P_{d}"] = x
        vt[f"StC_{d}_DSP"] = 0.0
        vt[f"StC_{d}_M"] = m if on and placement.dof_mode == 1 else 0.0
        vt[f"StC_{d}_K"] = k if on else 0.0
        vt[f"StC_{d}_C"] = c if on else 0.0
        vt[f"StC_{d}_PSP"] = stroke if on else 0.0
        vt[f"StC_{d}_NSP"] = -stroke if on else 0.0
        vt[f"StC_{d}_KS"] = ratio * k if on else 0.0
        vt[f"StC_{d}_CS"] = c * math.sqrt(ratio) if on else 0.0  # the absorber's own zeta
    vt["StC_Omni_M"] = m if placement.dof_mode in (2, 3) else 0.0
    vt["StC_Z_PreLd"] = "none"
    if "Z" in moving and vertical_axis == "Z":
        g = _finite(where, "gravity_m_s2", gravity_m_s2, "positive")
        vt["StC_Z_PreLd"] = "gravity" if preload == "gravity" else m * g
    return vt


def _stc_dict(values: dict[str, Any], default_vt: Any) -> dict[str, Any]:
    vt = default_vt()
    vt.pop("StC_XY_M", None)  # the defaults' old name of the writer's StC_Omni_M
    # every mode and control field is set, so that a reader sees no openfast-io placeholder
    vt.update({"StC_CMODE": 0, "StC_CChan": 0, "PrescribedForcesCoord": 1})
    vt.update(values)
    return vt


def write_stc(
    path_or_dir: str | os.PathLike,
    absorbers: Sequence[Absorber],
    placements: Sequence[StCPlacement] | StCPlacement = StCPlacement(),
    *,
    stroke_m: float,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    vertical_axis: str | None = "Z",
    preload: str = "gravity",
    stop_stiffness_ratio: float = STOP_STIFFNESS_RATIO,
    prefix: str = "StC",
) -> list[Path]:
    """Write one OpenFAST StC input file per absorber through openfast-io's writer.

    Parameters
    ----------
    path_or_dir : path
        A folder (it must exist): the files are ``<prefix>_<i>.dat``, i from 1, or, for
        one absorber, a file path ending in ``.dat``. Each file is written completely or
        not at all.
    absorbers : sequence of Absorber
        The design (kg, N/m, N s/m).
    placements : StCPlacement or sequence of StCPlacement
        One for all absorbers or one per absorber: DOF mode, direction and location (m).
    stroke_m : float
        The stroke limit, m: the stops sit at +stroke and -stroke in each moving direction.
    gravity_m_s2 : float
        Gravitational acceleration for ``preload="force"``, m/s^2.
    vertical_axis : {"Z", None}
        The StC axis that points up (Z for nacelle, tower and substructure StCs); None for
        none (blade StCs): no preload is written.
    preload : {"gravity", "force"}
        How the weight of a vertical absorber is offset: OpenFAST's ``"gravity"`` keyword,
        or the weight m g written as a force in N.
    stop_stiffness_ratio : float
        Stop spring stiffness over the absorber's spring stiffness, -.
    prefix : str
        Start of the file names in a folder.

    Returns
    -------
    list of Path
        The files written, in the absorbers' order.
    """
    _, writer_cls, default_vt = require_openfast_io()
    if len(absorbers) == 0:
        raise InputError("OpenFAST StC: absorbers: no absorber to export")
    if isinstance(placements, StCPlacement):
        placements = [placements] * len(absorbers)
    if len(placements) != len(absorbers):
        raise InputError(
            f"OpenFAST StC: placements: {len(placements)} given for {len(absorbers)} absorbers"
        )
    target = Path(path_or_dir)
    if target.suffix.lower() == ".dat":
        if len(absorbers) != 1:
            raise InputError(f"OpenFAST StC: {target}: one file per absorber; name a folder")
        paths = [target]
    else:
        paths = [target / f"{prefix}_{i}.dat" for i in range(1, len(absorbers) + 1)]
    options = dict(
        stroke_m=stroke_m,
        gravity_m_s2=gravity_m_s2,
        vertical_axis=vertical_axis,
        preload=preload,
        stop_stiffness_ratio=stop_stiffness_ratio,
    )
    # every file's values are checked before the first is written
    dicts = [
        _stc_dict(stc_values(a, p, where=f"OpenFAST StC absorber {i}", **options), default_vt)
        for i, (a, p) in enumerate(zip(absorbers, placements, strict=True), start=1)
    ]
    return [_write_one(path, vt, writer_cls) for path, vt in zip(paths, dicts, strict=True)]


def _write_one(path: Path, vt: dict[str, Any], writer_cls: Any) -> Path:
    def write(tmp: str) -> None:
        w = writer_cls()
        w.FAST_runDirectory = os.path.dirname(tmp)
        w.fst_vt = {"Fst": {"ServoFile": _SERVODYN}}
        w.write_StC(vt, os.path.basename(tmp))

    return write_atomic_by_name(path, write, "OpenFAST StC")


def read_stc(path: str | os.PathLike) -> dict[str, Any]:
    """Read an StC input file with openfast-io's reader (``read_StC``); its dict as is.

    Parameters
    ----------
    path : str or os.PathLike
        The StC input file.

    Returns
    -------
    dict
        openfast-io's StC dict (``StC_DOF_MODE``, ``StC_X_M``, ``StC_X_K``, ...), in the
        file's values (SI for a file [`write_stc`][] wrote).

    Raises
    ------
    InputError
        One line naming the file if it is missing or openfast-io cannot read it.
    """
    reader_cls, _, _ = require_openfast_io()
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    reader = reader_cls()
    reader.FAST_directory = str(p.parent)
    reader.fst_vt["Fst"]["ServoFile"] = _SERVODYN
    try:
        return reader.read_StC(p.name)
    except Exception as exc:  # openfast-io raises bare IndexError/ValueError on bad lines
        msg = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError(f"{p}: not a readable OpenFAST StC file: {msg}") from None
