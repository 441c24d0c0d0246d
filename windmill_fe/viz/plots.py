"""Engineering plots of windmill_fe results (matplotlib object API on an Agg canvas, headless).

Every function takes result objects, draws into ``ax`` when given (one axes or a sequence) or
into a new :class:`matplotlib.figure.Figure` with its own Agg canvas (no ``pyplot``, no window,
no global state), and returns the Figure. Units are SI unless a ``*_unit`` argument says
otherwise (``speed_unit`` 'rad/s' | 'rpm' | 'Hz'; ``length_unit`` 'm' | 'mm' | 'um'), and every
axis label carries its unit. Colours follow the seed (von Groll, chapters 4–7): rotor blue,
stator green, contact red, unbalance black; measured data green, model predictions blue
(Fig. 7.1).

Plots: :func:`envelope` (response vs speed from a Branch — stable '+', unstable 'o', folds —,
a TimeHistory sweep's per-revolution envelopes, an UnbalanceResponse; gap line),
:func:`campbell`, :func:`orbits` (1/rev strobe dots), :func:`spectrum` (full spectrum in dB
with an EO grid; negative frequencies = backward whirl), :func:`waterfall` (Z-mod over speed),
:func:`compass` (force phasors, seed Figs 4.11–4.16), :func:`contact_depth` (penetration),
:func:`frf_overlay` (measured vs model), :func:`mode_shapes`, :func:`unbalance_response`,
:func:`frf`, :func:`time_series`, :func:`multipliers` (tori: :mod:`.plots_torus`); :func:`plot`
picks one by kind. Spectra, strobes and waterfalls come from :mod:`windmill_fe.post.signals`."""
from __future__ import annotations

import numpy as np

from windmill_fe.viz.plots_base import (  # noqa: F401 (colours re-exported for callers)
    CONTACT_COLOR, MEASURED_COLOR, MODEL_COLOR, ROTOR_COLOR, STATOR_COLOR, UNBALANCE_COLOR,
    WHIRL_COLORS, _FALLBACK, _LINESTYLES, _axes, _contact_gap, _drop_unused, _grid, _legend,
    _length_unit, _lighter, _radial_outputs, _speed_unit, _type, body_color, figure)
from windmill_fe.viz.plots_linear import campbell, frf, frf_overlay, mode_shapes, unbalance_response
from windmill_fe.viz.plots_torus import torus_branch, torus_poincare, torus_spectrum  # noqa: F401

__all__ = ["figure", "envelope", "campbell", "orbits", "spectrum", "waterfall", "compass",
           "contact_depth", "frf_overlay", "mode_shapes", "unbalance_response", "frf",
           "time_series", "multipliers", "plot", "kinds_for", "body_color",
           "ROTOR_COLOR", "STATOR_COLOR", "CONTACT_COLOR", "UNBALANCE_COLOR",
           "MEASURED_COLOR", "MODEL_COLOR"]


# ============================================================================ envelope

def envelope(source, outputs=None, *, ax=None, gap=None, labels=None, problem=None,
             speed_unit: str = "rad/s", length_unit: str = "m", markers: bool = True,
             title: str | None = None, **kw):
    """Response envelope against speed (seed Figs 4.5–4.10, 4.21, 4.41).

    ``source``: a Branch (max radial amplitude per point against λ, each arc its own line;
    stable '+', unstable 'o' hollow, folds black diamonds, branch points squares), a
    TimeHistory sweep (max radial amplitude per revolution against the revolution's mean
    speed), an UnbalanceResponse (orbit semi-major axis, dashed: the linear reference), or a
    sequence of these (e.g. run-up
    and run-down; line styles cycle, ``labels`` name them). ``outputs``: names (default all).
    The gap is a dashed line at the clearance h (``gap``, else the Branch's, else from
    ``problem``); with ``problem`` a TimeHistory also shows its per-revolution maximum contact
    penetration (red, seed Figs 4.8–4.10). Amplitude [length_unit] vs speed [speed_unit]
    (a Branch in a non-speed parameter is plotted against that parameter)."""
    from windmill_fe.results import UnbalanceResponse
    from windmill_fe.results.periodic import Branch
    from windmill_fe.results.time import TimeHistory
    srcs = list(source) if isinstance(source, (list, tuple)) else [source]
    if labels is not None and len(labels) != len(srcs):
        raise ValueError(f"{len(labels)} labels for {len(srcs)} sources")
    fig, (ax,) = _axes(ax)
    fs, sname = _speed_unit(speed_unit)
    fl, lname = _length_unit(length_unit)
    xlabel = f"speed [{sname}]"
    for j, src in enumerate(srcs):
        ls = _LINESTYLES[j % len(_LINESTYLES)]
        tag = labels[j] if labels is not None else (None if len(srcs) == 1 else f"#{j + 1}")

        def lab(name):
            return name if tag is None else f"{name} ({tag})"
        if isinstance(src, Branch):
            names = src.output_names if outputs is None else (
                [outputs] if isinstance(outputs, str) else list(outputs))
            if src.parameter_name == "speed":
                x = np.asarray(src.speeds, float) * fs
            else:
                x = np.asarray(src.parameters, float)
                xlabel = src.parameter_name
            for i, name in enumerate(names):
                if name not in src.output_names:
                    raise ValueError(f"no output {name!r} in the branch; it has "
                                     f"{', '.join(src.output_names)}")
                c = body_color(name, i)
                a = src.amplitude(name) * fl
                for k, sl in enumerate(src.arc_slices()):   # each arc its own line
                    ax.plot(x[sl], a[sl], ls, color=c, lw=0.8, zorder=1,
                            label=lab(name) if k == 0 and not (
                                markers and src.stability_known) else None)
                if markers and src.stability_known:
                    st = np.asarray(src.stable, bool)
                    ax.plot(x[st], a[st], "+", color=c, ms=6, ls="none", zorder=2,
                            label=lab(f"{name} stable"), **kw)
                    ax.plot(x[~st], a[~st], "o", mfc="none", color=c, ms=4.5, ls="none",
                            zorder=2, label=lab(f"{name} unstable"), **kw)
                for kind, mk, what in (("fold", "D", "fold"), ("branch_point", "s",
                                                               "branch point")):
                    evs = src.events_of(kind)
                    if not evs:
                        continue
                    xs = np.array([e["parameter"] for e in evs], float)
                    if src.parameter_name == "speed":
                        xs = xs * fs
                    ys = []
                    for e in evs:
                        v = (e.get("amplitudes") or {}).get(name)
                        if v is None:
                            k = min(max(int(e.get("index", 1)), 1), src.n_points - 1)
                            v = 0.5 * (src.amplitude(name)[k - 1] + src.amplitude(name)[k])
                        ys.append(v * fl)
                    ax.plot(xs, ys, mk, color="k", mfc="none", ms=8, ls="none",
                            label=what if i == 0 and j == 0 else None)
            if gap is None and src.gap is not None:
                gap = src.gap
        elif isinstance(src, TimeHistory):
            names = src.env_names if outputs is None else (
                [outputs] if isinstance(outputs, str) else list(outputs))
            missing = [n for n in names if n not in src.env_names]
            if missing:
                raise ValueError(f"no envelope of {missing} in the TimeHistory; it has "
                                 f"{', '.join(src.env_names) or 'none'}")
            for i, name in enumerate(names):
                s, a = src.envelope(name)
                ax.plot(np.asarray(s) * fs, np.asarray(a) * fl, ls, color=body_color(name, i),
                        marker="." if markers else None, ms=2, lw=1.0, label=lab(name), **kw)
            if problem is not None:
                sp, dmax = _depth_per_revolution(src, problem)
                ax.plot(sp * fs, np.maximum(dmax, 0.0) * fl, ls, color=CONTACT_COLOR, lw=1.0,
                        label=lab("contact penetration"))
        elif isinstance(src, UnbalanceResponse):
            names = src.output_names if outputs is None else [
                n for n in ([outputs] if isinstance(outputs, str) else list(outputs))
                if n in src.output_names]   # an overlay may name outputs it lacks
            for i, name in enumerate(names):
                ax.plot(np.asarray(src.speeds) * fs, src.amplitude(name) * fl, "--",
                        color=body_color(name, i), lw=1.0, label=lab(f"{name} linear"), **kw)
        else:
            raise TypeError(f"envelope() takes a Branch, TimeHistory or UnbalanceResponse "
                            f"(or a list of them), not {_type(src)}")
    if gap is None and problem is not None:
        gap = _contact_gap(problem)
    if gap is not None:
        ax.axhline(gap * fl, ls="--", color="0.35", lw=0.8, label=f"gap h = {gap * fl:.4g} {lname}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"max radial amplitude [{lname}]")
    ax.set_ylim(bottom=0)
    ax.set_title(title if title is not None else "Response envelope")
    _legend(ax)
    return fig


# ============================================================================ orbits

def _periodic_at(sol, t):
    """q (n, len(t)) of a PeriodicSolution at times t: from its harmonics when it has them,
    else by periodic linear interpolation of its samples."""
    t = np.asarray(t, float)
    if sol.harmonics is not None and sol.frequencies is not None:
        E = np.exp(1j * np.outer(np.asarray(sol.frequencies, float), t))
        return (np.asarray(sol.harmonics) @ E).real
    T = sol.period
    ts = np.asarray(sol.t, float)
    return np.stack([np.interp(np.mod(t - ts[0], T) + ts[0], ts, row, period=T)
                     for row in np.asarray(sol.q)])


def _orbit_data(res, name, revolutions):
    """(y, z, strobe_y, strobe_z, speed) of one radial output."""
    from windmill_fe.results.periodic import PeriodicSolution
    from windmill_fe.results.time import TimeHistory
    if isinstance(res, TimeHistory):
        rows = res.rows(name)
        phi = np.asarray(res.phi, float)
        n_rev = 20 if revolutions is None else float(revolutions)
        sel = phi >= phi[-1] - 2 * np.pi * n_rev - 1e-12
        y, z = res.q[rows[0], sel], res.q[rows[1], sel]
        from windmill_fe.post import signals as signal
        t = np.asarray(res.t, float)[sel]
        _, pts = signal.strobe(t, phi[sel], y + 1j * z)
        return y, z, pts.real, pts.imag, float(np.mean(res.omega[sel]))
    if isinstance(res, PeriodicSolution):
        idx = res.outputs[name]
        T = res.period
        tt = np.linspace(0.0, T, max(4 * len(res.t), 257)) + (res.t[0] if len(res.t) else 0.0)
        q = _periodic_at(res, tt)
        ts = (res.t[0] if len(res.t) else 0.0) + 2 * np.pi * np.arange(res.nu) / res.speed
        qs = _periodic_at(res, ts)
        return q[idx[0]], q[idx[1]], qs[idx[0]], qs[idx[1]], float(res.speed)
    raise TypeError(f"orbits() takes a TimeHistory or PeriodicSolution (or a list of them), "
                    f"not {_type(res)}")


def orbits(result, outputs=None, *, ax=None, revolutions=None, strobe: bool = True, gap=None,
           length_unit: str = "m", speed_unit: str = "rad/s", ncols: int | None = None,
           titles=None, **kw):
    """Orbits uz vs uy of the radial outputs (rotor blue, stator green) with the 1/rev strobe
    (lighter dots where the spool angle passes 0 mod 2π: a ν-periodic orbit shows ν dots).

    ``result``: a TimeHistory (the last ``revolutions`` revolutions, default 20), a
    PeriodicSolution (one period, from its harmonics), or a sequence of these — one panel each
    (e.g. orbits at several speeds, seed Figs 6.2, 6.6). ``gap``: draw the clearance circle
    |r| = h (dotted) around the origin."""
    items = list(result) if isinstance(result, (list, tuple)) else [result]
    if not items:
        raise ValueError("orbits(): no results to plot")
    nr, nc = _grid(len(items), ncols)
    fig, axes = _axes(ax, len(items), nrows=nr, ncols=nc,
                      figsize=(min(4.0 * nc, 14.0), 3.8 * nr) if len(items) > 1 else (5.5, 5.0))
    if ax is None:
        axes = _drop_unused(fig, axes, len(items))
    fl, lname = _length_unit(length_unit)
    fs, sname = _speed_unit(speed_unit)
    for j, (res, a) in enumerate(zip(items, axes)):
        names = _radial_outputs(res.outputs, outputs)
        if not names:
            raise ValueError(f"{_type(res)} has no radial (uy, uz) output to draw an orbit of")
        speed = np.nan
        for i, name in enumerate(names):
            y, z, sy, sz, speed = _orbit_data(res, name, revolutions)
            c = body_color(name, i)
            a.plot(y * fl, z * fl, color=c, lw=0.9, label=name, **kw)
            if strobe and len(sy):
                a.plot(sy * fl, sz * fl, "o", ls="none", ms=3.5, mfc=_lighter(c), mec=c,
                       mew=0.5, zorder=3, label=f"{name} 1/rev" if i == 0 else None)
        if gap is not None:
            th = np.linspace(0, 2 * np.pi, 181)
            a.plot(gap * fl * np.cos(th), gap * fl * np.sin(th), ":", color="0.4", lw=0.8,
                   label="clearance")
        a.set_aspect("equal", adjustable="datalim")
        a.set_xlabel(f"uy [{lname}]")
        a.set_ylabel(f"uz [{lname}]")
        a.set_title(titles[j] if titles is not None else
                    f"Ω = {speed * fs:.4g} {sname}")
        a.axhline(0, color="0.85", lw=0.5, zorder=0)
        a.axvline(0, color="0.85", lw=0.5, zorder=0)
        if j == 0:
            _legend(a)
    return fig


# ============================================================================ spectra

def _spectrum_of(res, name, revolutions=None):
    """(FullSpectrum, speed [rad/s]) of one radial output of a constant-speed TimeHistory
    (trimmed to an integer number of revolutions, no window) or of a PeriodicSolution (its
    period sampled from the harmonics: exact lines at kΩ/ν)."""
    from windmill_fe.post import signals as signal
    from windmill_fe.results.periodic import PeriodicSolution
    from windmill_fe.results.time import TimeHistory
    if isinstance(res, TimeHistory):
        t, phi, r = signal.record_of(res, name)
        if revolutions is not None:
            sel = phi >= phi[-1] - 2 * np.pi * float(revolutions) - 1e-9
            t, phi, r = t[sel], phi[sel], r[sel]
        om = np.asarray(res.omega, float)
        speed = float(np.mean(om))
        if np.ptp(om) > 1e-6 * max(abs(speed), 1e-300):
            raise ValueError("spectrum(): the TimeHistory's speed varies (a sweep): use "
                             "waterfall(), or integrate a constant-speed record")
        tt, rr = signal.trim_to_revolutions(t, phi, r)
        return signal.full_spectrum(rr, float(np.mean(np.diff(tt))), speed_hz=speed / (2 * np.pi),
                                    t0=float(tt[0])), speed
    if isinstance(res, PeriodicSolution):
        idx = res.outputs[name]
        if len(idx) != 2:
            raise ValueError(f"output {name!r} is not a radial (uy, uz) pair")
        n = max(len(res.t), 64)
        t = np.arange(n) * (res.period / n)
        q = _periodic_at(res, t)
        return signal.full_spectrum(q[idx[0]] + 1j * q[idx[1]], res.period / n,
                                    speed_hz=abs(res.speed) / (2 * np.pi)), float(res.speed)
    raise TypeError(f"spectrum() takes a FullSpectrum, TimeHistory or PeriodicSolution, not "
                    f"{_type(res)}")


def _draw_spectrum(ax, spec, speed_hz, *, grid, db_ref, dynamic_range, fmax, max_order, color,
                   label, stems):
    f = np.asarray(spec.frequency_hz, float)
    db = np.asarray(spec.db(db_ref), float)
    top = np.nanmax(db[np.isfinite(db)]) if np.any(np.isfinite(db)) else 0.0
    floor = top - float(dynamic_range)
    db = np.where(np.isfinite(db), np.maximum(db, floor), floor)
    if fmax is None:   # the band of the lines within the dynamic range, plus a margin,
        seen = np.abs(f[db > floor + 0.05 * dynamic_range])   # at most ±max_order EO
        fmax = float(seen.max()) * 1.15 if seen.size and seen.max() > 0 else float(
            np.abs(f).max())
        if speed_hz:
            fmax = min(max(fmax, 1.5 * abs(speed_hz)), max_order * abs(speed_hz))
    keep = np.abs(f) <= fmax
    f, db = f[keep], db[keep]
    sparse = stems if stems is not None else f.size <= 129
    if sparse:
        big = db > floor
        ax.vlines(f[big], floor, db[big], color=color, lw=1.2)
        ax.plot(f[big], db[big], "o", color=color, ms=3, ls="none", label=label)
    else:
        ax.plot(f, db, color=color, lw=0.8, label=label)
    if grid and speed_hz:
        step = float(grid) * abs(speed_hz)
        step *= max(1, int(np.ceil(2 * fmax / step / 80)))   # at most ~80 grid lines
        k = np.arange(-np.floor(fmax / step), np.floor(fmax / step) + 1)
        for v in k * step:
            ax.axvline(v, ls=":", color="0.6" if v else "0.3", lw=0.6, zorder=0)
    ax.set_xlim(-fmax, fmax)
    ax.set_ylim(floor, top + 0.05 * dynamic_range)
    return f


def spectrum(source, outputs=None, *, ax=None, speed=None, grid: float = 1.0, db_ref=None,
             dynamic_range: float = 100.0, fmax=None, max_order: float = 8.5, revolutions=None,
             stems=None, length_unit: str = "m"):
    """Full spectrum of the whirl r = uy + i uz in dB (seed 5.4, Figs 6.3, 6.7, 7.8): positive
    frequencies forward whirl, negative backward; dotted grid at multiples of ``grid`` engine
    orders (1: EO grid, 0.5: ½ EO grid).

    ``source``: a FullSpectrum (``speed`` [rad/s] needed for the grid), a TimeHistory at
    constant speed (trimmed to an integer number of revolutions — the last ``revolutions`` if
    given —, no window), a PeriodicSolution, or a sequence of these (one row each). One row
    per radial output (rotor blue, stator green). ``db_ref``: reference amplitude (default 1 in
    ``length_unit``); ``dynamic_range`` [dB] below the peak is shown; ``fmax`` [Hz] limits
    |f| (default: the band of the lines within the dynamic range, at most ±``max_order``
    EO). Lines are drawn as stems for sparse spectra (periodic solutions) and as a curve for
    long records (``stems`` forces either)."""
    fl, lname = _length_unit(length_unit)
    items = list(source) if isinstance(source, (list, tuple)) else [source]
    rows = []   # (spectrum, speed_hz, name, color, title)
    for res in items:
        if hasattr(res, "frequency_hz") and hasattr(res, "amplitude") and hasattr(res, "db"):
            shz = float(speed) / (2 * np.pi) if speed is not None else getattr(res, "speed_hz",
                                                                               None)
            rows.append((res, shz, "r", ROTOR_COLOR, "full spectrum" + (
                f", Ω = {2 * np.pi * shz:.4g} rad/s ({shz:.4g} Hz)" if shz else "")))
            continue
        names = _radial_outputs(res.outputs, outputs)
        if not names:
            raise ValueError(f"{_type(res)} has no radial (uy, uz) output")
        for i, name in enumerate(names):
            spec, w = _spectrum_of(res, name, revolutions)
            rows.append((spec, w / (2 * np.pi), name, body_color(name, i),
                         f"{name}, Ω = {w:.4g} rad/s ({w / (2 * np.pi):.4g} Hz)"))
    fig, axes = _axes(ax, len(rows), nrows=len(rows), sharex=False,
                      figsize=(7.0, min(2.8 * len(rows) + 0.8, 10.0)))
    ref = (1.0 / fl) if db_ref is None else float(db_ref)
    for a, (spec, shz, name, color, title) in zip(axes, rows):
        _draw_spectrum(a, spec, shz, grid=grid, db_ref=ref, dynamic_range=dynamic_range,
                       fmax=fmax, max_order=max_order, color=color, label=name, stems=stems)
        a.set_ylabel(f"|R| [dB re 1 {lname}]")
        g = "" if not grid else (f", grid {grid:g} EO" if shz else "")
        a.set_title(title + g, fontsize="medium")
    axes[len(rows) - 1].set_xlabel("Frequency [Hz] (< 0: backward whirl)")
    return fig


def waterfall(source, output=None, *, ax=None, window_rev: int = 16, orders=(1.0,),
              x: str = "frequency", dynamic_range: float = 80.0, fmax=None,
              max_order: float = 4.0,
              speed_unit: str = "rad/s", length_unit: str = "m", db_ref=None, **kw):
    """Z-mod (waterfall) plot over speed (seed 5.4, Fig. 4.21): full-spectrum amplitude in dB
    (colour) against frequency [Hz] (or engine order, ``x='order'``) and speed.

    ``source``: a sweep TimeHistory (cut into windows of ``window_rev`` revolutions by
    :func:`windmill_fe.post.signals.waterfall_from_sweep`; ``output`` default the first radial one)
    or a precomputed waterfall of :mod:`windmill_fe.post.signals`. ``orders``: engine-order lines
    f = eΩ/2π (both signs) drawn dashed. The x axis spans ±``max_order`` EO (``x='order'``)
    or ±``fmax`` [Hz] (default: ``max_order`` EO at the top speed)."""
    from windmill_fe.post import signals as signal
    if x not in ("frequency", "order"):
        raise ValueError(f"x must be 'frequency' or 'order', got {x!r}")
    fig, (ax,) = _axes(ax)
    fs, sname = _speed_unit(speed_unit)
    fl, lname = _length_unit(length_unit)
    if hasattr(source, "outputs") and hasattr(source, "phi"):
        names = _radial_outputs(source.outputs, output)
        if not names:
            raise ValueError("the TimeHistory has no radial (uy, uz) output")
        if fmax is None:
            fmax = max_order * float(np.max(np.abs(source.omega))) / (2 * np.pi)
        wf = signal.waterfall_from_sweep(source, names[0], window_rev=window_rev, axis=x,
                                         max_frequency_hz=fmax if x == "frequency" else None,
                                         max_order=max_order if x == "order" else None)
        title = f"Z-mod of {names[0]} ({window_rev} revolutions per spectrum)"
    elif all(hasattr(source, k) for k in ("speed", "axis", "amplitude", "axis_kind")):
        wf, title = source, "Z-mod"
    else:
        raise TypeError(f"waterfall() takes a sweep TimeHistory or a windmill_fe.post.signals."
                        f"Waterfall, not {_type(source)}")
    speeds = np.asarray(wf.speed, float)
    axis = np.asarray(wf.axis, float)
    amp = np.abs(np.asarray(wf.amplitude))
    if amp.shape != (speeds.size, axis.size):
        raise ValueError(f"waterfall amplitude shape {amp.shape} does not match "
                         f"({speeds.size} speeds, {axis.size} axis bins)")
    ref = (1.0 / fl) if db_ref is None else float(db_ref)
    with np.errstate(divide="ignore"):
        db = 20 * np.log10(amp / ref)
    top = np.nanmax(db[np.isfinite(db)]) if np.any(np.isfinite(db)) else 0.0
    db = np.clip(np.where(np.isfinite(db), db, top - dynamic_range), top - dynamic_range, top)
    shz = speeds / (2 * np.pi)
    is_order = wf.axis_kind == "order"
    if x == "order":
        xs = axis[None, :] if is_order else axis[None, :] / shz[:, None]
        xlab = "engine order (< 0: backward whirl)"
    else:
        xs = axis[None, :] * shz[:, None] if is_order else axis[None, :]
        xlab = "Frequency [Hz] (< 0: backward whirl)"
    xs = np.broadcast_to(xs, amp.shape)
    ys = np.broadcast_to((speeds * fs)[:, None], amp.shape)
    mesh = ax.pcolormesh(xs, ys, db, shading="nearest", cmap="viridis", **kw)
    fig.colorbar(mesh, ax=ax, label=f"|R| [dB re 1 {lname}]")
    for e in orders or ():
        for sgn in (1, -1):
            xe = sgn * e * (np.ones_like(speeds) if x == "order" else shz)
            ax.plot(xe, speeds * fs, "--", color="w", lw=0.7)
    if x == "frequency":
        if fmax is None:
            fmax = max_order * float(np.max(np.abs(speeds))) / (2 * np.pi)
        ax.set_xlim(-fmax, fmax)
    else:
        ax.set_xlim(-max_order, max_order)
    ax.set_xlabel(xlab)
    ax.set_ylabel(f"speed [{sname}]")
    ax.set_title(title)
    return fig


# ============================================================================ compass

_TERM_STYLE = {"inertia": (ROTOR_COLOR, "-"), "stiffness": (ROTOR_COLOR, "--"),
               "damping": (ROTOR_COLOR, ":"), "gyroscopic": (ROTOR_COLOR, "-."),
               "contact": (CONTACT_COLOR, "-"), "unbalance": (UNBALANCE_COLOR, "-")}


def _arrow(ax, z, color, ls="-", label=None, text=None):
    """One phasor z as an arrow from the origin of polar axes."""
    th, r = float(np.angle(z)), float(abs(z))
    ax.plot([th, th], [0.0, r], ls, color=color, lw=1.6, label=label, solid_capstyle="butt")
    if r > 0:
        ax.annotate("", xy=(th, r), xytext=(th, 0.82 * r),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=1.2, shrinkA=0,
                                    shrinkB=0, mutation_scale=11))
    if text:
        ax.annotate(text, xy=(th, r), fontsize="x-small", color=color, xytext=(3, 3),
                    textcoords="offset points")
    return r


def _compass_items(fb, body, component):
    """[(label, phasor, colour, linestyle, tip text)] of one compass plot."""
    if _type(fb) != "ForceBalance":
        items = []
        for i, (k, z) in enumerate(dict(fb).items()):
            key = str(k).lower()
            c = CONTACT_COLOR if "contact" in key else UNBALANCE_COLOR if "unbalance" in key \
                else body_color(k, i)
            items.append((str(k), complex(z), c, "-", None))
        return items
    src = fb.forward if component == "forward" else fb.backward
    if component not in ("forward", "backward"):
        raise ValueError(f"component must be 'forward' or 'backward', got {component!r}")
    if body is not None:
        t = fb.terms(body, component)
        out = []
        for term in ("inertia", "stiffness", "damping", "gyroscopic"):
            if abs(t[term]) > 0:
                c, ls = _TERM_STYLE[term]
                c = c if body_color(body) != STATOR_COLOR else STATOR_COLOR
                out.append((f"{body} {term}", t[term], c, ls, term))
        out.append((f"contact on {body}", t["contact"], CONTACT_COLOR, "-", None))
        if abs(t["unbalance"]) > 0:
            out.append(("unbalance", t["unbalance"], UNBALANCE_COLOR, "-", None))
        return out
    out = []
    unbalanced = [b for b in src if abs(src[b]["unbalance"]) > 0]
    for i, b in enumerate(src):
        out.append((f"{b}: inertia + stiffness + damping", fb.structural(b, component),
                    body_color(b, i), "-", None))
    for b in src:
        if b not in unbalanced or len(unbalanced) == len(src):
            out.append((f"contact on {b}", src[b]["contact"], CONTACT_COLOR, "-", None))
    if unbalanced:
        out.append(("unbalance", sum(src[b]["unbalance"] for b in unbalanced),
                    UNBALANCE_COLOR, "-", None))
    return out


def compass(phasors, *, ax=None, body=None, component: str = "forward", ncols=None,
            titles=None, unit: str = "N", speed_unit: str = "rad/s", legend: bool = True):
    """Compass (phasor) plots of the forces on rotor and stator (seed Figs 4.11–4.16): arrows
    from the origin in the frame whirling at the harmonic's frequency, the unbalance at 0°;
    each plot has its own radial scale [``unit``].

    ``phasors``: a :class:`~windmill_fe.post.force_balance.ForceBalance`, a sequence of them (one
    plot each, e.g. four speeds), or a dict {label: complex phasor} (or a sequence of dicts).
    ``body``: None — the seed's Figs 4.14–4.16: each body's inertia + stiffness + damping sum
    (rotor blue, stator green), the contact force on the body without unbalance (red), the
    unbalance (black); a body name — Figs 4.11–4.13: that body's inertia (solid), stiffness
    (dashed), damping (dotted) forces, the contact force on it (red) and the unbalance (black).
    ``component``: the 'forward' (default) or 'backward' whirl part of each force."""
    from matplotlib.ticker import MaxNLocator
    items = list(phasors) if isinstance(phasors, (list, tuple)) else [phasors]
    if not items:
        raise ValueError("compass(): no phasors to plot")
    nr, nc = _grid(len(items), ncols)
    if ax is None:
        fig, axs = figure(nr, nc, polar=True, figsize=(min(4.0 * nc, 14.0), 4.0 * nr + 0.6))
        axes = _drop_unused(fig, list(axs.ravel()), len(items))
    else:
        fig, axes = _axes(ax, len(items))
        if any(getattr(a, "name", "") != "polar" for a in axes):
            raise ValueError("compass() needs polar axes (projection='polar')")
    fs, sname = _speed_unit(speed_unit)
    for j, (fb, a) in enumerate(zip(items, axes)):
        rmax = 0.0
        for label, z, c, ls, text in _compass_items(fb, body, component):
            rmax = max(rmax, _arrow(a, z, c, ls, label, text))
        a.set_rmax(1.12 * rmax if rmax > 0 else 1.0)
        a.yaxis.set_major_locator(MaxNLocator(4))
        a.set_rlabel_position(112.5)
        a.tick_params(labelsize="x-small")
        a.set_xlabel(f"force [{unit}], phase [deg] (unbalance at 0°)", fontsize="small")
        if titles is not None:
            t = titles[j]
        elif _type(fb) == "ForceBalance":
            t = (f"Ω = {fb.speed * fs:.4g} {sname}" if fb.parameter_name == "speed" else
                 f"{fb.parameter_name} = {fb.parameter:.4g}")
            t += "" if fb.order == 1 else f", {fb.order:g} EO"
            t += f", {body}" if body else ""
        else:
            t = None
        if t:
            a.set_title(t, fontsize="medium", pad=14)
    if legend:
        h, lab = axes[0].get_legend_handles_labels()
        if h:
            fig.legend(h, lab, loc="outside lower center", fontsize="small",
                       ncols=min(len(h), 3))
    return fig


# ============================================================================ contact depth

def _element_rows(problem, el):
    """Global DOF indices of an element's local DOFs (−1: constrained, held at 0)."""
    from windmill_fe.system.assembly import dof_keys
    return problem.system.dof_map.lookup(dof_keys(list(el.dofs())))


def _depth_series(result, problem, elements=None):
    """(x-data dict, [(element name, δ (n_t,) max over its contact points)]) of a result.
    x-data: t, phi, omega (n_t,) [s, rad, rad/s]."""
    from windmill_fe.results.periodic import PeriodicSolution
    from windmill_fe.results.time import TimeHistory
    els = [e for e in problem.elements if hasattr(e, "kinematics")]
    if elements is not None:
        want = [elements] if isinstance(elements, str) else list(elements)
        els = [e for e in els if e.name in want]
        missing = set(want) - {e.name for e in els}
        if missing:
            raise ValueError(f"no contact element(s) {sorted(missing)} with a penetration in "
                             f"the problem (have: {', '.join(e.name for e in problem.elements)})")
    if not els:
        raise ValueError("the problem has no contact element with a penetration depth "
                         "(kinematics)")
    if isinstance(result, TimeHistory):
        t = np.asarray(result.t, float)
        phi, omega = np.asarray(result.phi, float), np.asarray(result.omega, float)
        row_of = {int(g): i for i, g in enumerate(np.asarray(result.dof_index))}
        q, v = np.asarray(result.q), result.v
        if v is None:
            v = np.gradient(q, t, axis=1) if t.size > 2 else np.zeros_like(q)
    elif isinstance(result, PeriodicSolution):
        n = max(len(result.t), 256)
        t = (result.t[0] if len(result.t) else 0.0) + np.arange(n + 1) * (result.period / n)
        omega = np.full_like(t, result.speed)
        phi = result.speed * t
        row_of = {i: i for i in range(result.q.shape[0])}
        if result.harmonics is not None and result.frequencies is not None:
            w = np.asarray(result.frequencies, float)
            E = np.exp(1j * np.outer(w, t))
            q = (result.harmonics @ E).real
            v = (result.harmonics @ (1j * w[:, None] * E)).real
        else:
            q = _periodic_at(result, t)
            v = np.gradient(q, t, axis=1)
    else:
        raise TypeError(f"contact_depth() takes a TimeHistory or PeriodicSolution, not "
                        f"{_type(result)}")
    phase = problem.phases(phi, omega)
    out = []
    for el in els:
        g = _element_rows(problem, el)
        miss = [int(x) for x in g if x >= 0 and int(x) not in row_of]
        if miss:
            raise ValueError(f"element {el.name!r}: DOFs {miss} were not stored in the result "
                             f"(integrate with dofs='outputs' or 'all')")
        u = np.zeros((len(g), t.size))
        vv = np.zeros_like(u)
        ok = g >= 0
        rows = [row_of[int(x)] for x in g[ok]]
        u[ok], vv[ok] = q[rows], v[rows]
        d = np.asarray(el.kinematics(u, vv, phase)["delta"], float)
        out.append((el.name, d.reshape(-1, t.size).max(axis=0)))
    return {"t": t, "phi": phi, "omega": omega}, out


def _depth_per_revolution(history, problem):
    """(mean speed per complete revolution [rad/s], max penetration in it) of a TimeHistory."""
    x, series = _depth_series(history, problem)
    d = np.max(np.stack([s for _, s in series]), axis=0)
    phi, t = x["phi"], x["t"]
    rev = np.floor((phi - phi[0]) / (2 * np.pi) + 1e-9).astype(int)
    n = int(rev[-1])   # complete revolutions only
    if n < 1:
        return np.zeros(0), np.zeros(0)
    keep = rev < n
    starts = np.searchsorted(rev[keep], np.arange(n))
    dmax = np.maximum.reduceat(d[keep], starts)
    t0 = np.interp(2 * np.pi * np.arange(n + 1) + phi[0], phi, t)
    return 2 * np.pi / np.diff(t0), dmax


def contact_depth(result, problem, *, ax=None, elements=None, against: str = "auto",
                  length_unit: str = "m", speed_unit: str = "rad/s", **kw):
    """Contact penetration depth δ = |a| − h (seed 2.1; > 0 in contact) of the problem's contact
    elements (``elements``: names; default all with a ``kinematics`` method; for elements with
    many contact points, the deepest), over the time of a TimeHistory (``against='time'``),
    per revolution against the mean speed of a sweep ('speed', the default when the speed
    varies: seed Figs 4.8–4.10), or over the period of a PeriodicSolution in degrees of the
    spool angle ('angle', its default)."""
    from windmill_fe.results.periodic import PeriodicSolution
    fig, (ax,) = _axes(ax)
    fl, lname = _length_unit(length_unit)
    fs, sname = _speed_unit(speed_unit)
    if against == "auto":
        if isinstance(result, PeriodicSolution):
            against = "angle"
        else:
            om = np.asarray(result.omega, float)
            against = "speed" if om.size and np.ptp(om) > 1e-9 * max(np.abs(om).max(),
                                                                      1e-300) else "time"
    if against == "speed":
        if isinstance(result, PeriodicSolution):
            raise ValueError("against='speed' needs a sweep TimeHistory, not a "
                             "PeriodicSolution")
        sp, dmax = _depth_per_revolution(result, problem)
        ax.plot(sp * fs, dmax * fl, ".-", ms=2, color=CONTACT_COLOR,
                label="max penetration per revolution", **kw)
        ax.set_xlabel(f"speed [{sname}]")
    elif against in ("time", "angle"):
        x, series = _depth_series(result, problem, elements)
        xs = x["t"] if against == "time" else np.degrees(x["phi"] - x["phi"][0])
        for i, (name, d) in enumerate(series):
            c = CONTACT_COLOR if i == 0 else _FALLBACK[(i + 2) % len(_FALLBACK)]
            ax.plot(xs, d * fl, color=c, lw=1.0, label=name, **kw)
            ax.fill_between(xs, 0.0, np.maximum(d, 0.0) * fl, color=c, alpha=0.25, lw=0)
        ax.set_xlabel("t [s]" if against == "time" else "spool angle φ [deg]")
    else:
        raise ValueError(f"against must be 'auto', 'time', 'speed' or 'angle', got {against!r}")
    ax.axhline(0.0, color="0.4", lw=0.7)
    ax.set_ylabel(f"penetration δ [{lname}] (> 0: contact)")
    ax.set_title("Contact depth")
    _legend(ax)
    return fig


# ============================================================================ time, stability

def time_series(history, outputs=None, *, ax=None, length_unit: str = "m", **kw):
    """Radial amplitude |uy + i uz| (single DOF: |q|) of each output of a TimeHistory [s]."""
    fig, (ax,) = _axes(ax)
    fl, lname = _length_unit(length_unit)
    names = list(history.outputs) if outputs is None else (
        [outputs] if isinstance(outputs, str) else list(outputs))
    for i, name in enumerate(names):
        ax.plot(history.t, history.radial(name) * fl, color=body_color(name, i), lw=0.8,
                label=name, **kw)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"radial amplitude [{lname}]")
    ax.set_title(f"{history.method}, {history.reduction}")
    _legend(ax)
    return fig


def multipliers(result, *, ax=None, **kw):
    """Floquet multipliers μ in the complex plane with the unit circle (|μ| > 1: unstable), of
    a PeriodicSolution (its ``multipliers``, or μ = e^{λT} of its Hill ``exponents``) or a
    HillResult (or a sequence of them, overlaid)."""
    items = list(result) if isinstance(result, (list, tuple)) else [result]
    fig, (ax,) = _axes(ax, figsize=(5.2, 5.0))
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(th), np.sin(th), color="0.4", lw=0.8, label="|μ| = 1")
    for j, r in enumerate(items):
        mu = getattr(r, "multipliers", None)
        if callable(mu):
            mu = mu()
        if mu is None and getattr(r, "exponents", None) is not None:
            mu = np.exp(np.asarray(r.exponents) * r.period)
        if mu is None:
            raise ValueError(f"{_type(r)} has no Floquet multipliers or Hill exponents "
                             f"(solve with stability=True)")
        mu = np.asarray(mu, complex)
        out = np.abs(mu) > 1
        c = _FALLBACK[j % len(_FALLBACK)]
        ax.plot(mu.real[~out], mu.imag[~out], "+", color=c, ms=7, ls="none",
                label=f"#{j + 1} inside" if len(items) > 1 else "inside", **kw)
        ax.plot(mu.real[out], mu.imag[out], "o", mfc="none", color=CONTACT_COLOR, ms=6,
                ls="none", label=f"#{j + 1} outside" if len(items) > 1 else "outside", **kw)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Re μ [-]")
    ax.set_ylabel("Im μ [-]")
    ax.set_title("Floquet multipliers")
    _legend(ax)
    return fig


# ============================================================================ dispatch

_KINDS = {
    "Modes": ("modes",),
    "Campbell": ("campbell",),
    "UnbalanceResponse": ("response", "envelope"),
    "FRF": ("frf",),
    "TimeHistory": ("envelope", "orbit", "spectrum", "waterfall", "depth", "time"),
    "PeriodicSolution": ("orbit", "spectrum", "compass", "depth", "multipliers"),
    "Branch": ("envelope",),
    "BranchPicture": ("envelope",),
    "Solutions": ("orbit", "multipliers"),
    "HillResult": ("multipliers",),
    "ForceBalance": ("compass",),
    "FullSpectrum": ("spectrum",),
    "TorusSolution": ("poincare", "spectrum"), "TorusBranch": ("envelope",),
}
_NEEDS_PROBLEM = ("compass", "depth")


def kinds_for(result) -> tuple:
    """The plot kinds that fit a result (the first is what ``kind='auto'`` draws, except for a
    sweep TimeHistory, whose 'auto' is 'envelope', and a constant-speed one, 'orbit')."""
    name = _type(result)
    if name not in _KINDS and hasattr(result, "frequencies") and hasattr(result, "H"):
        name = "FRF"   # measured FRF types of windmill_fe.updating
    if name not in _KINDS:
        raise ValueError(f"no plots for a {name} result; plot kinds exist for "
                         f"{', '.join(_KINDS)}")
    return _KINDS[name]


def plot(result, kind: str = "auto", *, output=None, problem=None, ax=None, **kw):
    """Draw ``result`` as ``kind`` (see :func:`kinds_for`): 'envelope', 'campbell', 'orbit',
    'spectrum', 'waterfall', 'compass', 'depth', 'frf', 'modes', 'response', 'time',
    'multipliers', 'poincare' (a torus), or 'auto'. ``output``: an output name or a list of
    them (default all; the waterfall takes the first); 'compass' and 'depth' need the
    ``problem`` (a NonlinearProblem) the result belongs to. A kind that does not fit the result
    type raises ValueError naming the kinds that do."""
    fits = kinds_for(result)
    name = _type(result)
    if kind == "auto":
        kind = fits[0]
        if name == "TimeHistory":
            om = np.asarray(result.omega, float)
            varying = om.size and np.ptp(om) > 1e-9 * max(np.abs(om).max(), 1e-300)
            kind = "envelope" if varying else "orbit"
    if kind not in fits:
        raise ValueError(f"plot kind {kind!r} does not fit a {name} result (fits: "
                         f"{', '.join(fits)})")
    if kind in _NEEDS_PROBLEM and problem is None and name != "ForceBalance":
        raise ValueError(f"plot kind {kind!r} needs the model the result belongs to "
                         f"(problem=, or --model on the command line)")
    outs = None if output is None else ([output] if isinstance(output, str) else list(output))
    if kind == "envelope" and name == "BranchPicture":   # every branch on one axes
        return result.plot(None if outs is None else outs[0], ax=ax, **kw)
    if name.startswith("Torus"):
        draw = {"poincare": torus_poincare, "spectrum": torus_spectrum}.get(kind, torus_branch)
        return draw(result, outs, ax=ax, **kw)
    if kind == "envelope":
        return envelope(result, outs, ax=ax, **kw)
    if kind == "campbell":
        return campbell(result, ax=ax, **kw)
    if kind == "orbit":
        return orbits(list(result) if name == "Solutions" else result, outs, ax=ax, **kw)
    if kind == "spectrum":
        return spectrum(result, outs, ax=ax, **kw)
    if kind == "waterfall":
        return waterfall(result, None if outs is None else outs[0], ax=ax, **kw)
    if kind == "compass":
        if name == "ForceBalance":
            return compass(result, ax=ax, **kw)
        from windmill_fe.post.force_balance import force_balance
        return compass(force_balance(result, problem), ax=ax, **kw)
    if kind == "depth":
        return contact_depth(result, problem, ax=ax, **kw)
    if kind == "frf":
        return frf(result, ax=ax, **kw)
    if kind == "modes":
        return mode_shapes(result, ax=ax, **kw)
    if kind == "response":
        return unbalance_response(result, ax=ax, outputs=outs, **kw)
    if kind == "time":
        return time_series(result, outs, ax=ax, **kw)
    if kind == "multipliers":
        return multipliers(list(result) if name == "Solutions" else result, ax=ax, **kw)
    raise ValueError(f"unknown plot kind {kind!r}")  # pragma: no cover - guarded by kinds_for
