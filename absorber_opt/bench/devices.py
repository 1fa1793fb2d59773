"""Benchmark: each device's hinf design cost against the TMD's on the same 1-DOF host.

The host is 1 kg at 1 Hz, undamped; one absorber of mass ratio 0.05 tuned within the
band 0.5 to 1.6 Hz, damping ratio in (0.01, 0.6) (the hysteretic device: loss factor in
(0.01, 1)), inertance ratio in (0, 0.2) (``series``: (0.001, 0.2)); the objective is the
peak amplification over the band, solved by ``DesignProblem.solve("ipopt")``, build
included. Every repetition solves the TMD and each device in turn (so load changes hit
all alike), in CPU time of this process; a device's ratio is the median of the per-
repetition ratios device / TMD, with their range as its spread. The outputs (velocity,
acceleration, stroke, transmitted force, base excitation) are each the TMD's hinf of that
output, timed the same way. The rows ``2 x <device>`` put two absorbers of mass ratios
0.03 and 0.02 (the same bounds) on the same host, their ratio against ``2 x tmd``'s.
Target (issue 22): each device and output within 2x the TMD's cost.
``python -m absorber_opt.bench.devices [--quick]`` prints JSON.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

BAND_HZ = (0.5, 1.6)
DEVICES = {
    "tmd": {},
    "tmdi": {"inertance_ratio": (0.0, 0.2)},
    "parallel": {"inertance_ratio": (0.0, 0.2)},
    "series": {"inertance_ratio": (0.001, 0.2)},
    "hysteretic": {"loss_factor": (0.01, 1.0)},
}
#: the outputs (issue 22), each a TMD's hinf of that output: ``hinf`` keyword arguments
OUTPUTS = {
    "velocity": {"output": "velocity"},
    "acceleration": {"output": "acceleration"},
    "stroke": {"output": ("stroke", 0)},
    "force": {"output": "force"},
    "base relative": {"load": "base"},
    "base absolute acc.": {"output": "acceleration", "load": "base", "motion": "absolute"},
}
TARGET_RATIO = 2.0
#: the mass ratios of the two-absorber rows ``2 x <device>``
PAIR_MASS_RATIOS = (0.03, 0.02)
PAIR = "2 x "


def problem(name: str):
    """The hinf problem of ``name``: one absorber of the device, or the TMD's output, or
    (``"2 x <device>"``) two of the device."""
    from absorber_opt.absorber import Host
    from absorber_opt.design.objectives import hinf
    from absorber_opt.design.outputs import Output
    from absorber_opt.design.problem import DesignProblem

    p = DesignProblem(Host.from_frequency(1.0, 1.0, 0.0))
    if name in OUTPUTS:
        kw = dict(OUTPUTS[name])
        if isinstance(kw.get("output"), tuple):
            kw["output"] = Output(*kw["output"])
        p.add_absorber(0.05, (0.01, 0.6), BAND_HZ)
        p.minimize(hinf(BAND_HZ, **kw))
        return p
    device = name.removeprefix(PAIR)
    zeta = None if device == "hysteretic" else (0.01, 0.6)
    for mu in PAIR_MASS_RATIOS if name.startswith(PAIR) else (0.05,):
        p.add_absorber(mu, zeta, BAND_HZ, device=device, **DEVICES[device])
    p.minimize(hinf(BAND_HZ))
    return p


def _solve(name: str) -> tuple[float, float, int, bool, float]:
    """(CPU s, wall s, iterations, success, objective) of one build and solve."""
    c0, t0 = time.process_time(), time.perf_counter()
    sol = problem(name).solve("ipopt")
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    return cpu, wall, int(sol.iterations), bool(sol.success), float(sol.objective)


def run(quick: bool = False) -> dict:
    repeats = 2 if quick else 7
    names = [*DEVICES, *OUTPUTS, *(PAIR + d for d in DEVICES)]
    for name in names:  # first solves load libraries and compile: not timed
        _solve(name)
    raw: dict[str, list] = {name: [] for name in names}
    for _ in range(repeats):
        for name in names:
            raw[name].append(_solve(name))
    rows = []
    for name, runs in raw.items():
        tmd = [r[0] for r in raw[PAIR + "tmd" if name.startswith(PAIR) else "tmd"]]
        cpu = [r[0] for r in runs]
        ratios = [c / t for c, t in zip(cpu, tmd, strict=True)]
        rows.append(
            {
                "device": name,
                "cpu_s": statistics.median(cpu),
                "wall_s": statistics.median(r[1] for r in runs),
                "iterations": sorted({r[2] for r in runs}),
                "success": all(r[3] for r in runs),
                "objective": runs[-1][4],
                "ratio": statistics.median(ratios),
                "ratio_min": min(ratios),
                "ratio_max": max(ratios),
            }
        )
    return {
        "host": "1 kg at 1 Hz, undamped",
        "band_hz": list(BAND_HZ),
        "repeats": repeats,
        "target_ratio": TARGET_RATIO,
        "rows": rows,
    }


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv[1:])))
