"""Absorbers anywhere on a modal host: load cases, outputs, stroke and mass constraints.

The problem is built by verbs like :class:`~absorber_opt.design.problem.DesignProblem`
(whose free-variable scaling it reuses: every free quantity is ``s in [0, 1]``)::

    prob = ModalDesignProblem(modal_host(mck, ["n24.uy", "n24.uz"], n_modes=30))
    prob.add_absorber("n24.uy", mass_ratio=(0.2, 0.25), damping_ratio=(0.005, 0.5),
                      tuning_hz=(15.0, 25.0))
    prob.add_load_case({"n24.uy": 1.0, "n24.uz": 0.3j}, frequencies_hz=[20.0, 40.0])
    prob.set_outputs({"n24.uy": 1.0})
    prob.minimize("drive")
    prob.subject_to(stroke_m=0.002, total_mass_kg=0.6)
    sol = prob.solve()

Objectives (dimensionless, ``|x| k_ref / |F|`` with ``k_ref`` the host's reference
stiffness and ``|F|`` the largest force of the load case):

- ``"drive"``: sum over load cases, their frequencies and the weighted outputs;
- ``"hinf"``: the peak over frequency bands of the weighted outputs under the first load
  case, in epigraph form on a grid refined at the true peaks until they are within ``rtol``.

Constraints: each absorber's stroke (displacement relative to its attachment, m) at every
load case's frequencies below ``stroke_m``; the total added mass below ``total_mass_kg``.
The coupled response is :func:`absorber_opt.design.modal_host.coupled_parts`: one formula
for the CasADi NLP and the numpy evaluation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.design.modal_host import ModalHost, coupled_response
from absorber_opt.design.problem import DesignProblem
from absorber_opt.design.result import ActiveConstraint, Solution

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LoadCase:
    """Harmonic forces (N, complex amplitudes) at points, at each of its frequencies (Hz)."""

    forces: dict[str, complex]
    frequencies_hz: tuple[float, ...]
    weights: tuple[float, ...]
    name: str = ""

    @property
    def scale_N(self) -> float:
        return max(abs(v) for v in self.forces.values())


@dataclass
class ModalDesignProblem:
    """Absorbers at points of a :class:`ModalHost`; see the module docstring."""

    host: ModalHost
    at: list[str] = field(default_factory=list)
    load_cases: list[LoadCase] = field(default_factory=list)
    outputs: dict[str, float] = field(default_factory=dict)
    kind: str = "drive"
    bands_hz: tuple[tuple[float, float], ...] = ()
    stroke_m: float | None = None
    total_mass_kg: float | None = None
    options: dict = field(default_factory=dict)  # extra nlpsol options, e.g. ipopt.tol

    def __post_init__(self) -> None:
        # the free-variable machinery of the 1-DOF problem, on the reference mass
        self._vars = DesignProblem(Host(self.host.reference_mass, 1.0, 0.0))

    # ------------------------------------------------------------------ verbs
    def add_absorber(self, at: str, mass_ratio, damping_ratio, tuning_hz) -> int:
        """An absorber at point ``at``; mass ratio relative to the host's reference mass."""
        self.host.index(at)
        self.at.append(at)
        return self._vars.add_absorber(mass_ratio, damping_ratio, tuning_hz)

    def add_load_case(self, forces: dict, frequencies_hz: Sequence[float], weights=None, name=""):
        for p in forces:
            self.host.index(p)
        w = tuple(float(x) for x in (weights or [1.0] * len(frequencies_hz)))
        f = tuple(float(x) for x in frequencies_hz)
        self.load_cases.append(LoadCase({p: complex(v) for p, v in forces.items()}, f, w, name))

    def set_outputs(self, outputs: dict[str, float]) -> None:
        for p in outputs:
            self.host.index(p)
        self.outputs = {p: float(w) for p, w in outputs.items()}

    def minimize(self, kind: str = "drive", bands_hz: Sequence[tuple[float, float]] = ()):
        if kind not in ("drive", "hinf"):
            raise ValueError(f"objective must be 'drive' or 'hinf', got {kind!r}")
        if kind == "hinf" and not bands_hz:
            raise ValueError("hinf needs bands_hz")
        self.kind, self.bands_hz = kind, tuple((float(a), float(b)) for a, b in bands_hz)
        return self

    def subject_to(self, *, stroke_m: float | None = None, total_mass_kg: float | None = None):
        self.stroke_m, self.total_mass_kg = stroke_m, total_mass_kg
        return self

    # ------------------------------------------------------------------ evaluation
    @property
    def variables(self):
        return self._vars.variables

    def absorbers_at(self, s) -> tuple[Absorber, ...]:
        return self._vars.absorbers_at(s)

    def _outs(self) -> tuple[list[str], np.ndarray]:
        outs = self.outputs or {self.host.reference: 1.0}
        return list(outs), np.array(list(outs.values()))

    def response(self, absorbers, frequency_hz, case: LoadCase):
        """Outputs (n_out, n_f) and strokes (n_abs, n_f), complex, m (numpy)."""
        names, _ = self._outs()
        return coupled_response(self.host, frequency_hz, absorbers, self.at, case.forces, names)

    def evaluate(self, absorbers: Sequence[Absorber]) -> float:
        """The objective of a design (numpy; for hinf the peak on a dense grid, refined)."""
        _, wo = self._outs()
        k = self.host.reference_stiffness
        if self.kind == "drive":
            total = 0.0
            for c in self.load_cases:
                x, _ = self.response(absorbers, c.frequencies_hz, c)
                total += float(np.dot(c.weights, wo @ np.abs(x))) * k / c.scale_N
            return total
        return float(self.peaks(absorbers)[1].max())

    def peaks(self, absorbers, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
        """Local maxima (Hz, value) of the weighted hinf response over the bands."""
        c = self.load_cases[0]
        _, wo = self._outs()
        fs, vs = [], []
        for lo, hi in self.bands_hz:
            f = np.linspace(lo, hi, n)
            x, _ = self.response(absorbers, f, c)
            a = np.max(np.abs(x) * wo[:, None], axis=0) * self.host.reference_stiffness / c.scale_N
            i = [j for j in range(len(f)) if (j == 0 or a[j] >= a[j - 1])
                 and (j == len(f) - 1 or a[j] >= a[j + 1])]  # fmt: skip
            fs += [f[j] for j in i]
            vs += [a[j] for j in i]
        return np.array(fs), np.array(vs)

    # ------------------------------------------------------------------ solve
    def solve(self, method: str = "ipopt", rtol: float = 1e-6, max_rounds: int = 30) -> Solution:
        """Solve with IPOPT (exact derivatives); hinf by epigraph refinement."""
        if method not in ("ipopt", "penalty"):
            raise ValueError(
                f"the modal problem is solved with 'ipopt' or 'penalty', not {method!r}"
            )
        if not self.at or not self.load_cases:
            raise ValueError("the problem needs absorbers and a load case")
        if method == "penalty":
            return self._penalty(rtol=rtol, max_cycles=max_rounds)
        t0 = time.perf_counter()
        points = None
        if self.kind == "hinf":
            points = np.concatenate([np.linspace(lo, hi, 60) for lo, hi in self.bands_hz])
        x0, iterations = self._vars.start(), 0
        for _ in range(max_rounds if self.kind == "hinf" else 1):
            r, nlp = self._ipopt(points, x0)
            iterations += r["iterations"]
            s = self._polish(r)
            if self.kind != "hinf" or not r["success"]:
                break
            fp, ap = self.peaks(self.absorbers_at(s))
            if ap.max() ** 2 <= r["x"][-1] * (1 + rtol):
                break
            points = np.concatenate([points, fp[ap**2 > r["x"][-1]]])
            x0 = np.append(s, ap.max() ** 2)
        absorbers = self.absorbers_at(s)
        return Solution(
            method="ipopt",
            host=self.host.reference_host(),
            absorbers=absorbers,
            objective=self.evaluate(absorbers),
            objective_kind=self.kind,
            success=r["success"],
            status=r["status"],
            iterations=iterations,
            max_constraint_violation=max(0.0, self.violation(absorbers)),
            wall_time_s=time.perf_counter() - t0,
            active_constraints=self._active(s, r, nlp),
            variables=tuple(v.label for v in self.variables),
            values=self._vars.values_at(s),
        )

    def _penalty(self, rtol: float = 1e-6, max_cycles: int = 30, gamma: float = 10.0):
        """The exterior penalty method of :mod:`absorber_opt.design.solvers.penalty` on this
        NLP: ``F + p sum max(0, g)^2`` with the box ``0 <= s <= 1`` among the ``g``, BFGS
        with CasADi gradients, ``p`` grown by ``gamma``; hinf in epigraph form with the true
        peaks added to the grid each cycle."""
        import casadi as cs
        import scipy.optimize

        from absorber_opt.design.result import Cycle

        t0 = time.perf_counter()
        nvar, hinf = len(self.variables), self.kind == "hinf"
        points = None
        if hinf:
            points = np.concatenate([np.linspace(lo, hi, 60) for lo, hi in self.bands_hz])
        z = self._vars.start()
        if hinf:
            z = np.append(z, self.evaluate(self.absorbers_at(z)) ** 2)

        def build(points_hz):
            x, f, g, _ = self._nlp(points_hz)
            p = cs.MX.sym("p")
            box = cs.vertcat(x[:nvar] - 1.0, -x[:nvar])
            phi = f + p * cs.sumsqr(cs.fmax(0, cs.vertcat(g, box)))
            return cs.Function("phi", [x, p], [phi, cs.gradient(phi, x)])

        fun, pk, f_prev, history, iterations = build(points), 1.0, None, [], 0
        ok, status = False, f"not converged in {max_cycles} cycles"
        for _ in range(max_cycles):

            def fg(y, pk=pk, fun=fun):
                phi, grad = fun(y, pk)
                return float(phi), np.array(grad).ravel()

            r = scipy.optimize.minimize(fg, z, jac=True, method="BFGS", options={"gtol": 1e-10})
            z, iterations = r.x, iterations + r.nit
            s = np.clip(z[:nvar], 0.0, 1.0)
            absorbers = self.absorbers_at(s)
            f = self.evaluate(absorbers)
            gap = 0.0
            if hinf:
                fp, ap = self.peaks(absorbers)
                gap = max(0.0, (ap.max() ** 2 - z[-1]) / z[-1])
                if (new := fp[ap**2 > z[-1]]).size:
                    points = np.concatenate([points, new])
                    fun = build(points)
            box = float(np.max(np.maximum(z[:nvar] - 1.0, -z[:nvar]), initial=0.0))
            viol = max(0.0, self.violation(absorbers), box)
            history.append(Cycle(pk, self._vars.values_at(s), f, max(viol, gap), int(r.nit)))
            if (
                f_prev is not None
                and abs(f - f_prev) <= rtol * abs(f)
                and viol <= rtol
                and gap <= rtol
            ):
                ok, status = True, "converged"
                break
            f_prev, pk = f, pk * gamma
        return Solution(
            method="penalty",
            host=self.host.reference_host(),
            absorbers=absorbers,
            objective=f,
            objective_kind=self.kind,
            success=ok,
            status=status,
            iterations=iterations,
            max_constraint_violation=max(0.0, self.violation(absorbers)),
            wall_time_s=time.perf_counter() - t0,
            history=tuple(history),
            variables=tuple(v.label for v in self.variables),
            values=self._vars.values_at(s),
            extra={"cycles": len(history), "unconstrained_minimiser": "BFGS"},
        )

    def _polish(self, r) -> np.ndarray:
        """The design put exactly on its active bounds (see ``solvers.ipopt.polish``),
        unless that breaks a stroke or mass limit."""
        from absorber_opt.design.solvers.ipopt import polish

        n = len(self.variables)
        s = np.clip(r["x"][:n], 0.0, 1.0)
        snapped = polish(self._vars, s, r["lam_x"][:n])
        before = self.violation(self.absorbers_at(s))
        return snapped if self.violation(self.absorbers_at(snapped)) <= max(before, 0.0) else s

    def violation(self, absorbers) -> float:
        """Largest relative excess of the stroke and mass limits (<= 0 when feasible)."""
        v = -math.inf
        if self.stroke_m is not None:
            for c in self.load_cases:
                _, st = self.response(absorbers, c.frequencies_hz, c)
                v = max(v, float(np.abs(st).max()) / self.stroke_m - 1.0)
        if self.total_mass_kg is not None:
            v = max(v, sum(a.mass for a in absorbers) / self.total_mass_kg - 1.0)
        return v if v > -math.inf else 0.0

    def _nlp(self, points_hz):
        """The NLP in CasADi: ``(x, f, g, names)``; the per-frequency response is one
        :func:`~absorber_opt.design.modal_host.point_function` mapped over each grid."""
        import casadi as cs

        nvar = len(self.variables)
        hinf = self.kind == "hinf"
        x = cs.MX.sym("x", nvar + (1 if hinf else 0))
        ma, ca, ka = self._vars.physical([x[j] for j in range(nvar)])
        a = cs.vertcat(*ma, *ca, *ka)
        k = self.host.reference_stiffness
        names_o, wo = self._outs()
        fun = self._point_function()
        f, g, names = 0, [], []
        for ci, c in enumerate(self.load_cases):
            grid = tuple(points_hz) if hinf and ci == 0 else c.frequencies_hz
            o2, st2 = self._mapped(fun, a, c, grid)
            scale2 = (k / c.scale_N) ** 2
            if hinf and ci == 0:  # column-major: every output at each frequency in turn
                g.append(cs.vec(o2 * cs.DM(wo**2 * scale2)) - x[nvar])
                names += [("epigraph", fk) for fk in grid for _ in wo]
                if self.stroke_m is not None:
                    st2 = self._mapped(fun, a, c, c.frequencies_hz)[1]
            elif not hinf:
                amps = cs.sqrt(o2) * (k / c.scale_N)
                f = f + cs.mtimes(cs.mtimes(cs.DM(wo).T, amps), cs.DM(c.weights))
            if self.stroke_m is not None:
                g.append(cs.vec(st2) / self.stroke_m**2 - 1.0)
                names += [("stroke", j, ci, fk) for fk in c.frequencies_hz
                          for j in range(len(self.at))]  # fmt: skip
        if hinf:
            f = x[nvar]
        if self.total_mass_kg is not None:
            g.append(sum(ma) / self.total_mass_kg - 1.0)
            names.append(("mass",))
        return x, f, (cs.vertcat(*g) if g else cs.MX(0, 1)), names

    def _point_function(self):
        from absorber_opt.design.modal_host import point_function

        key = (len(dict.fromkeys(self.at)), len(self._outs()[0]), tuple(self._idx()))
        if getattr(self, "_fun_key", None) != key:  # cached: built once per problem shape
            self._fun, self._fun_key = point_function(*key), key
        return self._fun

    def _mapped(self, fun, a, case: LoadCase, freqs):
        """Squared outputs (n_out, n_f) and strokes (n_abs, n_f) on a grid, CasADi MX."""
        import casadi as cs

        from absorber_opt.design.modal_host import pack_receptances

        n = len(freqs)
        h = pack_receptances(self._H(case, np.asarray(freqs, float)))
        w = cs.DM(TWO_PI * np.asarray(freqs, float)).T
        return fun.map(n)(cs.repmat(a, 1, n), w, cs.DM(h))

    def _ipopt(self, points_hz, x0):
        import casadi as cs

        from absorber_opt.design.solvers.ipopt import DEFAULT_OPTIONS

        nvar = len(self.variables)
        hinf = self.kind == "hinf"
        x, f, g, names = self._nlp(points_hz)
        nlp = {"x": x, "f": f, "g": g}
        solver = cs.nlpsol("modal", "ipopt", nlp, dict(DEFAULT_OPTIONS) | self.options)
        lbx, ubx = [0.0] * nvar, [1.0] * nvar
        if hinf:
            lbx, ubx = lbx + [0.0], ubx + [math.inf]
            if len(x0) == nvar:
                x0 = np.append(x0, self.evaluate(self.absorbers_at(x0)) ** 2)
        args = dict(x0=x0, lbx=lbx, ubx=ubx)
        if g.numel():
            args |= dict(lbg=[-math.inf] * g.numel(), ubg=[0.0] * g.numel())
        r = solver(**args)
        st = solver.stats()
        out = {k: np.array(r[k]).ravel() for k in ("x", "lam_x", "lam_g")}
        out |= {"success": bool(st["success"]), "status": str(st["return_status"]),
                "iterations": int(st["iter_count"])}  # fmt: skip
        return out, names

    def _idx(self) -> list[int]:
        P = list(dict.fromkeys(self.at))
        return [P.index(p) for p in self.at]

    def _H(self, case: LoadCase, f_hz) -> dict:
        """Numeric host receptances for :func:`coupled_parts`, frequency (Hz) last."""
        P = list(dict.fromkeys(self.at))
        names, _ = self._outs()
        L = list(case.forces)
        fvec = np.array([case.forces[p] for p in L])
        h = self.host.receptance
        return {
            "PL": np.einsum("plf,l->pf", h(f_hz, P, L), fvec),
            "PP": h(f_hz, P, P),
            "OL": np.einsum("olf,l->of", h(f_hz, names, L), fvec),
            "OP": h(f_hz, names, P),
        }

    def _active(self, s, r, names) -> tuple[ActiveConstraint, ...]:
        """Active stroke and mass limits with d(objective)/d(limit) in m^-1 and kg^-1."""
        out = []
        obj_scale = 1.0
        if self.kind == "hinf":
            obj_scale = 1.0 / (2.0 * math.sqrt(max(r["x"][-1], 1e-300)))
        for lam, name in zip(r["lam_g"], names, strict=True):
            if abs(lam) < 1e-10 or name[0] == "epigraph":
                continue
            if name[0] == "stroke":  # g = stroke^2/L^2 - 1: dg/dL = -2/L at the bound
                mult = -lam * 2.0 / self.stroke_m * obj_scale
                label = f"absorbers[{name[1]}].stroke <= {self.stroke_m:g} m at {name[3]:g} Hz"
                out.append(ActiveConstraint(label, self.stroke_m, float(mult)))
            else:  # g = m/M - 1: dg/dM = -1/M
                mult = -lam / self.total_mass_kg * obj_scale
                out.append(ActiveConstraint(f"total_mass <= {self.total_mass_kg:g} kg",
                                            self.total_mass_kg, float(mult)))  # fmt: skip
        return tuple(out)
