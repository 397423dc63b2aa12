"""The paper report as Markdown and as one self-contained HTML file.

The report is a list of blocks (headings, paragraphs, lists, tables, figures)
rendered twice: to Markdown that links the PNGs beside it, and to HTML with the
PNGs embedded as base64, so the HTML file can be mailed on its own. Inline
markup in the text is limited to `code` and **bold**.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Cell:
    """A table cell: Markdown text, optional richer HTML, and a CSS class."""

    md: str
    html: str | None = None
    cls: str = ""


@dataclass
class Heading:
    level: int
    text: str


@dataclass
class Para:
    text: str
    cls: str = ""


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Table:
    header: list[str]
    rows: list[list[str | Cell]]
    caption: str = ""
    cls: str = ""


@dataclass
class Image:
    path: Path  # the PNG, beside the report
    caption: str
    title: str = ""


@dataclass
class Report:
    title: str
    blocks: list = field(default_factory=list)

    def add(self, *blocks) -> None:
        self.blocks.extend(blocks)


# ----------------------------------------------------------------- Markdown


def _md_cell(c: str | Cell) -> str:
    text = c.md if isinstance(c, Cell) else str(c)
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(report: Report) -> str:
    out = [f"# {report.title}", ""]
    for b in report.blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            out += [f"> {b.text}" if b.cls == "banner" else b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {item}" for item in b.items] + [""]
        elif isinstance(b, Table):
            if b.caption:
                out += [f"*{b.caption}*", ""]
            out.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            out.append("|" + "|".join("---" for _ in b.header) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("")
        elif isinstance(b, Image):
            out += [f"![{b.title or b.path.stem}]({b.path.name})", "", f"*{b.caption}*", ""]
    return "\n".join(out).rstrip() + "\n"


# ----------------------------------------------------------------- HTML

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")

CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1.5em; color: #222; line-height: 1.45; }
h1 { font-size: 1.7em; border-bottom: 2px solid #ccc; padding-bottom: .2em; }
h2 { font-size: 1.35em; margin-top: 2em; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.1em; margin-top: 1.5em; }
code { background: #f3f3f3; padding: 0 .25em; border-radius: 3px; font-size: .92em; }
table { border-collapse: collapse; margin: .8em 0 1.4em; font-size: .86em; }
th, td { border: 1px solid #ccc; padding: .25em .5em; vertical-align: top; }
th { background: #f0f0f0; text-align: center; }
td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
td .paper { color: #666; font-size: .9em; display: block; }
td.good { background: #e3f4e1; } td.fair { background: #fbf3d5; } td.poor { background: #f8dcdc; }
td.na { background: #eee; }
td.confirmed { background: #e3f4e1; font-weight: bold; }
td.partly { background: #fbf3d5; font-weight: bold; }
td.not { background: #f8dcdc; font-weight: bold; }
caption { caption-side: top; text-align: left; font-style: italic; padding: .3em 0; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; margin-top: .3em; }
.banner { background: #fff4d6; border-left: 4px solid #e0a800; padding: .6em 1em; }
.legend span { padding: 0 .5em; margin-right: .5em; }
"""


def _inline(text: str) -> str:
    s = html.escape(text, quote=False)
    s = _CODE.sub(r"<code>\1</code>", s)
    return _BOLD.sub(r"<strong>\1</strong>", s)


def _html_cell(c: str | Cell, tag: str = "td") -> str:
    if isinstance(c, Cell):
        body = c.html if c.html is not None else _inline(c.md)
        cls = f' class="{c.cls}"' if c.cls else ""
        return f"<{tag}{cls}>{body}</{tag}>"
    return f"<{tag}>{_inline(str(c))}</{tag}>"


def _png_data(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode("ascii")


def to_html(report: Report) -> str:
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{html.escape(report.title)}</title>", f"<style>{CSS}</style>", "</head>",
           "<body>", f"<h1>{_inline(report.title)}</h1>"]
    for b in report.blocks:
        if isinstance(b, Heading):
            level = min(6, b.level)
            anchor = re.sub(r"[^a-z0-9]+", "-", b.text.lower()).strip("-")
            out.append(f'<h{level} id="{anchor}">{_inline(b.text)}</h{level}>')
        elif isinstance(b, Para):
            cls = f' class="{b.cls}"' if b.cls else ""
            out.append(f"<p{cls}>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            cls = f' class="{b.cls}"' if b.cls else ""
            parts = [f"<table{cls}>"]
            if b.caption:
                parts.append(f"<caption>{_inline(b.caption)}</caption>")
            parts.append("<thead><tr>" + "".join(_html_cell(h, "th") for h in b.header)
                         + "</tr></thead><tbody>")
            parts += ["<tr>" + "".join(_html_cell(c) for c in row) + "</tr>" for row in b.rows]
            parts.append("</tbody></table>")
            out.append("\n".join(parts))
        elif isinstance(b, Image):
            alt = html.escape(b.title or b.path.stem)
            out.append(f'<figure><img alt="{alt}" src="data:image/png;base64,'
                       f'{_png_data(b.path)}"><figcaption>{_inline(b.caption)}</figcaption>'
                       "</figure>")
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"


def write_report(report: Report, md_path: Path, html_path: Path) -> None:
    md_path.write_text(to_markdown(report), encoding="utf-8")
    html_path.write_text(to_html(report), encoding="utf-8")
