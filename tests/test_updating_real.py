"""Real data: the LADISK free-free bar hammer test (shared/data/ladisk-beam-impact). Five
bending frequencies below 10 kHz are extracted from acceleration.lvm; a free-free rectangular
Timoshenko bar (models/impact_bar.yaml: assumed length, width, density, accelerometer mass and
position; unknown thickness and E) is updated to match all five within 1 %, and an
Euler–Bernoulli fit (the beam's shear_deformation and rotary_inertia off) does measurably
worse on the frequency ratios."""

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.updating.parameters import parameter
from windmill_fe.updating.update import as_modal_data, update
from shared_data import shared_data

#: the shipped LADISK hammer test, beside the repository (a missing file fails the tests)
LVM = shared_data("ladisk-beam-impact", "acceleration.lvm")
EB_RATIOS = np.array([1.0, 2.757, 5.404, 8.933, 13.344])  # free-free Euler–Bernoulli (README)


@pytest.fixture(scope="module")
def measured():
    from windmill_fe.updating.extraction import modes_from_impact_lvm
    est = modes_from_impact_lvm(LVM, fmin=300.0, fmax=10000.0, n_modes=5)
    return as_modal_data(est)


def test_five_bending_modes_below_10kHz(measured):
    f = measured.frequency_hz
    assert f.size == 5
    # the README's rough values 0.7, 1.9, 3.7, 6.0, 8.7 kHz (quoted to 2 digits: 5 %)
    np.testing.assert_allclose(f, [700, 1900, 3700, 6000, 8700], rtol=0.05)
    # ratios fall increasingly below Euler–Bernoulli (shear, rotary inertia)
    d = f / f[0] / EB_RATIOS - 1
    assert np.all(np.diff(d) < 0) and d[-1] < -0.05


@pytest.fixture(scope="module")
def fits(measured):
    tim = update(wf.load_model("impact_bar"), measured, [
        parameter("h", "section", {"group": "bar"}, "height", bounds=(2e-3, 40e-3)),
        parameter("E", "E", {"material": "steel"}, bounds=(50e9, 400e9))],
        dofs=("uz", "ry"), pairing="order")  # the x-z bending modes, from the first up
    # Euler–Bernoulli: frequencies ∝ h √E, so h and E are not separately identifiable; E
    # alone (h at its start) spans the same family of frequency sets
    eb_model = wf.load_model("impact_bar", overrides=["elements[0].shear_deformation=false",
                                                      "elements[0].rotary_inertia=false"])
    eb = update(eb_model, measured, [parameter("E", "E", {"material": "steel"},
                                               bounds=(1e9, 4000e9))],
                dofs=("uz", "ry"), pairing="order")
    return tim, eb


def test_timoshenko_bar_matches_all_five_within_1_percent(fits):
    tim, _ = fits
    assert tim.success
    assert np.max(np.abs(tim.error_after)) < 0.01   # acceptance; measured ~0.07 %
    h, E = tim.values
    # identified thickness and modulus of a steel bar (the assumed length 300 mm scales h)
    assert 8e-3 < h < 16e-3 and 150e9 < E < 260e9, (h, E)


def test_euler_bernoulli_does_measurably_worse(fits, measured):
    tim, eb = fits
    f = measured.frequency_hz
    worst_tim = np.max(np.abs(tim.error_after))
    worst_eb = np.max(np.abs(eb.error_after))
    assert worst_eb > 0.02 and worst_eb > 10 * worst_tim, (worst_eb, worst_tim)
    # the frequency ratios f_n / f_1: Timoshenko within 0.3 %, EB off by > 4 % at mode 5
    r_meas = f / f[0]
    r_tim = tim.f_after / tim.f_after[0]
    r_eb = eb.f_after / eb.f_after[0]
    assert np.max(np.abs(r_tim / r_meas - 1)) < 3e-3
    assert r_eb[-1] / r_meas[-1] - 1 > 0.04


def test_weak_pole_is_left_out_and_a_wrong_pairing_is_refused(fits):
    """14.9: the six strongest stable poles include the weak one at 2777 Hz (strength 0.003;
    the bending modes ≥ 0.049). By default it is left unpaired and the update is the
    five-mode one (same five poles: 1e-6). Forced in (min_strength=0) and paired by order it
    used to "converge" with h far off: now the final pairing is refused (confidence < 0.5),
    success False."""
    from windmill_fe.updating.extraction import modes_from_impact_lvm
    tim, _ = fits
    six = as_modal_data(modes_from_impact_lvm(LVM, fmin=300.0, fmax=10000.0, n_modes=6))
    assert six.frequency_hz.size == 6 and np.sum(six.strength < 0.01) == 1

    def params():
        return [parameter("h", "section", {"group": "bar"}, "height", bounds=(2e-3, 40e-3)),
                parameter("E", "E", {"material": "steel"}, bounds=(50e9, 400e9))]

    ok = update(wf.load_model("impact_bar"), six, params(), dofs=("uz", "ry"),
                pairing="order")
    assert ok.success and ok.pairing_ok and len(ok.excluded) == 1
    np.testing.assert_allclose(ok.values, tim.values, rtol=1e-6)
    assert np.all(ok.confidence > 0.99)
    bad = update(wf.load_model("impact_bar"), six, params(), dofs=("uz", "ry"),
                 pairing="order", min_strength=0.0)
    assert not bad.success and not bad.pairing_ok
    assert "pairing refused" in bad.message and np.min(bad.confidence) < 0.5
    assert abs(bad.values[0] / tim.values[0] - 1) > 0.05  # what it would have returned
