"""``absorber-opt bench [--json] [--quick]``: the toolkit's speed targets, one BLAS thread.

Each benchmark module (``absorber_opt.bench.frf`` with the sweep, ``modal``, ``nabs``,
``devices``, ``commands``) runs in a fresh interpreter started with
``OPENBLAS_NUM_THREADS=1`` (and ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``) in its
environment: BLAS reads the variable when numpy is first imported, which in this process
has already happened. ``absorber_opt.bench.simulate`` (a 2-core target) runs with the
BLAS variables removed, as does the ``reproduce`` command inside ``commands``. Every
module runs whatever the others took or whether they failed; a failed one is reported
as such, and :mod:`absorber_opt.bench.targets` gives every target a row with a verdict
only on what was measured. See each module for what it measures.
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
        help="benchmarks: FRF against python-control, the design sweep, N-absorber designs "
        "(1 BLAS thread)",
        description="Measure, in one run on one BLAS thread: the FRF engine at 404 and 6404 "
        "states (2000 frequencies) against the division-limited bound measured on this "
        "machine and against python-control, the tail boom FE model at ~6400 states and a "
        "25,000-state modal model; the commands users run (design, sweep against a "
        "warm-started SLSQP loop, frf, reproduce) as subprocesses; hinf (against SLSQP on a "
        "grid, with its true peak) and h2 designs with 1-64 absorbers on a 1-DOF host; the "
        "modal design of the tail boom with 4-32 absorbers; each device and output against "
        "the TMD; and the time-domain checks. Every target row is measured and reported, a "
        "verdict given only on what was measured. Times are CPU times over repetitions (the "
        "median or the best, as each row says), with their range; rows carry their "
        "iteration counts.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--quick",
        action="store_true",
        help="small sizes (a smoke test); the reduced rows are named and not judged",
    )
    p.set_defaults(func=_run)


def _run_module(module: str, what: str, quick: bool, single_thread: bool = True) -> dict:
    """Run ``python -m module [--quick]`` in a subprocess, with one BLAS thread (or the
    BLAS variables removed: the default settings); its JSON result."""
    cmd = [sys.executable, "-m", module] + (["--quick"] if quick else [])
    if single_thread:
        env = {**os.environ, **SINGLE_THREAD}
    else:
        env = {k: v for k, v in os.environ.items() if k not in SINGLE_THREAD}
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise SolveError(f"{what} process exited with {proc.returncode}: {last}")
    return json.loads(proc.stdout)


def run_benchmarks(quick: bool = False) -> dict:
    """`absorber_opt.bench.frf` (FRF and design sweep) in a single-threaded process."""
    return _run_module("absorber_opt.bench.frf", "benchmark", quick)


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
            f"incl. eigen-decomposition ({verdict} target < 10 s; wall "
            f"{tb['frf_wall_s']:.1f} s), model build {tb['build_s']:.1f} s"
        )
        if "max_rel_err_vs_direct" in tb:
            lines.append(
                f"    error vs sparse direct solve at {len(tb['direct_probe_hz'])} frequencies: "
                f"{tb['max_rel_err_vs_direct']:.1e}"
            )
    return lines


# the throughput target applies to the fastest IPOPT form: stacked if measured, else sequential
SWEEP_TARGETS = (
    ("stacked_ratio", ">=", 3.0, "{:.2f}x"),
    ("stacked_max_relative_objective_diff", "<=", 1e-8, "{:.1e}"),
    ("ratio", ">=", 3.0, "{:.2f}x"),
    ("max_relative_objective_diff", "<=", 1e-8, "{:.1e}"),
)
SWEEP_LABELS = {
    "stacked_ratio": "IPOPT stacked / SLSQP",
    "stacked_max_relative_objective_diff": "stacked: max rel. objective diff.",
    "ratio": "IPOPT sequential / SLSQP",
    "max_relative_objective_diff": "sequential: max rel. objective diff.",
}
ROW = "  {:<34} {:>12}   {:<11} {}"


def _verdict(value: float, op: str, limit: float) -> str:
    ok = value >= limit if op == ">=" else value <= limit
    return "met" if ok else "NOT MET"


def _target_rows(d: dict, labels: dict[str, str], targets: tuple, quick: bool) -> list[str]:
    """One row per target: value, target and verdict (none for --quick's small sizes)."""
    rows = []
    for key, op, limit, fmt in targets:
        if key in d:
            target = f"{op} {fmt.format(limit)}"
            verdict = "not judged (--quick)" if quick else _verdict(d[key], op, limit)
            rows.append(ROW.format(labels[key], fmt.format(d[key]), target, verdict))
    return rows


def _sweep_text(s: dict | None, quick: bool = False) -> list[str]:
    if s is None:
        return ["sweep: not available (absorber_opt.bench.sweep missing)"]
    lo, hi = s.get("rpm_range", (float("nan"), float("nan")))
    lines = [
        f"Design sweep: {s['solves']} solves over {lo:g} to {hi:g} rpm, IPOPT against SLSQP",
        ROW.format("", "value", "target", "verdict"),
    ]
    names = {
        "ipopt": "IPOPT sequential (warm-started)",
        "stacked": "IPOPT stacked (one NLP)",
        "slsqp": "SLSQP",
    }
    for key, name in names.items():
        if f"{key}_designs_per_s" in s:
            notes = []
            if s.get(f"{key}_spread") is not None:
                notes.append(f"spread {100 * s[f'{key}_spread']:.0f} %")
            if s.get(f"{key}_failures") is not None:
                notes.append(f"{s[f'{key}_failures']} failed")
            if s.get(f"{key}_success") is False:
                notes.append("FAILED")
            rate = f"{s[f'{key}_designs_per_s']:.4g}/s"
            lines.append(f"  {name:<34} {rate:>12}   {', '.join(notes)}".rstrip())
    targets = SWEEP_TARGETS if "stacked_ratio" in s else SWEEP_TARGETS[2:]
    if "stacked_ratio" in s:  # the sequential form is shown for comparison, not judged
        lines.append(ROW.format(SWEEP_LABELS["ratio"], f"{s['ratio']:.2f}x", "", "").rstrip())
        targets = SWEEP_TARGETS[:2]
    lines += _target_rows(s, SWEEP_LABELS, targets, quick)
    c = s.get("command")
    if c is not None:  # issue 21's row (its verdict in the Targets table): the command
        lines.append(
            f"  sweep command ({c['path']} path, {c['solves']} speeds) / SLSQP loop, CPU: "
            f"{c['ratio']:.2f}x ({c['ratio_min']:.2f}-{c['ratio_max']:.2f} over "
            f"{c['repeats']}), {100 * c['no_worse_share']:.0f} % no worse; command wall "
            f"{c.get('command_wall_s', float('nan')):.3g} s, CPU {c['command_cpu_s']:.3g} s"
        )
    if "ipopt_rebuilt_each_speed_designs_per_s" in s:
        lines.append(
            f"  IPOPT rebuilt at every speed (estimate): "
            f"{s['ipopt_rebuilt_each_speed_designs_per_s']:.4g} designs per second"
        )
    return lines


def _text(r: dict) -> str:
    """The readable form: a table per benchmark with a verdict per target."""
    quick = bool(r.get("quick"))
    threads = ", ".join(
        f"{k}={v if v is not None else 'unset'}" for k, v in r.get("threads", {}).items()
    )
    return "\n".join(
        [
            *_frf_lines(r["frf"]),
            "",
            *_sweep_text(r.get("sweep"), quick),
            "",
            f"threads: {threads}",
        ]
    )


def run_modal_benchmark(quick: bool = False) -> dict:
    """`absorber_opt.bench.modal` (modal hinf solve times) in a single-threaded process."""
    return _run_module("absorber_opt.bench.modal", "modal benchmark", quick)


def _modal_text(m: dict) -> str:
    """The modal benchmark's lines (issues 11 and 21)."""
    rows = lambda key, what: ", ".join(  # noqa: E731
        f"{r[what]} {r['time_s']:.3g} s"
        + ("" if r.get("success", True) else " (FAILED)")
        + (f" ({r['model_dofs']}-dof mesh)" if "model_dofs" in r else "")
        for r in m[key]
    )
    targets = [
        f"  30 modes, {t['absorbers']} absorbers: CPU median {t['cpu_s']:.3g} s "
        f"({t['cpu_min_s']:.3g}-{t['cpu_max_s']:.3g}), wall median {t['wall_median_s']:.3g} s, "
        f"over {t['repeats']}; iterations {','.join(map(str, t['iterations_each']))}"
        for t in m.get("targets", [])
    ]
    return "\n".join(
        [
            f"modal design ({m['model']}, {m['objective']}), best wall times:",
            *targets,
            f"  by modes (4 absorbers): {rows('by_modes', 'modes')}",
            f"  by absorbers (30 modes): {rows('by_absorbers', 'absorbers')}",
        ]
    )


def run_nabs_benchmark(quick: bool = False) -> dict:
    """`absorber_opt.bench.nabs` (N absorbers, hinf and h2) in a single-threaded process."""
    return _run_module("absorber_opt.bench.nabs", "N-absorber benchmark", quick)


def _slsqp_note(r: dict) -> str:
    """The SLSQP-on-a-grid alternative beside a hinf row (its time and true peak)."""
    if "slsqp_grid" not in r:
        return ""
    g = r["slsqp_grid"]
    ratio = r.get("slsqp_over_ipopt", {}).get("median")
    vs = "" if ratio is None else f", {ratio:.2f}x IPOPT's"
    t = g.get("cpu_s", g["time_s"])
    return f" [SLSQP 2000-pt grid {t:.3g} s{vs}, true peak {g['true_peak']:.9g}]"


def _nabs_series(kind: str, d: dict, quick: bool) -> list[str]:
    rows = ", ".join(
        f"N={r['absorbers']} {r.get('cpu_s', r['time_s']):.3g} s ({r['iterations']} it"
        f"{'' if r['success'] else ', FAILED'})" + _slsqp_note(r)
        for r in d["rows"]
    )
    exp = "n/a" if d["exponent"] is None else f"{d['exponent']:.2f}"
    engine = d["rows"][-1].get("engine") if d["rows"] else ""
    exp += f" (the {engine} rows)" if engine and d["exponent"] is not None else ""
    skipped = f"; not run: N={d['skipped']}" if d["skipped"] else ""
    # the verdicts are the Targets table's (targets.rows), on the sizes it names
    return [f"  {kind}: {rows}{skipped}", f"    growth exponent in N {exp}"]


def _nabs_text(m: dict, quick: bool = False) -> str:
    """The N-absorber benchmark's lines (issue 13)."""
    return "\n".join(
        [
            f"N absorbers on a 1-DOF host ({m['host']}), one IPOPT design (CPU median of "
            f"{m.get('repeats', 1)}, build included):",
            *_nabs_series(
                f"hinf over {m['band_hz'][0]:g}-{m['band_hz'][1]:g} Hz", m["hinf"], quick
            ),
            *_nabs_series("h2 (all frequencies)", m["h2"], quick),
        ]
    )


def run_devices_benchmark(quick: bool = False) -> dict:
    """:mod:`absorber_opt.bench.devices` (each device's design cost / the TMD's)."""
    return _run_module("absorber_opt.bench.devices", "device benchmark", quick)


def run_commands_benchmark(quick: bool = False) -> dict:
    """:mod:`absorber_opt.bench.commands` (``design``, ``frf``, ``reproduce`` as commands)."""
    return _run_module("absorber_opt.bench.commands", "command benchmark", quick)


def run_simulate_benchmark(quick: bool = False) -> dict:
    """:mod:`absorber_opt.bench.simulate` with default threads (a 2-core target); not with
    ``quick`` (its model alone is the full size)."""
    if quick:
        return {"not_run": "--quick: the 6394-state model has no small size"}
    return _run_module("absorber_opt.bench.simulate", "simulate benchmark", False, False)


def _device_text(d: dict) -> list[str]:
    lines = [
        f"Devices on a 1-DOF host ({d['host']}), hinf over {d['band_hz'][0]:g}-"
        f"{d['band_hz'][1]:g} Hz, CPU median of {d['repeats']} (build included):"
    ]
    for x in d["rows"]:
        lines.append(
            f"  {x['device']:<10} {x['cpu_s']:.3g} s CPU (wall {x['wall_s']:.3g} s), "
            f"{x['ratio']:.2f}x the TMD ({x['ratio_min']:.2f}-{x['ratio_max']:.2f}), "
            f"iterations {','.join(map(str, x['iterations']))}"
            + ("" if x["success"] else ", FAILED")
        )
    return lines


def _command_text(c: dict) -> list[str]:
    lines = ["Commands as subprocesses (start-up included), beside the library calls:"]
    for name in ("design", "frf", "reproduce"):
        r = c.get(name)
        if r is None or "not_run" in r:
            lines.append(f"  {name}: not run" + (f" ({r['not_run']})" if r else ""))
        elif "error" in r:
            lines.append(f"  {name}: FAILED: {r['error']}")
        elif isinstance(r["wall_s"], dict):
            w, cpu, lib = r["wall_s"], r["cpu_s"], r["library"]
            lines.append(
                f"  {r['command']}: wall {w['median']:.3g} s ({w['min']:.3g}-{w['max']:.3g}), "
                f"CPU {cpu['median']:.3g} s over {w['runs']} runs; library call wall "
                f"{lib['wall_s']['median']:.3g} s, CPU {lib['cpu_s']['median']:.3g} s"
            )
        else:
            lines.append(
                f"  {r['command']}: wall {r['wall_s']:.3g} s, CPU {r['cpu_s']:.3g} s "
                f"(workers included), {r['env']}"
            )
    return lines


def _simulate_text(s: dict) -> list[str]:
    cases = ", ".join(f"{k} {v['total_s']:.3g} s" for k, v in s["cases"].items())
    return [
        f"simulate ({s['model']}, {s['states']} states, {s['samples']} samples, "
        f"{s['method']}, {s['modes_kept']} modes; default threads): model "
        f"{s['model_s']:.3g} s, prepare + propagate: {cases}"
    ]


def _section_text(result: dict, name: str, fn) -> list[str]:
    """A module's lines, or one line saying it failed or was not run."""
    d = result.get(name)
    if d is None or "not_run" in d:
        return [f"{name}: not run" + (f" ({d['not_run']})" if d else "")]
    if "error" in d:
        return [f"{name}: FAILED: {d['error']}"]
    return fn(d)


RUNNERS = {
    "frf": "run_benchmarks",
    "modal": "run_modal_benchmark",
    "nabs": "run_nabs_benchmark",
    "devices": "run_devices_benchmark",
    "commands": "run_commands_benchmark",
    "simulate": "run_simulate_benchmark",
}


def run_all(quick: bool = False) -> dict:
    """Every module in turn, each whatever the others took; a failed one as its error."""
    import time

    mod = sys.modules[__name__]
    result, walls = {}, {}
    for name, runner in RUNNERS.items():
        t0 = time.perf_counter()
        try:
            result[name] = getattr(mod, runner)(quick)
        except (SolveError, OSError, ValueError) as e:  # json errors are ValueErrors
            result[name] = {"error": str(e)}
        walls[name] = time.perf_counter() - t0
    first = result.pop("frf")  # its FRF cases and the sweep, at the top level
    result["frf"] = first.get("frf", first)
    result["sweep"] = first.get("sweep", first)
    result["threads"] = first.get("threads", {})
    result["quick"] = quick
    result["module_wall_s"] = walls
    return result


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.bench import targets
    from absorber_opt.cli import print_json

    result = run_all(args.quick)
    result["targets"] = targets.rows(result, args.quick)
    if args.json:
        print_json(result)
        return 0
    r = result
    lines = [
        *_section_text(r, "frf", lambda f: _text(r).splitlines()),
        *_section_text(r, "modal", lambda m: _modal_text(m).splitlines()),
        *_section_text(r, "nabs", lambda m: _nabs_text(m, args.quick).splitlines()),
        *_section_text(r, "devices", _device_text),
        *_section_text(r, "commands", _command_text),
        *_section_text(r, "simulate", _simulate_text),
        "",
        *targets.text(result["targets"]),
        "",
        "module wall times: " + ", ".join(f"{k} {v:.0f} s" for k, v in r["module_wall_s"].items()),
    ]
    print("\n".join(lines))
    return 0
