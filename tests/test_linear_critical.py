"""Critical speeds (issue 14, item 2): the refinement of a crossing f_k(Ω) = eΩ/2π must not
depend on the speed grid, and the mode at the reported critical speed must sit on the
engine-order line.

The rotor (built here): a 0.8 m × Ø25 mm steel shaft, one disc at midspan (12 kg,
Ip 0.12, Id 0.065 kg m²), two isotropic bearings 5e4 N/m at the ends — a midspan-disc
Jeffcott rotor. Its lowest pair (disc translation, hardly gyroscopic) crosses 1× at
702.164 rpm (backward) and 702.167 rpm (forward), the next backward mode at 1945.36 rpm. On
the issue's 5-point grid 0 … 209.44 rad/s the quadratic-fit refinement (dense solver) put the
forward critical at 987.04 rpm, where that mode is at 11.70 Hz, 29 % below the 1× line.

Tolerances: 1e-6 relative (the acceptance criterion). The root finder works to 1e-12 and the
eigen-solver to ~1e-12, so measured agreement is ~1e-11; the old refinement was off by
0.5 – 29 %.
"""
from __future__ import annotations

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.linear import campbell, modal
from rotor_yaml import disc_rotor_yaml

ROTOR = disc_rotor_yaml("midspan_jeffcott", 0.8, 10, 25, discs=[(6, 12.0, 0.12, 0.065)],
                        bearings=[(1, 5.0e4), (11, 5.0e4)])
GRIDS = [(0.0, 209.43951023931953, 5), (0.0, 209.43951023931953, 6),
         (0.0, 209.43951023931953, 9), (0.0, 300.0, 7), (0.0, 250.0, 13), (10.0, 190.0, 8)]
RTOL = 1e-6  # see the module docstring


@pytest.fixture(scope="module")
def rotor():
    return wf.assemble(wf.load_model("midspan_jeffcott.yaml", text=ROTOR))


@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "sparse"])
def test_critical_speeds_do_not_depend_on_the_grid(rotor, sparse):
    per_grid = []
    for lo, hi, n in GRIDS:
        c = campbell(rotor, np.linspace(lo, hi, n), n_modes=4, sparse=sparse)
        crit = [x for x in c.critical_speeds if x["speed_rad_s"] <= 180.0]  # in every grid
        per_grid.append(sorted((x["whirl"], x["speed_rad_s"]) for x in crit))
        for x in crit:
            # modal at the critical speed: one mode on the 1× line
            m = modal(rotor, x["speed_rad_s"], 4)
            f_line = x["engine_order"] * x["speed_rad_s"] / (2 * np.pi)
            assert np.min(np.abs(m.frequency_hz - f_line)) <= RTOL * f_line, (lo, hi, n, x)
            assert x["frequency_hz"] == pytest.approx(f_line, rel=1e-12)
    ref = per_grid[0]
    assert [w for w, _ in ref] == ["backward", "forward"]  # one crossing each below 180 rad/s
    for got, grid in zip(per_grid, GRIDS):
        assert [w for w, _ in got] == [w for w, _ in ref], grid
        np.testing.assert_allclose([s for _, s in got], [s for _, s in ref], rtol=RTOL,
                                   err_msg=str(grid))


def test_critical_speed_is_on_the_mode(rotor):
    """The issue's grid: the backward critical is where modal puts the backward mode at the
    speed itself (f = Ω/2π to 1e-6), and its whirl is the mode's."""
    c = campbell(rotor, np.linspace(0.0, 209.43951023931953, 5), n_modes=4)
    for x in c.critical_speeds:
        m = modal(rotor, x["speed_rad_s"], 4)
        j = int(np.argmin(np.abs(m.frequency_hz - x["frequency_hz"])))
        assert m.frequency_hz[j] == pytest.approx(x["frequency_hz"], rel=RTOL)
        assert m.whirl[j] == x["whirl"]
