"""Analytic eigenvalue / eigenvector sensitivities against finite differences of the full
eigen-solution, and the parameter machinery (apply, located errors, write-back)."""
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.updating.parameters import ParameterSet, parameter, read_parameters
from windmill_fe.updating.sensitivities import ModalModel, frequency_sensitivity


@pytest.fixture(scope="module")
def collet_set():
    m = wf.load_model("rig_shaft_collets_masses_E")
    ps = ParameterSet([
        parameter("E_shaft", "E", {"material": "steel"}),
        parameter("E_collet", "E", {"material": "collet_steel"}),
        parameter("m_collet", "point_mass", {"group": "collet_mass"}),
        parameter("rho", "density", {"group": "shaft"}),
        parameter("d_collet", "section", {"group": "collet"}, "outer_diameter"),
    ], m)
    return ps


def _solve(mm, v, j, x):
    w = v.copy()
    w[j] = x
    model, system, modes = mm.solve(w)
    return system, modes


def _fd(mm, v, j, sel, ref_modes, rel):
    """Central differences at step rel·v_j of the full eigen-solution: eigenvalues plainly and
    as the exact difference quotient evaluated without cancellation,
    λ₊ − λ₋ = φ₊ᵀ(K₊ − K₋)φ₋ − λ₋ φ₊ᵀ(M₊ − M₋)φ₋) / φ₊ᵀM₊φ₋ (an identity of the two
    symmetric pencils, no linearisation), and sign-aligned eigenvectors."""
    h = rel * v[j]
    (sp, bp), (sm, bm) = _solve(mm, v, j, v[j] + h), _solve(mm, v, j, v[j] - h)
    idx = mm.index
    Kp, Km = (s.K.tocsr()[idx][:, idx].toarray() for s in (sp, sm))
    Mp, Mm = (s.M.tocsr()[idx][:, idx].toarray() for s in (sp, sm))
    P, Q = bp.Phi[:, sel], bm.Phi[:, sel]
    num = np.sum(P * ((Kp - Km) @ Q), 0) - bm.lam[sel] * np.sum(P * ((Mp - Mm) @ Q), 0)
    quotient = num / np.sum(P * (Mp @ Q), 0) / (2 * h)
    plain = (bp.lam[sel] - bm.lam[sel]) / (2 * h)
    align = lambda X: X * np.sign(np.sum(X * ref_modes.Phi[:, sel], 0))  # noqa: E731
    return plain, quotient, (align(P) - align(Q)) / (2 * h)


@pytest.fixture(scope="module")
def rig_set():
    # rig setup A (bearings, disc, stator suspension): spring and disc parameters
    m = wf.load_model("rig_setup_A")
    return ParameterSet([
        parameter("k_roller", "bearing_k", {"name": "roller_bearing"}),
        parameter("k_stator", "suspension_k", {"type": "stator_suspension"}, "ky"),
        parameter("m_disc", "point_mass", {"name": "disc"}),
        parameter("E", "E", {"type": "timoshenko_beam"}),
    ], m)


@pytest.mark.parametrize("which", ["collet_set", "rig_set"])
def test_sensitivities_match_finite_differences(which, request):
    collet_set = request.getfixturevalue(which)
    mm = ModalModel(collet_set, dofs=("uy", "rz"))
    v = collet_set.initial
    _, system, modes = mm.solve(v)
    sel = modes.flexible[:6]
    dlam, dPhi = mm.sensitivities(v, system, modes, sel)
    for j in range(len(v)):
        # Richardson extrapolation of two central differences (steps 2e-3, 1e-3):
        # truncation O(h^4) ~ 1e-12
        l1, q1, p1 = _fd(mm, v, j, sel, modes, 2e-3)
        l2, q2, p2 = _fd(mm, v, j, sel, modes, 1e-3)
        lam_q = (4 * q2 - q1) / 3
        big = np.max(np.abs(dlam[:, j]))
        live = np.abs(dlam[:, j]) > 1e-9 * big   # modes the parameter does not touch (a
        # stator mode and a rotor bearing, uncoupled without contact) have dλ = 0 exactly
        rel_q = np.max(np.abs(lam_q - dlam[:, j])[live] / np.abs(dlam[live, j]))
        assert rel_q < 1e-6, (collet_set.names[j], rel_q)   # the acceptance bound
        assert np.all(np.abs(lam_q[~live]) < 1e-9 * big)
        # plain differences λ(p+h) − λ(p−h) carry the dense solver's absolute round-off
        # ~eps·λ_max (≈ 2e-10 λ_1 here) divided by the step: measured up to 1.1e-6 of the
        # largest sensitivity of the six modes at these steps, hence 3e-6
        lam_fd = (4 * l2 - l1) / 3
        rel_fd = np.max(np.abs(lam_fd - dlam[:, j]) / np.max(np.abs(dlam[:, j])))
        assert rel_fd < 3e-6, (collet_set.names[j], rel_fd)
        # eigenvectors: their round-off (eps / relative gap, ~1e-13) over the step dominates
        # below steps of ~4e-3 (measured), so steps 8e-3, 4e-3 here (truncation O(h⁴))
        p1 = _fd(mm, v, j, sel, modes, 8e-3)[2]
        p2 = _fd(mm, v, j, sel, modes, 4e-3)[2]
        phi_fd = (4 * p2 - p1) / 3
        scale = np.max(np.abs(dPhi[:, :, j]))
        if scale * v[j] > 1e-6 * np.max(np.abs(modes.Phi[:, sel])):  # Φ depends on p at all
            rel_phi = np.max(np.abs(phi_fd - dPhi[:, :, j])) / scale
            assert rel_phi < 1e-6, (collet_set.names[j], rel_phi)


def test_E_sensitivity_closed_form():
    # uniform shaft with G = E / (2(1+nu)): K is proportional to E, so dλ/dE = λ / E exactly
    m = wf.load_model("rig_shaft_free_free")
    ps = ParameterSet([parameter("E", "E", {"material": "steel"})], m)
    mm = ModalModel(ps)
    _, s, b = mm.solve(ps.initial)
    sel = b.flexible[:5]
    dlam, _ = mm.sensitivities(ps.initial, s, b, sel, vectors=False)
    np.testing.assert_allclose(dlam[:, 0] * 211e9 / b.lam[sel], 1.0, rtol=1e-9)  # round-off
    df = frequency_sensitivity(b.lam[sel], dlam)
    np.testing.assert_allclose(df[:, 0] * 211e9, 0.5 * b.frequency_hz[:5], rtol=1e-9)  # f ∝ √E


def test_apply_changes_only_selected_elements(collet_set):
    v = collet_set.initial * np.array([1.1, 2.0, 1.5, 1.0, 1.0])
    m2 = collet_set.apply(v)
    base = collet_set.model
    coll = [e for e in m2.elements if e.group == "collet"]
    np.testing.assert_allclose([e.params["material"].E for e in coll], 2 * 211e9, rtol=1e-15)
    np.testing.assert_allclose([e.params["mass"] for e in m2.elements
                                if e.type_name == "point_mass"], 1.5 * 0.073761, rtol=1e-15)
    # the bound model is untouched
    assert {e.params["material"].E for e in base.elements if e.group == "collet"} == {211e9}


def test_write_back_reloads_with_the_updated_frequencies(collet_set, tmp_path):
    v = collet_set.initial * np.array([0.97, 3.0, 1.2, 1.02, 0.9])
    raw = collet_set.write_back(v)
    import yaml
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    m_back = wf.load_model(p)
    mm = ModalModel(collet_set)
    f_direct = mm.solve(v)[2].frequency_hz[:6]
    from windmill_fe.updating.sensitivities import block_index, block_modes
    s = wf.assemble(m_back)
    f_back = block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:6]
    np.testing.assert_allclose(f_back, f_direct, rtol=1e-12)  # same numbers, same matrices


def test_parameter_file_errors_are_located(tmp_path):
    p = tmp_path / "PARAMS.yaml"
    p.write_text("parameters:\n"
                 "  - {name: E, kind: Young, select: {group: shaft}}\n"
                 "  - {name: h, kind: section, select: {grup: bar}}\n"
                 "  - {name: m, kind: point_mass, select: {group: a}, bounds: [2, 1], intial: 3}\n")
    with pytest.raises(wf.ModelError) as exc:
        read_parameters(p)
    text = str(exc.value)
    assert f"{p}:2:" in text and "unknown kind 'Young'" in text
    assert "kind section needs key" in text and "unknown selector 'grup'" in text
    assert "expected lower < upper" in text and "did you mean 'initial'" in text


def test_binding_errors_name_the_parameter():
    m = wf.load_model("rig_shaft_free_free")
    with pytest.raises(wf.ModelError, match="matches no element"):
        ParameterSet([parameter("x", "E", {"group": "nothing"})], m)
    with pytest.raises(wf.ModelError, match="has no key 'mass'"):
        ParameterSet([parameter("x", "point_mass", {"type": "timoshenko_beam"})], m)
    with pytest.raises(wf.ModelError, match="outside the bounds"):
        ParameterSet([parameter("x", "E", {"material": "steel"}, bounds=(1e9, 2e9))], m)


def test_repeated_eigenvalues_are_refused():
    # both bending planes of an axisymmetric shaft: every frequency is a double eigenvalue
    m = wf.load_model("rig_shaft_free_free")
    ps = ParameterSet([parameter("E", "E", {"material": "steel"})], m)
    mm = ModalModel(ps, dofs=("uy", "uz", "ry", "rz"))
    _, s, b = mm.solve(ps.initial)
    with pytest.raises(ValueError, match="repeated eigenvalue"):
        mm.sensitivities(ps.initial, s, b, b.flexible[:2])
