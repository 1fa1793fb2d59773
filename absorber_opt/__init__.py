"""absorber_opt: dynamic vibration absorber (tuned mass damper) design on vibrating structures.

One flat namespace for the names a user needs (``import absorber_opt as ao``)::

    model = ao.assemble(ao.load_model("test_beam"))        # M, C, K with dof labels (SI)
    host = ao.reduce_to_host(model)                          # 1-DOF host at the attachment dof
    prob = ao.DesignProblem(host)
    prob.add_absorber(mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5), tuning_hz=20.0)
    prob.minimize(ao.drive([20.0]))
    sol = prob.solve("ipopt")                                # or "penalty"
    ao.write_design("tuned", host, sol.absorbers)

Structural models ([`absorber_opt.structures`][]) give mass, damping and stiffness
matrices (`MCK`); `absorber_opt.excitation` gives rotor loads;
`absorber_opt.design` tunes absorbers; `absorber_opt.analysis` verifies designs
on the full models (state space, FRFs) and identifies modes; `absorber_opt.io` reads
and writes files. SI units everywhere; frequencies are in Hz at the interfaces and rad/s
inside. The names are loaded on first use, so ``import absorber_opt`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

from absorber_opt.errors import InputError, SolveError

__version__ = "0.2.0"

# name -> module that defines it (imported on first attribute access, PEP 562)
_LAZY = {
    "MCK": ("absorber_opt.model", "MCK"),
    "load_model": ("absorber_opt.structures", "load_structure"),
    "load_reference": ("absorber_opt.structures", "load_reference"),
    "assemble": ("absorber_opt.structures.assemble", "assemble"),
    "Host": ("absorber_opt.absorber", "Host"),
    "Absorber": ("absorber_opt.absorber", "Absorber"),
    "DesignProblem": ("absorber_opt.design.problem", "DesignProblem"),
    "ModalHost": ("absorber_opt.design.modal_host", "ModalHost"),
    "modal_host": ("absorber_opt.design.modal_host", "modal_host"),
    "modes_host": ("absorber_opt.design.modal_host", "modes_host"),
    "LoadCase": ("absorber_opt.design.modal_problem", "LoadCase"),
    "Solution": ("absorber_opt.design.result", "Solution"),
    "drive": ("absorber_opt.design.objectives", "drive"),
    "hinf": ("absorber_opt.design.objectives", "hinf"),
    "h2": ("absorber_opt.design.objectives", "h2"),
    "psd_h2": ("absorber_opt.design.objectives", "psd_h2"),
    "chatter": ("absorber_opt.design.objectives", "chatter"),
    "kanai_tajimi": ("absorber_opt.design.spectra", "kanai_tajimi"),
    "band_white": ("absorber_opt.design.spectra", "band_white"),
    "rotor_harmonics": ("absorber_opt.design.spectra", "rotor_harmonics"),
    "read_spectrum": ("absorber_opt.design.spectra", "read_spectrum"),
    "speed_bands_hz": ("absorber_opt.design.objectives", "speed_bands_hz"),
    "register_objective": ("absorber_opt.design.objectives", "register_objective"),
    "OnResponse": ("absorber_opt.design.objectives", "OnResponse"),
    "OBJECTIVES": ("absorber_opt.design.objectives", "OBJECTIVES"),
    "register_solver": ("absorber_opt.design.solvers", "register"),
    "register_device": ("absorber_opt.devices", "register_device"),
    "DEVICES": ("absorber_opt.devices", "DEVICES"),
    "reduce_to_host": ("absorber_opt.design.reduction", "reduce_to_host"),
    "load_study": ("absorber_opt.design.study", "load_study"),
    "attach": ("absorber_opt.analysis.lti", "attach"),
    "frequency_response": ("absorber_opt.analysis.lti", "frequency_response"),
    "receptance": ("absorber_opt.analysis.lti", "receptance"),
    "state_space": ("absorber_opt.analysis.lti", "state_space"),
    "identify": ("absorber_opt.analysis.ema", "identify"),
    "identified_host": ("absorber_opt.analysis.ema", "identified_host"),
    "ModalModel": ("absorber_opt.modal_model", "ModalModel"),
    "read_modes": ("absorber_opt.io.modes", "read_modes"),
    "write_design": ("absorber_opt.io.export", "write_design"),
    "read_design": ("absorber_opt.io.export", "read_design"),
}

__all__ = ["InputError", "SolveError", "__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'absorber_opt' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
