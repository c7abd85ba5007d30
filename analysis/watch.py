"""Following a run while it is written: a table row or a redrawn plot per new generation."""

import time

from .dependencies import missing_modules

try:
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from . import plot
from .errors import AnalysisError
from .load import RunLog
from .lock import lock_path

COLUMNS = (("generation", 12), ("best", 8), ("best so far", 11), ("mean", 8), ("evaluations", 11),
           ("wall s", 8))  # fmt: skip
HEADER = "  ".join(f"{name:>{width}}" for name, width in COLUMNS)
# A function task's fitness (-f, over orders of magnitude) in scientific notation, which needs
# wider columns: -1.234e-08.
FUNCTION_COLUMNS = (("generation", 12), ("best", 10), ("best so far", 11), ("mean", 10),
                    ("evaluations", 11), ("wall s", 8))  # fmt: skip


def header(run):
    """The table's header line for the run's rows (see _row)."""
    columns = FUNCTION_COLUMNS if run.is_function else COLUMNS
    return "  ".join(f"{name:>{width}}" for name, width in columns)


def watch(path, out=None, text=False, interval=1.0, timeout=None, dpi=plot.DPI, echo=print):
    """Follows the run log at `path` until its status is no longer running, or until no process
    is writing it any more (an interrupted run: it says so and returns).

    With `text`, echoes one table row per new generation; otherwise redraws the run figure to
    `out` at each new generation. Raises AnalysisError after `timeout` seconds (exit code 1) or
    if the run failed (exit code 1).
    """
    started = time.monotonic()
    with RunLog(path) as log:
        run = log.read(population=not text)
        echo(
            f"following {path}: {run.status}, {run.generations} of at most "
            f"{run.max_generations} generations logged"
        )
        if text:
            echo(header(run))
        shown = 0
        while True:
            shown = _show(run, shown, text, out, dpi, echo)
            if run.status != "running":
                break
            if run.interrupted:
                echo(
                    f"{path}: interrupted after {run.generations} generations: the log says "
                    f"running, but no process holds its lock ({lock_path(path)}); running the "
                    "same evowalk command resumes it"
                )
                return
            if timeout is not None and time.monotonic() - started > timeout:
                raise AnalysisError(
                    f"{path}: still running after {timeout:g} s (--timeout), "
                    f"{run.generations} generations logged",
                    exit_code=1,
                )
            time.sleep(interval)
            # The writer before the status: a writer that ends cleanly marks the log first.
            writer = log.writer()
            status, generations = log.refresh()
            if generations > shown or status != "running" or writer is None:
                run = log.read(population=not text)
    echo(f"{path}: {run.status} after {run.generations} generations")
    if run.status == "failed":
        raise AnalysisError(f"{path}: the run failed", exit_code=1)


def _show(run, shown, text, out, dpi, echo):
    """Shows the generations after the first `shown`; returns how many are shown now."""
    if run.generations > shown:
        if text:
            for g in range(shown, run.generations):
                echo(_row(run, g))
        else:
            plot.save(plot.run_figure(run), out, dpi)
            echo(f"generation {run.generations - 1}: wrote {out}")
    return max(shown, run.generations)


def _row(run, g):
    """One table row: generation g of the run (a function task's fitness as -1.234e-08)."""
    best = run.generation["best_fitness"].values
    fitness = "{:.3e}" if run.is_function else "{:.4f}"
    values = (
        str(g),
        fitness.format(best[g]),
        fitness.format(np.nanmax(best[: g + 1])),
        fitness.format(np.mean(run.generation["island_mean"].values[g])),
        str(int(run.generation["evaluations"].values[: g + 1].sum())),
        f"{run.generation['wall_seconds'].values[: g + 1].sum():.1f}",
    )
    columns = FUNCTION_COLUMNS if run.is_function else COLUMNS
    return "  ".join(f"{value:>{width}}" for value, (_, width) in zip(values, columns))
