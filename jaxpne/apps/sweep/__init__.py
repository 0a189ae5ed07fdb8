"""Sweeps: a grid file of problems x settings x planners, run locally or on a Dask cluster, rows to CSV.

    grid = load_grid("data/grids/compare.toml")
    run_sweep(grid, "data/compare_rows.csv")                         # process pool, all cores
    run_sweep(grid, "data/compare_rows.csv", cluster="tcp://host:8786")  # a Dask scheduler

See docs/sweep.md.
"""

from jaxpne.apps.sweep.grid import Cell, Grid, ProblemSpec, load_grid
from jaxpne.apps.sweep.planners import OUTCOME_FIELDS, PEERS, ROW_FIELDS, run_cell
from jaxpne.apps.sweep.rows import RowWriter, latest_rows, read_rows
from jaxpne.apps.sweep.runner import SweepOutcome, run_sweep

__all__ = ["Cell", "Grid", "ProblemSpec", "load_grid", "run_cell", "run_sweep", "read_rows", "latest_rows", "RowWriter",
           "SweepOutcome", "ROW_FIELDS", "OUTCOME_FIELDS", "PEERS"]
