"""Plots of quasi-periodic responses (:class:`~windmill_fe.results.torus.TorusSolution`,
:class:`~windmill_fe.results.torus.TorusBranch`): the Poincaré section θ₁ = 0 over the torus's
trajectory, the spectrum lines, and a torus branch's amplitude and ω₂/Ω against λ. Same
conventions as :mod:`windmill_fe.viz.plots` (Agg figure, returned; ``ax`` to draw into)."""
from __future__ import annotations

import numpy as np

from windmill_fe.viz.plots_base import body_color, figure

__all__ = ["torus_poincare", "torus_spectrum", "torus_branch"]


def _names(result, outputs):
    names = list(result.outputs) if outputs is None else list(outputs)
    unknown = [n for n in names if n not in result.outputs]
    if unknown:
        raise ValueError(f"unknown output(s) {unknown}; the result has {list(result.outputs)}")
    return names


def _target(ax, n):
    if ax is not None:
        axes = list(np.ravel(np.asarray(ax, dtype=object))) if isinstance(
            ax, (list, tuple, np.ndarray)) else [ax]
        return axes[0].figure, (axes * n)[:n]
    fig, axs = figure(1, n)
    return fig, list(axs.ravel())


def torus_poincare(torus, outputs=None, *, ax=None, n: int = 512, orbit: bool = True):
    """Per (uy, uz) output: the Poincaré section θ₁ = 0 of the torus (an invariant circle,
    dots) over one forcing period's orbit θ₁ ∈ [0, 2π) at θ₂ = 0 (thin line); a single-DOF
    output: q against its θ₂-derivative section."""
    names = _names(torus, outputs)
    fig, axes = _target(ax, len(names))
    sec = torus.poincare(n)
    kmax = np.abs(np.asarray(torus.pairs)).reshape(-1, 2).max(axis=0, initial=0)
    q = (torus.sample(max(n, 2 * int(kmax[0]) + 2), 2 * int(kmax[1]) + 2)[:, :, 0]
         if orbit else None)      # the orbit θ₁ ∈ [0, 2π) at θ₂ = 0
    for i, (name, a) in enumerate(zip(names, axes)):
        idx = torus.outputs[name]
        c = body_color(name, i)
        if len(idx) == 2:
            if orbit:
                a.plot(q[idx[0]], q[idx[1]], "-", lw=0.6, color=c, alpha=0.5, label="orbit")
            a.plot(sec[idx[0]], sec[idx[1]], ".", ms=2, color=c, label="section θ₁ = 0")
            a.set_xlabel(f"{name} uy")
            a.set_ylabel(f"{name} uz")
            a.set_aspect("equal", adjustable="datalim")
        else:
            a.plot(np.linspace(0, 360, n, endpoint=False), sec[idx[0]], ".", ms=2, color=c)
            a.set_xlabel("θ₂ [deg]")
            a.set_ylabel(f"{name} at θ₁ = 0")
        a.set_title(f"{name}: ω₂/Ω = {torus.rotation_number:.6g}")
        a.legend(loc="best", fontsize="small")
    return fig


def torus_spectrum(torus, outputs=None, *, ax=None, n_lines: int = 40,
                   dynamic_range: float = 1e-8):
    """Per output: the spectrum lines (frequency [rad/s], amplitude) of the torus as stems
    (full spectrum of r = uy + i uz for a radial output: backward whirl at negative
    frequency), the ``n_lines`` strongest above ``dynamic_range`` × the largest."""
    names = _names(torus, outputs)
    fig, axes = _target(ax, len(names))
    for i, (name, a) in enumerate(zip(names, axes)):
        f, amp = torus.spectrum(name)
        keep = amp > dynamic_range * (amp.max() if amp.size else 0)
        f, amp = f[keep][:n_lines], amp[keep][:n_lines]
        a.vlines(f, 0, amp, color=body_color(name, i))
        a.plot(f, amp, "o", ms=3, color=body_color(name, i))
        a.set_yscale("log")
        a.set_xlabel("frequency [rad/s]")
        a.set_ylabel(f"{name} amplitude")
        a.set_title(f"{name}: Ω = {torus.speed:.6g} rad/s, ω₂ = {torus.omega2:.6g} rad/s")
    return fig


def torus_branch(branch, outputs=None, *, ax=None):
    """A torus branch: the largest amplitude of each output over the torus, and ω₂/Ω,
    against the parameter λ (two stacked axes)."""
    names = list(branch.output_names) if outputs is None else list(outputs)
    if ax is not None:
        axes = list(np.ravel(np.asarray(ax, dtype=object)))
        if len(axes) < 2:
            raise ValueError("a torus branch plot needs 2 axes")
        fig = axes[0].figure
    else:
        fig, axs = figure(2, 1, sharex=True)
        axes = list(axs.ravel())
    lam = np.asarray(branch.parameters, float)
    for i, name in enumerate(names):
        j = list(branch.output_names).index(name)
        axes[0].plot(lam, branch.amplitudes[:, j], ".-", color=body_color(name, i), label=name)
    axes[0].set_ylabel("max amplitude over the torus")
    axes[0].legend(loc="best", fontsize="small")
    axes[1].plot(lam, branch.rotation_numbers, ".-", color="0.3")
    axes[1].set_ylabel("ω₂/Ω [-]")
    axes[1].set_xlabel(branch.parameter_name)
    return fig
