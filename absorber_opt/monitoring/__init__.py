"""Rotor-order signals, exceedance monitoring and force estimation from absorber responses."""
