"""Method registry: a method name -> the periodic formulation class or the time integrator that
implements it. Third parties (and optional backends such as Exudyn) plug in exactly like elements
do, through entry points; nothing in the solvers is edited to add one.

Entry-point groups (``pyproject.toml`` of the providing package)::

    [project.entry-points."windmill_fe.formulations"]
    my_method = "my_package.module:MyFormulation"      # a PeriodicFormulation subclass

    [project.entry-points."windmill_fe.integrators"]
    my-integrator = "my_package.module:integrate"     # integrate(problem, t_span=None,
                                                       #   x0=None, **options) -> TimeHistory

An integrator takes the arguments of :func:`windmill_fe.solvers.time.integrate` (``method`` among
them, so one function may serve several names) and returns a
:class:`~windmill_fe.results.time.TimeHistory`. The built-in names are listed in
:data:`BUILTIN_FORMULATIONS` and in ``windmill_fe.solvers.time`` (``IVP_METHODS``,
``FIXED_STEP_METHODS``); an entry point cannot replace a built-in name.
"""
from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import Callable

FORMULATIONS_GROUP = "windmill_fe.formulations"
INTEGRATORS_GROUP = "windmill_fe.integrators"

#: built-in periodic formulations: name -> "module:Class" (imported on first use)
BUILTIN_FORMULATIONS = {
    "hbm": "windmill_fe.solvers.hbm:HarmonicBalance",
    "shooting": "windmill_fe.solvers.shooting:Shooting",
}


def _load(target: str):
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def _plugins(group: str) -> dict:
    return {ep.name: ep for ep in entry_points(group=group)}


def formulation_names() -> list[str]:
    """Every periodic formulation name: the built-in ones, then those of plugins."""
    return [*BUILTIN_FORMULATIONS,
            *sorted(n for n in _plugins(FORMULATIONS_GROUP) if n not in BUILTIN_FORMULATIONS)]


def formulation(name: str) -> type:
    """The periodic formulation class registered under ``name`` (KeyError naming the known
    ones if there is none)."""
    if name in BUILTIN_FORMULATIONS:
        return _load(BUILTIN_FORMULATIONS[name])
    eps = _plugins(FORMULATIONS_GROUP)
    if name not in eps:
        raise KeyError(f"unknown periodic formulation {name!r}; known: "
                       f"{', '.join(formulation_names())}")
    return eps[name].load()


def integrator_names() -> list[str]:
    """Names of the time integrators registered by plugins (the native ones are in
    ``windmill_fe.solvers.time``)."""
    return sorted(_plugins(INTEGRATORS_GROUP))


def integrator(name: str) -> Callable:
    """The plugin time integrator registered under ``name`` (KeyError naming the known ones)."""
    eps = _plugins(INTEGRATORS_GROUP)
    if name not in eps:
        known = ", ".join(integrator_names()) or "none installed"
        raise KeyError(f"no time integrator {name!r} is registered (plugin integrators: {known})")
    return eps[name].load()
