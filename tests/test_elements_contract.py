"""Contract of every registered element, parametrized over the registry (never a hand-kept list).

Linear elements: over each type's ``contract_examples()`` (a newly registered type without
examples fails ``test_every_registered_type_has_contract_examples``); each property test is
generated only for the examples it applies to (no skips). Nonlinear elements:
tests/test_elements_contract_nonlinear.py (Jacobians against finite differences, batch against
per-sample evaluation, time-last shapes, ``velocity_dependent = False`` honoured).

Checked for every linear example: valid parameters; ``dofs()`` equal to ``ElementMatrices.dofs``;
M symmetric positive semi-definite; K and C symmetric PSD unless the example has cross-coupled
(kyz ≠ kzy, cyz ≠ czy) coefficients, which must then appear in K and C exactly as given; G
skew-symmetric and nonzero for spinning examples; rigid-body translations (and, for elements
with all six DOFs on every node, rotations u = θ × (p − c) about the centre) in the null space of
K for elements joining two or more nodes; translational mass isotropic; matrices independent of
speed unless the element says it is speed-dependent; frame elements invariant under a rotation
in space (K' = T K Tᵀ); ``matrices_batch`` equal to per-element ``matrices``.
"""
from __future__ import annotations

from importlib.metadata import entry_points

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from windmill_fe import registry
from windmill_fe.element import AssemblyContext, LinearElement, is_nonlinear
from windmill_fe.model import DOF_NAMES

#: speed ratio of the spools named in the examples (speed_spool "hp" runs at twice the reference)
RATIOS = {"rotor": 1.0, "hp": 2.0}
#: reference speeds [rad/s] at which matrices are evaluated: inside and beyond speed tables
SPEEDS = (0.0, 120.0, 1000.0)
# symmetry/skewness: matrices are built from exact products/sums, so asymmetry is round-off only
SYM_RTOL = 1e-12
# PSD: eigenvalues of a PSD matrix computed in double precision may be −eps·‖A‖·n
PSD_RTOL = 1e-10
# null space: ‖K r‖ for an exact rigid mode is cancellation round-off, ~eps·‖K‖·‖r‖·n
NULL_RTOL = 1e-10
# rotated element vs T K Tᵀ: both are round-off-level reformulations of the same matrix
ROT_RTOL = 1e-10


# ------------------------------------------------------------------------------ collection

def _type_names() -> list[str]:
    """Registered types plus every entry point of the group (a plugin that fails to load is
    not in ``available()`` and must not drop out silently)."""
    eps = {ep.name for ep in entry_points(group=registry.GROUP)}
    return sorted(set(registry.available()) | eps)


def _linear_class(name):
    cls = registry.get(name)
    if is_nonlinear(cls):
        return None
    return cls


def _cases() -> list:
    out = []
    for name in _type_names():
        try:
            cls = _linear_class(name)
            examples = cls.contract_examples() if cls is not None else []
        except Exception:  # reported by test_every_registered_type_has_contract_examples
            continue
        out += [pytest.param(name, i, id=f"{name}-{i}") for i in range(len(examples))]
    return out


CASES = _cases()


def _ctx(xyz, speed):
    return AssemblyContext(
        coords=lambda ids: np.array([xyz[int(i)] for i in np.atleast_1d(ids)], float),
        spool_ratio=lambda s: 0.0 if s is None else RATIOS[s], speed=speed)


class Case:
    """One example: element, its context and the inputs it was built from."""

    def __init__(self, cls, nodes, params, spool, speed=0.0, name="example"):
        self.cls, self.nodes_xyz, self.params, self.spool = cls, nodes, params, spool
        self.el = cls(params, name=name, spool=spool)
        self.speed = speed

    def ctx(self, speed=None):
        return _ctx(self.nodes_xyz, self.speed if speed is None else speed)

    def matrices(self, speed=None):
        return self.el.matrices(self.ctx(speed))

    def speeds(self):
        return SPEEDS if getattr(self.el, "speed_dependent", False) else (0.0,)


def _case(name, index) -> Case:
    cls = registry.get(name)
    nodes, params, spool = cls.contract_examples()[index]
    return Case(cls, nodes, params, spool, name=f"{name}-{index}")


def _dense(a, n):
    return np.zeros((n, n)) if a is None else np.asarray(a, float)


def _cross_coupled(cls, params, a, b) -> bool:
    """True if the schema has both a and b (e.g. kyz, kzy) and the example gives them different
    values: the matrix is then deliberately non-symmetric. A lone ``kyz`` is a symmetric term."""
    if a not in cls.fields or b not in cls.fields:
        return False
    va = np.asarray(params.get(a) if params.get(a) is not None else 0.0, float)
    vb = np.asarray(params.get(b) if params.get(b) is not None else 0.0, float)
    return va.shape != vb.shape or not np.array_equal(va, vb)


def _assert_sym_psd(A, what):
    A = np.asarray(A, float)
    scale = max(np.abs(A).max(), 1e-300)
    assert_allclose(A, A.T, rtol=0, atol=SYM_RTOL * scale, err_msg=f"{what} is not symmetric")
    lam = np.linalg.eigvalsh(0.5 * (A + A.T))
    assert lam.min() >= -PSD_RTOL * max(np.abs(lam).max(), 1e-300), \
        f"{what} is not positive semi-definite: smallest eigenvalue {lam.min():.3e}"


# ------------------------------------------------------------------------------ registry

def _linear_type_names() -> list[str]:
    """Every registered type that is not a nonlinear element (whose contract is force /
    Jacobian, below), including the ones that fail to load."""
    out = []
    for name in _type_names():
        try:
            if is_nonlinear(registry.get(name)):
                continue
        except Exception:
            pass
        out.append(name)
    return out


@pytest.mark.parametrize("name", _linear_type_names())
def test_every_registered_type_has_contract_examples(name):
    try:
        cls = registry.get(name)
    except KeyError as exc:
        pytest.fail(f"registered element type {name!r} does not load: {exc}")
    assert issubclass(cls, LinearElement), f"{name!r}: {cls!r} is neither linear nor nonlinear"
    try:
        examples = cls.contract_examples()
    except NotImplementedError:
        pytest.fail(f"element type {name!r} ({cls.__module__}.{cls.__name__}) has no "
                    "contract_examples(): add a classmethod returning [(nodes, params, spool)] "
                    "covering its variants, so the contract tests exercise it")
    assert len(examples) > 0, f"{name!r}.contract_examples() is empty"
    for i, ex in enumerate(examples):
        assert len(ex) == 3, f"{name!r} example {i}: expected (nodes, params, spool)"
        nodes, params, spool = ex
        assert isinstance(nodes, dict) and all(len(v) == 3 for v in nodes.values()), \
            f"{name!r} example {i}: nodes must map id -> (x, y, z)"


# ------------------------------------------------------------------------------ per example

@pytest.mark.parametrize("name,index", CASES)
def test_example_is_valid(name, index):
    c = _case(name, index)
    assert c.cls.cross_check(c.params) == [], f"{name} example {index}: cross_check fails"
    assert c.el.check(c.ctx()) == [], f"{name} example {index}: check fails"
    assert set(c.el.nodes) <= set(c.nodes_xyz), "element nodes missing from the example's nodes"


@pytest.mark.parametrize("name,index", CASES)
def test_dofs_match_matrices(name, index):
    c = _case(name, index)
    dofs = tuple(c.el.dofs())
    assert len(set(dofs)) == len(dofs), f"duplicate DOFs {dofs}"
    assert all(d in DOF_NAMES and n in c.el.nodes for n, d in dofs), f"bad DOFs {dofs}"
    for s in c.speeds():
        em = c.matrices(s)
        assert tuple(em.dofs) == dofs, f"ElementMatrices.dofs {em.dofs} != dofs() {dofs}"
        for key in "MCKG":
            A = getattr(em, key)
            if A is not None:
                assert np.shape(A) == (len(dofs), len(dofs)), f"{key} has shape {np.shape(A)}"
                assert np.all(np.isfinite(A)), f"{key} is not finite"
        assert any(getattr(em, key) is not None for key in "MCK"), "no M, C or K at all"


@pytest.mark.parametrize("name,index", CASES)
def test_mass_stiffness_damping_symmetric_psd(name, index):
    c = _case(name, index)
    k_cross = _cross_coupled(c.cls, c.params, "kyz", "kzy")
    c_cross = _cross_coupled(c.cls, c.params, "cyz", "czy")
    for s in c.speeds():
        em = c.matrices(s)
        if em.M is not None:
            _assert_sym_psd(em.M, f"M at speed {s}")
        if em.K is not None and not k_cross:
            _assert_sym_psd(em.K, f"K at speed {s}")
        if em.C is not None and not c_cross:
            _assert_sym_psd(em.C, f"C at speed {s}")


def _cross_cases():
    out = []
    for p in CASES:
        name, index = p.values
        c = _case(name, index)
        if (_cross_coupled(c.cls, c.params, "kyz", "kzy")
                or _cross_coupled(c.cls, c.params, "cyz", "czy")):
            out.append(p)
    return out


@pytest.mark.parametrize("name,index", _cross_cases())
def test_cross_coupling_appears_as_given(name, index):
    """Non-symmetric radial coefficients enter K/C as given: block [[kyy, kyz], [kzy, kzz]] on
    (uy, uz) of the first node, −block to the second node for a two-node element."""
    c = _case(name, index)
    p = c.params
    table = p.get("speeds")
    # at the table speeds the coefficients are the given values exactly (no interpolation)
    ratio = RATIOS[p["speed_spool"]] if p.get("speed_spool") else 1.0
    points = [(0.0, 0)] if table is None else [(float(v), i) for i, v in enumerate(table)]
    for speed, i in points:
        em = c.matrices(speed / ratio)
        ix = {d: j for j, d in enumerate(em.dofs)}
        n = c.el.nodes
        for mat, pre in ((em.K, "k"), (em.C, "c")):
            def given(key):
                v = p.get(key)
                if v is None and key[1] == key[2]:
                    v = p.get(pre)  # isotropic fallback k -> kyy = kzz
                v = 0.0 if v is None else v
                return float(v[i]) if isinstance(v, (list, tuple)) else float(v)
            block = np.array([[given(pre + "yy"), given(pre + "yz")],
                              [given(pre + "zy"), given(pre + "zz")]])
            sub = lambda a, b: np.array([[mat[ix[(a, "uy")], ix[(b, "uy")]],  # noqa: E731
                                          mat[ix[(a, "uy")], ix[(b, "uz")]]],
                                         [mat[ix[(a, "uz")], ix[(b, "uy")]],
                                          mat[ix[(a, "uz")], ix[(b, "uz")]]]])
            # exact: the coefficients are copied, not computed
            assert_allclose(sub(n[0], n[0]), block, rtol=1e-15, atol=0,
                            err_msg=f"{pre} block at speed {speed}")
            if len(n) == 2:
                assert_allclose(sub(n[0], n[1]), -block, rtol=1e-15, atol=0)
                assert_allclose(sub(n[1], n[0]), -block, rtol=1e-15, atol=0)
                assert_allclose(sub(n[1], n[1]), block, rtol=1e-15, atol=0)


@pytest.mark.parametrize("name,index", CASES)
def test_gyroscopic_skew_and_present_when_spinning(name, index):
    c = _case(name, index)
    em = c.matrices()
    if em.G is not None:
        G = np.asarray(em.G, float)
        assert_allclose(G, -G.T, rtol=0, atol=SYM_RTOL * max(np.abs(G).max(), 1e-300),
                        err_msg="G is not skew-symmetric")
    if c.spool is not None:
        assert em.G is not None and np.abs(em.G).max() > 0, "spinning example without G"


def _rigid_modes(c: Case):
    """Rigid translations x, y, z and small rotations about the element's centre, restricted
    to the element's DOFs: columns of (n_dof, 6)."""
    dofs = c.el.dofs()
    xyz = {n: np.asarray(c.nodes_xyz[n], float) for n in c.el.nodes}
    centre = np.mean(list(xyz.values()), axis=0)
    modes = np.zeros((len(dofs), 6))
    for j in range(3):
        e = np.eye(3)[j]
        for i, (n, d) in enumerate(dofs):
            k = DOF_NAMES.index(d)
            if k < 3:
                modes[i, j] = e[k]  # translation
                modes[i, 3 + j] = np.cross(e, xyz[n] - centre)[k]  # rotation θ = e_j
            else:
                modes[i, 3 + j] = e[k - 3]
    return modes


def _cases_where(keep) -> list:
    """The CASES whose Case satisfies ``keep`` (a property of the example, known at
    collection: a test that does not apply to an example is not generated for it)."""
    return [p for p in CASES if keep(_case(*p.values))]


def _has_translation_mass(c: Case) -> bool:
    em = c.matrices()
    modes = _rigid_modes(c)[:, :3]
    return em.M is not None and all(np.any(modes[:, j]) for j in range(3))


#: examples joining two or more nodes (one-node elements, to ground or a lumped inertia, have
#: no free rigid modes); with mass on all three translations; with a given ``mass``
MULTI_NODE_CASES = _cases_where(lambda c: len(c.el.nodes) >= 2)
TRANSLATION_MASS_CASES = _cases_where(_has_translation_mass)
GIVEN_MASS_CASES = _cases_where(lambda c: "mass" in c.cls.fields and bool(c.params.get("mass")))


def test_every_property_test_has_examples():
    """The filtered example lists are not empty (an empty parametrization would be a skip)."""
    for cases in (MULTI_NODE_CASES, TRANSLATION_MASS_CASES, GIVEN_MASS_CASES, _cross_cases(),
                  _frame_cases(), _table_cases()):
        assert cases


@pytest.mark.parametrize("name,index", MULTI_NODE_CASES)
def test_rigid_body_modes_in_stiffness_null_space(name, index):
    """An element joining two or more nodes stores no energy in a rigid motion: translations
    always; rotations about the centre when every node carries all six DOFs (frame elements;
    two-node springs without moment balance are only translation-free)."""
    c = _case(name, index)
    nodes = c.el.nodes
    full = all(sum(1 for n2, _ in c.el.dofs() if n2 == n) == 6 for n in nodes)
    modes = _rigid_modes(c)
    cols = range(6) if full else range(3)
    for s in c.speeds():
        K = _dense(c.matrices(s).K, len(modes))
        for j in cols:
            r = modes[:, j]
            if not np.any(r):
                continue  # the element has no DOF in that direction
            res = np.linalg.norm(K @ r)
            assert res <= NULL_RTOL * np.abs(K).max() * np.linalg.norm(r) * len(r), \
                f"rigid mode {'xyz'[j % 3]} ({'translation' if j < 3 else 'rotation'}) " \
                f"not in the null space of K: |K r| = {res:.3e}"


@pytest.mark.parametrize("name,index", TRANSLATION_MASS_CASES)
def test_translational_mass_isotropic(name, index):
    """Total translational mass seen by a rigid translation is the same along x, y and z for an
    element carrying mass on all three translations of each of its mass nodes."""
    c = _case(name, index)
    em = c.matrices()
    modes = _rigid_modes(c)[:, :3]
    masses = np.array([modes[:, j] @ em.M @ modes[:, j] for j in range(3)])
    # sums of the same entries in a different order: round-off only
    assert_allclose(masses, masses[0], rtol=1e-12, err_msg="translational mass not isotropic")
    assert masses[0] > 0


@pytest.mark.parametrize("name,index", GIVEN_MASS_CASES)
def test_given_mass_is_the_rigid_translation_mass(name, index):
    """An element with a ``mass`` field carries exactly that mass in every rigid translation it
    has DOFs for (not on a second node it is attached to, not twice)."""
    c = _case(name, index)
    em = c.matrices()
    modes = _rigid_modes(c)[:, :3]
    M = _dense(em.M, len(modes))
    for j in range(3):
        if np.any(modes[:, j]):
            # one number copied into a diagonal: exact up to round-off
            assert_allclose(modes[:, j] @ M @ modes[:, j], c.params["mass"], rtol=1e-14,
                            err_msg=f"rigid translation {'xyz'[j]}")


@pytest.mark.parametrize("name,index", CASES)
def test_speed_independent_unless_declared(name, index):
    c = _case(name, index)
    if getattr(c.el, "speed_dependent", False):
        # a declared speed dependence must be real (otherwise assembly re-evaluates for nothing)
        a, b = c.matrices(SPEEDS[0]), c.matrices(SPEEDS[-1])
        assert any(not np.allclose(_dense(getattr(a, k), len(a.dofs)),
                                   _dense(getattr(b, k), len(b.dofs))) for k in "MCK")
        return
    a = c.matrices(0.0)
    for s in SPEEDS[1:]:
        b = c.matrices(s)
        for k in "MCKG":
            # the same computation with an unused input: bit-identical
            assert_allclose(_dense(getattr(b, k), len(b.dofs)), _dense(getattr(a, k), len(a.dofs)),
                            rtol=0, atol=0, err_msg=f"{k} changes with speed but the element "
                            "is not speed_dependent")


def _random_rotation(seed):
    return Rotation.random(random_state=seed).as_matrix()


def _frame_cases():
    out = []
    for p in CASES:
        c = _case(*p.values)
        if len(c.el.nodes) >= 2 and all(sum(1 for n2, _ in c.el.dofs() if n2 == n) == 6
                                        for n in c.el.nodes):
            out.append(p)
    return out


@pytest.mark.parametrize("name,index", _frame_cases())
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_frame_element_invariant_under_rotation(name, index, seed):
    """Rotating the element (node coordinates and the section orientation) by R transforms its
    matrices as K' = T K Tᵀ, T = blkdiag(R, R, ...) over the nodes' translations and rotations.
    Spinning examples are rotated as non-spinning (gyroscopics are defined about x only)."""
    c = _case(name, index)
    R = _random_rotation(seed + 10 * index)
    nodes_r = {n: tuple(R @ np.asarray(p, float)) for n, p in c.nodes_xyz.items()}
    params_r = dict(c.params)
    if "orientation" in c.cls.fields:
        ref = c.params.get("orientation")
        if ref is None:  # the documented default: global y, or global z for a beam along y
            p1, p2 = (np.asarray(c.nodes_xyz[n], float) for n in c.el.nodes[:2])
            e1 = (p2 - p1) / np.linalg.norm(p2 - p1)
            ref = (0.0, 0.0, 1.0) if abs(e1[1]) > 0.99 else (0.0, 1.0, 0.0)
        params_r["orientation"] = R @ np.asarray(ref, float)  # an array, not a list
    c0 = Case(c.cls, c.nodes_xyz, c.params, None)
    cr = Case(c.cls, nodes_r, params_r, None)
    assert cr.el.check(cr.ctx()) == []
    a, b = c0.matrices(), cr.matrices()
    assert tuple(a.dofs) == tuple(b.dofs)
    T = np.zeros((len(a.dofs), len(a.dofs)))
    for n in c.el.nodes:
        for names in (("ux", "uy", "uz"), ("rx", "ry", "rz")):
            ix = [a.dofs.index((n, d)) for d in names]
            T[np.ix_(ix, ix)] = R
    for k in "MCK":
        A = getattr(a, k)
        if A is None:
            assert getattr(b, k) is None
            continue
        expect = T @ A @ T.T
        assert_allclose(getattr(b, k), expect, rtol=0, atol=ROT_RTOL * np.abs(A).max(),
                        err_msg=f"{k} of the rotated element != T {k} Tᵀ")


def _remap(cls, params, offset):
    """Shift every node id in params (fields of kind node/nodes) by ``offset``."""
    out = dict(params)
    for key, f in cls.fields.items():
        if out.get(key) is None:
            continue
        if f.kind == "node":
            out[key] = int(out[key]) + offset
        elif f.kind == "nodes":
            out[key] = [int(n) + offset for n in out[key]]
    return out


@pytest.mark.parametrize("name", sorted({p.values[0] for p in CASES}))
def test_matrices_batch_equals_per_element(name):
    """All examples of one type at once (node ids shifted apart), grouped by spool as assembly
    groups them: ``matrices_batch`` gives each element's ``matrices`` exactly."""
    cls = registry.get(name)
    xyz, by_spool = {}, {}
    for i, (nodes, params, spool) in enumerate(cls.contract_examples()):
        off = 100 * (i + 1)
        xyz.update({n + off: p for n, p in nodes.items()})
        by_spool.setdefault(spool, []).append(cls(_remap(cls, params, off), name=f"{name}-{i}",
                                                  spool=spool))
    for speed in SPEEDS:
        ctx = _ctx(xyz, speed)
        for spool, els in by_spool.items():
            single = {tuple(e.dofs()): e.matrices(ctx) for e in els}
            assert len(single) == len(els), "examples share DOFs after remapping"
            seen = 0
            for bm in cls.matrices_batch(els, ctx):
                for j, dofs in enumerate(bm.dofs):
                    em = single[tuple(dofs)]
                    n = len(dofs)
                    for k in "MCKG":
                        if k == "G" and spool is None:
                            continue  # assembly ignores G of non-spinning elements
                        A, B = getattr(em, k), getattr(bm, k)
                        B = None if B is None else B[j]
                        # same arithmetic, possibly vectorized: equal to round-off
                        assert_allclose(_dense(B, n), _dense(A, n), rtol=1e-13,
                                        atol=1e-13 * max(np.abs(_dense(A, n)).max(), 1e-300),
                                        err_msg=f"{k} of {dofs[0]}... at speed {speed}")
                    seen += 1
            assert seen == len(els), "matrices_batch lost or duplicated elements"


# ------------------------------------------------------------------------------ bearing tables

def _table_cases():
    return [p for p in CASES if _case(*p.values).params.get("speeds") is not None]


@pytest.mark.parametrize("name,index", _table_cases())
def test_speed_table_interpolates_and_holds(name, index):
    """Coefficient lists: exact at the table speeds, linear in between, held constant outside
    (no extrapolation); the table refers to ``speed_spool``'s speed = ratio × reference speed."""
    c = _case(name, index)
    p = c.params
    assert c.el.speed_dependent
    ratio = RATIOS[p["speed_spool"]] if p.get("speed_spool") else 1.0
    s = np.asarray(p["speeds"], float)
    probe = np.concatenate([[s[0] - 50.0], s, 0.5 * (s[:-1] + s[1:]), [s[-1] + 1e3]])
    probe = probe[probe >= 0]
    for key in ("kyy", "kyz", "kzy", "kzz", "cyy", "cyz", "czy", "czz"):
        v = p.get(key)
        if not isinstance(v, (list, tuple)):
            continue
        a, b = ("uy" if key[1] == "y" else "uz"), ("uy" if key[2] == "y" else "uz")
        n0 = c.el.nodes[0]
        for sp in probe:
            em = c.matrices(sp / ratio)
            ix = {d: j for j, d in enumerate(em.dofs)}
            got = (em.K if key[0] == "k" else em.C)[ix[(n0, a)], ix[(n0, b)]]
            expect = np.interp(sp, s, np.asarray(v, float))  # holds end values outside
            # linear interpolation of two numbers: round-off only
            assert_allclose(got, expect, rtol=1e-12, atol=0,
                            err_msg=f"{key} at table speed {sp}")
