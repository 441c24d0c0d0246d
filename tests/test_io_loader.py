"""windmill_fe.io: valid models load to the expected Model (every YAML feature)."""
from __future__ import annotations

import math
import textwrap

import meshio
import numpy as np
import pytest
from numpy.testing import assert_allclose

from windmill_fe import registry
from windmill_fe.element import ElementMatrices, Field, LinearElement, node_dofs
from windmill_fe.errors import ModelError
from windmill_fe.io import apply_overrides, compose, load_model, shipped_models, to_si
from windmill_fe.model import Material, NodalForce, Output, Spool, Unbalance


class LdBar(LinearElement):
    """A 2-node axial bar (test element): ux only."""

    type_name = "ld_bar"
    fields = {
        "nodes": Field("nodes", required=True, length=2),
        "material": Field("material", required=True),
        "area": Field("float", check="positive", default=1e-4),
        "diameter": Field("float", unit="length", check="positive"),
    }

    @property
    def nodes(self):
        return tuple(self.params["nodes"])

    def dofs(self):
        return node_dofs(self.nodes[0], ("ux",)) + node_dofs(self.nodes[1], ("ux",))

    def check(self, ctx):
        p1, p2 = ctx.coords(self.nodes)
        return [] if np.linalg.norm(p2 - p1) > 0 else [("nodes", "zero length")]

    def matrices(self, ctx):
        p1, p2 = ctx.coords(self.nodes)
        L = float(np.linalg.norm(p2 - p1))
        E, rho, A = self.params["material"].E, self.params["material"].rho, self.params["area"]
        return ElementMatrices(self.dofs(), M=rho * A * L / 6 * np.array([[2.0, 1], [1, 2]]),
                               K=E * A / L * np.array([[1.0, -1], [-1, 1]]))


class LdProbe(LinearElement):
    """A test element with one key of every field kind (a point mass on its first node)."""

    type_name = "ld_probe"
    fields = {
        "node": Field("node", required=True),
        "pair": Field("nodes", length=2),
        "material": Field("material"),
        "mass": Field("float", unit="mass", check="nonnegative", default=1.0),
        "count": Field("int", default=3),
        "flag": Field("bool", default=False),
        "label": Field("str", default="x"),
        "mode": Field("choice", choices=("fast", "slow"), default="fast"),
        "offsets": Field("floats", unit="length", length=3),
        "table": Field("table", unit="speed", length=2),
        "dofs": Field("dofs", default=["uy", "uz"]),
        "coefs": Field("mapping"),
        "k": Field("coef"),
        "angle": Field("float", unit="angle", default=0.0),
        "speed": Field("float", unit="speed"),
        "frequency": Field("float", unit="frequency"),
    }

    @property
    def nodes(self):
        return (self.params["node"],)

    def dofs(self):
        return node_dofs(self.params["node"], self.params["dofs"])

    def matrices(self, ctx):
        n = len(self.dofs())
        return ElementMatrices(self.dofs(), M=self.params["mass"] * np.eye(n))


for _cls in (LdBar, LdProbe):
    registry.register(_cls, source="tests/test_io_loader.py")


def write_mesh(path):
    """A 4-point polyline mesh (3 line cells) plus 2 vertex cells."""
    points = np.array([[0.0, 1.0, 0.0], [0.1, 1.0, 0.0], [0.2, 1.05, 0.0], [0.3, 1.05, 0.01]])
    cells = [("line", np.array([[0, 1], [1, 2], [2, 3]])), ("vertex", np.array([[0], [3]]))]
    meshio.write(str(path), meshio.Mesh(points, cells))
    return points


FULL = """\
name: full_model
description: every feature of the format
reference_speed: 3000 rpm
speed_range: [0, 50 Hz]
materials:
  steel: {E: 211e9, rho: 7810, nu: 0.3}
  sleeve: {E: 1.0e9, rho: 2000, nu: 0.9, G: 4e8}
nodes:
  - {id: 1, x: 0.0}
  - {id: 2, x: 250 mm, y: 1 cm, z: -0.5}
  - line: {first_id: 10, count: 5, start: [0.5, 0, 0], end: [1, 0, 100 mm]}
  - mesh: {file: ring.vtu, first_id: 100}
spools:
  lp: {speed_ratio: 1.0}
  hp: {speed_ratio: 1.8}
elements:
  - {type: ld_bar, nodes: [1, 2], material: steel, spool: lp, group: shaft, name: first}
  - type: ld_bar
    chain: {first: 10, last: 14}
    material: steel
    diameter: 50 mm
  - {type: ld_bar, chain: [1, 10, 14], material: sleeve}
  - {type: ld_bar, cells: {file: ring.vtu, cell_type: line}, material: steel}
  - type: ld_probe
    node: 2
    pair: [1, 2]
    material: steel
    mass: 250 g
    count: 7
    flag: true
    label: hello
    mode: slow
    offsets: [1 mm, 2 cm, 0.5]
    table: [[0, 1.0e6], [3000 rpm, 2.0e6]]
    dofs: [uy, uz, rz]
    coefs: {a: 1, b: 2.5e3}
    k: [1.0e6, 2e6]
    angle: 90 deg
    speed: 60 rpm
    frequency: 2 Hz
  - {type: ld_probe, node: 1, k: 5}
constraints:
  - {node: 1, dofs: [ux, rx]}
  - {nodes: [13, 14], dofs: all}
excitation:
  unbalance:
    - {node: 2, spool: hp, me: 1.0e-4, phase: 90 deg}
  forces:
    - {node: 2, dof: uz, value: -50.0}
  gravity: [0, 0, -9.81]
outputs:
  rotor: {node: 2}
  axial: {node: 10, dofs: [ux]}
analysis: {modes: 6, speeds: [0, 600 rpm], frequencies: [10 Hz, 5]}
"""


@pytest.fixture
def full(tmp_path):
    """(model, mesh points, yaml path) of the full-feature model written in tmp_path."""
    points = write_mesh(tmp_path / "ring.vtu")
    path = tmp_path / "full.yaml"
    path.write_text(FULL)
    return load_model(path), points, path


def test_top_level(full):
    m, _, path = full
    assert m.name == "full_model"
    assert m.source == str(path)
    assert m.reference_speed == 3000 * 2 * math.pi / 60
    assert_allclose(m.reference_speed, 100 * math.pi, rtol=1e-15)
    assert m.speed_range == (0.0, 50 * 2 * math.pi)
    assert m.analysis == {"modes": 6, "speeds": [0.0, 600 * 2 * math.pi / 60],
                          "frequencies": [10 * 2 * math.pi, 5.0]}
    assert m.raw["nodes"][1]["x"] == "250 mm"  # raw keeps the document as written
    assert m.raw["description"] == "every feature of the format"


def test_materials_and_spools(full):
    m = full[0]
    assert m.materials["steel"] == Material("steel", 211e9, 7810.0, 0.3)
    sleeve = m.materials["sleeve"]
    assert (sleeve.G, sleeve.nu) == (4e8, 0.9)  # G given: a non-physical nu is accepted
    assert m.spools == {"lp": Spool("lp", 1.0), "hp": Spool("hp", 1.8)}


def test_nodes_inline_line_mesh(full):
    m, points, _ = full
    assert m.nodes[1].xyz == (0.0, 0.0, 0.0)
    assert m.nodes[2].xyz == (0.25, 0.01, -0.5)  # "250 mm", "1 cm": exact
    assert sorted(m.nodes) == [1, 2, 10, 11, 12, 13, 14, 100, 101, 102, 103]
    assert_allclose(m.coords([10, 11, 12, 13, 14]),
                    np.linspace([0.5, 0, 0], [1, 0, 0.1], 5), rtol=0, atol=1e-15)
    assert m.nodes[14].xyz == (1.0, 0.0, 0.1)  # line ends are exact
    assert_allclose(m.coords([100, 101, 102, 103]), points, rtol=0, atol=0)


def test_elements_expansion_names_params(full):
    m = full[0]
    bars = [e for e in m.elements if isinstance(e, LdBar)]
    # 1 explicit + 4 (chain first..last) + 2 (chain list) + 3 (mesh line cells)
    assert len(bars) == 1 + 4 + 2 + 3
    assert [e.nodes for e in bars[1:5]] == [(10, 11), (11, 12), (12, 13), (13, 14)]
    assert [e.nodes for e in bars[5:7]] == [(1, 10), (10, 14)]
    assert [e.nodes for e in bars[7:]] == [(100, 101), (101, 102), (102, 103)]
    first = bars[0]
    assert (first.name, first.spool, first.group) == ("first", "lp", "shaft")
    assert first.params["material"] is m.materials["steel"]
    assert first.params["area"] == 1e-4 and first.params["diameter"] is None  # defaults
    assert set(first.params) == set(LdBar.fields)  # common keys are not params
    assert bars[1].params["diameter"] == 0.05
    assert bars[1].spool is None
    names = [e.name for e in m.elements]
    assert len(set(names)) == len(names)
    assert names[1:3] == ["ld_bar_1_0", "ld_bar_1_1"] and names[-1] == "ld_probe_5"
    # expanded elements do not share mutable params
    assert bars[1].params["nodes"] is not bars[2].params["nodes"]


def test_every_field_kind(full):
    p = [e for e in full[0].elements if isinstance(e, LdProbe)][0].params
    rpm = 2 * math.pi / 60
    assert p["node"] == 2 and p["pair"] == [1, 2]
    assert p["material"].name == "steel"
    assert p["mass"] == 0.25
    assert (p["count"], p["flag"], p["label"], p["mode"]) == (7, True, "hello", "slow")
    assert p["offsets"] == [0.001, 0.02, 0.5]
    assert p["table"] == [[0.0, 1e6], [3000 * 2 * math.pi / 60, 2e6]]
    assert p["dofs"] == ["uy", "uz", "rz"]
    assert p["coefs"] == {"a": 1.0, "b": 2500.0}
    assert p["k"] == [1e6, 2e6]
    assert p["angle"] == 90 * math.pi / 180
    assert_allclose([p["angle"], p["speed"], p["frequency"]], [math.pi / 2, 60 * rpm,
                                                                4 * math.pi], rtol=1e-15)
    q = [e for e in full[0].elements if isinstance(e, LdProbe)][1].params
    assert q["k"] == 5.0 and q["dofs"] == ["uy", "uz"] and q["pair"] is None


def test_constraints_excitation_outputs(full):
    m = full[0]
    from windmill_fe.model import DOF_NAMES
    assert m.constraints == [(1, "ux"), (1, "rx")] + [(n, d) for n in (13, 14)
                                                      for d in DOF_NAMES]
    assert m.unbalances == [Unbalance(2, "hp", 1e-4, math.pi / 2)]
    assert m.forces == [NodalForce(2, "uz", -50.0)]
    assert m.gravity == (0.0, 0.0, -9.81)
    assert m.outputs == {"rotor": Output("rotor", 2, ("uy", "uz")),
                         "axial": Output("axial", 10, ("ux",))}


def test_full_model_assembles(full):
    from windmill_fe import assemble
    system = assemble(full[0])
    assert system.n > 0 and system.M.nnz > 0


def test_overrides_applied(tmp_path):
    write_mesh(tmp_path / "ring.vtu")
    path = tmp_path / "full.yaml"
    path.write_text(FULL)
    m = load_model(path, overrides=["elements[1].diameter=60 mm", "materials.steel.E=200e9",
                                    "excitation.unbalance[0].me=1e-3",
                                    "reference_speed=10", "nodes[0].y=2 mm",
                                    "outputs.extra={node: 1, dofs: [uz]}"])
    assert m.materials["steel"].E == 200e9
    assert m.unbalances[0].me == 1e-3
    assert m.reference_speed == 10.0
    assert m.nodes[1].xyz == (0.0, 0.002, 0.0)
    bars = [e for e in m.elements if isinstance(e, LdBar)]
    assert all(b.params["diameter"] == 0.06 for b in bars[1:5])
    assert m.outputs["extra"] == Output("extra", 1, ("uz",))
    assert m.raw["materials"]["steel"]["E"] == 200e9  # raw holds the overridden document
    assert path.read_text() == FULL  # the file is untouched


def test_apply_overrides_plain_tree():
    tree = {"elements": [{"x": 1}, {"x": 2}], "materials": {"steel": {"E": 1.0}}}
    out = apply_overrides(tree, ["elements[1].x=0.06", "materials.steel.E=200e9",
                                 "materials.steel.nu=0.3", "elements[0].v=[1, 2.5, a]"])
    assert out is tree
    assert tree == {"elements": [{"x": 1, "v": [1, 2.5, "a"]}, {"x": 0.06}],
                    "materials": {"steel": {"E": 200e9, "nu": 0.3}}}
    with pytest.raises(ModelError) as exc:
        apply_overrides(tree, ["elements[0].x=5", "elements[9].x=1"])
    assert str(exc.value.problems[0]) == "--set elements[9].x: index 9 out of range (2 elements)"
    assert tree["elements"][0]["x"] == 1  # nothing applied when one override is bad


def test_text_and_default_name(tmp_path):
    text = "nodes: [{id: 1, x: 0}]\nelements: [{type: ld_probe, node: 1}]\n"
    m = load_model(text=text)
    assert (m.name, m.source) == ("model", None)
    assert m.elements[0].params["mass"] == 1.0
    m2 = load_model(text)  # a string with a newline is YAML text
    assert m2.nodes.keys() == m.nodes.keys()
    path = tmp_path / "my_rotor.yaml"
    path.write_text(text)
    m3 = load_model(str(path))
    assert (m3.name, m3.source) == ("my_rotor", str(path))
    m4 = load_model(tmp_path / "named.yaml", text=text)  # text with a name for messages
    assert m4.name == "named"


def test_anchors_aliases_merge_and_yaml12_floats():
    text = textwrap.dedent("""\
        materials:
          steel: &steel {E: 211e9, rho: 7810, nu: 0.3}
          steel2: {<<: *steel, E: 2e11}
        nodes:
          - {id: 1, x: 0}
          - {id: 2, x: 1}
        elements:
          - &bar {type: ld_bar, nodes: [1, 2], material: steel, area: 1e-3}
          - {<<: *bar, material: steel2, name: other}
        """)
    m = load_model(text=text)
    assert m.materials["steel"].E == 211e9 and m.materials["steel2"].E == 2e11
    assert m.materials["steel2"].rho == 7810.0
    assert [e.params["area"] for e in m.elements] == [1e-3, 1e-3]
    assert m.elements[1].params["material"].name == "steel2"


def test_compose_locations():
    tree, loc = compose("a:\n  b: [1, 2]\n  c: x\n", "f.yaml")
    assert tree == {"a": {"b": [1, 2], "c": "x"}}
    assert (loc.value(("a", "b", 1)).line, loc.value(("a", "b", 1)).column) == (2, 10)
    assert (loc.key(("a", "c")).line, loc.key(("a", "c")).column) == (3, 3)
    assert loc.value(("a", "missing")).line == 2  # falls back to the mapping


def test_units():
    assert to_si("250 mm", "length") == 0.25
    assert to_si("1 cm", "length") == 0.01
    assert to_si("250 g", "mass") == 0.25
    assert to_si("3000 rpm", "speed") == 3000 * 2 * math.pi / 60
    assert to_si("50 Hz", "frequency") == 100 * math.pi
    assert to_si("2 rad/s", "speed") == 2.0
    assert to_si("180 deg", "angle") == math.pi
    assert to_si("211e9") == 211e9 and to_si(5) == 5.0


def test_shipped_models():
    names = shipped_models()
    assert isinstance(names, list) and names == sorted(names) and names
    needed = {"timoshenko_beam", "disc", "bearing", "stator_suspension", "point_mass"}
    assert needed <= set(registry.available())
    m = load_model(names[0])
    assert m.source.endswith(f"{names[0]}.yaml") and m.elements
