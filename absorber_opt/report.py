"""Case studies and their report: run every study of a case, write one self-contained HTML page.

A *case* is a Python package in a studies folder (the shipped one is ``studies/`` at the top
of the repository, package data in a wheel). Its ``__init__`` defines ``CASE``, a
`Case` (title, introduction, study order); each study module in it provides
``run(out_dir: Path) -> StudyResult`` and writes its PNG figures and CSV/Markdown tables into
``out_dir``. The report embeds the figures (base64 PNG), shows every table beside the
reference's values, and gathers every discrepancy in one section. Studies run in separate
processes (IPOPT's default linear solver is not thread-safe); a study that fails is
reported and the others still run. The library never imports a case: it is found as data.

Each study's folder also holds ``study.json``, its result as data. Running some of the
studies into a folder that holds earlier ones replaces those studies' folders whole and
renders the report again from every study folder present, so the report always shows
what the folder holds; folders recording a study the case no longer has are removed.

This module finds the case and runs its studies (in worker processes); the parts it
re-exports are `absorber_opt.report_results` (what a case declares and a study returns),
`absorber_opt.report_records` (a run and its ``study.json``) and
`absorber_opt.report_html` (the page and the discrepancies as Markdown).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import pkgutil
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from absorber_opt.io.files import atomic_dir, data_dir, foreign_entries, write_text_atomic

# the report's parts, re-exported: studies and tests import them from here
from absorber_opt.report_html import format_column as format_column
from absorber_opt.report_html import plural as plural
from absorber_opt.report_html import png_description as png_description
from absorber_opt.report_html import pretty_html as pretty_html
from absorber_opt.report_html import readable_header as readable_header
from absorber_opt.report_html import render_discrepancies_md as render_discrepancies_md
from absorber_opt.report_html import render_html as render_html
from absorber_opt.report_records import RECORD as RECORD
from absorber_opt.report_records import StudyRun as StudyRun
from absorber_opt.report_records import read_record as read_record
from absorber_opt.report_records import write_record as write_record
from absorber_opt.report_results import Case as Case
from absorber_opt.report_results import Discrepancy as Discrepancy
from absorber_opt.report_results import Figure as Figure
from absorber_opt.report_results import StudyResult as StudyResult
from absorber_opt.report_results import Table as Table
from absorber_opt.report_results import describe_figure as describe_figure
from absorber_opt.report_results import plain_text as plain_text
from absorber_opt.report_results import save_figure as save_figure
from absorber_opt.workers import init_worker


def study_main(run: Callable[[Path], StudyResult], argv: Sequence[str] | None = None) -> int:
    """Command-line entry for a study script: ``python studies/X.py --out DIR``.

    Runs the study into the folder (created), prints its tables as Markdown and its
    discrepancies, and says what it wrote.

    Parameters
    ----------
    run : callable
        The study's ``run(out_dir) -> StudyResult``; the first line of its docstring is the
        command's description.
    argv : sequence of str, optional
        The command-line arguments; None (the default) reads ``sys.argv``.

    Returns
    -------
    int
        The exit status, 0.
    """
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
    print(
        f"wrote {plural(len(result.figures), 'figure')} and "
        f"{plural(len(result.tables), 'table')} to {args.out}"
    )
    return 0


def case_packages(folder: Path | None = None) -> list[str]:
    """Names of the case packages in ``folder`` (default: the shipped studies folder).

    The folder is put on ``sys.path`` so that the packages import by name.

    Parameters
    ----------
    folder : pathlib.Path, optional
        A studies folder; None (the default) for the one shipped with the package.

    Returns
    -------
    list of str
        The names of its packages, sorted.
    """
    folder = Path(folder) if folder is not None else data_dir("studies")
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    return sorted(m.name for m in pkgutil.iter_modules([str(folder)]) if m.ispkg)


def load_case(name: str | None = None):
    """Import a case package (default: the only one shipped) and return the module.

    Parameters
    ----------
    name : str, optional
        The case package's name; None (the default) for the only one in the studies
        folder (LookupError if there are several).

    Returns
    -------
    module
        The imported package, whose ``CASE`` is its [`Case`][absorber_opt.report_results.Case].
    """
    names = case_packages()
    if name is None:
        if len(names) != 1:
            raise LookupError(f"several case packages ({', '.join(names)}); name one")
        name = names[0]
    return importlib.import_module(name)


def available_studies(case: str | None = None) -> list[str]:
    """Names of the study modules of a case package, in its stated order.

    Parameters
    ----------
    case : str, optional
        Name of the case package; None (the default) for the only one shipped.

    Returns
    -------
    list of str
        The modules of ``CASE.order`` that exist, in that order, or every module not
        starting with ``_``, sorted, if the case states no order.
    """
    pkg = load_case(case)
    found = {m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.ispkg}
    found = {n for n in found if not n.startswith("_")}
    order = pkg.CASE.order
    return [n for n in order if n in found] if order else sorted(found)


def run_study(name: str, out_dir: Path, case: str | None = None) -> StudyRun:
    """Run one study into ``out_dir``; never raises (a failure is returned as data).

    The study's tables and its record ``study.json`` are written into ``out_dir`` too.

    Parameters
    ----------
    name : str
        A study module of the case, or a dotted module name outside it.
    out_dir : pathlib.Path
        The study's output folder (created).
    case : str, optional
        Name of the case package; None (the default) for the only one shipped.

    Returns
    -------
    StudyRun
        Its result and wall time (s), or its error and traceback.
    """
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
        run = StudyRun(name, time.perf_counter() - t0, result=result)
    except Exception as exc:  # a study's failure must not stop the others
        run = StudyRun(
            name,
            time.perf_counter() - t0,
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
        )
    write_record(run, out_dir)
    return run


def _run_in_subprocess(name: str, out_dir: str, case: str | None) -> StudyRun:
    case_packages()  # a spawned worker needs the studies folder on its path too
    return run_study(name, Path(out_dir), case)


# --------------------------------------------------------------------------- worker processes
#: after Ctrl-C, the process ends with 130 this long after the interruption at the latest (s)
CTRL_C_EXIT_S = 5.0


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued studies and kill the running ones at once (Ctrl-C, errors)."""
    # no public way to end running workers before Python 3.14 (terminate_workers); take
    # them before shutdown, which forgets them
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(OSError, ValueError):
            p.kill()
    deadline = time.monotonic() + 3.0  # killed: they are gone within milliseconds
    for p in procs:
        p.join(timeout=max(deadline - time.monotonic(), 0.0))


def _exit_after(seconds: float, code: int) -> None:
    """End this process with ``code`` if it still runs ``seconds`` from now (a daemon timer).

    Why: once, in CI, ``reproduce`` was still running 10 s after Ctrl-C (not reproduced in
    38 runs here); after the workers are killed and the output folder is cleaned up, the
    interpreter's exit still joins the pool's manager thread, without a timeout. The normal
    exit comes first whenever it can; this bounds the wait.
    """
    import threading

    def end() -> None:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)

    timer = threading.Timer(seconds, end)
    timer.daemon = True
    timer.start()


def _run_parallel(
    names: Sequence[str],
    tmp: Path,
    jobs: int,
    case: str | None,
    say: Callable[[str], None],
) -> dict[str, StudyRun]:
    """Run the studies in ``jobs`` worker processes; on any interruption kill them all."""
    runs: dict[str, StudyRun] = {}
    pool = ProcessPoolExecutor(
        max_workers=jobs, initializer=init_worker, initargs=(os.getpid(), True)
    )
    try:
        futures = {pool.submit(_run_in_subprocess, n, str(tmp / n), case): n for n in names}
        say(f"running {len(names)} studies in {jobs} processes: {', '.join(names)}")
        for done, fut in enumerate(as_completed(futures), 1):
            name = futures[fut]
            try:
                runs[name] = fut.result()
            except Exception as exc:  # the worker itself died
                runs[name] = StudyRun(name, 0.0, error=f"worker failed: {exc}")
            say(_status_line(runs[name], done, len(names)))
    except BaseException as exc:  # Ctrl-C (KeyboardInterrupt), SystemExit: stop now
        if isinstance(exc, KeyboardInterrupt):
            _exit_after(CTRL_C_EXIT_S, 130)  # the CLI's exit status for Ctrl-C
        _stop_pool(pool)
        raise
    pool.shutdown()
    return runs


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
    out_dir
        folder for the report, one sub-folder per study.
    studies
        names to run (default: all, see `available_studies`).
    jobs
        worker processes (1 runs in this process).
    progress
        called with a line of text as each study starts and ends.
    case
        name of the case package (default: the only one shipped).

    Returns
    -------
    list of StudyRun
        The runs of the studies run, in the order of ``studies`` (the case's by default).
    """
    names = list(studies) if studies else available_studies(case)
    info = load_case(case).CASE
    say = progress or (lambda _line: None)
    runs: dict[str, StudyRun] = {}
    t0 = time.perf_counter()
    created = not Path(out_dir).exists()
    try:
        # earlier studies' folders and the user's files stay
        with atomic_dir(out_dir, keep_others=True, replaces=output_names(names)) as tmp:
            if jobs <= 1:
                for i, name in enumerate(names, 1):
                    say(f"[{i}/{len(names)}] {name} ...")
                    runs[name] = run = run_study(name, tmp / name, case)
                    say(_status_line(run, i, len(names)))
            else:
                runs = _run_parallel(names, tmp, jobs, case, say)
            ordered = [runs[n] for n in names]
            total = time.perf_counter() - t0
            shown = report_runs(ordered, out_dir, case)
            page = render_html(shown, tmp, total, info, ran=names)
            write_text_atomic(tmp / "report.html", page)
            write_text_atomic(tmp / "discrepancies.md", render_discrepancies_md(shown, info))
            trash = retire_study_folders(out_dir, names, case)
    except BaseException:
        if created:  # interrupted: leave no empty output folder behind (rmdir only if empty)
            with contextlib.suppress(OSError):
                os.rmdir(out_dir)
        raise
    shutil.rmtree(trash, ignore_errors=True)
    return ordered


def output_names(studies: Sequence[str]) -> list[str]:
    """The entries `reproduce` writes into its folder, replacing earlier ones.

    Parameters
    ----------
    studies : sequence of str
        The names of the studies run.

    Returns
    -------
    list of str
        ``report.html``, ``discrepancies.md`` and one folder name per study.
    """
    return ["report.html", "discrepancies.md", *studies]


def report_runs(runs: Sequence[StudyRun], out_dir: Path, case: str | None = None) -> list[StudyRun]:
    """The studies a report shows: those just run, plus every other study of the case whose
    folder in ``out_dir`` holds a record of an earlier run (``reproduce --only`` updates
    one study and keeps the rest of the report).

    Parameters
    ----------
    runs : sequence of StudyRun
        The studies just run.
    out_dir : pathlib.Path
        The report's folder, with the study folders of earlier runs.
    case : str, optional
        Name of the case package; None (the default) for the only one shipped.

    Returns
    -------
    list of StudyRun
        The runs to show, in the case's order (studies outside it last).
    """
    new = {r.name: r for r in runs}
    known = [n for n in available_studies(case) if n not in new]
    earlier = {n: read_record(out_dir / n) for n in known if (out_dir / n / RECORD).is_file()}
    order = available_studies(case)
    names = [n for n in order if n in new or earlier.get(n)] + [n for n in new if n not in order]
    return [new[n] if n in new else earlier[n] for n in names]


def retire_study_folders(out_dir: Path, names: Sequence[str], case: str | None = None) -> Path:
    """Move aside the folders about to be replaced: those of the studies just run (so no
    file of an earlier run survives in them) and those holding a record of a study the case
    no longer has. Returns the folder they were moved to, to delete once the new files are
    in place. Folders without a record, or not absorber_opt's (see
    [`foreign_entries`][]), are not the report's and are left alone.

    Parameters
    ----------
    out_dir : pathlib.Path
        The report's folder.
    names : sequence of str
        The studies just run.
    case : str, optional
        Name of the case package; None (the default) for the only one shipped.

    Returns
    -------
    pathlib.Path
        A new hidden folder ``.replaced-*`` in ``out_dir`` holding the moved folders.
    """
    known = set(available_studies(case)) | set(names)
    trash = Path(tempfile.mkdtemp(dir=out_dir, prefix=".replaced-"))
    for p in sorted(out_dir.iterdir()):
        if not p.is_dir() or p.name.startswith(".") or foreign_entries(out_dir, [p.name]):
            continue
        if p.name in names or ((p / RECORD).is_file() and p.name not in known):
            os.replace(p, trash / p.name)
    return trash


def _status_line(run: StudyRun, i: int, n: int) -> str:
    if run.ok:
        r = run.result
        assert r is not None
        return (
            f"[{i}/{n}] {run.name}: ok in {run.seconds:.1f} s "
            f"({plural(len(r.figures), 'figure')}, {plural(len(r.tables), 'table')}, "
            f"{plural(len(r.discrepancies), 'discrepancy')})"
        )
    return f"[{i}/{n}] {run.name}: FAILED in {run.seconds:.1f} s: {run.error}"


if __name__ == "__main__":  # pragma: no cover
    print(available_studies(), file=sys.stderr)
