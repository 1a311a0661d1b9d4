"""The result store: what rlocp writes to disk and reads back, each layout in one module.

- :mod:`rlocp.store.folder`: the results folder of ``rlocp solve`` (``run.json``, each method's
  ``plan.npz``, ``sim.npz``, ``metrics.json``, ``solver.json``), written atomically;
- :mod:`rlocp.store.table`: the sweep folder of ``rlocp sweep`` and ``rlocp montecarlo``
  (``sweep.json`` and one Parquet row per cell, each written atomically).

The runner, the report, the export, the sweep and the Monte Carlo read and write through these
functions, so they cannot disagree on a name.
"""

from rlocp.store.folder import (
    COMPARISON_FOLDER, METRICS_FILE, PLAN_FILE, RUN_FILE, SIM_FILE, SOLVER_FILE, VIEW_FILE, check_out_dir,
    is_results_folder, load_results, missing_parents, publish, read_arrays, read_method, read_run, remove_empty,
    temp_folder, write_json, write_method,
)
from rlocp.store.table import (
    SWEEP_FILE, TABLE_DIR, cell_id, cell_key, done_keys, is_sweep_folder, read_rows, read_sweep_file, read_table,
    write_row, write_sweep_file,
)

__all__ = [
    "COMPARISON_FOLDER", "METRICS_FILE", "PLAN_FILE", "RUN_FILE", "SIM_FILE", "SOLVER_FILE", "VIEW_FILE",
    "check_out_dir", "is_results_folder", "load_results", "missing_parents", "publish", "read_arrays",
    "read_method", "read_run", "remove_empty", "temp_folder", "write_json", "write_method",
    "SWEEP_FILE", "TABLE_DIR", "cell_id", "cell_key", "done_keys", "is_sweep_folder", "read_rows",
    "read_sweep_file", "read_table", "write_row", "write_sweep_file",
]
