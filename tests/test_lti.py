"""State space and fast FRFs of structures with absorbers, against independent oracles.

Oracles: a direct ``np.linalg.solve`` of (K - w^2 M + i w C) x = f per frequency (written
here, not the library's), python-control's own frequency evaluation, reciprocity,
passivity and the undamped absorber's exact anti-resonance.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from absorber_opt.analysis import lti
from absorber_opt.design.absorber import Absorber
from absorber_opt.model import MCK
from absorber_opt.structures import load_structure
from absorber_opt.structures.assemble import assemble

# The thesis's printed design (§4.2.4.1), own copy: kg, N/m, N s/m.
THESIS_ABSORBERS = (Absorber(0.2248, 3549.9, 0.2825), Absorber(0.2804, 17703.0, 0.7048))
FREQS_HZ = np.linspace(0.5, 100.0, 157)


def direct(mck: MCK, f_hz, j: int, outs) -> np.ndarray:
    """Independent oracle: one dense solve per frequency."""
    H = []
    e = np.zeros(mck.n)
    e[j] = 1.0
    for f in f_hz:
        w = 2 * np.pi * f
        x = np.linalg.solve(mck.K - w * w * mck.M + 1j * w * mck.C, e)
        H.append(x[list(outs)])
    return np.array(H).T


def rel(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


@pytest.fixture(scope="module")
def beam_mck():
    return assemble(load_structure(), "lumped", 10)


@pytest.fixture(scope="module")
def beam_with_absorbers(beam_mck):
    return lti.attach(beam_mck, THESIS_ABSORBERS, beam_mck.attachment_dof)


def test_attach_augments_matrices(beam_mck):
    tip = beam_mck.index(beam_mck.attachment_dof)
    a = Absorber(0.3, 5000.0, 0.4)
    m = lti.attach(beam_mck, [a], tip)
    assert m.n == beam_mck.n + 1 and m.dofs[-1] == "absorber1"
    assert m.rayleigh is None and m.attachment_dof == beam_mck.attachment_dof
    assert m.M[-1, -1] == 0.3 and m.K[-1, -1] == 5000.0 and m.C[-1, -1] == 0.4
    assert m.K[tip, -1] == -5000.0 and m.C[-1, tip] == -0.4
    assert m.K[tip, tip] == pytest.approx(beam_mck.K[tip, tip] + 5000.0)
    # total mass grows by the absorber's, the rest of the structure is unchanged
    assert m.M.sum() == pytest.approx(beam_mck.M.sum() + 0.3)
    np.testing.assert_array_equal(m.K[:tip, :tip], beam_mck.K[:tip, :tip])
    m2 = lti.attach(m, [a], 0)
    assert m2.dofs[-1] == "absorber2" and m2.meta["absorbers_at"]["absorber2"] == "w1"


@pytest.mark.parametrize("with_absorbers", [False, True])
def test_receptance_equals_direct_solve(beam_mck, beam_with_absorbers, with_absorbers):
    mck = beam_with_absorbers if with_absorbers else beam_mck
    tip = mck.index(mck.attachment_dof)
    outs = [tip, 0, 4] + ([mck.n - 1] if with_absorbers else [])
    H, method = lti.receptance_method(mck, FREQS_HZ, tip, outs)
    assert method == ("coupled" if with_absorbers else "modal")
    assert rel(H, direct(mck, FREQS_HZ, tip, outs)) < 1e-9


def test_fem_and_general_paths_equal_direct_solve():
    beam = load_structure()
    fem = assemble(beam, "fem", 8)  # massless rotations: the direct path
    tip = fem.attachment_dof
    m = lti.attach(fem, THESIS_ABSORBERS, tip)
    H, method = lti.receptance_method(m, FREQS_HZ, tip, [tip, "absorber2"])
    assert method == "direct"
    i = m.index(tip)
    assert rel(H, direct(m, FREQS_HZ, i, [i, m.n - 1])) < 1e-9
    # a force ON an absorber mass is not the coupled path's case: state-space modal form
    lumped = lti.attach(assemble(beam), THESIS_ABSORBERS, "w10")
    H2, method2 = lti.receptance_method(lumped, FREQS_HZ, "absorber1", ["w10", "w3"])
    assert method2 == "state-space"
    assert rel(H2, direct(lumped, FREQS_HZ, 10, [9, 2])) < 1e-9


@pytest.mark.parametrize("with_absorbers", [False, True])
def test_reciprocity(beam_mck, beam_with_absorbers, with_absorbers):
    mck = beam_with_absorbers if with_absorbers else beam_mck
    dofs = [0, 3, 9] + ([10, 11] if with_absorbers else [])
    H = np.array([lti.receptance(mck, FREQS_HZ, j, dofs) for j in dofs])  # H[j, i] = x_i/F_j
    for a in range(len(dofs)):
        for b in range(a + 1, len(dofs)):
            assert rel(H[a, b], H[b, a]) < 1e-9


def test_state_space_matches_python_control(beam_mck, beam_with_absorbers):
    w = 2 * np.pi * FREQS_HZ
    for mck in (beam_mck, beam_with_absorbers):
        tip = mck.attachment_dof
        outs = [tip, "w5"]
        H = lti.receptance(mck, FREQS_HZ, tip, outs)
        for quantity, factor in (
            ("displacement", 1.0),
            ("velocity", 1j * w),
            ("acceleration", -w * w),
        ):
            # balanced: python-control's Hessenberg evaluation needs equilibrated A (see docs)
            sys = lti.state_space(mck, [tip], outs, quantity, balance=True)
            Hp = np.asarray(control.frequency_response(sys, w).complex)[:, 0, :]
            # acceleration = C x + D u sums terms much larger than the result at low
            # frequency; round-off is relative to sum_k |C_ok x_k| + |D_o|, x = [q, q'] per N
            q = lti.receptance(mck, FREQS_HZ, tip, list(range(mck.n)))
            x = np.abs(np.vstack([q, 1j * w * q]))
            scale = np.abs(Hp)
            if quantity == "acceleration":
                raw = lti.state_space(mck, [tip], outs, quantity)
                scale = np.abs(np.asarray(raw.C)) @ x + np.abs(np.asarray(raw.D))
            assert np.max(np.abs(H * factor - Hp) / scale) < 1e-8, quantity
        # the literal form x = [q, q'] has the same poles and DC gain
        sys = lti.state_space(mck, [tip], [tip])
        assert sys.nstates == 2 * mck.n
        dc = np.linalg.solve(mck.K, np.eye(mck.n)[:, mck.index(tip)])[mck.index(tip)]
        assert float(np.real(sys.dcgain())) == pytest.approx(dc, rel=1e-9)


def test_state_space_refuses_massless_dofs():
    fem = assemble(load_structure(), "fem", 4)
    with pytest.raises(ValueError, match="singular"):
        lti.state_space(fem, [fem.attachment_dof], [fem.attachment_dof])


def test_undamped_absorber_gives_exact_antiresonance(beam_mck):
    f0 = 27.3
    host = beam_mck.undamped()
    a = Absorber.from_ratios(0.5, 0.1, f0, 0.0)
    m = lti.attach(host, [a], host.attachment_dof)
    f = np.array([f0 * 0.99, f0, f0 * 1.01])
    H = lti.receptance(m, f, "w10", ["w10", "w4"])
    assert np.all(np.abs(H[:, 1]) <= 1e-12 * np.abs(H[:, [0, 2]]).min(axis=1))
    # the absorber mass then carries the force: x_a = -F / k (spring force balances F)
    xa = lti.receptance(m, [f0], "w10", ["absorber1"])[0, 0]
    assert xa == pytest.approx(-1.0 / a.stiffness, rel=1e-9)


def test_modal_coordinates_with_point_vectors(beam_mck):
    modal = lti.modal_coordinates(beam_mck)
    u = modal.meta["shapes"][beam_mck.index("w10")]
    assert (
        np.allclose(modal.M, np.eye(10))
        and np.count_nonzero(modal.K - np.diag(np.diag(modal.K))) == 0
    )
    m = lti.attach(modal, THESIS_ABSORBERS, u)
    uu = np.concatenate([u, [0.0, 0.0]])
    H, method = lti.receptance_method(m, FREQS_HZ, uu, [uu])
    assert method == "coupled"
    phys = lti.attach(beam_mck, THESIS_ABSORBERS, "w10")
    assert rel(H[0], direct(phys, FREQS_HZ, 9, [9])[0]) < 1e-9


def test_frequency_response_object(beam_mck, tmp_path):
    r = lti.frequency_response(beam_mck, FREQS_HZ, "w10", ["w10"], quantity="velocity")
    w = 2 * np.pi * FREQS_HZ
    assert np.allclose(
        r.response[0], 1j * w * lti.receptance(beam_mck, FREQS_HZ, "w10", ["w10"])[0]
    )
    assert r.magnitude.shape == (1, FREQS_HZ.size) and np.all(np.abs(r.phase_deg) <= 180)
    import json

    d = json.loads(r.to_json())
    assert d["units"] == "m/(N s)" and len(d["response"][0]) == FREQS_HZ.size
    import matplotlib

    matplotlib.use("Agg")
    ax = r.plot()
    assert "Hz" in ax.get_xlabel() and "m/(N s)" in ax.get_ylabel()
    with pytest.raises(ValueError):
        lti.frequency_response(beam_mck, FREQS_HZ, "w10", ["w10"], quantity="jerk")


def _spd(rng, n, scale):
    A = rng.standard_normal((n, n))
    return scale * (A @ A.T + n * np.eye(n))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 7),
    kind=st.sampled_from(["rayleigh", "general", "absorber"]),
)
def test_passivity_random_models(seed, n, kind):
    """Re(i w H_jj) >= 0: a passive structure can only absorb power at its driving point."""
    rng = np.random.default_rng(seed)
    M = _spd(rng, n, 1.0)
    K = _spd(rng, n, 1e3)
    if kind == "rayleigh":
        C = rng.uniform(0, 1) * M + rng.uniform(0, 1e-3) * K
        mck = MCK(M, C, K, tuple(f"d{i}" for i in range(n)))
    else:
        B = rng.standard_normal((n, rng.integers(1, n + 1)))
        C = B @ B.T  # PSD, not proportional
        mck = MCK(M, C, K, tuple(f"d{i}" for i in range(n)))
        if kind == "absorber":
            mck = lti.attach(
                MCK(M, 0.1 * M + 1e-4 * K, K, mck.dofs),
                [Absorber(rng.uniform(0.1, 1), rng.uniform(10, 1e4), rng.uniform(0, 5))],
                int(rng.integers(n)),
            )
    f = np.geomspace(0.01, 200.0, 80)
    w = 2 * np.pi * f
    for j in range(mck.n):
        H = lti.receptance(mck, f, j, [j])[0]
        mobility = 1j * w * H
        assert np.all(mobility.real >= -1e-10 * np.abs(mobility))
        assert rel(H, direct(mck, f, j, [j])[0]) < 1e-7


@pytest.mark.slow
def test_beam_verification_study(tmp_path):
    """The study runs, writes its figures and tables, and its table obeys physics: a lightly
    damped absorber at its tuning pins the tip to |X/F| ~ 2 zeta_a / k_a, host-independent."""
    from thesis_case.beam_verification import run

    result = run(tmp_path)
    for fig in result.figures:
        assert (tmp_path / fig.file).read_bytes()[:4] == b"\x89PNG"
    for t in result.tables:
        assert (tmp_path / f"{t.name}.csv").is_file() and (tmp_path / f"{t.name}.md").is_file()
    table = next(t for t in result.tables if t.name == "beam_verification_reduction")
    row = next(r for r in table.rows if r[0].startswith("thesis") and r[1] == "1/rev")
    a = THESIS_ABSORBERS[0]
    assert row[4] == pytest.approx(2 * a.damping_ratio / a.stiffness, rel=0.05)
    assert all(r[5] < 0.1 for r in table.rows)  # > 20 dB at 1/rev and 2/rev
