"""Every script in examples/ runs to completion (exit code 0) in a fresh temporary folder, headless
(MPLBACKEND=Agg), within a time limit; the plot_* scripts write at least one non-blank PNG.
Scripts are collected from the folder at test time, so new examples (render_*, update_*, …) are
picked up without editing this file."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))
#: per-script wall-time limit [s]: the examples aim at ≤ 20 s; the factor 9 is headroom for
#: the shared, loaded 2-core machine (a hung script fails instead of blocking the suite)
TIMEOUT = 180


def test_examples_folder_has_one_plot_script_per_plot_type():
    names = {p.stem for p in SCRIPTS}
    for kind in ("envelope", "campbell", "orbits", "spectrum", "waterfall", "compass",
                 "contact_depth", "frf_overlay"):
        assert f"plot_{kind}" in names, f"examples/plot_{kind}.py is missing"


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_example_runs(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    try:
        r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{script.name} did not finish within {TIMEOUT} s")
    assert r.returncode == 0, f"{script.name} failed:\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    if script.stem.startswith("plot_"):
        pngs = sorted(tmp_path.glob("*.png"))
        assert pngs, f"{script.name} wrote no PNG"
        import matplotlib.image as mpimg
        for png in pngs:
            img = mpimg.imread(png)[..., :3].mean(axis=2)
            # a blank canvas has std 0; a labelled plot with data lines is well above 0.05
            assert img.std() > 0.05, f"{png.name} looks blank (pixel std {img.std():.3g})"
