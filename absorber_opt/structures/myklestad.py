"""Myklestad transfer-matrix model of the test beam.

State vector ``z = (w, theta, M, f)``: deflection (m), slope (rad), bending moment
``M = EI w''`` (N m) and shear ``f = -EI w'''`` (N), the sign convention that gives the
station matrix ``f_R = f_L - omega^2 m_i w`` and the ``-dx`` of the field matrix
(``M_R = M_L - dx f``). Massless fields of length ``dx = L / n`` with the
influence coefficients of simple beam theory:
``w^M = dx^2 / (2 EI)``, ``w^f = dx^3 / (3 EI)``, ``theta^M = dx / EI``,
``theta^f = dx^2 / (2 EI)``.

The field matrix's row 2, column 3 entry multiplies the moment and must be the rotation per unit
moment ``theta_i^M = dx / EI``
(``theta^f`` would have the wrong units, rad/N instead of rad/(N m)).

Stations 1..n+1 at ``x = (i-1) L / n`` carry the same masses as the lumped model
([`absorber_opt.structures.lumped.station_masses`][]; the root station's mass sits on
the support and does not move), so this is the same discrete system as the lumped model,
solved by another method.

Boundary conditions: ``w_1 = 0``, ``theta_1 = M_1 / K_t``
(``theta_1 = 0`` for a rigid clamp), ``M_{n+1} = f_{n+1} = 0``, giving the 2x2 frequency
matrix ``D(omega)`` in the unknowns ``(M_1, f_1)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from absorber_opt.structures import modal
from absorber_opt.structures.beam import Beam
from absorber_opt.structures.lumped import station_masses

TWO_PI = 2.0 * np.pi


def field_matrix(beam: Beam, dx: float, bending_stiffness: complex | None = None) -> np.ndarray:
    """Field transfer matrix of a massless span of length ``dx``.

    ``bending_stiffness`` overrides ``EI`` (e.g. complex, for structural damping).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    dx : float
        Length of the span, m.
    bending_stiffness : complex, optional
        ``EI`` to use instead of the beam's, N m^2; ``None`` for ``beam.bending_stiffness``.

    Returns
    -------
    ndarray
        (4, 4) matrix carrying the state ``(w, theta, M, f)`` (m, rad, N m, N) from the left
        to the right end of the span; complex when ``bending_stiffness`` is.
    """
    EI = beam.bending_stiffness if bending_stiffness is None else bending_stiffness
    wM, wf = dx**2 / (2 * EI), dx**3 / (3 * EI)
    tM, tf = dx / EI, dx**2 / (2 * EI)
    return np.array(
        [
            [1.0, dx, wM, wf - dx * wM],
            [0.0, 1.0, tM, tf - dx * tM],
            [0.0, 0.0, 1.0, -dx],
            [0.0, 0.0, 0.0, 1.0],
        ],
        dtype=complex if np.iscomplexobj(EI) else float,
    )


def station_matrix(mass_kg, omega_rad_s) -> np.ndarray:
    """Station transfer matrix of a point mass, broadcast over ``omega``.

    ``mass_kg`` may be complex (mass-proportional damping). Shape ``omega.shape + (4, 4)``.

    Parameters
    ----------
    mass_kg : float or complex
        The point mass, kg.
    omega_rad_s : float or array_like
        Angular frequency or frequencies, rad/s.

    Returns
    -------
    ndarray
        ``omega.shape + (4, 4)``: the identity with ``-omega^2 m`` (N/m) in row ``f``,
        column ``w``, the jump of the shear across the mass.
    """
    w = np.asarray(omega_rad_s)
    m = np.asarray(mass_kg)
    T = np.zeros(w.shape + (4, 4), dtype=np.result_type(w, m, float))
    T[..., 0, 0] = T[..., 1, 1] = T[..., 2, 2] = T[..., 3, 3] = 1.0
    T[..., 3, 0] = -(w**2) * m
    return T


def transfer_matrix(
    beam: Beam,
    omega_rad_s,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
) -> np.ndarray:
    """Overall transfer matrix ``T = Ts_{n+1} prod_{i=n..1} Tf_i Ts_i``.

    Vectorised over ``omega_rad_s``. With ``rayleigh = (alpha, beta)`` the damping
    ``C = alpha M + beta K`` enters exactly as complex parameters,
    ``m -> m (1 + alpha / (i omega))`` and ``EI -> EI (1 + i omega beta)`` (and the same
    factor on ``K_t``, see [`root_flexibility`][]), which reproduces the damped lumped model.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    omega_rad_s : float or array_like
        Angular frequency or frequencies, rad/s.
    n : int
        Number of segments (massless fields of length ``L / n``).
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s; ``None`` for the undamped model.

    Returns
    -------
    ndarray
        (n_omega, 4, 4) transfer from the root state ``(w_1, theta_1, M_1, f_1)`` to the tip
        state (m, rad, N m, N), one matrix per frequency (a scalar counts as one); complex
        with damping.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, float))
    masses = np.concatenate([[0.0], station_masses(beam, n)])  # station 1 on the support
    dx = beam.length / n
    if rayleigh is None:
        Tf = np.broadcast_to(field_matrix(beam, dx), w.shape + (4, 4))
        mass_factor = np.ones_like(w)
    else:
        alpha, beta = rayleigh
        EI = beam.bending_stiffness * (1 + 1j * w * beta)
        Tf = np.stack([field_matrix(beam, dx, e) for e in EI])
        mass_factor = 1 - 1j * alpha / np.where(w == 0, np.inf, w)  # -w^2 m (1 + a/(iw))
    T = station_matrix(masses[0] * mass_factor, w)
    for m in masses[1:]:
        T = station_matrix(m * mass_factor, w) @ (Tf @ T)
    return T


def root_flexibility(beam: Beam, omega_rad_s=0.0, rayleigh=None):
    """``1 / K_t`` (rad/(N m)), 0 for a rigid clamp; complex with stiffness damping.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    omega_rad_s : float or array_like
        Angular frequency or frequencies, rad/s.
        Used only with ``rayleigh``.
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s: the root spring becomes ``K_t (1 + i omega beta)``;
        ``None`` for the undamped spring.

    Returns
    -------
    float or ndarray
        The root flexibility, rad/(N m): 0.0 for a rigid clamp, a float undamped, a complex
        array of ``omega``'s shape with ``rayleigh``.
    """
    if beam.rigid_clamp:
        return 0.0
    if rayleigh is None:
        return 1.0 / beam.root_stiffness
    return 1.0 / (beam.root_stiffness * (1 + 1j * np.asarray(omega_rad_s) * rayleigh[1]))


def frequency_matrix(beam: Beam, omega_rad_s, n: int = 10) -> np.ndarray:
    """The 2x2 frequency matrix ``D(omega)`` (rows: tip moment, tip shear; cols: M_1, f_1).

    Vectorised over ``omega_rad_s`` (undamped).

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    omega_rad_s : float or array_like
        Angular frequency or frequencies, rad/s.
    n : int
        Number of segments (massless fields of length ``L / n``).

    Returns
    -------
    ndarray
        (n_omega, 2, 2) real matrices (a scalar ``omega`` counts as one); ``D (M_1, f_1) = 0``
        at a natural frequency.
    """
    return _D(transfer_matrix(beam, omega_rad_s, n), root_flexibility(beam))


def _D(T: np.ndarray, g) -> np.ndarray:
    """``[[T32 g + T33, T34], [T42 g + T43, T44]]`` with ``g = 1/K_t`` (1-based indices)."""
    g = np.broadcast_to(np.asarray(g), T.shape[:-2])
    D = np.empty(T.shape[:-2] + (2, 2), dtype=np.result_type(T, g))
    D[..., 0, 0] = T[..., 2, 1] * g + T[..., 2, 2]
    D[..., 0, 1] = T[..., 2, 3]
    D[..., 1, 0] = T[..., 3, 1] * g + T[..., 3, 2]
    D[..., 1, 1] = T[..., 3, 3]
    return D


def frequency_determinant(beam: Beam, omega_rad_s, n: int = 10) -> np.ndarray:
    """``det D(omega)`` (real for the undamped model), vectorised.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    omega_rad_s : float or array_like
        Angular frequency or frequencies, rad/s.
    n : int
        Number of segments (massless fields of length ``L / n``).

    Returns
    -------
    ndarray
        (n_omega,) determinants (a scalar ``omega`` counts as one), zero at the natural
        frequencies; ill-conditioned for high modes (the root search uses a stable form).
    """
    D = frequency_matrix(beam, omega_rad_s, n)
    return D[..., 0, 0] * D[..., 1, 1] - D[..., 0, 1] * D[..., 1, 0]


def _stable_determinant(beam: Beam, omega_rad_s, n: int = 10) -> np.ndarray:
    """``det D(omega)`` divided by a positive, continuous factor, without cancellation.

    ``det D`` is the 2x2 minor (rows M, f) of the transfer of the two root solutions
    ``(0, 1/K_t, 1, 0)`` and ``(0, 0, 0, 1)``. Forming ``T`` first and subtracting products
    of its growing entries loses digits for high modes; instead the 4x2 pair is carried
    station by station and re-orthonormalised (QR, positive ``diag R``), which divides the
    minor by ``prod det R > 0``: same sign and zeros, used for the root search. The state
    is made dimensionless first, ``(w / L, theta, M L / EI, f L^2 / EI)``, so that the
    orthonormalisation does not drown the deflections in the forces.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, float))
    masses = station_masses(beam, n)
    L, EI = beam.length, beam.bending_stiffness
    S = np.array([1 / L, 1.0, L / EI, L * L / EI])  # z_dimensionless = S z
    Tf = S[:, None] * field_matrix(beam, L / n) / S[None, :]
    Z = np.zeros(w.shape + (4, 2))
    Z[..., 1, 0] = root_flexibility(beam) * S[1] / S[2]  # M_1 = 1/S[2]: theta_1 = M_1 / K_t
    Z[..., 2, 0] = 1.0
    Z[..., 3, 1] = 1.0
    for m in masses:  # the root station's mass does not act (w_1 = 0)
        Ts = S[:, None] * station_matrix(m, w) / S[None, :]
        Z = Ts @ (Tf @ Z)
        Q, R = np.linalg.qr(Z)
        sign = np.sign(np.diagonal(R, axis1=-2, axis2=-1))
        sign[sign == 0] = 1.0
        Z = Q * sign[..., None, :]
    return Z[..., 2, 0] * Z[..., 3, 1] - Z[..., 2, 1] * Z[..., 3, 0]


def _scale_rad_s(beam: Beam) -> float:
    """Rough fundamental (rad/s): static tip stiffness on the tip plus a quarter beam mass."""
    return float(np.sqrt(beam.static_tip_stiffness() / (beam.tip_mass + 0.25 * beam.mass)))


def _sign_changes(beam: Beam, n: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brackets on the grid ``s = sqrt(omega)`` (roots of a beam are ~evenly spaced in it)."""
    d = _stable_determinant(beam, s**2, n)
    idx = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)
    return idx, d


def natural_frequencies(beam: Beam, n: int = 10, count: int = 2) -> np.ndarray:
    """Lowest ``count`` natural frequencies, Hz, from ``det D(omega) = 0``.

    Robust root search: ``det D`` (evaluated without cancellation, see
    `_stable_determinant`) is scanned on a grid uniform in ``sqrt(omega)``, every
    sign change is bracketed and refined with Brent's method. The grid is refined until
    the number of sign changes no longer changes (no pair of close roots hidden in one
    interval) and extended until ``count`` roots are found. The discrete model has ``n``
    modes, so ``count <= n``.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (massless fields of length ``L / n``).
    count : int
        Number of lowest modes, at most ``n``.

    Returns
    -------
    ndarray
        (count,) ascending natural frequencies, Hz.

    Raises
    ------
    ValueError
        ``count > n``.
    RuntimeError
        The root search did not settle or found fewer than ``count`` roots.
    """
    if count > n:
        raise ValueError(f"the {n}-segment Myklestad model has only {n} modes, asked for {count}")
    s1 = np.sqrt(_scale_rad_s(beam))
    top = s1 * (2.0 * count + 2.0)
    step = s1 / 16.0
    for _ in range(60):
        s = np.arange(step / 2, top + step, step)
        idx, d = _sign_changes(beam, n, s)
        s_fine = np.arange(step / 4, top + step, step / 2)
        idx_fine, _ = _sign_changes(beam, n, s_fine)
        if len(idx_fine) != len(idx):
            step /= 2.0  # two roots shared a grid interval: refine
            continue
        if len(idx) >= count or len(idx) == n:
            break
        top *= 2.0
    else:
        raise RuntimeError("Myklestad root search did not settle (grid refinement exhausted)")
    f = lambda x: float(_stable_determinant(beam, x * x, n)[0])  # noqa: E731
    from scipy.optimize import brentq  # lazy: scipy.optimize costs a CLI call ~0.2 s

    roots = [brentq(f, s[i], s[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps) for i in idx]
    roots = np.array(sorted(roots))[:count]
    if len(roots) < count:
        raise RuntimeError(f"Myklestad root search found {len(roots)} of {count} modes")
    return roots**2 / TWO_PI


def station_states(beam: Beam, omega_rad_s: float, n: int = 10) -> np.ndarray:
    """States ``(w, theta, M, f)`` at stations 1..n+1 (right side) for the free vibration.

    The root unknowns are the null vector of ``D``, then the state is carried from station to
    station.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    omega_rad_s : float
        A natural frequency, rad/s (elsewhere ``D`` has no null vector and the states are
        meaningless).
    n : int
        Number of segments (massless fields of length ``L / n``).

    Returns
    -------
    ndarray
        (n + 1, 4) states ``(w, theta, M, f)`` (m, rad, N m, N) at stations 1 (the root) to
        n + 1 (the tip), of arbitrary common scale.
    """
    D = frequency_matrix(beam, omega_rad_s, n)[0]
    row = D[0] if np.abs(D[0]).sum() >= np.abs(D[1]).sum() else D[1]
    M1, f1 = row[1], -row[0]
    g = root_flexibility(beam)
    z = np.array([0.0, g * M1, M1, f1])
    masses = np.concatenate([[0.0], station_masses(beam, n)])
    Tf = field_matrix(beam, beam.length / n)
    out = [z]
    for m in masses[1:]:
        z = station_matrix(m, omega_rad_s) @ (Tf @ z)
        out.append(z)
    return np.array(out)


def mode_shapes(beam: Beam, n: int = 10, count: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Station positions ``x_i = i L / n`` (m) and deflection shapes of unit Euclidean norm, tip
    positive.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    n : int
        Number of segments (massless fields of length ``L / n``).
    count : int
        Number of lowest modes, at most ``n``.

    Returns
    -------
    x_m : ndarray
        (n,) positions of the moving stations (the root station is left out), m.
    shapes : ndarray
        (n, count) deflections there, each column of unit Euclidean norm with the tip
        entry positive (dimensionless).
    """
    freqs = natural_frequencies(beam, n, count)
    shapes = np.column_stack([station_states(beam, TWO_PI * f, n)[1:, 0] for f in freqs])
    x = beam.length * np.arange(1, n + 1) / n
    return x, modal.normalise_shape(shapes)


def tip_receptance(
    beam: Beam,
    frequencies_hz: Sequence[float] | np.ndarray,
    n: int = 10,
    rayleigh: tuple[float, float] | None = None,
) -> np.ndarray:
    """Tip displacement per tip force, m/N, complex.

    A tip force ``F`` (in the direction of ``w``) enters the tip station's shear balance,
    ``f_R = f_L - omega^2 m w - F``, so ``f_{n+1} = 0`` becomes
    ``(T42/K_t + T43) M_1 + T44 f_1 = F``, ``M_{n+1} = 0`` stays, and
    ``h = (T12/K_t + T13) M_1 / F + T14 f_1 / F``. Undamped by default; with
    ``rayleigh = (alpha, beta)`` damping enters as complex mass and stiffness (see
    [`transfer_matrix`][]), equivalent to ``C = alpha M + beta K`` of the lumped model.

    Parameters
    ----------
    beam : Beam
        The beam (SI properties; its ``damping`` is not used here).
    frequencies_hz : array_like
        (n_freq,) excitation frequencies, Hz (``omega = 2 pi f`` in rad/s).
    n : int
        Number of segments (massless fields of length ``L / n``).
    rayleigh : tuple of float, optional
        ``(alpha, beta)`` in 1/s and s; ``None`` for the undamped model.

    Returns
    -------
    ndarray
        (n_freq,) complex receptance ``w_tip / F_tip``, m/N.
    """
    w = TWO_PI * np.atleast_1d(np.asarray(frequencies_hz, float))
    T = transfer_matrix(beam, w, n, rayleigh)
    g = np.broadcast_to(np.asarray(root_flexibility(beam, w, rayleigh)), w.shape)
    D = _D(T, g)
    rhs = np.zeros(w.shape + (2,), complex)
    rhs[:, 1] = 1.0
    sol = np.linalg.solve(D, rhs[..., None])[..., 0]
    M1, f1 = sol[:, 0], sol[:, 1]
    return (T[:, 0, 1] * g + T[:, 0, 2]) * M1 + T[:, 0, 3] * f1
