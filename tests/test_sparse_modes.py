"""Sparse FE models and shift-invert Lanczos modes (issue 15, large inputs).

Oracles: the dense LAPACK eigen-solution of the same matrices (the solver the toolkit
used before), Euler-Bernoulli closed forms for a long cantilever, rigid-body modes that
must be zero, and mesh convergence of the tail boom.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse

from absorber_opt.analysis import lti
from absorber_opt.design.absorber import Absorber
from absorber_opt.design.reduction import reduce_to_host
from absorber_opt.errors import InputError
from absorber_opt.model import DENSE_MAX_DOFS, MCK, SPARSE_FROM_DOFS
from absorber_opt.structures import fem, frame3d, load_structure, modal
from absorber_opt.structures.beam import Beam
from absorber_opt.structures.tail_boom import hub_host_mass, tail_boom_mck, undamped_mck

EPS = np.finfo(float).eps
MODEL = Path(__file__).resolve().parents[1] / "models" / "tail_boom.toml"


@pytest.fixture(scope="module")
def tb():
    return load_structure(MODEL)


def mac(a, b):
    """Modal assurance criterion of matching columns."""
    return np.einsum("ij,ij->j", a, b) ** 2 / (
        np.einsum("ij,ij->j", a, a) * np.einsum("ij,ij->j", b, b)
    )


def test_sparse_modes_of_the_tail_boom_equal_the_dense_ones_at_24_elements(tb):
    dense = undamped_mck(tb, 24, sparse=False)
    sparse = undamped_mck(tb, 24, sparse=True)
    assert not dense.is_sparse and sparse.is_sparse
    np.testing.assert_array_equal(sparse.K.toarray(), dense.K)  # the same assembly
    fd, vd = modal.modes(dense, 30, method="dense")
    fs, vs = modal.modes(sparse, 30)  # auto: Lanczos for a sparse model
    # the 30 modes are distinct, so shapes compare one by one
    assert np.min(np.diff(fd) / fd[1:]) > 1e-3
    np.testing.assert_allclose(fs, fd, rtol=1e-9)
    assert np.all(mac(vs, vd) > 1 - 1e-9)
    # the same sign convention (hub positive), so the shapes agree entry by entry
    assert np.max(np.abs(vs - vd)) < 1e-9 * np.max(np.abs(vd))
    np.testing.assert_allclose(vs.T @ (sparse.M @ vs), np.eye(30), atol=1e-12)


def test_sparse_solver_condenses_massless_rotations_like_the_dense_one():
    # lumped-mass FE beam: every rotation is massless (the condensed path of both solvers)
    beam = Beam(1.0, 70e9, 2e-10, 2700.0, 1e-4, 50.0, 0.1)
    mck = fem.beam_mck(beam, 10)
    assert modal._massless(mck.M).sum() == 11
    fd, vd = modal.modes(mck, 8, method="dense")
    fs, vs = modal.modes(mck, 8, method="sparse")
    np.testing.assert_allclose(fs, fd, rtol=1e-9)
    assert np.max(np.abs(vs - vd)) < 1e-9 * np.max(np.abs(vd))


def test_sparse_solver_finds_rigid_body_modes_of_a_free_frame():
    sec = frame3d.Section(70e9, 27e9, 1e-4, 1e-9, 2e-9, 5e-10, 2700.0)
    x = np.linspace(0.0, 2.0, 41)
    nodes = np.c_[x, 0 * x, 0 * x]
    els = [frame3d.Element(i, i + 1, sec) for i in range(40)]
    mck = frame3d.frame_mck(nodes, els, sparse=True)  # nothing clamped: K is singular
    fs, _ = modal.modes(mck, 10)
    fd, _ = modal.modes(mck.dense(), 10)
    assert np.all(np.abs(fs[:6]) < 1e-4 * fs[6])  # six rigid-body modes, 0 Hz
    # dense LAPACK is accurate to eps lambda_max / lambda only (the bound, not a fit)
    lam = scipy.linalg.eigh(mck.K.toarray(), mck.M.toarray(), eigvals_only=True)
    np.testing.assert_allclose(fs[6:], fd[6:], rtol=EPS * lam[-1] / lam[6])


def test_long_sparse_cantilever_meets_euler_bernoulli():
    # 2000 elements (12000 dofs, sparse by default): closed form cos(bL) cosh(bL) = -1.
    # Discretisation error ~ (h/L)^4 = 1e-13; what remains is round-off: the stiffness of
    # such a fine mesh has a condition number ~ (L/h)^4 = 1.6e13 (1e-4 below is 30 times
    # under the resulting 3.5e-3 bound; the dense solver is already 2e-3 off at 500
    # elements).
    E, G, rho, L, b, h = 210e9, 81e9, 7800.0, 1.0, 0.020, 0.012
    A, iz, iy = b * h, h * b**3 / 12, b * h**3 / 12
    sec = frame3d.Section(E, G, A, iy, iz, 0.5 * iy, rho)
    n = 2000
    x = np.linspace(0.0, L, n + 1)
    els = [frame3d.Element(i, i + 1, sec) for i in range(n)]
    mck = frame3d.frame_mck(np.c_[x, 0 * x, 0 * x], els, clamped=[0])
    assert mck.is_sparse and mck.n == 6 * n
    f, phi = frame3d.natural_modes(mck, 8)
    uy = np.array([d.endswith(".uy") for d in mck.dofs])
    lateral = [fr for fr, p in zip(f, phi.T, strict=True) if np.sum((p * (mck.M @ p))[uy]) > 0.5]
    exact = [
        bl**2 / (2 * math.pi * L**2) * math.sqrt(E * iz / (rho * A))
        for bl in (1.8751040687, 4.6940911330, 7.8547574382)
    ]
    np.testing.assert_allclose(lateral[:3], exact, rtol=1e-4)


def test_models_turn_sparse_from_the_stated_size(tb):
    sizes = {n: undamped_mck(tb, n) for n in (160, 170)}
    assert sizes[160].n < SPARSE_FROM_DOFS <= sizes[170].n
    assert not sizes[160].is_sparse and sizes[170].is_sparse


def test_every_consumer_of_a_sparse_tail_boom_agrees_with_the_dense_one(tb):
    sparse = tail_boom_mck(tb, 40, sparse=True)
    dense = tail_boom_mck(tb, 40, sparse=False)
    assert sparse.is_sparse and not dense.is_sparse
    # the dense eigen-solution is accurate to eps lambda_max / lambda_1, the direct solves
    # to round-off
    lam = scipy.linalg.eigh(dense.K, dense.M, eigvals_only=True)
    rtol = EPS * lam[-1] / lam[0]
    np.testing.assert_allclose(sparse.rayleigh, dense.rayleigh, rtol=rtol)
    for method in ("static", "modal"):
        hs, hd = reduce_to_host(sparse, method=method), reduce_to_host(dense, method=method)
        np.testing.assert_allclose(
            [hs.mass, hs.stiffness, hs.damping], [hd.mass, hd.stiffness, hd.damping], rtol=rtol
        )
    a, b = hub_host_mass(sparse), hub_host_mass(dense)
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=rtol)
    f = [20.0, 58.0, 300.0]
    np.testing.assert_allclose(
        modal.modal_damping_ratios(sparse, 4), modal.modal_damping_ratios(dense, 4), rtol=rtol
    )
    absorber = [Absorber(0.5, 6.0e4, 5.0)]
    hub = sparse.attachment_dof
    np.testing.assert_allclose(
        lti.receptance(lti.attach(sparse, absorber, hub), f, hub, [hub]),
        lti.receptance(lti.attach(dense, absorber, hub), f, hub, [hub]),
        rtol=1e-9,
    )


def test_dense_only_analyses_refuse_huge_sparse_models_in_one_line():
    n = DENSE_MAX_DOFS + 1
    eye = scipy.sparse.identity(n, format="csr")
    mck = MCK(eye, 0 * eye, eye, tuple(f"d{i}" for i in range(n)), attachment_dof="d0")
    with pytest.raises(InputError, match=f"{n} dofs.*at most {DENSE_MAX_DOFS}"):
        lti.attach(mck, [Absorber(1.0, 1.0, 0.0)], "d0")
    with pytest.raises(ValueError, match="all modes"):
        modal.modes(mck)


@pytest.mark.slow
def test_tail_boom_first_30_modes_converge_from_2500_to_5000_elements(tb):
    f = {n: modal.modes(undamped_mck(tb, n), 30)[0] for n in (2500, 5000)}
    assert undamped_mck(tb, 5000).n > 30_000
    np.testing.assert_array_less(np.abs(f[5000] / f[2500] - 1), 1e-3)
