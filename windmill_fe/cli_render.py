"""``windmill render|animate|export``: off-screen 3D rendering and ParaView export (issue 6)."""
from __future__ import annotations


def add_commands(subparsers) -> None:
    """Add the ``render``, ``animate`` and ``export`` sub-commands."""


def run_outputs(model, system, modes, out) -> list[str]:
    """Extra outputs of ``windmill run`` (mode-shape renders, a contact animation) written into
    the folder ``out``; returns the summary lines naming them."""
    return []
