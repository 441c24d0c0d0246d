"""Typed, located values for the YAML loader: numbers with units and checks, node ids, DOF names,
materials and element fields validated against their :class:`~windmill_fe.element.Field` schema.
Every problem is collected with its file location (:class:`ValueReader`); the section logic lives in
:mod:`.reader` and :mod:`.element_entries`.
"""
from __future__ import annotations

import copy
import difflib
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterable

from windmill_fe.element import Field
from windmill_fe.errors import ModelError, Problem
from windmill_fe.model import DOF_NAMES
from windmill_fe.io.units import UnitError, describe, to_si
from windmill_fe.io.wording import did_you_mean, id_ranges, with_article
from windmill_fe.io.yamlnodes import INVALID, Locator

#: node ids are integers 0 .. MAX_NODE_ID: exact in float64 (result files, exports) and far
#: from the int64 overflow of the DOF keys node * 8 + code
MAX_NODE_ID = 2**53 - 1
#: the largest count a YAML model may ask for (a counted or positive integer key such as a
#: line's ``count``, a chain's length, ``points``, ``blades``, ``modes``): generators are refused
#: beyond it before anything is allocated
MAX_COUNT = 1_000_000


class ValueReader:
    """Conversion and validation of single values, collecting located problems.

    Subclasses set ``loc`` (a :class:`~.yamlnodes.Locator`), ``problems`` (a list),
    ``current`` (the path being read) and the ``*_ok`` / ``bad_*`` flags used by the node and
    material look-ups."""

    loc: Locator
    problems: list[Problem]

    # --- reporting ----------------------------------------------------------------------
    def error(self, path: tuple, message: str, at_key: bool = False) -> None:
        self.problems.append(self.loc.problem(path, message, at_key))

    def where(self, path: tuple) -> str:
        """``file:line:col`` of ``path`` as text."""
        loc = self.loc.value(path)
        if loc.line is None:
            return loc.file
        return f"{loc.file}:{loc.line}:{loc.column}"

    def resolve(self, name: str) -> Path:
        """A file named in the model: ``~`` expanded, relative to ``base_dir`` (the model's
        directory), resolved."""
        path = Path(name).expanduser()
        return (path if path.is_absolute() else self.base_dir / path).resolve()

    @contextmanager
    def guard(self, path: tuple):
        """Turn an unexpected exception while reading ``path`` into a located problem."""
        outer, self.current = self.current, tuple(path)
        try:
            yield
        except ModelError as exc:
            self.problems.extend(exc.problems)
        except Exception as exc:  # a bug, or an element class raising on odd input
            self.error(path, f"internal error while reading this entry: "
                             f"{type(exc).__name__}: {exc}")
        finally:
            self.current = outer

    def unknown_key(self, path: tuple, key, allowed: Iterable[str], what: str) -> None:
        allowed = list(allowed)
        self.error(path + (key,), f"unknown key {key!r}{did_you_mean(key, allowed)}; {what} "
                   f"takes: {', '.join(allowed)}", at_key=True)

    # --- scalar kinds -------------------------------------------------------------------
    def number(self, path, value, unit=None, check=None):
        """An SI float, or INVALID (reported)."""
        if value is INVALID:
            return INVALID
        try:
            x = to_si(value, unit)
        except UnitError as exc:
            self.error(path, str(exc))
            return INVALID
        if check and not self.signed(path, x, check, "number", value):
            return INVALID
        return x

    def integer(self, path, value, check=None):
        if value is INVALID:
            return INVALID
        if isinstance(value, bool) or not isinstance(value, int):
            self.error(path, f"expected an integer, found {describe(value)}")
            return INVALID
        if check and not self.signed(path, value, check, "integer", value):
            return INVALID
        if check in ("positive", "nonnegative", "count") and value > MAX_COUNT:
            self.error(path, f"expected at most {MAX_COUNT} (the limit of counts in a model), "
                             f"found {value}")
            return INVALID
        return value

    def signed(self, path, x, check, noun: str, value) -> bool:
        """False (reported) if ``x`` breaks ``check`` ('positive' or 'nonnegative'; other
        checks pass); ``noun`` names the kind of value, ``value`` is the one found in the file."""
        if check == "positive" and not x > 0:
            self.error(path, f"expected a positive {noun}, found {describe(value)}")
            return False
        if check == "nonnegative" and not x >= 0:
            self.error(path, f"expected {with_article(noun)} >= 0, found {describe(value)}")
            return False
        return True

    def undefined_name(self, path, what: str, name: str, known: list) -> None:
        """Report ``name`` (of a ``what``: 'material', 'spool') missing from the ``known`` ones
        of its section ``<what>s:``."""
        if known:
            self.error(path, f"{what} {name!r} is not defined{did_you_mean(name, known)}; "
                             f"defined {what}s: {', '.join(known)}")
        else:
            self.error(path, f"{what} {name!r} is not defined (the model has no {what}s: "
                             "section)")

    def node_ids_in_range(self, path, first: int, n: int = 1) -> bool:
        """True if node ids first .. first + n - 1 are within 0 .. MAX_NODE_ID (else reported)."""
        if first < 0 or first + n - 1 > MAX_NODE_ID:
            what = f"node id {first}" if n == 1 else f"node ids {first} .. {first + n - 1}"
            self.error(path, f"{what} out of range: node ids are integers from 0 to 2**53 - 1 "
                             f"= {MAX_NODE_ID}")
            return False
        return True

    def string(self, path, value, what="a string"):
        if value is INVALID:
            return INVALID
        if not isinstance(value, str):
            self.error(path, f"expected {what}, found {describe(value)}")
            return INVALID
        return value

    def node_id(self, path, value):
        """A defined node id (existence checked only when every node entry was valid)."""
        nid = self.integer(path, value)
        if nid is INVALID:
            return INVALID
        if self.nodes_ok and nid not in self.model.nodes:
            self.error(path, f"node {nid} is not defined (defined nodes: "
                             f"{id_ranges(self.model.nodes)})")
            return INVALID
        return nid

    def items(self, path, value, length, what):
        """``value`` as a list (of ``length`` items if given), or INVALID."""
        if value is INVALID:
            return INVALID
        if not isinstance(value, list):
            n = f"{length} " if length else ""
            self.error(path, f"expected a list of {n}{what}, found {describe(value)}")
            return INVALID
        if length is not None and len(value) != length:
            self.error(path, f"expected a list of {length} {what}, found {describe(value)}")
            return INVALID
        return value

    def dof_names(self, path, value, length=None):
        lst = self.items(path, value, length, "DOF names (ux, uy, uz, rx, ry, rz)")
        if lst is INVALID:
            return INVALID
        out = []
        for j, d in enumerate(lst):
            if not isinstance(d, str) or d not in DOF_NAMES:
                hint = did_you_mean(d, DOF_NAMES) if isinstance(d, str) else ""
                self.error(path + (j,), f"expected a DOF name ({', '.join(DOF_NAMES)}), found "
                           f"{describe(d)}{hint}")
                return INVALID
            if d in out:
                self.error(path + (j,), f"DOF {d!r} is listed twice")
                return INVALID
            out.append(d)
        return out

    def material(self, path, value):
        name = self.string(path, value, "a material name")
        if name is INVALID or not self.materials_ok or name in self.bad_materials:
            return INVALID
        if name not in self.model.materials:
            self.undefined_name(path, "material", name, list(self.model.materials))
            return INVALID
        return self.model.materials[name]

    def convert(self, path: tuple, f: Field, value):
        """``value`` of a key of kind ``f.kind`` converted (SI floats, ids, Material)."""
        kind = f.kind
        if value is INVALID:
            return INVALID
        if kind == "float":
            return self.number(path, value, f.unit, f.check)
        if kind == "int":
            return self.integer(path, value, f.check)
        if kind == "bool":
            if not isinstance(value, bool):
                self.error(path, f"expected true or false, found {describe(value)}")
                return INVALID
            return value
        if kind == "str":
            return self.string(path, value)
        if kind == "choice":
            s = self.string(path, value, f"one of {', '.join(f.choices)}")
            if s is not INVALID and s not in f.choices:
                self.error(path, f"expected one of {', '.join(f.choices)}, found "
                                 f"{describe(s)}{did_you_mean(s, f.choices)}")
                return INVALID
            return s
        if kind == "node":
            return self.node_id(path, value)
        if kind == "nodes":
            lst = self.items(path, value, f.length, "node ids")
            if lst is INVALID:
                return INVALID
            ids = [self.node_id(path + (j,), v) for j, v in enumerate(lst)]
            return INVALID if INVALID in ids else ids
        if kind == "material":
            return self.material(path, value)
        if kind == "floats":
            return self.floats(path, value, f.length, f.unit, f.check)
        if kind == "table":
            rows = self.items(path, value, None, "rows")
            if rows is INVALID:
                return INVALID
            out = [self.floats(path + (j,), r, f.length, f.unit, f.check, "numbers (a row)")
                   for j, r in enumerate(rows)]
            return INVALID if INVALID in out else out
        if kind == "dofs":
            return self.dof_names(path, value, f.length)
        if kind == "mapping":
            if not isinstance(value, dict):
                self.error(path, f"expected a mapping of names to numbers, found "
                                 f"{describe(value)}")
                return INVALID
            out = {}
            for k, v in value.items():
                out[str(k)] = self.number(path + (k,), v, f.unit, f.check)
            return INVALID if INVALID in out.values() else out
        if kind == "coef":
            if isinstance(value, list):
                return self.floats(path, value, f.length, f.unit, f.check)
            return self.number(path, value, f.unit, f.check)
        raise TypeError(f"schema key of unknown kind {kind!r} (known: float, int, bool, str, "
                        "choice, node, nodes, material, floats, table, dofs, mapping, coef)")

    def floats(self, path, value, length, unit=None, check=None, what="numbers"):
        lst = self.items(path, value, length, what)
        if lst is INVALID:
            return INVALID
        out = [self.number(path + (j,), v, unit, check) for j, v in enumerate(lst)]
        return INVALID if INVALID in out else out

    def fields(self, path: tuple, entry, schema: dict[str, Field], what: str,
               extra: Iterable[str] = (), not_required: Iterable[str] = ()):
        """Validate a mapping against ``schema``: unknown keys, required keys, conversion,
        defaults. Returns {key: value or INVALID} or None if ``entry`` is not a mapping."""
        if entry is INVALID:
            return None
        if not isinstance(entry, dict):
            self.error(path, f"expected a mapping ({what}), found {describe(entry)}")
            return None
        allowed = list(schema) + [k for k in extra if k not in schema]
        suggested = set()  # keys an unknown key probably means: not reported missing again
        for key in entry:
            if key not in allowed:
                self.unknown_key(path, key, allowed, what)
                suggested.update(difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6))
        out: dict[str, Any] = {}
        for key, f in schema.items():
            value = entry.get(key)
            if value is INVALID:
                out[key] = INVALID
            elif value is None:
                if f.required and key not in not_required:
                    if key in entry:
                        self.error(path + (key,), f"key {key!r} needs a value ({what})")
                    elif key not in suggested:
                        self.error(path, f"missing required key {key!r} ({what})")
                    out[key] = INVALID
                else:
                    d = f.default
                    out[key] = copy.deepcopy(d) if isinstance(d, (list, dict)) else d
            else:
                out[key] = self.convert(path + (key,), f, value)
        return out
