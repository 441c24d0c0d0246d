"""Campbell diagram of the test-rig set-up A (seed Table 6.1): damped natural frequencies of the
FE rotor/stator model over 0–30 Hz, whirl-coloured (forward blue, backward red), with the
1 EO and ½ EO lines and the critical speeds where they cross.

Writes campbell.png."""
import numpy as np

import windmill_fe as wf
from windmill_fe.linear import campbell
from windmill_fe.viz import plots

system = wf.assemble(wf.load_model("rig_setup_A"))
speeds = np.linspace(0.0, 2 * np.pi * 30.0, 31)          # rad/s, 0–30 Hz
camp = campbell(system, speeds, n_modes=6, engine_orders=(1.0, 0.5))
for c in camp.critical_speeds:
    print(f"mode {c['mode'] + 1}, {c['engine_order']:g} EO: {c['speed_rpm']:.0f} rpm "
          f"({c['frequency_hz']:.2f} Hz, {c['whirl']})")
plots.campbell(camp).savefig("campbell.png", dpi=120)   # same as camp.plot()
print("written campbell.png")
