"""The results store of a sweep folder: rows on disk as they complete, one table at the end.

    DIR/parts/<run>-<n>.parquet    the rows of one batch of finished tasks, as they come
    DIR/results.parquet (.csv)     one row per task of the sweep, in task order

Every file appears whole or not at all: written beside its final name, flushed to
the disk (fsync), then renamed over it. A process killed at any moment (SIGKILL
included) leaves every row it wrote readable and at most a hidden ``.*.partial``
file, which the next run removes. A row is keyed by its task's ``task_id`` (the
hash of its scenario as run and of the project's version, see ``plan.task_id``),
so a second run knows which tasks already have an ``ok`` row and computes only
the others. At the end the parts are compacted: for each task the row that counts
(an ``ok`` row over an ``error`` row, the later one among equals) goes to
``results.parquet`` and the parts are merged into one.

Only the client writes here; a lock file keeps a second ``cbv sweep`` out of a
folder while one runs. pandas and pyarrow are imported when a store is used.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cbv_cosim.errors import InputError, RunError
from cbv_cosim.sweep.plan import Task
from cbv_cosim.sweep.worker import MEASURES

if os.name == "posix":
    import fcntl
else:  # pragma: no cover - elsewhere the folder is not locked
    fcntl = None

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    import pyarrow as pa

PARTS_DIR = "parts"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"  # the same table, for tools without a parquet reader
LOCK_FILE = ".lock"
METADATA_KEY = b"cbv_sweep"  # the sweep's description (plan.sweep_info), in the parquet file
ID_COLUMNS = ("task_id", "run_id")
STAGED_SUFFIX = ".partial"


def new_run_id() -> str:
    """The name of one ``cbv sweep`` invocation: its start (UTC, to the millisecond, so
    that names sort as the runs came: the lock keeps two runs from starting together)
    and a random tail."""
    now = datetime.now(UTC)
    return f"{now:%Y%m%dT%H%M%S}{now.microsecond // 1000:03d}Z-{uuid.uuid4().hex[:6]}"


def _fsync(path: Path, flags: int = os.O_RDONLY) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomically(writers: Mapping[Path, Callable[[Path], None]]) -> list[Path]:
    """Write each file (``writer(temporary path)``) beside its final name, flush them
    to the disk, then rename them all over their final names: each file is whole or
    absent, and an error in any writer leaves every old file as it was."""
    staged: list[tuple[Path, Path]] = []
    try:
        for final, write in writers.items():
            # A fresh name, created by the writer: the file gets the usual permissions.
            tmp = final.with_name(f".{final.name}.{uuid.uuid4().hex[:8]}{STAGED_SUFFIX}")
            staged.append((tmp, final))
            write(tmp)
            _fsync(tmp)
        for tmp, final in staged:
            os.replace(tmp, final)
        for folder in {final.parent for _, final in staged}:
            _fsync(folder)  # the renames themselves reach the disk
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return [final for _, final in staged]


def _part_schema() -> pa.Schema:
    import pyarrow as pa

    return pa.schema([
        ("task_id", pa.string()), ("run_id", pa.string()), ("task", pa.int64()),
        ("seed", pa.int64()), ("labels", pa.string()),  # axis values as JSON, for reading
        ("status", pa.string()), ("error", pa.string()),
        *((m, pa.float64()) for m in MEASURES),
    ])


def save_table(table: pd.DataFrame, out_dir: str | Path,
               info: Mapping[str, Any] | None = None) -> list[Path]:
    """Write ``results.parquet`` (with ``info`` in its metadata) and ``results.csv``,
    each whole or not at all."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    if info is not None:
        metadata = {**(arrow.schema.metadata or {}),
                    METADATA_KEY: json.dumps(info, default=str).encode("utf-8")}
        arrow = arrow.replace_schema_metadata(metadata)
    return write_atomically({
        out_dir / RESULTS_PARQUET: lambda p: pq.write_table(arrow, p),
        out_dir / RESULTS_CSV: lambda p: table.to_csv(p, index=False),
    })


def read_results(out_dir: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The table of a sweep folder and the description of the sweep it holds."""
    import pyarrow.parquet as pq

    path = Path(out_dir) / RESULTS_PARQUET
    if not path.is_file():
        raise InputError(f"{path} not found: the folder of a finished cbv sweep has it "
                         f"(cbv sweep SWEEP.toml --out {out_dir})", "DIR")
    try:
        arrow = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not a readable parquet table ({exc})", "DIR") from None
    missing = [c for c in ("task", "seed", "status", "error", "daf") if c not in arrow.schema.names]
    if missing:
        raise InputError(f"{path} is not a cbv sweep table: no column {missing[0]!r}", "DIR")
    raw = (arrow.schema.metadata or {}).get(METADATA_KEY)
    info = json.loads(raw) if raw else {}
    return arrow.to_pandas(), info


class ResultStore:
    """The rows of one sweep folder, written by one run (``run_id``) at a time."""

    def __init__(self, out_dir: str | Path, run_id: str | None = None):
        self.out_dir = Path(out_dir)
        self.parts = self.out_dir / PARTS_DIR
        self.run_id = run_id or new_run_id()
        self._written = 0  # part files this run wrote

    @contextmanager
    def locked(self) -> Iterator[ResultStore]:
        """Hold the folder for this run; a second sweep into it fails in one line."""
        self.parts.mkdir(parents=True, exist_ok=True)
        with open(self.out_dir / LOCK_FILE, "a+b") as handle:
            if fcntl is not None:
                try:
                    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    raise RunError(f"another cbv sweep is writing to {self.out_dir}; wait for "
                                   "it to end or give another --out") from None
            # What a killed run was writing: a part, or the table at the end.
            for stale in [*self.parts.glob(f".*{STAGED_SUFFIX}"),
                          *self.out_dir.glob(f".results.*{STAGED_SUFFIX}")]:
                stale.unlink(missing_ok=True)
            yield self

    def forget(self) -> None:
        """Drop every row of earlier runs (``--fresh``)."""
        shutil.rmtree(self.parts)
        for name in (RESULTS_PARQUET, RESULTS_CSV):
            (self.out_dir / name).unlink(missing_ok=True)
        self.parts.mkdir(parents=True, exist_ok=True)

    def _part_files(self) -> list[Path]:
        # By name: run ids start with their time, so later rows come later.
        return sorted(self.parts.glob("*.parquet"))

    def _read(self, columns: Sequence[str] | None = None) -> tuple[pa.Table, list[Path]]:
        import pyarrow as pa
        import pyarrow.parquet as pq

        files = self._part_files()
        tables = []
        for path in files:
            try:
                tables.append(pq.read_table(path, columns=columns))
            except (OSError, ValueError) as exc:
                raise RunError(f"cannot read {path} ({exc}); remove it and run the sweep "
                               "again to compute its rows anew") from None
        schema = _part_schema()
        if columns is not None:
            schema = pa.schema([schema.field(c) for c in columns])
        return pa.concat_tables([schema.empty_table(), *tables],
                                promote_options="default"), files

    def done(self) -> set[str]:
        """The task ids that have an ``ok`` row."""
        import pyarrow.compute as pc

        rows, _ = self._read(["task_id", "status"])
        ok = rows.filter(pc.equal(rows["status"], "ok"))
        return set(ok["task_id"].to_pylist())

    def append(self, finished: Sequence[tuple[Task, Mapping[str, Any]]]) -> Path:
        """One part file with the rows of ``finished`` (task, outcome of ``run_task``)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = [{"task_id": task.task_id, "run_id": self.run_id, "task": task.index,
                 "seed": task.seed, "labels": json.dumps(task.labels, default=str), **outcome}
                for task, outcome in finished]
        arrow = pa.Table.from_pylist(rows, schema=_part_schema())
        self._written += 1
        path = self.parts / f"{self.run_id}-{self._written:06d}.parquet"
        write_atomically({path: lambda p: pq.write_table(arrow, p)})
        return path

    def compact(self, tasks: Sequence[Task], info: Mapping[str, Any]) -> tuple[
            pd.DataFrame, list[Path]]:
        """Write the table of ``tasks`` (one row each, in task order) and merge the parts;
        returns the table and the files written."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows, files = self._read()
        best = _best_rows(rows.to_pandas())
        table = results_table(tasks, best)
        written = save_table(table, self.out_dir, info)
        if len(files) > 1:  # one file holds the rows of every task this folder has seen
            merged = self.parts / f"{self.run_id}-compact.parquet"
            kept = pa.Table.from_pandas(best, schema=rows.schema, preserve_index=False)
            write_atomically({merged: lambda p: pq.write_table(kept, p)})
            for path in files:
                if path != merged:
                    path.unlink(missing_ok=True)
        return table, written


def _best_rows(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per task id: an ``ok`` row over an ``error`` row, the later among equals."""
    order = rows.assign(_ok=rows["status"] == "ok", _at=range(len(rows)))
    order = order.sort_values(["_ok", "_at"], ascending=False, kind="stable")
    return order.drop_duplicates("task_id").drop(columns=["_ok", "_at"]).sort_values(
        "task_id", kind="stable").reset_index(drop=True)


def results_table(tasks: Sequence[Task], best: pd.DataFrame) -> pd.DataFrame:
    """The table of the sweep: the tasks as planned now (index, axis values, seed) with
    the row that counts for each; ``status = "missing"`` where no run left one."""
    import pandas as pd

    axes = list(tasks[0].labels) if tasks else []
    plan = pd.DataFrame([{"task": t.index, **t.labels, "seed": t.seed, "task_id": t.task_id}
                         for t in tasks], columns=["task", *axes, "seed", "task_id"])
    measured = best[["task_id", "run_id", "status", "error", *MEASURES]]
    table = plan.merge(measured, on="task_id", how="left", validate="many_to_one", sort=False)
    missing = table["status"].isna()
    table.loc[missing, "status"] = "missing"
    table.loc[missing, "error"] = "no row: the sweep was interrupted before this task ended"
    columns = ["task", *axes, "seed", "status", "error", *MEASURES, *ID_COLUMNS]
    table = table[columns].astype({"status": "string", "error": "string", "task_id": "string",
                                   "run_id": "string"})
    return table.astype({m: "float64" for m in MEASURES}).reset_index(drop=True)
