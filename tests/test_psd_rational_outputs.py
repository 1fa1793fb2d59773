"""Issue 22: a rational spectrum (Kanai-Tajimi, rotor harmonics) weighting every output and
load of the 1-DOF host, exact by Lyapunov.

Every oracle is computed here: the response of the host and one absorber from mass, damping
and stiffness matrices assembled in this file (a force on the host, or a support
acceleration in relative coordinates, ``M y'' + C y' + K y = -M 1 a_g``), ``(i w)^n`` for
velocity and acceleration, the spectra from their formulas, the mean square by
``scipy.integrate.quad``, derivatives by 4th-order finite differences, and an optimum
against a Nelder-Mead search.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design import spectra
from absorber_opt.design.outputs import Output
from absorber_opt.design.problem import DesignProblem

HOST = Host(10.0, 4e5, 20.0)  # kg, N/m, N s/m: f_n = 31.8 Hz
WN = math.sqrt(HOST.stiffness / HOST.mass)


def _tmd(mass, f_hz, zeta):
    w = 2 * math.pi * f_hz
    return Absorber(mass, mass * w * w, 2 * zeta * mass * w)


TMD = (_tmd(0.5, 30.0, 0.08),)


def _kt(f, fg, zg, level):
    r2, d = (f / fg) ** 2, (2 * zg * f / fg) ** 2
    return level * (1 + d) / ((1 - r2) ** 2 + d)


def _bp(f, f0, spread, level):
    z = spread / (2 * f0)
    r2, d = (f / f0) ** 2, (2 * z * f / f0) ** 2
    return level * d / ((1 - r2) ** 2 + d)


SPECTRA = {
    "kanai_tajimi": (spectra.kanai_tajimi(25.0, 0.3, 2.0), lambda f: _kt(f, 25.0, 0.3, 2.0)),
    "rotor_harmonics": (
        spectra.rotor_harmonics([20.0, 40.0], 1.0, [1.0, 0.5]),
        lambda f: _bp(f, 20.0, 1.0, 1.0) + _bp(f, 40.0, 1.0, 0.5),
    ),
}
BREAKS_HZ = (19.5, 20.0, 20.5, 25.0, 29.0, 30.0, 31.0, 34.0, 39.5, 40.0, 40.5)


def _motions(w, host, absorbers, load):
    """Complex (host, absorber) motions per unit load at ``w`` (rad/s, a number): m/N, or m
    per m/s^2 relative to the support, by Cramer's rule on the 2-dof dynamic stiffness
    ``K - w^2 M + i w C`` (the load ``(1, 0)``, or ``-M (1, 1)``)."""
    (a,) = absorbers
    za = a.stiffness + 1j * w * a.damping  # the absorber's link
    z00 = host.stiffness + 1j * w * host.damping + za - w * w * host.mass
    z11 = za - w * w * a.mass
    f0, f1 = (1.0, 0.0) if load == "force" else (-host.mass, -a.mass)
    det = z00 * z11 - za * za
    return (f0 * z11 + za * f1) / det, (z00 * f1 + za * f0) / det


def _h(w, host, absorbers, quantity, at, load, motion):
    """The normalised output (k q / F_ref, F_ref = F or m a_g) of the module docstring of
    absorber_opt.design.outputs, written from its definition, at ``w`` (rad/s, a number)."""
    ref = 1.0 if load == "force" else host.mass
    q = [x * host.stiffness / ref for x in _motions(w, host, absorbers, load)]
    nu = w / math.sqrt(host.stiffness / host.mass)
    if quantity == "stroke":
        return q[1] - q[0]
    if quantity == "force":  # (k + i c w) y
        return q[0] * (1 + 1j * host.damping * w / host.stiffness)
    n = {"displacement": 0, "velocity": 1, "acceleration": 2}[quantity]
    out = q[0 if at is None else 1 + at] * (1j * nu) ** n
    if motion == "absolute":  # the support's own motion, (i nu)^(n - 2) per unit a_g
        out = out + (1j * nu) ** (n - 2)
    return out


def _quad(psd, quantity, at, load, motion, host=HOST, absorbers=TMD) -> float:
    """(1/omega_n) integral_0^inf |H|^2 S d omega by adaptive quadrature."""

    def f(w):
        return abs(_h(w, host, absorbers, quantity, at, load, motion)) ** 2 * psd(w / (2 * math.pi))

    cuts = [0.0, *(2 * math.pi * b for b in BREAKS_HZ), 2 * math.pi * 2000.0]
    total = sum(
        scipy.integrate.quad(f, a, b, epsabs=0, epsrel=1e-13, limit=2000)[0]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    )
    tail = scipy.integrate.quad(f, cuts[-1], np.inf, epsabs=1e-14 * total, epsrel=1e-12)
    return (total + tail[0]) / math.sqrt(host.stiffness / host.mass)


#: (output, output's absorber, load, motion): every finite combination the 1-DOF h2 takes
COMBOS = [
    (q, at, load, "relative")
    for load in ("force", "base")
    for q, at in (
        ("displacement", None),
        ("displacement", 0),
        ("velocity", None),
        ("velocity", 0),
        ("acceleration", None),
        ("acceleration", 0),
        ("stroke", 0),
        ("force", None),
    )
] + [("acceleration", None, "base", "absolute"), ("acceleration", 0, "base", "absolute")]


def _objective(name, quantity, at, load, motion):
    return spectra.psd_h2(SPECTRA[name][0], output=Output(quantity, at), load=load, motion=motion)


@pytest.mark.parametrize("combo", COMBOS, ids=lambda c: "-".join(str(x) for x in c))
@pytest.mark.parametrize("name", sorted(SPECTRA))
def test_value_and_callback_equal_quad_of_h2_times_s(name, combo):
    import casadi as cs

    obj = _objective(name, *combo)
    oracle = _quad(SPECTRA[name][1], *combo)
    assert obj.value(HOST, TMD) == pytest.approx(oracle, rel=1e-8)
    (a,) = TMD
    expr = obj.expressions(
        HOST.mass, HOST.damping, HOST.stiffness, [a.mass], [a.damping], [a.stiffness], [], None
    )
    assert float(cs.evalf(expr)) == pytest.approx(oracle, rel=1e-8)


def test_absolute_velocity_under_band_pass_harmonics_is_finite_and_exact():
    # a band-pass has S ~ omega^2 at 0 Hz: the support's own velocity S/omega^2 is finite
    obj = _objective("rotor_harmonics", "velocity", None, "base", "absolute")
    oracle = _quad(SPECTRA["rotor_harmonics"][1], "velocity", None, "base", "absolute")
    assert obj.value(HOST, TMD) == pytest.approx(oracle, rel=1e-8)


@pytest.mark.parametrize(
    "name, quantity, words",
    [
        ("kanai_tajimi", "displacement", "absolute displacement"),
        ("rotor_harmonics", "displacement", "absolute displacement"),
        ("kanai_tajimi", "velocity", "absolute velocity under a Kanai-Tajimi"),
    ],
)
def test_an_infinite_mean_square_is_refused_in_one_line(name, quantity, words):
    with pytest.raises(ValueError, match=words) as e:
        _objective(name, quantity, None, "base", "absolute")
    assert "\n" not in str(e.value) and "infinite" in str(e.value)
    # it is infinite indeed: the integrand grows as omega -> 0
    psd = SPECTRA[name][1]
    f = [
        abs(_h(w, HOST, TMD, quantity, None, "base", "absolute")) ** 2 * psd(w)
        for w in (1e-3, 1e-4)
    ]
    assert f[1] > 50 * f[0]


def _fd4(f, x, h):
    cols = []
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h[i]
        cols.append((-f(x + 2 * e) + 8 * f(x + e) - 8 * f(x - e) + f(x - 2 * e)) / (12 * h[i]))
    return np.array(cols)


def _problem(objective, n=1):
    prob = DesignProblem(HOST)
    for _ in range(n):
        prob.add_absorber((0.02, 0.1), (0.01, 0.4), (15.0, 50.0))
    return prob.minimize(objective)


@pytest.mark.parametrize(
    "combo",
    [
        ("acceleration", None, "base", "absolute"),
        ("force", None, "force", "relative"),
        ("stroke", 1, "base", "relative"),
        ("acceleration", 0, "force", "relative"),
    ],
    ids=lambda c: "-".join(str(x) for x in c),
)
def test_gradient_and_hessian_pass_finite_differences(combo):
    """CasADi's derivatives in the scaled design variables (two absorbers), as the solvers
    see them, against 4th-order differences of the numpy value and of the gradient."""
    import casadi as cs

    obj = spectra.psd_h2(
        spectra.RationalSpectrum(
            spectra.kanai_tajimi(25.0, 0.3, 2.0).components
            + spectra.rotor_harmonics([40.0], 2.0).components
        ),
        output=Output(combo[0], combo[1]),
        load=combo[2],
        motion=combo[3],
    )
    prob = _problem(obj, 2)
    s0 = np.array([0.4, 0.3, 0.45, 0.6, 0.5, 0.7])
    s = cs.MX.sym("s", len(s0))
    ma, ca, ka = prob.physical([s[i] for i in range(len(s0))])
    f = obj.expressions(HOST.mass, HOST.damping, HOST.stiffness, ma, ca, ka, [], None)
    grad = cs.Function("g", [s], [cs.gradient(f, s)])
    hess = cs.Function("h", [s], [cs.hessian(f, s)[0]])
    h = np.full(len(s0), 1e-4)
    g, H = np.array(grad(s0)).ravel(), np.array(hess(s0))
    g_fd = _fd4(lambda x: obj.value(HOST, prob.absorbers_at(x)), s0, h)
    assert np.max(np.abs(g - g_fd)) <= 1e-7 * np.max(np.abs(g))
    H_fd = _fd4(lambda x: np.array(grad(x)).ravel(), s0, h)
    assert np.max(np.abs(H - H_fd)) <= 1e-6 * np.max(np.abs(H))


def test_host_damping_enters_the_transmitted_force_exactly():
    """The force's polarisation in c0: its derivative in the host's damping too."""
    import casadi as cs

    obj = _objective("kanai_tajimi", "force", None, "force", "relative")
    (a,) = TMD
    c = cs.MX.sym("c")
    f = obj.expressions(
        HOST.mass, c, HOST.stiffness, [a.mass], [a.damping], [a.stiffness], [], None
    )
    d = float(cs.evalf(cs.substitute(cs.gradient(f, c), c, HOST.damping)))

    def value(x):
        return obj.value(Host(HOST.mass, HOST.stiffness, float(x[0])), TMD)

    d_fd = _fd4(value, np.array([HOST.damping]), [0.5])[0]
    assert d == pytest.approx(d_fd, rel=1e-7)


def test_kanai_tajimi_base_absolute_acceleration_optimum_beats_nelder_mead():
    """A TMD of mass ratio 0.05 against a Kanai-Tajimi support acceleration, minimising the
    host's absolute acceleration: IPOPT's optimum no worse than a Nelder-Mead search (both
    judged by quad)."""
    kt = SPECTRA["kanai_tajimi"]
    obj = spectra.psd_h2(kt[0], output="acceleration", load="base", motion="absolute")
    prob = DesignProblem(HOST)
    prob.add_absorber(0.05, (0.01, 0.4), (15.0, 50.0))
    prob.minimize(obj)
    sol = prob.solve("ipopt")
    assert sol.success, sol.status
    m = 0.05 * HOST.mass

    def design(x):
        return (_tmd(m, x[0], x[1]),)

    def j(x):
        return obj.value(HOST, design(x)) if x[1] > 0 else math.inf

    x0 = [30.0, 0.1]
    nm = scipy.optimize.minimize(j, x0, method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 0})

    def oracle(absorbers):
        return _quad(kt[1], "acceleration", None, "base", "absolute", HOST, absorbers)

    assert oracle(sol.absorbers) <= oracle(design(nm.x)) * (1 + 1e-6)
    assert sol.objective == pytest.approx(oracle(sol.absorbers), rel=1e-8)


def test_a_study_designs_kanai_tajimi_acceleration_from_the_cli(tmp_path):
    study = """
[host]
mass = 10.0
stiffness = 4.0e5
damping_ratio = 0.005

[objective]
kind = "psd_h2"
spectrum = "kanai_tajimi"
f_g_hz = 25.0
zeta_g = 0.3
level = 2.0
output = "acceleration"
load = "base"
motion = "absolute"

[[absorbers]]
mass_ratio = 0.05
damping_ratio = [0.01, 0.4]
tuning_hz = [15.0, 50.0]

[solver]
methods = ["ipopt"]
"""
    path = tmp_path / "kt_acc.toml"
    path.write_text(study)
    r = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "design", str(path), "--json"],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    import json

    out = json.loads(r.stdout)
    s = out["solutions"]["ipopt"]
    a = s["absorbers"][0]
    design = (Absorber(a["mass_kg"], a["stiffness_N_per_m"], a["damping_Ns_per_m"]),)
    oracle = _quad(
        SPECTRA["kanai_tajimi"][1], "acceleration", None, "base", "absolute", HOST, design
    )
    assert s["objective"] == pytest.approx(oracle, rel=1e-8)


def test_weighted_outputs_sum_their_mean_squares():
    name = "rotor_harmonics"
    outs = [Output("acceleration", None, 2.0), Output("stroke", 0, 0.5), Output("force", None, 1.5)]
    obj = spectra.psd_h2(SPECTRA[name][0], output=outs, load="base")
    psd = SPECTRA[name][1]
    oracle = sum(o.weight * _quad(psd, o.quantity, o.at, "base", "relative") for o in outs)
    assert obj.value(HOST, TMD) == pytest.approx(oracle, rel=1e-8)


def test_the_schur_path_gives_the_same_derivatives_for_a_shaped_term():
    """The engine's ill-conditioned path (real Schur form) on a term with a feedthrough
    (acceleration: shift 1) and the support's motion in C (absolute)."""
    from absorber_opt.design.h2_lyapunov import dimensionless_parameters
    from absorber_opt.design.outputs import Response

    spectrum = spectra.kanai_tajimi(25.0, 0.3, 2.0)
    resp = Response((Output("acceleration"),), "base", "absolute")
    (term,) = spectra.shaped_terms(resp, 2, spectrum)
    eng = spectra.ShapedLyapunovH2(2, spectrum.shapes, term)
    theta = np.array(
        dimensionless_parameters(1.0, 0.01, 1.0, [0.05, 0.03], [0.01, 0.008], [0.045, 0.03]),
        dtype=float,
    )
    data = np.array(spectrum.data(2 * math.pi * 25.0 / 1.2), dtype=float)  # nu_0 = 1.2
    h = 1e-4 * np.maximum(np.abs(theta), 1e-2)
    g, H = eng.gradient(theta, data), eng.hessian(theta, data)
    assert (
        np.max(np.abs(g - _fd4(lambda x: eng.value(x, data), theta, h))) <= 1e-7 * np.abs(g).max()
    )
    H_fd = _fd4(lambda x: eng.gradient(x, data).copy(), theta, h)
    assert np.max(np.abs(H - H_fd)) <= 1e-6 * np.max(np.abs(H))
    eng.max_condition = 0
    eng._key = None
    assert np.allclose(eng.gradient(theta, data), g, rtol=1e-9, atol=1e-12 * np.abs(g).max())
    assert np.allclose(eng.hessian(theta, data), H, rtol=1e-8, atol=1e-10 * np.abs(H).max())
