"""Sweeps: many independent solves through one interface, resumable, on processes or Dask.

A sweep is a list of tasks (plain dicts of parameters, each with a unique ``"id"``) and a
module-level function ``fn(task) -> dict`` of results. [`run_sweep`][] runs the tasks

- in local worker processes (default: IPOPT's MUMPS is not thread-safe, so never threads),
- on Dask distributed, in an embedded ``LocalCluster`` or on an existing scheduler given by
  address (``tcp://host:8786``), for more than one machine,
- or serially in this process (``engine="serial"``, for debugging),

and appends each finished result to a journal (``journal.jsonl``, one JSON line per task,
synced as it finishes). A killed sweep restarted on the same folder skips what its journal
holds, so no finished result is lost; a line cut by the kill is dropped and its task runs
again.

A *block sweep* (``block=``, the design sweep's fast path) solves the tasks in fixed blocks
of task order, each task also started from the result of the task before it in its block;
a task's result depends only on it and that result (``before``), so the table is the same
on every engine and after any resume. How each finished task reaches the journal at once:

- serial: this process journals each as the block function yields it;
- processes: a worker takes a whole run of a block (its compiled solver and study memo
  serve all its tasks) and appends each line itself as the task finishes: it opens the
  journal on its own (``O_APPEND``, never through a link) and holds an exclusive
  ``flock`` on it for each write and sync, so lines from several processes never
  interleave; a line a killed writer cut is cut off by the next writer under the lock.
  The folder's lock is another file (``.DIR.lock``), held by this process throughout;
- Dask (workers may be on machines without the folder): each task is its own Dask task,
  submitted when the task before it in its run has finished, with that result as its
  ``before``; results stream back per task and this process journals them. A worker keeps
  its compiled solvers between tasks; only the study memo is per task.

At the end the tidy table ``table.csv`` (one row per task, in task order,
parameter columns then result columns) is written atomically, and with
``table_format="parquet"`` also ``table.parquet`` (typed columns, for large sweeps read by
pandas, polars or Spark; the ``parquet`` extra, pyarrow). The table depends only on the
tasks and ``fn``, never on the engine or the order of completion.

The folder is one sweep's: ``sweep.json`` (written first) records what the sweep is (its
*identity*: the function, and for a design sweep the study file's SHA-256, the method and
the axes), and a run whose identity differs is refused, as is a folder holding files of
anything else. The folder is locked for the whole run, so a second sweep into it is
refused at once. Each journal line is keyed by its task's content and the identity, and
carries a checksum of itself; a line whose key, checksum or shape is wrong is ignored (one
warning line) and its task runs again, so a stale or edited result never reaches the table.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from absorber_opt.errors import InputError
from absorber_opt.io.files import output_lock, write_atomic, write_text_atomic

ENGINES = ("processes", "dask", "serial")
#: most tasks of one sweep: each is a solve; a grid of 10^10 ended in a MemoryError
MAX_TASKS = 100_000
#: seconds to wait for a Dask scheduler given by address to answer
SCHEDULER_TIMEOUT_S = 30.0
JOURNAL = "journal.jsonl"
TABLE = "table.csv"
PARQUET = "table.parquet"
MANIFEST = "sweep.json"
#: Version of the folder's layout (sweep.json, keyed journal lines); 1 was id-keyed lines.
FORMAT = 2
WHAT = "sweep --out"
_OURS = (MANIFEST, JOURNAL, TABLE, PARQUET)
_LINE_FIELDS = {"key", "task", "result", "sha256"}
_SCALARS = (str, int, float, bool, type(None))
TABLE_FORMATS = ("csv", "parquet")


def grid(**axes: Sequence[Any]) -> list[dict]:
    """Tasks for every combination of the named values, ids ``"0"``, ``"1"``, ... in order.

    The last axis varies fastest (``itertools.product``); more than ``MAX_TASKS``
    combinations is an [`InputError`][absorber_opt.errors.InputError].

    Parameters
    ----------
    **axes : sequence
        Parameter name -> its values, in the units the sweep's function takes.

    Returns
    -------
    list of dict
        One task per combination: ``{"id": str, name: value, ...}``.

    Examples
    --------
    >>> [t["rpm"] for t in grid(rpm=[1100.0, 1200.0])]
    [1100.0, 1200.0]
    """
    names = list(axes)
    check_task_count(math.prod(len(axes[n]) for n in names), "sweep grid")  # before building
    combos = itertools.product(*(list(axes[n]) for n in names))
    return [{"id": str(i), **dict(zip(names, c, strict=True))} for i, c in enumerate(combos)]


def _canon(obj: Any) -> bytes:
    """Canonical JSON bytes (sorted keys, no spaces): equal content gives equal bytes."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True).encode()


def _sha(obj: Any) -> str:
    return hashlib.sha256(_canon(obj)).hexdigest()


def _content(task: dict) -> dict:
    """A task's parameters without its id, numpy scalars as Python numbers."""
    return {k: _plain(v) for k, v in task.items() if k != "id"}


def task_key(task: dict, identity: dict) -> str:
    """The journal key of ``task`` in the sweep ``identity``: the SHA-256 of both, the id
    aside, so a result is found again only for the same parameters of the same sweep.

    Parameters
    ----------
    task : dict
        The task's parameters (its ``"id"`` is left out of the key).
    identity : dict
        The sweep's identity (JSON-able): the function, and for a design sweep the study
        file's SHA-256, the method and the axes.

    Returns
    -------
    str
        Hex SHA-256 of the canonical JSON of the task's content and the identity.
    """
    return _sha({"task": _content(task), "identity": identity})


def default_identity(fn: Callable) -> dict:
    """The identity of a sweep that names none: the function's qualified name.

    Parameters
    ----------
    fn : callable
        The sweep's function ``fn(task) -> dict``.

    Returns
    -------
    dict
        ``{"fn": "<module>.<qualname>"}``.
    """
    return {"fn": f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"}


def _line(key: str, task: dict, result: dict) -> str:
    """A journal line: the key, the task's content, the result and a checksum of all three."""
    body = {"key": key, "task": _content(task), "result": result}
    return json.dumps({**body, "sha256": _sha(body)}, allow_nan=True) + "\n"


def _line_problem(rec: Any, identity: dict, check: Callable | None) -> str | None:
    """Why a parsed journal line cannot be used (None: it can)."""
    if not isinstance(rec, dict) or set(rec) != _LINE_FIELDS:
        return f"not a result line of format {FORMAT}"
    task, result = rec["task"], rec["result"]
    if not isinstance(task, dict) or not isinstance(result, dict):
        return "its task or result is not an object"
    if any(not isinstance(v, _SCALARS) for v in result.values()):
        return "a result value is not a number, text, true/false or null"
    if rec["sha256"] != _sha({k: rec[k] for k in ("key", "task", "result")}):
        return "its checksum does not match its content (edited or corrupt)"
    if rec["key"] != task_key(task, identity):
        return "its key does not match its task in this sweep"
    return check(result) if check is not None else None


def scan_journal(
    path: Path, identity: dict, check: Callable[[dict], str | None] | None = None
) -> tuple[dict[str, dict], list[str]]:
    """Usable results by task key, and why each other line is not (``"line 3: ..."``).

    A last line without its newline (cut by a kill) is skipped silently: its task runs
    again. ``check(result)`` may add a reason of its own (the shape of a design row).

    Parameters
    ----------
    path : pathlib.Path
        The journal, ``journal.jsonl`` (absent: no results).
    identity : dict
        The sweep's identity (JSON-able): the function, and for a design sweep the study
        file's SHA-256, the method and the axes.
    check : callable, optional
        ``check(result) -> str or None``: why a result cannot be used, or None; None (the
        default) accepts every well-formed line.

    Returns
    -------
    done : dict of str to dict
        Task key -> its result, for the usable lines (a later line wins).
    bad : list of str
        Why each other line is not usable, ``"line <n>: <reason>"``.
    """
    done: dict[str, dict] = {}
    bad: list[str] = []
    if not path.is_file():
        return done, bad
    lines = path.read_text(encoding="utf-8", errors="replace").split("\n")
    lines.pop()  # "" after the last newline, or the line being written when killed
    for i, line in enumerate(lines, 1):
        try:
            rec = json.loads(line)
        except (ValueError, RecursionError):
            bad.append(f"line {i}: not JSON")
            continue
        why = _line_problem(rec, identity, check)
        if why is None:
            done[rec["key"]] = rec["result"]
        else:
            bad.append(f"line {i}: {why}")
    return done, bad


def read_journal(
    path: str | os.PathLike, identity: dict | None = None, check: Callable | None = None
) -> dict[str, dict]:
    """Usable results by task key ([`scan_journal`][]); ``identity`` defaults to the one
    in the folder's ``sweep.json`` (none there: no results).

    Parameters
    ----------
    path : str or os.PathLike
        The journal, ``journal.jsonl``, in a sweep's folder.
    identity : dict, optional
        The sweep's identity; None (the default) reads it from ``sweep.json`` beside the
        journal.
    check : callable, optional
        ``check(result) -> str or None``, as for [`scan_journal`][].

    Returns
    -------
    dict of str to dict
        Task key -> its result (empty if no identity can be read).
    """
    path = Path(path)
    if identity is None:
        try:
            identity = json.loads((path.parent / MANIFEST).read_text(encoding="utf-8"))
            identity = identity["identity"]
        except (OSError, ValueError, KeyError, TypeError):
            return {}
    return scan_journal(path, identity, check)[0]


def _refuse(out: str | os.PathLike, msg: str) -> InputError:
    return InputError(f"{WHAT}: {os.fspath(out)}: {msg}")


def _is_temp(name: str) -> bool:
    """A temporary file of [`write_atomic`][] for one of our files, left by a kill."""
    return name.endswith(".tmp") and name.startswith(tuple(f".{n}." for n in _OURS))


def _check_own_files(out: Path, shown: str | os.PathLike) -> None:
    """Refuse a folder where one of our files is a link (never written through) or no file."""
    for name in _OURS:
        p = out / name
        if p.is_symlink() or (p.exists() and not p.is_file()):
            raise _refuse(
                shown, f"{name} is a symbolic link or not a regular file; refusing to write it"
            )


def _manifest(identity: dict) -> dict:
    return {"format": FORMAT, "written_by": "absorber_opt sweep", "identity": identity}


def _prepare(out: Path, shown: str | os.PathLike, identity: dict) -> None:
    """Make ``out`` this sweep's folder, or refuse it in one line (before any solve).

    New or empty: ``sweep.json`` is written. Holding ``sweep.json``: it must name this
    very sweep. Anything else (a user's files, a journal of format 1) is refused.
    """
    out.mkdir(exist_ok=True)
    _check_own_files(out, shown)
    manifest = out / MANIFEST
    want = _manifest(identity)
    if not manifest.exists():
        others = sorted(n for n in os.listdir(out) if not _is_temp(n))
        if JOURNAL in others:
            raise _refuse(
                shown,
                f"holds {JOURNAL} of an earlier absorber_opt (keyed by task number, no "
                f"{MANIFEST}); its results cannot be matched safely: name a new folder",
            )
        if others:
            raise _refuse(
                shown,
                f"holds {others[0]!r} and no {MANIFEST}, so it is not a sweep folder of "
                "absorber_opt; name a new or empty folder",
            )
        write_text_atomic(manifest, json.dumps(want, indent=1, allow_nan=True) + "\n")
        return
    try:
        stored = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise _refuse(shown, f"{MANIFEST} is not readable JSON; name a new folder") from None
    if _canon(stored) != _canon(want):
        raise _refuse(
            shown, f"holds another sweep ({_difference(stored, want)}); name a new folder"
        )


def _difference(stored: Any, want: dict) -> str:
    """What differs between a folder's ``sweep.json`` and this run, in a few words."""
    if not isinstance(stored, dict) or stored.get("format") != FORMAT:
        got = stored.get("format") if isinstance(stored, dict) else None
        return f"{MANIFEST} format {got!r}, this version {FORMAT}"
    have, now = stored.get("identity"), want["identity"]
    if not isinstance(have, dict):
        return f"{MANIFEST} has no identity"
    differ = [k for k in now | have if _canon(have.get(k)) != _canon(now.get(k))]
    if not differ:
        return f"{MANIFEST} differs"
    k = differ[0]
    first = f"{k} is {_short(have.get(k))} there, {_short(now.get(k))} in this run"
    return f"{', '.join(differ)} differ: {first}" if len(differ) > 1 else first


def _short(v: Any) -> str:
    text = json.dumps(v, allow_nan=True)
    return text if len(text) <= 60 else text[:57] + "..."


def _open_journal(path: Path):
    """The journal for appending, never through a link; a last line cut by a kill is cut
    off, so that the next line starts on a line of its own."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o666)
    data = path.read_bytes()
    keep = data.rfind(b"\n") + 1
    if keep < len(data):
        os.ftruncate(fd, keep)
    return os.fdopen(fd, "a", encoding="utf-8")


def _append(fh, line: str, sync: bool = True) -> None:
    """Append one line to the journal open as ``fh``, under its lock (see [`append_line`][]);
    ``sync`` False leaves the fsync to a later line (the line is in the file already: a
    killed process loses none of it, only a crash of the machine could)."""
    fh.flush()
    _locked_write(fh.fileno(), line.encode("utf-8"), sync)


def append_line(path: str | os.PathLike, line: str) -> None:
    """Append one journal line from a worker process: opened here (never through a link),
    so that its lock is its own and excludes the parent's and the other workers' writes.

    Parameters
    ----------
    path : str or os.PathLike
        The journal, which must exist (and not be a symbolic link).
    line : str
        One journal line, ending in a newline.
    """
    fd = os.open(path, os.O_RDWR | os.O_APPEND | os.O_NOFOLLOW)
    try:
        _locked_write(fd, line.encode("utf-8"))
    finally:
        os.close(fd)


def _locked_write(fd: int, data: bytes, sync: bool = True) -> None:
    """Write ``data`` at the end of the file ``fd`` (opened O_APPEND) under an exclusive
    ``flock``, then sync (unless ``sync`` is False). A last line a killed writer cut (it
    died holding the lock, so the lock is ours now) is cut off first: the new line never
    joins a fragment."""
    import fcntl

    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        size = os.fstat(fd).st_size
        if size and os.pread(fd, 1, size - 1) != b"\n":
            tail = os.pread(fd, min(size, 1 << 20), max(0, size - (1 << 20)))
            cut = tail.rfind(b"\n")
            os.ftruncate(fd, size - len(tail) + cut + 1 if cut >= 0 else 0)
        while data:
            data = data[os.write(fd, data) :]
        if sync:
            os.fsync(fd)
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)


def _check_tasks(tasks: Sequence[dict]) -> None:
    ids = [t.get("id") for t in tasks]
    if any(not isinstance(i, str) for i in ids):
        raise InputError("sweep: every task needs a string 'id'")
    if len(set(ids)) != len(ids):
        raise InputError("sweep: task ids must be unique")
    for t in tasks:
        try:
            _canon(_content(t))
        except (TypeError, ValueError):
            raise InputError(f"sweep: task {t['id']!r} holds a value JSON cannot hold") from None


def runs(tasks: Sequence[dict], keys: Sequence[str], done: dict, size: int) -> list[tuple]:
    """The work of a block sweep: the tasks cut into fixed blocks of ``size`` (by task
    order, whatever is done), and in each block the runs of tasks not yet done, each with
    ``(task, result)`` of the done task just before it in its block (None at its start).

    Parameters
    ----------
    tasks : sequence of dict
        All the sweep's tasks, in task order.
    keys : sequence of str
        Their journal keys ([`task_key`][]), one per task.
    done : dict
        Task key -> result of the tasks already done.
    size : int
        Tasks per block.

    Returns
    -------
    list of tuple
        ``(run, before)`` pairs: ``run`` a list of consecutive tasks not yet done in one
        block, ``before`` the ``(task, result)`` done just before them in that block, or
        None.
    """
    out = []
    for b in range(0, len(tasks), size):
        run: list[dict] = []
        before = None
        for t, k in zip(tasks[b : b + size], keys[b : b + size], strict=True):
            if k not in done:
                run.append(t)
                continue
            if run:
                out.append((run, before))
                run = []
            before = (t, done[k])
        if run:
            out.append((run, before))
    return out


def _completed_runs(block_fn, work: list[tuple], engine: str, jobs: int, scheduler, journal):
    """Yield ``(task, result, written)`` of a block sweep as each task finishes.

    Serial: the runs in this process. Processes: a worker takes a whole run (its solver
    cache and study memo serve all its tasks) and appends each result to ``journal`` itself
    as it finishes (``written`` True), returning the run's results for the table. Dask (its
    workers may be on other machines, without the folder): each task is one Dask task,
    submitted once the task before it in its run has finished, with that task and its
    result as ``before``; the results stream back one by one and are journaled here."""
    if engine == "serial":
        for run, before in work:
            for task, result in block_fn(run, before):
                yield task, result, False
        return
    if engine == "dask":
        for task, result in _dask_chains(block_fn, work, jobs, scheduler):
            yield task, result, False
        return
    items = [{"id": str(i), "run": r, "before": b} for i, (r, b) in enumerate(work)]
    for _, results in _completed(_run_item, items, engine, jobs, scheduler, block_fn, journal):
        for task, result in results:
            yield task, result, True


def _run_item(item: dict, block_fn: Callable, journal: tuple) -> list[tuple[dict, dict]]:
    """A worker's share of a block sweep: one run, each result appended to the journal
    as it finishes (``journal``: its path and the sweep's identity); the results, as a list."""
    path, identity = journal
    out = []
    for task, result in block_fn(item["run"], item["before"]):
        result = _result(task, result)
        append_line(path, _line(task_key(task, identity), task, result))
        out.append((task, result))
    return out


def _one_task(block_fn: Callable, task: dict, before: tuple | None) -> tuple[dict, dict]:
    """One task of a block sweep on a Dask worker, started from ``before``."""
    ((done, result),) = list(block_fn([task], before))
    return done, _result(done, result)


def _dask_chains(block_fn: Callable, work: list[tuple], jobs: int, scheduler: str | None):
    """Yield ``(task, result)`` of a block sweep on Dask as each task finishes: every run
    is a chain, its next task submitted (with this one as ``before``) as this one ends."""
    with _dask_client(jobs, scheduler) as client:
        from distributed import as_completed

        place = {}  # future key -> (run number, position in the run)
        firsts = []
        for r, (run, before) in enumerate(work):
            fut = client.submit(_one_task, block_fn, run[0], before, pure=False)
            place[fut.key] = (r, 0)
            firsts.append(fut)
        stream = as_completed(firsts)
        for fut in stream:
            r, i = place.pop(fut.key)
            task, result = fut.result()
            run = work[r][0]
            if i + 1 < len(run):  # submit the next first: the worker need not wait for us
                nxt = client.submit(_one_task, block_fn, run[i + 1], (task, result), pure=False)
                place[nxt.key] = (r, i + 1)
                stream.add(nxt)
            yield task, result


def _completed(
    fn: Callable, todo: list[dict], engine: str, jobs: int, scheduler: str | None, *extra
):
    """Yield ``(task, result)`` as tasks finish, on the chosen engine (``fn(task, *extra)``)."""
    if extra:
        import functools

        fn = functools.partial(fn, block_fn=extra[0], journal=extra[1])
    if engine == "serial" or not todo:
        for t in todo:
            yield t, fn(t)
    elif engine == "processes":
        from concurrent.futures import ProcessPoolExecutor, as_completed

        from absorber_opt.workers import init_worker

        pid = os.getpid()
        with ProcessPoolExecutor(jobs, initializer=init_worker, initargs=(pid,)) as pool:
            futures = {pool.submit(fn, t): t for t in todo}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
    else:
        yield from _dask_completed(fn, todo, jobs, scheduler)


def _dask_completed(fn: Callable, todo: list[dict], jobs: int, scheduler: str | None):
    with _dask_client(jobs, scheduler) as client:
        from distributed import as_completed

        futures = client.map(fn, todo, pure=False)
        by_key = {f.key: t for f, t in zip(futures, todo, strict=True)}
        for fut in as_completed(futures):
            yield by_key[fut.key], fut.result()


@contextlib.contextmanager
def _dask_client(jobs: int, scheduler: str | None):
    """A Dask client: of an embedded ``LocalCluster`` of ``jobs`` workers, or of the
    scheduler at address ``scheduler``."""
    try:
        from distributed import Client, LocalCluster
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
    elif isinstance(scheduler, str):  # an address: connected within a deadline of ours
        scheduler = _connect(Client, scheduler)
    try:
        with Client(cluster) if cluster is not None else scheduler as client:
            from absorber_opt.workers import one_blas_thread

            # Dask's workers are started by its nanny, not init_worker: limit them too
            # (a remote scheduler's workers as well; they may serve other clients after)
            client.run(one_blas_thread)
            yield client
    finally:
        if cluster is not None:
            cluster.close()


def _connect(client_cls: Callable, address: str, timeout_s: float | None = None):
    """A Dask client of the scheduler at ``address``, or [`InputError`][] within
    ``timeout_s`` seconds.

    The connection is made in a daemon thread with a deadline of our own: a peer that
    accepts the connection and never answers held ``Client(address, timeout=...)`` for
    more than 420 s (its timeout does not bound the handshake).
    """
    import threading

    timeout_s = SCHEDULER_TIMEOUT_S if timeout_s is None else timeout_s
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = client_cls(address, timeout=timeout_s)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    worker = threading.Thread(target=connect, name="dask-connect", daemon=True)
    worker.start()
    worker.join(timeout_s + 1.0)
    if "client" in box:
        return box["client"]
    why = box.get("error")
    what = f"{type(why).__name__}: {why}" if why is not None else f"no answer in {timeout_s:g} s"
    raise InputError(f"--scheduler {address!r}: cannot connect to a Dask scheduler ({what})")


def worker_count(jobs: int, tasks: int) -> int:
    """The worker processes to start: ``jobs``, but no more than the tasks to run nor the
    CPUs (``--jobs 100000`` started about 1,578 processes for 2 tasks).

    Parameters
    ----------
    jobs : int
        The worker processes asked for.
    tasks : int
        The tasks left to run.

    Returns
    -------
    int
        ``min(jobs, tasks, CPUs)``, at least 1.
    """
    return max(1, min(jobs, tasks, os.cpu_count() or 1))


def check_task_count(n: int, where: str = "sweep") -> int:
    """``n`` if a sweep of ``n`` tasks is within `MAX_TASKS`, else [`InputError`][].

    Parameters
    ----------
    n : int
        The number of tasks.
    where : str, optional
        What the error message names first (default ``"sweep"``).

    Returns
    -------
    int
        ``n`` itself.
    """
    if n > MAX_TASKS:
        raise InputError(
            f"{where}: {n:g} tasks; a sweep holds at most {MAX_TASKS:,} (each is a solve): "
            "use fewer values per axis"
        )
    return n


def _check_scheduler(scheduler: str | None) -> None:
    if scheduler is not None and (not scheduler.strip() or any(c.isspace() for c in scheduler)):
        raise InputError(
            f"--scheduler {scheduler!r}: not an address; give the Dask scheduler's, e.g. "
            "tcp://host:8786"
        )


def _journaled(
    journal: Path, identity: Any, check: Callable[[dict], str | None] | None, keys: list[str]
) -> dict[str, dict]:
    """The results already in the journal of this sweep's tasks, warning of lines ignored.

    Parameters
    ----------
    journal
        the sweep's ``journal.jsonl``
    identity
        what the sweep computes (its results are keyed by it)
    check
        ``check(result)``: why a journal's result cannot be ``fn``'s, or None
    keys
        the keys of the sweep's tasks

    Returns
    -------
    dict
        task key -> its journaled result
    """
    done, bad = scan_journal(journal, identity, check)
    wanted = set(keys)
    bad += [f"key {k[:12]}...: not a task of this sweep" for k in done if k not in wanted]
    if bad:
        why = f"ignored {len(bad)} journal line(s) ({bad[0]}); their tasks run again"
        print(f"{WHAT}: {journal}: warning: {why}", file=sys.stderr)
    return done


def _run_todo(
    fn: Callable,
    tasks: Sequence[dict],
    keys: list[str],
    todo: list[dict],
    done: dict[str, dict],
    journal: Path,
    identity: Any,
    engine_of: tuple[str, int, str | None],
    block: int | None,
    bar: Callable,
) -> None:
    """Run the tasks not done, journal each result as it arrives and add it to ``done``
    (a block sweep written here fsyncs its journal once per ``block`` lines and at the end).

    Parameters
    ----------
    fn, tasks, block
        as in ``run_sweep``
    keys
        the tasks' keys, in task order
    todo
        the tasks not journaled yet
    done
        task key -> result; updated in place
    journal, identity
        the sweep's journal file and what it computes
    engine_of
        engine, worker count and Dask scheduler address (or None)
    bar
        the progress bar: ``bar(1)`` after each result
    """
    engine, jobs, scheduler = engine_of
    with _open_journal(journal) as fh:
        key_of = {t["id"]: k for t, k in zip(tasks, keys, strict=True)}
        if block is None:
            finished = ((t, r, False) for t, r in _completed(fn, todo, engine, jobs, scheduler))
        else:
            work = runs(tasks, keys, done, block)
            where = (str(journal), identity)
            finished = _completed_runs(fn, work, engine, jobs, scheduler, where)
        unsynced = 0  # a block sweep syncs once per `block` lines, and at the end
        try:
            for task, result, written in finished:
                result = _result(task, result)
                key = key_of[task["id"]]
                if not written:  # a worker that wrote it journaled it as it finished
                    unsynced += 1
                    sync = block is None or unsynced >= block
                    _append(fh, _line(key, task, result), sync)
                    unsynced = 0 if sync else unsynced
                done[key] = result
                bar(1)
        finally:
            if unsynced:
                os.fsync(fh.fileno())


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
    identity: dict | None = None,
    check: Callable[[dict], str | None] | None = None,
    block: int | None = None,
) -> list[dict]:
    """Run ``fn`` on every task not yet in ``out_dir``'s journal; write the tidy table.

    Parameters
    ----------
    fn
        module-level function (picklable) from a task dict to a flat result dict.
    tasks
        task dicts with unique string ``"id"`` keys.
    out_dir
        folder for ``sweep.json``, ``journal.jsonl`` and ``table.csv`` (created); new,
        empty, or this same sweep's folder (then resumed).
    engine
        ``"processes"`` (default), ``"dask"`` or ``"serial"``.
    jobs
        worker processes (local processes or the embedded Dask cluster's workers).
    scheduler
        address of an existing Dask scheduler (implies ``engine="dask"``).
    progress
        show a progress bar (default: when stderr is a terminal).
    table_format
        ``"csv"`` (default) or ``"parquet"``: ``table.parquet`` beside the CSV.
    identity
        JSON-able description of what the sweep computes (default: ``fn``'s name);
        a folder written under another identity is refused, and it keys every result.
    check
        ``check(result)`` gives why a journal's result cannot be ``fn``'s (None: it
        can); such a line is ignored and its task runs again.
    block
        a block sweep: ``fn(tasks, before)`` solves contiguous tasks in order and
        yields ``(task, result)`` for each (``before``: the done task before them and its
        result, or None); a task's result must depend only on the task and ``before``.
        The tasks are cut into fixed blocks of ``block`` tasks (so the table does not depend
        on the engine); see the module docstring for how each engine journals them.

    Returns
    -------
    The
        rows of the table: ``{**task, **result}`` in task order.
    """
    _check_options(engine if scheduler is None else "dask", jobs, table_format)
    _check_scheduler(scheduler)
    check_task_count(len(tasks))
    if scheduler is not None:
        engine = "dask"
        # a scheduler that does not answer is refused before the folder is touched
        scheduler = _connect(_distributed_client(), scheduler)
    _check_tasks(tasks)
    identity = default_identity(fn) if identity is None else identity
    keys = [task_key(t, identity) for t in tasks]
    with output_lock(out_dir, WHAT, keep_others=True) as out:  # held for the whole run
        _prepare(out, out_dir, identity)
        journal = out / JOURNAL
        done = _journaled(journal, identity, check, keys)
        todo = [t for t, k in zip(tasks, keys, strict=True) if k not in done]
        jobs = worker_count(jobs, len(todo))
        bar = _bar(len(tasks), len(tasks) - len(todo), progress)
        engine_of = (engine, jobs, scheduler)
        _run_todo(fn, tasks, keys, todo, done, journal, identity, engine_of, block, bar)
        bar(None)
        rows = [{**t, **done[k]} for t, k in zip(tasks, keys, strict=True)]
        _check_own_files(out, out_dir)  # a link put there while we ran is not followed
        write_text_atomic(out / TABLE, table_csv(rows))
        if table_format == "parquet":
            write_parquet(out / PARQUET, rows)
    return rows


def _distributed_client():
    """Dask's ``Client`` class, or one line naming the extra."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "--engine dask needs Dask distributed: pip install 'absorber_opt[dask]'"
        ) from None
    return Client


def _check_options(engine: str, jobs: int, table_format: str) -> None:
    if engine not in ENGINES:
        raise InputError(f"sweep: engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if jobs < 1:
        raise InputError(f"sweep: jobs must be >= 1, got {jobs}")
    if table_format not in TABLE_FORMATS:
        raise InputError(f"sweep: table format must be csv or parquet, got {table_format!r}")
    if table_format == "parquet":
        _pyarrow()  # refuse before any solve when the extra is missing


def _result(task: dict, result: Any) -> dict:
    """``fn``'s result as a flat dict of JSON scalars (numpy scalars as numbers)."""
    if not isinstance(result, dict):
        raise InputError(f"sweep: task {task['id']!r}: fn returned {type(result).__name__}")
    result = {k: _plain(v) for k, v in result.items()}
    for k, v in result.items():
        if not isinstance(k, str) or not isinstance(v, _SCALARS):
            raise InputError(f"sweep: task {task['id']!r}: result {k!r} is not a scalar")
    return result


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
    """Write rows as a Parquet file (columns as [`table_csv`][]), completely or not at all.

    Column types come from the values (float, int, bool, str); a column whose values mix
    types is written as text, as in the CSV; missing values are nulls.

    Parameters
    ----------
    path : str or os.PathLike
        The Parquet file to write (replaced atomically).
    rows : sequence of dict
        The table's rows, column name -> value.

    Returns
    -------
    pathlib.Path
        The real path written.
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
    """CSV text of rows with the union of their keys as columns (first-seen order).

    Parameters
    ----------
    rows : iterable of dict
        The table's rows, column name -> value.

    Returns
    -------
    str
        A header line, then one line per row: a missing value is an empty cell, a float
        its full-precision ``repr`` (``nan``, ``inf``).
    """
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
