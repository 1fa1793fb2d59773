"""``absorber-opt frf [MODEL] [--design DESIGN.json] --freq-hz F ...``: tip receptance.

The driving-point receptance (m/N) at the structure's tip (``attachment_dof``: the beam's
free end, the tail boom's hub) for a tip force, with a design's absorbers attached if one
is given, at the design's ``attachment.dof`` (the model's attachment dof if the design
names none). A design made for another model is refused, and so is a dof the model does not
have. Computed by :func:`absorber_opt.analysis.lti.frequency_response`.

JSON (``--json``): model, method, segments, design, absorbers, attachment_dof, dof,
frequencies_hz and ``receptance_m_per_N`` = {real, imag, magnitude, phase_deg} (m/N, m/N,
m/N, degrees; one entry per frequency); with a design also ``bare_receptance_m_per_N``,
the same for the structure without absorbers.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from absorber_opt.errors import InputError

METHODS = ("lumped", "fem")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "frf",
        help="tip receptance of a structure, with a design's absorbers attached",
        description="Receptance (m/N) of the tip displacement for a tip force. Default: the "
        "test beam, lumped with 10 segments and the fitted Rayleigh damping. With --design, "
        "the absorbers of a design.json (written by `design --export`) are attached at the "
        "design's attachment dof; a design made for another model is refused. JSON: "
        "receptance_m_per_N = {real, imag, magnitude, phase_deg} per frequency, and with "
        "--design also bare_receptance_m_per_N (the structure without absorbers).",
    )
    p.add_argument("model", nargs="?", default="test_beam", help="model file or shipped name")
    p.add_argument("--design", metavar="DESIGN.json", help="design whose absorbers to attach")
    p.add_argument("--method", choices=METHODS, help="beam model (default lumped)")
    p.add_argument("--segments", type=int, metavar="N", help="beam segments/elements (10)")
    freq = p.add_mutually_exclusive_group(required=True)
    freq.add_argument("--freq-hz", nargs="+", metavar="F", help="frequencies, Hz (> 0)")
    freq.add_argument(
        "--freq-range",
        nargs=3,
        metavar=("START", "STOP", "N"),
        help="N frequencies evenly spaced from START to STOP, Hz",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write the |receptance| plot as PNG")
    p.set_defaults(func=_run)


def _positive(text: str, arg: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"{arg}: {text!r} is not a number") from None
    if not math.isfinite(x) or x <= 0:
        raise InputError(f"{arg}: frequencies must be positive finite numbers, got {text!r}")
    return x


def frequencies_from_args(args: argparse.Namespace) -> list[float]:
    """The frequencies (Hz) asked for, validated."""
    if args.freq_hz is not None:
        return [_positive(t, "--freq-hz") for t in args.freq_hz]
    start, stop = (_positive(t, "--freq-range") for t in args.freq_range[:2])
    try:
        n = int(args.freq_range[2])
    except ValueError:
        raise InputError(
            f"--freq-range: N must be an integer, got {args.freq_range[2]!r}"
        ) from None
    if not 1 <= n <= 1_000_000:
        raise InputError(f"--freq-range: N must be between 1 and 1000000, got {n}")
    if stop < start:
        raise InputError(f"--freq-range: STOP ({stop:g}) must not be below START ({start:g})")
    if n == 1:
        return [start]
    return [start + (stop - start) * i / (n - 1) for i in range(n)]


def _model(args: argparse.Namespace):
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble
    from absorber_opt.structures.beam import Beam

    structure = load_structure(args.model)
    if isinstance(structure, Beam):
        n = 10 if args.segments is None else args.segments
        if not 1 <= n <= 2000:
            raise InputError(f"--segments: must be between 1 and 2000, got {n}")
        method = args.method or "lumped"
        return assemble(structure, method, n), method, n
    if args.method is not None or args.segments is not None:
        raise InputError(f"{args.model}: --method and --segments apply to beam models only")
    return assemble(structure), None, None


def _write_png(fig, path: Path) -> None:
    """Save a figure completely or not at all (a regular file or a new path only)."""
    from absorber_opt.io.files import write_atomic

    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=120), "--plot")


def _attach(mck, args: argparse.Namespace):
    """The model with the design's absorbers; refuses a design made for another model."""
    from absorber_opt.analysis import lti
    from absorber_opt.io.export import read_design

    design = read_design(args.design)
    name = Path(str(args.model)).stem
    if design.model is not None and design.model != name:
        raise InputError(
            f"{args.design}: attachment.model: the design was made for model "
            f"{design.model!r}, not {name!r}"
        )
    at = design.attachment_dof
    if at is None or (at == "tip" and "tip" not in mck.dofs):  # "tip": files before 0.3
        at = mck.attachment_dof
    if at not in mck.dofs:
        raise InputError(
            f"{args.design}: attachment.dof: {at!r} is not a dof of {name} as assembled "
            f"({mck.n} dofs; its attachment dof is {mck.attachment_dof!r}; another --method?)"
        )
    return design, at, lti.attach(mck, design.absorbers, at)


def _response_dict(h) -> dict:
    import numpy as np

    return {
        "real": [float(v) for v in h.real],
        "imag": [float(v) for v in h.imag],
        "magnitude": [float(v) for v in np.abs(h)],
        "phase_deg": [float(v) for v in np.degrees(np.angle(h))],
    }


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.analysis import lti
    from absorber_opt.cli import print_json

    freqs = frequencies_from_args(args)
    plot = None
    if args.plot is not None:
        from absorber_opt.io.files import check_output_file

        plot = check_output_file(args.plot, "--plot")  # before any work
    bare, method, segments = _model(args)
    tip = bare.attachment_dof
    design, at, mck = None, None, bare
    if args.design is not None:
        design, at, mck = _attach(bare, args)
    label = "with absorbers" if design else "bare structure"
    r = lti.frequency_response(mck, freqs, tip, [tip], label=label)
    h = r.response[0]
    if plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        r.plot(ax)
        ax.set_title(f"{args.model}: tip receptance")
        try:
            _write_png(fig, plot)
        finally:
            plt.close(fig)
    out = {
        "model": str(args.model),
        "method": method,
        "segments": segments,
        "design": str(args.design) if args.design else None,
        "absorbers": len(design.absorbers) if design else 0,
        "attachment_dof": at,
        "dof": tip,
        "frequencies_hz": [float(f) for f in freqs],
        "receptance_m_per_N": _response_dict(h),
    }
    if design is not None:
        out["bare_receptance_m_per_N"] = _response_dict(
            lti.frequency_response(bare, freqs, tip, [tip]).response[0]
        )
    if args.json:
        print_json(out)
        return 0
    print(f"{args.model} ({method or 'model'}), tip dof {tip}, {label}")
    print(f"{'frequency (Hz)':>16} {'|H| (m/N)':>14} {'phase (deg)':>12}")
    for f, mag, ph in zip(freqs, r.magnitude[0], r.phase_deg[0], strict=True):
        print(f"{f:16.6g} {mag:14.6e} {ph:12.3f}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
