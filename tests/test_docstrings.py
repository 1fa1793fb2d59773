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


def _decorators(fn: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> set[str]:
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


def _dataclass_fields(node: ast.ClassDef) -> list[str]:
    """A dataclass's public fields (its constructor's parameters), else []: a dataclass
    defines no ``__init__`` in the source, so its fields are what its docstring lists."""
    if "dataclass" not in _decorators(node):
        return []
    if any(isinstance(i, ast.FunctionDef) and i.name == "__init__" for i in node.body):
        return []
    return [
        i.target.id
        for i in node.body
        if isinstance(i, ast.AnnAssign)
        and isinstance(i.target, ast.Name)
        and not i.target.id.startswith("_")
        and "ClassVar" not in ast.unparse(i.annotation)
    ]


def check_class(node: ast.ClassDef, where: str) -> list[Problem]:
    doc = ast.get_docstring(node)
    if doc is None:
        return [Problem(where, "no docstring")]
    problems = []
    if fields := _dataclass_fields(node):  # Parameters (built by users) or Attributes
        found = sections(doc)
        listed = found.get("Parameters", []) + found.get("Attributes", [])
        listed += found.get("Other Parameters", [])
        if missing := [f for f in fields if f not in listed]:
            problems.append(Problem(where, f"its fields leave out {', '.join(missing)}"))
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


def test_public_api_has_numpydoc_parameters():
    """Every public name, none excepted (the allow-list of names not yet converted is
    gone: all 580 were converted, issue 25)."""
    problems = all_problems()
    assert not problems, "\n".join(map(str, problems))


PLANTED = '''
"""A module with one documented and some undocumented public functions."""

from dataclasses import dataclass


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


@dataclass(frozen=True)
class Record:
    """A record with one field documented.

    Attributes
    ----------
    mass : float
        The mass, kg.
    """

    mass: float
    length: float
'''


def test_a_planted_function_without_parameters_fails(tmp_path):
    path = tmp_path / "planted.py"
    path.write_text(PLANTED)
    found = {str(p) for p in check_module(path, "planted")}
    assert found == {
        "planted:no_parameters: no Parameters section",
        "planted:one_left_out: Parameters leaves out mass",
        "planted:no_returns: no Returns section",
        "planted:Record: its fields leave out length",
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
