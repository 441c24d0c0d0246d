"""The malformed-model corpus (tests/malformed_models.py, issue 15): every case gives a
ModelError -- never another exception, never an "internal error" -- whose message names the
place (YAML path or file:line:column, or the --set expression), within a few seconds, and
``windmill check`` exits 2 on it. One test runs the whole corpus in-process."""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from malformed_models import BASE, CASES, explicit_model
from windmill_fe import assemble, load_model
from windmill_fe.cli.main import main
from windmill_fe.errors import ModelError
from windmill_fe.io.values import MAX_COUNT
from windmill_fe.io.yamlnodes import MAX_ALIAS_EXPANSION

_LOCATED = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): ")


def _write_case(case, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in case.files.items():
        p = folder / name
        if content == "dir":
            p.mkdir()
        elif callable(content):
            content(p)
        else:
            p.write_bytes(content)
    path = folder / "model.yaml"
    path.write_bytes(case.source())
    return path


def test_corpus_is_large_and_covers_every_category():
    assert len(CASES) >= 150
    assert len({c.id for c in CASES}) == len(CASES)
    cats = {c.category for c in CASES}
    assert cats >= {"wrong type", "missing key", "unknown key", "bad unit", "non-physical value",
                    "underflow/overflow", "node id", "dangling node", "bad mesh file",
                    "YAML syntax", "YAML tag", "alias", "not UTF-8", "huge generator",
                    "bad --set"}
    assert all(sum(c.category == k for c in CASES) >= 5 for k in cats)
    # the base model itself is valid: each case is refused for its own mistake
    model = load_model(text=BASE)
    assert len(assemble(model).dofs) > 0


def test_every_malformed_model_gives_a_located_model_error(tmp_path, capsys):
    failures = []
    for case in CASES:
        path = _write_case(case, tmp_path / case.id)
        t0 = time.perf_counter()
        try:
            assemble(load_model(str(path), overrides=case.overrides or None))
            failures.append(f"{case.id}: accepted")
            continue
        except ModelError as exc:
            err = exc
        except BaseException as exc:  # noqa: BLE001 -- exactly what the corpus must not see
            failures.append(f"{case.id}: {type(exc).__name__}: {exc}")
            continue
        dt = time.perf_counter() - t0
        msg = str(err)
        if not any(w in msg for w in case.where.split("|")):
            failures.append(f"{case.id}: {case.where!r} not in {msg!r}")
        if "internal error" in msg:
            failures.append(f"{case.id}: {msg!r}")
        for p in err.problems:  # each problem names its file (or the --set expression)
            text = str(p)
            m = _LOCATED.match(text)
            if not (text.startswith(str(path)) or text.startswith("--set ")
                    or (m and Path(m["file"]).parent == path.parent)):
                failures.append(f"{case.id}: problem not located in the file: {text!r}")
        if dt > 30:  # the bound per case: a hang detector, not a speed test
            failures.append(f"{case.id}: {dt:.1f} s")
        # windmill check: exit 2, the message on stderr, no traceback
        args = ["check", str(path)] + [a for o in case.overrides for a in ("--set", o)]
        code = main(args)
        out = capsys.readouterr()
        if code != 2 or "Traceback" in out.err or not out.err.startswith("windmill: "):
            failures.append(f"{case.id}: windmill check exit {code}: {out.err[:200]!r}")
    assert not failures, f"{len(failures)} of {len(CASES)} cases:\n" + "\n".join(failures)


def test_alias_guard_counts_alias_expansions_not_values(monkeypatch):
    """The alias guard counts values added by aliases, not every value: an alias-free model
    with more values than the limit loads (the old guard counted every value and refused a
    valid explicit model of > 10**6 values as 'aliases nested too deep'); aliases adding more
    than the limit are refused."""
    import windmill_fe.io.yamlnodes as yn
    monkeypatch.setattr(yn, "MAX_ALIAS_EXPANSION", 1000)  # the same logic, a small document
    text = explicit_model(1000)  # ~9000 values, no alias
    model = load_model(text=text)
    assert len(model.elements) == 1000 and model.nodes[1001].xyz == (1001 * 1e-3, 0.0, 0.0)
    bomb = text + "description: &d [" + ", ".join(["0"] * 40) + "]\nanalysis: {x: [" + \
        ", ".join(["*d"] * 30) + "]}\n"
    with pytest.raises(ModelError, match="more than the limit of 1000 values added by aliases"):
        load_model(text=bomb)


@pytest.mark.slow
def test_100k_element_explicit_yaml_loads(tmp_path):
    """A 100 000-element explicit YAML model (12 MB, ~1.6e6 YAML values) loads and assembles.
    Measured (benchmarks): 6.9 s CPU to load on the shared 2-core machine (the cyclic GC
    had made it 18.6 s; the pure-Python composer 60+ s)."""
    path = tmp_path / "big.yaml"
    path.write_text(explicit_model(100_000))
    model = load_model(str(path))
    assert len(model.elements) == 100_000 and len(model.nodes) == 100_001
    assert model.elements[-1].params["nodes"] == [100_000, 100_001]


def test_alias_bomb_refused_before_expanding(tmp_path):
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [" + ", ".join([f"*{p}"] * 10) + "]\n" for p, c in zip("abcdefgh",
                                                                          "bcdefghi"))
    import tracemalloc
    tracemalloc.start()
    with pytest.raises(ModelError, match=f"more than the limit of {MAX_ALIAS_EXPANSION}"):
        load_model(text=laughs + "nodes: *i\nelements: []\n")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # measured on the node graph, not expanded: ~1e9 values were asked for, and the old guard
    # built 1e6 of them (hundreds of MB) before refusing
    assert peak < 30e6
    # a modest use of aliases and merge keys is fine
    m = load_model(text=BASE.replace("steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}",
                                     "steel: &s {E: 211.0e9, rho: 7810.0, nu: 0.3}\n"
                                     "  soft: {<<: *s, E: 1.0e9}"))
    assert m.materials["soft"].E == 1.0e9 and m.materials["soft"].rho == 7810.0


def test_generator_limits_are_stated_and_checked_before_allocation():
    for text, where in [
        (BASE.replace("count: 5", f"count: {MAX_COUNT + 1}"), "nodes[0].line.count"),
        (BASE.replace("chain: {first: 1, last: 5}", f"chain: {{first: 1, last: {MAX_COUNT + 1}}}"),
         "elements[0].chain"),
        (BASE.replace("modes: 6", f"modes: {MAX_COUNT + 1}"), "analysis.modes"),
    ]:
        with pytest.raises(ModelError, match=re.escape(where) + f".*at most {MAX_COUNT}"):
            load_model(text=text)
    # at the limit, a line is fine
    m = load_model(text=BASE.replace("{id: 10, x: 0.2}", "{id: 5000, x: 0.2}").replace(
        "node: 10", "node: 5000").replace("stator_node: 10", "stator_node: 5000").replace(
        "count: 5", "count: 1000").replace(
        "chain: {first: 1, last: 5}", "chain: {first: 1, last: 1000}"))
    assert len(m.nodes) == 1001


def test_model_size_limit_is_stated_and_checked_before_reading(tmp_path, monkeypatch):
    path = tmp_path / "m.yaml"
    path.write_text(explicit_model(200))
    monkeypatch.setenv("WINDMILL_MAX_MODEL_BYTES", "1000")
    for call in (lambda: load_model(str(path)), lambda: load_model(text=path.read_text())):
        with pytest.raises(ModelError, match="more than the limit of 1000 .*mesh file"):
            call()
    monkeypatch.delenv("WINDMILL_MAX_MODEL_BYTES")
    assert len(load_model(str(path)).elements) == 200
