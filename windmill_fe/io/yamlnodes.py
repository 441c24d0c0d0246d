"""YAML text -> plain Python values plus a lookup of where each value came from.

The text is composed (not constructed) with a :class:`yaml.SafeLoader` subclass so that every
node keeps its ``start_mark``. The node tree is then converted into plain dicts, lists and
scalars while a :class:`Locator` records the 1-based ``file:line:column`` of every value and
every mapping key, addressed by its path (a tuple of keys and list indices).

Rejected on the way, each with a located :class:`~windmill_fe.errors.Problem`: YAML syntax
errors, explicit tags (``!foo``, ``!!python/object``, even ``!!str``), duplicate mapping keys,
non-scalar mapping keys and recursive aliases. Anchors, aliases and merge keys (``<<``) work.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Iterable

import yaml

from windmill_fe.errors import ModelError, Problem

Path = tuple  # of str (mapping keys) and int (list indices)

#: stands for a value that failed to convert (the failure is already reported)
INVALID = type("Invalid", (), {"__repr__": lambda self: "<invalid>",
                               "__bool__": lambda self: False})()

#: alias expansion guard ("billion laughs"): the most values aliases may add to a document
#: beyond the values written in it (an alias-free document of any size is not limited here)
MAX_ALIAS_EXPANSION = 1_000_000


@dataclass(frozen=True)
class Loc:
    """A source location: ``file`` (a path, ``<string>`` or ``--set expr``), 1-based line/col."""

    file: str
    line: int | None = None
    column: int | None = None


class LocatedProblem(Problem):
    """A :class:`Problem` whose ``file`` may be a label without a line (an override)."""

    def __str__(self) -> str:
        if self.file is not None and self.line is None:
            where = f"{self.path}: " if self.path else ""
            return f"{self.file}: {where}{self.message}"
        return super().__str__()


def format_path(path: Iterable) -> str:
    """``('elements', 3, 'nodes')`` -> ``'elements[3].nodes'``."""
    out = ""
    for p in path:
        if isinstance(p, int) and not isinstance(p, bool):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


class Locator:
    """Path -> :class:`Loc` of values (``value``) and of mapping keys (``key``).

    A path with no own entry is located at its nearest recorded ancestor (e.g. a missing key
    is reported at the mapping that lacks it).
    """

    def __init__(self, file: str):
        self.file = file
        self.values: dict[Path, Loc] = {}
        self.keys: dict[Path, Loc] = {}

    def _loc(self, entry) -> Loc:
        """A stored entry as a Loc: the converter stores a packed int (:func:`_pack`), made
        into a Loc only when asked for (a Loc or a YAML mark per value would cost time and
        ~200 bytes each on large files)."""
        if entry is None or isinstance(entry, Loc):
            return entry
        return Loc(self.file, (entry >> 32) + 1, (entry & 0xFFFFFFFF) + 1)

    def value(self, path: Path) -> Loc:
        path = tuple(path)
        while path:
            if path in self.values:
                return self._loc(self.values[path])
            path = path[:-1]
        return self._loc(self.values.get(())) or Loc(self.file)

    def key(self, path: Path) -> Loc:
        path = tuple(path)
        return self._loc(self.keys.get(path)) or self.value(path)

    def set_label(self, path: Path, label: str) -> None:
        """Locate ``path`` and everything below it at ``label`` (a value set by an override)."""
        path = tuple(path)
        n = len(path)
        for table in (self.values, self.keys):
            for p in [p for p in table if p[:n] == path]:
                del table[p]
        self.values[path] = Loc(label)
        self.keys[path] = Loc(label)

    def problem(self, path: Path, message: str, at_key: bool = False) -> Problem:
        """A problem located at the value (or the key) of ``path``."""
        loc = self.key(path) if at_key else self.value(path)
        return LocatedProblem(message, path=format_path(path), file=loc.file, line=loc.line,
                              column=loc.column)


# ------------------------------------------------------------------------------ loading

_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    """SafeLoader that records explicit tags and reads YAML 1.2 floats such as ``1e-3``."""

    def __init__(self, stream):
        super().__init__(stream)
        self.tagged: dict[tuple, str] = {}  # (start index, node class) of a tagged node -> tag

    def compose_node(self, parent, index):
        event = self.peek_event()
        kind = _NODE_OF_EVENT.get(type(event))
        if kind is not None and event.tag is not None:
            self.tagged[(event.start_mark.index, kind)] = event.tag
        return super().compose_node(parent, index)

    def tag_of(self, node) -> str | None:
        """The explicit tag written on ``node``, if any."""
        return self.tagged.get((node.start_mark.index, type(node)))


_NODE_OF_EVENT = {yaml.ScalarEvent: yaml.ScalarNode, yaml.SequenceStartEvent: yaml.SequenceNode,
                  yaml.MappingStartEvent: yaml.MappingNode}


# PyYAML's YAML 1.1 float regex needs a dot and a signed exponent: "211e9" would be a string.
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))

if yaml.__with_libyaml__:
    class _CLoader(yaml.CSafeLoader):
        """libyaml's C parser and composer (~10x faster than PyYAML's Python ones) with the same
        resolver (YAML 1.2 floats) and constructors. Used only for texts in which no explicit
        tag can occur (no '!') and that the Python reader accepts; on any error the text is
        composed again by :class:`_Loader` so that messages are exactly the same."""

        def tag_of(self, node) -> None:
            return None

    _CLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12,
                                   list("-+0123456789."))
else:  # pragma: no cover - PyYAML built without libyaml
    _CLoader = None


def _fast_loader_ok(text: str) -> bool:
    """True if the C composer gives the same tree as :class:`_Loader` for ``text``."""
    return (_CLoader is not None and "!" not in text and "\ufeff" not in text
            and yaml.reader.Reader.NON_PRINTABLE.search(text) is None)


def _pack(mark) -> int:
    """The 0-based line and column of a YAML mark as one int (line << 32 | column)."""
    return (mark.line << 32) | mark.column


def _mark_loc(file: str, mark) -> Loc:
    if mark is None:
        return Loc(file)
    return Loc(file, mark.line + 1, mark.column + 1)


def _syntax_problem(file: str, exc: yaml.YAMLError, path: Path = (), text: str = "") -> Problem:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    what = getattr(exc, "problem", None) or str(exc)
    ctx = getattr(exc, "context", None)
    if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        what = (f"unacceptable character {chr(code)!r} (#x{code:04x}): control characters "
                "are not allowed in YAML")
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        return LocatedProblem(f"YAML syntax error: {what}", path=format_path(path), file=file,
                              line=line, column=column)
    msg = f"YAML syntax error: {what}"
    if ctx:
        msg += f" ({ctx})"
    if "\\t" in msg or "\t" in msg:
        msg += "; YAML does not allow tabs for indentation, use spaces"
    loc = _mark_loc(file, mark)
    return LocatedProblem(msg, path=format_path(path), file=loc.file, line=loc.line,
                          column=loc.column)


_STR, _INT, _FLOAT = ("tag:yaml.org,2002:str", "tag:yaml.org,2002:int",
                      "tag:yaml.org,2002:float")


#: deepest nesting of mappings / sequences a model may have (models nest ~6 levels; the limit
#: is stated so that "nested too deeply" does not depend on the interpreter's recursion limit)
MAX_NESTING = 200


class _Converter:
    """Node tree -> plain values, filling a :class:`Locator` and a list of problems."""

    def __init__(self, loader: _Loader, locator: Locator, base: Path = (), text: str = ""):
        self.loader = loader
        self.loc = locator
        self.base = tuple(base)
        self.problems: list[Problem] = []
        self._active: set[int] = set()
        self._text = text
        self._lines: list[str] | None = None

    def _error(self, path: Path, msg: str, at_key: bool = False) -> None:
        self.problems.append(self.loc.problem(path, msg, at_key))

    def convert(self, node, path: Path):
        self.loc.values[path] = _pack(node.start_mark)
        tag = self.loader.tag_of(node)
        if tag is not None:
            self._error(path, f"explicit YAML tags are not allowed, found tag {tag!r}")
            return INVALID
        if id(node) in self._active:
            self._error(path, "recursive alias (a node that contains itself)")
            return INVALID
        if isinstance(node, yaml.ScalarNode):
            return self._scalar(node, path)
        if len(self._active) >= MAX_NESTING:  # a stated limit, not the interpreter's
            raise RecursionError(f"nested deeper than {MAX_NESTING} levels")
        self._active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return [self.convert(child, path + (i,)) for i, child in enumerate(node.value)]
            return self._mapping(node, path)
        finally:
            self._active.discard(id(node))

    def _python_empty_mark(self, path: Path, key_node) -> None:
        """Locate an empty value of a flow mapping (``{a: , b: 1}``) where PyYAML's Python
        parser does -- right after the ':' -- rather than at the next token as libyaml does,
        so that both composers give the same messages."""
        if self._lines is None:
            self._lines = self._text.split("\n")
        line = key_node.end_mark.line
        if line < len(self._lines):
            col = self._lines[line].find(":", key_node.end_mark.column)
            if col >= 0:
                self.loc.values[path] = Loc(self.loc.file, line + 1, col + 2)

    def _scalar(self, node, path: Path):
        tag, text = node.tag, node.value
        # fast paths giving exactly what SafeConstructor gives for the common scalars
        if tag == _STR:
            return text
        if tag == _FLOAT and "_" not in text and ":" not in text and "n" not in text.lower():
            try:
                return float(text)
            except ValueError:
                pass
        elif tag == _INT and text.isdigit() and (text[0] != "0" or text == "0"):
            return int(text)
        if tag in ("tag:yaml.org,2002:timestamp", "tag:yaml.org,2002:value"):
            return node.value  # dates and a bare '=' stay text
        try:
            return self.loader.construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError, TypeError) as exc:
            why = getattr(exc, "problem", None) or str(exc)
            self._error(path, f"cannot read the scalar {node.value!r}: {why}")
            return INVALID

    def _key(self, node, path: Path):
        if not isinstance(node, yaml.ScalarNode):
            self.loc.values[path + ("?",)] = _mark_loc(self.loc.file, node.start_mark)
            self._error(path + ("?",), "mapping keys must be plain scalars, found a "
                        + ("list" if isinstance(node, yaml.SequenceNode) else "mapping"))
            return INVALID
        tag = self.loader.tag_of(node)
        if tag is not None:
            self.loc.values[path + (node.value,)] = _mark_loc(self.loc.file, node.start_mark)
            self._error(path + (node.value,), f"explicit YAML tags are not allowed, found tag "
                        f"{tag!r}")
            return INVALID
        if node.tag == "tag:yaml.org,2002:merge":
            return "<<"
        value = self._scalar(node, path)
        if value is INVALID or value is None:
            return "null" if value is None else INVALID
        return value

    def _mapping(self, node, path: Path) -> dict:
        out: dict = {}
        seen: dict[Any, Loc] = {}
        merges = []
        for key_node, value_node in node.value:
            key = self._key(key_node, path)
            if key is INVALID:
                continue
            if key == "<<" and key_node.tag == "tag:yaml.org,2002:merge":
                merges.append(value_node)
                continue
            kmark = _pack(key_node.start_mark)
            dup = (type(key), key) if not isinstance(key, (int, float)) else ("num", key)
            if dup in seen:
                first = self.loc._loc(seen[dup])
                self.loc.keys[path + (key,)] = kmark
                self._error(path + (key,), f"duplicate key {key!r} (first given at line "
                            f"{first.line}, column {first.column})", at_key=True)
                continue
            seen[dup] = kmark
            self.loc.keys[path + (key,)] = kmark
            out[key] = self.convert(value_node, path + (key,))
            if (node.flow_style and _CLoader is not None and isinstance(self.loader, _CLoader)
                    and isinstance(value_node, yaml.ScalarNode) and value_node.value == ""):
                self._python_empty_mark(path + (key,), key_node)
        for merge in merges:  # explicit keys win over merged ones
            sources = merge.value if isinstance(merge, yaml.SequenceNode) else [merge]
            for src in sources:
                if not isinstance(src, yaml.MappingNode):
                    self.loc.values[path + ("<<",)] = _mark_loc(self.loc.file, src.start_mark)
                    self._error(path + ("<<",), "a merge key (<<) needs a mapping or a list "
                                "of mappings")
                    continue
                for key_node, value_node in src.value:
                    key = self._key(key_node, path)
                    if key is INVALID or key in out or key == "<<":
                        continue
                    self.loc.keys[path + (key,)] = _mark_loc(self.loc.file, key_node.start_mark)
                    out[key] = self.convert(value_node, path + (key,))
        return out


def _expanded_size(root) -> tuple[int, int]:
    """(number of values the node tree expands to, number of distinct nodes): aliases make
    one node appear several times; its subtree size is computed once (memoized), so a bomb is
    measured in time proportional to the document, not to its expansion. A node that contains
    itself counts once (the converter reports it)."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active or isinstance(node, yaml.ScalarNode):
            return 1
        active.add(key)
        if isinstance(node, yaml.SequenceNode):
            n = 1 + sum(size(c) for c in node.value)
        else:
            n = 1 + sum(size(k) + size(v) for k, v in node.value)
        active.discard(key)
        sizes[key] = n
        return n

    total = size(root)
    distinct = len(sizes) + _count_scalars(root)
    return total, distinct


def _count_scalars(root) -> int:
    """Distinct scalar nodes of a node tree (each node visited once)."""
    seen: set[int] = set()
    stack, n = [root], 0
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.ScalarNode):
            n += 1
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)
        else:
            for k, v in node.value:
                stack.append(k)
                stack.append(v)
    return n


def compose(text: str, file: str) -> tuple[Any, Locator]:
    """Parse YAML ``text`` into plain values and a :class:`Locator`; ModelError on any problem.

    An empty document gives ``None``.
    """
    tree, locator, problems = compose_located(text, file)
    if problems:
        raise ModelError(problems)
    return tree, locator


def compose_located(text: str, file: str) -> tuple[Any, Locator, list[Problem]]:
    """Like :func:`compose` but returns the problems instead of raising.

    After a syntax error the tree is :data:`INVALID`; after other problems (a tag, a duplicate
    key) the offending value is INVALID or dropped and the rest of the tree is usable.
    """
    locator = Locator(file)
    tree, problems = _compose_into(text, locator, ())
    return tree, locator, problems


def _compose_into(text: str, locator: Locator, base: Path) -> tuple[Any, list[Problem]]:
    """Compose ``text`` recording locations under ``base`` in ``locator``."""
    too_deep = LocatedProblem("the document is nested too deeply", path=format_path(base),
                              file=locator.file)
    node = loader = None
    if _fast_loader_ok(text):
        loader = _CLoader(text)
        try:
            node = loader.get_single_node()
        except (yaml.YAMLError, RecursionError):
            loader = None  # composed again below for the exact message
        finally:
            if loader is not None:
                loader.dispose()
    if loader is None:
        try:
            loader = _Loader(text)  # the reader refuses control characters here
        except yaml.YAMLError as exc:
            return INVALID, [_syntax_problem(locator.file, exc, base, text)]
        try:
            try:
                node = loader.get_single_node()
            except yaml.YAMLError as exc:
                return INVALID, [_syntax_problem(locator.file, exc, base, text)]
            except RecursionError:
                return INVALID, [too_deep]
        finally:
            loader.dispose()
    if node is None:
        return None, []
    try:
        values, distinct = _expanded_size(node) if "*" in text else (0, 0)  # '*': an alias
    except RecursionError:
        return INVALID, [too_deep]
    if values - distinct > MAX_ALIAS_EXPANSION:
        loc = _mark_loc(locator.file, node.start_mark)
        return INVALID, [LocatedProblem(
            f"aliases expand the document's {distinct} values to {values}, more than the limit "
            f"of {MAX_ALIAS_EXPANSION} values added by aliases (an alias bomb?)",
            path=format_path(base), file=loc.file, line=loc.line, column=loc.column)]
    conv = _Converter(loader, locator, base, text)
    try:
        value = conv.convert(node, base)
    except RecursionError:
        return INVALID, [too_deep]
    return value, conv.problems


def parse_value(text: str, label: str) -> tuple[Any, list[Problem]]:
    """Parse the value of an override (a YAML flow scalar, sequence or mapping, safely).

    Problems are located at ``label``.
    """
    locator = Locator(label)
    value, problems = _compose_into(text, locator, ())
    out = [LocatedProblem(p.message, path=p.path, file=label) for p in problems]
    return value, out
