"""Run a grid's cells that the rows file does not have yet, locally or on a Dask cluster.

Local (default): a process pool sized to the cores (each worker waits on one planner process).
Cluster: ``address`` of a running Dask ``distributed`` scheduler; each cell is one task, run by
:func:`jaxpne.apps.sweep.planners.run_cell` on a worker, which starts the planner there. Either way the
rows come back to this process, which alone appends them, so the rows file has one writer.
"""

from __future__ import annotations

import multiprocessing
import os
from dataclasses import dataclass

from jaxpne.core.errors import PlanningInputError
from jaxpne.apps.sweep.grid import Cell, Grid
from jaxpne.apps.sweep.planners import run_cell
from jaxpne.apps.sweep.rows import RowWriter


@dataclass
class SweepOutcome:
    total: int  # cells of the grid (after the filters)
    skipped: int  # already in the rows file
    ran: list[str]  # keys run now, in completion order


def _local(cells: list[Cell], workers: int):
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn: a fresh interpreter per worker, never a fork of a process that may hold threads.
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = [pool.submit(run_cell, c) for c in cells]
        for f in as_completed(futures):
            yield f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _check_listening(address: str) -> None:
    """Fail in seconds, not after Dask's connect timeout, when nothing listens at a tcp address."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme != "tcp" or parts.hostname is None or parts.port is None:
        return  # tls://, inproc:// ...: left to Dask
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=5).close()
    except OSError as e:
        raise PlanningInputError(f"cannot reach a Dask scheduler at {address!r}: {e}", "--cluster") from None


def _cluster(cells: list[Cell], address: str):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise PlanningInputError("the cluster executor needs Dask: pip install -e '.[sweep]'", "--cluster") from None
    _check_listening(address)
    try:
        client = Client(address, timeout="30s")
    except (OSError, TimeoutError, ValueError) as e:
        raise PlanningInputError(f"cannot reach a Dask scheduler at {address!r}: {e}", "--cluster") from None
    try:
        futures = client.map(run_cell, cells, pure=False)
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            client.cancel(futures)
    finally:
        client.close()


def run_sweep(grid: Grid, out: str, cluster: str | None = None, workers: int | None = None,
              planners: list[str] | None = None, sets: list[str] | None = None, progress: bool = True,
              on_row=None, redo: tuple[str, ...] = ()) -> SweepOutcome:
    """Run every cell of ``grid`` missing from the rows file ``out``; append each row as it ends.

    ``redo``: statuses (e.g. ``("timeout",)``) whose cells run again; their new row is appended.

    ``on_row(row)`` is called after each row is written (an exception there stops the sweep; the
    rows written so far stay, and a rerun resumes after them).
    """
    from tqdm import tqdm

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PlanningInputError(f"the number of workers must be an integer >= 1, got {workers!r}", "--workers")
    cells = grid.cells(planners, sets)
    with RowWriter(out) as writer:
        done = writer.finished
        pending = [c for c in cells if c.key not in done or done[c.key] in redo]
        ran = []
        if pending:
            stream = (_cluster(pending, cluster) if cluster
                      else _local(pending, max(1, min(workers or os.cpu_count() or 1, len(pending)))))
            with tqdm(total=len(pending), disable=not progress, unit="run", dynamic_ncols=True) as bar:
                try:
                    for row in stream:
                        writer.append(row)
                        ran.append(row["key"])
                        bar.set_postfix_str(f"{row['planner']} {row['problem']}: {row['status']}", refresh=False)
                        bar.update()
                        if on_row is not None:
                            on_row(row)
                finally:
                    stream.close()
    return SweepOutcome(len(cells), len(cells) - len(pending), ran)
