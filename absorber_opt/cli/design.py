"""``absorber-opt design [STUDY] [--json] [--export DIR]``: optimise absorbers for a study."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from absorber_opt.cli._openfast import add_arguments as add_openfast_arguments
from absorber_opt.cli._openfast import stc_export as openfast_stc_export
from absorber_opt.errors import InputError, SolveError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "design",
        help="optimise absorbers on a host (default: the shipped beam_absorbers study)",
        description="Solve a design study (TOML) with IPOPT and/or the exterior-"
        "penalty method and compare with the study's reference design if it has one. "
        "Exit 0: every requested method succeeded (and --export wrote the best design); "
        "exit 1: a requested solve failed, nothing is exported, and the JSON's "
        "failed_methods names it ('best' is still the best successful method).",
        epilog=_solver_options_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "study",
        nargs="?",
        default=None,
        help="study file or shipped study name (default: beam_absorbers)",
    )
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--export", metavar="DIR", help="write the best design into DIR")
    p.add_argument(
        "--engine",
        default="processes",
        choices=["processes", "dask", "serial"],
        help="where a placement study's placements are solved (dask: an embedded cluster)",
    )
    p.add_argument("--jobs", type=int, default=2, help="placement workers (default 2)")
    add_openfast_arguments(p)
    p.set_defaults(func=_run)


def _solver_options_help() -> str:
    from absorber_opt.design.solvers.options import help_text

    return help_text()


def _fmt_row(label: str, absorbers: list[dict], objective: float | None, extra: str = "") -> list:
    lines = [f"{label}: objective {objective:.6g}{extra}" if objective is not None else label]
    for i, a in enumerate(absorbers, start=1):
        lines.append(
            f"  absorber {i}: m {a['mass_kg']:.5g} kg, k {a['stiffness_N_per_m']:.6g} N/m, "
            f"c {a['damping_Ns_per_m']:.5g} N s/m | mass ratio {a['mass_ratio']:.5g}, "
            f"zeta {a['damping_ratio']:.5g}, tuning {a['tuning_hz']:.5g} Hz"
            + (f" | at {a['at']}" if "at" in a else "")
            + _device_text(a)
        )
    return lines


def _device_text(a: dict) -> str:
    """A device's own quantities (absorber_opt.devices); nothing for a TMD."""
    if "device" not in a:
        return ""
    if a["device"] == "hysteretic":
        return f" | hysteretic, loss factor {a['loss_factor']:.5g}"
    ratio = f" (ratio {a['inertance_ratio']:.5g})" if "inertance_ratio" in a else ""
    return f" | {a['device']}, inertance {a['inertance_kg']:.5g} kg{ratio}"


_AMP = "dimensionless amplification |X| k_host / F"
#: what an objective's number means, where it is not the amplification
_MEANING = {
    "chatter": "max of -Re(X/F) k_host over the band; b_lim = k_host / (2 K_s objective)",
    "psd_h2": "mean square of |X| k_host / F weighted by the force PSD, / omega_n",
}


def _text(out: dict) -> str:
    h = out["host"]
    lines = [
        f"study {out['study']}: {out['title']}",
        f"host: m {h['mass_kg']:.6g} kg, k {h['stiffness_N_per_m']:.6g} N/m, "
        f"c {h['damping_Ns_per_m']:.5g} N s/m (f_n {h['natural_frequency_hz']:.5g} Hz, "
        f"zeta {h['damping_ratio']:.4g})"
        + (f", reduction {h['reduction']}" if h.get("reduction") else ""),
        f"objective: {out['objective_kind']} "
        f"({out.get('objective_measures') or _MEANING.get(out['objective_kind'], _AMP)})",
    ]
    if "reference" in out:
        ref = out["reference"]
        lines += _fmt_row(ref["label"], ref["absorbers"], ref["objective"])
        lines += [
            f"  note: {line} (the design is evaluated as given)" for line in ref["outside_bounds"]
        ]
    for method, s in out["solutions"].items():
        extra = (
            f" | {s['status']}, {s['iterations']} iterations, max violation "
            f"{s['max_constraint_violation']:.2g}, {s['wall_time_s']:.3g} s"
        )
        # a failed solve's last iterate is shown for diagnosis, labelled as not a design
        label = method if s["success"] else f"{method} FAILED (last iterate, not a design)"
        lines += _fmt_row(label, s["absorbers"], s["objective"], extra)
        for c in s.get("active_constraints", []):
            lines.append(f"    active {c['name']}: multiplier {c['multiplier']:.4g} per unit")
        if "history" in s:
            lines.append(f"    penalty cycles: {len(s['history'])}")
        if "multistart" in s:
            ms = s["multistart"]
            spread = ms["objective_spread"]
            lines.append(
                f"    multistart: {ms['successful_starts']} of {ms['starts']} starts solved "
                f"({ms['local_method']}), {ms['distinct_optima']} distinct local optima"
                + (
                    f", objectives {spread:.3g} apart (relative), designs up to "
                    f"{ms['max_scaled_distance']:.3g} apart (scaled variables)"
                    if spread is not None and ms["distinct_optima"] > 1
                    else ""
                )
            )
    if out.get("best"):
        lines.append(f"best: {out['best']}")
    lines += _placement_text(out.get("placement", []))
    if "full_model_check" in out:  # modal studies: the design against the full model
        c = out["full_model_check"]
        what = c.get("full_model", "direct solve")
        lines.append(
            f"full model ({c['model_dofs']} dofs, {what}) vs modal prediction: max relative "
            "difference "
            f"{c['max_rel_diff']:.2e} with residual flexibility, "
            f"{c['max_rel_diff_without_residual']:.2e} without"
        )
        if c.get("not_compared_hz"):  # neither response a number: an undamped mode's own
            hz = ", ".join(f"{f:g}" for f in c["not_compared_hz"])
            lines.append(f"  not compared at {hz} Hz: an undamped mode's own frequency")
    return "\n".join(lines)


def _placement_text(rows: list[dict]) -> list[str]:
    """The placement ranking, best (kept) first; nothing for a study without one."""
    if not rows:
        return []
    lines = [f"placement: {len(rows)} placements ranked, the first kept"]
    for r in rows:
        objective = f"{r['objective']:.6g}" if r["success"] else "FAILED"
        lines.append(f"  {r['rank']:>3}  {', '.join(r['dofs']):<24} {objective}  {r['status']}")
    return lines


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.design.study import load_study, study_path
    from absorber_opt.io.files import output_lock

    study = load_study(study_path(args.study))
    if args.export is None:
        return _solve_and_report(args, study)
    # the export folder is checked and locked before the solve, not after it
    with output_lock(args.export, "--export"):
        return _solve_and_report(args, study)


def _solve_and_report(args: argparse.Namespace, study) -> int:
    from absorber_opt.cli import print_json

    stc = openfast_stc_export(args, study)  # None, or checked before the solve
    ranking = None
    if getattr(study, "placement", None) is not None:  # the best placement is solved below
        from absorber_opt.design.placement import place, table

        if args.jobs < 1:
            raise InputError(f"design: --jobs {args.jobs}: must be at least 1")
        study, rows = place(study, args.jobs, args.engine)
        ranking = table(rows)
    out, solutions = study.run()
    if ranking is not None:
        out["placement"] = ranking
    for line in out.get("warnings", []):
        print(f"warning: {line}", file=sys.stderr)
    # one contract for scripts: exit 0 iff every requested method succeeded, and only
    # then is a design exported; "best" names the best successful method either way
    failed = [m for m, s in solutions.items() if not s.success]
    out["failed_methods"] = failed
    if args.export is not None and not failed:
        out["exported"] = _export(args, study, stc, solutions[out["best"]])
    if args.json:
        print_json(out)
    else:
        print(_text(out))
        if "exported" in out:
            print(f"exported the {out['best']} design to {args.export}")
    if failed:
        raise SolveError(
            ", ".join(f"{m}: {solutions[m].status}" for m in failed)
            + (" (nothing exported)" if args.export is not None else "")
        )
    return 0


def _export(args: argparse.Namespace, study, stc, best) -> list[str]:
    """Write the best design (and the imported host's files) into ``args.export``."""
    from absorber_opt.io.export import nastran_refusal, write_design

    meta = {
        "study": study.name,
        "title": study.title,
        "method": best.method,
        "objective_kind": best.objective_kind,
        "objective": best.objective,
        "host_reduction": study.host_info,
    }
    quantity = getattr(study, "output_quantity", "displacement")  # a modal study's
    if quantity != "displacement":  # what the objective's number measures
        meta["output_quantity"] = quantity
    if getattr(study, "mount", None) is not None:
        meta["mount"] = {"stiffness_N_m": study.mount[0], "damping_N_s_m": study.mount[1]}
    model_file = Path(str(study.host_info.get("model") or ""))
    if model_file.name and model_file.is_file():  # what frf and simulate check against
        import hashlib

        meta["model_file"] = model_file.name
        meta["model_sha256"] = hashlib.sha256(model_file.read_bytes()).hexdigest()
    host = study.host.reference_host()  # what the mass ratios refer to, any host
    at = [s["at"] for s in study.specs] if study.problem().is_modal else None
    extra = None
    if study.host_info.get("imported"):  # written into the same unit as the design files

        def extra(folder: Path) -> list[Path]:
            return _export_imported(folder, study, best)

    if stc is not None:
        extra = stc(best, extra)
    to = [s.get("inerter_to") for s in study.specs] if at else None
    paths = write_design(
        args.export,
        host,
        best.absorbers,
        meta,
        at or study.host_info.get("dof"),
        model=study.host_info.get("model_name"),
        extra_files=extra,
        inerter_to=to,
    )
    refusal = nastran_refusal(best.absorbers, to or ())
    if refusal is not None:  # the other files are written; say why the deck is not
        print(f"design: no NASTRAN include written: {refusal}", file=sys.stderr)
    return [str(p) for p in paths]


def _export_imported(out_dir: Path, study, best) -> list[Path]:
    """For a host from imported modes: the absorbers as a NASTRAN include on the model's
    own grid and component (in the deck's units), and the bare and treated FRFs at the
    attachment dof as UFF 58, in the model's units (each file complete or absent)."""
    import numpy as np

    from absorber_opt.io.export import nastran_refusal
    from absorber_opt.modal_model import ModalModel, attached_frf
    from absorber_opt.structures import load_structure

    # a modal study's own model (a .lin's pair comes from the study's keys)
    model = getattr(study, "structure", None)
    if not isinstance(model, ModalModel):
        model = load_structure(study.host_info["model"])
    dof = study.host_info["dof"]  # the reference dof of a modal study
    each = [sp.get("at", dof) for sp in study.specs]  # a modal study: each absorber's own
    to = [sp.get("inerter_to") for sp in study.specs]
    placements = [
        (a, d) if t is None else (a, d, t) for a, d, t in zip(best.absorbers, each, to, strict=True)
    ]
    written = []
    cards = nastran_refusal(best.absorbers, to) is None  # else no element holds a device
    if model.meta.get("format") == "nastran-op2" and cards:
        from absorber_opt.io.nastran import write_absorber_include

        written.append(write_absorber_include(out_dir / "absorbers_nastran.bdf", model, placements))
        from absorber_opt.io.sol200 import export_sol200  # the SOL 200 refinement deck

        written += export_sol200(out_dir / "absorbers_sol200.bdf", study, best, model)
    from absorber_opt.io.uff import write_uff_frf

    host = study.host.reference_host()
    f_top = 2.0 * max([host.natural_frequency_hz] + [a.tuning_hz for a in best.absorbers])
    step = float(f"{f_top / 1000:.3g}")  # three digits: exact in UFF 58's E13.5 abscissa
    f = step * np.arange(1, 1001)
    records = [
        {"response": dof, "reference": dof, "data": model.frf(f, dof, dof), "name": "bare"},
        {
            "response": dof,
            "reference": dof,
            "name": "with absorbers",
            "data": attached_frf(model, f, dof, dof, placements),
        },
    ]
    written.append(write_uff_frf(out_dir / "frf.uff", f, records, units=model.units))
    return written
