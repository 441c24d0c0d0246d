"""Correlation and updating report: MAC matrix plot, FRF overlay, paired-mode table, files.

Plots draw on an Agg canvas (no pyplot) and return the matplotlib Figure. The FRF overlay is
:func:`windmill_fe.viz.plots.frf_overlay` (measured green, model blue, as the seed's Figures
7.1-7.6).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from windmill_fe.io.atomic import save_figure, write_text

from windmill_fe.updating.correlation import frac


def _figure(figsize=(5.5, 4.5)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot(1, 1, 1)


def mac_plot(mac, *, f_measured=None, f_model=None, ax=None, title="MAC"):
    """The MAC matrix (measured modes down, model modes across) with its values printed."""
    M = np.asarray(mac, float)
    if ax is None:
        fig, ax = _figure()
    else:
        fig = ax.figure
    im = ax.imshow(M, vmin=0.0, vmax=1.0, cmap="viridis", origin="upper")
    for (i, j), v in np.ndenumerate(M):
        ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize="x-small",
                color="k" if v > 0.5 else "w")
    lab = lambda f, k: f"{k + 1}\n{f[k]:.4g} Hz" if f is not None else str(k + 1)  # noqa: E731
    ax.set_yticks(range(M.shape[0]), [lab(f_measured, k) for k in range(M.shape[0])],
                  fontsize="x-small")
    ax.set_xticks(range(M.shape[1]), [lab(f_model, k) for k in range(M.shape[1])],
                  fontsize="x-small")
    ax.set_ylabel("measured mode")
    ax.set_xlabel("model mode")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


def frf_overlay(measured, model, **kw):
    """Measured vs model FRFs (``model`` one FRF or {label: FRF})."""
    from windmill_fe.viz.plots import frf_overlay as _overlay
    return _overlay(measured, model, **kw)


def paired_table(result) -> str:
    """The parameter and paired-mode tables of an :class:`~.update.UpdateResult` (markdown)."""
    return result.table()


def write_report(result, out_dir, *, measured_frf=None, model_frfs=None, estimate=None,
                 mac_after=None, f_model=None, title="Model updating") -> dict:
    """Write ``report.md`` (tables, FRAC), ``mac.png`` (with ``mac_after``: measured modes
    against the updated model's at frequencies ``f_model``), ``auto_mac.png`` (the measured
    shapes of ``estimate``, with two or more DOFs), ``frf_overlay.png`` (with FRFs),
    ``stabilization.png`` (with an extraction ``estimate``), ``updated_model.yaml`` and
    ``update_result.npz`` into ``out_dir``; returns {what: path}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    lines = [f"# {title}", "", f"objective: {result.objective}; "
             f"{'converged' if result.success else 'NOT converged'} ({result.message}); "
             f"{result.nfev} evaluations; cost {result.cost:.6g}; residual sigma "
             f"{result.sigma:.3g}", "", result.table(), ""]
    written = getattr(result, "damping_written", "")
    if written == "modal":
        lines += ["Measured modal damping written to the updated model's modal_damping: (one "
                  "ratio per paired mode at its model frequency; the beams' Rayleigh alpha, "
                  "beta set to 0).", ""]
    elif written == "rayleigh" and result.rayleigh:
        lines += [f"Measured modal damping written as Rayleigh damping: alpha = "
                  f"{result.rayleigh[0]:.5g} 1/s, beta = {result.rayleigh[1]:.5g} s.", ""]
    if mac_after is not None:
        fig = mac_plot(mac_after, f_measured=result.f_measured, f_model=f_model,
                       title="MAC measured vs updated model")
        files["mac"] = out / "mac.png"
        save_figure(fig, files["mac"], dpi=110)
    shapes = getattr(estimate, "shapes", None)
    if shapes is not None and np.ndim(shapes) == 2 and np.shape(shapes)[0] >= 2:
        from windmill_fe.updating.correlation import auto_mac
        fig = mac_plot(auto_mac(shapes), f_measured=result.f_measured,
                       f_model=result.f_measured, title="auto-MAC of the measured shapes")
        fig.axes[0].set_xlabel("measured mode")
        files["auto_mac"] = out / "auto_mac.png"
        save_figure(fig, files["auto_mac"], dpi=110)
    if measured_frf is not None and model_frfs:
        fig = frf_overlay(measured_frf, model_frfs)
        files["frf_overlay"] = out / "frf_overlay.png"
        save_figure(fig, files["frf_overlay"], dpi=110)
        lines += ["| FRF | " + " | ".join(f"FRAC {k}" for k in model_frfs) + " |",
                  "|---|" + "---|" * len(model_frfs)]
        Hm = np.asarray(measured_frf.H)
        fr = {k: frac(Hm, np.asarray(v.H)) for k, v in model_frfs.items()}
        for o, ol in enumerate(measured_frf.outputs):
            for i, il in enumerate(measured_frf.inputs):
                lines.append(f"| {ol[0]}.{ol[1]} / {il[0]}.{il[1]} | "
                             + " | ".join(f"{fr[k][o, i]:.4f}" for k in model_frfs) + " |")
        lines.append("")
    if estimate is not None and hasattr(estimate, "plot"):
        fig = estimate.plot()
        files["stabilization"] = out / "stabilization.png"
        save_figure(fig, files["stabilization"], dpi=110)
    if result.model_yaml:
        files["model"] = result.write_model(out / "updated_model.yaml")
    files["result"] = result.save(out / "update_result.npz")
    lines += ["Files: " + ", ".join(p.name for p in files.values()), ""]
    files["report"] = out / "report.md"
    write_text(files["report"], "\n".join(lines))
    return files


__all__ = ["mac_plot", "frf_overlay", "paired_table", "write_report"]
