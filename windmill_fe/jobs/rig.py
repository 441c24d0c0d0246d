"""The main job of ``windmill run`` as a Python function (issue 16): :func:`run_job`.

    from windmill_fe.jobs import run_job
    res = run_job("rig_setup_A", "out")          # or a Model; out_dir=None: nothing written
    res.natural_frequencies_hz, res.campbell.critical_speeds, res.to_dict()

The job: the model summary, the damped modes at standstill, a Campbell diagram over the model's
speed range (MAC tracking, critical speeds of engine orders 1 and ½), the linear unbalance
response (if the model has an unbalance) and, into the output folder, their result files and
plots, renders of the first three mode shapes and, for a model with contact elements, a contact
animation of a short modal-reduced time integration (:func:`run_outputs`). Every file is
written atomically and ``manifest.json`` last (windmill_fe/io/runfolder.py): an old folder's
manifest and outputs are removed first, an interrupted run is marked "interrupted".
``windmill run`` parses its arguments, calls :func:`run_job` and prints :attr:`RunResult.lines`
(or, with ``--json``, :meth:`RunResult.to_dict`).
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from windmill_fe.errors import ConvergenceError

__all__ = ["run_job", "RunResult", "run_outputs", "default_speeds", "critical_speed_rows",
           "RUN_ENGINE_ORDERS", "RUN_UNBALANCE_SPEEDS"]

#: engine orders whose critical speeds the run reports
RUN_ENGINE_ORDERS = (1.0, 0.5)
#: speeds of the run's unbalance response (evenly over the Campbell range)
RUN_UNBALANCE_SPEEDS = 201
#: contact animation of the run: revolutions from rest, samples per revolution, modes, method
CONTACT_REVOLUTIONS, CONTACT_SAMPLES_PER_REV, CONTACT_MODES, CONTACT_METHOD = 6, 16, 8, "RK45"


def default_speeds(model, n=41) -> list[float]:
    """``n`` evenly spaced speeds [rad/s] over the model's ``speed_range``, else from 0 to twice
    its reference speed (1000 rad/s without one)."""
    if model.speed_range is not None:
        return np.linspace(model.speed_range[0], model.speed_range[1], n).tolist()
    top = model.reference_speed * 2 if model.reference_speed > 0 else 1000.0
    return np.linspace(0.0, top, n).tolist()


def critical_speed_rows(camp) -> list[dict]:
    """The critical speeds of a Campbell result as plain rows (Python floats and ints: the
    ``critical_speeds`` of ``--json``)."""
    return [{k: (float(v) if isinstance(v, (float, np.floating)) else
                 int(v) if isinstance(v, (int, np.integer)) else v) for k, v in c.items()}
            for c in camp.critical_speeds]


@dataclass
class RunResult:
    """Everything ``windmill run`` prints and writes.

    ``lines``: the summary (summary.txt); ``modes`` (standstill), ``campbell``, ``unbalance``
    (None without an unbalance), ``contact_history`` (the TimeHistory of the contact animation,
    or None): the results; ``renders``: the mode-shape images written; ``contact``: what became
    of the contact animation (None for a linear model); ``files``: the files of the run folder
    (its manifest's list); ``elapsed_s``: wall times [s] of the parts."""

    model: Any
    system: Any
    out_dir: Path | None
    settings: dict
    modes: Any
    campbell: Any
    unbalance: Any = None
    unbalance_peaks: dict = field(default_factory=dict)
    renders: list = field(default_factory=list)
    contact: dict | None = None
    contact_history: Any = None
    lines: list = field(default_factory=list)
    files: list = field(default_factory=list)
    elapsed_s: dict = field(default_factory=dict)

    @property
    def natural_frequencies_hz(self) -> list[float]:
        """Damped natural frequencies at standstill [Hz]."""
        return [float(f) for f in self.modes.frequency_hz]

    @property
    def critical_speeds(self) -> list[dict]:
        return critical_speed_rows(self.campbell)

    def to_dict(self) -> dict:
        """The JSON of ``windmill run --json`` (stable keys: model, source, n_nodes,
        n_elements, n_dofs, spools, settings, natural_frequencies_hz, critical_speeds,
        unbalance {output: {peak_m, speed_rad_s, speed_rpm}}, renders, contact_animation,
        files, output, elapsed_s)."""
        m = self.model
        return {"model": m.name, "source": str(m.source), "n_nodes": len(m.nodes),
                "n_elements": len(m.elements), "n_dofs": int(self.system.n),
                "spools": [{"name": s.name, "speed_ratio": float(s.speed_ratio)}
                           for s in m.spools.values()],
                "settings": self.settings,
                "natural_frequencies_hz": self.natural_frequencies_hz,
                "critical_speeds": self.critical_speeds,
                "unbalance": self.unbalance_peaks, "renders": list(self.renders),
                "contact_animation": self.contact, "files": list(self.files),
                "output": None if self.out_dir is None else str(self.out_dir),
                "elapsed_s": dict(self.elapsed_s)}


def run_job(model, out_dir=None, *, n_modes: int = 6, overrides=None) -> RunResult:
    """The main job (see the module docstring) on ``model`` — a Model, or a model file / shipped
    model name loaded with the ``overrides`` ("PATH=VALUE" strings, as ``--set``) — with
    ``n_modes`` modes; its files go into ``out_dir`` (None: nothing is written, and no renders
    or contact animation are made). Bad input is a ModelError; a solver failure raises."""
    from windmill_fe import linear
    from windmill_fe.system.assembly import assemble
    if isinstance(model, (str, Path)):
        from windmill_fe import io
        model = io.load_model(model, overrides=overrides or None)
    elif overrides:
        raise ValueError("overrides apply to a model given by name or file, not to a Model")
    system = assemble(model)
    out = None if out_dir is None else Path(out_dir)
    speeds = default_speeds(model)
    settings = {"modes": n_modes, "overrides": list(overrides or []),
                "speeds_rad_s": {"start": speeds[0], "stop": speeds[-1], "n": len(speeds)},
                "engine_orders": list(RUN_ENGINE_ORDERS)}
    if out is None:
        folder = contextlib.nullcontext()
    else:
        from windmill_fe.io.runfolder import RunFolder
        folder = RunFolder(out, model, settings)
    t0 = time.perf_counter()
    with folder:
        modes0 = linear.modal(system, speed=0.0, n_modes=n_modes)
        _save(modes0, out, "modes_0.npz", model)
        camp = linear.campbell(system, speeds, n_modes=n_modes, engine_orders=RUN_ENGINE_ORDERS)
        _save(camp, out, "campbell.npz", model, "campbell.png")
        res = RunResult(model, system, out, settings, modes0, camp)
        if system.unbalances:
            resp = linear.unbalance_response(system, np.linspace(speeds[0], speeds[-1],
                                                                 RUN_UNBALANCE_SPEEDS))
            _save(resp, out, "unbalance.npz", model, "unbalance.png")
            res.unbalance = resp
            for name in resp.output_names:
                amp = np.asarray(resp.amplitude(name))
                k = int(np.argmax(amp))
                res.unbalance_peaks[name] = {"peak_m": float(amp[k]),
                                             "speed_rad_s": float(resp.speeds[k]),
                                             "speed_rpm": float(resp.speeds[k] * 30 / np.pi)}
        res.elapsed_s["linear"] = time.perf_counter() - t0
        res.lines = _summary_lines(res)
        if out is not None:
            from windmill_fe.io.atomic import write_text
            res.lines += _outputs(res, out)
            write_text(out / "summary.txt", "\n".join(res.lines) + "\n")
    if out is not None:
        from windmill_fe.io.runfolder import read_manifest
        res.files = [f["name"] for f in (read_manifest(out) or {}).get("files", [])]
    return res


def _save(result, out, name, model, figure=None) -> None:
    """``result`` saved as ``out/name`` (with the model's hash) and its plot as ``out/figure``;
    nothing without an output folder."""
    if out is None:
        return
    from windmill_fe.io.atomic import save_figure
    result.save(out / name, model=model)
    if figure is not None:
        save_figure(result.plot(), out / figure, dpi=120)


def _summary_lines(res: RunResult) -> list[str]:
    model, system = res.model, res.system
    spools = ", ".join(f"{s.name} (x{s.speed_ratio:g})" for s in model.spools.values())
    lines = [f"windmill_fe run: model {model.name} ({model.source})",
             f"  {len(model.nodes)} nodes, {len(model.elements)} elements, {system.n} DOFs, "
             f"spools: {spools or 'none'}",
             "  natural frequencies at standstill [Hz]: "
             + ", ".join(f"{f:.4g}" for f in res.modes.frequency_hz),
             "  critical speeds:"]
    for c in res.critical_speeds:
        lines.append(f"    mode {c['mode'] + 1}  {c['engine_order']:g}x  {c['speed_rpm']:.1f} rpm "
                     f"({c['speed_rad_s']:.4g} rad/s, {c['whirl']})")
    for name, p in res.unbalance_peaks.items():
        lines.append(f"  unbalance response {name}: peak {p['peak_m']:.4g} m at "
                     f"{p['speed_rpm']:.1f} rpm" if p["peak_m"] > 0 else
                     f"  unbalance response {name}: not excited (no linear coupling to the "
                     "unbalance)")
    return lines


# ----------------------------------------------------------------------------- renders, animation

def run_outputs(model, system, modes, out) -> list[str]:
    """Extra outputs of ``windmill run`` written into the folder ``out``: renders of the first
    three mode shapes (PNG) and, for a model with nonlinear elements, one contact animation
    (GIF) of a short modal-reduced time integration (6 revolutions at the reference speed from
    rest, 8 modes, RK45); returns the summary lines naming them."""
    res = RunResult(model, system, Path(out), {}, modes, None)
    return _outputs(res, Path(out))


def _outputs(res: RunResult, out: Path) -> list[str]:
    """:func:`run_outputs` filling ``res`` (renders, contact, contact_history, elapsed_s)."""
    from windmill_fe.element import is_nonlinear
    from windmill_fe.viz.render import render_mode
    model, system, modes = res.model, res.system, res.modes
    lines = []
    t0 = time.perf_counter()
    for k in range(min(3, modes.n_modes)):
        fn = out / f"mode_{k + 1}.png"
        render_mode(modes, k, model=model, system=system, window_size=(640, 480), filename=fn)
        res.renders.append(fn.name)
    res.elapsed_s["renders"] = time.perf_counter() - t0
    if res.renders:
        lines.append(f"  mode-shape renders: {', '.join(res.renders)} "
                     f"({res.elapsed_s['renders']:.1f} s)")
    nonlinear = [e for e in model.elements if is_nonlinear(e)]
    if nonlinear and not model.reference_speed:
        res.contact = {"status": "skipped", "message": "the model has no reference speed"}
        lines.append("  contact animation: skipped (the model has no reference speed)")
    elif nonlinear:
        try:
            lines.append(_contact_animation(res, nonlinear, out))
        except (ConvergenceError, ValueError, RuntimeError) as exc:
            res.contact = {"status": "not written", "message": f"{type(exc).__name__}: {exc}"}
            lines.append(f"  contact animation: not written ({type(exc).__name__}: {exc})")
    return lines


def _contact_animation(res: RunResult, nonlinear, out) -> str:
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.time import integrate
    from windmill_fe.viz.render import animate_contact
    model, system = res.model, res.system
    t1 = time.perf_counter()
    speed = model.reference_speed
    problem = NonlinearProblem(system, speed=speed)
    n_modes = min(CONTACT_MODES, system.n)
    # explicit RK45 on the modal-reduced problem: 3-4x fewer seconds than LSODA here (its
    # Jacobians of the contact forces dominate) at the same amplitude within 1 %
    th = integrate(problem, n_revolutions=CONTACT_REVOLUTIONS,
                   samples_per_rev=CONTACT_SAMPLES_PER_REV, method=CONTACT_METHOD,
                   reduced=n_modes, progress=False)
    th.save(out / "contact_time.npz", model=model)
    res.contact_history = th
    rec = {"status": "not written", "time_history": "contact_time.npz",
           "speed_rad_s": float(speed), "n_modes": int(n_modes), "method": CONTACT_METHOD,
           "revolutions": CONTACT_REVOLUTIONS, "elements": [e.name for e in nonlinear]}
    res.contact = rec
    if not th.success:
        rec["message"] = f"the time integration stopped ({th.message})"
        return (f"  contact animation: not written, the time integration stopped "
                f"({th.message})")
    fn = out / "contact.gif"
    animate_contact(th, model=model, system=system, filename=fn, n_frames=24, fps=8,
                    window_size=(400, 400), frames_from=1 / 3)
    rec.update(status="written", file=fn.name,
               amplitudes_m={k: float(th.amplitude(k)) for k in th.env_names})
    res.elapsed_s["contact_animation"] = time.perf_counter() - t1
    amp = ", ".join(f"{k} {th.amplitude(k) * 1e3:.3g} mm" for k in th.env_names)
    return (f"  contact animation: {fn.name} ({CONTACT_REVOLUTIONS} revolutions at {speed:.4g} "
            f"rad/s from rest, {n_modes} modes, {CONTACT_METHOD}, "
            f"{', '.join(e.name for e in nonlinear)}; last-revolution amplitude {amp}; "
            f"{res.elapsed_s['contact_animation']:.1f} s), time history contact_time.npz")
