"""Absorber placement: every choice of dofs among candidates solved, ranked, the best kept.

``count`` absorbers of one specification go to distinct dofs among ``candidates`` on a
modal host (absorbers of equal specification are interchangeable, so a placement is a
combination, not a permutation: 15 placements of 2 among 6). Each placement is a design
problem of its own; the placements run in parallel on local processes (one BLAS thread
each, dying with the parent: [`absorber_opt.workers.init_worker`][]) or an embedded Dask
cluster, and are ranked by objective, failed solves last.

The ranking is of each placement's best design, not of one local optimum: a local method
(``ipopt``, ``penalty``) solves each placement from a few physical starts ([`starts`][]),
at most ``MAX_STARTS`` (8), and keeps the best successful solve. Beside the default start
(staggered tunings), each start gives every placed absorber one of its targets
([`targets`][]): a notch at a load frequency of a ``drive`` objective, or Den Hartog's
tuning to a host mode its dof moves much, for its start mass over that mode's modal mass
at the dof. On ``beam_modal``'s beam, 2 absorbers among w5-w10, these 7 starts per pair
reach the 8-start multistart optimum on all 15 pairs (a single start missed it on 6, the
best pair (w9, w10) at 0.149 against 0.127), at 4x a single start's CPU (half the 8-start
multistart's). Under ``hinf`` over one mode both absorbers have one target; started
alike and staggered across it both ways ([`staggered`][]), the 4 starts reach a 16-point
Sobol multistart on all 15 pairs (two alike starts missed it on (w5, w6) by 0.59 %).
The kept placement is solved again from its winning start. A ``"multistart"`` (or
registered) first method is run once per placement, with its own starts.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

#: the most starts one placement is solved from by a local method, the default one included
MAX_STARTS = 8
#: host modes per placed absorber that a start tunes it to: those its dof moves most
MODES_PER_ABSORBER = 2
#: the methods solved from each start (they take ``x0``); others are run once
LOCAL_METHODS = ("ipopt", "penalty")
#: a drive objective of at most this many load frequencies gets a notch start at each
MAX_NOTCHES = 4


@dataclass(frozen=True)
class Placement:
    """``count`` absorbers of ``spec`` at distinct dofs among ``candidates`` of ``study``,
    beside its own absorbers.

    ``study``'s host must have every candidate among its points (`of_study` builds
    one that has).

    Parameters
    ----------
    study : ModalStudy
        The [`ModalStudy`][absorber_opt.design.modal_study.ModalStudy] the absorbers are
        placed on (its own absorbers stay).
    spec : dict
        The placed absorbers' specification: ``mass_ratio`` (-), ``damping_ratio`` (-)
        and ``tuning_hz`` (Hz), each a number (fixed) or a ``(low, high)`` range.
    candidates : tuple of str
        The distinct candidate dof labels, e.g. ``"w5"``.
    count : int
        Absorbers to place, ``1 <= count <= len(candidates)``.
    method : str, optional
        The solver of every placement (default ``"ipopt"``), as
        [`DesignProblem.solve`][absorber_opt.design.problem.DesignProblem.solve] takes it.
    max_starts : int, optional
        The most starts a placement is solved from by a local method (default
        ``MAX_STARTS``, 8), the default start included ([`starts`][]).
    """

    study: object
    spec: dict
    candidates: tuple[str, ...]
    count: int
    method: str = "ipopt"
    max_starts: int = MAX_STARTS

    @classmethod
    def of_study(cls, study, spec: dict, candidates: Sequence[str], count: int, method="ipopt"):
        """The placement on ``study`` with its host rebuilt at the candidates too.

        Parameters
        ----------
        study : ModalStudy
            The modal study the absorbers are placed on (its own absorbers stay).
        spec : dict
            The placed absorbers' specification: ``mass_ratio``, ``damping_ratio`` and
            ``tuning_hz``, each a number (fixed) or a ``(low, high)`` range.
        candidates : sequence of str
            The candidate dof labels (distinct), e.g. ``"w5"``.
        count : int
            Absorbers to place, ``1 <= count <= len(candidates)``.
        method : str, optional
            The solver of every placement (default ``"ipopt"``).

        Returns
        -------
        Placement
            The placement, its study's host built at the study's points and every candidate.

        Raises
        ------
        ValueError
            ``count`` out of range, or repeated candidates.
        """
        from absorber_opt.design.modal_study import build_host

        candidates = tuple(candidates)
        if not 1 <= count <= len(candidates) or len(set(candidates)) != len(candidates):
            raise ValueError(f"count must be 1..{len(candidates)} of distinct candidates")
        points = tuple(dict.fromkeys((*study.host.points, *candidates)))
        host = build_host(study.structure, points, study.host_options)
        return cls(replace(study, host=host), dict(spec), candidates, int(count), method)

    def placements(self) -> list[tuple[str, ...]]:
        """Every choice of ``count`` dofs among the candidates, in candidate order.

        Returns
        -------
        list of tuple of str
            The ``C(len(candidates), count)`` combinations of dof labels.
        """
        return list(itertools.combinations(self.candidates, self.count))

    def problem(self, dofs: Sequence[str]):
        """The design problem with the placed absorbers at ``dofs``.

        Parameters
        ----------
        dofs : sequence of str
            One candidate dof label per placed absorber.

        Returns
        -------
        DesignProblem
            The study's modal problem, its own absorbers then the placed ones.
        """
        placed = tuple({**self.spec, "at": d} for d in dofs)
        return replace(self.study, specs=(*self.study.specs, *placed)).problem()

    def solve(self, dofs: Sequence[str]) -> dict:
        """One placement's row: its best solve from the physical [`starts`][].

        A local method (``"ipopt"``, ``"penalty"``) is run from every start and the best
        successful solution kept; any other method (``"multistart"``, a registered one)
        once, as it chooses its own starts.

        Parameters
        ----------
        dofs : sequence of str
            One candidate dof label per placed absorber.

        Returns
        -------
        dict
            ``dofs`` (list of str), ``objective`` (dimensionless), ``success`` (bool),
            ``status`` (str), ``solution`` (the `Solution`), ``starts`` (solves run) and
            ``start`` (the scaled start of the kept solution, None for a method run once).
        """
        options = self.study.solver_options.get(self.method, {})  # [solver.<method>]
        problem = self.problem(dofs)
        if self.method in LOCAL_METHODS and "x0" not in options:
            placed = range(len(self.study.specs), len(problem.specs))
            x0s = starts(problem, placed, self.max_starts)
            sols = [problem.solve(self.method, x0=x0, **options) for x0 in x0s]
        else:
            x0s, sols = [None], [problem.solve(self.method, **options)]
        ok = [i for i, s in enumerate(sols) if s.success]
        i = min(ok, key=lambda j: sols[j].objective) if ok else 0
        return {
            "dofs": list(dofs),
            "objective": float(sols[i].objective),
            "success": bool(sols[i].success),
            "status": sols[i].status,
            "solution": sols[i],
            "starts": len(sols),
            "start": x0s[i],
        }

    def run(self, workers: int = 1, engine: str = "processes") -> list[dict]:
        """Every placement solved and ranked; the first row is the placement kept.

        Successful solves come first, by objective, then the failed ones.

        Parameters
        ----------
        workers : int, optional
            Local worker processes (default 1: in this process), capped at the number of
            placements and of CPUs.
        engine : {"processes", "dask", "serial"}
            Local processes (one BLAS thread each), an embedded Dask cluster of ``workers``
            processes, or in this process.

        Returns
        -------
        list of dict
            One row per placement ([`solve`][]'s), ranked by [`rank`][].
        """
        from absorber_opt.sweep import _dask_client, worker_count

        todo = self.placements()
        workers = worker_count(workers, len(todo))
        if engine == "dask":
            with _dask_client(workers, None) as client:
                rows = client.gather(client.map(self.solve, todo, pure=False))
        elif workers <= 1 or engine == "serial":
            rows = [self.solve(d) for d in todo]
        else:
            from concurrent.futures import ProcessPoolExecutor

            from absorber_opt.workers import init_worker

            with ProcessPoolExecutor(
                max_workers=workers, initializer=init_worker, initargs=(os.getpid(), True)
            ) as pool:
                rows = list(pool.map(self.solve, todo))
        return rank(rows)


def starts(problem, placed: Sequence[int], max_starts: int = MAX_STARTS) -> list[np.ndarray]:
    """Scaled starts of one placement: the default start, then physical tunings.

    Each start gives every placed absorber one of its [`targets`][] (different absorbers
    different targets, or any when there are fewer targets than absorbers); the other
    quantities and absorbers keep the default start's values. Where no distinct assignment
    exists, absorbers given one host mode also start staggered across it
    ([`staggered`][]). Repeated starts are dropped.

    Parameters
    ----------
    problem : ModalDesignProblem
        The placement's problem.
    placed : sequence of int
        The indices of its placed absorbers.
    max_starts : int, optional
        The most starts returned (default ``MAX_STARTS``), the default start first.

    Returns
    -------
    list of numpy.ndarray
        Scaled starts in ``[0, 1]``, each ``(n_variables,)``.
    """
    out = [problem.start()]
    index = {(v.absorber, v.quantity): j for j, v in enumerate(problem.variables)}
    options = [targets(problem, i) or [(None, {})] for i in placed]
    for distinct in (True, False):  # any assignment only if no distinct one exists
        for combo in itertools.product(*options):
            if distinct and len({label for label, _ in combo}) < len(combo):
                continue
            given = [dict(values) for _, values in combo]
            tries = [given] if distinct else [given, *staggered(problem, placed, combo)]
            for values in tries:
                if len(out) >= max_starts:
                    return out
                s = _with_values(problem, out[0], placed, values, index)
                if not any(np.array_equal(s, t) for t in out):
                    out.append(s)
        if len(out) > 1:
            break
    return out


def _with_values(problem, s0: np.ndarray, placed, values: list[dict], index: dict) -> np.ndarray:
    """``s0`` with each placed absorber's quantities set to its ``values`` (physical units),
    clipped to the variables' ranges (a quantity that is not a variable is skipped)."""
    s = s0.copy()
    for i, given in zip(placed, values, strict=True):
        for q, value in given.items():
            if (j := index.get((i, q))) is not None:
                s[j] = min(max(problem.variables[j].scaled(value), 0.0), 1.0)
    return s


def staggered(problem, placed: Sequence[int], combo) -> list[list[dict]]:
    """Starts of absorbers that share a host-mode target, their tunings spread over it.

    Absorbers tuned alike to one mode split at the optimum, one below and one above (on
    beam_modal's beam, hinf over 15-60 Hz, the pair (w5, w6): the better optimum tunes
    w5 to 22.1 Hz and w6 to 18.9 Hz, the worse the other way round). So the absorbers of
    each shared mode ``r`` are tuned evenly in squared frequency between the two fixed
    points of Den Hartog's design for their combined modal mass ratio ``mu`` (each
    absorber's mass times ``phi_r^2`` at its dof),
    ``f_r sqrt((1 -+ sqrt(mu / (2 + mu))) / (1 + mu))``, once in the order of ``placed``
    and once reversed (of three or more, only those two orders; several shared modes are
    reversed together); their other values stay the target's.

    Parameters
    ----------
    problem : ModalDesignProblem
        The placement's problem.
    placed : sequence of int
        The indices of its placed absorbers.
    combo : sequence of (tuple, dict)
        One [`targets`][] entry per placed absorber.

    Returns
    -------
    list of list of dict
        Zero or two assignments, one values dict per placed absorber (none without a
        mode shared by two absorbers).
    """
    groups: dict[int, list[int]] = {}
    for k, (label, _) in enumerate(combo):
        if label is not None and label[0] == "mode":
            groups.setdefault(int(label[1]), []).append(k)
    shared = {r: ks for r, ks in groups.items() if len(ks) > 1}
    if not shared:
        return []
    q, out = problem.quantities(problem.start()), []
    for reverse in (False, True):
        values = [dict(v) for _, v in combo]
        for r, ks in shared.items():
            mu = sum(_modal_mass_ratio(problem, q, placed[k], r) for k in ks)
            w = np.sqrt(mu / (2 + mu))
            f_r = float(problem.host.frequencies_hz[r])
            f = f_r * np.sqrt((1 + np.linspace(-w, w, len(ks))) / (1 + mu))
            for k, f_k in zip(ks, f[::-1] if reverse else f, strict=True):
                values[k]["tuning_hz"] = float(f_k)
        out.append(values)
    return out


def targets(problem, i: int) -> list[tuple[tuple, dict]]:
    """Physical tunings of absorber ``i`` of a modal problem, as starts take them.

    For a ``drive`` objective of at most ``MAX_NOTCHES`` distinct load frequencies, a notch
    at each (an undamped absorber tuned to a forcing frequency holds its point still): that
    tuning, damping at its lower bound. Then, of the host modes whose Den Hartog tuning
    (for the absorber's start mass over the mode's modal mass at its dof, ``1/phi^2``) lies
    within its tuning bounds (and the mode within a band of the objective, if it has
    bands), the ``MODES_PER_ABSORBER`` its dof moves most: that tuning and damping.

    Parameters
    ----------
    problem : ModalDesignProblem
        The problem; absorber ``i`` has a free tuning, else it has no targets.
    i : int
        The absorber's index.

    Returns
    -------
    list of (tuple, dict)
        Per target a label (``("load", f)`` or ``("mode", r)``) and its values:
        ``tuning_hz`` (Hz) and ``damping_ratio`` (-).
    """
    from absorber_opt.design.closed_form import den_hartog

    bounds = {v.quantity: (v.low, v.high) for v in problem.variables if v.absorber == i}
    if "tuning_hz" not in bounds:
        return []
    low, high = bounds["tuning_hz"]
    zeta_low = bounds.get("damping_ratio", (None,))[0]
    out = []
    loads = sorted({f for c in problem.load_cases for f in c.frequencies_hz})
    if problem.kind == "drive" and len(loads) <= MAX_NOTCHES:
        out += [(("load", f), {"tuning_hz": f, "damping_ratio": zeta_low}) for f in loads]
    host, q = problem.host, problem.quantities(problem.start())
    phi = host.shapes[host.index(problem.at[i])]
    modes = []
    for r in np.argsort(-(phi**2), kind="stable"):
        f_r = float(host.frequencies_hz[r])
        if phi[r] == 0 or not _in_bands(problem.bands_hz, f_r):
            continue
        dh = den_hartog(_modal_mass_ratio(problem, q, i, int(r)))
        if low <= f_r * dh.tuning_ratio <= high:
            values = {"tuning_hz": f_r * dh.tuning_ratio, "damping_ratio": dh.damping_ratio}
            modes.append((("mode", int(r)), values))
    out += modes[:MODES_PER_ABSORBER]
    return [(label, {q: v for q, v in values.items() if v is not None}) for label, values in out]


def _modal_mass_ratio(problem, q: list, i: int, r: int) -> float:
    """Absorber ``i``'s start mass (``q``: the start's quantities) over host mode ``r``'s
    modal mass at its dof, ``m phi_r^2`` (the host's shapes are mass-normalised)."""
    host = problem.host
    phi = float(host.shapes[host.index(problem.at[i])][r])
    return q[i]["mass_ratio"] * problem.host_mass * phi**2


def _in_bands(bands_hz, f_hz: float) -> bool:
    """Whether ``f_hz`` lies in one of ``bands_hz`` (Hz), or there are none."""
    return not bands_hz or any(a <= f_hz <= b for a, b in bands_hz)


def place(study, workers: int = 2, engine: str = "processes") -> tuple[object, list[dict]]:
    """A modal study with its placement (``study.placement``) resolved.

    Every placement is solved by the study's first method, from its physical starts, and
    ranked ([`Placement.run`][]); the kept placement's local methods (``ipopt``,
    ``penalty``) then start from the start that won it, so ``run`` finds its ranked design
    (another local method of the study from its own best of the kept placement's starts).

    Parameters
    ----------
    study : ModalStudy
        A modal study whose ``placement`` names the candidate dofs and the count to place.
    workers : int
        Worker processes (or Dask workers) that solve the placements.
    engine : str
        ``"processes"``, ``"dask"`` or ``"serial"``.

    Returns
    -------
    study : ModalStudy
        The study with the absorbers of the best placement added to its own, on a host
        at every candidate (ready for ``run``), and no placement left.
    rows : list of dict
        The ranking, best first: dofs, objective (dimensionless), success, status.
    """
    p = study.placement
    base = replace(study, placement=None)
    placement = Placement.of_study(base, p["spec"], p["candidates"], p["count"], base.methods[0])
    rows = placement.run(workers, engine)
    placed = tuple({**placement.spec, "at": d} for d in rows[0]["dofs"])
    kept = replace(placement.study, specs=(*base.specs, *placed))
    options = dict(kept.solver_options)
    for m in dict.fromkeys(base.methods):
        if m not in LOCAL_METHODS or "x0" in options.get(m, {}):
            continue
        # each local method from its own best start: the first method's winning start
        # can be a poor one for another (penalty's won at 0.479 where IPOPT ends at 13.3)
        row = (
            rows[0] if m == base.methods[0] else replace(placement, method=m).solve(rows[0]["dofs"])
        )
        if row["success"] and row["start"] is not None:  # solved again from that start
            options[m] = {**options.get(m, {}), "x0": row["start"]}
    return replace(kept, solver_options=options), rows


def rank(rows: list[dict]) -> list[dict]:
    """Rows sorted: successful by objective, then failed (each group stable).

    Parameters
    ----------
    rows : list of dict
        Placement rows with ``success`` and ``objective``.

    Returns
    -------
    list of dict
        The same rows, ranked best first.
    """
    return sorted(rows, key=lambda r: (not r["success"], r["objective"] if r["success"] else 0))


def table(rows: list[dict]) -> list[dict]:
    """The ranking as plain data (for a design JSON).

    Parameters
    ----------
    rows : list of dict
        Ranked placement rows, best first (as [`rank`][] gives them).

    Returns
    -------
    list of dict
        Per row ``rank`` (from 1), ``dofs``, ``objective`` (dimensionless), ``success``,
        ``status`` and ``starts`` (solves run); the solutions and starts are left out.
    """
    return [
        {
            "rank": i + 1,
            "dofs": r["dofs"],
            "objective": r["objective"],
            "success": r["success"],
            "status": r["status"],
            "starts": r.get("starts", 1),
        }
        for i, r in enumerate(rows)
    ]
