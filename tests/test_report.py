"""The report: studies run, failures are reported without stopping the others, one HTML file."""

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from absorber_opt.report import available_studies, reproduce

FAKE = """
from pathlib import Path
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from absorber_opt.report import Discrepancy, Figure, StudyResult, Table

def run(out_dir: Path) -> StudyResult:
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("Frequency (Hz)")
    fig.savefig(out_dir / "line.png")
    plt.close(fig)
    t = Table("t1", "A table", ("mode", "thesis (Hz)", "ours (Hz)"), ((1, 21.3, 21.4),), "2.1-2")
    d = Discrepancy("Factor two", "alpha = 1.9", "alpha = 3.8", "eq. A.3-11")
    return StudyResult("fake", "Fake study", [Figure("line.png", "A line", "Fig. 0")], [t], [d])
"""
BROKEN = """
def run(out_dir):
    raise ValueError("deliberately broken")
"""


@pytest.fixture
def fake_studies(tmp_path, monkeypatch):
    pkg = tmp_path / "fakestudies"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "good.py").write_text(textwrap.dedent(FAKE))
    (pkg / "broken.py").write_text(BROKEN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return ["fakestudies.broken", "fakestudies.good"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_failure_reported_and_others_run(tmp_path, fake_studies, jobs):
    out = tmp_path / "out"
    lines: list[str] = []
    runs = reproduce(out, fake_studies, jobs=jobs, progress=lines.append)
    assert [r.ok for r in runs] == [False, True]
    assert "deliberately broken" in runs[0].error
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page  # figures embedded: one self-contained file
    assert "Where the toolkit departs from the thesis" in page and "Factor two" in page
    assert "deliberately broken" in page
    assert (out / "fakestudies.good" / "t1.csv").read_text().startswith("mode,")
    assert any("FAILED" in s for s in lines) and any("ok" in s for s in lines)
    assert not [p for p in out.iterdir() if p.name.startswith(".partial")]


def test_every_shipped_study_is_listed():
    names = available_studies()
    assert names == sorted(set(names), key=names.index)  # no duplicates
    for n in names:
        assert (Path(__file__).parents[1] / "studies" / "thesis_case" / f"{n}.py").is_file()


def test_cli_unknown_study_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "reproduce", "--out", str(tmp_path), "--only", "x"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "unknown study" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian chromium not installed")
def test_report_renders_in_headless_chromium(tmp_path, fake_studies):
    out = tmp_path / "out"
    reproduce(out, fake_studies[1:], jobs=1)
    script = Path(__file__).parents[1] / "tools" / "screenshot_report.sh"
    shot = tmp_path / "shot.png"
    subprocess.run(["bash", str(script), str(out / "report.html"), str(shot)], check=True)
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
