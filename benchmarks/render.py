"""Off-screen rendering cost per frame on a ~10k-DOF engine-like model (windmill_fe/viz).

The model (built here, not shipped: a 10k-DOF model would make the per-model dense checks of
tests/test_models.py heavy) is a two-spool engine: an LP shaft (600 Timoshenko tubes, fan disc
with 24 blades against a rigid casing ring, three turbine discs), an HP shaft (400 tubes, five
compressor discs from geometry, one turbine disc), a casing tube (660 tubes), LP/HP bearings to
the casing, an inter-shaft bearing and two engine mounts; 6 DOFs per node.

Measured in one process, same window, same frames (a damped mode over one period):

- ``in place``: the windmill_fe way: scene and plotter made once; per frame one sparse product
  per part (precomputed for the mode: two), the points of the existing meshes updated, render,
  read back the image;
- ``naive``: per frame the whole surface is rebuilt (``build_scene``), new PolyData made and
  the actors replaced, then render and read back;
- the geometry part alone (no rendering) of both.

Prints seconds per frame and the ratios. Run: ``python benchmarks/render.py [--frames N]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.pop("DISPLAY", None)  # headless, as in CI


def engine_like_yaml(n_lp=600, n_hp=400, n_casing=660) -> str:
    """YAML text of the engine-like model (SI units)."""
    return f"""\
name: engine_like
description: two-spool engine-like model for the rendering benchmark
reference_speed: 300.0
materials:
  steel: {{E: 210.0e9, rho: 7850.0, nu: 0.3}}
  ti: {{E: 110.0e9, rho: 4430.0, nu: 0.34}}
spools:
  lp: {{speed_ratio: 1.0}}
  hp: {{speed_ratio: 1.6}}
nodes:
  - line: {{first_id: 1, count: {n_lp + 1}, start: [0, 0, 0], end: [3.0, 0, 0]}}
  - line: {{first_id: 5001, count: {n_hp + 1}, start: [0.8, 0, 0], end: [2.2, 0, 0]}}
  - line: {{first_id: 10001, count: {n_casing + 1}, start: [-0.15, 0, 0], end: [3.15, 0, 0]}}
elements:
  - {{type: timoshenko_beam, name: lp_shaft, chain: {{first: 1, last: {n_lp + 1}}},
      material: steel, outer_diameter: 0.09, inner_diameter: 0.07, spool: lp}}
  - {{type: timoshenko_beam, name: hp_shaft, chain: {{first: 5001, last: {5001 + n_hp}}},
      material: steel, outer_diameter: 0.16, inner_diameter: 0.13, spool: hp}}
  - {{type: timoshenko_beam, name: casing, chain: {{first: 10001, last: {10001 + n_casing}}},
      material: steel, outer_diameter: 1.70, inner_diameter: 1.68}}
  - {{type: disc, name: fan, node: 41, mass: 60.0, Ip: 3.675, Id: 1.9, spool: lp}}
  - {{type: disc, name: lpt1, node: {n_lp - 80}, mass: 15.0, Ip: 0.5, Id: 0.26, spool: lp}}
  - {{type: disc, name: lpt2, node: {n_lp - 60}, mass: 15.0, Ip: 0.5, Id: 0.26, spool: lp}}
  - {{type: disc, name: lpt3, node: {n_lp - 40}, mass: 15.0, Ip: 0.5, Id: 0.26, spool: lp}}
{''.join(f'''  - {{type: disc, name: hpc{i}, node: {5001 + 40 + 30 * i}, material: ti,
      outer_diameter: 0.45, inner_diameter: 0.16, width: 0.03, spool: hp}}
''' for i in range(5))}  - {{type: disc, name: hpt, node: {5001 + n_hp - 60}, mass: 25.0, Ip: 0.6, Id: 0.31, spool: hp}}
  - {{type: bearing, name: lp_front, nodes: [71, {10001 + 110}], k: 5.0e7, c: 2.0e3}}
  - {{type: bearing, name: lp_rear, nodes: [{n_lp - 10}, {10001 + n_casing - 40}], k: 5.0e7,
      c: 2.0e3}}
  - {{type: bearing, name: hp_front, nodes: [5011, {10001 + 190}], k: 1.0e8, c: 2.0e3}}
  - {{type: bearing, name: inter_shaft, nodes: [{5001 + n_hp - 10}, {int(round(2.15 / 3.0 * n_lp)) + 1}],
      k: 2.0e7, c: 1.0e3}}
  - {{type: bearing, name: mount_front, nodes: [{10001 + 130}], k: 2.0e8, c: 1.0e4, kxx: 1.0e8}}
  - {{type: bearing, name: mount_rear, nodes: [{10001 + n_casing - 130}], k: 2.0e8, c: 1.0e4}}
  - {{type: bearing, name: lp_thrust, nodes: [1], k: 1.0e3, kxx: 1.0e8}}
  - {{type: bearing, name: hp_thrust, nodes: [5001], k: 1.0e3, kxx: 1.0e8}}
  - type: blade_casing_contact
    name: fan_rub
    spool: lp
    disc_node: 41
    blades: 24
    hub_radius: 0.35
    blade_length: 0.45
    casing_radius: 0.802
    k_c: 1.0e7
    mu: 0.1
constraints:
  - {{nodes: [1, 5001, 10001], dofs: [rx]}}
"""


def _whirl_mode(system):
    """A circular whirl of the lowest bending pair, φ1 + iφ2, as a one-mode Modes result (the
    undamped eigsh of reduction.lowest_modes: the damped gyroscopic ``linear.modal`` of this
    model takes ~30 s on the loaded 2-core machine, and rendering does not depend on it)."""
    from windmill_fe.system.reduction import lowest_modes
    from windmill_fe.results import Modes
    w2, V = lowest_modes(system.K, system.M, 2)
    shape = V[:, 0] + 1j * V[:, 1]
    trans = np.array([d in ("ux", "uy", "uz") for _, d in system.dofs])
    shape = shape / shape[trans][np.argmax(np.abs(shape[trans]))]
    return Modes(speed=0.0, eigenvalues=np.array([1j * np.sqrt(w2[0])]), shapes=shape[:, None],
                 dofs=list(system.dofs), whirl=["forward"], whirl_index=np.array([1.0]))


def _timed(fn, n):
    t0 = time.perf_counter()
    for j in range(n):
        fn(j)
    return (time.perf_counter() - t0) / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--size", default="640x480")
    args = ap.parse_args(argv)
    W, H = (int(v) for v in args.size.split("x"))

    import windmill_fe as wf
    from windmill_fe.viz.geometry import build_scene
    from windmill_fe.viz.render import _ModeFrames, _View

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "engine_like.yaml"
        f.write_text(engine_like_yaml())
        t0 = time.perf_counter()
        model = wf.load_model(str(f))
        system = wf.assemble(model)
        t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    modes = _whirl_mode(system)
    t_modal = time.perf_counter() - t0
    t0 = time.perf_counter()
    mf = _ModeFrames(modes, 0, model, None, None, None)
    t_scene = time.perf_counter() - t0
    n_pts = sum(p.n_points for p in mf.scene.parts.values())
    print(f"engine-like model: {len(model.nodes)} nodes, {len(model.elements)} elements, "
          f"{system.n} DOFs (load + assemble {t_load:.2f} s, lowest undamped modes "
          f"{t_modal:.2f} s)")
    print(f"scene: {n_pts} surface points in {len(mf.scene.parts)} parts, built in "
          f"{t_scene:.3f} s; window {W}x{H}, {args.frames} frames per variant")
    thetas = 2 * np.pi * np.arange(args.frames) / args.frames
    full = mf.scene.full(modes.dofs, modes.shapes[:, 0])

    # --- geometry only ---------------------------------------------------------------------
    def geo_inplace(j):
        for kind in mf.scene.parts:
            mf.points(kind, thetas[j])

    def geo_naive(j):
        sc = build_scene(model)
        q = np.real(full * np.exp(1j * thetas[j]))[:, None]
        for kind, part in sc.parts.items():
            t, r = part.station_motion(q)
            sc.polydata(kind, part.points(t[:, :, 0], None if r is None else r[:, :, 0],
                                          scale=mf.scale))

    g_in = _timed(geo_inplace, args.frames)
    g_nv = _timed(geo_naive, args.frames)

    # --- full frames (render + read back) ---------------------------------------------------
    view = _View(mf.scene, (W, H), "iso")
    view.text(mf.caption)
    view.image()  # first render (shader compilation) outside the timing

    def frame_inplace(j):
        for kind in mf.scene.parts:
            view.set_points(kind, mf.points(kind, thetas[j]))
        view.image()

    f_in = _timed(frame_inplace, args.frames)
    view.close()
    naive = _View(mf.scene, (W, H), "iso")   # same camera; its meshes replaced per frame
    naive.plotter.clear_actors()
    naive.text(mf.caption)
    naive.image()
    actors = {}

    def frame_naive(j):
        sc = build_scene(model)
        q = np.real(full * np.exp(1j * thetas[j]))[:, None]
        for kind, part in sc.parts.items():
            t, r = part.station_motion(q)
            mesh = sc.polydata(kind, part.points(t[:, :, 0], None if r is None else r[:, :, 0],
                                                 scale=mf.scale))
            if kind in actors:
                naive.plotter.remove_actor(actors[kind], render=False)
            actors[kind] = naive.plotter.add_mesh(mesh, color="#8f9aa6", render=False)
        naive.image()

    f_nv = _timed(frame_naive, args.frames)
    naive.close()

    print(f"geometry per frame: in place {g_in * 1e3:8.2f} ms   naive rebuild {g_nv * 1e3:8.2f} "
          f"ms   ratio {g_nv / g_in:6.1f}x")
    print(f"full frame (geometry + render + read back): in place {f_in:.3f} s/frame   naive "
          f"{f_nv:.3f} s/frame   ratio {f_nv / f_in:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
