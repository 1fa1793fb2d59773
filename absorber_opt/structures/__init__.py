"""Structural models: each produces an [`MCK`][absorber_opt.model.MCK], or, for imported
modes, a [`ModalModel`][absorber_opt.modal_model.ModalModel].

``load_structure(path)`` reads a model file and returns the structure it describes:
a [`Beam`][absorber_opt.structures.beam.Beam] for a file with a ``[beam]`` table, a tail
boom for a file with a ``[tail_boom]`` table, a ModalModel for a file with a ``[modes]``
table (see [`absorber_opt.io.modes`][]) or for a NASTRAN OP2 / UFF file or an OpenFAST
linearisation ``.lin`` ([`absorber_opt.io.openfast_lin`][]) given directly.
A ``[meta]`` table (title, sources, notes)
is free-form documentation and is not interpreted. A ``[reference]`` table holds published
values to compare with (never model input), read by [`load_reference`][]:

.. code-block:: toml

    [reference]
    source = "where the values are printed"
    [reference.frequencies_hz]          # natural frequencies by method, Hz
    lumped = [21.35, 144.41]
    [[reference.correlation]]           # a rule: first mode of each kind within rtol
    label = "measured"
    rtol = 0.05
    frequencies_hz = { "lateral bending" = 55.4 }
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from absorber_opt.io.files import Table, load_toml, resolve

if TYPE_CHECKING:  # imported when a file asks for them, so that the package stays cheap
    from absorber_opt.modal_model import ModalModel
    from absorber_opt.structures.beam import Beam
    from absorber_opt.structures.tail_boom import TailBoom

DEFAULT_MODEL = "test_beam"


def load_structure(name: str | os.PathLike = DEFAULT_MODEL) -> Beam | TailBoom | ModalModel:
    """Load a structural model file (a path, or the name of a shipped model).

    Parameters
    ----------
    name : str or os.PathLike, optional
        A model file (TOML with a ``[beam]``, ``[tail_boom]`` or ``[modes]`` table, or a
        NASTRAN OP2 / UFF file), or the name of a shipped model (``"test_beam"``).

    Returns
    -------
    Beam or TailBoom or ModalModel
        The structure the file describes, in SI units (kg, N/m, m, Hz); each follows the
        [`Structure`][absorber_opt.structures.protocol.Structure] protocol.

    Raises
    ------
    InputError
        One line naming the file and the key for a missing or malformed entry.
    """
    from absorber_opt.io.modes import MODAL_SUFFIXES

    if Path(name).suffix.lower() in MODAL_SUFFIXES:
        from absorber_opt.io.modes import read_modes

        return read_modes(resolve(name, "models"))
    path = resolve(name, "models")
    from absorber_opt.io.openfast_lin import OTHER_OPENFAST_SUFFIXES, refuse_other_openfast

    if path.suffix.lower() in OTHER_OPENFAST_SUFFIXES:
        refuse_other_openfast(path)
    root = load_toml(path)
    root.table("meta", {})
    _reference(root)
    if root.has("beam"):
        from absorber_opt.structures.beam import load_beam

        structure: Beam | TailBoom | ModalModel = load_beam(root, name=path.stem)
    elif root.has("tail_boom"):
        from absorber_opt.structures.tail_boom import load_tail_boom

        structure = load_tail_boom(root, name=path.stem)
    elif root.has("modes"):
        from absorber_opt.io.modes import load_modal_model

        structure = load_modal_model(root)
    else:
        raise root.fail("beam", "model file needs a [beam], [tail_boom] or [modes] table")
    root.done()
    return structure


def _reference(root: Table) -> dict:
    """The validated ``[reference]`` table of a model file (``{}`` if absent)."""
    t = root.table("reference", {})
    if not isinstance(t, Table):
        return {}
    out: dict = {"source": t.string("source", "")}
    freqs = t.table("frequencies_hz", {})
    if isinstance(freqs, Table):
        out["frequencies_hz"] = {k: freqs.numbers(k, positive=True) for k in freqs.keys()}
        freqs.done()
    rules = []
    for r in t.tables("correlation", []):
        f = r.table("frequencies_hz")
        rules.append(
            {
                "label": r.string("label"),
                "rtol": r.number("rtol", positive=True, max=1.0),
                "frequencies_hz": {k: f.number(k, positive=True) for k in f.keys()},
            }
        )
        f.done()
        r.done()
    if rules:
        out["correlation"] = rules
    t.done()
    return out


def load_reference(name: str | os.PathLike = DEFAULT_MODEL) -> dict:
    """Published values of a model file's ``[reference]`` table, validated.

    Parameters
    ----------
    name : str or os.PathLike, optional
        A model file, or the name of a shipped model.

    Returns
    -------
    dict
        The table (frequencies in Hz, tolerances ``rtol`` dimensionless):
        ``{"source": str, "frequencies_hz"?: {method: [Hz, ...]}, "correlation"?:
        [{"label", "rtol", "frequencies_hz": {mode kind: Hz}}]}``; ``{}`` for a file
        without one.
    """
    return _reference(load_toml(resolve(name, "models")))
