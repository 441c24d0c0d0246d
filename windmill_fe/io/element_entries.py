"""The ``elements:`` section of a YAML model: entries validated against their registered class's
schema, ``chain:`` / ``cells:`` entries expanded into one element per node pair or mesh cell,
names made unique, elements built and their own checks run once node coordinates are known."""
from __future__ import annotations

import numpy as np

from windmill_fe import registry
from windmill_fe.element import COMMON_FIELDS, AssemblyContext, Field
from windmill_fe.io.schema import CELLS_FIELDS, CHAIN_FIELDS, EXPANSIONS
from windmill_fe.io.units import describe
from windmill_fe.io.values import MAX_COUNT, ValueReader
from windmill_fe.io.wording import did_you_mean, id_ranges, with_article
from windmill_fe.io.yamlnodes import INVALID, format_path


def _copy_value(v):
    """Copy lists (nested) so that elements of one expanded entry share no mutable state."""
    return [_copy_value(x) for x in v] if isinstance(v, list) else v


class ElementSectionReader(ValueReader):
    """Reads ``elements:`` into ``self.model.elements``.

    Besides :class:`~windmill_fe.io.values.ValueReader`'s attributes it uses ``meshes`` (mesh
    file -> (first node id, mesh) of the meshes imported under ``nodes:``), ``bad_meshes``,
    ``spools_ok`` / ``bad_spools`` and fills ``built`` (element, path, entry, expanded)."""

    def elements(self, path, value) -> None:
        if not isinstance(value, list):
            self.error(path, f"expected a list of element entries, found {describe(value)}")
            return
        pending = []
        for i, entry in enumerate(value):
            p = path + (i,)
            with self.guard(p):
                pending.extend(self.element_entry(p, i, entry))
        self.build_elements(pending)

    def element_entry(self, p, i: int, entry) -> list[tuple]:
        """Validate one entry; a list of (cls, params, name, explicit, spool, group, path,
        entry, expanded) to build, one per generated element.

        Names: the given ``name`` (``name_k`` for the k-th element of a chain/cells entry),
        else ``type_i`` (``type_i_k``) with ``i`` the entry's index in ``elements``."""
        if entry is INVALID:
            return []
        if not isinstance(entry, dict):
            self.error(p, f"expected an element mapping with a type: key, found "
                          f"{describe(entry)}")
            return []
        avail = registry.available()
        if "type" not in entry:
            self.error(p, f"missing required key 'type' (registered element types: "
                          f"{', '.join(avail)})")
            return []
        t = entry["type"]
        if t is INVALID:
            return []
        if not isinstance(t, str):
            self.error(p + ("type",), f"expected an element type name, found {describe(t)}; "
                                      f"registered types: {', '.join(avail)}")
            return []
        try:
            cls = registry.get(t)
        except KeyError as exc:
            msg = str(exc.args[0]) if exc.args else ""
            if t in avail or "failed to load" in msg:
                self.error(p + ("type",), msg)
            else:
                self.error(p + ("type",), f"unknown element type {t!r}{did_you_mean(t, avail)}; "
                                          f"available: {', '.join(avail)}")
            return []
        schema = {**dict(getattr(cls, "fields", {}) or {}), **COMMON_FIELDS}
        node_field = schema.get("nodes")
        supported = []
        if node_field is not None and node_field.kind == "nodes":
            if node_field.length == 2:
                supported.append("chain")
            supported.append("cells")
        what = f"{with_article(t)} element"
        broken = False
        exp = [k for k in EXPANSIONS if k in entry]
        for k in exp:
            if k not in supported:
                need = "a two-node" if k == "chain" else "a"
                self.error(p + (k,), f"{k}: is only for element types with {need} 'nodes' key "
                                     f"(a list of node ids); {t} has none", at_key=True)
                broken = True
        if any(k not in schema and k not in EXPANSIONS for k in entry):
            broken = True  # a misspelt key: cross-checks would only report its absence
        if len(exp) > 1 or (exp and "nodes" in entry):
            given = [k for k in ("nodes",) + EXPANSIONS if k in entry]
            self.error(p, f"give only one of nodes, chain, cells (found {', '.join(given)})")
            broken = True
        conv = self.fields(p, entry, schema, what, extra=exp,
                           not_required=("nodes",) if exp else ())
        if conv is None:
            return []
        node_lists: list = [None]
        if exp and not broken:
            k = exp[0]
            node_lists = self.chain(p + (k,), entry[k]) if k == "chain" else \
                self.cells(p + (k,), entry[k], node_field)
        spool = conv.get("spool")
        if isinstance(spool, str):
            conv["spool"] = self.spool_ref(p + ("spool",), spool)
        if broken or node_lists is INVALID or INVALID in conv.values():
            return []
        params = {k: v for k, v in conv.items() if k not in COMMON_FIELDS}
        name = conv.get("name")
        out, seen = [], set()
        shared = len(node_lists) > 1  # one entry, several elements: no shared lists
        for sub, nodes in enumerate(node_lists):
            ps = {k: _copy_value(v) for k, v in params.items()} if shared else dict(params)
            if nodes is not None:
                ps["nodes"] = list(nodes)
            issues = self.cross_check(cls, ps)
            for key, msg in issues:
                if (key, msg) not in seen:
                    seen.add((key, msg))
                    self.error(self.key_path(p, entry, key), msg)
            if issues:
                continue
            expanded = nodes is not None
            if name is not None:
                el_name, explicit = (f"{name}_{sub}" if expanded else name), True
            else:
                el_name, explicit = (f"{t}_{i}_{sub}" if expanded else f"{t}_{i}"), False
            out.append((cls, ps, el_name, explicit, conv["spool"], conv.get("group"), p, entry,
                        expanded))
        return out

    @staticmethod
    def key_path(p, entry, key) -> tuple:
        """Path of ``key`` of an entry; an expanded entry's nodes are at its chain/cells."""
        if key == "nodes" and "nodes" not in entry:
            for k in EXPANSIONS:
                if k in entry:
                    return p + (k,)
        return p + (key,) if key else p

    def cross_check(self, cls, params) -> list[tuple[str, str]]:
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                issues = cls.cross_check(params) or []
            return [(str(k) if k is not None else "", str(m)) for k, m in issues]
        except ArithmeticError as exc:  # an input value overflows the element's checks
            return [("", f"its values are out of the numeric range ({type(exc).__name__} in "
                         f"{cls.__name__}.cross_check: {exc})")]
        except Exception as exc:
            raise RuntimeError(f"{cls.__name__}.cross_check failed: {type(exc).__name__}: "
                               f"{exc}") from exc

    def spool_ref(self, path, name: str):
        if not self.spools_ok or name in self.bad_spools:
            return INVALID
        if name not in self.model.spools:
            self.undefined_name(path, "spool", name, list(self.model.spools))
            return INVALID
        return name

    def chain(self, p, value):
        """Consecutive node pairs of ``chain: {first, last}`` or ``chain: [ids]``."""
        if isinstance(value, dict):
            conv = self.fields(p, value, CHAIN_FIELDS, "a chain: {first, last}")
            if INVALID in conv.values():
                return INVALID
            first, last = conv["first"], conv["last"]
            if first == last:
                self.error(p, f"a chain needs first != last, found {first} twice")
                return INVALID
            if abs(last - first) + 1 > MAX_COUNT:
                self.error(p, f"a chain of at most {MAX_COUNT} nodes (the limit of generated "
                              f"elements), found {abs(last - first) + 1} from {first} to {last}")
                return INVALID
            step = 1 if last > first else -1
            ids = list(range(first, last + step, step))
            missing = [n for n in ids if n not in self.model.nodes]
            if self.nodes_ok and missing:
                self.error(p, f"chain from node {first} to {last}: node"
                              f"{'s' * (len(missing) > 1)} {id_ranges(missing)} not defined")
                return INVALID
        elif isinstance(value, list):
            if len(value) < 2:
                self.error(p, f"expected a list of at least 2 node ids, found {describe(value)}")
                return INVALID
            ids = [self.node_id(p + (j,), v) for j, v in enumerate(value)]
            if any(n is INVALID for n in ids):
                return INVALID
        else:
            self.error(p, f"expected {{first: <id>, last: <id>}} or a list of node ids, found "
                          f"{describe(value)}")
            return INVALID
        return list(zip(ids[:-1], ids[1:]))

    def cells(self, p, value, node_field: Field):
        """Node tuples of the cells of a mesh imported under nodes:."""
        conv = self.fields(p, value, CELLS_FIELDS, "cells: {file, cell_type, cell_set}")
        if conv is None or INVALID in conv.values():
            return INVALID
        file = self.resolve(conv["file"])
        if file in self.bad_meshes:
            return INVALID
        if file not in self.meshes:
            if self.nodes_ok:
                self.error(p + ("file",), f"mesh file {conv['file']!r} is not imported under "
                           f"nodes: (add '- mesh: {{file: {conv['file']}, first_id: ...}}' "
                           "there)")
            return INVALID
        first, mesh = self.meshes[file]
        ctype = conv["cell_type"]
        if ctype not in mesh.cells:
            have = list(mesh.cells)
            self.error(p + ("cell_type",), f"no {ctype!r} cells in {conv['file']!r}"
                       f"{did_you_mean(ctype, have)}; it has: {', '.join(have) or 'no cells'}")
            return INVALID
        data = mesh.cells[ctype]
        cset = conv.get("cell_set")
        if cset is not None:
            if cset not in mesh.cell_sets:
                have = list(mesh.cell_sets)
                self.error(p + ("cell_set",), f"no cell set {cset!r} in {conv['file']!r}"
                           f"{did_you_mean(cset, have)}; it has: "
                           f"{', '.join(have) or 'no cell sets'}")
                return INVALID
            rows = mesh.cell_sets[cset].get(ctype)
            if rows is None or not rows.size:
                kinds = ", ".join(mesh.cell_sets[cset]) or "none"
                self.error(p + ("cell_set",), f"cell set {cset!r} of {conv['file']!r} has no "
                           f"{ctype!r} cells (it has: {kinds})")
                return INVALID
            if rows.min() < 0 or rows.max() >= len(data):
                self.error(p + ("cell_set",), f"cell set {cset!r} of {conv['file']!r} refers "
                           f"to {ctype!r} cell {int(rows.max())}, the mesh has {len(data)}")
                return INVALID
            data = data[rows]
        if node_field.length is not None and data.shape[1] != node_field.length:
            self.error(p + ("cell_type",), f"{ctype!r} cells have {data.shape[1]} nodes; this "
                       f"element type connects {node_field.length}")
            return INVALID
        bad = (data < 0) | (data >= len(mesh.points))
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            self.error(p + ("file",), f"mesh file {conv['file']!r}: {ctype!r} cell {row} "
                       f"refers to point {int(data[bad][0])}, the mesh has points 0 .. "
                       f"{len(mesh.points) - 1}")
            return INVALID
        return [tuple(int(first + c) for c in row) for row in data]

    def build_elements(self, pending: list[tuple]) -> None:
        explicit: dict[str, tuple] = {}
        for cls, ps, name, is_explicit, spool, group, p, entry, expanded in pending:
            if is_explicit:
                if name in explicit:
                    other = explicit[name]
                    self.error(p + ("name",), f"duplicate element name {name!r}: also used by "
                               f"{format_path(other)} at {self.where(other + ('name',))}")
                    continue
                explicit[name] = p
        taken = set(explicit)
        for cls, ps, name, is_explicit, spool, group, p, entry, expanded in pending:
            if not is_explicit:
                base, k = name, 1
                while name in taken:
                    name, k = f"{base}.{k}", k + 1
            elif explicit.get(name) != p:
                continue  # a reported duplicate
            taken.add(name)
            with self.guard(p):
                try:
                    el = cls(ps, name=name, spool=spool, group=group)
                except Exception as exc:
                    self.error(p, f"cannot build the {cls.type_name or cls.__name__} element: "
                                  f"{type(exc).__name__}: {exc}")
                    continue
                el.yaml_path = format_path(p)  # lets later stages locate their problems
                self.model.elements.append(el)
                self.built.append((el, p, entry, expanded))

    def check_elements(self) -> None:
        """Each element's own checks, once node coordinates are known."""
        if not self.nodes_ok or not self.built:
            return
        ctx = AssemblyContext(coords=self.model.coords, spool_ratio=self.model.spool_ratio,
                              speed=self.model.reference_speed)
        for el, p, entry, expanded in self.built:
            with self.guard(p):
                try:
                    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                        issues = list(el.check(ctx) or [])
                except ArithmeticError as exc:  # an input value overflows the element's checks
                    prefix = f"element {el.name!r}: " if expanded else ""
                    self.error(p, f"{prefix}its values are out of the numeric range "
                                  f"({type(exc).__name__} in {type(el).__name__}.check: {exc}); "
                                  "check the magnitudes of its sizes, coordinates and "
                                  "coefficients")
                    continue
                except Exception as exc:
                    raise RuntimeError(f"{type(el).__name__}.check failed: "
                                       f"{type(exc).__name__}: {exc}") from exc
                for key, msg in issues:
                    prefix = f"element {el.name!r}: " if expanded else ""
                    self.error(self.key_path(p, entry, key), prefix + str(msg))
