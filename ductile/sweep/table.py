"""The results table of a sweep: ``results.jsonl`` (the record) and ``results.csv`` (for spreadsheets).

JSON lines keep each value's type (numbers, strings, lists such as an
overridden vector, null for a missing result) and a failing case's error
message intact, need no dependency beyond the standard library, and are read
back by :func:`read_table` (``ductile sweep plot``) and by pandas
(``pandas.read_json(path, lines=True)``). The CSV holds the same rows and
columns (lists as JSON text, null as an empty cell).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Callable

from ..errors import InputError, MissingFileError
from ..output.ownership import replace_atomically

__all__ = ["TABLE_JSONL", "TABLE_CSV", "columns", "write_table", "read_table"]

TABLE_JSONL = "results.jsonl"
TABLE_CSV = "results.csv"


def columns(rows: list[dict]) -> list[str]:
    """Column names in first-seen order over all rows."""
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def write_table(sweep_dir: str | Path, rows: list[dict], cols: list[str] | None = None,
                put: Callable[[str, Callable[[Path], object]], Path] | None = None) -> tuple[Path, Path]:
    """Write the rows (sorted by case) as ``results.jsonl`` and ``results.csv``; returns both paths.

    Each file is written atomically: to a temporary name beside it that
    carries the process id, then renamed. ``put(name, write)`` does the
    writing when given (a sweep directory's :meth:`~ductile.sweep.directory.SweepDirectory.put`,
    which also enters the file in its manifest).
    """
    d = Path(sweep_dir)
    rows = sorted(rows, key=lambda r: r["case"])
    cols = cols or columns(rows)
    put = put or (lambda rel, write: replace_atomically(d / rel, write))
    jl = "".join(json.dumps({c: r.get(c) for c in cols}) + "\n" for r in rows)
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else json.dumps(r[c]) if isinstance(r[c], (list, dict))
                    else r[c] for c in cols])
    pj = put(TABLE_JSONL, lambda p: p.write_text(jl))
    pc = put(TABLE_CSV, lambda p: p.write_text(buf.getvalue(), newline=""))
    return pj, pc


def read_table(sweep_dir: str | Path) -> list[dict]:
    """Rows of ``SWEEP_DIR/results.jsonl``.

    Raises
    ------
    MissingFileError
        When the directory holds no results table.
    InputError
        A line that is not a JSON object with a ``case`` number (file and line named).
    """
    p = Path(sweep_dir) / TABLE_JSONL
    if not p.is_file():
        raise MissingFileError(f"{sweep_dir} holds no {TABLE_JSONL}: not a sweep directory (run `ductile sweep` "
                                f"first)")
    rows = []
    with open(p) as fh:
        for i, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                r = json.loads(line)
            except ValueError as e:
                raise InputError(f"{p}:{i}: not a JSON line ({e}): the table is damaged; `ductile sweep ... "
                                 f"--resume` writes it again from the case folders") from None
            if not isinstance(r, dict) or not isinstance(r.get("case"), int):
                raise InputError(f"{p}:{i}: a row must be a JSON object with an integer \"case\", got "
                                 f"{type(r).__name__}: the table is damaged; `ductile sweep ... --resume` writes it "
                                 f"again from the case folders")
            rows.append(r)
    return rows
