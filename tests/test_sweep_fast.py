"""The fast path of design sweeps: one compiled IPOPT per problem structure, each task
solved from the default start and from its neighbour's optimum, the better kept.

Oracles: the slow path (``design_task``: the study loaded and solved on its own) task by
task, an independent SLSQP continuation on the numpy objective, and an uninterrupted run
for a resumed one.
"""

import numpy as np
import pytest
import scipy.optimize

from absorber_opt.design.study import load_study
from absorber_opt.design.sweeps import (
    check_row,
    design_block,
    design_identity,
    design_task,
    design_tasks,
    slow_path_reason,
)
from absorber_opt.sweep import TABLE, run_sweep, runs

RPMS = [float(r) for r in np.linspace(1260.0, 1300.0, 14)]  # 1281 rpm: two optima
AXES = [("excitation.rpm", RPMS)]


def test_fast_rows_are_the_slow_rows_or_better():
    tasks = design_tasks("beam_absorbers", "ipopt", AXES)
    rows = [row for _, row in design_block(tasks)]
    improved = 0
    for task, row in zip(tasks, rows, strict=True):
        slow = design_task(task)
        assert check_row(row) is None and row["success"]
        assert row["objective"] <= slow["objective"] * (1 + 1e-8)
        if "neighbour" in row["status"]:
            improved += row["objective"] < slow["objective"] * (1 - 1e-6)
        else:  # the default start: the slow path's design
            for k in slow:
                if isinstance(slow[k], float):
                    assert row[k] == pytest.approx(slow[k], rel=1e-8), k
    assert improved >= 1  # the case: the default start stops at a worse optimum


def _slsqp_chain(rpms):
    """SLSQP (numpy objective, finite differences) from the default start and from the
    previous speed's optimum, the better kept: objectives per speed."""
    out, prev = [], None
    for rpm in rpms:
        prob = load_study("beam_absorbers", {"excitation.rpm": rpm}).problem()

        def f(s, prob=prob):
            return prob.evaluate(prob.absorbers_at(np.clip(s, 0, 1)))

        best = None
        for x0 in [prob.start()] + ([prev] if prev is not None else []):
            r = scipy.optimize.minimize(
                f,
                x0,
                method="SLSQP",
                bounds=[(0, 1)] * len(x0),
                options={"ftol": 1e-12, "maxiter": 300},
            )
            if best is None or r.fun < best.fun:
                best = r
        out.append(best.fun)
        prev = best.x
    return np.array(out)


def test_a_block_parses_its_study_once_and_gives_the_rows_of_fresh_loads(monkeypatch):
    """The block's memo spares the parse, not the validation: each task's row is that of
    the study loaded afresh at its value (the slow path), bit for bit from the default start."""
    import tomllib
    import tomllib._parser

    tasks = design_tasks("beam_absorbers", "ipopt", [("excitation.rpm", RPMS[:3])])
    parses = []
    real = tomllib.loads
    for module in (tomllib, tomllib._parser):  # tomllib.load calls the parser's own loads
        monkeypatch.setattr(module, "loads", lambda s, **kw: parses.append(s) or real(s, **kw))
    rows = [row for _, row in design_block(tasks)]
    assert len([s for s in parses if "[[absorbers]]" in s]) == 1  # the study, not its model
    monkeypatch.undo()
    for task, row in zip(tasks, rows, strict=True):
        if "neighbour" not in row["status"]:
            slow = design_task(task)
            assert row.keys() == slow.keys()
            for k, v in slow.items():
                assert row[k] == (pytest.approx(v, rel=1e-12) if isinstance(v, float) else v), k


def test_fast_optima_are_no_worse_than_an_slsqp_continuation():
    tasks = design_tasks("beam_absorbers", "ipopt", AXES)
    fast = np.array([row["objective"] for _, row in design_block(tasks)])
    assert np.all(fast <= _slsqp_chain(RPMS) * (1 + 1e-7))


def test_a_resumed_block_sweep_gives_the_uninterrupted_table(tmp_path):
    tasks = design_tasks("beam_absorbers", "ipopt", AXES)
    ident = design_identity("beam_absorbers", "ipopt", AXES)
    kw = dict(engine="serial", progress=False, identity=ident, check=check_row, block=50)
    run_sweep(design_block, tasks, tmp_path / "full", **kw)
    run_sweep(design_block, tasks[:6], tmp_path / "cut", **kw)  # killed after task 5
    run_sweep(design_block, tasks, tmp_path / "cut", **kw)
    assert (tmp_path / "cut" / TABLE).read_text() == (tmp_path / "full" / TABLE).read_text()


def test_runs_cut_fixed_blocks_at_what_is_done():
    tasks = [{"id": str(i)} for i in range(7)]
    keys = [str(i) for i in range(7)]
    done = {"1": {"r": 1}, "4": {"r": 4}}
    got = [([t["id"] for t in run], before) for run, before in runs(tasks, keys, done, 3)]
    assert got == [
        (["0"], None),
        (["2"], ({"id": "1"}, {"r": 1})),
        (["3"], None),  # a new block starts alone: the table never depends on the engine
        (["5"], ({"id": "4"}, {"r": 4})),
        (["6"], None),
    ]


def test_which_studies_take_the_slow_path():
    assert slow_path_reason(load_study("beam_absorbers"), "ipopt") is None
    assert "penalty" in slow_path_reason(load_study("beam_absorbers"), "penalty")
    assert "hinf" in slow_path_reason(load_study("beam_robust"), "ipopt")


@pytest.mark.slow
@pytest.mark.dask
def test_a_block_sweep_is_the_same_table_on_every_engine(tmp_path):
    """Serial (one generator per run), processes (a worker per run, journaling each task)
    and Dask (one Dask task per task, chained in block order) give one table."""
    tasks = design_tasks("beam_absorbers", "ipopt", AXES)
    ident = design_identity("beam_absorbers", "ipopt", AXES)
    kw = dict(progress=False, identity=ident, check=check_row, block=5, jobs=2)
    tables = {}
    for engine in ("serial", "processes", "dask"):
        run_sweep(design_block, tasks, tmp_path / engine, engine=engine, **kw)
        tables[engine] = (tmp_path / engine / TABLE).read_bytes()
    assert tables["processes"] == tables["serial"] == tables["dask"]


def test_the_neighbour_started_solve_starts_from_the_neighbours_multipliers(monkeypatch):
    """The warm solve gets the bound multipliers IPOPT itself ended the neighbour's solve
    with (the oracle: the neighbour solved alone by the compiled solver), rebuilt from the
    neighbour's row, so a resumed sweep starts from the same point."""
    from absorber_opt.design.solvers.base import polish
    from absorber_opt.design.solvers.ipopt import CompiledIpopt

    tasks = design_tasks("beam_absorbers", "ipopt", [("excitation.rpm", RPMS[:2])])
    starts = []
    real = CompiledIpopt.solve
    monkeypatch.setattr(
        CompiledIpopt,
        "solve",
        lambda self, **kw: starts.append(kw.get("lam_x0")) or real(self, **kw),
    )
    list(design_block(tasks))
    monkeypatch.undo()
    lam0 = starts[-1]  # the second task's neighbour-started solve
    assert lam0 is not None
    prob = load_study("beam_absorbers", {"excitation.rpm": RPMS[0]}).problem()
    own = CompiledIpopt(prob)
    r = own.solve()
    s = polish(prob, r["x"], r["lam_x"])
    active = (s <= 0.0) | (s >= 1.0)
    assert active.any()
    assert lam0[active] == pytest.approx(r["lam_x"][active], rel=1e-5)
    assert np.all(lam0[~active] == 0.0)


def test_a_serial_block_sweep_syncs_its_journal_once_per_block(tmp_path, monkeypatch):
    """Every row is in the journal as it finishes (a killed sweep loses none), but the
    fsync is paid once per block of rows and at the end, not once per row."""
    import os

    import absorber_opt.sweep as sweep_mod
    from absorber_opt.sweep import JOURNAL

    syncs = []
    real = os.fsync
    monkeypatch.setattr(sweep_mod.os, "fsync", lambda fd: syncs.append(fd) or real(fd))
    axes = [("excitation.rpm", RPMS[:7])]
    tasks = design_tasks("beam_absorbers", "ipopt", axes)
    ident = design_identity("beam_absorbers", "ipopt", axes)
    kw = dict(engine="serial", progress=False, identity=ident, check=check_row, block=5)
    run_sweep(design_block, tasks, tmp_path / "s", **kw)
    lines = (tmp_path / "s" / JOURNAL).read_text().splitlines()
    assert len(lines) == len(tasks)
    assert len(syncs) == 2  # 7 rows in blocks of 5: after row 5 and at the end
