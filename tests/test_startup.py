"""Start-up (issue 21): commands import what they use, numba's loops are cached in the
folder the user names (or nowhere), and Dask workers get one BLAS thread."""

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from absorber_opt import cache
from absorber_opt.workers import BLAS_ENV

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, **env) -> str:
    full = {**os.environ, **env}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=full, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_cache_folder_is_named_or_off(monkeypatch, tmp_path):
    monkeypatch.setenv(cache.ENV, str(tmp_path / "c"))
    assert cache.cache_dir() == tmp_path / "c"
    for off in ("off", "0", "OFF", ""):
        monkeypatch.setenv(cache.ENV, off)
        assert cache.cache_dir() is None and not cache.enabled()
    monkeypatch.delenv(cache.ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "absorber_opt"


# the loops' numba cache statistics after one call of each, in a fresh process
_KERNEL = """
import json, numpy as np
from absorber_opt.analysis import frf_kernel, lti
w = np.linspace(1.0, 100.0, 7); lam = np.arange(1.0, 6.0) * 400.0; c = np.ones(5)
lti.modal_sum(np.ones((1, 5)), lam, c, w, kernel="numba")
fused, _ = frf_kernel.numba_loops()
print(json.dumps({"hits": sum(fused.stats.cache_hits.values()),
                  "misses": sum(fused.stats.cache_misses.values()),
                  "cache": type(fused._cache).__name__}))
"""


def test_numba_loops_cached_in_the_named_folder(tmp_path):
    env = {cache.ENV: str(tmp_path), "NUMBA_CACHE_DIR": ""}
    first = json.loads(_python(_KERNEL, **env))
    assert list((tmp_path / "numba").rglob("*fused*.nbi")), "no index in the named folder"
    second = json.loads(_python(_KERNEL, **env))
    assert first["misses"] >= 1 and (second["hits"], second["misses"]) == (1, 0)


def test_numba_cache_off_writes_nothing(tmp_path):
    home = tmp_path / "home"
    env = {cache.ENV: "off", "NUMBA_CACHE_DIR": "", "XDG_CACHE_HOME": str(home)}
    stats = json.loads(_python(_KERNEL, **env))
    assert stats["cache"] == "NullCache" and stats["hits"] == 0  # nothing read or written
    assert not home.exists()


_LOADED = "import sys; print(json.dumps(sorted(m for m in {} if m in sys.modules)))"
HEAVY = ("matplotlib", "control", "numba", "pyuff", "openfast_io", "casadi", "scipy")


def _loaded(code: str) -> list[str]:
    return json.loads(_python(f"import json\n{code}\n" + _LOADED.format(HEAVY)).splitlines()[-1])


def test_cli_parser_imports_no_library():
    assert _loaded("from absorber_opt.cli import build_parser; build_parser()") == []


def test_design_path_imports_neither_plotting_nor_control():
    loaded = _loaded("import absorber_opt.design.study, absorber_opt.cli.design")
    assert not {"matplotlib", "control", "numba", "pyuff"} & set(loaded)


def test_a_design_sweep_does_not_load_scipy_optimize(tmp_path):
    """A drive sweep's IPOPT path needs no SciPy optimiser (its import is ~0.2 s of start-up)."""
    code = "from absorber_opt.cli import main\nimport contextlib, io\n"
    code += "with contextlib.redirect_stdout(io.StringIO()):\n"
    code += "    assert main(['sweep', 'beam_absorbers', '--over', 'excitation.rpm=1100,1200', "
    code += f"'--engine', 'serial', '--out', {str(tmp_path / 's')!r}]) == 0\n"
    code += "import sys; print(json.dumps('scipy.optimize' in sys.modules))"
    assert json.loads(_python(f"import json\n{code}").splitlines()[-1]) is False


def test_frf_at_one_frequency_does_not_load_numba(tmp_path):
    code = "from absorber_opt.cli import main\nimport contextlib, io\n"
    code += "with contextlib.redirect_stdout(io.StringIO()):\n"
    code += "    assert main(['frf', '--freq-hz', '20']) == 0"
    loaded = _loaded(code)
    assert "numba" not in loaded and "matplotlib" not in loaded


_RUN = """
from absorber_opt.design.study import load_study, study_path
out, sols = load_study(study_path(None), {0}).run()
assert all(s.success for s in sols.values()) and list(sols) == {1}
"""
MODAL = (
    "absorber_opt.design.modal_study",
    "absorber_opt.design.modal_problem",
    "absorber_opt.design.modal_host",
)


def _loaded_by(code: str, names) -> list[str]:
    script = f"import json\n{code}\n" + _LOADED.format(tuple(names))
    return json.loads(_python(script).splitlines()[-1])


def test_one_dof_study_does_not_load_the_modal_modules():
    assert _loaded_by(_RUN.format(None, ["ipopt", "penalty"]), MODAL) == []


def test_ipopt_only_study_does_not_load_scipy_optimize():
    # the default study with IPOPT alone: L-BFGS-B (penalty) is the only user of scipy.optimize
    code = _RUN.format({"solver.methods": ["ipopt"]}, ["ipopt"])
    assert _loaded_by(code, ("scipy.optimize", *MODAL)) == []


_ENTRY = """
import gc, runpy, sys
sys.argv = ["absorber-opt", "design", "no_such_study"]
try:
    {}
except SystemExit as exc:
    print(exc.code, gc.get_freeze_count() > 0)
"""


def test_the_command_exits_with_its_objects_frozen():
    # the process's entry point skips the exit-time collections; main() itself does not
    command = _ENTRY.format('runpy.run_module("absorber_opt", run_name="__main__")')
    assert _python(command).split() == ["2", "True"]
    in_process = _ENTRY.format("from absorber_opt.cli import main; sys.exit(main(sys.argv[1:]))")
    assert _python(in_process).split() == ["2", "False"]
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["absorber-opt"] == "absorber_opt.cli:run"


@pytest.mark.dask
def test_dask_workers_get_one_blas_thread(monkeypatch):
    pytest.importorskip("distributed")
    from absorber_opt import sweep

    for k in BLAS_ENV:  # the workers would otherwise inherit the test's own limits
        monkeypatch.delenv(k, raising=False)
    keys = sorted(BLAS_ENV)
    got = dict(sweep._dask_completed(os.getenv, keys, 1, None))
    assert got == BLAS_ENV


def test_design_modules_import_no_scipy():
    # any SciPy submodule costs a start-up ~0.3 s (its array-API layer loads numpy.f2py,
    # numpy.testing, numpy.ma); a design imports scipy.linalg, optimize where it solves
    code = "import absorber_opt.design.study, absorber_opt.cli.design, absorber_opt.structures"
    assert _loaded_by(code, ("scipy", "numpy.f2py")) == []


def test_ipopt_only_study_does_not_load_scipy_sparse():
    # a dense 1-DOF study: eigh (scipy.linalg) is its only SciPy call
    code = _RUN.format({"solver.methods": ["ipopt"]}, ["ipopt"])
    assert _loaded_by(code, ("scipy.sparse",)) == []


def test_issparse_without_scipy_agrees_with_scipy():
    code = "import numpy as np\nfrom absorber_opt.model import issparse\n"
    code += "print(json.dumps([issparse(np.eye(2)), 'scipy.sparse' in sys.modules]))"
    assert json.loads(_python(f"import json, sys\n{code}")) == [False, False]
    import numpy as np
    import scipy.sparse

    from absorber_opt.model import issparse

    cases = [np.eye(2), scipy.sparse.eye(2), scipy.sparse.csr_array(np.eye(2)), 3.0, None]
    assert [issparse(a) for a in cases] == [scipy.sparse.issparse(a) for a in cases]
