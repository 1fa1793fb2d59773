"""Tail rotor dynamics: trim, flapping, hub loads and the excitation they give."""

from absorber_opt.excitation.excitation import Excitation, Harmonic

__all__ = ["Excitation", "Harmonic"]
