"""Linear time-invariant models of structures with absorbers: state space and fast FRFs.

python-control style: plain factory functions, a ``*_response`` function returning a data
object with ``.plot()``.

- [`attach`][] adds absorbers (mass, spring, damper) to any degree of freedom of any
  [`MCK`][] (lumped beam, FE beam, tail boom) by augmenting M, C, K.
- [`state_space`][] gives the python-control `control.StateSpace` with forces (N)
  at chosen dofs as inputs and displacements, velocities or accelerations as outputs,
  named ``F[label]``, ``d[label]``, ``v[label]``, ``a[label]`` with each ``.`` of a dof
  label written ``_`` (python-control forbids ``.``): see [`signal_name`][].
- [`receptance`][] is the toolkit's one FRF engine (m/N), vectorised over frequency,
  arguments ``(mck, frequencies_hz, input_dof, output_dofs)``. It picks, once per call,
  the cheapest exact method for the model at hand:

  1. ``"banded"``: a large FE mesh numbered along itself (bandwidth b << n): one banded
     LU per frequency, O(n b^2), when that is cheaper than an O(n^3) eigen-decomposition.
  2. ``"coupled"``: a (nearly) proportionally damped structure with absorbers attached
     (what [`attach`][] builds; detected from the matrices' trailing rows, O(p n)): the
     modal sum of the bare structure, then the absorbers coupled in exactly through their
     dynamic stiffness (Woodbury identity, one p x p solve per frequency for p absorbers).
  3. ``"modal"``: (nearly) proportional damping: one symmetric eigen-decomposition per
     group of dofs that no matrix entry couples (a straight beam's axial, torsion and
     bending groups; none for a model in modal coordinates, [`MODAL_FORM`][]: its checks
     are O(n)), then a modal sum ([`modal_sum`][], the kernel).
  4. ``"state-space"``: anything else: one complex eigen-decomposition of the balanced
     first-order system, ``H(jw) = C V diag(1/(jw - lambda)) V^-1 B``, accepted only if it
     matches a direct solve at a few frequencies (the eigenvector basis can be
     ill-conditioned near defective damping); else
  5. ``"direct"``: ``(K - w^2 M + i w C) x = f`` per frequency, by sparse LU for sparse
     matrices, else batched dense solves. Sparse models of [`SPARSE_EIG_DOFS`][] dofs
     or more come here directly, without the O(n^3) complex eigen-decomposition of 4.

  Proportional damping is ``mck.rayleigh``, or ``C = alpha M + beta K`` detected from the
  matrices entry by entry ([`RAYLEIGH_RTOL`][], scale-aware), or modal damping whose
  off-diagonal part is at most [`PROJECTION_ETA`][] ([`nonproportionality`][]): that
  part is dropped, with the error bound of [`projection_error_bound`][].
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from absorber_opt.analysis import frf_kernel  # noqa: F401  (analysis.lti.frf_kernel, as before)

# the engine, the modal form and the response object live in modules of their own; their
# names stay importable from here, as before the split
from absorber_opt.analysis.frf_engine import (  # noqa: F401
    KERNELS,
    MODAL_FORM,
    PROJECTION_ETA,
    RAYLEIGH_RTOL,
    SPARSE_DENSITY,
    SPARSE_EIG_DOFS,
    TWO_PI,
    _assemble,
    _attached_parts,
    _banded,
    _bandwidth,
    _basis,
    _coupled,
    _groups,
    _omega,
    _plan,
    _rayleigh_of,
    _receptance,
    _sparse_pattern,
    _whole_basis,
    modal_sum,
)
from absorber_opt.analysis.modal_form import (  # noqa: F401
    ModalForm,
    _attach_form,
    _form_label,
    _form_receptance,
    _modal_point,
    _sparse_diagonal_form,
    modal_form,
)
from absorber_opt.analysis.responses import (  # noqa: F401
    _NAMES,
    _UNITS,
    RESPONSE_QUANTITIES,
    ReceptanceResponse,
    read_frf,
)
from absorber_opt.model import MCK

if TYPE_CHECKING:  # the design package pulls in CasADi: not needed to build or solve a model
    from absorber_opt.absorber import Absorber


# --------------------------------------------------------------------------- models
def attach(mck: MCK, absorbers: Sequence[Absorber], dof: str | int | np.ndarray) -> MCK:
    """Attach absorbers to one degree of freedom of a structural model.

    Each absorber adds one dof (``"absorber1"``, ``"absorber2"``, ... numbered after any
    already present): its mass (kg) on the diagonal of M, and its spring (N/m) and damper
    (N s/m) between its mass and ``dof``.

    Parameters
    ----------
    mck
        the structure (any model; its dofs may be translations or rotations).
    absorbers
        the absorbers (mass, stiffness, damping).
    dof
        label or index of the attachment dof, or a vector of length ``mck.n``: the
        absorber's spring then acts on ``u . q`` (e.g. a row of the mode shapes for a model
        in modal coordinates, see [`modal_coordinates`][]).

    Returns
    -------
    MCK
        with ``mck.n + len(absorbers)`` dofs, the structure's first. ``rayleigh`` is ``None``
        (absorbers make the damping non-proportional); ``attachment_dof`` and ``meta`` are the
        structure's, plus ``"absorbers_at"``: the attachment dof label of every absorber dof.

    A [`ModalForm`][] (see [`modal_form`][absorber_opt.analysis.modal_form])
        gets the absorbers recorded, not assembled: its FRF never forms an n x n matrix.
    """
    for a in absorbers:  # a grounded TMDI is its dynamic mass m + b on its dof
        if getattr(a, "device", "tmd") not in ("tmd", "tmdi"):
            raise ValueError(
                f"attach: a {a.device} absorber has no M, C, K (its link is not a spring "
                f"and a damper); its frequency response is receptance_with_absorbers'"
            )
    if isinstance(mck, ModalForm):
        return _attach_form(mck, absorbers, dof)
    mck = mck.dense()  # the augmented matrices are dense
    u = _vector(mck, dof)
    p = len(absorbers)
    first = 1 + sum(1 for label in mck.dofs if label.startswith("absorber"))
    labels = [f"absorber{first + j}" for j in range(p)]
    parts = (
        np.asarray(mck.M, float),
        np.asarray(mck.C, float),
        np.asarray(mck.K, float),
        np.array([getattr(a, "dynamic_mass", a.mass) for a in absorbers], float),
        np.array([a.damping for a in absorbers], float),
        np.array([a.stiffness for a in absorbers], float),
        np.repeat(u[:, None], p, axis=1),
    )
    M, C, K = _assemble(*parts)
    meta = dict(mck.meta)
    meta["absorbers_at"] = {
        **meta.get("absorbers_at", {}),
        **{label: _label(mck, dof, 0) for label in labels},
    }
    # The structure's own matrices beside the summed ones: a stiff absorber spring (1e20
    # N/m) added into K erases the structure's stiffness at the attachment point (K's
    # rounding there is ~1e4 N/m), so the FRF couples the absorbers to these instead.
    # Only for a structure without absorbers of its own; checked against M, C, K on use.
    meta.pop("absorber_parts", None)
    if "absorber_parts" not in mck.meta:
        meta["absorber_parts"] = parts
    return MCK(M, C, K, tuple(mck.dofs) + tuple(labels), None, meta, mck.attachment_dof)


Point = str | int | np.ndarray


def _vector(mck: MCK, point: Point) -> np.ndarray:
    """A dof (label or index) as a unit vector; a vector of length ``mck.n`` as itself."""
    if isinstance(point, np.ndarray | list | tuple):
        v = np.asarray(point, dtype=float)
        if v.shape != (mck.n,):
            raise ValueError(f"a point vector needs {mck.n} entries, got shape {v.shape}")
        return v
    v = np.zeros(mck.n)
    v[mck.index(point)] = 1.0
    return v


def _label(mck: MCK, point: Point, i: int) -> str:
    if isinstance(point, np.ndarray | list | tuple):
        return f"point{i + 1}"
    return mck.dofs[mck.index(point)]


def _selection(mck: MCK, points: Sequence[Point]) -> np.ndarray:
    return np.array([_vector(mck, p) for p in points]).reshape(len(points), mck.n)


def signal_name(prefix: str, label: str) -> str:
    """python-control signal name of a dof label: ``prefix[label]``, ``.`` written ``_``.

    python-control refuses ``.`` in signal names (it separates system and signal), and dof
    labels use it (``"n8.uy"``, node 8's lateral translation): ``F[n8.uy]`` becomes
    ``F[n8_uy]``. Every other character is kept, so ``F[w10]`` and ``d[absorber1]`` read as
    before.

    Parameters
    ----------
    prefix : str
        ``F`` for a force input (N); ``d``, ``v``, ``a`` for a displacement, velocity or
        acceleration output.
    label : str
        The dof label.

    Returns
    -------
    str
        The signal name, e.g. ``"F[n8_uy]"``.
    """
    return f"{prefix}[{label.replace('.', '_')}]"


def _signal_names(mck: MCK, prefix: str, points: Sequence[Point]) -> list[str]:
    names = [signal_name(prefix, _label(mck, p, i)) for i, p in enumerate(points)]
    if len(set(names)) != len(names):
        raise ValueError(f"dof labels give repeated signal names: {', '.join(names)}")
    return names


def state_space(
    mck: MCK,
    inputs: Sequence[str | int | np.ndarray],
    outputs: Sequence[str | int | np.ndarray],
    quantity: str = "displacement",
    balance: bool = False,
):
    """python-control state-space model of ``M q'' + C q' + K q = f``.

    State ``x = [q, q']`` (m and m/s for translations), ``A = [[0, I], [-M^-1 K, -M^-1 C]]``,
    ``B = [[0], [M^-1 S_in^T]]``: inputs are forces (N) at the ``inputs`` dofs. Outputs at the
    ``outputs`` dofs: ``"displacement"`` ``[S_out, 0]``, ``"velocity"`` ``[0, S_out]``, or
    ``"acceleration"`` ``S_out [-M^-1 K, -M^-1 C]`` with ``D = S_out M^-1 S_in^T``.

    Parameters
    ----------
    mck : MCK
        The structural model (kg, N s/m, N/m); made dense.
    inputs : sequence of str, int or ndarray
        The dofs the forces (N) act on: labels, indices or force distribution vectors.
    outputs : sequence of str, int or ndarray
        The response dofs: labels, indices or output vectors ``s`` (the response ``s . q``).
    quantity : {"displacement", "velocity", "acceleration"}
        The outputs' quantity (m, m/s or m/s^2 for translations).
    balance
        if True, return the equivalent model after a diagonal similarity
        transformation ``x = T z`` (``scipy.linalg.matrix_balance``, powers of 2, exact)
        that equalises row and column norms of A. Same transfer function; python-control's
        frequency evaluation (a Hessenberg reduction of A) is then far more accurate for
        stiff models whose ``M^-1 K`` entries span many decades.

    Returns
    -------
    control.StateSpace
        ``2 n`` states, ``len(inputs)`` inputs, ``len(outputs)`` outputs; time in s.

    Raises
    ------
    ValueError
        if M is singular (massless dofs have no first-order form with states q'), or
        ``quantity`` is unknown.
    """
    import control

    if quantity not in RESPONSE_QUANTITIES:
        choices = ", ".join(RESPONSE_QUANTITIES)
        raise ValueError(f"unknown quantity {quantity!r}; choose from {choices}")
    mck = mck.dense()
    M, C, K = (np.asarray(a, float) for a in (mck.M, mck.C, mck.K))
    n = mck.n
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        lu = scipy.linalg.lu_factor(M)
    if np.min(np.abs(np.diag(lu[0]))) <= 1e-14 * np.max(np.abs(np.diag(lu[0]))):
        raise ValueError("M is singular (massless dofs): condense them first")
    Sin = _selection(mck, inputs).T
    Sout = _selection(mck, outputs)
    MiK, MiC, MiB = (scipy.linalg.lu_solve(lu, X) for X in (K, C, Sin))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-MiK, -MiC]])
    B = np.vstack([np.zeros((n, len(inputs))), MiB])
    D = np.zeros((len(outputs), len(inputs)))
    if quantity == "displacement":
        Cm = np.hstack([Sout, np.zeros_like(Sout)])
    elif quantity == "velocity":
        Cm = np.hstack([np.zeros_like(Sout), Sout])
    else:
        Cm = Sout @ np.hstack([-MiK, -MiC])
        D = Sout @ MiB
    if balance:
        A, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        B = B / scale[:, None]
        Cm = Cm * scale[None, :]
    return control.ss(
        A,
        B,
        Cm,
        D,
        inputs=_signal_names(mck, "F", inputs),
        outputs=_signal_names(mck, quantity[0], outputs),
    )


def receptance(
    mck: MCK,
    frequencies_hz,
    input_dof: Point,
    output_dofs: Sequence[Point],
) -> np.ndarray:
    """Receptance (displacement per force, m/N) from one force input to several outputs.

    The toolkit's FRF engine; every other receptance of an MCK calls it (but the beam
    methods' ``tip_receptance``, a direct solve in the structures layer below:
    [`absorber_opt.structures.modal.driving_point_receptance`][]). Arguments in
    the order of python-control's ``frequency_response``: input first, then outputs.

    Parameters
    ----------
    mck
        the model (any damping; see the module docstring for the method chosen).
    frequencies_hz
        (n_freq,) frequencies, Hz.
    input_dof
        label or index of the dof the force (N) acts on (or a force distribution
        vector of length ``mck.n``).
    output_dofs
        labels or indices of the response dofs (or output vectors ``s``: the
        response ``s . q``).

    Notes
    -----
    A [`ModalForm`][] ([`modal_form`][absorber_opt.analysis.modal_form]: modes at the points that
    matter, absorbers
    attached by [`attach`][]) and a sparse model with diagonal M, C, K are summed
    mode by mode, never as n x n matrices.

    Returns
    -------
    (n_out, n_freq) complex array
        ``H[o, f] = x_o / F_in`` at ``e^{i 2 pi f t}``.
    """
    H, _ = receptance_method(mck, frequencies_hz, input_dof, output_dofs)
    return H


def receptance_with_absorbers(
    mck: MCK, frequencies_hz, input_dof: Point, output_dof: Point, placements
) -> np.ndarray:
    """Receptance (m/N) from ``input_dof`` to ``output_dof`` with absorbers of any device.

    TMDs and grounded TMDIs are assembled into M, C, K ([`attach`][], point by point); any
    other device, or a tmdi whose inerter ends at a dof, has no M, C, K of its own and is
    eliminated at its points from the bare structure's receptances
    ([`absorber_opt.modal_model.attached_receptance`][]).

    Parameters
    ----------
    mck : MCK
        The bare structure.
    frequencies_hz : array_like
        (n_freq,) frequencies, Hz.
    input_dof, output_dof : str or int
        Label or index of the force's dof and of the response's.
    placements : sequence of tuple
        ``(absorber, dof)`` or ``(absorber, dof, inerter_to)`` (None: to ground).

    Returns
    -------
    numpy.ndarray
        (n_freq,) complex receptance, m/N.
    """
    from absorber_opt.modal_model import attached_receptance

    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    ends = [(p[0], p[1], p[2] if len(p) > 2 else None) for p in placements]
    if all(getattr(a, "device", "tmd") in ("tmd", "tmdi") and t is None for a, _, t in ends):
        for d in dict.fromkeys(d for _, d, _ in ends):  # the absorbers at each point
            mck = attach(mck, [a for a, e, _ in ends if e == d], d)
        return receptance(mck, f, input_dof, [output_dof])[0]

    def columns(inp, outs):
        return np.asarray(receptance(mck, f, inp, outs))

    return attached_receptance(columns, f, output_dof, input_dof, ends)


def receptance_method(
    mck: MCK, frequencies_hz, input_dof: Point, output_dofs: Sequence[Point]
) -> tuple[np.ndarray, str]:
    """[`receptance`][] and the name of the method used.

    Parameters
    ----------
    mck : MCK
        The structural model (kg, N s/m, N/m; any damping), or a modal form.
    frequencies_hz : array_like
        (n_freq,) frequencies, Hz.
    input_dof : str, int or ndarray
        Label or index of the dof the force (N) acts on, or a force distribution vector
        of length ``mck.n``.
    output_dofs : sequence of str, int or ndarray
        Labels or indices of the response dofs, or output vectors ``s`` (the response
        ``s . q``).

    Returns
    -------
    H : ndarray
        (n_out, n_freq) complex receptance ``x_o / F_in``, m/N (as [`receptance`][]).
    method : str
        The method the engine chose (module docstring): ``"banded"``, ``"coupled"``,
        ``"modal"``, ``"state-space"`` or ``"direct"``.
    """
    w = _omega(frequencies_hz)
    if isinstance(mck, ModalForm):
        return _form_receptance(mck, w, input_dof, output_dofs)
    if mck.is_sparse and "absorber_parts" not in mck.meta:
        form = _sparse_diagonal_form(mck)
        if form is not None:  # modes are the unit vectors: no dense copy
            inp, outs = _modal_point(form, [input_dof]), _modal_point(form, output_dofs)
            return _form_receptance(form, w, inp[0], outs)
    return _receptance(mck, w, _vector(mck, input_dof), _selection(mck, output_dofs))


def nonproportionality(mck: MCK, input_dof: Point = 0) -> float:
    """How far the structure's damping is from proportional: ``eta``, dimensionless.

    ``eta = || D^-1/2 E D^-1/2 ||_F`` with ``Phi^T C Phi = D + E`` (D diagonal, E its
    off-diagonal part) for the bare structure the engine uses (absorbers taken off); 0 for
    Rayleigh or diagonal damping; ``inf`` if there are no real modes (M singular) or a mode
    with ``D_rr <= 0`` is coupled. The engine projects damping with ``eta <=``
    [`PROJECTION_ETA`][] (error bound: [`projection_error_bound`][]) and solves the
    rest in state space or directly.

    Parameters
    ----------
    mck : MCK
        The structural model (kg, N s/m, N/m).
    input_dof : str, int or ndarray
        As in [`receptance`][]: a force on an absorber mass makes the whole model the
        structure.

    Returns
    -------
    float
        ``eta`` (dimensionless, >= 0), or ``inf``.
    """
    plan = _plan(mck, _vector(mck, input_dof), eta_max=math.inf)
    return plan.basis.eta if plan.basis is not None else math.inf


def projection_error_bound(
    mck: MCK, frequencies_hz, input_dof: Point, output_dofs: Sequence[Point]
) -> np.ndarray:
    """Bound on the error of [`receptance`][] from projecting nearly proportional damping.

    The engine keeps only the diagonal D of the modal damping ``D + E``. For ``w > 0`` the
    structure's dynamic stiffness in modal coordinates, absorbers eliminated onto it, is
    ``N + i w E`` with ``Im(x^* N x) >= w x^* D x`` (absorbers are passive), so
    ``||W^1/2 N^-1 W^1/2|| <= 1`` in ``W = w D`` and, by ``(N + F)^-1 - N^-1 =
    -N^-1 F (N + F)^-1``::

        |H - H_exact| <= eta / (1 - eta) * sigma_out(w) * sigma_in / w

    with ``sigma_v = || D^-1/2 Phi^T v ||`` (kg^-1/2 s^1/2) of the force vector and of each
    output vector (for an output on an absorber mass, its attachment vector times the
    absorber's transmissibility ``z / (z - w^2 m)``, ``z = k + i w c``). Exact at w = 0,
    where damping does not act.

    Parameters
    ----------
    mck : MCK
        The structural model (kg, N s/m, N/m; any damping), or a modal form.
    frequencies_hz : array_like
        (n_freq,) frequencies, Hz.
    input_dof : str, int or ndarray
        Label or index of the dof the force (N) acts on, or a force distribution vector
        of length ``mck.n``.
    output_dofs : sequence of str, int or ndarray
        Labels or indices of the response dofs, or output vectors ``s`` (the response
        ``s . q``).

    Returns
    -------
    ndarray
        (n_out, n_freq) bound, m/N; zeros where the engine's method is exact.
    """
    w = _omega(frequencies_hz)
    b, S = _vector(mck, input_dof), _selection(mck, output_dofs)
    plan = _plan(mck, b)
    bound = np.zeros((S.shape[0], len(w)))
    if plan.basis is None or plan.basis.eta == 0.0:
        return bound
    basis, eta = plan.basis, plan.basis.eta
    if plan.split is None:
        ns, Sa, T = mck.n, np.zeros((S.shape[0], 0)), np.zeros((len(w), 0))
        X = basis.project(S)
    else:
        ns, m, k, c_a, U = plan.split
        Sa = S[:, ns:]
        z = k[None, :] + 1j * w[:, None] * c_a[None, :]
        T = z / (z - (w * w)[:, None] * m[None, :])  # (f, p)
        X = np.vstack([basis.project(S[:, :ns]), basis.project(U.T)])
    gram = (X / basis.c[None, :]) @ X.T  # (o + p, o + p), weighted by D^-1
    sigma_in = math.sqrt(float(np.sum(basis.project(b[None, :ns])[0] ** 2 / basis.c)))
    o = S.shape[0]
    for i in range(o):
        a = np.zeros((len(w), X.shape[0]), complex)
        a[:, i] = 1.0
        a[:, o:] = Sa[i][None, :] * T
        sigma = np.sqrt(np.maximum(np.einsum("fi,ij,fj->f", a.conj(), gram, a).real, 0.0))
        with np.errstate(divide="ignore"):
            bound[i] = np.where(w > 0, eta / (1.0 - eta) * sigma * sigma_in / w, 0.0)
    return bound


def modal_coordinates(mck: MCK) -> MCK:
    """The same proportionally damped model in mass-normalised modal coordinates.

    ``q = Phi eta``: M = I, K = diag(omega_r^2), C = diag(Phi^T C Phi), dofs ``"mode1"``, ...
    An exact change of coordinates, and a well-conditioned one: the stiffness of a finely
    discretised beam spans ten or more decades and is full of cancellation, its modal form
    is diagonal. ``meta["shapes"]`` holds Phi (n_dofs, n_modes) and ``meta["physical_dofs"]``
    the original labels; a physical dof is the point vector ``meta["shapes"][i]`` (use it as
    an input, output or [`attach`][] point). ``meta[MODAL_FORM]`` marks the diagonal form
    (see [`MODAL_FORM`][]); nearly proportional damping is projected (its
    ``meta["projection_eta"]``, see [`projection_error_bound`][]).

    Parameters
    ----------
    mck : MCK
        The structural model (kg, N s/m, N/m), (nearly) proportionally damped.

    Returns
    -------
    MCK
        The modal model: unit modal masses, ``K = diag(omega_r^2)`` in (rad/s)^2 and
        ``C = diag(2 zeta_r omega_r)`` in rad/s, one dof per mode; the structure's
        ``rayleigh``.

    Raises
    ------
    ValueError
        if the damping is not (nearly) proportional or M is singular.
    """
    mck = mck.dense()
    M, C, K = (np.asarray(a, float) for a in (mck.M, mck.C, mck.K))
    basis = _whole_basis(mck, M, C, K, PROJECTION_ETA)
    if basis is None:
        raise ValueError("M is not positive definite, or damping is not proportional")
    shapes = np.diag(basis.scale) if basis.shapes is None else basis.shapes
    meta = dict(mck.meta, shapes=shapes, physical_dofs=tuple(mck.dofs))
    meta[MODAL_FORM] = len(basis.lam)
    if basis.eta:
        meta["projection_eta"] = basis.eta
    dofs = tuple(f"mode{r + 1}" for r in range(len(basis.lam)))
    eye = np.eye(len(basis.lam))
    return MCK(eye, np.diag(basis.c), np.diag(basis.lam), dofs, mck.rayleigh, meta)


def frequency_response(
    mck: MCK,
    frequencies_hz,
    input_dof: Point,
    output_dofs: Sequence[Point],
    quantity: str = "displacement",
    label: str = "",
) -> ReceptanceResponse:
    """Frequency response for a force at ``input_dof`` (see [`receptance`][]).

    Parameters
    ----------
    mck : MCK
        The structural model (any damping), or a modal form.
    frequencies_hz : array_like
        (n_freq,) frequencies, Hz.
    input_dof : str, int or ndarray
        Label or index of the dof the force (N) acts on, or a force distribution vector.
    output_dofs : sequence of str, int or ndarray
        Labels or indices of the response dofs, or output vectors.
    quantity : {"displacement", "velocity", "acceleration"}
        ``"velocity"`` multiplies the receptance by ``i w``, ``"acceleration"`` by
        ``-w^2`` (w in rad/s).
    label : str
        A name for the response (its title in plots).

    Returns
    -------
    ReceptanceResponse
        ``.response`` the (n_out, n_freq) complex response per newton: m/N, m/s/N or
        m/s^2/N (``.data`` the same as an xarray DataArray).
    """
    if quantity not in RESPONSE_QUANTITIES:
        choices = ", ".join(RESPONSE_QUANTITIES)
        raise ValueError(f"unknown quantity {quantity!r}; choose from {choices}")
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    H = receptance(mck, f, input_dof, output_dofs)
    w = TWO_PI * f
    if quantity == "velocity":
        H = H * (1j * w)[None, :]
    elif quantity == "acceleration":
        H = H * (-(w * w))[None, :]
    label_of = _form_label if isinstance(mck, ModalForm) else _label
    return ReceptanceResponse(
        f,
        H,
        label_of(mck, input_dof, 0),
        tuple(label_of(mck, o, i) for i, o in enumerate(output_dofs)),
        quantity,
        label,
    )
