"""The libyaml (C) composer used for tag-free texts gives exactly what PyYAML's Python composer
gives: the same values, the same located problems and the same locations of every value and
key -- on every shipped model and on every text of the malformed-model corpus."""
from __future__ import annotations

from pathlib import Path

import pytest

import windmill_fe.io.yamlnodes as yn
from malformed_models import CASES, explicit_model
from windmill_fe.io import shipped_models
from windmill_fe.io.loader import shipped_model_path


def _compose(text, fast: bool, monkeypatch):
    with monkeypatch.context() as m:
        if not fast:
            m.setattr(yn, "_fast_loader_ok", lambda t: False)
        tree, loc, problems = yn.compose_located(text, "f.yaml")
    if tree is yn.INVALID:  # nothing to locate (the locator may hold a partial tree)
        return repr(tree), [str(p) for p in problems]
    locs = {p: loc.value(p) for p in loc.values} | {("key",) + p: loc.key(p) for p in loc.keys}
    return repr(tree), [str(p) for p in problems], locs


def _texts():
    out = [(n, Path(shipped_model_path(n)).read_text(encoding="utf-8")) for n in shipped_models()]
    for c in CASES:
        try:
            out.append((c.id, c.source().decode("utf-8")))
        except UnicodeDecodeError:
            pass
    out.append(("explicit_300", explicit_model(300)))
    out += [(f"empty_{i}", t) for i, t in enumerate([
        "a: \nb: 1\n", "{a: , b: 1}\n", "{a: }\n", "[a: ]\n", "{a : , b}\n", "{a:, b}\n",
        "- \n- 1\n", "a:\n  b:\n  c: 1\n", "? a\n", "{a}\n", "- a:\n- b\n",
        "{\"q\": , b: }\n", "x: {a: ,\n  b: }\n"])]
    return out


def test_fast_composer_is_used_and_equals_the_python_one(monkeypatch):
    assert yn._CLoader is not None  # PyYAML with libyaml: the fast path is available
    n_fast = 0
    for name, text in _texts():
        fast = _compose(text, True, monkeypatch)
        slow = _compose(text, False, monkeypatch)
        assert fast == slow, name
        n_fast += yn._fast_loader_ok(text)
    assert n_fast > 200  # most texts take the fast path (those with '!' or odd bytes do not)
