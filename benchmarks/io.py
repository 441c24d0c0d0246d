"""Input/output costs (issue 15 items 5-6): loading explicit YAML models of 10k and 100k
elements (every node and element written out, no generators) and what a YAML value costs,
the same against the pure-Python composer (the old path) and with the cyclic GC left on;
saving and loading a result file (atomic write, checked read).

    python benchmarks/io.py            # ~2 min on an idle machine
    python benchmarks/io.py --quick    # 10k elements only

Prints wall and CPU seconds (CPU time is steadier on a shared machine).
"""
from __future__ import annotations

import gc
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from malformed_models import explicit_model  # noqa: E402  (the test corpus's generator)


def timed(f):
    t, c = time.perf_counter(), time.process_time()
    out = f()
    return out, time.perf_counter() - t, time.process_time() - c


def main(quick=False):
    from windmill_fe import load_model
    from windmill_fe.io import yamlnodes
    from windmill_fe.results import Modes, load_result
    tmp = Path(tempfile.mkdtemp())
    print("explicit YAML models (no line/chain generators)")
    print(f"{'elements':>9} {'MB':>6} {'values':>9} {'wall s':>7} {'CPU s':>7} {'µs/value':>9}")
    for n in ([10_000] if quick else [10_000, 100_000]):
        path = tmp / f"m{n}.yaml"
        text = explicit_model(n)
        path.write_text(text)
        values = n * 10  # per element: entry, type, nodes (+2), material, diameter; node entry: 3
        model, wall, cpu = timed(lambda: load_model(str(path)))
        assert len(model.elements) == n
        print(f"{n:9d} {len(text) / 1e6:6.1f} {values:9d} {wall:7.2f} {cpu:7.2f} "
              f"{cpu / values * 1e6:9.2f}")
    n = 10_000
    path = tmp / f"m{n}.yaml"
    fast = yamlnodes._fast_loader_ok
    yamlnodes._fast_loader_ok = lambda text: False
    try:
        _, wall, cpu = timed(lambda: load_model(str(path)))
    finally:
        yamlnodes._fast_loader_ok = fast
    print(f"  10k with the pure-Python composer (old path): {wall:.2f} s wall, {cpu:.2f} s CPU")
    import windmill_fe.io.loader as loader

    class _NoPause:
        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False
    paused = loader._gc_paused
    loader._gc_paused = _NoPause
    try:
        gc.collect()
        _, wall, cpu = timed(lambda: load_model(str(path)))
    finally:
        loader._gc_paused = paused
    print(f"  10k with the cyclic GC running: {wall:.2f} s wall, {cpu:.2f} s CPU")

    print("result files (atomic save, checked load)")
    for n in (1_000, 1_000_000):
        r = Modes(speed=0.0, eigenvalues=np.full(6, -0.1 + 10j), shapes=np.ones((n, 6), complex),
                  dofs=[(0, "uy")], whirl=["forward"] * 6, whirl_index=np.ones(6))
        p = tmp / f"r{n}.npz"
        _, ws, cs = timed(lambda: r.save(p))
        _, wl, cl = timed(lambda: load_result(p))
        print(f"  {p.stat().st_size / 1e6:8.2f} MB: save {ws:.3f} s, load {wl:.3f} s")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
