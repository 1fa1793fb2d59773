"""``absorber-opt modes [MODEL] [--json] [--segments N]``: natural frequencies and damping."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from absorber_opt.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "modes",
        help="natural frequencies of a structure (the test beam by four methods)",
        description="Natural frequencies of a structural model. For a beam: the lumped-"
        "parameter, Myklestad, continuous and finite-element solutions beside the model "
        "file's published values ([reference]), the tip mass, and the Rayleigh damping "
        "of the damped lumped model with "
        "its modal damping ratios. For a tail boom: its modes and their kinds. For imported "
        "modes (a NASTRAN .op2, a UFF .uff/.unv, an OpenFAST .lin, or a model TOML with "
        "[modes]): each mode's frequency, damping, generalised mass as read and rigid-body "
        "flag.",
    )
    p.add_argument(
        "model",
        nargs="?",
        default="test_beam",
        help="model file (TOML, .op2, .uff, .lin) or shipped model name (default: test_beam)",
    )
    p.add_argument(
        "--units",
        default=None,
        metavar="SYSTEM",
        help="unit system of a .op2/.uff given directly (e.g. mm-t-s, in-lbf-s; an OP2 "
        "defaults to SI, a UFF to its dataset 164)",
    )
    p.add_argument(
        "--bdf",
        default=None,
        metavar="DECK",
        help="the NASTRAN deck of a .op2 given directly (geometry; EIGRL NORM when the OP2 "
        "has no eigenvalue table)",
    )
    p.add_argument(
        "--mass-normalised",
        action="store_true",
        help="a .uff given directly holds mass-normalised shapes (its modal masses are 0)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--segments",
        type=int,
        default=None,
        metavar="N",
        help="segments of the beam models, 2..2000 (default 10), or elements of the "
        "tail boom, 1..20000 (default: the model file's n_elements; sparse from about 170)",
    )
    p.add_argument(
        "--count", type=int, default=None, metavar="K", help="tail boom: modes to list (default 6)"
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json
    from absorber_opt.io.modes import MODAL_SUFFIXES, read_modes
    from absorber_opt.structures import load_reference, load_structure

    if Path(args.model).suffix.lower() == ".lin":
        from absorber_opt.io.openfast_lin import read_lin_or_modes

        _no_flags(args, "an OpenFAST .lin file (SI)")
        structure = read_lin_or_modes(args.model)  # the automatic pair's shapes, if any
    elif Path(args.model).suffix.lower() in MODAL_SUFFIXES:
        opts = {"mass_normalised": True} if args.mass_normalised else {}
        structure = read_modes(args.model, args.units, bdf=args.bdf, **opts)
        if Path(args.model).suffix.lower() == ".op2" and args.units is None:
            # an OP2 does not say its units; the shapes and masses depend on them (after
            # the read: a bad file's error stays the one line)
            print(
                f"warning: {args.model}: units not stated: taken as SI (give --units "
                "SYSTEM, e.g. --units mm-t-s or in-lbf-s)",
                file=sys.stderr,
            )
    else:
        _no_flags(args, "a model TOML or shipped model")
        structure = load_structure(args.model)
    _check_sizes(structure, args)
    reference = load_reference(args.model) if structure.has_matrices else None
    report = structure.modes_report(
        segments=args.segments, count=args.count, reference=reference, name=Path(args.model).stem
    )
    if args.json:
        print_json(report)
    else:
        text = {"beam": _beam_text, "tail_boom": _modes_text, "modes": _imported_text}
        print(text[structure.report_kind](report))
    return 0


def _no_flags(args: argparse.Namespace, what: str) -> None:
    """Refuse the flags of a .op2/.uff given directly for ``what``."""
    for flag, given in (
        ("--units", args.units),
        ("--bdf", args.bdf),
        ("--mass-normalised", args.mass_normalised),
    ):
        if given:
            raise InputError(f"{flag}: applies to a .op2 or .uff file given directly, not {what}")


def _check_sizes(structure, args: argparse.Namespace) -> None:
    """``--segments`` and ``--count`` within what the structure accepts, in one line."""
    seg, count = structure.segments_range, structure.count_range
    if args.segments is not None and (seg is None or not seg[0] <= args.segments <= seg[1]):
        where = f"between {seg[0]} and {seg[1]}" if seg else "for beam and tail-boom models"
        raise InputError(f"--segments: must be {where}, got {args.segments}")
    if args.count is not None and (count is None or not count[0] <= args.count <= count[1]):
        raise InputError("--count: 1 to 200 modes, for tail-boom models only")


def _beam_text(r: dict) -> str:
    # the model file's published values, if it has them (the reference is never input)
    table = r.get("reference", {}).get("frequencies_hz", {})
    methods = list(r["frequencies_hz"])
    n_modes = min(len(v) for v in r["frequencies_hz"].values())
    lines = [
        f"{r['model']}: natural frequencies, Hz ({r['segments']} segments/elements; "
        f"tip mass {r['tip_mass_kg']:.5g} kg)",
        f"{'mode':>4}  {'method':<11}{'toolkit':>11}{'reference':>11}{'diff %':>9}",
    ]
    for i in range(n_modes):
        for m in methods:
            ours = r["frequencies_hz"][m][i]
            ref = table.get(m, (None,) * n_modes)
            ref = ref[i] if i < len(ref) else None
            diff = f"{100 * (ours / ref - 1):+9.3f}" if ref else f"{'':>9}"
            ref_s = f"{ref:11.4f}" if ref else f"{'':>11}"
            lines.append(f"{i + 1:>4}  {m:<11}{ours:11.4f}{ref_s}{diff}")
        exp = table.get("experimental")
        if exp and i < len(exp):
            lines.append(f"{i + 1:>4}  {'experiment':<11}{'':>11}{exp[i]:11.4f}")
    if r["rayleigh"]:
        a, b = r["rayleigh"]["alpha"], r["rayleigh"]["beta"]
        zeta = ", ".join(f"{z:.4f}" for z in r["modal_damping_ratio"])
        lines.append(
            f"damped lumped model: C = alpha M + beta K, alpha = {a:.4f} 1/s, "
            f"beta = {b:.4e} s; modal damping ratios {zeta}"
        )
    else:
        lines.append("no measured damping: the model is undamped")
    return "\n".join(lines)


def _modes_text(r: dict) -> str:
    lines = [f"{r.get('model', 'model')}: natural frequencies", f"{'mode':>4}  {'Hz':>10}  kind"]
    for i, m in enumerate(r["modes"], 1):
        lines.append(f"{i:>4}  {m['frequency_hz']:10.2f}  {m.get('kind', '')}")
    return "\n".join(lines)


def _imported_text(r: dict) -> str:
    lines = [
        f"{r['model']}: {len(r['modes'])} modes from {r['source']} (units {r['units']}; "
        f"{r['normalisation']})",
        f"{'mode':>4}  {'Hz':>12}  {'zeta':>8}  {'gen. mass':>11}",
    ]
    for m in r["modes"]:
        flag = "  rigid body" if m["rigid_body"] else ""
        lines.append(
            f"{m['mode']:>4}  {m['frequency_hz']:12.6g}  {m['damping_ratio']:8.4f}  "
            f"{m['generalised_mass']:11.5g}{flag}"
        )
    return "\n".join(lines)
