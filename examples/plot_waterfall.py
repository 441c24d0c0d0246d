"""Z-mod (waterfall) plot over speed (seed 5.4, Fig. 4.21): a run-up of the seed's case D
(stator offset, massless stator) through its sub-harmonic range, cut into windows of 8
revolutions; the colour is the full-spectrum amplitude in dB on an engine-order axis (1 EO
lines dashed; ½ EO content appears between 2 and 3 rad/s).

Writes waterfall.png."""
import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.time import sweep
from windmill_fe.viz import plots

model = wf.load_model("jeffcott_4dof", overrides=[
    "elements[2].mass=0", "elements[3].stator_offset=1", "elements[3].stator_offset_phase=90 deg"])
run_up = sweep(NonlinearProblem(wf.assemble(model)), 1.5, 3.0, 0.01)
fig = plots.waterfall(run_up, "rotor", window_rev=8, x="order", max_order=3.0)
fig.savefig("waterfall.png", dpi=120)
print(f"{run_up.env_speed.size} revolutions from {run_up.env_speed[0]:.2f} to "
      f"{run_up.env_speed[-1]:.2f} rad/s; written waterfall.png")
