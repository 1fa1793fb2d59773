"""Linear time-invariant models of structures with absorbers: state space and fast FRFs.

python-control style: plain factory functions, a ``*_response`` function returning a data
object with ``.plot()``.

- :func:`attach` adds absorbers (mass, spring, damper) to any degree of freedom of any
  :class:`~absorber_opt.model.MCK` (lumped beam, FE beam, tail boom) by augmenting M, C, K.
- :func:`state_space` gives the python-control :class:`control.StateSpace` with forces (N)
  at chosen dofs as inputs and displacements, velocities or accelerations as outputs.
- :func:`receptance` is the fast FRF (m/N), vectorised over frequency. It picks, once per
  call, the cheapest exact method for the model at hand:

  1. ``"modal"``: proportional damping (``mck.rayleigh`` set, or ``C`` diagonal in the
     undamped modal basis): one symmetric eigen-decomposition, then a modal sum.
  2. ``"coupled"``: a proportionally damped structure with absorbers attached (what
     :func:`attach` builds; detected from the matrices, not from metadata): the modal sum
     of the bare structure, then the absorbers coupled in exactly through their dynamic
     stiffness (Woodbury identity, one p x p solve per frequency for p absorbers).
  3. ``"state-space"``: anything else: one complex eigen-decomposition of the balanced
     first-order system, ``H(jw) = C V diag(1/(jw - lambda)) V^-1 B``, accepted only if it
     matches a direct solve at a few frequencies (the eigenvector basis can be
     ill-conditioned near defective damping); else
  4. ``"direct"``: ``(K - w^2 M + i w C) x = f`` solved for all frequencies at once in
     batches (``numpy.linalg.solve`` on stacked matrices).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from absorber_opt.design.absorber import Absorber
from absorber_opt.model import MCK

TWO_PI = 2.0 * np.pi
QUANTITIES = ("displacement", "velocity", "acceleration")
_UNITS = {"displacement": "m/N", "velocity": "m/(N s)", "acceleration": "m/(N s^2)"}
_NAMES = {"displacement": "receptance", "velocity": "mobility", "acceleration": "accelerance"}


# --------------------------------------------------------------------------- models
def attach(mck: MCK, absorbers: Sequence[Absorber], dof: str | int | np.ndarray) -> MCK:
    """Attach absorbers to one degree of freedom of a structural model.

    Each absorber adds one dof (``"absorber1"``, ``"absorber2"``, ... numbered after any
    already present): its mass (kg) on the diagonal of M, and its spring (N/m) and damper
    (N s/m) between its mass and ``dof``.

    Parameters
    ----------
    mck : the structure (any model; its dofs may be translations or rotations).
    absorbers : the absorbers (mass, stiffness, damping).
    dof : label or index of the attachment dof, or a vector of length ``mck.n``: the
        absorber's spring then acts on ``u . q`` (e.g. a row of the mode shapes for a model
        in modal coordinates, see :func:`modal_coordinates`).

    Returns
    -------
    MCK with ``mck.n + len(absorbers)`` dofs, the structure's first. ``rayleigh`` is
    ``None`` (absorbers make the damping non-proportional); ``attachment_dof`` and ``meta``
    are the structure's,
    plus ``"absorbers_at"``: the attachment dof label of every absorber
    dof.
    """
    u = _vector(mck, dof)
    p = len(absorbers)
    n = mck.n
    M = np.zeros((n + p, n + p))
    C = np.zeros_like(M)
    K = np.zeros_like(M)
    M[:n, :n], C[:n, :n], K[:n, :n] = mck.M, mck.C, mck.K
    first = 1 + sum(1 for label in mck.dofs if label.startswith("absorber"))
    labels = []
    for j, a in enumerate(absorbers):
        i = n + j
        M[i, i] = a.mass
        r = np.zeros(n + p)
        r[:n] = -u
        r[i] = 1.0
        K += a.stiffness * np.outer(r, r)  # spring on the relative motion q_i - u.q
        C += a.damping * np.outer(r, r)
        labels.append(f"absorber{first + j}")
    meta = dict(mck.meta)
    meta["absorbers_at"] = {
        **meta.get("absorbers_at", {}),
        **{label: _label(mck, dof, 0) for label in labels},
    }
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
    balance : if True, return the equivalent model after a diagonal similarity
        transformation ``x = T z`` (``scipy.linalg.matrix_balance``, powers of 2, exact)
        that equalises row and column norms of A. Same transfer function; python-control's
        frequency evaluation (a Hessenberg reduction of A) is then far more accurate for
        stiff models whose ``M^-1 K`` entries span many decades.

    Raises
    ------
    ValueError : if M is singular (massless dofs have no first-order form with states q').
    """
    import control

    if quantity not in QUANTITIES:
        raise ValueError(f"unknown quantity {quantity!r}; choose from {', '.join(QUANTITIES)}")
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
        inputs=[f"F[{_label(mck, d, i)}]" for i, d in enumerate(inputs)],
        outputs=[f"{quantity[0]}[{_label(mck, d, i)}]" for i, d in enumerate(outputs)],
    )


# --------------------------------------------------------------------------- fast FRFs
def _omega(frequencies_hz) -> np.ndarray:
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if f.ndim != 1:
        raise ValueError("frequencies_hz must be one-dimensional")
    return TWO_PI * f


def _modal_basis(M: np.ndarray, K: np.ndarray):
    """omega_r^2 and M-orthonormal modes, or None if M is not positive definite.

    A pencil that is diagonal up to round-off (a model in modal coordinates, possibly after
    absorbers were added and taken off again) is solved exactly: ``eigh`` would mix its
    modes by ``eps ||K|| / (lambda_i - lambda_j)``, which for a stiffness spanning ten
    decades spoils the low modes. Off-diagonal entries below ``1e-13 sqrt(K_ii K_jj)``
    perturb each eigenvalue by that relative amount at most (graded perturbation bound).
    """
    dm, dk = np.diag(M), np.diag(K)
    if np.all(dm > 0) and np.all(dk >= 0):
        tol = 1e-13
        offm = np.abs(M - np.diag(dm)) <= tol * np.sqrt(np.outer(dm, dm))
        offk = np.abs(K - np.diag(dk)) <= tol * np.sqrt(np.outer(dk, dk))
        if offm.all() and offk.all():
            order = np.argsort(dk / dm, kind="stable")
            Phi = np.zeros_like(M)
            Phi[order, np.arange(len(dm))] = 1.0 / np.sqrt(dm[order])
            return (dk / dm)[order], Phi
    try:
        lam, Phi = scipy.linalg.eigh(K, M)
    except np.linalg.LinAlgError:
        return None
    return lam, Phi


def _modal_damping(Phi: np.ndarray, C: np.ndarray, trusted: bool, rtol: float = 1e-10):
    """Diagonal of Phi^T C Phi if it is diagonal (damping proportional), else None."""
    Cm = Phi.T @ C @ Phi
    c = np.diag(Cm).copy()
    if trusted:
        return c
    off = Cm - np.diag(c)
    scale = np.sqrt(np.abs(np.outer(c, c))) + 1e-14 * (np.max(np.abs(c)) if c.size else 0.0)
    if np.all(np.abs(off) <= rtol * scale + 1e-300):
        return c
    return None


def _modal_factors(lam: np.ndarray, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """g_r(w) = 1 / (omega_r^2 - w^2 + i w c_r), shape (n_modes, n_freq)."""
    return 1.0 / (lam[:, None] - (w * w)[None, :] + 1j * w[None, :] * c[:, None])


def _oscillators(M: np.ndarray, C: np.ndarray, K: np.ndarray, rtol: float = 1e-12):
    """Split off trailing absorber dofs: masses tied to the rest by one spring and damper.

    A trailing dof j qualifies if M, C, K are symmetric, its row of M is ``m_j e_j``, and
    its rows of K and C are ``k_j (e_j - u_j)`` and ``c_j (e_j - u_j)`` with the same
    connection vector ``u_j`` on the structure (a unit vector for :func:`attach`) and no
    coupling to the other absorber dofs.

    Returns
    -------
    (n_s, m, k, c, U) with U of shape (n_s, p), or None if there are none.
    """
    n = M.shape[0]
    if not all(
        np.allclose(X, X.T, rtol=0, atol=1e-14 * max(np.max(np.abs(X)), 1e-300)) for X in (M, C, K)
    ):
        return None
    p = 0
    while p < n - 1:
        j = n - 1 - p
        kj, cj, mj = K[j, j], C[j, j], M[j, j]
        if not (mj > 0 and kj > 0 and np.count_nonzero(M[j]) == 1):
            break
        r = K[j] / kj
        if np.any(r[n - p :] != 0.0) or np.count_nonzero(r[:j]) == 0:
            break
        if cj == 0.0:
            if np.any(C[j] != 0.0):
                break
        elif not np.allclose(C[j] / cj, r, rtol=0, atol=rtol * np.max(np.abs(r))):
            break
        p += 1
    if p == 0:
        return None
    ns = n - p
    idx = np.arange(ns, n)
    m, k, c = M[idx, idx].copy(), K[idx, idx].copy(), C[idx, idx].copy()
    U = -(K[idx, :ns] / k[:, None]).T
    return ns, m, k, c, U


def _ss_modal(M, C, K, b, S, w):
    """State-space modal form, or None if its basis fails the direct-solve check."""
    n = M.shape[0]
    try:
        MiK, MiC, Mib = (np.linalg.solve(M, X) for X in (K, C, b))
    except np.linalg.LinAlgError:
        return None
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-MiK, -MiC]])
    A, (s, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    lam, V = np.linalg.eig(A)
    try:
        Vib = np.linalg.solve(V, np.concatenate([np.zeros(n), Mib]) / s)
    except np.linalg.LinAlgError:
        return None
    CV = S @ (V[:n] * s[:n, None])
    H = (CV * Vib[None, :]) @ (1.0 / (1j * w[None, :] - lam[:, None]))
    probe = np.unique(np.linspace(0, len(w) - 1, min(len(w), 3)).astype(int))
    Hd = _direct(M, C, K, b, S, w[probe])
    err = np.abs(H[:, probe] - Hd) / np.maximum(np.abs(Hd), 1e-300)
    return H if np.all(err <= 1e-9) else None


def _direct(M, C, K, b, S, w, max_bytes: int = 64 * 2**20) -> np.ndarray:
    """Direct solves of (K - w^2 M + i w C) x = b, batched over frequency; rows S x."""
    n = M.shape[0]
    rhs = b.astype(complex)[:, None]
    H = np.empty((S.shape[0], len(w)), complex)
    batch = max(1, max_bytes // (16 * n * n))
    for s in range(0, len(w), batch):
        ww = w[s : s + batch][:, None, None]
        D = K[None] - ww * ww * M[None] + 1j * ww * C[None]
        X = np.linalg.solve(D, np.broadcast_to(rhs, (len(ww), n, 1)))[:, :, 0]
        H[:, s : s + batch] = S @ X.T
    return H


def _receptance(mck: MCK, w: np.ndarray, b: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, str]:
    M, C, K = (np.asarray(a, float) for a in (mck.M, mck.C, mck.K))

    def modal():
        basis = _modal_basis(M, K)
        if basis is not None:
            lam, Phi = basis
            c = _modal_damping(Phi, C, trusted=mck.rayleigh is not None)
            if c is not None:
                return ((S @ Phi) * (b @ Phi)[None, :]) @ _modal_factors(lam, c, w)
        return None

    if mck.rayleigh is not None and (H := modal()) is not None:
        return H, "modal"
    # absorbers first: cheap to detect, and the whole model's modes would be wasted on them
    split = _oscillators(M, C, K)
    if split is not None and not np.any(b[split[0] :]):
        ns, m, k, c_a, U = split
        Ms, Cs, Ks = M[:ns, :ns], C[:ns, :ns], K[:ns, :ns]
        Cb = Cs - (U * c_a[None, :]) @ U.T  # the bare structure, absorbers removed
        Kb = Ks - (U * k[None, :]) @ U.T
        basis = _modal_basis(Ms, Kb)
        cb = None if basis is None else _modal_damping(basis[1], Cb, trusted=False)
        if cb is not None:
            H = _coupled(basis[0], basis[1], cb, m, k, c_a, U, b[:ns], S, w)
            return H, "coupled"
    if mck.rayleigh is None and (H := modal()) is not None:
        return H, "modal"
    H = _ss_modal(M, C, K, b, S, w)
    if H is not None:
        return H, "state-space"
    return _direct(M, C, K, b, S, w), "direct"


def _coupled(lam, Phi, c, m, k, c_a, U, b, S, w) -> np.ndarray:
    """Receptance of a proportionally damped structure with absorbers coupled in.

    With the structure's receptance ``H_b`` (modal sum) and the absorbers' dynamic
    stiffnesses ``Z_a = -w^2 m z / (z - w^2 m)`` (``z = k + i w c``) acting through the
    connection vectors ``U``, ``(H_b^-1 + U Z U^T)^-1 = H_b - H_b U (Z^-1 + U^T H_b U)^-1
    U^T H_b`` (Woodbury). ``Z^-1`` is used, not Z, so that an undamped absorber at its
    tuning (Z infinite) gives exactly the anti-resonance. The force into absorber a is
    ``g_a = Z_a u_a^T x``; its mass moves ``x_a = -g_a / (w^2 m_a)`` (``u_a^T x`` at w = 0).
    """
    ns = Phi.shape[0]
    p = len(m)
    G = _modal_factors(lam, c, w)  # (r, f)
    Psi = U.T @ Phi  # (p, r): modal participation of each connection
    Ss, Sa = S[:, :ns], S[:, ns:]
    Po = Ss @ Phi  # (o, r)
    pb = b @ Phi  # (r,)
    H_ob = (Po * pb) @ G  # (o, f)
    h_Ub = (Psi * pb) @ G  # (p, f)
    H_oU = np.einsum("or,ar,rf->foa", Po, Psi, G, optimize=True)  # (f, o, p)
    H_UU = np.einsum("ar,br,rf->fab", Psi, Psi, G, optimize=True)  # (f, p, p)
    w2 = w * w
    static = w2 == 0.0
    z = k[None, :] + 1j * w[:, None] * c_a[None, :]  # (f, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        Y = -(z - w2[:, None] * m[None, :]) / (w2[:, None] * m[None, :] * z)
    Y[static] = 1.0  # placeholder; the static columns are overwritten below
    g = np.linalg.solve(H_UU + Y[:, :, None] * np.eye(p)[None], h_Ub.T[:, :, None])[:, :, 0]
    g[static] = 0.0  # at w = 0 the absorbers carry no force
    H = H_ob - np.einsum("foa,fa->of", H_oU, g)
    if np.any(Sa):
        with np.errstate(divide="ignore", invalid="ignore"):
            xa = -g / (w2[:, None] * m[None, :])  # (f, p)
        if static.any():  # static: each absorber mass follows its attachment point
            xa[static] = (h_Ub[:, static]).T
        H = H + Sa @ xa.T
    return H


def receptance(
    mck: MCK,
    frequencies_hz,
    input_dof: Point,
    output_dofs: Sequence[Point],
) -> np.ndarray:
    """Receptance (displacement per force, m/N) from one force input to several outputs.

    Parameters
    ----------
    mck : the model (any damping; see the module docstring for the method chosen).
    frequencies_hz : (n_freq,) frequencies, Hz.
    input_dof : label or index of the dof the force (N) acts on (or a force distribution
        vector of length ``mck.n``).
    output_dofs : labels or indices of the response dofs (or output vectors ``s``: the
        response ``s . q``).

    Returns
    -------
    (n_out, n_freq) complex array ``H[o, f] = x_o / F_in`` at ``e^{i 2 pi f t}``.
    """
    H, _ = receptance_method(mck, frequencies_hz, input_dof, output_dofs)
    return H


def receptance_method(
    mck: MCK, frequencies_hz, input_dof: Point, output_dofs: Sequence[Point]
) -> tuple[np.ndarray, str]:
    """:func:`receptance` and the name of the method used
    (``"modal"``, ``"coupled"``, ``"state-space"`` or ``"direct"``)."""
    w = _omega(frequencies_hz)
    return _receptance(mck, w, _vector(mck, input_dof), _selection(mck, output_dofs))


def modal_coordinates(mck: MCK) -> MCK:
    """The same proportionally damped model in mass-normalised modal coordinates.

    ``q = Phi eta``: M = I, K = diag(omega_r^2), C = diag(Phi^T C Phi), dofs ``"mode1"``, ...
    An exact change of coordinates, and a well-conditioned one: the stiffness of a finely
    discretised beam spans ten or more decades and is full of cancellation, its modal form
    is diagonal. ``meta["shapes"]`` holds Phi (n_dofs, n_modes) and ``meta["physical_dofs"]``
    the original labels; a physical dof is the point vector ``meta["shapes"][i]`` (use it as
    an input, output or :func:`attach` point).

    Raises
    ------
    ValueError : if the damping is not proportional or M is singular.
    """
    M, C, K = (np.asarray(a, float) for a in (mck.M, mck.C, mck.K))
    basis = _modal_basis(M, K)
    if basis is None:
        raise ValueError("M is not positive definite")
    lam, Phi = basis
    c = _modal_damping(Phi, C, trusted=mck.rayleigh is not None)
    if c is None:
        raise ValueError("damping is not proportional: no real modal coordinates")
    meta = dict(mck.meta, shapes=Phi, physical_dofs=tuple(mck.dofs))
    dofs = tuple(f"mode{r + 1}" for r in range(len(lam)))
    if mck.rayleigh is not None:
        alpha, beta = mck.rayleigh
        return MCK(
            np.eye(len(lam)),
            alpha * np.eye(len(lam)) + beta * np.diag(lam),
            np.diag(lam),
            dofs,
            mck.rayleigh,
            meta,
        )
    return MCK(np.eye(len(lam)), np.diag(c), np.diag(lam), dofs, None, meta)


# --------------------------------------------------------------------------- responses
@dataclass(frozen=True, eq=False)
class ReceptanceResponse:
    """A frequency response from one force input to several outputs.

    Attributes
    ----------
    frequencies_hz : (n_freq,) Hz.
    response : (n_out, n_freq) complex: displacement (m/N), velocity (m/(N s)) or
        acceleration (m/(N s^2)) per force.
    input_dof, output_dofs : dof labels.
    quantity : ``"displacement"``, ``"velocity"`` or ``"acceleration"``.
    label : legend label.
    """

    frequencies_hz: np.ndarray
    response: np.ndarray
    input_dof: str
    output_dofs: tuple[str, ...]
    quantity: str = "displacement"
    label: str = ""

    @property
    def units(self) -> str:
        return _UNITS[self.quantity]

    @property
    def magnitude(self) -> np.ndarray:
        """|response|, in :attr:`units`."""
        return np.abs(self.response)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of the response relative to the force, degrees in (-180, 180]."""
        return np.degrees(np.angle(self.response))

    def plot(self, ax=None):
        """Log-magnitude against frequency; returns the matplotlib Axes."""
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(7, 4))
        for r, out in enumerate(self.output_dofs):
            name = self.label or f"{out} / F[{self.input_dof}]"
            if self.label and len(self.output_dofs) > 1:
                name = f"{self.label}: {out}"
            ax.semilogy(self.frequencies_hz, self.magnitude[r], label=name)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"|{_NAMES[self.quantity]}| ({self.units})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax

    def to_dict(self) -> dict:
        """JSON-ready form: complex values as ``[re, im]`` pairs."""
        return {
            "quantity": self.quantity,
            "units": self.units,
            "input_dof": self.input_dof,
            "output_dofs": list(self.output_dofs),
            "label": self.label,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "response": [[[float(v.real), float(v.imag)] for v in row] for row in self.response],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), allow_nan=False)


def frequency_response(
    mck: MCK,
    frequencies_hz,
    input_dof: Point,
    output_dofs: Sequence[Point],
    quantity: str = "displacement",
    label: str = "",
) -> ReceptanceResponse:
    """Frequency response for a force at ``input_dof`` (see :func:`receptance`).

    ``quantity`` ``"velocity"`` multiplies the receptance by ``i w``, ``"acceleration"``
    by ``-w^2`` (w in rad/s).
    """
    if quantity not in QUANTITIES:
        raise ValueError(f"unknown quantity {quantity!r}; choose from {', '.join(QUANTITIES)}")
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    H = receptance(mck, f, input_dof, output_dofs)
    w = TWO_PI * f
    if quantity == "velocity":
        H = H * (1j * w)[None, :]
    elif quantity == "acceleration":
        H = H * (-(w * w))[None, :]
    return ReceptanceResponse(
        f,
        H,
        _label(mck, input_dof, 0),
        tuple(_label(mck, o, i) for i, o in enumerate(output_dofs)),
        quantity,
        label,
    )
