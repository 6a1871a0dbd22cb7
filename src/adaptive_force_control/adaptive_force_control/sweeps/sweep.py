"""A sweep from start to end: build every cell (all checked before any run), run them, order the rows."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import Scenario, load_scenario, override_scenario
from adaptive_force_control.sweeps.cells import build_batch, run_batch
from adaptive_force_control.sweeps.definition import CellSpec, SweepDefinition
from adaptive_force_control.sweeps.engines import Batch, Engine
from adaptive_force_control.sweeps.rows import FAILED, NOT_RUN, SweepRow

#: batches per worker when the batch size is automatic: enough to balance the load at the end,
#: few enough that a thousand short cells are not a thousand round trips
BATCHES_PER_WORKER = 16


class Progress(Protocol):
    """What a sweep reports progress to (progress.ProgressBar, or anything alike)."""

    def advance(self, cells: int) -> None: ...

    def close(self) -> None: ...


#: (label, total cells) -> a Progress
ProgressFactory = Callable[[str, int], Progress]


class SweepInterruptedError(Exception):
    """Ctrl-C while the cells were being built: nothing ran."""


@dataclass(frozen=True)
class SweepResult:
    """Every cell's row in the sweep file's order, whether all ran, how long it took and where."""

    definition: SweepDefinition
    rows: list[SweepRow]
    complete: bool
    wall_time: float
    engine: str
    duration: float
    #: of wall_time, the part spent building and checking the cells
    check_time: float = 0.0


def auto_batch_size(cells: int, workers: int) -> int:
    """Cells per submitted batch: about BATCHES_PER_WORKER batches per worker."""
    return max(1, math.ceil(cells / (workers * BATCHES_PER_WORKER)))


def _batches(items: list, size: int) -> list[list]:
    return [items[start : start + size] for start in range(0, len(items), size)]


def base_scenario(definition: SweepDefinition, duration: float | None = None) -> Scenario:
    """The sweep's scenario with the duration (``duration``, else the sweep file's) applied."""
    scenario = load_scenario(definition.scenario_path)
    duration = duration if duration is not None else definition.duration
    return scenario if duration is None else override_scenario(scenario, {"experiment": {"duration": duration}})


def _failed_rows(batch: Batch, error: BaseException) -> list[SweepRow]:
    return [
        SweepRow(cell.index, cell.name, cell.parameters, FAILED, "worker error", f"{type(error).__name__}: {error}")
        for cell, _ in batch
    ]


def build_cells(
    definition: SweepDefinition, base: Scenario, engine: Engine, batch_size: int, progress: Progress
) -> list[tuple[CellSpec, Scenario]]:
    """Every cell's validated scenario in file order; the first invalid cell raises ConfigError naming it."""

    def refuse(batch: Batch, error: BaseException) -> list:
        raise error

    collected = engine.map_batches(
        functools.partial(build_batch, base), _batches(definition.cells, batch_size), progress.advance, refuse
    )
    progress.close()
    if collected.interrupted:
        raise SweepInterruptedError("interrupted while the cells were being checked; no cell ran")
    built = sorted(collected.items, key=lambda item: item[0].index)
    errors = [(cell, outcome) for cell, outcome in built if isinstance(outcome, str)]
    if errors:
        cell, message = errors[0]
        others = f" ({len(errors) - 1} more cells are invalid)" if len(errors) > 1 else ""
        raise ConfigError(f"{definition.path}: cell {cell.index} ({cell.name}): {message}{others}")
    return built


def run_sweep(
    definition: SweepDefinition,
    engine: Engine,
    progress: ProgressFactory,
    duration: float | None = None,
    batch_size: int | None = None,
) -> SweepResult:
    """Build then run every cell on the engine; rows in file order, unfinished cells as NOT_RUN rows."""
    start = time.perf_counter()
    base = base_scenario(definition, duration)
    size = batch_size or auto_batch_size(len(definition.cells), engine.workers)
    total = len(definition.cells)
    built = build_cells(definition, base, engine, size, progress(f"{definition.name}: checking", total))
    check_time = time.perf_counter() - start
    bar = progress(f"{definition.name}: running", total)
    collected = engine.map_batches(run_batch, _batches(built, size), bar.advance, _failed_rows)
    bar.close()
    by_index = {row.index: row for row in collected.items}
    rows = [
        by_index.get(cell.index) or SweepRow(cell.index, cell.name, cell.parameters, NOT_RUN)
        for cell in definition.cells
    ]
    return SweepResult(
        definition,
        rows,
        complete=not collected.interrupted and len(by_index) == len(rows),
        wall_time=time.perf_counter() - start,
        engine=engine.description,
        duration=base.duration,
        check_time=check_time,
    )
