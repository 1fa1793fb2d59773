"""The modal hinf NLP's derivatives, assembled from mapped row blocks (issue 22).

``ModalDesignProblem._blocked_nlp`` hands IPOPT a Jacobian and a Lagrangian Hessian
assembled from small differentiated Functions. Oracles: central finite differences of
the constraints (Jacobian) and CasADi's own differentiation of the whole constraint graph
(both), at a perturbed lifted point, for the 60-point grid round and a tracked round
(interior peaks and band edges), with strokes, a mass budget, linked devices, an inerter
to another point and several weighted outputs. The tracked round's Hessian is the exact
one, the rows of the peaks' frequency derivatives included: the reduced one of the SX
build (``_hessian_without``, exact only at a solution) stalled 32 absorbers on the tail
boom's first tracked round for 150 iterations.
"""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from absorber_opt.design.modal_host import modal_host
from absorber_opt.design.modal_problem import DERIVATIVE_ROWS, ModalDesignProblem
from absorber_opt.structures import load_structure
from absorber_opt.structures.assemble import assemble


@pytest.fixture(scope="module")
def beam():
    return assemble(load_structure("test_beam"), "lumped", 10)


def _problem(beam, linked: bool, quantity: str) -> ModalDesignProblem:
    """Two absorbers on a 4-mode beam, two weighted outputs (or a stroke), hinf on a band,
    a stroke limit and a mass budget; ``linked``: a series inerter and a TMDI to ``w7``."""
    prob = ModalDesignProblem(modal_host(beam, ["w5", "w7", "w10"], n_modes=4))
    first = {"device": "series", "inertance_ratio": (0.01, 0.1)} if linked else {}
    prob.add_absorber("w10", (0.05, 0.1), (0.01, 0.2), (20.0, 40.0), **first)
    if linked:
        prob.add_absorber(
            "w5",
            (0.05, 0.1),
            (0.01, 0.2),
            (30.0, 60.0),
            inerter_to="w7",
            device="tmdi",
            inertance_ratio=(0.001, 0.02),
        )
    else:
        prob.add_absorber("w5", (0.05, 0.1), (0.01, 0.2), (30.0, 60.0))
    prob.add_load_case({"w10": 1.0, "w7": 0.3j}, [20.0, 45.0])
    if quantity == "stroke":
        prob.set_outputs({0: 1.0, 1: 0.5}, "stroke")
    else:
        prob.set_outputs({"w7": 1.0, "w10": 0.5}, quantity)
    prob.minimize("hinf", [(10.0, 80.0)])
    return prob.subject_to(stroke_m=0.01, total_mass_kg=1.0)


def _nlp(prob: ModalDesignProblem, tracked: bool) -> dict:
    """The grid round's NLP at the start, or a round tracking every peak of its table."""
    state, (s0, _), _ = prob.ipopt_start()
    if not tracked:
        return prob._lifted_nlp(state["points"], s0)
    table = [p for p in prob.peak_table(prob.absorbers_at(s0)) if p[3] < p[4]]
    assert len(table) > 1
    edge = (80.0, 1.0, len(prob.outputs) - 1, 80.0, 80.0)  # a band edge between them
    return prob._lifted_nlp(prob._tracking_grid(), s0, None, [table[0], edge, *table[1:]])


@pytest.mark.parametrize(
    ("linked", "quantity", "tracked"),
    [
        (False, "displacement", False),
        (True, "velocity", False),
        (False, "displacement", True),
        (True, "acceleration", True),
        (True, "stroke", True),
    ],
)
def test_block_derivatives_match_the_whole_graph(beam, linked, quantity, tracked):
    prob = _problem(beam, linked, quantity)
    nlp = _nlp(prob, tracked)
    X, G = nlp["nlp"]["x"], nlp["nlp"]["g"]
    rng = np.random.default_rng(3)
    x = nlp["x0"] * (1 + 1e-3 * rng.standard_normal(X.numel())) + 1e-4 * rng.standard_normal(
        X.numel()
    )
    lam = rng.standard_normal(G.numel())
    gfun = cs.Function("g", [X], [G])
    g, jac = nlp["derivatives"]["jac_g"](x, [])
    np.testing.assert_allclose(np.array(g).ravel(), np.array(gfun(x)).ravel(), rtol=0, atol=0)
    jac = np.array(cs.densify(jac))
    ref = np.array(cs.densify(cs.Function("j", [X], [cs.jacobian(G, X)])(x)))
    np.testing.assert_allclose(jac, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    fd = np.empty_like(jac)
    for i in range(x.size):  # central differences, a relative step
        h = 1e-6 * max(abs(x[i]), 1e-3)
        e = np.zeros(x.size)
        e[i] = h
        fd[:, i] = np.array(gfun(x + e) - gfun(x - e)).ravel() / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    derivative = np.array([n[0] in DERIVATIVE_ROWS for n in nlp["names"]])
    assert tracked == derivative.any()
    ls = cs.MX.sym("lam", G.numel())
    whole = cs.Function("h", [X, ls], [cs.triu(cs.hessian(cs.dot(ls, G), X)[0])])
    ref = np.array(cs.densify(whole(x, lam)))
    hess = np.array(cs.densify(nlp["derivatives"]["hess_lag"](x, [], 1.0, lam)))
    np.testing.assert_allclose(hess, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
    if tracked:  # the derivative rows' own second derivatives count, away from a solution
        part = np.array(cs.densify(whole(x, np.where(derivative, lam, 0.0))))
        assert np.abs(part).max() > 1e-3 * np.abs(ref).max()
