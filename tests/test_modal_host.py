"""The modal host against independent direct solves of the full model with absorbers attached.

Oracle: the full M, C, K of the structure, each absorber added as its own dof (mass on a
spring and damper to its attachment dof), solved at each frequency with numpy: written here,
independent of the elimination of the absorbers that :mod:`absorber_opt.design.modal_host`
uses, and of its modal truncation.
"""

import numpy as np
import pytest

from absorber_opt.design.absorber import Absorber
from absorber_opt.design.modal_host import coupled_response, modal_host
from absorber_opt.design.reduction import reduce_to_host
from absorber_opt.design.response import receptance as host_receptance
from absorber_opt.structures import load_structure
from absorber_opt.structures.assemble import assemble


def direct(mck, f_hz, absorbers, at, load, outputs):
    """Outputs and strokes by a direct solve of the structure plus absorber dofs."""
    n, p = mck.n, len(absorbers)
    M = np.zeros((n + p, n + p))
    C, K = np.zeros_like(M), np.zeros_like(M)
    M[:n, :n], C[:n, :n], K[:n, :n] = mck.M, mck.C, mck.K
    for j, (a, dof) in enumerate(zip(absorbers, at, strict=True)):
        i, q = n + j, mck.index(dof)
        M[i, i] = a.mass
        for mat, v in ((K, a.stiffness), (C, a.damping)):
            mat[i, i] += v
            mat[q, q] += v
            mat[i, q] -= v
            mat[q, i] -= v
    F = np.zeros(n + p, complex)
    for dof, amp in load.items():
        F[mck.index(dof)] += amp
    out = np.empty((len(outputs), len(f_hz)), complex)
    stroke = np.empty((p, len(f_hz)), complex)
    for k, f in enumerate(f_hz):
        w = 2 * np.pi * f
        x = np.linalg.solve(K - w * w * M + 1j * w * C, F)
        out[:, k] = [x[mck.index(o)] for o in outputs]
        stroke[:, k] = [x[n + j] - x[mck.index(d)] for j, d in enumerate(at)]
    return out, stroke


@pytest.fixture(scope="module")
def beam():
    return assemble(load_structure("test_beam"), "lumped", 20)


ABS = [Absorber(0.2, 3500.0, 0.3), Absorber(0.15, 17000.0, 0.6), Absorber(0.05, 9000.0, 0.2)]
AT = ["w20", "w12", "w20"]  # two share the tip
LOAD = {"w20": 1.0, "w7": 0.4 - 0.3j}
OUT = ["w20", "w15", "w3"]
F_HZ = np.array([5.0, 10.0, 20.0, 40.0, 50.0, 90.0, 160.0])


def test_all_modes_equal_the_direct_solve(beam):
    host = modal_host(beam, ["w20", "w12", "w7", "w15", "w3"], n_modes=beam.n)
    got, got_s = coupled_response(host, F_HZ, ABS, AT, LOAD, OUT)
    ref, ref_s = direct(beam, F_HZ, ABS, AT, LOAD, OUT)
    # error relative to each output's largest response over the band: near an
    # anti-resonance the pointwise relative error only measures cancellation. Both solves
    # carry a rounding error of order cond(K) eps (cond ~ 1.1e6 here: ~2.5e-10), which
    # differs between LAPACK builds (3e-11 with numpy 2.4's, 1.2e-10 with numpy 1.26's)
    bound = 10 * np.linalg.cond(beam.K) * np.finfo(float).eps
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    assert np.max(np.abs(got - ref) / scale) < bound
    # a stroke is a difference of two motions: its error is the motions' rounding, so
    # the bound grows by how much larger the motions are than the stroke
    scale_s = np.max(np.abs(ref_s), axis=1, keepdims=True)
    gain = max(1.0, float(np.max(np.abs(ref)) / np.min(scale_s)))
    assert np.max(np.abs(got_s - ref_s) / scale_s) < bound * gain


def test_residual_flexibility_keeps_a_truncated_host_within_1e3(beam):
    pts = ["w20", "w12", "w7", "w15", "w3"]
    f = np.array([10.0, 20.0, 40.0, 50.0])  # below the 3rd mode (~ 400 Hz)
    ref, _ = direct(beam, f, ABS, AT, LOAD, OUT)
    with_r, _ = coupled_response(modal_host(beam, pts, n_modes=3), f, ABS, AT, LOAD, OUT)
    without, _ = coupled_response(
        modal_host(beam, pts, n_modes=3, residual=False), f, ABS, AT, LOAD, OUT
    )
    err_with = np.max(np.abs(with_r - ref) / np.abs(ref))
    err_without = np.max(np.abs(without - ref) / np.abs(ref))
    assert err_with < 1e-3
    assert err_without > 10 * err_with  # the residual term is what makes it right


def test_one_mode_at_the_reference_is_the_modal_1dof_host(beam):
    host = modal_host(beam, ["w20"], n_modes=1, residual=False)
    absorbers = ABS[:2]
    got, _ = coupled_response(host, F_HZ, absorbers, ["w20", "w20"], {"w20": 1.0}, ["w20"])
    h1 = reduce_to_host(beam, "w20", method="modal")
    ref = host_receptance(F_HZ, h1, absorbers)
    assert np.max(np.abs(got[0] - ref) / np.abs(ref)) < 1e-12
    assert host.reference_mass == pytest.approx(h1.mass, rel=1e-12)
    assert host.reference_stiffness == pytest.approx(h1.stiffness, rel=1e-12)


def test_casadi_and_numpy_are_one_formula(beam):
    import casadi as cs

    from absorber_opt.design.modal_host import coupled_parts

    host = modal_host(beam, ["w20", "w12", "w7"], n_modes=4)
    P, L = ["w20", "w12"], ["w7"]
    x = cs.SX.sym("x", 3 * 2)
    ma, ca, ka = x[0:2], x[2:4], x[4:6]
    fk = 33.0
    H = {
        "PL": host.receptance(fk, P, L)[:, 0, 0],
        "PP": host.receptance(fk, P, P)[:, :, 0],
        "OL": host.receptance(fk, ["w20"], L)[:, 0, 0],
        "OP": host.receptance(fk, ["w20"], P)[:, :, 0],
    }
    o_r, o_i, *_ = coupled_parts(H, 2 * np.pi * fk, [0, 1], ma, ca, ka)
    fn = cs.Function("f", [x], [cs.vertcat(o_r[0], o_i[0])])
    vals = [0.2, 0.15, 0.3, 0.6, 3500.0, 17000.0]
    sym = np.array(fn(vals)).ravel()
    num, _ = coupled_response(
        host,
        [fk],
        [Absorber(0.2, 3500.0, 0.3), Absorber(0.15, 17000.0, 0.6)],
        P,
        {"w7": 1},
        ["w20"],
    )
    assert sym[0] + 1j * sym[1] == pytest.approx(num[0, 0], rel=1e-12)
