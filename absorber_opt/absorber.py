"""The physical parameters of a host and its absorbers (SI units, immutable)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Host:
    """A 1-DOF effective host: the structure's mode an absorber is tuned to.

    Parameters
    ----------
    mass : float
        Effective (modal) mass of the host, kg.
    stiffness : float
        Effective stiffness of the host, N/m.
    damping : float, optional
        Viscous damping of the host, N s/m; 0 (the default) is an undamped host.
    """

    mass: float
    stiffness: float
    damping: float = 0.0

    @property
    def natural_frequency_hz(self) -> float:
        return math.sqrt(self.stiffness / self.mass) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        return self.damping / (2 * math.sqrt(self.stiffness * self.mass))

    @classmethod
    def from_frequency(cls, mass: float, frequency_hz: float, damping_ratio: float = 0.0) -> Host:
        """Host of given mass (kg), natural frequency (Hz) and damping ratio (-).

        Parameters
        ----------
        mass : float
            Host mass, kg.
        frequency_hz : float
            Undamped natural frequency of the host, Hz (not rad/s).
        damping_ratio : float, optional
            Viscous damping ratio of the host, -; 0 (the default) is an undamped host.

        Returns
        -------
        Host
            The host of stiffness ``mass (2 pi frequency_hz)^2`` (N/m) and damping
            ``2 damping_ratio sqrt(k mass)`` (N s/m).
        """
        k = mass * (2 * math.pi * frequency_hz) ** 2
        return cls(mass, k, 2 * damping_ratio * math.sqrt(k * mass))

    def reference_host(self) -> Host:
        """The 1-DOF host that mass ratios refer to: this host (a modal host answers the
        same with its reference mass and first mode).

        Returns
        -------
        Host
            This host itself.
        """
        return self

    def as_dict(self) -> dict[str, float]:
        """The JSON form used by ``design --json`` and ``design --export``.

        Returns
        -------
        dict of str to float
            ``mass_kg`` (kg), ``stiffness_N_per_m`` (N/m) and ``damping_Ns_per_m`` (N s/m).
        """
        return {
            "mass_kg": self.mass,
            "stiffness_N_per_m": self.stiffness,
            "damping_Ns_per_m": self.damping,
        }


@dataclass(frozen=True)
class Absorber:
    """One absorber: a mass on a spring and damper to its attachment point.

    ``Absorber(m, k, c)`` is the viscous TMD; another device
    ([`absorber_opt.devices`][]) adds its inertance or its loss factor.

    Parameters
    ----------
    mass : float
        Absorber mass, kg (without the inertance).
    stiffness : float
        Spring to the attachment point, N/m.
    damping : float
        Viscous damper to the attachment point, N s/m (0 for ``hysteretic``).
    device : str, optional
        Device key of [`absorber_opt.devices`][]: ``"tmd"`` (the default), ``"tmdi"``,
        ``"parallel"``, ``"series"`` or ``"hysteretic"``.
    inertance : float, optional
        Inertance of the inerter of ``tmdi``, ``parallel`` and ``series``, kg; 0 (the
        default) for the other devices.
    loss_factor : float, optional
        Loss factor ``eta`` of ``hysteretic``, whose link is ``k (1 + i eta)``, -; 0 (the
        default) for the other devices.
    flywheel_mass : float, optional
        Physical mass of the inerter's flywheel, kg, counted in [`total_mass`][]; 0 (the
        default) counts the inertance in the dynamics only.
    """

    mass: float
    stiffness: float
    damping: float
    device: str = "tmd"
    inertance: float = 0.0
    loss_factor: float = 0.0
    flywheel_mass: float = 0.0

    @property
    def inertia(self) -> float:
        """kg: the inertia the tuning and damping ratio refer to (``m + b`` for ``tmdi`` and
        ``parallel``, whose inerter moves with the mass on a held host; else ``m``)."""
        if self.device in ("tmdi", "parallel"):
            return self.mass + self.inertance
        return self.mass

    @property
    def dynamic_mass(self) -> float:
        """kg: the mass in the absorber's own equation (``m + b`` for the grounded
        ``tmdi``, whose inerter is a grounded mass there; else ``m``)."""
        return self.mass + self.inertance if self.device == "tmdi" else self.mass

    @property
    def total_mass(self) -> float:
        """kg: the mass added to the structure (absorber mass plus any flywheel)."""
        return self.mass + self.flywheel_mass

    @property
    def tuning_hz(self) -> float:
        """Natural frequency of the absorber on a fixed base, Hz (on [`inertia`][])."""
        return math.sqrt(self.stiffness / self.inertia) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """The absorber's own damping ratio c / (2 I omega_a), ``I`` the [`inertia`][]."""
        return self.damping / (2 * math.sqrt(self.stiffness * self.inertia))

    @classmethod
    def from_ratios(
        cls, host_mass: float, mass_ratio: float, tuning_hz: float, damping_ratio: float
    ) -> Absorber:
        """Absorber from mass ratio m_a/m_host, tuning frequency (Hz) and own damping ratio.

        Parameters
        ----------
        host_mass : float
            Mass the ratio refers to, kg.
        mass_ratio : float
            Absorber mass over ``host_mass``, -.
        tuning_hz : float
            Natural frequency of the absorber on a fixed base, Hz (not rad/s).
        damping_ratio : float
            The absorber's own viscous damping ratio ``c / (2 m omega_a)``, -.

        Returns
        -------
        Absorber
            The TMD of mass ``m = mass_ratio host_mass`` (kg), stiffness ``m omega_a^2``
            (N/m) and damping ``2 damping_ratio m omega_a`` (N s/m), with
            ``omega_a = 2 pi tuning_hz`` (rad/s).
        """
        m = mass_ratio * host_mass
        w = 2 * math.pi * tuning_hz
        return cls(m, m * w * w, 2 * damping_ratio * m * w)

    def as_dict(self, host_mass: float | None = None) -> dict[str, float | str]:
        """The JSON form used by ``design --json`` and ``design --export`` (the device's
        keys only for a device other than the TMD).

        Parameters
        ----------
        host_mass : float or None, optional
            Mass the ratios refer to, kg. Given, the dict adds ``mass_ratio`` (and
            ``inertance_ratio`` for an inerter device); None (the default) leaves them out.

        Returns
        -------
        dict of str to float or str
            ``mass_kg`` (kg), ``stiffness_N_per_m`` (N/m), ``damping_Ns_per_m`` (N s/m),
            ``damping_ratio`` (-) and ``tuning_hz`` (Hz), plus ``device`` and its
            ``loss_factor`` (-) or ``inertance_kg`` (kg) and ``flywheel_mass_kg`` (kg, when
            nonzero) for a device other than the TMD.
        """
        d: dict[str, float | str] = {
            "mass_kg": self.mass,
            "stiffness_N_per_m": self.stiffness,
            "damping_Ns_per_m": self.damping,
            "damping_ratio": self.damping_ratio,
            "tuning_hz": self.tuning_hz,
        }
        if host_mass is not None:
            d["mass_ratio"] = self.mass / host_mass
        if self.device != "tmd":
            d["device"] = self.device
            if self.device == "hysteretic":
                d["loss_factor"] = self.loss_factor
            else:
                d["inertance_kg"] = self.inertance
                if host_mass is not None:
                    d["inertance_ratio"] = self.inertance / host_mass
            if self.flywheel_mass:
                d["flywheel_mass_kg"] = self.flywheel_mass
        return d

    def link(self, w):
        """Complex dynamic stiffness ``Y(w)`` (N/m) between the mass and its attachment at
        angular frequencies ``w`` (rad/s, numpy).

        Parameters
        ----------
        w : float or array_like
            Angular frequencies, rad/s (not Hz), any shape.

        Returns
        -------
        numpy.ndarray
            Complex ``Y(w)``, N/m, of the shape of ``w`` (``k + i c w`` for the TMD and
            TMDI; see [`absorber_opt.devices`][] for the others).
        """
        from absorber_opt.devices import link_complex

        extra = self.loss_factor if self.device == "hysteretic" else self.inertance
        return link_complex(self.device, w, self.damping, self.stiffness, extra)

    def transmissibility(self, w):
        """Complex absorber motion per attachment motion ``T = Y / (Y - M w^2)`` (numpy).

        ``M`` is the [`dynamic_mass`][] and ``Y`` the [`link`][].

        Parameters
        ----------
        w : float or array_like
            Angular frequencies, rad/s (not Hz), any shape.

        Returns
        -------
        numpy.ndarray
            Complex transmissibility ``T``, -, of the shape of ``w``.
        """
        y = self.link(w)
        return y / (y - self.dynamic_mass * np.asarray(w, float) ** 2)
