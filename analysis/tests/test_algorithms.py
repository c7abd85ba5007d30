"""Per-island algorithms, the algorithm/ group (schema 3) and its CMA-ES states, function tasks
and offspring without parents, as load_run reads them; schema-2 logs as before."""

import shutil

import h5py
import numpy as np
import pytest

from analysis import load_run, plot, report, stats
from analysis.errors import AnalysisError
from analysis.load import (STATE_FIELD_ATTRIBUTES, StateField, Task, algorithms_of, decode_cmaes,
                           ipop_state_size, rebuild_archive, task_of)  # fmt: skip
from conftest import (CMAES_GENERATIONS, FUNCTION_DIMENSION, MIXED_ALGORITHMS, MIXED_GENERATIONS,
                      REPOSITORY)  # fmt: skip

N = FUNCTION_DIMENSION
FULL_SIZE = 3 * N + 2 + N * (N + 1) // 2  # mean, sigma, p_sigma, p_c, C's upper triangle, updates
SEPARABLE_SIZE = 4 * N + 2  # C's diagonal instead
WALKER_GENES = 14


def raw_state(path):
    """algorithm/state, /state_size and /name as h5py reads them."""
    with h5py.File(path, "r") as f:
        return (f["algorithm/state"][()], f["algorithm/state_size"][()],
                list(f["algorithm/name"].asstr()[()]))  # fmt: skip


def test_algorithm_names_from_the_algorithm_group(mixed_run, tmp_path):
    run = load_run(mixed_run)
    state, sizes, names = raw_state(mixed_run)
    assert run.schema_version == 3
    assert run.algorithms == names == MIXED_ALGORITHMS
    assert list(run.algorithm_state_size) == list(sizes) == [3 * WALKER_GENES + 2 + 105, 0, 0]
    assert run.cmaes_islands == [0] and run.mixed_algorithms
    assert [run.island_label(i) for i in range(3)] == [
        "island 0 (cmaes)", "island 1 (ga)", "island 2 (random_search)"]
    # The group, not the job text, names them: change the group and the names follow.
    copy = tmp_path / "run.h5"
    shutil.copyfile(mixed_run, copy)
    with h5py.File(copy, "r+") as f:
        f["algorithm/name"][1:] = [b"random_search", b"ga"]
    assert load_run(copy).algorithms == ["cmaes", "random_search", "ga"]


def test_algorithm_names_from_the_job_text(small_run, ga_random_function_run, ga_function_run):
    for path in (small_run, ga_random_function_run, ga_function_run):
        with h5py.File(path, "r") as f:
            assert "algorithm" not in f and f.attrs["schema_version"] == 2
    # No [algorithm] table: the GA on every island.
    assert load_run(small_run).algorithms == ["ga", "ga"]
    # algorithm.islands.
    mixed = load_run(ga_random_function_run)
    assert mixed.algorithms == ["ga", "random_search"] and mixed.mixed_algorithms
    assert mixed.island_label(1) == "island 1 (random_search)"
    # [algorithm] kind, on every island (a log written before the algorithm seam).
    reference = load_run(REPOSITORY / "tests" / "reference" / "random_search.h5")
    assert reference.algorithms == ["random_search"] * reference.islands
    assert not reference.mixed_algorithms and reference.island_label(0) == "island 0"
    assert algorithms_of({}, 3) == ["ga"] * 3
    assert algorithms_of({"algorithm": {"kind": "cmaes"}}, 2) == ["cmaes", "cmaes"]
    assert algorithms_of({"algorithm": {"kind": "ga", "islands": ["cmaes", "ga"]}}, 2) == [
        "cmaes", "ga"]


def test_a_schema_2_log_reads_as_before(small_run):
    run = load_run(small_run)
    assert run.schema_version == 2
    assert run.algorithm_state is None and list(run.algorithm_state_size) == [0, 0]
    assert run.cmaes_islands == [] and not run.mixed_algorithms
    assert run.task == Task("walker") and not run.is_function and str(run.task) == "walker"
    with pytest.raises(AnalysisError, match="island 0 runs ga, not cmaes"):
        run.cmaes_sigma(0)


def test_the_task_comes_from_the_job_text(cmaes_run, ga_function_run, mixed_run):
    run = load_run(cmaes_run)
    assert run.task == Task("sphere", N) and run.is_function and str(run.task) == "sphere (6-D)"
    assert run.gene_names == [f"x{k}" for k in range(N)]
    assert load_run(ga_function_run).task == Task("rastrigin", 3)
    assert load_run(mixed_run).task == Task("walker")
    assert task_of({"task": {"kind": "walker", "dimension": 1}}) == Task("walker")
    # What the plots rely on: a function task's fitness is -f <= 0 and every physics metric is 0.
    assert np.all(run.fitness.values <= 0)
    for name, metric in run.metrics.items():
        if name not in ("termination", "valid"):
            assert np.all(metric.values == 0), name


def test_cmaes_state_is_the_logged_row_decoded(cmaes_run):
    run = load_run(cmaes_run)
    state, sizes, names = raw_state(cmaes_run)
    assert names == ["cmaes"] and list(sizes) == [FULL_SIZE] and state.shape[2] == FULL_SIZE
    assert run.algorithm_state.dims == ("generation", "island", "state")
    assert np.array_equal(run.algorithm_state.values, state)
    row = state[:, 0]
    cmaes = run.cmaes_state(0)
    assert not cmaes.separable
    assert np.array_equal(cmaes.mean, row[:, :N]) and np.array_equal(cmaes.sigma, row[:, N])
    assert np.array_equal(cmaes.p_sigma, row[:, N + 1 : 2 * N + 1])
    assert np.array_equal(cmaes.p_c, row[:, 2 * N + 1 : 3 * N + 1])
    # Row g is the state after generation g: g + 1 updates, the state that samples g + 1.
    assert list(cmaes.updates) == list(range(1, CMAES_GENERATIONS + 1))
    for g in range(CMAES_GENERATIONS):
        c = cmaes.covariance[g]
        # C's upper triangle, column by column, as logged.
        assert [c[i, j] for j in range(N) for i in range(j + 1)] == list(row[g, 3 * N + 1 : -1])
        assert np.array_equal(c, c.T) and np.linalg.eigvalsh(c).min() > 0
    assert np.array_equal(run.cmaes_sigma(0).values, row[:, N])
    assert run.cmaes_sigma(0).dims == ("generation",)
    assert np.array_equal(run.cmaes_mean(0).values, row[:, :N])
    assert np.allclose(run.cmaes_mean(0, unit_box=False).values,
                       run.lower + row[:, :N] * (run.upper - run.lower))  # fmt: skip
    assert cmaes.sigma[-1] < cmaes.sigma[0] / 10  # it converges on the sphere


def test_sep_cmaes_logs_the_diagonal_of_c(sep_cmaes_run):
    run = load_run(sep_cmaes_run)
    state, sizes, _ = raw_state(sep_cmaes_run)
    assert list(sizes) == [SEPARABLE_SIZE] and run.job["cmaes"]["separable"] is True
    cmaes = run.cmaes_state(0)
    assert cmaes.separable and cmaes.covariance.shape == (CMAES_GENERATIONS, N)
    assert np.array_equal(cmaes.covariance, state[:, 0, 3 * N + 1 : 4 * N + 1])
    assert np.all(cmaes.covariance > 0)
    assert list(cmaes.updates) == list(range(1, CMAES_GENERATIONS + 1))


def test_islands_without_state_are_nan_and_refused(mixed_run):
    run = load_run(mixed_run)
    state = run.algorithm_state.values
    assert state.shape == (MIXED_GENERATIONS, 3, run.algorithm_state_size[0])
    assert np.all(np.isnan(state[:, 1:])) and not np.any(np.isnan(state[:, 0]))
    assert len(run.cmaes_mean(0).values[0]) == WALKER_GENES
    for island, name in ((1, "ga"), (2, "random_search")):
        with pytest.raises(AnalysisError, match=f"island {island} runs {name}, not cmaes"):
            run.cmaes_state(island)
    with pytest.raises(AnalysisError, match="island 3 is out of range"):
        run.cmaes_sigma(3)
    # Without the population, no state is read (only the names and sizes).
    light = load_run(mixed_run, population=False)
    assert light.algorithms == MIXED_ALGORITHMS and light.algorithm_state is None
    with pytest.raises(AnalysisError, match="population=True"):
        light.cmaes_sigma(0)


def test_decode_cmaes_refuses_a_row_of_the_wrong_size():
    with pytest.raises(ValueError, match="a CMA-ES state of 3 genes has 17 values"):
        decode_cmaes(np.zeros((2, 16)), 3)
    # One gene: C's upper triangle and its diagonal are the same single value.
    one = decode_cmaes(np.array([[0.5, 0.3, 0.0, 0.0, 1.0, 0.0]]), 1)
    assert one.sigma[0] == 0.3 and one.covariance.reshape(-1)[0] == 1.0


def test_offspring_without_parents(cmaes_run, mixed_run):
    """CMA-ES samples are offspring with parents (-1, -1): nothing in the analysis minds."""
    run = load_run(cmaes_run)
    offspring = run.origin_names.index("offspring")
    assert np.all(run.origin.values == offspring) and np.all(run.parents.values == -1)
    best = stats.best_location(run)
    assert best.fitness == np.nanmax(run.fitness.values)
    assert len(stats.best_metrics(run)["distance"]) == run.generations
    per_island, pooled = stats.diversity(run)
    assert np.all(np.isfinite(pooled.values))
    mixed = load_run(mixed_run)
    migrant = mixed.origin_names.index("migrant")
    sampled = mixed.origin.values[:, 0]  # the CMA-ES island: samples and immigrants only
    assert set(np.unique(sampled)) <= {offspring, migrant}
    assert np.all(mixed.parents.values[:, 0] == -1)


def test_ipop_restarts_are_decoded_and_drawn(ipop_run):
    run = load_run(ipop_run)
    state, sizes, _ = raw_state(ipop_run)
    assert list(sizes) == [FULL_SIZE + ipop_state_size(N, 8, 2)] == [FULL_SIZE + 4 + 3 * 8 * (N + 2)]
    cmaes = run.cmaes_state(0)
    assert np.array_equal(cmaes.restart, state[:, 0, FULL_SIZE])
    assert np.array_equal(cmaes.pending, state[:, 0, FULL_SIZE + 1])
    assert np.array_equal(cmaes.sigma, state[:, 0, N])
    restarts = np.flatnonzero(np.diff(cmaes.restart) > 0) + 1
    assert len(restarts) >= 1 and cmaes.restart[-1] <= 2
    for g in restarts:
        # A new search: no update yet, sigma0, and lambda 8 * 2 ** r sampled over 2 ** r generations.
        assert cmaes.updates[g] == 0 and cmaes.sigma[g] == run.job["cmaes"]["sigma0"]
        lam = 8 * 2 ** int(cmaes.restart[g])
        window = cmaes.pending[g : g + lam // 8]
        assert list(window) == [8 * k for k in range(lam // 8)] or g + lam // 8 > run.generations
    assert "IPOP restarts" in plot.sigma_figure(run).axes[0].get_title()
    rows = dict(report._sigma_rows(run))
    assert rows["CMA-ES IPOP restarts"].startswith(f"{cmaes.restart[-1]} of at most 2")


def without_state_fields(path, tmp_path):
    """A copy of the log at `path` as a writer before the state's field names wrote it."""
    copy = tmp_path / path.parent.name / "run.h5"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    with h5py.File(copy, "r+") as f:
        for name in STATE_FIELD_ATTRIBUTES:
            del f["algorithm/state"].attrs[name]
    return copy


@pytest.mark.parametrize("fixture", ["cmaes_run", "sep_cmaes_run", "ipop_run"])
def test_cmaes_states_decode_by_name_as_old_logs_decode_by_offset(fixture, request, tmp_path):
    path = request.getfixturevalue(fixture)
    named, old = load_run(path), load_run(without_state_fields(path, tmp_path))
    assert named.algorithm_state_fields and not old.algorithm_state_fields
    fields = {f.name for f in named.algorithm_state_fields[0]}
    assert {"mean", "sigma", "p_sigma", "p_c", "updates"} <= fields
    assert ("covariance_diagonal" in fields) == (fixture == "sep_cmaes_run")
    assert ("slot/genotype" in fields) == (fixture == "ipop_run")
    by_name, by_offset = named.cmaes_state(0), old.cmaes_state(0)
    for key, value in vars(by_name).items():
        assert np.array_equal(value, vars(by_offset)[key], equal_nan=True), key
    # The fields cover the state, and say where each value is.
    assert sum(f.count * f.repeat for f in named.algorithm_state_fields[0]) == int(
        named.algorithm_state_size[0])


def as_old_map_elites_log(path, tmp_path):
    """A copy of the MAP-Elites log at `path` as a writer before schema 6 and the state's field
    names wrote it: the archive whole in algorithm/state every generation, no archive/."""
    copy = tmp_path / path.parent.name / "run.h5"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    with h5py.File(copy, "r+") as f:
        cells, size = int(f["algorithm/archive_cells"][0]), int(f["algorithm/archive_cell_size"][0])
        generations = int(f["generations_completed"][()])
        changes = {name: f[f"archive/{name}"][()]
                   for name in ("changes", "generation", "island", "cell", "value")}  # fmt: skip
        state = rebuild_archive(changes, 0, cells, size, generations)
        for name in ("archive", "algorithm/archive_cells", "algorithm/archive_cell_size",
                     "algorithm/state_size"):  # fmt: skip
            del f[name]
        f["algorithm/state_size"] = np.array([cells * size], dtype=np.int64)
        f["algorithm/state"] = state[:, None, :]
        f.attrs["schema_version"] = np.int64(3)
    return copy


def test_map_elites_archives_decode_by_name_as_old_logs_decode_by_offset(map_elites_run, tmp_path):
    named = load_run(map_elites_run)
    old = load_run(as_old_map_elites_log(map_elites_run, tmp_path))
    assert old.schema_version == 3 and old.archive_cells is None and not old.algorithm_state_fields
    assert named.algorithm_state is None and int(named.archive_cells[0]) == 64
    assert [f.name for f in named.archive_cell_fields[0]] == [
        "cell/fitness", "cell/generation", "cell/index", "cell/descriptors", "cell/genome"]
    by_name, by_offset = named.map_elites_archive(0), old.map_elites_archive(0)
    for key in ("fitness", "source_generation", "source_index", "descriptors", "genomes"):
        assert np.array_equal(getattr(by_name, key), getattr(by_offset, key), equal_nan=True), key


def test_a_field_past_the_state_is_refused():
    with pytest.raises(ValueError, match="field mean reaches value 3 of a state of 3"):
        decode_cmaes(np.zeros((1, 3)), 1, fields=[StateField("mean", 2, 2, 1, 2)])
