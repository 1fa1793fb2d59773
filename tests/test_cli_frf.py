"""``absorber-opt frf``: the receptance it prints against an independent direct solve."""

from __future__ import annotations

import json

import numpy as np
import pytest

from absorber_opt.cli import main
from absorber_opt.design.absorber import Absorber
from absorber_opt.io.export import write_design
from absorber_opt.structures import load_structure
from absorber_opt.structures.assemble import assemble

ABSORBERS = (Absorber(0.2248, 3549.9, 0.2825), Absorber(0.2804, 17703.0, 0.7048))


def run_json(capsys, *argv) -> dict:
    assert main(["frf", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def direct_tip(mck, freqs, absorbers=(), drive: str | None = None) -> np.ndarray:
    """Independent oracle: augment the matrices by hand, one dense solve per frequency; the
    absorbers at the attachment dof, force and response at ``drive`` (default the same)."""
    n, p = mck.n, len(absorbers)
    t = mck.index(mck.attachment_dof)
    d = t if drive is None else mck.index(drive)
    M, C, K = (np.zeros((n + p, n + p)) for _ in range(3))
    M[:n, :n], C[:n, :n], K[:n, :n] = mck.M, mck.C, mck.K
    for j, a in enumerate(absorbers):
        i = n + j
        M[i, i] = a.mass
        K[[t, i], [t, i]] += a.stiffness
        K[t, i] = K[i, t] = -a.stiffness
        C[[t, i], [t, i]] += a.damping
        C[t, i] = C[i, t] = -a.damping
    e = np.zeros(n + p)
    e[d] = 1.0
    out = []
    for f in freqs:
        w = 2 * np.pi * f
        out.append(np.linalg.solve(K - w * w * M + 1j * w * C, e)[d])
    return np.array(out)


def as_complex(r: dict) -> np.ndarray:
    return np.array(r["real"]) + 1j * np.array(r["imag"])


def test_default_beam_tip_receptance(capsys):
    freqs = [5.0, 20.0, 21.3, 40.0, 90.0]
    out = run_json(capsys, "--freq-hz", *map(str, freqs))
    assert out["frequencies_hz"] == freqs and out["dof"] == "w10" and out["method"] == "lumped"
    mck = assemble(load_structure(), "lumped", 10)
    h = as_complex(out["receptance_m_per_N"])
    np.testing.assert_allclose(h, direct_tip(mck, freqs), rtol=1e-9)


def test_design_attached_at_tip(capsys, tmp_path):
    write_design(tmp_path, None, ABSORBERS, {"source": "thesis §4.2.4.1"})
    out = run_json(
        capsys, "--design", str(tmp_path / "design.json"), "--freq-range", "5", "60", "12"
    )
    freqs = np.linspace(5, 60, 12)
    assert np.allclose(out["frequencies_hz"], freqs) and out["absorbers"] == 2
    mck = assemble(load_structure(), "lumped", 10)
    h = as_complex(out["receptance_m_per_N"])
    np.testing.assert_allclose(h, direct_tip(mck, freqs, ABSORBERS), rtol=1e-9)


def test_driving_point_elsewhere(capsys, tmp_path):
    """``--dof``: the force and the response at another dof, the absorbers where the design
    put them (the tip)."""
    write_design(tmp_path, None, ABSORBERS, {"source": "thesis §4.2.4.1"})
    freqs = [12.0, 20.0, 40.0]
    args = ("--design", str(tmp_path / "design.json"), "--dof", "w5", "--freq-hz", "12", "20", "40")
    out = run_json(capsys, *args)
    assert out["dof"] == "w5" and out["attachment_dof"] == "w10"
    mck = assemble(load_structure(), "lumped", 10)
    h = as_complex(out["receptance_m_per_N"])
    np.testing.assert_allclose(h, direct_tip(mck, freqs, ABSORBERS, drive="w5"), rtol=1e-9)
    assert np.max(np.abs(h / direct_tip(mck, freqs, ABSORBERS) - 1)) > 1e-2  # not the tip's
    assert main(["frf", "--dof", "w99", "--freq-hz", "20"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--dof: 'w99' is not a dof of test_beam" in err


def test_fem_method_and_plot(capsys, tmp_path):
    png = tmp_path / "frf.png"
    out = run_json(
        capsys, "--method", "fem", "--segments", "6", "--freq-hz", "12", "33", "--plot", str(png)
    )
    mck = assemble(load_structure(), "fem", 6)
    np.testing.assert_allclose(
        as_complex(out["receptance_m_per_N"]), direct_tip(mck, [12, 33]), rtol=1e-9
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["frf.png"]  # no temporary left behind


def test_text_output(capsys):
    assert main(["frf", "--freq-hz", "20"]) == 0
    text = capsys.readouterr().out
    assert "w10" in text and "m/N" in text


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--freq-hz", "0"], "--freq-hz"),
        (["--freq-hz", "-3"], "--freq-hz"),
        (["--freq-hz", "nan"], "--freq-hz"),
        (["--freq-hz", "inf"], "--freq-hz"),
        (["--freq-hz", "ten"], "'ten'"),
        (["--freq-range", "10", "5", "4"], "--freq-range"),
        (["--freq-range", "1", "5", "x"], "--freq-range"),
        (["--method", "spline", "--freq-hz", "1"], "--method"),
        (["--segments", "0", "--freq-hz", "1"], "--segments"),
        ([], "--freq"),
    ],
)
def test_bad_arguments_refused(capsys, argv, needle):
    try:
        code = main(["frf", *argv])
    except SystemExit as exc:  # argparse's own refusals (choices, missing group)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and err.count("\n") == 1


def test_bad_design_files_refused(capsys, tmp_path):
    not_json = tmp_path / "notes.json"
    not_json.write_text("hello")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"frequencies_hz": [1, 2]}))
    for path in (not_json, other, tmp_path / "missing.json"):
        assert main(["frf", "--design", str(path), "--freq-hz", "20"]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and err.count("\n") == 1
