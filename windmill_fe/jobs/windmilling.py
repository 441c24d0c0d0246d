"""The windmilling job of an engine (issue 19, docs/windmilling-job.md): :func:`run_windmilling`.

    from windmill_fe.jobs import run_windmilling
    res = run_windmilling("engine_demo", "out")       # or a Model; out_dir=None: nothing written
    res.branch, res.critical_speeds, res.marching, res.stage_times, res.to_dict()

Stages (each with a progress line and its wall time; ``analysis: skip:`` leaves some out):

1. ``load`` + check (located ModelErrors), ``assemble``;
2. ``modal``: damped modes at standstill and at the windmill speed;
3. ``campbell``: Campbell diagram over ``campbell_speeds`` with the critical speeds of 1 EO
   and ½ EO of every spool (the engine orders ratio_s × {1, ½} of the reference spool);
4. ``unbalance``: the linear unbalance response over the same range;
5. ``reduction``: the exact condensation of the harmonic balance onto the contact DOFs
   (seed 3.14–3.17, windmill_fe.system.condensation through HarmonicBalance) and the first
   point at the low end of ``windmill_speeds``, refined from k = 0, 1 to k = 0..H;
6. ``hbm``: pseudo-arclength continuation over ``windmill_speeds`` (seed 3.18–3.23), the
   stability of every point (Hill on a Craig–Bampton basis, or the reduced monodromy matrix),
   its stability changes named (fold, period doubling → "re-run with subharmonic 2",
   Neimark–Sacker → quasi-periodic), the contact state of every point (max penetration and
   normal force per contact element over the period);
7. ``time_marching``: generalized-α marching of the full model at the speeds of maximum
   response and of every stability change (and ``march_speeds``), started on the HBM orbit:
   orbit, full spectrum (windmill_fe.post.signals), sub-harmonic content in % of 1 EO, and
   the agreement with the HBM orbit at the contact DOFs (reported where the point is stable;
   an unstable orbit departs from it by definition);
8. ``renders``: the lowest mode shapes and one contact animation at the speed of maximum
   contact force (windmill_fe.viz.render).

A solver failure (ConvergenceError, an incomplete branch, a point above tolerance) ends the
computation at its stage: ``failed_stage`` names it, everything finished is kept (and written:
windmill_fe.jobs.report) and ``windmill run`` exits 3. Never is an unconverged point reported:
each branch point's residual is checked against the continuation's tolerance.
"""
from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from windmill_fe.errors import ConvergenceError, ModelError

__all__ = ["run_windmilling", "WindmillingResult", "WindmillingSettings", "is_windmilling_model",
           "spool_engine_orders", "contact_state", "subharmonic_content", "WINDMILLING_STAGES",
           "STABILITY_OPTIONS", "MARCH_STEPS_PER_REV", "march_check", "march_speeds",
           "summary_lines", "march_orbit"]

RPM = 30.0 / np.pi          # rad/s -> rpm
#: every stage of the job, in order (those of ``analysis: skip:`` are optional)
WINDMILLING_STAGES = ("load", "assemble", "modal", "campbell", "unbalance", "reduction", "hbm",
                      "time_marching", "renders", "report")
#: hill_stability options per ``analysis: stability:`` (Hill: H = 2 on 20 fixed-interface
#: modes, 3-5 s a point on engine_demo with the verdict of H = 3 at 800-1000 rpm; reduced
#: monodromy: 10-20 s a point)
STABILITY_OPTIONS = {"hill": {"method": "craig_bampton", "harmonics": 2, "n_modes": 20},
                     "reduced_monodromy": {"method": "reduced_monodromy"}}
#: default generalized-α steps per revolution of the time-marching checks
#: (``analysis.march_steps_per_rev``; phase error ~ (2π/steps)²/12 = 5e-5 per period of 1 EO,
#: k² times that at k EO). Where a contact is closed the orbit's higher harmonics matter: on
#: engine_demo at 150 rpm (contact C loaded) the marched orbit is 1.2e-3 / 3.9e-4 / 1.8e-4 of
#: its amplitude away from a k = 0..21 HBM orbit at 256 / 512 / 1024 steps (docs/windmilling-job.md)
MARCH_STEPS_PER_REV = 256
#: output samples per revolution of the time-marching checks (order spectrum up to ±32 EO)
MARCH_SAMPLES_PER_REV = 64
#: points aimed at on the branch (initial and largest arclength step: span / this)
BRANCH_POINTS_TARGET = 8


def is_windmilling_model(model) -> bool:
    """The job ``windmill run`` gives ``model``: the windmilling job for a model whose
    ``analysis:`` has a windmilling key, or with contact elements and two spools or more (an
    engine); the rig job (windmill_fe.jobs.rig) otherwise."""
    from windmill_fe.element import is_nonlinear
    from windmill_fe.io.analysis import is_windmilling_section
    if is_windmilling_section(model.analysis or {}):
        return True
    return len(model.spools) >= 2 and any(is_nonlinear(e) for e in model.elements)


def spool_engine_orders(model, orders=(1.0, 0.5)) -> dict:
    """{engine order of the reference speed: (spool, order of that spool)} of ``orders`` of
    every spool (the reference spool's 1 EO and ½ EO, the HP spool's at ratio × them)."""
    out = {}
    spools = list(model.spools.values()) or [None]
    for s in spools:
        ratio = 1.0 if s is None else abs(float(s.speed_ratio))
        for o in orders:
            if ratio > 0:
                out.setdefault(round(ratio * o, 12), ("" if s is None else s.name, o))
    return out


@dataclass
class WindmillingSettings:
    """The job's settings from a model's ``analysis:`` (io/analysis.py) and defaults derived
    from the model. Speeds [rad/s]."""

    windmill_speeds: tuple
    campbell_speeds: tuple
    campbell_points: int = 20
    harmonics: int = 3
    subharmonic: int = 1
    march_speeds: tuple = ()
    march_revolutions: int = 12
    march_steps_per_rev: int = MARCH_STEPS_PER_REV
    stability: str = "hill"
    max_points: int = 60
    skip: tuple = ()
    outputs: tuple = ()
    n_modes: int = 6

    @classmethod
    def from_model(cls, model, n_modes: int = 6) -> "WindmillingSettings":
        """Defaults: the windmill range ±10 % around ``reference_speed`` (the windmill speed of
        the first spool), the Campbell range ``speed_range`` (else 0 to 1.5 × the reference
        speed), k = 0..3 EO, ν = 1, 12 marched revolutions of 256 steps, Hill stability."""
        a = dict(model.analysis or {})
        w = float(model.reference_speed or 0.0)
        if "windmill_speeds" in a:
            wr = tuple(float(v) for v in a["windmill_speeds"])
        elif w > 0:
            wr = (0.9 * w, 1.1 * w)
        else:
            raise ModelError([model.problem("analysis", "the windmilling job needs a speed "
                                            "range: give analysis.windmill_speeds or the "
                                            "model's reference_speed")])
        if "campbell_speeds" in a:
            cr = tuple(float(v) for v in a["campbell_speeds"])
        elif model.speed_range is not None:
            cr = tuple(float(v) for v in model.speed_range)
        else:
            cr = (0.0, 1.5 * max(wr[1], w))
        outputs = tuple(a.get("outputs", ()))
        unknown = [o for o in outputs if o not in model.outputs]
        if unknown:
            raise ModelError([model.problem("analysis.outputs", f"unknown output(s) "
                                            f"{', '.join(map(repr, unknown))}; the model's "
                                            f"outputs: {', '.join(model.outputs) or 'none'}")])
        return cls(windmill_speeds=wr, campbell_speeds=cr,
                   campbell_points=int(a.get("campbell_points", 20)),
                   harmonics=int(a.get("harmonics", 3)), subharmonic=int(a.get("subharmonic", 1)),
                   march_speeds=tuple(float(v) for v in a.get("march_speeds", ())),
                   march_revolutions=int(a.get("march_revolutions", 12)),
                   march_steps_per_rev=int(a.get("march_steps_per_rev", MARCH_STEPS_PER_REV)),
                   stability=str(a.get("stability", "hill")),
                   max_points=int(a.get("max_points", 60)), skip=tuple(a.get("skip", ())),
                   outputs=outputs, n_modes=int(a.get("modes", n_modes)))

    @property
    def reference_speed(self) -> float:
        """The windmill speed of the single-speed stages: the middle of the windmill range."""
        return 0.5 * (self.windmill_speeds[0] + self.windmill_speeds[1])

    def to_dict(self) -> dict:
        return {"windmill_speeds_rpm": [v * RPM for v in self.windmill_speeds],
                "campbell_speeds_rpm": [v * RPM for v in self.campbell_speeds],
                "campbell_points": self.campbell_points, "harmonics": self.harmonics,
                "subharmonic": self.subharmonic,
                "march_speeds_rpm": [v * RPM for v in self.march_speeds],
                "march_revolutions": self.march_revolutions, "stability": self.stability,
                "stability_options": STABILITY_OPTIONS.get(self.stability, {}),
                "max_points": self.max_points, "skip": list(self.skip),
                "outputs": list(self.outputs), "modes": self.n_modes,
                "march_steps_per_rev": self.march_steps_per_rev}


@dataclass
class WindmillingResult:
    """Everything the windmilling job computed (``None`` where a stage was skipped or did not
    run). ``branch``: the Branch; ``branch_rows``: per point {speed, amplitude per output,
    stable, spectral radius, residual, tol, contact state}; ``first_point``: the converged
    point of the reduction stage {speed_rpm, residual, tol, contacts}; ``marching``: per
    time-marching check a dict (speed, why, agreement, sub-harmonic %, files);
    ``notes``: the bifurcation notes; ``stage_times`` [s]; ``failed_stage`` / ``failure``: the
    stage whose solver failed and why (None: complete); ``files``: the run folder's files."""

    model: Any
    settings: WindmillingSettings
    system: Any = None
    out_dir: Path | None = None
    modes_0: Any = None
    modes_windmill: Any = None
    campbell: Any = None
    critical_speeds: list = field(default_factory=list)
    unbalance: Any = None
    formulation: Any = None
    first_point: dict | None = None
    branch: Any = None
    branch_rows: list = field(default_factory=list)
    tol: float = float("nan")
    notes: list = field(default_factory=list)
    marching: list = field(default_factory=list)
    histories: dict = field(default_factory=dict)
    solutions: dict = field(default_factory=dict)
    renders: list = field(default_factory=list)
    stage_times: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)
    failed_stage: str | None = None
    failure: str = ""
    lines: list = field(default_factory=list)
    files: list = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.failed_stage is None

    @property
    def natural_frequencies_hz(self) -> list[float]:
        """Damped natural frequencies at standstill [Hz]."""
        return [] if self.modes_0 is None else [float(f) for f in self.modes_0.frequency_hz]

    def to_dict(self) -> dict:
        """The JSON of ``windmill run --json`` for the windmilling job."""
        m = self.model
        return {"job": "windmilling", "model": m.name, "source": str(m.source),
                "n_dofs": None if self.system is None else int(self.system.n),
                "spools": [{"name": s.name, "speed_ratio": float(s.speed_ratio)}
                           for s in m.spools.values()],
                "settings": self.settings.to_dict(),
                "natural_frequencies_hz": self.natural_frequencies_hz,
                "windmill_frequencies_hz": [] if self.modes_windmill is None else
                [float(f) for f in self.modes_windmill.frequency_hz],
                "critical_speeds": self.critical_speeds,
                "first_point": self.first_point, "branch": self.branch_rows,
                "branch_status": None if self.branch is None else self.branch.status,
                "tol": self.tol, "notes": list(self.notes),
                "time_marching": self.marching, "renders": list(self.renders),
                "stage_times_s": dict(self.stage_times), "skipped": list(self.skipped),
                "failed_stage": self.failed_stage, "failure": self.failure,
                "files": list(self.files),
                "output": None if self.out_dir is None else str(self.out_dir)}


# ----------------------------------------------------------------------------- helpers

def contact_state(problem, sol) -> dict:
    """{element: {"delta_max_m", "f_n_max_N"}} over the period of a PeriodicSolution: the
    largest penetration and normal force of each contact element (its own kinematics)."""
    system = problem.system
    q, v = sol.state_at(sol.t)
    phase = problem.phases(sol.speed * sol.t, speed=sol.speed)
    dm = system.dof_map
    out = {}
    for el in problem.elements:
        if not hasattr(el, "kinematics"):
            continue
        g = np.array([dm.index(n, d) if dm.has(n, d) else -1 for n, d in el.dofs()])
        u = np.where(g[:, None] >= 0, q[np.maximum(g, 0)], 0.0)
        w = np.where(g[:, None] >= 0, v[np.maximum(g, 0)], 0.0)
        st = el.kinematics(u, w, phase)
        out[el.name] = {"delta_max_m": float(np.max(st["delta"])),
                        "f_n_max_N": float(np.max(st["f_n"]))}
    return out


def subharmonic_content(spec, below: float = 1.0, tol: float = 1e-9) -> dict:
    """Of a FullSpectrum on an order axis: the amplitude of 1 EO (forward or backward line,
    the larger) and the largest line strictly between 0 and ``below`` EO in |order|, and that
    line in % of 1 EO (seed 5.4: what matters for the airframe is below 1 EO)."""
    order = np.asarray(spec.order, float)
    mag = np.abs(spec.amplitude)
    one = mag[np.abs(np.abs(order) - 1.0) < 1e-6]
    a1 = float(one.max()) if one.size else 0.0
    sub = (np.abs(order) > tol) & (np.abs(order) < below - 1e-6)
    k = int(np.argmax(np.where(sub, mag, -1.0))) if sub.any() else -1
    a_sub = float(mag[k]) if k >= 0 else 0.0
    return {"one_eo_m": a1, "subharmonic_m": a_sub,
            "subharmonic_order": float(order[k]) if k >= 0 else None,
            "subharmonic_percent_of_1eo": 100.0 * a_sub / a1 if a1 > 0 else float("nan")}


_BIFURCATION_NOTE = {
    "real_plus_one": "a real multiplier leaves the unit circle through +1 (fold / "
                     "symmetry-breaking bifurcation)",
    "period_doubling": "a multiplier leaves through -1 (period doubling): re-run with "
                       "subharmonic 2 (analysis.subharmonic: 2) to follow the ½-EO orbit",
    "neimark_sacker": "a complex pair of multipliers leaves the unit circle (Neimark-Sacker): "
                      "the response becomes quasi-periodic; see the time-marching check there",
}


def _note_of(kind: str | None) -> str:
    return _BIFURCATION_NOTE.get(kind or "", f"multiplier type {kind!r}")


def _log_default() -> Callable[[str], None]:
    from windmill_fe.progress import is_quiet
    if is_quiet() or os.environ.get("WINDMILL_QUIET") == "1":
        return lambda msg: None
    return lambda msg: print(msg, file=sys.stderr, flush=True)


class _Stages:
    """Stage bookkeeping: progress lines, wall times, the first solver failure."""

    def __init__(self, res: WindmillingResult, log):
        self.res, self.log = res, log
        self.n = len(WINDMILLING_STAGES)

    def skipped(self, name: str) -> bool:
        if name in self.res.settings.skip or self.res.failed_stage is not None:
            self.res.skipped.append(name)
            return True
        return False

    @contextmanager
    def stage(self, name: str, what: str):
        i = WINDMILLING_STAGES.index(name) + 1
        self.log(f"windmill: [{i}/{self.n}] {name}: {what}")
        t0 = time.perf_counter()
        try:
            yield
        except ConvergenceError as exc:
            self.res.failed_stage, self.res.failure = name, str(exc)
            self.log(f"windmill: [{i}/{self.n}] {name}: FAILED: {exc}")
        finally:
            dt = time.perf_counter() - t0
            self.res.stage_times[name] = dt
            if self.res.failed_stage != name:
                self.log(f"windmill: [{i}/{self.n}] {name}: done in {dt:.1f} s")


# ----------------------------------------------------------------------------- the job

def run_windmilling(model, out_dir=None, *, overrides=None, n_modes: int = 6,
                    log: Callable[[str], None] | None = None) -> WindmillingResult:
    """The windmilling job (module doc) on ``model`` — a Model, or a model file / shipped model
    name loaded with ``overrides`` ("PATH=VALUE", as ``--set``; they reach ``analysis:`` too) —
    into ``out_dir`` (None: nothing written, no renders). ``log`` receives the progress lines
    (default: stderr unless quiet). Bad input raises ModelError before anything is computed; a
    solver failure is recorded (``failed_stage``), not raised."""
    from windmill_fe.system.assembly import assemble, free_dof_problems
    log = _log_default() if log is None else log
    t0 = time.perf_counter()
    log(f"windmill: [1/{len(WINDMILLING_STAGES)}] load: {model}")
    if isinstance(model, (str, Path)):
        from windmill_fe import io
        model = io.load_model(model, overrides=overrides or None)
    elif overrides:
        raise ValueError("overrides apply to a model given by name or file, not to a Model")
    settings = WindmillingSettings.from_model(model, n_modes=n_modes)
    res = WindmillingResult(model, settings, out_dir=None if out_dir is None else Path(out_dir))
    res.stage_times["load"] = time.perf_counter() - t0
    st = _Stages(res, log)
    with st.stage("assemble", "assembling and checking"):
        res.system = assemble(model)
        free = free_dof_problems(model, res.system)
        if free:
            raise ModelError(free)
    log(f"windmill: {res.system.n} DOFs, spools "
        + ", ".join(f"{s.name} x{s.speed_ratio:g}" for s in model.spools.values()))
    if res.out_dir is None:
        _linear_stages(res, st)
        _nonlinear_stages(res, st)
        res.lines = summary_lines(res)
        return res
    from windmill_fe.io.runfolder import RunFolder, read_manifest
    from windmill_fe.jobs.report import write_run
    folder = RunFolder(res.out_dir, model, {"job": "windmilling", **settings.to_dict(),
                                            "overrides": list(overrides or [])})
    try:
        with folder:   # manifest.json last: "complete", or "failed" naming the stage
            _linear_stages(res, st)
            _nonlinear_stages(res, st)
            (res.out_dir / "results").mkdir(exist_ok=True)
            t1 = time.perf_counter()
            n = len(WINDMILLING_STAGES)
            log(f"windmill: [{n}/{n}] report: writing {res.out_dir}")
            res.lines = summary_lines(res)
            write_run(res)
            res.stage_times["report"] = time.perf_counter() - t1
            log(f"windmill: [{n}/{n}] report: done in {res.stage_times['report']:.1f} s")
            folder.settings["stage_times_s"] = dict(res.stage_times)
            if res.failed_stage is not None:
                raise ConvergenceError(res.failure, f"stage {res.failed_stage}")
    except ConvergenceError:
        pass    # recorded in res (failed_stage): the manifest says "failed"
    res.files = [f["name"] for f in (read_manifest(res.out_dir) or {}).get("files", [])]
    return res


def _linear_stages(res: WindmillingResult, st: _Stages) -> None:
    from windmill_fe import linear
    from windmill_fe.jobs.rig import critical_speed_rows
    s, system, model = res.settings, res.system, res.model
    with st.stage("modal", f"damped modes at 0 and {s.reference_speed * RPM:.0f} rpm"):
        res.modes_0 = linear.modal(system, speed=0.0, n_modes=s.n_modes)
        res.modes_windmill = linear.modal(system, speed=s.reference_speed, n_modes=s.n_modes)
    speeds = np.linspace(s.campbell_speeds[0], s.campbell_speeds[1], s.campbell_points)
    if not st.skipped("campbell"):
        eo = spool_engine_orders(model)
        with st.stage("campbell", f"{s.campbell_points} speeds, engine orders "
                      + ", ".join(f"{o:g}" for o in eo)):
            res.campbell = linear.campbell(system, speeds.tolist(), n_modes=s.n_modes,
                                           engine_orders=tuple(eo))
            rows = critical_speed_rows(res.campbell)
            for r in rows:
                spool, order = eo.get(round(float(r["engine_order"]), 12), ("", r["engine_order"]))
                r["spool"], r["spool_engine_order"] = spool, float(order)
            res.critical_speeds = rows
    if system.unbalances and not st.skipped("unbalance"):
        with st.stage("unbalance", "linear unbalance response"):
            res.unbalance = linear.unbalance_response(
                system, np.linspace(speeds[0], speeds[-1], 201))


def _nonlinear_stages(res: WindmillingResult, st: _Stages) -> None:
    from windmill_fe.element import is_nonlinear
    if not any(is_nonlinear(e) for e in res.model.elements):
        res.notes.append("the model has no contact element: no harmonic balance")
        res.skipped += ["reduction", "hbm", "time_marching"]
        _renders(res, st)
        return
    if "hbm" in res.settings.skip:
        res.skipped += ["reduction", "hbm", "time_marching"]
        _renders(res, st)
        return
    with st.stage("reduction", "condensation onto the contact DOFs, first HBM point"):
        _reduction(res)
    if not st.skipped("hbm"):
        with st.stage("hbm", "continuation over "
                      f"{res.settings.windmill_speeds[0] * RPM:.0f}-"
                      f"{res.settings.windmill_speeds[1] * RPM:.0f} rpm with stability"):
            _continuation(res, st.log)
    if res.branch is not None and res.branch.n_points and not st.skipped("time_marching"):
        with st.stage("time_marching", "checks at max response and stability changes"):
            _time_marching(res, st.log)
    _renders(res, st)


def _formulation(problem, settings, H=None):
    from windmill_fe.solvers.hbm import HarmonicBalance
    hill = STABILITY_OPTIONS.get(settings.stability)
    # length scale of the unknowns (and of the arclength): the linear response (~10 mm at the
    # fan), not the smallest declared gap (0.5 mm at C), which would make the branch crawl
    return HarmonicBalance(problem, settings.harmonics if H is None else H,
                           nu=settings.subharmonic, hill=hill, scaling="response")


def _reduction(res: WindmillingResult) -> None:
    """The condensed HBM formulation and its first point at the low end of the range:
    k = 0, ν first (from the linear response), then all k = 0..H from it."""
    from windmill_fe.problem.nonlinear import NonlinearProblem
    s, system = res.settings, res.system
    lam0 = s.windmill_speeds[0]
    problem = NonlinearProblem(system, speed=lam0)
    nu = s.subharmonic
    hb = _formulation(problem, s)
    start = None
    if s.harmonics > nu:
        h1 = _formulation(problem, s, H=nu)
        p1 = h1.solve(lam0, stability=False)
        X = np.zeros((system.n, hb.harmonics.size), complex)
        X[:, :p1.harmonics.shape[1]] = p1.harmonics
        start = hb.pack(X)
    sol = hb.solve(lam0, start, stability=False)
    res.formulation = hb
    res.tol = float(hb.tol)
    res.first_point = {"speed_rad_s": float(lam0), "speed_rpm": float(lam0 * RPM),
                       "residual_inf": float(sol.residual_norm), "tol": float(hb.tol),
                       "n_contact_dofs": int(hb.n_nl), "n_unknowns": int(hb.n_unknowns),
                       "harmonics": [int(k) for k in hb.harmonics], "nu": int(hb.nu),
                       "contacts": contact_state(problem, sol)}
    res.solutions["first_point"] = sol


def _continuation(res: WindmillingResult, log) -> None:
    from windmill_fe.solvers.continuation import continue_branch
    s, hb = res.settings, res.formulation
    lam0, lam1 = s.windmill_speeds
    y0 = hb.pack(res.solutions["first_point"].harmonics)
    span = lam1 - lam0
    stability = s.stability != "none" and "stability" not in s.skip
    br = continue_branch(hb, lam0, lam1, y0, ds=span / BRANCH_POINTS_TARGET,
                         ds_max=span / BRANCH_POINTS_TARGET * 2, max_points=s.max_points,
                         stability=stability, refine_events=False, progress=False)
    res.branch = br
    tol = float(hb.default_tol)     # continue_branch's acceptance threshold on ‖R‖₂
    res.tol = tol
    problem = hb.problem
    for i in range(br.n_points):
        sol = hb.solution(br.states[i], br.parameters[i], stability=False)
        row = {"index": i, "speed_rad_s": float(br.speeds[i]),
               "speed_rpm": float(br.speeds[i] * RPM),
               "amplitudes_m": {n: float(a) for n, a in zip(br.output_names, br.amplitudes[i])},
               "stable": bool(br.stable[i]) if br.stability_known else None,
               "spectral_radius": float(br.spectral_radius[i]),
               "residual": float(br.residual_norms[i]), "tol": tol,
               "contacts": contact_state(problem, sol)}
        res.branch_rows.append(row)
    for ev in br.events:
        if ev.get("kind") == "stability_change":
            res.notes.append(f"stability change near {ev['parameter'] * RPM:.1f} rpm: "
                             + _note_of(ev.get("bifurcation")))
        elif ev.get("kind") == "fold":
            res.notes.append(f"fold (turning point) near {ev['parameter'] * RPM:.1f} rpm: "
                             "the response jumps there in a slow sweep")
    if br.stability_known and br.n_points and not np.any(br.stable):
        res.notes.append("every branch point is unstable (max |multiplier| "
                         f"{np.nanmin(br.spectral_radius):.3g}-"
                         f"{np.nanmax(br.spectral_radius):.3g}): the periodic windmilling "
                         "orbit is not what the engine does; see the time-marching checks")
    if br.stability_known and br.n_points and not np.all(br.stable):
        res.notes.append(_instability_note(hb, br))
    bad = [r for r in res.branch_rows if not r["residual"] <= tol]
    if br.status != "complete":
        raise ConvergenceError(f"the branch is incomplete ({br.status}): {br.message}",
                               "hbm continuation")
    if bad:
        raise ConvergenceError(f"{len(bad)} branch point(s) above the tolerance {tol:g}",
                               "hbm continuation")
    log(f"windmill: branch of {br.n_points} points, max residual "
        f"{max(r['residual'] for r in res.branch_rows):.2e} (tol {tol:g})")


def _instability_note(hb, br) -> str:
    """What the critical Floquet multiplier of the unstable point of largest response is
    (fold / period doubling / Neimark-Sacker type), from its stability recomputed."""
    from windmill_fe.solvers.branch_events import (classify_multiplier, critical_multiplier,
                                                   multipliers)
    amp = np.max(br.amplitudes, axis=1) if br.amplitudes.size else np.zeros(br.n_points)
    i = int(np.argmax(np.where(br.stable, -np.inf, amp)))
    sol = hb.solution(br.states[i], br.parameters[i], stability=True)
    mu = critical_multiplier(sol)
    if mu is None:
        return f"unstable at {br.speeds[i] * RPM:.1f} rpm"
    kind = classify_multiplier(mu, multipliers(sol))
    return (f"at {br.speeds[i] * RPM:.1f} rpm (unstable, largest response) the critical "
            f"multiplier is {mu.real:.3g}{mu.imag:+.3g}i (|mu| = {abs(mu):.3g}): "
            + _note_of(kind))


def march_speeds(res: WindmillingResult) -> list[tuple[int, str]]:
    """(branch index, why) of the time-marching checks: the point of maximum response, the
    points after every stability change and the points nearest ``march_speeds``."""
    br = res.branch
    picks: list[tuple[int, str]] = []
    amp = np.max(br.amplitudes, axis=1) if br.amplitudes.size else np.zeros(br.n_points)
    picks.append((int(np.argmax(amp)), "maximum response"))
    for ev in br.events:
        if ev.get("kind") == "stability_change":
            picks.append((min(int(ev["index"]), br.n_points - 1),
                          f"stability change ({ev.get('bifurcation')})"))
    for w in res.settings.march_speeds:
        picks.append((int(np.argmin(np.abs(br.speeds - w))), "analysis.march_speeds"))
    seen, out = set(), []
    for i, why in picks:
        if i not in seen:
            seen.add(i)
            out.append((i, why))
    if res.settings.march_speeds == () and br.stability_known and np.any(br.stable):
        # a stable point too, where the HBM orbit must be matched
        i = int(np.nonzero(br.stable)[0][np.argmax(amp[br.stable])])
        if i not in seen:
            out.append((i, "largest stable response"))
    return out


def _time_marching(res: WindmillingResult, log) -> None:
    for i, why in march_speeds(res):
        rec = march_check(res.formulation, res.branch, i, res.settings.march_revolutions,
                          res.settings.march_steps_per_rev)
        rec["why"] = why
        res.histories[f"march_{i}"] = rec.pop("history")
        res.solutions[f"hbm_{i}"] = rec.pop("solution")
        res.marching.append(rec)
        log(f"windmill: time marching at {rec['speed_rpm']:.1f} rpm ({why}): "
            f"HBM agreement {rec['agreement']:.2e}, sub-harmonic "
            f"{rec['subharmonic_percent_of_1eo']:.3g} % of 1 EO, {rec['seconds']:.1f} s")


def march_check(hb, branch, i: int, revolutions: int,
                steps_per_rev: int = MARCH_STEPS_PER_REV) -> dict:
    """:func:`march_orbit` at branch point ``i`` (its stability from the branch)."""
    sol = hb.solution(branch.states[i], float(branch.parameters[i]), stability=False)
    out = march_orbit(hb, sol, revolutions, steps_per_rev,
                      stable=bool(branch.stable[i]) if branch.stability_known else None)
    out["index"] = int(i)
    return out


def march_orbit(hb, sol, revolutions: int, steps_per_rev: int = MARCH_STEPS_PER_REV,
                stable: bool | None = None) -> dict:
    """Generalized-α marching of the full model at the speed of the HBM solution ``sol`` of
    ``hb`` from the HBM orbit's state at t = 0 for ``revolutions`` (× ν) revolutions of
    ``steps_per_rev`` steps: the largest difference from the HBM orbit at the contact DOFs
    over the last period, relative to the orbit's amplitude there (``agreement``), the same
    over every period (``agreement_per_period``: the transient's decay, period by period),
    and the order spectrum of the first output over the last revolutions (sub-harmonic
    content)."""
    from windmill_fe.jobs.report import output_whirl
    from windmill_fe.post.signals import order_spectrum
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.time import integrate
    t0 = time.perf_counter()
    speed = float(sol.speed)
    problem = NonlinearProblem(hb.system, hb.problem.elements, speed=speed)
    q0, v0 = sol.state_at(np.array([0.0]))
    n_rev = int(revolutions) * int(hb.nu)
    th = integrate(problem, n_revolutions=n_rev, x0=np.concatenate([q0[:, 0], v0[:, 0]]),
                   method="generalized_alpha", steps_per_rev=int(steps_per_rev),
                   samples_per_rev=MARCH_SAMPLES_PER_REV, progress=False)
    nl = hb.nl_index
    period = 2 * np.pi * hb.nu / speed
    q_hbm, _ = sol.state_at(th.t)
    rows = th.q[nl] if th.q.shape[0] == hb.system.n else th.q
    scale = float(np.max(np.abs(q_hbm[nl]))) or 1.0
    dev = np.max(np.abs(rows - q_hbm[nl]), axis=0) / scale              # per sample
    # back = b: the samples of (t_end − (b + 1) T, t_end − b T]; b = 0 the last period
    back = np.floor((th.t[-1] - th.t) / period * (1 + 1e-9)).astype(np.int64)
    per_period = [float(np.max(dev[back == b])) for b in range(int(revolutions) - 1, -1, -1)
                  if np.any(back == b)]                                  # oldest first
    out = {"speed_rad_s": speed, "speed_rpm": speed * RPM,
           "revolutions": n_rev, "method": "generalized_alpha",
           "steps_per_rev": int(steps_per_rev), "success": bool(th.success), "stable": stable,
           "agreement": per_period[-1] if per_period else float("nan"),
           "agreement_per_period": per_period}
    names = list(th.outputs) if isinstance(th.outputs, dict) else []
    if names:
        name = names[0]
        dofs = th.outputs[name]
        r = output_whirl(th, dofs)
        keep = th.phi >= th.phi[-1] - 2 * np.pi * max(n_rev // 2, 1) - 1e-9
        spec = order_spectrum(th.t[keep][:-1], th.phi[keep][:-1], r[keep][:-1])
        out.update(output=name, **subharmonic_content(spec))
        out["spectrum"] = {"order": spec.order.tolist(), "magnitude_m": spec.magnitude.tolist()}
    else:
        out.update(output=None, one_eo_m=float("nan"), subharmonic_m=float("nan"),
                   subharmonic_order=None, subharmonic_percent_of_1eo=float("nan"))
    out["seconds"] = time.perf_counter() - t0
    out["history"], out["solution"] = th, sol
    return out


def _renders(res: WindmillingResult, st: _Stages) -> None:
    if res.out_dir is None or st.skipped("renders"):
        if "renders" not in res.skipped:
            res.skipped.append("renders")
        return
    from windmill_fe.viz.render import animate_contact, render_mode
    out = res.out_dir
    with st.stage("renders", "lowest mode shapes, contact animation"):
        for k in range(min(3, res.modes_0.n_modes)):
            fn = out / f"mode_{k + 1}.png"
            render_mode(res.modes_0, k, model=res.model, system=res.system,
                        window_size=(640, 480), filename=fn)
            res.renders.append(fn.name)
        if res.branch_rows:
            force = [max((c["f_n_max_N"] for c in r["contacts"].values()), default=0.0)
                     for r in res.branch_rows]
            i = int(np.argmax(force))
            sol = res.formulation.solution(res.branch.states[i], res.branch.parameters[i],
                                           stability=False)
            fn = out / "contact.gif"
            animate_contact(sol, model=res.model, system=res.system, filename=fn,
                            n_frames=24, fps=8, window_size=(400, 400))
            res.renders.append(fn.name)
            res.notes.append(f"contact animation at {res.branch_rows[i]['speed_rpm']:.1f} rpm, "
                             f"the speed of maximum contact force ({force[i] / 1e3:.1f} kN)")


def summary_lines(res: WindmillingResult) -> list[str]:
    """The terminal summary of the windmilling job."""
    m = res.model
    lines = [f"windmill_fe run (windmilling job): model {m.name} ({m.source})"]
    if res.system is not None:
        lines.append(f"  {len(m.nodes)} nodes, {len(m.elements)} elements, {res.system.n} DOFs")
    if res.modes_0 is not None:
        lines.append("  natural frequencies at standstill [Hz]: "
                     + ", ".join(f"{f:.4g}" for f in res.modes_0.frequency_hz))
    if res.critical_speeds:
        lines.append("  critical speeds:")
        for c in res.critical_speeds:
            lines.append(f"    mode {c['mode'] + 1}  {c['spool_engine_order']:g} EO {c['spool']}"
                         f"  {c['speed_rpm']:.1f} rpm ({c['whirl']})")
    fp = res.first_point
    if fp:
        lines.append(f"  HBM on {fp['n_contact_dofs']} contact DOFs, k = {fp['harmonics']}, "
                     f"nu = {fp['nu']}: {fp['n_unknowns']} unknowns; first point "
                     f"{fp['speed_rpm']:.1f} rpm, |R|inf = {fp['residual_inf']:.2e} "
                     f"(tol {fp['tol']:g})")
    if res.branch_rows:
        names = list(res.branch_rows[0]["amplitudes_m"])[:3]
        lines.append("  branch:   rpm   " + "  ".join(f"{n:>12s}" for n in names)
                     + "   stable  residual")
        for r in res.branch_rows:
            st = {True: "yes", False: "NO", None: "-"}[r["stable"]]
            lines.append(f"        {r['speed_rpm']:7.1f} " + "  ".join(
                f"{r['amplitudes_m'][n] * 1e3:9.3f} mm" for n in names)
                + f"   {st:>6s}  {r['residual']:.1e}")
    for rec in res.marching:
        lines.append(f"  time marching {rec['speed_rpm']:.1f} rpm ({rec['why']}): agreement "
                     f"with HBM {rec['agreement']:.2e} ({'stable' if rec['stable'] else 'unstable'}"
                     f" point), sub-harmonic {rec['subharmonic_percent_of_1eo']:.3g} % of 1 EO")
    for n in res.notes:
        lines.append(f"  note: {n}")
    lines.append("  stage times [s]: " + ", ".join(f"{k} {v:.1f}"
                                                  for k, v in res.stage_times.items()))
    if res.failed_stage:
        lines.append(f"  FAILED at stage {res.failed_stage}: {res.failure}")
    return lines
