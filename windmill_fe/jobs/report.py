"""The run folder of the windmilling job (windmill_fe.jobs.windmilling): result files, CSVs,
figures and one self-contained ``index.html`` (no network resource: the figures are PNG/GIF
files beside it, the styles inline). Every file is written atomically (windmill_fe.io.atomic);
``manifest.json`` is written last by windmill_fe.io.runfolder.RunFolder.

    index.html          model summary, frequencies, critical speeds, Campbell, unbalance,
                        branch, contact force / depth, time-marching checks, renders, statistics
    summary.txt         the terminal summary
    branch.csv          per branch point: speed, amplitude per output, stable, spectral radius,
                        residual ‖R‖₂ and its tolerance, per contact max δ and max f_n
    critical_speeds.csv mode, spool, engine order, speed, frequency, whirl
    results/*.npz       every Result (windmill_fe.results.load_result / Result.load)
"""
from __future__ import annotations

import csv
import html
import io as _io
import json

import numpy as np

from windmill_fe.io.atomic import save_figure, write_text

__all__ = ["write_run", "branch_csv", "critical_speeds_csv", "index_html", "output_whirl"]

RPM = 30.0 / np.pi


def output_whirl(th, dofs) -> np.ndarray:
    """The complex whirl y + i z of an output (two DOF rows) of a TimeHistory."""
    rows = [int(np.nonzero(np.asarray(th.dof_index) == g)[0][0]) for g in dofs[:2]]
    return th.q[rows[0]] + 1j * th.q[rows[1]]


def write_run(res) -> None:
    """Write everything of ``res`` (a WindmillingResult, its summary ``lines`` made) into
    ``res.out_dir`` (which exists)."""
    out = res.out_dir
    figures = {}
    model = res.model
    results = out / "results"
    saved = []

    def save(result, name):
        if result is not None:
            result.save(results / name, model=model)
            saved.append(f"results/{name}")

    save(res.modes_0, "modes_0.npz")
    save(res.modes_windmill, "modes_windmill.npz")
    save(res.campbell, "campbell.npz")
    save(res.unbalance, "unbalance.npz")
    save(res.branch, "branch.npz")
    for key, sol in res.solutions.items():
        save(sol, f"{key}.npz")
    for key, th in res.histories.items():
        save(th, f"{key}.npz")
    for name, result in (("campbell.png", res.campbell), ("unbalance.png", res.unbalance),
                         ("branch.png", res.branch)):
        if result is not None:
            figures[name] = save_figure(result.plot(), out / name, dpi=110).name
    if res.branch_rows:
        figures["contact.png"] = save_figure(_contact_figure(res), out / "contact.png",
                                             dpi=110).name
    for rec in res.marching:
        i = rec["index"]
        th, sol = res.histories.get(f"march_{i}"), res.solutions.get(f"hbm_{i}")
        if th is not None and rec.get("output"):
            rec["files"] = [save_figure(_orbit_figure(th, sol, rec), out / f"orbit_{i}.png",
                                        dpi=110).name,
                            save_figure(_spectrum_figure(rec), out / f"spectrum_{i}.png",
                                        dpi=110).name]
    if res.branch_rows:
        write_text(out / "branch.csv", branch_csv(res))
    write_text(out / "critical_speeds.csv", critical_speeds_csv(res))
    write_text(out / "summary.txt", "\n".join(res.lines) + "\n")
    write_text(out / "index.html", index_html(res, figures, saved))
    _close_figures()


def _close_figures() -> None:
    import matplotlib.pyplot as plt
    plt.close("all")


def branch_csv(res) -> str:
    """The branch as CSV text (one row per point, path order)."""
    rows = res.branch_rows
    outs = list(rows[0]["amplitudes_m"])
    contacts = list(rows[0]["contacts"])
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["speed_rpm", "speed_rad_s", *[f"amplitude_{o}_m" for o in outs], "stable",
                "spectral_radius", "residual", "tol",
                *[f"{c}_{k}" for c in contacts for k in ("delta_max_m", "f_n_max_N")]])
    for r in rows:
        w.writerow([f"{r['speed_rpm']:.6f}", f"{r['speed_rad_s']:.9g}",
                    *[f"{r['amplitudes_m'][o]:.9g}" for o in outs],
                    "" if r["stable"] is None else int(r["stable"]),
                    f"{r['spectral_radius']:.9g}", f"{r['residual']:.6e}", f"{r['tol']:.6e}",
                    *[f"{r['contacts'][c][k]:.9g}" for c in contacts
                      for k in ("delta_max_m", "f_n_max_N")]])
    return buf.getvalue()


def critical_speeds_csv(res) -> str:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["mode", "spool", "spool_engine_order", "engine_order", "speed_rpm", "speed_rad_s",
            "frequency_hz", "whirl"]
    w.writerow(keys)
    for c in res.critical_speeds:
        w.writerow([c["mode"] + 1 if k == "mode" else c.get(k, "") for k in keys])
    return buf.getvalue()


def _contact_figure(res):
    import matplotlib.pyplot as plt
    rows = res.branch_rows
    rpm = np.array([r["speed_rpm"] for r in rows])
    stable = np.array([bool(r["stable"]) for r in rows])
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 6.0))
    for name in rows[0]["contacts"]:
        f = np.array([r["contacts"][name]["f_n_max_N"] for r in rows]) / 1e3
        d = np.array([r["contacts"][name]["delta_max_m"] for r in rows]) * 1e3
        line, = a1.plot(rpm, f, "-", label=name)
        a2.plot(rpm, d, "-", color=line.get_color())
        for ax, y in ((a1, f), (a2, d)):
            ax.plot(rpm[stable], y[stable], "o", color=line.get_color(), ms=4)
            ax.plot(rpm[~stable], y[~stable], "x", color=line.get_color(), ms=5)
    a1.set_ylabel("max normal force [kN]")
    a2.set_ylabel("max penetration δ [mm]")
    a2.axhline(0.0, color="k", lw=0.5)
    a2.set_xlabel("speed [rpm]   (o stable, x unstable)")
    a1.legend(fontsize=8)
    a1.set_title("contact force and depth along the branch (over the period)")
    fig.tight_layout()
    return fig


def _orbit_figure(th, sol, rec):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    name = rec["output"]
    r = output_whirl(th, th.outputs[name])
    last = th.phi >= th.phi[-1] - 2 * np.pi * max(rec["revolutions"] // 2, 1)
    ax.plot(r.real[last] * 1e3, r.imag[last] * 1e3, "-", lw=0.8, label="time marching")
    if sol is not None:
        dofs = th.outputs[name]
        h = sol.q[dofs[0]] + 1j * sol.q[dofs[1]]
        ax.plot(np.append(h.real, h.real[0]) * 1e3, np.append(h.imag, h.imag[0]) * 1e3, "--",
                lw=1.2, label="HBM")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{name} uy [mm]")
    ax.set_ylabel(f"{name} uz [mm]")
    ax.set_title(f"{rec['speed_rpm']:.0f} rpm ({rec['why']})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _spectrum_figure(rec):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 3.5))
    o = np.asarray(rec["spectrum"]["order"])
    m = np.asarray(rec["spectrum"]["magnitude_m"])
    keep = np.abs(o) <= 4.0
    ax.vlines(o[keep], 0.0, m[keep] * 1e3)
    ax.set_xlabel("engine order (negative: backward whirl)")
    ax.set_ylabel(f"|R| {rec['output']} [mm]")
    ax.set_title(f"full spectrum at {rec['speed_rpm']:.0f} rpm: sub-harmonic "
                 f"{rec['subharmonic_percent_of_1eo']:.3g} % of 1 EO")
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------- index.html

_STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
          "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;"
          "padding:2px 8px;text-align:right}th{background:#eee}img{max-width:100%}"
          ".bad{color:#b00;font-weight:bold}.note{background:#ffd;padding:4px}")


def _table(head, rows) -> str:
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                for r in rows)
    return f"<table><tr>{h}</tr>{b}</table>"


def _img(name, alt) -> str:
    return f'<p><img src="{html.escape(name)}" alt="{html.escape(alt)}"></p>'


def index_html(res, figures: dict, saved: list) -> str:
    """The report page (module doc)."""
    m, s = res.model, res.settings
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>windmilling: "
             f"{e(m.name)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>Windmilling analysis: {e(m.name)}</h1>",
             f"<p>{e(m.description or '')}</p>"]
    if res.failed_stage:
        parts.append(f"<p class='bad'>FAILED at stage {e(res.failed_stage)}: "
                     f"{e(res.failure)} — the stages before it are reported below.</p>")
    parts.append("<h2>Model</h2>" + _table(
        ["source", "nodes", "elements", "DOFs", "spools"],
        [[m.source, len(m.nodes), len(m.elements), res.system.n if res.system else "",
          ", ".join(f"{sp.name} x{sp.speed_ratio:g}" for sp in m.spools.values())]]))
    parts.append("<h3>Settings</h3><pre>" + e(json.dumps(s.to_dict(), indent=1)) + "</pre>")
    if res.modes_0 is not None:
        f0 = list(res.modes_0.frequency_hz)
        fw = list(res.modes_windmill.frequency_hz) if res.modes_windmill is not None else []
        parts.append("<h2>Natural frequencies</h2>" + _table(
            ["mode", "standstill [Hz]", f"{s.reference_speed * RPM:.0f} rpm [Hz]"],
            [[k + 1, f"{f0[k]:.4g}", f"{fw[k]:.4g}" if k < len(fw) else ""]
             for k in range(len(f0))]))
    if res.critical_speeds:
        parts.append("<h2>Critical speeds</h2><p><a href='critical_speeds.csv'>"
                     "critical_speeds.csv</a></p>" + _table(
                         ["mode", "spool", "EO of spool", "speed [rpm]", "frequency [Hz]",
                          "whirl"],
                         [[c["mode"] + 1, c["spool"], f"{c['spool_engine_order']:g}",
                           f"{c['speed_rpm']:.1f}", f"{c['frequency_hz']:.4g}", c["whirl"]]
                          for c in res.critical_speeds]))
    for name, title in (("campbell.png", "Campbell diagram"),
                        ("unbalance.png", "Linear unbalance response")):
        if name in figures:
            parts.append(f"<h2>{title}</h2>" + _img(name, title))
    fp = res.first_point
    if fp:
        parts.append("<h2>Harmonic balance</h2><p>Exact condensation onto "
                     f"{fp['n_contact_dofs']} contact DOFs, harmonics k = {fp['harmonics']} of "
                     f"Ω/ν, ν = {fp['nu']}: {fp['n_unknowns']} unknowns. First point at "
                     f"{fp['speed_rpm']:.1f} rpm: ‖R‖∞ = {fp['residual_inf']:.2e} (scaled; "
                     f"tolerance {fp['tol']:g}).</p>" + _table(
                         ["contact", "max δ [mm]", "max f_n [kN]"],
                         [[k, f"{v['delta_max_m'] * 1e3:.4g}", f"{v['f_n_max_N'] / 1e3:.4g}"]
                          for k, v in fp["contacts"].items()]))
    if res.branch_rows:
        outs = list(res.branch_rows[0]["amplitudes_m"])
        parts.append(f"<h2>Nonlinear branch</h2><p>status {e(res.branch.status)}; "
                     f"{len(res.branch_rows)} points, every residual ‖R‖₂ ≤ tol = "
                     f"{res.tol:.3g}; <a href='branch.csv'>branch.csv</a></p>")
        if "branch.png" in figures:
            parts.append(_img("branch.png", "branch"))
        parts.append(_table(["rpm", *[f"{o} [mm]" for o in outs], "stable", "max |μ|",
                             "residual"],
                            [[f"{r['speed_rpm']:.1f}",
                              *[f"{r['amplitudes_m'][o] * 1e3:.4g}" for o in outs],
                              {True: "yes", False: "NO", None: "-"}[r["stable"]],
                              f"{r['spectral_radius']:.4g}", f"{r['residual']:.2e}"]
                             for r in res.branch_rows]))
        if "contact.png" in figures:
            parts.append("<h3>Contact force and depth</h3>" + _img("contact.png", "contact"))
    if res.notes:
        parts.append("<h2>Notes</h2>" + "".join(f"<p class='note'>{e(n)}</p>"
                                                for n in res.notes))
    if res.marching:
        parts.append("<h2>Time-marching checks</h2>" + _table(
            ["rpm", "why", "stable (HBM)", "revolutions", "steps / rev",
             "max |q − q_HBM| / max |q_HBM|, last period (first)",
             "sub-harmonic [% of 1 EO]", "at order", "wall [s]"],
            [[f"{r['speed_rpm']:.1f}", r["why"], r["stable"], r["revolutions"],
              r["steps_per_rev"],
              f"{r['agreement']:.2e} ({(r['agreement_per_period'] or [np.nan])[0]:.2e})",
              f"{r['subharmonic_percent_of_1eo']:.3g}",
              "" if r["subharmonic_order"] is None else f"{r['subharmonic_order']:.3g}",
              f"{r['seconds']:.1f}"] for r in res.marching]))
        parts.append("<p>The agreement is a check of the HBM orbit where the point is stable; "
                     "at an unstable point the marched response departs from the orbit.</p>")
        for r in res.marching:
            parts += [_img(f, f) for f in r.get("files", [])]
    if res.renders:
        parts.append("<h2>Renders</h2>" + "".join(_img(f, f) for f in res.renders))
    parts.append("<h2>Solver statistics</h2>" + _table(
        ["stage", "wall time [s]"], [[k, f"{v:.2f}"] for k, v in res.stage_times.items()]))
    if res.skipped:
        parts.append(f"<p>skipped: {e(', '.join(res.skipped))}</p>")
    parts.append("<h2>Files</h2><ul>" + "".join(
        f"<li><a href='{e(f)}'>{e(f)}</a></li>" for f in saved) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts)
