"""The one progress reporter of windmill_fe (continuation, search, shooting, time marching,
Campbell, response, update, run).

- stderr is a terminal: a tqdm bar (``leave=False``: it disappears when done);
- stderr is not a terminal (batch jobs, CI, pipes): a plain log line every
  ``WINDMILL_PROGRESS_INTERVAL`` seconds (default 10; the first one only after that long, so short
  tasks print nothing), e.g. ``windmill: continuation 42% speed = 1.234 points 57 (31 s)``;
- silenced by :func:`set_quiet` (the CLI's ``--quiet``) or the environment variable
  ``WINDMILL_QUIET=1``.

A reporter goes from ``start`` to ``total`` (any monotone or non-monotone value: a parameter, a
simulated time, a count); ``total=None`` is a task of unknown length (elapsed time only), kept
alive by a heartbeat thread so that a long single call (e.g. a Campbell diagram) still reports::

    with Progress("campbell", heartbeat=True):
        camp = campbell(...)

    bar = Progress("continuation", start=lam0, total=lam1, unit="speed")
    bar.set(lam, f"points {n}")
    bar.close()

From a hot loop (once per right-hand side of an integrator) call :meth:`Progress.update`
instead of :meth:`Progress.set`: it passes a value on only every 1/1000 of the span.
"""
from __future__ import annotations

import math
import os
import sys
import threading
import time
import weakref

__all__ = ["Progress", "reported", "set_quiet", "is_quiet", "QUIET_ENV", "INTERVAL_ENV"]

#: environment variable that silences every progress report ("1", "true", "yes")
QUIET_ENV = "WINDMILL_QUIET"
#: seconds between two plain log lines when stderr is not a terminal (default 10)
INTERVAL_ENV = "WINDMILL_PROGRESS_INTERVAL"

_quiet = False


def set_quiet(flag: bool = True) -> None:
    """Silence (or re-enable) every progress report of this process (the CLI's ``--quiet``)."""
    global _quiet
    _quiet = bool(flag)


def is_quiet() -> bool:
    """True if progress is silenced by :func:`set_quiet` or ``WINDMILL_QUIET``."""
    return _quiet or os.environ.get(QUIET_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def _interval() -> float:
    try:
        v = float(os.environ.get(INTERVAL_ENV, "10"))
    except ValueError:
        return 10.0
    return v if v > 0 and v == v else 10.0


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """One progress report on stderr (see the module docstring).

    Parameters
    ----------
    desc
        What runs, e.g. 'continuation' or 'integrate (radau_iia)'.
    total, start
        Value at completion and at the start (``total=None``: unknown length).
    unit
        Name of the value shown (e.g. 'speed', 's(sim)', 'points').
    enabled
        None: on unless quiet; False: off; True: on even when quiet (an explicit request).
    heartbeat
        Refresh from a background thread every second (terminal) / interval (log) even without
        :meth:`set` calls — for a long single call that cannot report itself.
    """

    #: fraction of the span |total − start| between two values :meth:`update` passes on
    UPDATE_RESOLUTION = 1e-3

    def __init__(self, desc: str, total: float | None = None, start: float = 0.0,
                 unit: str = "", enabled: bool | None = None, heartbeat: bool = False,
                 stream=None):
        self.desc, self.unit = desc, unit
        self.start, self.total = float(start), None if total is None else float(total)
        self.stream = sys.stderr if stream is None else stream
        self.on = (not is_quiet()) if enabled is None else bool(enabled)
        self.value, self.text = self.start, ""
        self.t0 = time.perf_counter()
        self._last_line = self.t0
        self._lines = 0
        self._bar = None
        self._lock = threading.Lock()
        self._stop = None
        span = None if self.total is None else self.total - self.start
        self._sign = -1.0 if span is not None and span < 0 else 1.0
        self._every = (abs(span) * self.UPDATE_RESOLUTION if span is not None else 0.0) \
            if self.on else math.inf
        self._next = self._sign * self.start
        if not self.on:
            return
        self.interval = _interval()
        if _is_tty(self.stream):
            try:
                from tqdm import tqdm
                span = None if self.total is None else abs(self.total - self.start)
                fmt = ("{percentage:3.0f}%|{bar}| {desc} [{elapsed}<{remaining}]"
                       if span else "{desc} [{elapsed}]")
                self._bar = tqdm(total=span or None, desc=desc, leave=False, file=self.stream,
                                 bar_format=fmt, dynamic_ncols=True, mininterval=0.2)
            except ImportError:  # pragma: no cover - tqdm is a dependency
                self._bar = None
        if heartbeat:  # the thread holds only a weak reference: it ends with the reporter
            self._stop = threading.Event()
            wait = 1.0 if self._bar is not None else self.interval
            threading.Thread(target=_beat, args=(weakref.ref(self), self._stop, wait),
                             daemon=True).start()

    # ------------------------------------------------------------------ reporting
    def fraction(self) -> float | None:
        """Completed fraction in [0, 1] (None for a task of unknown length)."""
        if self.total is None:
            return None
        span = self.total - self.start
        if span == 0:
            return 1.0
        f = (self.value - self.start) / span
        return min(max(f, 0.0), 1.0) if f == f else 0.0

    def set(self, value: float | None = None, text: str = "") -> None:
        """Report the current ``value`` (same scale as start/total) and a short status text."""
        if not self.on:
            return
        with self._lock:
            if value is not None:
                self.value = float(value)
            self.text = text
            self._show(force=False)

    def update(self, value: float) -> None:
        """Report ``value`` from a hot loop (e.g. once per right-hand side of an integrator):
        passed on to :meth:`set` only once it has moved past the last value passed on by
        UPDATE_RESOLUTION of the span towards ``total`` (otherwise one comparison)."""
        v = self._sign * value
        if v >= self._next:
            self.set(value)
            self._next = v + self._every

    def advance(self, n: float = 1.0, text: str = "") -> None:
        """Report ``n`` more units done (counts)."""
        self.set(self.value + n, text)

    def _describe(self) -> str:
        parts = []
        if self.unit:
            parts.append(f"{self.unit} = {self.value:.6g}")
        if self.text:
            parts.append(self.text)
        return "  ".join(parts)

    def _show(self, force: bool) -> None:
        now = time.perf_counter()
        if self._bar is not None:
            if not force and now - self._last_line < 0.1:  # at most 10 redraws per second
                return
            self._last_line = now
            f = self.fraction()
            if f is not None and self._bar.total:
                self._bar.n = f * self._bar.total
            text = self._describe()
            self._bar.set_description_str(f"{self.desc}: {text}" if text else self.desc,
                                          refresh=False)
            self._bar.refresh()
            return
        if not force and now - self._last_line < self.interval:
            return
        self._last_line = now
        f = self.fraction()
        pct = "" if f is None else f" {100 * f:.0f}%"
        desc = self._describe()
        try:
            self.stream.write(f"windmill: {self.desc}{pct}{'  ' + desc if desc else ''} "
                              f"({now - self.t0:.0f} s)\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed stream must not stop the computation
            self.on = False
        self._lines += 1

    def close(self, text: str | None = None) -> None:
        """End the report (a final log line if any was printed before)."""
        if self._stop is not None:
            self._stop.set()
        if not self.on:
            return
        with self._lock:
            if self._bar is not None:
                self._bar.close()
                self._bar = None
            elif self._lines:
                if text is not None:
                    self.text = text
                self._show(force=True)
            self.on = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        if self._stop is not None:
            self._stop.set()


def _beat(ref, stop, wait):
    """Heartbeat of a reporter (by weak reference: a reporter never closed, e.g. after an
    exception, is collected and its thread ends)."""
    while not stop.wait(wait):
        bar = ref()
        if bar is None:
            return
        with bar._lock:
            if bar.on:
                bar._show(force=False)
        del bar


def reported(desc: str, func):
    """``func`` (e.g. a CLI command) run under a heartbeat report: a long job that cannot report
    its own steps still shows that it is alive (a log line every interval without a
    terminal, elapsed time on a terminal)."""
    import functools

    @functools.wraps(func)
    def run(*args, **kw):
        with Progress(desc, heartbeat=True):
            return func(*args, **kw)
    return run
