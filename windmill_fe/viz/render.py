"""Off-screen 3D renders and animations of mode shapes and contact responses (pyvista/VTK).

No display is needed: without ``DISPLAY`` the render window is VTK's EGL (or OSMesa) off-screen
window (``VTK_DEFAULT_OPENGL_WINDOW`` is set to ``vtkEGLRenderWindow`` unless already set, which
also avoids VTK's "bad X server connection" warning). pyvista is imported only inside these
functions.

- :func:`render_mode` — PNG of a damped mode: the surface deformed by
  q(θ) = s Re(φ e^{iθ}) (results.py convention q(t) = Re(φ e^{λt})), the undeformed centreline,
  and the whirl orbits of a few stations (the ellipse s Re(φ_node e^{iθ}), θ ∈ [0, 2π), traced
  over one period); caption: frequency, damping ratio, log dec, whirl direction, speed, scale.
- :func:`animate_mode` — the same over one period, θ_j = 2π j / n_frames, GIF and/or MP4.
- :func:`animate_contact` — a TimeHistory (solvers/time.py) or PeriodicSolution
  (solvers/base.py): the rotor orbiting inside its stator/casing with displacements and
  clearances both multiplied by ``magnification`` (so contact in the picture is contact in the
  model), spinning parts turned by their spool angle, contact points coloured by the normal
  contact force evaluated by the nonlinear elements on the recorded states (their
  ``contact_markers`` hook: by default the magnitude of their nodal forces at their nodes;
  placed on the contact glyph they declare), a time / revolution caption.

Every frame moves the points of the meshes in place (one sparse product per part and a few
array operations); the plotter, actors and camera are made once per animation.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from windmill_fe.viz.geometry import COLORS, Scene, build_scene

WHIRL_COLORS = {"forward": "#1f77b4", "backward": "#d62728", "none": "#555555"}
STRIPE_COLORS = {"shaft": ["#8f9aa6", "#5d6670"], "disc": ["#4f7cac", "#2f4f74"]}


# ============================================================================ plumbing

def _pyvista():
    """pyvista, set up for headless rendering."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv
    return pv


def _model_of(model, system):
    if model is None and system is not None:
        model = getattr(system, "model", None)
    if model is None:
        raise ValueError("rendering needs the model geometry: pass model= (or a system "
                         "assembled from a model)")
    return model


def _window(window_size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in window_size)
    except (TypeError, ValueError):
        raise ValueError(f"window_size must be (width, height) in pixels, got {window_size!r}"
                         ) from None
    if w < 16 or h < 16:
        raise ValueError(f"window_size must be at least 16 x 16 pixels, got {w} x {h}")
    return w, h


class _View:
    """A plotter with one mesh per scene part, updated in place frame by frame."""

    def __init__(self, scene: Scene, window_size, view: str, margin: float = 0.0,
                 background="white", bounds=None):
        pv = _pyvista()
        self.pv = pv
        self.scene = scene
        self.size = _window(window_size)
        self.plotter = pv.Plotter(off_screen=True, window_size=self.size)
        self.plotter.set_background(background)
        self.meshes = {}
        for kind, part in scene.parts.items():
            mesh = scene.polydata(kind)
            if kind == "axis":
                self.plotter.add_mesh(mesh, color=COLORS[kind], line_width=1.5)
            elif kind in STRIPE_COLORS and np.any(part.cell_data.get("stripe", 0)):
                self.plotter.add_mesh(mesh, scalars="stripe", cmap=STRIPE_COLORS[kind],
                                      clim=(0, 1), show_scalar_bar=False, lighting=True)
            else:
                opacity = {"stator": 0.55, "structure": 0.4}.get(kind, 1.0)
                self.plotter.add_mesh(mesh, color=COLORS[kind], opacity=opacity)
            self.meshes[kind] = mesh
        self.caption = None
        self._camera(view, margin, bounds)

    def _camera(self, view, margin, bounds=None):
        from windmill_fe.viz.geometry import model_extent
        lo, hi = model_extent(self.scene) if bounds is None else map(np.asarray, bounds)
        lo, hi = lo - margin, hi + margin
        centre = 0.5 * (lo + hi)
        diag = float(np.linalg.norm(hi - lo)) or 1.0
        dirs = {"iso": (0.9, -1.4, 0.8), "side": (0.0, -1.0, 0.0), "top": (0.0, 0.0, 1.0),
                "axial": (1.0, 0.0, 0.0), "axial_oblique": (1.0, -0.35, 0.25)}
        if view not in dirs:
            raise ValueError(f"unknown view {view!r}: expected one of {', '.join(dirs)}")
        d = np.asarray(dirs[view], float)
        d /= np.linalg.norm(d)
        up = (0.0, 0.0, 1.0) if view != "top" else (0.0, 1.0, 0.0)
        cam = self.plotter.camera
        cam.focal_point = tuple(centre)
        cam.position = tuple(centre + 2.5 * diag * d)
        cam.up = up
        self.plotter.reset_camera(bounds=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
        self.plotter.camera.parallel_projection = view in ("side", "top", "axial")
        if view in ("side", "top", "axial"):
            self._fit_parallel(lo, hi, view)
        elif bounds is None:
            cam.zoom(1.5)

    def _fit_parallel(self, lo, hi, view):
        """Parallel scale so that the box fits the window (half height in world units)."""
        ext = hi - lo
        horiz, vert = {"side": (ext[0], ext[2]), "top": (ext[0], ext[1]),
                       "axial": (ext[1], ext[2])}[view]
        aspect = self.size[0] / self.size[1]
        self.plotter.camera.parallel_scale = 0.55 * max(vert, horiz / aspect, 1e-9)

    def set_points(self, kind, pts):
        mesh = self.meshes[kind]
        mesh.points[...] = pts
        mesh.Modified()

    def text(self, caption, font_size=9):
        if self.caption is None:
            self.caption = self.plotter.add_text(caption, position="upper_left",
                                                 font_size=font_size, color="black")
        else:
            self.caption.SetText(2, caption)

    def image(self) -> np.ndarray:
        self.plotter.render()
        return np.asarray(self.plotter.screenshot(return_img=True))

    def close(self):
        self.plotter.close()


def write_frames(frames, filenames, fps: float) -> list[Path]:
    """Write RGB frames (list of (h, w, 3) uint8) to GIF (pillow, frame duration 1000/fps ms,
    looping) and/or MP4 (H.264 by the ffmpeg binary of imageio-ffmpeg) files."""
    if isinstance(filenames, (str, os.PathLike)):
        filenames = [filenames]
    if not fps > 0:
        raise ValueError(f"fps must be > 0 (got {fps})")
    from windmill_fe.io.atomic import atomic_path
    out = []
    for fn in filenames:
        path = Path(fn)
        ext = path.suffix.lower()
        if ext not in (".gif", ".mp4", ".m4v", ".mov"):
            raise ValueError(f"{path}: unknown animation format {ext!r} (expected .gif or "
                             ".mp4)")
        with atomic_path(path) as tmp:  # never a half-written animation
            if ext == ".gif":
                from PIL import Image
                imgs = [Image.fromarray(np.ascontiguousarray(f)) for f in frames]
                imgs[0].save(tmp, format="GIF", save_all=True, append_images=imgs[1:],
                             duration=int(round(1000.0 / fps)), loop=0, optimize=False,
                             disposal=1)
            else:
                import imageio_ffmpeg
                h, w = frames[0].shape[:2]
                we, he = w - w % 2, h - h % 2  # yuv420p needs even sizes
                writer = imageio_ffmpeg.write_frames(str(tmp), (we, he), fps=float(fps),
                                                     codec="libx264", macro_block_size=1,
                                                     quality=7, ffmpeg_log_level="error")
                writer.send(None)
                for f in frames:
                    writer.send(np.ascontiguousarray(f[:he, :we, :3]))
                writer.close()
        out.append(path)
    return out


def save_png(img, filename) -> Path:
    """Write an RGB image (h, w, 3) uint8 to the PNG ``filename`` atomically."""
    from PIL import Image

    from windmill_fe.io.atomic import atomic_path
    path = Path(filename)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(img)).save(tmp, format="PNG")
    return path


# ============================================================================ modes

class _ModeFrames:
    """Everything a mode-shape frame needs, computed once: complex station motions per part,
    orbit ellipses, caption."""

    def __init__(self, modes, k, model, scale, orbit_stations, resolution):
        if not 0 <= int(k) < modes.n_modes:
            raise ValueError(f"mode index {k} out of range: the result has {modes.n_modes} "
                             f"modes (0-based index 0..{modes.n_modes - 1})")
        self.k = k = int(k)
        self.scene = scene = build_scene(model, resolution=resolution)
        unknown = [tuple(d) for d, i in zip(modes.dofs, scene.index(modes.dofs)) if i < 0]
        if unknown:
            raise ValueError(f"the Modes result does not belong to model {model.name!r}: "
                             f"{len(unknown)} of its DOFs are on nodes the model lacks "
                             f"(e.g. node {unknown[0][0]} {unknown[0][1]})")
        phi = scene.full(modes.dofs, modes.shapes[:, k])
        trans = (scene.keys % 8) < 3
        amax = float(np.max(np.abs(phi[trans]))) if np.any(trans) else 0.0
        if scale is None:
            scale = 0.1 * scene.length / amax if amax > 0 else 1.0
        self.scale = float(scale)
        self.motion = {kind: part.station_motion(phi[:, None])
                       for kind, part in scene.parts.items()}
        # orbits: node positions + s Re(u e^{iθ})
        if orbit_stations is None:
            orbit_stations = _default_stations(model, scene)
        nodes = [int(n) for n in orbit_stations]
        bad = [n for n in nodes if n not in scene.node_xyz]
        if bad:
            raise ValueError(f"orbit_stations: no node(s) {bad} in model {model.name!r}")
        self.orbit_nodes = nodes
        labels = [(n, d) for n in nodes for d in ("ux", "uy", "uz")]
        u = phi[scene.index(labels)].reshape(len(nodes), 3) if nodes else np.zeros((0, 3))
        u = np.where(scene.index(labels).reshape(-1, 3) >= 0, u, 0)
        self.orbit_u = u
        self.orbit_x0 = np.array([scene.node_xyz[n] for n in nodes]).reshape(-1, 3)
        f = modes.frequency_hz[k]
        z = modes.damping_ratio[k]
        d = modes.log_dec[k]
        w = str(modes.whirl[k])
        self.whirl = w
        sp = modes.speed
        self.caption = (f"mode {k + 1}: {f:.4g} Hz, damping ratio {z:.3g} (log dec {d:.3g}), "
                        f"{w} whirl\nspeed {sp:.4g} rad/s ({sp * 30 / np.pi:.4g} rpm); "
                        f"displacements x{self.scale:.3g}")

    def points(self, kind, theta, spin=0.0):
        part = self.scene.parts[kind]
        t, r = self.motion[kind]
        c, s = np.cos(theta), np.sin(theta)
        tt = t[:, :, 0].real * c - t[:, :, 0].imag * s
        rr = None if r is None else r[:, :, 0].real * c - r[:, :, 0].imag * s
        return part.points(tt, rr, phi=spin, scale=self.scale)

    def orbit(self, n=73):
        th = np.linspace(0.0, 2 * np.pi, n)
        e = np.exp(1j * th)
        return self.orbit_x0[:, None, :] + self.scale * np.real(self.orbit_u[:, None, :] *
                                                                e[None, :, None])

    def position(self, theta):
        return self.orbit_x0 + self.scale * np.real(self.orbit_u * np.exp(1j * theta))


def _default_stations(model, scene) -> list[int]:
    """Disc nodes, else the output nodes, else up to three nodes along the tubes (beams)."""
    if scene.disc_nodes:
        return list(scene.disc_nodes)
    outs = [o.node for o in model.outputs.values()]
    if outs:
        return sorted(set(outs))
    nodes = scene.tube_nodes
    if not nodes:
        return []
    return sorted({nodes[len(nodes) // 4], nodes[len(nodes) // 2], nodes[3 * len(nodes) // 4]})


def _mode_view(mf: _ModeFrames, window_size, view):
    view_ = _View(mf.scene, window_size, view, margin=mf.scale * float(
        np.max(np.abs(mf.orbit_u), initial=0.0)))
    pv = view_.pv
    ref = mf.scene.polydata("axis") if "axis" in mf.scene.parts else None
    if ref is not None:  # undeformed centreline for reference
        view_.plotter.add_mesh(ref, color="#9a9a9a", line_width=1.0)
    orbit_meshes, markers = [], None
    if len(mf.orbit_nodes):
        col = WHIRL_COLORS.get(mf.whirl, "#555555")
        for line in mf.orbit():
            m = pv.lines_from_points(line)
            view_.plotter.add_mesh(m, color=col, line_width=3)
            orbit_meshes.append(m)
        markers = pv.PolyData(mf.position(0.0))
        view_.plotter.add_mesh(markers, color=col, point_size=10,
                               render_points_as_spheres=True)
    if mf.caption:
        view_.text(mf.caption)
    return view_, markers


def mode_points(modes, k: int = 0, *, model=None, system=None, scale: float | None = None,
                phase: float = 0.0, resolution: int | None = None):
    """(scene, {kind: deformed points (n_p, 3)}, scale) of mode ``k`` at ``phase``: exactly
    the mesh points :func:`render_mode` draws."""
    model = _model_of(model, system)
    mf = _ModeFrames(modes, k, model, scale, [], resolution)
    return mf.scene, {kind: mf.points(kind, phase) for kind in mf.scene.parts}, mf.scale


def render_mode(modes, k: int = 0, *, model=None, system=None, scale: float | None = None,
                phase: float = 0.0, window_size=(640, 480), orbit_stations=None,
                view: str = "iso", filename=None, resolution: int | None = None,
                caption: bool = True) -> np.ndarray:
    """Render mode ``k`` (0-based) of a :class:`~windmill_fe.results.Modes` off-screen.

    The surface shows q = s Re(φ_k e^{i·phase}) on the model geometry (``model``, or
    ``system.model``); ``scale`` s [m per unit of the normalised shape] defaults to 10 % of the
    model size; ``orbit_stations`` node ids whose whirl ellipses are drawn (default: the disc
    nodes, else the output nodes); ``view`` 'iso' | 'side' (looking along +y) | 'top' |
    'axial' | 'axial_oblique'; ``caption`` off leaves the picture alone. Returns the RGB
    image (h, w, 3); writes a PNG if ``filename``.
    """
    model = _model_of(model, system)
    mf = _ModeFrames(modes, k, model, scale, orbit_stations, resolution)
    if not caption:
        mf.caption = ""
    v, markers = _mode_view(mf, window_size, view)
    try:
        for kind in mf.scene.parts:
            v.set_points(kind, mf.points(kind, phase))
        if markers is not None:
            markers.points[...] = mf.position(phase)
            markers.Modified()
        img = v.image()
    finally:
        v.close()
    if filename is not None:
        save_png(img, filename)
    return img


def animate_mode(modes, k: int = 0, *, model=None, system=None, filename="mode.gif",
                 n_frames: int = 24, fps: float = 12.0, scale: float | None = None,
                 window_size=(480, 360), orbit_stations=None, view: str = "iso",
                 resolution: int | None = None) -> list[Path]:
    """Animate mode ``k`` over one period (θ_j = 2π j / n_frames) into ``filename`` (one path
    or a list; .gif and/or .mp4, ``fps`` frames per second). Returns the paths written."""
    model = _model_of(model, system)
    if int(n_frames) < 1:
        raise ValueError(f"n_frames must be >= 1 (got {n_frames})")
    mf = _ModeFrames(modes, k, model, scale, orbit_stations, resolution)
    v, markers = _mode_view(mf, window_size, view)
    frames = []
    try:
        for th in 2 * np.pi * np.arange(int(n_frames)) / int(n_frames):
            for kind in mf.scene.parts:
                v.set_points(kind, mf.points(kind, th))
            if markers is not None:
                markers.points[...] = mf.position(th)
                markers.Modified()
            frames.append(v.image())
    finally:
        v.close()
    return write_frames(frames, filename, fps)


# ============================================================================ contact

def _states(result, system):
    """(labels, q, v, t, phi, omega) of a TimeHistory or PeriodicSolution: q, v (n_rows, n_t)
    on the (node, DOF) labels; v by finite differences when the result holds none."""
    t = np.asarray(result.t, float)
    if hasattr(result, "dof_labels"):                     # TimeHistory
        labels = [tuple(x) for x in result.dof_labels]
        q = np.asarray(result.q, float)
        v = None if getattr(result, "v", None) is None else np.asarray(result.v, float)
        phi, omega = np.asarray(result.phi, float), np.asarray(result.omega, float)
    elif hasattr(result, "nu") and hasattr(result, "q"):  # PeriodicSolution
        if system is None:
            raise ValueError("a PeriodicSolution holds the physical DOFs of its system: pass "
                             "system= (or model=, to assemble it)")
        labels = list(system.dofs)
        q = np.asarray(result.q, float)
        if q.shape[0] != len(labels):
            raise ValueError(f"the PeriodicSolution has {q.shape[0]} DOF rows but the system "
                             f"has {len(labels)}: pass the system it was computed on")
        v = None
        omega = np.full_like(t, float(result.speed))
        phi = float(result.speed) * (t - t[0])
    else:
        raise ValueError(f"animate_contact takes a TimeHistory or a PeriodicSolution, not "
                         f"{type(result).__name__}")
    if v is None:
        v = np.gradient(q, t, axis=1) if len(t) > 1 else np.zeros_like(q)
    return labels, q, v, t, phi, omega


def _contact_points(scene: Scene, model, system, elements, full_q, full_v, phi, omega):
    """Per nonlinear element a function frame -> (points (n, 3) in the drawing, force (n,)),
    given drawn part points; forces evaluated for all frames at once (vectorized)."""
    from windmill_fe.element import AssemblyContext
    from windmill_fe.element.motion import SpoolState
    ratios = dict(system.spool_ratio) if system is not None else {
        s.name: s.speed_ratio for s in model.spools.values()}
    phase = SpoolState.make(phi, omega, ratios)
    ctx = AssemblyContext(model.coords, model.spool_ratio)
    desc = {d["element"]: d for d in scene.contact}
    out = []
    for el in elements:
        if el.check(ctx):
            continue  # geometry problems: the element is not drawn (the model check says why)
        idx = scene.index(list(el.dofs()))
        u = np.where(idx[:, None] >= 0, full_q[np.maximum(idx, 0)], 0.0)
        v = np.where(idx[:, None] >= 0, full_v[np.maximum(idx, 0)], 0.0)
        markers = el.contact_markers(u, v, phase)
        d = desc.get(el.name)
        placement = d["placement"] if d else "nodes"
        if placement in ("ring", "node_ring") and markers.angle is None:
            raise ValueError(f"{el.name}: contact_markers gives no angles for the contact "
                             f"points on its {placement.replace('_', ' ')} glyph")
        if placement == "nodes":  # the element's nodes, in sorted order
            d = {"nodes": sorted({n for n, _ in el.dofs()})}
        ang = None if markers.angle is None else np.asarray(markers.angle)
        out.append((placement, d, ang, np.asarray(markers.force)))
    return out


def _node_positions(scene, nodes, full_q, j, M):
    idx = scene.index([(n, d) for n in nodes for d in ("ux", "uy", "uz")]).reshape(-1, 3)
    u = np.where(idx >= 0, full_q[np.maximum(idx, 0), j], 0.0)
    return np.array([scene.node_xyz[n] for n in nodes]) + M * u


def animate_contact(result, *, model=None, system=None, filename="contact.gif",
                    magnification: float | None = None, n_frames: int | None = 48,
                    fps: float = 12.0, window_size=(480, 480), view: str = "axial_oblique",
                    resolution: int | None = None, frames_from: float = 0.0) -> list[Path]:
    """Animate a contact response (TimeHistory or PeriodicSolution) into ``filename`` (.gif
    and/or .mp4; one path or a list).

    ``magnification`` M multiplies the displacements and the drawn clearances alike (default:
    the largest clearance drawn as 8 % of the rotor radius, or the largest displacement as 5 %
    of the model size without contact rings); ``n_frames`` frames taken evenly from the samples
    after the fraction ``frames_from`` of the record (None: every sample); ``view`` as in
    :func:`render_mode`. Contact points are coloured by the normal contact force [N].
    """
    from windmill_fe.system.assembly import assemble
    from windmill_fe.element import is_nonlinear
    model = _model_of(model, system)
    if system is None:
        system = assemble(model)
    labels, q, v, t, phi, omega = _states(result, system)
    if len(labels) < system.n:
        raise ValueError(f"the time history stores {len(labels)} of the system's {system.n} "
                         "DOFs: the surface needs them all (integrate with dofs='all')")
    nt = len(t)
    if nt == 0:
        raise ValueError("the result holds no time samples")
    j0 = int(np.clip(frames_from, 0.0, 1.0) * (nt - 1))
    sel = np.arange(j0, nt) if n_frames is None else np.unique(
        np.linspace(j0, nt - 1, max(int(n_frames), 1)).round().astype(int))
    if n_frames is not None and len(sel) < int(n_frames):
        raise ValueError(f"n_frames = {n_frames} but the result has only {nt - j0} samples "
                         "to take them from")
    nonlinear = [e for e in model.elements if is_nonlinear(e)]
    base = build_scene(model, resolution=resolution)
    if magnification is None:
        magnification = _default_magnification(base, q)
    M = float(magnification)
    scene = build_scene(model, gap_magnification=M, resolution=resolution)
    full_q = scene.full(labels, q[:, sel])
    full_v = scene.full(labels, v[:, sel])
    ph, om, tt = phi[sel], omega[sel], t[sel]
    contacts = _contact_points(scene, model, system, nonlinear, full_q, full_v, ph, om)
    fmax = max([float(np.max(c[3], initial=0.0)) for c in contacts], default=0.0)
    motion = {kind: part.station_motion(full_q) for kind, part in scene.parts.items()}
    focus = None
    rings = [d for d in scene.contact if d.get("rotor_radius")]
    if rings:  # frame the first contact plane: its ring and a margin
        d = rings[0]
        c = np.asarray(d["centre"], float)
        R = 1.35 * (d["rotor_radius"] + M * d["clearance"])
        focus = (c - R, c + R)
    vw = _View(scene, window_size, view, margin=0.0, bounds=focus)
    pv = vw.pv
    cmesh = None
    n_cp = sum(_n_contact(c) for c in contacts)
    if n_cp:
        cmesh = pv.PolyData(np.zeros((n_cp, 3)))
        cmesh.point_data["contact force [N]"] = np.zeros(n_cp)
        vw.plotter.add_mesh(cmesh, scalars="contact force [N]", cmap="YlOrRd",
                            clim=(0.0, fmax if fmax > 0 else 1.0), point_size=14,
                            render_points_as_spheres=True,
                            scalar_bar_args={"title": "contact force [N]", "n_labels": 3,
                                             "fmt": "%.3g", "vertical": False,
                                             "position_x": 0.25, "position_y": 0.02,
                                             "width": 0.5, "height": 0.06,
                                             "title_font_size": 10, "label_font_size": 9,
                                             "color": "black"})
    frames = []
    try:
        for j in range(len(sel)):
            drawn = {}
            for kind, part in scene.parts.items():
                tr, rr = motion[kind]
                pts = part.points(tr[:, :, j], None if rr is None else rr[:, :, j],
                                  phi=ph[j], scale=M)
                vw.set_points(kind, pts)
                drawn[kind] = pts
            fnow = 0.0
            if cmesh is not None:
                P, F = _frame_contacts(contacts, scene, drawn, full_q, j, M)
                cmesh.points[...] = P
                cmesh.point_data["contact force [N]"][...] = F
                cmesh.Modified()
                fnow = float(F.max(initial=0.0))
            rev = (ph[j] - phi[0]) / (2 * np.pi)
            vw.text(f"t = {tt[j]:.4f} s, revolution {rev:.2f}, speed {om[j]:.4g} rad/s\n"
                    f"displacements and clearances x{M:.3g}; contact force {fnow:.3g} N "
                    f"(max {fmax:.3g} N)")
            frames.append(vw.image())
    finally:
        vw.close()
    return write_frames(frames, filename, fps)


def _default_magnification(scene, q) -> float:
    """The smallest positive clearance drawn as 8 % of its rotor radius; without contact
    rings the largest displacement as 5 % of the model size."""
    gaps = [(d["clearance"], d["rotor_radius"]) for d in scene.contact
            if d.get("clearance", 0) > 0 and d.get("rotor_radius", 0) > 0]
    if gaps:
        return float(min(0.08 * R / g for g, R in gaps))
    amax = float(np.max(np.abs(q), initial=0.0))
    return 0.05 * scene.length / amax if amax > 0 else 1.0


def _n_contact(c) -> int:
    kind, d, ang, f = c
    return f.shape[0] if f.ndim == 2 else 1


def _frame_contacts(contacts, scene, drawn, full_q, j, M):
    P, F = [], []
    for kind, d, ang, f in contacts:
        if kind == "ring":
            c = np.asarray(d["stator_centre"], float).copy()
            if d.get("stator_node") is not None:
                c = _node_positions(scene, [d["stator_node"]], full_q, j, M)[0]
                c[0] = d["x"]
            R = d["radius"]  # on the ring's face towards +x (the axial views' camera side)
            P.append(c + np.array([d.get("half_width", 0.0), R * np.cos(ang[j]),
                                   R * np.sin(ang[j])]))
            F.append(np.atleast_1d(f[j]))
        elif kind == "tips":
            pts = drawn["blades"][d["blade_points"][:, 2:]].mean(axis=1)
            P.append(pts)
            F.append(f[:, j])
        elif kind == "node_ring":
            inner = _node_positions(scene, d["inner"], full_q, j, M)
            c = inner.mean(axis=0)
            r = float(np.mean(np.linalg.norm(inner[:, 1:] - c[1:], axis=1)))
            P.append(c + r * np.stack([np.zeros_like(ang), np.cos(ang), np.sin(ang)], -1))
            F.append(f[:, j])
        else:
            P.append(_node_positions(scene, d["nodes"], full_q, j, M))
            F.append(f[:, j])
    return np.vstack([np.atleast_2d(p) for p in P]), np.concatenate(F)


__all__ = ["render_mode", "mode_points", "animate_mode", "animate_contact", "write_frames", "save_png"]
