"""BLAS thread control: every solver of the package is single-threaded at heart."""
from __future__ import annotations

import contextlib
import functools

_BLAS_CONTROLLER: list = []   # one threadpoolctl controller per process (its library scan
                              # costs ~1 ms, too much for a per-call context)


def one_blas_thread():
    """Context limiting BLAS to one thread (threadpoolctl, if installed). Every solver of this
    package is single-threaded at heart (SuperLU, LAPACK band LU, many small dense
    factorizations and products), which a multi-threaded OpenBLAS only slows down on a busy
    machine: measured on the shared 2-core machine, a 332 × 332 complex LU took 200 ms with two
    threads and 6.5 ms with one, a 168 × 168 complex Hill eigen-solution 6 s vs 0.06 s."""
    if not _BLAS_CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # optional
            _BLAS_CONTROLLER.append(None)
        else:
            _BLAS_CONTROLLER.append(ThreadpoolController())
    ctl = _BLAS_CONTROLLER[0]
    if ctl is None:
        return contextlib.nullcontext()
    return ctl.limit(limits=1, user_api="blas")


def single_blas(fn):
    """Decorator: ``fn`` runs under :func:`one_blas_thread`."""
    @functools.wraps(fn)
    def wrapper(*a, **kw):
        with one_blas_thread():
            return fn(*a, **kw)
    return wrapper
