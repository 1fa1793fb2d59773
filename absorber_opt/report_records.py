"""One study's run and its record ``study.json``, the result kept as data in its folder.

Part of `absorber_opt.report` (which re-exports its public names): the record lets the
report be rendered again from the study folders present without running them again.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from absorber_opt.io.files import write_text_atomic
from absorber_opt.report_results import Discrepancy, Figure, StudyResult, Table


@dataclass
class StudyRun:
    """The outcome of running one study.

    Attributes
    ----------
    name : str
        The study's name (its module name).
    seconds : float
        Wall-clock time the study took [s].
    result : StudyResult or None
        What it wrote and found; None if it failed.
    error : str or None
        ``"<exception type>: <message>"`` if it failed; None if it succeeded.
    traceback : str
        The failure's traceback text; empty if it succeeded.
    figures_found : list of str
        Names of figure files found for the study; nothing fills it at present (empty).
    folder : pathlib.Path or None
        Where its files are when not ``out_dir / name`` (a run read back from an earlier
        record); None for the default.
    finished : str
        UTC time the study ended (``"2024-05-01 12:30 UTC"``), as recorded in its folder;
        empty until recorded.
    """

    name: str
    seconds: float
    result: StudyResult | None = None
    error: str | None = None
    traceback: str = ""
    figures_found: list[str] = field(default_factory=list)
    folder: Path | None = None
    finished: str = ""

    @property
    def ok(self) -> bool:
        return self.error is None


RECORD = "study.json"  # what a study found, kept in its folder so the report can be re-rendered


def _plain(v: object) -> object:
    """A table cell as a JSON value (numpy scalars to Python numbers)."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    item = getattr(v, "item", None)
    return item() if callable(item) else str(v)


def write_record(run: StudyRun, folder: Path) -> None:
    """Write ``folder/study.json``: the study's result (or failure) as data.

    The file is written atomically (whole or not at all); ``folder`` is created if needed.

    Parameters
    ----------
    run : StudyRun
        The run to record; its ``finished`` is set here to the current UTC time.
    folder : pathlib.Path
        The study's output folder.
    """
    r = run.result
    run.finished = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    data = {
        "name": run.name,
        "seconds": run.seconds,
        "finished": run.finished,
        "error": run.error,
        "traceback": run.traceback,
        "result": None
        if r is None
        else {
            "name": r.name,
            "title": r.title,
            "figures": [dataclasses.asdict(f) for f in r.figures],
            "tables": [
                {**dataclasses.asdict(t), "rows": [[_plain(v) for v in row] for row in t.rows]}
                for t in r.tables
            ],
            "discrepancies": [dataclasses.asdict(d) for d in r.discrepancies],
            "notes": list(r.notes),
            "summary": list(r.summary),
        },
    }
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / RECORD, json.dumps(data, indent=1))


def read_record(folder: Path) -> StudyRun | None:
    """The run recorded in ``folder/study.json`` (None if absent or unreadable).

    Parameters
    ----------
    folder : pathlib.Path
        A study's output folder, as written by [`write_record`][].

    Returns
    -------
    StudyRun or None
        The recorded run, with ``folder`` set to this folder; None if the record is
        missing or not a valid record.
    """
    try:
        data = json.loads((folder / RECORD).read_text())
        r = data["result"]
        result = None
        if r is not None:
            result = StudyResult(
                r["name"],
                r["title"],
                [Figure(**f) for f in r["figures"]],
                [
                    Table(
                        **{
                            **t,
                            "columns": tuple(t["columns"]),
                            "rows": tuple(map(tuple, t["rows"])),
                        }
                    )
                    for t in r["tables"]
                ],
                [Discrepancy(**d) for d in r["discrepancies"]],
                list(r["notes"]),
                list(r.get("summary", [])),
            )
        return StudyRun(
            data["name"],
            float(data["seconds"]),
            result=result,
            error=data["error"],
            traceback=data.get("traceback", ""),
            folder=folder,
            finished=data.get("finished", ""),
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None
