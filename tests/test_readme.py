"""The README's examples are run, so that what users copy works."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def marked_example(name: str) -> str:
    """The fenced code between ``<!-- example:NAME -->`` and ``<!-- /example -->``."""
    match = re.search(
        rf"<!-- example:{name} -->\s*```python\n(.*?)```\s*<!-- /example -->", README, re.S
    )
    assert match, f"README has no example {name!r}"
    return match.group(1)


def _solver_missing() -> bool:
    return any(importlib.util.find_spec(m) is None
               for m in ("cbv_cosim.monolithic", "cbv_cosim.road"))


@pytest.mark.skipif(_solver_missing(), reason="the monolithic solver is not installed yet")
def test_api_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the example writes results/ relative to the current folder
    code = marked_example("api")
    exec(compile(code, "README.md (example:api)", "exec"), {"__name__": "__readme__"})
    printed = capsys.readouterr().out
    assert "DAF" in printed
    written = {p.name for p in (tmp_path / "results" / "nsst").iterdir()}
    assert {"timeseries.csv", "summary.json", "road.csv"} <= written


def test_quick_start_is_two_commands():
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```sh\n(.*?)```", section, re.S)
    assert [c.strip() for c in commands] == [
        "pip install . && cbv run scenarios/paper_pt1.toml --set coupling.method=monolithic "
        "--out results/pt1",
        "pip install '.[test]' && python -m pytest -q",
    ]


def test_ci_runs_the_readme_test_command():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "pip install '.[test]'" in script
    assert "python -m pytest -q" in script


def test_linked_documents_exist():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if "://" not in target:
            assert (ROOT / target).exists(), target
