"""Mode shapes of rig set-up A in 3D, off-screen: a PNG per mode, one animated mode (GIF and
MP4) and the shapes for ParaView (VTU). Runs without a display.

    python examples/render_modes.py [OUTPUT_DIR]
"""
import sys
from pathlib import Path

import windmill_fe as wf
from windmill_fe.linear import modal
from windmill_fe.viz.export import export_modes
from windmill_fe.viz.render import animate_mode, render_mode

out = Path(sys.argv[1] if len(sys.argv) > 1 else "render_out")
out.mkdir(parents=True, exist_ok=True)

model = wf.load_model("rig_setup_A")
system = wf.assemble(model)
modes = modal(system, speed=1500 * 3.14159 / 30, n_modes=6)   # 1500 rpm, in rad/s

for k in range(3):                                # k is 0-based; the caption says "mode k+1"
    render_mode(modes, k, model=model, window_size=(800, 500), filename=out / f"mode{k + 1}.png")
animate_mode(modes, 1, model=model, filename=[out / "mode2.gif", out / "mode2.mp4"],
             n_frames=24, fps=12, window_size=(480, 320))
export_modes(modes, model, out / "modes.vtu")     # ParaView: Warp By Vector on mode2_...
print(f"written to {out}/: mode1-3.png, mode2.gif, mode2.mp4, modes.vtu")
