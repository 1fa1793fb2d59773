"""The toolkit's benchmarks: speed ratios measured in one run, one BLAS thread.

Run as ``python -m absorber_opt.bench.frf [--quick]`` (prints one JSON object) or through
``absorber-opt bench``, which starts that module in a subprocess with
``OPENBLAS_NUM_THREADS=1`` (and the OpenMP/MKL equivalents) set in its environment, so that
the variable is in place before numpy is first imported: BLAS reads it once, at load time,
and a ratio of two codes is only meaningful on the same number of threads.

``frf``: the driving-point receptance at 2000 frequencies of two modal models with two
absorbers (0.22 and 0.28 kg) attached at the tip, the case the FRF engine is built for:

- 404 states: the test beam (lumped, 200 segments, Rayleigh damping as fitted) in its
  mass-normalised modal coordinates ([`absorber_opt.analysis.lti.modal_coordinates`][]);
- 6404 states: a uniform cantilever of the test beam's bending stiffness and mass per
  length in 3200 closed-form modes (``beta_r L`` roots of ``1 + cos cosh = 0``, tip value
  of each mass-normalised shape ``2 (-1)^(r+1) / sqrt(m L)``) with the beam's Rayleigh
  damping.

For each: the **bound**, the time of the one division per (mode, frequency) pair that no
kernel avoids (``numpy.divide`` over the same pairs in the kernel's cache-sized blocks,
measured here), the **kernel**
([`absorber_opt.analysis.lti.modal_sum`][absorber_opt.analysis.frf_engine.modal_sum] and the
absorbers'
coupling, with the model's modal data ready), the **toolkit** call
([`absorber_opt.analysis.lti.receptance`][], checks included) and, at 404 states, python-control's
``frequency_response`` on the equivalent balanced ``StateSpace``. The machine is shared,
so every repetition times all of them in turn, in CPU time of the benchmark thread; times
are the best of the repetitions, ratios those of the best times, with the range of the
per-repetition ratios as their spread. The
verdicts are the targets: kernel within 5x the bound, python-control (with slycot) at least
200x slower than the toolkit at 404 states. ``frf.reference``: the error of each against an
iteratively refined direct solve (residuals in extended precision) at a few frequencies.
``frf.tail_boom`` (full run only): the tail boom FE model at about 6400 states, 2000
frequencies, model building and the solve (eigen-decompositions included) timed apart, with
its error against sparse direct solves at five frequencies. python-control is not run at
6404 states: its ``frequency_response`` solves a Hessenberg system of 6404 states per
frequency, minutes for 2000 of them.

``sweep``: the design-engine benchmark, `absorber_opt.bench.sweep.sweep_benchmark`.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable

import numpy as np

SEGMENTS = 200
LARGE_MODES = 3200
N_FREQUENCIES = 2000
BAND_HZ = (0.5, 100.0)
# (mass kg, stiffness N/m, damping N s/m): two absorbers near the beam's first two modes
ABSORBERS = ((0.2248, 3549.9, 0.2825), (0.2804, 17703.0, 0.7048))
TARGET_BOUND_RATIO = 5.0
TARGET_PYTHON_CONTROL_RATIO = 200.0
TAIL_BOOM_ELEMENTS = 532  # 3197 dofs with two absorbers: 6394 states


def _interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, list[float]]:
    """Each function timed once per repetition, in turn (so load changes hit all alike).

    CPU time of this thread (``time.thread_time``; BLAS runs on it with one thread), not
    wall time: on a shared machine the time the OS gives to other processes would stretch
    long calls and not short ones, and bias every ratio.
    """
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t = time.thread_time()
            fn()
            times[name].append(time.thread_time() - t)
    return times


def _ratio(num: list[float], den: list[float]) -> dict:
    """Ratio of the best times, and the range of the per-repetition ratios (the spread)."""
    r = np.asarray(num) / np.asarray(den)
    return {"best": min(num) / min(den), "min": float(r.min()), "max": float(r.max())}


def _refined(mck, b: np.ndarray, s: np.ndarray, w: float, steps: int = 3) -> complex:
    """s.x for (K - w^2 M + i w C) x = b: LU, then residuals in extended precision."""
    D = mck.K - w * w * mck.M + 1j * w * mck.C
    x = np.linalg.solve(D, b.astype(complex))
    Dl, bl = D.astype(np.clongdouble), b.astype(np.clongdouble)
    for _ in range(steps):
        r = bl - Dl @ x.astype(np.clongdouble)
        x = x + np.linalg.solve(D, r.astype(complex))
    return complex(s @ x)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def _absorbers():
    from absorber_opt.absorber import Absorber

    return [Absorber(m, k, c) for m, k, c in ABSORBERS]


def _beam_case(segments: int):
    """The test beam in modal coordinates, absorbers at the tip: (model, point, beam)."""
    from absorber_opt.analysis import lti
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble

    beam = assemble(load_structure(), "lumped", segments)
    modal = lti.modal_coordinates(beam)
    u = modal.meta["shapes"][beam.index(beam.attachment_dof)]
    model = lti.attach(modal, _absorbers(), u)
    return model, np.concatenate([u, np.zeros(len(ABSORBERS))]), beam


def _cantilever_roots(n: int) -> np.ndarray:
    """beta_r L of a uniform cantilever: roots of 1 + cos x cosh x = 0."""
    from scipy.optimize import brentq

    x = (np.arange(1, n + 1) - 0.5) * np.pi  # exact in float64 beyond the first few
    for r in range(min(n, 8)):
        x[r] = brentq(lambda t: np.cos(t) + 1.0 / np.cosh(t), x[r] - 0.5, x[r] + 0.5)
    return x


def _cantilever_case(n_modes: int):
    """A uniform cantilever in closed-form modes, absorbers at the tip: (model, point)."""
    from absorber_opt.analysis import lti
    from absorber_opt.model import MCK
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import beam_rayleigh

    b = load_structure()
    L, EI, m = b.length, b.bending_stiffness, b.mass_per_length
    lam = _cantilever_roots(n_modes) ** 4 * EI / (m * L**4)  # rad^2/s^2
    alpha, beta = beam_rayleigh(b)
    tip = 2.0 * (-1.0) ** np.arange(n_modes) / np.sqrt(m * L)  # kg^-1/2
    meta = {lti.MODAL_FORM: n_modes}
    dofs = tuple(f"mode{r + 1}" for r in range(n_modes))
    modal = MCK(
        np.eye(n_modes), np.diag(alpha + beta * lam), np.diag(lam), dofs, (alpha, beta), meta
    )
    model = lti.attach(modal, _absorbers(), tip)
    return model, np.concatenate([tip, np.zeros(len(ABSORBERS))])


MODAL_FORM_STATES = 25_000
TARGET_MODAL_FORM_MB = 500.0
TARGET_MODAL_FORM_S = 0.2


def modal_form_timing(states: int = MODAL_FORM_STATES, n_frequencies: int = N_FREQUENCIES):
    """The uniform cantilever of ``states`` states (closed-form modes, two absorbers at
    the tip) as a [`ModalForm`][absorber_opt.analysis.modal_form.ModalForm]: build and FRF times
    (wall),
    the FRF's method, and the largest memory traced while building and solving
    (``tracemalloc``: numpy's arrays included); the modal data (frequencies, damping
    ratios, tip shapes) are computed before. `modal_form_memory` runs it in a
    fresh process and adds that process's peak resident memory."""
    import tracemalloc

    from absorber_opt.analysis import lti
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import beam_rayleigh

    n_modes = states // 2 - len(ABSORBERS)
    f = np.linspace(*BAND_HZ, n_frequencies)
    lti.receptance(lti.modal_form([10.0], [0.01], [[1.0]], ["p"]), f, "p", ["p"])  # warm-up
    t = time.perf_counter()  # numba's import and cached loops: once per process, apart
    load_s = _load_kernel()
    load_s = time.perf_counter() - t if load_s is None else load_s
    b = load_structure()  # the modal data, as a modal model's file would give it
    L, EI, m = b.length, b.bending_stiffness, b.mass_per_length
    w = _cantilever_roots(n_modes) ** 2 * np.sqrt(EI / (m * L**4))  # rad/s
    alpha, beta = beam_rayleigh(b)
    zeta = (alpha / w + beta * w) / 2.0
    tip = 2.0 * (-1.0) ** np.arange(n_modes) / np.sqrt(m * L)  # kg^-1/2
    tracemalloc.start()
    t = time.perf_counter()  # the build: the model from its modal data, absorbers attached
    form = lti.modal_form(w / (2 * np.pi), zeta, tip[None, :], ["tip"])
    model = lti.attach(form, _absorbers(), "tip")
    build = time.perf_counter() - t
    t = time.perf_counter()
    _, method = lti.receptance_method(model, f, "tip", ["tip"])
    frf = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {
        "states": 2 * model.n,
        "frequencies": n_frequencies,
        "method": method,
        "build_s": build,
        "frf_s": frf,
        "kernel_load_s": load_s,
        "traced_peak_mb": peak / 2**20,
    }


def _load_kernel() -> float | None:
    """Load the compiled FRF loops (numba's import, its disk cache or a compile) and run
    each once on small arrays, so the timed FRF is the kernel's work alone; returns None
    (the caller times it) or 0.0 without numba. The first FRF of a process pays this."""
    from absorber_opt.analysis import frf_kernel

    if frf_kernel.numba_loops() is None:
        return 0.0
    lam, c, w = np.array([1.0, 4.0]), np.array([0.1, 0.2]), np.array([0.5, 1.5])
    for rows in (1, frf_kernel.FUSED_MAX_ROWS + 1):
        W = np.ones((rows, 2))
        frf_kernel.fused_sum(W, lam, c, w)
        frf_kernel.blocked_sum(W, lam, c, w)
    return None


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB: Linux's ``VmHWM`` (its own address
    space's high-water mark), else ``ru_maxrss``. A child's ``ru_maxrss`` starts at its
    parent's resident size when it was forked (Linux keeps it across ``execve``): run from
    the benchmark after its large solves, the modal-form row read 1348 MB where this reads
    185 MB.

    Returns
    -------
    float
        Peak resident memory, MB (2^20 bytes).
    """
    import resource

    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) / 1024  # kB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def modal_form_memory(states: int = MODAL_FORM_STATES, n_frequencies: int = N_FREQUENCIES):
    """`modal_form_timing` in a fresh process (so that its peak resident memory,
    ``ru_maxrss``, is this case's and not the rest of the benchmark's), with verdicts
    against the targets (< 500 MB, build + FRF < 0.2 s; before the modal form: 7.5 GB and
    a 16 s build at 25,000 states)."""
    import subprocess

    code = (
        "import json, sys; from absorber_opt.bench.frf import modal_form_timing, peak_rss_mb; "
        f"r = modal_form_timing({int(states)}, {int(n_frequencies)}); "
        "r['process_peak_mb'] = peak_rss_mb(); json.dump(r, sys.stdout)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ
    )
    r = json.loads(out.stdout)
    total = r["build_s"] + r["frf_s"]
    r["memory_verdict"] = _verdict(
        r["process_peak_mb"] < TARGET_MODAL_FORM_MB, f"< {TARGET_MODAL_FORM_MB:g} MB"
    )
    r["time_verdict"] = _verdict(total < TARGET_MODAL_FORM_S, f"< {TARGET_MODAL_FORM_S:g} s")
    r["before"] = "dense n x n matrices: 7.5 GB and a 16 s build (issue 21)"
    return r


def _bound_fn(n_modes: int, n_freq: int) -> Callable[[], None]:
    """One ``numpy.divide`` per (mode, frequency) pair, in the kernel's blocks."""
    from absorber_opt.analysis import frf_kernel

    rng = np.random.default_rng(0)
    blocks = frf_kernel.frequency_blocks(n_modes, n_freq)
    sizes = {blk.stop - blk.start for blk in blocks}
    bufs = {nb: rng.uniform(1.0, 2.0, (nb, n_modes)) for nb in sizes}

    def bound() -> None:
        for blk in blocks:
            x = bufs[blk.stop - blk.start]
            np.divide(1.0, x, out=x)  # 1/x, then x again: values stay in [0.5, 2]

    return bound


def _kernel_fn(model, point: np.ndarray, w: np.ndarray, kernel: str) -> Callable[[], object]:
    """The coupled modal sum with the model's modal data ready (the checks done once)."""
    from absorber_opt.analysis import lti

    plan = lti._plan(model, point)
    S = point[None, :]

    def run():
        return lti._coupled(plan.basis, plan.split, point, S, w, kernel=kernel)

    return run


def _case(model, point, f: np.ndarray, repeats: int, with_control: bool) -> dict:
    import control

    from absorber_opt.analysis import frf_kernel, lti

    w = 2 * np.pi * f
    n_modes = model.n - len(ABSORBERS)
    kernel = "numba" if frf_kernel.numba_loops() is not None else "numpy"
    fns = {
        "bound": _bound_fn(n_modes, len(f)),
        "kernel": _kernel_fn(model, point, w, kernel),
        "toolkit": lambda: lti.receptance(model, f, point, [point]),
    }
    if kernel == "numba":
        fns["numpy_kernel"] = _kernel_fn(model, point, w, "numpy")
    if with_control:
        sys_ = lti.state_space(model, [point], [point], balance=True)
        fns["python_control"] = lambda: control.frequency_response(sys_, w)
    for fn in fns.values():  # warm-up: imports, compilation, first-call allocations
        fn()
    t = _interleaved(fns, repeats)
    h, method = lti.receptance_method(model, f, point, [point])
    out = {
        "states": 2 * model.n,
        "modes": n_modes,
        "method": method,
        "kernel": kernel,
        **{f"{k}_s": min(v) for k, v in t.items()},
        "kernel_over_bound": _ratio(t["kernel"], t["bound"]),
        "toolkit_over_bound": _ratio(t["toolkit"], t["bound"]),
    }
    if "numpy_kernel" in t:
        out["numpy_kernel_over_bound"] = _ratio(t["numpy_kernel"], t["bound"])
    out["kernel_verdict"] = _verdict(
        out["kernel_over_bound"]["best"] <= TARGET_BOUND_RATIO, f"<= {TARGET_BOUND_RATIO:g}x"
    )
    if with_control:
        out["python_control_over_toolkit"] = _ratio(t["python_control"], t["toolkit"])
        hp = np.asarray(control.frequency_response(sys_, w).complex).reshape(-1)
        out["max_rel_diff"] = _rel(h[0], hp)
        out["python_control_verdict"] = _verdict(
            out["python_control_over_toolkit"]["best"] >= TARGET_PYTHON_CONTROL_RATIO,
            f">= {TARGET_PYTHON_CONTROL_RATIO:g}x",
        )
        probe = sorted({int(np.argmax(np.abs(h[0] - hp) / np.abs(hp))), 0, len(f) // 5})
        ref = np.array([_refined(model, point, point, w[i]) for i in probe])
        out["reference"] = {
            "frequencies_hz": [float(f[i]) for i in probe],
            "toolkit_rel_err": _rel(h[0, probe], ref),
            "python_control_rel_err": _rel(hp[probe], ref),
        }
    return out


def _verdict(ok: bool, target: str) -> str:
    return f"{'meets' if ok else 'misses'} target {target}"


def tail_boom_timing(n_elements: int = TAIL_BOOM_ELEMENTS, n_frequencies: int = N_FREQUENCIES):
    """The tail boom FE model with two absorbers at the hub: build and FRF times (CPU
    time of this thread, and the FRF's wall time; the FRF's includes its eigen-
    decompositions), and its largest relative error against sparse direct solves
    (``scipy.sparse.linalg.spsolve``) at a few frequencies."""
    from absorber_opt.analysis import lti
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.tail_boom import tail_boom_mck

    t = time.thread_time()
    mck = tail_boom_mck(load_structure("tail_boom"), n_elements)
    hub = mck.attachment_dof
    model = lti.attach(mck, _absorbers(), hub)
    build = time.thread_time() - t
    f = np.linspace(1.0, 300.0, n_frequencies)
    t, wall = time.thread_time(), time.perf_counter()
    h, method = lti.receptance_method(model, f, hub, [hub])
    frf_s, frf_wall_s = time.thread_time() - t, time.perf_counter() - wall
    probe = np.unique(np.linspace(0, n_frequencies - 1, 5).astype(int))
    ref = [_sparse_direct(model, hub, 2 * np.pi * f[i]) for i in probe]
    return {
        "states": 2 * model.n,
        "frequencies": n_frequencies,
        "method": method,
        "build_s": build,
        "frf_s": frf_s,
        "frf_wall_s": frf_wall_s,
        "direct_probe_hz": [float(f[i]) for i in probe],
        "max_rel_err_vs_direct": _rel(h[0, probe], np.array(ref)),
    }


def _sparse_direct(mck, dof: str, w: float) -> complex:
    """Driving-point receptance at ``dof`` by one sparse LU of ``K - w^2 M + i w C``."""
    import scipy.sparse
    import scipy.sparse.linalg

    M, C, K = (scipy.sparse.csc_array(X) for X in (mck.M, mck.C, mck.K))
    b = np.zeros(mck.n, complex)
    b[mck.index(dof)] = 1.0
    return complex(
        scipy.sparse.linalg.spsolve((K - w * w * M + 1j * w * C).tocsc(), b)[mck.index(dof)]
    )


def frf_benchmark(
    n_frequencies: int = N_FREQUENCIES,
    segments: int = SEGMENTS,
    large_modes: int = LARGE_MODES,
    repeats: int = 7,
    tail_boom: bool = True,
    modal_form_size: tuple[int, int] = (MODAL_FORM_STATES, N_FREQUENCIES),
) -> dict:
    """The FRF engine against its bound and python-control (see the module docstring)."""
    from absorber_opt.analysis import lti

    f = np.linspace(*BAND_HZ, n_frequencies)
    model, point, beam = _beam_case(segments)
    small = _case(model, point, f, repeats, with_control=True)
    small["model"] = f"test beam, lumped {segments} segments, in modal coordinates"
    # the same system in physical coordinates, for the record (ill-conditioned in float64)
    tip = beam.attachment_dof
    physical = lti.attach(beam, _absorbers(), tip)
    h_modal = lti.receptance(model, f, point, [point])[0]
    small["physical_vs_modal_max_rel_diff"] = _rel(
        lti.receptance(physical, f, tip, [tip])[0], h_modal
    )
    model_l, point_l = _cantilever_case(large_modes)
    large = _case(model_l, point_l, f, repeats, with_control=False)
    large["model"] = f"uniform cantilever, {large_modes} closed-form modes"
    try:
        from control.exception import slycot_check

        slycot = bool(slycot_check())
    except ImportError:  # pragma: no cover - older python-control
        slycot = False
    return {
        "frequencies": int(n_frequencies),
        "band_hz": list(BAND_HZ),
        "repeats": repeats,
        "slycot": slycot,
        "cases": [small, large],
        "tail_boom": tail_boom_timing() if tail_boom else None,
        "modal_form": modal_form_memory(*modal_form_size),
    }


def sweep(n_speeds: int, repeats: int = 3) -> dict | None:
    """The design-engine sweep benchmark (best of ``repeats``), or None if it is not there.

    Each solver's time is its best over the repetitions, with its ``*_spread``; the
    solutions are deterministic, so the objective differences are those of any one run.
    """
    try:
        from absorber_opt.bench.sweep import sweep_benchmark
    except ImportError:
        return None
    runs = [sweep_benchmark(n_speeds) for _ in range(repeats)]
    out = dict(runs[0])
    for name in ("ipopt", "slsqp"):
        times = [r[f"{name}_s"] for r in runs]
        out[f"{name}_s"] = min(times)
        out[f"{name}_spread"] = (max(times) - min(times)) / min(times)
        out[f"{name}_designs_per_s"] = out["solves"] / min(times)
    out["ratio"] = out["slsqp_s"] / out["ipopt_s"]
    out["build_s"] = min(r["build_s"] for r in runs)
    out["ipopt_rebuilt_each_speed_designs_per_s"] = out["solves"] / (
        out["ipopt_s"] + out["solves"] * out["build_s"]
    )
    out["repeats"] = repeats
    from absorber_opt.bench.sweep import command_benchmark

    out["command"] = command_benchmark(min(n_speeds, 400), repeats=3 if repeats > 1 else 1)
    return out


def run(quick: bool = False) -> dict:
    """All benchmarks. ``quick``: fewer frequencies, speeds and repetitions (for tests)."""
    if quick:
        frf = frf_benchmark(
            200,
            segments=200,
            large_modes=400,
            repeats=2,
            tail_boom=False,
            modal_form_size=(2000, 200),
        )
    else:
        frf = frf_benchmark()
    return {
        "threads": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")},
        "quick": quick,
        "frf": frf,
        "sweep": sweep(20, repeats=1) if quick else sweep(1000),
    }


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    json.dump(run(quick="--quick" in argv), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
