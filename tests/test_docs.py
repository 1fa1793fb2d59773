"""The API reference builds without a warning and covers the library; the flat API has docs."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import absorber_opt

ROOT = Path(__file__).resolve().parents[1]
# not reference material: the command line, the benchmark scripts, the case-study report
UNDOCUMENTED = (
    "absorber_opt.cli",
    "absorber_opt.bench",
    "absorber_opt.report",
    "absorber_opt.__main__",
)


def library_modules() -> set[str]:
    out = set()
    for p in (ROOT / "absorber_opt").rglob("*.py"):
        parts = p.relative_to(ROOT).with_suffix("").parts
        if "studies" in parts or p.name == "__init__.py" and len(parts) > 2:
            continue  # package data; sub-package __init__ files hold no API
        name = ".".join(parts[:-1] if p.name == "__init__.py" else parts)
        if not name.startswith(UNDOCUMENTED):
            out.add(name)
    return out


def test_every_library_module_has_a_reference_page():
    pages = "\n".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.md"))
    documented = set(re.findall(r"^::: (\S+)", pages, re.M))
    assert library_modules() - documented == set()


def test_every_flat_name_resolves_and_has_a_docstring():
    for name in absorber_opt.__all__:
        obj = getattr(absorber_opt, name)
        if name != "__version__":
            assert (obj.__doc__ or "").strip(), name


@pytest.mark.docs
def test_reference_builds_strictly(tmp_path):
    site = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    design = (site / "api" / "design" / "index.html").read_text()
    assert 'id="absorber_opt.design.problem.DesignProblem"' in design
    examples = (site / "examples" / "index.html").read_text()
    # every numbered example file, included whole
    assert examples.count("import absorber_opt as ao") == len(
        list((ROOT / "docs" / "examples").glob("ex*.py"))
    )
