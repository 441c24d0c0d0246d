"""Orbits with the 1/rev strobe (seed Figs 6.8–6.11, 7.13): the seed's case D (stator ring
offset ε_s = 1 at 90°, massless stator) at Ω = 2.4 rad/s, inside its sub-harmonic range
2 < Ω < 3 (Fig. 4.21), marched in time; rotor blue, stator green, the lighter dots where the
shaft angle passes 0 — two clusters for the ½ EO motion. Beside it the full annular rub of the
Table 4.1 model at Ω = 1.2 by harmonic balance (one dot: synchronous).

Writes orbits.png."""
import numpy as np

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.time import integrate
from windmill_fe.viz import plots

case_d = wf.load_model("jeffcott_4dof", overrides=[
    "elements[2].mass=0", "elements[3].stator_offset=1", "elements[3].stator_offset_phase=90 deg"])
history = integrate(NonlinearProblem(wf.assemble(case_d), speed=2.4), n_revolutions=80,
                    x0="linear", method="LSODA")

table41 = NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof")))
hb = HarmonicBalance(table41, 5)
branch = continue_branch(hb, 0.8, 1.2, progress=False, stability=False)
rub = hb.solution(branch.states[-1], branch.parameters[-1])

fig = plots.orbits([history, rub], revolutions=10, gap=None,
                   titles=["case D, Ω = 2.4 rad/s (time marching)",
                           "Table 4.1, Ω = 1.2 rad/s (HBM, full rub)"])
fig.savefig("orbits.png", dpi=120)
print(f"rotor amplitude {history.amplitude('rotor', 10):.3f} (case D), "
      f"{rub.amplitude('rotor'):.3f} (full rub); written orbits.png")
