"""Parameter studies (``windmill study``): many cases of one base model on Dask.

- :func:`load_study` — a study file (YAML: base model, varied parameters as ``--set`` paths,
  analyses, extractions) -> a validated :class:`Study` with its cases; located ModelErrors.
- :func:`run_study` — run or resume it into a folder (in-process, a LocalCluster or a Dask
  cluster by address), one atomic record per case, ``summary.csv``: a :class:`StudyResult`.
- :func:`run_case` — one case (the Dask task); ``extract_*`` the summary values.
- :func:`load_study_result` — the records of a study folder (for plots).

See docs/studies.md.
"""
from windmill_fe.studies.analysis import extract_branch, extract_modal, extract_search, extract_time, run_case
from windmill_fe.studies.runner import StudyResult, load_study_result, read_records, run_study, write_summary
from windmill_fe.studies.spec import ANALYSES, EXTRACTORS, Study, load_study, unit_samples

__all__ = ["load_study", "run_study", "run_case", "Study", "StudyResult", "load_study_result",
           "read_records", "write_summary", "unit_samples", "extract_branch", "extract_time",
           "extract_modal", "extract_search", "ANALYSES", "EXTRACTORS"]
