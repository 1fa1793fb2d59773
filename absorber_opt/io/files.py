"""Reading and validating TOML input, locating shipped files, writing output atomically.

This is the one place user input is checked. Everything inside the package trusts the
dataclasses built here. Every error is an :class:`~absorber_opt.errors.InputError` whose
one-line message names the file and the dotted key, e.g.
``models/test_beam.toml: beam.length: must be > 0, got -1``.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Iterator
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
    """
    for candidate in (_PACKAGE_DIR / kind, _PACKAGE_DIR.parent / kind):
        if candidate.is_dir():
            return candidate
    raise InputError(f"shipped folder {kind!r} not found beside the package")


def resolve(name: str | os.PathLike, kind: str, base: Path | None = None) -> Path:
    """Find a model or study file.

    ``name`` is tried as given, then relative to ``base`` (the folder of the file that
    refers to it), then in the shipped folder ``kind`` (with ``.toml`` appended if
    missing), so ``"test_beam"`` and ``"models/test_beam.toml"`` both work from anywhere.
    """
    p = Path(name)
    candidates = [p]
    if base is not None and not p.is_absolute():
        candidates.append(base / p)
    shipped = data_dir(kind)
    candidates += [shipped / p.name, shipped / (p.name + ".toml")]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    raise InputError(f"{name}: file not found (also looked in {shipped})")


# --------------------------------------------------------------------------- TOML tables
class Table:
    """A TOML table that validates what is read from it and remembers what was read.

    Call :meth:`done` after reading to refuse keys nobody asked for (typos).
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
        return f"{self.prefix}{k}"

    def fail(self, k: str, msg: str) -> InputError:
        """An :class:`InputError` for key ``k`` (raise it)."""
        return InputError(f"{self.file}: {self.key(k)}: {msg}")

    def has(self, k: str) -> bool:
        return k in self.data

    def keys(self) -> list[str]:
        return list(self.data)

    def _get(self, k: str, default: Any) -> Any:
        self._used.add(k)
        if k in self.data:
            return self.data[k]
        if default is _MISSING:
            raise self.fail(k, "missing required key")
        return default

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
        """A finite float (ints accepted), optionally bounded."""
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        return self._check_number(k, v, positive, nonnegative, min, max)

    def integer(
        self, k: str, default: Any = _MISSING, *, min: int | None = None, max: int | None = None
    ) -> int:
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
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, str):
            raise self.fail(k, f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.fail(k, f"must be one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def boolean(self, k: str, default: Any = _MISSING) -> bool:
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
        """A list of finite floats."""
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
        """A fixed number or a ``[low, high]`` range with ``low <= high``."""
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
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, dict):
            raise self.fail(k, f"must be a table, got {type(v).__name__}")
        return Table(v, self.file, f"{self.key(k)}.")

    def tables(self, k: str, default: Any = _MISSING, *, min_length: int = 1) -> list[Table]:
        """An array of tables (``[[k]]``)."""
        v = self._get(k, default)
        if v is default and default is not _MISSING:
            return v
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.fail(k, "must be an array of tables ([[...]])")
        if len(v) < min_length:
            raise self.fail(k, f"must have at least {min_length} entries, got {len(v)}")
        return [Table(x, self.file, f"{self.key(k)}[{i}].") for i, x in enumerate(v)]

    def path(self, k: str, kind: str, default: Any = _MISSING) -> Path:
        """A file path, resolved relative to this file, then among the shipped ``kind`` files."""
        v = self.string(k, default)
        if v is default and default is not _MISSING:
            return v
        try:
            return resolve(v, kind, self.base)
        except InputError:
            raise self.fail(k, f"file {v!r} not found") from None


def load_toml(path: str | os.PathLike, overrides: dict[str, Any] | None = None) -> Table:
    """Parse a TOML file into a validating :class:`Table`.

    ``overrides`` maps dotted keys (``"excitation.rpm"``, ``"absorbers.0.tuning_hz"``: a
    number indexes an array of tables) to values that replace the file's before anything
    is validated, so a sweep varies a study exactly as an edited file would.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: file not found")
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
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
def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write a text file completely or not at all (temporary file, then rename)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return p


@contextlib.contextmanager
def atomic_dir(dest: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder; on success move its files into ``dest``.

    If the body raises, nothing reaches ``dest``: results are written completely or
    not at all. Files already in ``dest`` with other names are left alone.
    """
    dest = Path(dest)
    try:
        dest.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{dest}: cannot create output folder: {exc.strerror}") from None
    tmp = Path(tempfile.mkdtemp(dir=dest, prefix=".partial-"))
    try:
        yield tmp
        for item in sorted(tmp.rglob("*")):
            target = dest / item.relative_to(tmp)
            if item.is_dir():
                target.mkdir(parents=True, exist_ok=True)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
