"""Shared pytest fixtures.

``ross``: the ROSS rotordynamics package (``ross-rotordynamics``, a peer code used as a reference
in ``test_vs_ross.py``, in the test extra), imported once per test session: the import takes
6–9 s and the first ``run_modal`` of a process compiles numba kernels (~5–9 s), so every ROSS
test shares one import. It is imported plainly: where ROSS is missing or broken (e.g. by plotly
7) the tests that use it fail with the import error (``pip install -e '.[test]'``).

The shared measured data (not in the repository) are found by ``shared_data.shared_data``.
"""
from __future__ import annotations

import contextlib
import os
import sys
import warnings

import pytest

@pytest.fixture(scope="session")
def ross():
    """The ``ross`` module (``pip install -e '.[test]'``: ross-rotordynamics 2.3.0, plotly<7)."""
    # ROSS pulls in ccp/CoolProp, which warns that REFPROP is not configured and prints a
    # banner from C code (file descriptor level, not sys.stdout)
    with warnings.catch_warnings(), _quiet_fds():
        warnings.simplefilter("ignore")
        import ross as rs
    return rs


@contextlib.contextmanager
def _quiet_fds():
    """Send file descriptors 1 and 2 to /dev/null for the duration (C-level prints)."""
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = os.dup(1), os.dup(2)
    except OSError:  # no real descriptors (unusual runners): just run
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (null, *saved):
            os.close(fd)
