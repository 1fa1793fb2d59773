"""Red team of base excitation of imported NASTRAN modes (issue 22).

Oracles, none of them the toolkit's own output:
- MEFFMASS's factors are in the basic system; shapes are in each grid's displacement (CD)
  system. The grids' CD ids are facts of the file (the deck's GRID cards, the OP2's GPDT
  table as pyNastran reads it), set here by hand: an OP2 read without its deck whose GPDT
  gives a grid CD 1, or gives no GPDT at all, must not yield participation factors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
MODES_OP2 = REPO / "models" / "nastran" / "pn_mwe" / "pn_mwe_s-solution_1.op2"

pytestmark = pytest.mark.nastran


def _read_with_gpdt(monkeypatch, edit):
    """The pn_mwe OP2 read without its deck, pyNastran's GPDT changed by ``edit`` first."""
    from pyNastran.op2.op2 import OP2

    from absorber_opt.io.nastran import read_op2

    original = OP2.read_op2

    def read(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        edit(self.op2_results)
        return out

    monkeypatch.setattr(OP2, "read_op2", read)
    return read_op2(MODES_OP2, units="mm-kg-s")


def test_without_the_deck_the_gpdt_gives_the_displacement_systems(monkeypatch):
    def cd_one(results):  # grid 3 (the tip) displaced in system 1, as its GRID card could say
        table = np.asarray(results.gpdt.nid_cp_cd_ps).copy()
        table[table[:, 0] == 3, 2] = 1
        results.gpdt.nid_cp_cd_ps = table

    model = _read_with_gpdt(monkeypatch, cd_one)
    assert model.participation == {}
    assert "not the basic one" in model.meta["participation_refused"]


def test_without_the_deck_or_a_gpdt_no_participation(monkeypatch):
    def drop(results):
        results.gpdt = None

    model = _read_with_gpdt(monkeypatch, drop)
    assert model.participation == {}
    assert "bdf" in model.meta["participation_refused"]


def test_without_the_deck_a_basic_gpdt_keeps_the_factors(monkeypatch):
    model = _read_with_gpdt(monkeypatch, lambda results: None)  # every CD 0 in this file
    assert set(model.participation) == {"T1", "T2", "T3"}


def test_an_output_at_the_clamped_grid_is_refused_in_one_line(tmp_path):
    """Grid 1 is the deck's SPC 123456 grid: every mode's shape is 0 there, so a mount's
    force through it is 0 whatever the absorber (the design reported objective 0 and a
    full-model check of 0/0 passed as 0)."""
    import os
    import subprocess
    import sys

    text = (REPO / "studies" / "pn_mwe_base.toml").read_text()
    text = text.replace(
        'output = "acceleration"',
        'output = "force"\nmount_stiffness_N_m = 1.0e6\nmount_damping_N_s_m = 20.0',
    ).replace('motion = "absolute"', 'motion = "relative"')
    study = tmp_path / "mount_at_base.toml"
    study.write_text(text + '\n[[outputs]]\ndof = "g1.T1"\n')
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(study)],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "outputs[0].dof" in run.stderr
    assert "Traceback" not in run.stderr
