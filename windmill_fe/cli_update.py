"""``windmill update MODEL --frf FILE --params PARAMS.yaml -o OUT`` (issue 7)."""
from __future__ import annotations


def add_commands(subparsers) -> None:
    """Add the ``update`` sub-command."""
