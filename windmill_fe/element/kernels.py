"""Compiled per-sample kernels of nonlinear elements (the optional part of the element protocol,
:attr:`windmill_fe.element.NonlinearElement.compiled_kernel`).

An element may offer, besides its vectorized ``evaluate``, a scalar kernel for *one* sample,

    kernel(u, v, phi, omega, fp, ip, f, Ju, Jv, jac) -> None

``u``, ``v`` (n_loc,) the element's local displacements and velocities (order of ``dofs()``),
``phi`` [rad] and ``omega`` [rad/s] the reference spool's angle and speed (the element turns them
into its own spools' with the ratios it baked into its parameters: φ_s = r_s φ, Ω_s = r_s Ω,
exactly as :class:`~windmill_fe.problem.nonlinear.SpoolState` does), ``fp`` (float64) / ``ip`` (int64)
its parameters, and outputs written in place: ``f`` (n_loc,) the force on the structure and, when
``jac``, ``Ju`` = ∂f/∂u and ``Jv`` = ∂f/∂v (n_loc, n_loc). The numbers are those of
``evaluate`` for that sample (to round-off). Kernels are written in plain scalar Python and
compiled by numba (``cache=True``) when a solver first asks for them; the compiled time
integrators (:mod:`windmill_fe.solvers.marching`) call them from their step loop. Without numba
(or for elements without a kernel) the solvers use ``evaluate``.

``@jitted`` marks a scalar function (a kernel or a helper it calls) for lazy compilation: numba is
imported only when a compiled path is first used (the package's start-up does not pay for it).
Called directly, a ``jitted`` function runs as plain Python (same results, slowly) — what the tests
do without numba.
"""
from __future__ import annotations

import types as _pytypes
import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = ["jitted", "ElementKernel", "have_numba", "kernel_signature", "compile_kernel"]

_NUMBA = None   # the numba module once imported, False if it is missing


def have_numba() -> bool:
    """True if numba can be imported (imports it on first call)."""
    global _NUMBA
    if _NUMBA is None:
        try:
            import numba
            _NUMBA = numba
        except ImportError:  # optional: the solvers fall back to the vectorized path
            _NUMBA = False
    return bool(_NUMBA)


class jitted:  # noqa: N801 (used as a decorator)
    """A scalar function compiled by numba (``njit(cache=True)``) on first use of
    :attr:`dispatcher`; calling the object runs the Python function. ``@jitted.inline``:
    inlined into its compiled callers (numba IR inlining: no call boundary, so no reference
    counting of array arguments — for small helpers called in hot loops)."""

    _inline = "never"

    def __init__(self, pyfunc):
        self.py_func = pyfunc
        self.__name__ = pyfunc.__name__
        self.__doc__ = pyfunc.__doc__
        self._dispatcher = None

    def __call__(self, *args):
        return self.py_func(*args)

    @property
    def dispatcher(self):
        """The numba dispatcher (its global references to other ``jitted`` functions resolved to
        their dispatchers)."""
        if self._dispatcher is None:
            if not have_numba():
                raise RuntimeError("numba is not installed (pip install numba)")
            f = self.py_func
            glb = dict(f.__globals__)
            for name in f.__code__.co_names:
                obj = glb.get(name)
                if isinstance(obj, jitted):
                    glb[name] = obj.dispatcher
            g = _pytypes.FunctionType(f.__code__, glb, f.__name__, f.__defaults__,
                                      f.__closure__)
            g.__qualname__, g.__module__ = f.__qualname__, f.__module__
            self._dispatcher = _NUMBA.njit(cache=True, inline=self._inline)(g)
        return self._dispatcher

    @classmethod
    def inline(cls, pyfunc):
        obj = cls(pyfunc)
        obj._inline = "always"
        return obj


def kernel_signature():
    """numba signature of an element kernel (see the module doc)."""
    have_numba()
    t = _NUMBA.types
    a1, a2 = t.float64[:], t.float64[:, :]
    return t.void(a1, a1, t.float64, t.float64, a1, t.int64[:], a1, a2, a2, t.boolean)


def compile_kernel(kernel: "jitted"):
    """The kernel's dispatcher compiled for :func:`kernel_signature` (cached on disk)."""
    d = kernel.dispatcher
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _NUMBA.core.errors.NumbaExperimentalFeatureWarning)
        d.compile(kernel_signature())
    return d


@dataclass
class ElementKernel:
    """What ``element.compiled_kernel(spool_ratio)`` returns: the kernel (a :class:`jitted`
    function of the signature above) and its parameters for this element."""

    function: jitted
    fp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ip: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self):
        self.fp = np.ascontiguousarray(self.fp, dtype=np.float64)
        self.ip = np.ascontiguousarray(self.ip, dtype=np.int64)

    def __call__(self, u, v, phi, omega, jacobian=True):
        """(f, Ju, Jv) of one sample through the kernel (compiled if numba is there)."""
        u = np.ascontiguousarray(u, float)
        v = np.ascontiguousarray(v, float)
        n = u.size
        f, Ju, Jv = np.zeros(n), np.zeros((n, n)), np.zeros((n, n))
        fn = compile_kernel(self.function) if have_numba() else self.function
        fn(u, v, float(phi), float(omega), self.fp, self.ip, f, Ju, Jv, bool(jacobian))
        return (f, Ju, Jv) if jacobian else (f, None, None)
