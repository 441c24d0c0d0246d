"""The table of a study folder (one row per case: its parameters and extracted values) and its
plot (``windmill plot DIR --kind study``; the drawing: windmill_fe.viz.plots_study)."""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["StudyTable", "study_table", "plot_study"]


class StudyTable(NamedTuple):
    """The summary of a study folder, in case order."""

    names: list            #: the varied parameters
    values: dict           #: {extracted value name: list over cases}
    params: dict           #: {parameter: list over cases}


def study_table(out_dir) -> StudyTable:
    """(parameter names, {value name: list over cases}, parameter columns) of a study folder;
    failed cases carry the category 'failed' and NaN numbers."""
    from windmill_fe.studies.runner import load_study_result
    doc, recs = load_study_result(out_dir)
    names = list(doc["parameters"])
    params = {p: [c["parameters"][p] for c in doc["cases"]] for p in names}
    values: dict[str, list] = {}
    for r in recs:
        for k, v in ((r or {}).get("values") or {}).items():
            if not isinstance(v, list):
                values.setdefault(k, [])
    for k in values:
        values[k] = [None if r is None else
                     ("failed" if r["status"] == "failed" and k not in r["values"]
                      else r["values"].get(k)) for r in recs]
    return StudyTable(names, values, params)


def plot_study(out_dir, value: str | None = None, *, x: str | None = None,
               y: str | None = None, ax=None):
    """Figure of extracted ``value`` over the parameters ``x`` (and ``y``) of the study folder
    ``out_dir`` (:func:`windmill_fe.viz.plots_study.plot_study` of its :func:`study_table`)."""
    from windmill_fe.viz import plots_study
    return plots_study.plot_study(study_table(out_dir), value, x=x, y=y, ax=ax)
