"""The README's element reference is generated from the registered schemas and must match them;
.ci/run must run the README's test command."""
from pathlib import Path

from windmill_fe.cli.main import element_reference_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_element_reference_in_readme_is_current():
    text = (ROOT / "README.md").read_text()
    start, end = "<!-- element-reference:start -->\n", "<!-- element-reference:end -->"
    block = text[text.index(start) + len(start):text.index(end)]
    assert block == element_reference_markdown(builtin_only=True), \
        "README element reference is stale: regenerate with `windmill types --markdown --builtin`"


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'python -m pip install -e ".[test]" && python -m pytest -q' in readme
    assert "python -m pytest -q" in ci and '-e ".[test]"' in ci
