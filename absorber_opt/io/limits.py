"""Plausible ranges of physical inputs: values that parse but make no physical sense.

A value can be a valid number and still be absurd: a beam 1e-150 m long, air of density
1e-12 kg/m^3, a host of 1e-300 kg. Such values do not fail where they are read; they fail
later, as a singular matrix or a root finder's traceback, or worse they give an answer.
Every loader checks them here, against ONE table of generous ranges (`RANGES`),
and refuses a value outside with one line naming the file, the key and the admissible
range. The ranges are wide on purpose: they cover every structure, material, rotor and
record the toolkit is meant for, from a laboratory beam to a heavy helicopter, and stop
only values no such system has. List them with ``python -m absorber_opt.io.limits``.

Besides the table, three checks relate several values, each with its reason:

- [`check_rayleigh`][]: measured damping ratios that a Rayleigh fit ``C = alpha M +
  beta K`` turns into a negative coefficient, i.e. negative damping on the lowest
  (alpha < 0) or highest (beta < 0) modes. Admissible: ``zeta_2 / zeta_1`` between
  ``f_1 / f_2`` and ``f_2 / f_1``.
- [`check_window`][]: a monitoring window shorter than one rotor revolution holds no
  full period of the 1/rev order it is to measure.
- the rotor trim ([`absorber_opt.excitation.model`][]) is refused beyond blade stall:
  collective pitch above [`MAX_COLLECTIVE_DEG`][] or a blade-area thrust coefficient
  ``t_c = C_T / s`` above [`MAX_BLADE_THRUST_COEFFICIENT`][] (mean lift coefficient
  ``6 t_c`` = 1.5), where the model's linear aerodynamics no longer hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from absorber_opt.errors import InputError


@dataclass(frozen=True)
class Range:
    """An admissible closed interval ``[low, high]`` in ``unit``, and what it covers.

    Parameters
    ----------
    low : float
        Smallest admissible value, in ``unit`` (SI).
    high : float
        Largest admissible value, in ``unit`` (SI).
    unit : str
        The SI unit of both bounds as messages print it (``"kg"``, ``"N/m"``); empty for a
        dimensionless quantity or a count.
    covers : str
        What the range spans, for messages and the table (``"foam to osmium"``).
    """

    low: float
    high: float
    unit: str
    covers: str

    def text(self) -> str:
        """The range as the messages write it, e.g. ``"0.001 to 1000 m"``.

        Returns
        -------
        str
            ``"<low> to <high>"`` in ``%g`` form, followed by the unit if there is one.
        """
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.low:g} to {self.high:g}{unit}"


RANGES: dict[str, Range] = {
    # structures
    "length": Range(1e-3, 1e3, "m", "a 1 mm specimen to a 1 km span"),
    "section_size": Range(1e-4, 1e2, "m", "section width, height"),
    "wall_thickness": Range(1e-6, 1.0, "m", "foil to heavy plate"),
    "youngs_modulus": Range(1e5, 1.5e12, "Pa", "soft foam to diamond"),
    "density": Range(10.0, 3e4, "kg/m^3", "foam to osmium"),
    "area": Range(1e-12, 10.0, "m^2", "cross-section area"),
    "second_moment": Range(1e-24, 10.0, "m^4", "cross-section second moment"),
    "stiffener_area": Range(0.0, 1.0, "m^2", "stringer, longeron area"),
    "point_mass": Range(1e-6, 1e6, "kg", "a sensor to a heavy machine"),
    "point_inertia": Range(0.0, 1e7, "kg m^2", "rotary inertia of a point mass"),
    # root spring relative to the beam, K_t L / EI: below, the beam is a pendulum on a
    # limp hinge; above, the spring is a clamp to round-off
    "root_stiffness_ratio": Range(1e-3, 1e12, "", "root spring K_t L / (E I)"),
    "tip_mass_ratio": Range(0.0, 1e4, "", "tip mass over beam mass"),
    "mounting_stiffness": Range(1.0, 1e14, "N/m or N m/rad", "mounting springs"),
    "n_elements": Range(1, 20_000, "", "elements of the tail boom (20,000: ~1 GB)"),
    # 1-DOF hosts and absorbers
    "host_mass": Range(1e-6, 1e9, "kg", "a MEMS resonator to a tall building"),
    "host_stiffness": Range(1e-3, 1e13, "N/m", "host stiffness"),
    "host_frequency": Range(1e-3, 1e5, "Hz", "host natural frequency sqrt(k/m)/(2 pi)"),
    "damping_ratio": Range(0.0, 1.0, "", "critical damping at most"),
    # imported and identified modes: the file's values, converted to SI
    "modal_frequency": Range(0.0, 1e6, "Hz", "a structural mode (0: rigid body)"),
    "generalised_mass": Range(1e-9, 1e12, "kg", "modal mass of a mode as the file scales it"),
    # rotorcraft
    "air_density": Range(0.01, 2.0, "kg/m^3", "any atmosphere from 30 km altitude to -60 C"),
    "weight": Range(1.0, 2e6, "N", "a model helicopter to the heaviest rotorcraft"),
    "flat_plate_area": Range(0.0, 100.0, "m^2", "fuselage drag area"),
    "rotor_radius": Range(0.05, 30.0, "m", "rotor radius"),
    "rotor_speed": Range(10.0, 5e4, "rpm", "rotor speed"),
    "blade_mass": Range(1e-3, 1e4, "kg", "one blade"),
    "lift_slope": Range(1.0, 7.0, "1/rad", "section lift slope (thin airfoil: 2 pi)"),
    "profile_drag": Range(1e-3, 0.1, "", "mean profile drag coefficient"),
    "tail_arm": Range(0.1, 100.0, "m", "main-rotor shaft to tail-rotor hub"),
    # records
    "sampling_rate": Range(1.0, 1e7, "Hz", "record sampling rate"),
    # file formats: UFF 164's factors, file units per SI unit (nm per m to km per m)
    "unit_factor": Range(1e-6, 1e9, "", "file units per metre or per newton (UFF 164)"),
}

MAX_FREQUENCY_HZ = 1e6
"""Highest drive, band or tuning frequency a study may give (Hz): well above any structural
mode; far beyond it the dimensionless response overflows and the solver sees NaN."""
MAX_HINF_GRID = 5000
"""Most hinf grid points per band: each is an IPOPT constraint (200,000 took 10 GB)."""
MAX_CHECK_POINTS = 20000
"""Most frequencies of a modal study's full-model check (``[check] points``): each is a
solve of the whole structure."""
MAX_SEGMENTS = 2000
"""Most segments or elements of a beam model (``segments``, ``--segments``): 100,000 asked
for a 74.5 GiB dense matrix."""
MAX_ABSORBERS = 200
"""Most absorbers of one design file: each adds a dof to every FRF solve (10,000 ran past
120 s in ``frf``); the benchmarks go to 16."""
MAX_RECORD_MAGNITUDE = 1e30
"""Largest magnitude of a measured sample, in the record's units: no sensor reads more,
and beyond ~1e150 the least-squares fits' sums of squares overflow to inf."""
MAX_COLLECTIVE_DEG = 30.0
"""Largest collective pitch a trim may need; beyond it the blades are stalled."""
MAX_BLADE_THRUST_COEFFICIENT = 0.25
"""Largest ``t_c = C_T / s`` (mean blade lift coefficient ``6 t_c`` = 1.5: blade stall)."""


def check(value: float, quantity: str, where: str, scale: float = 1.0) -> float:
    """``value`` if ``value / scale`` lies in ``RANGES[quantity]``, else [`InputError`][].

    Parameters
    ----------
    value : float
        The value as given, in SI (the unit of ``RANGES[quantity]``).
    quantity : str
        Key of `RANGES`.
    where : str
        ``"file: key"`` (or ``"--option"``) naming the value in the message.
    scale : float, optional
        For a range of ratios, the reference the value is divided by; the message then
        also gives the admissible absolute range. Default 1: ``value`` itself is checked.

    Returns
    -------
    float
        ``value``, unchanged.

    Raises
    ------
    InputError
        One line naming ``where``, the value and the plausible range, if it is outside.
    """
    r = RANGES[quantity]
    ratio = value / scale
    if r.low <= ratio <= r.high:
        return value
    if scale == 1.0:
        raise InputError(
            f"{where}: {value:g}{' ' + r.unit if r.unit else ''} is outside the plausible "
            f"range {r.text()} ({r.covers})"
        )
    raise InputError(
        f"{where}: {value:g} is {ratio:.3g} times the reference; the plausible "
        f"{r.covers} is {r.text()}, here {r.low * scale:g} to {r.high * scale:g}"
    )


def check_finite(values, where: str) -> None:
    """Refuse an array holding NaN or inf (a shape, a record) in one line naming ``where``.

    Parameters
    ----------
    values : array_like
        Numbers of any shape, convertible to a float array; any unit.
    where : str
        What the message names, e.g. ``"model.uff: mode 1 (58.1 Hz): shape"``.

    Raises
    ------
    InputError
        With the count of non-finite values and the index of the first, if any.
    """
    import numpy as np

    a = np.asarray(values, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        first = np.unravel_index(int(np.argmax(bad)), a.shape) if a.ndim else ()
        at = f" (first at index {tuple(int(i) for i in first)})" if a.ndim else ""
        raise InputError(f"{where}: holds {int(bad.sum())} non-finite value(s){at}")


def check_table(t, key: str, value: float, quantity: str, scale: float = 1.0) -> float:
    """[`check`][] for a key of a [`Table`][absorber_opt.io.files.Table] (None passes).

    Parameters
    ----------
    t : Table
        The table the value was read from; its file and the key's full name go in the
        message.
    key : str
        The key within ``t``.
    value : float or None
        The value read, in SI; ``None`` (an absent optional key) and an infinite value (an
        unbounded limit) pass unchecked.
    quantity : str
        Key of `RANGES`.
    scale : float, optional
        Reference the value is divided by for a range of ratios (see [`check`][]).

    Returns
    -------
    float or None
        ``value``, unchanged.

    Raises
    ------
    InputError
        ``"<file>: <key>: ..."`` if the value is outside the plausible range.
    """
    if value is None or (isinstance(value, float) and math.isinf(value)):
        return value
    return check(value, quantity, f"{t.file}: {t.key(key)}", scale)


def check_rayleigh(frequencies_hz, damping_ratios, where: str) -> None:
    """Refuse measured damping whose Rayleigh fit has a negative coefficient.

    With ``zeta(w) = alpha / (2 w) + beta w / 2`` through two modes, ``beta >= 0`` needs
    ``zeta_2 f_2 >= zeta_1 f_1`` and ``alpha >= 0`` needs ``zeta_2 f_1 <= zeta_1 f_2``.
    For more modes the least-squares fit of
    [`absorber_opt.damping.rayleigh_fit`][] is checked.

    Parameters
    ----------
    frequencies_hz : sequence of float
        Modal frequencies [Hz]; with fewer than two nothing is checked.
    damping_ratios : sequence of float
        Damping ratio of each mode [-], one per frequency.
    where : str
        What the message names, e.g. the file and key of the damping.

    Raises
    ------
    InputError
        If the fit gives alpha < 0 [1/s] or beta < 0 [s]; for two modes the message gives
        the admissible damping ratios of the second.
    """
    from absorber_opt.damping import rayleigh_fit

    f, z = list(frequencies_hz), list(damping_ratios)
    if len(f) < 2:
        return
    alpha, beta = rayleigh_fit(f, z)
    if alpha >= 0 and beta >= 0:
        return
    part = "higher" if beta < 0 else "lower"
    coef = f"beta = {beta:.3g} s" if beta < 0 else f"alpha = {alpha:.3g} 1/s"
    hint = ""
    if len(f) == 2:
        (f1, z1), (f2, z2) = sorted(zip(f, z, strict=True))
        hint = (
            f"; admissible: zeta at {f2:g} Hz between {z1 * f1 / f2:.3g} and {z1 * f2 / f1:.3g}"
            f" for zeta {z1:g} at {f1:g} Hz"
        )
    raise InputError(
        f"{where}: the Rayleigh fit gives {coef} < 0, i.e. negative damping on the {part} "
        f"modes{hint}"
    )


def check_window(window_s: float, rpm: float, where: str = "--window") -> float:
    """A monitoring window must hold at least one rotor revolution (``60 / rpm`` s).

    Parameters
    ----------
    window_s : float
        Window length [s].
    rpm : float
        Rotor speed [rev/min].
    where : str, optional
        What the message names (the option or key of the window).

    Returns
    -------
    float
        ``window_s``, unchanged.

    Raises
    ------
    InputError
        If the window is shorter than one revolution (or NaN).
    """
    rev = 60.0 / rpm
    if not window_s >= rev:
        raise InputError(
            f"{where}: window of {window_s:g} s is too short: less than one revolution "
            f"({rev:.4g} s at {rpm:g} rpm); the plausible window is at least {rev:.4g} s"
        )
    return window_s


def describe() -> str:
    """The table of `RANGES` as text, one quantity a line.

    Returns
    -------
    str
        A header line, one line per quantity (name, range with unit, what it covers), then
        the hinf grid and trim limits; what ``python -m absorber_opt.io.limits`` prints.
    """
    lines = [f"{'quantity':<22} {'plausible range':<34} covers"]
    for name, r in RANGES.items():
        lines.append(f"{name:<22} {r.text():<34} {r.covers}")
    lines.append(
        f"{'hinf grid':<22} {'3 to ' + str(MAX_HINF_GRID) + ' points per band':<34} "
        "IPOPT constraints"
    )
    trim = f"collective <= {MAX_COLLECTIVE_DEG:g} deg, t_c <= {MAX_BLADE_THRUST_COEFFICIENT:g}"
    lines.append(f"{'trim':<22} {trim:<34} blade stall")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(describe())
