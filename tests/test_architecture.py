"""The library stands apart from its case studies: an import contract, checked on the source.

Every module of ``absorber_opt`` is parsed (not imported), and every import it makes, at
module level or inside a function, is collected. No import may reach a case-study package
of the top-level ``studies/`` folder: the library finds a case as data
(:func:`absorber_opt.report.case_packages`), never by name.
"""

import ast
import pkgutil
import re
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


def _module_graph(toplevel_only: bool) -> dict[str, set[str]]:
    """Library module -> library modules it imports (at module level, or anywhere)."""
    mods = {}
    for p in LIBRARY.rglob("*.py"):
        name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    graph = {}
    for name, p in mods.items():
        tree = ast.parse(p.read_text(), str(p))
        nodes = tree.body if toplevel_only else list(ast.walk(tree))
        found = set()
        for n in nodes:
            if isinstance(n, ast.Import):
                found |= {a.name for a in n.names}
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                found |= {n.module} | {f"{n.module}.{a.name}" for a in n.names}
        graph[name] = {m for m in found if m in mods} - {name}
    return graph


def _reaches(graph: dict[str, set[str]], a: str, b: str) -> bool:
    seen, todo = set(), [a]
    while todo:
        m = todo.pop()
        if m == b:
            return True
        if m not in seen:
            seen.add(m)
            todo += graph.get(m, ())
    return False


def test_no_import_cycle_at_module_level():
    graph = _module_graph(toplevel_only=True)
    cycles = [(a, b) for a in graph for b in graph[a] if _reaches(graph, b, a)]
    assert not cycles, cycles


def test_the_two_old_cycles_are_gone_even_through_lazy_imports():
    graph = _module_graph(toplevel_only=False)
    pairs = [
        ("absorber_opt.analysis.correlation", "absorber_opt.structures.tail_boom"),
        ("absorber_opt.design.problem", "absorber_opt.design.solvers.ipopt"),
        ("absorber_opt.design.problem", "absorber_opt.design.solvers.penalty"),
    ]
    for a, b in pairs:
        assert not (_reaches(graph, a, b) and _reaches(graph, b, a)), (a, b)


# The thesis's numbering: equations, tables and figures "2.1.3-7", sections "§4.2.3",
# appendices "App. A.3". Textbook references (Przemieniecki §11.4, Den Hartog sec. 3.3) pass.
THESIS_NUMBER = re.compile(r"\d\.\d(?:\.\d)*-\d|§\s?[1-5]\.\d|App\.\s?[A-C]\b")


def test_no_library_module_names_a_thesis_number():
    bad = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in sorted(LIBRARY.rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if THESIS_NUMBER.search(line)
    ]
    assert not bad, "\n".join(bad)


def test_the_number_check_catches_the_thesis_style():
    for text in ("eq. 2.1.3-7", "Table 3.2-1", "(§4.2.3)", "App. A.3"):
        assert THESIS_NUMBER.search(text), text
    for text in ("Przemieniecki §11.4", "Den Hartog sec. 3.3", "version 0.2.0", "n8.uy"):
        assert not THESIS_NUMBER.search(text), text
