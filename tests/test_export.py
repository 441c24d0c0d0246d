"""ParaView export (windmill_fe/viz/export.py): VTU / XDMF written through meshio and read back
with meshio; arrays must come back bit for bit and sit on the right nodes."""
from __future__ import annotations

import meshio
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.linear import modal
from windmill_fe.viz.export import (export_model, export_modes, export_response,
                                    mode_array_names, read_response, read_xdmf)


@pytest.fixture(scope="module")
def rig():
    model = wf.load_model("rig_setup_A")
    system = wf.assemble(model)
    return model, system, modal(system, speed=150.0, n_modes=4)


def _expected_mode_arrays(model, modes, k):
    """Independent scatter of mode k onto the nodes (sorted ids), by dictionary lookup."""
    phi = {tuple(lab): v for lab, v in zip(modes.dofs, modes.shapes[:, k])}
    ids = sorted(model.nodes)
    u = np.array([[phi.get((n, d), 0.0) for d in ("ux", "uy", "uz")] for n in ids])
    r = np.array([[phi.get((n, d), 0.0) for d in ("rx", "ry", "rz")] for n in ids])
    names = mode_array_names(k)
    return {names["displacement_real"]: u.real, names["displacement_imag"]: u.imag,
            names["rotation_real"]: r.real, names["rotation_imag"]: r.imag}


def test_model_mesh_points_and_beam_cells(rig, tmp_path):
    model, _, _ = rig
    fn = export_model(model, tmp_path / "rig.vtu")
    mesh = meshio.read(fn)
    ids = sorted(model.nodes)
    np.testing.assert_array_equal(mesh.points, [model.nodes[n].xyz for n in ids])
    np.testing.assert_array_equal(mesh.point_data["node_id"], ids)
    lines = mesh.cells_dict["line"]
    # the 40-element shaft chain 1..41, then the rub link disc node 19 - stator node 101
    np.testing.assert_array_equal(lines, [[i, i + 1] for i in range(40)] + [[18, 41]])


@pytest.mark.parametrize("ext", [".vtu", ".xdmf"])
def test_mode_shapes_round_trip_exact(rig, tmp_path, ext):
    model, _, modes = rig
    fn = export_modes(modes, model, tmp_path / f"modes{ext}")
    pd = meshio.read(fn).point_data if ext == ".vtu" else read_xdmf(fn)[2]
    for k in range(modes.n_modes):
        for name, arr in _expected_mode_arrays(model, modes, k).items():
            assert np.array_equal(pd[name], arr), name   # exact: float64 written losslessly
    # constrained DOFs (ux, rx of the shaft) are zero, the disc moves
    i19 = sorted(model.nodes).index(19)
    assert np.all(pd["mode1_displacement_real"][:, 0] == 0.0)
    assert np.abs(pd["mode1_displacement_real"][i19, 1:]).max() > 0


def test_time_history_xdmf_series_round_trip_exact(rig, tmp_path):
    """A synthetic TimeHistory on a subset of DOFs: every step's arrays exact, on the right
    node and component, DOFs not stored zero."""
    from windmill_fe.solvers.time import TimeHistory
    model, system, _ = rig
    rng = np.random.default_rng(7)
    rows = np.array([system.index(19, "uy"), system.index(19, "uz"), system.index(101, "uy"),
                     system.index(5, "rz")])
    labels = [system.dofs[i] for i in rows]
    t = np.linspace(0.0, 0.05, 7)
    q = rng.standard_normal((len(rows), len(t))) * 1e-3
    th = TimeHistory(t=t, q=q, phi=100 * t, omega=np.full_like(t, 100.0), dof_index=rows,
                     dof_labels=labels, outputs={}, env_names=[], env_speed=np.zeros(0),
                     env_time=np.zeros(0), env_amplitude=np.zeros((0, 0)))
    fn = export_response(th, model, tmp_path / "th.xdmf")
    times, data, points = read_response(fn)
    assert np.array_equal(times, t)
    ids = sorted(model.nodes)
    for j in range(len(t)):
        d, r = data[j]["displacement"], data[j]["rotation"]
        exp_d = np.zeros((len(ids), 3))
        exp_r = np.zeros((len(ids), 3))
        exp_d[ids.index(19), 1:] = q[:2, j]
        exp_d[ids.index(101), 1] = q[2, j]
        exp_r[ids.index(5), 2] = q[3, j]
        assert np.array_equal(d, exp_d) and np.array_equal(r, exp_r)


def test_periodic_solution_series_needs_the_system(rig, tmp_path):
    from windmill_fe.solvers.base import PeriodicSolution
    model, system, _ = rig
    t = np.linspace(0, 0.04, 5)
    q = np.outer(np.arange(system.n, dtype=float), np.cos(150 * t)) * 1e-6
    ps = PeriodicSolution(parameter=150.0, speed=150.0, nu=1, method="test", t=t, q=q)
    fn = export_response(ps, model, tmp_path / "ps.xdmf", system=system)
    times, data, _ = read_response(fn)
    iy = system.index(19, "uy")
    assert np.array_equal(data[2]["displacement"][sorted(model.nodes).index(19), 1], q[iy, 2])


def test_export_errors(rig, tmp_path):
    model, system, modes = rig
    with pytest.raises(ValueError, match=r"unsupported export format '\.stl'"):
        export_modes(modes, model, tmp_path / "m.stl")
    with pytest.raises(ValueError, match=r"expected \.xdmf"):
        export_response(object(), model, tmp_path / "t.vtu")
    with pytest.raises(ValueError, match="out of range"):
        export_modes(modes, model, tmp_path / "m.vtu", modes_to_write=[9])
    with pytest.raises(ValueError, match="TimeHistory or PeriodicSolution"):
        export_response(modes, model, tmp_path / "t.xdmf", system=system)


def test_cli_export(rig, tmp_path, capsys):
    from windmill_fe.cli.main import main
    model, _, modes = rig
    res = tmp_path / "modes.npz"
    modes.save(res)
    out = tmp_path / "m.xdmf"
    assert main(["export", str(res), "-o", str(out), "--model", "rig_setup_A"]) == 0
    pd = read_xdmf(out)[2]
    assert np.array_equal(pd["mode2_displacement_imag"],
                          _expected_mode_arrays(model, modes, 1)["mode2_displacement_imag"])
    assert main(["export", "rig_setup_A", "-o", str(tmp_path / "rig.vtu")]) == 0
    assert main(["export", str(res), "-o", str(tmp_path / "x.vtu")]) == 2
    assert "--model" in capsys.readouterr().err
