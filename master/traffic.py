"""Traffic files: one CSV row per vehicle (MODEL.md section 12, scenarios/README.md).

A traffic file holds measured or generated traffic: a header naming its columns,
then one row per vehicle. The columns are the keys of a ``[[vehicles]]`` table
(``entry_time``, ``direction``, ``speed``, ``type``, ``m_v``, ``tire.model``,
``road.seed``, ...); ``entry_time``, ``direction`` and ``speed`` are required, the
others optional (an empty cell takes the default). This module reads the text: the
cells become typed ``[[vehicles]]`` tables, and every problem of the file's shape
(a missing column, a cell that is not a number) is one line naming the file, the
row and the column. The values are checked by the scenario, as any table.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from cbv_cosim.errors import InputError

REQUIRED = ("entry_time", "direction", "speed")
MAX_ROWS = 100_000  # far above any bridge's traffic in one run; the run budget checks the rest


class TrafficError(InputError):
    """A traffic file the project cannot read; one line naming the file, row and column."""


@dataclass(frozen=True)
class TrafficRow:
    number: int  # vehicle row, from 1 (the header is not counted)
    line: int  # line in the file
    table: dict[str, Any]  # a [[vehicles]] table


def _cell(text: str, kind: str, where: str) -> Any:
    if kind == "string":
        return text
    try:
        value = float(text)
    except ValueError:
        word = "an integer" if kind == "integer" else "a number"
        raise TrafficError(f"{where}: {text!r} is not {word}", "traffic.file") from None
    if not math.isfinite(value):
        raise TrafficError(f"{where}: {text!r} must be a finite number", "traffic.file")
    if kind == "integer":
        if value != int(value):
            raise TrafficError(f"{where}: {text!r} is not an integer", "traffic.file")
        return int(value)
    return value


def read_traffic(path: str | Path, columns: Mapping[str, str]) -> list[TrafficRow]:
    """The rows of a traffic file; ``columns``: each allowed column's kind
    (``number``, ``integer`` or ``string``)."""
    name = str(path)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            lines = list(csv.reader(fh))
    except FileNotFoundError:
        raise TrafficError(f"traffic file {name!r} not found", "traffic.file") from None
    except UnicodeDecodeError as exc:
        raise TrafficError(f"traffic file {name!r}: not UTF-8 text (byte "
                           f"{exc.object[exc.start]:#04x} at position {exc.start})",
                           "traffic.file") from None
    except (OSError, csv.Error) as exc:
        raise TrafficError(f"traffic file {name!r}: {getattr(exc, 'strerror', None) or exc}",
                           "traffic.file") from None
    numbered = [(i, [c.strip() for c in row]) for i, row in enumerate(lines, start=1)
                if any(c.strip() for c in row) and not row[0].lstrip().startswith("#")]
    if not numbered:
        raise TrafficError(f"{name}: empty traffic file: expected a header "
                           f"({', '.join(REQUIRED)}, ...) and one row per vehicle",
                           "traffic.file")
    header_line, header = numbered[0]
    for column in header:
        if column not in columns:
            near = get_close_matches(column, list(columns), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise TrafficError(f"{name}: line {header_line}: {column!r} is not a traffic "
                               f"column (a [[vehicles]] key){hint}", "traffic.file")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise TrafficError(f"{name}: the header lacks the column{'s' if len(missing) > 1 else ''}"
                           f" {', '.join(missing)}", "traffic.file")
    if len(set(header)) != len(header):
        twice = next(c for c in header if header.count(c) > 1)
        raise TrafficError(f"{name}: line {header_line}: column {twice!r} appears twice",
                           "traffic.file")
    rows = numbered[1:]
    if not rows:
        raise TrafficError(f"{name}: no vehicle rows after the header", "traffic.file")
    if len(rows) > MAX_ROWS:
        raise TrafficError(f"{name}: {len(rows)} rows, more than {MAX_ROWS} vehicles",
                           "traffic.file")
    out = []
    for number, (line, cells) in enumerate(rows, start=1):
        where = f"{name}: row {number} (line {line})"
        if len(cells) > len(header):
            raise TrafficError(f"{where}: {len(cells)} cells, the header has {len(header)} "
                               "columns", "traffic.file")
        table: dict[str, Any] = {}
        for k, column in enumerate(header):
            text = cells[k] if k < len(cells) else ""
            if not text:
                if column in REQUIRED:
                    raise TrafficError(f"{where}, column {column}: missing (required)",
                                       "traffic.file")
                continue
            value = _cell(text, columns[column], f"{where}, column {column}")
            head, dot, rest = column.partition(".")
            if dot:
                table.setdefault(head, {})[rest] = value
            else:
                table[column] = value
        out.append(TrafficRow(number, line, table))
    return out


__all__ = ["REQUIRED", "TrafficError", "TrafficRow", "read_traffic"]
