"""Identification from measurements: damping, mode shapes, calibration, model updating, MAC.

Classical experimental techniques, plus the model-updating tool used to fill in parameters
a source does not state (e.g. a test beam's tip mass):

- [`rayleigh_fit`][]: Rayleigh coefficients from modal damping ratios
  (defined in [`absorber_opt.damping`][], re-exported here);
- [`half_power_damping`][]: modal damping ratios from FRF peaks, 3 dB method;
- [`mode_shapes_from_frf`][]: real mode shapes from an FRF column at its peaks;
- [`static_calibration`][]: EI and K_t from static deflections (A.1-1 to A.1-4);
- [`fit_parameter`][]: one scalar model parameter fitted to target natural frequencies;
- [`mac`][]: modal assurance criterion.

Frequencies are in Hz at the interfaces and in rad/s inside.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

# re-exported: Rayleigh damping lives in the core, where model files and limits reach it
from absorber_opt.damping import rayleigh_damping_ratios, rayleigh_fit  # noqa: F401

TWO_PI = 2.0 * np.pi


# --------------------------------------------------------------------------- half-power damping
def _parabolic_peak(x: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Vertex of the parabola through samples ``i-1, i, i+1`` (uniform or not)."""
    if i <= 0 or i >= len(x) - 1:
        return float(x[i]), float(y[i])
    coeff = np.polyfit(x[i - 1 : i + 2] - x[i], y[i - 1 : i + 2], 2)
    if coeff[0] >= 0:  # not a maximum (flat top): keep the sample
        return float(x[i]), float(y[i])
    dx = -coeff[1] / (2 * coeff[0])
    dx = float(np.clip(dx, x[i - 1] - x[i], x[i + 1] - x[i]))
    return float(x[i] + dx), float(np.polyval(coeff, dx))


def _crossing(x: np.ndarray, y: np.ndarray, i: int, level: float, step: int) -> float:
    """First ``x`` where ``y`` falls below ``level`` walking from sample ``i`` by ``step``."""
    j = i
    while 0 <= j + step < len(x) and y[j + step] >= level:
        j += step
    k = j + step
    if not 0 <= k < len(x):
        raise ValueError(
            f"the half-power point of the peak at {x[i]:.6g} Hz lies outside the "
            "frequency range: extend the range or refine the sampling"
        )
    # linear interpolation between the last sample above and the first below the level
    return float(x[j] + (level - y[j]) * (x[k] - x[j]) / (y[k] - y[j]))


def half_power_damping(
    frequencies_hz: Sequence[float],
    frf: Sequence[complex],
    peaks_hz: Sequence[float] | None = None,
    *,
    max_peaks: int | None = None,
    min_prominence: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Modal damping ratios from the resonance peaks of an FRF (3 dB method).

    At each peak of ``|H|`` the frequencies ``f_a < f_d < f_b`` with
    ``|H(f_a)| = |H(f_b)| = |H(f_d)| / sqrt(2)`` give
    ``zeta = (f_b - f_a) / (2 f_d)``. The peak is refined by a parabola through the
    three highest samples and the crossings by linear interpolation between samples.

    The method itself is approximate: for a single mode (receptance) its relative error
    is of order ``zeta^2``, and a neighbouring mode adds an error of the order of its
    contribution to ``|H|`` at the peak; both are negligible for light damping and well
    separated modes.

    Parameters
    ----------
    frequencies_hz
        (n_freq,) increasing sampling frequencies, Hz
    frf
        (n_freq,) complex (or magnitude) frequency response at those frequencies
    peaks_hz
        approximate peak frequencies, Hz; each is moved to the largest sample
        within the neighbouring samples' span. Default: every local maximum of ``|H|``
        whose prominence is at least ``min_prominence`` times its height.
    max_peaks
        keep only the lowest ``max_peaks`` peaks
    min_prominence
        relative prominence for automatic peak detection, -

    Returns
    -------
    peak_frequencies_hz
        (n_peaks,) frequencies of the peaks of ``|H|``, Hz
    damping_ratios
        (n_peaks,) -
    """
    f = np.asarray(frequencies_hz, dtype=float)
    mag = np.abs(np.asarray(frf))
    if f.ndim != 1 or mag.shape != f.shape or f.size < 3:
        raise ValueError("frequencies_hz and frf must be 1-D of equal length >= 3")
    if np.any(np.diff(f) <= 0):
        raise ValueError("frequencies_hz must be strictly increasing")
    if peaks_hz is None:
        from scipy.signal import find_peaks  # lazy: scipy.signal pulls in scipy.stats

        idx, props = find_peaks(mag, prominence=0.0)
        keep = props["prominences"] >= min_prominence * mag[idx]
        idx = idx[keep]
    else:
        idx = []
        for p in np.atleast_1d(peaks_hz):
            i = int(np.argmin(np.abs(f - p)))
            # climb to the local maximum nearest to the guess
            while i + 1 < f.size and mag[i + 1] > mag[i]:
                i += 1
            while i > 0 and mag[i - 1] > mag[i]:
                i -= 1
            idx.append(i)
        idx = np.array(sorted(set(idx)), dtype=int)
    if max_peaks is not None:
        idx = idx[:max_peaks]
    peak_f, zeta = [], []
    for i in idx:
        fd, hd = _parabolic_peak(f, mag, int(i))
        level = hd / np.sqrt(2.0)
        fa = _crossing(f, mag, int(i), level, -1)
        fb = _crossing(f, mag, int(i), level, +1)
        peak_f.append(fd)
        zeta.append((fb - fa) / (2.0 * fd))
    return np.array(peak_f), np.array(zeta)


# --------------------------------------------------------------------------- mode shapes
def mode_shapes_from_frf(
    frequencies_hz: Sequence[float],
    frf_column: np.ndarray,
    peak_hz: Sequence[float] | float,
) -> np.ndarray:
    """Real mode shapes from one column of the FRF matrix, read at the resonance peaks.

    Near the l-th resonance the column ``H_k`` (response at every point to a force at
    point k) is dominated by the l-th mode: the receptance of a lightly
    damped mode is in quadrature with the force there, so its imaginary part is
    proportional to the mode shape. It is normalised (unit Euclidean norm,
    tip, i.e. the last point, positive) by
    [`absorber_opt.structures.modal.normalise_shape`][].

    Parameters
    ----------
    frequencies_hz
        (n_freq,) increasing, Hz
    frf_column
        (n_points, n_freq) complex receptances of every point to one force
    peak_hz
        peak (natural) frequencies, Hz; the FRF is interpolated linearly there

    Returns
    -------
    (n_points, n_peaks) real normalised shapes, one mode per column
    """
    from absorber_opt.structures.modal import normalise_shape

    f = np.asarray(frequencies_hz, dtype=float)
    H = np.atleast_2d(np.asarray(frf_column))
    if H.shape[1] != f.size:
        raise ValueError("frf_column must have shape (n_points, len(frequencies_hz))")
    peaks = np.atleast_1d(np.asarray(peak_hz, dtype=float))
    shapes = np.empty((H.shape[0], peaks.size))
    for j, p in enumerate(peaks):
        quad = np.array([np.interp(p, f, row.imag) for row in H])
        shapes[:, j] = normalise_shape(quad)
    return shapes


# --------------------------------------------------------------------------- static calibration
@dataclass(frozen=True)
class StaticCalibration:
    """Result of [`static_calibration`][].

    Attributes
    ----------
    bending_stiffness : float
        Effective bending stiffness EI of the beam, N m^2.
    root_stiffness : float
        Torsional stiffness K_t of the clamp (root spring), N m/rad.
    residuals_m : ndarray
        (n_loads, n_points) measured minus fitted deflections, m.
    """

    bending_stiffness: float
    root_stiffness: float
    residuals_m: np.ndarray


def static_regressors(load_position_m: float, measure_positions_m: Sequence[float]) -> np.ndarray:
    """Static deflections per unit force, split by compliance (the columns of [S], A.1-3).

    For a unit force at ``a`` on a cantilever with a torsional root spring, the
    deflection at ``x`` (along the force) is ``s_EI(x) / EI + s_Kt(x) / K_t`` with
    ``s_EI = min(x,a)^2 (3 max(x,a) - min(x,a)) / 6`` (A.1-1, A.2-2) and
    ``s_Kt = a x`` (A.1-2, A.2-3).

    Parameters
    ----------
    load_position_m : float
        Distance ``a`` of the unit force from the clamp, m.
    measure_positions_m : sequence of float
        (n_points,) distances ``x`` of the measuring points from the clamp, m.

    Returns
    -------
    (n_points, 2) array
        ``[s_EI (m^3), s_Kt (m^2)]``
    """
    x = np.asarray(measure_positions_m, dtype=float)
    a = float(load_position_m)
    lo, hi = np.minimum(x, a), np.maximum(x, a)
    return np.column_stack([lo**2 * (3 * hi - lo) / 6.0, a * x])


def static_calibration(
    load_positions_m: Sequence[float],
    forces_N: Sequence[float],
    measure_positions_m: Sequence[float],
    deflections_m: np.ndarray,
) -> StaticCalibration:
    """Effective EI and clamp stiffness K_t from static deflections.

     Each load case ``i`` applies force ``forces_N[i]`` at ``load_positions_m[i]``; the
     deflections (positive along the force) are measured at ``measure_positions_m``.
     Beam theory gives ``w = [S] z`` with the compliances ``z = [1/EI, 1/K_t]``
    , solved by linear least
     squares. Two load cases and two measuring points suffice.

     Parameters
     ----------
     load_positions_m
         (n_loads,) distances of the loads from the clamp, m
     forces_N
         (n_loads,) load magnitudes, N
     measure_positions_m
         (n_points,) distances of the measuring points from the clamp, m
     deflections_m
         (n_loads, n_points) measured deflections, m

     Returns
     -------
     [`StaticCalibration`][]
    """
    a = np.atleast_1d(np.asarray(load_positions_m, dtype=float))
    F = np.atleast_1d(np.asarray(forces_N, dtype=float))
    w = np.atleast_2d(np.asarray(deflections_m, dtype=float))
    x = np.atleast_1d(np.asarray(measure_positions_m, dtype=float))
    if a.shape != F.shape or w.shape != (a.size, x.size):
        raise ValueError("deflections_m must have shape (n_loads, n_points)")
    S = np.vstack([Fi * static_regressors(ai, x) for ai, Fi in zip(a, F, strict=True)])
    if np.linalg.matrix_rank(S) < 2:
        raise ValueError("the load cases cannot separate EI from K_t (rank-deficient [S])")
    z, *_ = np.linalg.lstsq(S, w.ravel(), rcond=None)
    if np.any(z <= 0):
        raise ValueError(f"the fit gives non-positive compliances {z}: check the signs")
    residuals = (w.ravel() - S @ z).reshape(w.shape)
    return StaticCalibration(float(1.0 / z[0]), float(1.0 / z[1]), residuals)


# --------------------------------------------------------------------------- model updating
@dataclass(frozen=True)
class FitResult:
    """Result of [`fit_parameter`][].

    Attributes
    ----------
    value : float
        The fitted parameter, in the unit ``predict`` takes.
    predicted_hz : ndarray
        (n,) natural frequencies predicted at ``value``, Hz.
    residuals_hz : ndarray
        (n,) predicted minus target frequencies, Hz.
    relative_residuals : ndarray
        (n,) residuals over targets (unweighted), -.
    success : bool
        Whether the optimiser (``scipy.optimize.least_squares``) converged.
    message : str
        The optimiser's message.
    """

    value: float
    predicted_hz: np.ndarray
    residuals_hz: np.ndarray
    relative_residuals: np.ndarray
    success: bool
    message: str


def fit_parameter(
    predict: Callable[[float], Sequence[float]],
    targets_hz: Sequence[float],
    bounds: tuple[float, float],
    weights: Sequence[float] | None = None,
    *,
    x0: float | None = None,
) -> FitResult:
    """Fit one scalar model parameter so that predicted natural frequencies match targets.

    Minimises ``sum_i (w_i (f_i(p) - t_i) / t_i)^2`` over ``lo <= p <= hi`` by bounded
    least squares (``scipy.optimize.least_squares``, trust-region reflective, from a
    start chosen by a coarse scan of the interval unless ``x0`` is given). Relative
    residuals put modes of different frequency on an equal footing.

    Parameters
    ----------
    predict
        ``p -> (n,) natural frequencies, Hz``
    targets_hz
        (n,) target frequencies, Hz
    bounds
        ``(lo, hi)``, the admissible range of the parameter
    weights
        (n,) non-negative weights; default all 1 (a zero weight ignores a target)
    x0
        starting value; default the best of a 9-point scan of ``bounds``

    Returns
    -------
    [`FitResult`][]
    """
    t = np.asarray(targets_hz, dtype=float)
    w = np.ones_like(t) if weights is None else np.asarray(weights, dtype=float)
    lo, hi = map(float, bounds)
    if not lo < hi:
        raise ValueError(f"bounds must be increasing, got {bounds}")
    if w.shape != t.shape or np.any(w < 0) or not np.any(w > 0):
        raise ValueError("weights must be non-negative, one per target, not all zero")

    def predicted(p: float) -> np.ndarray:
        y = np.asarray(predict(float(p)), dtype=float)
        if y.shape != t.shape:
            raise ValueError(f"predict returned {y.shape[0]} values for {t.size} targets")
        return y

    def residual(p: np.ndarray) -> np.ndarray:
        return w * (predicted(p[0]) - t) / t

    if x0 is None:
        grid = np.linspace(lo, hi, 9)
        x0 = float(grid[np.argmin([np.sum(residual(np.array([g])) ** 2) for g in grid])])
    from scipy.optimize import least_squares  # lazy: every CLI call would pay for it

    sol = least_squares(
        residual, [np.clip(x0, lo, hi)], bounds=([lo], [hi]), xtol=1e-12, ftol=1e-14, gtol=1e-14
    )
    value = float(sol.x[0])
    y = predicted(value)
    return FitResult(value, y, y - t, (y - t) / t, bool(sol.success), str(sol.message))


# --------------------------------------------------------------------------- correlation
def mac(phi_a: np.ndarray, phi_b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between two sets of mode shapes.

    Parameters
    ----------
    phi_a, phi_b
        (n_points, n_a) and (n_points, n_b) arrays, real or complex; one
        mode per column, sampled at the same points.

    Returns
    -------
    (n_a, n_b) array,
        ``|a^H b|^2 / ((a^H a)(b^H b))``: 1 for parallel shapes, 0 for orthogonal ones.
    """
    a = np.atleast_2d(np.asarray(phi_a).T).T
    b = np.atleast_2d(np.asarray(phi_b).T).T
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / den
