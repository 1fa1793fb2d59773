"""Example 7: absorbers designed on modes identified from a shaker test.

``studies/records/tail_boom_shaker_frf.uff`` holds measured FRFs (UFF 58, H1 with
coherence) of the bare tail boom: force at the hub, lateral displacements of nodes 8, 16
and 24 (the hub: the driving point). LSCF/LSFD (sdypy-EMA, the ``lab`` extra) identifies
its modes; with the driving point measured, the shapes are mass-normalised, so the
identified modes are a structure of their own (``ident.modal_model()``) and a modal host
at the three measured points, with every identified mode.

One absorber at the hub (5 % of the first mode's modal mass there) is tuned against the
first lateral mode: the objective is the peak hub amplification ``|x| k_ref / F`` over
40-80 Hz. The same command line identification: ``absorber-opt identify
studies/records/tail_boom_shaker_frf.uff``; with ``--write-modes DIR`` it writes these modes
as a model file, ``DIR/identified.toml``, that a ``[host] kind = "modal"`` study names.

Run: ``python docs/examples/ex07_identified_modes.py`` (about ten seconds).
"""

from pathlib import Path

import absorber_opt as ao
from absorber_opt.analysis.records import read_uff_frf

RECORDS = Path(__file__).resolve().parents[2] / "studies" / "records"
frf = read_uff_frf(RECORDS / "tail_boom_shaker_frf.uff")  # receptances, m/N
ident = ao.identify(frf, "lscf")
for r in range(ident.n_modes):
    print(
        f"mode {r + 1}: {ident.frequencies_hz[r]:.3f} Hz, zeta {ident.damping_ratios[r]:.4f},"
        f" modal mass at the hub {ident.modal_mass(r):.4f} kg"
    )

model = ident.modal_model()  # a ModalModel on the measured points, hub as attachment
hub = model.attachment_dof  # "n24", the driving point
host = ao.modes_host(model, list(model.dofs))  # every identified mode at every point
band = (40.0, 80.0)  # Hz, around the first lateral mode
prob = ao.DesignProblem(host)
prob.add_absorber(hub, mass_ratio=0.05, damping_ratio=(0.01, 0.5), tuning_hz=(40.0, 80.0))
prob.add_load_case({hub: 1.0}, frequencies_hz=[float(ident.frequencies_hz[0])])
prob.set_outputs({hub: 1.0})
prob.minimize("hinf", [band])
sol = prob.solve("ipopt")
if not sol.success:
    raise SystemExit(f"IPOPT failed: {sol.status}")
(a,) = sol.absorbers
bare = prob.evaluate([])
print(
    f"absorber at {hub}: m {a.mass:.4f} kg, k {a.stiffness:.5g} N/m, c {a.damping:.3f} N s/m "
    f"(tuning {a.tuning_hz:.2f} Hz, zeta {a.damping_ratio:.4f})"
)
print(f"peak hub amplification over {band[0]:g}-{band[1]:g} Hz: {bare:.3f} -> {sol.objective:.3f}")
