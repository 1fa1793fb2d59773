"""Harmonic excitation: what the rotor gives the design (orders, Hz, N)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Harmonic:
    """One harmonic of a periodic force.

    Parameters
    ----------
    order : int
        Rotor order of the harmonic [per rev], e.g. 2 for 2/rev.
    frequency_hz : float
        Frequency of the harmonic [Hz] (not rad/s).
    amplitude_N : float
        Amplitude of the force harmonic [N].
    """

    order: int
    frequency_hz: float
    amplitude_N: float


@dataclass(frozen=True)
class Excitation:
    """A periodic force as a set of harmonics (the constant part excluded).

    Parameters
    ----------
    harmonics : tuple of Harmonic
        The harmonics of the force, each with its order, frequency [Hz] and amplitude [N].
    label : str, optional
        Name of the excitation for reports; default empty.
    """

    harmonics: tuple[Harmonic, ...]
    label: str = ""

    @property
    def frequencies_hz(self) -> list[float]:
        return [h.frequency_hz for h in self.harmonics]

    @property
    def amplitudes_N(self) -> list[float]:
        return [h.amplitude_N for h in self.harmonics]

    @classmethod
    def from_orders(
        cls, rpm: float, orders: list[int], amplitudes_N: list[float] | None = None, label: str = ""
    ) -> Excitation:
        """Harmonics at rotor ``orders`` of a rotor at ``rpm`` (unit amplitudes by default).

        Parameters
        ----------
        rpm : float
            Rotor speed [rev/min]; order n is at ``n rpm / 60`` Hz.
        orders : list of int
            Rotor orders [per rev] of the harmonics, e.g. ``[1, 2]`` for 1/rev and 2/rev.
        amplitudes_N : list of float, optional
            Amplitude of each order's force [N], one per entry of ``orders``; default 1 N each.
        label : str, optional
            Name of the excitation for reports.

        Returns
        -------
        Excitation
            One [`Harmonic`][absorber_opt.excitation.excitation.Harmonic] per order, in the
            order given.
        """
        amps = amplitudes_N if amplitudes_N is not None else [1.0] * len(orders)
        return cls(
            tuple(Harmonic(n, n * rpm / 60.0, a) for n, a in zip(orders, amps, strict=True)),
            label,
        )
