"""load_run gives the log's arrays, bit for bit, with named axes; stats derives from them."""

import itertools
import json

import h5py
import numpy as np
import pytest

from analysis import NamedArray, load_run, stats
from analysis.load import GENERATION, SCENARIO, SCENARIO_AXES
from conftest import SCENARIO_GENERATIONS, SCENARIOS, SMALL, SMALL_GENERATIONS, run_evowalk


@pytest.fixture(scope="module")
def run(small_run):
    return load_run(small_run)


def test_population_arrays_equal_the_log(run, small_run):
    named = {"genome": run.genome, "fitness": run.fitness, "origin": run.origin,
             "parents": run.parents}  # fmt: skip
    with h5py.File(small_run, "r") as f:
        names = list(f["population"])
        for name in names:
            expected = f[f"population/{name}"][()]
            loaded = named.get(name) or run.metrics[name]
            assert loaded.values.dtype == expected.dtype, name
            assert np.array_equal(loaded.values, expected, equal_nan=True), name
    assert set(names) == set(named) | set(run.metrics)
    assert {"distance", "speed", "termination", "mean_tilt", "energy"} <= set(run.metrics)


def test_axes_are_named(run):
    assert run.fitness.dims == ("generation", "island", "individual")
    assert run.genome.dims == ("generation", "island", "individual", "gene")
    assert run.parents.dims == ("generation", "island", "individual", "parent")
    assert run.genome.shape == (SMALL_GENERATIONS, 2, 8, len(run.gene_names))
    assert run.generation["island_best"].dims == ("generation", "island")
    assert run.generation["best_fitness"].dims == ("generation",)


def test_generation_datasets_and_migrations_equal_the_log(run, small_run):
    with h5py.File(small_run, "r") as f:
        for name, array in run.generation.items():
            assert np.array_equal(array.values, f[f"generation/{name}"][()]), name
        for name in run.migrations.dtype.names:
            assert np.array_equal(run.migrations[name], f[f"migration/{name}"][()]), name
    # Two islands in a ring, one migrant per edge, every generation after the first.
    assert len(run.migrations) == 2 * (SMALL_GENERATIONS - 1)


def test_header_job_and_provenance(run, small_run):
    with h5py.File(small_run, "r") as f:
        assert run.gene_names == list(f["genome/name"].asstr()[()])
        assert np.array_equal(run.lower, f["genome/lower"][()])
        assert np.array_equal(run.upper, f["genome/upper"][()])
        assert run.job_text == f["job"].asstr()[()]
        assert run.provenance == json.loads(f["provenance"].asstr()[()])
        assert run.seed == f.attrs["seed"]
    assert (run.status, run.generations, run.islands, run.population) == (
        "complete", SMALL_GENERATIONS, SMALL["islands.count"], SMALL["ga.population"])
    assert run.fitness_threshold == SMALL["run.fitness_threshold"]
    assert run.job["ga"]["elitism"] == SMALL["ga.elitism"]
    assert run.origin_names == ["random", "elite", "offspring", "migrant"]
    assert "run" in run.provenance["command_line"]


def test_sel_names_axes(run):
    part = run.fitness.sel(generation=1, island=0)
    assert part.dims == ("individual",)
    assert np.array_equal(part.values, run.fitness.values[1, 0])
    assert run.genome.sel(gene=slice(0, 2)).shape[-1] == 2
    with pytest.raises(ValueError, match="no axis 'time'"):
        run.fitness.sel(time=0)
    with pytest.raises(ValueError):
        NamedArray(np.zeros(3), ("a", "b"))


def test_without_population_reads_the_header_and_generations_only(small_run, run):
    light = load_run(small_run, population=False)
    assert light.genome is None and light.metrics is None
    assert np.array_equal(light.generation["best_fitness"].values,
                          run.generation["best_fitness"].values)


def test_best_is_the_one_evowalk_replays(run, small_run, evowalk):
    best = stats.best_location(run)
    assert best.fitness == np.nanmax(run.fitness.values)
    replay = run_evowalk(evowalk, "evaluate", "--from", small_run, "--best", "--json")
    assert json.loads(replay.stdout)["logged_fitness"] == best.fitness
    within = stats.best_location(run, generation=0, island=1)
    assert (within.generation, within.island) == (0, 1)
    assert within.fitness == run.fitness.values[0, 1].max()


def test_evaluations_to_threshold(run):
    evaluations = np.cumsum(run.generation["evaluations"].values)
    best = run.generation["best_fitness"].values
    assert stats.evaluations_to_threshold(run) is None  # the job's threshold is above 1
    assert stats.evaluations_to_threshold(run, -1.0) == evaluations[0]
    first = int(np.argmax(best >= best[-1]))
    assert stats.evaluations_to_threshold(run, best[-1]) == evaluations[first]


def test_best_metrics_are_those_of_each_generations_best(run):
    metrics = stats.best_metrics(run)
    for g in range(run.generations):
        i, p = np.unravel_index(np.argmax(run.fitness.values[g]), run.fitness.values[g].shape)
        assert metrics["distance"][g] == run.metrics["distance"].values[g, i, p]


def test_diversity_is_the_mean_scaled_distance_between_genomes(run):
    per_island, pooled = stats.diversity(run)
    scaled = (run.genome.values - run.lower) / (run.upper - run.lower) / np.sqrt(len(run.lower))

    def brute_force(genomes):
        pairs = list(itertools.combinations(genomes, 2))
        return np.mean([np.linalg.norm(a - b) for a, b in pairs])

    for g in range(run.generations):
        for i in range(run.islands):
            assert per_island.values[g, i] == pytest.approx(brute_force(scaled[g, i]), rel=1e-12)
        pooled_genomes = scaled[g].reshape(-1, scaled.shape[-1])
        assert pooled.values[g] == pytest.approx(brute_force(pooled_genomes), rel=1e-12)
    assert np.all((pooled.values > 0) & (pooled.values < 1))


def test_scenario_datasets_are_read_with_a_scenario_axis(scenario_run):
    run = load_run(scenario_run)
    assert run.scenarios == SCENARIOS
    shape = (SCENARIO_GENERATIONS, SMALL["islands.count"], SMALL["ga.population"], SCENARIOS)
    with h5py.File(scenario_run, "r") as f:
        names = set(f["scenario"])
        for name in names:
            expected = f[f"scenario/{name}"][()]
            if name in run.scenario_settings:
                array, dims = run.scenario_settings[name], (GENERATION, SCENARIO)
            else:
                array, dims = run.scenario_metrics[name], SCENARIO_AXES
                assert array.shape == shape, name
            assert array.dims == dims, name
            assert array.values.dtype == expected.dtype, name
            assert array.values.tobytes() == expected.tobytes(), name
    assert names == set(run.scenario_metrics) | set(run.scenario_settings)
    assert {"seed", "friction_scale", "mass_scale"} == set(run.scenario_settings)
    assert {"fitness", "distance", "termination"} <= set(run.scenario_metrics)
    # A walker's fitness is the mean over its scenarios, as evowalk computes it.
    per_scenario = run.scenario_metrics["fitness"].values
    mean = (per_scenario[..., 0] + per_scenario[..., 1] + per_scenario[..., 2]) / 3
    assert np.array_equal(run.fitness.values, mean)
    # The scenarios differ: frictions drawn from [0.6, 1.4], the same set in every generation.
    friction = run.scenario_settings["friction_scale"].values
    assert np.all((friction >= 0.6) & (friction <= 1.4))
    assert len(set(friction[0])) == SCENARIOS
    assert np.array_equal(friction[0], friction[-1])


def test_one_scenario_is_the_population_with_a_scenario_axis_of_one(run):
    assert run.scenarios == 1 and run.scenario_settings == {}
    assert run.scenario_metrics["fitness"].dims == SCENARIO_AXES
    assert np.array_equal(run.scenario_metrics["fitness"].values[..., 0], run.fitness.values)
    assert set(run.scenario_metrics) == {"fitness"} | set(run.metrics)
