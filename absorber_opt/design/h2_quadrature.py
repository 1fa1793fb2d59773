"""The band h2 quadrature of a 1-DOF host with N absorbers, as numerics with exact derivatives.

The band objective the solvers optimise is a quadrature (see
[`absorber_opt.design.objectives.H2`][])::

    J = (1/omega_n) sum_q w_q |X(omega_q) k|^2,   X k = 1 / D(omega),

    D(omega) = 1 - omega^2 alpha + i omega beta
               - sum_j omega^2 mu_j (a_j + i omega b_j) / (a_j - omega^2 + i omega b_j)

with ``phi = (alpha, beta, mu, a, b)``: ``alpha = m/k`` (s^2), ``beta = c/k`` (s) for the
host, and per absorber ``mu_j = m_j/k`` (s^2), ``a_j = k_j/m_j`` (1/s^2),
``b_j = c_j/m_j`` (1/s); ``1/omega_n = sqrt(alpha)``. Written as CasADi SX on the column of
nodes, its Hessian's symbolic construction took most of a solve (4.0 of 4.7 s for N = 8,
~90 s for N = 16, built again at every refinement of the rule). Here one numpy pass over
the nodes gives the value, the gradient (``dD/dphi`` in closed form) and the exact Hessian
(``d2 |D|^-2 = -2 Re(conj(dD) dD + conj(D) d2D) |D|^-4 + 8 Re(conj(D) dD)^2 |D|^-6``: a sum
of three outer products over the nodes, plus 3 x 3 blocks per absorber since ``d2D``
couples only an absorber's own parameters): O(Q N^2) for Q nodes, no build.

The quadrature is kept (not the exact partial-fraction band integral with derivatives):
it is the objective the solvers optimised before, so the optima are the same, and its
refinement already makes it agree with the exact value to ``rtol``; derivatives of the
partial fractions go through eigenvalue and residue derivatives, which blow up where two
poles coalesce.

The nodes and weights are inputs of the CasADi function, as data: its derivatives are
with respect to ``phi`` only (the rule is always a numeric constant of the expression).
"""

from __future__ import annotations

import math

import numpy as np


def n_parameters(n_absorbers: int) -> int:
    """Length of ``phi`` for ``n_absorbers`` absorbers.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N`` on the host.

    Returns
    -------
    int
        ``2 + 3 N``: the host's ``alpha`` and ``beta``, then ``mu``, ``a`` and ``b`` per
        absorber.
    """
    return 2 + 3 * n_absorbers


def band_parameters(m, c, k, ma, ca, ka) -> list:
    """``phi = (alpha, beta, mu, a, b)`` (see the module docstring) from the host's mass
    (kg), damping (N s/m), stiffness (N/m) and the absorbers' masses, dampings and
    stiffnesses (sequences); numbers or CasADi symbols.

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
        The ``2 + 3 N`` parameters ``alpha = m/k`` (s^2), ``beta = c/k`` (s),
        ``mu_1..mu_N = m_j/k`` (s^2), ``a_1..a_N = k_j/m_j`` (1/s^2) and
        ``b_1..b_N = c_j/m_j`` (1/s): numbers or CasADi expressions.
    """
    mu = [mj / k for mj in ma]
    a = [kj / mj for kj, mj in zip(ka, ma, strict=True)]
    b = [cj / mj for cj, mj in zip(ca, ma, strict=True)]
    return [m / k, c / k, *mu, *a, *b]


class BandQuadrature:
    """``J(phi)`` on the rule ``(nodes rad/s, weights)``, its gradient and Hessian.

    Remembers the last point, so a solver asking for the value, the gradient and the
    Hessian at one design evaluates the nodes once.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N`` on the 1-DOF host.
    """

    def __init__(self, n_absorbers: int):
        self.n_absorbers = n_absorbers
        self.size = n_parameters(n_absorbers)
        self._key: bytes | None = None
        self._c: dict = {}

    def _at(self, phi, rule) -> dict:
        phi = np.asarray(phi, dtype=float).ravel()
        rule = np.asarray(rule, dtype=float).ravel()
        w, wq = rule[: len(rule) // 2], rule[len(rule) // 2 :]
        key = phi.tobytes() + rule.tobytes()
        if key != self._key:
            n = self.n_absorbers
            alpha, beta = phi[0], phi[1]
            mu, a, b = phi[2 : 2 + n], phi[2 + n : 2 + 2 * n], phi[2 + 2 * n :]
            w2 = w * w
            den = a[None, :] - w2[:, None] + 1j * w[:, None] * b[None, :]  # (Q, N)
            Z = (w2[:, None] * mu + (w2 * w2)[:, None] * mu / den).sum(axis=1)  # absorbers
            D = 1 - w2 * alpha + 1j * w * beta - Z
            f = 1 / (D * D.conj()).real
            s = math.sqrt(alpha)
            F = float(wq @ f)
            self._key = key
            self._c = {
                "w": w,
                "wq": wq,
                "den": den,
                "D": D,
                "f": f,
                "s": s,
                "F": F,
                "mu": mu,
                "J": s * F,
            }
        return self._c

    def value(self, phi, rule) -> float:
        """``J``; ``rule`` is the nodes (rad/s) then the weights, one vector.

        Parameters
        ----------
        phi : array_like
            ``phi = (alpha, beta, mu, a, b)`` in SI (module docstring), shape
            ``(2 + 3 N,)``.
        rule : array_like
            The quadrature's nodes (rad/s, ``(Q,)``) then its weights (rad/s, ``(Q,)``),
            one vector of ``2 Q`` entries.

        Returns
        -------
        float
            ``J = sqrt(alpha) sum_q w_q |X(omega_q) k|^2``, dimensionless.
        """
        return self._at(phi, rule)["J"]

    def _dD(self, c) -> np.ndarray:
        """``dD/dphi`` at every node, (Q, L)."""
        if "G" not in c:
            w, den, mu = c["w"], c["den"], c["mu"]
            w2 = (w * w)[:, None]
            w4 = w2 * w2
            d_a = w4 * mu / den**2
            G = np.concatenate(
                [-w2, 1j * w[:, None], -w2 - w4 / den, d_a, 1j * w[:, None] * d_a], axis=1
            )
            c["G"] = G
        return c["G"]

    def gradient(self, phi, rule) -> np.ndarray:
        """``dJ/dphi``, exact (``dD/dphi`` in closed form at every node).

        Parameters
        ----------
        phi : array_like
            ``phi = (alpha, beta, mu, a, b)`` in SI (module docstring), shape
            ``(2 + 3 N,)``.
        rule : array_like
            The quadrature's nodes (rad/s, ``(Q,)``) then its weights (rad/s, ``(Q,)``),
            one vector of ``2 Q`` entries.

        Returns
        -------
        numpy.ndarray
            ``dJ/dphi``, shape ``(2 + 3 N,)``, in the inverse units of ``phi``'s entries.
        """
        c = self._at(phi, rule)
        if "g" not in c:
            G = self._dD(c)
            R = (c["D"].conj()[:, None] * G).real  # Re(conj(D) dD)
            c["R"] = R
            dF = -2 * (c["wq"] * c["f"] ** 2) @ R
            g = c["s"] * dF
            g[0] += c["F"] / (2 * c["s"])  # 1/omega_n = sqrt(alpha)
            c["dF"] = dF
            c["g"] = g
        return c["g"]

    def hessian(self, phi, rule) -> np.ndarray:
        """``d2J/dphi2``, exact (module docstring).

        Parameters
        ----------
        phi : array_like
            ``phi = (alpha, beta, mu, a, b)`` in SI (module docstring), shape
            ``(2 + 3 N,)``.
        rule : array_like
            The quadrature's nodes (rad/s, ``(Q,)``) then its weights (rad/s, ``(Q,)``),
            one vector of ``2 Q`` entries.

        Returns
        -------
        numpy.ndarray
            The symmetric Hessian, shape ``(2 + 3 N, 2 + 3 N)``.
        """
        c = self._at(phi, rule)
        if "H" not in c:
            self.gradient(phi, rule)
            c["H"] = self._hessian(c)
        return c["H"]

    def _hessian(self, c) -> np.ndarray:
        n = self.n_absorbers
        G, R, f, wq, D = c["G"], c["R"], c["f"], c["wq"], c["D"]
        w2f2, w8f3 = wq * f**2, 8 * wq * f**3
        HF = -2 * ((G.real.T * w2f2) @ G.real + (G.imag.T * w2f2) @ G.imag)
        HF += (R.T * w8f3) @ R
        # d2D within each absorber: (mu, a), (mu, b), (a, a), (a, b), (b, b)
        w, den, mu = c["w"][:, None], c["den"], c["mu"]
        w4 = w**4
        iw = 1j * w
        pairs = {(0, 1): w4 / den**2, (0, 2): iw * w4 / den**2,
                 (1, 1): -2 * w4 * mu / den**3, (1, 2): -2 * iw * w4 * mu / den**3,
                 (2, 2): -2 * iw * iw * w4 * mu / den**3}  # fmt: skip
        j = np.arange(n)
        for (p, q), d2 in pairs.items():
            block = -2 * (w2f2 @ (D.conj()[:, None] * d2).real)  # (N,)
            ip, iq = 2 + p * n + j, 2 + q * n + j
            HF[ip, iq] += block
            if p != q:
                HF[iq, ip] += block
        s, F, dF = c["s"], c["F"], c["dF"]
        H = s * HF
        H[0, :] += dF / (2 * s)
        H[:, 0] += dF / (2 * s)
        H[0, 0] -= F / (4 * s**3)
        return H


def band_expression(m, c, k, ma, ca, ka, nodes, weights):
    """``J`` on the rule (nodes rad/s, weights: numeric) as a CasADi expression of the host
    (mass kg, damping N s/m, stiffness N/m) and absorbers (sequences); MX or numbers.

    ``phi`` is one SX function call of the symbols it depends on (see
    [`absorber_opt.design.h2_lyapunov.h2_expression`][]).

    Parameters
    ----------
    m, c, k : float or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): numbers or
        CasADi MX symbols.
    nodes : array_like
        Quadrature nodes, angular frequencies in rad/s, shape ``(Q,)``.
    weights : array_like
        Quadrature weights, rad/s, shape ``(Q,)`` (numeric constants of the expression).

    Returns
    -------
    casadi.MX
        ``J`` (dimensionless, 1 x 1), a call of a numpy callback with exact gradient and
        Hessian in ``phi``.
    """
    import casadi as cs

    nodes = np.asarray(nodes, dtype=float).ravel()
    weights = np.asarray(weights, dtype=float).ravel()
    phi = cs.vertcat(*band_parameters(m, c, k, ma, ca, ka))
    if isinstance(phi, cs.MX) and not phi.is_constant():
        symbols = cs.symvar(phi)
        phi = cs.Function("h2_band_phi", symbols, [phi]).expand()(*symbols)
    return _band_callback(len(ma), len(nodes))(cs.vertcat(phi, nodes, weights))


def _band_callback(n_absorbers: int, n_nodes: int):
    """One callback per number of absorbers and of nodes, kept for the session."""
    from absorber_opt.design.h2_lyapunov import callback

    key = (n_absorbers, n_nodes)
    fn = _CALLBACKS.get(key)
    if fn is None:
        name = f"h2_band_{n_absorbers}_{n_nodes}"
        fn = _CALLBACKS[key] = callback(BandQuadrature(n_absorbers), name, 2 * n_nodes)
    return fn


_CALLBACKS: dict = {}
