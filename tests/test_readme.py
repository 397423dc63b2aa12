"""The README's examples are run, so that what users copy works."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def marked_example(name: str) -> str:
    """The fenced code between ``<!-- example:NAME -->`` and ``<!-- /example -->``."""
    match = re.search(
        rf"<!-- example:{name} -->\s*```python\n(.*?)```\s*<!-- /example -->", README, re.S
    )
    assert match, f"README has no example {name!r}"
    return match.group(1)


def test_api_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the example writes results/ relative to the current folder
    code = marked_example("api")
    exec(compile(code, "README.md (example:api)", "exec"), {"__name__": "__readme__"})
    printed = capsys.readouterr().out
    assert "DAF" in printed
    written = {p.name for p in (tmp_path / "results" / "nsst").iterdir()}
    assert {"timeseries.csv", "summary.json", "road.csv"} <= written


def _quick_start_commands() -> list[str]:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [c.strip() for c in re.findall(r"```sh\n(.*?)```", section, re.S)]


def test_quick_start_is_two_commands_install_and_test():
    run, test = _quick_start_commands()
    assert run.startswith("pip install . && cbv ")
    assert test == "pip install '.[test]' && python -m pytest -q"


def test_quick_start_main_job_runs(tmp_path, fmu_dir, monkeypatch):
    # The main job exactly as the README gives it (after the install), with only
    # the output folder moved into the test's own folder.
    run = _quick_start_commands()[0].split("&&", 1)[1].split()
    assert run[0] == "cbv"
    args = run[1:]
    args[args.index("--out") + 1] = str(tmp_path / "pt1")
    scenario = args.index("scenarios/paper_pt1.toml")
    args[scenario] = str(ROOT / args[scenario])
    monkeypatch.setenv("CBV_FMU_DIR", str(fmu_dir))
    done = subprocess.run([sys.executable, "-m", "cbv_cosim", *args, "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "pt1" / "summary.json").read_text())
    assert summary["coupling"]["method"] == "implicit"
    assert 0.95 < summary["daf"] < 1.3
    assert {"timeseries.csv", "road.csv", "response_bridge.png"} <= {
        p.name for p in (tmp_path / "pt1").iterdir()
    }


def test_ci_runs_the_readme_test_command():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "pip install '.[test]'" in script
    assert "python -m pytest -q" in script


def test_linked_documents_exist():
    for target in re.findall(r"\]\(([^)#]+)\)", README):
        if "://" not in target:
            assert (ROOT / target).exists(), target
