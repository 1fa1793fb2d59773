"""Write models/nastran/beam_modes/beam_modes_modes.uff: the beam_modes OP2's modes as UFF 55.

The recipe of the shipped UFF file: import pyNastran's ``beam_modes_m1.op2`` through
``models/beam_modes.toml`` (in-lbf-s converted to SI, shapes mass-normalised by the
OP2's generalised masses, no rigid-body mode), then write it with the toolkit's own UFF
writer, :func:`absorber_opt.io.uff.write_uff_modes`, in SI (datasets 164, 2411, 55).
UFF 55 stores each value in 13 characters (six significant digits), so the file holds
the import to a relative 5e-6.

It needs pyNastran, i.e. numpy<2 (the ``files`` extra); run it once there::

    PYTHONPATH=$PWD python studies/make_beam_modes_uff.py

``models/beam_modes_uff.toml`` points at the result, so the imported cantilever can be
designed on wherever pyuff (the ``uff`` extra) is installed.
"""

from __future__ import annotations

from pathlib import Path

from absorber_opt.io.files import load_toml
from absorber_opt.io.modes import load_modal_model
from absorber_opt.io.uff import write_uff_modes

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "models" / "beam_modes.toml"
OUT = REPO / "models" / "nastran" / "beam_modes" / "beam_modes_modes.uff"


def main() -> None:
    model = load_modal_model(load_toml(MODEL))
    write_uff_modes(OUT, model, units="SI")
    print(f"wrote {OUT.relative_to(REPO)}: {model.n_modes} modes, {len(model.dofs)} dofs")


if __name__ == "__main__":
    main()
