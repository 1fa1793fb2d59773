"""The structure protocol: what every structure answers, whatever it is made of.

A structure is one of the toolkit's own models ([`Beam`][absorber_opt.structures.beam.Beam],
[`TailBoom`][absorber_opt.structures.tail_boom.TailBoom]) or imported or identified modes
([`ModalModel`][absorber_opt.modal_model.ModalModel]). Each answers:

- ``has_matrices``: whether ``mck()`` gives assembled M, C, K;
- ``mck(method=None, segments=None)``: the damped [`MCK`][absorber_opt.model.MCK] (SI), or
  ``ValueError`` for imported modes;
- ``modes(count=None, ...)``: its normal modes as a ``ModalModel`` (SI);
- ``modes_report(segments=None, count=None, reference=None)``: what ``absorber-opt modes``
  prints, with ``report_kind`` naming its layout (``"beam"``, ``"tail_boom"``, ``"modes"``);
- ``attachment_dof``: the dof hosts and absorbers default to;
- ``segments_range``, ``count_range``: the discretisation and report sizes it accepts
  (``None``: the option does not apply);
- ``default_method``, ``default_segments``: the discretisation ``mck()`` chooses when the
  user may choose another (a beam's), ``None`` where the model file fixes it.

Callers ask these, never the structure's type.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Structure(Protocol):
    """What a structure answers (see the module docstring)."""

    has_matrices: bool
    segments_range: tuple[int, int] | None
    count_range: tuple[int, int] | None
    report_kind: str
    default_method: str | None
    default_segments: int | None

    def mck(self, method: str | None = None, segments: int | None = None) -> Any:
        """The damped assembled model.

        Parameters
        ----------
        method : str, optional
            The discretisation, where the user may choose one (a beam's ``"lumped"`` or
            ``"fem"``); ``None`` for ``default_method``.
        segments : int, optional
            Segments or elements of the discretisation, within ``segments_range``; ``None``
            for the default (``default_segments``, or the model file's mesh).

        Returns
        -------
        MCK
            Mass (kg), damping (N s/m) and stiffness (N/m) matrices (kg m^2, N m s/rad,
            N m/rad on rotations) with dof labels and ``attachment_dof``.

        Raises
        ------
        ValueError
            The structure has no matrices (imported modes, ``has_matrices`` false), or
            ``method`` does not apply to it.
        """
        ...

    def modes(self, count: int | None = None, method=None, segments=None) -> Any:
        """Its normal modes.

        Parameters
        ----------
        count : int, optional
            Number of lowest modes; ``None`` for all.
        method : str, optional
            The discretisation, as for [`mck`][absorber_opt.structures.protocol.Structure.mck].
        segments : int, optional
            Segments or elements, as for ``mck``.

        Returns
        -------
        ModalModel
            Natural frequencies (Hz), damping ratios and shapes, in SI units.
        """
        ...

    def modes_report(self, segments=None, count=None, reference=None) -> dict:
        """What ``absorber-opt modes`` reports of the structure, as JSON-ready data.

        Parameters
        ----------
        segments : int, optional
            Segments or elements of the model, within ``segments_range`` (``None``: the
            default; ignored where ``segments_range`` is ``None``).
        count : int, optional
            Number of modes listed, within ``count_range`` (``None``: the default).
        reference : dict, optional
            The model file's validated ``[reference]`` table
            ([`absorber_opt.structures.load_reference`][]).

        Returns
        -------
        dict
            The report, laid out as ``report_kind`` names; frequencies in Hz.
        """
        ...

    @property
    def attachment_dof(self) -> str | None: ...
