"""Response envelope vs speed (seed Fig. 4.41): the periodic-response branch of the 4-DOF
Jeffcott rotor/stator with h = 3, γ_m = 0.1, traced by harmonic balance with Hill stability
(stable '+', unstable 'o', folds as diamonds, the gap as a dashed line), overlaid with a
run-up and a run-down by time marching (their per-revolution envelopes jump at the folds).

Writes envelope.png."""
import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.time import sweep
from windmill_fe.viz import plots

# models/jeffcott_4dof.yaml: elements[2] = stator suspension, elements[3] = contact "rub"
model = wf.load_model("jeffcott_4dof", overrides=[
    "elements[2].mass=0.1", "elements[3].clearance=3", "elements[3].law=smooth_linear"])
problem = NonlinearProblem(wf.assemble(model))

branch = continue_branch(HarmonicBalance(problem, 3), 0.5, 3.0, progress=False)
for e in branch.folds:
    print(f"fold at Ω = {e['parameter']:.4f} rad/s")

up = sweep(problem, 0.5, 2.0, 0.01)      # run-up at Ω̇ = 0.01 rad/s²
down = sweep(problem, 2.0, 0.5, 0.01)    # run-down
fig = plots.envelope([branch, up, down], outputs="rotor",
                     labels=["HBM branch", "run-up", "run-down"])
fig.savefig("envelope.png", dpi=120)
print("written envelope.png")
