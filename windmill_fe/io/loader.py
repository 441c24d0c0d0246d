"""YAML model file -> :class:`~windmill_fe.model.Model`, with located errors.

The document (see ``docs/model-format.md``) is composed into plain values with a path -> location
lookup (:mod:`.yamlnodes`), overrides are applied (:mod:`.overrides`), then every section is
validated against its schema. Element entries are validated against their class's ``fields``
plus :data:`~windmill_fe.element.COMMON_FIELDS`. All problems are collected and raised together
as one :class:`~windmill_fe.errors.ModelError`; values depending on a broken one are skipped
rather than reported again.
"""
from __future__ import annotations

import gc
from contextlib import contextmanager

from windmill_fe.errors import ModelError
from windmill_fe.io.overrides import apply_overrides, parse_override
from windmill_fe.io.reader import ModelReader
from windmill_fe.io.schema import TOP_KEYS
from windmill_fe.io.sources import (MAX_MODEL_BYTES, max_model_bytes, read_source,
                                    read_text_file, shipped_model_path, shipped_models)
from windmill_fe.io.yamlnodes import INVALID, LocatedProblem, Locator, compose_located, format_path
from windmill_fe.model import Model


def load_model(path_or_text=None, overrides=None, *, text: str | None = None) -> Model:
    """Load a YAML model into a :class:`~windmill_fe.model.Model`.

    Parameters
    ----------
    path_or_text
        A file path, the bare name of a shipped model (see :func:`shipped_models`), or YAML text
        (a string containing a newline). With ``text=``, an optional path naming the text in
        messages and anchoring relative mesh paths.
    overrides
        ``PATH=VALUE`` strings applied before validation (see :func:`apply_overrides`).
    text
        YAML text to load instead of a file (reported as ``<string>``).

    Raises
    ------
    ModelError
        Listing every problem found, each with ``file:line:column``, the YAML path, and what was
        expected and found. Nothing else escapes for bad input.

    Examples
    --------
    >>> m = load_model(text="nodes: [{id: 1, x: 0}]\\nelements: []\\n")
    >>> sorted(m.nodes)
    [1]
    """
    with _gc_paused():
        return _load_model(path_or_text, overrides, text)


@contextmanager
def _gc_paused():
    """Pause Python's cyclic garbage collector: a large model is millions of small objects,
    and the collections their allocation triggers made loading superlinear (a 100 000-element
    YAML: 12 s of 14 s composing were collections). The loader makes no reference cycles."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _load_model(path_or_text, overrides, text) -> Model:
    src, label, base_dir, source, stem = read_source(path_or_text, text)
    reader = None
    try:
        tree, locator, problems = compose_located(src, label)
        if tree is INVALID:  # a syntax error: nothing else can be checked
            raise ModelError(problems)
        if overrides:
            if isinstance(overrides, str):
                overrides = [overrides]
            try:
                apply_overrides(tree, overrides, locator)
            except ModelError as exc:
                raise ModelError(problems + exc.problems) from None
        reader = ModelReader(tree, locator, base_dir)
        reader.read()
        problems += reader.problems
    except ModelError:
        raise
    except Exception as exc:  # a bug: still a ModelError naming the file and the place
        where = format_path(reader.current) if reader is not None else ""
        raise ModelError(LocatedProblem(
            f"internal error while reading the model: {type(exc).__name__}: {exc}",
            path=where, file=label)) from exc
    if problems:
        raise ModelError(problems)
    model = reader.model
    if not (isinstance(tree, dict) and isinstance(tree.get("name"), str)):
        model.name = stem
    model.source = source
    model.raw = tree  # built fresh by the converter: nothing else refers to it
    if isinstance(tree, dict) and isinstance(tree.get("description"), str):
        model.description = tree["description"]
    model.locate = _locator_function(locator)
    return model


class _Locate:
    """YAML path string ('excitation.unbalance[0]') -> (file, line, column) of that value.
    A module-level class rather than a closure, so that a model (and every problem and
    formulation built on it) pickles for process-based executors."""

    def __init__(self, locator: Locator):
        self.locator = locator

    def __call__(self, path: str):
        try:
            parts = parse_override(path + "=0")[0] if path else ()
        except ValueError:
            parts = ()
        loc = self.locator.value(parts)
        return loc.file, loc.line, loc.column


def _locator_function(locator: Locator):
    """The model's ``locate`` function (a picklable :class:`_Locate`)."""
    return _Locate(locator)

__all__ = ["load_model", "apply_overrides", "shipped_models", "shipped_model_path",
           "read_text_file", "max_model_bytes", "MAX_MODEL_BYTES", "TOP_KEYS"]
