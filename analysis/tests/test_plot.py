"""`plot` writes the run figure: a PNG of the expected size with something drawn on it."""

import itertools
from pathlib import Path

import numpy as np
from PIL import Image

from analysis import plot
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
