"""Sweeps: many independent solves through one interface, resumable, on processes or Dask.

A sweep is a list of tasks (plain dicts of parameters, each with a unique ``"id"``) and a
module-level function ``fn(task) -> dict`` of results. :func:`run_sweep` runs the tasks

- in local worker processes (default: IPOPT's MUMPS is not thread-safe, so never threads),
- on Dask distributed, in an embedded ``LocalCluster`` or on an existing scheduler given by
  address (``tcp://host:8786``), for more than one machine,
- or serially in this process (``engine="serial"``, for debugging),

and appends each finished result to a journal (``journal.jsonl``, one JSON line per task,
flushed and synced as it arrives). A killed sweep restarted on the same folder skips what
its journal holds, so no finished result is lost; a line cut by the kill is ignored and its
task runs again. At the end the tidy table ``table.csv`` (one row per task, in task order,
parameter columns then result columns) is written atomically, and with
``table_format="parquet"`` also ``table.parquet`` (typed columns, for large sweeps read by
pandas, polars or Spark; the ``parquet`` extra, pyarrow). The table depends only on the
tasks and ``fn``, never on the engine or the order of completion.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from absorber_opt.errors import InputError
from absorber_opt.io.files import write_atomic, write_text_atomic

ENGINES = ("processes", "dask", "serial")
JOURNAL = "journal.jsonl"
TABLE = "table.csv"
PARQUET = "table.parquet"
TABLE_FORMATS = ("csv", "parquet")


def grid(**axes: Sequence[Any]) -> list[dict]:
    """Tasks for every combination of the named values, ids ``"0"``, ``"1"``, ... in order.

    Examples
    --------
    >>> [t["rpm"] for t in grid(rpm=[1100.0, 1200.0])]
    [1100.0, 1200.0]
    """
    names = list(axes)
    combos = itertools.product(*(list(axes[n]) for n in names))
    return [{"id": str(i), **dict(zip(names, c, strict=True))} for i, c in enumerate(combos)]


def read_journal(path: Path) -> dict[str, dict]:
    """Finished results by task id; a last line cut short by a kill is skipped."""
    done: dict[str, dict] = {}
    if not path.is_file():
        return done
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # the line being written when the sweep was killed
        done[rec["id"]] = rec["result"]
    return done


def _append(fh, task_id: str, result: dict) -> None:
    fh.write(json.dumps({"id": task_id, "result": result}, allow_nan=True) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def _check_tasks(tasks: Sequence[dict]) -> None:
    ids = [t.get("id") for t in tasks]
    if any(not isinstance(i, str) for i in ids):
        raise InputError("sweep: every task needs a string 'id'")
    if len(set(ids)) != len(ids):
        raise InputError("sweep: task ids must be unique")


def _completed(fn: Callable, todo: list[dict], engine: str, jobs: int, scheduler: str | None):
    """Yield ``(task, result)`` as tasks finish, on the chosen engine."""
    if engine == "serial" or not todo:
        for t in todo:
            yield t, fn(t)
    elif engine == "processes":
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(fn, t): t for t in todo}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
    else:
        yield from _dask_completed(fn, todo, jobs, scheduler)


def _dask_completed(fn: Callable, todo: list[dict], jobs: int, scheduler: str | None):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError(
            "--engine dask needs Dask distributed: pip install 'absorber_opt[dask]'"
        ) from None
    cluster = None
    if scheduler is None:
        # one thread per worker process: MUMPS is not thread-safe; no dashboard, no network
        cluster = LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
        )
    try:
        with Client(cluster if cluster is not None else scheduler) as client:
            futures = client.map(fn, todo, pure=False)
            by_key = {f.key: t for f, t in zip(futures, todo, strict=True)}
            for fut in as_completed(futures):
                yield by_key[fut.key], fut.result()
    finally:
        if cluster is not None:
            cluster.close()


def run_sweep(
    fn: Callable[[dict], dict],
    tasks: Sequence[dict],
    out_dir: str | os.PathLike,
    *,
    engine: str = "processes",
    jobs: int = 2,
    scheduler: str | None = None,
    progress: bool | None = None,
    table_format: str = "csv",
) -> list[dict]:
    """Run ``fn`` on every task not yet in ``out_dir``'s journal; write the tidy table.

    Parameters
    ----------
    fn : module-level function (picklable) from a task dict to a flat result dict.
    tasks : task dicts with unique string ``"id"`` keys.
    out_dir : folder for ``journal.jsonl`` and ``table.csv`` (created).
    engine : ``"processes"`` (default), ``"dask"`` or ``"serial"``.
    jobs : worker processes (local processes or the embedded Dask cluster's workers).
    scheduler : address of an existing Dask scheduler (implies ``engine="dask"``).
    progress : show a progress bar (default: when stderr is a terminal).
    table_format : ``"csv"`` (default) or ``"parquet"``: ``table.parquet`` beside the CSV.

    Returns
    -------
    The rows of the table: ``{**task, **result}`` in task order.
    """
    if scheduler is not None:
        engine = "dask"
    if engine not in ENGINES:
        raise InputError(f"sweep: engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if jobs < 1:
        raise InputError(f"sweep: jobs must be >= 1, got {jobs}")
    if table_format not in TABLE_FORMATS:
        raise InputError(f"sweep: table format must be csv or parquet, got {table_format!r}")
    if table_format == "parquet":
        _pyarrow()  # refuse before any solve when the extra is missing
    _check_tasks(tasks)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / JOURNAL
    done = read_journal(journal)
    todo = [t for t in tasks if t["id"] not in done]
    bar = _bar(len(tasks), len(tasks) - len(todo), progress)
    with journal.open("a") as fh:
        for task, result in _completed(fn, todo, engine, jobs, scheduler):
            result = {k: _plain(v) for k, v in result.items()}  # numpy scalars: JSON-able
            _append(fh, task["id"], result)
            done[task["id"]] = result
            bar(1)
    bar(None)
    rows = [{**t, **done[t["id"]]} for t in tasks]
    write_text_atomic(out / TABLE, table_csv(rows))
    if table_format == "parquet":
        write_parquet(out / PARQUET, rows)
    return rows


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise InputError(
            'Parquet tables need pyarrow: python3 -m pip install "absorber_opt[parquet]"'
        ) from None
    return pyarrow


def write_parquet(path: str | os.PathLike, rows: Sequence[dict]) -> Path:
    """Write rows as a Parquet file (columns as :func:`table_csv`), completely or not at all.

    Column types come from the values (float, int, bool, str); a column whose values mix
    types is written as text, as in the CSV; missing values are nulls.
    """
    pa = _pyarrow()
    data = {}
    for c in _columns(rows):
        vals = [_plain(r.get(c)) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds == {int, float}:
            vals = [None if v is None else float(v) for v in vals]
        elif len(kinds) > 1:
            vals = [None if v is None else _cell(v) for v in vals]
        data[c] = vals
    table = pa.table(data)
    return write_atomic(path, lambda fh: pa.parquet.write_table(table, fh))


def _bar(total: int, initial: int, enabled: bool | None) -> Callable[[int | None], None]:
    """A progress callback: ``bar(n)`` advances, ``bar(None)`` closes; silent off a TTY."""
    import sys

    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return lambda _n: None
    from tqdm import tqdm

    t = tqdm(total=total, initial=initial, unit="task", file=sys.stderr)
    return lambda n: t.close() if n is None else t.update(n)


def table_csv(rows: Iterable[dict]) -> str:
    """CSV text of rows with the union of their keys as columns (first-seen order)."""
    rows = list(rows)
    columns = _columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    return buf.getvalue()


def _columns(rows: Sequence[dict]) -> list[str]:
    """The union of the rows' keys, in first-seen order: the tables' columns."""
    columns: dict[str, None] = {}
    for r in rows:
        columns.update(dict.fromkeys(r))
    return list(columns)


def _plain(v: Any) -> Any:
    """A numpy scalar as the Python number it holds (``np.float64`` is a ``float`` whose
    repr under numpy 2 is ``np.float64(...)``, and a column mixing it with ``float`` would
    otherwise be typed as text); anything else as is."""
    if type(v).__module__ == "numpy" and hasattr(v, "item"):
        return v.item()
    return v


def _cell(v: Any) -> str:
    v = _plain(v)
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else str(v))
    return str(v)
