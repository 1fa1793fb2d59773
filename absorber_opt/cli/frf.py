"""``absorber-opt frf [MODEL] [--design DESIGN.json] [--dof DOF] --freq-hz F ...``.

The driving-point receptance (m/N) at the structure's tip (``attachment_dof``: the beam's
free end, the tail boom's hub), or at ``--dof``, for a force there, with a design's
absorbers attached if one is given, at the design's ``attachment.dof`` (the model's
attachment dof if the design names none). A design made for another model is refused, and
so is a dof the model does not have. Computed by [`absorber_opt.analysis.lti.frequency_response`][].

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
from absorber_opt.io.limits import MAX_FREQUENCY_HZ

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
    p.add_argument(
        "--dof",
        metavar="DOF",
        help="the driving point: force and response there (default the model's attachment "
        "dof; e.g. the dof of a design's absorbers, where its effect shows)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write the |receptance| plot as PNG")
    p.add_argument("--netcdf", metavar="FILE", help="write the labelled FRF as netCDF (xarray)")
    p.set_defaults(func=_run)


def _positive(text: str, arg: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"{arg}: {text!r} is not a number") from None
    if not math.isfinite(x) or x <= 0:
        raise InputError(f"{arg}: frequencies must be positive finite numbers, got {text!r}")
    if x > MAX_FREQUENCY_HZ:  # far above any mode the response underflows to nan
        raise InputError(f"{arg}: {x:g} Hz is above the highest frequency, {MAX_FREQUENCY_HZ:g} Hz")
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
    """The structure as ``(model, method, segments)``: an assembled ``MCK``, or imported
    modes (a ``ModalModel``, whose FRFs are modal superpositions of the file's modes)."""
    from absorber_opt.structures import load_structure

    structure = load_structure(args.model)
    if structure.default_method is None and (args.method or args.segments is not None):
        raise InputError(f"{args.model}: --method and --segments apply to beam models only")
    if not structure.has_matrices:
        if structure.flexible().n_modes == 0:
            raise InputError(f"{args.model}: the file holds rigid-body modes only")
        if structure.attachment_dof is None:
            raise InputError(
                f"{args.model}: the file names no attachment dof: use a model file whose "
                "[modes] gives attachment_dof"
            )
        return structure, "modal superposition", None
    if structure.default_method is None:
        return structure.mck(), None, None
    n = structure.default_segments if args.segments is None else args.segments
    lo, hi = structure.segments_range
    if not lo <= n <= hi:
        raise InputError(f"--segments: must be between {lo} and {hi}, got {n}")
    method = args.method or structure.default_method
    return structure.mck(method, n), method, n


def _write_png(fig, path: Path) -> None:
    """Save a figure completely or not at all (a regular file or a new path only)."""
    from absorber_opt.io.files import write_png

    write_png(fig, path)


def _tip(model) -> str:
    """The model's attachment dof."""
    return model.attachment_dof


def _driving_dof(model, args: argparse.Namespace) -> str:
    """The driving-point dof: ``--dof``, checked against the model's dofs, else the model's
    attachment dof."""
    if args.dof is None:
        return _tip(model)
    if args.dof not in model.dofs:
        raise InputError(
            f"--dof: {args.dof!r} is not a dof of {args.model} ({len(model.dofs)} dofs; its "
            f"attachment dof is {_tip(model)!r})"
        )
    return args.dof


def _for_a_given_host(design) -> bool:
    """Whether a design was made by a study on a 1-DOF host given directly (mass,
    stiffness): it has a host, names no model in ``attachment.model``, and its study's
    ``meta.host_reduction`` names none either. A design written through the API (no
    ``host_reduction``: ex04's, older files) attaches as its ``attachment.dof`` says."""
    if design.model is not None or design.host is None:
        return False
    reduction = design.meta.get("host_reduction")
    return isinstance(reduction, dict) and not reduction.get("model")


def _check_model_file(args: argparse.Namespace, design) -> None:
    """Refuse a design whose ``meta.model_sha256`` (the model file it was designed on, as
    ``design --export`` records it with ``meta.model_file``) is not the model file given
    under that file name: an edited copy of the same name is another structure. Another
    file of the model (its OP2 beside its TOML) is checked by name only."""
    import hashlib

    from absorber_opt.io.files import resolve

    want, name = design.meta.get("model_sha256"), design.meta.get("model_file")
    given = resolve(args.model, "models")
    if not isinstance(want, str) or name != given.name:
        return  # written through the API, before the hash was recorded, or another file
    got = hashlib.sha256(given.read_bytes()).hexdigest()
    if got != want:
        raise InputError(
            f"{args.design}: meta.model_sha256: the design was made on another file of model "
            f"{Path(str(args.model)).stem!r} (its contents differ from {args.model})"
        )


def _attach(mck, args: argparse.Namespace):
    """The design and each absorber's dof; refuses a design made for another model, or for
    a 1-DOF host given directly (a design with neither host nor model attaches anywhere)."""
    from absorber_opt.io.export import read_design

    design = read_design(args.design)
    name = Path(str(args.model)).stem
    if _for_a_given_host(design):  # its absorbers fit that host only
        raise InputError(
            f"{args.design}: attachment.model: null: the design was made for a 1-DOF host "
            f"given directly, not for a model ({name}); design it on the model's host"
        )
    if design.model is not None and design.model != name:
        raise InputError(
            f"{args.design}: attachment.model: the design was made for model "
            f"{design.model!r}, not {name!r}"
        )
    _check_model_file(args, design)
    at = design.attachment_dof
    if at is None or (at == "tip" and "tip" not in mck.dofs):  # "tip": files before 0.3
        at = _tip(mck)
    each = list(design.attachment_dofs) or [at] * len(design.absorbers)
    ends = [("attachment.dof", d) for d in each]
    ends += [("attachment.inerter_to", t) for t in design.inerter_to if t is not None]
    for key, d in ends:
        if d not in mck.dofs:
            raise InputError(
                f"{args.design}: {key}: {d!r} is not a dof of {name} as assembled "
                f"({len(mck.dofs)} dofs; its attachment dof is {_tip(mck)!r}; another "
                "--method?)"
            )
    return design, each


def _response(model, freqs, tip: str, absorbers=(), each=(), label: str = "", to=()):
    """The driving-point receptance at ``tip`` with the absorbers at their dofs (``to``:
    each ``tmdi``'s inerter end, None to ground): of an ``MCK``
    ([`absorber_opt.analysis.lti.receptance_with_absorbers`][]), or the modal superposition
    of imported modes."""
    import numpy as np

    from absorber_opt.analysis import lti
    from absorber_opt.modal_model import attached_frf

    f = np.atleast_1d(np.asarray(freqs, float))
    placements = list(zip(absorbers, each, list(to) or [None] * len(absorbers), strict=True))
    if model.has_matrices:  # the structure protocol's flag: an assembled M, C, K
        h = lti.receptance_with_absorbers(model, f, tip, tip, placements)
    else:  # imported modes: superposition of the file's modes
        flex = model.flexible()
        h = attached_frf(flex, f, tip, tip, placements) if placements else flex.frf(f, tip, tip)
    return lti.ReceptanceResponse(f, np.atleast_2d(h), tip, (tip,), label=label)


def _response_dict(h) -> dict:
    import numpy as np

    return {
        "real": [float(v) for v in h.real],
        "imag": [float(v) for v in h.imag],
        "magnitude": [float(v) for v in np.abs(h)],
        "phase_deg": [float(v) for v in np.degrees(np.angle(h))],
    }


def _outputs(args: argparse.Namespace):
    """``(--plot, --netcdf)`` real paths, each a new file or one absorber_opt wrote (a file
    of the user's is refused before any work), or None."""
    from absorber_opt.io.files import check_output_file, png_is_ours

    plot = netcdf = None
    if args.plot is not None:
        plot = check_output_file(args.plot, "--plot", png_is_ours)
    if args.netcdf is not None:
        from absorber_opt.analysis.labelled import is_frf_file

        netcdf = check_output_file(args.netcdf, "--netcdf", is_frf_file)
        if netcdf == plot:  # the second would replace the first
            raise InputError(f"--netcdf: {args.netcdf}: is also --plot: name another file")
    return plot, netcdf


def _plot(path: Path, title: str, r, bare=None) -> None:
    """The response (solid) and the bare structure's beside it (dashed) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    r.plot(ax, other=bare)
    ax.set_title(title)
    try:
        _write_png(fig, path)
    finally:
        plt.close(fig)


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json

    freqs = frequencies_from_args(args)
    plot, netcdf = _outputs(args)  # checked before any work
    bare, method, segments = _model(args)
    tip = _driving_dof(bare, args)
    design, each = None, []
    if args.design is not None:
        design, each = _attach(bare, args)
    label = "with absorbers" if design else "bare structure"
    absorbers = design.absorbers if design else ()
    to = design.inerter_to if design else ()
    r = _response(bare, freqs, tip, absorbers, each, label, to)
    h = r.response[0]
    plain = _response(bare, freqs, tip, label="bare structure") if design else None
    if netcdf is not None:  # the xarray extra; exactly what read_frf gives back
        r.to_netcdf(netcdf)
    if plot is not None:
        _plot(plot, f"{args.model}: tip receptance", r, plain)
    out = {
        "model": str(args.model),
        "method": method,
        "segments": segments,
        "design": str(args.design) if args.design else None,
        "absorbers": len(design.absorbers) if design else 0,
        "attachment_dof": each[0] if each else None,
        "attachment_dofs": each,
        "dof": tip,
        "frequencies_hz": [float(f) for f in freqs],
        "receptance_m_per_N": _response_dict(h),
    }
    if plain is not None:
        out["bare_receptance_m_per_N"] = _response_dict(plain.response[0])
    if args.json:
        print_json(out)
        return 0
    print(f"{args.model} ({method or 'model'}), driving point {tip}, {label}")
    bare_mag = out.get("bare_receptance_m_per_N", {}).get("magnitude")
    head = f"{'frequency (Hz)':>16} {'|H| (m/N)':>14} {'phase (deg)':>12}"
    print(head + (f" {'bare |H| (m/N)':>15}" if bare_mag else ""))
    for i, (f, mag, ph) in enumerate(zip(freqs, r.magnitude[0], r.phase_deg[0], strict=True)):
        print(f"{f:16.6g} {mag:14.6e} {ph:12.3f}" + (f" {bare_mag[i]:15.6e}" if bare_mag else ""))
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
