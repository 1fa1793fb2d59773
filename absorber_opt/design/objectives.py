"""Design objectives on the host response: ``drive``, ``hinf`` and ``h2`` (thesis §4.2.3).

All values are dimensionless, normalised by the host's static compliance ``1/k_host``:

- :class:`Drive`: ``sum_j w_j |X(f_j)| k_host / F``, the weighted dynamic amplification at
  the excitation frequencies (the thesis's objective: 1/rev and 2/rev, equal weights).
- :class:`HInf`: ``max_{f in band} |X(f)| k_host / F``, the true peak amplification over the
  band (found by refinement, not a grid sample), or over the union of several bands (e.g.
  the 1/rev and 2/rev bands of a rotor-speed range, :func:`speed_bands_hz`).
- :class:`H2`: the mean-square amplification under a white-noise force,
  ``J = (1/omega_n) integral_0^inf |X(omega) k_host|^2 d omega`` with
  ``omega_n = sqrt(k_host/m_host)`` (for a bare host with damping ratio zeta,
  ``J = pi/(4 zeta)``). Over all frequencies it is exact, from the Lyapunov equation of the
  (N+1)-DOF state space (``integral_0^inf |X|^2 d omega = pi C P C^T`` with
  ``A P + P A^T + B B^T = 0``); with a band, Gauss-Legendre quadrature of ``|X k|^2``.

Each objective has a numpy ``value(host, absorbers)`` and the symbolic pieces that the
solvers build into CasADi expressions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.response import (
    amplification,
    first_order_matrices,
    receptance_parts,
    system_matrices,
)

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Drive:
    """Weighted sum of the amplification at the excitation frequencies (Hz)."""

    frequencies_hz: tuple[float, ...]
    weights: tuple[float, ...]
    kind = "drive"

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        amp = amplification(np.array(self.frequencies_hz), host, absorbers)
        return float(np.dot(self.weights, amp))

    def symbolic(self, m, c, k, ma, ca, ka, frequencies_hz=None, weights=None):
        """CasADi (or numpy) expression; frequencies and weights may be symbols."""
        import casadi as ca_

        f = self.frequencies_hz if frequencies_hz is None else frequencies_hz
        wts = self.weights if weights is None else weights
        total = 0
        for j in range(len(self.frequencies_hz)):
            _, _, mag2 = receptance_parts(TWO_PI * f[j], m, c, k, ma, ca, ka)
            total = total + wts[j] * k * ca_.sqrt(mag2)
        return total


@dataclass(frozen=True)
class HInf:
    """Peak amplification over ``band_hz``, or over the union of the bands ``bands_hz``.

    ``grid`` points (log-spaced) per band seed the epigraph constraints; after each solve
    the true local maxima of ``|X|`` are located on the numpy twin and added, until the true
    peak is within ``rtol`` of the epigraph value.

    A multi-band objective (built by :func:`hinf` from a list of bands) keeps its disjoint,
    sorted bands in ``bands_hz`` and their envelope ``(lowest, highest)`` in ``band_hz``;
    ``bands_hz`` is empty for a single band. :attr:`intervals` gives the bands either way.
    """

    band_hz: tuple[float, float]
    grid: int = 60
    rtol: float = 1e-7
    max_rounds: int = 30
    bands_hz: tuple[tuple[float, float], ...] = ()
    kind = "hinf"

    @property
    def intervals(self) -> tuple[tuple[float, float], ...]:
        """The disjoint bands (Hz) the peak is taken over, sorted."""
        return self.bands_hz if self.bands_hz else (self.band_hz,)

    def grid_hz(self) -> np.ndarray:
        return np.concatenate([np.geomspace(lo, hi, self.grid) for lo, hi in self.intervals])

    def peaks(self, host: Host, absorbers: Sequence[Absorber]) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies (Hz) and amplifications of the local maxima of ``|X| k`` in the bands.

        A dense log grid brackets each maximum, then a bounded Brent search polishes it. A
        band's ends count when the response in that band peaks there.
        """
        out = [self._band_peaks(lo, hi, host, absorbers) for lo, hi in self.intervals]
        return np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out])

    @staticmethod
    def _band_peaks(lo: float, hi: float, host: Host, absorbers: Sequence[Absorber]):
        """:meth:`peaks` in one band ``[lo, hi]`` (Hz)."""
        f = np.geomspace(lo, hi, 4001)
        a = amplification(f, host, absorbers)
        idx = [i for i in range(1, len(f) - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]]
        fs, amps = [], []
        for i in idx:
            res = scipy.optimize.minimize_scalar(
                lambda x: -amplification(np.array([x]), host, absorbers)[0],
                bounds=(f[i - 1], f[i + 1]),
                method="bounded",
                options={"xatol": 1e-10 * f[i]},
            )
            fs.append(float(res.x))
            amps.append(float(-res.fun))
        for i in (0, len(f) - 1):
            if not fs or a[i] > max(amps):
                fs.append(float(f[i]))
                amps.append(float(a[i]))
        return np.array(fs), np.array(amps)

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        return float(self.peaks(host, absorbers)[1].max())

    def symbolic_points(self, m, c, k, ma, ca, ka, frequencies_hz) -> list:
        """Squared amplification ``(|X| k)^2`` at each frequency (Hz): epigraph constraints.

        Built once on the column of frequencies (CasADi's elementwise operations), not point
        by point: the same expressions, without a Python-level operation per point (that
        loop was most of the cost of building a solver).
        """
        import casadi as cs

        w = cs.DM(TWO_PI * np.asarray(frequencies_hz, dtype=float).reshape(-1))
        _, _, mag2 = receptance_parts(w, m, c, k, ma, ca, ka)
        return cs.vertsplit(mag2 * k * k)


@dataclass(frozen=True)
class H2:
    """Mean-square amplification under white-noise force, all frequencies or a band (Hz).

    The band form's fixed ``nodes``-point rule (8-point Gauss on equal panels) resolves a
    resonance only if its half-power width ``2 zeta f`` spans a few nodes: at h2 optima
    (absorber damping ratios ~0.1) the default 400 nodes are exact to ~1e-9, but a lightly
    damped design (e.g. the thesis's printed one, zeta 0.005, over 5-60 Hz) is evaluated
    ~1 % wrong; raise ``nodes`` to evaluate such designs.
    """

    band_hz: tuple[float, float] | None = None
    nodes: int = 400
    kind = "h2"

    def _quadrature(self) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Legendre nodes (rad/s) and weights over the band: 8-point rule on panels."""
        lo, hi = (TWO_PI * f for f in self.band_hz)
        x, w = np.polynomial.legendre.leggauss(8)
        edges = np.linspace(lo, hi, max(1, self.nodes // 8) + 1)
        half = 0.5 * np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        nodes = (mid[:, None] + half[:, None] * x).ravel()
        weights = (half[:, None] * w).ravel()
        return nodes, weights

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        wn = math.sqrt(host.stiffness / host.mass)
        if self.band_hz is None:
            # dimensionless form as in symbolic(): M/m, C/sqrt(k m), K/k; receptance k X
            m, k = host.mass, host.stiffness
            M, C, K = system_matrices(host, absorbers)
            A, B = first_order_matrices(M / m, C / math.sqrt(k * m), K / k)
            P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
            return float(math.pi * P[0, 0])
        nodes, weights = self._quadrature()
        amp = amplification(nodes / TWO_PI, host, absorbers)
        return float(np.dot(weights, amp**2) / wn)

    def symbolic(self, m, c, k, ma, ca, ka):
        """CasADi MX expression of the same value (Lyapunov equation as a linear solve)."""
        import casadi as cs

        if self.band_hz is not None:
            wn = cs.sqrt(k / m)
            nodes, weights = self._quadrature()
            # on the column of nodes at once (see HInf.symbolic_points)
            _, _, mag2 = receptance_parts(cs.DM(nodes), m, c, k, ma, ca, ka)
            return cs.dot(cs.DM(weights), mag2) * k * k / wn
        n = len(ma) + 1
        # Dimensionless (N+1)-DOF matrices (time in 1/omega_n, force in k): M/m, C/sqrt(k m),
        # K/k. Their receptance is k X, so J = pi P00 directly, and the Lyapunov system is
        # well conditioned (in SI units it loses ~8 digits to the spread of k/m and 1/m_a).
        cs_ = cs.sqrt(k * m)
        ma = [mj / m for mj in ma]
        ca = [cj / cs_ for cj in ca]
        ka = [kj / k for kj in ka]
        m, c, k = 1, c / cs_, 1
        minv = [1 / m] + [1 / mj for mj in ma]
        Kd = [[0] * n for _ in range(n)]
        Cd = [[0] * n for _ in range(n)]
        Kd[0][0], Cd[0][0] = k, c
        for j in range(1, n):
            for mat, v in ((Kd, ka[j - 1]), (Cd, ca[j - 1])):
                mat[0][0] = mat[0][0] + v
                mat[j][j] = v
                mat[0][j] = -v
                mat[j][0] = -v
        N2 = 2 * n
        A = cs.MX.zeros(N2, N2)
        for i in range(n):
            A[i, n + i] = 1
            for j in range(n):
                if not (isinstance(Kd[i][j], int) and Kd[i][j] == 0):
                    A[n + i, j] = -minv[i] * Kd[i][j]
                    A[n + i, n + j] = -minv[i] * Cd[i][j]
        BBt = cs.MX.zeros(N2, N2)
        BBt[n, n] = minv[0] ** 2
        eye = cs.MX.eye(N2)
        L = cs.kron(eye, A) + cs.kron(A, eye)
        vecP = cs.solve(L, -cs.vec(BBt))
        return math.pi * vecP[0]  # column-major vec: P[0, 0] is the first entry


Objective = Drive | HInf | H2


def drive(frequencies_hz: Sequence[float], weights: Sequence[float] | None = None) -> Drive:
    """Weighted amplification at the excitation frequencies (Hz); equal unit weights default."""
    f = tuple(float(x) for x in frequencies_hz)
    w = tuple(float(x) for x in weights) if weights is not None else (1.0,) * len(f)
    if not f or len(w) != len(f):
        raise ValueError("drive needs at least one frequency and one weight per frequency")
    return Drive(f, w)


def hinf(band_hz: tuple[float, float] | Sequence[tuple[float, float]], **options) -> HInf:
    """Peak amplification over the band (Hz), or over the union of several bands.

    ``band_hz`` is ``(low, high)`` or a sequence of such pairs, e.g.
    ``hinf([[19.0, 21.0], [38.0, 42.0]])``. Overlapping or touching bands are merged; a
    union that is one interval gives the same objective as that single band.
    """
    if all(isinstance(x, int | float | np.number) for x in band_hz):
        pairs = [band_hz]
    else:
        pairs = list(band_hz)
    bands = []
    for pair in pairs:
        lo, hi = (float(x) for x in pair)
        if not 0 < lo < hi:
            raise ValueError(f"hinf band must satisfy 0 < low < high, got {tuple(pair)}")
        bands.append((lo, hi))
    if not bands:
        raise ValueError("hinf needs at least one band")
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(bands):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    if len(merged) == 1:
        return HInf(merged[0], **options)
    return HInf((merged[0][0], merged[-1][1]), bands_hz=tuple(merged), **options)


def speed_bands_hz(
    speed_range_rpm: tuple[float, float], orders: Sequence[int]
) -> list[tuple[float, float]]:
    """Frequency bands (Hz) swept by rotor orders over a rotor-speed range (rpm).

    The band of order ``n`` is ``[n rpm_low / 60, n rpm_high / 60]``: e.g. 1200 rpm +/- 5 %
    with orders 1 and 2 gives ``[(19, 21), (38, 42)]``.
    """
    lo, hi = (float(x) for x in speed_range_rpm)
    if not 0 < lo < hi:
        raise ValueError(f"speed range must satisfy 0 < low < high, got {speed_range_rpm}")
    return [(n * lo / 60.0, n * hi / 60.0) for n in orders]


def h2(band_hz: tuple[float, float] | None = None, **options) -> H2:
    """Mean-square amplification under white noise, over all frequencies or a band (Hz)."""
    if band_hz is not None:
        lo, hi = (float(x) for x in band_hz)
        if not 0 <= lo < hi:
            raise ValueError(f"h2 band must satisfy 0 <= low < high, got {band_hz}")
        band_hz = (lo, hi)
    return H2(band_hz, **options)
