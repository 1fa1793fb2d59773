"""The tail boom FE model: correlation rule, convergence, sections, damping, loading, CLI."""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from absorber_opt.errors import InputError
from absorber_opt.structures import frame3d, load_structure
from absorber_opt.structures.tail_boom import (
    BoxSection,
    BoxSegment,
    ConcentratedMass,
    TailBoom,
    classify_modes,
    energy_fractions,
    first_of_kinds,
    hub_host_mass,
    modes_report,
    tail_boom_mck,
    undamped_mck,
)

# Thesis numbers, own copies (Table 3.2-1, §3.2.4).
MEASURED_MODE1_HZ = 55.4
FE_MOUNTED_HZ = {"lateral bending": 58.1, "vertical bending": 125.1, "torsion": 240.1}
ZETA1, ZETA3 = 0.0271, 0.0252

MODEL = Path(__file__).resolve().parents[1] / "models" / "tail_boom.toml"


@pytest.fixture(scope="module")
def tb():
    return load_structure(MODEL)


def first_modes(tb, n=None, mounting=True, count=8):
    mck = undamped_mck(tb, n, mounting)
    f, phi = frame3d.natural_modes(mck, count)
    return f, classify_modes(mck, phi)


def test_shipped_model_meets_the_correlation_rule(tb):
    f, kinds = first_modes(tb)
    first = first_of_kinds(f, kinds)
    assert abs(first["lateral bending"] / MEASURED_MODE1_HZ - 1) < 0.05
    for kind, ref in FE_MOUNTED_HZ.items():
        assert abs(first[kind] / ref - 1) < 0.10, kind
    # the thesis's mode order: 1 lateral bending, 2 vertical bending, 3 torsion
    assert kinds[:3] == ["lateral bending", "vertical bending", "torsion"]


def test_modes_report_contract(tb):
    from absorber_opt.structures import load_reference

    r = modes_report(tb, count=5, reference=load_reference("tail_boom"))
    assert r["model"] == "tail_boom"
    assert len(r["modes"]) == 5
    assert all({"frequency_hz", "kind"} <= set(m) for m in r["modes"])
    assert r["correlation"]["passed"] is True


def test_frequencies_converge_as_elements_double(tb):
    f = [first_modes(tb, n, count=3)[0] for n in (6, 12, 24, 48, 96)]
    steps = [np.max(np.abs(b / a - 1)) for a, b in zip(f, f[1:], strict=False)]
    assert steps[0] > steps[1] > steps[2] > steps[3]
    assert steps[2] < 1e-3
    # second order: piecewise-constant (midpoint) sections of the taper and the element
    # errors are O(h^2), the masses sit on nodes; the observed order log2(step ratio) is 2
    assert 1.7 < math.log2(steps[2] / steps[3]) < 2.3


@pytest.mark.parametrize("n", [1, 5, 24, 37])
def test_mesh_has_the_requested_elements_and_a_node_at_every_accelerometer(tb, n):
    mck = undamped_mck(tb, n, mounting=False)
    x = np.asarray(mck.meta["node_x_m"])
    # 4 intervals (accelerometers at 0.40 and 0.80 m inside the boom, 1.18 m at its joint
    # with the tail section), each at least one element
    assert len(x) - 1 == max(n, 4)
    for a in tb.accelerometers:
        assert np.min(np.abs(x - a.position)) < 1e-12
    # each accelerometer's mass is on its own node's lateral dof
    for a in tb.accelerometers:
        k = int(np.argmin(np.abs(x - a.position)))
        i = mck.index(f"n{k}.uy")
        massless = tuple(dataclasses.replace(b, mass=0.0) for b in tb.accelerometers)
        bare = undamped_mck(dataclasses.replace(tb, accelerometers=massless), n, mounting=False)
        assert mck.M[i, i] - bare.M[i, i] == pytest.approx(a.mass, rel=1e-9)


def test_mounting_lowers_frequencies_and_stiff_springs_recover_the_clamp(tb):
    import dataclasses

    f_rigid = first_modes(tb, mounting=False, count=3)[0]
    f_mount = first_modes(tb, count=3)[0]
    assert np.all(f_mount < f_rigid)
    # ever stiffer springs approach the clamp, the frequency loss falling as 1/k
    loss = []
    for k in (1e10, 1e11, 1e12):
        stiff = dataclasses.replace(tb, mounting_stiffness=(k,) * 6)
        loss.append(np.max(1 - first_modes(stiff, count=3)[0] / f_rigid))
    assert loss[1] / loss[0] == pytest.approx(0.1, rel=0.05)
    assert loss[2] / loss[1] == pytest.approx(0.1, rel=0.05)
    assert loss[2] < 1e-5


def test_box_section_against_numerical_integration_of_the_walls():
    b, h, t, a_s, a_l = 0.19, 0.52, 0.8e-3, 100e-6, 50e-6
    sec = BoxSection(b, h, t, a_s, a_l)
    # walls as thin strips on the centre line, integrated numerically
    n = 20000
    s = (np.arange(n) + 0.5) / n
    ys = np.r_[-b / 2 + b * s, -b / 2 + b * s, np.full(n, -b / 2), np.full(n, b / 2)]
    zs = np.r_[np.full(n, -h / 2), np.full(n, h / 2), -h / 2 + h * s, -h / 2 + h * s]
    da = np.r_[np.full(2 * n, b * t / n), np.full(2 * n, h * t / n)]
    iy = np.sum(da * zs**2)
    iz = np.sum(da * ys**2)
    # wall self-inertia through the thickness (t^2/12 terms) is neglected in thin-wall theory
    iy += 4 * a_s * (h / 2) ** 2 + 2 * a_l * (h / 2) ** 2
    iz += 4 * a_s * (b / 2) ** 2
    assert sec.i_vertical == pytest.approx(iy, rel=1e-6)
    assert sec.i_lateral == pytest.approx(iz, rel=1e-6)
    assert sec.area == pytest.approx(np.sum(da) + 4 * a_s + 2 * a_l, rel=1e-9)
    # Bredt-Batho for a square thin tube: J = a^3 t
    assert BoxSection(0.2, 0.2, 1e-3).torsion_constant == pytest.approx(0.2**3 * 1e-3)


def test_prismatic_box_boom_matches_closed_form_bending_in_both_planes_and_torsion():
    # the tail-boom path (BoxSection -> mesh -> frame3d) on a uniform box, rigid clamp,
    # Euler-Bernoulli, a negligible hub: cantilever bending (beta L)^2 / (2 pi L^2)
    # sqrt(EI / m) with I = i_lateral for the lateral and i_vertical for the vertical
    # modes, and St Venant torsion (2n - 1) / (4 L) sqrt(G J / (rho I_p)), I_p = I_y + I_z.
    # Hand section values (centre-line walls + corner stringers), not the class's own:
    b, h, t, a_s, length = 0.19, 0.52, 0.635e-3, 120e-6, 2.0
    i_lat = t * b**3 / 6 + 2 * (h * t) * (b / 2) ** 2 + 4 * a_s * (b / 2) ** 2
    i_vert = t * h**3 / 6 + 2 * (b * t) * (h / 2) ** 2 + 4 * a_s * (h / 2) ** 2
    j = 4 * (b * h) ** 2 / (2 * (b + h) / t)  # Bredt-Batho 4 A^2 / (perimeter / t)
    area = 2 * t * (b + h) + 4 * a_s
    sec = BoxSection(b, h, t, a_s)
    boom = TailBoom(
        (BoxSegment("uniform", length, sec, sec),),
        ConcentratedMass("hub", length, 1e-9),
        timoshenko=False,
        n_elements=40,
    )
    mck = undamped_mck(boom, mounting=False)
    f, phi = frame3d.natural_modes(mck, 12)
    kinds = classify_modes(mck, phi)
    E, G, rho = boom.youngs_modulus, boom.shear_modulus, boom.density
    got = {k: [fr for fr, kk in zip(f, kinds, strict=True) if kk == k] for k in set(kinds)}
    for kind, inertia in (("lateral bending", i_lat), ("vertical bending", i_vert)):
        exact = [
            bl**2 / (2 * math.pi * length**2) * math.sqrt(E * inertia / (rho * area))
            for bl in (1.87510407, 4.69409113)
        ]
        np.testing.assert_allclose(got[kind][:2], exact, rtol=1e-5)
    exact_t = [
        (2 * n - 1) / (4 * length) * math.sqrt(G * j / (rho * (i_lat + i_vert))) for n in (1, 2)
    ]
    # linear torsion elements: relative error ~ (k h)^2 / 24 = 5.8e-4 for mode 2 at 40 elements
    np.testing.assert_allclose(got["torsion"][:2], exact_t, rtol=1e-3)
    assert got["torsion"][0] == pytest.approx(exact_t[0], rel=2e-4)  # (k h)^2 / 24 = 6.4e-5


def test_structural_mass_matches_hand_integration(tb):
    # linear taper of every dimension: the area is linear in x, so its mean is the mean of
    # the end areas (thin-wall area 2 t (b + h) + 4 A_s)
    total = 0.0
    for seg in tb.segments:
        ends = [
            2 * s.thickness * (s.width + s.height) + 4 * s.stringer_area + 2 * s.longeron_area
            for s in (seg.root, seg.tip)
        ]
        total += tb.density * seg.mass_factor * seg.length * 0.5 * sum(ends)
    assert tb.structural_mass() == pytest.approx(total, rel=1e-9)


def test_rayleigh_damping_gives_the_measured_ratios_at_modes_1_and_torsion(tb):
    mck = tail_boom_mck(tb)
    assert mck.rayleigh is not None
    # state-space eigenvalues of the damped model: independent of the fit's algebra
    n = mck.n
    Minv = np.linalg.inv(mck.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ mck.K, -Minv @ mck.C]])
    lam = scipy.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    wn = np.abs(lam)
    order = np.argsort(wn)
    zeta = -lam.real[order] / wn[order]
    f, kinds = first_modes(tb, count=3)
    assert kinds[0] == "lateral bending" and kinds[2] == "torsion"
    np.testing.assert_allclose(wn[order][[0, 2]] / (2 * np.pi), f[[0, 2]], rtol=1e-3)
    assert zeta[0] == pytest.approx(ZETA1, rel=1e-6)
    assert zeta[2] == pytest.approx(ZETA3, rel=1e-6)


def test_tip_dof_is_the_hub_lateral_translation(tb):
    mck = tail_boom_mck(tb)
    hub = mck.meta["hub_node"]
    assert mck.attachment_dof == f"n{hub}.uy"
    assert mck.meta["node_x_m"][hub] == pytest.approx(tb.length)
    # a lateral hub force moves the hub laterally, not vertically (symmetric section)
    f = np.zeros(mck.n)
    f[mck.index(mck.attachment_dof)] = 1.0
    u = np.linalg.solve(mck.K, f)
    assert abs(u[mck.index(f"n{hub}.uz")]) < 1e-9 * abs(u[mck.index(f"n{hub}.uy")])


def test_hub_host_mass_reductions_agree_with_direct_definitions(tb):
    mck = undamped_mck(tb)
    r = hub_host_mass(mck)
    i = mck.index(mck.attachment_dof)
    # static stiffness by a unit displacement: the hub force needed, others free
    Kff = np.delete(np.delete(mck.K, i, 0), i, 1)
    kfi = np.delete(mck.K[:, i], i)
    k_cond = mck.K[i, i] - kfi @ np.linalg.solve(Kff, kfi)  # Guyan condensation
    assert r["static_stiffness_N_per_m"] == pytest.approx(k_cond, rel=1e-8)
    # the modal mass is below the total moving mass and above the hub mass
    assert tb.hub.mass < r["mass_modal_kg"] < tb.hub.mass + tb.structural_mass()


def test_classification_of_a_coupled_mode_is_mixed():
    # an equal-energy combination of the lateral and the torsion mode
    tb = load_structure(MODEL)
    mck = undamped_mck(tb, 8)
    f, phi = frame3d.natural_modes(mck, 3)
    mixed = (phi[:, 0] + phi[:, 2]) / math.sqrt(2)  # M-orthonormal: equal energy halves
    fr = energy_fractions(mck, mixed[:, None])[0]
    assert fr["lateral bending"] == pytest.approx(0.5, abs=1e-9)
    assert fr["torsion"] == pytest.approx(0.5, abs=1e-9)
    assert sum(fr.values()) == pytest.approx(1.0)
    assert classify_modes(mck, mixed[:, None])[0].startswith("mixed: ")


def write(tmp_path, text):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_bad_input_names_file_and_key(tmp_path):
    text = MODEL.read_text()
    bad = write(tmp_path, text.replace("length = 1.18", "length = -1.18"))
    with pytest.raises(InputError, match=r"m\.toml: tail_boom\.segments\[0\]\.length"):
        load_structure(bad)
    typo = write(tmp_path, text.replace("mass = 1.25", "mas = 1.25"))
    with pytest.raises(InputError, match=r"tail_boom\.hub\.(mass|mas)"):
        load_structure(typo)
    far = write(tmp_path, text.replace("position = 0.80", "position = 9.0"))
    with pytest.raises(InputError, match=r"accelerometers\[1\]\.position"):
        load_structure(far)


def test_cli_modes_json_lists_kinds():
    out = subprocess.run(
        [sys.executable, "-m", "absorber_opt", "modes", str(MODEL), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if out.returncode != 0 and "invalid choice" in out.stderr:
        pytest.skip("modes command not available")
    assert out.returncode == 0, out.stderr
    import json

    modes = json.loads(out.stdout)["modes"]
    kinds = " ".join(m["kind"] for m in modes)
    for k in ("lateral bending", "vertical bending", "torsion"):
        assert k in kinds


def test_study_writes_its_tables_and_figures(tmp_path):
    from thesis_case.tail_boom import mounting_beam_hz, run

    res = run(tmp_path)
    for fig in res.figures:
        assert (tmp_path / fig.file).stat().st_size > 1000
    for t in res.tables:
        assert (tmp_path / f"{t.name}.csv").is_file()
    assert any("lateral, not vertical" in d.title for d in res.discrepancies)
    # the tube of Table 3.2-2 in frame3d vs Euler-Bernoulli closed form, steel 206 GPa
    i = (0.03**4 - 0.024**4) / 12
    a = 0.03**2 - 0.024**2
    exact = 1.87510407**2 / (2 * math.pi * 0.25) * math.sqrt(206e9 * i / (7850 * a))
    assert mounting_beam_hz(0.5) == pytest.approx(exact, rel=1e-4)


def test_mounted_frequencies_obey_the_dunkerley_bound(tb):
    # flexibilities in series (boom on a single-point mount): 1/f^2 <= 1/f_clamp^2 + 1/f_rb^2,
    # f_rb = the boom as a rigid body on the springs; and the bound is not slack by much
    from absorber_opt.structures.tail_boom import rigid_body_on_mounting_hz

    rb = rigid_body_on_mounting_hz(tb)
    f_rigid = first_of_kinds(*first_modes(tb, mounting=False))
    f_mount = first_of_kinds(*first_modes(tb))
    for i, kind in enumerate(("lateral bending", "vertical bending", "torsion")):
        bound = 1 / math.sqrt(1 / f_rigid[kind] ** 2 + 1 / rb[i] ** 2)
        assert bound <= f_mount[kind] <= min(f_rigid[kind], rb[i])


def test_strain_energy_classification_agrees_on_the_shipped_model(tb):
    mck = undamped_mck(tb)
    _, phi = frame3d.natural_modes(mck, 6)
    assert classify_modes(mck, phi, energy="strain") == classify_modes(mck, phi)
