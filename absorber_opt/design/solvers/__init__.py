"""Solvers of a [`DesignProblem`][absorber_opt.design.problem.DesignProblem], looked up by name.

Like SciPy's ``minimize(method=...)`` or CasADi's ``Opti.solver(name, opts)``: a solver is a
function ``solver(problem, **options) -> Solution``, registered under a name, and
``DesignProblem.solve(name, **options)`` calls it. The built-in solvers are imported only
when first asked for:

- ``"ipopt"``: CasADi/IPOPT with exact derivatives ([`.ipopt`][absorber_opt.design.solvers.ipopt]);
- ``"penalty"``: the exterior penalty method, BFGS inside
([`.penalty`][absorber_opt.design.solvers.penalty]);
- ``"multistart"``: many starts of a local solver, the best kept
([`.multistart`][absorber_opt.design.solvers.multistart]).

A solver sees the objective only through the hooks every objective declares (see
[`absorber_opt.design.objectives`][]), so a new solver needs no case per objective.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

_BUILTIN = {
    "ipopt": "absorber_opt.design.solvers.ipopt:solve_ipopt",
    "penalty": "absorber_opt.design.solvers.penalty:solve_penalty",
    "multistart": "absorber_opt.design.solvers.multistart:solve_multistart",
}
_REGISTRY: dict[str, Callable] = {}


def register(name: str, solver: Callable, options: tuple = ()) -> None:
    """Register ``solver(problem, **options) -> Solution`` under ``name`` (replacing any).

    Parameters
    ----------
    name : str
        The method's name, as ``DesignProblem.solve(name)`` takes it.
    solver : callable
        ``solver(problem, **options) -> Solution``.
    options : tuple of [`Option`][absorber_opt.design.solvers.options.Option]
        Its options, declared once (study parsing, ``design --help`` and the docs read them).
    """
    if not isinstance(name, str) or not name:
        raise ValueError("a solver needs a non-empty name")
    _REGISTRY[name] = solver
    if options:
        from absorber_opt.design.solvers.options import declare

        declare(name, tuple(options))


def options_of(name: str) -> tuple:
    """The declared options of the solver ``name`` (empty if it declares none).

    Parameters
    ----------
    name : str
        A solver's name.

    Returns
    -------
    tuple of Option
        Each with its key, type, default, bounds and a line of doc.
    """
    from absorber_opt.design.solvers.options import OPTIONS

    return OPTIONS.get(name, ())


def available() -> tuple[str, ...]:
    """The names of the registered and built-in solvers.

    Returns
    -------
    tuple of str
        The built-in names first (``"ipopt"``, ``"penalty"``, ``"multistart"``), then the
        registered ones, each once.
    """
    return tuple(dict.fromkeys([*_BUILTIN, *_REGISTRY]))


def get(name: str) -> Callable:
    """The solver registered under ``name`` (a built-in one is imported when first asked for).

    Parameters
    ----------
    name : str
        A solver's name.

    Returns
    -------
    callable
        ``solver(problem, **options) -> Solution``.

    Raises
    ------
    ValueError
        No solver of that name; the message names the known ones.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in _BUILTIN:
        module, func = _BUILTIN[name].split(":")
        solver = getattr(importlib.import_module(module), func)
        _REGISTRY[name] = solver
        return solver
    known = ", ".join(repr(n) for n in available())
    raise ValueError(f"unknown method {name!r}; use one of {known}")
