"""A structure seen through its own modes at the points that matter: the modal host.

The host receptance between two points ``a`` and ``b`` is the modal sum over the retained
modes plus the static flexibility of the truncated ones (residual flexibility),

    H_ab(w) = sum_r phi_ar phi_br / (w_r^2 - w^2 + 2 i zeta_r w_r w) + R_ab,
    R = G - sum_r phi_r phi_r^T / w_r^2,

with mass-normalised shapes ``phi`` (kg^-1/2) and ``G`` the static flexibility (m/N) at
the points. ``R`` keeps the response right below the retained band, where the truncated
modes act as springs. Absorbers sit at attachment points ``P`` (several may share one); each
acts on the structure as its apparent dynamic stiffness ``z_j = -w^2 m_j T_j`` with
``T_j = (k_j + i c_j w) / (k_j - m_j w^2 + i c_j w)``. Eliminating them leaves a complex
solve of the size of ``P``, never of the model:

    (I + H_PP Z) x_P = H_PL f,      x_O = H_OL f - H_OP Z x_P,

with ``Z = diag(sum of z_j at each point)``. Absorber ``j`` moves relative to its
attachment by ``x_p (T_j - 1)`` (its stroke). :func:`coupled_parts` writes this once with
real and imaginary parts, so the same code evaluates numpy arrays and builds CasADi
expressions; :func:`coupled_response` is its complex numpy twin. With one retained mode and
the absorbers at the reference point this is exactly the 1-DOF host of
:func:`absorber_opt.design.reduction.reduce_to_host` with ``method="modal"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from absorber_opt.design.absorber import Absorber, Host
from absorber_opt.model import MCK

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class ModalHost:
    """Retained modes of a structure at named points, with residual flexibility.

    Parameters
    ----------
    frequencies_hz, damping_ratios
        (n_modes,) natural frequencies (Hz) and modal damping ratios (-).
    shapes
        (n_points, n_modes) mass-normalised mode shapes at the points, kg^-1/2.
    points
        Dof label of each point (row of ``shapes``).
    residual
        (n_points, n_points) static flexibility of the truncated modes, m/N.
    reference
        The point that mass ratios and the normalisation refer to.
    reference_mass
        kg: the modal mass of the first retained mode at ``reference`` (``1/phi^2``) unless
        the study states another.
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    points: tuple[str, ...]
    residual: np.ndarray
    reference: str
    reference_mass: float

    @property
    def n_modes(self) -> int:
        return len(self.frequencies_hz)

    @property
    def reference_stiffness(self) -> float:
        """N/m: ``(2 pi f_1)^2 m_ref``, the stiffness that makes responses dimensionless."""
        return (TWO_PI * float(self.frequencies_hz[0])) ** 2 * self.reference_mass

    def index(self, point: str) -> int:
        try:
            return self.points.index(point)
        except ValueError:
            raise KeyError(f"point {point!r} is not one of {', '.join(self.points)}") from None

    def receptance(self, frequency_hz, rows: Sequence[str], cols: Sequence[str]) -> np.ndarray:
        """(len(rows), len(cols), n_freq) complex host receptance, m/N."""
        w = TWO_PI * np.atleast_1d(np.asarray(frequency_hz, float))
        wr = TWO_PI * np.asarray(self.frequencies_hz, float)
        zeta = np.asarray(self.damping_ratios, float)
        den = wr[:, None] ** 2 - w[None, :] ** 2 + 2j * zeta[:, None] * wr[:, None] * w[None, :]
        i = [self.index(p) for p in rows]
        j = [self.index(p) for p in cols]
        phi_i, phi_j = self.shapes[i], self.shapes[j]
        H = np.einsum("ar,br,rf->abf", phi_i, phi_j, 1.0 / den)
        return H + self.residual[np.ix_(i, j)][:, :, None]

    def as_host(self) -> Host:
        """The 1-DOF host of the first retained mode at the reference point."""
        w1 = TWO_PI * float(self.frequencies_hz[0])
        m = 1.0 / float(self.shapes[self.index(self.reference), 0]) ** 2
        return Host(m, w1 * w1 * m, 2.0 * float(self.damping_ratios[0]) * w1 * m)


def modal_host(
    mck: MCK,
    points: Sequence[str | int],
    *,
    n_modes: int | None = None,
    band_hz: tuple[float, float] | None = None,
    reference: str | int | None = None,
    reference_mass: float | None = None,
    residual: bool = True,
) -> ModalHost:
    """Build the modal host of a damped structural model at the given points.

    Parameters
    ----------
    mck
        Structural model with proportional (e.g. Rayleigh) damping; the modal damping
        ratios are ``phi^T C phi / (2 w)``.
    points
        Dofs (labels or indices) where absorbers attach, loads act and responses are read.
    n_modes, band_hz
        Retain the lowest ``n_modes`` modes, or those with frequencies in ``band_hz`` (Hz,
        and at least one). Default: 1.
    reference, reference_mass
        Point (default ``mck.attachment_dof``) and mass (kg, default the modal mass of the
        first retained mode there) that mass ratios refer to.
    residual
        Add the static flexibility of the truncated modes (needs a non-singular ``K``).
    """
    from absorber_opt.structures.modal import modes

    labels = tuple(mck.dofs[mck.index(p)] for p in points)
    ref = mck.dofs[mck.index(reference if reference is not None else mck.attachment_dof)]
    if ref not in labels:
        labels = (ref, *labels)
    idx = [mck.index(p) for p in labels]
    count = n_modes if band_hz is None else None
    freqs, V = modes(mck, count=count if count is not None else (mck.n if band_hz else 1))
    if band_hz is not None:
        keep = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
        if not keep.any():
            raise ValueError(f"no mode in the band {band_hz[0]:g}-{band_hz[1]:g} Hz")
        freqs, V = freqs[keep], V[:, keep]
    w = TWO_PI * freqs
    zeta = np.einsum("ir,ij,jr->r", V, np.asarray(mck.C, float), V) / (2.0 * w)
    shapes = V[idx]
    R = np.zeros((len(idx), len(idx)))
    if residual:
        E = np.zeros((mck.n, len(idx)))
        E[idx, np.arange(len(idx))] = 1.0
        G = np.linalg.solve(np.asarray(mck.K, float), E)[idx]
        R = 0.5 * (G + G.T) - (shapes / w**2) @ shapes.T
    p = labels.index(ref)
    m_ref = reference_mass if reference_mass is not None else 1.0 / float(shapes[p, 0]) ** 2
    return ModalHost(freqs, zeta, shapes, labels, R, ref, float(m_ref))


def _impedance_parts(w, w2, ma, ca, ka):
    """Apparent dynamic stiffness ``z = -w^2 m T`` of one absorber as (re, im), N/m."""
    dr = ka - ma * w2
    di = ca * w
    den = dr * dr + di * di
    tr, ti = (ka * dr + di * di) / den, (di * dr - ka * di) / den
    return -w2 * ma * tr, -w2 * ma * ti, tr, ti


def coupled_parts(H: dict, w, at: Sequence[int], ma, ca, ka, solve=None):
    """Outputs and absorber strokes of the coupled system, as real and imaginary parts.

    Parameters
    ----------
    H
        Numeric host receptances at this frequency (complex numpy): ``"PL"`` (n_P,),
        ``"PP"`` (n_P, n_P), ``"OL"`` (n_O,), ``"OP"`` (n_O, n_P) for one load vector.
    w
        Angular frequency, rad/s (a number).
    at
        Attachment-point index (0..n_P-1) of each absorber.
    ma, ca, ka
        Absorber masses (kg), dampings (N s/m), stiffnesses (N/m): numbers or CasADi symbols.
    solve
        ``solve(A, b)`` for the real 2 n_P system (``numpy.linalg.solve`` or
        ``casadi.solve``); not needed for one attachment point.

    Returns
    -------
    (out_re, out_im, stroke_re, stroke_im) : lists over outputs and over absorbers.
    """
    n_p = H["PP"].shape[0]
    w2 = w * w
    zr, zi = [0.0] * n_p, [0.0] * n_p
    trans = []
    for j, p in enumerate(at):
        a, b, tr, ti = _impedance_parts(w, w2, ma[j], ca[j], ka[j])
        zr[p], zi[p] = zr[p] + a, zi[p] + b
        trans.append((tr, ti))
    if n_p == 1:  # a complex division: x_P = h_PL / (1 + h_PP z)
        hr, hi = H["PP"][0, 0].real, H["PP"][0, 0].imag
        gr, gi = 1.0 + hr * zr[0] - hi * zi[0], hr * zi[0] + hi * zr[0]
        br, bi = H["PL"][0].real, H["PL"][0].imag
        den = gr * gr + gi * gi
        xr, xi = [(br * gr + bi * gi) / den], [(bi * gr - br * gi) / den]
    else:
        xr, xi = _solve_parts(H, zr, zi, solve)
    # Z x_P, then x_O = H_OL - H_OP (Z x_P)
    yr = [zr[p] * xr[p] - zi[p] * xi[p] for p in range(n_p)]
    yi = [zr[p] * xi[p] + zi[p] * xr[p] for p in range(n_p)]
    out_r, out_i = [], []
    for o in range(H["OL"].shape[0]):
        re, im = H["OL"][o].real, H["OL"][o].imag
        for p in range(n_p):
            hr, hi = H["OP"][o, p].real, H["OP"][o, p].imag
            re = re - (hr * yr[p] - hi * yi[p])
            im = im - (hr * yi[p] + hi * yr[p])
        out_r.append(re)
        out_i.append(im)
    st_r = [xr[p] * (tr - 1.0) - xi[p] * ti for (tr, ti), p in zip(trans, at, strict=True)]
    st_i = [xr[p] * ti + xi[p] * (tr - 1.0) for (tr, ti), p in zip(trans, at, strict=True)]
    return out_r, out_i, st_r, st_i


def _solve_parts(H, zr, zi, solve):
    """x_P of ``(I + H_PP Z) x_P = H_PL`` through its real 2 n_P form."""
    import casadi as cs

    n = len(zr)
    symbolic = any(isinstance(v, cs.SX | cs.MX) for v in (*zr, *zi))
    A = cs.SX.zeros(2 * n, 2 * n) if symbolic else np.zeros((2 * n, 2 * n))
    for a in range(n):
        for b in range(n):
            hr, hi = H["PP"][a, b].real, H["PP"][a, b].imag
            gr = (1.0 if a == b else 0.0) + hr * zr[b] - hi * zi[b]
            gi = hr * zi[b] + hi * zr[b]
            A[a, b], A[a, n + b], A[n + a, b], A[n + a, n + b] = gr, -gi, gi, gr
    rhs = np.concatenate([H["PL"].real, H["PL"].imag])
    x = (solve or (cs.solve if symbolic else np.linalg.solve))(A, rhs)
    return [x[p] for p in range(n)], [x[n + p] for p in range(n)]


def coupled_response(
    host: ModalHost,
    frequency_hz,
    absorbers: Sequence[Absorber],
    at: Sequence[str],
    load: dict[str, complex],
    outputs: Sequence[str],
) -> tuple[np.ndarray, np.ndarray]:
    """Complex outputs (n_out, n_freq) and strokes (n_abs, n_freq), m, numpy.

    ``load`` maps points to complex force amplitudes (N); ``at`` names each absorber's
    attachment point.
    """
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    P = list(dict.fromkeys(at))
    L = list(load)
    fvec = np.array([load[p] for p in L], complex)
    H_PL = np.einsum("plf,l->pf", host.receptance(f, P, L), fvec)
    H_OL = np.einsum("olf,l->of", host.receptance(f, outputs, L), fvec)
    H_PP, H_OP = host.receptance(f, P, P), host.receptance(f, outputs, P)
    ma = [a.mass for a in absorbers]
    ca = [a.damping for a in absorbers]
    ka = [a.stiffness for a in absorbers]
    idx = [P.index(p) for p in at]
    out = np.empty((len(outputs), len(f)), complex)
    stroke = np.empty((len(absorbers), len(f)), complex)
    for k, fk in enumerate(f):
        H = {"PL": H_PL[:, k], "PP": H_PP[:, :, k], "OL": H_OL[:, k], "OP": H_OP[:, :, k]}
        o_r, o_i, s_r, s_i = coupled_parts(H, TWO_PI * fk, idx, ma, ca, ka)
        out[:, k] = np.array(o_r) + 1j * np.array(o_i)
        stroke[:, k] = np.array(s_r) + 1j * np.array(s_i) if absorbers else 0.0
    return out, stroke
