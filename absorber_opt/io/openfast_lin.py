"""A modal host from an OpenFAST linearisation file (``.lin``), read by openfast-io.

OpenFAST with ``Linearize = True`` writes ``dx/dt = A x + B u``, ``y = C x + D u`` about
an operating point. openfast-io's ``FASTLinearizationFile`` reads it (plain text to
numbers: ``str.split``, ``float`` and ``numpy.genfromtxt``; no text of the file is
evaluated). A receptance at one point needs a *collocated pair*: a force input (N) and a
translational displacement output (m) of the same point and direction. For such a pair,
the residue of mode r of ``C (sI - A)^-1 B`` at its pole ``s_r = -zeta_r w_r + i w_dr``
is ``phi_r^2 / (2 i w_dr)``, where ``phi_r`` is the mass-normalised shape at the point
(kg^-1/2); so ``phi_r^2 = 2 i w_dr R_r`` must be real and positive. A residue that is not
(a pair of different points or directions, or non-proportional damping) is refused.
Modes of the same frequency (the two bending planes of a round beam) are one resonance at
the point: their residues add, whichever basis ``eig`` gave them in.

The resulting [`ModalModel`][absorber_opt.modal_model.ModalModel] has one dof, labelled
``g{node}.T{1|2|3}`` from the output's node and direction (X, Y, Z), and one mode per
resonance the pair sees. What is refused, each in one line naming the file: states in the
rotating frame at a rotor speed other than 0 (they need an MBC transform first), states
that are not second order, missing matrices, a pair that is not a force in N/kN and a
displacement in m/mm, no pair, a feedthrough ``D`` at the pair, an unstable or
overdamped pole the pair sees, and a residue that is not real-positive.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from absorber_opt.errors import InputError
from absorber_opt.modal_model import TWO_PI, ModalModel, dof_label

EXTRA = "pip install 'absorber_opt[openfast]'"
#: relative size of the imaginary part of ``2 i w_d R`` that is still "real" (the file's
#: print precision and eig's rounding; OpenFAST single-precision builds write 7 digits)
RESIDUE_TOL = 1e-3
#: eigenvalues closer than this (relative) are one resonance
CLUSTER_RTOL = 1e-6
#: a resonance whose static compliance share is below this is not seen by the pair
SEEN_RTOL = 1e-10
FORCE_UNITS = {"N": 1.0, "kN": 1e3}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
_FORCE = re.compile(r"^(?P<mesh>.*?)\s*(?P<dir>[XYZ]) force, node (?P<node>\d+), (?P<unit>\S+)$")
_DISP = re.compile(
    r"^(?P<mesh>.*?)\s*(?P<dir>[XYZ]) translation displacement, node (?P<node>\d+), "
    r"(?P<unit>\S+)$"
)


#: OpenFAST files that are not a host: mode shapes without modal masses, or no modes
OTHER_OPENFAST_SUFFIXES = (".dat", ".fst", ".out", ".outb")


def refuse_other_openfast(path: str | os.PathLike) -> None:
    """Refuse, in one line, an OpenFAST file other than ``.lin`` given as a model.

    Parameters
    ----------
    path : str or os.PathLike
        The file (ElastoDyn or BModes ``.dat``/``.out``, an ``.fst``, an ``.outb``).

    Raises
    ------
    InputError
        Always: what is supported, and why the rest is not.
    """
    raise InputError(
        f"{Path(path)}: not a model file: of OpenFAST's files only a linearisation .lin "
        "(a force input and a displacement output at the absorber's point) is read; "
        "ElastoDyn/BModes tower mode shapes carry no modal masses, so they define no receptance"
    )


def _reader():
    try:
        from openfast_io.FAST_linearization_reader import FASTLinearizationFile
    except ImportError:
        raise InputError(f"OpenFAST .lin files need openfast-io: {EXTRA}") from None
    return FASTLinearizationFile


class PairError(InputError):
    """No usable collocated pair in a readable file: none, an ambiguous one, or one that
    is not a force and a displacement (``modes`` then lists the modes of A alone)."""


def _read(p: Path) -> dict:
    """openfast-io's reading of ``p``, its errors as one line."""
    cls = _reader()
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    if p.stat().st_size == 0:  # openfast-io's own check names an exception it never defines
        raise InputError(f"{p}: the file is empty")
    try:
        lin = cls(str(p))
    except Exception as exc:  # openfast-io raises bare Exceptions for malformed files
        msg = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        if isinstance(exc, IndexError):  # its matrix reader takes a one-column matrix as 1-D
            msg += (
                " (openfast-io reads no matrix of one column: a file with a single input "
                "or output; linearise with at least two)"
            )
        raise InputError(f"{p}: not a readable OpenFAST linearisation file: {msg}") from None
    if "A" not in lin or "x_info" not in lin:
        raise InputError(f"{p}: no continuous states or no A matrix (truncated, or not a .lin)")
    return lin


def _check_states(p: Path, lin: dict) -> None:
    """Refuse what a modal host cannot be built from: rotating states, other orders."""
    info = lin["x_info"]
    order = set(info["DerivativeOrder"])
    if order != {2}:
        what = "not given (OpenFAST < 3)" if -1 in order else f"{sorted(order)}"
        raise InputError(
            f"{p}: the states' derivative order is {what}: only second-order (structural) "
            "states make normal modes"
        )
    speed = lin.get("RotSpeed")
    rotating = sum(str(r).upper().startswith("T") for r in info["RotatingFrame"])
    if rotating and speed is not None and not float(speed) == 0.0:  # NaN is not at rest
        raise InputError(
            f"{p}: {rotating} states are in the rotating frame at rotor speed {float(speed):g} "
            "rad/s: apply an MBC transform first (or linearise at rotor speed 0)"
        )
    a = np.asarray(lin["A"], float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{p}: the A matrix has non-finite entries")


def _unit(desc: str, table: dict, what: str, p: Path, key: str) -> float:
    unit = desc.rsplit(",", 1)[-1].strip().strip("()")
    if unit not in table:
        raise PairError(
            f"{p}: {key}: {desc!r} is not a {what} in {' or '.join(table)} (unit {unit!r})"
        )
    return table[unit]


def _find(p: Path, descs: list[str], sel, key: str, pattern: re.Pattern, what: str) -> int:
    """0-based index of ``sel`` (a 1-based index or a description) among ``descs``."""
    if isinstance(sel, bool) or not isinstance(sel, (int, str)):
        raise PairError(f"{p}: {key}: give a description (text) or a 1-based index")
    if isinstance(sel, int):
        if not 1 <= sel <= len(descs):
            raise PairError(f"{p}: {key}: index {sel} is not in 1..{len(descs)}")
        i = sel - 1
    else:
        norm = [" ".join(d.split()).lower() for d in descs]
        want = " ".join(sel.split()).lower()
        if want not in norm:
            raise PairError(f"{p}: {key}: no {what} described {sel!r} in the file")
        i = norm.index(want)
    if not pattern.match(descs[i]):
        raise PairError(f"{p}: {key}: {descs[i]!r} is not a {what}")
    return i


def _auto_output(p: Path, udesc: list[str], ydesc: list[str], iu: int) -> int:
    """The displacement output collocated with force input ``iu`` where the descriptions
    make it unambiguous: one motion mesh with that direction, and either as many nodes as
    the load mesh (node N with node N) or the load's last node (both meshes' last nodes,
    BeamDyn's tip)."""
    f = _FORCE.match(udesc[iu])
    loads = [m for m in map(_FORCE.match, udesc) if m and m["mesh"] == f["mesh"]]
    n_in = max(int(m["node"]) for m in loads if m["dir"] == f["dir"])
    disp = [(j, m) for j, m in enumerate(map(_DISP.match, ydesc)) if m and m["dir"] == f["dir"]]
    meshes = {m["mesh"] for _, m in disp}
    if len(meshes) != 1:
        found = "no" if not meshes else f"{len(meshes)}"
        raise PairError(
            f"{p}: lin_output: {found} displacement outputs in {f['dir']} to pair with "
            f"{udesc[iu]!r}: name the output (its description or 1-based row)"
        )
    n_out = max(int(m["node"]) for _, m in disp)
    node = int(f["node"])
    if n_out != n_in and node != n_in:
        raise PairError(
            f"{p}: lin_output: the load mesh has {n_in} nodes and the motion mesh {n_out}: "
            f"which output is at {udesc[iu]!r} is not known; name it"
        )
    target = node if n_out == n_in else n_out
    return next(j for j, m in disp if int(m["node"]) == target)


def collocated_pair(path, lin: dict, lin_input=None, lin_output=None) -> tuple[int, int]:
    """The (input, output) indices (0-based) of the pair ``lin_input``/``lin_output``.

    Parameters
    ----------
    path : str or os.PathLike
        The file (for messages).
    lin : dict
        openfast-io's reading of it.
    lin_input, lin_output : str or int, optional
        The force input and the displacement output, each by its description text
        (whitespace and case ignored) or its 1-based column/row in the file. Without
        ``lin_output`` the output is paired automatically where the descriptions make it
        unambiguous; without ``lin_input`` the file must hold exactly one force input.

    Returns
    -------
    tuple of int
        The input's and the output's 0-based indices.

    Raises
    ------
    InputError
        No such pair, an ambiguous one, or a pair that is not force and displacement.
    """
    p = Path(path)
    udesc = list(lin.get("u_info", {}).get("Description", []))
    ydesc = list(lin.get("y_info", {}).get("Description", []))
    if not udesc or not ydesc or "B" not in lin or "C" not in lin:
        raise InputError(
            f"{p}: no inputs or outputs (B, C): linearise with LinInputs = 2 and LinOutputs = 2"
        )
    if lin_input is None:
        forces = [i for i, d in enumerate(udesc) if _FORCE.match(d)]
        if not forces:  # e.g. an ElastoDyn file: moments and commands only; naming none helps
            raise PairError(
                f"{p}: lin_input: no force input at a displacement output (none of the "
                f"{len(udesc)} inputs is '<X|Y|Z> force, node <n>, N'): no collocated pair, "
                "so no receptance; linearise with a point load at the absorber's point"
            )
        if len(forces) != 1:
            raise PairError(
                f"{p}: lin_input: {len(forces)} force inputs in the file: name one "
                "(its description, e.g. 'PointLoad X force, node 9, N', or 1-based column)"
            )
        lin_input = forces[0] + 1
    iu = _find(p, udesc, lin_input, "lin_input", _FORCE, "force input")
    if lin_output is None:
        iy = _auto_output(p, udesc, ydesc, iu)
    else:
        iy = _find(p, ydesc, lin_output, "lin_output", _DISP, "translational displacement output")
    if _FORCE.match(udesc[iu])["dir"] != _DISP.match(ydesc[iy])["dir"]:
        raise PairError(
            f"{p}: lin_output: {udesc[iu]!r} and {ydesc[iy]!r} are not in the same direction"
        )
    return iu, iy


def _poles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poles with Im > 0 and the residues of ``c (sI - a)^-1 b`` there, equal poles
    (to `CLUSTER_RTOL`) merged with their residues added; and the real poles' residues."""
    lam, v = np.linalg.eig(a)
    w = np.linalg.solve(v, b)  # rows of V^-1 applied to b
    res = (c @ v) * w
    upper = lam.imag > 0.0
    real = np.abs(lam.imag) <= 1e-12 * np.maximum(np.abs(lam), 1e-300)
    order = np.argsort(np.abs(lam[upper]))
    lu, ru = lam[upper][order], res[upper][order]
    poles, sums = [], []
    for s, r in zip(lu, ru, strict=True):
        if poles and abs(s - poles[-1][-1]) <= CLUSTER_RTOL * abs(s):
            poles[-1].append(s)
            sums[-1] += r
        else:
            poles.append([s])
            sums.append(r)
    return np.array([np.mean(g) for g in poles]), np.array(sums), (lam[real], res[real])


def _modes(p: Path, a, b, c) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Frequencies (Hz), damping ratios and ``phi^2`` (1/kg) of the modes the pair sees,
    and how many resonances it does not see."""
    s, r, (s_real, r_real) = _poles(a, b, c)
    wn = np.abs(s)
    phi2 = 2j * s.imag * r
    comp = np.abs(phi2) / wn**2  # each resonance's static compliance, m/N
    if s_real.size:
        # a pole at 0 (rigid body) with a residue has infinite static compliance
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            real_comp = np.nan_to_num(np.abs(r_real) / np.abs(s_real), nan=0.0, posinf=np.inf)
        top = max(comp.max(initial=0.0), real_comp.max())
        if np.any(np.isinf(real_comp) | (real_comp > SEEN_RTOL * top)):
            raise InputError(
                f"{p}: the pair sees a real pole (rigid-body, overdamped or first-order "
                f"dynamics) at {s_real[np.argmax(real_comp)].real:.6g} 1/s: not normal modes"
            )
    if comp.size == 0 or comp.max() == 0.0:
        raise InputError(f"{p}: the pair sees no mode (B or C is zero at the pair)")
    seen = comp > SEEN_RTOL * comp.max()
    zeta = -s.real / wn
    if np.any(zeta[seen] < -1e-9):
        k = int(np.argmin(np.where(seen, zeta, np.inf)))
        raise InputError(f"{p}: unstable mode at {wn[k] / TWO_PI:.6g} Hz (zeta {zeta[k]:.3g})")
    bad = seen & ((phi2.real <= 0.0) | (np.abs(phi2.imag) > RESIDUE_TOL * np.abs(phi2)))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InputError(
            f"{p}: the residue of the mode at {wn[k] / TWO_PI:.6g} Hz is not real-positive "
            f"(2 i w_d R = {phi2[k]:.4g}): the pair is not collocated (same point and "
            "direction), or the damping is not proportional"
        )
    n_unseen = int((~seen).sum())
    return wn[seen] / TWO_PI, np.clip(zeta[seen], 0.0, None), phi2[seen].real, n_unseen


def read_lin(path: str | os.PathLike, lin_input=None, lin_output=None) -> ModalModel:
    """The modes an OpenFAST ``.lin`` file gives at one collocated force/displacement pair.

    Parameters
    ----------
    path : str or os.PathLike
        The linearisation file (SI: N, m, s, rad, as OpenFAST writes it).
    lin_input : str or int, optional
        The force input (N or kN), by description or 1-based column; see
        [`collocated_pair`][absorber_opt.io.openfast_lin.collocated_pair].
    lin_output : str or int, optional
        The translational displacement output (m or mm) at the same point and direction,
        by description or 1-based row; paired automatically where unambiguous.

    Returns
    -------
    ModalModel
        One dof (``g{node}.T{1|2|3}``) and one mode per resonance the pair sees:
        frequencies (Hz) and damping ratios from ``eig(A)``, mass-normalised shape values
        (kg^-1/2) from the residues.

    Raises
    ------
    InputError
        One line naming the file for what the module docstring lists.
    """
    p = Path(path)
    lin = _read(p)
    _check_states(p, lin)
    return _at_pair(p, lin, *collocated_pair(p, lin, lin_input, lin_output))


def _at_pair(p: Path, lin: dict, iu: int, iy: int) -> ModalModel:
    """The modes of a read and checked file at input ``iu`` and output ``iy`` (0-based)."""
    udesc, ydesc = lin["u_info"]["Description"], lin["y_info"]["Description"]
    su = _unit(udesc[iu], FORCE_UNITS, "force", p, "lin_input")
    sy = _unit(ydesc[iy], LENGTH_UNITS, "displacement", p, "lin_output")
    a = np.asarray(lin["A"], float)
    b = np.asarray(lin["B"], float)[:, iu] / su  # per N
    c = np.asarray(lin["C"], float)[iy, :] * sy  # in m
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
        raise InputError(f"{p}: B or C has non-finite entries at the pair")
    d = float(np.asarray(lin["D"], float)[iy, iu]) * sy / su if "D" in lin else 0.0
    f, zeta, phi2, unseen = _modes(p, a, b, c)
    static = float(np.sum(phi2 / (TWO_PI * f) ** 2))
    if abs(d) > 1e-9 * static:
        raise InputError(
            f"{p}: the pair has a feedthrough D = {d:.4g} m/N: a static term normal modes "
            "cannot carry"
        )
    out = _DISP.match(ydesc[iy])
    node, comp = int(out["node"]), "XYZ".index(out["dir"]) + 1
    label = dof_label(node, comp)
    return ModalModel(
        frequencies_hz=f,
        damping_ratios=zeta,
        shapes=np.sqrt(phi2)[None, :],
        dofs=(label,),
        node_ids=np.array([node]),
        node_coordinates_m=np.full((1, 3), math.nan),
        rigid_body=np.zeros(f.size, bool),
        generalised_masses=np.ones(f.size),
        source=str(p),
        units="SI",
        normalisation=(
            f"mass-normalised from the residues of C (sI - A)^-1 B at input {iu + 1} "
            f"({udesc[iu]}) and output {iy + 1} ({ydesc[iy]})"
        ),
        meta={
            "format": "openfast-lin",
            "attachment_dof": label,
            "lin_input": udesc[iu],
            "lin_output": ydesc[iy],
            "unseen_modes": unseen,
        },
    )


def lin_modes(path: str | os.PathLike) -> ModalModel:
    """All resonances of a ``.lin`` file's A matrix, without shapes (no pair chosen).

    Parameters
    ----------
    path : str or os.PathLike
        The linearisation file.

    Returns
    -------
    ModalModel
        No dofs; frequencies (Hz) and damping ratios of the poles with Im > 0, equal ones
        merged; generalised masses 1 (a ``.lin`` file gives none without a pair).
    """
    p = Path(path)
    lin = _read(p)
    _check_states(p, lin)
    return _all_modes(p, lin)


def _all_modes(p: Path, lin: dict) -> ModalModel:
    """The resonances of a read and checked file's A matrix, without shapes."""
    n = np.asarray(lin["A"], float).shape[0]
    s, _, _ = _poles(np.asarray(lin["A"], float), np.zeros(n), np.zeros(n))
    f = np.abs(s) / TWO_PI
    return ModalModel(
        frequencies_hz=f,
        damping_ratios=-s.real / np.abs(s),
        shapes=np.zeros((0, f.size)),
        dofs=(),
        node_ids=np.zeros(0, int),
        node_coordinates_m=np.zeros((0, 3)),
        rigid_body=np.zeros(f.size, bool),
        generalised_masses=np.ones(f.size),
        source=str(p),
        normalisation="eig(A) only: no collocated pair, no shapes",
        meta={"format": "openfast-lin"},
    )


def read_lin_or_modes(path: str | os.PathLike) -> ModalModel:
    """[`read_lin`][absorber_opt.io.openfast_lin.read_lin] with the automatic pair, or,
    where the file has no unambiguous pair, [`lin_modes`][absorber_opt.io.openfast_lin.lin_modes]
    (for listing modes).

    Parameters
    ----------
    path : str or os.PathLike
        The linearisation file.

    Returns
    -------
    ModalModel
        The modes at the automatic pair, or the modes of A without shapes.
    """
    p = Path(path)
    lin = _read(p)  # read once: the pair's modes, or A's alone where no pair is usable
    _check_states(p, lin)
    try:
        return _at_pair(p, lin, *collocated_pair(p, lin))
    except PairError:
        return _all_modes(p, lin)
