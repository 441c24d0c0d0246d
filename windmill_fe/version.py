"""The package version (the one of pyproject.toml), importable from every layer without importing
the package facade ``windmill_fe/__init__.py``."""

__version__ = "0.1.0"
