"""The targets ``absorber-opt bench`` names, one row each, judged only on what it measured.

:func:`rows` reads the combined result of the benchmark modules (``frf``, ``modal``,
``nabs``, ``devices``, ``commands``, ``simulate``; a module that failed or was not run is
``{"error": reason}`` or missing) and gives one row per target: what was measured, its
spread, its iteration counts and the verdict ``met``, ``NOT MET`` or ``not measured
(reason)``. A row whose measurement is missing, or was made at a reduced size
(``--quick``), is never given ``met`` or ``NOT MET``. Library calls are judged on their
CPU time (one BLAS thread; the machine may be shared), commands on the wall time their
target names.
"""

from __future__ import annotations

from collections.abc import Callable


class NotMeasured(Exception):
    """The row's measurement is not in the result (the message says why)."""


def _section(result: dict, *keys: str):
    d = result
    for k in keys:
        if not isinstance(d, dict) or k not in d or d[k] is None:
            raise NotMeasured(f"{'.'.join(keys)} not run")
        d = d[k]
        if isinstance(d, dict) and "not_run" in d:
            raise NotMeasured(d["not_run"])
        if isinstance(d, dict) and "error" in d:
            raise NotMeasured(f"{'.'.join(keys)} failed: {d['error']}")
    return d


def _row(name: str, target: str, measure: Callable[[], tuple], reduced: str | None) -> dict:
    """``measure()`` gives (value text, ok, iterations text); a verdict only if measured
    at the target's own size."""
    try:
        value, ok, iterations = measure()
    except NotMeasured as e:
        return {
            "name": name,
            "target": target,
            "value": "-",
            "iterations": "-",
            "verdict": f"not measured ({e})",
        }
    if reduced:
        verdict = f"not measured (--quick: {reduced})"
    else:
        verdict = "met" if ok else "NOT MET"
    return {
        "name": name,
        "target": target,
        "value": value,
        "iterations": iterations,
        "verdict": verdict,
    }


def _rng(lo: float, hi: float, fmt: str = "{:.3g}") -> str:
    return f"{fmt.format(lo)}-{fmt.format(hi)}"


def _sweep_command(r: dict):
    c = _section(r, "sweep", "command")
    ok = c["ratio"] >= 5.0 and c["no_worse_share"] >= 0.95
    value = (
        f"{c['ratio']:.2f}x ({_rng(c['ratio_min'], c['ratio_max'], '{:.2f}')} over "
        f"{c['repeats']}), {100 * c['no_worse_share']:.1f} % no worse"
    )
    its = f"cmd {c.get('command_iterations', '?')}, SLSQP {c.get('slsqp_iterations', '?')}"
    return value, ok, its


def _kernel(i: int):
    def measure(r: dict):
        c = _section(r, "frf", "cases")[i]
        k = c["kernel_over_bound"]
        value = f"{k['best']:.2f}x ({_rng(k['min'], k['max'], '{:.2f}')}), {c['kernel']}"
        return value, k["best"] <= 5.0, "-"

    return measure


def _nabs_row(r: dict, kind: str, n: int) -> dict:
    rows = [x for x in _section(r, "nabs", kind, "rows") if x["absorbers"] == n]
    if not rows:
        raise NotMeasured(f"N={n} not in this run")
    return rows[0]


def _nabs(kind: str, n: int, limit: float):
    def measure(r: dict):
        x = _nabs_row(r, kind, n)
        lo, hi = x.get("cpu_range_s", [x["cpu_s"]] * 2)
        value = f"{x['cpu_s']:.3g} s CPU ({_rng(lo, hi)}; wall {x['time_s']:.3g} s)"
        ok = x["success"] and x["cpu_s"] < limit
        value += "" if x["success"] else ", FAILED"
        its = ",".join(str(i) for i in x.get("iterations_each", [x["iterations"]]))
        g = x.get("slsqp_grid")
        if g is not None:  # the alternative beside it, with its true peak
            q = x.get("slsqp_over_ipopt", {})
            ratio = q.get("median", float("nan"))
            value += (
                f"; SLSQP grid {g['cpu_s']:.3g} s, {ratio:.2f}x "
                f"({_rng(q.get('min', ratio), q.get('max', ratio), '{:.2f}')}), "
                f"peak {g['true_peak']:.7g} vs {x['objective']:.7g}"
            )
            its += f"; SLSQP {g['iterations']}"
            ok = ok and ratio > 1.0 if n <= 2 else ok
        return value, ok, its

    return measure


def _modal(n: int, limit: float):
    def measure(r: dict):
        rows = [t for t in _section(r, "modal").get("targets", []) if t["absorbers"] == n]
        if not rows:
            raise NotMeasured(f"{n} absorbers not in this run")
        t = rows[0]
        its = t["iterations_each"]
        med = sorted(its)[len(its) // 2]
        outliers = [i for i in its if i > 1.5 * med]
        value = (
            f"{t['cpu_s']:.3g} s CPU ({_rng(t['cpu_min_s'], t['cpu_max_s'])}; wall "
            f"{t['wall_median_s']:.3g} s), {len(outliers)} outlier(s)"
        )
        ok = t["success"] and t["cpu_s"] < limit and not outliers
        value += "" if t["success"] else ", FAILED"
        return value, ok, ",".join(map(str, its))

    return measure


def _modal_form(what: str):
    def measure(r: dict):
        m = _section(r, "frf", "modal_form")
        if what == "memory":
            return f"{m['process_peak_mb']:.0f} MB peak RSS", m["process_peak_mb"] < 500.0, "-"
        total = m["build_s"] + m["frf_s"]
        load = m.get("kernel_load_s")
        once = f"; + {load:.2g} s once per process to load the kernel" if load else ""
        return f"{total:.3g} s wall ({m['method']}{once})", total < 0.2, "-"

    return measure


def _command(name: str, limit: float):
    def measure(r: dict):
        c = _section(r, "commands", name)
        w = c["wall_s"]
        if isinstance(w, dict):
            value = (
                f"{w['median']:.3g} s wall ({_rng(w['min'], w['max'])} over "
                f"{w['runs']}; CPU {c['cpu_s']['median']:.3g} s)"
            )
            w = w["median"]
        else:
            value = f"{w:.3g} s wall (1 run; CPU incl. workers {c['cpu_s']:.3g} s)"
        its = c.get("iterations", "-")
        its = ", ".join(f"{k} {v}" for k, v in its.items()) if isinstance(its, dict) else its
        return value, w < limit, its

    return measure


def _device(name: str):
    def measure(r: dict):
        d = _section(r, "devices")
        rows = {x["device"]: x for x in d["rows"]}
        x, tmd = rows[name], rows["tmd"]
        value = (
            f"{x['ratio']:.2f}x ({_rng(x['ratio_min'], x['ratio_max'], '{:.2f}')} over "
            f"{d['repeats']}; {x['cpu_s']:.3g} s vs {tmd['cpu_s']:.3g} s CPU)"
        )
        its = (
            f"{','.join(map(str, x['iterations']))} vs TMD {','.join(map(str, tmd['iterations']))}"
        )
        return value, x["success"] and x["ratio"] <= 2.0, its

    return measure


def _simulate(r: dict):
    s = _section(r, "simulate")
    return (
        f"{s['time_s']:.3g} s wall ({s['states']} states, {s['method']}, {s['modes_kept']} modes)",
        s["time_s"] < 10.0,
        "-",
    )


def _python_control(r: dict):
    c = _section(r, "frf", "cases")[0]
    if "python_control_over_toolkit" not in c:
        raise NotMeasured("python-control not run")
    p = c["python_control_over_toolkit"]
    return f"{p['best']:.0f}x ({_rng(p['min'], p['max'], '{:.0f}')})", p["best"] >= 200.0, "-"


def _tail_boom(r: dict):
    tb = _section(r, "frf", "tail_boom")
    return f"{tb['frf_s']:.3g} s CPU (wall {tb['frf_wall_s']:.3g} s)", tb["frf_s"] < 10.0, "-"


def rows(result: dict, quick: bool = False) -> list[dict]:
    """Every target's row (see the module docstring); ``quick`` marks the reduced ones."""
    q = (lambda why: why) if quick else (lambda why: None)  # noqa: E731
    frf = result.get("frf") or {}
    cases = frf.get("cases") or [{}, {}]
    large = cases[-1].get("states", "?") if isinstance(cases[-1], dict) else "?"
    spec = [
        (
            "sweep command 400 rpm / SLSQP loop",
            ">= 5x, >= 95 % no worse",
            _sweep_command,
            q("20 speeds, 1 run"),
        ),
        ("FRF kernel / division bound, 404 st.", "<= 5x", _kernel(0), q("200 frequencies")),
        (
            "FRF kernel / division bound, 6404 st.",
            "<= 5x",
            _kernel(-1),
            q(f"{large} states, 200 frequencies"),
        ),
        ("python-control / toolkit, 404 st.", ">= 200x", _python_control, q("200 freq.")),
        ("tail boom FE FRF, ~6400 states", "< 10 s", _tail_boom, None),
        ("hinf 1-DOF N=1 (and vs SLSQP grid)", "< 0.3 s, faster", _nabs("hinf", 1, 0.3), None),
        ("hinf 1-DOF N=2 (and vs SLSQP grid)", "< 0.3 s, faster", _nabs("hinf", 2, 0.3), None),
        ("hinf 1-DOF N=16", "< 1 s", _nabs("hinf", 16, 1.0), None),
        ("hinf 1-DOF N=32", "< 4 s", _nabs("hinf", 32, 4.0), None),
        ("h2 1-DOF N=32", "< 1 s", _nabs("h2", 32, 1.0), None),
        ("h2 1-DOF N=64", "< 4 s", _nabs("h2", 64, 4.0), None),
        *[
            (
                f"modal tail boom 30 modes, {n} abs.",
                f"< {t:g} s, no outliers",
                _modal(n, t),
                q("1 repeat") if n == 4 else None,
            )
            for n, t in ((4, 0.5), (8, 1.0), (16, 2.0), (32, 8.0))
        ],
        (
            "FRF 25,000-state modal form, memory",
            "< 500 MB",
            _modal_form("memory"),
            q("2000 states"),
        ),
        ("FRF 25,000-state modal form, time", "< 0.2 s", _modal_form("time"), q("2000 states")),
        ("design command (default study)", "< 0.4 s wall", _command("design", 0.4), q("1 run")),
        ("reproduce --out, default settings", "< 20 s wall", _command("reproduce", 20.0), None),
        *[
            (f"device {d} design / TMD's", "<= 2x", _device(d), q("2 repeats"))
            for d in ("tmdi", "parallel", "series", "hysteretic")
        ],
        *[
            (f"output {o} design / TMD's", "<= 2x", _device(o), q("2 repeats"))
            for o in (
                "velocity",
                "acceleration",
                "stroke",
                "force",
                "base relative",
                "base absolute acc.",
            )
        ],
        ("simulate tail boom 6394 st. 10 s 2 kHz", "< 10 s wall", _simulate, None),
    ]
    out = []
    for name, target, fn, reduced in spec:
        out.append(_row(name, target, lambda fn=fn: _call(fn, result), reduced))
    return out


def _call(fn: Callable, result: dict):
    try:
        return fn(result)
    except (KeyError, IndexError, TypeError) as e:  # a result without the row's entry
        raise NotMeasured(f"no {e} in the result") from None


def text(table: list[dict]) -> list[str]:
    """The targets as aligned lines: name, target, verdict; value and iterations below."""
    lines = ["Targets (verdicts only on what this run measured):"]
    for t in table:
        lines.append(f"  {t['name']:<40} {t['target']:<24} {t['verdict']}")
        if t["value"] != "-":
            lines.append(f"      {t['value']}; iterations {t['iterations']}")
    return lines
