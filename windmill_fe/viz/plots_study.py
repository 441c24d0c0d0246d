"""Plots across the cases of a parameter study (``windmill plot DIR --kind study``; the table
of a study folder: :func:`windmill_fe.studies.table.study_table`).

One varied parameter: a line of each extracted value against it (categories, e.g. the whirl
type, as labelled points). Two: a heat map of a numeric value, or a category map (e.g. the
regime over (c_n, c_t) as in the seed's Fig. 4.32) with one colour per category and its
initial letter in each cell. Logarithmic axes where a parameter spans more than two decades.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.viz.plots_base import _axes

__all__ = ["plot_study"]

#: colours of the seed's regime categories (other categories cycle through the palette)
CATEGORY_COLORS = {"stable forward whirl": "#4c9a2a", "stable backward whirl": "#f2b134",
                   "unstable backward whirl": "#c8102e", "unstable forward whirl": "#7f3c8d",
                   "stable": "#4c9a2a", "unstable": "#c8102e", "forward": "#4c9a2a",
                   "backward": "#c8102e", "failed": "#9e9e9e"}
_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


def _numeric(col) -> bool:
    return all(v is None or v == "failed" or (isinstance(v, (int, float))
                                              and not isinstance(v, bool)) for v in col)


def _num(col):
    return np.array([np.nan if (v is None or v == "failed") else float(v) for v in col])


def _logscale(x) -> bool:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return x.size > 1 and np.all(x > 0) and x.max() / x.min() > 100


def _default_value(values):
    for k in ("regime", "whirl", "contact_to"):
        if k in values:
            return k
    for k, col in values.items():
        if _numeric(col):
            return k
    if not values:
        raise ValueError("the study has no extracted values to plot")
    return next(iter(values))


def plot_study(table, value: str | None = None, *, x: str | None = None,
               y: str | None = None, ax=None):
    """Figure of extracted ``value`` (default: the regime / whirl / contact_to, else the first
    numeric one) over the study's parameter ``x`` (and ``y``; default the first two).

    ``table``: the study summary (parameter names, {value name: list over cases}, {parameter:
    list over cases}) of :func:`windmill_fe.studies.table.study_table`."""
    names, values, params = table
    if not names:
        raise ValueError("the study varies no parameter")
    value = value or _default_value(values)
    if value not in values:
        raise ValueError(f"no extracted value {value!r}; have: {', '.join(values)}")
    x = x or names[0]
    if y is None and len(names) > 1:
        y = next(n for n in names if n != x)
    for p in (x, y):
        if p is not None and p not in params:
            raise ValueError(f"no parameter {p!r}; varied: {', '.join(names)}")
    col = values[value]
    fig, (ax,) = _axes(ax)
    xs = np.asarray(params[x], float)
    if y is None:
        order = np.argsort(xs)
        if _numeric(col):
            ax.plot(xs[order], _num(col)[order], "o-", ms=4)
            ax.set_ylabel(value)
        else:
            cats = sorted({str(v) for v in col})
            ax.scatter(xs, [cats.index(str(v)) for v in col],
                       c=[CATEGORY_COLORS.get(str(v), "k") for v in col])
            ax.set_yticks(range(len(cats)), cats)
        ax.set_xlabel(x)
        if _logscale(xs):
            ax.set_xscale("log")
        ax.set_title(f"{value} over {x}")
        return fig
    ys = np.asarray(params[y], float)
    ux, uy = np.unique(xs), np.unique(ys)
    grid = ux.size * uy.size == len(col) and len({(a, b) for a, b in zip(xs, ys)}) == len(col)
    logx, logy = _logscale(ux), _logscale(uy)

    def edges(u, log):
        if u.size == 1:
            return np.array([u[0] * 0.5, u[0] * 1.5]) if log else np.array([u[0] - .5, u[0] + .5])
        v = np.log10(u) if log else u
        mid = (v[1:] + v[:-1]) / 2
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
        return 10 ** e if log else e

    numeric = _numeric(col)
    if numeric:
        z = _num(col)
    else:
        cats = sorted({str(v) for v in col if v is not None})
        z = np.array([np.nan if v is None else cats.index(str(v)) for v in col], float)
    if grid:
        Z = np.full((uy.size, ux.size), np.nan)
        Z[np.searchsorted(uy, ys), np.searchsorted(ux, xs)] = z
        if numeric:
            m = ax.pcolormesh(edges(ux, logx), edges(uy, logy), Z, shading="flat")
            fig.colorbar(m, ax=ax, label=value)
        else:
            from matplotlib.colors import ListedColormap
            colors = [CATEGORY_COLORS.get(c, _PALETTE[i % len(_PALETTE)])
                      for i, c in enumerate(cats)]
            ax.pcolormesh(edges(ux, logx), edges(uy, logy), Z, shading="flat",
                          cmap=ListedColormap(colors), vmin=-0.5, vmax=len(cats) - 0.5)
            for xi, yi, v in zip(xs, ys, col):
                if v is not None:
                    ax.text(xi, yi, _letter(str(v)), ha="center", va="center", fontsize=8)
            from matplotlib.patches import Patch
            ax.legend(handles=[Patch(color=c, label=f"{_letter(n)}: {n}")
                               for c, n in zip(colors, cats)], fontsize=7, loc="best")
    else:
        sc = ax.scatter(xs, ys, c=z, cmap=None if numeric else "tab10")
        if numeric:
            fig.colorbar(sc, ax=ax, label=value)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{value} over ({x}, {y})")
    return fig


def _letter(cat: str) -> str:
    """The seed's labels: F forward, S stable backward, U unstable backward whirl."""
    return {"stable forward whirl": "F", "stable backward whirl": "S",
            "unstable backward whirl": "U", "unstable forward whirl": "UF",
            "unstable": "U", "stable": "S", "failed": "x"}.get(cat, cat[:2])
