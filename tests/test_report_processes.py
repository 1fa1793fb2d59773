"""Process handling of the report: workers die with the parent, Ctrl-C stops promptly.

Oracles are the operating system's own view: whether a process id still names a live
process (``/proc/<pid>/status``), the exit status, and what is left on disk.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")

SLOW = """
import os, time
from pathlib import Path

def run(out_dir):
    (Path(os.environ["PID_DIR"]) / f"{__name__}.{os.getpid()}").write_text("")
    (out_dir / "half.csv").write_text("half-written")
    time.sleep(120)
"""

# the CLI, with the case's study list replaced by the fake studies
DRIVER = """
import sys
import absorber_opt.report as report
report.available_studies = lambda case=None: ["fake.slow_a", "fake.slow_b", "fake.slow_c"]
from absorber_opt.cli import main
sys.exit(main(["reproduce", "--out", sys.argv[1], "--jobs", "2",
               "--only", "fake.slow_a", "fake.slow_b", "fake.slow_c"]))
"""


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return "State:\tZ" not in status  # a zombie has ended


@pytest.fixture
def driver(tmp_path):
    pkg = tmp_path / "fake"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("slow_a", "slow_b", "slow_c"):
        (pkg / f"{name}.py").write_text(textwrap.dedent(SLOW))
    pids = tmp_path / "pids"
    pids.mkdir()
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PID_DIR": str(pids), "PYTHONPATH": f"{root}{os.pathsep}{tmp_path}"}
    out = tmp_path / "report"

    def start() -> tuple[subprocess.Popen, list[int]]:
        proc = subprocess.Popen(
            [sys.executable, str(script), str(out)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 60
        while len(list(pids.iterdir())) < 2:  # both workers are inside a study
            if time.monotonic() > deadline or proc.poll() is not None:
                proc.kill()
                pytest.fail(f"workers never started: {proc.communicate()}")
            time.sleep(0.1)
        return proc, [int(p.name.rsplit(".", 1)[1]) for p in pids.iterdir()]

    return start, out


def _wait_gone(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.1)
    return alive


def test_workers_die_when_the_parent_is_killed(driver):
    start, out = driver
    proc, workers = start()
    assert all(_alive(p) for p in workers) and proc.pid not in workers
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    alive = _wait_gone(workers, 5.0)
    for p in alive:  # do not leak them from the test either
        os.kill(p, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived the killed parent"


def test_ctrl_c_stops_promptly_and_leaves_nothing(driver):
    start, out = driver
    proc, workers = start()
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("Ctrl-C did not stop reproduce within 10 s")
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert not _wait_gone(workers, 5.0)
    assert not out.exists(), f"left behind: {list(out.rglob('*'))}"


def test_ctrl_c_ends_the_process_even_when_stopping_hangs(tmp_path, driver):
    """The bound on a Ctrl-C (report.CTRL_C_EXIT_S): with the pool's stop made to hang
    (here a 60 s sleep), the process still ends with 130 within 10 s, its workers with it
    (they die with their parent)."""
    start, _ = driver
    (tmp_path / "driver.py").write_text(  # the fixture's driver, its pool's stop hung
        "import time\nimport absorber_opt.report as report\n"
        "report._stop_pool = lambda pool: time.sleep(60)\n" + DRIVER
    )
    proc, workers = start()
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("Ctrl-C with a hung stop did not end reproduce within 10 s")
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130
    assert not _wait_gone(workers, 5.0)
