"""Contact penetration (seed Figs 4.8–4.10): a run-up of the Table 4.1 Jeffcott rotor/stator by
time marching; left the rotor and stator envelopes with the per-revolution maximum penetration
δ = |r_r − r_s| − h (red), right the penetration over time.

Writes contact_depth.png."""
import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.time import sweep
from windmill_fe.viz import plots

problem = NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof")))
run_up = sweep(problem, 0.5, 2.0, 0.01)

fig, axes = plots.figure(1, 2, figsize=(12, 4.5))
plots.envelope(run_up, problem=problem, ax=axes[0, 0])
plots.contact_depth(run_up, problem, against="time", ax=axes[0, 1])
fig.savefig("contact_depth.png", dpi=120)
print("written contact_depth.png")
