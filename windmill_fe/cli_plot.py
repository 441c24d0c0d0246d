"""``windmill plot RESULT --kind …``: plots of saved result files (filled in by issue 5)."""
from __future__ import annotations


def add_commands(subparsers) -> None:
    """Add the ``plot`` sub-command."""
