"""Red-team findings of session 3: simulate with inerter devices, OpenFAST .lin import.

Oracles written here: the dynamic-stiffness solve of each absorber coupled through its own
equation ``-w^2 M_a x_a + Y (x_a - x) = 0`` (tests/test_simulate_devices.py's physics), and
hand-built .lin files whose poles are known in closed form.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from absorber_opt.analysis import time_domain as td
from absorber_opt.design.absorber import Absorber
from absorber_opt.errors import InputError
from absorber_opt.model import MCK

sys.path.insert(0, str(Path(__file__).parent))

TWO_PI = 2.0 * math.pi


def _link(a: Absorber, w: float) -> tuple[complex, float]:
    """``(Y, M_a)`` of an absorber's device, from the physics (not from devices.py)."""
    kd = a.stiffness + 1j * a.damping * w
    b = a.inertance
    if a.device == "tmdi":
        return kd, a.mass + b
    if a.device == "parallel":
        return kd - b * w * w, a.mass
    if a.device == "series":
        inner = 0.0 if b == 0.0 else 1.0 / (1.0 / (1j * a.damping * w) + 1.0 / (-b * w * w))
        return a.stiffness + inner, a.mass
    return kd, a.mass


def _oracle(M, C, K, dofs, absorbers, at, load, out, f_hz) -> np.ndarray:
    """Receptance ``out``/``load`` of M, C, K with each absorber's dynamic mass added."""
    i_l, i_o = dofs.index(load), dofs.index(out)
    h = []
    for f in f_hz:
        w = TWO_PI * f
        D = (K - w * w * M + 1j * w * C).astype(complex)
        for a, d in zip(absorbers, at, strict=True):
            Y, Ma = _link(a, w)
            D[dofs.index(d), dofs.index(d)] += Y * Ma * (-w * w) / (Y - Ma * w * w)
        rhs = np.zeros(len(dofs))
        rhs[i_l] = 1.0
        h.append(np.linalg.solve(D, rhs)[i_o])
    return np.array(h)


# --------------------------------------------------------------------------- simulate
@pytest.fixture(scope="module")
def tail_boom():
    from absorber_opt.structures import load_structure

    return load_structure("tail_boom").mck(None, None)


MIXED = [
    Absorber(2.0, 2.0e4, 30.0, device="series", inertance=3.0),
    Absorber(1.5, 1.5e4, 20.0, device="parallel", inertance=1.0),
    Absorber(1.0, 1.0e4, 10.0, device="tmdi", inertance=0.5),
    Absorber(1.0, 1.2e4, 10.0),
]
MIXED_AT = ["n24.uy", "n24.uz", "n12.uy", "n24.uy"]


@pytest.mark.parametrize("method", ["state-space", "modal"])
def test_an_absorber_in_the_other_bending_plane_is_simulated(tail_boom, method):
    """Was: `simulate tail_boom` refused ("solve failed: the diagonalised model differs
    from a direct solve by 1.6e+285") any design with an absorber the load does not reach
    (n24.uz under a force at n24.uy): its stroke, zero up to rounding, was its own scale."""
    dm = td.prepare(
        tail_boom, MIXED, MIXED_AT, "n24.uy", ["n24.uy", "n12.uy"], 2000.0, None, method
    )
    assert dm.info["frf_check"] <= 1e-6
    f = np.linspace(5.0, 60.0, 56)
    H = dm.frf(f)
    s = tail_boom.dense()
    M, C, K = (np.asarray(x, float) for x in (s.M, s.C, s.K))
    ref = _oracle(M, C, K, list(s.dofs), MIXED, MIXED_AT, "n24.uy", "n24.uy", f)
    # the modal method keeps the modes below 1 kHz: its truncation error at the tip is ~1e-3
    tol = 1e-9 if method == "state-space" else 3e-3
    assert np.max(np.abs(H[0] - ref)) <= tol * np.abs(ref).max()
    stroke_uz = H[dm.outputs.index("stroke[absorber2]")]
    assert np.abs(stroke_uz).max() <= 1e-7 * np.abs(H[dm.outputs.index("stroke[absorber1]")]).max()


def test_series_inerter_of_zero_inertance_is_its_spring():
    """Was: a series device with inertance_kg = 0 (the damper in series with nothing) gave
    a singular mass matrix: a LinAlgWarning and "internal error: ValueError: array must not
    contain infs or NaNs". Its link is the spring alone (devices._series at b = 0)."""
    w_h = TWO_PI * 20.0
    M, C, K = np.array([[10.0]]), np.array([[2 * 0.02 * 10.0 * w_h]]), np.array([[10.0 * w_h**2]])
    host = MCK(M, C, K, ("x",), attachment_dof="x")
    a = Absorber(0.5, 2.0e4, 40.0, device="series", inertance=0.0)
    f = np.linspace(5.0, 60.0, 111)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dm = td.prepare(host, [a], ["x"], "x", ["x"])
    ref = _oracle(M, C, K, ["x"], [a], ["x"], "x", "x", f)
    assert np.max(np.abs(dm.frf(f)[0] - ref)) <= 1e-9 * np.abs(ref).max()


# --------------------------------------------------------------------------- .lin import
def _two_state_lin(tmp_path: Path, A: np.ndarray, name: str, n_inputs: int = 2) -> Path:
    """A one-dof .lin (states x, x'), a force input at node 2 (plus a moment input unless
    ``n_inputs`` is 1) and X, Y, Z displacement outputs there."""
    from test_openfast_lin import write_lin

    B = np.zeros((2, n_inputs))
    B[1, 0] = 1.0
    C = np.zeros((3, 2))
    C[0, 0] = 1.0
    x = ["finite element node 2 (number of elements = 1) translational displacement in X, m"]
    lin = {
        "A": A,
        "B": B,
        "C": C,
        "D": np.zeros((3, n_inputs)),
        "x": x + [f"First time derivative of {x[0]}/s"],
        "u": ["PointLoad X force, node 2, N", "PointLoad X moment, node 2, N-m"][:n_inputs],
        "y": [f"Blade motion {c} translation displacement, node 2, m" for c in "XYZ"],
    }
    return write_lin(tmp_path / f"{name}.lin", lin)


def test_lin_rigid_body_pole_is_named(tmp_path):
    """Was: a rigid-body (double zero) pole at the pair gave an overflow RuntimeWarning and
    "the pair sees no mode (B or C is zero at the pair)"; B and C are not zero there."""
    pytest.importorskip("openfast_io")
    from absorber_opt.io.openfast_lin import read_lin

    path = _two_state_lin(tmp_path, np.array([[0.0, 1.0], [0.0, 0.0]]), "rigid")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"rigid\.lin: the pair sees a real pole .* at 0 1/s"):
            read_lin(path)


def test_lin_empty_file_and_nan_rotor_speed(tmp_path):
    """Was: an empty file said "name 'EmptyFileError' is not defined" (openfast-io's own
    check); a rotor speed of NaN let rotating-frame states through as if at rest."""
    pytest.importorskip("openfast_io")
    from absorber_opt.io.openfast_lin import read_lin

    empty = tmp_path / "empty.lin"
    empty.write_text("")
    with pytest.raises(InputError, match=r"empty\.lin: the file is empty"):
        read_lin(empty)
    w = TWO_PI
    path = _two_state_lin(tmp_path, np.array([[0.0, 1.0], [-w * w, -0.1]]), "spin")
    path.write_text(path.read_text().replace("Rotor Speed:   0.0000", "Rotor Speed:   NaN"))
    with pytest.raises(InputError, match="rotating frame"):
        read_lin(path)


def test_lin_output_in_another_direction_names_the_key(tmp_path):
    """Was: ``lin_output`` in another direction than the force named the .lin file only,
    not the study's key ``host.lin_output``."""
    pytest.importorskip("openfast_io")
    from openfast_io.FAST_linearization_reader import FASTLinearizationFile

    from absorber_opt.io.openfast_lin import collocated_pair

    w = TWO_PI
    path = _two_state_lin(tmp_path, np.array([[0.0, 1.0], [-w * w, -0.1]]), "dir")
    lin = FASTLinearizationFile(str(path))
    with pytest.raises(InputError, match=r"dir\.lin: lin_output: .* not in the same direction"):
        collocated_pair(path, lin, None, 2)


@pytest.mark.xfail(
    strict=True,
    reason="openfast-io's readMat reads a one-column matrix (a .lin with one input or one "
    "output) as 1-D and fails on vals.shape[1]: the valid file is refused with 'tuple index "
    "out of range'; needs a reader of our own or an upstream fix",
)
def test_lin_with_a_single_input_is_read(tmp_path):
    pytest.importorskip("openfast_io")
    from absorber_opt.io.openfast_lin import read_lin

    w = TWO_PI
    path = _two_state_lin(tmp_path, np.array([[0.0, 1.0], [-w * w, 0.0]]), "one", n_inputs=1)
    m = read_lin(path)  # undamped 1 Hz, unit mass: phi^2 = 1
    assert m.frequencies_hz == pytest.approx([1.0], rel=1e-12)
    assert m.shapes[0, 0] ** 2 == pytest.approx(1.0, rel=1e-9)
