"""Review of session 6 (base excitation of imported modes), against oracles written here.

- A random 12-dof FE model (uy, uz, rx at four nodes) and its own complete modes as an
  imported ``ModalModel`` with ``Gamma = Phi^T M r`` computed here: ``modes_host`` with
  ``base`` equals ``modal_host`` on the same retained modes (residual or not), and the
  imported base response of the full-model check equals the FE direct solve (absorbers as
  dofs) even when the imported model names no attachment dof (it crashed: internal error).
- A 2-dof FE model whose first mode does not move the reference: the default reference
  mass (what mass ratios refer to) is the reference dof's own mass, ``1/phi^2`` of the
  mode that moves it, as the host line says (it was ``1/0``, or 1e26 kg on the tail boom).
- pn_mwe's MEFFMASS factors against a lumped-mass rod written here from the deck's E, rho,
  radius and 5 kg CONM2, and against the OP2's RBMASSS.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from absorber_opt.absorber import Absorber
from absorber_opt.design.modal_host import modal_host, modes_host
from absorber_opt.design.modal_study import full_model_response
from absorber_opt.model import MCK
from absorber_opt.structures.modal import from_mck

REPO = Path(__file__).resolve().parents[1]
TWO_PI = 2.0 * math.pi


def _chain() -> tuple[MCK, object]:
    """A random damped 12-dof model and its complete modes as imported, with Gamma."""
    rng = np.random.default_rng(3)
    labels = tuple(f"n{i}.{c}" for i in range(1, 5) for c in ("uy", "uz", "rx"))
    n = len(labels)
    a = rng.normal(size=(n, n))
    K = 1e5 * (a @ a.T + n * np.eye(n))
    b = rng.normal(size=(n, n))
    M = np.diag(rng.uniform(0.5, 2.0, n)) + 0.005 * (b @ b.T)
    mck = MCK(M, 2.0 * M + 1e-5 * K, K, labels, (2.0, 1e-5), {}, None)
    model = from_mck(mck)
    lam, V = scipy.linalg.eigh(K, M)
    # the same modes as the model's (signs may differ): Gamma of the model's own shapes
    assert np.allclose(np.sqrt(lam) / TWO_PI, model.frequencies_hz, rtol=1e-10)
    r = np.array([[c.endswith(d) for d in ("uy", "uz")] for c in labels], float)
    gamma = model.shapes.T @ M @ r
    assert model.attachment_dof is None
    return mck, replace(model, participation={"T2": gamma[:, 0], "T3": gamma[:, 1]})


@pytest.mark.parametrize("residual", [False, True])
@pytest.mark.parametrize("n_modes", [1, 3, 12])
def test_imported_base_equals_fe_base(n_modes, residual):
    mck, model = _chain()
    kw = {"n_modes": n_modes, "residual": residual, "reference_mass": 1.7}
    fe = modal_host(mck, ["n4.uy", "n2.uz"], base=("uy", "uz"), reference="n4.uy", **kw)
    im = modes_host(model, ["g4.T2", "g2.T3"], base=("T2", "T3"), reference="g4.T2", **kw)
    assert np.allclose(im.shapes, fe.shapes, rtol=0, atol=1e-14)
    w = TWO_PI * np.asarray(model.frequencies_hz)
    scale = np.abs((model.shapes / w**2) @ model.shapes.T).max()  # the static flexibility
    assert np.abs(im.residual - fe.residual).max() <= 1e-12 * scale
    f = np.linspace(5.0, 400.0, 60)
    h_fe, h_im = fe.receptance(f, fe.points, fe.points), im.receptance(f, im.points, im.points)
    assert np.abs(h_im - h_fe).max() <= 1e-12 * np.abs(h_fe).max()


@pytest.mark.parametrize("absolute", [False, True])
def test_imported_base_check_without_attachment_dof(absolute):
    """The full-model check's imported base response needs no model attachment dof, and
    is the FE direct solve (structure -M r a_g, absorbers their own dofs)."""
    mck, model = _chain()
    absorbers = [
        Absorber(0.3, 0.3 * (TWO_PI * 60.0) ** 2, 2 * 0.1 * 0.3 * TWO_PI * 60.0),
        Absorber(0.2, 0.2 * (TWO_PI * 120.0) ** 2, 5.0),
    ]
    f = np.linspace(10.0, 300.0, 80)
    fe = full_model_response(
        mck, absorbers, ["n4.uy", "n2.uz"], {}, f, ["n4.uy", "n3.uy"], ("uy", 1.0), absolute
    )
    im = full_model_response(
        model, absorbers, ["g4.T2", "g2.T3"], {}, f, ["g4.T2", "g3.T2"], ("T2", 1.0), absolute
    )
    for a, b in zip(im, fe, strict=True):
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()


def test_fe_reference_mass_is_the_mode_that_moves_it():
    """uy (2 kg, 10 Hz) and uz (3 kg, 30 Hz) uncoupled: at uz the modal mass is 3 kg."""
    m = np.diag([2.0, 3.0])
    k = np.diag([2.0 * (TWO_PI * 10.0) ** 2, 3.0 * (TWO_PI * 30.0) ** 2])
    mck = MCK(m, 1e-4 * k, k, ("p.uy", "p.uz"), (0.0, 1e-4), {}, "p.uy")
    host = modal_host(mck, ["p.uy", "p.uz"], n_modes=2, reference="p.uz")
    assert host.reference_mass == pytest.approx(3.0, rel=1e-12)
    assert host.as_host().mass == pytest.approx(host.reference_mass, rel=1e-12)
    assert host.as_host().natural_frequency_hz == pytest.approx(30.0, rel=1e-12)
    with pytest.raises(ValueError, match="no retained mode moves the reference p.uz"):
        modal_host(mck, ["p.uz"], n_modes=1, reference="p.uz")


def test_tail_boom_vertical_reference_mass():
    """The tail boom's hub at uz: its first mode (lateral) does not move it; the mass
    ratios refer to the vertical mode's modal mass there, 1/phi^2 of the modes here."""
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.modal import modes

    mck = load_structure(REPO / "models" / "tail_boom.toml").mck()
    host = modal_host(mck, ["n24.uy", "n24.uz"], n_modes=20, reference="n24.uz")
    freqs, V = modes(mck, 20)
    row = V[mck.index("n24.uz")]
    first = int(np.argmax(np.abs(row) > 1e-6 * np.abs(row).max()))
    assert first > 0  # the case: mode 1 does not move n24.uz
    assert host.reference_mass == pytest.approx(1.0 / row[first] ** 2, rel=1e-9)
    assert host.reference_mass == pytest.approx(host.as_host().mass, rel=1e-12)


@pytest.mark.nastran
def test_pn_mwe_participation_against_a_lumped_rod():
    """Deck: 5 CBARs of 20 mm, ROD r = 10 mm, E = 6.898e10 Pa, rho = 2711 kg/m^3, 5 kg at
    the tip, grid 1 clamped. Lumped masses: each element's half at its grids."""
    pytest.importorskip("pyNastran")
    from absorber_opt.structures import load_structure

    model = load_structure(REPO / "models" / "pn_mwe.toml")
    area, n, length = math.pi * 0.010**2, 5, 0.1
    me, ke = 2711.0 * area * length / n, 6.898e10 * area / (length / n)
    M = np.diag([me] * (n - 1) + [me / 2 + 5.0])
    K = ke * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
    K[-1, -1] = ke
    lam, V = scipy.linalg.eigh(K, M)
    gamma = V[:, 0] @ M @ np.ones(n)
    axial = int(np.argmax(np.abs(model.participation["T1"])))
    assert model.frequencies_hz[axial] == pytest.approx(np.sqrt(lam[0]) / TWO_PI, rel=1e-6)
    assert abs(model.participation["T1"][axial]) == pytest.approx(abs(gamma), rel=1e-6)
    tip = model.shapes[model.index("g3.T1"), axial]
    assert np.sign(model.participation["T1"][axial]) == np.sign(tip)  # Gamma = phi^T M r
    # the file's 3 modes hold 99.6 % of the free mass in x (RBMASSS 5.0767 kg = M's trace)
    total = float(np.sum(model.participation["T1"] ** 2))
    assert total / np.trace(M) == pytest.approx(0.995991642, rel=1e-6)  # EFMFACS
