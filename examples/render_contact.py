"""Rub of rig set-up A (ring_contact between the disc rim and the stator ring) animated in
3D: a modal-reduced time integration from rest at the rotor's critical speed, then the rotor
orbiting inside the stator with displacements and clearance magnified alike, contact points
coloured by the contact force; the time series for ParaView (XDMF).

    python examples/render_contact.py [OUTPUT_DIR]
"""
import sys
from pathlib import Path

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.time import integrate
from windmill_fe.viz.export import export_response
from windmill_fe.viz.render import animate_contact

out = Path(sys.argv[1] if len(sys.argv) > 1 else "render_out")
out.mkdir(parents=True, exist_ok=True)

model = wf.load_model("rig_setup_A")
system = wf.assemble(model)
problem = NonlinearProblem(system, speed=model.reference_speed)   # 17.1 Hz
history = integrate(problem, n_revolutions=10, samples_per_rev=24, method="LSODA", reduced=8)

animate_contact(history, model=model, system=system, filename=[out / "rub.gif", out / "rub.mp4"],
                n_frames=60, fps=15, frames_from=0.4)  # the last 60 % (after the first contact)
export_response(history, model, out / "rub.xdmf")
print(f"last-revolution amplitude {history.amplitude('rotor') * 1e3:.3g} mm; written to "
      f"{out}/: rub.gif, rub.mp4, rub.xdmf")
