"""MAP-Elites islands: archives decoded from algorithm/state of logs made here by hand (every
cell's elite known), their coverage and QD-score, the archive command, the panels of plot and
report, animate --cell, and the other commands on such logs."""

import json
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from analysis import animate, compare, load_run, plot
from analysis.errors import AnalysisError
from analysis.load import MapElitesGrid, decode_map_elites
from conftest import MAP_ELITES_GENERATIONS, png_size

NAN = np.nan

# Island 0 of the walker log runs MAP-Elites over front_duty x hind_duty, 2 x 3 cells over
# [0, 1] x [0, 1]; island 1 runs the GA. Island 0's individuals: generation -> (fitness,
# front_duty, hind_duty) of each index.
POPULATION = [
    [(0.10, 0.2, 0.1), (0.50, 0.7, 0.5), (0.30, 0.3, 0.2), (0.20, 1.4, 0.9)],
    [(0.25, 0.1, 0.1), (0.60, 0.9, 0.4), (0.05, 0.4, 0.8), (0.40, -0.2, 0.5)],
    [(0.35, 0.45, 0.95), (0.15, 0.8, 0.4), (0.01, 0.2, 0.2), (0.12, 0.6, 0.9)],
]
# Its archive after each generation, worked out by hand: cell -> (generation, index) of the
# elite. Generation 0: index 2 beats index 0 in cell (0, 0); index 3 (front_duty 1.4, outside
# the range) goes to the edge cell (1, 2). Generation 1: index 0 does not beat cell (0, 0)'s
# 0.30; index 1 beats cell (1, 1)'s 0.50; index 3 (front_duty -0.2) fills the edge cell (0, 1).
# Generation 2: index 0 beats cell (0, 2)'s 0.05; cell (1, 0) stays empty.
ARCHIVE = [
    {(0, 0): (0, 2), (1, 1): (0, 1), (1, 2): (0, 3)},
    {(0, 0): (0, 2), (0, 1): (1, 3), (0, 2): (1, 2), (1, 1): (1, 1), (1, 2): (0, 3)},
    {(0, 0): (0, 2), (0, 1): (1, 3), (0, 2): (2, 0), (1, 1): (1, 1), (1, 2): (0, 3)},
]
FINAL_FITNESS = [[0.30, 0.40, 0.35], [NAN, 0.60, 0.20]]
COVERAGE = [3 / 6, 5 / 6, 5 / 6]
# qd_offset = -1: each elite adds its fitness + 1.
QD_SCORE = [1.3 + 1.5 + 1.2, 1.3 + 1.4 + 1.05 + 1.6 + 1.2, 1.3 + 1.4 + 1.35 + 1.6 + 1.2]
GENES = ["amplitude", "frequency", "phase"]
GENE_UNITS = ["rad", "Hz", "rad"]
CELL_VALUES = 3 + 2 + len(GENES)  # fitness, generation, index, 2 descriptors, the genome

WALKER_JOB = """
[run]
name = "elites"
generations = 3
fitness_threshold = 2.0

[fitness]
distance_weight = 1.0
speed_weight = 0.0

[sim]
timestep = 0.004166666666666667

[algorithm]
islands = ["map_elites", "ga"]

[map_elites]
descriptors = ["front_duty", "hind_duty"]
bins = [2, 3]
lower = [0.0, 0.0]
upper = [1.0, 1.0]
iso_sigma = 0.05
line_sigma = 0.2
qd_offset = -1.0

[ga]
population = 4

[islands]
count = 2
"""


def genome_of(generation, island, index):
    """The made-up genome of an individual of the walker log."""
    return [generation + 0.1 * index, 1.0 + index + island, -0.5 * generation]


def write_log(path, job, fitness, genome, algorithms, states, lower, upper, gene_names,
              gene_units):  # fmt: skip
    """A complete schema-3 run log as evowalk writes it: fitness [generation, island,
    individual], genome [..., gene], each island's algorithm and its state rows (island -> rows
    [generation, value]; the others have none); every metric 0, no migrations."""
    generations, islands, population = fitness.shape
    sizes = [len(states[i][0]) if i in states else 0 for i in range(islands)]
    state = np.full((generations, islands, max(sizes)), NAN)
    for island, rows in states.items():
        state[:, island, : sizes[island]] = rows
    with h5py.File(path, "w") as f:
        f.attrs.update({"schema": "evowalk-run", "schema_version": 3, "islands": islands,
                        "population": population, "seed": 7, "scenarios": 1,
                        "evowalk_version": "0.1.0", "git_commit": "test"})  # fmt: skip
        f["status"] = "complete"
        f["generations_completed"] = generations
        f["job"] = job
        f["provenance"] = json.dumps({"hosts": ["here"], "ranks": 1, "threads": 1})
        best = np.nanmax(fitness, axis=2)
        for name, values in (("best_fitness", best.max(axis=1)), ("island_best", best),
                             ("island_mean", np.nanmean(fitness, axis=2)),
                             ("evaluations", np.full(generations, islands * population)),
                             ("wall_seconds", np.ones(generations)),
                             ("evaluation_seconds", np.full(generations, 0.5))):  # fmt: skip
            f[f"generation/{name}"] = values
        f["genome/name"] = np.array([n.encode() for n in gene_names])
        f["genome/unit"] = np.array([u.encode() for u in gene_units])
        f["genome/lower"], f["genome/upper"] = lower, upper
        f["population/genome"], f["population/fitness"] = genome, fitness
        f["population/origin"] = np.full(fitness.shape, 2, dtype=np.int8)
        f["population/origin"].attrs["names"] = [b"random", b"elite", b"offspring", b"migrant"]
        f["population/parents"] = np.full(fitness.shape + (2,), -1, dtype=np.int64)
        f["population/termination"] = np.zeros(fitness.shape, dtype=np.int8)
        f["population/termination"].attrs["names"] = [b"time", b"fell"]
        panels = [name for _, _, names in plot.METRIC_PANELS for name in names]
        for name in ("sim_time", "steps", *panels):
            f[f"population/{name}"] = np.zeros(fitness.shape)
        for name in ("generation", "source_island", "source_index", "target_island",
                     "target_index"):  # fmt: skip
            f[f"migration/{name}"] = np.zeros(0, dtype=np.int64)
        f["migration/fitness"] = np.zeros(0)
        f["algorithm/name"] = np.array([name.encode() for name in algorithms])
        f["algorithm/state_size"] = np.array(sizes, dtype=np.int64)
        f["algorithm/state"] = state
    return path


def archive_row(bins, elites):
    """One logged archive: cell -> [fitness, generation, index, descriptors..., genome...];
    every other cell NaN."""
    width = len(next(iter(elites.values())))
    cells = np.full((*bins, width), NAN)
    for cell, values in elites.items():
        cells[cell] = values
    return cells.reshape(-1)


def walker_rows():
    """Island 0's state rows of the walker log, from ARCHIVE and POPULATION."""
    rows = []
    for archive in ARCHIVE:
        cells = {}
        for cell, (g, p) in archive.items():
            fitness, front, hind = POPULATION[g][p]
            cells[cell] = [fitness, g, p, front, hind, *genome_of(g, 0, p)]
        rows.append(archive_row((2, 3), cells))
    return np.array(rows)


@pytest.fixture
def walker_log(tmp_path):
    """The walker log: island 0 MAP-Elites (POPULATION, ARCHIVE), island 1 the GA; 3 generations
    of 4 individuals."""
    fitness = np.array([[[f for f, _, _ in g], [0.05, 0.02, 0.07, 0.01]] for g in POPULATION])
    genome = np.array([[[genome_of(g, i, p) for p in range(4)] for i in range(2)]
                       for g in range(3)])  # fmt: skip
    directory = tmp_path / "elites"
    directory.mkdir()
    return write_log(directory / "run.h5", WALKER_JOB, fitness, genome, ["map_elites", "ga"],
                     {0: walker_rows()}, [-5.0, 0.5, -3.0], [5.0, 3.0, 3.0], GENES,
                     GENE_UNITS)  # fmt: skip


def function_log(path, descriptors, bins, elites, generations=2):
    """A MAP-Elites island on the 3-D sphere over the `descriptors` (genes, [-1, 1] each) with
    `bins`, 4 individuals a generation: `elites` is each generation's archive, cell -> (index,
    fitness); the elite's genome and descriptors are those of the logged individual."""
    rng = np.random.default_rng(1)
    genome = rng.uniform(-1, 1, (generations, 1, 4, 3))
    fitness = -(genome**2).sum(axis=-1)
    columns = [int(name[1]) for name in descriptors]
    rows = []
    for g, archive in enumerate(elites):
        cells = {}
        for cell, (p, value) in archive.items():
            fitness[g, 0, p] = value
            x = genome[g, 0, p]
            cells[cell] = [value, g, p, *x[columns], *x]
        rows.append(archive_row(bins, cells))
    names = ", ".join(f'"{name}"' for name in descriptors)
    job = (f'[run]\nname = "qd"\ngenerations = {generations}\nfitness_threshold = -1e-300\n'
           '[task]\nkind = "sphere"\ndimension = 3\n[algorithm]\nkind = "map_elites"\n'
           f"[map_elites]\ndescriptors = [{names}]\nbins = {list(bins)}\n"
           f"lower = {[-1.0] * len(bins)}\nupper = {[1.0] * len(bins)}\nqd_offset = -10.0\n"
           "[ga]\npopulation = 4\n")  # fmt: skip
    return write_log(path, job, fitness, genome, ["map_elites"], {0: np.array(rows)},
                     [-1.0] * 3, [1.0] * 3, ["x0", "x1", "x2"], [""] * 3)  # fmt: skip


def unit_grid(bins, qd_offset=0.0):
    """A grid of `bins` cells over [0, 1] along descriptors d0, d1, ..."""
    names = tuple(f"d{k}" for k in range(len(bins)))
    return MapElitesGrid(names, ("",) * len(bins), bins, (0.0,) * len(bins), (1.0,) * len(bins),
                         qd_offset)  # fmt: skip


def test_decode_reads_each_cell_of_the_rows():
    # 3 cells along one descriptor, 2 genes: 3 x (3 + 1 + 2) values a row.
    rows = np.full((2, 18), NAN)
    rows[0, 6:12] = [0.5, 0, 3, 0.41, 7.0, 8.0]  # cell 1: fitness 0.5, generation 0, index 3
    rows[1, 6:12] = [0.5, 0, 3, 0.41, 7.0, 8.0]
    rows[1, 12:18] = [-2.0, 1, 0, 1.7, 9.0, 10.0]  # cell 2, a descriptor above the range
    archive = decode_map_elites(rows, unit_grid((3,), qd_offset=-3.0), 2)
    assert np.array_equal(archive.fitness, [[NAN, 0.5, NAN], [NAN, 0.5, -2.0]], equal_nan=True)
    assert archive.source_generation.tolist() == [[-1, 0, -1], [-1, 0, 1]]
    assert archive.source_index.tolist() == [[-1, 3, -1], [-1, 3, 0]]
    assert archive.source_index.dtype == np.int64
    assert np.array_equal(archive.descriptors[1, :, 0], [NAN, 0.41, 1.7], equal_nan=True)
    assert np.array_equal(archive.genomes[1, 2], [9.0, 10.0])
    assert np.all(np.isnan(archive.genomes[:, 0]))
    assert archive.filled.tolist() == [[False, True, False], [False, True, True]]
    assert list(archive.coverage) == [1 / 3, 2 / 3]
    assert list(archive.qd_score) == [3.5, 3.5 + 1.0]
    best = archive.best(1)
    assert (best.cell, best.fitness, best.generation, best.index) == ((1,), 0.5, 0, 3)
    assert [e.cell for e in archive.elites(1)] == [(1,), (2,)]
    assert archive.elite(0, (2,)) is None
    # Three descriptors: the cells in row-major order, the first slowest.
    rows = np.full((1, 2 * 3 * 2 * 7), NAN)
    cell = (1 * 3 + 2) * 2 + 0  # cell (1, 2, 0)
    rows[0, cell * 7 : cell * 7 + 7] = [4.0, 0, 1, 0.6, 0.9, 0.2, 5.0]
    archive = decode_map_elites(rows, unit_grid((2, 3, 2)), 1)
    assert archive.fitness.shape == (1, 2, 3, 2) and archive.genomes.shape == (1, 2, 3, 2, 1)
    assert np.argwhere(archive.filled[0]).tolist() == [[1, 2, 0]]
    assert list(archive.descriptors[0, 1, 2, 0]) == [0.6, 0.9, 0.2]


def test_an_empty_archive_has_no_coverage_and_no_score():
    archive = decode_map_elites(np.full((2, 2 * 5), NAN), unit_grid((2,)), 1)
    assert list(archive.coverage) == [0, 0] and list(archive.qd_score) == [0, 0]
    assert archive.best(1) is None and archive.elites(1) == []


def test_decode_refuses_rows_of_the_wrong_width_and_impossible_elites():
    with pytest.raises(ValueError, match=r"^a MAP-Elites archive of 6 cells \(2 x 3\) with 2 "
                       r"descriptors and 3 genes has 48 values \(6 x 8\), not 47$"):  # fmt: skip
        decode_map_elites(np.zeros((1, 47)), unit_grid((2, 3)), 3)
    rows = np.full((2, 2 * 5), NAN)
    rows[0, :5] = [1.0, 1, 0, 0.5, 0.5]  # after generation 0, an elite of generation 1
    with pytest.raises(ValueError, match=r"cell \(0\) after generation 0 names generation 1, "
                       "index 0: no individual logged by then"):  # fmt: skip
        decode_map_elites(rows, unit_grid((2,)), 1)
    rows[0, :5] = [1.0, 0, NAN, 0.5, 0.5]
    with pytest.raises(ValueError, match="names generation 0, index nan"):
        decode_map_elites(rows, unit_grid((2,)), 1)
    archive = decode_map_elites(np.full((1, 12 * 5), NAN), unit_grid((3, 4)), 0)
    with pytest.raises(ValueError, match=r"cell \(1\) has 1 index, but the archive has 2 "
                       r"descriptors \(d0, d1\): one index each"):  # fmt: skip
        archive.elite(0, (1,))
    with pytest.raises(ValueError, match=r"cell \(3, 0\) is out of range: the archive has cells "
                       "0 to 2 along d0, 0 to 3 along d1"):  # fmt: skip
        archive.elite(0, (3, 0))


def test_the_archive_of_a_log(walker_log):
    run = load_run(walker_log)
    assert run.algorithms == ["map_elites", "ga"] and run.map_elites_islands == [0]
    assert run.island_label(0) == "island 0 (map_elites)"
    grid = run.map_elites_grid
    assert grid == MapElitesGrid(("front_duty", "hind_duty"), ("", ""), (2, 3), (0.0, 0.0),
                                 (1.0, 1.0), -1.0)  # fmt: skip
    archive = run.map_elites_archive(0)
    assert archive.fitness.shape == (3, 2, 3)
    assert np.array_equal(archive.fitness[-1], FINAL_FITNESS, equal_nan=True)
    for g, cells in enumerate(ARCHIVE):
        assert {tuple(c) for c in np.argwhere(archive.filled[g])} == set(cells)
        for cell, (source, index) in cells.items():
            assert archive.source_generation[(g, *cell)] == source
            assert archive.source_index[(g, *cell)] == index
            # The elite is the logged individual: its fitness, genome and descriptors.
            assert archive.fitness[(g, *cell)] == run.fitness.values[source, 0, index]
            assert np.array_equal(archive.genomes[(g, *cell)], run.genome.values[source, 0, index])
            assert list(archive.descriptors[(g, *cell)]) == list(POPULATION[source][index][1:])
    assert archive.source_generation[2, 1, 0] == archive.source_index[2, 1, 0] == -1
    assert np.all(np.isnan(archive.descriptors[2, 1, 0]))
    assert run.coverage(0).dims == run.qd_score(0).dims == ("generation",)
    assert np.allclose(run.coverage(0).values, COVERAGE)
    assert np.allclose(run.qd_score(0).values, QD_SCORE)


def test_islands_without_an_archive_are_refused(walker_log, tmp_path):
    run = load_run(walker_log)
    with pytest.raises(AnalysisError, match="island 1 runs ga, not map_elites, cma_me or cma_mae: "
                       "it has no MAP-Elites archive"):  # fmt: skip
        run.coverage(1)
    with pytest.raises(AnalysisError, match="island 2 is out of range"):
        run.qd_score(2)
    with pytest.raises(AnalysisError, match="island 0 runs map_elites, not cmaes"):
        run.cmaes_sigma(0)
    with pytest.raises(AnalysisError, match="population=True"):
        load_run(walker_log, population=False).map_elites_archive(0)
    # A state of the wrong size, and a job without its [map_elites] table.
    copy = tmp_path / "run.h5"
    shutil.copyfile(walker_log, copy)
    with h5py.File(copy, "r+") as f:
        f["algorithm/state_size"][0] = 47
    with pytest.raises(AnalysisError, match=rf"^{copy}: algorithm/state of island 0: a MAP-Elites "
                       r"archive of 6 cells \(2 x 3\) with 2 descriptors and 3 genes has 48 "
                       r"values \(6 x 8\), not 47$"):  # fmt: skip
        load_run(copy).map_elites_archive(0)
    with h5py.File(copy, "r+") as f:
        del f["job"]
        f["job"] = WALKER_JOB.replace("[map_elites]", "[other]")
    with pytest.raises(AnalysisError, match=r"the job's \[map_elites\] is unreadable \(the job "
                       r"has no \[map_elites\] table\)"):  # fmt: skip
        load_run(copy).coverage(0)


def test_archive_text(cli, walker_log):
    result = cli("archive", walker_log, "--text")
    assert result.code == 0, result.err
    assert result.out.splitlines() == [
        f"{walker_log}: island 0's MAP-Elites archive after generation 2 (generations 0 to 2 "
        "logged)",
        "descriptor front_duty: [0, 1] in 2 cells of 0.5",
        "descriptor hind_duty: [0, 1] in 3 cells of 0.333333",
        "coverage: 5 of 6 cells filled (83.3%)",
        "QD-score: 6.85 (the sum over the filled cells of fitness - qd_offset, qd_offset = -1)",
        "best cell: (1, 1), fitness 0.6 (generation 1, index 1)",
        f"replay an elite: evowalk evaluate --from {walker_log} --generation G --island 0 "
        "--index P",
        f"animate one: python3 -m analysis animate {walker_log} --island 0 --cell i,j",
        "",
        "cell    front_duty  hind_duty  fitness  generation  index",
        "(0, 0)         0.3        0.2      0.3           0      2",
        "(0, 1)        -0.2        0.5      0.4           1      3",
        "(0, 2)        0.45       0.95     0.35           2      0",
        "(1, 1)         0.9        0.4      0.6           1      1",
        "(1, 2)         1.4        0.9      0.2           0      3",
    ]
    result = cli("archive", walker_log, "--text", "--generation", 0, "--island", 0)
    assert result.code == 0, result.err
    lines = result.out.splitlines()
    assert "coverage: 3 of 6 cells filled (50.0%)" in lines
    assert "best cell: (1, 1), fitness 0.5 (generation 0, index 1)" in lines
    assert [line.split()[:2] for line in lines[-3:]] == [["(0,", "0)"], ["(1,", "1)"],
                                                         ["(1,", "2)"]]  # fmt: skip


def test_archive_draws_the_heatmap_beside_the_log(cli, walker_log, tmp_path):
    result = cli("archive", walker_log, "--dpi", 40)
    assert result.code == 0, result.err
    out = walker_log.parent / "run_archive_island0.png"
    assert result.out == f"wrote {out}\n"
    assert png_size(out) == (round(plot.ARCHIVE_SIZE[0] * 40), round(plot.ARCHIVE_SIZE[1] * 40))
    chosen = tmp_path / "first.png"
    result = cli("archive", walker_log, "--generation", 0, "-o", chosen, "--dpi", 20)
    assert result.code == 0 and png_size(chosen) == (140, 110)


def heatmap(ax):
    """The cells an archive panel shows ([y, x]), NaN where empty."""
    (image,) = ax.get_images()
    return np.ma.filled(image.get_array().astype(float), NAN)


def test_the_heatmap_shows_each_cell_with_empty_ones_blank(walker_log):
    run = load_run(walker_log)
    figure = plot.archive_figure(run, 0, generation=1)
    ax = figure.axes[0]
    # front_duty along x, hind_duty along y: the transpose of [front_duty, hind_duty].
    expected = [[0.30, NAN], [0.40, 0.60], [0.05, 0.20]]
    assert np.array_equal(heatmap(ax), expected, equal_nan=True)
    (image,) = ax.get_images()
    assert list(image.get_extent()) == [0.0, 1.0, 0.0, 1.0]
    assert list(image.cmap.get_bad()[:3]) == [1.0, 1.0, 1.0]  # empty cells white
    assert ax.get_xlabel() == "front_duty: 2 cells over [0, 1]"
    assert ax.get_ylabel() == "hind_duty: 3 cells over [0, 1]"
    assert ax.get_title() == ("island 0 (map_elites): archive after generation 1\n5 of 6 "
                              "cells filled (83.3%), QD-score 6.55; red outline: the best "
                              "cell")  # fmt: skip
    (outline,) = ax.patches  # the best cell, (1, 1): x in [0.5, 1], y in [1/3, 2/3]
    assert outline.get_xy() == (0.5, 1 / 3) and outline.get_width() == 0.5
    assert figure.axes[1].get_ylabel() == "fitness"  # the colour bar


def test_one_descriptor_is_a_strip_and_three_show_the_best_over_the_third(tmp_path):
    strip = function_log(tmp_path / "strip.h5", ["x0"], (4,),
                         [{(1,): (0, -0.5)}, {(1,): (0, -0.5), (3,): (2, -0.01)}])  # fmt: skip
    ax = plot.archive_figure(load_run(strip), 0).axes[0]
    # A function task: f = -fitness in logarithmic colours.
    assert np.array_equal(heatmap(ax), [[NAN, 0.5, NAN, 0.01]], equal_nan=True)
    assert isinstance(ax.get_images()[0].norm, plot.LogNorm)
    assert ax.get_yticks().size == 0 and ax.get_xlabel() == "x0: 4 cells over [-1, 1]"
    cells = {(0, 1, 0): (0, -3.0), (0, 1, 1): (1, -0.2), (1, 0, 1): (2, -0.7)}
    cube = function_log(tmp_path / "cube.h5", ["x0", "x1", "x2"], (2, 2, 2), [cells, cells])
    run = load_run(cube)
    ax = plot.archive_figure(run, 0).axes[0]
    # [x1, x0] after the best (largest fitness, smallest f) over x2.
    assert np.array_equal(heatmap(ax), [[NAN, 0.7], [0.2, NAN]], equal_nan=True)
    assert ax.get_title().endswith("\ncolour: the best over x2: 2 cells over [-1, 1]")
    assert np.isclose(run.qd_score(0).values[-1], 3 * 10 - 3.9)


def test_the_run_figure_adds_coverage_qd_score_and_the_archive(cli, walker_log, tmp_path):
    run = load_run(walker_log)
    figure = plot.run_figure(run)
    width, height = plot.RUN_SIZE
    assert plot.run_figure_size(run) == (width, height + plot.QD_HEIGHT + plot.ARCHIVE_HEIGHT)
    titles = [ax.get_title() for ax in figure.axes]
    coverage = titles.index("MAP-Elites coverage: the share of the 6 cells filled")
    qd = titles.index("MAP-Elites QD-score: the sum over the filled cells of fitness + 1")
    archive = next(k for k, t in enumerate(titles) if t.startswith("island 0 (map_elites): arch"))
    assert 1 < coverage < qd < archive < titles.index("best individual: distance")
    (line,) = figure.axes[coverage].get_lines()
    assert np.allclose(line.get_ydata(), COVERAGE) and line.get_label() == "island 0 (map_elites)"
    (line,) = figure.axes[qd].get_lines()
    assert np.allclose(line.get_ydata(), QD_SCORE)
    assert np.array_equal(heatmap(figure.axes[archive]), np.array(FINAL_FITNESS).T, equal_nan=True)
    out = tmp_path / "run.png"
    result = cli("plot", walker_log, "-o", out, "--dpi", 20)
    assert result.code == 0, result.err
    assert png_size(out) == tuple(round(v * 20) for v in plot.run_figure_size(run))


def test_many_map_elites_islands_draw_the_first_archives(tmp_path):
    rows = walker_rows()
    fitness = np.full((3, 5, 4), 0.1)
    job = WALKER_JOB.replace('islands = ["map_elites", "ga"]', 'kind = "map_elites"')
    path = write_log(tmp_path / "five.h5", job.replace("count = 2", "count = 5"), fitness,
                     np.zeros((3, 5, 4, 3)), ["map_elites"] * 5, {i: rows for i in range(5)},
                     [-5.0] * 3, [5.0] * 3, GENES, GENE_UNITS)  # fmt: skip
    run = load_run(path)
    figure = plot.run_figure(run)
    drawn = [ax.get_title() for ax in figure.axes if "archive after" in ax.get_title()]
    assert [title.split(":")[0] for title in drawn] == [f"island {i}" for i in range(4)]
    assert figure._suptitle.get_text().endswith("\narchives of the first 4 MAP-Elites islands "
                                                "only; the archive command draws any island's")
    height = plot.RUN_SIZE[1] + plot.QD_HEIGHT + 2 * plot.ARCHIVE_HEIGHT
    assert plot.run_figure_size(run)[1] == height
    assert len(figure.axes[2].get_lines()) == 5  # coverage of every island


def test_archive_errors(cli, walker_log, tmp_path):
    result = cli("archive", walker_log, "--island", 1)
    assert result.code == 2
    assert result.err == (f"analysis: {walker_log}: island 1 runs ga, not map_elites, cma_me or "
                          "cma_mae: it has no MAP-Elites archive\n")  # fmt: skip
    result = cli("archive", walker_log, "--generation", 3, "--text")
    assert result.code == 2 and "generation 3 is out of range: the log has generations 0 to 2" in (
        result.err)
    ga = write_log(tmp_path / "ga.h5", WALKER_JOB.replace('"map_elites", ', '"cmaes", '),
                   np.zeros((1, 2, 4)), np.zeros((1, 2, 4, 3)), ["cmaes", "ga"], {},
                   [-5.0] * 3, [5.0] * 3, GENES, GENE_UNITS)  # fmt: skip
    result = cli("archive", ga, "--text")
    assert result.code == 2
    assert result.err == (f"analysis: {ga}: no island runs map_elites, so there is no archive "
                          "(the islands run cmaes, ga)\n")  # fmt: skip
    with pytest.raises(AnalysisError, match="no island runs MAP-Elites: there is no coverage"):
        plot.qd_figure(load_run(ga))


@pytest.fixture
def replayed(monkeypatch):
    """Stands in for the replay: the individuals animate would replay, as (generation, island,
    index), and where it would write them."""
    calls = []

    def replay(run, where, out, evowalk, fps, every, dpi):
        calls.append(((where.generation, where.island, where.index), out.name))
        return 5

    monkeypatch.setattr(animate, "animate", replay)
    return calls


def test_animate_cell_replays_the_elite_of_the_cell(cli, walker_log, replayed):
    result = cli("animate", walker_log, "--cell", "0,2")
    assert result.code == 0, result.err
    assert result.out == f"wrote {walker_log.parent / 'walker_g2_i0_p0.gif'} (5 frames)\n"
    # The archive after generation 1 held another elite there; --island names the island.
    assert cli("animate", walker_log, "--cell", "0,2", "--generation", 1, "--island", 0).code == 0
    assert cli("animate", walker_log, "--cell", "1, 2").code == 0
    assert replayed == [((2, 0, 0), "walker_g2_i0_p0.gif"), ((1, 0, 2), "walker_g1_i0_p2.gif"),
                        ((0, 0, 3), "walker_g0_i0_p3.gif")]  # fmt: skip


@pytest.mark.parametrize("args, message", [
    (["--cell", "1,0"], "cell (1, 0) of island 0's archive is empty after generation 2: it has "
     "no elite (5 of 6 cells are filled; archive --text lists them)"),
    (["--cell", "0,1", "--generation", 0], "cell (0, 1) of island 0's archive is empty after "
     "generation 0: it has no elite (3 of 6 cells are filled; archive --text lists them)"),
    (["--cell", "1"], "island 0's archive: cell (1) has 1 index, but the archive has 2 "
     "descriptors (front_duty, hind_duty): one index each"),
    (["--cell", "0,1,2"], "island 0's archive: cell (0, 1, 2) has 3 indices, but the archive "
     "has 2 descriptors (front_duty, hind_duty): one index each"),
    (["--cell", "2,0"], "island 0's archive: cell (2, 0) is out of range: the archive has cells "
     "0 to 1 along front_duty, 0 to 2 along hind_duty"),
    (["--cell", "0,0", "--island", 1], "island 1 runs ga, not map_elites, cma_me or cma_mae: it "
     "has no MAP-Elites archive"),
])  # fmt: skip
def test_animate_cell_errors(cli, walker_log, replayed, args, message):
    result = cli("animate", walker_log, *args)
    assert result.code == 2
    assert result.err == f"analysis: {walker_log}: {message}\n"
    assert replayed == []


def test_animate_cell_arguments(cli, walker_log, capsys):
    for args in (["--cell", "a,1"], ["--cell", "-1,0"], ["--cell", "0,0", "--index", "1"],
                 ["--cell", "0,0", "--best"]):  # fmt: skip
        with pytest.raises(SystemExit) as exit:
            cli("animate", walker_log, *args)
        assert exit.value.code == 2
    assert "argument --cell: expected cell indices separated by commas" in capsys.readouterr().err


def test_the_report_shows_coverage_qd_score_and_the_archives(cli, walker_log, tmp_path):
    from test_report import embedded

    out = tmp_path / "report.html"
    result = cli("report", walker_log, "-o", out, "--no-animation", "--dpi", 20)
    assert result.code == 0, result.err
    page = out.read_text()
    assert set(embedded(page)) == {"fitness", "diversity", "qd", "archive0", "metrics"}
    assert ("<td>MAP-Elites descriptors</td><td>front_duty [0, 1] in 2 cells, hind_duty [0, 1] "
            "in 3 cells: 6 cells; QD-score offset -1</td>") in page  # fmt: skip
    assert ("<td>MAP-Elites island 0 archive, last generation</td><td>5 of 6 cells filled "
            "(83.3%), QD-score 6.85; best cell (1, 1): fitness 0.6 (generation 1, individual "
            "1)</td>") in page  # fmt: skip
    assert "<td>algorithm</td><td>island 0 map_elites, island 1 ga</td>" in page


def test_watch_and_compare_read_map_elites_logs(cli, walker_log, tmp_path):
    result = cli("watch", walker_log, "--text")
    assert result.code == 0, result.err
    assert result.out.splitlines()[-1] == f"{walker_log}: complete after 3 generations"
    out = tmp_path / "watched.png"
    result = cli("watch", walker_log, "-o", out, "--dpi", 10)
    assert result.code == 0 and png_size(out)[1] == round(10 * plot.run_figure_size(
        load_run(walker_log))[1])  # fmt: skip
    copies = []
    for k in range(4):
        copies.append(tmp_path / f"copy{k}.h5")
        shutil.copyfile(walker_log, copies[-1])
    result = cli("compare", *copies, "--label", "A", "--label", "A", "--label", "B", "--label",
                 "B", "-o", tmp_path / "compare.png")  # fmt: skip
    assert result.code == 0, result.err
    # Each group's median final best fitness: the best so far, 0.6.
    rows = [line.split()[:3] for line in result.out.splitlines()[3:5]]
    assert rows == [["A", "2", "0.6"], ["B", "2", "0.6"]]


def cell_of(values, grid):
    """The cell descriptor values fall in, as evowalk bins them: values outside a range go to
    its edge cell."""
    ranges = zip(values, grid.lower, grid.upper, grid.bins)
    return tuple(int(np.clip(np.floor((v - low) / (high - low) * bins), 0, bins - 1))
                 for v, low, high, bins in ranges)  # fmt: skip


def test_a_real_archive_holds_the_best_of_each_cell_so_far(map_elites_run):
    run = load_run(map_elites_run)
    assert run.algorithms == ["map_elites"] and run.schema_version == 6
    assert list(run.algorithm_state_size) == [0]  # the archive is all of its state
    assert (list(run.archive_cells), list(run.archive_cell_size)) == ([64], [3 + 2 + 4])
    # archive/ holds one row per insertion: no more than the individuals evaluated.
    changes = run.archive_changes
    assert changes["changes"].sum() == len(changes["cell"]) <= run.generations * run.population
    grid = run.map_elites_grid
    assert (grid.names, grid.bins) == (("x0", "x1"), (8, 8))
    assert (grid.lower, grid.upper) == (tuple(run.lower[:2]), tuple(run.upper[:2]))
    archive = run.map_elites_archive(0)
    assert archive.fitness.shape == (MAP_ELITES_GENERATIONS, 8, 8)
    fitness, genome = run.fitness.values[:, 0], run.genome.values[:, 0]
    for g in range(run.generations):
        # Each elite is a logged individual of then or before, in the cell of its descriptors
        # (the genes x0, x1).
        for elite in archive.elites(g):
            assert elite.generation <= g
            assert elite.fitness == fitness[elite.generation, elite.index]
            assert np.array_equal(elite.genome, genome[elite.generation, elite.index])
            assert np.array_equal(elite.descriptors, elite.genome[:2])
            assert cell_of(elite.descriptors, grid) == elite.cell
        # Row g has generation g in it: no individual of g beats its cell's elite.
        for p in range(run.population):
            assert archive.fitness[(g, *cell_of(genome[g, p, :2], grid))] >= fitness[g, p]
    # Cells are never emptied, and their elites never get worse.
    filled = archive.filled
    assert np.all(filled[1:] >= filled[:-1])
    assert np.all(np.diff(archive.fitness, axis=0)[filled[:-1]] >= 0)
    assert np.all(np.diff(run.coverage(0).values) >= 0) and run.coverage(0).values[-1] > 0.25


def test_animate_cell_replays_a_real_elite(cli, map_elites_walker_run, tmp_path):
    run = load_run(map_elites_walker_run)
    assert run.map_elites_islands == [0]
    archive = run.map_elites_archive(0)
    metrics = run.metrics
    for elite in archive.elites(run.generations - 1):
        where = (elite.generation, 0, elite.index)
        duty = [metrics[f"duty_factor_{leg}"].values[where]
                for leg in ("front_left", "front_right", "hind_left", "hind_right")]  # fmt: skip
        assert np.allclose(elite.descriptors, [np.mean(duty[:2]), np.mean(duty[2:])])
    best = archive.best(run.generations - 1)
    out = tmp_path / "elite.gif"
    cell = ",".join(map(str, best.cell))
    result = cli("animate", map_elites_walker_run, "--cell", cell, "-o", out, "--every", 120,
                 "--dpi", 20)  # fmt: skip
    assert result.code == 0, result.err
    steps = int(metrics["steps"].values[best.generation, 0, best.index])
    assert f"({steps // 120 + 1} frames)" in result.out


def test_the_illumination_of_a_map_elites_run_is_its_archive(map_elites_run):
    # The walkers a run logged, put in the grid as an island does, give back its archive exactly.
    run = load_run(map_elites_run)
    archive = run.map_elites_archive(0)
    cells = compare.illumination(run, run.map_elites_grid)
    assert np.array_equal(~np.isnan(cells), archive.filled[-1])
    assert np.array_equal(cells[archive.filled[-1]], archive.fitness[-1][archive.filled[-1]])


LEG_DUTIES = ("front_left_duty", "front_right_duty", "hind_left_duty", "hind_right_duty")


def test_the_four_legs_duty_factors_span_an_archive_drawn_nested(cli, evowalk, tmp_path):
    # A MAP-Elites island over each leg's duty factor, 4-D: the walkers it logged, put in its
    # grid from their duty_factor_<leg> metrics, give back its archive exactly, and `archive`
    # draws it as a nested grid.
    from conftest import QUICKSTART, run_evowalk, settings

    descriptors = "[" + ",".join(f'"{d}"' for d in LEG_DUTIES) + "]"
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", tmp_path, "--quiet", "--set", "run.name=legs",
        "--set", "run.generations=3", "--set", 'algorithm.kind="map_elites"',
        "--set", f"map_elites.descriptors={descriptors}",
        "--set", "map_elites.bins=[3,2,2,3]",
        *settings(islands__count=1, ga__population=8, sim__max_time=1.5),
    )  # fmt: skip
    run = load_run(tmp_path / "legs" / "run.h5")
    grid = run.map_elites_grid
    assert grid.names == LEG_DUTIES and grid.bins == (3, 2, 2, 3) and grid.cells == 36
    archive = run.map_elites_archive(0)
    cells = compare.illumination(run, grid)
    assert archive.filled[-1].sum() >= 2
    assert np.array_equal(~np.isnan(cells), archive.filled[-1])
    assert np.array_equal(cells[archive.filled[-1]], archive.fitness[-1][archive.filled[-1]])
    out = tmp_path / "legs.png"
    result = cli("archive", run.path, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert out.stat().st_size > 0


def test_a_nested_archive_image_shows_every_cell_once_where_its_pixel_is():
    from analysis.plot import _archive_image, _archive_pixel

    bins = (2, 3, 4, 5)
    fitness = np.arange(np.prod(bins), dtype=float).reshape(bins)
    image = _archive_image(fitness, bins)
    assert image.shape == (3 * 5, 2 * 4)
    seen = set()
    for cell in np.ndindex(bins):
        column, row = _archive_pixel(cell, bins)
        assert image[row, column] == fitness[cell]
        seen.add((row, column))
    assert len(seen) == image.size


def test_the_illumination_of_any_run_holds_the_best_walker_of_each_cell(map_elites_walker_run):
    # Island 1 runs the GA: its walkers fill the grid too, and island 0's archive is part of it.
    run = load_run(map_elites_walker_run)
    grid = run.map_elites_grid
    cells = compare.illumination(run, grid)
    filled = run.map_elites_archive(0).filled[-1]
    assert np.all(~np.isnan(cells[filled]))
    assert np.all(cells[filled] >= run.map_elites_archive(0).fitness[-1][filled])
    # By hand: the best valid walker of each cell, over every generation and island.
    duty = {leg: run.metrics[f"duty_factor_{leg}"].values
            for leg in ("front_left", "front_right", "hind_left", "hind_right")}  # fmt: skip
    front = (duty["front_left"] + duty["front_right"]) / 2
    hind = (duty["hind_left"] + duty["hind_right"]) / 2
    expected = np.full(grid.bins, np.nan)
    for where in np.ndindex(run.fitness.values.shape):
        if not run.metrics["valid"].values[where]:
            continue
        cell = (min(int(front[where] * 10), 9), min(int(hind[where] * 10), 9))
        f = run.fitness.values[where]
        expected[cell] = f if np.isnan(expected[cell]) else max(expected[cell], f)
    assert np.array_equal(np.isnan(cells), np.isnan(expected))
    assert np.array_equal(cells[~np.isnan(cells)], expected[~np.isnan(expected)])


def test_compare_coverage_and_qd_score_on_a_grid(cli, map_elites_walker_run, small_run, tmp_path):
    def two_groups(log):  # groups a and b, each the same run twice
        return [log] * 4 + ["--label", "a", "--label", "a", "--label", "b", "--label", "b"]

    run = load_run(map_elites_walker_run)
    cells = compare.illumination(run, run.map_elites_grid)
    coverage = np.mean(~np.isnan(cells))
    for metric, expected, title in (("coverage", coverage, "coverage: the fraction of the cells"),
                                    ("qd_score", np.nansum(cells), "QD-score: over the cells")):
        result = cli("compare", *two_groups(map_elites_walker_run), "--metric", metric, "-o",
                     tmp_path / f"{metric}.png")  # fmt: skip
        assert result.code == 0, result.err
        assert title in result.out
        assert "front_duty [0, 1] x hind_duty [0, 1] (10 x 10 cells)" in result.out
        assert re.search(rf"^a +2 +{expected:.6g} ", result.out, re.M), result.out
        assert png_size(tmp_path / f"{metric}.png")[0] > 0
    # Runs without a MAP-Elites island are measured on the grid of the one --grid names.
    result = cli("compare", *two_groups(small_run), "--metric", "coverage", "-o", tmp_path / "g.png")
    assert result.code == 2 and "--grid" in result.err
    result = cli("compare", *two_groups(small_run), "--metric", "coverage", "--grid",
                 map_elites_walker_run, "-o", tmp_path / "g.png")  # fmt: skip
    assert result.code == 0, result.err
    ga = compare.illumination(load_run(small_run), run.map_elites_grid)
    assert re.search(rf"^a +2 +{np.mean(~np.isnan(ga)):.6g} ", result.out, re.M), result.out
    result = cli("compare", *two_groups(small_run), "--grid", small_run, "-o", tmp_path / "x.png")
    assert result.code == 2 and "--grid applies to --metric coverage and qd_score" in result.err
    # The QD-score's offset may be chosen when comparing: each filled cell adds 2 more at -2.
    result = cli("compare", *two_groups(map_elites_walker_run), "--metric", "qd_score",
                 "--qd-offset", -2, "-o", tmp_path / "qd.png")  # fmt: skip
    assert result.code == 0, result.err
    shifted = np.nansum(cells) + 2 * np.sum(~np.isnan(cells))
    assert re.search(rf"^a +2 +{shifted:.6g} ", result.out, re.M), result.out
    result = cli("compare", *two_groups(small_run), "--qd-offset", 1, "-o", tmp_path / "x.png")
    assert result.code == 2 and "--qd-offset applies to --metric qd_score only" in result.err


def test_a_damaged_change_of_the_archive_is_refused(map_elites_run, tmp_path):
    copy = tmp_path / "run.h5"
    shutil.copyfile(map_elites_run, copy)
    with h5py.File(copy, "r+") as f:
        f["archive/generation"][1] = 99
    with pytest.raises(AnalysisError, match=rf"^{copy}: archive/ of island 0: archive/ row 1 is "
                       r"generation 99, island 0, cell \d+: not a change archive/changes "
                       r"counts$"):  # fmt: skip
        load_run(copy).map_elites_archive(0)
    with h5py.File(copy, "r+") as f:
        f["archive/generation"][1] = f["archive/generation"][0]
        f["archive/changes"][0, 0] = 10**6
    with pytest.raises(AnalysisError, match="fewer rows than the"):
        load_run(copy).coverage(0)


def test_a_cvt_archive_puts_each_elite_in_its_nearest_centres_cell(cli, evowalk, tmp_path):
    # CVT-MAP-Elites on the walker over the four legs' duty factors: the log holds the centres,
    # every elite's descriptors are nearest to its cell's centre as the analysis finds it, the
    # walkers it logged give back its archive exactly, and `archive` draws and lists it.
    from conftest import QUICKSTART, run_evowalk, settings

    descriptors = "[" + ",".join(f'"{d}"' for d in LEG_DUTIES) + "]"
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", tmp_path, "--quiet", "--set", "run.name=cvt",
        "--set", "run.generations=3", "--set", 'algorithm.kind="map_elites"',
        "--set", f"map_elites.descriptors={descriptors}", "--set", "map_elites.cells=60",
        "--set", "map_elites.cvt_samples=3000",
        *settings(islands__count=1, ga__population=8, sim__max_time=1.5),
    )  # fmt: skip
    run = load_run(tmp_path / "cvt" / "run.h5")
    grid = run.map_elites_grid
    assert grid.is_cvt and grid.cells == 60 and grid.bins == (60,)
    assert grid.centres.shape == (60, 4)
    assert np.all((grid.centres > 0) & (grid.centres < 1))
    archive = run.map_elites_archive(0)
    elites = archive.elites(run.generations - 1)
    assert len(elites) >= 2
    for elite in elites:
        assert grid.cell_index(elite.descriptors) == elite.cell[0]
    cells = compare.illumination(run, grid)
    assert np.array_equal(~np.isnan(cells), archive.filled[-1])
    assert np.array_equal(cells[archive.filled[-1]], archive.fitness[-1][archive.filled[-1]])
    assert "a CVT of 60 cells" in compare.grid_text(grid)
    out = tmp_path / "cvt.png"
    result = cli("archive", run.path, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert png_size(out)[0] > 0
    text = cli("archive", run.path, "--text")
    assert text.code == 0, text.err
    assert "a centroidal Voronoi tessellation of 60 cells" in text.out
    assert f"--cell c" in text.out


def test_coverage_and_qd_score_come_from_the_rows_as_the_rebuilt_archive_gives_them(
    map_elites_run, monkeypatch
):
    # A schema-6 log's totals are summed from archive/'s rows, never from the archive of every
    # generation; they are what the rebuilt archive says, and a damaged row is refused as there.
    run = load_run(map_elites_run)
    archive = run.map_elites_archive(0)
    assert archive.coverage[-1] > 0
    assert np.array_equal(run.coverage(0).values, archive.coverage)
    assert np.allclose(run.qd_score(0).values, archive.qd_score, rtol=1e-12, atol=1e-9)
    rebuilt = []
    monkeypatch.setattr("analysis.load.rebuild_archive", lambda *a: rebuilt.append(a))
    run.coverage(0), run.qd_score(0)
    assert rebuilt == []
    run.archive_changes = dict(run.archive_changes, cell=np.full_like(run.archive_changes["cell"], -3))
    with pytest.raises(AnalysisError, match="not a change archive/changes counts"):
        run.coverage(0)


def test_the_archive_after_one_generation_is_that_row_of_the_whole_history(map_elites_run):
    run = load_run(map_elites_run)
    history = run.map_elites_archive(0)
    for g in range(run.generations):
        one = run.map_elites_archive_after(0, g)
        assert np.array_equal(one.fitness[0], history.fitness[g], equal_nan=True)
        assert np.array_equal(one.genomes[0], history.genomes[g], equal_nan=True)
        assert np.array_equal(one.source_index[0], history.source_index[g])
    with pytest.raises(AnalysisError, match="generation 99 is out of range"):
        run.map_elites_archive_after(0, 99)


def test_the_linear_projection_spheres_archive_holds_its_measures(evowalk, tmp_path):
    # pyribs' sphere benchmark end to end: each elite's descriptors are the measures of its
    # genome (pyribs' clipping of a coordinate beyond 5.12 to 5.12 / x), its fitness 100 minus
    # pyribs' objective, and generation 0 lies about the box's centre.
    from conftest import run_evowalk

    job = tmp_path / "lp.toml"
    job.write_text((Path(__file__).resolve().parents[2] / "jobs" / "lp_sphere_map_elites.toml")
                   .read_text())  # fmt: skip
    run_evowalk(evowalk, "run", job, "--out", tmp_path, "--quiet", "--set", "run.generations=3",
                "--set", "task.dimension=10", "--set", "ga.population=20",
                "--set", "map_elites.lower=[-25.6,-25.6]", "--set", "map_elites.upper=[25.6,25.6]",
                "--set", "map_elites.iso_sigma=0.05", "--set", 'log.genomes="all"')  # fmt: skip
    run = load_run(tmp_path / "lp_sphere_map_elites" / "run.h5")
    assert run.task.kind == "lp_sphere"
    elites = run.map_elites_archive_after(0, run.generations - 1).elites(0)
    assert len(elites) >= 5
    for elite in elites:
        x = elite.genome
        clipped = np.where(np.abs(x) > 5.12, 5.12 / x, x)
        assert np.allclose(elite.descriptors, [clipped[:5].sum(), clipped[5:].sum()], rtol=1e-12)
        objective = 100 * (1 - np.sum((x - 2.048) ** 2) / (10 * 7.168**2))
        assert np.isclose(100 + elite.fitness, objective, rtol=1e-12)
    first = run.genome.values[0, 0]
    assert np.all(np.abs(first) < 200 * 0.05 * 6)  # 6 sd of the centre's noise, 0.05 of 200


@pytest.mark.parametrize("kind", ["cma_me", "cma_mae"])
def test_cma_me_and_cma_mae_archives_read_and_draw_as_map_elites(cli, evowalk, kind, tmp_path):
    # The CMA-ME family fills the [map_elites] archive: the analysis reads it from archive/ as
    # MAP-Elites' (coverage, QD-score, the archive after a generation, the figure), also when
    # the emitters' state is logged for the latest generations only (no algorithm/state).
    from conftest import function_run

    path = function_run(
        evowalk, tmp_path, kind, f'algorithm.kind="{kind}"', 'map_elites.descriptors=["x0","x1"]',
        "map_elites.bins=[8,8]", "task.dimension=4", "run.generations=12", f"{kind}.emitters=2",
        'log.state="latest"', "map_elites.qd_offset=-200",
    )  # fmt: skip
    run = load_run(path)
    assert run.algorithms == [kind] and run.map_elites_islands == [0]
    assert run.schema_version == 7 and run.algorithm_state is None
    archive = run.map_elites_archive(0)
    last = run.map_elites_archive_after(0, run.generations - 1)
    assert 0 < archive.coverage[-1] <= 1
    assert np.array_equal(run.coverage(0).values, archive.coverage)
    assert np.allclose(run.qd_score(0).values, archive.qd_score, rtol=1e-12, atol=1e-9)
    assert np.array_equal(last.fitness[-1], archive.fitness[-1], equal_nan=True)
    # Each cell's elite is a logged individual, and none of the last generation beats it.
    fitness = run.fitness.values[:, 0]
    for elite in archive.elites(run.generations - 1):
        assert elite.fitness == fitness[elite.generation, elite.index]
    grid = run.map_elites_grid
    genome = run.genome.values[-1, 0]
    for p in range(run.population):
        if not np.isnan(genome[p, 0]):  # "elites": only the last generation's genomes are whole
            cell = cell_of(genome[p, :2], grid)
            assert archive.fitness[(-1, *cell)] >= fitness[-1, p]
    out = tmp_path / "plot.png"
    result = cli("plot", path, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert png_size(out)[0] > 0
