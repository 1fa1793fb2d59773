"""``absorber-opt frf-estimate RECORDS --input CH``: H1/H2 FRFs and coherence (pyFRF)."""

from __future__ import annotations

import argparse
import os
import sys

from absorber_opt.cli import print_json
from absorber_opt.cli._records import add_estimation_arguments
from absorber_opt.errors import InputError

HELP = """\
Estimate FRFs of response channels to an excitation channel from measured time records
(UFF 58 time responses, ASCII or binary, or CSV with time_s) with pyFRF: Welch averaging
of windowed, overlapping segments (default hann window, 50 % overlap, about 16 averages),
H1 = S_fx/S_ff or H2 = S_xx/S_xf, and the ordinary coherence. The FRF keeps the measured
form, from the channels' quantities or units: displacement (m), velocity (m/s) or
acceleration (m/s^2) per force (N) gives receptance, mobility or accelerance. A CSV's
channels have no units: give --form (a warning says so), which the --uff file then keeps.

--uff OUT.uff writes the FRFs as UFF 58 (function type 4) with the coherence (type 6);
--plot FILE the magnitude, phase and coherence as PNG; `absorber-opt identify OUT.uff`
then identifies the modes.

JSON (--json): {"source", "reference", "responses": [{name, quantity, units, node,
 direction}], "form", "units", "estimator", "frequency_hz": [first, last],
 "resolution_hz", "lines", "driving_point", "window", "overlap", "segment_s", "averages",
 "coherence_min", "coherence_median", "uff", "plot"}.
Exit code 0; 2 for bad input (one line naming the file and what is wrong).
Needs the lab extra: pip install 'absorber_opt[lab]'.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "frf-estimate",
        help="H1/H2 FRFs and coherence from excitation and response records (pyFRF)",
        description=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("records", metavar="RECORDS", help="UFF 58 or CSV time records")
    add_estimation_arguments(p, required=True)
    p.add_argument("--uff", metavar="OUT.uff", help="write the FRFs as UFF 58")
    p.add_argument("--binary", action="store_true", help="with --uff: binary UFF 58")
    p.add_argument("--plot", metavar="FILE", help="write magnitude/phase/coherence PNG")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=handler)


def form_warning(frf) -> str:
    """One line: the FRFs' form is unknown, and the flag that gives it."""
    return (
        f"{frf.source}: FRF form unknown (the channels carry no quantity or units, as in a "
        "CSV): the FRFs are written without one and `identify` needs it; give --form "
        "receptance|mobility|accelerance (displacement, velocity or acceleration per N)"
    )


def handler(args) -> int:
    from absorber_opt.analysis.records import uff_is_ours
    from absorber_opt.cli._records import estimated
    from absorber_opt.io.files import check_output_file, png_is_ours

    seen = {os.path.realpath(args.records): "RECORDS"}  # an output never replaces an input
    for opt, path, ours in (("--uff", args.uff, uff_is_ours), ("--plot", args.plot, png_is_ours)):
        if path is not None:
            real = str(check_output_file(path, opt, ours))  # before any work: new or ours
            if real in seen:
                raise InputError(f"{opt}: {path}: is also {seen[real]}: name another file")
            seen[real] = opt
    frf = estimated(args)
    silent = [c for c in (frf.reference, *frf.responses) if not (c.quantity or c.units)]
    if not frf.form and silent:  # a ratio of stated non-FRF quantities is left as it is
        print(f"warning: {form_warning(frf)}", file=sys.stderr)
    if args.uff:
        frf.write_uff(args.uff, binary=args.binary)
    if args.plot:
        frf.plot(args.plot)
    d = frf.as_dict()
    d.update(uff=args.uff, plot=args.plot)
    if args.json:
        print_json(d)
        return 0
    print(
        f"{frf.source}: {frf.estimator} {frf.form or 'FRF'} of {', '.join(frf.names)} to "
        f"{frf.reference.name}; {frf.window} window, {frf.segment_s:g} s segments, "
        f"{frf.overlap:.0%} overlap, {frf.averages} averages; "
        f"{d['lines']} lines to {d['frequency_hz'][1]:g} Hz, resolution {d['resolution_hz']:g} Hz"
    )
    for name, lo, med in zip(frf.names, d["coherence_min"], d["coherence_median"], strict=True):
        print(f"  {name}: coherence median {med:.3f}, min {lo:.3f}")
    for what, path in (("FRFs", args.uff), ("plot", args.plot)):
        if path:
            print(f"  {what} written to {path}")
    return 0
