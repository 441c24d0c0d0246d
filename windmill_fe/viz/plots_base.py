"""Shared helpers of the plot modules: Agg figures, axes handling, units, seed colours."""
from __future__ import annotations

import numpy as np

from windmill_fe.element import problem_clearance

ROTOR_COLOR = "tab:blue"
STATOR_COLOR = "tab:green"
CONTACT_COLOR = "tab:red"
UNBALANCE_COLOR = "black"
MEASURED_COLOR = "tab:green"
MODEL_COLOR = "tab:blue"
WHIRL_COLORS = {"forward": "tab:blue", "backward": "tab:red", "none": "0.45"}
_FALLBACK = ("tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
             "tab:olive", "tab:cyan", "tab:gray")
_LINESTYLES = ("-", "--", ":", "-.")

_SPEED_UNITS = {"rad/s": (1.0, "rad/s"), "rpm": (30.0 / np.pi, "rpm"),
                "hz": (1.0 / (2 * np.pi), "Hz")}
_LENGTH_UNITS = {"m": 1.0, "mm": 1e3, "um": 1e6, "µm": 1e6}


# ============================================================================ helpers

def figure(nrows: int = 1, ncols: int = 1, *, figsize=None, dpi: float = 100.0,
           polar: bool = False, sharex=False, sharey=False):
    """(Figure, axes array (nrows, ncols)) on an Agg canvas, constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    if figsize is None:
        figsize = (min(4.2 * ncols, 14.0) if ncols > 1 else 7.0, 4.5 if nrows == 1 else
                   min(3.0 * nrows + 0.6, 10.0))
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    if polar:
        axes = np.empty((nrows, ncols), dtype=object)
        for i in range(nrows):
            for j in range(ncols):
                axes[i, j] = fig.add_subplot(nrows, ncols, i * ncols + j + 1, projection="polar")
    else:
        axes = fig.subplots(nrows, ncols, sharex=sharex, sharey=sharey, squeeze=False)
    return fig, axes


def _axes(ax, n: int = 1, **kw):
    """(figure, list of n axes): ``ax``'s (one axes or a sequence of at least n) or new ones
    (``kw``: nrows/ncols/... of :func:`figure`, default n stacked rows)."""
    if ax is not None:
        axes = list(np.ravel(np.asarray(ax, dtype=object))) if isinstance(
            ax, (list, tuple, np.ndarray)) else [ax]
        if len(axes) < n:
            raise ValueError(f"this plot needs {n} axes, got {len(axes)}")
        return axes[0].figure, axes
    kw.setdefault("nrows", n)
    fig, axs = figure(**kw)
    return fig, list(axs.ravel())


def _grid(n: int, ncols: int | None = None):
    """(rows, columns) of a panel grid for n panels: one row up to 3, then near-square."""
    ncols = int(ncols) if ncols else (n if n <= 3 else min(int(np.ceil(np.sqrt(n))), 4))
    return (n + ncols - 1) // ncols, ncols


def _drop_unused(fig, axes, n):
    """Remove the panels of a grid beyond the first n."""
    for a in axes[n:]:
        fig.delaxes(a)
    return axes[:n]


def body_color(name, i: int = 0) -> str:
    """Seed colours by output name: rotor/disc/shaft blue, stator/casing green; else the
    i-th of a fixed cycle (blue, green, orange, ...)."""
    s = str(name).lower()
    if any(k in s for k in ("rotor", "disc", "disk", "shaft", "blade")):
        return ROTOR_COLOR
    if any(k in s for k in ("stator", "casing", "ring", "housing")):
        return STATOR_COLOR
    return _FALLBACK[i % len(_FALLBACK)]


def _lighter(color, amount: float = 0.55):
    from matplotlib.colors import to_rgb
    c = np.asarray(to_rgb(color))
    return tuple(c + (1.0 - c) * amount)


def _speed_unit(unit: str):
    key = str(unit).lower()
    if key not in _SPEED_UNITS:
        raise ValueError(f"speed_unit must be one of 'rad/s', 'rpm', 'Hz', got {unit!r}")
    return _SPEED_UNITS[key]


def _length_unit(unit: str):
    if unit not in _LENGTH_UNITS:
        raise ValueError(f"length_unit must be one of {', '.join(_LENGTH_UNITS)}, got {unit!r}")
    return _LENGTH_UNITS[unit], unit


def _type(obj) -> str:
    return type(obj).__name__


def _radial_outputs(outputs: dict, names=None) -> list:
    """Names of the (uy, uz) pair outputs (in the order given / stored)."""
    names = list(outputs) if names is None else ([names] if isinstance(names, str) else
                                                 list(names))
    for n in names:
        if n not in outputs:
            raise ValueError(f"no output {n!r}; the result has {', '.join(outputs) or 'none'}")
    return [n for n in names if len(outputs[n]) == 2]


def _legend(ax, **kw):
    h, lab = ax.get_legend_handles_labels()
    if h:
        ax.legend(fontsize="small", **kw)


def _contact_gap(problem):
    """Smallest clearance h [m] the problem's nonlinear elements declare (None if none has
    one): :func:`windmill_fe.element.problem_clearance`."""
    return problem_clearance(getattr(problem, "elements", []))
