"""The summary CSVs of the batches, written and read here only: ``compare``'s and
``sweep``'s (one row per solve, :data:`SUMMARY_COLUMNS`), and ``codesign``'s summary and
landscape (the columns of their first row).

Floats are written with ``repr`` (they read back exactly), None as an empty field; a
summary is read back as strings (``csv.DictReader``).
"""
from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

from models import JOINTS
from biped_fileio import atomic_write_text

SUMMARY_COLUMNS = (["knee", "gait", "criterion", "param", "value", "speed", "step", "slope", "stair", "intervals", "status",
                    "success",
                    "cost"] + [f"share_{j}" for j in JOINTS] + [f"peak_{j}" for j in JOINTS]
                   + ["work", "iterations", "solve_time", "start", "verified", "local_error",
                      "closed_loop_error", "csv"])


def rows_csv(rows: list[dict], columns: Sequence[str] | None = None) -> str:
    """The rows as CSV text: ``columns`` (default: the first row's keys; no rows and no
    columns: empty), floats by ``repr``, None empty."""
    columns = columns if columns is not None else list(rows[0]) if rows else None
    if columns is None:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, columns, lineterminator="\n")
    w.writeheader()
    w.writerows({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()}
                for r in rows)
    return buf.getvalue()


def write_rows(rows: list[dict], path: Path, columns: Sequence[str] | None = None) -> None:
    """:func:`rows_csv` written to ``path`` atomically."""
    atomic_write_text(path, rows_csv(rows, columns))


def write_summary(rows: list[dict], path: Path) -> None:
    """A ``compare`` or ``sweep`` summary: one row per solve, :data:`SUMMARY_COLUMNS`."""
    write_rows(rows, path, SUMMARY_COLUMNS)


def read_summary(path: Path) -> list[dict]:
    """A summary CSV's rows, each {column: text}."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
