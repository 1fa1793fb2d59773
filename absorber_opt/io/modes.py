"""Imported modal models: a model TOML pointing at a NASTRAN OP2 or UFF file.

A model file of this kind::

    [meta]
    title = "..."

    [modes]
    file = "beam_modes_m2.op2"     # path relative to this TOML
    bdf = "beam_modes.dat"         # NASTRAN: the deck, for geometry and ids (optional)
    units = "in-lbf-s"             # the file's unit system (UFF: optional with dataset 164)
    attachment_dof = "g11.T2"      # default dof for hosts and absorbers (grid 11, T2)
    rigid_body_below_hz = 0.1      # optional; modes below are rigid-body
    include_rigid_body = false     # optional; rigid-body modes are kept out by default
    mass_normalised = false        # UFF only: shapes already mass-normalised (modal mass 0)

    [damping]                      # optional; else the file's (UFF) or none
    ratios = [0.02]                # one per flexible mode, or one for all
    # or Rayleigh: zeta_r = alpha / (2 omega_r) + beta omega_r / 2
    # rayleigh_alpha = 1.0         # 1/s
    # rayleigh_beta = 1e-5         # s
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from absorber_opt.errors import InputError
from absorber_opt.io.files import Table
from absorber_opt.modal_model import ModalModel

NASTRAN_SUFFIXES = (".op2",)
UFF_SUFFIXES = (".uff", ".unv", ".uf")
LIN_SUFFIXES = (".lin",)  # OpenFAST linearisation (absorber_opt.io.openfast_lin)
MODAL_SUFFIXES = NASTRAN_SUFFIXES + UFF_SUFFIXES + LIN_SUFFIXES


def read_modes(
    path: str | os.PathLike,
    units: str | None = None,
    *,
    bdf: str | os.PathLike | None = None,
    **options,
) -> ModalModel:
    """Read an OP2 (pyNastran), UFF (pyuff) or OpenFAST ``.lin`` (openfast-io) file by its
    suffix; see [`absorber_opt.io.nastran.read_op2`][], [`absorber_opt.io.uff.read_uff`][]
    and [`absorber_opt.io.openfast_lin.read_lin`][] (its automatic pair).

    Parameters
    ----------
    path : str or os.PathLike
        The OP2 or UFF file.
    units : str, optional
        The file's unit system; an OP2 without one is taken as SI (the frequencies do not
        depend on it), a UFF's is read from its dataset 164.
    bdf : str or os.PathLike, optional
        OP2 only: the BDF deck with the grids' coordinates.
    **options
        Passed to the reader (e.g. ``rigid_body_below_hz``, Hz).

    Returns
    -------
    ModalModel
        The normal modes, mass-normalised and in SI (Hz, kg^-1/2 shapes).

    Raises
    ------
    InputError
        An unknown suffix, a BDF with a UFF, or what the reader finds wrong in the file.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in NASTRAN_SUFFIXES:
        from absorber_opt.io.nastran import read_op2

        options.pop("mass_normalised", None)
        return read_op2(p, bdf, units or "SI", **options)
    if suffix in LIN_SUFFIXES:
        from absorber_opt.io.openfast_lin import read_lin

        if bdf is not None or units not in (None, "SI"):
            raise InputError(f"{p}: an OpenFAST .lin file is in SI and takes no BDF or units")
        return read_lin(p)
    if suffix in UFF_SUFFIXES:
        from absorber_opt.io.uff import read_uff

        if bdf is not None:
            raise InputError(f"{p}: a BDF applies to NASTRAN OP2 files only")
        return read_uff(p, units, **options)
    raise InputError(
        f"{p}: unknown modal file type {suffix!r}; expected one of {', '.join(MODAL_SUFFIXES)}"
    )


def load_modal_model(root: Table) -> ModalModel:
    """Build the [`ModalModel`][] of a model file's ``[modes]`` and ``[damping]``.

    Parameters
    ----------
    root : Table
        The model file's root table (the module docstring shows its keys); the file named
        by ``modes.file`` (and ``modes.bdf``) is resolved relative to it.

    Returns
    -------
    ModalModel
        The file's normal modes in SI (Hz, mass-normalised shapes in kg^-1/2), without the
        rigid-body modes unless ``include_rigid_body``, with the ``[damping]`` ratios if
        given; ``meta`` holds ``attachment_dof`` and the model file's path.

    Raises
    ------
    InputError
        One line naming the file and the key: a missing ``units`` for an OP2, an unknown
        unit system or ``attachment_dof``, bad damping, or what the reader refuses.
    """
    t = root.table("modes")
    path = t.path("file", "models")
    bdf = t.path("bdf", "models", None)
    units = t.string("units", None)
    options = {"rigid_body_below_hz": t.number("rigid_body_below_hz", 0.1, positive=True)}
    if path.suffix.lower() in UFF_SUFFIXES:
        options["mass_normalised"] = t.boolean("mass_normalised", False)
    elif units is None and path.suffix.lower() not in LIN_SUFFIXES:
        raise t.fail("units", "missing required key: a NASTRAN deck's unit system, e.g. 'mm-t-s'")
    include_rigid = t.boolean("include_rigid_body", False)
    dof = t.string("attachment_dof", None)
    t.done()
    if units is not None:
        from absorber_opt.io.units import unit_system

        try:
            unit_system(units)
        except InputError as exc:
            raise t.fail("units", str(exc).split("units: ", 1)[-1]) from None
    model = read_modes(path, units, bdf=bdf, **options)
    if dof is not None:
        try:
            model.index(dof)
        except KeyError as exc:
            raise t.fail("attachment_dof", exc.args[0]) from None
    meta = {**model.meta, "attachment_dof": dof, "model_file": str(Path(root.file).resolve())}
    model = replace(model, meta=meta)
    if not include_rigid:
        model = model.flexible()
    if root.has("damping"):
        model = model.with_damping(_damping(root.table("damping"), model))
    return model


def _damping(d: Table, model: ModalModel) -> np.ndarray:
    flexible = ~np.asarray(model.rigid_body, bool)
    n = int(flexible.sum())
    zeta = np.zeros(model.n_modes)
    if d.has("ratios") and (d.has("rayleigh_alpha") or d.has("rayleigh_beta")):
        raise d.fail("ratios", "give ratios or rayleigh_alpha/rayleigh_beta, not both")
    if d.has("ratios"):
        ratios = d.numbers("ratios", nonnegative=True, max=1.0)
        if len(ratios) not in (1, n):
            raise d.fail(
                "ratios", f"give one ratio or one per flexible mode ({n}), got {len(ratios)}"
            )
        zeta[flexible] = ratios if len(ratios) == n else ratios[0]
    else:
        alpha = d.number("rayleigh_alpha", 0.0, nonnegative=True)
        beta = d.number("rayleigh_beta", 0.0, nonnegative=True)
        w = 2 * math.pi * model.frequencies_hz[flexible]
        zeta[flexible] = alpha / (2 * w) + beta * w / 2
    d.done()
    return zeta


def modes_report(model: ModalModel, name: str = "") -> dict:
    """What ``absorber-opt modes FILE --json`` prints for an imported model.

    Parameters
    ----------
    model : ModalModel
        The imported modes.
    name : str, optional
        The model's name in the report; default the stem of ``model.source``.

    Returns
    -------
    dict
        The name, source file, unit system, normalisation, number of dofs and attachment
        dof, and under ``"modes"`` one entry per mode: its number (from 1), frequency [Hz],
        damping ratio [-], generalised mass (as the file gives it, in its mass unit) and
        whether it is a rigid-body mode.
    """
    return {
        "model": name or Path(model.source).stem,
        "source": model.source,
        "units": model.units,
        "normalisation": model.normalisation,
        "dofs": len(model.dofs),
        "attachment_dof": model.meta.get("attachment_dof"),
        "modes": [
            {
                "mode": i + 1,
                "frequency_hz": float(f),
                "damping_ratio": float(z),
                "generalised_mass": float(g),
                "rigid_body": bool(r),
            }
            for i, (f, z, g, r) in enumerate(
                zip(
                    model.frequencies_hz,
                    model.damping_ratios,
                    model.generalised_masses,
                    model.rigid_body,
                    strict=True,
                )
            )
        ],
    }
