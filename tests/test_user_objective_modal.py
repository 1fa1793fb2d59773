"""A user objective written once (``OnResponse.on_response``) on the 1-DOF and modal hosts.

Oracles written here: direct solves of ``(K - w^2 M + i w C) x = f`` of the structure with
the absorbers attached (2 dofs for the 1-DOF host, 3 + 2 for the chain), its reference
mass and stiffness from ``scipy.linalg.eigh``, and a Nelder-Mead polish (scipy) of that
objective from the solver's optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import absorber_opt as ao
from absorber_opt.design.modal_host import ModalHost, modal_host
from absorber_opt.design.objectives import (
    OBJECTIVES,
    OnResponse,
    _Exact,
    amplitude,
    register_objective,
)
from absorber_opt.model import MCK

TWO_PI = 2 * math.pi
FREQS = (18.0, 22.0)  # Hz, the 1-DOF tests' excitation
PENALTY = 20.0


@dataclass(frozen=True)
class DriveMass(OnResponse):
    frequencies_hz: tuple
    penalty: float
    kind = "test_drive_mass"

    def on_response(self, response, design):
        amp = sum(amplitude(response, f) for f in self.frequencies_hz)
        return amp + self.penalty * sum(design.masses) / design.reference_mass


@pytest.fixture
def registered():
    register_objective(
        "test_drive_mass", lambda frequencies_hz, penalty: DriveMass(tuple(frequencies_hz), penalty)
    )
    yield
    OBJECTIVES.pop("test_drive_mass", None)


def _tmd(mass: float, tuning_hz: float, zeta: float) -> ao.Absorber:
    w = TWO_PI * tuning_hz
    return ao.Absorber(mass=mass, stiffness=mass * w * w, damping=2 * zeta * mass * w)


def _coupled(M, C, K, absorbers, at, f_hz, force) -> np.ndarray:
    """Structure displacements (m) and absorber strokes under ``force`` (N) at ``f_hz``, by
    a direct solve of the structure with the absorbers attached at dofs ``at``."""
    n, na = len(M), len(absorbers)
    Mt, Ct, Kt = (np.zeros((n + na, n + na)) for _ in range(3))
    Mt[:n, :n], Ct[:n, :n], Kt[:n, :n] = M, C, K
    for j, (a, p) in enumerate(zip(absorbers, at, strict=True)):
        Mt[n + j, n + j] = a.mass
        for A, v in ((Ct, a.damping), (Kt, a.stiffness)):
            idx = np.ix_([p, n + j], [p, n + j])
            A[idx] += v * np.array([[1.0, -1.0], [-1.0, 1.0]])
    w = TWO_PI * f_hz
    rhs = np.zeros(n + na, complex)
    rhs[:n] = force
    x = np.linalg.solve(Kt - w * w * Mt + 1j * w * Ct, rhs)
    strokes = np.array([x[n + j] - x[p] for j, p in enumerate(at)])
    return x[:n], strokes


# ---------------------------------------------------------------- one mode = 1-DOF host
def test_one_mode_host_has_the_1dof_optimum(registered):
    m, fn, zeta = 100.0, 20.0, 0.02
    host = ao.Host.from_frequency(mass=m, frequency_hz=fn, damping_ratio=zeta)
    # one mode: shape 1/sqrt(m), no residual
    shape, residual = np.full((1, 1), 1 / math.sqrt(m)), np.zeros((1, 1))
    one = ModalHost(np.array([fn]), np.array([zeta]), shape, ("x",), residual, "x", m)
    bounds = dict(mass_ratio=(0.01, 0.3), damping_ratio=(0.005, 0.3), tuning_hz=(10.0, 30.0))
    p1 = ao.DesignProblem(host)
    p1.add_absorber(**bounds)
    p1.minimize("test_drive_mass", frequencies_hz=FREQS, penalty=PENALTY)  # by name
    pm = ao.DesignProblem(one)
    pm.add_absorber("x", **bounds)
    pm.add_load_case({"x": 2.5}, [fn])  # |F| divides out
    pm.minimize(DriveMass(FREQS, PENALTY))  # by object

    def oracle(absorbers):  # 2-dof direct solves, |X| k / F
        M, C, K = np.array([[m]]), np.array([[host.damping]]), np.array([[host.stiffness]])
        amp = sum(
            abs(_coupled(M, C, K, absorbers, [0], f, [1.0])[0][0]) * host.stiffness for f in FREQS
        )
        return amp + PENALTY * sum(a.mass for a in absorbers) / m

    for method in ("ipopt", "penalty"):
        s1, sm = p1.solve(method), pm.solve(method)
        assert s1.success and sm.success
        assert sm.objective == pytest.approx(s1.objective, rel=1e-8, abs=0)
        assert oracle(sm.absorbers) == pytest.approx(sm.objective, rel=1e-10)
        assert oracle(s1.absorbers) == pytest.approx(s1.objective, rel=1e-10)
        assert sm.objective_kind == "test_drive_mass"


# ---------------------------------------------------------------- a 3-mode chain
MASSES = np.array([2.0, 1.5, 1.0])  # kg
SPRINGS = np.array([4.0e4, 3.0e4, 2.0e4])  # N/m: ground-0, 0-1, 1-2
RAYLEIGH = (0.5, 2.0e-5)  # C = a M + b K: modes diagonalise it exactly
AT = ("d0", "d2")
CASES = ({"d1": 3.0, "d2": 1.0j}, {"d0": -2.0})
OUTPUTS = {"d0": 1.0, "d2": 0.5}


def _chain():
    k1, k2, k3 = SPRINGS
    K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3]])
    M = np.diag(MASSES)
    return M, RAYLEIGH[0] * M + RAYLEIGH[1] * K, K


def _chain_problem(quantity: str = "displacement"):
    M, C, K = _chain()
    mck = MCK(M, C, K, ("d0", "d1", "d2"), rayleigh=RAYLEIGH, attachment_dof="d0")
    host = modal_host(mck, ["d0", "d1", "d2"], n_modes=3)  # every mode: no truncation
    f1 = float(host.frequencies_hz[0])
    prob = ao.DesignProblem(host)
    for point in AT:
        prob.add_absorber(
            point, mass_ratio=(0.02, 0.3), damping_ratio=(0.01, 0.3), tuning_hz=(0.6 * f1, 1.4 * f1)
        )
    for forces in CASES:
        prob.add_load_case(forces, [f1])
    prob.set_outputs({0: 1.0, 1: 0.5} if quantity == "stroke" else OUTPUTS, quantity)
    freqs = (0.85 * f1, 1.15 * f1, 2.0 * f1)
    prob.minimize(DriveMass(freqs, 5.0))
    return prob, (M, C, K), freqs


def _chain_oracle(mck, absorbers, freqs, quantity, penalty=5.0) -> float:
    """sum over frequencies, load cases and outputs of w_o |y_o| k_ref / |F| + penalty mass
    ratio, by direct solves; k_ref and m_ref from the first mode (eigh)."""
    M, C, K = mck
    lam, V = scipy.linalg.eigh(K, M)  # mass-normalised shapes
    w1 = math.sqrt(lam[0])
    m_ref = 1.0 / V[0, 0] ** 2  # the modal mass at d0 of the first mode
    k_ref = w1 * w1 * m_ref
    at = [0, 2]
    total = 0.0
    for f in freqs:
        for forces in CASES:
            fvec = np.zeros(3, complex)
            for p, v in forces.items():
                fvec[int(p[1])] = v
            x, st = _coupled(M, C, K, absorbers, at, f, fvec)
            scale = k_ref / max(abs(v) for v in forces.values())
            if quantity == "stroke":
                total += (abs(st[0]) + 0.5 * abs(st[1])) * scale
                continue
            g = TWO_PI * f / w1 if quantity == "velocity" else 1.0
            total += (abs(x[0]) + 0.5 * abs(x[2])) * g * scale
    return total + penalty * sum(a.mass for a in absorbers) / m_ref


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "stroke"])
def test_chain_value_is_the_coupled_receptance(quantity):
    import casadi as cs

    prob, mck, freqs = _chain_problem(quantity)
    s = np.array([0.3, 0.7, 0.2, 0.6, 0.4, 0.55])[: len(prob.variables)]
    absorbers = prob.absorbers_at(s)
    want = _chain_oracle(mck, absorbers, freqs, quantity)
    assert prob.evaluate(absorbers) == pytest.approx(want, rel=1e-10)
    prob.check()
    z, _, f, _ = prob.penalty_terms(None, 1.0, 1.0)  # the solvers' expression
    got = float(cs.Function("f", [z], [f])(s))
    assert got == pytest.approx(want, rel=1e-10)


def test_chain_optimum_is_no_worse_than_nelder_mead():
    prob, mck, freqs = _chain_problem()
    M, _, K = mck
    lam, V = scipy.linalg.eigh(K, M)
    m_ref = 1.0 / V[0, 0] ** 2  # the modal mass at d0 of the first mode
    bounds = [
        (0.02, 0.3),
        (0.01, 0.3),
        (0.6 * math.sqrt(lam[0]) / TWO_PI, 1.4 * math.sqrt(lam[0]) / TWO_PI),
    ]

    def j(x):  # per absorber: mass ratio, damping ratio, tuning (Hz)
        absorbers = [_tmd(x[3 * i] * m_ref, x[3 * i + 2], x[3 * i + 1]) for i in range(2)]
        return _chain_oracle(mck, absorbers, freqs, "displacement")

    for method in ("ipopt", "penalty"):
        sol = prob.solve(method)
        assert sol.success, sol.status
        x0 = np.array(
            [v for a in sol.absorbers for v in (a.mass / m_ref, a.damping_ratio, a.tuning_hz)]
        )
        assert j(x0) == pytest.approx(sol.objective, rel=1e-10)
        x0 = np.clip(x0, *np.array(bounds * 2).T)  # round-off off an active bound
        nm = scipy.optimize.minimize(
            j,
            x0,
            method="Nelder-Mead",
            bounds=bounds * 2,
            options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 4000},
        )
        assert sol.objective <= nm.fun + 1e-6


# ---------------------------------------------------------------- without the hook
@dataclass(frozen=True)
class OneDofOnly(_Exact):
    kind = "test_one_dof_only"

    def value(self, host, absorbers):
        return 0.0

    def expressions(self, m, c, k, ma, ca, ka, p, state):
        return sum(ma) / m


def test_an_objective_without_the_hook_is_refused_in_one_line():
    register_objective("test_one_dof_only", lambda scale=1.0: OneDofOnly())
    try:
        prob, _, _ = _chain_problem()
        for given in (OneDofOnly(), "test_one_dof_only"):
            arguments = {"scale": 2.0} if isinstance(given, str) else {}
            with pytest.raises(ValueError) as err:
                prob.minimize(given, **arguments)
            msg = str(err.value)
            assert "\n" not in msg
            assert "'test_one_dof_only' is not available on a modal host" in msg
            assert "on_response" in msg
    finally:
        OBJECTIVES.pop("test_one_dof_only", None)


def test_chain_multistart_is_no_worse_than_one_start():
    prob, mck, freqs = _chain_problem()
    one, many = prob.solve("ipopt"), prob.solve("multistart")
    assert many.success, many.status
    assert _chain_oracle(mck, many.absorbers, freqs, "displacement") == pytest.approx(
        many.objective, rel=1e-10
    )
    assert many.objective <= one.objective + 1e-12
