"""The white-noise mean square (H2) of a 1-DOF host with N absorbers, with exact derivatives.

The objective ``J = pi P[0, 0]`` with ``A P + P A^T + B B^T = 0`` (see
[`absorber_opt.design.objectives.H2`][]) was a CasADi expression of the Lyapunov
equation written as one Kronecker system of ``n^2`` unknowns (``n = 2 (N + 1)`` states):
its factorisation costs ~n^6 and IPOPT differentiated through it twice (400-1000 s for
one design with N = 16). Here it is numpy, for CasADi as a `casadi.Callback`
([`h2_expression`][]), in the eigenvector basis ``A = V diag(lambda) V^-1`` where every
Lyapunov equation is diagonal (the real Schur form and LAPACK ``trsyl`` where that basis is
ill-conditioned, [`LyapunovH2`][]):

- value: O(n^3) for the eigen-decomposition, then O(n^2);
- gradient: the adjoint ``A^T Q + Q A + pi e_0 e_0^T = 0``, then
  ``dJ/dtheta_i = 2 tr(Q E_i P)``;
- Hessian, exact: one tangent ``A dP_l + dP_l A^T + E_l P + P E_l^T = 0`` per parameter,
  ``d2J/dtheta_i dtheta_l = 2 tr(Q E_i dP_l) + 2 tr(Q E_l dP_i)``. Exact, not quasi-Newton,
  so IPOPT takes the steps of the exact-Hessian solver it replaces: the same iterations and
  the same local optima of the multimodal N-absorber problem (to ~1e-11), where a
  limited-memory Hessian would take other paths.

The parameters ``theta`` are chosen so that ``A`` is affine in them,
``A = A_0 + sum_i theta_i E_i``, each ``E_i`` one or two entries of one row (so ``d2A = 0``
and the traces are cheap); the chain rule from the physical quantities
([`dimensionless_parameters`][]) is applied in numpy with the sparse Jacobian of an SX
function ([`Chained`][]). Per absorber ``j`` (host mass ``m``, stiffness ``k``,
``omega_n = sqrt(k/m)``)::

    kd_j = k_j / k,  cd_j = c_j / sqrt(k m)               (the host's row of A)
    a_j = (k_j / m_j) / omega_n^2,  b_j = (c_j / m_j) / omega_n   (the absorber's row)

and ``c0 = c / sqrt(k m)`` for the host, in the order ``theta = (c0, kd, cd, a, b)``.

Cost per IPOPT iteration: O(N^3) for the value, the gradient and the Hessian. The
Hessian's traces need no tangent: their sums over one eigen-index are resolvents
``(A + mu I)^-1`` at the acceleration rows, and for the host with its absorbers
``D(mu) = mu^2 I + mu A_vv - A_vx`` is an arrowhead matrix, inverted in closed form
(diagonal plus rank one, `_Eigen._arrowhead_traces`); with filter states (spectra)
the O(N^4) contraction over the N + 1 distinct rows remains. Measured on 2 loaded cores,
one BLAS thread (CPU per Hessian call): 1.3 ms at N = 32 and ~5 ms at N = 64, against
12 and 72 ms for the contraction; the eigen-decomposition (3 ms and 9 ms) is then the
largest part of an iteration. IPOPT needs about 27, 54, 72, 79 iterations for N = 8, 16,
32, 64 (as with the old expression; rounding can add one).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import casadi as cs
import numpy as np
import scipy.linalg
import scipy.sparse

PER_ABSORBER = 4  # kd, cd, a, b


class SingularLyapunov(ArithmeticError):
    """The Lyapunov equation has no unique solution (``A`` has eigenvalues ``l_i = -l_j``,
    e.g. an undamped system): the mean square does not exist."""


def n_parameters(n_absorbers: int) -> int:
    """Length of ``theta`` for ``n_absorbers`` absorbers.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N`` on the host.

    Returns
    -------
    int
        ``1 + 4 N``: the host's ``c0``, then ``kd``, ``cd``, ``a`` and ``b`` per absorber.
    """
    return 1 + PER_ABSORBER * n_absorbers


def dimensionless_parameters(m, c, k, ma, ca, ka) -> list:
    """``theta = (c0, kd, cd, a, b)`` (see the module docstring) from the host's mass (kg),
    damping (N s/m), stiffness (N/m) and the absorbers' masses, dampings and stiffnesses
    (sequences); numbers or CasADi symbols.

    Parameters
    ----------
    m, c, k : float or casadi.SX or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m), of equal length
        ``N``: numbers or CasADi symbols.

    Returns
    -------
    list
        The ``1 + 4 N`` dimensionless parameters in the order ``c0``, ``kd_1..kd_N``,
        ``cd_1..cd_N``, ``a_1..a_N``, ``b_1..b_N``: numbers or CasADi expressions.
    """
    skm = cs.sqrt(k * m)
    wn = cs.sqrt(k / m)
    kd = [kj / k for kj in ka]
    cd = [cj / skm for cj in ca]
    a = [kj / mj / (wn * wn) for kj, mj in zip(ka, ma, strict=True)]
    b = [cj / mj / wn for cj, mj in zip(ca, ma, strict=True)]
    return [c / skm, *kd, *cd, *a, *b]


@dataclass(frozen=True)
class Pattern:
    """The entries of every ``E_i``: parameter ``param[e]`` puts ``value[e]`` at
    ``(row[e], col[e])`` of ``A``, as [`pattern`][] returns them.

    ``A`` is dimensionless (time in ``1/omega_n``), so all entries are too. With
    ``n_e = 1 + 8 N`` entries for ``N`` absorbers and ``n = 2 (N + 1)`` states:

    Attributes
    ----------
    row : numpy.ndarray
        Row index in ``A`` of each entry, int, shape ``(n_e,)``.
    col : numpy.ndarray
        Column index in ``A`` of each entry, int, shape ``(n_e,)``.
    value : numpy.ndarray
        Coefficient (-) the entry's parameter is multiplied by, ``+1`` or ``-1``, float,
        shape ``(n_e,)``.
    param : numpy.ndarray
        Index into ``theta`` of each entry's parameter, int, shape ``(n_e,)``.
    a0 : numpy.ndarray
        ``A`` at ``theta = 0`` (the kinematic identity block and the host's own stiffness),
        shape ``(n, n)``.
    """

    row: np.ndarray
    col: np.ndarray
    value: np.ndarray
    param: np.ndarray
    a0: np.ndarray


def pattern(n_absorbers: int) -> Pattern:
    """The affine structure of ``A(theta)`` for ``n_absorbers`` absorbers.

    States ``(x_0, x_1..x_N, v_0, v_1..v_N)``; ``h = N + 1`` is the host's velocity (and
    acceleration row), ``h + j`` absorber ``j``'s.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N``.

    Returns
    -------
    Pattern
        The entries of every ``E_i`` and ``A_0`` (``2 (N + 1)`` square).
    """
    nd = n_absorbers + 1
    a0 = np.zeros((2 * nd, 2 * nd))
    a0[:nd, nd:] = np.eye(nd)
    a0[nd, 0] = -1.0  # the host's own stiffness k / k
    h = nd
    entries = [(0, h, h, -1.0)]  # c0
    for j in range(1, nd):
        i = j - 1
        kd, cd, a, b = (1 + q * n_absorbers + i for q in range(PER_ABSORBER))
        entries += [(kd, h, 0, -1.0), (kd, h, j, 1.0), (cd, h, h, -1.0), (cd, h, h + j, 1.0),
                    (a, h + j, 0, 1.0), (a, h + j, j, -1.0),
                    (b, h + j, h, 1.0), (b, h + j, h + j, -1.0)]  # fmt: skip
    p, r, c, v = (np.array(x) for x in zip(*entries, strict=True))
    return Pattern(r.astype(int), c.astype(int), v.astype(float), p.astype(int), a0)


def state_matrix(theta: np.ndarray, pat: Pattern) -> np.ndarray:
    """``A(theta) = A_0 + sum_i theta_i E_i`` (dimensionless, time in ``1/omega_n``).

    Parameters
    ----------
    theta : array_like
        The dimensionless parameters (module docstring), shape ``(1 + 4 N,)``.
    pat : Pattern
        The affine structure of ``A`` ([`pattern`][]).

    Returns
    -------
    numpy.ndarray
        The state matrix, shape ``(2 (N + 1), 2 (N + 1))``.
    """
    A = pat.a0.copy()
    np.add.at(A, (pat.row, pat.col), pat.value * np.asarray(theta)[pat.param])
    return A


def _sylvester(T: np.ndarray, C: np.ndarray, transpose: bool) -> np.ndarray:
    """``X`` with ``T X + X T^T = C`` (or ``T^T X + X T = C``), ``T`` quasi-triangular."""
    trana, tranb = ("T", "N") if transpose else ("N", "T")
    X, scale, info = scipy.linalg.lapack.dtrsyl(T, T, C, trana=trana, tranb=tranb)
    if info != 0 or not scale > 0:
        raise SingularLyapunov("singular Lyapunov equation (an undamped system?)")
    return X / scale


class LyapunovH2:
    """``J(theta) = pi P[0, 0]``, its gradient and Hessian for ``n_absorbers`` absorbers.

    In the eigenvector basis of ``A`` (``A = V diag(lambda) V^-1``) every Lyapunov equation
    is diagonal, ``X_ij = -C_ij / (lambda_i + conj(lambda_j))``: the tangent solves of the
    Hessian are then elementwise, O(n^2) each, instead of a triangular Sylvester solve each
    (LAPACK ``trsyl`` took 25 ms for the 65 of N = 16, most of a solve's time). Where the
    basis is ill-conditioned (``cond_1(V) > max_condition``: eigenvalues close to
    coalescing) the real Schur form is used instead (`_Schur`), which is stable.

    Remembers the last point, so a solver asking for the value, the gradient and the
    Hessian at one design factorises ``A`` once. Raises [`SingularLyapunov`][] where the
    mean square does not exist or is infinite (an unstable ``A``: exterior iterates of the
    penalty method), which the callbacks turn into NaN.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N`` on the 1-DOF host.
    vectors : (numpy.ndarray, numpy.ndarray), optional
        Another response's constant input vector ``b`` (shape ``(2 (N + 1),)``) and output
        rows ``C`` (shape ``(n_out, 2 (N + 1))``), as
        `absorber_opt.design.outputs.Response.lyapunov_vectors` gives them:
        ``J = pi tr(C P C^T)``. Default None: the host displacement under a force on the
        host (``J = pi P[0, 0]``, ``B = e_h``).
    """

    max_condition = 1e5  # rounding ~ eps cond(V) relative: ~2e-11 at most

    def __init__(self, n_absorbers: int, vectors: tuple | None = None):
        self.n_absorbers = n_absorbers
        # another response (absorber_opt.design.outputs): J = pi tr(C P C^T) with the
        # constant input b; the adjoint and tangents keep their form (b and C constant)
        self.b, self.C = (
            (None, None) if vectors is None else (np.asarray(v, float) for v in vectors)
        )
        self.pat = pattern(n_absorbers)
        self.size = n_parameters(n_absorbers)
        self.host_velocity = n_absorbers + 1
        # the input matrix: None for the force on the host (B = e_h); a subclass with a
        # shaping filter sets it (absorber_opt.design.spectra)
        self.B: np.ndarray | None = None
        # every E_l is one row b_l times a sparse row r_l: A's parameters enter row-wise
        self.brow = np.zeros(self.size, dtype=int)
        self.brow[self.pat.param] = self.pat.row
        self.rows, self.row_index = np.unique(self.brow, return_inverse=True)
        self.groups = [np.flatnonzero(self.row_index == g) for g in range(len(self.rows))]
        self.R = np.zeros((self.size, 2 * (n_absorbers + 1)))
        np.add.at(self.R, (self.pat.param, self.pat.col), self.pat.value)
        self._key: bytes | None = None
        self._point = None

    def sparse_rows(self):
        """The rows ``r_l`` of every ``E_l = e_{b_l} r_l^T`` (``R``) as a sparse matrix
        (at most two entries a row), for products in O(entries).

        Returns
        -------
        scipy.sparse.csr_matrix
            ``R``, shape ``(1 + 4 N, n_states)`` (dimensionless).
        """
        if getattr(self, "_sparse_R", None) is None or self._sparse_R.shape != self.R.shape:
            self._sparse_R = scipy.sparse.csr_matrix(self.R)
        return self._sparse_R

    def input_matrix(self) -> np.ndarray | None:
        """The constant input matrix B (states x inputs), or None for the force on the
        host (``B = e_h``, the fast path): a shaping filter's ``B``, or another load's
        vector ``b`` (absorber_opt.design.outputs) as one column.

        Returns
        -------
        numpy.ndarray or None
            ``B``, shape ``(n_states, n_inputs)`` (dimensionless), or None for ``B = e_h``.
        """
        if self.B is not None:
            return self.B
        return None if self.b is None else self.b[:, None]

    def _at(self, theta):
        theta = np.asarray(theta, dtype=float).ravel()
        key = theta.tobytes()
        if key != self._key:
            self._key, self._point = None, None
            A = state_matrix(theta, self.pat)
            point = _Eigen.build(A, self) if self.max_condition > 0 else None
            self._point = point if point is not None else _Schur(A, self)
            self._key = key
        return self._point

    def value(self, theta) -> float:
        """The mean square ``J = pi P[0, 0]`` (or ``pi tr(C P C^T)``) at ``theta``.

        Parameters
        ----------
        theta : array_like
            ``theta = (c0, kd, cd, a, b)`` (dimensionless, module docstring), shape
            ``(n_parameters(n_absorbers),)``.

        Returns
        -------
        float
            ``J``, dimensionless (the white-noise index of the host's response).

        Raises
        ------
        SingularLyapunov
            If the mean square does not exist or is infinite (undamped or unstable ``A``).
        """
        return self._at(theta).J

    def gradient(self, theta) -> np.ndarray:
        """``dJ/dtheta`` by the adjoint.

        Parameters
        ----------
        theta : array_like
            ``theta = (c0, kd, cd, a, b)`` (dimensionless, module docstring), shape
            ``(n_parameters(n_absorbers),)``.

        Returns
        -------
        numpy.ndarray
            ``dJ/dtheta``, shape ``(1 + 4 N,)``.

        Raises
        ------
        SingularLyapunov
            As [`value`][].
        """
        return self._at(theta).gradient()

    def hessian(self, theta) -> np.ndarray:
        """``d2J/dtheta2`` from one tangent Lyapunov solve per parameter.

        Parameters
        ----------
        theta : array_like
            ``theta = (c0, kd, cd, a, b)`` (dimensionless, module docstring), shape
            ``(n_parameters(n_absorbers),)``.

        Returns
        -------
        numpy.ndarray
            The exact, symmetric Hessian, shape ``(1 + 4 N, 1 + 4 N)``.

        Raises
        ------
        SingularLyapunov
            As [`value`][].
        """
        return self._at(theta).hessian()


def _gradient_from(PQ: np.ndarray, engine: LyapunovH2) -> np.ndarray:
    """``2 tr(Q E_i P)`` for every ``i``: the sum over ``E_i``'s entries ``(b, c)`` of
    ``E_i[b, c] (P Q)[c, b]``, given those entries of ``P Q`` (``PQ[e]`` for entry ``e``)."""
    pat = engine.pat
    return 2 * np.bincount(pat.param, pat.value * PQ, minlength=engine.size)


def _real_product(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """``Re(X @ Y)`` of complex ``X``, ``Y`` as one real product (half the work)."""
    return np.hstack([X.real, X.imag]) @ np.vstack([Y.real, -Y.imag])


def _check_stable(real_parts: np.ndarray) -> None:
    """Raise [`SingularLyapunov`][] for an unstable ``A`` (an exterior iterate of the
    penalty method, with a negative mass, stiffness or damping): its mean square is
    infinite, and the algebraic Lyapunov solution (a finite, even negative, number) is
    not it."""
    if np.max(real_parts) > 0.0:
        raise SingularLyapunov("unstable design: the mean square is infinite")


class _Eigen:
    """One design's Lyapunov solutions in the eigenvector basis (see [`LyapunovH2`][])."""

    @classmethod
    def build(cls, A: np.ndarray, engine: LyapunovH2):
        """The point, or None if the eigenvector basis is too ill-conditioned."""
        lam, V = np.linalg.eig(A)
        try:
            Vi = np.linalg.inv(V)
        except np.linalg.LinAlgError:
            return None
        if not np.linalg.norm(V, 1) * np.linalg.norm(Vi, 1) <= engine.max_condition:
            return None
        return cls(lam, V, Vi, engine, A)

    def __init__(self, lam, V, Vi, engine: LyapunovH2, A: np.ndarray | None = None):
        _check_stable(lam.real)
        self.A = A
        D = lam[:, None] + lam.conj()[None, :]
        if np.min(np.abs(D)) <= 1e-13 * max(float(np.max(np.abs(lam))), 1.0):
            raise SingularLyapunov("singular Lyapunov equation (an undamped system?)")
        self.K, self.V, self.Vi, self.engine, self.lam = 1 / D, V, Vi, engine, lam
        B = engine.input_matrix()
        if B is None:  # B = e_h: the force on the host
            beta = Vi[:, engine.host_velocity]  # V^-1 B
            self.Ph = -np.outer(beta, beta.conj()) * self.K
        else:  # an input matrix (another load, a shaping filter's inputs)
            beta = Vi @ B
            self.Ph = -(beta @ beta.conj().T) * self.K
        # A P + P A^T + B B^T = 0  <=>  P = V Ph V^H with Ph above
        if engine.C is None:
            self.w0 = V[0]  # e_0^T V
            J = math.pi * float((self.w0 @ self.Ph @ self.w0.conj()).real)
        else:
            self.W = engine.C @ V
            J = math.pi * float(np.einsum("oi,ij,oj->", self.W, self.Ph, self.W.conj()).real)
        if not math.isfinite(J):
            raise SingularLyapunov("the mean square is not finite")
        self.J = J
        self._g = self._H = None

    def gradient(self) -> np.ndarray:
        if self._g is None:
            # A^T Q + Q A + pi e0 e0^T = 0  <=>  Q = V^-H Qh V^-1 (C^T C for e0 e0^T)
            if self.engine.C is None:
                self.Qh = -math.pi * np.outer(self.w0.conj(), self.w0) * self.K.conj()
            else:
                self.Qh = -math.pi * (self.W.conj().T @ self.W) * self.K.conj()
            pat = self.engine.pat
            # (P Q)[c, b] = V[c] Ph Qh V^-1[:, b]
            left = self.V[pat.col] @ (self.Ph @ self.Qh)
            self._g = _gradient_from(
                np.einsum("ki,ik->k", left, self.Vi[:, pat.row]).real, self.engine
            )
        return self._g

    def hessian(self) -> np.ndarray:
        if self._H is None:
            self.gradient()
            arrow = self.A is not None and len(self.A) == 2 * (self.engine.n_absorbers + 1)
            M = -(self._arrowhead_traces() if arrow else self._tangent_traces()).real
            self._H = 2 * (M + M.T)
        return self._H

    def _pair_half(self) -> tuple[np.ndarray, bool]:
        """The eigen-indices to sum over, and whether the sum is to be doubled: ``A`` is
        real, its eigenvalues come in conjugate pairs, and a summand at a pair's conjugate
        is the conjugate of that at the pair, so one of each pair gives ``M / 2`` up to an
        imaginary part (discarded). With a real eigenvalue: every index, not doubled."""
        J = np.flatnonzero(self.lam.imag > 0)
        if 2 * len(J) == len(self.lam):
            return J, True
        return np.arange(len(self.lam)), False

    def _arrowhead_traces(self) -> np.ndarray:
        """``M[l, i] = tr(Q E_i dP_l)`` as `_tangent_traces`, in O(N^3) instead of
        O(N^4), for the host with its absorbers alone (no filter states).

        The sums over one eigen-index of ``K`` are resolvents:
        ``sum_j V[c, j] V^-1[j, g] K[j, k] = (A + mu_k I)^-1[c, g]`` with
        ``mu_k = conj(lambda_k)``. For an acceleration row ``g`` that column is
        ``(-x, mu_k x)`` with ``D(mu) x = e_g``, ``D(mu) = mu^2 I + mu A_vv - A_vx``:
        an arrowhead matrix (the host coupled to each absorber), whose inverse is
        ``diag(delta) + w1 w2^T / sigma``. Each trace is then a sum over one
        eigen-index: six products of (L, n/2) by (n/2, L) matrices.
        """
        eng, A, lam = self.engine, self.A, self.lam
        U = eng.n_absorbers + 1
        u = eng.row_index  # parameter -> its row (0 host, j absorber j)
        J, twice = self._pair_half()
        mu = lam[J].conj()
        Axv, Avv = A[U:, :U], A[U:, U:]
        # D(mu) = [[d0, p^T], [q, diag(d)]] per mu, and its inverse's factors
        dg = mu[:, None] ** 2 + mu[:, None] * np.diag(Avv) - np.diag(Axv)
        p = mu[:, None] * Avv[0, 1:] - Axv[0, 1:]
        q = mu[:, None] * Avv[1:, 0] - Axv[1:, 0]
        sigma = dg[:, 0] - np.sum(p * q / dg[:, 1:], axis=1)
        one = np.ones((len(mu), 1))
        delta = np.hstack([0 * one, 1 / dg[:, 1:]])
        w1 = np.hstack([one, -q / dg[:, 1:]])
        w2 = np.hstack([one, -p / dg[:, 1:]]) / sigma[:, None]
        Rs = eng.sparse_rows()
        RvJ = Rs @ self.V[:, J]  # r_i^T V, (L, m)
        Yh = Rs @ (self.V @ self.Ph[:, J])  # r_l^T V Ph, (L, m)
        Zq = self.Qh @ self.Vi[:, U:]  # V^H Q e_g, (n, U)
        Qg = (self.Vi.conj().T @ Zq).real  # Q's columns g, (n, U)
        Qxv, Qvv = Qg[:U], Qg[U:]
        Rx, Rv = eng.R[:, :U], eng.R[:, U : 2 * U]
        Zg = Zq[J][:, u]
        alpha = mu[:, None] * (w1 @ Rv.T) - w1 @ Rx.T  # (m, L)
        beta = mu.conj()[:, None] * (w1.conj() @ Qvv) - w1.conj() @ Qxv  # (m, U)
        L = eng.size
        # only real parts are needed (Re conj(a) b = Re a conj(b)): real products. The
        # terms in delta vanish on the host's row (delta_0 = 0): only absorbers' rows
        a = np.flatnonzero(u != 0)
        Ya = Yh[a] * delta[:, u[a]].T
        Rc = RvJ.T.conj()
        T = _real_product(Yh * w2[:, u].T, Zg * alpha + Rc * beta[:, u].conj())
        S = _real_product(Ya, np.hstack([mu[:, None] * Rc, Rc]))
        T[a] += S[:, :L] * Qvv[np.ix_(u[a], u)] - S[:, L:] * Qxv[np.ix_(u[a], u)]
        # and rho_k[i, u_l] is nonzero at a few (l, i) only: r_i's entries in row u_l
        for mask, scale in ((Rv.T[u[a]], mu), (-Rx.T[u[a]], None)):
            la, i = np.nonzero(mask)
            Zs = Zg[:, i] if scale is None else scale[:, None] * Zg[:, i]
            T[a[la], i] += mask[la, i] * np.einsum("kj,jk->k", Ya[la], Zs).real
        return 2 * T if twice else T

    def _tangent_traces(self) -> np.ndarray:
        """``M[l, i] = tr(Q E_i dP_l)``, without forming the tangents ``dP_l``.

        With ``E_l = e_{b_l} r_l^T``: ``V^-1 (E_l P + P E_l^T) V^-H = x_l y_l + (x_l y_l)^H``
        (``x_l = V^-1 e_{b_l}``, ``y_l = r_l^T V Ph``), the tangent in the eigen basis is
        that over ``-(lambda_j + conj(lambda_k))``, and ``M[l, i] = r_i^T V dPh_l z_i`` with
        ``z_i = Qh x_i``. Each ``x`` and ``z`` is one of the N + 1 rows' (host and absorber
        accelerations), so the sums run over those: O(L N n^2), not the O(L^2 n^2) of
        forming every ``dPh_l`` and multiplying (five times slower at N = 32).
        """
        eng, K = self.engine, self.K
        u = eng.row_index  # parameter -> its row among the distinct rows
        Rv = eng.R @ self.V  # r_l^T V, (L, n)
        Xu = self.Vi[:, eng.rows]  # V^-1 e_b per distinct row, (n, U)
        Zu = self.Qh @ Xu
        Yh = Rv @ self.Ph
        # A is real: its eigenvalues come in conjugate pairs, and each summand below at
        # the pair's conjugates (j*, k*) is the conjugate of that at (j, k): summing j over
        # one of each pair gives M / 2 up to an imaginary part (discarded), at half the
        # cost (the A1 product is most of it)
        J = np.flatnonzero(self.lam.imag > 0)
        twice = 2 * len(J) == len(self.lam)
        if not twice:  # a real eigenvalue: every j
            J = np.arange(len(self.lam))
        KJ, RvJ, XuJ = K[J], Rv[:, J], Xu[J]
        n, nu = Xu.shape
        # term x_l y_l: sum_k Yh[l,k] A1[i,u_l,k],
        # A1[i,g,k] = sum_j Rv[i,j] Xu[j,g] K[j,k] Zu[k,u_i]
        A1 = ((RvJ[:, None, :] * XuJ.T[None, :, :]) @ KJ) * Zu[:, u].T[:, None, :]
        # term (x_l y_l)^H: sum_j conj(Yh[l,j]) Rv[i,j] B2[j,u_l,u_i],
        # B2[j,g,h] = sum_k K[j,k] conj(Xu[k,g]) Zu[k,h]
        B2 = KJ @ (Xu.conj()[:, :, None] * Zu[:, None, :]).reshape(n, nu * nu)
        B2 = B2.reshape(len(J), nu, nu)
        YhJ = Yh[:, J].conj()
        M = np.empty((eng.size, eng.size), dtype=complex)
        for g, rows in enumerate(eng.groups):  # the parameters of one row
            M[rows] = Yh[rows] @ A1[:, g, :].T + YhJ[rows] @ (RvJ.T * B2[:, g, u])
        return 2 * M.real if twice else M


class _Schur:
    """One design's Lyapunov solutions on the real Schur form ``A = U T U^T``
    (Bartels-Stewart: LAPACK ``trsyl``), for an ill-conditioned eigenvector basis."""

    def __init__(self, A: np.ndarray, engine: LyapunovH2):
        self.engine = engine
        self.T, self.U = scipy.linalg.schur(A, output="real")
        _check_stable(np.diag(self.T))  # the eigenvalues' real parts (2x2 blocks too)
        B = engine.input_matrix()
        if B is None:
            u = self.U[engine.host_velocity]  # B = e_h in Schur coordinates
            self.Pt = _sylvester(self.T, -np.outer(u, u), transpose=False)
        else:
            u = self.U.T @ B
            self.Pt = _sylvester(self.T, -(u @ u.T), transpose=False)
        general = engine.C is not None
        self.Wt = engine.C @ self.U if general else self.U[:1]  # C U
        if general:
            J = math.pi * float(np.einsum("oi,ij,oj->", self.Wt, self.Pt, self.Wt))
        else:
            w = self.U[0]
            J = math.pi * float(w @ self.Pt @ w)
        if not math.isfinite(J):
            raise SingularLyapunov("the mean square is not finite")
        self.J = J
        self._g = self._H = None

    def gradient(self) -> np.ndarray:
        if self._g is None:
            T, U, pat = self.T, self.U, self.engine.pat
            ww = self.Wt.T @ self.Wt if self.engine.C is not None else np.outer(U[0], U[0])
            self.Qt = _sylvester(T, -math.pi * ww, transpose=True)
            self.P, self.Q = U @ self.Pt @ U.T, U @ self.Qt @ U.T
            pq = np.einsum("ki,ik->k", self.P[pat.col], self.Q[:, pat.row])
            self._g = _gradient_from(pq, self.engine)
        return self._g

    def hessian(self) -> np.ndarray:
        if self._H is None:
            self.gradient()
            eng, T, U = self.engine, self.T, self.U
            Ru = eng.R @ U  # r_l^T U
            X = U[eng.brow].T  # U^T e_{b_l}
            # U^T E_l P U = x_l (r_l^T P U)
            S = X.T[:, :, None] * (eng.R @ self.P @ U)[:, None, :]
            S = S + S.transpose(0, 2, 1)
            dPt = np.stack([_sylvester(T, -Sl, transpose=False) for Sl in S])
            # M[l, i] = tr(Q E_i dP_l) = r_i^T U dPt_l Qt U^T e_{b_i}
            M = np.einsum("ij,lji->li", Ru, dPt @ (self.Qt @ X))
            self._H = 2 * (M + M.T)
        return self._H


def _as_vector(x) -> np.ndarray:
    return np.asarray(x, dtype=float).ravel()


def h2_expression(m, c, k, ma, ca, ka, vectors: tuple | None = None):
    """``J`` of the host (mass kg, damping N s/m, stiffness N/m) and absorbers (masses,
    dampings, stiffnesses: sequences) as a CasADi expression (MX or numbers, not SX).

    ``vectors``: another response's constant input ``b`` and output rows ``C``
    (`absorber_opt.design.outputs.Response.lyapunov_vectors`), ``J = pi tr(C P C^T)``;
    None: the host displacement under a force.

    ``theta`` is one SX function call of the symbols it depends on, so the MX graph of
    IPOPT's Hessian stays small: built from the MX scalar operations the inputs arrive
    in it had 29 000 nodes for N = 16, whose evaluation cost as much as the numerics.

    Parameters
    ----------
    m, c, k : float or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): numbers or
        CasADi MX symbols.
    vectors : (numpy.ndarray, numpy.ndarray), optional
        Another response's constant input ``b`` and output rows ``C`` (see
        [`LyapunovH2`][]); None: the host displacement under a force.

    Returns
    -------
    casadi.MX
        ``J`` (dimensionless, 1 x 1), a call of the callback of [`casadi_h2`][]; NaN where
        the mean square does not exist.
    """
    theta = cs.vertcat(*dimensionless_parameters(m, c, k, ma, ca, ka))
    if isinstance(theta, cs.MX) and not theta.is_constant():
        symbols = cs.symvar(theta)
        phi = cs.Function("h2_theta", symbols, [theta]).expand()
        fn = chained_h2(len(ma), phi, vectors)
        if fn is not None:
            return fn(cs.vertcat(*(cs.vec(x) for x in symbols)))
        theta = phi(*symbols)  # CasADi's chain rule: slower, no callback kept
    return casadi_h2(len(ma), vectors)(theta)


#: chained callbacks kept for the session at most (one per structure and constants in
#: ``phi``: a study baking many hosts' numbers into its expressions would otherwise keep
#: one each); past it, CasADi's own chain rule on the callback of ``theta``
MAX_CHAINED = 64


def chained_h2(n_absorbers: int, phi: cs.Function, vectors: tuple | None = None):
    """``J(phi(z))`` as one CasADi callback of the symbols ``z`` that ``theta`` depends
    on, the chain rule applied in numpy ([`Chained`][]); one per structure (the same
    ``phi``), kept for the session (CasADi holds the callbacks by reference).

    Through CasADi's own chain rule (the callback of ``theta`` after an SX function of
    ``z``) IPOPT's Hessian cost a forward-over-adjoint sweep per design variable:
    28 ms a call and a 2 s build at N = 64, against 8 ms for ``d2J/dtheta2`` itself.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N``.
    phi : casadi.Function
        SX function of the symbols (any shapes, in ``z``'s order) to ``theta``
        (``1 + 4 N`` dimensionless parameters, [`dimensionless_parameters`][]).
    vectors : (numpy.ndarray, numpy.ndarray), optional
        Another response's constant input ``b`` and output rows ``C`` (see
        [`LyapunovH2`][]); None: the host displacement under a force.

    Returns
    -------
    casadi.Function or None
        ``z -> J``: input the symbols' entries stacked in one dense column, output ``J``
        (1 x 1), NaN where the mean square does not exist; None past `MAX_CHAINED`
        structures.
    """
    vkey = None if vectors is None else tuple(np.asarray(v, float).tobytes() for v in vectors)
    digest = hashlib.sha256(phi.serialize().encode()).hexdigest()
    key = ("chained", n_absorbers, vkey, digest)
    fn = _CALLBACKS.get(key)
    if fn is None:
        if sum(isinstance(k, tuple) and k[0] == "chained" for k in _CALLBACKS) >= MAX_CHAINED:
            return None
        inner = _ENGINES.get((n_absorbers, vkey))
        if inner is None:
            inner = _ENGINES[(n_absorbers, vkey)] = LyapunovH2(n_absorbers, vectors)
        engine = Chained(inner, phi)
        fn = _CALLBACKS[key] = callback(engine, f"h2_chained_{n_absorbers}_{len(_CALLBACKS)}")
    return fn


_ENGINES: dict = {}  # the engines of theta the chained callbacks share


def _buffered(fn: cs.Function, args: list, results: list):
    """A call of ``fn`` reading its inputs from the arrays ``args`` and writing its
    outputs' nonzeros into ``results`` (float arrays, kept referenced by the caller)."""
    buf, run = fn.buffer()
    for i, a in enumerate(args):
        buf.set_arg(i, memoryview(a))
    for i, r in enumerate(results):
        buf.set_res(i, memoryview(r))
    run.buffer = buf  # the buffer lives as long as its trigger
    return run


class Chained:
    """An engine of ``z`` (value, gradient, Hessian) for an engine of ``theta`` and an
    SX function ``theta = phi(z)``: ``dJ/dz = J_phi^T g``, ``d2J/dz2 = J_phi^T H J_phi
    + sum_i g_i d2 phi_i / dz2``, with ``J_phi`` and the last term sparse (each
    ``theta_i`` depends on one absorber's variables and the host's).

    Parameters
    ----------
    inner : LyapunovH2
        The engine of ``theta``.
    phi : casadi.Function
        SX function of the symbols to ``theta`` (column of ``inner.size``).
    """

    def __init__(self, inner, phi: cs.Function):
        self.inner = inner
        sizes = [phi.sparsity_in(i) for i in range(phi.n_in())]
        self.size = sum(sp.numel() for sp in sizes)
        z = cs.SX.sym("z", self.size)
        w = cs.SX.sym("w", inner.size)
        parts, at = [], 0
        for sp in sizes:  # the symbols' entries, column-major, back to their shapes
            parts.append(cs.reshape(z[at : at + sp.numel()], sp.size1(), sp.size2()))
            at += sp.numel()
        theta = phi(*parts)
        jac = cs.jacobian(theta, z)
        curv = cs.hessian(cs.dot(w, theta), z)[0]
        # J_phi's pattern is fixed: one sparse matrix whose entries CasADi writes in place
        # (its column-compressed storage is scipy's CSC); numeric calls through buffers
        # (a DM call and its conversion cost ~0.3 ms)
        sp = jac.sparsity()
        self._jac = scipy.sparse.csc_matrix(
            (np.zeros(sp.nnz()), np.array(sp.row()), np.array(sp.colind())), shape=sp.size()
        )
        self._jac_t = self._jac.T  # shares the entries
        self._z, self._w, self._theta = (
            np.zeros(self.size),
            np.zeros(inner.size),
            np.zeros(inner.size),
        )
        self._curv_rows, self._curv_cols = curv.sparsity().get_triplet()
        self._curv_nz = np.zeros(curv.nnz())
        self._phi = _buffered(
            cs.Function("phi_jac", [z], [cs.densify(theta), cs.vertcat(*jac.nonzeros())]),
            [self._z],
            [self._theta, self._jac.data],
        )
        self._curv = _buffered(
            cs.Function("phi_curv", [z, w], [cs.vertcat(*curv.nonzeros())]),
            [self._z, self._w],
            [self._curv_nz],
        )
        self._key: bytes | None = None

    def _at(self, z) -> None:
        z = np.asarray(z, dtype=float).ravel()
        key = z.tobytes()
        if key != self._key:
            self._key = None
            self._z[:] = z
            self._phi()
            self._H, self._key = None, key

    def value(self, z) -> float:
        """``J(phi(z))`` (raises as [`LyapunovH2.value`][]).

        Parameters
        ----------
        z : array_like
            The outer symbols' values, shape ``(size,)`` (the units of ``phi``'s inputs).

        Returns
        -------
        float
            The H2 value, in the inner engine's units.
        """
        self._at(z)
        return self.inner.value(self._theta)

    def gradient(self, z) -> np.ndarray:
        """``dJ/dz``.

        Parameters
        ----------
        z : array_like
            The outer symbols' values, shape ``(size,)`` (the units of ``phi``'s inputs).

        Returns
        -------
        numpy.ndarray
            The gradient, shape ``(size,)``.
        """
        self._at(z)
        return self._jac_t @ self.inner.gradient(self._theta)

    def hessian(self, z) -> np.ndarray:
        """``d2J/dz2``, remembered for the point (CasADi asks for it once per 64 design
        variables).

        Parameters
        ----------
        z : array_like
            The outer symbols' values, shape ``(size,)`` (the units of ``phi``'s inputs).

        Returns
        -------
        numpy.ndarray
            The symmetric Hessian, shape ``(size, size)``.
        """
        self._at(z)
        if self._H is None:
            g = self.inner.gradient(self._theta)
            HJ = self.inner.hessian(self._theta) @ self._jac  # dense (L, size)
            H = np.asarray(self._jac_t @ HJ)
            self._w[:] = g
            self._curv()
            H[self._curv_rows, self._curv_cols] += self._curv_nz
            self._H = (H + H.T) / 2
        return self._H


def casadi_h2(n_absorbers: int, vectors: tuple | None = None):
    """``J(theta)`` as a CasADi function (a `casadi.Callback`) with exact first and
    second derivatives, for ``n_absorbers`` absorbers; one per size, kept for the session
    (CasADi holds the callbacks by reference).

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N``.
    vectors : (numpy.ndarray, numpy.ndarray), optional
        Another response's constant input ``b`` and output rows ``C`` (see
        [`LyapunovH2`][]); None: the host displacement under a force. Each distinct pair
        gets its own callback.

    Returns
    -------
    casadi.Function
        ``theta -> J``: input a dense column of ``1 + 4 N`` dimensionless parameters,
        output ``J`` (1 x 1), NaN where the mean square does not exist.
    """
    if vectors is None:
        key, name = n_absorbers, f"h2_lyapunov_{n_absorbers}"
    else:
        key = (n_absorbers, *(np.asarray(v, float).tobytes() for v in vectors))
        name = f"h2_lyapunov_{n_absorbers}_{len(_CALLBACKS)}"
    fn = _CALLBACKS.get(key)
    if fn is None:
        engine = LyapunovH2(n_absorbers, vectors)
        fn = _CALLBACKS[key] = callback(engine, name)
    return fn


_CALLBACKS: dict = {}


class _Spec:
    """What the three callbacks of [`callback`][] share: the engine and the shapes."""

    def __init__(self, engine, data_size: int):
        self.engine = engine
        self.L = engine.size
        self.n = self.L + data_size
        self.data_size = data_size
        self.x = cs.Sparsity.dense(self.n, 1)
        self.grad = cs.Sparsity.dense(1, self.L)
        self.grad.resize(1, self.n)  # the data's columns structurally zero
        self.hess = cs.Sparsity.dense(self.L, self.L)
        self.hess.resize(self.n, self.n)

    def call(self, method: str, x, shape):
        """The engine's ``method`` at ``x``; NaN where the objective does not exist (a
        raised exception would do as well for CasADi, the call fails, but CasADi prints
        its traceback on stderr)."""
        x = _as_vector(x).copy()  # a buffer CasADi reuses: the engine may keep x
        args = (x[: self.L], x[self.L :]) if self.data_size else (x,)
        try:
            return getattr(self.engine, method)(*args)
        except SingularLyapunov:
            return np.full(shape, math.nan)


def callback(engine, name: str, data_size: int = 0):
    """A CasADi function of ``x = (phi, data)`` for an engine with ``value``, ``gradient``
    and ``hessian`` methods of ``(phi, data)`` (``phi`` of length ``engine.size``), or of
    ``phi`` alone without data.

    Its Jacobian is a gradient callback, whose Jacobian is a Hessian callback (CasADi asks
    for them when IPOPT wants derivatives). The data are constants of every expression
    they are used in: their derivative blocks are structurally zero. They share the one
    input with ``phi``: as separate inputs CasADi called the Hessian callback once per
    design variable and iteration instead of once.

    Parameters
    ----------
    engine : object
        Has ``size`` (the length of ``phi``) and ``value``, ``gradient`` and ``hessian``
        methods of ``(phi, data)`` (or of ``phi`` alone when ``data_size`` is 0) that may
        raise [`SingularLyapunov`][] where the objective does not exist.
    name : str
        The CasADi function's name (unique per engine in a session).
    data_size : int, optional
        Length of the data after ``phi`` in the one input (default 0: no data).

    Returns
    -------
    casadi.Callback
        ``x -> value`` with ``x`` a dense column of ``engine.size + data_size`` entries;
        NaN (value, gradient, Hessian) where the engine raises [`SingularLyapunov`][]. The
        caller must keep it referenced while CasADi uses it.
    """
    return _Value(name, _Spec(engine, data_size))


def _write(buffer, values) -> int:
    """Write ``values`` (their column-major nonzeros) into an output buffer of a callback.

    CasADi's numeric calls pass memory to write into (``eval_buffer``): converting the
    result to a ``DM`` instead cost 6 ms for a 257 x 257 Hessian (h2 with 64 absorbers:
    1.4 s of a 12.7 s solve), writing it 0.4 ms."""
    out = np.frombuffer(buffer, dtype=float)
    out[:] = np.asarray(values, dtype=float).ravel(order="F")
    return 0


class _Value(cs.Callback):
    def __init__(self, name, spec: _Spec):
        super().__init__()
        self.spec = spec
        self.construct(name, {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return self.spec.x

    def get_sparsity_out(self, i):
        return cs.Sparsity.dense(1, 1)

    def eval(self, arg):
        return [float(self.spec.call("value", arg[0], ()))]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        return _write(res[0], [self.spec.call("value", np.frombuffer(arg[0]), ())])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self.gradient = _Gradient(name, self.spec, opts)  # kept: CasADi holds a reference
        return self.gradient


class _Gradient(cs.Callback):
    """Inputs: x, J (nominal); output: dJ/dx (1 x n, zero on the data)."""

    def __init__(self, name, spec: _Spec, opts):
        super().__init__()
        self.spec = spec
        self.construct(name, opts)

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return self.spec.x if i == 0 else cs.Sparsity.dense(1, 1)

    def get_sparsity_out(self, i):
        return self.spec.grad

    def eval(self, arg):
        return [cs.DM(self.spec.grad, self.spec.call("gradient", arg[0], self.spec.L))]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        return _write(res[0], self.spec.call("gradient", np.frombuffer(arg[0]), self.spec.L))

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self.hessian = _Hessian(name, self.spec, opts)
        return self.hessian


class _Hessian(cs.Callback):
    """Inputs: x, J, dJ/dx (nominal); outputs: d(dJ/dx)/dx, d(dJ/dx)/dJ (zero)."""

    def __init__(self, name, spec: _Spec, opts):
        super().__init__()
        self.spec = spec
        self.construct(name, opts)

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 2

    def get_sparsity_in(self, i):
        return [self.spec.x, cs.Sparsity.dense(1, 1), self.spec.grad][i]

    def get_sparsity_out(self, i):
        return self.spec.hess if i == 0 else cs.Sparsity(self.spec.n, 1)

    def eval(self, arg):
        spec = self.spec
        H = spec.call("hessian", arg[0], (spec.L, spec.L))
        return [cs.DM(spec.hess, H.ravel(order="F")), cs.DM(cs.Sparsity(spec.n, 1))]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):  # the second output is structurally zero: no entries
        spec = self.spec
        return _write(res[0], spec.call("hessian", np.frombuffer(arg[0]), (spec.L, spec.L)))
