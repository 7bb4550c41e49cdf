"""The results of a batch: a Parquet dataset, one folder of part files, one row per case.

Each part file (``part-000001.parquet``, ...) holds the rows of the cases that finished together
(one chunk), written by the process that runs the batch under a temporary name and moved into
place with :func:`os.replace`, so that a part is either whole or absent, whenever the batch stops.
A resumed batch reads the parts, skips the cases whose file and SHA-256 it finds there, and writes
new parts after them; a case found in several parts (its file changed between runs) counts by its
latest part. One batch writes to a folder at a time.

Columns (:data:`COLUMNS`; SI, the unit in the name): the case file (``case``: its path relative to
the folder, or as the list file names it), ``sha256`` of its bytes, ``status`` (``solved``,
``not_converged`` or ``failed``), ``message``, ``method``, the case's ``name``, per vehicle in
``[impact]``'s order its id, impact speed with the 95 % interval (``lo``, ``hi``; none for crash3)
and, for a synthetic case, the true impact speed from ``[solve.truth]`` (a fixed partner, an
``[[objects]]`` barrier or pole, has its id and no speeds); ``objective`` (the negative
log posterior at the optimum), ``fit_ok`` (no weighted residual beyond 4 sd), ``iterations``,
``warnings``, ``wall_time_s`` and ``compile_time_s`` of the case on its worker, the ``structure`` key
of its group and the ``worker`` (host:pid) that solved it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

STATUSES = ("solved", "not_converged", "failed")

_VEHICLE_COLUMNS = [
    ("id", "string"),
    ("impact_speed_mps", "float64"),
    ("impact_speed_lo_mps", "float64"),
    ("impact_speed_hi_mps", "float64"),
    ("true_impact_speed_mps", "float64"),
]

COLUMNS: list[tuple[str, str]] = [
    ("case", "string"),
    ("sha256", "string"),
    ("status", "string"),
    ("message", "string"),
    ("method", "string"),
    ("name", "string"),
    *[(f"vehicle_{n}_{name}", kind) for n in (1, 2) for name, kind in _VEHICLE_COLUMNS],
    ("objective", "float64"),
    ("fit_ok", "bool"),
    ("iterations", "int64"),
    ("warnings", "string"),
    ("wall_time_s", "float64"),
    ("compile_time_s", "float64"),
    ("structure", "string"),
    ("worker", "string"),
]
"""The columns of a results dataset and their Arrow types, in order."""

_PART = re.compile(r"^part-(\d+)\.parquet$")


def schema():
    """The Arrow schema of :data:`COLUMNS`."""
    import pyarrow as pa

    return pa.schema([(name, pa.type_for_alias(kind)) for name, kind in COLUMNS])


def part_files(folder: Path) -> list[tuple[int, Path]]:
    """The part files of a results folder with their sequence numbers, in order."""
    if not folder.is_dir():
        return []
    parts = []
    for path in folder.iterdir():
        match = _PART.match(path.name)
        if match:
            parts.append((int(match.group(1)), path))
    return sorted(parts)


def remove_temporary_files(folder: Path) -> None:
    """Remove the temporary files a stopped batch left (never a finished part)."""
    for path in folder.glob(".part-*.tmp"):
        path.unlink(missing_ok=True)


def write_part(folder: Path, sequence: int, rows: list[dict[str, Any]]) -> Path:
    """Write ``rows`` as part ``sequence`` of ``folder``, atomically; its path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{name: row.get(name) for name, _ in COLUMNS} for row in rows], schema())
    final = folder / f"part-{sequence:06d}.parquet"
    temporary = folder / f".part-{sequence:06d}.{os.getpid()}.tmp"
    pq.write_table(table, temporary)
    os.replace(temporary, final)
    return final


def read_results(folder: str | Path) -> list[dict[str, Any]]:
    """The rows of a results folder: for each case file its latest row, sorted by case file.

    Raises
    ------
    ValueError
        When ``folder`` is not a results folder (no part file), or a part file cannot be read as one
        (damaged, or another table), naming it.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = Path(folder)
    parts = part_files(folder)
    if not parts:
        raise ValueError(f"{folder}: no results (no part-*.parquet file)")
    latest: dict[str, dict[str, Any]] = {}
    for _, path in parts:
        try:
            table = pq.read_table(path, schema=schema())
        except (pa.ArrowException, OSError) as err:
            raise ValueError(
                f"{path}: not a readable part file of batch results ({err}); remove it, and a batch "
                "resumed in this folder solves its cases again"
            ) from None
        for row in table.to_pylist():
            latest.pop(row["case"], None)
            latest[row["case"]] = row
    return sorted(latest.values(), key=lambda row: row["case"])
