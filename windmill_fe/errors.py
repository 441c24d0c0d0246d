"""The documented exception types of windmill_fe.

- :class:`ModelError` — a bad model (YAML or Python-built): every problem with file, line,
  column, YAML path, what was expected and what was found. Subclass of ValueError.
- :class:`ConvergenceError` — a solver that failed, with where and why. Subclass of RuntimeError.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One fault in a model: location and message."""

    message: str
    path: str = ""  # YAML path, e.g. "elements[3].outer_diameter"
    file: str | None = None
    line: int | None = None  # 1-based
    column: int | None = None  # 1-based

    def __str__(self) -> str:
        loc = ""
        if self.file is not None and self.line is None:
            loc = f"{self.file}: "
        elif self.file is not None:
            loc = f"{self.file}:{self.line}:{self.column or '?'}: "
        elif self.line is not None:
            loc = f"<string>:{self.line}:{self.column}: "
        where = f"{self.path}: " if self.path else ""
        return f"{loc}{where}{self.message}"


class ModelError(ValueError):
    """A model is malformed. ``problems`` lists every fault found (several at once)."""

    def __init__(self, problems):
        if isinstance(problems, (str, Problem)):
            problems = [problems]
        self.problems: list[Problem] = [p if isinstance(p, Problem) else Problem(str(p))
                                        for p in problems]
        n = len(self.problems)
        head = "invalid model" if n == 1 else f"invalid model ({n} problems)"
        super().__init__(head + ":\n  " + "\n  ".join(str(p) for p in self.problems))


class ConvergenceError(RuntimeError):
    """A solver did not converge: ``where`` (e.g. a speed or step) and ``why``."""

    def __init__(self, why: str, where: str = ""):
        self.why, self.where = why, where
        super().__init__(f"{where}: {why}" if where else why)


class ResultFileError(ModelError):
    """A result file (``.npz`` written by ``Result.save``) that cannot be read: missing,
    truncated, corrupted, forged, of another type or too large. ``path`` names the file; the
    message says what is wrong. A :class:`ModelError` (bad input: exit 2 in the CLI)."""

    def __init__(self, path, why: str):
        self.path, self.why = str(path), why
        self.problems = [Problem(why, file=str(path))]
        ValueError.__init__(self, f"{path}: {why}")
