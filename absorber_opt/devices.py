"""The device registry: what hangs between the host and an absorber mass, beside the solver
and objective registries.

Every device is one extension of the same receptance formula. Absorber ``j`` (mass ``m``)
is held by a *link* of dynamic stiffness ``Y(w)`` (N/m, complex) to its attachment point
and, for a grounded inerter, by an inertance ``b`` (kg) to ground. Its equation
``-w^2 M x_a + Y (x_a - x) = 0`` with the *dynamic mass* ``M`` gives

    T = Y / (Y - M w^2)  (absorber motion per host motion),   Z = -w^2 M T  (on the host),

and the TMD is ``Y = k + i c w``, ``M = m``. The devices (own names; Hu & Chen (2015),
Int. J. Mech. Sci. 96-97, number the same two inerter layouts C1 and C4):

==============  ====================================================  =================
device          link ``Y`` and dynamic mass ``M``                      design quantities
==============  ====================================================  =================
``tmd``         ``k + i c w``; ``M = m``                               mu, zeta, f
``tmdi``        ``k + i c w``; ``M = m + b`` (inerter to ground)       mu, beta, zeta, f
``parallel``    ``k + i c w - b w^2`` (k, c, b side by side); ``m``    mu, beta, zeta, f
``series``      ``k + (i c w)(-b w^2)/(i c w - b w^2)`` (c then b      mu, beta, zeta, f
                in series, beside k); ``M = m``
``hysteretic``  ``k (1 + i eta)`` (elastomer); ``M = m``               mu, eta, f
==============  ====================================================  =================

with ``beta = b / m_host`` (inertance ratio) and ``eta`` the loss factor. A grounded
inerter is a grounded mass in the absorber's own equation: the grounded TMDI of ratios
``(mu, beta)`` *is* the TMD of mass ratio ``mu + beta`` (the inertance counts in the
dynamics, not in the added mass unless a flywheel mass is given). Tuning ``f`` and damping
ratio ``zeta`` refer to the absorber's inertia on a held host, ``I``: ``k = I (2 pi f)^2``,
``c = 2 zeta I 2 pi f``, with ``I = m + b`` for ``tmdi`` and ``parallel`` (the inerter moves
with the mass), ``I = m`` otherwise.

The link parts are written with ``+ - * /`` on real and imaginary parts, so numpy and
CasADi share them. ``tmd`` and ``tmdi`` need no link (their ``Y`` is the TMD's): the solvers
see only masses, dampings and stiffnesses, and every engine (peak tracking, the H2
Lyapunov callback) takes them unchanged. The others pass a link per absorber.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Device:
    """One device of the registry (see the module docstring).

    Attributes
    ----------
    name : str
        Registry key (``design JSON`` ``device``).
    extra : str
        Its design quantity beyond mass ratio and tuning (``"inertance_ratio"``,
        ``"loss_factor"``) or ``""``.
    damped : bool
        True if it has the viscous damping ratio as a design quantity.
    inertia_in_tuning : bool
        True if its tuning and damping ratio refer to ``m + b``.
    grounded : bool
        True if its inertance is to ground (folded into the dynamic mass).
    state_space : bool
        True if its H2 over all frequencies is the Lyapunov solve of a state space.
    nastran : str
        How the NASTRAN include maps it (or why it cannot).
    description : str
        One line saying what hangs between host and absorber mass.
    """

    name: str
    extra: str
    damped: bool
    inertia_in_tuning: bool
    grounded: bool
    state_space: bool
    nastran: str
    description: str

    @property
    def linked(self) -> bool:
        """True if its link is not the TMD's spring and damper (the solvers pass it)."""
        return self.name in LINKS

    def quantities(self) -> tuple[str, ...]:
        """Its design quantities, in the order of the design variables.

        Returns
        -------
        tuple of str
            ``"mass_ratio"``, then ``"inertance_ratio"`` for an inerter device, then
            ``"damping_ratio"`` (or ``"loss_factor"`` if undamped), then ``"tuning_hz"``.
        """
        q = ["mass_ratio"]
        if self.extra == "inertance_ratio":
            q.append("inertance_ratio")
        q.append("damping_ratio" if self.damped else "loss_factor")
        q.append("tuning_hz")
        return tuple(q)


def _parallel(w, w2, c, k, b):
    """``k - b w^2 + i c w``: spring, damper and inerter side by side, N/m."""
    return k - b * w2, c * w


def _series(w, w2, c, k, b):
    """``k + (i c w)(-b w^2) / (i c w - b w^2)``: a damper in series with an inerter, beside
    the spring, N/m (the limits: ``b -> inf`` the TMD, ``c -> inf`` the parallel inerter)."""
    den = b * b * w2 + c * c
    return k - c * c * b * w2 / den, c * b * b * w2 * w / den


def _hysteretic(w, w2, c, k, eta):
    """``k (1 + i eta)``: complex stiffness of an elastomer, N/m (no viscous damper)."""
    return k, k * eta


#: device -> its link ``(w, w2, c, k, extra) -> (re Y, im Y)`` (numbers or CasADi symbols)
LINKS = {"parallel": _parallel, "series": _series, "hysteretic": _hysteretic}

_CMASS2 = "CMASS2 (a scalar mass between two dofs, b [[1, -1], [-1, 1]]: the inerter)"

DEVICES: dict[str, Device] = {
    "tmd": Device(
        "tmd", "", True, False, False, True, "CONM2 + CELAS2 + CDAMP2", "viscous tuned mass damper"
    ),
    "tmdi": Device(
        "tmdi",
        "inertance_ratio",
        True,
        True,
        True,
        True,
        "CONM2 of m + b on the absorber grid (the grounded inerter is a mass "
        "to ground in the absorber's equation; its weight is not m + b); an inerter to "
        f"another dof: CONM2 of m and {_CMASS2} between the two",
        "TMD with an inerter b from the absorber mass to ground",
    ),
    "parallel": Device(
        "parallel",
        "inertance_ratio",
        True,
        True,
        False,
        False,
        f"CONM2 + CELAS2 + CDAMP2 + {_CMASS2} beside them, absorber grid to host",
        "spring, damper and inerter b side by side to the host",
    ),
    "series": Device(
        "series",
        "inertance_ratio",
        True,
        False,
        False,
        False,
        f"CONM2 + CELAS2; CDAMP2 from the absorber grid to a new SPOINT, {_CMASS2} from "
        "the SPOINT to the host",
        "spring beside a damper in series with an inerter b",
    ),
    "hysteretic": Device(
        "hysteretic",
        "loss_factor",
        False,
        False,
        False,
        False,
        "CONM2 + CELAS2 with GE = eta (structural damping, frequency responses only)",
        "complex stiffness k (1 + i eta): an elastomer absorber",
    ),
}


#: the devices every engine knows by name (a registered one is keyed by its link alone)
BUILTIN = tuple(DEVICES)


def register_device(name: str, device: Device, link=None) -> None:
    """Register a device under ``name`` (replacing a registered one, never a built-in).

    A registered device is a new link between the absorber mass and its attachment: its
    ``Y`` enters ``T = Y / (Y - m w^2)`` on every host and engine that takes a link (the
    one-mode modal route of a 1-DOF ``hinf``, ``chatter`` or table ``psd_h2``, the modal
    host, ``frf``), with the TMD's quantities (mass ratio, damping ratio, tuning) or an
    inertance ratio as its extra. It has no M, C, K form (no state-space H2) and no
    NASTRAN cards (the export refuses it).

    Parameters
    ----------
    name : str
        The device's key (``device`` in design JSON and study files), not a built-in.
    device : Device
        Its entry: ``name`` equal to the key, ``extra`` ``""`` or ``"inertance_ratio"``,
        ``damped`` True, and ``inertia_in_tuning``, ``grounded`` and ``state_space`` False
        (those are built-in devices' behaviours, keyed by their names).
    link : callable
        ``link(w, w2, c, k, b) -> (re Y, im Y)``, N/m, as the ``LINKS`` entries: ``w``
        (rad/s), ``w2`` (rad^2/s^2), damping ``c`` (N s/m), stiffness ``k`` (N/m),
        inertance ``b`` (kg, 0 without one), written with ``+ - * /`` so that numpy and
        CasADi symbols both pass, and homogeneous of degree 1 in ``(k, c w, b w^2)``
        (the lifted engines evaluate it per ``m w^2`` at ``w = 1``).

    Raises
    ------
    ValueError
        A bad name, a built-in's name, a device entry outside the rules above, or a
        link that is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("a device needs a non-empty name")
    if name in BUILTIN:
        raise ValueError(f"device {name!r} is built in: register under another name")
    if not isinstance(device, Device) or device.name != name:
        raise ValueError(f"device {name!r}: give a Device whose name is {name!r}")
    if device.extra not in ("", "inertance_ratio") or not device.damped:
        raise ValueError(f"device {name!r}: extra must be '' or 'inertance_ratio', damped")
    if device.inertia_in_tuning or device.grounded or device.state_space:
        raise ValueError(
            f"device {name!r}: inertia_in_tuning, grounded and state_space must be False"
        )
    if not callable(link):
        raise ValueError(f"device {name!r}: needs a link(w, w2, c, k, b) -> (re, im)")
    DEVICES[name] = device
    LINKS[name] = link


def device(name: str) -> Device:
    """The registered device ``name`` (ValueError naming the known ones).

    Parameters
    ----------
    name : str
        A key of ``DEVICES``: ``"tmd"``, ``"tmdi"``, ``"parallel"``, ``"series"`` or
        ``"hysteretic"``.

    Returns
    -------
    Device
        Its registry entry.
    """
    try:
        return DEVICES[name]
    except KeyError:
        known = ", ".join(repr(k) for k in DEVICES)
        raise ValueError(f"device must be one of {known}, got {name!r}") from None


def link_parts(name: str, w, w2, c, k, extra):
    """The link ``Y`` of a linked device as (re, im), N/m.

    Parameters
    ----------
    name : str
        A linked device: a key of ``LINKS`` (``"parallel"``, ``"series"``, ``"hysteretic"``).
    w, w2
        Angular frequency (rad/s) and its square (rad^2/s^2): numbers, numpy arrays or
        CasADi symbols.
    c, k
        Damping (N s/m) and stiffness (N/m) of the link.
    extra
        Inertance ``b`` (kg) of an inerter device, or loss factor ``eta`` (-) of the
        hysteretic one.

    Returns
    -------
    (re, im)
        Real and imaginary parts of ``Y``, N/m.
    """
    return LINKS[name](w, w2, c, k, extra)


def link_complex(name: str, w, c: float, k: float, extra: float):
    """Complex numpy ``Y(w)`` of any device (the TMD's ``k + i c w`` when not linked).

    Parameters
    ----------
    name : str
        A device of ``DEVICES``.
    w : float or array_like
        Angular frequencies, rad/s (not Hz), any shape.
    c : float
        Damping, N s/m.
    k : float
        Stiffness, N/m.
    extra : float
        Inertance (kg) of an inerter device or loss factor (-) of the hysteretic one
        (unused by ``tmd`` and ``tmdi``).

    Returns
    -------
    numpy.ndarray
        Complex ``Y(w)``, N/m, of the shape of ``w``.
    """
    import numpy as np

    w = np.asarray(w, dtype=float)
    if name not in LINKS:
        return k + 1j * c * w
    re, im = LINKS[name](w, w * w, c, k, extra)
    return (re + 1j * im) * np.ones_like(w)  # a constant link (hysteretic) on every w


def physical_parts(name: str, m: float, b: float, zeta: float, eta: float, f_hz: float):
    """``(m, k, c)`` of an absorber of mass ``m`` (kg), inertance ``b`` (kg), damping
    ratio ``zeta``, loss factor ``eta`` (unused here) and tuning ``f_hz`` (Hz).

    Parameters
    ----------
    name : str
        A device of ``DEVICES``; it says whether ``b`` counts in the inertia the tuning
        refers to and whether there is a viscous damper.
    m : float
        Absorber mass, kg.
    b : float
        Inertance, kg (0 without an inerter).
    zeta : float
        Own viscous damping ratio, -, on the device's inertia.
    eta : float
        Loss factor, -; unused here (the hysteretic link carries it).
    f_hz : float
        Tuning frequency, Hz (not rad/s).

    Returns
    -------
    m, k, c : float
        Mass (kg), stiffness ``I (2 pi f)^2`` (N/m) and damping ``2 zeta I 2 pi f``
        (N s/m, 0 for an undamped device), ``I`` the device's inertia.
    """
    d = device(name)
    inertia = m + b if d.inertia_in_tuning else m
    w = 2 * math.pi * f_hz
    return m, inertia * w * w, 2 * zeta * inertia * w if d.damped else 0.0


def equivalent_tmd(name: str, mass_ratio: float, inertance_ratio: float) -> tuple[float, float]:
    """The TMD that an absorber of device ``name`` is on its host, exactly: ``(mass ratio
    on the heavier host, host mass factor)``, with the device's own tuning and damping ratio.

    ``tmd`` is itself and the grounded ``tmdi`` the TMD of ``mu + beta`` (module docstring).
    The ``parallel`` inerter's dynamic mass on the host, ``m (Y - b w^2) / (Y - I w^2)``
    with ``Y = k + i c w`` and ``I = m + b``, is ``m b / I + (m / I)^2 I Y / (Y - I w^2)``:
    a mass ``m b / I`` fixed to the host and a TMD of mass ``m^2 / I``, stiffness and
    damping ``(m / I)^2`` times the link's, so of the same tuning ``sqrt(k / I)`` and own
    damping ratio. Its effective mass ratio ``mu^2 / (mu + beta)`` is far below the inertia's
    ``mu + beta`` the tuning refers to, and it falls as ``beta`` grows. ``series`` and
    ``hysteretic`` are no TMD at any frequency: their own quantities are returned.

    Parameters
    ----------
    name : str
        A device of ``DEVICES``.
    mass_ratio : float
        Absorber mass per host mass ``mu``, -.
    inertance_ratio : float
        Inertance per host mass ``beta``, - (unused without an inerter).

    Returns
    -------
    mass_ratio : float
        The equivalent TMD's mass per mass of the heavier host, -.
    host_factor : float
        The host's mass over its own, -: ``1 + mu beta / (mu + beta)`` for ``parallel``,
        else 1.
    """
    mu, beta = float(mass_ratio), float(inertance_ratio)
    if name == "tmdi":
        return mu + beta, 1.0
    if name != "parallel" or beta == 0.0:
        return mu, 1.0
    inertia = mu + beta
    factor = 1.0 + mu * beta / inertia
    return mu * mu / inertia / factor, factor


def nastran_mapping(
    absorber, inerter_to_dof: bool = False
) -> tuple[float, float | None, bool, str | None]:
    """How an absorber maps to NASTRAN cards: ``(CONM2 mass kg, CELAS2 GE or None, with
    CDAMP2, where its inerter's CMASS2 goes)``.

    The TMD is CONM2 + CELAS2 + CDAMP2. An inerter between two dofs is a CMASS2 ``b`` from
    one to the other: a scalar mass of matrix ``b [[1, -1], [-1, 1]]`` acts on their
    relative acceleration alone, so it adds no rigid-body mass (no weight) and is exact in
    every solution sequence. ``parallel`` puts it beside the spring and damper (absorber to
    host, ``"parallel"``); ``series`` puts the damper from the absorber to a new scalar
    point ``z`` and the CMASS2 from ``z`` to the host (``"series"``); a ``tmdi`` whose
    inerter ends at another dof (``inerter_to_dof``) has it from the absorber to that dof
    (``"dof"``). The grounded TMDI's inerter is a mass to ground in the absorber's own
    equation, so its CONM2 carries ``m + b`` (a one-terminal CMASS2 would be the same
    grounded mass): exact in frequency response and modes, but its weight and any
    gravity load then count ``m + b`` (not the hardware's ``m`` plus flywheel). The
    hysteretic absorber is a CELAS2 with the structural damping coefficient ``GE = eta``
    and no damper: NASTRAN applies GE in frequency response (SOL 108/111, as
    ``k (1 + i GE)``) and ignores it in SOL 103. At inertance 0 the inerter devices are
    the TMD's cards (``series`` without its damper, which then carries no force).

    Parameters
    ----------
    absorber : Absorber
        The absorber (an object without ``device`` is a TMD).
    inerter_to_dof : bool, optional
        True if its (``tmdi``) inerter ends at another dof rather than at ground.

    Returns
    -------
    mass : float
        CONM2 mass, kg (``m + b`` for the grounded TMDI).
    ge : float or None
        CELAS2 structural damping coefficient ``GE`` (the loss factor), or None.
    damper : bool
        True if a CDAMP2 carries the viscous damping.
    inerter : str or None
        ``"parallel"``, ``"series"`` or ``"dof"`` (a CMASS2 of the inertance, see above),
        or None (no inerter, or the grounded one in the CONM2).
    """
    name = getattr(absorber, "device", "tmd")
    if name not in BUILTIN:  # a registered link: no card maps it
        raise ValueError(f"a registered {name!r} device has no NASTRAN cards")
    b = float(getattr(absorber, "inertance", 0.0))
    if name in ("parallel", "series") and not b:
        # no inerter: the parallel link is the TMD's, the series one its spring alone
        return absorber.mass, None, name == "parallel", None
    if name in ("parallel", "series"):
        return absorber.mass, None, True, name
    if name == "hysteretic":
        return absorber.mass, absorber.loss_factor, False, None
    if name == "tmdi" and inerter_to_dof:
        return absorber.mass, None, True, "dof" if b else None
    return absorber.dynamic_mass, None, True, None
