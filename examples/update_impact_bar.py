"""Update a free-free Timoshenko bar against a real hammer test (LADISK data set).

Reads shared/data/ladisk-beam-impact/acceleration.lvm (one impact, one accelerometer), extracts
the five bending modes below 10 kHz, and identifies the bar's thickness and E with the assumed
length, width, density and accelerometer of models/impact_bar.yaml; then the same with an
Euler–Bernoulli bar (shear deformation and rotary inertia off), which cannot match the frequency
ratios. Writes the report (tables, MAC, FRF overlay, stabilisation diagram) and the updated model
into ./update_impact_bar/.

Run: python examples/update_impact_bar.py [path/to/acceleration.lvm]
"""
import sys
from pathlib import Path

import numpy as np

import windmill_fe as wf
from windmill_fe.results import FRF
from windmill_fe.updating.extraction import extract_modes, frf_from_impact_lvm
from windmill_fe.updating.parameters import parameter
from windmill_fe.updating.report import write_report
from windmill_fe.updating.update import modal_frf, update

#: the shipped LADISK record, beside the repository (or the path given)
LVM = Path(sys.argv[1] if len(sys.argv) > 1 else
           Path(__file__).resolve().parents[2] / "shared" / "data" / "ladisk-beam-impact"
           / "acceleration.lvm")
OUT = Path("update_impact_bar")


def main():
    frf = frf_from_impact_lvm(LVM).band(300.0, 10000.0)
    est = extract_modes(frf, fmin=300.0, fmax=10000.0, n_modes=5)
    print("extracted [Hz]:", np.round(est.frequency_hz, 1), " zeta:",
          np.round(est.damping_ratio, 5))
    params = [parameter("h", "section", {"group": "bar"}, "height", bounds=(2e-3, 40e-3)),
              parameter("E", "E", {"material": "steel"}, bounds=(50e9, 400e9))]
    tim = update(wf.load_model("impact_bar"), est, params, dofs=("uz", "ry"), frf=frf,
                 pairing="order")   # one accelerometer: the k-th bending mode with the k-th
    print("\nTimoshenko bar\n" + tim.table())
    eb_model = wf.load_model("impact_bar", overrides=[
        "elements[0].shear_deformation=false", "elements[0].rotary_inertia=false"])
    eb = update(eb_model, est, [parameter("E", "E", {"material": "steel"},
                                          bounds=(1e9, 4000e9))],
                dofs=("uz", "ry"), pairing="order")
    print("\nEuler–Bernoulli bar (h and E not separable: E alone)\n" + eb.table())
    f = est.frequency_hz
    print("\nratios f_n/f_1  measured:", np.round(f / f[0], 4))
    print("               Timoshenko:", np.round(tim.f_after / tim.f_after[0], 4))
    print("          Euler–Bernoulli:", np.round(eb.f_after / eb.f_after[0], 4))
    lines = np.asarray(frf.frequencies)
    H = {lab: FRF(lines, modal_frf(r.modes, frf.inputs, frf.outputs, lines,
                                    r.modal_damping, frf.kind), frf.kind, list(frf.inputs),
                  list(frf.outputs), "modal")
         for lab, r in (("Timoshenko", tim), ("Euler-Bernoulli", eb))}
    files = write_report(tim, OUT, measured_frf=frf, model_frfs=H, estimate=est,
                         title="LADISK bar: Timoshenko update")
    print("\nwritten:", ", ".join(str(p) for p in files.values()))


if __name__ == "__main__":
    main()
