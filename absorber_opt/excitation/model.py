"""Helicopter and rotor data as frozen dataclasses, and their loader.

Units are SI: kg, m, s, N; rotor speed in rev/min at the interface (as rotor data are usually
given) and
rad/s inside ([`Rotor.omega_rad_s`][]).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from absorber_opt.io import limits
from absorber_opt.io.files import Table, load_toml, resolve

DEFAULT_MODEL = "helicopter"
# Highest advance ratio V / (Omega R) the model is offered for: its equations keep terms to
# mu^2 and neglect reverse flow (inside x < mu on the retreating side), the usual limit of such
# first-order rotor theory. 45 m/s is mu = 0.24 on both rotors of the shipped helicopter.
MAX_ADVANCE_RATIO = 0.3


@dataclass(frozen=True)
class Atmosphere:
    """The air the rotors work in.

    Parameters
    ----------
    density_kg_per_m3 : float
        Air density [kg/m^3], e.g. 1.225 at sea level in the standard atmosphere.
    """

    density_kg_per_m3: float


@dataclass(frozen=True)
class Blade:
    """One blade's mass properties and pitch, for rotors whose blades differ.

    Parameters
    ----------
    mass_kg : float
        Blade mass [kg].
    cg_from_hinge_m : float
        Distance of the centre of gravity from the flapping hinge, along the span [m].
    flap_inertia_kgm2 : float
        Moment of inertia about the flapping hinge [kg m^2].
    pitch_offset_rad : float, optional
        Pitch added to the rotor's collective for this blade [rad]; default 0.
    """

    mass_kg: float
    cg_from_hinge_m: float
    flap_inertia_kgm2: float
    pitch_offset_rad: float = 0.0


@dataclass(frozen=True)
class Rotor:
    """A rotor of ``blades`` identical rectangular, untwisted blades.

    Parameters
    ----------
    blades : int
        Number of blades (>= 2).
    blade_mass_kg : float
        Mass of one blade [kg].
    cg_from_hinge_m : float
        Centre of gravity of a blade from its flapping hinge, along the span [m].
    chord_m, radius_m : float
        Blade chord and rotor radius (axis to tip) [m].
    rpm : float
        Rotor speed [rev/min].
    lift_slope_per_rad : float
        Blade section lift-curve slope a [1/rad].
    profile_drag : float
        Mean profile drag coefficient delta [-].
    hinge_offset_m : float, optional
        Flapping-hinge distance from the shaft axis [m]; default 0 (central hinge).
    name : str, optional
        Label of the rotor in reports.
    """

    blades: int
    blade_mass_kg: float
    cg_from_hinge_m: float
    chord_m: float
    radius_m: float
    rpm: float
    lift_slope_per_rad: float
    profile_drag: float
    hinge_offset_m: float = 0.0
    name: str = "rotor"

    @property
    def omega_rad_s(self) -> float:
        """Rotor speed Omega, rad/s."""
        return self.rpm * 2.0 * math.pi / 60.0

    @property
    def frequency_hz(self) -> float:
        """Once-per-revolution frequency, Hz."""
        return self.rpm / 60.0

    @property
    def tip_speed_m_s(self) -> float:
        """Omega R, m/s."""
        return self.omega_rad_s * self.radius_m

    @property
    def disc_area_m2(self) -> float:
        """A = pi R^2, m^2."""
        return math.pi * self.radius_m**2

    @property
    def solidity(self) -> float:
        """s = b c / (pi R), blade area over disc area."""
        return self.blades * self.chord_m / (math.pi * self.radius_m)

    @property
    def blade_length_m(self) -> float:
        """Span of a blade outboard of its hinge, R - e, m."""
        return self.radius_m - self.hinge_offset_m

    @property
    def flap_inertia_kgm2(self) -> float:
        """Flap moment of inertia about the hinge, kg m^2.

        A rectangular lamina of length L = R - e has m L^2/12 about its own centre; the
        parallel-axis theorem moves that to the hinge with the blade's centre of gravity:
        m L^2/12 + m r_cg^2 (= m L^2/3 when r_cg = L/2). ``m R^2/12`` is the
        inertia about the blade's centre, not about the hinge it flaps about
        ([`flap_inertia_about_centre_kgm2`][]).
        """
        m, L = self.blade_mass_kg, self.blade_length_m
        return m * L**2 / 12.0 + m * self.cg_from_hinge_m**2

    @property
    def flap_inertia_about_centre_kgm2(self) -> float:
        """``m_b R_b^2 / 12``, the inertia about the blade centre, kg m^2, for comparison."""
        return self.blade_mass_kg * self.radius_m**2 / 12.0

    def lock_number(
        self, density_kg_per_m3: float, flap_inertia_kgm2: float | None = None
    ) -> float:
        """gamma = rho a c R^4 / I_b (aerodynamic over inertial flap moments).

        Parameters
        ----------
        density_kg_per_m3 : float
            Air density rho [kg/m^3].
        flap_inertia_kgm2 : float, optional
            Flap inertia I_b about the hinge [kg m^2]; default the nominal blade's
            [`flap_inertia_kgm2`][absorber_opt.excitation.model.Rotor.flap_inertia_kgm2].

        Returns
        -------
        float
            The Lock number gamma [-].
        """
        inertia = self.flap_inertia_kgm2 if flap_inertia_kgm2 is None else flap_inertia_kgm2
        return (
            density_kg_per_m3 * self.lift_slope_per_rad * self.chord_m * self.radius_m**4 / inertia
        )

    def blade(self) -> Blade:
        """The nominal blade of this rotor.

        Returns
        -------
        Blade
            The rotor's blade mass [kg], centre of gravity from the hinge [m] and flap
            inertia about the hinge [kg m^2], with no pitch offset.
        """
        return Blade(self.blade_mass_kg, self.cg_from_hinge_m, self.flap_inertia_kgm2)

    def identical_blades(self) -> tuple[Blade, ...]:
        """``blades`` nominal blades.

        Returns
        -------
        tuple of Blade
            [`blade`][absorber_opt.excitation.model.Rotor.blade] repeated ``blades`` times.
        """
        return (self.blade(),) * self.blades


def dissimilar_blades(
    rotor: Rotor, index: int = 0, mass_factor: float = 1.0, pitch_offset_rad: float = 0.0
) -> tuple[Blade, ...]:
    """The rotor's blades with blade ``index`` different: mass (and inertia) times
    ``mass_factor`` with the same centre of gravity, and its pitch raised by ``pitch_offset_rad``.

    A uniformly heavier blade and a mis-rigged pitch link are the two classic sources of the
    1/rev that identical blades cannot produce.

    Parameters
    ----------
    rotor : Rotor
        The rotor whose nominal blades are copied.
    index : int, optional
        Which blade differs (0 to ``rotor.blades - 1``).
    mass_factor : float, optional
        Factor on that blade's mass and flap inertia [-]; 1 keeps them.
    pitch_offset_rad : float, optional
        Pitch added to that blade [rad], e.g. a mis-rigged pitch link.

    Returns
    -------
    tuple of Blade
        ``rotor.blades`` blades, all nominal but blade ``index``.
    """
    blades = list(rotor.identical_blades())
    b = blades[index]
    blades[index] = replace(
        b,
        mass_kg=b.mass_kg * mass_factor,
        flap_inertia_kgm2=b.flap_inertia_kgm2 * mass_factor,
        pitch_offset_rad=b.pitch_offset_rad + pitch_offset_rad,
    )
    return tuple(blades)


@dataclass(frozen=True)
class Helicopter:
    """Helicopter data for the trim and the tail-rotor loads.

    Parameters
    ----------
    atmosphere : Atmosphere
        The air (density [kg/m^3]).
    main_rotor, tail_rotor : Rotor
        The two rotors.
    weight_N : float
        Weight W [N], equal to the main-rotor thrust in trim.
    flat_plate_area_m2 : float
        D_o, equivalent flat-plate drag area of the fuselage [m^2].
    tail_arm_m : float
        l_t, distance from the main-rotor shaft to the tail-rotor hub [m].
    max_speed_m_s : float, optional
        Top of the forward-speed range the model is meant for [m/s]; default 45.
    name : str, optional
        Label of the helicopter in reports.
    """

    atmosphere: Atmosphere
    main_rotor: Rotor
    tail_rotor: Rotor
    weight_N: float
    flat_plate_area_m2: float
    tail_arm_m: float
    max_speed_m_s: float = 45.0
    name: str = "helicopter"

    def check_speed(self, speed_m_s: float) -> float:
        """``speed_m_s`` if inside [0, max_speed_m_s], else [`InputError`][].

        Parameters
        ----------
        speed_m_s : float
            Forward speed [m/s].

        Returns
        -------
        float
            The speed as a float [m/s].

        Raises
        ------
        InputError
            If the speed is not finite, negative or above ``max_speed_m_s``.
        """
        from absorber_opt.errors import InputError

        v = float(speed_m_s)
        if not math.isfinite(v) or v < 0.0 or v > self.max_speed_m_s:
            raise InputError(
                f"{self.name}: speed {speed_m_s!r} m/s is outside the model's range "
                f"0..{self.max_speed_m_s:g} m/s"
            )
        return v


# --------------------------------------------------------------------------- loading
def _plausible(t: Table, key: str, quantity: str) -> float:
    return limits.check_table(t, key, t.number(key, positive=True), quantity)


def _load_rotor(t: Table, name: str, a: float, delta: float) -> Rotor:
    blades = t.integer("blades", min=2)
    radius = _plausible(t, "radius_m", "rotor_radius")
    rotor = Rotor(
        blades=blades,
        blade_mass_kg=_plausible(t, "blade_mass_kg", "blade_mass"),
        cg_from_hinge_m=t.number("cg_from_hinge_m", positive=True),
        chord_m=t.number("chord_m", positive=True, max=radius),
        radius_m=radius,
        rpm=_plausible(t, "rpm", "rotor_speed"),
        lift_slope_per_rad=a,
        profile_drag=delta,
        hinge_offset_m=t.number("hinge_offset_m", 0.0, nonnegative=True),
        name=name,
    )
    if rotor.hinge_offset_m >= radius:
        raise t.fail("hinge_offset_m", f"must be < radius_m = {radius:g}")
    if rotor.cg_from_hinge_m >= rotor.blade_length_m:
        raise t.fail(
            "cg_from_hinge_m", f"must be < radius_m - hinge_offset_m = {rotor.blade_length_m:g}"
        )
    t.done()
    return rotor


def load_helicopter(name_or_path: str | os.PathLike = DEFAULT_MODEL) -> Helicopter:
    """Read a helicopter model file (default: the shipped ``models/helicopter.toml``).

    Raises [`InputError`][] (one line naming file and key) on a missing
    or bad value: non-positive rpm, radius, mass; fewer than two blades; unknown keys; a speed
    range beyond advance ratio `MAX_ADVANCE_RATIO` on either rotor.

    Parameters
    ----------
    name_or_path : str or os.PathLike, optional
        A helicopter TOML file, or the name of a shipped model in ``models/``.

    Returns
    -------
    Helicopter
        The model in SI units (kg, m, N, rev/min for the rotor speeds), its ``name`` the
        file's path; its trim is checked over the speed range to stay below blade stall.

    Raises
    ------
    InputError
        One line naming the file and the key of a missing, unknown or implausible value.
    """
    path = resolve(name_or_path, "models")
    root = load_toml(path)
    meta = root.table("meta", None)
    title = Path(path).stem
    if meta is not None:
        title = meta.string("title", title)
        meta.string("source", "")
        meta.done()
    atm = root.table("atmosphere")
    rho = _plausible(atm, "density_kg_per_m3", "air_density")
    atm.done()
    aero = root.table("blade_aerodynamics")
    a = _plausible(aero, "lift_slope_per_rad", "lift_slope")
    delta = _plausible(aero, "profile_drag", "profile_drag")
    aero.done()
    main = _load_rotor(root.table("main_rotor"), "main rotor", a, delta)
    tail = _load_rotor(root.table("tail_rotor"), "tail rotor", a, delta)
    h = root.table("helicopter")
    weight = _plausible(h, "weight_N", "weight")
    d_o = limits.check_table(
        h, "flat_plate_area_m2", h.number("flat_plate_area_m2", nonnegative=True), "flat_plate_area"
    )
    arm = _plausible(h, "tail_arm_m", "tail_arm")
    if arm <= main.radius_m:
        # a tail rotor inside the main-rotor disc is not a conventional layout
        raise h.fail("tail_arm_m", f"must exceed the main-rotor radius {main.radius_m:g} m")
    h.done()
    rng = root.table("range", None)
    vmax = 45.0
    if rng is not None:
        vmax = rng.number("max_speed_m_s", 45.0, positive=True)
        rng.done()
    for rotor in (main, tail):
        mu = vmax / rotor.tip_speed_m_s
        if mu > MAX_ADVANCE_RATIO:  # named by its full key: [range] may be absent (default)
            raise root.fail(
                "range.max_speed_m_s",
                f"{vmax:g} m/s is advance ratio {mu:.3g} on the {rotor.name} (tip speed "
                f"{rotor.tip_speed_m_s:.4g} m/s); the model holds to {MAX_ADVANCE_RATIO:g}",
            )
    root.done()
    heli = Helicopter(Atmosphere(rho), main, tail, weight, d_o, arm, vmax, name=str(path))
    _check_trim(heli, str(path))
    return heli


def _check_trim(heli: Helicopter, file: str, n_speeds: int = 10) -> None:
    """Refuse a helicopter whose trim leaves the rotor model's validity (blade stall).

    The trim is evaluated at ``n_speeds`` speeds over 0..max_speed_m_s; the main and tail
    rotors' blade-area thrust coefficients ``t_c`` and the tail collective must stay within
    [`absorber_opt.io.limits.MAX_BLADE_THRUST_COEFFICIENT`][] and
    [`MAX_COLLECTIVE_DEG`][absorber_opt.io.limits.MAX_COLLECTIVE_DEG].
    """
    from absorber_opt.errors import InputError
    from absorber_opt.excitation.trim import trim

    tc_max, col_max = limits.MAX_BLADE_THRUST_COEFFICIENT, limits.MAX_COLLECTIVE_DEG
    for i in range(n_speeds):
        v = heli.max_speed_m_s * i / (n_speeds - 1)
        try:
            tp = trim(heli, v)
        except ValueError as exc:  # the inflow has no root: far outside the model
            raise InputError(f"{file}: helicopter: no trim at {v:g} m/s ({exc})") from None
        if tp.tc_main > tc_max:
            raise InputError(
                f"{file}: helicopter.weight_N: {heli.weight_N:g} N needs main-rotor t_c = "
                f"C_T/s = {tp.tc_main:.3g}, beyond blade stall (plausible t_c <= {tc_max:g})"
            )
        col = math.degrees(tp.collective_rad)
        if tp.tc_tail > tc_max or not abs(col) <= col_max:
            raise InputError(
                f"{file}: helicopter: trim at {v:g} m/s needs a tail collective of {col:.3g} deg "
                f"(t_c = {tp.tc_tail:.3g}), beyond blade stall (plausible: collective <= "
                f"{col_max:g} deg, t_c <= {tc_max:g}); check weight_N, flat_plate_area_m2, "
                f"tail_arm_m and [tail_rotor]"
            )
