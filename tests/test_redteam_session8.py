"""Red team of session 8: placement from physical starts and user objectives written once.

Oracles written here: direct solves of ``(K - w^2 M + i w C) x = f`` of the lumped test beam
with the absorber attached, its reference mass and stiffness from ``scipy.linalg.eigh``, and
a Nelder-Mead minimum (scipy) of that objective.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import absorber_opt as ao
from absorber_opt.cli import main
from absorber_opt.design.objectives import OBJECTIVES, OnResponse, amplitude, register_objective

TWO_PI = 2 * math.pi
BUILTIN = ("drive", "hinf", "h2", "psd_h2", "chatter")


@dataclass(frozen=True)
class MassPenalised(OnResponse):
    """Drive at two frequencies plus a mass penalty; ``kind`` set per test."""

    frequencies_hz: tuple = (18.0, 22.0)
    penalty: float = 5.0
    kind: str = "rt8_mass_penalised"

    def on_response(self, response, design):
        amp = sum(amplitude(response, f) for f in self.frequencies_hz)
        return amp + self.penalty * sum(design.masses) / design.reference_mass


def _direct(M, C, K, a, p: int, w: float, load: int) -> np.ndarray:
    """Displacements (m) of the structure with a TMD ``a`` at dof ``p`` under a unit force
    at dof ``load``, at ``w`` rad/s, by a direct solve."""
    n = len(M)
    Mt, Ct, Kt = (np.zeros((n + 1, n + 1)) for _ in range(3))
    Mt[:n, :n], Ct[:n, :n], Kt[:n, :n] = M, C, K
    Mt[n, n] = a.mass
    for A, v in ((Ct, a.damping), (Kt, a.stiffness)):
        A[np.ix_([p, n], [p, n])] += v * np.array([[1.0, -1.0], [-1.0, 1.0]])
    rhs = np.zeros(n + 1, complex)
    rhs[load] = 1.0
    return np.linalg.solve(Kt - w * w * Mt + 1j * w * Ct, rhs)[:n]


def _chain_host():
    """A 3-dof chain's modal host (every mode kept: no truncation)."""
    from absorber_opt.design.modal_host import modal_host
    from absorber_opt.model import MCK

    k1, k2, k3 = 4.0e4, 3.0e4, 2.0e4
    K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3]])
    M = np.diag([2.0, 1.5, 1.0])
    rayleigh = (0.5, 2.0e-5)
    mck = MCK(
        M,
        rayleigh[0] * M + rayleigh[1] * K,
        K,
        ("d0", "d1", "d2"),
        rayleigh=rayleigh,
        attachment_dof="d0",
    )
    return modal_host(mck, ["d0", "d1", "d2"], n_modes=3)


@pytest.mark.parametrize("kind", BUILTIN)
def test_a_user_objective_of_a_builtin_kind_is_refused_on_both_hosts(kind):
    """Found: on a modal host a user objective of kind "drive" was replaced by the built-in
    drive at ``check`` (the design and objective the built-in's, reported as the user's);
    "hinf"/"h2" said "needs bands_hz", "chatter"/"psd_h2" raised AttributeError; on a
    1-DOF host a linked device routed it to the one-mode modal host the same way."""
    user = MassPenalised(kind=kind)
    host = _chain_host()
    modal = ao.DesignProblem(host)
    modal.add_absorber("d0", mass_ratio=(0.02, 0.3), damping_ratio=(0.01, 0.3), tuning_hz=(5, 20))
    modal.add_load_case({"d2": 1.0}, [11.5])
    one = ao.DesignProblem(ao.Host.from_frequency(100.0, 20.0, 0.02))
    one.add_absorber(0.05, (0.01, 0.3), (10.0, 30.0), device="parallel", inertance_ratio=0.01)
    for prob in (modal, one):
        with pytest.raises(ValueError) as err:
            prob.minimize(user)
        msg = str(err.value)
        assert "\n" not in msg and repr(kind) in msg and "kind of its own" in msg


def test_a_user_objective_of_its_own_kind_is_the_direct_solve():
    """The same objective under a kind of its own designs on the chain, its value the direct
    solve of the chain with the absorber (no built-in replaces it)."""
    host = _chain_host()
    f1 = float(host.frequencies_hz[0])
    user = MassPenalised(frequencies_hz=(0.85 * f1, 1.15 * f1))
    prob = ao.DesignProblem(host)
    prob.add_absorber(
        "d0", mass_ratio=(0.02, 0.3), damping_ratio=(0.01, 0.3), tuning_hz=(0.6 * f1, 1.4 * f1)
    )
    prob.add_load_case({"d2": 1.0}, [f1])
    prob.minimize(user)
    sol = prob.solve("ipopt")
    assert sol.success and sol.objective_kind == "rt8_mass_penalised"
    k1, k2, k3 = 4.0e4, 3.0e4, 2.0e4
    K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3]])
    M = np.diag([2.0, 1.5, 1.0])
    C = 0.5 * M + 2.0e-5 * K
    lam, V = scipy.linalg.eigh(K, M)
    m_ref = 1.0 / V[0, 0] ** 2
    k_ref = lam[0] * m_ref
    a = sol.absorbers[0]
    amp = 0.0
    for f in user.frequencies_hz:
        x = _direct(M, C, K, a, 0, TWO_PI * f, 2)
        amp += abs(x[0]) * k_ref
    assert sol.objective == pytest.approx(amp + 5.0 * a.mass / m_ref, rel=1e-9)


def test_a_registered_objective_called_with_wrong_arguments_is_one_line():
    register_objective("rt8_mp", lambda frequencies_hz, penalty: MassPenalised(frequencies_hz))
    try:
        host = _chain_host()
        for prob in (ao.DesignProblem(host), ao.DesignProblem(ao.Host.from_frequency(1, 1, 0))):
            for arguments in ({"frequencies": [1.0], "penalty": 1.0}, {}):
                with pytest.raises(ValueError) as err:
                    prob.minimize("rt8_mp", **arguments)
                assert "\n" not in str(err.value) and "'rt8_mp'" in str(err.value)
    finally:
        OBJECTIVES.pop("rt8_mp", None)


# ---------------------------------------------------------------- placement
PLACE = """
[host]
kind = "modal"
model = "test_beam"
method = "lumped"
segments = 10
modes = 3
reference = "w10"

[objective]
kind = "drive"

[[absorbers]]
at = ["w8", "w9", "w10"]
count = 1
mass_ratio = [0.05, 0.15]
damping_ratio = [0.005, 0.5]
tuning_hz = [15.0, 45.0]

[[load_cases]]
forces = [{ dof = "w10", amplitude_N = 1.0 }]
frequencies_hz = [20.0, 40.0]

[[outputs]]
dof = "w10"

[solver]
methods = ["penalty", "ipopt"]

[check]
band_hz = [5.0, 60.0]
"""


def test_a_second_local_method_starts_the_kept_placement_from_its_own_best(tmp_path, capsys):
    """Found: with ``methods = ["penalty", "ipopt"]`` the kept placement's IPOPT was handed
    penalty's winning start, from which it ends at 13.3 (28x the placement's optimum):
    the placement's physical starts served the first method only. Oracle: the drive of the
    full 10-dof lumped beam with the absorber at the kept dof, minimised by Nelder-Mead."""
    from absorber_opt.structures import load_structure

    path = tmp_path / "place.toml"
    path.write_text(PLACE)
    assert main(["design", str(path), "--json", "--engine", "serial"]) == 0
    out = json.loads(capsys.readouterr().out)
    dof = out["placement"][0]["dofs"][0]
    mck = load_structure("models/test_beam.toml").mck("lumped", 10)
    M, C, K = mck.M, mck.C, mck.K
    lam, V = scipy.linalg.eigh(K, M)
    tip, p = mck.dofs.index("w10"), mck.dofs.index(dof)
    m_ref = 1.0 / V[tip, 0] ** 2
    k_ref = lam[0] * m_ref

    def j(x):  # mass ratio, damping ratio, tuning (Hz), clipped to the study's box
        mu, zeta, f = np.clip(x, (0.05, 0.005, 15.0), (0.15, 0.5, 45.0))
        m, w = mu * m_ref, TWO_PI * f
        a = ao.Absorber(mass=m, stiffness=m * w * w, damping=2 * zeta * m * w)
        return sum(abs(_direct(M, C, K, a, p, TWO_PI * g, tip)[tip]) * k_ref for g in (20, 40))

    best = min(
        scipy.optimize.minimize(j, x0, method="Nelder-Mead", options={"fatol": 1e-10}).fun
        for x0 in ((0.15, 0.01, 21.0), (0.1, 0.1, 30.0), (0.15, 0.005, 40.0))
    )
    for method in ("penalty", "ipopt"):
        sol = out["solutions"][method]
        assert sol["success"] and [a["at"] for a in sol["absorbers"]] == [dof]
        assert sol["objective"] == pytest.approx(best, rel=1e-3), method


def test_a_modal_study_of_a_user_objective_reports_its_kind(tmp_path):
    """Found: ``ModalStudy.run`` labelled the JSON ``objective_kind`` with the study file's
    kind ("drive") while its solutions were of the ``objective_object`` given."""
    from dataclasses import replace

    from absorber_opt.design.study import load_study

    path = tmp_path / "one.toml"
    path.write_text(PLACE.replace('["w8", "w9", "w10"]', '"w10"').replace("count = 1\n", ""))
    study = replace(load_study(path), objective_object=MassPenalised((20.0, 40.0), 1.0))
    study = replace(study, methods=("ipopt",))
    out, sols = study.run()
    assert sols["ipopt"].success and sols["ipopt"].objective_kind == "rt8_mass_penalised"
    assert out["objective_kind"] == "rt8_mass_penalised"


@pytest.mark.parametrize("name", ["drive", "hinf", "h2", "psd_h2", "chatter"])
def test_register_objective_refuses_a_builtin_name(name):
    """Replacing a built-in in the registry would leave every kind switch reading the
    built-in's fields from the user's object."""
    from absorber_opt.design.objectives import OBJECTIVES, register_objective

    before = OBJECTIVES[name]
    with pytest.raises(ValueError, match="built in"):
        register_objective(name, lambda *a, **k: None)
    assert OBJECTIVES[name] is before


def test_register_objective_refuses_a_factory_that_is_not_callable():
    from absorber_opt.design.objectives import OBJECTIVES, register_objective

    with pytest.raises(ValueError, match="callable"):
        register_objective("not_callable_objective", 3.0)
    assert "not_callable_objective" not in OBJECTIVES


def test_an_objective_of_another_class_may_not_take_a_builtin_kind():
    """A registered objective that is not an on_response one but calls itself "drive" would
    have its fields read as the built-in drive's by every kind switch (review)."""
    from dataclasses import dataclass

    import absorber_opt as ao
    from absorber_opt.design.objectives import _Exact

    @dataclass(frozen=True)
    class Impostor(_Exact):
        kind = "drive"

        def value(self, host, absorbers) -> float:
            return 0.0

        def expressions(self, m, c, k, ma, ca, ka, p, state):
            return 0.0

    prob = ao.DesignProblem(ao.Host.from_frequency(mass=1.0, frequency_hz=1.0, damping_ratio=0.01))
    prob.add_absorber(mass_ratio=0.05, damping_ratio=(0.01, 0.3), tuning_hz=(0.5, 1.5))
    with pytest.raises(ValueError, match="built-in"):
        prob.minimize(Impostor())
    prob.minimize(ao.drive([1.0]))  # the built-in itself is taken
