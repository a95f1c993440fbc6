"""Measurement tables as CSV: rows of dicts with the union of their keys, read back typed."""

from __future__ import annotations

import csv
from pathlib import Path


def parse_value(text: str):
    """A CSV cell or a KEY=VALUE option value as bool, int, float or str."""
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_params(items: list[str]) -> dict:
    """KEY=VALUE options (e.g. ``--param law=paper``) as a dict of typed values."""
    return {k: parse_value(v) for k, v in (item.split("=", 1) for item in items)}


def read_rows(path: Path) -> list[dict]:
    """Rows of a CSV written by :func:`write_rows`, numbers and booleans restored."""
    with open(path, newline="") as f:
        return [{k: parse_value(v) for k, v in row.items() if v != ""} for row in csv.DictReader(f)]


def write_rows(rows: list[dict], path: Path, columns: list[str] | None = None) -> None:
    """All rows; the given columns first, then the other keys of the rows sorted.

    Missing values are left empty.
    """
    first = list(columns or [])
    keys = first + sorted({k for r in rows for k in r} - set(first))
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, keys)
        writer.writeheader()
        writer.writerows(rows)


def markdown_table(head: list[str], rows: list[list]) -> list[str]:
    """A markdown table as lines: a header, its rule and one line per row (cells as str)."""
    lines = ["| " + " | ".join(str(h) for h in head) + " |", "|" + " --- |" * len(head)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
