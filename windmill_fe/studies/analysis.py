"""One case of a study: build the model with the case's overrides, run the analyses (the library
calls of ``windmill modal | campbell | continue | search`` and of time marching) and extract
the summary values.

:func:`run_case` is the Dask task: a plain function of plain values returning a plain record,
so that it runs the same in-process, on a LocalCluster and on a remote cluster. A case that
fails (a solver that does not converge, a singular matrix, an incomplete branch) comes back as
a record with ``status: failed`` and the message; the study goes on.
"""
from __future__ import annotations

import os
import socket
import time
import traceback

import numpy as np

from windmill_fe.errors import ConvergenceError, ModelError

#: Branch statuses that count as a finished branch (the others mean the case failed)
BRANCH_OK = ("complete",)


# ----------------------------------------------------------------------------- analyses

def _problem(model_name, model_text, overrides):
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    model = io.load_model(model_name, overrides=overrides or None, text=model_text)
    return model, assemble(model)


def formulation(problem, opts: dict, parameter=None):
    """The HBM (default) or shooting formulation of the continuation / search options
    (``harmonics`` default 5ν as ``windmill continue``; shooting on the physical DOFs up to
    40 DOFs, above on a Craig–Bampton basis of the contact DOFs + 20 modes)."""
    from windmill_fe.solvers.base import Parameter
    parameter = parameter or Parameter.speed()
    nu = int(opts.get("subharmonic") or 1)
    if opts.get("method", "hbm") == "hbm":
        from windmill_fe.solvers.hbm import HarmonicBalance
        H = 5 * nu if opts.get("harmonics") is None else int(opts["harmonics"])
        return HarmonicBalance(problem, harmonics=H, nu=nu, parameter=parameter)
    from windmill_fe.solvers.policy import shooting_problem
    from windmill_fe.solvers.shooting import Shooting
    problem = shooting_problem(problem)  # the policy of `windmill continue` (solvers/policy.py)
    return Shooting(problem, nu=nu, parameter=parameter, segments=int(opts.get("segments", 4)),
                    steps=int(opts.get("steps", 128)))


def _nonlinear(system, speed=None):
    from windmill_fe.problem.nonlinear import NonlinearProblem
    return NonlinearProblem(system) if speed is None else NonlinearProblem(system, speed=speed)


def run_continuation(system, opts):
    """HBM / shooting continuation over speed (``from`` -> ``to``): (Branch, formulation)."""
    from windmill_fe.solvers.continuation import continue_branch
    problem = _nonlinear(system)
    form = formulation(problem, opts)
    kw = {k: opts[k] for k in ("ds", "ds_max") if opts.get(k) is not None}
    br = continue_branch(form, float(opts["from"]), float(opts["to"]),
                         stability=bool(opts.get("stability", True)),
                         max_points=int(opts.get("max_points") or 1000), progress=False, **kw)
    return br, form


def run_time(system, opts, outputs):
    """Time marching at constant speed (``speed``, ``revolutions``) or a run-up / run-down
    (``from``, ``to``, ``accel``): the TimeHistory (integrator failures are returned with
    success False, not raised: a blow-up is a result of the regime map)."""
    from windmill_fe.solvers import time as tm
    kw = dict(rtol=float(opts["rtol"]), atol=float(opts["atol"]),
              samples_per_rev=int(opts["samples_per_rev"]), dofs="outputs",
              progress=False)
    if opts.get("speed") is not None:
        problem = _nonlinear(system, speed=float(opts["speed"]))
        x0 = "linear"
        return tm.integrate(problem, n_revolutions=float(opts["revolutions"]), x0=x0,
                            method=opts.get("method") or "LSODA", **kw)
    problem = _nonlinear(system)
    return tm.sweep(problem, float(opts["from"]), float(opts["to"]), float(opts["accel"]),
                    method=opts.get("method") or "LSODA", **kw)


# ----------------------------------------------------------------------------- extraction

def branch_contact(branch, form) -> np.ndarray:
    """Max contact penetration δ = |a| − h (seed 2.1) of each branch point [m] (> 0: contact),
    from the periodic orbit of every point (``formulation.solution``)."""
    from windmill_fe.viz.plots import _depth_series
    out = np.full(branch.n_points, np.nan)
    for i in range(branch.n_points):
        sol = form.solution(branch.states[i], float(branch.parameters[i]), stability=False)
        _, series = _depth_series(sol, form.problem)
        out[i] = max(float(np.max(d)) for _, d in series)
    return out


def extract_branch(branch, form, which) -> dict:
    """Summary values of a continuation branch: ``max_amplitude.<output>`` [m],
    ``contact_from`` / ``contact_to`` (the speed range of the points in contact [rad/s], NaN
    without contact), ``n_folds`` and ``fold_speeds``, ``first_unstable_speed`` (NaN: stable
    throughout), ``branch_status``."""
    v: dict = {"branch_status": branch.status, "branch_points": int(branch.n_points)}
    if "max_amplitude" in which:
        for j, name in enumerate(branch.output_names):
            v[f"max_amplitude.{name}"] = float(np.max(branch.amplitudes[:, j])) \
                if branch.n_points else float("nan")
    if "contact_range" in which:
        depth = branch_contact(branch, form) if branch.n_points else np.zeros(0)
        inside = np.asarray(branch.speeds)[depth > 0]
        v["max_penetration"] = float(np.max(depth)) if depth.size else float("nan")
        v["contact_from"] = float(inside.min()) if inside.size else float("nan")
        v["contact_to"] = float(inside.max()) if inside.size else float("nan")
    if "folds" in which:
        folds = [float(e["parameter"]) for e in branch.folds]
        v["n_folds"] = len(folds)
        v["fold_speeds"] = folds
    if "first_unstable_speed" in which:
        un = np.asarray(branch.speeds)[~np.asarray(branch.stable, bool)] \
            if branch.stability_known else np.zeros(0)
        v["first_unstable_speed"] = float(un.min()) if un.size else float("nan")
    return v


def _radial(history, name):
    rows = history.rows(name)
    if len(rows) != 2:
        return None
    return history.q[rows[0]] + 1j * history.q[rows[1]]


#: engine orders fitted as the synchronous part of a response (forward and backward)
SYNC_ORDERS = np.arange(-5, 6)


def nonsynchronous_content(t, r, phi) -> float:
    """RMS of what is not a harmonic of the spool speed in the complex response r = uy + i uz
    (least-squares fit of e^{i k φ}, k = −5..5, φ the spool angle) over the amplitude of its
    1× forward component: 0 for a periodic (synchronous) orbit, large for sub-harmonic or
    self-excited (e.g. dry-whip backward) whirl. Independent of windowing and record length."""
    E = np.exp(1j * np.multiply.outer(np.asarray(phi, float), SYNC_ORDERS))
    coef, *_ = np.linalg.lstsq(E, np.asarray(r, complex), rcond=None)
    resid = np.asarray(r) - E @ coef
    one = abs(coef[list(SYNC_ORDERS).index(1)])
    return float(np.sqrt(np.mean(np.abs(resid) ** 2)) / one) if one > 0 else float("inf")


def extract_time(history, which, opts, gap=None) -> dict:
    """Summary values of a time history over its last ``tail`` fraction: ``max_amplitude.<out>``
    [m]; ``whirl`` ('forward' | 'backward': the sign of the dominant frequency of the first
    radial output r = uy + i uz, seed Figs 4.33–4.38), ``whirl_frequency`` [rad/s, signed];
    ``stability`` ('stable' | 'unstable': the integrator failed, the state is not finite, or the
    per-revolution envelope of the last revolution exceeds that of the first of the tail by
    more than 20 %); after a blow-up the whirl is that of the tail of the finite part,
    ``regime`` (e.g. 'unstable backward whirl'), ``subharmonic`` (:func:`nonsynchronous_content`
    of that output)."""
    v: dict = {"time_success": bool(history.success)}
    t = np.asarray(history.t)
    ok = np.all(np.isfinite(history.q), axis=0)
    finite = bool(ok.all())
    n_ok = int(np.argmin(ok)) if not finite else t.size   # samples before a blow-up
    tail = float(opts.get("tail", 0.25))
    keep = np.zeros(t.size, bool)
    if n_ok > 1:
        keep[:n_ok] = t[:n_ok] >= t[0] + (1.0 - tail) * (t[n_ok - 1] - t[0])
    radial = [n for n in history.outputs if len(history.rows(n)) == 2]
    if "max_amplitude" in which:
        for n in history.outputs:
            r = _radial(history, n)
            a = np.abs(r[keep]) if r is not None else np.abs(history.q[history.rows(n)[0]][keep])
            v[f"max_amplitude.{n}"] = float(np.max(a)) if (a.size and finite) else float("nan")
    env = np.asarray(history.env_amplitude, float)
    env_t = np.asarray(history.env_time, float)
    grows = False
    if finite and env.ndim == 2 and env.shape[1] >= 2:
        in_tail = env[:, env_t >= t[0] + (1.0 - tail) * (t[-1] - t[0])]
        if in_tail.shape[1] >= 2:
            grows = bool(np.any(in_tail[:, -1] > 1.2 * np.maximum(in_tail[:, 0], 1e-300)))
    stable = bool(history.success) and finite and not grows
    whirl, w_dom, sub = "none", float("nan"), float("nan")
    if radial and np.count_nonzero(keep) > 8:
        r = _radial(history, radial[0])[keep]
        tt = t[keep]
        n = tt.size
        r = np.interp(np.linspace(tt[0], tt[-1], n), tt, r.real) + \
            1j * np.interp(np.linspace(tt[0], tt[-1], n), tt, r.imag)
        spec = np.abs(np.fft.fft((r - r.mean()) * np.hanning(n)))
        w = 2 * np.pi * np.fft.fftfreq(n, d=(tt[-1] - tt[0]) / max(n - 1, 1))
        k = int(np.argmax(spec))
        w_dom = float(w[k])
        whirl = "forward" if w_dom > 0 else "backward"
        sub = nonsynchronous_content(tt, _radial(history, radial[0])[keep],
                                     np.asarray(history.phi)[keep])
    if "whirl" in which:
        v["whirl"] = whirl
        v["whirl_frequency"] = w_dom
    if "stability" in which:
        v["stability"] = "stable" if stable else "unstable"
        v["regime"] = (f"{'stable' if stable else 'unstable'} {whirl} whirl"
                       if whirl != "none" else ("stable" if stable else "unstable"))
    if "subharmonic" in which:
        v["subharmonic"] = sub
    return v


def extract_modal(modes, which) -> dict:
    v = {}
    if "frequencies" in which:
        v["frequency_hz"] = [float(f) for f in modes.frequency_hz]
        v["damping_ratio"] = [float(z) for z in modes.damping_ratio]
    if "whirl" in which:
        v["mode_whirl"] = [str(w) for w in modes.whirl]
    return v


def extract_search(per_speed, which) -> dict:
    v = {"n_solutions": [len(s) for s in per_speed]}
    if "max_amplitude" in which:
        amps = [a for s in per_speed for sol in s for a in sol.amplitudes().values()]
        v["search_max_amplitude"] = float(max(amps)) if amps else float("nan")
    if "solutions" in which:
        v["n_stable_solutions"] = [int(sum(bool(sol.stable) for sol in s)) for s in per_speed]
    return v


# ----------------------------------------------------------------------------- the task

def run_case(spec: dict) -> dict:
    """Run one case (:meth:`Study.case_spec`) and return its record: ``key``, ``index``,
    ``parameters``, ``status`` ('done' | 'failed'), ``message``, ``values`` (extracted),
    ``elapsed`` [s, wall], ``cpu`` [s, this process's CPU time: on a loaded machine the wall
    time says little], ``host``, ``pid``. Numerical failures are recorded, not raised."""
    t0, c0 = time.perf_counter(), time.process_time()
    rec = {"key": spec["key"], "index": spec["index"], "parameters": spec["parameters"],
           "status": "done", "message": "", "values": {}, "host": socket.gethostname(),
           "pid": os.getpid()}
    which = set(spec["extract"])
    an = spec["analysis"]
    failures = []
    try:
        model, system = _problem(spec["model_name"], spec["model_text"], spec["overrides"])
        if "modal" in an:
            from windmill_fe.linear import modal
            m = modal(system, speed=float(an["modal"]["speed"]),
                      n_modes=int(an["modal"]["modes"]))
            rec["values"].update(extract_modal(m, which))
        if "campbell" in an:
            from windmill_fe.linear import campbell
            c = campbell(system, an["campbell"]["speeds"], n_modes=int(an["campbell"]["modes"]),
                         engine_orders=tuple(an["campbell"]["orders"]))
            if "critical_speeds" in which:
                rec["values"]["critical_speeds"] = [float(x["speed_rad_s"])
                                                    for x in c.critical_speeds]
        if "continuation" in an:
            br, form = run_continuation(system, an["continuation"])
            _interrupted(br.status == "interrupted")
            rec["values"].update(extract_branch(br, form, which))
            if br.status not in BRANCH_OK:
                failures.append(f"continuation: branch {br.status}: {br.message}")
        if "search" in an:
            from windmill_fe.solvers.search import multi_start
            o = an["search"]
            form = formulation(_nonlinear(system), o)
            per = [multi_start(form, float(s), int(o["starts"]), seed=int(o["seed"]),
                               spread=float(o["spread"]), stability=bool(o["stability"]))
                   for s in o["speeds"]]
            _interrupted(any(getattr(r, "status", "") == "interrupted" for r in per))
            rec["values"].update(extract_search(per, which))
        if "time" in an:
            h = run_time(system, an["time"], None)
            _interrupted(not h.success and str(h.message).startswith("interrupted"))
            rec["values"].update(extract_time(h, which, an["time"]))
    except (ConvergenceError, ModelError, ArithmeticError, np.linalg.LinAlgError,
            ValueError, RuntimeError) as exc:
        failures.append(f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a bug, still recorded with where it happened
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        failures.append(f"{type(exc).__name__}: {exc} (at {os.path.basename(tb.filename)}:"
                        f"{tb.lineno})")
    if failures:
        rec["status"] = "failed"
        rec["message"] = "; ".join(failures)
    rec["elapsed"] = time.perf_counter() - t0
    rec["cpu"] = time.process_time() - c0
    return rec


def _interrupted(flag: bool) -> None:
    """The solvers answer an interrupt (Ctrl-C, SIGTERM) with their partial result, flagged;
    for a study that is not a failed case but the end of the run: the interrupt goes on up to
    the runner, which keeps the finished cases and marks the study interrupted."""
    if flag:
        raise KeyboardInterrupt


__all__ = ["run_case", "formulation", "run_continuation", "run_time", "extract_branch",
           "extract_time", "extract_modal", "extract_search", "branch_contact"]
