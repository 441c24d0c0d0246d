"""Schemas of the sections of a YAML model (see ``docs/model-format.md``): the top-level keys
and, per section, its keys as :class:`~windmill_fe.element.Field` tables (kind, unit, check,
default). Element entries take their class's ``fields`` plus
:data:`~windmill_fe.element.COMMON_FIELDS`.
"""
from __future__ import annotations

from windmill_fe.element import Field
from windmill_fe.io.analysis import WINDMILLING_FIELDS
from windmill_fe.model import DOF_NAMES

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
    **WINDMILLING_FIELDS,   # the windmilling job's keys (windmill_fe/io/analysis.py)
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
#: the DOF pairs a two-DOF output may name (lateral displacements, lateral rotations)
OUTPUT_PAIRS = (("uy", "uz"), ("ry", "rz"))
#: keys of an element entry that generate several elements from one entry
EXPANSIONS = ("chain", "cells")
