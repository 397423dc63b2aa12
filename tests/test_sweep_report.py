"""The sweep's statistics files and report, from a results table alone
(``cbv sweep-report DIR``): what they hold, that every figure opens and shows
something, that the HTML stands on its own."""

from __future__ import annotations

import base64
import io
import re

import numpy as np
import pytest

# isort: split
from cli_helpers import assert_one_line_error, cbv

from cbv_cosim.sweep import core as sweep
from cbv_cosim.sweep import stats
from cbv_cosim.sweep.worker import MEASURES

pd = pytest.importorskip("pandas")
image = pytest.importorskip("matplotlib.image")

SPEEDS, MODELS, SEEDS = (5.0, 10.0, 20.0), ("NSST", "RNMST"), 12


def results_table() -> pd.DataFrame:
    """A table as ``cbv sweep`` writes it: 3 speeds x 2 models x 12 seeds, the DAF
    growing with the speed, one task failed."""
    rng = np.random.default_rng(7)
    rows = []
    for speed in SPEEDS:
        for model in MODELS:
            for seed in range(SEEDS):
                daf = 1.0 + 0.01 * speed + (0.02 if model == "NSST" else 0.0) \
                    + 0.01 * rng.standard_normal()
                row = {"task": len(rows), "vehicle.speed": speed, "tire.model": model,
                       "seed": seed, "status": "ok", "error": None,
                       **{m: float(rng.normal(1.0, 0.1)) for m in MEASURES}, "daf": daf,
                       "task_id": f"{len(rows):016x}", "run_id": "20260101T000000Z-abcdef"}
                rows.append(row)
    rows[5].update(status="error", error="road file short_road.csv covers x = [-1, 1.5] m",
                   daf=np.nan)
    table = pd.DataFrame(rows)
    return table.astype({"status": "string", "error": "string"})


INFO = {"cbv_cosim": "0.1.0", "tasks": 72, "sweep_file": "/cases/speeds.toml", "base": None,
        "axes": {"vehicle.speed": list(SPEEDS), "tire.model": list(MODELS)},
        "set": {"coupling.method": "monolithic"}}


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    sweep.save_table(results_table(), folder, INFO)
    written = sweep.write_analysis(folder)
    assert [p.name for p in written] == ["stats.csv", "stats.parquet", "report.html",
                                         "report.md"]
    return folder


def assert_non_trivial(png: bytes, name: str) -> None:
    """A PNG that opens, of a readable size, with drawn content (not one flat colour)."""
    pixels = image.imread(io.BytesIO(png), format="png")
    height, width = pixels.shape[:2]
    assert width >= 400 and height >= 250, (name, pixels.shape)
    grey = pixels[..., :3].mean(axis=2)
    assert grey.std() > 0.05, name  # lines and bars on a white ground
    assert (grey < 0.5).mean() > 0.005, name  # some dark ink: axes, labels, data
    assert len(np.unique(np.round(grey, 2))) > 20, name  # shades: text, bands, bars


def test_the_statistics_files_hold_every_combination_and_measure(report_dir):
    table = pd.read_csv(report_dir / "stats.csv")
    again = pd.read_parquet(report_dir / "stats.parquet")
    assert list(table.columns) == ["vehicle.speed", "tire.model", "measure", *stats.STATISTICS]
    extremes = [m for m in MEASURES if m.endswith(("_min", "_max"))]
    assert list(table["measure"].unique()) == ["daf", *extremes]
    assert len(table) == len(again) == 6 * (1 + len(extremes))
    daf = table[table["measure"] == "daf"]
    assert list(daf["count"]) == [SEEDS - 1] + [SEEDS] * 5  # the failed task's row: not counted
    first = daf.iloc[0]
    assert (first["vehicle.speed"], first["tire.model"]) == (5.0, "NSST")
    values = results_table().query("task < 12 and status == 'ok'")["daf"]
    assert first["mean"] == pytest.approx(values.mean(), rel=1e-12)
    assert first["p95"] == pytest.approx(np.percentile(values, 95), rel=1e-12)


def test_every_figure_opens_and_shows_something(report_dir):
    figures = sorted((report_dir / "figures").glob("*.png"))
    names = [p.name for p in figures]
    assert "daf.png" in names and "daf_histograms_1.png" in names
    assert sorted(n for n in names if n.startswith("convergence_")) == [
        f"convergence_{i}.png" for i in range(1, 7)]  # one per combination
    for path in figures:
        assert_non_trivial(path.read_bytes(), path.name)


def test_the_markdown_report_tells_what_was_swept_and_links_its_figures(report_dir):
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    assert text.startswith("# Sweep speeds\n")
    assert "- axis `vehicle.speed`: 5.0, 10.0, 20.0" in text
    assert '- axis `tire.model`: "NSST", "RNMST"' in text
    assert '`coupling.method = "monolithic"`' in text
    assert "Student's t" in text and "mean + 1.645 sd" in text
    assert "| vehicle.speed | tire.model | n | mean |" in text
    assert "covers x = [-1, 1.5] m" in text and "1 task(s) failed" in text
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == 1 + 1 + 6  # DAF, histograms, convergence
    for link in links:
        assert (report_dir / link).is_file(), link
    assert "$" not in text  # every placeholder filled


def test_the_html_report_stands_alone(report_dir):
    page = (report_dir / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "<title>Sweep speeds</title>" in page
    assert "<table>" in page and "<h2>What was swept</h2>" in page
    assert 'src="figures/' not in page and "http" not in page  # nothing to fetch
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert len(images) == 8
    for i, data in enumerate(images):
        assert_non_trivial(base64.b64decode(data), f"html image {i}")


def test_cbv_sweep_report_rebuilds_from_the_table_alone(tmp_path, capsys):
    sweep.save_table(results_table(), tmp_path)  # no sweep description: from the columns
    status, out, err = cbv(capsys, "sweep-report", str(tmp_path))
    assert (status, err) == (0, "")
    assert out == f"report in {tmp_path}: stats.csv, stats.parquet, report.html, report.md\n"
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert f"# Sweep {tmp_path.name}" in text and "- axis `tire.model`" in text


def test_a_sweep_without_axes_has_a_report_too(tmp_path):
    table = results_table().query("`vehicle.speed` == 5.0 and `tire.model` == 'RNMST'")
    sweep.save_table(table.drop(columns=["vehicle.speed", "tire.model"]), tmp_path)
    sweep.write_analysis(tmp_path)
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "The sweep has no axis" in text and "No task failed." in text
    assert not (tmp_path / "figures" / "daf.png").exists()
    assert (tmp_path / "figures" / "convergence_1.png").is_file()


@pytest.mark.parametrize(("make", "fragment"), [
    (lambda d: None, "results.parquet not found"),
    (lambda d: (d / "results.parquet").write_text("not parquet"), "not a readable parquet"),
    (lambda d: pd.DataFrame({"a": [1]}).to_parquet(d / "results.parquet"),
     "not a cbv sweep table: no column 'task'"),
])
def test_cbv_sweep_report_on_a_folder_without_a_table(tmp_path, capsys, make, fragment):
    make(tmp_path)
    status, out, err = cbv(capsys, "sweep-report", str(tmp_path))
    assert status == 2 and out == ""
    assert_one_line_error(err, fragment, str(tmp_path))
