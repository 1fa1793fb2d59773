"""Modal studies on imported modes and hinf over several load cases, against oracles
written here.

Oracles, none of them the toolkit's own output:
- the modes as pyuff reads the UFF file (``pyuff.UFF(path).read_sets()``), or as
  pyNastran reads the OP2 (eigenvalue table, generalised masses, in-lbf-s to SI here):
  frequencies and shapes per node and component, the reference mass ``1 / sum phi_p^2``
  over the lowest mode moving the point and its equal-frequency partners;
- a direct solve of the modal equations with each absorber as its own degree of freedom
  (modal coordinates ``q`` and absorber displacements ``y`` as unknowns), or of the 3-DOF
  chain's M, C, K with the absorbers added;
- the hinf value as the largest of a 20,000-point grid over the band and a bounded Brent
  refinement around each grid maximum;
- the optimum as a differential evolution with a Nelder-Mead polish on host receptances
  of a 4000-point grid, the absorber coupled by its dynamic stiffness and each grid
  maximum refined by a parabola, then valued as above;
- for the CLI: the exit status, the stderr lines and the JSON statuses the study files
  promise, and the one-mode host's share of the response computed from pyuff's modes.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import pyuff  # noqa: E402  (a dependency)
import scipy.linalg
import scipy.optimize

import absorber_opt as ao

REPO = Path(__file__).resolve().parents[1]
# pyuff's sample files sit in ../shared/data beside the repository (or beside the folder of
# git worktrees that holds it)
_SHARED = [p / "shared" / "data" / "uff" for p in Path(__file__).resolve().parents[2:4]]
UFF_DIR = next((p for p in _SHARED if p.is_dir()), _SHARED[0])
UFF55 = UFF_DIR / "uff55_translation.uff"
BEAM_UFF = REPO / "models" / "nastran" / "beam_modes" / "beam_modes_modes.uff"
BEAM_OP2 = BEAM_UFF.with_name("beam_modes_m1.op2")
IN_M, LBF_N = 0.0254, 0.45359237 * 9.80665
SLINCH_KG = LBF_N / IN_M  # kg in one lbf s^2 / in
needs_uff55 = pytest.mark.skipif(not UFF55.is_file(), reason=f"test data not found at {UFF55}")
TWO_PI = 2.0 * math.pi
UFF55_DAMPING = (0.02, 0.03, 0.025)  # one per mode, distinct so that their order shows
COMPONENTS = ("T1", "T2", "T3", "R1", "R2", "R3")


# --------------------------------------------------------------------------- oracles
def pyuff_modes(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Frequencies (Hz, ascending) and mass-normalised shapes {"g4.T1": (n_modes,)} of a
    UFF file's dataset 55 blocks, as pyuff reads them (a modal mass of 0 means the shapes
    are already mass-normalised, as the model file states)."""
    sets = [s for s in pyuff.UFF(str(path)).read_sets() if s["type"] == 55]
    freqs = np.array([float(s["freq"]) for s in sets])
    shapes: dict[str, np.ndarray] = {}
    for r, s in enumerate(sets):
        scale = 1.0 / math.sqrt(s["modal_m"]) if s["modal_m"] > 0 else 1.0
        for j, node in enumerate(s["node_nums"]):
            for c in range(s["n_data_per_node"]):
                label = f"g{int(node)}.{COMPONENTS[c]}"
                shapes.setdefault(label, np.zeros(len(sets)))[r] = s[f"r{c + 1}"][j] * scale
    order = np.argsort(freqs, kind="stable")
    return freqs[order], {k: v[order] for k, v in shapes.items()}


def _pynastran_missing() -> str | None:
    if int(np.__version__.split(".")[0]) >= 2:
        return f"pyNastran 1.4.1 needs numpy<2 (numpy {np.__version__} here)"
    try:
        import pyNastran  # noqa: F401
    except ImportError:
        return "pyNastran not installed"
    return None


_no_pynastran = _pynastran_missing()


def op2_modes(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Frequencies (Hz) and mass-normalised SI shapes of an in-lbf-s OP2, as pyNastran
    reads it: ``sqrt(lambda) / 2 pi`` from the eigenvalue table, the eigenvectors divided
    by the square root of its generalised masses (lbf s^2/in), then by ``sqrt(kg per
    lbf s^2/in)`` (translations; rotations also by m per in)."""
    from pyNastran.op2.op2 import OP2

    op2 = OP2(debug=None)
    op2.read_op2(str(path), build_dataframe=False)
    (table,) = op2.eigenvalues.values()
    (vec,) = op2.eigenvectors.values()
    freqs = np.sqrt(np.asarray(table.eigenvalues, float)) / TWO_PI
    gm = np.asarray(table.generalized_mass, float)
    data = np.asarray(vec.data, float) / np.sqrt(gm)[:, None, None] / math.sqrt(SLINCH_KG)
    data[..., 3:] /= IN_M
    shapes = {}
    for j, (grid, kind) in enumerate(vec.node_gridtype):
        assert kind == 1  # GRID points only
        for c in range(6):
            shapes[f"g{int(grid)}.{COMPONENTS[c]}"] = data[:, j, c]
    return freqs, shapes


def first_resonance(freqs: np.ndarray, phi_p: np.ndarray) -> np.ndarray:
    """Mask of the lowest mode moving the point and the modes of its frequency (to 1e-6)."""
    moving = np.flatnonzero(np.abs(phi_p) > 1e-9 * np.max(np.abs(phi_p)))
    f0 = freqs[moving[0]]
    return np.abs(freqs - f0) <= 1e-6 * f0


def reference_mass(freqs: np.ndarray, phi_p: np.ndarray) -> float:
    """kg: ``1 / sum phi_p^2`` over :func:`first_resonance`."""
    return 1.0 / float(np.sum(phi_p[first_resonance(freqs, phi_p)] ** 2))


def absorber(m_ref: float, mass_ratio: float, damping_ratio: float, tuning_hz: float):
    """(mass kg, stiffness N/m, damping N s/m) of an absorber tuned to ``tuning_hz`` on a
    fixed base with its own damping ratio."""
    m = mass_ratio * m_ref
    w = TWO_PI * tuning_hz
    return m, m * w * w, 2.0 * damping_ratio * m * w


def modal_solve(freqs, zeta, phi, absorbers, at, forces, outputs, f_hz) -> np.ndarray:
    """Complex outputs (n_out, n_f), m: the modal equations with each absorber as its own
    dof, ``(w_r^2 - w^2 + 2 i zeta_r w_r w) q_r + sum_j phi_jr s_j (phi_j q - y_j) =
    phi_r F`` and ``-w^2 m_j y_j + s_j (y_j - phi_j q) = 0``, ``s_j = k_j + i w c_j``."""
    w = TWO_PI * np.atleast_1d(np.asarray(f_hz, float))
    wr = TWO_PI * np.asarray(freqs, float)
    n, na = len(wr), len(absorbers)
    A = np.zeros((len(w), n + na, n + na), complex)
    A[:, np.arange(n), np.arange(n)] = wr**2 - w[:, None] ** 2 + 2j * zeta * wr * w[:, None]
    for j, ((m, k, c), p) in enumerate(zip(absorbers, at, strict=True)):
        s = k + 1j * w * c
        v = phi[p]
        A[:, :n, :n] += s[:, None, None] * np.outer(v, v)
        A[:, :n, n + j] -= s[:, None] * v
        A[:, n + j, :n] -= s[:, None] * v
        A[:, n + j, n + j] += s - m * w * w
    b = np.zeros(n + na, complex)
    for d, F in forces.items():
        b[:n] += phi[d] * F
    z = np.linalg.solve(A, np.broadcast_to(b, (len(w), n + na))[..., None])[..., 0]
    return np.array([z[:, :n] @ phi[o] for o in outputs])


def chain_solve(M, C, K, absorbers, at, loads, outputs, f_hz) -> np.ndarray:
    """Complex outputs (n_loads, n_out, n_f), m, of an M, C, K model with each absorber as
    its own dof: one direct solve per frequency for all the load vectors ``loads``
    ({dof index: force N})."""
    n, p = len(M), len(absorbers)
    Mt, Ct, Kt = (np.zeros((n + p, n + p)) for _ in range(3))
    Mt[:n, :n], Ct[:n, :n], Kt[:n, :n] = M, C, K
    for j, ((m, k, c), q) in enumerate(zip(absorbers, at, strict=True)):
        i = n + j
        Mt[i, i] = m
        for mat, v in ((Kt, k), (Ct, c)):
            mat[i, i] += v
            mat[q, q] += v
            mat[i, q] -= v
            mat[q, i] -= v
    F = np.zeros((n + p, len(loads)), complex)
    for j, load in enumerate(loads):
        for q, v in load.items():
            F[q, j] += v
    w = TWO_PI * np.atleast_1d(np.asarray(f_hz, float))
    D = Kt[None] - (w**2)[:, None, None] * Mt[None] + 1j * w[:, None, None] * Ct[None]
    x = np.linalg.solve(D, np.broadcast_to(F, (len(w), n + p, len(loads))))
    return x[:, outputs, :].transpose(2, 1, 0)


def band_peak(curve, bands, n: int = 20000) -> float:
    """The largest value of ``curve(f_hz) -> (n_f,)`` over the bands: an ``n``-point grid,
    each interior grid maximum refined by bounded Brent between its neighbours."""
    best = -math.inf
    for lo, hi in bands:
        f = np.linspace(lo, hi, n)
        y = curve(f)
        best = max(best, float(y.max()))
        inner = np.flatnonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])) + 1
        for j in inner:
            r = scipy.optimize.minimize_scalar(
                lambda x: -float(curve(np.array([x]))[0]),
                bounds=(f[j - 1], f[j + 1]),
                method="bounded",
                options={"xatol": 1e-10 * hi},
            )
            best = max(best, -float(r.fun))
    return best


def grid_peak(y: np.ndarray, f: np.ndarray) -> float:
    """The largest of a sampled curve and of the parabolas through each interior grid
    maximum and its neighbours (uniform grid ``f``): the brute force's cheap evaluation."""
    inner = np.flatnonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[inner - 1], y[inner], y[inner + 1]
    curv = a - 2 * b + c
    top = b - np.where(curv < 0, (c - a) ** 2 / (8 * np.where(curv < 0, curv, -1.0)), 0.0)
    return float(max(y.max(), top.max(initial=-math.inf)))


def dynamic_stiffness(w, m, k, c):
    """N/m: the force a base-excited absorber puts on its attachment per unit
    displacement, ``w^2 m s / (s - m w^2)`` with ``s = k + i w c``, so that the structure
    moves as ``x = H (F + e_p D x_p)``."""
    s = k + 1j * w * c
    return w * w * m * s / (s - m * w * w)


def brute_force(objective, bounds, seed: int = 0):
    """(x, value): differential evolution, then Nelder-Mead (restarted once) from its best."""
    de = scipy.optimize.differential_evolution(
        objective, bounds, seed=seed, popsize=10, maxiter=60, tol=1e-12, polish=False
    )
    x = de.x
    for _ in range(2):
        nm = scipy.optimize.minimize(
            objective,
            x,
            method="Nelder-Mead",
            bounds=bounds,
            options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000},
        )
        x = nm.x
    return x, float(nm.fun)


def design(study: Path) -> tuple[subprocess.CompletedProcess, dict | None]:
    """``python -m absorber_opt design STUDY --json``: the process and its JSON, if any."""
    p = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(study), "--json"],
        capture_output=True,
        text=True,
        env=dict(os.environ),
        cwd=study.parent,
        timeout=300,
    )
    return p, (json.loads(p.stdout) if p.stdout.strip() else None)


# --------------------------------------------------------------------------- studies
def uff55_model(tmp_path: Path) -> Path:
    shutil.copy(UFF55, tmp_path / UFF55.name)
    model = tmp_path / "uff55_model.toml"
    model.write_text(
        f'[modes]\nfile = "{UFF55.name}"\nunits = "SI"\nmass_normalised = true\n'
        f'attachment_dof = "g4.T1"\n[damping]\nratios = {list(UFF55_DAMPING)}\n'
    )
    return model


def modal_study(
    tmp_path: Path,
    name: str,
    model: str,
    band,
    absorber_at: str,
    tuning,
    forces: str,
    outputs: str = "",
    host: str = "",
    extra: str = "",
    methods=("ipopt", "penalty"),
) -> Path:
    """A ``[host] kind = "modal"`` hinf study file with one absorber of mass ratio 0.05."""
    text = (
        f'[host]\nkind = "modal"\nmodel = "{model}"\nreference = "{absorber_at}"\n{host}'
        f'[objective]\nkind = "hinf"\nband_hz = {list(band)}\n'
        f'[[absorbers]]\nat = "{absorber_at}"\nmass_ratio = 0.05\n'
        f"damping_ratio = [0.01, 0.5]\ntuning_hz = {list(tuning)}\n"
        f"[[load_cases]]\nforces = [{forces}]\nfrequencies_hz = [{band[0]}]\n{outputs}"
        f"[solver]\nmethods = {json.dumps(list(methods))}\n{extra}"
    )
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def check_imported_design(
    study: Path, modes, zeta, at: str, forces: dict, outputs: dict, band, tuning
) -> None:
    """The CLI's hinf design of ``study`` against ``modes`` (frequencies, shapes) as read
    here: reported mass, objective (1e-9) and optimum (no worse than the brute force's,
    1e-6)."""
    freqs, phi = modes
    zeta = np.broadcast_to(np.asarray(zeta, float), freqs.shape)
    m_ref = reference_mass(freqs, phi[at])
    k_ref = (TWO_PI * freqs[0]) ** 2 * m_ref
    scale = max(abs(v) for v in forces.values())
    names, wo = list(outputs), np.array(list(outputs.values()))

    def curve(ab):
        def y(f):
            x = modal_solve(freqs, zeta, phi, [ab], [at], forces, names, f)
            return np.max(np.abs(x) * wo[:, None], axis=0) * k_ref / scale

        return y

    proc, out = design(study)
    assert proc.returncode == 0, proc.stderr
    assert "warning:" not in proc.stderr
    assert out["host"]["modes"] == pytest.approx(freqs, rel=1e-12)  # all the file's modes
    assert out["host"]["reference_mass_kg"] == pytest.approx(m_ref, rel=1e-12)

    # the brute force on the host receptances of a 4000-point grid, the absorber coupled
    # by its dynamic stiffness: x_p = H_pF / (1 - H_pp D), x_o = H_oF + H_op D x_p
    f = np.linspace(*band, 4000)
    w = TWO_PI * f
    wr = TWO_PI * freqs
    inv = 1.0 / (wr**2 - w[:, None] ** 2 + 2j * zeta * wr * w[:, None])
    load = sum(phi[d] * v for d, v in forces.items()) / scale
    h_pf, h_pp = inv @ (phi[at] * load), inv @ (phi[at] ** 2)
    h_of = np.array([inv @ (phi[o] * load) for o in names])
    h_op = np.array([inv @ (phi[o] * phi[at]) for o in names])

    def objective(v):
        D = dynamic_stiffness(w, *absorber(m_ref, 0.05, *v))
        x_o = h_of + h_op * D * (h_pf / (1.0 - h_pp * D))
        return grid_peak(np.max(np.abs(x_o) * wo[:, None], axis=0) * k_ref, f)

    x, _ = brute_force(objective, [(0.01, 0.5), tuple(tuning)])
    best = band_peak(curve(absorber(m_ref, 0.05, *x)), [band])
    for method, s in out["solutions"].items():
        assert s["success"], (method, s["status"])
        a = s["absorbers"][0]
        assert a["mass_kg"] == pytest.approx(0.05 * m_ref, rel=1e-12)
        ab = (a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"])
        assert s["objective"] == pytest.approx(band_peak(curve(ab), [band]), rel=1e-9), method
        assert s["objective"] <= best * (1 + 1e-6), method
    # the brute force is a real search: it finds the optimum too (it lands within 1e-8)
    assert best <= min(s["objective"] for s in out["solutions"].values()) * (1 + 1e-6)


@needs_uff55
def test_hinf_on_all_the_uff_modes_at_the_drive_point(tmp_path):
    model = uff55_model(tmp_path)
    band, tuning = (5.0, 12.9), (5.0, 15.0)
    study = modal_study(
        tmp_path,
        "drive_point",
        model.name,
        band,
        "g4.T1",
        tuning,
        '{dof = "g4.T1", amplitude_N = 1.0}',
    )
    check_imported_design(
        study,
        pyuff_modes(UFF55),
        UFF55_DAMPING,
        "g4.T1",
        {"g4.T1": 1.0},
        {"g4.T1": 1.0},
        band,
        tuning,
    )


@needs_uff55
def test_hinf_on_the_uff_modes_with_the_output_elsewhere(tmp_path):
    """A weighted output at another node and a force of 2.5 N at 40 degrees: the response
    is normalised by the case's force, so only the weight scales it."""
    model = uff55_model(tmp_path)
    band, tuning = (5.0, 12.9), (5.0, 15.0)
    force = 2.5 * complex(math.cos(math.radians(40.0)), math.sin(math.radians(40.0)))
    study = modal_study(
        tmp_path,
        "elsewhere",
        model.name,
        band,
        "g4.T1",
        tuning,
        '{dof = "g4.T1", amplitude_N = 2.5, phase_deg = 40.0}',
        outputs='[[outputs]]\ndof = "g1.T1"\nweight = 2.0\n',
    )
    check_imported_design(
        study,
        pyuff_modes(UFF55),
        UFF55_DAMPING,
        "g4.T1",
        {"g4.T1": force},
        {"g1.T1": 2.0},
        band,
        tuning,
    )


@pytest.mark.parametrize(
    "source",
    [
        "uff",
        pytest.param(
            "op2", marks=pytest.mark.skipif(_no_pynastran is not None, reason=str(_no_pynastran))
        ),
    ],
)
def test_hinf_on_the_beam_modes(tmp_path, source):
    """The imported NASTRAN cantilever (undamped) on all its ten modes, the absorber at
    the tip, the first bending pair (456.66 Hz) in the band: as UFF (models/
    beam_modes_uff.toml, oracle pyuff's read) and as the OP2 itself (models/
    beam_modes.toml, oracle pyNastran's read)."""
    band, tuning = (300.0, 650.0), (300.0, 600.0)
    model = REPO / "models" / ("beam_modes_uff.toml" if source == "uff" else "beam_modes.toml")
    modes = pyuff_modes(BEAM_UFF) if source == "uff" else op2_modes(BEAM_OP2)
    study = modal_study(
        tmp_path, "beam", str(model), band, "g11.T2", tuning, '{dof = "g11.T2", amplitude_N = 1.0}'
    )
    check_imported_design(
        study, modes, 0.0, "g11.T2", {"g11.T2": 1.0}, {"g11.T2": 1.0}, band, tuning
    )


# --------------------------------------------------------------------------- 3 load cases
def test_hinf_over_three_load_cases_is_the_minimax_of_a_direct_solve():
    """A 3-DOF chain, one absorber at x3, three load cases (other points, phases and
    sizes) and two weighted outputs: hinf is the largest weighted peak over every case and
    output, each case per its largest force, and both methods find its minimax optimum."""
    from absorber_opt.design.modal_host import modal_host
    from absorber_opt.design.modal_problem import ModalDesignProblem
    from absorber_opt.model import MCK

    M = np.diag([1.0, 1.5, 0.8])
    K = np.array([[3e4, -1e4, 0.0], [-1e4, 2e4, -1e4], [0.0, -1e4, 1e4]])
    C = 2e-4 * K + 0.5 * M
    dofs = ("x1", "x2", "x3")
    # the largest response is the middle case's: neither the first nor the last decides
    cases = [
        {"x1": 1.0},
        {"x3": 1.0, "x1": 0.5 * complex(math.cos(math.pi / 3), math.sin(math.pi / 3))},
        {"x2": 2.0j},
    ]
    outputs = {"x3": 1.0, "x2": 0.5}
    band, tuning = (4.0, 15.0), (5.0, 12.0)

    prob = ModalDesignProblem(
        modal_host(MCK(M, C, K, dofs, (0.5, 2e-4), {}, "x3"), list(dofs), n_modes=3)
    )
    prob.add_absorber("x3", mass_ratio=0.05, damping_ratio=(0.01, 0.5), tuning_hz=tuning)
    for c in cases:
        prob.add_load_case(c, [8.0])
    prob.set_outputs(outputs)
    prob.minimize("hinf", [band])
    sols = [prob.solve("ipopt"), prob.solve("penalty")]

    # the oracle: the chain's own modes for the reference mass (1 / phi_x3,1^2) and k_ref
    w2, V = scipy.linalg.eigh(K, M)
    m_ref = 1.0 / V[2, 0] ** 2
    k_ref = w2[0] * m_ref
    loads = [
        {dofs.index(d): v / max(abs(x) for x in c.values()) for d, v in c.items()} for c in cases
    ]
    out_idx, wo = [dofs.index(o) for o in outputs], np.array(list(outputs.values()))

    def curves(ab, f):  # (n_cases, n_f): each case's weighted, normalised largest output
        x = chain_solve(M, C, K, [ab], [2], loads, out_idx, f)
        return np.max(np.abs(x) * wo[None, :, None], axis=1) * k_ref

    # the brute force on the chain's receptances (a direct inverse on a 4000-point grid),
    # the absorber at x3 coupled by its dynamic stiffness
    f_grid = np.linspace(*band, 4000)
    w = TWO_PI * f_grid
    H = np.linalg.inv(K[None] - (w**2)[:, None, None] * M + 1j * w[:, None, None] * C)
    F = np.zeros((3, len(cases)), complex)
    for j, load in enumerate(loads):
        for q, v in load.items():
            F[q, j] = v
    x0 = H @ F  # (n_f, 3 dofs, n_cases)

    def objective(v):
        D = dynamic_stiffness(w, *absorber(m_ref, 0.05, *v))
        x = x0 + H[:, :, 2:3] * (D / (1.0 - H[:, 2, 2] * D))[:, None, None] * x0[:, 2:3, :]
        y = np.abs(x[:, out_idx, :]) * wo[None, :, None] * k_ref
        return grid_peak(y.max(axis=(1, 2)), f_grid)

    x, _ = brute_force(objective, [(0.01, 0.5), tuning])
    best = band_peak(lambda f: curves(absorber(m_ref, 0.05, *x), f).max(axis=0), [band])
    for s in sols:
        assert s.success, (s.method, s.status)
        (a,) = s.absorbers
        ab = (a.mass, a.stiffness, a.damping)
        assert a.mass == pytest.approx(0.05 * m_ref, rel=1e-12)
        per_case = [band_peak(lambda f, i=i, ab=ab: curves(ab, f)[i], [band]) for i in range(3)]
        assert s.objective == pytest.approx(max(per_case), rel=1e-9), s.method
        # an objective of the first (or the last) case alone would show
        assert max(per_case[0], per_case[2]) < 0.9 * per_case[1]
        assert s.objective <= best * (1 + 1e-6), s.method
    assert best <= min(s.objective for s in sols) * (1 + 1e-6)


# --------------------------------------------------------------------------- the CLI
def one_mode_study(tmp_path: Path, name: str, model: str, dof: str, band, tuning) -> Path:
    """A 1-DOF host study (``reduction = "modal"``) on imported modes, hinf."""
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'[host]\nmodel = "{model}"\nreduction = "modal"\ndof = "{dof}"\n'
        f'[objective]\nkind = "hinf"\nband_hz = {list(band)}\n'
        f"[[absorbers]]\nmass_ratio = 0.05\ndamping_ratio = [0.01, 0.5]\n"
        f'tuning_hz = {list(tuning)}\n[solver]\nmethods = ["ipopt"]\n'
    )
    return path


@needs_uff55
@pytest.mark.parametrize(
    ("kind", "host", "band", "key"),
    [
        ("modal", "", (5.0, 14.0), "objective.band_hz"),  # the file's modes end at 13 Hz
        ("modal", "modes = 2\n", (5.0, 12.5), "host.modes"),  # 2 retained end at 12 Hz
        ("one_mode", "", (5.0, 14.0), "objective.band_hz"),
    ],
)
def test_a_band_beyond_the_modes_is_refused_in_one_line(tmp_path, kind, host, band, key):
    model = uff55_model(tmp_path)
    if kind == "modal":
        study = modal_study(
            tmp_path,
            "beyond",
            model.name,
            band,
            "g4.T1",
            (5.0, 15.0),
            '{dof = "g4.T1", amplitude_N = 1.0}',
            host=host,
        )
    else:
        study = one_mode_study(tmp_path, "beyond", model.name, "g4.T1", band, (5.0, 15.0))
    proc, out = design(study)
    assert proc.returncode == 2
    assert out is None
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(study) in lines[0] and key in lines[0]
    assert "Traceback" not in proc.stderr


@needs_uff55
def test_a_full_model_check_over_its_tolerance_fails_the_design(tmp_path):
    """One of the three modes retained, no residual flexibility: the prediction misses the
    other modes by a relative difference computed here from pyuff's modes; a [check]
    tolerance below it fails every method (exit 1), one above it passes."""
    model = uff55_model(tmp_path)
    band = (5.0, 9.5)

    def study(name, tol, methods):
        return modal_study(
            tmp_path,
            name,
            model.name,
            band,
            "g4.T1",
            (5.0, 15.0),
            '{dof = "g4.T1", amplitude_N = 1.0}',
            host="modes = 1\nresidual = false\n",
            extra=f"[check]\ntolerance = {tol!r}\n",
            methods=methods,
        )

    proc, out = design(study("tight", 1e-14, ("ipopt", "penalty")))
    assert proc.returncode == 1, proc.stderr
    assert set(out["solutions"]) == {"ipopt", "penalty"}
    for method, s in out["solutions"].items():
        assert s["success"] is False, method
        assert s["status"].startswith("full-model check failed"), s["status"]
    assert out["best"] is None

    proc, out = design(study("loose", 2.0, ("ipopt",)))
    assert proc.returncode == 0, proc.stderr
    s = out["solutions"]["ipopt"]
    assert s["success"] is True, s["status"]
    freqs, phi = pyuff_modes(UFF55)
    zeta = np.array(UFF55_DAMPING)
    a = s["absorbers"][0]
    ab = [(a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"])]
    f = np.concatenate([np.linspace(*band, 200), [band[0]]])  # the band and the drive
    args = (ab, ["g4.T1"], {"g4.T1": 1.0}, ["g4.T1"], f)
    x_full = modal_solve(freqs, zeta, phi, *args)[0]
    x_one = modal_solve(freqs[:1], zeta[:1], {k: v[:1] for k, v in phi.items()}, *args)[0]
    diff = float(np.max(np.abs(x_one - x_full) / np.abs(x_full)))
    assert 2.0 > diff > 0.1  # the tolerances above bracket it
    assert out["full_model_check"]["max_rel_diff"] == pytest.approx(diff, rel=1e-9)


def share_of_other_modes(uff: Path, zeta, dof: str, band) -> float:
    """Largest |H_all - H_1| / max |H_all| at ``dof`` over the band (2000 points): what the
    file's other modes add to the lowest mode moving the point (with its partners)."""
    freqs, phi = pyuff_modes(uff)
    zeta = np.broadcast_to(np.asarray(zeta, float), freqs.shape)
    w = TWO_PI * np.linspace(*band, 2000)
    wr = TWO_PI * freqs
    terms = phi[dof] ** 2 / (wr**2 - w[:, None] ** 2 + 2j * zeta * wr * w[:, None])
    first = first_resonance(freqs, phi[dof])
    h_all, h_one = terms.sum(axis=1), terms[:, first].sum(axis=1)
    return float(np.max(np.abs(h_all - h_one)) / np.max(np.abs(h_all)))


@needs_uff55
def test_a_one_mode_host_warns_once_when_the_other_modes_matter(tmp_path):
    # the band stops short of the next mode (12 Hz), whose nearness still shows
    model = uff55_model(tmp_path)
    band = (5.0, 11.5)
    study = one_mode_study(tmp_path, "one_mode", model.name, "g4.T1", band, (5.0, 15.0))
    proc, out = design(study)
    assert proc.returncode == 0, proc.stderr
    warnings = [x for x in proc.stderr.splitlines() if x.startswith("warning:")]
    assert len(warnings) == 1, proc.stderr
    share = share_of_other_modes(UFF55, UFF55_DAMPING, "g4.T1", band)
    assert share > 0.1
    assert f"by up to {share:.0%} of its peak" in warnings[0]


def test_a_one_mode_host_of_the_beam_does_not_warn(tmp_path):
    """The cantilever's first bending pair carries the tip response over 300-650 Hz: the
    other modes add less than 10 %, and the study runs without a warning."""
    band = (300.0, 650.0)
    model = str(REPO / "models" / "beam_modes_uff.toml")
    study = one_mode_study(tmp_path, "beam_one_mode", model, "g11.T2", band, (300.0, 600.0))
    assert share_of_other_modes(BEAM_UFF, 0.0, "g11.T2", band) < 0.1
    proc, out = design(study)
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in proc.stderr
    assert out["solutions"]["ipopt"]["success"]


@needs_uff55
@pytest.mark.parametrize(
    ("file", "dof", "band", "inside_hz"),
    [
        ("uff55", "g4.T1", (5.0, 12.9), 12.0),
        # issue 20's case: 0.045 reported over [2000, 3000] Hz, 0.680 over all the modes
        ("beam", "g11.T2", (2000.0, 3000.0), 2674.59),
    ],
)
def test_a_one_mode_host_refuses_a_band_holding_another_mode(tmp_path, file, dof, band, inside_hz):
    """hinf over a band that holds another of the file's resonances at the point, which the
    one-mode host does not see, is refused in one line naming objective.band_hz. Oracle:
    pyuff's read of the file, where that mode's phi^2 at the dof is more than 10 % of the
    host resonance's (the lowest moving mode with its partners of the same frequency)."""
    if file == "uff55":
        uff, model = UFF55, str(uff55_model(tmp_path))
    else:
        uff, model = BEAM_UFF, str(REPO / "models" / "beam_modes_uff.toml")
    freqs, phi = pyuff_modes(uff)
    first = first_resonance(freqs, phi[dof])
    (r,) = np.flatnonzero(np.isclose(freqs, inside_hz) & (phi[dof] ** 2 > 1e-12))[:1]
    assert phi[dof][r] ** 2 > 0.1 * np.sum(phi[dof][first] ** 2)
    tuning = (0.5 * band[0], band[1])
    study = one_mode_study(tmp_path, "holds", model, dof, band, tuning)
    proc, out = design(study)
    assert proc.returncode == 2 and out is None
    (line,) = proc.stderr.strip().splitlines()
    assert str(study) in line and "objective.band_hz" in line
    assert f"{inside_hz:.6g} Hz" in line and "Traceback" not in proc.stderr


@needs_uff55
@pytest.mark.parametrize(("n_modes", "band"), [(1, (8.0, 12.0)), (None, (8.0, 20.0))])
def test_the_api_refuses_a_band_beyond_the_retained_modes(tmp_path, n_modes, band):
    """``modes_host`` of a file's modes, truncated (one mode: they end at the first, 10 Hz)
    or all of them (the file's end at 13 Hz): a hinf band beyond is refused by the
    problem, as a study's is (found by a red-team pass: 3.92 reported, 6.18 true)."""
    freqs, _ = pyuff_modes(UFF55)
    top = freqs[0] if n_modes == 1 else freqs[-1]
    assert band[1] > top
    host = ao.modes_host(ao.load_model(uff55_model(tmp_path)), ["g4.T1"], n_modes=n_modes)
    assert host.valid_to_hz == pytest.approx(top, rel=1e-12)
    prob = ao.DesignProblem(host)
    prob.add_absorber("g4.T1", mass_ratio=0.05, damping_ratio=(0.01, 0.5), tuning_hz=(5.0, 15.0))
    prob.add_load_case({"g4.T1": 1.0}, [10.0])
    prob.minimize("hinf", [band])
    with pytest.raises(ValueError, match=f"reaches {band[1]:g} Hz, beyond {top:.6g} Hz"):
        prob.solve("ipopt")
    inside = ao.DesignProblem(host)  # a band the retained modes cover solves
    inside.add_absorber("g4.T1", mass_ratio=0.05, damping_ratio=(0.01, 0.5), tuning_hz=(5, 15))
    inside.add_load_case({"g4.T1": 1.0}, [10.0])
    inside.minimize("hinf", [(band[0], float(top))])
    assert inside.solve("ipopt").success


def test_frf_at_an_undamped_mode_is_the_coupled_solve():
    """The shipped beam_modes file is undamped: at a mode's own frequency the bare
    receptance is infinite, but with an absorber at the tip the structure's response is
    finite (a red-team pass found ``frf --design`` printing nan there). Oracle: the
    coupled equations of the file's modes (pyuff's read) and the absorber's mass, solved
    directly: ``(w_r^2 - w^2) q_r + phi_r(a) s (x_a - y) = phi_r(a)``, ``x_a = phi(a) q``,
    ``-w^2 m y = s (x_a - y)``, ``s = k + i w c``."""
    from absorber_opt.modal_model import attached_frf
    from absorber_opt.structures import load_structure

    freqs, phi = pyuff_modes(BEAM_UFF)
    p = phi["g11.T2"]
    m, f_a, zeta = 0.07, 450.0, 0.1
    a = ao.Absorber(m, (TWO_PI * f_a) ** 2 * m, 2 * zeta * TWO_PI * f_a * m)
    model = load_structure(str(REPO / "models" / "beam_modes_uff.toml")).flexible()
    assert not np.any(model.damping_ratios)
    f = np.array([freqs[1], freqs[2], 300.0])  # two of the file's modes, and off them
    got = attached_frf(model, f, "g11.T2", "g11.T2", [(a, "g11.T2")])
    n = len(freqs)
    for fk, g in zip(f, got, strict=True):
        w = TWO_PI * fk
        s = a.stiffness + 1j * w * a.damping
        A = np.zeros((n + 1, n + 1), complex)
        A[:n, :n] = np.diag((TWO_PI * freqs) ** 2 - w * w) + s * np.outer(p, p)
        A[:n, n] = -s * p
        A[n, :n] = -s * p
        A[n, n] = s - w * w * m
        q = np.linalg.solve(A, np.append(p, 0.0))
        assert np.isfinite(g) and g == pytest.approx(p @ q[:n], rel=1e-9)


@needs_uff55
def test_a_load_frequency_on_an_undamped_mode_is_refused_in_one_line(tmp_path):
    shutil.copy(UFF55, tmp_path / UFF55.name)
    (tmp_path / "undamped.toml").write_text(
        f'[modes]\nfile = "{UFF55.name}"\nunits = "SI"\nmass_normalised = true\n'
        'attachment_dof = "g4.T1"\n'
    )
    freqs, _ = pyuff_modes(UFF55)
    study = tmp_path / "on_mode.toml"
    study.write_text(
        '[host]\nkind = "modal"\nmodel = "undamped.toml"\nreference = "g4.T1"\n'
        '[objective]\nkind = "drive"\n[[absorbers]]\nat = "g4.T1"\nmass_ratio = 0.05\n'
        "damping_ratio = [0.01, 0.5]\ntuning_hz = [8.0, 15.0]\n[[load_cases]]\n"
        f'forces = [{{dof = "g4.T1", amplitude_N = 1.0}}]\nfrequencies_hz = [{float(freqs[1])!r}]\n'
    )
    proc, out = design(study)
    assert proc.returncode == 2 and out is None
    (line,) = proc.stderr.strip().splitlines()
    assert str(study) in line and "load_cases: the load frequency of case" in line
    assert f"undamped mode at {freqs[1]:.6g} Hz" in line
