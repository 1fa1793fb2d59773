"""The tracked hinf NLP's derivatives, assembled from mapped row blocks (issue 21).

The Jacobian is checked against central finite differences of the constraints, the
Lagrangian's Hessian against CasADi's own differentiation of the whole constraint graph
(what the NLP used before the blocks), at a perturbed, lifted design with every slot in use.
"""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from absorber_opt.absorber import Host
from absorber_opt.bench.nabs import problem
from absorber_opt.design.objectives import hinf
from absorber_opt.design.problem import DesignProblem, total_mass_ratio
from absorber_opt.design.solvers.peak_tracking import MIN_CHAINED, TrackedNLP, slot_counts


def _two_bands(n: int) -> DesignProblem:
    """``n`` absorbers, the peak over two bands, a mass budget."""
    p = DesignProblem(Host.from_frequency(1.0, 1.0, 0.02))
    for i in range(n):
        lo = 0.8 + 0.4 * i / n
        p.add_absorber(
            mass_ratio=(0.002, 0.05), damping_ratio=(0.01, 0.3), tuning_hz=(lo, lo + 0.4 / n)
        )
    p.minimize(hinf([(0.5, 0.95), (1.05, 1.5)]))
    p.subject_to(total_mass_ratio <= 0.05)
    return p


def _point(nlp: TrackedNLP, p: DesignProblem, seed: int) -> np.ndarray:
    """A lifted point of the NLP near a design, perturbed so no row is at rest."""
    rng = np.random.default_rng(seed)
    s = rng.uniform(0.2, 0.8, nlp.nvar)
    u = np.sort(rng.uniform(0.05, 0.95, nlp.ns))
    x = np.concatenate([s, [20.0], u, nlp.auxiliary(s, u)])
    return x * (1 + 1e-3 * rng.standard_normal(x.size))


def _some_fixed(n: int) -> DesignProblem:
    """`_two_bands` with every third absorber's mass ratio and every fourth's damping ratio
    fixed (numbers in the rows, not variables)."""
    p = DesignProblem(Host.from_frequency(1.0, 1.0, 0.02))
    for i in range(n):
        lo = 0.8 + 0.4 * i / n
        p.add_absorber(
            mass_ratio=0.003 if i % 3 == 0 else (0.002, 0.05),
            damping_ratio=0.05 if i % 4 == 0 else (0.01, 0.3),
            tuning_hz=(lo, lo + 0.4 / n),
        )
    p.minimize(hinf([(0.5, 0.95), (1.05, 1.5)]))
    p.subject_to(total_mass_ratio <= 0.05)
    return p


@pytest.mark.parametrize(
    "make",
    [
        lambda: problem(2, "hinf"),
        lambda: problem(3, "hinf"),
        lambda: _two_bands(3),
        # from MIN_CHAINED absorbers on, the slots' Hessian by the chain rule through P
        lambda: problem(MIN_CHAINED, "hinf"),
        lambda: _some_fixed(MIN_CHAINED),
    ],
)
def test_block_derivatives_match_the_whole_graph(make):
    p = make()
    nlp = TrackedNLP(p, slot_counts(p), lift_fixed=len(p.specs) >= 3)
    x = _point(nlp, p, 1)
    lam = np.random.default_rng(2).standard_normal(len(nlp.lbg))
    gfun = nlp.solver.get_function("nlp_g")
    g, jac = nlp.solver.get_function("nlp_jac_g")(x, [])
    np.testing.assert_allclose(np.array(g).ravel(), np.array(gfun(x, [])).ravel(), rtol=0, atol=0)
    jac = np.array(cs.densify(jac))
    fd = np.empty_like(jac)
    for i in range(x.size):  # central differences, a relative step
        h = 1e-6 * max(abs(x[i]), 1e-3)
        e = np.zeros(x.size)
        e[i] = h
        fd[:, i] = np.array(gfun(x + e, []) - gfun(x - e, [])).ravel() / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    xs, ls = cs.MX.sym("x", x.size), cs.MX.sym("lam", lam.size)
    whole = cs.triu(cs.hessian(cs.dot(ls, gfun(xs, cs.DM(0, 1))), xs)[0])
    ref = np.array(cs.densify(cs.Function("ref", [xs, ls], [whole])(x, lam)))
    hess = np.array(cs.densify(nlp.solver.get_function("nlp_hess_l")(x, [], 1.0, lam)))
    np.testing.assert_allclose(hess, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
