"""What a worker does: build a batch of cells into scenarios, or run a batch of built cells into rows.

Both are plain functions of picklable arguments, so any engine (a process pool, a Dask
cluster, a loop) can call them. A running batch stops between two cells once a stop has been
requested (``request_stop`` in a pool's initializer hands the workers a shared event).
"""

from __future__ import annotations

import signal
import time
from typing import Any

from adaptive_force_control.analysis.metrics import compute_metrics
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import Scenario, override_scenario
from adaptive_force_control.runners.experiment import run
from adaptive_force_control.sweeps.definition import CellSpec, scenario_changes
from adaptive_force_control.sweeps.rows import DIVERGED, FAILED, STABLE, SweepRow

#: an object with is_set() (a multiprocessing.Event), set in each pool worker
_stop_event: Any = None


def init_pool_worker(stop_event: Any) -> None:
    """Pool initializer: Ctrl-C goes to the parent only, which asks the workers to stop through the event."""
    global _stop_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _stop_event = stop_event


def _stop_requested() -> bool:
    return _stop_event is not None and _stop_event.is_set()


def build_batch(base: Scenario, cells: list[CellSpec]) -> list[tuple[CellSpec, Scenario | str]]:
    """Each cell's scenario (override_scenario of the base), or the ConfigError's message."""
    built: list[tuple[CellSpec, Scenario | str]] = []
    for cell in cells:
        try:
            built.append((cell, override_scenario(base, scenario_changes(base, cell.parameters))))
        except ConfigError as error:
            built.append((cell, str(error)))
    return built


def run_cell(cell: CellSpec, scenario: Scenario) -> SweepRow:
    """experiment.run and compute_metrics of one cell; an exception becomes a failed row."""
    start = time.perf_counter()
    try:
        result = run(scenario, diagnostics=False)
        metrics = compute_metrics(result.series, scenario.experiment["divergence_threshold"], result.fault_time)
    except Exception as error:  # a cell's failure is its row, never the sweep's
        return SweepRow(
            cell.index,
            cell.name,
            cell.parameters,
            FAILED,
            "exception",
            f"{type(error).__name__}: {error}",
            time.perf_counter() - start,
        )
    status = DIVERGED if metrics["diverged"] else STABLE
    return SweepRow(
        cell.index,
        cell.name,
        cell.parameters,
        status,
        result.termination,
        result.message,
        time.perf_counter() - start,
        metrics,
    )


def run_batch(cells: list[tuple[CellSpec, Scenario]]) -> list[SweepRow]:
    """run_cell of each cell in turn, up to a requested stop."""
    rows = []
    for cell, scenario in cells:
        if _stop_requested():
            break
        rows.append(run_cell(cell, scenario))
    return rows
