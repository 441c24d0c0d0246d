"""windmill_fe.io: malformed models raise one ModelError with located, specific problems.

Every case asserts that the exception is exactly :class:`ModelError`, that one of its problems
is located at ``file:line:`` (the line computed from the case's own YAML text), names the YAML
path, and says what is wrong.
"""
from __future__ import annotations

import meshio
import numpy as np
import pytest

from windmill_fe import assemble, registry
from windmill_fe.element import ElementMatrices, Field, LinearElement, node_dofs
from windmill_fe.errors import ModelError
from windmill_fe.io import load_model


# ------------------------------------------------------------------ test element types

class ErBar(LinearElement):
    """2-node axial bar with a tube section (test element)."""

    type_name = "er_bar"
    fields = {
        "nodes": Field("nodes", required=True, length=2),
        "material": Field("material", required=True),
        "outer": Field("float", unit="length", check="positive", default=0.05),
        "inner": Field("float", unit="length", check="nonnegative", default=0.0),
    }

    @classmethod
    def cross_check(cls, p):
        if p["inner"] >= p["outer"]:
            return [("inner", f"inner diameter {p['inner']:g} must be smaller than the outer "
                              f"diameter {p['outer']:g}")]
        return []

    @property
    def nodes(self):
        return tuple(self.params["nodes"])

    def dofs(self):
        return node_dofs(self.nodes[0], ("ux",)) + node_dofs(self.nodes[1], ("ux",))

    def check(self, ctx):
        p1, p2 = ctx.coords(self.nodes)
        if not np.linalg.norm(p2 - p1) > 0:
            return [("nodes", f"nodes {self.nodes[0]} and {self.nodes[1]} coincide: zero "
                              "length")]
        return []

    def matrices(self, ctx):
        p1, p2 = ctx.coords(self.nodes)
        L = float(np.linalg.norm(p2 - p1))
        mat = self.params["material"]
        A = np.pi * (self.params["outer"] ** 2 - self.params["inner"] ** 2) / 4
        return ElementMatrices(self.dofs(), M=mat.rho * A * L / 6 * np.array([[2.0, 1], [1, 2]]),
                               K=mat.E * A / L * np.array([[1.0, -1], [-1, 1]]))


class ErSpring(LinearElement):
    """A massless spring from its nodes to ground (test element)."""

    type_name = "er_spring"
    fields = {"nodes": Field("nodes", required=True), "k": Field("float", required=True)}

    @property
    def nodes(self):
        return tuple(self.params["nodes"])

    def dofs(self):
        return tuple(d for n in self.nodes for d in node_dofs(n, ("uy", "uz")))

    def matrices(self, ctx):
        return ElementMatrices(self.dofs(), K=self.params["k"] * np.eye(len(self.dofs())))


class ErBuggy(ErSpring):
    """An element whose cross_check has a bug (raises KeyError)."""

    type_name = "er_buggy"

    @classmethod
    def cross_check(cls, p):
        return [("k", p["no_such_key"])]


class ErFragile(ErSpring):
    """An element whose constructor rejects its parameters."""

    type_name = "er_fragile"

    def __init__(self, params, name="", spool=None, group=None):
        raise ValueError("k must be a round number")


for _cls in (ErBar, ErSpring, ErBuggy, ErFragile):
    registry.register(_cls, source="tests/test_io_errors.py")


# ------------------------------------------------------------------------------ helpers

BASE = """\
materials:
  steel: {E: 211e9, rho: 7810, nu: 0.3}
spools:
  lp: {speed_ratio: 1.0}
nodes:
  - {id: 1, x: 0}
  - {id: 2, x: 0.5}
  - {id: 3, x: 1.0}
elements:
  - {type: er_bar, nodes: [1, 2], material: steel}
"""


def line_of(text: str, needle: str) -> int:
    """1-based number of the first line of ``text`` containing ``needle``."""
    for i, line in enumerate(text.splitlines(), 1):
        if needle in line:
            return i
    raise AssertionError(f"{needle!r} not in the test's YAML")


def load_error(text, tmp_path, overrides=None) -> tuple[ModelError, str]:
    """Write ``text`` to a file, load it, return (the ModelError, the file name)."""
    path = tmp_path / "model.yaml"
    path.write_text(text)
    with pytest.raises(Exception) as info:
        load_model(path, overrides=overrides)
    assert type(info.value) is ModelError, f"{type(info.value).__name__}: {info.value}"
    return info.value, str(path)


def assert_problem(err: ModelError, file: str, line: int | None, path: str, fragment: str,
                   column: int | None = None):
    """One problem of ``err`` is at ``file:line:`` (and column), has ``path`` and says
    ``fragment``; the rendered message shows all three."""
    text = str(err)
    loc = f"{file}:{line}:" if line is not None else f"{file}: "
    if column is not None:
        loc += f"{column}:"
    assert loc in text, f"{loc!r} not in:\n{text}"
    if path:
        assert path in text, f"{path!r} not in:\n{text}"
    matches = [p for p in err.problems
               if str(p).startswith(loc) and p.path == path and fragment in p.message]
    assert matches, f"no problem at {loc} {path} saying {fragment!r} in:\n{text}"


def element(line: str) -> str:
    """BASE with one more element entry."""
    return BASE + line + "\n"


# -------------------------------------------------------------------- the cases (table)

# (id, YAML text, a substring of the offending line, YAML path, message fragment)
CASES = [
    ("yaml_syntax", element("  - {type: er_bar, nodes: [2, 3}, material: steel}"),
     "nodes: [2, 3}", "", "YAML syntax error"),
    ("tab_indentation", BASE.replace("  - {id: 3", "\t- {id: 3"), "\t- {id: 3", "",
     "tabs"),
    ("unknown_type", element("  - {type: er_barr, nodes: [2, 3], material: steel}"),
     "er_barr", "elements[1].type", "unknown element type 'er_barr' (did you mean 'er_bar'?)"),
    ("unknown_type_lists_available", element("  - {type: zzz_nothing_like_it, nodes: [2]}"),
     "zzz_nothing", "elements[1].type", "available: "),
    ("unknown_key", element("  - {type: er_bar, nodes: [2, 3], material: steel, outr: 1}"),
     "outr", "elements[1].outr", "unknown key 'outr' (did you mean 'outer'?); an er_bar "
     "element takes: nodes, material, outer, inner"),
    ("unknown_top_key", BASE + "outputz: {}\n", "outputz", "outputz",
     "did you mean 'outputs'?"),
    ("unknown_excitation_key", BASE + "excitation:\n  unbalanse: []\n", "unbalanse",
     "excitation.unbalanse", "did you mean 'unbalance'?"),
    ("missing_material", element("  - {type: er_bar, nodes: [2, 3], material: steal}"),
     "steal", "elements[1].material", "material 'steal' is not defined (did you mean "
     "'steel'?)"),
    ("node_not_found", element("  - {type: er_bar, nodes: [2, 7], material: steel}"),
     "[2, 7]", "elements[1].nodes[1]", "node 7 is not defined (defined nodes: 1-3)"),
    ("negative_length", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                                "outer: -5 mm}"),
     "-5 mm", "elements[1].outer", "expected a positive number, found '-5 mm'"),
    ("zero_length", element("  - {type: er_bar, nodes: [2, 2], material: steel}"),
     "[2, 2]", "elements[1].nodes", "zero length"),
    ("inner_ge_outer", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                               "outer: 20 mm, inner: 0.03}"),
     "inner: 0.03", "elements[1].inner", "must be smaller than the outer"),
    ("non_numeric", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                            "outer: thick}"),
     "thick", "elements[1].outer", "found 'thick'"),
    ("wrong_unit_kind", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                                "outer: 50 kg}"),
     "50 kg", "elements[1].outer", "'kg' is a mass unit, not a length unit; a length takes "
     "m, mm, cm"),
    ("unknown_unit", "reference_speed: 3000 rpms\n" + BASE, "rpms", "reference_speed",
     "unknown unit marker 'rpms' in '3000 rpms' (did you mean 'rpm'?); a speed takes rad/s, "
     "rpm, Hz"),
    ("unit_not_accepted", BASE.replace("rho: 7810", "rho: 7810 kg"), "7810 kg",
     "materials.steel.rho", "no unit marker is accepted here"),
    ("spool_not_defined", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                                  "spool: hp}"),
     "spool: hp", "elements[1].spool", "spool 'hp' is not defined; defined spools: lp"),
    ("python_tag", "name: !!python/object/apply:os.system [ls]\n" + BASE, "!!python",
     "name", "explicit YAML tags are not allowed"),
    ("local_tag", element("  - {type: er_bar, nodes: [2, 3], material: steel, outer: !mm 5}"),
     "!mm", "elements[1].outer", "found tag '!mm'"),
    ("duplicate_key", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                              "nodes: [1, 3]}"),
     "nodes: [1, 3]", "elements[1].nodes", "duplicate key 'nodes'"),
    ("missing_required_key", element("  - {type: er_bar, nodes: [2, 3]}"),
     "nodes: [2, 3]}", "elements[1]", "missing required key 'material'"),
    ("missing_type", element("  - {nodes: [2, 3]}"), "{nodes: [2, 3]}", "elements[1]",
     "missing required key 'type' (registered element types: "),
    ("wrong_list_length", element("  - {type: er_bar, nodes: [1, 2, 3], material: steel}"),
     "[1, 2, 3]", "elements[1].nodes", "expected a list of 2 node ids, found a list of 3"),
    ("bool_for_number", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                                "outer: yes}"),
     "outer: yes", "elements[1].outer", "found true (a boolean)"),
    ("bool_for_node_id", BASE.replace("{id: 3, x: 1.0}", "{id: true, x: 1.0}"),
     "id: true", "nodes[2].id", "expected an integer, found true (a boolean)"),
    ("string_for_node_id", BASE.replace("{id: 3, x: 1.0}", "{id: three, x: 1.0}"),
     "id: three", "nodes[2].id", "expected an integer, found 'three'"),
    ("unbalance_missing_node", BASE + "excitation:\n  unbalance:\n    - {node: 9, me: 1e-4}\n",
     "node: 9", "excitation.unbalance[0].node", "node 9 is not defined"),
    ("unbalance_spool_ambiguous",
     BASE.replace("  lp: {speed_ratio: 1.0}", "  lp: {speed_ratio: 1.0}\n  hp: {speed_ratio: 2}")
     + "excitation:\n  unbalance:\n    - {node: 2, me: 1e-4}\n",
     "{node: 2, me: 1e-4}", "excitation.unbalance[0]", "several spools (lp, hp)"),
    ("unbalance_phase_unit", BASE + "excitation:\n  unbalance:\n"
     "    - {node: 2, me: 1e-4, phase: 90 rpm}\n",
     "90 rpm", "excitation.unbalance[0].phase", "'rpm' is a speed unit, not an angle unit"),
    ("force_dof_typo", BASE + "excitation:\n  forces:\n    - {node: 2, dof: uzz, value: 1}\n",
     "uzz", "excitation.forces[0].dof", "(did you mean 'uz'?)"),
    ("gravity_length", BASE + "excitation:\n  gravity: [0, -9.81]\n", "gravity",
     "excitation.gravity", "expected a list of 3 numbers"),
    ("constraint_dof_typo", BASE + "constraints:\n  - {node: 1, dofs: [ux, uzz]}\n", "uzz",
     "constraints[0].dofs[1]", "(did you mean 'uz'?)"),
    ("constraint_needs_node", BASE + "constraints:\n  - {dofs: all}\n", "{dofs: all}",
     "constraints[0]", "exactly one of node, nodes"),
    ("output_dofs", BASE + "outputs:\n  probe: {node: 2, dofs: [uy, rx]}\n", "probe",
     "outputs.probe.dofs", "expected one DOF or a lateral pair"),
    ("duplicate_node_id", BASE.replace("{id: 3, x: 1.0}", "{id: 2, x: 1.0}"),
     "{id: 2, x: 1.0}", "nodes[2]", "duplicate node id 2: already defined by nodes[1] at "),
    ("duplicate_node_in_line", BASE.replace("  - {id: 3, x: 1.0}",
                                            "  - line: {first_id: 2, count: 3, start: [1, 0, 0],"
                                            " end: [2, 0, 0]}"),
     "line:", "nodes[2].line", "duplicate node id 2: already defined by nodes[1]"),
    ("line_count", BASE.replace("  - {id: 3, x: 1.0}",
                                "  - line: {first_id: 5, count: 1, start: [1, 0, 0], "
                                "end: [2, 0, 0]}"),
     "count: 1", "nodes[2].line.count", "expected a count >= 2, found 1"),
    ("duplicate_element_name", element("  - {type: er_bar, nodes: [2, 3], material: steel, "
                                       "name: a}\n  - {type: er_bar, nodes: [1, 3], "
                                       "material: steel, name: a}"),
     "nodes: [1, 3]", "elements[2].name", "duplicate element name 'a': also used by "
     "elements[1] at "),
    ("chain_missing_node", element("  - {type: er_bar, chain: {first: 1, last: 5}, "
                                   "material: steel}"),
     "chain:", "elements[1].chain", "chain from node 1 to 5: nodes 4-5 not defined"),
    ("chain_on_unsupported_type", element("  - {type: er_spring, chain: [1, 2], k: 1}"),
     "chain:", "elements[1].chain", "only for element types with a two-node 'nodes' key"),
    ("chain_and_nodes", element("  - {type: er_bar, chain: [1, 2], nodes: [1, 2], "
                                "material: steel}"),
     "chain:", "elements[1]", "give only one of nodes, chain, cells"),
    ("material_needs_nu_or_g", BASE.replace("{E: 211e9, rho: 7810, nu: 0.3}",
                                            "{E: 211e9, rho: 7810}"),
     "steel:", "materials.steel", "needs nu or G"),
    ("material_negative_e", BASE.replace("E: 211e9", "E: -211e9"), "steel:",
     "materials.steel.E", "expected a positive number"),
    ("speed_range_order", "speed_range: [100 rpm, 10 rpm]\n" + BASE, "speed_range",
     "speed_range", "low < high"),
    ("analysis_modes", BASE + "analysis: {modes: 2.5}\n", "analysis", "analysis.modes",
     "expected an integer, found 2.5"),
    ("recursive_alias", BASE + "outputs: &o {a: *o}\n", "outputs:", "outputs.a",
     "recursive alias"),
    ("top_level_list", "- 1\n- 2\n", "- 1", "", "expected a mapping of model keys"),
    ("missing_nodes", "elements: []\n", "elements", "", "missing required key 'nodes'"),
    ("element_not_a_mapping", element("  - er_bar"), "- er_bar", "elements[1]",
     "expected an element mapping with a type: key, found 'er_bar'"),
    ("buggy_element_cross_check", element("  - {type: er_buggy, nodes: [2], k: 1}"),
     "er_buggy", "elements[1]", "internal error while reading this entry: RuntimeError: "
     "ErBuggy.cross_check failed: KeyError"),
    ("element_constructor_raises", element("  - {type: er_fragile, nodes: [2], k: 1}"),
     "er_fragile", "elements[1]", "cannot build the er_fragile element: ValueError: k must "
     "be a round number"),
]


@pytest.mark.parametrize("name, text, needle, path, fragment", CASES,
                         ids=[c[0] for c in CASES])
def test_malformed_model(tmp_path, name, text, needle, path, fragment):
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, needle), path, fragment)
    assert "<invalid>" not in str(err)  # no follow-up problem about an already-broken value


def test_case_count():
    assert len(CASES) >= 25


# ----------------------------------------------------------------- cases needing setup

def test_columns_are_one_based(tmp_path):
    text = element("  - {type: er_bar, nodes: [2, 3], material: steel, outer: fat}")
    err, file = load_error(text, tmp_path)
    line = text.splitlines()[-1]
    assert_problem(err, file, line_of(text, "fat"), "elements[1].outer", "'fat'",
                   column=line.index("fat") + 1)


def test_text_is_reported_as_string():
    text = element("  - {type: er_bar, nodes: [2, 3], material: steel, outer: -1}")
    with pytest.raises(ModelError) as info:
        load_model(text=text)
    assert type(info.value) is ModelError
    assert_problem(info.value, "<string>", line_of(text, "outer: -1"), "elements[1].outer",
                   "positive")


def test_mesh_file_missing(tmp_path):
    text = BASE.replace("  - {id: 3, x: 1.0}", "  - mesh: {file: gone.vtu, first_id: 100}")
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "gone.vtu"), "nodes[2].mesh.file",
                   "mesh file not found")
    assert str(tmp_path / "gone.vtu") in str(err)  # resolved relative to the YAML file


def test_mesh_file_unreadable(tmp_path, capfd):
    (tmp_path / "junk.msh").write_text("this is not a mesh\n")
    text = BASE.replace("  - {id: 3, x: 1.0}", "  - mesh: {file: junk.msh, first_id: 100}")
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "junk.msh"), "nodes[2].mesh.file",
                   "cannot read mesh file")
    out, errout = capfd.readouterr()
    assert out == "" and errout == ""  # meshio's own prints are silenced


def test_cells_errors(tmp_path):
    pts = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]])
    meshio.write(str(tmp_path / "bar.vtu"), meshio.Mesh(pts, [("line", np.array([[0, 1],
                                                                                    [1, 2]]))]))
    text = (BASE.replace("  - {id: 3, x: 1.0}", "  - mesh: {file: bar.vtu, first_id: 100}")
            + "  - {type: er_bar, cells: {file: bar.vtu, cell_type: lines}, material: steel}\n"
            + "  - {type: er_bar, cells: {file: other.vtu, cell_type: line}, material: steel}\n")
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "cell_type: lines"), "elements[1].cells.cell_type",
                   "no 'lines' cells in 'bar.vtu' (did you mean 'line'?); it has: line")
    assert_problem(err, file, line_of(text, "other.vtu"), "elements[2].cells.file",
                   "is not imported under nodes:")


def test_bad_override_path(tmp_path):
    err, _ = load_error(BASE, tmp_path, overrides=["elements[9].outer=0.06"])
    assert [str(p) for p in err.problems] == [
        "--set elements[9].outer: index 9 out of range (1 element)"]
    err, _ = load_error(BASE, tmp_path, overrides=["materials.steal.E=1"])
    assert_problem(err, "--set materials.steal.E", None, "",
                   "no key 'steal' in materials (did you mean 'steel'?); it has: steel")
    err, _ = load_error(BASE, tmp_path, overrides=["elements[0]outer=1"])
    assert_problem(err, "--set elements[0]outer=1", None, "", "bad path")
    err, _ = load_error(BASE, tmp_path, overrides=["elements[0].outer"])
    assert_problem(err, "--set elements[0].outer", None, "", "expected PATH=VALUE")


def test_override_value_is_validated_and_located(tmp_path):
    err, _ = load_error(BASE, tmp_path, overrides=["elements[0].outer=-1 mm"])
    assert [str(p) for p in err.problems] == [
        "--set elements[0].outer=-1 mm: elements[0].outer: expected a positive number, found "
        "'-1 mm' (a string)"]
    err, _ = load_error(BASE, tmp_path, overrides=["elements[0].outr=1"])
    assert_problem(err, "--set elements[0].outr=1", None, "elements[0].outr",
                   "did you mean 'outer'?")
    err, _ = load_error(BASE, tmp_path, overrides=["name=!!python/name:os.system"])
    assert_problem(err, "--set name=!!python/name:os.system", None, "",
                   "explicit YAML tags are not allowed")


def test_model_without_mass_loads_but_does_not_assemble(tmp_path):
    text = "nodes:\n  - {id: 1, x: 0}\nelements:\n  - {type: er_spring, nodes: [1], k: 1e6}\n"
    path = tmp_path / "springs.yaml"
    path.write_text(text)
    model = load_model(path)
    with pytest.raises(Exception) as info:
        assemble(model)
    assert type(info.value) is ModelError
    assert "no mass" in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file_and_bad_encoding(tmp_path):
    with pytest.raises(Exception) as info:
        load_model(tmp_path / "nowhere.yaml")
    assert type(info.value) is ModelError
    assert "no such file" in str(info.value) and "nowhere.yaml" in str(info.value)
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"name: ok\ndescription: caf\xe9\n")
    with pytest.raises(Exception) as info:
        load_model(bad)
    assert type(info.value) is ModelError
    assert f"{bad}:2:" in str(info.value) and "UTF-8" in str(info.value)


def test_empty_file(tmp_path):
    err, file = load_error("", tmp_path)
    assert "the model is empty" in str(err) and file in str(err)


def test_several_problems_reported_at_once(tmp_path):
    text = ("reference_speed: 3000 rpms\n" + BASE
            + "  - {type: er_barr, nodes: [2, 3], material: steel}\n"
              "  - {type: er_bar, nodes: [2, 9], material: steel}\n"
              "  - {type: er_bar, nodes: [2, 3], material: copper}\n"
              "excitation:\n  forces:\n    - {node: 2, dof: uzz, value: 1}\n")
    err, file = load_error(text, tmp_path)
    assert len(err.problems) == 5, str(err)
    assert str(err).startswith("invalid model (5 problems):")
    assert_problem(err, file, 1, "reference_speed", "rpms")
    assert_problem(err, file, line_of(text, "er_barr"), "elements[1].type", "er_barr")
    assert_problem(err, file, line_of(text, "[2, 9]"), "elements[2].nodes[1]", "node 9")
    assert_problem(err, file, line_of(text, "copper"), "elements[3].material", "copper")
    assert_problem(err, file, line_of(text, "uzz"), "excitation.forces[0].dof", "uzz")


def test_no_cascade_from_a_broken_node_list(tmp_path):
    # node 3 is broken: the element on node 3 must not be reported as "node 3 not defined"
    text = (BASE.replace("{id: 3, x: 1.0}", "{id: 3, x: far}")
            + "  - {type: er_bar, nodes: [2, 3], material: steel}\n")
    err, file = load_error(text, tmp_path)
    assert len(err.problems) == 1, str(err)
    assert_problem(err, file, line_of(text, "x: far"), "nodes[2].x", "'far'")


def test_no_cascade_from_a_misspelt_key(tmp_path):
    text = element("  - {type: er_bar, nodes: [2, 3], materal: steel}")
    err, file = load_error(text, tmp_path)
    assert len(err.problems) == 1, str(err)  # not also "missing required key 'material'"
    assert_problem(err, file, line_of(text, "materal"), "elements[1].materal",
                   "did you mean 'material'?")


def test_no_cascade_from_a_misspelt_section(tmp_path):
    text = BASE.replace("materials:", "materails:").replace("nodes:\n", "nodez:\n")
    err, file = load_error(text, tmp_path)
    assert len(err.problems) == 2, str(err)  # no "missing nodes", no "material not defined"
    assert_problem(err, file, line_of(text, "materails"), "materails", "'materials'?")
    assert_problem(err, file, line_of(text, "nodez"), "nodez", "'nodes'?")


def test_zero_length_timoshenko_beam(tmp_path):
    text = BASE.replace("{id: 3, x: 1.0}", "{id: 3, x: 0.5}") + (
        "  - {type: timoshenko_beam, nodes: [2, 3], material: steel, outer_diameter: 0.05}\n")
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "timoshenko_beam"), "elements[1].nodes", "length")


def test_timoshenko_beam_inner_ge_outer(tmp_path):
    text = element("  - {type: timoshenko_beam, nodes: [2, 3], material: steel, "
                   "outer_diameter: 50 mm, inner_diameter: 60 mm}")
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "inner_diameter"), "elements[1].inner_diameter",
                   "inner")


def test_unexpected_values_never_escape(tmp_path):
    """Odd values at every key of a valid model give a ModelError, never another exception."""
    good = ("reference_speed: 10\nspeed_range: [0, 20]\n" + BASE
            + "  - {type: er_bar, chain: {first: 1, last: 3}, material: steel}\n"
              "constraints:\n  - {node: 1, dofs: [ux]}\n"
              "excitation:\n  unbalance:\n    - {node: 2, me: 1e-4, phase: 0}\n"
              "  forces:\n    - {node: 2, dof: ux, value: 1}\n  gravity: [0, 0, -9.81]\n"
              "outputs:\n  a: {node: 2, dofs: [ux]}\nanalysis: {modes: 2, speeds: [1]}\n")
    load_model(text=good)
    paths = ["reference_speed", "speed_range", "speed_range[0]", "materials", "materials.steel",
             "materials.steel.E", "spools", "spools.lp", "spools.lp.speed_ratio", "nodes",
             "nodes[0]", "nodes[0].id", "nodes[0].x", "elements", "elements[0]",
             "elements[0].type", "elements[0].nodes", "elements[0].nodes[0]",
             "elements[0].material", "elements[1].chain", "elements[1].chain.first",
             "constraints", "constraints[0]", "constraints[0].dofs", "excitation",
             "excitation.unbalance", "excitation.unbalance[0]", "excitation.unbalance[0].me",
             "excitation.forces[0].dof", "excitation.gravity", "outputs", "outputs.a",
             "outputs.a.dofs", "analysis", "analysis.speeds"]
    values = ["null", "true", "-1", "0", "1.5", "abc", "[]", "[1, x]", "{}", "{a: 1}",
              "[[1]]", "1e400", "'5 kg'", "[1, 2, 3, 4]", "{first: 1}"]
    for path in paths:
        for value in values:
            try:
                load_model(text=good, overrides=[f"{path}={value}"])
            except ModelError:
                pass
            except Exception as exc:  # pragma: no cover - the failure message is the point
                pytest.fail(f"--set {path}={value}: {type(exc).__name__}: {exc}")


def test_internal_error_is_a_located_model_error(tmp_path, monkeypatch):
    """A bug inside the loader still surfaces as a ModelError naming the file and the path."""
    from windmill_fe.io import reader

    def broken(self, path, value):
        raise KeyError("oops")

    monkeypatch.setattr(reader.ModelReader, "outputs", broken)
    text = BASE + "outputs:\n  a: {node: 1}\n"
    err, file = load_error(text, tmp_path)
    assert_problem(err, file, line_of(text, "a: {node: 1}"), "outputs",
                   "internal error while reading this entry: KeyError: 'oops'")


@pytest.mark.parametrize("recursion_limit", [None, 100_000])
def test_deeply_nested_document(tmp_path, recursion_limit):
    """Refused by the stated nesting limit (yamlnodes.MAX_NESTING), whatever the interpreter's
    recursion limit (another library in the process may raise it: the full test run did)."""
    import sys
    text = "nodes: " + "[" * 1200 + "]" * 1200 + "\nelements: []\n"
    old = sys.getrecursionlimit()
    try:
        if recursion_limit:
            sys.setrecursionlimit(recursion_limit)
        err, file = load_error(text, tmp_path)
    finally:
        sys.setrecursionlimit(old)
    assert "nested too deeply" in str(err) and file in str(err)
