"""Modal extraction from a real hammer test (LADISK free-free bar, one impact, one accelerometer).

    python examples/update_extract_impact.py [path/to/acceleration.lvm] [out_dir]

Reads the LabVIEW record (tab separated, decimal comma), checks the impact (double hit,
overload), estimates the H1 accelerance, identifies the bending modes below 10 kHz (pLSCF
stabilisation + LSFD) and writes the FRF (UFF 58), the modes (npz) and the stabilisation
diagram (PNG).
"""
from __future__ import annotations

import sys
from pathlib import Path

from windmill_fe.updating.extraction import (extract_modes, frf_from_impact_lvm,
                                             peak_frequencies)
from windmill_fe.updating.measured import write_uff

#: the shipped LADISK record, beside the repository
LVM = (Path(__file__).resolve().parents[2] / "shared" / "data" / "ladisk-beam-impact"
       / "acceleration.lvm")


def main(path=LVM, out_dir="."):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frf = frf_from_impact_lvm(path)                      # H1, force window, checks
    modes = extract_modes(frf, fmin=300.0, fmax=10000.0, n_modes=5, max_order=60)
    peaks = peak_frequencies(frf, modes.frequency_hz)
    print(f"{'mode':>4} {'f [Hz]':>10} {'zeta [%]':>9} {'FRF peak [Hz]':>14}")
    for k, (f, z, p) in enumerate(zip(modes.frequency_hz, modes.damping_ratio, peaks), 1):
        print(f"{k:>4} {f:>10.2f} {100 * z:>9.3f} {p:>14.2f}")
    write_uff(frf, out / "impact_h1.uff")
    modes.save(out / "impact_modes.npz")
    modes.stabilization.plot().savefig(out / "impact_stabilization.png", dpi=110)
    return modes


if __name__ == "__main__":
    main(*(sys.argv[1:3]))
