"""Updating never writes to what the caller passes: after binding, applying, sensitivities and
a complete update the user's model (every element's params, the materials, the YAML tree) and
parameter list are exactly as before, and one parameter list binds to two models."""
import copy
import pickle

import numpy as np

import windmill_fe as wf
from windmill_fe.updating.parameters import ParameterSet, parameter
from windmill_fe.updating.sensitivities import ModalModel, block_index, block_modes
from windmill_fe.updating.update import ModalData, modal_frf, update
from windmill_fe.results import FRF


def snapshot(model):
    """Everything updating could write to, by value (pickle: element params hold Material
    dataclasses and numpy arrays; equal bytes = equal values in the same order)."""
    return pickle.dumps(([(type(e).__name__, e.name, e.params) for e in model.elements],
                         model.materials, model.raw, model.modal_damping))


def parameters():
    return [parameter("E_shaft", "E", {"material": "steel"}, bounds=(100e9, 400e9)),
            parameter("m_collet", "point_mass", {"group": "collet_mass"}, bounds=(0.01, 0.5)),
            parameter("d_collet", "section", {"group": "collet"}, "outer_diameter")]


def test_update_and_sensitivities_leave_the_model_and_parameters_unchanged():
    model = wf.load_model("rig_shaft_collets_masses_E")
    params = parameters()
    before, given = snapshot(model), copy.deepcopy(params)
    ps = ParameterSet(params, model)
    truth = ps.initial * np.array([1.1, 0.9, 1.05])
    mm = ModalModel(ps)
    _, system, modes = mm.solve(truth)
    mm.sensitivities(truth, system, modes, modes.flexible[:4])
    ps.perturbed_elements(truth, 1, 0.2)
    ps.write_back(truth)
    data = ModalData(modes.frequency_hz[:5], np.full(5, 0.01),
                     modes.Phi[modes.rows([(n, "uy") for n in (1, 11, 21)])][:, modes.flexible[:5]],
                     [(n, "uy") for n in (1, 11, 21)])
    res = update(model, data, params, objective="frequencies+shapes")
    assert res.success
    # the truth is recovered (noise-free modes of the same model: 1e-6 relative, the optimiser's
    # tolerance on a well-conditioned 3-parameter problem)
    np.testing.assert_allclose(res.values, truth, rtol=1e-6)
    f = np.arange(20.0, 600.0, 2.0)
    H = modal_frf(modes, [(1, "uy")], [(11, "uy")], f, 0.01)
    update(model, FRF(f, H, "receptance", [(1, "uy")], [(11, "uy")]), params[:1],
           objective="frf", damping=0.01, max_nfev=5)
    assert snapshot(model) == before, "updating changed the user's model"
    assert params == given, "updating changed the user's parameters"
    assert all(p.initial is None and p.scale is None for p in params)
    # the model updating returns is a new object; the user's keeps its values
    assert res.model is not model
    assert ParameterSet(parameters(), res.model).initial[0] == res.values[0]


def test_one_parameter_list_binds_to_two_models():
    """``initial`` defaults to each model's own value (the first binding used to write it into
    the caller's parameter, and the second model then started from the first one's value)."""
    params = [parameter("E", "E", {"material": "steel"})]
    a = wf.load_model("rig_shaft_free_free")
    b = wf.load_model("rig_shaft_free_free", overrides=["materials.steel.E=190e9"])
    assert ParameterSet(params, a).initial[0] == a.materials["steel"].E
    assert ParameterSet(params, b).initial[0] == 190e9
    s = wf.assemble(b)
    fb = block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:4]
    # b's own frequencies: the update starts at its solution (cost 0, values unchanged)
    res = update(b, ModalData(fb), params)
    np.testing.assert_allclose(res.initial, [190e9], rtol=0)
    np.testing.assert_allclose(res.values, [190e9], rtol=1e-9)  # optimiser at its start
