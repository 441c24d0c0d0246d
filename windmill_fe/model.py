"""Pure model data: nodes, materials, spools, constraints, excitation, outputs.

Axes: x is the spin axis; y, z span the radial plane. Every node carries up to six DOFs
``ux, uy, uz, rx, ry, rz`` (SI units: m and rad). A DOF is the pair ``(node_id, name)``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from windmill_fe.errors import Problem

DOF_NAMES: tuple[str, ...] = ("ux", "uy", "uz", "rx", "ry", "rz")
LATERAL_DOFS: tuple[str, ...] = ("uy", "uz", "ry", "rz")
Dof = tuple[int, str]


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material. E, G in Pa; rho in kg/m^3; nu dimensionless."""

    name: str
    E: float
    rho: float
    nu: float = 0.3
    G_given: float | None = None

    @property
    def G(self) -> float:
        """Shear modulus [Pa]: given explicitly, else E / (2 (1 + nu))."""
        return self.G_given if self.G_given is not None else self.E / (2.0 * (1.0 + self.nu))


@dataclass(frozen=True)
class Node:
    id: int
    xyz: tuple[float, float, float]


@dataclass(frozen=True)
class Spool:
    """A set of elements spinning together at ``speed_ratio`` times the reference speed."""

    name: str
    speed_ratio: float = 1.0


@dataclass(frozen=True)
class Unbalance:
    """Unbalance m·e [kg m] at ``node`` on ``spool``, angular position ``phase`` [rad] at φ = 0."""

    node: int
    spool: str
    me: float
    phase: float = 0.0


@dataclass(frozen=True)
class NodalForce:
    """Constant force [N] / moment [N m] on one DOF (side load, weight)."""

    node: int
    dof: str
    value: float


@dataclass(frozen=True)
class Output:
    """A named output: a lateral pair (radial whirl r = uy + i uz) or a single DOF."""

    name: str
    node: int
    dofs: tuple[str, ...]  # ("uy", "uz") for radial, or one DOF name


@dataclass(frozen=True)
class ModalRatio:
    """One ``modal_damping.ratios`` entry: damping ratio ``ratio`` (dimensionless) of the
    undamped flexible mode cluster nearest to ``frequency`` [rad/s], or of cluster ``mode``
    (1-based, distinct flexible frequencies at speed 0, lowest first). ``path`` locates it."""

    ratio: float
    frequency: float | None = None
    mode: int | None = None
    path: str = ""


@dataclass(frozen=True)
class ModalDamping:
    """YAML ``modal_damping:``: viscous modal damping C_modal = Σ_k 2 ζ_k ω_k (M φ_k)(M φ_k)ᵀ
    added to C at assembly (:func:`windmill_fe.system.assembly.modal_damping_matrix`). ``default`` ζ
    applies to the other flexible clusters among the lowest ``modes`` (None: only the listed
    ones)."""

    ratios: tuple[ModalRatio, ...] = ()
    default: float | None = None
    modes: int | None = None
    path: str = "modal_damping"


@dataclass
class Model:
    """Everything an FE model is, before assembly. Built by :func:`windmill_fe.io.load_model`
    or directly in Python."""

    name: str = "model"
    nodes: dict[int, Node] = field(default_factory=dict)
    materials: dict[str, Material] = field(default_factory=dict)
    elements: list[Any] = field(default_factory=list)
    spools: dict[str, Spool] = field(default_factory=dict)
    constraints: list[Dof] = field(default_factory=list)
    unbalances: list[Unbalance] = field(default_factory=list)
    forces: list[NodalForce] = field(default_factory=list)
    gravity: tuple[float, float, float] | None = None
    outputs: dict[str, Output] = field(default_factory=dict)
    reference_speed: float = 0.0  # rad/s, the default speed of analyses
    speed_range: tuple[float, float] | None = None  # rad/s, default sweep of campbell/response
    analysis: dict[str, Any] = field(default_factory=dict)  # YAML `analysis:` (SI), CLI defaults
    modal_damping: ModalDamping | None = None  # YAML `modal_damping:`, added to C at assembly
    source: str | None = None  # the file it came from, if any
    raw: dict | None = None  # the validated YAML document (for write-back)
    description: str = ""
    #: YAML path string -> (file, line, column); set by the loader so later stages (assembly)
    #: can locate their problems in the file
    locate: Callable[[str], tuple[str | None, int | None, int | None]] | None = field(
        default=None, repr=False, compare=False)

    def problem(self, path: str, message: str) -> Problem:
        """A :class:`Problem` at YAML ``path``, located in the source file when known."""
        file, line, col = self.locate(path) if self.locate else (self.source, None, None)
        return Problem(message, path=path, file=file, line=line, column=col)

    def coords(self, node_ids) -> np.ndarray:
        """Coordinates [m] of the given node ids, shape (n, 3)."""
        return np.array([self.nodes[int(i)].xyz for i in np.atleast_1d(node_ids)], dtype=float)

    def spool_ratio(self, spool: str | None) -> float:
        if spool is None:
            return 0.0
        return self.spools[spool].speed_ratio


# ----------------------------------------------------------------------------- content hash

def _canonical(value):
    """JSON form of a value ``json`` cannot write itself (the ``default`` hook of
    :func:`model_hash`): numpy arrays and scalars as lists / numbers, dataclasses (Material,
    Output, ...) as their class name and compared fields, sets sorted, elements as type,
    class, name, spool, group and params, anything else by its repr."""
    from dataclasses import fields as dc_fields, is_dataclass
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, complex):
        return [value.real, value.imag]
    if is_dataclass(value) and not isinstance(value, type):
        return {"__class__": type(value).__name__,
                **{f.name: getattr(value, f.name) for f in dc_fields(value) if f.compare}}
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    if hasattr(value, "params") and hasattr(value, "type_name"):  # an element
        return {"type": value.type_name or type(value).__name__, "class": type(value).__name__,
                "name": value.name, "spool": value.spool, "group": value.group,
                "params": value.params}
    return repr(value)


def model_hash(model: Model) -> str:
    """A stable content hash of ``model``: the hex SHA-256 of a canonical JSON of its nodes,
    materials, elements (type, name, spool, params), spools, constraints, excitation, outputs,
    speeds, analysis and modal damping. Independent of the file it came from, its description
    and of dict order; equal for two loads of the same model, different after any change of a
    value that enters the equations (e.g. a ``--set`` override). Results record it so that a
    result is not used with another model."""
    import hashlib
    import json
    doc = {f: getattr(model, f) for f in (
        "materials", "elements", "spools", "constraints", "unbalances", "forces",
        "gravity", "outputs", "reference_speed", "speed_range", "analysis", "modal_damping")}
    doc["nodes"] = [(int(i), n.xyz) for i, n in sorted(model.nodes.items())]
    # floats are written by their shortest round-trip repr (exact); NaN/inf as NaN/Infinity
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=_canonical)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
