"""The damped model of a structure, as every analysis downstream uses it.

[`assemble`][absorber_opt.structures.assemble] turns a structure loaded by
[`absorber_opt.structures.load_structure`][] into an [`MCK`][].
For the test beam it builds the lumped-parameter (default) or finite-element matrices and
adds Rayleigh damping ``C = alpha M + beta K`` fitted to the measured
modal damping ratios at the model's OWN natural frequencies: with two measured modes
and two coefficients the fit is exact, so the damped model has exactly the measured
damping ratios in modes 1 and 2, whatever small error its frequencies carry.
"""

from __future__ import annotations

from typing import Any

from absorber_opt.damping import rayleigh_fit
from absorber_opt.model import MCK
from absorber_opt.structures import modal
from absorber_opt.structures.beam import Beam

BEAM_METHODS = ("lumped", "fem")
DEFAULT_SEGMENTS = 10


def _beam_matrices(beam: Beam, method: str, n: int) -> MCK:
    if method == "lumped":
        from absorber_opt.structures.lumped import lumped_mck

        return lumped_mck(beam, n)
    if method == "fem":
        from absorber_opt.structures.fem import beam_mck

        return beam_mck(beam, n)
    raise ValueError(f"unknown beam method {method!r}; choose from {', '.join(BEAM_METHODS)}")


def _rayleigh_for(beam: Beam, undamped: MCK) -> tuple[float, float] | None:
    if beam.damping is None:
        return None
    zeta = beam.damping.damping_ratios
    freqs, _ = modal.modes(undamped, count=len(zeta))
    return rayleigh_fit(freqs, zeta)


def beam_rayleigh(
    beam: Beam, method: str = "lumped", n: int = DEFAULT_SEGMENTS
) -> tuple[float, float]:
    """Rayleigh coefficients of the damped beam model.

    Fitted by [`absorber_opt.damping.rayleigh_fit`][] to the measured damping
    ratios (``beam.damping``) at the natural frequencies of the ``method`` model with
    ``n`` segments or elements.

    Parameters
    ----------
    beam : Beam
        The beam; it must carry measured damping (``beam.damping``, two modes at least).
    method : {"lumped", "fem"}
        The discrete model whose own natural frequencies the measured ratios are placed at.
    n : int
        Number of segments (lumped) or elements (fem) of that model.

    Returns
    -------
    alpha : float
        Mass-proportional coefficient of ``C = alpha M + beta K``, 1/s.
    beta : float
        Stiffness-proportional coefficient, s.

    Raises
    ------
    ValueError
        The beam has no measured damping, or ``method`` is unknown.
    """
    if beam.damping is None:
        raise ValueError(f"{beam.name}: no measured damping to fit Rayleigh coefficients to")
    result = _rayleigh_for(beam, _beam_matrices(beam, method, n))
    assert result is not None
    return result


def assemble(structure: Any, method: str | None = None, n: int | None = None) -> MCK:
    """Damped mass, damping and stiffness matrices of a structure.

    Parameters
    ----------
    structure
        a [`Beam`][], or any structure of the
        protocol ([`absorber_opt.structures.protocol`][]), whose own ``mck()`` is used.
    method
        for a beam, ``"lumped"`` (default) or ``"fem"``.
    n
        for a beam, the number of segments or elements (default 10).

    Returns
    -------
    MCK
        with ``C = alpha M + beta K`` and ``rayleigh = (alpha, beta)`` fitted so that the modal
        damping ratios equal the measured ones (undamped if the beam has no measured damping). The
        beam has ``attachment_dof`` (the tip) and ``meta["x_m"]``.
    """
    if structure.default_method is None:  # a structure whose model file fixes its mesh
        if method is not None or n is not None:
            raise ValueError("method and n apply to beams only")
        return structure.mck()
    mck = _beam_matrices(structure, method or "lumped", n or DEFAULT_SEGMENTS)
    coeffs = _rayleigh_for(structure, mck)
    return mck if coeffs is None else mck.with_rayleigh(*coeffs)


BEAM_FREQUENCY_METHODS = ("lumped", "myklestad", "continuous", "fem")


def beam_modes_report(beam: Beam, n: int = DEFAULT_SEGMENTS, count: int = 2) -> dict:
    """What ``absorber-opt modes <beam model>`` reports, as plain JSON-ready data.

    Parameters
    ----------
    beam : Beam
        The beam.
    n : int
        Number of segments or elements of the lumped, Myklestad and FE models (the
        continuous model is exact and does not use it).
    count : int
        Number of lowest modes listed per method; at most ``n`` (the Myklestad model has
        ``n`` modes).

    Returns
    -------
    dict
        ``{"model", "segments", "frequencies_hz": {method: [f1, ...]}, "tip_mass_kg",
        "rayleigh": {"alpha", "beta"} | None, "modal_damping_ratio": [...],
        "measured_damping": {"frequencies_hz", "damping_ratios"} | None}``, one frequency
        list per method of ``BEAM_FREQUENCY_METHODS``. The Rayleigh coefficients and modal
        damping ratios are those of the damped lumped model
        ([`assemble`][absorber_opt.structures.assemble.assemble]); frequencies in Hz, tip
        mass in kg, alpha in 1/s, beta in s, damping ratios dimensionless.
    """
    import importlib

    freqs = {}
    for method in BEAM_FREQUENCY_METHODS:
        module = importlib.import_module(f"absorber_opt.structures.{method}")
        freqs[method] = [float(f) for f in module.natural_frequencies(beam, n=n, count=count)]
    damped = assemble(beam, "lumped", n)
    zeta = modal.modal_damping_ratios(damped, count=count) if damped.rayleigh else []
    measured = beam.damping
    return {
        "model": beam.name,
        "segments": n,
        "frequencies_hz": freqs,
        "tip_mass_kg": beam.tip_mass,
        "rayleigh": (
            {"alpha": damped.rayleigh[0], "beta": damped.rayleigh[1]} if damped.rayleigh else None
        ),
        "modal_damping_ratio": [float(z) for z in zeta],
        "measured_damping": (
            {
                "frequencies_hz": list(measured.frequencies_hz),
                "damping_ratios": list(measured.damping_ratios),
            }
            if measured
            else None
        ),
    }
