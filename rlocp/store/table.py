"""The sweep folder: its record ``sweep.json`` and its results table, one Parquet file per
finished cell, written atomically (``rlocp sweep`` and ``rlocp montecarlo`` write it).

Layout of a sweep folder ``DIR``::

    DIR/sweep.json               problem file and hash, the --vary specs, methods, one record per run
    DIR/table/<cell id>.parquet  one row per finished cell
    DIR/report.html, sweep-*.png the envelope report (:mod:`rlocp.sweep.report`)

``DIR/table/<cell id>.parquet`` holds one row. It is written to a hidden temporary file in the
same folder and renamed into place with :func:`os.replace`, so a reader (or a resumed sweep) sees
either the whole row or none of it, whatever kills the writer. :func:`read_rows` reads every
file together with pyarrow. The columns (docs/sweep.md):

- ``key``: the cell's identity, JSON of its method and parameters (resume skips a key present);
- ``param.<name>`` for every varied parameter (``param.spin``, ``param.T``, ...);
- every key of ``metrics.json`` (:data:`rlocp.simulation.metrics.METRIC_KEYS`);
- the bookkeeping of :data:`EXTRA_TYPES`: ``outcome``, ``plan_status``, ``plan_message``,
  ``solver_return_status``, ``solver_iterations``, ``cell_time``, ``cell_cpu_time``, ``worker``,
  ``finished``.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping

from rlocp.errors import InputError

#: The sweep's record and the table's folder in a sweep folder.
SWEEP_FILE = "sweep.json"
TABLE_DIR = "table"

#: Columns a sweep adds to the metrics, with their Arrow types.
EXTRA_TYPES = {
    "key": "string",
    "outcome": "string",  # success, a failure status, unreachable/invalid, error, worker-lost; docs/sweep.md
    "plan_status": "string", "plan_message": "string",
    "solver_return_status": "string",  # Ipopt's return status (OCP methods), else null
    "solver_iterations": "float",
    "cell_time": "float",  # s: variant, plan, simulation and metrics of the cell on its worker (wall clock)
    "cell_cpu_time": "float",  # s: the worker process's CPU time over the same span (one thread per worker)
    "worker": "string",  # the Dask worker's address or name
    "finished": "string",  # ISO 8601 UTC
}

#: Arrow types of the varied parameters' columns (every other ``param.*`` is float64).
PARAM_TYPES = {"phi0": "int", "grapple": "string"}


def _arrow_type(name: str, value):
    """The Arrow type of a column from its name and one value (None: the null type, which the
    reader promotes to the type other files give the column)."""
    import pyarrow as pa  # noqa: PLC0415
    if name.startswith("param."):
        return {"int": pa.int64(), "string": pa.string()}.get(PARAM_TYPES.get(name[len("param."):]), pa.float64())
    if name in EXTRA_TYPES:
        return {"string": pa.string(), "float": pa.float64()}[EXTRA_TYPES[name]]
    if value is None:
        return pa.null()
    if isinstance(value, bool):
        return pa.bool_()
    if isinstance(value, (int, float)):
        return pa.float64()
    if isinstance(value, str):
        return pa.string()
    if isinstance(value, (list, tuple)):
        return pa.list_(pa.float64())
    raise TypeError(f"table column {name!r}: cannot store a {type(value).__name__}")


def cell_key(params: Mapping[str, Any], method: str) -> str:
    """The identity of a cell: canonical JSON of its method and parameter values."""
    return json.dumps({"method": method, "params": dict(sorted(params.items()))}, sort_keys=True)


def cell_id(key: str) -> str:
    """A file-name-safe id of a cell key (the first 20 hex digits of its SHA-256)."""
    return hashlib.sha256(key.encode()).hexdigest()[:20]


def write_row(table_dir: str | Path, row: Mapping[str, Any]) -> Path:
    """Write one row as ``table_dir/<cell id>.parquet``, atomically (temporary file, then rename).

    Parameters
    ----------
    table_dir : str or Path
        The table folder (created).
    row : mapping
        Column name to value; must hold ``key``. Other values are floats (ints are stored as
        float64, apart from ``param.phi0``), bools, strings, lists of floats or None.

    Returns
    -------
    Path
        The file written. A row with the same key replaces the earlier one.
    """
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    table_dir = Path(table_dir)
    table_dir.mkdir(parents=True, exist_ok=True)
    fields, arrays = [], []
    for name in sorted(row):
        value = row[name]
        if isinstance(value, (list, tuple)):
            value = [None if v is None else float(v) for v in value]
        elif isinstance(value, int) and not isinstance(value, bool) and name != "param.phi0":
            value = float(value)
        typ = _arrow_type(name, value)
        fields.append(pa.field(name, typ))
        arrays.append(pa.array([value], type=typ))
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
    final = table_dir / f"{cell_id(row['key'])}.parquet"
    tmp = table_dir / f".{final.stem}.tmp-{os.getpid()}"
    pq.write_table(table, tmp)
    os.replace(tmp, final)
    return final


def _files(table_dir: Path) -> list[Path]:
    return sorted(table_dir.glob("*.parquet")) if table_dir.is_dir() else []


def read_table(table_dir: str | Path):
    """Every row of the table as one ``pyarrow.Table`` (None when there is none).

    Files written by different rlocp versions may lack columns; they are null there.
    """
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    tables = [pq.read_table(f) for f in _files(Path(table_dir))]
    if not tables:
        return None
    return pa.concat_tables(tables, promote_options="default")


def read_rows(table_dir: str | Path) -> list[dict]:
    """Every row of the table as a dict, ordered by key."""
    table = read_table(table_dir)
    rows = table.to_pylist() if table is not None else []
    return sorted(rows, key=lambda r: r["key"])


def done_keys(table_dir: str | Path) -> set[str]:
    """The keys of the cells already in the table (read from the ``key`` column only)."""
    import pyarrow.parquet as pq  # noqa: PLC0415
    return {k for f in _files(Path(table_dir)) for k in pq.read_table(f, columns=["key"]).column("key").to_pylist()}


def is_sweep_folder(folder: str | Path) -> bool:
    """True if ``folder`` was written by ``rlocp sweep`` (it has ``sweep.json``)."""
    return (Path(folder) / SWEEP_FILE).is_file()


def read_sweep_file(folder: str | Path) -> dict:
    """``DIR/sweep.json`` as a dict; :class:`InputError` if ``folder`` is not a sweep folder."""
    f = Path(folder) / SWEEP_FILE
    if not f.is_file():
        raise InputError(f"{folder} is not an rlocp sweep folder (no {SWEEP_FILE})")
    return json.loads(f.read_text())


def write_sweep_file(folder: str | Path, record: Mapping) -> None:
    """Write ``record`` as ``DIR/sweep.json``, atomically (temporary file, then rename)."""
    path = Path(folder) / SWEEP_FILE
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}"
    tmp.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)
