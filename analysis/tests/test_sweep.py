"""load_sweep, the `sweep` heatmaps (and their marks of significant differences) and CSVs, and a
sweep's report, on jobs/tiny_sweep.toml run with --set overrides."""

import csv
import itertools
import json
import shutil
import tomllib

import h5py
import numpy as np
import pytest
from scipy import stats as scipy_stats

from analysis import Sweep, SweepPoint, load_sweep, plot
from analysis.significance import holm
from analysis.sweep import cells
from conftest import TINY_SWEEP, TINY_SWEEP_OVERRIDES as OVERRIDES, png_size
from test_report import embedded

JOB = tomllib.loads(TINY_SWEEP.read_text())
SWEPT = {f"ga.{key}": values for key, values in JOB["sweep"]["ga"].items()}
REPEATS = JOB["sweep"]["repeats"]


def test_load_sweep_gives_one_row_per_point(sweep_dir):
    sweep = load_sweep(sweep_dir)
    assert sweep.name == JOB["run"]["name"] and sweep.repeats == REPEATS
    assert sorted(sweep.keys) == sorted(SWEPT)
    combinations = [dict(zip(SWEPT, values)) for values in itertools.product(*SWEPT.values())]
    assert len(sweep.points) == len(combinations) * REPEATS
    for parameters in combinations:
        repeats = sorted(p.repeat for p in sweep.points if p.parameters == parameters)
        assert repeats == list(range(REPEATS))
    for point in sweep.points:
        assert point.status == "complete" and point.generations == JOB["run"]["generations"]
        with h5py.File(point.path / "run.h5", "r") as f:
            assert point.final_best == f["generation/best_fitness"][()].max()
            assert point.evaluations == f["generation/evaluations"][()].sum()
        assert point.evaluations_to_threshold is None  # the threshold is above the highest fitness
        assert point.wall_seconds > 0


def test_sweep_writes_heatmaps_and_csv(cli, sweep_dir, tmp_path):
    out, table = tmp_path / "sweep.png", tmp_path / "sweep.csv"
    result = cli("sweep", sweep_dir, "-o", out, "--csv", table, "--dpi", 50)
    assert result.code == 0, result.err
    # Two swept keys: one row of two heatmaps, no facets.
    assert png_size(out) == (round(2 * plot.HEATMAP_SIZE[0] * 50), round(plot.HEATMAP_SIZE[1] * 50))
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    sweep = load_sweep(sweep_dir)
    assert len(rows) == len(sweep.points)
    for row, point in zip(rows, sweep.points):
        assert float(row["final_best"]) == point.final_best
        assert row["evaluations_to_threshold"] == ""
        for key, value in point.parameters.items():
            assert type(value)(row[key]) == value


def test_heatmap_axes_can_be_swapped(cli, sweep_dir, tmp_path):
    out = tmp_path / "sweep.png"
    result = cli("sweep", sweep_dir, "-o", out, "--x", "ga.population", "--dpi", 50)
    assert result.code == 0, result.err
    assert png_size(out) == (round(2 * plot.HEATMAP_SIZE[0] * 50), round(plot.HEATMAP_SIZE[1] * 50))
    bad = cli("sweep", sweep_dir, "--x", "ga.elitism")
    assert bad.code == 2 and "ga.elitism is not a swept key" in bad.err


def test_sweep_report_embeds_every_plot(cli, sweep_dir, tmp_path):
    out = tmp_path / "report.html"
    result = cli("report", sweep_dir, "-o", out, "--dpi", 40)
    assert result.code == 0, result.err
    page = out.read_text()
    assert set(embedded(page)) == {"heatmaps", "curves"}
    assert page.count("<tr>") >= len(load_sweep(sweep_dir).points) + 1


def test_the_sweep_shows_its_overrides_and_names_its_summed_time_honestly(cli, sweep_dir, tmp_path):
    sweep = load_sweep(sweep_dir)
    assert sweep.overrides == OVERRIDES
    assert all(point.run.job["sim"]["max_time"] == 2.5 for point in sweep.points)
    out = tmp_path / "report.html"
    assert cli("report", sweep_dir, "-o", out, "--dpi", 20).code == 0
    page = out.read_text()
    assert f"<td>--set overrides</td><td>{', '.join(OVERRIDES)}</td>" in page
    assert '<pre id="overrides">' + "\n".join(OVERRIDES) + "</pre>" in page
    summed = sum(point.wall_seconds for point in sweep.points)
    assert (f"<td>point time, summed over points</td><td>{summed:.1f} s over "
            f"{len(sweep.points)} points (not the sweep&#x27;s elapsed time, which is not "
            "recorded)</td>") in page  # fmt: skip
    assert "<td>wall time</td>" not in page
    titles = [text.get_text() for text in plot.sweep_figure(sweep).texts]
    assert any(title.endswith("\n--set " + ", ".join(OVERRIDES)) for title in titles), titles


def test_overrides_come_from_set_txt_when_the_manifest_lacks_them(sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    copy.mkdir()
    for name in ("job.toml", "set.txt"):
        shutil.copyfile(sweep_dir / name, copy / name)
    manifest = json.loads((sweep_dir / "manifest.json").read_text())
    del manifest["overrides"]
    (copy / "manifest.json").write_text(json.dumps(manifest))
    assert load_sweep(copy).overrides == OVERRIDES


def test_sweep_writes_the_cells_table(cli, sweep_dir, tmp_path):
    out, table, cells = tmp_path / "sweep.png", tmp_path / "sweep.csv", tmp_path / "cells.csv"
    result = cli("sweep", sweep_dir, "-o", out, "--csv", table, "--cells", cells, "--dpi", 20)
    assert result.code == 0, result.err
    assert result.out == f"wrote {out}\nwrote {table}\nwrote {cells}\n"
    sweep = load_sweep(sweep_dir)
    logged = {}
    for point in sweep.points:
        with h5py.File(point.path / "run.h5", "r") as f:
            best = f["generation/best_fitness"][()].max()
        logged.setdefault(tuple(point.parameters.values()), []).append(best)
    with open(cells, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [tuple(type(v)(row[k]) for k, v in zip(sweep.keys, key)) for row, key in
            zip(rows, logged)] == list(logged)  # fmt: skip
    best = max(logged, key=lambda key: np.median(logged[key]))
    others = [key for key in logged if key != best]
    raw = [scipy_stats.mannwhitneyu(logged[key], logged[best]).pvalue for key in others]
    p_values = dict(zip(others, holm(raw)))
    for row, (key, values) in zip(rows, logged.items()):
        assert int(row["final_best_n"]) == REPEATS
        assert float(row["final_best_median"]) == np.median(values)
        ci = scipy_stats.bootstrap(
            (values,), np.median, n_resamples=10000, method="percentile",
            random_state=np.random.default_rng(0),
        ).confidence_interval  # fmt: skip
        assert (float(row["final_best_ci_low"]), float(row["final_best_ci_high"])) == (
            pytest.approx((ci.low, ci.high)))  # fmt: skip
        assert row["final_best_p"] == ("" if key == best else str(p_values[key]))
        # The threshold is out of reach: every median is infinite, and there is no best cell.
        assert int(row["evaluations_to_threshold_n"]) == REPEATS
        assert row["evaluations_to_threshold_median"] == row["evaluations_to_threshold_ci_high"]
        assert row["evaluations_to_threshold_median"] == "inf"
        assert row["evaluations_to_threshold_p"] == ""
        assert row["evaluations_to_threshold_reached"] == "0"


def made_up_sweep(tmp_path, cells):
    """A sweep of ga.mutation_rate x ga.population without logs: (rate, population) -> the final
    best fitness of each repeat."""
    keys = ["ga.mutation_rate", "ga.population"]
    points = []
    for key, values in cells.items():
        for repeat, value in enumerate(values):
            points.append(SweepPoint(
                index=len(points), path=tmp_path / str(len(points)),
                parameters=dict(zip(keys, key)), repeat=repeat, seed=repeat, status="complete",
                generations=3, final_best=value, evaluations=None, evaluations_to_threshold=None,
                wall_seconds=None, error="", run=None,
            ))  # fmt: skip
    return Sweep(tmp_path, "made_up", keys, max(map(len, cells.values())), "", points)


def first_lines(ax):
    """The first line of each cell's annotation: (column, row) -> text."""
    return {tuple(map(round, t.get_position())): t.get_text().split("\n")[0] for t in ax.texts}


def test_heatmap_marks_the_cells_that_differ_from_the_best(tmp_path):
    sweep = made_up_sweep(tmp_path, {
        (0.05, 6): [0.9, 0.8, 0.85, 0.95, 0.88],  # the best
        (0.2, 6): [0.1, 0.2, 0.3, 0.15, 0.25],  # below every value of the best: p = 2/252 x 2
        (0.05, 8): [0.7, 0.9, 0.82, 0.86, 0.93],  # overlaps the best: no mark
        (0.2, 8): [0.0],  # far below, but a single repeat: no mark
    })  # fmt: skip
    figure = plot.sweep_figure(sweep)
    fitness, evaluations = figure.axes[:2]
    assert first_lines(fitness) == {(0, 0): "0.880", (1, 0): "0.200 *", (0, 1): "0.860",
                                    (1, 1): "0.000"}  # fmt: skip
    [outline] = fitness.patches
    assert outline.get_xy() == (-0.5, -0.5) and outline.get_width() == 1
    assert plot.MARKS_NOTE in fitness.get_title()
    assert not evaluations.patches and "*" not in "".join(first_lines(evaluations).values())


def test_the_tiny_sweep_outlines_its_best_cell_only_where_there_is_one(sweep_dir):
    # Two repeats a cell can never differ at p < 0.05, and no point reaches the threshold.
    figure = plot.sweep_figure(load_sweep(sweep_dir))
    fitness, evaluations = figure.axes[:2]
    assert len(fitness.patches) == 1 and not evaluations.patches
    assert not any(line.endswith("*") for ax in (fitness, evaluations)
                   for line in first_lines(ax).values())  # fmt: skip


def suptitle(figure):
    return figure._suptitle.get_text()


def test_a_sweep_at_one_budget_says_so_and_one_without_shows_what_its_cells_spent(
    budget_sweep_dir, sweep_dir
):
    sweep = load_sweep(budget_sweep_dir)
    spent = sorted({p.evaluations for p in sweep.points})
    assert all(p.evaluation_budget == 100 for p in sweep.points)
    assert 100 <= spent[0] and spent[-1] < 100 + 12  # within a generation of the budget
    figure = plot.sweep_figure(sweep)
    assert f"budget 100 evaluations per run (spent {spent[0]}-{spent[-1]})" in suptitle(figure)
    assert not any("evals" in t.get_text() for t in figure.axes[0].texts)
    # The tiny sweep runs 3 generations of every population: its cells cost what they cost.
    tiny = load_sweep(sweep_dir)
    costs = sorted({p.evaluations for p in tiny.points})
    figure = plot.sweep_figure(tiny)
    assert f"no common budget: the runs spent {costs[0]}-{costs[-1]} evaluations" in suptitle(
        figure
    )
    assert all(t.get_text().endswith(" evals") for t in figure.axes[0].texts)


def test_the_runtime_to_a_target_is_the_median_of_its_ecdf_with_the_share_reached(
    cli, budget_sweep_dir, tmp_path
):
    # A target some runs reach and some do not.
    sweep = load_sweep(budget_sweep_dir)
    finals = sorted(p.final_best for p in sweep.points)
    target = finals[len(finals) // 2]
    cells_csv = tmp_path / "cells.csv"
    result = cli("sweep", budget_sweep_dir, "--target", target, "-o", tmp_path / "s.png",
                 "--csv", tmp_path / "s.csv", "--cells", cells_csv, "--dpi", 20)  # fmt: skip
    assert result.code == 0, result.err
    sweep = load_sweep(budget_sweep_dir, target)
    with open(cells_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    reached_somewhere = False
    for row, points in zip(rows, cells(sweep).values()):
        counts = []
        for point in points:
            with h5py.File(point.path / "run.h5", "r") as f:
                best = np.maximum.accumulate(f["generation/best_fitness"][()])
                spent = np.cumsum(f["generation/evaluations"][()])
            hit = np.flatnonzero(best >= target)
            counts.append(int(spent[hit[0]]) if hit.size else None)
        reached = sorted(c for c in counts if c is not None)
        share = len(reached) / len(counts)
        assert float(row["evaluations_to_threshold_share"]) == share
        assert int(row["evaluations_to_threshold_reached"]) == len(reached)
        # The ECDF's 50% point: the evaluations by which half of the runs had reached it.
        half = (len(counts) + 1) // 2
        expected = reached[half - 1] if len(reached) >= half else float("inf")
        assert float(row["evaluations_to_threshold_ecdf_median"]) == expected
        assert float(row["threshold"]) == target
        assert int(row["evaluation_budget"]) == 100
        spent_cell = [p.evaluations for p in points]
        assert (int(row["evaluations_min"]), int(row["evaluations_max"])) == (
            min(spent_cell), max(spent_cell))  # fmt: skip
        reached_somewhere |= bool(reached)
    assert reached_somewhere
    figure = plot.sweep_figure(sweep)
    [evaluations] = [ax for ax in figure.axes if ax.get_title().startswith("evaluations to")]
    assert f"evaluations to fitness {plot._value(target)}: runtime ECDF" in evaluations.get_title()
    assert any("reached (" in t.get_text() for t in evaluations.texts)
