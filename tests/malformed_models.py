"""A corpus of malformed models (issue 15): each case is one mistake in a small valid rotor
model (:data:`BASE`), as a new user or an attacker would make it. Every case must give a
:class:`~windmill_fe.errors.ModelError` from ``load_model`` + ``assemble`` (what ``windmill
check`` runs) whose message names ``where`` (a YAML path, ``line N`` or the file), quickly,
never another exception (tests/test_malformed_models.py).

A case is ``Case(id, category, where, sub=(old, new) | text= | data= | overrides= | files=)``:
``sub`` replaces the first ``old`` of :data:`BASE` with ``new``; ``text``/``data`` replace the
whole file (str / bytes); ``overrides`` are ``--set`` expressions; ``files`` are extra files
written beside the model (mesh files; bytes, or a callable writing into the given path).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

BASE = """\
name: corpus_base
reference_speed: 100.0
speed_range: [0, 3000 rpm]
materials:
  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}
spools:
  shaft: {speed_ratio: 1.0}
nodes:
  - line: {first_id: 1, count: 5, start: [0, 0, 0], end: [0.4, 0, 0]}
  - {id: 10, x: 0.2}
elements:
  - type: timoshenko_beam
    chain: {first: 1, last: 5}
    material: steel
    outer_diameter: 20 mm
    spool: shaft
  - {type: disc, name: d1, node: 3, mass: 2.0, Ip: 0.01, Id: 0.005, spool: shaft}
  - {type: bearing, name: b1, nodes: [1], k: 1.0e7, c: 100.0}
  - {type: bearing, name: b2, nodes: [5], k: 1.0e7, c: 100.0}
  - {type: stator_suspension, name: st, node: 10, ky: 1.0e6, kz: 1.0e6, mass: 1.0}
  - {type: ring_contact, name: rub, rotor_node: 3, stator_node: 10, clearance: 1 mm, k_c: 1.0e7, mu: 0.1, spool: shaft}
constraints:
  - {nodes: [1, 2, 3, 4, 5], dofs: [ux, rx]}
excitation:
  unbalance:
    - {node: 3, me: 1.0e-4, spool: shaft, phase: 0 deg}
  forces:
    - {node: 3, dof: uy, value: 1.0}
outputs:
  disc: {node: 3}
analysis:
  modes: 6
modal_damping:
  ratios:
    - {mode: 1, ratio: 0.02}
"""

BEAM = "outer_diameter: 20 mm"
DISC = "{type: disc, name: d1, node: 3, mass: 2.0, Ip: 0.01, Id: 0.005, spool: shaft}"
B1 = "{type: bearing, name: b1, nodes: [1], k: 1.0e7, c: 100.0}"
ST = "{type: stator_suspension, name: st, node: 10, ky: 1.0e6, kz: 1.0e6, mass: 1.0}"
RUB = ("{type: ring_contact, name: rub, rotor_node: 3, stator_node: 10, clearance: 1 mm, "
       "k_c: 1.0e7, mu: 0.1, spool: shaft}")
LINE = "line: {first_id: 1, count: 5, start: [0, 0, 0], end: [0.4, 0, 0]}"
NODE10 = "{id: 10, x: 0.2}"
STEEL = "steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}"
CHAIN = "chain: {first: 1, last: 5}"
UNB = "{node: 3, me: 1.0e-4, spool: shaft, phase: 0 deg}"
FORCE = "{node: 3, dof: uy, value: 1.0}"
CONS = "{nodes: [1, 2, 3, 4, 5], dofs: [ux, rx]}"
MESH_NODES = "  - {id: 10, x: 0.2}\n  - mesh: {file: m.vtu, first_id: 100}"


@dataclass
class Case:
    id: str
    category: str
    where: str
    sub: tuple[str, str] | None = None
    text: str | None = None
    data: bytes | None = None
    overrides: list[str] = field(default_factory=list)
    files: dict[str, Any] = field(default_factory=dict)

    def source(self) -> bytes:
        if self.data is not None:
            return self.data
        if self.text is not None:
            return self.text.encode("utf-8")
        if self.sub is not None:
            old, new = self.sub
            assert old in BASE, f"{self.id}: {old!r} not in the base model"
            return BASE.replace(old, new, 1).encode("utf-8")
        return BASE.encode("utf-8")


def _section(key: str, new: str) -> str:
    """BASE with its top-level section ``key`` (up to the next top-level key) replaced by
    ``new``."""
    lines = BASE.splitlines(keepends=True)
    start = next(i for i, ln in enumerate(lines) if ln.startswith(key + ":"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i][:1] not in (" ", "")),
               len(lines))
    return "".join(lines[:start]) + new + "\n" + "".join(lines[end:])


def _vtu_line_mesh(path, n=3, cell="line"):
    import meshio
    import numpy as np
    pts = np.c_[np.linspace(0, 0.4, n), np.zeros(n), np.zeros(n)]
    cells = [(cell, np.c_[np.arange(n - 1), np.arange(1, n)])] if cell == "line" else \
        [(cell, np.array([[0, 1, 2]]))]
    meshio.write(str(path), meshio.Mesh(pts, cells))


def _vtu_bad_index(path):
    import meshio
    import numpy as np
    pts = np.c_[np.linspace(0, 0.4, 3), np.zeros(3), np.zeros(3)]
    meshio.write(str(path), meshio.Mesh(pts, [("line", np.array([[0, 1], [1, 7]]))]))


def _vtu_nan_points(path):
    import meshio
    import numpy as np
    pts = np.array([[0.0, 0, 0], [np.nan, 0, 0], [0.4, 0, 0]])
    meshio.write(str(path), meshio.Mesh(pts, [("line", np.array([[0, 1], [1, 2]]))]))


def _cases() -> list[Case]:
    C = Case
    out: list[Case] = []
    add = out.append

    # ---------------------------------------------------------------- wrong types
    T = "wrong type"
    for cid, sub, where in [
        ("name_list", ("name: corpus_base", "name: [1, 2]"), "name"),
        ("reference_speed_text", ("reference_speed: 100.0", "reference_speed: fast"),
         "reference_speed"),
        ("reference_speed_list", ("reference_speed: 100.0", "reference_speed: [100]"),
         "reference_speed"),
        ("reference_speed_bool", ("reference_speed: 100.0", "reference_speed: true"),
         "reference_speed"),
        ("speed_range_scalar", ("speed_range: [0, 3000 rpm]", "speed_range: 5"), "speed_range"),
        ("speed_range_three", ("speed_range: [0, 3000 rpm]", "speed_range: [0, 1, 2]"),
         "speed_range"),
        ("speed_range_reversed", ("speed_range: [0, 3000 rpm]", "speed_range: [300, 1]"),
         "speed_range"),
        ("materials_list", ("  " + STEEL, "  - steel"), "materials"),
        ("material_scalar", (STEEL, "steel: 5"), "materials.steel"),
        ("material_E_text", ("E: 211.0e9", "E: abc"), "materials.steel.E"),
        ("material_E_bool", ("E: 211.0e9", "E: yes"), "materials.steel.E"),
        ("material_E_list", ("E: 211.0e9", "E: [1, 2]"), "materials.steel.E"),
        ("nodes_mapping", ("  - " + LINE + "\n  - " + NODE10, "  a: 1"), "nodes"),
        ("nodes_scalar", ("nodes:\n  - " + LINE + "\n  - " + NODE10, "nodes: 5"), "nodes"),
        ("node_entry_scalar", (NODE10, "node ten"), "nodes[1]"),
        ("node_id_float", (NODE10, "{id: 1.5, x: 0.2}"), "nodes[1].id"),
        ("node_id_string", (NODE10, "{id: '10', x: 0.2}"), "nodes[1].id"),
        ("node_x_list", (NODE10, "{id: 10, x: [0.2]}"), "nodes[1].x"),
        ("line_count_text", ("count: 5", "count: five"), "nodes[0].line.count"),
        ("line_start_short", ("start: [0, 0, 0]", "start: [0, 0]"), "nodes[0].line.start"),
        ("line_start_scalar", ("start: [0, 0, 0]", "start: 0"), "nodes[0].line.start"),
        ("spools_list", ("  shaft: {speed_ratio: 1.0}", "  - shaft"), "spools"),
        ("speed_ratio_text", ("speed_ratio: 1.0", "speed_ratio: fast"),
         "spools.shaft.speed_ratio"),
        ("elements_mapping", "elements", "elements"),
        ("element_scalar", (B1, "bearing"), "elements[2]"),
        ("element_type_int", (B1, "{type: 5, nodes: [1], k: 1.0e7}"), "elements[2].type"),
        ("beam_diameter_list", (BEAM, "outer_diameter: [20 mm]"),
         "elements[0].outer_diameter"),
        ("chain_scalar", (CHAIN, "chain: 5"), "elements[0].chain"),
        ("chain_short_list", (CHAIN, "chain: [1]"), "elements[0].chain"),
        ("chain_first_text", (CHAIN, "chain: {first: one, last: 5}"),
         "elements[0].chain.first"),
        ("bearing_nodes_scalar", (B1, "{type: bearing, nodes: 1, k: 1.0e7}"),
         "elements[2].nodes"),
        ("bearing_nodes_three", (B1, "{type: bearing, nodes: [1, 2, 3], k: 1.0e7}"),
         "elements[2].nodes"),
        ("disc_mass_mapping", (DISC, "{type: disc, node: 3, mass: {a: 1}}"), "elements[1].mass"),
        ("beam_bool_text", (BEAM, BEAM + "\n    shear_deformation: maybe"),
         "elements[0].shear_deformation"),
        ("suspension_dofs_string", (ST, "{type: stator_suspension, node: 10, directions: uy, "
                                        "ky: 1.0}"), "elements[4].directions"),
        ("suspension_dofs_bad", (ST, "{type: stator_suspension, node: 10, directions: [uy, uq],"
                                     " ky: 1.0}"), "elements[4].directions[1]"),
        ("suspension_dofs_twice", (ST, "{type: stator_suspension, node: 10, directions: [uy, "
                                       "uy], ky: 1.0}"), "elements[4].directions[1]"),
        ("law_choice", (RUB, RUB.replace("mu: 0.1", "law: hertz")), "elements[5].law"),
        ("constraints_mapping", ("  - " + CONS, "  node: 1"), "constraints"),
        ("constraint_dofs_int", (CONS, "{nodes: [1], dofs: 5}"), "constraints[0].dofs"),
        ("constraint_dofs_unknown", (CONS, "{nodes: [1], dofs: [ux, uw]}"),
         "constraints[0].dofs[1]"),
        ("constraint_both", (CONS, "{node: 1, nodes: [2], dofs: all}"), "constraints[0]"),
        ("excitation_list", "excitation", "excitation"),
        ("unbalance_mapping", ("  unbalance:\n    - " + UNB, "  unbalance:\n    node: 3"),
         "excitation.unbalance"),
        ("unbalance_me_text", ("me: 1.0e-4", "me: heavy"), "excitation.unbalance[0].me"),
        ("force_dof_bad", (FORCE, "{node: 3, dof: uq, value: 1.0}"),
         "excitation.forces[0].dof"),
        ("gravity_short", ("  forces:", "  gravity: [0, -9.81]\n  forces:"),
         "excitation.gravity"),
        ("outputs_list", ("  disc: {node: 3}", "  - disc"), "outputs"),
        ("output_scalar", ("disc: {node: 3}", "disc: 3"), "outputs.disc"),
        ("output_pair_bad", ("disc: {node: 3}", "disc: {node: 3, dofs: [ux, uy]}"),
         "outputs.disc.dofs"),
        ("analysis_scalar", ("  modes: 6", "  - 6"), "analysis"),
        ("analysis_modes_float", ("modes: 6", "modes: 2.5"), "analysis.modes"),
        ("modal_damping_scalar", ("modal_damping:\n  ratios:\n    - {mode: 1, ratio: 0.02}",
                                  "modal_damping: 5"), "modal_damping"),
        ("modal_ratios_scalar", ("  ratios:\n    - {mode: 1, ratio: 0.02}", "  ratios: 5"),
         "modal_damping.ratios"),
        ("modal_ratio_both", ("{mode: 1, ratio: 0.02}", "{mode: 1, frequency: 10, ratio: 0.02}"),
         "modal_damping.ratios[0]"),
        ("element_name_int", (DISC, DISC.replace("name: d1", "name: 7")), "elements[1].name"),
        ("top_list", None, "a mapping of model keys"),
    ]:
        if sub is None:
            add(C(cid, T, where, text="- nodes\n- elements\n"))
        elif isinstance(sub, str):  # the whole section replaced by a wrong kind of value
            add(C(cid, T, where, text=_section(sub, f"{sub}: [1, 2]" if sub == "excitation"
                                               else f"{sub}: {{x: 1}}")))
        else:
            add(C(cid, T, where, sub=sub))

    # ---------------------------------------------------------------- missing keys
    M = "missing key"
    for cid, sub, where in [
        ("no_nodes", ("nodes:\n  - " + LINE + "\n  - " + NODE10 + "\n", ""), "nodes"),
        ("no_elements", None, "elements"),
        ("material_no_E", ("E: 211.0e9, ", ""), "materials.steel"),
        ("material_no_rho", ("rho: 7810.0, ", ""), "materials.steel"),
        ("material_no_nu_G", (", nu: 0.3", ""), "materials.steel"),
        ("node_no_id", (NODE10, "{x: 0.2}"), "nodes[1]"),
        ("node_no_x", (NODE10, "{id: 10}"), "nodes[1]"),
        ("element_no_type", (B1, "{nodes: [1], k: 1.0e7}"), "elements[2]"),
        ("beam_no_material", ("    material: steel\n", ""), "elements[0]"),
        ("bearing_no_nodes", (B1, "{type: bearing, k: 1.0e7}"), "elements[2]"),
        ("disc_no_node", (DISC, "{type: disc, mass: 2.0}"), "elements[1]"),
        ("rub_no_clearance", (RUB, RUB.replace("clearance: 1 mm, ", "")), "elements[5]"),
        ("rub_no_k_c", (RUB, RUB.replace("k_c: 1.0e7, ", "")), "elements[5]"),
        ("constraint_no_dofs", (CONS, "{nodes: [1]}"), "constraints[0]"),
        ("constraint_no_node", (CONS, "{dofs: all}"), "constraints[0]"),
        ("line_no_count", ("count: 5, ", ""), "nodes[0].line"),
        ("line_no_end", (", end: [0.4, 0, 0]", ""), "nodes[0].line"),
        ("unbalance_no_node", (UNB, "{me: 1.0e-4, spool: shaft}"), "excitation.unbalance[0]"),
        ("unbalance_no_me", (UNB, "{node: 3, spool: shaft}"), "excitation.unbalance[0]"),
        ("force_no_value", (FORCE, "{node: 3, dof: uy}"), "excitation.forces[0]"),
        ("output_no_node", ("disc: {node: 3}", "disc: {dofs: [uy, uz]}"), "outputs.disc"),
        ("modal_ratio_no_ratio", ("{mode: 1, ratio: 0.02}", "{mode: 1}"),
         "modal_damping.ratios[0]"),
        ("type_null", (B1, "{type: , nodes: [1], k: 1.0e7}"), "elements[2]"),
        ("E_null", ("E: 211.0e9", "E: "), "materials.steel.E"),
        ("empty_file", None, "the model is empty"),
        ("empty_mapping", None, "missing required key"),
        ("nodes_empty", ("nodes:\n  - " + LINE + "\n  - " + NODE10, "nodes:"), "nodes"),
        ("comments_only", None, "the model is empty"),
    ]:
        if cid == "no_elements":
            add(C(cid, M, where, text=BASE[:BASE.index("elements:")]))
        elif cid == "empty_file":
            add(C(cid, M, where, text=""))
        elif cid == "empty_mapping":
            add(C(cid, M, where, text="{}\n"))
        elif cid == "comments_only":
            add(C(cid, M, where, text="# nothing here\n# at all\n"))
        else:
            add(C(cid, M, where, sub=sub))

    # ---------------------------------------------------------------- unknown keys / typos
    U = "unknown key"
    for cid, sub, where in [
        ("top_node", ("nodes:", "node:"), "node"),
        ("top_element", ("elements:", "element:"), "element"),
        ("top_outputz", ("outputs:", "outputz:"), "outputz"),
        ("beam_materail", ("    material: steel", "    materail: steel"), "elements[0].materail"),
        ("beam_outer_diamter", (BEAM, "outer_diamter: 20 mm"), "elements[0].outer_diamter"),
        ("beam_spoool", ("    spool: shaft", "    spoool: shaft"), "elements[0].spoool"),
        ("material_Ee", ("E: 211.0e9", "Ee: 211.0e9"), "materials.steel.Ee"),
        ("node_xx", (NODE10, "{id: 10, xx: 0.2}"), "nodes[1].xx"),
        ("line_cout", ("count: 5", "cout: 5"), "nodes[0].line.cout"),
        ("line_and_id", (LINE, LINE + "\n    id: 3"), "nodes[0]"),
        ("excitation_unbalanse", ("  unbalance:", "  unbalanse:"), "excitation.unbalanse"),
        ("unbalance_mee", ("me: 1.0e-4", "mee: 1.0e-4"), "excitation.unbalance[0].mee"),
        ("output_nod", ("disc: {node: 3}", "disc: {nod: 3}"), "outputs.disc.nod"),
        ("analysis_mode", ("  modes: 6", "  mode: 6"), "analysis.mode"),
        ("modal_ratio_typo", ("{mode: 1, ratio: 0.02}", "{mode: 1, ration: 0.02}"),
         "modal_damping.ratios[0].ration"),
        ("type_typo", ("type: timoshenko_beam", "type: timoshenko_bem"), "elements[0].type"),
        ("type_case", (DISC, DISC.replace("type: disc", "type: Disc")), "elements[1].type"),
        ("constraint_dof", (CONS, "{nodes: [1], dof: [ux]}"), "constraints[0].dof"),
        ("spool_undefined", ("    spool: shaft", "    spool: shafts"), "elements[0].spool"),
        ("material_undefined", ("    material: steel", "    material: steal"),
         "elements[0].material"),
        ("unbalance_spool_undefined", (UNB, UNB.replace("spool: shaft", "spool: hp")),
         "excitation.unbalance[0].spool"),
        ("chain_on_disc", (DISC, "{type: disc, chain: {first: 1, last: 5}, mass: 1.0}"),
         "elements[1].chain"),
        ("chain_and_nodes", (CHAIN, CHAIN + "\n    nodes: [1, 2]"), "elements[0]"),
        ("duplicate_element_name", ("name: b2", "name: b1"), "elements[3].name"),
    ]:
        add(C(cid, U, where, sub=sub))

    # ---------------------------------------------------------------- bad units
    B = "bad unit"
    for cid, sub, where in [
        ("diameter_mmm", (BEAM, "outer_diameter: 20 mmm"), "elements[0].outer_diameter"),
        ("diameter_rpm", (BEAM, "outer_diameter: 20 rpm"), "elements[0].outer_diameter"),
        ("diameter_two_markers", (BEAM, "outer_diameter: 20 mm mm"),
         "elements[0].outer_diameter"),
        ("reference_speed_mm", ("reference_speed: 100.0", "reference_speed: 100 mm"),
         "reference_speed"),
        ("speed_range_rpms", ("speed_range: [0, 3000 rpm]", "speed_range: [0, 3000 rpms]"),
         "speed_range[1]"),
        ("phase_degs", ("phase: 0 deg", "phase: 90 degs"), "excitation.unbalance[0].phase"),
        ("node_x_kg", (NODE10, "{id: 10, x: 1 kg}"), "nodes[1].x"),
        ("clearance_hz", ("clearance: 1 mm", "clearance: 1 Hz"), "elements[5].clearance"),
        ("me_grams", ("me: 1.0e-4", "me: 1 g"), "excitation.unbalance[0].me"),
        ("E_gpa", ("E: 211.0e9", "E: 211 GPa"), "materials.steel.E"),
        ("rho_units", ("rho: 7810.0", "rho: 7810 kg/m3"), "materials.steel.rho"),
        ("line_end_units", ("end: [0.4, 0, 0]", "end: [0.4 s, 0, 0]"), "nodes[0].line.end[0]"),
    ]:
        add(C(cid, B, where, sub=sub))

    # ---------------------------------------------------------------- negative / zero / NaN / inf
    N = "non-physical value"
    for cid, sub, where in [
        ("E_negative", ("E: 211.0e9", "E: -1.0"), "materials.steel.E"),
        ("E_zero", ("E: 211.0e9", "E: 0"), "materials.steel.E"),
        ("E_nan", ("E: 211.0e9", "E: .nan"), "materials.steel.E"),
        ("E_inf", ("E: 211.0e9", "E: .inf"), "materials.steel.E"),
        ("E_nan_text", ("E: 211.0e9", "E: 'nan'"), "materials.steel.E"),
        ("rho_negative", ("rho: 7810.0", "rho: -7810"), "materials.steel.rho"),
        ("nu_above_half", ("nu: 0.3", "nu: 0.6"), "materials.steel.nu"),
        ("nu_minus_one", ("nu: 0.3", "nu: -1.0"), "materials.steel.nu"),
        ("G_zero", ("nu: 0.3", "G: 0"), "materials.steel.G"),
        ("diameter_zero", (BEAM, "outer_diameter: 0"), "elements[0].outer_diameter"),
        ("diameter_negative", (BEAM, "outer_diameter: -20 mm"), "elements[0].outer_diameter"),
        ("diameter_nan", (BEAM, "outer_diameter: .nan"), "elements[0].outer_diameter"),
        ("diameter_inf", (BEAM, "outer_diameter: .inf"), "elements[0].outer_diameter"),
        ("inner_ge_outer", (BEAM, BEAM + "\n    inner_diameter: 25 mm"), "elements[0]"),
        ("disc_mass_negative", ("mass: 2.0", "mass: -2.0"), "elements[1].mass"),
        ("bearing_k_nan", ("k: 1.0e7, c: 100.0}", "k: .nan, c: 100.0}"), "elements[2].k"),
        ("bearing_c_inf", ("k: 1.0e7, c: 100.0}", "k: 1.0e7, c: .inf}"), "elements[2].c"),
        ("clearance_zero", ("clearance: 1 mm", "clearance: 0"), "elements[5].clearance"),
        ("clearance_negative", ("clearance: 1 mm", "clearance: -1 mm"),
         "elements[5].clearance"),
        ("k_c_negative", ("k_c: 1.0e7", "k_c: -1.0e7"), "elements[5].k_c"),
        ("mu_negative", ("mu: 0.1", "mu: -0.1"), "elements[5].mu"),
        ("me_negative", ("me: 1.0e-4", "me: -1.0e-4"), "excitation.unbalance[0].me"),
        ("reference_speed_negative", ("reference_speed: 100.0", "reference_speed: -1"),
         "reference_speed"),
        ("speed_range_negative", ("speed_range: [0, 3000 rpm]", "speed_range: [-1, 2]"),
         "speed_range[0]"),
        ("speed_range_inf", ("speed_range: [0, 3000 rpm]", "speed_range: [0, .inf]"),
         "speed_range[1]"),
        ("modal_ratio_above_one", ("ratio: 0.02", "ratio: 1.5"), "modal_damping.ratios[0].ratio"),
        ("modal_ratio_negative", ("ratio: 0.02", "ratio: -0.1"), "modal_damping.ratios[0].ratio"),
        ("modal_mode_zero", ("{mode: 1,", "{mode: 0,"), "modal_damping.ratios[0].mode"),
        ("analysis_modes_zero", ("modes: 6", "modes: 0"), "analysis.modes"),
        ("analysis_modes_negative", ("modes: 6", "modes: -3"), "analysis.modes"),
        ("speed_ratio_nan", ("speed_ratio: 1.0", "speed_ratio: .nan"),
         "spools.shaft.speed_ratio"),
        ("line_count_one", ("count: 5", "count: 1"), "nodes[0].line.count"),
        ("line_count_zero", ("count: 5", "count: 0"), "nodes[0].line.count"),
        ("line_count_negative", ("count: 5", "count: -5"), "nodes[0].line.count"),
        ("node_x_nan", (NODE10, "{id: 10, x: .nan}"), "nodes[1].x"),
        ("node_x_inf", (NODE10, "{id: 10, x: -.inf}"), "nodes[1].x"),
        ("gravity_nan", ("  forces:", "  gravity: [.nan, 0, 0]\n  forces:"),
         "excitation.gravity[0]"),
        ("force_inf", ("value: 1.0", "value: .inf"), "excitation.forces[0].value"),
        ("zero_length_beam", (NODE10, "{id: 10, x: 0.2}\n  - {id: 11, x: 0.0}\n  - "
                                      "{id: 12, x: 0.0}"), "elements[6]"),
    ]:
        if cid == "zero_length_beam":
            add(C(cid, N, "elements[6]", text=BASE.replace(NODE10, NODE10 + "\n  - {id: 11, x: 0.0}"
                                                            "\n  - {id: 12, x: 0.0}", 1)
                  .replace("constraints:", "  - {type: timoshenko_beam, nodes: [11, 12], "
                                           "material: steel, outer_diameter: 0.02}\n"
                                           "constraints:", 1)))
        else:
            add(C(cid, N, where, sub=sub))

    # ---------------------------------------------------------------- under/overflowing values
    F = "underflow/overflow"
    for cid, sub, where in [
        ("diameter_1e-100", (BEAM, "outer_diameter: 1.0e-100"), "elements[0]"),
        ("diameter_1e-200", (BEAM, "outer_diameter: 1.0e-200"), "elements[0]"),
        ("diameter_subnormal", (BEAM, "outer_diameter: 5.0e-320"), "elements[0]"),
        ("diameter_1e200", (BEAM, "outer_diameter: 1.0e200"), "elements[0]"),
        ("E_1e-300", ("E: 211.0e9", "E: 1.0e-300"), "elements[0]"),
        ("E_1e300", ("E: 211.0e9", "E: 1.0e300"), "elements[0]"),
        ("rho_1e300", ("rho: 7810.0", "rho: 1.0e300"), "elements[0]"),
        ("general_area_tiny", (BEAM, "area: 1.0e-300\n    Iy: 1.0e-300\n    Iz: 1.0e-300\n"
                                     "    J: 1.0e-300"), "elements[0]"),
        ("line_end_huge", ("end: [0.4, 0, 0]", "end: [1.0e300, 0, 0]"), "elements[0]"),
        ("E_overflow_literal", ("E: 211.0e9", "E: 1.0e999"), "materials.steel.E"),
        ("bearing_k_huge", ("k: 1.0e7, c: 100.0}", "k: 1.0e308, c: 100.0}"), "elements[2]"),
    ]:
        add(C(cid, F, where, sub=sub))

    # ---------------------------------------------------------------- node ids
    I = "node id"
    for cid, sub, where in [
        ("id_2_60", (NODE10, "{id: 1152921504606846976, x: 0.2}"), "nodes[1].id"),
        ("id_2_63", (NODE10, "{id: 9223372036854775808, x: 0.2}"), "nodes[1].id"),
        ("id_2_70", (NODE10, "{id: 1180591620717411303424, x: 0.2}"), "nodes[1].id"),
        ("id_negative", (NODE10, "{id: -10, x: 0.2}"), "nodes[1].id"),
        ("id_huge_negative", (NODE10, "{id: -4611686018427387904, x: 0.2}"), "nodes[1].id"),
        ("id_duplicate", (NODE10, "{id: 3, x: 0.2}"), "nodes[1]"),
        ("id_bool", (NODE10, "{id: true, x: 0.2}"), "nodes[1].id"),
        ("id_float_1e3", (NODE10, "{id: 1e3, x: 0.2}"), "nodes[1].id"),
        ("line_overlap", (NODE10, "line: {first_id: 3, count: 3, start: [0, 1, 0], "
                                  "end: [1, 1, 0]}"), "nodes[1]"),
        ("line_first_id_huge", ("first_id: 1,", "first_id: 1152921504606846974,"),
         "nodes[0].line"),
    ]:
        add(C(cid, I, where, sub=sub))

    # ---------------------------------------------------------------- dangling node references
    D = "dangling node"
    for cid, sub, where in [
        ("bearing_node_99", ("nodes: [1], k: 1.0e7", "nodes: [99], k: 1.0e7"),
         "elements[2].nodes[0]"),
        ("disc_node_99", ("node: 3, mass: 2.0", "node: 99, mass: 2.0"), "elements[1].node"),
        ("chain_last_9", (CHAIN, "chain: {first: 1, last: 9}"), "elements[0].chain"),
        ("chain_list_99", (CHAIN, "chain: [1, 2, 99]"), "elements[0].chain[2]"),
        ("constraint_node_99", (CONS, "{nodes: [1, 99], dofs: [ux]}"), "constraints[0].nodes[1]"),
        ("unbalance_node_99", (UNB, UNB.replace("node: 3", "node: 99")),
         "excitation.unbalance[0].node"),
        ("output_node_99", ("disc: {node: 3}", "disc: {node: 99}"), "outputs.disc.node"),
        ("rub_stator_99", (RUB, RUB.replace("stator_node: 10", "stator_node: 99")),
         "elements[5].stator_node"),
        ("suspension_to_99", (ST, ST.replace("node: 10,", "node: 10, to_node: 99,")),
         "elements[4].to_node"),
        ("force_node_99", (FORCE, "{node: 99, dof: uy, value: 1.0}"),
         "excitation.forces[0].node"),
        ("beam_nodes_same", (CHAIN, "nodes: [2, 2]"), "elements[0]"),
    ]:
        add(C(cid, D, where, sub=sub))

    # ---------------------------------------------------------------- mesh files
    G = "bad mesh file"
    mesh_text = BASE.replace("  - " + NODE10, MESH_NODES, 1)
    cells = "  - {type: timoshenko_beam, cells: {file: m.vtu, cell_type: line}, material: steel, " \
            "outer_diameter: 0.02}\n"
    mesh_cells = mesh_text.replace("constraints:", cells + "constraints:", 1)
    add(C("mesh_missing", G, "nodes[2].mesh.file", text=mesh_text))
    add(C("mesh_empty", G, "nodes[2].mesh.file", text=mesh_text, files={"m.vtu": b""}))
    add(C("mesh_garbage", G, "nodes[2].mesh.file", text=mesh_text,
          files={"m.vtu": b"\x00\x01garbage" * 50}))
    add(C("mesh_truncated_xml", G, "nodes[2].mesh.file", text=mesh_text,
          files={"m.vtu": b"<?xml version='1.0'?><VTKFile type='UnstructuredGrid'><Unstr"}))
    add(C("mesh_unknown_ext", G, "nodes[2].mesh.file",
          text=mesh_text.replace("m.vtu", "m.foo"), files={"m.foo": b"1 2 3\n"}))
    add(C("mesh_directory", G, "nodes[2].mesh.file", text=mesh_text, files={"m.vtu": "dir"}))
    add(C("mesh_msh_garbage", G, "nodes[2].mesh.file",
          text=mesh_text.replace("m.vtu", "m.msh"), files={"m.msh": b"$MeshFormat\n4.1 0 8\n"}))
    add(C("mesh_twice", G, "nodes[3].mesh.file",
          text=mesh_text.replace(MESH_NODES, MESH_NODES + "\n  - mesh: {file: m.vtu, "
                                 "first_id: 200}", 1), files={"m.vtu": _vtu_line_mesh}))
    add(C("cells_not_imported", G, "elements[6].cells.file", text=BASE.replace(
        "constraints:", cells + "constraints:", 1)))
    add(C("cells_wrong_type", G, "elements[6].cells.cell_type",
          text=mesh_cells.replace("cell_type: line", "cell_type: triangle"),
          files={"m.vtu": _vtu_line_mesh}))
    add(C("cells_triangle_for_beam", G, "elements[6].cells.cell_type",
          text=mesh_cells.replace("cell_type: line", "cell_type: triangle"),
          files={"m.vtu": lambda p: _vtu_line_mesh(p, 3, "triangle")}))
    add(C("cells_index_out_of_range", G, "m.vtu", text=mesh_cells,
          files={"m.vtu": _vtu_bad_index}))
    add(C("mesh_nan_points", G, "m.vtu", text=mesh_text, files={"m.vtu": _vtu_nan_points}))
    add(C("mesh_first_id_clash", G, "nodes[2]", text=mesh_text.replace("first_id: 100",
                                                                        "first_id: 2"),
          files={"m.vtu": _vtu_line_mesh}))
    add(C("mesh_file_int", G, "nodes[2].mesh.file", text=mesh_text.replace("file: m.vtu",
                                                                            "file: 5")))

    # ---------------------------------------------------------------- YAML syntax
    S = "YAML syntax"
    add(C("tab_indent", S, "model.yaml:5:1", sub=("  steel:", "\tsteel:")))
    add(C("unclosed_bracket", S, "model.yaml:9:68", sub=("end: [0.4, 0, 0]}", "end: [0.4, 0, 0}")))
    add(C("unclosed_quote", S, "model.yaml:36:1", sub=("name: corpus_base", "name: 'corpus_base")))
    add(C("bad_indent", S, "model.yaml:6:3", sub=("  steel:", "    steel:\n  E: 1")))
    add(C("duplicate_key", S, "reference_speed", sub=("reference_speed: 100.0",
                                                      "reference_speed: 100.0\nreference_speed: 2")))
    add(C("duplicate_key_in_element", S, "elements[2].k", sub=("k: 1.0e7, c: 100.0}",
                                                               "k: 1.0e7, k: 2, c: 100.0}")))
    add(C("complex_key", S, "model.yaml:2:3", sub=("reference_speed: 100.0", "? [a, b]\n: 1")))
    add(C("stray_colon", S, "model.yaml:1:8", sub=("name: corpus_base", "name: a: b")))
    add(C("list_in_mapping", S, "model.yaml:3:1", sub=("reference_speed: 100.0",
                                            "reference_speed: 100.0\n- item")))
    add(C("two_documents", S, "model.yaml:36:1", text=BASE + "---\nname: second\n"))
    add(C("nul_byte", S, "model.yaml:1:8", data=b"name: a\x00b\n" + BASE.encode()))
    add(C("deep_nesting", S, "nested too deeply", text="name: " + "[" * 20000 + "]" * 20000
          + "\n"))
    add(C("deep_mapping_nesting", S, "nested too deeply", text="name: " + "{a: " * 20000
          + "1" + "}" * 20000 + "\n"))
    add(C("bom_in_middle", S, "model.yaml:8:1", data=BASE.encode().replace(b"nodes:", b"\xef\xbb\xbfnodes:", 1)))
    add(C("control_char", S, "model.yaml:1:8", data=b"name: a\x07b\n" + BASE.encode()))
    add(C("unicode_line_separator", S, "model.yaml:3:1",
          data=BASE.encode().replace(b"corpus_base", b"corpus\xe2\x80\xa8base", 1)))

    # ---------------------------------------------------------------- tags
    Tg = "YAML tag"
    add(C("tag_python_apply", Tg, "name", sub=("name: corpus_base",
                                              "name: !!python/object/apply:os.system ['true']")))
    add(C("tag_python_name", Tg, "reference_speed", sub=("reference_speed: 100.0",
                                                         "reference_speed: !!python/name:os.system")))
    add(C("tag_str", Tg, "materials.steel.E", sub=("E: 211.0e9", "E: !!str 211.0e9")))
    add(C("tag_custom", Tg, "elements[2]", sub=(B1, "!bearing " + B1)))
    add(C("tag_binary", Tg, "name", sub=("name: corpus_base", "name: !!binary aGVsbG8=")))
    add(C("tag_on_key", Tg, "model.yaml:2:1", sub=("reference_speed: 100.0",
                                         "!!str reference_speed: 100.0")))
    add(C("tag_set", Tg, "outputs", sub=("outputs:\n  disc: {node: 3}",
                                        "outputs: !!set {disc}")))
    add(C("tag_verbatim", Tg, "name", sub=("name: corpus_base",
                                          "name: !<tag:yaml.org,2002:python/none> x")))

    # ---------------------------------------------------------------- aliases
    A = "alias"
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi"))
    add(C("billion_laughs", A, "aliases", text=laughs + BASE.replace("name: corpus_base",
                                                                       "name: corpus_base", 1)
          .replace("description", "x") + "description: *i\n"))
    add(C("recursive_alias", A, "recursive alias", sub=("reference_speed: 100.0",
                                                       "reference_speed: &r [*r]")))
    add(C("merge_scalar", A, "merge key", sub=(STEEL, "steel: {<<: 5, E: 1.0, rho: 1.0, "
                                                      "nu: 0.3}")))
    add(C("alias_undefined", A, "model.yaml:14:15", sub=("    material: steel", "    material: *nope")))
    add(C("alias_wrong_type", A, "elements[0].material", sub=(
        "  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}",
        "  steel: &st {E: 211.0e9, rho: 7810.0, nu: 0.3}")))
    out[-1].sub = None
    out[-1].text = BASE.replace("  steel: {E", "  steel: &st {E", 1).replace(
        "    material: steel", "    material: *st", 1)
    add(C("merge_fanout_bomb", A, "aliases", text="base: &b {" + ", ".join(
        f"k{i}: [{', '.join(['1'] * 1000)}]" for i in range(10)) + "}\n" + "".join(
        f"c{j}: &c{j} [" + ", ".join([f"*{'b' if j == 0 else 'c' + str(j - 1)}"] * 40) + "]\n"
        for j in range(3)) + "nodes: *c2\nelements: []\n"))

    # ---------------------------------------------------------------- encodings
    E = "not UTF-8"
    add(C("latin1", E, "not UTF-8", data=BASE.replace("name: corpus_base",
                                                      "name: corpus_base\ndescription: caf\u00e9")
          .encode("latin-1")))
    add(C("utf16", E, "not UTF-8", data=BASE.encode("utf-16")))
    add(C("binary_garbage", E, "not UTF-8", data=bytes(range(256)) * 4))
    add(C("invalid_continuation", E, "not UTF-8", data=b"name: ok\ndescription: \xe2\x28\xa1\n"
          + BASE.encode()))
    add(C("gzip_file", E, "not UTF-8", data=b"\x1f\x8b\x08\x00" + bytes(200)))

    # ---------------------------------------------------------------- huge generators
    H = "huge generator"
    add(C("line_count_1e9", H, "nodes[0].line.count", sub=("count: 5", "count: 1000000000")))
    add(C("line_count_2_62", H, "nodes[0].line.count", sub=("count: 5",
                                                           "count: 4611686018427387904")))
    add(C("chain_last_1e9", H, "elements[0].chain", sub=(CHAIN, "chain: {first: 1, "
                                                                "last: 1000000000}")))
    add(C("chain_last_2_62", H, "elements[0].chain", sub=(CHAIN, "chain: {first: -4611686018427387904, "
                                                                 "last: 4611686018427387904}")))
    add(C("flexible_ring_points", H, "elements[6].points", text=BASE.replace(
        "constraints:", "  - {type: flexible_ring_contact, inner: [1, 2, 3], outer: [10, 4, 5], "
        "points: 1000000000000, k_c: 1.0}\nconstraints:", 1)))
    add(C("blade_count", H, "elements[6].blades", text=BASE.replace(
        "constraints:", "  - {type: blade_casing_contact, disc_node: 3, blades: 1000000000000, "
        "blade_length: 0.1, casing_radius: 0.2, k_c: 1.0}\nconstraints:", 1)))
    add(C("ring_block_huge", H, "elements[5].block|elements[5]", sub=(RUB, RUB.replace(
        "mu: 0.1", "mu: 0.1, block: 1000000000000"))))
    add(C("analysis_modes_huge", H, "analysis.modes", sub=("modes: 6", "modes: 1000000000000")))
    add(C("modal_damping_modes_huge", H, "modal_damping", sub=(
        "  ratios:\n    - {mode: 1, ratio: 0.02}", "  default: 0.01\n  modes: 1000000000000")))

    # ---------------------------------------------------------------- bad --set overrides
    O = "bad --set"
    for cid, ov, where in [
        ("set_no_equals", ["elements[0].outer_diameter"], "--set"),
        ("set_index_out_of_range", ["elements[99].k=1"], "--set elements[99].k"),
        ("set_negative_index", ["elements[-1].k=1"], "--set elements[-1].k=1"),
        ("set_E_text", ["materials.steel.E=abc"], "--set materials.steel.E=abc"),
        ("set_E_negative", ["materials.steel.E=-1"], "--set materials.steel.E=-1"),
        ("set_list_without_index", ["nodes.x=1"], "--set nodes.x"),
        ("set_tag", ["elements[0].outer_diameter=!!python/object:os.system x"],
         "--set elements[0].outer_diameter"),
        ("set_empty_path", ["=5"], "--set =5"),
        ("set_double_dot", ["elements[0]..x=1"], "--set elements[0]..x=1"),
        ("set_typo", ["materials.stel.E=1"], "--set materials.stel.E"),
        ("set_unclosed", ["reference_speed=[1"], "--set reference_speed=[1"),
        ("set_chain_huge", ["elements[0].chain.last=1000000000"], "elements[0].chain"),
        ("set_line_count_huge", ["nodes[0].line.count=1000000000"], "nodes[0].line.count"),
        ("set_unknown_key", ["elements[1].masss=1"], "elements[1].masss"),
        ("set_nan", ["elements[2].k=.nan"], "elements[2].k"),
        ("set_node_id_huge", ["nodes[1].id=1152921504606846976"], "nodes[1].id"),
        ("set_diameter_underflow", ["elements[0].outer_diameter=1e-100"], "elements[0]"),
        ("set_index_on_mapping", ["materials[0].E=1"], "--set materials[0].E"),
        ("set_alias", ["name=*a"], "--set name=*a"),
        ("set_bad_unit", ["elements[0].outer_diameter=20 mmm"], "elements[0].outer_diameter"),
    ]:
        add(C(cid, O, where, overrides=ov))
    return out


CASES = _cases()


def explicit_model(n_elements: int) -> str:
    """A valid chain of ``n_elements`` beams with every node and element written out (no
    line/chain generators): ~10 YAML values per element (tests and benchmarks/io.py)."""
    lines = ["materials: {steel: {E: 2.0e11, rho: 7800.0, nu: 0.3}}", "nodes:"]
    lines += [f"  - {{id: {i}, x: {i * 1e-3!r}}}" for i in range(1, n_elements + 2)]
    lines += ["elements:"]
    lines += [f"  - {{type: timoshenko_beam, nodes: [{i}, {i + 1}], material: steel, "
              "outer_diameter: 0.01}" for i in range(1, n_elements + 1)]
    return "\n".join(lines) + "\n"
