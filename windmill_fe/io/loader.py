"""YAML model file -> :class:`~windmill_fe.model.Model`, with located errors.

The document (see ``docs/model-format.md``) is composed into plain values with a path -> location
lookup (:mod:`.yamlnodes`), overrides are applied (:mod:`.overrides`), then every section is
validated against its schema. Element entries are validated against their class's ``fields``
plus :data:`~windmill_fe.element.COMMON_FIELDS`. All problems are collected and raised together
as one :class:`~windmill_fe.errors.ModelError`; values depending on a broken one are skipped
rather than reported again.
"""
from __future__ import annotations

import difflib
import gc
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from windmill_fe import registry
from windmill_fe.element import COMMON_FIELDS, AssemblyContext, Field
from windmill_fe.errors import ModelError, Problem
from windmill_fe.model import (DOF_NAMES, Material, ModalDamping, ModalRatio, Model, NodalForce, Node,
                     Output, Spool, Unbalance)
from windmill_fe.io.mesh import MeshError, read_mesh
from windmill_fe.io.overrides import apply_overrides, parse_override
from windmill_fe.io.units import describe
from windmill_fe.io.values import MAX_COUNT, ValueReader, _a, _hint, _ranges
from windmill_fe.io.yamlnodes import INVALID, LocatedProblem, Locator, compose_located, format_path

TOP_KEYS = ("name", "description", "reference_speed", "speed_range", "materials", "nodes",
            "spools", "elements", "constraints", "excitation", "outputs", "analysis",
            "modal_damping")
REQUIRED_TOP = ("nodes", "elements")

MATERIAL_FIELDS = {
    "E": Field("float", required=True, check="positive", doc="Young's modulus [Pa]"),
    "rho": Field("float", required=True, check="nonnegative", doc="density [kg/m^3]"),
    "nu": Field("float", doc="Poisson's ratio"),
    "G": Field("float", check="positive", doc="shear modulus [Pa]"),
}
SPOOL_FIELDS = {"speed_ratio": Field("float", default=1.0, doc="speed / reference speed")}
NODE_FIELDS = {
    "id": Field("int", required=True),
    "x": Field("float", required=True, unit="length"),
    "y": Field("float", default=0.0, unit="length"),
    "z": Field("float", default=0.0, unit="length"),
}
LINE_FIELDS = {
    "first_id": Field("int", required=True),
    "count": Field("int", required=True),
    "start": Field("floats", required=True, unit="length", length=3),
    "end": Field("floats", required=True, unit="length", length=3),
}
MESH_FIELDS = {"file": Field("str", required=True), "first_id": Field("int", required=True)}
CHAIN_FIELDS = {"first": Field("int", required=True), "last": Field("int", required=True)}
CELLS_FIELDS = {"file": Field("str", required=True), "cell_type": Field("str", required=True),
               "cell_set": Field("str", doc="only the cells of this named set (a Gmsh physical "
                                 "group)")}
CONSTRAINT_FIELDS = {"node": Field("node"), "nodes": Field("nodes")}
EXCITATION_KEYS = ("unbalance", "forces", "gravity")
UNBALANCE_FIELDS = {
    "node": Field("node", required=True),
    "spool": Field("str"),
    "me": Field("float", required=True, check="nonnegative", doc="m e [kg m]"),
    "phase": Field("float", unit="angle", default=0.0),
}
FORCE_FIELDS = {
    "node": Field("node", required=True),
    "dof": Field("choice", required=True, choices=DOF_NAMES),
    "value": Field("float", required=True),
}
OUTPUT_FIELDS = {"node": Field("node", required=True),
                 "dofs": Field("dofs", default=["uy", "uz"])}
ANALYSIS_FIELDS = {
    "modes": Field("int", check="positive", doc="number of modes"),
    "speeds": Field("floats", unit="speed", check="nonnegative", doc="speeds [rad/s]"),
    "frequencies": Field("floats", unit="frequency", check="nonnegative",
                         doc="excitation frequencies [rad/s]"),
}
MODAL_DAMPING_FIELDS = {
    "default": Field("float", check="nonnegative",
                     doc="damping ratio of the other flexible modes among the lowest `modes`"),
    "modes": Field("int", check="positive", doc="number of lowest flexible mode clusters "
                   "`default` covers"),
}
MODAL_RATIO_FIELDS = {
    "frequency": Field("float", unit="frequency", check="positive",
                       doc="undamped frequency the entry is matched to (nearest cluster)"),
    "mode": Field("int", check="positive", doc="1-based index of the flexible mode cluster"),
    "ratio": Field("float", required=True, check="nonnegative", doc="damping ratio ζ"),
}
_OUTPUT_PAIRS = (("uy", "uz"), ("ry", "rz"))
_EXPANSIONS = ("chain", "cells")


def _copy_value(v):
    """Copy lists (nested) so that elements of one expanded entry share no mutable state."""
    return [_copy_value(x) for x in v] if isinstance(v, list) else v


class _Reader(ValueReader):
    """Validates a plain model tree section by section, filling a :class:`Model`."""

    def __init__(self, tree: Any, locator: Locator, base_dir: Path):
        self.tree = tree
        self.loc = locator
        self.base_dir = base_dir
        self.problems: list[Problem] = []
        self.model = Model()
        self.current: tuple = ()
        self.nodes_ok = True  # node ids are all known: existence checks are meaningful
        self.node_where: dict[int, tuple] = {}
        self.materials_ok = True
        self.bad_materials: set = set()
        self.spools_ok = True
        self.bad_spools: set = set()
        self.meshes: dict[Path, tuple[int, Any]] = {}
        self.bad_meshes: set[Path] = set()
        self.built: list[tuple] = []  # (element, path, entry, expanded)

    # --- sections -----------------------------------------------------------------------
    def read(self) -> None:
        tree = self.tree
        if tree is None:
            self.error((), "the model is empty: expected a mapping with at least nodes: and "
                           "elements:")
            return
        if not isinstance(tree, dict):
            self.error((), f"expected a mapping of model keys ({', '.join(TOP_KEYS)}), found "
                           f"{describe(tree)}")
            return
        suggested = set()
        for key in tree:
            if key not in TOP_KEYS:
                self.unknown_key((), key, TOP_KEYS, "a model")
                suggested.update(difflib.get_close_matches(str(key), TOP_KEYS, n=1))
        for key in suggested:  # probably a misspelt section: skip checks that need it
            if key not in tree:
                self.flag_broken(key)
        for key in REQUIRED_TOP:
            if key not in tree:
                self.flag_broken(key)
                if key not in suggested:
                    self.error((), f"missing required key {key!r} (a model needs "
                                   f"{' and '.join(REQUIRED_TOP)})")
        with self.guard(()):
            self.scalars(tree)
        for key, reader in (("materials", self.materials), ("spools", self.spools),
                            ("nodes", self.nodes), ("elements", self.elements),
                            ("constraints", self.constraints), ("excitation", self.excitation),
                            ("outputs", self.outputs), ("analysis", self.analysis),
                            ("modal_damping", self.modal_damping)):
            value = tree.get(key)
            if value is INVALID:
                self.flag_broken(key)
            elif value is not None:
                with self.guard((key,)):
                    try:
                        reader((key,), value)
                    except Exception:
                        self.flag_broken(key)
                        raise
            elif key == "nodes" and key in tree:
                self.error((key,), "nodes: is empty")
                self.flag_broken(key)
        with self.guard(("elements",)):
            self.check_elements()

    def flag_broken(self, key: str) -> None:
        """A whole section is unusable: skip the checks that depend on it."""
        if key == "nodes":
            self.nodes_ok = False
        elif key == "materials":
            self.materials_ok = False
        elif key == "spools":
            self.spools_ok = False

    def scalars(self, tree: dict) -> None:
        m = self.model
        for key in ("name", "description"):
            if tree.get(key) is not None:
                v = self.string((key,), tree[key])
                if key == "name" and v is not INVALID:
                    m.name = v
        if tree.get("reference_speed") is not None:
            v = self.number(("reference_speed",), tree["reference_speed"], "speed",
                            "nonnegative")
            if v is not INVALID:
                m.reference_speed = v
        if tree.get("speed_range") is not None:
            v = self.floats(("speed_range",), tree["speed_range"], 2, "speed", "nonnegative",
                            "speeds [low, high]")
            if v is not INVALID:
                if not v[0] < v[1]:
                    raw = ", ".join(map(str, tree["speed_range"]))
                    self.error(("speed_range",), f"expected [low, high] with low < high, found "
                                                 f"[{raw}]")
                else:
                    m.speed_range = (v[0], v[1])

    def named_entries(self, path, value, what):
        """A mapping of name -> entry; yields (name, entry) pairs with string names."""
        if not isinstance(value, dict):
            self.error(path, f"expected a mapping of {what} names to {what} entries, found "
                             f"{describe(value)}")
            self.flag_broken(path[0])
            return
        for name, entry in value.items():
            if not isinstance(name, str):
                self.error(path + (name,), f"{what} names must be strings, found "
                           f"{describe(name)}", at_key=True)
                continue
            yield name, entry

    def materials(self, path, value) -> None:
        for name, entry in self.named_entries(path, value, "material"):
            p = path + (name,)
            self.bad_materials.add(name)  # until proven good
            with self.guard(p):
                conv = self.fields(p, entry, MATERIAL_FIELDS, f"material {name!r}")
                if conv is None or INVALID in conv.values():
                    continue
                if conv["nu"] is None and conv["G"] is None:
                    self.error(p, f"material {name!r} needs nu or G (or both)")
                    continue
                nu = 0.3 if conv["nu"] is None else conv["nu"]
                if conv["G"] is None and not -1.0 < nu <= 0.5:
                    self.error(p + ("nu",), f"expected a Poisson's ratio in (-1, 0.5], found "
                                            f"{nu:g}")
                    continue
                self.model.materials[name] = Material(name, conv["E"], conv["rho"], nu,
                                                      G_given=conv["G"])
                self.bad_materials.discard(name)

    def spools(self, path, value) -> None:
        for name, entry in self.named_entries(path, value, "spool"):
            p = path + (name,)
            self.bad_spools.add(name)
            conv = self.fields(p, {} if entry is None else entry, SPOOL_FIELDS,
                               f"spool {name!r}")
            if conv is None or conv["speed_ratio"] is INVALID:
                continue
            self.model.spools[name] = Spool(name, conv["speed_ratio"])
            self.bad_spools.discard(name)

    # --- nodes --------------------------------------------------------------------------
    def nodes(self, path, value) -> None:
        if not isinstance(value, list):
            self.error(path, f"expected a list of node entries, found {describe(value)}")
            self.nodes_ok = False
            return
        for i, entry in enumerate(value):
            p = path + (i,)
            ok = False
            with self.guard(p):
                ok = self.node_entry(p, entry)
            if not ok:
                self.nodes_ok = False

    def node_entry(self, p, entry) -> bool:
        """One entry of nodes:; False if it is broken (node ids may be missing)."""
        forms = "{id, x, y, z}, {line: {...}} or {mesh: {...}}"
        if entry is INVALID:
            return False
        if not isinstance(entry, dict):
            self.error(p, f"expected a node entry {forms}, found {describe(entry)}")
            return False
        kinds = [k for k in ("line", "mesh") if k in entry]
        if kinds:
            others = [k for k in entry if k != kinds[0]]
            if others:
                self.error(p, f"a nodes entry is one of {forms}; found keys "
                              f"{', '.join(map(str, entry))}")
                return False
            sub = p + (kinds[0],)
            return self.line_nodes(sub, entry["line"]) if kinds[0] == "line" else \
                self.mesh_nodes(sub, entry["mesh"])
        conv = self.fields(p, entry, NODE_FIELDS, "a node entry",
                           extra=("line", "mesh"))
        if conv is None or INVALID in conv.values():
            return False
        if not self.node_ids_in_range(p + ("id",), conv["id"]):
            return False
        return self.add_nodes(p, [conv["id"]], [(conv["x"], conv["y"], conv["z"])])

    def line_nodes(self, p, value) -> bool:
        conv = self.fields(p, value, LINE_FIELDS, "a line of nodes")
        if conv is None or INVALID in conv.values():
            return False
        n = conv["count"]
        if n < 2:
            self.error(p + ("count",), f"expected a count >= 2, found {n}")
            return False
        if n > MAX_COUNT:
            self.error(p + ("count",), f"expected a count of at most {MAX_COUNT} nodes per line "
                       f"(the limit of generated nodes), found {n}; import large meshes from a "
                       "mesh file")
            return False
        if not self.node_ids_in_range(p + ("first_id",), conv["first_id"], n):
            return False
        xyz = np.linspace(conv["start"], conv["end"], n)
        return self.add_nodes(p, [conv["first_id"] + k for k in range(n)],
                              [tuple(float(c) for c in row) for row in xyz])

    def mesh_nodes(self, p, value) -> bool:
        conv = self.fields(p, value, MESH_FIELDS, "a mesh import")
        if conv is None or INVALID in conv.values():
            return False
        file = self.resolve(conv["file"])
        try:
            mesh = read_mesh(file)
        except MeshError as exc:
            self.error(p + ("file",), str(exc))
            self.bad_meshes.add(file)
            return False
        first = conv["first_id"]
        if not self.node_ids_in_range(p + ("first_id",), first, max(len(mesh.points), 1)):
            return False
        ok = self.add_nodes(p, [first + k for k in range(len(mesh.points))],
                            [tuple(float(c) for c in row) for row in mesh.points])
        if file in self.meshes:
            self.error(p + ("file",), f"mesh file {conv['file']!r} is imported twice")
            return False
        self.meshes[file] = (first, mesh)
        return ok

    def resolve(self, name: str) -> Path:
        path = Path(name).expanduser()
        return (path if path.is_absolute() else self.base_dir / path).resolve()

    def add_nodes(self, p, ids: list[int], coords: list[tuple]) -> bool:
        """Add nodes defined by the entry at ``p``; duplicates are reported with both places."""
        clashes: dict[tuple, list[int]] = {}
        for nid, xyz in zip(ids, coords):
            if nid in self.node_where:
                clashes.setdefault(self.node_where[nid], []).append(nid)
                continue
            self.node_where[nid] = p
            self.model.nodes[nid] = Node(int(nid), xyz)
        for other, dup in clashes.items():
            what = f"node id {dup[0]}" if len(dup) == 1 else f"node ids {_ranges(dup)}"
            self.error(p, f"duplicate {what}: already defined by {format_path(other)} at "
                          f"{self.where(other)}")
        return not clashes

    # --- elements -----------------------------------------------------------------------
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
                self.error(p + ("type",), f"unknown element type {t!r}{_hint(t, avail)}; "
                                          f"available: {', '.join(avail)}")
            return []
        schema = {**dict(getattr(cls, "fields", {}) or {}), **COMMON_FIELDS}
        node_field = schema.get("nodes")
        supported = []
        if node_field is not None and node_field.kind == "nodes":
            if node_field.length == 2:
                supported.append("chain")
            supported.append("cells")
        what = f"{_a(t)} element"
        broken = False
        exp = [k for k in _EXPANSIONS if k in entry]
        for k in exp:
            if k not in supported:
                need = "a two-node" if k == "chain" else "a"
                self.error(p + (k,), f"{k}: is only for element types with {need} 'nodes' key "
                                     f"(a list of node ids); {t} has none", at_key=True)
                broken = True
        if any(k not in schema and k not in _EXPANSIONS for k in entry):
            broken = True  # a misspelt key: cross-checks would only report its absence
        if len(exp) > 1 or (exp and "nodes" in entry):
            given = [k for k in ("nodes",) + _EXPANSIONS if k in entry]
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
            for k in _EXPANSIONS:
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
            known = list(self.model.spools)
            if known:
                self.error(path, f"spool {name!r} is not defined{_hint(name, known)}; "
                                 f"defined spools: {', '.join(known)}")
            else:
                self.error(path, f"spool {name!r} is not defined (the model has no spools: "
                                 "section)")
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
                              f"{'s' * (len(missing) > 1)} {_ranges(missing)} not defined")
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
                       f"{_hint(ctype, have)}; it has: {', '.join(have) or 'no cells'}")
            return INVALID
        data = mesh.cells[ctype]
        cset = conv.get("cell_set")
        if cset is not None:
            if cset not in mesh.cell_sets:
                have = list(mesh.cell_sets)
                self.error(p + ("cell_set",), f"no cell set {cset!r} in {conv['file']!r}"
                           f"{_hint(cset, have)}; it has: {', '.join(have) or 'no cell sets'}")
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

    # --- constraints, excitation, outputs, analysis ------------------------------------
    def constraints(self, path, value) -> None:
        if not isinstance(value, list):
            self.error(path, f"expected a list of constraints {{node or nodes, dofs}}, found "
                             f"{describe(value)}")
            return
        out = []
        for i, entry in enumerate(value):
            p = path + (i,)
            with self.guard(p):
                conv = self.fields(p, entry, CONSTRAINT_FIELDS, "a constraint: node or nodes, "
                                   "dofs", extra=("dofs",))
                if conv is None:
                    continue
                given = [k for k in ("node", "nodes") if entry.get(k) is not None]
                if len(given) != 1:
                    self.error(p, "a constraint needs exactly one of node, nodes (found "
                                  f"{' and '.join(given) or 'neither'})")
                    continue
                dofs = entry.get("dofs")
                if dofs is None:
                    self.error(p, "missing required key 'dofs' (all, or a list of DOF names)")
                    continue
                if dofs == "all":
                    dofs = list(DOF_NAMES)
                elif isinstance(dofs, list):
                    dofs = self.dof_names(p + ("dofs",), dofs)
                elif dofs is not INVALID:
                    self.error(p + ("dofs",), f"expected all or a list of DOF names, found "
                                              f"{describe(dofs)}")
                    continue
                nodes = conv[given[0]]
                if nodes is INVALID or dofs is INVALID:
                    continue
                for n in ([nodes] if given[0] == "node" else nodes):
                    out.extend((n, d) for d in dofs)
        self.model.constraints = list(dict.fromkeys(out))

    def excitation(self, path, value) -> None:
        if not isinstance(value, dict):
            self.error(path, f"expected a mapping with {', '.join(EXCITATION_KEYS)}, found "
                             f"{describe(value)}")
            return
        for key in value:
            if key not in EXCITATION_KEYS:
                self.unknown_key(path, key, EXCITATION_KEYS, "excitation")
        for key, fields, what in (("unbalance", UNBALANCE_FIELDS, "an unbalance"),
                                  ("forces", FORCE_FIELDS, "a force")):
            entries = value.get(key)
            if entries is None or entries is INVALID:
                continue
            p = path + (key,)
            if not isinstance(entries, list):
                self.error(p, f"expected a list of {key} entries, found {describe(entries)}")
                continue
            for i, entry in enumerate(entries):
                with self.guard(p + (i,)):
                    conv = self.fields(p + (i,), entry, fields, what)
                    if conv is None:
                        continue
                    if key == "unbalance":
                        self.unbalance(p + (i,), conv)
                    elif not INVALID in conv.values():
                        self.model.forces.append(NodalForce(conv["node"], conv["dof"],
                                                            conv["value"]))
        g = value.get("gravity")
        if g is not None and g is not INVALID:
            v = self.floats(path + ("gravity",), g, 3, None, None, "numbers [gx, gy, gz]")
            if v is not INVALID:
                self.model.gravity = (v[0], v[1], v[2])

    def unbalance(self, p, conv) -> None:
        spool = conv["spool"]
        if spool is None:
            spools = list(self.model.spools)
            if not self.spools_ok or self.bad_spools:
                return
            if len(spools) == 1:
                spool = spools[0]
            elif not spools:
                self.error(p, "an unbalance needs a spool, and the model has no spools: "
                              "section")
                return
            else:
                self.error(p, f"missing key 'spool': the model has several spools "
                              f"({', '.join(spools)})")
                return
        elif spool is not INVALID:
            spool = self.spool_ref(p + ("spool",), spool)
        if spool is INVALID or INVALID in conv.values():
            return
        self.model.unbalances.append(Unbalance(conv["node"], spool, conv["me"], conv["phase"]))

    def outputs(self, path, value) -> None:
        for name, entry in self.named_entries(path, value, "output"):
            p = path + (name,)
            with self.guard(p):
                conv = self.fields(p, entry, OUTPUT_FIELDS, f"output {name!r}")
                if conv is None or INVALID in conv.values():
                    continue
                dofs = tuple(conv["dofs"])
                if len(dofs) != 1 and dofs not in _OUTPUT_PAIRS:
                    self.error(p + ("dofs",), f"expected one DOF or a lateral pair [uy, uz] or "
                                              f"[ry, rz], found [{', '.join(dofs)}]")
                    continue
                self.model.outputs[name] = Output(name, conv["node"], dofs)

    def analysis(self, path, value) -> None:
        conv = self.fields(path, value, ANALYSIS_FIELDS, "analysis")
        if conv is None:
            return
        self.model.analysis = {k: v for k, v in conv.items()
                               if v is not None and v is not INVALID}

    def modal_damping(self, path, value) -> None:
        """``modal_damping: {ratios: [{frequency | mode, ratio}, ...], default, modes}``; the
        entries are matched to the model's modes at assembly."""
        what = "modal_damping: ratios, default, modes"
        conv = self.fields(path, value, MODAL_DAMPING_FIELDS, what, extra=("ratios",))
        if conv is None:
            return
        ok = all(v is not INVALID for v in conv.values())
        if conv["default"] is not None and conv["default"] is not INVALID:
            ok &= self.ratio_below_one(path + ("default",), conv["default"])
        if (conv["default"] is None) != (conv["modes"] is None) and ok:
            given, missing = ("default", "modes") if conv["modes"] is None else \
                ("modes", "default")
            self.error(path, f"{given}: needs {missing}: (default: ζ is the damping ratio of "
                             "the other flexible mode clusters among the lowest modes: N)")
            ok = False
        ratios = []
        entries = value.get("ratios")
        if entries is INVALID:
            ok = False
        elif entries is None:
            if conv["default"] is None and ok:
                self.error(path, "modal_damping needs ratios: (a list of {frequency or mode, "
                                 "ratio}) or default: with modes:")
                ok = False
        elif not isinstance(entries, list):
            self.error(path + ("ratios",), f"expected a list of {{frequency or mode, ratio}} "
                                           f"entries, found {describe(entries)}")
            ok = False
        else:
            for i, entry in enumerate(entries):
                p = path + ("ratios", i)
                with self.guard(p):
                    r = self.modal_ratio(p, entry)
                    ok &= r is not INVALID
                    ratios.append(r)
        if ok:
            self.model.modal_damping = ModalDamping(tuple(ratios), conv["default"],
                                                    conv["modes"], format_path(path))

    def ratio_below_one(self, p, zeta) -> bool:
        if zeta >= 1.0:
            self.error(p, f"expected a damping ratio in [0, 1) (an underdamped mode), found "
                          f"{zeta:g}")
            return False
        return True

    def modal_ratio(self, p, entry):
        conv = self.fields(p, entry, MODAL_RATIO_FIELDS, "a modal damping ratio: frequency or "
                           "mode, ratio")
        if conv is None or INVALID in conv.values():
            return INVALID
        given = [k for k in ("frequency", "mode") if conv[k] is not None]
        if len(given) != 1:
            self.error(p, "a modal damping ratio needs exactly one of frequency, mode (found "
                          f"{' and '.join(given) or 'neither'})")
            return INVALID
        if not self.ratio_below_one(p + ("ratio",), conv["ratio"]):
            return INVALID
        return ModalRatio(conv["ratio"], conv["frequency"], conv["mode"], format_path(p))


# ----------------------------------------------------------------------------- sources

def shipped_models() -> list[str]:
    """Names of the models shipped in ``windmill_fe.models`` (load them by bare name)."""
    try:
        root = resources.files("windmill_fe.models")
        return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
        return []


def _shipped_path(name: str) -> Path | None:
    if not name or "/" in name or "\\" in name:
        return None
    stem = name[:-5] if name.endswith(".yaml") else name
    if stem not in shipped_models():
        return None
    return Path(str(resources.files("windmill_fe.models") / f"{stem}.yaml"))


def _read_source(path_or_text, text) -> tuple[str, str, Path, str | None, str]:
    """(YAML text, file label, base directory for relative paths, source, default name)."""
    if text is None and isinstance(path_or_text, str) and "\n" in path_or_text:
        text, path_or_text = path_or_text, None
    if text is not None:
        if not isinstance(text, str):
            raise ModelError(Problem(f"text= must be a string, found {type(text).__name__}"))
        if len(text) > max_model_bytes():
            raise ModelError(Problem(f"the model text has {len(text)} characters, more than the "
                                     f"limit of {max_model_bytes()} (WINDMILL_MAX_MODEL_BYTES); "
                                     "put large meshes in a mesh file",
                                     file=str(path_or_text) if path_or_text else None))
        if path_or_text is None:
            return text, "<string>", Path.cwd(), None, "model"
        p = Path(path_or_text)
        return text, str(p), p.parent, str(p), p.stem
    if path_or_text is None:
        raise ModelError(Problem("load_model needs a file path, a shipped model name or text="))
    p = Path(path_or_text)
    if not p.is_file():
        shipped = _shipped_path(str(path_or_text))
        if shipped is None:
            names = shipped_models()
            why = "is a directory" if p.is_dir() else "no such file"
            hint = _hint(p.stem, names) if p.parent == Path(".") else ""
            raise ModelError(LocatedProblem(
                f"cannot read the model: {why}{hint}; shipped models: "
                f"{', '.join(names) or 'none'}", file=str(p)))
        p = shipped
    return read_text_file(p, "the model"), str(p), p.parent, str(p), p.stem


#: largest YAML input file [bytes] (environment variable WINDMILL_MAX_MODEL_BYTES overrides):
#: ~270 000 explicit elements, ~3 GB while loading; mesh files are not limited by it
MAX_MODEL_BYTES = 32 * 2**20


def max_model_bytes() -> int:
    """The stated YAML size limit: :data:`MAX_MODEL_BYTES` or WINDMILL_MAX_MODEL_BYTES."""
    import os
    text = os.environ.get("WINDMILL_MAX_MODEL_BYTES")
    try:
        return int(float(text)) if text else MAX_MODEL_BYTES
    except ValueError:
        return MAX_MODEL_BYTES


def read_text_file(path, what: str = "the file") -> str:
    """The UTF-8 text of ``path`` (a BOM is dropped); a ModelError naming the file (and the line
    of the first byte that is not UTF-8) if it cannot be read or decoded. For every YAML input
    file (models, updating parameter files)."""
    p = Path(path)
    limit = max_model_bytes()
    try:
        size = p.stat().st_size
        if size > limit:
            raise ModelError(LocatedProblem(
                f"{what} is {size} bytes, more than the limit of {limit} bytes "
                f"(WINDMILL_MAX_MODEL_BYTES); a YAML value costs ~1 kB of memory when loading: "
                "put large meshes in a mesh file (nodes: - mesh: {file: ...}, elements: - "
                "cells: {...})", file=str(p)))
        data = p.read_bytes()
    except OSError as exc:
        raise ModelError(LocatedProblem(f"cannot read {what}: {exc.strerror or exc}",
                                        file=str(p))) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ModelError(Problem(f"the file is not UTF-8 text ({exc.reason} at byte "
                                 f"{exc.start}); save it as UTF-8", file=str(p), line=line,
                                 column=column)) from None


def load_model(path_or_text=None, overrides=None, *, text: str | None = None) -> Model:
    """Load a YAML model into a :class:`~windmill_fe.model.Model`.

    Parameters
    ----------
    path_or_text
        A file path, the bare name of a shipped model (see :func:`shipped_models`), or YAML text
        (a string containing a newline). With ``text=``, an optional path naming the text in
        messages and anchoring relative mesh paths.
    overrides
        ``PATH=VALUE`` strings applied before validation (see :func:`apply_overrides`).
    text
        YAML text to load instead of a file (reported as ``<string>``).

    Raises
    ------
    ModelError
        Listing every problem found, each with ``file:line:column``, the YAML path, and what was
        expected and found. Nothing else escapes for bad input.

    Examples
    --------
    >>> m = load_model(text="nodes: [{id: 1, x: 0}]\\nelements: []\\n")
    >>> sorted(m.nodes)
    [1]
    """
    with _gc_paused():
        return _load_model(path_or_text, overrides, text)


@contextmanager
def _gc_paused():
    """Pause Python's cyclic garbage collector: a large model is millions of small objects,
    and the collections their allocation triggers made loading superlinear (a 100 000-element
    YAML: 12 s of 14 s composing were collections). The loader makes no reference cycles."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _load_model(path_or_text, overrides, text) -> Model:
    src, label, base_dir, source, stem = _read_source(path_or_text, text)
    reader = None
    try:
        tree, locator, problems = compose_located(src, label)
        if tree is INVALID:  # a syntax error: nothing else can be checked
            raise ModelError(problems)
        if overrides:
            if isinstance(overrides, str):
                overrides = [overrides]
            try:
                apply_overrides(tree, overrides, locator)
            except ModelError as exc:
                raise ModelError(problems + exc.problems) from None
        reader = _Reader(tree, locator, base_dir)
        reader.read()
        problems += reader.problems
    except ModelError:
        raise
    except Exception as exc:  # a bug: still a ModelError naming the file and the place
        where = format_path(reader.current) if reader is not None else ""
        raise ModelError(LocatedProblem(
            f"internal error while reading the model: {type(exc).__name__}: {exc}",
            path=where, file=label)) from exc
    if problems:
        raise ModelError(problems)
    model = reader.model
    if not (isinstance(tree, dict) and isinstance(tree.get("name"), str)):
        model.name = stem
    model.source = source
    model.raw = tree  # built fresh by the converter: nothing else refers to it
    if isinstance(tree, dict) and isinstance(tree.get("description"), str):
        model.description = tree["description"]
    model.locate = _locator_function(locator)
    return model


class _Locate:
    """YAML path string ('excitation.unbalance[0]') -> (file, line, column) of that value.
    A module-level class rather than a closure, so that a model (and every problem and
    formulation built on it) pickles for process-based executors."""

    def __init__(self, locator: Locator):
        self.locator = locator

    def __call__(self, path: str):
        try:
            parts = parse_override(path + "=0")[0] if path else ()
        except ValueError:
            parts = ()
        loc = self.locator.value(parts)
        return loc.file, loc.line, loc.column


def _locator_function(locator: Locator):
    """The model's ``locate`` function (a picklable :class:`_Locate`)."""
    return _Locate(locator)


__all__ = ["load_model", "apply_overrides", "shipped_models", "read_text_file", "TOP_KEYS"]
