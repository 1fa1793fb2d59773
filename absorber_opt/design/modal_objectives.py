"""The chatter objective and the spectrum-weighted h2 on a modal host.

[`ModalDesignProblem`][absorber_opt.design.modal_problem.ModalDesignProblem] reads these
two of the 1-DOF host's objectives ([`absorber_opt.design.chatter`][],
[`absorber_opt.design.spectra`][]) as follows, dimensionless as its other objectives are
(``k_ref`` the host's reference stiffness, ``w_1`` its first retained mode, rad/s):

- ``psd_h2(spectrum)``: ``sum_o int_band (w_o |x_o| k_ref / |F|)^2 S(f) d(w / w_1)``, the
  modal h2's graded Gauss quadrature with ``S`` in its weights. Its panels are split at a
  table's breakpoints (``S`` is linear on each) and graded to a rational spectrum's own
  poles as well as to the design's peaks. A table (``band_white``, ``read_spectrum``)
  integrates over its own span (``S = 0`` outside it); a spectrum with no finite band
  (``kanai_tajimi``, ``rotor_harmonics``) needs ``bands_hz``: the modal host's retained
  modes and residual flexibility hold over a band only, so no cut-off is guessed.
- ``chatter(band)``: ``max over the band of -Re(x_tool / F) k_ref w_tool`` at a tool point:
  the one output, with every load case a single force at that same point (its phase
  divides out). Its epigraph level ``t`` is the value itself, bounded below by 0 as on the
  1-DOF host; its rows are linear in the lifted output ``Y = x k_ref / |F|``:
  ``-w (Re Y Re u - Im Y Im u) <= t`` with ``u = |F| / F``.

An objective written once against the host protocol (``on_response``,
[`absorber_opt.design.objectives.OnResponse`][]) is handed the modal host's response as
``response(f_hz) -> [(weight, re, im), ...]``: one term per load case and measured row
(output point, or listed stroke), ``(w_o, x_o g k_ref / |F|)`` with ``g`` the measured
quantity's gain, the terms ``drive`` sums. The solvers use its eliminated form
([`response_function`][]), numpy evaluation the coupled solve
([`absorber_opt.design.modal_host.coupled_response`][]).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
#: the objectives whose value is an epigraph level (hinf: a squared peak; chatter: itself)
EPIGRAPH_KINDS = ("hinf", "chatter")
#: the objectives optimised on the graded band quadrature
QUADRATURE_KINDS = ("h2", "psd_h2")


def modal_objective(objective, bands_hz) -> tuple[str, tuple, object] | None:
    """The kind, bands (Hz) and objective object of a ``chatter`` or ``psd_h2`` given to a
    modal host's ``minimize`` (None for the other objectives).

    Parameters
    ----------
    objective : str or objective
        ``"chatter"`` (with one band in ``bands_hz``), ``chatter(band)``, or
        ``psd_h2(spectrum)``; anything else gives None.
    bands_hz : sequence of (float, float)
        Bands, Hz: the named chatter's band, or the bands a ``psd_h2`` integrates over
        (needed for a spectrum with no finite band; a table's own span otherwise).

    Returns
    -------
    (str, tuple, object) or None
        ``kind``, the bands ``((low, high), ...)`` in Hz and the objective object.

    Raises
    ------
    ValueError
        One line: ``psd_h2`` by name (it needs its spectrum), a named chatter without
        exactly one band, or a ``psd_h2`` with no finite band and no ``bands_hz``.
    """
    from absorber_opt.design.chatter import chatter

    kind = objective if isinstance(objective, str) else getattr(objective, "kind", None)
    if kind not in ("chatter", "psd_h2"):
        return None
    bands = tuple((float(a), float(b)) for a, b in bands_hz)
    if kind == "chatter":
        if isinstance(objective, str):
            if len(bands) != 1:
                raise ValueError("chatter on a modal host needs one band: bands_hz=[(lo, hi)]")
            objective = chatter(bands[0])
        return kind, (tuple(objective.band_hz),), objective
    if isinstance(objective, str):
        raise ValueError("psd_h2 on a modal host needs its spectrum: minimize(psd_h2(spectrum))")
    table = getattr(objective.spectrum, "frequencies_hz", None)
    if not bands and table is None:
        raise ValueError(
            "psd_h2 of a spectrum with no finite band (kanai_tajimi, rotor_harmonics) on a "
            "modal host needs bands_hz=[(low_hz, high_hz)] within its retained modes"
        )
    return kind, bands or ((float(table[0]), float(table[-1])),), objective


def check_chatter(prob) -> None:
    """Refuse a chatter problem without a tool point (ValueError, one line).

    Parameters
    ----------
    prob : ModalDesignProblem
        The problem: one output (the tool point), measured as a displacement, and every
        load case a single force at that point.

    Raises
    ------
    ValueError
        If the outputs, the measured quantity or a load case do not make a tool point.
    """
    names, _ = prob._outs()
    if len(names) != 1 or prob.quantity != "displacement":
        raise ValueError(
            "chatter on a modal host needs one output, the tool point, measured as a "
            f"displacement (got {names} as {prob.quantity})"
        )
    for c in prob.load_cases:
        if set(c.forces) != {names[0]}:
            raise ValueError(
                f"chatter needs each load case a single force at the tool point {names[0]!r} "
                f"(the tool-point FRF); load case {c.name or '?'} acts at {sorted(c.forces)}"
            )


def chatter_curves(prob, absorbers, f_hz) -> np.ndarray:
    """``-Re(x_tool / F) k_ref w_tool`` (-) per load case, shape ``(n_cases, n_f)``.

    Parameters
    ----------
    prob : ModalDesignProblem
        The chatter problem ([`check_chatter`][] holds).
    absorbers : sequence of Absorber
        The design.
    f_hz : array_like
        Frequencies, Hz, shape ``(n_f,)``.

    Returns
    -------
    numpy.ndarray
        The signed curves, dimensionless (positive where the real part is negative).
    """
    (tool,), wo = prob._outs()
    rows = []
    for c in prob.load_cases:
        x, _ = prob.response(absorbers, f_hz, c)
        rows.append(-(x[0] / c.forces[tool]).real * (wo[0] * prob.host.reference_stiffness))
    return np.array(rows)


def unit_phase(prob, case) -> complex:
    """``u = |F| / F`` of a chatter load case: ``Re(Y u)`` is ``Re(x / F) k_ref``.

    Parameters
    ----------
    prob : ModalDesignProblem
        The chatter problem.
    case : LoadCase
        One of its load cases (a single force at the tool point, N).

    Returns
    -------
    complex
        The unit phase factor (-).
    """
    (tool,), _ = prob._outs()
    return case.scale_N / case.forces[tool]


def chatter_grid_rows(prob, z, n_f: int, t, case):
    """The chatter epigraph rows ``-w Re(Y u) - t`` (``<= 0``) of one lifted grid.

    Parameters
    ----------
    prob : ModalDesignProblem
        The chatter problem.
    z : casadi.SX
        The grid's lifted variables as one column (column-major ``(n_z, n_f)``: attachment
        points' re, im, then the output's re, im), dimensionless.
    n_f : int
        Frequencies of the grid.
    t : casadi.SX
        The epigraph level (-).
    case : LoadCase
        The grid's load case.

    Returns
    -------
    casadi.SX
        ``n_f`` rows, dimensionless.
    """
    import casadi as cs

    zm = cs.reshape(z, z.numel() // n_f, n_f)
    n_p = len(dict.fromkeys(prob.at))
    u, w = unit_phase(prob, case), prob._outs()[1][0]
    re = zm[2 * n_p, :] * u.real - zm[2 * n_p + 1, :] * u.imag
    return cs.vec(-w * re) - t


def chatter_point_rows(prob, case, *pairs) -> list:
    """``q = -w Re(Y u)`` of lifted (re, im) pairs: at a tracked chatter maximum, its
    value, and (``q`` being linear in ``Y``) its slope and curvature in ``nu`` from the
    derivatives of ``Y``.

    Parameters
    ----------
    prob : ModalDesignProblem
        The chatter problem.
    case : LoadCase
        The load case.
    *pairs : (casadi.SX, casadi.SX)
        The output's lifted (re, im), or its derivatives in ``nu``, dimensionless.

    Returns
    -------
    list of casadi.SX
        ``q`` of each pair (-): the value ``<= t``, the slope held at 0, the curvature
        held ``<= 0``.
    """
    u, w = unit_phase(prob, case), prob._outs()[1][0]
    return [-w * (a * u.real - b * u.imag) for a, b in pairs]


def chatter_function(n_p: int, at, devices=None):
    """CasADi function of one frequency: ``(a, w, h) -> (Re x_O, Im x_O)``, the eliminated
    form for the penalty method (as
    [`point_function`][absorber_opt.design.modal_host.point_function]).

    Parameters
    ----------
    n_p : int
        Distinct attachment points.
    at : sequence of int
        Attachment-point index of each absorber.
    devices : sequence, optional
        Per absorber None or its linked device's name, as for ``point_function``; None
        (the default) for all TMDs.

    Returns
    -------
    casadi.Function
        ``a`` the absorbers' masses (kg), dampings (N s/m), stiffnesses (N/m), then with
        ``devices`` their inertances (kg) or loss factors (-); ``w`` rad/s;
        ``h`` the packed receptances of one output (m/N times N) -> its real and
        imaginary displacement, m.
    """
    import casadi as cs

    from absorber_opt.design.modal_host import coupled_parts, unpacked_receptances

    n_a = len(at)
    a, w = cs.SX.sym("a", (3 if devices is None else 4) * n_a), cs.SX.sym("w")
    h, H = unpacked_receptances(n_p, 1)
    ma, ca, ka = ([a[q * n_a + j] for j in range(n_a)] for q in range(3))
    links = None
    if devices is not None:  # the link (device, inertance or loss factor) of each
        links = [None if d is None else (d, a[3 * n_a + j]) for j, d in enumerate(devices)]
    o_r, o_i, _, _ = coupled_parts(H, w, list(at), ma, ca, ka, links=links)
    return cs.Function("chatter_point", [a, w, h], [o_r[0], o_i[0]])


def chatter_penalty_rows(prob, a, case, freqs):
    """``-w Re(x / F) k_ref`` on a grid, CasADi MX (the penalty method's epigraph rows).

    Parameters
    ----------
    prob : ModalDesignProblem
        The chatter problem.
    a : casadi.MX
        The absorbers' masses (kg), dampings (N s/m) and stiffnesses (N/m), stacked, then
        any linked device's inertance (kg) or loss factor (-).
    case : LoadCase
        The load case (one force at the tool point, N).
    freqs : sequence of float
        The grid, Hz.

    Returns
    -------
    casadi.MX
        The values (-), one per frequency.
    """
    import casadi as cs

    from absorber_opt.design.modal_host import pack_receptances

    devices = prob._devices()
    key = (len(dict.fromkeys(prob.at)), tuple(prob._idx()), devices and tuple(devices))
    if getattr(prob, "_chatter_key", None) != key:  # built once per problem shape
        prob._chatter_fun, prob._chatter_key = chatter_function(*key), key
    n = len(freqs)
    h = pack_receptances(prob._H(case, np.asarray(freqs, float)))
    w = cs.DM(TWO_PI * np.asarray(freqs, float)).T
    re, im = prob._chatter_fun.map(n)(cs.repmat(a, 1, n), w, cs.DM(h))
    u = 1.0 / case.forces[prob._outs()[0][0]]
    wk = prob._outs()[1][0] * prob.host.reference_stiffness
    return cs.vec(-wk * (re * u.real - im * u.imag))


def spectrum_edges(spectrum, lo: float, hi: float) -> list[np.ndarray]:
    """Panel edges (Hz) in ``[lo, hi]`` the spectrum asks for: a table's breakpoints, or a
    rational spectrum's poles graded (``pole_following_edges``).

    Parameters
    ----------
    spectrum : TableSpectrum or RationalSpectrum
        The force PSD.
    lo, hi : float
        The band, Hz.

    Returns
    -------
    list of numpy.ndarray
        Edge sets, Hz, each within ``[lo, hi]``.
    """
    from absorber_opt.design.objectives import pole_following_edges

    table = getattr(spectrum, "frequencies_hz", None)
    if table is not None:
        f = np.asarray(table, float)
        return [f[(f > lo) & (f < hi)]]
    poles = []
    for _, f0, zeta, _ in spectrum.components:
        # S(f) is singular where 1 - r^2 + 2 i zeta r = 0, r = f / f0 = i zeta +- sqrt(1 - zeta^2)
        for r in 1j * zeta + np.array([1.0, -1.0]) * np.sqrt(complex(1.0 - zeta * zeta)):
            poles.append(complex(-abs(f0 * r.imag), abs(f0 * r.real)))
    return [pole_following_edges(lo, hi, np.array(poles))]


def response_function(n_p: int, n_o: int, at, devices=None, to=None):
    """CasADi function of one frequency: ``(a, w, h) -> (Re x_O, Im x_O, Re s, Im s)``, the
    outputs and strokes in parts (``point_function``'s inputs, not squared).

    Parameters
    ----------
    n_p : int
        Distinct attachment points (then the inerters' other points).
    n_o : int
        Outputs.
    at : sequence of int
        Attachment-point index of each absorber.
    devices : sequence, optional
        Per absorber None or its linked device's name; None (the default): no link.
    to : sequence, optional
        Per absorber None or its inerter's point index; None (the default): none.

    Returns
    -------
    casadi.Function
        ``a`` as for [`absorber_opt.design.modal_host.point_function`][] (masses kg,
        dampings N s/m, stiffnesses N/m, then links' and inerters' quantities), ``w`` rad/s,
        ``h`` the packed receptances of one frequency -> columns ``(n_o, 1)`` twice and
        ``(n_abs, 1)`` twice, in the units of ``h``.
    """
    import casadi as cs

    from absorber_opt.design.modal_host import coupled_parts, unpacked_receptances

    n_a = len(at)
    n_blocks = (3 if devices is None else 4) + (0 if to is None else 1)
    a, w = cs.SX.sym("a", n_blocks * n_a), cs.SX.sym("w")
    h, H = unpacked_receptances(n_p, n_o)
    ma, ca, ka = ([a[q * n_a + j] for j in range(n_a)] for q in range(3))
    links = None
    if devices is not None:
        links = [None if d is None else (d, a[3 * n_a + j]) for j, d in enumerate(devices)]
    pairs = None
    if to is not None:  # the inertances, the last block
        base = (n_blocks - 1) * n_a
        pairs = [None if t is None else (t, a[base + j]) for j, t in enumerate(to)]
    parts = coupled_parts(H, w, list(at), ma, ca, ka, links=links, to=pairs)
    return cs.Function("response_parts", [a, w, h], [cs.vertcat(*v) for v in parts])


def on_response_expression(prob, a, ma, ca, ka):
    """The problem's ``on_response`` objective as a CasADi expression of the design.

    Parameters
    ----------
    prob : ModalDesignProblem
        The problem (its load cases, outputs and measured quantity).
    a : casadi.MX or casadi.SX
        The absorbers' stacked quantities, as [`response_function`][] reads them.
    ma, ca, ka : sequence
        Per absorber: dynamic mass (kg), damping (N s/m), stiffness (N/m), as expressions.

    Returns
    -------
    casadi.MX or casadi.SX
        The objective, dimensionless.
    """
    import casadi as cs

    from absorber_opt.design.modal_host import pack_receptances
    from absorber_opt.design.objectives import ResponseDesign

    devices, to = prob._devices(), prob._to()
    key = (len(prob._points()), len(prob._outs()[0]), tuple(prob._idx()))
    key += (None if devices is None else tuple(devices), None if to is None else tuple(to))
    if getattr(prob, "_response_key", None) != key:  # built once per problem shape
        prob._response_fun, prob._response_key = response_function(*key), key
    k = prob.host.reference_stiffness

    def response(f_hz):
        f = np.array([float(f_hz)])
        terms = []
        for c in prob.load_cases:
            h = cs.DM(pack_receptances(prob._H(c, f)))
            o_r, o_i, s_r, s_i = prob._response_fun(a, TWO_PI * f[0], h)
            re, wo = prob._measured(o_r, s_r)
            im, _ = prob._measured(o_i, s_i)
            terms += [
                (float(wj), re[j] * k / c.scale_N, im[j] * k / c.scale_N) for j, wj in enumerate(wo)
            ]
        return terms

    host = prob.host
    design = ResponseDesign(tuple(ma), tuple(ca), tuple(ka), host.reference_mass, k)
    return prob.objective.on_response(response, design)


def on_response_value(prob, absorbers) -> float:
    """The problem's ``on_response`` objective of a design, numpy (its ``value_on_response``
    on the coupled solve).

    Parameters
    ----------
    prob : ModalDesignProblem
        The problem.
    absorbers : sequence of Absorber
        The design, one absorber per added absorber.

    Returns
    -------
    float
        The objective, dimensionless.
    """
    from absorber_opt.design.objectives import ResponseDesign

    k = prob.host.reference_stiffness

    def response(f_hz):
        f = np.array([float(f_hz)])
        terms = []
        for c in prob.load_cases:
            x, wo = prob._measured(*prob.response(absorbers, f, c))
            y = x[:, 0] * prob.gain(f)[0] * k / c.scale_N
            terms += [(float(wj), float(y[j].real), float(y[j].imag)) for j, wj in enumerate(wo)]
        return terms

    cols = ([a.dynamic_mass for a in absorbers], [a.damping for a in absorbers])
    cols += ([a.stiffness for a in absorbers],)
    ma, ca, ka = (tuple(float(v) for v in col) for col in cols)
    design = ResponseDesign(ma, ca, ka, float(prob.host.reference_mass), k)
    return prob.objective.value_on_response(response, design)


def on_response_nlp(prob, s0) -> dict:
    """The IPOPT NLP of an ``on_response`` objective: the eliminated form (the penalty
    method's ``_nlp``, its stroke and mass rows), as ``_lifted_nlp`` returns it.

    Parameters
    ----------
    prob : ModalDesignProblem
        The problem.
    s0 : array_like
        The scaled start design, shape ``(n_variables,)``.

    Returns
    -------
    dict
        ``nlp`` (CasADi MX), ``x0``, ``lbx``, ``ubx`` (the box ``[0, 1]``), ``lbg`` (every
        row ``<= 0``) and ``names`` of the rows.
    """
    x, f, g, names = prob._nlp(())
    n = len(prob.variables)
    return {
        "nlp": {"x": x, "f": f, "g": g},
        "x0": np.asarray(s0, float),
        "lbx": np.zeros(n),
        "ubx": np.ones(n),
        "lbg": np.full(g.numel(), -math.inf),
        "names": names,
    }
