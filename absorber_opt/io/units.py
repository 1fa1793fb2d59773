"""Unit systems of imported structural files, and their conversion to SI.

NASTRAN has no units: a deck is consistent in whatever the user chose. UFF files may
state theirs (dataset 164). Every importer converts to SI with this one table; every
exporter converts back with it.

A unit system is named ``length-mass-time`` (or ``length-force-time`` where the force is
the base unit, as in ``in-lbf-s``); time is always seconds here, so frequencies need no
conversion. Each entry gives the SI value of ONE file unit of length (m), force (N) and
mass (kg); a consistent system has ``mass = force / length`` (unit s^2).
"""

from __future__ import annotations

from dataclasses import dataclass

from absorber_opt.errors import InputError

_LBF_N = 4.4482216152605  # pound-force (exact by definition, 0.45359237 kg * 9.80665 m/s^2)
_INCH_M = 0.0254
_FOOT_M = 0.3048


@dataclass(frozen=True)
class UnitSystem:
    """SI size of one file unit of length and force (mass and the rest follow).

    Time is seconds in every system, so ``mass_kg = force_N / length_m`` (N s^2/m).

    Attributes
    ----------
    name : str
        The system's name as model files write it, ``length-mass-time`` (``"mm-t-s"``).
    length_m : float
        One file length unit in metres [m], e.g. 0.001 for mm.
    force_N : float
        One file force unit in newtons [N], e.g. 4.448 for lbf.
    description : str
        The system's units in words for messages and listings (``"mm, tonne, s, N"``).
    """

    name: str
    length_m: float
    force_N: float
    description: str

    @property
    def mass_kg(self) -> float:
        """One file mass unit in kg (force / acceleration: N s^2 / m)."""
        return self.force_N / self.length_m

    @property
    def stiffness_N_per_m(self) -> float:
        """One file stiffness unit (force / length) in N/m."""
        return self.force_N / self.length_m

    @property
    def damping_Ns_per_m(self) -> float:
        """One file damping unit (force time / length) in N s/m."""
        return self.force_N / self.length_m


def _u(name: str, length_m: float, force_N: float, description: str) -> UnitSystem:
    return UnitSystem(name, length_m, force_N, description)


# Names users write in model files; aliases map to the same system.
UNIT_SYSTEMS: dict[str, UnitSystem] = {
    u.name: u
    for u in (
        _u("SI", 1.0, 1.0, "m, kg, s, N"),
        _u("mm-t-s", 1e-3, 1.0, "mm, tonne, s, N (N mm^-1 = kN/m stiffness)"),
        _u("mm-kg-s", 1e-3, 1e-3, "mm, kg, s, mN"),
        _u("cm-g-s", 1e-2, 1e-5, "cm, g, s, dyn"),
        _u("in-lbf-s", _INCH_M, _LBF_N, "in, lbf s^2/in, s, lbf"),
        _u("ft-lbf-s", _FOOT_M, _LBF_N, "ft, slug, s, lbf"),
    )
}
ALIASES = {
    "m-kg-s": "SI",
    "m-N-s": "SI",
    "mm-N-s": "mm-t-s",
    "in-lb-s": "in-lbf-s",
    "ft-slug-s": "ft-lbf-s",
}


def unit_system(name: str, where: str = "units") -> UnitSystem:
    """The [`UnitSystem`][] called ``name`` (an [`InputError`][] naming ``where`` if
    unknown).

    Parameters
    ----------
    name : str
        A name of `UNIT_SYSTEMS` (``"SI"``, ``"mm-t-s"``, ``"in-lbf-s"``, ...) or one of
        `ALIASES` (``"m-kg-s"``, ``"mm-N-s"``, ...).
    where : str, optional
        What the message names, e.g. ``"model.op2: units"``.

    Returns
    -------
    UnitSystem
        The system, with the SI size of one file unit of length [m], force [N] and mass
        [kg].

    Raises
    ------
    InputError
        If ``name`` is not a known system; the message lists the known names.
    """
    key = ALIASES.get(name, name)
    if key not in UNIT_SYSTEMS:
        known = ", ".join(list(UNIT_SYSTEMS) + list(ALIASES))
        raise InputError(f"{where}: unknown unit system {name!r}; known: {known}")
    return UNIT_SYSTEMS[key]


def from_factors(length_per_m: float, force_per_N: float, name: str = "") -> UnitSystem:
    """The system of UFF dataset 164's factors ("divide file values by them to get SI"):
    ``length_per_m`` file length units per metre, ``force_per_N`` file force units per N.
    A known system is returned under its own name when the factors match it.

    Parameters
    ----------
    length_per_m : float
        File length units per metre (1000 for mm) [1/m].
    force_per_N : float
        File force units per newton (1 for N) [1/N].
    name : str, optional
        Name of a system that matches no known one; default one built from the factors.

    Returns
    -------
    UnitSystem
        The known system within a relative 1e-6 of both factors, or a new one with
        ``length_m = 1 / length_per_m`` [m] and ``force_N = 1 / force_per_N`` [N].
    """
    length_m, force_N = 1.0 / length_per_m, 1.0 / force_per_N
    for u in UNIT_SYSTEMS.values():
        if abs(u.length_m / length_m - 1) < 1e-6 and abs(u.force_N / force_N - 1) < 1e-6:
            return u
    return UnitSystem(
        name or f"uff-164({length_per_m:g} per m, {force_per_N:g} per N)",
        length_m,
        force_N,
        "from UFF dataset 164",
    )


# UFF 164 unit codes of the systems above; others are written as 9 (user defined: the
# factors say it all; pyuff writes codes 0-9 only).
UFF_CODES = {"SI": 1, "ft-lbf-s": 2, "in-lbf-s": 7, "mm-kg-s": 5}
