"""Policies and checks of the nonlinear jobs (issue 16; used by ``windmill continue|search`` and the
studies): when shooting integrates a reduced problem, and which element parameters can be
continued over which values.

Shooting integrates the full first-order state with fixed implicit Radau IIA steps: on an FE
model the stiff high modes make every step a dense solve of 3 × the state, so models with more
than :data:`SHOOTING_REDUCE_ABOVE_DOFS` DOFs are integrated on their Craig–Bampton reduction
onto the contact DOFs plus :data:`SHOOTING_DEFAULT_MODES` fixed-interface modes.
"""
from __future__ import annotations

__all__ = ["SHOOTING_REDUCE_ABOVE_DOFS", "SHOOTING_DEFAULT_MODES", "shooting_modes",
           "shooting_problem", "element_parameter", "continuable_field",
           "parameter_value_problem"]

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


# ----------------------------------------------------------------------------- element parameters

#: schema kinds of a parameter that can be continued (a real number)
REAL_KINDS = ("float", "real", "number")


def element_parameter(problem, name: str, key: str):
    """The nonlinear element ``name`` of ``problem`` that has the parameter ``key``; a
    ValueError naming the elements (or the element's parameters) there are."""
    names = [getattr(e, "name", "") for e in problem.elements]
    if name not in names:
        raise ValueError(f"no nonlinear element named {name!r} "
                         f"(nonlinear elements: {', '.join(names) or 'none'})")
    el = problem.elements[names.index(name)]
    if key not in getattr(el, "params", {}):
        raise ValueError(f"element {name!r} has no parameter {key!r} "
                         f"(has: {', '.join(sorted(el.params))})")
    return el


def continuable_field(element, key: str):
    """The schema field of ``element``'s parameter ``key`` (None: not declared); a ValueError
    when it is not a real number (it cannot be continued)."""
    field = getattr(type(element), "fields", {}).get(key)
    if field is not None and field.kind not in REAL_KINDS:
        raise ValueError(f"{key!r} is a {field.kind} parameter, not a real number that can be "
                         "continued")
    return field


def parameter_value_problem(element, key: str, value: float) -> str | None:
    """Why ``value`` of ``element``'s parameter ``key`` is outside its range — its schema's
    bound (positive / nonnegative) or the element's cross-checks with its other parameters —,
    or None when it is inside."""
    field = getattr(type(element), "fields", {}).get(key)
    bound = {"positive": (lambda v: v > 0, "> 0"),
             "nonnegative": (lambda v: v >= 0, ">= 0")}.get(getattr(field, "check", None))
    name = getattr(element, "name", "")
    if bound is not None and not bound[0](value):
        return (f"{name}.{key} must be {bound[1]} (the branch would leave the element's "
                "range)")
    cross = getattr(type(element), "cross_check", None)
    problems = cross({**element.params, key: value}) if cross is not None else []
    if problems:
        path, msg = problems[0]
        return f"element {name!r}: {path}: {msg}"
    return None
