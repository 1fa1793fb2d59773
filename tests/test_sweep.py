"""Sweeps: the same table on every engine, and a killed sweep resumes without loss.

Oracles: an uninterrupted serial run of the same tasks (the table must not depend on the
engine or on a kill), and independent solves of single tasks through the Python API.
"""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from absorber_opt.design.study import load_study
from absorber_opt.design.sweeps import design_task, design_tasks, parse_axis
from absorber_opt.errors import InputError
from absorber_opt.sweep import JOURNAL, TABLE, grid, read_journal, run_sweep

AXES = [("excitation.rpm", [1150.0, 1200.0, 1250.0])]


def square(task: dict) -> dict:
    return {"square": task["x"] ** 2}


def test_grid_and_axis_parsing():
    assert [(t["id"], t["a"], t["b"]) for t in grid(a=[1, 2], b=[3])] == [("0", 1, 3), ("1", 2, 3)]
    assert parse_axis("excitation.rpm=1100:1300:3") == ("excitation.rpm", [1100.0, 1200.0, 1300.0])
    assert parse_axis("k=1,2.5") == ("k", [1.0, 2.5])
    for bad in ("rpm", "=1,2", "rpm=a,b", "rpm=1:2:0"):
        with pytest.raises(InputError):
            parse_axis(bad)


def test_a_task_is_the_study_solved_with_its_overrides():
    task = design_tasks("beam_absorbers", "ipopt", AXES)[0]
    row = design_task(task)
    sol = load_study("beam_absorbers", {"excitation.rpm": 1150.0}).solve("ipopt")
    assert row["success"] and row["objective"] == pytest.approx(sol.objective, rel=1e-12)
    assert row["absorber1_mass_kg"] == pytest.approx(sol.absorbers[0].mass, rel=1e-12)


@pytest.mark.slow
@pytest.mark.dask
def test_processes_dask_and_serial_give_identical_tables(tmp_path):
    tasks = design_tasks("beam_absorbers", "ipopt", AXES)
    tables = {}
    for engine in ("serial", "processes", "dask"):
        run_sweep(design_task, tasks, tmp_path / engine, engine=engine, jobs=2, progress=False)
        tables[engine] = (tmp_path / engine / TABLE).read_text()
    assert tables["processes"] == tables["serial"] == tables["dask"]
    assert tables["serial"].count("\n") == 1 + len(tasks)


def test_a_cut_journal_line_is_run_again(tmp_path):
    tasks = [{"id": str(i), "x": i} for i in range(4)]
    run_sweep(square, tasks[:2], tmp_path, engine="serial", progress=False)
    with (tmp_path / JOURNAL).open("a") as fh:
        fh.write('{"key": "2", "res')  # killed while writing task 2
    assert len(read_journal(tmp_path / JOURNAL)) == 2
    rows = run_sweep(square, tasks, tmp_path, engine="serial", progress=False)
    assert [r["square"] for r in rows] == [0, 1, 4, 9]


@pytest.mark.slow
def test_a_killed_sweep_resumes_to_the_same_table(tmp_path):
    # 120 speeds: on the fast path a task takes milliseconds, and 6 had all finished
    # between two looks at the journal before the kill (once in CI)
    n = 120
    cmd = [sys.executable, "-m", "absorber_opt", "sweep", "beam_absorbers", "--engine", "serial"]
    cmd += ["--over", f"excitation.rpm=1100:1300:{n}"]
    full = tmp_path / "full"
    subprocess.run([*cmd, "--out", str(full)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.Popen([*cmd, "--out", str(cut)], stdout=subprocess.DEVNULL)
    t0 = time.monotonic()
    while len(read_journal(cut / JOURNAL)) < 2 and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = read_journal(cut / JOURNAL)
    assert 2 <= len(finished) < n and not (cut / TABLE).exists()
    r = subprocess.run([*cmd, "--out", str(cut), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (cut / TABLE).read_text() == (full / TABLE).read_text()
    assert len(json.loads(r.stdout)["rows"]) == n


def test_a_bad_key_is_one_line_before_any_solve(tmp_path):
    cmd = [sys.executable, "-m", "absorber_opt", "sweep", "beam_absorbers", "--out", str(tmp_path)]
    r = subprocess.run([*cmd, "--over", "excitation.rpmm=1,2"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "rpmm" in r.stderr and not (tmp_path / JOURNAL).exists()


def mixed(task: dict) -> dict:
    """Results of every kind a design row holds: float, int, bool, str, nan and None."""
    x = task["x"]
    return {
        "y": x * 0.5,
        "n": x,
        "ok": x % 2 == 0,
        "status": f"s{x}",
        "nan": float("nan"),
        "opt": None if x == 1 else 1.5,
    }


@pytest.mark.parquet
def test_parquet_table_holds_the_csv_rows_typed(tmp_path):
    import csv

    import pyarrow.parquet as pq

    tasks = grid(x=[1, 2, 3])
    run_sweep(mixed, tasks, tmp_path, engine="serial", table_format="parquet")
    table = pq.read_table(tmp_path / "table.parquet")
    with open(tmp_path / TABLE, newline="") as fh:  # the CSV, read back by the csv module
        expect = list(csv.DictReader(fh))
    assert table.column_names == list(expect[0])
    got = table.to_pylist()
    assert [r["x"] for r in got] == [1, 2, 3] and [r["ok"] for r in got] == [False, True, False]
    assert [r["y"] for r in got] == [float(e["y"]) for e in expect]
    assert [r["status"] for r in got] == [e["status"] for e in expect]
    assert all(r["nan"] != r["nan"] for r in got) and got[0]["opt"] is None
    assert str(table.schema.field("y").type) == "double"
    with pytest.raises(InputError, match="csv or parquet"):
        run_sweep(mixed, tasks, tmp_path, engine="serial", table_format="xlsx")


def numpy_half(task: dict) -> dict:
    """A result in numpy scalars, as a user's ``fn`` computing with numpy returns it."""
    import numpy as np

    return {"y": np.float64(task["x"]) * 0.5}


@pytest.mark.parquet
def test_numpy_scalars_are_written_as_numbers_on_a_resumed_sweep(tmp_path):
    """The first task comes back from the journal (JSON: a Python float), the others
    straight from ``fn`` (numpy scalars): both tables hold the numbers ``x / 2``, never
    numpy's repr (``np.float64(1.0)`` under numpy 2) or a text column."""
    import csv

    import pyarrow.parquet as pq

    first = grid(x=[1])
    run_sweep(numpy_half, first, tmp_path, engine="serial")
    tasks = grid(x=[1, 2, 3])
    run_sweep(numpy_half, tasks, tmp_path, engine="serial", table_format="parquet")
    with open(tmp_path / TABLE, newline="") as fh:
        assert [float(r["y"]) for r in csv.DictReader(fh)] == [0.5, 1.0, 1.5]
    table = pq.read_table(tmp_path / "table.parquet")
    assert str(table.schema.field("y").type) == "double"
    assert [r["y"] for r in table.to_pylist()] == [0.5, 1.0, 1.5]


def numpy_kinds(task: dict) -> dict:
    import numpy as np

    return {"ok": np.bool_(task["x"] > 1), "n": np.int64(task["x"]), "y": np.float64(0.5)}


def test_numpy_bool_and_int_results_reach_the_journal_and_table(tmp_path):
    import csv

    run_sweep(numpy_kinds, grid(x=[1, 2]), tmp_path, engine="serial")
    rec = [json.loads(line) for line in (tmp_path / JOURNAL).read_text().splitlines()]
    assert [r["result"] for r in rec] == [
        {"ok": False, "n": 1, "y": 0.5},
        {"ok": True, "n": 2, "y": 0.5},
    ]
    with open(tmp_path / TABLE, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["ok"], r["n"], r["y"]) for r in rows] == [
        ("False", "1", "0.5"),
        ("True", "2", "0.5"),
    ]


# a block sweep on two worker processes: each task takes 0.3 s and its result is the running
# sum of x within its block of 5 (so it depends on the task before it); each solve is logged
CHAINED = """
import os, sys, time
from absorber_opt.sweep import run_sweep
def running_sum(tasks, before):
    total = 0 if before is None else before[1]["sum"]
    for t in tasks:
        time.sleep(0.3)
        total += t["x"]
        with open(sys.argv[2], "a") as fh:
            fh.write(t["id"] + "\\n")
        yield t, {"sum": total}
tasks = [{"id": str(i), "x": i} for i in range(10)]
run_sweep(running_sum, tasks, sys.argv[1], engine="processes", jobs=2, block=5)
"""


def _journaled_ids(out) -> set[str]:
    return {rec["task"]["x"] for rec in map(json.loads, (out / JOURNAL).read_text().splitlines())}


@pytest.mark.slow
def test_a_killed_block_sweep_on_processes_keeps_each_finished_task(tmp_path):
    """A worker journals each task of its block as it finishes, not the block at its end:
    after SIGKILL the journal holds every task solved 0.2 s before it (blocks take 1.5 s),
    the resumed sweep solves only the tasks not journaled, and its table is an
    uninterrupted run's (oracle: running sums by hand, and a run that was never killed)."""
    run = [sys.executable, "-c", CHAINED]
    subprocess.run([*run, str(tmp_path / "full"), str(tmp_path / "full.log")], check=True)
    cut, log = tmp_path / "cut", tmp_path / "first.log"
    proc = subprocess.Popen([*run, str(cut), str(log)])
    t0 = time.monotonic()
    while (not log.exists() or len(log.read_text().split()) < 3) and time.monotonic() - t0 < 60:
        time.sleep(0.01)
    solved = {int(i) for i in log.read_text().split()}  # no block of 5 (1.5 s) is done
    time.sleep(0.2)  # time to journal them
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.5)  # SIGKILL reaches the workers
    kept = _journaled_ids(cut)
    assert solved <= kept and len(kept) < 10
    assert not (cut / TABLE).exists()
    subprocess.run([*run, str(cut), str(tmp_path / "again.log")], check=True)
    again = {int(i) for i in (tmp_path / "again.log").read_text().split()}
    assert again == set(range(10)) - kept  # nothing journaled is solved again
    sums = [sum(range(5 * (i // 5), i + 1)) for i in range(10)]
    assert (cut / TABLE).read_text() == "id,x,sum\n" + "".join(
        f"{i},{i},{s}\n" for i, s in enumerate(sums)
    )
    assert (cut / TABLE).read_bytes() == (tmp_path / "full" / TABLE).read_bytes()


@pytest.mark.slow
def test_a_killed_design_sweep_on_processes_resumes_to_the_serial_table(tmp_path):
    """The design sweep's fast path on two workers, killed once some tasks of its two
    blocks of 50 are journaled: the resumed table is byte for byte an uninterrupted serial
    run's, and the journal holds each task once (nothing journaled was solved again)."""
    cmd = [sys.executable, "-m", "absorber_opt", "sweep", "beam_absorbers"]
    cmd += ["--over", "excitation.rpm=1100:1300:100"]
    full = tmp_path / "full"
    subprocess.run(
        [*cmd, "--engine", "serial", "--out", str(full)], check=True, capture_output=True
    )
    cut = tmp_path / "cut"
    par = [*cmd, "--engine", "processes", "--jobs", "2", "--out", str(cut)]
    proc = subprocess.Popen(par, stdout=subprocess.DEVNULL)
    t0 = time.monotonic()
    while len(read_journal(cut / JOURNAL)) < 2 and time.monotonic() - t0 < 120:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.5)
    before = (cut / JOURNAL).read_text()
    n = len(read_journal(cut / JOURNAL))
    assert 2 <= n < 50 and not (cut / TABLE).exists()  # journaled before any block ended
    subprocess.run(par, check=True, capture_output=True)
    after = (cut / JOURNAL).read_text()
    assert after.startswith(before[: before.rfind("\n") + 1])
    assert len(after.splitlines()) == 100 == len(read_journal(cut / JOURNAL))
    assert (cut / TABLE).read_bytes() == (full / TABLE).read_bytes()
