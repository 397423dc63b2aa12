"""The sweep's report, ``report.md`` and a self-contained ``report.html``, from the
results table alone.

The words are in ``templates/``: ``report.md`` is the document with placeholders
(``string.Template``), ``fragments.md`` the pieces that depend on the sweep (one
per ``[name]`` line), ``report.html`` the HTML page (in the style of the paper's
report, ``paper/report.py``). The code fills in the tables
and figure links; the Markdown is then turned into the HTML body (headings,
paragraphs, lists, tables, figures, `code`, **bold**: what the templates use), with
each PNG embedded as base64 so the file can be mailed on its own.
"""

from __future__ import annotations

import base64
import html
import math
import re
import string
from collections.abc import Mapping, Sequence
from datetime import datetime
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cbv_cosim.paper.report import CSS
from cbv_cosim.scenario import _fmt
from cbv_cosim.sweep.figures import Figures
from cbv_cosim.sweep.stats import convergence

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

TEMPLATE_DIR = Path(__file__).with_name("templates")
KEY_EXTREMES = ("w_mid_min", "w_mid_max", "a_mid_min", "a_mid_max", "Fz_max")
REPORT_FAILURES = 50  # failed tasks listed; the rest are in results.csv
DAF_HEADER = ("n", "mean", "sd", "p5", "p50", "p95", "95 % CI of the mean", "mean + 1.645 sd")
_FRAGMENT = re.compile(r"^\[([a-z0-9_.]+)\]$", re.M)


@cache
def template(name: str) -> string.Template:
    return string.Template((TEMPLATE_DIR / name).read_text(encoding="utf-8"))


@cache
def _fragments() -> dict[str, str]:
    pieces = _FRAGMENT.split((TEMPLATE_DIR / "fragments.md").read_text(encoding="utf-8"))
    return {name: body.strip("\n") for name, body in zip(pieces[1::2], pieces[2::2], strict=True)}


def fragment(name: str, /, **values: Any) -> str:
    return string.Template(_fragments()[name]).substitute(values)


def number(value: Any) -> str:
    """A statistic as the report shows it: four significant digits, a dash for none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return fragment("no_value")
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------- sections


def _swept(info: Mapping[str, Any], table: pd.DataFrame, axes: Sequence[str],
           combinations: int) -> str:
    items = []
    if info.get("sweep_file"):
        items.append(fragment("swept.file", path=info["sweep_file"]))
        items.append(fragment("swept.base", path=info["base"]) if info.get("base")
                     else fragment("swept.no_base"))
    axis_values = info.get("axes") or {a: list(dict.fromkeys(table[a].tolist())) for a in axes}
    for key in axes:
        values = ", ".join(_fmt(v) for v in axis_values.get(key, []))
        items.append(fragment("swept.axis", key=key, values=values))
    if not axes:
        items.append(fragment("swept.no_axes"))
    seeds = sorted(set(table["seed"].tolist()))
    if seeds:
        items.append(fragment("swept.seeds", count=len(seeds), first=seeds[0], last=seeds[-1]))
    if info.get("set"):
        pairs = ", ".join(f"`{k} = {_fmt(v)}`" for k, v in info["set"].items())
        items.append(fragment("swept.set", pairs=pairs))
    items.append(fragment("swept.tasks", tasks=len(table), combinations=combinations))
    return "\n".join(items)


def _by_measure(stats: pd.DataFrame, measure: str) -> pd.DataFrame:
    return stats[stats["measure"] == measure].reset_index(drop=True)


def _daf_table(stats: pd.DataFrame, axes: Sequence[str]) -> str:
    rows = []
    for _, s in _by_measure(stats, "daf").iterrows():
        interval = f"{number(s['ci_low'])} to {number(s['ci_high'])}"
        rows.append([*(s[a] for a in axes), s["count"], *map(number, (
            s["mean"], s["sd"], s["p5"], s["p50"], s["p95"])), interval,
            number(s["characteristic"])])
    return md_table([*axes, *DAF_HEADER], rows)


def _extremes_table(stats: pd.DataFrame, axes: Sequence[str]) -> str:
    measures = [m for m in KEY_EXTREMES if m in set(stats["measure"])]
    if not measures:
        return fragment("extremes.none", names=", ".join(f"`{m}`" for m in KEY_EXTREMES))
    daf = _by_measure(stats, "daf")  # one row per combination, in order, as each measure's
    columns = {m: _by_measure(stats, m) for m in measures}
    rows = [[*(daf.loc[i, a] for a in axes),
             *(f"{number(columns[m].loc[i, 'mean'])} / "
               f"{number(columns[m].loc[i, 'characteristic'])}" for m in measures)]
            for i in range(len(daf))]
    return md_table([*axes, *(f"`{m}`" for m in measures)], rows)


def _link(path: Path, folder: Path) -> str:
    return path.relative_to(folder).as_posix()


def _daf_figure(figures: Figures, axes: Sequence[str], folder: Path) -> str:
    if figures.daf is None:
        return fragment("daf_figure.no_axes")
    others = ", ".join(f"`{a}`" for a in axes[1:])
    per_line = fragment("daf_figure.per_line", others=others) if others else ""
    return fragment("daf_figure", axis=axes[0], path=_link(figures.daf, folder),
                    per_line=per_line)


def _convergence(figures: Figures, folder: Path) -> str:
    if not figures.convergence:
        return fragment("convergence.none")
    pieces = []
    for combination, path in figures.convergence:
        run = convergence(combination.ok["daf"].to_numpy(dtype=float))
        mean, low, high = run.mean[-1], run.ci_low[-1], run.ci_high[-1]
        half = 100.0 * (high - low) / 2.0 / abs(mean) if mean else math.nan
        pieces.append(fragment("convergence", label=combination.label,
                               path=_link(path, folder), n=int(run.n[-1]), mean=number(mean),
                               low=number(low), high=number(high),
                               half_percent=number(round(half, 2))))
    return "\n\n".join(pieces)


def _failures(table: pd.DataFrame, axes: Sequence[str]) -> str:
    failed = table[table["status"] != "ok"]
    if not len(failed):
        return fragment("failures.none")
    shown = failed.head(REPORT_FAILURES)
    rows = [[r["task"], *(r[a] for a in axes), r["seed"], r["status"], r["error"]]
            for _, r in shown.iterrows()]
    parts = [fragment("failures", count=len(failed)),
             md_table(["task", *axes, "seed", "status", "error"], rows)]
    if len(failed) > len(shown):
        parts.append(fragment("failures.more", count=len(failed) - len(shown)))
    return "\n\n".join(parts)


def report_markdown(table: pd.DataFrame, info: Mapping[str, Any], axes: Sequence[str],
                    stats: pd.DataFrame, figures: Figures, folder: Path) -> str:
    """The report as Markdown, its figures linked relative to ``folder``."""
    ok = int((table["status"] == "ok").sum())
    runs = table["run_id"].dropna().nunique() if "run_id" in table else 0
    stamp = datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    intro = fragment("intro", stamp=stamp, folder=folder, tasks=len(table), ok=ok,
                     failed=len(table) - ok, runs=runs, version=info.get("cbv_cosim", "?"))
    histograms = "\n\n".join(fragment("histogram", number=i, path=_link(p, folder))
                             for i, p in enumerate(figures.histograms, start=1))
    name = Path(info["sweep_file"]).stem if info.get("sweep_file") else folder.name
    return template("report.md").substitute(
        name=name, intro=intro,
        swept=_swept(info, table, axes, len(_by_measure(stats, "daf"))),
        daf_table=_daf_table(stats, axes), extremes_table=_extremes_table(stats, axes),
        daf_figure=_daf_figure(figures, axes, folder), histograms=histograms,
        convergence=_convergence(figures, folder), failures=_failures(table, axes),
    ).rstrip() + "\n"


# --------------------------------------------------------------------------- HTML

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")
_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)]+)\)")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?( to [-+]?[\d.eE+-]+)?")


def _inline(text: str) -> str:
    """Escaped text with `code` and **bold**; inside code, nothing else is markup."""
    out = []
    for i, piece in enumerate(_CODE.split(text)):
        escaped = html.escape(piece, quote=False)
        out.append(f"<code>{escaped}</code>" if i % 2 else
                   _BOLD.sub(r"<strong>\1</strong>", escaped))
    return "".join(out)


def _cells(line: str) -> list[str]:
    inner = line.strip()[1:-1]
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def _html_table(lines: list[str]) -> str:
    head = "".join(f"<th>{_inline(c)}</th>" for c in _cells(lines[0]))
    body = []
    for line in lines[2:]:
        cells = "".join(f'<td class="num">{_inline(c)}</td>' if _NUMBER.fullmatch(c)
                        else f"<td>{_inline(c)}</td>" for c in _cells(line))
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _html_figure(lines: list[str], folder: Path) -> str:
    alt, src = _IMAGE.fullmatch(lines[0]).groups()
    data = base64.b64encode((folder / src).read_bytes()).decode("ascii")
    caption = _inline(" ".join(lines[1:]))
    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{caption}</figcaption></figure>")


def markdown_to_html(markdown: str, folder: Path) -> str:
    """The HTML body of the report's Markdown; images read from ``folder``, embedded."""
    out = []
    for block in re.split(r"\n\s*\n", markdown.strip()):
        lines = block.splitlines()
        if lines[0].startswith("#"):
            level = len(lines[0]) - len(lines[0].lstrip("#"))
            out.append(f"<h{level}>{_inline(lines[0][level:].strip())}</h{level}>")
        elif all(line.startswith("|") for line in lines):
            out.append(_html_table(lines))
        elif _IMAGE.fullmatch(lines[0]):
            out.append(_html_figure(lines, folder))
        elif lines[0].startswith("- "):
            items = re.split(r"\n- ", "\n" + block)[1:]
            out.append("<ul>" + "".join(f"<li>{_inline(' '.join(i.split()))}</li>"
                                        for i in items) + "</ul>")
        else:
            out.append(f"<p>{_inline(' '.join(block.split()))}</p>")
    return "\n".join(out)


def report_html(markdown: str, folder: Path) -> str:
    title = markdown.splitlines()[0].lstrip("# ").strip()
    return template("report.html").substitute(title=html.escape(title), css=CSS,
                                              body=markdown_to_html(markdown, folder))
