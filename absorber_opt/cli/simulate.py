"""``absorber-opt simulate [MODEL] DESIGN.json --load KIND ...``: time-domain response.

The full model with the design's absorbers attached (as ``absorber-opt frf`` attaches
them), and the bare structure beside it, under one force at ``--load-dof`` (default the
model's attachment dof): rotor harmonics at a speed (``harmonic``), a linear run-up
(``runup``), a random force from a PSD table or a white band (``random``), a triangular
impulse, a step, or a measured force record (CSV). Propagated exactly in the attached
model's complex modes ([`absorber_opt.analysis.time_domain`][], which says how).

Reports, per output (displacements, m; each absorber's stroke, m, and force on the
structure, N): RMS, peak, chosen percentiles of ``|y|``, and damage-equivalent ranges from
rainflow counting (``--wohler-m``, over ``--n-eq`` cycles; default one per second). With
``--out DIR``: ``summary.json``, ``summary.csv`` and plots (time history, spectrum, and the
run-up envelope against speed), written as one folder, completely or not at all.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from pathlib import Path

from absorber_opt.cli import seed
from absorber_opt.errors import InputError

LOADS = ("harmonic", "runup", "random", "impulse", "step", "record")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="time-domain response with a design's absorbers, beside the bare structure",
        description="Simulate the model with a design's absorbers attached, and the bare "
        "structure, under a harmonic, run-up, random, impulse, step or recorded force. "
        "Exact modal propagation; RMS, peak, percentiles and rainflow damage-equivalent "
        "ranges of each output. SI units, Hz, rpm.",
    )
    p.add_argument("model", nargs="?", default="test_beam", help="model file or shipped name")
    p.add_argument("design", metavar="DESIGN.json", help="design whose absorbers to attach")
    p.add_argument("--method", choices=("lumped", "fem"), help="beam model (default lumped)")
    p.add_argument("--segments", type=int, metavar="N", help="beam segments/elements (10)")
    p.add_argument("--load", choices=LOADS, required=True, help="kind of force")
    p.add_argument("--rpm", type=float, help="harmonic: shaft speed, rpm")
    p.add_argument("--rpm-range", type=float, nargs=2, metavar=("RPM0", "RPM1"), help="runup")
    p.add_argument("--orders", type=float, nargs="+", default=[1.0], help="harmonic orders")
    p.add_argument("--amplitudes", type=float, nargs="+", help="N per order (default 1 each)")
    p.add_argument("--speed-exponent", type=float, default=0.0, help="runup: A ~ rpm^p")
    p.add_argument("--psd", metavar="FILE.csv", help="random: rows of f_hz, psd_N2_per_hz")
    p.add_argument("--psd-level", type=float, metavar="S", help="random: white, N^2/Hz")
    p.add_argument("--band", type=float, nargs=2, metavar=("F1", "F2"), help="white band, Hz")
    p.add_argument("--seed", type=seed, default=0, help="random: generator seed (0)")
    p.add_argument("--amplitude-n", type=float, default=1.0, help="impulse peak / step, N")
    p.add_argument("--width-s", type=float, help="impulse: base width, s (4 samples)")
    p.add_argument("--start-s", type=float, default=0.0, help="impulse/step onset, s")
    p.add_argument("--record", metavar="FILE.csv", help="record: rows of time_s, force_N")
    p.add_argument("--duration-s", type=float, default=10.0, help="record length, s (10)")
    p.add_argument("--rate-hz", type=float, default=2000.0, help="sample rate, Hz (2000)")
    p.add_argument("--load-dof", help="dof the force acts at (the attachment dof)")
    p.add_argument("--output", nargs="+", metavar="DOF", help="displacement outputs")
    p.add_argument("--max-mode-hz", type=float, help="modal method: highest mode kept, Hz")
    p.add_argument(
        "--integrator",
        choices=("auto", "state-space", "modal"),
        default="auto",
        help="whole attached model, or bare modes + absorbers (auto: by size)",
    )
    p.add_argument("--start", choices=("rest", "steady"), default="rest", help="initial state")
    p.add_argument("--settle-s", type=float, default=0.0, help="statistics skip this start, s")
    p.add_argument("--percentiles", type=float, nargs="+", default=[95.0, 99.0])
    p.add_argument("--wohler-m", type=float, nargs="+", default=[4.0], help="S-N exponents")
    p.add_argument("--n-eq", type=float, help="DEL equivalent cycles (1 per second)")
    p.add_argument("--out", metavar="DIR", help="folder for plots and the summary")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def read_two_columns(path: str, what: str) -> tuple[list[float], list[float]]:
    """Two numeric columns of a CSV file (a first header row is skipped)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: {what}: cannot read ({exc})") from None
    xs, ys = [], []
    for i, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or row[0].lstrip().startswith("#"):
            continue
        try:
            x, y = (float(v) for v in row[:2])
        except ValueError:
            if i == 1 and not xs:
                continue  # a header
            raise InputError(f"{path}: {what}: line {i}: need two numbers, got {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputError(f"{path}: {what}: line {i}: non-finite value")
        xs.append(x)
        ys.append(y)
    if len(xs) < 2:
        raise InputError(f"{path}: {what}: need at least two rows")
    return xs, ys


def _need(args, name: str, kind: str):
    v = getattr(args, name.replace("-", "_"))
    if v is None:
        raise InputError(f"--{name}: required with --load {kind}")
    return v


def build_load(args: argparse.Namespace):
    """The [`Load`][absorber_opt.analysis.time_domain.Load] the arguments ask for."""
    from absorber_opt.analysis import time_domain as td

    kind, T, fs = args.load, args.duration_s, args.rate_hz
    amps = args.amplitudes or [1.0] * len(args.orders)
    if len(amps) != len(args.orders):
        raise InputError("--amplitudes: give one per order (--orders)")
    if kind == "harmonic":
        return td.harmonic(_need(args, "rpm", kind), args.orders, amps, T, fs)
    if kind == "runup":
        r0, r1 = _need(args, "rpm-range", kind)
        return td.run_up(r0, r1, T, fs, args.orders, amps, args.speed_exponent)
    if kind == "random":
        if args.psd is not None:
            f, s = read_two_columns(args.psd, "psd")
            try:
                return td.random_psd(f, s, T, fs, args.seed)
            except InputError as exc:
                raise InputError(f"{args.psd}: {exc}") from None
        level = _need(args, "psd-level", kind)
        f1, f2 = args.band if args.band else (0.0, fs / 2)
        return td.white_band(level, f1, f2, T, fs, args.seed)
    if kind == "impulse":
        width = args.width_s if args.width_s is not None else 4.0 / fs
        return td.impulse(args.amplitude_n, width, T, fs, args.start_s)
    if kind == "step":
        return td.step(args.amplitude_n, T, fs, args.start_s)
    t, f = read_two_columns(_need(args, "record", kind), "record")
    try:
        return td.record(t, f, fs)
    except InputError as exc:
        raise InputError(f"{args.record}: {exc}") from None


def _check_args(args: argparse.Namespace) -> None:
    for name in ("duration_s", "rate_hz"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"--{name.replace('_', '-')}: must be positive, got {v!r}")
    if not (math.isfinite(args.settle_s) and 0 <= args.settle_s < args.duration_s):
        raise InputError("--settle-s: must be >= 0 and below --duration-s")
    if any(not (0 <= p <= 100) for p in args.percentiles):
        raise InputError("--percentiles: each between 0 and 100")
    if any(not (math.isfinite(m) and m > 0) for m in args.wohler_m):
        raise InputError("--wohler-m: each must be positive")
    if args.n_eq is not None and not (math.isfinite(args.n_eq) and args.n_eq > 0):
        raise InputError("--n-eq: must be positive")
    if args.max_mode_hz is not None and not (args.max_mode_hz > 0):
        raise InputError("--max-mode-hz: must be positive")


def _summaries(dm, Y, load, args) -> dict:
    """Statistics and DELs of each output after ``--settle-s``."""
    from absorber_opt.analysis import time_domain as td

    keep = load.time_s >= args.settle_s
    n_eq = args.n_eq if args.n_eq is not None else max(1.0, args.duration_s - args.settle_s)
    out = {}
    for name, y in zip(dm.outputs, Y, strict=True):
        s = td.statistics(y[keep], args.percentiles)
        s["del"] = {f"m{m:g}": td.damage_equivalent_load(y[keep], m, n_eq) for m in args.wohler_m}
        out[name] = s
    return out


def _plots(folder: Path, load, runs: dict, title: str) -> list[str]:
    """time_history.png, spectrum.png and (run-ups) runup_envelope.png in ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import scipy.signal

    t = load.time_s
    first = next(iter(runs["design"][0].outputs))
    written = []
    fig, ax = plt.subplots(figsize=(8, 4))
    for label, (dm, Y) in runs.items():
        ax.plot(t, Y[dm.outputs.index(first)], lw=0.7, label=label)
    ax.set(xlabel="time (s)", ylabel=f"{first} (m)", title=title)
    ax.legend()
    fig.savefig(folder / "time_history.png", dpi=110)
    written.append("time_history.png")
    ax.clear()
    for label, (dm, Y) in runs.items():
        y = Y[dm.outputs.index(first)]
        f, p = scipy.signal.welch(y, load.rate_hz, nperseg=min(len(y), 8192))
        ax.semilogy(f[1:], p[1:], lw=0.8, label=label)
    ax.set(xlabel="frequency (Hz)", ylabel=f"PSD of {first} (m^2/Hz)", title=title)
    ax.legend()
    fig.savefig(folder / "spectrum.png", dpi=110)
    written.append("spectrum.png")
    if load.kind == "runup":
        ax.clear()
        win = max(1, len(t) // 400)
        n = len(t) // win * win
        for label, (dm, Y) in runs.items():
            y = np.abs(Y[dm.outputs.index(first)][:n]).reshape(-1, win).max(axis=1)
            ax.plot(load.rpm[:n].reshape(-1, win).mean(axis=1), y, label=label)
        ax.set(xlabel="rotor speed (rpm)", ylabel=f"envelope of |{first}| (m)", title=title)
        ax.legend()
        fig.savefig(folder / "runup_envelope.png", dpi=110)
        written.append("runup_envelope.png")
    plt.close(fig)
    return written


def _csv_text(summary: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "output", "statistic", "value"])
    for case in ("design", "bare"):
        for name, stats in summary[case].items():
            for key, v in stats.items():
                for k2, v2 in v.items() if isinstance(v, dict) else [(None, v)]:
                    w.writerow([case, name, f"{key}_{k2}" if k2 else key, repr(v2)])
    return buf.getvalue()


def _write(dest: str, summary: dict, load, runs: dict, title: str) -> None:
    from absorber_opt.io.files import atomic_dir

    with atomic_dir(dest, "--out") as tmp:
        summary["plots"] = _plots(tmp, load, runs, title)
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
        (tmp / "summary.csv").write_text(_csv_text(summary))


def _check_devices(absorbers, path) -> None:
    """Refuse, naming the design file, a device with no time-domain model (hysteretic)."""
    from absorber_opt.analysis.time_domain import _device

    for i, a in enumerate(absorbers):
        try:
            _device(a)
        except InputError as exc:  # "absorbers: why": now with the file and the absorber
            why = str(exc).removeprefix("absorbers: ")
            raise InputError(f"{path}: absorbers[{i}].device: {why}") from None


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.analysis import time_domain as td
    from absorber_opt.cli import print_json
    from absorber_opt.cli.frf import _attach, _model, _tip

    _check_args(args)
    if args.out is not None:
        from absorber_opt.io.files import check_output_dir

        check_output_dir(args.out, "--out")  # before any work
    load = build_load(args)
    bare, method, _ = _model(args)
    design, each = _attach(bare, args)
    _check_devices(design.absorbers, args.design)
    load_dof = args.load_dof or _tip(bare)
    outs = args.output or [load_dof]
    for d in [load_dof, *outs]:
        if d not in bare.dofs:
            raise InputError(f"--load-dof/--output: {d!r} is not a dof of {args.model}")
    runs = {}
    runs_of = (("design", design.absorbers, each, design.inerter_to), ("bare", (), (), ()))
    for label, absorbers, at, to in runs_of:
        dm = td.prepare(
            bare,
            absorbers,
            at,
            load_dof,
            outs,
            args.rate_hz,
            args.max_mode_hz,
            args.integrator,
            to,
        )
        runs[label] = (dm, td.propagate(dm, load, args.start, show_progress=not args.json))
    dm = runs["design"][0]
    summary = {
        "model": str(args.model),
        "design_file": str(args.design),
        "load": {"kind": load.kind, **load.params, "dof": load_dof},
        "duration_s": args.duration_s,
        "rate_hz": args.rate_hz,
        "samples": int(load.force.size),
        "settle_s": args.settle_s,
        "integrator": {"method": dm.method, **dm.info},
        "design_outputs": list(dm.outputs),
        "design": _summaries(dm, runs["design"][1], load, args),
        "bare": _summaries(runs["bare"][0], runs["bare"][1], load, args),
    }
    if args.out is not None:
        _write(args.out, summary, load, runs, f"{args.model}: {load.kind} at {load_dof}")
    if args.json:
        print_json(summary)
        return 0
    _print(summary, method)
    return 0


def _print(summary: dict, method) -> None:
    integ = summary["integrator"]
    print(
        f"{summary['model']} ({method or 'model'}): {summary['load']['kind']} load at "
        f"{summary['load']['dof']}, {summary['samples']} samples, {integ['method']} "
        f"propagation of {integ['states']} states"
    )
    print(f"{'output':>22} {'case':>7} {'RMS':>12} {'peak':>12}")
    for case in ("design", "bare"):
        for name, s in summary[case].items():
            print(f"{name:>22} {case:>7} {s['rms']:12.4e} {s['peak']:12.4e}")
