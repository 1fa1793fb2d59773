"""A griffe extension for the API reference (mkdocs.yml loads it): two habits of the docstrings.

1. Sphinx roles (``:func:`receptance```, ``:class:`~absorber_opt.model.MCK```) become
   mkdocstrings cross-references when their target is on a reference page, and inline code
   otherwise (mkdocstrings renders Markdown, where a role would show as literal text).
2. The compact numpydoc form ``name : what it is, with its unit`` in Parameters, Returns and
   Attributes puts prose in the type column; such a line becomes ``name`` with the prose as
   its description. A real type (``float``, ``sequence of Absorber``, ``(n,) ndarray``)
   stays a type.

Only the rendered text changes; the source docstrings are left as they are.
"""

from __future__ import annotations

import re
from pathlib import Path

import griffe

ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|exc|obj):`(~?)([^`<]+?)(?:\s*<([^>]+)>)?`")
SECTION = re.compile(r"^(\s*)(Parameters|Returns|Attributes|Yields|Raises|Other Parameters)\s*$")
ITEM = re.compile(r"^(\s*)([A-Za-z_][\w, ]*?) : (.+)$")
TYPE_WORDS = {
    "int", "float", "str", "bool", "complex", "bytes", "object", "none", "callable",
    "array", "ndarray", "array_like", "sequence", "list", "tuple", "dict", "set", "mapping",
    "iterable", "path", "pathlike", "optional", "or", "of", "default", "numpy", "np",
    "number", "numbers", "any", "string", "strings", "floats", "ints",
}  # fmt: skip


API_PAGES = Path(__file__).resolve().parent / "api"


def _rendered_modules(api_dir: Path = API_PAGES) -> tuple[str, ...]:
    """The modules that have a ``:::`` line on a reference page."""
    text = "\n".join(p.read_text() for p in sorted(api_dir.glob("*.md")))
    return tuple(re.findall(r"^::: (\S+)", text, re.M))


def _is_type(text: str) -> bool:
    """``float``, ``sequence of Absorber``, ``(n,) ndarray``, ``Host or None, optional``..."""
    text = re.sub(r"\([^)]*\)", " ", text)  # shapes: (n,), (n_out, n_freq)
    words = [w for w in re.split(r"[\s,|\[\]{}]+", text.replace("`", "")) if w]
    return bool(words) and all(
        w.lower().strip(".") in TYPE_WORDS or re.fullmatch(r"[A-Z][\w.]*|[a-z_]+\.[\w.]+", w)
        for w in words
    )


class DocstringHabits(griffe.Extension):
    """Rewrite roles and compact parameter lines of every docstring of the package."""

    def __init__(self) -> None:
        super().__init__()
        self.rendered = _rendered_modules()

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:
        for obj in self._walk(pkg):
            if obj.docstring is not None:
                text = ROLE.sub(lambda m, o=obj: self._role(o, m), obj.docstring.value)
                obj.docstring.value = _compact_items(text)

    def _walk(self, obj):
        yield obj
        for member in obj.members.values():
            if not member.is_alias:
                yield from self._walk(member)

    def _role(self, obj, m: re.Match) -> str:
        tilde, target, explicit = m.group(1), m.group(2).strip(), m.group(3)
        if explicit:  # :func:`text <target>`
            title, target = target, explicit.strip()
        else:
            title = target.rsplit(".", 1)[-1] if tilde else target
        path = self._resolve(obj, target.lstrip("."))
        return f"[`{title}`][{path}]" if path else f"`{title}`"

    def _resolve(self, obj, target: str) -> str | None:
        scopes = [target, f"absorber_opt.{target}"]
        parent = obj if obj.is_module or obj.is_class else obj.parent
        while parent is not None:
            scopes.insert(0, f"{parent.path}.{target}")
            parent = parent.parent
        for path in scopes:
            try:
                found = obj.modules_collection[path]
            except (KeyError, ValueError, griffe.AliasResolutionError):
                continue
            try:
                found = found.final_target if found.is_alias else found
            except griffe.AliasResolutionError:
                return None
            if self._is_rendered(found):
                return found.path
        return None

    def _is_rendered(self, found) -> bool:
        """On a page: its module has a ``:::`` line and it (and its class) has a docstring
        (mkdocstrings leaves out undocumented members; the root page lists no members)."""
        if found.is_module:
            return found.path in self.rendered
        module = found.module.path
        if module == "absorber_opt" or module not in self.rendered:
            return False
        obj = found
        while not obj.is_module:
            if obj.name.startswith("_") or obj.docstring is None:
                return False
            obj = obj.parent
        return True


def _type_prefix(words: list[str]) -> int:
    """How many leading words form a type (``MCK``, ``(n_out, n_freq) complex array``)."""
    n = 0
    for k in range(1, len(words) + 1):
        if _is_type(" ".join(words[:k])):
            n = k
    return n


def _compact_items(text: str) -> str:
    """``name : prose`` items of the item sections become ``name`` + indented prose; a
    Returns entry written as one paragraph becomes its leading type + the prose."""
    out, indent, section = [], "", None
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.strip() and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            head = SECTION.match(line)  # a section header: is it one of items?
            section, indent = (head.group(2), head.group(1)) if head else (None, "")
            out += [line, lines[i + 1]]
            i += 2
            continue
        at_indent = section and line.startswith(indent) and line[len(indent) : len(indent) + 1]
        at_indent = at_indent and not line[len(indent)].isspace()
        m = ITEM.match(line) if at_indent else None
        if m and m.group(1) == indent and not _is_type(m.group(3)):
            out += [f"{indent}{m.group(2)}", f"{indent}    {m.group(3)}"]
        elif at_indent and not m and section in ("Returns", "Yields") and not _is_type(line):
            block = [line.strip()]  # the paragraph at the section's indent
            while i + 1 < len(lines) and lines[i + 1].startswith(indent) and lines[i + 1].strip():
                if lines[i + 1][len(indent)].isspace():
                    break
                i += 1
                block.append(lines[i].strip())
            words = " ".join(block).split()
            n = _type_prefix(words)
            if n:
                out.append(f"{indent}{' '.join(words[:n])}")
            out.append(f"{indent}    {' '.join(words[n:])}" if n else f"{indent}{' '.join(words)}")
        else:
            out.append(line)
        i += 1
    return "\n".join(out)
