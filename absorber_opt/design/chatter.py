"""The chatter objective: the most negative real part of the tool-point FRF over a band.

In regenerative chatter of a single-mode machining model, the limiting stable depth of cut
is ``b_lim = -1 / (2 K_s min_omega Re H(omega))`` (Tlusty; ``K_s`` the cutting stiffness,
``H`` the tool-point receptance, m/N): the stability limit is set by the minimum of the real
part, not by the peak of ``|H|``. An absorber for chatter therefore maximises
``min Re H`` over the band of chatter frequencies, which is the objective

    J = max_{f in band} -Re H(f) k_host      (dimensionless, like ``hinf``)

so ``b_lim = 1 / (2 K_s J / k_host)`` grows as ``1/J``. `Chatter` reuses the
machinery of [`HInf`][]: epigraph points on a log grid,
then after each solve the true local maxima of ``-Re H k`` (located on the numpy twin:
dense grid, vectorised golden-section polish) are added until the true maximum is within
``rtol`` of the epigraph level. The epigraph level is ``J`` itself (not its square: ``-Re H``
is smooth and may change sign). The epigraph level is bounded below by 0 in the solvers:
over a band where ``Re H > 0`` everywhere (below every resonance) ``J < 0`` and any design
is as good to them; such a band is not a chatter band.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.objectives import TWO_PI, HInf, Refinement, _golden_max
from absorber_opt.design.response import receptance, receptance_parts


def negative_real_part(frequency_hz, host: Host, absorbers: Sequence[Absorber]) -> np.ndarray:
    """``-Re H(f) k_host`` (-) at the frequencies (Hz).

    Parameters
    ----------
    frequency_hz : float or numpy.ndarray
        Frequencies, Hz: a number or an array of shape ``(n_freq,)``.
    host : Host
        The 1-DOF host; its stiffness (N/m) normalises the receptance.
    absorbers : sequence of Absorber
        The absorbers on the host.

    Returns
    -------
    numpy.ndarray
        ``-Re H k_host`` (dimensionless), the shape of ``frequency_hz``: positive where
        the real part of the receptance is negative (the chatter side).
    """
    return -np.real(receptance(frequency_hz, host, absorbers)) * host.stiffness


@dataclass(frozen=True)
class Chatter(HInf):
    """``max -Re H k_host`` over ``band_hz`` (module docstring); ``hinf``'s options.

    The epigraph points are the seed grid and one *tracked* point per interior local
    maximum of the last design: its frequency ``f_0`` a parameter, the constraint taken at
    the Newton point ``f_0 - q_f/q_ff`` of the design's own ``q = -Re H k`` (an expression
    of the design), which follows the maximum as the design moves, so the value constrained
    there is the true maximum to fourth order in the shift. Fixed points only (``hinf``'s
    exchange) let each solve slide the maximum into the gap beside its point: the error
    quartered per round (14 rounds for one absorber, no convergence in 300 s for four).
    """

    kind = "chatter"
    peak_tracking = False  # the tracking engine follows |H| peaks; chatter tracks its own

    @staticmethod
    def _band_peaks(lo: float, hi: float, host: Host, absorbers: Sequence[Absorber], _amp=None):
        """Frequencies (Hz) and values of the local maxima of ``-Re H k`` in ``[lo, hi]``
        (a band end counts when the maximum is there); ``_amp``, HInf's response hook, is
        not this objective's: it is always ``-Re H k``."""
        f = np.geomspace(lo, hi, 4001)
        a = negative_real_part(f, host, absorbers)
        i = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1
        fs, vals = _golden_max(f[i - 1], f[i + 1], host, absorbers, 1e-10, negative_real_part)
        fs, vals = list(fs), list(vals)
        for j in (0, len(f) - 1):
            if not fs or a[j] > max(vals):
                fs.append(float(f[j]))
                vals.append(float(a[j]))
        return np.array(fs), np.array(vals)

    def min_real_part(self, host: Host, absorbers: Sequence[Absorber]) -> float:
        """``min Re H`` over the band, m/N (the chatter limit's quantity).

        Parameters
        ----------
        host : Host
            The 1-DOF host (its stiffness in N/m converts the objective back to m/N).
        absorbers : sequence of Absorber
            The design.

        Returns
        -------
        float
            The most negative real part of the receptance over ``band_hz``, m/N: the limiting
            stable depth of cut is ``-1 / (2 K_s min Re H)``.
        """
        return -self.value(host, absorbers) / host.stiffness

    def _interior_maxima(self, host: Host, absorbers) -> np.ndarray:
        lo, hi = self.band_hz
        fp, _ = self.peaks(host, absorbers)
        return np.sort(fp[(fp > lo * (1 + 1e-9)) & (fp < hi * (1 - 1e-9))])

    # ---------------------------------------------------------------- solver hooks
    # state: (tracked slots, the frequencies tracked: interior maxima of the last design)
    def initial_state(self, host: Host, absorbers) -> tuple[int, np.ndarray]:
        """The solver state at the start design: tracked slots and the maxima to track.

        Parameters
        ----------
        host : Host
            The 1-DOF host.
        absorbers : sequence of Absorber
            The start design.

        Returns
        -------
        (slots, tracked) : (int, numpy.ndarray)
            The number of tracked slots (at least ``len(absorbers) + 3``; the unused
            ones are switched off) and the frequencies (Hz, sorted, shape ``(n_max,)``) of
            the start design's interior maxima of ``-Re H k``.
        """
        tracked = self._interior_maxima(host, absorbers)
        return (max(len(absorbers) + 3, len(tracked)), tracked)

    def structure(self, state) -> int:
        """The number of epigraph constraints: a solver is rebuilt when it changes.

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The solver state (tracked slots, tracked frequencies in Hz).

        Returns
        -------
        int
            The seed grid's points plus the tracked slots.
        """
        return len(self.grid_hz()) + state[0]

    def parameter_values(self, state, frequencies_hz=None) -> list[float]:
        """The numeric parameters of a compiled solver: the epigraph points' frequencies.

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The solver state (tracked slots, tracked frequencies in Hz).
        frequencies_hz : sequence of float, optional
            Frequencies (Hz) to use instead, one per constraint; default the seed grid,
            then the tracked maxima, then seed-grid midpoints in the unused slots.

        Returns
        -------
        list of float
            ``structure(state)`` frequencies, Hz. The unused slots' points are switched
            off by [`epigraph_upper`][].
        """
        if frequencies_hz is not None:
            return list(frequencies_hz)
        seed = self.grid_hz()
        spare = np.sqrt(seed[1:] * seed[:-1])[: state[0] - len(state[1])]  # switched off
        return [*seed, *state[1], *spare]

    def epigraph_upper(self, state) -> np.ndarray:
        """Upper bound of each ``q_j - t``: 0 for the used points, +inf for spare slots.

        Parameters
        ----------
        state : (int, numpy.ndarray)
            The solver state (tracked slots, tracked frequencies in Hz).

        Returns
        -------
        numpy.ndarray
            Shape ``(structure(state),)``: 0.0 for the seed grid and the tracked maxima,
            ``inf`` for the spare slots (IPOPT then ignores them).
        """
        used = len(self.grid_hz()) + len(state[1])
        return np.where(np.arange(self.structure(state)) < used, 0.0, math.inf)

    def expressions(self, m, c, k, ma, ca, ka, p, state) -> list:
        """``q = -Re H k`` at the seed grid, and at the Newton point of each tracked slot.

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m).
        ma, ca, ka : sequence
            Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): numbers or
            CasADi symbols.
        p : list or casadi.SX or casadi.MX
            The epigraph points' frequencies (Hz) as solver parameters, ``structure(state)``
            of them (the values of [`parameter_values`][]).
        state : (int, numpy.ndarray)
            The solver state (tracked slots, tracked frequencies in Hz).

        Returns
        -------
        list
            ``structure(state)`` scalar CasADi expressions of ``q`` (dimensionless): first
            at the seed grid, then at the Newton point ``f_0 - q_f/q_ff`` of each tracked
            slot's frequency ``f_0``.
        """
        import casadi as cs

        n_seed = len(self.grid_hz())
        p = cs.vertcat(*p) if isinstance(p, list) else p
        seed = self.symbolic_points(m, c, k, ma, ca, ka, p[:n_seed])
        sym = cs.MX if isinstance(p, cs.MX) else cs.SX
        f = sym.sym("f")
        q = self.symbolic_points(m, c, k, ma, ca, ka, f)[0]
        qf = cs.jacobian(q, f)
        step = f - qf / cs.jacobian(qf, f)  # the Newton point of the maximum near f
        tracked = []
        for j in range(n_seed, n_seed + state[0]):
            f1 = cs.substitute(step, f, p[j])
            tracked.append(cs.substitute(q, f, f1))
        return seed + tracked

    def symbolic_points(self, m, c, k, ma, ca, ka, frequencies_hz) -> list:
        """``-Re H k`` at each frequency (Hz): the epigraph constraints.

        Parameters
        ----------
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m).
        ma, ca, ka : sequence
            Per-absorber masses (kg), dampings (N s/m) and stiffnesses (N/m): numbers or
            CasADi symbols.
        frequencies_hz : array_like or casadi.SX or casadi.MX
            Frequencies, Hz: numbers of shape ``(n_freq,)``, or a CasADi column (solver
            parameters).

        Returns
        -------
        list
            One scalar CasADi expression of ``-Re H k`` (dimensionless) per frequency.
        """
        import casadi as cs

        if isinstance(frequencies_hz, cs.SX | cs.MX):
            w = TWO_PI * frequencies_hz
        else:
            w = cs.DM(TWO_PI * np.asarray(frequencies_hz, dtype=float).reshape(-1))
        re, _, _ = receptance_parts(w, m, c, k, ma, ca, ka)
        return cs.vertsplit(-re * k)

    def epigraph_value(self, t: float) -> float:
        """The objective at the epigraph level ``t``: ``t`` itself (not its square).

        Parameters
        ----------
        t : float
            The epigraph level, dimensionless.

        Returns
        -------
        float
            ``J = t``, dimensionless.
        """
        return float(t)

    def epigraph_level(self, value: float) -> float:
        """The epigraph level of an objective value (the inverse of `epigraph_value`).

        Parameters
        ----------
        value : float
            An objective value ``J``, dimensionless.

        Returns
        -------
        float
            ``t = J``.
        """
        return float(value)

    def epigraph_scale(self, t: float) -> float:
        """``dJ/dt`` at ``t``: 1, since the level is the objective itself.

        Parameters
        ----------
        t : float
            The epigraph level, dimensionless (unused).

        Returns
        -------
        float
            1.0.
        """
        return 1.0

    def refine(self, host: Host, absorbers, state, optimised: float) -> Refinement:
        """Done when the true maximum is within ``rtol`` of the epigraph level; else the
        tracked points move to this design's interior maxima (more slots if needed).

        Parameters
        ----------
        host : Host
            The 1-DOF host.
        absorbers : sequence of Absorber
            The design the solver returned.
        state : (int, numpy.ndarray)
            The state it was solved on (tracked slots, tracked frequencies in Hz).
        optimised : float
            The epigraph level the solver reached (``J``, dimensionless).

        Returns
        -------
        Refinement
            Done, or the next state with the true maximum as the restart level; its
            ``info`` holds the epigraph value and the number of tracked maxima.
        """
        _, ap = self.peaks(host, absorbers)
        top = float(ap.max())
        tracked = self._interior_maxima(host, absorbers)
        info = {"epigraph_value": float(optimised), "tracked_maxima": len(state[1])}
        if top <= optimised + self.rtol * abs(optimised):
            return Refinement(True, state, info=info)
        status = f"chatter refinement not converged: true maximum {top:.9g} above the epigraph"
        return Refinement(False, (max(state[0], len(tracked)), tracked), status, top, info)


def chatter(band_hz: tuple[float, float], **options) -> Chatter:
    """The chatter objective over ``band_hz`` (Hz, ``0 < low < high``); options as
    [`HInf`][]'s (``grid``, ``rtol``, ``max_rounds``).

    Parameters
    ----------
    band_hz : (float, float)
        The band of chatter frequencies ``(low, high)``, Hz, ``0 < low < high``.
    **options
        [`HInf`][]'s options: ``grid`` (seed points, log-spaced), ``rtol`` (relative
        tolerance of the epigraph level on the true maximum) and ``max_rounds`` (solves).

    Returns
    -------
    Chatter
        The objective ``max -Re H k_host`` over the band (dimensionless).

    Raises
    ------
    ValueError
        If the band does not satisfy ``0 < low < high``.
    """
    lo, hi = (float(x) for x in band_hz)
    if not 0 < lo < hi:
        raise ValueError(f"chatter band must satisfy 0 < low < high, got {tuple(band_hz)}")
    return Chatter((lo, hi), **options)
