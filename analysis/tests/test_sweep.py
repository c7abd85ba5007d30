"""load_sweep, the `sweep` heatmaps and CSV, and a sweep's report, on jobs/tiny_sweep.toml run
with --set overrides."""

import csv
import itertools
import json
import shutil
import tomllib

import h5py
import pytest

from analysis import load_sweep, plot
from conftest import TINY_SWEEP, png_size, run_process
from test_report import embedded

JOB = tomllib.loads(TINY_SWEEP.read_text())
SWEPT = {f"ga.{key}": values for key, values in JOB["sweep"]["ga"].items()}
REPEATS = JOB["sweep"]["repeats"]
# Shorter episodes (a quicker sweep) and a second elite.
OVERRIDES = ["sim.max_time=2.5", "ga.elitism=2"]


@pytest.fixture(scope="module")
def sweep_dir(evowalk, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    overrides = [arg for assignment in OVERRIDES for arg in ("--set", assignment)]
    done = run_process([evowalk, "run", TINY_SWEEP, "--out", out, "--quiet", *overrides])
    assert done.returncode == 0, done.stderr
    return out / JOB["run"]["name"]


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
