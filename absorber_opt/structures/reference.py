"""Frequency correlation of a model with reference values: tables, tolerance rules.

A model is commonly accepted if its natural frequencies agree with measured (or published)
ones within a tolerance (e.g. 5 %). Some published "correlation factors" divide the
difference by the MEAN of the two frequencies; [`percent_difference`][] offers both that
and the usual relative-to-reference definition. The rules of a model file's
``[[reference.correlation]]`` tables are applied by [`reference_correlation`][].

Part of the structures layer, so that a model can check itself against its file's reference
values; [`absorber_opt.analysis.correlation`][] re-exports every name and adds the MAC
pairing of mode shapes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


def percent_difference(reference: float, value: float, relative_to: str = "reference") -> float:
    """``100 (value - reference) / base`` with base the reference or the mean of the two.

    Parameters
    ----------
    reference : float
        The reference (measured or published) value, e.g. a frequency in Hz.
    value : float
        The model's value, in the same unit.
    relative_to : {"reference", "mean"}
        The base of the percentage: the reference frequency, or the mean of the two (the
        published correlation factors).

    Returns
    -------
    float
        The signed difference in percent (positive: the model is higher).

    Raises
    ------
    ValueError
        An unknown ``relative_to``.
    """
    if relative_to == "reference":
        base = reference
    elif relative_to == "mean":
        base = 0.5 * (reference + value)
    else:
        raise ValueError(f"relative_to must be 'reference' or 'mean', got {relative_to!r}")
    return 100.0 * (value - reference) / base


@dataclass(frozen=True)
class FrequencyRow:
    """One mode of a frequency table: reference and model frequency and their difference.

    Attributes
    ----------
    label : str
        The mode's label (``"mode 1"``, ``"lateral bending"``).
    reference_hz : float or None
        Reference (measured or published) frequency [Hz]; None if not available.
    model_hz : float or None
        The model's frequency [Hz]; None if not available.
    difference_hz : float or None
        ``model_hz - reference_hz`` [Hz]; None where either is.
    difference_percent : float or None
        The signed difference in percent of the reference or of the mean of the two (as the
        table was built), positive when the model is higher; None where either is.
    """

    label: str
    reference_hz: float | None
    model_hz: float | None
    difference_hz: float | None
    difference_percent: float | None


def frequency_table(
    reference_hz: Sequence[float | None],
    model_hz: Sequence[float | None],
    labels: Sequence[str] | None = None,
    relative_to: str = "reference",
) -> list[FrequencyRow]:
    """Pair reference and model frequencies mode by mode (``None`` = not available).

    Parameters
    ----------
    reference_hz : sequence of float or None
        (n_modes,) reference frequencies, Hz.
    model_hz : sequence of float or None
        (n_modes,) the model's frequencies, Hz, in the same mode order.
    labels : sequence of str, optional
        One label per mode; ``None`` for ``"mode 1"``, ``"mode 2"``, ...
    relative_to : {"reference", "mean"}
        The base of the percentage: the reference frequency, or the mean of the two (the
        published correlation factors).

    Returns
    -------
    list of FrequencyRow
        One row per mode; its differences (Hz, %) are ``None`` where either frequency is.

    Raises
    ------
    ValueError
        ``reference_hz`` and ``model_hz`` differ in length.
    """
    if len(reference_hz) != len(model_hz):
        raise ValueError("reference_hz and model_hz differ in length")
    labels = labels or [f"mode {i + 1}" for i in range(len(reference_hz))]
    rows = []
    for lab, r, m in zip(labels, reference_hz, model_hz, strict=True):
        if r is None or m is None:
            rows.append(FrequencyRow(lab, r, m, None, None))
        else:
            rows.append(
                FrequencyRow(
                    lab, float(r), float(m), float(m - r), percent_difference(r, m, relative_to)
                )
            )
    return rows


@dataclass(frozen=True)
class CorrelationResult:
    """Outcome of the frequency rule ``|f_model - f_measured| <= tolerance * base``.

    Attributes
    ----------
    rows : tuple of FrequencyRow
        One row per mode, with its frequencies [Hz] and differences [Hz, %].
    passed : tuple of bool
        Whether each mode passed, one per row (a mode with a missing frequency fails).
    tolerance : float
        Allowed difference as a fraction of the base [-] (0.05 = 5 %).
    """

    rows: tuple[FrequencyRow, ...]
    passed: tuple[bool, ...]
    tolerance: float

    @property
    def all_passed(self) -> bool:
        return all(self.passed)

    def as_dict(self) -> dict:
        """The result as JSON-ready data.

        Returns
        -------
        dict
            ``{"tolerance_percent", "all_passed", "modes": [{"label", "reference_hz",
            "model_hz", "difference_percent", "passed"}]}``; frequencies in Hz.
        """
        return {
            "tolerance_percent": 100 * self.tolerance,
            "all_passed": self.all_passed,
            "modes": [
                {
                    "label": r.label,
                    "reference_hz": r.reference_hz,
                    "model_hz": r.model_hz,
                    "difference_percent": r.difference_percent,
                    "passed": p,
                }
                for r, p in zip(self.rows, self.passed, strict=True)
            ],
        }


def correlation_check(
    measured_hz: Sequence[float],
    model_hz: Sequence[float],
    tolerance: float = 0.05,
    labels: Sequence[str] | None = None,
    relative_to: str = "reference",
) -> CorrelationResult:
    """The frequency rule ``|f_model - f_measured| <= tolerance * base``.

    Parameters
    ----------
    measured_hz, model_hz : sequence of float
        (n_modes,) paired measured and model frequencies, Hz (``None`` where one is
        missing: that mode fails).
    tolerance : float
        Allowed difference as a fraction of the base (0.05 = 5 %).
    labels : sequence of str, optional
        One label per mode; ``None`` for ``"mode 1"``, ``"mode 2"``, ...
    relative_to : {"reference", "mean"}
        ``"reference"`` (base = measured) or ``"mean"`` (the published
        correlation factors).

    Returns
    -------
    CorrelationResult
        The rows, whether each mode passed, and ``tolerance``.
    """
    rows = frequency_table(measured_hz, model_hz, labels, relative_to)
    passed = tuple(
        r.difference_percent is not None and abs(r.difference_percent) <= 100 * tolerance
        for r in rows
    )
    return CorrelationResult(tuple(rows), passed, tolerance)


def reference_correlation(first_of_kind: dict[str, float], rules: Sequence[dict]) -> dict:
    """Apply correlation rules to a model's first frequency of each mode kind.

    Parameters
    ----------
    first_of_kind
        the model's first natural frequency (Hz) of each mode kind, e.g.
        ``{"lateral bending": 58.1, "torsion": 240.3}``.
    rules
        ``[{"label", "rtol", "frequencies_hz": {kind: Hz}}]``, as a model file's
        ``[[reference.correlation]]`` tables give them.

    Returns
    -------
    dict
        ``{"passed": bool, "checks": [{"label", "rtol", **CorrelationResult.as_dict()}]}``:
        one check per rule; ``passed`` when every mode of every rule passed.
    """
    checks = []
    for rule in rules:
        kinds = list(rule["frequencies_hz"])
        result = correlation_check(
            [rule["frequencies_hz"][k] for k in kinds],
            [first_of_kind.get(k) for k in kinds],
            rule["rtol"],
            kinds,
        )
        checks.append({"label": rule["label"], "rtol": rule["rtol"], **result.as_dict()})
    return {"passed": all(c["all_passed"] for c in checks), "checks": checks}
