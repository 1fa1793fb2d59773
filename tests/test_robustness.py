"""Bad input the way a user gives it: issue 15 items 3, 4, 5, 6, 9, 12 and issue 10's newcomer
items 4, 7 and 9. Every refusal is one line naming what is wrong, exit 1 or 2, no traceback;
output targets are checked before any work starts."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from absorber_opt.cli import main
from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.errors import InputError
from absorber_opt.io.export import read_design, write_design
from absorber_opt.io.files import load_toml, resolve, write_text_atomic

REPO = Path(__file__).resolve().parents[1]
SMALL = """
[host]
mass = 1.0
stiffness = 4.0e4
damping = 2.0

[objective]
kind = "drive"
frequencies_hz = [25.0]

[[absorbers]]
mass_ratio = [0.05, 0.1]
damping_ratio = [0.005, 0.2]
tuning_hz = 25.0

[solver]
methods = ["ipopt"]
"""
BEAM_HOST = """
[host]
model = "test_beam"
segments = 6
"""
STUDY_REST = SMALL[SMALL.index("[objective]") :]
ABSORBERS = [Absorber(0.2248, 3549.9, 0.2825), Absorber(0.2248, 14199.7, 1.13)]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """``main(argv)`` -> (exit code, stdout, stderr), argparse's own exits included."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def one_line(err: str) -> str:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.write_text(text)
    return p


# --------------------------------------------------------------------------- item 3
def test_a_path_with_a_folder_is_never_a_shipped_file(tmp_path, capsys):
    missing = tmp_path / "no" / "such"
    for argv in (
        ["design", str(missing / "tail_boom_absorbers.toml")],
        ["modes", str(missing / "test_beam.toml")],
        ["rotor", str(missing / "helicopter.toml")],
        ["frf", str(missing / "test_beam.toml"), "--freq-hz", "20"],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == "" and str(missing) in one_line(err), argv
    csv = write(
        tmp_path, "r.csv", "time_s,a,a2\n" + "".join(f"{i / 500},0,0\n" for i in range(900))
    )
    code, _, err = run(
        capsys, "monitor", str(csv), "--rpm", "1200", "--limits", str(missing / "monitor_limits")
    )
    assert code == 2 and "monitor_limits" in one_line(err)
    code, _, err = run(
        capsys,
        "estimate-force",
        str(csv),
        "--rpm",
        "1200",
        "--columns",
        "a,a2",
        "--model",
        str(missing / "tail_boom.toml"),
    )
    assert code == 2 and "tail_boom" in one_line(err)


def test_a_model_path_in_a_study_is_not_replaced_by_a_shipped_one(tmp_path, capsys, monkeypatch):
    study = write(tmp_path, "s.toml", '[host]\nmodel = "mymodels/test_beam.toml"\n' + STUDY_REST)
    code, _, err = run(capsys, "design", str(study))
    assert code == 2 and "host.model" in one_line(err) and "mymodels/test_beam.toml" in err
    # a bare name still finds the shipped file from anywhere, a path with a folder only
    # where it exists (the issue: "found by its bare name only"), and a local file wins
    monkeypatch.chdir(tmp_path)
    assert resolve("test_beam", "models") == REPO / "models" / "test_beam.toml"
    with pytest.raises(InputError, match="models/test_beam.toml: file not found"):
        resolve("models/test_beam.toml", "models")
    local = write(tmp_path, "test_beam.toml", "x = 1\n")
    assert resolve(local, "models") == local.resolve()
    assert resolve("test_beam.toml", "models", base=tmp_path) == local.resolve()


# --------------------------------------------------------------------------- item 4
def test_a_failed_design_is_never_used(tmp_path, capsys):
    failed = {
        "study": "s",
        "best": None,
        "solutions": {
            "ipopt": {
                "success": False,
                "absorbers": [{"mass_kg": 1, "stiffness_N_per_m": 1, "damping_Ns_per_m": 0}],
            }
        },
    }
    p = write(tmp_path, "failed.json", json.dumps(failed))
    csv = write(
        tmp_path, "r.csv", "time_s,absorber1\n" + "".join(f"{i / 500},0\n" for i in range(900))
    )
    code, out, err = run(capsys, "estimate-force", str(csv), "--rpm", "1200", "--design", str(p))
    assert code == 2 and out == "" and "failed" in one_line(err) and "best" in err
    good = write_design(tmp_path / "e", None, ABSORBERS)[0]
    doc = json.loads(good.read_text())
    doc["meta"]["success"] = False
    bad = write(tmp_path, "bad.json", json.dumps(doc))
    for argv in (
        ["frf", "--design", str(bad), "--freq-hz", "20"],
        ["estimate-force", str(csv), "--rpm", "1200", "--design", str(bad)],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and "meta.success" in one_line(err) and "failed solve" in err


# --------------------------------------------------------------------------- item 5
@pytest.mark.parametrize("dof, label", [(4, "w5"), (0, "w1"), ("w3", "w3"), (-1, "w6")])
def test_the_attachment_dof_is_exported_as_the_models_label(tmp_path, capsys, dof, label):
    dof_toml = json.dumps(dof)
    study = write(tmp_path, "s.toml", BEAM_HOST + f"dof = {dof_toml}\n" + STUDY_REST)
    code, _, err = run(capsys, "design", str(study), "--export", str(tmp_path / "out"))
    assert code == 0, err
    d = read_design(tmp_path / "out" / "design.json")
    assert (d.attachment_dof, d.model) == (label, "test_beam")
    # frf attaches there: the receptance agrees with a direct solve of the coupled model
    code, out, _ = run(
        capsys,
        "frf",
        "--segments",
        "6",
        "--design",
        str(tmp_path / "out" / "design.json"),
        "--freq-hz",
        "15",
        "30",
        "--json",
    )
    r = json.loads(out)
    assert code == 0 and r["attachment_dof"] == label
    h = np.array(r["receptance_m_per_N"]["real"]) + 1j * np.array(r["receptance_m_per_N"]["imag"])
    np.testing.assert_allclose(h, _direct(d.absorbers, label, [15.0, 30.0]), rtol=1e-8)


def _direct(absorbers, at: str, freqs) -> np.ndarray:
    """Tip receptance of the 6-segment lumped beam with absorbers at ``at``: assembled here."""
    from absorber_opt.structures import load_structure
    from absorber_opt.structures.assemble import assemble

    mck = assemble(load_structure(), "lumped", 6)
    n, na = mck.n, len(absorbers)
    M, C, K = (np.zeros((n + na, n + na)) for _ in range(3))
    M[:n, :n], C[:n, :n], K[:n, :n] = mck.M, mck.C, mck.K
    p = mck.dofs.index(at)
    for j, a in enumerate(absorbers):
        q = n + j
        M[q, q] = a.mass
        for X, v in ((K, a.stiffness), (C, a.damping)):
            X[p, p] += v
            X[q, q] += v
            X[p, q] -= v
            X[q, p] -= v
    t = mck.dofs.index(mck.attachment_dof)
    e = np.zeros(n + na)
    e[t] = 1.0
    return np.array(
        [np.linalg.solve(K - (2 * np.pi * f) ** 2 * M + 2j * np.pi * f * C, e)[t] for f in freqs]
    )


def test_a_design_for_another_model_is_refused(tmp_path, capsys):
    study = write(tmp_path, "s.toml", BEAM_HOST + STUDY_REST)
    assert run(capsys, "design", str(study), "--export", str(tmp_path / "out"))[0] == 0
    design = str(tmp_path / "out" / "design.json")
    code, out, err = run(capsys, "frf", "tail_boom", "--design", design, "--freq-hz", "20")
    assert code == 2 and out == "" and "test_beam" in one_line(err) and "tail_boom" in err
    csv = write(
        tmp_path, "r.csv", "time_s,absorber1\n" + "".join(f"{i / 500},0\n" for i in range(900))
    )
    code, _, err = run(capsys, "estimate-force", str(csv), "--rpm", "1200", "--design", design)
    assert code == 2 and "made for model 'test_beam'" in one_line(err) and "tail_boom" in err
    # another discretisation of the same beam has other dof labels: refused, not moved
    code, _, err = run(capsys, "frf", "--method", "fem", "--design", design, "--freq-hz", "20")
    assert code == 2 and "attachment.dof" in one_line(err) and "w6" in err


# --------------------------------------------------------------------------- item 6
def test_special_files_and_folders_are_never_replaced(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.png"
    folder.mkdir()
    for target, needle in ((fifo, "not a regular file"), (folder, "folder")):
        code, out, err = run(capsys, "frf", "--freq-hz", "20", "--plot", str(target))
        assert code == 2 and out == "" and needle in one_line(err)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and folder.is_dir()
    with pytest.raises(InputError, match="not a regular file"):
        write_text_atomic(fifo, "x")
    with pytest.raises(InputError, match="not a folder"):
        write_design(fifo, None, ABSORBERS)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    # an export target that is a file is refused before the solve
    f = write(tmp_path, "file", "mine")
    code, _, err = run(capsys, "design", str(write(tmp_path, "s.toml", SMALL)), "--export", str(f))
    assert code == 2 and "not a folder" in one_line(err) and f.read_text() == "mine"


def test_a_symlinked_plot_replaces_its_target_and_keeps_the_link(tmp_path, capsys):
    target = tmp_path / "real.png"
    assert run(capsys, "frf", "--freq-hz", "20", "--plot", str(target))[0] == 0
    first = target.read_bytes()
    link = tmp_path / "link.png"
    link.symlink_to(target)
    assert run(capsys, "frf", "--freq-hz", "30", "--plot", str(link))[0] == 0
    assert link.is_symlink() and target.read_bytes()[:4] == b"\x89PNG"
    assert target.read_bytes() != first  # replaced: it was absorber_opt's


@pytest.mark.parametrize(
    ("argv", "name", "mine"),
    [
        (["frf", "--freq-hz", "20", "--plot"], "a.png", b"my notes"),
        (["frf", "--freq-hz", "20", "--plot"], "b.png", None),  # a PNG not ours
        (["frf", "--freq-hz", "20", "--netcdf"], "a.nc", b"my data"),
        (
            [
                "frf-estimate",
                str(REPO / "studies" / "records" / "tail_boom_shaker_random.uff"),
                "--input",
                "force",
                "--uff",
            ],
            "a.uff",
            b"    -1\n    58\nnot mine\n    -1\n",
        ),
    ],
)
def test_an_output_file_of_the_users_is_never_replaced(tmp_path, capsys, argv, name, mine):
    target = tmp_path / name
    if mine is None:  # a real PNG, written by matplotlib but not by absorber_opt
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure()
        fig.savefig(target, format="png")
        plt.close(fig)
        mine = target.read_bytes()
    else:
        target.write_bytes(mine)
    code, out, err = run(capsys, *argv, str(target))
    assert code == 2 and "absorber_opt did not write it" in one_line(err)
    assert target.read_bytes() == mine


# --------------------------------------------------------------------------- item 9
def test_deeply_nested_json_is_one_line(tmp_path, capsys):
    p = write(tmp_path, "deep.json", "[" * 100_000 + "]" * 100_000)
    csv = write(
        tmp_path, "r.csv", "time_s,absorber1\n" + "".join(f"{i / 500},0\n" for i in range(900))
    )
    for argv in (
        ["frf", "--design", str(p), "--freq-hz", "20"],
        ["estimate-force", str(csv), "--rpm", "1200", "--design", str(p)],
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2 and "nested too deeply" in one_line(err)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_non_finite_json_is_refused_whole(tmp_path, capsys):
    t = np.arange(2000) / 1000.0
    y = 1e170 * np.cos(2 * np.pi * 20 * t)
    csv = write(
        tmp_path,
        "big.csv",
        "time_s,hub_lateral_acc\n"
        + "".join(f"{a},{float(b)!r}\n" for a, b in zip(t, y, strict=True)),
    )
    code, out, err = run(
        capsys, "monitor", str(csv), "--rpm", "1200", "--regime", "hover", "--json"
    )
    # the fit would overflow (|x|^2 > 1e308): the record is refused up front (issue 24
    # item 8: exit 2 naming the file and channel, was exit 1 "non-finite"), never half an object
    line = one_line(err)
    assert code == 2 and out == "" and str(csv) in line and "hub_lateral_acc" in line


def test_stdout_on_a_full_device_is_one_line_in_process(capsys, monkeypatch):
    import errno

    class Full:
        def write(self, _text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            raise OSError(errno.ENOSPC, "No space left on device")

        def fileno(self):  # for the redirection to /dev/null at the end
            raise ValueError("no file")

    monkeypatch.setattr(sys, "stdout", Full())
    code = main(["modes", "--json"])
    err = capsys.readouterr().err
    assert code == 1 and "No space left" in one_line(err) and "absorber-opt modes" in err


@pytest.mark.slow
def test_stdout_on_a_full_device_is_one_line():
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "absorber_opt", "frf", "--freq-hz", "20", "--json"],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
    assert r.returncode == 1 and "No space left" in one_line(r.stderr)


def test_a_permission_error_while_writing_is_one_line(tmp_path, capsys, monkeypatch):
    import tempfile

    def refuse(*_a, **_k):
        raise PermissionError(13, "Permission denied", str(tmp_path))

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    study = write(tmp_path, "s.toml", SMALL)
    code, _, err = run(capsys, "design", str(study), "--export", str(tmp_path / "out"))
    assert code in (1, 2) and "Permission denied" in one_line(err)
    code, _, err = run(capsys, "frf", "--freq-hz", "20", "--plot", str(tmp_path / "a.png"))
    assert code in (1, 2) and "Permission denied" in one_line(err)


@pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("setpriv") is None,
    reason="needs root and setpriv to run as an unprivileged user (root ignores modes)",
)
def test_a_read_only_folder_fails_before_the_solve():
    # pytest's own temporary folders are private to root (0700): the unprivileged user
    # needs a folder it can reach
    tmp_path = Path(tempfile.mkdtemp(prefix="absorber-opt-ro-", dir="/tmp"))
    ro = tmp_path / "ro"
    ro.mkdir()
    study = write(tmp_path, "s.toml", SMALL)
    os.chmod(tmp_path, 0o755)
    os.chmod(ro, 0o555)
    os.chmod(study, 0o644)
    try:
        _run_unprivileged(tmp_path, ro, study)
    finally:
        os.chmod(ro, 0o755)
        shutil.rmtree(tmp_path, ignore_errors=True)


def _run_unprivileged(tmp_path: Path, ro: Path, study: Path) -> None:
    for argv in (
        ["design", str(study), "--export", str(ro / "out")],
        ["frf", "--freq-hz", "20", "--plot", str(ro / "a.png")],
        ["reproduce", "--out", str(ro / "rep"), "--only", "rotor"],
    ):
        r = subprocess.run(
            [
                "setpriv",
                "--reuid=65534",
                "--regid=65534",
                "--clear-groups",
                sys.executable,
                "-m",
                "absorber_opt",
                *argv,
            ],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env={
                **os.environ,
                "PYTHONPATH": str(REPO),
                "HOME": str(tmp_path),
                "MPLCONFIGDIR": str(tmp_path),
            },
        )
        if "ModuleNotFoundError" in r.stderr or "PermissionError" in r.stderr.split(":")[0]:
            pytest.skip("the unprivileged user cannot run this python and its packages")
        assert r.returncode == 2 and "not writable" in one_line(r.stderr), argv


def test_an_unexpected_exception_is_one_line_naming_command_and_class(capsys, monkeypatch):
    import absorber_opt.cli.modes as modes

    def boom(_args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(modes, "_run", boom)  # the parser is built per call: it sees this
    code, _, err = run(capsys, "modes")
    line = one_line(err)
    assert code == 1 and "absorber-opt modes" in line and "ZeroDivisionError" in line


# --------------------------------------------------------------------------- item 12
def test_dof_true_is_not_index_1(tmp_path, capsys):
    study = write(tmp_path, "s.toml", BEAM_HOST + "dof = true\n" + STUDY_REST)
    code, _, err = run(capsys, "design", str(study))
    assert code == 2 and "host.dof" in one_line(err) and "True" in err


def test_duplicate_and_time_columns_are_refused(tmp_path, capsys):
    t = np.arange(1500) / 500.0
    csv = write(
        tmp_path,
        "r.csv",
        "time_s,absorber1,absorber2,hub\n"
        + "".join(f"{a},{np.sin(40 * a)},{np.cos(80 * a)},{np.sin(125 * a)}\n" for a in t),
    )
    for cols, needle in (("absorber1,absorber1", "twice"), ("time_s,absorber1", "time")):
        code, _, err = run(capsys, "estimate-force", str(csv), "--rpm", "1200", "--columns", cols)
        assert code == 2 and "--columns" in one_line(err) and needle in err
    code, _, err = run(
        capsys, "monitor", str(csv), "--rpm", "1200", "--regime", "hover", "--signal", "time_s"
    )
    assert code == 2 and "time column" in one_line(err)


def test_empty_output_paths_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study = write(tmp_path, "s.toml", SMALL)
    for argv in (
        ["design", str(study), "--export", ""],
        ["frf", "--freq-hz", "20", "--plot", ""],
        ["reproduce", "--out", "", "--only", "rotor"],
        ["design", str(study), "--export", "."],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == "" and one_line(err), argv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_unknown_top_level_keys_of_a_design_are_refused(tmp_path):
    p = write_design(tmp_path / "d", None, ABSORBERS)[0]
    doc = json.loads(p.read_text())
    doc["absorber"] = doc["absorbers"]  # a typo beside the real key
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"design.json: absorber: unknown key"):
        read_design(p)


def test_a_study_named_twice_is_refused(tmp_path, capsys):
    code, _, err = run(capsys, "reproduce", "--out", str(tmp_path / "r"), "--only", "beam", "beam")
    assert code == 2 and "'beam' given twice" in one_line(err)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- checked first
def test_output_targets_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    import absorber_opt.design.study as study_module
    import absorber_opt.report as report

    def no_work(*_a, **_k):
        raise AssertionError("the work started before the output was checked")

    monkeypatch.setattr(study_module, "run", no_work)
    monkeypatch.setattr(report, "reproduce", no_work)
    busy = write(tmp_path, "busy", "a file")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.docx").write_text("never lose this")
    study = write(tmp_path, "s.toml", SMALL)
    for argv, needle in (
        (["design", str(study), "--export", str(busy)], "not a folder"),
        (["design", str(study), "--export", str(foreign)], "thesis.docx"),
        (["reproduce", "--out", str(busy), "--only", "rotor"], "not a folder"),
        (["frf", "--freq-hz", "20", "--plot", str(tmp_path / "no" / "a.png")], "does not exist"),
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2 and needle in one_line(err), argv
    assert (foreign / "thesis.docx").read_text() == "never lose this"


# --------------------------------------------------------------------------- issue 10
def test_report_files_follow_the_umask(tmp_path):
    from absorber_opt.report import Table

    old = os.umask(0o027)
    try:
        Table("t", "T", ("a",), ((1,),)).write(tmp_path)
        write_design(tmp_path / "d", None, ABSORBERS)
    finally:
        os.umask(old)
    for p in (tmp_path / "t.csv", tmp_path / "t.md", tmp_path / "d" / "design.json"):
        assert stat.S_IMODE(p.stat().st_mode) == 0o640, p
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o750


def test_frf_json_is_labelled_with_the_bare_structure_beside(tmp_path, capsys):
    d = write_design(tmp_path / "d", None, ABSORBERS)[0]
    code, out, _ = run(
        capsys, "frf", "--segments", "6", "--design", str(d), "--freq-hz", "15", "30", "--json"
    )
    r = json.loads(out)
    assert code == 0
    for key, absorbers in (("receptance_m_per_N", ABSORBERS), ("bare_receptance_m_per_N", [])):
        v = r[key]
        h = np.array(v["real"]) + 1j * np.array(v["imag"])
        np.testing.assert_allclose(h, _direct(absorbers, "w6", [15.0, 30.0]), rtol=1e-8)
        np.testing.assert_allclose(v["magnitude"], np.abs(h), rtol=1e-12)
        np.testing.assert_allclose(
            np.exp(1j * np.radians(v["phase_deg"])), h / np.abs(h), atol=1e-12
        )


def test_a_misspelt_key_is_named_beside_the_missing_one(tmp_path):
    p = write(tmp_path, "m.toml", "[excitation]\nrpmm = 1200.0\n")
    with pytest.raises(InputError) as info:
        load_toml(p).table("excitation").number("rpm")
    assert "excitation.rpm: missing required key" in str(info.value)
    assert "'excitation.rpmm'" in str(info.value)


def test_hosts_are_exported_without_an_invented_dof(tmp_path, capsys):
    study = write(tmp_path, "s.toml", SMALL)
    assert run(capsys, "design", str(study), "--export", str(tmp_path / "out"))[0] == 0
    d = read_design(tmp_path / "out" / "design.json")
    assert d.model is None and d.attachment_dof is None and d.host == Host(1.0, 4.0e4, 2.0)


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["frf", "--freq-hz", "20", "--plot"], "a.png"),
        (["frf", "--freq-hz", "20", "--netcdf"], "a.nc"),
        (
            ["frf-estimate", str(REPO / "studies" / "records" / "tail_boom_shaker_random.uff")]
            + ["--input", "force", "--uff"],
            "a.uff",
        ),
        (
            ["frf-estimate", str(REPO / "studies" / "records" / "tail_boom_shaker_random.uff")]
            + ["--input", "force", "--plot"],
            "b.png",
        ),
    ],
)
def test_an_output_file_absorber_opt_wrote_is_replaced(tmp_path, capsys, argv, name):
    if name.endswith(".nc"):
        pytest.importorskip("h5netcdf", reason="the xarray extra writes netCDF")
    target = tmp_path / name
    assert run(capsys, *argv, str(target))[0] == 0
    assert run(capsys, *argv, str(target))[0] == 0  # its own file: replaced, not refused
