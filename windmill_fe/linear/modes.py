"""Damped modes at one speed (:func:`modal`); the method is described in :mod:`windmill_fe.linear`."""
from __future__ import annotations


from windmill_fe.linear.arguments import check_positive_int, check_speeds
from windmill_fe.linear.eigensolver import (DENSE_MAX_DOFS, MODAL_BAND_MAX_DOFS, EigenSolver,
                                            modal_dense_max)
from windmill_fe.results import Modes
from windmill_fe.system.linalg import use_compiled


def modal(system, speed: float = 0.0, n_modes: int = 10, *, sparse: bool | None = None,
          rigid_tol: float = 1e-6, include_overdamped: bool = False,
          sigma: float | None = None, whirl_tol: float = 1e-3, tol: float = 0.0) -> Modes:
    """Damped modes of ``system`` at reference speed ``speed`` [rad/s].

    Parameters
    ----------
    n_modes : the number of modes with Im λ > 0 to return (lowest damped frequency first);
        fewer if the system has fewer.
    sparse : force the sparse shift-invert (True) or dense QZ (False) solver; default: sparse
        above 25 √n_modes DOFs (61 for 6 modes, 79 for 10: the measured crossover,
        :func:`~windmill_fe.linear.eigensolver.modal_dense_max`).
    rigid_tol : rigid-body threshold, relative to the largest |λ| computed (see module doc).
    include_overdamped : let overdamped (real λ) modes compete for the ``n_modes`` places
        (lowest |λ| first); they are listed after the oscillating ones.
    sigma : real shift [rad/s] for the sparse solver (default: automatic, negative).
    whirl_tol : whirl-index threshold between forward/backward and "none".
    tol : relative residual tolerance of the sparse eigen-solver (0: 1e-13).

    Raises ConvergenceError if the sparse eigen-solver fails (with the speed and why),
    ValueError for bad arguments.

    Examples
    --------
    >>> modes = modal(system, speed=100.0, n_modes=6)       # doctest: +SKIP
    >>> modes.frequency_hz, modes.log_dec, modes.whirl      # doctest: +SKIP
    """
    speed = float(check_speeds(speed, "speed")[0])
    n_modes = check_positive_int(n_modes, "n_modes")
    s = EigenSolver(system, sparse=sparse, rigid_tol=rigid_tol, sigma=sigma, tol=tol,
                    whirl_tol=whirl_tol, dense_max=modal_dense_max(n_modes),
                    part_dense_max=DENSE_MAX_DOFS,
                    band=system.n <= MODAL_BAND_MAX_DOFS and use_compiled())
    with s.threads():
        return s.modes(speed, n_modes, include_overdamped)
