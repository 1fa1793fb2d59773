"""The case-study report as one self-contained HTML page, and its discrepancies as Markdown.

Part of `absorber_opt.report` (which re-exports its public names): rendering only, from
the runs given; running the studies and finding their folders is `absorber_opt.report`'s.
"""

from __future__ import annotations

import base64
import html
import math
import platform
import re
from collections.abc import Sequence
from pathlib import Path

from absorber_opt.report_records import StudyRun
from absorber_opt.report_results import _GREEK, Case, plain_text

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#1b1b1b;line-height:1.45;overflow-wrap:anywhere}
h1{border-bottom:3px solid #2b5d8a;padding-bottom:.2em}h2{color:#2b5d8a;margin-top:2em}
.scroll{overflow-x:auto;max-width:100%;margin:.6em 0 1.2em}
table{border-collapse:collapse;font-size:.92em}
th,td{border:1px solid #c8c8c8;padding:.25em .6em;text-align:right;overflow-wrap:normal}
th{background:#eef3f8;vertical-align:bottom}td:first-child,th:first-child{text-align:left}
td.text,th.text{text-align:left}
figure{margin:1em 0 2em;text-align:center}
figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.92em;color:#444;margin-top:.3em;text-align:left}
.fail{background:#fde8e8;border-left:4px solid #c0392b;padding:.5em 1em}
.disc{border-left:4px solid #e67e22;background:#fff7ee;padding:.4em 1em;margin:.6em 0}
.note{color:#555}nav{display:flex;flex-wrap:wrap;gap:.3em 1em}
pre{white-space:pre-wrap;font-size:.8em}
.summary td:nth-child(2),.summary th:nth-child(2){text-align:left}
.summary ul{margin:0;padding-left:1.1em}
"""

_MATH_WORDS = {"cdot", "times", "approx", "leq", "geq", "infty"}  # mathtext only, not prose
_GREEK_WORD = re.compile(
    r"\b(" + "|".join(k for k in _GREEK if k not in _MATH_WORDS) + r")(?=[_\d\W]|$)"
)
# a one-letter (or Greek) symbol with a short subscript: T_t, lambda_it, theta_0t, m_b
_SUBSCRIPT = re.compile(r"(?<![\w.])([A-Za-zα-ωΔΩΣΦΛ])_(\w{1,6})(?![\w.])")
_DIGIT_SUFFIX = re.compile(r"(?<![\w/.])([α-φψω])(\d)(?!\w)")  # beta0 -> β0 -> β<sub>0</sub>
_VARIABLE = re.compile(r"(\w+)s\[(\d+)\]\.(\w+)")  # absorbers[0].mass_ratio
_POWER = re.compile(r"\^(-?\d+(?:/\d+)?)")


def pretty_html(text: str) -> str:
    """Escape ``text`` for HTML and typeset its plain-text maths.

    Greek names become letters (``omega`` -> ω), one-letter symbols take subscripts
    (``T_t``, ``lambda_it``) and powers superscripts (``m/s^2``). Names of files and code
    (``test_beam``, ``fig_2_1_6.png``) are left alone: only one-letter bases are subscripted.

    Parameters
    ----------
    text : str
        Plain text, possibly with matplotlib mathtext (``$...$``, turned into plain text
        first).

    Returns
    -------
    str
        HTML-escaped text with Unicode Greek letters, ``±`` and ``<sub>``/``<sup>`` tags.
    """
    t = html.escape(plain_text(text) if text.count("$") >= 2 else text, quote=False)
    t = t.replace("+/- ", "± ").replace("+/-", "±")
    t = _GREEK_WORD.sub(lambda m: _GREEK[m.group(1)], t)
    t = _SUBSCRIPT.sub(r"\1<sub>\2</sub>", t)
    t = _DIGIT_SUFFIX.sub(r"\1<sub>\2</sub>", t).replace("χ2", "χ²")
    return _POWER.sub(r"<sup>\1</sup>", t)


#: unit suffixes of column names (``mass_kg``) and how a reader writes them
_UNITS = {
    "N_per_m": "N/m",
    "Ns_per_m": "N s/m",
    "m_s2": "m/s^2",
    "m_s": "m/s",
    "Nm": "N m",
    "kg": "kg",
    "mm": "mm",
    "um": "µm",
    "m": "m",
    "hz": "Hz",
    "N": "N",
    "s": "s",
    "deg": "deg",
    "rad": "rad",
    "pct": "%",
}
_WORDS = {"1dof": "1-DOF"}


def readable_header(column: str) -> str:
    """A column name as a reader expects it: ``mass_kg`` -> mass (kg), ``mu main`` -> μ main.

    Parameters
    ----------
    column : str
        A table's column name: a snake-case code name with a unit suffix (``_kg``,
        ``_N_per_m``, ``_hz``, ...), a design variable (``absorbers[0].mass_ratio``, shown
        1-based) or free text.

    Returns
    -------
    str
        The header as HTML ([`pretty_html`][]), its unit in brackets.
    """
    v = _VARIABLE.fullmatch(column)
    if v:  # a design variable: absorbers[0].mass_ratio -> absorber_1_mass_ratio -> ...
        column = f"{v.group(1)}_{int(v.group(2)) + 1}_{v.group(3)}"
    # a code name (1dof_n24.uy_um, speed_m_s), not mu_1 or lambda_i; dof labels keep dots
    snake = re.fullmatch(r"(\d?[a-z]{2,})((?:_[A-Za-z0-9.]+)+)", column)
    if snake and snake.group(1) not in _GREEK:
        m = re.fullmatch(r"(.+?)_(" + "|".join(_UNITS) + ")", column)
        unit = ""
        if m:
            column, unit = m.group(1), f" ({_UNITS[m.group(2)]})"
        column = " ".join(_WORDS.get(w, w) for w in column.split("_")) + unit
    return pretty_html(column)


def _decimals(v: float, cap: int) -> int:
    """Fewest decimals (at most ``cap``) that write ``v`` exactly."""
    for d in range(cap + 1):
        if abs(round(v, d) - v) <= 1e-9 * abs(v):
            return d
    return cap


def format_column(values: Sequence[object], header: str = "") -> list[str]:
    """Numbers of one column rounded alike for reading (the CSV keeps full precision).

    A column of moderate numbers (within three decades, 0.001 to 1e6) gets one number of
    decimals: enough for five significant digits of its smallest value, fewer if every
    value is exact with fewer (printed reference values keep their digits); percentages
    two decimals. Other columns get four significant digits each. Integers and text are
    shown as they are.

    Parameters
    ----------
    values : sequence
        The column's cells (floats, integers, text or None).
    header : str, optional
        The column's name; a ``%`` in it marks percentages.

    Returns
    -------
    list of str
        One HTML cell text per value (None as ``""``, text through [`pretty_html`][]).
    """
    nums = [abs(v) for v in values if isinstance(v, float) and math.isfinite(v) and v != 0.0]
    lo, hi = min(nums, default=1.0), max(nums, default=1.0)
    fixed = 1e-3 <= lo and hi < 1e6 and hi / lo < 1e3
    cap = 2 if "%" in header else min(6, max(0, 4 - math.floor(math.log10(lo))))
    dec = max((_decimals(v, cap) for v in nums), default=0)
    out = []
    for v in values:
        if v is None:
            out.append("")
        elif isinstance(v, bool) or not isinstance(v, float):
            out.append(pretty_html(str(v)))
        elif not math.isfinite(v):
            out.append(str(v))
        elif fixed or ("%" in header and hi >= 0.01):
            out.append(f"{v:.{dec}f}".replace("-0.00", "0.00") if v else "0")
        elif v == 0.0:
            out.append("0")
        else:
            out.append(f"{v:.4g}")
    return out


def _is_text(values: Sequence[object]) -> bool:
    return all(isinstance(v, str) or v is None for v in values) and any(values)


def _table_html(t) -> str:
    cols = [format_column([row[k] for row in t.rows], c) for k, c in enumerate(t.columns)]
    texty = [_is_text([row[k] for row in t.rows]) for k in range(len(t.columns))]
    head = "".join(
        f"<th class='text'>{readable_header(c)}</th>"
        if texty[k]
        else f"<th>{readable_header(c)}</th>"
        for k, c in enumerate(t.columns)
    )
    body = "".join(
        "<tr>"
        + "".join(
            f"<td class='text'>{cols[k][i]}</td>" if texty[k] else f"<td>{cols[k][i]}</td>"
            for k in range(len(t.columns))
        )
        + "</tr>"
        for i in range(len(t.rows))
    )
    ref = f" <span class='note'>({html.escape(t.source)})</span>" if t.source else ""
    return (
        f"<h4 id='{html.escape(t.name)}'>{pretty_html(t.title)}{ref}</h4><div class='scroll'>"
        f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"
    )


def png_description(path: Path) -> str:
    """The ``Description`` text chunk of a PNG (written by `save_figure`), or ''.

    Parameters
    ----------
    path : pathlib.Path
        A PNG file.

    Returns
    -------
    str
        The description (a ``tEXt`` or uncompressed ``iTXt`` chunk before the image data),
        or ``""`` if there is none.
    """
    data = path.read_bytes()
    pos = 8
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        chunk = data[pos + 8 : pos + 8 + length]
        key, _, value = chunk.partition(b"\0")
        if kind == b"tEXt" and key == b"Description":
            return value.decode("latin-1")
        if kind == b"iTXt" and key == b"Description" and value[:1] == b"\0":
            # uncompressed international text (non-Latin-1, e.g. Greek): flag, method,
            # language tag, translated keyword, then UTF-8 text
            return value[2:].split(b"\0", 2)[-1].decode("utf-8")
        if kind == b"IDAT":
            break  # text chunks written by matplotlib come before the image data
        pos += 12 + length
    return ""


def _figure_html(f, folder: Path) -> str:
    path = folder / f.file
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    alt = f.alt or png_description(path) or f.caption
    ref = f" <span class='note'>(reproduces {html.escape(f.source)})</span>" if f.source else ""
    return (
        f"<figure><img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'>"
        f"<figcaption>{pretty_html(f.caption)}{ref}</figcaption></figure>"
    )


def plural(n: int, word: str) -> str:
    """``1 table``, ``2 tables``, ``1 discrepancy``, ``3 discrepancies``.

    Parameters
    ----------
    n : int
        The count.
    word : str
        The noun in the singular (a final ``y`` becomes ``ies``, else ``s`` is added).

    Returns
    -------
    str
        ``"<n> <word>"`` in the number ``n`` asks for.
    """
    if n == 1:
        return f"1 {word}"
    return f"{n} {word[:-1]}ies" if word.endswith("y") else f"{n} {word}s"


def _summary_html(runs: Sequence[StudyRun]) -> str:
    """The table at the top: each study's headline results and what it found."""
    rows = []
    for r in runs:
        link = f"<a href='#{html.escape(r.name)}'>{html.escape(r.name)}</a>"
        if not r.ok or r.result is None:
            rows.append(
                f"<tr><td>{link}</td><td><b>failed:</b> {html.escape(r.error or '')}</td>"
                "<td></td><td></td></tr>"
            )
            continue
        res = r.result
        head = "".join(f"<li>{pretty_html(s)}</li>" for s in res.summary)
        n_disc = len(res.discrepancies)
        disc = f"<a href='#departures-{html.escape(r.name)}'>{n_disc}</a>" if n_disc else "0"
        rows.append(
            f"<tr><td>{link}</td><td><b>{pretty_html(res.title)}</b>"
            f"{'<ul>' + head + '</ul>' if head else ''}</td>"
            f"<td>{plural(len(res.tables), 'table')}, {plural(len(res.figures), 'figure')}</td>"
            f"<td>{disc}</td></tr>"
        )
    return (
        "<h2 id='summary'>Main results</h2><div class='scroll'><table class='summary'><thead>"
        "<tr><th>study</th><th>headline results</th><th>output</th><th>departures</th></tr>"
        f"</thead><tbody>{''.join(rows)}</tbody></table></div>"
    )


def _note_html(note: str) -> str:
    """A paragraph; lines after the first (a tool's text report) keep their layout."""
    first, _, rest = note.partition("\n")
    return f"<p>{pretty_html(first)}</p>" + (f"<pre>{html.escape(rest)}</pre>" if rest else "")


def _study_html(r: StudyRun, folder: Path) -> list[str]:
    res = r.result
    assert res is not None
    parts = [f"<h2 id='{html.escape(r.name)}'>{pretty_html(res.title)}</h2>"]
    when = f", run {html.escape(r.finished)}" if r.finished else ""
    parts.append(
        f"<p class='note'>study <code>{html.escape(r.name)}</code>, {r.seconds:.1f} s{when}</p>"
    )
    parts += [_figure_html(f, folder) for f in res.figures]
    parts += [_note_html(note) for note in res.notes]
    parts += [_table_html(t) for t in res.tables]
    return parts


def render_html(
    runs: Sequence[StudyRun],
    out_dir: Path,
    total_s: float,
    case: Case,
    *,
    ran: Sequence[str] | None = None,
) -> str:
    """The report as one self-contained HTML page (figures embedded).

    Each study's files are read from ``run.folder`` if set, else ``out_dir / run.name``.
    ``total_s`` (s) is the time of this run, which ran the studies ``ran`` (default all of
    ``runs``; fewer after ``reproduce --only``, the others shown from earlier runs).

    Parameters
    ----------
    runs : sequence of StudyRun
        The studies in report order, this run's and earlier ones'.
    out_dir : pathlib.Path
        The report's output folder, holding one folder per study.
    total_s : float
        Wall time of this run, s.
    case : Case
        The case study: title, introduction and departures section.
    ran : sequence of str, optional
        Names of the studies this run ran; None (the default) for all of ``runs``.

    Returns
    -------
    str
        The HTML page, its PNG figures embedded as base64.
    """
    from absorber_opt import __version__

    n_fig = sum(len(r.result.figures) for r in runs if r.ok and r.result)
    n_disc = sum(len(r.result.discrepancies) for r in runs if r.ok and r.result)
    failed = [r for r in runs if not r.ok]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>absorber_opt: {html.escape(case.title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(case.title)}</h1>",
        f"<p>{pretty_html(case.intro)}</p>",
        f"<p class='note'>absorber_opt {__version__}, Python {platform.python_version()}: "
        f"{plural(len(runs), 'study')}, {plural(n_fig, 'figure')}, "
        f"{plural(n_disc, 'departure')} from the reference, {len(failed)} failed; "
        f"{_took(runs, total_s, ran)}.</p>",
        "<nav><a href='#summary'>main results</a>"
        + "".join(f"<a href='#{html.escape(r.name)}'>{html.escape(r.name)}</a>" for r in runs)
        + "<a href='#departures'>departures</a></nav>",
        _summary_html(runs),
    ]
    for r in failed:
        parts.append(
            f"<div class='fail' id='{html.escape(r.name)}'><b>Study {html.escape(r.name)} "
            f"failed:</b> {html.escape(r.error or '')}<pre>{html.escape(r.traceback)}</pre></div>"
        )
    for r in runs:
        if r.ok and r.result is not None:
            parts += _study_html(r, r.folder or out_dir / r.name)
    parts.append(f"<h2 id='departures'>{html.escape(case.departures_title)}</h2>")
    parts.append(f"<p>{pretty_html(case.departures_intro)}</p>")
    for r in runs:
        if not r.ok or r.result is None:
            continue
        for k, d in enumerate(r.result.discrepancies):
            anchor = f" id='departures-{html.escape(r.name)}'" if k == 0 else ""
            parts.append(
                f"<div class='disc'{anchor}><b>{pretty_html(d.title)}</b> "
                f"<span class='note'>({html.escape(r.name)})</span><br>"
                f"Reference: {pretty_html(d.reference)}<br>Toolkit: {pretty_html(d.toolkit)}<br>"
                f"Evidence: {pretty_html(d.evidence)}</div>"
            )
    parts.append("</body></html>")
    return "\n".join(parts)


def _took(runs: Sequence[StudyRun], total_s: float, ran: Sequence[str] | None) -> str:
    """``this run took 40 s``, or after ``--only`` what that time covers."""
    ran = [r.name for r in runs] if ran is None else list(ran)
    earlier = [r.name for r in runs if r.name not in ran]
    if not earlier:
        return f"this run took {total_s:.0f} s"
    names = f" ({', '.join(ran)})" if len(ran) <= 3 else ""
    return (
        f"this run took {total_s:.0f} s for the {plural(len(ran), 'study')} it ran{names}; "
        f"the other {plural(len(earlier), 'study')} {'is' if len(earlier) == 1 else 'are'} "
        "shown from earlier runs"
    )


def render_discrepancies_md(runs: Sequence[StudyRun], case: Case) -> str:
    """The discrepancies of every study (and its failure, if it failed) as Markdown.

    Parameters
    ----------
    runs : sequence of StudyRun
        The studies in report order.
    case : Case
        The case study; its ``departures_title`` heads the page.

    Returns
    -------
    str
        One section per discrepancy: title and study, reference, toolkit and evidence.
    """
    lines = [f"# {case.departures_title}", ""]
    for r in runs:
        if r.ok and r.result:
            for d in r.result.discrepancies:
                lines += [
                    f"## {d.title} ({r.name})",
                    f"- reference: {d.reference}",
                    f"- toolkit: {d.toolkit}",
                    f"- evidence: {d.evidence}",
                    "",
                ]
        elif not r.ok:
            lines += [f"## study {r.name} FAILED", f"- {r.error}", ""]
    return "\n".join(lines)
