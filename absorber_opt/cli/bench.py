"""``absorber-opt bench [--json] [--quick]``: the toolkit's speed ratios, one BLAS thread.

The benchmarks run in a fresh interpreter (``python -m absorber_opt.bench.frf``) started with
``OPENBLAS_NUM_THREADS=1`` (and ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``) in its
environment: BLAS reads the variable when numpy is first imported, which in this process
has already happened. See :mod:`absorber_opt.bench.frf` for what is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from absorber_opt.errors import SolveError

SINGLE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmarks: FRF against python-control, the design sweep (1 BLAS thread)",
        description="Measure, in one run on one BLAS thread, the toolkit's FRF of a 404-state "
        "beam with absorbers at 2000 frequencies against python-control, and the design "
        "sweep (designs per second, IPOPT warm-started against SLSQP). Times are the best "
        "of a few repetitions; spreads are the timing noise.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="small sizes (a smoke test, seconds)")
    p.set_defaults(func=_run)


def run_benchmarks(quick: bool = False) -> dict:
    """Run :mod:`absorber_opt.bench.frf` in a single-threaded subprocess; its JSON result."""
    cmd = [sys.executable, "-m", "absorber_opt.bench.frf"] + (["--quick"] if quick else [])
    proc = subprocess.run(
        cmd, env={**os.environ, **SINGLE_THREAD}, capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise SolveError(f"benchmark process exited with {proc.returncode}: {last}")
    return json.loads(proc.stdout)


def _text(r: dict) -> str:
    f = r["frf"]
    lines = [
        f"FRF: {f['states']} states x {f['frequencies']} frequencies ({f['model']})",
        f"  toolkit ({f['method']}) {f['toolkit_s'] * 1e3:9.2f} ms  "
        f"(spread {100 * f['toolkit_spread']:.0f}% over {f['repeats']})",
        f"  python-control     {f['python_control_s'] * 1e3:9.2f} ms  "
        f"(spread {100 * f['python_control_spread']:.0f}%, slycot {f['slycot']})",
        f"  speedup {f['speedup']:.1f}x, max relative difference {f['max_rel_diff']:.2e} "
        f"(target >= 50x, <= 1e-8)",
        f"  error vs refined direct solve: toolkit {f['reference']['toolkit_rel_err']:.1e}, "
        f"python-control {f['reference']['python_control_rel_err']:.1e}",
        f"  same beam in physical coordinates: difference {f['physical']['max_rel_diff']:.1e} "
        f"(toolkit error {f['physical']['toolkit_rel_err']:.1e}, python-control "
        f"{f['physical']['python_control_rel_err']:.1e}: ill-conditioned stiffness)",
    ]
    s = r.get("sweep")
    if s is None:
        lines.append("sweep: not available (absorber_opt.bench.sweep missing)")
    else:
        lines.append(
            "sweep: "
            + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in s.items()
                if not isinstance(v, str | list | dict)
            )
        )
    lines.append(f"threads: {r['threads']}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json

    result = run_benchmarks(args.quick)
    print_json(result) if args.json else print(_text(result))
    return 0
