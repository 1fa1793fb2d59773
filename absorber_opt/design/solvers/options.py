"""Solver options, declared once: type, default, bounds and a line of doc each.

A study's ``[solver.<method>]`` table is parsed from `OPTIONS` ([`parse`][]),
``absorber-opt design --help`` lists them ([`help_text`][]), and the documentation's
table ``docs/solver_options.md`` is written from them ([`markdown`][]; a test checks that
the page is what the declaration gives). A solver registered with
[`absorber_opt.design.solvers.register`][] may declare its own.

Run ``python -m absorber_opt.design.solvers.options`` to print the documentation table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Option:
    """One option of a solver.

    Parameters
    ----------
    key : str
        Its key in a study's ``[solver.<method>]`` table.
    type : type
        ``float``, ``int`` or ``str``.
    default : object
        The solver's default (``None``: the solver chooses, see ``doc``).
    doc : str
        One line: what it does, with its unit.
    low, high : float, optional
        Bounds of the value; ``low`` is exclusive when ``above`` is true.
    above : bool
        The value must be strictly above ``low``.
    choices : tuple of str
        The allowed values of a string option.
    target : str, optional
        The solver's keyword (default ``key``); ``"options:<name>"`` puts the value into
        the solver's ``options`` dictionary (CasADi ``nlpsol`` options) under ``<name>``.
    """

    key: str
    type: type
    default: Any
    doc: str
    low: float | None = None
    high: float | None = None
    above: bool = False
    choices: tuple[str, ...] = ()
    target: str | None = None

    def bounds_text(self) -> str:
        """The allowed values in words.

        Returns
        -------
        str
            E.g. ``> 0``, ``>= 1``, ``>= 0, <= 1``, ``ipopt | penalty``, or ``any``.
        """
        if self.choices:
            return " | ".join(self.choices)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.above else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        return ", ".join(parts) or "any"


LOCAL_METHODS = ("ipopt", "penalty")

OPTIONS: dict[str, tuple[Option, ...]] = {
    "ipopt": (
        Option(
            "tol",
            float,
            1e-10,
            "IPOPT's convergence tolerance (ipopt.tol), -",
            0.0,
            above=True,
            target="options:ipopt.tol",
        ),
        Option(
            "max_iter",
            int,
            1000,
            "most IPOPT iterations of one design, its start and rounds included "
            "(ipopt.max_iter; unset, each IPOPT solve stops at 1000)",
            1,
            target="options:ipopt.max_iter",
        ),
    ),
    "penalty": (
        Option("penalty0", float, 1.0, "the first cycle's penalty multiplier, -", 0.0, above=True),
        Option(
            "gamma", float, 10.0, "growth of the penalty multiplier per cycle, -", 1.0, above=True
        ),
        Option(
            "ftol",
            float,
            1e-6,
            "relative change of F in a cycle that ends the cycles, -",
            0.0,
            above=True,
        ),
        Option(
            "gtol",
            float,
            1e-6,
            "largest relative constraint violation accepted, -",
            0.0,
            above=True,
        ),
        Option(
            "inner_tol",
            float,
            1e-10,
            "gradient tolerance of each BFGS minimisation, -",
            0.0,
            above=True,
        ),
        Option(
            "max_cycles",
            int,
            None,
            "cycles before the method gives up (25 on a 1-DOF host, 30 on a modal one)",
            1,
        ),
    ),
    "multistart": (
        Option(
            "starts",
            int,
            16,
            "number of starts (the default one, then Sobol points)",
            1,
            target="starts_count",
        ),
        Option("seed", int, 0, "seed of the scrambled Sobol sequence", 0),
        Option("processes", int, None, "worker processes (default: solve in this process)", 1),
        Option("local", str, "ipopt", "the local method of each start", choices=LOCAL_METHODS),
    ),
}


def declare(method: str, options: tuple[Option, ...]) -> None:
    """Declare the options of a solver (a registered one's, or to replace a built-in's).

    Parameters
    ----------
    method : str
        The solver's registered name.
    options : tuple of Option
        Its options.
    """
    OPTIONS[method] = tuple(options)


def _value(table, opt: Option):
    """The option's value from a study table, checked by its declaration."""
    if opt.type is str:
        return table.string(opt.key, choices=list(opt.choices) or None)
    if opt.type is int:
        return table.integer(opt.key, min=opt.low, max=opt.high)
    v = table.number(opt.key, positive=opt.above and opt.low == 0.0, max=opt.high)
    if opt.low is not None and (v <= opt.low if opt.above else v < opt.low):
        raise table.fail(opt.key, f"must be {opt.bounds_text()}, got {v:g}")
    return v


def parse(method: str, table) -> dict:
    """The solver keywords of a study's ``[solver.<method>]`` table.

    Parameters
    ----------
    method : str
        The solver's name (a key of `OPTIONS`).
    table : absorber_opt.io.files.Table
        The parsed table; unknown keys are refused by its ``done()`` in one line.

    Returns
    -------
    dict
        Keyword arguments for the solver; nlpsol options gathered under ``options``.
    """
    out: dict = {}
    for opt in OPTIONS.get(method, ()):
        if not table.has(opt.key):
            continue
        v = _value(table, opt)
        target = opt.target or opt.key
        if target.startswith("options:"):
            out.setdefault("options", {})[target.removeprefix("options:")] = v
        else:
            out[target] = v
    table.done()
    return out


def keywords(method: str, given: dict) -> dict:
    """Solver keywords from options given by their declared keys or as the solver's own.

    ``prob.solve("multistart", starts=4)`` is ``starts_count=4`` and
    ``prob.solve("ipopt", max_iter=30)`` is ``options={"ipopt.max_iter": 30}``, as the
    study table's keys are (the keys this page documents); the solver's own keywords pass
    as they are.

    Parameters
    ----------
    method : str
        The solver's name (a key of `OPTIONS`).
    given : dict
        The keyword arguments given to ``solve``.

    Returns
    -------
    dict
        The solver's keyword arguments.

    Raises
    ------
    TypeError
        An option given twice, by its key and by the solver's keyword.
    """
    out = dict(given)
    for opt in OPTIONS.get(method, ()):
        target = opt.target or opt.key
        if opt.key == target or opt.key not in out:
            continue
        value = out.pop(opt.key)
        if target.startswith("options:"):
            name = target.removeprefix("options:")
            if name in out.get("options", {}):
                raise TypeError(f"{opt.key} and options[{name!r}] are one option: give one")
            out["options"] = {**out.get("options", {}), name: value}
        elif target in out:
            raise TypeError(f"{opt.key} and {target} are one option: give one")
        else:
            out[target] = value
    return out


def help_text() -> str:
    """The options of every solver, one line each, for ``absorber-opt design --help``.

    Returns
    -------
    str
        A heading line, then per option ``method.key (type, allowed, default ...): doc``.
    """
    lines = ["study [solver.<method>] options (declared in absorber_opt.design.solvers.options):"]
    for method, opts in OPTIONS.items():
        for o in opts:
            default = "solver's choice" if o.default is None else f"{o.default!r}"
            lines.append(
                f"  {method}.{o.key} ({o.type.__name__}, {o.bounds_text()}, default "
                f"{default}): {o.doc}"
            )
    return "\n".join(lines)


def markdown() -> str:
    """The documentation table of every solver's options (``docs/solver_options.md``).

    Returns
    -------
    str
        The page's Markdown: a title, a paragraph and one table row per option, ending in
        a newline.
    """
    lines = [
        "# Solver options",
        "",
        "A study's `[solver.<method>]` table sets these (for example `[solver.ipopt]`",
        "`max_iter = 200`). This page is written from their declaration in",
        "`absorber_opt.design.solvers.options`: `python -m absorber_opt.design.solvers.options`.",
        "",
        "| method | key | type | allowed | default | what it does |",
        "|---|---|---|---|---|---|",
    ]
    for method, opts in OPTIONS.items():
        for o in opts:
            default = "solver's choice" if o.default is None else f"`{o.default!r}`"
            lines.append(
                f"| {method} | `{o.key}` | {o.type.__name__} | "
                f"{o.bounds_text().replace('|', chr(92) + '|')} | {default} "
                f"| {o.doc} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
