"""Spectrum-weighted h2: the mean square of the host under a force (or of another response
under a force or a base acceleration, "Outputs" below) of a given PSD.

The objective generalises [`H2`][] (white noise,
``S = 1``) to a force PSD ``S(omega)`` (dimensionless, relative to the white-noise level of
``h2``; a table's own units carry through)::

    J = (1/omega_n) integral_0^inf |X(omega) k_host|^2 S(omega) d omega

(for a one-sided force PSD ``S_F`` in N^2/Hz the displacement variance is
``sigma_x^2 = omega_n J / (2 pi k_host^2)``). Which forms are exact, and how:

- **rational spectra, exact by Lyapunov** (`RationalSpectrum`): a sum of independent
  second-order components, each white noise through a shaping filter whose output PSD is the
  component: Kanai-Tajimi (`kanai_tajimi`, ``omega_g``, ``zeta_g``) and narrow-band
  rotor harmonics (`rotor_harmonics`: band-pass filters centred on the harmonics,
  whose half-power width is exactly the given spread). The structure's state space is
  augmented with the filters; ``J = pi P[0, 0]`` of the augmented Lyapunov equation, solved
  by the engine of [`h2_lyapunov`][] (adjoint gradient, exact Hessian)
  with the filters' constants as data (`ShapedLyapunovH2`);
- **piecewise-linear spectra, by quadrature** (`TableSpectrum`: a table, e.g. from a
  file, `read_spectrum`; a band-limited white noise is the table of two equal values,
  `band_white`): the value is exact, by partial fractions with the linear weight on
  each panel (`weighted_band_integral`); the form the solvers optimise is a
  Gauss-Legendre quadrature on panels split at the table's breakpoints and graded to the
  poles, refined like today's band ``h2`` until it agrees with the exact value to ``rtol``.
  A Butterworth band-pass "approximation" of a band-limited noise would not be exact, so
  none is used.

Outputs. Every response the 1-DOF ``h2`` measures (`absorber_opt.design.outputs`: a
displacement, velocity or acceleration of the host or an absorber, a stroke, the force to
ground; under a force or a base acceleration, relative or absolute motion) is exact under a
rational spectrum too, as a weighted sum of Lyapunov solves of the augmented system with
constant ``B`` and ``C`` ([`shaped_terms`][]), so the adjoint and the exact Hessian hold.
Each filter's load ``u = alpha y + beta y'`` is strictly proper (``S ~ nu^-2`` at high
frequency), so every relative output is finite, the acceleration too, whose own
feedthrough from the load (``u / m`` on the host under a force, ``-u`` under a base
acceleration) would put a design-dependent row ``e_h^T A`` into ``C``: it is computed
instead as the velocity state under the load's derivative ``u' = (i nu) u``, which is not
strictly proper (for Kanai-Tajimi and the band-pass alike: the feedthrough
``beta sqrt(level)`` of [`augment`][] with ``shift = 1``) and enters ``B``. Absolute motion
adds the support's own ``(i nu)^(n - 2) u`` through the filter states ([`ground_row`][]):
the acceleration ``u``; the velocity ``beta y``, a state only for band-pass components
(``S ~ nu^2`` at 0 Hz); the displacement never. Those two, the absolute displacement
(``S / nu^4``) and the absolute velocity under Kanai-Tajimi (``S / nu^2``, ``S(0) > 0``),
diverge at 0 Hz and are refused in one line ([`finite_reason`][]). The transmitted force
``x_0 + c0 v_0`` is three solves by polarisation in the host's damping ``c0``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as cs
import numpy as np
import scipy.linalg

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.h2_lyapunov import (
    LyapunovH2,
    Pattern,
    _Eigen,
    _Schur,
    callback,
    dimensionless_parameters,
    state_matrix,
)
from absorber_opt.design.objectives import (
    H2,
    TWO_PI,
    _Exact,
    amplification,
    dimensionless_state_space,
    gauss_panels,
    pole_following_edges,
)
from absorber_opt.design.outputs import ORDER, Response
from absorber_opt.errors import InputError

#: component shapes: "kt" Kanai-Tajimi (low-pass with a resonance, S(0) = level),
#: "bp" band-pass (S(omega_0) = level, zero at 0 and infinity)
SHAPES = ("kt", "bp")
DATA_PER_COMPONENT = 3  # nu_0 = omega_0/omega_n, zeta, level


@dataclass(frozen=True)
class RationalSpectrum:
    """A sum of independent second-order spectra, each white noise through a shaping
    filter ([`kanai_tajimi`][], [`rotor_harmonics`][] build them).

    Parameters
    ----------
    components : tuple of (str, float, float, float)
        One ``(shape, f0_hz, zeta, level)`` per component: ``shape`` one of `SHAPES`
        (``"kt"`` Kanai-Tajimi, ``"bp"`` band-pass), ``f0_hz`` the filter's natural
        (centre) frequency, Hz, ``zeta`` its damping ratio (-) and ``level`` the PSD
        relative to the white-noise level of ``h2`` (-): ``S(0)`` for ``"kt"``, ``S`` at
        ``f0_hz`` for ``"bp"``.
    """

    components: tuple[tuple[str, float, float, float], ...]

    @property
    def shapes(self) -> tuple[str, ...]:
        return tuple(c[0] for c in self.components)

    def psd(self, frequency_hz) -> np.ndarray:
        """``S`` at the frequencies (Hz).

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies, Hz: a number or an array of any shape.

        Returns
        -------
        numpy.ndarray
            The sum of the components' PSDs, dimensionless (relative to the white-noise
            level of ``h2``), the shape of ``frequency_hz``.
        """
        f = np.asarray(frequency_hz, dtype=float)
        out = np.zeros_like(f)
        for shape, f0, zeta, level in self.components:
            r2, d = (f / f0) ** 2, (2 * zeta * f / f0) ** 2
            num = (1 + d) if shape == "kt" else d
            out = out + level * num / ((1 - r2) ** 2 + d)
        return out

    def data(self, omega_n) -> list:
        """The filters' constants for a host of natural frequency ``omega_n`` (rad/s; a
        number or a CasADi symbol): ``(nu_0, zeta, level)`` per component.

        Parameters
        ----------
        omega_n : float or casadi.SX or casadi.MX
            The host's natural frequency ``sqrt(k/m)``, rad/s.

        Returns
        -------
        list
            ``3 n_components`` entries: per component ``nu_0 = 2 pi f0 / omega_n`` (-), its
            damping ratio ``zeta`` (-) and its ``level`` (-); numbers or CasADi expressions.
        """
        out = []
        for _, f0, zeta, level in self.components:
            out += [TWO_PI * f0 / omega_n, zeta, level]
        return out


def kanai_tajimi(f_g_hz: float, zeta_g: float, level: float = 1.0) -> RationalSpectrum:
    """Kanai-Tajimi PSD ``level (w_g^4 + 4 z^2 w_g^2 w^2) / ((w_g^2 - w^2)^2 + 4 z^2 w_g^2 w^2)``
    (``w_g = 2 pi f_g_hz``, ``z = zeta_g``): white noise filtered by a damped oscillator.

    Parameters
    ----------
    f_g_hz : float
        The filter's (ground's) natural frequency ``f_g``, Hz, > 0.
    zeta_g : float
        The filter's damping ratio (-), > 0.
    level : float, optional
        ``S(0)``, relative to the white-noise level (default 1).

    Returns
    -------
    RationalSpectrum
        One ``"kt"`` component.

    Raises
    ------
    ValueError
        If a value is not finite and positive.
    """
    _positive(f_g_hz=f_g_hz, zeta_g=zeta_g, level=level)
    return RationalSpectrum((("kt", float(f_g_hz), float(zeta_g), float(level)),))


def rotor_harmonics(
    frequencies_hz: Sequence[float], spread_hz: float | Sequence[float], levels=None
) -> RationalSpectrum:
    """Narrow-band peaks at rotor harmonics: one band-pass component per frequency (Hz),
    peak ``level`` there and half-power width ``spread_hz`` (Hz; exact for the second-order
    band-pass, ``zeta = spread / (2 f0)``).

    Parameters
    ----------
    frequencies_hz : sequence of float
        The harmonics' centre frequencies, Hz, each > 0.
    spread_hz : float or sequence of float
        Half-power width of each peak, Hz: one for all, or one per frequency.
    levels : sequence of float, optional
        Peak PSD of each component at its centre, relative to the white-noise level
        (default 1 each).

    Returns
    -------
    RationalSpectrum
        One ``"bp"`` component per frequency.

    Raises
    ------
    ValueError
        If no frequency is given, the spreads or levels do not match the frequencies in
        number, or a value is not finite and positive.
    """
    f = [float(x) for x in frequencies_hz]
    spreads = [float(spread_hz)] * len(f) if np.isscalar(spread_hz) else list(spread_hz)
    lv = [1.0] * len(f) if levels is None else [float(x) for x in levels]
    if not f or len(spreads) != len(f) or len(lv) != len(f):
        raise ValueError("rotor_harmonics needs a spread and a level per frequency")
    comps = []
    for fj, sj, lj in zip(f, spreads, lv, strict=True):
        _positive(frequency_hz=fj, spread_hz=sj, level=lj)
        comps.append(("bp", fj, sj / (2 * fj), lj))
    return RationalSpectrum(tuple(comps))


def _positive(**values) -> None:
    for name, v in values.items():
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {v}")


@dataclass(frozen=True)
class TableSpectrum:
    """A piecewise-linear PSD through ``(frequencies_hz, values)``, zero outside them.

    Parameters
    ----------
    frequencies_hz : tuple of float
        The table's frequencies, Hz, ``>= 0`` and strictly increasing, at least two.
    values : tuple of float
        The PSD at each frequency, finite, ``>= 0`` and not all zero, one per frequency:
        relative to the white-noise level of ``h2`` (-), or in the table's own units
        (e.g. N^2/Hz), which carry through to the objective.

    Raises
    ------
    ValueError
        Fewer than two rows, unequal lengths, or a frequency or value out of range.
    """

    frequencies_hz: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        f, v = np.asarray(self.frequencies_hz), np.asarray(self.values)
        if len(f) < 2 or len(v) != len(f):
            raise ValueError("a PSD table needs at least two rows of (frequency_hz, psd)")
        if not (np.all(np.isfinite(f)) and f[0] >= 0 and np.all(np.diff(f) > 0)):
            raise ValueError("a PSD table's frequencies must be >= 0 and strictly increasing")
        if not (np.all(np.isfinite(v)) and np.all(v >= 0) and np.any(v > 0)):
            raise ValueError("a PSD table's values must be finite, >= 0 and not all zero")

    def psd(self, frequency_hz) -> np.ndarray:
        """``S`` at the frequencies (Hz): linear between the table's rows, zero outside.

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies, Hz.

        Returns
        -------
        numpy.ndarray
            The interpolated PSD, in the table's units, the shape of ``frequency_hz``.
        """
        return np.interp(frequency_hz, self.frequencies_hz, self.values, left=0.0, right=0.0)


def band_white(band_hz: tuple[float, float], level: float = 1.0) -> TableSpectrum:
    """A band-limited white noise of ``level`` over ``band_hz`` (Hz).

    Parameters
    ----------
    band_hz : (float, float)
        The band ``(low, high)``, Hz, ``0 <= low < high``.
    level : float, optional
        The PSD inside the band, relative to the white-noise level (default 1).

    Returns
    -------
    TableSpectrum
        The two-row table ``(low, level), (high, level)``.

    Raises
    ------
    ValueError
        If the band is not increasing and non-negative, or ``level`` is not positive.
    """
    lo, hi = (float(x) for x in band_hz)
    return TableSpectrum((lo, hi), (float(level), float(level)))


def read_spectrum(path: str | Path) -> TableSpectrum:
    """A PSD table from a CSV file of two columns, ``frequency_hz, psd`` (one header row
    allowed). Raises [`InputError`][] naming the file and the row.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file: frequencies in Hz (>= 0, strictly increasing) and PSD values
        (>= 0, not all zero).

    Returns
    -------
    TableSpectrum
        The table, in the file's own PSD units.

    Raises
    ------
    InputError
        If the file cannot be read, a row is not two numbers, or the table is invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the PSD table ({exc.strerror})") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    f, v = [], []
    for i, row in enumerate(rows, start=1):
        try:
            fi, vi = (float(c) for c in row)
        except ValueError:
            if i == 1:
                continue  # a header
            raise InputError(f"{path}: row {i}: need two numbers, frequency_hz and psd") from None
        f.append(fi)
        v.append(vi)
    try:
        return TableSpectrum(tuple(f), tuple(v))
    except ValueError as exc:
        raise InputError(f"{path}: {exc}") from None


# ------------------------------------------------------------------ the augmented state space
def augment(A: np.ndarray, B: np.ndarray, shapes: Sequence[str], data, shift: int = 0) -> tuple:
    """The structure ``(A, B)`` (load input ``B``) with the shaping filters of ``shapes``
    in front: ``(A_aug, B_aug)``, one white-noise input per component.

    Each filter ``y'' + 2 zeta nu_0 y' + nu_0^2 y = sqrt(level) w`` gives the load
    ``u = alpha y + beta y'`` (``alpha = nu_0^2`` for ``"kt"``, 0 for ``"bp"``;
    ``beta = 2 zeta nu_0``): strictly proper. With ``shift = 1`` the structure is driven by
    ``u' = -beta nu_0^2 y + (alpha - 2 zeta nu_0 beta) y' + beta sqrt(level) w`` instead,
    whose feedthrough ``beta sqrt(level)`` enters ``B_aug``'s structural rows: the velocity
    state then responds as the acceleration does to ``u`` (module docstring, "Outputs").

    Parameters
    ----------
    A : numpy.ndarray
        The structure's dimensionless state matrix, shape ``(n, n)``.
    B : numpy.ndarray
        Its load input, shape ``(n, m)``; the first column is used.
    shapes : sequence of str
        Each component's shape, ``"kt"`` or ``"bp"`` (see `SHAPES`).
    data : sequence of float
        The filters' constants ``(nu_0, zeta, level)`` per component
        ([`RationalSpectrum.data`][]).
    shift : {0, 1}, optional
        Drive the structure by the load (0, default) or by its time derivative (1).

    Returns
    -------
    A_aug : numpy.ndarray
        Shape ``(n + 2 n_c, n + 2 n_c)``: the structure driven by the filters' outputs.
    B_aug : numpy.ndarray
        Shape ``(n + 2 n_c, n_c)``: a white-noise input per filter, scaled by
        ``sqrt(level)`` (and its feedthrough into the structure with ``shift = 1``).
    """
    n, nc = A.shape[0], len(shapes)
    Aa = np.zeros((n + 2 * nc, n + 2 * nc))
    Aa[:n, :n] = A
    Ba = np.zeros((n + 2 * nc, nc))
    for c, shape in enumerate(shapes):
        nu, zeta, level = (float(x) for x in data[3 * c : 3 * c + 3])
        y, s = n + 2 * c, math.sqrt(level)
        Aa[y, y + 1] = 1.0
        Aa[y + 1, y], Aa[y + 1, y + 1] = -nu * nu, -2 * zeta * nu
        Ba[y + 1, c] = s
        alpha, beta = (nu * nu if shape == "kt" else 0.0), 2 * zeta * nu
        out = [alpha, beta]  # the load from (y, y')
        if shift:  # its derivative: y'' from the filter's own equation
            out = [-beta * nu * nu, alpha - 2 * zeta * nu * beta]
            Ba[:n, c] += B[:, 0] * beta * s
        Aa[:n, y : y + 2] += B[:, :1] @ np.array([out])
    return Aa, Ba


def ground_row(shapes: Sequence[str], data, order: int) -> np.ndarray:
    """The row over the filters' states of the support's own motion ``(i nu)^order u``:
    the load ``u = alpha y + beta y'`` itself (``order = 0``, an absolute acceleration), or
    its integral ``beta y`` (``order = -1``, an absolute velocity; band-pass components
    only, ``alpha = 0``: a Kanai-Tajimi component's is not a state, and infinite).

    Parameters
    ----------
    shapes : sequence of str
        Each component's shape, ``"kt"`` or ``"bp"``.
    data : sequence of float
        The filters' constants ``(nu_0, zeta, level)`` per component.
    order : {0, -1}
        The derivative order of the support's motion.

    Returns
    -------
    numpy.ndarray
        Shape ``(2 n_c,)``: the coefficients of ``(y_1, y_1', y_2, ...)`` (dimensionless).
    """
    row = np.zeros(2 * len(shapes))
    for c, shape in enumerate(shapes):
        nu, zeta = float(data[3 * c]), float(data[3 * c + 1])
        alpha, beta = (nu * nu if shape == "kt" else 0.0), 2 * zeta * nu
        row[2 * c : 2 * c + 2] = (alpha, beta) if order == 0 else (beta, 0.0)
    return row


@dataclass(frozen=True)
class ShapedTerm:
    """One Lyapunov solve of a measured response behind the shaping filters:
    ``J_t = pi tr(C P C^T)`` of the augmented system, ``C = [rows, scales x ground]``.

    Attributes
    ----------
    load : str
        ``"force"`` (input on the host's acceleration row) or ``"base"`` (on every mass's).
    shift : int
        0: the structure is driven by the load; 1: by its derivative ([`augment`][]).
    rows : tuple of tuple of float
        Output rows over the structure's states (weights as square roots), shape
        ``(n_rows, 2 (N + 1))``.
    scales : tuple of float
        Per row, the factor on the support's own motion (0 for relative motion).
    ground : int
        The order of the support's motion the rows add (`ground_row`): 0 or -1.
    poly : tuple of float
        ``J`` takes ``(poly[0] + poly[1] c0 + poly[2] c0^2) J_t``, with ``c0 = c / sqrt(k m)``
        the host's damping (the transmitted force's polarisation terms; else ``(1, 0, 0)``).
    """

    load: str
    shift: int
    rows: tuple
    scales: tuple
    ground: int
    poly: tuple = (1.0, 0.0, 0.0)

    def factor(self, c0):
        """``poly[0] + poly[1] c0 + poly[2] c0^2`` (a number or a CasADi expression).

        Parameters
        ----------
        c0 : float or casadi.MX
            The host's damping ``c / sqrt(k m)`` (-).

        Returns
        -------
        float or casadi.MX
            The term's factor (-).
        """
        p0, p1, p2 = self.poly
        return p0 if p1 == p2 == 0 else p0 + (p1 + p2 * c0) * c0

    def matrices(self, A: np.ndarray, shapes: Sequence[str], data) -> tuple:
        """``(A_aug, B_aug, C)`` of this term for the structure's state matrix ``A``.

        Parameters
        ----------
        A : numpy.ndarray
            The structure's dimensionless state matrix, shape ``(2 (N + 1), 2 (N + 1))``.
        shapes : sequence of str
            The spectrum's component shapes.
        data : sequence of float
            The filters' constants ([`RationalSpectrum.data`][]).

        Returns
        -------
        tuple of numpy.ndarray
            ``A_aug`` and ``B_aug`` of [`augment`][] and ``C``, shape ``(n_rows, n_aug)``.
        """
        n = A.shape[0]
        b = np.zeros((n, 1))
        if self.load == "force":
            b[n // 2, 0] = 1.0  # the host's acceleration row, force / host mass
        else:
            b[n // 2 :, 0] = -1.0  # every mass carries its own inertia load
        Aa, Ba = augment(A, b, shapes, data, self.shift)
        g = ground_row(shapes, data, self.ground)
        C = np.hstack([np.array(self.rows, float), np.outer(self.scales, g)])
        return Aa, Ba, C


def shaped_terms(resp, n_absorbers: int, spectrum: RationalSpectrum) -> list[ShapedTerm]:
    """The Lyapunov solves whose weighted sum is a response's spectrum-weighted mean square.

    Per output (``nd = N + 1`` dofs, ``dof`` its own): a displacement or velocity is a
    state; an acceleration the velocity state under the load's derivative (``shift = 1``);
    a stroke ``x_j - x_0``; the transmitted force ``x_0 + c0 v_0`` three solves by
    polarisation (``c0`` is a design-independent host constant but a CasADi symbol of the
    compiled solver, so not in ``C``). Absolute motion adds the support's own.

    Parameters
    ----------
    resp : Response
        The outputs, load and motion (`absorber_opt.design.outputs`).
    n_absorbers : int
        Number of absorbers ``N``.
    spectrum : RationalSpectrum
        The load's PSD.

    Returns
    -------
    list of ShapedTerm
        The solves, their polynomial factors in ``c0`` and weights included.

    Raises
    ------
    ValueError
        An output with an infinite mean square under this spectrum (`finite_reason`), or
        one at a missing absorber.
    """
    resp.check(n_absorbers)
    why = finite_reason(resp, spectrum)
    if why:
        raise ValueError(why)
    nd = n_absorbers + 1
    absolute = resp.motion == "absolute"
    terms = []
    for o in resp.outputs:
        w, dof = math.sqrt(o.weight), 0 if o.at is None else 1 + o.at
        row = np.zeros(2 * nd)
        if o.quantity == "force":
            v = np.zeros(2 * nd)
            row[0], v[nd] = w, w
            for r, poly in ((row, (1.0, -1.0, 0.0)), (row + v, (0.0, 1.0, 0.0)), (v, (0, -1, 1))):
                terms.append(ShapedTerm(resp.load, 0, (tuple(r),), (0.0,), 0, poly))
            continue
        if o.quantity == "stroke":
            row[dof], row[0] = w, -w
        else:
            row[dof + nd * min(ORDER[o.quantity], 1)] = w
        order = ORDER.get(o.quantity, 2) - 2
        scale = w if absolute and o.quantity != "stroke" else 0.0
        shift = 1 if o.quantity == "acceleration" else 0
        terms.append(ShapedTerm(resp.load, shift, (tuple(row),), (scale,), max(order, -1)))
    return terms


def finite_reason(resp, spectrum: RationalSpectrum) -> str:
    """Why a response's spectrum-weighted mean square is infinite, or ``""`` if finite.

    Every filter is strictly proper (``|u|^2 = S ~ nu^-2`` at high frequency), so every
    relative output, and the absolute acceleration, is finite. The support's own
    displacement ``S / nu^4`` diverges at 0 Hz for every spectrum (a band-pass has
    ``S ~ nu^2`` there), its velocity ``S / nu^2`` where a Kanai-Tajimi component has
    ``S(0) > 0``.

    Parameters
    ----------
    resp : Response
        The outputs, load and motion.
    spectrum : RationalSpectrum
        The load's PSD.

    Returns
    -------
    str
        One line naming the output and the reason, or empty.
    """
    if resp.motion != "absolute":
        return ""
    for o in resp.outputs:
        if o.weight <= 0 or o.quantity in ("stroke", "force", "acceleration"):
            continue
        if o.quantity == "displacement":
            return (
                "the absolute displacement under a base acceleration of a rational spectrum "
                "has an infinite mean square (the support's own, S/omega^4, diverges at 0 Hz)"
            )
        if "kt" in spectrum.shapes:
            return (
                "the absolute velocity under a Kanai-Tajimi base acceleration has an infinite "
                "mean square (the support's own, S/omega^2 with S(0) > 0, diverges at 0 Hz)"
            )
    return ""


class ShapedLyapunovH2(LyapunovH2):
    """[`LyapunovH2`][] for the structure behind shaping
    filters: the same parameters ``theta`` (the filters do not depend on the design), the
    filters' constants as data ``(nu_0, zeta, level)`` per component. ``A`` stays affine in
    ``theta`` with the same ``E_i`` (zero on the filter block), so the adjoint gradient and
    the Hessian's tangents are those of the white-noise engine on the larger system.

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N`` on the 1-DOF host.
    shapes : sequence of str
        Each spectrum component's shape, ``"kt"`` or ``"bp"`` (see `SHAPES`).
    term : ShapedTerm or None, optional
        Another measured response's solve ([`shaped_terms`][]): its load, shift and output
        rows, ``J = pi tr(C P C^T)`` (``B`` and ``C`` constant in ``theta``: the adjoint and
        the tangents keep their form). Default None: the host displacement under a force,
        ``J = pi P[0, 0]``.
    """

    def __init__(self, n_absorbers: int, shapes: Sequence[str], term: ShapedTerm | None = None):
        super().__init__(n_absorbers)
        self.shapes, self.term = tuple(shapes), term
        self.n_struct = n = 2 * (n_absorbers + 1)
        nt = n + 2 * len(self.shapes)
        a0 = np.zeros((nt, nt))
        a0[:n, :n] = self.pat.a0
        p = self.pat
        self.pat = Pattern(p.row, p.col, p.value, p.param, a0)
        self.R = np.pad(self.R, ((0, 0), (0, nt - n)))
        self._b_struct = np.zeros((n, 1))
        self._b_struct[self.host_velocity, 0] = 1.0

    def _at(self, theta, data=()):
        theta = np.asarray(theta, dtype=float).ravel()
        data = np.asarray(data, dtype=float).ravel()
        key = theta.tobytes() + data.tobytes()
        if key != self._key:
            self._key, self._point = None, None
            n = self.n_struct
            A = state_matrix(theta, self.pat)
            if self.term is None:
                Aa, self.B = augment(A[:n, :n], self._b_struct, self.shapes, data)
            else:  # C depends on the data only (the support's motion through the filters)
                Aa, self.B, self.C = self.term.matrices(A[:n, :n], self.shapes, data)
            point = _Eigen.build(Aa, self) if self.max_condition > 0 else None
            self._point = point if point is not None else _Schur(Aa, self)
            self._key = key
        return self._point

    def value(self, theta, data=()) -> float:
        """``J = pi P[0, 0]`` of the augmented Lyapunov equation.

        Parameters
        ----------
        theta : array_like
            The dimensionless design parameters of
            [`dimensionless_parameters`][absorber_opt.design.h2_lyapunov.dimensionless_parameters],
            shape ``(1 + 4 N,)``.
        data : array_like, optional
            The filters' constants ``(nu_0, zeta, level)`` per component
            ([`RationalSpectrum.data`][]), shape ``(3 n_components,)``.

        Returns
        -------
        float
            The spectrum-weighted mean square ``J``, dimensionless.

        Raises
        ------
        SingularLyapunov
            If the mean square does not exist or is infinite.
        """
        return self._at(theta, data).J

    def gradient(self, theta, data=()) -> np.ndarray:
        """``dJ/dtheta`` by the adjoint (the data are constants).

        Parameters
        ----------
        theta : array_like
            The dimensionless design parameters of
            [`dimensionless_parameters`][absorber_opt.design.h2_lyapunov.dimensionless_parameters],
            shape ``(1 + 4 N,)``.
        data : array_like, optional
            The filters' constants ``(nu_0, zeta, level)`` per component
            ([`RationalSpectrum.data`][]), shape ``(3 n_components,)``.

        Returns
        -------
        numpy.ndarray
            ``dJ/dtheta``, shape ``(1 + 4 N,)``.
        """
        return self._at(theta, data).gradient()

    def hessian(self, theta, data=()) -> np.ndarray:
        """``d2J/dtheta2``, exact (one tangent solve per parameter).

        Parameters
        ----------
        theta : array_like
            The dimensionless design parameters of
            [`dimensionless_parameters`][absorber_opt.design.h2_lyapunov.dimensionless_parameters],
            shape ``(1 + 4 N,)``.
        data : array_like, optional
            The filters' constants ``(nu_0, zeta, level)`` per component
            ([`RationalSpectrum.data`][]), shape ``(3 n_components,)``.

        Returns
        -------
        numpy.ndarray
            The symmetric Hessian, shape ``(1 + 4 N, 1 + 4 N)``.
        """
        return self._at(theta, data).hessian()


_CALLBACKS: dict = {}


def casadi_shaped_h2(n_absorbers: int, shapes: Sequence[str], term: ShapedTerm | None = None):
    """``J(theta, data)`` as a CasADi callback with exact derivatives (one per size,
    shapes and term, kept for the session).

    Parameters
    ----------
    n_absorbers : int
        Number of absorbers ``N``.
    shapes : sequence of str
        Each spectrum component's shape, ``"kt"`` or ``"bp"``.
    term : ShapedTerm or None, optional
        Another response's solve ([`shaped_terms`][]); None: the host displacement under a
        force.

    Returns
    -------
    casadi.Function
        ``x -> J`` with ``x = (theta, data)`` one dense column of ``1 + 4 N + 3 n_c``
        entries; derivatives with respect to ``theta`` only; NaN where the mean square
        does not exist.
    """
    key = (n_absorbers, tuple(shapes), term)
    fn = _CALLBACKS.get(key)
    if fn is None:
        engine = ShapedLyapunovH2(n_absorbers, shapes, term)
        name = f"psd_h2_{n_absorbers}_{'_'.join(shapes)}_{len(_CALLBACKS)}"
        fn = _CALLBACKS[key] = callback(engine, name, DATA_PER_COMPONENT * len(shapes))
    return fn


def shaped_h2_expression(
    m, c, k, ma, ca, ka, spectrum: RationalSpectrum, response: Response | None = None
):
    """``J`` (module docstring) as a CasADi expression of the host and absorbers (as
    [`h2_expression`][absorber_opt.design.h2_lyapunov.h2_expression], with the filters' data):
    for another response the sum of its terms' callbacks ([`shaped_terms`][]).

    Parameters
    ----------
    m, c, k : float or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): numbers or
        CasADi MX symbols.
    spectrum : RationalSpectrum
        The load's PSD.
    response : Response or None, optional
        What is measured (`absorber_opt.design.outputs`); None: the host displacement under
        a force.

    Returns
    -------
    casadi.MX
        ``J`` (dimensionless, 1 x 1): calls of [`casadi_shaped_h2`][]'s callbacks.
    """
    x = cs.vertcat(*dimensionless_parameters(m, c, k, ma, ca, ka), *spectrum.data(cs.sqrt(k / m)))
    if isinstance(x, cs.MX) and not x.is_constant():
        symbols = cs.symvar(x)
        x = cs.Function("psd_h2_theta", symbols, [x]).expand()(*symbols)
    if response is None:
        return casadi_shaped_h2(len(ma), spectrum.shapes)(x)
    c0 = x[0]  # c / sqrt(k m), the first of theta
    total = 0
    for t in shaped_terms(response, len(ma), spectrum):
        total = total + t.factor(c0) * casadi_shaped_h2(len(ma), spectrum.shapes, t)(x)
    return total


# ------------------------------------------------------------------ piecewise-linear spectra
def weighted_band_integral(A: np.ndarray, B: np.ndarray, edges, values) -> float:
    """Exact ``integral |e_0^T (i nu I - A)^-1 B|^2 S(nu) d nu`` for ``S`` linear between
    ``(edges[p], values[p])`` (dimensionless ``nu``), by partial fractions.

    As [`band_integral`][absorber_opt.design.objectives.band_integral], with a linear weight per
    panel: writing ``S = v_a + s (nu - a)`` on ``[a, b]``, a pole's term integrates to
    ``v_a E_k + s G_k`` with ``E_k = -i dL_k``, ``G_k = -(lambda_k - i a) dL_k`` and
    ``dL_k = ln(i b - lambda_k) - ln(i a - lambda_k)`` (the term ``-i (b - a)`` of ``G``
    cancels against its conjugate in the sum). Falls back to adaptive quadrature where the
    eigenvector basis is too ill-conditioned, or a pole is undamped (``inf`` if it lies
    where ``S > 0``).

    Parameters
    ----------
    A : numpy.ndarray
        The dimensionless state matrix, shape ``(n, n)``.
    B : numpy.ndarray
        The input, shape ``(n, m)``; the first column is used.
    edges : array_like
        The table's breakpoints in ``nu = omega / omega_n`` (-), increasing, shape
        ``(n_edges,)``.
    values : array_like
        ``S`` at the breakpoints (the table's units), shape ``(n_edges,)``.

    Returns
    -------
    float
        The integral over ``[edges[0], edges[-1]]``; ``inf`` for an unstable ``A`` or an
        undamped pole where ``S > 0``.
    """
    edges, values = np.asarray(edges, dtype=float), np.asarray(values, dtype=float)
    lam, V = np.linalg.eig(A)
    undamped = lam.real >= -1e-12 * np.abs(lam)
    if np.any(lam.real > 1e-12 * np.abs(lam)):
        return math.inf
    if np.any(undamped):
        on = np.interp(np.abs(lam[undamped].imag), edges, values, left=0, right=0)
        return math.inf if np.any(on > 0) else _weighted_quad(A, B, edges, values, lam)
    try:
        r = V[0, :] * np.linalg.solve(V, B[:, 0])
    except np.linalg.LinAlgError:
        return _weighted_quad(A, B, edges, values, lam)
    L = np.log(1j * edges[:, None] - lam[None, :])
    dL = np.diff(L, axis=0)  # (panels, poles)
    a, va = edges[:-1, None], values[:-1, None]
    s = (np.diff(values) / np.diff(edges))[:, None]
    W = (va * (-1j * dL) - s * (lam[None, :] - 1j * a) * dL).sum(axis=0)
    T = np.outer(r, r.conj()) * (W[:, None] + W.conj()[None, :])
    T = T / -(lam[:, None] + lam.conj()[None, :])
    total = float(T.sum().real)
    if total > 0 and np.finfo(float).eps * np.linalg.cond(V) * np.abs(T).sum() < 1e-10 * total:
        return total
    return _weighted_quad(A, B, edges, values, lam)


def _weighted_quad(A, B, edges, values, lam) -> float:
    """Adaptive quadrature of the weighted integral, split at breakpoints and resonances."""
    import scipy.integrate

    eye = np.eye(A.shape[0])

    def f(nu):
        h = np.linalg.solve(1j * nu * eye - A, B[:, 0])[0]
        return abs(h) ** 2 * np.interp(nu, edges, values)

    pts = {float(x) for x in np.abs(lam.imag) if edges[0] < x < edges[-1]}
    cuts = sorted(pts | {float(e) for e in edges})
    return float(
        sum(
            scipy.integrate.quad(f, lo, hi, epsabs=0, epsrel=1e-13, limit=500)[0]
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)
        )
    )


# ------------------------------------------------------------------ the objectives
@dataclass(frozen=True)
class RationalPSDH2(_Exact):
    """``psd_h2`` of a rational spectrum: exact, the augmented Lyapunov equation (module
    docstring); the solvers get `shaped_h2_expression` (MX: a numpy callback).

    Parameters
    ----------
    spectrum : RationalSpectrum
        The load's PSD ``S``, relative to the white-noise level of ``h2`` (-).
    response : Response or None, optional
        What it measures (`absorber_opt.design.outputs`: velocity, acceleration, stroke,
        transmitted force; a force or a base acceleration, relative or absolute motion),
        as a weighted sum of Lyapunov solves ([`shaped_terms`][]); default None: the host
        displacement under a force.
    """

    spectrum: RationalSpectrum
    response: Response | None = None
    kind = "psd_h2"
    symbol = "MX"

    def state_space(self, host: Host, absorbers: Sequence[Absorber]):
        """The augmented dimensionless ``(A, B)`` (output: state 0, ``k_host X``).

        Parameters
        ----------
        host : Host
            The 1-DOF host (kg, N s/m, N/m).
        absorbers : sequence of Absorber
            The design.

        Returns
        -------
        A : numpy.ndarray
            The augmented state matrix (time in ``1/omega_n``), shape
            ``(2 (N + 1) + 2 n_c, 2 (N + 1) + 2 n_c)``.
        B : numpy.ndarray
            One white-noise input per component, shape ``(2 (N + 1) + 2 n_c, n_c)``.
        """
        A, B = dimensionless_state_space(host, absorbers)
        wn = math.sqrt(host.stiffness / host.mass)
        return augment(A, B, self.spectrum.shapes, self.spectrum.data(wn))

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The exact ``J`` (module docstring) by the augmented Lyapunov equation.

        Parameters
        ----------
        host : Host
            The 1-DOF host (kg, N s/m, N/m).
        absorbers : sequence of Absorber
            The design.

        Returns
        -------
        float
            ``J``, dimensionless; ``inf`` for an unstable or undamped system.
        """
        if self.response is not None:
            return self._response_value(host, absorbers)
        A, B = self.state_space(host, absorbers)
        if np.max(np.linalg.eigvals(A).real) >= 0:
            return math.inf
        P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        return float(math.pi * P[0, 0])

    def _response_value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """`value` of another response: the weighted sum of its terms' Lyapunov solves."""
        self.response.check(len(absorbers), [a.device for a in absorbers])
        A, _ = dimensionless_state_space(host, absorbers)
        wn = math.sqrt(host.stiffness / host.mass)
        data, c0 = self.spectrum.data(wn), host.damping / math.sqrt(host.stiffness * host.mass)
        total = 0.0
        for t in shaped_terms(self.response, len(absorbers), self.spectrum):
            Aa, Ba, C = t.matrices(A, self.spectrum.shapes, data)
            if np.max(np.linalg.eigvals(Aa).real) >= 0:
                return math.inf
            P = scipy.linalg.solve_continuous_lyapunov(Aa, -Ba @ Ba.T)
            total += t.factor(c0) * math.pi * float(np.trace(C @ P @ C.T))
        return total

    def expressions(self, m, c, k, ma, ca, ka, p, state):
        """The solver's expression of ``J`` ([`shaped_h2_expression`][]).

        Parameters
        ----------
        m, c, k : float or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m).
        ma, ca, ka : sequence
            Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m).
        p : list
            Solver parameters (none: unused).
        state : None
            The objective's state (none: the expression is exact).

        Returns
        -------
        casadi.MX
            ``J``, dimensionless.
        """
        return shaped_h2_expression(m, c, k, ma, ca, ka, self.spectrum, self.response)


@dataclass(frozen=True)
class TablePSDH2(H2):
    """``psd_h2`` of a piecewise-linear spectrum (a table, or a band-limited white noise):
    the exact value by `weighted_band_integral`; the solvers optimise the quadrature
    `rule` (the band ``h2`` machinery: pole-graded Gauss panels, refined until within
    ``rtol`` of the exact value), its weights times ``S`` at the nodes.

    [`psd_h2`][] builds one with [`H2`][]'s fields first: ``band_hz`` the table's span
    (Hz), and ``nodes``, ``rtol`` and ``max_rounds`` as for ``h2``.

    Parameters
    ----------
    spectrum : TableSpectrum or None, optional
        The force PSD table (Hz, the table's units); None only as the dataclass default
        after ``H2``'s defaulted fields: [`psd_h2`][] always gives one.
    """

    spectrum: TableSpectrum | None = None
    kind = "psd_h2"

    def rule(self, host: Host | None, designs: Sequence[Sequence[Absorber]] = ()):
        """Nodes (rad/s) and weights of the quadrature of ``|X k|^2 S``: Gauss panels split
        at the table's breakpoints (``S`` is linear on each panel) and graded to the poles of
        every design in ``designs``.

        Parameters
        ----------
        host : Host or None
            The 1-DOF host (needed only when ``designs`` is not empty).
        designs : sequence of sequence of Absorber, optional
            Designs whose poles grade the panels (default none: the breakpoints and a
            uniform base grid).

        Returns
        -------
        nodes : numpy.ndarray
            Angular frequencies, rad/s, shape ``(Q,)``.
        weights : numpy.ndarray
            Gauss weights (rad/s) times ``S`` at the nodes, shape ``(Q,)``.
        """
        bp = TWO_PI * np.asarray(self.spectrum.frequencies_hz)
        lo, hi = bp[0], bp[-1]
        edges = [bp, np.linspace(lo, hi, max(1, self.nodes // 6) + 1)]
        for absorbers in designs:
            wn = math.sqrt(host.stiffness / host.mass)
            A, _ = dimensionless_state_space(host, absorbers)
            edges.append(pole_following_edges(lo / wn, hi / wn, np.linalg.eigvals(A)) * wn)
        merged = np.unique(np.concatenate(edges))
        keep = np.concatenate([[True], np.diff(merged) > 1e-9 * (hi - lo)])
        keep |= np.isin(merged, bp)  # never drop a breakpoint
        merged = merged[keep]
        nodes, weights = gauss_panels(merged, 6)
        return nodes, weights * self.spectrum.psd(nodes / TWO_PI)

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The exact ``J`` by partial fractions ([`weighted_band_integral`][]); for another
        response, or a ``series`` or ``hysteretic`` absorber (no state space), by adaptive
        quadrature to 1e-13.

        Parameters
        ----------
        host : Host
            The 1-DOF host (kg, N s/m, N/m).
        absorbers : sequence of Absorber
            The design.

        Returns
        -------
        float
            ``J``, dimensionless (times the table's PSD units); ``inf`` for an unstable
            system or an undamped pole where ``S > 0``.
        """
        wn = math.sqrt(host.stiffness / host.mass)
        edges = TWO_PI * np.asarray(self.spectrum.frequencies_hz) / wn
        if any(a.device in ("series", "hysteretic") for a in absorbers):
            # no state space: the quadrature of |X k|^2 S, split at the peaks of |X|
            return self._weighted_response_value(host, absorbers, None, edges)
        A, B = dimensionless_state_space(host, absorbers)
        if self.response is not None:
            return self._weighted_response_value(host, absorbers, A, edges)
        return weighted_band_integral(A, B, edges, self.spectrum.values)

    def _weighted_response_value(self, host: Host, absorbers, A, edges) -> float:
        """`value` of another response (velocity, acceleration, a stroke, a force, under a
        force or a base acceleration), or of a device without a state space (``A`` None):
        the adaptive quadrature of its squared amplitude times ``S``, split at the table's
        breakpoints and the resonances (``S`` is linear and the amplitude smooth on each
        piece); without ``A`` the resonances are the amplitude's maxima on a fine grid."""
        from scipy import integrate

        wn = math.sqrt(host.stiffness / host.mass)
        amp = amplification if self.response is None else self.response.amplitude
        psd = self.spectrum.psd
        if A is None:
            nu = np.geomspace(edges[0] if edges[0] > 0 else edges[-1] * 1e-6, edges[-1], 20001)
            a = np.ravel(amp(nu * wn / TWO_PI, host, absorbers))
            poles = nu[1:-1][(a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])]
        else:
            poles = np.abs(np.linalg.eigvals(A).imag)
        cuts = sorted({*map(float, edges), *(float(x) for x in poles if edges[0] < x < edges[-1])})

        def f(nu):
            hz = nu * wn / TWO_PI
            a = float(np.ravel(amp(hz, host, absorbers))[0])
            return a * a * float(np.ravel(psd(np.array([hz])))[0])

        return float(
            sum(
                integrate.quad(f, a, b, epsabs=0, epsrel=1e-13, limit=500)[0]
                for a, b in zip(cuts[:-1], cuts[1:], strict=True)
            )
        )

    def quadrature_value(self, host: Host, absorbers: Sequence[Absorber], rule) -> float:
        """``J`` as the quadrature ``rule`` gives it (the form the solvers optimise).

        Parameters
        ----------
        host : Host
            The 1-DOF host (kg, N s/m, N/m).
        absorbers : sequence of Absorber
            The design.
        rule : (numpy.ndarray, numpy.ndarray)
            Nodes (rad/s) and weights (rad/s times ``S``) of [`rule`][].

        Returns
        -------
        float
            ``sum_q w_q |X(omega_q) k|^2 / omega_n``, dimensionless.
        """
        nodes, weights = rule
        measured = amplification if self.response is None else self.response.amplitude
        amp = measured(nodes / TWO_PI, host, absorbers)
        return float(np.dot(weights, amp**2) / math.sqrt(host.stiffness / host.mass))


def psd_h2(spectrum=None, *, output=None, load: str = "force", motion: str = "relative", **options):
    """The spectrum-weighted mean square (module docstring) of a spectrum:
    `kanai_tajimi`, `rotor_harmonics` (exact by Lyapunov), or a
    `TableSpectrum` (`band_white`, `read_spectrum`, or a path to a CSV
    table), optimised by refined quadrature with ``options`` those of ``h2``.

    Parameters
    ----------
    spectrum : RationalSpectrum or TableSpectrum or str or pathlib.Path
        The force PSD (or, with ``load="base"``, the support acceleration's), or the path
        of a CSV table ([`read_spectrum`][]).
    output, load, motion
        What is measured, as for [`h2`][absorber_opt.design.objectives.h2] (default the
        host displacement under a force): every output and load, under a rational spectrum
        too (module docstring, "Outputs"), but for an infinite mean square.
    **options
        For a table: [`H2`][]'s options (``nodes``, ``rtol``, ``max_rounds``); a rational
        spectrum takes none.

    Returns
    -------
    RationalPSDH2 or TablePSDH2
        The objective (dimensionless; ``kind = "psd_h2"``).

    Raises
    ------
    ValueError
        If no spectrum is given, a rational spectrum is given options, or the response's
        mean square under a rational spectrum is infinite (`finite_reason`: the absolute
        displacement; the absolute velocity under Kanai-Tajimi).
    InputError
        If a CSV table cannot be read.
    """
    from absorber_opt.design.outputs import response_of

    if isinstance(spectrum, str | Path):
        spectrum = read_spectrum(spectrum)
    resp = response_of(output, load, motion)
    if isinstance(spectrum, RationalSpectrum):
        if options:
            raise ValueError(f"a rational spectrum takes no options, got {sorted(options)}")
        why = "" if resp is None else finite_reason(resp, spectrum)
        if why:  # an infinite mean square: the support's own motion diverges at 0 Hz
            raise ValueError(why)
        return RationalPSDH2(spectrum, resp)
    if isinstance(spectrum, TableSpectrum):
        band = (spectrum.frequencies_hz[0], spectrum.frequencies_hz[-1])
        return TablePSDH2(band, spectrum=spectrum, response=resp, **options)
    raise ValueError(
        "psd_h2 needs a spectrum: kanai_tajimi(...), rotor_harmonics(...), band_white(...), "
        f"a TableSpectrum or a CSV path; got {spectrum!r}"
    )


def study_objective(t, kind: str, **response):
    """The ``chatter`` or ``psd_h2`` objective of a study's ``[objective]`` table ``t``
    (an [`absorber_opt.io.files.Table`][]): ``chatter`` takes ``band_hz`` and ``grid``;
    ``psd_h2`` takes ``spectrum`` = ``"kanai_tajimi"`` (``f_g_hz``, ``zeta_g``),
    ``"rotor_harmonics"`` (``frequencies_hz``, ``spread_hz``, ``levels``),
    ``"band_white"`` (``band_hz``) or ``"table"`` (``file``: a CSV beside the study), and
    ``level``. Bad values raise the table's one-line [`InputError`][].

    Parameters
    ----------
    t : absorber_opt.io.files.Table
        The study's ``[objective]`` table.
    kind : str
        ``"chatter"`` or ``"psd_h2"``.
    **response
        A 1-DOF ``psd_h2``'s ``output``, ``load`` and ``motion`` (its study's keys, read
        before): what [`psd_h2`][] measures.

    Returns
    -------
    Chatter or RationalPSDH2 or TablePSDH2
        The objective the table describes.

    Raises
    ------
    InputError
        One line naming the file and the key of a bad value.
    """
    from absorber_opt.io import limits

    top = limits.MAX_FREQUENCY_HZ
    if kind == "chatter":
        from absorber_opt.design.chatter import chatter

        band = t.numbers("band_hz", positive=True, length=2, max=top)
        grid = t.integer("grid", 60, min=3, max=limits.MAX_HINF_GRID)
        t.done()
        if band[0] >= band[1]:
            raise t.fail("band_hz", f"range is empty or inverted: {band}")
        return chatter(tuple(band), grid=grid)
    name = t.string("spectrum", choices=["kanai_tajimi", "rotor_harmonics", "band_white", "table"])
    level = t.number("level", 1.0, positive=True)
    if name == "kanai_tajimi":
        spec = kanai_tajimi(
            t.number("f_g_hz", positive=True, max=top), t.number("zeta_g", positive=True), level
        )
    elif name == "rotor_harmonics":
        f = t.numbers("frequencies_hz", positive=True, max=top)
        levels = t.numbers("levels", None, positive=True, length=len(f))
        spec = rotor_harmonics(
            f,
            t.number("spread_hz", positive=True),
            [level * x for x in levels] if levels else [level] * len(f),
        )
    elif name == "band_white":
        band = t.numbers("band_hz", nonnegative=True, length=2, max=top)
        if band[0] >= band[1]:
            raise t.fail("band_hz", f"range is empty or inverted: {band}")
        spec = band_white(tuple(band), level)
    else:
        table = read_spectrum(t.path("file", "spectra"))
        spec = TableSpectrum(table.frequencies_hz, tuple(level * v for v in table.values))
    t.done()
    try:
        return psd_h2(spec, **response)
    except ValueError as e:  # an infinite mean square (absolute motion): the key given
        key = next((k for k in ("output", "motion") if k in response), "load")
        raise t.fail(key, str(e)) from None
