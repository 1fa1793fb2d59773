"""The device registry (absorber_opt.devices) against oracles written here.

- the grounded TMDI of ratios (mu, beta) is the TMD of mass ratio mu + beta: its receptance
  from a direct 2-DOF solve of the TMDI's own equations (inerter force b x_a'' on the
  absorber), to 1e-12; its hinf optimum the Nishihara-Asami closed form at mu + beta, its
  h2 optimum Warburton's;
- the parallel and series inerters and the hysteretic absorber: each hinf optimum no worse
  than a differential-evolution + Nelder-Mead search on this file's own receptance;
- a modal host designs the TMDI as the TMD of mu + beta; attach() and attached_frf see it;
- study files take the device keys, and refuse bad ones in one line;
- each device's design costs at most twice the TMD's on the same host.
"""

import math
import time

import numpy as np
import pytest
import scipy.optimize

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.objectives import h2, hinf
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.response import receptance

HOST = Host.from_frequency(1.0, 1.0, 0.0)  # m = 1 kg, f = 1 Hz, undamped
BAND = (0.5, 1.6)


def two_dof(f_hz, m_h, k_h, c_h, m, link, b_ground=0.0):
    """Host receptance of host + absorber with the link ``Y(w)`` (N/m) between them and an
    inerter ``b_ground`` (kg) from the absorber to ground: Cramer's rule on the 2x2 system
    ``[[z_h + Y, -Y], [-Y, Y - (m + b) w^2]] (x, x_a) = (1, 0)``, vectorised over f."""
    w = 2 * math.pi * np.atleast_1d(np.asarray(f_hz, float))
    y = link(w) * np.ones_like(w)
    z_h = k_h - m_h * w * w + 1j * c_h * w
    d_a = y - (m + b_ground) * w * w
    return d_a / ((z_h + y) * d_a - y * y)


def nishihara_asami_peak(mu):
    t = math.sqrt(4 + 3 * mu)
    return (16 + 9 * mu + 4 * t) / (3 * math.sqrt(mu * (2 + t) * (2 + 3 * t)))


def test_grounded_tmdi_is_the_tmd_of_mu_plus_beta_to_1e_12():
    mu, beta, zeta, f = 0.03, 0.12, 0.1, 0.9
    m, b = mu * HOST.mass, beta * HOST.mass
    w_t = 2 * math.pi * f
    k, c = (m + b) * w_t**2, 2 * zeta * (m + b) * w_t
    tmdi = Absorber(m, k, c, "tmdi", b)
    fr = np.linspace(0.3, 2.0, 301)
    oracle = two_dof(fr, HOST.mass, HOST.stiffness, HOST.damping, m, lambda w: k + 1j * c * w, b)
    got = receptance(fr, HOST, [tmdi])
    assert np.max(np.abs(got - oracle) / np.abs(oracle)) < 1e-12
    tmd = Absorber.from_ratios(HOST.mass, mu + beta, f, zeta)
    assert np.max(np.abs(receptance(fr, HOST, [tmd]) - oracle) / np.abs(oracle)) < 1e-12
    assert tmdi.tuning_hz == pytest.approx(f, rel=1e-14)
    assert tmdi.damping_ratio == pytest.approx(zeta, rel=1e-14)
    assert tmdi.total_mass == m  # the inertance adds no mass without a flywheel


@pytest.mark.parametrize("mu, beta", [(0.02, 0.05), (0.05, 0.2)])
def test_tmdi_hinf_optimum_is_nishihara_asami_at_mu_plus_beta(mu, beta):
    prob = DesignProblem(HOST)
    prob.add_absorber(mu, (0.01, 0.6), BAND, device="tmdi", inertance_ratio=(0.0, beta))
    prob.minimize(hinf(BAND))
    sol = prob.solve("ipopt")
    assert sol.success
    assert sol.objective == pytest.approx(nishihara_asami_peak(mu + beta), rel=1e-6)
    assert sol.absorbers[0].inertance == pytest.approx(beta * HOST.mass, rel=1e-6)


def test_tmdi_h2_is_warburton_at_mu_plus_beta():
    mu, beta = 0.04, 0.06
    prob = DesignProblem(HOST)
    prob.add_absorber(mu, (0.01, 0.6), BAND, device="tmdi", inertance_ratio=beta)
    prob.minimize(h2())
    sol = prob.solve("ipopt")
    m = mu + beta
    assert sol.success
    assert sol.objective == pytest.approx(0.5 * math.pi * math.sqrt((4 + 3 * m) / (m * (1 + m))))


def _links(name):
    """This file's own link Y(w) (N/m) of a device from (k, c, b or eta)."""
    return {
        "parallel": lambda k, c, e: lambda w: k + 1j * c * w - e * w * w,
        "series": lambda k, c, e: lambda w: k + 1 / (1 / (1j * c * w) + 1 / (-e * w * w)),
        "hysteretic": lambda k, c, e: lambda w: k * (1 + 1j * e),
    }[name]


def _search_peak(name, mu, box):
    """min over the box of the peak of |X k| in BAND: differential evolution, then
    Nelder-Mead from its best point, on a dense grid plus a bounded refinement."""
    f = np.geomspace(*BAND, 1500)
    m = mu * HOST.mass

    def peak(v):
        v = np.clip(v, box[:, 0], box[:, 1])
        if name == "hysteretic":
            eta, ft = v
            k, c, e, inertia = m * (2 * math.pi * ft) ** 2, 0.0, eta, m
        else:
            beta, zeta, ft = v
            e = beta * HOST.mass
            inertia = m + e if name == "parallel" else m
            k = inertia * (2 * math.pi * ft) ** 2
            c = 2 * zeta * inertia * 2 * math.pi * ft
        link = _links(name)(k, c, e)

        def amp(x):
            return abs(two_dof(x, HOST.mass, HOST.stiffness, 0.0, m, link)[0]) * HOST.stiffness

        a = np.abs(two_dof(f, HOST.mass, HOST.stiffness, 0.0, m, link)) * HOST.stiffness
        best = max(a[0], a[-1])
        # every local maximum refined: at an equal-peak design the grid alone would
        # under-read one of the peaks, and the search would exploit it
        for i in np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])) + 1:
            r = scipy.optimize.minimize_scalar(
                lambda x: -amp(x),
                bounds=(f[i - 1], f[i + 1]),
                method="bounded",
                options={"xatol": 1e-12},
            )
            best = max(best, a[i], -r.fun)
        return best

    de = scipy.optimize.differential_evolution(peak, box, seed=1, tol=1e-10, maxiter=300)
    nm = scipy.optimize.minimize(
        peak, de.x, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000}
    )
    return min(de.fun, nm.fun)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, kw, box",
    [
        (
            "parallel",
            {"inertance_ratio": (0.0, 0.3), "damping_ratio": (0.01, 0.6)},
            [(0.0, 0.3), (0.01, 0.6), BAND],
        ),
        (
            "series",
            {"inertance_ratio": (0.001, 0.3), "damping_ratio": (0.01, 0.6)},
            [(0.001, 0.3), (0.01, 0.6), BAND],
        ),
        ("hysteretic", {"loss_factor": (0.01, 1.5)}, [(0.01, 1.5), BAND]),
    ],
)
def test_device_optimum_no_worse_than_a_global_search(name, kw, box):
    mu = 0.05
    prob = DesignProblem(HOST)
    zeta = kw.pop("damping_ratio", None)
    prob.add_absorber(mu, zeta, BAND, device=name, **kw)
    prob.minimize(hinf(BAND))
    sol = prob.solve("ipopt")
    assert sol.success
    # the library's value is its own true peak; the search's, this file's
    a = sol.absorbers[0]
    extra = a.loss_factor if name == "hysteretic" else a.inertance
    link = _links(name)(a.stiffness, a.damping, extra)
    f = np.geomspace(*BAND, 20001)
    mine = np.max(np.abs(two_dof(f, 1.0, HOST.stiffness, 0.0, a.mass, link))) * HOST.stiffness
    assert mine <= sol.objective * (1 + 1e-7)
    assert sol.objective <= _search_peak(name, mu, np.array(box, float)) * (1 + 1e-6)


def test_h2_refuses_a_linked_device_in_one_line():
    prob = DesignProblem(HOST)
    prob.add_absorber(0.05, None, BAND, device="hysteretic", loss_factor=(0.01, 1.0))
    prob.minimize(h2())
    with pytest.raises(ValueError, match="h2 takes tmd and tmdi"):
        prob.solve("ipopt")


def test_add_absorber_refuses_a_key_the_device_has_not():
    prob = DesignProblem(HOST)
    with pytest.raises(ValueError, match="inertance_ratio: a tmd absorber has none"):
        prob.add_absorber(0.05, 0.1, 1.0, inertance_ratio=0.1)
    with pytest.raises(ValueError, match="loss_factor: a hysteretic absorber needs it"):
        prob.add_absorber(0.05, None, 1.0, device="hysteretic")
    with pytest.raises(ValueError, match="device must be one of"):
        prob.add_absorber(0.05, 0.1, 1.0, device="tmdx")


def test_flywheel_mass_counts_in_the_budget():
    prob = DesignProblem(HOST)
    prob.add_absorber(
        (0.01, 0.1),
        (0.01, 0.6),
        BAND,
        device="tmdi",
        inertance_ratio=(0, 0.3),
        flywheel_mass_kg=0.02,
    )
    prob.minimize(hinf(BAND)).subject_to(total_mass_ratio=0.05)
    sol = prob.solve("ipopt")
    assert sol.success
    a = sol.absorbers[0]
    assert a.total_mass == pytest.approx(0.05 * HOST.mass, rel=1e-6)  # 0.03 kg + flywheel
    mu = a.mass / HOST.mass
    assert sol.objective == pytest.approx(nishihara_asami_peak(mu + 0.3), rel=1e-6)


def _parallel_equivalent(mu, beta):
    """This file's derivation: the parallel inerter's dynamic mass on the host,
    m (Y - b w^2) / (Y - I w^2) with I = m + b, is m b / I + (m/I)^2 I Y / (Y - I w^2):
    a mass m b / I on the host and a TMD of mass m^2 / I (ratio on that heavier host)."""
    heavier = 1 + mu * beta / (mu + beta)
    return mu * mu / (mu + beta) / heavier, heavier


def test_parallel_inerter_is_a_lighter_tmd_on_a_heavier_host_to_1e_12():
    from absorber_opt.devices import equivalent_tmd

    mu, beta, zeta, f = 0.05, 0.1, 0.12, 0.95
    m, b = mu * HOST.mass, beta * HOST.mass
    w_t, inertia = 2 * math.pi * f, m + b
    k, c = inertia * w_t**2, 2 * zeta * inertia * w_t
    fr = np.linspace(0.3, 2.0, 301)
    link = _links("parallel")(k, c, b)
    oracle = two_dof(fr, HOST.mass, HOST.stiffness, HOST.damping, m, link)
    r = (m / inertia) ** 2  # the equivalent TMD's mass, stiffness and damping per the link's
    heavier = HOST.mass + m * b / inertia

    def tmd_link(w):
        return r * (k + 1j * c * w)

    tmd = two_dof(fr, heavier, HOST.stiffness, HOST.damping, r * inertia, tmd_link)
    assert np.max(np.abs(tmd - oracle) / np.abs(oracle)) < 1e-12
    assert equivalent_tmd("parallel", mu, beta) == pytest.approx(_parallel_equivalent(mu, beta))
    assert equivalent_tmd("tmdi", mu, beta) == (mu + beta, 1.0)
    assert equivalent_tmd("series", mu, beta) == (mu, 1.0)


def test_parallel_inerter_starts_near_den_hartog_and_costs_the_tmds_iterations():
    """The default start of a parallel inerter is Den Hartog's design of the TMD it equals,
    so its true peak is within 1 % of that TMD's fixed-point height sqrt(1 + 2/mu_e) (a
    lower bound of every design's, on a host of the same stiffness): the middle of the
    ranges, a TMD's start, peaked at 44, four times that, and its first IPOPT round
    took 61 iterations. Its whole design takes at most twice the TMD's iterations on
    the same host (issue 22's 2x, counted in iterations, not time)."""
    prob = DesignProblem(HOST)
    prob.add_absorber(0.05, (0.01, 0.6), BAND, device="parallel", inertance_ratio=(0.0, 0.2))
    prob.minimize(hinf(BAND))
    s = prob.start()
    mu_e, _ = _parallel_equivalent(0.05, 0.1)  # the start's inertance: the middle, 0.1 kg
    height = math.sqrt(1 + 2 / mu_e)
    assert height <= prob.evaluate(prob.absorbers_at(s)) <= 1.01 * height
    assert s[0] == 0.5  # the inertance keeps the middle of its range
    tmd = DesignProblem(HOST)
    tmd.add_absorber(0.05, (0.01, 0.6), BAND)
    tmd.minimize(hinf(BAND))
    assert list(tmd.start()) == [0.5, 0.5]  # other devices keep the middle
    sol, ref = prob.solve("ipopt"), tmd.solve("ipopt")
    assert sol.success and ref.success
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)  # its optimum: inertance 0
    assert sol.iterations <= 2 * ref.iterations


def _cost(name, kw):
    prob = DesignProblem(HOST)
    prob.add_absorber(0.05, kw.pop("zeta", (0.01, 0.6)), BAND, device=name, **kw)
    prob.minimize(hinf(BAND))
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        assert prob.solve("ipopt").success
        best = min(best, time.perf_counter() - t0)
    return best


def test_modal_host_designs_the_tmdi_as_the_tmd_of_mu_plus_beta():
    from absorber_opt.design.modal_host import modal_host
    from absorber_opt.model import MCK

    m = np.diag([1.0, 1.5, 0.8])
    k = np.array([[3e4, -1e4, 0.0], [-1e4, 2e4, -1e4], [0.0, -1e4, 1e4]])
    mck = MCK(m, 2e-4 * k + 0.5 * m, k, ("x1", "x2", "x3"), (0.5, 2e-4), {}, "x3")
    host = modal_host(mck, ["x3"], n_modes=3)
    sols = []
    for dev in ("tmdi", "tmd"):
        prob = DesignProblem(host)
        kw = {"device": "tmdi", "inertance_ratio": 0.04} if dev == "tmdi" else {}
        prob.add_absorber("x3", 0.02 if kw else 0.06, (0.01, 0.5), (5.0, 20.0), **kw)
        prob.add_load_case({"x3": 1.0}, [])
        prob.minimize("hinf", [(5.0, 20.0)])
        sols.append(prob.solve())
    assert sols[0].success and sols[1].success
    assert sols[0].objective == pytest.approx(sols[1].objective, rel=1e-8)
    a, t = sols[0].absorbers[0], sols[1].absorbers[0]
    assert a.stiffness == pytest.approx(t.stiffness, rel=1e-6)
    # attach() (M, C, K) and attached_frf both see the inerter: the direct solve agrees
    from absorber_opt.analysis import lti

    full = lti.attach(mck, [a], "x3")
    w = 2 * math.pi * 9.0
    x = np.linalg.solve(full.K - w * w * full.M + 1j * w * full.C, [0, 0, 1.0, 0])[2]
    y = np.linalg.solve(
        mck.K
        - w * w * mck.M
        + 1j * w * mck.C
        + np.diag([0, 0, 1.0]) * (-(w**2) * a.dynamic_mass * a.transmissibility(w)),
        [0, 0, 1.0],
    )[2]
    assert abs(x - y) < 1e-12 * abs(y)
    m_direct = m.copy()
    assert full.M[3, 3] == pytest.approx(a.mass + a.inertance) and m_direct[2, 2] == 0.8


def test_attach_refuses_a_frequency_domain_device():
    from absorber_opt.analysis import lti
    from absorber_opt.model import MCK

    mck = MCK(np.eye(1), np.zeros((1, 1)), np.eye(1) * 10.0, ("x",), None, {}, "x")
    with pytest.raises(ValueError, match="hysteretic absorber has no M, C, K"):
        lti.attach(mck, [Absorber(0.1, 1.0, 0.0, "hysteretic", 0.0, 0.2)], "x")


def test_study_file_takes_device_keys(tmp_path):
    from absorber_opt.design.study import load_study
    from absorber_opt.errors import InputError

    text = """
[host]
mass = 1.0
stiffness = 39.47841760435743  # (2 pi)^2: 1 Hz
[objective]
kind = "hinf"
band_hz = [0.5, 1.6]
[[absorbers]]
device = "tmdi"
mass_ratio = 0.02
inertance_ratio = [0.0, 0.05]
damping_ratio = [0.01, 0.6]
tuning_hz = [0.5, 1.6]
[solver]
methods = ["ipopt"]
"""
    p = tmp_path / "s.toml"
    p.write_text(text)
    study = load_study(p)
    sol = study.solve("ipopt")
    assert sol.success
    assert sol.objective == pytest.approx(nishihara_asami_peak(0.07), rel=1e-6)
    d = sol.absorbers[0].as_dict(1.0)
    assert d["device"] == "tmdi" and d["inertance_ratio"] == pytest.approx(0.05, rel=1e-6)
    p.write_text(text.replace('device = "tmdi"', 'device = "tmdx"'))
    with pytest.raises(InputError, match="device"):
        load_study(p)
    p.write_text(text.replace("inertance_ratio", "loss_factor"))
    with pytest.raises(InputError, match="inertance_ratio: missing required key"):
        load_study(p)


def test_design_files_and_nastran_cards_carry_the_device(tmp_path):
    from absorber_opt.io.export import bdf_text, read_design, write_design

    tmdi = Absorber(0.05, 2.0, 0.1, "tmdi", 0.1, 0.0, 0.01)
    hyst = Absorber(0.05, 2.0, 0.0, "hysteretic", 0.0, 0.25)
    write_design(tmp_path / "d", HOST, [tmdi, hyst, Absorber(0.05, 2.0, 0.1)])
    back = read_design(tmp_path / "d" / "design.json")
    assert back.absorbers == (tmdi, hyst, Absorber(0.05, 2.0, 0.1))
    assert "inertance_kg = 0.1  # kg" in (tmp_path / "d" / "design.toml").read_text()
    deck = bdf_text([tmdi, hyst]).splitlines()
    conm2 = [line for line in deck if line.startswith("CONM2")]
    celas = [line for line in deck if line.startswith("CELAS2")]
    # fixed 8-character fields: CONM2 EID G CID M; CELAS2 EID K G1 C1 G2 C2 GE
    assert float(conm2[0][32:40]) == pytest.approx(0.15)  # m + b: the grounded inerter
    assert float(conm2[1][32:40]) == pytest.approx(0.05)
    assert celas[0][56:64].strip() == "" and float(celas[1][56:64]) == pytest.approx(0.25)
    assert sum(line.startswith("CDAMP2") for line in deck) == 1  # none for the elastomer
    # the parallel inerter is a two-terminal CMASS2 (tests/test_nastran_inerters.py: its
    # receptance); nothing refuses it any more
    parallel = bdf_text([Absorber(0.05, 2.0, 0.1, "parallel", 0.1)]).splitlines()
    assert [float(line[16:24]) for line in parallel if line.startswith("CMASS2")] == [0.1]
