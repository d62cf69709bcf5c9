"""A campaign's folder: its journal of finished runs and the results table.

``runs.jsonl`` gets one JSON line per finished run, flushed as each run finishes, so a
campaign stopped by Ctrl-C, a crash or ``kill -9`` keeps every finished row; a line cut
short by a kill is dropped on the next read (``--resume`` runs that run again).
``results.parquet`` is the table made from the journal (one row per run, sorted by run
id), rewritten whole (atomically) as the campaign goes and at its end.
"""
from __future__ import annotations

import json
import math
import os

from mjauv._atomic import atomic_path

JOURNAL = "runs.jsonl"
TABLE = "results.parquet"
FIRST_COLUMNS = ("run_id", "cell", "replicate", "seed")
STATUSES = ("ok", "expect_failed", "diverged", "error")


def _finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class Journal:
    """Append-only record of finished runs (one JSON object a line)."""

    def __init__(self, folder):
        self.path = os.path.join(folder, JOURNAL)

    def read(self) -> list[dict]:
        """The rows written so far; a last line cut short is left out and cut off the file
        (so the next append starts on a fresh line)."""
        if not os.path.exists(self.path):
            return []
        rows, good = [], 0
        with open(self.path, "rb") as f:
            for line in f:
                if not line.endswith(b"\n"):
                    break
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError:
                    break
                good += len(line)
        if good != os.path.getsize(self.path):
            with open(self.path, "r+b") as f:
                f.truncate(good)
        return rows

    def open(self):
        self._file = open(self.path, "a", encoding="utf-8")
        return self

    def append(self, row: dict) -> None:
        self._file.write(json.dumps({k: _finite(v) for k, v in row.items()},
                                    allow_nan=False) + "\n")
        self._file.flush()

    def close(self) -> None:
        f = getattr(self, "_file", None)
        if f is not None and not f.closed:
            f.flush()
            os.fsync(f.fileno())
            f.close()


def frame(rows: list[dict], axis_columns=()):
    """The results table (pandas DataFrame) of journal rows, sorted by run id, one row per
    run id (a run journaled twice keeps its first row).  Columns: run id, cell,
    replicate, seed, the axes, the draws (``draw.*``), status, message, passed, wall time,
    the summary metrics (``metric.*``, float, NaN where absent), the expectations'
    pass flags (``expect.*``, nullable boolean) and the channel counts (``channel.*``)."""
    import pandas as pd
    seen, unique = set(), []
    for r in rows:
        if r["run_id"] not in seen:
            seen.add(r["run_id"])
            unique.append(r)
    unique.sort(key=lambda r: r["run_id"])
    columns: list[str] = [*FIRST_COLUMNS, *axis_columns]
    groups = {"draw.": [], "metric.": [], "expect.": [], "channel.": []}
    for r in unique:
        for k in r:
            for prefix, names in groups.items():
                if k.startswith(prefix) and k not in names:
                    names.append(k)
    columns += sorted(groups["draw."]) + ["status", "message", "passed", "wall_time_s"]
    columns += sorted(groups["metric."]) + sorted(groups["expect."]) + sorted(groups["channel."])
    table = pd.DataFrame.from_records(unique, columns=columns)
    for c in FIRST_COLUMNS:
        table[c] = table[c].astype("int64")
    for c in groups["metric."] + ["wall_time_s"]:
        table[c] = pd.to_numeric(table[c], errors="coerce").astype("float64")
    for c in groups["expect."]:
        table[c] = table[c].astype("boolean")
    table["passed"] = table["passed"].astype(bool)
    table["status"] = table["status"].astype(str)
    table["message"] = table["message"].astype(object).where(table["message"].notna(), None)
    return table.reset_index(drop=True)


def write_table(table, folder) -> str:
    path = os.path.join(folder, TABLE)
    with atomic_path(path) as tmp:
        table.to_parquet(tmp, index=False)
    return path


def read_table(folder):
    """The results table of a campaign folder (pandas DataFrame)."""
    import pandas as pd
    return pd.read_parquet(os.path.join(folder, TABLE))
