"""The flat API (``import absorber_opt as ao``) names every engine a user needs, loads each
on first use, and ``dir(ao)`` lists them.

Oracles: the objects themselves, imported here from the modules that define them (an
``is`` check: the flat name is that object, not a copy), and a fresh interpreter's
``sys.modules`` after ``import absorber_opt`` (no engine module loaded yet).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

import pytest

import absorber_opt as ao

# flat name -> (module, attribute) written out here, not read from absorber_opt._LAZY
ENGINE_NAMES = {
    "ModalHost": ("absorber_opt.design.modal_host", "ModalHost"),
    "modal_host": ("absorber_opt.design.modal_host", "modal_host"),
    "modes_host": ("absorber_opt.design.modal_host", "modes_host"),
    "ModalModel": ("absorber_opt.modal_model", "ModalModel"),
    "read_modes": ("absorber_opt.io.modes", "read_modes"),
    "identify": ("absorber_opt.analysis.ema", "identify"),
    "identified_host": ("absorber_opt.analysis.ema", "identified_host"),
    "register_objective": ("absorber_opt.design.objectives", "register_objective"),
    "OnResponse": ("absorber_opt.design.objectives", "OnResponse"),
    "OBJECTIVES": ("absorber_opt.design.objectives", "OBJECTIVES"),
    "register_solver": ("absorber_opt.design.solvers", "register"),
    "register_device": ("absorber_opt.devices", "register_device"),
    "DEVICES": ("absorber_opt.devices", "DEVICES"),
    "LoadCase": ("absorber_opt.design.modal_problem", "LoadCase"),
}


@pytest.mark.parametrize("name", sorted(ENGINE_NAMES))
def test_each_engine_name_resolves_to_its_object(name):
    module, attr = ENGINE_NAMES[name]
    assert getattr(ao, name) is getattr(importlib.import_module(module), attr)
    assert name in dir(ao)
    assert name in ao.__all__


def test_the_flat_registries_are_the_engines_own():
    # a solver registered through the flat name is the one DesignProblem.solve finds
    from absorber_opt.design import solvers

    def mine(problem, **options):
        return "mine"

    ao.register_solver("flat_api_test_solver", mine)
    try:
        assert solvers.get("flat_api_test_solver") is mine
    finally:
        solvers._REGISTRY.pop("flat_api_test_solver", None)
    assert set(ao.OBJECTIVES) >= {"drive", "hinf", "h2"}


def test_import_stays_cheap():
    # the engines (CasADi, scipy, the design and analysis packages) load on first use only
    code = (
        "import sys, absorber_opt as ao; dir(ao); "
        "heavy = [m for m in ('casadi', 'scipy', 'absorber_opt.design', "
        "'absorber_opt.analysis', 'absorber_opt.io.modes', 'absorber_opt.modal_model') "
        "if m in sys.modules]; print(heavy)"
    )
    env = dict(os.environ)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
