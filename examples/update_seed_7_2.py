"""The seed's section 7.2 updating study, step by step (von Groll, Windmilling in Aero-Engines).

1. The bare rig shaft (models/rig_shaft_free_free.yaml): E alone tuned so that the first five
   free-free bending frequencies match a reference set (a finer model with E = 205 GPa stands in
   for the hammer test, whose numbers the seed does not print).
2. The shaft with its three collets, modelled (a) as thicker shaft sections, (b) as lumped masses,
   (c) as lumped masses with a locally raised E, against FRFs of a finer collet model
   (models/rig_shaft_collets_reference.yaml): (a) too stiff above mode 2, (b) too soft, (c)
   matches after updating E of the collet elements. Writes the FRF overlays (seed Figures 7.1,
   7.3, 7.5, 7.6) and the updated model into ./update_seed_7_2/.

Run: python examples/update_seed_7_2.py
"""
from pathlib import Path

import numpy as np

import windmill_fe as wf
from windmill_fe.results import FRF
from windmill_fe.updating.extraction import extract_modes
from windmill_fe.updating.parameters import parameter
from windmill_fe.updating.report import frf_overlay
from windmill_fe.updating.sensitivities import block_index, block_modes
from windmill_fe.updating.update import as_modal_data, modal_frf, update

OUT = Path("update_seed_7_2")
POINTS = [0.0, 0.15, 0.35, 0.65, 0.9]   # accelerometers x [m]; hammer at x = 0
LINES = np.arange(5.0, 1100.0, 0.25)    # Hz
ZETA = 0.005                            # damping of the reference "measurement"


def node_at(model, x):
    ids = [n for n in model.nodes if n < 1000]
    return min(ids, key=lambda n: abs(model.nodes[n].xyz[0] - x))


def block(model):
    s = wf.assemble(model)
    return block_modes(s, block_index(s, ("uy", "rz")))


def frf_of(model, zeta=ZETA):
    outs = [(node_at(model, x), "uy") for x in POINTS]
    H = modal_frf(block(model), [outs[0]], outs, LINES, zeta, "accelerance")
    return FRF(LINES, H, "accelerance", [outs[0]], outs, "modal")


def measured(reference, target, n):
    est = extract_modes(frf_of(reference), fmin=20.0, fmax=1050.0)
    data = as_modal_data(est, dofs=[(node_at(target, x), "uy") for x in POINTS])
    k = np.argsort(data.frequency_hz)[:n]
    return type(data)(data.frequency_hz[k], data.damping_ratio[k], data.shapes[:, k], data.dofs)


def overlay(meas, model, name, title):
    # same accelerometer positions, other node numbers: label the model's FRF as measured
    model = FRF(model.frequencies, model.H, model.kind, meas.inputs, meas.outputs, "modal")
    fig = frf_overlay(meas, {"model": model}, pairs=[(0, 0), (2, 0)])
    fig.suptitle(title)
    fig.savefig(OUT / name, dpi=110)


def main():
    OUT.mkdir(exist_ok=True)
    bare_ref = wf.load_model("rig_shaft_free_free", overrides=[
        "nodes[0].line.count=101", "elements[0].chain.last=101", "materials.steel.E=205e9"])
    bare = wf.load_model("rig_shaft_free_free")
    r1 = update(bare, measured(bare_ref, bare, 5), [parameter("E", "E", {"material": "steel"})])
    E = r1.values[0]
    print("step 1: bare shaft, E alone\n" + r1.table() + "\n")
    overlay(frf_of(bare_ref), frf_of(r1.model), "fig7_1_bare_shaft.png", "bare shaft (7.1)")

    ref = wf.load_model("rig_shaft_collets_reference")
    meas_frf = frf_of(ref)
    target = wf.load_model("rig_shaft_collets_masses_E")
    data = measured(ref, target, 6)
    print("reference (finer collet model) frequencies [Hz]:", np.round(data.frequency_hz, 2))
    for k, fig, title in (("thick", "fig7_3_thick.png", "collets as thick sections (7.3)"),
                          ("masses", "fig7_5_masses.png", "collets as masses (7.5)")):
        m = wf.load_model(f"rig_shaft_collets_{k}", overrides=[f"materials.steel.E={E}"])
        err = block(m).frequency_hz[:6] / data.frequency_hz - 1
        print(f"({'a' if k == 'thick' else 'b'}) {k:6s} errors [%]:", np.round(100 * err, 2))
        overlay(meas_frf, frf_of(m), fig, title)
    m = wf.load_model("rig_shaft_collets_masses_E", overrides=[
        f"materials.steel.E={E}", f"materials.collet_steel.E={E}"])
    first5 = type(data)(data.frequency_hz[:5], data.damping_ratio[:5], data.shapes[:, :5],
                        data.dofs)
    r3 = update(m, first5, [parameter("E_collet", "E", {"material": "collet_steel"},
                                      bounds=(50e9, 5000e9))])
    print("\n(c) masses + raised E of the collet elements, updated\n" + r3.table())
    overlay(meas_frf, frf_of(r3.model), "fig7_6_updated.png", "masses + raised E (7.6)")
    r3.write_model(OUT / "rig_shaft_collets_updated.yaml")
    print(f"\nwritten: {', '.join(sorted(p.name for p in OUT.iterdir()))}")


if __name__ == "__main__":
    main()
