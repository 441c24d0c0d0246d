"""Campbell tracking follows the n lowest modes at every speed (issue 14, item 3): modes
entering the window as the speed rises (backward modes of gyroscopic discs falling) are
shown, modes leaving it stop, MAC tracking continues across.

The rotor (built here): 1 m × Ø40 mm steel shaft on two isotropic bearings (5e6 N/m at
x = 0 and 0.7 m), a disc between them (15 kg, Ip 0.9, Id 0.45 kg m²) and an overhung one at
the free end (10 kg, Ip 0.6, Id 0.3 kg m²): thin discs (Ip = 2 Id), strongly gyroscopic. At
standstill the 4 lowest are the pairs at 32.85 and 64.08 Hz; the third pair's backward mode
falls into the 4 lowest from ~600 rad/s on while the second pair's forward mode leaves. The
old tracking kept following the standstill set (at 1000 rad/s it listed 65.28 Hz where the
fourth-lowest mode is at 63.79 Hz).

Reference: ``modal`` at each speed, computed independently. Tolerances: 1e-10 relative with
the same (dense) solver on both sides (round-off of the same factorisation path), 1e-8 for
the sparse Campbell against dense modal (the module doc of tests/test_linear.py).
"""
from __future__ import annotations

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.linear import campbell, modal
from rotor_yaml import disc_rotor_yaml

ROTOR = disc_rotor_yaml("gyroscopic_overhung", 1.0, 20, 40,
                        discs=[(9, 15.0, 0.9, 0.45), (21, 10.0, 0.6, 0.3)],
                        bearings=[(1, 5.0e6), (15, 5.0e6)])
SPEEDS = np.linspace(0.0, 1500.0, 16)


@pytest.fixture(scope="module")
def rotor():
    return wf.assemble(wf.load_model("gyroscopic_overhung.yaml", text=ROTOR))


@pytest.mark.parametrize("n_modes, sparse, rtol", [(4, False, 1e-10), (6, False, 1e-10),
                                                  (4, True, 1e-8)],
                         ids=["4-dense", "6-dense", "4-sparse"])
def test_every_row_holds_the_n_lowest_modes(rotor, n_modes, sparse, rtol):
    c = campbell(rotor, SPEEDS, n_modes=n_modes, sparse=sparse)
    assert c.eigenvalues.shape[1] > n_modes  # modes entered (and others left)
    for i, w in enumerate(SPEEDS):
        present = np.isfinite(c.eigenvalues[i])
        assert present.sum() == n_modes, w
        ref = modal(rotor, w, n_modes, sparse=False)
        by_f = lambda lam: lam[np.argsort(lam.imag, kind="stable")]
        np.testing.assert_allclose(by_f(c.eigenvalues[i, present]), by_f(ref.eigenvalues),
                                   rtol=rtol, err_msg=str(w))
        # whirl of each listed mode is the independent solve's
        got = dict(zip(np.round(c.frequencies[i, present], 6), c.whirl[i, present]))
        want = dict(zip(np.round(ref.frequency_hz, 6), ref.whirl))
        assert got == want, w
        assert np.all(c.whirl[i, ~present] == "none") and np.all(np.isnan(c.mac[i, ~present]))


def test_tracks_are_contiguous_and_follow_one_mode(rotor):
    """A column is present over one run of speeds (it enters once, leaves once); along the
    run consecutive shapes are the same mode (MAC ≥ 0.5: the 100 rad/s grid crosses the
    veering of the second pair's forward mode with the third pair near 63 Hz at 600 – 800
    rad/s, measured MAC 0.60 – 0.80 there, ≥ 0.995 elsewhere; a swapped mode has MAC ~0)
    and the whirl does not change."""
    c = campbell(rotor, SPEEDS, n_modes=4)
    for k in range(c.eigenvalues.shape[1]):
        idx = np.flatnonzero(np.isfinite(c.eigenvalues[:, k]))
        assert idx.size and np.all(np.diff(idx) == 1), k
        assert c.mac[idx[0], k] == 1.0
        assert np.all(c.mac[idx[1:], k] >= 0.5), (k, c.mac[idx, k])
        assert len(set(c.whirl[idx, k])) == 1, (k, c.whirl[idx, k])
    # the backward mode of the third pair enters, the forward of the second leaves
    entered = [k for k in range(c.eigenvalues.shape[1]) if np.isnan(c.eigenvalues[0, k])]
    left = [k for k in range(c.eigenvalues.shape[1]) if np.isnan(c.eigenvalues[-1, k])]
    assert entered and left
    assert all(c.whirl[np.isfinite(c.eigenvalues[:, k]), k][0] == "backward" for k in entered)


def test_critical_speeds_of_entering_modes(rotor):
    """Critical speeds are looked for on every track, entering ones included: each one sits
    on the 1× line of a mode of modal at that speed (1e-6, the acceptance criterion)."""
    c = campbell(rotor, SPEEDS, n_modes=6)
    assert c.critical_speeds
    for x in c.critical_speeds:
        m = modal(rotor, x["speed_rad_s"], 8)
        f_line = x["speed_rad_s"] / (2 * np.pi)
        assert np.min(np.abs(m.frequency_hz - f_line)) <= 1e-6 * f_line, x


def test_campbell_json_is_strict_when_modes_enter_and_leave(rotor, tmp_path, capsys):
    """`windmill campbell --json` on this rotor: columns of modes absent at a speed are NaN in
    the result; the JSON must carry them as null (strict JSON: Python's json writes NaN
    tokens, which other parsers reject), and the present entries are the result's numbers."""
    import json
    from windmill_fe.cli.main import main
    path = tmp_path / "gyroscopic_overhung.yaml"
    path.write_text(ROTOR)
    rc = main(["campbell", str(path), "--speeds", "0:1500:16", "--modes", "4", "--json",
               "--quiet"])
    assert rc in (None, 0)
    out = capsys.readouterr().out

    def refuse(token):
        raise AssertionError(f"non-strict JSON token {token}")
    doc = json.loads(out, parse_constant=refuse)
    c = campbell(rotor, SPEEDS, n_modes=4)
    got = np.array([[np.nan if m["frequency_hz"] is None else m["frequency_hz"] for m in row]
                    for row in doc["modes"]], float)
    assert got.shape == c.frequencies.shape and np.isnan(got).any()
    np.testing.assert_allclose(got, c.frequencies, rtol=1e-12)  # same numbers, NaN where absent
