"""``absorber-opt estimate-force``: hub force harmonics from absorber responses."""

from __future__ import annotations

import argparse

from absorber_opt.cli import print_json
from absorber_opt.cli._records import singular_as_input
from absorber_opt.errors import InputError
from absorber_opt.io.limits import check

# analysis.lti.RESPONSE_QUANTITIES, not imported: the CLI starts without scipy
RESPONSE_QUANTITIES = ("displacement", "velocity", "acceleration")

#: Misfit probability below which the text output warns that the model is rejected.
MODEL_REJECT_P = 1e-3

HELP = """\
Estimate the hub force amplitudes at rotor orders (default 1/rev and 2/rev) from a record
of the absorber-mass responses, through the transfer functions hub force ->
absorber response of the FE tail boom with the absorbers attached at the hub (complex
least squares over all absorbers and orders; uncertainty from the residual).

The CSV has a header row, a time column time_s (s, uniform) and one column per absorber
(default absorber1,absorber2, in the order of the design's absorbers), displacements in m
(or velocities m/s, accelerations m/s^2 with --quantity). A UFF file of dataset 58 time
responses (ASCII or binary; lab extra) may stand in for the CSV: channel names, sampling
rate and the quantity measured are then the file's. The design is a JSON file with
an "absorbers" list: the design.json of `absorber-opt design STUDY --export DIR`, or the
output of `absorber-opt design STUDY --json` (its "best" solution is used); default: the
reference design of the shipped tail_boom_absorbers study.

JSON (--json): {"source", "rpm", "model", "design", "quantity", "channels", "noise_rms",
 "consistency" (reduced chi-square of the fit: ~1 when the model explains the record),
 "model_p_value" (probability of so large a misfit if the model is right; null with one
 column; the text output warns below 1e-3),
 "forces": [{"order", "frequency_hz", "amplitude_N", "amplitude_std_N", "phase_rad"}]}.
Amplitudes are zero-to-peak; phase of F cos(w t + phi), t from the record's time origin.
Exit code 0; 2 for bad input.
"""


def _orders(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--orders: expected numbers like 1,2, got {text!r}") from None


def _quantity(records, columns, given: str | None) -> str:
    """What the columns measure: as given, else the file's (UFF), else displacement."""
    known = {records.channels[c].quantity for c in columns} - {""}
    if len(known) > 1:
        raise InputError(f"{records.source}: columns measure different quantities: {known}")
    file_q = known.pop() if known else None
    if file_q is not None and file_q not in RESPONSE_QUANTITIES:
        raise InputError(f"{records.source}: columns measure {file_q}, not a motion")
    if given is not None and file_q is not None and given != file_q:
        raise InputError(f"{records.source}: --quantity {given}, but the file says {file_q}")
    return given or file_q or "displacement"


# --------------------------------------------------------------------------- the design
DEFAULT_STUDY = "tail_boom_absorbers"


def default_design():
    """The reference design of the shipped ``tail_boom_absorbers`` study (its
    ``[reference]`` absorbers), as [`Absorber`][absorber_opt.absorber.Absorber] objects: the
    design that ``estimate-force`` assumes when no ``--design`` is given."""
    from absorber_opt.design.study import load_study

    return load_study(DEFAULT_STUDY).reference_absorbers


def _find_absorbers(obj):
    """The first ``absorbers`` list in a JSON document (depth-first)."""
    if isinstance(obj, dict):
        if isinstance(obj.get("absorbers"), list):
            return obj["absorbers"]
        for v in obj.values():
            found = _find_absorbers(v)
            if found is not None:
                return found
    elif isinstance(obj, list):
        for v in obj:
            found = _find_absorbers(v)
            if found is not None:
                return found
    return None


def load_design(path) -> tuple:
    """Absorbers from a JSON file: the first ``absorbers`` list in it.

    A file in the export format (``design --export``, with a ``format`` key) is read by
    [`absorber_opt.io.export.read_design`][], with all its checks (derived values must agree
    with mass, stiffness and damping). Otherwise: the output of ``absorber-opt design STUDY
    --json`` (its best solution) or a file ``{"absorbers": [{"mass_kg": ..,
    "stiffness_N_per_m": .., "damping_Ns_per_m": ..}, ...]}``, in the order of the measured
    columns.
    """
    import math
    from pathlib import Path

    from absorber_opt.absorber import Absorber
    from absorber_opt.io.export import load_json, read_design, refuse_failed

    p = Path(path)
    doc = load_json(p)
    if isinstance(doc, dict) and "format" in doc:
        design = read_design(p)
        ends = [(i, t) for i, t in enumerate(design.inerter_to) if t is not None]
        if ends:  # its inerter's other end is not the hub this command attaches to
            i, t = ends[0]
            raise InputError(
                f"{p}: attachment.inerter_to[{i}]: {t!r}: estimate-force attaches each "
                "absorber at the hub alone; a tmdi whose inerter ends at a dof is not that"
            )
        return design.absorbers
    if isinstance(doc, dict) and "solutions" in doc:  # `design --json`: its best solution
        best, sols = doc.get("best"), doc["solutions"]
        if best is None:
            raise InputError(f"{p}: best: null: every solve failed, the file holds no design")
        if not isinstance(sols, dict) or not isinstance(sols.get(best), dict):
            raise InputError(f"{p}: solutions.{best}: missing (named by 'best')")
        doc = sols[best]
        refuse_failed(Path(f"{p}: solutions.{best}"), doc)
    elif isinstance(doc, dict):
        refuse_failed(p, doc)
    items = _find_absorbers(doc)
    if not items:
        raise InputError(f"{p}: absorbers: no 'absorbers' list found")
    out = []
    for i, a in enumerate(items):
        vals = []
        for k in ("mass_kg", "stiffness_N_per_m", "damping_Ns_per_m"):
            v = a.get(k) if isinstance(a, dict) else None
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"{p}: absorbers[{i}].{k}: missing or not a number")
            if v < 0 or (v == 0 and k != "damping_Ns_per_m"):
                raise InputError(f"{p}: absorbers[{i}].{k}: must be > 0, got {v}")
            vals.append(float(v))
        out.append(Absorber(*vals))
    return tuple(out)


def _check_model(path: str, model: str) -> None:
    """Refuse an exported design made for another structural model than ``--model``."""
    from pathlib import Path

    from absorber_opt.io.export import load_json

    doc = load_json(Path(path))  # already read and validated by load_design
    att = doc.get("attachment") if isinstance(doc, dict) else None
    made_for = att.get("model") if isinstance(att, dict) else None
    if isinstance(made_for, str) and made_for != Path(model).stem:
        raise InputError(
            f"{path}: attachment.model: the design was made for model {made_for!r}, "
            f"not {Path(model).stem!r} (--model)"
        )


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "estimate-force",
        help="estimate hub 1/rev and 2/rev forces from absorber-mass responses",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("csv", metavar="RECORD", help="record of the absorber responses (CSV/UFF)")
    p.add_argument("--rpm", type=float, required=True, help="tail rotor speed, rev/min")
    p.add_argument(
        "--design",
        help="JSON with an 'absorbers' list "
        "(default: the tail_boom_absorbers study's reference design)",
    )
    p.add_argument("--model", default="tail_boom", help="tail-boom model (default tail_boom)")
    p.add_argument("--orders", default="1,2", help="rotor orders, comma separated (1,2)")
    p.add_argument("--columns", help="absorber columns, comma separated (absorber1,...)")
    p.add_argument(
        "--quantity",
        choices=list(RESPONSE_QUANTITIES),
        help="what the columns measure (m, m/s, m/s^2); default the UFF file's, else m",
    )
    p.add_argument("--sampling-rate", type=float, help="Hz, for a CSV without time_s")
    p.add_argument("--json", action="store_true", help="print the estimate as JSON")
    p.set_defaults(func=handler)


def _plausible_options(args) -> None:
    """--rpm and --sampling-rate inside the plausible ranges, before any work."""
    check(args.rpm, "rotor_speed", "--rpm")
    if args.sampling_rate is not None:
        check(args.sampling_rate, "sampling_rate", "--sampling-rate")


@singular_as_input("csv")
def handler(args) -> int:
    from absorber_opt.analysis.records import read_records
    from absorber_opt.monitoring.force_estimation import estimate_from_record, model_transfer_fn

    _plausible_options(args)
    absorbers = load_design(args.design) if args.design else default_design()
    if args.design:
        _check_model(args.design, args.model)
    if args.columns:
        columns = [c.strip() for c in args.columns.split(",") if c.strip()]
    else:
        columns = [f"absorber{i + 1}" for i in range(len(absorbers))]
    if len(set(columns)) != len(columns):
        dup = next(c for c in columns if columns.count(c) > 1)
        raise InputError(f"--columns: {dup!r} given twice (one column per absorber)")
    if "time_s" in columns:
        raise InputError("--columns: 'time_s' is the record's time column, not an absorber")
    if len(columns) != len(absorbers):
        raise InputError(
            f"--columns: {len(columns)} columns for {len(absorbers)} absorbers in the design"
        )
    orders = _orders(args.orders)
    records = read_records(args.csv, columns, sampling_rate_hz=args.sampling_rate)
    series = records.series
    args.quantity = _quantity(records, columns, args.quantity)
    fn = model_transfer_fn(args.model, absorbers, args.quantity)
    est = estimate_from_record(
        series, args.rpm, fn, orders=orders, columns=columns, quantity=args.quantity
    )
    if args.json:
        d = {
            "source": series.source,
            "rpm": args.rpm,
            "model": args.model,
            "design": args.design or f"reference design of the {DEFAULT_STUDY} study",
        }
        d.update(est.as_dict())
        print_json(d)
    else:
        print(
            f"{series.source}: {args.rpm:g} rpm, model {args.model}, "
            f"design {args.design or 'the ' + DEFAULT_STUDY + ' reference'}, "
            f"{args.quantity} of {', '.join(columns)}"
        )
        for f in est.as_dict()["forces"]:
            print(
                f"  {f['order']:g}/rev ({f['frequency_hz']:.2f} Hz): "
                f"{f['amplitude_N']:.4g} +/- {f['amplitude_std_N']:.2g} N"
            )
        print(f"  consistency (reduced chi-square): {est.consistency:.3g}")
        pv = est.model_p_value
        if pv is not None and pv < MODEL_REJECT_P:
            print(
                f"  WARNING: the transfer functions do not explain the record (p = {pv:.2g}): "
                "the forces are biased beyond their stated uncertainty (model error, e.g. "
                "detuned absorbers or another design)"
            )
    return 0
