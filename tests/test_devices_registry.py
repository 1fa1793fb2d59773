"""``register_device``: a link written here (a Maxwell damper: a spring beside a damper in
series with a relaxation spring 4k) designs on the one-mode modal route of a 1-DOF
``hinf``, and its receptance equals this file's 2-DOF formula to 1e-12."""

from __future__ import annotations

import math

import numpy as np
import pytest

from absorber_opt.absorber import Host
from absorber_opt.design.modal_host import coupled_response
from absorber_opt.design.objectives import hinf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.response import receptance
from absorber_opt.devices import DEVICES, LINKS, Device, register_device

HOST = Host.from_frequency(1.0, 1.0, 0.0)  # m = 1 kg, f = 1 Hz, undamped
BAND = (0.5, 1.6)
NAME = "maxwell_test"


def maxwell(w, w2, c, k, b):
    """``k + (i c w)(4 k) / (4 k + i c w)`` as (re, im), N/m: homogeneous in (k, c w)."""
    r = 4.0 * k
    den = r * r + c * c * w2
    return k + r * c * c * w2 / den, r * r * c * w / den


def formula(f_hz, mass, k, c):
    """Host receptance (m/N) of the host with a mass on the Maxwell link, by Cramer's rule
    on ``[[z_h + Y, -Y], [-Y, Y - m w^2]] (x, x_a) = (1, 0)``."""
    w = 2 * math.pi * np.asarray(f_hz, float)
    y = k + (1j * c * w) * (4 * k) / (4 * k + 1j * c * w)
    z_h = HOST.stiffness - HOST.mass * w * w + 1j * HOST.damping * w
    d_a = y - mass * w * w
    return d_a / ((z_h + y) * d_a - y * y)


@pytest.fixture
def registered():
    dev = Device(NAME, "", True, False, False, False, "none", "Maxwell damper beside k")
    register_device(NAME, dev, maxwell)
    yield dev
    DEVICES.pop(NAME)
    LINKS.pop(NAME)


def test_a_registered_device_designs_on_the_one_mode_route(registered):
    prob = DesignProblem(HOST)
    prob.add_absorber(0.05, (0.01, 0.6), BAND, device=NAME)
    prob.minimize(hinf(BAND))
    sol = prob.solve("ipopt")
    assert sol.success and "one-mode" in sol.extra["engine"], sol.extra.get("engine")
    a = sol.absorbers[0]
    assert a.device == NAME
    f = np.geomspace(*BAND, 4001)
    mine = formula(f, a.mass, a.stiffness, a.damping)
    got = receptance(f, HOST, [a])  # the 1-DOF engine, through the registered link
    assert np.max(np.abs(got - mine) / np.abs(mine)) < 1e-12
    # the one-mode modal host (shape 1/sqrt(m), no residual), its coupled solve
    from absorber_opt.design.modal_host import ModalHost

    shape = np.array([[1.0 / math.sqrt(HOST.mass)]])
    one = ModalHost(np.array([1.0]), np.array([0.0]), shape, ("x",), np.zeros((1, 1)), "x", 1.0)
    x, _ = coupled_response(one, f, [a], ["x"], {"x": 1.0}, ["x"])
    assert np.max(np.abs(x[0] - mine) / np.abs(mine)) < 1e-12
    # the design's value is the formula's peak over the band (a fine grid reaches it)
    assert np.max(np.abs(mine)) * HOST.stiffness <= sol.objective * (1 + 1e-7)


@pytest.mark.parametrize(
    "args, words",
    [
        (("", None), "non-empty name"),
        (("tmd", None), "built in"),
        ((NAME, "not a device"), "give a Device"),
        ((NAME, Device("other", "", True, False, False, False, "", "")), "give a Device"),
        ((NAME, Device(NAME, "loss_factor", False, False, False, False, "", "")), "extra"),
        ((NAME, Device(NAME, "inertance_ratio", True, True, True, False, "", "")), "grounded"),
        ((NAME, Device(NAME, "", True, False, False, False, "", "")), "needs a link"),
    ],
)
def test_register_device_refuses_what_the_engines_cannot_take(args, words):
    with pytest.raises(ValueError, match=words):
        register_device(*args)
    assert NAME not in DEVICES and NAME not in LINKS


def test_a_registered_device_has_no_nastran_cards(registered):
    from absorber_opt.absorber import Absorber
    from absorber_opt.devices import nastran_mapping

    with pytest.raises(ValueError, match="no NASTRAN cards"):
        nastran_mapping(Absorber(0.05, 2.0, 0.1, NAME))


def test_a_study_file_names_a_registered_device(registered, tmp_path):
    from absorber_opt.design.study import load_study

    p = tmp_path / "s.toml"
    p.write_text(f"""
[host]
mass = 1.0
stiffness = 39.47841760435743  # (2 pi)^2: 1 Hz
[objective]
kind = "hinf"
band_hz = [0.5, 1.6]
[[absorbers]]
device = "{NAME}"
mass_ratio = 0.05
damping_ratio = [0.01, 0.6]
tuning_hz = [0.5, 1.6]
[solver]
methods = ["ipopt"]
""")
    study = load_study(p)
    assert study.specs[0]["device"] == NAME and "" not in study.specs[0]
    a = study.solve("ipopt").absorbers[0]
    f = np.geomspace(*BAND, 201)
    mine = formula(f, a.mass, a.stiffness, a.damping)
    assert np.max(np.abs(receptance(f, HOST, [a]) - mine) / np.abs(mine)) < 1e-12


def test_a_registered_device_has_no_mck_form(registered):
    from absorber_opt.absorber import Absorber
    from absorber_opt.design.response import system_matrices

    with pytest.raises(ValueError, match="no M, C, K form"):
        system_matrices(HOST, [Absorber(0.05, 2.0, 0.1, NAME)])
