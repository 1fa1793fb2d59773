"""Outputs and loads of a 1-DOF host with N absorbers: what the objectives measure.

An *output* is a quantity at a dof: ``displacement``, ``velocity`` or ``acceleration`` of the
host (``at=None``) or of absorber ``j`` (``at=j``), the ``stroke`` of absorber ``j`` (its
motion relative to its attachment), or the ``force`` the host's support spring and damper
transmit to ground. A *load* is the harmonic ``force`` on the host (today's, per newton) or
``base`` excitation: a prescribed support acceleration ``a_g`` (per m/s^2), with the
response ``relative`` to the support or ``absolute``.

Base excitation, derived. With ``y = x - x_g`` and ``y_j = x_j - x_g`` the motions relative to
the moving support, the host's equation ``m x'' + c y' + k y + sum_j f_j = 0`` (``f_j`` the
force of absorber ``j``'s link, a function of ``y - y_j`` only) becomes
``m y'' + c y' + k y + sum_j f_j = -m a_g``, and each absorber's ``m_j x_j'' - f_j = 0``
becomes ``m_j y_j'' - f_j = -m_j a_g``: every mass carries its *own* inertia load. In the
frequency domain, with the link ``Y_j``, ``D_j = Y_j - m_j w^2`` (the absorber on a held
base) and ``T_j = Y_j / D_j``::

    y_j = T_j y - m_j a_g / D_j,
    Z y = -(m + sum_j m_j T_j) a_g,   Z = k - m w^2 + i c w - w^2 sum_j m_j T_j,

so the load on the host's dynamic stiffness ``Z`` is ``L = -(m + sum_j m_j T_j)`` per unit
``a_g``, where a force load has ``L = 1`` per newton and ``y_j = T_j y``. Absolute motion
adds the support's: ``(i w)^n x = (i w)^n y + (i w)^(n-2) a_g`` for the n-th derivative
(absolute acceleration = relative + ``a_g``). A grounded inerter (``tmdi``) would load its
absorber by ``m_j`` but move with ``m_j + b``: it is refused here (as in stroke and force).

Normalisation (dimensionless, as today's amplification ``|X| k / F``): with the reference
force ``F_ref`` (``F`` for a force load, ``m a_g`` for base excitation), ``nu = w/omega_n``
and ``omega_n = sqrt(k/m)``, the n-th derivative of a motion ``q`` counts as
``(i nu)^n k q / F_ref``, the stroke as ``k (y_j - y) / F_ref`` and the transmitted force
``(k + i c w) y`` as ``(k + i c w) y / F_ref``. The displacement of the host under a force is
then today's amplification, and the absolute acceleration under base excitation is the
acceleration transmissibility ``|a / a_g|``. Several weighted outputs combine as
``sum_o w_o |H_o|^2`` at each frequency: ``drive`` sums its square root over the excitation
frequencies, ``hinf`` takes its maximum over the band and ``h2`` its integral.

`response_mag2` is written with ``+ - * /`` on real and imaginary parts, like
[`absorber_opt.design.response.receptance_parts`][], so CasADi and numpy share it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.absorber import Absorber, Host

QUANTITIES = ("displacement", "velocity", "acceleration", "stroke", "force")
ORDER = {"displacement": 0, "velocity": 1, "acceleration": 2}
LOADS = ("force", "base")
MOTIONS = ("relative", "absolute")


@dataclass(frozen=True)
class Output:
    """One weighted output: ``quantity`` at the host (``at=None``) or absorber ``at``.

    Its magnitude ``|H_o|`` is dimensionless, normalised as the module docstring says.

    Parameters
    ----------
    quantity : str, optional
        One of ``"displacement"`` (default), ``"velocity"``, ``"acceleration"``,
        ``"stroke"`` (the absorber's motion relative to its attachment) or ``"force"``
        (transmitted by the host's support spring and damper to ground).
    at : int or None, optional
        The absorber index ``j >= 0``, or None (default) for the host. ``stroke`` needs
        an index; ``force`` takes none.
    weight : float, optional
        Finite, ``>= 0`` factor (-) on its squared magnitude ``|H_o|^2``; default 1.

    Raises
    ------
    ValueError
        An unknown quantity, a stroke without ``at``, a force with one, an ``at`` that is
        not an index or a negative or non-finite weight.
    """

    quantity: str = "displacement"
    at: int | None = None
    weight: float = 1.0

    def __post_init__(self):
        if self.quantity not in QUANTITIES:
            known = ", ".join(repr(q) for q in QUANTITIES)
            raise ValueError(f"output quantity must be one of {known}, got {self.quantity!r}")
        if self.quantity == "stroke" and self.at is None:
            raise ValueError("a stroke output needs the absorber index: at=j")
        if self.quantity == "force" and self.at is not None:
            raise ValueError("the force output is the force transmitted to ground: no 'at'")
        if self.at is not None and (
            isinstance(self.at, bool) or int(self.at) != self.at or self.at < 0
        ):
            raise ValueError(f"output 'at' must be an absorber index >= 0, got {self.at!r}")
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise ValueError(f"output weight must be finite and >= 0, got {self.weight!r}")


@dataclass(frozen=True)
class Response:
    """What an objective measures: its outputs, the load and relative/absolute motion.

    Parameters
    ----------
    outputs : tuple of Output, optional
        The weighted outputs, combined as ``sum_o w_o |H_o|^2``; at least one with a
        positive weight. Default: the host displacement, weight 1.
    load : str, optional
        ``"force"`` (default: a harmonic force on the host, per N) or ``"base"`` (a
        prescribed support acceleration ``a_g``, per m/s^2).
    motion : str, optional
        ``"relative"`` (default: motions relative to the support) or ``"absolute"``
        (including the support's; base excitation only).

    Raises
    ------
    ValueError
        An unknown load or motion, absolute motion under a force, or no positive weight.
    """

    outputs: tuple[Output, ...] = (Output(),)
    load: str = "force"
    motion: str = "relative"

    def __post_init__(self):
        if self.load not in LOADS:
            raise ValueError(f"load must be 'force' or 'base', got {self.load!r}")
        if self.motion not in MOTIONS:
            raise ValueError(f"motion must be 'relative' or 'absolute', got {self.motion!r}")
        if self.motion == "absolute" and self.load != "base":
            raise ValueError("absolute motion differs from relative under base excitation only")
        if not self.outputs or not any(o.weight > 0 for o in self.outputs):
            raise ValueError("the outputs need at least one positive weight")

    @property
    def is_default(self) -> bool:
        """True for today's response: the host displacement under a force, weight 1."""
        return self.outputs == (Output(),) and self.load == "force"

    def check(self, n_absorbers: int, devices: Sequence[str] = ()) -> None:
        """Refuse an output at a missing absorber, or a device this module cannot load.

        Parameters
        ----------
        n_absorbers : int
            Number of absorbers of the design.
        devices : sequence of str, optional
            The absorbers' device names (``"tmd"``, ``"tmdi"``, ...); a ``tmdi`` is refused for
            any response but the host displacement under a force.

        Raises
        ------
        ValueError
            An output's ``at`` is not an absorber index below ``n_absorbers``, or a ``tmdi``
            with another response.
        """
        for o in self.outputs:
            if o.at is not None and o.at >= n_absorbers:
                raise ValueError(f"output at absorber {o.at}: there are {n_absorbers} absorbers")
        if not self.is_default and "tmdi" in devices:
            raise ValueError(
                "outputs other than the host displacement under a force take no "
                "tmdi (its grounded inerter moves with, but is not loaded as, "
                "the mass)"
            )

    def describe(self) -> str:
        """What the objective's number measures, in one line (for the design output).

        Returns
        -------
        str
            E.g. ``"acceleration of the host under a force on the host"``, the outputs
            with their weights when there are several.
        """
        parts = []
        for o in self.outputs:
            if o.quantity == "force":
                name = "force transmitted to ground"
            elif o.quantity == "stroke":
                name = f"stroke of absorber {o.at}"
            else:
                name = f"{o.quantity} of " + ("the host" if o.at is None else f"absorber {o.at}")
            parts.append(name + (f" (weight {o.weight:g})" if len(self.outputs) > 1 else ""))
        load = (
            "a force on the host"
            if self.load == "force"
            else f"base acceleration ({self.motion} motion)"
        )
        return f"dimensionless {', '.join(parts)} under {load} (absorber_opt.design.outputs)"

    # ------------------------------------------------------------ frequency response
    def mag2(self, w, m, c, k, ma, ca, ka, links=None):
        """``sum_o w_o |H_o(w)|^2`` (see the module docstring); numbers, arrays or CasADi.

        Parameters
        ----------
        w : float or numpy.ndarray or casadi.SX or casadi.MX
            Angular frequency, rad/s (a number, an array or a CasADi symbol or column).
        m, c, k : float or casadi.SX or casadi.MX
            Host mass (kg), damping (N s/m) and stiffness (N/m).
        ma, ca, ka : sequence
            Per absorber: dynamic mass (kg), damping (N s/m) and stiffness (N/m), numbers or
            CasADi expressions.
        links : sequence or None, optional
            Per absorber ``None`` (a TMD) or ``(device, extra)`` (see [`absorber_opt.devices`][]);
            None (default): every absorber a TMD.

        Returns
        -------
        float or numpy.ndarray or casadi.SX or casadi.MX
            The weighted sum of the squared normalised outputs (dimensionless), shaped like
            ``w``.
        """
        return response_mag2(w, m, c, k, ma, ca, ka, self, links)

    def complex(self, frequency_hz, host: Host, absorbers: Sequence[Absorber]) -> np.ndarray:
        """Complex normalised outputs ``H_o`` at the frequencies (numpy).

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies, Hz, shape ``(n_freq,)`` (or a scalar).
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it.

        Returns
        -------
        numpy.ndarray
            ``H_o(f)`` (dimensionless, module docstring), complex, shape
            ``(n_freq, n_outputs)``; the weights are not applied.
        """
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        ma, ca, ka, links = _numbers(self, host, absorbers)
        parts = response_parts(w, host.mass, host.damping, host.stiffness, ma, ca, ka, self, links)
        return np.stack([np.broadcast_to(r + 1j * i, w.shape) for r, i in parts], axis=-1)

    def amplitude(self, frequency_hz, host: Host, absorbers: Sequence[Absorber]) -> np.ndarray:
        """``sqrt(sum_o w_o |H_o|^2)`` at the frequencies (Hz), numpy: the objectives' twin.

        Parameters
        ----------
        frequency_hz : float or array_like
            Frequencies, Hz, shape ``(n_freq,)`` (or a scalar).
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it.

        Returns
        -------
        numpy.ndarray
            The weighted amplitude (dimensionless), shape of ``frequency_hz``.
        """
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        ma, ca, ka, links = _numbers(self, host, absorbers)
        m2 = self.mag2(w, host.mass, host.damping, host.stiffness, ma, ca, ka, links)
        return np.sqrt(np.broadcast_to(m2, w.shape))

    # ------------------------------------------------------------ state space (h2)
    def state_space(self, host: Host, absorbers: Sequence[Absorber]):
        """Dimensionless ``(A, B, C)`` for the mean square over all frequencies.

        Time is in ``1/omega_n``: ``sum_o w_o int_0^inf |H_o|^2 d nu = pi tr(C P C^T)`` with
        ``A P + P A^T + B B^T = 0``.

        Parameters
        ----------
        host : Host
            The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
        absorbers : sequence of Absorber
            The absorbers attached to it.

        Returns
        -------
        A : numpy.ndarray
            State matrix of ``(x_0, x_1..x_N, v_0, v_1..v_N)``, shape ``(2 (N + 1), 2 (N + 1))``.
        B : numpy.ndarray
            The load's input vector, shape ``(2 (N + 1), 1)``.
        C : numpy.ndarray
            One output row per output, weights as square roots, shape
            ``(n_outputs, 2 (N + 1))``.

        Raises
        ------
        ValueError
            An output with no finite or constant mean square over all frequencies (see
            [`lyapunov_vectors`][]).
        """
        from absorber_opt.design.objectives import dimensionless_state_space

        A, B = dimensionless_state_space(host, absorbers)
        b, C = self.lyapunov_vectors(len(absorbers))
        return A, b[:, None], C

    def lyapunov_vectors(self, n_absorbers: int) -> tuple[np.ndarray, np.ndarray]:
        """The constant input vector ``b`` and output rows ``C`` of the dimensionless state.

        The state is ``(x_0, x_1..x_N, v_0, v_1..v_N)``; the weights enter ``C`` as square
        roots.

        Parameters
        ----------
        n_absorbers : int
            Number of absorbers ``N``.

        Returns
        -------
        b : numpy.ndarray
            The load's input vector, shape ``(2 (N + 1),)``: the host's acceleration row for a
            force, every mass's for base excitation.
        C : numpy.ndarray
            Output rows, shape ``(n_outputs, 2 (N + 1))``.

        Raises
        ------
        ValueError
            An output whose mean square over all frequencies is infinite or state dependent
            (acceleration, transmitted force, absolute motion), or one at a missing absorber.
        """
        self.check(n_absorbers)
        nd = n_absorbers + 1
        b = np.zeros(2 * nd)
        if self.load == "force":
            b[nd] = 1.0  # the host's acceleration row, force / host mass
        else:
            b[nd:] = -1.0  # every mass carries its own inertia load (module docstring)
        rows = []
        for o in self.outputs:
            order = ORDER.get(o.quantity)
            if o.quantity in ("acceleration", "force") or self.motion == "absolute":
                raise ValueError(
                    f"h2 over all frequencies has no finite or constant form for the "
                    f"{self.motion} {o.quantity}: give the h2 objective a band, or use hinf"
                )
            row = np.zeros(2 * nd)
            dof = 0 if o.at is None else 1 + o.at
            if o.quantity == "stroke":
                row[dof], row[0] = 1.0, -1.0
            else:
                row[dof + nd * order] = 1.0
            rows.append(math.sqrt(o.weight) * row)
        return b, np.array(rows)


def response_of(output=None, load: str = "force", motion: str = "relative") -> Response | None:
    """The `Response` of an objective's ``output=``, ``load=`` and ``motion=`` arguments.

    Parameters
    ----------
    output : None or str or Output or dict or sequence of them, optional
        None (the host displacement), a quantity name (at the host), an `Output`, a dict
        of its fields, or a sequence of those.
    load : {"force", "base"}
        A harmonic force on the host (per N), or a support acceleration (per m/s^2).
    motion : {"relative", "absolute"}
        Motion relative to the support, or absolute (base excitation only).

    Returns
    -------
    Response or None
        The response, or None for today's (the host displacement under a force, weight 1:
        the objectives' own code).

    Raises
    ------
    ValueError
        An unknown quantity, load or motion, a malformed output, or no positive weight.
    """
    if output is None:
        outs: tuple[Output, ...] = (Output(),)
    elif isinstance(output, str | Output | dict):
        outs = (_output(output),)
    else:
        outs = tuple(_output(o) for o in output)
    r = Response(outs, load, motion)
    return None if r.is_default else r


def _output(o) -> Output:
    if isinstance(o, Output):
        return o
    if isinstance(o, str):
        return Output(o)
    if isinstance(o, dict):
        return Output(**o)
    raise ValueError(f"an output is a quantity name, an Output or a dict, got {o!r}")


def _numbers(resp: Response, host: Host, absorbers: Sequence[Absorber]):
    """The absorbers' masses, dampings, stiffnesses and links for numpy evaluation."""
    resp.check(len(absorbers), [a.device for a in absorbers])
    ma = [a.dynamic_mass for a in absorbers]
    ca = [a.damping for a in absorbers]
    ka = [a.stiffness for a in absorbers]
    if all(a.device in ("tmd", "tmdi") for a in absorbers):
        return ma, ca, ka, None
    links = [
        None
        if a.device == "tmd"
        else (a.device, a.loss_factor if a.device == "hysteretic" else a.inertance)
        for a in absorbers
    ]
    return ma, ca, ka, links


def response_mag2(w, m, c, k, ma, ca, ka, resp: Response, links=None):
    """``sum_o w_o |H_o|^2`` at angular frequency ``w`` (rad/s); see `response_parts`.

    Parameters
    ----------
    w : float or numpy.ndarray or casadi.SX or casadi.MX
        Angular frequency, rad/s (a number, an array or a CasADi symbol or column).
    m, c, k : float or casadi.SX or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per absorber: dynamic mass (kg), damping (N s/m) and stiffness (N/m), numbers or
        CasADi expressions.
    resp : Response
        The outputs, their weights, the load and the motion.
    links : sequence or None, optional
        Per absorber ``None`` (a TMD) or ``(device, extra)`` (see [`absorber_opt.devices`][]);
        None (default): every absorber a TMD.

    Returns
    -------
    float or numpy.ndarray or casadi.SX or casadi.MX
        The weighted sum of the squared normalised outputs (dimensionless), shaped like
        ``w``.
    """
    total = 0
    for o, (re, im) in zip(
        resp.outputs, response_parts(w, m, c, k, ma, ca, ka, resp, links), strict=True
    ):
        total = total + o.weight * (re * re + im * im)
    return total


def _absorber_parts(w, w2, mj, cj, kj, link):
    """``T_j`` and ``1/D_j`` as (re, im) pairs (``D_j = Y_j - m_j w^2``)."""
    if link is None:
        yr, yi = kj, cj * w
    else:
        from absorber_opt.devices import link_parts

        yr, yi = link_parts(link[0], w, w2, cj, kj, link[1])
    dr, di = yr - mj * w2, yi
    den = dr * dr + di * di
    return ((yr * dr + yi * di) / den, (yi * dr - yr * di) / den), (dr / den, -di / den)


def _times_i_power(re, im, nu, n: int):
    """``(re + i im) (i nu)^n`` for n = 0, 1, 2."""
    if n == 0:
        return re, im
    if n == 1:
        return -im * nu, re * nu
    return -re * nu * nu, -im * nu * nu


def response_parts(w, m, c, k, ma, ca, ka, resp: Response, links=None) -> list:
    """The normalised outputs ``H_o`` (module docstring) as (re, im) pairs, one per output.

    Written with ``+ - * /`` on real and imaginary parts, so numpy and CasADi share it.

    Parameters
    ----------
    w : float or numpy.ndarray or casadi.SX or casadi.MX
        Angular frequency, rad/s (a number, an array or a CasADi symbol or column).
    m, c, k : float or casadi.SX or casadi.MX
        Host mass (kg), damping (N s/m) and stiffness (N/m).
    ma, ca, ka : sequence
        Per absorber: dynamic mass (kg), damping (N s/m) and stiffness (N/m), numbers or
        CasADi expressions.
    resp : Response
        The outputs, load and motion.
    links : sequence or None, optional
        Per absorber ``None`` (a TMD) or ``(device, extra)`` (see [`absorber_opt.devices`][]);
        None (default): every absorber a TMD.

    Returns
    -------
    list of (re, im)
        One pair per output of ``resp.outputs``, in order: the real and imaginary parts of
        ``H_o`` (dimensionless, normalised by ``F_ref / k``), each shaped like ``w``.
    """
    w2 = w * w
    tj, dj = [], []
    zr, zi = k - m * w2, c * w
    for j, (mj, cj, kj) in enumerate(zip(ma, ca, ka, strict=True)):
        t, d = _absorber_parts(w, w2, mj, cj, kj, None if links is None else links[j])
        tj.append(t)
        dj.append(d)
        zr, zi = zr - w2 * mj * t[0], zi - w2 * mj * t[1]
    base = resp.load == "base"
    # the load L on Z, times k / F_ref: k (force), -(k/m)(m + sum m_j T_j) (base)
    lr, li = (
        (k, 0)
        if not base
        else (
            -k - (k / m) * sum(mj * t[0] for mj, t in zip(ma, tj, strict=True)),
            -(k / m) * sum(mj * t[1] for mj, t in zip(ma, tj, strict=True)),
        )
    )
    zden = zr * zr + zi * zi
    yr, yi = (lr * zr + li * zi) / zden, (li * zr - lr * zi) / zden  # k y / F_ref

    def absorber(j):  # k y_j / F_ref = T_j (k y / F_ref) - (k/m) m_j / D_j (base)
        (tr, ti), (dr, di) = tj[j], dj[j]
        ar, ai = tr * yr - ti * yi, tr * yi + ti * yr
        if base:
            ar, ai = ar - (k / m) * ma[j] * dr, ai - (k / m) * ma[j] * di
        return ar, ai

    nu = w * (m / k) ** 0.5
    out = []
    for o in resp.outputs:
        if o.quantity == "force":
            out.append((yr - yi * c * w / k, yi + yr * c * w / k))
            continue
        qr, qi = (yr, yi) if o.at is None else absorber(o.at)
        if o.quantity == "stroke":
            out.append((qr - yr, qi - yi))
            continue
        n = ORDER[o.quantity]
        qr, qi = _times_i_power(qr, qi, nu, n)
        if resp.motion == "absolute":  # + (i nu)^(n-2), the support's own motion
            if n == 2:
                qr = qr + 1
            elif n == 1:
                qi = qi - 1 / nu
            else:
                qr = qr - 1 / (nu * nu)
        out.append((qr, qi))
    return out
