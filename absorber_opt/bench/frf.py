"""The toolkit's benchmarks: speed ratios measured in one run, one BLAS thread.

Run as ``python -m absorber_opt.bench.frf [--quick]`` (prints one JSON object) or through
``absorber-opt bench``, which starts that module in a subprocess with
``OPENBLAS_NUM_THREADS=1`` (and the OpenMP/MKL equivalents) set in its environment, so that
the variable is in place before numpy is first imported: BLAS reads it once, at load time,
and a ratio of two codes is only meaningful on the same number of threads.

``frf``: the tip receptance of the test beam (lumped, 200 segments, Rayleigh damping as
fitted) with the thesis's two absorbers at the tip: 202 dofs, 404 states, at 2000
frequencies (0.5 to 100 Hz). The toolkit (:func:`absorber_opt.analysis.lti.receptance`) against
python-control's ``frequency_response`` on the equivalent ``StateSpace``
(:func:`absorber_opt.analysis.lti.state_space`, balanced). The model is given to both in the beam's
mass-normalised modal coordinates (:func:`absorber_opt.analysis.lti.modal_coordinates`, all 200
modes, absorbers attached through the tip's modal participation): the same system as the
physical one, but well-conditioned. In physical coordinates the stiffness matrix (the
inverse of a 200-point flexibility matrix) spans ~10 decades, and any two float64 methods,
python-control included, differ there by ~1e-5 near the resonances; ``frf.physical``
reports that comparison too, and ``frf.reference`` the error of each against an
iteratively refined direct solve (residuals in extended precision) at a few frequencies.

``sweep``: the design-engine benchmark, :func:`absorber_opt.bench.sweep.sweep_benchmark`.

Every time is the best of a few repetitions; ``*_spread`` is (max - min) / min over them,
the timing noise.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable

import numpy as np

SEGMENTS = 200
N_FREQUENCIES = 2000
BAND_HZ = (0.5, 100.0)


def _best(fn: Callable[[], object], repeats: int) -> tuple[float, float, object]:
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    best = min(times)
    return best, (max(times) - best) / best, out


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


def frf_benchmark(
    n_frequencies: int = N_FREQUENCIES, segments: int = SEGMENTS, repeats: int = 3
) -> dict:
    """Toolkit FRF against python-control's on a 404-state beam with absorbers."""
    import control

    from absorber_opt.analysis import lti
    from absorber_opt.design.study import load_study
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble

    # the shipped beam study's reference design: two lightly damped absorbers on the tip
    absorbers = list(load_study("beam_absorbers").reference_absorbers)
    beam = assemble(load_structure(), "lumped", segments)
    tip = beam.attachment_dof
    modal = lti.modal_coordinates(beam)
    u = modal.meta["shapes"][beam.index(tip)]
    model = lti.attach(modal, absorbers, u)
    point = np.concatenate([u, np.zeros(len(absorbers))])
    f = np.linspace(*BAND_HZ, n_frequencies)
    w = 2 * np.pi * f

    def toolkit():
        return lti.receptance(model, f, point, [point])[0]

    def python_control():
        sys_ = lti.state_space(model, [point], [point], balance=True)
        return np.asarray(control.frequency_response(sys_, w).complex).reshape(-1)

    toolkit()  # warm-up: imports, first-call allocations
    t_s, t_spread, h = _best(toolkit, repeats)
    p_s, p_spread, hp = _best(python_control, repeats)
    _, method = lti.receptance_method(model, f[:3], point, [point])

    # the same system in physical coordinates, for the record (ill-conditioned in float64)
    physical = lti.attach(beam, absorbers, tip)
    h_phys = lti.receptance(physical, f, tip, [tip])[0]
    sys_phys = lti.state_space(physical, [tip], [tip], balance=True)
    hp_phys = np.asarray(control.frequency_response(sys_phys, w).complex).reshape(-1)

    probe = sorted({int(np.argmax(np.abs(h - hp) / np.abs(hp))), 0, n_frequencies // 5})
    ref = np.array([_refined(model, point, point, w[i]) for i in probe])
    ti = physical.index(tip)
    e = np.zeros(physical.n)
    e[ti] = 1.0
    ref_phys = np.array([_refined(physical, e, e, w[i]) for i in probe])
    try:
        from control.exception import slycot_check

        slycot = bool(slycot_check())
    except ImportError:  # pragma: no cover - older python-control
        slycot = False
    return {
        "model": f"test beam, lumped {segments} segments, Rayleigh damping, thesis absorbers "
        "at the tip, in modal coordinates",
        "states": 2 * model.n,
        "frequencies": int(n_frequencies),
        "band_hz": list(BAND_HZ),
        "method": method,
        "toolkit_s": t_s,
        "python_control_s": p_s,
        "speedup": p_s / t_s,
        "max_rel_diff": _rel(h, hp),
        "toolkit_spread": t_spread,
        "python_control_spread": p_spread,
        "repeats": repeats,
        "slycot": slycot,
        "reference": {
            "frequencies_hz": [float(f[i]) for i in probe],
            "toolkit_rel_err": _rel(h[probe], ref),
            "python_control_rel_err": _rel(hp[probe], ref),
        },
        "physical": {
            "max_rel_diff": _rel(h_phys, hp_phys),
            "toolkit_rel_err": _rel(h_phys[probe], ref_phys),
            "python_control_rel_err": _rel(hp_phys[probe], ref_phys),
            "modal_vs_physical_max_rel_diff": _rel(h, h_phys),
        },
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
    return out


def run(quick: bool = False) -> dict:
    """All benchmarks. ``quick``: fewer frequencies, speeds and repetitions (for tests)."""
    frf = frf_benchmark(200, repeats=1) if quick else frf_benchmark()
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
