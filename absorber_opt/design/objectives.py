"""Design objectives on the host response: ``drive``, ``hinf`` and ``h2``.

All values are dimensionless, normalised by the host's static compliance ``1/k_host``:

- [`Drive`][]: ``sum_j w_j |X(f_j)| k_host / F``, the weighted dynamic amplification at
  the excitation frequencies (e.g. 1/rev and 2/rev, equal weights).
- [`HInf`][]: ``max_{f in band} |X(f)| k_host / F``, the true peak amplification over the
  band (found by refinement, not a grid sample), or over the union of several bands (e.g.
  the 1/rev and 2/rev bands of a rotor-speed range, [`speed_bands_hz`][]).
- [`H2`][]: the mean-square amplification under a white-noise force,
  ``J = (1/omega_n) integral_0^inf |X(omega) k_host|^2 d omega`` with
  ``omega_n = sqrt(k_host/m_host)`` (for a bare host with damping ratio zeta,
  ``J = pi/(4 zeta)``). Over all frequencies it is exact, from the Lyapunov equation of the
  (N+1)-DOF state space (``integral_0^inf |X|^2 d omega = pi C P C^T`` with
  ``A P + P A^T + B B^T = 0``); with a band, Gauss-Legendre quadrature of ``|X k|^2``. The
  solvers get both as numpy with exact derivatives in CasADi callbacks
  ([`h2_lyapunov`][], [`h2_quadrature`][]).

Each objective has a numpy ``value(host, absorbers)`` and declares, once, what any solver
needs (the solvers never ask which objective they have):

- ``symbol``: the CasADi symbol type its expressions want (``"SX"`` or ``"MX"``);
- ``epigraph``: False if `expressions` gives the objective itself, True if it gives
  quantities ``q_j`` whose maximum is the objective (solved as ``min t, q_j <= t``; the
  objective is then ``epigraph_value(t)``);
- a *state*: what the expressions are built on besides the design (the epigraph points of
  ``hinf``, the pole-graded quadrature of a band ``h2``), from `initial_state`, with
  `structure` (a key: a solver is rebuilt when it changes) and the numeric
  parameters `parameter_values` (changed between solves without a rebuild);
- `refine`: after a solve, whether the value the solver optimised is the true one at
  its design, else the next state (a [`Refinement`][]).

An exact objective of your own is written once, for every host, by subclassing
[`OnResponse`][] and giving it ``on_response(response, design)``, which returns the
objective from two things the problem hands it (numbers or CasADi expressions; the same
code builds the solver's expression and, by [`OnResponse.value_on_response`][], the
numpy value that ``evaluate`` and the full-model checks read):

- ``response(f_hz)``: the problem's measured output per unit load at ``f_hz`` (Hz), as
  the terms ``[(weight, re, im), ...]``, normalised as the problem's ``drive`` is
  (``x k_ref / |F|``), one term per load case and weighted output, so that
  ``sum weight |re + i im|`` ([`amplitude`][]) is what ``drive`` sums at that
  frequency. On a 1-DOF host one term: ``(1, X k / F)``. On a modal host one per load
  case and output point (or listed stroke) of ``set_outputs``, its weight the output's,
  the measured quantity's gain included;
- ``design`` ([`ResponseDesign`][]): the absorbers' (dynamic) masses (kg), dampings
  (N s/m) and stiffnesses (N/m), and the host's reference mass (kg) and stiffness (N/m).

Such an objective takes no state and no parameters (its frequencies are constants of its
expression); IPOPT and the penalty method (and multistart, which calls them) solve it on
either host, by object or by its registered name (``minimize(name, **arguments)``).
A registered objective without ``on_response`` is refused on a modal host in one line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.outputs import Response, response_of
from absorber_opt.design.response import (
    amplification,
    first_order_matrices,
    receptance_parts,
    system_matrices,
)

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Refinement:
    """An objective's verdict on a solved design (see the module docstring).

    An objective's ``refine`` returns one; the solvers re-solve until ``done``.

    Attributes
    ----------
    done : bool
        True if the value the solver optimised is the objective's true value at the
        design (within the objective's tolerance).
    state : object
        The objective's state to re-solve on when not done (e.g. ``hinf``'s slot count and
        added peaks, Hz; a band ``h2``'s host and grading designs); else the state solved on.
    status : str, optional
        What is still wrong, one line (default empty: nothing).
    start_t : float or None, optional
        The epigraph level (dimensionless, e.g. the squared true peak) to re-solve from,
        for epigraph objectives; default None: the solver's own start.
    info : dict or None, optional
        The counters a solution reports (e.g. ``constraint_points``,
        ``quadrature_nodes``); default None: none.
    """

    done: bool
    state: object
    status: str = ""
    start_t: float | None = None
    info: dict | None = None


class _Exact:
    """Hooks of an objective whose expressions are exact (no state to refine)."""

    epigraph = False
    symbol = "SX"
    max_rounds = 1

    def initial_state(self, host: Host, absorbers) -> object:
        return None

    def structure(self, state) -> object:
        return None

    def parameter_values(self, state, **overrides) -> list[float]:
        return []

    def refine(self, host: Host, absorbers, state, optimised: float) -> Refinement:
        return Refinement(True, state)


@dataclass(frozen=True)
class ResponseDesign:
    """What an [`OnResponse`][] objective reads of a design (numbers or CasADi expressions).

    Attributes
    ----------
    masses : tuple
        Per absorber its dynamic mass, kg (``m + b`` for a grounded TMDI, else ``m``).
    dampings : tuple
        Per absorber its damping, N s/m.
    stiffnesses : tuple
        Per absorber its stiffness, N/m.
    reference_mass : float or casadi.SX
        The host's reference mass, kg (the 1-DOF host's mass; a modal host's
        ``reference_mass``), that mass ratios refer to.
    reference_stiffness : float or casadi.SX
        The host's reference stiffness, N/m (the 1-DOF host's stiffness; a modal host's
        ``reference_stiffness``), that normalises the response.
    """

    masses: tuple
    dampings: tuple
    stiffnesses: tuple
    reference_mass: object
    reference_stiffness: object


def amplitude(response, frequency_hz):
    """The problem's ``drive`` measure at one frequency: ``sum weight |re + i im|``.

    Parameters
    ----------
    response : callable
        ``response(f_hz) -> [(weight, re, im), ...]``, as an [`OnResponse`][] objective
        is handed it (numbers or CasADi expressions, dimensionless).
    frequency_hz : float
        The frequency, Hz.

    Returns
    -------
    float or casadi.SX or casadi.MX
        The weighted amplitude, dimensionless (``|X| k / F`` on a 1-DOF host).
    """
    return sum(w * (re * re + im * im) ** 0.5 for w, re, im in response(frequency_hz))


class OnResponse(_Exact):
    """Base of an exact objective written once for every host (module docstring).

    A subclass sets ``kind`` (its registered name, not a built-in's: `minimize` refuses
    ``"drive"``, ``"hinf"``, ...) and defines ``on_response(response,
    design)``; the 1-DOF host's hooks (`value`, `expressions`) and the modal host call it.
    """

    kind = "on_response"

    def on_response(self, response, design: ResponseDesign):
        """The objective from the measured response and the design (to be overridden).

        Parameters
        ----------
        response : callable
            ``response(f_hz) -> [(weight, re, im), ...]`` (module docstring), dimensionless.
        design : ResponseDesign
            The absorbers' masses (kg), dampings (N s/m), stiffnesses (N/m) and the host's
            reference mass (kg) and stiffness (N/m).

        Returns
        -------
        float or casadi.SX or casadi.MX
            The objective (dimensionless): a number for numbers, an expression for symbols.
        """
        raise NotImplementedError(f"{type(self).__name__} defines no on_response")

    def value_on_response(self, response, design: ResponseDesign) -> float:
        """The numpy value: `on_response` on numbers (override for another formula).

        Parameters
        ----------
        response : callable
            ``response(f_hz) -> [(weight, re, im), ...]`` of floats, dimensionless.
        design : ResponseDesign
            The design as floats (kg, N s/m, N/m).

        Returns
        -------
        float
            The objective, dimensionless.
        """
        return float(self.on_response(response, design))

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The objective of a design on a 1-DOF host, numpy ([`value_on_response`][]).

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it.

        Returns
        -------
        float
            The objective, dimensionless.
        """
        from absorber_opt.design.response import receptance

        def response(f_hz):
            x = complex(receptance(float(f_hz), host, absorbers)) * host.stiffness
            return [(1.0, x.real, x.imag)]

        ma, ca, ka = (tuple(float(v) for v in col) for col in _arrays_of(absorbers))
        return self.value_on_response(
            response, ResponseDesign(ma, ca, ka, host.mass, host.stiffness)
        )

    def expressions(self, m, c, k, ma, ca, ka, p, state, links=None):
        """The objective as a CasADi expression on a 1-DOF host (solver hook).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m).
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg), damping (N s/m) and stiffness (N/m).
        p : sequence
            The objective's parameters (none; not read).
        state : None
            The objective's state (none; not read).
        links : sequence or None, optional
            The devices' links, as for [`Drive.expressions`][]; None: every absorber a TMD.

        Returns
        -------
        casadi.SX or casadi.MX
            `on_response` of the host's ``X k / F`` and the design.
        """

        def response(f_hz):
            re, im, _ = receptance_parts(TWO_PI * f_hz, m, c, k, ma, ca, ka, links)
            return [(1.0, re * k, im * k)]

        return self.on_response(response, ResponseDesign(tuple(ma), tuple(ca), tuple(ka), m, k))


def _arrays_of(absorbers: Sequence[Absorber]):
    """Dynamic masses (kg), dampings (N s/m) and stiffnesses (N/m) of the absorbers."""
    return (
        [a.dynamic_mass for a in absorbers],
        [a.damping for a in absorbers],
        [a.stiffness for a in absorbers],
    )


@dataclass(frozen=True)
class Drive(_Exact):
    """Weighted sum of the amplification at the excitation frequencies (Hz).

    Its frequencies and weights are parameters of a compiled solver (re-solved for new
    rotor speeds without a rebuild). [`drive`][] builds one.

    Parameters
    ----------
    frequencies_hz : tuple of float
        The excitation frequencies, Hz, shape ``(n_f,)``.
    weights : tuple of float
        The dimensionless weight of each frequency, shape ``(n_f,)``.
    response : Response or None, optional
        What it measures ([`Response`][absorber_opt.design.outputs.Response]); default
        None: the host displacement under a force (today's amplification, its own code).
    """

    frequencies_hz: tuple[float, ...]
    weights: tuple[float, ...]
    response: Response | None = None
    kind = "drive"

    def parameter_values(self, state, frequencies_hz=None, weights=None) -> list[float]:
        """The numeric values of the compiled solver's objective parameters.

        Parameters
        ----------
        state : None
            The objective's state (``drive`` has none; not read).
        frequencies_hz : sequence of float, optional
            Excitation frequencies replacing the objective's own, Hz (e.g. a new rotor speed).
        weights : sequence of float, optional
            Dimensionless weights replacing the objective's own.

        Returns
        -------
        list of float
            The frequencies (Hz) followed by the weights: ``2 n_freq`` values, in the order of
            the ``p`` symbols that `expressions` reads.
        """
        f = self.frequencies_hz if frequencies_hz is None else frequencies_hz
        w = self.weights if weights is None else weights
        return [*f, *w]

    def expressions(self, m, c, k, ma, ca, ka, p, state, links=None):
        """The objective as a CasADi expression of the solver's symbols (solver hook).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        p : casadi.SX
            The objective's parameter symbols, ordered as `parameter_values` gives them: the
            ``n_freq`` frequencies (Hz), then the ``n_freq`` weights.
        state : None
            The objective's state (``drive`` has none; not read).
        links : sequence or None, optional
            Per absorber ``None`` (a TMD) or ``(device, extra)``, as for
            `absorber_opt.design.response.dynamic_stiffness_parts`; None (default): every
            absorber a TMD.

        Returns
        -------
        casadi.SX
            ``sum_j w_j |X(f_j)| k / F`` (dimensionless), with the frequencies and weights as
            parameters.
        """
        nf = len(self.frequencies_hz)
        return self.symbolic(
            m, c, k, ma, ca, ka, [p[j] for j in range(nf)], [p[nf + j] for j in range(nf)], links
        )

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The objective of a design, numpy: ``sum_j w_j |X(f_j)| k_host / F``.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        float
            The weighted amplification (or measured response) at the excitation frequencies,
            dimensionless.
        """
        amp = _amplitude(self.response)(np.array(self.frequencies_hz), host, absorbers)
        return float(np.dot(self.weights, amp))

    def symbolic(self, m, c, k, ma, ca, ka, frequencies_hz=None, weights=None, links=None):
        """The weighted amplification as a CasADi (or numpy) expression.

        Frequencies and weights may be symbols (the compiled solver's parameters).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        frequencies_hz : sequence, optional
            The excitation frequencies, Hz (numbers or symbols); default the objective's own.
        weights : sequence, optional
            The dimensionless weights (numbers or symbols); default the objective's own.
        links : sequence or None, optional
            The devices' links, see
            [`dynamic_stiffness_parts`][absorber_opt.design.response.dynamic_stiffness_parts];
            None (default): every absorber a TMD.

        Returns
        -------
        casadi.SX or casadi.MX or float
            ``sum_j w_j |X(f_j)| k / F`` (dimensionless; the measured response's amplitude when
            the objective has one).
        """
        import casadi as ca_

        f = self.frequencies_hz if frequencies_hz is None else frequencies_hz
        wts = self.weights if weights is None else weights
        total = 0
        for j in range(len(self.frequencies_hz)):
            if self.response is not None:
                mag2 = self.response.mag2(TWO_PI * f[j], m, c, k, ma, ca, ka, links)
                total = total + wts[j] * ca_.sqrt(mag2)
                continue
            _, _, mag2 = receptance_parts(TWO_PI * f[j], m, c, k, ma, ca, ka, links)
            total = total + wts[j] * k * ca_.sqrt(mag2)
        return total


def _amplitude(response: Response | None):
    """The numpy amplitude ``(f_hz, host, absorbers) -> array`` an objective measures."""
    return amplification if response is None else response.amplitude


def _golden_max(
    lo: np.ndarray,
    hi: np.ndarray,
    host: Host,
    absorbers,
    xrtol: float = 1e-10,
    amplification=amplification,
):
    """Maxima of the amplification in the brackets ``[lo_i, hi_i]`` (Hz), all at once: the
    frequencies and the amplifications there (the best point evaluated in each bracket);
    ``amplification`` the numpy amplitude measured (default today's)."""
    if len(lo) == 0:
        return np.zeros(0), np.zeros(0)
    g = (math.sqrt(5) - 1) / 2
    a, b = lo.astype(float), hi.astype(float)
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = amplification(c, host, absorbers), amplification(d, host, absorbers)
    while np.any(b - a > xrtol * b):
        left = fc >= fd  # the maximum lies in [a, d]
        a, b = np.where(left, a, c), np.where(left, d, b)
        c_new, d_new = b - g * (b - a), a + g * (b - a)
        x = np.where(left, c_new, d_new)  # the one new point per bracket
        fx = amplification(x, host, absorbers)
        fc, fd, c, d = (
            np.where(left, fx, fd),
            np.where(left, fc, fx),
            np.where(left, x, d),
            np.where(left, c, x),
        )
    best_c = fc >= fd
    return np.where(best_c, c, d), np.where(best_c, fc, fd)


@dataclass(frozen=True)
class HInf:
    """Peak amplification over ``band_hz``, or over the union of the bands ``bands_hz``.

    ``grid`` points (log-spaced) per band seed the epigraph constraints; after each solve
    the true local maxima of ``|X|`` are located on the numpy twin and added, until the true
    peak is within ``rtol`` of the epigraph value.

    A multi-band objective (built by [`hinf`][] from a list of bands) keeps its disjoint,
    sorted bands in ``bands_hz`` and their envelope ``(lowest, highest)`` in ``band_hz``;
    ``bands_hz`` is empty for a single band. [`intervals`][] gives the bands either way.

    Parameters
    ----------
    band_hz : (float, float)
        ``(low, high)``, Hz, ``0 < low < high``: the band, or the envelope of ``bands_hz``.
    grid : int, optional
        Log-spaced seed points of the epigraph constraints per band (default 60).
    rtol : float, optional
        Relative tolerance (-) of the true peak squared over the epigraph level ``t``
        (default 1e-11).
    max_rounds : int, optional
        Most solves (rounds of added peaks) before the refinement reports a failure
        (default 30).
    bands_hz : tuple of (float, float), optional
        The disjoint, sorted bands, Hz, of a multi-band objective; default empty: the
        single band ``band_hz``.
    response : Response or None, optional
        What it measures, as [`Drive`][]'s ``response``; default None: the host
        displacement under a force.
    """

    band_hz: tuple[float, float]
    grid: int = 60
    rtol: float = 1e-11  # on t = peak^2: 1e-7 left the damped-host optimum's zeta 5e-6 off
    max_rounds: int = 30
    bands_hz: tuple[tuple[float, float], ...] = ()
    response: Response | None = None
    kind = "hinf"

    @property
    def intervals(self) -> tuple[tuple[float, float], ...]:
        """The disjoint bands (Hz) the peak is taken over, sorted."""
        return self.bands_hz if self.bands_hz else (self.band_hz,)

    def grid_hz(self) -> np.ndarray:
        """The seed grid of the epigraph constraints: ``grid`` log-spaced points per band.

        Returns
        -------
        numpy.ndarray
            Frequencies in Hz, shape ``(grid * n_bands,)``, band by band in ascending order (a
            point shared by two touching bands is not merged).
        """
        return np.concatenate([np.geomspace(lo, hi, self.grid) for lo, hi in self.intervals])

    def peaks(self, host: Host, absorbers: Sequence[Absorber]) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies (Hz) and amplifications of the local maxima of ``|X| k`` in the bands.

        A dense log grid brackets each maximum, then a bounded Brent search polishes it. A
        band's ends count when the response in that band peaks there.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        frequencies_hz : numpy.ndarray
            The peaks' frequencies, Hz, shape ``(n_peaks,)``.
        amplifications : numpy.ndarray
            The amplification ``|X| k / F`` (dimensionless; the measured response's amplitude
            when the objective has one) at each peak, shape ``(n_peaks,)``.
        """
        amp = _amplitude(self.response)
        out = [self._band_peaks(lo, hi, host, absorbers, amp) for lo, hi in self.intervals]
        return np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out])

    @staticmethod
    def _band_peaks(
        lo: float, hi: float, host: Host, absorbers: Sequence[Absorber], amplification=amplification
    ):
        """[`peaks`][] in one band ``[lo, hi]`` (Hz).

        All bracketed maxima are polished at once by a vectorised golden-section search
        (one receptance call per step for every peak; a scalar search per peak cost a Python
        call per evaluation, minutes for 200 absorbers with their ~200 maxima).
        """
        f = np.geomspace(lo, hi, 4001)
        a = amplification(f, host, absorbers)
        i = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1
        fs, amps = _golden_max(f[i - 1], f[i + 1], host, absorbers, 1e-10, amplification)
        fs, amps = list(fs), list(amps)
        for j in (0, len(f) - 1):
            if not fs or a[j] > max(amps):
                fs.append(float(f[j]))
                amps.append(float(a[j]))
        return np.array(fs), np.array(amps)

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The true peak amplification over the band(s), numpy (by [`peaks`][]).

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        float
            ``max_f |X(f)| k_host / F`` over the bands, dimensionless.
        """
        return float(self.peaks(host, absorbers)[1].max())

    def symbolic_points(self, m, c, k, ma, ca, ka, frequencies_hz, links=None) -> list:
        """Squared amplification ``(|X| k)^2`` at each frequency (Hz): epigraph constraints.

        Built once on the column of frequencies (CasADi's elementwise operations), not point
        by point: the same expressions, without a Python-level operation per point (that
        loop was most of the cost of building a solver).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        frequencies_hz : array_like or casadi.SX or casadi.MX
            The constraint frequencies, Hz: numbers, shape ``(n_points,)``, or a column of a
            compiled solver's parameters.
        links : sequence or None, optional
            Per absorber ``None`` (a TMD) or ``(device, extra)``, as for
            `absorber_opt.design.response.dynamic_stiffness_parts`; None (default): every
            absorber a TMD.

        Returns
        -------
        list of casadi.SX or casadi.MX
            One scalar expression per frequency: ``(|X| k / F)^2`` (dimensionless), or the
            measured response's squared magnitude.
        """
        import casadi as cs

        if isinstance(frequencies_hz, cs.SX | cs.MX):  # parameters of a compiled solver
            w = TWO_PI * frequencies_hz
        else:
            w = cs.DM(TWO_PI * np.asarray(frequencies_hz, dtype=float).reshape(-1))
        if self.response is not None:
            return cs.vertsplit(self.response.mag2(w, m, c, k, ma, ca, ka, links))
        _, _, mag2 = receptance_parts(w, m, c, k, ma, ca, ka, links)
        return cs.vertsplit(mag2 * k * k)

    def slots(self, n_absorbers: int) -> int:
        """Epigraph constraints of the first compiled solver: the seed grid alone.

        Spare slots, even switched off, change IPOPT's path (on the beam_robust study, to a
        worse local optimum), so they come only with the first refinement (``refine`` doubles
        the room for added points when they fill it).

        Parameters
        ----------
        n_absorbers : int
            Number of absorbers of the problem (the hook's argument; the count does not depend
            on it).

        Returns
        -------
        int
            The number of constraint slots, ``grid * n_bands``.
        """
        return len(self.grid_hz())

    def exchange(self, points_hz, added_hz, slots: int) -> np.ndarray:
        """The ``slots`` constraint frequencies (Hz) of a compiled solver.

        They are the seed grid, the points added so far (kept: dropping a point no longer at a
        peak lets a flat peak two-cycle between neighbouring points), and midpoints of the seed
        grid in the free slots (distinct points: repeated constraints would make the multipliers
        non-unique).

        Parameters
        ----------
        points_hz : array_like
            The seed grid, Hz, as `grid_hz` gives it (the grid is recomputed from the
            objective, so these values are not read).
        added_hz : array_like
            The true peaks added by the refinements so far, Hz, shape ``(n_added,)``.
        slots : int
            Number of constraint slots of the compiled solver.

        Returns
        -------
        numpy.ndarray
            The constraint frequencies, Hz, shape ``(slots,)``.

        Raises
        ------
        ValueError
            The seed grid and the added points need more than ``slots`` slots.
        """
        seed = self.grid_hz()
        free = slots - len(seed) - len(added_hz)
        if free < 0:
            raise ValueError("more points than slots")
        mids = np.sqrt(seed[1:] * seed[:-1])
        mids = np.resize(mids, free) * (1 + 1e-7 * (np.arange(free) // len(mids)))
        return np.concatenate([seed, np.asarray(added_hz, dtype=float), mids])

    # ---------------------------------------------------------------- solver hooks
    # state: (slots, points added so far); the points are parameters in their slots
    epigraph = True
    symbol = "SX"

    @property
    def peak_tracking(self) -> bool:
        """IPOPT may solve it by local reduction (absorber_opt.design.solvers.peak_tracking):
        frequency variables that follow the peaks, O(N) constraints instead of a dense grid;
        that engine lifts the host displacement under a force, so only for today's response
        (other outputs take the refined epigraph)."""
        return self.response is None

    def start_objective(self) -> H2:
        """The objective whose optimum starts peak tracking (solver hook).

        It is the mean square over all frequencies. From the middle of the box (heavily damped
        absorbers) the peaks only appear as the damping falls, and tracking needs extra rounds
        to follow them (338 iterations for 16 absorbers on the N-absorber benchmark); the H2
        optimum, 0.3 s by the Lyapunov engine, already has the equal-peak structure nearby (68
        iterations, the same optimum to 1e-12 for 4, 8 and 16 absorbers).

        Returns
        -------
        H2
            ``h2()``: the white-noise mean square of the host displacement, all frequencies.
        """
        return h2()

    def initial_state(self, host: Host, absorbers) -> tuple[int, np.ndarray]:
        """The state a first solve starts from (solver hook): the seed grid, no added point.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        (int, numpy.ndarray)
            The number of constraint slots (`slots`) and the added peak frequencies, Hz
            (empty, shape ``(0,)``).
        """
        return (self.slots(len(absorbers)), np.zeros(0))

    def structure(self, state) -> int:
        """The part of the state that fixes a compiled solver's shape (solver hook).

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The objective's state: the slot count and the added peak frequencies (Hz).

        Returns
        -------
        int
            The slot count: a solver is rebuilt when it changes.
        """
        return state[0]

    def parameter_values(self, state, frequencies_hz=None) -> list[float]:
        """The compiled solver's objective parameters: the constraint frequencies (Hz).

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The objective's state: the slot count and the added peak frequencies (Hz).
        frequencies_hz : sequence of float, optional
            Constraint frequencies to use instead, Hz (one per slot).

        Returns
        -------
        list of float
            One frequency per slot, Hz: ``frequencies_hz`` if given, else [`exchange`][] of the
            seed grid and the added points.
        """
        if frequencies_hz is not None:
            return list(frequencies_hz)
        return list(self.exchange(self.grid_hz(), state[1], state[0]))

    def expressions(self, m, c, k, ma, ca, ka, p, state, links=None) -> list:
        """The epigraph quantities ``q_j`` as CasADi expressions (solver hook).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        p : casadi.SX
            The constraint frequencies, Hz: the parameter symbols of `parameter_values`, one per
            slot.
        state : (int, numpy.ndarray)
            The objective's state (not read: the frequencies come in ``p``).
        links : sequence or None, optional
            Per absorber ``None`` (a TMD) or ``(device, extra)``, as for
            `absorber_opt.design.response.dynamic_stiffness_parts`; None (default): every
            absorber a TMD.

        Returns
        -------
        list of casadi.SX
            ``(|X(f_j)| k / F)^2`` (dimensionless) at each slot's frequency; the solver bounds
            each by the epigraph level ``t``.
        """
        return self.symbolic_points(m, c, k, ma, ca, ka, p, links)

    def epigraph_upper(self, state) -> np.ndarray:
        """Upper bound of each ``q_j - t`` (optional solver hook).

        0 for the seed grid and the added points, +inf for the spare slots, which IPOPT then
        ignores (no barrier term), so the spares do not change the path of the solves.

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The objective's state: the slot count and the added peak frequencies (Hz).

        Returns
        -------
        numpy.ndarray
            The bounds, shape ``(slots,)``: 0.0 or ``inf``.
        """
        used = len(self.grid_hz()) + len(state[1])
        return np.where(np.arange(state[0]) < used, 0.0, math.inf)

    def epigraph_value(self, t: float) -> float:
        """The objective (peak amplification) at the epigraph level ``t`` (its square).

        Parameters
        ----------
        t : float
            The epigraph level, the squared amplification ``(|X| k / F)^2`` (dimensionless).

        Returns
        -------
        float
            ``sqrt(max(t, 0))``: the peak amplification, dimensionless.
        """
        return math.sqrt(max(t, 0.0))

    def epigraph_level(self, value: float) -> float:
        """The epigraph level ``t`` of an objective value (inverse of `epigraph_value`).

        Parameters
        ----------
        value : float
            A peak amplification, dimensionless.

        Returns
        -------
        float
            ``value^2``, the epigraph level.
        """
        return value * value

    def epigraph_scale(self, t: float) -> float:
        """The derivative d(objective)/dt at ``t``: it converts multipliers on ``t``.

        Parameters
        ----------
        t : float
            The epigraph level (squared amplification, dimensionless).

        Returns
        -------
        float
            ``1 / (2 sqrt(t))`` (``t`` floored at 1e-300).
        """
        return 1.0 / (2 * math.sqrt(max(t, 1e-300)))

    def refine(self, host: Host, absorbers, state, optimised: float) -> Refinement:
        """The verdict on a solved design (solver hook): is the epigraph the true peak?

        Done when the true peak is within ``rtol`` of the epigraph; else the true peaks above it
        are added (kept: dropping points lets a flat peak two-cycle), in more slots if they no
        longer fit (twice the added points' room).

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).
        state : (int, numpy.ndarray)
            The state the design was solved on: the slot count and the added peaks (Hz).
        optimised : float
            The epigraph level ``t`` the solver reached (squared amplification).

        Returns
        -------
        Refinement
            ``done``, or the next state, its status line and the level ``start_t`` (the true
            peak squared) to re-solve from; ``info`` holds ``epigraph_value`` and
            ``constraint_points``.
        """
        slots, added = state
        fp, ap = self.peaks(host, absorbers)
        peak2 = float(ap.max()) ** 2
        info = {
            "epigraph_value": self.epigraph_value(optimised),
            "constraint_points": len(self.grid_hz()) + len(added),
        }
        if peak2 <= optimised * (1 + self.rtol):
            return Refinement(True, state, info=info)
        added = np.concatenate([added, fp[ap**2 > optimised]])
        if len(self.grid_hz()) + len(added) > slots:
            slots = len(self.grid_hz()) + 2 * len(added)
        info["constraint_points"] = len(self.grid_hz()) + len(added)
        status = (
            f"hinf refinement not converged: true peak {math.sqrt(peak2):.9g} above the epigraph"
        )
        return Refinement(False, (slots, added), status, peak2, info)


def dimensionless_state_space(host: Host, absorbers: Sequence[Absorber]):
    """``(A, B)`` of host + absorbers in dimensionless form.

    Time is in ``1/omega_n`` and force in ``k_host``: matrices M/m, C/sqrt(k m), K/k, so the
    output ``x_0`` is ``k X`` and the frequency is ``nu = omega/omega_n``. In SI units the
    system loses ~8 digits to the spread of k/m and 1/m_a.

    Parameters
    ----------
    host : Host
        The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
    absorbers : sequence of Absorber
        The absorbers attached to it (may be empty: the bare host).

    Returns
    -------
    A : numpy.ndarray
        State matrix of ``z = (x, x')``, shape ``(2 (N + 1), 2 (N + 1))``, dimensionless.
    B : numpy.ndarray
        Input matrix of the force on the host (dof 0), shape ``(2 (N + 1), 1)``.

    Raises
    ------
    ValueError
        A device without mass, damping and stiffness matrices (``series``, ``hysteretic``).
    """
    m, k = host.mass, host.stiffness
    M, C, K = system_matrices(host, absorbers)
    return first_order_matrices(M / m, C / math.sqrt(k * m), K / k)


def band_integral(A: np.ndarray, B: np.ndarray, lo: float, hi: float) -> float:
    """Exact ``integral_lo^hi |e_0^T (i nu I - A)^-1 B|^2 d nu`` by partial fractions.

    With the poles ``lambda_k`` and residues ``r_k`` of ``H(s) = sum_k r_k/(s - lambda_k)``,
    ``|H(i nu)|^2 = sum_kl r_k conj(r_l) / ((i nu - lambda_k)(-i nu - conj(lambda_l)))``;
    each term integrates in closed form to
    ``r_k conj(r_l) (E_k + conj(E_l)) / -(lambda_k + conj(lambda_l))`` with
    ``E_k = -i [ln(i hi - lambda_k) - ln(i lo - lambda_k)]`` (a stable pole keeps
    ``i nu - lambda_k`` in the right half-plane, so the principal logarithm is continuous).
    Falls back to adaptive quadrature (breakpoints at the resonances) for an undamped pole
    outside the band (its terms are 0/0) and when the eigenvector basis is too
    ill-conditioned for the sum to keep its digits.

    Parameters
    ----------
    A : numpy.ndarray
        Dimensionless state matrix, shape ``(n, n)`` (as [`dimensionless_state_space`][]
        gives it).
    B : numpy.ndarray
        Input matrix, shape ``(n, 1)``; the output is state 0.
    lo, hi : float
        The band in dimensionless frequency ``nu = omega / omega_n``, ``0 <= lo < hi``.

    Returns
    -------
    float
        The integral (dimensionless); ``inf`` for an undamped resonance inside the band
        (no finite mean square) or an unstable pole.
    """
    lam, V = np.linalg.eig(A)
    undamped = lam.real >= -1e-12 * np.abs(lam)
    if np.any(undamped & (np.abs(lam.imag) >= lo) & (np.abs(lam.imag) <= hi)) or np.any(
        lam.real > 1e-12 * np.abs(lam)
    ):
        return math.inf  # an undamped resonance in the band (or an unstable pole)
    if np.any(undamped):  # outside the band: finite, but the sum's terms are 0/0
        return _band_quad(A, B, lo, hi, lam)
    try:
        r = V[0, :] * np.linalg.solve(V, B[:, 0])
    except np.linalg.LinAlgError:
        r = None
    if r is not None:
        E = -1j * (np.log(1j * hi - lam) - np.log(1j * lo - lam))
        T = np.outer(r, r.conj()) * (E[:, None] + E.conj()[None, :])
        T = T / -(lam[:, None] + lam.conj()[None, :])
        total = float(T.sum().real)
        # rounding of the terms is ~eps * cond(V) * sum|T|: trust the sum to ~1e-10
        if total > 0 and np.finfo(float).eps * np.linalg.cond(V) * np.abs(T).sum() < 1e-10 * total:
            return total
    return _band_quad(A, B, lo, hi, lam)


def _band_quad(A, B, lo, hi, lam) -> float:
    """Adaptive quadrature of the band integral, split at the resonances inside the band."""
    import scipy.integrate

    n = A.shape[0]
    eye = np.eye(n)

    def f(nu):
        return abs(np.linalg.solve(1j * nu * eye - A, B[:, 0])[0]) ** 2

    pts = sorted({float(x) for x in np.abs(lam.imag) if lo < x < hi})
    edges = [lo, *pts, hi]
    return float(
        sum(
            scipy.integrate.quad(f, a, b, epsabs=0, epsrel=1e-13, limit=500)[0]
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        )
    )


def pole_following_edges(lo: float, hi: float, poles: np.ndarray) -> np.ndarray:
    """Panel edges on ``[lo, hi]`` graded to the given poles, for Gauss-Legendre panels.

    Panels march from ``lo`` with length ``h = d/2``, ``d`` the distance from the panel's
    start to the nearest singularity of ``|H(i nu)|^2`` (``Im lambda + i |Re lambda|`` for
    each pole ``lambda``, conjugates included). Every singularity then lies at least
    ``d/2`` from its panel, outside the panel's Bernstein ellipse of parameter ~5.8, so an
    ``n``-point rule is accurate to ~5.8^(-2 n) (6 points: ~6e-10) relative to the local
    integrand, however narrow the resonance. Splitting a panel keeps that bound, so the
    union of several such edge sets serves all their designs. The number of panels grows
    with the log of the band's width over the smallest pole damping.

    Parameters
    ----------
    lo, hi : float
        The interval's ends, ``lo < hi``, in the unit of the poles (the design's
        dimensionless frequency ``nu = omega / omega_n`` in `H2.rule`).
    poles : numpy.ndarray
        Complex poles, shape ``(n_poles,)``, in the same unit (eigenvalues of the state
        matrix); may be empty (one panel).

    Returns
    -------
    numpy.ndarray
        Ascending edges from ``lo`` to ``hi``, shape ``(n_panels + 1,)``.
    """
    pr = poles.imag
    pi_ = np.maximum(np.abs(poles.real), 1e-300)
    tiny = 1e-12 * max(abs(hi), 1.0)
    edges = [lo]
    x = lo
    while x < hi:
        d = float(np.min(np.hypot(x - pr, pi_))) if len(pr) else hi - lo
        x = min(hi, x + max(0.5 * d, tiny))
        edges.append(x)
    return np.asarray(edges)


def gauss_panels(edges: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of an ``order``-point Gauss-Legendre rule on each panel.

    Parameters
    ----------
    edges : numpy.ndarray
        Ascending panel edges, shape ``(n_panels + 1,)``, in any unit of the variable of
        integration (rad/s in `H2.rule`).
    order : int
        Gauss-Legendre points per panel.

    Returns
    -------
    nodes : numpy.ndarray
        The nodes, panel by panel, shape ``(n_panels * order,)``, in the unit of ``edges``.
    weights : numpy.ndarray
        Their weights, shape ``(n_panels * order,)``, in the unit of ``edges``.
    """
    gx, gw = np.polynomial.legendre.leggauss(order)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    return (mid[:, None] + half[:, None] * gx).ravel(), (half[:, None] * gw).ravel()


@dataclass(frozen=True)
class H2:
    """Mean-square amplification under white-noise force, all frequencies or a band (Hz).

    `value` is exact: the Lyapunov equation over all frequencies, partial fractions
    over the poles for a band ([`band_integral`][]). The band form the solvers optimise is
    a quadrature whose nodes follow the poles of given designs ([`rule`][]); a fixed grid
    lets the optimiser hide narrow resonances between its nodes. The solvers re-build the
    rule for the poles of their optimum and re-solve until the objective they optimised
    agrees with `value` within ``rtol`` (at most ``max_rounds`` solves), and report
    a failure otherwise.

    Parameters
    ----------
    band_hz : (float, float) or None, optional
        ``(low, high)``, Hz, ``0 <= low < high``; default None: all frequencies (exact, from
        the Lyapunov equation). With ``bands_hz``, their envelope.
    nodes : int, optional
        About the number of nodes of the uniform base grid kept in every rule (panels of
        6 Gauss-Legendre points; default 48).
    rtol : float, optional
        Largest relative gap (-) between the optimised quadrature value and the exact
        `value` (default 1e-8).
    max_rounds : int, optional
        Most solves, each on a re-graded rule, before reporting a failure (default 8).
    bands_hz : tuple of (float, float), optional
        A modal host's union of bands, Hz (its problem integrates over each); default
        empty: ``band_hz`` alone.
    response : Response or None, optional
        What it measures, as [`Drive`][]'s ``response``; default None: the host
        displacement under a force.
    """

    band_hz: tuple[float, float] | None = None
    nodes: int = 48
    rtol: float = 1e-8
    max_rounds: int = 8
    bands_hz: tuple[tuple[float, float], ...] = ()
    response: Response | None = None
    kind = "h2"

    def rule(self, host: Host | None, designs: Sequence[Sequence[Absorber]] = ()):
        """Nodes (rad/s) and weights of the band quadrature, graded to the poles of designs.

        The poles of every design in ``designs`` grade the panels (see
        [`pole_following_edges`][]), on top of a uniform base grid of about ``nodes`` points;
        every panel gets a 6-point Gauss-Legendre rule.

        Parameters
        ----------
        host : Host or None
            The 1-DOF host the designs are attached to (its ``omega_n`` scales the poles); may
            be None when ``designs`` is empty.
        designs : sequence of sequence of Absorber, optional
            The designs whose poles grade the panels; default none: the base grid alone.

        Returns
        -------
        nodes : numpy.ndarray
            Angular frequencies over the band, rad/s, shape ``(n_nodes,)``.
        weights : numpy.ndarray
            Their quadrature weights, rad/s, shape ``(n_nodes,)``.
        """
        lo, hi = (TWO_PI * f for f in self.band_hz)
        edges = [np.linspace(lo, hi, max(1, self.nodes // 6) + 1)]
        for absorbers in designs:
            wn = math.sqrt(host.stiffness / host.mass)
            A, _ = dimensionless_state_space(host, absorbers)
            edges.append(pole_following_edges(lo / wn, hi / wn, np.linalg.eigvals(A)) * wn)
        merged = np.unique(np.concatenate(edges))
        # drop slivers left by merging (a panel split in two stays accurate either way)
        keep = np.concatenate([[True], np.diff(merged) > 1e-9 * (hi - lo), [True]])[:-1]
        merged = merged[keep]
        merged[-1] = hi
        return gauss_panels(merged, 6)

    def value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """The exact objective of a design, numpy.

        Over all frequencies by the Lyapunov equation, over a band by partial fractions
        ([`band_integral`][]); another measured response by its own state space or an adaptive
        quadrature.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        float
            ``(1/omega_n) integral |X(omega) k_host / F|^2 d omega`` (per unit white-noise force
            PSD, dimensionless); ``inf`` for an undamped resonance inside the band.
        """
        if self.response is not None:
            return self._response_value(host, absorbers)
        A, B = dimensionless_state_space(host, absorbers)
        if self.band_hz is None:
            import scipy.linalg  # here: scipy costs the start-up of every command ~0.3 s

            P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
            return float(math.pi * P[0, 0])
        wn = math.sqrt(host.stiffness / host.mass)
        lo, hi = (TWO_PI * f / wn for f in self.band_hz)
        return band_integral(A, B, lo, hi)

    def _response_value(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """`value` of another response: the Lyapunov solve over all frequencies, an
        adaptive quadrature split at the resonances over a band."""
        resp = self.response
        A, B, C = (
            resp.state_space(host, absorbers)
            if self.band_hz is None
            else (*dimensionless_state_space(host, absorbers), None)
        )
        if self.band_hz is None:
            import scipy.linalg

            P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
            return float(math.pi * np.trace(C @ P @ C.T))
        from scipy import integrate

        wn = math.sqrt(host.stiffness / host.mass)
        lo, hi = (TWO_PI * f / wn for f in self.band_hz)
        poles = np.abs(np.linalg.eigvals(A).imag)
        edges = [lo, *sorted({float(x) for x in poles if lo < x < hi}), hi]

        def f(nu):
            return float(resp.amplitude(nu * wn / TWO_PI, host, absorbers) ** 2)

        return float(
            sum(
                integrate.quad(f, a, b, epsabs=0, epsrel=1e-13, limit=500)[0]
                for a, b in zip(edges[:-1], edges[1:], strict=True)
            )
        )

    def quadrature_value(self, host: Host, absorbers: Sequence[Absorber], rule) -> float:
        """The band objective as the quadrature ``rule`` gives it (numpy).

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).
        rule : (numpy.ndarray, numpy.ndarray)
            Nodes (rad/s) and weights (rad/s), shape ``(n_nodes,)`` each, as `rule` gives them.

        Returns
        -------
        float
            ``sum_i w_i |X(omega_i) k / F|^2 / omega_n``, dimensionless.
        """
        nodes, weights = rule
        amp = _amplitude(self.response)(nodes / TWO_PI, host, absorbers)
        return float(np.dot(weights, amp**2) / math.sqrt(host.stiffness / host.mass))

    def symbolic(self, m, c, k, ma, ca, ka, rule=None):
        """CasADi expression of the same value (MX or numbers, not SX).

        Over a band: the quadrature ``rule`` (default: the base grid), as a numpy callback with
        exact derivatives ([`absorber_opt.design.h2_quadrature`][]); over all frequencies: a
        call of the Lyapunov callback of [`absorber_opt.design.h2_lyapunov`][].

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        rule : (numpy.ndarray, numpy.ndarray), optional
            Nodes (rad/s) and weights (rad/s) of a band quadrature; default `rule` without
            designs (the uniform base grid). Not read over all frequencies.

        Returns
        -------
        casadi.MX
            The mean-square amplification, dimensionless.
        """
        if self.response is not None:
            return self._response_symbolic(m, c, k, ma, ca, ka, rule)
        if self.band_hz is not None:
            # numpy quadrature with exact gradient and Hessian in a CasADi callback
            # (absorber_opt.design.h2_quadrature): as SX on the column of nodes, the symbolic
            # Hessian's construction took most of a solve (~90 s for 16 absorbers)
            from absorber_opt.design.h2_quadrature import band_expression

            nodes, weights = self.rule(None, ()) if rule is None else rule
            return band_expression(m, c, k, ma, ca, ka, nodes, weights)
        # Over all frequencies: a CasADi callback solving the Lyapunov equation in numpy with
        # exact adjoint gradient and Hessian (absorber_opt.design.h2_lyapunov). The
        # expression it replaces, the Lyapunov equation as one Kronecker linear system of
        # n^2 unknowns (n = 2 (N + 1) states), cost ~n^6: about 400 s for N = 16.
        from absorber_opt.design.h2_lyapunov import h2_expression

        return h2_expression(m, c, k, ma, ca, ka)

    def _response_symbolic(self, m, c, k, ma, ca, ka, rule=None):
        """[`symbolic`][] of another response: over all frequencies the Lyapunov callback
        on its constant input and output vectors; over a band the quadrature of its
        squared magnitude, as CasADi operations on the column of nodes."""
        import casadi as cs

        if self.band_hz is None:
            from absorber_opt.design.h2_lyapunov import h2_expression

            vectors = self.response.lyapunov_vectors(len(ma))
            return h2_expression(m, c, k, ma, ca, ka, vectors)
        nodes, weights = self.rule(None, ()) if rule is None else rule
        mag2 = self.response.mag2(cs.DM(np.asarray(nodes, float)), m, c, k, ma, ca, ka)
        return cs.dot(cs.DM(np.asarray(weights, float)), mag2) / cs.sqrt(k / m)

    # ---------------------------------------------------------------- solver hooks
    # state over a band: (host, designs whose poles grade the quadrature); else None
    epigraph = False

    # MX: both forms are calls of numpy callbacks (called from SX, CasADi evaluated the
    # Hessian callback once per design variable)
    symbol = "MX"

    def initial_state(self, host: Host, absorbers) -> object:
        """The state a first solve starts from (solver hook).

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).

        Returns
        -------
        None or (Host, tuple)
            None over all frequencies (exact); over a band the host and the one design
            ``(tuple(absorbers),)`` whose poles grade the first quadrature.
        """
        return None if self.band_hz is None else (host, (tuple(absorbers),))

    def structure(self, state) -> object:
        """The part of the state that fixes a compiled solver's shape (solver hook).

        Parameters
        ----------
        state : None or (Host, tuple)
            The objective's state: None over all frequencies; over a band the host and the
            designs (tuples of absorbers) whose poles grade the quadrature.

        Returns
        -------
        object
            The state itself: a new quadrature has a new size, so every new state rebuilds.
        """
        return state  # a new rule has a new size: rebuild

    def parameter_values(self, state, **overrides) -> list[float]:
        """The compiled solver's objective parameters (solver hook): none.

        Parameters
        ----------
        state : None or (Host, tuple)
            The objective's state: None over all frequencies; over a band the host and the
            designs (tuples of absorbers) whose poles grade the quadrature.
        **overrides
            Parameter overrides by name; ``h2`` has no parameters, so none is read.

        Returns
        -------
        list of float
            Empty.
        """
        return []

    def expressions(self, m, c, k, ma, ca, ka, p, state):
        """The objective as a CasADi expression of the solver's symbols (solver hook).

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m): numbers, or the compiled
            solver's host parameters.
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg; ``m + b`` for a grounded TMDI), damping (N s/m) and
            stiffness (N/m), as numbers or CasADi expressions of the design variables.
        p : casadi.MX
            The objective's parameter symbols (none for ``h2``; not read).
        state : None or (Host, tuple)
            The objective's state: None over all frequencies; over a band the host and the
            designs (tuples of absorbers) whose poles grade the quadrature.

        Returns
        -------
        casadi.MX
            [`symbolic`][] on the state's quadrature rule (over a band) or the Lyapunov
            callback (over all frequencies), dimensionless.
        """
        if state is None:
            return self.symbolic(m, c, k, ma, ca, ka)
        return self.symbolic(m, c, k, ma, ca, ka, self.rule(*state))

    def refine(self, host: Host, absorbers, state, optimised: float) -> Refinement:
        """The verdict on a solved design (solver hook): was the quadrature exact enough?

        Over a band: done when the quadrature value the solver optimised agrees with the exact
        value within ``rtol``; else the quadrature is graded to this design too. Over all
        frequencies the expression is exact: always done.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it (may be empty: the bare host).
        state : None or (Host, tuple)
            The objective's state: None over all frequencies; over a band the host and the
            designs (tuples of absorbers) whose poles grade the quadrature.
        optimised : float
            The objective value the solver reached (dimensionless).

        Returns
        -------
        Refinement
            ``done``, or the state with this design added and a status line; ``info`` holds
            ``quadrature_nodes`` and ``quadrature_relative_error``.
        """
        if state is None:
            return Refinement(True, state)
        exact = self.value(host, absorbers)
        gap = abs(optimised - exact) / abs(exact) if math.isfinite(exact) else math.inf
        info = {"quadrature_nodes": len(self.rule(*state)[0]), "quadrature_relative_error": gap}
        if gap <= self.rtol:
            return Refinement(True, state, info=info)
        status = (
            f"h2 band quadrature not converged: the optimised value differs from the "
            f"exact one by {gap:.1e} (relative)"
        )
        return Refinement(False, (state[0], (*state[1], tuple(absorbers))), status, None, info)


Objective = Drive | HInf | H2


def drive(
    frequencies_hz: Sequence[float],
    weights: Sequence[float] | None = None,
    *,
    output=None,
    load: str = "force",
    motion: str = "relative",
) -> Drive:
    """Weighted amplification at the excitation frequencies; equal unit weights default.

    Parameters
    ----------
    frequencies_hz : sequence of float
        The excitation frequencies, Hz (at least one).
    weights : sequence of float, optional
        One dimensionless weight per frequency; default 1 each.
    output : str, Output, dict or sequence of them, optional
        What is measured (see [`response_of`][absorber_opt.design.outputs.response_of]):
        a quantity name at the host, an ``Output``, a dict of its fields, or several.
        Default None: the host displacement.
    load : {"force", "base"}
        A harmonic force on the host, or a harmonic acceleration of its base.
    motion : {"relative", "absolute"}
        Motion relative to the base or absolute (different under base excitation only).

    Returns
    -------
    Drive
        The objective ``sum_j w_j |X(f_j)| k_host / F`` (dimensionless).

    Raises
    ------
    ValueError
        No frequency, or not one weight per frequency.
    """
    f = tuple(float(x) for x in frequencies_hz)
    w = tuple(float(x) for x in weights) if weights is not None else (1.0,) * len(f)
    if not f or len(w) != len(f):
        raise ValueError("drive needs at least one frequency and one weight per frequency")
    resp = response_of(output, load, motion)
    return Drive(f, w) if resp is None else Drive(f, w, resp)


def hinf(
    band_hz: tuple[float, float] | Sequence[tuple[float, float]],
    *,
    output=None,
    load: str = "force",
    motion: str = "relative",
    **options,
) -> HInf:
    """Peak amplification over the band, or over the union of several bands.

    Overlapping or touching bands are merged; a union that is one interval gives the same
    objective as that single band.

    Parameters
    ----------
    band_hz : (float, float) or sequence of (float, float)
        ``(low, high)`` in Hz, ``0 < low < high``, or several such pairs, e.g.
        ``hinf([[19.0, 21.0], [38.0, 42.0]])``.
    output : str, Output, dict or sequence of them, optional
        What is measured (see [`response_of`][absorber_opt.design.outputs.response_of]):
        a quantity name at the host, an ``Output``, a dict of its fields, or several.
        Default None: the host displacement.
    load : {"force", "base"}
        A harmonic force on the host, or a harmonic acceleration of its base.
    motion : {"relative", "absolute"}
        Motion relative to the base or absolute (different under base excitation only).
    **options
        Fields of [`HInf`][] (``grid``, ``rtol``, ``max_rounds``).

    Returns
    -------
    HInf
        The objective ``max_f |X(f)| k_host / F`` over the band(s) (dimensionless).

    Raises
    ------
    ValueError
        A band without ``0 < low < high``, or no band.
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
    merged = merge_bands(bands)
    resp = response_of(output, load, motion)
    if resp is not None:
        options["response"] = resp
    if len(merged) == 1:
        return HInf(merged[0], **options)
    return HInf((merged[0][0], merged[-1][1]), bands_hz=tuple(merged), **options)


def merge_bands(bands: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The union of frequency bands as disjoint sorted bands.

    Overlapping or touching bands are merged.

    Parameters
    ----------
    bands : sequence of (float, float)
        ``(low, high)`` bands, Hz, in any order.

    Returns
    -------
    list of (float, float)
        Disjoint bands, Hz, sorted by their low end.
    """
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(bands):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def speed_bands_hz(
    speed_range_rpm: tuple[float, float], orders: Sequence[int]
) -> list[tuple[float, float]]:
    """Frequency bands (Hz) swept by rotor orders over a rotor-speed range (rpm).

    The band of order ``n`` is ``[n rpm_low / 60, n rpm_high / 60]``: e.g. 1200 rpm +/- 5 %
    with orders 1 and 2 gives ``[(19, 21), (38, 42)]``.

    Parameters
    ----------
    speed_range_rpm : (float, float)
        ``(low, high)`` rotor speed, rpm, ``0 < low < high``.
    orders : sequence of int
        The rotor orders (1 for 1/rev, 2 for 2/rev, ...).

    Returns
    -------
    list of (float, float)
        One ``(low, high)`` band in Hz per order, in the order given.
    """
    lo, hi = (float(x) for x in speed_range_rpm)
    if not 0 < lo < hi:
        raise ValueError(f"speed range must satisfy 0 < low < high, got {speed_range_rpm}")
    return [(n * lo / 60.0, n * hi / 60.0) for n in orders]


def h2(
    band_hz: tuple[float, float] | None = None,
    *,
    output=None,
    load: str = "force",
    motion: str = "relative",
    **options,
) -> H2:
    """Mean-square amplification under white noise, over all frequencies or a band.

    Parameters
    ----------
    band_hz : (float, float), optional
        ``(low, high)`` in Hz, ``0 <= low < high``; default None: all frequencies (exact,
        from the Lyapunov equation).
    output : str, Output, dict or sequence of them, optional
        What is measured (see [`response_of`][absorber_opt.design.outputs.response_of]):
        a quantity name at the host, an ``Output``, a dict of its fields, or several.
        Default None: the host displacement.
    load : {"force", "base"}
        A harmonic force on the host, or a harmonic acceleration of its base.
    motion : {"relative", "absolute"}
        Motion relative to the base or absolute (different under base excitation only).
        Over all frequencies only the displacement, velocity and stroke of relative
        motion; others need a band.
    **options
        Fields of [`H2`][] (``nodes``, ``rtol``, ``max_rounds``).

    Returns
    -------
    H2
        The objective ``(1/omega_n) integral |X(omega) k_host|^2 d omega`` (dimensionless).

    Raises
    ------
    ValueError
        A band without ``0 <= low < high``, or an output that needs a band.
    """
    resp = response_of(output, load, motion)
    if resp is not None:
        if band_hz is None:
            resp.lyapunov_vectors(
                max([o.at for o in resp.outputs if o.at is not None], default=-1) + 1
            )  # refuses an infinite one now
        options["response"] = resp
    if band_hz is not None:
        lo, hi = (float(x) for x in band_hz)
        if not 0 <= lo < hi:
            raise ValueError(f"h2 band must satisfy 0 <= low < high, got {band_hz}")
        band_hz = (lo, hi)
    return H2(band_hz, **options)


def psd_h2(spectrum=None, **options):
    """Mean square under a force of PSD ``spectrum`` (imported when used).

    See `absorber_opt.design.spectra.psd_h2`, which this calls.

    Parameters
    ----------
    spectrum : RationalSpectrum or TableSpectrum or str or os.PathLike
        The force spectrum: `kanai_tajimi` or `rotor_harmonics` (exact, by Lyapunov), a
        table (`band_white`, `read_spectrum`), or the path of a CSV table. None is refused.
    **options
        ``output``, ``load`` and ``motion`` as for [`h2`][] (any spectrum; under a rational
        one, an infinite mean square is refused), and fields of ``H2``
        (``nodes``, ``rtol``, ``max_rounds``) for a table spectrum; a rational spectrum
        takes none.

    Returns
    -------
    RationalPSDH2 or TablePSDH2
        The spectrum-weighted mean-square objective (kind ``"psd_h2"``).

    Raises
    ------
    ValueError
        No spectrum, options given with a rational spectrum, or a response whose mean
        square under it is infinite.
    """
    from absorber_opt.design.spectra import psd_h2 as factory

    return factory(spectrum, **options)


def chatter(band_hz: tuple[float, float], **options):
    """Chatter objective over the band (imported when used).

    See `absorber_opt.design.chatter.chatter`, which this calls: the largest ``-Re H k``
    over the band, whose inverse sets the stable depth of cut.

    Parameters
    ----------
    band_hz : (float, float)
        ``(low, high)`` chatter frequencies, Hz, ``0 < low < high``.
    **options
        Fields of ``Chatter`` as of [`HInf`][] (``grid``, ``rtol``, ``max_rounds``).

    Returns
    -------
    Chatter
        The objective ``max_f -Re H(f) k_host`` over the band (dimensionless).

    Raises
    ------
    ValueError
        A band without ``0 < low < high``.
    """
    from absorber_opt.design.chatter import chatter as factory

    return factory(band_hz, **options)


#: The objective registry: name -> factory of the objective (``drive(frequencies_hz)``,
#: ``hinf(band_hz)``, ``h2(band_hz)``, ``psd_h2(spectrum)``, ``chatter(band_hz)``, and any
#: added with :func:`register_objective`).
OBJECTIVES: dict = {"drive": drive, "hinf": hinf, "h2": h2, "psd_h2": psd_h2, "chatter": chatter}


def register_objective(name: str, factory) -> None:
    """Register an objective factory under ``name`` (replacing a user's, never a built-in).

    Parameters
    ----------
    name : str
        The objective's name (its ``kind``), not one of ``BUILTIN_KINDS``: the solvers and
        studies switch on those.
    factory : callable
        ``factory(*args, **kwargs)`` returning an objective object: a ``kind`` and the
        hooks the solvers read (see the module docstring).

    Raises
    ------
    ValueError
        An empty name, a built-in's name, or a factory that is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("an objective needs a non-empty name")
    if name in BUILTIN_KINDS:
        raise ValueError(f"objective {name!r} is built in: register yours under another name")
    if not callable(factory):
        raise ValueError(f"objective {name!r}: the factory must be callable")
    OBJECTIVES[name] = factory


def objective_spec(objective, bands_hz: Sequence[tuple[float, float]] = ()) -> tuple[str, tuple]:
    """The kind and bands (Hz) of an objective given as an object or by name.

    Parameters
    ----------
    objective : Objective or str
        ``drive(...)``, ``hinf(bands)``, ``h2(band)``, or ``"drive"``, ``"hinf"``, ``"h2"``.
    bands_hz : sequence of (float, float)
        The bands of an objective given by name, Hz.

    Returns
    -------
    (str, tuple)
        The kind and its bands (empty for ``drive``).
    """
    if isinstance(objective, str):
        if objective not in OBJECTIVES:
            known = ", ".join(repr(k) for k in OBJECTIVES)
            raise ValueError(f"objective must be one of {known}, got {objective!r}")
        if objective not in ("drive", "hinf", "h2"):
            raise ValueError(_not_modal(objective))
        return objective, tuple(tuple(b) for b in bands_hz)
    if callable(getattr(objective, "on_response", None)):  # written once, for every host
        return objective.kind, ()
    kind = objective.kind
    if kind == "hinf":
        return kind, tuple(objective.intervals)
    if kind == "h2":
        if objective.bands_hz:
            return kind, tuple(objective.bands_hz)
        if objective.band_hz is None:
            raise ValueError("h2 on a modal host needs a band: h2((low_hz, high_hz))")
        return kind, (tuple(objective.band_hz),)
    if kind == "drive":
        return kind, ()
    raise ValueError(_not_modal(kind))


def _not_modal(kind: str) -> str:
    """The one line refusing an objective a modal host cannot take."""
    return (
        f"objective {kind!r} is not available on a modal host: it has no "
        "on_response(response, design) hook (absorber_opt.design.objectives.OnResponse)"
    )


#: the built-in objectives' kinds: the solvers and studies switch on them
BUILTIN_KINDS = ("drive", "hinf", "h2", "psd_h2", "chatter")


def refuse_builtin_kind(objective) -> None:
    """Refuse a user's objective whose ``kind`` is a built-in's (ValueError, one line): the
    solvers switch on ``kind`` (a modal ``"drive"`` rebuilt the built-in drive
    in its place, silently), so a user objective takes a name of its own.

    Parameters
    ----------
    objective : object
        The objective given to ``minimize``.

    Raises
    ------
    ValueError
        An objective of kind ``drive``, ``hinf``, ``h2``, ``psd_h2`` or ``chatter`` that is
        an ``on_response`` objective or not of that built-in's class.
    """
    kind = getattr(objective, "kind", None)
    if kind not in BUILTIN_KINDS:
        return
    if callable(getattr(objective, "on_response", None)) or not isinstance(
        objective, _builtin_classes(kind)
    ):
        raise ValueError(
            f"objective kind {kind!r} is a built-in objective's: give your objective a "
            "kind of its own (its registered name)"
        )


def _builtin_classes(kind: str) -> tuple[type, ...]:
    """The classes of a built-in kind (the solvers read their fields by kind)."""
    if kind == "psd_h2":  # imported only for its kind: spectra loads scipy.sparse
        from absorber_opt.design.spectra import RationalPSDH2, TablePSDH2

        return (RationalPSDH2, TablePSDH2)
    if kind == "chatter":  # chatter imports this module
        from absorber_opt.design.chatter import Chatter

        return (Chatter,)
    return {"drive": (Drive,), "hinf": (HInf,), "h2": (H2,)}[kind]


def objective_by_name(name: str, **arguments):
    """The objective a registered factory builds from ``arguments`` (``minimize(name, ...)``).

    Parameters
    ----------
    name : str
        A name of ``OBJECTIVES`` (e.g. one added by [`register_objective`][]).
    **arguments
        The factory's keyword arguments (e.g. ``frequencies_hz=[18.0, 22.0]``).

    Returns
    -------
    object
        The objective object.

    Raises
    ------
    ValueError
        One line: an unknown name, or arguments the factory does not take.
    """
    if name not in OBJECTIVES:
        known = ", ".join(repr(k) for k in OBJECTIVES)
        raise ValueError(f"objective must be one of {known}, got {name!r}")
    try:
        return OBJECTIVES[name](**arguments)
    except TypeError as err:
        raise ValueError(f"objective {name!r}: {err}") from None


def band_objective(kind: str, bands_hz: Sequence[tuple[float, float]]) -> Objective:
    """The objective object of a kind over bands (Hz).

    ``hinf`` over their union, ``h2`` over one band or the union of several.

    Parameters
    ----------
    kind : {"hinf", "h2"}
        The objective's kind (any other is taken as ``h2``).
    bands_hz : sequence of (float, float)
        ``(low, high)`` bands, Hz, at least one.

    Returns
    -------
    HInf or H2
        The objective over the bands; a several-band ``h2`` keeps their envelope in
        ``band_hz`` and the bands in ``bands_hz``.
    """
    if kind == "hinf":
        return hinf(list(bands_hz))
    if len(bands_hz) == 1:
        return h2(tuple(bands_hz[0]))
    lo, hi = min(b[0] for b in bands_hz), max(b[1] for b in bands_hz)
    return H2((lo, hi), bands_hz=tuple(tuple(b) for b in bands_hz))
