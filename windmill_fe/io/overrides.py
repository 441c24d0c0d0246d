"""Command-line overrides ``PATH=VALUE`` applied to a composed model tree before validation.

``PATH`` is dotted keys with list indices (``elements[3].outer_diameter``,
``materials.steel.E``, ``excitation.unbalance[0].me``); ``VALUE`` is parsed as YAML (a flow
scalar, sequence or mapping; tags are rejected). The value then goes through the same validation
as the file, located at ``--set PATH=VALUE``.
"""
from __future__ import annotations

import copy
import difflib
import re
from typing import Any, Iterable

from windmill_fe.errors import ModelError
from windmill_fe.io.units import describe
from windmill_fe.io.yamlnodes import LocatedProblem, Locator, format_path, parse_value

_INDEX = re.compile(r"\[(\d+)\]")
_NEG_INDEX = re.compile(r"\[(-\d+)\]")
_KEY = re.compile(r"([^.\[\]=]+)")


def parse_override(expr: str) -> tuple[tuple, str]:
    """``"a.b[2].c=1.5"`` -> ``(("a", "b", 2, "c"), "1.5")``; ValueError on a malformed one."""
    if not isinstance(expr, str) or "=" not in expr:
        raise ValueError("expected PATH=VALUE, e.g. elements[3].outer_diameter=0.06")
    text, value = expr.split("=", 1)
    text = text.strip()
    path: list = []
    pos = 0
    while pos < len(text):
        if text[pos] == "[":
            m = _INDEX.match(text, pos)
            if m is None:
                bad = _NEG_INDEX.match(text, pos)
                why = "negative indices are not supported" if bad else "expected [<index>]"
                raise ValueError(f"bad path {text!r} at character {pos + 1}: {why}")
            path.append(int(m.group(1)))
        else:
            if path:
                if text[pos] != ".":
                    raise ValueError(f"bad path {text!r} at character {pos + 1}: expected '.' "
                                     "or '['")
                pos += 1
            m = _KEY.match(text, pos)
            if m is None:
                raise ValueError(f"bad path {text!r} at character {pos + 1}: expected a key")
            path.append(m.group(1).strip())
        pos = m.end()
    if not path:
        raise ValueError("empty path before '='")
    return tuple(path), value.strip()


def _count(n: int, key) -> str:
    if isinstance(key, str) and key.endswith("s") and len(key) > 1:
        return f"{n} {key if n != 1 else key[:-1]}"
    return f"{n} {'entries' if n != 1 else 'entry'}"


#: optional top-level sections (mappings) that ``--set SECTION.key=value`` creates when the
#: model has none (``--set analysis.harmonics=5`` on a model without ``analysis:``)
CREATED_SECTIONS = ("analysis",)


def _apply_one(tree: Any, path: tuple, value: Any) -> str | None:
    """Set ``value`` at ``path`` in ``tree``; the reason if the path does not fit the tree."""
    node = tree
    for depth, comp in enumerate(path):
        prefix = format_path(path[:depth]) or "the model"
        last = depth == len(path) - 1
        if isinstance(comp, int):
            if isinstance(node, dict):
                return f"{prefix} is a mapping, not a list (keys: {', '.join(map(str, node))})"
            if not isinstance(node, list):
                return f"{prefix} is {describe(node)}, not a list"
            if comp >= len(node):
                return (f"index {comp} out of range "
                        f"({_count(len(node), path[depth - 1] if depth else None)})")
        else:
            if isinstance(node, list):
                return f"{prefix} is a list: give an index, e.g. {format_path(path[:depth])}[0]"
            if not isinstance(node, dict):
                return f"{prefix} is {describe(node)}, it has no key {comp!r}"
            if comp not in node and not last and depth == 0 and comp in CREATED_SECTIONS:
                node[comp] = {}
            if comp not in node and not last:
                close = difflib.get_close_matches(comp, [str(k) for k in node], n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                keys = ", ".join(map(str, node)) or "none"
                return f"no key {comp!r} in {prefix}{hint}; it has: {keys}"
        if last:
            node[comp] = value
        else:
            node = node[comp]
    return None


def apply_overrides(tree: Any, overrides: Iterable[str], locator: Locator | None = None) -> Any:
    """Apply ``PATH=VALUE`` overrides to a plain model tree, in place, and return it.

    All overrides are checked first: on any bad path or value a :class:`ModelError` naming the
    override is raised and ``tree`` is left unchanged. With a ``locator``, the overridden values
    are located at ``--set <expr>`` for later error messages.

    Examples
    --------
    >>> apply_overrides({"materials": {"steel": {"E": 1.0}}}, ["materials.steel.E=200e9"])
    {'materials': {'steel': {'E': 200000000000.0}}}
    """
    overrides = list(overrides or [])
    parsed, problems = [], []
    trial = copy.deepcopy(tree)
    for expr in overrides:
        label = f"--set {expr}"
        try:
            path, text = parse_override(expr)
        except ValueError as exc:
            problems.append(LocatedProblem(str(exc), file=label))
            continue
        value, value_problems = parse_value(text, label)
        if value_problems:
            problems.extend(value_problems)
            continue
        why = _apply_one(trial, path, value) if isinstance(trial, (dict, list)) else \
            "the model is empty"
        if why is not None:
            problems.append(LocatedProblem(why, file=f"--set {expr.split('=', 1)[0].strip()}"))
            continue
        parsed.append((path, value, label))
    if problems:
        raise ModelError(problems)
    for path, value, label in parsed:
        _apply_one(tree, path, copy.deepcopy(value))
        if locator is not None:
            locator.set_label(path, label)
    return tree


__all__ = ["apply_overrides", "parse_override"]
