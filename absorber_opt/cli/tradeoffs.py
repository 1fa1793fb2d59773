"""``absorber-opt pareto`` and ``absorber-opt robustness``: what mass buys, what tolerances cost.

``pareto STUDY --budgets a:b:n --out DIR``: the optimum against the total mass-ratio budget
(epsilon-constraint, warm-started), with the budget's multiplier per kg; DIR receives
``pareto.csv`` and ``pareto.png``. On a modal study the budgets are in kg, and
``--strokes-m a:b:n`` gives the front against the absorbers' stroke limit instead.

``robustness STUDY``: the study's optimum and its reference design (if any) under the same
seeded Monte Carlo of host frequency, absorber tuning and damping tolerances and rotor
speed; with ``--robust N``, also the design that minimises the worst case over N scenarios
in one NLP (or, with ``--percentile P``, their P-th percentile: a CVaR NLP, then min-max
steps over the scenarios below it), shown beside the others under the same Monte Carlo.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from absorber_opt.cli import seed

PARETO_HELP = """\
The optimum against the total added mass: each budget (a total mass ratio on a 1-DOF
study, kg on a modal study) is solved in turn, warm-started from the last, by the
epsilon-constraint method. The table gives the objective and d obj / d kg, the budget's
multiplier: what the next kilogram buys (negative: more mass, lower objective); nan where
no single value exists (a footnote says why). On a modal study --strokes-m gives the front
against the absorbers' stroke limit (d obj / d m) instead.

--out DIR receives pareto.csv (every row) and pareto.png; --json prints the rows.
Exit code 0; 1 if a budget's solve fails; 2 for bad input.
"""
ROBUSTNESS_HELP = """\
The study's optimum (and its reference design, if any) under one seeded Monte Carlo of
tolerances, each relative and uniform: host natural frequency (--host-frequency-tol, 5 %),
absorber tuning (--tuning-tol, 2 %), absorber damping (--damping-tol, 20 %) and rotor
speed (--rpm-tol, 0). The table gives the objective J nominal, at the 50th and 95th
percentiles and in the worst scenario, and "red. p5": the reduction 1 - J/J_bare at the
5th percentile (95 % of the scenarios reduce the bare host's response by at least this).
J is each scenario's own dimensionless amplification, |X| k / F with k the scenario's host
stiffness (on a modal host the reference stiffness of its perturbed lowest mode): a
stiffer host is not counted as a smaller response; the reductions compare designs within
each scenario.

--robust N adds the design that minimises the worst case over N scenarios in one NLP
(drive, hinf or h2, on a 1-DOF or a modal study), or with --percentile P their P-th percentile,
evaluated under the same Monte Carlo. The rotor speed scales the drive frequencies and a
hinf objective's bands, on a 1-DOF or a modal study. --json prints {"tolerances",
"samples", "designs", "robust"}.
Exit code 0; 1 if a solve fails; 2 for bad input.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pareto",
        help="optimum against the total added mass (table + figure)",
        description=PARETO_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("study", help="study file or shipped study name")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--budgets",
        metavar="a:b:n",
        help="total mass budgets: mass ratios (1-DOF) or kg (modal study)",
    )
    g.add_argument("--strokes-m", metavar="a:b:n", help="stroke limits, m (modal study)")
    p.add_argument("--out", required=True, type=Path, help="output folder (created)")
    p.add_argument("--method", default="ipopt", choices=["ipopt", "penalty"])
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=_pareto)
    r = sub.add_parser(
        "robustness",
        help="Monte Carlo of tolerances; optional robust design",
        description=ROBUSTNESS_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("study", help="study file or shipped study name")
    r.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples (default 2000)")
    r.add_argument("--seed", type=seed, default=0, help="generator seed (0)")
    r.add_argument("--host-frequency-tol", type=float, default=0.05, help="relative, uniform")
    r.add_argument("--tuning-tol", type=float, default=0.02, help="relative, uniform")
    r.add_argument("--damping-tol", type=float, default=0.2, help="relative, uniform")
    r.add_argument("--rpm-tol", type=float, default=0.0, help="relative, uniform (drive, hinf)")
    r.add_argument("--robust", type=int, default=0, metavar="N", help="scenarios of a robust NLP")
    r.add_argument(
        "--percentile",
        type=float,
        default=100.0,
        metavar="P",
        help="percentile it minimises (default 100: worst case)",
    )
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=_robustness)


def _pareto(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json
    from absorber_opt.design.study import is_modal
    from absorber_opt.design.sweeps import parse_values
    from absorber_opt.design.tradeoffs import modal_pareto_front, pareto_front
    from absorber_opt.errors import InputError
    from absorber_opt.io.files import atomic_dir, load_toml, output_lock, resolve
    from absorber_opt.sweep import table_csv

    modal = is_modal(load_toml(resolve(args.study, "studies")))  # parsed, not built
    option = "--budgets" if args.budgets else "--strokes-m"
    text = args.budgets or args.strokes_m
    limits = parse_values(text, f"{option} {text!r}")
    if args.strokes_m and not modal:
        raise InputError(f"{args.study}: --strokes-m needs a modal study ([host] kind = 'modal')")
    with output_lock(args.out, "--out"):  # checked and held before the solves
        if modal:
            key = "stroke_m" if args.strokes_m else "total_mass_kg"
            rows = modal_pareto_front(args.study, limits, key, args.method)
        else:
            rows = pareto_front(args.study, limits, args.method)
        with atomic_dir(args.out, "--out") as tmp:
            (tmp / "pareto.csv").write_text(table_csv(rows))
            _pareto_figure(rows, tmp / "pareto.png")
    failed = sum(not r["success"] for r in rows)
    if args.json:
        nan = float("nan")
        print_json([{k: (None if v is nan or v != v else v) for k, v in r.items()} for r in rows])
        return 1 if failed else 0
    x, m = ("limit", "multiplier") if modal else ("budget_mass_kg", "multiplier_per_kg")
    unit = "m" if args.strokes_m else "kg"
    print(f"{'limit (' + unit + ')':>12} {'objective':>11} {'d obj / d ' + unit:>13}")
    for r in rows:
        print(f"{r[x]:12.4g} {r['objective']:11.5g} {r[m]:13.4g}")
    if any(r[m] != r[m] for r in rows):  # nan: say why, a reader takes it for a bug
        bounds = "" if modal else "the absorbers' own mass-ratio bounds hold too (a budget at "
        print(
            f"  nan: no single d obj / d {unit} there: the limit is not active (the optimum "
            "stays inside it), "
            + (bounds and bounds + "the sum of their lower or upper bounds), ")
            + "or the solve failed"
        )
    print(
        f"wrote {args.out / 'pareto.csv'} and pareto.png" + (f"; {failed} failed" if failed else "")
    )
    return 1 if failed else 0


def _pareto_figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["success"]]
    stroke = bool(rows) and rows[0].get("limit_key") == "stroke_m"
    x = "max_stroke_m" if stroke else "total_mass_kg"
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r[x] * (1e3 if stroke else 1.0) for r in ok], [r["objective"] for r in ok], "o-")
    ax.set_xlabel("largest absorber stroke (mm)" if stroke else "total absorber mass (kg)")
    ax.set_ylabel("objective (dimensionless)")
    what = "absorber stroke" if stroke else "added mass"
    ax.set_title(f"Pareto front: objective against {what}")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _robustness(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json
    from absorber_opt.design.study import load_study
    from absorber_opt.design.tradeoffs import (
        ROBUST_KINDS,
        Tolerances,
        monte_carlo,
        robust_design,
        scenarios,
    )
    from absorber_opt.errors import InputError, SolveError

    if not 1 <= args.samples <= 1_000_000 or not 0 <= args.robust <= 2000:
        raise InputError("--samples must be 1..1000000 and --robust 0..2000")
    if not 0 < args.percentile <= 100:
        raise InputError(f"--percentile must be in (0, 100], got {args.percentile:g}")
    tol = Tolerances(args.host_frequency_tol, args.tuning_tol, args.damping_tol, args.rpm_tol)
    if any(not 0 <= v < 0.5 for v in vars(tol).values()):
        raise InputError("tolerances must be in [0, 0.5)")
    st = load_study(args.study)
    prob = st.problem()
    prob.check()
    kind = prob.kind if prob.is_modal else prob.objective.kind
    if args.robust and kind not in ROBUST_KINDS:
        raise InputError(
            f"{args.study}: [objective] kind: --robust: the scenario-robust design takes "
            f"drive, hinf or h2 only, not {kind!r} (leave out --robust for the Monte Carlo)"
        )
    to = [i for i, spec in enumerate(st.specs) if spec.get("inerter_to") is not None]
    if args.robust and to:  # robust_design's scenario NLP has no inerter to a dof
        raise InputError(
            f"{st.source}: absorbers[{to[0]}].inerter_to: --robust: the scenario-robust "
            "design takes no tmdi with inerter_to (leave out --robust for the Monte Carlo)"
        )
    if args.robust and getattr(st, "stroke_m", None) is not None:  # robust_design refuses it
        raise InputError(
            f"{st.source}: [constraints] stroke_m: --robust: the scenario-robust design takes "
            "no stroke limit (leave out --robust for the Monte Carlo)"
        )
    sol = st.solve(st.methods[0])  # a modal study's design is checked on the full model
    if not sol.success:
        raise SolveError(f"the nominal design failed: {sol.status}")
    designs = {"optimum": sol.absorbers}
    if st.reference_absorbers is not None:
        designs[st.reference_label] = st.reference_absorbers
    value = None
    if args.robust:
        fac = scenarios(args.robust, len(st.specs), tol, args.seed + 1)
        robust, value, ok, status = robust_design(prob, fac, percentile=args.percentile)
        if ok and prob.is_modal:  # checked on the full model as the nominal design is
            _, why = st.verdict(robust)
            ok, status = why is None, why or status
        if not ok:
            raise SolveError(f"the robust design failed: {status}")
        designs["robust"] = robust
    mc = monte_carlo(prob, designs, args.samples, tol, args.seed)
    if args.json:
        print_json(
            {
                "tolerances": vars(tol),
                "samples": args.samples,
                "designs": mc,
                "robust": _robust_json(args, prob, designs.get("robust"), value),
            }
        )
        return 0
    _robustness_text(args, tol, mc, designs, st)
    return 0


def _robust_json(args: argparse.Namespace, prob, absorbers, value: float | None) -> dict:
    """``robust`` of ``robustness --json``: the scenario count and percentile, and with
    ``--robust`` the robust design's absorbers (kg, N/m, N s/m; mass ratios on a 1-DOF host)
    and its worst case (or percentile) over the NLP's own scenarios (dimensionless)."""
    out: dict = {"scenarios": args.robust, "percentile": args.percentile}
    if absorbers is not None:
        host_mass = None if prob.is_modal else prob.host.mass
        out["absorbers"] = [a.as_dict(host_mass) for a in absorbers]
        out["value"] = float(value)
    return out


def _robustness_text(args: argparse.Namespace, tol, mc: dict, designs: dict, st) -> None:
    """The Monte Carlo table with its tolerances, its last column explained, and a note when
    the robust design is the optimum."""
    pct = {k: f"+/-{100 * v:.3g} %" for k, v in vars(tol).items()}
    print(
        f"{args.samples} scenarios (seed {args.seed}), tolerances relative and uniform: host "
        f"frequency {pct['host_frequency_tol']}, absorber tuning {pct['tuning_tol']}, "
        f"damping {pct['damping_tol']}, rotor speed {pct['rpm_tol']}"
    )
    print(f"{'design':<28}{'nominal':>9}{'p50':>9}{'p95':>9}{'worst':>9}{'red. p5':>9}")
    for name, s in mc.items():
        cols = ("objective_nominal", "objective_p50", "objective_p95", "worst_objective")
        print(f"{name:<28}" + "".join(f"{s[c]:9.4g}" for c in cols) + f"{s['reduction_p5']:9.4f}")
    print(
        "  objective J: nominal, 50th and 95th percentiles, worst scenario; red. p5: the "
        "reduction 1 - J/J_bare at the 5th percentile (95 % of the scenarios reduce it more)"
    )
    if "robust" in designs and _same_design(designs["robust"], designs["optimum"]):
        what = "worst case" if args.percentile >= 100 else f"{args.percentile:g}th percentile"
        pinned = _pinned(designs["optimum"], st.specs, st.host.mass)
        print(
            f"  note: the robust design is the optimum (parameters within 0.01 %): over the "
            f"{args.robust} scenarios no design inside the study's bounds has a lower {what}"
            + (
                f"; {pinned[0]} of its {pinned[1]} parameters are fixed or at a bound"
                if pinned[1]
                else ""
            )
        )


def _same_design(a, b, rtol: float = 1e-4) -> bool:
    """Same absorbers: mass, stiffness and damping within ``rtol`` each."""
    import numpy as np

    va = [(x.mass, x.stiffness, x.damping) for x in a]
    vb = [(x.mass, x.stiffness, x.damping) for x in b]
    return len(va) == len(vb) and bool(np.allclose(va, vb, rtol=rtol, atol=0.0))


def _pinned(absorbers, specs, host_mass: float, rtol: float = 1e-6) -> tuple[int, int]:
    """(parameters fixed or at a bound, parameters) of a 1-DOF study's design; (0, 0) if
    the study's specs are not mass ratio, damping ratio and tuning."""
    n_at = n = 0
    for a, spec in zip(absorbers, specs, strict=False):
        values = {
            "mass_ratio": a.mass / host_mass,
            "damping_ratio": a.damping_ratio,
            "tuning_hz": a.tuning_hz,
        }
        for q, bound in spec.items():
            if q not in values:
                return 0, 0
            lo, hi = bound if isinstance(bound, tuple) else (bound, bound)
            n += 1
            n_at += any(abs(values[q] - b) <= rtol * abs(b) for b in (lo, hi))
    return n_at, n
