"""Function tasks (fitness = -f <= 0, no walker) through sweep, compare, watch and animate: f on
logarithmic axes, numbers that keep their digits, negative thresholds, nothing to animate."""

import math

import h5py
import numpy as np
import pytest
from matplotlib.colors import LogNorm

from analysis import load_run, load_sweep, plot
from analysis.watch import FUNCTION_COLUMNS, HEADER, header
from conftest import png_size
from test_compare import tables
from test_report import embedded

THRESHOLD = -1e-3  # function_sweep_dir's run.fitness_threshold


def logged(path):
    """(final best fitness, evaluations to THRESHOLD or None) read with h5py."""
    with h5py.File(path, "r") as f:
        best = f["generation/best_fitness"][()]
        evaluations = np.cumsum(f["generation/evaluations"][()])
    reached = np.flatnonzero(best >= THRESHOLD)
    return float(best.max()), (int(evaluations[reached[0]]) if reached.size else None)


def test_a_function_sweep_loads_and_draws_f_in_log_colours(cli, function_sweep_dir, tmp_path):
    sweep = load_sweep(function_sweep_dir)
    assert sweep.is_function
    reached = []
    for point in sweep.points:
        final, evaluations = logged(point.path / "run.h5")
        assert point.final_best == final < 0
        assert point.evaluations_to_threshold == evaluations
        reached.append(evaluations is not None)
    assert any(reached) and not all(reached)  # the threshold tells the cells apart
    figure = plot.sweep_figure(sweep)
    best_ax, evaluations_ax = figure.axes[:2]  # then their colour bars
    assert best_ax.get_title().startswith("median final best f = -fitness (log colour")
    image = best_ax.get_images()[0]
    assert isinstance(image.norm, LogNorm) and image.get_cmap().name.startswith("viridis_r")
    cells, spent = {}, {}
    for point in sweep.points:
        cells.setdefault(tuple(point.parameters.values()), []).append(-point.final_best)
        spent.setdefault(tuple(point.parameters.values()), []).append(point.evaluations)
    texts = sorted(t.get_text().split("\n") for t in best_ax.texts)
    # Each cell: the median f, its range (an en dash between), the repeats; no "-0.000"; and,
    # since the populations of 6 and 10 spend different evaluations, what the cell spent.
    assert texts == sorted([f"{np.median(fs):.3g}", f"{min(fs):.3g}\u2013{max(fs):.3g}", "(n=2)",
                            f"{np.median(spent[key]):.0f} evals"]
                           for key, fs in cells.items())  # fmt: skip
    assert evaluations_ax.get_title().startswith("evaluations to fitness -0.001: runtime ECDF")
    out = tmp_path / "sweep.png"
    result = cli("sweep", function_sweep_dir, "-o", out, "--csv", tmp_path / "points.csv",
                 "--cells", tmp_path / "cells.csv", "--dpi", 30)  # fmt: skip
    assert result.code == 0, result.err
    assert png_size(out) == (round(2 * plot.HEATMAP_SIZE[0] * 30), round(plot.HEATMAP_SIZE[1] * 30))


def test_a_function_sweep_curves_and_report(cli, function_sweep_dir, tmp_path):
    sweep = load_sweep(function_sweep_dir)
    (ax,) = plot.sweep_curves_figure(sweep).axes
    assert ax.get_yscale() == "log" and ax.get_ylabel().startswith("best f = -fitness so far")
    for line, point in zip(ax.get_lines(), sweep.points):
        best_so_far = np.fmax.accumulate(point.run.generation["best_fitness"].values)
        assert np.array_equal(line.get_ydata(), np.maximum(-best_so_far, plot.F_FLOOR))
    out = tmp_path / "report.html"
    result = cli("report", function_sweep_dir, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    page = out.read_text()
    assert set(embedded(page)) == {"heatmaps", "curves"}
    best = max(sweep.points, key=lambda p: p.final_best)
    assert f"<td>best point</td><td>{best.final_best:.6g} (" in page


def test_compare_function_runs(cli, function_sweep_dir, tmp_path):
    sweep = load_sweep(function_sweep_dir)
    out = tmp_path / "compare.png"
    result = cli("compare", function_sweep_dir, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    groups, _ = tables(result.out)
    for name, row in groups.items():
        values = [logged(p.path / "run.h5")[0] for p in sweep.points
                  if name.endswith(" ".join(f"{k}={v}" for k, v in p.parameters.items()))]
        assert len(values) == 2 and float(row[1]) == pytest.approx(np.median(values), rel=1e-5)
    assert png_size(out)[0] > 0
    values = {"a": [-1e-9, -1e-3], "b": [-0.5, 0.0]}
    (ax,) = plot.compare_figure(values, "f", log_f=True).axes
    assert ax.get_yscale() == "log"
    drawn = np.concatenate([c.get_offsets()[:, 1] for c in ax.collections])
    assert sorted(drawn) == sorted([1e-9, 1e-3, 0.5, plot.F_FLOOR])


def test_compare_evaluations_to_a_negative_threshold(cli, function_sweep_dir, tmp_path):
    sweep = load_sweep(function_sweep_dir)
    result = cli("compare", function_sweep_dir, "--metric", "evaluations_to_threshold",
                 "-o", tmp_path / "compare.png", "--dpi", 30)  # fmt: skip
    assert result.code == 0, result.err
    assert result.out.startswith("evaluations until the best fitness reached -0.001 ")
    groups, _ = tables(result.out)
    for name, row in groups.items():
        evaluations = [logged(p.path / "run.h5")[1] for p in sweep.points
                       if name.endswith(" ".join(f"{k}={v}" for k, v in p.parameters.items()))]
        reached = [e for e in evaluations if e is not None]
        assert row[1] == f"{len(reached)}/{len(evaluations)}"
        median = np.median([math.inf if e is None else e for e in evaluations])
        assert row[2] == ("inf" if math.isinf(median) else f"{median:.6g}")


def test_watch_text_prints_function_values_with_their_digits(cli, cmaes_run):
    result = cli("watch", cmaes_run, "--text")
    assert result.code == 0, result.err
    lines = result.out.splitlines()
    run = load_run(cmaes_run)
    assert lines[1] == header(run) != HEADER
    assert lines[1] == "  ".join(f"{name:>{width}}" for name, width in FUNCTION_COLUMNS)
    rows = [line.split() for line in lines[2:-1]]
    best = run.generation["best_fitness"].values
    assert [float(row[1]) for row in rows] == pytest.approx(best, rel=1e-3)
    assert all(len(line) == len(lines[1]) for line in lines[2:-1])  # aligned under the header


def test_animate_refuses_a_function_task(cli, cmaes_run):
    result = cli("animate", cmaes_run)
    assert result.code == 2
    assert result.err == (f"analysis: {cmaes_run}: the task is the function sphere (6-D): there "
                          "is no walker to animate\n")  # fmt: skip
