"""Phrases of located error messages shared by the YAML readers: an article before a word,
a "did you mean" hint, and compact id ranges."""
from __future__ import annotations

import difflib
from typing import Any, Iterable


def with_article(word: str) -> str:
    """'a word' or 'an word' (by its first letter)."""
    return f"{'an' if word[:1] in 'aeiou' else 'a'} {word}"


def did_you_mean(word: Any, choices: Iterable[str], cutoff: float = 0.6) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` (difflib ratio ≥ ``cutoff``),
    or ''."""
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=cutoff)
    return f" (did you mean {close[0]!r}?)" if close else ""


def id_ranges(ids: Iterable[int], limit: int = 8) -> str:
    """``[1, 2, 3, 7, 10, 11]`` -> ``'1-3, 7, 10-11'`` (shortened after ``limit`` runs)."""
    ids = sorted(set(ids))
    runs: list[str] = []
    i = 0
    while i < len(ids):
        j = i
        while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
            j += 1
        runs.append(str(ids[i]) if i == j else f"{ids[i]}-{ids[j]}")
        i = j + 1
    if len(runs) > limit:
        runs = runs[:limit] + ["..."]
    return ", ".join(runs) or "none"
