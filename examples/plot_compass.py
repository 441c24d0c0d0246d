"""Compass (phasor) plots of the forces in full annular rub (seed Figs 4.11–4.16): the Table 4.1
Jeffcott rotor/stator (γ_m = 0.5) by harmonic balance at four speeds. Top: the rotor's inertia,
stiffness and damping forces (blue), the contact force on it (red), the unbalance (black, the
0° reference); bottom: the sums of inertia + stiffness + damping of rotor (blue) and stator
(green), the contact force on the stator (red), the unbalance. The arrows of each body close
to zero (windmill_fe.post.force_balance).

Writes compass_rotor.png and compass_sums.png."""
import numpy as np

import windmill_fe as wf
from windmill_fe.post.force_balance import force_balance
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.viz import plots

problem = NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof")))
hb = HarmonicBalance(problem, 1)
balances, y = [], None
for speed in np.linspace(0.85, 1.4, 12):        # natural continuation through the rub range
    sol = hb.solve(speed, y, stability=False)
    y = hb.pack(sol.harmonics)
    if np.any(np.isclose(speed, [0.9, 1.1, 1.25, 1.4])):
        balances.append(force_balance(sol, problem))

for fb in balances:
    print(f"Ω = {fb.speed:.2f}: |contact on stator| = {abs(fb.forward['stator']['contact']):.3f} "
          f"N, force balance residual {fb.relative_residual():.1e}")
plots.compass(balances, body="rotor").savefig("compass_rotor.png", dpi=120)
plots.compass(balances).savefig("compass_sums.png", dpi=120)
print("written compass_rotor.png, compass_sums.png")
