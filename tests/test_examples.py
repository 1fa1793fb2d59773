"""The numbered examples of docs/examples run as a user runs them, and their numbers are right.

Each example is run as ``__main__`` in a fresh temporary folder (its files go there);
its variables are then checked against oracles written here: closed forms typed from the
papers, direct solves of ``(K - w^2 M + i w C) x = f`` of the assembled systems, and modal
superpositions of modes read here (pyuff) or identified (the example's own identification,
checked against the FE model the records were simulated on).
"""

from __future__ import annotations

import math
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"
TWO_PI = 2 * math.pi


def run_example(name: str, tmp_path: Path, monkeypatch, *args: str) -> dict:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [name, *args])
    return runpy.run_path(str(EXAMPLES / name), run_name="__main__")


def test_every_example_is_run_here():
    tested = {
        "ex01_den_hartog.py",
        "ex02_beam_two_absorbers.py",
        "ex03_robust_band.py",
        "ex04_export_and_read_back.py",
        "ex05_openmdao.py",
        "ex06_imported_structure.py",
        "ex07_identified_modes.py",
        "ex08_tmdi.py",
        "ex09_user_objective.py",
        "ex10_chatter.py",
        "ex11_footbridge.py",
        "ex12_mount_force.py",
    }
    assert {p.name for p in EXAMPLES.glob("ex*.py")} == tested


def host_amplification(host, absorbers, f_hz) -> np.ndarray:
    """|x_host| k / F of host + absorbers by direct solves of the (N+1)-DOF system."""
    n = len(absorbers) + 1
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[0, 0], C[0, 0], K[0, 0] = host.mass, host.damping, host.stiffness
    for j, a in enumerate(absorbers, 1):
        M[j, j] = a.mass
        for A, v in ((C, a.damping), (K, a.stiffness)):
            A[np.ix_([0, j], [0, j])] += v * np.array([[1, -1], [-1, 1]])
    return abs(direct(M, C, K, np.atleast_1d(f_hz), 0)) * host.stiffness


def direct(M, C, K, f_hz, i) -> np.ndarray:
    """x_i / F_i of (K - w^2 M + i w C) x = F e_i by direct solves, one per frequency (Hz)."""
    w = TWO_PI * np.asarray(f_hz, dtype=float)[:, None, None]
    b = np.zeros((len(w), len(M), 1))  # a stack of one-column matrices on numpy 1 and 2
    b[:, i] = 1.0
    return np.linalg.solve(K - w * w * M + 1j * w * C, b)[:, i, 0]


def direct_tip(mck, f_hz, dof) -> np.ndarray:
    """Tip receptance (m/N) of an assembled model by direct solves."""
    return direct(mck.M, mck.C, mck.K, f_hz, mck.dofs.index(dof))


def den_hartog_amplification(mu: float, f: float, zeta: float, g: np.ndarray) -> np.ndarray:
    """|X k/F| of an undamped host with one absorber (Den Hartog, Mechanical Vibrations,
    sec. 3.3), in the absorber's own damping ratio and g = omega / omega_host."""
    num = f * f - g * g + 2j * zeta * f * g
    den = (1 - g * g) * (f * f - g * g) - mu * f * f * g * g
    den = den + 2j * zeta * f * g * (1 - (1 + mu) * g * g)
    return np.abs(num / den)


def test_ex01_den_hartog(tmp_path, monkeypatch, capsys):
    g = run_example("ex01_den_hartog.py", tmp_path, monkeypatch)
    assert "IPOPT hinf" in capsys.readouterr().out
    mu = g["mu"]
    # Nishihara & Asami (2002), J. Vib. Acoust. 124, 576: the exact H-infinity optimum
    t = math.sqrt(4 + 3 * mu)
    peak = (16 + 9 * mu + 4 * t) / (3 * math.sqrt(mu * (2 + t) * (2 + 3 * t)))
    f_opt = (2 / (1 + mu)) * math.sqrt(
        2 * (16 + 23 * mu + 9 * mu**2 + 2 * (2 + mu) * t) / (3 * (64 + 80 * mu + 27 * mu**2))
    )
    assert g["sol"].objective == pytest.approx(peak, rel=1e-6)
    assert g["best"].tuning_hz == pytest.approx(10.0 * f_opt, rel=1e-4)
    # Den Hartog's design: above the exact optimum, which is above the fixed points
    g_ratio = np.linspace(0.2, 3.0, 400001)  # 2-30 Hz over the host's 10 Hz
    dh_peak = den_hartog_amplification(mu, g["tuning_ratio"], g["zeta"], g_ratio).max()
    assert g["den_hartog_peak"] == pytest.approx(dh_peak, rel=1e-6)
    assert math.sqrt(1 + 2 / mu) < peak < dh_peak


def test_ex02_beam_two_absorbers(tmp_path, monkeypatch):
    g = run_example("ex02_beam_two_absorbers.py", tmp_path, monkeypatch)
    sol, host = g["sol"], g["host"]
    # the objective is the sum of the amplifications at 20 and 40 Hz
    assert sol.objective == pytest.approx(
        host_amplification(host, sol.absorbers, [20.0, 40.0]).sum(), rel=1e-9
    )
    # the full beam with absorbers, against direct solves of the attached model
    attached = g["ao"].attach(g["beam"], sol.absorbers, g["tip"])
    np.testing.assert_allclose(
        g["with_absorbers"], direct_tip(attached, g["f_hz"], g["tip"]), rtol=1e-9
    )
    assert np.all(abs(g["with_absorbers"]) < 0.05 * abs(g["bare"]))


def test_ex03_robust_band(tmp_path, monkeypatch):
    g = run_example("ex03_robust_band.py", tmp_path, monkeypatch)
    host, designs = g["host"], g["designs"]
    assert g["band"] == pytest.approx((19.0, 21.0))
    grid = np.linspace(19.0, 21.0, 40001)
    peaks = {k: host_amplification(host, a, grid).max() for k, a in designs.items()}
    at_20 = {k: host_amplification(host, a, 20.0)[0] for k, a in designs.items()}
    for k, a in designs.items():  # the example's numbers are the true ones
        assert g["problems"]["hinf"].evaluate(a) == pytest.approx(peaks[k], rel=1e-6)
    # each design is the better one on its own objective
    assert peaks["hinf"] < 0.7 * peaks["drive"]
    assert at_20["drive"] < at_20["hinf"]


def test_ex04_export_and_read_back(tmp_path, monkeypatch):
    g = run_example("ex04_export_and_read_back.py", tmp_path, monkeypatch, "out")
    names = {"design.json", "design.toml", "design.csv", "design.bdf", "tip_receptance.png"}
    # (the marker an absorber_opt output folder carries is hidden)
    assert {p.name for p in (tmp_path / "out").iterdir() if not p.name.startswith(".")} == names
    fem, design = g["fem"], g["design"]
    attached = g["ao"].attach(fem, design.absorbers, g["tip"])
    f = g["f_hz"][::50]
    np.testing.assert_allclose(
        g["tuned"].response[0, ::50], direct_tip(attached, f, g["tip"]), rtol=1e-8
    )
    np.testing.assert_allclose(g["bare"].response[0, ::50], direct_tip(fem, f, g["tip"]), rtol=1e-8)


def test_ex05_openmdao(tmp_path, monkeypatch):
    pytest.importorskip("openmdao", reason="needs the openmdao extra: pip install -e '.[openmdao]'")
    g = run_example("ex05_openmdao.py", tmp_path, monkeypatch)
    assert list(tmp_path.iterdir()) == []  # no OpenMDAO report folders left behind
    for name, r in g["results"].items():
        assert r["partials_rel_error"] < 1e-6, name
        assert r["ipopt"].success
        assert r["objective"] == pytest.approx(r["ipopt"].objective, rel=1e-6), name
        np.testing.assert_allclose(r["values"], r["ipopt"].values, rtol=1e-6)
    # the 1-DOF optimum's objective is the true sum of the amplifications at 20 and 40 Hz
    r = g["results"]["beam_absorbers"]
    p = r["problem"]
    absorbers = p.absorbers_at([v.scaled(x) for v, x in zip(p.variables, r["values"], strict=True)])
    amp = host_amplification(p.host, absorbers, [20.0, 40.0]).sum()
    assert r["objective"] == pytest.approx(amp, rel=1e-9)


def test_ex08_tmdi_beats_the_tmd_of_its_mass_and_is_the_tmd_of_mu_plus_beta(tmp_path, monkeypatch):
    import absorber_opt as ao

    v = run_example("ex08_tmdi.py", tmp_path, monkeypatch)
    a, beta = v["a"], v["beta"]
    assert a.device == "tmdi" and beta == pytest.approx(0.5, rel=1e-6)  # at its bound
    assert v["tmdi"].objective == pytest.approx(v["twin"].objective, rel=1e-8)
    assert v["rows"]["tmdi"]["peak"] < 0.5 * v["rows"]["tmd"]["peak"]
    # the hub receptance at the TMDI's peak by a direct solve of the FE tail boom with the
    # absorber as its own dof: inertia m + b (the grounded inerter), spring and damper
    mck = ao.assemble(ao.load_model("tail_boom"))
    n, q = len(mck.M), list(mck.dofs).index("n24.uy")
    M, C, K = (np.zeros((n + 1, n + 1)) for _ in range(3))
    dense = (np.asarray(x.todense() if hasattr(x, "todense") else x) for x in (mck.M, mck.C, mck.K))
    M[:n, :n], C[:n, :n], K[:n, :n] = dense
    M[n, n] = a.mass + a.inertance
    for A, val in ((C, a.damping), (K, a.stiffness)):
        A[np.ix_([q, n], [q, n])] += val * np.array([[1, -1], [-1, 1]])
    f = v["rows"]["tmdi"]["f_peak"]
    x = direct(M, C, K, [f], q)[0]
    assert abs(x) == pytest.approx(v["rows"]["tmdi"]["peak"], rel=1e-5)


def band_peak(fun, lo: float, hi: float, n: int = 19997) -> float:
    """Largest value of ``fun(f_hz)`` on [lo, hi]: a grid, then a bounded Brent search
    around each grid maximum. (The count's odd spacing keeps the grid off the undamped
    modes' own frequencies, where a superposition divides by zero.)"""
    import scipy.optimize

    f = np.linspace(lo, hi, n)
    y = fun(f)
    best = float(y.max())
    for i in np.flatnonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])) + 1:
        r = scipy.optimize.minimize_scalar(
            lambda x: -float(fun(np.array([x]))[0]),
            bounds=(f[i - 1], f[i + 1]),
            method="bounded",
            options={"xatol": 1e-10 * f[i]},
        )
        best = max(best, -r.fun)
    return best


def absorber_stiffness(f_hz, m: float, k: float, c: float) -> np.ndarray:
    """Force per unit attachment displacement of an absorber on a moving point, N/m."""
    w = TWO_PI * np.asarray(f_hz)
    s = k + 1j * w * c
    return w * w * m * s / (s - w * w * m)


def modal_point(freqs, zetas, phi, f_hz, absorbers=()) -> np.ndarray:
    """x_p / F_p (m/N) at one point by modal superposition, absorbers on that point:
    ``H = sum phi_r^2 / (w_r^2 - w^2 + 2 i z_r w_r w)``, ``x = H F / (1 - H sum D)``."""
    w = TWO_PI * np.asarray(f_hz)[:, None]
    wr = TWO_PI * np.asarray(freqs)[None, :]
    H = np.sum(np.asarray(phi) ** 2 / (wr**2 - w**2 + 2j * np.asarray(zetas) * wr * w), axis=1)
    D = sum(absorber_stiffness(f_hz, a.mass, a.stiffness, a.damping) for a in absorbers)
    return H / (1 - H * D)


def test_ex06_imported_structure(tmp_path, monkeypatch):
    import pyuff
    import scipy.optimize

    g = run_example("ex06_imported_structure.py", tmp_path, monkeypatch)
    # the modes as pyuff reads the UFF file: frequency, damping, tip lateral shape (node
    # 11, component 2; modal mass 1: the file's shapes are mass-normalised)
    path = EXAMPLES.parents[1] / "models" / "nastran" / "beam_modes" / "beam_modes_modes.uff"
    sets = [s for s in pyuff.UFF(str(path)).read_sets() if s["type"] == 55]
    freqs = np.array([s["freq"] for s in sets])
    zetas = np.array([s["modal_damp_vis"] for s in sets])
    phi = np.array([s["r2"][list(s["node_nums"]).index(11)] for s in sets])
    phi = phi / np.sqrt([s["modal_m"] for s in sets])
    pair = np.isclose(freqs, freqs[0], rtol=1e-6)  # the first bending pair, both planes
    m_ref = 1 / np.sum(phi[pair] ** 2)
    k_ref = (TWO_PI * freqs[0]) ** 2 * m_ref
    host = g["host"]
    assert host.n_modes == len(sets) == 10 and not host.residual.any()
    assert host.reference_mass == pytest.approx(m_ref, rel=1e-9)

    def peak(absorbers, keep=slice(None)) -> float:
        def amplification(f):
            return abs(modal_point(freqs[keep], zetas[keep], phi[keep], f, absorbers)) * k_ref

        return band_peak(amplification, *g["band"])

    sol, one = g["sol"], g["one_sol"]
    assert sol.objective == pytest.approx(peak(sol.absorbers), rel=1e-6)
    assert one.objective == pytest.approx(peak(one.absorbers, pair), rel=1e-6)
    assert g["on_all_modes"] == pytest.approx(peak(one.absorbers), rel=1e-6)
    # the all-modes design is the optimum of the superposition: Nelder-Mead over (tuning,
    # damping ratio) from the 1-DOF design finds no lower peak
    (a,) = sol.absorbers

    def J(v):
        w = TWO_PI * v[0]
        return peak([g["ao"].Absorber(a.mass, w * w * a.mass, 2 * v[1] * w * a.mass)])

    b = one.absorbers[0]
    start = [b.tuning_hz, b.damping_ratio]
    nm = scipy.optimize.minimize(
        J, start, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-12}
    )
    assert sol.objective == pytest.approx(nm.fun, rel=1e-6)
    assert sol.objective <= nm.fun * (1 + 1e-9) and sol.objective < g["on_all_modes"]


@pytest.mark.lab
def test_ex07_identified_modes(tmp_path, monkeypatch):
    import scipy.linalg

    from absorber_opt.structures import load_structure
    from absorber_opt.structures.tail_boom import tail_boom_mck

    g = run_example("ex07_identified_modes.py", tmp_path, monkeypatch)
    ident, sol = g["ident"], g["sol"]
    # the truth: the FE tail boom the records were simulated on (studies/make_sample_records.py)
    mck = tail_boom_mck(load_structure("tail_boom"))
    hub = mck.dofs.index("n24.uy")
    w2, V = scipy.linalg.eigh(mck.K, mck.M)
    lateral = np.sqrt(w2[np.abs(V[hub]) > 1e-3 * np.abs(V).max()]) / TWO_PI
    for f in ident.frequencies_hz:  # each identified mode is one of the FE's, to 0.5 %
        assert np.min(np.abs(lateral / f - 1)) < 0.005
    # the objective: modal superposition of the identified modes at the hub
    p = ident.points.index("n24")
    fr, zr, phi = ident.frequencies_hz, ident.damping_ratios, ident.shapes[p]
    k_ref = (TWO_PI * fr[0]) ** 2 / phi[0] ** 2
    band = g["band"]

    def predicted(absorbers):
        return band_peak(lambda f: abs(modal_point(fr, zr, phi, f, absorbers)) * k_ref, *band)

    assert sol.objective == pytest.approx(predicted(sol.absorbers), rel=1e-6)
    assert g["bare"] == pytest.approx(predicted([]), rel=1e-6)

    # and on the FE boom with the absorber attached (direct solves): within 5 % of it
    (a,) = sol.absorbers
    n = mck.n
    M, C, K = (np.zeros((n + 1, n + 1)) for _ in range(3))
    M[:n, :n], C[:n, :n], K[:n, :n] = mck.M, mck.C, mck.K
    M[n, n] = a.mass
    for A, v in ((C, a.damping), (K, a.stiffness)):
        A[np.ix_([hub, n], [hub, n])] += v * np.array([[1, -1], [-1, 1]])
    grid = np.linspace(*band, 801)
    fe_peak = np.abs(direct(M, C, K, grid, hub)).max() * k_ref
    assert fe_peak == pytest.approx(sol.objective, rel=0.05)
    fe_bare = np.abs(direct(mck.M, mck.C, mck.K, grid, hub)).max() * k_ref
    assert fe_peak < 0.4 * fe_bare


def footbridge_peak_acceleration(mass, k, c, tmd, force_N, band) -> float:
    """Peak deck acceleration (m/s^2) over the band under a harmonic force: the 2-DOF
    (or bare 1-DOF) system solved directly on a fine grid, the peak refined by Brent."""
    import scipy.optimize

    n = 1 if tmd is None else 2
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    M[0, 0], C[0, 0], K[0, 0] = mass, c, k
    if tmd is not None:
        m_a, k_a, c_a = tmd
        M[1, 1] = m_a
        K[np.ix_([0, 1], [0, 1])] += k_a * np.array([[1, -1], [-1, 1]])
        C[np.ix_([0, 1], [0, 1])] += c_a * np.array([[1, -1], [-1, 1]])

    def acc(f):
        return np.abs(direct(M, C, K, np.atleast_1d(f), 0)) * (TWO_PI * np.atleast_1d(f)) ** 2

    grid = np.linspace(*band, 4001)
    i = int(np.argmax(acc(grid)))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    r = scipy.optimize.minimize_scalar(
        lambda f: -acc(f)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    )
    return max(-r.fun, float(acc(grid).max())) * force_N


def test_ex11_footbridge(tmp_path, monkeypatch, capsys):
    import json

    import scipy.optimize

    from absorber_opt.cli import main

    g = run_example("ex11_footbridge.py", tmp_path, monkeypatch)
    assert "peak acceleration" in capsys.readouterr().out
    m, f_n, zeta, force, band, mu = 20_000.0, 2.0, 0.005, 280.0, (1.6, 2.4), 0.02
    k = m * (TWO_PI * f_n) ** 2
    c = 2 * zeta * math.sqrt(k * m)

    def peak(tmd):
        return footbridge_peak_acceleration(m, k, c, tmd, force, band)

    # the bare span at resonance: F / (2 zeta sqrt(1 - zeta^2) m), the 1-DOF peak
    bare = force / (2 * zeta * math.sqrt(1 - zeta**2) * m)
    assert g["peak"]["bare span"] == pytest.approx(bare, rel=1e-9)
    for name in ("displacement-optimal", "acceleration-optimal"):
        (a,) = g["designs"][name]
        assert a.mass == pytest.approx(mu * m)
        assert g["peak"][name] == pytest.approx(peak((a.mass, a.stiffness, a.damping)), rel=1e-7)

    # the acceleration optimum, found here by Nelder-Mead on the direct solve from the
    # displacement-optimal design: the example's is as low, and lower than that one's
    m_a = mu * m

    def tmd(x):
        w = TWO_PI * x[0]
        return m_a, m_a * w * w, 2 * x[1] * m_a * w

    dh = g["designs"]["displacement-optimal"][0]
    res = scipy.optimize.minimize(
        lambda x: peak(tmd(x)),
        [dh.tuning_hz, dh.damping_ratio],
        method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 2000},
    )
    best = g["peak"]["acceleration-optimal"]
    assert best == pytest.approx(res.fun, rel=1e-4) and best <= res.fun * (1 + 1e-6)
    assert best < 0.95 * g["peak"]["displacement-optimal"]

    # the shipped study says the same through the design command (objective x F / m)
    study = EXAMPLES.parents[1] / "studies" / "footbridge_acceleration.toml"
    assert main(["design", str(study), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for s in out["solutions"].values():
        a = s["absorbers"][0]
        design = (a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"])
        assert s["objective"] * force / m == pytest.approx(peak(design), rel=1e-6)
        assert s["objective"] * force / m == pytest.approx(best, rel=1e-4)

    # the random crowd force: the acceleration mean square is quad's of |(w/w_n)^2 X k|^2
    # (S = 1 N^2/Hz over the pace band), and the design beats Den Hartog's on it
    from scipy import integrate

    wn = math.sqrt(k / m)

    def mean_square(tmd):
        ma, ka, ca = tmd

        def f(w):
            y = ka + 1j * ca * w
            d_a = y - ma * w * w
            h = d_a / ((k - m * w * w + 1j * c * w + y) * d_a - y * y)
            return abs(h * k * (w / wn) ** 2) ** 2

        cuts = [TWO_PI * x for x in (1.6, 1.8, 2.0, 2.2, 2.4)]
        parts = [
            integrate.quad(f, a, b, epsabs=0, epsrel=1e-12, limit=400)[0]
            for a, b in zip(cuts[:-1], cuts[1:], strict=True)
        ]
        return sum(parts) / wn

    (r,) = g["sol"].absorbers
    assert g["sol"].objective == pytest.approx(mean_square((r.mass, r.stiffness, r.damping)), 1e-8)
    assert g["sol"].objective < mean_square((dh.mass, dh.stiffness, dh.damping))


def mount_and_hub(absorbers, f_hz) -> tuple[np.ndarray, np.ndarray]:
    """ex12's gearbox (60 kg) on its mount (4e6 N/m) and hub (20 kg, shaft 8e6 N/m),
    C = 2e-4 K, absorbers on the gearbox, 1 N at the hub: the mount's force (N) and the
    hub's displacement (m) by direct solves of the coupled M, C, K written here."""
    n = 2 + len(absorbers)
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    M[0, 0], M[1, 1] = 60.0, 20.0
    K[:2, :2] = [[1.2e7, -8.0e6], [-8.0e6, 8.0e6]]
    C[:2, :2] = 2.0e-4 * K[:2, :2]
    for j, a in enumerate(absorbers, 2):
        M[j, j] = a.mass
        for A, v in ((C, a.damping), (K, a.stiffness)):
            A[np.ix_([0, j], [0, j])] += v * np.array([[1, -1], [-1, 1]])
    w = TWO_PI * np.atleast_1d(np.asarray(f_hz, float))[:, None, None]
    b = np.zeros((w.shape[0], n, 1))
    b[:, 1] = 1.0
    x = np.linalg.solve(K - w * w * M + 1j * w * C, b)[:, :, 0]
    return (4.0e6 + 1j * w[:, 0, 0] * 800.0) * x[:, 0], x[:, 1]


def test_ex12_mount_force(tmp_path, monkeypatch, capsys):
    import scipy.optimize

    g = run_example("ex12_mount_force.py", tmp_path, monkeypatch)
    assert "lowers it by" in capsys.readouterr().out
    # the first mode of the 2-dof chain, and the modal mass at the gearbox, written here
    import scipy.linalg

    lam, phi = scipy.linalg.eigh(
        np.array([[1.2e7, -8.0e6], [-8.0e6, 8.0e6]]), np.diag([60.0, 20.0])
    )
    f1 = math.sqrt(lam[0]) / TWO_PI
    shape = phi[:, 0]  # mass-normalised by eigh
    k_ref = (TWO_PI * f1) ** 2 / shape[0] ** 2
    band = (0.5 * f1, 1.5 * f1)

    def peak(absorbers, which):
        def curve(f):
            force, hub = mount_and_hub(absorbers, f)
            return np.abs(force) if which == "mount" else np.abs(hub) * k_ref

        f = np.linspace(*band, 4001)
        y = curve(f)
        j = int(np.argmax(y))
        r = scipy.optimize.minimize_scalar(
            lambda x: -curve(x)[0],
            bounds=(f[max(j - 1, 0)], f[min(j + 1, 4000)]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        return max(-r.fun, y.max())

    assert g["bare"]["mount"] == pytest.approx(peak([], "mount"), rel=1e-6)
    assert g["bare"]["hub"] == pytest.approx(peak([], "hub"), rel=1e-6)
    for what, sol in g["designs"].items():
        assert sol.absorbers[0].mass == pytest.approx(0.05 / shape[0] ** 2)
        for judged in ("hub", "mount"):
            assert g["table"][what, judged] == pytest.approx(peak(sol.absorbers, judged), rel=1e-6)
    # each design is the better one by its own measure
    assert g["table"]["mount", "mount"] < g["table"]["hub", "mount"]
    assert g["table"]["hub", "hub"] < g["table"]["mount", "hub"]
