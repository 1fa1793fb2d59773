"""Issue 20's "must hold": one design engine for every host, against oracles written here.

- Every shipped study keeps its optimum by IPOPT (objective to 1e-9, design to 1e-6) and
  by the penalty method (to its convergence, 1e-6: see PENALTY_RTOL). Oracle: the engine
  BEFORE the one-engine refactor, an independent implementation: the values below are the
  output of ``absorber-opt design <study> --json`` run on commit da62930 (``git worktree add
  /tmp/old da62930``; ``PYTHONPATH=/tmp/old python -m absorber_opt design <study>
  --json``; beam_modes_absorbers in .venv-files, with pyNastran).
- One mode at one point is the 1-DOF engine: a ModalHost of one mode (shape
  ``1/sqrt(m)``) and ``DesignProblem(Host(m, k, c))`` with the same absorbers give the
  same optimum (objective to 1e-10) for drive, hinf and band h2.
- multistart, percentile robust design and a mass Pareto front on tail_boom_modal, each
  checked by brute force: the modal response written here (modal superposition of the
  host's modes plus its residual flexibility, each absorber coupled through its dynamic
  stiffness), a differential evolution with a local polish on it, independent
  single-start solves, scenarios perturbed here, separate solves at each budget and
  central finite differences of the front.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

import absorber_opt as ao
from absorber_opt.design.modal_host import ModalHost

TWO_PI = 2.0 * math.pi

# ------------------------------------------------------------ shipped studies, old engine
# (study, method): (objective, [(mass kg, tuning Hz, damping ratio) per absorber]), as
# `absorber-opt design <study> --json` printed them on commit da62930 (module docstring)
OLD_ENGINE = {
    ("beam_absorbers", "ipopt"): (
        0.056913716555206426,
        [
            (0.2851052708788289, 19.999999999999996, 0.005),
            (0.2851052708788289, 39.99999999999999, 0.005),
        ],
    ),
    ("beam_absorbers", "penalty"): (
        0.05691371438662294,
        [
            (0.28510527885211034, 20.000000000000004, 0.004999999911464328),
            (0.2851052728740242, 40.0, 0.004999999994469336),
        ],
    ),
    ("beam_robust", "ipopt"): (
        0.48144922588520284,
        [
            (0.2851052708788289, 20.020009233170484, 0.005000000000000001),
            (0.2851052708788289, 29.999999999999996, 0.29999999999999993),
        ],
    ),
    ("beam_robust", "penalty"): (
        0.483537625934621,
        [
            (0.28510548796763185, 19.964052740962842, 0.004999999820554341),
            (0.2280842160320665, 49.99999986369497, 0.2999999833549636),
        ],
    ),
    ("beam_modal", "ipopt"): (
        0.12730527113822632,
        [
            (0.19313531760466385, 20.000216416576365, 0.005),
            (0.1545082540837311, 40.41767864341325, 0.005),
        ],
    ),
    ("beam_modal", "penalty"): (
        0.12730527113827714,
        [
            (0.19313531760466385, 20.00021640460593, 0.005),
            (0.1545082540837311, 40.417678330160214, 0.004999999999999999),
        ],
    ),
    ("beam_modes_absorbers", "ipopt"): (
        6.407920768006101,
        [
            (0.07468578816322251, 434.91053990005764, 0.13393773997436736),
        ],
    ),
    ("beam_modes_absorbers", "penalty"): (
        6.407921125078175,
        [
            (0.07468578816322251, 434.9113112387324, 0.13391190268290598),
        ],
    ),
    ("tail_boom_absorbers", "ipopt"): (
        0.4077425763227175,
        [
            (0.5743503555980438, 20.000000000000004, 0.005),
            (0.5743503555980438, 40.00000000000001, 0.005),
        ],
    ),
    ("tail_boom_absorbers", "penalty"): (
        0.4077425530034001,
        [
            (0.5743503815927106, 20.0, 0.004999999856317706),
            (0.5743503627858393, 40.0, 0.004999999989964197),
        ],
    ),
    ("tail_boom_modal", "ipopt"): (
        0.3270051678381253,
        [
            (0.5667460609144481, 39.99199583068286, 0.005000000000000001),
            (0.23325393907645467, 39.883500403696196, 0.005),
        ],
    ),
    ("tail_boom_modal", "penalty"): (
        0.3270051667236016,
        [
            (0.566746067081806, 39.99199670646194, 0.005),
            (0.23325393907645467, 39.88350927261605, 0.005),
        ],
    ),
    ("tail_boom_robust", "ipopt"): (
        1.0078049700368745,
        [
            (0.5743503555980438, 19.134860184472743, 0.005000000000000001),
            (0.4594802844784351, 39.057167073738555, 0.005000000000000001),
        ],
    ),
    ("tail_boom_robust", "penalty"): (
        1.0078048714499477,
        [
            (0.5743506613760934, 19.134860246878848, 0.004999999982786447),
            (0.4594802056826546, 39.05716680206816, 0.005000000000966493),
        ],
    ),
}


# The penalty method (BFGS on an exterior penalty) is converged to about 1e-7, and was
# reworked after da62930 (a28a559: the box kept by L-BFGS-B). The old one ended infeasible
# by up to 3e-8, so below the optimum by as much: where the old engine's two methods found
# one optimum, the penalty's oracle is that optimum (the old IPOPT value) to PENALTY_RTOL.
PENALTY_RTOL, PENALTY_DESIGN_RTOL = 1e-6, 1e-3
# beam_robust: the penalty method ends in another local minimum than IPOPT's (its second
# absorber at the 50 Hz / zeta 0.3 corner, not 30 Hz; see the study's comment), and which
# one moved with a28a559 (da62930: 0.483538 with absorber 2 at its lightest; now 0.483606
# at its heaviest). Its oracle is a local search from its design, below.
LOCAL_MINIMA = {("beam_robust", "penalty")}


def _case(key):
    marks = [pytest.mark.nastran] if key[0] == "beam_modes_absorbers" else []
    return pytest.param(*key, marks=marks, id=f"{key[0]}-{key[1]}")


def test_beam_robust_penalty_ends_at_a_local_minimum_above_ipopts():
    # a bounded Nelder-Mead on the study's own numpy objective, from the penalty's design,
    # gains no more than the penalty's convergence (1e-7 relative); IPOPT's optimum is the
    # better one, and is still the old engine's
    from scipy.optimize import minimize

    st = ao.load_study("beam_robust")
    prob = st.problem()
    prob.check()
    sol = st.solve("penalty")
    assert sol.success, sol.status
    x0 = np.clip(prob.scaled_from(sol.absorbers), 0.0, 1.0)

    def f(x):
        return prob.evaluate(prob.absorbers_at(np.clip(x, 0.0, 1.0)))

    assert f(x0) == pytest.approx(sol.objective, rel=1e-12)
    opts = {"xatol": 1e-10, "fatol": 1e-13, "maxfev": 4000}
    r = minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * x0.size, options=opts)
    assert r.fun >= sol.objective * (1 - 1e-7)
    optimum = OLD_ENGINE["beam_robust", "ipopt"][0]
    assert st.solve("ipopt").objective == pytest.approx(optimum, rel=1e-9)
    assert sol.objective > optimum * (1 + 1e-3)  # a local minimum, not IPOPT's


@pytest.mark.parametrize(
    ("study", "method"), [_case(k) for k in OLD_ENGINE if k not in LOCAL_MINIMA]
)
def test_every_shipped_study_keeps_its_optimum(study, method):
    st = ao.load_study(study)
    assert method in st.methods
    sol = st.solve(method)
    assert sol.success, sol.status
    got = [(a.mass, a.tuning_hz, a.damping_ratio) for a in sol.absorbers]
    objective, design = OLD_ENGINE[study, method]
    optimum, optimal_design = OLD_ENGINE[study, "ipopt"]
    if method == "ipopt" or not math.isclose(objective, optimum, rel_tol=1e-6):
        assert sol.objective == pytest.approx(objective, rel=1e-9)
        np.testing.assert_allclose(got, design, rtol=1e-6)
    else:
        assert sol.objective == pytest.approx(optimum, rel=PENALTY_RTOL)
        np.testing.assert_allclose(got, optimal_design, rtol=PENALTY_DESIGN_RTOL)


# ------------------------------------------------- one mode at one point = the 1-DOF engine
M_HOST, F_HOST, Z_HOST = 1.2, 20.0, 0.015  # kg, Hz, -
SPECS = (
    {"mass_ratio": (0.05, 0.1), "damping_ratio": (0.005, 0.3), "tuning_hz": (15.0, 25.0)},
    {"mass_ratio": 0.05, "damping_ratio": (0.005, 0.3), "tuning_hz": (30.0, 45.0)},
)
BAND = (12.0, 45.0)  # Hz


def one_mode_pair(kind: str):
    """The same design problem on a 1-DOF Host and on a ModalHost of one mode at one point
    (built by hand: shape 1/sqrt(m), no residual, reference mass m)."""
    w = TWO_PI * F_HOST
    host = ao.Host(M_HOST, w * w * M_HOST, 2 * Z_HOST * w * M_HOST)
    modal = ModalHost(
        frequencies_hz=np.array([F_HOST]),
        damping_ratios=np.array([Z_HOST]),
        shapes=np.array([[1 / math.sqrt(M_HOST)]]),
        points=("p",),
        residual=np.zeros((1, 1)),
        reference="p",
        reference_mass=M_HOST,
    )
    one, many = ao.DesignProblem(host), ao.DesignProblem(modal)
    assert type(many).__name__ == "ModalDesignProblem"
    for spec in SPECS:
        one.add_absorber(**spec)
        many.add_absorber("p", **spec)
    many.add_load_case({"p": 1.0}, [20.0, 40.0])
    many.set_outputs({"p": 1.0})
    if kind == "drive":
        one.minimize(ao.drive([20.0, 40.0]))
        many.minimize("drive")
    elif kind == "hinf":
        one.minimize(ao.hinf(BAND))
        many.minimize("hinf", [BAND])
    else:
        one.minimize(ao.h2(BAND))
        many.minimize("h2", [BAND])
    return one, many


@pytest.mark.parametrize("kind", ["drive", "hinf", "h2"])
def test_one_mode_at_one_point_is_the_one_dof_engine(kind):
    one, many = one_mode_pair(kind)
    a, b = one.solve("ipopt"), many.solve("ipopt")
    assert a.success and b.success, (a.status, b.status)
    assert b.objective == pytest.approx(a.objective, rel=1e-10)
    # each engine values the other's design as its own
    assert many.evaluate(a.absorbers) == pytest.approx(a.objective, rel=1e-10)
    assert one.evaluate(b.absorbers) == pytest.approx(b.objective, rel=1e-10)
    da = [(x.mass, x.stiffness, x.damping) for x in a.absorbers]
    db = [(x.mass, x.stiffness, x.damping) for x in b.absorbers]
    # the band h2 optimum is flat (a design error d moves it by d^2): its designs agree to
    # IPOPT's tolerance, the objectives to 1e-10; drive and hinf designs to 1e-10
    np.testing.assert_allclose(db, da, rtol=1e-7 if kind == "h2" else 1e-10)


# --------------------------------------------------------------- tail_boom_modal, brute force
# the study's absorber bounds (studies/tail_boom_modal.toml): mass ratio, damping, tuning Hz
BOUNDS = [(0.2, 0.25), (0.005, 0.5), (30.0, 50.0), (0.05, 0.1), (0.005, 0.5), (30.0, 50.0)]
MASS_LIMIT_KG = 0.8


def modal_response(host, absorbers, at, forces, f_hz, outputs):
    """Outputs (n_out,) and strokes (n_abs,) at one frequency, complex, m: the host's
    receptances ``Phi diag(1 / (w_r^2 - w^2 + 2 i z_r w_r w)) Phi^T + R`` at its points,
    each absorber a force ``D x_p`` on its point, ``D = w^2 m s / (s - w^2 m)``,
    ``s = k + i w c``."""
    w = TWO_PI * f_hz
    wr = TWO_PI * np.asarray(host.frequencies_hz)
    den = wr**2 - w**2 + 2j * np.asarray(host.damping_ratios) * wr * w
    H = (host.shapes / den) @ host.shapes.T + host.residual
    pts = list(host.points)
    F = np.zeros(len(pts), complex)
    for p, v in forces.items():
        F[pts.index(p)] += v
    P = [pts.index(p) for p in at]
    s = np.array([a.stiffness + 1j * w * a.damping for a in absorbers])
    m = np.array([a.mass for a in absorbers])
    D = w * w * m * s / (s - w * w * m)
    # x = H (F + E D x_P): solve for the attachment displacements x_P first
    A = np.eye(len(P)) - H[np.ix_(P, P)] * D[None, :]
    xP = np.linalg.solve(A, H[P] @ F)
    x = H @ F + H[:, P] @ (D * xP)
    strokes = -(w * w) * m * xP / (s - w * w * m)  # x_P - y of each absorber
    return x[[pts.index(o) for o in outputs]], strokes


def modal_drive(host, absorbers, at, cases, outputs: dict, rpm_factor=1.0) -> float:
    """``sum_cases sum_f w_f sum_o w_o |x_o| k_ref / max|F|``, k_ref = (2 pi f_1)^2 m_ref."""
    k_ref = (TWO_PI * float(host.frequencies_hz[0])) ** 2 * host.reference_mass
    total = 0.0
    for c in cases:
        scale = max(abs(v) for v in c.forces.values())
        for f, wf in zip(c.frequencies_hz, c.weights, strict=True):
            x, _ = modal_response(host, absorbers, at, c.forces, f * rpm_factor, list(outputs))
            total += wf * float(np.dot(list(outputs.values()), np.abs(x))) * k_ref / scale
    return total


def design_of(host, v) -> tuple:
    """Absorbers (kg, N/m, N s/m) of (mass ratio, damping ratio, tuning Hz) per absorber."""
    out = []
    for mu, zeta, f in np.reshape(v, (-1, 3)):
        m = mu * host.reference_mass
        w = TWO_PI * f
        out.append(ao.Absorber(m, w * w * m, 2 * zeta * w * m))
    return tuple(out)


@pytest.fixture(scope="module")
def tail_boom_modal():
    st = ao.load_study("tail_boom_modal")
    prob = st.problem()
    at, outputs, cases = list(prob.at), dict(prob.outputs), list(prob.load_cases)
    assert at == ["n24.uy", "n24.uz"] and outputs == {"n24.uy": 1.0, "n24.uz": 1.0}
    return st, prob.host, at, outputs, cases


def test_multistart_on_the_modal_host_is_the_global_optimum(tail_boom_modal):
    st, host, at, outputs, cases = tail_boom_modal
    prob = st.problem()
    best = prob.solve("multistart", starts_count=4, seed=0)
    assert best.success
    # the objective is the modal response's, and the mass limit holds
    assert best.objective == pytest.approx(
        modal_drive(host, best.absorbers, at, cases, outputs), rel=1e-9
    )
    assert sum(a.mass for a in best.absorbers) <= MASS_LIMIT_KG * (1 + 1e-8)
    # no better than the best of independent single starts from random points
    rng = np.random.default_rng(7)
    singles = []
    for _ in range(3):
        p = st.problem()
        sol = p.solve("ipopt", x0=rng.uniform(0.0, 1.0, len(p.variables)))
        if sol.success:
            singles.append(sol.objective)
    assert singles and best.objective <= min(singles) * (1 + 1e-9)

    # differential evolution over the box, under the mass limit, polished by SLSQP
    def J(v):
        return modal_drive(host, design_of(host, v), at, cases, outputs)

    mass = scipy.optimize.LinearConstraint(
        [[host.reference_mass, 0, 0, host.reference_mass, 0, 0]], -np.inf, MASS_LIMIT_KG
    )
    de = scipy.optimize.differential_evolution(
        J, BOUNDS, constraints=[mass], seed=3, tol=1e-6, maxiter=60, popsize=10, polish=False
    )
    lo, hi = np.array(BOUNDS).T
    scale = hi - lo  # SLSQP on the unit box: the variables differ by four decades
    polished = scipy.optimize.minimize(
        lambda u: J(lo + scale * u),
        (de.x - lo) / scale,
        method="SLSQP",
        bounds=[(0.0, 1.0)] * 6,
        options={"ftol": 1e-14, "maxiter": 500},
        constraints=[
            {"type": "ineq", "fun": lambda u: MASS_LIMIT_KG - mass.A[0] @ (lo + scale * u)}
        ],
    )
    assert polished.fun == pytest.approx(best.objective, rel=1e-6)
    assert best.objective <= polished.fun * (1 + 1e-9)


def perturbed_host(host, fh: float) -> ModalHost:
    """Every mode's frequency scaled by ``fh``, the residual flexibility by ``1/fh^2``."""
    return ModalHost(
        host.frequencies_hz * fh,
        host.damping_ratios,
        host.shapes,
        host.points,
        host.residual / fh**2,
        host.reference,
        host.reference_mass,
    )


def scenario_objectives(host, absorbers, at, cases, outputs, factors) -> np.ndarray:
    """The drive objective in each scenario (host frequency, rpm, tunings, dampings),
    perturbed here: absorber stiffness by tuning^2, damping by tuning x damping factor."""
    n = len(absorbers)
    out = []
    for fac in factors:
        mistuned = [
            ao.Absorber(a.mass, a.stiffness * ft**2, a.damping * ft * fz)
            for a, ft, fz in zip(absorbers, fac[2 : 2 + n], fac[2 + n :], strict=True)
        ]
        h = perturbed_host(host, fac[0])
        out.append(modal_drive(h, mistuned, at, cases, outputs, rpm_factor=fac[1]))
    return np.array(out)


def test_percentile_robust_design_on_the_modal_host(tail_boom_modal):
    from absorber_opt.design.tradeoffs import Tolerances, robust_design, scenarios

    st, host, at, outputs, cases = tail_boom_modal
    factors = scenarios(8, 2, Tolerances(rpm_tol=0.02), seed=1)
    p, k = 75.0, 6  # the 6th smallest of 8 scenarios: ceil(0.75 * 8)
    absorbers, value, ok, status = robust_design(st.problem(), factors, percentile=p)
    assert ok, status
    vals = scenario_objectives(host, absorbers, at, cases, outputs, factors)
    assert value == pytest.approx(np.sort(vals)[k - 1], rel=1e-9)
    assert sum(a.mass for a in absorbers) <= MASS_LIMIT_KG * (1 + 1e-8)
    # it beats the nominal optimum and a handful of random feasible designs on the percentile
    nominal = st.solve("ipopt").absorbers
    rivals = [nominal]
    rng = np.random.default_rng(5)
    while len(rivals) < 6:
        v = rng.uniform(*np.array(BOUNDS).T)
        if host.reference_mass * (v[0] + v[3]) <= MASS_LIMIT_KG:
            rivals.append(design_of(host, v))
    for r in rivals:
        other = np.sort(scenario_objectives(host, r, at, cases, outputs, factors))[k - 1]
        assert value <= other * (1 + 1e-9)


def test_mass_pareto_front_on_the_modal_host(tail_boom_modal):
    from absorber_opt.design.tradeoffs import modal_pareto_front

    st, host, at, outputs, cases = tail_boom_modal
    # kg, between the kinks where a mass-ratio bound turns active (0.70 and 0.816 kg)
    limits = [0.72, 0.76, 0.8]
    rows = modal_pareto_front("tail_boom_modal", limits, key="total_mass_kg")
    assert [r["limit"] for r in rows] == limits and all(r["success"] for r in rows)

    def separate(limit: float):
        prob = st.problem()  # built here and limited by the verb, not by the study override
        prob.subject_to(total_mass_kg=limit)
        sol = prob.solve("ipopt")
        assert sol.success
        return sol

    h = 0.004  # kg
    for r in rows:
        sol = separate(r["limit"])
        assert r["objective"] == pytest.approx(sol.objective, rel=1e-9)
        assert r["objective"] == pytest.approx(
            modal_drive(host, sol.absorbers, at, cases, outputs), rel=1e-9
        )
        strokes = [
            abs(modal_response(host, sol.absorbers, at, c.forces, f, list(outputs))[1]).max()
            for c in cases
            for f in c.frequencies_hz
        ]
        assert r["max_stroke_m"] == pytest.approx(max(strokes), rel=1e-6)
        assert r["total_mass_kg"] == pytest.approx(r["limit"], rel=1e-8)  # the limit is active
        fd = (separate(r["limit"] + h).objective - separate(r["limit"] - h).objective) / (2 * h)
        assert r["multiplier"] == pytest.approx(fd, rel=5e-4)
    objectives = [r["objective"] for r in rows]
    assert all(b <= a for a, b in zip(objectives, objectives[1:], strict=False))
