"""Element registry: YAML ``type:`` -> element class, found through the entry-point group
``windmill_fe.elements`` (the built-in elements are registered the same way as any plugin).

Entry points are scanned lazily on first use; a plugin that fails to import becomes a warning
naming the entry point, and an error only when a model uses that type. Classes may also be
registered explicitly with :func:`register` (explicit registration wins over entry points).
"""
from __future__ import annotations

import warnings
from importlib.metadata import entry_points


GROUP = "windmill_fe.elements"

_classes: dict[str, type] = {}
_sources: dict[str, str] = {}
_broken: dict[str, str] = {}
_scanned = False


def register(cls: type, name: str | None = None, source: str = "explicit") -> type:
    """Register an element class under ``name`` (default ``cls.type_name``)."""
    name = name or cls.type_name
    if not name:
        raise ValueError(f"{cls!r} has no type_name")
    if name in _classes and _classes[name] is not cls:
        raise ValueError(f"element type {name!r} registered twice: by {_sources[name]} and "
                         f"by {source}")
    _classes[name] = cls
    _sources[name] = source
    _broken.pop(name, None)
    return cls


def _scan() -> None:
    global _scanned
    if _scanned:
        return
    _scanned = True
    for ep in entry_points(group=GROUP):
        if ep.name in _classes:
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plugin must not break the others
            _broken[ep.name] = f"{ep.value}: {type(exc).__name__}: {exc}"
            warnings.warn(f"windmill_fe element plugin {ep.name!r} ({ep.value}) failed to "
                          f"import: {exc}", RuntimeWarning, stacklevel=2)
            continue
        if not (isinstance(cls, type) and hasattr(cls, "dofs")):
            _broken[ep.name] = f"{ep.value} is not an element class"
            continue
        if getattr(cls, "type_name", None) != ep.name:
            _broken[ep.name] = (f"{ep.value}.type_name is {getattr(cls, 'type_name', None)!r}, "
                                f"not the entry-point name {ep.name!r}")
            continue
        register(cls, ep.name, source=f"entry point {ep.value}")


def get(name: str) -> type:
    """The element class registered as ``name``; KeyError with the available types if none."""
    _scan()
    if name in _classes:
        return _classes[name]
    if name in _broken:
        raise KeyError(f"element type {name!r} is registered but failed to load: {_broken[name]}")
    raise KeyError(f"unknown element type {name!r}; available: {', '.join(available())}")


def available() -> list[str]:
    """Sorted names of all registered element types."""
    _scan()
    return sorted(_classes)


def installed() -> list[str]:
    """Sorted names of the types that came from installed entry points (not registered by
    code at run time, e.g. in a test)."""
    _scan()
    return sorted(n for n, src in _sources.items() if src.startswith("entry point"))


def classes() -> dict[str, type]:
    _scan()
    return dict(_classes)


