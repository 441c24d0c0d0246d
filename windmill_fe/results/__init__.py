"""Every value type a windmill_fe analysis returns, with exact save/load (``Result.load`` finds a
file's type by its registered name) and ``plot``. This layer imports neither the solvers nor
the viz layer; it sits just above the problem and system layers.

=====================  ==============================================================
base                   Result, load_result, plotting
linear                 Modes, Campbell, UnbalanceResponse, FRF (and modal quantities)
periodic               PeriodicSolution, HillResult, Branch, Solutions
time                   TimeHistory
torus                  TorusSolution, TorusBranch (two-frequency HBM)
=====================  ==============================================================
"""
from windmill_fe.results.base import (FORMAT, FORMAT_VERSION, MAX_COMPRESSION_RATIO,  # noqa: F401
                                      MAX_META_BYTES, MAX_RESULT_BYTES, WHIRL_COLORS, Result,
                                      dofs_from_json, load_result, new_figure, plotting)
from windmill_fe.results.linear import (FRF, Campbell, EigenvalueMixin, Modes,  # noqa: F401
                                        UnbalanceResponse, FRF_KIND_POWER, damping_ratio,
                                        frequency_hz, log_dec, natural_frequency_hz)
from windmill_fe.results.periodic import (Branch, BranchPicture, HillResult,  # noqa: F401
                                          PeriodicSolution, Solutions)
from windmill_fe.results.time import TimeHistory  # noqa: F401
from windmill_fe.results.torus import TorusBranch, TorusSolution  # noqa: F401
