"""A plain YAML model tree -> :class:`~windmill_fe.model.Model`, section by section, every
problem collected with its location (:class:`ModelReader`); the ``elements:`` section is
:mod:`.element_entries`, single values :mod:`.values`."""
from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import numpy as np

from windmill_fe.errors import Problem
from windmill_fe.io.analysis import WINDMILLING_LISTS, check_windmilling
from windmill_fe.io.element_entries import ElementSectionReader
from windmill_fe.io.mesh import MeshError, read_mesh
from windmill_fe.io.schema import (ANALYSIS_FIELDS, CONSTRAINT_FIELDS, EXCITATION_KEYS,
                                   FORCE_FIELDS, LINE_FIELDS, MATERIAL_FIELDS,
                                   MODAL_DAMPING_FIELDS, MODAL_RATIO_FIELDS, MESH_FIELDS,
                                   NODE_FIELDS, OUTPUT_FIELDS, OUTPUT_PAIRS, REQUIRED_TOP,
                                   SPOOL_FIELDS, TOP_KEYS, UNBALANCE_FIELDS)
from windmill_fe.io.units import describe
from windmill_fe.io.values import MAX_COUNT
from windmill_fe.io.wording import id_ranges
from windmill_fe.io.yamlnodes import INVALID, Locator, format_path
from windmill_fe.model import (DOF_NAMES, Material, ModalDamping, ModalRatio, Model, NodalForce,
                               Node, Output, Spool, Unbalance)


class ModelReader(ElementSectionReader):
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
            what = f"node id {dup[0]}" if len(dup) == 1 else f"node ids {id_ranges(dup)}"
            self.error(p, f"duplicate {what}: already defined by {format_path(other)} at "
                          f"{self.where(other)}")
        return not clashes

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
                if len(dofs) != 1 and dofs not in OUTPUT_PAIRS:
                    self.error(p + ("dofs",), f"expected one DOF or a lateral pair [uy, uz] or "
                                              f"[ry, rz], found [{', '.join(dofs)}]")
                    continue
                self.model.outputs[name] = Output(name, conv["node"], dofs)

    def analysis(self, path, value) -> None:
        conv = self.fields(path, value, ANALYSIS_FIELDS, "analysis", extra=WINDMILLING_LISTS)
        if conv is None:
            return
        names = check_windmilling(self, path, value, conv)
        self.model.analysis = {k: v for k, v in {**conv, **names}.items()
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
