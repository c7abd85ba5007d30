"""Reading a sweep directory (manifest.json and one run log per point) into one row per point."""

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from .dependencies import missing_modules

try:
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from . import significance, stats
from .errors import AnalysisError
from .load import Run, load_run

SCHEMA = "evowalk-sweep"
SCHEMA_VERSION = 1

# The sweep the heatmaps show by default, when it sweeps both keys.
DEFAULT_AXES = ("ga.mutation_rate", "ga.population")
# The per-cell metrics: name -> whether larger is better.
CELL_METRICS = {"final_best": True, "evaluations_to_threshold": False}


@dataclass
class SweepPoint:
    """One point of a sweep: its parameters, repeat, status and results."""

    index: int
    path: Path  # the point's directory
    parameters: dict  # dotted key -> value
    repeat: int
    seed: int
    status: str  # from the manifest: pending, running, complete, stopped or failed
    generations: int  # complete generations
    final_best: float | None  # best fitness of the whole run
    evaluations: int | None  # spent
    evaluations_to_threshold: int | None  # None: the threshold was not reached (yet)
    wall_seconds: float | None
    error: str
    run: Run | None  # the point's log without its population, if it has one

    @property
    def evaluation_budget(self):
        """The point's budget of evaluations (run.evaluations), None for none or no log."""
        return None if self.run is None else self.run.evaluation_budget


@dataclass
class Sweep:
    """A sweep: its name, swept keys, job and points in manifest order."""

    path: Path
    name: str
    keys: list
    repeats: int
    job_text: str  # the job as given (job.toml)
    points: list
    overrides: list = field(default_factory=list)  # the job's --set assignments, "key=value"
    # The fitness that evaluations_to_threshold counts to: given to load_sweep, or None for each
    # run's own run.fitness_threshold.
    target: float | None = None

    @property
    def is_function(self):
        """Every point with a log is of a function task (fitness = -f <= 0), and some have one."""
        runs = [p.run for p in self.points if p.run is not None]
        return bool(runs) and all(run.is_function for run in runs)

    def values(self, key):
        """The distinct values of a swept key, in the order the manifest first lists them."""
        seen = []
        for point in self.points:
            if point.parameters[key] not in seen:
                seen.append(point.parameters[key])
        return seen


@dataclass
class Facet:
    """The points sharing one value of every swept key other than the two heatmap axes."""

    fixed: dict  # key -> value of the other swept keys
    cells: dict  # (x value, y value) -> [SweepPoint]


def load_sweep(path, target=None):
    """Reads a sweep directory: its manifest, and the results of every point that has a log, the
    evaluations to `target` fitness counted for each (to its own run.fitness_threshold if None)."""
    path = Path(path)
    if not path.is_dir():
        what = "no such directory" if not path.exists() else "not a directory"
        raise AnalysisError(f"{path}: {what}, expected a sweep directory")
    manifest_path = path / "manifest.json"
    if not manifest_path.is_file():
        raise AnalysisError(f"{path}: not an evowalk sweep (no manifest.json)")
    try:
        manifest = json.loads(manifest_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise AnalysisError(f"{manifest_path}: not valid JSON ({error})") from None
    if not isinstance(manifest, dict) or manifest.get("schema") != SCHEMA:
        schema = manifest.get("schema") if isinstance(manifest, dict) else None
        raise AnalysisError(
            f'{manifest_path}: not an evowalk sweep manifest (schema is "{schema}", '
            f'expected "{SCHEMA}")'
        )
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise AnalysisError(
            f"{manifest_path}: unsupported schema_version {manifest.get('schema_version')} "
            f"(this analysis reads version {SCHEMA_VERSION})"
        )
    try:
        keys = list(manifest["keys"])
        points = [_point(path, entry, keys, target) for entry in manifest["points"]]
        name, repeats = str(manifest["name"]), int(manifest["repeats"])
    except (KeyError, TypeError, ValueError) as error:
        raise AnalysisError(f"{manifest_path}: malformed manifest ({error!r})") from None
    overrides = manifest.get("overrides")
    if overrides is None:
        overrides = _set_file(path / "set.txt")
    elif not (isinstance(overrides, list) and all(isinstance(o, str) for o in overrides)):
        raise AnalysisError(f"{manifest_path}: malformed manifest (overrides is not a list of "
                            "strings)")  # fmt: skip
    job_path = path / "job.toml"
    job_text = job_path.read_text() if job_path.is_file() else ""
    return Sweep(path, name, keys, repeats, job_text, points, overrides, target)


def _set_file(path):
    """The overrides in set.txt (one key=value a line), for a manifest that does not list them."""
    if not path.is_file():
        return []
    try:
        return [line.strip() for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as error:
        raise AnalysisError(f"{path}: unreadable ({error})") from None


def _point(sweep_dir, entry, keys, target):
    point = SweepPoint(
        index=int(entry["index"]),
        path=sweep_dir / entry["path"],
        parameters={key: entry["parameters"][key] for key in keys},
        repeat=int(entry["repeat"]),
        seed=int(entry["seed"]),
        status=str(entry["status"]),
        generations=int(entry.get("generations") or 0),
        final_best=entry.get("best_fitness"),
        evaluations=entry.get("evaluations"),
        evaluations_to_threshold=None,
        wall_seconds=entry.get("wall_seconds"),
        error=str(entry.get("error") or ""),
        run=None,
    )
    log = point.path / "run.h5"
    if not log.is_file():
        return point
    try:
        run = load_run(log, population=False)
    except AnalysisError as error:
        point.error = point.error or str(error)
        return point
    # The log is the truth for a point that is still running or was resumed.
    point.run = run
    point.generations = run.generations
    if run.generations > 0:
        point.final_best = float(stats.best_so_far(run)[-1])
        point.evaluations = run.evaluations_spent
        point.evaluations_to_threshold = stats.evaluations_to_threshold(run, target)
        point.wall_seconds = float(run.generation["wall_seconds"].values.sum())
    return point


def logged(points):
    """The points whose log has a complete generation."""
    return [p for p in points if p.run is not None and p.run.generations > 0]


def common_budget(points):
    """The budget of evaluations every logged point had, or None (none, or several)."""
    budgets = {p.evaluation_budget for p in logged(points)}
    return budgets.pop() if len(budgets) == 1 else None


def equal_cost(sweep):
    """Whether every logged point had the same budget, or spent the same evaluations."""
    points = logged(sweep.points)
    return common_budget(points) is not None or len({p.evaluations for p in points}) <= 1


def cost(sweep):
    """What the sweep's runs cost, for a title: "budget B evaluations per run (spent S0-S1)" where
    every logged point has budget B, else the range of evaluations spent, which says that the
    cells were not compared at equal cost unless every run spent the same; None if no point has
    a log."""
    points = logged(sweep.points)
    if not points:
        return None
    spent = sorted({p.evaluations for p in points})
    spent_text = f"{spent[0]}" if len(spent) == 1 else f"{spent[0]}-{spent[-1]}"
    budget = common_budget(points)
    if budget is not None:
        return f"budget {budget} evaluations per run (spent {spent_text})"
    if len(spent) == 1:
        return f"every run spent {spent_text} evaluations"
    return f"no common budget: the runs spent {spent_text} evaluations"


def runtime_to_target(points):
    """The runtime of a cell's points to the target, from their runtime ECDF (as COCO reads
    it): (the evaluations by which half of the runs had reached it, inf if fewer than half did;
    the share of runs that reached it; the runs counted), over the points with a complete
    generation; (nan, nan, 0) if there are none."""
    runs = logged(points)
    if not runs:
        return math.nan, math.nan, 0
    x, y = significance.runtime_ecdf(p.evaluations_to_threshold for p in runs)
    half = np.flatnonzero(y >= 0.5)
    median = float(x[half[0]]) if half.size else math.inf
    return median, float(y[-1]) if y.size else 0.0, len(runs)


def heatmap_axes(sweep, x=None, y=None):
    """The keys along the heatmaps' x and y axes (y None for a one-key sweep); mutation rate
    against population by default, otherwise the first two swept keys."""
    for key in (x, y):
        if key is not None and key not in sweep.keys:
            raise AnalysisError(
                f"{sweep.path}: {key} is not a swept key; the sweep varies "
                f"{', '.join(sweep.keys) or 'only the seed'}"
            )
    if x is not None and x == y:
        raise AnalysisError(f"--x and --y are both {x}")
    preferred = list(DEFAULT_AXES) if set(DEFAULT_AXES) <= set(sweep.keys) else []
    free = iter(dict.fromkeys(k for k in preferred + sweep.keys if k not in (x, y)))
    x = x if x is not None else next(free, None)
    y = y if y is not None else next(free, None)
    return x, y


def facets(sweep, x, y):
    """The sweep's points grouped by the swept keys other than x and y, then by (x, y) cell."""
    others = [k for k in sweep.keys if k not in (x, y)]
    groups = {}
    for point in sweep.points:
        fixed = tuple(point.parameters[k] for k in others)
        cell = (point.parameters.get(x), point.parameters.get(y))
        groups.setdefault(fixed, {}).setdefault(cell, []).append(point)
    return [Facet(dict(zip(others, fixed)), cells) for fixed, cells in groups.items()]


TABLE_COLUMNS = (
    "index",
    "path",
    "repeat",
    "seed",
    "status",
    "generations",
    "final_best",
    "evaluations",
    "evaluations_to_threshold",
    "wall_seconds",
    "error",
)


def table(sweep):
    """The sweep as a table, one row per point: (header, rows), the swept keys after the path."""
    header = list(TABLE_COLUMNS[:2]) + sweep.keys + list(TABLE_COLUMNS[2:])
    rows = []
    for point in sweep.points:
        values = {name: getattr(point, name) for name in TABLE_COLUMNS}
        values["path"] = point.path.relative_to(sweep.path).as_posix()
        values.update(point.parameters)
        rows.append([values[name] for name in header])
    return header, rows


def write_csv(sweep, path):
    """Writes table(sweep) as CSV; an empty field is a missing value."""
    _write_table(path, *table(sweep))


def write_cell_csv(sweep, path):
    """Writes cell_table(sweep) as CSV; an empty field is a missing value."""
    _write_table(path, *cell_table(sweep))


def _write_table(path, header, rows):
    with open(path, "w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(header)
        writer.writerows([["" if v is None else v for v in row] for row in rows])


def median_and_range(values):
    """(median, min, max) of the values that are not None, or NaNs if there are none."""
    finite = np.array([v for v in values if v is not None], dtype=float)
    if finite.size == 0:
        return np.nan, np.nan, np.nan
    return float(np.median(finite)), float(finite.min()), float(finite.max())


def cells(sweep):
    """The sweep's points grouped by their parameters (all but the repeat): a tuple of the swept
    keys' values -> [SweepPoint], in manifest order."""
    groups = {}
    for point in sweep.points:
        groups.setdefault(tuple(point.parameters.values()), []).append(point)
    return groups


def cell_values(points, metric):
    """A cell's sample of a CELL_METRICS metric: the final best fitness of each point that has one,
    or the evaluations to the threshold of each point with a complete generation, infinite where
    the threshold was not reached."""
    if metric == "final_best":
        return [p.final_best for p in points if p.final_best is not None]
    return [math.inf if p.evaluations_to_threshold is None else p.evaluations_to_threshold
            for p in logged(points)]  # fmt: skip


def versus_best_cell(sweep, metric):
    """The cell (its tuple of parameters) with the best median of `metric` among the cells of 2
    values or more, and the Holm-adjusted Mann-Whitney p-value of each other such cell against it,
    the correction over all of them: (best, {cell: p}); (None, {}) if no cell has 2 values, or
    none of them a finite median."""
    samples = {key: cell_values(points, metric) for key, points in cells(sweep).items()}
    return significance.versus_best(samples, larger_is_better=CELL_METRICS[metric])


def cell_table(sweep):
    """The sweep as a table of cells, one row per set of parameters: (header, rows). For each
    metric of CELL_METRICS: the number of values, their median, its bootstrap 95% confidence
    interval (from 2 values) and the Holm-adjusted p-value against the best cell (see
    versus_best_cell; None for the best cell and for cells of fewer than 2 values); then how many
    points reached the threshold, and the runtime to it from the cell's runtime ECDF (see
    runtime_to_target: its 50% point and the share that reached it); the threshold; the budget
    (None for none) and the least and most evaluations the cell's points spent."""
    header = list(sweep.keys)
    for metric in CELL_METRICS:
        header += [f"{metric}_{column}" for column in ("n", "median", "ci_low", "ci_high", "p")]
    header += ["evaluations_to_threshold_reached", "evaluations_to_threshold_ecdf_median",
               "evaluations_to_threshold_share", "threshold", "evaluation_budget",
               "evaluations_min", "evaluations_max"]  # fmt: skip
    tests = {metric: versus_best_cell(sweep, metric)[1] for metric in CELL_METRICS}
    rows = []
    for key, points in cells(sweep).items():
        row = list(key)
        for metric in CELL_METRICS:
            values = cell_values(points, metric)
            median = float(np.median(values)) if values else None
            ci = significance.bootstrap_median_ci(values) if len(values) > 1 else (None, None)
            row += [len(values), median, *ci, tests[metric].get(key)]
        row.append(sum(p.evaluations_to_threshold is not None for p in points))
        runtime, share, counted = runtime_to_target(points)
        row += [runtime if counted else None, share if counted else None,
                threshold(points, sweep.target)]
        budgets = {p.evaluation_budget for p in points if p.run is not None}
        spent = [p.evaluations for p in points if p.evaluations is not None]
        row += [budgets.pop() if len(budgets) == 1 else None,
                min(spent, default=None), max(spent, default=None)]  # fmt: skip
        rows.append(row)
    return header, rows


def threshold(points, target=None):
    """The fitness the points' evaluations to threshold count to: `target`, else their runs'
    common run.fitness_threshold, else None (no log, or several)."""
    if target is not None:
        return target
    thresholds = {p.run.fitness_threshold for p in points if p.run is not None}
    return thresholds.pop() if len(thresholds) == 1 else None
