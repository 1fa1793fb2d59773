"""The design engine against the exact closed-form optima of one absorber (issue 3's must-hold).

One absorber on an undamped host, mass ratio fixed, tuning and damping ratio free within
bounds that stay inactive: IPOPT's ``hinf`` design (peak of ``|X k/F|`` over a band wide
around the host frequency) beside Nishihara and Asami's exact H-infinity optimum, IPOPT's
``h2`` design (white-noise mean square over all frequencies) beside Warburton's optimum, and
Den Hartog's fixed-point design evaluated on the same ``hinf`` objective. All results are
dimensionless (tuning ratio ``omega_a/omega_host``, the absorber's own damping ratio
``c_a/(2 m_a omega_a)``, amplification ``|X| k_host / F``), so the host (1 kg, 10 Hz) is
arbitrary. The closed forms come from :mod:`absorber_opt.design.closed_form`, which has its
own brute-force tests.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from absorber_opt.design import Absorber, DesignProblem, Host, h2, hinf
from absorber_opt.design import closed_form as cf
from absorber_opt.design.response import receptance
from absorber_opt.report import Figure, StudyResult, Table, save_figure

MASS_RATIOS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
HOST_MASS_KG = 1.0
HOST_FREQUENCY_HZ = 10.0
BAND_RATIO = (0.3, 2.0)  # hinf band / f_host: both peaks inside for every mass ratio here
TUNING_RATIO_BOUNDS = (0.3, 1.5)
DAMPING_RATIO_BOUNDS = (1e-3, 0.9)
FIGURE_MASS_RATIO = 0.05
TOLERANCE = 1e-3  # issue 3: tuning ratio and optimum value to 1e-3

COLUMNS = (
    "mass_ratio",
    "design",
    "exact_optimum",
    "tuning_ratio",
    "tuning_ratio_exact",
    "tuning_ratio_difference",
    "damping_ratio",
    "damping_ratio_exact",
    "damping_ratio_difference",
    "optimum_value",
    "optimum_value_exact",
    "optimum_value_relative_difference",
    "ipopt_iterations",
    "ipopt_wall_time_s",
)
IPOPT_HINF, IPOPT_H2, DEN_HARTOG = "IPOPT hinf", "IPOPT h2", "Den Hartog on hinf"


def fixed_points(mass_ratio: float, tuning_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Den Hartog's damping-independent points of ``|X k/F|`` for one absorber, undamped host.

    Every curve of the given tuning passes through them, whatever the absorber damping:
    they are where the undamped (``zeta = 0``) and the locked (``zeta -> inf``, amplification
    ``1/|1 - (1 + mu) g^2|``) curves cross, the roots in ``G = g^2`` of
    ``(2 + mu) G^2 - 2 (1 + (1 + mu) f^2) G + 2 f^2 = 0``.

    Returns
    -------
    frequency_ratios : ndarray, shape (2,)
        ``g = omega/omega_host`` of the two points, ascending (-).
    amplifications : ndarray, shape (2,)
        ``|X k/F|`` there (-).
    """
    mu, f2 = float(mass_ratio), float(tuning_ratio) ** 2
    G = np.sort(np.roots([2.0 + mu, -2.0 * (1.0 + (1.0 + mu) * f2), 2.0 * f2]).real)
    return np.sqrt(G), 1.0 / np.abs(1.0 - (1.0 + mu) * G)


def _host() -> Host:
    return Host.from_frequency(HOST_MASS_KG, HOST_FREQUENCY_HZ, 0.0)


def _absorber(host: Host, mu: float, tuning_ratio: float, damping_ratio: float) -> Absorber:
    f_host = host.natural_frequency_hz
    return Absorber.from_ratios(host.mass, mu, tuning_ratio * f_host, damping_ratio)


def _solve(host: Host, mu: float, objective):
    """IPOPT's design of one absorber of mass ratio ``mu``; refuses failed or bound-held ones."""
    f_host = host.natural_frequency_hz
    prob = DesignProblem(host)
    prob.add_absorber(
        mass_ratio=mu,
        damping_ratio=DAMPING_RATIO_BOUNDS,
        tuning_hz=tuple(r * f_host for r in TUNING_RATIO_BOUNDS),
    )
    prob.minimize(objective)
    sol = prob.solve("ipopt")
    if not sol.success:
        raise RuntimeError(f"IPOPT {objective.kind} failed at mass ratio {mu}: {sol.status}")
    if sol.active_constraints:
        # the closed forms are unconstrained optima: a bound at work would void the comparison
        names = ", ".join(c.name for c in sol.active_constraints)
        raise RuntimeError(f"IPOPT {objective.kind} at mass ratio {mu} is held by {names}")
    return prob, sol


def _row(mu, design, exact, tuning, zeta, value, sol=None):
    return (
        mu,
        design,
        exact.name,
        tuning,
        exact.tuning_ratio,
        tuning - exact.tuning_ratio,
        zeta,
        exact.damping_ratio,
        zeta - exact.damping_ratio,
        value,
        exact.optimum_value,
        value / exact.optimum_value - 1.0,
        None if sol is None else sol.iterations,
        None if sol is None else sol.wall_time_s,
    )


def run(out_dir: Path, mass_ratios: Sequence[float] = MASS_RATIOS) -> StudyResult:
    """IPOPT's hinf and h2 designs against the exact closed forms, Den Hartog beside them."""
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    host = _host()
    f_host = host.natural_frequency_hz
    obj_hinf = hinf(tuple(r * f_host for r in BAND_RATIO))
    obj_h2 = h2()
    result = StudyResult(
        "closed_form_validation",
        "Design engine vs the exact closed-form optima of one absorber (issue 3)",
    )

    rows, designs = [], {}
    for mu in mass_ratios:
        na, wb, dh = cf.nishihara_asami_hinf(mu), cf.warburton_h2(mu), cf.den_hartog(mu)
        for label, obj, exact in ((IPOPT_HINF, obj_hinf, na), (IPOPT_H2, obj_h2, wb)):
            prob, sol = _solve(host, mu, obj)
            a = sol.absorbers[0]
            designs[mu, label] = a
            rows.append(_row(mu, label, exact, a.tuning_hz / f_host, a.damping_ratio,
                             sol.objective, sol))  # fmt: skip
        # Den Hartog's design: its TRUE peak on the same hinf objective, against the exact one
        a = _absorber(host, mu, dh.tuning_ratio, dh.damping_ratio)
        designs[mu, DEN_HARTOG] = a
        rows.append(_row(mu, DEN_HARTOG, na, dh.tuning_ratio, dh.damping_ratio,
                         obj_hinf.value(host, [a])))  # fmt: skip
    table = Table(
        "closed_form_validation",
        "One absorber on an undamped host: IPOPT's designs and Den Hartog's against the exact "
        "optima (hinf: peak |X k/F| over 0.3-2 f_host vs Nishihara-Asami; h2: "
        "integral_0^inf |X k/F|^2 d(omega/omega_host) vs Warburton); differences are design "
        "minus exact, relative for the optimum value",
        COLUMNS,
        tuple(rows),
    )
    table.write(out_dir)
    result.tables.append(table)

    # ---------------------------------------------------------------- figure 1: the optima
    mus = np.array(mass_ratios, dtype=float)
    mu_line = np.geomspace(min(mus.min(), 0.01), max(mus.max(), 0.5), 200)
    lines = {
        "Nishihara-Asami (exact hinf)": (cf.nishihara_asami_hinf, "C0", "-"),
        "Warburton (exact h2)": (cf.warburton_h2, "C1", "--"),
        "Den Hartog (fixed points)": (cf.den_hartog, "0.4", ":"),
    }
    marks = {IPOPT_HINF: ("C0", "o"), IPOPT_H2: ("C1", "s")}
    by_design = {d: [r for r in rows if r[1] == d] for d in (IPOPT_HINF, IPOPT_H2, DEN_HARTOG)}
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for k, (col, ylabel) in enumerate(
        (
            (3, "tuning ratio omega_a / omega_host (-)"),
            (6, "absorber damping ratio c_a / (2 m_a omega_a) (-)"),
        )  # fmt: skip
    ):
        for label, (fn, color, ls) in lines.items():
            attr = "tuning_ratio" if col == 3 else "damping_ratio"
            ax[k].plot(mu_line, [getattr(fn(m), attr) for m in mu_line], ls, color=color,
                       label=label)  # fmt: skip
        for d, (color, marker) in marks.items():
            ax[k].plot([r[0] for r in by_design[d]], [r[col] for r in by_design[d]], marker,
                       color=color, mfc="none", ms=8, label=d)  # fmt: skip
        ax[k].set_xscale("log")
        ax[k].set_xlabel("mass ratio m_a / m_host (-)")
        ax[k].set_ylabel(ylabel)
        ax[k].grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    floor = 1e-16
    for d, (color, _) in marks.items():
        r = by_design[d]
        for col, marker, what in ((5, "o", "tuning"), (8, "^", "damping"), (11, "s", "optimum")):
            ax[2].semilogy([x[0] for x in r], [max(abs(x[col]), floor) for x in r],
                           marker + "-", color=color, mfc="none",
                           label=f"{d}: {what}")  # fmt: skip
    for col, marker, what in ((5, "o", "tuning"), (11, "s", "peak")):
        r = by_design[DEN_HARTOG]
        ax[2].semilogy([x[0] for x in r], [max(abs(x[col]), floor) for x in r],
                       marker + ":", color="0.4", mfc="none",
                       label=f"Den Hartog: {what}")  # fmt: skip
    ax[2].axhline(TOLERANCE, color="r", lw=1, label="issue 3 tolerance 1e-3")
    ax[2].set_xscale("log")
    ax[2].set_xlabel("mass ratio m_a / m_host (-)")
    ax[2].set_ylabel("|design - exact| (-; optimum value relative)")
    ax[2].legend(fontsize=6, ncol=2)
    ax[2].grid(True, which="both", alpha=0.3)
    save_figure(fig, out_dir / "closed_form_validation_optima.png")
    ipopt_worst = max(abs(r[c]) for d in marks for r in by_design[d] for c in (5, 8, 11))
    hinf_peak_worst = max(abs(r[11]) for r in by_design[IPOPT_HINF])
    dh_worst = max(abs(r[c]) for r in by_design[DEN_HARTOG] for c in (5, 8, 11))
    result.figures.append(
        Figure(
            "closed_form_validation_optima.png",
            "Optimum tuning and damping ratios of one absorber on an undamped host against the "
            "mass ratio: IPOPT's hinf and h2 designs (markers) sit on the exact closed forms of "
            "Nishihara-Asami and Warburton (lines). Right: the differences on a log scale; the "
            f"largest IPOPT one is {ipopt_worst:.1e} against the issue's 1e-3 tolerance (h2's "
            f"at round-off, hinf's peak values within {hinf_peak_worst:.0e}), "
            "while Den Hartog's classical design departs from the exact hinf optimum by up to "
            f"{dh_worst:.1e}, growing with the mass ratio: the engine resolves the difference "
            "between the approximate and the exact optimum.",
            "(none: validation of the §4.2 design engine)",
        )
    )

    # ---------------------------------------------------------------- figure 2: the curves
    mu = FIGURE_MASS_RATIO
    if any(math.isclose(mu, m) for m in mass_ratios):
        fig_designs = {d: designs[next(m for m in mass_ratios if math.isclose(mu, m)), d]
                       for d in (IPOPT_HINF, IPOPT_H2, DEN_HARTOG)}  # fmt: skip
    else:
        fig_designs = {IPOPT_HINF: _solve(host, mu, obj_hinf)[1].absorbers[0],
                       IPOPT_H2: _solve(host, mu, obj_h2)[1].absorbers[0]}  # fmt: skip
        dh = cf.den_hartog(mu)
        fig_designs[DEN_HARTOG] = _absorber(host, mu, dh.tuning_ratio, dh.damping_ratio)
    g = np.linspace(0.7, 1.3, 3001)
    f_hz = g * f_host
    style = {IPOPT_HINF: ("C0", "-"), IPOPT_H2: ("C1", "--"), DEN_HARTOG: ("0.3", ":")}
    dh = cf.den_hartog(mu)
    fig, (axx, *axz) = plt.subplots(1, 3, figsize=(14, 5), width_ratios=(3, 1.1, 1.1))
    for zeta, lab in ((0.0, "undamped"), (1e4, "locked (zeta -> inf)")):
        a = _absorber(host, mu, dh.tuning_ratio, zeta)
        axx.plot(g, np.abs(receptance(f_hz, host, [a])) * host.stiffness, color="0.8", lw=1,
                 label=f"Den Hartog tuning, {lab}")  # fmt: skip
    fig_peaks = {}
    for d, a in fig_designs.items():
        color, ls = style[d]
        f_ratio = a.tuning_hz / f_host
        amp = np.abs(receptance(f_hz, host, [a])) * host.stiffness
        pf, pa = obj_hinf.peaks(host, [a])
        top2 = np.sort(np.argsort(pa)[-2:])  # the two resonance peaks, by frequency
        fig_peaks[d] = (pf[top2], pa[top2])
        axx.plot(g, amp, ls, color=color, lw=1.6,
                 label=f"{d}: f = {f_ratio:.4f}, zeta = {a.damping_ratio:.4f}, "
                 f"peak {fig_peaks[d][1].max():.4f}")  # fmt: skip
        gp, hp = fixed_points(mu, f_ratio)
        axx.plot(gp, hp, "D", color=color, mfc="none", ms=9)
    pk_f, pk_a = fig_peaks[IPOPT_HINF]
    for j, axj in enumerate(axz):
        g_zoom = np.linspace(pk_f[j] / f_host - 0.005, pk_f[j] / f_host + 0.005, 1001)
        for d in (IPOPT_HINF, DEN_HARTOG):
            a, (color, ls) = fig_designs[d], style[d]
            amp_z = np.abs(receptance(g_zoom * f_host, host, [a])) * host.stiffness
            axj.plot(g_zoom, 100 * (amp_z / dh.optimum_value - 1), ls, color=color, lw=1.6,
                     label=d)  # fmt: skip
            axj.plot(fig_peaks[d][0][j] / f_host, 100 * (fig_peaks[d][1][j] / dh.optimum_value
                     - 1), "x", color=color, ms=9, mew=2)  # fmt: skip
            gp, hp = fixed_points(mu, a.tuning_hz / f_host)
            axj.plot(gp[j], 100 * (hp[j] / dh.optimum_value - 1), "D", color=color, mfc="none",
                     ms=9)  # fmt: skip
        axj.set_xlim(g_zoom[0], g_zoom[-1])
        axj.set_title(("lower", "upper")[j] + " peak (zoom)")
    axx.plot(pk_f / f_host, pk_a, "x", color="C0", ms=9, mew=2, label="IPOPT hinf peaks (equal)")
    for ax_ in (axx, *axz):
        ax_.axhline(
            dh.optimum_value if ax_ is axx else 0.0,
            color="k",
            lw=0.8,
            ls="-.",
            label=f"sqrt(1 + 2/mu) = {dh.optimum_value:.4f}: lower bound of every peak",
        )
        ax_.plot([], [], "D", color="k", mfc="none", label="fixed points of each design's tuning")
        ax_.set_xlabel("frequency ratio omega / omega_host (-)")
        ax_.grid(True, alpha=0.3)
    axx.set_ylim(0, 1.6 * dh.optimum_value)
    axx.set_ylabel("host amplification |X| k_host / F (-)")
    axx.set_title(f"one absorber, mass ratio {mu:g}, undamped host")
    axx.legend(fontsize=7, loc="upper right")
    excess = 100 * (max(fig_peaks[DEN_HARTOG][1].max(), pk_a.max()) / dh.optimum_value - 1)
    for axj in axz:
        axj.set_ylim(-1.5 * excess, 1.3 * excess)
    axz[0].set_ylabel("|X| k_host / F above sqrt(1 + 2/mu) (%)")
    save_figure(fig, out_dir / "closed_form_validation_response.png")
    dh_pk, hinf_pk = (
        100 * (fig_peaks[d][1] / dh.optimum_value - 1) for d in (DEN_HARTOG, IPOPT_HINF)
    )
    result.figures.append(
        Figure(
            "closed_form_validation_response.png",
            f"Host amplification for mass ratio {mu:g}. Every curve of a given tuning passes "
            "through its two fixed points (diamonds), where the undamped and locked curves "
            "(grey) cross, so no damping can bring the peak below the higher fixed point. "
            "Den Hartog's tuning makes the fixed points equally high, sqrt(1 + 2/mu), but his "
            f"damping leaves peaks {dh_pk[0]:.3f} % and {dh_pk[1]:.3f} % above them; IPOPT's "
            f"hinf design has two equal peaks ({hinf_pk[0]:.4f} % and {hinf_pk[1]:.4f} %, "
            "crosses), the exact minimax of Nishihara-Asami. The h2 design trades a "
            f"{100 * (fig_peaks[IPOPT_H2][1].max() / pk_a.max() - 1):.0f} % higher peak for the "
            "smallest mean square.",
            "(none: validation of the §4.2 design engine)",
        )
    )

    # ---------------------------------------------------------------- notes
    def worst(design, col):
        r = max(by_design[design], key=lambda x: abs(x[col]))
        return f"{r[col]:+.2e} (mass ratio {r[0]:g})"

    elapsed = time.perf_counter() - t0
    for d, what in ((IPOPT_HINF, "Nishihara-Asami"), (IPOPT_H2, "Warburton")):
        result.notes.append(
            f"Largest differences, {d} vs {what}: tuning ratio {worst(d, 5)}, damping ratio "
            f"{worst(d, 8)}, optimum value (relative) {worst(d, 11)}; issue 3 asks 1e-3."
        )
    r_dh = max(by_design[DEN_HARTOG], key=lambda x: x[11])
    result.notes += [
        f"Den Hartog's design against the exact hinf optimum: tuning ratio {worst(DEN_HARTOG, 5)},"
        f" damping ratio {worst(DEN_HARTOG, 8)}; its true peak exceeds the exact optimum by "
        f"{100 * r_dh[11]:.3f} % at mass ratio {r_dh[0]:g} (the fixed-point height "
        f"sqrt(1 + 2/mu) is a lower bound that no design attains).",
        f"hinf band {BAND_RATIO[0]:g}-{BAND_RATIO[1]:g} f_host; bounds: tuning ratio "
        f"{TUNING_RATIO_BOUNDS}, damping ratio {DAMPING_RATIO_BOUNDS}, none active at any "
        f"optimum (checked). {2 * len(mass_ratios)} IPOPT solves; study time {elapsed:.1f} s.",
    ]
    return result
