"""Plots of the linear results (Modes, Campbell, UnbalanceResponse, FRF) and measured-vs-model
FRF overlays; part of :mod:`windmill_fe.viz.plots` (import them from there)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from windmill_fe.viz.plots_base import MEASURED_COLOR, MODEL_COLOR, WHIRL_COLORS, _FALLBACK, _axes, _speed_unit

__all__ = ["campbell", "mode_shapes", "unbalance_response", "frf", "frf_overlay"]


# ============================================================================ Campbell

def campbell(result, *, ax=None, engine_orders=None, critical: bool = True,
             speed_unit: str = "rpm", **kw):
    """Campbell diagram: damped frequency [Hz] of each MAC-tracked mode against speed, coloured
    by whirl sample by sample (forward blue, backward red, none grey); engine-order lines
    f = eΩ/2π dashed and labelled; critical speeds as black circles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    fig, (ax,) = _axes(ax)
    fs, sname = _speed_unit(speed_unit)
    x = np.asarray(result.speeds, float) * fs
    f = np.asarray(result.frequencies)
    whirl = np.asarray(result.whirl)
    for k in range(result.n_modes):
        pts = np.column_stack([x, f[:, k]])
        if len(x) > 1:
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            cols = [WHIRL_COLORS.get(str(w), "0.45") for w in whirl[1:, k]]
            ax.add_collection(LineCollection(segs, colors=cols, linewidths=1.5, **kw))
        ax.scatter(x, f[:, k], s=6, zorder=3,
                   c=[WHIRL_COLORS.get(str(w), "0.45") for w in whirl[:, k]])
    orders = result.engine_orders if engine_orders is None else engine_orders
    top = np.nanmax(f) * 1.1 if f.size and np.isfinite(np.nanmax(f)) else 1.0
    for e in orders:
        fe = e * np.asarray(result.speeds, float) / (2 * np.pi)
        ax.plot(x, fe, "k--", lw=0.8)
        if len(x) and fe[-1] > 0:
            i = np.searchsorted(fe, top) - 1 if fe[-1] > top else len(fe) - 1
            i = max(int(i), 0)
            ax.annotate(f"{e:g}x", (x[i], fe[i]), fontsize="small", xytext=(2, 2),
                        textcoords="offset points")
    crit = result.critical_speeds if critical else []
    if crit:
        ax.plot([c["speed_rad_s"] * fs for c in crit], [c["frequency_hz"] for c in crit], "o",
                mfc="none", mec="k", ms=7, zorder=4)
    if len(x):
        ax.set_xlim(x.min(), x.max() if x.max() > x.min() else x.min() + 1)
    ax.set_ylim(0, top)
    ax.set_xlabel("Speed [rpm]" if sname == "rpm" else f"Speed [{sname}]")
    ax.set_ylabel("Frequency [Hz]")
    ax.set_title("Campbell diagram")
    handles = [Line2D([], [], color=c, label=w) for w, c in WHIRL_COLORS.items()]
    handles.append(Line2D([], [], color="k", ls="--", label="engine order"))
    if crit:
        handles.append(Line2D([], [], color="k", marker="o", mfc="none", ls="",
                              label="critical speed"))
    ax.legend(handles=handles, fontsize="small")
    return fig


# ============================================================================ modes

def mode_shapes(modes, *, ax=None, which: Sequence[int] | None = None, part: str = "real",
                **kw):
    """Mode shapes of a Modes result: uy (solid) and uz (dashed) along x for the modes
    ``which`` (default the first six); further nodes at an x already taken (stator, casing) as
    separate markers. ``part``: 'real', 'imag' or 'abs' of the normalised complex shape."""
    fig, (ax,) = _axes(ax)
    if part not in ("real", "imag", "abs"):
        raise ValueError(f"part must be 'real', 'imag' or 'abs', got {part!r}")
    take = {"real": np.real, "imag": np.imag, "abs": np.abs}[part]
    which = range(min(modes.n_modes, 6)) if which is None else which
    for k in which:
        color = f"C{k % 10}"
        lab = f"{k + 1}: {modes.frequency_hz[k]:.4g} Hz {modes.whirl[k]}"
        for dof, ls in (("uy", "-"), ("uz", "--")):
            x, phi = modes.shape(k, dof)
            if not len(x):
                continue
            first = np.r_[True, np.diff(x) > 0]
            ax.plot(x[first], take(phi[first]), ls, color=color, marker=".", ms=3,
                    label=lab if dof == "uy" else None, **kw)
            if not first.all():
                ax.plot(x[~first], take(phi[~first]), "s" if dof == "uy" else "D",
                        mfc="none", color=color, ms=5, ls="none")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel("x [m]" if modes.node_x is not None else "node")
    ax.set_ylabel(f"normalised displacement ({part}; uy solid, uz dashed)")
    ax.set_title(f"Mode shapes at {modes.speed:.4g} rad/s ({modes.speed * 30 / np.pi:.4g} rpm)")
    if modes.n_modes:
        ax.legend(fontsize="small")
    return fig


# ============================================================================ unbalance response

def unbalance_response(resp, *, ax=None, outputs=None, speed_unit: str = "rpm", **kw):
    """Amplitude (log scale; the orbit's semi-major axis for lateral pairs) [m] and phase of uy
    [deg] against speed. ``ax``: two axes (amplitude, phase), one (amplitude only) or None."""
    fig, axes = _axes(ax, 1 if ax is not None and not isinstance(ax, (list, tuple, np.ndarray))
                      else 2, nrows=2, sharex=True, figsize=(7.0, 6.0))
    a_ax, p_ax = axes[0], axes[-1]
    fs, sname = _speed_unit(speed_unit)
    x = np.asarray(resp.speeds, float) * fs
    names = resp.output_names if outputs is None else outputs
    for i, name in enumerate(names):
        amp = resp.amplitude(name)
        a_ax.semilogy(x, np.where(amp > 0, amp, np.nan), color=f"C{i % 10}", label=str(name),
                      **kw)
        if p_ax is not a_ax:
            k = resp._col(name)
            ph = np.where(np.abs(resp.Y[:, k]) > 0, np.degrees(resp.phase(name)), np.nan)
            p_ax.plot(x, ph, color=f"C{i % 10}", **kw)
    a_ax.set_ylabel("amplitude [m]")
    a_ax.set_title("Unbalance response")
    if len(names):
        a_ax.legend(fontsize="small")
    if p_ax is not a_ax:
        p_ax.set_ylabel("phase of uy [deg]")
        p_ax.set_yticks([-180, -90, 0, 90, 180])
    p_ax.set_xlabel("Speed [rpm]" if sname == "rpm" else f"Speed [{sname}]")
    return fig


# ============================================================================ FRF

_FRF_UNITS = {"receptance": "m/N", "mobility": "m/(N s)", "accelerance": "m/(N s²)"}


def _pair_label(frf, o, i):
    outs, ins = getattr(frf, "outputs", None), getattr(frf, "inputs", None)
    if outs is None or ins is None:
        return f"H[{o}, {i}]"
    return f"{_dof_text(outs[o])} / {_dof_text(ins[i])}"


def _dof_text(d) -> str:
    """'19.uy' for a (node, DOF) label, else the label as text."""
    return f"{d[0]}.{d[1]}" if isinstance(d, (tuple, list)) and len(d) == 2 else str(d)


def _draw_frf(m_ax, p_ax, f, h, *, db, color, label, ls="-", phase_top=180.0, **kw):
    """Magnitude and phase [deg] of one FRF; the phase is wrapped into
    (phase_top − 360, phase_top]."""
    mag = np.abs(h)
    if db:
        with np.errstate(divide="ignore"):
            m_ax.plot(f, 20 * np.log10(mag), ls, color=color, label=label, **kw)
    else:
        m_ax.semilogy(f, np.where(mag > 0, mag, np.nan), ls, color=color, label=label, **kw)
    if p_ax is not None and p_ax is not m_ax:
        ph = np.degrees(np.angle(h))
        ph = np.where(ph > phase_top, ph - 360.0, ph)
        p_ax.plot(f, np.where(mag > 0, ph, np.nan), ls, color=color, **kw)


def frf(result, *, ax=None, db: bool = False, pairs=None, **kw):
    """Magnitude (log scale, or dB re 1 with ``db``) and phase [deg] against frequency [Hz] of
    every (output, input) pair of an FRF (or ``pairs`` of indices). ``ax``: two axes or None."""
    fig, axes = _axes(ax, 1 if ax is not None and not isinstance(ax, (list, tuple, np.ndarray))
                      else 2, nrows=2, sharex=True, figsize=(7.0, 6.0))
    m_ax, p_ax = axes[0], axes[-1]
    f = np.asarray(result.frequencies)
    unit = _FRF_UNITS.get(result.kind, "?")
    if pairs is None:
        pairs = [(o, i) for o in range(result.H.shape[1]) for i in range(result.H.shape[2])]
    for j, (o, i) in enumerate(pairs):
        _draw_frf(m_ax, p_ax, f, result.H[:, o, i], db=db, color=f"C{j % 10}",
                  label=_pair_label(result, o, i), **kw)
    m_ax.set_ylabel(f"|H| [dB re 1 {unit}]" if db else f"|H| [{unit}]")
    m_ax.set_title(f"FRF ({result.kind}, {getattr(result, 'method', '')}) at "
                   f"{getattr(result, 'speed', 0.0):.4g} rad/s")
    if pairs:
        m_ax.legend(fontsize="small")
    if p_ax is not m_ax:
        p_ax.set_ylabel("phase [deg]")
        p_ax.set_yticks([-180, -90, 0, 90, 180])
    p_ax.set_xlabel("Frequency [Hz]")
    return fig


def _as_frf_list(x, default_label):
    """[(label, frf)] from one FRF-like object, a sequence or a dict {label: FRF}."""
    if isinstance(x, dict):
        return [(str(k), v) for k, v in x.items()]
    if isinstance(x, (list, tuple)):
        return [(f"{default_label} {i + 1}" if len(x) > 1 else default_label, v)
                for i, v in enumerate(x)]
    return [(default_label, x)]


def _check_frf(obj, what):
    for attr in ("frequencies", "H", "kind"):
        if not hasattr(obj, attr):
            raise TypeError(f"frf_overlay(): {what} has no {attr!r} (expected an FRF-like "
                            f"object with frequencies [Hz], H[f, out, in] and kind)")
    H = np.asarray(obj.H)
    if H.ndim != 3 or H.shape[0] != np.asarray(obj.frequencies).size:
        raise ValueError(f"frf_overlay(): {what}: H must be (n_frequencies, n_out, n_in) with "
                         f"n_frequencies = {np.asarray(obj.frequencies).size}, got {H.shape}")


def _match_pair(ref, other, o, i, what):
    """Indices in ``other`` of the (output, input) pair (o, i) of ``ref``: by label when both
    carry labels, else the same indices."""
    lo, li = getattr(ref, "outputs", None), getattr(ref, "inputs", None)
    oo, oi = getattr(other, "outputs", None), getattr(other, "inputs", None)
    if lo is not None and li is not None and oo is not None and oi is not None:
        key = lambda d: tuple(d) if isinstance(d, (list, tuple)) else d  # noqa: E731
        oo_k, oi_k = [key(d) for d in oo], [key(d) for d in oi]
        if key(lo[o]) in oo_k and key(li[i]) in oi_k:
            return oo_k.index(key(lo[o])), oi_k.index(key(li[i]))
        raise ValueError(f"frf_overlay(): {what} has no pair {lo[o]} / {li[i]} (outputs "
                         f"{list(oo)}, inputs {list(oi)})")
    H = np.asarray(other.H)
    if o >= H.shape[1] or i >= H.shape[2]:
        raise ValueError(f"frf_overlay(): {what} has no pair ({o}, {i}); H is {H.shape}")
    return o, i


def frf_overlay(measured, model, *, pairs=None, ax=None, db: bool = False, colors=None, **kw):
    """Measured against model FRFs, magnitude (top row) and phase (bottom row), one column per
    (output, input) pair (seed Figs 7.1, 7.3, 7.5, 7.6: measured green, model blue).

    ``measured``, ``model``: FRF-like objects (``frequencies`` [Hz], ``H[f, out, in]``,
    ``kind``; e.g. :class:`windmill_fe.results.FRF` or the measured FRFs of
    windmill_fe.updating), or sequences / dicts {label: FRF} of them (several models, e.g.
    before and after updating). Phases are shown in (−270°, 90°], so that the −180° of a
    lightly damped receptance does not flicker between ±180° with noise. ``pairs``: (out, in)
    indices into the first measured FRF
    (default all, at most 6); the other FRFs' pairs are matched by their (node, DOF) labels
    when both have them, else by index. A model of another kind is converted with its ``to``
    method (receptance / mobility / accelerance)."""
    curves = _as_frf_list(measured, "measured") + _as_frf_list(model, "model")
    for lab, obj in curves:
        _check_frf(obj, lab)
    ref = curves[0][1]
    kind = ref.kind
    conv = []
    for lab, obj in curves:
        if obj.kind != kind:
            if not hasattr(obj, "to"):
                raise ValueError(f"frf_overlay(): {lab} is a {obj.kind} FRF, the measured one a "
                                 f"{kind}, and it cannot be converted")
            obj = obj.to(kind)
        conv.append((lab, obj))
    H0 = np.asarray(ref.H)
    if pairs is None:
        pairs = [(o, i) for o in range(H0.shape[1]) for i in range(H0.shape[2])][:6]
    pairs = [tuple(int(v) for v in p) for p in pairs]
    n = len(pairs)
    if n == 0:
        raise ValueError("frf_overlay(): no (output, input) pairs to plot")
    if ax is None:
        from windmill_fe.viz.plots_base import figure
        fig, axs = figure(2, n, sharex="col", figsize=(min(4.5 * n, 16.0), 6.0))
    else:
        fig, flat = _axes(ax, 2 * n)
        axs = np.array(flat[:2 * n], dtype=object).reshape(2, n)
    n_meas = len(_as_frf_list(measured, "measured"))
    for c, (o, i) in enumerate(pairs):
        m_ax, p_ax = axs[0, c], axs[1, c]
        for j, (lab, obj) in enumerate(conv):
            oo, ii = (o, i) if j == 0 else _match_pair(ref, obj, o, i, lab)
            if colors is not None:
                col = colors[j % len(colors)]
            elif j < n_meas:
                col = MEASURED_COLOR if j == 0 else _FALLBACK[(j + 2) % len(_FALLBACK)]
            else:
                col = MODEL_COLOR if j == n_meas else _FALLBACK[(j + 1) % len(_FALLBACK)]
            _draw_frf(m_ax, p_ax, np.asarray(obj.frequencies, float), np.asarray(obj.H)[:, oo, ii],
                      db=db, color=col, label=lab if c == 0 else None,
                      ls="-" if j < n_meas else "--", phase_top=90.0, **kw)
        unit = _FRF_UNITS.get(kind, "?")
        m_ax.set_title(_pair_label(ref, o, i), fontsize="medium")
        m_ax.set_ylabel(f"|H| [dB re 1 {unit}]" if db else f"|H| [{unit}]")
        p_ax.set_ylabel("phase [deg]")
        p_ax.set_yticks([-270, -180, -90, 0, 90])
        p_ax.set_xlabel("Frequency [Hz]")
    axs[0, 0].legend(fontsize="small")
    return fig
