"""The FRF kernel: ``Q[q, f] = sum_r W[q, r] / (lam_r - w_f^2 + i w_f c_r)``.

What every modal FRF of the toolkit
([`absorber_opt.analysis.lti.modal_sum`][absorber_opt.analysis.frf_engine.modal_sum]) spends
its time on. Real and imaginary parts are kept apart: with ``d = lam - w^2`` and ``den = d^2
+ c^2 w^2``, ``Re Q = W @ (d / den)`` and ``Im Q = -w (W c) @ (1 / den)``: per (mode,
frequency) pair one real division and a few multiply-adds, no complex arithmetic. The
division is the one cost no formulation avoids; ``absorber-opt bench`` measures it alone on
the machine (the *bound*) beside these kernels.

Three implementations, one arithmetic (IEEE, no reassociation: each factor is what numpy
computes; the sums over modes run in mode order, or BLAS's):

- [`fused_sum`][] (numba, the ``fast`` extra): for a few rows of W, one compiled loop
  over frequency blocks of [`FUSED_BLOCK`][] (kept in L1), modes, then frequencies
  innermost: the factors of one mode for a block of frequencies are computed in SIMD
  registers (frequencies are independent, so the loop vectorises without reordering any
  sum) and added into each row's accumulators. One row: no stores of factors at all.
  ``error_model="numpy"``: a division by zero gives inf as numpy does, instead of a
  Python-exception branch per division that blocks vectorisation.
- [`blocked_sum`][] (numba factors, BLAS sums): for many rows, where the sums' flops
  outweigh the division: the factors of a frequency block in one fused loop, then two
  ``matmul`` per block.
- [`numpy_sum`][]: the same arithmetic as six whole-array numpy passes per block,
  accumulated by BLAS ``dgemm``; nothing to install, a few times slower (each pass costs
  about as much memory traffic as the division).

numba rather than a C or CasADi kernel: no compiler or build step at install time, wheels
wherever numpy has them, and the loops stay readable Python.
"""

from __future__ import annotations

import numpy as np

FUSED_MAX_ROWS = 8
"""Rows of W up to which [`fused_sum`][] is used; above, [`blocked_sum`][] (BLAS)."""

FUSED_BLOCK = 512
"""Frequencies per block of [`fused_sum`][]: accumulators and factors, 4 kB each, in L1."""

BLOCK_ELEMENTS = 2**15
"""(mode, frequency) pairs per block of [`blocked_sum`][] and [`numpy_sum`][]: three
buffers of 256 kB (L2)."""

_compiled: dict[str, object] = {}


def numba_loops():
    """``(fused, factors)``: the compiled loops (numba, cached on disk), or None without numba.

    Compiled once per process on the first call (the disk cache follows
    [`absorber_opt.cache`][]).

    Returns
    -------
    tuple of two numba functions, or None
        ``fused(W, Wc, lam, c2, w2, re, im, block)``, the loop of [`fused_sum`][], and
        ``factors(lam, c2, w2, gre, ginv)``, the per-block factors of [`blocked_sum`][];
        None if numba is not installed.
    """
    if "numba" not in _compiled:
        try:
            import numba
        except ImportError:
            _compiled["numba"] = None
        else:
            _compiled["numba"] = _compile(numba)
    return _compiled["numba"]


def _compile(numba):
    jit = numba.njit(cache=_use_cache(numba), nogil=True, error_model="numpy", boundscheck=False)

    @jit
    def fused(W, Wc, lam, c2, w2, re, im, block):  # pragma: no cover - compiled
        q, r = W.shape
        nf = w2.shape[0]
        g = np.empty(block)
        h = np.empty(block)
        for k0 in range(0, nf, block):
            nb = min(block, nf - k0)
            x = w2[k0 : k0 + nb]
            if q == 1:  # accumulate in place: no factor is stored
                rr, ri = re[0, k0 : k0 + nb], im[0, k0 : k0 + nb]
                for j in range(r):
                    lj, cj, a, b = lam[j], c2[j], W[0, j], Wc[0, j]
                    for k in range(nb):
                        d = lj - x[k]
                        inv = 1.0 / (d * d + cj * x[k])
                        rr[k] += a * d * inv
                        ri[k] += b * inv
                continue
            for j in range(r):
                lj, cj = lam[j], c2[j]
                for k in range(nb):
                    d = lj - x[k]
                    inv = 1.0 / (d * d + cj * x[k])
                    g[k] = d * inv
                    h[k] = inv
                for i in range(q):
                    a, b = W[i, j], Wc[i, j]
                    rr, ri = re[i, k0 : k0 + nb], im[i, k0 : k0 + nb]
                    for k in range(nb):
                        rr[k] += a * g[k]
                        ri[k] += b * h[k]

    @jit
    def factors(lam, c2, w2, gre, ginv):  # pragma: no cover - compiled
        for k in range(gre.shape[0]):
            x = w2[k]
            for j in range(gre.shape[1]):
                d = lam[j] - x
                inv = 1.0 / (d * d + c2[j] * x)
                gre[k, j] = d * inv
                ginv[k, j] = inv

    return fused, factors


def _use_cache(numba) -> bool:
    """Whether numba caches the loops on disk ([`absorber_opt.cache`][]: off with
    ``ABSORBER_OPT_CACHE=off``), and where: beside this file, else ``<cache>/numba``."""
    import os

    from absorber_opt import cache

    if not cache.enabled():
        return False
    folder = cache.numba_cache_dir(os.path.dirname(__file__))
    if folder is not None:
        numba.config.CACHE_DIR = str(folder)  # read when a cached function is compiled
    return True


NUMBA_MIN_PAIRS = 2**22
"""Work (rows x modes x frequencies) from which [`default_kernel`][] loads numba if it
is not loaded yet: importing it and reading its cached loops takes ~0.3 s, what the numpy
kernel spends on ~4e6 pairs; below, e.g. ``absorber-opt frf`` at one frequency, numpy."""


def default_kernel(pairs: int) -> str:
    """The kernel name for an amount of work: ``"numba"`` or ``"numpy"``.

    ``"numba"`` if its loops are loaded already or the work (``pairs``) pays for
    loading them (at least `NUMBA_MIN_PAIRS`), and numba is installed; else ``"numpy"``.

    Parameters
    ----------
    pairs : int
        The work: rows of W times modes times frequencies.

    Returns
    -------
    str
        ``"numba"`` or ``"numpy"``.
    """
    if "numba" not in _compiled and pairs < NUMBA_MIN_PAIRS:
        return "numpy"
    return "numba" if numba_loops() is not None else "numpy"


def fused_sum(W: np.ndarray, lam: np.ndarray, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The kernel by the fused numba loop (see the module docstring); for a few rows of W.

    Parameters
    ----------
    W : ndarray
        (q, r) real weights, float64 (products of modal participations), any units.
    lam : ndarray
        (r,) squared natural frequencies ``omega_r^2``, rad^2/s^2.
    c : ndarray
        (r,) modal damping ``2 zeta_r omega_r``, rad/s.
    w : ndarray
        (n_freq,) circular frequencies, rad/s.

    Returns
    -------
    ndarray
        (q, n_freq) complex ``Q``, in the units of W per (rad/s)^2.

    Raises
    ------
    ImportError
        numba is not installed.
    """
    fused, _ = _loops()
    q, nf = W.shape[0], len(w)
    re, im = np.zeros((q, nf)), np.zeros((q, nf))
    fused(W, W * c[None, :], lam, c * c, w * w, re, im, FUSED_BLOCK)
    return re - 1j * (im * w[None, :])


def frequency_blocks(n_modes: int, n_frequencies: int) -> list[slice]:
    """The frequency blocks of [`blocked_sum`][] (shared with the benchmark's bound).

    Each block holds about `BLOCK_ELEMENTS` (mode, frequency) pairs, at least one frequency.

    Parameters
    ----------
    n_modes : int
        Modes summed (columns of W).
    n_frequencies : int
        Frequencies evaluated.

    Returns
    -------
    list of slice
        Consecutive slices covering ``range(n_frequencies)``.
    """
    step = max(1, min(n_frequencies, BLOCK_ELEMENTS // max(n_modes, 1)))
    return [slice(s, min(s + step, n_frequencies)) for s in range(0, n_frequencies, step)]


def blocked_sum(W: np.ndarray, lam: np.ndarray, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The kernel by numba factors per frequency block and BLAS sums (many rows of W).

    Parameters
    ----------
    W : ndarray
        (q, r) real weights, float64 (products of modal participations), any units.
    lam : ndarray
        (r,) squared natural frequencies ``omega_r^2``, rad^2/s^2.
    c : ndarray
        (r,) modal damping ``2 zeta_r omega_r``, rad/s.
    w : ndarray
        (n_freq,) circular frequencies, rad/s.

    Returns
    -------
    ndarray
        (q, n_freq) complex ``Q``, in the units of W per (rad/s)^2.

    Raises
    ------
    ImportError
        numba is not installed.
    """
    _, factors = _loops()
    r, nf = len(lam), len(w)
    WT, WcT = W.T.copy(), (W * c[None, :]).T.copy()
    re = np.empty((nf, W.shape[0]))  # frequency-major: a block's rows are contiguous
    im = np.empty_like(re)
    c2, w2 = c * c, w * w
    work: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for blk in frequency_blocks(r, nf):
        nb = blk.stop - blk.start
        if nb not in work:
            work[nb] = (np.empty((nb, r)), np.empty((nb, r)))
        gre, ginv = work[nb]
        factors(lam, c2, w2[blk], gre, ginv)
        np.matmul(gre, WT, out=re[blk])
        np.matmul(ginv, WcT, out=im[blk])
    return (re - 1j * (im * w[:, None])).T


def mode_blocks(n_modes: int, n_frequencies: int) -> list[slice]:
    """The mode blocks of [`numpy_sum`][].

    Each block holds about `BLOCK_ELEMENTS` (mode, frequency) pairs, at least one mode.

    Parameters
    ----------
    n_modes : int
        Modes summed (columns of W).
    n_frequencies : int
        Frequencies evaluated.

    Returns
    -------
    list of slice
        Consecutive slices covering ``range(n_modes)``.
    """
    step = max(1, min(n_modes, BLOCK_ELEMENTS // max(n_frequencies, 1)))
    return [slice(s, min(s + step, n_modes)) for s in range(0, n_modes, step)]


def numpy_sum(W: np.ndarray, lam: np.ndarray, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The kernel in numpy passes over mode blocks, summed by BLAS ``dgemm``.

    Parameters
    ----------
    W : ndarray
        (q, r) real weights, float64 (products of modal participations), any units.
    lam : ndarray
        (r,) squared natural frequencies ``omega_r^2``, rad^2/s^2.
    c : ndarray
        (r,) modal damping ``2 zeta_r omega_r``, rad/s.
    w : ndarray
        (n_freq,) circular frequencies, rad/s.

    Returns
    -------
    ndarray
        (q, n_freq) complex ``Q``, in the units of W per (rad/s)^2.
    """
    from scipy.linalg.blas import dgemm

    Wc = W * c[None, :]
    q, nf = W.shape[0], len(w)
    re = np.zeros((q, nf), order="F")
    im = np.zeros((q, nf), order="F")
    w2 = (w * w)[None, :]
    work: dict[int, tuple[np.ndarray, ...]] = {}
    for blk in mode_blocks(len(lam), nf):
        nb = blk.stop - blk.start
        if nb not in work:
            work[nb] = tuple(np.empty((nb, nf)) for _ in range(3))
        d, den, e2 = work[nb]
        np.subtract(lam[blk, None], w2, out=d)
        np.multiply((c[blk] * c[blk])[:, None], w2, out=e2)
        np.multiply(d, d, out=den)
        den += e2
        np.divide(1.0, den, out=den)
        np.multiply(d, den, out=d)
        # d.T is Fortran-ordered: dgemm reads it without a copy, and adds into re in place
        re = dgemm(1.0, W[:, blk], d.T, 1.0, re, trans_b=1, overwrite_c=1)
        im = dgemm(1.0, Wc[:, blk], den.T, 1.0, im, trans_b=1, overwrite_c=1)
    return re - 1j * (im * w[None, :])


def _loops():
    loops = numba_loops()
    if loops is None:
        raise ImportError("the numba kernels need numba, a dependency: python3 -m pip install -e .")
    return loops
