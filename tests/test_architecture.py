"""The library stands apart from its case studies: an import contract, checked on the source.

Every module of ``absorber_opt`` is parsed (not imported), and every import it makes, at
module level or inside a function, is collected. No import may reach a case-study package
of the top-level ``studies/`` folder: the library finds a case as data
(:func:`absorber_opt.report.case_packages`), never by name.
"""

import ast
import pkgutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "absorber_opt"
CASES = {m.name for m in pkgutil.iter_modules([str(ROOT / "studies")])}


def imports_of(path: Path) -> list[str]:
    """Dotted names of every module that ``path`` imports, wherever the import stands."""
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def library_imports() -> dict[str, list[str]]:
    return {
        str(p.relative_to(ROOT)): imports_of(p)
        for p in sorted(LIBRARY.rglob("*.py"))
        if "studies" not in p.relative_to(LIBRARY).parts  # a wheel's copy of the data
    }


def test_the_case_study_is_a_package_of_studies():
    assert "thesis_case" in CASES  # the contract below is not vacuous


def test_no_library_module_imports_a_case_study():
    bad = [
        f"{mod}: imports {name}"
        for mod, names in library_imports().items()
        for name in names
        if name.split(".")[0] in CASES | {"studies"}
    ]
    assert not bad, "\n".join(bad)


def test_the_contract_catches_an_import(tmp_path):
    # the checker itself: a module that imports the case study inside a function is caught
    p = tmp_path / "m.py"
    p.write_text("def f():\n    from thesis_case import printed\n    import thesis_case.beam\n")
    assert [n.split(".")[0] for n in imports_of(p)] == ["thesis_case", "thesis_case"]
