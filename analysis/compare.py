"""The groups of runs that `compare` compares (from run logs, directories of them and sweeps), the
metric of each run, and the table of per-group statistics and pairwise tests."""

import math
from pathlib import Path

import numpy as np

from . import significance, stats
from .errors import AnalysisError
from .load import LEGS, load_run
from .sweep import cells, load_sweep

# The metrics compare knows: name -> what the table calls it ({threshold}, {grid} filled in).
METRICS = {
    "final_best": "final best fitness (the best of the whole run; larger is better)",
    "evaluations_to_threshold": "evaluations until the best fitness reached {threshold} (fewer "
    "is better; inf: not reached)",
    "coverage": "coverage: the fraction of the cells of {grid} that the run's valid walkers "
    "reached (a MAP-Elites run: its archives merged; larger is better)",
    "qd_score": "QD-score: over the cells of {grid}, the sum of (best fitness of the run's valid "
    "walkers in the cell - qd_offset) (a MAP-Elites run: its archives merged; larger is better)",
}
# The metrics measured over a MAP-Elites grid.
GRID_METRICS = ("coverage", "qd_score")


def gather(targets, labels=()):
    """The groups of runs the targets make, name -> [Run] (without populations) in the order of
    the targets, and notes on the points of sweeps left out (no complete generation yet).

    A target is a run log, a group of one run; a directory with a manifest.json, a sweep, of
    which each cell (the points that share every parameter but the repeat) is a group named
    after the sweep (or its label) and the cell's parameters; or any other directory, whose run
    logs (run.h5 at any depth) make one group. The i-th label names the i-th target's group (or
    prefixes its cells' names), else the path as given does; groups of the same name are pooled."""
    if len(labels) > len(targets):
        raise AnalysisError(f"{len(labels)} --label for {len(targets)} targets: at most one each")
    groups, notes = {}, []
    for k, target in enumerate(targets):
        label = labels[k] if k < len(labels) else None
        for name, runs in _target_groups(Path(target), label, notes):
            groups.setdefault(name, []).extend(runs)
    return groups, notes


def _target_groups(path, label, notes):
    """The (name, [Run]) groups one target makes (see gather)."""
    if path.is_dir() and (path / "manifest.json").is_file():
        return _sweep_cells(path, label, notes)
    if path.is_dir():
        logs = sorted(path.rglob("run.h5"))
        if not logs:
            raise AnalysisError(f"{path}: no run.h5 in it or below it, and not a sweep (no "
                                "manifest.json)")  # fmt: skip
        return [(label or str(path), [_run(log) for log in logs])]
    return [(label or str(path), [_run(path)])]


def _run(path):
    run = load_run(path, population=False)
    stats.require_generations(run)
    return run


def _sweep_cells(path, label, notes):
    sweep = load_sweep(path)
    groups = []
    for points in cells(sweep).values():
        runs = [p.run for p in points if p.run is not None and p.run.generations > 0]
        if runs:
            parameters = [f"{key}={value}" for key, value in points[0].parameters.items()]
            groups.append((" ".join([label or sweep.name, *parameters]), runs))
    if not groups:
        raise AnalysisError(f"{path}: no point of the sweep has a complete generation yet")
    left_out = len(sweep.points) - sum(len(runs) for _, runs in groups)
    if left_out:
        notes.append(f"{path}: {left_out} of its {len(sweep.points)} points have no complete "
                     "generation yet, left out")  # fmt: skip
    return groups


def threshold(groups, given=None):
    """The fitness threshold the evaluations are counted to: `given`, else the runs' common
    run.fitness_threshold (refused if they differ)."""
    if given is not None:
        return given
    found = sorted({run.fitness_threshold for runs in groups.values() for run in runs})
    if len(found) > 1:
        listed = ", ".join(f"{t:g}" for t in found)
        raise AnalysisError(f"the runs have different run.fitness_threshold ({listed}): name the "
                            "one to count evaluations to with --threshold")  # fmt: skip
    return found[0]


def grid_of(groups, given=None):
    """The MapElitesGrid the grid metrics are measured over: that of the run log `given`, else of
    the first run whose job has a [map_elites] table (a run with a MAP-Elites island)."""
    runs = [load_run(given, population=False)] if given is not None else []
    runs += [run for group in groups.values() for run in group]
    for run in runs:
        if "map_elites" in run.job:
            return run.map_elites_grid
    raise AnalysisError("no run has a MAP-Elites island to take the grid from: name a run log "
                        "whose job has a [map_elites] table with --grid")  # fmt: skip


def grid_text(grid):
    """The grid as the compare table names it, such as front_duty [0, 1] x hind_duty [0, 1]
    (10 x 10 cells)."""
    axes = " x ".join(f"{name} [{low:g}, {high:g}]"
                      for name, low, high in zip(grid.names, grid.lower, grid.upper))  # fmt: skip
    if grid.is_cvt:
        return f"{axes} (a CVT of {grid.cells} cells)"
    return f"{axes} ({' x '.join(map(str, grid.bins))} cells)"


def illumination(run, grid):
    """The archive the logged walkers of `run` (read with its population) fill in `grid`,
    whatever its algorithm: per cell (an array of shape grid.bins) the best fitness of the valid
    walkers of any generation and island whose descriptors fall in it, NaN where none did. The
    cells are found as a MAP-Elites island finds them (the same arithmetic, so a MAP-Elites
    run's is its islands' archives merged)."""
    fitness = np.asarray(run.fitness.values, dtype=float)
    keep = (np.asarray(run.metrics["valid"].values) != 0) & np.isfinite(fitness)
    values = np.stack([_descriptor(run, name) for name in grid.names], axis=-1)
    keep &= np.all(np.isfinite(values), axis=-1)
    cell = grid.cell_index(np.where(np.isfinite(values), values, 0.0))
    best = np.full(grid.cells, -np.inf)
    np.maximum.at(best, cell[keep], fitness[keep])
    best[np.isneginf(best)] = np.nan
    return best.reshape(grid.bins)


def _descriptor(run, name):
    """Descriptor `name` of every logged walker [generation, island, individual]: a gait
    descriptor from the metrics as a MAP-Elites island computes it, or a gene."""
    metric = {"speed": "speed", "height": "mean_height", "tilt": "mean_tilt"}
    legs = {"front_duty": ("front_left", "front_right"), "hind_duty": ("hind_left", "hind_right"),
            **{f"{leg}_duty": (leg, leg) for leg in LEGS}}
    if name in legs:
        a, b = (np.asarray(run.metrics[f"duty_factor_{leg}"].values) for leg in legs[name])
        return (a + b) / 2
    if name in metric:
        return np.asarray(run.metrics[metric[name]].values, dtype=float)
    if name in run.gene_names:
        return np.asarray(run.genome.values[..., run.gene_names.index(name)], dtype=float)
    raise AnalysisError(f"{run.path}: has no descriptor {name!r} (neither a gait descriptor nor "
                        "one of its genes)")  # fmt: skip


def metric_values(runs, metric, fitness_threshold=None, grid=None):
    """The metric of each run: its final best fitness (the best so far at its last generation),
    the evaluations until its best fitness reached `fitness_threshold` (None if it never did), or
    its illumination's coverage or QD-score over `grid`."""
    if metric == "final_best":
        return [float(stats.best_so_far(run)[-1]) for run in runs]
    if metric in GRID_METRICS:
        values = []
        for run in runs:
            cells = illumination(load_run(run.path), grid)
            filled = ~np.isnan(cells)
            values.append(float(filled.mean()) if metric == "coverage"
                          else float(np.sum(cells[filled] - grid.qd_offset)))  # fmt: skip
        return values
    return [stats.evaluations_to_threshold(run, fitness_threshold) for run in runs]


def table(values, metric, fitness_threshold=None, grid=None):
    """The compare table as lines of text, from each group's metric (name -> [value or None]):
    what the metric is; each group's n (and, for evaluations, how many reached the threshold),
    median, interquartile range and bootstrap 95% confidence interval of the median; then every
    pair's Mann-Whitney U, p, Holm-adjusted p and A12. None (not reached) counts as infinite.
    Refuses fewer than 2 groups, or a group of fewer than 2 runs."""
    samples = {name: [math.inf if v is None else v for v in vs] for name, vs in values.items()}
    comparisons = significance.pairwise(samples)
    reached = metric == "evaluations_to_threshold"
    header = ["group", "n"] + ["reached"] * reached + ["median", "IQR", "95% CI of the median"]
    rows = []
    for name, sample in samples.items():
        median, q25, q75 = significance.median_iqr(sample)
        low, high = significance.bootstrap_median_ci(sample)
        count = [f"{sum(math.isfinite(v) for v in sample)}/{len(sample)}"] * reached
        rows.append([name, str(len(sample)), *count, _number(median),
                     f"[{_number(q25)}, {_number(q75)}]", f"[{_number(low)}, {_number(high)}]"])
    pairs = len(comparisons)
    what = METRICS[metric].format(threshold=f"{fitness_threshold:g}" if reached else "",
                                  grid=grid_text(grid) if grid is not None else "")
    lines = [what, "",
             *_columns(header, rows, names=1), "",
             f"Mann-Whitney U test (two-sided) of each pair, p Holm-corrected over the {pairs} "
             f"pair{'s' * (pairs > 1)};",
             "U: the pairs of runs (one of a, one of b) in which a's is the larger, ties half;",
             "A12 = P(a > b) + P(a = b) / 2: 0.5 no difference, >= 0.71 (or <= 0.29) a large one",
             ""]  # fmt: skip
    rows = [[c.a, c.b, f"{c.u:g}", _p(c.p), _p(c.p_holm), f"{c.a12:.3f}"] for c in comparisons]
    return lines + _columns(["a", "b", "U", "p", "p (Holm)", "A12"], rows, names=2)


def _columns(header, rows, names):
    """The rows under the header, columns two spaces apart: the first `names` left-aligned, the
    others right-aligned."""
    widths = [max(len(row[k]) for row in [header, *rows]) for k in range(len(header))]
    return [
        "  ".join(cell.ljust(width) if k < names else cell.rjust(width)
                  for k, (cell, width) in enumerate(zip(row, widths))).rstrip()
        for row in [header, *rows]
    ]  # fmt: skip


def _number(value):
    return f"{value:.6g}"


def _p(value):
    return f"{value:.4g}"
