"""Case studies and their report: run every study of a case, write one self-contained HTML page.

A *case* is a Python package in a studies folder (the shipped one is ``studies/`` at the top
of the repository, package data in a wheel). Its ``__init__`` defines ``CASE``, a
:class:`Case` (title, introduction, study order); each study module in it provides
``run(out_dir: Path) -> StudyResult`` and writes its PNG figures and CSV/Markdown tables into
``out_dir``. The report embeds the figures (base64 PNG), shows every table beside the
reference's values, and gathers every discrepancy in one section. Studies run in separate
processes (IPOPT's default linear solver is not thread-safe); a study that fails is
reported and the others still run. The library never imports a case: it is found as data.
"""

from __future__ import annotations

import argparse
import base64
import csv
import html
import importlib
import io
import pkgutil
import platform
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from absorber_opt.io.files import atomic_dir, data_dir, write_text_atomic


@dataclass(frozen=True)
class Figure:
    """A PNG written by a study: file name in the output folder, caption, and the figure of the
    reference it reproduces (``source``, empty if none)."""

    file: str
    caption: str
    source: str = ""


@dataclass(frozen=True)
class Table:
    """A table: rows of values under named columns (units in the column names)."""

    name: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    source: str = ""

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        w.writerows(self.rows)
        return buf.getvalue()

    def to_markdown(self) -> str:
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
        """Write ``<name>.csv`` and ``<name>.md`` into ``out_dir``."""
        write_text_atomic(out_dir / f"{self.name}.csv", self.to_csv())
        write_text_atomic(out_dir / f"{self.name}.md", self.to_markdown())


@dataclass(frozen=True)
class Discrepancy:
    """Where the toolkit departs from the reference it reproduces, with the evidence."""

    title: str
    reference: str
    toolkit: str
    evidence: str


@dataclass
class StudyResult:
    """What one study wrote and found."""

    name: str
    title: str
    figures: list[Figure] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    discrepancies: list[Discrepancy] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    """Lay out, write and close a matplotlib figure (every study's PNGs look alike)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def study_main(run: Callable[[Path], StudyResult], argv: Sequence[str] | None = None) -> int:
    """Command-line entry for a study script: ``python studies/X.py --out DIR``."""
    parser = argparse.ArgumentParser(description=(run.__doc__ or "").strip().splitlines()[0])
    parser.add_argument("--out", required=True, type=Path, help="output folder (created)")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")  # files only, no window
    args.out.mkdir(parents=True, exist_ok=True)
    result = run(args.out)
    for t in result.tables:
        print(t.to_markdown())
    for d in result.discrepancies:
        print(f"DISCREPANCY {d.title}: reference {d.reference}; toolkit {d.toolkit}. {d.evidence}")
    print(f"wrote {len(result.figures)} figures and {len(result.tables)} tables to {args.out}")
    return 0


@dataclass(frozen=True)
class Case:
    """A case study: a package of study modules and how the report presents them.

    Parameters
    ----------
    title, intro
        Heading and first paragraph of the report.
    order
        Study module names in reading order; studies found but not listed run after them.
    departures_title, departures_intro
        Heading and paragraph of the section that gathers the discrepancies.
    """

    title: str
    intro: str
    order: tuple[str, ...] = ()
    departures_title: str = "Where the toolkit departs from the reference"
    departures_intro: str = ""


def case_packages(folder: Path | None = None) -> list[str]:
    """Names of the case packages in ``folder`` (default: the shipped studies folder).

    The folder is put on ``sys.path`` so that the packages import by name.
    """
    folder = Path(folder) if folder is not None else data_dir("studies")
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    return sorted(m.name for m in pkgutil.iter_modules([str(folder)]) if m.ispkg)


def load_case(name: str | None = None):
    """Import a case package (default: the only one shipped) and return the module."""
    names = case_packages()
    if name is None:
        if len(names) != 1:
            raise LookupError(f"several case packages ({', '.join(names)}); name one")
        name = names[0]
    return importlib.import_module(name)


@dataclass
class StudyRun:
    """The outcome of running one study."""

    name: str
    seconds: float
    result: StudyResult | None = None
    error: str | None = None
    traceback: str = ""
    figures_found: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.error is None


def available_studies(case: str | None = None) -> list[str]:
    """Names of the study modules of a case package, in its stated order."""
    pkg = load_case(case)
    found = {m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.ispkg}
    found = {n for n in found if not n.startswith("_")}
    order = pkg.CASE.order
    ordered = [n for n in order if n in found]
    return ordered + sorted(found - set(ordered))


def run_study(name: str, out_dir: Path, case: str | None = None) -> StudyRun:
    """Run one study into ``out_dir``; never raises (a failure is returned as data)."""
    import matplotlib

    matplotlib.use("Agg")  # studies write files; never open a window
    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        # a dotted name is a study module outside the package (tests, user studies)
        module = importlib.import_module(
            name if "." in name else f"{load_case(case).__name__}.{name}"
        )
        result = module.run(out_dir)
        missing = [f.file for f in result.figures if not (out_dir / f.file).is_file()]
        if missing:
            raise RuntimeError(f"study listed figures it did not write: {missing}")
        for table in result.tables:
            table.write(out_dir)
        return StudyRun(name, time.perf_counter() - t0, result=result)
    except Exception as exc:  # a study's failure must not stop the others
        return StudyRun(
            name,
            time.perf_counter() - t0,
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
        )


def _run_in_subprocess(name: str, out_dir: str, case: str | None) -> StudyRun:
    case_packages()  # a spawned worker needs the studies folder on its path too
    return run_study(name, Path(out_dir), case)


def reproduce(
    out_dir: Path,
    studies: Sequence[str] | None = None,
    jobs: int = 2,
    progress: Callable[[str], None] | None = None,
    case: str | None = None,
) -> list[StudyRun]:
    """Run the studies and write ``out_dir/report.html`` (all files appear only at the end).

    Parameters
    ----------
    out_dir : folder for the report, one sub-folder per study.
    studies : names to run (default: all, see :func:`available_studies`).
    jobs : worker processes (1 runs in this process).
    progress : called with a line of text as each study starts and ends.
    case : name of the case package (default: the only one shipped).
    """
    names = list(studies) if studies else available_studies(case)
    info = load_case(case).CASE
    say = progress or (lambda _line: None)
    runs: dict[str, StudyRun] = {}
    t0 = time.perf_counter()
    with atomic_dir(out_dir) as tmp:
        if jobs <= 1:
            for i, name in enumerate(names, 1):
                say(f"[{i}/{len(names)}] {name} ...")
                runs[name] = run = run_study(name, tmp / name, case)
                say(_status_line(run, i, len(names)))
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = {pool.submit(_run_in_subprocess, n, str(tmp / n), case): n for n in names}
                say(f"running {len(names)} studies in {jobs} processes: {', '.join(names)}")
                for done, fut in enumerate(as_completed(futures), 1):
                    name = futures[fut]
                    try:
                        runs[name] = fut.result()
                    except Exception as exc:  # the worker itself died
                        runs[name] = StudyRun(name, 0.0, error=f"worker failed: {exc}")
                    say(_status_line(runs[name], done, len(names)))
        ordered = [runs[n] for n in names]
        total = time.perf_counter() - t0
        write_text_atomic(tmp / "report.html", render_html(ordered, tmp, total, info))
        write_text_atomic(tmp / "discrepancies.md", render_discrepancies_md(ordered, info))
    return ordered


def _status_line(run: StudyRun, i: int, n: int) -> str:
    if run.ok:
        r = run.result
        assert r is not None
        return (
            f"[{i}/{n}] {run.name}: ok in {run.seconds:.1f} s "
            f"({len(r.figures)} figures, {len(r.tables)} tables, "
            f"{len(r.discrepancies)} discrepancies)"
        )
    return f"[{i}/{n}] {run.name}: FAILED in {run.seconds:.1f} s: {run.error}"


# --------------------------------------------------------------------------- HTML
_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#1b1b1b;line-height:1.45}
h1{border-bottom:3px solid #2b5d8a;padding-bottom:.2em}h2{color:#2b5d8a;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.92em}
th,td{border:1px solid #c8c8c8;padding:.25em .6em;text-align:right}
th{background:#eef3f8}td:first-child,th:first-child{text-align:left}
figure{margin:1em 0 2em;text-align:center}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.92em;color:#444;margin-top:.3em}
.fail{background:#fde8e8;border-left:4px solid #c0392b;padding:.5em 1em}
.disc{border-left:4px solid #e67e22;background:#fff7ee;padding:.4em 1em;margin:.6em 0}
.note{color:#555}nav a{margin-right:1em}pre{white-space:pre-wrap;font-size:.8em}
"""


def _cell(v: object) -> str:
    if isinstance(v, float):
        return html.escape(f"{v:.6g}")
    return "" if v is None else html.escape(str(v))


def _table_html(t) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in t.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>" for row in t.rows
    )
    ref = f" <span class='note'>({html.escape(t.source)})</span>" if t.source else ""
    return (
        f"<h4>{html.escape(t.title)}{ref}</h4><table><thead><tr>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table>"
    )


def _figure_html(f, folder: Path) -> str:
    data = base64.b64encode((folder / f.file).read_bytes()).decode("ascii")
    ref = f"Reproduces {html.escape(f.source)}. " if f.source else ""
    return (
        f"<figure><img alt='{html.escape(f.file)}' src='data:image/png;base64,{data}'>"
        f"<figcaption>{ref}{html.escape(f.caption)}</figcaption></figure>"
    )


def render_html(runs: Sequence[StudyRun], out_dir: Path, total_s: float, case: Case) -> str:
    """The report as one self-contained HTML page (figures embedded)."""
    from absorber_opt import __version__

    n_fig = sum(len(r.result.figures) for r in runs if r.ok and r.result)
    failed = [r for r in runs if not r.ok]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>absorber_opt: {html.escape(case.title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(case.title)}</h1>",
        f"<p>{html.escape(case.intro)}</p>",
        f"<p class='note'>absorber_opt {__version__}, Python {platform.python_version()}, "
        f"{len(runs)} studies, {n_fig} figures, {total_s:.0f} s; "
        f"{len(failed)} failed.</p>",
        "<nav>"
        + "".join(f"<a href='#{r.name}'>{html.escape(r.name)}</a>" for r in runs)
        + "<a href='#departures'>departures</a></nav>",
    ]
    for r in failed:
        parts.append(
            f"<div class='fail'><b>Study {html.escape(r.name)} failed:</b> "
            f"{html.escape(r.error or '')}<pre>{html.escape(r.traceback)}</pre></div>"
        )
    for r in runs:
        if not r.ok or r.result is None:
            continue
        res = r.result
        parts.append(f"<h2 id='{r.name}'>{html.escape(res.title)}</h2>")
        parts.append(f"<p class='note'>study <code>{r.name}</code>, {r.seconds:.1f} s</p>")
        for note in res.notes:
            parts.append(f"<p>{html.escape(note)}</p>")
        parts += [_table_html(t) for t in res.tables]
        parts += [_figure_html(f, out_dir / r.name) for f in res.figures]
    parts.append(f"<h2 id='departures'>{html.escape(case.departures_title)}</h2>")
    parts.append(f"<p>{html.escape(case.departures_intro)}</p>")
    for r in runs:
        if not r.ok or r.result is None:
            continue
        for d in r.result.discrepancies:
            parts.append(
                f"<div class='disc'><b>{html.escape(d.title)}</b> "
                f"<span class='note'>({html.escape(r.name)})</span><br>"
                f"Reference: {html.escape(d.reference)}<br>Toolkit: {html.escape(d.toolkit)}<br>"
                f"Evidence: {html.escape(d.evidence)}</div>"
            )
    parts.append("</body></html>")
    return "\n".join(parts)


def render_discrepancies_md(runs: Sequence[StudyRun], case: Case) -> str:
    lines = [f"# {case.departures_title}", ""]
    for r in runs:
        if r.ok and r.result:
            for d in r.result.discrepancies:
                lines += [
                    f"## {d.title} ({r.name})",
                    f"- reference: {d.reference}",
                    f"- toolkit: {d.toolkit}",
                    f"- evidence: {d.evidence}",
                    "",
                ]
        elif not r.ok:
            lines += [f"## study {r.name} FAILED", f"- {r.error}", ""]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(available_studies(), file=sys.stderr)
