"""Alternative integration backends, plugged in through the method registry
(:mod:`windmill_fe.solvers.methods`, entry-point group ``windmill_fe.integrators``): a backend
module builds the same :class:`~windmill_fe.problem.nonlinear.NonlinearProblem` (or
:class:`~windmill_fe.problem.reduced.ReducedProblem`) in another code, integrates it there and
hands back our :class:`~windmill_fe.results.time.TimeHistory`.

=========  ===========================================================================
exudyn     Exudyn (PyPI ``exudyn``, the optional extra ``.[exudyn]``): methods
           ``exudyn-rk44``, ``exudyn-dopri5``, ``exudyn-genalpha``
=========  ===========================================================================

Backends import their peer code only when a run asks for it: importing this package never
needs the optional dependency.
"""
