"""`plot` writes the run figure: a PNG of the expected size with something drawn on it, and the
panels each kind of log has (walker or function task, with or without CMA-ES islands)."""

import itertools
from pathlib import Path

import h5py
import numpy as np
import pytest
from PIL import Image

from analysis import load_run, plot
from analysis.errors import AnalysisError
from analysis.sweep import Sweep, SweepPoint, facets, heatmap_axes
from conftest import png_size


def expected_size(inches, dpi):
    return round(inches[0] * dpi), round(inches[1] * dpi)


def test_plot_writes_the_run_figure_beside_the_log(cli, small_run, tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    log = run_dir / "run.h5"
    log.write_bytes(small_run.read_bytes())
    result = cli("plot", log)
    assert result.code == 0, result.err
    out = run_dir / "run.png"
    assert f"wrote {out}" in result.out
    assert png_size(out) == expected_size(plot.RUN_SIZE, plot.DPI)
    pixels = np.asarray(Image.open(out).convert("L"))
    # Curves and text: many dark pixels, far from a blank page.
    assert (pixels < 128).mean() > 0.01


def test_plot_output_and_dpi(cli, small_run, tmp_path):
    out = tmp_path / "figure.png"
    result = cli("plot", small_run, "-o", out, "--dpi", 40)
    assert result.code == 0, result.err
    assert png_size(out) == expected_size(plot.RUN_SIZE, 40)


def test_plot_into_a_missing_directory_is_an_error(cli, small_run, tmp_path):
    out = tmp_path / "no" / "figure.png"
    result = cli("plot", small_run, "-o", out)
    assert result.code == 2
    assert result.err == f"analysis: {out}: cannot write there, no directory {out.parent}\n"


def synthetic_sweep(values):
    """A sweep over `values` (key -> list) with made-up results and no logs."""
    points = [
        SweepPoint(index=n, path=Path(f"p{n}"), parameters=dict(zip(values, combo)), repeat=0,
                   seed=1, status="complete", generations=3, final_best=0.1 * n, evaluations=30,
                   evaluations_to_threshold=None, wall_seconds=1.0, error="", run=None)
        for n, combo in enumerate(itertools.product(*values.values()))
    ]  # fmt: skip
    return Sweep(Path("."), "synthetic", list(values), 1, "", points)


def test_other_swept_keys_become_facets():
    sweep = synthetic_sweep({"ga.population": [6, 8], "ga.mutation_rate": [0.1, 0.2, 0.3],
                             "islands.count": [1, 2]})  # fmt: skip
    x, y = heatmap_axes(sweep)
    assert (x, y) == ("ga.mutation_rate", "ga.population")
    groups = facets(sweep, x, y)
    assert [g.fixed for g in groups] == [{"islands.count": 1}, {"islands.count": 2}]
    assert all(len(g.cells) == 6 for g in groups)
    figure = plot.sweep_figure(sweep)
    width, height = plot.HEATMAP_SIZE
    assert png_size(plot.png_bytes(figure, 20)) == (round(2 * width * 20), round(2 * height * 20))


def test_a_one_key_sweep_has_one_row_of_cells():
    sweep = synthetic_sweep({"ga.elitism": [1, 2, 3]})
    assert heatmap_axes(sweep) == ("ga.elitism", None)
    (group,) = facets(sweep, "ga.elitism", None)
    assert set(group.cells) == {(1, None), (2, None), (3, None)}
    plot.png_bytes(plot.sweep_figure(sweep), 20)


# The run figure's panels by title, for each kind of log.
WALKER_TITLES = [
    "fitness",
    "diversity: mean distance between genomes, genes scaled to their ranges",
    *[f"best individual: {title}" for title, _, _ in plot.METRIC_PANELS],
]
SIGMA_TITLE = "CMA-ES step size sigma, as a fraction of each gene's range"


def titles(figure):
    return [ax.get_title() for ax in figure.axes]


def legend_labels(ax):
    return [text.get_text() for text in ax.get_legend().get_texts()]


def test_a_schema_2_walker_log_plots_as_before(small_run):
    run = load_run(small_run)
    figure = plot.run_figure(run)
    assert titles(figure) == WALKER_TITLES
    assert all(ax.get_yscale() == "linear" for ax in figure.axes)
    assert plot.run_figure_size(run) == plot.RUN_SIZE
    assert figure._suptitle.get_text() == "small: 2 islands x 8, 4 generations, complete"
    assert legend_labels(figure.axes[0]) == [
        "population 10-90th percentile", "island 0 best", "island 0 mean", "island 1 best",
        "island 1 mean", "best", "mean", "best so far", "migrant (colour: target island)"]
    assert legend_labels(figure.axes[1]) == ["island 0", "island 1", "all islands"]
    best = next(line for line in figure.axes[0].get_lines() if line.get_label() == "best")
    assert np.array_equal(best.get_ydata(), run.generation["best_fitness"].values)


def test_a_function_task_plots_f_on_a_log_axis_and_no_walker_panels(cli, ga_function_run,
                                                                     tmp_path):  # fmt: skip
    run = load_run(ga_function_run)
    figure = plot.run_figure(run)
    # No gait panels (their metrics are all 0) and, without CMA-ES, no step-size panel.
    assert titles(figure) == [
        "rastrigin (3-D): f = -fitness, the lower the better (0 at the optimum; drawn clipped "
        "at 1e-16)",
        "diversity: mean distance between genomes, genes scaled to their ranges (log scale)"]
    assert not any(title.startswith("best individual") for title in titles(figure))
    f_axis = figure.axes[0]
    assert f_axis.get_yscale() == "log" and f_axis.get_ylabel() == "f = -fitness (log)"
    lines = {line.get_label(): line.get_ydata() for line in f_axis.get_lines()}
    best_fitness = run.generation["best_fitness"].values
    assert np.array_equal(lines["best"], np.maximum(-best_fitness, plot.F_FLOOR))
    assert np.array_equal(lines["best so far"],
                          np.maximum(-np.fmax.accumulate(best_fitness), plot.F_FLOOR))  # fmt: skip
    assert np.array_equal(lines["island 1 best"],
                          -run.generation["island_best"].values[:, 1])  # fmt: skip
    assert "threshold (f = 1e-300)" not in lines  # below the floor: not drawn
    assert figure._suptitle.get_text().startswith(
        "ga_function: ga on rastrigin (3-D), 2 islands x 8, 6 generations")
    out = tmp_path / "function.png"
    result = cli("plot", ga_function_run, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert png_size(out) == expected_size(plot.FUNCTION_RUN_SIZE, 30)


def test_an_exact_optimum_is_drawn_at_the_floor():
    assert list(plot._f([0.0, -1e-20, -2.5])) == [plot.F_FLOOR, plot.F_FLOOR, 2.5]


@pytest.mark.parametrize("log, sigma_islands", [
    ("small_run", []), ("ga_function_run", []), ("ga_random_function_run", []),
    ("cmaes_run", [0]), ("sep_cmaes_run", [0]), ("mixed_run", [0]),
])  # fmt: skip
def test_the_sigma_panel_is_there_exactly_when_an_island_runs_cmaes(request, log, sigma_islands):
    path = request.getfixturevalue(log)
    run = load_run(path)
    figure = plot.run_figure(run)
    panels = [ax for ax in figure.axes if ax.get_title() == SIGMA_TITLE]
    assert len(panels) == bool(sigma_islands)
    width, height = plot.FUNCTION_RUN_SIZE if run.is_function else plot.RUN_SIZE
    assert plot.run_figure_size(run) == (width, height + plot.SIGMA_HEIGHT * bool(sigma_islands))
    if not sigma_islands:
        with pytest.raises(AnalysisError, match="no island runs CMA-ES"):
            plot.sigma_figure(run)
        return
    (ax,) = panels
    assert ax.get_yscale() == "log"
    with h5py.File(path, "r") as f:
        genes = f["genome/name"].shape[0]
        sigma = f["algorithm/state"][:, sigma_islands[0], genes]
    (line,) = ax.get_lines()
    assert np.array_equal(line.get_ydata(), sigma)
    assert line.get_label() == ("island 0 (cmaes)" if run.mixed_algorithms else "island 0")
    assert titles(plot.sigma_figure(run)) == [SIGMA_TITLE]


def test_islands_are_named_after_their_algorithms_when_they_differ(mixed_run):
    run = load_run(mixed_run)
    figure = plot.run_figure(run)
    # Fitness, diversity, sigma, then the walker's gait panels.
    assert titles(figure) == WALKER_TITLES[:2] + [SIGMA_TITLE] + WALKER_TITLES[2:]
    assert figure._suptitle.get_text() == (
        "mixed: 3 islands (cmaes, ga, random_search) x 6, 3 generations, complete")
    fitness = legend_labels(figure.axes[0])
    for i, name in enumerate(["cmaes", "ga", "random_search"]):
        assert f"island {i} ({name}) best" in fitness and f"island {i} ({name}) mean" in fitness
    assert legend_labels(figure.axes[1])[:3] == [
        "island 0 (cmaes)", "island 1 (ga)", "island 2 (random_search)"]


def test_titles_name_the_algorithm_and_the_task(cmaes_run, sep_cmaes_run, ga_random_function_run):
    assert plot._run_title(load_run(cmaes_run)) == (
        "cmaes: cmaes on sphere (6-D), 1 island x 8, 40 generations, complete")
    assert plot._run_title(load_run(sep_cmaes_run)).startswith("sep: sep-cmaes on sphere (6-D),")
    assert plot._run_title(load_run(ga_random_function_run)).startswith(
        "ga_random: sphere (6-D), 2 islands (ga, random_search) x 8,")
