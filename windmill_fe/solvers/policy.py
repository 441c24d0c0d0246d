"""Policies of the nonlinear jobs: when shooting integrates a reduced problem (issue 16; used by
``windmill continue|search`` and the studies).

Shooting integrates the full first-order state with fixed implicit Radau IIA steps: on an FE
model the stiff high modes make every step a dense solve of 3 × the state, so models with more
than :data:`SHOOTING_REDUCE_ABOVE_DOFS` DOFs are integrated on their Craig–Bampton reduction
onto the contact DOFs plus :data:`SHOOTING_DEFAULT_MODES` fixed-interface modes.
"""
from __future__ import annotations

__all__ = ["SHOOTING_REDUCE_ABOVE_DOFS", "SHOOTING_DEFAULT_MODES", "shooting_modes",
           "shooting_problem"]

#: shooting: models with more DOFs than this are reduced by default (Craig–Bampton) ...
SHOOTING_REDUCE_ABOVE_DOFS = 40
#: ... onto their contact DOFs plus this many fixed-interface modes
SHOOTING_DEFAULT_MODES = 20


def shooting_modes(problem, modes=None) -> int:
    """The fixed-interface modes shooting uses on ``problem``: ``modes`` (0: the physical DOFs),
    by default SHOOTING_DEFAULT_MODES above SHOOTING_REDUCE_ABOVE_DOFS DOFs, else 0."""
    if modes is None:
        modes = SHOOTING_DEFAULT_MODES if problem.n > SHOOTING_REDUCE_ABOVE_DOFS else 0
    if modes < 0:
        from windmill_fe.errors import ModelError
        raise ModelError(f"--modes must be >= 0, got {modes}")
    return int(modes)


def shooting_problem(problem, modes=None):
    """The problem shooting integrates: ``problem`` itself (:func:`shooting_modes` 0) or its
    Craig–Bampton reduction with the contact DOFs as boundary DOFs and at most
    n − n_contact fixed-interface modes."""
    modes = shooting_modes(problem, modes)
    if modes == 0:
        return problem
    from windmill_fe.problem.reduced import ReducedProblem
    from windmill_fe.system.reduction import craig_bampton
    modes = min(modes, problem.n - len(problem.nl_index))
    return ReducedProblem(problem, craig_bampton(problem.system, modes, problem.nl_index))
