"""YAML model input with located errors, and mesh import.

- :func:`load_model` — a YAML file, a shipped model name or YAML text -> :class:`Model`;
  every problem is reported together in one :class:`~windmill_fe.errors.ModelError`, each as
  ``file:line:column: yaml.path: message``.
- :func:`apply_overrides` — ``PATH=VALUE`` edits (the CLI's ``--set``) of a composed tree.
- :func:`shipped_models` — names of the models that ship with the package
  (:func:`shipped_model_path` — the file of one).
- :func:`compose` — YAML text -> (plain values, :class:`Locator` of their positions).
- :func:`to_si` — ``"3000 rpm"`` and other unit-marked values -> SI floats.
"""
from windmill_fe.io.loader import load_model
from windmill_fe.io.mesh import MeshData, MeshError, read_mesh
from windmill_fe.io.overrides import apply_overrides, parse_override
from windmill_fe.io.sources import shipped_model_path, shipped_models
from windmill_fe.io.units import UNITS, UnitError, to_si
from windmill_fe.io.yamlnodes import Loc, Locator, compose, format_path

__all__ = ["load_model", "apply_overrides", "parse_override", "shipped_models",
           "shipped_model_path", "compose", "Loc", "Locator", "format_path", "to_si", "UNITS",
           "UnitError", "read_mesh", "MeshData", "MeshError"]
