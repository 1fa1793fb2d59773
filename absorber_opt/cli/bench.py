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
        description="Measure, in one run on one BLAS thread, the FRF engine at 404 and 6404 "
        "states (2000 frequencies) against the division-limited bound measured on this "
        "machine and against python-control, the tail boom FE model at ~6400 states, and the "
        "design sweep (designs per second, IPOPT warm-started against SLSQP). Times are the "
        "best of a few repetitions in CPU time; ratios are of the best times, with the "
        "range of the per-repetition ratios.",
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


def _range(r: dict) -> str:
    return f"{r['best']:.1f}x (per repetition {r['min']:.1f}-{r['max']:.1f})"


def _frf_lines(f: dict) -> list[str]:
    lines = [f"FRF, {f['frequencies']} frequencies, {f['repeats']} repetitions (best times):"]
    for c in f["cases"]:
        lines += [
            f"  {c['states']} states ({c['model']}), method {c['method']}:",
            f"    division bound     {c['bound_s'] * 1e3:9.2f} ms  (measured on this machine)",
            f"    kernel ({c['kernel']:5s})     {c['kernel_s'] * 1e3:9.2f} ms  "
            f"{_range(c['kernel_over_bound'])} the bound: {c['kernel_verdict']}",
            f"    toolkit call       {c['toolkit_s'] * 1e3:9.2f} ms  "
            f"{_range(c['toolkit_over_bound'])} the bound",
        ]
        if "numpy_kernel_s" in c:
            lines.append(
                f"    kernel (numpy)     {c['numpy_kernel_s'] * 1e3:9.2f} ms  "
                f"{_range(c['numpy_kernel_over_bound'])} the bound (without the 'fast' extra)"
            )
        if "python_control_s" in c:
            ref = c["reference"]
            lines += [
                f"    python-control     {c['python_control_s'] * 1e3:9.2f} ms  "
                f"{_range(c['python_control_over_toolkit'])} the toolkit (slycot "
                f"{'yes' if f['slycot'] else 'no'}): {c['python_control_verdict']}",
                f"    error vs refined direct solve: toolkit {ref['toolkit_rel_err']:.1e}, "
                f"python-control {ref['python_control_rel_err']:.1e}",
            ]
    tb = f.get("tail_boom")
    if tb:
        verdict = "meets" if tb["frf_s"] <= 10.0 else "misses"
        lines.append(
            f"  tail boom FE, {tb['states']} states: {tb['method']} FRF {tb['frf_s']:.1f} s CPU "
            f"({verdict} target < 10 s; wall {tb['frf_wall_s']:.1f} s), model build "
            f"{tb['build_s']:.1f} s"
        )
    return lines


def _text(r: dict) -> str:
    lines = _frf_lines(r["frf"])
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
    threads = ", ".join(f"{k}={v}" for k, v in r["threads"].items())
    lines.append(f"threads: {threads}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json

    result = run_benchmarks(args.quick)
    print_json(result) if args.json else print(_text(result))
    return 0
