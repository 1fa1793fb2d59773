"""Where absorber_opt keeps what it compiles: one folder, named by the user or not at all.

``ABSORBER_OPT_CACHE`` names the folder; ``off`` (or ``0``, ``no``, ``false``) turns
caching off; unset, it is ``$XDG_CACHE_HOME/absorber_opt`` (``~/.cache/absorber_opt``).
What is cached: numba's compiled FRF kernels ([`absorber_opt.analysis.frf_kernel`][]),
which numba itself writes and checks (its index holds the source file's time stamp and
size, and the CPU it was compiled for). numba writes beside the package when it can; a
named folder, or a read-only package folder, sends it to ``<cache>/numba``.

CasADi's solvers are not cached, by measurement: deserialising a built ``nlpsol``
(``Function.deserialize``) took 1.4 to 1.7 times as long as building it again from its
SX graph (2 absorbers: 0.22 s against 0.13 s; 8 absorbers: 0.85 s against 0.60 s; the
default study's 14 ms build against 22 ms), and its file was 7 to 42 MB.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "ABSORBER_OPT_CACHE"
_OFF = {"off", "0", "no", "false", "none"}


def cache_dir() -> Path | None:
    """The cache folder (not created here), or None if caching is off.

    Returns
    -------
    pathlib.Path or None
        ``ABSORBER_OPT_CACHE`` (``~`` expanded) if set, else
        ``$XDG_CACHE_HOME/absorber_opt`` (``~/.cache/absorber_opt``); None if the variable
        is empty or ``off``, ``0``, ``no``, ``false`` or ``none``.
    """
    named = os.environ.get(ENV)
    if named is not None:
        if named.strip().lower() in _OFF or not named.strip():
            return None
        return Path(named).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "absorber_opt"


def enabled() -> bool:
    """False if the user turned caching off (``ABSORBER_OPT_CACHE=off``).

    Returns
    -------
    bool
        True if [`cache_dir`][] names a folder.
    """
    return cache_dir() is not None


def numba_cache_dir(package_dir: str | os.PathLike) -> Path | None:
    """The folder for numba's cache (``NUMBA_CACHE_DIR``), or None to leave numba its own
    choice (beside the package): ``<cache>/numba`` if the user named the cache folder or
    the package folder is not writable, and the user did not set ``NUMBA_CACHE_DIR``.

    Parameters
    ----------
    package_dir : str or os.PathLike
        The folder of the compiled module, where numba writes by default.

    Returns
    -------
    pathlib.Path or None
        ``<cache>/numba``, or None (caching off, ``NUMBA_CACHE_DIR`` set, or numba's own
        folder beside the package usable).
    """
    root = cache_dir()
    if root is None or os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if os.environ.get(ENV) or not os.access(package_dir, os.W_OK):
        return root / "numba"
    return None
