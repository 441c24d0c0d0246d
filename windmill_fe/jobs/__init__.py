"""The jobs of ``windmill run`` as Python functions.

- :func:`run_job` (windmill_fe/jobs/rig.py): the rig job — modal, Campbell, unbalance, renders
  (issue 16); :class:`RunResult`.
- :func:`run_windmilling` (windmill_fe/jobs/windmilling.py): the windmilling job of an engine —
  linear stages, condensation onto the contact DOFs, HBM continuation with stability,
  time-marching checks, renders, ``index.html`` (windmill_fe/jobs/report.py) (issue 19);
  :class:`WindmillingResult`.
- :func:`is_windmilling_model`: which of the two ``windmill run`` gives a model.
"""
from windmill_fe.jobs.rig import (RUN_ENGINE_ORDERS, RUN_UNBALANCE_SPEEDS, RunResult,
                                  critical_speed_rows, default_speeds, run_job, run_outputs)
from windmill_fe.jobs.windmilling import (WindmillingResult, WindmillingSettings,
                                          is_windmilling_model, run_windmilling)

__all__ = ["run_job", "RunResult", "run_outputs", "default_speeds", "critical_speed_rows",
           "RUN_ENGINE_ORDERS", "RUN_UNBALANCE_SPEEDS", "run_windmilling", "WindmillingResult",
           "WindmillingSettings", "is_windmilling_model"]
