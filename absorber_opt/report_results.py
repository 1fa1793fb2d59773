"""What a case declares and its studies return for the report: figures, tables, discrepancies.

Part of `absorber_opt.report` (which re-exports its public names): a study module's
``run(out_dir)`` returns a `StudyResult` listing the PNG figures it wrote, its tables
(written as CSV and Markdown) and where it departs from the reference.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

from absorber_opt.io.files import write_text_atomic


@dataclass(frozen=True)
class Figure:
    """A PNG written by a study.

    Parameters
    ----------
    file : str
        The PNG's file name in the study's output folder (the study must have written it).
    caption : str
        The caption shown under the figure.
    source : str, optional
        The figure of the reference it reproduces, as the report cites it (``"Figure 5"``);
        empty (the default) if none.
    alt : str, optional
        What the figure shows, for readers who cannot see it; empty (the default) takes the
        PNG's own description, else the caption.
    """

    file: str
    caption: str
    source: str = ""
    alt: str = ""


@dataclass(frozen=True)
class Table:
    """A table: rows of values under named columns.

    Parameters
    ----------
    name : str
        File stem: the table is written as ``<name>.csv`` and ``<name>.md``, and anchored
        under this name in the report.
    title : str
        The table's title in the report.
    columns : tuple of str
        Column names, each with its unit where it has one (``"f (Hz)"``).
    rows : tuple of tuple
        The rows, one value per column (numbers, strings or None for an empty cell).
    source : str, optional
        The table of the reference it reproduces; empty (the default) if none.
    """

    name: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    source: str = ""

    def to_csv(self) -> str:
        """The table as CSV text.

        Returns
        -------
        str
            A header row of the column names, then one line per row (``\\n`` line ends).
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        w.writerows(self.rows)
        return buf.getvalue()

    def to_markdown(self) -> str:
        """The table as Markdown text: its title in bold above a pipe table.

        Returns
        -------
        str
            The Markdown; floats with six significant digits, None as an empty cell.
        """

        def cell(v: object) -> str:
            if isinstance(v, float):
                return f"{v:.6g}"
            return "" if v is None else str(v)

        lines = [
            f"**{self.title}**",
            "",
            "| " + " | ".join(self.columns) + " |",
            "|" + "---|" * len(self.columns),
        ]
        lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in self.rows]
        return "\n".join(lines) + "\n"

    def write(self, out_dir: Path) -> None:
        """Write ``<name>.csv`` and ``<name>.md`` into ``out_dir``.

        Each file is written atomically (whole or not at all).

        Parameters
        ----------
        out_dir : pathlib.Path
            An existing folder, the study's output folder.
        """
        write_text_atomic(out_dir / f"{self.name}.csv", self.to_csv())
        write_text_atomic(out_dir / f"{self.name}.md", self.to_markdown())


@dataclass(frozen=True)
class Discrepancy:
    """Where the toolkit departs from the reference it reproduces, with the evidence.

    Parameters
    ----------
    title : str
        A one-line statement of the departure.
    reference : str
        What the reference says (with its section or table).
    toolkit : str
        What the toolkit gives instead.
    evidence : str
        Why the toolkit's reading is right: the check or computation that decides it.
    """

    title: str
    reference: str
    toolkit: str
    evidence: str


@dataclass
class StudyResult:
    """What one study wrote and found.

    Parameters
    ----------
    name : str
        The study's name (its module name), its folder and anchor in the report.
    title : str
        The study's title in the report.
    figures : list of Figure, optional
        The PNG figures it wrote into its output folder; default none.
    tables : list of Table, optional
        Its tables (written as CSV and Markdown by the report runner); default none.
    discrepancies : list of Discrepancy, optional
        Where it departs from the reference; default none.
    notes : list of str, optional
        Paragraphs of text; lines after a note's first keep their layout (a tool's text
        report); default none.
    summary : list of str, optional
        Headline results, shown in the report's summary table at the top; default none.
    """

    name: str
    title: str
    figures: list[Figure] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    discrepancies: list[Discrepancy] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    summary: list[str] = field(default_factory=list)


def save_figure(fig, path: Path, dpi: int = 120) -> str:
    """Lay out, write and close a matplotlib figure (every study's PNGs look alike).

    The PNG carries a text description of its axes (``Description``), which the report
    uses as the image's alt text; it is also returned.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; it is closed afterwards.
    path : pathlib.Path
        The PNG file to write.
    dpi : int, optional
        Resolution, dots per inch (default 120).

    Returns
    -------
    str
        The figure's text description ([`describe_figure`][]).
    """
    import matplotlib.pyplot as plt

    alt = describe_figure(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, metadata={"Description": alt})
    plt.close(fig)
    return alt


_GREEK = {
    "alpha": "α",
    "beta": "β",
    "gamma": "γ",
    "delta": "δ",
    "epsilon": "ε",
    "zeta": "ζ",
    "eta": "η",
    "theta": "θ",
    "lambda": "λ",
    "mu": "μ",
    "nu": "ν",
    "xi": "ξ",
    "pi": "π",
    "rho": "ρ",
    "sigma": "σ",
    "tau": "τ",
    "phi": "φ",
    "chi": "χ",
    "psi": "ψ",
    "omega": "ω",
    "Delta": "Δ",
    "Omega": "Ω",
    "Sigma": "Σ",
    "Phi": "Φ",
    "Lambda": "Λ",
    "cdot": "·",
    "times": "×",
    "approx": "≈",
    "leq": "≤",
    "geq": "≥",
    "infty": "∞",
}


def plain_text(label: str) -> str:
    """A matplotlib label with its mathtext (``$\\omega_a$``) turned into plain text (ωa).

    Parameters
    ----------
    label : str
        A label, title or legend entry, with ``$...$`` mathtext or not.

    Returns
    -------
    str
        The text on one line: Greek letters and a few symbols as Unicode, ``\\mathrm``,
        braces, ``_`` and ``^`` dropped.
    """
    out = []
    for i, part in enumerate(label.split("$")):
        if i % 2:  # inside $...$
            part = re.sub(r"\\mathrm\{([^}]*)\}", r"\1", part)
            part = re.sub(r"\\([A-Za-z]+)", lambda m: _GREEK.get(m.group(1), m.group(1)), part)
            part = part.replace("{", "").replace("}", "").replace("_", "").replace("^", "")
        out.append(part)
    return " ".join("".join(out).split())  # one line: titles may break over two


def describe_figure(fig) -> str:
    """One sentence per panel: what is plotted against what, and the named curves.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to describe.

    Returns
    -------
    str
        E.g. ``"Plot: amplitude against frequency (Hz) (host; with absorber)."``; panels
        without axis labels (colour bars) are skipped, and ``"Figure."`` if none is left.
    """
    panels = []
    shared_x = next((a.get_xlabel() for a in reversed(fig.axes) if a.get_xlabel()), "")
    for ax in fig.axes:
        # panels over a shared axis carry its label only on the bottom one
        y, x = plain_text(ax.get_ylabel()), plain_text(ax.get_xlabel() or shared_x)
        if not (x or y):
            continue  # colour bars and empty panels
        text = f"{y or 'value'} against {x or 'index'}"
        title = plain_text(ax.get_title())
        if title:
            text = f"{title}: {text}"
        names = [plain_text(t.get_text()) for t in (ax.get_legend() or _NoLegend()).get_texts()]
        if names:
            text += " (" + "; ".join(n for n in names if n) + ")"
        panels.append(text)
    kind = "Plot" if len(panels) < 2 else f"{len(panels)} panels"
    return f"{kind}: " + ". ".join(panels) + "." if panels else "Figure."


class _NoLegend:
    def get_texts(self) -> list:
        return []


@dataclass(frozen=True)
class Case:
    """A case study: a package of study modules and how the report presents them.

    Parameters
    ----------
    title, intro : str
        Heading and first paragraph of the report.
    order : tuple of str, optional
        Study module names in reading order. If given, it is the list of studies: other
        modules of the package (printed values, helpers) are not run. If empty, every module
        of the package not starting with ``_`` is a study.
    departures_title, departures_intro : str, optional
        Heading and paragraph of the section that gathers the discrepancies.
    """

    title: str
    intro: str
    order: tuple[str, ...] = ()
    departures_title: str = "Where the toolkit departs from the reference"
    departures_intro: str = ""
