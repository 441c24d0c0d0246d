"""Engineering plots (windmill_fe.viz.plots), force phasors (windmill_fe.post.force_balance) and the
``windmill plot`` command.

* Force phasors of the 4-DOF full annular rub (seed Figs 4.11–4.16) against the algebraic
  forward-whirl equilibrium (seed 2.21–2.24, solvers/equilibria.py), their sum against the HBM
  residual at a state that is not a solution, and the sampled-period route against the
  harmonic one.
* Every plot type renders headless to PNG with labelled axes and visible data (the data
  artists change the image; the PNG is far from blank), and plotted data are checked against
  the numbers they show (stability markers, folds, gap, strobe dots, spectral lines in dB,
  penetration depth, arrow lengths, FRF curves).
* Two key plots (envelope with stability markers, full spectrum) are compared with committed
  baseline PNGs: regenerate with ``WINDMILL_UPDATE_BASELINES=1 pytest tests/test_plots.py``.
"""
from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import windmill_fe as wf
from windmill_fe.post.force_balance import force_balance
from windmill_fe.linear import campbell, frf, modal, unbalance_response
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.results import FRF, load_result
from windmill_fe.solvers.base import PeriodicSolution
from windmill_fe.solvers.continuation import Branch, continue_branch
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.search import Solutions
from windmill_fe.solvers.time import integrate, sweep
from windmill_fe.viz import plots

BASELINES = Path(__file__).parent / "data" / "plots_baseline"

# models/jeffcott_4dof.yaml: elements[2] is the stator suspension, elements[3] the contact `rub`
FIG_4_41 = ["elements[2].mass=0.1", "elements[3].clearance=3", "elements[3].law=smooth_linear"]


# ============================================================================ fixtures

def jeffcott(overrides=()):
    return NonlinearProblem(wf.assemble(wf.load_model("jeffcott_4dof",
                                                      overrides=list(overrides) or None)))


@pytest.fixture(scope="module")
def table41():
    """Table 4.1 Jeffcott rotor/stator with its rub (the shipped model)."""
    return jeffcott()


@pytest.fixture(scope="module")
def rub_solutions(table41):
    """HBM (H = 5, full DOFs) full-annular-rub solutions at Ω = 0.85 … 1.40 (natural
    continuation from the linear response, as tests/test_hbm.py)."""
    hb = HarmonicBalance(table41, 5, condensed=False)
    y, out = None, []
    for W in np.linspace(0.85, 1.40, 12):
        s = hb.solve(W, y, stability=False, tol=1e-12)
        y = hb.pack(s.harmonics)
        out.append(s)
    return hb, out


@pytest.fixture(scope="module")
def branch441():
    """Seed Fig. 4.41 case (h = 3, γ_m = 0.1): two folds, the overhang unstable (Hill)."""
    hb = HarmonicBalance(jeffcott(FIG_4_41), 3)
    return continue_branch(hb, 0.5, 3.0, progress=False, stability=True)


@pytest.fixture(scope="module")
def run_up(table41):
    """A fast run-up 0.5 → 2.0 rad/s at Ω̇ = 0.01 rad/s² (per-revolution envelopes)."""
    return sweep(table41, 0.5, 2.0, 0.01)


@pytest.fixture(scope="module")
def steady(table41):
    """30 revolutions at Ω = 1.2 from the linear steady state (full rub builds up)."""
    p = NonlinearProblem(table41.system, speed=1.2)
    return integrate(p, n_revolutions=30, x0="linear", method="LSODA")


@pytest.fixture(scope="module")
def linear_results():
    sysm = wf.assemble(wf.load_model("rig_setup_A"))
    speeds = np.linspace(0.0, 2 * np.pi * 30, 16)
    out = {"Modes": modal(sysm, speed=100.0, n_modes=4),
           "Campbell": campbell(sysm, speeds, n_modes=4, engine_orders=(1.0, 0.5)),
           "UnbalanceResponse": unbalance_response(sysm, speeds[1:])}
    f = np.linspace(1.0, 60.0, 120)
    out["FRF"] = frf(sysm, [(19, "uy")], [(19, "uy"), (10, "uy")], f)
    return out


# ============================================================================ render checks

def _png(fig, dpi=60):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    import matplotlib.image as mpimg
    return mpimg.imread(buf)[..., :3].mean(axis=2)


def _data_artists(fig):
    arts = []
    for ax in fig.axes:
        arts += list(ax.lines) + list(ax.collections) + list(ax.images)
        arts += [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
    return arts


def assert_rendered(fig, min_changed=0.002):
    """A headless Figure with labelled axes whose data artists draw something: the PNG is not
    blank (pixel std well above that of an empty figure, which is 0) and hiding the data
    artists changes at least ``min_changed`` of the pixels (0.2 %: a few hundred pixels of a
    ~420×270 image — one thin line across an axes changes more)."""
    assert isinstance(fig, Figure)
    assert fig.axes
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        assert ax.get_xlabel() or ax.get_ylabel(), f"unlabelled axes {ax.get_title()!r}"
    arts = _data_artists(fig)
    assert arts, "no data artists"
    full = _png(fig)
    empty = Figure(figsize=fig.get_size_inches())
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    FigureCanvasAgg(empty)
    assert _png(empty).std() == 0.0
    assert full.std() > 0.05
    vis = [a.get_visible() for a in arts]
    for a in arts:
        a.set_visible(False)
    bare = _png(fig)
    for a, v in zip(arts, vis):
        a.set_visible(v)
    assert np.mean(np.abs(full - bare) > 0.02) > min_changed


def _lines_labelled(ax, label):
    return [ln for ln in ax.lines if ln.get_label() == label]


# ============================================================================ force phasors

@pytest.mark.parametrize("H", [1, 5])
def test_force_phasors_equal_the_forward_whirl_equilibrium(table41, H):
    """Full annular rub (Table 4.1) at Ω = 0.9, 1.15, 1.4: every phasor of seed Figs 4.11–4.16
    from the HBM solution equals its closed form from the algebraic equilibrium (2.21–2.24):
    rotor inertia Ω² m_r r̂_r, stiffness −k_r r̂_r, damping −iΩ c_r r̂_r, contact on the stator
    f̂_s and on the rotor −(1 + iμ) f_n e^{iψ}, unbalance Ω² m e — all turned so that the
    unbalance lies at 0°. The forces on each body sum to zero and the stator's inertia +
    stiffness + damping equal minus the contact force on it (seed 4.3.2). Tolerance 1e-9
    relative: both are exact solutions of the same equations (Newton to ‖R‖∞ ≤ 1e-12, a
    circular orbit whose contact force has exactly one harmonic)."""
    p = JeffcottParameters.from_problem(table41)
    hb = HarmonicBalance(table41, H)
    y = None
    for W in np.linspace(0.85, 1.40, 12):
        sol = hb.solve(W, y, stability=False, tol=1e-12)
        y = hb.pack(sol.harmonics)
        if not np.any(np.isclose(W, [0.9, 1.15, 1.4])):
            continue
        (s,) = [s for s in forward_whirl(p, W) if s.in_contact]
        fb = force_balance(sol, table41)
        rot = np.exp(-1j * np.angle(p.eps_m))        # unbalance phase taken out
        mr, kr, cr = 1.0, 1.0, 0.1                   # models/jeffcott_4dof.yaml
        want_r = {"inertia": W ** 2 * mr * s.rotor, "stiffness": -kr * s.rotor,
                  "damping": -1j * W * cr * s.rotor, "gyroscopic": 0.0,
                  "contact": -(1 + 1j * p.mu) * s.f_n * np.exp(1j * s.psi),
                  "unbalance": W ** 2 * p.eps_m * mr}
        scale = abs(want_r["inertia"])
        for term, z in want_r.items():
            assert abs(fb.forward["rotor"][term] - z * rot) < 1e-9 * scale, term
        assert abs(fb.forward["stator"]["contact"] - s.force * rot) < 1e-9 * scale
        assert fb.forward["rotor"]["unbalance"].imag == pytest.approx(0.0, abs=1e-12 * scale)
        assert fb.forward["rotor"]["unbalance"].real > 0
        for body in ("rotor", "stator"):
            assert abs(fb.total(body)) < 1e-9 * scale
            assert max(abs(v) for v in fb.backward[body].values()) < 1e-9 * scale
        assert abs(fb.structural("stator") + fb.forward["stator"]["contact"]) < 1e-9 * scale
        assert fb.relative_residual() < 1e-10


def test_force_balance_sum_is_minus_the_hbm_residual_off_solution(table41):
    """At a state that is NOT a solution (random harmonics, intermittent contact) the summed
    force vector at 1 EO equals minus the physical HBM residual of that harmonic on every DOF
    (the balance is the residual 3.11 read as forces; same AFT grid, so to round-off:
    1e-10 relative to the largest force)."""
    hb = HarmonicBalance(table41, 3, condensed=False)
    rng = np.random.default_rng(7)
    y = hb.initial_guess(1.1) + 0.4 * rng.normal(size=hb.n_unknowns)
    sol = hb.solution(y, 1.1, stability=False)
    fb = force_balance(sol, table41)
    R = hb.residual(y, 1.1).reshape(-1, hb.n) * hb.force_scale   # blocks (a0, a1, b1, ...)
    k1 = list(hb._bk).index(1)                                     # cos block of k = 1
    R1 = R[k1] - 1j * R[k1 + 1]                                    # complex: a − i b
    scale = max(np.abs(v).max() for v in fb.vectors.values())
    assert np.abs(fb.residual() + R1).max() < 1e-10 * scale
    assert np.abs(fb.vectors["contact"]).max() > 1e-3 * scale     # contact really acts


def test_force_balance_from_samples_equals_the_harmonic_route(table41, rub_solutions):
    """A PeriodicSolution without harmonic coefficients (shooting-like: q sampled over one
    period) gives the same phasors through the DFT of its samples (exact for a trigonometric
    polynomial sampled at N > 2 k_max points: 1e-12 relative)."""
    _, sols = rub_solutions
    s = sols[5]
    bare = PeriodicSolution(parameter=s.parameter, speed=s.speed, nu=1, method="shooting",
                            t=s.t, q=s.q, outputs=s.outputs)
    a, b = force_balance(s, table41), force_balance(bare, table41)
    scale = abs(a.forward["rotor"]["inertia"])
    for body in a.forward:
        for term in a.forward[body]:
            assert abs(a.forward[body][term] - b.forward[body][term]) < 1e-12 * scale


def test_force_balance_errors(table41, rub_solutions):
    _, sols = rub_solutions
    with pytest.raises(ValueError, match="engine order 0.5"):
        force_balance(sols[0], table41, order=0.5)
    with pytest.raises(ValueError, match="no output 'casing'"):
        force_balance(sols[0], table41, bodies={"casing": "casing"})
    with pytest.raises(ValueError, match="node"):
        force_balance(sols[0], table41, bodies={"x": [99]})
    other = NonlinearProblem(wf.assemble(wf.load_model("rig_setup_A")))
    with pytest.raises(ValueError, match="DOF rows"):
        force_balance(sols[0], other)
    with pytest.raises(ValueError, match="aliased|alias"):
        force_balance(sols[0], table41, n_time=4)


# ============================================================================ every plot renders

def _cases():
    return ["envelope_branch", "envelope_sweep", "envelope_overlay", "campbell",
            "orbits_history", "orbits_periodic", "spectrum_history", "spectrum_periodic",
            "waterfall", "compass_rotor", "compass_sums", "depth_sweep", "depth_periodic",
            "frf_overlay", "mode_shapes", "multipliers", "time_series"]


@pytest.fixture(scope="module")
def all_inputs(table41, rub_solutions, branch441, run_up, steady, linear_results):
    return dict(problem=table41, sols=rub_solutions[1], branch=branch441, run_up=run_up,
                steady=steady, lin=linear_results)


def _draw(case, d):
    p, sols = d["problem"], d["sols"]
    if case == "envelope_branch":
        return plots.envelope(d["branch"])
    if case == "envelope_sweep":
        return plots.envelope(d["run_up"], problem=p)
    if case == "envelope_overlay":
        return plots.envelope([d["run_up"], d["lin"]["UnbalanceResponse"]],
                              labels=["run-up", "linear"], outputs=None)
    if case == "campbell":
        return plots.campbell(d["lin"]["Campbell"])
    if case == "orbits_history":
        return plots.orbits(d["steady"], revolutions=5, gap=2.0)
    if case == "orbits_periodic":
        return plots.orbits(sols[::4])
    if case == "spectrum_history":
        return plots.spectrum(d["steady"], revolutions=16, grid=0.5)
    if case == "spectrum_periodic":
        return plots.spectrum(sols[3])
    if case == "waterfall":
        return plots.waterfall(d["run_up"], window_rev=4, fmax=1.0)
    if case == "compass_rotor":
        return plots.compass([force_balance(s, p) for s in sols[::4]], body="rotor")
    if case == "compass_sums":
        return plots.compass(force_balance(sols[3], p))
    if case == "depth_sweep":
        return plots.contact_depth(d["run_up"], p)
    if case == "depth_periodic":
        return plots.contact_depth(sols[3], p)
    if case == "frf_overlay":
        model = d["lin"]["FRF"]
        meas = FRF(model.frequencies, model.H * 1.1, model.kind, model.inputs, model.outputs)
        return plots.frf_overlay(meas, model)
    if case == "mode_shapes":
        return plots.mode_shapes(d["lin"]["Modes"])
    if case == "multipliers":
        return plots.multipliers(d["branch_sol"])
    if case == "time_series":
        return plots.time_series(d["steady"])
    raise AssertionError(case)


@pytest.mark.parametrize("case", _cases())
def test_every_plot_renders_headless_with_content(all_inputs, case):
    if case == "multipliers":
        hb = HarmonicBalance(jeffcott(FIG_4_41), 3)
        br = all_inputs["branch"]
        i = int(np.flatnonzero(~br.stable)[0])
        all_inputs["branch_sol"] = hb.solution(br.states[i], br.parameters[i])
    fig = _draw(case, all_inputs)
    assert_rendered(fig)


def test_plot_module_stays_off_pyplot():
    """Headless: drawing and saving never imports pyplot (no GUI backend, no global figure
    state), in a fresh interpreter."""
    code = ("import sys, numpy as np\n"
            "from windmill_fe.viz import plots\n"
            "from windmill_fe.results import FRF\n"
            "f = np.linspace(1, 10, 20)\n"
            "m = FRF(f, (1 / (1 - (f / 5) ** 2 + 0.1j))[:, None, None], 'receptance', "
            "[(1, 'uy')], [(1, 'uy')])\n"
            "plots.frf_overlay(m, m).savefig(sys.argv[1])\n"
            "assert 'matplotlib.pyplot' not in sys.modules\n")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-c", code, str(Path(tmp) / "x.png")], env=env,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert (Path(tmp) / "x.png").stat().st_size > 1000


# ============================================================================ plotted numbers

def test_envelope_shows_stability_folds_and_gap(branch441):
    """Stable points as '+', unstable as hollow 'o' (exactly the branch's flags), the two folds
    as diamonds at their parameters, the gap line at h = 3."""
    br = branch441
    fig = plots.envelope(br, "rotor")
    ax = fig.axes[0]
    (st,) = _lines_labelled(ax, "rotor stable")
    (un,) = _lines_labelled(ax, "rotor unstable")
    assert st.get_marker() == "+" and un.get_marker() == "o" and un.get_markerfacecolor() == "none"
    stable = br.stable.astype(bool)
    np.testing.assert_array_equal(st.get_xdata(), br.speeds[stable])
    np.testing.assert_array_equal(st.get_ydata(), br.amplitude("rotor")[stable])
    assert len(un.get_xdata()) == int((~stable).sum()) > 0
    (fold,) = _lines_labelled(ax, "fold")
    np.testing.assert_allclose(fold.get_xdata(), [e["parameter"] for e in br.folds], rtol=0)
    assert len(br.folds) == 2
    (gap,) = [ln for ln in ax.lines if ln.get_label().startswith("gap")]
    assert np.all(np.asarray(gap.get_ydata()) == 3.0)
    # units: rpm and mm scale the axes
    ax2 = plots.envelope(br, "rotor", speed_unit="rpm", length_unit="mm").axes[0]
    (st2,) = _lines_labelled(ax2, "rotor stable")
    np.testing.assert_allclose(st2.get_xdata(), br.speeds[stable] * 30 / np.pi, rtol=1e-15)
    np.testing.assert_allclose(st2.get_ydata(), br.amplitude("rotor")[stable] * 1e3, rtol=1e-15)
    assert ax2.get_xlabel() == "speed [rpm]" and "[mm]" in ax2.get_ylabel()


def test_sweep_envelope_and_penetration_per_revolution(run_up, table41):
    """The run-up envelope lines are the TimeHistory's per-revolution envelopes; the contact
    penetration per revolution is the maximum of δ = |r_r − r_s| − h over the revolution's
    samples (computed here from the stored q: 1e-12)."""
    ax = plots.envelope(run_up, problem=table41).axes[0]
    s, a = run_up.envelope("rotor")
    (rl,) = _lines_labelled(ax, "rotor")
    np.testing.assert_array_equal(rl.get_xdata(), s)
    np.testing.assert_array_equal(rl.get_ydata(), a)
    (pl,) = _lines_labelled(ax, "contact penetration")
    rr = run_up.complex("rotor") - run_up.complex("stator")
    delta = np.abs(rr) - 2.0
    rev = np.floor((run_up.phi - run_up.phi[0]) / (2 * np.pi) + 1e-9).astype(int)
    want = np.array([delta[rev == j].max() for j in range(len(s))])
    np.testing.assert_allclose(pl.get_ydata(), np.maximum(want, 0), rtol=0, atol=1e-12)
    assert np.max(want) > 0   # the run-up rubs


def test_orbit_strobe_dots_count_the_subharmonic_index(rub_solutions, steady):
    """One strobe dot per revolution of a TimeHistory (at φ ≡ 0); ν dots for a ν-periodic
    PeriodicSolution (ν = 1 from HBM; ν = 2 synthetic), at the orbit's positions there."""
    _, sols = rub_solutions
    s = sols[3]
    ax = plots.orbits(s).axes[0]
    (dots,) = _lines_labelled(ax, "rotor 1/rev")
    iy, iz = s.outputs["rotor"]
    assert len(dots.get_xdata()) == 1
    assert dots.get_xdata()[0] == pytest.approx(s.q[iy, 0], abs=1e-12)
    assert dots.get_ydata()[0] == pytest.approx(s.q[iz, 0], abs=1e-12)
    # ν = 2: r = e^{iΩt/2} + 0.3 e^{iΩt}, strobe at t = 0, 2π/Ω -> r = 1.3 and -1 + 0.3 = -0.7
    W = 2.0
    t = np.arange(64) * (2 * np.pi * 2 / W / 64)
    X = np.zeros((2, 3), complex)
    X[0, 1], X[1, 1] = 1.0, -1j
    X[0, 2], X[1, 2] = 0.3, -0.3j
    freqs = np.array([0.0, W / 2, W])
    q = (X @ np.exp(1j * np.outer(freqs, t))).real
    sub = PeriodicSolution(parameter=W, speed=W, nu=2, method="hbm", t=t, q=q, harmonics=X,
                           frequencies=freqs, outputs={"rotor": [0, 1]})
    (d2,) = _lines_labelled(plots.orbits(sub).axes[0], "rotor 1/rev")
    np.testing.assert_allclose(sorted(d2.get_xdata()), [-0.7, 1.3], atol=1e-12)
    np.testing.assert_allclose(d2.get_ydata(), [0.0, 0.0], atol=1e-12)
    (d3,) = _lines_labelled(plots.orbits(steady, revolutions=5).axes[0], "rotor 1/rev")
    assert len(d3.get_xdata()) in (5, 6)   # 5 revolutions: both ends may be crossings


def test_spectrum_line_of_the_full_rub_is_the_equilibrium_amplitude(table41, rub_solutions):
    """The full spectrum of a full-rub HBM solution has one line within the dynamic range, at
    +Ω/2π (forward whirl), of 20 log10 |r̂_r| dB re 1 — r̂_r from the algebraic equilibrium
    (2.21–2.24); 1e-8 dB: both exact solutions."""
    _, sols = rub_solutions
    s = sols[6]
    (eq,) = [e for e in forward_whirl(JeffcottParameters.from_problem(table41), s.speed)
             if e.in_contact]
    fig = plots.spectrum(s, "rotor", dynamic_range=100)
    ax = fig.axes[0]
    (pk,) = _lines_labelled(ax, "rotor")
    f, db = np.asarray(pk.get_xdata()), np.asarray(pk.get_ydata())
    assert f.size == 1
    assert f[0] == pytest.approx(s.speed / (2 * np.pi), rel=1e-12)
    assert db[0] == pytest.approx(20 * np.log10(abs(eq.rotor)), abs=1e-8)
    assert "dB" in ax.get_ylabel() and "Hz" in fig.axes[-1].get_xlabel()
    # EO grid: dotted lines at multiples of Ω/2π inside the shown band (±1.5 EO here)
    grid = sorted(ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == ":")
    np.testing.assert_allclose(grid, np.array([-1, 0, 1]) * s.speed / (2 * np.pi), atol=1e-12)


def test_zmod_colours_are_the_windowed_full_spectra_in_db(run_up):
    """Z-mod of the Table 4.1 run-up on the order axis: the colour array is 20 log10 |R| of
    windmill_fe.post.signals's windowed full spectra (clipped to the dynamic range), and every
    window's strongest line is +1 EO — the unbalance response is synchronous and forward."""
    from windmill_fe.post import signals as signal
    fig = plots.waterfall(run_up, "rotor", window_rev=4, x="order", dynamic_range=80)
    mesh = fig.axes[0].collections[0]
    C = np.asarray(mesh.get_array())
    wf = signal.waterfall_from_sweep(run_up, "rotor", window_rev=4, axis="order", max_order=4.0)
    db = 20 * np.log10(wf.amplitude)
    want = np.clip(db, db.max() - 80, db.max())
    np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(want.shape), want,
                               rtol=0, atol=1e-9)
    assert C.size == want.size
    best = wf.axis[np.argmax(wf.amplitude, axis=1)]
    np.testing.assert_allclose(best, 1.0, atol=1e-9)
    assert fig.axes[0].get_xlabel().startswith("engine order")


def test_contact_depth_of_the_full_rub_is_the_equilibrium_penetration(table41, rub_solutions):
    """Full annular rub: δ(φ) is constant and equals the equilibrium's f_n/k_c (1e-9)."""
    _, sols = rub_solutions
    s = sols[4]
    (eq,) = [e for e in forward_whirl(JeffcottParameters.from_problem(table41), s.speed)
             if e.in_contact]
    ax = plots.contact_depth(s, table41).axes[0]
    (ln,) = _lines_labelled(ax, "rub")
    np.testing.assert_allclose(ln.get_ydata(), eq.delta, rtol=1e-9)
    assert ax.get_xlabel() == "spool angle φ [deg]"
    with pytest.raises(ValueError, match="no contact element"):
        plots.contact_depth(s, table41, elements="nope")


def test_compass_arrows_have_the_phasor_lengths(table41, rub_solutions):
    _, sols = rub_solutions
    fb = force_balance(sols[5], table41)
    ax = plots.compass(fb, body="rotor").axes[0]
    for term in ("inertia", "stiffness", "damping"):
        (ln,) = _lines_labelled(ax, f"rotor {term}")
        th, r = ln.get_xdata(), ln.get_ydata()
        assert r[1] == pytest.approx(abs(fb.forward["rotor"][term]), rel=1e-14)
        assert th[1] == pytest.approx(np.angle(fb.forward["rotor"][term]), abs=1e-14)
    (u,) = _lines_labelled(ax, "unbalance")
    assert u.get_xdata()[1] == pytest.approx(0.0, abs=1e-12)   # reference phase
    ax = plots.compass(fb).axes[0]
    (c,) = _lines_labelled(ax, "contact on stator")
    assert c.get_ydata()[1] == pytest.approx(abs(fb.forward["stator"]["contact"]), rel=1e-14)
    assert not _lines_labelled(ax, "contact on rotor")   # the seed shows the stator's
    # a plain dict of phasors works too
    assert_rendered(plots.compass({"a": 1 + 1j, "contact": -2j, "unbalance": 1.0}))


def test_frf_overlay_matches_pairs_by_label_and_converts_kinds(linear_results):
    """Measured (green) and model (blue, dashed) curves per (output, input) pair; the model's
    pairs are found by (node, DOF) label, a mobility model is converted to receptance."""
    model = linear_results["FRF"]
    swapped = FRF(model.frequencies, model.H[:, ::-1, :], model.kind, model.inputs,
                  model.outputs[::-1])
    meas = FRF(model.frequencies, model.H.copy(), model.kind, model.inputs, model.outputs)
    fig = plots.frf_overlay(meas, {"model": swapped.to("mobility")})
    axs = np.array(fig.axes).reshape(2, 2)
    for c in range(2):
        m_lines = axs[0, c].lines
        assert len(m_lines) == 2
        np.testing.assert_allclose(m_lines[1].get_ydata(), m_lines[0].get_ydata(), rtol=1e-12)
        assert m_lines[0].get_color() == plots.MEASURED_COLOR
        assert m_lines[1].get_color() == plots.MODEL_COLOR
    assert axs[1, 0].get_ylabel() == "phase [deg]" and axs[1, 1].get_xlabel() == "Frequency [Hz]"
    # any object with frequencies [Hz], H[f, out, in] and kind (no labels: pairs by index)
    from types import SimpleNamespace
    duck = SimpleNamespace(frequencies=model.frequencies, H=2 * model.H, kind="receptance")
    ax = plots.frf_overlay(duck, model, pairs=[(0, 0)]).axes[0]
    np.testing.assert_allclose(ax.lines[0].get_ydata(), 2 * np.abs(model.H[:, 0, 0]), rtol=1e-15)
    np.testing.assert_allclose(ax.lines[1].get_ydata(), np.abs(model.H[:, 0, 0]), rtol=1e-15)
    with pytest.raises(TypeError, match="H"):
        plots.frf_overlay(object(), model)
    with pytest.raises(ValueError, match="no pair"):
        plots.frf_overlay(meas, FRF(model.frequencies, model.H[:, :1], model.kind, model.inputs,
                                    model.outputs[:1]))


# ============================================================================ result.plot()

def test_every_result_type_plots_in_one_call(tmp_path, linear_results, run_up, steady,
                                             branch441, rub_solutions, table41):
    _, sols = rub_solutions
    figs = {name: r.plot() for name, r in linear_results.items()}
    figs["TimeHistory sweep"] = run_up.plot()
    figs["TimeHistory steady"] = steady.plot()
    figs["TimeHistory spectrum"] = steady.plot(kind="spectrum")
    figs["TimeHistory waterfall"] = run_up.plot(kind="waterfall", window_rev=4)
    figs["TimeHistory depth"] = run_up.plot(kind="depth", problem=table41)
    figs["PeriodicSolution"] = sols[2].plot()
    figs["PeriodicSolution compass"] = sols[2].plot("compass", problem=table41)
    figs["Branch"] = branch441.plot()
    figs["Solutions"] = Solutions(sols[:2], parameter=1.0).plot()
    figs["ForceBalance"] = force_balance(sols[2], table41).plot()
    for name, fig in figs.items():
        assert_rendered(fig)
        fig.savefig(tmp_path / f"{name}.png")
    assert "Speed [rpm]" == figs["Campbell"].axes[0].get_xlabel()
    assert figs["TimeHistory sweep"].axes[0].get_xlabel() == "speed [rad/s]"
    assert figs["TimeHistory steady"].axes[0].get_xlabel() == "uy [m]"


def test_multipliers_plot_shows_the_hill_multipliers(rub_solutions):
    """HillResult.plot(): the plotted points are the Floquet multipliers e^{λT} of the selected
    Hill exponents, inside the unit circle for the stable full rub ('+'), none outside."""
    from windmill_fe.solvers.stability import hill_stability
    hb, sols = rub_solutions
    s = sols[4]
    hr = hill_stability(hb, hb.pack(s.harmonics), s.parameter)
    ax = hr.plot().axes[0]
    (inside,) = _lines_labelled(ax, "inside")
    (outside,) = _lines_labelled(ax, "outside")
    mu = hr.multipliers
    assert hr.stable and len(outside.get_xdata()) == 0
    np.testing.assert_array_equal(inside.get_xdata(), mu.real)
    np.testing.assert_array_equal(inside.get_ydata(), mu.imag)
    assert_rendered(ax.figure)


def test_plot_kind_that_does_not_fit_is_a_clear_error(branch441, rub_solutions):
    with pytest.raises(ValueError, match=r"'campbell' does not fit a Branch result "
                                         r"\(fits: envelope\)"):
        plots.plot(branch441, "campbell")
    with pytest.raises(ValueError, match="needs the model"):
        plots.plot(rub_solutions[1][0], "compass")
    with pytest.raises(ValueError, match="speed_unit"):
        plots.envelope(branch441, speed_unit="furlong/s")


def test_spectrum_of_a_sweep_is_refused(run_up):
    with pytest.raises(ValueError, match="speed varies"):
        plots.spectrum(run_up)


# ============================================================================ CLI

def test_cli_plot_kinds_and_errors(tmp_path, capsys, branch441, rub_solutions):
    from windmill_fe.cli.main import main
    bfile = branch441.save(tmp_path / "branch.npz")
    sfile = rub_solutions[1][3].save(tmp_path / "sol.npz")
    assert main(["plot", str(bfile), "-o", str(tmp_path / "a.png")]) == 0
    assert main(["plot", str(bfile), "--kind", "envelope", "--output", "stator", "--speed-unit",
                 "rpm", "-o", str(tmp_path / "b.png")]) == 0
    assert main(["plot", str(sfile), "--kind", "compass", "--model", "jeffcott_4dof",
                 "--body", "rotor", "-o", str(tmp_path / "c.png")]) == 0
    assert main(["plot", str(sfile), "--kind", "spectrum", "--grid", "0.5",
                 "-o", str(tmp_path / "d.png")]) == 0
    for name in "abcd":
        png = tmp_path / f"{name}.png"
        assert png.stat().st_size > 5000
    capsys.readouterr()
    assert main(["plot", str(bfile), "--kind", "campbell", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "'campbell' does not fit a Branch result (fits: envelope)" in err
    assert "invalid model" not in err
    assert main(["plot", str(sfile), "--kind", "compass", "-o", str(tmp_path / "x.png")]) == 2
    assert "--model" in capsys.readouterr().err
    assert main(["plot", str(sfile), "--kind", "orbit", "--output", "nope",
                 "-o", str(tmp_path / "x.png")]) == 2
    assert "no output 'nope'" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.npz"), "-o", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists()
    loaded = load_result(bfile)
    assert isinstance(loaded, Branch)


# ============================================================================ image regression

def _synthetic_branch():
    """A resonance-like branch with two folds, parameterized by s ∈ [0, 1]: λ(s) rising with
    a sine-shaped overhang on s ∈ (0.35, 0.65), stable where dλ/ds > 0 (deterministic)."""
    s = np.linspace(0.0, 1.0, 61)
    lam = 0.6 + 1.8 * s - 3.0 * np.maximum(0.0, np.sin(np.pi * (s - 0.35) / 0.3)) * \
        ((s > 0.35) & (s < 0.65)) * 0.12
    amp = 0.4 + 3.0 * np.exp(-((s - 0.5) / 0.16) ** 2)
    dl = np.gradient(lam, s)
    n = s.size
    folds = [int(i) + 1 for i in np.flatnonzero(np.sign(dl[:-1]) != np.sign(dl[1:]))]
    ev = [{"kind": "fold", "parameter": float(lam[i]), "index": i, "arclength": float(s[i]),
           "amplitudes": {"rotor": float(amp[i])}} for i in folds]
    return Branch(parameter_name="speed", parameters=lam, speeds=lam, states=np.zeros((n, 1)),
                  output_names=["rotor", "stator"],
                  amplitudes=np.column_stack([amp, 0.6 * amp]), stable=dl > 0,
                  stability_known=True, spectral_radius=np.ones(n), residual_norms=np.zeros(n),
                  iterations=np.zeros(n, int), arclength=s, dlam_ds=dl, events=ev, gap=2.0)


def _synthetic_spectrum():
    """Whirl over 22 revolutions at 20 Hz: +1 EO (1.0), −1 EO (0.1), +½ EO (0.03), −2 EO
    (0.01) and a DC offset 0.2 — all on DFT lines (22 revolutions hold whole ½ EO periods)."""
    from windmill_fe.post import signals as signal
    fs_hz, n_rev, spr = 20.0, 22, 32
    n = n_rev * spr
    t = np.arange(n) / (fs_hz * spr)
    w = 2 * np.pi * fs_hz
    r = (np.exp(1j * w * t) + 0.1 * np.exp(-1j * w * t + 0.3j) + 0.03 * np.exp(0.5j * w * t)
         + 0.01 * np.exp(-2j * w * t) + 0.2)
    return signal.full_spectrum(r, t[1] - t[0], speed_hz=fs_hz)


@pytest.mark.parametrize("name", ["envelope", "spectrum"])
def test_key_plots_match_their_baseline_images(tmp_path, name):
    """Pixel regression of two key plots from deterministic synthetic data at a fixed size
    (6.4 × 4 in, 80 dpi) in matplotlib's default style. Tolerance RMS 3 (0–255 scale,
    matplotlib.testing.compare): absorbs font hinting/anti-aliasing differences between
    FreeType/matplotlib builds; a moved line, marker or label changes the RMS by ≥ 5.
    Regenerate: WINDMILL_UPDATE_BASELINES=1 pytest tests/test_plots.py -k baseline."""
    from matplotlib import style
    from matplotlib.testing.compare import compare_images
    with style.context("default"):
        if name == "envelope":
            fig = plots.envelope(_synthetic_branch(), title="synthetic branch")
        else:
            fig = plots.spectrum(_synthetic_spectrum(), grid=0.5, dynamic_range=60)
        fig.set_size_inches(6.4, 4.0)
        out = tmp_path / f"{name}.png"
        fig.savefig(out, dpi=80)
    ref = BASELINES / f"{name}.png"
    if os.environ.get("WINDMILL_UPDATE_BASELINES"):
        BASELINES.mkdir(parents=True, exist_ok=True)
        ref.write_bytes(out.read_bytes())
    assert ref.is_file(), f"no baseline {ref}: run with WINDMILL_UPDATE_BASELINES=1"
    diff = compare_images(str(ref), str(out), tol=3.0)
    assert diff is None, diff
