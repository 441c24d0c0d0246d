"""Off-screen 3D rendering (windmill_fe/viz): geometry against closed forms, headless images,
animations read back, contact forces against the problem's own force evaluation, CLI."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.linear import modal
from windmill_fe.element import line_frames
from windmill_fe.viz.geometry import build_scene
from windmill_fe.viz.render import (_View, animate_contact, animate_mode, mode_points,
                                    render_mode)


@pytest.fixture(autouse=True)
def headless(monkeypatch):
    """Every test runs without an X display."""
    monkeypatch.delenv("DISPLAY", raising=False)


@pytest.fixture(scope="module")
def rig():
    model = wf.load_model("rig_setup_A")
    system = wf.assemble(model)
    return model, system, modal(system, speed=0.0, n_modes=6)


@pytest.fixture(scope="module")
def rig_time(rig):
    """A short modal-reduced rub integration of rig set-up A (6 revolutions from rest: the
    disc reaches the 2.2 mm clearance in the 5th)."""
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.time import integrate
    model, system, _ = rig
    problem = NonlinearProblem(system, speed=model.reference_speed)
    th = integrate(problem, n_revolutions=6, samples_per_rev=16, method="LSODA", reduced=8,
                   progress=False)
    assert th.success
    return problem, th


def _beam_model(tmp_path, p1, p2, extra=""):
    text = textwrap.dedent(f"""\
        name: one_beam
        materials:
          steel: {{E: 210.0e9, rho: 7800.0, nu: 0.3}}
        nodes:
          - {{id: 1, x: {p1[0]}, y: {p1[1]}, z: {p1[2]}}}
          - {{id: 2, x: {p2[0]}, y: {p2[1]}, z: {p2[2]}}}
        elements:
          - {{type: timoshenko_beam, nodes: [1, 2], material: steel, outer_diameter: 0.02{extra}}}
        """)
    f = tmp_path / "one_beam.yaml"
    f.write_text(text)
    return wf.load_model(str(f))


# ----------------------------------------------------------------------------- geometry

@pytest.mark.parametrize("p2", [(0.4, 0.0, 0.0), (0.3, 0.2, -0.1), (0.0, 0.25, 0.0)])
def test_hermite_reproduces_a_cubic_between_nodes(tmp_path, p2):
    """Local deflections v(s), w(s) cubic and axial u(s) linear, nodal values and slopes from
    them (θz' = v', θy' = −w', beam.py convention): the centreline stations of the scene lie
    on the cubic exactly (round-off only: 1e-12 of the amplitude)."""
    p1 = np.zeros(3)
    model = _beam_model(tmp_path, p1, p2)
    scene = build_scene(model, stations_per_beam=7)
    lam, L = line_frames(p1[None], np.asarray(p2, float)[None], np.zeros((1, 3)))
    lam, L = lam[0], float(L[0])
    a = np.array([1e-3, -2e-2, 3e-1, -4e-1])     # v = Σ a_k s^k
    b = np.array([-2e-3, 1e-2, -5e-1, 7e-1])     # w
    c = np.array([5e-4, 2e-3])                   # axial u
    poly = lambda k, s: sum(k[i] * s ** i for i in range(len(k)))  # noqa: E731
    dpoly = lambda k, s: sum(i * k[i] * s ** (i - 1) for i in range(1, len(k)))  # noqa: E731
    q = {}
    for node, s in ((1, 0.0), (2, L)):
        u_loc = np.array([poly(c, s), poly(a, s), poly(b, s)])
        th_loc = np.array([0.0, -dpoly(b, s), dpoly(a, s)])
        for name, val in zip(("ux", "uy", "uz", "rx", "ry", "rz"),
                             np.r_[lam.T @ u_loc, lam.T @ th_loc]):
            q[(node, name)] = val
    full = scene.full(list(q), np.array(list(q.values())))
    axis = scene.parts["axis"]
    t, _ = axis.station_motion(full[:, None])
    s_st = np.linalg.norm(axis.centre - p1, axis=1)
    expected = np.stack([poly(c, s_st), poly(a, s_st), poly(b, s_st)], -1) @ lam
    assert s_st.max() == pytest.approx(L)
    np.testing.assert_allclose(t[:, :, 0], expected, rtol=0, atol=1e-12)


def test_phase_zero_surface_is_undeformed_plus_scaled_mode_at_the_nodes(rig):
    """Every shaft surface point on a node's section moves by s·Re φ(node) (translations):
    the sections are carried by the centreline. Exact up to round-off of the point sums."""
    model, system, modes = rig
    scene, pts, scale = mode_points(modes, 1, model=model, scale=0.05)
    part = scene.parts["shaft"]
    centre = part.centre[part.station]
    xyz = np.array([model.nodes[n].xyz for n in sorted(model.nodes)])
    ids = np.array(sorted(model.nodes))
    d = np.linalg.norm(centre[:, None, :] - xyz[None], axis=2)
    at_node = d.min(axis=1) < 1e-12
    node = ids[d.argmin(axis=1)][at_node]
    assert at_node.sum() >= 2 * 40 * 24  # both end sections of the 40 beams, 24 points each
    phi = {lab: v for lab, v in zip(modes.dofs, modes.shapes[:, 1])}
    u = np.array([[phi.get((int(n), c), 0.0).real for c in ("ux", "uy", "uz")] for n in node])
    np.testing.assert_allclose(pts["shaft"][at_node] - part.points0[at_node], scale * u,
                               rtol=0, atol=1e-15)
    # and the disc centre plane moves with the disc node (rigid body, θ × r averages to 0)
    disc = pts["disc"].mean(axis=0) - scene.parts["disc"].points0.mean(axis=0)
    u19 = np.array([phi.get((19, c), 0.0).real for c in ("ux", "uy", "uz")])
    np.testing.assert_allclose(disc, scale * u19, rtol=0, atol=1e-15)


def test_disc_from_inertia_and_magnified_gap(rig):
    """Rig A's disc has m, Ip, Id only: drawn as the solid disc r = sqrt(2 Ip/m) = 0.100 m,
    w = sqrt(12 (Id − Ip/2)/m) = 11.7 mm; the stator ring's inner radius is r + M h."""
    model, _, _ = rig
    m, Ip, Id = 2.878, 0.01439, 0.007228
    M = 4.0
    scene = build_scene(model, gap_magnification=M)
    disc = scene.parts["disc"].points0
    c = np.array(model.nodes[19].xyz)
    r = np.hypot(disc[:, 1] - c[1], disc[:, 2] - c[2])
    assert r.max() == pytest.approx(np.sqrt(2 * Ip / m), rel=1e-12)
    assert np.ptp(disc[:, 0]) == pytest.approx(np.sqrt(12 * (Id - Ip / 2) / m), rel=1e-12)
    st = scene.parts["stator"].points0
    rs = np.hypot(st[:, 1] - c[1], st[:, 2] - c[2])
    assert rs.min() == pytest.approx(np.sqrt(2 * Ip / m) + M * 2.2e-3, rel=1e-12)


def test_blades_count_tips_and_spin():
    """bladed_disc_casing: 24 slots, blade 7 missing -> 23 plates with tips at hub + length =
    0.25 m, at angles 2πb/24 + φ when the spool has turned by φ."""
    model = wf.load_model("bladed_disc_casing")
    scene = build_scene(model)
    blades = scene.parts["blades"]
    desc = [d for d in scene.contact if d["type"] == "blade_casing_contact"][0]
    assert len(desc["blades"]) == 23 and 7 not in desc["blades"]
    phi = 0.3
    pts = blades.points(phi=phi)
    tips = pts[desc["blade_points"][:, 2:]].mean(axis=1)
    c = np.array(model.nodes[6].xyz)
    rel = tips - c
    np.testing.assert_allclose(np.hypot(rel[:, 1], rel[:, 2]), 0.25, rtol=1e-12)
    ang = np.mod(np.arctan2(rel[:, 2], rel[:, 1]) - phi, 2 * np.pi)
    np.testing.assert_allclose(ang, np.mod(2 * np.pi * desc["blades"] / 24, 2 * np.pi),
                               atol=1e-12)


# ----------------------------------------------------------------------------- images

def test_side_view_silhouette_of_a_free_shaft():
    """rig_shaft_free_free (1 m x 12 mm along x) undeformed, side view in parallel projection:
    non-background pixels only in the band where the shaft projects (centre row ± its
    half diameter in pixels + 2 px of antialiasing) and spanning its projected length."""
    model = wf.load_model("rig_shaft_free_free")
    modes = modal(wf.assemble(model), speed=0.0, n_modes=2)
    W, H = 300, 100
    img = render_mode(modes, 0, model=model, scale=0.0, window_size=(W, H), view="side",
                      caption=False, orbit_stations=[])
    assert img.shape == (H, W, 3)
    fg = np.any(img < 250, axis=2)
    assert fg.mean() > 0.01, "blank image"
    # projection: the box [0, 1] x [-6, 6] mm fills 0.55 / ... of the window (render._View)
    s = 0.55 * max(0.012, 1.0 / (W / H))          # parallel scale: half height [m]
    px = H / (2 * s)                               # pixels per metre
    rows = np.flatnonzero(fg.any(axis=1))
    cols = np.flatnonzero(fg.any(axis=0))
    half = 0.006 * px
    assert rows.min() >= H / 2 - half - 2 and rows.max() <= H / 2 + half + 2
    assert cols.min() == pytest.approx(W / 2 - 0.5 * px, abs=3)
    assert cols.max() == pytest.approx(W / 2 + 0.5 * px, abs=3)


def test_render_png_size_and_not_blank(rig, tmp_path):
    model, system, modes = rig
    fn = tmp_path / "m.png"
    img = render_mode(modes, 0, system=system, window_size=(160, 120), filename=fn)
    from PIL import Image
    with Image.open(fn) as im:
        assert im.size == (160, 120)
    assert img.shape == (120, 160, 3)
    assert np.mean(np.any(img < 250, axis=2)) > 0.02


def test_no_x_server_warning_headless(tmp_path):
    """Without DISPLAY, rendering picks the EGL window directly: no 'bad X server' warning."""
    code = ("import windmill_fe as wf; from windmill_fe.linear import modal; "
            "from windmill_fe.viz.render import render_mode; "
            "m = wf.load_model('rig_shaft_free_free'); "
            "render_mode(modal(wf.assemble(m), n_modes=2), 0, model=m, window_size=(64, 48))")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY",
                                                            "VTK_DEFAULT_OPENGL_WINDOW")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "X server" not in out.stderr


# ----------------------------------------------------------------------------- animations

def _gif_frames(path):
    from PIL import Image
    with Image.open(path) as im:
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
        return im.n_frames, durations, im.size


def _mp4_meta(path):
    import imageio_ffmpeg
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    n = sum(1 for _ in gen)
    return n, meta


def test_animate_mode_gif_and_mp4_frame_count_and_rate(rig, tmp_path):
    model, system, modes = rig
    gif, mp4 = tmp_path / "m.gif", tmp_path / "m.mp4"
    paths = animate_mode(modes, 1, model=model, filename=[gif, mp4], n_frames=6, fps=10,
                         window_size=(96, 64))
    assert paths == [gif, mp4]
    n, dur, size = _gif_frames(gif)
    assert n == 6 and size == (96, 64)
    assert dur == [100] * 6   # 1000 / fps ms (GIF stores centiseconds: exact for 10 fps)
    n, meta = _mp4_meta(mp4)
    assert n == 6
    assert meta["fps"] == pytest.approx(10.0)
    assert tuple(meta["size"]) == (96, 64)


def test_contact_forces_match_the_problem_force(rig, rig_time):
    """The colours of the contact points are the ring_contact normal force f_n; on the rotor
    node the problem's nonlinear force has magnitude f_n sqrt(1 + μ²) (normal + Coulomb)."""
    from windmill_fe.viz.render import _contact_points, _states
    model, system, _ = rig
    problem, th = rig_time
    scene = build_scene(model)
    labels, q, v, t, phi, omega = _states(th, system)
    full_q, full_v = scene.full(labels, q), scene.full(labels, v)
    (kind, desc, psi, fn), = _contact_points(scene, model, system, problem.elements, full_q,
                                             full_v, phi, omega)
    assert kind == "ring" and fn.max() > 0  # the rotor touches in this run
    qs = np.zeros((system.n, len(t)))
    vs = np.zeros((system.n, len(t)))
    qs[th.dof_index] = th.q
    vs[th.dof_index] = v
    f = problem.force(qs, vs, phi, speed=omega)
    iy, iz = system.index(19, "uy"), system.index(19, "uz")
    mu = problem.elements[0].params["mu"]
    np.testing.assert_allclose(np.hypot(f[iy], f[iz]), fn * np.sqrt(1 + mu ** 2), rtol=1e-12,
                               atol=1e-12 * fn.max())


def test_animate_contact_time_history_and_periodic(rig, rig_time, tmp_path):
    from windmill_fe.solvers.base import PeriodicSolution
    model, system, _ = rig
    problem, th = rig_time
    gif, mp4 = tmp_path / "c.gif", tmp_path / "c.mp4"
    animate_contact(th, model=model, system=system, filename=[gif, mp4], n_frames=5, fps=5,
                    window_size=(96, 96))
    n, dur, size = _gif_frames(gif)
    assert n == 5 and dur == [200] * 5 and size == (96, 96)
    assert _mp4_meta(mp4)[0] == 5
    # the last revolution as a PeriodicSolution on all DOFs
    last = slice(-16, None)
    ps = PeriodicSolution(parameter=model.reference_speed, speed=model.reference_speed, nu=1,
                          method="test", t=th.t[last], q=th.q[:, last])
    out = tmp_path / "p.gif"
    animate_contact(ps, model=model, system=system, filename=out, n_frames=4, fps=4,
                    window_size=(64, 64))
    assert _gif_frames(out)[0] == 4


def test_animation_errors(rig, rig_time, tmp_path):
    model, system, modes = rig
    _, th = rig_time
    with pytest.raises(ValueError, match="model"):
        animate_contact(th, filename=tmp_path / "x.gif")
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        animate_mode(modes, 0, model=model, filename=tmp_path / "x.avi", n_frames=1,
                     window_size=(32, 32))
    with pytest.raises(ValueError, match="out of range"):
        render_mode(modes, 6, model=model)
    with pytest.raises(ValueError, match="does not belong to model 'jeffcott_4dof'"):
        render_mode(modes, 0, model=wf.load_model("jeffcott_4dof"))
    with pytest.raises(ValueError, match="only 3 samples"):
        animate_contact(th, model=model, filename=tmp_path / "x.gif", n_frames=4,
                        frames_from=(len(th.t) - 3) / (len(th.t) - 1))


def test_view_reuses_meshes_in_place(rig):
    """A frame moves the points of the same PolyData (no new meshes)."""
    model, _, _ = rig
    scene = build_scene(model)
    v = _View(scene, (48, 48), "iso")
    try:
        mesh = v.meshes["shaft"]
        before = id(mesh.points), mesh.n_points
        v.set_points("shaft", scene.parts["shaft"].points0 + 1e-3)
        assert (id(v.meshes["shaft"]), mesh.n_points) == (id(mesh), before[1])
        np.testing.assert_array_equal(mesh.points, scene.parts["shaft"].points0 + 1e-3)
    finally:
        v.close()


# ----------------------------------------------------------------------------- CLI

def run_cli(capsys, *args):
    from windmill_fe.cli.main import main
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_render_animate_export(tmp_path, capsys, rig):
    png = tmp_path / "r.png"
    code, out, err = run_cli(capsys, "render", "rig_setup_A", "--mode", "2", "-o", str(png),
                             "--speed", "1000rpm", "--size", "80x60")
    assert code == 0, err
    assert png.exists() and "mode 2" in out
    _, _, modes = rig
    res = tmp_path / "modes.npz"
    modes.save(res)
    gif = tmp_path / "a.gif"
    code, _, err = run_cli(capsys, "animate", str(res), "-o", str(gif))
    assert code == 2 and "--model" in err
    code, out, err = run_cli(capsys, "animate", str(res), "-o", str(gif), "--model",
                             "rig_setup_A", "--frames", "3", "--size", "48x48")
    assert code == 0, err
    assert _gif_frames(gif)[0] == 3
    code, _, err = run_cli(capsys, "render", "rig_setup_A", "-o", str(tmp_path / "r.jpg"))
    assert code == 2 and ".png" in err
    code, _, err = run_cli(capsys, "export", str(res), "-o", str(tmp_path / "m.vtu"))
    assert code == 2 and "--model" in err


def test_run_outputs_lists_renders_and_animation(rig, tmp_path):
    from windmill_fe.cli.render import run_outputs
    model, system, modes = rig
    lines = run_outputs(model, system, modes, tmp_path)
    text = "\n".join(lines)
    for name in ("mode_1.png", "mode_2.png", "mode_3.png", "contact.gif"):
        assert name in text and (tmp_path / name).exists()
    assert _gif_frames(tmp_path / "contact.gif")[0] == 24


def test_example_render_modes_runs(tmp_path, monkeypatch):
    """examples/render_modes.py writes its files; the VTU holds the animated mode's arrays."""
    import runpy
    from pathlib import Path
    import meshio
    script = Path(__file__).resolve().parents[1] / "examples" / "render_modes.py"
    monkeypatch.setattr(sys, "argv", [str(script), str(tmp_path)])
    runpy.run_path(str(script), run_name="__main__")
    for name in ("mode1.png", "mode2.png", "mode3.png", "mode2.gif", "mode2.mp4", "modes.vtu"):
        assert (tmp_path / name).stat().st_size > 0
    assert _gif_frames(tmp_path / "mode2.gif")[0] == 24
    assert "mode2_displacement_real" in meshio.read(tmp_path / "modes.vtu").point_data


def test_default_magnification_draws_the_gap_at_8_percent_of_the_rotor_radius(rig):
    """Rig A: disc r = 0.100 m, h = 2.2 mm -> M = 0.08 r / h = 3.64; bladed_disc_casing:
    tips 0.25 m, casing node circle 0.2505 m -> gap 0.5 mm, M = 40 (node coordinates are
    given to 12 digits: 1e-9)."""
    from windmill_fe.viz.render import _default_magnification
    model, _, _ = rig
    r = np.sqrt(2 * 0.01439 / 2.878)
    assert _default_magnification(build_scene(model), np.zeros(1)) == pytest.approx(
        0.08 * r / 2.2e-3, rel=1e-12)
    bd = wf.load_model("bladed_disc_casing")
    for M in (1.0, 7.0):  # the descriptor's clearance is the model's, whatever the drawing
        sc = build_scene(bd, gap_magnification=M)
        assert _default_magnification(sc, np.zeros(1)) == pytest.approx(40.0, rel=1e-9)


def test_contact_animation_needs_every_dof(rig, rig_time, tmp_path):
    from windmill_fe.solvers.time import integrate
    model, system, _ = rig
    problem, _ = rig_time
    th = integrate(problem, n_revolutions=1, samples_per_rev=8, method="LSODA", reduced=4,
                   dofs="outputs", progress=False)
    with pytest.raises(ValueError, match="dofs='all'"):
        animate_contact(th, model=model, system=system, filename=tmp_path / "x.gif")


def test_casing_nodes_without_beams_drawn_as_a_band_moving_with_them():
    """bladed_disc_casing without its casing beams: the 32 casing nodes become a band of 64
    points (2 per node), each pair moving exactly with its node."""
    model = wf.load_model("bladed_disc_casing")
    model.elements = [e for e in model.elements if not (
        getattr(e, "type_name", "") == "timoshenko_beam" and min(e.nodes) >= 201)]
    scene = build_scene(model)
    band = scene.parts["stator"]
    assert band.n_points == 64
    q = scene.full([(205, "uy"), (205, "uz")], np.array([1e-3, -2e-3]))
    t, _ = band.station_motion(q[:, None])
    moved = band.points(t[:, :, 0]) - band.points0
    at = np.all(np.isclose(band.points0[:, 1:], model.nodes[205].xyz[1:], atol=1e-12), axis=1)
    assert at.sum() == 2
    # round-off of (p0 + u) - p0 at |p0| = 0.25 m: 1e-16 m
    np.testing.assert_allclose(moved[at], [[0.0, 1e-3, -2e-3]] * 2, rtol=0, atol=1e-16)
    assert not np.any(moved[~at])


@pytest.mark.slow
def test_example_render_contact_runs(tmp_path, monkeypatch):
    """examples/render_contact.py (10 revolutions of rig A's rub, 60 frames): GIF, MP4 and the
    XDMF series with one step per stored sample."""
    import runpy
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "examples" / "render_contact.py"
    monkeypatch.setattr(sys, "argv", [str(script), str(tmp_path)])
    ns = runpy.run_path(str(script), run_name="__main__")
    assert _gif_frames(tmp_path / "rub.gif")[0] == 60
    assert _mp4_meta(tmp_path / "rub.mp4")[0] == 60
    from windmill_fe.viz.export import read_response
    times, _, _ = read_response(tmp_path / "rub.xdmf")
    assert np.array_equal(times, ns["history"].t)


def test_generic_nonlinear_element_coloured_by_its_nodal_force(rig):
    """An element without ``kinematics``: its points are its nodes, coloured by |f| per node
    from its own ``force`` (here f = −k u on (uy, uz) of node 19: |f| = k |u|)."""
    from windmill_fe.element import NonlinearElement
    from windmill_fe.viz.render import _contact_points

    class Spring(NonlinearElement):
        type_name = "test_spring"

        @property
        def nodes(self):
            return (19,)

        def dofs(self):
            return ((19, "uy"), (19, "uz"))

        def force(self, u, v, phase):
            return -2.0e5 * u

    model, system, _ = rig
    scene = build_scene(model)
    rng = np.random.default_rng(3)
    q = rng.standard_normal((scene.n_full, 5)) * 1e-3
    (kind, desc, _, mag), = _contact_points(scene, model, system, [Spring({})], q,
                                            np.zeros_like(q), np.zeros(5), np.full(5, 10.0))
    i = scene.index([(19, "uy"), (19, "uz")])
    assert kind == "nodes" and desc["nodes"] == [19]
    np.testing.assert_allclose(mag[0], 2.0e5 * np.hypot(q[i[0]], q[i[1]]), rtol=1e-14)


def test_viz_names_no_element_type():
    """The viewer draws the glyphs elements declare: no module of windmill_fe/viz spells a
    registered element type (but for the glyphs' part names, 'disc', 'bearing', ...), compares
    an element's type_name, or reads an element's params."""
    import re
    from pathlib import Path

    from windmill_fe import registry
    from windmill_fe.element.glyphs import PARTS
    viz = Path(__file__).resolve().parent.parent / "windmill_fe" / "viz"
    names = set(registry.available()) - set(PARTS)
    for path in sorted(viz.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        found = sorted(n for n in names if f'"{n}"' in text or f"'{n}'" in text)
        assert found == [], f"{path.name} names element types {found}"
        assert not re.search(r"type_name[\"')]*\s*(==|!=|in\b)", text), path.name
        assert ".params" not in text, f"{path.name} reads element params"
