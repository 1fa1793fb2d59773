"""Audit of issue 22 (devices, outputs, loads, objectives, placement): what it found broken.

Each test states what a user of the shipped commands and API meets, against an oracle
computed here; each is a strict xfail until the library is fixed. Fixed: chatter and
psd_h2 with a linked device (1, 2: designed on the one-mode modal host, against a
receptance, a differential-evolution search and ``scipy.integrate.quad`` written here;
what that route cannot take refused in one line).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.problem import DesignProblem

TOOL = Host.from_frequency(0.7915717, 800.0, 0.03)  # the chatter study's tool point
BAND = (500.0, 1200.0)  # Hz


def _chatter_oracle(host: Host, m: float, link, f_hz: np.ndarray) -> float:
    """max over ``f_hz`` of -Re(X/F) k of host + one absorber of mass ``m`` (kg) held by
    the link ``link(w)`` (N/m): Cramer's rule on the 2x2 dynamic stiffness, written here."""
    w = 2 * math.pi * f_hz
    y = link(w)
    z_h = host.stiffness - host.mass * w * w + 1j * host.damping * w
    d_a = y - m * w * w
    x = d_a / ((z_h + y) * d_a - y * y)
    return float(np.max(-x.real) * host.stiffness)


# --------------------------------------------------------------- linked devices (1, 2)
# Each device's link Y(w) (N/m) and its (k, c, b) from the design quantities, written
# here from the devices' physics: tuning and damping ratio refer to m + b for the
# parallel inerter (it moves with the mass), to m otherwise; b = beta m_host.
BETA = 0.1  # inertance ratio, fixed
DEVICES = {
    "hysteretic": {"loss_factor": (0.01, 1.0)},
    "parallel": {"inertance_ratio": BETA},
    "series": {"inertance_ratio": BETA},
}


def _link(device: str, k: float, c: float, b: float, eta: float):
    """The link ``Y(w)`` (N/m) of a device of stiffness k, damping c, inertance b, loss eta."""
    if device == "hysteretic":
        return lambda w: k * (1 + 1j * eta) + 0 * w
    if device == "parallel":
        return lambda w: k + 1j * c * w - b * w * w
    return lambda w: k + (1j * c * w) * (-b * w * w) / (1j * c * w - b * w * w)


def _design_link(device: str, host: Host, m: float, damping: float, f_t: float):
    """The link of a design: ``damping`` the damping ratio (loss factor if hysteretic)."""
    b = 0.0 if device == "hysteretic" else BETA * host.mass
    inertia = m + b if device == "parallel" else m
    wt = 2 * math.pi * f_t
    k, c = inertia * wt * wt, 2 * damping * inertia * wt
    return _link(device, k, c, b, damping if device == "hysteretic" else 0.0)


def _solution_link(a: Absorber):
    return _link(a.device, a.stiffness, a.damping, a.inertance, a.loss_factor)


def _problem(host: Host, m_ratio: float, band, device: str, objective) -> DesignProblem:
    prob = DesignProblem(host)
    zeta = None if device == "hysteretic" else (0.01, 0.6)
    prob.add_absorber(m_ratio, zeta, band, device=device, **DEVICES[device])
    prob.minimize(objective)
    return prob


def _search(fun, bounds) -> np.ndarray:
    """The oracle's optimum of ``fun``: differential evolution, then Nelder-Mead."""
    from scipy import optimize

    de = optimize.differential_evolution(fun, bounds, seed=1, tol=1e-12, polish=False)
    nm = optimize.minimize(
        fun, de.x, method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-15}
    )
    return nm.x if nm.fun <= de.fun else de.x


def _true_chatter(host: Host, m: float, link) -> float:
    """``_chatter_oracle``'s maximum, each local maximum of its grid polished (bounded)."""
    from scipy import optimize

    f = np.geomspace(*BAND, 4001)
    w = 2 * math.pi * f
    y = link(w)
    z_h = host.stiffness - host.mass * w * w + 1j * host.damping * w
    g = -(((y - m * w * w) / ((z_h + y) * (y - m * w * w) - y * y)).real) * host.stiffness
    best = max(g[0], g[-1])
    for i in np.flatnonzero((g[1:-1] >= g[:-2]) & (g[1:-1] >= g[2:])) + 1:
        r = optimize.minimize_scalar(
            lambda x: -_chatter_oracle(host, m, link, np.array([x])),
            bounds=(f[i - 1], f[i + 1]),
            method="bounded",
            options={"xatol": 1e-10 * f[i]},
        )
        best = max(best, -r.fun)
    return float(best)


@pytest.mark.parametrize("method", ["ipopt", "penalty"])
@pytest.mark.parametrize("device", list(DEVICES))
def test_chatter_designs_a_linked_device(device, method):
    from absorber_opt.design.objectives import OBJECTIVES

    prob = _problem(TOOL, 0.05, BAND, device, OBJECTIVES["chatter"](BAND))
    opts = {"ftol": 1e-10, "gtol": 1e-10} if method == "penalty" else {}
    sol = prob.solve(method, **opts)
    assert sol.success, sol.status
    assert "one-mode modal host" in sol.extra["engine"]
    a = sol.absorbers[0]
    f = np.geomspace(*BAND, 40001)
    assert sol.objective == pytest.approx(
        _chatter_oracle(TOOL, a.mass, _solution_link(a), f), rel=1e-6
    )
    m = 0.05 * TOOL.mass
    hi = 1.0 if device == "hysteretic" else 0.6  # the loss factor's or damping ratio's
    x = _search(
        lambda v: _chatter_oracle(TOOL, m, _design_link(device, TOOL, m, *v), f[::10]),
        [(0.01, hi), BAND],
    )
    assert sol.objective <= _true_chatter(TOOL, m, _design_link(device, TOOL, m, *x)) * (1 + 1e-6)


PSD_HOST = Host(20000.0, 3158273.4, 2513.3)  # 2 Hz, zeta 0.005
PSD_BAND = (1.6, 2.4)  # Hz
#: a table spectrum (Hz, -): linear between its rows, zero outside them
TABLE = ((1.6, 1.9, 2.1, 2.4), (0.5, 2.0, 1.0, 0.25))


def _psd(f_hz, table) -> np.ndarray:
    f, v = table
    return np.where((f_hz >= f[0]) & (f_hz <= f[-1]), np.interp(f_hz, f, v), 0.0)


def _x_k(host: Host, m: float, link, w):
    """``X k_host / F`` of host + one absorber of mass m (Cramer's rule), at ``w`` rad/s."""
    y = link(w)
    d_a = y - m * w * w
    z_h = host.stiffness - host.mass * w * w + 1j * host.damping * w
    return d_a / ((z_h + y) * d_a - y * y) * host.stiffness


def _psd_quad(host: Host, m: float, link, table) -> float:
    """``(1/w_n) int |X k|^2 S dw`` by ``scipy.integrate.quad``, split at the table's
    breakpoints and the grid maxima of ``|X|``."""
    from scipy import integrate

    w0, w1 = (2 * math.pi * table[0][i] for i in (0, -1))
    w = np.linspace(w0, w1, 20001)
    a = np.abs(_x_k(host, m, link, w))
    peaks = w[1:-1][(a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])]
    cuts = np.unique(np.concatenate([2 * math.pi * np.array(table[0]), peaks]))

    def f(x):
        return abs(_x_k(host, m, link, x)) ** 2 * float(_psd(x / (2 * math.pi), table))

    total = sum(
        integrate.quad(f, lo, hi, epsabs=0, epsrel=1e-13, limit=500)[0]
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)
    )
    return total / math.sqrt(host.stiffness / host.mass)


def _psd_gauss(host: Host, m: float, link, table, panels: int = 800) -> float:
    """The same integral by Gauss-Legendre (6 nodes on each of ``panels``): the search's."""
    x, wq = np.polynomial.legendre.leggauss(6)
    e = np.linspace(2 * math.pi * table[0][0], 2 * math.pi * table[0][-1], panels + 1)
    h = np.diff(e)[:, None] / 2
    w = ((e[:-1] + e[1:])[:, None] / 2 + h * x).ravel()
    g = np.abs(_x_k(host, m, link, w)) ** 2 * _psd(w / (2 * math.pi), table)
    return float(np.sum((h * wq).ravel() * g) / math.sqrt(host.stiffness / host.mass))


@pytest.mark.parametrize("method", ["ipopt", "penalty"])
@pytest.mark.parametrize(
    "device, table",
    [(d, ((1.6, 2.4), (1.0, 1.0))) for d in DEVICES] + [("series", TABLE), ("hysteretic", TABLE)],
)
def test_psd_h2_designs_a_linked_device(device, table, method):
    from absorber_opt.design import spectra

    spectrum = spectra.TableSpectrum(*table)
    prob = _problem(PSD_HOST, 0.02, PSD_BAND, device, spectra.psd_h2(spectrum))
    sol = prob.solve(method)
    assert sol.success, sol.status
    assert "one-mode modal host" in sol.extra["engine"]
    a = sol.absorbers[0]
    assert sol.objective == pytest.approx(
        _psd_quad(PSD_HOST, a.mass, _solution_link(a), table), rel=1e-8
    )
    m = 0.02 * PSD_HOST.mass
    hi = 1.0 if device == "hysteretic" else 0.6
    x = _search(
        lambda v: _psd_gauss(PSD_HOST, m, _design_link(device, PSD_HOST, m, *v), table, 200),
        [(0.01, hi), PSD_BAND],
    )
    best = _psd_quad(PSD_HOST, m, _design_link(device, PSD_HOST, m, *x), table)
    assert sol.objective <= best * (1 + 1e-6)


def test_what_the_one_mode_route_cannot_take_is_refused_in_one_line():
    from absorber_opt.design import spectra

    rational = spectra.psd_h2(spectra.kanai_tajimi(2.0, 0.3))
    velocity = spectra.psd_h2(spectra.band_white(PSD_BAND), output="velocity")
    for objective, words in ((rational, "rational spectrum"), (velocity, "host displacement")):
        prob = _problem(PSD_HOST, 0.02, PSD_BAND, "hysteretic", objective)
        for method in ("ipopt", "penalty"):
            with pytest.raises(ValueError, match=words) as e:
                prob.solve(method)
            assert "\n" not in str(e.value) and str(e.value).startswith("absorber 0: ")


STUDY = """
[host]
mass = 0.7915717
stiffness = 2.0e7
damping_ratio = 0.03

[objective]
{objective}

[[absorbers]]
mass_ratio = 0.05
device = "hysteretic"
loss_factor = [0.01, 1.0]
tuning_hz = [500.0, 1200.0]
"""


def test_the_cli_designs_a_chatter_study_and_refuses_in_one_line(tmp_path, capsys):
    import json

    from absorber_opt.cli import main

    p = tmp_path / "chatter.toml"
    p.write_text(STUDY.format(objective='kind = "chatter"\nband_hz = [500.0, 1200.0]'))
    assert main(["design", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["solutions"]
    for method in ("ipopt", "penalty"):
        assert out[method]["success"], out[method]
    refused = {
        "h2": 'kind = "h2"',
        "kanai_tajimi": 'kind = "psd_h2"\nspectrum = "kanai_tajimi"\nf_g_hz = 800.0\nzeta_g = 0.3',
    }
    for name, objective in refused.items():
        p = tmp_path / f"{name}.toml"
        p.write_text(STUDY.format(objective=objective))
        assert main(["design", str(p)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and f"{p}: absorbers[0].device: " in err, err


def _cards(deck: str, name: str) -> list[str]:
    return [line for line in deck.splitlines() if line.startswith(name)]


def test_a_parallel_inerter_maps_to_a_two_terminal_cmass2():
    from absorber_opt.io.export import bdf_text

    deck = bdf_text([Absorber(0.05, 2.0, 0.1, "parallel", 0.1)])
    cmass2 = _cards(deck, "CMASS2")
    # fixed 8-character fields: CMASS2 EID M G1 C1 G2 C2; both terminals given
    assert len(cmass2) == 1 and float(cmass2[0][16:24]) == pytest.approx(0.1)
    assert cmass2[0][24:32].strip() and cmass2[0][40:48].strip()


def test_a_placements_value_is_not_a_poor_local_optimum():
    """The audit found the pair (w5, w9) ranked at 15.97, stuck at its bounds, against its
    multistart optimum 0.249; since the lifted start solves its equations, one start
    reaches 0.249. Other pairs' single starts stopped at local optima; each placement is now
    solved from physical starts (tests/test_placement_cli.py): this pair is the regression check."""
    from absorber_opt.design.placement import Placement
    from absorber_opt.design.study import load_study

    study = load_study("studies/beam_modal.toml")
    study = type(study)(**{**study.__dict__, "specs": ()})  # no absorbers of its own
    spec = {"mass_ratio": (0.05, 0.15), "damping_ratio": (0.005, 0.5), "tuning_hz": (15.0, 45.0)}
    candidates = ("w5", "w6", "w7", "w8", "w9", "w10")
    placement = Placement.of_study(study, spec, candidates, 2)
    row = placement.solve(("w5", "w9"))
    assert row["success"]
    best = placement.problem(("w5", "w9")).solve("multistart", starts_count=16, processes=1)
    assert best.success
    assert row["objective"] <= best.objective * (1 + 1e-6)


def test_an_unknown_ipopt_engine_is_refused_on_the_linked_route():
    """A linked device's chatter goes to the one-mode modal problem before solve_ipopt's
    own check: ``engine="bogus"`` was accepted silently there (a late review)."""
    from absorber_opt.design.objectives import OBJECTIVES

    prob = _problem(TOOL, 0.05, BAND, "series", OBJECTIVES["chatter"](BAND))
    with pytest.raises(ValueError, match="engine must be"):
        prob.solve("ipopt", engine="bogus")
