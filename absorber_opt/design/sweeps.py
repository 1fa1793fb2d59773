"""Design sweeps: a study solved at many parameter values ([`absorber_opt.sweep.run_sweep`][]).

A task is ``{"id", "study", "method", <dotted study key>: value, ...}``; every dotted key
overrides the study file's value before validation (``"excitation.rpm": 1150.0``,
``"constraints.total_mass_ratio": 0.3``). [`design_task`][] solves it and returns one
flat row: success and status (a failed solve is a row that says so, with no design),
objective, and each absorber's mass (kg), stiffness (N/m), damping (N s/m), tuning (Hz)
and damping ratio.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

_ABSORBER_FIELDS = (
    "mass_kg",
    "stiffness_N_per_m",
    "damping_Ns_per_m",
    "tuning_hz",
    "damping_ratio",
)


def overrides_of(task: dict) -> dict:
    """The dotted study keys of a task (every key but id, study and method).

    Parameters
    ----------
    task : dict
        A sweep task (module docstring).

    Returns
    -------
    dict
        Dotted study key to value, e.g. ``{"excitation.rpm": 1150.0}``.
    """
    return {k: v for k, v in task.items() if k not in ("id", "study", "method")}


def design_task(task: dict) -> dict:
    """Solve one task's study; a flat, JSON-ready row (NaN design fields if it failed).

    Parameters
    ----------
    task : dict
        ``{"id", "study", "method"?, <dotted study key>: value, ...}``; the method defaults
        to ``"ipopt"``.

    Returns
    -------
    dict
        ``success``, ``status``, ``objective`` (dimensionless), ``iterations``, each
        absorber's ``absorber<i>_mass_kg`` (kg), ``_stiffness_N_per_m`` (N/m),
        ``_damping_Ns_per_m`` (N s/m), ``_tuning_hz`` (Hz) and ``_damping_ratio`` (-), and
        ``total_mass_kg`` (kg); NaN design values for a failed solve.

    Raises
    ------
    InputError
        The study file, or a value a key gives it, is invalid (one line).
    """
    from absorber_opt.design.study import load_study

    study = load_study(task["study"], overrides_of(task))
    return _row(study, study.solve(task.get("method", "ipopt")))


def _row(study, sol) -> dict:
    """The table row of a study's solution (see the module docstring)."""
    return _design_row(study, sol.success, sol.status, sol.objective, sol.iterations, sol.absorbers)


def _design_row(study, success, status, objective, iterations, absorbers) -> dict:
    """The table row of a design: the solver's verdict, the objective (dimensionless) and
    the absorbers (SI units) on the study's host (see the module docstring)."""
    row: dict = {
        "success": bool(success),
        "status": status,
        "objective": float(objective) if success else math.nan,
        "iterations": int(iterations),
    }  # no wall time: the table must not depend on where or when it ran
    n = len(study.specs)
    host_mass = study.host.reference_host().mass  # what mass ratios refer to, any host
    for i, spec in enumerate(study.specs[:n]):
        a = absorbers[i].as_dict(host_mass) if success else {}
        for f in (*_ABSORBER_FIELDS, *_device_fields(spec)):
            row[f"absorber{i + 1}_{f}"] = float(a.get(f, math.nan))
    total = sum(a.total_mass for a in absorbers)  # flywheels counted
    row["total_mass_kg"] = float(total) if success else math.nan
    return row


def _device_fields(spec: dict) -> tuple[str, ...]:
    """A device's own columns, from its specification (the same for every row): the
    inertance (kg) of an inerter, the loss factor (-) of a hysteretic absorber, and the
    flywheel mass (kg) where one is given; none for a TMD."""
    device = spec.get("device", "tmd")
    if device == "tmd":
        return ()
    fields = ("loss_factor",) if device == "hysteretic" else ("inertance_kg", "inertance_ratio")
    return fields + (("flywheel_mass_kg",) if spec.get("flywheel_mass_kg") else ())


def parse_axis(spec: str) -> tuple[str, list[float]]:
    """A ``--over`` axis: ``KEY=a:b:n`` (n values from a to b) or ``KEY=v1,v2,...``.

    Parameters
    ----------
    spec : str
        The option's text, e.g. ``"excitation.rpm=1100:1300:5"``.

    Returns
    -------
    key : str
        The dotted study key.
    values : list of float
        Its finite values, in the order given (``a:b:n``: evenly spaced, ends included).

    Raises
    ------
    InputError
        No ``=``, no key, or bad values (one line naming the option).
    """
    from absorber_opt.errors import InputError

    key, sep, values = spec.partition("=")
    if not sep or not key:
        raise InputError(f"--over {spec!r}: expected KEY=a:b:n or KEY=v1,v2,...")
    return key, parse_values(values, f"--over {spec!r}")


def parse_values(text: str, where: str) -> list[float]:
    """``a:b:n`` (n values from a to b) or ``v1,v2,...``: finite numbers.

    Parameters
    ----------
    text : str
        The values' text.
    where : str
        What the message names, e.g. ``"--budgets '0:1:0'"``.

    Returns
    -------
    list of float
        The values (``a:b:n``: ``n`` evenly spaced from ``a`` to ``b``, ends included).

    Raises
    ------
    InputError
        Not numbers, ``n`` outside ``1..MAX_TASKS``, or a value that is not finite.
    """
    from absorber_opt.errors import InputError
    from absorber_opt.sweep import MAX_TASKS

    try:
        if ":" in text:
            a, b, n = text.split(":")
            a, b, n = float(a), float(b), int(n)
        else:
            vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"{where}: values must be numbers (a:b:n or v1,v2,...)") from None
    if ":" in text:
        if not 1 <= n <= MAX_TASKS:
            raise InputError(f"{where}: n must be 1..{MAX_TASKS}, got {n}")
        vals = [float(v) for v in np.linspace(a, b, n)]
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{where}: values must be finite numbers")
    return vals


def design_tasks(study: str, method: str, axes: Sequence[tuple[str, list[float]]]) -> list[dict]:
    """Tasks for every combination of the axes' values, for one study and method.

    Parameters
    ----------
    study : str
        The study file (path or shipped name), as every task names it.
    method : str
        The solver of every task.
    axes : sequence of (str, list of float)
        Dotted study keys and their values (as [`parse_axis`][] gives them).

    Returns
    -------
    list of dict
        One task per point of the grid (the product of the axes), with its ``id``.
    """
    from absorber_opt.sweep import grid

    tasks = grid(**dict(axes))
    return [{"id": t["id"], "study": study, "method": method, **overrides_of(t)} for t in tasks]


#: the rows' format, in a design sweep's identity: a folder of rows without the devices'
#: columns (and flywheels outside total_mass_kg), written before 2, is another sweep's
ROW_FORMAT = 2


def design_identity(study: str, method: str, axes: Sequence[tuple[str, list[float]]]) -> dict:
    """What a design sweep computes, for its folder's ``sweep.json`` and its journal keys.

    Parameters
    ----------
    study : str
        The study as named (path or shipped name).
    method : str
        The solver of the sweep.
    axes : sequence of (str, list of float)
        The sweep's dotted study keys and their values.

    Returns
    -------
    dict
        ``fn`` (the block function's dotted name), ``block`` (tasks per block), ``rows``
        (the rows' format, ``ROW_FORMAT``), ``study``, ``study_sha256`` (SHA-256 of the
        study file's bytes), ``method`` and ``axes`` (lists of ``[key, values]``).
    """
    import hashlib

    from absorber_opt.io.files import resolve

    digest = hashlib.sha256(resolve(study, "studies").read_bytes()).hexdigest()
    return {
        "fn": f"{design_block.__module__}.{design_block.__qualname__}",
        "block": BLOCK,
        "rows": ROW_FORMAT,
        "study": study,
        "study_sha256": digest,
        "method": method,
        "axes": [[key, list(values)] for key, values in axes],
    }


def _row_fields(n: int) -> set[str]:
    absorbers = {f"absorber{i + 1}_{f}" for i in range(n) for f in _ABSORBER_FIELDS}
    return {"success", "status", "objective", "iterations", "total_mass_kg", *absorbers}


#: the columns a device adds to its absorber's (`_device_fields`)
_DEVICE_COLUMNS = ("inertance_kg", "inertance_ratio", "loss_factor", "flywheel_mass_kg")


def _device_columns(row: dict, n: int) -> set[str]:
    """The row's device columns of absorbers 1..n (`_device_fields`), each in a set its
    device writes: an inerter's inertance (kg, ratio, any flywheel) or a loss factor."""
    out = set()
    for i in range(1, n + 1):
        have = {f for f in _DEVICE_COLUMNS if f"absorber{i}_{f}" in row}
        if have and have not in (
            {"loss_factor"},
            set(_DEVICE_COLUMNS[:2]),
            set(_DEVICE_COLUMNS[:2] + ("flywheel_mass_kg",)),
        ):
            return {"?"}  # a mixture no device writes
        out |= {f"absorber{i}_{f}" for f in have}
    return out


def check_row(row: dict) -> str | None:
    """Why a row read back from a journal cannot be one [`design_task`][] returned.

    Checks its fields, their types, a finite design if it succeeded and NaN if not.

    Parameters
    ----------
    row : dict
        A row as read back from a sweep journal.

    Returns
    -------
    str or None
        The reason in a few words, or None for a well-formed row.
    """
    n = sum(
        1
        for k in row
        if k.startswith("absorber")
        and k.endswith("_mass_kg")
        and not k.endswith("flywheel_mass_kg")
    )
    if n < 1 or set(row) != _row_fields(n) | _device_columns(row, n):
        return "its fields are not those of a design row"
    if not isinstance(row["success"], bool) or not isinstance(row["status"], str):
        return "success or status has the wrong type"
    it = row["iterations"]
    if not isinstance(it, int) or isinstance(it, bool) or it < 0:
        return "iterations is not a count"
    values = [row[k] for k in row if k not in ("success", "status", "iterations")]
    if any(not isinstance(v, float) for v in values):
        return "a design value is not a float"
    if row["success"] and not all(math.isfinite(v) for v in values):
        return "a solved design holds a value that is not finite"
    if not row["success"] and not all(math.isnan(v) for v in values):
        return "a failed solve holds a design"
    return None


def inert_keys(study: str, axes: Sequence[tuple[str, list[float]]]) -> list[str]:
    """The axes' keys that do not change the study's problem.

    The study loaded at an axis's first value and at another is the same (`_fingerprint`
    of its fields); such a key gives rows that are all the same. An axis of one value is
    not judged.

    Parameters
    ----------
    study : str
        The study file (path or shipped name).
    axes : sequence of (str, list of float)
        Dotted study keys and their values.

    Returns
    -------
    list of str
        The inert keys, in the axes' order.
    """
    import dataclasses

    from absorber_opt.design.study import load_study

    def fingerprint(value: float) -> object:
        s = load_study(study, {key: value})
        skip = ("name", "source")  # the file's name and path, the same for every value
        return _fingerprint(
            [getattr(s, f.name) for f in dataclasses.fields(s) if f.name not in skip]
        )

    inert = []
    for key, values in axes:
        other = next((v for v in values if v != values[0]), None)
        if other is not None and fingerprint(values[0]) == fingerprint(other):
            inert.append(key)
    return inert


def _fingerprint(obj: object, path: frozenset = frozenset()) -> object:
    """A comparable nested form of the data ``obj`` holds: numbers (floats by repr, so NaN
    equals NaN), text, arrays' bytes, containers, and the attributes of other objects with
    their type's name. An object without attributes (a compiled one) is its repr, which
    holds its address: two loads differ, so the key is never called inert by mistake."""
    if isinstance(obj, float | complex | np.generic):
        return repr(obj)
    if obj is None or isinstance(obj, str | int | bytes):
        return obj
    if isinstance(obj, np.ndarray):
        return ("ndarray", obj.dtype.str, obj.shape, obj.tobytes())
    if id(obj) in path:
        return ("cycle", type(obj).__qualname__)
    path = path | {id(obj)}
    if isinstance(obj, dict):
        return ("dict", [(repr(k), _fingerprint(v, path)) for k, v in obj.items()])
    if isinstance(obj, list | tuple):
        return (type(obj).__name__, [_fingerprint(v, path) for v in obj])
    if isinstance(obj, set | frozenset):
        return ("set", sorted(repr(v) for v in obj))
    if callable(obj) and hasattr(obj, "__qualname__"):
        return ("callable", getattr(obj, "__module__", ""), obj.__qualname__)
    slots = [n for c in type(obj).__mro__ for n in getattr(c, "__slots__", ())]
    state = dict(getattr(obj, "__dict__", {}))
    state.update({n: getattr(obj, n) for n in slots if hasattr(obj, n)})
    if not state:
        return ("opaque", type(obj).__qualname__, repr(obj))
    return (type(obj).__qualname__, _fingerprint(state, path))


# ---------------------------------------------------------------- the fast path
#: tasks per block of the fast path: one worker solves a block in task order, each task
#: also started from the task before it; a constant, so the table never depends on the
#: engine or the number of workers
BLOCK = 50
#: IPOPT started at the neighbour's optimum: a small barrier, hardly pushed off the bounds
#: the neighbour's optimum sits on (see :mod:`absorber_opt.bench.sweep`)
WARM_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 1e-9,
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
}
#: relative objective gain by which the neighbour's start must beat the default start
#: (below it the two are the same optimum, and the row is the default start's, as the
#: slow path gives)
BETTER_RTOL = 1e-9
_COMPILED: dict[str, tuple] = {}  # per process: (default-start, warm) solvers by structure


def slow_path_reason(study, method: str) -> str | None:
    """Why tasks of ``study`` are solved one by one by [`design_task`][].

    Otherwise they take the fast path: one compiled IPOPT per problem structure, re-solved
    with new parameters.

    Parameters
    ----------
    study : Study or ModalStudy
        The loaded study of a task.
    method : str
        The task's solver.

    Returns
    -------
    str or None
        The reason (another method, a modal study, an objective other than ``drive``), or
        None for the fast path.
    """
    from absorber_opt.design.objectives import Drive
    from absorber_opt.design.study import Study

    if method != "ipopt":
        return f"method {method}"
    if not isinstance(study, Study) or study.problem().is_modal:
        return "a modal study (its lifted NLP is built per problem)"
    if not isinstance(study.objective, Drive):
        return f"objective {study.objective.kind} (its solve changes the NLP's structure)"
    return None


def structure_key(study, method: str) -> str:
    """The problem's structure, for sharing one compiled solver between tasks.

    The values a compiled solver takes as parameters (host m, c, k; fixed absorber values;
    drive frequencies and weights) are left out: tasks with equal keys share one solver.
    Bounds, the mass budget and the solver options are in the key.

    Parameters
    ----------
    study : Study
        A 1-DOF ``drive`` study (a fast-path task's).
    method : str
        The task's solver.

    Returns
    -------
    str
        A comparable text of the structure.
    """
    specs = [
        {q: ("range", *v) if isinstance(v, tuple) else "fixed" for q, v in spec.items()}
        for spec in study.specs
    ]
    parts = [method, specs, len(study.objective.frequencies_hz), study.budget]
    return repr(_fingerprint([*parts, study.solver_options.get(method, {})]))


def design_block(
    tasks: Sequence[dict], before: tuple[dict, dict] | None = None
) -> Iterator[tuple[dict, dict]]:
    """Solve contiguous tasks in order; yield ``(task, row)`` as each one finishes.

    A task on the fast path ([`slow_path_reason`][]) is solved by the process's compiled
    IPOPT for its structure from the default start, which gives the row
    [`design_task`][] gives, and also from the optimum of the task before it (``before``:
    that task and its row, for the first one); the better optimum is kept (by more than
    ``BETTER_RTOL``; its status then says so). The neighbour's design is read back from
    its row, so a resumed sweep starts each task from the same point as an uninterrupted
    one. Other tasks are [`design_task`][]'s. Every task's study is loaded and validated
    at its own values; within the block its file is parsed and its host built once.

    Parameters
    ----------
    tasks : sequence of dict
        Consecutive tasks of one sweep (see [`design_tasks`][]).
    before : (dict, dict), optional
        The task before the first one and its row (a resumed block); None: the first task
        starts from the default start only.

    Yields
    ------
    task : dict
        Each task, in order.
    row : dict
        Its row, as [`design_task`][] describes it.
    """
    memo: dict = {}
    prev = None if before is None else _chain(*before, memo)
    for task in tasks:
        study = _load(task, memo)
        method = task.get("method", "ipopt")
        if slow_path_reason(study, method) is not None:
            row, prev = _row(study, study.solve(method)), None
        else:
            problem, key = study.problem(), structure_key(study, method)
            row = _fast_row(study, problem, key, method, prev)
            prev = _point(problem, key, row)
        yield task, row


def _load(task: dict, memo: dict):
    """A task's study; ``memo`` keeps the hosts built and the files parsed in the block."""
    from absorber_opt.design.study import host_memo, load_study
    from absorber_opt.io.files import parse_memo

    with host_memo(memo.setdefault("hosts", {})), parse_memo(memo.setdefault("toml", {})):
        return load_study(task["study"], overrides_of(task))


def _chain(task: dict, row: dict, memo: dict):
    """The start a task's row gives its successor: ``(structure key, scaled design,
    problem)``."""
    study = _load(task, memo)
    method = task.get("method", "ipopt")
    if slow_path_reason(study, method):
        return None
    return _point(study.problem(), structure_key(study, method), row)


def _point(problem, key: str, row: dict):
    """``(structure key, scaled design, problem)`` of a solved row, or None if it failed."""
    from absorber_opt.design.absorber import Absorber

    if not row["success"]:
        return None
    absorbers = []
    for i, spec in enumerate(problem.specs, start=1):
        extra = {  # the device's own columns (_device_fields), so its start is its own
            k: row[f"absorber{i}_{c}"]
            for k, c in (("inertance", "inertance_kg"), ("loss_factor", "loss_factor"))
            if f"absorber{i}_{c}" in row
        }
        absorbers.append(
            Absorber(
                row[f"absorber{i}_mass_kg"],
                row[f"absorber{i}_stiffness_N_per_m"],
                row[f"absorber{i}_damping_Ns_per_m"],
                device=spec.get("device", "tmd"),
                **extra,
            )
        )
    return key, np.clip(problem.scaled_from(absorbers), 0.0, 1.0), problem


def _solvers(key: str, problem, options: dict) -> tuple:
    """The process's (default-start, warm) compiled solvers for a structure, built once."""
    from absorber_opt.design.solvers.ipopt import CompiledIpopt

    if key not in _COMPILED:
        if len(_COMPILED) >= 8:  # a sweep over structures: keep memory bounded
            _COMPILED.clear()
        _COMPILED[key] = (
            CompiledIpopt(problem, options=options),
            CompiledIpopt(problem, options={**options, **WARM_OPTIONS}),
        )
    return _COMPILED[key]


def _parameters(solver, problem) -> np.ndarray:
    """The compiled solver's parameter vector for a problem of its structure: host m, c, k
    (kg, N s/m, N/m), fixed absorber values, drive frequencies (Hz) and weights."""
    obj = problem.objective
    return solver.parameters(
        host=problem.host,
        fixed_values=[v for *_, v in problem.fixed],
        frequencies_hz=list(obj.frequencies_hz),
        weights=list(obj.weights),
    )


def _bound_multipliers(solver, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The bound multipliers of a design on its active bounds: the objective's gradient
    at ``x`` and parameters ``p`` (KKT: ``grad f + lam_x = 0``), kept where its sign says
    the bound holds the design, zero elsewhere. They start the neighbour-started solve
    where the neighbour's optimum ended, as IPOPT's own multipliers would, from the row
    alone (a resumed sweep starts from the same point)."""
    _, grad = solver.solver.get_function("nlp_grad_f")(x, p)
    g = np.array(grad, dtype=float).ravel()
    return np.where(((x <= 0.0) & (g > 0)) | ((x >= 1.0) & (g < 0)), -g, 0.0)


def _fast_row(study, problem, key: str, method: str, prev) -> dict:
    """One fast-path task: the better of the default-started and neighbour-started optima.

    The row is built from the optimum's absorbers and objective as they were compared
    (the same values ``solution`` would recompute), not through a full Solution.
    """
    from absorber_opt.design.solvers.base import polish

    problem.check()
    options = study.solver_options.get(method, {}).get("options", {})
    cold, warm = _solvers(key, problem, options)
    p = _parameters(cold, problem)

    def optimum(r):
        absorbers = problem.absorbers_at(polish(problem, r["x"], r["lam_x"]))
        return problem.evaluate(absorbers), absorbers, r

    best = optimum(cold.solve(p=p, x0=problem.start()))
    status = best[2]["status"]
    if prev is not None and prev[0] == key:
        x0 = prev[1]
        lam = _bound_multipliers(warm, x0, _parameters(warm, prev[2]))
        other = optimum(warm.solve(p=p, x0=x0, lam_x0=lam))
        ok, now = best[2]["success"], other[2]["success"]
        if now and (not ok or other[0] < best[0] - BETTER_RTOL * abs(best[0])):
            best, status = other, f"{other[2]['status']} (from the neighbour's optimum)"
    f, absorbers, r = best
    return _design_row(study, r["success"], status, f, r["iterations"], absorbers)
