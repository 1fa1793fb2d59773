"""Design study files (TOML): host, objective, absorbers, constraints, solvers.

A study file is the contract of ``absorber-opt design``::

    [meta]                        # free-form, not interpreted
    title = "..."

    [host]                        # EITHER a 1-DOF host given directly ...
    mass = 1.14                   # kg
    stiffness = 20528.0           # N/m
    damping = 4.5                 # N s/m  (or damping_ratio = 0.0147)
    # ... OR reduced from a structural model at the attachment point:
    # model = "test_beam"         # path or shipped model name
    # reduction = "static"        # "static" | "modal"
    # method = "lumped"           # beam models: "lumped" | "fem"
    # segments = 10               # beam models: segments / elements
    # dof = "w10"                 # default: the model's tip dof ("g11.T2" on imported modes)
    # mode = 1                    # imported modes (reduction "modal" only): flexible mode
    # static_stiffness = "model"  # static reduction: "model" (1/(K^-1)_pp), "beam_theory"
    #                             # (with root spring) or "clamped_beam_theory" (3 EI / L^3)

    [excitation]                  # optional: drive frequencies from the rotor
    rpm = 1200.0
    orders = [1, 2]
    blades = 2                    # informative
    amplitudes_N = [1.0, 1.0]     # optional: become the drive weights

    [objective]
    kind = "drive"                # "drive" | "hinf" | "h2"
    frequencies_hz = [20.0, 40.0] # drive (unless [excitation] is given)
    weights = [1.0, 1.0]          # drive, optional (equal by default)
    band_hz = [5.0, 60.0]         # hinf (required) and h2 (optional; none = all frequencies)
    # hinf also takes several bands, the peak over their union (overlaps are merged):
    # band_hz = [[19.0, 21.0], [38.0, 42.0]]
    # or, instead of band_hz, a rotor-speed range with [excitation] orders (rpm optional,
    # inside the range): the band of order n is [n rpm_low / 60, n rpm_high / 60], Hz
    # speed_range_rpm = [1140.0, 1260.0]

    [[absorbers]]                 # one table per absorber; number = fixed, [min, max] = free
    mass_ratio = [0.2, 0.25]
    damping_ratio = [0.005, 0.5]
    tuning_hz = 20.0

    [constraints]                 # optional
    total_mass_ratio = 0.5

    [solver]
    methods = ["ipopt", "penalty"] # or "multistart": the best of many local solves
    [solver.penalty]              # optional options per method
    gamma = 10.0
    [solver.multistart]           # starts over the box (Sobol, seeded), solved by `local`
    starts = 16                   # default 16; the first is the default start
    seed = 0
    local = "ipopt"               # "ipopt" | "penalty" (its [solver.<local>] options apply)
    processes = 2                 # worker processes (default: none, in this process)

    [reference]                   # optional: a published design to evaluate beside ours
    label = "printed design"      # how the outputs name it
    [[reference.absorbers]]       # one per absorber, in the study's order
    mass_kg = 0.2248
    stiffness_N_per_m = 3549.9
    damping_Ns_per_m = 0.2825
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from absorber_opt.absorber import Absorber, Host
from absorber_opt.design.objectives import Objective, drive, h2, hinf, speed_bands_hz
from absorber_opt.design.problem import (
    ABSORBER_PARAMETERS,
    DesignProblem,
    MassBudget,
    linked_refusal,
    undamped_reason,
)
from absorber_opt.design.reduction import METHODS as REDUCTIONS
from absorber_opt.design.reduction import reduce_to_host
from absorber_opt.design.result import Solution
from absorber_opt.errors import InputError
from absorber_opt.io import limits
from absorber_opt.io.files import Table, load_toml, resolve
from absorber_opt.modal_model import ModalModel

SOLVERS = ("ipopt", "penalty")  # the default methods
METHODS = (*SOLVERS, "multistart")  # the methods a study may name
DEFAULT_STUDY = "beam_absorbers"


@dataclass(frozen=True)
class Study:
    """A parsed design study. [`problem`][absorber_opt.design.problem] builds a fresh
    [`DesignProblem`][].

    Parameters
    ----------
    name : str
        The study's name (its file's stem).
    title : str
        ``[meta] title``, else the name.
    host : Host
        The 1-DOF host (mass kg, stiffness N/m, damping N s/m).
    host_info : dict
        Where the host came from (``reduction``; for a model: ``model``, ``dof``, ...).
    objective : Objective
        The objective, from ``[objective]``.
    specs : tuple of dict
        One ``add_absorber`` keyword dict per ``[[absorbers]]`` table: each quantity a
        number (fixed) or a ``(low, high)`` range.
    budget : MassBudget or None
        ``[constraints] total_mass_ratio``, if given.
    methods : tuple of str
        The solvers to run, in order.
    solver_options : dict
        Method to its keyword arguments (from ``[solver.<method>]``).
    reference_absorbers : tuple of Absorber, optional
        A published design to evaluate beside ours.
    reference_label : str
        How the outputs name the reference design.
    source : str
        The study file's path.
    warnings : tuple of str
        One-line warnings found while reading (an imported host's checks).
    """

    name: str
    title: str
    host: Host
    host_info: dict
    objective: Objective
    specs: tuple[dict, ...]
    budget: MassBudget | None
    methods: tuple[str, ...]
    solver_options: dict = field(default_factory=dict)
    reference_absorbers: tuple[Absorber, ...] | None = None
    reference_label: str = "reference"
    source: str = ""
    warnings: tuple[str, ...] = ()

    def problem(self, host: Host | None = None) -> DesignProblem:
        """A fresh design problem of the study: its absorbers, objective and budget.

        Parameters
        ----------
        host : Host, optional
            A host to build it on instead of the study's (e.g. a scenario's).

        Returns
        -------
        DesignProblem
            A new problem, ready to solve.
        """
        prob = DesignProblem(self.host if host is None else host)
        for spec in self.specs:
            prob.add_absorber(**spec)
        prob.minimize(self.objective)
        if self.budget is not None:
            prob.subject_to(self.budget)
        return prob

    def solve(self, method: str) -> Solution:
        """Solve the study's problem with one method and the study's options for it.

        Parameters
        ----------
        method : str
            A solver name (``"ipopt"``, ``"penalty"``, ``"multistart"`` or a registered one).

        Returns
        -------
        Solution
            The solution (``success`` False for a failed solve).
        """
        return self.problem().solve(method, **self.solver_options.get(method, {}))

    def run(self) -> tuple[dict, dict[str, Solution]]:
        """Solve with each of the study's methods: see [`run`][absorber_opt.design.study.run].

        Returns
        -------
        result : dict
            The JSON-ready result of ``design --json``.
        solutions : dict of str to Solution
            The solutions by method.
        """
        return run(self)


#: ``_host`` results by the host table's content and file, while :func:`host_memo` is on
_HOST_MEMO: dict | None = None


@contextlib.contextmanager
def host_memo(memo: dict):
    """Within this block, a ``[host]`` table equal to one already read gives that host.

    A design sweep loads one study per task, and building a beam model's host is most of a
    load. Off outside, so that a model file edited between two loads is read again.

    Parameters
    ----------
    memo : dict
        The store of hosts built in the block, by the host table's content and file; it
        may be reused by a later block.
    """
    global _HOST_MEMO
    outer, _HOST_MEMO = _HOST_MEMO, memo
    try:
        yield
    finally:
        _HOST_MEMO = outer


def _host(t: Table) -> tuple[Host, dict]:
    if _HOST_MEMO is None:
        return _build_host(t)
    key = (str(t.file), json.dumps(t.data, sort_keys=True, default=repr))
    if key not in _HOST_MEMO:
        _HOST_MEMO[key] = _build_host(t)
    host, info = _HOST_MEMO[key]
    return host, dict(info)


def _build_host(t: Table) -> tuple[Host, dict]:
    if t.has("model"):
        from absorber_opt.structures import load_structure

        path = t.path("model", "models")
        structure = load_structure(path)
        if not structure.has_matrices:
            return _imported_host(t, structure, path)
        reduction = t.string("reduction", "static", choices=list(REDUCTIONS))
        is_beam = structure.report_kind == "beam"
        method, segments = discretisation(t, structure)
        source = t.string(
            "static_stiffness", "model", choices=["model", "beam_theory", "clamped_beam_theory"]
        )
        dof = t.data.get("dof")
        t._used.add("dof")
        t.done()
        if source != "model" and not is_beam:
            raise t.fail("static_stiffness", f"{source!r} needs a beam model")
        if source != "model" and reduction != "static":
            raise t.fail("static_stiffness", "applies to the static reduction only")
        try:
            mck = structure.mck(method, segments)
        except ValueError as exc:
            raise t.fail("model", str(exc)) from None
        k_static = None
        if source == "beam_theory":
            k_static = structure.static_tip_stiffness()
        elif source == "clamped_beam_theory":
            k_static = 3 * structure.bending_stiffness / structure.length**3
        # bool is an int in Python: `dof = true` must not mean index 1
        if dof is not None and (isinstance(dof, bool) or not isinstance(dof, str | int)):
            raise t.fail("dof", f"must be a dof label or index, got {dof!r}")
        try:
            host = reduce_to_host(mck, dof, reduction, k_static)
        except (KeyError, IndexError, ValueError) as exc:
            # str(KeyError) is the repr of its message: quote-free via args[0]
            raise t.fail("dof", str(exc.args[0]) if exc.args else str(exc)) from None
        info = {
            "model": str(path),
            "model_name": path.stem,
            "reduction": reduction,
            "static_stiffness": source,
            # the label, never the index: it must still name the same point after export
            "dof": mck.dofs[mck.index(dof if dof is not None else mck.attachment_dof)],
        }
        return host, info
    mass = limits.check_table(t, "mass", t.number("mass", positive=True), "host_mass")
    k = limits.check_table(t, "stiffness", t.number("stiffness", positive=True), "host_stiffness")
    limits.check(
        math.sqrt(k / mass) / (2 * math.pi),
        "host_frequency",
        f"{t.file}: {t.key('stiffness')} / {t.key('mass')}",
    )
    if t.has("damping") and t.has("damping_ratio"):
        raise t.fail("damping_ratio", "give damping or damping_ratio, not both")
    if t.has("damping_ratio"):
        zeta = t.number("damping_ratio", nonnegative=True)
        c = 2 * zeta * math.sqrt(k * mass)
    else:
        c = t.number("damping", 0.0, nonnegative=True)
    t.done()
    return Host(mass, k, c), {"reduction": None}


# --- imported modes (NASTRAN/UFF, absorber_opt.io.modes): the modal reduction only
def discretisation(t: Table, structure) -> tuple[str | None, int | None]:
    """``[host] method`` and ``segments`` of a structural model.

    A beam's discretisation is the study's choice; other structures fix theirs in the model
    file (the keys are then unknown).

    Parameters
    ----------
    t : Table
        The study's ``[host]`` table.
    structure : object
        The loaded structure (its ``default_method`` is None when it fixes its own).

    Returns
    -------
    method : str or None
        ``"lumped"`` or ``"fem"``, or None (the model's default or its own).
    segments : int or None
        Segments or elements, or None (the model's default).

    Raises
    ------
    InputError
        A bad method or segment count (one line naming the file and the key).
    """
    if structure.default_method is None:
        return None, None
    method = t.string("method", None, choices=["lumped", "fem"])
    return method, t.integer("segments", None, min=1, max=limits.MAX_SEGMENTS)


def _imported_host(t: Table, model: ModalModel, path: Path) -> tuple[Host, dict]:
    """``[host] model = <a [modes] model or .op2/.uff>``: the 1-DOF modal host at ``dof``
    (default the model's ``attachment_dof``) from its lowest flexible mode there, or from
    flexible mode number ``mode``; see [`absorber_opt.modal_model.one_mode_host`][]."""
    from absorber_opt.modal_model import one_mode_host

    t.string("reduction", "modal", choices=["modal"])  # no stiffness matrix: no static one
    dof = t.string("dof", model.meta.get("attachment_dof"))
    mode = t.integer("mode", None, min=1)
    t.done()
    if dof is None:
        raise t.fail("dof", "missing: the model file gives no [modes] attachment_dof")
    try:
        m, k, c = one_mode_host(model, dof, mode)
    except (KeyError, ValueError) as exc:
        raise t.fail(
            "mode" if mode is not None and isinstance(exc, ValueError) else "dof", str(exc.args[0])
        ) from None
    info = {"model": str(path), "reduction": "modal", "dof": dof, "imported": model.source}
    if mode is not None:
        info["mode"] = mode
    return Host(m, k, c), info


#: share of the response at the attachment point, over the objective's band, that the
#: other modes of imported modes may carry before the one-mode host is warned about
ONE_MODE_SHARE = 0.1
#: the objectives a study file can name ([objective] kind)
STUDY_OBJECTIVES = ("drive", "hinf", "h2", "chatter", "psd_h2")


def _objective_band(objective: Objective, f_top: float) -> np.ndarray:
    """The frequencies (Hz) an objective looks at: drive's own, a band's grid."""
    kind = objective.kind
    if kind == "drive":
        return np.asarray(objective.frequencies_hz, float)
    if kind == "hinf":
        return np.concatenate([np.linspace(lo, hi, 2000) for lo, hi in objective.intervals])
    lo, hi = objective.band_hz if objective.band_hz else (0.0, 2.0 * f_top)
    return np.linspace(max(lo, 1e-3 * f_top), hi, 4000)


def _imported_host_checks(root: Table, host: Host, info: dict, objective: Objective):
    """For a one-mode host of imported modes: refuse a band beyond the file's modes, and
    warn (one line) when the file's other modes carry more than `ONE_MODE_SHARE`
    of the response at the attachment point over the objective's band."""
    if not info.get("imported") or info.get("reduction") != "modal":
        return ()
    from absorber_opt.design.response import receptance
    from absorber_opt.structures import load_structure

    model = load_structure(info["model"]).flexible()
    f_top = float(np.max(model.frequencies_hz))
    band = getattr(objective, "intervals", None) or (
        [objective.band_hz] if getattr(objective, "band_hz", None) else []
    )
    if band and max(hi for _, hi in band) > model.known_to_hz:
        top = max(hi for _, hi in band)
        raise root.table("objective").fail(
            "band_hz", f"reaches {top:g} Hz, beyond the modes the file holds ({model.range_text()})"
        )
    _refuse_unseen_modes(root, model, host, info, band)
    f = _objective_band(objective, f_top)
    h_all = model.frf(f, info["dof"], info["dof"])
    share = float(np.max(np.abs(h_all - receptance(f, host))) / np.max(np.abs(h_all)))
    if share <= ONE_MODE_SHARE:
        return ()
    return (
        f"{root.file}: host: the other modes of {info['model']} change the response at "
        f"{info['dof']} over {f.min():g}-{f.max():g} Hz by up to {share:.0%} of its peak "
        f"(more than {ONE_MODE_SHARE:.0%}), and the one-mode host does not see them; "
        f'[host] kind = "modal" designs on all the file\'s modes',
    )


def _refuse_unseen_modes(root: Table, model: ModalModel, host: Host, info: dict, band) -> None:
    """Refuse a hinf or h2 band that holds another of the file's modes moving the
    attachment dof (its ``phi^2`` there more than `ONE_MODE_SHARE` of the host mode's): the
    one-mode host does not see that resonance, so the design's peak there is unknown (an
    imported 1-DOF host reported 0.045 over [2000, 3000] Hz against 0.680 over all the
    file's modes)."""
    if not band:
        return
    phi2 = model.shape_at(info["dof"]) ** 2
    f = np.asarray(model.frequencies_hz, float)
    f_host = f[np.argmin(np.abs(f - host.natural_frequency_hz))]
    # the host's resonance: its modes of one frequency (one_mode_host adds their phi^2)
    own = np.abs(f - f_host) <= 1e-6 * f_host
    for r in np.flatnonzero((phi2 > ONE_MODE_SHARE * phi2[own].sum()) & ~own):
        if any(lo <= f[r] <= hi for lo, hi in band):
            raise root.table("objective").fail(
                "band_hz",
                f"holds the mode at {f[r]:.6g} Hz of {info['model']}, which moves {info['dof']} "
                f"and which the one-mode host does not see: keep the band below it, or "
                f'[host] kind = "modal" designs on all the file\'s modes',
            )


def _objective_kind_and_speed_range(root: Table) -> tuple[object, bool]:
    """Peek at ``[objective]``: its kind and whether it gives ``speed_range_rpm``."""
    raw = root.data.get("objective")
    if not isinstance(raw, dict):
        return None, False
    return raw.get("kind"), "speed_range_rpm" in raw


def _orders(e: Table) -> list[int]:
    """``[excitation] orders``: a non-empty list of positive integers."""
    orders = e.data.get("orders")
    e._used.add("orders")
    if (
        not isinstance(orders, list)
        or not orders
        or not all(isinstance(o, int) and not isinstance(o, bool) and o > 0 for o in orders)
    ):
        raise e.fail("orders", f"must be a list of positive integers, got {orders!r}")
    return orders


def _bands(t: Table, k: str) -> list[tuple[float, float]]:
    """``band_hz``: ``[lo, hi]`` or a list of ``[lo, hi]`` pairs, each 0 < lo < hi (Hz)."""
    v = t.data.get(k)
    if isinstance(v, list) and v and all(isinstance(x, list) for x in v):
        t._used.add(k)
        out = []
        for i, pair in enumerate(v):
            if len(pair) != 2:
                raise t.fail(k, f"band {i} must be [low, high], got {pair!r}")
            lo, hi = (
                t._check_number(
                    k, x, True, False, None, limits.MAX_FREQUENCY_HZ, f"band {i} entry {j} "
                )
                for j, x in enumerate(pair)
            )
            if lo >= hi:
                raise t.fail(k, f"band {i} is empty or inverted: [{lo:g}, {hi:g}]")
            out.append((lo, hi))
        return out
    band = t.numbers(k, positive=True, length=2, max=limits.MAX_FREQUENCY_HZ)
    if band[0] >= band[1]:
        raise t.fail(k, f"range is empty or inverted: {band}")
    return [(band[0], band[1])]


def _speed_range_objective(root: Table) -> Objective:
    """``hinf`` over the bands swept by ``[excitation] orders`` over ``speed_range_rpm``."""
    t = root.table("objective")
    t.string("kind", choices=list(STUDY_OBJECTIVES))
    lo, hi = t.numbers("speed_range_rpm", positive=True, length=2)
    if lo >= hi:
        raise t.fail("speed_range_rpm", f"range is empty or inverted: [{lo:g}, {hi:g}]")
    if t.has("band_hz"):
        raise t.fail("band_hz", "given twice: here and by speed_range_rpm")
    grid = t.integer("grid", 60, min=3, max=limits.MAX_HINF_GRID)
    t.done()
    if not root.has("excitation"):
        raise t.fail("speed_range_rpm", "needs [excitation] orders")
    e = root.table("excitation")
    rpm = e.number("rpm", None, positive=True)
    orders = _orders(e)
    e.integer("blades", None, min=1)
    if e.has("amplitudes_N"):
        raise e.fail("amplitudes_N", "applies to the drive objective only (hinf is a peak)")
    e.done()
    if rpm is not None and not lo <= rpm <= hi:
        raise e.fail("rpm", f"{rpm:g} is outside objective.speed_range_rpm [{lo:g}, {hi:g}]")
    return hinf(speed_bands_hz((lo, hi), orders), grid=grid)


def _objective(root: Table) -> Objective:
    kind, speed_range = _objective_kind_and_speed_range(root)
    if speed_range:
        if kind != "hinf":
            raise root.table("objective").fail(
                "speed_range_rpm", f"applies to kind = 'hinf' only, not {kind!r}"
            )
        return _speed_range_objective(root)
    exc_freqs, exc_weights = None, None
    if root.has("excitation"):
        from absorber_opt.excitation.excitation import Excitation

        e = root.table("excitation")
        rpm = e.number("rpm", positive=True)
        orders = _orders(e)
        e.integer("blades", None, min=1)
        amps = e.numbers("amplitudes_N", None, positive=True, length=len(orders))
        e.done()
        ex = Excitation.from_orders(rpm, orders, amps)
        exc_freqs, exc_weights = ex.frequencies_hz, ex.amplitudes_N
    t = root.table("objective")
    kind = t.string("kind", choices=list(STUDY_OBJECTIVES))
    if kind == "drive":
        if t.has("frequencies_hz") and exc_freqs is not None:
            raise t.fail("frequencies_hz", "given twice: here and by [excitation]")
        if exc_freqs is None and not t.has("frequencies_hz"):
            raise t.fail("frequencies_hz", "drive objective needs frequencies (or [excitation])")
        freqs = exc_freqs or t.numbers("frequencies_hz", positive=True, max=limits.MAX_FREQUENCY_HZ)
        weights = t.numbers("weights", exc_weights, nonnegative=True, length=len(freqs))
        if weights is None:
            weights = [1.0] * len(freqs)
        resp = _response_keys(t)
        t.done()
        if not any(weights):
            raise t.fail("weights", "all weights are zero")
        return drive(freqs, weights, **resp)
    if exc_freqs is not None:
        raise root.fail("excitation", f"gives drive frequencies; objective kind is {kind!r}")
    if kind == "hinf":
        bands = _bands(t, "band_hz")
        grid = t.integer("grid", 60, min=3, max=limits.MAX_HINF_GRID)
        resp = _response_keys(t)
        t.done()
        return hinf(bands[0] if len(bands) == 1 else bands, grid=grid, **resp)
    if kind in ("chatter", "psd_h2"):
        from absorber_opt.design.spectra import study_objective

        return study_objective(t, kind, **(_response_keys(t) if kind == "psd_h2" else {}))
    band = t.numbers("band_hz", None, nonnegative=True, length=2, max=limits.MAX_FREQUENCY_HZ)
    resp = _response_keys(t)
    t.done()
    if band is not None and band[0] >= band[1]:
        raise t.fail("band_hz", f"range is empty or inverted: {band}")
    try:
        return h2(tuple(band) if band else None, **resp)
    except ValueError as e:  # an output with no finite mean square over all frequencies
        raise t.fail("output", str(e)) from None


def _response_keys(t: Table) -> dict:
    """``[objective]`` ``output`` (a quantity of `absorber_opt.design.outputs`),
    ``output_absorber`` (its absorber index; none: the host), ``load`` (``"force"`` or
    ``"base"``: support acceleration) and ``motion`` (``"relative"``, ``"absolute"``): the
    keyword arguments of the objective factory they give (none: today's response)."""
    from absorber_opt.design.outputs import LOADS, MOTIONS, QUANTITIES, Output

    out: dict = {}
    if t.has("output") or t.has("output_absorber"):
        q = t.string("output", "displacement", choices=list(QUANTITIES))
        at = t.integer("output_absorber", None, min=0)
        if q == "stroke" and at is None:  # the study's key, not the API's at=j
            raise t.fail("output_absorber", "a stroke output needs output_absorber = j (from 0)")
        try:
            out["output"] = Output(q, at)
        except ValueError as e:  # a force with an absorber
            raise t.fail("output", str(e)) from None
    if t.has("load"):
        out["load"] = t.string("load", choices=list(LOADS))
    if t.has("motion"):
        out["motion"] = t.string("motion", choices=list(MOTIONS))
        if out.get("load") != "base":
            raise t.fail("motion", "applies to load = 'base' only")
    return out


def device_keys(a: Table) -> dict:
    """The device keys of one ``[[absorbers]]`` table ([`absorber_opt.devices`][]).

    ``device`` (default ``"tmd"``, then no other key), ``inertance_ratio`` (-) and
    ``flywheel_mass_kg`` (kg) of an inerter device, ``loss_factor`` (-) of the hysteretic
    one; each a number or a ``[low, high]`` range.

    Parameters
    ----------
    a : Table
        One ``[[absorbers]]`` table of the study.

    Returns
    -------
    dict
        The keyword arguments of [`DesignProblem.add_absorber`][] they give (empty for a
        TMD).

    Raises
    ------
    InputError
        An unknown device, or a bad or empty range (one line naming the file and the key).
    """
    from absorber_opt.devices import DEVICES

    name = a.string("device", "tmd", choices=list(DEVICES))
    if name == "tmd":
        return {}
    extra = DEVICES[name].extra
    if not extra:  # a registered link of the TMD's quantities
        return {"device": name}
    out = {"device": name, extra: a.number_or_range(extra, nonnegative=True, max=100.0)}
    if isinstance(out[extra], tuple) and out[extra][0] == out[extra][1]:
        raise a.fail(extra, f"range is empty: {list(out[extra])} (give a number to fix it)")
    if name == "series" and out[extra] == 0.0:  # its damper then carries no force
        raise a.fail(extra, "a series inerter of inertance 0 is a spring alone: give b > 0")
    if extra == "inertance_ratio" and a.has("flywheel_mass_kg"):
        out["flywheel_mass_kg"] = a.number("flywheel_mass_kg", positive=True)
    return out


def _absorbers(root: Table) -> tuple[dict, ...]:
    specs = []
    for a in root.tables("absorbers"):
        spec = device_keys(a)
        if a.has("inerter_to"):
            raise a.fail("inerter_to", "the 1-DOF host has no other dof (use a modal host)")
        for q in ABSORBER_PARAMETERS:
            if q == "damping_ratio" and spec.get("device") == "hysteretic":
                continue  # a loss factor instead
            zeta = q == "damping_ratio"  # 0 allowed: an undamped absorber (see _check_undamped)
            top = 1.0 if zeta else limits.MAX_FREQUENCY_HZ if q == "tuning_hz" else None
            v = a.number_or_range(q, positive=not zeta, nonnegative=zeta, max=top)
            if isinstance(v, tuple) and v[0] == v[1]:
                raise a.fail(q, f"range is empty: [{v[0]:g}, {v[1]:g}] (give a number to fix it)")
            spec[q] = v
        a.done()
        specs.append(spec)
    return tuple(specs)


def _check_response(root: Table, objective: Objective, specs: tuple) -> None:
    """Refuse, at the objective's key, an ``output_absorber`` past the absorbers, and a
    ``tmdi`` with any response but the host displacement under a force (the problem's
    own check would only raise a ValueError, a report of an internal error)."""
    response = getattr(objective, "response", None)
    if response is None:
        return
    t = root.table("objective")
    for o in response.outputs:
        if o.at is not None and o.at >= len(specs):
            raise t.fail(
                "output_absorber",
                f"{o.at} names no absorber: the study has {len(specs)} (indices from 0)",
            )
    tmdi = [i for i, s in enumerate(specs) if s.get("device") == "tmdi"]
    if tmdi and not response.is_default:
        key = "load" if response.load == "base" else "output"
        raise t.fail(
            key,
            f"absorbers[{tmdi[0]}] is a tmdi, which takes only the host displacement under "
            "a force (its grounded inerter moves with, but is not loaded as, the mass)",
        )


def _check_devices(root: Table, objective: Objective, specs: tuple) -> None:
    """Refuse, at the absorber's ``device`` key, a linked device the objective cannot take
    (h2; a rational psd_h2): the problem's own check would only raise a ValueError, a
    report of an internal error."""
    refused = linked_refusal(objective, specs)
    if refused is not None:
        raise root.fail(f"absorbers[{refused[0]}].device", refused[1])


def _least_mass_ratio(specs, mass_kg: float) -> float:
    """The least total added mass ratio (-): every mass ratio at its lower bound, plus the
    inerters' flywheels (kg) over the mass ``mass_kg`` the ratios refer to (kg)."""
    lows = (
        s["mass_ratio"][0] if isinstance(s["mass_ratio"], tuple) else s["mass_ratio"] for s in specs
    )
    return sum(lows) + sum(s.get("flywheel_mass_kg", 0.0) for s in specs) / mass_kg


def _check_undamped(root: Table, host: Host, objective: Objective, specs: tuple) -> None:
    """Refuse a zero damping ratio where the objective can be infinite (hinf, h2)."""
    prob = DesignProblem(host).minimize(objective)
    prob.specs.extend(specs)
    for i in prob.undamped_absorbers():
        raise root.fail(f"absorbers[{i}].damping_ratio", undamped_reason(objective))


def _reference(root: Table) -> tuple[tuple[Absorber, ...] | None, str]:
    """A published design to evaluate beside the optima: ``[reference]`` with its absorbers."""
    if not root.has("reference"):
        return None, ""
    t = root.table("reference")
    label = t.string("label", "reference")
    out = []
    for a in t.tables("absorbers"):
        out.append(
            Absorber(
                a.number("mass_kg", positive=True),
                a.number("stiffness_N_per_m", positive=True),
                a.number("damping_Ns_per_m", nonnegative=True),
            )
        )
        a.done()
    if not out:
        raise t.fail("absorbers", "needs at least one [[reference.absorbers]] table")
    t.done()
    return tuple(out), label


def _solver(root: Table) -> tuple[tuple[str, ...], dict]:
    t = root.table("solver", {})
    if not isinstance(t, Table):
        return SOLVERS, {}
    methods = t.data.get("methods", list(SOLVERS))
    t._used.add("methods")
    if not isinstance(methods, list) or not methods or any(m not in METHODS for m in methods):
        raise t.fail("methods", f"must be a non-empty list from {list(METHODS)}, got {methods!r}")
    from absorber_opt.design.solvers.options import parse

    options: dict = {}
    for method in ("penalty", "ipopt", "multistart"):  # the local methods first
        if t.has(method):
            options[method] = parse(method, t.table(method))
    ms = options.get("multistart")
    if ms is not None and ms.get("local", "ipopt") in options:
        ms["local_options"] = options[ms.get("local", "ipopt")]
    t.done()
    return tuple(dict.fromkeys(methods)), options


def is_modal(root: Table) -> bool:
    """Whether a parsed study file is a modal study (``[host] kind = "modal"``).

    Parameters
    ----------
    root : Table
        The study file's root table.

    Returns
    -------
    bool
        True if its ``[host]`` table says ``kind = "modal"``.
    """
    h = root.data.get("host")
    return isinstance(h, dict) and h.get("kind") == "modal"


def load_study(path: str | os.PathLike, overrides: dict | None = None) -> Study:
    """Read and validate a study file (path or shipped study name).

    A study with ``[host] kind = "modal"`` is read by [`absorber_opt.design.modal_study`][].

    Parameters
    ----------
    path : str or os.PathLike
        A study TOML file, or the name of a shipped study.
    overrides : dict, optional
        Dotted keys replacing the file's values before validation (see
        [`absorber_opt.io.files.load_toml`][]), e.g. ``{"excitation.rpm": 1150.0}``.

    Returns
    -------
    Study
        The validated study (SI units), ready to solve; a modal study for a modal host.

    Raises
    ------
    InputError
        One line naming the file and the key of a missing or malformed entry.
    """
    p = resolve(path, "studies")
    root = load_toml(p, overrides)
    if is_modal(root):  # [host] kind = "modal": absorbers anywhere (issue 11)
        from absorber_opt.design import modal_study  # a 1-DOF study never loads it

        return modal_study.load_modal_study(p, root)
    meta = root.table("meta", {})
    title = meta.data.get("title", p.stem) if isinstance(meta, Table) else p.stem
    host, info = _host(root.table("host"))
    objective = _objective(root)
    warnings = _imported_host_checks(root, host, info, objective)
    specs = _absorbers(root)
    budget = None
    if root.has("constraints"):
        c = root.table("constraints")
        budget = MassBudget(c.number("total_mass_ratio", positive=True))
        c.done()
        fixed_total = _least_mass_ratio(specs, host.mass)
        if fixed_total > budget.limit * (1 + 1e-12):  # the problem's own check's slack
            raise c.fail(
                "total_mass_ratio",
                f"{budget.limit:g} is below the smallest total mass ratio {fixed_total:g} "
                "(every mass ratio at its lower bound, with any flywheel's mass)",
            )
    _check_response(root, objective, specs)
    _check_devices(root, objective, specs)
    _check_undamped(root, host, objective, specs)
    methods, options = _solver(root)
    printed, label = _reference(root)
    if printed is not None and len(printed) != len(specs):
        raise root.fail("reference", f"has {len(printed)} absorbers, the study {len(specs)}")
    root.done()
    return Study(
        name=p.stem,
        title=str(title),
        host=host,
        host_info=info,
        objective=objective,
        specs=specs,
        budget=budget,
        methods=methods,
        solver_options=options,
        reference_absorbers=printed,
        reference_label=label,
        source=str(p),
        warnings=warnings,
    )


def host_dict(host: Host, info: dict | None = None) -> dict:
    """JSON form of the host: mass_kg, stiffness_N_per_m, damping_Ns_per_m and more.

    Parameters
    ----------
    host : Host
        The 1-DOF host.
    info : dict, optional
        Where it came from (``Study.host_info``); its entries that are not None are added.

    Returns
    -------
    dict
        The host's ``mass_kg``, ``stiffness_N_per_m`` and ``damping_Ns_per_m``, its
        ``natural_frequency_hz`` (Hz) and ``damping_ratio`` (-), and ``info``.
    """
    d = {
        **host.as_dict(),
        "natural_frequency_hz": host.natural_frequency_hz,
        "damping_ratio": host.damping_ratio,
    }
    if info:
        d.update({k: v for k, v in info.items() if v is not None})
    return d


def _measures(objective) -> dict:
    """``{"objective_measures": text}`` where the objective measures other than the host
    displacement under a force (else empty: the amplification, as ever)."""
    response = getattr(objective, "response", None)
    if response is None or response.is_default:
        return {}
    return {"objective_measures": response.describe()}


def run(study: Study) -> tuple[dict, dict[str, Solution]]:
    """Solve a study with each of its methods.

    Failed solves are included with ``success: false``; the caller decides what a failure
    means.

    Parameters
    ----------
    study : Study
        The loaded study.

    Returns
    -------
    result : dict
        The JSON-ready result of ``design --json``: ``{"study", "title",
        "objective_kind", "host", "solutions": {method: S}, "reference"?: {label,
        absorbers, objective, outside_bounds}, "best": method or None, "warnings"?}``
        (``"thesis"`` repeats ``"reference"`` for readers of files written before 0.2).
    solutions : dict of str to Solution
        The [`Solution`][] objects by method.
    """
    solutions = {m: study.solve(m) for m in study.methods}
    out = {
        "study": study.name,
        "title": study.title,
        "objective_kind": study.objective.kind,
        "host": host_dict(study.host, study.host_info),
        **_measures(study.objective),
        "solutions": {m: s.as_dict() for m, s in solutions.items()},
    }
    if study.reference_absorbers is not None:
        prob = study.problem()
        ref = study.reference_absorbers
        out["reference"] = {
            "label": study.reference_label,
            "absorbers": [a.as_dict(study.host.mass) for a in ref],
            "objective": prob.evaluate(ref),
            "outside_bounds": outside_bounds(ref, study.specs, study.host.mass),
        }
        out["thesis"] = out["reference"]
    out["best"] = best_method(solutions)
    if study.warnings:
        out["warnings"] = list(study.warnings)
    return out, solutions


def outside_bounds(
    absorbers: tuple[Absorber, ...], specs: tuple[dict, ...], host_mass: float, rtol: float = 1e-9
) -> list[str]:
    """Where a given design leaves the study's bounds, one line each (empty if inside).

    A published design is evaluated as printed; this says when it is not feasible for the
    problem it is compared on (e.g. a mass ratio of 0.1971 under a lower bound of 0.2).

    Parameters
    ----------
    absorbers : tuple of Absorber
        The design, one absorber per spec.
    specs : tuple of dict
        The study's absorber specs (numbers fixed, ``(low, high)`` ranges).
    host_mass : float
        The host mass the mass and inertance ratios refer to, kg.
    rtol : float, optional
        Relative slack on each bound (default 1e-9), so that a rounded value is inside.

    Returns
    -------
    list of str
        One line per quantity outside its bound, e.g. ``"absorber 1: mass_ratio 0.1971
        outside [0.2, 0.25]"``.
    """
    lines = []
    for i, (a, spec) in enumerate(zip(absorbers, specs, strict=True), 1):
        values = {
            "mass_ratio": a.mass / host_mass,
            "damping_ratio": a.damping_ratio,
            "tuning_hz": a.tuning_hz,
            "inertance_ratio": a.inertance / host_mass,
            "loss_factor": a.loss_factor,
        }
        for q, bound in spec.items():
            if q not in values:  # the device's name and flywheel: not bounds
                continue
            lo, hi = bound if isinstance(bound, tuple) else (bound, bound)
            v = values[q]
            if v < lo * (1 - rtol) or v > hi * (1 + rtol):
                what = f"[{lo:.12g}, {hi:.12g}]" if lo != hi else f"fixed at {lo:.12g}"
                b = lo if v < lo else hi
                lines.append(f"absorber {i}: {q} {_distinct(v, b)} outside {what}")
    return lines


def _distinct(value: float, bound: float) -> str:
    """``value`` with enough digits (5 to 12) not to print as ``bound``, and, past 5 digits,
    its relative distance (20.0000019 next to 20: "20.000002 (1e-07 above)")."""
    for n in range(5, 13):
        text = f"{value:.{n}g}"
        if text != f"{bound:.{n}g}":
            break
    if n == 5:
        return text
    gap = (value - bound) / abs(bound) if bound else value - bound
    return f"{text} ({abs(gap):.1g} {'above' if gap > 0 else 'below'})"


def best_method(solutions: dict[str, Solution], rtol: float = 1e-6) -> str | None:
    """The method of the best successful solution.

    The lowest objective wins; within ``rtol`` of it, the one with the smallest constraint
    violation (an exterior penalty design gains a little objective by violating its bounds
    slightly).

    Parameters
    ----------
    solutions : dict of str to Solution
        Solutions by method.
    rtol : float, optional
        Relative objective tolerance of a tie (default 1e-6).

    Returns
    -------
    str or None
        The method's name, or None if no solution succeeded.
    """
    ok = [s for s in solutions.values() if s.success]
    if not ok:
        return None
    f_min = min(s.objective for s in ok)
    near = [s for s in ok if s.objective <= f_min + rtol * abs(f_min)]
    return min(near, key=lambda s: (s.max_constraint_violation, s.objective)).method


def study_path(name: str | os.PathLike | None) -> Path:
    """The study file for a CLI argument (default: the shipped beam absorber study).

    Parameters
    ----------
    name : str or os.PathLike or None
        A study file's path or a shipped study's name; None or empty: ``beam_absorbers``.

    Returns
    -------
    pathlib.Path
        The study file.

    Raises
    ------
    InputError
        No such file or shipped study (one line).
    """
    try:
        return resolve(name or DEFAULT_STUDY, "studies")
    except InputError:
        raise InputError(f"{name}: study file not found") from None
