"""Every public function of the API has a numpydoc docstring: a Parameters section that
names each of its parameters, and a Returns (or Yields) section when it returns something.

The public API: the flat names of ``absorber_opt.__all__`` and the names without a leading
underscore defined at the top of the library's public modules (its subpackages and core
modules; the command line and the benchmarks are not API). Methods of public classes
count; a class's constructor is documented in the class docstring (numpydoc's habit).
The docstrings are read from the source with ``ast``, so no optional extra is imported.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

import absorber_opt

PACKAGE = Path(absorber_opt.__file__).resolve().parent
SUBPACKAGES = ("structures", "excitation", "analysis", "monitoring", "design", "io")
NOT_API = ("__main__.py", "progress.py")  # the entry point; tqdm plumbing of the sweeps
SECTION_RULE = re.compile(r"^\s*-{3,}\s*$")
ITEM = re.compile(r"^(\*{0,2}[A-Za-z_]\w*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)\s*(?::.*)?$")


@dataclass(frozen=True)
class Problem:
    where: str  # module:qualname
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}"


def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a docstring: header -> the names its items document."""
    lines = doc.expandtabs().splitlines()
    found: dict[str, list[str]] = {}
    header, indent = None, 0
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and line.strip() and SECTION_RULE.match(lines[i + 1]):
            header, indent = line.strip(), len(line) - len(line.lstrip())
            found.setdefault(header, [])
            continue
        if header is None or not line.strip() or SECTION_RULE.match(line):
            continue
        if len(line) - len(line.lstrip()) == indent:
            m = ITEM.match(line.strip())
            if m:
                found[header] += [n.strip().lstrip("*") for n in m.group(1).split(",")]
    return found


def _parameters(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    a = fn.args
    names = [x.arg for x in [*a.posonlyargs, *a.args, *a.kwonlyargs]]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    if method and names and names[0] in ("self", "cls"):
        names = names[1:]
    return [n for n in names if not n.startswith("_")]


def _returns_value(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    r = fn.returns
    if r is None:  # no annotation: a `return <value>` anywhere in its own body
        return any(
            isinstance(n, ast.Return) and n.value is not None
            for n in ast.walk(fn)
            if not isinstance(n, ast.Lambda)
        )
    return not (isinstance(r, ast.Constant) and r.value is None) and ast.unparse(r) != "None"


def _decorators(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> set[str]:
    return {ast.unparse(d).split("(")[0].rsplit(".", 1)[-1] for d in fn.decorator_list}


def check_function(fn, where: str, *, method: bool = False, cls_doc: str | None = None):
    """The problems of one function's docstring (a constructor's: of its class's)."""
    doc = cls_doc if cls_doc is not None else ast.get_docstring(fn)
    if "property" in _decorators(fn) or "setter" in _decorators(fn):
        return []
    params = _parameters(fn, method)
    if doc is None:
        return [Problem(where, "no docstring")] if params or cls_doc is None else []
    found = sections(doc)
    problems = []
    if params:
        listed = found.get("Parameters", []) + found.get("Other Parameters", [])
        if "Parameters" not in found:
            problems.append(Problem(where, "no Parameters section"))
        else:
            missing = [p for p in params if p not in listed]
            if missing:
                problems.append(Problem(where, f"Parameters leaves out {', '.join(missing)}"))
    is_init = fn.name == "__init__"
    if not is_init and _returns_value(fn) and not ({"Returns", "Yields"} & set(found)):
        problems.append(Problem(where, "no Returns section"))
    return problems


def check_class(node: ast.ClassDef, where: str) -> list[Problem]:
    doc = ast.get_docstring(node)
    if doc is None:
        return [Problem(where, "no docstring")]
    problems = []
    for item in node.body:
        if not isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        if item.name == "__init__":
            problems += check_function(item, where, method=True, cls_doc=doc)
        elif not item.name.startswith("_"):
            problems += check_function(item, f"{where}.{item.name}", method=True)
    return problems


def check_module(path: Path, module: str, names: set[str] | None = None) -> list[Problem]:
    """The problems of the public names defined at the top of a module (or of ``names``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    problems = []
    for node in tree.body:
        name = getattr(node, "name", "")
        if name.startswith("_") or (names is not None and name not in names):
            continue
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            problems += check_function(node, f"{module}:{name}")
        elif isinstance(node, ast.ClassDef):
            problems += check_class(node, f"{module}:{name}")
    return problems


def module_path(module: str) -> Path:
    rel = Path(*module.split(".")[1:])
    init = PACKAGE / rel / "__init__.py"
    return init if init.exists() else (PACKAGE / rel).with_suffix(".py")


def public_modules() -> list[str]:
    """The library's public modules: core modules and those of the subpackages."""
    files = [p for p in PACKAGE.glob("*.py") if p.name not in NOT_API]
    for sub in SUBPACKAGES:
        files += (PACKAGE / sub).rglob("*.py")
    modules = []
    for p in sorted(files):
        parts = p.relative_to(PACKAGE.parent).with_suffix("").parts
        if any(part.startswith("_") and part != "__init__" for part in parts):
            continue
        modules.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return modules


def flat_api() -> dict[str, set[str]]:
    """Module -> the names of it that ``absorber_opt`` exports."""
    out: dict[str, set[str]] = {"absorber_opt.errors": {"InputError", "SolveError"}}
    for module, attr in absorber_opt._LAZY.values():
        out.setdefault(module, set()).add(attr)
    return out


def all_problems() -> list[Problem]:
    problems = []
    for module, names in flat_api().items():
        problems += check_module(module_path(module), module, names)
    for module in public_modules():
        problems += check_module(module_path(module), module)
    return sorted(set(problems), key=str)


# Not converted yet. This set must only shrink: fix a docstring and take its line out
# (test_allowed_still_fail says when one can go); never add to it.
ALLOWED: set[str] = {
    "absorber_opt.absorber:Absorber.as_dict",
    "absorber_opt.absorber:Absorber.from_ratios",
    "absorber_opt.absorber:Absorber.link",
    "absorber_opt.absorber:Absorber.transmissibility",
    "absorber_opt.absorber:Host.as_dict",
    "absorber_opt.absorber:Host.from_frequency",
    "absorber_opt.absorber:Host.reference_host",
    "absorber_opt.analysis.ema:ModalIdentification.as_dict",
    "absorber_opt.analysis.ema:ModalIdentification.modal_mass",
    "absorber_opt.analysis.ema:ModalIdentification.modal_model",
    "absorber_opt.analysis.ema:comparison_table",
    "absorber_opt.analysis.ema:identification_warnings",
    "absorber_opt.analysis.ema:identify_half_power",
    "absorber_opt.analysis.ema:identify_lscf",
    "absorber_opt.analysis.ema:pair_modes",
    "absorber_opt.analysis.ema:peak_frequencies",
    "absorber_opt.analysis.ema:plot_stabilisation",
    "absorber_opt.analysis.ema:table_text",
    "absorber_opt.analysis.frf_estimation:FRF.as_dict",
    "absorber_opt.analysis.frf_estimation:FRF.index",
    "absorber_opt.analysis.frf_estimation:FRF.plot",
    "absorber_opt.analysis.frf_estimation:FRF.receptance",
    "absorber_opt.analysis.frf_estimation:FRF.write_uff",
    "absorber_opt.analysis.frf_estimation:coherence_warnings",
    "absorber_opt.analysis.frf_estimation:save_figure",
    "absorber_opt.analysis.frf_kernel:blocked_sum",
    "absorber_opt.analysis.frf_kernel:default_kernel",
    "absorber_opt.analysis.frf_kernel:frequency_blocks",
    "absorber_opt.analysis.frf_kernel:fused_sum",
    "absorber_opt.analysis.frf_kernel:mode_blocks",
    "absorber_opt.analysis.frf_kernel:numba_loops",
    "absorber_opt.analysis.frf_kernel:numpy_sum",
    "absorber_opt.analysis.identification:static_regressors",
    "absorber_opt.analysis.labelled:read_frf",
    "absorber_opt.analysis.labelled:write_frf",
    "absorber_opt.analysis.lti:modal_coordinates",
    "absorber_opt.analysis.lti:nonproportionality",
    "absorber_opt.analysis.lti:projection_error_bound",
    "absorber_opt.analysis.lti:receptance_method",
    "absorber_opt.analysis.lti:signal_name",
    "absorber_opt.analysis.modal_form:modal_form",
    "absorber_opt.analysis.records:Channel.as_dict",
    "absorber_opt.analysis.records:Channel.same_point",
    "absorber_opt.analysis.records:Records.channel",
    "absorber_opt.analysis.records:Records.column",
    "absorber_opt.analysis.records:frf_form",
    "absorber_opt.analysis.records:holds_frfs",
    "absorber_opt.analysis.records:is_uff",
    "absorber_opt.analysis.records:read_records",
    "absorber_opt.analysis.records:read_uff_frf",
    "absorber_opt.analysis.records:read_uff_modes",
    "absorber_opt.analysis.records:read_uff_records",
    "absorber_opt.analysis.records:require_lab",
    "absorber_opt.analysis.records:uff_function_types",
    "absorber_opt.analysis.records:write_uff_records",
    "absorber_opt.analysis.records:write_uff_sets",
    "absorber_opt.analysis.responses:ReceptanceResponse.plot",
    "absorber_opt.analysis.responses:ReceptanceResponse.to_dict",
    "absorber_opt.analysis.responses:ReceptanceResponse.to_json",
    "absorber_opt.analysis.responses:ReceptanceResponse.to_netcdf",
    "absorber_opt.analysis.responses:ReceptanceResponse.to_xarray",
    "absorber_opt.analysis.responses:read_frf",
    "absorber_opt.analysis.time_domain:DiagonalModel.frf",
    "absorber_opt.analysis.time_domain:damage_equivalent_load",
    "absorber_opt.analysis.time_domain:diagonalise",
    "absorber_opt.analysis.time_domain:fatigue_damage",
    "absorber_opt.analysis.time_domain:harmonic",
    "absorber_opt.analysis.time_domain:impulse",
    "absorber_opt.analysis.time_domain:prepare",
    "absorber_opt.analysis.time_domain:propagate",
    "absorber_opt.analysis.time_domain:rainflow_cycles",
    "absorber_opt.analysis.time_domain:random_psd",
    "absorber_opt.analysis.time_domain:record",
    "absorber_opt.analysis.time_domain:run_up",
    "absorber_opt.analysis.time_domain:simulate",
    "absorber_opt.analysis.time_domain:statistics",
    "absorber_opt.analysis.time_domain:step",
    "absorber_opt.analysis.time_domain:step_weights",
    "absorber_opt.analysis.time_domain:white_band",
    "absorber_opt.cache:cache_dir",
    "absorber_opt.cache:enabled",
    "absorber_opt.cache:numba_cache_dir",
    "absorber_opt.damping:rayleigh_damping_ratios",
    "absorber_opt.design.chatter:Chatter.epigraph_level",
    "absorber_opt.design.chatter:Chatter.epigraph_scale",
    "absorber_opt.design.chatter:Chatter.epigraph_upper",
    "absorber_opt.design.chatter:Chatter.epigraph_value",
    "absorber_opt.design.chatter:Chatter.expressions",
    "absorber_opt.design.chatter:Chatter.initial_state",
    "absorber_opt.design.chatter:Chatter.min_real_part",
    "absorber_opt.design.chatter:Chatter.parameter_values",
    "absorber_opt.design.chatter:Chatter.refine",
    "absorber_opt.design.chatter:Chatter.structure",
    "absorber_opt.design.chatter:Chatter.symbolic_points",
    "absorber_opt.design.chatter:chatter",
    "absorber_opt.design.chatter:negative_real_part",
    "absorber_opt.design.closed_form:den_hartog",
    "absorber_opt.design.closed_form:nishihara_asami_hinf",
    "absorber_opt.design.closed_form:warburton_h2",
    "absorber_opt.design.closed_form:white_noise_index",
    "absorber_opt.design.h2_lyapunov:LyapunovH2",
    "absorber_opt.design.h2_lyapunov:LyapunovH2.gradient",
    "absorber_opt.design.h2_lyapunov:LyapunovH2.hessian",
    "absorber_opt.design.h2_lyapunov:LyapunovH2.input_matrix",
    "absorber_opt.design.h2_lyapunov:LyapunovH2.value",
    "absorber_opt.design.h2_lyapunov:callback",
    "absorber_opt.design.h2_lyapunov:casadi_h2",
    "absorber_opt.design.h2_lyapunov:dimensionless_parameters",
    "absorber_opt.design.h2_lyapunov:h2_expression",
    "absorber_opt.design.h2_lyapunov:n_parameters",
    "absorber_opt.design.h2_lyapunov:pattern",
    "absorber_opt.design.h2_lyapunov:state_matrix",
    "absorber_opt.design.h2_quadrature:BandQuadrature",
    "absorber_opt.design.h2_quadrature:BandQuadrature.gradient",
    "absorber_opt.design.h2_quadrature:BandQuadrature.hessian",
    "absorber_opt.design.h2_quadrature:BandQuadrature.value",
    "absorber_opt.design.h2_quadrature:band_expression",
    "absorber_opt.design.h2_quadrature:band_parameters",
    "absorber_opt.design.h2_quadrature:n_parameters",
    "absorber_opt.design.modal_host:ModalHost.as_host",
    "absorber_opt.design.modal_host:ModalHost.index",
    "absorber_opt.design.modal_host:ModalHost.receptance",
    "absorber_opt.design.modal_host:ModalHost.reference_host",
    "absorber_opt.design.modal_host:coupled_response",
    "absorber_opt.design.modal_host:lifted_point",
    "absorber_opt.design.modal_host:pack_receptances",
    "absorber_opt.design.modal_host:point_function",
    "absorber_opt.design.modal_host:symbolic_receptances",
    "absorber_opt.design.modal_problem:ModalDesignProblem.absorber_key",
    "absorber_opt.design.modal_problem:ModalDesignProblem.add_absorber",
    "absorber_opt.design.modal_problem:ModalDesignProblem.add_load_case",
    "absorber_opt.design.modal_problem:ModalDesignProblem.constraint_violation",
    "absorber_opt.design.modal_problem:ModalDesignProblem.evaluate",
    "absorber_opt.design.modal_problem:ModalDesignProblem.h2_quadrature",
    "absorber_opt.design.modal_problem:ModalDesignProblem.h2_rule",
    "absorber_opt.design.modal_problem:ModalDesignProblem.h2_value",
    "absorber_opt.design.modal_problem:ModalDesignProblem.ipopt_prepare",
    "absorber_opt.design.modal_problem:ModalDesignProblem.ipopt_refine",
    "absorber_opt.design.modal_problem:ModalDesignProblem.ipopt_solution",
    "absorber_opt.design.modal_problem:ModalDesignProblem.ipopt_solve",
    "absorber_opt.design.modal_problem:ModalDesignProblem.ipopt_start",
    "absorber_opt.design.modal_problem:ModalDesignProblem.minimize",
    "absorber_opt.design.modal_problem:ModalDesignProblem.peak_table",
    "absorber_opt.design.modal_problem:ModalDesignProblem.peaks",
    "absorber_opt.design.modal_problem:ModalDesignProblem.penalty_assess",
    "absorber_opt.design.modal_problem:ModalDesignProblem.penalty_start",
    "absorber_opt.design.modal_problem:ModalDesignProblem.penalty_terms",
    "absorber_opt.design.modal_problem:ModalDesignProblem.response",
    "absorber_opt.design.modal_problem:ModalDesignProblem.set_outputs",
    "absorber_opt.design.modal_problem:ModalDesignProblem.subject_to",
    "absorber_opt.design.modal_problem:ModalDesignProblem.violation",
    "absorber_opt.design.modal_study:ModalStudy.host_without_residual",
    "absorber_opt.design.modal_study:ModalStudy.problem",
    "absorber_opt.design.modal_study:ModalStudy.run",
    "absorber_opt.design.modal_study:ModalStudy.solve",
    "absorber_opt.design.modal_study:build_host",
    "absorber_opt.design.modal_study:full_model_check",
    "absorber_opt.design.modal_study:full_model_response",
    "absorber_opt.design.modal_study:is_modal",
    "absorber_opt.design.modal_study:load_case_dict",
    "absorber_opt.design.modal_study:load_modal_study",
    "absorber_opt.design.objectives:Drive.expressions",
    "absorber_opt.design.objectives:Drive.parameter_values",
    "absorber_opt.design.objectives:Drive.symbolic",
    "absorber_opt.design.objectives:Drive.value",
    "absorber_opt.design.objectives:H2.expressions",
    "absorber_opt.design.objectives:H2.initial_state",
    "absorber_opt.design.objectives:H2.parameter_values",
    "absorber_opt.design.objectives:H2.quadrature_value",
    "absorber_opt.design.objectives:H2.refine",
    "absorber_opt.design.objectives:H2.rule",
    "absorber_opt.design.objectives:H2.structure",
    "absorber_opt.design.objectives:H2.symbolic",
    "absorber_opt.design.objectives:H2.value",
    "absorber_opt.design.objectives:HInf.epigraph_level",
    "absorber_opt.design.objectives:HInf.epigraph_scale",
    "absorber_opt.design.objectives:HInf.epigraph_upper",
    "absorber_opt.design.objectives:HInf.epigraph_value",
    "absorber_opt.design.objectives:HInf.exchange",
    "absorber_opt.design.objectives:HInf.expressions",
    "absorber_opt.design.objectives:HInf.grid_hz",
    "absorber_opt.design.objectives:HInf.initial_state",
    "absorber_opt.design.objectives:HInf.parameter_values",
    "absorber_opt.design.objectives:HInf.peaks",
    "absorber_opt.design.objectives:HInf.refine",
    "absorber_opt.design.objectives:HInf.slots",
    "absorber_opt.design.objectives:HInf.start_objective",
    "absorber_opt.design.objectives:HInf.structure",
    "absorber_opt.design.objectives:HInf.symbolic_points",
    "absorber_opt.design.objectives:HInf.value",
    "absorber_opt.design.objectives:band_integral",
    "absorber_opt.design.objectives:band_objective",
    "absorber_opt.design.objectives:chatter",
    "absorber_opt.design.objectives:dimensionless_state_space",
    "absorber_opt.design.objectives:gauss_panels",
    "absorber_opt.design.objectives:merge_bands",
    "absorber_opt.design.objectives:pole_following_edges",
    "absorber_opt.design.objectives:psd_h2",
    "absorber_opt.design.outputs:Response.amplitude",
    "absorber_opt.design.outputs:Response.check",
    "absorber_opt.design.outputs:Response.complex",
    "absorber_opt.design.outputs:Response.lyapunov_vectors",
    "absorber_opt.design.outputs:Response.mag2",
    "absorber_opt.design.outputs:Response.state_space",
    "absorber_opt.design.outputs:response_mag2",
    "absorber_opt.design.outputs:response_of",
    "absorber_opt.design.outputs:response_parts",
    "absorber_opt.design.placement:Placement.of_study",
    "absorber_opt.design.placement:Placement.placements",
    "absorber_opt.design.placement:Placement.problem",
    "absorber_opt.design.placement:Placement.run",
    "absorber_opt.design.placement:Placement.solve",
    "absorber_opt.design.placement:rank",
    "absorber_opt.design.placement:table",
    "absorber_opt.design.problem:DesignProblem.absorber_key",
    "absorber_opt.design.problem:DesignProblem.absorbers_at",
    "absorber_opt.design.problem:DesignProblem.add_absorber",
    "absorber_opt.design.problem:DesignProblem.added_mass_ratio",
    "absorber_opt.design.problem:DesignProblem.constraint_violation",
    "absorber_opt.design.problem:DesignProblem.dynamic_quantities",
    "absorber_opt.design.problem:DesignProblem.evaluate",
    "absorber_opt.design.problem:DesignProblem.links",
    "absorber_opt.design.problem:DesignProblem.minimize",
    "absorber_opt.design.problem:DesignProblem.penalty_assess",
    "absorber_opt.design.problem:DesignProblem.penalty_start",
    "absorber_opt.design.problem:DesignProblem.penalty_terms",
    "absorber_opt.design.problem:DesignProblem.physical",
    "absorber_opt.design.problem:DesignProblem.quantities",
    "absorber_opt.design.problem:DesignProblem.scaled_from",
    "absorber_opt.design.problem:DesignProblem.start",
    "absorber_opt.design.problem:DesignProblem.subject_to",
    "absorber_opt.design.problem:DesignProblem.undamped_absorbers",
    "absorber_opt.design.problem:DesignProblem.values_at",
    "absorber_opt.design.problem:Variable.scaled",
    "absorber_opt.design.problem:Variable.value",
    "absorber_opt.design.problem:undamped_reason",
    "absorber_opt.design.response:absorber_receptance_parts",
    "absorber_opt.design.response:amplification",
    "absorber_opt.design.response:first_order_matrices",
    "absorber_opt.design.response:receptance",
    "absorber_opt.design.response:receptance_parts",
    "absorber_opt.design.response:system_matrices",
    "absorber_opt.design.response:transmissibility_parts",
    "absorber_opt.design.result:Solution.as_dict",
    "absorber_opt.design.result:solution",
    "absorber_opt.design.solvers.base:polish",
    "absorber_opt.design.solvers.ipopt:CompiledIpopt.parameters",
    "absorber_opt.design.solvers.ipopt:CompiledIpopt.solve",
    "absorber_opt.design.solvers.ipopt:CompiledIpopt.upper",
    "absorber_opt.design.solvers.ipopt:refined_rounds",
    "absorber_opt.design.solvers.ipopt:solve_ipopt",
    "absorber_opt.design.solvers.multistart:canonical",
    "absorber_opt.design.solvers.multistart:distinct_optima",
    "absorber_opt.design.solvers.multistart:solve_multistart",
    "absorber_opt.design.solvers.multistart:starts",
    "absorber_opt.design.solvers.options:Option.bounds_text",
    "absorber_opt.design.solvers.options:help_text",
    "absorber_opt.design.solvers.options:markdown",
    "absorber_opt.design.solvers.peak_tracking:TrackedNLP",
    "absorber_opt.design.solvers.peak_tracking:TrackedNLP.auxiliary",
    "absorber_opt.design.solvers.peak_tracking:TrackedNLP.seeds",
    "absorber_opt.design.solvers.peak_tracking:TrackedNLP.slot_hz",
    "absorber_opt.design.solvers.peak_tracking:TrackedNLP.solve",
    "absorber_opt.design.solvers.peak_tracking:slot_counts",
    "absorber_opt.design.solvers.peak_tracking:solve_tracked",
    "absorber_opt.design.solvers.peak_tracking:transmissibilities",
    "absorber_opt.design.solvers.penalty:minimise",
    "absorber_opt.design.solvers.penalty:pseudo_objective",
    "absorber_opt.design.solvers.penalty:solve_penalty",
    "absorber_opt.design.solvers:available",
    "absorber_opt.design.solvers:get",
    "absorber_opt.design.spectra:RationalPSDH2.expressions",
    "absorber_opt.design.spectra:RationalPSDH2.state_space",
    "absorber_opt.design.spectra:RationalPSDH2.value",
    "absorber_opt.design.spectra:RationalSpectrum.data",
    "absorber_opt.design.spectra:RationalSpectrum.psd",
    "absorber_opt.design.spectra:ShapedLyapunovH2",
    "absorber_opt.design.spectra:ShapedLyapunovH2.gradient",
    "absorber_opt.design.spectra:ShapedLyapunovH2.hessian",
    "absorber_opt.design.spectra:ShapedLyapunovH2.value",
    "absorber_opt.design.spectra:TablePSDH2.quadrature_value",
    "absorber_opt.design.spectra:TablePSDH2.rule",
    "absorber_opt.design.spectra:TablePSDH2.value",
    "absorber_opt.design.spectra:TableSpectrum.psd",
    "absorber_opt.design.spectra:augment",
    "absorber_opt.design.spectra:band_white",
    "absorber_opt.design.spectra:casadi_shaped_h2",
    "absorber_opt.design.spectra:kanai_tajimi",
    "absorber_opt.design.spectra:psd_h2",
    "absorber_opt.design.spectra:read_spectrum",
    "absorber_opt.design.spectra:rotor_harmonics",
    "absorber_opt.design.spectra:shaped_h2_expression",
    "absorber_opt.design.spectra:study_objective",
    "absorber_opt.design.spectra:weighted_band_integral",
    "absorber_opt.design.study:Study.problem",
    "absorber_opt.design.study:Study.run",
    "absorber_opt.design.study:Study.solve",
    "absorber_opt.design.study:best_method",
    "absorber_opt.design.study:device_keys",
    "absorber_opt.design.study:discretisation",
    "absorber_opt.design.study:host_dict",
    "absorber_opt.design.study:host_memo",
    "absorber_opt.design.study:outside_bounds",
    "absorber_opt.design.study:run",
    "absorber_opt.design.study:study_path",
    "absorber_opt.design.sweeps:check_row",
    "absorber_opt.design.sweeps:design_block",
    "absorber_opt.design.sweeps:design_identity",
    "absorber_opt.design.sweeps:design_task",
    "absorber_opt.design.sweeps:design_tasks",
    "absorber_opt.design.sweeps:inert_keys",
    "absorber_opt.design.sweeps:overrides_of",
    "absorber_opt.design.sweeps:parse_axis",
    "absorber_opt.design.sweeps:parse_values",
    "absorber_opt.design.sweeps:slow_path_reason",
    "absorber_opt.design.sweeps:structure_key",
    "absorber_opt.design.tradeoffs:modal_pareto_front",
    "absorber_opt.design.tradeoffs:monte_carlo",
    "absorber_opt.design.tradeoffs:pareto_front",
    "absorber_opt.design.tradeoffs:perturbed",
    "absorber_opt.design.tradeoffs:robust_design",
    "absorber_opt.design.tradeoffs:scenario_value",
    "absorber_opt.design.tradeoffs:scenarios",
    "absorber_opt.devices:Device.quantities",
    "absorber_opt.devices:device",
    "absorber_opt.devices:link_complex",
    "absorber_opt.devices:link_parts",
    "absorber_opt.devices:nastran_mapping",
    "absorber_opt.devices:physical_parts",
    "absorber_opt.excitation.excitation:Excitation.from_orders",
    "absorber_opt.excitation.flapping:FlappingCoefficients.degrees",
    "absorber_opt.excitation.flapping:FlappingSolution.first_harmonics",
    "absorber_opt.excitation.flapping:FlappingSolution.harmonics",
    "absorber_opt.excitation.flapping:closed_form_flapping",
    "absorber_opt.excitation.flapping:flap_moment_ratio",
    "absorber_opt.excitation.flapping:fourier_coefficients",
    "absorber_opt.excitation.flapping:integrate_flapping",
    "absorber_opt.excitation.flapping:periodic_flapping",
    "absorber_opt.excitation.hub_loads:HubLoads.harmonics",
    "absorber_opt.excitation.hub_loads:HubLoads.z_harmonics",
    "absorber_opt.excitation.hub_loads:RotorPoint.as_dict",
    "absorber_opt.excitation.hub_loads:amplitude_spectrum",
    "absorber_opt.excitation.hub_loads:excitation",
    "absorber_opt.excitation.hub_loads:hub_loads",
    "absorber_opt.excitation.hub_loads:normalised_spectrum",
    "absorber_opt.excitation.hub_loads:operating_point",
    "absorber_opt.excitation.hub_loads:rotor_report",
    "absorber_opt.excitation.model:Helicopter.check_speed",
    "absorber_opt.excitation.model:Rotor.blade",
    "absorber_opt.excitation.model:Rotor.identical_blades",
    "absorber_opt.excitation.model:Rotor.lock_number",
    "absorber_opt.excitation.model:dissimilar_blades",
    "absorber_opt.excitation.model:load_helicopter",
    "absorber_opt.excitation.trim:collective_pitch",
    "absorber_opt.excitation.trim:glauert_inflow",
    "absorber_opt.excitation.trim:thrust_coefficient",
    "absorber_opt.excitation.trim:torque_scale_Nm",
    "absorber_opt.excitation.trim:trim",
    "absorber_opt.io.bulk_data:nastran_real",
    "absorber_opt.io.bulk_data:parse_nastran_real",
    "absorber_opt.io.export:bdf_text",
    "absorber_opt.io.export:design_dict",
    "absorber_opt.io.export:load_json",
    "absorber_opt.io.export:nastran_attachments",
    "absorber_opt.io.export:refuse_failed",
    "absorber_opt.io.export:write_bdf",
    "absorber_opt.io.files:Table",
    "absorber_opt.io.files:Table.boolean",
    "absorber_opt.io.files:Table.fail",
    "absorber_opt.io.files:Table.has",
    "absorber_opt.io.files:Table.integer",
    "absorber_opt.io.files:Table.key",
    "absorber_opt.io.files:Table.keys",
    "absorber_opt.io.files:Table.number",
    "absorber_opt.io.files:Table.number_or_range",
    "absorber_opt.io.files:Table.numbers",
    "absorber_opt.io.files:Table.path",
    "absorber_opt.io.files:Table.string",
    "absorber_opt.io.files:Table.table",
    "absorber_opt.io.files:Table.tables",
    "absorber_opt.io.files:atomic_dir",
    "absorber_opt.io.files:check_output_dir",
    "absorber_opt.io.files:check_output_file",
    "absorber_opt.io.files:data_dir",
    "absorber_opt.io.files:foreign_entries",
    "absorber_opt.io.files:glob_escape",
    "absorber_opt.io.files:load_toml",
    "absorber_opt.io.files:output_dir_path",
    "absorber_opt.io.files:output_lock",
    "absorber_opt.io.files:resolve",
    "absorber_opt.io.files:write_atomic",
    "absorber_opt.io.files:write_atomic_by_name",
    "absorber_opt.io.files:write_text_atomic",
    "absorber_opt.io.limits:Range.text",
    "absorber_opt.io.limits:check",
    "absorber_opt.io.limits:check_finite",
    "absorber_opt.io.limits:check_rayleigh",
    "absorber_opt.io.limits:check_table",
    "absorber_opt.io.limits:check_window",
    "absorber_opt.io.limits:describe",
    "absorber_opt.io.modes:load_modal_model",
    "absorber_opt.io.modes:modes_report",
    "absorber_opt.io.nastran:absorber_include_text",
    "absorber_opt.io.nastran:read_bdf_model",
    "absorber_opt.io.nastran:write_absorber_include",
    "absorber_opt.io.openfast:StCPlacement.directions",
    "absorber_opt.io.openfast:read_stc",
    "absorber_opt.io.openfast:require_openfast_io",
    "absorber_opt.io.openfast:stc_values",
    "absorber_opt.io.sol200:case_control_text",
    "absorber_opt.io.sol200:design_responses",
    "absorber_opt.io.sol200:export_sol200",
    "absorber_opt.io.sol200:parameter_bounds",
    "absorber_opt.io.sol200:sol200_design",
    "absorber_opt.io.sol200:sol200_text",
    "absorber_opt.io.sol200:study_sol200_design",
    "absorber_opt.io.sol200:write_sol200",
    "absorber_opt.io.timeseries:TimeSeries.column",
    "absorber_opt.io.timeseries:channel_fault",
    "absorber_opt.io.timeseries:check_channel",
    "absorber_opt.io.timeseries:read_csv",
    "absorber_opt.io.timeseries:worst_step",
    "absorber_opt.io.uff:check_complete",
    "absorber_opt.io.uff:read_uff",
    "absorber_opt.io.uff:write_uff_frf",
    "absorber_opt.io.uff:write_uff_modes",
    "absorber_opt.io.units:from_factors",
    "absorber_opt.io.units:unit_system",
    "absorber_opt.modal_model:ModalModel.flexible",
    "absorber_opt.modal_model:ModalModel.frf",
    "absorber_opt.modal_model:ModalModel.index",
    "absorber_opt.modal_model:ModalModel.mck",
    "absorber_opt.modal_model:ModalModel.modes",
    "absorber_opt.modal_model:ModalModel.modes_report",
    "absorber_opt.modal_model:ModalModel.shape_at",
    "absorber_opt.modal_model:ModalModel.with_damping",
    "absorber_opt.modal_model:absorber_dynamic_stiffness",
    "absorber_opt.modal_model:attached_frf",
    "absorber_opt.modal_model:dof_label",
    "absorber_opt.modal_model:one_mode_host",
    "absorber_opt.modal_model:parse_dof_label",
    "absorber_opt.model:MCK.dense",
    "absorber_opt.model:MCK.index",
    "absorber_opt.model:MCK.undamped",
    "absorber_opt.model:MCK.with_rayleigh",
    "absorber_opt.monitoring.force_estimation:ForceEstimate.as_dict",
    "absorber_opt.monitoring.force_estimation:absorber_transfer_functions",
    "absorber_opt.monitoring.force_estimation:estimate_forces",
    "absorber_opt.monitoring.force_estimation:estimate_from_record",
    "absorber_opt.monitoring.force_estimation:model_transfer_fn",
    "absorber_opt.monitoring.limits:MonitorConfig.regime",
    "absorber_opt.monitoring.limits:MonitorReport.as_dict",
    "absorber_opt.monitoring.limits:MonitorReport.text",
    "absorber_opt.monitoring.limits:OrderCheck.as_dict",
    "absorber_opt.monitoring.limits:causes_for",
    "absorber_opt.monitoring.limits:limits_from_baseline",
    "absorber_opt.monitoring.limits:load_limits",
    "absorber_opt.monitoring.limits:monitor",
    "absorber_opt.monitoring.limits:parse_order",
    "absorber_opt.monitoring.signals:OrderAmplitude.as_dict",
    "absorber_opt.monitoring.signals:check_orders",
    "absorber_opt.monitoring.signals:extract_orders",
    "absorber_opt.monitoring.signals:fit_harmonics",
    "absorber_opt.monitoring.signals:harmonic_design_matrix",
    "absorber_opt.monitoring.signals:order_frequencies_hz",
    "absorber_opt.monitoring.signals:synthesize",
    "absorber_opt.openmdao:AbsorberComponent.compute",
    "absorber_opt.openmdao:AbsorberComponent.compute_partials",
    "absorber_opt.openmdao:AbsorberComponent.initialize",
    "absorber_opt.openmdao:AbsorberComponent.setup",
    "absorber_opt.openmdao:AbsorberComponent.setup_partials",
    "absorber_opt.openmdao:StudyGroup",
    "absorber_opt.openmdao:StudyGroup.scaled",
    "absorber_opt.openmdao:StudyGroup.setup",
    "absorber_opt.openmdao:StudyGroup.values",
    "absorber_opt.openmdao:casadi_functions",
    "absorber_opt.openmdao:driver_problem",
    "absorber_opt.openmdao:input_name",
    "absorber_opt.openmdao:mass_ratio_limit",
    "absorber_opt.report:available_studies",
    "absorber_opt.report:case_packages",
    "absorber_opt.report:load_case",
    "absorber_opt.report:output_names",
    "absorber_opt.report:report_runs",
    "absorber_opt.report:reproduce",
    "absorber_opt.report:retire_study_folders",
    "absorber_opt.report:run_study",
    "absorber_opt.report:study_main",
    "absorber_opt.report_html:format_column",
    "absorber_opt.report_html:plural",
    "absorber_opt.report_html:png_description",
    "absorber_opt.report_html:pretty_html",
    "absorber_opt.report_html:readable_header",
    "absorber_opt.report_html:render_discrepancies_md",
    "absorber_opt.report_html:render_html",
    "absorber_opt.report_records:read_record",
    "absorber_opt.report_records:write_record",
    "absorber_opt.report_results:Table.to_csv",
    "absorber_opt.report_results:Table.to_markdown",
    "absorber_opt.report_results:Table.write",
    "absorber_opt.report_results:describe_figure",
    "absorber_opt.report_results:plain_text",
    "absorber_opt.report_results:save_figure",
    "absorber_opt.sweep:append_line",
    "absorber_opt.sweep:check_task_count",
    "absorber_opt.sweep:default_identity",
    "absorber_opt.sweep:grid",
    "absorber_opt.sweep:read_journal",
    "absorber_opt.sweep:runs",
    "absorber_opt.sweep:scan_journal",
    "absorber_opt.sweep:table_csv",
    "absorber_opt.sweep:task_key",
    "absorber_opt.sweep:worker_count",
    "absorber_opt.sweep:write_parquet",
}


def test_public_api_has_numpydoc_parameters():
    problems = [p for p in all_problems() if p.where not in ALLOWED]
    assert not problems, "\n".join(map(str, problems))


def test_allowed_still_fail():
    """An allowed name that now passes must leave ALLOWED, so the list only shrinks."""
    failing = {p.where for p in all_problems()}
    fixed = sorted(ALLOWED - failing)
    assert not fixed, f"these pass now, take them out of ALLOWED: {fixed}"


@pytest.mark.xfail(strict=True, reason="flat API and design/ not converted yet (issue 25)")
def test_flat_api_is_strict():
    """The flat API and design/ are never allowed to lack their sections."""
    strict = [w for w in ALLOWED if w.startswith("absorber_opt.design")]
    for module, names in flat_api().items():
        strict += [w for w in ALLOWED if w.split(":")[0] == module and _top(w) in names]
    assert not strict, strict


def _top(where: str) -> str:
    return where.split(":")[1].split(".")[0]


PLANTED = '''
"""A module with one documented and some undocumented public functions."""


def documented(length: float, *, mass: float = 1.0) -> float:
    """The kinetic energy.

    Parameters
    ----------
    length : float
        The length, m.
    mass : float, optional
        The mass, kg.

    Returns
    -------
    float
        The energy, J.
    """
    return mass * length


def no_parameters(length: float) -> None:
    """Does a thing with a length, m."""


def one_left_out(length: float, mass: float) -> None:
    """Does a thing.

    Parameters
    ----------
    length : float
        The length, m.
    """


def no_returns(length: float) -> float:
    """Does a thing.

    Parameters
    ----------
    length : float
        The length, m.
    """
    return length


def _private(length):
    return length
'''


def test_a_planted_function_without_parameters_fails(tmp_path):
    path = tmp_path / "planted.py"
    path.write_text(PLANTED)
    found = {str(p) for p in check_module(path, "planted")}
    assert found == {
        "planted:no_parameters: no Parameters section",
        "planted:one_left_out: Parameters leaves out mass",
        "planted:no_returns: no Returns section",
    }


def test_a_planted_public_module_is_walked(tmp_path, monkeypatch):
    """The walk over the package finds a new public module of a subpackage."""
    package = tmp_path / "absorber_opt"
    (package / "design").mkdir(parents=True)
    (package / "design" / "planted.py").write_text(PLANTED)
    (package / "design" / "_private.py").write_text(PLANTED)
    monkeypatch.setitem(globals(), "PACKAGE", package)
    assert public_modules() == ["absorber_opt.design.planted"]
    where = {p.where for p in check_module(module_path("absorber_opt.design.planted"), "m")}
    assert "m:no_parameters" in where


@pytest.mark.parametrize(
    "doc, expected",
    [
        ("x.\n\nParameters\n----------\na, b : float\n    m.\n", {"Parameters": ["a", "b"]}),
        ("x.\n\nParameters\n----------\n*args\n    m.\n", {"Parameters": ["args"]}),
        ("x.\n\nReturns\n-------\nfloat\n    J.\n", {"Returns": ["float"]}),
    ],
)
def test_sections(doc, expected):
    assert sections(doc) == expected
