"""Frequency response of a 1-DOF host carrying N parallel absorbers.

The host (mass ``m``, damping ``c``, stiffness ``k``) is loaded by a harmonic force
``F e^{i w t}``; absorber ``j`` (``m_j``, ``c_j``, ``k_j``) hangs on the host through its
spring and damper. Eliminating the absorber coordinates, each absorber acts on the host as
an apparent dynamic stiffness

    Z_j(w) = -w^2 m_j (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w),

so the host receptance is ``X/F = 1 / (k - m w^2 + i c w + sum_j Z_j)`` and absorber ``j``
moves as ``X_j = X (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w)``. For N = 2 this is the
the determinant form of the coupled equations written without the determinant.

[`dynamic_stiffness_parts`][] and [`receptance_parts`][] are written with ``+ - * /``
on real and imaginary parts only, so the same code builds CasADi expressions (CasADi has
no complex type) and evaluates numpy arrays. [`receptance`][] is the complex numpy twin,
vectorised over frequency, used for fast evaluation, plotting and the refinement of peaks.
[`system_matrices`][] gives the (N+1)-DOF matrices for direct solves and state space.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from absorber_opt.absorber import Absorber, Host


def dynamic_stiffness_parts(
    w, m, c, k, ma: Sequence, ca: Sequence, ka: Sequence, links: Sequence | None = None
):
    """Real and imaginary parts of the host's total dynamic stiffness, N/m.

    Parameters
    ----------
    w
        Angular frequency, rad/s (number, numpy array or CasADi symbol).
    m, c, k
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka
        Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): sequences of equal
        length whose entries may be numbers, arrays or CasADi symbols; ``ma`` holds the
        dynamic masses (``m + b`` for a grounded TMDI, see [`absorber_opt.devices`][]).
    links
        Per absorber ``None`` (the TMD's spring and damper) or ``(device, extra)``: a
        linked device of [`absorber_opt.devices`][] and its inertance (kg) or loss factor.
        ``None`` for all: every absorber a TMD (the TMD's own arithmetic).

    Returns
    -------
    (re, im)
        ``k - m w^2 + sum_j Re Z_j`` and ``c w + sum_j Im Z_j``.
    """
    w2 = w * w
    re = k - m * w2
    im = c * w
    for j, (mj, cj, kj) in enumerate(zip(ma, ca, ka, strict=True)):
        nr, ni = transmissibility_parts(w, w2, mj, cj, kj, None if links is None else links[j])
        re = re - w2 * mj * nr
        im = im - w2 * mj * ni
    return re, im


def transmissibility_parts(w, w2, mj, cj, kj, link=None):
    """``T_j`` as (re, im) for the TMD (``link`` None) or a linked device ``(name, extra)``:
    ``T = Y / (Y - M w^2)`` with its link ``Y`` ([`absorber_opt.devices.link_parts`][]).

    Parameters
    ----------
    w, w2
        Angular frequency (rad/s) and its square (rad^2/s^2): numbers, numpy arrays or
        CasADi symbols.
    mj, cj, kj
        The absorber's dynamic mass (kg), damping (N s/m) and stiffness (N/m).
    link : tuple, optional
        ``(device name, extra)`` of a linked device, ``extra`` its inertance (kg) or loss
        factor (-); None (the default) for the TMD's spring and damper.

    Returns
    -------
    (re, im)
        Real and imaginary parts of ``T_j``, absorber motion per host motion, -.
    """
    if link is None:
        return _transmissibility_parts(w, w2, mj, cj, kj)
    from absorber_opt.devices import link_parts

    yr, yi = link_parts(link[0], w, w2, cj, kj, link[1])
    dr = yr - mj * w2
    den = dr * dr + yi * yi
    return (yr * dr + yi * yi) / den, (yi * dr - yr * yi) / den


def _transmissibility_parts(w, w2, mj, cj, kj):
    """``T_j = (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w)`` as (re, im): absorber motion per
    host motion (the denominator is the absorber's own dynamic stiffness on a fixed base)."""
    dr = kj - mj * w2
    di = cj * w
    den = dr * dr + di * di
    return (kj * dr + di * di) / den, (di * dr - kj * di) / den


def receptance_parts(w, m, c, k, ma: Sequence, ca: Sequence, ka: Sequence, links=None):
    """Host receptance ``X/F`` (m/N) as (real, imaginary, squared magnitude).

    ``|X/F|^2 = 1/|Z|^2`` is returned directly because the objectives need it and it
    avoids a square root of a difference.

    Parameters
    ----------
    w
        Angular frequency, rad/s (number, numpy array or CasADi symbol).
    m, c, k
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka
        Per-absorber dynamic masses (kg), dampings (N s/m) and stiffnesses (N/m), as in
        [`dynamic_stiffness_parts`][].
    links
        Per absorber ``None`` or ``(device, extra)``, as in [`dynamic_stiffness_parts`][];
        None (the default) for all TMDs.

    Returns
    -------
    (re, im, abs2)
        Real and imaginary parts of ``X/F`` (m/N) and its squared magnitude (m^2/N^2), of
        the shape of ``w``.
    """
    zr, zi = dynamic_stiffness_parts(w, m, c, k, ma, ca, ka, links)
    den = zr * zr + zi * zi
    return zr / den, -zi / den, 1.0 / den


def absorber_receptance_parts(w, m, c, k, ma: Sequence, ca: Sequence, ka: Sequence, links=None):
    """Displacement per host force of each absorber mass, m/N: list of (re, im) pairs.

    Parameters
    ----------
    w
        Angular frequency, rad/s (number, numpy array or CasADi symbol).
    m, c, k
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka
        Per-absorber dynamic masses (kg), dampings (N s/m) and stiffnesses (N/m), as in
        [`dynamic_stiffness_parts`][].
    links
        Per absorber ``None`` or ``(device, extra)``, as in [`dynamic_stiffness_parts`][];
        None (the default) for all TMDs.

    Returns
    -------
    list of (re, im)
        Per absorber, the real and imaginary parts of ``X_j/F``, m/N.
    """
    xr, xi, _ = receptance_parts(w, m, c, k, ma, ca, ka, links)
    out = []
    w2 = w * w
    for j, (mj, cj, kj) in enumerate(zip(ma, ca, ka, strict=True)):
        tr, ti = transmissibility_parts(w, w2, mj, cj, kj, None if links is None else links[j])
        out.append((xr * tr - xi * ti, xr * ti + xi * tr))
    return out


def _arrays(host: Host, absorbers: Sequence[Absorber]):
    ma = np.array([a.dynamic_mass for a in absorbers], dtype=float)
    ca = np.array([a.damping for a in absorbers], dtype=float)
    ka = np.array([a.stiffness for a in absorbers], dtype=float)
    return ma, ca, ka


def receptance(
    frequency_hz, host: Host, absorbers: Sequence[Absorber] = (), *, absorber_motion: bool = False
):
    """Complex host receptance ``X/F`` in m/N at the given frequencies (Hz), numpy.

    With ``absorber_motion=True`` also returns an array ``(n_freq, N)`` of the absorber
    displacements per host force (m/N).

    Parameters
    ----------
    frequency_hz : float or array_like
        Frequencies, Hz (not rad/s), ``(n_freq,)`` or any shape.
    host : Host
        The 1-DOF host (SI units).
    absorbers : sequence of Absorber, optional
        The ``N`` absorbers on it (any device); none (the default) for the bare host.
    absorber_motion : bool, optional
        Also return the absorbers' motion (default False).

    Returns
    -------
    x : numpy.ndarray
        Complex host receptance ``X/F``, m/N, of the shape of ``frequency_hz`` (0 where an
        undamped absorber sits exactly at its tuning and blocks the host).
    xa : numpy.ndarray
        Only with ``absorber_motion``: complex absorber displacements per host force, m/N,
        ``(n_freq, N)``.
    """
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    ma, ca, ka = _arrays(host, absorbers)
    wc = w[..., None]
    if all(a.device in ("tmd", "tmdi") for a in absorbers):  # M = m + b folded in ma
        num = ka + 1j * ca * wc  # absorber spring + damper
        den = ka - ma * wc**2 + 1j * ca * wc  # absorber on a fixed base
    else:  # any device: its link Y, and Y - M w^2 on a fixed base
        num = np.stack([a.link(w) for a in absorbers], axis=-1)
        den = num - ma * wc**2
    # The sum of the absorbers' dynamic stiffnesses, not the determinant (a product of N
    # factors that overflows for ~100 absorbers). An undamped absorber exactly at its
    # tuning (den = 0) blocks the host: X = 0, and that absorber alone carries the force.
    blocked = den == 0
    t = num / np.where(blocked, 1.0, den)  # absorber motion per host motion
    zh = host.stiffness - host.mass * w**2 + 1j * host.damping * w
    z = zh - (wc**2 * ma * np.where(blocked, 0.0, t)).sum(axis=-1)
    stopped = blocked.any(axis=-1)
    x = np.where(stopped, 0.0, 1.0 / np.where(stopped, 1.0, z))
    if absorber_motion:
        xa = x[..., None] * t
        share = blocked / np.maximum(blocked.sum(axis=-1, keepdims=True), 1)
        xa = np.where(stopped[..., None], -share / np.where(blocked, num, 1.0), xa)
        return x, xa
    return x


def amplification(frequency_hz, host: Host, absorbers: Sequence[Absorber] = ()):
    """Dynamic amplification ``|X| k_host / F`` (-) at the given frequencies (Hz).

    Parameters
    ----------
    frequency_hz : float or array_like
        Frequencies, Hz (not rad/s), ``(n_freq,)`` or any shape.
    host : Host
        The 1-DOF host (SI units).
    absorbers : sequence of Absorber, optional
        The absorbers on it; none (the default) for the bare host.

    Returns
    -------
    numpy.ndarray
        Host displacement over the static displacement ``F / k_host``, -, of the shape of
        ``frequency_hz``.
    """
    return np.abs(receptance(frequency_hz, host, absorbers)) * host.stiffness


def system_matrices(host: Host, absorbers: Sequence[Absorber] = ()):
    """Mass, damping and stiffness matrices of host (DOF 0) plus absorbers (DOFs 1..N).

    A grounded TMDI's inerter is a grounded mass on its dof; a ``parallel`` inerter couples
    the masses like a spring couples the displacements. ``series`` (a massless node between
    damper and inerter) and ``hysteretic`` (a frequency-domain law) have no such matrices:
    ValueError.

    Parameters
    ----------
    host : Host
        The 1-DOF host (SI units).
    absorbers : sequence of Absorber, optional
        The ``N`` absorbers on it (``tmd``, ``tmdi`` or ``parallel``); none (the default)
        for the bare host.

    Returns
    -------
    M, C, K : numpy.ndarray
        Mass (kg), damping (N s/m) and stiffness (N/m) matrices, ``(N + 1, N + 1)``.
    """
    n = len(absorbers) + 1
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    M[0, 0], C[0, 0], K[0, 0] = host.mass, host.damping, host.stiffness
    for j, a in enumerate(absorbers, start=1):
        if a.device not in ("tmd", "tmdi", "parallel"):  # series, hysteretic, registered
            raise ValueError(f"absorber {j - 1}: a {a.device} absorber has no M, C, K form")
        M[j, j] = a.dynamic_mass
        links = ((C, a.damping), (K, a.stiffness))
        if a.device == "parallel":
            links += ((M, a.inertance),)
        for mat, v in links:
            mat[0, 0] += v
            mat[j, j] += v
            mat[0, j] -= v
            mat[j, 0] -= v
    return M, C, K


def first_order_matrices(M: np.ndarray, C: np.ndarray, K: np.ndarray):
    """First-order matrices ``z' = A z + B f`` of ``M x'' + C x' + K x = f``, ``f`` on DOF 0.

    Plain arrays for the H2 Lyapunov solve; the python-control system of a model is
    [`absorber_opt.analysis.lti.state_space`][].

    State ``z = (x, x')``; returns ``(A, B)`` with ``B`` of shape ``(2n, 1)``.

    Parameters
    ----------
    M, C, K : numpy.ndarray
        Mass (kg), damping (N s/m) and stiffness (N/m) matrices, ``(n, n)``; ``M``
        invertible.

    Returns
    -------
    A : numpy.ndarray
        State matrix ``[[0, I], [-M^-1 K, -M^-1 C]]``, ``(2n, 2n)`` (1/s^2 and 1/s blocks).
    B : numpy.ndarray
        Input matrix of a force on DOF 0, ``(2n, 1)``, 1/kg in the velocity rows.
    """
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.zeros((2 * n, 1))
    B[n:, 0] = Minv[:, 0]
    return A, B
