"""The element protocol: what the core knows about any element.

A concrete element (in the ``windmill_fe_elements`` plugin package or a third-party package)
subclasses :class:`LinearElement`, declares its YAML schema in ``fields`` and returns local
matrices in global axes on its own DOFs. Assembly groups elements by class and calls
``matrices_batch`` once per class, so an element type may vectorize over all its instances.

Conventions: matrices are in global axes (x = spin axis), SI units; ``G`` is the gyroscopic
matrix *per unit spin speed of the element's spool* [kg m^2 / rad] so that the damping term of
the equation of motion is ``C + sum_s Omega_s G_s``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Sequence

import numpy as np

from windmill_fe.element.glyphs import ContactMarkers
from windmill_fe.model import DOF_NAMES, Dof, Material

# --------------------------------------------------------------------------- schema

FIELD_KINDS = (
    "float",  # a real number (SI, or with a unit marker when ``unit`` is set)
    "int",
    "bool",
    "str",
    "choice",  # one of ``choices``
    "node",  # a node id
    "nodes",  # a list of node ids (length ``length`` if given)
    "material",  # a material name, resolved to a Material
    "floats",  # a list of reals (length ``length`` if given)
    "table",  # a list of rows, each a list of reals (``length`` columns if given)
    "dofs",  # a list of DOF names (ux .. rz)
    "mapping",  # a free mapping of str -> float (e.g. named coefficients)
    "coef",  # a real, or a list of reals (one per entry of the element's ``speeds`` table)
)


@dataclass(frozen=True)
class Field:
    """One key of an element's YAML schema.

    ``unit`` names the quantity for unit markers in YAML strings ('length', 'speed', 'angle',
    'frequency', 'mass'); ``check`` is 'positive' or 'nonnegative' for reals; ``doc`` documents it.
    """

    kind: str
    required: bool = False
    default: Any = None
    unit: str | None = None
    check: str | None = None
    choices: tuple[str, ...] = ()
    length: int | None = None
    doc: str = ""


# Keys every element accepts, handled by the loader (not declared in each schema).
COMMON_FIELDS: dict[str, Field] = {
    "type": Field("str", required=True, doc="registered element type"),
    "name": Field("str", doc="element name (default: type and index)"),
    "spool": Field("str", doc="spool the element spins with (gyroscopic terms, unbalance)"),
    "group": Field("str", doc="group label, e.g. for model updating parameters"),
}


# --------------------------------------------------------------------------- matrices

@dataclass
class ElementMatrices:
    """Local matrices of one element on its DOFs, in global axes. Any matrix may be None."""

    dofs: tuple[Dof, ...]
    M: np.ndarray | None = None
    C: np.ndarray | None = None
    K: np.ndarray | None = None
    G: np.ndarray | None = None


@dataclass
class BatchMatrices:
    """Matrices of ``n_el`` elements of one class with the same local size ``n``.

    ``dofs`` is a list of ``n_el`` DOF tuples; M, C, K, G are arrays (n_el, n, n) or None.
    """

    dofs: list[tuple[Dof, ...]]
    M: np.ndarray | None = None
    C: np.ndarray | None = None
    K: np.ndarray | None = None
    G: np.ndarray | None = None


@dataclass
class AssemblyContext:
    """What an element may ask while computing matrices.

    ``coords(ids)`` -> (n, 3) node coordinates [m]; ``speed`` is the reference speed [rad/s] used by
    speed-dependent coefficients (each element scales it by its own spool's ratio if it needs to).
    """

    coords: Callable[[Sequence[int]], np.ndarray]
    spool_ratio: Callable[[str | None], float]
    speed: float = 0.0


# --------------------------------------------------------------------------- protocol

class ElementBase:
    """What linear and nonlinear elements share: schema, identity, checks.

    Subclasses set ``type_name`` (the YAML ``type:``), ``fields`` (their schema) and
    ``summary``; ``params`` holds the validated values: SI floats, node ids (int),
    :class:`Material` objects for 'material' fields.
    """

    type_name: ClassVar[str] = ""
    fields: ClassVar[dict[str, Field]] = {}
    #: a one-line description for the YAML reference
    summary: ClassVar[str] = ""

    def __init__(self, params: dict[str, Any], name: str = "", spool: str | None = None,
                 group: str | None = None):
        self.params = dict(params)
        self.name = name or self.type_name
        self.spool = spool
        self.group = group

    @property
    def nodes(self) -> tuple[int, ...]:
        """The node ids the element connects (ground is not a node)."""
        raise NotImplementedError

    def dofs(self) -> tuple[Dof, ...]:
        raise NotImplementedError

    def check(self, ctx: AssemblyContext) -> list[tuple[str, str]]:
        """Called once node coordinates are known (by the loader and by NonlinearProblem):
        return problems as (key, message); an element may cache its geometry here."""
        return []

    @classmethod
    def cross_check(cls, params: dict[str, Any]) -> list[tuple[str, str]]:
        """Problems between several keys of one element (e.g. inner >= outer diameter)."""
        return []

    def glyphs(self, coords: Callable[[Sequence[int]], np.ndarray]) -> list:
        """What the viewer draws for this element: a list of glyphs of
        :mod:`windmill_fe.element.glyphs` (tubes, discs, rings, bands, patches ...) in model
        coordinates, ``coords(ids)`` -> (n, 3) the undeformed node coordinates [m]. The viewer
        knows no element type: an element it should draw says so here. Default: nothing."""
        return []

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} nodes={self.nodes}>"


class LinearElement(ElementBase):
    """Base of every linear element: implement :meth:`dofs` and :meth:`matrices`."""

    #: True if the matrices depend on speed (then assembly re-evaluates them per speed).
    speed_dependent: ClassVar[bool] = False

    def matrices(self, ctx: AssemblyContext) -> ElementMatrices:
        raise NotImplementedError

    @classmethod
    def contract_examples(cls) -> list[tuple[dict[int, tuple[float, float, float]],
                                             dict[str, Any], str | None]]:
        """Representative instances covering the element's variants, for the contract tests
        (``tests/test_elements_contract.py`` fails for a registered type without them).

        Each entry is ``(nodes, params, spool)``: node id -> (x, y, z) [m], validated params
        (a 'material' field holds a :class:`Material`), and the spool name or None.
        """
        raise NotImplementedError(f"{cls.__name__} ({cls.type_name!r}) defines no "
                                  "contract_examples")

    @classmethod
    def matrices_batch(cls, elements: Sequence["LinearElement"], ctx: AssemblyContext
                       ) -> list[BatchMatrices]:
        """Matrices of many elements of this class. The default loops over :meth:`matrices`
        and groups by local size; vectorized element types override it."""
        by_size: dict[int, list[ElementMatrices]] = {}
        for el in elements:
            em = el.matrices(ctx)
            by_size.setdefault(len(em.dofs), []).append(em)
        out = []
        for n, ems in by_size.items():
            def stack(attr):
                mats = [getattr(e, attr) for e in ems]
                if all(m is None for m in mats):
                    return None
                return np.stack([np.zeros((n, n)) if m is None else np.asarray(m, float)
                                 for m in mats])
            out.append(BatchMatrices([e.dofs for e in ems], stack("M"), stack("C"),
                                     stack("K"), stack("G")))
        return out


def line_frames(p1, p2, ref):
    """Local frames of line elements from node i to node j: (n, 3, 3) with rows x' (along the
    element), y', z' in global coordinates, and lengths (n,) [m]. ``ref`` (n, 3) is the
    direction y' is taken from (projected normal to x'); a zero row means global y, or global z
    for elements along y."""
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    d = p2 - p1
    L = np.linalg.norm(d, axis=1)
    e1 = d / np.where(L > 0, L, 1.0)[:, None]
    r = np.array(ref, float)
    default = np.all(r == 0, axis=1)
    par_y = np.abs(e1[:, 1]) > 0.99
    r[default & ~par_y] = (0.0, 1.0, 0.0)
    r[default & par_y] = (0.0, 0.0, 1.0)
    e2 = r - np.sum(r * e1, axis=1)[:, None] * e1
    n2 = np.linalg.norm(e2, axis=1)
    e2 = e2 / np.where(n2 > 1e-12, n2, 1.0)[:, None]
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1), L


def node_dofs(node: int, names: Sequence[str] = DOF_NAMES) -> tuple[Dof, ...]:
    return tuple((int(node), n) for n in names)


__all__ = ["time_last_states", "first_sample", "line_frames", "Field", "FIELD_KINDS", "COMMON_FIELDS", "ElementMatrices", "BatchMatrices",
           "AssemblyContext", "ElementBase", "LinearElement", "NonlinearElement", "is_nonlinear",
           "node_dofs", "Material", "problem_clearance"]


# --------------------------------------------------------------------------- nonlinear

class NonlinearElement(ElementBase):
    """Base of every nonlinear (contact) element.

    Array convention, held everywhere: **time last**. ``u``, ``v`` are the element's local
    displacements and velocities, shape (n_loc, n_t) in the order of :meth:`dofs`; ``phase`` maps
    each spool name to its angle φ_s = ∫Ω_s dt [rad], shape (n_t,). ``force`` returns the force
    *on the structure* (right-hand side of M q'' + … = f_u + f_nl), shape (n_loc, n_t);
    ``jacobian`` returns (∂f/∂u, ∂f/∂v), each (n_loc, n_loc, n_t). Implementations vectorize
    over samples (and contact points): no Python loop over n_t.

    Required: ``type_name``, ``fields``, :attr:`nodes`, :meth:`dofs`, and :meth:`evaluate`
    (or :meth:`force` and :meth:`jacobian`). Optional hooks, each with a safe default:

    - :meth:`check` (base): bind to node coordinates, return located problems;
    - :meth:`refresh`: re-read ``params`` after a change (continuation in an element parameter,
      model updating); default nothing cached, nothing to do;
    - :meth:`clearance`: the radial gap [m] this contact closes (HBM length scale, the
      clearance line of plots, branch ``gap``); default None (no gap);
    - :attr:`velocity_dependent`: default True;
    - :attr:`explicitly_speed_dependent`: default True;
    - :meth:`glyphs` (base): what the viewer draws; default nothing;
    - :meth:`contact_markers`: contact points and normal forces for renders; default the
      element's nodes with the magnitude of its nodal forces;
    - ``kinematics(u, v, phase) -> dict``: the contact state per contact point, at least
      ``delta`` (signed penetration [m], > 0 in contact) and ``f_n`` (normal force [N]), each
      (n_c, n_t) or (n_t,); the contact-depth plots use it; default absent (no such plot);
    - ``compiled_kernel``: a numba kernel for the compiled time integrators; default None;
    - ``evaluate_compact(u, v, phase)``: the Jacobians in the compact form
      S + Q A + B Qᵀ (:class:`~windmill_fe.element.compact.CompactJacobian`), or None; default
      None (the dense arrays of :meth:`evaluate`).
    """

    nonlinear: ClassVar[bool] = True

    #: Optional compiled per-sample kernel (:mod:`windmill_fe.element.kernels`): None, or a method
    #: ``compiled_kernel(spool_ratio) -> ElementKernel | None`` (``spool_ratio(name)`` the
    #: spools' speed ratios) returning a numba-compilable scalar force/Jacobian of one sample
    #: with this element's parameters — the numbers of :meth:`evaluate` to round-off. The
    #: compiled time integrators call it in their step loop; without one (or when it returns
    #: None for a configuration) every solver uses :meth:`evaluate`.
    compiled_kernel: ClassVar[Any] = None

    #: Optional compact Jacobians (:mod:`windmill_fe.element.compact`, issue 18): None, or a
    #: method ``evaluate_compact(u, v, phase) -> (f, CompactJacobian, CompactJacobian) | None``
    #: with the numbers of :meth:`evaluate` to round-off, for an element whose sample
    #: Jacobians are sparse but for a few shared coordinates (blade tips on a casing). The
    #: sparse HBM step uses it; without it (or when it returns None) :meth:`evaluate`.
    evaluate_compact: ClassVar[Any] = None

    @property
    def velocity_dependent(self) -> bool:
        """False promises f(u, v, φ) = f(u, 0, φ) for every v (no contact damping, no
        slip-dependent friction), so solvers may skip velocity iterations (massless DOFs).
        Default True: safe for any element."""
        return True

    @property
    def explicitly_speed_dependent(self) -> bool:
        """False promises that the forces do not read the spin speeds of ``phase``
        (``phase.speed``, ``reference_speed``): f(u, v, φ) at fixed u, v, φ is the same at
        every Ω (no rotating offsets, no friction direction from the spin), so the HBM skips
        the finite difference of ∂f/∂Ω at frozen states. Default True: safe for any element."""
        return True

    def force(self, u: np.ndarray, v: np.ndarray, phase: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def jacobian(self, u: np.ndarray, v: np.ndarray, phase: dict[str, np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def evaluate(self, u, v, phase, jacobian: bool = True):
        """(f, ∂f/∂u, ∂f/∂v) in one call; override to share work between force and Jacobian."""
        f = self.force(u, v, phase)
        if not jacobian:
            return f, None, None
        return (f, *self.jacobian(u, v, phase))

    def refresh(self) -> None:
        """Re-read ``params`` after they changed (validating them as the constructor does,
        ValueError) and rebuild whatever the element caches from them. Called before a new
        evaluation series with changed parameters. Default: nothing is cached."""

    def clearance(self) -> float | None:
        """The radial gap [m] this contact closes at rest (None: no gap). Solvers take the
        HBM length scale from it, plots their clearance line (:func:`problem_clearance`)."""
        return None

    def contact_markers(self, u, v, phase):
        """:class:`~windmill_fe.element.glyphs.ContactMarkers` of the samples (u, v, phase)
        (arrays as for :meth:`force`): the normal force per contact point and where the points
        are. Default: one point per node of the element, with |f| of its nodal forces [N]."""
        f = np.asarray(self.evaluate(u, v, phase, jacobian=False)[0])
        nodes = np.array([n for n, _ in self.dofs()])
        uniq, row = np.unique(nodes, return_inverse=True)
        sq = np.zeros((len(uniq),) + f.shape[1:])
        np.add.at(sq, row, f * f)
        return ContactMarkers(np.sqrt(sq))


def time_last_states(u, v):
    """(u, v, single): the states of an ``evaluate`` call as float arrays (n_loc, n_t), and
    whether one sample (n_loc,) was given — then wrap the element's answer for (n_loc, 1) in
    :func:`first_sample` to return it without the time axis."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    if u.ndim == 1:
        return u[:, None], v[:, None], True
    return u, v, False


def first_sample(out):
    """An ``evaluate`` answer (f, ∂f/∂u, ∂f/∂v) for one sample: the time axis dropped."""
    return tuple(None if x is None else x[..., 0] for x in out)


def problem_clearance(elements, combine=min) -> float | None:
    """``combine`` (default min: the first gap to close) of the positive clearances [m] the
    elements declare through their :meth:`NonlinearElement.clearance` hook; None if none does.
    The one rule every solver and plot reads the contact gap by."""
    gaps = []
    for el in elements or ():
        hook = getattr(el, "clearance", None)
        h = hook() if callable(hook) else None
        if h is not None and float(h) > 0:
            gaps.append(float(h))
    return combine(gaps) if gaps else None



def is_nonlinear(element) -> bool:
    """True for elements that contribute forces f_nl(u, v, φ) rather than matrices."""
    return bool(getattr(element, "nonlinear", False))
