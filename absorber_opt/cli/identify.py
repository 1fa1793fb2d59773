"""``absorber-opt identify RECORDS``: modes from measured FRFs (LSCF/LSFD or half-power)."""

from __future__ import annotations

import argparse
import sys

from absorber_opt.cli import print_json
from absorber_opt.cli._records import (
    add_driving_point_argument,
    add_estimation_arguments,
    singular_as_input,
)
from absorber_opt.errors import InputError, SolveError

HELP = """\
Identify natural frequencies, damping ratios and mode shapes from measured FRFs: a UFF 58
file of FRFs (function type 4, one reference), or time records (UFF 58 time responses or
CSV) from which FRFs are first estimated with pyFRF (--input names the excitation).

--method lscf (default): sdypy-EMA's LSCF poles, picked on a stabilisation chart near the
FRF's peaks, then LSFD residues; shapes are mass-normalised when the driving point (a
response at the reference's node and direction) is measured. --method half-power: the
classical 3 dB damping at the driving point's peaks, shapes from the receptances'
imaginary parts, and the Rayleigh fit. --compare runs both and prints one table;
--model-modes MODES.uff adds the MAC against a model's shapes (UFF 55 at the same nodes).

--design STUDY designs the study's absorbers on the host identified at the driving point
(mode --host-mode, default 1: m = 1/phi_p^2, k = omega^2 m, c = 2 zeta omega m) and on the
study's own host, side by side.

--write-modes DIR writes the identified modes (mass-normalised: LSCF with the driving point
measured) as a structure of their own: DIR/identified_modes.uff (UFF 55, SI, by pyuff, six
significant digits) and the model file DIR/identified.toml, whose dofs are g<node>.T<dir>
of the measured channels and whose attachment dof is the driving point. A modal study then
designs on every identified mode: [host] kind = "modal", model = "DIR/identified.toml".

JSON (--json): {"source", "frf": {...}, "method", "band_hz", "points", "driving_point",
 "modes": [{"mode", "frequency_hz", "damping_ratio", "shape": {point: value} (where there
 is one), "shape_normalisation", "modal_mass_kg" (LSCF with a driving point)}],
 "options", "rayleigh" (half-power), "comparison": [rows] and "other_method" (--compare),
 "host" and "designs": {"measured", "model"} (--design), "plot"}.
Exit code 0; 1 if the identification or a design solve fails; 2 for bad input.
Needs the lab extra: pip install 'absorber_opt[lab]'.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify",
        help="modal identification of measured FRFs (LSCF/LSFD or half-power)",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("records", metavar="RECORDS", help="UFF 58 FRFs, or UFF 58/CSV time records")
    p.add_argument("--method", choices=["lscf", "half-power"], default="lscf")
    p.add_argument("--compare", action="store_true", help="also the other method, one table")
    p.add_argument("--band", nargs=2, type=float, metavar=("LO", "HI"), help="band, Hz")
    p.add_argument("--modes", type=int, metavar="N", help="the N most prominent peaks")
    p.add_argument("--peaks", type=float, nargs="+", metavar="F", help="approximate modes, Hz")
    p.add_argument("--max-order", type=int, default=30, help="highest LSCF model order (30)")
    p.add_argument("--f-window", type=float, metavar="HZ", help="LSCF pole-picking window")
    p.add_argument("--model-modes", metavar="MODES.uff", help="model shapes (UFF 55) for MAC")
    p.add_argument("--design", metavar="STUDY", help="design on the identified host too")
    p.add_argument("--host-mode", type=int, default=1, help="mode of the host (1)")
    p.add_argument(
        "--write-modes", metavar="DIR", help="write the identified modes as a model file"
    )
    add_estimation_arguments(p)
    add_driving_point_argument(p)
    p.add_argument("--plot", metavar="FILE", help="stabilisation chart (lscf) or FRF PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=handler)


def _options(args, method: str) -> dict:
    opts = {"band_hz": args.band, "approx_hz": args.peaks, "n_modes": args.modes}
    if method == "lscf":
        opts.update(max_order=args.max_order, f_window_hz=args.f_window)
    return opts


def _check(args) -> None:
    if args.modes is not None and args.modes < 1:
        raise InputError(f"--modes: must be >= 1, got {args.modes}")
    if args.max_order < 2:
        raise InputError(f"--max-order: must be >= 2, got {args.max_order}")
    if args.f_window is not None and not args.f_window > 0:
        raise InputError(f"--f-window: must be > 0 Hz, got {args.f_window:g}")
    if args.host_mode < 1:
        raise InputError(f"--host-mode: must be >= 1, got {args.host_mode}")
    if args.write_modes is not None:
        from absorber_opt.io.files import check_output_dir

        check_output_dir(args.write_modes, "--write-modes")  # before any work: new or ours


def _designs(args, ident) -> dict:
    """The study designed on the identified host and on its own (model) host."""
    from absorber_opt.analysis.ema import identified_host
    from absorber_opt.design.study import load_study

    study = load_study(args.design)
    if getattr(study.problem(), "is_modal", False):
        # its points are the FE model's dofs, not the measured ones: no mapping to guess
        raise InputError(
            f"{args.design}: --design takes a 1-DOF study; for a modal study write the "
            "identified modes with --write-modes DIR and name DIR/identified.toml as the "
            "study's [host] model (its dofs are the measured points)"
        )
    host = identified_host(ident, args.host_mode - 1)
    method = study.methods[0]
    opts = study.solver_options.get(method, {})
    out = {"host": host.as_dict(), "model_host": study.host.as_dict(), "designs": {}}
    for label, h in (("measured", host), ("model", study.host)):
        sol = study.problem(h).solve(method, **opts)
        if not sol.success:
            raise SolveError(f"{args.design}: the design on the {label} host: {sol.status}")
        out["designs"][label] = sol.as_dict()
    return out


#: UFF's directions 1-6 as the dof components of a model file's labels
_COMPONENTS = ("T1", "T2", "T3", "R1", "R2", "R3")


def _identified_model(ident, frf):
    """The identified modes on dofs ``g<node>.<component>`` of the measured channels (a
    channel measured in a negative direction flips its shapes' sign)."""
    from dataclasses import replace

    import numpy as np

    model = ident.modal_model()  # refuses shapes that are not mass-normalised
    by_name = {c.name: c for c in frf.responses}
    labels, signs = [], []
    for d in model.dofs:
        c = by_name.get(d)
        if c is None or not c.node or not 1 <= abs(c.direction or 0) <= 6:
            raise InputError(
                f"{frf.source}: --write-modes: channel {d!r} names no node and direction "
                "(UFF 58 records do)"
            )
        labels.append(f"g{int(c.node)}.{_COMPONENTS[abs(c.direction) - 1]}")
        signs.append(1.0 if c.direction > 0 else -1.0)
    if len(set(labels)) < len(labels):
        raise InputError(f"{frf.source}: --write-modes: two channels measure one dof")
    hub = labels[list(model.dofs).index(model.attachment_dof)]
    shapes = model.shapes * np.array(signs)[:, None]
    return replace(model, dofs=tuple(labels), shapes=shapes, meta={"attachment_dof": hub})


def _write_modes(dest: str, ident, frf) -> None:
    """``--write-modes``: the UFF 55 file and the model file naming it, as one folder."""
    from pathlib import Path

    from absorber_opt.io.export import toml_text
    from absorber_opt.io.files import atomic_dir, write_text_atomic
    from absorber_opt.io.uff import write_uff_modes

    model = _identified_model(ident, frf)
    doc = {
        "meta": {
            "title": f"modes identified from {Path(frf.source).name} ({ident.method})",
            "source": str(frf.source),
        },
        "modes": {
            "file": "identified_modes.uff",
            "units": "SI",
            "attachment_dof": model.attachment_dof,
        },
    }
    notes = [
        "Modes identified by absorber_opt from the records [meta] source names: mass-",
        "normalised shapes at the measured points, the driving point as attachment dof; the",
        "damping ratios are the identified ones (in the UFF file). Only these modes are known.",
    ]
    with atomic_dir(dest, "--write-modes") as tmp:
        write_uff_modes(tmp / "identified_modes.uff", model)
        write_text_atomic(tmp / "identified.toml", toml_text(doc, notes))


@singular_as_input("records")
def handler(args) -> int:
    from absorber_opt.analysis.ema import (
        comparison_table,
        identification_warnings,
        identify,
        plot_stabilisation,
        table_text,
    )
    from absorber_opt.cli._records import load_frf

    _check(args)
    if args.plot is not None:
        from absorber_opt.io.files import check_output_file, png_is_ours

        check_output_file(args.plot, "--plot", png_is_ours)  # before any work: new or ours
    frf = load_frf(args)
    ident = identify(frf, args.method, **_options(args, args.method))
    for line in identification_warnings(ident, frf.frequencies_hz):
        print(f"warning: {line}", file=sys.stderr)
    results = [ident]
    if args.compare:
        other = "half-power" if args.method == "lscf" else "lscf"
        results.append(identify(frf, other, **_options(args, other)))
    model_f = model_phi = None
    if args.model_modes:
        from absorber_opt.analysis.records import read_uff_modes

        model_f, model_phi = read_uff_modes(args.model_modes, frf.responses)
    rows = comparison_table(results, model_f, model_phi)
    extra = _designs(args, ident) if args.design else {}
    if args.write_modes is not None:
        _write_modes(args.write_modes, ident, frf)
    if args.plot:
        if ident.stabilisation is not None:
            plot_stabilisation(ident, frf, args.plot)
        else:
            frf.plot(args.plot)
    if args.json:
        d = {"source": frf.source, "frf": frf.as_dict()}
        d.update(ident.as_dict())
        if args.compare:
            d["other_method"] = results[1].as_dict()
        if args.compare or args.model_modes:
            d["comparison"] = rows
        d.update(extra)
        d["plot"] = args.plot
        print_json(d)
        return 0
    print(
        f"{frf.source}: {ident.method} on {frf.estimator} {frf.form or 'FRF'} of "
        f"{', '.join(frf.names)} to {frf.reference.name}, {ident.band_hz[0]:g}-"
        f"{ident.band_hz[1]:g} Hz"
    )
    print(table_text(rows))
    if ident.mass_normalised:
        masses = ", ".join(f"{ident.modal_mass(r):.4g}" for r in range(ident.n_modes))
        print(f"modal masses at {ident.points[ident.driving_point]}: {masses} kg")
    for res in results:
        if res.rayleigh is not None:
            a, b = res.rayleigh
            print(f"Rayleigh fit ({res.method}): alpha = {a:.4g} 1/s, beta = {b:.4g} s")
    if extra:
        for label in ("measured", "model"):
            s = extra["designs"][label]
            host = extra["host"] if label == "measured" else extra["model_host"]
            print(
                f"design on the {label} host (m {host['mass_kg']:.4g} kg, k "
                f"{host['stiffness_N_per_m']:.5g} N/m, c {host['damping_Ns_per_m']:.4g} N s/m):"
                f" objective {s['objective']:.5g}"
            )
            for i, a in enumerate(s["absorbers"], 1):
                print(
                    f"  absorber {i}: m {a['mass_kg']:.4g} kg, k {a['stiffness_N_per_m']:.5g} "
                    f"N/m, c {a['damping_Ns_per_m']:.4g} N s/m ({a['tuning_hz']:.4g} Hz, "
                    f"zeta {a['damping_ratio']:.4g})"
                )
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0
