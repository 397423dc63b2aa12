"""The report's words: the text templates in ``templates/``, filled with computed values.

A template file holds named sections::

    # a comment line
    [section.name]
    One paragraph, wrapped at will: line breaks and runs of spaces are one space.
    $name is ``str(values["name"])``, ${name:.2f} is ``format(values["name"], ".2f")``
    and $$ a dollar sign.

    [other.section]
    - A section whose first line starts with "- " is a list;
      each "- " at the start of a line begins an item.

Section names are unique across the files. The code computes the numbers and
decides which sections apply; the templates hold the words.
"""

from __future__ import annotations

import re
import string
from functools import cache
from pathlib import Path

TEMPLATE_DIR = Path(__file__).with_name("templates")
_HEADER = re.compile(r"^\[([a-z0-9_.]+)\]\s*$")


class _Template(string.Template):
    # ${name:spec} carries a format spec, as in f-strings.
    braceidpattern = r"(?a:[_a-z][_a-z0-9]*)(?::[^{}]*)?"


class _Formatted:
    """``values`` seen by :class:`_Template`: ``"name:spec"`` -> ``format(value, spec)``."""

    def __init__(self, values: dict[str, object]):
        self.values = values

    def __getitem__(self, key: str) -> str:
        name, _, spec = key.partition(":")
        return format(self.values[name], spec)


@cache
def sections() -> dict[str, list[str]]:
    """Every section of every template file: name -> its lines (comments dropped)."""
    out: dict[str, list[str]] = {}
    for path in sorted(TEMPLATE_DIR.glob("*.txt")):
        current: list[str] | None = None
        for line in path.read_text(encoding="utf-8").splitlines():
            header = _HEADER.match(line)
            if header:
                name = header.group(1)
                if name in out:
                    raise ValueError(f"{path.name}: section [{name}] is defined twice")
                current = out[name] = []
            elif line.startswith("#"):
                continue
            elif current is not None:
                current.append(line)
            elif line.strip():
                raise ValueError(f"{path.name}: text before the first section: {line!r}")
    return out


def _section(name: str) -> list[str]:
    try:
        return sections()[name]
    except KeyError:
        raise KeyError(f"no template section [{name}] in {TEMPLATE_DIR}") from None


def _substitute(text: str, values: dict[str, object]) -> str:
    return _Template(" ".join(text.split())).substitute(_Formatted(values))


def fill(section: str, /, **values: object) -> str:
    """The paragraph of ``section`` with ``values`` in its placeholders."""
    return _substitute("\n".join(_section(section)), values)


def fill_items(section: str, /, **values: object) -> list[str]:
    """The items of the list ``section``, each with ``values`` in its placeholders."""
    items: list[list[str]] = []
    for line in _section(section):
        if line.startswith("- "):
            items.append([line[2:]])
        elif items:
            items[-1].append(line)
        elif line.strip():
            raise ValueError(f"template section [{section}] is not a list: {line!r}")
    return [_substitute("\n".join(item), values) for item in items]


def sentences(*parts: str) -> str:
    """Filled sections run together as one paragraph; empty parts are left out."""
    return " ".join(p for p in parts if p)
