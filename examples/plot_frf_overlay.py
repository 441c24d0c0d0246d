"""Measured vs model FRFs, magnitude and phase (seed Figs 7.1, 7.6): the free-free rig shaft
(models/rig_shaft_free_free.yaml) against a SYNTHETIC "measurement" — the same shaft with a
3 % stiffer material, 1 % modal damping and 2 % complex noise (a stand-in for a hammer test;
real data come in through windmill_fe.updating readers with the same frequencies / H / kind).

Writes frf_overlay.png."""
import numpy as np

import windmill_fe as wf
from windmill_fe.linear import frf
from windmill_fe.results import FRF
from windmill_fe.viz import plots

f = np.linspace(20.0, 700.0, 1200)                                  # Hz
points = dict(inputs=[(1, "uy")], outputs=[(1, "uy"), (11, "uy")])  # hammer at the end

model = frf(wf.assemble(wf.load_model("rig_shaft_free_free")), frequencies_hz=f, **points)
stiffer = wf.load_model("rig_shaft_free_free", overrides=[
    "materials.steel.E=217.3e9", "elements[0].beta=1e-5"])
truth = frf(wf.assemble(stiffer), frequencies_hz=f, **points)
rng = np.random.default_rng(0)
noise = 1 + 0.02 * (rng.normal(size=truth.H.shape) + 1j * rng.normal(size=truth.H.shape))
measured = FRF(f, truth.H * noise, "receptance", truth.inputs, truth.outputs)

fig = plots.frf_overlay({"measured (synthetic)": measured}, {"FE model": model}, db=True)
fig.savefig("frf_overlay.png", dpi=120)
print("written frf_overlay.png")
