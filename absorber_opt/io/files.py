"""Reading and validating TOML input, locating shipped files, writing output atomically.

This is the one place user input is checked. Everything inside the package trusts the
dataclasses built here. Every error is an [`InputError`][] whose
one-line message names the file and the dotted key, e.g.
``models/test_beam.toml: beam.length: must be > 0, got -1``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import stat
import tempfile
import tomllib
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from absorber_opt.errors import InputError

_MISSING = object()
_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # absorber_opt/


# --------------------------------------------------------------------------- locating files
def data_dir(kind: str) -> Path:
    """Folder of the shipped ``models`` or ``studies`` files.

    In a wheel they are package data (``absorber_opt/models``); in a source checkout or
    an editable install they are the repository's top-level folders (one copy only).

    Parameters
    ----------
    kind : str
        ``"models"`` or ``"studies"``.

    Returns
    -------
    Path
        The folder holding the shipped ``kind`` files.

    Raises
    ------
    InputError
        If neither the package nor its parent holds the folder.
    """
    for candidate in (_PACKAGE_DIR / kind, _PACKAGE_DIR.parent / kind):
        if candidate.is_dir():
            return candidate
    raise InputError(f"shipped folder {kind!r} not found beside the package")


def resolve(name: str | os.PathLike, kind: str, base: Path | None = None) -> Path:
    """Find a model or study file.

    ``name`` is tried relative to ``base`` (the folder of the file that refers to it), then
    as given (relative to the current folder). A bare name without a folder (``"test_beam"``
    or ``"test_beam.toml"``) is also looked up among the shipped ``kind`` files, with
    ``.toml`` appended if missing. A path with a folder in it is never replaced by a shipped
    file of the same name: if it does not exist, that is an error
    (``"mymodels/test_beam.toml"``, ``"/no/such/test_beam.toml"``; ``"models/test_beam.toml"``
    works in the repository folder, where that path exists).

    Parameters
    ----------
    name : str or os.PathLike
        A path, or the bare name of a shipped file (with or without ``.toml``).
    kind : str
        The shipped folder searched for a bare name: ``"models"`` or ``"studies"``; another
        kind (``"spectra"``) has none, and only the folders are searched.
    base : Path, optional
        Folder a relative ``name`` is tried in first (that of the file naming it).

    Returns
    -------
    Path
        The absolute, resolved path of an existing regular file.

    Raises
    ------
    InputError
        If ``name`` is empty, not found, or not a regular file; for a bare name the message
        lists the shipped files.
    """
    if os.fspath(name) == "":
        raise InputError(f"{kind[:-1]} file: empty name")
    p = Path(name)
    candidates = [p]
    if base is not None and not p.is_absolute():  # the referring file's folder first
        candidates.insert(0, base / p)
    bare = not p.is_absolute() and len(p.parts) == 1
    shipped = None
    if bare:
        try:
            shipped = data_dir(kind)
        except InputError:  # a kind nothing is shipped of (spectra): the folders only
            if kind in ("models", "studies"):
                raise
    if shipped is not None:
        candidates += [shipped / p.name, shipped / (p.name + ".toml")]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    if shipped is None:
        return _not_found(p, candidates)
    known = ", ".join(sorted(f.stem for f in shipped.glob("*.toml")))
    one = {"studies": "study", "models": "model"}.get(kind, kind)
    raise InputError(f"{name}: file not found (nor a shipped {one}: {known})")


def _not_found(p: Path, candidates: list[Path]) -> Path:
    for c in candidates:
        if c.exists() and not c.is_file():
            raise InputError(f"{p}: not a regular file")
    raise InputError(f"{p}: file not found")


# --------------------------------------------------------------------------- TOML tables
class Table:
    """A TOML table that validates what is read from it and remembers what was read.

    Call [`done`][] after reading to refuse keys nobody asked for (typos).

    Parameters
    ----------
    data : dict
        The table's parsed TOML content.
    file : str or Path
        The file it was read from, named in every message.
    prefix : str, optional
        Dotted path of this table within the file (``"absorbers[0]."``), put before its keys
        in messages.
    """

    def __init__(self, data: dict[str, Any], file: str | Path, prefix: str = ""):
        self.data = data
        self.file = str(file)
        self.prefix = prefix
        self._used: set[str] = set()

    # -- helpers
    @property
    def base(self) -> Path:
        """Folder of the file, for resolving relative paths in it."""
        return Path(self.file).resolve().parent

    def key(self, k: str) -> str:
        """The full dotted name of key ``k``, as messages give it.

        Parameters
        ----------
        k : str
            The key, within this table.

        Returns
        -------
        str
            ``prefix + k``, e.g. ``"absorbers[0].tuning_hz"``.
        """
        return f"{self.prefix}{k}"

    def fail(self, k: str, msg: str) -> InputError:
        """An [`InputError`][] for key ``k`` (raise it).

        Parameters
        ----------
        k : str
            The key, within this table.
        msg : str
            What is wrong with it.

        Returns
        -------
        InputError
            With the one-line message ``"<file>: <full key>: <msg>"``.
        """
        return InputError(f"{self.file}: {self.key(k)}: {msg}")

    def has(self, k: str) -> bool:
        """Whether the table holds key ``k`` (it is not marked as read).

        Parameters
        ----------
        k : str
            The key, within this table.

        Returns
        -------
        bool
            True if ``k`` is present.
        """
        return k in self.data

    def keys(self) -> list[str]:
        """The table's keys, in file order (none is marked as read).

        Returns
        -------
        list of str
            The keys, without the prefix.
        """
        return list(self.data)

    def _get(self, k: str, default: Any) -> Any:
        self._used.add(k)
        if k in self.data:
            return self.data[k]
        if default is _MISSING:
            raise self.fail(k, "missing required key" + self._near(k))
        return default

    def _near(self, k: str) -> str:
        """A hint naming an unread key that looks like a misspelling of ``k``."""
        import difflib

        others = [str(x) for x in self.data if x not in self._used and x != k]
        close = difflib.get_close_matches(k, others, n=1, cutoff=0.6)
        return f" (unknown key {self.key(close[0])!r} given: misspelt?)" if close else ""

    def done(self) -> None:
        """Refuse keys that were never read."""
        unknown = [k for k in self.data if k not in self._used]
        if unknown:
            raise self.fail(unknown[0], "unknown key")

    # -- scalars
    def _check_number(
        self,
        k: str,
        v: Any,
        positive: bool,
        nonnegative: bool,
        min: float | None,
        max: float | None,
        what: str = "",
    ) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(k, f"{what}must be a number, got {type(v).__name__} {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(k, f"{what}must be finite, got {v}")
        if positive and v <= 0:
            raise self.fail(k, f"{what}must be > 0, got {v:g}")
        if nonnegative and v < 0:
            raise self.fail(k, f"{what}must be >= 0, got {v:g}")
        if min is not None and v < min:
            raise self.fail(k, f"{what}must be >= {min:g}, got {v:g}")
        if max is not None and v > max:
            raise self.fail(k, f"{what}must be <= {max:g}, got {v:g}")
        return v

    def number(
        self,
        k: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        min: float | None = None,
        max: float | None = None,
    ) -> float:
        """A finite float (ints accepted), optionally bounded.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        positive, nonnegative : bool, optional
            Require > 0, or >= 0.
        min, max : float, optional
            Inclusive bounds, in the unit the key is given in.

        Returns
        -------
        float
            The value, or ``default`` if the key is absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        return self._check_number(k, v, positive, nonnegative, min, max)

    def integer(
        self, k: str, default: Any = _MISSING, *, min: int | None = None, max: int | None = None
    ) -> int:
        """An integer (a bool or a float such as ``2.0`` is refused), optionally bounded.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        min, max : int, optional
            Inclusive bounds.

        Returns
        -------
        int
            The value, or ``default`` if the key is absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(k, f"must be an integer, got {v!r}")
        if min is not None and v < min:
            raise self.fail(k, f"must be >= {min}, got {v}")
        if max is not None and v > max:
            raise self.fail(k, f"must be <= {max}, got {v}")
        return v

    def string(self, k: str, default: Any = _MISSING, *, choices: list[str] | None = None) -> str:
        """A string, optionally one of ``choices``.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        choices : list of str, optional
            The admissible values.

        Returns
        -------
        str
            The value, or ``default`` if the key is absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, str):
            raise self.fail(k, f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.fail(k, f"must be one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def boolean(self, k: str, default: Any = _MISSING) -> bool:
        """A TOML ``true`` or ``false``.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : bool, optional
            The value if the key is absent; without it the key is required.

        Returns
        -------
        bool
            The value.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if not isinstance(v, bool):
            raise self.fail(k, f"must be true or false, got {v!r}")
        return v

    def numbers(
        self,
        k: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        min: float | None = None,
        max: float | None = None,
        length: int | None = None,
        min_length: int = 1,
    ) -> list[float]:
        """A list of finite floats.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        positive, nonnegative : bool, optional
            Require > 0, or >= 0.
        min, max : float, optional
            Inclusive bounds, in the unit the key is given in.
            Each entry is checked.
        length : int, optional
            The exact number of entries required.
        min_length : int, optional
            The fewest entries accepted.

        Returns
        -------
        list of float
            The values, or ``default`` if the key is absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, list):
            raise self.fail(k, f"must be a list of numbers, got {v!r}")
        if length is not None and len(v) != length:
            raise self.fail(k, f"must have {length} entries, got {len(v)}")
        if len(v) < min_length:
            raise self.fail(k, f"must have at least {min_length} entries, got {len(v)}")
        return [
            self._check_number(k, x, positive, nonnegative, min, max, f"entry {i} ")
            for i, x in enumerate(v)
        ]

    def number_or_range(
        self,
        k: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        min: float | None = None,
        max: float | None = None,
    ) -> float | tuple[float, float]:
        """A fixed number or a ``[low, high]`` range with ``low <= high``.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        positive, nonnegative : bool, optional
            Require > 0, or >= 0.
        min, max : float, optional
            Inclusive bounds, in the unit the key is given in.
            Both ends of a range are checked.

        Returns
        -------
        float or tuple of float
            The number, or ``(low, high)``, or ``default`` if the key is absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if isinstance(v, list):
            lo, hi = self.numbers(
                k, positive=positive, nonnegative=nonnegative, min=min, max=max, length=2
            )
            if lo > hi:
                raise self.fail(k, f"range is inverted: [{lo:g}, {hi:g}]")
            return (lo, hi)
        return self._check_number(k, v, positive, nonnegative, min, max)

    # -- structure
    def table(self, k: str, default: Any = _MISSING) -> Table:
        """A sub-table (``[k]``), itself validating.

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.

        Returns
        -------
        Table
            The sub-table, its keys named ``"<this key>.<key>"``; or ``default`` if absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, dict):
            raise self.fail(k, f"must be a table, got {type(v).__name__}")
        return Table(v, self.file, f"{self.key(k)}.")

    def tables(self, k: str, default: Any = _MISSING, *, min_length: int = 1) -> list[Table]:
        """An array of tables (``[[k]]``).

        Parameters
        ----------
        k : str
            The key, within this table.
        default : optional
            Returned as it is when the key is absent; without it the key is required.
        min_length : int, optional
            The fewest tables accepted.

        Returns
        -------
        list of Table
            One validating table per entry, its keys named ``"<key>[i].<key>"``; or
            ``default`` if absent.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.fail(k, "must be an array of tables ([[...]])")
        if len(v) < min_length:
            raise self.fail(k, f"must have at least {min_length} entries, got {len(v)}")
        return [Table(x, self.file, f"{self.key(k)}[{i}].") for i, x in enumerate(v)]

    def path(self, k: str, kind: str, default: Any = _MISSING) -> Path:
        """A file path, resolved relative to this file, then among the shipped ``kind`` files.

        Parameters
        ----------
        k : str
            The key, within this table.
        kind : str
            The shipped folder searched for a bare name: ``"models"`` or ``"studies"``.
        default : optional
            Returned as it is when the key is absent; without it the key is required.

        Returns
        -------
        Path
            The resolved path of an existing file (see [`resolve`][]), or ``default``.

        Raises
        ------
        InputError
            ``"<file>: <key>: ..."``, naming what is wrong.
        """
        v = self.string(k, default)
        if v is default and default is not _MISSING:
            return v
        try:
            return resolve(v, kind, self.base)
        except InputError:
            raise self.fail(k, f"file {v!r} not found") from None


#: parsed TOML by the file's bytes, while :func:`parse_memo` is on
_PARSED: dict | None = None


@contextlib.contextmanager
def parse_memo(memo: dict):
    """Within this block, a TOML file whose bytes were parsed already is not parsed again.

    A design sweep reads its study file once per task; parsing is most of a read. The
    file is still read every time and the memo is keyed by its bytes, so an edited file
    is parsed anew; each read gets its own copy of the data (overrides change it).

    Parameters
    ----------
    memo : dict
        The store of parsed files, by their bytes; it may be reused by a later block.
    """
    global _PARSED
    outer, _PARSED = _PARSED, memo
    try:
        yield
    finally:
        _PARSED = outer


def _parsed(raw: bytes) -> dict:
    """``raw`` parsed as TOML (as ``tomllib.load`` does), through the memo if it is on."""
    if _PARSED is None:
        return tomllib.loads(raw.decode())
    if raw not in _PARSED:
        _PARSED[raw] = tomllib.loads(raw.decode())
    return _copy(_PARSED[raw])


def _copy(obj: Any) -> Any:
    """A copy of parsed TOML: its tables and arrays new, its values (immutable) shared."""
    if isinstance(obj, dict):
        return {k: _copy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_copy(v) for v in obj]
    return obj


def load_toml(path: str | os.PathLike, overrides: dict[str, Any] | None = None) -> Table:
    """Parse a TOML file into a validating [`Table`][].

    ``overrides`` maps dotted keys (``"excitation.rpm"``, ``"absorbers.0.tuning_hz"``: a
    number indexes an array of tables) to values that replace the file's before anything
    is validated, so a sweep varies a study exactly as an edited file would.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file.
    overrides : dict of str to Any, optional
        Dotted keys and the values that replace the file's.

    Returns
    -------
    Table
        The file's root table.

    Raises
    ------
    InputError
        If the file is missing, unreadable or not valid TOML, or an override's key does not
        lead through tables and array indices.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    try:
        data = _parsed(p.read_bytes())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read: {exc}") from None
    for key, value in (overrides or {}).items():
        _override(data, key, value, p)
    return Table(data, p)


def _override(data: dict, key: str, value: Any, path: Path) -> None:
    """Set ``data[a][b]... = value`` for the dotted ``key`` (array items by index)."""
    *parents, last = key.split(".")
    node: Any = data
    for part in parents:
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            raise InputError(f"{path}: override {key}: {part!r} is not a table or an index")
    if isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise InputError(f"{path}: override {key}: {last!r} is not a key of a table")


# --------------------------------------------------------------------------- output
# Output goes only to regular files, new paths and folders absorber_opt wrote itself. Every
# file appears complete or not at all (temporary file, then rename); a folder is replaced as
# one unit (a new folder built beside it, then exchanged with the old one in one rename);
# one writer at a time per target (a lock file beside it). Modes follow the umask.

#: Written into every output folder last: what absorber_opt wrote in it, entry by entry with
#: its type, so that a later run knows the folder as its own and refuses to replace one a
#: user has added files to (or put a folder, a link, ... in place of an output).
OUTPUT_MARKER = ".absorber_opt_output"
#: ``entries`` of a marker: ``{name: "file" | {name: ...}}``, a dict for a folder holding
#: exactly the entries it maps. Markers of earlier versions list top-level names only.
_FILE = "file"
_UNTYPED = object()  # an entry an earlier marker lists without its type

_HELD_LOCKS: dict[Path, int] = {}  # output folders this process holds the lock of


def _umask() -> int:
    """The process umask, read without changing it where /proc allows."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fail_path(what: str, path: str | os.PathLike, msg: str) -> InputError:
    return InputError(f"{what}: {os.fspath(path) or repr('')}: {msg}")


#: the PNG ``Software`` text of the figures absorber_opt writes (how it knows its own)
PNG_SOFTWARE = "absorber_opt"


def write_png(fig, path: str | os.PathLike, what: str = "--plot", dpi: int = 120) -> Path:
    """Save a matplotlib figure as a PNG completely or not at all, marked as absorber_opt's
    (``Software`` text: what [`png_is_ours`][] reads back).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        The PNG file.
    what : str, optional
        What a message names (the option).
    dpi : int, optional
        Resolution, dots per inch.

    Returns
    -------
    Path
        The real path written.
    """
    meta = {"Software": PNG_SOFTWARE}
    return write_atomic(
        path, lambda fh: fig.savefig(fh, format="png", dpi=dpi, metadata=meta), what
    )


def png_is_ours(path: Path) -> bool:
    """True if ``path`` is a PNG whose ``Software`` text says absorber_opt wrote it.

    Parameters
    ----------
    path : Path
        An existing file.

    Returns
    -------
    bool
        Whether Pillow (matplotlib's own dependency) reads it as a PNG with that text.
    """
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.format == "PNG" and str(im.info.get("Software", "")).startswith(PNG_SOFTWARE)
    except Exception:  # anything Pillow cannot read as a PNG (or a decompression bomb)
        return False


def check_output_file(
    path: str | os.PathLike, what: str = "output", ours: Callable[[Path], bool] | None = None
) -> Path:
    """Check that ``path`` may be written, before any work starts; return its real path.

    The target must be a new path or a file absorber_opt wrote (``ours`` says which: a
    file of the user's is never replaced), never a folder, device, pipe or socket, and its
    folder must exist and be writable. A symbolic link is followed, so the file it points
    to is replaced and the link kept.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.
    ours : callable, optional
        ``ours(real_path) -> bool``: whether an existing file is one absorber_opt wrote
        (e.g. [`png_is_ours`][]); None: no existing file may be replaced.

    Returns
    -------
    Path
        The real path (links resolved) that will be written.

    Raises
    ------
    InputError
        One line naming ``what`` (e.g. ``--plot``) and the path.
    """
    if os.fspath(path) == "":
        raise _fail_path(what, path, "empty path; name a file")
    real = Path(os.path.realpath(path))
    if real.is_dir():
        raise _fail_path(what, path, "is a folder, not a file")
    if real.exists() and not real.is_file():
        raise _fail_path(what, path, "is not a regular file (a device, pipe or socket)")
    if not real.parent.is_dir():
        raise _fail_path(what, path, f"folder {real.parent} does not exist")
    if not os.access(real.parent, os.W_OK | os.X_OK):
        raise _fail_path(what, path, f"folder {real.parent} is not writable")
    if real.exists() and (ours is None or not ours(real)):
        raise _fail_path(
            what, path, "exists and absorber_opt did not write it: name a new file or remove it"
        )
    return real


def output_dir_path(path: str | os.PathLike, what: str = "output folder") -> Path:
    """The real path of output folder ``path``: its parent folders resolved, the folder
    itself never (a symbolic link there, dangling or not, is refused, not followed).

    Parameters
    ----------
    path : str or os.PathLike
        The output folder; it need not exist.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.

    Returns
    -------
    Path
        The folder's parent resolved, joined with the folder's own name.

    Raises
    ------
    InputError
        ``path`` is empty, a symbolic link, or lies below a dangling link.
    """
    if os.fspath(path) == "":
        raise _fail_path(what, path, "empty path; name a folder")
    given = Path(path).absolute()  # without a trailing "/", which would follow a link
    if os.path.islink(given):
        raise _fail_path(
            what, path, f"is a symbolic link (to {os.readlink(given)}); name the folder itself"
        )
    for q in given.parents:  # folders to be created must not hide a dangling link
        if os.path.exists(q):
            break
        if os.path.lexists(q):
            raise _fail_path(what, path, f"{q} is a dangling symbolic link")
    if given.name in ("", ".", ".."):
        return Path(os.path.realpath(given))
    return Path(os.path.realpath(given.parent)) / given.name


def check_output_dir(
    path: str | os.PathLike,
    what: str = "output folder",
    keep_others: bool = False,
    replaces: Iterable[str] = (),
) -> Path:
    """Check that folder ``path`` may be (re)written, before any work starts; return its real
    path (see [`output_dir_path`][]: a symbolic link is refused).

    The folder must be new, empty or one absorber_opt wrote, entry by entry as its marker
    records (it is replaced as a whole); not a file, the current folder or one that holds
    it; and the folder it lives in must be writable (or creatable). With ``keep_others``
    other entries are accepted (they are kept), but not among ``replaces``, the top-level
    names the new output will write over.

    Parameters
    ----------
    path : str or os.PathLike
        The output folder.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.
    keep_others : bool, optional
        Accept (and keep) entries absorber_opt did not write, except among ``replaces``.
    replaces : iterable of str, optional
        With ``keep_others``: the top-level names the new output writes over.

    Returns
    -------
    Path
        The folder's real path (see [`output_dir_path`][]).

    Raises
    ------
    InputError
        One line naming ``what`` and the path, and the first entry in the way.
    """
    real = output_dir_path(path, what)
    if real.exists() and not real.is_dir():
        raise _fail_path(what, path, "exists and is not a folder")
    cwd = Path.cwd().resolve()
    if real == real.parent or real == cwd or real in cwd.parents:
        raise _fail_path(what, path, "is the current folder or holds it; name a sub-folder")
    _check_ours(real, list(replaces) if keep_others else None, what, path, keep_others)
    parent = real.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise _fail_path(what, path, f"folder {parent} is not writable")
    return real


def _foreign_message(name: str, why: str, keep_others: bool) -> str:
    what = f"holds {name!r} ({why})" if why else f"holds {name!r}, which absorber_opt did not write"
    if keep_others:
        return f"{what}, in the way of its output; move it or name another folder"
    return f"{what}; absorber_opt replaces the folder as a whole: name a new or empty folder"


def foreign_entries(folder: Path, names: Iterable[str] | None = None) -> list[str]:
    """Entries of ``folder`` that absorber_opt did not write (empty: it may be replaced).

    Only entries its marker records, each of the recorded type (a regular file, or a
    folder holding only recorded entries), are absorber_opt's; a symbolic link never is.
    ``names``: look at these top-level names only (those absent are skipped). A path
    below a top-level folder is given as ``"folder/name"``.

    Parameters
    ----------
    folder : Path
        An existing folder.
    names : iterable of str, optional
        Top-level names to look at; default all.

    Returns
    -------
    list of str
        Paths relative to ``folder`` of the entries absorber_opt did not write, sorted.
    """
    return [rel for rel, _ in _foreign(folder, names)]


def _foreign(folder: Path, names: Iterable[str] | None = None) -> list[tuple[str, str]]:
    """``(relative path, why)`` of each foreign entry of ``folder`` (see foreign_entries)."""
    entries = _read_marker(folder)
    present = set(os.listdir(folder))
    if _kind(folder / OUTPUT_MARKER) == _FILE:  # absorber_opt's by name, valid or not
        present.discard(OUTPUT_MARKER)
    wanted = sorted(present if names is None else present & set(names))
    found = (_foreign_entry(folder / n, (entries or {}).get(n), n) for n in wanted)
    return [f for f in found if f is not None]


def _read_marker(folder: Path) -> dict[str, Any] | None:
    """The ``entries`` the marker of ``folder`` records (None: no readable marker, a
    regular file). A marker of an earlier version (a list of names) maps each to
    ``_UNTYPED``: accepted as a regular file only."""
    marker = folder / OUTPUT_MARKER
    if _kind(marker) != _FILE:
        return None
    try:
        entries = json.loads(marker.read_text(encoding="utf-8"))["entries"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if isinstance(entries, list) and all(isinstance(n, str) for n in entries):
        return dict.fromkeys(entries, _UNTYPED)
    return entries if isinstance(entries, dict) else None


def _kind(path: Path) -> str:
    """``"file"`` (regular), ``"folder"``, ``"symbolic link"``, ``"special file"`` or
    ``"missing"``; links are not followed."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return "missing"
    if stat.S_ISREG(mode):
        return _FILE
    if stat.S_ISDIR(mode):
        return "folder"
    return "symbolic link" if stat.S_ISLNK(mode) else "special file"


def _foreign_entry(path: Path, recorded: Any, rel: str) -> tuple[str, str] | None:
    """None if ``path`` is what the marker recorded for it, else ``(rel, why)``; a folder's
    whole tree is compared with the recorded one."""
    kind = _kind(path)
    if recorded is _UNTYPED and kind == "folder":
        return rel, "a folder whose contents an earlier absorber_opt did not record"
    if recorded == _FILE or recorded is _UNTYPED:
        return None if kind == _FILE else (rel, f"a {kind} where absorber_opt wrote a file")
    if isinstance(recorded, dict):
        if kind != "folder":
            return rel, f"a {kind} where absorber_opt wrote a folder"
        try:
            inside = sorted(os.listdir(path))
        except OSError:
            return rel, "a folder absorber_opt cannot read"
        for name in inside:
            bad = _foreign_entry(path / name, recorded.get(name), f"{rel}/{name}")
            if bad is not None:
                return bad
        return None
    return rel, ""


def _lock_path(real: Path) -> Path:
    return real.parent / f".{real.name}.lock"


@contextlib.contextmanager
def output_lock(
    dest: str | os.PathLike,
    what: str = "output folder",
    keep_others: bool = False,
    replaces: Iterable[str] = (),
) -> Iterator[Path]:
    """Hold the write lock of output folder ``dest`` (checked first, see
    [`check_output_dir`][]); yields its real path.

    Another process writing the same folder is refused at once (exit 2), not waited for:
    take it early, before a long solve, so that a busy or unwritable target fails in the
    first second. Re-entrant within one process. Also tidies what killed writers left.

    Parameters
    ----------
    dest : str or os.PathLike
        The output folder.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.
    keep_others : bool, optional
        Accept (and keep) entries absorber_opt did not write, except among ``replaces``.
    replaces : iterable of str, optional
        With ``keep_others``: the top-level names the new output writes over.

    Yields
    ------
    Path
        The folder's real path, locked until the block ends.

    Raises
    ------
    InputError
        If the folder may not be written (see [`check_output_dir`][]), its lock cannot be
        created, or another process holds it.
    """
    import fcntl

    real = check_output_dir(dest, what, keep_others, replaces)
    if real in _HELD_LOCKS:
        _HELD_LOCKS[real] += 1
        try:
            yield real
        finally:
            _HELD_LOCKS[real] -= 1
        return
    lock = _lock_path(real)
    try:
        real.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _fail_path(what, dest, f"cannot create its folder: {exc.strerror}") from None
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OSError as exc:
            raise _fail_path(what, dest, f"cannot create lock {lock}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise _fail_path(
                what, dest, "another absorber-opt process is writing it; wait or name another"
            ) from None
        # the holder before us may have unlinked the file we opened: lock the live one
        with contextlib.suppress(FileNotFoundError):
            if os.path.samestat(os.fstat(fd), os.stat(lock)):
                break
        os.close(fd)
    _HELD_LOCKS[real] = 1
    try:
        _tidy(real)
        yield real
    finally:
        del _HELD_LOCKS[real]
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)


def _tidy(real: Path) -> None:
    """Under the lock: restore a folder a killed fallback swap left aside, then remove the
    temporary folders of killed writers."""
    old = sorted(real.parent.glob(f".{glob_escape(real.name)}.old-*"))
    if old and not real.exists():
        os.rename(old.pop(), real)
    leftovers = old + list(real.parent.glob(f".{glob_escape(real.name)}.partial-*"))
    for p in leftovers:
        shutil.rmtree(p, ignore_errors=True)


def glob_escape(name: str) -> str:
    """``name`` with glob's special characters quoted.

    Parameters
    ----------
    name : str
        A literal file name.

    Returns
    -------
    str
        ``name`` with each ``*``, ``?`` and ``[`` written as a one-character class, so that
        ``Path.glob`` matches it literally.
    """
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two existing paths in one atomic rename (Linux ``renameat2(RENAME_EXCHANGE)``).

    Returns False where the system or file system cannot (then the caller falls back).
    """
    import ctypes
    import errno

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _commit_dir(new: Path, real: Path) -> None:
    """Put folder ``new`` at ``real``; the previous folder, if any, ends at ``new``."""
    if not real.exists():
        os.rename(new, real)
        return
    if _exchange(new, real):
        return
    # no atomic exchange here: move the old folder aside first; a kill between the two
    # renames leaves it at .NAME.old-*, which the next writer's _tidy puts back
    aside = real.parent / f".{real.name}.old-{os.getpid()}"
    os.rename(real, aside)
    os.rename(new, real)
    os.rename(aside, new)


def _write_marker(folder: Path, names: Iterable[str]) -> None:
    """Record in the marker of ``folder`` its entries ``names`` (absorber_opt's own), each
    with its type and, for a folder, its whole tree; links and special files are left out
    (so a later run finds them foreign)."""
    entries = {n: t for n in sorted(names) if (t := _scan(folder / n)) is not None}
    note = "written by absorber_opt, which replaces this folder as a whole"
    write_text_atomic(
        folder / OUTPUT_MARKER, json.dumps({"note": note, "entries": entries}, indent=1)
    )


def _scan(path: Path) -> str | dict[str, Any] | None:
    """``"file"`` for a regular file, the tree of a folder, None for anything else."""
    kind = _kind(path)
    if kind == "folder":
        return {n: t for n in sorted(os.listdir(path)) if (t := _scan(path / n)) is not None}
    return _FILE if kind == _FILE else None


def _carry_over(old: Path, new: Path) -> list[str]:
    """Hard-link (or copy) into ``new`` the entries of ``old`` that ``new`` lacks, so that the
    exchange keeps them; temporaries of absorber_opt are left behind. Returns their names."""
    present = set(os.listdir(new)) | {OUTPUT_MARKER}
    carried = []
    for name in os.listdir(old):
        if name in present or name.startswith(".replaced-"):
            continue
        carried.append(name)
        src, dst = old / name, new / name
        if src.is_symlink():
            os.symlink(os.readlink(src), dst)
        elif src.is_dir():
            shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(src, dst)
    return carried


def _link_or_copy(src: str | os.PathLike, dst: str | os.PathLike) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


@contextlib.contextmanager
def atomic_dir(
    dest: str | os.PathLike,
    what: str = "output folder",
    keep_others: bool = False,
    replaces: Iterable[str] = (),
) -> Iterator[Path]:
    """Yield a new temporary folder; on success it replaces folder ``dest`` as one unit.

    The folder is built beside ``dest`` and exchanged with it in one atomic rename, so a
    reader (or a kill at any moment) sees the complete old folder or the complete new one,
    never a mix. If the body raises, ``dest`` is untouched. ``dest`` must be new, empty or
    an earlier output (see [`check_output_dir`][], checked again just before the
    exchange); a symbolic link is refused. Concurrent writers of one ``dest`` are refused
    ([`output_lock`][]).

    With ``keep_others`` the entries of the old folder that the new one lacks are carried
    into it (hard links) before the exchange, and a folder holding other files is accepted,
    but an entry the new folder writes over (``replaces``, then whatever it holds) must be
    absorber_opt's; the marker records only absorber_opt's entries. ``dest`` is created
    (empty) at the start if missing, so the body may look into it.

    Parameters
    ----------
    dest : str or os.PathLike
        The output folder to replace.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.
    keep_others : bool, optional
        Accept (and keep) entries absorber_opt did not write, except among ``replaces``.
    replaces : iterable of str, optional
        With ``keep_others``: the top-level names the new output writes over.

    Yields
    ------
    Path
        A new, empty temporary folder beside ``dest``, to write the output into.

    Raises
    ------
    InputError
        If ``dest`` may not be written, before the body runs or just before the exchange.
    """
    with output_lock(dest, what, keep_others, replaces) as real:
        created = keep_others and not real.exists()
        if created:
            real.mkdir()
        try:
            tmp = Path(tempfile.mkdtemp(dir=real.parent, prefix=f".{real.name}.partial-"))
        except OSError as exc:
            raise _fail_path(what, dest, f"cannot write: {exc.strerror}") from None
        try:
            os.chmod(tmp, 0o777 & ~_umask())
            try:
                yield tmp
            except BaseException:
                if created:
                    with contextlib.suppress(OSError):
                        real.rmdir()  # only if still empty
                raise
            written = set(os.listdir(tmp))
            _check_ours(real, sorted(written) if keep_others else None, what, dest, keep_others)
            ours = written
            if keep_others and real.is_dir():
                carried = _carry_over(real, tmp)
                foreign = {rel.split("/")[0] for rel in foreign_entries(real, carried)}
                ours = written | (set(carried) - foreign)
            _write_marker(tmp, ours - {OUTPUT_MARKER})
            _commit_dir(tmp, real)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)  # the new folder on failure, else the old


def _check_ours(
    real: Path, names: list[str] | None, what: str, dest: str | os.PathLike, keep_others: bool
) -> None:
    """Refuse folder ``real`` if it holds a foreign entry among ``names`` (all, if None);
    run before the work and again just before the exchange (the user may add files)."""
    if _kind(real) != "folder":
        return
    try:
        foreign = _foreign(real, names)
    except OSError as exc:
        raise _fail_path(what, dest, f"cannot be read: {exc.strerror}") from None
    if foreign:
        raise _fail_path(what, dest, _foreign_message(*foreign[0], keep_others))


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write a text file completely or not at all (temporary file, then rename).

    Follows a symbolic link (the file it names is replaced), refuses a target that is not a
    regular file, and gives the file the mode the umask allows (0666 & ~umask).

    Parameters
    ----------
    path : str or os.PathLike
        The file; missing parent folders are created.
    text : str
        The content, written as UTF-8.

    Returns
    -------
    Path
        The real path written.
    """
    data = text.encode("utf-8")
    return write_atomic(path, lambda fh: fh.write(data))


def write_atomic(path: str | os.PathLike, write: Any, what: str = "output") -> Path:
    """Call ``write(binary_file)`` on a temporary file, then rename it onto ``path``.

    The rules of [`write_text_atomic`][]; returns the real path written.

    Parameters
    ----------
    path : str or os.PathLike
        The file; missing parent folders are created.
    write : callable
        Called once with the open temporary file (binary, for writing).
    what : str, optional
        What the message names, e.g. the option ``"--out"``.

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        If the target exists and is not a regular file.
    """
    p = Path(os.path.realpath(path))
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.exists() and not p.is_file():
        raise _fail_path(what, path, "is not a regular file; refusing to replace it")
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), 0o666 & ~_umask())
            write(fh)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return p


def write_atomic_by_name(path: str | os.PathLike, write: Any, what: str = "output") -> Path:
    """Call ``write(temporary_path)`` for writers that open the file themselves (pyuff),
    then rename it onto ``path``; the rules of [`write_text_atomic`][].

    The temporary path does not exist when ``write`` is called (pyuff appends to a file
    that is there).

    Parameters
    ----------
    path : str or os.PathLike
        The file; missing parent folders are created.
    write : callable
        Called once with the temporary path (a ``str``), which it must create.
    what : str, optional
        What the message names, e.g. the option ``"--out"``.

    Returns
    -------
    Path
        The real path written.

    Raises
    ------
    InputError
        If the target exists and is not a regular file.
    """
    p = Path(os.path.realpath(path))
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.exists() and not p.is_file():
        raise _fail_path(what, path, "is not a regular file; refusing to replace it")
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.close(fd)
    try:
        os.unlink(tmp)
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return p
