"""Thesis ch. 2: the slender test beam by four methods, its damping and its identification.

Reproduces Table 2.1-2 (natural frequencies: lumped parameter, Myklestad, continuous and
finite elements beside the thesis's columns and the experiment), Figures 2.1-4 and 2.1-5
(mode shapes, normalised as eq. A.3-6), Figures 2.1-6 and 2.1-8 (tip-to-tip receptance,
damped and undamped, with close-ups of the peaks), a convergence study, and the App. A
identification chain: the tip mass the thesis does not state, the Rayleigh coefficients,
the 3 dB damping and the FRF mode shapes, the static EI/K_t calibration.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from scipy.optimize import least_squares
from thesis_case import printed as thesis

from absorber_opt.analysis.identification import (
    FitResult,
    fit_parameter,
    half_power_damping,
    mac,
    mode_shapes_from_frf,
    rayleigh_damping_ratios,
    rayleigh_fit,
    static_calibration,
    static_regressors,
)
from absorber_opt.report import Discrepancy, Figure, StudyResult, Table, save_figure
from absorber_opt.structures import (
    continuous,
    fem,
    load_structure,
    lumped,
    modal,
    myklestad,
)
from absorber_opt.structures.assemble import assemble
from absorber_opt.structures.beam import Beam

METHODS = {"lumped": lumped, "myklestad": myklestad, "continuous": continuous, "fem": fem}
LABELS = {
    "lumped": "lumped parameter",
    "myklestad": "Myklestad",
    "continuous": "continuous (distributed)",
    "fem": "finite elements",
}
# the three discrete methods coincide at n = 10: styles that keep each visible
STYLE = {
    "lumped": dict(lw=3.0, alpha=0.5),
    "myklestad": dict(lw=1.5, ls="--"),
    "continuous": dict(lw=1.2),
    "fem": dict(lw=1.5, ls=":"),
}
N_SEGMENTS = 10  # as the thesis
TIP_MASS_BOUNDS_KG = (0.0, 0.5)
TWO_PI = 2 * np.pi


def identify_tip_mass(beam: Beam, method: str = "continuous", n: int = N_SEGMENTS) -> FitResult:
    """Tip mass that reproduces mode 1 of ``method``'s column of Table 2.1-2.

    The record in ``models/test_beam.toml`` (``[meta.tip_mass_identification]``) comes
    from ``identify_tip_mass(beam)``: the continuous model (no discretisation error)
    fitted to mode 1 of the thesis's continuous column. Mode 2 is reported, not fitted:
    no tip mass reproduces the thesis's ratio f2/f1 (see the study's discrepancies).
    """
    module = METHODS[method]

    def predict(tip_mass_kg: float) -> np.ndarray:
        return module.natural_frequencies(dataclasses.replace(beam, tip_mass=tip_mass_kg), n, 2)

    return fit_parameter(
        predict, thesis.TABLE_2_1_2_HZ[method], TIP_MASS_BOUNDS_KG, weights=[1.0, 0.0]
    )


def _pct(a: float, b: float) -> float:
    return 100.0 * (a / b - 1.0)


def run(out_dir: Path) -> StudyResult:
    """Thesis ch. 2: Table 2.1-2, Figs. 2.1-4/5/6/8, damping and tip-mass identification."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    beam = load_structure("test_beam")
    res = StudyResult(
        "beam",
        "Slender test beam: four methods, damping and identification (thesis ch. 2, App. A)",
    )
    T = thesis.TABLE_2_1_2_HZ
    n = N_SEGMENTS

    # ---------------------------------------------------------------- tip mass
    fits = {m: identify_tip_mass(beam, m) for m in METHODS}
    fit = fits["continuous"]
    rows = []
    for m, r in fits.items():
        rows.append(
            (
                LABELS[m],
                T[m][0],
                r.value,
                r.predicted_hz[1],
                T[m][1],
                100 * r.relative_residuals[1],
            )
        )
    res.tables.append(
        Table(
            "tip_mass_identification",
            "Tip mass fitted to mode 1 of each Table 2.1-2 column with that column's method "
            f"(n = {n}); the model file uses the continuous fit, {beam.tip_mass:.5g} kg",
            (
                "method",
                "target mode 1 (Hz)",
                "fitted tip mass (kg)",
                "mode 2 at that mass (Hz)",
                "thesis mode 2 (Hz)",
                "mode 2 residual (%)",
            ),
            tuple(rows),
            "Table 2.1-2",
        )
    )
    if abs(fit.value - beam.tip_mass) > 1e-4 * fit.value:
        res.notes.append(
            f"WARNING: the model file's tip mass {beam.tip_mass} kg differs from the "
            f"re-identified {fit.value:.6g} kg"
        )
    # a fit to both modes of the continuous column, to show what mode 2 costs mode 1
    fit_both = fit_parameter(
        lambda mt: continuous.natural_frequencies(dataclasses.replace(beam, tip_mass=mt), n, 2),
        T["continuous"],
        TIP_MASS_BOUNDS_KG,
    )
    f_fit = fit.predicted_hz
    scan = []
    for mt in np.linspace(0.0, 0.1, 41):
        fs = continuous.natural_frequencies(dataclasses.replace(beam, tip_mass=mt), n, 2)
        scan.append((fs[1] / fs[0], mt, _pct(fs[0], T["continuous"][0])))
    ratio_min, mass_at_min, mode1_err_at_min = min(scan)
    two_param = {}
    for key, scale in (
        ("root_stiffness", beam.root_stiffness),
        ("second_moment", beam.second_moment),
    ):

        def both(p, key=key, scale=scale):
            b2 = dataclasses.replace(beam, tip_mass=p[0], **{key: p[1] * scale})
            return continuous.natural_frequencies(b2, n, 2) / np.array(T["continuous"]) - 1

        sol = least_squares(both, [beam.tip_mass, 1.0], xtol=1e-12)
        two_param[key] = (sol.x[0], sol.x[1], float(np.max(np.abs(sol.fun))))
    ratio_fit = f_fit[1] / f_fit[0]
    thesis_ratio = T["continuous"][1] / T["continuous"][0]

    # ---------------------------------------------------------------- Table 2.1-2
    freqs = {m: mod.natural_frequencies(beam, n, 2) for m, mod in METHODS.items()}
    rows = []
    for i in range(2):
        for m in METHODS:
            rows.append(
                (
                    i + 1,
                    LABELS[m],
                    T[m][i],
                    freqs[m][i],
                    _pct(freqs[m][i], T[m][i]),
                    T["experimental"][i],
                    _pct(freqs[m][i], T["experimental"][i]),
                )
            )
    res.tables.append(
        Table(
            "table_2_1_2",
            f"Natural frequencies of the slender beam (n = {n}, tip mass {beam.tip_mass:.5g} kg)",
            (
                "mode",
                "method",
                "thesis (Hz)",
                "toolkit (Hz)",
                "vs thesis (%)",
                "experiment (Hz)",
                "vs experiment (%)",
            ),
            tuple(rows),
            "Table 2.1-2",
        )
    )

    # ---------------------------------------------------------------- damping
    damped = assemble(beam, "lumped", n)
    damped_fem = assemble(beam, "fem", n)
    alpha, beta = damped.rayleigh
    meas_f = np.array(beam.damping.frequencies_hz)
    meas_z = np.array(beam.damping.damping_ratios)
    a_meas, b_meas = rayleigh_fit(meas_f, meas_z)
    a_pr, b_pr = thesis.BEAM_RAYLEIGH_PRINTED["alpha"], thesis.BEAM_RAYLEIGH_PRINTED["beta"]
    z_printed = rayleigh_damping_ratios(a_pr, b_pr, meas_f)
    # frequencies at which the printed pair would satisfy zeta w = alpha + beta w^2
    implied = []
    for z, f in zip(meas_z, meas_f, strict=True):
        roots = np.roots([b_pr, -z, a_pr]).real / TWO_PI
        implied.append(float(roots[np.argmin(np.abs(roots - f))]))
    zeta_model = modal.modal_damping_ratios(damped, 2)
    # which column of Table 2.1-2, with the factor 2 dropped, comes closest to the print
    halves = {}
    for col, fcol in T.items():
        ah, bh = rayleigh_fit(fcol, meas_z)
        halves[col] = max(abs(_pct(ah / 2, a_pr)), abs(_pct(bh / 2, b_pr)))
    best_col = min(halves, key=halves.get)
    res.tables.append(
        Table(
            "rayleigh",
            "Rayleigh coefficients C = alpha M + beta K (eq. A.3-11/12) and the damping they give",
            ("case", "alpha (1/s)", "beta (s)", "zeta 1 at measured f1", "zeta 2 at measured f2"),
            (
                ("thesis, printed (App. A.5)", a_pr, b_pr, *z_printed),
                (
                    "eq. A.3-11 at the measured frequencies",
                    a_meas,
                    b_meas,
                    *rayleigh_damping_ratios(a_meas, b_meas, meas_f),
                ),
                (
                    f"eq. A.3-11 at the lumped model's frequencies (used, n = {n})",
                    alpha,
                    beta,
                    *rayleigh_damping_ratios(alpha, beta, meas_f),
                ),
                (
                    "half of eq. A.3-11 (zeta w = alpha + beta w^2), measured frequencies",
                    a_meas / 2,
                    b_meas / 2,
                    *rayleigh_damping_ratios(a_meas / 2, b_meas / 2, meas_f),
                ),
                ("measured (App. A.5)", None, None, *meas_z),
            ),
            "App. A.5",
        )
    )

    # ---------------------------------------------------------------- FRFs
    # one call per method and damping for all grids: the continuous model's modal
    # integrals dominate the cost and are computed once per call
    f_full = np.linspace(0.0, 200.0, 2001)
    zooms = []
    for i in range(2):
        lo = 0.93 * min(freqs["lumped"][i], T["experimental"][i])
        hi = 1.04 * max(freqs["continuous"][i], T["experimental"][i])
        zooms.append(np.linspace(lo, hi, 1601))
    grid = np.concatenate([f_full, *zooms])
    cuts = np.cumsum([f_full.size, zooms[0].size])
    h_und, h_dmp = {}, {}
    for m, mod in METHODS.items():
        h_und[m] = np.split(mod.tip_receptance(beam, grid, n), cuts)
        h_dmp[m] = np.split(mod.tip_receptance(beam, grid, n, rayleigh=(alpha, beta)), cuts)
    undamped_h = {m: np.abs(h[0]) for m, h in h_und.items()}
    damped_h = {m: np.abs(h[0]) for m, h in h_dmp.items()}
    fig, axes = plt.subplots(2, 1, figsize=(8, 7.5), sharex=True)
    for ax, data, kind in ((axes[0], undamped_h, "undamped"), (axes[1], damped_h, "damped")):
        for m in METHODS:
            ax.semilogy(f_full, data[m], label=LABELS[m], **STYLE[m])
        for fe in T["experimental"]:
            ax.axvline(fe, color="k", ls=":", lw=0.8)
        ax.set_ylabel("|h| tip / tip force (m/N)")
        ax.set_title(
            f"Tip-to-tip receptance, {kind}"
            + (
                f" (Rayleigh alpha = {alpha:.3f} 1/s, beta = {beta:.3e} s)"
                if kind == "damped"
                else ""
            )
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[1].set_xlabel("frequency (Hz)  (dotted: measured natural frequencies)")
    axes[1].set_xlim(0, 200)
    save_figure(fig, out_dir / "fig_2_1_6_tip_receptance.png")
    res.figures.append(
        Figure(
            "fig_2_1_6_tip_receptance.png",
            "Thesis Figure 2.1-6: magnitude of the tip displacement per tip force, 0-200 Hz, all "
            "four methods, undamped (top) and with the fitted Rayleigh damping (bottom). The "
            "lumped, Myklestad and FE (lumped mass) curves coincide (one discrete system).",
            "Figure 2.1-6",
        )
    )

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    closeups = []
    for ax, i in zip(axes, range(2), strict=True):
        fz = zooms[i]
        for m in METHODS:
            (line,) = ax.semilogy(fz, np.abs(h_und[m][i + 1]), lw=1, label=f"{LABELS[m]}, undamped")
            hd = h_dmp[m][i + 1]
            ax.semilogy(
                fz, np.abs(hd), lw=2, ls="--", color=line.get_color(), label=f"{LABELS[m]}, damped"
            )
            pk, zz = half_power_damping(fz, hd, peaks_hz=[freqs[m][i]])
            closeups.append((i + 1, LABELS[m], float(np.max(np.abs(hd))), pk[0], zz[0]))
        ax.axvline(T["experimental"][i], color="k", ls=":", lw=1, label="measured peak")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("|h| (m/N)")
        ax.set_title(f"Mode {i + 1} peak")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    save_figure(fig, out_dir / "fig_2_1_8_peaks.png")
    res.figures.append(
        Figure(
            "fig_2_1_8_peaks.png",
            "Thesis Figure 2.1-8: close-ups of the first and second resonance peaks of the "
            "tip receptance, undamped (solid; finite only through the sampling) and damped "
            "(dashed). The lumped, Myklestad and FE curves coincide under the FE (red) curve.",
            "Figure 2.1-8",
        )
    )
    res.tables.append(
        Table(
            "damped_peaks",
            "Damped peaks of the tip receptance and the 3 dB damping read from them "
            "(eq. A.3-8/9) against the measured ratios the Rayleigh damping was fitted to",
            ("mode", "method", "peak |h| (m/N)", "peak (Hz)", "3 dB zeta"),
            tuple(closeups)
            + tuple(
                (i + 1, "measured (App. A.5)", None, T["experimental"][i], meas_z[i])
                for i in range(2)
            ),
            "Figure 2.1-8, App. A.5",
        )
    )

    # ---------------------------------------------------------------- mode shapes
    shapes = {m: mod.mode_shapes(beam, n, 2) for m, mod in METHODS.items()}
    x = shapes["lumped"][0]
    # the App. A.3.1 procedure applied to the damped lumped model's FRF column (all
    # stations' response to the tip force), read at its damped peaks
    f_id = np.linspace(5.0, 200.0, 7801)
    M_, C_, K_ = damped.M, damped.C, damped.K
    tip = damped.index(damped.attachment_dof)
    column = np.stack(
        [
            np.linalg.solve(K_ - (TWO_PI * f) ** 2 * M_ + 1j * TWO_PI * f * C_, np.eye(n)[:, tip])
            for f in f_id
        ],
        axis=1,
    )
    peaks_id, zeta_id = half_power_damping(f_id, column[tip], max_peaks=2)
    shapes_id = mode_shapes_from_frf(f_id, column, peaks_id)
    x_fine = np.linspace(0.0, beam.length, 201)
    mac_rows = []
    for i in range(2):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for m in METHODS:
            xs, ph = shapes[m]
            if m == "continuous":
                raw = continuous.mode_function(beam, i, xs)
                scale = ph[-1, i] / raw[-1]
                ax.plot(
                    x_fine,
                    scale * continuous.mode_function(beam, i, x_fine),
                    "-",
                    lw=1.5,
                    label=LABELS[m],
                )
                ax.plot(xs, ph[:, i], "o", mfc="none", color=ax.lines[-1].get_color())
            else:
                ax.plot(
                    np.r_[0.0, xs],
                    np.r_[0.0, ph[:, i]],
                    "s--" if m == "fem" else ".-",
                    ms=4,
                    lw=1,
                    label=f"{LABELS[m]} (n = {n})",
                )
        ax.plot(
            x,
            shapes_id[:, i],
            "k^",
            ms=6,
            mfc="none",
            label="from the damped lumped FRF (App. A.3.1)",
        )
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("position from the clamp x (m)")
        ax.set_ylabel("deflection, normalised (eq. A.3-6) (-)")
        ax.set_title(f"Mode {i + 1}: {freqs['continuous'][i]:.2f} Hz (continuous)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        name = f"fig_2_1_{4 + i}_mode_{i + 1}.png"
        save_figure(fig, out_dir / name)
        res.figures.append(
            Figure(
                name,
                f"Thesis Figure 2.1-{4 + i}: mode {i + 1} of the slender beam by the four methods "
                f"at the {n} stations (continuous also as a curve), normalised to unit norm over "
                "the stations with the tip positive (eq. A.3-6), and the shape identified from the "
                "damped lumped model's FRF at its peak.",
                f"Figure 2.1-{4 + i}",
            )
        )
        for m in METHODS:
            mac_rows.append(
                (
                    i + 1,
                    LABELS[m],
                    float(mac(shapes[m][1][:, i], shapes["continuous"][1][:, i])[0, 0]),
                    float(np.max(np.abs(shapes[m][1][:, i] - shapes["continuous"][1][:, i]))),
                )
            )
        mac_rows.append(
            (
                i + 1,
                "from the damped lumped FRF",
                float(mac(shapes_id[:, i], shapes["lumped"][1][:, i])[0, 0]),
                float(np.max(np.abs(shapes_id[:, i] - shapes["lumped"][1][:, i]))),
            )
        )
    res.tables.append(
        Table(
            "mode_shapes_mac",
            "Mode shape correlation: MAC and largest difference of the normalised shapes "
            "against the continuous solution (the FRF-identified shape against the lumped model)",
            ("mode", "method", "MAC (-)", "max |difference| (-)"),
            tuple(mac_rows),
            "Figures 2.1-4, 2.1-5",
        )
    )
    res.tables.append(
        Table(
            "identification_check",
            "App. A.3 applied to the damped lumped model's FRF: natural frequencies and 3 dB "
            "damping ratios against the model's own",
            (
                "mode",
                "model f (Hz)",
                "FRF peak (Hz)",
                "model zeta (-)",
                "3 dB zeta (-)",
                "3 dB error (%)",
            ),
            tuple(
                (
                    i + 1,
                    freqs["lumped"][i],
                    peaks_id[i],
                    zeta_model[i],
                    zeta_id[i],
                    _pct(zeta_id[i], zeta_model[i]),
                )
                for i in range(2)
            ),
            "App. A.3",
        )
    )

    # ---------------------------------------------------------------- convergence
    ns = [2, 4, 5, 10, 20, 40, 80]
    ref = freqs["continuous"]
    conv = {
        "lumped": [lumped.natural_frequencies(beam, k, 2) for k in ns],
        "myklestad": [myklestad.natural_frequencies(beam, k, 2) for k in ns],
        "fem (lumped mass)": [fem.natural_frequencies(beam, k, 2) for k in ns],
        "fem (consistent mass)": [
            fem.natural_frequencies(beam, k, 2, mass="consistent") for k in ns
        ],
    }
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for i, ax in enumerate(axes):
        for name, vals in conv.items():
            err = np.abs(np.array([v[i] for v in vals]) / ref[i] - 1) * 100
            ax.loglog(ns, np.maximum(err, 1e-12), "o-" if "myk" not in name else "x--", label=name)
        ax.set_xticks(ns, [str(k) for k in ns])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("segments / elements n (-)")
        ax.set_ylabel(f"|f{i + 1} / f{i + 1},continuous - 1| (%)")
        ax.set_title(f"Mode {i + 1}: convergence to {ref[i]:.4f} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    save_figure(fig, out_dir / "fig_convergence.png")
    res.figures.append(
        Figure(
            "fig_convergence.png",
            "Convergence of the discrete methods to the continuous solution with the number of "
            "segments (lumped, Myklestad) or elements (FE with lumped or consistent mass); "
            "lumped-mass methods converge as 1/n^2, consistent-mass FE as 1/n^4.",
            "",
        )
    )
    res.tables.append(
        Table(
            "convergence",
            "Natural frequencies (Hz) against the number of segments / elements",
            ("n", *[f"{k} f{i + 1}" for k in conv for i in range(2)]),
            tuple(
                (k, *[float(conv[name][j][i]) for name in conv for i in range(2)])
                for j, k in enumerate(ns)
            )
            + (("continuous", *[float(ref[i]) for _ in conv for i in range(2)]),),
        )
    )

    # ---------------------------------------------------------------- static calibration
    EI, Kt = beam.bending_stiffness, beam.root_stiffness
    l1, l2 = 0.5, beam.length  # assumed layout: Figure A.1-1 is missing
    F1, F2 = 20.0, 10.0  # N, assumed
    loads, forces, points = [l1, l2], [F1, F2], [l1, l2]
    w_true = np.array(
        [
            F * static_regressors(a, points) @ [1 / EI, 1 / Kt]
            for a, F in zip(loads, forces, strict=True)
        ]
    )
    cal = static_calibration(loads, forces, points, w_true)
    # the printed [S] (A.1-3), rows w11, w12, w21, w22, signs as printed (upward w)
    S_printed = np.array(
        [
            [-F1 * l1**3 / 3, -F1 * l1**2],
            [F2 * l1**2 * (l1 - 3 * l2) / 6, -F2 * l1 * l2],
            [F1 * l2**2 * (l2 - 3 * l1) / 6, -F1 * l2 * l1],
            [-F2 * l2**3 / 3, -F2 * l2**2],
        ]
    )
    w_printed_order = -np.array([w_true[0, 0], w_true[1, 0], w_true[0, 1], w_true[1, 1]])
    z_pr, *_ = np.linalg.lstsq(S_printed, w_printed_order, rcond=None)
    res.tables.append(
        Table(
            "static_calibration",
            f"App. A.1 round trip on exact synthetic deflections (loads {F1:g} N at {l1:g} m and "
            f"{F2:g} N at {l2:g} m, measured at both points; layout assumed)",
            ("case", "EI (N m^2)", "K_t (N m/rad)"),
            (
                ("true (App. A.5)", EI, Kt),
                (
                    "w = [S] [1/EI, 1/K_t], consistent [S]",
                    cal.bending_stiffness,
                    cal.root_stiffness,
                ),
                ("with row 3 of [S] as printed", 1 / z_pr[0], 1 / z_pr[1]),
            ),
            "App. A.1",
        )
    )

    # ---------------------------------------------------------------- discrepancies
    d = res.discrepancies
    tp_k, tp_i = two_param["root_stiffness"], two_param["second_moment"]
    d.append(
        Discrepancy(
            "Rayleigh coefficients are half of what eq. A.3-11/12 gives",
            f"alpha = {a_pr} 1/s, beta = {b_pr:.4g} s (App. A.5)",
            f"alpha = {a_meas:.4f} 1/s, beta = {b_meas:.4e} s from 2 zeta w = alpha + beta w^2 at "
            f"the measured frequencies; the damped models use alpha = {alpha:.4f}, "
            f"beta = {beta:.4e} fitted at the lumped model's own frequencies",
            f"The printed pair gives zeta = {z_printed[0]:.5f}, {z_printed[1]:.5f} at the measured "
            f"frequencies, about half of the measured {meas_z[0]}, {meas_z[1]}. Halving our fit "
            f"gives {a_meas / 2:.4f}, {b_meas / 2:.4e} ({_pct(a_meas / 2, a_pr):+.2f} %, "
            f"{_pct(b_meas / 2, b_pr):+.2f} %): close to but not exactly the printed pair; the "
            f"closest column of Table 2.1-2 is '{best_col}' (largest difference "
            f"{halves[best_col]:.2f} %), so no frequency set reproduces it exactly. Read with "
            f"zeta w = alpha + beta w^2, the printed pair implies modes at {implied[0]:.2f} and "
            f"{implied[1]:.2f} Hz instead of {meas_f[0]}, {meas_f[1]} Hz. The thesis evidently "
            "dropped the factor 2 of eq. A.3-11 (zeta w instead of 2 zeta w) and used slightly "
            "different frequencies; we follow the equation.",
        )
    )
    d.append(
        Discrepancy(
            "Unknown vector of the static calibration printed garbled (eq. A.1-3)",
            "z = [1, EI, 1, K_t]",
            "w = [S] [1/EI, 1/K_t] (two unknowns; the rows of [S] multiply the compliances)",
            "Each row of [S] has two entries, F x^2 (x - 3l)/6 and -F l x, which multiply 1/EI "
            "and 1/K_t in eq. A.1-1 and A.1-2; a four-entry z cannot multiply a 4 x 2 matrix. "
            f"Also, row 3 prints F1 l2^2 (l2 - 3 l1)/6 where beam theory (A.2-2, and Maxwell "
            "reciprocity with row 2) gives F1 l1^2 (l1 - 3 l2)/6: with the printed row, exact "
            f"data give EI = {1 / z_pr[0]:.1f} N m^2 and K_t = {1 / z_pr[1]:.0f} N m/rad instead "
            f"of {EI:.1f} and {Kt:.0f} (layout l1 = {l1}, l2 = {l2} m assumed; the consistent "
            f"[S] recovers {cal.bending_stiffness:.1f} and {cal.root_stiffness:.0f}).",
        )
    )
    dx = beam.length / n
    d.append(
        Discrepancy(
            "Myklestad field matrix, eq. 2.1.2-2: row 2, column 3",
            "theta_i^f (rotation at i+1 per unit FORCE at i+1)",
            "theta_i^M = dx / EI (rotation per unit MOMENT), as in row 1 (w^M) and row 2, col. 4",
            "The entry multiplies the moment M_i, so it must be in rad/(N m); theta^f = "
            f"dx^2/(2 EI) is in rad/N and, with dx = {dx:g} m, {dx / 2:g} times theta^M. With "
            "theta^M the transfer-matrix frequencies equal the lumped-parameter model's "
            f"(here {freqs['myklestad'][0]:.6f} vs {freqs['lumped'][0]:.6f} Hz), as they must "
            "for the same masses on the same massless beam.",
        )
    )
    d.append(
        Discrepancy(
            "Sign slip in the half-power formula (eq. A.3-9)",
            "zeta = (omega_a - omega_b) / (2 omega_d)",
            "zeta = (omega_b - omega_a) / (2 omega_d), omega_b > omega_a",
            "As printed the damping ratio is negative for omega_a < omega_b (the usual "
            "labelling, Inman). Applied to the damped lumped model's FRF the corrected formula "
            f"gives zeta = {zeta_id[0]:.5f}, {zeta_id[1]:.5f} against the model's "
            f"{zeta_model[0]:.5f}, {zeta_model[1]:.5f} (the method's own error is ~2 zeta^2 plus "
            "the other mode's background).",
        )
    )
    d.append(
        Discrepancy(
            "Tip mass not stated",
            "a tip mass (accelerometer) is modelled (eq. 2.1.1-2, 2.1.3-6) but never given",
            f"tip mass = {beam.tip_mass:.5g} kg, identified (models/test_beam.toml)",
            f"fit_parameter on the continuous model to mode 1 of the thesis's continuous column "
            f"({T['continuous'][0]} Hz) gives {fit.value:.6g} kg; mode 1 of the lumped, "
            f"Myklestad and FE columns, each fitted with its own method (n = {n}), gives "
            f"{fits['lumped'].value:.5g}, {fits['myklestad'].value:.5g} and "
            f"{fits['fem'].value:.5g} kg: one tip mass underlies all four columns. With it, "
            "mode 1 of every method is within "
            f"{max(abs(_pct(freqs[m][0], T[m][0])) for m in METHODS):.3f} % of its column and "
            f"mode 2 within {max(abs(_pct(freqs[m][1], T[m][1])) for m in METHODS):.3f} %.",
        )
    )
    d.append(
        Discrepancy(
            "Mode 2 of Table 2.1-2 is low for the stated beam properties",
            f"continuous column f2/f1 = {thesis_ratio:.4f}",
            f"f2/f1 = {ratio_fit:.4f} at the tip mass that matches mode 1",
            "No tip mass reproduces both modes of any column: with the mass that matches mode "
            "1, every method's mode 2 is about 0.2 % above its column, and the best fit to both "
            f"continuous modes ({fit_both.value:.5g} kg) leaves "
            f"{100 * fit_both.relative_residuals[0]:+.3f} % / "
            f"{100 * fit_both.relative_residuals[1]:+.3f} %, spoiling mode 1 (the continuous "
            f"model's f2/f1 has its minimum {ratio_min:.4f} near {mass_at_min:.3g} kg, where "
            f"mode 1 is {mode1_err_at_min:+.1f} % off). A second free parameter closes the gap: "
            "tip mass "
            f"{tp_k[0]:.4g} kg with K_t x {tp_k[1]:.4f}, or {tp_i[0]:.4g} kg with "
            f"I x {tp_i[1]:.4f} "
            "reproduce both continuous modes (max residual "
            f"{max(v[2] for v in two_param.values()):.1e}); the thesis states K_t and I, so we "
            "keep them. An unmodelled rotary inertia of the accelerometer is another candidate.",
        )
    )
    d.append(
        Discrepancy(
            "The three discrete columns of Table 2.1-2 differ although they are one system",
            f"lumped {T['lumped'][0]}, Myklestad {T['myklestad'][0]}, FE {T['fem'][0]} Hz",
            f"{freqs['lumped'][0]:.6f}, {freqs['myklestad'][0]:.6f}, {freqs['fem'][0]:.6f} Hz",
            "With n = 10 the lumped-parameter model, Myklestad's transfer matrices and Hermite "
            "beam elements with lumped (NASTRAN default) mass are the same discrete system: "
            "ours agree to 1e-9 Hz. The thesis's 0.003-0.03 % differences are numerical "
            "(root-search tolerance) or NASTRAN modelling details; a consistent-mass FE model "
            f"would give {conv['fem (consistent mass)'][3][0]:.4f} / "
            f"{conv['fem (consistent mass)'][3][1]:.4f} Hz, far closer to the continuous column, "
            "so the thesis's FE column used lumped mass.",
        )
    )
    res.notes.append(
        f"Damped models: C = alpha M + beta K with alpha = {alpha:.5g} 1/s, beta = {beta:.5g} s "
        f"(lumped, n = {n}); modal damping ratios {zeta_model[0]:.5f}, {zeta_model[1]:.5f}; the "
        f"FE model's own fit gives {damped_fem.rayleigh[0]:.5g}, {damped_fem.rayleigh[1]:.5g}. "
        "The continuous and Myklestad damped curves use the lumped model's coefficients."
    )
    res.notes.append(
        "App. A.3.1 reads the shapes from 'the normalised magnitude of the transfer function' "
        "at the peak; a magnitude loses the sign of the nodes' motion (mode 2 changes sign "
        "along the beam), so the toolkit uses the quadrature (imaginary) part of the "
        "receptance, which eq. A.3-5 makes proportional to the mode shape with its sign."
    )
    res.notes.append(
        "The mode shapes are compared at the 10 stations x = 0.1..1 m, the thesis's measuring "
        "points; eq. A.3-6 normalises over the points sampled, so the normalised values depend "
        "on the point set."
    )
    for t in res.tables:
        t.write(out_dir)
    return res
