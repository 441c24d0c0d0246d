"""Full spectrum in dB with a ½ EO grid (seed 5.4, Figs 6.14, 7.8): the whirl r = uy + i uz of
the seed's case D (stator offset, massless stator) at Ω = 2.4 rad/s, cut to an integer number
of revolutions (no window); positive frequencies are forward whirl, negative backward. The
strongest lines are listed with their engine-order fractions (windmill_fe.post.signals).

Writes spectrum.png."""
import numpy as np

import windmill_fe as wf
from windmill_fe.post import signals as signal
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.time import integrate
from windmill_fe.viz import plots

model = wf.load_model("jeffcott_4dof", overrides=[
    "elements[2].mass=0", "elements[3].stator_offset=1", "elements[3].stator_offset_phase=90 deg"])
history = integrate(NonlinearProblem(wf.assemble(model), speed=2.4), n_revolutions=80,
                    x0="linear", method="LSODA")

fig = plots.spectrum(history, revolutions=40, grid=0.5)   # the last 40 revolutions
fig.savefig("spectrum.png", dpi=120)

t, phi, r = signal.record_of(history, "rotor")
keep = phi >= phi[-1] - 2 * np.pi * 40
t, r = signal.trim_to_revolutions(t[keep], phi[keep], r[keep])
spec = signal.full_spectrum(r, t[1] - t[0], speed_hz=2.4 / (2 * np.pi))
for p in signal.find_peaks(spec, threshold_db=-30)[:6]:
    print(f"{p.frequency_hz:+.4f} Hz  {p.db:6.1f} dB  {p.direction:8s} order {p.fraction}")
print("written spectrum.png")
