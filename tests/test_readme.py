"""Every command in README.md works as written (run from a fresh folder)."""

import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).parents[1]
README = (REPO / "README.md").read_text()
# a block whose first line is "# needs: EXTRA" runs only where that extra is installed
EXTRA_MODULES = {"lab": ("pyuff", "pyFRF", "sdypy.EMA"), "files": ("pyNastran", "pyuff")}
BLOCKS = re.findall(r"```sh\n(.*?)```", README, re.S)


def _commands(block: str) -> list[str]:
    return [ln.strip() for ln in block.splitlines() if ln.strip().startswith("absorber-opt ")]


def _needs(block: str) -> str | None:
    m = re.match(r"# needs: (\w+)", block.strip())
    return m.group(1) if m else None


def _installed(extra: str) -> bool:
    try:
        return all(importlib.util.find_spec(m) is not None for m in EXTRA_MODULES[extra])
    except ModuleNotFoundError:
        return False


SH = [c for b in BLOCKS if _needs(b) is None for c in _commands(b)]
EXTRA = [(_needs(b), c) for b in BLOCKS if _needs(b) for c in _commands(b)]
FAST = [c for c in SH if not c.startswith("absorber-opt reproduce")]
SLOW = [c for c in SH if c.startswith("absorber-opt reproduce")]


def run(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run a README command as a user in the repository folder would, but writing into
    ``cwd`` (a fresh folder that sees the repository's models, studies and docs)."""
    for name in ("models", "studies", "docs"):
        if not (cwd / name).exists():
            (cwd / name).symlink_to(REPO / name)
    argv = [sys.executable, "-m", "absorber_opt", *shlex.split(cmd)[1:]]
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_readme_names_the_three_commands():
    assert 'python3 -m pip install -e ".[dev]"' in README
    assert "absorber-opt design" in SH and "python3 -m pytest" in README


def test_readme_commands_run(tmp_path):
    # in order: `design --export tuned` writes the file that `frf --design` reads
    for cmd in FAST:
        r = run(cmd, tmp_path)
        assert r.returncode == 0, f"{cmd}: {r.stderr[-1500:]}"
        assert r.stdout.strip(), cmd


@pytest.mark.parametrize(("extra", "cmd"), EXTRA)
def test_readme_commands_of_an_extra_run(tmp_path, extra, cmd):
    if not _installed(extra):
        pytest.skip(f"the {extra!r} extra is not installed here")
    r = run(cmd, tmp_path)
    assert r.returncode == 0, f"{cmd}: {r.stderr[-1500:]}"
    assert r.stdout.strip(), cmd


def test_readme_python_examples_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = "\n".join(re.findall(r"```python\n(.*?)```", README, re.S))
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "my_design" / "design.json").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("cmd", SLOW)
def test_readme_reproduce_runs(tmp_path, cmd):
    r = run(cmd, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    page = (tmp_path / "results" / "report.html").read_text()
    assert page.count("<figure>") >= 15
